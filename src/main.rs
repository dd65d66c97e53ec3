//! `brume`: renders point and profile lights (IES, EULUMDAT) in fog on Vulkan, or on the CPU for reference, to OpenEXR.

mod frame_loop;
mod per_light;
mod report;
mod twin;

use brume_cli::{check_validation, culling_summary, pass_names, render_gpu, render_reference};

use anyhow::{bail, Result};
use brume_reference::{compare, probe, stability};
use brume_render::{exr_io, output, FrameState, Method, Renderer, RendererOptions, Scene};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "brume",
    version,
    about = "Light in fog: airlight of point lights and measured light distributions, rendered on Vulkan to OpenEXR"
)]
struct Cli {
    /// Vulkan device to use: a case-insensitive part of its name (see `brume devices`).
    /// Also BRUME_DEVICE.
    #[arg(long, global = true)]
    device: Option<String>,
    /// Log more (-v: info, -vv: debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Evaluate every light at every pixel (no light culling).
    #[arg(long, global = true)]
    no_cull: bool,
    /// Light culling: the largest fraction of each pixel's total that the lights left out may
    /// add (default 1e-4).
    #[arg(long, global = true, value_name = "E")]
    cull_epsilon: Option<f64>,
    /// Pixel records for profile lamps fixed to the camera: a lamp found at the pose relative to
    /// the camera that it held in the frame before gets a record per pixel of its ray's
    /// airlight, built once on the host in the background (the slice tables serve it
    /// meanwhile), and is read from it after (grey media; docs/method.md, "Pixel records for
    /// lamps fixed to the camera").
    #[arg(long, global = true)]
    pixel_records: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Lists the Vulkan devices and which one brume would choose.
    Devices,
    /// Renders a scene to an EXR.
    Render {
        scene: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Render with the f64 CPU integrator instead of the GPU (slow).
        #[arg(long)]
        reference: bool,
        /// Print what was compiled in and left out for this scene, and why, and where each
        /// table came from.
        #[arg(long)]
        explain: bool,
        /// Build the all-features variant instead of only what the scene needs.
        #[arg(long)]
        no_prune: bool,
        /// Airlight method: table, table:RES, paper-taylor:N, paper-fit:N, march:N, quad:N.
        #[arg(long, default_value = "table")]
        method: Method,
    },
    /// Renders a recorded drive (CSV trajectory) to an EXR sequence with one renderer; resumable.
    Capture {
        scene: PathBuf,
        /// CSV with a header row: time_s, cam_x/y/z, look_x/y/z, and optional columns (README).
        #[arg(long)]
        trajectory: PathBuf,
        /// Output pattern: #### (any run of #) or %05d is the frame number.
        #[arg(short, long)]
        output: String,
        /// Frames at time_s[0] + n / F (interpolated); without it, one frame per row.
        #[arg(long)]
        fps: Option<f64>,
        /// Airlight method (as for render).
        #[arg(long, default_value = "table")]
        method: Method,
        /// Render every frame again, even those already complete.
        #[arg(long)]
        overwrite: bool,
        /// Render with the f64 CPU integrator instead of the GPU (slow).
        #[arg(long)]
        reference: bool,
        /// EXR compression: none, zip (default) or piz.
        #[arg(long, default_value = "zip")]
        compression: String,
    },
    /// Relative error of A against B (the reference), per layer.
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// Exit with status 1 when the max relative error of the radiance (R, G, B) exceeds this.
        #[arg(long)]
        max_rel: Option<f64>,
    },
    /// Airlight of single rays on the GPU (the renderer's shader code) and from the integrator.
    Probe {
        rays: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Airlight method: table, table:RES, paper-taylor:N, paper-fit:N, march:N, quad:N.
        #[arg(long, default_value = "table")]
        method: Method,
    },
    /// Sweeps every numerically hard regime through the probe and writes the report.
    Stability {
        #[arg(short, long, default_value = "docs/stability.md")]
        output: PathBuf,
    },
    /// Renders the report scenes with every method; writes docs/error-vs-runtime.{md,svg} and,
    /// for the profile-light scenes, docs/error-vs-runtime-profiles.{md,svg}.
    Report {
        #[arg(long, default_value = "assets/scenes/report")]
        scenes: PathBuf,
        #[arg(long, default_value = "assets/scenes/report-profiles")]
        profile_scenes: PathBuf,
        /// Only one of the two reports: "points" or "profiles".
        #[arg(long)]
        only: Option<String>,
        #[arg(long, default_value = "docs")]
        output: PathBuf,
        #[arg(long, default_value_t = 10)]
        frames: usize,
    },
    /// Median GPU time of each pass over N frames (timestamp queries).
    Bench {
        scene: PathBuf,
        #[arg(long, default_value_t = 20)]
        frames: usize,
        #[arg(long, default_value_t = 3)]
        warmup: usize,
        /// Build the all-features variant instead of only what the scene needs.
        #[arg(long)]
        no_prune: bool,
        /// Airlight method: table, table:RES, paper-taylor:N, paper-fit:N, march:N, quad:N.
        #[arg(long, default_value = "table")]
        method: Method,
        /// Also time a simulator's frame loop of N frames (camera moving): synchronous, ring of
        /// frames in flight, and compositor mode.
        #[arg(long, default_value_t = 0)]
        frame_loop: usize,
        /// Also time the scene without light culling and give the max and p99 relative
        /// difference between the culled and the unculled image.
        #[arg(long)]
        against_no_cull: bool,
        /// Also time what one light adds to the scatter pass against the floor pass: N pairs of
        /// frames, the scene's first light alone and all its lights, switched per frame (needs
        /// --no-cull and at least two lights).
        #[arg(long, default_value_t = 0)]
        per_light: usize,
        /// Also time, in one run, the scene with `cells` and TWIN.toml (the scene with point
        /// lights where its profile lights are), one frame of each in turn over --frames rounds,
        /// and give the ratios (issue 10's figures).
        #[arg(long, value_name = "TWIN.toml")]
        twin: Option<PathBuf>,
        /// Do not time the floor pass after each frame: a frame's passes alone run (for counting
        /// their instructions, tools/count_instructions.sh).
        #[arg(long)]
        no_floor: bool,
        /// After the warm-up frames, print "bench: warm-up done" on stderr and wait SECONDS
        /// before the timed frames: tools/count_instructions.sh turns callgrind's counting on
        /// there, so that a build on the host in the warm-up (pixel records) is not run under
        /// its instrumentation.
        #[arg(long, value_name = "SECONDS", default_value_t = 0)]
        pause_after_warmup: u64,
        /// Lights (0-based, as the scene lists them: --moving-lights 2,3) that move 0.25 m per
        /// frame against the camera's forward direction, as an oncoming car's lamps do, while the
        /// others hold their pose against the camera: a frame that mixes lamps read from pixel
        /// records with lamps whose slice tables are built for that frame.
        #[arg(long, value_name = "K,...", value_delimiter = ',')]
        moving_lights: Vec<usize>,
    },
}

