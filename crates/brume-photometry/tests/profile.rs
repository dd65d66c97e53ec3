//! The completed web samples exactly as the files do, the light frame's conventions, and
//! loading by extension with errors that name the file and line.

use brume_photometry::{ies, ldt, DarkSides, LightFrame, Profile, System};
use std::f64::consts::PI;

const TYPE_C_QUADRANT: &str = "IESNA:LM-63-2002\nTILT=NONE\n1 1000 2.0 3 3 1 2 0.1 0.1 0.0\n0.5 1.0 50\n\
0 45 90\n0 30 90\n100 80 10\n200 160 20\n50 40 5\n";

const TYPE_A: &str = "IESNA:LM-63-1995\nTILT=NONE\n1 -1 1 3 2 3 2 0 0 0\n1 1 55\n-5 0 5\n0 10\n\
1000 20000 300\n100 400 50\n";

/// Angles over the whole sphere and beyond, on a grid that does not hit the nodes.
fn angle_pairs() -> impl Iterator<Item = (f64, f64)> {
    (0..73).flat_map(|i| (0..37).map(move |j| (-362.3 + i as f64 * 10.03, -181.7 + j as f64 * 10.07)))
}

#[test]
fn completed_type_c_web_equals_the_files_own_sampling() {
    let f = ies::parse(TYPE_C_QUADRANT).unwrap();
    let p = Profile::from_ies(&f);
    assert_eq!(p.system, System::C);
    assert_eq!(p.h, [0.0, 30.0, 90.0, 150.0, 180.0, 210.0, 270.0, 330.0, 360.0]);
    for (h, v) in angle_pairs().filter(|&(_, v)| (0.0..=90.0).contains(&v)) {
        assert!((p.at_angles(h, v) - f.intensity(h, v)).abs() < 1e-9, "C {h} γ {v}");
    }
    assert_eq!(p.at_angles(10.0, 120.0), 0.0, "beyond the measured γ there is no light");
}

#[test]
fn completed_type_a_web_mirrors_the_horizontal_half() {
    let f = ies::parse(TYPE_A).unwrap();
    let p = Profile::from_ies(&f);
    assert_eq!(p.h, [-10.0, 0.0, 10.0]);
    for (h, v) in angle_pairs().filter(|&(h, v)| h.abs() <= 10.0 && v.abs() <= 5.0) {
        assert!((p.at_angles(h, v) - f.intensity(h, v)).abs() < 1e-9, "H {h} V {v}");
    }
    assert_eq!(p.at_angles(0.0, 0.0), 20000.0);
    assert_eq!(p.at_angles(12.0, 0.0), 0.0);
}

#[test]
fn completed_eulumdat_web_equals_the_files_own_sampling() {
    let mut lines = vec!["t", "1", "4", "8", "45", "3", "45", "r", "lum", "n", "f", "d"];
    lines.extend(["1", "1", "1", "1", "1", "0", "0", "0", "0", "100", "80", "1", "0", "1"]);
    lines.extend(["1", "LED", "1000", "3000", "80", "10"]);
    lines.extend(["0"; 10]);
    lines.extend(["0", "45", "90", "135", "180", "225", "270", "315", "0", "45", "90"]);
    lines.extend(["300", "200", "0", "250", "150", "0", "100", "50", "0"]);
    let f = ldt::parse(&lines.join("\n")).unwrap();
    let p = Profile::from_ldt(&f);
    for (c, g) in angle_pairs().filter(|&(_, g)| (0.0..=90.0).contains(&g)) {
        assert!((p.at_angles(c, g) - f.intensity(c, g)).abs() < 1e-9, "C {c} γ {g}");
    }
}

