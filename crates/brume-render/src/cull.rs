//! Light culling with a guaranteed error (issue 13, `docs/culling.md`). Per screen tile, every
//! light gets the bound of `brume_tables::cull` on the airlight it can add to any of the tile's
//! rays; the tile's list holds the lights in decreasing order of that bound, each with the sum of
//! the bounds of the lights after it. The scatter pass evaluates a pixel's lights in that order
//! and stops as soon as what is left is at most ε times what the pixel already has, so that
//! the light it leaves out is below ε of the pixel's total, in every pixel, by construction.
//!
//! The raster pass culls the surfaces' lighting the same way, from lists of its own (ordered by
//! `LightFromTile::surface_bound`): ε is shared, `SURFACE_SHARE` of it to the surfaces and the
//! rest to the airlight, so that what both leave out together stays below ε of the pixel.
//!
//! The bound is computed in f64 and stored rounded up to f32. The tile's depths are not known
//! before the frame runs, so each tile has one list per depth bucket (`DEPTH_BUCKETS`): a pixel
//! whose surface is at most D metres away uses the list made for rays of length D, in which a
//! light far beyond the surface has a small bound. The last bucket is the sky (+∞).

use crate::camera::CameraBasis;
use crate::scene::{Light, Medium, ProfileRef};
use brume_tables::cull::{LightFromTile, RayGrid, TileCone};
use brume_tables::vec3::{angle, normalize, sub};

/// Culling's settings, fixed when a renderer is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CullSettings {
    /// The largest fraction of a pixel's total that the lights left out may add.
    pub epsilon: f64,
    /// Side of a square tile, pixels.
    pub tile: u32,
}

/// The default: what is left out stays below 1e-4 of each pixel's total.
pub const DEFAULT_EPSILON: f64 = 1e-4;
pub const DEFAULT_TILE: u32 = 16;
/// Fewer lights than this are not worth a list: culling is left out of the shader.
pub const MIN_LIGHTS: usize = 4;
/// The part of ε that the raster pass may leave out of a pixel's surface light; the scatter
/// pass leaves out at most the rest of ε of the pixel's total. A surface light costs the
/// raster pass far less than a light's airlight costs the scatter pass, so it takes the
/// smaller share.
pub const SURFACE_SHARE: f64 = 0.1;

impl Default for CullSettings {
    fn default() -> Self {
        CullSettings { epsilon: DEFAULT_EPSILON, tile: DEFAULT_TILE }
    }
}

/// The per-frame buffer of the tile lists, bound in the scatter pass.
pub const TILE_LISTS: crate::methods::FrameBinding =
    crate::methods::FrameBinding { name: "tile_lights", element: crate::methods::FrameElement::Uint, array: false, count: 1 };

/// The macro definitions, for the scatter pass and the raster pass, of culling an image
/// `width` × `height` pixels.
pub fn defines(settings: &CullSettings, width: u32, height: u32) -> Vec<(String, String)> {
    let (nx, ny) = tile_counts(width, height, settings.tile);
    vec![
        ("CULL".into(), "1".into()),
        ("CULL_TILE".into(), format!("{}u", settings.tile)),
        ("CULL_TILES_X".into(), format!("{nx}u")),
        ("CULL_EPSILON".into(), format!("{:e}", settings.epsilon * (1.0 - SURFACE_SHARE))),
        ("CULL_SURFACE_EPSILON".into(), format!("{:e}", settings.epsilon * SURFACE_SHARE)),
        // The surface lists' heads follow the airlight lists' (`build`).
        ("CULL_SURFACE_HEADS".into(), format!("{}u", nx * ny * DEPTH_BUCKETS.len() as u32)),
        ("CULL_BUCKETS".into(), format!("{}u", DEPTH_BUCKETS.len())),
        ("CULL_BUCKET_OF_D".into(), bucket_expression()),
    ]
}

/// The GLSL expression of a pixel's depth bucket, from its distance `d`: the number of finite
/// bucket depths it lies beyond, from `DEPTH_BUCKETS` (so that both sides use the same numbers).
fn bucket_expression() -> String {
    let terms: Vec<String> = DEPTH_BUCKETS.iter().filter(|b| b.is_finite()).map(|b| format!("uint(d > {b:?})")).collect();
    format!("({})", terms.join(" + "))
}

/// The depths of the buckets, metres (`scatter.comp` picks a pixel's by `bucket_expression`).
pub const DEPTH_BUCKETS: [f64; 6] = [3.0, 10.0, 30.0, 100.0, 300.0, f64::INFINITY];

/// The tiles along x and y of an image.
pub fn tile_counts(width: u32, height: u32, tile: u32) -> (u32, u32) {
    (width.div_ceil(tile), height.div_ceil(tile))
}

