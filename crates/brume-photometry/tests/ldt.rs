//! The EULUMDAT parser on small hand-written files of each symmetry indicator, and on each
//! malformed case; and no input makes it panic.

use brume_photometry::ldt;
use proptest::prelude::*;

/// A file's text: the 26 header lines, one lamp set of 2000 lm, ten direct ratios, the C and γ
/// angles, then the intensities (cd/klm), one value a line.
fn file(isym: u8, c: &[f64], gamma: &[f64], values: &[f64]) -> String {
    let mut l: Vec<String> = vec![
        "brume tests".into(),
        "1".into(),
        isym.to_string(),
        c.len().to_string(),
        "0".into(),
        gamma.len().to_string(),
        "0".into(),
        "report 1".into(),
        "test luminaire".into(),
        "T-1".into(),
        "test.ldt".into(),
        "2026-12-13".into(),
    ];
    l.extend(["600", "200", "100", "500", "100", "0", "0", "0", "0", "100", "80", "1.5", "0", "1"].map(String::from));
    l.extend(["1", "LED", "2000", "3000", "80", "25"].map(String::from));
    l.extend((0..10).map(|k| format!("0.{k}")));
    l.extend(c.iter().chain(gamma).chain(values).map(|v| v.to_string()));
    l.join("\r\n") + "\r\n"
}

#[test]
fn rotational_symmetry_stores_one_plane() {
    let f = ldt::parse(&file(1, &[0.0, 90.0, 180.0, 270.0], &[0.0, 90.0, 180.0], &[100.0, 50.0, 0.0])).unwrap();
    assert_eq!(f.name, "test luminaire");
    assert_eq!(f.stored_c, [0.0]);
    // 2000 lm / 1000 × conversion factor 1.5.
    assert_eq!(f.candela[0], [300.0, 150.0, 0.0]);
    for c in [0.0, 77.0, 200.0, 359.0] {
        assert_eq!(f.intensity(c, 45.0), 225.0);
    }
}

#[test]
fn no_symmetry_wraps_from_the_last_plane_to_c0() {
    let c = [0.0, 90.0, 180.0, 270.0];
    let f = ldt::parse(&file(0, &c, &[0.0, 90.0], &[10.0, 10.0, 20.0, 20.0, 30.0, 30.0, 40.0, 40.0])).unwrap();
    assert_eq!(f.stored_c, c);
    assert_eq!(f.intensity(270.0, 0.0), 40.0 * 3.0);
    assert!((f.intensity(315.0, 0.0) - 25.0 * 3.0).abs() < 1e-12, "halfway between C270 and C360 = C0");
}

#[test]
fn symmetry_about_c0_c180_mirrors_the_other_half() {
    let c = [0.0, 90.0, 180.0, 270.0];
    let f = ldt::parse(&file(2, &c, &[0.0, 90.0], &[10.0, 10.0, 20.0, 20.0, 30.0, 30.0])).unwrap();
    assert_eq!(f.stored_c, [0.0, 90.0, 180.0]);
    assert_eq!(f.intensity(270.0, 0.0), f.intensity(90.0, 0.0));
    assert_eq!(f.intensity(300.0, 0.0), f.intensity(60.0, 0.0));
}

#[test]
fn symmetry_about_c90_c270_mirrors_the_other_half() {
    let c = [0.0, 90.0, 180.0, 270.0];
    let f = ldt::parse(&file(3, &c, &[0.0, 90.0], &[20.0, 20.0, 30.0, 30.0, 40.0, 40.0])).unwrap();
    assert_eq!(f.stored_c, [90.0, 180.0, 270.0]);
    // C0 mirrors C180, C60 mirrors C120, C300 mirrors C240.
    assert_eq!(f.intensity(0.0, 0.0), 90.0);
    assert_eq!(f.intensity(60.0, 0.0), f.intensity(120.0, 0.0));
    assert_eq!(f.intensity(300.0, 0.0), f.intensity(240.0, 0.0));
}

#[test]
fn symmetry_about_both_planes_stores_a_quadrant() {
    let c = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0];
    let f = ldt::parse(&file(4, &c, &[0.0, 90.0], &[10.0, 10.0, 20.0, 20.0, 30.0, 30.0])).unwrap();
    assert_eq!(f.stored_c, [0.0, 45.0, 90.0]);
    for mirrored in [135.0, 225.0, 315.0] {
        assert_eq!(f.intensity(mirrored, 0.0), f.intensity(45.0, 0.0));
    }
    assert_eq!(f.intensity(180.0, 0.0), f.intensity(0.0, 0.0));
}

#[test]
fn decimal_commas_are_read() {
    let text = file(1, &[0.0], &[0.0, 90.0], &[100.0, 50.0]).replace("1.5\r\n", "1,5\r\n");
    assert_eq!(ldt::parse(&text).unwrap().candela[0], [300.0, 150.0]);
}

fn fails(text: &str, line: usize, needle: &str) {
    let e = ldt::parse(text).expect_err("malformed input must be an error");
    assert_eq!(e.line, line, "{e}");
    assert!(e.message.contains(needle), "{e}: expected {needle:?}");
}

#[test]
fn every_malformed_case_names_its_line() {
    let good = file(1, &[0.0], &[0.0, 90.0], &[100.0, 50.0]);
    let lines: Vec<&str> = good.lines().collect();
    let with = |line: usize, text: &str| {
        let mut l = lines.clone();
        l[line - 1] = text;
        l.join("\n")
    };
    fails(&lines[..10].join("\n"), 10, "26 lines");
    fails(&with(3, "7"), 3, "symmetry indicator");
    fails(&with(4, "0"), 4, "number of C planes");
    fails(&with(6, "2.5"), 6, "γ angles");
    fails(&with(24, "-1"), 24, "conversion factor -1 is out of range");
    fails(&with(24, "1e300"), 24, "out of range");
    fails(&with(24, "x"), 24, "not a finite number");
    fails(&with(26, "0"), 26, "lamp sets");
    fails(&with(29, "-5"), 29, "must be positive");
    fails(&with(44, "NaN"), 44, "not a finite number");
    // Lines 43 (the C angle), 44-45 (γ), 46-47 (intensities).
    fails(&with(45, "0"), 45, "not strictly increasing");
    fails(&with(45, "200"), 45, "outside");
    fails(&with(46, "-3"), 46, "negative");
    fails(&(good.clone() + "7\n"), 48, "unexpected");
    fails(&lines[..46].join("\n"), 46, "ends before the intensity");
    // Symmetry 2 needs C planes running to 180.
    fails(&file(2, &[0.0, 90.0], &[0.0], &[1.0, 1.0]), 4, "do not run from 0 to 180");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]
    /// Arbitrary bytes, and a real file cut short or spliced with arbitrary bytes, never panic.
    #[test]
    fn no_input_panics(bytes in prop::collection::vec(any::<u8>(), 0..400), cut in 0usize..400) {
        let _ = ldt::parse(&String::from_utf8_lossy(&bytes));
        let good = file(4, &[0.0, 90.0, 180.0, 270.0], &[0.0, 45.0, 90.0], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let cut = cut.min(good.len());
        let _ = ldt::parse(&good[..cut]);
        let spliced = format!("{}{}{}", &good[..cut], String::from_utf8_lossy(&bytes), &good[cut..]);
        let _ = ldt::parse(&spliced);
    }
}
