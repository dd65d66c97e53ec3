//! Pixel records: for a profile lamp fixed to the camera (the ego car's headlamps), each
//! pixel's running integral of the airlight along its ray, from the eye to infinity, kept at a
//! few knots. Every view ray of such a lamp is the same in every frame; only where it ends
//! changes. A frame then reads the airlight at the ray's end by one cubic Hermite between the
//! two knots around it (`shaders/pixel_records.glsl`), in place of the slice tables' pieces,
//! crossings and end cells (docs/method.md, "Pixel records for lamps fixed to the camera").
//!
//! Built here in f64, once per pose, on a thread of its own (`Records`: no frame waits for it;
//! the slice tables serve the lamp until it is done). The ray is walked through the web as the
//! integrator and the shader's cell walk cut it (the web's lines, the medium's scales, at most
//! 0.1 rad), each piece by 3-point Gauss–Legendre, halved while the cubic across it misreads
//! its middle, the pieces outside the measured web skipped; then knots are kept greedily, a
//! stretch growing while the cubic through its two ends reads the running integral at every
//! piece end and middle inside it to `TOLERANCE` (docs/method.md, "The builds on the host, a
//! third time").

use crate::camera::CameraBasis;
use crate::methods::slices::lookup::{Stretches, WalkedRay, GL3_W, GL3_X};
use crate::methods::slices::PoseKey;
use brume_photometry::{LightFrame, Profile, WebCursor};
use brume_tables::vec3::{add, cross, dot, norm, normalize, scale, sub, Vec3};
use brume_tables::Phase;
use rayon::prelude::*;
use std::cell::Cell;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The most the cubic between two knots may be off the walked running integral, relative to
/// it, at any piece end or middle between them (with the floor below). The GPU tests hold
/// the whole pixel to 1e-3; this leaves the rest to f32 and to the walk's own error.
pub const TOLERANCE: f64 = 2e-4;
/// ... where the running integral is above this fraction of the ray's whole (below it, that
/// fraction times TOLERANCE absolute): a pixel whose airlight is 1e-9 of its ray's whole is
/// far below the 1e-6 of an image's largest that a comparison counts.
pub const FLOOR: f64 = 1e-9;
/// The most halvings of one piece (a piece that still misreads after them is kept as it is).
const MAX_HALVINGS: u32 = 12;

/// One knot: ψ, the running integral G up to it (the airlight per unit σs and intensity
/// scale), and its slope dG/dψ just before and just after it (the light may step at the web's
/// edge).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knot {
    pub psi: f64,
    pub g: f64,
    pub left: f64,
    pub right: f64,
}

/// The cubic Hermite between knots `a` and `b` at ψ (clamped to them).
pub fn hermite(a: &Knot, b: &Knot, psi: f64) -> f64 {
    let h = b.psi - a.psi;
    if h <= 0.0 {
        return b.g;
    }
    let t = ((psi - a.psi) / h).clamp(0.0, 1.0);
    let h00 = (2.0 * t - 3.0) * t * t + 1.0;
    let h10 = ((t - 2.0) * t + 1.0) * t;
    let h01 = (3.0 - 2.0 * t) * t * t;
    let h11 = (t - 1.0) * t * t;
    h00 * a.g + h10 * h * a.right + h01 * b.g + h11 * h * b.left
}

/// The running integral at ψ read from a ray's knots (ascending, the first at ψ = 0).
pub fn read(knots: &[Knot], psi: f64) -> f64 {
    if knots.len() < 2 {
        return knots.first().map_or(0.0, |k| k.g);
    }
    let at = knots.partition_point(|k| k.psi <= psi).clamp(1, knots.len() - 1);
    hermite(&knots[at - 1], &knots[at], psi)
}

/// One view ray seen from one lamp: ψ from the eye (0) to infinity (π - γ), as the walk cuts
/// it, in a medium of this phase function.
pub struct RayFromLamp<'a> {
    pub walked: WalkedRay<'a>,
    pub phase: Phase,
    /// Where the walk's last look-up of the web found its cell: the next one searches from
    /// there (a fresh search was a sixth of the records' build).
    cursor: Cell<WebCursor>,
    /// The ray's own constants of the kernel (`RayKernel`).
    kernel: RayKernel,
    /// e^{-σt r0} / h, h the lamp's distance from the ray's line.
    scale: f64,
}