fn options(cli: &Cli, no_prune: bool, method: Method) -> Result<RendererOptions> {
    // From the environment, with BRUME_VALIDATION checked: a value it does not understand is an
    // error, not "off".
    let mut options = RendererOptions {
        prune: !no_prune,
        method,
        context: brume_vk::ContextOptions::from_env()?,
        pixel_records: cli.pixel_records,
        ..Default::default()
    };
    if let Some(d) = &cli.device {
        options.context.device = Some(d.clone());
    }
    if let Some(e) = cli.cull_epsilon {
        if !(e.is_finite() && e > 0.0 && e < 1.0) {
            bail!("--cull-epsilon {e} must be a number between 0 and 1 (exclusive); --no-cull turns culling off");
        }
        if cli.no_cull {
            bail!("--cull-epsilon and --no-cull contradict each other: give one");
        }
    }
    options.cull = if cli.no_cull {
        None
    } else {
        Some(brume_render::cull::CullSettings {
            epsilon: cli.cull_epsilon.unwrap_or(brume_render::cull::DEFAULT_EPSILON),
            ..Default::default()
        })
    };
    Ok(options)
}

fn render(
    cli: &Cli,
    scene_path: &PathBuf,
    output: &PathBuf,
    use_reference: bool,
    show: bool,
    no_prune: bool,
    method: Method,
) -> Result<()> {
    let scene = Scene::load(scene_path)?;
    // Before any work: the output may be written and replaces no input.
    let target = output::check(output, &scene.inputs)?;
    let frame = if use_reference {
        let bar = indicatif::ProgressBar::new(scene.height as u64).with_message("rows (CPU reference)");
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} [{elapsed_precise}, eta {eta}]").expect("template"),
        );
        let frame = render_reference(&scene, &|| bar.inc(1))?;
        bar.finish_and_clear();
        frame
    } else {
        // One frame: one slot is enough.
        let options = RendererOptions { frames_in_flight: 1, ..options(cli, no_prune, method)? };
        render_gpu(&scene, &options, show)?
    };
    exr_io::write(&target, &frame)?;
    println!("wrote {} ({}x{})", output.display(), frame.width, frame.height);
    Ok(())
}

