//! Compositor mode (issue 11, item 2): the host's surface radiance and distances in place of
//! brume's raster pass. Given brume's own surfaces before their attenuation towards the eye and
//! brume's distances, it must give the standalone image (within 1e-5) and so the integrator's
//! (within 1e-3).

mod common;

use brume_reference::{compare, reference};
use brume_render::variant::Layers;
use brume_render::{FrameImages, FrameState, HostFrame, Renderer, RendererOptions};

fn compositor_options() -> RendererOptions {
    RendererOptions { compositor: true, ..common::options() }
}

/// A host frame made of brume's own standalone frame: its surface layer divided by the
/// transmittance to the eye (f64), its distances.
fn host_of(standalone: &FrameImages, state: &FrameState) -> (Vec<[f32; 4]>, Vec<f32>) {
    let sigma = state.medium.extinction;
    let surface = standalone
        .surface
        .iter()
        .zip(&standalone.depth)
        .map(|(s, &d)| {
            let mut out = [0.0f32; 4];
            for c in 0..3 {
                let t = (-sigma[c] * d as f64).exp();
                out[c] = if t > 0.0 { (s[c] as f64 / t) as f32 } else { 0.0 };
            }
            out[3] = 1.0;
            out
        })
        .collect();
    (surface, standalone.depth.clone())
}

fn check_scene(name: &str) {
    let mut scene = common::scene(name);
    scene.layers = Layers::ALL;
    let mut standalone = Renderer::new(&scene, &common::options()).expect("standalone renderer");
    let mut compositor = Renderer::new(&scene, &compositor_options()).expect("compositor renderer");
    let mut state = FrameState::of_scene(&scene);
    // A second frame from elsewhere: the compositor's per-frame state, not only the scene's.
    let mut moved = state.clone();
    moved.camera.position[0] -= 0.6;
    moved.camera.look_at[1] += 1.0;
    for (k, state) in [&mut state, &mut moved].into_iter().enumerate() {
        let (own, _) = standalone.render(state).expect("standalone frame");
        let (surface, distance) = host_of(&own, state);
        let ticket = compositor.submit_composite(state, &HostFrame { surface: &surface, distance: &distance }).expect("submit");
        let (composite, _) = compositor.read(ticket).expect("composite frame");
        assert_eq!(compositor.context().validation_errors(), 0, "{:#?}", compositor.context().validation_messages());
        let (rel, at) = common::max_relative(&composite.radiance, &own.radiance);
        println!("{name} frame {k}: composite against standalone: max relative {rel:.2e} at pixel {at}");
        assert!(rel <= 1e-5, "{name} frame {k}: composite differs from standalone by {rel:.3e} at pixel {at}");
        let cpu = reference::render(&scene, state, &|| {});
        let c = compare::compare(&composite, &cpu).expect("same size");
        common::assert_layers_within_1e_3(&c, &format!("{name} composite frame {k}"), &["RGB", "airlight"]);
    }
}

#[test]
fn composite_of_brume_surfaces_equals_the_standalone_render_point_lights() {
    check_scene("light-ahead.toml");
}

#[test]
fn composite_of_brume_surfaces_equals_the_standalone_render_headlamps() {
    check_scene("night-road-fog-small.toml");
}

#[test]
fn compositor_frames_in_flight_equal_one_at_a_time() {
    let scene = common::scene("light-ahead.toml");
    let n = (scene.width * scene.height) as usize;
    let mut ring = Renderer::new(&scene, &RendererOptions { frames_in_flight: 3, ..compositor_options() }).unwrap();
    let mut sync = Renderer::new(&scene, &RendererOptions { frames_in_flight: 1, ..compositor_options() }).unwrap();
    let frames: Vec<(FrameState, Vec<[f32; 4]>, Vec<f32>)> = (0..3)
        .map(|k| {
            let mut s = FrameState::of_scene(&scene);
            s.lights[0].position[0] += 0.5 * k as f64;
            s.medium.extinction = [0.02 + 0.01 * k as f64; 3];
            let surface = (0..n).map(|p| [(p % 7) as f32 * 0.1, 0.2 * k as f32, 0.05, 1.0]).collect();
            let distance = (0..n).map(|p| if p % 11 == 0 { f32::INFINITY } else { 2.0 + (p % 97) as f32 }).collect();
            (s, surface, distance)
        })
        .collect();
    let tickets: Vec<_> =
        frames.iter().map(|(s, su, d)| ring.submit_composite(s, &HostFrame { surface: su, distance: d }).unwrap()).collect();
    for ((s, su, d), t) in frames.iter().zip(tickets) {
        let (a, _) = ring.read(t).unwrap();
        let t1 = sync.submit_composite(s, &HostFrame { surface: su, distance: d }).unwrap();
        let (b, _) = sync.read(t1).unwrap();
        assert_eq!(a.radiance, b.radiance, "a frame of the ring differs from the same frame rendered alone");
        // The sky pixels (+inf) have no surface left, only airlight.
        assert_eq!(a.radiance[0], a.airlight[0]);
    }
}

