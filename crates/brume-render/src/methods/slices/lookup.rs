//! The per-ray evaluation of the slice tables, in f64: the same steps as
//! `shaders/profile_slices.glsl`, so that tests can tell the method's own error (this against
//! the integrator) from the shader's (the GPU against this).

use super::build::{
    kernel, legendre, ray_slice, SliceFrame, SliceLayout, CELL_LEVEL_BITS, END_VALUES, FINE_VALUES, MOMENTS, UNCONVERGED_CELL,
};
use brume_photometry::{LightFrame, Profile};
use brume_tables::vec3::{add, angle, scale, sub, Vec3};
use brume_tables::Phase;
use std::f64::consts::PI;

/// The body is used up to this many γ steps before the ray's end; the rest goes cell by cell.
pub const MARGIN_STEPS: f64 = 8.0;
/// ... and at least this far (radians).
pub const MIN_MARGIN: f64 = 0.02;
/// The body runs on to where the kernel has fallen by e^-NEGLIGIBLE_LOG from its value at the eye
/// when that lies inside the end region (`kernel_end`): ln 10^12, and ln 7.9e6 for the largest
/// ratio of a phase function's values (HG at |g| = 0.99).
pub const NEGLIGIBLE_LOG: f64 = 43.5;
/// A piece shorter than this many fine steps that begins before psi_lim is walked through the
/// web instead: the tables' I over so short a stretch at the web's edge was 0.4 % off (the
/// headlamp pair: 2.8e-3 at one pixel when such pieces were read from the tables). A short
/// piece wholly in the end region is read by the end cells, as accurately as a walk.
pub const SHORT_STEPS: f64 = 3.0;
/// Cells of the end region (`end_cell_edge`), the last read from the web (`direct_cell`). With
/// the last cell fitted from the tables as the others, 8 were needed (6: `headlamps.toml`
/// 7.9e-4, 4: 1.5e-3); with it read from the web, 7 give the same figures (6: the headlamp pair
/// 9.7e-4).
pub const END_CELLS: usize = 7;
/// A ray whose integral from its two neighbouring slices' tables differs by more than this
/// fraction of the larger is walked through the web instead (in any channel). At 0.2 a coarse
/// type A web's slices 16 % apart blended 4e-3 off (`found/end-window.toml`); at 0.1 a
/// floodlight's, 6 % apart where its edge runs almost along them in the end region, 3.5e-3
/// (`tests/scenes/floodlight.toml`; 0.05 costs a scene of high beams about 70 % of its scatter
/// pass: docs/method.md, "A type B floodlight").
pub const DISAGREEMENT: f64 = 0.05;
/// The same for a ray whose body crosses a dark edge: near a grazing crossing, where each
/// slice's light ends moves faster than linearly with φ, and a 1 % gap between the slices put
/// the sharp spot 1 % off (the f64 mirror's worst there: 1.0e-2 at 20 %, 1.2e-3 at 5 %,
/// 6.7e-4 at 2 % and 1 %).
pub const DARK_DISAGREEMENT: f64 = 0.02;
// (DARK_DISAGREEMENT serves also a ray with a short piece read by the end cells: see
// `LampSlices::disagreement`.)
/// A piece that begins past the eye is read from the body in equal parts, each with the
/// kernel's change in γ factored out at its middle (`LampSlices::later_piece`): one part per
/// this much spread of ln(kernel ratio) over the piece (its medium's part,
/// `kernel_exponent_gap`: leaving the phase functions' ratio out changed no figure), ...
pub const LATER_PART_SPREAD: f64 = 0.05;
/// ... and at most this many; a ray that would need more is walked.
pub const LATER_MAX_PARTS: usize = 16;
/// A ray with a piece past the eye where the kernel falls by more than this many e-folds over
/// one panel is walked (`LampSlices::kernel_too_steep`).
pub const STEEP_KERNEL_E_FOLDS: f64 = 1.0;
/// A ray whose weighted mean of I over its piece from the eye differs by more than this fraction
/// of the larger between the two γ rows around it is walked too (`rows_disagree`). 0.03 fixed
/// `found/coarse-sphere.toml` (rows 5 % apart, 1.4e-3 off), but walked 4 times as many of the
/// sharp spot's rays and ran lavapipe out of its loop budget on the unculled city
/// (`tests/culling.rs`); blending the rows' means instead of their numerators and denominators
/// apart fixed it (`interval_parts`).
/// (That is at the default 32 rows: `row_disagreement` scales it with the step between rows.)
pub const ROW_DISAGREEMENT: f64 = 0.1;

/// ROW_DISAGREEMENT for a layout's rows, in proportion to their step: with a far lamp's 64 rows
/// (`SliceLayout::FAR`) the rows around a ray are half as far apart, and so are their means; at
/// 10 % a ray of `found/dense-coarse.toml` that 32 rows walk was read 6.6e-4 off.
pub fn row_disagreement(layout: &SliceLayout) -> f64 {
    ROW_DISAGREEMENT * (SliceLayout::DEFAULT.gammas - 1) as f64 / (layout.gammas - 1) as f64
}

/// One lamp's tables as the GPU holds them (f32), with what the lookup needs besides.
pub struct LampSlices<'a> {
    pub layout: SliceLayout,
    pub frame: SliceFrame,
    pub phase: Phase,
    /// σt r0.
    pub c: f64,
    /// Per base cell: its first slice and its refinement level.
    pub cell_offset: &'a [u32],
    pub cell_level: &'a [u32],
    /// `[j][k][m]`
    pub n: &'a [f32],
    /// `[k][m]`: the same for I = 1.
    pub w_hat: &'a [f32],
    /// `[k][m][l]`
    pub coef: &'a [f32],
    /// `[j][m][i][v]`
    pub fine: &'a [f32],
    /// `[k][i][v]`
    pub end: &'a [f32],
    pub profile: &'a Profile,
    pub light: &'a LightFrame,
    /// σt r0 of the channel with the thinnest fog (the GPU shares one `psi_lim` between channels).
    pub c_min: f64,
}

