//! A luminous intensity distribution as brume uses it: the file's goniometric web completed by
//! its symmetry into a full grid, sampled bilinearly, zero outside the measured angles.
//!
//! Completing the grid once (instead of folding angles at every sample) means the GPU, the CPU
//! integrator and the great-circle tables all do the same plain bilinear lookup, so comparisons
//! between them measure the airlight method, not the data. The completed grid's nodes are the
//! file's nodes and their mirror images, so its bilinear interpolation equals the file's.
//!
//! Directions are taken in the light's frame ([`LightFrame`]): x = right, y = up, z = aim (the
//! photometric axis, angles (0°, 0°)).
//! - Type A (automotive): H = atan2(x, z) about the up axis, V = atan2(y, √(x² + z²)) the
//!   elevation; both in degrees, V > 0 upwards.
//! - Type B: V = atan2(y, z) about the right axis, H = atan2(x, √(y² + z²)).
//! - Type C (and EULUMDAT): γ = angle from the aim (0 … 180°), C = atan2(x, y) from the up
//!   vector towards right (0 … 360°). A street light aimed down has γ = 0 at nadir and C = 0
//!   along its `up`.

use crate::ies::{IesFile, PhotometricType};
use crate::ldt::LdtFile;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum System {
    A,
    B,
    C,
}

impl System {
    pub const ALL: [System; 3] = [System::A, System::B, System::C];

    /// The photometric type's letter.
    pub fn name(self) -> &'static str {
        match self {
            System::A => "A",
            System::B => "B",
            System::C => "C",
        }
    }

    /// The id the shaders use.
    pub fn id(self) -> u32 {
        match self {
            System::A => 0,
            System::B => 1,
            System::C => 2,
        }
    }
}

#[derive(Debug, Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ProfileError {
    pub path: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub system: System,
    /// Horizontal (A, B) or C angles, degrees, ascending. For type C they run from 0 to 360.
    pub h: Vec<f64>,
    /// Vertical (A, B) or γ angles, degrees, ascending.
    pub v: Vec<f64>,
    /// Candela at the nodes, `cd[ih * v.len() + iv]`.
    pub cd: Vec<f64>,
    /// The sides where the file measured 0 cd beyond the web's last line (see
    /// [`Profile::dark_sides`]).
    pub dark: DarkSides,
}

/// Sorted, de-duplicated union of angle lists, kept within `[lo, hi]`.
fn grid(parts: &[Vec<f64>], lo: f64, hi: f64) -> Vec<f64> {
    let mut g: Vec<f64> = parts.iter().flatten().copied().filter(|&a| a >= lo && a <= hi).collect();
    g.sort_by(f64::total_cmp);
    g.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    g
}

impl Profile {
    /// Reads an `.ies` or `.ldt` file (by its extension).
    pub fn load(path: &Path) -> Result<Profile, ProfileError> {
        let fail = |line, message: String| ProfileError { path: path.to_path_buf(), line, message };
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let bytes = std::fs::read(path).map_err(|e| fail(None, format!("cannot read the profile: {e}")))?;
        // Photometric files are often Latin-1: keep what is not UTF-8 as replacement characters.
        let text = String::from_utf8_lossy(&bytes);
        let profile = match ext.as_deref() {
            Some("ies") => Profile::from_ies(&crate::ies::parse(&text).map_err(|e| fail(Some(e.line), e.message))?),
            Some("ldt") => Profile::from_ldt(&crate::ldt::parse(&text).map_err(|e| fail(Some(e.line), e.message))?),
            _ => return Err(fail(None, "unknown profile format; give an IES LM-63 file (.ies) or an EULUMDAT file (.ldt)".into())),
        };
        if profile.v.len() < 2 {
            return Err(fail(None, "only one vertical (γ) angle; a distribution needs at least two".into()));
        }
        if profile.cd.iter().all(|&c| c == 0.0) {
            return Err(fail(None, "every intensity is 0 cd; the light would emit nothing".into()));
        }
        if let Some(warning) = profile.pole_warning() {
            tracing::warn!("{}: {warning}", path.display());
        }
        Ok(profile)
    }

