//! Development tool: times the pixel records' host build (methods/slices/records.rs) for each
//! profile lamp of a scene, and gives the knots' count and bytes.
//!
//! cargo run --release -p brume-reference --example record_build -- SCENE
use brume_render::camera::CameraBasis;
use brume_render::methods::slices::records;
use brume_render::scene::{Emitter, Scene};
use brume_render::FrameState;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(std::path::Path::new(&args[1])).expect("scene");
    let state = FrameState::of_scene(&scene);
    let camera = CameraBasis::new(&state.camera, scene.width, scene.height);
    for light in &state.lights {
        let Emitter::Profile { profile, frame } = &light.emitter else { continue };
        let t = std::time::Instant::now();
        let r = records::build(
            &camera,
            &scene.profiles[*profile].profile,
            frame,
            scene.medium.phase,
            scene.medium.extinction[0],
            light.position,
        );
        let lit = r.heads.chunks(2).filter(|h| h[1] > 0).count();
        println!(
            "lamp at {:?}: {:.2} s; {} knots over {lit} lit pixels ({:.1} each), at most {}; {} KiB",
            light.position,
            t.elapsed().as_secs_f64(),
            r.knots.len(),
            r.knots.len() as f64 / lit.max(1) as f64,
            r.max_count,
            r.bytes() / 1024
        );
    }
}