#[test]
fn light_frame_conventions() {
    let frame = LightFrame::new([0.0, 0.0, -2.0], [0.0, 3.0, 0.5]).unwrap();
    assert_eq!(frame.aim, [0.0, 0.0, -1.0]);
    assert_eq!(frame.up, [0.0, 1.0, 0.0]);
    assert_eq!(frame.right, [1.0, 0.0, 0.0]);
    assert!(LightFrame::new([0.0, 1.0, 0.0], [0.0, 2.0, 0.0]).is_none());
    assert!(LightFrame::new([0.0; 3], [0.0, 1.0, 0.0]).is_none());
    // Type A: H about up (positive to the right), V upwards.
    let a = Profile::from_ies(&ies::parse(TYPE_A).unwrap());
    let deg = |x: f64| x.to_radians();
    let (h, v) = a.angles_of([deg(10.0).sin(), 0.0, deg(10.0).cos()]);
    assert!((h - 10.0).abs() < 1e-9 && v.abs() < 1e-9);
    let (h, v) = a.angles_of([0.0, deg(5.0).sin(), deg(5.0).cos()]);
    assert!(h.abs() < 1e-9 && (v - 5.0).abs() < 1e-9);
    // Type C: γ from the aim, C from up towards right.
    let c = Profile::constant(1.0);
    let (cc, g) = c.angles_of([1.0, 0.0, 0.0]);
    assert!((cc - 90.0).abs() < 1e-9 && (g - 90.0).abs() < 1e-9);
    let (cc, g) = c.angles_of([0.0, 0.0, 1.0]);
    assert!(cc.abs() < 1e-9 && g.abs() < 1e-9);
}

#[test]
fn constant_profile_has_the_flux_of_a_point_light() {
    let p = Profile::constant(250.0);
    for dir in [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.3, -0.2, 0.1], [-1.0, 0.0, 0.0]] {
        assert_eq!(p.at_direction(dir), 250.0);
    }
    assert!((p.flux() / (4.0 * PI * 250.0) - 1.0).abs() < 1e-5);
}

