//! The baked tail table against direct f64 quadrature over its whole domain.

use brume_tables::tail::{self, TailLayout, TailTable};
use brume_tables::Phase;
use std::f64::consts::PI;

/// Every phase function, with Henyey–Greenstein near both of its ends.
const SEGMENT_PHASES: [Phase; 9] = [
    Phase::Isotropic,
    Phase::Rayleigh,
    Phase::NishitaHazy,
    Phase::NishitaMurky,
    Phase::HenyeyGreenstein { g: 0.995 },
    Phase::HenyeyGreenstein { g: 0.9 },
    Phase::HenyeyGreenstein { g: 0.5 },
    Phase::HenyeyGreenstein { g: -0.5 },
    Phase::HenyeyGreenstein { g: -0.995 },
];

/// A uniform [0, 1) generator (an LCG: the tests need spread, not quality).
fn uniform_from(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `T0` log-uniform in [1e-7, 1e8], `a` in [1e-9, 1e7], and the limit on a segment from `T0` that
/// a rule with these bounds admits: `min(of_scale √(T0² + c²), exponent / a)`.
fn sample_limit(uniform: &mut impl FnMut() -> f64, c: f64, of_scale: f64, exponent: f64) -> (f64, f64, f64) {
    let t0 = 10f64.powf(-7.0 + 15.0 * uniform());
    let a = 10f64.powf(-9.0 + 16.0 * uniform());
    let limit = (of_scale * (t0 * t0 + c * c).sqrt()).min(exponent / a);
    (t0, a, limit)
}

/// Worst relative error of the table for `phase` on its own grid, at the centres of a spread of
/// cells covering the whole grid (every `stride`-th row and column, and the last), against the
/// independent β-form quadrature.
fn worst_error(phase: Phase, stride: usize) -> (f64, f64, f64) {
    let table = TailTable::bake(phase, TailLayout::for_phase(&phase));
    let l = table.layout;
    let mut worst = (0.0, 0.0, 0.0);
    for row in (0..l.n_a - 1).step_by(stride).chain([l.n_a - 2]) {
        for col in (0..l.n_t - 1).step_by(stride).chain([l.n_t - 2]) {
            let t = ((l.t_at(col).ln() + l.t_at(col + 1).ln()) / 2.0).exp();
            let ln_ap = l.ln_a_min + (l.ln_a_max - l.ln_a_min) * (row as f64 + 0.5) / (l.n_a - 1) as f64;
            let a = ln_ap.exp() / (1.0 + t);
            let want = tail::tail_by_angle(&phase, a, t);
            let got = table.lookup(a, t);
            let rel = ((got - want) / want).abs();
            if rel > worst.0 {
                worst = (rel, a, t);
            }
        }
    }
    worst
}

/// Each phase function's table against quadrature, with the bound docs/method.md documents.
#[test]
fn every_phase_table_matches_direct_quadrature_over_its_domain() {
    let cases = [
        (Phase::Isotropic, 1e-4),
        (Phase::HenyeyGreenstein { g: 0.9 }, 3e-4),
        (Phase::HenyeyGreenstein { g: 0.99 }, 4e-4),
        (Phase::Rayleigh, 4e-4),
        (Phase::NishitaHazy, 4e-4),
        (Phase::NishitaMurky, 5e-4),
    ];
    for (phase, bound) in cases {
        let (rel, a, t) = worst_error(phase, 7);
        println!("{phase:?}: worst relative error {rel:.3e} at a = {a:.3e}, T = {t:.3e} (bound {bound:e})");
        assert!(rel < bound, "{phase:?}: worst relative error {rel:e} at a = {a:e}, T = {t:e}");
    }
}

#[test]
fn baking_form_and_angle_form_of_the_tail_agree() {
    for phase in [Phase::Isotropic, Phase::HenyeyGreenstein { g: 0.9 }, Phase::Rayleigh, Phase::NishitaMurky] {
        for &(a, t) in &[(1e-6, 1e-5), (0.3, 0.7), (50.0, 2.0), (1e4, 1e-3), (1e-3, 1e6), (2.0, 30.0)] {
            let x = tail::tail_direct(&phase, a, t);
            let y = tail::tail_by_angle(&phase, a, t);
            assert!(((x - y) / y).abs() < 1e-9, "{phase:?} a={a} T={t}: {x} vs {y}");
        }
    }
}

#[test]
fn tail_at_zero_extinction_is_the_closed_form() {
    // Isotropic, a = 0: R = (π/2 - θ)/(4π) = 2 atan(1/T)/(4π).
    let table = TailTable::bake(Phase::Isotropic, TailLayout::with_density(8, 4, 4));
    for &t in &[1e-6f64, 1e-2, 0.5, 1.0, 7.0, 1e3, 1e7] {
        let want = 2.0 * (1.0 / t).atan() / (4.0 * PI);
        let direct = tail::tail_direct(&Phase::Isotropic, 0.0, t);
        let table_value = table.lookup(0.0, t);
        assert!(((direct - want) / want).abs() < 1e-10, "direct T={t}: {direct} vs {want}");
        assert!(((table_value - want) / want).abs() < 1e-6, "table T={t}: {table_value} vs {want}");
    }
}

/// The short-segment rule (`tail::four_points_suffice`): wherever it takes the 4-point
/// Gauss–Legendre rule for `∫ e^{-a (T - T0)} q(T) dT`, that rule is within 4e-6 of adaptive
/// quadrature, for every phase function, over log-uniform `T0` in [1e-7, 1e8], `a` in
/// [1e-9, 1e7] and segments from the rule's limit down to a thousandth of it.
#[test]
fn four_points_suffice_on_short_segments() {
    let (x, w) = brume_tables::paper::gauss_legendre(4);
    let mut uniform = uniform_from(12345);
    for phase in SEGMENT_PHASES {
        let c = phase.segment_scale();
        let mut worst = 0.0f64;
        let mut taken = 0;
        while taken < 5000 {
            let (t0, a, limit) = sample_limit(&mut uniform, c, tail::SHORT_SEGMENT_OF_SCALE, tail::SHORT_SEGMENT_EXPONENT);
            // Just inside the limit (the rule's own comparison), and shorter.
            let dt = limit * (1.0 - 1e-12) * 10f64.powf(-3.0 * uniform() * uniform());
            if dt < 1e-9 * t0 {
                continue; // below what f32 resolves at T0
            }
            assert!(tail::four_points_suffice(&phase, a, t0, dt));
            let f = |t: f64| (-a * (t - t0)).exp() * tail::q(&phase, t);
            let exact = brume_tables::quad::integrate(f, &[t0, t0 + dt], 1e-13, 0.0, 4000).value;
            let half = 0.5 * dt;
            let four: f64 = x.iter().zip(&w).map(|(xi, wi)| wi * f(t0 + half * (1.0 + xi))).sum::<f64>() * half;
            worst = worst.max(((four - exact) / exact).abs());
            taken += 1;
        }
        assert!(worst < 4e-6, "{phase:?}: 4-point rule {worst:.2e} off on a short segment");
        println!("{phase:?}: worst {worst:.2e}");
    }
    // Past the limit the rule says no.
    let iso = Phase::Isotropic;
    assert!(!tail::four_points_suffice(&iso, 1e-3, 1.0, 0.8));
    assert!(!tail::four_points_suffice(&iso, 10.0, 1.0, 0.2));
}

/// The shader decides that a segment is short (its integral taken from the rule, not from the
/// difference of two tails) without the tail at the far end, wherever the trusted rule gives
/// less than half of the tail at the eye. There the rule must be as exact as on the segments
/// that `four_points_suffice` admits. Sampled as above, with segments from the trusted limit
/// down to a thousandth of it.
#[test]
fn the_trusted_rule_is_exact_where_it_finds_a_short_segment() {
    let mut uniform = uniform_from(6789);
    for phase in SEGMENT_PHASES {
        let c = phase.segment_scale();
        let (mut worst, mut short, mut tried) = (0.0f64, 0, 0);
        while tried < 3000 {
            let (t0, a, limit) = sample_limit(&mut uniform, c, tail::SEGMENT_TRUSTED_OF_SCALE, tail::SEGMENT_TRUSTED_EXPONENT);
            let dt = limit * (1.0 - 1e-12) * 10f64.powf(-3.0 * uniform());
            if dt < 1e-9 * t0 {
                continue;
            }
            assert!(tail::segment_rule_trusted(&phase, a, t0, dt));
            tried += 1;
            let rule = tail::segment_by_rule(&phase, a, t0, dt);
            if rule >= 0.5 * tail::tail_direct(&phase, a, t0) {
                continue; // the shader reads the far tail and decides as before
            }
            let f = |t: f64| (-a * (t - t0)).exp() * tail::q(&phase, t);
            let exact = brume_tables::quad::integrate(f, &[t0, t0 + dt], 1e-13, 0.0, 4000).value;
            worst = worst.max(((rule - exact) / exact).abs());
            short += 1;
        }
        assert!(short > 300, "{phase:?}: only {short} short segments sampled");
        assert!(worst < 4e-6, "{phase:?}: the rule is {worst:.2e} off on a segment it finds short");
        println!("{phase:?}: {short} short, worst {worst:.2e}");
    }
    let iso = Phase::Isotropic;
    assert!(!tail::segment_rule_trusted(&iso, 1e-3, 1.0, 3.0));
    assert!(!tail::segment_rule_trusted(&iso, 10.0, 1.0, 0.9));
}

/// Beyond the trusted region the shader takes the difference of the two tails without the
/// rule, for every phase function but those that `long_segments_cancel` names. That loses at
/// most one bit only if the far tail is at most half the eye's there. Sampled from the trusted
/// limit out to a thousand times it.
#[test]
fn beyond_the_trusted_region_the_tails_do_not_cancel() {
    let mut uniform = uniform_from(4242);
    let mut checked = 0;
    for phase in SEGMENT_PHASES.into_iter().chain([Phase::HenyeyGreenstein { g: 0.2 }]) {
        if tail::long_segments_cancel(&phase) {
            continue;
        }
        checked += 1;
        let c = phase.segment_scale();
        let mut worst = 0.0f64;
        for _ in 0..1500 {
            let (t0, a, limit) = sample_limit(&mut uniform, c, tail::SEGMENT_TRUSTED_OF_SCALE, tail::SEGMENT_TRUSTED_EXPONENT);
            let dt = limit * (1.0 + 1e-12) * 10f64.powf(3.0 * uniform());
            assert!(!tail::segment_rule_trusted(&phase, a, t0, dt));
            let far = (-a * dt).exp() * tail::tail_direct(&phase, a, t0 + dt);
            worst = worst.max(far / tail::tail_direct(&phase, a, t0));
        }
        assert!(worst <= 0.45, "{phase:?}: beyond the trusted region the far tail is {worst:.3} of the eye's");
        println!("{phase:?}: far tail at most {worst:.3} of the eye's");
    }
    assert_eq!(checked, 7);
}
