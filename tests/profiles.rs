//! Lights with measured intensity distributions: a constant profile is a point light, and the
//! GPU matches the f64 CPU integrator (which samples the same completed web) on the headlamp
//! scene and on the demo scene, per pixel, with the bound each method reaches.

mod common;
use brume_photometry::LightFrame;
use brume_reference::compare::{self, Comparison};
use brume_reference::reference;
use brume_render::scene::Emitter;
use brume_render::{FrameState, Method, Renderer, RendererOptions};
use common::*;

fn renderer_with(scene: &brume_render::Scene, method: &str) -> Renderer {
    Renderer::new(scene, &RendererOptions { method: method.parse::<Method>().unwrap(), ..options() }).expect("renderer")
}

fn with_method(name: &str, method: &str) -> Comparison {
    let scene = scene(name);
    let mut renderer = renderer_with(&scene, method);
    let (gpu, c) = gpu_against_reference(&scene, &mut renderer, &FrameState::of_scene(&scene), &format!("{name}, {method}"));
    assert!(gpu.all_finite(), "{name}: non-finite values");
    c
}

fn max_of(c: &Comparison, layer: &str) -> f64 {
    c.layer(layer).expect("layer").max
}

#[test]
fn a_constant_profile_renders_the_point_lights_image() {
    let profile = scene("constant-profile.toml");
    let point = scene("constant-point.toml");
    // CPU: the same integrals (the profile is 2000 cd × scale in every direction).
    let a = reference::render(&profile, &FrameState::of_scene(&profile), &|| {});
    let b = reference::render(&point, &FrameState::of_scene(&point), &|| {});
    let c = compare::compare(&a, &b).unwrap();
    for l in &c.layers {
        assert!(l.max < 1e-9, "CPU {}: {:e}", l.layer, l.max);
    }
    // GPU profile light against the CPU point light, for the default method and quad.
    for method in ["table", "quad:64"] {
        let (_, c) = gpu_against_image(&mut renderer_with(&profile, method), &FrameState::of_scene(&profile), &b, method);
        assert_within_1e_3(&c, method);
    }
}

#[test]
fn headlamps_match_the_integrator() {
    let c = with_method("headlamps.toml", "table");
    assert_within_1e_3(&c, "headlamps");
}

#[test]
fn the_demo_scene_matches_the_integrator() {
    let c = with_method("night-road-fog-small.toml", "table");
    assert_within_1e_3(&c, "night road in fog");
}

/// Lamps out of view whose light crosses the image: a street light overhead, 2 m ahead, and an
/// overtaking car's low beams beside and behind the eye. Their slice tables hold only the
/// slices of the image's rays (`slices::needed_cells`): 2 998 slices stored where every cell
/// built held 5 086, and the f64 mirror's figures the same to the last digit (8.59e-4). The
/// GPU: 8.5e-4 on lavapipe.
#[test]
fn lamps_out_of_view_hold_only_the_slices_of_the_image_and_match_the_integrator() {
    use brume_render::camera::CameraBasis;
    use brume_render::methods::slices;
    let name = "lamps-out-of-view.toml";
    let scene = scene(name);
    let state = FrameState::of_scene(&scene);
    let camera = CameraBasis::new(&state.camera, scene.width, scene.height);
    let medium = &scene.medium;
    for light in &state.lights {
        let Emitter::Profile { profile, frame } = &light.emitter else { panic!("{name}: profile lights only") };
        let layout = slices::layout_for(medium.extinction, camera.eye, light.position);
        let t =
            slices::build_lamp(&scene.profiles[*profile].profile, frame, &medium.phase, medium.extinction, &camera, light.position, layout);
        // Cells that no ray reads point at one shared slice of zeros, and are built no further.
        let last = *t.cell_offset.iter().max().expect("cells") as usize;
        let shared = t.cell_offset.iter().filter(|&&o| o as usize == last).count();
        assert!(
            last + 1 == t.slices() && shared > t.cell_offset.len() / 4,
            "{name}: lamp at {:?}: {shared} cells share slice {last} of {}",
            light.position,
            t.slices()
        );
    }
    let c = with_method(name, "table");
    assert_within_1e_3(&c, "lamps out of view");
}

