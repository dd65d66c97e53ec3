//! Packs one frame's camera, medium and lights into the std430 layout of `shaders/frame.glsl`.

use crate::camera::CameraBasis;
use crate::scene::{Emitter, Light, Medium};

/// Bytes before the light array.
pub const HEADER_BYTES: usize = 64 + 8 * 16;
pub const LIGHT_BYTES: usize = 64;

/// `phase_layer`: the layer of the medium's phase function in the table array.
pub fn pack(camera: &CameraBasis, medium: &Medium, phase_layer: usize, lights: &[Light]) -> Vec<f32> {
    let mut out = Vec::with_capacity((HEADER_BYTES + LIGHT_BYTES * lights.len()) / 4);
    // mat4 is column-major in std430.
    let rows = camera.view_proj_rows();
    for col in 0..4 {
        for row in &rows {
            out.push(row[col] as f32);
        }
    }
    let mut vec4 = |v: [f64; 3], w: f64| out.extend([v[0] as f32, v[1] as f32, v[2] as f32, w as f32]);
    vec4(camera.eye, 1.0);
    vec4(camera.right.map(|c| c * camera.tan_half_h), 0.0);
    vec4(camera.up.map(|c| c * camera.tan_half_v), 0.0);
    vec4(camera.forward, 0.0);
    vec4(medium.extinction, 0.0);
    vec4(medium.scattering(), 0.0);
    out.extend([camera.width as f32, camera.height as f32, crate::camera::NEAR as f32, lights.len() as f32]);
    out.extend([medium.phase.shader_id() as f32, medium.phase.g() as f32, phase_layer as f32, 0.0]);
    // position (w: 0 point, 1 profile), intensity or scale (w: profile index), aim, up.
    for l in lights {
        let (kind, profile, frame) = match &l.emitter {
            Emitter::Point => (0.0, 0.0, None),
            Emitter::Profile { profile, frame } => (1.0, *profile as f32, Some(frame)),
        };
        out.extend([l.position[0] as f32, l.position[1] as f32, l.position[2] as f32, kind]);
        out.extend([l.intensity[0] as f32, l.intensity[1] as f32, l.intensity[2] as f32, profile]);
        let (aim, up) = frame.map(|f| (f.aim, f.up)).unwrap_or(([0.0, 0.0, 1.0], [0.0, 1.0, 0.0]));
        out.extend([aim[0] as f32, aim[1] as f32, aim[2] as f32, 0.0]);
        out.extend([up[0] as f32, up[1] as f32, up[2] as f32, 0.0]);
    }
    out
}
