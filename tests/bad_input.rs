//! Every bad input is a clear error naming the file, line or key and the fix, exit status 1,
//! no panic, and no output file.

#[macro_use]
mod common;
use common::*;
use std::path::Path;

const GOOD: &str = concat!(
    base_scene!(),
    r#"[[mesh]]
obj = "m.obj"
"#
);

const OBJ: &str = "v -1 0 -1\nv 1 0 -1\nv 0 0 -3\nf 1 2 3\n";

/// Runs `brume render` on `scene` text (with `m.obj` = `obj` beside it) and checks the failure.
fn fails(name: &str, scene: &str, obj: &str, env: &[(&str, &str)], expected: &[&str]) {
    let dir = temp_dir(name);
    let scene_path = write(&dir, "scene.toml", scene);
    write(&dir, "m.obj", obj);
    let out = dir.join("out.exr");
    fails_with(&scene_path, &out, env, expected);
}

fn fails_with(scene_path: &Path, out: &Path, env: &[(&str, &str)], expected: &[&str]) {
    let mut cmd = brume();
    cmd.args(["render", scene_path.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let result = cmd.output().expect("run brume");
    let stderr = String::from_utf8_lossy(&result.stderr);
    println!("{stderr}");
    assert_eq!(result.status.code(), Some(1), "exit status; stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "panic:\n{stderr}");
    for e in expected {
        assert!(stderr.contains(e), "stderr lacks {e:?}:\n{stderr}");
    }
    assert!(!out.exists(), "an output file was written");
    let leftovers: Vec<_> =
        std::fs::read_dir(out.parent().unwrap()).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().contains(".tmp-")).collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn the_good_scene_renders() {
    let dir = temp_dir("good");
    let scene = write(&dir, "scene.toml", GOOD);
    write(&dir, "m.obj", OBJ);
    let out = dir.join("out.exr");
    let result = brume().args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]).output().unwrap();
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    assert!(out.is_file());
}

#[test]
fn missing_scene_file() {
    let dir = temp_dir("missing");
    fails_with(&dir.join("nope.toml"), &dir.join("out.exr"), &[], &["nope.toml", "cannot read"]);
}

#[test]
fn unknown_key_names_the_key_and_line() {
    fails("unknown", &GOOD.replace("vfov_deg = 45.0", "fov = 45.0"), OBJ, &[], &["scene.toml:9", "unknown field `fov`"]);
}

#[test]
fn wrong_type_names_the_line() {
    fails("type", &GOOD.replace("width = 32", "width = \"wide\""), OBJ, &[], &["scene.toml:2", "invalid type"]);
}

#[test]
fn nan_extinction() {
    fails("nan", &GOOD.replace("extinction = 0.03", "extinction = nan"), OBJ, &[], &["scene.toml:12", "medium.extinction", "not finite"]);
}

#[test]
fn negative_extinction() {
    fails(
        "negext",
        &GOOD.replace("extinction = 0.03", "extinction = [0.03, -0.01, 0.03]"),
        OBJ,
        &[],
        &["scene.toml:12", "medium.extinction", "negative"],
    );
}

#[test]
fn negative_intensity() {
    fails(
        "negint",
        &GOOD.replace("intensity_cd = 5000.0", "intensity_cd = -5000.0"),
        OBJ,
        &[],
        &["scene.toml:17", "light[0].intensity_cd", "negative"],
    );
}

#[test]
fn zero_resolution() {
    fails("zero", &GOOD.replace("width = 32", "width = 0"), OBJ, &[], &["scene.toml:2", "output.width", "1 to 16384"]);
}

#[test]
fn absurd_resolution() {
    fails("absurd", &GOOD.replace("height = 24", "height = 20000"), OBJ, &[], &["scene.toml:3", "output.height", "1 to 16384"]);
}

#[test]
fn up_parallel_to_view() {
    fails("up", &GOOD.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.2, 50.0]"), OBJ, &[], &["scene.toml:8", "camera.up", "parallel"]);
}

#[test]
fn unknown_light_kind() {
    fails("kind", &GOOD.replace("kind = \"point\"", "kind = \"spot\""), OBJ, &[], &["scene.toml:15", "light[0].kind", "\"point\""]);
}

#[test]
fn missing_obj() {
    fails(
        "noobj",
        &GOOD.replace("m.obj", "gone.obj"),
        OBJ,
        &[],
        &["scene.toml:20", "mesh[0].obj", "gone.obj", "relative to the scene file"],
    );
}

#[test]
fn malformed_obj_vertex_names_the_line() {
    fails("badv", GOOD, "v -1 0 -1\nv 1 zero -1\nv 0 0 -3\nf 1 2 3\n", &[], &["m.obj:2", "vertex"]);
}

#[test]
fn non_finite_obj_vertex_names_the_line() {
    fails("nanv", GOOD, "v -1 0 -1\nv 1 0 -1\nv 0 inf -3\nf 1 2 3\n", &[], &["m.obj:3", "finite"]);
}

#[test]
fn obj_face_out_of_range_names_the_line() {
    fails("badf", GOOD, "v -1 0 -1\nv 1 0 -1\nv 0 0 -3\nf 1 2 3\nf 1 2 9\n", &[], &["m.obj:5", "malformed OBJ"]);
}

#[test]
fn mtl_reflectance_above_one() {
    let dir = temp_dir("mtl");
    let scene = write(&dir, "scene.toml", GOOD);
    write(&dir, "m.obj", &format!("mtllib m.mtl\nusemtl white\n{OBJ}"));
    write(&dir, "m.mtl", "newmtl white\nKd 2 2 2\n");
    fails_with(&scene, &dir.join("out.exr"), &[], &["m.obj", "Kd", "[0, 1]"]);
}

#[test]
fn no_vulkan_device_says_what_to_install() {
    fails(
        "nodev",
        GOOD,
        OBJ,
        &[("VK_DRIVER_FILES", "/nonexistent/icd.json"), ("VK_ICD_FILENAMES", "/nonexistent/icd.json")],
        &["no Vulkan device", "mesa-vulkan-drivers"],
    );
}

#[test]
fn no_vulkan_loader_says_what_to_install() {
    fails("noloader", GOOD, OBJ, &[("BRUME_VULKAN_LOADER", "/nonexistent/libvulkan.so.1")], &["Vulkan loader", "libvulkan1"]);
}

#[test]
fn unknown_device_name_lists_the_devices() {
    fails("devname", GOOD, OBJ, &[("BRUME_DEVICE", "no-such-gpu")], &["no-such-gpu", "available:"]);
}

#[test]
fn missing_output_folder() {
    let dir = temp_dir("outdir");
    let scene = write(&dir, "scene.toml", GOOD);
    write(&dir, "m.obj", OBJ);
    let out = dir.join("no/such/folder/out.exr");
    let result = brume().args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]).output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("does not exist"), "{stderr}");
}

