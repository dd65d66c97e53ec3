//! The reference integrator: the distance form of the single-scattering equation,
//!
//!   A = σs ∫_0^d e^{-σt (u + r(u))} I p(α(u)) / r(u)² du,   cos α = (tp - u)/r,
//!
//! integrated by adaptive Gauss–Kronrod in f64, split at `u = tp` and at `tp ± h·10^k` so that
//! the peak of width `h` is found at any scale. It shares nothing with the tables. The exponent
//! is taken relative to its smallest value `σt r0` (at `u = 0`; `u + r` never decreases along
//! the ray), so that dense fog loses no digits before the final scaling.

use crate::geometry::RayLight;
use crate::phase::Phase;
use crate::quad;

/// Relative tolerance asked of the quadrature.
pub const REL_TOL: f64 = 1e-11;

#[derive(Clone, Copy, Debug)]
pub struct Airlight {
    pub value: f64,
    /// Estimated absolute error.
    pub error: f64,
}

/// Airlight of an isotropic point light of intensity `intensity` (cd) along one ray.
pub fn point_airlight(geo: &RayLight, sigma_t: f64, sigma_s: f64, intensity: f64, phase: &Phase) -> Airlight {
    if intensity == 0.0 {
        return Airlight { value: 0.0, error: 0.0 };
    }
    let unit = airlight(geo, sigma_t, sigma_s, &|_| 1.0, &[], phase);
    Airlight { value: unit.value * intensity, error: unit.error * intensity }
}

/// Airlight along one ray of a light whose intensity (cd) towards the point `u` metres along
/// the ray is `intensity_at(u)` (a light with a luminous intensity distribution; the caller
/// maps `u` to the direction from the light). `kinks` are the `u` where `intensity_at` is not
/// smooth (a profile's web lines, its edge): without them as break points, a light that shines
/// on only a sliver of the ray can fall between every node of the first rule and be missed.
pub fn airlight(geo: &RayLight, sigma_t: f64, sigma_s: f64, intensity_at: &dyn Fn(f64) -> f64, kinks: &[f64], phase: &Phase) -> Airlight {
    if sigma_s == 0.0 || geo.d <= 0.0 {
        return Airlight { value: 0.0, error: 0.0 };
    }
    let RayLight { tp, h, r0, d, .. } = *geo;
    let f = |u: f64| {
        let x = u - tp;
        let r = x.hypot(h);
        if r == 0.0 {
            return 0.0; // the ray passes through the light: an integrable point, measure zero
        }
        let cos_alpha = -x / r;
        (-sigma_t * ((u + r) - r0)).exp() * phase.eval(cos_alpha) / (r * r) * intensity_at(u)
    };
    // Break points: 0, tp ± h·10^k inside the segment, and d when it is finite; and a
    // log-graded start from 0 on the integrand's other scales, the decay length 1/σt and the
    // distance to the light. Without them a first rule over [0, d] can place every node where
    // the integrand has already decayed and report convergence on a wrong value (a light 226 m
    // behind the eye in dense fog, d = 28 km: 5 % off).
    let scale = h.max(1e-300);
    let mut breaks = vec![0.0, tp];
    for k in -2..=8 {
        let s = scale * 10f64.powi(k);
        breaks.push(tp - s);
        breaks.push(tp + s);
    }
    let decay = if sigma_t > 0.0 { 1.0 / sigma_t } else { f64::INFINITY };
    for length in [decay, r0.max(h)] {
        if length.is_finite() && length > 0.0 {
            for k in -3..=3 {
                breaks.push(length * 10f64.powi(k));
            }
        }
    }
    breaks.extend_from_slice(kinks);
    let end = if d.is_finite() { d } else { f64::INFINITY };
    let mut breaks: Vec<f64> = breaks.into_iter().filter(|&u| u >= 0.0 && u < end).collect();
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let mut total = if d.is_finite() {
        breaks.push(d);
        quad::integrate(f, &breaks, REL_TOL, 0.0, 20000)
    } else {
        let last = *breaks.last().expect("0 is always a break");
        let finite = quad::integrate(f, &breaks, REL_TOL, 0.0, 20000);
        let tail_scale = (last - tp).abs().max(h).max(1e-9);
        let tail = quad::integrate_to_infinity(f, last, tail_scale, REL_TOL, 0.0, 20000);
        quad::Estimate { value: finite.value + tail.value, error: finite.error + tail.error, evaluations: 0 }
    };
    let factor = sigma_s * (-sigma_t * r0).exp();
    total.value *= factor;
    total.error *= factor;
    Airlight { value: total.value, error: total.error }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn clear_air_matches_the_closed_form() {
        // σt → 0, isotropic: A = σs I/(4π h) (θ1 - θ0).
        let geo = RayLight::new([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 40.0, [3.0, 1.0, 12.0]);
        let (sigma, intensity) = (1e-9, 500.0);
        let got = point_airlight(&geo, sigma, sigma, intensity, &Phase::Isotropic).value;
        let theta0 = (-geo.tp / geo.h).atan();
        let theta1 = ((geo.d - geo.tp) / geo.h).atan();
        let want = sigma * intensity / (4.0 * PI * geo.h) * (theta1 - theta0);
        assert!(((got - want) / want).abs() < 1e-7, "got {got}, want {want}");
    }
}