/// The ψ at which the kernel has fallen by e^-NEGLIGIBLE_LOG from its value at the eye, for a
/// ray at γ with `c = σt r0` (so `a = σt h = c sin γ`): `T(γ + ψ) = T(γ) + L / a` with
/// `T(α) = tan(α/2)`, written without the tangent's pole (π - γ, the ray's end, where the fog is
/// too thin for it to fall so far).
pub fn kernel_end(gamma: f64, c: f64) -> f64 {
    let (s, cos) = gamma.sin_cos();
    let a = c * s;
    2.0 * (a * s + NEGLIGIBLE_LOG * (1.0 + cos)).atan2(a * (1.0 + cos)) - gamma
}

/// 3-point Gauss–Legendre on [0, 1]: the walks' rule on each piece (the shader's CELL_GL).
pub const GL3_X: [f64; 3] = [0.112701665379258, 0.5, 0.887298334620742];
pub const GL3_W: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];

/// An arc [0, end] of ψ cut at `cuts` into stretches, each marked by whether a test holds at
/// its middle: where the cuts are all the places the test may change (the arc's crossings of
/// the web's outer edges for `Profile::is_inside`, of `Profile::fade_crossings` for
/// `Profile::is_beyond_fade`), it holds throughout the stretch, and one test serves all the
/// look-ups there. Asked in nearly ascending order of ψ, it tries the last stretch first.
pub struct Stretches {
    /// Each stretch's far end, ascending to `end`, and whether the test holds in it.
    ends: Vec<(f64, bool)>,
    /// The stretch last found.
    at: usize,
}

impl Stretches {
    /// `cuts` within (0, end), in any order.
    pub fn new(mut cuts: Vec<f64>, end: f64, mut test: impl FnMut(f64) -> bool) -> Stretches {
        cuts.sort_by(f64::total_cmp);
        cuts.push(end);
        let mut lo = 0.0;
        let ends = cuts
            .into_iter()
            .map(|hi| {
                let holds = test(0.5 * (lo + hi));
                lo = hi;
                (hi, holds)
            })
            .collect();
        Stretches { ends, at: 0 }
    }

    /// Whether the test holds at ψ, by its stretch (the first whose far end is at or past ψ):
    /// false on a cut itself, where the caller looks for itself.
    pub fn hold_at(&mut self, psi: f64) -> bool {
        let ends = &self.ends;
        let contains = |k: usize| ends[k].0 >= psi && (k == 0 || ends[k - 1].0 < psi);
        if !contains(self.at) {
            self.at = ends.partition_point(|s| s.0 < psi).min(ends.len() - 1);
        }
        self.ends[self.at].1 && self.ends[self.at].0 != psi
    }

    /// The far end of the last stretch.
    pub fn end(&self) -> f64 {
        self.ends.last().expect("at least one stretch").0
    }
}

/// A view ray seen from a lamp, as the walks through the web cut it: ψ from the eye along the
/// half circle cos ψ e + sin ψ f (e: lamp to eye, unit; f: the ray's direction in its slice).
pub struct WalkedRay<'a> {
    pub profile: &'a Profile,
    pub light: &'a LightFrame,
    pub e: Vec3,
    pub f: Vec3,
    pub gamma: f64,
    /// The eye's distance from the lamp, and the medium's extinction.
    pub r0: f64,
    pub sigma_t: f64,
}

impl WalkedRay<'_> {
    /// The direction at ψ along the half circle, in the light's frame.
    pub fn local_direction(&self, psi: f64) -> Vec3 {
        let (sin, cos) = psi.sin_cos();
        self.direction_from(sin, cos)
    }

    /// The same from ψ's sine and cosine.
    pub fn direction_from(&self, sin: f64, cos: f64) -> Vec3 {
        self.light.to_local(add(scale(self.e, cos), scale(self.f, sin)))
    }

    /// [a, b] cut where the shader's walk cuts it (`shaders/profile_cells.glsl`): at every line
    /// of the web (between two, I is smooth), at the 1/r² peak's tails, at a quarter and at
    /// whole attenuation lengths along the ray (up to 32), and into pieces of at most 0.1 rad
    /// (the shader's CELL_MAX_STEP), ascending.
    pub fn pieces(&self, a: f64, b: f64) -> Vec<(f64, f64)> {
        let local = |w: Vec3| self.light.to_local(w);
        let mut breaks = vec![a, b];
        breaks.extend(
            self.profile
                .arc_crossings(local(scale(self.e, -1.0)), local(scale(self.f, -1.0)), a - 0.5 * PI, b - 0.5 * PI)
                .into_iter()
                .map(|t| t + 0.5 * PI),
        );
        // The 1/r² peak's tails: θ = ±atan 10^k about the closest approach (ψ = π/2 - γ).
        for k in -1..=3 {
            let t = 10f64.powi(k).atan();
            breaks.extend([0.5 * PI - self.gamma - t, 0.5 * PI - self.gamma + t]);
        }
        // Distance u along the ray: u = 1/4 of an attenuation length, then every one up to 32.
        if self.sigma_t > 0.0 {
            let (sg, cg) = self.gamma.sin_cos();
            for u in std::iter::once(0.25).chain((1..=32).map(f64::from)).map(|k| k / self.sigma_t) {
                breaks.push((u * sg).atan2(self.r0 - u * cg));
            }
        }
        breaks.retain(|t| *t >= a && *t <= b);
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        let mut pieces = Vec::new();
        for w in breaks.windows(2) {
            let parts = ((w[1] - w[0]) / 0.1).ceil().max(1.0) as usize;
            let len = (w[1] - w[0]) / parts as f64;
            for q in 0..parts {
                pieces.push((w[0] + len * q as f64, if q + 1 == parts { w[1] } else { w[0] + len * (q + 1) as f64 }));
            }
        }
        pieces
    }
}

/// Where a ray falls in the tables.
#[derive(Clone, Copy)]
struct Place {
    j0: usize,
    j1: usize,
    wj: f64,
    k0: usize,
    wk: f64,
    gamma: f64,
    /// The body is used for ψ ≤ psi_lim.
    psi_lim: f64,
    /// The end table's rows around γ.
    r0: usize,
    wr: f64,
    /// The ray's own slice direction.
    f: Vec3,
    /// Whether its slices lie in a base cell whose refinement did not converge
    /// (`UNCONVERGED_CELL`).
    unconverged: bool,
}