#[test]
fn compare_fails_past_max_rel_and_on_missing_files() {
    let dir = temp_dir("compare");
    let scene = write(&dir, "scene.toml", GOOD);
    write(&dir, "m.obj", OBJ);
    let gpu = dir.join("gpu.exr");
    let cpu = dir.join("cpu.exr");
    assert!(brume().args(["render", scene.to_str().unwrap(), "-o", gpu.to_str().unwrap()]).status().unwrap().success());
    assert!(brume().args(["render", scene.to_str().unwrap(), "-o", cpu.to_str().unwrap(), "--reference"]).status().unwrap().success());
    let ok = brume().args(["compare", gpu.to_str().unwrap(), cpu.to_str().unwrap(), "--max-rel", "1e-3"]).output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stdout));
    let strict = brume().args(["compare", gpu.to_str().unwrap(), cpu.to_str().unwrap(), "--max-rel", "1e-12"]).output().unwrap();
    assert_eq!(strict.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&strict.stderr).contains("above --max-rel"));
    let missing = brume().args(["compare", gpu.to_str().unwrap(), dir.join("none.exr").to_str().unwrap()]).output().unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("none.exr"));
}

fn probe_fails(name: &str, rays: &str, expected: &[&str]) {
    let dir = temp_dir(name);
    let input = write(&dir, "rays.json", rays);
    let out = dir.join("out.json");
    let r = brume().args(["probe", input.to_str().unwrap(), "-o", out.to_str().unwrap()]).output().unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for e in expected {
        assert!(stderr.contains(e), "stderr lacks {e:?}:\n{stderr}");
    }
    assert!(!out.exists());
}

const RAY: &str = r#"{"origin": [0, 0, 0], "direction": [0, 0, 1], "distance": 50.0, "extinction": 0.05, "albedo": 1.0,
  "phase": {"model": "hg", "g": 0.7}, "light": {"kind": "point", "position": [2, 1, 20], "intensity_cd": 100.0}}"#;

#[test]
fn probe_rejects_bad_rays_naming_their_index() {
    let two = |second: &str| format!("{{\"rays\": [{RAY}, {second}]}}");
    probe_fails("zerodir", &two(&RAY.replace("[0, 0, 1]", "[0, 0, 0]")), &["ray 1", "direction is zero"]);
    probe_fails("negdist", &two(&RAY.replace("50.0", "-1.0")), &["ray 1", "distance", "negative"]);
    probe_fails("nan", &two(&RAY.replace("0.05", "\"NaN\"")), &["ray 1", "extinction", "finite"]);
    probe_fails("phase", &two(&RAY.replace("\"hg\"", "\"mie\"")), &["ray 1", "mie"]);
    probe_fails("json", "{\"rays\": [", &["not valid JSON"]);
}

