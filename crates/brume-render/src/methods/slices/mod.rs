//! Profile lights by epipolar slice tables (the default for profile lights): built per lamp
//! from the eye's position (`build.rs`, f64 on the CPU), read by `shaders/profile_slices.glsl`
//! (mirrored in f64 by `lookup.rs`). docs/method.md, "Profile lights: epipolar slices".

pub mod build;
pub mod lookup;

use crate::camera::CameraBasis;
use crate::gpu::layout::SliceLampGpu;
use crate::methods::{FrameBinding, FrameBuffer, FrameElement, FrameInputs, FrameTables, MethodInputs};
use crate::scene::{Emitter, Light};
use brume_photometry::{LightFrame, Profile};
use brume_tables::vec3::{dot, normalize, sub, Vec3};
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
pub fn defines() -> Vec<(String, String)> {
    let l = SliceLayout::DEFAULT;
    let f = |x: f64| format!("{x:.9e}");
    vec![
        ("PROFILE_RAY_METHOD".into(), "1".into()),
        ("SLICE_BASE".into(), l.base_slices.to_string()),
        ("SLICE_K".into(), l.gammas.to_string()),
        ("SLICE_M".into(), l.panels.to_string()),
        ("SLICE_F".into(), l.fine.to_string()),
        ("SLICE_END_NODES".into(), l.end_nodes.to_string()),
        ("SLICE_END_GAMMAS".into(), l.end_gammas.to_string()),
        ("SLICE_GRADING".into(), f(build::GAMMA_GRADING)),
        ("SLICE_MARGIN_STEPS".into(), f(lookup::MARGIN_STEPS)),
        ("SLICE_MIN_MARGIN".into(), f(lookup::MIN_MARGIN)),
        ("SLICE_SHORT_STEPS".into(), f(lookup::SHORT_STEPS)),
        ("SLICE_END_CELLS".into(), lookup::END_CELLS.to_string()),
        ("SLICE_MOMENTS".into(), build::MOMENTS.to_string()),
        ("SLICE_FINE_VALUES".into(), build::FINE_VALUES.to_string()),
        ("SLICE_END_VALUES".into(), build::END_VALUES.to_string()),
    ]
}

/// The range of γ (angle from the lamp's direction, seen from the eye) over the image's
/// rays, with a margin: [0, max] when the lamp is in view.
pub fn gamma_range(camera: &CameraBasis, eye_to_lamp: [f64; 3]) -> (f64, f64) {
    let to_lamp = normalize(eye_to_lamp);
    let (w, h) = (camera.width, camera.height);
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    let n = 64;
    for i in 0..=n {
        let x = w as f64 * i as f64 / n as f64;
        let y = h as f64 * i as f64 / n as f64;
        for (px, py) in [(x, 0.0), (x, h as f64), (0.0, y), (w as f64, y)] {
            let v = normalize(camera.ray_at(px, py));
            let g = dot(v, to_lamp).clamp(-1.0, 1.0).acos();
            lo = lo.min(g);
            hi = hi.max(g);
        }
    }
    // The lamp in view: rays at every γ down to 0.
    let f = dot(to_lamp, camera.forward);
    if f > 0.0 {
        let x = dot(to_lamp, camera.right) / f / camera.tan_half_h;
        let y = dot(to_lamp, camera.up) / f / camera.tan_half_v;
        if x.abs() <= 1.0 && y.abs() <= 1.0 {
            lo = 0.0;
        }
    }
    let pad = 0.02 * (hi - lo) + 1e-3;
    ((lo - pad).max(0.0), (hi + pad).min(PI))
}

