//! An upper bound on the airlight one light can add to any ray of a screen tile: what light
//! culling (issue 13) may drop a light on. In f64, conservative by construction:
//!
//!   A = σs ∫_0^d e^{-σt (t + r)} I p(α) / r² dt
//!     ≤ σs · p_max · I_max · e^{-σt R0} · ∫_0^d dt / r²,
//!
//! since t + r ≥ R0 = |light − eye| along every ray (the triangle inequality), p ≤ p_max (every
//! phase function here is monotone in cos α, so its largest value is at α = 0 or π) and I ≤ I_max.
//! For a ray at angle γ from the direction to the light, ∫_0^∞ dt / r² = (π − γ) / (R0 sin γ),
//! which decreases with γ; over the tile's rays γ ≥ γ_min = max(φ − β, 0), φ being the angle of
//! the light from the cone's axis and β its half-angle. When the tile's depth D is below R0,
//! also r ≥ R0 − D and ∫_0^D dt / r² ≤ D / (R0 − D)², which bounds a light inside the cone
//! but beyond the tile's surfaces.

use crate::phase::Phase;
use crate::vec3::{angle, norm, sub, Vec3};
use std::f64::consts::PI;

/// The rays of a screen tile: from `eye`, within `half_angle` (radians) of the unit `axis`,
/// at most `max_distance` metres long (+∞ when the tile sees sky).
#[derive(Clone, Copy, Debug)]
pub struct TileCone {
    pub eye: Vec3,
    pub axis: Vec3,
    pub half_angle: f64,
    pub max_distance: f64,
}

/// The largest value of a phase function (at α = 0 or π: each is monotone in cos α).
pub fn phase_max(phase: &Phase) -> f64 {
    phase.eval(1.0).max(phase.eval(-1.0))
}

/// The smallest value of a phase function: at α = 0 or π for those monotone in cos α
/// (isotropic, Henyey–Greenstein, Nishita's), at α = π/2 for Rayleigh's 1 + cos²α.
pub fn phase_min(phase: &Phase) -> f64 {
    phase.eval(1.0).min(phase.eval(-1.0)).min(phase.eval(0.0))
}

/// Pieces of the Riemann sum in [`airlight_lower_bound`].
const LOWER_BOUND_PIECES: usize = 24;

/// Σ (t1 − t0) · `least(t0, t1)` over `LOWER_BOUND_PIECES` pieces of [0, length], graded
/// towards the eye (t_k = length · (k/N)²), with `least` a lower bound on the integrand over its
/// piece. Past R0 + 50/σt (where e^{-σt t} is below e^{-50}) nothing is counted: a smaller sum
/// is still a lower bound.
fn lower_sum(r0: f64, length: f64, sigma_t: f64, least: impl Fn(f64, f64) -> f64) -> f64 {
    let length = length.min(r0 + 50.0 / sigma_t.max(1e-300));
    let n = LOWER_BOUND_PIECES as f64;
    let mut sum = 0.0;
    let mut t0 = 0.0;
    for k in 1..=LOWER_BOUND_PIECES {
        let t1 = length * (k as f64 / n).powi(2);
        sum += (t1 - t0) * least(t0, t1);
        t0 = t1;
    }
    sum
}

/// A lower bound on the airlight (cd/m²) that a point light of `intensity` candela at distance
/// `r0` from the eye adds to every ray from the eye at least `length` metres long, whatever its
/// direction: along any ray r ≤ r0 + t and t + r ≤ r0 + 2t (the triangle inequality), and
/// p ≥ p_min, so
///
///   A ≥ σs · p_min · I ∫_0^L e^{-σt (r0 + 2t)} / (r0 + t)² dt,
///
/// whose integrand decreases with t: on each piece it is at least its value at the piece's far
/// end (pieces graded towards the eye, where it changes fastest). It is the airlight of a ray
/// pointing straight away from the light, where the light is scattered back at α = π.
pub fn airlight_lower_bound(r0: f64, length: f64, intensity: f64, sigma_t: f64, sigma_s: f64, phase: &Phase) -> f64 {
    if !(length > 0.0) || sigma_s == 0.0 || intensity == 0.0 {
        return 0.0;
    }
    let sum = lower_sum(r0, length, sigma_t, |_, t1| {
        let r = r0 + t1;
        (-sigma_t * (r0 + 2.0 * t1)).exp() / (r * r)
    });
    sigma_s * phase_min(phase) * intensity * sum * (1.0 - 1e-9)
}

