//! The tail of the angular form and its baked table.
//!
//! With `T = tan(α/2)` (`α` the scattering angle; `T = tan(π/4 + θ/2)` of the angle `θ` seen
//! from the light), `dθ = 2 dT/(1 + T²)` and the optical path `u + r = tp + h T`, so the tail
//!
//!   R(a, T0) = ∫_{θ0}^{π/2} e^{-a (T(θ) - T0)} p(θ + π/2) dθ = ∫_0^∞ e^{-a s} q(T0 + s) ds,
//!   q(T) = 2 p(α(T)) / (1 + T²),   cos α = (1 - T²)/(1 + T²),
//!
//! gives the airlight of a point light as `σs I/h [e^{-σt r0} R(a, T0) - e^{-σt (d + r1)} R(a, T1)]`
//! with `a = σt h`. Both exponents are ≥ 0: nothing overflows.
//!
//! `R` spans many decades (it falls like `q(T0)/a` for large `a` and to 0 as `T0 → ∞`), so the
//! table stores the scaled value `S = R / N` with the normaliser
//!
//!   N(a, T) = q(T) / (a + k(T)),   k(T) = 1 / ((1 + T²) atan(1/T)),
//!
//! which is exact for an isotropic phase function at `a = 0` and for any phase function as
//! `a → ∞`; `S` stays of order one everywhere. The axes are `ln T` and `ln(a (1 + T))`: for
//! `T → ∞`, `R` depends on `a T` alone, and for `T → 0` on `a` alone, so both clamped edges of
//! the table are limits, not truncations. The shader (`shaders/method_table.glsl`) evaluates `N` and the
//! bilinear lookup exactly as [`TailTable::lookup`] does.

use crate::phase::Phase;
use crate::quad;
use rayon::prelude::*;

/// The grid of a tail table. Rows are uniform in `ln(a (1 + T))`. Columns follow `ln T` with
/// `t_inner` columns a decade for `T` in `[1e-4, 1e2]` (scattering angles from about 0.01° to
/// 179°, where phase functions change) and `t_outer` a decade beyond, where `R` follows power
/// laws. The column coordinate is piecewise linear in `ℓ = ln T`:
///
///   x(ℓ) = ρo (ℓ - ℓmin) + (ρi - ρo) clamp(ℓ - ℓlo, 0, ℓhi - ℓlo),
///
/// `ρ` in columns per unit of `ℓ`: one `log` and one `clamp` in the shader
/// (`shaders/method_table.glsl` computes the same `x`). Bilinear interpolation needs the mapping
/// monotonic and continuous, not smooth: a smooth (`ln cosh`) step measured the same errors
/// and cost two more `exp` and `log` per lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TailLayout {
    pub n_t: usize,
    pub n_a: usize,
    pub ln_t_min: f64,
    pub ln_t_max: f64,
    /// Columns per unit of `ln T` inside and outside the inner range.
    pub rho_inner: f64,
    pub rho_outer: f64,
    pub ln_t_inner_lo: f64,
    pub ln_t_inner_hi: f64,
    pub ln_a_min: f64,
    pub ln_a_max: f64,
}

impl TailLayout {
    /// `T ∈ [1e-7, 1e8]` (θ within 2e-7 of ±π/2) and `a (1 + T) ∈ [1e-9, 1e7]`; `t_inner` and
    /// `t_outer` columns a decade of `T` inside and outside `[1e-4, 1e2]`, `a_per_decade` rows.
    pub fn with_density(t_inner: usize, t_outer: usize, a_per_decade: usize) -> TailLayout {
        let ln10 = std::f64::consts::LN_10;
        let mut l = TailLayout {
            n_t: 0,
            n_a: 16 * a_per_decade + 1,
            ln_t_min: -7.0 * ln10,
            ln_t_max: 8.0 * ln10,
            rho_inner: t_inner as f64 / ln10,
            rho_outer: t_outer as f64 / ln10,
            ln_t_inner_lo: -4.0 * ln10,
            ln_t_inner_hi: 2.0 * ln10,
            ln_a_min: -9.0 * ln10,
            ln_a_max: 7.0 * ln10,
        };
        l.n_t = l.raw_column(l.ln_t_max).ceil() as usize + 1;
        l
    }

