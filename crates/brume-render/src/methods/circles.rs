//! `dn` and `dn:K`: profile lights by the seed paper's great-circle running integrals
//! `D_n(ψ)` (`brume_tables::great_circle`, `shaders/profile_circles.glsl`), the arc cut into K
//! pieces (default 16); point lights as `table`. The tables cannot follow a headlamp's cut-off
//! between tabulated circles (docs/method.md); they stay as the seed paper's baseline.

use super::table::{tail_defines, tail_resource};
use super::{gauss_legendre_unit, number_arg, AirlightMethod, Method, MethodInputs, MethodResource, ResourceData};
use crate::profiles;
use crate::scene::LightKind;
use brume_tables::great_circle::CircleLayout;
use brume_tables::tail::TailLayout;

/// Pieces of a ray's arc for `dn`.
pub const DEFAULT_SEGMENTS: usize = 16;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circles {
    pub segments: usize,
}

pub fn parse(arg: Option<&str>) -> Result<Method, String> {
    let segments = match arg {
        None => DEFAULT_SEGMENTS,
        Some(_) => number_arg("dn", arg, 1, 256)?,
    };
    Ok(Method::new(Circles { segments }))
}

impl AirlightMethod for Circles {
    fn name(&self) -> String {
        if self.segments == DEFAULT_SEGMENTS {
            "dn".into()
        } else {
            format!("dn:{}", self.segments)
        }
    }

    fn shader(&self, kind: LightKind) -> Option<&'static str> {
        Some(match kind {
            LightKind::Point => "point_table.glsl",
            LightKind::Profile => "profile_circles.glsl",
        })
    }

    fn describe(&self, kind: LightKind) -> String {
        match kind {
            LightKind::Point => "the exact tail R(a, T) from one baked table per phase function".into(),
            LightKind::Profile => format!("the great-circle tables D_n(ψ), each arc cut into {} pieces", self.segments),
        }
    }

    fn defines(&self, inputs: &MethodInputs) -> Vec<(String, String)> {
        let mut d = tail_defines(&TailLayout::covering(inputs.phases));
        let l = CircleLayout::DEFAULT;
        d.extend([
            ("PROFILE_SEGMENTS".into(), self.segments.to_string()),
            ("DN_NN".into(), l.n_normal.to_string()),
            ("DN_NPSI".into(), l.n_psi.to_string()),
        ]);
        d.extend(gauss_legendre_unit("GL4", 4));
        d
    }

    fn resources(&self, inputs: &MethodInputs) -> Vec<MethodResource> {
        let mut out = Vec::new();
        if inputs.kinds.contains(&LightKind::Point) {
            out.push(tail_resource(inputs, TailLayout::covering(inputs.phases)));
        }
        if inputs.kinds.contains(&LightKind::Profile) {
            let (values, sources) = profiles::circle_tables(inputs.profiles, CircleLayout::DEFAULT);
            let sources = sources.into_iter().map(|(p, s)| (format!("great-circle table of {p}"), s)).collect();
            out.push(MethodResource { name: "circle_data", data: ResourceData::Texels { texel_floats: 1, values }, sources });
        }
        out
    }
}