/// `kernel` along one ray (γ fixed), from one `sin_cos` of ψ/2 per point: the direction's
/// sin ψ and cos ψ by the double angle, and α = γ + ψ's by the angle sum with γ's, made once.
/// `kernel` takes five sines and cosines per point, a third of the records' build by `perf`;
/// the values agree to rounding (a test below).
#[derive(Clone, Copy, Debug)]
struct RayKernel {
    /// σt r0 sin γ: the exponent's rate.
    rate: f64,
    /// γ, and its half's and its own sin and cos.
    angle: f64,
    half_gamma: (f64, f64),
    gamma: (f64, f64),
}

/// A piece [a, b] of a ray waiting to be walked: how often it was halved, and its slopes just
/// after a and just before b where they are already known.
struct PieceToWalk {
    a: f64,
    b: f64,
    depth: u32,
    known_right: Option<f64>,
    known_left: Option<f64>,
}

/// A point of a ray: sin ψ, cos ψ, and the kernel there (`RayKernel::at`).
struct RayPoint {
    sin: f64,
    cos: f64,
    kernel: f64,
}

impl RayKernel {
    fn new(c: f64, gamma: f64) -> RayKernel {
        RayKernel { rate: c * gamma.sin(), angle: gamma, half_gamma: (0.5 * gamma).sin_cos(), gamma: gamma.sin_cos() }
    }

    /// `kernel(phase, c, γ, ψ)` and ψ's sin and cos.
    fn at(&self, phase: &Phase, psi: f64) -> RayPoint {
        let (sh, ch) = (0.5 * psi).sin_cos();
        let (sin, cos) = (2.0 * sh * ch, 1.0 - 2.0 * sh * sh);
        let (sg2, cg2) = self.half_gamma;
        // cos((γ + ψ)/2): 0 (or below, in rounding) at the ray's end, where the kernel is 0.
        let half_alpha_cos = cg2 * ch - sg2 * sh;
        let kernel = if self.angle + psi >= PI || !(half_alpha_cos > 0.0) {
            0.0
        } else {
            let (sg, cg) = self.gamma;
            // T(γ + ψ) - T(γ) without cancellation, as `kernel`.
            let dt = sh / (half_alpha_cos * cg2);
            (-self.rate * dt).exp() * phase.eval(cg * cos - sg * sin)
        };
        RayPoint { sin, cos, kernel }
    }
}

