//! `table` (the default) and `table:RES`: point lights by the exact tail `R(a, T)` of the
//! angular form, tabulated once per phase function (`brume_tables::tail`,
//! `shaders/point_table.glsl`); profile lights by the epipolar slice tables built for each
//! frame (`methods/slices`, `shaders/profile_slices.glsl`). `cells`: point lights the same,
//! profile lights by walking the profile's web cell by cell along each ray's great circle
//! (`shaders/profile_cells.glsl`): exact, slow, the baseline (docs/method.md, "Profile lights").

use super::{gauss_legendre_unit, glsl_float_array, number_arg, AirlightMethod, Method, MethodInputs, MethodResource, ResourceData};
use crate::scene::LightKind;
use crate::tables;
use brume_tables::tail::TailLayout;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table {
    /// Columns a decade of the grid (`table:RES`); `None`: each phase function's own grid.
    pub res: Option<usize>,
    /// Profile lights by the cell walk (`cells`) instead of the slice tables.
    pub walk: bool,
}

pub fn parse(arg: Option<&str>) -> Result<Method, String> {
    let res = match arg {
        None => None,
        Some(_) => Some(number_arg("table", arg, 8, 512)?),
    };
    Ok(Method::new(Table { res, walk: false }))
}

pub fn parse_cells(arg: Option<&str>) -> Result<Method, String> {
    super::no_arg("cells", arg, Method::new(Table { res: None, walk: true }))
}

impl Table {
    pub fn layout(&self, inputs: &MethodInputs) -> TailLayout {
        match self.res {
            None => TailLayout::covering(inputs.phases),
            Some(r) => TailLayout::with_density(r, (r / 8).max(2), (r / 2).max(4)),
        }
    }
}

impl AirlightMethod for Table {
    fn name(&self) -> String {
        match (self.walk, self.res) {
            (true, _) => "cells".into(),
            (false, None) => "table".into(),
            (false, Some(r)) => format!("table:{r}"),
        }
    }

    fn shader(&self, kind: LightKind) -> Option<&'static str> {
        Some(match kind {
            LightKind::Point => "point_table.glsl",
            LightKind::Profile if self.walk => "profile_cells.glsl",
            // The slice shader walks short pieces with the cell walk's functions.
            LightKind::Profile => "profile_slices.glsl",
        })
    }

    fn describe(&self, kind: LightKind) -> String {
        match kind {
            LightKind::Point => "the exact tail R(a, T) from one baked table per phase function".into(),
            LightKind::Profile if self.walk => "the web walked cell by cell along each ray's arc (no table of a profile)".into(),
            LightKind::Profile => "epipolar slice tables of each lamp, built for each frame from the eye's position".into(),
        }
    }

    fn defines(&self, inputs: &MethodInputs) -> Vec<(String, String)> {
        let mut d = tail_defines(&self.layout(inputs));
        d.extend(gauss_legendre_unit("CELL_GL", 3));
        if inputs.kinds.contains(&LightKind::Profile) {
            d.push(("CELL_MAX_PIECES".into(), cell_max_pieces(inputs.profiles).to_string()));
        }
        if !self.walk && inputs.kinds.contains(&LightKind::Profile) {
            d.extend(super::slices::defines(inputs.profiles));
            if inputs.pixel_records {
                d.push(("PIXEL_RECORDS".into(), "1".into()));
            }
        }
        d
    }

    fn resources(&self, inputs: &MethodInputs) -> Vec<MethodResource> {
        // The tail table serves point lights, and profile lights' slice tables (the exact
        // weight of the medium along a ray).
        let needed = inputs.kinds.contains(&LightKind::Point) || (!self.walk && inputs.kinds.contains(&LightKind::Profile));
        match needed {
            true => vec![tail_resource(inputs, self.layout(inputs))],
            false => Vec::new(),
        }
    }

    fn frame_tables(&self, inputs: &MethodInputs) -> Option<Box<dyn super::FrameTables>> {
        (!self.walk && inputs.kinds.contains(&LightKind::Profile)).then(|| super::slices::frame_tables(inputs))
    }

    // On lavapipe the walk's code costs every group of pixels that runs it, walked or not, so
    // the slices leave their walks to a pass over the pixels that need them (docs/method.md,
    // "The walks in a pass of their own").
    fn lists_walks(&self, inputs: &MethodInputs) -> bool {
        !self.walk && inputs.kinds.contains(&LightKind::Profile)
    }

    fn keeps_pixel_records(&self, inputs: &MethodInputs) -> bool {
        inputs.pixel_records && self.lists_walks(inputs)
    }
}

/// The cell walk's cap on pieces, for the scene's finest web: never reached by a walk that is
/// working. An arc shorter than π crosses a plane through the web's axis at most once (the
/// plane's two half-planes are two angles of the list) and a cone at most twice, and the
/// medium adds 14 breaks; the rest is slack for the second look at a piece's cell. (The cap
/// was a fixed 1024, which ended the walk silently on webs finer than about 0.25°: issue 15,
/// item 4.)
pub fn cell_max_pieces(profiles: &[crate::scene::ProfileRef]) -> usize {
    profiles.iter().map(|p| 2 * (p.profile.h.len() + p.profile.v.len()) + 64).max().unwrap_or(0).max(1024)
}

