//! Phase functions of the scattering angle `α` (0 = forward), `∫ p dω = 1` over the sphere.

use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    Isotropic,
    /// Henyey–Greenstein with asymmetry `g` in (-1, 1).
    HenyeyGreenstein {
        g: f64,
    },
    Rayleigh,
    /// Nishita's hazy Mie approximation.
    NishitaHazy,
    /// Nishita's murky Mie approximation.
    NishitaMurky,
}

impl Phase {
    /// `p` as a function of `cos α`.
    pub fn eval(&self, cos_alpha: f64) -> f64 {
        let c = cos_alpha.clamp(-1.0, 1.0);
        match *self {
            Phase::Isotropic => 1.0 / (4.0 * PI),
            Phase::HenyeyGreenstein { g } => {
                let denom = 1.0 + g * g - 2.0 * g * c;
                (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
            }
            Phase::Rayleigh => 3.0 / (16.0 * PI) * (1.0 + c * c),
            Phase::NishitaHazy => (1.0 + 9.0 * ((1.0 + c) / 2.0).powi(8)) / (8.0 * PI),
            Phase::NishitaMurky => (1.0 + 50.0 * ((1.0 + c) / 2.0).powi(32)) / (332.0 * PI / 33.0),
        }
    }

    /// The phase function named `model` (scene and probe spelling), with `g` for `"hg"` (other
    /// models ignore it). The error says what would be accepted.
    pub fn from_model(model: &str, g: Option<f64>) -> Result<Phase, String> {
        Ok(match model {
            "isotropic" => Phase::Isotropic,
            "hg" => {
                let g = g.ok_or(format!("model \"hg\" needs g, the asymmetry, from -{HG_G_MAX} to {HG_G_MAX}"))?;
                if !(g.abs() <= HG_G_MAX) {
                    return Err(format!(
                        "g = {g} is out of range; brume takes HG asymmetries from -{HG_G_MAX} to {HG_G_MAX} (beyond, the tail \
                         table misses 1e-3 or takes minutes to bake: README, \"Limits\")"
                    ));
                }
                Phase::HenyeyGreenstein { g }
            }
            "rayleigh" => Phase::Rayleigh,
            "nishita-hazy" => Phase::NishitaHazy,
            "nishita-murky" => Phase::NishitaMurky,
            other => return Err(format!("model {other:?} is unknown; use isotropic, hg, rayleigh, nishita-hazy or nishita-murky")),
        })
    }

    /// The scene-file name of the model.
    pub fn model_name(&self) -> &'static str {
        match self {
            Phase::Isotropic => "isotropic",
            Phase::HenyeyGreenstein { .. } => "hg",
            Phase::Rayleigh => "rayleigh",
            Phase::NishitaHazy => "nishita-hazy",
            Phase::NishitaMurky => "nishita-murky",
        }
    }

    /// The value of the shader macro `PHASE_MODEL` (see `shaders/phase.glsl`).
    pub fn shader_id(&self) -> u32 {
        match self {
            Phase::Isotropic => 0,
            Phase::HenyeyGreenstein { .. } => 1,
            Phase::Rayleigh => 2,
            Phase::NishitaHazy => 3,
            Phase::NishitaMurky => 4,
        }
    }

    /// The scale on which `q(T) = 2 p(α(T)) / (1 + T²)` changes near `T = 0` (`crate::tail`'s
    /// short-segment rule; the shader macro `PHASE_SEGMENT_SCALE`): the distance from 0 to
    /// `q`'s nearest complex singularity, `±i` for `1 / (1 + T²)` and `±i (1 - g) / (1 + g)`
    /// for Henyey–Greenstein with `g > 0`; for Nishita's models, whose `((1 + cos α)/2)^n` is
    /// `(1 + T²)^-n`, the width `1/√(2n)` of that peak (0.25 hazy, 0.125 murky).
    pub fn segment_scale(&self) -> f64 {
        match *self {
            Phase::HenyeyGreenstein { g } if g > 0.0 => (1.0 - g) / (1.0 + g),
            Phase::NishitaHazy => 0.25,
            Phase::NishitaMurky => 0.125,
            _ => 1.0,
        }
    }

    /// `g` for Henyey–Greenstein, 0 otherwise (the shader macro `PHASE_G`).
    pub fn g(&self) -> f64 {
        match *self {
            Phase::HenyeyGreenstein { g } => g,
            _ => 0.0,
        }
    }
}

/// The largest |g| of Henyey–Greenstein that brume takes. Measured (lavapipe, a 32×24 sky
/// scene against the integrator): g = -0.99 is 9.5e-4 off, -0.995 is 1.02e-3 off (past the
/// 1e-3 bound); g = 0.999 takes 127 s to bake where 0.995 takes 6 s.
pub const HG_G_MAX: f64 = 0.99;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quad;

    const ALL: [Phase; 7] = [
        Phase::Isotropic,
        Phase::HenyeyGreenstein { g: 0.85 },
        Phase::HenyeyGreenstein { g: 0.99 },
        Phase::HenyeyGreenstein { g: -0.5 },
        Phase::Rayleigh,
        Phase::NishitaHazy,
        Phase::NishitaMurky,
    ];

    #[test]
    fn every_phase_function_integrates_to_one_over_the_sphere() {
        for p in ALL {
            // ∫ p dω = 2π ∫_{-1}^{1} p(μ) dμ; break points near μ = 1 catch forward peaks.
            let breaks = [-1.0, 0.0, 0.9, 0.99, 0.999, 0.9999, 1.0];
            let total = 2.0 * PI * quad::integrate(|mu| p.eval(mu), &breaks, 1e-13, 0.0, 4000).value;
            assert!((total - 1.0).abs() < 1e-9, "{p:?}: {total}");
        }
    }

    #[test]
    fn forward_and_backward_asymmetry_is_as_expected() {
        for p in ALL {
            let (fwd, back) = (p.eval(1.0), p.eval(-1.0));
            match p {
                Phase::Isotropic | Phase::Rayleigh => assert!((fwd - back).abs() < 1e-15, "{p:?} is symmetric"),
                Phase::HenyeyGreenstein { g } if g < 0.0 => assert!(back > fwd, "{p:?} scatters backwards"),
                _ => assert!(fwd > 5.0 * back, "{p:?} scatters forwards: {fwd} vs {back}"),
            }
        }
        assert!(Phase::Rayleigh.eval(0.0) < Phase::Rayleigh.eval(1.0), "Rayleigh is weakest at 90°");
    }
}