#[test]
fn loading_names_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("brume-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.ies");
    std::fs::write(&bad, TYPE_A.replace("20000", "-1")).unwrap();
    let e = Profile::load(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.ies:7:") && e.contains("negative"), "{e}");
    let other = dir.join("beam.txt");
    std::fs::write(&other, TYPE_A).unwrap();
    let e = Profile::load(&other).unwrap_err().to_string();
    assert!(e.contains("beam.txt") && e.contains(".ies") && e.contains(".ldt"), "{e}");
    let e = Profile::load(&dir.join("missing.ies")).unwrap_err().to_string();
    assert!(e.contains("missing.ies") && e.contains("cannot read"), "{e}");
    let good = dir.join("good.IES");
    std::fs::write(&good, TYPE_A).unwrap();
    assert_eq!(Profile::load(&good).unwrap().max_candela(), 20000.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Between two consecutive arc crossings the arc stays in one cell of the web (or outside it):
/// the break points the CPU integrator relies on.
#[test]
fn arc_crossings_separate_the_cells_the_arc_passes_through() {
    let p = Profile::from_ies(&ies::parse(TYPE_A).unwrap());
    let p_c = Profile::from_ies(&ies::parse(TYPE_C_QUADRANT).unwrap());
    let cell = |p: &Profile, w: [f64; 3]| {
        let (h, v) = p.angles_of(w);
        let h = if p.system == System::C { h.rem_euclid(360.0) } else { h };
        let pos = |g: &[f64], x: f64| g.iter().filter(|&&a| a <= x).count();
        (pos(&p.h, h), pos(&p.v, v))
    };
    let unit = |a: [f64; 3]| {
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        a.map(|c| c / n)
    };
    for (k, profile) in [&p, &p_c].into_iter().enumerate() {
        for j in 0..12 {
            let f = j as f64 + 0.37 * k as f64;
            let v = unit([(f * 0.7).sin() * 0.3, (f * 1.3).cos() * 0.2, 1.0]);
            let other = unit([(f * 2.1).cos(), 1.0, (f * 0.4).sin()]);
            // ĥ: orthogonal to v.
            let d = v[0] * other[0] + v[1] * other[1] + v[2] * other[2];
            let h_hat = unit([0, 1, 2].map(|m| other[m] - d * v[m]));
            let (t0, t1) = (-1.5, 1.55);
            let at = |t: f64| [0, 1, 2].map(|m| t.sin() * v[m] - t.cos() * h_hat[m]);
            let mut breaks = vec![t0];
            breaks.extend(profile.arc_crossings(v, h_hat, t0, t1));
            breaks.push(t1);
            assert!(breaks.windows(2).all(|w| w[0] <= w[1]), "sorted");
            for w in breaks.windows(2) {
                let (a, b) = (w[0], w[1]);
                if b - a < 1e-9 {
                    continue;
                }
                let first = cell(profile, at(a + 1e-3 * (b - a)));
                for s in 1..20 {
                    let t = a + (b - a) * s as f64 / 20.0;
                    assert_eq!(cell(profile, at(t)), first, "profile {k}, ray {j}: the cell changes inside [{a}, {b}] at {t}");
                }
            }
            // (The other way round is not required: a plane's other half, 180° away, is also a
            // crossing and may change nothing; an extra break costs the integrator only time.)
        }
    }
}

/// An IES file (LM-63-2002, absolute photometry) with candela `f(h, v)` on the given angles.
fn ies_text(kind: u32, vertical: &[f64], horizontal: &[f64], f: &dyn Fn(f64, f64) -> f64) -> String {
    let list = |a: &[f64]| a.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(" ");
    let mut s = format!(
        "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 {} {} {kind} 2 0 0 0\n1 1 10\n{}\n{}\n",
        vertical.len(),
        horizontal.len(),
        list(vertical),
        list(horizontal)
    );
    for &h in horizontal {
        s += &list(&vertical.iter().map(|&v| f(h, v)).collect::<Vec<_>>());
        s += "\n";
    }
    s
}

fn steps(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    (0..=((hi - lo) / step).round() as usize).map(|i| lo + i as f64 * step).collect()
}

/// Every symmetry that LM-63 allows gives the same light as the full web of that light
/// (issue 15, item 7: 90…270 was clamped instead of mirrored).
#[test]
fn every_lm63_symmetry_equals_the_full_web() {
    let deg = |a: f64| a.to_radians();
    let gamma = steps(0.0, 180.0, 30.0);
    let base = |v: f64| 100.0 + 50.0 * deg(v).cos();
    // Type C: each case with a distribution that has exactly its symmetry.
    let type_c: [(&str, Vec<f64>, Box<dyn Fn(f64, f64) -> f64>); 5] = [
        ("one plane", vec![0.0], Box::new(move |_, v| base(v))),
        ("0-90", steps(0.0, 90.0, 15.0), Box::new(move |c, v| base(v) * (2.0 + deg(2.0 * c).cos()))),
        ("0-180", steps(0.0, 180.0, 15.0), Box::new(move |c, v| base(v) * (2.0 + deg(c).cos() + 0.3 * deg(2.0 * c).cos()))),
        ("90-270", steps(90.0, 270.0, 15.0), Box::new(move |c, v| base(v) * (2.0 + deg(c).sin() + 0.3 * deg(2.0 * c).cos()))),
        ("0-360", steps(0.0, 345.0, 15.0), Box::new(move |c, v| base(v) * (2.0 + deg(c).sin() + 0.5 * deg(c).cos()))),
    ];
    let full_c = steps(0.0, 345.0, 15.0);
    for (name, reduced, f) in &type_c {
        let part = Profile::from_ies(&ies::parse(&ies_text(1, &gamma, reduced, f)).unwrap());
        let full = Profile::from_ies(&ies::parse(&ies_text(1, &gamma, &full_c, f)).unwrap());
        for (c, g) in angle_pairs().filter(|&(_, g)| (0.0..=180.0).contains(&g)) {
            let (a, b) = (part.at_angles(c, g), full.at_angles(c, g));
            assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "type C {name}: C {c} γ {g}: {a} against the full web's {b}");
        }
    }
    // Types A and B: horizontals 0..90 mirror into -90..0, and so do verticals 0..90.
    for kind in [2, 3] {
        let f = move |h: f64, v: f64| (2.0 + deg(h).cos() + 0.2 * deg(2.0 * h).cos()) * (3.0 + deg(v).cos());
        let half = steps(0.0, 90.0, 15.0);
        let whole = steps(-90.0, 90.0, 15.0);
        for (name, vertical, horizontal) in [("H 0-90", &whole, &half), ("V 0-90", &half, &whole), ("both 0-90", &half, &half)] {
            let part = Profile::from_ies(&ies::parse(&ies_text(kind, vertical, horizontal, &f)).unwrap());
            let full = Profile::from_ies(&ies::parse(&ies_text(kind, &whole, &whole, &f)).unwrap());
            for (h, v) in angle_pairs().filter(|&(h, v)| h.abs() <= 90.0 && v.abs() <= 90.0) {
                let (a, b) = (part.at_angles(h, v), full.at_angles(h, v));
                assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "type {kind} {name}: H {h} V {v}: {a} against {b}");
            }
        }
    }
}