impl LampSlices<'_> {
    fn place(&self, gamma: f64, phi: f64, f: Vec3) -> Place {
        let l = &self.layout;
        let (cell, across) = l.base_cell(phi);
        let parts = 1usize << (self.cell_level[cell] & CELL_LEVEL_BITS);
        let unconverged = self.cell_level[cell] & UNCONVERGED_CELL != 0;
        let fsub = across * parts as f64;
        let sub = (fsub.floor() as usize).min(parts - 1);
        let j0 = self.cell_offset[cell] as usize + sub;
        let j1 = if sub + 1 < parts { j0 + 1 } else { self.cell_offset[(cell + 1) % l.base_slices] as usize };
        let fk = self.frame.gamma_row(l, gamma).clamp(0.0, (l.gammas - 1) as f64);
        let k0 = (fk.floor() as usize).min(l.gammas - 2);
        let gamma_up = self.frame.gamma_at(l, k0 + 1);
        let dg = gamma_up - self.frame.gamma_at(l, k0);
        let mut psi_lim = (PI - gamma_up - (MARGIN_STEPS * dg).max(MIN_MARGIN)).max(0.0);
        // In dense fog the kernel can have died out well before the ray's end: the body runs on to
        // there, rather than leave that stretch to the end cells, whose two γ rows can differ by a
        // factor of 2 or more there (σt h ≫ 1 and a wide step of γ: a lamp behind the eye;
        // `found/dense-behind*.toml`). That point is taken on the ray and on both rows around it
        // (the latest of the three), and the body runs on only where it lies clear of the upper
        // row's end: in thin fog the kernel dies only in the end layer itself, which is what the
        // cells are for. A ray with no body at all is still walked.
        let dies_out = [self.frame.gamma_at(l, k0), gamma, gamma_up].map(|g| kernel_end(g, self.c_min)).into_iter().fold(0.0, f64::max);
        if psi_lim > 0.0 && dies_out > psi_lim && dies_out < PI - gamma_up - MIN_MARGIN {
            psi_lim = dies_out;
        }
        let fr = self.frame.end_row(l, gamma);
        let r0 = (fr.floor() as usize).min(l.end_gammas - 2);
        Place { j0, j1, wj: fsub - sub as f64, k0, wk: fk - k0 as f64, gamma, psi_lim, r0, wr: fr - r0 as f64, f, unconverged }
    }

    fn fine_at(&self, j: usize, m: usize, i: usize, v: usize) -> f64 {
        self.fine[((j * self.layout.panels + m) * (self.layout.fine + 1) + i) * FINE_VALUES + v] as f64
    }

    /// The panel-local running moments of I at ψ in panel m, on slice j (cubic Hermite in the
    /// fine grid: the derivative of moment l is P_l(x) I).
    fn moments_at(&self, j: usize, m: usize, psi: f64) -> [f64; MOMENTS] {
        let l = &self.layout;
        let dpsi = l.panel_width();
        let u = ((psi / dpsi - m as f64) * l.fine as f64).clamp(0.0, l.fine as f64);
        let i = (u.floor() as usize).min(l.fine - 1);
        let t = u - i as f64;
        let step = dpsi / l.fine as f64;
        let x_of = |k: usize| 2.0 * k as f64 / l.fine as f64 - 1.0;
        let (h00, h10, h01, h11) =
            (2.0 * t * t * t - 3.0 * t * t + 1.0, t * t * t - 2.0 * t * t + t, -2.0 * t * t * t + 3.0 * t * t, t * t * t - t * t);
        let (ia, ib) = (self.fine_at(j, m, i, MOMENTS), self.fine_at(j, m, i + 1, MOMENTS));
        let mut out = [0.0; MOMENTS];
        for (k, o) in out.iter_mut().enumerate() {
            let (da, db) = (self.fine_at(j, m, i, k), self.fine_at(j, m, i + 1, k));
            *o = h00 * da + h10 * step * legendre(k, x_of(i)) * ia + h01 * db + h11 * step * legendre(k, x_of(i + 1)) * ib;
        }
        out
    }

    fn moments_lerp(&self, p: &Place, m: usize, psi: f64) -> [f64; MOMENTS] {
        let (a, b) = (self.moments_at(p.j0, m, psi), self.moments_at(p.j1, m, psi));
        [0, 1, 2].map(|k| (1.0 - p.wj) * a[k] + p.wj * b[k])
    }

    fn coef(&self, p: &Place, m: usize, l: usize) -> f64 {
        let at = |k: usize| self.coef[(k * self.layout.panels + m) * MOMENTS + l] as f64;
        (1.0 - p.wk) * at(p.k0) + p.wk * at(p.k0 + 1)
    }

    /// (F, Ŵ) at ψ ≤ psi_lim: the running integral of w I (and of w) from the eye.
    fn body(&self, p: &Place, psi: f64) -> (f64, f64) {
        let l = &self.layout;
        let dpsi = l.panel_width();
        let m = ((psi / dpsi).floor() as usize).min(l.panels - 1);
        let nv = |j: usize, k: usize| self.n[(j * l.gammas + k) * l.panels + m] as f64;
        let table = (1.0 - p.wj) * ((1.0 - p.wk) * nv(p.j0, p.k0) + p.wk * nv(p.j0, p.k0 + 1))
            + p.wj * ((1.0 - p.wk) * nv(p.j1, p.k0) + p.wk * nv(p.j1, p.k0 + 1));
        let what = |k: usize| self.w_hat[k * l.panels + m] as f64;
        let w_table = (1.0 - p.wk) * what(p.k0) + p.wk * what(p.k0 + 1);
        let d = self.moments_lerp(p, m, psi);
        let x = (2.0 * (psi / dpsi - m as f64) - 1.0).clamp(-1.0, 1.0);
        // ∫_{-1}^{x} P_l (times dψ/dx) for I = 1.
        let unit = [x + 1.0, 0.5 * (x * x - 1.0), 0.5 * (x * x * x - x)];
        let (mut f, mut w) = (table, w_table);
        for k in 0..MOMENTS {
            let c = self.coef(p, m, k);
            f += c * d[k];
            w += c * unit[k] * 0.5 * dpsi;
        }
        (f, w)
    }

    /// ∫ I (ψ - centre)^k dψ over [lo, hi], k = 0, 1, 2, panel piece by panel piece.
    fn intensity_over(&self, p: &Place, lo: f64, hi: f64) -> [f64; 3] {
        let dpsi = self.layout.panel_width();
        let hp = 0.5 * dpsi;
        let centre = 0.5 * (lo + hi);
        let mut out = [0.0; 3];
        let mut m = ((lo / dpsi).floor() as usize).min(self.layout.panels - 1);
        loop {
            let start = m as f64 * dpsi;
            let (a, b) = (lo.max(start), hi.min(start + dpsi));
            let (da, db) = (self.moments_lerp(p, m, a), self.moments_lerp(p, m, b));
            let d = [db[0] - da[0], db[1] - da[1], db[2] - da[2]];
            // ψ - centre = dc + hp x, x² = (2 P2 + 1) / 3.
            let dc = start + hp - centre;
            let x2 = (2.0 * d[2] + d[0]) / 3.0;
            out[0] += d[0];
            out[1] += dc * d[0] + hp * d[1];
            out[2] += dc * dc * d[0] + 2.0 * dc * hp * d[1] + hp * hp * x2;
            if start + dpsi >= hi || m + 1 >= self.layout.panels {
                break;
            }
            m += 1;
        }
        out
    }

    /// The end table at s on its two γ rows around the ray: ∫_0^s w s'^k ds', k = 0, 1, 2
    /// (Hermite in s: the derivative of each is w s^k). `end_cell_moments` blends them.
    fn end_at(&self, p: &Place, s: f64) -> [[f64; 3]; 2] {
        let l = &self.layout;
        let n = l.end_nodes;
        let span = self.frame.end_span;
        let u = ((s / span).max(0.0).sqrt() * (n - 1) as f64).min((n - 1) as f64);
        let i = (u.floor() as usize).min(n - 2);
        let (sa, sb) = (self.frame.end_s(l, i), self.frame.end_s(l, i + 1));
        let t = ((s - sa) / (sb - sa)).clamp(0.0, 1.0);
        let step = sb - sa;
        let (h00, h10, h01, h11) =
            (2.0 * t * t * t - 3.0 * t * t + 1.0, t * t * t - 2.0 * t * t + t, -2.0 * t * t * t + 3.0 * t * t, t * t * t - t * t);
        let one = |r: usize| {
            let v = |ii: usize, q: usize| self.end[(r * n + ii) * END_VALUES + q] as f64;
            let column =
                |q: usize, pa: f64, pb: f64| h00 * v(i, q) + h10 * step * v(i, 1) * pa + h01 * v(i + 1, q) + h11 * step * v(i + 1, 1) * pb;
            [column(0, 1.0, 1.0), column(2, sa, sb), column(3, sa * sa, sb * sb)]
        };
        [one(p.r0), one(p.r0 + 1)]
    }

    /// ∫_a^b w I dψ cell by cell (a ≥ psi_lim): the cells of the end region that [a, b] meets
    /// (`end_cell_span`), each cut to [a, b]; the last one (towards infinity) read from the web
    /// (`direct_cell`).
    fn cells(&self, p: &Place, a: f64, b: f64) -> f64 {
        let end = PI - p.gamma;
        let (sa, sb) = (end - a, (end - b).max(0.0));
        let span = end - p.psi_lim;
        let (first, last) = end_cell_span(span, sa, sb);
        let mut total = 0.0;
        let mut prev = (sa, self.end_at(p, sa));
        for c in first..=last {
            let s = if c == last { sb } else { end_cell_edge(span, c + 1) };
            let here = (s, self.end_at(p, s));
            let dw = end_cell_moments(&prev.1, &here.1, p.wr);
            total += if c == END_CELLS - 1 { self.direct_cell(p, end, dw) } else { self.cell(p, end, prev.0, here.0, dw) };
            prev = here;
        }
        total
    }

    /// The ray at `p` as the walk and the last end cell read it: on its own arc, through the web.
    fn walked_ray(&self, p: &Place) -> WalkedRay<'_> {
        let fr = &self.frame;
        WalkedRay { profile: self.profile, light: self.light, e: fr.e, f: p.f, gamma: p.gamma, r0: fr.r0, sigma_t: self.c / fr.r0 }
    }

    /// ∫ w I over the last end cell (towards infinity) by the one-point rule of its kernel's
    /// moments `dw`: all of w's weight at its mean s (exact for I linear in s), I from the web on
    /// the ray's own arc, so the same for both slices. The cell is span/49 wide, mostly narrower
    /// than the tables' fine step, whose I cannot follow the light there: a high beam's sky ray
    /// 7 mm from the lamp, all of whose light lies in the end region, was 3.6 % off in this cell
    /// and 1.5e-3 in all (`found/high-beams-sky.toml`; docs/method.md, "The last end cell read
    /// from the web"). Two nodes (the mean ± the spread, exact for I quadratic) gave the same
    /// figures on every scene at twice the web's look-ups.
    fn direct_cell(&self, p: &Place, end: f64, dw: [f64; 3]) -> f64 {
        if !(dw[0] > 0.0) {
            return 0.0;
        }
        let mean = dw[1] / dw[0];
        let ray = self.walked_ray(p);
        let at = |s: f64| self.profile.at_direction(ray.local_direction(end - s));
        dw[0] * at(mean)
    }

    /// One end cell from s_hi (its near edge) to s_lo (its far edge), with the kernel's moments
    /// over it, dw (`end_cell_moments`): I is fitted by its Legendre expansion to degree 2 (from
    /// its moments), which is integrated exactly against w (from the kernel's moments).
    fn cell(&self, p: &Place, end: f64, s_hi: f64, s_lo: f64, dw: [f64; 3]) -> f64 {
        let (lo, hi) = (end - s_hi, end - s_lo);
        if !(hi > lo) {
            return 0.0;
        }
        let ii = self.intensity_over(p, lo, hi);
        let hl = 0.5 * (hi - lo);
        let sc = 0.5 * (s_hi + s_lo);
        // ψ - centre = sc - s.
        let w0 = dw[0];
        let w1 = sc * dw[0] - dw[1];
        let w2 = sc * sc * dw[0] - 2.0 * sc * dw[1] + dw[2];
        // I ≈ Σ b_l P_l(x), x = (ψ - centre)/hl, b_l = (2l+1)/(2 hl) ∫ I P_l dψ.
        let b0 = ii[0] / (2.0 * hl);
        let b1 = 3.0 * ii[1] / (2.0 * hl * hl);
        let b2 = 5.0 / (2.0 * hl) * (1.5 * ii[2] / (hl * hl) - 0.5 * ii[0]);
        let p2w = 1.5 * w2 / (hl * hl) - 0.5 * w0;
        // A cell much shorter than the fine grid's step carries no shape of I: its higher
        // moments are differences of f32 values that have lost their digits.
        let fine_step = self.layout.panel_width() / self.layout.fine as f64;
        let len = hi - lo;
        let mut total = b0 * w0;
        if len > 0.25 * fine_step {
            total += b1 * w1 / hl;
        }
        if len > fine_step {
            total += b2 * p2w;
        }
        total
    }

    /// ∫_a^b w I dψ on the ray's own arc, walked cell by cell through the web (3-point
    /// Gauss–Legendre on each piece) and cut where the shader's walk cuts
    /// (`shaders/profile_cells.glsl`): at the medium's scales and at most 0.1 rad and one
    /// attenuation length long. For pieces shorter than a fine step of the tables, whose moments
    /// do not resolve them, and for rays whose slices disagree.
    fn walk(&self, p: &Place, a: f64, b: f64) -> f64 {
        let ray = self.walked_ray(p);
        let mut sum = 0.0;
        for (lo, hi) in ray.pieces(a, b) {
            for q in 0..3 {
                let psi = lo + (hi - lo) * GL3_X[q];
                sum +=
                    (hi - lo) * GL3_W[q] * kernel(&self.phase, self.c, p.gamma, psi) * self.profile.at_direction(ray.local_direction(psi));
            }
        }
        sum
    }

    /// Whether the piece [a, b] is walked rather than read from the tables: short with a body
    /// (it begins before psi_lim), or any piece of a ray wholly in the end region.
    fn is_walked(&self, p: &Place, a: f64, b: f64) -> bool {
        p.psi_lim <= 0.0 || (a < p.psi_lim && self.is_short(a, b))
    }

    /// Whether the piece [a, b] is shorter than SHORT_STEPS fine steps.
    fn is_short(&self, a: f64, b: f64) -> bool {
        b - a < SHORT_STEPS * self.layout.panel_width() / self.layout.fine as f64
    }

    /// Whether a dark crossing (`dark`) lies in the end region of the piece [a, b]: there the
    /// light ends (or begins) in a sliver that the end cells' fits misplace, so that part is
    /// walked instead.
    fn walks_its_end(&self, p: &Place, a: f64, b: f64, dark: &[f64]) -> bool {
        dark.iter().any(|&x| x > p.psi_lim.max(a) && x < b)
    }

    /// Where the light of the piece [0, b] from the eye ends: the end of its last part between
    /// dark crossings that lies inside the web (b when it crosses none). The exact weight is
    /// matched to the tables' there: beyond, the kernel has weight but no light.
    fn light_end(&self, p: &Place, b: f64, dark: &[f64]) -> f64 {
        let dir = |psi: f64| self.light.to_local(add(scale(self.frame.e, psi.cos()), scale(p.f, psi.sin())));
        let mut ends = vec![0.0];
        ends.extend(dark.iter().copied().filter(|&x| x > 0.0 && x < b));
        ends.push(b);
        ends.windows(2).filter(|w| self.profile.is_inside(dir(0.5 * (w[0] + w[1])))).map(|w| w[1]).last().unwrap_or(b)
    }

    /// Whether the piece [a, b] is short and wholly in the end region, where the end cells read
    /// it (`is_walked`).
    fn is_short_end_piece(&self, p: &Place, a: f64, b: f64) -> bool {
        a >= p.psi_lim && self.is_short(a, b)
    }

    /// Whether the piece [a, b] has a body (it begins before psi_lim) and is shorter than the
    /// layout's `short_body_panels` (a far lamp's: `SliceLayout::for_extinction`). A far lamp's
    /// kernel weights the start of each arc, and a piece that ends at an edge within a panel of
    /// the eye is read from each slice up to that slice's own crossing: the sliver between the
    /// crossings was 1e-3 of such a ray with its slices 3 % apart
    /// (`found/horizon-cone.toml`).
    fn is_short_body_piece(&self, p: &Place, a: f64, b: f64) -> bool {
        a < p.psi_lim && b - a < self.layout.short_body_panels * self.layout.panel_width()
    }

    /// How far apart the ray's two slices may be before it is walked: DARK_DISAGREEMENT where
    /// they lie in a cell whose refinement did not converge (an oncoming low beam's rays along
    /// its cut-off plane, whose slices 2-5 % apart blended 3.5e-3 off: docs/method.md, "Rays in
    /// cells that did not converge"), where a dark crossing lies in its body (from the eye to
    /// psi_lim), where a piece read (`read`)
    /// is short and wholly in the end region, or where it is a far lamp's short body piece
    /// (`is_short_body_piece`); DISAGREEMENT elsewhere. Such a piece begins at the
    /// ray's crossing of an edge, and each slice's light at its own: the sliver between them is
    /// a large share of so short a piece, and it does not move linearly with φ (a type B
    /// floodlight's beam edge seen past the lamp, `tests/scenes/floodlight.toml`: slices 6 %
    /// apart blended 7.7e-3 off).
    fn disagreement(&self, p: &Place, dark: &[f64], read: &[(f64, f64)]) -> f64 {
        if p.unconverged
            || dark.iter().any(|&x| x > 0.0 && x < p.psi_lim)
            || read.iter().any(|&(a, b)| self.is_short_end_piece(p, a, b) || self.is_short_body_piece(p, a, b))
        {
            DARK_DISAGREEMENT
        } else {
            DISAGREEMENT
        }
    }

    /// Whether the weighted mean of I over the piece from the eye to `b_body` (the body's share
    /// of it, as `interval_parts` takes it) differs between the two γ rows around the ray by
    /// more than `row_disagreement` of the larger. In dense fog (σt h ≫ 1) the kernel's weight
    /// moves along the ray from one row to the next, and the rows' blend does not follow it.
    fn rows_disagree(&self, place: &Place, b_body: f64, dark: &[f64]) -> bool {
        if !(b_body > 0.0) {
            return false;
        }
        match self.row_means(place, b_body, self.light_end(place, b_body, dark)) {
            Some([m0, m1]) => (m0 - m1).abs() > row_disagreement(&self.layout) * m0.abs().max(m1.abs()),
            None => false,
        }
    }

    /// The weighted mean of I over the piece from the eye to `b_body` on each of the two γ rows
    /// around the ray (blended between the slices as `place` says): ∫_0^b_body w I over ∫_0^x w,
    /// x where the light ends (`light_end`). None where either row's weight is not positive.
    fn row_means(&self, place: &Place, b_body: f64, x: f64) -> Option<[f64; 2]> {
        let mean = |wk: f64| {
            let p = Place { wk, ..*place };
            let wx = self.body(&p, x).1;
            (wx > 0.0).then(|| self.body(&p, b_body).0 / wx)
        };
        Some([mean(0.0)?, mean(1.0)?])
    }

    /// How many parts `later_piece` reads the piece past the eye [a, b] in: one per
    /// LATER_PART_SPREAD of the spread of ln(kernel ratio)'s medium part over it (the larger of
    /// the two rows'), or None where that would take more than LATER_MAX_PARTS (the ray is
    /// walked).
    fn later_parts(&self, p: &Place, a: f64, b: f64) -> Option<usize> {
        let l = &self.layout;
        let spread = |g: f64| (kernel_exponent_gap(self.c, p.gamma, g, b) - kernel_exponent_gap(self.c, p.gamma, g, a)).abs();
        let s = spread(self.frame.gamma_at(l, p.k0)).max(spread(self.frame.gamma_at(l, p.k0 + 1)));
        let parts = (s / LATER_PART_SPREAD).ceil().max(1.0);
        (parts <= LATER_MAX_PARTS as f64).then_some(parts as usize)
    }

    /// ∫_a^b w I dψ from the body for a piece that begins past the eye (0 < a < b ≤ psi_lim).
    /// Its two γ rows' integrals are not blended as they are: far along the ray the kernel
    /// changes with γ like e^{-σt h (T(γ + ψ) - T(γ))}, by a quarter or more from one row to
    /// the next (`found/corner-lit.toml`: 7.7e-3 off), and a linear blend misses its curve.
    /// Each row's integral over each of `later_parts` equal parts is first scaled by the ratio
    /// of the ray's kernel to the row's at the part's middle (`kernel_ratio`), which takes that
    /// change out, and then blended.
    fn later_piece(&self, p: &Place, a: f64, b: f64) -> f64 {
        let l = &self.layout;
        let (g0, g1) = (self.frame.gamma_at(l, p.k0), self.frame.gamma_at(l, p.k0 + 1));
        let on_row = |wk: f64, psi: f64| self.body(&Place { wk, ..*p }, psi).0;
        let parts = self.later_parts(p, a, b).unwrap_or(LATER_MAX_PARTS);
        let mut total = 0.0;
        let mut lo = a;
        for q in 1..=parts {
            let hi = if q == parts { b } else { a + (b - a) * q as f64 / parts as f64 };
            let mid = 0.5 * (lo + hi);
            let row0 = (on_row(0.0, hi) - on_row(0.0, lo)) * kernel_ratio(&self.phase, self.c, p.gamma, g0, mid);
            let row1 = (on_row(1.0, hi) - on_row(1.0, lo)) * kernel_ratio(&self.phase, self.c, p.gamma, g1, mid);
            total += (1.0 - p.wk) * row0 + p.wk * row1;
            lo = hi;
        }
        total
    }

    /// Whether the kernel falls by more than STEEP_KERNEL_E_FOLDS over one panel where a piece
    /// past the eye begins (at ψ = a): the rate is σt h (1 + T²) / 2 with T = tan((γ + a) / 2).
    /// There the body's quadratic fit of the kernel in its partial panels, and the kernel ratio
    /// at a part's middle (`later_piece`), no longer follow it: dense fog with a lamp far to
    /// the side (`found/dense-far.toml`, σt = 1: 0.67 off). Such a ray is walked.
    fn kernel_too_steep(&self, gamma: f64, a: f64) -> bool {
        let t = (0.5 * (gamma + a)).tan();
        self.c * gamma.sin() * 0.5 * (1.0 + t * t) * self.layout.panel_width() > STEEP_KERNEL_E_FOLDS
    }

    /// ∫_a^b w I dψ along the ray in two shares, the body's and the end cells' (`exact_w(x)`
    /// giving ∫_0^x w exactly, the tail table); a walked piece is all cells' share.
    fn interval_parts(&self, p: &Place, a: f64, b: f64, dark: &[f64], exact_w: &dyn Fn(f64) -> f64) -> (f64, f64) {
        // Walked as the shader walks it (is_walked).
        if self.is_walked(p, a, b) {
            return (0.0, self.walk(p, a, b));
        }
        let mut out = 0.0;
        let b_body = b.min(p.psi_lim);
        if b_body > a {
            if a == 0.0 {
                // From the eye: the weighted mean of I times the exact weight (both taken where
                // the light ends). The mean is blended between the two γ rows, not its numerator
                // and denominator apart, which would weight each row's mean by its row's weight
                // of the kernel (`found/coarse-sphere.toml`: 1.4e-3 that way, 2.4e-4 this way).
                let x = self.light_end(p, b_body, dark);
                if let Some([m0, m1]) = self.row_means(p, b_body, x) {
                    out += ((1.0 - p.wk) * m0 + p.wk * m1) * exact_w(x);
                } else {
                    let (fb, wx) = (self.body(p, b_body).0, self.body(p, x).1);
                    if wx > 0.0 {
                        out += fb / wx * exact_w(x);
                    }
                }
            } else {
                out += self.later_piece(p, a, b_body);
            }
        }
        // (An end region that a dark edge crosses is walked by the caller.)
        let a_cells = a.max(p.psi_lim);
        let cells = if b > a_cells && !self.walks_its_end(p, a, b, dark) { self.cells(p, a_cells, b) } else { 0.0 };
        (out, cells)
    }

    /// The ray's place in the slices, γ, its pieces (a, b) in ψ between the crossings of the
    /// web's edges where `I` may step, inside them, and its crossings of the dark edges. Tables
    /// read through a dark edge: beyond it the web's continuation is 0, and each of the two
    /// slices around the ray ends its light at its own crossing, so a cut at the ray's (which
    /// lies between theirs) would cut one slice's light short.
    fn inside_pieces(&self, v: Vec3, d: f64, eye: Vec3, lamp: Vec3) -> (Place, f64, Vec<(f64, f64)>, Vec<f64>) {
        let fr = &self.frame;
        let (gamma, phi, f) = ray_slice(fr, v);
        let psi1 = if d.is_finite() {
            let x = sub(add(eye, scale(v, d)), lamp);
            angle(fr.e, x)
        } else {
            PI - gamma
        };
        let place = self.place(gamma, phi, f);
        let dir = |psi: f64| self.light.to_local(add(scale(fr.e, psi.cos()), scale(f, psi.sin())));
        let dark_sides = self.profile.dark_sides();
        let (stepping, dark) = self.profile.edge_crossings_by_kind(
            self.light.to_local(scale(fr.e, -1.0)),
            self.light.to_local(scale(f, -1.0)),
            -0.5 * PI,
            psi1 - 0.5 * PI,
        );
        let mut cuts = vec![0.0];
        cuts.extend(stepping.into_iter().map(|t| t + 0.5 * PI));
        cuts.push(psi1);
        let pieces = cuts
            .windows(2)
            .filter(|w| w[1] > w[0] && self.profile.is_within_stepping_edges(dir(0.5 * (w[0] + w[1])), dark_sides))
            .map(|w| (w[0], w[1]))
            .collect();
        (place, gamma, pieces, dark.into_iter().map(|t| t + 0.5 * PI).collect())
    }

    /// Diagnostics: for each inside piece (a, b) of the ray, psi_lim and the body's and the
    /// cells' shares (unscaled integrals of w I).
    pub fn breakdown(&self, v: Vec3, d: f64, eye: Vec3, lamp: Vec3) -> Vec<(f64, f64, f64, f64, f64)> {
        let (place, gamma, pieces, dark) = self.inside_pieces(v, d, eye, lamp);
        let exact_w = |x: f64| kernel_integral(&self.phase, self.c, gamma, 0.0, x);
        pieces
            .into_iter()
            .map(|(a, b)| {
                let (body, mut cells) = self.interval_parts(&place, a, b, &dark, &exact_w);
                if !self.is_walked(&place, a, b) && self.walks_its_end(&place, a, b, &dark) {
                    cells += self.walk(&place, a.max(place.psi_lim), b);
                }
                (a, b, place.psi_lim, body, cells)
            })
            .collect()
    }

    /// The piece [a, b] read from the tables of one of the ray's two slices alone (`wj` 0: j0,
    /// 1: j1), body and end cells.
    fn on_slice(&self, place: &Place, wj: f64, a: f64, b: f64, dark: &[f64], exact_w: &dyn Fn(f64) -> f64) -> f64 {
        let (body, cells) = self.interval_parts(&Place { wj, ..*place }, a, b, dark, exact_w);
        body + cells
    }

    /// Diagnostics: for each inside piece (a, b), each of the two slices' own reading (body +
    /// cells) and the indices of the slices.
    pub fn slice_readings(&self, v: Vec3, d: f64, eye: Vec3, lamp: Vec3) -> (usize, usize, f64, Vec<(f64, f64, f64, f64)>) {
        let (place, gamma, pieces, dark) = self.inside_pieces(v, d, eye, lamp);
        let exact_w = |x: f64| kernel_integral(&self.phase, self.c, gamma, 0.0, x);
        let out = pieces
            .into_iter()
            .map(|(a, b)| (a, b, self.on_slice(&place, 0.0, a, b, &dark, &exact_w), self.on_slice(&place, 1.0, a, b, &dark, &exact_w)))
            .collect();
        (place.j0, place.j1, place.wj, out)
    }

    /// Airlight per unit `σs · scale` of the lamp at `lamp` for the ray `eye + u v`, u ∈ [0, d]:
    /// `1/h e^{-σt r0} ∫ w I dψ`.
    pub fn airlight(&self, eye: Vec3, v: Vec3, d: f64, lamp: Vec3) -> f64 {
        self.airlight_and_walked(eye, v, d, lamp).0
    }

    /// The same, and whether the ray was walked because its two neighbouring slices disagree.
    /// Every step of the tables is linear in the slices' data, so the interpolated integral is
    /// the blend of the two slices' own (as the shader computes it).
    pub fn airlight_and_walked(&self, eye: Vec3, v: Vec3, d: f64, lamp: Vec3) -> (f64, bool) {
        let (place, gamma, pieces, dark) = self.inside_pieces(v, d, eye, lamp);
        let h = (self.frame.r0 * gamma.sin()).max(1e-12 * self.frame.r0);
        let exact_w = |x: f64| kernel_integral(&self.phase, self.c, gamma, 0.0, x);
        let (walked, read): (Vec<(f64, f64)>, Vec<(f64, f64)>) = pieces.iter().partition(|&&(a, b)| self.is_walked(&place, a, b));
        // The integral read from each of the two slices' tables alone.
        let on_corner = |wj: f64| read.iter().map(|&(a, b)| self.on_slice(&place, wj, a, b, &dark, &exact_w)).sum::<f64>();
        let (from_j0, from_j1) = (on_corner(0.0), on_corner(1.0));
        let slices_disagree = (from_j0 - from_j1).abs() > self.disagreement(&place, &dark, &read) * from_j0.abs().max(from_j1.abs());
        let rows_disagree = read.iter().any(|&(a, b)| a == 0.0 && self.rows_disagree(&place, b.min(place.psi_lim), &dark));
        let steep = read.iter().any(|&(a, b)| {
            let b_body = b.min(place.psi_lim);
            a > 0.0 && b_body > a && (self.kernel_too_steep(gamma, a) || self.later_parts(&place, a, b_body).is_none())
        });
        let disagree = slices_disagree || rows_disagree || steep;
        let total = if disagree {
            pieces.iter().map(|&(a, b)| self.walk(&place, a, b)).sum()
        } else {
            let end_walks: f64 = read
                .iter()
                .filter(|&&(a, b)| self.walks_its_end(&place, a, b, &dark))
                .map(|&(a, b)| self.walk(&place, a.max(place.psi_lim), b))
                .sum();
            walked.iter().map(|&(a, b)| self.walk(&place, a, b)).sum::<f64>() + end_walks + (1.0 - place.wj) * from_j0 + place.wj * from_j1
        };
        (total * (-self.c).exp() / h, disagree)
    }
}