/// Builds every table of one lamp for one eye position; `reference` (the camera's up) fixes
/// φ = 0, so that a lamp riding with the camera gets the same tables in every frame.
#[allow(clippy::too_many_arguments)]
pub fn build_lamp(
    profile: &Profile,
    light: &LightFrame,
    phase: &Phase,
    sigma_t: [f64; 3],
    eye: Vec3,
    lamp: Vec3,
    reference: Vec3,
    gammas: (f64, f64),
    layout: SliceLayout,
) -> LampTables {
    let mut frame = SliceFrame::new(eye, lamp, reference, gammas.0, gammas.1, 0.0);
    // The cells reach back to the margin before the ray's end, plus a step of γ (the widest
    // step is the last).
    let dg = frame.gamma_at(&layout, layout.gammas - 1) - frame.gamma_at(&layout, layout.gammas - 2);
    frame.end_span = ((lookup::MARGIN_STEPS + 2.0) * dg + lookup::MIN_MARGIN).min(PI);
    let intensity = build::intensity_tables(profile, light, &frame, &layout);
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
        }
    }

    pub fn slices(&self) -> usize {
        self.cell_offset.len() + self.cell_level.iter().map(|&l| (1usize << l) - 1).sum::<usize>()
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
        if let Emitter::Profile { frame, .. } = &light.emitter {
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

/// A lamp's float tables packed into its storage buffer once, when built: the offsets of each
/// kernel set's (nodes, ŵ, coefficients, end table) and of the fine values.
#[derive(Clone)]
struct PackedFloats {
    bytes: std::sync::Arc<Vec<u8>>,
    kernels: Vec<(u32, u32, u32, u32)>,
    fine: u32,
}

impl PackedFloats {
    fn new(t: &LampTables) -> PackedFloats {
        let mut floats: Vec<f32> = Vec::new();
        let mut put = |v: &[f32]| {
            let at = floats.len() as u32;
            floats.extend(v);
            at
        };
        let kernels = t.kernels.iter().map(|k| (put(&k.n), put(&k.w_hat), put(&k.coef), put(&k.end))).collect();
        let fine = put(&t.fine);
        PackedFloats { bytes: std::sync::Arc::new(bytemuck::cast_slice(&floats).to_vec()), kernels, fine }
    }
}

/// The per-frame slice tables of a renderer's profile lights, with the last frame's tables of
/// each light kept: a lamp fixed to the camera (the ego car's headlamps) is built once.
pub struct SliceTables {
    phase: Phase,
    /// The profile lights' count: each has its own float buffer (a storage buffer may hold only
    /// maxStorageBufferRange bytes, 128 MiB on lavapipe).
    lamps: u32,
    cache: Vec<Option<(PoseKey, std::sync::Arc<LampTables>, PackedFloats)>>,
    stats: crate::methods::FrameTableStats,
}

pub fn frame_tables(inputs: &MethodInputs) -> Box<dyn FrameTables> {
    Box::new(SliceTables {
        phase: inputs.phases[0],
        lamps: inputs.profile_lights.max(1) as u32,
        cache: Vec::new(),
        stats: Default::default(),
    })
}

impl FrameTables for SliceTables {
    fn buffers(&self) -> Vec<FrameBinding> {
        vec![
            FrameBinding { name: "slice_lamps", element: FrameElement::Struct("SliceLampGpu"), array: false, count: 1 },
            FrameBinding { name: "slice_floats", element: FrameElement::Float, array: true, count: self.lamps },
            FrameBinding { name: "slice_uints", element: FrameElement::Uint, array: false, count: 1 },
        ]
    }

    fn prepare(&mut self, frame: &FrameInputs) -> crate::error::Result<Vec<FrameBuffer>> {
        let camera = frame.camera;
        let sigma_t = frame.medium.extinction;
        self.cache.resize_with(frame.lights.len(), || None);
        let mut built = 0;
        let mut tables: Vec<Option<(std::sync::Arc<LampTables>, PackedFloats)>> = Vec::with_capacity(frame.lights.len());
        for (i, light) in frame.lights.iter().enumerate() {
            let Emitter::Profile { profile, frame: light_frame } = &light.emitter else {
                tables.push(None);
                continue;
            };
            let key = PoseKey::new(camera, light, sigma_t);
            if let Some((k, t, packed)) = &self.cache[i] {
                if k.matches(&key) {
                    tables.push(Some((t.clone(), packed.clone())));
                    continue;
                }
            }
            let gammas = gamma_range(camera, sub(light.position, camera.eye));
            let t = std::sync::Arc::new(build_lamp(
                &frame.profiles[*profile].profile,
                light_frame,
                &self.phase,
                sigma_t,
                camera.eye,
                light.position,
                camera.up,
                gammas,
                SliceLayout::DEFAULT,
            ));
            built += 1;
            let packed = PackedFloats::new(&t);
            self.cache[i] = Some((key, t.clone(), packed.clone()));
            tables.push(Some((t, packed)));
        }
        let mut lamps = vec![SliceLampGpu::default(); frame.lights.len().max(1)];
        let mut float_buffers: Vec<std::sync::Arc<Vec<u8>>> = Vec::new();
        let mut uints: Vec<u32> = Vec::new();
        for (i, entry) in tables.iter().enumerate() {
            let Some((t, packed)) = entry else { continue };
            let light = &frame.lights[i];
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
            for ch in 0..3 {
                let (n, w, c, e) = packed.kernels[t.channel_kernel[ch]];
                g.n_offset[ch] = n;
                g.w_hat_offset[ch] = w;
                g.coef_offset[ch] = c;
                g.end_offset[ch] = e;
                g.c[ch] = (sigma_t[ch] * fr.r0) as f32;
            }
            g.fine_offset = packed.fine;
            g.cells_offset = uints.len() as u32;
            uints.extend(&t.cell_offset);
            uints.extend(&t.cell_level);
            g.float_buffer = float_buffers.len() as u32;
            float_buffers.push(packed.bytes.clone());
        }
        let unused = std::sync::Arc::new(vec![0u8; 4]);
        float_buffers.resize(self.lamps as usize, unused);
        if uints.is_empty() {
            uints.push(0);
        }
        let present: Vec<&LampTables> = tables.iter().flatten().map(|(t, _)| t.as_ref()).collect();
        self.stats = crate::methods::FrameTableStats {
            built,
            kept: present.len() - built,
            slices: present.iter().map(|t| t.slices()).sum(),
            bytes: present.iter().map(|t| t.bytes()).sum(),
        };
        let mut out = vec![
            FrameBuffer { name: "slice_lamps", index: 0, bytes: std::sync::Arc::new(bytemuck::cast_slice(&lamps).to_vec()) },
            FrameBuffer { name: "slice_uints", index: 0, bytes: std::sync::Arc::new(bytemuck::cast_slice(&uints).to_vec()) },
        ];
        for (k, bytes) in float_buffers.into_iter().enumerate() {
            out.push(FrameBuffer { name: "slice_floats", index: k as u32, bytes });
        }
        Ok(out)
    }

    fn stats(&self) -> crate::methods::FrameTableStats {
        self.stats
    }
}
