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
//! the table are limits, not truncations. The shader (`shaders/tail.glsl`) evaluates `N` and the
//! bilinear lookup exactly as [`TailTable::lookup`] does.

use crate::phase::Phase;
use crate::quad;
use rayon::prelude::*;

/// The grid of a tail table: `n_t` columns uniform in `ln T`, `n_a` rows uniform in `ln(a (1 + T))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TailLayout {
    pub n_t: usize,
    pub n_a: usize,
    pub ln_t_min: f64,
    pub ln_t_max: f64,
    pub ln_a_min: f64,
    pub ln_a_max: f64,
}

impl TailLayout {
    /// `T ∈ [1e-7, 1e8]` (θ within 2e-7 of ±π/2) and `a (1 + T) ∈ [1e-9, 1e7]`, with the given
    /// number of samples per decade on each axis.
    pub fn with_density(t_per_decade: usize, a_per_decade: usize) -> TailLayout {
        let ln10 = std::f64::consts::LN_10;
        TailLayout {
            n_t: 15 * t_per_decade + 1,
            n_a: 16 * a_per_decade + 1,
            ln_t_min: -7.0 * ln10,
            ln_t_max: 8.0 * ln10,
            ln_a_min: -9.0 * ln10,
            ln_a_max: 7.0 * ln10,
        }
    }

    /// The default: 24 columns and 32 rows a decade (361 × 513 texels, 724 KiB in f32); worst
    /// interpolation error 1.1e-4 for the isotropic phase function (`examples/table_error.rs`).
    pub fn standard() -> TailLayout {
        TailLayout::with_density(24, 32)
    }

    pub fn t_at(&self, column: usize) -> f64 {
        (self.ln_t_min + (self.ln_t_max - self.ln_t_min) * column as f64 / (self.n_t - 1) as f64).exp()
    }

    /// `a` at a row, for a column's `T`.
    pub fn a_at(&self, row: usize, t: f64) -> f64 {
        (self.ln_a_min + (self.ln_a_max - self.ln_a_min) * row as f64 / (self.n_a - 1) as f64).exp() / (1.0 + t)
    }

    /// Continuous texel coordinates of `(a, T)`, clamped to the grid.
    pub fn coords(&self, a: f64, t: f64) -> (f64, f64) {
        let x = (t.ln() - self.ln_t_min) / (self.ln_t_max - self.ln_t_min) * (self.n_t - 1) as f64;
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
        let values: Vec<f32> = (0..layout.n_a)
            .into_par_iter()
            .flat_map_iter(|row| {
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
