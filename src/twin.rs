//! `brume bench PROFILE_SCENE --twin POINT_SCENE`: the scatter times of issue 10 in one run: the
//! profile scene with the bench's method, the same scene with `cells` (the exact walk, the
//! baseline), its point-light twin (the same scene with point lights where the profile lights
//! are) with the bench's method, and, where the method keeps them, the profile scene read from
//! pixel records (its lamps held still against the camera, as the ego car's headlamps are).
//!
//! Separate runs leave their ratios to this project's hosts, whose speed swings by 2× within
//! minutes (README, "Speed"). Here the renderers are built once and render one frame each in
//! turn, round after round, the order rotating from round to round, and each ratio is the
//! median of the rounds' ratios.

use crate::median;
use anyhow::{bail, Context, Result};
use brume_render::{FrameState, LightKind, Method, Renderer, RendererOptions, Scene};
use std::path::Path;

/// Loads `twin_path` and checks that it is `scene` with point lights where its profile lights
/// are: the same image size, lights at the same places, and no profile light; `scene` must have
/// one.
pub fn load_twin(scene: &Scene, scene_path: &Path, twin_path: &Path) -> Result<Scene> {
    let twin = Scene::load(twin_path)?;
    if !scene.lights.iter().any(|l| l.kind() == LightKind::Profile) {
        bail!("--twin compares profile lights with point lights: {} has no profile light", scene_path.display());
    }
    if twin.lights.iter().any(|l| l.kind() == LightKind::Profile) {
        bail!("--twin {}: the twin must have point lights only (its profile lights are the scene's)", twin_path.display());
    }
    if (twin.width, twin.height, twin.lights.len()) != (scene.width, scene.height, scene.lights.len()) {
        bail!(
            "--twin {}: {}x{} with {} light(s), where {} is {}x{} with {}: a twin differs only in the light kind",
            twin_path.display(),
            twin.width,
            twin.height,
            twin.lights.len(),
            scene_path.display(),
            scene.width,
            scene.height,
            scene.lights.len()
        );
    }
    if let Some(k) = (0..twin.lights.len()).find(|&k| twin.lights[k].position != scene.lights[k].position) {
        bail!(
            "--twin {}: light[{k}] is at {:?}, where {}'s is at {:?}: a twin differs only in the light kind",
            twin_path.display(),
            twin.lights[k].position,
            scene_path.display(),
            scene.lights[k].position
        );
    }
    Ok(twin)
}

/// Renders `rounds` rounds of one frame each with the bench's method on `scene`, `cells` on
/// `scene` and the bench's method on `twin` (from load_twin), and prints the scatter times and
/// their ratios. `options` are the bench's; the `cells` renderer replaces their method.
pub fn bench_twin(scene: &Scene, twin: &Scene, twin_path: &Path, options: &RendererOptions, rounds: usize) -> Result<()> {
    let cells: Method = "cells".parse().map_err(anyhow::Error::msg)?;
    let method = options.method.clone();
    // Without records (whatever the bench was given), and a fourth renderer with them.
    let plain = RendererOptions { pixel_records: false, ..options.clone() };
    let mut renderers = vec![
        (format!("{method}"), Renderer::new(scene, &plain)?, FrameState::of_scene(scene)),
        ("cells".to_string(), Renderer::new(scene, &RendererOptions { method: cells, ..plain.clone() })?, FrameState::of_scene(scene)),
        (format!("twin, {method}"), Renderer::new(twin, &plain)?, FrameState::of_scene(twin)),
    ];
    let records = Renderer::new(scene, &RendererOptions { pixel_records: true, ..plain.clone() })?;
    let with_records = records.keeps_pixel_records();
    if with_records {
        renderers.push((format!("{method}, pixel records"), records, FrameState::of_scene(scene)));
    } else {
        drop(records);
    }
    // One frame each first: the slice tables' first build, the pipelines' first use; then, for
    // the records, a second, which starts their build (the lamps held their pose), and a wait.
    for (name, renderer, state) in &mut renderers {
        renderer.render(state).with_context(|| format!("--twin: the first frame of {name}"))?;
    }
    let mut record_build = None;
    if with_records {
        let (_, renderer, state) = &mut renderers[3];
        renderer.render(state).context("--twin: the frame that starts the pixel records")?;
        renderer.wait_for_pixel_records();
        renderer.render(state).context("--twin: the first frame read from pixel records")?;
        let stats = renderer.frame_table_stats().expect("profile lamps have frame tables");
        record_build = Some(stats);
    }
    let n = renderers.len();
    let mut times = vec![Vec::new(); n];
    for round in 0..rounds {
        for k in 0..n {
            let which = (k + round) % n;
            let (name, renderer, state) = &mut renderers[which];
            let (_, t) = renderer.render(state).with_context(|| format!("--twin: a frame of {name}"))?;
            times[which].push(t.scatter_ns);
        }
    }
    for (_, renderer, _) in &renderers {
        brume_cli::check_validation(renderer)?;
    }
    let ratio = |a: usize, b: usize| median(times[a].iter().zip(&times[b]).map(|(x, y)| x / y).collect());
    let ms = |k: usize| median(times[k].clone()) / 1e6;
    println!(
        "twin       {}: {} point light(s) where the scene has profile lights; {rounds} rounds of one frame each (the order \
         rotating), scatter (median):",
        twin_path.display(),
        twin.lights.len()
    );
    println!("  {:<8} {:>9.3} ms  (the profile lights)", method.to_string(), ms(0));
    println!("  cells    {:>9.3} ms  ({:.1}× the {method} pass: median of the rounds' ratios)", ms(1), ratio(1, 0));
    println!("  twin     {:>9.3} ms  (point lights; the profile lights' {method} pass is {:.1}× it)", ms(2), ratio(0, 2));
    if let Some(stats) = record_build {
        println!(
            "  records  {:>9.3} ms  (read from pixel records, the lamps fixed to the camera: {:.1}× the twin; {} record(s) of {} KiB \
             built at once in the background on the host, once, in {:.1} s)",
            ms(3),
            ratio(3, 2),
            stats.recorded,
            stats.record_bytes / 1024,
            stats.record_build_seconds
        );
    }
    Ok(())
}
