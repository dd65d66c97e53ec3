//! `march:N`, the usual engine approach: N uniform midpoint steps along the ray of the distance
//! form, for point and profile lights (`shaders/method_march.glsl`).

use super::{number_arg, AirlightMethod, Method, MethodInputs};
use crate::scene::LightKind;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct March {
    pub n: usize,
}

pub fn parse(arg: Option<&str>) -> Result<Method, String> {
    Ok(Method::new(March { n: number_arg("march", arg, 1, 65536)? }))
}

impl AirlightMethod for March {
    fn name(&self) -> String {
        format!("march:{}", self.n)
    }

    fn shader(&self, _kind: LightKind) -> Option<&'static str> {
        Some("method_march.glsl")
    }

    fn describe(&self, kind: LightKind) -> String {
        match kind {
            LightKind::Point => format!("{} uniform steps along the ray (no table)", self.n),
            LightKind::Profile => format!("{} uniform steps along the ray, the profile sampled at each", self.n),
        }
    }

    fn defines(&self, _inputs: &MethodInputs) -> Vec<(String, String)> {
        vec![("MARCH_N".into(), self.n.to_string())]
    }
}