/// The cone of a tile's rays: around the ray through its centre, out to its corners (a
/// circular cone is convex, so holding the four corner rays it holds every ray between them).
pub fn tile_cone(camera: &CameraBasis, tx: u32, ty: u32, tile: u32) -> TileCone {
    let (x0, y0) = ((tx * tile) as f64, (ty * tile) as f64);
    let (x1, y1) = (((tx + 1) * tile).min(camera.width) as f64, ((ty + 1) * tile).min(camera.height) as f64);
    let axis = normalize(camera.ray_at((x0 + x1) / 2.0, (y0 + y1) / 2.0));
    let half_angle = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)].iter().map(|&(x, y)| angle(axis, camera.ray_at(x, y))).fold(0.0, f64::max);
    TileCone { eye: camera.eye, axis, half_angle, max_distance: f64::INFINITY }
}

/// The rays through a tile's pixel centres (`CameraBasis::ray`), the only rays the scatter pass
/// evaluates: a lamp seen inside the tile's cone but between them gets a finite bound (far
/// street lamps along the road all lie in the cone of the tiles at the vanishing point).
pub fn tile_grid(camera: &CameraBasis, tx: u32, ty: u32, tile: u32) -> RayGrid {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let nx = tile.min(camera.width - tx * tile);
    let ny = tile.min(camera.height - ty * tile);
    // x = ndc_x · tan_h; y = −ndc_y · tan_v, so the tile's last row has the smallest y.
    let x0 = (((tx * tile) as f64 + 0.5) / w * 2.0 - 1.0) * camera.tan_half_h;
    let y0 = -((((ty * tile + ny - 1) as f64) + 0.5) / h * 2.0 - 1.0) * camera.tan_half_v;
    RayGrid {
        right: camera.right,
        up: camera.up,
        forward: camera.forward,
        x0,
        dx: 2.0 * camera.tan_half_h / w,
        nx,
        y0,
        dy: 2.0 * camera.tan_half_v / h,
        ny,
    }
}

/// The next f32 at or above `x` (x ≥ 0).
fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x {
        f32::from_bits(f.to_bits() + 1)
    } else {
        f
    }
}

/// One frame's tile lists, as the two passes read them (`uint` words): per tile and depth
/// bucket the airlight list's first word and length, then the same for the surface lists, then
/// the lists, each entry the light's index and the bits of the f32 bound of the lights after it.
pub struct TileLists {
    pub words: Vec<u32>,
    /// Per tile, the lights whose bound is not 0 (a light of zero intensity, or in a medium
    /// that does not scatter, is left out of the list).
    pub listed: Vec<u32>,
}

pub fn build(camera: &CameraBasis, lights: &[Light], profiles: &[ProfileRef], medium: &Medium, settings: &CullSettings) -> TileLists {
    let (nx, ny) = tile_counts(camera.width, camera.height, settings.tile);
    let tiles = (nx * ny) as usize;
    let buckets = DEPTH_BUCKETS.len();
    let maxima: Vec<[f64; 3]> = lights.iter().map(|l| l.max_intensity(profiles)).collect();
    let scattering = medium.scattering();
    let mut words = vec![0u32; 4 * tiles * buckets];
    let mut listed = Vec::with_capacity(tiles);
    let mut bounds: Vec<(f64, u32)> = Vec::with_capacity(lights.len());
    let mut seen = Vec::with_capacity(lights.len());
    for ty in 0..ny {
        for tx in 0..nx {
            let k = (ty * nx + tx) as usize;
            let cone = tile_cone(camera, tx, ty, settings.tile);
            let grid = tile_grid(camera, tx, ty, settings.tile);
            // Per light: where the tile sees it, and the largest medium factor of its channels.
            seen.clear();
            for (light, max) in lights.iter().zip(&maxima) {
                let s = LightFromTile::new(&cone, light.position).at_least(grid.angle_lower_bound(sub(light.position, camera.eye)));
                let factor = (0..3)
                    .map(|c| {
                        if scattering[c] == 0.0 || max[c] == 0.0 {
                            0.0
                        } else {
                            s.medium_factor(max[c], medium.extinction[c], scattering[c], &medium.phase)
                        }
                    })
                    .fold(0.0, f64::max);
                seen.push((s, factor));
            }
            for (b, &depth) in DEPTH_BUCKETS.iter().enumerate() {
                bounds.clear();
                for (i, (s, factor)) in seen.iter().enumerate() {
                    if *factor > 0.0 {
                        bounds.push((factor * s.inverse_square_bound(depth), i as u32));
                    }
                }
                push_list(&mut words, 2 * (k * buckets + b), &mut bounds);
                if depth == f64::INFINITY {
                    listed.push(bounds.len() as u32);
                }
                // A surface in this bucket is beyond the bucket before's depth.
                let near = if b == 0 { 0.0 } else { DEPTH_BUCKETS[b - 1] };
                bounds.clear();
                for (i, ((s, _), max)) in seen.iter().zip(&maxima).enumerate() {
                    let bound = (0..3).map(|c| s.surface_bound(max[c], medium.extinction[c], near, depth)).fold(0.0, f64::max);
                    if bound > 0.0 {
                        bounds.push((bound, i as u32));
                    }
                }
                push_list(&mut words, 2 * ((tiles + k) * buckets + b), &mut bounds);
            }
        }
    }
    TileLists { words, listed }
}

