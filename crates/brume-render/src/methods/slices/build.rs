//! The epipolar slice tables of one profile light for one eye position, built in f64 on the
//! CPU (docs/method.md, "Profile lights: epipolar slices").
//!
//! Every view ray passes through the eye, so every plane holding the lamp and a view ray holds
//! the line from the lamp to the eye: the great circles a frame needs are the half-circles
//! `ω(ψ) = cos ψ e + sin ψ f(φ)`, `ψ ∈ [0, π]`, from `e` (lamp to eye) turned by `φ` about `e`.
//! A ray at angle `γ` from the lamp's direction (seen from the eye) runs along its slice from
//! `ψ = 0` (the eye) to `ψ = π - γ` (infinitely far), and
//!
//!   A = σs/h e^{-σt r0} ∫_0^{ψ1} w(ψ; γ) I(φ, ψ) dψ,   w = e^{-a (T(γ+ψ) - T(γ))} p(γ + ψ),
//!
//! with `h = r0 sin γ`, `a = σt h`, `T(α) = tan(α/2)` (the angular form in `ψ = θ - θ0`).
//! `I` is sharp (cut-offs) and depends on `(φ, ψ)` only; `w` is smooth and depends on
//! `(γ, ψ)` only. So, per slice, `I` is integrated exactly against a quadratic basis on each of
//! `M` panels of `ψ` (its Legendre moments), per `γ` the kernel is projected on the same basis,
//! and their products summed over panels give the running integral
//!
//!   N(φ_j, γ_k, ψ_m) = Σ_{m' < m} Σ_l c_l(γ_k, m') μ_l(φ_j, m'),
//!
//! which the shader interpolates bilinearly in `(φ, γ)`. Within a panel the same sum runs over
//! the fine running moments of `I`. Near the ray's far end, where `w` has a boundary layer
//! whose place moves with `γ`, the shader integrates cell by cell instead, with the kernel's
//! running integrals from the end (`end` below) and the fine moments of `I`.
//!
//! The web's outer edges, where `I` steps to 0, would make the tables jump between slices; the
//! tables hold the web continued without a step (`Profile::extended_at_direction`) and the
//! shader cuts each ray at its own edge crossings.

use crate::methods::slices::lookup::Stretches;
use brume_photometry::{LightFrame, Profile, WebCursor};
use brume_tables::paper::gauss_legendre;
use brume_tables::vec3::{add, cross, dot, norm, normalize, scale, Vec3};
use brume_tables::Phase;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Gauss–Legendre points per piece of a fine cell (between web crossings) for I's moments:
/// 6, 4, 3 and 2 give the same images to four digits (f64 mirror: headlamps, the small demo,
/// the sharp spot, the stiff profile scene, constant-profile and the `found/` scenes; 2 moved
/// the sharp spot's worst from 5.873e-2 to 5.876e-2, an early version of the method). Two:
/// on all 21 profile-only scenes the mirror's worst moved by at most 1e-7 from three's
/// (floodlight 8.017e-4 → 8.018e-4), and the build does a fifth fewer instructions
/// (docs/method.md, "The build on the host").
pub const SLICE_GAUSS_POINTS: usize = 2;
/// Set in a base cell's `cell_level` where the last level's gate (`last_level_tolerance`)
/// stopped its refinement with the last test above `UNCONVERGED_ABOVE`: a cell that came close
/// to needing the last level and did not get it. The low bits are the level
/// (`CELL_LEVEL_BITS`). A ray whose slices lie in such a cell is walked where they are more
/// than DARK_DISAGREEMENT apart, rather than DISAGREEMENT (lookup.rs, `disagreement`;
/// docs/method.md, "Rays in cells that did not converge").
pub const UNCONVERGED_CELL: u32 = 1 << 16;
/// See `UNCONVERGED_CELL`: chosen on an oncoming low beam whose rays along its cut-off plane
/// were 3.5e-3 off (flagged from 5e-3: 6.9e-4, the headlamps' and the demo's walks 312 → 363);
/// flagging every cell that stopped unconverged also fixes it, but walks the high beams' rays
/// 2.2× as often, for no gain in their error.
pub const UNCONVERGED_ABOVE: f64 = 5e-3;
/// The bits of `cell_level` that hold the level.
pub const CELL_LEVEL_BITS: u32 = UNCONVERGED_CELL - 1;
/// Panels dimmer than this fraction of a slice's brightest do not drive its refinement.
pub const DIM_PANEL: f64 = 1e-2;
/// The web is continued this many degrees beyond its edges (faded to 0).
pub const FADE_DEG: f64 = 10.0;
/// Past a slice's crossing of an edge where the light may step, the edge cell's slope is
/// carried over this many degrees of the slice's arc (`Profile::extended_with_carry`), so that
/// the table has no kink where a ray's crossing lies a fine step (0.35°) or less from the
/// slice's. f64 mirror on the floodlight (whose web rises from 0 at its edges): 1.16e-3 without
/// it, 1.04e-3 with it (at another pixel: docs/method.md, "A type B floodlight"). Over 2° and 4°
/// the demo scene walked 2.5× and 11× as many rays as over 1°, and over 0.5° of the web's own
/// angles instead of the arc 2.5× (its scatter pass at 640×360 about 10 % slower): a slice that
/// grazes an edge then carries the slope over a long sliver, and the slices around such rays
/// disagree. Over 0.25° and 0.1° of the web's angles the floodlight was 1.8e-3 and 2.5e-3.
pub const CARRY_DEG: f64 = 1.0;
/// Legendre moments per panel (degree 2).
pub const MOMENTS: usize = 3;
/// Values per fine node: the panel-local running moments l = 0, 1, 2 and `I` itself.
pub const FINE_VALUES: usize = 4;
/// Values per node of the end table: `∫_0^s w`, `w(s)`, `∫_0^s w s'`, `∫_0^s w s'²`.
pub const END_VALUES: usize = 4;
/// The exponent of the γ grading of the tables: rows are uniform in (e^{λx} - 1)/(e^λ - 1).
pub const GAMMA_GRADING: f64 = 2.0;

