//! Development tool: the slice tables' f64 lookup (`methods::slices::lookup`, the mirror of the
//! shader) against the CPU reference, per pixel, for scenes with profile lights only. It
//! measures the method's own error, apart from the GPU's f32.
//!
//! cargo run --release -p brume-reference --example slices_mirror -- SCENE [BASE LEVEL TOL K M F]
//! (LLT=x sets the layout's last_level_tolerance; HASH=1 prints a hash of each lamp's tables, and only that)
use brume_reference::reference;
use brume_render::camera::CameraBasis;
use brume_render::methods::slices::{self, build::SliceLayout};
use brume_render::scene::{Emitter, Light, Scene};
use brume_render::FrameState;
use brume_tables::vec3::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(std::path::Path::new(&args[1])).unwrap();
    // Each lamp's own layout (`slices::layout_for`), with what the arguments set.
    let arg = |i: usize| args.get(i).map(|s| s.parse::<f64>().unwrap());
    let last_level = std::env::var("LLT").ok().and_then(|s| s.parse().ok());
    let layout_of = |d: SliceLayout| SliceLayout {
        base_slices: arg(2).map_or(d.base_slices, |v| v as usize),
        max_level: arg(3).map_or(d.max_level, |v| v as u32),
        refine_tolerance: arg(4).unwrap_or(d.refine_tolerance),
        gammas: arg(5).map_or(d.gammas, |v| v as usize),
        panels: arg(6).map_or(d.panels, |v| v as usize),
        fine: arg(7).map_or(d.fine, |v| v as usize),
        last_level_tolerance: last_level.unwrap_or(d.last_level_tolerance),
        ..d
    };
    let state = FrameState::of_scene(&scene);
    let camera = CameraBasis::new(&state.camera, scene.width, scene.height);
    if std::env::var("HASH").is_ok() {
        for light in &state.lights {
            println!("lamp at {:?}: tables {:016x}", light.position, tables_hash(&build(&scene, &camera, light, &layout_of)));
        }
        return;
    }
    if let Some(n) = std::env::var("BUILD_ONLY").ok().and_then(|s| s.parse::<usize>().ok()) {
        return build_only(&scene, &state, &camera, &layout_of, n);
    }
    let cpu = reference::render(&scene, &state, &|| {});
    let n_pix = (scene.width * scene.height) as usize;
    let mut air = vec![[0.0f64; 3]; n_pix];
    let (mut bytes, mut slices_total, mut seconds, mut walked_rays) = (0, 0, 0.0, 0);
    for light in &state.lights {
        let Emitter::Profile { profile, frame } = &light.emitter else { panic!("profile lights only") };
        let prof = &scene.profiles[*profile].profile;
        let t = std::time::Instant::now();
        let tables = build(&scene, &camera, light, &layout_of);
        let layout = tables.layout;
        seconds += t.elapsed().as_secs_f64();
        if std::env::var("DIAG").is_ok() {
            use brume_render::methods::slices::build::*;
            let mut hist = [0usize; 8];
            for &l in &tables.cell_level {
                hist[(l & CELL_LEVEL_BITS) as usize] += 1;
            }
            eprintln!("lamp at {:?}: levels {:?}", light.position, hist);
            let fr = &tables.frame;
            let mut shown = 0;
            let points = ArcPoints::new(&layout);
            for (c, &lv) in tables.cell_level.iter().enumerate() {
                let lv = lv & CELL_LEVEL_BITS;
                if lv < layout.max_level || shown >= 6 {
                    continue;
                }
                shown += 1;
                let dphi = 2.0 * std::f64::consts::PI / layout.base_slices as f64 / (1u32 << lv) as f64;
                let phi = 2.0 * std::f64::consts::PI * c as f64 / layout.base_slices as f64;
                let a = slice_intensity(prof, frame, fr, &layout, &points, phi);
                let b = slice_intensity(prof, frame, fr, &layout, &points, phi + dphi);
                let m = slice_intensity(prof, frame, fr, &layout, &points, phi + 0.5 * dphi);
                let (e, pm, pi) = interpolation_error_at(&m, &a, &b, &layout);
                let psi = (pm as f64 + (pi as f64 + 0.5) / layout.fine as f64) * layout.panel_width();
                let dir = add(scale(fr.e, psi.cos()), scale(fr.slice_direction(phi), psi.sin()));
                let (hh, vv) = prof.angles_of(frame.to_local(dir));
                eprintln!("  cell {c}: finest error {e:.2e} at psi {psi:.3}, angles ({hh:.2}, {vv:.2})");
            }
        }
        bytes += tables.bytes();
        slices_total += tables.slices();
        let ss = scene.medium.scattering();
        for jj in 0..scene.height {
            for ii in 0..scene.width {
                let k = (jj * scene.width + ii) as usize;
                let v = normalize(camera.ray(ii, jj));
                for ch in 0..3 {
                    let lk = tables.lookup(ch, prof, frame, scene.medium.phase);
                    let (a, walked) = lk.airlight_and_walked(camera.eye, v, cpu.depth[k] as f64, light.position);
                    walked_rays += walked as usize;
                    air[k][ch] += light.intensity[ch] * ss[ch] * a;
                }
                if std::env::var("PIX").map(|p| p == format!("{ii},{jj}")).unwrap_or(false) {
                    let lk = tables.lookup(0, prof, frame, scene.medium.phase);
                    let (gamma, phi, f) = slices::build::ray_slice(&tables.frame, v);
                    let fr = &tables.frame;
                    // ∫_a^b w I dψ along the arc in slice direction `fs`, I from `light` (the web or
                    // its continuation), by the midpoint rule.
                    let exact_along = |fs: Vec3, light: &dyn Fn([f64; 3]) -> f64, a: f64, b: f64| {
                        let n = 20000;
                        (0..n)
                            .map(|q| {
                                let psi = a + (b - a) * (q as f64 + 0.5) / n as f64;
                                let dir = add(scale(fr.e, psi.cos()), scale(fs, psi.sin()));
                                slices::build::kernel(&scene.medium.phase, tables.kernels[0].c, gamma, psi)
                                    * light(frame.to_local(dir))
                                    * (b - a)
                                    / n as f64
                            })
                            .sum::<f64>()
                    };
                    let web = |d: [f64; 3]| prof.at_direction(d);
                    let continued = |d: [f64; 3]| prof.extended_at_direction(d, slices::build::FADE_DEG);
                    let exact = |a: f64, b: f64| exact_along(f, &web, a, b);
                    let (aw, walked) = lk.airlight_and_walked(camera.eye, v, cpu.depth[k] as f64, light.position);
                    eprintln!(
                        "mirror {aw:.6e} walked {walked}; reference {:.6e} (per unit σs·scale: {:.6e})",
                        cpu.airlight[k][0],
                        cpu.airlight[k][0] as f64 / (light.intensity[0] * ss[0])
                    );
                    let cell = (phi / (2.0 * std::f64::consts::PI) * layout.base_slices as f64) as usize;
                    eprintln!(
                        "lamp {:?}: gamma {gamma:.4} phi {phi:.4}, base cell {cell} at level {}",
                        light.position,
                        tables.cell_level[cell] & brume_render::methods::slices::build::CELL_LEVEL_BITS
                    );
                    let h = (fr.r0 * gamma.sin()).max(1e-12 * fr.r0);
                    let scale_f = (-tables.kernels[0].c).exp() / h;
                    eprintln!(
                        "whole arc exact {:.6e}, scaled {:.6e}",
                        exact(0.0, std::f64::consts::PI - gamma),
                        exact(0.0, std::f64::consts::PI - gamma) * scale_f
                    );
                    let slice_phi = |j: usize| {
                        let c = tables.cell_offset.partition_point(|&o| o as usize <= j) - 1;
                        let step = 2.0 * std::f64::consts::PI / layout.base_slices as f64;
                        step * (c as f64
                            + (j - tables.cell_offset[c] as usize) as f64
                                / (1u64 << (tables.cell_level[c] & brume_render::methods::slices::build::CELL_LEVEL_BITS)) as f64)
                    };
                    let (j0, j1, wj, readings) = lk.slice_readings(v, cpu.depth[k] as f64, camera.eye, light.position);
                    for (a, b, r0, r1) in readings {
                        let exact_on = |j: usize| exact_along(fr.slice_direction(slice_phi(j)), &continued, a, b);
                        eprintln!(
                            "  slices {j0} (phi {:.5}) and {j1} (phi {:.5}), wj {wj:.3}: [{a:.4}, {b:.4}] read {r0:.6e} {r1:.6e}, exact (the plain continuation past the edge; the tables add the carried slope, CARRY_DEG) {:.6e} {:.6e}",
                            slice_phi(j0),
                            slice_phi(j1),
                            exact_on(j0),
                            exact_on(j1)
                        );
                    }
                    for (a, b, lim, body, cells) in lk.breakdown(v, cpu.depth[k] as f64, camera.eye, light.position) {
                        let (bb, aa) = (b.min(lim), a.max(lim));
                        eprintln!(
                            "  [{a:.4}, {b:.4}] lim {lim:.4}: body {body:.6e} (exact {:.6e}), cells {cells:.6e} (exact {:.6e})",
                            if bb > a { exact(a, bb) } else { 0.0 },
                            if b > aa { exact(aa, b) } else { 0.0 }
                        );
                    }
                }
            }
        }
    }
    let max_ref = cpu.airlight.iter().flatten().map(|&a| a as f64).fold(0.0, f64::max);
    let mut errs: Vec<(f64, usize)> = Vec::new();
    for k in 0..n_pix {
        for ch in 0..3 {
            let r = cpu.airlight[k][ch] as f64;
            if r > 1e-6 * max_ref {
                errs.push((((air[k][ch] - r) / r).abs(), k));
            }
        }
    }
    errs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = errs.len();
    println!(
        "{}: max {:.3e}, p99 {:.3e}, p90 {:.3e} ({n} samples); {slices_total} slices, {} KiB, built in {seconds:.2} s; {walked_rays} rays (per lamp and channel) walked where their slices or rows disagree",
        args[1],
        errs[n - 1].0,
        errs[(n - 1) * 99 / 100].0,
        errs[(n - 1) * 9 / 10].0,
        bytes / 1024
    );
    for (e, k) in errs.iter().rev().take(5) {
        println!("  pixel ({}, {}) error {e:.3e}, depth {}", *k as u32 % scene.width, *k as u32 / scene.width, cpu.depth[*k]);
    }
}