fn compare_cmd(a: &PathBuf, b: &PathBuf, max_rel: Option<f64>) -> Result<bool> {
    if let Some(limit) = max_rel.filter(|l| !(l.is_finite() && *l >= 0.0)) {
        bail!("--max-rel {limit}: give a finite relative error of at least 0, e.g. 1e-3");
    }
    let x = exr_io::read(a)?;
    let y = exr_io::read(b)?;
    let c = compare::compare(&x, &y)?;
    println!("relative error of {} against {} ({} pixels):", a.display(), b.display(), c.pixels);
    println!("{:<10} {:>12} {:>12} {:>12} {:>10}", "layer", "max", "p99", "mean", "samples");
    for l in &c.layers {
        println!("{:<10} {:>12.3e} {:>12.3e} {:>12.3e} {:>10}", l.layer, l.max, l.p99, l.mean, l.samples);
    }
    println!(
        "left out: {} pixel(s) whose depths differ by more than {} (a silhouette hit differently), {} within 1/128 pixel of a triangle edge in the reference (a coverage tie)",
        c.silhouette_pixels,
        compare::EDGE_DEPTH_TOLERANCE,
        c.ambiguous_pixels
    );
    // A comparison that compared nothing, or met a non-finite value, proves nothing: it fails.
    for (file, name) in [(&x, a), (&y, b)] {
        let bad = file.radiance.iter().flatten().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            eprintln!("error: {} has {bad} non-finite R, G, B value(s) (NaN or infinite); nothing to compare them with", name.display());
            return Ok(false);
        }
    }
    let rgb = c.layer("RGB");
    if rgb.map(|l| l.samples).unwrap_or(0) == 0 {
        eprintln!("error: no R, G, B sample was compared (every pixel is black in both, or left out); the comparison proves nothing");
        return Ok(false);
    }
    let worst = rgb.map(|l| l.max).unwrap_or(f64::NAN);
    Ok(match max_rel {
        Some(limit) if !(worst <= limit) => {
            eprintln!("error: max relative error of R, G, B is {worst:.3e}, above --max-rel {limit:e}");
            false
        }
        _ => true,
    })
}

/// The median of `v` (NaN when it is empty).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// What `brume bench` times.
struct BenchRun {
    frames: usize,
    warmup: usize,
    no_prune: bool,
    method: Method,
    frame_loop: usize,
    against_no_cull: bool,
    per_light: usize,
    twin: Option<PathBuf>,
    no_floor: bool,
    pause_after_warmup: u64,
    moving_lights: Vec<usize>,
}

/// How far `brume bench --moving-lights` moves those lights each frame (m): 15 m/s at 60 Hz.
const MOVING_LIGHT_STEP: f64 = 0.25;

