//! Lights added, removed and changed through the C ABI (issue 13, item 2): the frames equal
//! those of a renderer built for each frame's lights; the capacity given at open is kept.

use brume::*;
use brume_render::{FrameState, Renderer, RendererOptions, Scene};
use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};

fn message() -> String {
    unsafe { CStr::from_ptr(brume_last_error()) }.to_string_lossy().into_owned()
}

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/dynamic-lights.toml")
}

fn open(capacity: u32, struct_size: u32) -> (*mut BrumeRenderer, i32) {
    let path = CString::new(scene_path().to_str().unwrap()).unwrap();
    let options =
        BrumeOpenOptions { struct_size, mode: BRUME_MODE_STANDALONE, frames_in_flight: 1, light_capacity: capacity, pixel_records: 0 };
    let mut r = std::ptr::null_mut();
    let rc = unsafe { brume_open_with(path.as_ptr(), &options, &mut r) };
    (r, rc)
}

fn count(r: *mut BrumeRenderer) -> u32 {
    let mut n = 0;
    assert_eq!(unsafe { brume_light_count(r, &mut n) }, BRUME_OK, "{}", message());
    n
}

#[test]
fn lights_added_and_removed_through_the_c_abi_match_a_renderer_built_for_them() {
    std::env::set_var("BRUME_VALIDATION", "1");
    let v2 = std::mem::size_of::<BrumeOpenOptions>() as u32;
    let (r, rc) = open(12, v2);
    assert_eq!(rc, BRUME_OK, "{}", message());
    assert_eq!(count(r), 10);
    // Two more lamps like light 0 (a point lamp), one like light 8 (a street light), dimmed.
    let (mut i, mut j, mut k) = (0, 0, 0);
    unsafe {
        assert_eq!(brume_add_light(r, 0, [-3.9f32, 5.9, -130.0].as_ptr(), std::ptr::null(), 1.0, &mut i), BRUME_OK, "{}", message());
        assert_eq!(brume_add_light(r, 0, [3.9f32, 5.9, -150.0].as_ptr(), std::ptr::null(), 2.0, &mut j), BRUME_OK, "{}", message());
        assert_eq!(brume_add_light(r, 8, [3.9f32, 5.9, -85.0].as_ptr(), std::ptr::null(), 0.5, &mut k), BRUME_INVALID_ARGUMENT);
        assert!(message().contains("capacity"), "{}", message());
        // Removing light 1 moves the last (index 11) into its place.
        assert_eq!(brume_remove_light(r, 1), BRUME_OK, "{}", message());
        assert_eq!(brume_remove_light(r, 11), BRUME_INVALID_ARGUMENT, "index 11 is gone");
        assert_eq!(brume_add_light(r, 8, [3.9f32, 5.9, -85.0].as_ptr(), std::ptr::null(), 0.5, &mut k), BRUME_OK, "{}", message());
        // Light 7 (a low beam) off.
        assert_eq!(brume_set_light(r, 7, [2.45f32, 0.65, -1.8].as_ptr(), std::ptr::null(), 0.0), BRUME_OK, "{}", message());
        assert_eq!(brume_add_light(r, 99, [0.0f32, 5.0, -10.0].as_ptr(), std::ptr::null(), 1.0, &mut k), BRUME_INVALID_ARGUMENT);
    }
    assert_eq!((i, j, k), (10, 11, 11));
    assert_eq!(count(r), 12);
    let (w, h) = (160usize, 90usize);
    let mut rgba = vec![0f32; w * h * 4];
    assert_eq!(unsafe { brume_render(r, rgba.as_mut_ptr(), rgba.len()) }, BRUME_OK, "{}", message());

    // The same lights, as f64 from the same f32 positions, in a renderer built for them.
    let scene = Scene::load(&scene_path()).unwrap();
    let mut lights = scene.lights.clone();
    let at = |like: usize, p: [f32; 3], s: f64| {
        let mut l = scene.lights[like].clone();
        l.position = p.map(|c| c as f64);
        l.intensity = l.intensity.map(|c| c * s);
        l
    };
    lights.push(at(0, [-3.9, 5.9, -130.0], 1.0));
    lights.push(at(0, [3.9, 5.9, -150.0], 2.0));
    lights.swap_remove(1);
    lights.push(at(8, [3.9, 5.9, -85.0], 0.5));
    lights[7] = at(7, [2.45, 0.65, -1.8], 0.0);
    let mut own = scene.clone();
    own.lights = lights;
    let options = RendererOptions { context: brume_vk::ContextOptions::validated(), ..Default::default() };
    let mut renderer = Renderer::new(&own, &options).unwrap();
    let (image, _) = renderer.render(&FrameState::of_scene(&own)).unwrap();
    let mut worst = 0.0f64;
    for (p, e) in rgba.chunks_exact(4).zip(&image.radiance) {
        for c in 0..3 {
            let (a, b) = (p[c] as f64, e[c] as f64);
            if a != b {
                worst = worst.max((a - b).abs() / a.abs().max(b.abs()));
            }
        }
    }
    println!("12 lights through the C ABI against a renderer built for them: max relative difference {worst:.2e}");
    assert!(worst <= 1e-6, "{worst:e}");
    unsafe { brume_close(r) };

    // A version 1 options struct (no light_capacity) gets the default capacity.
    let (r, rc) = open(0, 12);
    assert_eq!(rc, BRUME_OK, "{}", message());
    for n in 0..246 {
        let z = -20.0 - n as f32;
        assert_eq!(unsafe { brume_add_light(r, 0, [0.0f32, 5.9, z].as_ptr(), std::ptr::null(), 1.0, std::ptr::null_mut()) }, BRUME_OK);
    }
    assert_eq!(count(r), 256);
    let rc = unsafe { brume_add_light(r, 0, [0.0f32, 5.9, -400.0].as_ptr(), std::ptr::null(), 1.0, std::ptr::null_mut()) };
    assert_eq!(rc, BRUME_INVALID_ARGUMENT);
    unsafe { brume_close(r) };
    let (r, rc) = open(4, v2);
    assert_eq!(rc, BRUME_INVALID_ARGUMENT, "a scene of 10 lights does not fit a capacity of 4");
    assert!(r.is_null() && message().contains("light_capacity = 4"), "{}", message());
    let max = brume_render::engine::MAX_LIGHT_CAPACITY;
    let (_, rc) = open(max as u32 + 1, v2);
    assert_eq!(rc, BRUME_INVALID_ARGUMENT);
    assert!(message().contains(&format!("at most {max}")), "{}", message());
}

