//! Positive real roots of a real polynomial, without computing the complex ones.
//!
//! The margin computations need only the real positive roots of polynomials in
//! x = ω² (crossings, stationary points of |F(jω)|²), whose degree reaches
//! 2n − 1 for an n-th order loop. An eigenvalue solver finds all the complex
//! roots in O(n³) flops with a large constant; the field's crates offer no real
//! root isolation, so it is written here: Descartes' rule of signs in the
//! Bernstein basis with bisection (the Bernstein form of the Collins–Akritas /
//! Vincent method; Mourrain, Rouillier & Roy, J. Symb. Comp. 2005). On an
//! interval the number of sign variations V of the Bernstein coefficients
//! bounds the number of roots there and has its parity: V = 0 means no root,
//! V = 1 exactly one (then found by a safeguarded Newton iteration inside the
//! bracket); otherwise the interval is split by de Casteljau's algorithm. The
//! polynomials met here have few real roots, so the cost is a few O(d²)
//! subdivisions — far less than finding all d complex roots.
//!
//! Overflow is avoided by working on [0, 1] only: roots in (0, 1] are those of
//! p, roots in (1, ∞) are the reciprocals of the roots in (0, 1) of the
//! reversed polynomial x^d·p(1/x). Every evaluation stays within the sum of
//! the absolute coefficients. (Callers scale the variable so that the roots
//! cluster around 1.)
//!
//! Hints ([`Search`]): next to a lightly damped mode a polynomial has a pair of
//! complex roots close to the positive axis, and bisection needs about
//! log2(1/ζ) levels before the pair leaves an interval's Descartes disc. An
//! interval split at the pair's real part leaves it outside both halves' discs
//! at once, so callers that know where such modes are pass their locations; an
//! interval that must be split is split at the stationary point of p a hint
//! leads to (Newton on p′, which lands within about Im² of the real part),
//! else at its middle. Hints change the work, never the roots.
//!
//! All roots real ([`roots_if_all_real_positive`]): the Hermite–Biehler parts
//! of a stable polynomial have only real, positive, simple roots, which the
//! subdivision would isolate one by one. Laguerre's method finds them in
//! order and d sign changes of p certify the list, or the caller falls back to
//! the subdivision.
//!
//! Rounding: Bernstein coefficients within the rounding level of zero count as
//! either sign, so a root is never lost to rounding; intervals that stay
//! ambiguous down to a relative width of `MIN_WIDTH` hold a multiple root or
//! a tight cluster, reported once (at its point of smallest |p|) when |p| there
//! is within `tangent_rel_tol` of the evaluation's magnitude `Σ|aᵢ|xⁱ`. A root
//! of even multiplicity (a tangency) is therefore a candidate too; callers
//! verify each candidate on the function itself.

use crate::numerics::bracketed::{newton_bisect, NewtonBisect};
use smallvec::SmallVec;
use std::cell::RefCell;

/// Relative rounding level of an evaluation, per unit of degree.
const ROUNDING_PER_DEGREE: f64 = 4.0 * f64::EPSILON;

/// Width, relative to the interval's right end (roots near 0 are resolved as
/// finely as those near 1), below which an interval that still has an
/// ambiguous sign count is treated as one multiple root. Rounding
/// blurs a double root over about √ε ≈ 1e-8 relative, a triple one over 1e-5.
const MIN_WIDTH: f64 = 1e-6;

/// Candidate roots x > 0 of the polynomial with descending coefficients `c`,
/// ascending, with nearby duplicates removed. A multiple root (or a cluster
/// narrower than the rounding can separate) is reported once if |p| there is
/// at most `tangent_rel_tol·Σ|aᵢ|xⁱ`. Non-finite coefficients give an empty
/// list (callers validate input). `None` when the subdivision exceeds its
/// budget (pathological coefficients): the caller must then use another method.
pub fn positive_real_roots(c: &[f64], tangent_rel_tol: f64) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    positive_real_roots_into(c, tangent_rel_tol, &mut out).then_some(out)
}

/// As [`positive_real_roots`], appending the roots (ascending, deduplicated
/// among themselves) to `out` and leaving its earlier entries alone; `false`,
/// with `out` unchanged, when the subdivision exceeds its budget. With a
/// reused `out` the call allocates nothing once the per-thread buffers have
/// grown to the degree in use.
pub(crate) fn positive_real_roots_into(c: &[f64], tangent_rel_tol: f64, out: &mut Vec<f64>) -> bool {
    match root_bearing_core(c) {
        Some(core) => {
            with_workspace(|w| w.positive_roots(core, &Search { tangent_rel_tol, hints: &[] }, out))
        }
        None => true,
    }
}

/// Where to look and what is known, for [`positive_real_roots_with`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Search<'a> {
    /// As for [`positive_real_roots`].
    pub tangent_rel_tol: f64,
    /// Points x > 0 near which the polynomial may come close to zero without
    /// a root — beside a lightly damped mode, where a pair of complex roots
    /// sits close to the positive axis. Bisection needs about log2(1/ζ)
    /// levels to separate such a pair from the axis; an interval split at the
    /// pair's real part leaves it outside both halves' Descartes discs at
    /// once. Each hint is moved to the nearby stationary point of the
    /// polynomial (which is within about Im² of that real part) and the
    /// intervals containing one are split there. Hints affect only the cost,
    /// never the roots found. Ascending.
    pub hints: &'a [f64],
}

