//! `brume capture`: one renderer for a whole recorded drive, frames in flight on the device
//! while earlier frames are encoded and written on other threads; every frame written under a
//! temporary name and renamed, so that a rerun keeps what is complete (README, "Capture").

use crate::trajectory::{Frame, Trajectory};
use anyhow::{bail, Context as _, Result};
use brume_render::camera::{CameraBasis, NEAR};
use brume_render::exr_io::{self, AttributeValue, Compression, WriteOptions};
use brume_render::{FrameImages, Renderer, RendererOptions, Scene};
use std::path::{Path, PathBuf};

/// Frames written by the capture running in this process, and how many it has to write: what
/// the Ctrl-C handler prints (`main.rs`).
pub static PROGRESS: [std::sync::atomic::AtomicUsize; 2] = [std::sync::atomic::AtomicUsize::new(0), std::sync::atomic::AtomicUsize::new(0)];

/// What `brume capture` was asked for.
pub struct CaptureArgs<'a> {
    pub scene: &'a Path,
    pub trajectory: &'a Path,
    pub pattern: &'a str,
    pub fps: Option<f64>,
    pub options: RendererOptions,
    pub overwrite: bool,
    /// Render with the f64 CPU integrator instead of the device (slow).
    pub reference: bool,
    pub compression: Compression,
    /// Called after each frame is written (progress).
    pub progress: &'a (dyn Fn(usize, usize) + Sync),
}

/// How a capture ended.
#[derive(Debug, PartialEq)]
pub struct CaptureReport {
    pub frames: usize,
    pub written: usize,
    pub skipped: usize,
    pub seconds: f64,
}

/// The file of frame `n`: the first run of `#` replaced by `n` zero-padded to its length, or a
/// `%0Nd` (or `%d`).
pub fn frame_path(pattern: &str, n: usize) -> Result<PathBuf> {
    if let Some(start) = pattern.find('#') {
        let len = pattern[start..].chars().take_while(|&c| c == '#').count();
        return Ok(PathBuf::from(format!("{}{:0len$}{}", &pattern[..start], n, &pattern[start + len..])));
    }
    if let Some(start) = pattern.find('%') {
        let rest = &pattern[start + 1..];
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        if rest[digits.len()..].starts_with('d') {
            let width: usize = digits.parse().unwrap_or(0);
            return Ok(PathBuf::from(format!("{}{:0width$}{}", &pattern[..start], n, &rest[digits.len() + 1..])));
        }
    }
    bail!("-o {pattern:?}: the pattern needs #### (any run of #) or %05d for the frame number")
}

/// Imath's row-vector matrices (p' = p M), flattened row by row: world to camera (the camera
/// looks down -z, y up), and world to NDC (OpenGL-style infinite perspective, near 0.05 m).
pub fn camera_matrices(camera: &CameraBasis) -> ([f32; 16], [f32; 16]) {
    let (r, u, f, e) = (camera.right, camera.up, camera.forward, camera.eye);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let view = [[r[0], u[0], -f[0], 0.0], [r[1], u[1], -f[1], 0.0], [r[2], u[2], -f[2], 0.0], [-dot(r, e), -dot(u, e), dot(f, e), 1.0]];
    let (sx, sy) = (1.0 / camera.tan_half_h, 1.0 / camera.tan_half_v);
    let proj = [[sx, 0.0, 0.0, 0.0], [0.0, sy, 0.0, 0.0], [0.0, 0.0, -1.0, -1.0], [0.0, 0.0, -2.0 * NEAR, 0.0]];
    let mut ndc = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            ndc[i][j] = (0..4).map(|k| view[i][k] * proj[k][j]).sum();
        }
    }
    let flat = |m: [[f64; 4]; 4]| {
        let mut out = [0f32; 16];
        for i in 0..16 {
            out[i] = m[i / 4][i % 4] as f32;
        }
        out
    };
    (flat(view), flat(ndc))
}

