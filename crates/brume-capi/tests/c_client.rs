//! The C ABI from C: the header agrees with the library's exports, and `examples/c/orbit.c`,
//! compiled with the system C compiler against `include/brume.h` and `libbrume.so`, renders
//! frames that equal `brume render` for the same state, and gets clean errors for bad calls.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `brume_*` functions a text declares (C) or exports (Rust).
fn functions(text: &str, marker: &str) -> Vec<String> {
    let mut names: Vec<String> = text
        .lines()
        .filter(|l| l.contains(marker))
        .filter_map(|l| l.split("brume_").nth(1).map(|rest| format!("brume_{}", rest.split('(').next().unwrap_or(""))))
        .collect();
    names.sort();
    names.dedup();
    names
}

#[test]
fn the_header_declares_exactly_the_exported_functions() {
    let header = std::fs::read_to_string(root().join("crates/brume-capi/include/brume.h")).unwrap();
    let lib = std::fs::read_to_string(root().join("crates/brume-capi/src/lib.rs")).unwrap();
    let declared: Vec<String> = functions(&header, "(").into_iter().filter(|n| !n.contains(' ')).collect();
    let exported = functions(&lib, "extern \"C\" fn brume_");
    assert!(!exported.is_empty());
    assert_eq!(declared, exported, "include/brume.h is out of date with src/lib.rs");
}

/// Builds libbrume.so (cargo test builds no cdylib) in its own target folder, so as not to wait
/// for the lock of the one running this test.
fn library() -> PathBuf {
    let target = root().join("target/capi-test");
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "-p", "brume-capi", "--target-dir"])
        .arg(&target)
        .current_dir(root())
        .status()
        .expect("run cargo");
    assert!(status.success(), "cargo build -p brume-capi failed");
    target.join("release")
}

#[test]
fn a_c_client_renders_what_brume_render_writes() {
    let lib = library();
    let dir = std::env::temp_dir().join(format!("brume-capi-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("orbit");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .arg(root().join("examples/c/orbit.c"))
        .arg("-I")
        .arg(root().join("crates/brume-capi/include"))
        .arg("-L")
        .arg(&lib)
        .args(["-lbrume", "-lm", "-o"])
        .arg(&exe)
        .status()
        .expect("run the C compiler");
    assert!(status.success(), "{cc} failed to compile examples/c/orbit.c");
    let scene = root().join("tests/scenes/light-ahead.toml");
    let out =
        Command::new(&exe).arg(&scene).arg(dir.join("frame")).env("LD_LIBRARY_PATH", &lib).env("BRUME_VALIDATION", "1").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the C client failed");
    assert_eq!(stdout.matches("ok: ").count(), 16, "every bad call is an error with a message");
    assert!(stdout.contains("asynchronous frames equal synchronous ones"));
    // Frame 2's state written into the scene (the C client's f32 values, as f64) and rendered as
    // `brume render` does gives the same R, G, B.
    let text = std::fs::read_to_string(&scene).unwrap();
    let y = format!("{:?}", 1.2f32 as f64);
    let meshes = root().join("assets/meshes");
    let frame2 = text
        .replace("position = [0.0, 1.2, 0.0]", &format!("position = [0.0, {y}, -4.0]"))
        .replace("look_at = [0.0, 1.0, -50.0]", "look_at = [0.0, 1.0, -54.0]")
        .replace("extinction = 0.03", "visibility_m = 60.0")
        .replace("position = [3.0, 5.0, -30.0]", "position = [3.0, 5.0, -22.0]")
        .replace("intensity_cd = 5000.0", "intensity_cd = 15000.0")
        .replace("../../assets/meshes", meshes.to_str().unwrap());
    let path = dir.join("frame2.toml");
    std::fs::write(&path, &frame2).unwrap();
    let scene = brume_render::Scene::load(&path).unwrap();
    let options = brume_render::RendererOptions { context: brume_vk::ContextOptions::validated(), ..Default::default() };
    let mut renderer = brume_render::Renderer::new(&scene, &options).unwrap();
    let (image, _) = renderer.render(&brume_render::FrameState::of_scene(&scene)).unwrap();
    let pfm = std::fs::read(dir.join("frame_2.pfm")).unwrap();
    let header = format!("PF\n{} {}\n-1.0\n", scene.width, scene.height);
    assert!(pfm.starts_with(header.as_bytes()));
    let floats: Vec<f32> = pfm[header.len()..].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let (w, h) = (scene.width as usize, scene.height as usize);
    let mut worst = 0.0f64;
    for y in 0..h {
        for x in 0..w {
            let c = &floats[((h - 1 - y) * w + x) * 3..][..3];
            let e = image.radiance[y * w + x];
            for k in 0..3 {
                let d = (c[k] as f64 - e[k] as f64).abs() / (e[k] as f64).abs().max(1e-12);
                worst = worst.max(d);
            }
        }
    }
    assert!(worst <= 1e-6, "the C client's frame 2 differs from `brume render` by {worst:e}");
}
