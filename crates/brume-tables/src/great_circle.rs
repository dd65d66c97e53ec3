//! Great-circle running integrals of a luminous intensity distribution (the seed paper's
//! `D_n(ψ)`, `docs/airlight-math.md`).
//!
//! Along one ray the direction of the light's travel, seen from the light, runs over half a
//! great circle of the direction sphere. A circle is fixed by its unit normal `n`; `n` and `-n`
//! give the same circle, so normals are taken on the hemisphere `z ≥ 0` of the light's frame,
//! parameterised by the octahedral map (continuous, and uniform enough: cells differ in solid
//! angle by at most 2×). On each circle `c(ψ) = cos ψ e1(n) + sin ψ e2(n)`, with the basis of
//! Duff et al. 2017, continuous in `n` for `z > -1`, and
//!
//!   D_n(ψ) = ∫_0^ψ I(c(ψ')) dψ',   ψ ∈ [0, 2π],   D_n(ψ + 2π) = D_n(ψ) + D_n(2π).
//!
//! Then `∫_{θ0}^{θ1} I(ω(θ)) dθ = ±(D_n(ψ(θ1)) - D_n(ψ(θ0)))`. The table holds `D` at
//! `n_normal²` normals (cell corners, edges included) and `n_psi + 1` angles; lookups are
//! trilinear. Each cell in ψ is integrated with 4-point Gauss–Legendre (the profile is
//! bilinear between its own nodes, so this is exact to its curvature within a cell).

use crate::vec3::{cross, dot, Vec3};
use std::f64::consts::TAU;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CircleLayout {
    /// Normals per side of the octahedral square.
    pub n_normal: usize,
    /// Cells in ψ over a full turn.
    pub n_psi: usize,
}

impl CircleLayout {
    pub const DEFAULT: CircleLayout = CircleLayout { n_normal: 64, n_psi: 512 };

