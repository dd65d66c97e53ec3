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

/// The first frame of `scene` on the GPU; `before` sees the renderer first (`--explain`). An
/// error for a validation error, and for a non-finite value (nothing is written then).
pub fn render_gpu(scene: &Scene, options: &RendererOptions, before: &dyn Fn(&Renderer)) -> Result<FrameImages> {
    let mut renderer = Renderer::new(scene, options)?;
    before(&renderer);
    let (frame, times) = renderer.render(&FrameState::of_scene(scene))?;
    check_validation(&renderer)?;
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
