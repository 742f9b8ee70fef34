//! The horizon and sampling of a response from its poles and mode
//! amplitudes: how long to look (the modal envelope down to a fraction of
//! the settling band, or periods and time constants of the axis and unstable
//! modes), how densely (samples per period of every significant oscillatory
//! mode), and the graded grid that samples a fast mode only while it matters.
//!
//! # Bounds
//! * **Horizon (stable).** For simple poles the step response is
//!   `y(t) = y_final + Σ ρᵢ e^{pᵢ t}` with `ρᵢ = N(pᵢ)/(pᵢ D'(pᵢ))`, so for all
//!   `t ≥ T`: `|y(t) − y_final| ≤ env(T) = Σ |ρᵢ| e^{Re pᵢ T}` (monotone in T).
//!   T is first chosen with `env(T) = settling band`: no band excursion
//!   exists after T, so the settling time is exact. Beyond T the response can
//!   exceed `|y_final|` by at most the band, so when the overshoot seen on
//!   `[0, T]` (for `y_final = 0`, the peak `max |y|` seen) is at least the
//!   band it is the supremum; otherwise T is extended
//!   to `env(T) = max(overshoot seen, 1 % of the band)` (the modal path samples
//!   on from T, the state-space path resamples), so peak and overshoot over
//!   `[0, T] ∪ {∞}` are those over all t ≥ 0 to 1 % of the band. (A lightly
//!   damped mode whose amplitude is below the band thus does not stretch
//!   the horizon to its own decay time.) When poles cluster (relative gap
//!   below 1e-3, e.g. repeated poles) the residues are ill-conditioned, a
//!   multiplicity-aware heuristic is used instead, and the result is checked a
//!   posteriori (the last 10 % of the samples must lie within the band;
//!   otherwise the horizon is doubled, up to three times). With simple poles
//!   only the last sample has to be in the band (true by construction: the
//!   check guards rounding); asking the same 10 % of them would reject most
//!   exact horizons, since the last exit typically lies within the last 10 %.
//! * **Horizon (marginal / unstable).** Marginal: the stable part's horizon and
//!   at least 10 periods of the slowest undamped mode. Unstable: 5 time
//!   constants of the fastest unstable mode. Integrator only: 10 s.
//! * **Sampling density.** A sum of m real exponentials has at most m − 1
//!   critical points (generalized Descartes rule), so only oscillatory modes
//!   limit the spacing: every complex mode whose amplitude `|ρᵢ|` exceeds 1 % of
//!   the settling band gets ≥ 16 samples per `2π/|pᵢ|`. The scan assumes at most
//!   one critical point of y per interval; a band excursion or level crossing
//!   between two in-band samples then implies a sign change of `ẏ` in that
//!   interval, which is screened with the tangent-line bound (exact under local
//!   concavity, used with a factor-2 guard) and, if not excluded, located
//!   exactly. Oscillatory modes below 1 % of the band cannot by themselves leave
//!   the band. When `ẏ(0⁺) = 0` (relative degree ≥ 2) the response starts like
//!   `c·t^r`, where the tangent bound does not hold: the first interval is
//!   examined whenever its end slope opposes the initial direction (the sign
//!   of the first non-zero Markov parameter, from the coefficients), its
//!   critical point bracketed by halving towards 0. The spacing is at most 1/400 of the horizon sampled (on the
//!   modal path: of the first horizon up to it, of the extended one beyond);
//!   `step_info` withholds the metrics of a response that would need more than
//!   400 000 intervals (`step_response` caps its automatic grid at 20 000).
//! * **Graded grid (modal path).** The same rule applied at each time: a mode
//!   is significant at t when `|ρᵢ| e^{Re pᵢ t}` exceeds 1 % of the band, and
//!   once below it stays below, so it cannot leave the band by itself
//!   afterwards either. The grid is uniform on each of at most n/2 + 1 pieces,
//!   cut where a mode becomes insignificant, with the spacing its fastest
//!   significant mode needs (a fast, well-damped mode costs samples only while
//!   it matters). The state-space path keeps one uniform grid (one Φ).

use super::classification::{at_origin, on_axis, Regime};
use super::*;

/// `|N(p)/(p·D'(p))|`: amplitude of the mode `e^{pt}` in the step response
/// (simple poles; non-finite for repeated ones, 0 for p = 0 by convention).
pub(super) fn step_amplitudes(g: &TransferFunction, poles: &[Complex64]) -> Vec<f64> {
    let dd = g.den().derivative();
    poles
        .iter()
        .map(|&p| if p.norm() == 0.0 { 0.0 } else { (g.num().eval(p) / (p * dd.eval(p))).norm() })
        .collect()
}

/// `|N(p)/D'(p)|`: amplitude of the mode `e^{pt}` in the impulse response.
pub(super) fn impulse_amplitudes(g: &TransferFunction, poles: &[Complex64]) -> Vec<f64> {
    let dd = g.den().derivative();
    poles.iter().map(|&p| (g.num().eval(p) / dd.eval(p)).norm()).collect()
}

