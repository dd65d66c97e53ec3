//! The pinhole camera: pixel rays (f64, shared by the scatter shader's formula and the CPU
//! reference) and the raster projection (infinite reversed-z, so depth = NEAR / view distance
//! keeps f32 precision at every distance; the sky is depth 0).

use crate::scene::CameraDesc;
use brume_tables::vec3::{add, cross, dot, normalize, scale, sub, Vec3};

/// Near clipping plane, metres along the view axis. Geometry closer than this is not drawn
/// (by either renderer).
pub const NEAR: f64 = 0.05;

#[derive(Clone, Copy, Debug)]
pub struct CameraBasis {
    pub eye: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub tan_half_h: f64,
    pub tan_half_v: f64,
    pub width: u32,
    pub height: u32,
}

impl CameraBasis {
    /// The scene checks that `up` is not parallel to the view direction.
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> CameraBasis {
        let forward = normalize(sub(desc.look_at, desc.position));
        let right = normalize(cross(forward, desc.up));
        let up = cross(right, forward);
        let tan_half_v = (desc.vfov_deg.to_radians() / 2.0).tan();
        let tan_half_h = tan_half_v * width as f64 / height as f64;
        CameraBasis { eye: desc.position, forward, right, up, tan_half_h, tan_half_v, width, height }
    }

    /// Direction through the centre of pixel (i, j), j downwards; its forward component is 1.
    pub fn ray(&self, i: u32, j: u32) -> Vec3 {
        self.ray_at(i as f64 + 0.5, j as f64 + 0.5)
    }

    /// Direction through the image point (x, y) in pixels (a pixel's centre is (i + 0.5, j + 0.5)).
    pub fn ray_at(&self, px: f64, py: f64) -> Vec3 {
        let x = px / self.width as f64 * 2.0 - 1.0;
        let y = py / self.height as f64 * 2.0 - 1.0;
        add(self.forward, sub(scale(self.right, x * self.tan_half_h), scale(self.up, y * self.tan_half_v)))
    }

    /// World to clip, row-major: x_c = right·p / tan_h, y_c = -up·p / tan_v (Vulkan's y is down),
    /// z_c = NEAR, w_c = forward·p, with p relative to the eye.
    pub fn view_proj_rows(&self) -> [[f64; 4]; 4] {
        let row = |axis: Vec3, s: f64| {
            let a = scale(axis, s);
            [a[0], a[1], a[2], -dot(a, self.eye)]
        };
        [row(self.right, 1.0 / self.tan_half_h), row(self.up, -1.0 / self.tan_half_v), [0.0, 0.0, 0.0, NEAR], row(self.forward, 1.0)]
    }
}