/// A sharp-edged spot beside the eye whose cone edge the view rays run along (issue 10). The
/// slice tables: 6.9e-4 at worst, p99 4.7e-4 on lavapipe (2026-12-18) since rays whose body
/// crosses the dark edge are walked where their slices are 2 % apart; 1.0e-2 before that, 5.9e-2
/// before the web was trimmed to its light, 6.2 before any ray was walked. `cells`: 6.9e-4.
///
/// The airlight layer alone is held to 1.5e-3, not 1e-3: at one road pixel just inside the cone
/// edge (pixel 10323) both methods are 1.217e-3 off, `cells` (the exact walk) to the same four
/// digits. There the surface is 6.9e-4 off: the f32 depth puts the point a hair off the f64
/// one, where I falls to 0 across 0.5°, and the airlight, which comes from the sliver of the ray
/// inside the edge, grows with the square of the distance to it (twice the relative error). The
/// f64 mirror of the tables is 7.7e-4 from the integrator's 1e-6 there.
#[test]
fn sharp_edged_spot_matches_the_integrator() {
    let c = with_method("sharp-spot.toml", "table");
    assert_layers_within_1e_3(&c, "sharp spot", &["RGB", "surface"]);
    let airlight = max_of(&c, "airlight");
    assert!(airlight < 1.5e-3, "sharp spot: airlight max relative error {airlight:.3e}");
}

/// The slice tables leave their cell walks to the walk pass through a list of a fixed
/// capacity (`RendererOptions::walk_items`). Where it is full, the scatter pass adds nothing of
/// the pixel's remaining profile lights and the walk pass walks them whole. With room for one
/// walk, nearly every walked pixel of the sharp spot (17 % of its pixels walk) takes that path:
/// its image must differ from the one with room for all, and match the integrator as that one
/// does. The list then grows, so the next frame is the one with room for all, to the bit.
#[test]
fn a_full_walk_list_walks_the_remaining_lights_whole_and_grows() {
    let scene = scene("sharp-spot.toml");
    let state = FrameState::of_scene(&scene);
    let cpu = reference::render(&scene, &state, &|| {});
    let mut images = Vec::new();
    let mut one_walk = None;
    for items in [None, Some(1)] {
        let options = RendererOptions { method: "table".parse::<Method>().unwrap(), walk_items: items, ..options() };
        let mut renderer = Renderer::new(&scene, &options).expect("renderer");
        let (gpu, c) = gpu_against_image(&mut renderer, &state, &cpu, &format!("sharp spot, walk list of {items:?}"));
        assert_layers_within_1e_3(&c, "sharp spot", &["RGB", "surface"]);
        let airlight = max_of(&c, "airlight");
        assert!(airlight < 1.5e-3, "sharp spot, walk list of {items:?}: airlight max relative error {airlight:.3e}");
        images.push(gpu);
        one_walk = Some(renderer);
    }
    let differing = images[0].airlight.iter().zip(&images[1].airlight).filter(|(a, b)| a != b).count();
    println!("{differing} pixels differ");
    assert!(differing > 0, "the full walk list changed no pixel: its path did not run");
    let mut renderer = one_walk.expect("the renderer with room for one walk");
    let (next, times) = renderer.render(&state).expect("the next frame");
    assert!(times.walk_items > 1, "{times:?}");
    assert!(next.airlight == images[0].airlight && next.radiance == images[0].radiance, "the grown list's frame differs");
}

/// A type C web of 0.5° cones out to 40°, dark beyond, and 2.5° planes, with light that
/// changes from cell to cell, as IES text: a ray's whole arc through it crosses some hundreds of
/// cells, and the view rays that graze its dark edge are walked.
fn fine_web_ies() -> String {
    let vertical: Vec<f64> = (0..=360).map(|k| 0.5 * k as f64).collect();
    let horizontal: Vec<f64> = (0..=144).map(|k| 2.5 * k as f64).collect();
    let join = |v: &[f64]| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(" ");
    let mut text = format!(
        "IESNA:LM-63-2002\n[TEST] a fine web (tests/profiles.rs)\nTILT=NONE\n1 -1 1 {} {} 1 2 0.1 0.1 0.05\n1 1 60\n{}\n{}\n",
        vertical.len(),
        horizontal.len(),
        join(&vertical),
        join(&horizontal)
    );
    for h in &horizontal {
        let candela = |v: f64| if v > 40.0 { 0.0 } else { 1000.0 * (1.5 + (7.0 * v.to_radians()).sin() * (3.0 * h.to_radians()).cos()) };
        text += &format!("{}\n", join(&vertical.iter().map(|&v| candela(v)).collect::<Vec<_>>()));
    }
    text
}

