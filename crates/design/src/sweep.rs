//! Parameter sweep of a fixed compensator over the flexible-joint plant:
//! joint stiffness k on a grid, optionally times a grid of link masses. Every
//! point is judged by the acceptance rule ([`acceptance`], the exact checks
//! of certification), in parallel (rayon). The report gives the worst case of each metric with where it
//! occurs, and, along k for each mass, the intervals where the specification
//! holds, with every pass/fail boundary refined by bisection in k to
//! [`BOUNDARY_REL_TOL`].
//!
//! Metric conventions (those of the requirement checks):
//! - `gain_margin_db`: the smallest distance from 0 dB over all phase
//!   crossovers (0 for a real-negative band; `None` = no phase crossover,
//!   infinite margin);
//! - `phase_margin_deg`: the smallest |PMᵢ| over all gain crossovers (`None` =
//!   no gain crossover);
//! - `settling_time_s`: 2 % settling time (`None` = never settles, infinite);
//! - `overshoot_pct`: overshoot (`None` = unbounded or undefined).

use crate::controller::Controller;
use crate::error::InputError;
use crate::evaluate::{acceptance_member, ModelEvaluation};
use crate::family::PlantMember;
use crate::spec::{Objective, Requirements};
use plant::FlexibleJoint;
use plant::Stability;
#[cfg(test)]
use plant::TransferFunction;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Relative width in k to which every pass/fail boundary is refined.
pub const BOUNDARY_REL_TOL: f64 = 1e-6;

/// Largest number of grid points accepted (k values × masses).
pub const MAX_POINTS: usize = 1_000_000;

/// One evaluated point of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// Joint stiffness, N·m/rad.
    pub k_nm_per_rad: f64,
    /// Link mass, kg.
    pub mass_kg: f64,
    /// Closed-loop stability (roots of Dc·Dg + Nc·Ng).
    pub stability: Stability,
    /// Smallest damping ratio −Re p/|p| of the closed-loop poles (negative:
    /// unstable) — of those with |p| below the requirements'
    /// `damping_band_rad_s` when `min_damping_ratio` is required (NaN: no
    /// pole in the band).
    pub min_damping_ratio: f64,
    /// Smallest distance from 0 dB over the phase crossovers, dB (None: none, infinite).
    pub gain_margin_db: Option<f64>,
    /// Smallest |PMᵢ| over the gain crossovers, degrees (None: no gain crossover).
    pub phase_margin_deg: Option<f64>,
    /// 2 % settling time, s (None: never settles).
    pub settling_time_s: Option<f64>,
    /// Overshoot, percent (None: unbounded or undefined).
    pub overshoot_pct: Option<f64>,
    /// Every requirement holds.
    pub pass: bool,
    /// Names of the requirements that fail here.
    pub failed: Vec<&'static str>,
    /// Evaluation error at this point (counted as a failure), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The worst value of one metric over the grid and where it occurs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Extreme {
    /// Metric name, e.g. "gain_margin_db".
    pub metric: &'static str,
    /// The worst value (None: infinite/undefined, see `note`).
    pub value: Option<f64>,
    /// Stiffness where it occurs, N·m/rad (first such grid point).
    pub k_nm_per_rad: f64,
    /// Mass where it occurs, kg.
    pub mass_kg: f64,
    /// Number of grid points where the metric is undefined/infinite.
    pub undefined_points: usize,
    /// For the margins: true when some grid point's closed loop is
    /// unstable. A margin is only a margin of a stable loop, so the worst case
    /// is then that loop (value None, at its point), not the smallest margin
    /// of the others.
    pub unstable: bool,
    /// What "worst" means and what a missing value means.
    pub note: String,
}

/// A boundary between passing and failing k, refined by bisection.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Boundary {
    /// Mass of this row, kg.
    pub mass_kg: f64,
    /// Midpoint of the final bracket, N·m/rad.
    pub k_nm_per_rad: f64,
    /// Last k of the bracket on the passing side.
    pub k_pass: f64,
    /// Last k of the bracket on the failing side.
    pub k_fail: f64,
    /// "stops_holding" (pass below, fail above) or "starts_holding" (fail below, pass above).
    pub kind: &'static str,
    /// Requirements failing at `k_fail`.
    pub failing_requirements: Vec<&'static str>,
    /// Evaluations spent on the bisection.
    pub evaluations: usize,
}