#[test]
fn probe_writes_results_in_input_order() {
    let dir = temp_dir("probe-ok");
    let input = write(&dir, "rays.json", &format!("{{\"rays\": [{RAY}, {}]}}", RAY.replace("50.0", "\"inf\"")));
    let out = dir.join("out.json");
    let r = brume().args(["probe", input.to_str().unwrap(), "-o", out.to_str().unwrap()]).output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let results = doc["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    assert_eq!(doc["method"], "table");
    // The sky ray sees more airlight than the one that stops at 50 m.
    assert!(results[1]["reference"].as_f64().unwrap() > results[0]["reference"].as_f64().unwrap());
    for res in results {
        assert!(res["rel_err"].as_f64().unwrap() < 1e-3, "{res}");
    }
}

/// A profile light's keys and file: each mistake is named with its line or file.
#[test]
fn bad_profile_lights_are_clear_errors() {
    let light = "[[light]]\nkind = \"point\"\nposition = [3.0, 5.0, -30.0]\nintensity_cd = 5000.0\n";
    let with = |replacement: &str| GOOD.replace(light, replacement);
    let profile = |extra: &str| format!("[[light]]\nkind = \"profile\"\nposition = [3.0, 5.0, -30.0]\n{extra}");
    let ies = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 10\n0 90\n0\n100 50\n";
    let cases: &[(&str, String, &[&str])] = &[
        ("profile-no-file", profile("aim = [0.0, -1.0, 0.0]\n"), &["scene.toml:15", "needs profile ="]),
        ("profile-no-aim", profile("profile = \"p.ies\"\n"), &["scene.toml:15", "needs aim ="]),
        ("profile-missing", profile("profile = \"nope.ies\"\naim = [0.0, -1.0, 0.0]\n"), &["scene.toml:17", "no such file", "nope.ies"]),
        (
            "profile-aim-up",
            profile("profile = \"p.ies\"\naim = [0.0, 2.0, 0.0]\nup = [0.0, 1.0, 0.0]\n"),
            &["scene.toml:19", "parallel to up"],
        ),
        ("profile-aim-nan", profile("profile = \"p.ies\"\naim = [nan, -1.0, 0.0]\n"), &["scene.toml:18", "not finite"]),
        ("profile-scale", profile("profile = \"p.ies\"\naim = [0.0, -1.0, 0.0]\nscale = -2.0\n"), &["scene.toml:19", "negative", "scale"]),
        ("profile-candela", profile("profile = \"p.ies\"\naim = [0.0, -1.0, 0.0]\nintensity_cd = 5.0\n"), &["scene.toml:15", "use scale"]),
        ("point-aim", format!("{light}aim = [0.0, -1.0, 0.0]\n"), &["scene.toml:15", "aim is only for kind = \"profile\""]),
        ("profile-bad-ies", profile("profile = \"bad.ies\"\naim = [0.0, -1.0, 0.0]\n"), &["bad.ies:7", "negative", "light[0]"]),
        ("profile-format", profile("profile = \"p.txt\"\naim = [0.0, -1.0, 0.0]\n"), &["p.txt", "unknown profile format"]),
    ];
    for (name, light_text, expected) in cases {
        let dir = temp_dir(name);
        let scene_path = write(&dir, "scene.toml", &with(light_text));
        write(&dir, "m.obj", OBJ);
        write(&dir, "p.ies", ies);
        write(&dir, "p.txt", ies);
        write(&dir, "bad.ies", &ies.replace("100 50", "100 -50"));
        fails_with(&scene_path, &dir.join("out.exr"), &[], expected);
    }
}

#[test]
fn paper_methods_refuse_profile_lights() {
    let dir = temp_dir("paper-profile");
    let out = dir.join("out.exr");
    let scene = root().join("tests/scenes/headlamps.toml");
    let result =
        brume().args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "--method", "paper-fit:4"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no form for profile lights") && stderr.contains("light[0]") && stderr.contains("use table"), "{stderr}");
    assert!(!out.exists());
}

/// `brume bench SCENE --twin TWIN` times the scene's profile lights, the same with `cells`, and
/// the point-light twin in one run: a twin that is not one is refused before anything is
/// rendered, naming the file and what differs; a real twin prints the three times and ratios.
/// (Validation on: its floor pass after a profile frame once bound a destroyed buffer view.)
#[test]
fn the_twin_bench_needs_a_point_light_twin_of_a_profile_scene() {
    let root = env!("CARGO_MANIFEST_DIR");
    let bench = |scene: &str, twin: &str| {
        let (scene, twin) = (format!("{root}/tests/scenes/{scene}"), format!("{root}/tests/scenes/{twin}"));
        let args = ["bench", scene.as_str(), "--frames", "1", "--warmup", "0", "--twin", twin.as_str()];
        let result = brume().args(args).output().expect("run brume");
        let text = format!("{}{}", String::from_utf8_lossy(&result.stdout), String::from_utf8_lossy(&result.stderr));
        assert!(!text.contains("panicked"), "panic:\n{text}");
        (result.status.code(), text)
    };
    let (code, text) = bench("constant-point.toml", "constant-point.toml");
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("constant-point.toml has no profile light") && !text.contains("median GPU time"), "{text}");
    let (code, text) = bench("constant-profile.toml", "constant-profile.toml");
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("the twin must have point lights only"), "{text}");
    for other in ["clear-night.toml", "light-ahead.toml"] {
        let (code, text) = bench("constant-profile.toml", other);
        assert_eq!(code, Some(1), "{text}");
        assert!(text.contains(other) && text.contains("differs only in the light kind"), "{text}");
    }
    let (code, text) = bench("constant-profile.toml", "missing.toml");
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("missing.toml"), "{text}");
    let (code, text) = bench("constant-profile.toml", "constant-point.toml");
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("1 rounds of one frame each") && text.contains("× the table pass") && text.contains("is "), "{text}");
}