/// How the variable t ∈ (0, 1] of [`roots_in_unit_interval`] stands for x
/// (what the hints, given in x, are mapped through).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Variable {
    /// x = t.
    X,
    /// x = s·t.
    Scaled(f64),
    /// x = s/t (the polynomial is the reversed one, tᵈ·p(s/t)).
    Reciprocal(f64),
}

/// As [`positive_real_roots_into`], with hints ([`Search`]).
pub(crate) fn positive_real_roots_with(c: &[f64], search: &Search, out: &mut Vec<f64>) -> bool {
    match root_bearing_core(c) {
        Some(core) => with_workspace(|w| w.positive_roots(core, search, out)),
        None => true,
    }
}

/// Candidate roots of `c` (descending) in (0, 1], ascending, with the
/// conventions of [`positive_real_roots`]: for a search restricted to an
/// interval, which the caller maps onto (0, 1] by the change of variable
/// `var` (the hints are mapped through it). None when the subdivision
/// exceeds its budget.
pub(crate) fn roots_in_unit_interval(c: &[f64], search: &Search, var: Variable) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    if let Some(core) = root_bearing_core(c) {
        let ok = with_workspace(|w| {
            w.set_splits(search.hints, var);
            w.roots_in_unit_interval(core, search.tangent_rel_tol, &mut out)
        });
        if !ok {
            return None;
        }
        out.retain(|x| *x > 0.0 && *x <= 1.0);
        out.sort_by(|a, b| a.total_cmp(b));
        out.dedup_by(|a, b| (*a - *b).abs() <= 4.0 * f64::EPSILON * b.abs());
    }
    Some(out)
}

/// Every root of `c` (descending coefficients) when all of them are real,
/// positive and simple, ascending and certified; `None` when that is not the
/// case or not certain (the caller then isolates the roots).
///
/// The common case of the Hermite–Biehler parts of a stable polynomial (see
/// [`crate::numerics::hurwitz`]), where the subdivision would isolate every root in turn.
/// For a polynomial with only real roots, Laguerre's method started left of
/// all of them moves monotonically right and converges (cubically near it) to
/// the smallest one (Numerical Recipes, §9.5, on Laguerre's method), so
/// the roots come in increasing order, each deflated from the leading
/// coefficient (stable in that order). The candidates are then certified on
/// `c` itself: when the signs of c at 0, at the midpoints between consecutive
/// candidates and at ∞ change d = deg c times, each evaluation clear of its
/// rounding level, each of those d intervals holds exactly one simple root
/// and there is no other root, real or complex. Each root is then polished
/// inside its interval by the bracketed Newton iteration.
pub(crate) fn roots_if_all_real_positive(c: &[f64]) -> Option<Vec<f64>> {
    let first = c.iter().position(|&v| v != 0.0)?;
    let core = &c[first..];
    let d = core.len() - 1;
    if d == 0 || core[d] == 0.0 || core.iter().any(|v| !v.is_finite()) {
        return None;
    }
    // Candidates, smallest first, from the deflated polynomial `q` (its
    // first m + 1 entries).
    let mut q: SmallVec<[f64; 16]> = SmallVec::from_slice(core);
    let mut cand: SmallVec<[f64; 16]> = SmallVec::new();
    let mut x = 0.0;
    for m in (1..=d).rev() {
        x = laguerre_from_left(&q[..=m], x)?;
        if !(x > 0.0 && x.is_finite()) || cand.last().is_some_and(|&r| x <= r) {
            return None;
        }
        cand.push(x);
        for i in 1..m {
            q[i] += x * q[i - 1];
        }
    }
    // The certificate: d sign changes over 0 < s₁ < … < s_d < ∞, the
    // midpoints between consecutive candidates and twice the last one (the
    // last root is polished in a finite bracket); each root polished from
    // its candidate.
    let samples = cand.windows(2).map(|w| 0.5 * (w[0] + w[1])).chain([2.0 * cand[d - 1]]);
    roots_bracketed_by(core, samples, &cand)
}

/// Every positive root of `p` (descending, p(0) ≠ 0), ascending, when the
/// signs of p at 0, at the points `samples` (ascending, positive) and at ∞
/// change as many times as p's degree d: then each sign change brackets
/// exactly one simple root and there is no other, real or complex. `None`
/// otherwise, or when p is at its rounding level at a sample point.
///
/// Each root is polished inside its bracket by [`bracketed_root`], from
/// `starts[i]` for the i-th root when there is one, else from the secant
/// point of the bracket (for the last bracket, which reaches ∞, from an upper
/// bound of the roots, [`largest_root_bound`], down which Newton's method
/// descends monotonically). Shared by [`roots_if_all_real_positive`] (the
/// samples are the midpoints of its candidates and twice the last one) and
/// [`crate::numerics::hurwitz`] (the roots of I bracket those of R when the two
/// interlace).
pub(crate) fn roots_bracketed_by(
    p: &[f64],
    samples: impl IntoIterator<Item = f64>,
    starts: &[f64],
) -> Option<Vec<f64>> {
    let first = p.iter().position(|&v| v != 0.0)?;
    let p = &p[first..];
    let d = p.len() - 1;
    if d == 0 || p[d] == 0.0 {
        return None;
    }
    let noise = 2.0 * ROUNDING_PER_DEGREE * (d + 1) as f64;
    let mut roots = Vec::with_capacity(d);
    let (mut a, mut va) = (0.0, p[d]);
    for b in samples.into_iter().chain(std::iter::once(f64::INFINITY)) {
        let vb = if b.is_finite() {
            let (v, _, m) = eval_all(p, b);
            if v.abs() <= noise * m {
                return None;
            }
            v
        } else {
            p[0]
        };
        if (va < 0.0) != (vb < 0.0) {
            if roots.len() == d {
                return None;
            }
            let hi = if b.is_finite() { b } else { largest_root_bound(p) };
            let start = match starts.get(roots.len()) {
                Some(&s) => s,
                None if b.is_finite() => a + (b - a) * va / (va - vb),
                None => hi,
            };
            roots.push(bracketed_root(p, a, hi, va, vb, start));
        }
        (a, va) = (b, vb);
    }
    (roots.len() == d).then_some(roots)
}

