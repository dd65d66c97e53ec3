//! `brume report`: renders the committed report scenes (`assets/scenes/report/`, and
//! `assets/scenes/report-profiles/` for profile lights) with every airlight method and variant
//! (for profile lights, `table` read from pixel records too), times the scatter pass with
//! timestamp queries, measures the error against the CPU integrator, and writes
//! `docs/error-vs-runtime.md` and `.svg` (and `-profiles.md` and `.svg`). Those files are only
//! ever written by this command.

use anyhow::{Context as _, Result};
use brume_reference::{compare, reference};
use brume_render::methods::report_variants;
use brume_render::{FrameState, Method, Renderer, RendererOptions, Scene};
use brume_tables::paper::{self, Expansion};
use brume_tables::Phase;
use std::fmt::Write as _;
use std::path::Path;

/// The two reports: point-light scenes (`assets/scenes/report/`, every method) and profile-light
/// scenes (`assets/scenes/report-profiles/`, the methods that have a form for profiles).
pub struct Group {
    /// File stem under the output folder.
    pub stem: &'static str,
    pub methods: Vec<Variant>,
    /// The paper's polynomial sections (point lights only).
    pub paper_sections: bool,
}

/// A row of a report: a method, and for `table` on profile lights whether every lamp is read
/// from pixel records (as lamps fixed to the camera are; `RendererOptions::pixel_records`).
#[derive(Clone, Debug)]
pub struct Variant {
    pub method: Method,
    pub pixel_records: bool,
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{}", self.method, if self.pixel_records { " + records" } else { "" })
    }
}

impl Group {
    pub fn points() -> Group {
        let methods = report_variants(false).into_iter().map(|method| Variant { method, pixel_records: false }).collect();
        Group { stem: "error-vs-runtime", methods, paper_sections: true }
    }

    /// The profile methods, and `table` read from pixel records after `table`.
    pub fn profiles() -> Group {
        let methods = report_variants(true)
            .into_iter()
            .flat_map(|method| {
                let records = (method == Method::default()).then(|| Variant { method: method.clone(), pixel_records: true });
                std::iter::once(Variant { method, pixel_records: false }).chain(records)
            })
            .collect();
        Group { stem: "error-vs-runtime-profiles", methods, paper_sections: false }
    }
}

struct Measure {
    scatter_ms: f64,
    max: f64,
    p99: f64,
    mean: f64,
    /// For a variant read from pixel records: the lamps recorded, and the host's one build of
    /// their records (seconds).
    records: Option<(usize, f64)>,
}

/// The variant's median scatter time and error on one scene; `None` where the renderer could not
/// finish every pixel (lavapipe's loop budget: `brume_render::Error::Unfinished`), which the
/// report records rather than stopping.
fn measure(scene: &Scene, reference: &brume_render::FrameImages, variant: &Variant, frames: usize) -> Result<Option<Measure>> {
    match measure_finished(scene, reference, variant, frames) {
        Err(e) if matches!(e.downcast_ref(), Some(brume_render::Error::Unfinished { .. } | brume_render::Error::WalkListFull { .. })) => {
            Ok(None)
        }
        r => r.map(Some),
    }
}

fn measure_finished(scene: &Scene, reference: &brume_render::FrameImages, variant: &Variant, frames: usize) -> Result<Measure> {
    let options = RendererOptions { method: variant.method.clone(), pixel_records: variant.pixel_records, ..Default::default() };
    let mut renderer = Renderer::new(scene, &options)?;
    let state = FrameState::of_scene(scene);
    renderer.render(&state)?; // warm-up
    let mut records = None;
    if variant.pixel_records {
        // The second frame finds every lamp at its pose of the frame before and starts its
        // record; the timed frames read them.
        renderer.render(&state)?;
        renderer.wait_for_pixel_records();
        renderer.render(&state)?;
        let stats = renderer.frame_table_stats().unwrap_or_default();
        let lamps = state.lights.iter().filter(|l| l.kind() == brume_render::scene::LightKind::Profile).count();
        anyhow::ensure!(
            renderer.keeps_pixel_records() && stats.recorded == lamps,
            "{variant}: {} of the scene's {lamps} profile lamps were read from pixel records (grey media only)",
            stats.recorded
        );
        records = Some((stats.recorded, stats.record_build_seconds));
    }
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..frames {
        let (frame, t) = renderer.render(&state)?;
        times.push(t.scatter_ns / 1e6);
        last = Some(frame);
    }
    times.sort_by(f64::total_cmp);
    let c = compare::compare(&last.expect("at least one frame"), reference)?;
    let rgb = c.layer("RGB").expect("radiance layer");
    Ok(Measure { scatter_ms: times[times.len() / 2], max: rgb.max, p99: rgb.p99, mean: rgb.mean, records })
}

