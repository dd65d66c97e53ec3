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
//! A list is cut after the entry at which every pixel is sure to stop (`LOWER_BOUND_MARGIN`):
//! the lights after it are never evaluated, and a profile lamp in no list needs no slice tables
//! this frame (`TileLists::needed`), so the host's work too grows with the lights that matter.
//!
//! The bound is computed in f64 and stored rounded up to f32. The tile's depths are not known
//! before the frame runs, so each tile has one list per depth bucket (`DEPTH_BUCKETS`): a pixel
//! whose surface is at most D metres away uses the list made for rays of length D, in which a
//! light far beyond the surface has a small bound. The last bucket is the sky (+∞).

use crate::camera::CameraBasis;
use crate::scene::{Emitter, Light, Medium, ProfileRef};
use brume_tables::cull::{airlight_lower_bound, tile_airlight_lower_bound, LightFromTile, RayGrid, TileCone, GRID_ANGLE_SLACK};
use brume_tables::vec3::{angle, normalize, sub};
use rayon::prelude::*;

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

impl CullSettings {
    /// The part of ε that the scatter pass may leave out of a pixel's total (`CULL_EPSILON`).
    pub fn airlight_epsilon(&self) -> f64 {
        self.epsilon * (1.0 - SURFACE_SHARE)
    }

    /// The part of ε that the raster pass may leave out of a surface's light
    /// (`CULL_SURFACE_EPSILON`).
    pub fn surface_epsilon(&self) -> f64 {
        self.epsilon * SURFACE_SHARE
    }
}

/// How much of a light's lower bound on its airlight (`cull::airlight_lower_bound`) the host
/// counts on when it cuts a list: a pixel's f32 airlight may fall short of the exact value by
/// its method's error (at most 1e-3), and this leaves 50 %.
pub const LOWER_BOUND_MARGIN: f64 = 0.5;

/// How many point lights of each list get the lower bound from where the tile sees them
/// (`cull::tile_airlight_lower_bound`, 24 exponentials and phase values each); the rest count
/// with the bound for any ray (`cull::airlight_lower_bound`, one per light and bucket). On the
/// city at 1280×720 three give the same lamps their tables as eight (22 of 52), and the lists
/// take the host 0.62 s per moving frame instead of 1.05 s (0.51 s with none).
const TILE_LOWER_BOUNDS: usize = 3;

/// The least length of a ray in depth bucket `b` (`nearest` for the first).
fn bucket_length(b: usize, nearest: f64) -> f64 {
    if b == 0 {
        nearest
    } else {
        DEPTH_BUCKETS[b - 1]
    }
}

/// The per-frame buffer of the tile lists, bound in the scatter pass.
pub const TILE_LISTS: crate::methods::FrameBinding =
    crate::methods::FrameBinding { name: "tile_lights", element: crate::methods::FrameElement::Uint };

