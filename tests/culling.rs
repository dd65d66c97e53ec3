//! Light culling (issue 13, item 1): the light it leaves out is below ε of each pixel's total
//! (and the surfaces' share of it below its share of ε), on a street of 40 lamps and on a scene
//! built to catch a culling that is not conservative;
//! and the culled image is within 1e-3 of the integrator.

mod common;

use brume_render::cull::CullSettings;
use brume_render::methods::FrameTableStats;
use brume_render::{FrameImages, FrameState, Renderer, RendererOptions};

fn render(name: &str, cull: Option<CullSettings>) -> (FrameImages, brume_render::Scene) {
    let (image, scene, _) = render_with_stats(name, cull);
    (image, scene)
}

/// The frame, and its slice tables' stats (profile scenes).
fn render_with_stats(name: &str, cull: Option<CullSettings>) -> (FrameImages, brume_render::Scene, Option<FrameTableStats>) {
    let scene = common::scene(name);
    // Room for every walk from the first frame (the city asks for 2.6 per pixel at 160×90, and
    // 5.5 in one dispatch of 16 lights without culling): where the walk list is full, a pixel's
    // remaining profile lights are walked whole, which is as exact but not the same sum as the
    // tables, and culled and unculled frames would differ by more than ε where one filled up and
    // the other did not.
    let room = 16 * scene.width as u64 * scene.height as u64;
    let walk_items = Some(room);
    let mut r = Renderer::new(&scene, &RendererOptions { cull, walk_items, ..common::options() }).expect("renderer");
    assert_eq!(r.variant().cull, cull, "culling compiled in as asked");
    let (image, times) = r.render(&FrameState::of_scene(&scene)).expect("frame");
    assert_eq!(r.context().validation_errors(), 0, "{:#?}", r.context().validation_messages());
    assert!(times.walk_items as u64 <= room, "{name}: the walk list filled up: {} walks", times.walk_items);
    (image, scene, r.frame_table_stats())
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

fn check(name: &str) {
    let (all, scene) = render(name, None);
    // Without culling a scene of more than LIGHTS_PER_DISPATCH lights is evaluated in batches
    // of dispatches, each adding to the one before: their sum against the integrator.
    let cpu = brume_reference::reference::render(&scene, &FrameState::of_scene(&scene), &|| {});
    let batches = brume_render::passes::scatter::ScatterPass::batches(false, scene.lights.len());
    let c = brume_reference::compare::compare(&all, &cpu).expect("same size");
    println!("{name}: --no-cull in {batches} dispatch(es): RGB max relative error {:.2e}", c.layer("RGB").expect("RGB").max);
    common::assert_layers_within_1e_3(&c, &format!("{name} --no-cull"), &["RGB"]);
    let eps = [1e-4, 1e-2];
    let mut evaluated = Vec::new();
    for e in eps {
        let (culled, _) = render(name, Some(CullSettings { epsilon: e, ..Default::default() }));
        let (diff, _) = common::max_relative(&culled.radiance, &all.radiance);
        let m = mean(&culled.lights_evaluated);
        println!(
            "{name}: ε = {e:e}: max relative difference to --no-cull {diff:.2e}; lights evaluated per pixel {m:.2} of {}",
            scene.lights.len()
        );
        // ε, and f32's rounding of sums taken in another order.
        assert!(diff <= e + 1e-6, "{name}: culling with ε = {e:e} left out {diff:e} of a pixel");
        evaluated.push(m);
        check_surface(name, &culled, &all, e);
        if e == 1e-4 {
            let c = brume_reference::compare::compare(&culled, &cpu).expect("same size");
            common::assert_layers_within_1e_3(&c, &format!("{name} culled"), &["RGB"]);
        }
    }
    assert!(mean(&all.lights_evaluated) == scene.lights.len() as f64, "without culling every light is evaluated");
    assert!(evaluated[1] < evaluated[0], "a larger ε leaves out more lights: {evaluated:?}");
}

/// The raster pass's share of ε: what it leaves out of a surface is at most
/// `SURFACE_SHARE` · ε of that surface's light, and it does leave lights out.
fn check_surface(name: &str, culled: &FrameImages, all: &FrameImages, e: f64) {
    let share = CullSettings { epsilon: e, ..Default::default() }.surface_epsilon();
    let (diff, at) = common::max_relative(&culled.surface, &all.surface);
    let lit = |v: &[f32]| {
        let lit: Vec<f32> = v.iter().copied().filter(|&x| x > 0.0).collect();
        (mean(&lit), lit.len())
    };
    let ((m, n), (m_all, n_all)) = (lit(&culled.surface_lights_evaluated), lit(&all.surface_lights_evaluated));
    println!("{name}: ε = {e:e}: surfaces: max relative difference to --no-cull {diff:.2e} at pixel {at}; lights per surface pixel {m:.2} (all: {m_all:.2})");
    assert!(diff <= share + 1e-6, "{name}: the raster pass left out {diff:e} of pixel {at}'s surface light (share of ε: {share:e})");
    assert!(n > 0 && n == n_all, "the same surface pixels are lit ({n} against {n_all})");
    assert!(m < m_all, "{name}: culling the surfaces' lighting evaluates {m} lights per pixel against {m_all}");
}

#[test]
fn culling_a_street_of_forty_lamps_leaves_out_less_than_epsilon() {
    check("many-lamps.toml");
}

#[test]
fn culling_the_adversarial_scene_leaves_out_less_than_epsilon() {
    check("cull-adversarial.toml");
}

#[test]
fn scenes_with_few_lights_are_not_culled() {
    let scene = common::scene("light-ahead.toml");
    let r = Renderer::new(&scene, &common::options()).unwrap();
    assert_eq!(r.variant().cull, None);
}

/// The city of issue 13 at 160×90 (`tools/make_city.py --size 160 90`): 120 street lights
/// (30 EULUMDAT), 10 oncoming cars' and the ego car's low beams. The integrator is left out
/// here (142 lights, 52 of them profiles: minutes on 2 cores); the per-frame renderers and
/// the culling bound are checked against it above and in brume-tables.
#[test]
fn culling_the_city_leaves_out_less_than_epsilon() {
    let (all, scene, all_stats) = render_with_stats("city-small.toml", None);
    let (culled, _, stats) = render_with_stats("city-small.toml", Some(CullSettings::default()));
    // The lamps far down the road are in no pixel's list: they get no slice tables.
    let (stats, all_stats) = (stats.expect("slice tables"), all_stats.expect("slice tables"));
    println!(
        "city-small.toml: slice tables for {} lamps, {} culled from every pixel (without culling: {})",
        stats.built, stats.skipped, all_stats.built
    );
    assert!(stats.skipped > 0 && all_stats.skipped == 0 && stats.built + stats.skipped == all_stats.built);
    let (diff, at) = common::max_relative(&culled.radiance, &all.radiance);
    let m = mean(&culled.lights_evaluated);
    let max = culled.lights_evaluated.iter().copied().fold(0.0f32, f32::max);
    println!("city-small.toml: max relative difference to --no-cull {diff:.2e} at pixel {at}; lights evaluated per pixel {m:.2} (max {max}) of {}", scene.lights.len());
    assert!(diff <= brume_render::cull::DEFAULT_EPSILON + 1e-6, "culling left out {diff:e} of pixel {at}");
    check_surface("city-small.toml", &culled, &all, brume_render::cull::DEFAULT_EPSILON);
    assert!(culled.all_finite() && all.all_finite());
    assert!(m < scene.lights.len() as f64 / 3.0, "culling the city evaluates {m} lights per pixel");
}

/// `brume render --explain` says what culling did: lights per tile, lights culled from the
/// whole frame, lights evaluated per pixel by both passes.
#[test]
fn explain_reports_the_lights_culling_kept() {
    let dir = common::temp_dir("culling-explain");
    let out = dir.join("street.exr");
    let scene = common::root().join("tests/scenes/many-lamps.toml");
    let r = common::brume().args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "--explain"]).output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = String::from_utf8_lossy(&r.stdout);
    for needle in [
        "culling: ",
        "tiles: lights listed per tile mean",
        "in no tile's list",
        "scatter pass: lights evaluated per pixel mean",
        "raster pass: lights evaluated per surface pixel mean",
    ] {
        assert!(text.contains(needle), "--explain lacks {needle:?}:\n{text}");
    }
}