/// Where the walk list fills up, a pixel's remaining profile lights are walked whole, and on
/// lavapipe that can run out of the invocation's 65535 loop iterations where the listed walks
/// would not (the city at 1280×720 did). Sixteen lamps of a fine web in a ring 0.4 m around the
/// eye, aimed 17° out from the view axis, in one dispatch (no culling), with room for one walk:
/// the first frame is refused as `WalkListFull`, naming the walks it asked for and the room
/// (on lavapipe, 2026-12-21: 104 and 112 of the 576 pixels unfinished in two runs, as the
/// order of the atomics decides which pixels overflow; 494 walks asked for, where the frame
/// needs 3 949 at 493 pixels). `Renderer::render` renders it again with the list grown, and
/// that image is the one with room for every walk, to the bit, which matches the integrator
/// (1.6e-4). With 5° planes 16 pixels ran out, and with 12 such lamps none: the scene is sized
/// to fail with a margin. On a device without a loop budget the first frame must finish. About
/// a minute, most of it the slice tables of the two renderers.
#[test]
fn a_frame_whose_full_walk_list_runs_out_of_loops_is_refused_and_rendered_again() {
    let dir = temp_dir("fine-web");
    write(&dir, "fine.ies", &fine_web_ies());
    let mut toml = String::from(
        "[output]\nwidth = 32\nheight = 18\n\n[camera]\nposition = [0.0, 1.2, 0.0]\nlook_at = [0.0, 1.2, -10.0]\nvfov_deg = 60.0\n\n\
         [medium]\nextinction = 0.05\nalbedo = 0.9\nphase = { model = \"isotropic\" }\n",
    );
    for k in 0..16 {
        let a = k as f64 * std::f64::consts::TAU / 16.0;
        let (x, y, z) = (0.4 * a.cos(), 1.2 + 0.4 * a.sin(), -0.2 - 0.1 * k as f64);
        let (ax, ay) = (-0.3 * a.cos(), -0.3 * a.sin());
        toml += &format!(
            "\n[[light]]\nkind = \"profile\"\nprofile = \"fine.ies\"\nposition = [{x:.3}, {y:.3}, {z:.3}]\naim = [{ax:.3}, {ay:.3}, -1.0]\nup = [0.0, 1.0, 0.0]\n"
        );
    }
    let path = write(&dir, "fine-web.toml", &toml);
    let scene = brume_render::Scene::load(&path).expect("the fine-web scene");
    let state = FrameState::of_scene(&scene);
    let unculled = |walk_items| RendererOptions { cull: None, walk_items, ..options() };
    let mut roomy = Renderer::new(&scene, &unculled(Some(1 << 16))).expect("renderer with room for every walk");
    let (full, times) = roomy.render(&state).expect("the frame with room for every walk");
    println!("room for every walk: {} pixels listed, {} walks", times.walk_pixels, times.walk_items);
    assert!(times.walk_items > 1, "the scene walks too little to fill a list of one: {times:?}");
    let mut tight = Renderer::new(&scene, &unculled(Some(1))).expect("renderer with room for one walk");
    // Only lavapipe has a loop budget (as in tests/hardening.rs): elsewhere such a frame finishes.
    let lavapipe = tight.context().info().name.contains("llvmpipe");
    let ticket = tight.submit(&state).expect("submit");
    match tight.read(ticket) {
        Err(brume_render::Error::WalkListFull { pixels, asked, room }) if lavapipe => {
            println!("refused: {pixels} pixels unfinished, {asked} walks asked for, room for {room}");
            assert!(pixels > 0 && asked > room && room == 1, "{pixels} {asked} {room}");
        }
        Ok(_) if !lavapipe => println!("{}: no loop budget, the frame finished", tight.context().info().name),
        other => panic!("the frame with room for one walk was not refused as WalkListFull: {:?}", other.map(|(_, t)| t)),
    }
    if lavapipe {
        let (again, t) = tight.render(&state).expect("the frame rendered again with the grown list");
        println!("rendered again: {} walks, room {}", t.walk_items, tight.walk_list_bytes().1);
        assert!(again.radiance == full.radiance && again.airlight == full.airlight, "the grown list's frame differs");
    }
    let errors = tight.context().validation_errors() + roomy.context().validation_errors();
    assert_eq!(errors, 0, "validation errors");
    let cpu = reference::render(&scene, &state, &|| {});
    let (_, c) = gpu_against_image(&mut roomy, &state, &cpu, "fine web");
    assert_layers_within_1e_3(&c, "fine web", &["RGB", "airlight"]);
}