/// A type C web whose pole (γ = 180°) has different values in different C planes is not
/// single-valued: it is warned about (the property test of issue 15 found such webs 2e-3 off
/// with every method). The committed profiles are single-valued.
#[test]
fn a_web_that_is_not_single_valued_at_a_pole_is_warned_about() {
    let two_valued =
        "IESNA:LM-63-2002\nTILT=NONE\n1 -1 0.5 2 3 1 2 0 0 0\n0.5 1 10\n0.0 180.0\n90.0 180.0 270.0\n0.0 0.0\n0.0 0.0\n0.0 2108.0\n";
    let p = Profile::from_ies(&ies::parse(two_valued).unwrap());
    let w = p.pole_warning().expect("a warning");
    assert!(w.contains("γ = 180°") && w.contains("0 to 527 cd"), "{w}");
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/profiles");
    for f in ["lowbeam.ies", "highbeam.ies", "spot.ies", "streetlight.ies", "streetlight.ldt"] {
        let p = Profile::load(&assets.join(f)).unwrap();
        assert_eq!(p.pole_warning(), None, "{f}");
    }
}

/// The slice tables take the continued web's value and whether a direction is inside the
/// measured web from one look-up: both agree with the separate ones, for webs of each system
/// that end inside the sphere (type A: V from 0, type C: γ to 90°).
#[test]
fn extended_and_inside_agree_with_the_separate_look_ups() {
    let webs = [Profile::from_ies(&ies::parse(TYPE_A).unwrap()), Profile::from_ies(&ies::parse(TYPE_C_QUADRANT).unwrap())];
    for p in &webs {
        let (mut inside, mut outside) = (0, 0);
        for i in 0..40 {
            for j in 0..20 {
                let (theta, phi) = ((j as f64 + 0.5) * PI / 20.0, i as f64 * 2.0 * PI / 40.0);
                let d = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
                let (value, is_in) = p.extended_and_inside(d, 10.0);
                assert_eq!(value, p.extended_at_direction(d, 10.0));
                assert_eq!(is_in, p.is_inside(d), "{d:?}");
                if is_in {
                    inside += 1;
                } else {
                    outside += 1;
                }
            }
        }
        assert!(inside > 0 && outside > 0, "directions on both sides of the web's edge");
    }
}

/// A walk's look-ups from a carried cursor (`at_direction_near`, the pixel records' walk) give
/// `at_direction`'s values bit for bit, along arcs walked forwards, backwards and by jumps, on
/// webs of each system.
#[test]
fn look_ups_from_a_carried_cursor_are_the_plain_ones() {
    let webs = [Profile::from_ies(&ies::parse(TYPE_A).unwrap()), Profile::from_ies(&ies::parse(TYPE_C_QUADRANT).unwrap())];
    for p in &webs {
        let mut cursor = brume_photometry::WebCursor::default();
        let mut lit = 0;
        for arc in 0..12 {
            // Great circles through the aim's neighbourhood, tilted across it.
            let tilt = arc as f64 * 0.1 - 0.6;
            let (a, b) = ([tilt.sin(), 0.0, tilt.cos()], [0.0, 1.0, 0.0]);
            // Forwards, backwards, and in strides that skip cells.
            let order = (0..400).chain((0..400).rev()).chain((0..400).map(|k| (k * 37) % 400));
            for k in order {
                let t = -PI + 2.0 * PI * k as f64 / 400.0;
                let d = [a[0] * t.cos() + b[0] * t.sin(), a[1] * t.cos() + b[1] * t.sin(), a[2] * t.cos() + b[2] * t.sin()];
                let plain = p.at_direction(d);
                assert_eq!(p.at_direction_near(d, &mut cursor).to_bits(), plain.to_bits(), "{d:?}");
                lit += usize::from(plain > 0.0);
            }
        }
        assert!(lit > 50, "the arcs cross the light: {lit} lit look-ups");
    }
}