/// An upper bound on the roots of `p` (descending, degree d ≥ 1), for when
/// all of them are known to be real: Samuelson's inequality, every one of d
/// real numbers lies within `√(d − 1)` standard deviations of their mean, with
/// the mean and variance from the first three coefficients (Vieta). Widened
/// by a relative 1e-9 against rounding, and replaced by Cauchy's bound
/// `1 + maxᵢ |pᵢ/p₀|` if p does not have the sign of p₀ there. Newton's
/// method started at it descends monotonically onto the largest root.
fn largest_root_bound(p: &[f64]) -> f64 {
    let d = p.len() - 1;
    let c1 = p[1] / p[0];
    let mean = -c1 / d as f64;
    let bound = if d == 1 {
        mean
    } else {
        let sum_sq = c1 * c1 - 2.0 * p[2] / p[0];
        let var = (sum_sq / d as f64 - mean * mean).max(0.0);
        mean + (var * (d - 1) as f64).sqrt()
    };
    let bound = bound + 1e-9 * bound.abs().max(mean.abs());
    let v = eval_all(p, bound).0;
    if bound > 0.0 && v != 0.0 && (v < 0.0) == (p[0] < 0.0) {
        bound
    } else {
        1.0 + p[1..].iter().fold(0.0_f64, |m, &c| m.max((c / p[0]).abs()))
    }
}

/// The smallest root, right of `x`, of `q` (descending, degree m ≥ 1), by
/// Laguerre's method from `x`, assuming q has only real roots, all right of
/// `x`; `None` when the iteration shows otherwise (a negative discriminant:
/// complex roots) or does not converge.
fn laguerre_from_left(q: &[f64], mut x: f64) -> Option<f64> {
    let m = (q.len() - 1) as f64;
    let noise = ROUNDING_PER_DEGREE * q.len() as f64;
    for _ in 0..60 {
        let (p, dp, d2p, mag) = two_derivatives(q, x);
        if p.abs() <= noise * mag {
            return Some(x);
        }
        let inv = 1.0 / p;
        let g = dp * inv;
        let h = g * g - d2p * inv;
        // m·H − G² ≥ 0 for real roots (Cauchy–Schwarz on the 1/(x − rᵢ)).
        let disc = (m - 1.0) * (m * h - g * g);
        if disc < -1e-6 * g * g * m * m {
            return None;
        }
        let sq = disc.max(0.0).sqrt();
        let step = m / if g < 0.0 { g - sq } else { g + sq };
        if !step.is_finite() {
            return None;
        }
        x -= step;
        // Cubic convergence: after a step this small the error is far below
        // rounding (the caller polishes the roots on the original anyway).
        if step.abs() <= 1e-7 * x.abs() {
            return Some(x);
        }
    }
    None
}

/// `c` without its leading zeros and its trailing zeros (roots at 0), or None
/// when no positive root is possible: zero, constant or non-finite.
fn root_bearing_core(c: &[f64]) -> Option<&[f64]> {
    let first = c.iter().position(|&v| v != 0.0)?;
    let trailing = c.iter().rev().take_while(|&&v| v == 0.0).count();
    let core = &c[first..c.len() - trailing];
    (core.len() >= 2 && core.iter().all(|v| v.is_finite())).then_some(core)
}

/// Run `f` on this thread's workspace.
fn with_workspace<T>(f: impl FnOnce(&mut Workspace) -> T) -> T {
    WORKSPACE.with(|w| match w.try_borrow_mut() {
        Ok(mut w) => f(&mut w),
        // Not reachable (the subdivision calls nothing that re-enters), but a
        // fresh workspace is always correct.
        Err(_) => f(&mut Workspace::default()),
    })
}

thread_local! {
    /// Per-thread buffers, kept between calls: a margin evaluation finds the
    /// positive roots of about ten polynomials of similar degree.
    static WORKSPACE: RefCell<Workspace> = RefCell::new(Workspace::default());
}

/// p(x), p'(x) and the magnitude Σ|aᵢ|xⁱ (descending coefficients), x ≥ 0.
#[inline]
pub(crate) fn eval_all(c: &[f64], x: f64) -> (f64, f64, f64) {
    let mut p = 0.0;
    let mut dp = 0.0;
    let mut m = 0.0;
    for &a in c {
        dp = dp * x + p;
        p = p * x + a;
        m = m * x + a.abs();
    }
    (p, dp, m)
}