/// What the report says of a variant that could not finish a scene.
const UNFINISHED: &str = "did not finish (lavapipe's loop budget: no image)";

fn fmt_e(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "inf".into()
    }
}

pub fn run(group: &Group, scene_dir: &Path, out_dir: &Path, frames: usize, date: &str) -> Result<()> {
    let mut scenes: Vec<_> = std::fs::read_dir(scene_dir)
        .with_context(|| format!("{}: cannot list the report scenes", scene_dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().map(|e| e == "toml").unwrap_or(false))
        .collect();
    scenes.sort();
    let methods = &group.methods;
    // results[method][scene]
    let mut results: Vec<Vec<Option<Measure>>> = methods.iter().map(|_| Vec::new()).collect();
    let mut device = String::new();
    for path in &scenes {
        let scene = Scene::load(path)?;
        eprintln!("{}: CPU reference ({}x{})", path.display(), scene.width, scene.height);
        let bar = indicatif::ProgressBar::new(scene.height as u64);
        let reference = reference::render(&scene, &FrameState::of_scene(&scene), &|| bar.inc(1));
        bar.finish_and_clear();
        for (i, m) in methods.iter().enumerate() {
            let r = measure(&scene, &reference, m, frames)?;
            match &r {
                Some(r) => eprintln!("  {m:<16} scatter {:>9.2} ms  max {}  p99 {}", r.scatter_ms, fmt_e(r.max), fmt_e(r.p99)),
                None => eprintln!("  {m:<16} {UNFINISHED}"),
            }
            results[i].push(r);
        }
        if device.is_empty() {
            let renderer = Renderer::new(&scene, &RendererOptions::default())?;
            let info = renderer.context().info();
            device = format!("{} ({}), Vulkan {}", info.name, info.kind_name(), info.api_string());
        }
    }
    // Summary per variant: mean of the scenes' median times; worst max and p99; mean of means
    // (all NaN for a variant that did not finish every scene: it has no worst case).
    let summary: Vec<(Variant, f64, f64, f64, f64)> = methods
        .iter()
        .zip(&results)
        .map(|(m, r)| {
            let Some(r) = r.iter().map(|x| x.as_ref()).collect::<Option<Vec<&Measure>>>() else {
                return (m.clone(), f64::NAN, f64::NAN, f64::NAN, f64::NAN);
            };
            let n = r.len() as f64;
            let worst = |f: &dyn Fn(&Measure) -> f64| {
                r.iter().map(|x| f(x)).fold(0.0, |a: f64, b| if b.is_nan() || a.is_nan() { f64::NAN } else { a.max(b) })
            };
            (
                m.clone(),
                r.iter().map(|x| x.scatter_ms).sum::<f64>() / n,
                worst(&|x| x.max),
                worst(&|x| x.p99),
                r.iter().map(|x| x.mean).sum::<f64>() / n,
            )
        })
        .collect();

    let mut md = String::new();
    writeln!(md, "# Error against run time of the airlight methods\n")?;
    writeln!(md, "Written by `brume report` (from `{}/`); do not edit by hand. Device: {device}. Date: {date}.\n", scene_dir.display())?;
    let sizes: Vec<String> =
        scenes.iter().map(|p| Scene::load(p).map(|s| format!("{}×{}", s.width, s.height))).collect::<Result<_, _>>()?;
    let mut sizes_seen = sizes.clone();
    sizes_seen.dedup();
    writeln!(md, "Each variant renders each scene at {}; the scatter pass is timed with timestamp queries (median of {frames} frames after one warm-up), and the final radiance is compared per pixel with the f64 CPU integrator over the samples above 1e-6 of the image maximum (`brume compare`'s rule, silhouettes and edge ties left out and counted).\n", sizes_seen.join(" or "))?;
    writeln!(
        md,
        "Scenes: {}.\n",
        scenes.iter().map(|p| format!("`{}`", p.file_name().unwrap().to_string_lossy())).collect::<Vec<_>>().join(", ")
    )?;
    if methods.iter().any(|v| v.pixel_records) {
        writeln!(md, "`table + records` reads every lamp from pixel records, as brume reads lamps fixed to the camera (the ego car's headlamps; `--pixel-records`, docs/method.md, \"Pixel records for lamps fixed to the camera\"). In these still scenes every lamp keeps its pose against the camera. The records are built once per pose on the host, in the background, and that build is not in the scatter time: it is given under each scene's table.\n")?;
    }
    writeln!(md, "## Summary over the scenes\n")?;
    writeln!(md, "| method | scatter pass, mean of medians (ms) | max rel. error (worst scene) | p99 (worst scene) | mean (over scenes) |\n|---|---|---|---|---|")?;
    for (m, t, max, p99, mean) in &summary {
        if t.is_nan() {
            writeln!(md, "| `{m}` | {UNFINISHED} on a scene (below) | | | |")?;
        } else {
            writeln!(md, "| `{m}` | {t:.2} | {} | {} | {} |", fmt_e(*max), fmt_e(*p99), fmt_e(*mean))?;
        }
    }
    writeln!(md, "\n## Conclusion (computed from the table above)\n")?;
    // Pixel records serve only lamps fixed to the camera: the fastest of the rest is the answer
    // for any lamp, the records' beside it.
    for target in [1e-2, 1e-3, 1e-4] {
        let fastest =
            |records: bool| summary.iter().filter(|s| s.0.pixel_records == records && s.2 <= target).min_by(|a, b| a.1.total_cmp(&b.1));
        let mut line = match fastest(false) {
            Some((m, t, max, _, _)) => format!("- max relative error ≤ {target:.0e}: fastest is `{m}`, {t:.2} ms (max {})", fmt_e(*max)),
            None => format!("- max relative error ≤ {target:.0e}: no variant reaches it on every scene"),
        };
        if let Some((m, t, max, _, _)) = fastest(true) {
            line += &format!("; for lamps fixed to the camera, `{m}`, {t:.2} ms (max {})", fmt_e(*max));
        }
        writeln!(md, "{line}.")?;
    }
    for exp in ["paper-taylor", "paper-fit"].into_iter().filter(|_| group.paper_sections) {
        let row: Vec<String> = summary
            .iter()
            .filter(|s| s.0.to_string().starts_with(exp))
            .map(|s| format!("N = {}: {}", s.0.to_string().rsplit(':').next().unwrap(), fmt_e(s.2)))
            .collect();
        writeln!(md, "- `{exp}:N`, worst max relative error: {}.", row.join(", "))?;
    }
    if group.paper_sections {
        paper_coefficients(&mut md)?;
    }
    writeln!(md, "\n## Per scene\n")?;
    for (s, path) in scenes.iter().enumerate() {
        writeln!(
            md,
            "### `{}`\n\n| method | scatter (ms) | max | p99 | mean |\n|---|---|---|---|---|",
            path.file_name().unwrap().to_string_lossy()
        )?;
        for (m, r) in methods.iter().zip(&results) {
            match &r[s] {
                Some(x) => writeln!(md, "| `{m}` | {:.2} | {} | {} | {} |", x.scatter_ms, fmt_e(x.max), fmt_e(x.p99), fmt_e(x.mean))?,
                None => writeln!(md, "| `{m}` | {UNFINISHED} | | | |")?,
            }
        }
        for (m, r) in methods.iter().zip(&results) {
            if let Some(Measure { records: Some((lamps, seconds)), .. }) = &r[s] {
                writeln!(
                    md,
                    "\n`{m}`: {lamps} lamp(s) read from pixel records, built once on the host (f64, on every core) in {seconds:.1} s."
                )?;
            }
        }
        writeln!(md)?;
    }
    std::fs::create_dir_all(out_dir)?;
    std::fs::write(out_dir.join(format!("{}.md", group.stem)), md)?;
    std::fs::write(out_dir.join(format!("{}.svg", group.stem)), svg(&summary, &device))?;
    Ok(())
}

fn paper_coefficients(md: &mut String) -> Result<()> {
    writeln!(md, "\n## The paper's coefficients alone\n")?;
    writeln!(md, "Worst |G − Σ c_k θ^k| over θ ∈ [−π/2, π/2] relative to max G, isotropic phase function, at a = σt h ∈ {{1e-3, 0.1, 1, 10}} (`brume_tables::paper::coefficient_error`; the test `paper_coefficients_stay_within_their_documented_bounds` pins these):\n")?;
    let a_values = [1e-3, 0.1, 1.0, 10.0];
    writeln!(md, "| N | taylor a=1e-3 | 0.1 | 1 | 10 | fit a=1e-3 | 0.1 | 1 | 10 |\n|---|---|---|---|---|---|---|---|---|")?;
    for n in [0, 2, 4, 6, 8] {
        let mut row = format!("| {n} |");
        for e in [Expansion::Taylor, Expansion::Fit] {
            for a in a_values {
                row += &format!(" {} |", fmt_e(paper::coefficient_error(&Phase::Isotropic, e, n, a)));
            }
        }
        writeln!(md, "{row}")?;
    }
    Ok(())
}

/// Max relative error against scatter time, log–log, one marker per variant, the Pareto front
/// drawn. Written by hand: a few dozen SVG elements do not need a plotting crate.
fn svg(summary: &[(Variant, f64, f64, f64, f64)], device: &str) -> String {
    let pts: Vec<(String, f64, f64)> =
        summary.iter().filter(|s| s.1 > 0.0 && s.2.is_finite() && s.2 > 0.0).map(|s| (s.0.to_string(), s.1, s.2)).collect();
    let (w, h, l, r, t, b) = (900.0, 600.0, 80.0, 180.0, 40.0, 60.0);
    let lx = |v: f64| v.log10();
    let (x0, x1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, c), p| (a.min(lx(p.1)), c.max(lx(p.1))));
    let (y0, y1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, c), p| (a.min(lx(p.2)), c.max(lx(p.2))));
    let (x0, x1, y0, y1) = (x0.floor(), x1.ceil().max(x0.floor() + 1.0), y0.floor(), y1.ceil().max(y0.floor() + 1.0));
    let px = |v: f64| l + (lx(v) - x0) / (x1 - x0) * (w - l - r);
    let py = |v: f64| h - b - (lx(v) - y0) / (y1 - y0) * (h - t - b);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    for e in (x0 as i32)..=(x1 as i32) {
        let x = px(10f64.powi(e));
        s += &format!("<line x1=\"{x:.1}\" y1=\"{t}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#ddd\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">1e{e} ms</text>\n", h - b, h - b + 18.0);
    }
    for e in (y0 as i32)..=(y1 as i32) {
        let y = py(10f64.powi(e));
        s += &format!("<line x1=\"{l}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{e}</text>\n", w - r, l - 6.0, y + 4.0);
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">scatter pass GPU time (mean of per-scene medians), {device}</text>\n",
        (l + w - r) / 2.0,
        h - 15.0
    );
    s += &format!(
        "<text x=\"20\" y=\"{}\" transform=\"rotate(-90 20 {})\" text-anchor=\"middle\">max relative error (worst scene)</text>\n",
        (t + h - b) / 2.0,
        (t + h - b) / 2.0
    );
    // Pareto front: sorted by time, keep points better than every faster one.
    let mut sorted = pts.clone();
    sorted.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for p in &sorted {
        if p.2 < best {
            best = p.2;
            front.push(p.clone());
        }
    }
    let path: Vec<String> = front.iter().map(|p| format!("{:.1},{:.1}", px(p.1), py(p.2))).collect();
    s += &format!("<polyline points=\"{}\" fill=\"none\" stroke=\"#c33\" stroke-width=\"2\"/>\n", path.join(" "));
    for p in &pts {
        let colour = match p.0.split(':').next().unwrap() {
            "table" => "#1b7",
            "table + records" => "#0a5",
            "paper-taylor" => "#a5c",
            "paper-fit" => "#c80",
            "march" => "#37c",
            "dn" => "#c36",
            _ => "#555",
        };
        s += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"5\" fill=\"{colour}\"/><text x=\"{:.1}\" y=\"{:.1}\">{}</text>\n",
            px(p.1),
            py(p.2),
            px(p.1) + 7.0,
            py(p.2) + 4.0,
            p.0
        );
    }
    s += &format!("<text x=\"{}\" y=\"{}\" fill=\"#c33\">— Pareto front</text>\n</svg>\n", w - r + 10.0, t + 10.0);
    s
}