/// One interval of k over which every grid point (and the refined ends) passes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interval {
    /// Lower end, N·m/rad (refined boundary, or the first grid value).
    pub from: f64,
    /// Upper end, N·m/rad (refined boundary, or the last grid value).
    pub to: f64,
    /// The lower end is the edge of the swept range (the spec may hold beyond it).
    pub from_is_range_edge: bool,
    /// The upper end is the edge of the swept range.
    pub to_is_range_edge: bool,
}

/// Pass/fail structure along k for one mass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MassRow {
    /// Link mass, kg.
    pub mass_kg: f64,
    /// Grid points passing / total.
    pub passing_points: usize,
    /// Grid points in the row.
    pub points: usize,
    /// Intervals of k where the specification holds.
    pub pass_intervals: Vec<Interval>,
    /// Refined pass/fail boundaries, by increasing k.
    pub boundaries: Vec<Boundary>,
}

/// Timing of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepTiming {
    /// Worker threads (rayon).
    pub threads: usize,
    /// Wall time of the grid evaluation, s.
    pub grid_wall_time_s: f64,
    /// Wall time of the boundary bisections, s.
    pub refine_wall_time_s: f64,
    /// Total wall time of the sweep (grid, bisection, summaries), s.
    pub total_wall_time_s: f64,
    /// Grid wall time per point, ms (all threads working).
    pub wall_ms_per_point: f64,
    /// Grid wall time × threads per point, ms (≈ cost of one evaluation on one core).
    pub core_ms_per_point: f64,
    /// Evaluations done in total (grid + bisection).
    pub evaluations: usize,
}

/// Everything the sweep found. Serializable (the `--json` output of `flexloop sweep`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// Format marker.
    pub format: &'static str,
    /// Requirements checked at every point.
    pub requirements: Requirements,
    /// Swept stiffness range (first, last grid value) and number of values.
    pub k_from: f64,
    /// Last stiffness value, N·m/rad.
    pub k_to: f64,
    /// Number of stiffness values.
    pub k_points: usize,
    /// Masses swept, kg (one value: the base plant's mass).
    pub masses_kg: Vec<f64>,
    /// Total grid points.
    pub points_total: usize,
    /// Grid points where every requirement holds.
    pub points_passing: usize,
    /// Grid points whose closed loop is stable / marginal / unstable.
    pub points_stable: usize,
    /// Marginal points.
    pub points_marginal: usize,
    /// Unstable points.
    pub points_unstable: usize,
    /// Points where the evaluation failed with an error (counted as failing).
    pub points_error: usize,
    /// The specification holds on the whole grid.
    pub all_pass: bool,
    /// Worst case of each metric: min damping ratio, GM, PM, settling, overshoot.
    pub worst: Vec<Extreme>,
    /// Per-mass pass intervals and boundaries along k.
    pub rows: Vec<MassRow>,
    /// k intervals where the specification holds for every swept mass.
    pub pass_for_all_masses: Vec<Interval>,
    /// Timing.
    pub timing: SweepTiming,
    /// Every grid point, mass-major (all k for the first mass, then the next).
    pub points: Vec<SweepPoint>,
}

/// The format marker of a sweep report.
pub const SWEEP_FORMAT: &str = "flexloop-sweep";

/// The arm at (k, M) with the base arm's sensors.
fn plant_at(base: &FlexibleJoint, k: f64, m: f64) -> Result<PlantMember, String> {
    let fj = FlexibleJoint { k_nm_per_rad: k, mass_kg: m, ..base.clone() };
    PlantMember::arm(&fj).map_err(|e| format!("plant at k={k}, M={m}: {e}"))
}

fn point(
    c: &Controller,
    g: &PlantMember,
    k: f64,
    m: f64,
    req: &Requirements,
    objective: Objective,
) -> SweepPoint {
    match acceptance_member(c, g, req, objective) {
        Ok(ev) => from_eval(&ev, k, m),
        Err(e) => error_point(k, m, e.to_string()),
    }
}

fn error_point(k: f64, m: f64, error: String) -> SweepPoint {
    SweepPoint {
        k_nm_per_rad: k,
        mass_kg: m,
        stability: Stability::Unstable,
        min_damping_ratio: f64::NAN,
        gain_margin_db: None,
        phase_margin_deg: None,
        settling_time_s: None,
        overshoot_pct: None,
        pass: false,
        failed: vec!["evaluation"],
        error: Some(error),
    }
}