/// `brume bench --moving-lights K,...` moves those lights each frame: an index past the scene's
/// lights, or another bench that renders frames of its own, is refused before anything is
/// rendered; a good one says which lights move.
#[test]
fn the_moving_lights_bench_needs_lights_of_the_scene() {
    let root = env!("CARGO_MANIFEST_DIR");
    let bench = |extra: &[&str]| {
        let path = format!("{root}/tests/scenes/light-near-rays.toml");
        let mut args = vec!["bench", path.as_str(), "--frames", "1", "--warmup", "1"];
        args.extend(extra);
        let result = brume().args(&args).output().expect("run brume");
        let text = format!("{}{}", String::from_utf8_lossy(&result.stdout), String::from_utf8_lossy(&result.stderr));
        assert!(!text.contains("panicked"), "panic:\n{text}");
        (result.status.code(), text)
    };
    let (code, text) = bench(&["--moving-lights", "0,7"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("--moving-lights 7") && text.contains("light-near-rays.toml has 2 light(s)"), "{text}");
    let (code, text) = bench(&["--moving-lights", "1", "--frame-loop", "2"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("leave out --twin, --against-no-cull, --per-light and --frame-loop"), "{text}");
    let (code, text) = bench(&["--moving-lights", "1"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("moving     light[1] 0.25 m a frame") && text.contains("median GPU time"), "{text}");
}

/// `brume bench --per-light` times a light against the floor pass: it needs two lights, no
/// culling and the floor pass (no `--no-floor`), and says so; with them it prints a light's cost
/// and its ratio to the floor.
#[test]
fn the_per_light_bench_needs_two_lights_and_no_culling() {
    let root = env!("CARGO_MANIFEST_DIR");
    let bench = |scene: &str, extra: &[&str]| {
        let path = format!("{root}/tests/scenes/{scene}");
        let mut args = vec!["bench", path.as_str(), "--frames", "1", "--warmup", "0", "--per-light", "2"];
        args.extend(extra);
        let result = brume().args(&args).output().expect("run brume");
        let text = format!("{}{}", String::from_utf8_lossy(&result.stdout), String::from_utf8_lossy(&result.stderr));
        assert!(!text.contains("panicked"), "panic:\n{text}");
        (result.status.code(), text)
    };
    let (code, text) = bench("sharp-spot.toml", &["--no-cull"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("--per-light needs a scene with at least two lights") && text.contains("has 1"), "{text}");
    let (code, text) = bench("many-lamps.toml", &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("add --no-cull"), "{text}");
    let (code, text) = bench("light-near-rays.toml", &["--no-cull", "--no-floor"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("leave out --no-floor"), "{text}");
    let (code, text) = bench("light-near-rays.toml", &["--no-cull"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("2 pairs of frames") && text.contains("a light / the floor pass: median"), "{text}");
    // Without --per-light, --no-floor leaves the floor pass out (tools/count_instructions.sh).
    let path = format!("{root}/tests/scenes/light-near-rays.toml");
    let result = brume().args(["bench", path.as_str(), "--frames", "1", "--warmup", "0", "--no-floor"]).output().expect("run brume");
    let text = String::from_utf8_lossy(&result.stdout);
    assert!(result.status.success() && text.contains("floor      not run  (--no-floor)"), "{text}");
}
