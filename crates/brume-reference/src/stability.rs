//! The regimes that break naive airlight code (`docs/airlight-math.md`, last section),
//! each as a log-scale sweep of probe rays, and the report `brume stability` writes.

use crate::probe::{relative_error, Probe, ProbeRay};
use brume_render::error::Result;
use brume_render::methods::Method;
use brume_tables::Phase;

pub struct Regime {
    pub name: &'static str,
    /// The test that pins it (tests/stability.rs).
    pub test: &'static str,
    pub rays: Vec<ProbeRay>,
}

/// `n` values from `lo` to `hi`, uniform in the logarithm.
pub fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1).max(1) as f64).exp()).collect()
}

fn ray(direction: [f64; 3], distance: f64, extinction: f64, light: [f64; 3], phase: Phase) -> ProbeRay {
    ProbeRay { origin: [0.0; 3], direction, distance, extinction, albedo: 1.0, phase, light_position: light, intensity: 1000.0 }
}

const Z: [f64; 3] = [0.0, 0.0, 1.0];
const ISO: Phase = Phase::Isotropic;

pub fn regimes() -> Vec<Regime> {
    let inf = f64::INFINITY;
    let mut out = Vec::new();
    let mut push = |name, test, rays| out.push(Regime { name, test, rays });

    let mut r = Vec::new();
    for h in logspace(1e-6, 1.0, 25) {
        for (d, st) in [(50.0, 0.01), (inf, 0.01), (50.0, 0.2), (inf, 0.2)] {
            r.push(ray(Z, d, st, [h, 0.0, 20.0], ISO));
        }
    }
    push("h → 0, light inside [0, d] (1/h growth)", "ray_through_the_light_grows_like_one_over_h_and_stays_finite", r);

    let mut r = Vec::new();
    for h in logspace(1e-6, 1.0, 25) {
        for (tp, d, st) in [(-10.0, 50.0, 0.03), (-10.0, inf, 0.03), (-300.0, 100.0, 0.003), (-1.0, 5.0, 0.1)] {
            r.push(ray(Z, d, st, [h, 0.0, tp], ISO));
        }
    }
    push("h → 0, light behind the eye", "ray_grazing_a_light_behind_the_eye_stays_accurate", r);

    let mut r = Vec::new();
    for h in logspace(1e-6, 1.0, 25) {
        for (tp, d, st) in [(80.0, 50.0, 0.03), (1000.0, 5.0, 0.003), (20.0, 19.0, 0.1)] {
            r.push(ray(Z, d, st, [h, 0.0, tp], ISO));
        }
    }
    push("h → 0, light beyond the surface", "ray_grazing_a_light_beyond_the_surface_stays_accurate", r);

    let mut r = Vec::new();
    for s in logspace(1e-6, 0.1, 25) {
        for dir in [Z, [0.0, 0.0, -1.0], [1.0, 0.3, 0.2]] {
            r.push(ray(dir, 40.0, 0.03, [0.6 * s, 0.8 * s, 0.0], ISO));
            r.push(ray(dir, inf, 0.03, [0.0, 0.6 * s, 0.8 * s], ISO));
        }
    }
    push("light at the eye (r0 → 0)", "light_at_the_eye_stays_finite", r);

    let mut r = Vec::new();
    for s in logspace(1e-6, 0.1, 25) {
        // Off the ray's line: a light exactly on the ray inside [0, d] has infinite airlight.
        for (d, off) in [(30.0, [0.6, 0.8, 0.0]), (30.0, [0.0, 0.6, 0.8]), (30.0, [0.6, 0.0, -0.8]), (5.0, [0.0, 0.0, 1.0])] {
            r.push(ray(Z, d, 0.05, [off[0] * s, off[1] * s, d + off[2] * s], ISO));
        }
    }
    push("light on the surface (r1 → 0)", "light_on_the_surface_stays_finite", r);

    let mut r = Vec::new();
    for st in logspace(0.5, 50.0, 7) {
        for a in logspace(1e-3, 1e4, 8) {
            let h = a / st;
            for d in [1.0, 10.0, 500.0 / st] {
                r.push(ray(Z, d, st, [h, 0.0, 0.5 * d], ISO));
                r.push(ray(Z, d, st, [h, 0.0, -0.2 * d], ISO));
            }
        }
    }
    push("dense fog: σt·d to 500, a to 1e4", "dense_fog_stays_finite_and_accurate", r);

    let mut r = Vec::new();
    for st in logspace(1e-6, 1e-3, 13).into_iter().chain([0.0]) {
        for (d, light) in [(100.0, [3.0, 1.0, 12.0]), (inf, [3.0, 1.0, 12.0]), (inf, [0.5, 0.0, -30.0]), (1e4, [30.0, 4.0, 200.0])] {
            r.push(ray(Z, d, st, light, ISO));
        }
    }
    push("clear air: σt to 1e-6, and 0", "clear_air_matches_the_closed_form_limit", r);

    let mut r = Vec::new();
    for d in logspace(10.0, 1e5, 25).into_iter().chain([inf]) {
        for (st, light) in [(0.03, [2.0, 1.0, 20.0]), (0.003, [0.1, 0.0, 500.0]), (1e-4, [5.0, 0.0, -50.0])] {
            r.push(ray(Z, d, st, light, ISO));
        }
    }
    push("far geometry and sky: d to 1e5 m and ∞", "far_geometry_and_sky_stay_accurate", r);

    let mut r = Vec::new();
    let st = 0.06; // 50 m visibility
    for behind in logspace(1.0, 500.0, 25) {
        let tp = -behind / st;
        for (d, h) in [(inf, 2.0), (50.0, 2.0), (inf, 1e-3), (20.0, 30.0)] {
            r.push(ray(Z, d, st, [h, 0.0, tp], ISO));
        }
    }
    push("light far behind the eye: -σt·tp to 500", "light_far_behind_eye_in_dense_fog_stays_finite", r);

    let mut r = Vec::new();
    for g in [0.9, 0.99] {
        for h in logspace(1e-5, 10.0, 13) {
            for (tp, d, st) in [(20.0, inf, 0.03), (20.0, 50.0, 0.03), (-10.0, inf, 0.03), (60.0, 40.0, 0.01)] {
                r.push(ray(Z, d, st, [h, 0.0, tp], Phase::HenyeyGreenstein { g }));
            }
        }
    }
    push("strongly forward phase: HG g = 0.9, 0.99", "strongly_forward_phase_functions_stay_accurate", r);

    let mut r = Vec::new();
    for eps in logspace(1e-7, 1e-2, 21) {
        // θ0 = atan(-tp/h) within eps of -π/2 (light far ahead) or of +π/2 (light behind);
        // θ1 = atan((d - tp)/h) within eps of π/2 (surface far beyond the light).
        let cot = 1.0 / eps.tan();
        r.push(ray(Z, inf, 0.01, [1.0, 0.0, cot], ISO));
        r.push(ray(Z, inf, 0.01, [1.0, 0.0, -cot.min(1e5)], ISO));
        r.push(ray(Z, 10.0 + cot.min(1e5), 0.01, [1.0, 0.0, 10.0], ISO));
    }
    push("grazing: θ0 or θ1 within 1e-7..1e-2 of ±π/2", "grazing_angles_stay_accurate", r);
    out
}

