//! The `brume` command's own library: what `brume render` does between reading a scene and
//! writing its EXR, so that the tests drive exactly that path in process (the property test of
//! `tests/render_property.rs` runs thousands of scenes through it).

pub mod capture;
pub mod trajectory;

use anyhow::{bail, Result};
use brume_reference::reference;
use brume_render::{FrameImages, FrameState, Renderer, RendererOptions, Scene};

pub fn pass_names(renderer: &Renderer) -> String {
    renderer.passes().iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
}

/// Fails when the validation layer reported errors during the run.
pub fn check_validation(renderer: &Renderer) -> Result<()> {
    let n = renderer.context().validation_errors();
    if n > 0 {
        bail!("the Vulkan validation layer reported {n} error(s):\n{}", renderer.context().validation_messages().join("\n"));
    }
    Ok(())
}

/// Prints the variant and where each table came from.
pub fn explain(renderer: &Renderer) {
    for line in renderer.variant().explain() {
        println!("{line}");
    }
    for (table, source) in renderer.table_sources() {
        println!("table: {table}, {source}");
    }
    println!("passes: {}", pass_names(renderer));
}

/// What culling did in a frame, in lines: lights listed per tile, lights culled from the whole
/// frame, lights evaluated per pixel by the scatter pass and per surface pixel by the raster
/// pass (empty without culling).
pub fn culling_summary(renderer: &Renderer, frame: &FrameImages) -> Vec<String> {
    if renderer.variant().cull.is_none() {
        return Vec::new();
    }
    let stats = |v: &[f64]| (v.iter().sum::<f64>() / v.len().max(1) as f64, v.iter().copied().fold(0.0, f64::max));
    let listed: Vec<f64> = renderer.cull_listed().iter().map(|&n| n as f64).collect();
    let needed = renderer.cull_needed();
    let lights = needed.len();
    let (listed_mean, listed_max) = stats(&listed);
    // Lamps read from pixel records are in no list either: every pixel reads them, apart.
    let recorded = renderer.frame_table_stats().map_or(0, |s| s.recorded);
    let unlisted = needed.iter().filter(|&&n| !n).count();
    let mut lines = vec![format!(
        "{} tiles: lights listed per tile mean {listed_mean:.1}, max {listed_max} of {lights}; {} light(s) in no tile's list (culled \
         from the whole frame){}",
        listed.len(),
        unlisted - recorded.min(unlisted),
        if recorded > 0 { format!(", {recorded} more read from pixel records at every pixel, outside the lists") } else { String::new() }
    )];
    let evaluated: Vec<f64> = frame.lights_evaluated.iter().map(|&x| x as f64).collect();
    if !evaluated.is_empty() {
        let (mean, max) = stats(&evaluated);
        lines.push(format!("scatter pass: lights evaluated per pixel mean {mean:.2}, max {max} of {lights}"));
    }
    let lit: Vec<f64> = frame.surface_lights_evaluated.iter().filter(|&&x| x > 0.0).map(|&x| x as f64).collect();
    if !lit.is_empty() {
        let (mean, max) = stats(&lit);
        lines.push(format!("raster pass: lights evaluated per surface pixel mean {mean:.2}, max {max} of {lights}"));
    }
    lines
}

/// The first frame of `scene` on the GPU; with `explain`, what the renderer was built for
/// first and what culling did after (`--explain`). An error for a validation error, and for a
/// non-finite value (nothing is written then).
pub fn render_gpu(scene: &Scene, options: &RendererOptions, show: bool) -> Result<FrameImages> {
    let mut renderer = Renderer::new(scene, options)?;
    if show {
        explain(&renderer);
    }
    let (frame, times) = renderer.render(&FrameState::of_scene(scene))?;
    check_validation(&renderer)?;
    if show {
        for line in culling_summary(&renderer, &frame) {
            println!("culling: {line}");
        }
    }
    tracing::info!("raster {:.3} ms, scatter {:.3} ms (GPU)", times.raster_ns / 1e6, times.scatter_ns / 1e6);
    finite(frame)
}

/// The same image from the f64 CPU integrator; `row_done` is called after each row.
pub fn render_reference(scene: &Scene, row_done: &(dyn Fn() + Sync)) -> Result<FrameImages> {
    finite(reference_image(scene, &FrameState::of_scene(scene), row_done))
}

/// The integrator's image of `state`, with the layers the scene asks for (not yet checked).
pub fn reference_image(scene: &Scene, state: &FrameState, row_done: &(dyn Fn() + Sync)) -> FrameImages {
    let mut frame = reference::render(scene, state, row_done);
    frame.keep_layers(&scene.layers);
    frame
}

fn finite(frame: FrameImages) -> Result<FrameImages> {
    if !frame.all_finite() {
        bail!("the rendered image has non-finite values; nothing was written (this is a bug: please report the scene)");
    }
    Ok(frame)
}
