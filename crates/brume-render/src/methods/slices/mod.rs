//! Profile lights by epipolar slice tables (the default for profile lights): built per lamp
//! from the eye's position (`build.rs`, f64 on the CPU), read by `shaders/profile_slices.glsl`
//! (mirrored in f64 by `lookup.rs`). docs/method.md, "Profile lights: epipolar slices".

pub mod build;
pub mod lookup;
pub mod records;

use crate::camera::CameraBasis;
use crate::gpu::layout::SliceLampGpu;
use crate::methods::{FrameBinding, FrameBuffer, FrameElement, FrameInputs, FrameTables, MethodInputs};
use crate::scene::{Emitter, Light};
use brume_photometry::{LightFrame, Profile};
use brume_tables::vec3::{dot, norm, normalize, scale, sub, Vec3};
use brume_tables::Phase;
use build::{SliceFrame, SliceLayout};
use std::f64::consts::PI;

/// The kernel's tables for one extinction.
pub struct KernelSet {
    /// σt r0.
    pub c: f64,
    pub n: Vec<f32>,
    pub w_hat: Vec<f32>,
    pub coef: Vec<f32>,
    pub end: Vec<f32>,
}

/// One lamp's tables, as f32, ready to upload: the intensity's, and the kernel's for each
/// distinct extinction of the medium's channels.
pub struct LampTables {
    pub layout: SliceLayout,
    pub frame: SliceFrame,
    pub cell_offset: Vec<u32>,
    pub cell_level: Vec<u32>,
    pub fine: Vec<f32>,
    pub kernels: Vec<KernelSet>,
    /// Which kernel set each channel uses.
    pub channel_kernel: [usize; 3],
}

/// The macro definitions of `shaders/profile_slices.glsl`.
pub fn defines(profiles: &[crate::scene::ProfileRef]) -> Vec<(String, String)> {
    let l = SliceLayout::DEFAULT;
    let f = |x: f64| format!("{x:.9e}");
    // The code for dark edges (where a trimmed web's light ends) only where a profile has one:
    // on lavapipe it costs the headlamp pair about 5 % even where it does nothing.
    let dark = profiles.iter().any(|p| p.profile.dark_sides() != brume_photometry::DarkSides::default());
    let dark_define = dark.then(|| ("SLICE_DARK_EDGES".to_string(), "1".to_string()));
    dark_define
        .into_iter()
        .chain([
            ("PROFILE_RAY_METHOD".into(), "1".into()),
            ("SLICE_BASE".into(), l.base_slices.to_string()),
            ("SLICE_M".into(), l.panels.to_string()),
            ("SLICE_F".into(), l.fine.to_string()),
            ("SLICE_END_NODES".into(), l.end_nodes.to_string()),
            ("SLICE_END_GAMMAS".into(), l.end_gammas.to_string()),
            ("SLICE_GRADING".into(), f(build::GAMMA_GRADING)),
            ("SLICE_MARGIN_STEPS".into(), f(lookup::MARGIN_STEPS)),
            ("SLICE_MIN_MARGIN".into(), f(lookup::MIN_MARGIN)),
            ("SLICE_SHORT_STEPS".into(), f(lookup::SHORT_STEPS)),
            ("SLICE_END_CELLS".into(), lookup::END_CELLS.to_string()),
            ("SLICE_DISAGREEMENT".into(), f(lookup::DISAGREEMENT)),
            ("SLICE_DARK_DISAGREEMENT".into(), f(lookup::DARK_DISAGREEMENT)),
            ("SLICE_UNCONVERGED_CELL".into(), format!("{}u", build::UNCONVERGED_CELL)),
            ("SLICE_LATER_PART_SPREAD".into(), f(lookup::LATER_PART_SPREAD)),
            ("SLICE_LATER_MAX_PARTS".into(), lookup::LATER_MAX_PARTS.to_string()),
            ("SLICE_STEEP_E_FOLDS".into(), f(lookup::STEEP_KERNEL_E_FOLDS)),
            ("SLICE_NEGLIGIBLE_LOG".into(), f(lookup::NEGLIGIBLE_LOG)),
            ("SLICE_MOMENTS".into(), build::MOMENTS.to_string()),
            ("SLICE_FINE_VALUES".into(), build::FINE_VALUES.to_string()),
            ("SLICE_END_VALUES".into(), build::END_VALUES.to_string()),
        ])
        .collect()
}