/// Output scale for relative thresholds: `|y_final|`, or the total modal
/// amplitude when the final value is zero or infinite.
pub(super) fn response_scale(yf: f64, amps: &[f64]) -> f64 {
    if yf.is_finite() && yf != 0.0 {
        return yf.abs();
    }
    let s: f64 = amps.iter().filter(|a| a.is_finite()).sum();
    if s > 0.0 {
        s
    } else {
        1.0
    }
}

/// Time span to examine (module docs): the decay horizon of the stable modes
/// down to `tail` in absolute output units, extended for undamped modes, or a
/// few time constants of the fastest unstable mode.
pub(super) fn auto_horizon(poles: &[Complex64], regime: &Regime, amps: &[f64], tail: f64) -> f64 {
    let floor = crate::analysis::stability::axis_floor_rad_s(poles);
    let on_axis = |p: &Complex64| on_axis(*p, floor);
    let rhp_rate = poles.iter().filter(|p| p.re > 0.0 && !on_axis(p)).map(|p| p.re).fold(0.0, f64::max);
    if rhp_rate > 0.0 {
        return UNSTABLE_TIME_CONSTANTS / rhp_rate;
    }
    let stable: Vec<(Complex64, f64)> =
        poles.iter().zip(amps).filter(|(p, _)| !on_axis(p)).map(|(p, a)| (*p, *a)).collect();
    let mut t = decay_horizon(&stable, tail);
    let slowest_w = poles
        .iter()
        .filter(|p| on_axis(p) && !at_origin(**p, floor))
        .map(|p| p.im.abs())
        .fold(f64::INFINITY, f64::min);
    if slowest_w.is_finite() {
        t = t.max(MARGINAL_PERIODS * 2.0 * std::f64::consts::PI / slowest_w);
    }
    if t <= 0.0 || !t.is_finite() {
        t = match regime {
            Regime::Stable if !poles.is_empty() => 1.0,
            _ => DEFAULT_HORIZON_S,
        };
    }
    t
}