    /// For type C webs: a warning when the intensity at a pole (γ = 0° or 180°) differs between
    /// C planes. A direction has one intensity; such a web is not single-valued there, every
    /// plane's own value is interpolated up to the pole, and every method (the integrator
    /// included) meets its bound only far from that direction (issue 15's property test).
    pub fn pole_warning(&self) -> Option<String> {
        if self.system != System::C {
            return None;
        }
        let nv = self.v.len();
        for (iv, pole) in [(0, 0.0), (nv - 1, 180.0)] {
            if self.v[iv] != pole {
                continue;
            }
            let values: Vec<f64> = (0..self.h.len()).map(|ih| self.cd[ih * nv + iv]).collect();
            let (lo, hi) = values.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &c| (lo.min(c), hi.max(c)));
            if hi - lo > 1e-6 * hi {
                return Some(format!(
                    "the intensity at γ = {pole}° differs between C planes ({lo} to {hi} cd); a direction has one \
                     intensity, so the web is not single-valued there and the airlight near that direction is less exact"
                ));
            }
        }
        None
    }

    /// Whether I is continuous inside the measured web along every arc. A web whose planes (H
    /// for type A, V for B, C for C) span a full turn has its first and last plane on one
    /// half-plane, the seam of its angles, and I steps there unless the two hold the same
    /// values (a type C file's 360° line is read as its 0° line; types A and B read ±180° apart).
    /// Elsewhere inside the web I is bilinear between lines, so continuous.
    pub fn is_seamless(&self) -> bool {
        let nv = self.v.len();
        let full_turn = |g: &[f64]| g.last().expect("a web has angles") - g[0] >= 360.0;
        match self.system {
            System::A | System::C if full_turn(&self.h) => {
                let last = (self.h.len() - 1) * nv;
                (0..nv).all(|j| self.cd[j] == self.cd[last + j])
            }
            System::B if full_turn(&self.v) => (0..self.h.len()).all(|i| self.cd[i * nv] == self.cd[i * nv + nv - 1]),
            _ => true,
        }
    }

    /// The same intensity `cd` in every direction (type C, one plane).
    pub fn constant(cd: f64) -> Profile {
        Profile { system: System::C, h: vec![0.0, 360.0], v: vec![0.0, 180.0], cd: vec![cd; 4], dark: DarkSides::default() }
    }

    fn from_nodes(system: System, h: Vec<f64>, v: Vec<f64>, at: impl Fn(f64, f64) -> f64) -> Profile {
        let cd = h.iter().flat_map(|&a| v.iter().map(move |&b| (a, b))).map(|(a, b)| at(a, b)).collect();
        Profile { system, h, v, cd, dark: DarkSides::default() }.trimmed_to_support()
    }

    /// The web without the runs of all-zero lines at the ends of its angle lists, keeping the
    /// one zero line next to the light (so the bilinear intensity is the same everywhere:
    /// 0 beyond it either way). The web's outer edge then lies where the light ends: the walks
    /// skip what lies beyond (a spot dark from 10.5° to 90°: `cells` 5× faster), and the slice
    /// tables know the edge is dark ([`Profile::dark_sides`]) and walk the rays that cross it near
    /// their end (docs/method.md). A list that is a full turn (periodic) is left whole.
    fn trimmed_to_support(self) -> Profile {
        let (nh, nv) = (self.h.len(), self.v.len());
        let zero_h = |ih: usize| (0..nv).all(|iv| self.cd[ih * nv + iv] == 0.0);
        let zero_v = |iv: usize| (0..nh).all(|ih| self.cd[ih * nv + iv] == 0.0);
        // The kept index range [lo, hi] of a list of n lines.
        let keep = |n: usize, zero: &dyn Fn(usize) -> bool| {
            let first = (0..n).find(|&i| !zero(i));
            let last = (0..n).rev().find(|&i| !zero(i));
            match (first, last) {
                (Some(first), Some(last)) => (first.saturating_sub(1), (last + 1).min(n - 1)),
                _ => (0, n - 1),
            }
        };
        let full_turn = |g: &[f64]| g.last().expect("a web has angles") - g[0] >= 360.0;
        let (h_lo, h_hi) = if full_turn(&self.h) { (0, nh - 1) } else { keep(nh, &zero_h) };
        let (v_lo, v_hi) = if full_turn(&self.v) { (0, nv - 1) } else { keep(nv, &zero_v) };
        if (h_lo, h_hi, v_lo, v_hi) == (0, nh - 1, 0, nv - 1) {
            return self;
        }
        let cd = (h_lo..=h_hi).flat_map(|ih| (v_lo..=v_hi).map(move |iv| (ih, iv))).map(|(ih, iv)| self.cd[ih * nv + iv]).collect();
        let dark = DarkSides { h: [h_lo > 0, h_hi < nh - 1], v: [v_lo > 0, v_hi < nv - 1] };
        Profile { system: self.system, h: self.h[h_lo..=h_hi].to_vec(), v: self.v[v_lo..=v_hi].to_vec(), cd, dark }
    }

    pub fn from_ies(f: &IesFile) -> Profile {
        let hs = &f.horizontal;
        let mirror = |v: &[f64], k: f64, s: f64| v.iter().map(|a| k + s * a).collect::<Vec<f64>>();
        match f.photometric_type {
            PhotometricType::C => {
                let last = *hs.last().expect("at least one angle");
                let h = if hs.len() == 1 {
                    vec![0.0, 360.0]
                } else if hs[0] >= 90.0 && last <= 270.0 {
                    grid(&[hs.clone(), mirror(hs, 180.0, -1.0), mirror(hs, 540.0, -1.0), vec![0.0, 360.0]], 0.0, 360.0)
                } else if last <= 90.0 {
                    grid(
                        &[hs.clone(), mirror(hs, 180.0, -1.0), mirror(hs, 180.0, 1.0), mirror(hs, 360.0, -1.0), vec![0.0, 360.0]],
                        0.0,
                        360.0,
                    )
                } else if last <= 180.0 {
                    grid(&[hs.clone(), mirror(hs, 360.0, -1.0), vec![0.0, 360.0]], 0.0, 360.0)
                } else {
                    grid(&[hs.clone(), vec![0.0, 360.0]], 0.0, 360.0)
                };
                Profile::from_nodes(System::C, h, f.vertical.clone(), |a, b| f.intensity(a, b))
            }
            t => {
                let system = if t == PhotometricType::A { System::A } else { System::B };
                let h = if hs.len() == 1 {
                    vec![-180.0, 180.0]
                } else if hs[0] >= 0.0 {
                    grid(&[hs.clone(), mirror(hs, 0.0, -1.0)], -180.0, 180.0)
                } else {
                    hs.clone()
                };
                let vs = &f.vertical;
                let v = if vs[0] >= 0.0 { grid(&[vs.clone(), mirror(vs, 0.0, -1.0)], -180.0, 180.0) } else { vs.clone() };
                Profile::from_nodes(system, h, v, |a, b| f.intensity(a, b))
            }
        }
    }

    pub fn from_ldt(f: &LdtFile) -> Profile {
        let h = if f.symmetry == 1 { vec![0.0, 360.0] } else { grid(&[f.c_angles.clone(), vec![0.0, 360.0]], 0.0, 360.0) };
        Profile::from_nodes(System::C, h, f.gamma.clone(), |c, g| f.intensity(c, g))
    }

    /// Candela at angles `h`, `v` (degrees, in this profile's system); 0 outside the web.
    pub fn at_angles(&self, h: f64, v: f64) -> f64 {
        self.at_angles_near(h, v, &mut WebCursor::default())
    }

    /// [`Profile::at_angles`], starting the search of the web's lines from `cursor`'s cell.
    fn at_angles_near(&self, h: f64, v: f64, cursor: &mut WebCursor) -> f64 {
        let h = self.reduced(h);
        let (h0, h1, v0, v1) = (self.h[0], *self.h.last().unwrap(), self.v[0], *self.v.last().unwrap());
        if !(h >= h0 && h <= h1 && v >= v0 && v <= v1) {
            return 0.0;
        }
        let (hi, hf) = crate::locate_near(&self.h, h, &mut cursor.h);
        let (vi, vf) = crate::locate_near(&self.v, v, &mut cursor.v);
        self.bilinear(hi, hf, vi, vf)
    }

    /// The bilinear patch of web cell (hi, vi) at fractions (hf, vf) across it (outside [0, 1]
    /// the patch carried on); an index past the last line reads the last line.
    fn bilinear(&self, hi: usize, hf: f64, vi: usize, vf: f64) -> f64 {
        let nv = self.v.len();
        let at = |i: usize, j: usize| self.cd[i.min(self.h.len() - 1) * nv + j.min(nv - 1)];
        let lo = at(hi, vi) * (1.0 - vf) + at(hi, vi + 1) * vf;
        let up = at(hi + 1, vi) * (1.0 - vf) + at(hi + 1, vi + 1) * vf;
        lo * (1.0 - hf) + up * hf
    }

    /// The profile's angles of a direction in the light's frame (need not be unit length).
    pub fn angles_of(&self, local: [f64; 3]) -> (f64, f64) {
        let [x, y, z] = local;
        let (h, v) = match self.system {
            System::A => (x.atan2(z), y.atan2(radial(x, z))),
            System::B => (x.atan2(radial(y, z)), y.atan2(z)),
            System::C => (x.atan2(y), radial(x, y).atan2(z)),
        };
        (h.to_degrees(), v.to_degrees())
    }

    /// Candela towards a direction in the light's frame (x right, y up, z aim).
    pub fn at_direction(&self, local: [f64; 3]) -> f64 {
        let (h, v) = self.angles_of(local);
        self.at_angles(h, v)
    }

    /// [`Profile::at_direction`] for a walk along a ray: the web's cell is looked for first
    /// where `cursor` (the walk's last look-up) left it. The same values.
    pub fn at_direction_near(&self, local: [f64; 3], cursor: &mut WebCursor) -> f64 {
        let (h, v) = self.angles_of(local);
        self.at_angles_near(h, v, cursor)
    }

    /// The web's angle lists as lines: the planes through its axis (H for type A, V for B, C for
    /// C) and the cones about it (V, H, γ).
    fn planes_and_cones(&self) -> (&[f64], &[f64]) {
        match self.system {
            System::A | System::C => (&self.h, &self.v),
            System::B => (&self.v, &self.h),
        }
    }

    /// Every θ in `(theta0, theta1)` where the arc `ω(θ) = sin θ v - cos θ ĥ` (`v`, `ĥ` unit and
    /// orthogonal, in the light's frame) crosses a line of the web: the planes through the web's
    /// axis (H for type A, V for B, C for C) and the cones about it (V, H, γ). Between two
    /// crossings `I` is smooth; at them it has kinks (steep ones at a cut-off) and, at the web's
    /// edge, steps. Sorted ascending.
    pub fn arc_crossings(&self, v: [f64; 3], h_hat: [f64; 3], theta0: f64, theta1: f64) -> Vec<f64> {
        let (planes, cones) = self.planes_and_cones();
        self.crossings_of(planes, cones, v, h_hat, theta0, theta1)
    }

    /// The web's outer edges, where `I` may step to 0: the planes and cones (degrees, as in
    /// [`Profile::arc_crossings`]) that bound the measured angles. A full turn of H (types A, B)
    /// or C (type C) has no plane edge, and a pole (V = ±90°, γ = 0° or 180°) is no edge.
    pub fn edge_lines(&self) -> (Vec<f64>, Vec<f64>) {
        let ends = |g: &[f64]| (g[0], *g.last().expect("a web has angles"));
        let (plane_list, cone_list) = self.planes_and_cones();
        let (planes, cones) = (ends(plane_list), ends(cone_list));
        // (Type C's planes are its C angles.)
        let full_turn = planes.1 - planes.0 >= 360.0;
        let plane_edges = if full_turn { Vec::new() } else { vec![planes.0, planes.1] };
        let pole = |x: f64| match self.system {
            System::C => x <= 0.0 || x >= 180.0,
            _ => x.abs() >= 90.0,
        };
        let cone_edges = [cones.0, cones.1].into_iter().filter(|&x| !pole(x)).collect();
        (plane_edges, cone_edges)
    }

    /// The θ in `(theta0, theta1)` where the arc crosses an outer edge of the web (see
    /// [`Profile::edge_lines`]); between two of them the arc is wholly inside or wholly outside.
    pub fn edge_crossings(&self, v: [f64; 3], h_hat: [f64; 3], theta0: f64, theta1: f64) -> Vec<f64> {
        let (planes, cones) = self.edge_lines();
        self.crossings_of(&planes, &cones, v, h_hat, theta0, theta1)
    }

    /// Which of the web's four boundary lines are dark: those next to which the trim
    /// ([`Profile::trimmed_to_support`]) dropped lines of 0 cd, so that the light ends inside the
    /// measured range (a spot dark from its 10.5° edge to 90°): the first and last H (or C)
    /// line, the first and last V (or γ) line. The slice tables read through a dark edge and
    /// walk the rays that cross it near their end (docs/method.md). A web whose measured range
    /// simply ends at a zero line (a full cut-off street light's γ = 90°) keeps the cut there:
    /// that measured as accurate, and walking the end regions that cross it doubled the demo
    /// scene's scatter pass.
    pub fn dark_sides(&self) -> DarkSides {
        self.dark
    }

    /// The outer edges split into those where `I` may step (`.0`) and the dark ones (`.1`),
    /// each as (planes, cones) like [`Profile::edge_lines`]. After the trim to the light, the
    /// edges of a web that ends in the dark are dark.
    pub fn edge_lines_by_kind(&self) -> ((Vec<f64>, Vec<f64>), (Vec<f64>, Vec<f64>)) {
        let dark = self.dark_sides();
        let (plane_dark, cone_dark) = match self.system {
            System::A | System::C => (dark.h, dark.v),
            System::B => (dark.v, dark.h),
        };
        let (plane_list, cone_list) = self.planes_and_cones();
        let is_dark = |x: f64, flags: [bool; 2], list: &[f64]| if x == list[0] { flags[0] } else { flags[1] };
        let (planes, cones) = self.edge_lines();
        let (dark_p, step_p): (Vec<f64>, Vec<f64>) = planes.into_iter().partition(|&x| is_dark(x, plane_dark, plane_list));
        let (dark_c, step_c): (Vec<f64>, Vec<f64>) = cones.into_iter().partition(|&x| is_dark(x, cone_dark, cone_list));
        ((step_p, step_c), (dark_p, dark_c))
    }

    /// [`Profile::edge_crossings`] of the edges where `I` may step (`.0`) and of the dark ones (`.1`).
    pub fn edge_crossings_by_kind(&self, v: [f64; 3], h_hat: [f64; 3], theta0: f64, theta1: f64) -> (Vec<f64>, Vec<f64>) {
        let ((sp, sc), (dp, dc)) = self.edge_lines_by_kind();
        (self.crossings_of(&sp, &sc, v, h_hat, theta0, theta1), self.crossings_of(&dp, &dc, v, h_hat, theta0, theta1))
    }

    /// A direction's H (or C) angle as the web's lists hold it: a type C angle in [0°, 360°).
    fn reduced(&self, h: f64) -> f64 {
        if self.system == System::C {
            wrap_360(h)
        } else {
            h
        }
    }

    /// Whether angles (h already reduced for type C) lie within the web, a side in `open` not
    /// bounding it.
    fn within(&self, h: f64, v: f64, open: DarkSides) -> bool {
        let (h0, h1) = (self.h[0], *self.h.last().unwrap());
        let (v0, v1) = (self.v[0], *self.v.last().unwrap());
        (h >= h0 || open.h[0]) && (h <= h1 || open.h[1]) && (v >= v0 || open.v[0]) && (v <= v1 || open.v[1])
    }

    /// [`Profile::is_inside`] with the dark sides (`dark`, from [`Profile::dark_sides`]) left
    /// open: whether a direction lies within the edges where `I` may step. Beyond a dark edge
    /// the web's continuation ([`Profile::extended_at_direction`]) is 0, so that tables of it
    /// need no cut there.
    pub fn is_within_stepping_edges(&self, local: [f64; 3], dark: DarkSides) -> bool {
        let (h, v) = self.angles_of(local);
        let h = self.reduced(h);
        self.within(h, v, dark)
    }

    fn crossings_of(&self, planes: &[f64], cones: &[f64], v: [f64; 3], h_hat: [f64; 3], theta0: f64, theta1: f64) -> Vec<f64> {
        use std::f64::consts::PI;
        let axis = match self.system {
            System::A => [0.0, 1.0, 0.0],
            System::B => [1.0, 0.0, 0.0],
            System::C => [0.0, 0.0, 1.0],
        };
        let mut out = Vec::new();
        // Roots of A sin θ - B cos θ = c in (theta0, theta1), where A sin θ - B cos θ =
        // r sin(θ - φ) (`polar` gives r and φ).
        let polar = |a: f64, b: f64| (a.hypot(b), b.atan2(a));
        let mut roots = |(r, phi): (f64, f64), c: f64| {
            if !(r > 0.0) || c.abs() > r {
                return;
            }
            let s = if c == 0.0 { 0.0 } else { (c / r).clamp(-1.0, 1.0).asin() };
            for root in [phi + s, phi + PI - s] {
                let mut x = root + 2.0 * PI * ((theta0 - root) / (2.0 * PI)).ceil();
                while x < theta1 {
                    if x > theta0 {
                        out.push(x);
                    }
                    x += 2.0 * PI;
                }
            }
        };
        for &angle in planes {
            let (s, c) = angle.to_radians().sin_cos();
            let m = match self.system {
                System::A => [c, 0.0, -s],
                System::B => [0.0, c, -s],
                System::C => [c, -s, 0.0],
            };
            roots(polar(dot(v, m), dot(h_hat, m)), 0.0);
        }
        // Every cone is about the same axis: one r and φ for all.
        let about_axis = polar(dot(v, axis), dot(h_hat, axis));
        for &angle in cones {
            let x = angle.to_radians();
            let value = if self.system == System::C { x.cos() } else { x.sin() };
            roots(about_axis, value);
        }
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }

    /// Every θ in `(theta0, theta1)` where the arc may pass into or out of the directions where
    /// [`Profile::is_beyond_fade`] holds: the web's outer lines, those `fade_deg` beyond them,
    /// and the plane at 0 (the seam of the angles at 0 or 360 and ±180). Between two of them
    /// it holds everywhere or nowhere (a line more than needed only cuts an arc further).
    pub fn fade_crossings(&self, v: [f64; 3], h_hat: [f64; 3], theta0: f64, theta1: f64, fade_deg: f64) -> Vec<f64> {
        let ends = |g: &[f64]| (g[0], *g.last().expect("a web has angles"));
        let (plane_list, cone_list) = self.planes_and_cones();
        let ((p0, p1), (c0, c1)) = (ends(plane_list), ends(cone_list));
        let planes = [0.0, p0, p1, p0 - fade_deg, p1 + fade_deg];
        let cones = [c0, c1, c0 - fade_deg, c1 + fade_deg];
        self.crossings_of(&planes, &cones, v, h_hat, theta0, theta1)
    }

    /// Whether the web continued past its edges ([`Profile::extended_with_carry`]) is 0 at a
    /// direction, `fade_deg` or more beyond the measured angles in one of them, and the direction
    /// lies outside the edges that `open` does not leave open: where a look-up gives `(0,
    /// false)` whatever it carries.
    pub fn is_beyond_fade(&self, local: [f64; 3], fade_deg: f64, open: DarkSides) -> bool {
        let (h, v) = self.angles_of(local);
        let h = self.reduced(h);
        let (out_h, out_v) = self.beyond_edges(h, v);
        (out_h > 0.0 || out_v > 0.0) && fade(out_h, out_v, fade_deg) == 0.0 && !self.within(h, v, open)
    }

    /// How far angles (h already reduced for type C) lie beyond the measured ones, in degrees of
    /// each (0 within).
    fn beyond_edges(&self, h: f64, v: f64) -> (f64, f64) {
        let outside = |x: f64, lo: f64, hi: f64| {
            if x < lo {
                lo - x
            } else if x > hi {
                x - hi
            } else {
                0.0
            }
        };
        (outside(h, self.h[0], *self.h.last().unwrap()), outside(v, self.v[0], *self.v.last().unwrap()))
    }

    /// Whether a direction of the light's frame lies within the measured angles.
    pub fn is_inside(&self, local: [f64; 3]) -> bool {
        self.is_within_stepping_edges(local, DarkSides::default())
    }

    /// The web continued beyond its measured angles without a step: outside, the value at the
    /// nearest edge, faded linearly to 0 over `fade_deg` of each angle (never past a pole).
    /// Inside it is [`Profile::at_angles`]. Tables of smooth functions are built from it; the
    /// step at the edge is put back by cutting rays at [`Profile::edge_crossings`]. The slice
    /// tables add the edge cell's slope ([`Profile::extended_with_carry`]).
    pub fn extended_at_direction(&self, local: [f64; 3], fade_deg: f64) -> f64 {
        self.extended_and_inside(local, fade_deg).0
    }

    /// [`Profile::extended_at_direction`] and [`Profile::is_inside`] from one computation of
    /// the direction's angles (the slice tables need both at every node).
    pub fn extended_and_inside(&self, local: [f64; 3], fade_deg: f64) -> (f64, bool) {
        self.extended_and_within(local, fade_deg, DarkSides::default())
    }

    /// [`Profile::extended_at_direction`] and [`Profile::is_within_stepping_edges`] from one
    /// computation of the direction's angles.
    pub fn extended_and_within(&self, local: [f64; 3], fade_deg: f64, open: DarkSides) -> (f64, bool) {
        let (h, v) = self.angles_of(local);
        self.extended_and_within_angles(h, v, fade_deg, open, 0.0, &mut WebCursor::default())
    }

    /// [`Profile::extended_and_within`] plus, past an edge where the light may step, the edge
    /// cell's own slope across it (its bilinear patch carried on, less the edge value) times
    /// `carry`. With `carry` 1 at the edge and faded out smoothly, value and slope match across
    /// the edge, so that a slice table read between the slice's own crossing and a ray's sees no
    /// kink (docs/method.md, "A type B floodlight"). Past a dark side nothing is carried: the
    /// light is 0 there (its edge line is), and the tables read through it uncut.
    pub fn extended_with_carry(&self, local: [f64; 3], fade_deg: f64, open: DarkSides, carry: f64) -> (f64, bool) {
        self.extended_with_carry_near(local, fade_deg, open, carry, &mut WebCursor::default())
    }

    /// [`Profile::extended_with_carry`] for a walk along an arc: the web's cell is looked for
    /// first where `cursor` (the walk's last) left it. The same values.
    pub fn extended_with_carry_near(
        &self,
        local: [f64; 3],
        fade_deg: f64,
        open: DarkSides,
        carry: f64,
        cursor: &mut WebCursor,
    ) -> (f64, bool) {
        let (h, v) = self.angles_of(local);
        self.extended_and_within_angles(h, v, fade_deg, open, carry, cursor)
    }

    fn extended_and_within_angles(
        &self,
        h: f64,
        v: f64,
        fade_deg: f64,
        open: DarkSides,
        carry: f64,
        cursor: &mut WebCursor,
    ) -> (f64, bool) {
        let h = self.reduced(h);
        let (h0, h1) = (self.h[0], *self.h.last().unwrap());
        let (v0, v1) = (self.v[0], *self.v.last().unwrap());
        let (out_h, out_v) = self.beyond_edges(h, v);
        let inside = self.within(h, v, open);
        if out_h == 0.0 && out_v == 0.0 {
            // Within the web (where the fade below is 1): most of a walk's look-ups.
            return (self.at_angles_near(h, v, cursor), inside);
        }
        let f = fade(out_h, out_v, fade_deg);
        if f == 0.0 {
            return (0.0, inside);
        }
        let edge = self.at_angles_near(h.clamp(h0, h1), v.clamp(v0, v1), cursor);
        let side = |x: f64, lo: f64| usize::from(x > lo);
        let (carry_h, carry_v) = (out_h > 0.0 && !open.h[side(h, h0)], out_v > 0.0 && !open.v[side(v, v0)]);
        if carry == 0.0 || (!carry_h && !carry_v) {
            return (edge * f, inside);
        }
        let (hi, hf) = edge_cell(&self.h, if carry_h { h } else { h.clamp(h0, h1) }, &mut cursor.h);
        let (vi, vf) = edge_cell(&self.v, if carry_v { v } else { v.clamp(v0, v1) }, &mut cursor.v);
        let patch = self.bilinear(hi, hf, vi, vf);
        ((edge + (patch - edge) * carry) * f, inside)
    }

    pub fn max_candela(&self) -> f64 {
        self.cd.iter().copied().fold(0.0, f64::max)
    }

    /// Luminous flux (lm): ∫ I dω by the midpoint rule on a fine sphere grid (0.25° by 0.5°).
    pub fn flux(&self) -> f64 {
        let (n_theta, n_phi) = (720, 720);
        let mut sum = 0.0;
        for i in 0..n_theta {
            let theta = (i as f64 + 0.5) * std::f64::consts::PI / n_theta as f64;
            let (st, ct) = theta.sin_cos();
            for j in 0..n_phi {
                let phi = (j as f64 + 0.5) * std::f64::consts::TAU / n_phi as f64;
                sum += self.at_direction([st * phi.cos(), st * phi.sin(), ct]) * st;
            }
        }
        sum * std::f64::consts::PI / n_theta as f64 * std::f64::consts::TAU / n_phi as f64
    }
}

