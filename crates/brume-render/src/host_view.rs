//! The host's view in compositor mode (`docs/compositor.md`): its camera given as view and
//! projection matrices, and its depth buffer turned into distances along brume's pixel rays,
//! for every usual projection convention: OpenGL's [-1, 1] or Vulkan's (and Direct3D's) [0, 1]
//! depth range, reversed or not, finite or infinite far plane. All in f64.
//!
//! Matrices are column-major (element `m[4 * column + row]`), right-handed, the camera looking
//! down its -z axis with +y up, and clip w = -z_view: what glm's `lookAt` and `perspective`
//! make. A projection maps a point at distance ζ in front of the camera (ζ = -z_view) to
//! ndc z = -A + B / ζ, with A = m[10] and B = m[14].

use crate::camera::CameraBasis;
use crate::error::{Error, Result};
use crate::scene::CameraDesc;
use brume_tables::vec3::{add, cross, dot, norm, scale, Vec3};

/// The depth range of normalised device coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthRange {
    /// Vulkan, Direct3D, OpenGL with `glClipControl(..., GL_ZERO_TO_ONE)`: window depth = ndc z.
    ZeroToOne,
    /// OpenGL's default: window depth = (ndc z + 1) / 2 (`glDepthRange(0, 1)`).
    MinusOneToOne,
}

/// How the host's depth buffer encodes distance: its range, whether near maps to 1 (reversed)
/// and its near and far planes (metres along the view axis; far may be +inf).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthProjection {
    pub range: DepthRange,
    pub reversed: bool,
    pub near: f64,
    pub far: f64,
}

impl DepthProjection {
    pub fn new(range: DepthRange, reversed: bool, near: f64, far: f64) -> Result<DepthProjection> {
        if !(near.is_finite() && near > 0.0 && far > near) {
            return Err(Error::Other(format!(
                "the depth projection's near = {near} and far = {far} m must satisfy 0 < near < far (far may be infinite)"
            )));
        }
        Ok(DepthProjection { range, reversed, near, far })
    }

    /// The depth convention of a projection matrix (column-major) in `range`.
    pub fn from_matrix(m: &[f64; 16], range: DepthRange) -> Result<DepthProjection> {
        perspective_shape(m)?;
        let (a, b) = (m[10], m[14]);
        let zeta = |ndc: f64| b / (ndc + a);
        let (lo, hi) = (ndc_of_window(range, 0.0), ndc_of_window(range, 1.0));
        let (z_lo, z_hi) = (zeta(lo), zeta(hi));
        let positive = |z: f64| z > 0.0 || z == f64::INFINITY;
        // At an infinite far plane the denominator is exactly 0 (its sign decides ±inf).
        let (z_lo, z_hi) = (if (lo + a) == 0.0 { f64::INFINITY } else { z_lo }, if (hi + a) == 0.0 { f64::INFINITY } else { z_hi });
        if !(positive(z_lo) && positive(z_hi)) || z_lo == z_hi {
            return Err(Error::Other(format!(
                "the projection matrix's depth terms m[10] = {a}, m[14] = {b} put the depth range {range:?} at {z_lo} and {z_hi} m: \
                 not a perspective projection in front of the camera for this depth range"
            )));
        }
        let reversed = z_lo > z_hi;
        let (near, far) = if reversed { (z_hi, z_lo) } else { (z_lo, z_hi) };
        DepthProjection::new(range, reversed, near, far)
    }

    /// The projection's A and B: ndc z = -A + B / ζ.
    fn terms(&self) -> (f64, f64) {
        let (n, f) = (self.near, self.far);
        let infinite = f == f64::INFINITY;
        match (self.range, self.reversed, infinite) {
            (DepthRange::ZeroToOne, false, false) => (f / (n - f), n * f / (n - f)),
            (DepthRange::ZeroToOne, false, true) => (-1.0, -n),
            (DepthRange::ZeroToOne, true, false) => (n / (f - n), n * f / (f - n)),
            (DepthRange::ZeroToOne, true, true) => (0.0, n),
            (DepthRange::MinusOneToOne, false, false) => ((f + n) / (n - f), 2.0 * n * f / (n - f)),
            (DepthRange::MinusOneToOne, false, true) => (-1.0, -2.0 * n),
            (DepthRange::MinusOneToOne, true, false) => ((f + n) / (f - n), 2.0 * n * f / (f - n)),
            (DepthRange::MinusOneToOne, true, true) => (1.0, 2.0 * n),
        }
    }

