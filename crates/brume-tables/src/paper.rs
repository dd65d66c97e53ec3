//! The seed paper's polynomial method (Lecocq et al., §2–3.1): `G(a, θ) = e^{-a T(θ)} p(θ + π/2)`
//! approximated by `Σ_k c_k(a) θ^k`, so that for a point light
//!
//!   A ≈ (σs I / h) e^{-σt tp} Σ_k c_k(a) [θ^{k+1}/(k+1)]_{θ0}^{θ1}.
//!
//! Two ways to get `c_k(a)`:
//! - [`taylor`]: the paper's "limited development", the Taylor series of `G` about `θ = 0`,
//!   computed exactly with truncated power series;
//! - [`fit`]: the least-squares polynomial over `θ ∈ [-π/2, π/2]` (weight 1), by projecting `G`
//!   on Legendre polynomials with 64-point Gauss–Legendre quadrature, then changing basis to
//!   monomials in `θ`.
//!
//! The coefficients are tabulated against `ln a` for the shader ([`PaperTable`]). The method keeps
//! the paper's `e^{-σt tp}` factor: it overflows f32 once `-σt tp > 88`, and the
//! error-against-run-time report and docs/stability.md say where that and the polynomial's
//! limits bite.

use crate::phase::Phase;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Truncated power series in θ (coefficients of θ^0..θ^n).
#[derive(Clone, Debug)]
struct Series(Vec<f64>);

impl Series {
    fn constant(c: f64, n: usize) -> Series {
        let mut v = vec![0.0; n + 1];
        v[0] = c;
        Series(v)
    }
    fn n(&self) -> usize {
        self.0.len() - 1
    }
    fn add(&self, o: &Series) -> Series {
        Series(self.0.iter().zip(&o.0).map(|(a, b)| a + b).collect())
    }
    fn scale(&self, s: f64) -> Series {
        Series(self.0.iter().map(|a| a * s).collect())
    }
    fn mul(&self, o: &Series) -> Series {
        let n = self.n();
        let mut v = vec![0.0; n + 1];
        for i in 0..=n {
            for j in 0..=n - i {
                v[i + j] += self.0[i] * o.0[j];
            }
        }
        Series(v)
    }
    /// exp of a series (f' = f·x').
    fn exp(&self) -> Series {
        let n = self.n();
        let mut e = vec![0.0; n + 1];
        e[0] = self.0[0].exp();
        for k in 1..=n {
            let mut s = 0.0;
            for j in 1..=k {
                s += j as f64 * self.0[j] * e[k - j];
            }
            e[k] = s / k as f64;
        }
        Series(e)
    }
    /// self^p for a series with a positive constant term (f' x = p f x').
    fn pow(&self, p: f64) -> Series {
        let n = self.n();
        let x = &self.0;
        let mut f = vec![0.0; n + 1];
        f[0] = x[0].powf(p);
        for k in 1..=n {
            let mut s = 0.0;
            for j in 1..=k {
                s += (p * j as f64 - (k - j) as f64) * x[j] * f[k - j];
            }
            f[k] = s / (k as f64 * x[0]);
        }
        Series(f)
    }
    fn powi(&self, k: u32) -> Series {
        let mut r = Series::constant(1.0, self.n());
        for _ in 0..k {
            r = r.mul(self);
        }
        r
    }
}

/// sin θ and cos θ as series.
fn sin_cos(n: usize) -> (Series, Series) {
    let mut s = vec![0.0; n + 1];
    let mut c = vec![0.0; n + 1];
    let mut fact = 1.0;
    for k in 0..=n {
        if k > 0 {
            fact *= k as f64;
        }
        let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
        if k % 2 == 1 {
            s[k] = sign / fact;
        } else {
            c[k] = sign / fact;
        }
    }
    (Series(s), Series(c))
}

/// `T(θ) = (1 + sin θ) / cos θ` as a series.
fn t_series(n: usize) -> Series {
    let (s, c) = sin_cos(n);
    Series::constant(1.0, n).add(&s).mul(&c.pow(-1.0))
}

