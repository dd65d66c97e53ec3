//! The IES parser on small hand-written files of each type, symmetry and header version, and on
//! each malformed case; and no input makes it panic.

use brume_photometry::ies::{self, PhotometricType};
use proptest::prelude::*;

/// Type C, quadrant symmetric (horizontals 0..90), LM-63-2002, multiplier 2, ballast 0.5.
const TYPE_C_QUADRANT: &str = "IESNA:LM-63-2002
[TEST] hand-written
[MANUFAC] brume tests
TILT=NONE
1 1000 2.0 3 2 1 2 0.1 0.1 0.0
0.5 1.0 50
0 45 90
0 90
100 80 10
200 160 20
";

/// Type C, rotationally symmetric (one horizontal angle), no version line (LM-63-1986/1991).
const TYPE_C_ROUND: &str = "[TEST] old\nTILT=NONE\n1 -1 1 3 1 1 2 0 0 0\n1 1 10\n0 60 180\n0\n500 250 0\n";

/// Type A (automotive): horizontal -10..10, vertical -5..5, LM-63-1995 with a ballast-lamp factor.
const TYPE_A: &str = "IESNA:LM-63-1995
TILT=NONE
1 -1 1 3 3 3 2 0 0 0
1 0.5 55
-5 0 5
-10 0 10
100 400 50
1000 20000 300
100 400 50
";

/// Type B, symmetric about 0 in both angles, LM-63-2019 header, values spread over lines.
const TYPE_B: &str = "IES:LM-63-2019
[TEST] b
TILT=NONE
1 -1 1 2 2 2 2 0 0 0 1 1 10
0 30
0
30
60 30
20 10
";

#[test]
fn type_c_quadrant_file_is_read_scaled_and_mirrored() {
    let f = ies::parse(TYPE_C_QUADRANT).unwrap();
    assert_eq!(f.photometric_type, PhotometricType::C);
    assert_eq!(f.version.as_deref(), Some("IESNA:LM-63-2002"));
    assert_eq!(f.vertical, [0.0, 45.0, 90.0]);
    // multiplier 2 × ballast 0.5 (the 2002 "future use" factor is ignored).
    assert_eq!(f.candela[0], [100.0, 80.0, 10.0]);
    assert_eq!(f.intensity(0.0, 0.0), 100.0);
    assert_eq!(f.intensity(90.0, 45.0), 160.0);
    assert!((f.intensity(45.0, 0.0) - 150.0).abs() < 1e-12, "bilinear between C0 and C90");
    // Quadrant symmetry: C = 270, 180 + 90, and -90 equal C = 90; C = 135 equals C = 45.
    for h in [270.0, -90.0] {
        assert_eq!(f.intensity(h, 45.0), f.intensity(90.0, 45.0));
    }
    assert_eq!(f.intensity(135.0, 20.0), f.intensity(45.0, 20.0));
    assert_eq!(f.intensity(225.0, 20.0), f.intensity(45.0, 20.0));
}

#[test]
fn rotationally_symmetric_file_without_version_line() {
    let f = ies::parse(TYPE_C_ROUND).unwrap();
    assert_eq!(f.version, None);
    for h in [0.0, 77.0, 300.0] {
        assert_eq!(f.intensity(h, 30.0), 375.0);
    }
    assert_eq!(f.intensity(10.0, 180.0), 0.0);
}

#[test]
fn type_a_headlamp_grid_with_the_1995_ballast_lamp_factor() {
    let f = ies::parse(TYPE_A).unwrap();
    assert_eq!(f.photometric_type, PhotometricType::A);
    // 1995: the ballast-lamp factor 0.5 applies.
    assert_eq!(f.intensity(0.0, 0.0), 10000.0);
    assert_eq!(f.intensity(-10.0, -5.0), 50.0);
    assert!((f.intensity(5.0, 0.0) - 0.5 * (10000.0 + 200.0)).abs() < 1e-9);
    // Beyond the measured grid the edge value holds.
    assert_eq!(f.intensity(40.0, 0.0), f.intensity(10.0, 0.0));
}

#[test]
fn type_b_symmetric_halves_mirror_into_negative_angles() {
    let f = ies::parse(TYPE_B).unwrap();
    assert_eq!(f.photometric_type, PhotometricType::B);
    assert_eq!(f.version.as_deref(), Some("IES:LM-63-2019"));
    assert_eq!(f.intensity(-30.0, -30.0), f.intensity(30.0, 30.0));
    assert_eq!(f.intensity(0.0, 0.0), 60.0);
}