/// The range of γ (angle from the lamp's direction, seen from the eye) over the image's
/// rays, with a margin: [0, max] when the lamp is in view, [min, π] when the point opposite it
/// is (a lamp behind the eye: the image's border alone misses that γ peaks inside it).
pub fn gamma_range(camera: &CameraBasis, eye_to_lamp: [f64; 3]) -> (f64, f64) {
    let to_lamp = normalize(eye_to_lamp);
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    for (px, py) in border(camera) {
        let v = normalize(camera.ray_at(px, py));
        let g = dot(v, to_lamp).clamp(-1.0, 1.0).acos();
        lo = lo.min(g);
        hi = hi.max(g);
    }
    // The lamp in view: rays at every γ down to 0; the point opposite it in view: up to π.
    if in_view(camera, to_lamp) {
        lo = 0.0;
    }
    if in_view(camera, scale(to_lamp, -1.0)) {
        hi = PI;
    }
    let pad = 0.02 * (hi - lo) + 1e-3;
    ((lo - pad).max(0.0), (hi + pad).min(PI))
}

/// Samples of the image's border per edge (`border`).
const BORDER_STEPS: usize = 64;

/// The image's border once round in pixel coordinates, clockwise from the top left corner,
/// `BORDER_STEPS` samples to an edge, each corner once.
fn border(camera: &CameraBasis) -> impl Iterator<Item = (f64, f64)> {
    let (w, h, n) = (camera.width as f64, camera.height as f64, BORDER_STEPS);
    let along = move |length: f64, i: usize| length * i as f64 / n as f64;
    let top = (0..n).map(move |i| (along(w, i), 0.0));
    let right = (0..n).map(move |i| (w, along(h, i)));
    let bottom = (0..n).map(move |i| (along(w, n - i), h));
    let left = (0..n).map(move |i| (0.0, along(h, n - i)));
    top.chain(right).chain(bottom).chain(left)
}

/// Whether the direction `d` from the eye lies in the image.
fn in_view(camera: &CameraBasis, d: Vec3) -> bool {
    let f = dot(d, camera.forward);
    f > 0.0 && (dot(d, camera.right) / f / camera.tan_half_h).abs() <= 1.0 && (dot(d, camera.up) / f / camera.tan_half_v).abs() <= 1.0
}

/// Base cells of φ beyond the image's on each side that are built all the same (a ray on the
/// image's very edge, in f32, against its border traced in f64).
pub const PHI_MARGIN_CELLS: usize = 1;

/// Which base cells of φ (`frame`'s slices, `layout`'s base cells) hold the slice of some
/// ray of the image: every cell where the lamp or the point opposite it is in view, otherwise
/// those the image's border sweeps, and `PHI_MARGIN_CELLS` beside them. The border is enough:
/// each half-plane of φ (bounded by the line through the lamp and the eye) meets the image in a
/// convex piece or not at all, so φ over the image takes its extremes on the border. Between two
/// of its samples the border runs along a great circle that misses that line, over less than a
/// half turn, so φ moves the short way round (docs/method.md, "Only the slices the image
/// needs").
pub fn needed_cells(camera: &CameraBasis, frame: &SliceFrame, layout: &SliceLayout) -> Vec<bool> {
    let base_slices = layout.base_slices;
    if in_view(camera, scale(frame.e, -1.0)) || in_view(camera, frame.e) {
        return vec![true; base_slices];
    }
    let cell_of = |(px, py): (f64, f64)| layout.base_cell(build::ray_slice(frame, normalize(camera.ray_at(px, py))).1).0;
    let cells: Vec<usize> = border(camera).map(cell_of).collect();
    let mut needed = vec![false; base_slices];
    for (k, &a) in cells.iter().enumerate() {
        let b = cells[(k + 1) % cells.len()];
        // From a to b the short way round, with the margin on both sides.
        let forward = (b + base_slices - a) % base_slices;
        let (start, steps) = if forward <= base_slices / 2 { (a, forward) } else { (b, base_slices - forward) };
        for step in 0..=steps + 2 * PHI_MARGIN_CELLS {
            needed[(start + base_slices + step - PHI_MARGIN_CELLS) % base_slices] = true;
        }
    }
    needed
}

/// The layout of a lamp's tables: `SliceLayout::FAR` for a lamp more than
/// `build::FAR_LAMP_E_FOLDS` attenuation lengths from the eye in any channel.
pub fn layout_for(sigma_t: [f64; 3], eye: Vec3, lamp: Vec3) -> SliceLayout {
    let r0 = norm(sub(lamp, eye));
    SliceLayout::for_extinction(sigma_t.iter().fold(0.0f64, |m, &s| m.max(s)) * r0)
}

