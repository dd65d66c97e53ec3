//! Issue 15: no input destroyed, no wrong image with exit 0, no hang or panic on legal input.
//! Each test names the item of the issue it covers; each failed before its fix.

#[macro_use]
mod common;
use common::*;
use std::path::Path;
use std::process::Output;

const SCENE: &str = concat!(
    base_scene!(),
    r#"[[light]]
kind = "profile"
profile = "p.ies"
position = [-2.0, 4.0, -20.0]
aim = [0.0, -1.0, 0.0]

[[mesh]]
obj = "m.obj"
"#
);

const OBJ: &str = "mtllib m.mtl\nusemtl grey\nv -20 0 -1\nv 20 0 -1\nv 0 0 -80\nf 1 2 3\n";
const MTL: &str = "newmtl grey\nKd 0.4 0.4 0.4\n";
const IES: &str = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n1000 800 100\n";

/// A folder with the scene, its OBJ, MTL and profile.
fn scene_dir(name: &str) -> TempDir {
    let dir = temp_dir(name);
    write(&dir, "scene.toml", SCENE);
    write(&dir, "m.obj", OBJ);
    write(&dir, "m.mtl", MTL);
    write(&dir, "p.ies", IES);
    dir
}

fn run(args: &[&str]) -> Output {
    run_env(args, &[])
}

fn run_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = brume();
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run brume")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 1, no panic, every `expected` text in stderr.
fn assert_clean_error(o: &Output, expected: &[&str]) {
    let e = stderr(o);
    println!("{e}");
    assert_eq!(o.status.code(), Some(1), "exit status; stderr:\n{e}");
    assert!(!e.contains("panicked"), "panic:\n{e}");
    for x in expected {
        assert!(e.contains(x), "stderr lacks {x:?}:\n{e}");
    }
}

/// No file of brume's temporary naming in `dir`.
fn assert_no_temporary_files(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().contains(".tmp-")).collect();
    assert!(left.is_empty(), "temporary files left in {}: {left:?}", dir.display());
}

fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Item 1: an output that is an input (by any path) is refused, and nothing is touched.
#[test]
fn an_output_that_is_an_input_is_refused() {
    let dir = scene_dir("out-is-input");
    let scene = dir.join("scene.toml");
    let before = snapshot(&dir);
    let other_path = dir.join("sub");
    std::fs::create_dir(&other_path).unwrap();
    let dotted = other_path.join("../m.obj");
    std::fs::hard_link(dir.join("p.ies"), dir.join("hard-link.ies")).unwrap();
    let hard = dir.join("hard-link.ies");
    for output in [scene.clone(), dir.join("m.obj"), dir.join("m.mtl"), dir.join("p.ies"), dotted, hard] {
        let o = run(&["render", s(&scene), "-o", s(&output)]);
        assert_clean_error(&o, &["is the same file as the input"]);
    }
    let mut after = snapshot(&dir);
    after.retain(|(n, _)| n != "hard-link.ies");
    assert_eq!(before, after, "an input was changed");
    assert_no_temporary_files(&dir);
    // The probe's output may not be its input either.
    let rays = root().join("tests/data/reference-rays.json");
    let copy = write(&dir, "rays.json", &std::fs::read_to_string(&rays).unwrap());
    let o = run(&["probe", s(&copy), "-o", s(&copy)]);
    assert_clean_error(&o, &["is the same file as the input"]);
    assert_eq!(std::fs::read_to_string(&copy).unwrap(), std::fs::read_to_string(&rays).unwrap());
}

