//! Leave out what a scene does not need: the variant of every committed scene, no scatter pass
//! without fog, the all-features build giving the same image, and the table cache.

mod common;
use brume_reference::compare;
use brume_render::{exr_io, FrameState, Pass, Renderer, RendererOptions, Scene, Variant};
use common::*;
use std::path::Path;

/// (file, scatter pass, phase functions compiled in, grey path, layers besides R, G, B, light kinds)
type Expected = (&'static str, bool, &'static [&'static str], bool, &'static [&'static str], &'static [&'static str]);
const EXPECTED: &[Expected] = &[
    ("assets/scenes/street-lights.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/two-lights-fog.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/two-lights-clear.toml", false, &[], true, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/light-ahead.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/light-behind.toml", true, &["isotropic"], false, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/light-near-rays.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/clear-night.toml", false, &[], true, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/hazy-depth-only.toml", true, &["nishita-hazy"], false, &["depth"], &["point"]),
    ("tests/scenes/extreme.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/report/dense-fog-near-light.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/report/forward-hg.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/report/light-behind-camera.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/report/light-fog-distant-light.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/report/rayleigh.toml", true, &["rayleigh"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/night-road-fog.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("assets/scenes/report-profiles/headlamps.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("assets/scenes/report-profiles/night-road-fog.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    (
        "assets/scenes/report-profiles/street-light-and-point.toml",
        true,
        &["isotropic"],
        true,
        &["surface", "airlight", "depth"],
        &["point", "profile"],
    ),
    ("tests/scenes/headlamps.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/night-road-fog-small.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/constant-profile.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/profile-extreme.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/sharp-spot.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/floodlight.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/headlamps-and-street-lights.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/three-webs.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/lamps-out-of-view.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["profile"]),
    ("tests/scenes/constant-point.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/many-lamps.toml", true, &["isotropic"], true, &["surface", "airlight", "depth"], &["point"]),
    ("tests/scenes/cull-adversarial.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/city-night-fog.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point", "profile"]),
    ("tests/scenes/city-small.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point", "profile"]),
    ("tests/scenes/dynamic-lights.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point", "profile"]),
    ("assets/scenes/city/lights-10.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/city/lights-30.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/city/lights-100.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point"]),
    ("assets/scenes/city/lights-300.toml", true, &["hg"], true, &["surface", "airlight", "depth"], &["point"]),
];

#[test]
fn every_committed_scene_gets_the_expected_variant() {
    let mut seen = 0;
    for dir in ["assets/scenes", "assets/scenes/report", "assets/scenes/report-profiles", "assets/scenes/city", "tests/scenes"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().map(|e| e != "toml").unwrap_or(true) {
                continue;
            }
            let rel = format!("{dir}/{}", path.file_name().unwrap().to_string_lossy());
            let (_, scatter, phases, grey, layers, kinds) =
                EXPECTED.iter().find(|e| e.0 == rel).unwrap_or_else(|| panic!("{rel}: add its expected variant to this test"));
            let scene = Scene::load(&path).unwrap();
            let v = Variant::for_scene(&scene, true);
            println!("{rel}:\n  {}", v.explain().join("\n  "));
            assert_eq!(v.scatter, *scatter, "{rel}: scatter pass");
            assert_eq!(v.phases.iter().map(|p| p.model_name()).collect::<Vec<_>>(), *phases, "{rel}: phases");
            assert_eq!(v.grey, *grey, "{rel}: grey path");
            assert_eq!(v.layers.names(), *layers, "{rel}: layers");
            assert_eq!(v.light_kinds.iter().map(|k| k.name()).collect::<Vec<_>>(), *kinds, "{rel}: light kinds");
            seen += 1;
        }
    }
    assert_eq!(seen, EXPECTED.len(), "a listed scene is missing");
}

/// Only the light kinds a scene has are compiled: no profile sampling, buffer or binding for a
/// point-light scene; no point-light branch, tail table or binding for a profile-only one.
#[test]
fn light_kinds_a_scene_lacks_are_left_out_of_the_shaders_and_bindings() {
    use brume_render::gpu::program;
    use brume_render::methods::MethodInputs;
    use brume_render::passes::scatter::ScatterPass;
    use brume_render::LightKind;
    let plan = |name: &str, method: &str| {
        let mut v = Variant::for_scene(&scene(name), true);
        v.method = method.parse().unwrap();
        let s = scene(name);
        let profile_lights = s.lights.iter().filter(|l| l.kind() == LightKind::Profile).count();
        let inputs = MethodInputs { phases: &v.phases, profiles: &s.profiles, kinds: &v.light_kinds, profile_lights, pixel_records: false };
        let resources = v.method.imp().resources(&inputs);
        let frame_buffers = v.method.imp().frame_tables(&inputs).map(|t| t.buffers()).unwrap_or_default();
        let interface = ScatterPass::interface(
            if v.has_kind(LightKind::Profile) { s.profiles.len().max(1) } else { 0 },
            s.lights.len(),
            &resources,
            &frame_buffers,
            v.method.imp().lists_walks(&inputs),
        );
        let names: Vec<String> = interface.entries().iter().map(|e| e.name.clone()).collect();
        (program::scatter_program(&v, &inputs, &interface), names)
    };
    let has = |p: &program::Program, name: &str| p.defines.iter().any(|(k, _)| k == name);
    let method_file = |p: &program::Program| p.generated.iter().find(|(n, _)| n == "method.glsl").unwrap().1.clone();
    let (point, bindings) = plan("light-ahead.toml", "table");
    assert!(has(&point, "POINT_LIGHTS") && !has(&point, "PROFILE_LIGHTS"));
    assert!(bindings.contains(&"tail_table".to_string()) && !bindings.iter().any(|b| b.starts_with("profile")), "{bindings:?}");
    assert!(!bindings.iter().any(|b| b.starts_with("slice") || b.starts_with("walk")), "{bindings:?}");
    assert_eq!(method_file(&point), "#include \"point_table.glsl\"\n");
    // Under `cells` a profile-only scene needs no table at all.
    let (profile, bindings) = plan("headlamps.toml", "cells");
    assert!(has(&profile, "PROFILE_LIGHTS") && !has(&profile, "POINT_LIGHTS"));
    assert!(!bindings.contains(&"tail_table".to_string()) && !bindings.contains(&"circle_data".to_string()), "{bindings:?}");
    assert!(bindings.contains(&"profile_dir".to_string()), "{bindings:?}");
    // The cell walk is the method itself: no walk list and no walk pass.
    assert!(!bindings.iter().any(|b| b.starts_with("walk")), "{bindings:?}");
    assert_eq!(method_file(&profile), "#include \"profile_cells.glsl\"\n");
    let cells = Renderer::new(&scene("headlamps.toml"), &RendererOptions { method: "cells".parse().unwrap(), ..options() }).unwrap();
    assert!(cells.table_sources().is_empty(), "a profile-only scene needs no table under cells");
    // Under `table` (slices) it needs the slice buffers and the tail table of its phase
    // function only (the slices' kernel weight), and no point-light code.
    let (profile, bindings) = plan("headlamps.toml", "table");
    assert!(has(&profile, "PROFILE_LIGHTS") && !has(&profile, "POINT_LIGHTS"));
    for b in ["slice_lamps", "slice_floats", "slice_uints", "tail_table", "profile_dir", "walk_pixels", "walk_items"] {
        assert!(bindings.contains(&b.to_string()), "{b}: {bindings:?}");
    }
    assert!(method_file(&profile).contains("profile_slices.glsl"), "{}", method_file(&profile));
    let renderer = Renderer::new(&scene("headlamps.toml"), &options()).unwrap();
    assert_eq!(renderer.passes(), [Pass::Raster, Pass::Scatter, Pass::Walk, Pass::Readback]);
    assert_eq!(cells.passes(), [Pass::Raster, Pass::Scatter, Pass::Readback]);
    let sources: Vec<&str> = renderer.table_sources().iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(sources, ["hg tail table"], "only the phase function's tail table");
    let points = Renderer::new(&scene("light-ahead.toml"), &options()).unwrap();
    // The profile sampling adds SPIR-V only where it is compiled in.
    assert!(renderer.scatter_spirv_bytes() > points.scatter_spirv_bytes());
    // Only the web systems of the scene's profiles: type A (the low beams); B and C (the
    // floodlight, the street light) only where a profile has them.
    assert!(has(&profile, "PROFILE_WEB_A") && !has(&profile, "PROFILE_WEB_B") && !has(&profile, "PROFILE_WEB_C"));
    let (flood, _) = plan("floodlight.toml", "table");
    assert!(has(&flood, "PROFILE_WEB_B") && !has(&flood, "PROFILE_WEB_A") && !has(&flood, "PROFILE_WEB_C"));
    let (three, _) = plan("three-webs.toml", "table");
    assert!(["PROFILE_WEB_A", "PROFILE_WEB_B", "PROFILE_WEB_C"].iter().all(|d| has(&three, d)));
    let explained = Variant::for_scene(&scene("floodlight.toml"), true).explain().join("\n");
    assert!(explained.contains("left out: the code of web type(s) A, C"), "{explained}");
    // One system's code is smaller than all three's.
    let one = Renderer::new(&scene("floodlight.toml"), &options()).unwrap();
    let all = Renderer::new(&scene("three-webs.toml"), &options()).unwrap();
    assert!(one.scatter_spirv_bytes() < all.scatter_spirv_bytes());
}

#[test]
fn a_scene_without_fog_runs_no_scatter_pass_and_matches_the_integrator() {
    let scene = scene("clear-night.toml");
    let mut renderer = Renderer::new(&scene, &options()).expect("renderer");
    assert_eq!(renderer.passes(), [Pass::Raster, Pass::Readback]);
    assert_eq!(renderer.table_bytes(), 0);
    assert!(renderer.table_sources().is_empty());
    let (gpu, c) = gpu_against_reference(&scene, &mut renderer, &FrameState::of_scene(&scene), "clear night");
    // No medium: the airlight is exactly zero, and the image is the surface layer.
    assert!(gpu.airlight.iter().flatten().all(|&x| x == 0.0));
    assert_eq!(gpu.radiance, gpu.surface);
    assert_layers_within_1e_3(&c, "clear night", &["RGB", "surface"]);
    let depth = c.layer("depth").unwrap();
    assert!(depth.max < 1e-4, "depth from the depth buffer: {:e}", depth.max);
}

#[test]
fn the_all_features_variant_renders_the_same_images() {
    for name in ["light-ahead.toml", "light-behind.toml", "clear-night.toml", "hazy-depth-only.toml"] {
        let scene = scene(name);
        let state = FrameState::of_scene(&scene);
        let mut pruned = Renderer::new(&scene, &options()).unwrap();
        let mut full = Renderer::new(&scene, &RendererOptions { prune: false, ..options() }).unwrap();
        assert!(full.passes().contains(&Pass::Scatter));
        assert_eq!(full.table_sources().len(), 5, "{name}: all five phase functions are tabulated");
        let (a, _) = pruned.render(&state).unwrap();
        // The all-features tables share one grid fine enough for every phase function, so the
        // images differ by the tables' interpolation error (each below 5e-4 of the integrator).
        let (b, c_full) = gpu_against_reference(&scene, &mut full, &state, &format!("{name}, all features"));
        assert_layers_within_1e_3(&c_full, name, &["RGB"]);
        let c = compare::compare(&a, &b).unwrap();
        let rgb = c.layer("RGB").unwrap();
        println!("{name}: pruned against all-features: max {:.2e}", rgb.max);
        assert!(rgb.max < 2e-4, "{name}: {:e}", rgb.max);
        assert!(full.scatter_spirv_bytes() > pruned.scatter_spirv_bytes());
    }
}

/// The same for profile lights: the slice tables of the all-features variant are built with
/// the scene's phase function (they were built with the first one compiled in, isotropic, and
/// the headlamps in HG fog came out 15× too bright), and its image is within 1e-3 of the
/// integrator.
#[test]
fn the_all_features_variant_renders_profile_lights() {
    let scene = scene("headlamps.toml");
    let mut full = Renderer::new(&scene, &RendererOptions { prune: false, ..options() }).unwrap();
    let (_, c) = gpu_against_reference(&scene, &mut full, &FrameState::of_scene(&scene), "headlamps, all features");
    assert_within_1e_3(&c, "headlamps, all features");
}

#[test]
fn unrequested_layers_are_not_written() {
    let dir = temp_dir("layers");
    let out = dir.join("hazy.exr");
    let scene = root().join("tests/scenes/hazy-depth-only.toml");
    let r = brume().args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]).output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let frame = exr_io::read(&out).unwrap();
    assert!(!frame.depth.is_empty() && frame.surface.is_empty() && frame.airlight.is_empty());
}

fn render_explained(cache: &Path, out: &Path) -> String {
    let scene = root().join("tests/scenes/light-ahead.toml");
    let r = brume()
        .env("BRUME_CACHE_DIR", cache)
        .args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "--explain"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    String::from_utf8_lossy(&r.stdout).into_owned()
}

#[test]
fn the_table_cache_is_used_and_a_damaged_file_is_rebaked() {
    let dir = temp_dir("cache");
    let cache = dir.join("cache");
    let first = render_explained(&cache, &dir.join("1.exr"));
    assert!(first.contains("tail table, baked"), "{first}");
    let second = render_explained(&cache, &dir.join("2.exr"));
    assert!(second.contains("read from the disk cache"), "{second}");
    let image = |n: &str| exr_io::read(&dir.join(n)).unwrap().radiance;
    assert_eq!(image("1.exr"), image("2.exr"));

    let file = std::fs::read_dir(&cache).unwrap().next().unwrap().unwrap().path();
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let truncated = render_explained(&cache, &dir.join("3.exr"));
    assert!(truncated.contains("rejected: wrong length") && truncated.contains("baked"), "{truncated}");
    assert_eq!(image("1.exr"), image("3.exr"));

    let mut altered = std::fs::read(&file).unwrap();
    let k = altered.len() / 2;
    altered[k] ^= 0x40;
    std::fs::write(&file, &altered).unwrap();
    let damaged = render_explained(&cache, &dir.join("4.exr"));
    assert!(damaged.contains("rejected: checksum mismatch") && damaged.contains("baked"), "{damaged}");
    assert_eq!(image("1.exr"), image("4.exr"));
    let again = render_explained(&cache, &dir.join("5.exr"));
    assert!(again.contains("read from the disk cache"), "the rebaked table was stored: {again}");
}