/// The only type B web committed, a floodlight on a mast beside the road (its shaders hold the
/// type B code alone). Slice tables 7.7e-3 off before 2026-12-20, at sky pixels beside the lamp
/// whose only light is a piece in the end region that begins at the web's edge (docs/method.md,
/// "A type B floodlight"); 1.18e-3 later that day; 1.04e-3 once the slice tables carried the
/// edge cell's slope past each slice's crossing of the web's edge, at one sky pixel (15, 13)
/// whose two slices were 4.9 % apart and the ray 1.0e-3 off their linear blend (held to 1.1e-3
/// then). Since the cells whose slices still differ by 1e-2 at the level before the last take
/// one more level (SliceLayout::last_level_tolerance, docs/method.md, "A last level of slices")
/// every layer is held to 1e-3. `cells`: 5.4e-4.
#[test]
fn type_b_floodlight_matches_the_integrator() {
    let c = with_method("floodlight.toml", "table");
    assert_within_1e_3(&c, "floodlight");
    let walked = with_method("floodlight.toml", "cells");
    assert_within_1e_3(&walked, "floodlight, cells");
}

/// `found/horizon-cone.toml`, found by rendering the city without culling (issue 13): a street
/// light 2.6 km down the road (78 attenuation lengths), seen by the horizon's sky rays, whose
/// arcs from the lamp run along its 90° cone. The slice tables' walk of such a ray found that
/// edge again within f32 rounding at every step and ran into its cap, and the frame was refused
/// (the walk's least piece width now doubles: docs/method.md, "The exact walk"); the scene must
/// be 1280×720 for the ray to hit it. `cells` is within 1e-3 (9.7e-4). The slice tables were
/// 2.8e-3 off with 32 γ rows; a lamp this far now gets a far lamp's layout (64 rows, stricter
/// agreement of short pieces: `SliceLayout::FAR`; docs/method.md, "A lamp 78 attenuation
/// lengths away").
#[test]
fn a_far_lamp_along_the_horizon_matches_the_integrator_with_cells_and_tables() {
    let scene = scene("found/horizon-cone.toml");
    let state = FrameState::of_scene(&scene);
    let cpu = reference::render(&scene, &state, &|| {});
    let (walked, c) = gpu_against_image(&mut renderer_with(&scene, "cells"), &state, &cpu, "horizon cone, cells");
    assert!(walked.all_finite());
    assert_layers_within_1e_3(&c, "horizon cone, cells", &["RGB", "airlight"]);
    let (tables, c) = gpu_against_image(&mut renderer_with(&scene, "table"), &state, &cpu, "horizon cone, table");
    assert!(tables.all_finite());
    assert_layers_within_1e_3(&c, "horizon cone, table", &["RGB", "airlight"]);
}

/// A lamp of each web system in one scene (types A, B and C: the shaders choose per lamp).
#[test]
fn three_web_systems_in_one_scene_match_the_integrator() {
    let c = with_method("three-webs.toml", "table");
    assert_within_1e_3(&c, "three webs");
}

/// Stiff cases with profiles: a low beam 3 cm beside the view rays and aimed along them, a
/// high beam 2 km behind the camera in 50 m fog, a street light 2 cm above the eye, HG 0.9, sky.
#[test]
fn stiff_profile_scene_is_finite_and_matches_the_integrator() {
    let c = with_method("profile-extreme.toml", "table");
    assert_within_1e_3(&c, "stiff profiles");
}