    /// Columns a decade inside and outside `[1e-4, 1e2]` and rows a decade, per phase function:
    /// the least that keeps the measured interpolation error (`examples/table_error.rs`,
    /// `docs/method.md`) near or below 3e-4.
    pub fn densities(phase: &Phase) -> (usize, usize, usize) {
        match phase {
            Phase::Isotropic | Phase::Rayleigh => (64, 8, 32),
            Phase::HenyeyGreenstein { .. } => (96, 8, 48),
            Phase::NishitaHazy => (96, 8, 32),
            Phase::NishitaMurky => (160, 8, 32),
        }
    }

    /// The grid for one phase function.
    pub fn for_phase(phase: &Phase) -> TailLayout {
        let (i, o, a) = TailLayout::densities(phase);
        TailLayout::with_density(i, o, a)
    }

    /// One grid fine enough for every phase function listed (tables that share an array image).
    pub fn covering(phases: &[Phase]) -> TailLayout {
        let d = phases.iter().map(TailLayout::densities).fold((1, 1, 1), |m, d| (m.0.max(d.0), m.1.max(d.1), m.2.max(d.2)));
        TailLayout::with_density(d.0, d.1, d.2)
    }

    /// The isotropic grid (457 × 513 texels, 916 KiB in f32).
    pub fn standard() -> TailLayout {
        TailLayout::for_phase(&Phase::Isotropic)
    }

    fn raw_column(&self, l: f64) -> f64 {
        self.rho_outer * (l - self.ln_t_min)
            + (self.rho_inner - self.rho_outer) * (l - self.ln_t_inner_lo).clamp(0.0, self.ln_t_inner_hi - self.ln_t_inner_lo)
    }

    /// The (unclamped) column coordinate of `T`.
    pub fn column_of(&self, t: f64) -> f64 {
        self.raw_column(t.ln())
    }