/// Whether `path` is a complete frame `n` of a capture (its header says so). Frames are renamed
/// into place whole, so a readable header means a complete file.
pub fn is_complete_frame(path: &Path, n: usize) -> bool {
    let Ok(meta) = exr::meta::MetaData::read_from_file(path, false) else { return false };
    meta.headers.first().and_then(|h| h.own_attributes.other.get(&exr::prelude::Text::from("brume.frame")).cloned())
        == Some(AttributeValue::I32(n as i32))
}

fn header_attributes(frame: &Frame, scene: &Scene, fps: Option<f64>, method: &str) -> Vec<(String, AttributeValue)> {
    let camera = CameraBasis::new(&frame.state.camera, scene.width, scene.height);
    let (w2c, w2ndc) = camera_matrices(&camera);
    let mut a = vec![
        ("worldToCamera".to_string(), AttributeValue::Matrix4x4(w2c)),
        ("worldToNDC".to_string(), AttributeValue::Matrix4x4(w2ndc)),
        ("brume.time_s".to_string(), AttributeValue::F32(frame.time_s as f32)),
        ("brume.frame".to_string(), AttributeValue::I32(frame.number as i32)),
        ("brume.method".to_string(), AttributeValue::Text(method.into())),
        ("brume.version".to_string(), AttributeValue::Text(env!("CARGO_PKG_VERSION").into())),
    ];
    match frame.visibility_m {
        Some(v) => a.push(("brume.visibility_m".into(), AttributeValue::F32(v as f32))),
        None => a.push(("brume.extinction".into(), AttributeValue::F32(frame.state.medium.extinction[0] as f32))),
    }
    if let Some(f) = fps {
        // A rational: f = num / den, with den chosen for three decimals.
        a.push(("framesPerSecond".into(), AttributeValue::Rational(((f * 1000.0).round() as i32, 1000))));
    }
    a
}