    pub fn len(&self) -> usize {
        self.n_normal * self.n_normal * (self.n_psi + 1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The unit normal at octahedral coordinates `(u, v) ∈ [-1, 1]²` (hemisphere `z ≥ 0`).
pub fn normal_at(u: f64, v: f64) -> Vec3 {
    let (x, y) = (0.5 * (u + v), 0.5 * (u - v));
    let z = 1.0 - x.abs() - y.abs();
    let n = (x * x + y * y + z * z).sqrt();
    [x / n, y / n, z / n]
}

/// Octahedral coordinates of a unit normal with `z ≥ 0`.
pub fn octahedral(n: Vec3) -> (f64, f64) {
    let s = n[0].abs() + n[1].abs() + n[2];
    let (x, y) = (n[0] / s, n[1] / s);
    (x + y, x - y)
}

/// An orthonormal basis `(e1, e2)` of the plane normal to `n` with `e1 × e2 = n` (Duff et al.
/// 2017, "Building an orthonormal basis, revisited"; continuous for `n.z > -1`).
pub fn circle_basis(n: Vec3) -> (Vec3, Vec3) {
    let a = -1.0 / (1.0 + n[2]);
    let b = n[0] * n[1] * a;
    ([1.0 + n[0] * n[0] * a, b, -n[0]], [b, 1.0 + n[1] * n[1] * a, -n[1]])
}

#[derive(Clone, Debug)]
pub struct CircleTable {
    pub layout: CircleLayout,
    /// `D` at normal `(iu, iv)` and angle `j`: `values[(iu * n_normal + iv) * (n_psi + 1) + j]`.
    pub values: Vec<f64>,
}

const GL4_X: [f64; 4] = [0.069_431_844_202_973_7, 0.330_009_478_207_571_9, 0.669_990_521_792_428_1, 0.930_568_155_797_026_3];
const GL4_W: [f64; 4] = [0.173_927_422_568_726_9, 0.326_072_577_431_273_1, 0.326_072_577_431_273_1, 0.173_927_422_568_726_9];

impl CircleTable {
    /// Bakes the table of `intensity` (candela towards a unit direction in the light's frame).
    pub fn bake(layout: CircleLayout, intensity: &(dyn Fn(Vec3) -> f64 + Sync)) -> CircleTable {
        let nn = layout.n_normal;
        let row = layout.n_psi + 1;
        let mut values = vec![0.0; layout.len()];
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
        let circles_per_chunk = (nn * nn).div_ceil(threads);
        std::thread::scope(|scope| {
            for (chunk_index, chunk) in values.chunks_mut(circles_per_chunk * row).enumerate() {
                scope.spawn(move || {
                    for (k, out) in chunk.chunks_mut(row).enumerate() {
                        let circle = chunk_index * circles_per_chunk + k;
                        let (iu, iv) = (circle / nn, circle % nn);
                        let coord = |i: usize| -1.0 + 2.0 * i as f64 / (nn - 1) as f64;
                        let n = normal_at(coord(iu), coord(iv));
                        let (e1, e2) = circle_basis(n);
                        let dpsi = TAU / layout.n_psi as f64;
                        let mut running = 0.0;
                        out[0] = 0.0;
                        for j in 0..layout.n_psi {
                            let cell: f64 = (0..4)
                                .map(|q| {
                                    let psi = (j as f64 + GL4_X[q]) * dpsi;
                                    let (s, c) = psi.sin_cos();
                                    GL4_W[q] * intensity([0, 1, 2].map(|m| c * e1[m] + s * e2[m]))
                                })
                                .sum();
                            running += cell * dpsi;
                            out[j + 1] = running;
                        }
                    }
                });
            }
        });
        CircleTable { layout, values }
    }

    /// `D_n(ψ)` for a unit normal with `n.z ≥ 0` and any real `ψ`, trilinear (the shader's lookup).
    pub fn lookup(&self, n: Vec3, psi: f64) -> f64 {
        let CircleLayout { n_normal: nn, n_psi } = self.layout;
        let (u, v) = octahedral(n);
        let cell = |x: f64| {
            let f = ((x + 1.0) * 0.5 * (nn - 1) as f64).clamp(0.0, (nn - 1) as f64);
            let i = (f.floor() as usize).min(nn - 2);
            (i, f - i as f64)
        };
        let ((iu, wu), (iv, wv)) = (cell(u), cell(v));
        let turns = (psi / TAU).floor();
        let p = (psi - turns * TAU) / TAU * n_psi as f64;
        let j = (p.floor().max(0.0) as usize).min(n_psi - 1);
        let wp = p - j as f64;
        let at = |a: usize, b: usize| {
            let base = (a * nn + b) * (n_psi + 1);
            let row = &self.values[base..base + n_psi + 1];
            row[j] * (1.0 - wp) + row[j + 1] * wp + turns * row[n_psi]
        };
        let lo = at(iu, iv) * (1.0 - wv) + at(iu, iv + 1) * wv;
        let hi = at(iu + 1, iv) * (1.0 - wv) + at(iu + 1, iv + 1) * wv;
        lo * (1.0 - wu) + hi * wu
    }

    /// `∫ I dθ` over `θ ∈ [θ0, θ1]` along a ray with unit direction `v` and unit `ĥ` (from the
    /// foot of the perpendicular towards the light), both in the light's frame, where the
    /// light's direction of travel is `ω(θ) = sin θ v - cos θ ĥ`.
    pub fn arc_integral(&self, v: Vec3, h_hat: Vec3, theta0: f64, theta1: f64) -> f64 {
        let (n, sign) = arc_normal(v, h_hat);
        let psi0 = arc_psi(n, v, h_hat, theta0);
        sign * (self.lookup(n, psi0 + sign * (theta1 - theta0)) - self.lookup(n, psi0))
    }
}

/// The table's normal of the circle that `ω(θ) = sin θ v - cos θ ĥ` runs on, and the sense
/// (+1 when ψ increases with θ). `ω` turns about `v × ĥ`; the table holds `z ≥ 0`.
pub fn arc_normal(v: Vec3, h_hat: Vec3) -> (Vec3, f64) {
    let n = cross(v, h_hat);
    if n[2] >= 0.0 {
        (n, 1.0)
    } else {
        (n.map(|c| -c), -1.0)
    }
}

/// ψ of `ω(θ)` on the circle of normal `n`.
pub fn arc_psi(n: Vec3, v: Vec3, h_hat: Vec3, theta: f64) -> f64 {
    let (e1, e2) = circle_basis(n);
    let (s, c) = theta.sin_cos();
    let w = [0, 1, 2].map(|m| s * v[m] - c * h_hat[m]);
    dot(w, e2).atan2(dot(w, e1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec3::normalize;

    #[test]
    fn basis_is_right_handed_and_octahedral_map_inverts() {
        for &(u, v) in &[(0.0, 0.0), (0.3, -0.7), (1.0, 1.0), (-1.0, 0.2), (0.99, -0.99)] {
            let n = normal_at(u, v);
            let (e1, e2) = circle_basis(n);
            let c = cross(e1, e2);
            assert!((0..3).all(|k| (c[k] - n[k]).abs() < 1e-12));
            assert!(dot(e1, n).abs() < 1e-12 && dot(e2, n).abs() < 1e-12);
            let (u2, v2) = octahedral(n);
            assert!((u - u2).abs() < 1e-12 && (v - v2).abs() < 1e-12);
        }
    }

    /// A smooth, direction-dependent I: the table's arc integrals against direct quadrature.
    #[test]
    fn arc_integrals_match_direct_quadrature() {
        let intensity = |w: Vec3| 2.0 + w[0] + 3.0 * w[2] * w[2] - w[1] * w[2];
        let t = CircleTable::bake(CircleLayout { n_normal: 65, n_psi: 512 }, &intensity);
        let mut worst: f64 = 0.0;
        for k in 0..40 {
            let f = k as f64;
            let v = normalize([(f * 1.3).sin(), (f * 0.7).cos(), (f * 2.1).sin() + 0.1]);
            let h_hat = normalize(cross(v, normalize([(f * 0.9).cos(), 0.5, (f * 1.7).sin()])));
            let (a, b) = (-1.5 + 0.03 * f, 1.2 - 0.01 * f);
            let direct = crate::quad::integrate(
                |th: f64| intensity([0, 1, 2].map(|m| th.sin() * v[m] - th.cos() * h_hat[m])),
                &[a, b],
                1e-12,
                0.0,
                10000,
            )
            .value;
            let got = t.arc_integral(v, h_hat, a, b);
            worst = worst.max((got - direct).abs() / direct.abs());
        }
        assert!(worst < 1e-3, "worst relative error {worst:.3e}");
    }

    #[test]
    fn constant_intensity_integrates_to_the_arc_length() {
        let t = CircleTable::bake(CircleLayout { n_normal: 9, n_psi: 32 }, &|_| 3.0);
        let v = normalize([0.2, -0.5, 0.7]);
        let h_hat = normalize(cross(v, [0.1, 0.9, 0.3]));
        for (a, b) in [(-1.5, 1.5), (-0.2, 0.1), (0.4, 1.57)] {
            assert!((t.arc_integral(v, h_hat, a, b) - 3.0 * (b - a)).abs() < 1e-12);
            assert!((t.arc_integral(h_hat, v, a, b) - 3.0 * (b - a)).abs() < 1e-12, "the other sense");
        }
    }
}
