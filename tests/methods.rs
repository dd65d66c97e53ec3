//! Every airlight method on the GPU against the CPU integrator, each with the bound it reaches
//! on these scenes (measured on lavapipe, then given about twice that as margin), so that a
//! regression in any method fails; and the paper's coefficients against G itself.

mod common;
use brume_render::{FrameState, Method, Renderer, RendererOptions};
use brume_tables::paper::{self, Expansion};
use brume_tables::Phase;
use common::*;

/// (method, bound on the max relative error of R, G, B over light-ahead and light-behind).
/// Measured on lavapipe (2026-12-13): table 1.4e-4 (held to the project's 1e-3), table:16
/// 8.9e-4, table:32 2.4e-4, quad:8 3.2e-3, quad:32 1.4e-4, march:64 0.98, march:512 0.79,
/// paper-fit:4 2.2, paper-fit:8 1.6, paper-taylor:4 3.1, paper-taylor:8 2.6; bounds are about
/// twice that. March and the paper's polynomial fail near the light (see docs/error-vs-runtime.md).
const BOUNDS: &[(&str, f64)] = &[
    ("table", 1e-3),
    ("table:16", 2e-3),
    ("table:32", 5e-4),
    ("quad:8", 7e-3),
    ("quad:32", 3e-4),
    ("march:64", 2.0),
    ("march:512", 1.6),
    ("paper-fit:4", 4.5),
    ("paper-fit:8", 3.3),
    ("paper-taylor:4", 6.2),
    ("paper-taylor:8", 5.2),
];

#[test]
fn every_method_stays_within_its_bound_of_the_integrator() {
    let scenes: Vec<_> = ["light-ahead.toml", "light-behind.toml"].iter().map(|n| scene(n)).collect();
    let references: Vec<_> = scenes.iter().map(|s| brume_reference::reference::render(s, &FrameState::of_scene(s), &|| {})).collect();
    let mut failures = Vec::new();
    for (name, bound) in BOUNDS {
        let method: Method = name.parse().unwrap();
        let mut worst: f64 = 0.0;
        for (scene, reference) in scenes.iter().zip(&references) {
            let mut renderer = Renderer::new(scene, &RendererOptions { method: method.clone(), ..options() }).expect("renderer");
            let (gpu, _) = renderer.render(&FrameState::of_scene(scene)).unwrap();
            assert_eq!(renderer.context().validation_errors(), 0, "{name}: {:?}", renderer.context().validation_messages());
            let c = brume_reference::compare::compare(&gpu, reference).unwrap();
            worst = worst.max(c.layer("RGB").unwrap().max);
        }
        println!("{name:<16} max relative error {worst:.3e} (bound {bound:e})");
        if !(worst < *bound) {
            failures.push(format!("{name}: {worst:e} ≥ {bound:e}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The bounds of docs/error-vs-runtime.md's coefficient table (isotropic, over θ ∈ [-π/2, π/2]).
#[test]
fn paper_coefficients_stay_within_their_documented_bounds() {
    // (expansion, degree, a, bound): the measured f64 values times 1.05.
    let bounds = [
        (Expansion::Taylor, 4, 1.0, 0.123),
        (Expansion::Taylor, 8, 1.0, 0.160),
        (Expansion::Fit, 4, 1.0, 1.02e-2),
        (Expansion::Fit, 8, 1.0, 1.32e-3),
        (Expansion::Fit, 8, 10.0, 8.5e-3),
    ];
    for (expansion, n, a, bound) in bounds {
        let e = paper::coefficient_error(&Phase::Isotropic, expansion, n, a);
        println!("{expansion:?} {n} at a = {a}: {e:.3e}");
        assert!(e < bound, "{expansion:?} degree {n} at a = {a}: {e:e} ≥ {bound:e}");
    }
    // The least-squares fit improves with its degree where G is smooth (a = 1).
    let fit = |n| paper::coefficient_error(&Phase::Isotropic, Expansion::Fit, n, 1.0);
    assert!(fit(8) < fit(4) && fit(4) < fit(2) && fit(2) < fit(0));
}

/// Every method that has a form for profile lights builds and renders a scene with point and
/// profile lights together. `dn` did not: its `GL4_X` macro (its own quadrature) renamed the tail
/// table's array of that name, so its scatter shader failed to compile wherever a point light
/// brought the tail table in (`report-profiles/street-light-and-point.toml`; found 2026-12-18).
#[test]
fn every_profile_method_renders_point_and_profile_lights_together() {
    let mut scene = scene("dynamic-lights.toml");
    (scene.width, scene.height) = (32, 18);
    for name in ["table", "cells", "march:16", "quad:4", "dn:8"] {
        let method: Method = name.parse().unwrap();
        let mut renderer = Renderer::new(&scene, &RendererOptions { method, ..options() }).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (gpu, _) = renderer.render(&FrameState::of_scene(&scene)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(renderer.context().validation_errors(), 0, "{name}: {:?}", renderer.context().validation_messages());
        assert!(gpu.all_finite(), "{name}: non-finite values");
    }
}