/// Buffers reused across the subdivision and, per thread, across calls.
#[derive(Default)]
struct Workspace {
    /// Stack of pending intervals: (lo, hi, offset of its coefficients).
    stack: Vec<(f64, f64, usize)>,
    /// Per pending interval, d + 1 pairs: a Bernstein coefficient of p and the
    /// same coefficient of the polynomial with absolute power coefficients
    /// (the magnitude the first one's rounding error is relative to).
    coeffs: Vec<[f64; 2]>,
    /// The reversed polynomial x^d·p(1/x).
    rev: Vec<f64>,
    /// The roots found, before they are filtered, sorted and deduplicated.
    roots: Vec<f64>,
    /// Hints of the part searched, each with whether it has been moved to
    /// its stationary point yet.
    splits: Vec<(f64, bool)>,
}

/// Sign variations of Bernstein coefficients, counting those within their
/// rounding level (`noise_per_mag`·magnitude) of zero as either sign:
/// returns (variations, ambiguous). The count stops at 2: an interval with
/// two or more is split (or reported as a cluster) whatever the rest says.
fn sign_variations(b: &[[f64; 2]], noise_per_mag: f64) -> (usize, bool) {
    let mut var = 0;
    let mut ambiguous = false;
    let mut last = 0.0;
    for &[v, mi] in b {
        if v.abs() <= noise_per_mag * mi {
            ambiguous = true;
            continue;
        }
        if last != 0.0 && (v < 0.0) != (last < 0.0) {
            var += 1;
            if var == 2 {
                break;
            }
        }
        last = v;
    }
    (var, ambiguous)
}

/// Intervals examined per unit of degree before the subdivision is abandoned
/// (the caller then falls back to the eigenvalue solver).
const NODE_BUDGET_PER_DEGREE: usize = 400;

/// Report a finished cluster's best point if |p| there is within `tol`, moved
/// to the nearby stationary point of p (Newton on p', kept while |p| does not
/// grow): a double root is a simple root of p'.
fn finish(c: &[f64], cluster: Option<(f64, f64, f64)>, tol: f64, out: &mut Vec<f64>) {
    if let Some((mut x, _, v)) = cluster {
        if v <= tol {
            let mut fx = eval_all(c, x).0.abs();
            for _ in 0..8 {
                let (_, dp, d2p, _) = two_derivatives(c, x);
                if d2p == 0.0 || dp == 0.0 {
                    break;
                }
                let cand = x - dp / d2p;
                let fc = eval_all(c, cand).0.abs();
                if !(cand > 0.0 && fc <= fx && (cand - x).abs() <= MIN_WIDTH * x) {
                    break;
                }
                let done = (cand - x).abs() <= 4.0 * f64::EPSILON * x;
                x = cand;
                fx = fc;
                if done {
                    break;
                }
            }
            out.push(x);
        }
    }
}

/// p(x), p'(x), p''(x) and the magnitude Σ|aᵢ|xⁱ (descending coefficients);
/// inlined, so callers pay only for the parts they use.
#[inline]
fn two_derivatives(c: &[f64], x: f64) -> (f64, f64, f64, f64) {
    let (mut p, mut dp, mut d2p, mut mag) = (0.0, 0.0, 0.0, 0.0);
    for &a in c {
        d2p = d2p * x + 2.0 * dp;
        dp = dp * x + p;
        p = p * x + a;
        mag = mag * x + a.abs();
    }
    (p, dp, d2p, mag)
}

impl Workspace {
    /// Append the positive roots of `core` (descending, first and last
    /// coefficients non-zero, degree ≥ 1, finite) to `out`, ascending and
    /// deduplicated: those in (0, 1] from `core`, those in (1, ∞) as
    /// reciprocals of the roots in (0, 1) of the reversed polynomial.
    fn positive_roots(&mut self, core: &[f64], search: &Search, out: &mut Vec<f64>) -> bool {
        let tol = search.tangent_rel_tol;
        let mut roots = std::mem::take(&mut self.roots);
        let mut rev = std::mem::take(&mut self.rev);
        roots.clear();
        rev.clear();
        rev.extend(core.iter().rev());
        // x ∈ (0, 1] on `core`, y = 1/x ∈ (0, 1) on `rev`, with the hints in each.
        self.set_splits(search.hints, Variable::X);
        let mut n_low = 0;
        let ok = self.roots_in_unit_interval(core, tol, &mut roots) && {
            n_low = roots.len();
            self.set_splits(search.hints, Variable::Reciprocal(1.0));
            self.roots_in_unit_interval(&rev, tol, &mut roots)
        };
        if ok {
            for y in &mut roots[n_low..] {
                *y = if *y < 1.0 { 1.0 / *y } else { f64::NAN };
            }
            roots.retain(|x| x.is_finite() && *x > 0.0);
            roots.sort_by(|a, b| a.total_cmp(b));
            roots.dedup_by(|a, b| (*a - *b).abs() <= 4.0 * f64::EPSILON * b.abs());
            out.extend_from_slice(&roots);
        }
        self.roots = roots;
        self.rev = rev;
        self.splits.clear();
        ok
    }