/// Runs of all-zero lines at the ends of a web are dropped, keeping the one zero line next to
/// the light, so that the web's outer edge is where the light ends (a spot that is dark from
/// 10.5° to 90°): the intensity is the file's everywhere, and a full turn of C is kept whole.
#[test]
fn zero_lines_at_the_ends_of_a_web_are_trimmed_and_the_light_is_unchanged() {
    let gamma = [0.0, 5.0, 10.0, 10.5, 20.0, 45.0, 90.0];
    let spot = |_: f64, v: f64| if v <= 10.0 { 20000.0 - 100.0 * v } else { 0.0 };
    let file = ies::parse(&ies_text(1, &gamma, &[0.0], &spot)).unwrap();
    let p = Profile::from_ies(&file);
    assert_eq!(p.v, [0.0, 5.0, 10.0, 10.5], "the γ list ends at the first zero line");
    assert_eq!(p.h, [0.0, 360.0], "a full turn of C is not trimmed");
    for (c, g) in angle_pairs().filter(|&(_, g)| (0.0..=90.0).contains(&g)) {
        assert!((p.at_angles(c, g) - file.intensity(c, g)).abs() < 1e-9, "C {c} γ {g}");
    }
    // Type A: dark below V = -10° and outside H = ±20°, on both ends of both lists.
    let vertical = steps(-30.0, 30.0, 5.0);
    let horizontal = steps(-40.0, 40.0, 10.0);
    let beam = |h: f64, v: f64| if h.abs() <= 15.0 && v >= -5.0 { 1000.0 + 10.0 * h - 20.0 * v } else { 0.0 };
    let file = ies::parse(&ies_text(2, &vertical, &horizontal, &beam)).unwrap();
    let p = Profile::from_ies(&file);
    assert_eq!(p.h, [-20.0, -10.0, 0.0, 10.0, 20.0]);
    assert_eq!(p.v, steps(-10.0, 30.0, 5.0), "the upper end is lit and stays");
    for (h, v) in angle_pairs().filter(|&(h, v)| h.abs() <= 40.0 && v.abs() <= 30.0) {
        assert!((p.at_angles(h, v) - file.intensity(h, v)).abs() < 1e-9, "H {h} V {v}");
    }
}

/// A web trimmed to its light ends in dark lines: its edges there are dark (no step), and the
/// directions beyond them are outside the web but within its stepping edges; a web whose edges
/// carry light, or that ends at its one zero line, has no dark edge.
#[test]
fn dark_edges_are_told_apart_from_the_edges_where_the_light_steps() {
    let gamma = [0.0, 5.0, 10.0, 10.5, 20.0, 90.0];
    let spot = |_: f64, v: f64| if v <= 10.0 { 20000.0 } else { 0.0 };
    let p = Profile::from_ies(&ies::parse(&ies_text(1, &gamma, &[0.0], &spot)).unwrap());
    assert_eq!(p.dark_sides(), DarkSides { h: [false, false], v: [false, true] });
    assert_eq!(p.edge_lines_by_kind(), ((vec![], vec![]), (vec![], vec![10.5])));
    let towards = |g: f64| [0.0, g.to_radians().sin(), g.to_radians().cos()];
    let dark = p.dark_sides();
    for (g, inside) in [(3.0, true), (10.4, true), (10.6, false), (60.0, false), (170.0, false)] {
        assert_eq!(p.is_inside(towards(g)), inside, "γ {g}");
        assert!(p.is_within_stepping_edges(towards(g), dark), "γ {g}: the only edge is dark");
        assert_eq!(p.extended_and_within(towards(g), 10.0, dark), (p.extended_at_direction(towards(g), 10.0), true));
        // The tables read through a dark edge uncut, so what they hold there is the light: 0
        // beyond it, and no slope carried past it.
        assert_eq!(p.extended_with_carry(towards(g), 10.0, dark, 1.0), (p.at_direction(towards(g)), true), "γ {g}");
    }
    // The arc (0, cos θ, sin θ) from γ = 32.7° to 4.1° crosses the dark cone once, at
    // θ = 79.5°, and no stepping edge.
    let (stepping, dark_crossings) = p.edge_crossings_by_kind([0.0, 0.0, 1.0], [0.0, -1.0, 0.0], 1.0, 1.5);
    assert!(stepping.is_empty());
    assert_eq!(dark_crossings.len(), 1);
    assert!((dark_crossings[0] - 79.5f64.to_radians()).abs() < 1e-12);
    // The type A test web is lit up to its edges; a web whose measured range ends at its one
    // zero line (a full cut-off street light at γ = 90°) keeps that edge as it is.
    let a = Profile::from_ies(&ies::parse(TYPE_A).unwrap());
    assert_eq!(a.dark_sides(), DarkSides::default());
    assert_eq!(a.edge_lines_by_kind().0, a.edge_lines());
    let cut_off = |_: f64, v: f64| if v < 90.0 { 500.0 } else { 0.0 };
    let street = Profile::from_ies(&ies::parse(&ies_text(1, &[0.0, 45.0, 90.0], &[0.0], &cut_off)).unwrap());
    assert_eq!(street.v, [0.0, 45.0, 90.0]);
    assert_eq!(street.dark_sides(), DarkSides::default());
}