fn from_eval(ev: &ModelEvaluation, k: f64, m: f64) -> SweepPoint {
    let achieved = |name: &str| ev.checks.iter().find(|c| c.requirement == name).and_then(|c| c.achieved);
    SweepPoint {
        k_nm_per_rad: k,
        mass_kg: m,
        stability: ev.stability,
        // With a damping requirement over a band, the damping that requirement
        // judges (poles with |p| below the band); else over every pole.
        min_damping_ratio: match ev.checks.iter().find(|c| c.requirement == "min_damping_ratio") {
            Some(c) => c.achieved.unwrap_or(f64::NAN),
            None => ev.min_damping_ratio,
        },
        gain_margin_db: achieved("gain_margin_db"),
        phase_margin_deg: achieved("phase_margin_deg"),
        settling_time_s: ev.settling_time_s,
        overshoot_pct: ev.overshoot_pct,
        pass: ev.pass,
        failed: ev.checks.iter().filter(|c| !c.pass).map(|c| c.requirement).collect(),
        error: None,
    }
}

fn check_grid(name: &str, v: &[f64]) -> Result<(), InputError> {
    if v.is_empty() {
        return Err(InputError::field(name, "no values"));
    }
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(InputError::invalid(name, x, "must be finite and > 0"));
    }
    if v.windows(2).any(|w| w[1] <= w[0]) {
        return Err(InputError::field(name, "values must be strictly increasing"));
    }
    Ok(())
}

/// `n` values from `from` to `to`, linearly spaced (`n = 1`: `from` alone).
pub fn linspace(from: f64, to: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![from];
    }
    (0..n).map(|i| if i + 1 == n { to } else { from + (to - from) * i as f64 / (n - 1) as f64 }).collect()
}

