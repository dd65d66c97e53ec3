//! The C ABI from C: the header agrees with the library's exports, and `examples/c/orbit.c`,
//! compiled with the system C compiler against `include/brume.h` and `libbrume.so`, renders
//! frames that equal `brume render` for the same state, and gets clean errors for bad calls.

use std::path::{Path, PathBuf};
use std::process::Command;

// The workspace tests' scratch folder: removed when the test passes, kept when it fails.
#[path = "../../../tests/common/scratch.rs"]
mod scratch;
use scratch::temp_dir;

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

/// Compiles `examples/c/NAME.c` against the header and the library into `dir`.
fn compile_example(name: &str, lib: &Path, dir: &Path) -> PathBuf {
    let exe = dir.join(name);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .arg(root().join(format!("examples/c/{name}.c")))
        .args(["-std=c99", "-Wall", "-Werror", "-I"])
        .arg(root().join("crates/brume-capi/include"))
        .arg("-L")
        .arg(lib)
        .args(["-lbrume", "-lm", "-o"])
        .arg(&exe)
        .status()
        .expect("run the C compiler");
    assert!(status.success(), "{cc} failed to compile examples/c/{name}.c");
    exe
}

#[test]
fn a_c_client_renders_what_brume_render_writes() {
    let lib = library();
    let dir = temp_dir("capi-orbit");
    let exe = compile_example("orbit", &lib, &dir);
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

fn write_f32(path: &Path, values: impl IntoIterator<Item = f32>) {
    let bytes: Vec<u8> = values.into_iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

fn read_f32(path: &Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

/// Max relative difference of the R, G, B of an RGBA output from an image's radiance.
fn max_relative(rgba: &[f32], expected: &[[f32; 3]]) -> f64 {
    let mut worst = 0.0f64;
    for (px, e) in rgba.chunks_exact(4).zip(expected) {
        for c in 0..3 {
            let (x, y) = (px[c] as f64, e[c] as f64);
            if x != y {
                worst = worst.max((x - y).abs() / x.abs().max(y.abs()));
            }
        }
    }
    worst
}

/// The C host of `examples/c/composite.c`, handed brume's own surfaces before their
/// attenuation towards the eye and brume's distances (as metres and as depth buffers of every
/// convention), composites what brume renders standalone.
#[test]
fn a_c_host_composites_what_brume_renders_standalone() {
    use brume_render::host_view::{DepthProjection, DepthRange};
    let lib = library();
    let dir = temp_dir("capi-composite");
    let exe = compile_example("composite", &lib, &dir);
    let path = root().join("tests/scenes/light-ahead.toml");
    let mut scene = brume_render::Scene::load(&path).unwrap();
    scene.layers = brume_render::variant::Layers::ALL;
    let options = brume_render::RendererOptions { context: brume_vk::ContextOptions::validated(), ..Default::default() };
    let state = brume_render::FrameState::of_scene(&scene);
    let (own, _) = brume_render::Renderer::new(&scene, &options).unwrap().render(&state).unwrap();
    let sigma = state.medium.extinction;
    let unattenuated = own.surface.iter().zip(&own.depth).flat_map(|(s, &d)| {
        let mut px = [0.0f32, 0.0, 0.0, 1.0];
        for c in 0..3 {
            let t = (-sigma[c] * d as f64).exp();
            px[c] = if t > 0.0 { (s[c] as f64 / t) as f32 } else { 0.0 };
        }
        px
    });
    write_f32(&dir.join("surface.f32"), unattenuated);
    write_f32(&dir.join("distance.f32"), own.depth.iter().copied());
    // The depth buffers of examples/c/composite.c's CONVENTIONS (near and far as its f32s).
    let camera = brume_render::camera::CameraBasis::new(&state.camera, scene.width, scene.height);
    let w = scene.width;
    let view_depth = |k: usize, d: f32| d as f64 / brume_tables::vec3::norm(camera.ray(k as u32 % w, k as u32 / w));
    let furthest = (0..own.depth.len()).map(|k| view_depth(k, own.depth[k])).filter(|z| z.is_finite()).fold(0.0, f64::max);
    assert!(furthest < 400.0, "the scene reaches {furthest} m, beyond the finite far plane of the conventions");
    let mut conventions = Vec::new();
    for range in [DepthRange::ZeroToOne, DepthRange::MinusOneToOne] {
        for reversed in [false, true] {
            for far in [400.0f32, f32::INFINITY] {
                conventions.push(DepthProjection::new(range, reversed, 0.05f32 as f64, far as f64).unwrap());
            }
        }
    }
    for (k, p) in conventions.iter().enumerate() {
        let depth = (0..own.depth.len()).map(|i| p.window_depth(view_depth(i, own.depth[i])) as f32);
        write_f32(&dir.join(format!("depth_{k}.f32")), depth);
    }
    let out = Command::new(&exe).arg(&path).arg(&*dir).env("LD_LIBRARY_PATH", &lib).env("BRUME_VALIDATION", "1").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the C host failed");
    assert_eq!(stdout.matches("ok: ").count(), 19, "every bad call is an error with a message");
    assert!(stdout.contains("asynchronous composites equal synchronous ones") && stdout.contains("usable and unchanged"));
    assert!(stdout.contains("standalone frame from a renderer opened as a compositor"));
    let metres = max_relative(&read_f32(&dir.join("composite.f32")), &own.radiance);
    println!("composite from metres against standalone: {metres:.2e}");
    assert!(metres <= 1e-5, "the composite from metres differs from the standalone render by {metres:e}");
    let matrices = max_relative(&read_f32(&dir.join("composite_matrices.f32")), &own.radiance);
    println!("composite with the camera as matrices against standalone: {matrices:.2e}");
    assert!(matrices <= 1e-5, "the composite with the camera as matrices differs by {matrices:e}");
    for (k, p) in conventions.iter().enumerate() {
        let e = max_relative(&read_f32(&dir.join(format!("composite_depth_{k}.f32"))), &own.radiance);
        // A reversed depth buffer keeps f32's relative precision at every distance; a standard
        // one loses it far away (1 - u cancels), as the host's own depth test does.
        let bound = if p.reversed { 1e-5 } else { 1e-4 };
        println!("composite from depth {p:?}: {e:.2e} (bound {bound:e})");
        assert!(e <= bound, "depth convention {p:?}: the composite differs from the standalone render by {e:e}");
    }
}