/// A lower bound on the airlight (cd/m²) that a point light of `intensity` candela adds to
/// every ray of a tile at least `length` metres long, from where the tile sees it: `r0` from
/// the eye, every ray at an angle from γ_min to γ_max (radians) from the direction to it. On a
/// ray at angle γ (c = cos γ), r(t)² = (t − R0 c)² + R0² (1 − c²) falls with c and is convex in
/// t, so on a piece [t0, t1] r ≤ R_hi, the larger of r(t0) and r(t1) at γ_max; and
/// cos α = (R0 c − t) / r(t) falls with t (its t-derivative is −R0² (1 − c²) / r³) and, in c,
/// rises then falls (its c-derivative has the sign of R0 − t c), so over the piece and the
/// tile's rays it is least at t1 and γ_min or γ_max. A phase function that grows with cos α
/// (isotropic, Henyey–Greenstein with g ≥ 0, Nishita's) is at least its value there; the others
/// are at least `phase_min`. Each piece adds Δt e^{-σt (t1 + R_hi)} p / R_hi².
pub fn tile_airlight_lower_bound(
    r0: f64,
    gamma_min: f64,
    gamma_max: f64,
    length: f64,
    intensity: f64,
    sigma_t: f64,
    sigma_s: f64,
    phase: &Phase,
) -> f64 {
    if !(length > 0.0) || sigma_s == 0.0 || intensity == 0.0 {
        return 0.0;
    }
    let grows = match *phase {
        Phase::Isotropic | Phase::NishitaHazy | Phase::NishitaMurky => true,
        Phase::HenyeyGreenstein { g } => g >= 0.0,
        Phase::Rayleigh => false,
    };
    let (c_lo, c_hi) = (gamma_max.min(PI).cos(), gamma_min.max(0.0).cos());
    let r = |t: f64, c: f64| ((t - r0 * c).powi(2) + r0 * r0 * (1.0 - c * c).max(0.0)).sqrt();
    let cos_alpha = |t: f64, c: f64| {
        let d = r(t, c);
        if d > 0.0 {
            ((r0 * c - t) / d).clamp(-1.0, 1.0)
        } else {
            -1.0
        }
    };
    let sum = lower_sum(r0, length, sigma_t, |t0, t1| {
        let r_hi = r(t0, c_lo).max(r(t1, c_lo));
        let p = if grows { phase.eval(cos_alpha(t1, c_lo).min(cos_alpha(t1, c_hi))) } else { phase_min(phase) };
        (-sigma_t * (t1 + r_hi)).exp() * p / (r_hi * r_hi)
    });
    sigma_s * intensity * sum * (1.0 - 1e-9)
}

/// Where a light is seen from a tile: its distance from the eye and the smallest angle between
/// it and any ray of the tile.
#[derive(Clone, Copy, Debug)]
pub struct LightFromTile {
    pub r0: f64,
    pub gamma: f64,
}

impl LightFromTile {
    pub fn new(tile: &TileCone, light: Vec3) -> LightFromTile {
        let to_light = sub(light, tile.eye);
        let phi = angle(to_light, tile.axis);
        // A hair of slack for the rounding of φ: the bound must never be below the truth.
        LightFromTile { r0: norm(to_light), gamma: (phi - tile.half_angle - 1e-12).max(0.0) }
    }

    /// An upper bound on `∫_0^d dt / r²` over the tile's rays and every d up to `max_distance`;
    /// +∞ when a ray can pass through the light.
    pub fn inverse_square_bound(&self, max_distance: f64) -> f64 {
        let LightFromTile { r0, gamma } = *self;
        let whole_ray = if gamma > 0.0 { (PI - gamma) / (r0 * gamma.sin()) } else { f64::INFINITY };
        let segment = if max_distance < r0 {
            let nearest_on_ray = if gamma >= PI / 2.0 { r0 } else { r0 * gamma.sin() };
            let r_min = nearest_on_ray.max(r0 - max_distance);
            max_distance / (r_min * r_min)
        } else {
            f64::INFINITY
        };
        whole_ray.min(segment)
    }