/// Builds every table of one lamp at `lamp` for one camera: the γ rows and the slices its
/// image needs (`gamma_range`, `needed_cells`). The camera's up fixes φ = 0, so that a lamp
/// riding with the camera gets the same tables in every frame.
pub fn build_lamp(
    profile: &Profile,
    light: &LightFrame,
    phase: &Phase,
    sigma_t: [f64; 3],
    camera: &CameraBasis,
    lamp: Vec3,
    layout: SliceLayout,
) -> LampTables {
    let gammas = gamma_range(camera, sub(lamp, camera.eye));
    let mut frame = SliceFrame::new(camera.eye, lamp, camera.up, gammas.0, gammas.1, 0.0);
    // The cells reach back to the margin before the ray's end, plus a step of γ (the widest
    // step is the last).
    let dg = frame.gamma_at(&layout, layout.gammas - 1) - frame.gamma_at(&layout, layout.gammas - 2);
    frame.end_span = ((lookup::MARGIN_STEPS + 2.0) * dg + lookup::MIN_MARGIN).min(PI);
    let needed = needed_cells(camera, &frame, &layout);
    let intensity = build::intensity_tables(profile, light, &frame, &layout, &needed);
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let mut kernels: Vec<KernelSet> = Vec::new();
    let mut channel_kernel = [0; 3];
    for (ch, &st) in sigma_t.iter().enumerate() {
        let c = st * frame.r0;
        if let Some(k) = kernels.iter().position(|k| k.c == c) {
            channel_kernel[ch] = k;
            continue;
        }
        let kernel = build::kernel_tables(phase, c, &frame, &layout);
        let n = build::running_table(&intensity, &kernel, &layout);
        let w_hat = build::kernel_running(&kernel, &layout);
        kernels.push(KernelSet { c, n: f32s(&n), w_hat: f32s(&w_hat), coef: f32s(&kernel.coef), end: f32s(&kernel.end) });
        channel_kernel[ch] = kernels.len() - 1;
    }
    LampTables {
        layout,
        frame,
        cell_offset: intensity.cell_offset.clone(),
        cell_level: intensity.cell_level.clone(),
        fine: f32s(&intensity.fine),
        kernels,
        channel_kernel,
    }
}

impl LampTables {
    /// The f64 lookup of one channel.
    pub fn lookup<'a>(&'a self, channel: usize, profile: &'a Profile, light: &'a LightFrame, phase: Phase) -> lookup::LampSlices<'a> {
        let k = &self.kernels[self.channel_kernel[channel]];
        lookup::LampSlices {
            layout: self.layout,
            frame: self.frame,
            phase,
            c: k.c,
            cell_offset: &self.cell_offset,
            cell_level: &self.cell_level,
            n: &k.n,
            w_hat: &k.w_hat,
            coef: &k.coef,
            fine: &self.fine,
            end: &k.end,
            profile,
            light,
            c_min: self.kernels.iter().map(|k| k.c).fold(f64::INFINITY, f64::min),
        }
    }

    /// The slices stored (the slice of zeros that unneeded cells point at included).
    pub fn slices(&self) -> usize {
        self.fine.len() / (self.layout.panels * (self.layout.fine + 1) * build::FINE_VALUES)
    }

    pub fn bytes(&self) -> usize {
        4 * (self.cell_offset.len()
            + self.cell_level.len()
            + self.fine.len()
            + self.kernels.iter().map(|k| k.n.len() + k.w_hat.len() + k.coef.len() + k.end.len()).sum::<usize>())
    }
}

/// A lamp's pose and medium as the tables see them: its position and frame in the camera's
/// basis (relative to the eye), the extinction and the image's rays. Equal keys, equal tables.
#[derive(Clone, Debug, PartialEq)]
struct PoseKey {
    values: Vec<f64>,
}

impl PoseKey {
    fn new(camera: &CameraBasis, light: &Light, sigma_t: [f64; 3]) -> PoseKey {
        let basis = [camera.right, camera.up, camera.forward];
        let rel = |v: Vec3| basis.map(|b| dot(v, b));
        let mut values = rel(sub(light.position, camera.eye)).to_vec();
        if let Emitter::Profile { frame, profile } = &light.emitter {
            // The profile's index apart by 1 is never within the tolerance of `matches`.
            values.push(*profile as f64 * 1e3);
            values.extend(rel(frame.aim));
            values.extend(rel(frame.up));
        }
        values.extend(sigma_t);
        values.extend([camera.tan_half_h, camera.tan_half_v, camera.width as f64, camera.height as f64]);
        PoseKey { values }
    }

    /// Equal up to rounding: a lamp moved with the camera by the host's f64 (or f32) maths.
    fn matches(&self, other: &PoseKey) -> bool {
        self.values.len() == other.values.len()
            && self.values.iter().zip(&other.values).all(|(a, b)| (a - b).abs() <= 1e-7 * (1.0 + a.abs().max(b.abs())))
    }
}

/// Which float buffer holds each lamp's floats, and from which float on.
struct Groups {
    /// Per light: (buffer, first float); (0, 0) for a point light.
    place: Vec<(u32, u32)>,
    /// Per buffer, the packed floats of its lamps, in order (each lamp once).
    members: Vec<Vec<std::sync::Arc<Vec<u8>>>>,
}