/// The other methods on the headlamps, each held to about twice its measured error on lavapipe
/// (quad:128 2.9e-1, dn 8.2 and dn:64 1.9: neither follows the 1° cut-off; docs/method.md).
#[test]
fn sampling_and_great_circle_methods_within_their_measured_bounds() {
    let scene = scene("headlamps.toml");
    let state = FrameState::of_scene(&scene);
    let cpu = reference::render(&scene, &state, &|| {});
    for (method, bound) in [("quad:128", 0.6), ("dn", 17.0), ("dn:64", 4.0)] {
        let (gpu, c) = gpu_against_image(&mut renderer_with(&scene, method), &state, &cpu, method);
        assert!(gpu.all_finite(), "{method}: non-finite values");
        let worst = max_of(&c, "RGB");
        assert!(worst < bound, "{method}: max relative error {worst:.3e} above its bound {bound}");
        assert!(max_of(&c, "surface") < 1e-3, "{method}: surfaces are lit by the same profile");
    }
}

/// The simulator's shape: one renderer; the car drives 6 m on and turns 4° left; every frame
/// against the integrator.
#[test]
fn one_renderer_follows_moving_and_turning_headlamps() {
    let scene = scene("headlamps.toml");
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    for step in 1..3 {
        let mut state = FrameState::of_scene(&scene);
        let yaw = (4.0f64 * step as f64).to_radians();
        let aim = [-yaw.sin(), 0.0, -yaw.cos()];
        for light in &mut state.lights {
            light.position[2] -= 3.0 * step as f64;
            let Emitter::Profile { frame, .. } = &mut light.emitter else { panic!("profile lights") };
            *frame = LightFrame::new(aim, [0.0, 1.0, 0.0]).unwrap();
        }
        state.camera.position[2] -= 3.0 * step as f64;
        state.camera.look_at[2] -= 3.0 * step as f64;
        let (_, c) = gpu_against_reference(&scene, &mut renderer, &state, &format!("frame {step}"));
        assert_within_1e_3(&c, &format!("frame {step}"));
        // Turned lamps see the eye from another side: both are rebuilt.
        assert_eq!(renderer.frame_table_stats().expect("slice tables").built, 2, "frame {step}");
    }
    // A frame's lights are of the kinds the renderer compiled: no point lights here.
    let mut state = FrameState::of_scene(&scene);
    state.lights[1].emitter = Emitter::Point;
    let err = renderer.render(&state).expect_err("a point light in a profile-only renderer").to_string();
    assert!(err.contains("light[1]") && err.contains("shader code was left out"), "{err}");
}

/// The scene's state with the camera and its lamps driven 2.5 m along -z for each `step`: the
/// lamps hold their pose against the camera (the ego car's headlamps).
fn driven(scene: &brume_render::Scene, step: usize) -> FrameState {
    let mut state = FrameState::of_scene(scene);
    for light in &mut state.lights {
        light.position[2] -= 2.5 * step as f64;
    }
    state.camera.position[2] -= 2.5 * step as f64;
    state.camera.look_at[2] -= 2.5 * step as f64;
    state
}

/// The ego car's headlamps move with the camera: their slice tables are built on the first frame
/// and kept after it, and the kept tables still give the integrator's image.
#[test]
fn camera_fixed_headlamps_keep_their_slice_tables() {
    let scene = scene("headlamps.toml");
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    for step in 0..3 {
        let state = driven(&scene, step);
        if step < 2 {
            renderer.render(&state).expect("frame");
        } else {
            let (_, c) = gpu_against_reference(&scene, &mut renderer, &state, "kept tables");
            assert_within_1e_3(&c, "kept tables");
        }
        let stats = renderer.frame_table_stats().expect("profile lights have per-frame tables");
        let (built, kept) = if step == 0 { (2, 0) } else { (0, 2) };
        assert_eq!((stats.built, stats.kept), (built, kept), "frame {step}: {stats:?}");
    }
}

