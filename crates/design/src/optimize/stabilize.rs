//! Stabilization first: when the search's best candidate leaves a scenario
//! unstable, search for the stabilizing set with a measure a degenerate
//! controller cannot minimize, then hand its points to the requirement
//! search as starts.
//!
//! The measure is the worst spectral abscissa over the scenarios,
//! σ(C) = maxᵢ max Re(roots of Dc·Dgᵢ + Nc·Ngᵢ) (rad/s, the closed-loop
//! poles, the controller's own included), in units of the nominal plant's
//! characteristic frequency W (geometric mean of its nonzero pole
//! magnitudes). A controller with vanishing gain leaves the plant's poles
//! where they are — on the imaginary axis for a free mass or an undamped
//! mode — so it scores σ ≈ 0: no better than a marginal loop, worse than
//! every loop with a decay rate, which is what the graded requirement cost
//! (normalized violations, each shrinking with the gain) gets wrong. A
//! point counts as stabilizing when σ ≤ −[`REQUIRED_DECAY`]·W on every
//! scenario; the measure is floored at −[`DECAY_TARGET`]·W, so the search
//! stops pushing once the loop has a decay rate to spare and the points
//! it returns are spread over the stabilizing set rather than collapsed on
//! its most damped corner.
//!
//! The search: seeded particle swarms on the measure (the same number and
//! size as the global stage's, half its iterations), then Nelder–Mead
//! from every swarm's best, from the requirement search's own results and
//! from the structure's initial guess and its start variants. This is the
//! multi-start spectral-abscissa minimization of fixed-order design tools
//! (HIFOO: Burke, Henrion, Lewis & Overton 2006), with derivative-free
//! local steps in place of gradient sampling.

use super::{nelder_mead_on, run_swarm, swarm_seed, SearchProblem, SearchSettings, Start};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Decay rate a stabilizing point must have on every scenario, in units of
/// the nominal plant's characteristic frequency.
pub const REQUIRED_DECAY: f64 = 1e-3;

/// Decay rate beyond which the measure no longer improves (module doc), in
/// the same units.
pub const DECAY_TARGET: f64 = 0.02;

/// What the stabilization stage tried and reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Stabilization {
    /// Local starts refined on the measure.
    pub starts: usize,
    /// Evaluations of the measure.
    pub evaluations: usize,
    /// The best worst-case spectral abscissa reached, rad/s (negative: every
    /// scenario's closed loop decays at least this fast).
    pub best_abscissa_rad_s: f64,
    /// The stabilizing threshold −[`REQUIRED_DECAY`]·W, rad/s.
    pub required_abscissa_rad_s: f64,
    /// Stabilizing points found (distinct), handed to the requirement search.
    pub found: usize,
}

impl SearchProblem<'_> {
    /// The worst spectral abscissa of the closed loops of `c` over the
    /// scenarios, rad/s (+∞ when a loop cannot be formed).
    pub fn spectral_abscissa_rad_s(&self, p: &[f64]) -> f64 {
        let Ok(k) = self.structure.controller(p) else { return f64::INFINITY };
        let mut worst = f64::NEG_INFINITY;
        for pg in &self.prepared {
            let Some(pg) = pg else { return f64::INFINITY };
            let sigma = k
                .loop_gain(&pg.member)
                .and_then(|l| plant::closed_loop_poles(&l))
                .map(|poles| poles.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max));
            match sigma {
                Ok(s) if s.is_finite() => worst = worst.max(s),
                _ => return f64::INFINITY,
            }
        }
        worst
    }

    /// The stabilization measure at unit-box coordinates `u` (module doc),
    /// with the out-of-box penalty of [`SearchProblem::unit_cost`].
    fn stabilization_measure(&self, u: &[f64]) -> f64 {
        let out: f64 = u.iter().map(|&x| (x - x.clamp(0.0, 1.0)).abs()).sum();
        let s = self.spectral_abscissa_rad_s(&self.to_params(u)) / self.w_ref_rad_s;
        let s = if s.is_finite() { s.max(-DECAY_TARGET) } else { 1e6 };
        s + 100.0 * out
    }
}

/// A swarm's point in the unit box with its measure.
type SwarmPoint = (Vec<f64>, f64);

/// Search the stabilizing set (module doc) from `starts` (unit-box
/// coordinates) and fresh swarms; returns the stabilizing points found,
/// most stable first (distinct, ≥ 0.05 apart in the unit box, at most
/// `settings.local_starts.max(3)`), and what was tried.
pub fn stabilize(
    problem: &SearchProblem,
    settings: &SearchSettings,
    starts: &[Start],
) -> Result<(Vec<Start>, Stabilization), String> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let used = AtomicUsize::new(0);
    let measure = |u: &[f64]| {
        used.fetch_add(1, Ordering::Relaxed);
        problem.stabilization_measure(u)
    };
    let dim = problem.specs.len();
    let swarms = settings.swarms.max(1);
    let per_swarm = (settings.particles / swarms).max(4);
    let iterations = (settings.iterations / 2).max(1);
    let runs: Vec<Result<Vec<SwarmPoint>, String>> = (0..swarms)
        .into_par_iter()
        .map(|j| run_swarm(&measure, dim, per_swarm, iterations, swarm_seed(settings.seed ^ 0x57AB, j)))
        .collect();
    let mut from: Vec<Start> = starts.to_vec();
    for r in runs {
        if let Some((u, _)) = r?.into_iter().next() {
            from.push((u, super::StartKind::Swarm));
        }
    }
    let refined: Vec<Result<(Vec<f64>, f64), String>> =
        from.par_iter().map(|(u0, _)| nelder_mead_on(&measure, u0, settings.local_iterations)).collect();
    let mut results: Vec<(Vec<f64>, f64, super::StartKind)> = Vec::new();
    for (r, (_, kind)) in refined.into_iter().zip(&from) {
        let (u, m) = r?;
        results.push((u, m, *kind));
    }
    results.sort_by(|a, b| a.1.total_cmp(&b.1));
    let w = problem.w_ref_rad_s;
    let best = results
        .first()
        .map(|(u, _, _)| problem.spectral_abscissa_rad_s(&problem.to_params(u)))
        .unwrap_or(f64::INFINITY);
    let mut found: Vec<Start> = Vec::new();
    for (u, m, kind) in &results {
        if *m > -REQUIRED_DECAY || found.len() >= settings.local_starts.max(3) {
            continue;
        }
        if found.iter().all(|(v, _)| super::dist(u, v) > 0.05) {
            found.push((u.clone(), *kind));
        }
    }
    let summary = Stabilization {
        starts: from.len(),
        evaluations: used.load(Ordering::Relaxed),
        best_abscissa_rad_s: best,
        required_abscissa_rad_s: -REQUIRED_DECAY * w,
        found: found.len(),
    };
    Ok((found, summary))
}