    /// A lower bound on the distance from the light to any point of the tile's rays at
    /// distances `near` to `far` from the eye. For a ray at angle γ from the light,
    /// r²(t) = (t − R0 cos γ)² + (R0 sin γ)², which grows with γ at every t ≥ 0: its least value
    /// over t ∈ [near, far] at γ_min is the bound (less 1e-9 for rounding; 1e-6 of slack on
    /// `near` and `far`, for the shader's f32 distances).
    pub fn nearest_distance(&self, near: f64, far: f64) -> f64 {
        let LightFromTile { r0, gamma } = *self;
        let along = r0 * gamma.cos();
        let t = along.clamp(near * (1.0 - 1e-6), far * (1.0 + 1e-6));
        let across = r0 * gamma.sin();
        let r = ((t - along).powi(2) + across * across).sqrt();
        if r.is_finite() {
            r * (1.0 - 1e-9)
        } else {
            f64::INFINITY
        }
    }

    /// An upper bound on the light one light of at most `max_intensity` candela brings to a
    /// surface point on the tile's rays at `near` to `far` metres, as the eye sees it before the
    /// surface's reflectance: I cos β / r² · e^{-σt (r + t)} ≤ I_max e^{-σt R0} / r_min²
    /// (t + r ≥ R0, cos β ≤ 1; r_min from [`LightFromTile::nearest_distance`]); +∞ when a
    /// point of those rays may be at the light.
    pub fn surface_bound(&self, max_intensity: f64, sigma_t: f64, near: f64, far: f64) -> f64 {
        if max_intensity == 0.0 {
            return 0.0;
        }
        let r_min = self.nearest_distance(near, far);
        if !(r_min > 0.0) {
            return f64::INFINITY;
        }
        max_intensity * (-sigma_t * self.r0).exp() / (r_min * r_min) * (1.0 + 1e-9)
    }

    /// What multiplies the inverse-square bound: σs · p_max · I_max · e^{-σt R0}, with the
    /// slack that covers the rounding of these few operations.
    pub fn medium_factor(&self, max_intensity: f64, sigma_t: f64, sigma_s: f64, phase: &Phase) -> f64 {
        sigma_s * phase_max(phase) * max_intensity * (-sigma_t * self.r0).exp() * (1.0 + 1e-9)
    }
}

/// The rays through a rectangular grid of points (the pixel centres of a screen tile) on the
/// image plane at distance 1 along `forward`: the points `forward + x·right + y·up` for
/// x = x0 + i·dx (i < nx) and y = y0 + j·dy (j < ny), with `right`, `up`, `forward` orthonormal.
#[derive(Clone, Copy, Debug)]
pub struct RayGrid {
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    pub x0: f64,
    pub dx: f64,
    pub nx: u32,
    pub y0: f64,
    pub dy: f64,
    pub ny: u32,
}

/// The shader's rays and lights are f32: an angle below this (radians) is taken as 0.
pub const GRID_ANGLE_SLACK: f64 = 1e-6;

impl RayGrid {
    /// A lower bound on the angle between the direction from the eye to a light (`to_light`)
    /// and every ray of the grid; 0 when the light is not in front of the image plane.
    ///
    /// With p = to_light / (its forward part) and c a grid point (both at distance 1), u = c − p
    /// lies in the plane, so |c × p| = |u × p| ≥ |u| (p's part across u is at least its forward
    /// part, 1), and sin γ = |c × p| / (|c| |p|) ≥ δ / (|c|_max |p|), δ the distance from p to the
    /// nearest grid point (rounding each axis, the grid being rectangular) and |c|_max that of a
    /// corner. `GRID_ANGLE_SLACK` less, for the shader's f32.
    pub fn angle_lower_bound(&self, to_light: Vec3) -> f64 {
        let z = crate::vec3::dot(to_light, self.forward);
        if !(z > 0.0) {
            return 0.0;
        }
        let (px, py) = (crate::vec3::dot(to_light, self.right) / z, crate::vec3::dot(to_light, self.up) / z);
        let nearest = |p: f64, p0: f64, d: f64, n: u32| p0 + d * ((p - p0) / d).round().clamp(0.0, (n - 1) as f64);
        let (cx, cy) = (nearest(px, self.x0, self.dx, self.nx), nearest(py, self.y0, self.dy, self.ny));
        let delta = ((cx - px).powi(2) + (cy - py).powi(2)).sqrt();
        let corner = |x: f64, y: f64| (x * x + y * y + 1.0).sqrt();
        let (x1, y1) = (self.x0 + self.dx * (self.nx - 1) as f64, self.y0 + self.dy * (self.ny - 1) as f64);
        let c_max = corner(self.x0, self.y0).max(corner(x1, self.y0)).max(corner(self.x0, y1)).max(corner(x1, y1));
        let p_norm = (px * px + py * py + 1.0).sqrt();
        let sin = (delta / (c_max * p_norm) * (1.0 - 1e-12)).min(1.0);
        (sin.asin() - GRID_ANGLE_SLACK).max(0.0)
    }
}

