//! The default method (`table`) in every regime of docs/airlight-math.md, through the
//! probe on the GPU (f32, the renderer's shader code), against the f64 integrator.

use brume_reference::probe::{relative_error, Probe, ProbeRay};
use brume_reference::stability::{outcome, regimes};
use brume_tables::Phase;
use brume_vk::ContextOptions;
use proptest::prelude::*;
use std::sync::{Mutex, OnceLock};

/// The default method's documented bound: the tables are within 4.4e-4 of quadrature
/// (docs/method.md), the difference of the two tails amplifies that by at most 2 (beyond that the
/// segment is integrated directly), and f32 adds ~1e-5: 1e-3. The regime sweeps measure far less
/// (docs/stability.md); the property test ranges over all inputs at once.
const BOUND: f64 = 1e-3;

/// A ray from the origin along `direction` and an isotropic point light at `light`.
fn ray(direction: [f64; 3], distance: f64, extinction: f64, light: [f64; 3], intensity: f64) -> ProbeRay {
    ProbeRay { origin: [0.0; 3], direction, distance, extinction, albedo: 1.0, phase: Phase::Isotropic, light_position: light, intensity }
}

fn probe() -> &'static Mutex<Probe> {
    static PROBE: OnceLock<Mutex<Probe>> = OnceLock::new();
    PROBE.get_or_init(|| Mutex::new(Probe::new(&ContextOptions::validated()).expect("probe")))
}

fn check_regime(test: &str) {
    let regime = regimes().into_iter().find(|r| r.test == test).expect("regime");
    let p = probe().lock().unwrap();
    let gpu = p.evaluate(&regime.rays).expect("probe");
    assert_eq!(p.context().validation_errors(), 0, "{:?}", p.context().validation_messages());
    let reference: Vec<f64> = regime.rays.iter().map(ProbeRay::reference).collect();
    let o = outcome(&gpu, &reference);
    println!("{}: {} rays, worst relative error {:.3e} (ray {})", regime.name, o.rays, o.worst, o.worst_ray);
    assert_eq!(o.non_finite, 0, "{}: non-finite results", regime.name);
    assert_eq!(o.negative, 0, "{}: negative results", regime.name);
    assert!(o.worst < BOUND, "{}: worst relative error {:e} at ray {:?}", regime.name, o.worst, regime.rays[o.worst_ray]);
}

#[test]
fn ray_through_the_light_grows_like_one_over_h_and_stays_finite() {
    check_regime("ray_through_the_light_grows_like_one_over_h_and_stays_finite");
    // And it does grow like 1/h: from h = 1e-4 to 1e-5 the airlight grows tenfold.
    let near = |h: f64| ray([0.0, 0.0, 1.0], f64::INFINITY, 0.05, [h, 0.0, 20.0], 100.0);
    let v = probe().lock().unwrap().evaluate(&[near(1e-4), near(1e-5)]).unwrap();
    assert!((v[1] / v[0] - 10.0).abs() < 1e-3, "{v:?}");
}

#[test]
fn ray_grazing_a_light_behind_the_eye_stays_accurate() {
    check_regime("ray_grazing_a_light_behind_the_eye_stays_accurate");
}

#[test]
fn ray_grazing_a_light_beyond_the_surface_stays_accurate() {
    check_regime("ray_grazing_a_light_beyond_the_surface_stays_accurate");
}

#[test]
fn light_at_the_eye_stays_finite() {
    check_regime("light_at_the_eye_stays_finite");
}

#[test]
fn light_on_the_surface_stays_finite() {
    check_regime("light_on_the_surface_stays_finite");
}

#[test]
fn dense_fog_stays_finite_and_accurate() {
    check_regime("dense_fog_stays_finite_and_accurate");
}

#[test]
fn clear_air_matches_the_closed_form_limit() {
    check_regime("clear_air_matches_the_closed_form_limit");
    // σt = 0 exactly: no medium, no airlight.
    let no_medium = ray([1.0, 0.0, 0.0], f64::INFINITY, 0.0, [30.0, 4.0, 0.0], 1e4);
    assert_eq!(probe().lock().unwrap().evaluate(&[no_medium]).unwrap(), [0.0]);
}

