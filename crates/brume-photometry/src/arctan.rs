//! Two `atan2` at once, for the slice tables' walks along arcs of the web, where the standard
//! library's two per look-up were a third of the build (docs/method.md, "The build on the
//! host"). Within 2 ulp of `f64::atan2`, which is correctly rounded; a walk whose results are
//! stored in f32 does not need that. The integrator and every other look-up keep the standard
//! library's.
//!
//! Why written here: the two angles of a web look-up are independent, and this form has no
//! branch on the values, so the compiler computes both lanes in one SIMD register (one
//! division for both, twice). One `atan2` written this way was no faster than glibc's (13 and
//! 14 ns on this host); the pair is about 20 ns against 33.
//!
//! The ratio t = min/max of the two magnitudes lies in [0, 1]; it is moved next to the
//! nearest of nine points c = k/8 by atan t = atan c + atan((t − c)/(1 + t c)), which leaves
//! an argument of at most 1/16, where the series to the 13th power is exact to 1e-18 rad.

/// atan(k/8), k = 0 ..= 8, by the standard library (checked in the tests below).
const ATAN_EIGHTHS: [f64; 9] = [
    0.0,
    0.12435499454676144,
    0.24497866312686414,
    0.35877067027057225,
    0.4636476090008061,
    0.5585993153435624,
    0.6435011087932844,
    0.7188299996216245,
    0.7853981633974483,
];

/// `[y[0].atan2(x[0]), y[1].atan2(x[1])]` to within 2 ulp. A zero, infinity or NaN in either
/// pair sends both to the standard library.
pub fn atan2_pair(y: [f64; 2], x: [f64; 2]) -> [f64; 2] {
    let (a0, finite0) = reduced_atan2(y[0], x[0]);
    let (a1, finite1) = reduced_atan2(y[1], x[1]);
    if finite0 && finite1 {
        [a0, a1]
    } else {
        [y[0].atan2(x[0]), y[1].atan2(x[1])]
    }
}

/// atan2(y, x), and whether both are finite and not both zero (where the value holds). Every
/// choice is a select, not a branch, so that two calls side by side vectorise.
#[inline(always)]
fn reduced_atan2(y: f64, x: f64) -> (f64, bool) {
    let (ay, ax) = (y.abs(), x.abs());
    let swap = ay > ax;
    let lo = if swap { ax } else { ay };
    let hi = if swap { ay } else { ax };
    let valid = lo > 0.0 && hi < f64::INFINITY;
    let t = lo / hi;
    // min(8) keeps an invalid lane's index (t NaN or 1) in the table.
    let k = ((t * 8.0 + 0.5) as usize).min(8);
    let c = k as f64 * 0.125;
    // t - c is exact near c (Sterbenz), so the reduced argument keeps its relative precision.
    let u = (t - c) / (1.0 + t * c);
    let z = u * u;
    let series = 1.0 - z * (1.0 / 3.0 - z * (1.0 / 5.0 - z * (1.0 / 7.0 - z * (1.0 / 9.0 - z * (1.0 / 11.0 - z * (1.0 / 13.0))))));
    let mut a = ATAN_EIGHTHS[k] + u * series;
    a = if swap { std::f64::consts::FRAC_PI_2 - a } else { a };
    a = if x < 0.0 { std::f64::consts::PI - a } else { a };
    (if y < 0.0 { -a } else { a }, valid)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many f64 lie between two values of the same sign (0 if equal).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} and {b} have one sign");
        a.abs().to_bits().abs_diff(b.abs().to_bits())
    }

    #[test]
    fn the_table_is_the_standard_librarys_atan() {
        for (k, &a) in ATAN_EIGHTHS.iter().enumerate() {
            assert_eq!(a, (k as f64 / 8.0).atan(), "k {k}");
        }
    }

    #[test]
    fn agrees_with_the_standard_library_everywhere() {
        // Every octant, the points c = k/8 and halfway between, tiny and huge magnitudes.
        let mut worst = 0;
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut check = |y: [f64; 2], x: [f64; 2]| {
            let fast = atan2_pair(y, x);
            for lane in 0..2 {
                let exact = y[lane].atan2(x[lane]);
                let d = ulps(fast[lane], exact);
                assert!(d <= 2, "atan2({:e}, {:e}): {} against {exact}, {d} ulp apart", y[lane], x[lane], fast[lane]);
                worst = worst.max(d);
            }
        };
        for i in 0..200_000 {
            let (a, b) = ((next() * 2.0 - 1.0) * std::f64::consts::PI, (next() * 2.0 - 1.0) * std::f64::consts::PI);
            let (r, s) = (10f64.powf(next() * 40.0 - 20.0), 10f64.powf(next() * 600.0 - 300.0));
            check([r * a.sin(), s * b.sin()], [r * a.cos(), s * b.cos()]);
            let k = (i % 17) as f64 / 16.0;
            check([k * r, -s], [r, -k * s]);
        }
        check([1e-300, f64::MIN_POSITIVE], [1.0, 3.0]);
        check([1.0, 1e300], [1e-300, -1e300]);
        assert!(worst > 0, "the comparison compared something");
    }

    #[test]
    fn zeros_infinities_and_nan_are_the_standard_librarys() {
        let special = [0.0, -0.0, 1.0, -1.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        for &y in &special {
            for &x in &special {
                for [a, b] in [[(y, x), (0.5, 2.0)], [(0.5, 2.0), (y, x)]] {
                    let fast = atan2_pair([a.0, b.0], [a.1, b.1]);
                    for (got, (y, x)) in fast.into_iter().zip([a, b]) {
                        let exact = y.atan2(x);
                        assert!(got.to_bits() == exact.to_bits() || ulps(got, exact) <= 2, "atan2({y}, {x}): {got}, {exact}");
                    }
                }
            }
        }
    }
}