/// The resolution of one lamp's tables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceLayout {
    /// Base slices φ over a full turn; each base cell between two is cut into 2^level equal
    /// parts where the intensity along neighbouring slices does not interpolate.
    pub base_slices: usize,
    /// The deepest refinement of a base cell.
    pub max_level: u32,
    /// A midpoint slice whose moments differ from its neighbours' mean by more than this
    /// (relative to the panel's) refines its cell, down to `max_level - 1`.
    pub refine_tolerance: f64,
    /// The last level, `max_level`, is taken only where that difference was still above this
    /// at the level before:
    /// a cell that the cut-off of a beam crosses at a graze, where the light of neighbouring
    /// slices changes faster than linearly with φ (the type B floodlight; docs/method.md,
    /// "A last level of slices"). Elsewhere it would add half the slices for no error.
    pub last_level_tolerance: f64,
    /// Samples of γ over the range the image needs.
    pub gammas: usize,
    /// Panels of ψ over [0, π].
    pub panels: usize,
    /// Fine cells per panel.
    pub fine: usize,
    /// Nodes of the end table over s ∈ [0, end_span].
    pub end_nodes: usize,
    /// Samples of γ of the end table, graded towards the range's low end (where the ray
    /// passes the lamp and the kernel's end layer changes fastest with γ).
    pub end_gammas: usize,
    /// A ray with a piece read by the body that is shorter than this many panels is walked
    /// where its two slices are more than `lookup::DARK_DISAGREEMENT` apart (0: none is).
    pub short_body_panels: f64,
}

/// A lamp farther from the eye than this many attenuation lengths (σt r0 in its densest
/// channel) gets `SliceLayout::FAR`. Its kernel falls fast with γ and along each arc, so that a
/// ray's airlight comes from the start of its arc: 32 γ rows blended 1.7e-3 off beside a street
/// light 78 lengths away, and short pieces there were read 1e-3 off (`found/horizon-cone.toml`;
/// docs/method.md, "A lamp 78 attenuation lengths away"). Nearer than 16 lengths 64 rows gained
/// nothing (a lamp 9 lengths away: 5.5e-4 either way), and they made the headlamp pair worse.
pub const FAR_LAMP_E_FOLDS: f64 = 16.0;

impl SliceLayout {
    pub const DEFAULT: SliceLayout = SliceLayout {
        base_slices: 256,
        max_level: 5,
        refine_tolerance: 5e-4,
        last_level_tolerance: 1e-2,
        gammas: 32,
        panels: 64,
        fine: 8,
        end_nodes: 128,
        end_gammas: 256,
        short_body_panels: 0.0,
    };

    /// A far lamp's (`FAR_LAMP_E_FOLDS`): twice the γ rows, and short body pieces held to the
    /// slices' stricter agreement.
    pub const FAR: SliceLayout = SliceLayout { gammas: 64, short_body_panels: 1.0, ..SliceLayout::DEFAULT };

    /// The layout of a lamp whose kernel is that of σt r0 = `c_max` in its densest channel.
    pub fn for_extinction(c_max: f64) -> SliceLayout {
        if c_max > FAR_LAMP_E_FOLDS {
            SliceLayout::FAR
        } else {
            SliceLayout::DEFAULT
        }
    }

    pub fn panel_width(&self) -> f64 {
        PI / self.panels as f64
    }

    /// The base cell that holds the slice at φ ∈ [0, 2π] (2π is cell 0's start), and the
    /// fraction of the way across it.
    pub fn base_cell(&self, phi: f64) -> (usize, f64) {
        let fc = phi / (2.0 * PI) * self.base_slices as f64;
        ((fc.floor() as usize) % self.base_slices, fc - fc.floor())
    }
}

/// The frame of a lamp's slices, and the γ range of its tables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceFrame {
    /// Lamp to eye, unit.
    pub e: Vec3,
    /// φ = 0 and φ = π/2, orthogonal to `e`.
    pub b1: Vec3,
    pub b2: Vec3,
    /// Eye to lamp, metres.
    pub r0: f64,
    pub gamma_lo: f64,
    pub gamma_hi: f64,
    /// s ∈ [0, end_span] of the end table.
    pub end_span: f64,
}