/// Pixel records (`RendererOptions::pixel_records`): the ego car's two low beams ride with a
/// camera that drives 2.5 m a frame over four frames. The first frame reads the slice tables;
/// the second finds the lamps where they were relative to the camera and starts each one's
/// record in the background, reading the tables still; the test then waits for the builds
/// (`Renderer::wait_for_pixel_records`), and the third and fourth frames read the records.
/// Every frame against the integrator; the frames whose lamps are all read from records run the
/// scatter pass's variant without slice code.
#[test]
fn lamps_fixed_to_a_moving_camera_are_read_from_their_pixel_records() {
    let scene = scene("headlamps.toml");
    let mut renderer = Renderer::new(&scene, &RendererOptions { pixel_records: true, ..options() }).expect("renderer");
    for step in 0..4 {
        let state = driven(&scene, step);
        let label = format!("records, frame {step}");
        let (_, c) = gpu_against_reference(&scene, &mut renderer, &state, &label);
        assert_within_1e_3(&c, &label);
        let stats = renderer.frame_table_stats().expect("profile lights have per-frame tables");
        let (recorded, built, pending) = [(0, 0, 0), (0, 0, 2), (2, 2, 0), (2, 0, 0)][step];
        assert_eq!((stats.recorded, stats.records_built, stats.records_pending), (recorded, built, pending), "{label}: {stats:?}");
        if step == 1 {
            renderer.wait_for_pixel_records();
        }
        eprintln!("{label}: {} bytes of records; max relative error {:.3e}", stats.record_bytes, max_of(&c, "RGB"));
    }
}

/// A mixed frame: the ego car's headlamps ride with a moving camera while two street lights stay
/// on the road, so their pose against the camera changes every frame. Once their records are
/// built the headlamps are read from them, in the scatter pass's loop of its own and outside the
/// tile lists, and get no slice tables; the street lights get tables built for each frame. Each frame against the integrator (which fails on a validation error),
/// culled (four lamps) and not.
#[test]
fn a_frame_mixing_recorded_and_moving_lamps_matches_the_integrator() {
    let scene = scene("headlamps-and-street-lights.toml");
    for cull in [true, false] {
        let mut o = RendererOptions { pixel_records: true, ..options() };
        if !cull {
            o.cull = None;
        }
        let mut renderer = Renderer::new(&scene, &o).expect("renderer");
        assert_eq!(renderer.variant().cull.is_some(), cull);
        for step in 0..4 {
            // The camera and the headlamps 2.5 m along -z per step; the street lights stay.
            let mut state = driven(&scene, step);
            for light in &mut state.lights[2..] {
                light.position[2] += 2.5 * step as f64;
            }
            let label = format!("mixed frame {step}, {}", if cull { "culled" } else { "not culled" });
            let (_, c) = gpu_against_reference(&scene, &mut renderer, &state, &label);
            assert_within_1e_3(&c, &label);
            let stats = renderer.frame_table_stats().expect("profile lights have per-frame tables");
            // (recorded, records built, pending, slice tables built, kept)
            let expected = [(0, 0, 0, 4, 0), (0, 0, 2, 2, 2), (2, 2, 0, 2, 0), (2, 0, 0, 2, 0)][step];
            let seen = (stats.recorded, stats.records_built, stats.records_pending, stats.built, stats.kept);
            assert_eq!(seen, expected, "{label}: {stats:?}");
            if step == 1 {
                renderer.wait_for_pixel_records();
            }
            eprintln!("{label}: max relative error {:.3e}", max_of(&c, "RGB"));
        }
    }
}