/// Past an edge where the light may step, the slice tables' continuation adds the edge cell's
/// slope times a weight: with weight 1 value and slope match across the edge (a slice's table
/// read between its own crossing and the ray's sees no kink), with 0 it is the plain
/// continuation. On a web that rises from 0 at its edge (the floodlight's kind) the carried
/// continuation is negative beyond it.
#[test]
fn the_carried_continuation_has_no_kink_at_a_stepping_edge() {
    let vertical = steps(-30.0, 30.0, 5.0);
    let horizontal = steps(-40.0, 40.0, 10.0);
    let ramp = |h: f64, v: f64| (40.0 - h.abs()) * (100.0 + v);
    let p = Profile::from_ies(&ies::parse(&ies_text(2, &vertical, &horizontal, &ramp)).unwrap());
    assert_eq!(p.dark_sides(), DarkSides::default(), "lit next to its zero edges: no dark side");
    // Type B: H = atan2(x, hypot(y, z)), V = atan2(y, z); along H at V = 10° across the edge at
    // H = 40°, where the slope inside is -110 cd per degree.
    let towards = |h: f64| {
        let (h, v) = (h.to_radians(), 10f64.to_radians());
        [h.sin(), h.cos() * v.sin(), h.cos() * v.cos()]
    };
    let at = |h: f64, carry: f64| p.extended_with_carry(towards(h), 10.0, DarkSides::default(), carry).0;
    let slope_in = (at(40.0, 1.0) - at(39.99, 1.0)) / 0.01;
    let slope_out = (at(40.01, 1.0) - at(40.0, 1.0)) / 0.01;
    assert!((slope_in + 110.0).abs() < 1e-3, "{slope_in}");
    assert!((slope_out - slope_in).abs() < 1.0, "{slope_in} inside, {slope_out} outside");
    assert!(at(40.5, 1.0) < 0.0, "the ramp carried past its zero");
    // Without the carry, the plain continuation: the edge's value (0), faded.
    assert_eq!(at(40.5, 0.0), p.extended_at_direction(towards(40.5), 10.0));
    assert_eq!(at(40.5, 0.0), 0.0);
    assert!((at(40.5, 0.5) - 0.5 * at(40.5, 1.0)).abs() < 1e-9);
    // Inside the web the weight changes nothing.
    assert_eq!(at(35.0, 1.0), p.at_direction(towards(35.0)));
}

