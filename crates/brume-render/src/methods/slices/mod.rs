//! Profile lights by epipolar slice tables (the default for profile lights): built per lamp
//! from the eye's position (`build.rs`, f64 on the CPU), read by `shaders/profile_slices.glsl`
//! (mirrored in f64 by `lookup.rs`). docs/method.md, "Profile lights: epipolar slices".

pub mod build;
pub mod lookup;

use crate::camera::CameraBasis;
use brume_photometry::{LightFrame, Profile};
use brume_tables::vec3::{dot, normalize};
use brume_tables::Phase;
use build::{SliceFrame, SliceLayout};
use std::f64::consts::PI;

/// One lamp's tables, as f32, ready to upload.
pub struct LampTables {
    pub layout: SliceLayout,
    pub frame: SliceFrame,
    /// σt r0.
    pub c: f64,
    pub cell_offset: Vec<u32>,
    pub cell_level: Vec<u32>,
    pub n: Vec<f32>,
    pub w_hat: Vec<f32>,
    pub coef: Vec<f32>,
    pub fine: Vec<f32>,
    pub end: Vec<f32>,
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

/// Builds every table of one lamp for one eye position.
pub fn build_lamp(
    profile: &Profile,
    light: &LightFrame,
    phase: &Phase,
    sigma_t: f64,
    eye: [f64; 3],
    lamp: [f64; 3],
    gammas: (f64, f64),
    layout: SliceLayout,
) -> LampTables {
    let mut frame = SliceFrame::new(eye, lamp, gammas.0, gammas.1, 0.0);
    // The cells reach back to the margin before the ray's end, plus a step of γ (the widest
    // step is the last).
    let dg = frame.gamma_at(&layout, layout.gammas - 1) - frame.gamma_at(&layout, layout.gammas - 2);
    frame.end_span = ((lookup::MARGIN_STEPS + 2.0) * dg + lookup::MIN_MARGIN).min(PI);
    let c = sigma_t * frame.r0;
    let intensity = build::intensity_tables(profile, light, &frame, &layout);
    let kernel = build::kernel_tables(phase, c, &frame, &layout);
    let n = build::running_table(&intensity, &kernel, &layout);
    let w_hat = build::kernel_running(&kernel, &layout);
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    LampTables {
        layout,
        frame,
        c,
        cell_offset: intensity.cell_offset.clone(),
        cell_level: intensity.cell_level.clone(),
        n: f32s(&n),
        w_hat: f32s(&w_hat),
        coef: f32s(&kernel.coef),
        fine: f32s(&intensity.fine),
        end: f32s(&kernel.end),
    }
}

impl LampTables {
    pub fn lookup<'a>(&'a self, profile: &'a Profile, light: &'a LightFrame, phase: Phase) -> lookup::LampSlices<'a> {
        lookup::LampSlices {
            layout: self.layout,
            frame: self.frame,
            phase,
            c: self.c,
            cell_offset: &self.cell_offset,
            cell_level: &self.cell_level,
            n: &self.n,
            w_hat: &self.w_hat,
            coef: &self.coef,
            fine: &self.fine,
            end: &self.end,
            profile,
            light,
            indicator: std::cell::Cell::new(0.0),
        }
    }

    pub fn slices(&self) -> usize {
        self.cell_offset.len() + self.cell_level.iter().map(|&l| (1usize << l) - 1).sum::<usize>()
    }

    pub fn bytes(&self) -> usize {
        4 * (self.cell_offset.len()
            + self.cell_level.len()
            + self.n.len()
            + self.w_hat.len()
            + self.coef.len()
            + self.fine.len()
            + self.end.len())
    }
}