/// Packs the lamps' floats into at most `buffers` buffers of `limit` bytes, in the lights'
/// order; lamps sharing tables share their floats.
fn pack_groups(tables: &[Option<&PackedFloats>], buffers: u32, limit: usize) -> crate::error::Result<Groups> {
    let mut place = vec![(0, 0); tables.len()];
    let mut members: Vec<Vec<std::sync::Arc<Vec<u8>>>> = Vec::new();
    let mut filled = 0usize;
    let mut seen: Vec<(*const Vec<u8>, (u32, u32))> = Vec::new();
    for (i, entry) in tables.iter().enumerate() {
        let Some(packed) = entry else { continue };
        let ptr = std::sync::Arc::as_ptr(&packed.bytes);
        if let Some((_, at)) = seen.iter().find(|(p, _)| *p == ptr) {
            place[i] = *at;
            continue;
        }
        let n = packed.bytes.len();
        if n > limit {
            return Err(crate::error::Error::Other(format!(
                "light[{i}]'s slice tables need {} MiB, above the {} MiB of one block of the slice tables",
                n >> 20,
                limit >> 20
            )));
        }
        if members.is_empty() || filled + n > limit {
            members.push(Vec::new());
            filled = 0;
        }
        if members.len() > buffers as usize {
            return Err(crate::error::Error::Other(format!(
                "the frame's profile lights need more slice tables than {buffers} blocks of {} MiB hold (light[{i}] \
                 does not fit): fewer moving profile lights in a frame, or --method cells",
                limit >> 20
            )));
        }
        let at = ((members.len() - 1) as u32, (filled / 4) as u32);
        place[i] = at;
        seen.push((ptr, at));
        members.last_mut().expect("a buffer was opened").push(packed.bytes.clone());
        filled += n;
    }
    Ok(Groups { place, members })
}

/// The kernel's panels as the shader reads them: per γ row and panel, `[k][m]`, one texel of Ŵ
/// at the panel's start and the kernel's three Legendre coefficients on it. A row's panel is one
/// fetch where it was four (`slice_kernel_panels` in shaders/profile_slices.glsl).
fn kernel_panels(k: &KernelSet) -> Vec<f32> {
    k.w_hat.iter().zip(k.coef.chunks_exact(3)).flat_map(|(&w, c)| [w, c[0], c[1], c[2]]).collect()
}

/// A lamp's float tables packed once, when built, for its block of `slice_floats`: the offsets
/// of each kernel set's tables and of the fine values.
#[derive(Clone)]
struct PackedFloats {
    bytes: std::sync::Arc<Vec<u8>>,
    /// Per kernel: where its running table N, its panels (`kernel_panels`) and its end table start.
    kernels: Vec<(u32, u32, u32)>,
    fine: u32,
}

impl PackedFloats {
    fn new(t: &LampTables) -> PackedFloats {
        let mut floats: Vec<f32> = Vec::new();
        // Every table starts on a multiple of four floats: the shader reads the fine and end
        // tables' nodes (four values each) as vec4s, one load instead of four.
        let mut put = |v: &[f32]| {
            let at = floats.len() as u32;
            floats.extend(v);
            floats.resize(floats.len().next_multiple_of(4), 0.0);
            at
        };
        let kernels = t.kernels.iter().map(|k| (put(&k.n), put(&kernel_panels(k)), put(&k.end))).collect();
        let fine = put(&t.fine);
        PackedFloats { bytes: std::sync::Arc::new(bytemuck::cast_slice(&floats).to_vec()), kernels, fine }
    }
}

/// The per-frame slice tables of a renderer's profile lights, with the last frame's tables of
/// each lamp kept by pose: a lamp fixed to the camera (the ego car's headlamps) is built once,
/// wherever it lies in a frame's list of lights.
pub struct SliceTables {
    cache: Vec<(PoseKey, std::sync::Arc<LampTables>, PackedFloats)>,
    /// The last frame's packed buffers and the lamps' floats in each, so that a buffer whose
    /// lamps are all kept is not packed (nor written to the device) again.
    /// (The lamps' Arcs are kept, so that an address is never a freed lamp's.)
    packed: Vec<(Vec<std::sync::Arc<Vec<u8>>>, std::sync::Arc<Vec<u8>>)>,
    stats: crate::methods::FrameTableStats,
    /// Pixel records of lamps fixed to the camera (`RendererOptions::pixel_records`).
    records: Option<records::Records>,
    /// Per light, its record this frame, as `read_from_records` decided it for `prepare`.
    recorded: Option<LampRecords>,
    records_only: bool,
}

/// The most bytes in one block of the float tables. The blocks lie at multiples of this in one
/// texel buffer (`slice_floats`), so that a block whose lamps are all
/// kept from the frame before keeps its place and is not written again.
pub const FLOAT_BUFFER_BYTES: usize = 1 << 27;
/// The most blocks: 16 × 128 MiB = 2 GiB, 2^27 texels of 16 bytes, lavapipe's and NVIDIA's
/// maxTexelBufferElements (a frame that needs more is an error naming the limit:
/// `FrameSlot::write_frame_tables`). They hold about 60 moving lamps.
pub const MAX_FLOAT_BUFFERS: u32 = 16;