#[test]
fn far_geometry_and_sky_stay_accurate() {
    check_regime("far_geometry_and_sky_stay_accurate");
}

#[test]
fn light_far_behind_eye_in_dense_fog_stays_finite() {
    check_regime("light_far_behind_eye_in_dense_fog_stays_finite");
}

#[test]
fn strongly_forward_phase_functions_stay_accurate() {
    check_regime("strongly_forward_phase_functions_stay_accurate");
}

#[test]
fn grazing_angles_stay_accurate() {
    check_regime("grazing_angles_stay_accurate");
}

#[test]
fn every_regime_has_its_test() {
    let source = include_str!("stability.rs");
    for r in regimes() {
        assert!(source.contains(&format!("fn {}()", r.test)), "no test for {}", r.name);
    }
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

fn any_ray() -> impl Strategy<Value = ProbeRay> {
    let phase = prop_oneof![
        Just(Phase::Isotropic),
        Just(Phase::HenyeyGreenstein { g: 0.9 }),
        Just(Phase::HenyeyGreenstein { g: 0.99 }),
        Just(Phase::Rayleigh),
        Just(Phase::NishitaMurky),
    ];
    let distance = prop_oneof![log_uniform(1e-2, 1e5), Just(f64::INFINITY)];
    (log_uniform(1e-6, 1e3), log_uniform(1e-3, 1e4), any::<bool>(), distance, log_uniform(1e-6, 10.0), log_uniform(1e-2, 1e6), phase)
        .prop_map(|(h, tp, behind, distance, extinction, intensity, phase)| ProbeRay {
            origin: [0.0; 3],
            direction: [0.0, 0.0, 1.0],
            distance,
            extinction,
            albedo: 1.0,
            phase,
            light_position: [h, 0.0, if behind { -tp } else { tp }],
            intensity,
        })
}

proptest! {
    // A fixed seed keeps CI reproducible; BRUME_PROPTEST_SEED and PROPTEST_CASES explore more
    // by hand (300 cases with two other seeds passed).
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(24),
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("BRUME_PROPTEST_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x6272_756d_6521),
        ),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Over wide log-uniform ranges of every input, the default method is finite, non-negative
    /// and within its bound of the integrator (references below 1e-30 cd/m² excepted, see
    /// `relative_error`).
    #[test]
    fn default_method_is_finite_non_negative_and_within_its_bound(rays in prop::collection::vec(any_ray(), 64)) {
        let gpu = probe().lock().unwrap().evaluate(&rays).unwrap();
        for (r, &g) in rays.iter().zip(&gpu) {
            prop_assert!(g.is_finite() && g >= 0.0, "{r:?} gave {g}");
            let reference = r.reference();
            let e = relative_error(g, reference);
            prop_assert!(e < BOUND, "{r:?}: GPU {g:e}, reference {reference:e}, relative error {e:e}");
        }
    }
}

/// Found by the property test in CI: a light 226 m behind the eye, 2.4 µm off the ray's line,
/// σt = 0.114, d = 27.7 km. The GPU was right; the integrator had stopped at 5 % off (an
/// independent trapezoid sum gives 4.30504e-18 cd/m²).
#[test]
fn light_far_behind_in_dense_fog_with_a_long_ray_matches_an_independent_sum() {
    let far = ray([0.0, 0.0, 1.0], 27717.3309313152, 0.11437104667251019, [2.3916688319002465e-6, 0.0, -226.29546729438619], 1.0);
    let reference = far.reference();
    assert!((reference / 4.3050409681e-18 - 1.0).abs() < 1e-6, "integrator: {reference:e}");
    let gpu = probe().lock().unwrap().evaluate(&[far]).unwrap()[0];
    assert!(relative_error(gpu, reference) < BOUND, "GPU {gpu:e} against {reference:e}");
}
