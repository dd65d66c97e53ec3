//! The slice tables' f64 mirror against the CPU reference, per pixel (development tool).
use brume_reference::reference;
use brume_render::camera::CameraBasis;
use brume_render::methods::slices::{self, build::SliceLayout};
use brume_render::scene::{Emitter, Scene};
use brume_render::FrameState;
use brume_tables::vec3::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(std::path::Path::new(&args[1])).unwrap();
    let num = |i: usize, d: usize| args.get(i).map(|s| s.parse().unwrap()).unwrap_or(d);
    let fnum = |i: usize, d: f64| args.get(i).map(|s| s.parse().unwrap()).unwrap_or(d);
    let layout = SliceLayout {
        base_slices: num(2, 256),
        max_level: num(3, 5) as u32,
        refine_tolerance: fnum(4, 2e-4),
        gammas: num(5, 32),
        panels: num(6, 64),
        fine: num(7, 16),
        end_nodes: 128,
        end_gammas: 128,
    };
    let state = FrameState::of_scene(&scene);
    let t = std::time::Instant::now();
    let cpu = reference::render(&scene, &state, &|| {});
    eprintln!("reference {:.1}s", t.elapsed().as_secs_f64());
    let camera = CameraBasis::new(&state.camera, scene.width, scene.height);
    let n_pix = (scene.width * scene.height) as usize;
    let mut air = vec![[0.0f64; 3]; n_pix];
    let mut flag = vec![0.0f64; n_pix];
    let mut bytes = 0;
    for light in &state.lights {
        match &light.emitter {
            Emitter::Point => {
                for k in 0..n_pix {
                    // point lights from the CPU reference would need the integrator: skip mixed scenes
                    let _ = k;
                }
                panic!("profile lights only");
            }
            Emitter::Profile { profile, frame } => {
                let prof = &scene.profiles[*profile].profile;
                let t = std::time::Instant::now();
                let gammas = slices::gamma_range(&camera, sub(light.position, camera.eye));
                let mut per_channel = Vec::new();
                for ch in 0..3 {
                    if ch > 0 && scene.medium.extinction[ch] == scene.medium.extinction[0] {
                        break;
                    }
                    per_channel.push(slices::build_lamp(
                        prof,
                        frame,
                        &scene.medium.phase,
                        scene.medium.extinction[ch],
                        camera.eye,
                        light.position,
                        gammas,
                        layout,
                    ));
                }
                bytes += per_channel.iter().map(|t| t.bytes()).sum::<usize>();
                eprintln!(
                    "lamp tables {:.2}s, gamma {:.3}..{:.3}, {} slices",
                    t.elapsed().as_secs_f64(),
                    gammas.0,
                    gammas.1,
                    per_channel[0].slices()
                );
                let mut hist = [0usize; 8];
                for &l in &per_channel[0].cell_level {
                    hist[l as usize] += 1;
                }
                eprintln!("  levels: {:?}", hist);
                if std::env::var("DIAG").is_ok() {
                    use brume_render::methods::slices::build::*;
                    let fr = SliceFrame::new(camera.eye, light.position, gammas.0, gammas.1, 0.3);
                    for (c, &lv) in per_channel[0].cell_level.iter().enumerate() {
                        if lv < layout.max_level {
                            continue;
                        }
                        let d = 2.0 * std::f64::consts::PI / layout.base_slices as f64 / (1u32 << lv) as f64;
                        let phi = 2.0 * std::f64::consts::PI * c as f64 / layout.base_slices as f64;
                        let a = slice_intensity(prof, frame, &fr, &layout, phi);
                        let b = slice_intensity(prof, frame, &fr, &layout, phi + d);
                        let m = slice_intensity(prof, frame, &fr, &layout, phi + 0.5 * d);
                        let (e, pm, pi) = interpolation_error_at(&m, &a, &b, &layout);
                        let psi = (pm as f64 + pi as f64 / layout.fine as f64) * layout.panel_width();
                        let dir = add(scale(fr.e, psi.cos()), scale(fr.slice_direction(phi), psi.sin()));
                        let (hh, vv) = prof.angles_of(frame.to_local(dir));
                        eprintln!("    cell {c}: finest error {e:.2e} at panel {pm} node {pi} (psi {psi:.3}, angles {hh:.2} {vv:.2})");
                        if c > 40 {
                            break;
                        }
                    }
                }
                let ss = scene.medium.scattering();
                for jj in 0..scene.height {
                    for ii in 0..scene.width {
                        let k = (jj * scene.width + ii) as usize;
                        let v = normalize(camera.ray(ii, jj));
                        let d = cpu.depth[k] as f64;
                        for ch in 0..3 {
                            let tab = &per_channel[ch.min(per_channel.len() - 1)];
                            let lk = tab.lookup(prof, frame, scene.medium.phase);
                            let a = lk.airlight(camera.eye, v, d, light.position);
                            air[k][ch] += light.intensity[ch] * ss[ch] * a;
                            flag[k] = flag[k].max(lk.indicator.get());
                            if ch == 0 && std::env::var("PIX").map(|p| p == format!("{ii},{jj}")).unwrap_or(false) {
                                let (gamma, _, f) = brume_render::methods::slices::build::ray_slice(&tab.frame, v);
                                let fr = &tab.frame;
                                let exact = |a: f64, b: f64| {
                                    let n = 20000;
                                    let mut acc = 0.0;
                                    for q in 0..n {
                                        let psi = a + (b - a) * (q as f64 + 0.5) / n as f64;
                                        let dd = add(scale(fr.e, psi.cos()), scale(f, psi.sin()));
                                        acc += brume_render::methods::slices::build::kernel(&scene.medium.phase, tab.c, gamma, psi)
                                            * prof.at_direction(frame.to_local(dd))
                                            * (b - a)
                                            / n as f64;
                                    }
                                    acc
                                };
                                for (a, b, lim, body, cells) in lk.breakdown(v, d, camera.eye, light.position) {
                                    let bb = b.min(lim);
                                    let aa = a.max(lim);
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
    let tau: f64 = std::env::var("TAU").ok().and_then(|v| v.parse().ok()).unwrap_or(1e-2);
    let flagged = flag.iter().filter(|&&f| f > tau).count();
    let unflagged: Vec<f64> = errs.iter().filter(|(_, k)| flag[*k] <= tau).map(|(e, _)| *e).collect();
    println!(
        "indicator > {tau:e}: {flagged} of {n_pix} pixels; worst error among the others {:.3e}",
        unflagged.last().copied().unwrap_or(0.0)
    );
    let n = errs.len();
    println!(
        "{}: {:?}: max {:.3e}, p99 {:.3e}, p90 {:.3e}, {} samples, {} KiB of tables",
        args[1],
        layout,
        errs[n - 1].0,
        errs[(n - 1) * 99 / 100].0,
        errs[(n - 1) * 9 / 10].0,
        n,
        bytes / 1024
    );
    for (e, k) in errs.iter().rev().take(30) {
        println!(
            "  pixel ({}, {}) err {:.3e} ref {:.4e} got {:.4e} depth {} indicator {:.2e}",
            *k as u32 % scene.width,
            *k as u32 / scene.width,
            e,
            cpu.airlight[*k][0],
            air[*k][0],
            cpu.depth[*k],
            flag[*k]
        );
    }
}