    /// The depth-buffer value that the host's clear leaves where nothing was drawn (the far
    /// plane): brume takes it as sky.
    pub fn sky_value(&self) -> f64 {
        if self.reversed {
            0.0
        } else {
            1.0
        }
    }

    /// The window depth (depth-buffer value, 0 to 1) of a point ζ metres along the view axis.
    pub fn window_depth(&self, zeta: f64) -> f64 {
        if zeta == f64::INFINITY {
            return self.sky_value();
        }
        let (a, b) = self.terms();
        let ndc = -a + b / zeta;
        match self.range {
            DepthRange::ZeroToOne => ndc,
            DepthRange::MinusOneToOne => (ndc + 1.0) / 2.0,
        }
    }

    /// Metres along the view axis of a depth-buffer value; +inf for the sky value. `None`
    /// for a value outside [0, 1] or one that lies nearer than the near plane or beyond the far.
    pub fn view_depth(&self, window: f64) -> Option<f64> {
        if !(0.0..=1.0).contains(&window) {
            return None;
        }
        if window == self.sky_value() {
            return Some(f64::INFINITY);
        }
        let (a, b) = self.terms();
        let zeta = b / (ndc_of_window(self.range, window) + a);
        // Rounding of the stored value may put a point on a plane a hair beyond it.
        let slack = 1e-6;
        (zeta >= self.near * (1.0 - slack) && zeta <= self.far * (1.0 + slack)).then_some(zeta)
    }

    /// Distances along each pixel's ray (metres, +inf for sky) of a depth buffer, row 0 at the
    /// top; the error names the first pixel that cannot be read.
    pub fn distances(&self, camera: &CameraBasis, depth: &[f32]) -> Result<Vec<f32>> {
        let w = camera.width as usize;
        let n = w * camera.height as usize;
        if depth.len() != n {
            return Err(Error::Other(format!("the depth buffer has {} values; the image has {n}", depth.len())));
        }
        let mut out = Vec::with_capacity(n);
        for (k, &u) in depth.iter().enumerate() {
            let zeta = self.view_depth(u as f64).ok_or_else(|| {
                Error::Other(format!(
                    "the depth buffer's value {u} at pixel ({}, {}) is not a depth of this projection ({self:?}): it must be \
                     in [0, 1], between the near and far planes",
                    k % w,
                    k / w
                ))
            })?;
            // The ray's forward component is 1: its length turns view depth into distance.
            out.push((zeta * norm(camera.ray((k % w) as u32, (k / w) as u32))) as f32);
        }
        Ok(out)
    }
}

fn ndc_of_window(range: DepthRange, window: f64) -> f64 {
    match range {
        DepthRange::ZeroToOne => window,
        DepthRange::MinusOneToOne => 2.0 * window - 1.0,
    }
}

/// The entries a symmetric perspective projection has as zeros, and w = -z_view.
fn perspective_shape(m: &[f64; 16]) -> Result<()> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(Error::Other(format!("the projection matrix {m:?} is not finite")));
    }
    let zero = [1, 2, 3, 4, 6, 7, 8, 9, 12, 13, 15];
    let scale = m[0].abs().max(m[5].abs());
    if let Some(&k) = zero.iter().find(|&&k| m[k].abs() > 1e-6 * scale.max(1.0)) {
        return Err(Error::Other(format!(
            "the projection matrix's m[{k}] = {} must be 0: brume takes a symmetric (on-axis) perspective projection, \
             column-major, with clip w = -z_view",
            m[k]
        )));
    }
    if (m[11] + 1.0).abs() > 1e-6 {
        return Err(Error::Other(format!(
            "the projection matrix's m[11] = {} must be -1 (clip w = -z_view; column-major, right-handed)",
            m[11]
        )));
    }
    if !(m[0] > 0.0 && m[5] != 0.0) {
        return Err(Error::Other(format!("the projection matrix's m[0] = {} must be > 0 and m[5] = {} not 0", m[0], m[5])));
    }
    Ok(())
}