/// One profile light's tables for this camera.
fn build(scene: &Scene, camera: &CameraBasis, light: &Light, layout_of: &dyn Fn(SliceLayout) -> SliceLayout) -> slices::LampTables {
    let Emitter::Profile { profile, frame } = &light.emitter else { panic!("profile lights only") };
    let (phase, sigma_t) = (&scene.medium.phase, scene.medium.extinction);
    let layout = layout_of(slices::layout_for(sigma_t, camera.eye, light.position));
    slices::build_lamp(&scene.profiles[*profile].profile, frame, phase, sigma_t, camera, light.position, layout)
}

/// `BUILD_ONLY=N`: builds every lamp's tables N times and prints the host time per build of
/// all lamps (for profiling the build alone).
fn build_only(scene: &Scene, state: &FrameState, camera: &CameraBasis, layout_of: &dyn Fn(SliceLayout) -> SliceLayout, n: usize) {
    let t = std::time::Instant::now();
    for _ in 0..n {
        for light in &state.lights {
            std::hint::black_box(build(scene, camera, light, layout_of));
        }
    }
    println!("{} lamps: {:.3} s per build of all lamps ({n} builds)", state.lights.len(), t.elapsed().as_secs_f64() / n as f64);
}

/// A hash of every value of a lamp's tables (HASH=1), for a change meant to leave them the same
/// bit for bit.
fn tables_hash(t: &slices::LampTables) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    let floats = |h: &mut std::collections::hash_map::DefaultHasher, v: &[f32]| v.iter().for_each(|x| x.to_bits().hash(h));
    floats(&mut h, &t.fine);
    for k in &t.kernels {
        floats(&mut h, &k.n);
        floats(&mut h, &k.w_hat);
        floats(&mut h, &k.coef);
        floats(&mut h, &k.end);
    }
    t.cell_offset.hash(&mut h);
    t.cell_level.hash(&mut h);
    h.finish()
}