impl SliceFrame {
    /// For a lamp at `lamp` seen from `eye` by rays whose angles from the lamp's direction lie
    /// in `[gamma_lo, gamma_hi]`; φ = 0 is at right angles to `reference` (the camera's up),
    /// or to a perpendicular of it where `e` is along it.
    pub fn new(eye: Vec3, lamp: Vec3, reference: Vec3, gamma_lo: f64, gamma_hi: f64, end_span: f64) -> SliceFrame {
        let d = [eye[0] - lamp[0], eye[1] - lamp[1], eye[2] - lamp[2]];
        let r0 = norm(d);
        let e = scale(d, 1.0 / r0);
        let r = normalize(reference);
        let mut b = cross(e, r);
        if norm(b) < 1e-3 {
            let other = if r[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
            b = cross(e, cross(r, other));
        }
        let b1 = normalize(b);
        let b2 = cross(e, b1);
        SliceFrame { e, b1, b2, r0, gamma_lo, gamma_hi, end_span }
    }

    pub fn slice_direction(&self, phi: f64) -> Vec3 {
        add(scale(self.b1, phi.cos()), scale(self.b2, phi.sin()))
    }

    /// γ of table row k, graded like the end table's (fine where the ray passes the lamp).
    pub fn gamma_at(&self, layout: &SliceLayout, k: usize) -> f64 {
        self.graded(k as f64 / (layout.gammas - 1) as f64)
    }

    /// The continuous table row of γ.
    pub fn gamma_row(&self, layout: &SliceLayout, gamma: f64) -> f64 {
        self.ungraded(gamma) * (layout.gammas - 1) as f64
    }

    fn graded(&self, x: f64) -> f64 {
        self.gamma_lo + (self.gamma_hi - self.gamma_lo) * (GAMMA_GRADING * x).exp_m1() / GAMMA_GRADING.exp_m1()
    }

    fn ungraded(&self, gamma: f64) -> f64 {
        let f = ((gamma - self.gamma_lo) / (self.gamma_hi - self.gamma_lo)).clamp(0.0, 1.0);
        (f * GAMMA_GRADING.exp_m1()).ln_1p() / GAMMA_GRADING
    }

    /// γ of end-table row i.
    pub fn end_gamma(&self, layout: &SliceLayout, i: usize) -> f64 {
        self.graded(i as f64 / (layout.end_gammas - 1) as f64)
    }

    /// The continuous end-table row of γ.
    pub fn end_row(&self, layout: &SliceLayout, gamma: f64) -> f64 {
        self.ungraded(gamma) * (layout.end_gammas - 1) as f64
    }

    /// s of end-table node i: graded quadratically towards the end (s = 0).
    pub fn end_s(&self, layout: &SliceLayout, i: usize) -> f64 {
        let f = i as f64 / (layout.end_nodes - 1) as f64;
        self.end_span * f * f
    }
}

/// Legendre polynomials P_0..P_2.
pub fn legendre(l: usize, x: f64) -> f64 {
    match l {
        0 => 1.0,
        1 => x,
        _ => 1.5 * x * x - 0.5,
    }
}

/// The kernel `w(ψ; γ)` for `c = σt r0`; 0 beyond the ray's end (γ + ψ ≥ π).
pub fn kernel(phase: &Phase, c: f64, gamma: f64, psi: f64) -> f64 {
    let alpha = gamma + psi;
    if alpha >= PI {
        return 0.0;
    }
    // T(γ + ψ) - T(γ) without cancellation.
    let dt = (0.5 * psi).sin() / ((0.5 * alpha).cos() * (0.5 * gamma).cos());
    (-(c * gamma.sin()) * dt).exp() * phase.eval(alpha.cos())
}

/// The tables of the intensity alone (independent of the medium and of γ), per slice.
pub struct IntensityTables {
    /// φ of each slice, ascending; base cell c holds slices offset[c] .. offset[c] + 2^level[c].
    pub phi: Vec<f64>,
    pub cell_offset: Vec<u32>,
    pub cell_level: Vec<u32>,
    /// `[j][m][l]`: Legendre moments of `I` over each panel.
    pub mu: Vec<f64>,
    /// `[j][m][i][v]`, i = 0..=fine: the panel-local running moments and `I` at fine nodes.
    pub fine: Vec<f64>,
}

/// The kernel's tables for one extinction (one per channel of a coloured medium).
pub struct KernelTables {
    /// `[k][m][l]`: Legendre coefficients of `w(·; γ_k)` on each panel.
    pub coef: Vec<f64>,
    /// `[r][i][v]`: `∫_0^s w`, `w(s)`, `∫_0^s w s`, `∫_0^s w s²` from the end, at `end_s(i)`,
    /// for γ = `end_gamma(r)`.
    pub end: Vec<f64>,
}

/// One slice's moments (`[m][l]`, `[m][i][v]`), and where each fine cell lies (`[m][i]`):
/// 0 outside the web's edges where I may step (`Profile::is_within_stepping_edges`), 1 inside,
/// 2 across such an edge.
pub type SliceData = (Vec<f64>, Vec<f64>, Vec<u8>);

/// ψ with its (sin ψ, cos ψ) at every fine node of a slice and at the Gauss–Legendre points of
/// a fine cell that no line of the web crosses: the same on every slice of a build, so made
/// once per build (`sin_cos` was a tenth of the build).
pub struct ArcPoints {
    /// `[m][i]`, i = 0..=fine.
    nodes: Vec<(f64, (f64, f64))>,
    /// `[m][i][q]`.
    gauss: Vec<(f64, (f64, f64))>,
    /// Fine cells per panel, Gauss points per piece.
    fine: usize,
    per_piece: usize,
}

impl ArcPoints {
    pub fn new(layout: &SliceLayout) -> ArcPoints {
        let fine = layout.fine;
        let (gx, _) = gauss_legendre(SLICE_GAUSS_POINTS);
        let with_sin_cos = |psi: f64| (psi, psi.sin_cos());
        let mut nodes = Vec::with_capacity(layout.panels * (fine + 1));
        let mut gauss = Vec::with_capacity(layout.panels * fine * gx.len());
        for m in 0..layout.panels {
            let node = |i: usize| fine_node(layout, m, i);
            nodes.extend((0..=fine).map(|i| with_sin_cos(node(i))));
            for i in 0..fine {
                let (u0, u1) = (node(i), node(i + 1));
                gauss.extend(gx.iter().map(|&x| with_sin_cos(gauss_point(u0, u1, x))));
            }
        }
        ArcPoints { nodes, gauss, fine, per_piece: gx.len() }
    }