/// Sweep controller `c` (one channel per angle `base` measures) over the
/// flexible-joint plant `base` with stiffness
/// `ks` (strictly increasing, N·m/rad) × link masses `masses` (strictly
/// increasing, kg; empty: the base mass only), checking `req` at every point.
/// Errors (one line) for invalid grids or plant parameters.
pub fn sweep(
    c: &Controller,
    base: &FlexibleJoint,
    ks: &[f64],
    masses: &[f64],
    req: &Requirements,
    objective: Objective,
) -> Result<SweepReport, InputError> {
    let t0 = Instant::now();
    check_grid("k values", ks)?;
    let masses: Vec<f64> = if masses.is_empty() { vec![base.mass_kg] } else { masses.to_vec() };
    check_grid("mass values", &masses)?;
    let total = ks.len().checked_mul(masses.len()).filter(|n| *n <= MAX_POINTS).ok_or_else(|| {
        InputError::Other(format!(
            "{} k values × {} masses exceeds {MAX_POINTS} points",
            ks.len(),
            masses.len()
        ))
    })?;
    req.validate()?;
    base.validate().map_err(|e| InputError::field("plant", e.to_string()))?;

    // 1. The grid, mass-major, all points in parallel.
    let nk = ks.len();
    let points: Vec<SweepPoint> = (0..total)
        .into_par_iter()
        .map(|i| {
            let (m, k) = (masses[i / nk], ks[i % nk]);
            match plant_at(base, k, m) {
                Ok(g) => point(c, &g, k, m, req, objective),
                Err(e) => error_point(k, m, e),
            }
        })
        .collect();
    let grid_wall = t0.elapsed().as_secs_f64();

    // 2. Boundaries: adjacent grid points along k with different verdicts, bisected in parallel.
    let t1 = Instant::now();
    let tasks: Vec<(usize, usize)> = (0..masses.len())
        .flat_map(|r| (0..nk.saturating_sub(1)).map(move |j| (r, j)))
        .filter(|&(r, j)| points[r * nk + j].pass != points[r * nk + j + 1].pass)
        .collect();
    let boundaries: Vec<(usize, usize, Boundary)> = tasks
        .par_iter()
        .map(|&(r, j)| {
            let m = masses[r];
            let lo_pass = points[r * nk + j].pass;
            let (mut lo, mut hi) = (ks[j], ks[j + 1]);
            let mut fail_at_hi = points[r * nk + j + 1].failed.clone();
            let mut fail_at_lo = points[r * nk + j].failed.clone();
            let mut evaluations = 0;
            while hi - lo > BOUNDARY_REL_TOL * hi.abs().max(lo.abs()) {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let p = match plant_at(base, mid, m) {
                    Ok(g) => point(c, &g, mid, m, req, objective),
                    Err(_) => break,
                };
                evaluations += 1;
                if p.pass == lo_pass {
                    lo = mid;
                    fail_at_lo = p.failed;
                } else {
                    hi = mid;
                    fail_at_hi = p.failed;
                }
            }
            let (k_pass, k_fail, failing, kind) = if lo_pass {
                (lo, hi, fail_at_hi, "stops_holding")
            } else {
                (hi, lo, fail_at_lo, "starts_holding")
            };
            (
                r,
                j,
                Boundary {
                    mass_kg: m,
                    k_nm_per_rad: 0.5 * (lo + hi),
                    k_pass,
                    k_fail,
                    kind,
                    failing_requirements: failing,
                    evaluations,
                },
            )
        })
        .collect();
    let refine_wall = t1.elapsed().as_secs_f64();
    let refine_evals: usize = boundaries.iter().map(|(_, _, b)| b.evaluations).sum();

    // 3. Rows: pass intervals from the grid runs, ends at the refined boundaries.
    let mut rows = Vec::with_capacity(masses.len());
    for (r, &m) in masses.iter().enumerate() {
        let row = &points[r * nk..(r + 1) * nk];
        let at = |j: usize| boundaries.iter().find(|(i, jj, _)| *i == r && *jj == j).map(|(_, _, b)| b);
        let bs: Vec<Boundary> =
            boundaries.iter().filter(|(i, _, _)| *i == r).map(|(_, _, b)| b.clone()).collect();
        let mut intervals = Vec::new();
        let mut j = 0;
        while j < nk {
            if !row[j].pass {
                j += 1;
                continue;
            }
            let start = j;
            while j + 1 < nk && row[j + 1].pass {
                j += 1;
            }
            let from = if start == 0 { ks[0] } else { at(start - 1).map_or(ks[start], |b| b.k_pass) };
            let to = if j + 1 == nk { ks[nk - 1] } else { at(j).map_or(ks[j], |b| b.k_pass) };
            intervals.push(Interval {
                from,
                to,
                from_is_range_edge: start == 0,
                to_is_range_edge: j + 1 == nk,
            });
            j += 1;
        }
        rows.push(MassRow {
            mass_kg: m,
            passing_points: row.iter().filter(|p| p.pass).count(),
            points: nk,
            pass_intervals: intervals,
            boundaries: bs,
        });
    }
    let pass_for_all_masses = rows
        .iter()
        .skip(1)
        .fold(rows[0].pass_intervals.clone(), |acc, row| intersect(&acc, &row.pass_intervals));

    // 4. Worst cases.
    let worst = vec![
        extreme(&points, "min_damping_ratio", |p| Some(p.min_damping_ratio).filter(|v| !v.is_nan()), false,
            &match (req.min_damping_ratio, req.damping_band_rad_s) {
                (Some(_), Some(b)) => format!("smallest damping ratio −Re p/|p| of the closed-loop poles with |p| < {} rad/s (the requirement's band; negative: unstable)", plant::fmt_input(b)),
                _ => "smallest closed-loop damping ratio −Re p/|p| (negative: unstable)".to_string(),
            }),
        margin_extreme(&points, "gain_margin_db", |p| p.gain_margin_db,
            "smallest distance from 0 dB over all phase crossovers; undefined points have no phase crossover (infinite margin)"),
        margin_extreme(&points, "phase_margin_deg", |p| p.phase_margin_deg,
            "smallest |PM| over all gain crossovers; undefined points have no gain crossover"),
        extreme(&points, "settling_time_s", |p| p.settling_time_s, true,
            "largest 2 % settling time; undefined points never settle (infinite, the worst)"),
        extreme(&points, "overshoot_pct", |p| p.overshoot_pct, true,
            "largest overshoot; undefined points are unbounded or have no final value (the worst)"),
    ];

    let count = |s: Stability| points.iter().filter(|p| p.stability == s && p.error.is_none()).count();
    let points_passing = points.iter().filter(|p| p.pass).count();
    let threads = rayon::current_num_threads();
    Ok(SweepReport {
        format: SWEEP_FORMAT,
        requirements: req.clone(),
        k_from: ks[0],
        k_to: ks[nk - 1],
        k_points: nk,
        masses_kg: masses.clone(),
        points_total: total,
        points_passing,
        points_stable: count(Stability::Stable),
        points_marginal: count(Stability::Marginal),
        points_unstable: count(Stability::Unstable),
        points_error: points.iter().filter(|p| p.error.is_some()).count(),
        all_pass: points_passing == total,
        worst,
        rows,
        pass_for_all_masses,
        timing: SweepTiming {
            threads,
            grid_wall_time_s: grid_wall,
            refine_wall_time_s: refine_wall,
            total_wall_time_s: t0.elapsed().as_secs_f64(),
            wall_ms_per_point: 1e3 * grid_wall / total as f64,
            core_ms_per_point: 1e3 * grid_wall * threads as f64 / total as f64,
            evaluations: total + refine_evals,
        },
        points,
    })
}