/// Captures the drive; frames already complete are kept unless `overwrite`.
pub fn capture(args: &CaptureArgs) -> Result<CaptureReport> {
    let start = std::time::Instant::now();
    frame_path(args.pattern, 0)?;
    let scene = Scene::load(args.scene)?;
    let trajectory = Trajectory::load(args.trajectory, &scene)?;
    let frames = trajectory.frames(&scene, args.fps)?;
    let mut inputs = scene.inputs.clone();
    inputs.push(args.trajectory.to_path_buf());
    // Every output checked before any work: folders made, no input overwritten.
    let mut todo = Vec::new();
    let mut skipped = 0;
    // Each output folder once: made, and swept of what killed captures left there.
    let mut folders = std::collections::HashSet::new();
    for f in &frames {
        let path = frame_path(args.pattern, f.number)?;
        let folder = path.parent().unwrap_or(Path::new("")).to_path_buf();
        if folders.insert(folder.clone()) {
            if !folder.as_os_str().is_empty() {
                std::fs::create_dir_all(&folder).with_context(|| format!("{}: cannot make the output folder", folder.display()))?;
            }
            brume_render::output::remove_stale_temporary_files(&folder);
        }
        let target = brume_render::output::check(&path, &inputs)?;
        if !args.overwrite && is_complete_frame(&target, f.number) {
            skipped += 1;
            continue;
        }
        todo.push((f, target));
    }
    let method = if args.reference { "reference".to_string() } else { args.options.method.to_string() };
    let total = todo.len();
    PROGRESS[0].store(skipped, std::sync::atomic::Ordering::SeqCst);
    PROGRESS[1].store(frames.len(), std::sync::atomic::Ordering::SeqCst);
    if total == 0 {
        return Ok(CaptureReport { frames: frames.len(), written: 0, skipped, seconds: start.elapsed().as_secs_f64() });
    }
    let mut renderer = if args.reference { None } else { Some(Renderer::new(&scene, &args.options)?) };
    let in_flight = renderer.as_ref().map(|r| r.frames_in_flight()).unwrap_or(1);
    // Writers: encoding and writing run on other threads while the device renders.
    let (send, receive) = std::sync::mpsc::sync_channel::<(FrameImages, PathBuf, WriteOptions)>(in_flight);
    // A writer that fails drops the receiver, so that the render loop's next send fails too
    // instead of waiting for a writer that is gone.
    let receive = std::sync::Mutex::new(Some(receive));
    let written = std::sync::atomic::AtomicUsize::new(0);
    let result: Result<()> = std::thread::scope(|s| {
        let writers: Vec<_> = (0..2)
            .map(|_| {
                s.spawn(|| -> Result<()> {
                    loop {
                        let job = match receive.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
                            Some(r) => r.recv(),
                            None => return Ok(()),
                        };
                        let Ok((image, path, options)) = job else { return Ok(()) };
                        if let Err(e) = exr_io::write_with(&path, &image, &options) {
                            receive.lock().unwrap_or_else(|p| p.into_inner()).take();
                            return Err(e.into());
                        }
                        let done = written.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                        PROGRESS[0].store(done + skipped, std::sync::atomic::Ordering::SeqCst);
                        (args.progress)(done, total);
                    }
                })
            })
            .collect();
        let render = (|| -> Result<()> {
            let Some(renderer) = renderer.as_mut() else {
                // The CPU integrator, frame after frame.
                for (f, target) in &todo {
                    let image = crate::reference_image(&scene, &f.state, &|| {});
                    send_image(image, f, target.clone(), &scene, args, &method, &send)?;
                }
                return Ok(());
            };
            let mut pending = std::collections::VecDeque::new();
            for (f, target) in &todo {
                if pending.len() == in_flight {
                    let (ticket, f, target): (_, &Frame, PathBuf) = pending.pop_front().expect("non-empty");
                    let (image, _) = renderer.read(ticket)?;
                    send_image(image, f, target, &scene, args, &method, &send)?;
                }
                pending.push_back((renderer.submit(&f.state)?, *f, target.clone()));
            }
            while let Some((ticket, f, target)) = pending.pop_front() {
                let (image, _) = renderer.read(ticket)?;
                send_image(image, f, target, &scene, args, &method, &send)?;
            }
            Ok(())
        })();
        drop(send);
        // A writer's own error first: the render loop's is then only "the writers stopped".
        let mut first_error = None;
        for w in writers {
            if let Err(e) = w.join().expect("a writer thread panicked") {
                first_error.get_or_insert(e);
            }
        }
        match (first_error, render) {
            (Some(e), _) | (None, Err(e)) => Err(e),
            (None, Ok(())) => Ok(()),
        }
    });
    let written = written.into_inner();
    if let Err(e) = result {
        bail!("{e:#}\n{written} frame(s) written, {skipped} kept from before; run the same command again to go on");
    }
    if let Some(renderer) = &renderer {
        let n = renderer.context().validation_errors();
        if n > 0 {
            bail!("the Vulkan validation layer reported {n} error(s):\n{}", renderer.context().validation_messages().join("\n"));
        }
    }
    Ok(CaptureReport { frames: frames.len(), written, skipped, seconds: start.elapsed().as_secs_f64() })
}

/// Hands a finished frame to the writers; the one finiteness check of a captured frame.
fn send_image(
    image: FrameImages,
    f: &Frame,
    target: PathBuf,
    scene: &Scene,
    args: &CaptureArgs,
    method: &str,
    send: &std::sync::mpsc::SyncSender<(FrameImages, PathBuf, WriteOptions)>,
) -> Result<()> {
    if !image.all_finite() {
        bail!("frame {}: the rendered image has non-finite values; it was not written (this is a bug: please report the scene)", f.number);
    }
    let options = WriteOptions { compression: Some(args.compression), attributes: header_attributes(f, scene, args.fps, method) };
    send.send((image, target, options)).map_err(|_| anyhow::anyhow!("the writer threads stopped (an earlier write failed)"))
}