pub fn frame_tables(inputs: &MethodInputs) -> Box<dyn FrameTables> {
    Box::new(SliceTables {
        cache: Vec::new(),
        packed: Vec::new(),
        stats: Default::default(),
        records: inputs.pixel_records.then(records::Records::new),
        recorded: None,
        records_only: false,
    })
}

impl FrameTables for SliceTables {
    fn buffers(&self) -> Vec<FrameBinding> {
        vec![
            FrameBinding { name: "slice_lamps", element: FrameElement::Uint4 },
            FrameBinding { name: "slice_floats", element: FrameElement::Vec4 },
            FrameBinding { name: "slice_uints", element: FrameElement::Uint },
        ]
        .into_iter()
        .chain(
            self.records
                .is_some()
                .then_some([
                    FrameBinding { name: "pixel_heads", element: FrameElement::Uint },
                    FrameBinding { name: "pixel_knots", element: FrameElement::Vec4 },
                    FrameBinding { name: "light_order", element: FrameElement::Uint },
                ])
                .into_iter()
                .flatten(),
        )
        .collect()
    }

    fn read_from_records(&mut self, frame: &FrameInputs) -> Vec<bool> {
        let recorded = self.records_of_frame(frame);
        let read = recorded.iter().map(|r| r.is_some()).collect();
        self.recorded = Some(recorded);
        read
    }