/// Worst margin: as [`extreme`] over the grid when every closed loop is
/// stable or marginal; otherwise the first point whose closed loop is
/// unstable (a margin is only a margin of a stable loop).
fn margin_extreme(
    points: &[SweepPoint],
    metric: &'static str,
    f: impl Fn(&SweepPoint) -> Option<f64>,
    note: &str,
) -> Extreme {
    match points.iter().find(|p| p.error.is_none() && p.stability == Stability::Unstable) {
        Some(at) => Extreme {
            metric,
            value: None,
            k_nm_per_rad: at.k_nm_per_rad,
            mass_kg: at.mass_kg,
            undefined_points: points.iter().filter(|p| f(p).is_none()).count(),
            unstable: true,
            note: format!(
                "the closed loop is {} there: no margin (a margin is only a margin of a stable loop)",
                at.stability
            ),
        },
        None => extreme(points, metric, f, false, note),
    }
}

/// Worst value of a metric: the minimum (`larger_is_worse = false`, undefined
/// means infinite, i.e. best) or the maximum (`true`, undefined is the worst).
fn extreme(
    points: &[SweepPoint],
    metric: &'static str,
    f: impl Fn(&SweepPoint) -> Option<f64>,
    larger_is_worse: bool,
    note: &str,
) -> Extreme {
    let undefined: Vec<&SweepPoint> = points.iter().filter(|p| f(p).is_none()).collect();
    let first_undefined = undefined.first().copied();
    let defined = points.iter().filter_map(|p| f(p).map(|v| (v, p)));
    let best = if larger_is_worse {
        defined.fold(None, |a: Option<(f64, &SweepPoint)>, (v, p)| match a {
            Some((av, _)) if av >= v => a,
            _ => Some((v, p)),
        })
    } else {
        defined.fold(None, |a: Option<(f64, &SweepPoint)>, (v, p)| match a {
            Some((av, _)) if av <= v => a,
            _ => Some((v, p)),
        })
    };
    let (value, at) = match (larger_is_worse, first_undefined, best) {
        (true, Some(u), _) => (None, u),
        (_, _, Some((v, p))) => (Some(v), p),
        (_, Some(u), None) => (None, u),
        (_, None, None) => (None, &points[0]),
    };
    Extreme {
        metric,
        value,
        k_nm_per_rad: at.k_nm_per_rad,
        mass_kg: at.mass_kg,
        undefined_points: undefined.len(),
        unstable: false,
        note: note.into(),
    }
}

fn intersect(a: &[Interval], b: &[Interval]) -> Vec<Interval> {
    let mut out = Vec::new();
    for x in a {
        for y in b {
            let (from, fe) = if x.from >= y.from {
                (x.from, x.from_is_range_edge && (y.from < x.from || y.from_is_range_edge))
            } else {
                (y.from, y.from_is_range_edge)
            };
            let (to, te) = if x.to <= y.to {
                (x.to, x.to_is_range_edge && (y.to > x.to || y.to_is_range_edge))
            } else {
                (y.to, y.to_is_range_edge)
            };
            if from <= to {
                out.push(Interval { from, to, from_is_range_edge: fe, to_is_range_edge: te });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linspace_ends_exact() {
        let v = linspace(5.0, 100.0, 7);
        assert_eq!(v[0], 5.0);
        assert_eq!(v[6], 100.0);
        assert_eq!(linspace(3.0, 4.0, 1), vec![3.0]);
    }

    #[test]
    fn intersect_intervals() {
        let iv = |a, b| Interval { from: a, to: b, from_is_range_edge: false, to_is_range_edge: false };
        let r = intersect(&[iv(1.0, 5.0), iv(7.0, 9.0)], &[iv(2.0, 8.0)]);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].from, r[0].to), (2.0, 5.0));
        assert_eq!((r[1].from, r[1].to), (7.0, 8.0));
    }

    #[test]
    fn bad_grids_rejected() {
        let c = Controller::single(TransferFunction::new(&[1.0], &[1.0, 1.0]).unwrap());
        let base = FlexibleJoint::default();
        let req = Requirements::default();
        assert!(sweep(&c, &base, &[], &[], &req, Objective::SettlingTime).is_err());
        assert!(sweep(&c, &base, &[2.0, 1.0], &[], &req, Objective::SettlingTime).is_err());
        assert!(sweep(&c, &base, &[-1.0, 1.0], &[], &req, Objective::SettlingTime).is_err());
    }
}
