//! `brume bench --frame-loop N`: a simulator's frame loop, timed. The camera drives forward
//! 0.5 m per frame (30 m/s at 60 Hz) for N frames, in four loops, each on its own renderer:
//!
//! - synchronous: one frame slot; submit, wait, read, then the next frame (the loop before
//!   frames in flight);
//! - ring: two slots; frame n + 1 is submitted (its tables built, its data written) before frame
//!   n is read;
//! - compositor ring: as the ring, with the host's surfaces and distances uploaded each frame in
//!   place of brume's raster pass;
//! - shared memory: the compositor ring on the host's own Vulkan memory (zero-copy), the host
//!   played by a second Vulkan instance.
//!
//! Frames per second and latency (submit to read, host clock) and the device's idle time
//! between frames (its timestamps) show what the ring buys.

use crate::median;
use anyhow::Result;
use brume_render::shared_frame::HostMemory;
use brume_render::variant::Layers;
use brume_render::{FrameState, FrameTicket, HostFrame, PassTimes, Renderer, RendererOptions, Scene};
use brume_vk::external::ExternalBuffer;
use brume_vk::vk;
use std::collections::VecDeque;
use std::time::Instant;

/// What one loop measured.
struct LoopFigures {
    fps: f64,
    latency_ms: Vec<f64>,
    gpu_idle_ms: Vec<f64>,
    /// Frames submitted while the one before was still running on the device.
    overlapped: usize,
}

/// The state of frame `n`: the scene's, the camera 0.5 m further along its view.
fn state_of(scene: &Scene, n: usize) -> FrameState {
    let mut s = FrameState::of_scene(scene);
    let c = &mut s.camera;
    let forward = brume_tables::vec3::normalize(brume_tables::vec3::sub(c.look_at, c.position));
    let step = brume_tables::vec3::scale(forward, 0.5 * n as f64);
    c.position = brume_tables::vec3::add(c.position, step);
    c.look_at = brume_tables::vec3::add(c.look_at, step);
    s
}

/// Runs `frames` frames keeping up to `ahead` submitted and unread.
fn run_loop(
    renderer: &mut Renderer,
    frames: usize,
    ahead: usize,
    shared: bool,
    submit: &mut dyn FnMut(&mut Renderer, usize) -> brume_render::Result<FrameTicket>,
) -> Result<LoopFigures> {
    let mut pending: VecDeque<(FrameTicket, Instant)> = VecDeque::new();
    let mut times: Vec<PassTimes> = Vec::new();
    let mut latency_ms = Vec::new();
    let mut overlapped = 0;
    let start = Instant::now();
    let mut read_one = |renderer: &mut Renderer, pending: &mut VecDeque<(FrameTicket, Instant)>| -> Result<()> {
        let (ticket, submitted) = pending.pop_front().expect("a frame in flight");
        // Frames on shared memory are the host's to read: only waited for.
        let t = if shared { renderer.wait(ticket)? } else { renderer.read(ticket)?.1 };
        latency_ms.push(submitted.elapsed().as_secs_f64() * 1e3);
        times.push(t);
        Ok(())
    };
    for n in 0..frames {
        let submitted = Instant::now();
        let ticket = submit(renderer, n)?;
        if let Some((previous, _)) = pending.back() {
            if !renderer.is_ready(*previous)? {
                overlapped += 1;
            }
        }
        pending.push_back((ticket, submitted));
        if pending.len() == ahead {
            read_one(renderer, &mut pending)?;
        }
    }
    while !pending.is_empty() {
        read_one(renderer, &mut pending)?;
    }
    let fps = frames as f64 / start.elapsed().as_secs_f64();
    let gpu_idle_ms = times.windows(2).map(|w| (w[1].gpu_start_ns - w[0].gpu_end_ns).max(0.0) / 1e6).collect();
    Ok(LoopFigures { fps, latency_ms, gpu_idle_ms, overlapped })
}