    /// Take the hints (ascending, in x) that fall in (0, 1) in the variable
    /// `var`, ascending in it, near-duplicates within 1% dropped (they lead
    /// to the same stationary point), to be refined lazily.
    fn set_splits(&mut self, hints: &[f64], var: Variable) {
        self.splits.clear();
        let mut push = |t: f64| {
            if t > 0.0 && t < 1.0 && self.splits.last().is_none_or(|&(p, _)| t - p > 0.01 * t) {
                self.splits.push((t, false));
            }
        };
        match var {
            Variable::X => hints.iter().for_each(|&x| push(x)),
            Variable::Scaled(s) => hints.iter().for_each(|&x| push(x / s)),
            Variable::Reciprocal(s) => hints.iter().rev().for_each(|&x| push(s / x)),
        }
    }

    /// Where to split the interval (lo, hi) of a search of `c`: at the hint
    /// nearest the middle among those inside, away from the ends, once it has
    /// been moved to the stationary point of `c` it leads to (Newton's method
    /// on c′; a hint that does not converge within a tenth of its value is
    /// dropped). None: split at the middle.
    fn hinted_split(&mut self, c: &[f64], lo: f64, hi: f64) -> Option<f64> {
        let (a, b) = (lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo));
        let m = 0.5 * (lo + hi);
        loop {
            let (i, &(t0, refined)) = self
                .splits
                .iter()
                .enumerate()
                .filter(|(_, &(t, _))| t > a && t < b)
                .min_by(|x, y| (x.1 .0 - m).abs().total_cmp(&(y.1 .0 - m).abs()))?;
            if refined {
                return Some(t0);
            }
            let mut t = t0;
            let mut converged = false;
            for _ in 0..6 {
                let (_, dp, d2p, _) = two_derivatives(c, t);
                let step = dp / d2p;
                if !step.is_finite() || (t - step - t0).abs() > 0.1 * t0 {
                    break;
                }
                t -= step;
                if step.abs() <= 1e-8 * t {
                    converged = true;
                    break;
                }
            }
            if converged {
                self.splits[i] = (t, true);
            } else {
                self.splits.remove(i);
            }
        }
    }

    /// Push the roots in (0, 1] of `c` (descending, c[0] ≠ 0, c[last] ≠ 0,
    /// degree ≥ 1) onto `out`, splitting at the hints in `self.splits` where
    /// an interval holds one; false if the node budget ran out.
    fn roots_in_unit_interval(&mut self, c: &[f64], tangent_rel_tol: f64, out: &mut Vec<f64>) -> bool {
        let d = c.len() - 1;
        let w = d + 1;
        // Bernstein coefficients on [0, 1]: with ascending aⱼ scaled by 1/C(d, j),
        // bᵢ = Σⱼ C(i, j)·aⱼ/C(d, j) — the lower Pascal matrix, applied as d
        // passes of running sums — and the same for |aⱼ|.
        self.coeffs.clear();
        let mut binom = 1.0; // C(d, j)
        for j in 0..=d {
            let a = c[d - j];
            self.coeffs.push([a / binom, a.abs() / binom]);
            binom = binom * (d - j) as f64 / (j + 1) as f64;
        }
        for k in 0..d {
            for i in (k + 1..=d).rev() {
                let prev = self.coeffs[i - 1];
                let cur = &mut self.coeffs[i];
                cur[0] += prev[0];
                cur[1] += prev[1];
            }
        }
        let noise_per_mag = ROUNDING_PER_DEGREE * (d as f64 + 2.0);
        let tol = tangent_rel_tol.max(ROUNDING_PER_DEGREE * d as f64);
        self.stack.clear();
        self.stack.push((0.0, 1.0, 0));
        let mut budget = NODE_BUDGET_PER_DEGREE * w;
        // The last cluster interval: (best point, right end, relative |p| there).
        let mut cluster: Option<(f64, f64, f64)> = None;
        // Intervals are processed left to right (the right half is pushed first).
        while let Some((lo, hi, off)) = self.stack.pop() {
            if budget == 0 {
                return false;
            }
            budget -= 1;
            let node = &self.coeffs[off..off + w];
            let (var, ambiguous) = sign_variations(node, noise_per_mag);
            let (b0, bd) = (node[0][0], node[d][0]);
            let leaf = if var == 0 && !ambiguous {
                true
            } else if var == 1 && !ambiguous {
                // Start where the control polygon crosses zero: it converges
                // to the curve quadratically as intervals shrink.
                let i = (0..d).find(|&i| (node[i][0] < 0.0) != (node[i + 1][0] < 0.0)).unwrap_or(0);
                let (bi, bj) = (node[i][0], node[i + 1][0]);
                let t = (i as f64 + bi / (bi - bj)) / d as f64;
                out.push(bracketed_root(c, lo, hi, b0, bd, lo + t * (hi - lo)));
                true
            } else if hi - lo <= MIN_WIDTH * hi {
                // A multiple root or a cluster the rounding cannot separate (or
                // only rounding noise near zero): one candidate where |p| is
                // smallest, merged with an adjacent cluster interval.
                let best = [lo, 0.5 * (lo + hi), hi]
                    .into_iter()
                    .map(|x| {
                        let (p, _, m) = eval_all(c, x);
                        (x, p.abs() / m.max(f64::MIN_POSITIVE))
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                match cluster {
                    Some((x, end, v)) if end == lo => {
                        cluster = Some(if best.1 < v { (best.0, hi, best.1) } else { (x, hi, v) })
                    }
                    _ => {
                        finish(c, cluster, tol, out);
                        cluster = Some((best.0, hi, best.1));
                    }
                }
                true
            } else {
                false
            };
            if leaf {
                if self.stack.is_empty() {
                    finish(c, cluster.take(), tol, out);
                }
                if off + w == self.coeffs.len() {
                    self.coeffs.truncate(off);
                }
                continue;
            }
            // Split at a hint (its stationary point) inside, else at the middle.
            let width = hi - lo;
            let t = self.hinted_split(c, lo, hi).map_or(0.5, |x| (x - lo) / width);
            // de Casteljau at t, in place: after level ℓ, entry d − ℓ is final
            // and is the right part's coefficient d − ℓ, while entry 0 is the
            // left part's coefficient ℓ (copied into a new node appended after
            // the others).
            let off_left = self.coeffs.len();
            self.coeffs.resize(off_left + w, [0.0; 2]);
            let (nodes, left) = self.coeffs.split_at_mut(off_left);
            split_node(&mut nodes[off..off + w], left, t);
            let mid = if t == 0.5 { 0.5 * (lo + hi) } else { lo + t * width };
            self.stack.push((mid, hi, off));
            self.stack.push((lo, mid, off_left));
        }
        true
    }
}

/// de Casteljau's algorithm at t ∈ (0, 1) on the (value, magnitude) pairs of
/// `node`: `node` becomes the right part's coefficients, `left` (same length)
/// the left part's. In place: after level ℓ, entry d − ℓ is final (the right
/// part's coefficient d − ℓ) and entry 0 is the left part's coefficient ℓ.
/// The midpoint uses the exact halving (x + y)/2.
fn split_node(node: &mut [[f64; 2]], left: &mut [[f64; 2]], t: f64) {
    let w = node.len();
    if left.len() != w || w == 0 {
        return;
    }
    left[0] = node[0];
    if t == 0.5 {
        for level in 1..w {
            let active = &mut node[..=w - level];
            for i in 0..w - level {
                let (x, y) = (active[i], active[i + 1]);
                active[i] = [0.5 * (x[0] + y[0]), 0.5 * (x[1] + y[1])];
            }
            left[level] = active[0];
        }
    } else {
        let u = 1.0 - t;
        for level in 1..w {
            let active = &mut node[..=w - level];
            for i in 0..w - level {
                let (x, y) = (active[i], active[i + 1]);
                active[i] = [u * x[0] + t * y[0], u * x[1] + t * y[1]];
            }
            left[level] = active[0];
        }
    }
}

/// The root of `q` in (a, b), where q has exactly one simple root and
/// q(a) = fa, q(b) = fb have opposite signs, from `start`: safeguarded Newton
/// with `rtsafe`'s slow-step guard ([`newton_bisect`]), until |q| is at its
/// rounding level or the bracket is a few ulps wide.
fn bracketed_root(q: &[f64], a: f64, b: f64, fa: f64, fb: f64, start: f64) -> f64 {
    let noise = ROUNDING_PER_DEGREE * q.len() as f64;
    let settings = NewtonBisect {
        start: Some(start),
        bisect_slow_steps: true,
        rel_width: 4.0 * f64::EPSILON,
        abs_tol: 0.0,
    };
    newton_bisect(
        |x| {
            let (f, df, m) = eval_all(q, x);
            (f, df, f.abs() <= noise * m)
        },
        (a, fa),
        (b, fb),
        &settings,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{mul, uniform};

    fn positive_real_roots_t(c: &[f64], tol: f64) -> Vec<f64> {
        positive_real_roots(c, tol).expect("within budget")
    }

    fn close(a: &[f64], e: &[f64], tol: f64) {
        assert_eq!(a.len(), e.len(), "{a:?} vs {e:?}");
        for (x, y) in a.iter().zip(e) {
            assert!((x - y).abs() <= tol * y.abs(), "{a:?} vs {e:?}");
        }
    }

    #[test]
    fn roots_bracketed_by_sign_changes() {
        // (x − 1)(x − 2)(x − 3) = x³ − 6x² + 11x − 6, bracketed by 1.5 and 2.5 (and ∞).
        let p = [1.0, -6.0, 11.0, -6.0];
        let r = roots_bracketed_by(&p, [1.5, 2.5], &[]).unwrap();
        assert_eq!(r.len(), 3);
        for (x, e) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - e).abs() <= 1e-15 * e, "{r:?}");
        }
        // Extra sample points do not matter; too few cannot account for every root.
        assert_eq!(roots_bracketed_by(&p, [0.5, 1.5, 2.5, 2.7, 9.0], &[]).unwrap().len(), 3);
        assert!(roots_bracketed_by(&p, [1.5], &[]).is_none());
        // x² + 1 has no real root, (x − 1)² a double one: neither is certified.
        assert!(roots_bracketed_by(&[1.0, 0.0, 1.0], [1.0], &[]).is_none());
        assert!(roots_bracketed_by(&[1.0, -2.0, 1.0], [0.5, 2.0], &[]).is_none());
        // −(x − 1e-3)(x − 1e3): a negative leading coefficient and roots six decades apart.
        let r = roots_bracketed_by(&[-1.0, 1000.001, -1.0], [1.0], &[]).unwrap();
        assert!((r[0] - 1e-3).abs() < 1e-17 && (r[1] - 1e3).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn simple_roots_either_side_of_one() {
        // (x − 0.25)(x − 3)(x + 2) = x³ − 1.25x² − 5.75x + 1.5: positive roots 0.25 and 3.
        close(&positive_real_roots_t(&[1.0, -1.25, -5.75, 1.5], 1e-10), &[0.25, 3.0], 1e-14);
        // (x − 1)(x − 1e-4)(x − 1e4)(x² + 1): roots spread over eight decades.
        let c = [1.0, -10001.0001, 10002.0001, -10002.0001, 10001.0001, -1.0];
        close(&positive_real_roots_t(&c, 1e-10), &[1e-4, 1.0, 1e4], 1e-12);
    }

    #[test]
    fn roots_spanning_twenty_decades() {
        // (x − 1e-10)(x − 1)(x − 1e10): the sampled loops at tiny Ts have roots this far apart
        // (a width limit absolute on [0, 1] once merged the one at 1e-10 into a "cluster").
        let (a, b) = (1e-10, 1e10);
        let c = [1.0, -(a + 1.0 + b), a + a * b + b, -a * b];
        close(&positive_real_roots_t(&c, 1e-10), &[a, 1.0, b], 1e-9);
    }

    #[test]
    fn no_positive_roots() {
        // x² + 1, (x + 1)(x + 2), x⁴ + 3x² + 2 (roots ±j, ±j√2).
        assert!(positive_real_roots_t(&[1.0, 0.0, 1.0], 1e-10).is_empty());
        assert!(positive_real_roots_t(&[1.0, 3.0, 2.0], 1e-10).is_empty());
        assert!(positive_real_roots_t(&[1.0, 0.0, 3.0, 0.0, 2.0], 1e-10).is_empty());
        // Zero polynomial, constants, roots only at 0.
        assert!(positive_real_roots_t(&[0.0, 0.0], 1e-10).is_empty());
        assert!(positive_real_roots_t(&[3.0], 1e-10).is_empty());
        assert!(positive_real_roots_t(&[1.0, 0.0, 0.0], 1e-10).is_empty());
    }

    #[test]
    fn double_root_is_reported_once() {
        // (x − 2)²(x − 0.5) = x³ − 4.5x² + 6x − 2 and a tangency (x − 0.7)²(x² + 1).
        let r = positive_real_roots_t(&[1.0, -4.5, 6.0, -2.0], 1e-10);
        close(&r, &[0.5, 2.0], 1e-8);
        let r = positive_real_roots_t(&[1.0, -1.4, 1.49, -1.4, 0.49], 1e-10);
        close(&r, &[0.7], 1e-8);
        // A near-tangency that does not touch zero within the tolerance is not reported:
        // (x − 0.7)² + 1e-6.
        assert!(positive_real_roots_t(&[1.0, -1.4, 0.49 + 1e-6], 1e-10).is_empty());
    }

    #[test]
    fn wilkinson_like_cluster() {
        // ∏ (x − k/10), k = 1..8: eight simple roots in (0, 1).
        let mut c = vec![1.0];
        for k in 1..=8 {
            let r = k as f64 / 10.0;
            let mut d = vec![0.0; c.len() + 1];
            for (i, &a) in c.iter().enumerate() {
                d[i] += a;
                d[i + 1] -= a * r;
            }
            c = d;
        }
        let e: Vec<f64> = (1..=8).map(|k| k as f64 / 10.0).collect();
        close(&positive_real_roots_t(&c, 1e-10), &e, 1e-9);
    }

    /// Polynomials built from known roots (so the reference is exact by
    /// construction): random positive and negative real roots and complex
    /// pairs, magnitudes 1e-2…1e2, degree up to 16, positive roots at least 2 %
    /// apart. Every positive root is found, to 1e-9 relative, and nothing else.
    #[test]
    fn random_polynomials_from_known_roots() {
        let mut rnd = uniform(0x2545_F491_4F6C_DD1D);
        for trial in 0..2000 {
            let mut roots_re: Vec<f64> = Vec::new(); // positive ones, the expected answer
            let mut c = vec![1.0];
            let deg_target = 1 + (rnd() * 16.0) as usize;
            while c.len() - 1 < deg_target {
                let mag = 10f64.powf(-2.0 + 4.0 * rnd());
                match (rnd() * 3.0) as usize {
                    0 => {
                        if roots_re.iter().all(|&r| (r - mag).abs() > 0.02 * r.max(mag)) {
                            roots_re.push(mag);
                            c = mul(&c, &[1.0, -mag]);
                        }
                    }
                    1 => c = mul(&c, &[1.0, mag]),
                    _ => {
                        // Complex pair at angle 10°…170° (not near the positive axis).
                        let th = (10.0 + 160.0 * rnd()).to_radians();
                        c = mul(&c, &[1.0, -2.0 * mag * th.cos(), mag * mag]);
                    }
                }
            }
            roots_re.sort_by(|a, b| a.total_cmp(b));
            let got = positive_real_roots(&c, 1e-10).expect("within budget");
            assert_eq!(got.len(), roots_re.len(), "trial {trial}: {c:?}: {got:?} vs {roots_re:?}");
            for (g, e) in got.iter().zip(&roots_re) {
                assert!((g - e).abs() <= 1e-9 * e, "trial {trial}: {got:?} vs {roots_re:?}");
            }
        }
    }

    /// The direct path: polynomials built from known roots. When every root
    /// is positive, real and simple (≥ 2 % apart) it must return them all (to
    /// 1e-14 relative for the hand-made one; to 1e-9 for the random ones, as
    /// for the subdivision: clustered roots are conditioned only that well by
    /// the rounded coefficients); with a negative root, a complex pair or a
    /// double root it must refuse (`None`), never return a partial or wrong list.
    #[test]
    fn all_real_positive_roots_directly_or_refused() {
        // (x − 0.5)(x − 2)(x − 3)(x − 40), and the same times −7 (sign of the lead).
        let four = [0.5, 2.0, 3.0, 40.0].iter().fold(vec![1.0], |c, &r| mul(&c, &[1.0, -r]));
        close(&roots_if_all_real_positive(&four).expect("all real"), &[0.5, 2.0, 3.0, 40.0], 1e-14);
        let neg: Vec<f64> = four.iter().map(|v| -7.0 * v).collect();
        close(&roots_if_all_real_positive(&neg).expect("all real"), &[0.5, 2.0, 3.0, 40.0], 1e-14);
        // Leading zeros are ignored; a single root; a constant has none to certify.
        close(&roots_if_all_real_positive(&[0.0, 2.0, -3.0]).expect("linear"), &[1.5], 1e-15);
        assert_eq!(roots_if_all_real_positive(&[3.0]), None);
        // Refused: a negative root, a complex pair, a double root, a root at 0.
        assert_eq!(roots_if_all_real_positive(&mul(&four, &[1.0, 1.0])), None);
        assert_eq!(roots_if_all_real_positive(&mul(&four, &[1.0, -2.0, 2.0])), None);
        assert_eq!(roots_if_all_real_positive(&mul(&four, &[1.0, -3.0])), None);
        assert_eq!(roots_if_all_real_positive(&mul(&four, &[1.0, 0.0])), None);

        let mut rnd = uniform(0x9E37_79B9_7F4A_7C15);
        let (mut direct, mut refused) = (0, 0);
        for trial in 0..3000 {
            let deg = 1 + (rnd() * 8.0) as usize;
            let mut roots: Vec<f64> = Vec::new();
            let mut c = vec![1.0];
            let mut all_real_positive = true;
            while c.len() - 1 < deg {
                let mag = 10f64.powf(-2.0 + 4.0 * rnd());
                match (rnd() * 10.0) as usize {
                    0 => {
                        all_real_positive = false;
                        c = mul(&c, &[1.0, mag]);
                    }
                    1 if c.len() < deg => {
                        // A lightly damped pair: complex, close to the positive axis.
                        all_real_positive = false;
                        let z = 1e-3 + 0.1 * rnd();
                        c = mul(&c, &[1.0, -2.0 * mag * (1.0 - z * z).sqrt(), mag * mag]);
                    }
                    _ => {
                        if roots.iter().all(|&r| (r - mag).abs() > 0.02 * r.max(mag)) {
                            roots.push(mag);
                            c = mul(&c, &[1.0, -mag]);
                        }
                    }
                }
            }
            roots.sort_by(|a, b| a.total_cmp(b));
            match roots_if_all_real_positive(&c) {
                Some(got) => {
                    assert!(all_real_positive, "trial {trial}: {c:?} has other roots, got {got:?}");
                    assert_eq!(got.len(), roots.len(), "trial {trial}: {got:?} vs {roots:?}");
                    for (g, e) in got.iter().zip(&roots) {
                        assert!((g - e).abs() <= 1e-9 * e, "trial {trial}: {got:?} vs {roots:?}");
                    }
                    direct += 1;
                }
                None => {
                    // Refusing is always allowed; it must be rare when it need not.
                    refused += usize::from(all_real_positive);
                }
            }
        }
        assert!(direct > 1000 && refused <= direct / 50, "direct {direct}, needlessly refused {refused}");
    }

    #[test]
    fn into_appends_and_matches() {
        // (x − 0.25)(x − 3)(x + 2): positive roots 0.25 and 3, after what `out` holds.
        let c = [1.0, -1.25, -5.75, 1.5];
        let mut out = vec![7.0];
        assert!(positive_real_roots_into(&c, 1e-10, &mut out));
        assert_eq!(out[0], 7.0);
        assert_eq!(out[1..], positive_real_roots_t(&c, 1e-10)[..]);
        // No roots: nothing appended; the workspace is reused across calls and degrees.
        assert!(positive_real_roots_into(&[1.0, 0.0, 1.0], 1e-10, &mut out));
        assert_eq!(out.len(), 3);
        let big: Vec<f64> = (0..30).map(|i| if i % 3 == 0 { -1.0 } else { 1.0 }).collect();
        let first = positive_real_roots(&big, 1e-10);
        assert_eq!(positive_real_roots(&big, 1e-10), first);
        assert_eq!(out[1..], positive_real_roots_t(&c, 1e-10)[..]);
    }
}
