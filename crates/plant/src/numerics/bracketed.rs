//! The root of a function on a bracket by safeguarded Newton: Newton steps
//! kept inside the shrinking bracket, bisection whenever a step would leave
//! it (Numerical Recipes' `rtsafe`). Used for the positive real roots of
//! polynomials and for the event times of step responses.

/// Where [`newton_bisect`] starts and when it stops.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonBisect {
    /// First iterate; the bracket's midpoint when None or outside `(a, b]`.
    pub start: Option<f64>,
    /// Also bisect when a Newton step would not halve the previous step
    /// (`rtsafe`'s guard against slow convergence far from the root).
    pub bisect_slow_steps: bool,
    /// Stop before stepping once the bracket is at most this width relative
    /// to the iterate (0: no such test).
    pub rel_width: f64,
    /// Stop after a step no longer than this, or once the bracket is at most
    /// this wide, in the units of x (0: only after a step of exactly zero).
    pub abs_tol: f64,
}

/// A root in the bracket `[a, b]` of f, given `x ↦ (f(x), f'(x), zero)`
/// with `zero` true when f(x) cannot be told from 0 (its value is within its
/// rounding error, by the caller's bound), and the signs of f at the ends,
/// `fa` and `fb` (values at a and b, or any values of those signs).
///
/// Each iteration evaluates f at the iterate and returns it when `zero`,
/// shrinks the bracket to the side where f changes sign, and steps by Newton
/// when the step lands strictly inside the bracket (see [`NewtonBisect`]),
/// by bisection otherwise. A zero end value returns that end; when `fa` and
/// `fb` have the same sign (rounding left no sign change), the end with the
/// smaller magnitude is returned.
pub(crate) fn newton_bisect(
    mut f: impl FnMut(f64) -> (f64, f64, bool),
    (a, fa): (f64, f64),
    (b, fb): (f64, f64),
    s: &NewtonBisect,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    if fa.signum() == fb.signum() {
        return if fa.abs() <= fb.abs() { a } else { b };
    }
    let (mut lo, mut hi) = if fa < 0.0 { (a, b) } else { (b, a) }; // f(lo) < 0 < f(hi)
    let mut x = match s.start {
        Some(x0) if x0 > a.min(b) && x0 <= a.max(b) => x0,
        _ => 0.5 * (a + b),
    };
    let mut dx_old = (b - a).abs();
    for _ in 0..200 {
        let (fx, dfx, zero) = f(x);
        if zero {
            return x;
        }
        if fx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let width = (hi - lo).abs();
        if width <= s.rel_width * x.abs() {
            return x;
        }
        let cand = x - fx / dfx;
        let inside = dfx != 0.0 && cand > lo.min(hi) && cand < lo.max(hi);
        let fast = !s.bisect_slow_steps || (2.0 * fx).abs() <= (dx_old * dfx).abs();
        let next = if inside && fast { cand } else { 0.5 * (lo + hi) };
        let step = (next - x).abs();
        x = next;
        dx_old = step;
        if step <= s.abs_tol || width <= s.abs_tol {
            return x;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    const POLISH: NewtonBisect =
        NewtonBisect { start: None, bisect_slow_steps: true, rel_width: 4.0 * f64::EPSILON, abs_tol: 0.0 };

    #[test]
    fn square_root_of_two_to_rounding() {
        // x² − 2 on [1, 2]: the root is √2 (to the last bit or one ulp off).
        let f = |x: f64| (x * x - 2.0, 2.0 * x, x * x == 2.0);
        let r = newton_bisect(f, (1.0, -1.0), (2.0, 2.0), &POLISH);
        assert!((r - 2f64.sqrt()).abs() <= 2.0 * f64::EPSILON, "{r}");
        let loose =
            NewtonBisect { abs_tol: 1e-6, rel_width: 0.0, bisect_slow_steps: false, start: Some(1.9) };
        let r = newton_bisect(f, (1.0, -1.0), (2.0, 2.0), &loose);
        assert!((r - 2f64.sqrt()).abs() <= 1e-6, "{r}");
    }

    #[test]
    fn bisects_where_newton_leaves_the_bracket() {
        // atan(x − 3) on [0, 10]: Newton from far out overshoots (the
        // derivative 1/(1 + (x − 3)²) is tiny there); the root is 3.
        let f = |x: f64| ((x - 3.0).atan(), 1.0 / (1.0 + (x - 3.0) * (x - 3.0)), x == 3.0);
        let s = NewtonBisect { start: Some(9.5), ..POLISH };
        let r = newton_bisect(f, (0.0, -1.0), (10.0, 1.0), &s);
        assert!((r - 3.0).abs() <= 4.0 * f64::EPSILON * 3.0, "{r}");
    }

    #[test]
    fn ends_without_a_sign_change() {
        let f = |x: f64| (x * x + 1.0, 2.0 * x, false);
        assert_eq!(newton_bisect(f, (0.0, 1.0), (1.0, 2.0), &POLISH), 0.0);
        assert_eq!(newton_bisect(f, (0.5, 0.0), (1.0, 2.0), &POLISH), 0.5);
    }
}