/// Worst error and failures of one method over one regime.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    pub rays: usize,
    pub worst: f64,
    pub worst_ray: usize,
    pub non_finite: usize,
    pub negative: usize,
}

pub fn outcome(gpu: &[f32], reference: &[f64]) -> Outcome {
    let mut o = Outcome { rays: gpu.len(), ..Default::default() };
    for (i, (&g, &r)) in gpu.iter().zip(reference).enumerate() {
        if !g.is_finite() {
            o.non_finite += 1;
        } else if g < 0.0 {
            o.negative += 1;
        }
        let e = relative_error(g, r);
        if e > o.worst || (e.is_nan() && !o.worst.is_nan()) {
            o.worst = e;
            o.worst_ray = i;
        }
    }
    o
}

/// The methods the report covers: the default and each other method at a few settings.
pub fn methods() -> Vec<Method> {
    ["table", "table:16", "paper-taylor:4", "paper-fit:4", "paper-fit:8", "march:64", "march:1024", "quad:8", "quad:64"]
        .iter()
        .map(|m| m.parse().expect("method names above are valid"))
        .collect()
}

/// Runs every regime through the probe with every method and returns the markdown report.
pub fn report(probe: &Probe, date: &str) -> Result<String> {
    let device = probe.context().info();
    let mut md = String::new();
    md.push_str("# Stability of the airlight methods\n\n");
    md.push_str("Written by `brume stability -o docs/stability.md`; do not edit by hand. Each regime of\n");
    md.push_str("`docs/airlight-math.md` is swept on log scales (`crates/brume-reference/src/stability.rs`);\n");
    md.push_str("every ray is evaluated on the GPU by the probe (f32, the renderer's shader code) and by the f64\n");
    md.push_str("integrator. Worst relative error; a reference below 1e-30 cd/m² counts as exact when the GPU also\n");
    md.push_str("gives below 1e-30. Failures are NaN or infinite results, and negative ones.\n\n");
    md.push_str(&format!("Device: {} ({}), Vulkan {}. Date: {date}.\n\n", device.name, device.kind_name(), device.api_string()));
    md.push_str("Each cell: worst relative error, and `F` with the count of failed rays (NaN, infinite or\n");
    md.push_str("negative) where there are any. `table` is the default method; the test named in the last\n");
    md.push_str("column pins it in that regime.\n\n");
    let methods = methods();
    md.push_str("| regime | rays |");
    for m in &methods {
        md.push_str(&format!(" `{m}` |"));
    }
    md.push_str(" pinned by |\n|---|---|");
    md.push_str(&"---|".repeat(methods.len()));
    md.push_str("---|\n");
    for regime in regimes() {
        let reference: Vec<f64> = regime.rays.iter().map(ProbeRay::reference).collect();
        md.push_str(&format!("| {} | {} |", regime.name, regime.rays.len()));
        for m in &methods {
            let gpu = probe.evaluate_with(&regime.rays, m)?;
            let o = outcome(&gpu, &reference);
            let failed = o.non_finite + o.negative;
            md.push_str(&if failed == 0 { format!(" {:.1e} |", o.worst) } else { format!(" {:.1e} F{failed} |", o.worst) });
            if *m == Method::default() {
                log_worst(&regime, &o, &gpu, &reference);
            }
        }
        md.push_str(&format!(" `{}` |\n", regime.test));
    }
    Ok(md)
}

fn log_worst(regime: &Regime, o: &Outcome, gpu: &[f32], reference: &[f64]) {
    let w = &regime.rays[o.worst_ray];
    let g = w.geometry();
    tracing::info!(
        "{}: worst ray {} (tp {:.3e}, h {:.3e}, r0 {:.3e}, r1 {:.3e}, d {:.3e}, σt {:.3e}, {:?}): GPU {:.6e}, reference {:.6e}",
        regime.name,
        o.worst_ray,
        g.tp,
        g.h,
        g.r0,
        g.r1,
        g.d,
        w.extinction,
        w.phase,
        gpu[o.worst_ray],
        reference[o.worst_ray]
    );
}