    fn prepare(&mut self, frame: &FrameInputs) -> crate::error::Result<Vec<FrameBuffer>> {
        // The scene's phase function (a frame's is the renderer's: Renderer::check_state), not
        // the first compiled in, which the all-features variant (--no-prune) lists as isotropic.
        let phase = frame.medium.phase;
        let camera = frame.camera;
        let sigma_t = frame.medium.extinction;
        let mut built = 0;
        let mut cache: Vec<(PoseKey, std::sync::Arc<LampTables>, PackedFloats)> = Vec::new();
        let mut tables: Vec<Option<(std::sync::Arc<LampTables>, PackedFloats)>> = Vec::with_capacity(frame.lights.len());
        // Per light: its pixel record this frame, where it has one (decided before the tile
        // lists, which leave such lamps out).
        let recorded = match self.recorded.take() {
            Some(r) => r,
            None => self.records_of_frame(frame),
        };
        let mut skipped = 0;
        for (i, light) in frame.lights.iter().enumerate() {
            let Emitter::Profile { profile, frame: light_frame } = &light.emitter else {
                tables.push(None);
                continue;
            };
            // Read from its record: the scatter pass reads no slice table of it.
            if recorded[i].is_some() {
                tables.push(None);
                continue;
            }
            // Culled from every pixel's list: the shader never reads its tables.
            if frame.needed.is_some_and(|n| !n[i]) {
                tables.push(None);
                skipped += 1;
                continue;
            }
            let key = PoseKey::new(camera, light, sigma_t);
            // The last frame's tables of a lamp at this pose, wherever it was in the list.
            let kept = self.cache.iter().find(|(k, _, _)| k.matches(&key)).map(|(_, t, p)| (t.clone(), p.clone()));
            // A lamp that shares another's pose and profile in this frame shares its tables.
            if let Some((_, t, packed)) = cache.iter().find(|(k, _, _)| k.matches(&key)) {
                tables.push(Some((t.clone(), packed.clone())));
                continue;
            }
            let (t, packed) = match kept {
                Some(found) => found,
                None => {
                    let t = std::sync::Arc::new(build_lamp(
                        &frame.profiles[*profile].profile,
                        light_frame,
                        &phase,
                        sigma_t,
                        camera,
                        light.position,
                        layout_for(sigma_t, camera.eye, light.position),
                    ));
                    built += 1;
                    let packed = PackedFloats::new(&t);
                    (t, packed)
                }
            };
            cache.push((key, t.clone(), packed.clone()));
            tables.push(Some((t, packed)));
        }
        self.cache = cache;
        let floats: Vec<Option<&PackedFloats>> = tables.iter().map(|t| t.as_ref().map(|(_, p)| p)).collect();
        let groups = pack_groups(&floats, MAX_FLOAT_BUFFERS, FLOAT_BUFFER_BYTES)?;
        let mut lamps = vec![SliceLampGpu { record_heads: records::NO_PIXEL_RECORD, ..Default::default() }; frame.lights.len().max(1)];
        let packed_records = self.records.as_mut().map(|r| {
            r.end_frame();
            r.pack(&recorded)
        });
        let (records_built, record_build_seconds) = self.records.as_mut().map_or((0, 0.0), |r| r.take_built());
        let mut uints: Vec<u32> = Vec::new();
        for (i, entry) in tables.iter().enumerate() {
            let light = &frame.lights[i];
            // A lamp read from its record: its direction to the eye and where its record lies.
            if let (Some((heads_at, _, _)), Some(r)) = (&packed_records, &recorded[i]) {
                let g = &mut lamps[i];
                g.e = normalize(sub(camera.eye, light.position)).map(|x| x as f32);
                g.record_heads = heads_at[i];
                g.record_steps = records::search_steps(r.max_count);
                continue;
            }
            let Some((t, packed)) = entry else { continue };
            let (block, base) = groups.place[i];
            // Float offsets in the one texel buffer that holds every block.
            let base = block * (FLOAT_BUFFER_BYTES / 4) as u32 + base;
            // The frame in world space: the tables' own, turned with the camera.
            let fr = SliceFrame::new(camera.eye, light.position, camera.up, t.frame.gamma_lo, t.frame.gamma_hi, t.frame.end_span);
            let f3 = |v: Vec3| v.map(|x| x as f32);
            let g = &mut lamps[i];
            g.e = f3(fr.e);
            g.b1 = f3(fr.b1);
            g.b2 = f3(fr.b2);
            g.r0 = fr.r0 as f32;
            g.gamma_lo = t.frame.gamma_lo as f32;
            g.gamma_hi = t.frame.gamma_hi as f32;
            g.end_span = t.frame.end_span as f32;
            g.slices = t.slices() as u32;
            g.gammas = t.layout.gammas as u32;
            g.row_disagreement = lookup::row_disagreement(&t.layout) as f32;
            g.short_body = (t.layout.short_body_panels * t.layout.panel_width()) as f32;
            for ch in 0..3 {
                let (n, panels, e) = packed.kernels[t.channel_kernel[ch]];
                g.n_offset[ch] = base + n;
                g.panel_offset[ch] = base + panels;
                g.end_offset[ch] = base + e;
                g.c[ch] = (sigma_t[ch] * fr.r0) as f32;
            }
            g.fine_offset = base + packed.fine;
            g.cells_offset = uints.len() as u32;
            uints.extend(&t.cell_offset);
            uints.extend(&t.cell_level);
        }
        if uints.is_empty() {
            uints.push(0);
        }
        // A buffer holding the same lamps' floats as last frame's is that buffer again.
        let mut packed_now = Vec::with_capacity(groups.members.len());
        for members in groups.members {
            let same = |p: &Vec<std::sync::Arc<Vec<u8>>>| {
                p.len() == members.len() && p.iter().zip(&members).all(|(a, b)| std::sync::Arc::ptr_eq(a, b))
            };
            let bytes = match self.packed.iter().find(|(p, _)| same(p)) {
                Some((_, bytes)) => bytes.clone(),
                None if members.len() == 1 => members[0].clone(),
                None => std::sync::Arc::new(members.iter().flat_map(|b| b.iter().copied()).collect()),
            };
            packed_now.push((members, bytes));
        }
        self.packed = packed_now;
        // Per distinct table set: lamps that share tables count once.
        self.stats = crate::methods::FrameTableStats {
            built,
            kept: self.cache.len() - built,
            slices: self.cache.iter().map(|(_, t, _)| t.slices()).sum(),
            bytes: self.cache.iter().map(|(_, t, _)| t.bytes()).sum(),
            skipped,
            recorded: recorded.iter().filter(|r| r.is_some()).count(),
            records_built,
            record_build_seconds,
            records_pending: self.records.as_ref().map_or(0, |r| r.pending()),
            record_bytes: self.records.as_ref().map_or(0, |r| r.bytes()),
        };
        // The scatter pass may leave the slices' code out where no lamp of the frame has
        // tables and some are read from records.
        self.records_only = recorded.iter().any(|r| r.is_some()) && tables.iter().all(|t| t.is_none());
        let mut out = vec![
            FrameBuffer { name: "slice_lamps", index: 0, offset: 0, bytes: std::sync::Arc::new(bytemuck::cast_slice(&lamps).to_vec()) },
            FrameBuffer { name: "slice_uints", index: 0, offset: 0, bytes: std::sync::Arc::new(bytemuck::cast_slice(&uints).to_vec()) },
        ];
        for (k, (_, bytes)) in self.packed.iter().enumerate() {
            let offset = (k * FLOAT_BUFFER_BYTES) as u64;
            out.push(FrameBuffer { name: "slice_floats", index: k as u32, offset, bytes: bytes.clone() });
        }
        if let Some((_, heads, knots)) = packed_records {
            out.push(FrameBuffer { name: "pixel_heads", index: 0, offset: 0, bytes: heads });
            out.push(FrameBuffer { name: "pixel_knots", index: 0, offset: 0, bytes: knots });
            let order = light_order(&recorded);
            out.push(FrameBuffer {
                name: "light_order",
                index: 0,
                offset: 0,
                bytes: std::sync::Arc::new(bytemuck::cast_slice(&order).to_vec()),
            });
        }
        Ok(out)
    }

    fn records_only(&self) -> bool {
        self.records_only
    }

