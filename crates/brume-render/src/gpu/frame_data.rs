//! One frame's camera, medium and lights as the shaders read them: a [`FrameHeader`] followed
//! by one [`GpuLight`] per light (std430; `gpu/layout.rs`).

use crate::camera::CameraBasis;
use crate::gpu::layout::{FrameHeader, GpuLight};
use crate::scene::{Emitter, Light, Medium};

/// `phase_layer`: the layer of the medium's phase function in the table array.
pub fn header(camera: &CameraBasis, medium: &Medium, phase_layer: usize, light_count: usize) -> FrameHeader {
    // mat4 is column-major in std430.
    let rows = camera.view_proj_rows();
    let mut view_proj = [[0.0f32; 4]; 4];
    for (col, column) in view_proj.iter_mut().enumerate() {
        for (row, r) in rows.iter().enumerate() {
            column[row] = r[col] as f32;
        }
    }
    let vec4 = |v: [f64; 3], w: f64| [v[0] as f32, v[1] as f32, v[2] as f32, w as f32];
    FrameHeader {
        view_proj,
        eye: vec4(camera.eye, 1.0),
        right: vec4(camera.right.map(|c| c * camera.tan_half_h), 0.0),
        up: vec4(camera.up.map(|c| c * camera.tan_half_v), 0.0),
        forward: vec4(camera.forward, 0.0),
        sigma_t: vec4(medium.extinction, 0.0),
        sigma_s: vec4(medium.scattering(), 0.0),
        width: camera.width,
        height: camera.height,
        near: crate::camera::NEAR as f32,
        light_count: light_count as u32,
        phase_model: medium.phase.shader_id(),
        phase_g: medium.phase.g() as f32,
        table_layer: phase_layer as u32,
        pad0: 0,
    }
}

pub fn light(l: &Light) -> GpuLight {
    let f = |v: [f64; 3]| v.map(|c| c as f32);
    let (profile, frame) = match &l.emitter {
        Emitter::Point => (0, None),
        Emitter::Profile { profile, frame } => (*profile as u32, Some(frame)),
    };
    let (aim, up) = frame.map(|fr| (fr.aim, fr.up)).unwrap_or(([0.0, 0.0, 1.0], [0.0, 1.0, 0.0]));
    GpuLight {
        position: f(l.position),
        kind: l.kind().gpu_id(),
        intensity: f(l.intensity),
        profile,
        aim: f(aim),
        pad0: 0.0,
        up: f(up),
        pad1: 0.0,
    }
}

/// Bytes of the frame data (a uniform buffer) for room for `lights` lights (at least one: the
/// shader's array has at least one element).
pub fn bytes(lights: usize) -> u64 {
    (std::mem::size_of::<FrameHeader>() + std::mem::size_of::<GpuLight>() * lights.max(1)) as u64
}

/// The most lights whose frame data fits `uniform_bytes`.
pub fn lights_fitting(uniform_bytes: u64) -> u64 {
    uniform_bytes.saturating_sub(std::mem::size_of::<FrameHeader>() as u64) / std::mem::size_of::<GpuLight>() as u64
}