/// Item 2: a FIFO, a device node or a folder as the output is refused, never replaced; a
/// symbolic link is written through (the link stays, its target is replaced); a dangling link
/// is refused.
#[test]
fn outputs_that_are_not_regular_files() {
    let dir = scene_dir("out-special");
    let scene = dir.join("scene.toml");
    let fifo = dir.join("fifo.exr");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let o = run(&["render", s(&scene), "-o", s(&fifo)]);
    assert_clean_error(&o, &["not a regular file"]);
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo_like(), "the FIFO was replaced");
    let o = run(&["render", s(&scene), "-o", "/dev/null"]);
    assert_clean_error(&o, &["not a regular file"]);
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file(), "/dev/null was replaced by a regular file");
    let o = run(&["render", s(&scene), "-o", s(&dir)]);
    assert_clean_error(&o, &["is a folder"]);
    // A link to a file: the target gets the image, the link stays a link.
    let target = dir.join("target.exr");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.join("link.exr");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = run(&["render", s(&scene), "-o", s(&link)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert!(std::fs::read(&target).unwrap().len() > 100, "the link's target was not written");
    // A link to an input is the input.
    let to_scene = dir.join("scene-link.exr");
    std::os::unix::fs::symlink(&scene, &to_scene).unwrap();
    assert_clean_error(&run(&["render", s(&scene), "-o", s(&to_scene)]), &["same file as the input"]);
    let dangling = dir.join("dangling.exr");
    std::os::unix::fs::symlink(dir.join("nowhere/x.exr"), &dangling).unwrap();
    assert_clean_error(&run(&["render", s(&scene), "-o", s(&dangling)]), &["symbolic link"]);
    assert_no_temporary_files(&dir);
}

trait FifoLike {
    fn is_fifo_like(&self) -> bool;
}
impl FifoLike for std::fs::FileType {
    fn is_fifo_like(&self) -> bool {
        use std::os::unix::fs::FileTypeExt;
        self.is_fifo()
    }
}

/// Item 3: SIGINT or SIGTERM while the output is being written leaves no temporary file and
/// no output.
#[test]
fn a_signal_during_the_write_leaves_nothing_behind() {
    let dir = scene_dir("signal");
    // Large, and cheap to render (no fog, no lights): the EXR write takes about a second.
    let big = SCENE.replace("width = 32", "width = 4096").replace("height = 24", "height = 4096");
    let big = format!("{}{}", &big[..big.find("[medium]").unwrap()], &big[big.find("[[mesh]]").unwrap()..]);
    let scene = write(&dir, "big.toml", &big);
    let out = dir.join("out.exr");
    for signal in [libc::SIGTERM, libc::SIGINT] {
        let mut child = brume().args(["render", s(&scene), "-o", s(&out)]).spawn().unwrap();
        let start = std::time::Instant::now();
        // Wait until the EXR is being written (its temporary file is not empty), then signal.
        loop {
            let writing = std::fs::read_dir(&dir).unwrap().flatten().any(|e| {
                e.file_name().to_string_lossy().starts_with(".out.exr.tmp-") && e.metadata().map(|m| m.len() > 0).unwrap_or(false)
            });
            if writing {
                break;
            }
            assert!(child.try_wait().unwrap().is_none(), "the render ended before its temporary file was seen");
            assert!(start.elapsed().as_secs() < 300, "no temporary file appeared");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        unsafe { libc::kill(child.id() as i32, signal) };
        let status = child.wait().unwrap();
        assert!(!status.success(), "signal {signal}: the render succeeded");
        assert!(!out.exists(), "signal {signal}: an output was written");
        assert_no_temporary_files(&dir);
    }
}

/// Item 3, the table cache: a cache write that fails leaves no temporary file.
#[test]
fn a_failed_cache_write_leaves_no_temporary_file() {
    let dir = scene_dir("cache-fail");
    let scene = dir.join("scene.toml");
    let first = dir.join("cache-1");
    let o = run_env(&["render", s(&scene), "-o", s(&dir.join("a.exr"))], &[("BRUME_CACHE_DIR", s(&first))]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The same names as folders: every cache write's rename fails.
    let second = dir.join("cache-2");
    std::fs::create_dir(&second).unwrap();
    for e in std::fs::read_dir(&first).unwrap().flatten() {
        std::fs::create_dir(second.join(e.file_name())).unwrap();
        std::fs::write(second.join(e.file_name()).join("keep"), b"x").unwrap();
    }
    let o = run_env(&["render", s(&scene), "-o", s(&dir.join("b.exr"))], &[("BRUME_CACHE_DIR", s(&second))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot write the table cache"), "{}", stderr(&o));
    assert_no_temporary_files(&second);
}

/// Item 5 and the "16384²" error: a size past the device's limits names the keys, the limit
/// and the largest size that fits, before anything is built.
#[test]
fn an_image_past_the_devices_allocation_limit_is_a_clear_error() {
    let dir = scene_dir("huge");
    let huge = SCENE.replace("width = 32", "width = 16384").replace("height = 24", "height = 16384");
    let scene = write(&dir, "huge.toml", &huge);
    let out = dir.join("out.exr");
    let o = run(&["render", s(&scene), "-o", s(&out)]);
    assert_clean_error(&o, &["output.width × output.height", "largest image of this shape that fits is"]);
    assert!(!out.exists());
    assert_no_temporary_files(&dir);
}

/// Item 6: an IES ballast factor of -1 is an error naming the file and line.
#[test]
fn a_negative_ballast_factor_is_refused() {
    let dir = scene_dir("ballast");
    write(&dir, "p.ies", &IES.replace("1 1 10", "-1 1 10"));
    let o = run(&["render", s(&dir.join("scene.toml")), "-o", s(&dir.join("out.exr"))]);
    assert_clean_error(&o, &["p.ies:4", "ballast factor"]);
}

/// Item 8: scale-free vectors work at any finite magnitude (normalised in f64).
#[test]
fn directions_of_any_finite_magnitude_give_the_same_image() {
    let dir = scene_dir("magnitude");
    let out = |name: &str, text: &str| {
        let scene = write(&dir, &format!("{name}.toml"), text);
        let out = dir.join(format!("{name}.exr"));
        let o = run(&["render", s(&scene), "-o", s(&out)]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        brume_render::exr_io::read(&out).unwrap()
    };
    let plain = out("plain", SCENE);
    for (name, text) in [
        ("up-huge", SCENE.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 1e300, 0.0]")),
        ("up-tiny", SCENE.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 1e-300, 0.0]")),
        ("aim-huge", SCENE.replace("aim = [0.0, -1.0, 0.0]", "aim = [0.0, -1e300, 0.0]")),
    ] {
        let img = out(name, &text);
        assert_eq!(img.radiance, plain.radiance, "{name}: a different image");
    }
}

/// Item 9: magnitudes whose f32 form would overflow are refused with the key and the range.
#[test]
fn magnitudes_beyond_f32_are_refused_with_the_key() {
    let dir = scene_dir("f32-range");
    let cases: &[(&str, String, &[&str])] = &[
        (
            "far-light",
            SCENE.replace("position = [3.0, 5.0, -30.0]", "position = [3.0, 5.0, -1e19]"),
            &["far-light.toml:16", "light[0].position", "±1e7"],
        ),
        (
            "far-camera",
            SCENE.replace("position = [0.0, 1.2, 0.0]", "position = [1e30, 1.2, 0.0]"),
            &["far-camera.toml:6", "camera.position"],
        ),
        ("bright", SCENE.replace("intensity_cd = 5000.0", "intensity_cd = 1e300"), &["bright.toml:17", "light[0].intensity_cd", "1e12"]),
        ("thick", SCENE.replace("extinction = 0.03", "visibility_m = 1e-300"), &["thick.toml:12", "medium.visibility_m"]),
        ("dense", SCENE.replace("extinction = 0.03", "extinction = 1e300"), &["dense.toml:12", "medium.extinction", "limit"]),
        ("scale", SCENE.replace("aim = [0.0, -1.0, 0.0]", "aim = [0.0, -1.0, 0.0]\nscale = 1e300"), &["light[1].scale", "1e12"]),
    ];
    for (name, text, expected) in cases {
        let scene = write(&dir, &format!("{name}.toml"), text);
        let o = run(&["render", s(&scene), "-o", s(&dir.join("out.exr"))]);
        assert_clean_error(&o, expected);
    }
    let huge_vertex = write(&dir, "m.obj", &OBJ.replace("v 20 0 -1", "v 1e39 0 -1"));
    let o = run(&["render", s(&dir.join("scene.toml")), "-o", s(&dir.join("out.exr"))]);
    assert_clean_error(&o, &[s(&huge_vertex), ":4", "out of range"]);
    assert!(!dir.join("out.exr").exists());
}

/// The light at the eye: one clear error, the same for the GPU and `--reference`.
#[test]
fn a_light_at_the_eye_is_refused() {
    let dir = scene_dir("at-eye");
    let scene = write(&dir, "eye.toml", &SCENE.replace("position = [3.0, 5.0, -30.0]", "position = [0.0, 1.2, 0.0]"));
    for extra in [None, Some("--reference")] {
        let mut args = vec!["render", s(&scene), "-o", "/tmp/brume-never-written.exr"];
        args.extend(extra);
        assert_clean_error(&run(&args), &["light[0].position", "within 0.001 m of camera.position"]);
    }
}

/// Item 10: a comparison that compares nothing, or meets NaN, fails and says why.
#[test]
fn compare_fails_on_nothing_compared_and_on_nan() {
    let dir = scene_dir("compare-empty");
    let good = dir.join("good.exr");
    assert!(run(&["render", s(&dir.join("scene.toml")), "-o", s(&good)]).status.success());
    let image = brume_render::exr_io::read(&good).unwrap();
    let mut black = image.clone();
    black.radiance.iter_mut().for_each(|p| *p = [0.0; 3]);
    black.airlight.iter_mut().for_each(|p| *p = [0.0; 3]);
    black.surface.iter_mut().for_each(|p| *p = [0.0; 3]);
    let black_path = dir.join("black.exr");
    brume_render::exr_io::write(&black_path, &black).unwrap();
    let o = run(&["compare", s(&black_path), s(&black_path), "--max-rel", "1e-6"]);
    assert_clean_error(&o, &["no R, G, B sample was compared"]);
    let mut nan = image.clone();
    nan.radiance[5] = [f32::NAN; 3];
    let nan_path = dir.join("nan.exr");
    brume_render::exr_io::write(&nan_path, &nan).unwrap();
    assert_clean_error(&run(&["compare", s(&good), s(&nan_path), "--max-rel", "1e-6"]), &["nan.exr", "non-finite"]);
    assert_clean_error(&run(&["compare", s(&nan_path), s(&good)]), &["non-finite"]);
    assert_clean_error(&run(&["compare", s(&good), s(&good), "--max-rel", "nan"]), &["--max-rel NaN"]);
    assert!(run(&["compare", s(&good), s(&good), "--max-rel", "0"]).status.success());
}

/// Item 11: the probe rejects misspelt keys, and vectors of the wrong length are refused in
/// both the probe and scenes.
#[test]
fn misspelt_keys_and_long_vectors_are_refused() {
    let dir = scene_dir("keys");
    let ray = r#"{"origin": [0, 0, 0], "direction": [0, 0, 1], "distance": 50.0, "extinction": 0.05, "albedo": 1.0,
      "phase": {"model": "hg", "g": 0.7}, "light": {"kind": "point", "position": [2, 1, 20], "intensity_cd": 100.0}}"#;
    for (bad, expected) in [
        (ray.replace("\"albedo\"", "\"albdeo\""), "unknown key \"albdeo\""),
        (ray.replace("\"phase\"", "\"phaes\""), "unknown key \"phaes\""),
        (ray.replace("\"kind\"", "\"knd\""), "unknown key light.\"knd\""),
        (ray.replace("\"g\": 0.7", "\"g\": 0.7, \"colour\": 1"), "unknown key phase.\"colour\""),
        (ray.replace("[2, 1, 20]", "[2, 1, 20, 4]"), "light.position must be an array of three numbers"),
    ] {
        let input = write(&dir, "rays.json", &format!("{{\"rays\": [{bad}]}}"));
        let out = dir.join("out.json");
        assert_clean_error(&run(&["probe", s(&input), "-o", s(&out)]), &["ray 0", expected]);
        assert!(!out.exists());
    }
    for (text, expected) in [
        (
            SCENE.replace("look_at = [0.0, 1.0, -50.0]", "look_at = [0.0, 1.0, -50.0, 7.0]"),
            &["long.toml:7", "camera.look_at has 4 number(s)"],
        ),
        (
            SCENE.replace("aim = [0.0, -1.0, 0.0]", "aim = [0.0, -1.0, 0.0, 0, 0, 0, 0, 0, 0, 0]"),
            &["long.toml:23", "light[1].aim has 10 number(s)"],
        ),
        (SCENE.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 1.0]"), &["long.toml:8", "camera.up has 2 number(s)"]),
    ] {
        let scene = write(&dir, "long.toml", &text);
        assert_clean_error(&run(&["render", s(&scene), "-o", s(&dir.join("out.exr"))]), expected);
    }
}

/// Item 12: HG asymmetries beyond the range that meets the bound are refused with the range.
#[test]
fn hg_beyond_the_working_range_is_refused() {
    let dir = scene_dir("hg");
    for g in ["0.999", "0.9999", "-0.995"] {
        let scene = write(
            &dir,
            "hg.toml",
            &SCENE.replace("extinction = 0.03", &format!("extinction = 0.03\nphase = {{ model = \"hg\", g = {g} }}")),
        );
        let start = std::time::Instant::now();
        assert_clean_error(&run(&["render", s(&scene), "-o", s(&dir.join("out.exr"))]), &["hg.toml:13", "-0.99 to 0.99"]);
        assert!(start.elapsed().as_secs() < 30, "g = {g}: refused only after {:?}", start.elapsed());
    }
}

/// Item 13: MTL lines are read by brume: `Kd 0.5` is grey, and each malformed line is an error
/// naming the MTL and its line.
#[test]
fn mtl_lines_one_by_one() {
    let dir = scene_dir("mtl");
    let scene = dir.join("scene.toml");
    let grey3 = dir.join("grey3.exr");
    write(&dir, "m.mtl", "newmtl grey\nKd 0.4 0.4 0.4\n");
    assert!(run(&["render", s(&scene), "-o", s(&grey3)]).status.success());
    write(&dir, "m.mtl", "# one value means grey\nnewmtl grey\nKd 0.4\nKs 0.1 0.1 0.1\nillum 2\n");
    let grey1 = dir.join("grey1.exr");
    let o = run(&["render", s(&scene), "-o", s(&grey1)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(brume_render::exr_io::read(&grey1).unwrap().radiance, brume_render::exr_io::read(&grey3).unwrap().radiance);
    for (mtl, line, expected) in [
        ("newmtl grey\nKd\n", 2, "give one number"),
        ("newmtl grey\nKd 0.1 0.2\n", 2, "give one number"),
        ("newmtl grey\nKd 0.1 0.2 0.3 0.4\n", 2, "give one number"),
        ("newmtl grey\nKd x y z\n", 2, "in [0, 1]"),
        ("newmtl grey\nKd 0.2 0.2 2\n", 2, "in [0, 1]"),
        ("newmtl grey\n\nKd -1\n", 3, "in [0, 1]"),
        ("newmtl grey\nKd nan\n", 2, "in [0, 1]"),
        ("Kd 0.5\nnewmtl grey\n", 1, "before any newmtl"),
        ("newmtl\nKd 0.5\n", 1, "needs a material name"),
    ] {
        write(&dir, "m.mtl", mtl);
        let o = run(&["render", s(&scene), "-o", s(&dir.join("out.exr"))]);
        assert_clean_error(&o, &[&format!("m.mtl:{line}"), expected, "m.obj"]);
    }
    std::fs::remove_file(dir.join("m.mtl")).unwrap();
    assert_clean_error(&run(&["render", s(&scene), "-o", s(&dir.join("out.exr"))]), &["m.mtl", "cannot read", "m.obj:1"]);
}

/// Item 14: a closed stdout ends brume quietly, as command-line tools do (no panic, no 101).
#[test]
fn a_closed_pipe_does_not_panic() {
    let dir = scene_dir("pipe");
    let good = dir.join("good.exr");
    assert!(run(&["render", s(&dir.join("scene.toml")), "-o", s(&good)]).status.success());
    let mut child = brume()
        .args(["compare", s(&good), s(&good)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before brume prints
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert!(!e.contains("panicked"), "{e}");
    assert_ne!(o.status.code(), Some(101), "{e}");
}

/// The "unclear errors" of the issue.
#[test]
fn unclear_errors_are_clear() {
    let dir = scene_dir("unclear");
    let scene = dir.join("scene.toml");
    let out = dir.join("out.exr");
    // A folder, a FIFO or a link loop as a mesh or profile.
    std::fs::create_dir(dir.join("folder.obj")).unwrap();
    let text = SCENE.replace("obj = \"m.obj\"", "obj = \"folder.obj\"");
    assert_clean_error(&run(&["render", s(&write(&dir, "a.toml", &text)), "-o", s(&out)]), &["mesh[0].obj", "is a folder"]);
    assert!(std::process::Command::new("mkfifo").arg(dir.join("fifo.ies")).status().unwrap().success());
    let text = SCENE.replace("profile = \"p.ies\"", "profile = \"fifo.ies\"");
    assert_clean_error(&run(&["render", s(&write(&dir, "b.toml", &text)), "-o", s(&out)]), &["light[1].profile", "not a regular file"]);
    std::os::unix::fs::symlink(dir.join("loop.ies"), dir.join("loop.ies")).unwrap();
    let text = SCENE.replace("profile = \"p.ies\"", "profile = \"loop.ies\"");
    assert_clean_error(&run(&["render", s(&write(&dir, "c.toml", &text)), "-o", s(&out)]), &["light[1].profile", "cannot be opened"]);
    // An OBJ with a byte-order mark reads as without one.
    write(&dir, "m.obj", &format!("\u{feff}{OBJ}"));
    assert!(run(&["render", s(&scene), "-o", s(&out)]).status.success());
    // Empty OBJ, no faces, an unknown material: accepted, with a warning.
    for (obj, warning) in
        [("", "no faces"), ("v 0 0 -1\nv 1 0 -1\nv 0 1 -1\n", "no faces"), (&*OBJ.replace("usemtl grey", "usemtl gray"), "usemtl \"gray\"")]
    {
        write(&dir, "m.obj", obj);
        let o = run(&["render", s(&scene), "-o", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains(warning), "no warning {warning:?}: {}", stderr(&o));
    }
    write(&dir, "m.obj", OBJ);
    // A 250-byte output name works.
    let long = dir.join(format!("{}.exr", "n".repeat(246)));
    let o = run(&["render", s(&scene), "-o", s(&long)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(long.is_file());
    assert_no_temporary_files(&dir);
    // Environment values: yes is understood, anything else is an error; OFF turns the cache off.
    assert!(run_env(&["render", s(&scene), "-o", s(&out)], &[("BRUME_VALIDATION", "yes")]).status.success());
    assert_clean_error(&run_env(&["render", s(&scene), "-o", s(&out)], &[("BRUME_VALIDATION", "maybe")]), &["BRUME_VALIDATION=\"maybe\""]);
    let cwd = temp_dir("unclear-cwd");
    let o = brume().current_dir(&cwd).env("BRUME_CACHE_DIR", "OFF").args(["render", s(&scene), "-o", s(&out)]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!cwd.join("OFF").exists(), "BRUME_CACHE_DIR=OFF made a folder");
    // A read error prints its cause once.
    let o = run(&["render", s(&dir.join("none.toml")), "-o", s(&out)]);
    assert_clean_error(&o, &["none.toml: cannot read"]);
    assert_eq!(stderr(&o).matches("No such file").count(), 1, "{}", stderr(&o));
    // A usage error exits 2, as the README says.
    assert_eq!(run(&["render"]).status.code(), Some(2));
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.contains("2 for a command-line usage error"), "the README does not say what a usage error exits with");
    // A medium with albedo only is not silently clear air.
    let text = SCENE.replace("extinction = 0.03", "albedo = 0.9");
    assert_clean_error(&run(&["render", s(&write(&dir, "d.toml", &text)), "-o", s(&out)]), &["d.toml:12", "no extinction"]);
}

/// Item 4: a web finer than 0.25° (2251 γ angles, 0.08° apart) is walked to the end of every
/// arc: the cell walk's cap (a fixed 1024 pieces) ended it early and dropped light silently.
#[test]
fn a_web_finer_than_a_quarter_degree_matches_the_integrator() {
    let dir = temp_dir("fine-web");
    let gamma: Vec<String> = (0..=2250).map(|k| format!("{}", k as f64 * 0.08)).collect();
    let cd: Vec<String> = (0..=2250).map(|k| format!("{:.3}", 1000.0 + 600.0 * (k as f64 * 0.08 * 0.2).to_radians().sin())).collect();
    let ies =
        format!("IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 {} 1 1 2 0 0 0\n1 1 10\n{}\n0\n{}\n", gamma.len(), gamma.join(" "), cd.join(" "));
    write(&dir, "fine.ies", &ies);
    let scene_text = r#"[output]
width = 48
height = 32
layers = ["airlight"]
[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -10.0]
vfov_deg = 60.0
[medium]
extinction = 0.05
[[light]]
kind = "profile"
profile = "fine.ies"
position = [1.5, 0.5, -12.0]
aim = [1.0, 0.2, 0.0]
"#;
    let scene = brume_render::Scene::load(&write(&dir, "fine.toml", scene_text)).unwrap();
    let state = brume_render::FrameState::of_scene(&scene);
    let cpu = brume_reference::reference::render(&scene, &state, &|| {});
    // The default method: right.
    let mut renderer = brume_render::Renderer::new(&scene, &options()).unwrap();
    let (_, c) = gpu_against_image(&mut renderer, &state, &cpu, "fine web, table");
    assert_layers_within_1e_3(&c, "fine web, table", &["RGB", "airlight"]);
    // The cell walk: right, or (on lavapipe, whose loops stop silently after 65535 iterations in
    // all per invocation) an error. Never a wrong image: before, 18 % of the pixels were 0.
    let options = brume_render::RendererOptions { method: "cells".parse().unwrap(), ..options() };
    let mut renderer = brume_render::Renderer::new(&scene, &options).unwrap();
    match renderer.render(&state) {
        Ok((gpu, _)) => {
            let c = brume_reference::compare::compare(&gpu, &cpu).unwrap();
            assert_layers_within_1e_3(&c, "fine web, cells", &["RGB", "airlight"]);
        }
        Err(e) => {
            println!("cells: {e}");
            assert!(e.to_string().contains("65535") && e.to_string().contains("--method table"), "{e}");
            let info = renderer.context().info();
            assert!(info.name.contains("llvmpipe"), "only lavapipe has a loop budget, not {}", info.name);
        }
    }
    // The command line: exit 1 and no output for the cell walk, or an image within the bound.
    let out = dir.join("cells.exr");
    let o = brume()
        .args(["render", dir.join("fine.toml").to_str().unwrap(), "-o", out.to_str().unwrap(), "--method", "cells"])
        .output()
        .unwrap();
    assert!(o.status.success() || (o.status.code() == Some(1) && !out.exists()), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Scenes the property test (`tests/render_property.rs`) found, each against the integrator
/// with the methods that meet the bound there. Before their fixes: the slice tables 7.8e-2 off
/// on `behind-eye` (a lamp behind the eye, looked away from: the whole arc in the end region,
/// now walked), the slice tables 0.16 off on `dense-coarse` (σt = 1: rays whose γ rows disagree
/// now walked) and the cell walk 0.42 there (pieces now at most one attenuation length), and
/// the cell walk 2.4e-3 on `quadrant-coarse` (45° planes, one cone: pieces now at most
/// 0.1 rad), and the slice tables 2.5e-3 on `slices-seam` (a lamp behind the eye: the end
/// table's rows too far apart in γ there, now 256 rows instead of 128: 4.3e-4), and the slice
/// tables 0.17 on `antipode-in-view` (a lamp behind the eye with the point opposite it in view:
/// the tables' γ range, taken from the image's border, stopped short of π), and 4.6e-3 and
/// 2.2e-3 on `dense-behind` and `dense-behind-2` (σt = 1, a lamp behind the eye: the end
/// table's γ rows differ by a factor of 2 or more: the body now runs on to where the kernel has
/// died out), and 7.7e-3 on `corner-lit` (a type A web lit in one corner only, σt = 0.1: far
/// along the ray the kernel changes by a quarter from one γ row to the next, and a piece past
/// the eye blended the rows' integrals linearly; each row's is now scaled by the ratio of the
/// ray's kernel to the row's first) and 0.67 on `dense-far` (σt = 1, a lamp 27 m to the side:
/// the kernel falls by several e-folds over one panel where a piece begins, and such rays are
/// now walked), and 1.4e-3 on `coarse-sphere` (a coarse type C web: a piece from the eye
/// blended the mean's numerator and denominator between γ rows apart; now the rows' means), and
/// 4.0e-3 on `end-window` (a coarse type A web seen only near the rays' ends: slices 16 %
/// apart blended, now walked at 10 %; and the end table's γ rows, 10 % apart, blended linearly
/// where the kernel changes like an exponential: 1.3e-3, now blended geometrically). Found
/// apart from the property test: 1.9e-3 on `oncoming-low-beam` (an oncoming car's low beams,
/// sky rays along their cut-off plane: the slices' cells there stopped near the last level's
/// gate, and their rays are now walked where the slices are 2 % apart, not 5 %), and 1.5e-3 on
/// `high-beams-sky` (a sky ray 7 mm from a high beam, all of whose light lies in the end
/// region: its last end cell, narrower than the tables' fine step, is now read from the web).
#[test]
fn scenes_the_property_test_found_match_the_integrator() {
    for (name, methods) in [
        ("found/behind-eye.toml", &["table", "cells"][..]),
        ("found/dense-coarse.toml", &["table", "cells"][..]),
        ("found/quadrant-coarse.toml", &["table", "cells"][..]),
        ("found/slices-seam.toml", &["table", "cells"][..]),
        ("found/antipode-in-view.toml", &["table", "cells"][..]),
        ("found/corner-lit.toml", &["table", "cells"][..]),
        ("found/dense-far.toml", &["table", "cells"][..]),
        ("found/dense-behind.toml", &["table", "cells"][..]),
        ("found/dense-behind-2.toml", &["table", "cells"][..]),
        ("found/coarse-sphere.toml", &["table", "cells"][..]),
        ("found/end-window.toml", &["table", "cells"][..]),
        ("found/oncoming-low-beam.toml", &["table", "cells"][..]),
        ("found/high-beams-sky.toml", &["table", "cells"][..]),
    ] {
        let scene = scene(name);
        let state = brume_render::FrameState::of_scene(&scene);
        let cpu = brume_reference::reference::render(&scene, &state, &|| {});
        for method in methods {
            let options = brume_render::RendererOptions { method: method.parse().unwrap(), ..options() };
            let mut renderer = brume_render::Renderer::new(&scene, &options).unwrap();
            let (_, c) = gpu_against_image(&mut renderer, &state, &cpu, &format!("{name}, {method}"));
            let l = c.layer("RGB").unwrap();
            eprintln!("{name}, {method}: max relative error {:.3e}", l.max);
            assert!(l.max < 1e-3, "{name}, {method}: max relative error {:.3e}", l.max);
        }
    }
}

/// lavapipe's shared loop budget (65535 iterations per invocation, all loops together) is
/// detected for any method, not only the cell walk: 80 point lights marched in 1024 steps each
/// run past it. Before, such pixels came out wrong with exit 0.
#[test]
fn running_out_of_lavapipes_loop_budget_is_an_error() {
    let dir = temp_dir("loop-budget");
    let mut text = String::from(
        "[output]\nwidth = 16\nheight = 8\n[camera]\nposition = [0.0, 1.2, 0.0]\nlook_at = [0.0, 1.0, -50.0]\nvfov_deg = 45.0\n[medium]\nextinction = 0.03\n",
    );
    for k in 0..80 {
        text += &format!("[[light]]\nkind = \"point\"\nposition = [{}, 5.0, {}]\nintensity_cd = 1000.0\n", k % 5 - 2, -5 - 3 * k);
    }
    let scene = brume_render::Scene::load(&write(&dir, "many.toml", &text)).unwrap();
    let options = brume_render::RendererOptions { method: "march:1024".parse().unwrap(), ..options() };
    let mut renderer = brume_render::Renderer::new(&scene, &options).unwrap();
    let result = renderer.render(&brume_render::FrameState::of_scene(&scene));
    if renderer.context().info().name.contains("llvmpipe") {
        let e = result.err().expect("lavapipe cannot finish these pixels").to_string();
        assert!(e.contains("128 pixel(s)") && e.contains("65535"), "{e}");
    } else {
        assert!(result.is_ok(), "a GPU has no loop budget");
    }
}

/// `brume report` records a variant that cannot finish a scene (lavapipe's loop budget: 80
/// point lights marched in 1024 steps) and goes on with the others, instead of stopping with no
/// report at all (the profile report stopped so on the demo scene's `march:256`).
#[test]
fn the_report_records_a_variant_that_cannot_finish() {
    let dir = temp_dir("report-unfinished");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let mut text = String::from(
        "[output]\nwidth = 16\nheight = 8\n[camera]\nposition = [0.0, 1.2, 0.0]\nlook_at = [0.0, 1.0, -50.0]\nvfov_deg = 45.0\n[medium]\nextinction = 0.03\n",
    );
    for k in 0..80 {
        text += &format!("[[light]]\nkind = \"point\"\nposition = [{}, 5.0, {}]\nintensity_cd = 1000.0\n", k % 5 - 2, -5 - 3 * k);
    }
    write(&scenes, "many.toml", &text);
    let out = dir.join("out");
    let o = brume()
        .args(["report", "--only", "points", "--frames", "1", "--scenes", scenes.to_str().unwrap(), "--output", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("error-vs-runtime.md")).unwrap();
    assert!(md.contains("| `table` |"), "the variants that finish are reported:\n{md}");
    if md.contains("llvmpipe") {
        assert!(md.contains("| `march:1024` | did not finish"), "{md}");
    }
}
