//! Lights not fixed at build time (issue 13, item 2): a renderer built once takes frames whose
//! lights are added, removed, switched off, dimmed and reordered, up to its capacity, and each
//! frame equals the frame of a renderer built for exactly that frame's lights; more lights than
//! the capacity, a kind that was not compiled and a profile that was not loaded are errors.

mod common;

use brume_render::scene::{Emitter, Light};
use brume_render::{FrameImages, FrameState, Renderer, RendererOptions, Scene};

/// The scene's lights: 0–5 point lamps, 6–7 low beams, 8–9 street lights (EULUMDAT).
fn scene() -> Scene {
    common::scene("dynamic-lights.toml")
}

fn pick(scene: &Scene, which: &[usize]) -> Vec<Light> {
    which.iter().map(|&i| scene.lights[i].clone()).collect()
}

fn scaled(mut l: Light, k: f64) -> Light {
    l.intensity = l.intensity.map(|c| c * k);
    l
}

/// A renderer built for `state`'s lights alone (the scene's profiles, so their indices hold).
fn rebuilt(scene: &Scene, state: &FrameState) -> FrameImages {
    let mut own = scene.clone();
    own.lights = state.lights.clone();
    own.camera = state.camera.clone();
    let mut r = Renderer::new(&own, &common::options()).expect("renderer for the frame's lights");
    let (image, _) = r.render(state).expect("frame");
    assert_eq!(r.context().validation_errors(), 0, "{:#?}", r.context().validation_messages());
    image
}

#[test]
fn lights_added_removed_switched_and_dimmed_per_frame_match_a_renderer_built_for_each_frame() {
    let scene = scene();
    let mut r = Renderer::new(&scene, &common::options()).expect("renderer");
    assert_eq!(r.light_capacity(), brume_render::engine::DEFAULT_LIGHT_CAPACITY);
    let base = FrameState::of_scene(&scene);
    let with = |lights: Vec<Light>| FrameState { lights, ..base.clone() };
    let l = &scene.lights;
    let mut moved = with({
        // Reordered, a second street light added, the camera moved 2 m on.
        let mut v = pick(&scene, &[9, 8, 7, 5, 3, 1, 0]);
        v.push(scaled(l[2].clone(), 2.0));
        v
    });
    moved.camera.position[2] -= 2.0;
    moved.camera.look_at[2] -= 2.0;
    let frames = [
        ("four lamps and a low beam", with(pick(&scene, &[0, 1, 2, 3, 6]))),
        ("lamps, both low beams and a street light added", with(pick(&scene, &[0, 1, 2, 3, 4, 5, 6, 7, 8]))),
        (
            "two lamps removed, a low beam switched off, the street light dimmed, a brake lamp",
            with(vec![
                l[0].clone(),
                scaled(l[1].clone(), 5.0),
                l[4].clone(),
                l[5].clone(),
                l[6].clone(),
                scaled(l[7].clone(), 0.0),
                scaled(l[8].clone(), 0.3),
            ]),
        ),
        ("reordered, moved on", moved),
    ];
    let mut worst = 0.0f64;
    for (k, (what, state)) in frames.iter().enumerate() {
        let (image, _) = r.render(state).unwrap_or_else(|e| panic!("frame {k} ({what}): {e}"));
        assert_eq!(r.context().validation_errors(), 0, "{:#?}", r.context().validation_messages());
        let stats = r.frame_table_stats().expect("slice tables");
        let expected = rebuilt(&scene, state);
        let (diff, at) = common::max_relative(&image.radiance, &expected.radiance);
        println!(
            "frame {k} ({what}): {} lights; slice tables built {}, kept {}; max relative difference to a renderer built for \
             them {diff:.2e} at pixel {at}",
            state.lights.len(),
            stats.built,
            stats.kept
        );
        // The same tables, lists and shader maths: only the order of f32 sums may differ.
        assert!(diff <= 1e-6, "frame {k} ({what}): {diff:e} off a renderer built for its lights, at pixel {at}");
        assert!(image.all_finite());
        if k == 2 {
            // Nothing moved since frame 1: every lamp's tables were kept, wherever it now is.
            assert_eq!(stats.built, 0, "frame 2 rebuilt tables of lamps that did not move");
        }
        worst = worst.max(diff);
    }
    // The frame with a light switched off and dimmed ones, against the integrator.
    let cpu = brume_reference::reference::render(&scene, &frames[2].1, &|| {});
    let (image, _) = r.render(&frames[2].1).expect("frame");
    let c = brume_reference::compare::compare(&image, &cpu).expect("same size");
    println!("frame 2 against the integrator: RGB max {:.2e}", c.layer("RGB").expect("RGB").max);
    common::assert_layers_within_1e_3(&c, "dynamic lights, frame 2", &["RGB"]);
    println!("worst difference to per-frame renderers {worst:.2e}");
}