    fn wait_for_background_builds(&mut self) {
        if let Some(r) = &mut self.records {
            r.wait();
        }
    }

    fn stats(&self) -> crate::methods::FrameTableStats {
        self.stats
    }
}

impl SliceTables {
    /// Per light, its pixel record this frame, where it has one (records.rs). A lamp at the
    /// pose (relative to the camera) it held in the last frame is fixed to the camera: its
    /// record's build starts then, once, in the background.
    fn records_of_frame(&mut self, frame: &FrameInputs) -> LampRecords {
        let mut recorded = vec![None; frame.lights.len()];
        let sigma_t = frame.medium.extinction;
        // Records hold one channel: a grey medium only.
        let grey = sigma_t[0] == sigma_t[1] && sigma_t[1] == sigma_t[2];
        let Some(r) = self.records.as_mut().filter(|_| grey) else { return recorded };
        for (i, light) in frame.lights.iter().enumerate() {
            let Emitter::Profile { profile, frame: light_frame } = &light.emitter else { continue };
            let key = PoseKey::new(frame.camera, light, sigma_t);
            // The last frame had tables at this pose: the lamp held it.
            let fixed = self.cache.iter().any(|(k, _, _)| k.matches(&key));
            let inputs = || records::RecordInputs {
                camera: *frame.camera,
                profile: frame.profiles[*profile].profile.clone(),
                frame: *light_frame,
                phase: frame.medium.phase,
                sigma_t: sigma_t[0],
                lamp: light.position,
            };
            recorded[i] = r.for_lamp(key, fixed, inputs);
        }
        recorded
    }
}

/// Per light of a frame, its pixel record, where it has one.
type LampRecords = Vec<Option<std::sync::Arc<records::PixelRecord>>>;