impl LightFromTile {
    /// The same light with its angle from the tile's rays raised to `gamma` where that is
    /// larger (from [`RayGrid::angle_lower_bound`]: the shader evaluates only the pixel
    /// centres' rays, so a light seen inside the tile's cone but between them is bounded).
    pub fn at_least(self, gamma: f64) -> LightFromTile {
        LightFromTile { gamma: self.gamma.max(gamma), ..self }
    }
}

/// An upper bound on `∫_0^d dt / r²` over every ray of `tile` and every d up to its depth, for
/// a light at `light`; +∞ when a ray of the tile can pass through the light.
pub fn inverse_square_bound(tile: &TileCone, light: Vec3) -> f64 {
    LightFromTile::new(tile, light).inverse_square_bound(tile.max_distance)
}

/// An upper bound on the airlight (cd/m²) that a light of at most `max_intensity` candela at
/// `light` adds to any ray of `tile`, in a medium of extinction `sigma_t` and scattering
/// `sigma_s` (per metre) with phase function `phase`; +∞ when it cannot be bounded.
pub fn airlight_bound(tile: &TileCone, light: Vec3, max_intensity: f64, sigma_t: f64, sigma_s: f64, phase: &Phase) -> f64 {
    if sigma_s == 0.0 || max_intensity == 0.0 {
        return 0.0;
    }
    let seen = LightFromTile::new(tile, light);
    let integral = seen.inverse_square_bound(tile.max_distance);
    if integral == f64::INFINITY {
        return f64::INFINITY;
    }
    seen.medium_factor(max_intensity, sigma_t, sigma_s, phase) * integral
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::RayLight;
    use crate::reference::point_airlight;
    use crate::vec3::{add, cross, normalize, scale};

    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
        fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
            (lo.ln() + (hi.ln() - lo.ln()) * self.next()).exp()
        }
        fn unit(&mut self) -> Vec3 {
            loop {
                let v = [self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0)];
                let n = norm(v);
                if n > 0.1 && n <= 1.0 {
                    return scale(v, 1.0 / n);
                }
            }
        }
    }

    /// What a test of an upper bound has checked: samples, finite bounds, the tightest ratio.
    struct Tally {
        checked: usize,
        finite: usize,
        tightest: f64,
    }

    impl Tally {
        fn new() -> Tally {
            Tally { checked: 0, finite: 0, tightest: f64::INFINITY }
        }
        /// One bound, before its samples.
        fn bound(&mut self, bound: f64) {
            if bound.is_finite() {
                self.finite += 1;
            }
        }
        /// One sample: `truth` must not exceed `bound` (`what` says where, when it does).
        fn sample(&mut self, truth: f64, bound: f64, what: impl Fn() -> String) {
            assert!(truth <= bound, "under-estimate: {truth:e} > bound {bound:e} ({})", what());
            if truth > 0.0 && bound.is_finite() {
                self.tightest = self.tightest.min(bound / truth);
            }
            self.checked += 1;
        }
    }

    /// A random eye (streets' heights), a random tile axis and half-angle (1e-4 to 0.4 rad).
    fn random_tile_rays(rng: &mut Rng) -> (Vec3, Vec3, f64) {
        let eye = [rng.range(-50.0, 50.0), rng.range(0.0, 5.0), rng.range(-50.0, 50.0)];
        let axis = rng.unit();
        (eye, axis, rng.log_range(1e-4, 0.4))
    }

    /// A light up to `reach` metres from the eye: anywhere, or (half the time) within
    /// `widen.0` to `widen.1` times the cone's half-angle of its axis.
    fn light_near_cone(rng: &mut Rng, eye: Vec3, axis: Vec3, half_angle: f64, widen: (f64, f64), reach: f64) -> Vec3 {
        if rng.next() < 0.5 {
            add(eye, scale(rng.unit(), rng.log_range(0.01, reach)))
        } else {
            let widened = half_angle * rng.range(widen.0, widen.1);
            let edge = in_cone(rng, axis, widened);
            add(eye, scale(edge, rng.log_range(0.01, reach)))
        }
    }

    /// A direction within `half_angle` of `axis`, uniform in solid angle.
    fn in_cone(rng: &mut Rng, axis: Vec3, half_angle: f64) -> Vec3 {
        let helper = if axis[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let u = normalize(cross(axis, helper));
        let w = cross(axis, u);
        let cos_t = 1.0 - rng.next() * (1.0 - half_angle.cos());
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let psi = rng.range(0.0, 2.0 * PI);
        add(scale(axis, cos_t), add(scale(u, sin_t * psi.cos()), scale(w, sin_t * psi.sin())))
    }

    fn phase(rng: &mut Rng) -> Phase {
        match (rng.next() * 5.0) as u32 {
            0 => Phase::Isotropic,
            1 => Phase::HenyeyGreenstein { g: rng.range(-0.95, 0.95) },
            2 => Phase::Rayleigh,
            3 => Phase::NishitaHazy,
            _ => Phase::NishitaMurky,
        }
    }

    /// The bound never under-estimates: 3000 random tiles (eye, axis, half-angle, depth, which
    /// may be sky), lights (near the cone, in it, behind the eye, far) and media, 16 rays of
    /// each tile against the integrator.
    #[test]
    fn the_bound_never_underestimates_the_integrator() {
        let mut rng = Rng(2026_12_17);
        let mut tally = Tally::new();
        for _ in 0..3000 {
            let (eye, axis, half_angle) = random_tile_rays(&mut rng);
            let max_distance = if rng.next() < 0.25 { f64::INFINITY } else { rng.log_range(0.5, 3000.0) };
            let tile = TileCone { eye, axis, half_angle, max_distance };
            // Lights: anywhere, or just outside the cone's edge.
            let light = light_near_cone(&mut rng, eye, axis, half_angle, (1.0, 1.5), 800.0);
            let sigma_t = rng.log_range(1e-4, 0.5);
            let sigma_s = sigma_t * rng.range(0.0, 1.0);
            let phase = phase(&mut rng);
            let intensity = rng.log_range(1.0, 1e6);
            let bound = airlight_bound(&tile, light, intensity, sigma_t, sigma_s, &phase);
            tally.bound(bound);
            for _ in 0..16 {
                let v = in_cone(&mut rng, axis, half_angle);
                let d = if max_distance.is_finite() { max_distance * rng.next().max(1e-9) } else { f64::INFINITY };
                let a = point_airlight(&RayLight::new(eye, v, d, light), sigma_t, sigma_s, intensity, &phase);
                tally.sample(a.value + a.error.abs(), bound, || {
                    format!("tile {tile:?}, light {light:?}, σt {sigma_t}, σs {sigma_s}, {phase:?}, d {d}")
                });
            }
        }
        let Tally { checked, finite, tightest } = tally;
        println!("{checked} rays checked; {finite} of 3000 tiles had a finite bound; tightest bound / truth {tightest:.3}");
        assert!(finite > 1000, "the bound must be finite for most tiles to be of use ({finite})");
    }

    /// Over the pixel-centre rays of a grid, the raised angle still bounds the integrator:
    /// 2000 random grids (any field of view, tile, camera turn), lights near the grid's rays
    /// (within a few pixels, some on a ray), every ray of the grid.
    #[test]
    fn the_grid_bound_never_underestimates_the_integrator_at_the_grid_rays() {
        let mut rng = Rng(2026_12_18);
        let mut tally = Tally::new();
        for _ in 0..2000 {
            let forward = rng.unit();
            let helper = if forward[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
            let right = normalize(cross(forward, helper));
            let up = cross(right, forward);
            let (nx, ny) = (1 + (rng.next() * 8.0) as u32, 1 + (rng.next() * 8.0) as u32);
            let dx = rng.log_range(1e-4, 0.02);
            let dy = dx * rng.range(0.8, 1.25);
            let (x0, y0) = (rng.range(-1.0, 1.0), rng.range(-0.6, 0.6));
            let grid = RayGrid { right, up, forward, x0, dx, nx, y0, dy, ny };
            let eye = [rng.range(-50.0, 50.0), rng.range(0.0, 5.0), rng.range(-50.0, 50.0)];
            // A light near the grid: a grid point moved by up to three pixels (or none).
            let moved = if rng.next() < 0.1 { 0.0 } else { rng.range(0.0, 3.0) };
            let (gx, gy) = (x0 + dx * rng.range(-1.0, nx as f64), y0 + dy * rng.range(-1.0, ny as f64));
            let point = [gx + moved * dx * rng.range(-1.0, 1.0), gy + moved * dy * rng.range(-1.0, 1.0)];
            let dir = normalize(add(forward, add(scale(right, point[0]), scale(up, point[1]))));
            let light = add(eye, scale(dir, rng.log_range(0.05, 3000.0)));
            let seen = LightFromTile { r0: norm(sub(light, eye)), gamma: 0.0 }.at_least(grid.angle_lower_bound(sub(light, eye)));
            let max_distance = if rng.next() < 0.5 { f64::INFINITY } else { rng.log_range(0.5, 3000.0) };
            let sigma_t = rng.log_range(1e-4, 0.5);
            let sigma_s = sigma_t * rng.range(0.0, 1.0);
            let phase = phase(&mut rng);
            let intensity = rng.log_range(1.0, 1e6);
            let bound = seen.medium_factor(intensity, sigma_t, sigma_s, &phase) * seen.inverse_square_bound(max_distance);
            tally.bound(bound);
            for i in 0..nx {
                for j in 0..ny {
                    let (x, y) = (x0 + dx * i as f64, y0 + dy * j as f64);
                    let v = normalize(add(forward, add(scale(right, x), scale(up, y))));
                    let d = if max_distance.is_finite() { max_distance * rng.next().max(1e-9) } else { f64::INFINITY };
                    let a = point_airlight(&RayLight::new(eye, v, d, light), sigma_t, sigma_s, intensity, &phase);
                    tally.sample(a.value + a.error.abs(), bound, || format!("grid {grid:?}, light {light:?}, ray ({i}, {j})"));
                }
            }
        }
        let Tally { checked, finite, tightest } = tally;
        println!("{checked} grid rays checked; {finite} of 2000 grids had a finite bound; tightest bound / truth {tightest:.3}");
        assert!(finite > 1500, "lights between the rays must get a finite bound ({finite})");
    }

    /// The surface bound never under-estimates the light a Lambertian point on a tile's ray
    /// receives from a light and sends back through the medium (any normal: cos β ≤ 1 is what
    /// it assumes): 3000 random tiles and depth ranges, 16 points each.
    #[test]
    fn the_surface_bound_never_underestimates_a_lit_point() {
        let mut rng = Rng(2026_12_21);
        let mut tally = Tally::new();
        for _ in 0..3000 {
            let (eye, axis, half_angle) = random_tile_rays(&mut rng);
            let near = if rng.next() < 0.2 { 0.0 } else { rng.log_range(0.5, 1000.0) };
            let far = if rng.next() < 0.2 { f64::INFINITY } else { near + rng.log_range(0.01, 2000.0) };
            let tile = TileCone { eye, axis, half_angle, max_distance: far };
            let light = light_near_cone(&mut rng, eye, axis, half_angle, (1.0, 1.5), 3000.0);
            let sigma_t = rng.log_range(1e-4, 0.5);
            let intensity = rng.log_range(1.0, 1e6);
            let seen = LightFromTile::new(&tile, light);
            let bound = seen.surface_bound(intensity, sigma_t, near, far);
            tally.bound(bound);
            for _ in 0..16 {
                let v = in_cone(&mut rng, axis, half_angle);
                let t = if far.is_finite() { near + (far - near) * rng.next() } else { near + rng.log_range(0.01, 5000.0) };
                let point = add(eye, scale(v, t));
                let r = norm(sub(light, point));
                // The most a point can get: its normal facing the light (cos β = 1).
                let truth = intensity / (r * r) * (-sigma_t * (r + t)).exp();
                tally.sample(truth, bound, || format!("tile {tile:?}, light {light:?}, t {t}, near {near}"));
            }
        }
        let Tally { checked, finite, tightest } = tally;
        println!("{checked} points checked; {finite} of 3000 tiles had a finite bound; tightest bound / truth {tightest:.4}");
        assert!(finite > 2000, "the bound must be finite for most tiles ({finite})");
        assert!(tightest < 1.01, "at its tightest the bound should be close to the truth ({tightest})");
    }

    #[test]
    fn the_surface_bound_is_exact_at_its_nearest_point() {
        // A light 3 m beside a thin cone's axis, 4 m along it; points 2 to 10 m out: the nearest
        // is at t = 4, 3 m away; points 5 to 10 m out: at t = 5, √10 m away.
        let tile = TileCone { eye: [0.0; 3], axis: [0.0, 0.0, -1.0], half_angle: 1e-9, max_distance: f64::INFINITY };
        let seen = LightFromTile::new(&tile, [3.0, 0.0, -4.0]);
        assert!((seen.nearest_distance(2.0, 10.0) / 3.0 - 1.0).abs() < 1e-6);
        assert!((seen.nearest_distance(5.0, 10.0) / 10f64.sqrt() - 1.0).abs() < 1e-6);
        assert!((seen.nearest_distance(0.0, 1.0) / 18f64.sqrt() - 1.0).abs() < 1e-6);
        let b = seen.surface_bound(100.0, 0.0, 2.0, 10.0);
        assert!((b / (100.0 / 9.0) - 1.0).abs() < 1e-6, "{b}");
        // Through the light: no bound; a dark light: 0.
        let through = TileCone { half_angle: 0.8, ..tile };
        assert_eq!(LightFromTile::new(&through, [3.0, 0.0, -4.0]).surface_bound(100.0, 0.03, 0.0, 10.0), f64::INFINITY);
        assert_eq!(seen.surface_bound(0.0, 0.03, 0.0, 10.0), 0.0);
    }

    /// The lower bound is never above the airlight of any ray at least that long: 3000 random
    /// lights, media and lengths, 16 rays each in any direction; at its tightest (a ray straight
    /// away from the light) it is close to the truth.
    #[test]
    fn the_lower_bound_never_overestimates_the_integrator() {
        let mut rng = Rng(2026_12_22);
        let (mut checked, mut tightest) = (0, 0.0f64);
        for _ in 0..3000 {
            let eye = [rng.range(-50.0, 50.0), rng.range(0.0, 5.0), rng.range(-50.0, 50.0)];
            let light = add(eye, scale(rng.unit(), rng.log_range(0.01, 800.0)));
            let r0 = norm(sub(light, eye));
            let length = rng.log_range(0.5, 3000.0);
            let sigma_t = rng.log_range(1e-4, 0.5);
            let sigma_s = sigma_t * rng.range(0.01, 1.0);
            let phase = phase(&mut rng);
            let intensity = rng.log_range(1.0, 1e6);
            let lower = airlight_lower_bound(r0, length, intensity, sigma_t, sigma_s, &phase);
            assert!(lower > 0.0 || (-sigma_t * r0).exp() < 1e-300, "a lit medium has a positive lower bound");
            for k in 0..16 {
                // The first ray points straight away from the light, where the bound is tightest.
                let v = if k == 0 { normalize(sub(eye, light)) } else { rng.unit() };
                let d = match k {
                    0 => length,
                    _ if rng.next() < 0.25 => f64::INFINITY,
                    _ => length * rng.range(1.0, 3.0),
                };
                let a = point_airlight(&RayLight::new(eye, v, d, light), sigma_t, sigma_s, intensity, &phase);
                let truth = a.value - a.error.abs();
                assert!(
                    lower <= truth,
                    "over-estimate: {lower:e} > {truth:e} (light {light:?}, length {length}, ray {v:?}, d {d}, {phase:?})"
                );
                if k == 0 && phase == Phase::Isotropic {
                    tightest = tightest.max(lower / truth);
                }
                checked += 1;
            }
        }
        println!("{checked} rays checked; tightest lower bound / truth {tightest:.3}");
        assert!(tightest > 0.8, "straight away from an isotropic light the bound should be near the truth ({tightest})");
    }

    /// The tile's lower bound is never above the airlight of any ray of the tile at least that
    /// long: 3000 random tiles, lights (anywhere, near the cone, in it), media and lengths, 16
    /// rays each.
    #[test]
    fn the_tile_lower_bound_never_overestimates_the_integrator() {
        let mut rng = Rng(2026_12_23);
        let (mut checked, mut above_plain) = (0, 0);
        for _ in 0..3000 {
            let (eye, axis, half_angle) = random_tile_rays(&mut rng);
            let light = light_near_cone(&mut rng, eye, axis, half_angle, (0.0, 3.0), 800.0);
            let to_light = sub(light, eye);
            let r0 = norm(to_light);
            let phi = angle(to_light, axis);
            let (gamma_min, gamma_max) = ((phi - half_angle).max(0.0), phi + half_angle);
            let length = rng.log_range(0.05, 3000.0);
            let sigma_t = rng.log_range(1e-4, 0.5);
            let sigma_s = sigma_t * rng.range(0.01, 1.0);
            let phase = phase(&mut rng);
            let intensity = rng.log_range(1.0, 1e6);
            let lower = tile_airlight_lower_bound(r0, gamma_min, gamma_max, length, intensity, sigma_t, sigma_s, &phase);
            if lower > airlight_lower_bound(r0, length, intensity, sigma_t, sigma_s, &phase) {
                above_plain += 1;
            }
            for _ in 0..16 {
                let v = in_cone(&mut rng, axis, half_angle);
                let d = if rng.next() < 0.25 { f64::INFINITY } else { length * rng.range(1.0, 3.0) };
                let a = point_airlight(&RayLight::new(eye, v, d, light), sigma_t, sigma_s, intensity, &phase);
                let truth = a.value - a.error.abs();
                assert!(
                    lower <= truth,
                    "over-estimate: {lower:e} > {truth:e} (light {light:?}, axis {axis:?}, half-angle {half_angle}, length {length}, ray {v:?}, d {d}, {phase:?})"
                );
                checked += 1;
            }
        }
        println!("{checked} rays checked; the tile's bound above the plain one for {above_plain} of 3000 tiles");
        assert!(above_plain > 1000, "the tile's bound should usually be the tighter ({above_plain})");
    }

    #[test]
    fn the_bound_is_exact_in_its_limit_and_infinite_only_through_the_light() {
        // An isotropic light beside a thin cone, no extinction, infinite rays: the bound is the
        // integral of the nearest ray itself, ∫ 1/r² = (π − γ)/(R0 sin γ), times σs p I.
        let tile = TileCone { eye: [0.0; 3], axis: [0.0, 0.0, -1.0], half_angle: 1e-9, max_distance: f64::INFINITY };
        let light = [3.0, 0.0, -4.0];
        let bound = airlight_bound(&tile, light, 100.0, 0.0, 0.01, &Phase::Isotropic);
        let a = point_airlight(&RayLight::new([0.0; 3], [0.0, 0.0, -1.0], f64::INFINITY, light), 0.0, 0.01, 100.0, &Phase::Isotropic);
        assert!((bound / a.value - 1.0).abs() < 1e-6, "bound {bound} vs {}", a.value);
        // In the cone and before the tile's surfaces: no bound.
        let through = TileCone { half_angle: 0.8, max_distance: 10.0, ..tile };
        assert_eq!(airlight_bound(&through, light, 100.0, 0.03, 0.03, &Phase::Isotropic), f64::INFINITY);
        // In the cone but beyond the surfaces: bounded by D / (R0 − D)².
        let short = TileCone { half_angle: 0.8, max_distance: 2.0, ..tile };
        let b = airlight_bound(&short, light, 100.0, 0.0, 0.01, &Phase::Isotropic);
        assert!((b / (0.01 / (4.0 * PI) * 100.0 * 2.0 / 9.0) - 1.0).abs() < 1e-6, "{b}");
        assert_eq!(airlight_bound(&short, light, 0.0, 0.03, 0.03, &Phase::Isotropic), 0.0);
    }
}
