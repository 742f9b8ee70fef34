//! Polynomial evaluation and safeguarded Newton's method (kept inside a
//! bracket, Press et al., "Numerical Recipes", §9.4 `rtsafe`), for the roots
//! that locate the events of a response between samples.

use crate::numerics::bracketed::{newton_bisect, NewtonBisect};

/// Polynomial `Σ c_j τ^j` (ascending coefficients) by Horner.
pub(super) fn horner(c: &[f64], tau: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &v| acc * tau + v)
}

/// Value and derivative of `Σ c_j τ^j`.
pub(super) fn horner_with_derivative(c: &[f64], tau: f64) -> (f64, f64) {
    let mut p = 0.0;
    let mut dp = 0.0;
    for &v in c.iter().rev() {
        dp = dp * tau + p;
        p = p * tau + v;
    }
    (p, dp)
}

/// Root of the polynomial `c` (ascending coefficients) in `[a, b]` (a sign
/// change is expected), by [`safeguarded_newton_by`].
pub(super) fn safeguarded_newton(c: &[f64], a: f64, b: f64, tol: f64) -> f64 {
    safeguarded_newton_by(
        |x| {
            let (p, dp) = horner_with_derivative(c, x);
            (p, dp, 0.0)
        },
        a,
        b,
        tol,
    )
}

/// Root in `[a, b]` of f, given `x ↦ (f(x), f'(x), e(x))` with `e` a bound
/// of the rounding error of f: [`newton_bisect`] from the midpoint, until the
/// step or the bracket is below `tol` (seconds), or `f = 0` or `|f| < e`.
pub(super) fn safeguarded_newton_by(f: impl Fn(f64) -> (f64, f64, f64), a: f64, b: f64, tol: f64) -> f64 {
    let (fa, fb) = (f(a).0, f(b).0);
    let settings = NewtonBisect { start: None, bisect_slow_steps: false, rel_width: 0.0, abs_tol: tol };
    let with_zero_test = |x: f64| {
        let (fx, dfx, e) = f(x);
        (fx, dfx, fx == 0.0 || fx.abs() < e)
    };
    newton_bisect(with_zero_test, (a, fa), (b, fb), &settings)
}