    /// Fine node i (0..=fine) of panel m.
    fn node(&self, m: usize, i: usize) -> (f64, (f64, f64)) {
        self.nodes[m * (self.fine + 1) + i]
    }

    /// Gauss point q of fine cell i of panel m, where no web line crosses the cell.
    fn gauss(&self, m: usize, i: usize, q: usize) -> (f64, (f64, f64)) {
        self.gauss[(m * self.fine + i) * self.per_piece + q]
    }
}

/// ψ of fine node i of panel m.
fn fine_node(layout: &SliceLayout, m: usize, i: usize) -> f64 {
    let dpsi = layout.panel_width();
    m as f64 * dpsi + dpsi * i as f64 / layout.fine as f64
}

/// (sin ψ, cos ψ) from those of a `near` ψ0 ≤ ψ at most a fine cell (0.35°) before it, by the
/// angle sum with the series of the small difference (to δ⁷ and δ⁸, whose next terms are below
/// 1e-22 for δ < 0.01): within an ulp or two of `sin_cos`, whose calls for these points were
/// 6 % of the build's instructions (docs/method.md, "The build on the host, again").
fn sin_cos_near(psi: f64, near: (f64, (f64, f64))) -> (f64, f64) {
    let (psi0, (s0, c0)) = near;
    let d = psi - psi0;
    debug_assert!(d.abs() < 0.01, "ψ {psi} is {d} from the point it is taken from");
    let z = d * d;
    let sin_d = d * (1.0 - z / 6.0 * (1.0 - z / 20.0 * (1.0 - z / 42.0)));
    let cos_d = 1.0 - z / 2.0 * (1.0 - z / 12.0 * (1.0 - z / 30.0 * (1.0 - z / 56.0)));
    (s0 * cos_d + c0 * sin_d, c0 * cos_d - s0 * sin_d)
}

/// The Gauss–Legendre point at `x` ∈ [-1, 1] on [u0, u1].
fn gauss_point(u0: f64, u1: f64, x: f64) -> f64 {
    0.5 * (u0 + u1) + 0.5 * (u1 - u0) * x
}

/// The moments of the web (continued past its edges) along the slice at φ; `points` is
/// `ArcPoints::new(layout)`.
pub fn slice_intensity(
    profile: &Profile,
    light: &LightFrame,
    frame: &SliceFrame,
    layout: &SliceLayout,
    points: &ArcPoints,
    phi: f64,
) -> SliceData {
    let (m_count, fine) = (layout.panels, layout.fine);
    let dpsi = layout.panel_width();
    let (gx, gw) = gauss_legendre(SLICE_GAUSS_POINTS);
    let f = frame.slice_direction(phi);
    // The light's frame is linear: ω(ψ) = cos ψ e + sin ψ f there from e and f there.
    let (e_local, f_local) = (light.to_local(frame.e), light.to_local(f));
    let local = |(sin, cos): (f64, f64)| add(scale(e_local, cos), scale(f_local, sin));
    // Within the edges where I may step: a dark edge (the light fading to 0, as at a trimmed
    // web's end) is no edge for the tables, so the refinement treats the light there as inside.
    let dark = profile.dark_sides();
    // Past the slice's own crossings of the edges where the light may step, the edge cell's
    // slope is carried over CARRY_DEG of the arc (Profile::extended_with_carry).
    // ω(ψ) = cos ψ e + sin ψ f is the arc of `arc_crossings` and `edge_crossings_by_kind` with
    // v = -e, ĥ = -f, θ = ψ - π/2.
    let (arc_v, arc_h) = (scale(e_local, -1.0), scale(f_local, -1.0));
    let stepping: Vec<f64> =
        profile.edge_crossings_by_kind(arc_v, arc_h, -0.5 * PI, 0.5 * PI).0.into_iter().map(|t| t + 0.5 * PI).collect();
    // Along the slice the web's cell changes only at a crossing: each look-up starts from the
    // last one's cell.
    let mut cursor = WebCursor::default();
    // The arc's stretches between its crossings of the lines where the continued web may start
    // or stop being 0 and outside (`Profile::fade_crossings`), and whether it is so throughout
    // each (`Profile::is_beyond_fade` at its middle). There a look-up is (0, outside) and is
    // not made: on the headlamp pair, three fifths of the fine nodes. (Its stretch was searched
    // for each point at first, a third of this function's own time.)
    let cuts = profile.fade_crossings(arc_v, arc_h, -0.5 * PI, 0.5 * PI, FADE_DEG).into_iter().map(|t| t + 0.5 * PI).collect();
    let mut beyond = Stretches::new(cuts, PI, |mid| profile.is_beyond_fade(local(mid.sin_cos()), FADE_DEG, dark));
    let mut at = |(psi, sin_cos): (f64, (f64, f64))| {
        if beyond.hold_at(psi) {
            return (0.0, false);
        }
        let t = (stepping.iter().map(|&c| (psi - c).abs()).fold(f64::INFINITY, f64::min) / CARRY_DEG.to_radians()).min(1.0);
        // A smoothstep: 1 with zero slope at the crossing, 0 from CARRY_DEG on.
        profile.extended_with_carry_near(local(sin_cos), FADE_DEG, dark, (1.0 - t) * (1.0 - t) * (1.0 + 2.0 * t), &mut cursor)
    };
    let breaks: Vec<f64> = profile.arc_crossings(arc_v, arc_h, -0.5 * PI, 0.5 * PI).into_iter().map(|t| t + 0.5 * PI).collect();
    let mut mu = vec![0.0; m_count * MOMENTS];
    let mut fine_values = vec![0.0; m_count * (fine + 1) * FINE_VALUES];
    let mut inside = vec![0u8; m_count * fine];
    let mut next_break = 0;
    // (I, inside the measured web) at the last node: each node is looked up once.
    let mut at_lo = at(points.node(0, 0));
    // The fine cell's pieces between crossings (one buffer for the slice).
    let mut edges: Vec<f64> = Vec::new();
    for m in 0..m_count {
        let start = m as f64 * dpsi;
        let mut running = [0.0; MOMENTS];
        let node = |i: usize| points.node(m, i).0;
        let store = |fv: &mut Vec<f64>, i: usize, running: &[f64; MOMENTS], value: f64| {
            let at = (m * (fine + 1) + i) * FINE_VALUES;
            fv[at..at + MOMENTS].copy_from_slice(running);
            fv[at + MOMENTS] = value;
        };
        store(&mut fine_values, 0, &running, at_lo.0);
        for i in 0..fine {
            let (lo, hi) = (node(i), node(i + 1));
            while next_break < breaks.len() && breaks[next_break] <= lo {
                next_break += 1;
            }
            edges.clear();
            edges.push(lo);
            let mut b = next_break;
            while b < breaks.len() && breaks[b] < hi {
                edges.push(breaks[b]);
                b += 1;
            }
            edges.push(hi);
            let (start_at, end_at) = (at_lo, at(points.node(m, i + 1)));
            at_lo = end_at;
            // Beyond the continued web at both ends, and no web line between (or only lines
            // outside the measured web: both ends outside it and no edge where the light may
            // step between, so that the cell lies wholly outside): nothing to integrate. The
            // second kind was a quarter of the headlamp pair's look-ups, all of them 0 (counted;
            // past the fade the continued web is 0 whatever lines cross it). (What the tables
            // hold outside the measured web cancels from every difference a ray takes, since
            // rays are cut at the web's edges.)
            let outside = || !start_at.1 && !end_at.1 && !stepping.iter().any(|&c| c > lo && c < hi);
            if start_at.0 == 0.0 && end_at.0 == 0.0 && (edges.len() == 2 || outside()) {
                store(&mut fine_values, i + 1, &running, 0.0);
                continue;
            }
            // Between crossings the web is bilinear and I smooth along the arc (a fine cell is
            // 0.35°), so a few Gauss–Legendre points integrate it; they and the cell's ends tell
            // whether it lies inside the measured web.
            let (mut all_in, mut any_in) = (start_at.1 && end_at.1, start_at.1 || end_at.1);
            let unbroken = edges.len() == 2;
            for w in edges.windows(2) {
                let (u0, u1) = (w[0], w[1]);
                for q in 0..gx.len() {
                    let point = if unbroken {
                        points.gauss(m, i, q)
                    } else {
                        let psi = gauss_point(u0, u1, gx[q]);
                        (psi, sin_cos_near(psi, points.node(m, i)))
                    };
                    let psi = point.0;
                    let (value, inside) = at(point);
                    all_in &= inside;
                    any_in |= inside;
                    let weight = 0.5 * (u1 - u0) * gw[q] * value;
                    let x = 2.0 * (psi - start) / dpsi - 1.0;
                    for (l, r) in running.iter_mut().enumerate() {
                        *r += weight * legendre(l, x);
                    }
                }
            }
            inside[m * fine + i] = match (all_in, any_in) {
                (true, _) => 1,
                (false, false) => 0,
                _ => 2,
            };
            store(&mut fine_values, i + 1, &running, end_at.0);
        }
        mu[m * MOMENTS..(m + 1) * MOMENTS].copy_from_slice(&running);
    }
    (mu, fine_values, inside)
}

/// How far a slice's moments are from the mean of its two neighbours': the largest difference
/// of the integral of I over a fine cell (and of I itself, times a fine step) inside the
/// measured web, relative to its panel's integral (or to a thousandth of the slice's brightest
/// panel). Cells outside the web do not count: rays are cut at the web's edges, and what the
/// tables hold outside cancels from every difference a ray takes.
fn interpolation_error(mid: &SliceData, left: &SliceData, right: &SliceData, layout: &SliceLayout) -> f64 {
    interpolation_error_at(mid, left, right, layout).0
}

/// The same, with where (panel, fine cell) it is largest.
pub fn interpolation_error_at(mid: &SliceData, left: &SliceData, right: &SliceData, layout: &SliceLayout) -> (f64, usize, usize) {
    let (m_count, fine) = (layout.panels, layout.fine);
    let step = layout.panel_width() / fine as f64;
    let brightest = [mid, left, right].iter().flat_map(|d| (0..m_count).map(move |m| d.0[m * MOMENTS].abs())).fold(0.0, f64::max);
    if brightest == 0.0 {
        return (0.0, 0, 0);
    }
    let mut worst = (0.0f64, 0, 0);
    for m in 0..m_count {
        let panel = [mid, left, right].iter().map(|d| d.0[m * MOMENTS].abs()).fold(DIM_PANEL * brightest, f64::max);
        for i in 0..fine {
            let place = mid.2[m * fine + i];
            if place == 0 {
                continue;
            }
            let at = |d: &SliceData, k: usize| d.1[(m * (fine + 1) + k) * FINE_VALUES];
            let value = |d: &SliceData, k: usize| d.1[(m * (fine + 1) + k) * FINE_VALUES + MOMENTS];
            let cell = |d: &SliceData| at(d, i + 1) - at(d, i);
            let d0 = (cell(mid) - 0.5 * (cell(left) + cell(right))).abs();
            // I at the nodes (for the Hermite interpolation) where the cell is wholly inside: at
            // the web's edge the continued web has a kink whose place moves with φ.
            let iv = if place == 1 {
                [i, i + 1].iter().map(|&k| (value(mid, k) - 0.5 * (value(left, k) + value(right, k))).abs()).fold(0.0, f64::max) * step
            } else {
                0.0
            };
            let e = d0.max(iv) / panel;
            if e > worst.0 {
                worst = (e, m, i);
            }
        }
    }
    worst
}

/// Intensity tables of a profile light for a slice frame: the base slices, and the cells
/// between them refined where neighbouring slices do not interpolate; only the base cells
/// that are `needed` (`needed_cells`), the others pointing at one slice of zeros that no ray
/// reads.
pub fn intensity_tables(
    profile: &Profile,
    light: &LightFrame,
    frame: &SliceFrame,
    layout: &SliceLayout,
    needed: &[bool],
) -> IntensityTables {
    let j0 = layout.base_slices;
    let base_phi = |c: usize| 2.0 * PI * c as f64 / j0 as f64;
    let points = ArcPoints::new(layout);
    // A base slice is built where it bounds a needed cell.
    let bounds_needed = |c: usize| needed[c] || needed[(c + j0 - 1) % j0];
    let base: Vec<Option<SliceData>> = (0..j0)
        .into_par_iter()
        .map(|c| bounds_needed(c).then(|| slice_intensity(profile, light, frame, layout, &points, base_phi(c))))
        .collect();
    let base_slice = |c: usize| base[c % j0].clone().expect("the base slices of a needed cell are built");
    // Each base cell: its level and its interior slices (φ, data), in order.
    let cells: Vec<(u32, Vec<(f64, SliceData)>)> = (0..j0)
        .into_par_iter()
        .map(|c| {
            if !needed[c] {
                return (0, Vec::new());
            }
            let (lo, hi) = (base_phi(c), base_phi(c) + 2.0 * PI / j0 as f64);
            let mut level = 0;
            // The slices of the cell at the current level, both ends included.
            let mut current: Vec<(f64, SliceData)> = vec![(lo, base_slice(c)), (hi, base_slice(c + 1))];
            // The previous level's test (the error of the slices that this level added).
            let mut worst_before = f64::INFINITY;
            // Whether the last level's gate stopped the cell with its test near the gate's bound.
            let mut unconverged = false;
            while level < layout.max_level {
                // The last level only where the level before it was still far off: testing
                // every cell that reaches the level before it would cost the build that
                // level's slices again.
                if level + 1 == layout.max_level && worst_before <= layout.last_level_tolerance {
                    unconverged = worst_before > UNCONVERGED_ABOVE;
                    break;
                }
                // In parallel too: a cell that refines deeply would otherwise leave the other
                // cores idle at the build's end.
                let mids: Vec<(f64, SliceData)> = current
                    .par_windows(2)
                    .map(|w| {
                        let phi = 0.5 * (w[0].0 + w[1].0);
                        (phi, slice_intensity(profile, light, frame, layout, &points, phi))
                    })
                    .collect();
                let worst =
                    current.windows(2).zip(&mids).map(|(w, mid)| interpolation_error(&mid.1, &w[0].1, &w[1].1, layout)).fold(0.0, f64::max);
                if worst <= layout.refine_tolerance {
                    break;
                }
                worst_before = worst;
                let mut next = Vec::with_capacity(2 * current.len() - 1);
                for (k, mid) in mids.into_iter().enumerate() {
                    next.push(std::mem::replace(&mut current[k], (0.0, (Vec::new(), Vec::new(), Vec::new()))));
                    next.push(mid);
                }
                next.push(current.pop().expect("the cell's far end"));
                current = next;
                level += 1;
            }
            // Interior slices only: the ends are the base slices.
            // (Moved, not copied: a deep cell's slices are megabytes.)
            current.pop();
            let inner: Vec<(f64, SliceData)> = current.into_iter().skip(1).collect();
            (if unconverged { level | UNCONVERGED_CELL } else { level }, inner)
        })
        .collect();
    let mut out = IntensityTables { phi: Vec::new(), cell_offset: Vec::new(), cell_level: Vec::new(), mu: Vec::new(), fine: Vec::new() };
    // The cells without slices of their own, to be pointed at the slice of zeros.
    let mut unbuilt = Vec::new();
    for ((c, (level, inner)), first) in cells.into_iter().enumerate().zip(base) {
        out.cell_level.push(level);
        out.cell_offset.push(out.phi.len() as u32);
        let Some(first) = first else {
            unbuilt.push(c);
            continue;
        };
        for (phi, (mu, fine, _)) in std::iter::once((base_phi(c), first)).chain(inner) {
            out.phi.push(phi);
            out.mu.extend(mu);
            out.fine.extend(fine);
        }
    }
    if !unbuilt.is_empty() {
        let at = out.phi.len() as u32;
        unbuilt.iter().for_each(|&c| out.cell_offset[c] = at);
        // No φ: it is no slice of the lamp's.
        out.phi.push(f64::NAN);
        out.mu.resize(out.mu.len() + layout.panels * MOMENTS, 0.0);
        out.fine.resize(out.fine.len() + layout.panels * (layout.fine + 1) * FINE_VALUES, 0.0);
    }
    out
}

impl IntensityTables {
    pub fn slices(&self) -> usize {
        self.phi.len()
    }
}

/// A point s of the end table (a Gauss point of the piece before a node, or the node), with
/// what the kernel there needs that does not depend on γ: along the ray γ + ψ = π - s, so
/// cos((γ + ψ)/2) = sin(s/2) and the phase function's angle is π - s. Made once per table, not
/// once per row: the end table's 256 rows of 128 nodes, 17 points each, are nearly all of the
/// kernel's evaluations (the panels' rows 32 × 64 × 16).
struct EndPoint {
    s: f64,
    /// The Gauss weight times half the piece (0 at a node).
    weight: f64,
    sin_half_s: f64,
    phase: f64,
}

/// The end table's points, node by node: each node's Gauss points, then the node.
struct EndPoints(Vec<EndPoint>);

impl EndPoints {
    fn new(phase: &Phase, frame: &SliceFrame, layout: &SliceLayout, gx: &[f64], gw: &[f64]) -> EndPoints {
        let point = |s: f64, weight: f64| EndPoint { s, weight, sin_half_s: (0.5 * s).sin(), phase: phase.eval(-s.cos()) };
        let mut points = Vec::with_capacity(layout.end_nodes * (gx.len() + 1));
        let mut prev = 0.0;
        for i in 0..layout.end_nodes {
            let s = frame.end_s(layout, i);
            points.extend(gx.iter().zip(gw).map(|(&x, &w)| point(gauss_point(prev, s, x), 0.5 * (s - prev) * w)));
            points.push(point(s, 0.0));
            prev = s;
        }
        EndPoints(points)
    }
}

/// Kernel tables for `c = σt r0` and the phase function.
pub fn kernel_tables(phase: &Phase, c: f64, frame: &SliceFrame, layout: &SliceLayout) -> KernelTables {
    let dpsi = layout.panel_width();
    let (gx, gw) = gauss_legendre(16);
    let mut coef = vec![0.0; layout.gammas * layout.panels * MOMENTS];
    let mut end = vec![0.0; layout.end_gammas * layout.end_nodes * END_VALUES];
    coef.par_chunks_mut(layout.panels * MOMENTS).enumerate().for_each(|(k, row)| {
        let gamma = frame.gamma_at(layout, k);
        for m in 0..layout.panels {
            let start = m as f64 * dpsi;
            for q in 0..gx.len() {
                let w = kernel(phase, c, gamma, start + 0.5 * dpsi * (gx[q] + 1.0));
                for l in 0..MOMENTS {
                    row[m * MOMENTS + l] += (2 * l + 1) as f64 / 2.0 * gw[q] * w * legendre(l, gx[q]);
                }
            }
        }
    });
    let points = EndPoints::new(phase, frame, layout, &gx, &gw);
    end.par_chunks_mut(layout.end_nodes * END_VALUES).enumerate().for_each(|(r, row)| {
        let gamma = frame.end_gamma(layout, r);
        let (a, cos_half_gamma) = (c * gamma.sin(), (0.5 * gamma).cos());
        // `kernel` at ψ = π - γ - s, where γ + ψ = π - s.
        let w_at = |p: &EndPoint| {
            let psi = PI - gamma - p.s;
            if gamma + psi >= PI {
                return 0.0;
            }
            (-a * (0.5 * psi).sin() / (p.sin_half_s * cos_half_gamma)).exp() * p.phase
        };
        let (mut acc0, mut acc1, mut acc2) = (0.0, 0.0, 0.0);
        for (i, node) in points.0.chunks_exact(gx.len() + 1).enumerate() {
            for p in &node[..gx.len()] {
                let wq = p.weight * w_at(p);
                acc0 += wq;
                acc1 += wq * p.s;
                acc2 += wq * p.s * p.s;
            }
            row[i * END_VALUES..(i + 1) * END_VALUES].copy_from_slice(&[acc0, w_at(&node[gx.len()]), acc1, acc2]);
        }
    });
    KernelTables { coef, end }
}

/// `N[j][k][m]`: the running integral at each panel's start, from the two kinds of table.
pub fn running_table(intensity: &IntensityTables, kernel: &KernelTables, layout: &SliceLayout) -> Vec<f64> {
    let (m_count, k_count) = (layout.panels, layout.gammas);
    let mut n = vec![0.0; intensity.slices() * k_count * m_count];
    n.par_chunks_mut(k_count * m_count).enumerate().for_each(|(j, out)| {
        for k in 0..k_count {
            let mut sum = 0.0;
            for m in 0..m_count {
                out[k * m_count + m] = sum;
                for l in 0..MOMENTS {
                    sum += kernel.coef[(k * m_count + m) * MOMENTS + l] * intensity.mu[(j * m_count + m) * MOMENTS + l];
                }
            }
        }
    });
    n
}

/// `Ŵ[k][m]`: the same running integral for I = 1 (the kernel's own, as the tables see it).
pub fn kernel_running(kernel: &KernelTables, layout: &SliceLayout) -> Vec<f64> {
    let dpsi = layout.panel_width();
    let mut out = vec![0.0; layout.gammas * layout.panels];
    for k in 0..layout.gammas {
        let mut sum = 0.0;
        for m in 0..layout.panels {
            out[k * layout.panels + m] = sum;
            // ∫ P_0 = 2 (in x), ∫ P_1 = ∫ P_2 = 0: only the constant term integrates.
            sum += kernel.coef[(k * layout.panels + m) * MOMENTS] * dpsi;
        }
    }
    out
}

/// The angle γ of a ray from the lamp's direction, its slice angle φ and the slice's in-plane
/// direction `f`, for a unit view direction `v`.
pub fn ray_slice(frame: &SliceFrame, v: Vec3) -> (f64, f64, Vec3) {
    let gamma = norm(cross(v, frame.e)).atan2(-dot(v, frame.e));
    let along = add(v, scale(frame.e, gamma.cos()));
    let f = if norm(along) > 0.0 { normalize(along) } else { frame.b1 };
    let mut phi = dot(f, frame.b2).atan2(dot(f, frame.b1));
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    (gamma, phi, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_near_a_known_point_is_sin_cos() {
        let layout = SliceLayout::DEFAULT;
        let points = ArcPoints::new(&layout);
        let mut worst: f64 = 0.0;
        for m in 0..layout.panels {
            for i in 0..layout.fine {
                let (lo, hi) = (points.node(m, i).0, points.node(m, i + 1).0);
                for k in 0..=64 {
                    let psi = lo + (hi - lo) * k as f64 / 64.0;
                    let (s, c) = sin_cos_near(psi, points.node(m, i));
                    let (s_exact, c_exact) = psi.sin_cos();
                    worst = worst.max((s - s_exact).abs()).max((c - c_exact).abs());
                }
            }
        }
        assert!(worst < 4.5e-16, "{worst}");
        assert!(worst > 0.0, "the comparison compared something");
    }

    /// The end table from its shared points against `kernel` at every point, for phase
    /// functions from forward to murky and kernels from thin to stiff, γ from 0 (a ray through
    /// the lamp) up.
    #[test]
    fn the_end_table_is_the_kernels_integral() {
        let layout = SliceLayout::DEFAULT;
        let (gx, gw) = gauss_legendre(16);
        for phase in [Phase::Isotropic, Phase::HenyeyGreenstein { g: 0.9 }, Phase::NishitaMurky] {
            for c in [0.0, 0.3, 40.0] {
                for (gamma_lo, gamma_hi) in [(0.0, 1.2), (0.4, 2.9)] {
                    let frame = SliceFrame::new([0.0; 3], [0.0, 0.0, 3.0], [0.0, 1.0, 0.0], gamma_lo, gamma_hi, 0.3);
                    let end = kernel_tables(&phase, c, &frame, &layout).end;
                    for r in 0..layout.end_gammas {
                        let gamma = frame.end_gamma(&layout, r);
                        let w_at = |s: f64| kernel(&phase, c, gamma, PI - gamma - s);
                        let (mut acc, mut prev) = ([0.0; 3], 0.0);
                        for i in 0..layout.end_nodes {
                            let s = frame.end_s(&layout, i);
                            for q in 0..gx.len() {
                                let x = 0.5 * (prev + s) + 0.5 * (s - prev) * gx[q];
                                let wq = 0.5 * (s - prev) * gw[q] * w_at(x);
                                acc = [acc[0] + wq, acc[1] + wq * x, acc[2] + wq * x * x];
                            }
                            let expected = [acc[0], w_at(s), acc[1], acc[2]];
                            let got = &end[(r * layout.end_nodes + i) * END_VALUES..][..END_VALUES];
                            // Near the end `kernel`'s α = γ + (π - γ - s) loses cos(α/2)'s
                            // digits (about 1e-16/s relative in the exponent, -ln w(s) at
                            // most); the table's sin(s/2) does not.
                            let tolerance = 1e-13 + 1e-15 / s.max(1e-300) * (1.0 + expected[1].ln().abs());
                            for v in 0..END_VALUES {
                                let d = (got[v] - expected[v]).abs();
                                // (inf × 0 is NaN, and NaN.max(0) is 0: a zero must then be met exactly.)
                                assert!(
                                    d <= (tolerance * expected[v].abs()).max(0.0) + 1e-300,
                                    "{phase:?} c {c} γ {gamma} s {s} value {v}: {} against {}",
                                    got[v],
                                    expected[v]
                                );
                            }
                            prev = s;
                        }
                    }
                }
            }
        }
    }
}