/// `light_order` (shaders/pixel_records.glsl): the count of lights read from records, their
/// indices, then the indices of the others, in order (the scatter pass's light loop without
/// culling).
fn light_order<T>(recorded: &[Option<T>]) -> Vec<u32> {
    let (from_records, others): (Vec<u32>, Vec<u32>) = (0..recorded.len() as u32).partition(|&i| recorded[i as usize].is_some());
    std::iter::once(from_records.len() as u32).chain(from_records).chain(others).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_light_order_lists_the_recorded_lamps_first_and_then_the_others() {
        let recorded = [None, Some(()), None, Some(()), None];
        assert_eq!(light_order(&recorded), vec![2, 1, 3, 0, 2, 4]);
        assert_eq!(light_order::<()>(&[None, None]), vec![0, 0, 1]);
    }

    fn floats(n: usize) -> PackedFloats {
        PackedFloats { bytes: std::sync::Arc::new(vec![0u8; 4 * n]), kernels: Vec::new(), fine: 0 }
    }

    #[test]
    fn lamps_are_packed_into_buffers_in_order_and_shared_tables_once() {
        let (a, b, c) = (floats(10), floats(20), floats(15));
        // A point light, a, b, a again (shared tables), c; buffers of 128 bytes (32 floats).
        let lamps = [None, Some(&a), Some(&b), Some(&a), Some(&c)];
        let g = pack_groups(&lamps, 4, 128).unwrap();
        assert_eq!(g.place, vec![(0, 0), (0, 0), (0, 10), (0, 0), (1, 0)]);
        assert_eq!(g.members.iter().map(|m| m.len()).collect::<Vec<_>>(), vec![2, 1]);
        let too_few = pack_groups(&lamps, 1, 128).err().expect("two buffers needed").to_string();
        assert!(too_few.contains("light[4]") && too_few.contains("1 blocks"), "{too_few}");
        let too_big = pack_groups(&[Some(&floats(40))], 4, 128).err().expect("one lamp above a buffer").to_string();
        assert!(too_big.contains("light[0]"), "{too_big}");
    }

    #[test]
    fn every_ray_of_the_image_lies_in_a_needed_cell_and_a_lamp_out_of_view_needs_few() {
        use crate::scene::CameraDesc;
        let layout = SliceLayout::DEFAULT;
        let j0 = layout.base_slices;
        // (camera position, look-at, vertical fov, lamp): lamps beside, above, behind and just
        // outside the image's edge and corner, and some in view.
        type Case = ([f64; 3], [f64; 3], f64, [f64; 3]);
        let cases: [Case; 8] = [
            ([1.4, 1.2, 0.0], [1.4, 1.0, -50.0], 45.0, [-3.9, 5.9, -4.0]),
            ([1.4, 1.2, 0.0], [1.4, 1.0, -50.0], 45.0, [3.5, 0.7, 1.0]),
            ([1.4, 1.2, 0.0], [1.4, 1.0, -50.0], 45.0, [1.4, 1.2, 10.0]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 60.0, [0.0, 0.5774 + 1e-3, -1.0]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 60.0, [1.0264, 0.5774 + 1e-3, -1.0]),
            ([0.0, 0.0, 0.0], [0.3, -0.2, -1.0], 20.0, [-2.0, 3.0, 1.0]),
            ([1.4, 1.2, 0.0], [1.4, 1.0, -50.0], 45.0, [1.05, 0.65, -1.8]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 60.0, [0.0, 0.2, 5.0]),
        ];
        for (k, (position, look_at, vfov_deg, lamp)) in cases.into_iter().enumerate() {
            let camera = CameraBasis::new(&CameraDesc { position, look_at, up: [0.0, 1.0, 0.0], vfov_deg }, 64, 36);
            let g = gamma_range(&camera, sub(lamp, camera.eye));
            let frame = SliceFrame::new(camera.eye, lamp, camera.up, g.0, g.1, 0.0);
            let needed = needed_cells(&camera, &frame, &layout);
            let to_lamp = sub(lamp, camera.eye);
            if in_view(&camera, to_lamp) || in_view(&camera, scale(to_lamp, -1.0)) {
                assert!(needed.iter().all(|&n| n), "case {k}: the lamp or its opposite is in view");
                continue;
            }
            let count = needed.iter().filter(|&&n| n).count();
            assert!(count <= j0 / 2 + 2 * PHI_MARGIN_CELLS + 1, "case {k}: {count} of {j0} cells for a lamp out of view");
            // Every pixel's centre and corners, in the cell that `lookup::LampSlices::place` reads.
            for j in 0..=2 * camera.height {
                for i in 0..=2 * camera.width {
                    let v = normalize(camera.ray_at(i as f64 / 2.0, j as f64 / 2.0));
                    let cell = layout.base_cell(build::ray_slice(&frame, v).1).0;
                    assert!(
                        needed[cell],
                        "case {k}: the ray through ({}, {}) lies in cell {cell}, not built",
                        i as f64 / 2.0,
                        j as f64 / 2.0
                    );
                }
            }
        }
    }

    #[test]
    fn a_lamp_beyond_sixteen_attenuation_lengths_in_any_channel_gets_the_far_layout() {
        let eye = [0.0, 1.2, 0.0];
        // 100 m fog (σt 0.03): 500 m is 15 lengths, 600 m is 18.
        let at = |z: f64| [0.0, 1.2, -z];
        assert_eq!(layout_for([0.03; 3], eye, at(500.0)), SliceLayout::DEFAULT);
        assert_eq!(layout_for([0.03; 3], eye, at(600.0)), SliceLayout::FAR);
        // The densest channel decides: one table serves the lamp's three channels.
        assert_eq!(layout_for([0.01, 0.01, 0.03], eye, at(600.0)), SliceLayout::FAR);
        let far = SliceLayout::FAR;
        assert_eq!((far.gammas, far.short_body_panels), (64, 1.0));
        assert_eq!(SliceLayout::DEFAULT.short_body_panels, 0.0);
        // The rows' threshold scales with their step: 10 % at 32 rows, half of it at 64 (63 steps).
        assert!((lookup::row_disagreement(&SliceLayout::DEFAULT) - lookup::ROW_DISAGREEMENT).abs() < 1e-15);
        assert!((lookup::row_disagreement(&far) - lookup::ROW_DISAGREEMENT * 31.0 / 63.0).abs() < 1e-15);
    }

    #[test]
    fn the_end_cells_are_fixed_per_ray_and_a_stretch_runs_only_those_it_meets() {
        use lookup::{end_cell_edge, end_cell_span, END_CELLS};
        let span = 0.4;
        // Graded towards infinity (s = 0): from the region's start to its end, narrowing.
        assert_eq!((end_cell_edge(span, 0), end_cell_edge(span, END_CELLS)), (span, 0.0));
        let widths: Vec<f64> = (0..END_CELLS).map(|c| end_cell_edge(span, c) - end_cell_edge(span, c + 1)).collect();
        assert!(widths.windows(2).all(|w| w[1] < w[0]), "{widths:?}");
        // The whole region to infinity: every cell.
        assert_eq!(end_cell_span(span, span, 0.0), (0, END_CELLS - 1));
        // A ray that ends on edge 4 runs cells 0 to 3, and one just past it cell 4 as well.
        let e4 = end_cell_edge(span, 4);
        assert_eq!(end_cell_span(span, span, e4), (0, 3));
        assert_eq!(end_cell_span(span, span, e4 * 0.999), (0, 4));
        // A stretch within one cell (a short piece in the end region): that cell alone.
        let (lo, hi) = (end_cell_edge(span, 3), end_cell_edge(span, 2));
        assert_eq!(end_cell_span(span, lo + 0.7 * (hi - lo), lo + 0.2 * (hi - lo)), (2, 2));
        // Where the stretch starts past psi_lim, the cells before it are not run.
        assert_eq!(end_cell_span(span, 0.5 * (hi + lo), 0.0), (2, END_CELLS - 1));
    }
}
