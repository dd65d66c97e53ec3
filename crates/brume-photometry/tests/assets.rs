//! The committed profiles (tools/make_profiles.py) say what their recipe promises.

use brume_photometry::Profile;
use std::path::PathBuf;

fn load(name: &str) -> Profile {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/profiles").join(name);
    Profile::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn low_beam_has_its_hot_spot_below_right_and_little_above_the_cut_off() {
    let p = load("lowbeam.ies");
    let hot = p.at_angles(1.5, -1.5);
    assert!((18_000.0..22_000.0).contains(&hot), "hot spot {hot} cd");
    assert!(p.max_candela() < 22_000.0);
    // Above the cut-off (V = -0.57° on the left, up to +1° on the right) plus 1°.
    for h in [-40.0, -10.0, -2.0, 0.0] {
        for v in [0.5, 2.0, 10.0] {
            assert!(p.at_angles(h, v) < 500.0, "H {h} V {v}: {} cd", p.at_angles(h, v));
        }
    }
    for h in [10.0, 30.0] {
        assert!(p.at_angles(h, 2.5) < 500.0);
    }
    // A factor of 100 within about 1° across the cut-off.
    assert!(p.at_angles(-3.0, -1.4) / p.at_angles(-3.0, -0.2) > 30.0);
}

#[test]
fn high_beam_peaks_on_the_axis() {
    let p = load("highbeam.ies");
    assert!((p.at_direction([0.0, 0.0, 1.0]) - 63_000.0).abs() < 1.0);
}

#[test]
fn street_light_gives_6000_lm_downwards_in_both_formats() {
    let ies = load("streetlight.ies");
    let ldt = load("streetlight.ldt");
    for p in [&ies, &ldt] {
        let flux = p.flux();
        assert!((flux - 6000.0).abs() < 30.0, "{flux} lm");
        assert_eq!(p.at_direction([0.0, 0.0, -1.0]), 0.0, "nothing upwards (aim is nadir)");
    }
    for (c, g) in [(0.0, 0.0), (20.0, 61.0), (80.0, 37.0), (200.0, 70.0), (300.0, 85.0)] {
        let (a, b) = (ies.at_angles(c, g), ldt.at_angles(c, g));
        assert!((a - b).abs() < 1e-3 * a.max(1.0), "C {c} γ {g}: {a} vs {b}");
    }
}
