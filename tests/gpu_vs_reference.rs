//! GPU images against the f64 CPU integrator, per pixel, on lavapipe with validation on.

mod common;
use brume_render::{FrameState, Renderer};
use common::*;

fn check_scene(name: &str) {
    let scene = scene(name);
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    let (gpu, c) = gpu_against_reference(&scene, &mut renderer, &FrameState::of_scene(&scene), name);
    assert!(gpu.all_finite(), "{name}: non-finite values");
    assert_within_1e_3(&c, name);
}

#[test]
fn light_in_front_of_the_camera_matches_the_integrator() {
    check_scene("light-ahead.toml");
}

#[test]
fn light_behind_the_camera_matches_the_integrator() {
    check_scene("light-behind.toml");
}

#[test]
fn light_millimetres_from_the_view_rays_matches_the_integrator() {
    check_scene("light-near-rays.toml");
}

/// The driving-simulator shape: one renderer, several frames, each with its own camera and
/// light positions, every one checked against the integrator.
#[test]
fn one_renderer_renders_frames_with_moving_camera_and_lights() {
    let scene = scene("light-ahead.toml");
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    let mut previous: Option<Vec<[f32; 3]>> = None;
    for step in 0..3 {
        let mut state = FrameState::of_scene(&scene);
        let z = -4.0 * step as f64;
        state.camera.position[2] += z;
        state.camera.look_at[2] += z;
        state.camera.position[0] += 0.3 * step as f64;
        state.lights[0].position[1] -= 1.0 * step as f64;
        let (gpu, c) = gpu_against_reference(&scene, &mut renderer, &state, &format!("frame {step}"));
        assert_within_1e_3(&c, &format!("frame {step}"));
        if let Some(p) = previous {
            assert_ne!(p, gpu.radiance, "frame {step} is the same image as the one before");
        }
        previous = Some(gpu.radiance);
    }
}

/// A renderer built for one light renders a frame of two (issue 13: lights are not fixed when
/// it is built), as the integrator does.
#[test]
fn a_frame_with_another_light_count_matches_the_integrator() {
    let scene = scene("light-ahead.toml");
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    let mut state = FrameState::of_scene(&scene);
    let mut second = state.lights[0].clone();
    second.position[0] = -second.position[0];
    state.lights.push(second);
    let (_, c) = gpu_against_reference(&scene, &mut renderer, &state, "two lights in a renderer built for one");
    assert_within_1e_3(&c, "two lights");
}

/// Every phase function, each with its own shader variant and table, on the light-ahead and
/// light-behind scenes.
#[test]
fn every_phase_function_matches_the_integrator() {
    use brume_tables::Phase;
    let phases = [
        Phase::HenyeyGreenstein { g: 0.9 },
        Phase::HenyeyGreenstein { g: 0.99 },
        Phase::HenyeyGreenstein { g: -0.3 },
        Phase::Rayleigh,
        Phase::NishitaHazy,
        Phase::NishitaMurky,
    ];
    for name in ["light-ahead.toml", "light-behind.toml"] {
        for phase in phases {
            let mut scene = scene(name);
            scene.medium.phase = phase;
            let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
            let label = format!("{name} with {phase:?}");
            let (_, c) = gpu_against_reference(&scene, &mut renderer, &FrameState::of_scene(&scene), &label);
            assert_within_1e_3(&c, &label);
        }
    }
}

/// A street light a few centimetres from the view rays, a light 2 km behind the camera in 50 m
/// visibility, and sky pixels: no NaN or infinity in any layer, and the integrator's image.
#[test]
fn stiff_scene_has_no_nan_or_infinity_in_any_layer() {
    let scene = scene("extreme.toml");
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    let (gpu, c) = gpu_against_reference(&scene, &mut renderer, &FrameState::of_scene(&scene), "extreme");
    for (name, layer) in [("R, G, B", &gpu.radiance), ("surface", &gpu.surface), ("airlight", &gpu.airlight)] {
        assert!(layer.iter().flatten().all(|x| x.is_finite() && *x >= 0.0), "{name} has a non-finite or negative value");
    }
    assert!(gpu.depth.iter().all(|d| !d.is_nan() && *d > 0.0), "depth has NaN or non-positive values");
    let sky = gpu.depth.iter().filter(|d| d.is_infinite()).count();
    assert!(sky > gpu.depth.len() / 4, "the scene should show sky: {sky} sky pixels");
    assert_within_1e_3(&c, "extreme");
}