/// Edge `c` (0 ..= END_CELLS) of the end region's cells in s = π - γ - ψ, the distance to the
/// ray's end at infinity: `span` (1 - c/END_CELLS)², from psi_lim (c = 0) to infinity, so the
/// cells are graded towards infinity, where the kernel is steepest. The edges depend on the
/// ray's direction only, not on where it ends (docs/method.md, "The pair's scatter pass taken
/// apart, and two changes").
pub fn end_cell_edge(span: f64, c: usize) -> f64 {
    let f = 1.0 - c as f64 / END_CELLS as f64;
    span * f * f
}

/// The first and last end cells (`end_cell_edge`) that the stretch from s = sa down to s = sb
/// meets, for an end region `span` long (sb <= sa <= span; a stretch within one cell gives one).
pub fn end_cell_span(span: f64, sa: f64, sb: f64) -> (usize, usize) {
    let n = END_CELLS as f64;
    let u = |s: f64| n * (1.0 - (s / span).clamp(0.0, 1.0).sqrt());
    let first = (u(sa).floor().max(0.0) as usize).min(END_CELLS - 1);
    let last = ((u(sb).ceil() as usize).saturating_sub(1)).clamp(first, END_CELLS - 1);
    (first, last)
}

/// The kernel's moments ∫ w s^k ds over one end cell, from the end table's running integrals at
/// its near and far edges on the two γ rows around the ray, blended with weight `wr`. Near the
/// ray's end the kernel changes with γ like an exponential, by 10 % or more from one row to the
/// next, and a linear blend of the rows was 1e-3 high (`found/end-window.toml`): the cell's
/// weight ∫ w is blended geometrically, and its higher moments keep the linear blend's shape
/// (scaled by the same factor). Where either row's weight is not positive (underflow, f32
/// noise) the blend stays linear.
pub fn end_cell_moments(near: &[[f64; 3]; 2], far: &[[f64; 3]; 2], wr: f64) -> [f64; 3] {
    let row = |r: usize| [0, 1, 2].map(|k| near[r][k] - far[r][k]);
    let (a, b) = (row(0), row(1));
    let linear = [0, 1, 2].map(|k| (1.0 - wr) * a[k] + wr * b[k]);
    if !(a[0] > 0.0 && b[0] > 0.0 && linear[0] > 0.0) {
        return linear;
    }
    let geometric = a[0] * (wr * (b[0] / a[0]).ln()).exp();
    linear.map(|x| x * (geometric / linear[0]))
}