/// The camera of a view matrix (world to view) and a projection matrix, both column-major,
/// for an image of `width` × `height`. The image's top row is the view's +y side, whatever
/// the sign of m[5] (Vulkan hosts often flip it); an OpenGL host that reads its images bottom
/// row first flips its rows before handing them over.
pub fn camera_from_matrices(view: &[f64; 16], projection: &[f64; 16], width: u32, height: u32) -> Result<CameraDesc> {
    if view.iter().any(|v| !v.is_finite()) {
        return Err(Error::Other(format!("the view matrix {view:?} is not finite")));
    }
    if [view[3], view[7], view[11], view[15] - 1.0].iter().any(|v| v.abs() > 1e-6) {
        return Err(Error::Other("the view matrix's last row must be (0, 0, 0, 1) (column-major: m[3], m[7], m[11], m[15])".into()));
    }
    let row = |r: usize| -> Vec3 { [view[r], view[4 + r], view[8 + r]] };
    let (right, up, back) = (row(0), row(1), row(2));
    let orthonormal = [right, up, back].iter().all(|a| (norm(*a) - 1.0).abs() < 1e-4)
        && [dot(right, up), dot(up, back), dot(back, right)].iter().all(|d| d.abs() < 1e-4)
        && dot(cross(right, up), back) > 0.0;
    if !orthonormal {
        return Err(Error::Other(
            "the view matrix must be a rotation and a translation (world to view, right-handed): no scale, shear or mirror".into(),
        ));
    }
    perspective_shape(projection)?;
    let t = [view[12], view[13], view[14]];
    let eye = scale(add(add(scale(right, t[0]), scale(up, t[1])), scale(back, t[2])), -1.0);
    let tan_half_v = 1.0 / projection[5].abs();
    let matrix_aspect = projection[5].abs() / projection[0];
    let image_aspect = width as f64 / height as f64;
    if (matrix_aspect / image_aspect - 1.0).abs() > 1e-4 {
        return Err(Error::Other(format!(
            "the projection matrix's aspect ratio |m[5]| / m[0] = {matrix_aspect:.6} differs from the image's {width}/{height} = \
             {image_aspect:.6}: brume's pixels are square"
        )));
    }
    let vfov_deg = (2.0 * tan_half_v.atan()).to_degrees();
    Ok(CameraDesc { position: eye, look_at: add(eye, scale(back, -1.0)), up, vfov_deg })
}

#[cfg(test)]
mod tests {
    use super::*;
    use brume_tables::vec3::{normalize, sub};

    const CONVENTIONS: [(DepthRange, bool); 4] = [
        (DepthRange::ZeroToOne, false),
        (DepthRange::ZeroToOne, true),
        (DepthRange::MinusOneToOne, false),
        (DepthRange::MinusOneToOne, true),
    ];

    /// glm's perspective for each convention (column-major), near and far in metres.
    fn glm_perspective(range: DepthRange, reversed: bool, fovy: f64, aspect: f64, n: f64, f: f64) -> [f64; 16] {
        let t = (fovy / 2.0).tan();
        let mut m = [0.0; 16];
        m[0] = 1.0 / (aspect * t);
        m[5] = 1.0 / t;
        m[11] = -1.0;
        // Reversed: the same projection with near and far swapped (the usual way to build it).
        let (n, f) = if reversed { (f, n) } else { (n, f) };
        match (range, n.is_infinite(), f.is_infinite()) {
            (DepthRange::ZeroToOne, false, false) => (m[10], m[14]) = (f / (n - f), -(f * n) / (f - n)),
            (DepthRange::ZeroToOne, false, true) => (m[10], m[14]) = (-1.0, -n),
            (DepthRange::ZeroToOne, true, false) => (m[10], m[14]) = (0.0, f),
            (DepthRange::MinusOneToOne, false, false) => (m[10], m[14]) = (-(f + n) / (f - n), -(2.0 * f * n) / (f - n)),
            (DepthRange::MinusOneToOne, false, true) => (m[10], m[14]) = (-1.0, -2.0 * n),
            (DepthRange::MinusOneToOne, true, false) => (m[10], m[14]) = (1.0, 2.0 * f),
            _ => unreachable!(),
        }
        m
    }

    #[test]
    fn matrices_give_back_their_near_far_and_direction() {
        for (range, reversed) in CONVENTIONS {
            for far in [300.0, f64::INFINITY] {
                let m = glm_perspective(range, reversed, 0.8, 16.0 / 9.0, 0.1, far);
                let p = DepthProjection::from_matrix(&m, range).unwrap();
                assert_eq!((p.range, p.reversed), (range, reversed), "{m:?}");
                assert!((p.near - 0.1).abs() < 1e-12 && (p.far == far || (p.far / far - 1.0).abs() < 1e-12), "{p:?}");
                let (a, b) = p.terms();
                assert!((a - m[10]).abs() < 1e-9 && (b / m[14] - 1.0).abs() < 1e-9, "{range:?} {reversed}: {a} {b} vs {m:?}");
            }
        }
    }