/// `h.rem_euclid(360.0)`, bit for bit, without its `fmod` where h lies within a turn either
/// side of 0 (the angles of a direction do): `fmod` was 4 % of the demo's slice tables' build.
fn wrap_360(h: f64) -> f64 {
    if (0.0..360.0).contains(&h) {
        h
    } else if h < 0.0 && h > -360.0 {
        h + 360.0
    } else {
        h.rem_euclid(360.0)
    }
}

/// The continued web's fade at `out_h` and `out_v` degrees beyond the measured angles: 1 at
/// the edge, linearly to 0 at `fade_deg` in either.
fn fade(out_h: f64, out_v: f64, fade_deg: f64) -> f64 {
    (1.0 - out_h / fade_deg).max(0.0) * (1.0 - out_v / fade_deg).max(0.0)
}

/// √(a² + b²): by the square root where the sum of squares can neither overflow nor lose its
/// precision below the normal range, otherwise by `hypot`, whose guard costs a twentieth of the
/// slice tables' build.
fn radial(a: f64, b: f64) -> f64 {
    let r2 = a * a + b * b;
    if r2 > 1e-290 && r2 < 1e290 {
        r2.sqrt()
    } else {
        a.hypot(b)
    }
}

/// Where a walk over the web last found itself: the cell's H (or C) and V (or γ) index, from
/// which the next look-up searches ([`Profile::extended_with_carry_near`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct WebCursor {
    h: usize,
    v: usize,
}