impl<'a> RayFromLamp<'a> {
    /// The ray from `eye` along unit `v`, seen from the lamp at `lamp`.
    pub fn new(profile: &'a Profile, frame: &'a LightFrame, phase: Phase, sigma_t: f64, eye: Vec3, lamp: Vec3, v: Vec3) -> Self {
        let to_eye = sub(eye, lamp);
        let r0 = norm(to_eye);
        let e = scale(to_eye, 1.0 / r0);
        let gamma = norm(cross(v, e)).atan2(-dot(v, e));
        let along = add(v, scale(e, gamma.cos()));
        // A ray along e has no slice of its own: any direction perpendicular to e serves.
        let f = if norm(along) > 0.0 {
            normalize(along)
        } else {
            normalize(cross(e, if e[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] }))
        };
        let kernel = RayKernel::new(sigma_t * r0, gamma);
        let h = (r0 * gamma.sin()).max(1e-12 * r0);
        let scale = (-sigma_t * r0).exp() / h;
        RayFromLamp { walked: WalkedRay { profile, light: frame, e, f, gamma, r0, sigma_t }, phase, cursor: Cell::default(), kernel, scale }
    }

    /// ψ at distance `d` along the ray (infinity: π - γ).
    pub fn psi_at(&self, d: f64) -> f64 {
        if !d.is_finite() {
            return PI - self.walked.gamma;
        }
        let (s, c) = self.walked.gamma.sin_cos();
        (d * s).atan2(self.walked.r0 - d * c)
    }

    /// dG/dψ: the kernel times I, times e^{-σt r0} / h.
    pub fn slope(&self, psi: f64) -> f64 {
        let point = self.kernel.at(&self.phase, psi);
        if point.kernel == 0.0 {
            return 0.0;
        }
        self.scale * point.kernel * self.intensity(&point)
    }

    /// I at a point of the ray.
    fn intensity(&self, point: &RayPoint) -> f64 {
        let direction = self.walked.direction_from(point.sin, point.cos);
        let mut cursor = self.cursor.get();
        let out = self.walked.profile.at_direction_near(direction, &mut cursor);
        self.cursor.set(cursor);
        out
    }

    /// The ray's stretches between its crossings of the web's outer edges, and which of them are
    /// dark (outside the measured web, where I = 0). Between two crossings the arc is wholly
    /// inside or wholly outside (`Profile::edge_crossings`), so one look-up tells for each
    /// stretch: where each of the walk's pieces (a ray of a low beam has about 180, over half
    /// of them dark) was looked up on its own.
    fn dark_stretches(&self, end: f64) -> Stretches {
        let w = &self.walked;
        let local = |v: Vec3| w.light.to_local(scale(v, -1.0));
        let mut cuts: Vec<f64> =
            w.profile.edge_crossings(local(w.e), local(w.f), -0.5 * PI, end - 0.5 * PI).into_iter().map(|t| t + 0.5 * PI).collect();
        cuts.retain(|&t| t > 0.0 && t < end);
        Stretches::new(cuts, end, |mid| !w.profile.is_inside(w.local_direction(mid)))
    }

    /// ∫ slope over [a, b] by 3-point Gauss–Legendre.
    fn gauss(&self, a: f64, b: f64) -> f64 {
        (0..3).map(|q| GL3_W[q] * self.slope(a + (b - a) * GL3_X[q])).sum::<f64>() * (b - a)
    }

    /// The walked running integral at every piece end (as knots, with the slopes on each side)
    /// and at every piece's middle.
    pub fn walk(&self) -> (Vec<Knot>, Vec<(f64, f64)>) {
        let end = PI - self.walked.gamma;
        let pieces = self.walked.pieces(0.0, end);
        let mut dark = self.dark_stretches(end);
        let mut ends = vec![Knot { psi: 0.0, g: 0.0, left: 0.0, right: 0.0 }];
        let mut middles = Vec::new();
        let mut total = 0.0;
        let mut stack: Vec<PieceToWalk> =
            pieces.iter().rev().map(|&(a, b)| PieceToWalk { a, b, depth: 0, known_right: None, known_left: None }).collect();
        // The slope just before the last lit piece's end. Where the next piece begins there and
        // is lit too, it is that piece's slope just after its start: both lie inside the
        // measured web, where I is continuous (it steps only at the web's edge, past which a
        // piece is dark, or at the seam of a web of a full turn whose two ends differ: then
        // this is not used), so the two differ by the kernel over 2e-10 of the pieces' lengths.
        let seamless = self.walked.profile.is_seamless();
        let mut last_left: Option<(f64, f64)> = None;
        while let Some(PieceToWalk { a, b, depth, known_right, known_left }) = stack.pop() {
            if b <= a {
                continue;
            }
            let m = 0.5 * (a + b);
            // A piece lies wholly inside one cell of the web or wholly outside it (the breaks
            // hold every line of the web), so its middle's stretch tells whether it is dark.
            if depth == 0 && dark.hold_at(m) {
                middles.push((m, total));
                ends.push(Knot { psi: b, g: total, left: 0.0, right: 0.0 });
                last_left = None;
                continue;
            }
            // The slopes a hair inside the piece (I may step at its ends).
            let eps = 1e-10 * (b - a);
            let right = known_right.or(last_left.filter(|&(at, _)| at == a).map(|(_, s)| s)).unwrap_or_else(|| self.slope(a + eps));
            let left = known_left.unwrap_or_else(|| self.slope(b - eps));
            let to_m = self.gauss(a, m);
            let whole = to_m + self.gauss(m, b);
            let ka = Knot { psi: a, g: total, left: 0.0, right };
            let kb = Knot { psi: b, g: total + whole, left, right: 0.0 };
            let miss = (hermite(&ka, &kb, m) - (total + to_m)).abs();
            if depth < MAX_HALVINGS && miss > 0.25 * TOLERANCE * (total + to_m).abs() {
                stack.push(PieceToWalk { a: m, b, depth: depth + 1, known_right: None, known_left: Some(left) });
                stack.push(PieceToWalk { a, b: m, depth: depth + 1, known_right: Some(right), known_left: None });
                continue;
            }
            ends.last_mut().expect("the first knot is at 0").right = right;
            middles.push((m, total + to_m));
            total += whole;
            ends.push(Knot { psi: b, g: total, left, right: 0.0 });
            last_left = seamless.then_some((b, left));
        }
        (ends, middles)
    }

    /// The ray's knots: the walk's piece ends, thinned greedily to those the cubic needs.
    pub fn knots(&self) -> Vec<Knot> {
        let (ends, middles) = self.walk();
        thin(&ends, &middles)
    }
}