/// `BrumeOpenOptions::pixel_records` (version 3): the headlamps, whose lamps hold their pose
/// against the still camera, start their pixel records in the second frame, and after
/// `brume_wait_pixel_records` the third is read from them (the same
/// image as the slice tables' to their error, each bounded against the integrator in
/// tests/profiles.rs); a value other than 0 or 1 is refused, and a version 2 struct (16 bytes)
/// is still accepted.
#[test]
fn pixel_records_are_an_open_option() {
    std::env::set_var("BRUME_VALIDATION", "1");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/headlamps.toml");
    let path = CString::new(path.to_str().unwrap()).unwrap();
    let open_with = |struct_size: u32, pixel_records: u32| {
        let options = BrumeOpenOptions { struct_size, mode: BRUME_MODE_STANDALONE, frames_in_flight: 1, light_capacity: 0, pixel_records };
        let mut r = std::ptr::null_mut();
        let rc = unsafe { brume_open_with(path.as_ptr(), &options, &mut r) };
        (r, rc)
    };
    let size = std::mem::size_of::<BrumeOpenOptions>() as u32;
    let (r, rc) = open_with(size, 2);
    assert!(rc == BRUME_INVALID_ARGUMENT && r.is_null() && message().contains("pixel_records = 2"), "{}", message());
    assert_eq!(unsafe { brume_wait_pixel_records(std::ptr::null_mut()) }, BRUME_INVALID_ARGUMENT);
    let (w, h) = (160usize, 90usize);
    let frames = |struct_size: u32, pixel_records: u32| {
        let (r, rc) = open_with(struct_size, pixel_records);
        assert_eq!(rc, BRUME_OK, "{}", message());
        let mut rgba = vec![0f32; w * h * 4];
        for frame in 0..3 {
            assert_eq!(unsafe { brume_render(r, rgba.as_mut_ptr(), rgba.len()) }, BRUME_OK, "{}", message());
            // The second frame starts the records (a version 2 struct asks for none).
            if frame == 1 {
                assert_eq!(unsafe { brume_wait_pixel_records(r) }, BRUME_OK, "{}", message());
            }
        }
        unsafe { brume_close(r) };
        rgba
    };
    let (records, tables) = (frames(size, 1), frames(16, 1));
    // Over the values above 1e-6 of the largest, as the comparisons with the integrator count.
    let largest = tables.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for (a, b) in records.iter().zip(&tables).filter(|(_, b)| b.abs() > 1e-6 * largest) {
        worst = worst.max(((a - b) / b).abs() as f64);
    }
    println!("pixel records against the slice tables through the C ABI: max relative difference {worst:.2e}");
    // Each method is within 7e-4 of the integrator on this scene; the two differ.
    assert!(worst > 0.0 && worst < 1.5e-3, "{worst:e}");
}