/// Between two of an arc's `fade_crossings`, `is_beyond_fade` holds at every point or at none,
/// and where it holds the continued web is 0 and outside whatever it carries: the slice tables
/// skip those look-ups. Every profile of assets/ and tests/scenes/found/ (types A, B and C,
/// full and partial turns, trimmed webs with dark sides), along great circles in all directions.
#[test]
fn the_fade_crossings_bound_where_the_continued_web_is_zero() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let files = brume_photometry::profile_files(&[root.join("assets/profiles"), root.join("tests/scenes/found")]).expect("profiles");
    assert!(files.len() >= 10, "{} profiles", files.len());
    let unit = |a: [f64; 3]| {
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        a.map(|c| c / n)
    };
    let fade = 10.0;
    let (mut beyond, mut not) = (0, 0);
    for path in &files {
        let p = Profile::load(path).expect("profile");
        let dark = p.dark_sides();
        for j in 0..24 {
            let f = j as f64;
            let v = unit([(f * 0.7).sin(), (f * 1.3).cos(), (f * 0.9).sin() + 0.2]);
            let other = unit([(f * 2.1).cos(), 1.0 - 0.1 * f, (f * 0.4).sin()]);
            let d = v[0] * other[0] + v[1] * other[1] + v[2] * other[2];
            let h_hat = unit([0, 1, 2].map(|m| other[m] - d * v[m]));
            let at = |t: f64| [0, 1, 2].map(|m| t.sin() * v[m] - t.cos() * h_hat[m]);
            let (t0, t1) = (-PI, PI);
            let mut cuts = vec![t0];
            cuts.extend(p.fade_crossings(v, h_hat, t0, t1, fade));
            cuts.push(t1);
            for w in cuts.windows(2) {
                let (a, b) = (w[0], w[1]);
                if b - a < 1e-9 {
                    continue;
                }
                let middle = p.is_beyond_fade(at(0.5 * (a + b)), fade, dark);
                for s in 1..40 {
                    let t = a + (b - a) * s as f64 / 40.0;
                    let here = p.is_beyond_fade(at(t), fade, dark);
                    assert_eq!(here, middle, "{path:?}, arc {j}: is_beyond_fade changes inside [{a}, {b}] at {t}");
                    if here {
                        beyond += 1;
                        for carry in [0.0, 0.5, 1.0] {
                            assert_eq!(p.extended_with_carry(at(t), fade, dark, carry), (0.0, false), "{path:?}, arc {j}, t {t}");
                        }
                    } else {
                        not += 1;
                    }
                }
            }
        }
    }
    assert!(beyond > 1000 && not > 1000, "{beyond} points beyond the fade, {not} not");
}

/// Every committed profile is continuous across its seam (the pixel records' walk reuses a
/// slope across piece ends only then), and a web of a full turn whose two ends differ is not.
#[test]
fn a_web_whose_full_turn_ends_differ_has_a_seam() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for path in brume_photometry::profile_files(&[root.join("assets/profiles"), root.join("tests/scenes/found")]).expect("profiles") {
        assert!(Profile::load(&path).expect("profile").is_seamless(), "{path:?}");
    }
    let dark = DarkSides::default();
    // Type A over H from -180° to 180°, V -10° to 10°: the ±180° lines equal, then not.
    let mut a =
        Profile { system: System::A, h: vec![-180.0, 0.0, 180.0], v: vec![-10.0, 10.0], cd: vec![5.0, 5.0, 9.0, 9.0, 5.0, 5.0], dark };
    assert!(a.is_seamless());
    a.cd[4] = 6.0;
    assert!(!a.is_seamless(), "H = 180° differs from H = -180°");
    // Type B over V from -180° to 180°: its planes are V.
    let b = Profile { system: System::B, h: vec![-10.0, 10.0], v: vec![-180.0, 0.0, 180.0], cd: vec![5.0, 9.0, 4.0, 5.0, 9.0, 5.0], dark };
    assert!(!b.is_seamless(), "V = 180° differs from V = -180° on the first H line");
    // Type C: the 360° line differs from the 0° line; and a half turn has no seam.
    let c = Profile { system: System::C, h: vec![0.0, 360.0], v: vec![0.0, 90.0], cd: vec![1.0, 2.0, 1.0, 3.0], dark };
    assert!(!c.is_seamless());
    let half = Profile { system: System::C, h: vec![0.0, 180.0], v: vec![0.0, 90.0], cd: vec![1.0, 2.0, 1.0, 3.0], dark };
    assert!(half.is_seamless());
}