/// Pixel records on the profile scenes with their own hard cases: the sharp-edged spot whose
/// cone edge the view rays run along, profile-extreme (a lamp 3 cm beside the rays, one 2 km
/// away, one 2 cm from the eye), the floodlight (a type B web), the demo scene (street lights
/// and headlamps, point lights beside them), and the small scenes that property tests found
/// hard for the slice tables (`found/`: dense fog behind the eye, coarse webs, the antipode in
/// view; not the 1280×720 horizon cone). The camera is still, so every lamp holds its pose: the
/// second frame starts their records, and after the test waits for them the third reads them
/// all from records, with the scatter pass's variant that has no slice code; that frame
/// against the integrator, in every layer that has samples. The sharp
/// spot's airlight layer is held to the bound of `sharp_edged_spot_matches_the_integrator`
/// (1.5e-3: its one road pixel where f32 depth is the limit).
#[test]
fn profile_scenes_read_from_pixel_records_match_the_integrator() {
    let found = ["antipode-in-view", "behind-eye", "coarse-sphere", "corner-lit", "dense-behind-2", "dense-behind", "dense-coarse"]
        .into_iter()
        .chain(["dense-far", "end-window", "quadrant-coarse", "slices-seam"])
        .map(|n| format!("found/{n}.toml"));
    let named = ["sharp-spot.toml", "profile-extreme.toml", "floodlight.toml", "night-road-fog-small.toml"].map(String::from);
    for name in named.into_iter().chain(found) {
        let scene = scene(&name);
        let mut renderer = Renderer::new(&scene, &RendererOptions { pixel_records: true, ..options() }).expect("renderer");
        let state = FrameState::of_scene(&scene);
        renderer.render(&state).expect("the first frame");
        renderer.render(&state).expect("the frame that starts the records");
        renderer.wait_for_pixel_records();
        let (_, c) = gpu_against_reference(&scene, &mut renderer, &state, &format!("{name}, records"));
        let stats = renderer.frame_table_stats().expect("profile lights have per-frame tables");
        let lamps = state.lights.iter().filter(|l| matches!(l.emitter, Emitter::Profile { .. })).count();
        assert_eq!(stats.recorded, lamps - stats.skipped, "{name}: every lamp with tables read from its record: {stats:?}");
        let bound = |layer: &str| if name == "sharp-spot.toml" && layer == "airlight" { 1.5e-3 } else { 1e-3 };
        assert!(c.layer("airlight").expect("layer").samples > 0, "{name}: no airlight compared");
        for l in c.layers.iter().filter(|l| l.samples > 0) {
            assert!(l.max < bound(l.layer), "{name}: {} max relative error {:.3e} at pixel {}", l.layer, l.max, l.worst_pixel);
        }
    }
}

/// The f64 mirror of the slice tables on every pixel of a scene of profile lights: per pixel,
/// its relative error against the integrator's airlight (red; samples above 1e-6 of the
/// largest) and whether any lamp's ray was walked because its two neighbouring slices disagree.
fn mirror_against_integrator(name: &str) -> Vec<(f64, bool)> {
    use brume_render::camera::CameraBasis;
    use brume_render::methods::slices;
    let scene = scene(name);
    let state = FrameState::of_scene(&scene);
    let cpu = reference::render(&scene, &state, &|| {});
    let camera = CameraBasis::new(&state.camera, scene.width, scene.height);
    let medium = &scene.medium;
    let pixels = (scene.width * scene.height) as usize;
    let (mut mine, mut walked) = (vec![0.0; pixels], vec![false; pixels]);
    for light in &state.lights {
        let Emitter::Profile { profile, frame } = &light.emitter else { panic!("{name}: profile lights only") };
        let prof = &scene.profiles[*profile].profile;
        let layout = slices::layout_for(medium.extinction, camera.eye, light.position);
        let tables = slices::build_lamp(prof, frame, &medium.phase, medium.extinction, &camera, light.position, layout);
        let lookup = tables.lookup(0, prof, frame, medium.phase);
        for j in 0..scene.height {
            for i in 0..scene.width {
                let k = (j * scene.width + i) as usize;
                let r = camera.ray(i, j);
                let n = r.iter().map(|x| x * x).sum::<f64>().sqrt();
                let (a, w) = lookup.airlight_and_walked(camera.eye, r.map(|x| x / n), cpu.depth[k] as f64, light.position);
                mine[k] += light.intensity[0] * medium.scattering()[0] * a;
                walked[k] |= w;
            }
        }
    }
    let largest = cpu.airlight.iter().map(|a| a[0] as f64).fold(0.0, f64::max);
    (0..pixels)
        .filter(|&k| cpu.airlight[k][0] as f64 > 1e-6 * largest)
        .map(|k| {
            let exact = cpu.airlight[k][0] as f64;
            ((mine[k] - exact).abs() / exact, walked[k])
        })
        .collect()
}

