//! The engine's own promises: a build that fails at any step leaks no Vulkan object (the
//! validation layer's report of objects never destroyed, read after the device is gone), and
//! the ring of frames in flight gives the same images as one frame at a time.

mod common;
use brume_render::{FrameState, Renderer, RendererOptions};
use brume_vk::instance::ValidationLog;
use brume_vk::{Context, ContextOptions};
use common::*;
use std::sync::Arc;

fn logged_options(log: &Arc<ValidationLog>, fail_after: Option<usize>) -> RendererOptions {
    let context = ContextOptions { fail_after_objects: fail_after, validation_log: Some(log.clone()), ..ContextOptions::validated() };
    RendererOptions { context, ..options() }
}

/// The check below can fail: a buffer deliberately never destroyed is reported.
#[test]
fn the_validation_layer_reports_an_object_that_was_never_destroyed() {
    let log = Arc::new(ValidationLog::default());
    {
        let ctx = Context::new(&ContextOptions { validation_log: Some(log.clone()), ..ContextOptions::validated() }).unwrap();
        let info = brume_vk::vk::BufferCreateInfo::default().size(64).usage(brume_vk::vk::BufferUsageFlags::STORAGE_BUFFER);
        let _leaked = unsafe { ctx.device().create_buffer(&info, None) }.unwrap();
    }
    assert!(log.device_destroyed());
    assert!(log.error_count() > 0, "a leaked buffer went unreported");
    assert!(log.messages().iter().any(|m| m.contains("has not been destroyed")), "{:#?}", log.messages());
}

/// Every object of a renderer is made in turn; the build is made to fail at each of them, and
/// then the layer must report nothing left behind.
#[test]
fn a_build_failing_at_any_step_leaks_nothing() {
    for name in ["light-ahead.toml", "headlamps.toml"] {
        let scene = scene(name);
        let mut steps = 0;
        loop {
            let log = Arc::new(ValidationLog::default());
            let built = Renderer::new(&scene, &logged_options(&log, Some(steps)));
            let failed = built.is_err();
            if let Err(e) = &built {
                assert!(e.to_string().contains("injected fault"), "{name}, step {steps}: {e}");
            }
            drop(built);
            assert!(log.device_destroyed(), "{name}, step {steps}: the device outlived the renderer (an object kept it alive)");
            assert_eq!(log.error_count(), 0, "{name}: failing at object {steps} leaked: {:#?}", log.messages());
            if !failed {
                break;
            }
            steps += 1;
        }
        println!("{name}: a build makes {steps} objects; failing at each leaked none");
        assert!(steps > 20, "{name}: only {steps} objects?");
    }
}

/// Two and three frames in flight, submitted ahead and read later, give each frame's image as
/// the one-at-a-time loop does, bit for bit; reading out of turn or submitting too far ahead
/// is refused with a clear error.
#[test]
fn frames_in_flight_give_the_images_of_the_synchronous_loop() {
    let scene = scene("light-ahead.toml");
    let states: Vec<FrameState> = (0..5)
        .map(|k| {
            let mut s = FrameState::of_scene(&scene);
            s.camera.position[0] += 0.4 * k as f64;
            s.lights[0].position[1] -= 0.5 * k as f64;
            s
        })
        .collect();
    let mut sync = Renderer::new(&scene, &RendererOptions { frames_in_flight: 1, ..options() }).unwrap();
    let expected: Vec<_> = states.iter().map(|s| sync.render(s).unwrap().0).collect();
    for n in [2, 3] {
        let mut ring = Renderer::new(&scene, &RendererOptions { frames_in_flight: n, ..options() }).unwrap();
        let mut tickets = std::collections::VecDeque::new();
        let mut got = Vec::new();
        for s in &states {
            if tickets.len() == n {
                got.push(ring.read(tickets.pop_front().unwrap()).unwrap().0);
            }
            tickets.push_back(ring.submit(s).unwrap());
        }
        // A full ring refuses one more frame, naming the unread one.
        let err = ring.submit(&states[0]).expect_err("a full ring").to_string();
        assert!(err.contains("has not been read"), "{err}");
        while let Some(t) = tickets.pop_front() {
            got.push(ring.read(t).unwrap().0);
        }
        let err = ring.read(brume_render::FrameTicket(0)).expect_err("frame 0 was read").to_string();
        assert!(err.contains("not in flight"), "{err}");
        assert_eq!(ring.context().validation_errors(), 0, "{:#?}", ring.context().validation_messages());
        for (k, (a, b)) in got.iter().zip(&expected).enumerate() {
            assert_eq!(a.radiance, b.radiance, "{n} in flight, frame {k}");
            assert_eq!(a.airlight, b.airlight, "{n} in flight, frame {k}");
            assert_eq!(a.depth, b.depth, "{n} in flight, frame {k}");
        }
        assert!(got.windows(2).all(|w| w[0].radiance != w[1].radiance), "frames differ from each other");
    }
}