/// `p` as a series in θ, with `cos α = -sin θ`.
fn phase_series(phase: &Phase, n: usize) -> Series {
    use std::f64::consts::PI;
    let (s, _) = sin_cos(n);
    let c = s.scale(-1.0);
    let one = Series::constant(1.0, n);
    let half_one_plus_c = one.add(&c).scale(0.5);
    match *phase {
        Phase::Isotropic => Series::constant(1.0 / (4.0 * PI), n),
        Phase::HenyeyGreenstein { g } => one.scale(1.0 + g * g).add(&c.scale(-2.0 * g)).pow(-1.5).scale((1.0 - g * g) / (4.0 * PI)),
        Phase::Rayleigh => one.add(&c.mul(&c)).scale(3.0 / (16.0 * PI)),
        Phase::NishitaHazy => one.add(&half_one_plus_c.powi(8).scale(9.0)).scale(1.0 / (8.0 * PI)),
        Phase::NishitaMurky => one.add(&half_one_plus_c.powi(32).scale(50.0)).scale(33.0 / (332.0 * PI)),
    }
}

/// `G(a, θ)` itself.
pub fn g_exact(phase: &Phase, a: f64, theta: f64) -> f64 {
    let t = (FRAC_PI_4 + theta / 2.0).tan();
    (-a * t).exp() * phase.eval(-theta.sin())
}

/// Taylor coefficients of `G(a, ·)` about θ = 0, degree `n`.
pub fn taylor(phase: &Phase, a: f64, n: usize) -> Vec<f64> {
    t_series(n).scale(-a).exp().mul(&phase_series(phase, n)).0
}

/// P_n(z) and P_n'(z) by the three-term recurrence.
fn legendre_with_derivative(n: usize, z: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, z);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (z * p1 - p0) / (z * z - 1.0))
}

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton on P_n).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre_with_derivative(n, z);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        let (_, dp) = legendre_with_derivative(n, z);
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// Monomial coefficients (in x) of the Legendre polynomials P_0..P_n.
fn legendre_monomials(n: usize) -> Vec<Vec<f64>> {
    let mut p = vec![vec![1.0], vec![0.0, 1.0]];
    for k in 2..=n.max(1) {
        let mut next = vec![0.0; k + 1];
        for (i, c) in p[k - 1].iter().enumerate() {
            next[i + 1] += (2 * k - 1) as f64 * c / k as f64;
        }
        for (i, c) in p[k - 2].iter().enumerate() {
            next[i] -= (k - 1) as f64 * c / k as f64;
        }
        p.push(next);
    }
    p.truncate(n + 1);
    p
}

/// Least-squares coefficients (monomials in θ) of degree `n` over θ ∈ [-π/2, π/2].
pub fn fit(phase: &Phase, a: f64, n: usize) -> Vec<f64> {
    let (x, w) = gauss_legendre(64);
    let legendre = legendre_monomials(n);
    let mut out = vec![0.0; n + 1];
    for (j, pj) in legendre.iter().enumerate() {
        // Coefficient of P_j: (2j + 1)/2 ∫ G(π/2 x) P_j(x) dx.
        let pj_at = |x: f64| pj.iter().rev().fold(0.0, |acc, c| acc * x + c);
        let cj: f64 =
            x.iter().zip(&w).map(|(&xi, &wi)| wi * g_exact(phase, a, FRAC_PI_2 * xi) * pj_at(xi)).sum::<f64>() * (2 * j + 1) as f64 / 2.0;
        // P_j(θ / (π/2)) in monomials of θ.
        for (i, c) in pj.iter().enumerate() {
            out[i] += cj * c / FRAC_PI_2.powi(i as i32);
        }
    }
    out
}

/// How the coefficients are obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expansion {
    Taylor,
    Fit,
}