/// The tail tables of the compiled phase functions on `layout`, one after the other, as the
/// RGBA32F texels of `samplerBuffer tail_table` (point lights under `table`, `dn`), gathered:
/// each texel holds its bilinear cell's four corners (`gathered_corners`).
pub fn tail_resource(inputs: &MethodInputs, layout: TailLayout) -> MethodResource {
    let tails: Vec<_> = inputs.phases.iter().map(|&p| (p, tables::tail_table(p, layout))).collect();
    MethodResource {
        name: "tail_table",
        data: ResourceData::Texels {
            texel_floats: 4,
            values: tails.iter().flat_map(|(_, (t, _))| gathered_corners(&t.values, layout.n_t, layout.n_a)).collect(),
        },
        sources: tails.into_iter().map(|(p, (_, s))| (format!("{} tail table", p.model_name()), s)).collect(),
    }
}

/// A `width` × `height` row-major table as RGBA texels: texel (i, j) holds the values at (i, j),
/// (i + 1, j), (i, j + 1) and (i + 1, j + 1), clamped at the last column and row, so that a
/// bilinear look-up is one load instead of four (tail.glsl: lavapipe pays per load, and a GPU
/// does one 16-byte fetch). Four times the memory of the table: 3.6 MiB for the isotropic one.
pub fn gathered_corners(values: &[f32], width: usize, height: usize) -> Vec<f32> {
    let at = |i: usize, j: usize| values[j.min(height - 1) * width + i.min(width - 1)];
    let mut out = Vec::with_capacity(4 * values.len());
    for j in 0..height {
        for i in 0..width {
            out.extend([at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    out
}

/// The tail table's grid and the short-segment rule (`point_table.glsl`).
pub fn tail_defines(layout: &TailLayout) -> Vec<(String, String)> {
    // The positive nodes of the 4- and 16-point rules, ascending, and their weights (the 16-point
    // rule's as two vec4s: tail.glsl).
    let half_rule = |n: usize| {
        let (x, w) = brume_tables::paper::gauss_legendre(n);
        let mut half: Vec<(f64, f64)> = x.into_iter().zip(w).filter(|(x, _)| *x > 0.0).collect();
        half.sort_by(|a, b| a.0.total_cmp(&b.0));
        half.into_iter().unzip::<f64, f64, Vec<f64>, Vec<f64>>()
    };
    let (x4, w4) = half_rule(4);
    let (x16, w16) = half_rule(16);
    let vec4 = |v: &[f64]| format!("vec4({})", v.iter().map(|x| format!("{x:.9e}")).collect::<Vec<_>>().join(", "));
    vec![
        ("TAIL_NT".into(), layout.n_t.to_string()),
        ("TAIL_NA".into(), layout.n_a.to_string()),
        ("TAIL_LN_T_MIN".into(), format!("{:.9}", layout.ln_t_min)),
        ("TAIL_LN_T_LO".into(), format!("{:.9}", layout.ln_t_inner_lo)),
        ("TAIL_LN_T_HI".into(), format!("{:.9}", layout.ln_t_inner_hi)),
        ("TAIL_RHO_IN".into(), format!("{:.9}", layout.rho_inner)),
        ("TAIL_RHO_OUT".into(), format!("{:.9}", layout.rho_outer)),
        ("TAIL_LN_A_MIN".into(), format!("{:.9}", layout.ln_a_min)),
        ("TAIL_LN_A_MAX".into(), format!("{:.9}", layout.ln_a_max)),
        ("GL4_HALF_X".into(), glsl_float_array(&x4)),
        ("GL4_HALF_W".into(), glsl_float_array(&w4)),
        ("GL16_HALF_X_LO".into(), vec4(&x16[..4])),
        ("GL16_HALF_X_HI".into(), vec4(&x16[4..])),
        ("GL16_HALF_W_LO".into(), vec4(&w16[..4])),
        ("GL16_HALF_W_HI".into(), vec4(&w16[4..])),
        ("SHORT_SEGMENT_OF_SCALE".into(), format!("{:.9}", brume_tables::tail::SHORT_SEGMENT_OF_SCALE)),
        ("SHORT_SEGMENT_EXPONENT".into(), format!("{:.9}", brume_tables::tail::SHORT_SEGMENT_EXPONENT)),
        ("SEGMENT_TRUSTED_OF_SCALE".into(), format!("{:.9}", brume_tables::tail::SEGMENT_TRUSTED_OF_SCALE)),
        ("SEGMENT_TRUSTED_EXPONENT".into(), format!("{:.9}", brume_tables::tail::SEGMENT_TRUSTED_EXPONENT)),
    ]
}