#[test]
fn a_frame_of_no_lights_is_the_fogged_surface() {
    let scene = scene();
    let mut r = Renderer::new(&scene, &common::options()).expect("renderer");
    let state = FrameState { lights: Vec::new(), ..FrameState::of_scene(&scene) };
    let (image, _) = r.render(&state).expect("frame");
    assert!(image.airlight.iter().flatten().all(|&a| a == 0.0), "no light, no airlight");
    assert_eq!(image.radiance, image.surface);
}

#[test]
fn more_lights_than_the_capacity_is_an_error() {
    let scene = scene();
    let options = RendererOptions { light_capacity: Some(12), ..common::options() };
    let mut r = Renderer::new(&scene, &options).expect("renderer");
    let mut lights = scene.lights.clone();
    lights.extend(pick(&scene, &[0, 1]));
    let state = FrameState { lights: lights.clone(), ..FrameState::of_scene(&scene) };
    r.render(&state).expect("12 lights fit a capacity of 12");
    lights.push(scene.lights[3].clone());
    let e = r.render(&FrameState { lights, ..state.clone() }).unwrap_err().to_string();
    assert!(e.contains("13 lights") && e.contains("capacity of 12") && e.contains("light_capacity"), "{e}");
    // A scene with more lights than the capacity is refused when the renderer is built.
    let few = RendererOptions { light_capacity: Some(4), ..common::options() };
    let e = Renderer::new(&scene, &few).err().expect("refused").to_string();
    assert!(e.contains("capacity 4") && e.contains("10 light(s)"), "{e}");
    let e = Renderer::new(&scene, &RendererOptions { light_capacity: Some(0), ..common::options() }).err().expect("refused").to_string();
    assert!(e.contains("capacity 0"), "{e}");
    // By default the capacity is 256, or the scene's lights where it has more.
    let path = common::root().join("assets/scenes/city/lights-300.toml");
    let big = Scene::load(&path).expect("the 300-lamp sweep scene");
    assert_eq!(Renderer::new(&big, &common::options()).expect("renderer").light_capacity(), 300);
}

#[test]
fn a_light_of_a_kind_or_profile_the_renderer_did_not_build_is_an_error() {
    let scene = scene();
    let mut points_only = scene.clone();
    points_only.lights = pick(&scene, &[0, 1, 2, 3]);
    let mut r = Renderer::new(&points_only, &common::options()).expect("renderer");
    let state = FrameState { lights: pick(&scene, &[0, 6]), ..FrameState::of_scene(&scene) };
    let e = r.render(&state).unwrap_err().to_string();
    assert!(e.contains("light[1]") && e.contains("profile light") && e.contains("left out"), "{e}");

    let mut r = Renderer::new(&scene, &common::options()).expect("renderer");
    let mut stray = scene.lights[6].clone();
    if let Emitter::Profile { profile, .. } = &mut stray.emitter {
        *profile = scene.profiles.len();
    }
    let e = r.render(&FrameState { lights: vec![stray], ..FrameState::of_scene(&scene) }).unwrap_err().to_string();
    assert!(e.contains("light[0]") && e.contains("loaded 2 profile(s)"), "{e}");
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        let e = r.render(&FrameState { lights: vec![scaled(scene.lights[0].clone(), bad)], ..FrameState::of_scene(&scene) });
        let e = e.unwrap_err().to_string();
        assert!(e.contains("light[0]") && e.contains("intensity"), "{e}");
    }
    // The renderer still renders after the refusals.
    r.render(&FrameState::of_scene(&scene)).expect("a good frame after bad ones");
}