#[test]
fn bad_host_frames_are_refused_and_the_renderer_stays_usable() {
    let scene = common::scene("light-ahead.toml");
    let n = (scene.width * scene.height) as usize;
    let mut r = Renderer::new(&scene, &compositor_options()).unwrap();
    let state = FrameState::of_scene(&scene);
    let surface = vec![[0.1f32, 0.1, 0.1, 1.0]; n];
    let distance = vec![10.0f32; n];
    fn r_err(r: &mut Renderer, s: &FrameState, su: &[[f32; 4]], d: &[f32]) -> String {
        r.submit_composite(s, &HostFrame { surface: su, distance: d }).unwrap_err().to_string()
    }
    let short = r_err(&mut r, &state, &surface[1..], &distance);
    assert!(short.contains("the renderer's image is"), "{short}");
    let mut nan = surface.clone();
    nan[scene.width as usize + 3][1] = f32::NAN;
    let m = r_err(&mut r, &state, &nan, &distance);
    assert!(m.contains("pixel (3, 1)") && m.contains("finite"), "{m}");
    let mut negative = distance.clone();
    negative[5] = -1.0;
    let m = r_err(&mut r, &state, &surface, &negative);
    assert!(m.contains("pixel (5, 0)") && m.contains("≥ 0 metres"), "{m}");
    // The standalone path is refused in compositor mode, and the other way round.
    assert!(r.submit(&state).unwrap_err().to_string().contains("compositor mode"));
    let mut own = Renderer::new(&scene, &common::options()).unwrap();
    assert!(own.submit_composite(&state, &HostFrame { surface: &surface, distance: &distance }).is_err());
    // Still usable.
    let t = r.submit_composite(&state, &HostFrame { surface: &surface, distance: &distance }).unwrap();
    let (image, _) = r.read(t).unwrap();
    assert!(image.all_finite());
}

#[test]
fn compositor_mode_needs_fog_and_lights() {
    let scene = common::scene("clear-night.toml");
    let err = Renderer::new(&scene, &compositor_options()).err().expect("refused").to_string();
    assert!(err.contains("compositor mode needs the scatter pass"), "{err}");
}

