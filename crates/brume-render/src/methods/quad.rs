//! `quad:N`, the smart brute force: N-point Gauss–Legendre in the angle θ seen from the light
//! (equi-angular sampling), for point and profile lights (`shaders/method_quad.glsl`).

use super::{glsl_float_array, number_arg, AirlightMethod, Method, MethodInputs};
use crate::scene::LightKind;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quad {
    pub n: usize,
}

pub fn parse(arg: Option<&str>) -> Result<Method, String> {
    Ok(Method::new(Quad { n: number_arg("quad", arg, 1, 128)? }))
}

impl AirlightMethod for Quad {
    fn name(&self) -> String {
        format!("quad:{}", self.n)
    }

    fn shader(&self, _kind: LightKind) -> Option<&'static str> {
        Some("method_quad.glsl")
    }

    fn describe(&self, kind: LightKind) -> String {
        match kind {
            LightKind::Point => format!("{}-point Gauss–Legendre in θ (no table)", self.n),
            LightKind::Profile => format!("{}-point Gauss–Legendre in θ, the profile sampled at each node", self.n),
        }
    }

    fn defines(&self, _inputs: &MethodInputs) -> Vec<(String, String)> {
        let (x, w) = brume_tables::paper::gauss_legendre(self.n);
        vec![("QUAD_N".into(), self.n.to_string()), ("QUAD_X".into(), glsl_float_array(&x)), ("QUAD_W".into(), glsl_float_array(&w))]
    }
}
