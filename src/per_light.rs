//! `brume bench --per-light N`: what one light adds to the scatter pass, against the floor pass
//! (issue 13, item 3: without culling, a point light should add at most 1× the floor pass).
//!
//! Timing a one-light scene and a seven-light scene in separate runs leaves their difference to
//! this project's hosts, whose speed swings by 2× within minutes (docs/culling.md, "The cost of
//! a point light"). Here one renderer renders N pairs of frames, the scene's first light alone
//! and all its lights (switched per frame, with no rebuild), the order alternating from pair to
//! pair, and times the floor pass after each frame (`FLOOR_REPEATS` dispatches in one
//! submission: docs/culling.md, "The floor pass, timed in bulk"). Each pair gives one light's
//! cost, (all − first) / (lights − 1), and its ratio to the pair's floor pass, from timestamp
//! queries as the scatter pass is timed; the host's clock around the floor's submission is
//! printed beside it.

use crate::median;
use anyhow::{bail, Result};
use brume_render::{FrameState, Renderer, Scene};

/// One pair of frames: scatter with the first light, with all, and the floor pass after each
/// (timestamps, host clock; the mean of the two frames'), in nanoseconds.
struct Pair {
    first: f64,
    all: f64,
    floor: f64,
    floor_host: f64,
}

/// Renders `pairs` pairs and prints a light's cost, the floor's and their ratio.
pub fn bench_per_light(renderer: &mut Renderer, scene: &Scene, pairs: usize) -> Result<()> {
    let lights = scene.lights.len();
    let all = FrameState::of_scene(scene);
    let first = FrameState { lights: all.lights[..1].to_vec(), ..all.clone() };
    let mut measured = Vec::with_capacity(pairs);
    for k in 0..pairs {
        let mut time = |state: &FrameState| -> Result<[f64; 3]> {
            let (_, t) = renderer.render(state)?;
            let Some((floor, floor_host)) = renderer.floor_pass_times()? else { bail!("--per-light: this variant has no scatter pass") };
            Ok([t.scatter_ns, floor, floor_host])
        };
        let (one, many) = if k % 2 == 0 {
            let one = time(&first)?;
            (one, time(&all)?)
        } else {
            let many = time(&all)?;
            (time(&first)?, many)
        };
        measured.push(Pair { first: one[0], all: many[0], floor: 0.5 * (one[1] + many[1]), floor_host: 0.5 * (one[2] + many[2]) });
    }
    let per_light: Vec<f64> = measured.iter().map(|p| (p.all - p.first) / (lights - 1) as f64).collect();
    let floors: Vec<f64> = measured.iter().map(|p| p.floor).collect();
    let ratios: Vec<f64> = per_light.iter().zip(&floors).map(|(l, f)| l / f).collect();
    let at_most_one = ratios.iter().filter(|&&r| r <= 1.0).count();
    let (light, floor, ratio) = (Spread::of(per_light), Spread::of(floors), Spread::of(ratios));
    let floor_host = median(measured.iter().map(|p| p.floor_host).collect());
    println!("per light  {pairs} pairs of frames (the first light alone, then all {lights}; switched per frame, the order alternating):");
    println!(
        "           a light adds {:.2} ms to the scatter pass (median; {:.2} to {:.2} over the pairs); the floor pass {:.2} ms ({:.2} to {:.2}; \
         {:.2} ms on the host's clock around its submission)",
        light.median / 1e6,
        light.lo / 1e6,
        light.hi / 1e6,
        floor.median / 1e6,
        floor.lo / 1e6,
        floor.hi / 1e6,
        floor_host / 1e6
    );
    println!(
        "           a light / the floor pass: median {:.2} ({:.2} to {:.2}); {at_most_one} of {pairs} pairs at or below 1",
        ratio.median, ratio.lo, ratio.hi
    );
    Ok(())
}

/// The median and the range of a series of timings over the pairs.
struct Spread {
    median: f64,
    lo: f64,
    hi: f64,
}

impl Spread {
    fn of(v: Vec<f64>) -> Spread {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Spread { median: median(v), lo, hi }
    }
}
