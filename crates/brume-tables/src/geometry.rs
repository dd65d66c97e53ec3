//! One ray and one light: the quantities of `docs/airlight-math.md`.
//!
//! `tp = Δ·v` (along the ray to the foot of the perpendicular), `h` (light to the ray's line),
//! `r0 = |Δ|`, `r1` (light to the end point). In the angular variable the tail table uses
//! `T(θ) = tan(π/4 + θ/2) = tan(α/2)`; at the two ends
//! `T0 = (r0 - tp)/h` and `T1 = (r1 + d - tp)/h`, each written so that nothing cancels.

use crate::vec3::{cross, dot, norm, sub};

#[derive(Clone, Copy, Debug)]
pub struct RayLight {
    pub tp: f64,
    pub h: f64,
    pub r0: f64,
    /// `+∞` when `d` is.
    pub r1: f64,
    pub d: f64,
}

impl RayLight {
    /// `direction` need not be unit length; `d` may be `f64::INFINITY`.
    pub fn new(origin: [f64; 3], direction: [f64; 3], d: f64, light: [f64; 3]) -> RayLight {
        let n = norm(direction);
        let v = [direction[0] / n, direction[1] / n, direction[2] / n];
        let delta = sub(light, origin);
        let tp = dot(delta, v);
        let h = norm(cross(delta, v));
        let r0 = norm(delta);
        let r1 = if d.is_finite() { (tp - d).hypot(h) } else { f64::INFINITY };
        RayLight { tp, h, r0, r1, d }
    }

    /// `T` at the eye: `(r0 - tp)/h`, or `h/(r0 + tp)` when `tp > 0` (same value, no cancellation).
    pub fn t0(&self) -> f64 {
        if self.tp > 0.0 {
            self.h / (self.r0 + self.tp)
        } else {
            (self.r0 - self.tp) / self.h
        }
    }

    /// `T` at the end point; `+∞` for `d = ∞`.
    pub fn t1(&self) -> f64 {
        if !self.d.is_finite() {
            return f64::INFINITY;
        }
        let s = self.d - self.tp;
        if s >= 0.0 {
            (self.r1 + s) / self.h
        } else {
            self.h / (self.r1 - s)
        }
    }
}