/// The macro definitions, for the scatter pass and the raster pass, of culling an image
/// `width` × `height` pixels.
pub fn defines(settings: &CullSettings, width: u32, height: u32) -> Vec<(String, String)> {
    let (nx, ny) = tile_counts(width, height, settings.tile);
    vec![
        ("CULL".into(), "1".into()),
        ("CULL_TILE".into(), format!("{}u", settings.tile)),
        ("CULL_TILES_X".into(), format!("{nx}u")),
        ("CULL_EPSILON".into(), format!("{:e}", settings.airlight_epsilon())),
        ("CULL_SURFACE_EPSILON".into(), format!("{:e}", settings.surface_epsilon())),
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
    /// Per tile, the lights of its sky list: those whose bound is not 0 (a light of zero
    /// intensity, or in a medium that does not scatter, is left out) up to where every pixel
    /// stops.
    pub listed: Vec<u32>,
    /// Per light: whether any airlight list holds it (whether a pixel may evaluate it).
    pub needed: Vec<bool>,
}

/// The tile lists of one frame. `nearest`: the least distance of any pixel's surface (the near
/// plane's, `camera::NEAR`; 0 when the host gives the distances, in compositor mode).
/// `outside[i]` (where it is given): light i is in no airlight list, as the scatter pass reads
/// it from its pixel records in a loop of its own (the surface lists still hold it).
pub fn build(
    camera: &CameraBasis,
    lights: &[Light],
    outside: &[bool],
    profiles: &[ProfileRef],
    medium: &Medium,
    settings: &CullSettings,
    nearest: f64,
) -> TileLists {
    let (nx, ny) = tile_counts(camera.width, camera.height, settings.tile);
    let tiles = (nx * ny) as usize;
    let buckets = DEPTH_BUCKETS.len();
    let maxima: Vec<[f64; 3]> = lights.iter().map(|l| l.max_intensity(profiles)).collect();
    let scattering = medium.scattering();
    // Per light and bucket, per channel, the least airlight it adds to a ray at least as long as
    // the bucket before's depth (0 for profile lights, which may be dark in any direction).
    let lower: Vec<Vec<[f64; 3]>> = lights
        .iter()
        .zip(&maxima)
        .map(|(light, max)| {
            let r0 = brume_tables::vec3::norm(sub(light.position, camera.eye));
            (0..buckets)
                .map(|b| match light.emitter {
                    Emitter::Point => {
                        let length = bucket_length(b, nearest);
                        [0, 1, 2].map(|c| airlight_lower_bound(r0, length, max[c], medium.extinction[c], scattering[c], &medium.phase))
                    }
                    Emitter::Profile { .. } => [0.0; 3],
                })
                .collect()
        })
        .collect();
    let cut_epsilon = settings.airlight_epsilon() * LOWER_BOUND_MARGIN;
    // Each tile's lists on their own (in parallel), then put together in tile order.
    let tile_lists: Vec<OneTile> = (0..nx * ny)
        .into_par_iter()
        .map(|k| {
            let (tx, ty) = (k % nx, k / nx);
            let cone = tile_cone(camera, tx, ty, settings.tile);
            let grid = tile_grid(camera, tx, ty, settings.tile);
            let mut out = OneTile { entries: Vec::new(), lengths: Vec::with_capacity(2 * buckets), sky_listed: 0 };
            // Per light: where the tile sees it, and the largest medium factor of its channels.
            let seen: Vec<(LightFromTile, f64)> = lights
                .iter()
                .zip(&maxima)
                .map(|(light, max)| {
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
                    (s, factor)
                })
                .collect();
            let mut bounds: Vec<(f64, u32)> = Vec::with_capacity(lights.len());
            // The airlight lists, one per bucket.
            for (b, &depth) in DEPTH_BUCKETS.iter().enumerate() {
                bounds.clear();
                for (i, (s, factor)) in seen.iter().enumerate() {
                    if *factor > 0.0 && !outside.get(i).copied().unwrap_or(false) {
                        bounds.push((factor * s.inverse_square_bound(depth), i as u32));
                    }
                }
                // The first point lights of the list (the near ones, which carry the sum) get the
                // tighter bound from where this tile sees them.
                let length = bucket_length(b, nearest);
                let mut tile_bounds_left = TILE_LOWER_BOUNDS;
                let kept = push_list(&mut out.entries, &mut bounds, cut_epsilon, |i| {
                    let i = i as usize;
                    let plain = lower[i][b];
                    if !matches!(lights[i].emitter, Emitter::Point) || tile_bounds_left == 0 {
                        return plain;
                    }
                    tile_bounds_left -= 1;
                    let s = &seen[i].0;
                    let phi = angle(sub(lights[i].position, camera.eye), cone.axis);
                    let (gamma_min, gamma_max) = (s.gamma - GRID_ANGLE_SLACK, phi + cone.half_angle + GRID_ANGLE_SLACK);
                    [0, 1, 2].map(|c| {
                        let m = &maxima[i];
                        let tile = tile_airlight_lower_bound(
                            s.r0,
                            gamma_min,
                            gamma_max,
                            length,
                            m[c],
                            medium.extinction[c],
                            scattering[c],
                            &medium.phase,
                        );
                        plain[c].max(tile)
                    })
                });
                out.lengths.push(kept as u32);
                if depth == f64::INFINITY {
                    out.sky_listed = kept as u32;
                }
            }
            // The surface lists: a surface in bucket b is beyond the bucket before's depth.
            for (b, &depth) in DEPTH_BUCKETS.iter().enumerate() {
                let near = bucket_length(b, 0.0);
                bounds.clear();
                for (i, ((s, _), max)) in seen.iter().zip(&maxima).enumerate() {
                    let bound = (0..3).map(|c| s.surface_bound(max[c], medium.extinction[c], near, depth)).fold(0.0, f64::max);
                    if bound > 0.0 {
                        bounds.push((bound, i as u32));
                    }
                }
                let kept = push_list(&mut out.entries, &mut bounds, 0.0, |_| [0.0; 3]);
                out.lengths.push(kept as u32);
            }
            out
        })
        .collect();
    let mut words = vec![0u32; 4 * tiles * buckets];
    let mut listed = Vec::with_capacity(tiles);
    let mut needed = vec![false; lights.len()];
    for (k, t) in tile_lists.iter().enumerate() {
        let mut at = 0;
        for (l, &n) in t.lengths.iter().enumerate() {
            // Lists 0..buckets are the tile's airlight lists, the rest its surface lists.
            let head = if l < buckets { 2 * (k * buckets + l) } else { 2 * ((tiles + k) * buckets + l - buckets) };
            words[head] = words.len() as u32 + at as u32;
            words[head + 1] = n;
            if l < buckets {
                for j in 0..n as usize {
                    needed[t.entries[at + 2 * j] as usize] = true;
                }
            }
            at += 2 * n as usize;
        }
        listed.push(t.sky_listed);
        words.extend(&t.entries);
    }
    TileLists { words, listed, needed }
}

/// One tile's lists, made on their own: their entries in order (the airlight lists of each
/// bucket, then the surface lists), their lengths, and the length of the sky's airlight list.
struct OneTile {
    entries: Vec<u32>,
    lengths: Vec<u32>,
    sky_listed: u32,
}

/// Appends one list's entries to `entries`: the lights of `bounds` largest first (+∞ before
/// all; ties by index, so that the order is reproducible), each with the sum of the bounds
/// after it, summed from the end (the smallest first). `lower` gives, per channel, the least
/// light that light i adds to every pixel that reads the list: the list is cut after the first
/// entry whose rest is at most `cut_epsilon` times the sum of those up to it, where every pixel
/// stops (the rests stay those of the whole list, so the pixels stop where they did). Returns
/// how many entries it kept.
fn push_list(entries: &mut Vec<u32>, bounds: &mut [(f64, u32)], cut_epsilon: f64, mut lower: impl FnMut(u32) -> [f64; 3]) -> usize {
    bounds.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut rests = vec![0.0; bounds.len()];
    let mut rest = 0.0;
    for (j, &(b, _)) in bounds.iter().enumerate().rev() {
        rests[j] = rest;
        rest += b;
    }
    let mut kept = bounds.len();
    // With no ε to cut by (the surface lists) nothing is cut: no scan.
    if cut_epsilon > 0.0 {
        let mut least = [0.0; 3];
        for (j, &(_, i)) in bounds.iter().enumerate() {
            let l = lower(i);
            least = [0, 1, 2].map(|c| least[c] + l[c]);
            if rests[j] > 0.0 && rests[j] <= cut_epsilon * least[0].min(least[1]).min(least[2]) {
                kept = j + 1;
                break;
            }
        }
    }
    for (&(_, i), &rest) in bounds.iter().zip(&rests).take(kept) {
        entries.extend([i, f32_up(rest).to_bits()]);
    }
    kept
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
        let lists = build(&cam, &lights, &[], &[], &medium, &CullSettings::default(), crate::camera::NEAR);
        let (nx, ny) = tile_counts(100, 60, 16);
        assert_eq!(lists.listed.len(), (nx * ny) as usize);
        // The airlight lists, then the surface lists (the same three lights, never cut).
        let airlight_lists = (nx * ny) as usize * DEPTH_BUCKETS.len();
        for k in 0..2 * airlight_lists {
            let (base, n) = (lists.words[2 * k] as usize, lists.words[2 * k + 1] as usize);
            let entries: Vec<u32> = (0..n).map(|j| lists.words[base + 2 * j]).collect();
            let rests: Vec<f32> = (0..n).map(|j| f32::from_bits(lists.words[base + 2 * j + 1])).collect();
            assert!(rests.windows(2).all(|w| w[0] >= w[1]), "{rests:?}");
            assert!(!entries.contains(&2), "the dark light is left out");
            assert!(entries.contains(&1) && entries.contains(&3), "the near lights are always listed: {entries:?}");
            // A whole list ends with nothing after it; a cut one (the far light left out) with
            // the far light's bound.
            assert_eq!(n == 3, rests[n - 1] == 0.0, "{entries:?} {rests:?}");
            assert!(n == 3 || k < airlight_lists, "surface lists are not cut");
        }
        assert_eq!(lists.needed, vec![true, true, false, true]);
        // A light read from pixel records is in no airlight list, and in every surface list.
        let lists = build(&cam, &lights, &[false, true], &[], &medium, &CullSettings::default(), crate::camera::NEAR);
        for k in 0..2 * airlight_lists {
            let (base, n) = (lists.words[2 * k] as usize, lists.words[2 * k + 1] as usize);
            let entries: Vec<u32> = (0..n).map(|j| lists.words[base + 2 * j]).collect();
            assert_eq!(entries.contains(&1), k >= airlight_lists, "list {k}: {entries:?}");
        }
        assert_eq!(lists.needed, vec![true, false, false, true]);
    }

    /// A list is cut only where every pixel stops: after its last entry, the bound of the rest
    /// is at most the scatter pass's ε times the integrator's airlight of the lights kept, on
    /// pixel rays of the bucket's least length (a longer ray has more). A street lamp 4 km out
    /// is in no list, and the near ones are in every one.
    #[test]
    fn lists_are_cut_only_where_every_pixel_stops() {
        use brume_tables::geometry::RayLight;
        use brume_tables::reference::point_airlight;
        let cam = camera();
        let phase = brume_tables::Phase::HenyeyGreenstein { g: 0.8 };
        let medium = Medium { extinction: [0.03; 3], albedo: [0.9; 3], phase };
        let mut lights: Vec<Light> = (0..40)
            .map(|k| Light { position: [3.9, 5.9, -10.0 - 50.0 * k as f64], intensity: [3000.0; 3], emitter: Emitter::Point })
            .collect();
        lights.push(Light { position: [3.9, 5.9, -4000.0], intensity: [1e6; 3], emitter: Emitter::Point });
        let settings = CullSettings::default();
        let lists = build(&cam, &lights, &[], &[], &medium, &settings, crate::camera::NEAR);
        let (nx, ny) = tile_counts(100, 60, 16);
        let buckets = DEPTH_BUCKETS.len();
        let mut cut = 0;
        for k in 0..(nx * ny) as usize * buckets {
            let (tile, b) = ((k / buckets) as u32, k % buckets);
            let (base, n) = (lists.words[2 * k] as usize, lists.words[2 * k + 1] as usize);
            let rest = f32::from_bits(lists.words[base + 2 * (n - 1) + 1]) as f64;
            if n < lights.len() {
                cut += 1;
            }
            if rest == 0.0 {
                continue;
            }
            // The tile's corner and middle pixels.
            let (tx, ty) = (tile % nx, tile / nx);
            let (x1, y1) = (((tx + 1) * 16).min(100) - 1, ((ty + 1) * 16).min(60) - 1);
            for (x, y) in [(tx * 16, ty * 16), (x1, ty * 16), (tx * 16, y1), (x1, y1), ((tx * 16 + x1) / 2, (ty * 16 + y1) / 2)] {
                let v = normalize(cam.ray(x, y));
                let has: f64 = (0..n)
                    .map(|j| {
                        let l = &lights[lists.words[base + 2 * j] as usize];
                        let ray = RayLight::new(cam.eye, v, bucket_length(b, crate::camera::NEAR), l.position);
                        let a = point_airlight(&ray, 0.03, 0.027, l.intensity[0], &phase);
                        a.value - a.error.abs()
                    })
                    .sum();
                let eps = settings.airlight_epsilon();
                assert!(rest <= eps * has, "list {k}, pixel ({x}, {y}): rest {rest:e} above {:e}: a pixel would not stop", eps * has);
            }
        }
        assert!(cut > 0, "some lists are cut");
        assert!(!lists.needed[40], "the lamp 4 km out is in no list");
        assert!(lists.needed[..8].iter().all(|&n| n), "the near lamps are needed: {:?}", lists.needed);
    }
}