fn bench(cli: &Cli, scene_path: &PathBuf, run: &BenchRun) -> Result<()> {
    let BenchRun {
        frames,
        warmup,
        no_prune,
        ref method,
        frame_loop,
        against_no_cull,
        per_light,
        ref twin,
        no_floor,
        pause_after_warmup,
        ref moving_lights,
    } = *run;
    let method = method.clone();
    if frames == 0 {
        bail!("--frames must be at least 1");
    }
    if against_no_cull && cli.no_cull {
        bail!("--against-no-cull compares culling with none: leave out --no-cull");
    }
    // (Checked before the scene is read and the renderer built: the help asks for --no-cull
    // whatever the light count, where culling would be off by itself below cull::MIN_LIGHTS.)
    if per_light > 0 && !cli.no_cull {
        bail!("--per-light times a light without culling: add --no-cull");
    }
    if per_light > 0 && no_floor {
        bail!("--per-light times a light against the floor pass: leave out --no-floor");
    }
    let scene = Scene::load(scene_path)?;
    if per_light > 0 && scene.lights.len() < 2 {
        bail!("--per-light needs a scene with at least two lights: {} has {}", scene_path.display(), scene.lights.len());
    }
    if let Some(&k) = moving_lights.iter().find(|&&k| k >= scene.lights.len()) {
        bail!("--moving-lights {k}: {} has {} light(s), numbered from 0", scene_path.display(), scene.lights.len());
    }
    if !moving_lights.is_empty() && (twin.is_some() || against_no_cull || per_light > 0 || frame_loop > 0) {
        bail!("--moving-lights times the scene's own frames: leave out --twin, --against-no-cull, --per-light and --frame-loop");
    }
    let twin = twin.as_ref().map(|path| twin::load_twin(&scene, scene_path, path).map(|s| (s, path))).transpose()?;
    let start = std::time::Instant::now();
    let mut renderer = Renderer::new(&scene, &options(cli, no_prune, method.clone())?)?;
    let startup = start.elapsed().as_secs_f64();
    let state = FrameState::of_scene(&scene);
    // Frame n's state: the scene's, with the moving lights moved n steps.
    let forward = brume_tables::vec3::normalize(brume_tables::vec3::sub(state.camera.look_at, state.camera.position));
    let state_at = |n: usize| {
        let mut s = state.clone();
        for &k in moving_lights {
            let p = &mut s.lights[k].position;
            *p = brume_tables::vec3::sub(*p, brume_tables::vec3::scale(forward, MOVING_LIGHT_STEP * n as f64));
        }
        s
    };
    let mut frame_number = 0;
    let mut next_state = || {
        frame_number += 1;
        state_at(frame_number - 1)
    };
    // The first frame builds every lamp's slice tables (as any frame does for lamps the camera
    // moved against); later frames of this still scene keep them, but for the moving lights'.
    let (_, first) = renderer.render(&next_state())?;
    let first_stats = renderer.frame_table_stats();
    for _ in 1..warmup {
        renderer.render(&next_state())?;
    }
    // The second frame started the pixel records (the lamps held their pose): the timed frames
    // read them.
    let mut records_built = None;
    if cli.pixel_records {
        renderer.wait_for_pixel_records();
    }
    if pause_after_warmup > 0 {
        eprintln!("bench: warm-up done");
        std::thread::sleep(std::time::Duration::from_secs(pause_after_warmup));
    }
    let (mut raster, mut scatter, mut floor, mut kept_build) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut cull_build = Vec::new();
    let mut floor_host = Vec::new();
    let mut last = brume_render::FrameImages::default();
    let mut last_times = first;
    for _ in 0..frames {
        let (image, t) = renderer.render(&next_state())?;
        last = image;
        last_times = t;
        cull_build.push(t.cull_ns);
        raster.push(t.raster_ns);
        scatter.push(t.scatter_ns);
        if let Some(s) = renderer.frame_table_stats().filter(|s| s.records_built > 0) {
            records_built = Some(s);
        }
        kept_build.push(t.tables_ns);
        if let Some((f, host)) = if no_floor { None } else { renderer.floor_pass_times()? } {
            floor.push(f);
            floor_host.push(host);
        }
    }
    check_validation(&renderer)?;
    let info = renderer.context().info();
    println!("scene      {}", scene_path.display());
    println!("device     {} ({}, Vulkan {})", info.name, info.kind_name(), info.api_string());
    println!("image      {}x{}, {} light(s), {} triangle(s)", scene.width, scene.height, scene.lights.len(), scene.triangles.len());
    println!("method     {method}");
    println!("variant    {}", if no_prune { "all features (--no-prune)" } else { "pruned to the scene" });
    println!("passes     {}", pass_names(&renderer));
    if !moving_lights.is_empty() {
        let names: Vec<String> = moving_lights.iter().map(|k| format!("light[{k}]")).collect();
        println!(
            "moving     {} {MOVING_LIGHT_STEP} m a frame against the camera's forward direction (a new pose against the camera every frame)",
            names.join(", ")
        );
    }
    let sources: Vec<String> = renderer.table_sources().iter().map(|(t, s)| format!("{t} {s}")).collect();
    println!(
        "start-up   {:.3} s (device, tables, pipelines); tables: {}",
        startup,
        if sources.is_empty() { "none".into() } else { sources.join("; ") }
    );
    println!("tables     {} KiB; scatter SPIR-V {} bytes", renderer.table_bytes() / 1024, renderer.scatter_spirv_bytes());
    if let (bytes @ 1.., capacity) = renderer.walk_list_bytes() {
        println!(
            "walk pass  {} pixel(s) listed in the last frame, at most {} walk(s) in one dispatch; the list: {} KiB per frame \
             slot, room for {capacity} walks",
            last_times.walk_pixels,
            last_times.walk_items,
            bytes / 1024
        );
    }
    if let Some(s) = first_stats {
        println!(
            "slices     {} lamp(s){}, {} slices, {} KiB; host build per frame (f64): {:.3} s when the camera moves (first frame), {:.3} s kept (still camera, or lamps fixed to it)",
            s.built + s.kept,
            if s.skipped > 0 { format!(" ({} more culled from every pixel: no tables)", s.skipped) } else { String::new() },
            s.slices,
            s.bytes / 1024,
            first.tables_ns / 1e9,
            median(kept_build.clone()) / 1e9
        );
    }
    if let Some(s) = renderer.frame_table_stats().filter(|_| cli.pixel_records) {
        let built = match records_built {
            Some(b) => {
                format!("{} built at once in the background on the host (f64), once, in {:.3} s", b.records_built, b.record_build_seconds)
            }
            None => "none built (give --warmup 2 or more: the second frame starts them)".to_string(),
        };
        println!("records    {} lamp(s) read from pixel records in the last frame, {} KiB; {built}", s.recorded, s.record_bytes / 1024);
    }
    if renderer.variant().cull.is_some() {
        for (k, line) in culling_summary(&renderer, &last).iter().enumerate() {
            println!("{}{line}", if k == 0 { "culling    " } else { "           " });
        }
        println!(
            "           tile lists built in {:.2} ms when the camera moves (first frame), {:.2} ms kept (host, f64)",
            first.cull_ns / 1e6,
            median(cull_build.clone()) / 1e6
        );
    }
    println!("median GPU time over {frames} frames (timestamp queries):");
    println!("  raster   {:>9.3} ms", median(raster) / 1e6);
    if renderer.has_scatter_pass() {
        println!("  scatter  {:>9.3} ms", median(scatter.clone()) / 1e6);
    } else {
        println!("  scatter    not run  (left out: {})", renderer.variant().no_scatter_reason.as_deref().unwrap_or("pruned"));
    }
    if no_floor {
        println!("  floor      not run  (--no-floor)");
    } else if floor.is_empty() {
        println!("  floor          n/a  (no scatter pass in this variant)");
    } else {
        println!(
            "  floor    {:>9.3} ms  (reads depth, writes colour: no scatter pass can beat it; the mean of {} dispatches in one \
             submission; {:.3} ms on the host's clock around it)",
            median(floor) / 1e6,
            brume_render::renderer::FLOOR_REPEATS,
            median(floor_host) / 1e6
        );
    }
    if against_no_cull {
        if renderer.variant().cull.is_none() {
            bail!("--against-no-cull: this scene is not culled (fewer than {} lights, or no scatter pass)", brume_render::cull::MIN_LIGHTS);
        }
        drop(renderer);
        let culled_scatter = median(scatter.clone());
        let mut plain = Renderer::new(&scene, &RendererOptions { cull: None, ..options(cli, no_prune, method.clone())? })?;
        let (mut unculled, _) = plain.render(&state)?;
        let mut times = Vec::new();
        for _ in 0..frames {
            let (image, t) = plain.render(&state)?;
            unculled = image;
            times.push(t.scatter_ns);
        }
        check_validation(&plain)?;
        let (max, p99) = max_and_p99_relative(&last.radiance, &unculled.radiance);
        let t = median(times);
        println!(
            "  no cull  {:>9.3} ms  ({:.2}× the culled pass); culled against it: max relative difference {max:.2e}, p99 {p99:.2e} \
             (per pixel, its largest over R, G, B)",
            t / 1e6,
            t / culled_scatter
        );
        // The frame loop below frees it first, as it does the culled one.
        renderer = plain;
    }
    if per_light > 0 {
        per_light::bench_per_light(&mut renderer, &scene, per_light)?;
        check_validation(&renderer)?;
    }
    // The benches below build renderers of their own.
    drop(renderer);
    if frame_loop > 0 {
        frame_loop::bench_frame_loop(&scene, &options(cli, no_prune, method.clone())?, frame_loop)?;
    }
    if let Some((twin, path)) = &twin {
        twin::bench_twin(&scene, twin, path, &options(cli, no_prune, method)?, frames)?;
    }
    Ok(())
}