fn fails(text: &str, line: usize, needle: &str) {
    let e = ies::parse(text).expect_err("malformed");
    assert_eq!(e.line, line, "{e}");
    assert!(e.message.contains(needle), "{e}");
}

#[test]
fn every_malformed_case_names_its_line() {
    fails("IESNA:LM-63-2002\n[TEST] x\n1 2 3\n", 3, "TILT=NONE");
    fails("IESNA:LM-63-2002\nTILT=INCLUDE\n", 2, "not supported");
    fails(&TYPE_C_QUADRANT.replace("1 1000 2.0 3 2 1", "1 1000 2.0 3 2 7"), 5, "photometric type");
    fails(&TYPE_C_QUADRANT.replace("1 1000 2.0 3 2 1", "1 1000 2.0 0 2 1"), 5, "vertical angles = 0");
    fails(&TYPE_C_QUADRANT.replace("0 45 90\n", "0 90 45\n"), 7, "not strictly increasing");
    fails(&TYPE_C_QUADRANT.replace("200 160 20", "200 x 20"), 10, "not a finite number");
    fails(&TYPE_C_QUADRANT.replace("200 160 20", "200 -1 20"), 10, "negative");
    fails(&TYPE_C_QUADRANT.replace("200 160 20\n", ""), 9, "file ends");
    fails(&TYPE_C_QUADRANT.replace("200 160 20", "200 160 20 7"), 10, "unexpected");
    fails(&TYPE_C_QUADRANT.replace("1 1000 2.0", "1 1000 -2.0"), 5, "multiplier");
    fails(&TYPE_C_QUADRANT.replace("100 80 10", "100 80 inf"), 9, "finite");
}

/// Every photometric factor is checked as the candela values are (issue 15, item 6), and the
/// scaled candela must stay within brume's range (item 9).
#[test]
fn every_photometric_factor_is_validated() {
    let header = "1 1000 2.0 3 2 1 2 0.1 0.1 0.0\n0.5 1.0 50";
    let with = |h: &str| TYPE_C_QUADRANT.replace(header, h);
    fails(&with("1 1000 2.0 3 2 1 2 0.1 0.1 0.0\n-1 1.0 50"), 6, "ballast factor");
    fails(&with("1 1000 2.0 3 2 1 2 0.1 0.1 0.0\n0 1.0 50"), 6, "ballast factor");
    fails(&with("1 1000 1e300 3 2 1 2 0.1 0.1 0.0\n0.5 1.0 50"), 5, "multiplier");
    fails(&with("1 1000 0 3 2 1 2 0.1 0.1 0.0\n0.5 1.0 50"), 5, "multiplier");
    fails(&with("1 -5 2.0 3 2 1 2 0.1 0.1 0.0\n0.5 1.0 50"), 5, "lumens");
    fails(&with("0 1000 2.0 3 2 1 2 0.1 0.1 0.0\n0.5 1.0 50"), 5, "lamps");
    fails(&TYPE_C_QUADRANT.replace("200 160 20", "200 1e39 20"), 10, "limit");
    // LM-63-1995 uses the ballast-lamp factor; 2002 calls it "future use" and ignores it.
    fails(&TYPE_A.replace("1 0.5 55", "1 -0.5 55"), 4, "ballast-lamp");
    assert!(ies::parse(&with("1 1000 2.0 3 2 1 2 0.1 0.1 0.0\n0.5 -1.0 50")).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Any bytes: an error or a file, never a panic; and a file that parses samples finitely.
    #[test]
    fn no_input_panics(bytes in prop::collection::vec(any::<u8>(), 0..400), cut in 0usize..400) {
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(f) = ies::parse(&text) {
            prop_assert!(f.intensity(12.0, 34.0).is_finite());
        }
        // Also every prefix of a valid file, and a valid file with garbage spliced in.
        let valid = TYPE_C_QUADRANT;
        let at = cut.min(valid.len());
        let at = (0..=at).rev().find(|&i| valid.is_char_boundary(i)).unwrap();
        let _ = ies::parse(&valid[..at]);
        let spliced = format!("{}{}{}", &valid[..at], text, &valid[at..]);
        if let Ok(f) = ies::parse(&spliced) {
            prop_assert!(f.intensity(-400.0, 200.0).is_finite());
        }
    }
}