/// Where the two slices around a ray disagree (its slice grazes the spot's cone edge), the ray
/// is walked; on the headlamps no ray is, so the fallback costs them nothing.
#[test]
fn rays_whose_slices_disagree_are_walked_and_only_there() {
    let spot = mirror_against_integrator("sharp-spot.toml");
    let walked: Vec<f64> = spot.iter().filter(|(_, w)| *w).map(|(e, _)| *e).collect();
    let worst_walked = walked.iter().copied().fold(0.0, f64::max);
    let worst = spot.iter().map(|(e, _)| *e).fold(0.0, f64::max);
    assert!(!walked.is_empty(), "no ray of the sharp spot was walked");
    // 411 of the 3295 lit pixels (2.9 % of all 14 400) since rays whose body crosses the dark
    // edge are walked where their slices are 2 % apart (DARK_DISAGREEMENT; 20 % elsewhere): 179
    // before that (and before the web was trimmed to its light). The fallback stays a minority.
    assert!(walked.len() * 5 < spot.len(), "{} of {} lit pixels walked", walked.len(), spot.len());
    assert!(worst_walked < 1e-3, "walked rays {worst_walked:.3e} off the integrator");
    // Before the fallback the mirror was 46 off here; 5.9e-2 before the web was trimmed to its
    // light, 1.0e-2 before DARK_DISAGREEMENT, 6.7e-4 now.
    assert!(worst < 1e-3, "sharp spot: mirror {worst:.3e} off the integrator");
    // On the headlamps few rays are: none before 2026-12-20, since then the rays with a short
    // piece read by the end cells whose slices are more than 2 % apart (LampSlices::disagreement;
    // 56 of 13 440 lit pixels, 0.4 %: the headlamp pair's scatter pass showed no change).
    let lamps = mirror_against_integrator("headlamps.toml");
    let walked = lamps.iter().filter(|(_, w)| *w).count();
    println!("headlamps: {walked} of {} lit pixels walked", lamps.len());
    assert!(walked * 100 < lamps.len(), "{walked} of {} headlamp pixels walked", lamps.len());
}

/// In dense fog (σt = 1, the lamp 16 m away: `found/dense-coarse.toml`) the kernel's weight
/// moves along the ray between neighbouring γ rows, so that their blend was 16 % off; such rays
/// are told by the rows' disagreement on the weighted mean of I from the eye, and walked. In the
/// headlamps' and the demo's fog few rays are walked, none for this (above and below).
#[test]
fn rays_whose_rows_disagree_are_walked() {
    let dense = mirror_against_integrator("found/dense-coarse.toml");
    let walked = dense.iter().filter(|(_, w)| *w).count();
    assert!(walked * 2 > dense.len(), "{walked} of {} lit pixels walked", dense.len());
    let worst = dense.iter().map(|(e, _)| *e).fold(0.0, f64::max);
    assert!(worst < 1e-3, "dense-coarse: mirror {worst:.3e} off the integrator");
    // In the demo's fog only the few rays with a short end piece whose slices are 2 % apart
    // (above: 99 of 14 400 pixels).
    let demo = mirror_against_integrator("night-road-fog-small.toml");
    let walked = demo.iter().filter(|(_, w)| *w).count();
    println!("demo: {walked} of {} lit pixels walked", demo.len());
    assert!(walked * 100 < demo.len(), "{walked} of {} pixels of the demo scene walked", demo.len());
}

/// `brume report`'s profile report has a row for `table` read from pixel records (the lamps
/// fixed to the camera's path), measured like the others against the integrator: every lamp
/// read from its record, within 1e-3, and the records' one build given.
#[test]
fn the_profile_report_has_a_pixel_records_row() {
    let dir = temp_dir("report-records");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let text = std::fs::read_to_string(root().join("tests/scenes/headlamps.toml")).unwrap();
    let assets = root().join("assets");
    let text =
        text.replace("width = 160", "width = 48").replace("height = 90", "height = 27").replace("../../assets", assets.to_str().unwrap());
    write(&scenes, "headlamps.toml", &text);
    let out = dir.join("out");
    let o = brume()
        .args([
            "report",
            "--only",
            "profiles",
            "--frames",
            "1",
            "--profile-scenes",
            scenes.to_str().unwrap(),
            "--output",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("error-vs-runtime-profiles.md")).unwrap();
    let row = md.lines().find(|l| l.starts_with("| `table + records` |")).unwrap_or_else(|| panic!("no records row:\n{md}"));
    // | variant | scatter | max | p99 | mean |
    let max: f64 = row.split('|').nth(3).unwrap().trim().parse().unwrap_or_else(|e| panic!("{row}: {e}"));
    assert!(max < 1e-3, "{row}");
    assert!(md.contains("| `table` |"), "{md}");
    assert!(md.contains("`table + records`: 2 lamp(s) read from pixel records, built once"), "{md}");
}