/// Appends one list to `words` and writes its head (first word, length) at `head`: the lights
/// of `bounds` largest first (+∞ before all; ties by index, so that the order is reproducible),
/// each with the sum of the bounds after it, summed from the end (the smallest first).
fn push_list(words: &mut Vec<u32>, head: usize, bounds: &mut [(f64, u32)]) {
    bounds.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    words[head] = words.len() as u32;
    words[head + 1] = bounds.len() as u32;
    let first = words.len();
    words.extend(bounds.iter().flat_map(|&(_, i)| [i, 0]));
    let mut rest = 0.0;
    for (j, &(b, _)) in bounds.iter().enumerate().rev() {
        words[first + 2 * j + 1] = f32_up(rest).to_bits();
        rest += b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{CameraDesc, Emitter};

    fn camera() -> CameraBasis {
        let desc = CameraDesc { position: [0.0, 1.2, 0.0], look_at: [0.0, 1.0, -50.0], up: [0.0, 1.0, 0.0], vfov_deg: 45.0 };
        CameraBasis::new(&desc, 100, 60)
    }

    #[test]
    fn a_tile_cone_holds_every_ray_of_its_pixels() {
        let cam = camera();
        for (tx, ty) in [(0, 0), (3, 2), (6, 3)] {
            let cone = tile_cone(&cam, tx, ty, 16);
            for k in 0..=32 {
                for l in 0..=32 {
                    let x = ((tx * 16) as f64 + k as f64 / 2.0).min(100.0);
                    let y = ((ty * 16) as f64 + l as f64 / 2.0).min(60.0);
                    let r = normalize(cam.ray_at(x, y));
                    assert!(
                        angle(cone.axis, r) <= cone.half_angle * (1.0 + 1e-12),
                        "tile ({tx}, {ty}): ray at ({x}, {y}) is outside its cone"
                    );
                }
            }
        }
    }

    #[test]
    fn a_tile_grid_holds_exactly_its_pixel_centres_rays() {
        let cam = camera();
        for (tx, ty) in [(0, 0), (3, 2), (6, 3)] {
            let g = tile_grid(&cam, tx, ty, 16);
            assert_eq!((g.nx, g.ny), (16.min(100 - tx * 16), 16.min(60 - ty * 16)));
            let mut found = 0;
            for i in 0..g.nx {
                for j in 0..g.ny {
                    let (x, y) = (g.x0 + g.dx * i as f64, g.y0 + g.dy * j as f64);
                    let grid_ray = normalize(brume_tables::vec3::add(
                        g.forward,
                        brume_tables::vec3::add(brume_tables::vec3::scale(g.right, x), brume_tables::vec3::scale(g.up, y)),
                    ));
                    // Row j of the grid is the tile's row (ny − 1 − j) from the top.
                    let pixel = normalize(cam.ray(tx * 16 + i, ty * 16 + g.ny - 1 - j));
                    assert!(angle(grid_ray, pixel) < 1e-12, "tile ({tx}, {ty}), grid point ({i}, {j})");
                    found += 1;
                }
            }
            assert_eq!(found, g.nx * g.ny);
        }
    }

    #[test]
    fn lists_are_in_decreasing_bound_with_the_rest_after_each() {
        let cam = camera();
        let medium = Medium { extinction: [0.03; 3], albedo: [0.9; 3], phase: brume_tables::Phase::Isotropic };
        let light = |z: f64, cd: f64| Light { position: [3.0, 5.0, z], intensity: [cd; 3], emitter: Emitter::Point };
        let lights = vec![light(-300.0, 5000.0), light(-20.0, 5000.0), light(-60.0, 0.0), light(30.0, 3000.0)];
        let lists = build(&cam, &lights, &[], &medium, &CullSettings::default());
        let (nx, ny) = tile_counts(100, 60, 16);
        assert_eq!(lists.listed.len(), (nx * ny) as usize);
        // The airlight lists, then the surface lists (the same three lights).
        for k in 0..2 * (nx * ny) as usize * DEPTH_BUCKETS.len() {
            let (base, n) = (lists.words[2 * k] as usize, lists.words[2 * k + 1] as usize);
            assert_eq!(n, 3, "the dark light is left out, every other one listed");
            let rests: Vec<f32> = (0..n).map(|j| f32::from_bits(lists.words[base + 2 * j + 1])).collect();
            assert!(rests.windows(2).all(|w| w[0] >= w[1]) && rests[n - 1] == 0.0, "{rests:?}");
            assert!(!(0..n).any(|j| lists.words[base + 2 * j] == 2));
        }
    }
}
