//! Adaptive Gauss–Kronrod (7/15 points) quadrature with global error control: the interval with
//! the largest error estimate is bisected until the sum of estimates meets the tolerance (the
//! QUADPACK QAG strategy). Written here because no maintained pure-Rust crate offers global
//! adaptive GK with a returned error estimate and infinite-interval mapping in f64.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

const XGK: [f64; 8] = [
    0.991455371120812639206854697526329,
    0.949107912342758524526189684047851,
    0.864864423359769072789712788640926,
    0.741531185599394439863864773280788,
    0.586087235467691130294144845693013,
    0.405845151377397166906606412076961,
    0.207784955007898467600689403773245,
    0.0,
];
const WGK: [f64; 8] = [
    0.022935322010529224963732008058970,
    0.063092092629978553290700663189204,
    0.104790010322250183839876322541518,
    0.140653259715525918745189590510238,
    0.169004726639267902826583426598550,
    0.190350578064785409913256402421014,
    0.204432940075298892414161999234649,
    0.209482141084727828012999174891714,
];
/// Gauss weights for the nodes XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.129484966168869693270611432679082,
    0.279705391489276667901467771423780,
    0.381830050505118944950369775488975,
    0.417959183673469387755102040816327,
];

/// Result of a quadrature: the value and an estimate of its absolute error.
#[derive(Clone, Copy, Debug, Default)]
pub struct Estimate {
    pub value: f64,
    pub error: f64,
    pub evaluations: usize,
}

fn gk15<F: Fn(f64) -> f64>(f: &F, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = fc * WGK[7];
    let mut g = fc * WG[3];
    for j in 0..7 {
        let x = h * XGK[j];
        let s = f(c - x) + f(c + x);
        k += WGK[j] * s;
        if j % 2 == 1 {
            g += WG[j / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

struct Piece {
    a: f64,
    b: f64,
    value: f64,
    error: f64,
}
impl PartialEq for Piece {
    fn eq(&self, o: &Self) -> bool {
        self.error == o.error
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Piece {
    fn cmp(&self, o: &Self) -> Ordering {
        self.error.total_cmp(&o.error)
    }
}

/// Integrates `f` over the finite intervals between consecutive `breaks` (sorted), to
/// `|error| <= max(abs_tol, rel_tol * |value|)`, with at most `max_pieces` subintervals.
pub fn integrate<F: Fn(f64) -> f64>(f: F, breaks: &[f64], rel_tol: f64, abs_tol: f64, max_pieces: usize) -> Estimate {
    let mut heap = BinaryHeap::new();
    let mut value = 0.0;
    let mut error = 0.0;
    let mut evaluations = 0;
    for w in breaks.windows(2) {
        if w[1] > w[0] {
            let (v, e) = gk15(&f, w[0], w[1]);
            evaluations += 15;
            value += v;
            error += e;
            heap.push(Piece { a: w[0], b: w[1], value: v, error: e });
        }
    }
    while error > abs_tol.max(rel_tol * value.abs()) && heap.len() < max_pieces {
        let Some(p) = heap.pop() else { break };
        let m = 0.5 * (p.a + p.b);
        if m <= p.a || m >= p.b {
            heap.push(Piece { error: 0.0, ..p }); // cannot split further in f64
            error -= p.error;
            continue;
        }
        let (v1, e1) = gk15(&f, p.a, m);
        let (v2, e2) = gk15(&f, m, p.b);
        evaluations += 30;
        value += v1 + v2 - p.value;
        error += e1 + e2 - p.error;
        heap.push(Piece { a: p.a, b: m, value: v1, error: e1 });
        heap.push(Piece { a: m, b: p.b, value: v2, error: e2 });
    }
    // Re-sum to shed the rounding of the running updates.
    let (value, error) = heap.iter().fold((0.0, 0.0), |(v, e), p| (v + p.value, e + p.error));
    Estimate { value, error, evaluations }
}

/// Integrates `f` over `[c, ∞)` through `u = c + scale·t/(1-t)`, `t ∈ [0, 1)`.
pub fn integrate_to_infinity<F: Fn(f64) -> f64>(f: F, c: f64, scale: f64, rel_tol: f64, abs_tol: f64, max_pieces: usize) -> Estimate {
    let g = |t: f64| {
        if t >= 1.0 {
            return 0.0;
        }
        let one_minus = 1.0 - t;
        let u = c + scale * t / one_minus;
        let jac = scale / (one_minus * one_minus);
        let v = f(u) * jac;
        if v.is_finite() {
            v
        } else {
            0.0
        }
    };
    // A log-graded start so that features near c at any scale are found.
    let mut breaks = vec![0.0];
    for k in (1..=12).rev() {
        breaks.push(0.5f64.powi(2 * k));
    }
    breaks.extend([0.5, 1.0]);
    integrate(g, &breaks, rel_tol, abs_tol, max_pieces)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_exactly_and_exp_to_tolerance() {
        let e = integrate(|x| x.powi(5) - 3.0 * x * x, &[0.0, 2.0], 1e-14, 0.0, 100);
        assert!((e.value - (64.0 / 6.0 - 8.0)).abs() < 1e-13, "{e:?}");
        let e = integrate(|x| (-x).exp(), &[0.0, 50.0], 1e-12, 0.0, 1000);
        assert!((e.value - (1.0 - (-50f64).exp())).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn integrates_a_narrow_peak_and_an_infinite_tail() {
        let h = 1e-4;
        let e = integrate(|x| h / (h * h + x * x), &[0.0, 1.0], 1e-12, 0.0, 2000);
        assert!((e.value - (1.0 / h).atan()).abs() < 1e-10, "{e:?}");
        let e = integrate_to_infinity(|x| 1.0 / (1.0 + x * x), 0.0, 1.0, 1e-12, 0.0, 2000);
        assert!((e.value - std::f64::consts::FRAC_PI_2).abs() < 1e-11, "{e:?}");
    }
}
