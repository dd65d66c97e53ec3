//! The CPU reference renderer: the same image as the GPU, from first principles in f64. Its own
//! ray–triangle intersection, surface lighting in f64, and the airlight of every light from the
//! adaptive quadrature of the distance form (`brume_tables::reference`), which uses no table.
//! Profile lights are sampled from the same completed web as on the GPU (`Profile::at_direction`).

use brume_render::camera::{CameraBasis, NEAR};
use brume_render::frame::FrameImages;
use brume_render::mesh::Triangle;
use brume_render::renderer::FrameState;
use brume_render::scene::Scene;
use brume_tables::reference::airlight;
use brume_tables::vec3::{add, cross, dot, norm, normalize, scale, sub, Vec3};
use brume_tables::RayLight;
use rayon::prelude::*;
use std::f64::consts::PI;

/// A hit: distance along the unit ray, and the barycentric coordinates of the point.
#[derive(Clone, Copy)]
struct Hit {
    distance: f64,
    bary: [f64; 3],
}

/// Möller–Trumbore, both faces.
fn intersect(origin: Vec3, v: Vec3, t: &Triangle) -> Option<Hit> {
    let e1 = sub(t.vertices[1], t.vertices[0]);
    let e2 = sub(t.vertices[2], t.vertices[0]);
    let p = cross(v, e2);
    let det = dot(e1, p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = sub(origin, t.vertices[0]);
    let bu = dot(s, p) * inv;
    if !(0.0..=1.0).contains(&bu) {
        return None;
    }
    let q = cross(s, e1);
    let bv = dot(v, q) * inv;
    if bv < 0.0 || bu + bv > 1.0 {
        return None;
    }
    Some(Hit { distance: dot(e2, q) * inv, bary: [1.0 - bu - bv, bu, bv] })
}

/// Distance from the hit point to the nearest edge of its triangle, metres.
fn distance_to_edge(t: &Triangle, hit: &Hit) -> f64 {
    let twice_area = norm(cross(sub(t.vertices[1], t.vertices[0]), sub(t.vertices[2], t.vertices[0])));
    (0..3)
        .map(|k| {
            // Barycentric k times the height of the triangle over the edge opposite vertex k.
            let edge = norm(sub(t.vertices[(k + 2) % 3], t.vertices[(k + 1) % 3]));
            hit.bary[k] * twice_area / edge
        })
        .fold(f64::INFINITY, f64::min)
}

/// A pixel whose centre ray passes this close to a triangle edge (as a fraction of the pixel's
/// footprint) may be covered by the other triangle on the GPU: rasterisers snap vertices to a
/// sub-pixel grid (`subPixelPrecisionBits`, 8 on lavapipe: up to 1/512 pixel). 1/128 pixel is
/// four times that. (Away from edges the GPU does not depend on the snap: its fragments
/// intersect their pixel ray with the triangle's exact plane, see shaders/raster.frag.)
pub const EDGE_FRACTION: f64 = 1.0 / 128.0;

/// Nearest hit beyond the near plane: (distance, triangle).
fn nearest_hit<'a>(camera: &CameraBasis, v: Vec3, triangles: &'a [Triangle]) -> Option<(Hit, &'a Triangle)> {
    let min_distance = NEAR / dot(v, camera.forward);
    triangles
        .iter()
        .filter_map(|t| intersect(camera.eye, v, t).filter(|h| h.distance >= min_distance).map(|h| (h, t)))
        .min_by(|a, b| a.0.distance.total_cmp(&b.0.distance))
}

struct Sample {
    radiance: [f32; 3],
    surface: [f32; 3],
    airlight: [f32; 3],
    depth: f32,
    ambiguous_pixel: bool,
}

/// Renders `state` of `scene` on the CPU. `progress` is called once per finished row.
pub fn render(scene: &Scene, state: &FrameState, progress: &(dyn Fn() + Sync)) -> FrameImages {
    let camera = CameraBasis::new(&state.camera, scene.width, scene.height);
    let medium = &state.medium;
    let sigma_t = medium.extinction;
    let sigma_s = medium.scattering();
    let rows: Vec<Vec<Sample>> = (0..scene.height)
        .into_par_iter()
        .map(|j| {
            let row = (0..scene.width)
                .map(|i| {
                    let v = normalize(camera.ray(i, j));
                    let hit = nearest_hit(&camera, v, &scene.triangles);
                    let d = hit.map(|h| h.0.distance).unwrap_or(f64::INFINITY);
                    let footprint = d * 2.0 * camera.tan_half_v / scene.height as f64;
                    let ambiguous_pixel = hit.map(|(h, t)| distance_to_edge(t, &h) < EDGE_FRACTION * footprint).unwrap_or(false);
                    let mut surface = [0.0; 3];
                    if let Some((_, tri)) = hit {
                        let x = add(camera.eye, scale(v, d));
                        let n = if dot(tri.normal, v) > 0.0 { scale(tri.normal, -1.0) } else { tri.normal };
                        for l in &state.lights {
                            let to_light = sub(l.position, x);
                            let r = norm(to_light);
                            let cos_beta = (dot(n, to_light) / r).max(0.0);
                            let distribution = l.distribution(&scene.profiles, scale(to_light, -1.0));
                            for c in 0..3 {
                                surface[c] += l.intensity[c] * distribution * cos_beta / (r * r) * (-sigma_t[c] * r).exp();
                            }
                        }
                        for c in 0..3 {
                            surface[c] *= tri.reflectance[c] / PI * (-sigma_t[c] * d).exp();
                        }
                    }
                    let mut air = [0.0; 3];
                    for l in &state.lights {
                        let geo = RayLight::new(camera.eye, v, d, l.position);
                        // The light's distribution towards the point u along the ray (1 for a point light).
                        let towards = |u: f64| l.distribution(&scene.profiles, sub(add(camera.eye, scale(v, u)), l.position));
                        let kinks = l.kinks_along(&scene.profiles, camera.eye, v, &geo);
                        let mut unit: Option<(f64, f64, f64)> = None; // (σt, σs, value) of the last channel
                        for c in 0..3 {
                            let value = match unit {
                                Some((st, ss, value)) if st == sigma_t[c] && ss == sigma_s[c] => value,
                                _ => airlight(&geo, sigma_t[c], sigma_s[c], &towards, &kinks, &medium.phase).value,
                            };
                            unit = Some((sigma_t[c], sigma_s[c], value));
                            air[c] += l.intensity[c] * value;
                        }
                    }
                    Sample {
                        radiance: [0, 1, 2].map(|c| (surface[c] + air[c]) as f32),
                        surface: surface.map(|x| x as f32),
                        airlight: air.map(|x| x as f32),
                        depth: d as f32,
                        ambiguous_pixel,
                    }
                })
                .collect();
            progress();
            row
        })
        .collect();
    let mut frame = FrameImages::new(scene.width, scene.height);
    let mut ambiguous_mask = vec![false; frame.depth.len()];
    for (k, s) in rows.into_iter().flatten().enumerate() {
        ambiguous_mask[k] = s.ambiguous_pixel;
        frame.radiance[k] = s.radiance;
        frame.surface[k] = s.surface;
        frame.airlight[k] = s.airlight;
        frame.depth[k] = s.depth;
    }
    frame.ambiguous = Some(ambiguous_mask);
    frame
}
