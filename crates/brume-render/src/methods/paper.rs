//! `paper-taylor:N` and `paper-fit:N` (N = 0..8): the seed paper's polynomial in θ as written,
//! with Taylor or least-squares coefficients `c_k(a)` tabulated against `ln a`
//! (`brume_tables::paper`, `shaders/method_paper.glsl`). Point lights only: its moments of a
//! profile would carry the polynomial's error (docs/method.md).

use super::{number_arg, AirlightMethod, Method, MethodInputs, MethodResource, ResourceData};
use crate::scene::LightKind;
use crate::tables::TableSource;
use brume_tables::paper::{self, Expansion, PaperTable};
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paper {
    pub expansion: Expansion,
    pub degree: usize,
}

pub fn parse_taylor(arg: Option<&str>) -> Result<Method, String> {
    Ok(Method::new(Paper { expansion: Expansion::Taylor, degree: number_arg("paper-taylor", arg, 0, 8)? }))
}

pub fn parse_fit(arg: Option<&str>) -> Result<Method, String> {
    Ok(Method::new(Paper { expansion: Expansion::Fit, degree: number_arg("paper-fit", arg, 0, 8)? }))
}

impl AirlightMethod for Paper {
    fn name(&self) -> String {
        match self.expansion {
            Expansion::Taylor => format!("paper-taylor:{}", self.degree),
            Expansion::Fit => format!("paper-fit:{}", self.degree),
        }
    }

    fn shader(&self, kind: LightKind) -> Option<&'static str> {
        match kind {
            LightKind::Point => Some("method_paper.glsl"),
            LightKind::Profile => None,
        }
    }

    fn describe(&self, kind: LightKind) -> String {
        match kind {
            LightKind::Point => {
                format!("the seed paper's degree-{} polynomial in θ, one coefficient table per phase function", self.degree)
            }
            LightKind::Profile => "its polynomial needs moments of I that brume does not tabulate (docs/method.md)".into(),
        }
    }

    fn defines(&self, _inputs: &MethodInputs) -> Vec<(String, String)> {
        vec![
            ("PAPER_N".into(), self.degree.to_string()),
            ("PAPER_NA".into(), paper::PAPER_NA.to_string()),
            ("PAPER_LN_A_MIN".into(), format!("{:.9}", paper::PAPER_A_MIN.ln())),
            ("PAPER_LN_A_MAX".into(), format!("{:.9}", paper::PAPER_A_MAX.ln())),
        ]
    }

    fn resources(&self, inputs: &MethodInputs) -> Vec<MethodResource> {
        let mut layers = Vec::new();
        let mut sources = Vec::new();
        for &p in inputs.phases {
            let start = std::time::Instant::now();
            let t = PaperTable::bake(p, self.expansion, self.degree);
            let seconds = start.elapsed().as_secs_f64();
            let why = "coefficient tables are not cached (they bake in milliseconds)".to_string();
            sources.push((format!("{} coefficient table", p.model_name()), TableSource::Baked { seconds, why }));
            layers.push(Arc::new(t.values));
        }
        vec![MethodResource {
            name: "paper_table",
            data: ResourceData::Layers { width: self.degree as u32 + 1, height: paper::PAPER_NA as u32, texel_floats: 1, layers },
            sources,
        }]
    }
}