/// w(ψ; γ) / w(ψ; γ_row) for `c = σt r0` (`kernel`), with the exponents' difference taken
/// before the exponential, so that a kernel that underflows on its own still gives its ratio,
/// and held within ±60, so that the ratio times the largest ratio of a phase function's values
/// stays finite in f32. Both angles' ends lie past ψ (γ + ψ < π, as in the body).
pub fn kernel_ratio(phase: &Phase, c: f64, gamma: f64, gamma_row: f64, psi: f64) -> f64 {
    kernel_exponent_gap(c, gamma, gamma_row, psi).exp() * phase.eval((gamma + psi).cos()) / phase.eval((gamma_row + psi).cos())
}

/// ln of the medium's part of `kernel_ratio` (the phase functions' ratio left out), held within
/// ±60: c (e(γ_row) - e(γ)) with e(g) = σt h (T(g + ψ) - T(g)) / c, written without cancellation.
pub fn kernel_exponent_gap(c: f64, gamma: f64, gamma_row: f64, psi: f64) -> f64 {
    let exponent = |g: f64| g.sin() * (0.5 * psi).sin() / ((0.5 * (g + psi)).cos() * (0.5 * g).cos());
    (c * (exponent(gamma_row) - exponent(gamma))).clamp(-60.0, 60.0)
}

/// ∫_a^b w(ψ; γ) dψ by 64 panels of 16-point Gauss–Legendre (the mirror's stand-in for the
/// tail table the shader uses).
pub fn kernel_integral(phase: &Phase, c: f64, gamma: f64, a: f64, b: f64) -> f64 {
    let (gx, gw) = brume_tables::paper::gauss_legendre(16);
    let n = 64;
    let mut sum = 0.0;
    for i in 0..n {
        let (lo, hi) = (a + (b - a) * i as f64 / n as f64, a + (b - a) * (i + 1) as f64 / n as f64);
        for q in 0..gx.len() {
            sum += 0.5 * (hi - lo) * gw[q] * kernel(phase, c, gamma, 0.5 * (lo + hi) + 0.5 * (hi - lo) * gx[q]);
        }
    }
    sum
}