/// Smallest T with `Σ aᵢ e^{Re pᵢ T} ≤ tail` (all `Re pᵢ < 0`), at least one
/// time constant of the slowest mode. Clustered poles make the amplitudes
/// meaningless; then each cluster of m poles with decay rate σ and the output
/// scale `Σ finite aᵢ` gets `(ln(scale/tail) + 3(m−1))/σ`.
pub(super) fn decay_horizon(stable: &[(Complex64, f64)], tail: f64) -> f64 {
    if stable.is_empty() {
        return 0.0;
    }
    // The one-time-constant floor applies to modes that matter: a mode whose
    // whole amplitude is already below `tail` cannot move the response out of
    // the band, and a nearly undamped but unexcited mode must not stretch the
    // horizon (and coarsen the grid) by orders of magnitude.
    let sigma_min = stable
        .iter()
        .filter(|(_, a)| !a.is_finite() || *a > tail)
        .map(|(p, _)| -p.re)
        .fold(f64::INFINITY, f64::min);
    let sigma_min = if sigma_min.is_finite() {
        sigma_min
    } else {
        stable.iter().map(|(p, _)| -p.re).fold(f64::INFINITY, f64::min)
    };
    if poles_cluster(stable) {
        let scale: f64 = stable.iter().map(|(_, a)| *a).filter(|a| a.is_finite()).sum::<f64>().max(tail);
        let t = (0..stable.len())
            .map(|i| ((scale / tail).ln().max(0.0) + 3.0 * cluster_size(stable, i) as f64) / -stable[i].0.re)
            .fold(0.0, f64::max);
        return t.max(1.0 / sigma_min);
    }
    let env = |t: f64| stable.iter().map(|(p, a)| a * (p.re * t).exp()).sum::<f64>();
    let n = stable.len() as f64;
    // Upper bound: every term below tail/n.
    let mut hi = stable.iter().map(|(p, a)| ((n * a / tail).ln().max(0.0)) / -p.re).fold(0.0, f64::max);
    let mut lo = 0.0;
    if env(0.0) > tail {
        // Newton on g(T) = ln(env(T)/tail) from T = 0 first: g is convex (a
        // log-sum-exp of affine functions of T) and decreasing, so every step
        // lands left of the root and the iterates rise to it, in a handful of
        // steps where bisection to 1e-6 takes ~25 envelope evaluations. The
        // bracket [lo, hi] it leaves is then already closed (or is finished by
        // the bisection below, which also covers a failed step).
        let mut t = 0.0;
        for _ in 0..30 {
            let (e, de) = stable.iter().fold((0.0, 0.0), |(e, de), (p, a)| {
                let v = a * (p.re * t).exp();
                (e + v, de + p.re * v)
            });
            let step = (e / tail).ln() * e / -de;
            if !(step.is_finite() && step >= 0.0 && t + step < hi) {
                break;
            }
            t += step;
            if env(t) <= tail {
                hi = t; // rounding: the step went past the root
                break;
            }
            lo = t;
            if step <= 1e-9 * t {
                // The root is about one step further.
                let c = t + 2.0 * step + 1e-12 * t;
                if c < hi && env(c) <= tail {
                    hi = c;
                }
                break;
            }
        }
        for _ in 0..60 {
            if hi - lo <= 1e-6 * hi {
                break;
            }
            let mid = 0.5 * (lo + hi);
            if env(mid) > tail {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    } else {
        hi = 0.0;
    }
    hi.max(1.0 / sigma_min)
}

/// True when p and q are within `CLUSTER_TOL` of each other, relative to the
/// larger magnitude (squared: the cluster tests are O(n²) per call, and
/// `norm` is a careful `hypot`).
pub(super) fn close_poles(p: Complex64, q: Complex64) -> bool {
    (p - q).norm_sqr() <= CLUSTER_TOL * CLUSTER_TOL * p.norm_sqr().max(q.norm_sqr())
}

/// Number of other poles within `CLUSTER_TOL` (relative) of `stable[i]`.
pub(super) fn cluster_size(stable: &[(Complex64, f64)], i: usize) -> usize {
    let p = stable[i].0;
    stable.iter().enumerate().filter(|&(j, (q, _))| j != i && close_poles(p, *q)).count()
}

/// True when some poles cluster or an amplitude is not finite: the modal
/// amplitudes are then meaningless and the horizon is a heuristic.
pub(super) fn poles_cluster(stable: &[(Complex64, f64)]) -> bool {
    stable.iter().any(|(_, a)| !a.is_finite())
        || (0..stable.len()).any(|i| stable[i + 1..].iter().any(|(q, _)| close_poles(stable[i].0, *q)))
}

/// Number of grid intervals over `[0, horizon]`: ≥ 16 samples per `2π/|p|` for
/// every oscillatory mode with amplitude ≥ `significant`, within
/// `MIN_INTERVALS..=MAX_INTERVALS`.
pub(super) fn grid_intervals(horizon: f64, poles: &[Complex64], amps: &[f64], significant: f64) -> usize {
    (required_intervals(horizon, poles, amps, significant) as usize).clamp(MIN_INTERVALS, MAX_INTERVALS)
}

/// Intervals needed for ≥ 16 samples per period of every significant oscillatory mode.
pub(super) fn required_intervals(horizon: f64, poles: &[Complex64], amps: &[f64], significant: f64) -> f64 {
    let fastest = poles
        .iter()
        .zip(amps)
        .filter(|(p, a)| p.im != 0.0 && (a.is_nan() || **a >= significant))
        .map(|(p, _)| p.norm())
        .fold(0.0, f64::max);
    (horizon * fastest * SAMPLES_PER_PERIOD / (2.0 * std::f64::consts::PI)).ceil()
}

/// `n` equal intervals over `[start, end]`, s: one piece of the graded grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Piece {
    pub(super) start: f64,
    pub(super) end: f64,
    pub(super) n: usize,
}

/// The graded grid of the modal path over `[t0, t1]` (module docs): piecewise
/// uniform, each piece with spacing ≤ `h_floor` and ≥ 16 samples per `2π/|p|`
/// of every oscillatory mode still significant on it, i.e. with
/// `aᵢ e^{Re pᵢ t} ≥ significant` somewhere in the piece (a NaN amplitude
/// counts as significant throughout). Returns the pieces and their total
/// number of intervals (as f64: it is checked against the budget before any
/// piece is sampled).
pub(super) fn graded_grid(
    t0: f64,
    t1: f64,
    poles: &[Complex64],
    amps: &[f64],
    significant: f64,
    h_floor: f64,
) -> (Vec<Piece>, f64) {
    // (|p|, time after which the mode stays below `significant`).
    let osc: Vec<(f64, f64)> = poles
        .iter()
        .zip(amps)
        .filter(|(p, _)| p.im != 0.0)
        .map(|(p, &a)| {
            let until = if a.is_nan() || (a >= significant && p.re >= 0.0) {
                f64::INFINITY
            } else if a >= significant {
                (a / significant).ln() / -p.re
            } else {
                f64::NEG_INFINITY
            };
            (p.norm(), until)
        })
        .collect();
    let mut cuts: Vec<f64> = osc.iter().map(|o| o.1).filter(|&u| u > t0 && u < t1).collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    cuts.push(t1);
    let mut pieces = Vec::with_capacity(cuts.len());
    let mut total = 0.0;
    let mut start = t0;
    for end in cuts {
        let fastest = osc.iter().filter(|o| o.1 > start).map(|o| o.0).fold(0.0, f64::max);
        let h = if fastest > 0.0 {
            h_floor.min(2.0 * std::f64::consts::PI / (SAMPLES_PER_PERIOD * fastest))
        } else {
            h_floor
        };
        let n = ((end - start) / h).ceil().max(1.0);
        total += n;
        // (`as` saturates; a piece that large is never sampled, the budget check comes first.)
        pieces.push(Piece { start, end, n: n as usize });
        start = end;
    }
    (pieces, total)
}