/// The largest and the 99th-percentile relative difference |a − b| / max(|a|, |b|) of two
/// images, per pixel its largest over R, G, B.
fn max_and_p99_relative(a: &[[f32; 3]], b: &[[f32; 3]]) -> (f64, f64) {
    let mut per_pixel: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            (0..3)
                .map(|c| {
                    let (x, y) = (p[c] as f64, q[c] as f64);
                    if x == y {
                        0.0
                    } else {
                        (x - y).abs() / x.abs().max(y.abs())
                    }
                })
                .fold(0.0, f64::max)
        })
        .collect();
    per_pixel.sort_by(f64::total_cmp);
    let n = per_pixel.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    (per_pixel[n - 1], per_pixel[(n * 99).div_ceil(100) - 1])
}

fn device_options(cli: &Cli) -> Result<brume_vk::ContextOptions> {
    Ok(options(cli, false, Method::default())?.context)
}

fn probe_cmd(cli: &Cli, rays_path: &PathBuf, output: &PathBuf, method: &Method) -> Result<()> {
    let rays = probe::load_rays(rays_path)?;
    let target = output::check(output, std::slice::from_ref(rays_path))?;
    let p = probe::Probe::new(&device_options(cli)?)?;
    let gpu = p.evaluate_with(&rays, method)?;
    if p.context().validation_errors() > 0 {
        bail!("the Vulkan validation layer reported errors:\n{}", p.context().validation_messages().join("\n"));
    }
    let results: Vec<serde_json::Value> = rays
        .iter()
        .zip(&gpu)
        .map(|(r, &g)| {
            let reference = r.reference();
            let rel = probe::relative_error(g, reference);
            serde_json::json!({ "airlight": g, "reference": reference, "rel_err": if rel.is_finite() { serde_json::json!(rel) } else { serde_json::json!("inf") } })
        })
        .collect();
    let info = p.context().info();
    let doc = serde_json::json!({ "method": method.to_string(), "device": info.name, "results": results });
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    output::write_atomically(&target, text.as_bytes())?;
    println!("wrote {} ({} rays)", output.display(), rays.len());
    Ok(())
}