    /// The depth-buffer path gives the distances of the metres path, within what the f32 depth
    /// value can carry: |Δζ| ≤ 2 ulp(u) |dζ/du|.
    #[test]
    fn every_convention_gives_the_metres_within_f32() {
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (range, reversed) in CONVENTIONS {
            for far in [500.0, f64::INFINITY] {
                let p = DepthProjection::new(range, reversed, 0.1, far).unwrap();
                for _ in 0..2000 {
                    let zeta = (0.1 * 10f64.powf(4.0 * rand())).min(if far.is_finite() { 499.0 } else { 1e9 });
                    let u = p.window_depth(zeta) as f32;
                    let back = p.view_depth(u as f64).unwrap();
                    let ulp = (u.abs().max(f32::MIN_POSITIVE) * f32::EPSILON) as f64;
                    let (_, b) = p.terms();
                    let dndc_du = if range == DepthRange::MinusOneToOne { 2.0 } else { 1.0 };
                    let slope = zeta * zeta / b.abs() * dndc_du;
                    assert!((back - zeta).abs() <= 2.0 * ulp * slope + 1e-12 * zeta, "{p:?}: ζ {zeta} → u {u} → {back}");
                }
                assert_eq!(p.view_depth(p.sky_value()), Some(f64::INFINITY));
                assert_eq!(p.view_depth(1.5), None);
                assert_eq!(p.view_depth(f64::NAN), None);
            }
        }
    }

    #[test]
    fn bad_matrices_are_refused_with_the_entry() {
        let good = glm_perspective(DepthRange::ZeroToOne, false, 0.8, 2.0, 0.1, 100.0);
        let mut off_axis = good;
        off_axis[8] = 0.2;
        assert!(DepthProjection::from_matrix(&off_axis, DepthRange::ZeroToOne).unwrap_err().to_string().contains("m[8]"));
        let mut ortho = good;
        (ortho[11], ortho[15]) = (0.0, 1.0);
        assert!(DepthProjection::from_matrix(&ortho, DepthRange::ZeroToOne).is_err());
        // (A matrix read in the wrong range still looks like a perspective one, with other
        // planes: the host must name its range; docs/compositor.md.)
        let mut behind = good;
        behind[14] = -behind[14];
        assert!(DepthProjection::from_matrix(&behind, DepthRange::ZeroToOne).unwrap_err().to_string().contains("in front of the camera"));
        assert!(DepthProjection::new(DepthRange::ZeroToOne, false, 0.0, 10.0).is_err());
        assert!(DepthProjection::new(DepthRange::ZeroToOne, false, 1.0, 1.0).is_err());
    }

    /// glm's lookAt (column-major world-to-view).
    fn look_at(eye: Vec3, centre: Vec3, up: Vec3) -> [f64; 16] {
        let f = normalize(sub(centre, eye));
        let s = normalize(cross(f, up));
        let u = cross(s, f);
        [s[0], u[0], -f[0], 0.0, s[1], u[1], -f[1], 0.0, s[2], u[2], -f[2], 0.0, -dot(s, eye), -dot(u, eye), dot(f, eye), 1.0]
    }

    #[test]
    fn matrices_give_the_camera_of_position_look_at_and_vfov() {
        let desc = CameraDesc { position: [3.0, 1.2, -4.0], look_at: [-2.0, 0.5, -30.0], up: [0.0, 1.0, 0.0], vfov_deg: 50.0 };
        let view = look_at(desc.position, desc.look_at, desc.up);
        for flip in [1.0, -1.0] {
            let mut proj = glm_perspective(DepthRange::ZeroToOne, true, 50f64.to_radians(), 640.0 / 360.0, 0.1, f64::INFINITY);
            proj[5] *= flip;
            let got = camera_from_matrices(&view, &proj, 640, 360).unwrap();
            let (a, b) = (CameraBasis::new(&desc, 640, 360), CameraBasis::new(&got, 640, 360));
            for (i, j) in [(0, 0), (639, 0), (320, 180), (17, 359)] {
                let d = norm(sub(a.ray(i, j), b.ray(i, j)));
                assert!(d < 1e-9, "pixel ({i}, {j}): rays differ by {d}");
            }
            assert!(norm(sub(a.eye, b.eye)) < 1e-9);
        }
        let proj = glm_perspective(DepthRange::ZeroToOne, false, 0.8, 1.0, 0.1, 100.0);
        assert!(camera_from_matrices(&view, &proj, 640, 360).unwrap_err().to_string().contains("aspect ratio"));
        let mut scaled = view;
        scaled[0] *= 2.0;
        assert!(camera_from_matrices(&scaled, &proj, 640, 640).unwrap_err().to_string().contains("rotation"));
    }
}