/// Zero-copy (issue 11, item 4): a host with its own Vulkan instance shares its surface,
/// distances and output memory as file descriptors; brume's frames on that memory equal its
/// frames on uploaded copies of the same data, bit for bit, and the output never passes
/// through brume's host memory.
#[test]
fn frames_on_the_host_s_shared_memory_equal_uploaded_frames() {
    use brume_render::shared_frame::HostMemory;
    use brume_vk::external::ExternalBuffer;
    use brume_vk::vk;
    let scene = common::scene("light-ahead.toml");
    let n = (scene.width * scene.height) as usize;
    let host = brume_vk::Context::new(&brume_vk::ContextOptions::validated()).expect("the host's own Vulkan instance");
    let mut r = Renderer::new(&scene, &compositor_options()).unwrap();
    let usage = vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
    let mut frames = Vec::new();
    for k in 0..2 {
        let surface: Vec<[f32; 4]> = (0..n).map(|p| [(p % 13) as f32 * 0.05, 0.1 + k as f32, 0.02, 1.0]).collect();
        let distance: Vec<f32> = (0..n).map(|p| if p % 17 == 0 { f32::INFINITY } else { 1.0 + (p % 151) as f32 * 0.7 }).collect();
        let (s, s_fd) = ExternalBuffer::export_host_visible(&host, "surface", (n * 16) as u64, usage).unwrap();
        let (d, d_fd) = ExternalBuffer::export_host_visible(&host, "distance", (n * 4) as u64, usage).unwrap();
        let (o, o_fd) = ExternalBuffer::export_host_visible(&host, "output", (n * 16) as u64, usage).unwrap();
        s.with_mapped(|b| b.copy_from_slice(bytemuck::cast_slice(&surface))).unwrap();
        d.with_mapped(|b| b.copy_from_slice(bytemuck::cast_slice(&distance))).unwrap();
        let info = host.info();
        let memory =
            HostMemory { device_uuid: info.device_uuid, driver_uuid: info.driver_uuid, surface: s_fd, distance: d_fd, output: o_fd };
        let id = r.import_host_memory(&memory).expect("import");
        frames.push((surface, distance, (s, d, o), id));
    }
    let mut state = FrameState::of_scene(&scene);
    let states: Vec<FrameState> = (0..2)
        .map(|k| {
            state.camera.position[2] -= 1.0 * k as f64;
            state.clone()
        })
        .collect();
    // Both frames in flight on their own shared memory, then waited for.
    let tickets: Vec<_> = frames.iter().zip(&states).map(|(f, s)| r.submit_composite_shared(s, f.3).unwrap()).collect();
    for t in tickets {
        r.wait(t).unwrap();
    }
    for ((surface, distance, (_, _, output), _), s) in frames.iter().zip(&states) {
        let t = r.submit_composite(s, &HostFrame { surface, distance }).unwrap();
        let (uploaded, _) = r.read(t).unwrap();
        let shared: Vec<[f32; 4]> = output.with_mapped(|b| bytemuck::cast_slice::<u8, [f32; 4]>(b).to_vec()).unwrap();
        let rgb: Vec<[f32; 3]> = shared.iter().map(|p| [p[0], p[1], p[2]]).collect();
        assert_eq!(rgb, uploaded.radiance, "the frame on shared memory differs from the uploaded one");
        assert!(shared.iter().zip(distance).all(|(p, d)| p[3] == *d), "the output's alpha is the distance used");
    }
    for ctx in [host.validation_messages(), r.context().validation_messages()] {
        assert!(ctx.iter().all(|m| !m.contains("VUID")), "{ctx:#?}");
    }
    assert_eq!(r.context().validation_errors() + host.validation_errors(), 0);

    // Refused: another device's memory, memory too small, a standalone renderer.
    let export = |bytes: usize| ExternalBuffer::export_host_visible(&host, "m", bytes as u64, usage).unwrap();
    let (_a, a) = export(n * 16);
    let (_b, b) = export(n * 4);
    let (_c, c) = export(n * 16);
    let info = host.info();
    let other = HostMemory { device_uuid: [7; 16], driver_uuid: info.driver_uuid, surface: a, distance: b, output: c };
    let m = r.import_host_memory(&other).unwrap_err().to_string();
    assert!(m.contains("another device or driver"), "{m}");
    let (_a, a) = export(n * 16);
    let (_b, b) = export(n * 2);
    let (_c, c) = export(n * 16);
    let small = HostMemory { device_uuid: info.device_uuid, driver_uuid: info.driver_uuid, surface: a, distance: b, output: c };
    let m = r.import_host_memory(&small).unwrap_err().to_string();
    assert!(m.contains("shared distances") && m.contains("are needed"), "{m}");
    assert!(r.submit_composite_shared(&states[0], brume_render::renderer::SharedId(9)).is_err());
    let (_a, a) = export(n * 16);
    let (_b, b) = export(n * 4);
    let (_c, c) = export(n * 16);
    let fine = HostMemory { device_uuid: info.device_uuid, driver_uuid: info.driver_uuid, surface: a, distance: b, output: c };
    let mut own = Renderer::new(&scene, &common::options()).unwrap();
    assert!(own.import_host_memory(&fine).unwrap_err().to_string().contains("compositor"));
}