fn today() -> String {
    std::process::Command::new("date")
        .arg("+%Y-%m-%d")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn stability_cmd(cli: &Cli, output: &PathBuf) -> Result<()> {
    let target = output::check(output, &[])?;
    let p = probe::Probe::new(&device_options(cli)?)?;
    let md = stability::report(&p, &today())?;
    output::write_atomically(&target, md.as_bytes())?;
    print!("{md}");
    Ok(())
}

fn run(cli: &Cli) -> Result<bool> {
    match &cli.command {
        Command::Devices => {
            let devices = brume_vk::context::list_devices()?;
            if devices.is_empty() {
                bail!(brume_vk::Error::NoDevice);
            }
            let wanted = cli.device.clone().or_else(|| std::env::var("BRUME_DEVICE").ok());
            let chosen = brume_vk::physical_device::choose_index(&devices, wanted.as_deref()).ok();
            for d in &devices {
                let mark = if Some(d.index) == chosen { "*" } else { " " };
                println!("{mark} {}: {} ({}, Vulkan {})", d.index, d.name, d.kind_name(), d.api_string());
            }
            Ok(true)
        }
        Command::Render { scene, output, reference, explain, no_prune, method } => {
            render(cli, scene, output, *reference, *explain, *no_prune, method.clone()).map(|_| true)
        }
        Command::Compare { a, b, max_rel } => compare_cmd(a, b, *max_rel),
        Command::Capture { scene, trajectory, output, fps, method, overwrite, reference, compression } => {
            let compression = match compression.as_str() {
                "none" => exr_io::Compression::Uncompressed,
                "zip" => exr_io::Compression::ZIP16,
                "piz" => exr_io::Compression::PIZ,
                other => bail!("--compression {other:?}: use none, zip or piz"),
            };
            let bar = indicatif::ProgressBar::new(0);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames [{elapsed_precise}, {per_sec}, eta {eta}]")
                    .expect("template"),
            );
            let progress = |done: usize, total: usize| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            };
            let args = brume_cli::capture::CaptureArgs {
                scene,
                trajectory,
                pattern: output,
                fps: *fps,
                options: options(cli, false, method.clone())?,
                overwrite: *overwrite,
                reference: *reference,
                compression,
                progress: &progress,
            };
            let report = brume_cli::capture::capture(&args);
            bar.finish_and_clear();
            let report = report?;
            println!(
                "captured {} frame(s) of {}: {} written, {} kept from an earlier run, in {:.1} s",
                report.written + report.skipped,
                report.frames,
                report.written,
                report.skipped,
                report.seconds
            );
            Ok(true)
        }
        Command::Probe { rays, output, method } => probe_cmd(cli, rays, output, method).map(|_| true),
        Command::Stability { output } => stability_cmd(cli, output).map(|_| true),
        Command::Report { scenes, profile_scenes, only, output, frames } => {
            let groups = [("points", report::Group::points(), scenes), ("profiles", report::Group::profiles(), profile_scenes)];
            if let Some(o) = only.as_deref().filter(|o| !groups.iter().any(|g| g.0 == *o)) {
                Err(anyhow::anyhow!("--only {o:?}: use \"points\" or \"profiles\""))
            } else {
                groups
                    .iter()
                    .filter(|g| only.as_deref().map(|o| o == g.0).unwrap_or(true))
                    .try_for_each(|(_, group, dir)| report::run(group, dir, output, *frames, &today()))
                    .map(|_| true)
            }
        }
        Command::Bench {
            scene,
            frames,
            warmup,
            no_prune,
            method,
            frame_loop,
            against_no_cull,
            per_light,
            twin,
            no_floor,
            pause_after_warmup,
            moving_lights,
        } => {
            let run = BenchRun {
                frames: *frames,
                warmup: *warmup,
                no_prune: *no_prune,
                method: method.clone(),
                frame_loop: *frame_loop,
                against_no_cull: *against_no_cull,
                per_light: *per_light,
                twin: twin.clone(),
                no_floor: *no_floor,
                pause_after_warmup: *pause_after_warmup,
                moving_lights: moving_lights.clone(),
            };
            bench(cli, scene, &run).map(|_| true)
        }
    }
}

/// On SIGINT, SIGTERM or SIGHUP: remove the temporary files of outputs being written, then exit
/// as a process killed by that signal would (130 for Ctrl-C).
fn remove_temporary_files_on_signals() {
    let handler = || {
        output::remove_temporary_files();
        let [done, total] = &brume_cli::capture::PROGRESS;
        let total = total.load(std::sync::atomic::Ordering::SeqCst);
        if total > 0 {
            let done = done.load(std::sync::atomic::Ordering::SeqCst);
            eprintln!("brume: interrupted; {done} of {total} frames are complete and kept; run the same command again to go on");
        } else {
            eprintln!("brume: interrupted; no output was written");
        }
        std::process::exit(130);
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        tracing::warn!("cannot install the signal handler (temporary files may stay behind on Ctrl-C): {e}");
    }
}

fn main() -> ExitCode {
    // Printing to a closed pipe (`brume compare … | head`) ends the process quietly, as
    // command-line tools do, instead of panicking in println!.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_env("BRUME_LOG").unwrap_or_else(|_| level.into()))
        .init();
    remove_temporary_files_on_signals();
    match run(&cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