    /// `T` at a column (inverse of `column_of`, by bisection: it is monotonic).
    pub fn t_at(&self, column: usize) -> f64 {
        let target = column as f64;
        let (mut lo, mut hi) = (self.ln_t_min - 1.0, self.ln_t_max + 1.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.raw_column(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (0.5 * (lo + hi)).exp()
    }

    /// `a` at a row, for a column's `T`.
    pub fn a_at(&self, row: usize, t: f64) -> f64 {
        (self.ln_a_min + (self.ln_a_max - self.ln_a_min) * row as f64 / (self.n_a - 1) as f64).exp() / (1.0 + t)
    }

    /// Continuous texel coordinates of `(a, T)`, clamped to the grid.
    pub fn coords(&self, a: f64, t: f64) -> (f64, f64) {
        let x = self.column_of(t);
        let y = ((a * (1.0 + t)).ln() - self.ln_a_min) / (self.ln_a_max - self.ln_a_min) * (self.n_a - 1) as f64;
        let clamp = |v: f64, n: usize| if v.is_nan() { 0.0 } else { v.clamp(0.0, (n - 1) as f64) };
        (clamp(x, self.n_t), clamp(y, self.n_a))
    }
}

/// `q(T) = 2 p(α(T)) / (1 + T²)`.
pub fn q(phase: &Phase, t: f64) -> f64 {
    let t2 = t * t;
    if !t2.is_finite() {
        return 0.0;
    }
    let cos_alpha = (1.0 - t2) / (1.0 + t2);
    2.0 * phase.eval(cos_alpha) / (1.0 + t2)
}

/// A short segment `[T0, T0 + dT]` of the tail's integrand `e^{-a (T - T0)} q(T)` whose
/// 4-point Gauss–Legendre rule is within 4e-6 of the integral (measured by the test
/// `four_points_suffice_on_short_segments`; 16 points elsewhere, `shaders/tail.glsl`): the
/// segment is at most half of `q`'s scale there, `√(T0² + c²)` (`c`: `Phase::segment_scale`,
/// the distance to `q`'s nearest singularity), and the exponent falls by at most 1 along it.
pub const SHORT_SEGMENT_OF_SCALE: f64 = 0.5;
pub const SHORT_SEGMENT_EXPONENT: f64 = 1.0;

/// Whether `[T0, T0 + dT]` takes the 4-point rule (see `SHORT_SEGMENT_OF_SCALE`).
pub fn four_points_suffice(phase: &Phase, a: f64, t0: f64, dt: f64) -> bool {
    dt <= SHORT_SEGMENT_OF_SCALE * segment_scale_at(phase, t0) && a * dt <= SHORT_SEGMENT_EXPONENT
}

/// `q`'s scale at `T0`, `√(T0² + c²)` (`c`: `Phase::segment_scale`), on which the segment rules
/// measure a segment (`shaders/tail.glsl`, `segment_scale_at`).
pub fn segment_scale_at(phase: &Phase, t0: f64) -> f64 {
    let c = phase.segment_scale();
    (t0 * t0 + c * c).sqrt()
}

/// Where the segment rule (4 points where [`four_points_suffice`], else 16) is trusted to tell
/// a short segment from a long one without the tail at the far end: the segment is at most
/// twice `q`'s scale and the exponent falls by at most 8 along it. There, wherever the rule
/// gives less than half of `R(a, T0)` it is within 4e-6 of the integral (the test
/// `the_trusted_rule_is_exact_where_it_finds_a_short_segment`), so the shader takes it without
/// reading the table at `T1` (`shaders/point_table.glsl`).
pub const SEGMENT_TRUSTED_OF_SCALE: f64 = 2.0;
pub const SEGMENT_TRUSTED_EXPONENT: f64 = 8.0;

/// Whether the segment rule is trusted on `[T0, T0 + dT]` (see `SEGMENT_TRUSTED_OF_SCALE`).
pub fn segment_rule_trusted(phase: &Phase, a: f64, t0: f64, dt: f64) -> bool {
    dt <= SEGMENT_TRUSTED_OF_SCALE * segment_scale_at(phase, t0) && a * dt <= SEGMENT_TRUSTED_EXPONENT
}

/// Whether, beyond the trusted region, the tail at the far end can still be more than half the
/// tail at the eye (a long segment whose tails cancel), so that the shader must keep the rule for
/// such segments as well. Not for phase functions whose `q` falls with `T` on the scale
/// `segment_scale` (isotropic, Rayleigh, forward Henyey–Greenstein, Nishita's hazy model): their
/// far tail is at most 0.41 of the eye's there (0.41 on a grid in f64, 0.37 in the samples of the
/// test `beyond_the_trusted_region_the_tails_do_not_cancel`). Backward Henyey–Greenstein peaks at
/// large `T`, and Nishita's murky model measured 0.55.
pub fn long_segments_cancel(phase: &Phase) -> bool {
    match *phase {
        Phase::HenyeyGreenstein { g } => g < 0.0,
        Phase::NishitaMurky => true,
        Phase::Isotropic | Phase::Rayleigh | Phase::NishitaHazy => false,
    }
}

/// `∫ e^{-a (T - T0)} q(T) dT` over `[T0, T0 + dT]` by the shader's rule: Gauss–Legendre with 4
/// points where [`four_points_suffice`], else 16 (`shaders/tail.glsl`, `segment_integral`).
pub fn segment_by_rule(phase: &Phase, a: f64, t0: f64, dt: f64) -> f64 {
    let n = if four_points_suffice(phase, a, t0, dt) { 4 } else { 16 };
    let (x, w) = crate::paper::gauss_legendre(n);
    let half = 0.5 * dt;
    x.iter().zip(&w).map(|(xi, wi)| wi * (-a * half * (1.0 + xi)).exp() * q(phase, t0 + half * (1.0 + xi))).sum::<f64>() * half
}

/// `k(T) = q_iso(T) / R_iso(0, T) = 1 / ((1 + T²) atan(1/T))`.
pub fn k_iso(t: f64) -> f64 {
    1.0 / ((1.0 + t * t) * (1.0 / t).atan())
}

/// The normaliser `N(a, T) = q(T) / (a + k(T))`.
pub fn normaliser(phase: &Phase, a: f64, t: f64) -> f64 {
    q(phase, t) / (a + k_iso(t))
}

/// `R(a, T0) = ∫_0^∞ e^{-a s} q(T0 + s) ds`, by adaptive quadrature (the baking form).
pub fn tail_direct(phase: &Phase, a: f64, t0: f64) -> f64 {
    let scale = 1.0 / (a + 1.0 / (1.0 + t0));
    quad::integrate_to_infinity(|s| (-a * s).exp() * q(phase, t0 + s), 0.0, scale, 1e-12, 0.0, 4000).value
}

/// `R(a, T0)` again, by an independent route for tests: the integral over `β = π - α ∈ [0, β0]`,
/// where `T = cot(β/2)` and `T - T0 = sin((β0 - β)/2) / (sin(β/2) sin(β0/2))` has no cancellation.
pub fn tail_by_angle(phase: &Phase, a: f64, t0: f64) -> f64 {
    let beta0 = 2.0 * (1.0 / t0).atan();
    let s0 = (0.5 * beta0).sin();
    let f = |beta: f64| {
        let s = (0.5 * beta).sin();
        if s == 0.0 {
            return 0.0;
        }
        let dt = (0.5 * (beta0 - beta)).sin() / (s * s0);
        (-a * dt).exp() * phase.eval(-beta.cos())
    };
    let mut breaks = vec![0.0];
    for k in 1..=30 {
        breaks.push(beta0 * (1.0 - 0.5f64.powi(k)));
    }
    breaks.push(beta0);
    quad::integrate(f, &breaks, 1e-12, 0.0, 8000).value
}

/// A baked table of `S = R / N` for one phase function.
#[derive(Clone, Debug)]
pub struct TailTable {
    pub phase: Phase,
    pub layout: TailLayout,
    /// Row-major: `values[row * n_t + column]`.
    pub values: Vec<f32>,
}

impl TailTable {
    pub fn bake(phase: Phase, layout: TailLayout) -> TailTable {
        TailTable::bake_with_progress(phase, layout, &|| {})
    }

    /// [`TailTable::bake`], calling `row_done` after each of the `layout.n_a` rows (from any thread).
    pub fn bake_with_progress(phase: Phase, layout: TailLayout, row_done: &(dyn Fn() + Sync)) -> TailTable {
        let values: Vec<f32> = (0..layout.n_a)
            .into_par_iter()
            .flat_map_iter(|row| {
                row_done();
                (0..layout.n_t).map(move |col| {
                    let t = layout.t_at(col);
                    let a = layout.a_at(row, t);
                    (tail_direct(&phase, a, t) / normaliser(&phase, a, t)) as f32
                })
            })
            .collect();
        TailTable { phase, layout, values }
    }

    /// Bilinear interpolation of `S`, as the shader does it.
    pub fn scaled(&self, a: f64, t: f64) -> f64 {
        let l = &self.layout;
        let (x, y) = l.coords(a, t);
        let i = (x.floor() as usize).min(l.n_t - 2);
        let j = (y.floor() as usize).min(l.n_a - 2);
        let (fx, fy) = (x - i as f64, y - j as f64);
        let v = |r: usize, c: usize| self.values[r * l.n_t + c] as f64;
        let bottom = v(j, i) * (1.0 - fx) + v(j, i + 1) * fx;
        let top = v(j + 1, i) * (1.0 - fx) + v(j + 1, i + 1) * fx;
        bottom * (1.0 - fy) + top * fy
    }

    /// `R(a, T)` from the table.
    pub fn lookup(&self, a: f64, t: f64) -> f64 {
        self.scaled(a, t) * normaliser(&self.phase, a, t)
    }

    pub fn bytes(&self) -> usize {
        self.values.len() * 4
    }
}