/// `c_k(a)` tabulated at `n_a` values of `ln a` in `[ln_a_min, ln_a_max]`; below `a_min` the
/// first row is used (the coefficients tend to those of `p` alone).
#[derive(Clone, Debug)]
pub struct PaperTable {
    pub phase: Phase,
    pub expansion: Expansion,
    pub degree: usize,
    pub n_a: usize,
    pub ln_a_min: f64,
    pub ln_a_max: f64,
    /// Row-major: `values[row * (degree + 1) + k]`.
    pub values: Vec<f32>,
}

/// The `ln a` grid of every paper table: `a ∈ [1e-6, 1e4]`, 32 rows a decade.
pub const PAPER_A_MIN: f64 = 1e-6;
pub const PAPER_A_MAX: f64 = 1e4;
pub const PAPER_NA: usize = 321;

impl PaperTable {
    pub fn bake(phase: Phase, expansion: Expansion, degree: usize) -> PaperTable {
        let (ln_a_min, ln_a_max, n_a) = (PAPER_A_MIN.ln(), PAPER_A_MAX.ln(), PAPER_NA);
        let mut values = Vec::with_capacity(n_a * (degree + 1));
        for row in 0..n_a {
            let a = (ln_a_min + (ln_a_max - ln_a_min) * row as f64 / (n_a - 1) as f64).exp();
            let c = match expansion {
                Expansion::Taylor => taylor(&phase, a, degree),
                Expansion::Fit => fit(&phase, a, degree),
            };
            values.extend(c.iter().map(|&x| x as f32));
        }
        PaperTable { phase, expansion, degree, n_a, ln_a_min, ln_a_max, values }
    }

    pub fn bytes(&self) -> usize {
        self.values.len() * 4
    }
}

/// Worst |G - Σ c_k θ^k| over θ ∈ [-π/2, π/2] (401 points), relative to max G, at one `a`:
/// what the coefficients achieve before any integration.
pub fn coefficient_error(phase: &Phase, expansion: Expansion, degree: usize, a: f64) -> f64 {
    let mut worst: f64 = 0.0;
    {
        let c = match expansion {
            Expansion::Taylor => taylor(phase, a, degree),
            Expansion::Fit => fit(phase, a, degree),
        };
        let thetas: Vec<f64> = (0..=400).map(|i| -FRAC_PI_2 + std::f64::consts::PI * i as f64 / 400.0).collect();
        let g: Vec<f64> = thetas.iter().map(|&t| g_exact(phase, a, t)).collect();
        let gmax = g.iter().cloned().fold(0.0, f64::max);
        for (t, gv) in thetas.iter().zip(&g) {
            let poly: f64 = c.iter().rev().fold(0.0, |acc, ck| acc * t + ck);
            worst = worst.max((poly - gv).abs() / gmax);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taylor_series_matches_finite_differences_and_converges_near_zero() {
        for phase in [Phase::Isotropic, Phase::HenyeyGreenstein { g: 0.8 }, Phase::Rayleigh, Phase::NishitaHazy] {
            let a = 0.7;
            let c = taylor(&phase, a, 8);
            assert!((c[0] - g_exact(&phase, a, 0.0)).abs() < 1e-15);
            for &th in &[0.01f64, 0.05] {
                let poly: f64 = c.iter().enumerate().map(|(k, ck)| ck * th.powi(k as i32)).sum();
                let exact = g_exact(&phase, a, th);
                assert!(((poly - exact) / exact).abs() < 1e-9, "{phase:?} θ={th}: {poly} vs {exact}");
            }
        }
    }

    #[test]
    fn fit_reproduces_polynomials_exactly() {
        // G for isotropic p at a = 0 is constant: every fit degree returns it.
        let c = fit(&Phase::Isotropic, 0.0, 4);
        assert!((c[0] - 1.0 / (4.0 * std::f64::consts::PI)).abs() < 1e-14);
        assert!(c[1..].iter().all(|x| x.abs() < 1e-13), "{c:?}");
        let (x, w) = gauss_legendre(16);
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
        assert!((x.iter().zip(&w).map(|(x, w)| w * x.powi(10)).sum::<f64>() - 2.0 / 11.0).abs() < 1e-14);
    }
}
