//! Issue 12: `brume capture` along a recorded drive.

mod common;
use common::*;
use std::path::Path;

const IES: &str = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n1000 800 100\n";

/// A scene with a point light and a profile light; `{cam}`, `{look}`, `{p0}`, `{p1}`, `{aim1}`,
/// `{vis}`, `{cd0}` are filled in per frame for the `brume render` twin of a captured frame.
const TEMPLATE: &str = r#"[output]
width = 32
height = 24
[camera]
position = {cam}
look_at = {look}
vfov_deg = 50.0
[medium]
visibility_m = {vis}
phase = { model = "hg", g = 0.6 }
[[light]]
kind = "point"
position = {p0}
intensity_cd = {cd0}
[[light]]
kind = "profile"
profile = "p.ies"
position = {p1}
aim = {aim1}
"#;

fn v3(v: [f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

struct Row {
    t: f64,
    cam: [f64; 3],
    look: [f64; 3],
    vis: f64,
    p0: [f64; 3],
    scale0: f64,
    p1: [f64; 3],
    aim1: [f64; 3],
}

fn rows() -> Vec<Row> {
    (0..3)
        .map(|k| {
            let t = k as f64 * 0.5;
            let z = -4.0 * t;
            Row {
                t,
                cam: [0.0, 1.2, z],
                look: [0.3 * t, 1.0, z - 40.0],
                vis: 120.0 - 30.0 * t,
                p0: [2.0, 4.0, z - 20.0],
                scale0: 1.0 + t,
                p1: [-1.0, 3.0, z - 12.0],
                aim1: [0.2 * t, -1.0, -0.3],
            }
        })
        .collect()
}

fn scene_text(r: &Row, base_cd: f64) -> String {
    TEMPLATE
        .replace("{cam}", &v3(r.cam))
        .replace("{look}", &v3(r.look))
        .replace("{vis}", &format!("{:?}", r.vis))
        .replace("{p0}", &v3(r.p0))
        .replace("{cd0}", &format!("{:?}", base_cd * r.scale0))
        .replace("{p1}", &v3(r.p1))
        .replace("{aim1}", &v3(r.aim1))
}

fn csv(rows: &[Row]) -> String {
    let mut s = "time_s,cam_x,cam_y,cam_z,look_x,look_y,look_z,visibility_m,light0_x,light0_y,light0_z,light0_scale,light1_x,light1_y,light1_z,light1_aim_x,light1_aim_y,light1_aim_z\n".to_string();
    for r in rows {
        let f = |v: [f64; 3]| format!("{:?},{:?},{:?}", v[0], v[1], v[2]);
        s += &format!("{:?},{},{},{:?},{},{:?},{},{}\n", r.t, f(r.cam), f(r.look), r.vis, f(r.p0), r.scale0, f(r.p1), f(r.aim1));
    }
    s
}

fn setup(name: &str) -> common::TempDir {
    let dir = temp_dir(name);
    write(&dir, "p.ies", IES);
    let rows = rows();
    write(
        &dir,
        "scene.toml",
        &scene_text(&rows[0], 5000.0).replace(&format!("intensity_cd = {:?}", 5000.0 * rows[0].scale0), "intensity_cd = 5000.0"),
    );
    write(&dir, "drive.csv", &csv(&rows));
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `brume capture` of the folder's scene and drive to `pattern`, with `extra` arguments.
fn capture(dir: &Path, pattern: &Path, extra: &[&str]) -> std::process::Command {
    let mut cmd = brume();
    cmd.args(["capture", s(&dir.join("scene.toml")), "--trajectory", s(&dir.join("drive.csv")), "-o", s(pattern)]).args(extra);
    cmd
}

/// Each captured frame equals `brume render` of the scene with that frame's camera, lights and
/// fog written into it, within 1e-5.
#[test]
fn a_capture_equals_rendering_each_frame_alone() {
    let dir = setup("capture-equal");
    let pattern = dir.join("out/frame_###.exr");
    let o = brume()
        .args(["capture", s(&dir.join("scene.toml")), "--trajectory", s(&dir.join("drive.csv")), "-o", s(&pattern)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (k, r) in rows().iter().enumerate() {
        let single = write(&dir, &format!("frame{k}.toml"), &scene_text(r, 5000.0));
        let alone = dir.join(format!("alone{k}.exr"));
        let o = brume().args(["render", s(&single), "-o", s(&alone)]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let a = brume_render::exr_io::read(&dir.join(format!("out/frame_{k:03}.exr"))).unwrap();
        let b = brume_render::exr_io::read(&alone).unwrap();
        let c = brume_reference::compare::compare(&a, &b).unwrap();
        for l in &c.layers {
            assert!(l.max <= 1e-5, "frame {k}, {}: {:.3e}", l.layer, l.max);
        }
        assert!(c.layer("RGB").unwrap().samples > 0);
    }
}

/// The header holds the camera, the time, the frame and the fog, read back with the exr crate.
#[test]
fn every_frame_header_holds_its_camera_and_time() {
    let dir = setup("capture-headers");
    let pattern = dir.join("f_%04d.exr");
    let o = capture(&dir, &pattern, &["--fps", "4", "--compression", "piz"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 0 to 1 s at 4 fps: 5 frames.
    assert!(dir.join("f_0004.exr").is_file() && !dir.join("f_0005.exr").exists());
    let meta = exr::meta::MetaData::read_from_file(dir.join("f_0002.exr"), false).unwrap();
    let h = &meta.headers[0];
    let other = |k: &str| h.own_attributes.other.get(&exr::prelude::Text::from(k)).cloned();
    use exr::meta::attribute::AttributeValue as A;
    assert_eq!(other("brume.frame"), Some(A::I32(2)));
    assert_eq!(other("brume.time_s"), Some(A::F32(0.5)));
    assert_eq!(other("brume.visibility_m"), Some(A::F32(105.0)), "visibility interpolated at 0.5 s: 120 - 30 × 0.5");
    assert_eq!(other("brume.method"), Some(A::Text("table".into())));
    assert_eq!(h.own_attributes.frames_per_second, Some((4000, 1000)));
    assert_eq!(h.compression, exr::prelude::Compression::PIZ);
    // worldToCamera (row vectors) takes the eye to the origin and look_at onto -z.
    let m = h.own_attributes.world_to_camera.expect("worldToCamera");
    let apply = |p: [f64; 3]| -> [f64; 3] {
        let mut out = [0.0; 3];
        for (j, o) in out.iter_mut().enumerate() {
            *o = p[0] * m[j] as f64 + p[1] * m[4 + j] as f64 + p[2] * m[8 + j] as f64 + m[12 + j] as f64;
        }
        out
    };
    // At 0.5 s (row 1 exactly): cam (0, 1.2, -2), look (0.15, 1, -42).
    let eye = apply([0.0, 1.2, -2.0]);
    assert!(eye.iter().all(|c| c.abs() < 1e-5), "{eye:?}");
    let look = apply([0.15, 1.0, -42.0]);
    assert!(look[0].abs() < 1e-4 && look[1].abs() < 1e-4 && look[2] < -39.0, "{look:?}");
    assert!(h.own_attributes.world_to_normalized_device.is_some());
}

/// --fps interpolation on hand-computed frames: linear in every column, aims normalised after.
#[test]
fn fps_frames_are_interpolated_linearly() {
    let dir = temp_dir("capture-fps");
    write(&dir, "p.ies", IES);
    let scene = brume_render::Scene::parse(&dir.join("s.toml"), &scene_text(&rows()[0], 5000.0)).unwrap();
    let csv_path = write(
        &dir,
        "d.csv",
        "time_s,cam_x,cam_y,cam_z,look_x,look_y,look_z,light1_aim_x,light1_aim_y,light1_aim_z,light0_scale\n\
         1.0,0,1,0,0,1,-10,1,0,0,1\n\
         2.0,4,1,-8,0,1,-20,0,0,-1,3\n",
    );
    let t = brume_cli::trajectory::Trajectory::load(&csv_path, &scene).unwrap();
    let frames = t.frames(&scene, Some(4.0)).unwrap();
    assert_eq!(frames.len(), 5);
    let f = &frames[1]; // t = 1.25, a quarter of the way
    assert_eq!(f.time_s, 1.25);
    assert_eq!(f.state.camera.position, [1.0, 1.0, -2.0]);
    assert_eq!(f.state.camera.look_at, [0.0, 1.0, -12.5]);
    assert_eq!(f.state.lights[0].intensity, [5000.0 * 1.5; 3]);
    let brume_render::scene::Emitter::Profile { frame, .. } = &f.state.lights[1].emitter else { panic!() };
    // (1, 0, 0) → (0, 0, -1) a quarter of the way: (0.75, 0, -0.25), normalised.
    let n = (0.75f64 * 0.75 + 0.25 * 0.25).sqrt();
    for (a, b) in frame.aim.iter().zip([0.75 / n, 0.0, -0.25 / n]) {
        assert!((a - b).abs() < 1e-12, "{:?}", frame.aim);
    }
    assert_eq!(frames[4].time_s, 2.0);
    // Without --fps: one frame per row.
    assert_eq!(t.frames(&scene, None).unwrap().len(), 2);
}

/// Bad drives: an error naming the line and column, nothing written.
#[test]
fn bad_drives_name_the_row_and_column() {
    let dir = setup("capture-bad");
    let good = csv(&rows());
    let header = good.lines().next().unwrap().to_string();
    let cases: Vec<(String, &[&str])> = vec![
        (good.replacen(",-0.3\n", "\n", 1), &["drive.csv:2", "17 value(s) where the header has 18 columns"]),
        (good.replacen(",look_z", "", 1).lines().next().unwrap().to_string() + "\n", &["drive.csv:1", "look_z is missing"]),
        (good.replacen("1.2,", "one,", 2), &["drive.csv:2", "column cam_y", "\"one\" is not a number"]),
        (good.replacen("0.5,", "0.0,", 1), &["drive.csv:3", "column time_s", "times must increase"]),
        (good.replace("light1_", "light7_"), &["drive.csv:1", "light7_x", "the scene has 2 light(s)"]),
        (good.replace("light1_aim", "light0_aim"), &["drive.csv:1", "light0 is a point light"]),
        (good.replacen("1.2,", "NaN,", 1), &["drive.csv:2", "column cam_y", "not finite"]),
        (String::new(), &["drive.csv", "empty"]),
        (header.clone() + "\n", &["drive.csv", "no data rows"]),
        (good.replace("time_s", "time_s,speed"), &["drive.csv:1", "unknown column(s) [\"speed\"]"]),
    ];
    for (text, expected) in cases {
        write(&dir, "drive.csv", &text);
        let out = dir.join("bad");
        let o = brume()
            .args(["capture", s(&dir.join("scene.toml")), "--trajectory", s(&dir.join("drive.csv")), "-o", s(&out.join("f_##.exr"))])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{text}\n{e}");
        for x in expected {
            assert!(e.contains(x), "stderr lacks {x:?}:\n{e}");
        }
        assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 0, "something was written");
    }
    let o = brume()
        .args(["capture", s(&dir.join("scene.toml")), "--trajectory", s(&dir.join("drive.csv")), "-o", s(&dir.join("f.exr"))])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs ####"));
}

/// Waits until a running capture has written `frame` (it must still be running then).
fn wait_for(child: &mut std::process::Child, frame: &Path) {
    let start = std::time::Instant::now();
    while !frame.exists() {
        assert!(child.try_wait().unwrap().is_none(), "the capture ended before {} appeared", frame.display());
        assert!(start.elapsed().as_secs() < 300, "{} did not appear", frame.display());
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// A capture killed part-way leaves only complete frames; the rerun renders the rest and keeps
/// the frames that were there (not rewritten).
#[test]
fn an_interrupted_capture_resumes() {
    let dir = setup("capture-resume");
    let out = dir.join("seq");
    let args = |extra: &[&str]| {
        let mut a = vec!["capture".to_string(), s(&dir.join("scene.toml")).into(), "--trajectory".into(), s(&dir.join("drive.csv")).into()];
        a.extend(["-o".into(), s(&out.join("f_####.exr")).into(), "--fps".into(), "8".into()]);
        a.extend(extra.iter().map(|x| x.to_string()));
        a
    };
    let mut child = brume().args(args(&[])).spawn().unwrap();
    wait_for(&mut child, &out.join("f_0001.exr"));
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    child.wait().unwrap();
    let names = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    let before = names(&out);
    // Killed with SIGKILL nothing can clean up: a temporary file may remain (the rerun removes
    // it), but never a frame under its final name that is not complete.
    for n in before.iter().filter(|n| !n.contains(".tmp-")) {
        let k: usize = n[2..6].parse().unwrap();
        assert!(brume_cli::capture::is_complete_frame(&out.join(n), k), "{n} is not complete");
    }
    let kept: Vec<(String, std::time::SystemTime)> = before
        .iter()
        .filter(|n| !n.contains(".tmp-"))
        .map(|n| (n.clone(), std::fs::metadata(out.join(n)).unwrap().modified().unwrap()))
        .collect();
    let o = brume().args(args(&[])).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains(&format!("{} kept from an earlier run", kept.len())), "{stdout}");
    for (n, t) in &kept {
        assert_eq!(&std::fs::metadata(out.join(n)).unwrap().modified().unwrap(), t, "{n} was rewritten");
    }
    let after = names(&out);
    assert_eq!(after.len(), 9, "{after:?}"); // 0 to 1 s at 8 fps, and no temporary file left
                                             // --overwrite renders everything again.
    let o = brume().args(args(&["--overwrite"])).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("9 written, 0 kept"), "{}", String::from_utf8_lossy(&o.stdout));
}

/// `--reference` captures the drive with the f64 CPU integrator; the device's capture is
/// within 1e-3 of it on every frame.
#[test]
fn a_reference_capture_matches_the_device_capture() {
    let dir = setup("capture-reference");
    let (scene, drive) = (dir.join("scene.toml"), dir.join("drive.csv"));
    let run = |pattern: &Path, extra: &[&str]| {
        let mut a = vec!["capture", s(&scene), "--trajectory", s(&drive), "-o", s(pattern)];
        a.extend(extra);
        let o = brume().args(&a).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&dir.join("gpu/f_##.exr"), &[]);
    run(&dir.join("cpu/f_##.exr"), &["--reference"]);
    for k in 0..3 {
        let gpu = brume_render::exr_io::read(&dir.join(format!("gpu/f_{k:02}.exr"))).unwrap();
        let cpu = brume_render::exr_io::read(&dir.join(format!("cpu/f_{k:02}.exr"))).unwrap();
        let c = brume_reference::compare::compare(&gpu, &cpu).unwrap();
        let l = c.layer("RGB").unwrap();
        assert!(l.samples > 0 && l.max < 1e-3, "frame {k}: {:.3e}", l.max);
    }
    let meta = exr::meta::MetaData::read_from_file(dir.join("cpu/f_01.exr"), false).unwrap();
    let method = meta.headers[0].own_attributes.other.get(&exr::prelude::Text::from("brume.method")).cloned();
    assert_eq!(method, Some(exr::meta::attribute::AttributeValue::Text("reference".into())));
}

/// Ctrl-C during a capture: the temporary files go, the complete frames stay, and brume says
/// how far it got.
#[test]
fn ctrl_c_says_how_far_the_capture_got() {
    let dir = setup("capture-ctrl-c");
    let out = dir.join("seq");
    let mut child = capture(&dir, &out.join("f_####.exr"), &["--fps", "8"]).stderr(std::process::Stdio::piped()).spawn().unwrap();
    wait_for(&mut child, &out.join("f_0000.exr"));
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.contains("of 9 frames are complete and kept"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().flatten().filter(|f| f.file_name().to_string_lossy().contains(".tmp-")).collect();
    assert!(left.is_empty(), "{left:?}");
}