fn print(name: &str, f: &LoopFigures, frames: usize) {
    let max = f.latency_ms.iter().copied().fold(0.0, f64::max);
    println!(
        "  {name:<17} {:>7.2} fps; latency median {:>8.1} ms, max {:>8.1} ms; device idle between frames median {:>7.2} ms; \
         {} of {} frames submitted while the one before was running",
        f.fps,
        median(f.latency_ms.clone()),
        max,
        median(f.gpu_idle_ms.clone()),
        f.overlapped,
        frames.saturating_sub(1)
    );
}

pub fn bench_frame_loop(scene: &Scene, options: &RendererOptions, frames: usize) -> Result<()> {
    let in_flight = options.frames_in_flight.max(2);
    println!(
        "frame loop over {frames} frames at {}x{}, camera moving 0.5 m per frame (host clock; device idle from timestamp queries):",
        scene.width, scene.height
    );
    let mut sync = Renderer::new(scene, &RendererOptions { frames_in_flight: 1, ..options.clone() })?;
    let figures = run_loop(&mut sync, frames, 1, false, &mut |r, n| r.submit(&state_of(scene, n)))?;
    print("synchronous", &figures, frames);
    drop(sync);
    let mut ring = Renderer::new(scene, &RendererOptions { frames_in_flight: in_flight, ..options.clone() })?;
    let figures = run_loop(&mut ring, frames, in_flight, false, &mut |r, n| r.submit(&state_of(scene, n)))?;
    print(&format!("ring of {in_flight}"), &figures, frames);
    // The host's frames for the compositor: brume's own (fogged) surfaces and distances of each
    // state; the values do not change the cost.
    let mut with_layers = scene.clone();
    with_layers.layers = Layers::ALL;
    let mut own = Renderer::new(&with_layers, &RendererOptions { frames_in_flight: 1, ..options.clone() })?;
    let mut hosts = Vec::new();
    for n in 0..frames {
        let (image, _) = own.render(&state_of(scene, n))?;
        let surface: Vec<[f32; 4]> = image.surface.iter().map(|s| [s[0], s[1], s[2], 1.0]).collect();
        hosts.push((surface, image.depth));
    }
    drop(own);
    let mut compositor = Renderer::new(scene, &RendererOptions { frames_in_flight: in_flight, compositor: true, ..options.clone() })?;
    let figures = run_loop(&mut compositor, frames, in_flight, false, &mut |r, n| {
        r.submit_composite(&state_of(scene, n), &HostFrame { surface: &hosts[n].0, distance: &hosts[n].1 })
    })?;
    print(&format!("compositor ring {in_flight}"), &figures, frames);
    // Zero-copy: the host's frames in memory of its own Vulkan instance, one set per slot,
    // written by the host before the loop (what it renders is its own cost).
    let host = brume_vk::Context::new(&options.context)?;
    let usage = vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
    let pixels = (scene.width * scene.height) as usize;
    let mut sets = Vec::new();
    let mut ids = Vec::new();
    for (surface, distance) in hosts.iter().take(in_flight) {
        let (s, s_fd) = ExternalBuffer::export_host_visible(&host, "host surface", (pixels * 16) as u64, usage)?;
        let (d, d_fd) = ExternalBuffer::export_host_visible(&host, "host distance", (pixels * 4) as u64, usage)?;
        let (o, o_fd) = ExternalBuffer::export_host_visible(&host, "host output", (pixels * 16) as u64, usage)?;
        s.with_mapped(|b| b.copy_from_slice(bytemuck::cast_slice(surface)))?;
        d.with_mapped(|b| b.copy_from_slice(bytemuck::cast_slice(distance)))?;
        let info = host.info();
        let memory =
            HostMemory { device_uuid: info.device_uuid, driver_uuid: info.driver_uuid, surface: s_fd, distance: d_fd, output: o_fd };
        ids.push(compositor.import_host_memory(&memory)?);
        sets.push((s, d, o));
    }
    let figures =
        run_loop(&mut compositor, frames, in_flight, true, &mut |r, n| r.submit_composite_shared(&state_of(scene, n), ids[n % ids.len()]))?;
    print("shared memory", &figures, frames);
    Ok(())
}