/// Keeps from `ends` (piece ends; `middles[p]` lies inside piece p, between ends p and p + 1)
/// the knots that the cubic between consecutive ones needs to read every end and middle to
/// TOLERANCE (relative, with FLOOR of the whole).
pub fn thin(ends: &[Knot], middles: &[(f64, f64)]) -> Vec<Knot> {
    let whole = ends.last().map_or(0.0, |k| k.g.abs());
    let floor = FLOOR * whole;
    let within = |read: f64, exact: f64| (read - exact).abs() <= TOLERANCE * exact.abs().max(floor);
    // Whether the cubic from end `a` to end `b` reads every end and middle between them.
    let spans = |a: usize, b: usize| {
        let (ka, kb) = (&ends[a], &ends[b]);
        ends[a + 1..b].iter().all(|k| within(hermite(ka, kb, k.psi), k.g))
            && middles[a..b].iter().all(|&(p, g)| within(hermite(ka, kb, p), g))
    };
    let last = ends.len().saturating_sub(1);
    let mut kept = vec![0usize];
    let mut from = 0;
    while from < last {
        // The farthest end the cubic from `from` reaches: doubling the stretch while it holds,
        // then halving the gap to the first that did not (each test reads the whole stretch).
        let (mut good, mut step) = (from + 1, 1);
        let mut bad = loop {
            let next = (from + 2 * step).min(last);
            if next == good || !spans(from, next) {
                break if next == good { last + 1 } else { next };
            }
            good = next;
            step *= 2;
            if good == last {
                break last + 1;
            }
        };
        while bad - good > 1 && bad <= last {
            let mid = (good + bad) / 2;
            if spans(from, mid) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        kept.push(good);
        from = good;
    }
    kept.into_iter().map(|k| ends[k]).collect()
}

/// One lamp's records for every pixel of a camera: `heads[2 p]` the first knot of pixel p
/// (its index in `knots`), `heads[2 p + 1]` its count (0: no light on that ray).
pub struct PixelRecord {
    pub heads: Vec<u32>,
    /// (ψ, G, slope before, slope after) per knot, f32 for the GPU.
    pub knots: Vec<[f32; 4]>,
    /// The most knots of one pixel.
    pub max_count: u32,
    /// How long its build took (host wall clock).
    pub build_seconds: f64,
}

impl PixelRecord {
    pub fn bytes(&self) -> usize {
        self.heads.len() * 4 + self.knots.len() * 16
    }
}

/// The records of the lamp at `lamp` (its profile oriented by `frame`) for every pixel of
/// `camera`, in a grey medium of extinction `sigma_t`.
pub fn build(camera: &CameraBasis, profile: &Profile, frame: &LightFrame, phase: Phase, sigma_t: f64, lamp: Vec3) -> PixelRecord {
    build_unless(camera, profile, frame, phase, sigma_t, lamp, &AtomicBool::new(false))
}

/// The same, given up early (an empty record) once `cancel` is set: a build in the background
/// whose lamp has left its pose.
fn build_unless(
    camera: &CameraBasis,
    profile: &Profile,
    frame: &LightFrame,
    phase: Phase,
    sigma_t: f64,
    lamp: Vec3,
    cancel: &AtomicBool,
) -> PixelRecord {
    let start = std::time::Instant::now();
    let pixels = camera.width as usize * camera.height as usize;
    let rays: Vec<Vec<Knot>> = (0..pixels)
        .into_par_iter()
        .map(|p| {
            if cancel.load(Ordering::Relaxed) {
                return Vec::new();
            }
            let (i, j) = ((p % camera.width as usize) as u32, (p / camera.width as usize) as u32);
            let v = normalize(camera.ray(i, j));
            let knots = RayFromLamp::new(profile, frame, phase, sigma_t, camera.eye, lamp, v).knots();
            // A ray that no light reaches needs no knot.
            if knots.last().is_some_and(|k| k.g > 0.0) {
                knots
            } else {
                Vec::new()
            }
        })
        .collect();
    let mut heads = Vec::with_capacity(2 * pixels);
    let mut knots = Vec::new();
    let mut max_count = 0;
    for ray in rays {
        heads.extend([knots.len() as u32, ray.len() as u32]);
        max_count = max_count.max(ray.len() as u32);
        knots.extend(ray.iter().map(|k| [k.psi as f32, k.g as f32, k.left as f32, k.right as f32]));
    }
    PixelRecord { heads, knots, max_count, build_seconds: start.elapsed().as_secs_f64() }
}

/// What a lamp's record is built from, owned, for a build on another thread.
pub struct RecordInputs {
    pub camera: CameraBasis,
    pub profile: Arc<Profile>,
    pub frame: LightFrame,
    pub phase: Phase,
    pub sigma_t: f64,
    pub lamp: Vec3,
}

/// A record being built on a thread of its own.
struct Pending {
    key: PoseKey,
    handle: std::thread::JoinHandle<PixelRecord>,
    cancel: Arc<AtomicBool>,
    /// Whether this frame asked for it (one not asked for is given up at the frame's end).
    asked: bool,
}

/// The records of a renderer's lamps fixed to the camera, kept by pose from frame to frame,
/// and this frame's records packed for the GPU.
pub(super) struct Records {
    /// This frame's records by pose (the last frame's while a frame is prepared).
    cache: Vec<(PoseKey, Arc<PixelRecord>)>,
    next: Vec<(PoseKey, Arc<PixelRecord>)>,
    /// Records being built in the background, by pose: the slice tables serve their lamps
    /// until they are done (`for_lamp`), so no frame waits seconds for one.
    pending: Vec<Pending>,
    /// The last packed set (its records' Arcs, so that an address is never a freed record's),
    /// and its two buffers: not packed, nor written to the device, again while it is the same.
    packed: Option<(Vec<Arc<PixelRecord>>, Arc<Vec<u8>>, Arc<Vec<u8>>)>,
    /// Builds finished since the last frame's count (`take_built`), and the longest's seconds.
    built: usize,
    build_seconds: f64,
}

impl Drop for Records {
    /// Builds still running are given up and waited for (each stops within a pixel's walk), so
    /// that none outlives the renderer.
    fn drop(&mut self) {
        for p in &self.pending {
            p.cancel.store(true, Ordering::Relaxed);
        }
        for p in self.pending.drain(..) {
            let _ = p.handle.join();
        }
    }
}

/// The two zero knots that end `pixel_knots`: a ray without light (no knots of its own, its
/// first at the next ray's) reads two knots in the buffer, whichever ray's, and gives 0.
const END_KNOTS: usize = 2;

impl Records {
    pub fn new() -> Records {
        Records { cache: Vec::new(), next: Vec::new(), pending: Vec::new(), packed: None, built: 0, build_seconds: 0.0 }
    }

    /// The record of the lamp at pose `key` for this frame: kept from the last frame, one this
    /// frame already has, or one whose build in the background has finished. Where the lamp is
    /// `fixed` (it held this pose against the camera in the last frame too) and has none, its
    /// build starts on a thread of its own; until it is done the lamp has no record (`None`:
    /// the slice tables serve it).
    pub fn for_lamp(&mut self, key: PoseKey, fixed: bool, inputs: impl FnOnce() -> RecordInputs) -> Option<Arc<PixelRecord>> {
        if let Some(r) = self.next.iter().chain(&self.cache).find(|(k, _)| k.matches(&key)).map(|(_, r)| r.clone()) {
            if !self.next.iter().any(|(k, _)| k.matches(&key)) {
                self.next.push((key, r.clone()));
            }
            return Some(r);
        }
        if let Some(at) = self.pending.iter().position(|p| p.key.matches(&key)) {
            if !self.pending[at].handle.is_finished() {
                self.pending[at].asked = true;
                return None;
            }
            let done = self.pending.swap_remove(at);
            let record = self.finished(done);
            self.next.push((key, record.clone()));
            return Some(record);
        }
        if fixed {
            let inputs = inputs();
            let cancel = Arc::new(AtomicBool::new(false));
            let flag = cancel.clone();
            let handle = std::thread::spawn(move || {
                let i = inputs;
                build_unless(&i.camera, &i.profile, &i.frame, i.phase, i.sigma_t, i.lamp, &flag)
            });
            self.pending.push(Pending { key, handle, cancel, asked: true });
        }
        None
    }

    /// Ends the frame's requests: the records not asked for are dropped, and the builds not
    /// asked for are given up.
    pub fn end_frame(&mut self) {
        self.cache = std::mem::take(&mut self.next);
        for p in self.pending.iter().filter(|p| !p.asked) {
            p.cancel.store(true, Ordering::Relaxed);
        }
        self.pending.retain(|p| p.asked);
        for p in &mut self.pending {
            p.asked = false;
        }
    }

    /// Waits for the builds in the background: the next frame reads their lamps from them.
    pub fn wait(&mut self) {
        for p in std::mem::take(&mut self.pending) {
            let key = p.key.clone();
            let record = self.finished(p);
            self.cache.push((key, record));
        }
    }

    /// A finished build's record, counted.
    fn finished(&mut self, p: Pending) -> Arc<PixelRecord> {
        let record = p.handle.join().expect("a pixel record's build does not panic");
        self.built += 1;
        self.build_seconds = self.build_seconds.max(record.build_seconds);
        Arc::new(record)
    }

    /// The builds finished since the last call, and the longest's seconds (they run at once,
    /// sharing the host's cores).
    pub fn take_built(&mut self) -> (usize, f64) {
        let out = (self.built, self.build_seconds);
        (self.built, self.build_seconds) = (0, 0.0);
        out
    }

    /// Builds still running.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// The bytes of this frame's records.
    pub fn bytes(&self) -> usize {
        self.cache.iter().map(|(_, r)| r.bytes()).sum()
    }

    /// Packs the lamps' records (each distinct one once): per lamp, where its heads begin in
    /// `pixel_heads` (NO_PIXEL_RECORD without one), and the two buffers.
    pub fn pack(&mut self, per_lamp: &[Option<Arc<PixelRecord>>]) -> (Vec<u32>, Arc<Vec<u8>>, Arc<Vec<u8>>) {
        let mut distinct: Vec<Arc<PixelRecord>> = Vec::new();
        let mut at = Vec::with_capacity(per_lamp.len());
        for r in per_lamp {
            at.push(r.as_ref().map(|r| match distinct.iter().position(|d| Arc::ptr_eq(d, r)) {
                Some(k) => k,
                None => {
                    distinct.push(r.clone());
                    distinct.len() - 1
                }
            }));
        }
        let heads_at: Vec<u32> = distinct.iter().scan(0u32, |n, r| Some(std::mem::replace(n, *n + r.heads.len() as u32))).collect();
        let offsets = at.iter().map(|k| k.map_or(NO_PIXEL_RECORD, |k| heads_at[k])).collect();
        let same = self
            .packed
            .as_ref()
            .is_some_and(|(p, _, _)| p.len() == distinct.len() && p.iter().zip(&distinct).all(|(a, b)| Arc::ptr_eq(a, b)));
        if !same {
            let mut heads: Vec<u32> = Vec::new();
            let mut knots: Vec<[f32; 4]> = Vec::new();
            for r in &distinct {
                let base = knots.len() as u32;
                heads.extend(r.heads.chunks(2).flat_map(|h| [h[0] + base, h[1]]));
                knots.extend(&r.knots);
            }
            if heads.is_empty() {
                heads.extend([0, 0]);
            }
            knots.extend([[0.0f32; 4]; END_KNOTS]);
            let bytes = |b: &[u8]| Arc::new(b.to_vec());
            self.packed = Some((distinct, bytes(bytemuck::cast_slice(&heads)), bytes(bytemuck::cast_slice(&knots))));
        }
        let (_, heads, knots) = self.packed.as_ref().expect("packed above");
        (offsets, heads.clone(), knots.clone())
    }
}

/// A lamp without a record this frame (`record_heads` of `SliceLampGpu`).
pub const NO_PIXEL_RECORD: u32 = u32::MAX;

/// The first step of the binary search over a pixel's knots for a record whose pixels have at
/// most `max_count` knots: the largest power of two at most the last stretch's index.
pub fn search_steps(max_count: u32) -> u32 {
    let last = max_count.saturating_sub(2);
    if last == 0 {
        0
    } else {
        1 << (31 - last.leading_zeros())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cubic through the knots reads the running integral at any ψ to the tolerance: checked
    /// against adaptive Gauss–Kronrod quadrature of the slope from the eye (cut only at the web's
    /// lines), independent of the walk, at 400 points of each of five rays of a low beam in HG
    /// fog: along the road through the cut-off, across the beam, beside it, and down through the
    /// light under the lamps.
    #[test]
    fn the_knots_read_the_running_integral_anywhere_on_the_ray() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/profiles/lowbeam.ies");
        let profile = Profile::load(&path).expect("lowbeam.ies");
        let frame = LightFrame::new([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]).expect("frame");
        let phase = Phase::HenyeyGreenstein { g: 0.8 };
        let (eye, lamp) = ([1.4, 1.2, 0.0], [1.05, 0.65, -1.8]);
        for v in [[0.0, -0.05, -1.0], [0.1, -0.2, -1.0], [-0.3, 0.02, -1.0], [0.0, -0.3, -1.0], [0.3, -0.1, -1.0]] {
            let ray = RayFromLamp::new(&profile, &frame, phase, 0.03, eye, lamp, normalize(v));
            let knots = ray.knots();
            let whole = knots.last().expect("knots").g;
            assert!(whole > 0.0 && knots.len() < 64, "{v:?}: {} knots, whole {whole:e}", knots.len());
            let end = PI - ray.walked.gamma;
            let local = |w: Vec3| frame.to_local(w);
            let lines: Vec<f64> = profile
                .arc_crossings(local(scale(ray.walked.e, -1.0)), local(scale(ray.walked.f, -1.0)), -0.5 * PI, end - 0.5 * PI)
                .into_iter()
                .map(|t| t + 0.5 * PI)
                .collect();
            let mut worst = 0.0f64;
            for q in 1..=400 {
                let psi = end * q as f64 / 400.0;
                let mut breaks = vec![0.0];
                breaks.extend(lines.iter().copied().filter(|&t| t < psi));
                breaks.push(psi);
                let exact = brume_tables::quad::integrate(|x| ray.slope(x), &breaks, 1e-10, 0.0, 100_000).value;
                if exact > 1e-6 * whole {
                    worst = worst.max((read(&knots, psi) - exact).abs() / exact);
                }
            }
            assert!(worst < 2.0 * TOLERANCE, "{v:?}: the knots read {worst:.2e} off the quadrature");
        }
    }

    /// The ray's kernel from one sin_cos per point is `kernel` to rounding, for three phase
    /// functions, three extinctions and rays from through the lamp to past it, up to a hair
    /// from the ray's end (where both forms lose cos((γ + ψ)/2)'s digits alike: about 1e-16 / s
    /// relative in the exponent, s = π - γ - ψ); and its sin ψ and cos ψ are sin_cos's.
    #[test]
    fn the_rays_kernel_is_kernel() {
        use crate::methods::slices::build::kernel;
        let mut worst = 0.0f64;
        for phase in [Phase::Isotropic, Phase::HenyeyGreenstein { g: 0.8 }, Phase::Rayleigh] {
            for c in [0.0, 0.05, 3.0] {
                for gamma in [1e-6, 0.01, 0.4, 1.5, 2.5, 3.1] {
                    let ray = RayKernel::new(c, gamma);
                    let end = PI - gamma;
                    for q in 0..=2000 {
                        // Graded towards the end: s from `end` down to 1e-9 of it.
                        let s = end * (1e-9f64).powf(q as f64 / 2000.0);
                        let psi = end - s;
                        let (want, got) = (kernel(&phase, c, gamma, psi), ray.at(&phase, psi));
                        let (sin, cos) = psi.sin_cos();
                        assert!((got.sin - sin).abs() <= 4e-16 && (got.cos - cos).abs() <= 4e-16, "ψ {psi}: sin, cos");
                        if want < 1e-280 {
                            // Underflowed (or nearly): the kernel has died out.
                            assert!(got.kernel < 1e-270, "c {c}, γ {gamma}, ψ {psi}: {} against {want}", got.kernel);
                            continue;
                        }
                        let bound = (1e-13 + 2e-15 * (1.0 + want.ln().abs()) / s) * want;
                        let off = (got.kernel - want).abs();
                        assert!(off <= bound, "c {c}, γ {gamma}, ψ {psi}: {} against {want}", got.kernel);
                        if want > 0.0 {
                            worst = worst.max(off / want);
                        }
                    }
                    assert_eq!(ray.at(&phase, end).kernel, 0.0, "the ray's end");
                }
            }
        }
        assert!(worst > 0.0, "the two forms were compared");
    }

    /// The stretches between a ray's crossings of the web's outer edges say of every piece of
    /// the walk what the look-up at its middle says: whether it lies in the measured web. Every
    /// profile in assets/ and tests/scenes/found/ (types A, B, C, trimmed and full webs), from
    /// two lamps (beside the eye and far behind it) along rays fanned over the view.
    #[test]
    fn a_rays_stretches_tell_which_pieces_are_dark() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let files = brume_photometry::profile_files(&[root.join("assets/profiles"), root.join("tests/scenes/found")]).expect("profiles");
        assert!(files.len() >= 10, "{} profiles", files.len());
        let frame = LightFrame::new([0.0, -0.3, -1.0], [0.0, 1.0, 0.0]).expect("frame");
        let (mut dark, mut lit) = (0, 0);
        for path in &files {
            let profile = Profile::load(path).expect("profile");
            for lamp in [[1.05, 0.65, -1.8], [0.0, 3.0, 40.0]] {
                for k in 0..40 {
                    let (x, y) = (-0.6 + 1.2 * (k % 8) as f64 / 7.0, -0.4 + 0.8 * (k / 8) as f64 / 4.0);
                    let ray = RayFromLamp::new(&profile, &frame, Phase::Isotropic, 0.03, [1.4, 1.2, 0.0], lamp, normalize([x, y, -1.0]));
                    let end = PI - ray.walked.gamma;
                    let mut stretches = ray.dark_stretches(end);
                    assert_eq!(stretches.end(), end, "{path:?}: the last stretch ends at the ray's end");
                    for (a, b) in ray.walked.pieces(0.0, end) {
                        let m = 0.5 * (a + b);
                        let inside = !stretches.hold_at(m);
                        assert_eq!(inside, profile.is_inside(ray.walked.local_direction(m)), "{path:?}, lamp {lamp:?}, ray {k}, ψ {m}");
                        if inside {
                            lit += 1;
                        } else {
                            dark += 1;
                        }
                    }
                }
            }
        }
        assert!(dark > 1000 && lit > 1000, "{dark} dark and {lit} lit pieces");
    }

    /// A ray that sees no light has no knot; thinning keeps the first and last ends.
    #[test]
    fn thinning_keeps_both_ends_of_a_straight_run() {
        let ends: Vec<Knot> = (0..10).map(|k| Knot { psi: k as f64, g: k as f64, left: 1.0, right: 1.0 }).collect();
        let middles: Vec<(f64, f64)> = (0..9).map(|k| (k as f64 + 0.5, k as f64 + 0.5)).collect();
        let kept = thin(&ends, &middles);
        assert_eq!(kept.iter().map(|k| k.psi).collect::<Vec<_>>(), vec![0.0, 9.0]);
    }
}
