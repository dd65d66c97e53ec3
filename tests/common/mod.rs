//! Shared helpers for the integration tests.
#![allow(dead_code)]

use brume_reference::compare::{self, Comparison};
use brume_reference::reference;
use brume_render::{FrameImages, FrameState, Renderer, RendererOptions, Scene};
use brume_vk::ContextOptions;
use std::path::{Path, PathBuf};

// Also used by crates/brume-capi's tests, so it needs nothing but std.
mod scratch;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scene(name: &str) -> Scene {
    let path = root().join("tests/scenes").join(name);
    Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Renderer options for tests: validation layer required, default device.
pub fn options() -> RendererOptions {
    RendererOptions { context: ContextOptions::validated(), ..Default::default() }
}

/// Renders `state` on the GPU (failing on any validation error) and on the CPU, and compares.
pub fn gpu_against_reference(scene: &Scene, renderer: &mut Renderer, state: &FrameState, label: &str) -> (FrameImages, Comparison) {
    let cpu = reference::render(scene, state, &|| {});
    gpu_against_image(renderer, state, &cpu, label)
}

/// Renders `state` on the GPU (failing on any validation error) and compares it with `cpu`, a
/// CPU reference image rendered once for several renderers.
pub fn gpu_against_image(renderer: &mut Renderer, state: &FrameState, cpu: &FrameImages, label: &str) -> (FrameImages, Comparison) {
    let (gpu, _) = renderer.render(state).expect("GPU render");
    let errors = renderer.context().validation_errors();
    assert_eq!(errors, 0, "validation errors: {:#?}", renderer.context().validation_messages());
    let c = compare::compare(&gpu, cpu).expect("same size");
    println!("{label}: {} pixels; left out: {} silhouette, {} edge ties", c.pixels, c.silhouette_pixels, c.ambiguous_pixels);
    for l in &c.layers {
        println!("  {:<9} max {:.3e}  p99 {:.3e}  mean {:.3e}  ({} samples)", l.layer, l.max, l.p99, l.mean, l.samples);
    }
    (gpu, c)
}

/// The foundation's bound: max relative error below 1e-3 on the radiance and airlight layers,
/// and at most 1 % of pixels left out as silhouettes or edge ties.
pub fn assert_within_1e_3(c: &Comparison, label: &str) {
    assert_layers_within_1e_3(c, label, &["RGB", "airlight", "surface"]);
}

pub fn assert_layers_within_1e_3(c: &Comparison, label: &str, layers: &[&str]) {
    for &layer in layers {
        let l = c.layer(layer).expect("layer");
        assert!(l.samples > 0, "{label}: no {layer} samples compared");
        assert!(l.max < 1e-3, "{label}: {layer} max relative error {:.3e} at pixel {}", l.max, l.worst_pixel);
    }
    let left_out = c.silhouette_pixels + c.ambiguous_pixels;
    assert!(left_out * 100 <= c.pixels, "{label}: {left_out} of {} pixels left out", c.pixels);
}

/// The largest relative difference |a − b| / max(|a|, |b|) over pixels and R, G, B, and the
/// pixel where it is.
pub fn max_relative(a: &[[f32; 3]], b: &[[f32; 3]]) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for (k, (p, q)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            let rel = if x == y { 0.0 } else { (x - y).abs() / x.abs().max(y.abs()) };
            if rel > worst.0 {
                worst = (rel, k);
            }
        }
    }
    worst
}

pub fn brume() -> std::process::Command {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_brume"));
    cmd.env("BRUME_VALIDATION", "1");
    cmd
}

#[allow(unused_imports)] // not every test names the type
pub use scratch::{temp_dir, TempDir};

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

/// The start of the test scenes (output, camera, medium, one point light), shared so that the
/// line numbers that tests expect in errors stay the same: `concat!(base_scene!(), ...)`.
#[macro_export]
macro_rules! base_scene {
    () => {
        r#"[output]
width = 32
height = 24

[camera]
position = [0.0, 1.2, 0.0]
look_at = [0.0, 1.0, -50.0]
up = [0.0, 1.0, 0.0]
vfov_deg = 45.0

[medium]
extinction = 0.03

[[light]]
kind = "point"
position = [3.0, 5.0, -30.0]
intensity_cd = 5000.0

"#
    };
}
