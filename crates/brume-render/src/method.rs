//! Airlight methods, all evaluated by the same compute pass and chosen with `--method`:
//!
//! - `table` (default): the exact tail R(a, T) tabulated, on the phase function's own grid;
//!   `table:RES` on a grid of RES columns a decade (RES/8 outside [1e-3, 1e2], RES/2 rows).
//! - `paper-taylor:N`, `paper-fit:N` (N = 0..8): the seed paper's polynomial in θ, with Taylor
//!   or least-squares coefficients (`brume_tables::paper`).
//! - `march:N`: N uniform steps along the ray (what engines do).
//! - `quad:N`: N-point Gauss–Legendre in the angle seen from the light.
//! - `dn`, `dn:K`: the seed paper's way for profile lights, great-circle tables `D_n(ψ)` with
//!   the arc cut into K pieces (default 16); point lights as `table`.
//!
//! Profile lights under `table` walk the profile's web cell by cell along each ray's great
//! circle, sampling the profile itself (see `shaders/method_cells.glsl` and docs/method.md): no
//! table of the profile follows a headlamp's 1° cut-off along every great circle.

use brume_tables::paper::{self, Expansion};
use brume_tables::tail::TailLayout;
use brume_tables::Phase;

/// Pieces of a ray's arc for `dn` (see method_circle.glsl).
pub const DEFAULT_SEGMENTS: usize = 16;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    Table { res: Option<usize> },
    Paper { expansion: Expansion, degree: usize },
    March(usize),
    Quad(usize),
    Circles { segments: usize },
}

impl Default for Method {
    fn default() -> Self {
        Method::Table { res: None }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Method::Table { res: None } => write!(f, "table"),
            Method::Table { res: Some(r) } => write!(f, "table:{r}"),
            Method::Paper { expansion: Expansion::Taylor, degree } => write!(f, "paper-taylor:{degree}"),
            Method::Paper { expansion: Expansion::Fit, degree } => write!(f, "paper-fit:{degree}"),
            Method::March(n) => write!(f, "march:{n}"),
            Method::Quad(n) => write!(f, "quad:{n}"),
            Method::Circles { segments } if *segments == DEFAULT_SEGMENTS => write!(f, "dn"),
            Method::Circles { segments } => write!(f, "dn:{segments}"),
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Method, String> {
        let (name, arg) = match s.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (s, None),
        };
        let number = |lo: usize, hi: usize| -> Result<usize, String> {
            let a = arg.ok_or_else(|| format!("method {name:?} needs a number, as in {name}:{}", lo.max(4)))?;
            let n: usize = a.parse().map_err(|_| format!("{a:?} is not a whole number (method {name})"))?;
            if n < lo || n > hi {
                return Err(format!("method {name}: {n} is out of range {lo}..={hi}"));
            }
            Ok(n)
        };
        Ok(match name {
            "table" if arg.is_none() => Method::Table { res: None },
            "table" => Method::Table { res: Some(number(8, 512)?) },
            "paper-taylor" => Method::Paper { expansion: Expansion::Taylor, degree: number(0, 8)? },
            "paper-fit" => Method::Paper { expansion: Expansion::Fit, degree: number(0, 8)? },
            "march" => Method::March(number(1, 65536)?),
            "quad" => Method::Quad(number(1, 128)?),
            "dn" if arg.is_none() => Method::Circles { segments: DEFAULT_SEGMENTS },
            "dn" => Method::Circles { segments: number(1, 256)? },
            other => {
                return Err(format!(
                    "unknown method {other:?}; use table, table:RES, paper-taylor:N, paper-fit:N, march:N, quad:N, dn or dn:K"
                ))
            }
        })
    }
}

impl Method {
    /// The shader's AIRLIGHT_METHOD.
    pub fn shader_id(&self) -> u32 {
        match self {
            Method::Table { .. } => 0,
            Method::March(_) => 1,
            Method::Quad(_) => 2,
            Method::Paper { .. } => 3,
            Method::Circles { .. } => 4,
        }
    }

    /// The tail-table grid this method needs for these phase functions, if any.
    pub fn tail_layout(&self, phases: &[Phase]) -> Option<TailLayout> {
        match *self {
            Method::Table { res: None } | Method::Circles { .. } => Some(TailLayout::covering(phases)),
            Method::Table { res: Some(r) } => Some(TailLayout::with_density(r, (r / 8).max(2), (r / 2).max(4))),
            _ => None,
        }
    }

    /// Macro definitions of the method's own parameters.
    pub fn defines(&self) -> Vec<(String, String)> {
        let mut d = vec![("AIRLIGHT_METHOD".to_string(), self.shader_id().to_string())];
        match *self {
            Method::Table { .. } => {}
            Method::Circles { segments } => d.push(("PROFILE_SEGMENTS".into(), segments.to_string())),
            Method::March(n) => d.push(("MARCH_N".into(), n.to_string())),
            Method::Quad(n) => {
                let (x, w) = paper::gauss_legendre(n);
                let list = |v: &[f64]| format!("float[{n}]({})", v.iter().map(|x| format!("{x:.9e}")).collect::<Vec<_>>().join(", "));
                d.push(("QUAD_N".into(), n.to_string()));
                d.push(("QUAD_X".into(), list(&x)));
                d.push(("QUAD_W".into(), list(&w)));
            }
            Method::Paper { degree, .. } => {
                d.push(("PAPER_N".into(), degree.to_string()));
                d.push(("PAPER_NA".into(), paper::PAPER_NA.to_string()));
                d.push(("PAPER_LN_A_MIN".into(), format!("{:.9}", paper::PAPER_A_MIN.ln())));
                d.push(("PAPER_LN_A_MAX".into(), format!("{:.9}", paper::PAPER_A_MAX.ln())));
            }
        }
        d
    }
}