/// The cell of `grid` holding `x` and the fraction across it, the fraction below 0 or above 1
/// beyond the grid's ends (the end cell carried on); a grid of one line has no cells.
fn edge_cell(grid: &[f64], x: f64, hint: &mut usize) -> (usize, f64) {
    let n = grid.len();
    if n == 1 {
        return (0, 0.0);
    }
    if x < grid[0] {
        return (0, (x - grid[0]) / (grid[1] - grid[0]));
    }
    if x > grid[n - 1] {
        return (n - 2, (x - grid[n - 2]) / (grid[n - 1] - grid[n - 2]));
    }
    crate::locate_near(grid, x, hint)
}

/// Which boundary lines of a web are dark ([`Profile::dark_sides`]): `h` its first and last H
/// (or C) line, `v` its first and last V (or γ) line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DarkSides {
    pub h: [bool; 2],
    pub v: [bool; 2],
}

/// A light's orientation: `aim` (the photometric axis) and `up`, made orthonormal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightFrame {
    pub right: [f64; 3],
    pub up: [f64; 3],
    pub aim: [f64; 3],
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl LightFrame {
    /// `None` when `aim` is zero or `up` is (nearly) parallel to it.
    pub fn new(aim: [f64; 3], up: [f64; 3]) -> Option<LightFrame> {
        // Scaled by the largest component first: any finite magnitude works (1e300 included).
        let unit = |v: [f64; 3]| {
            let m = v.iter().fold(0.0f64, |m, c| m.max(c.abs()));
            let v = v.map(|c| c / m);
            let n = dot(v, v).sqrt();
            (m > 0.0 && m.is_finite() && n > 0.0).then(|| v.map(|c| c / n))
        };
        let aim = unit(aim)?;
        let u = unit(up)?;
        let along = dot(u, aim);
        if along.abs() > 1.0 - 1e-9 {
            return None;
        }
        let up = unit([0, 1, 2].map(|k| u[k] - along * aim[k]))?;
        let right = [aim[1] * up[2] - aim[2] * up[1], aim[2] * up[0] - aim[0] * up[2], aim[0] * up[1] - aim[1] * up[0]];
        Some(LightFrame { right, up, aim })
    }

    /// The frame re-aimed along `aim` (any finite, non-zero magnitude), keeping its roll: the new
    /// up is the old one made orthogonal to `aim` (the old right where `aim` is along the old
    /// up). `None` only for a zero or non-finite `aim`.
    pub fn reaimed(&self, aim: [f64; 3]) -> Option<LightFrame> {
        LightFrame::new(aim, self.up).or_else(|| LightFrame::new(aim, self.right))
    }

    /// A world direction in the light's frame (x right, y up, z aim).
    pub fn to_local(&self, w: [f64; 3]) -> [f64; 3] {
        [dot(w, self.right), dot(w, self.up), dot(w, self.aim)]
    }
}

#[cfg(test)]
mod tests {
    use super::wrap_360;

    /// The same bits as `rem_euclid(360.0)` everywhere: signed zeros, a hair either side of a
    /// turn, tiny negatives (which round to 360), whole turns, far values, infinities and NaN.
    #[test]
    fn wrap_360_is_rem_euclid() {
        let mut values = vec![
            0.0,
            -0.0,
            360.0,
            -360.0,
            720.0,
            -1e-300,
            -1e-20,
            -2.8e-14,
            -5.7e-14,
            359.99999999999994,
            -359.99999999999994,
            360.00000000000006,
            -360.00000000000006,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push(((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1500.0);
        }
        for h in values {
            assert_eq!(wrap_360(h).to_bits(), h.rem_euclid(360.0).to_bits(), "h = {h:e}");
        }
    }
}
