//! The search stages of the design pipeline ([`super::run_with_progress`]):
//! a pass (global swarm, convex warm start, local stage with the
//! stabilization stage when it ends unstable, box rounds), the nonlinear
//! polish, and the bookkeeping they share ([`Stages`]).

use super::{worst_objective, DesignError, NamedValue, MAX_CONVEX_MODELS};
use crate::box_search::{self, BoxCheck};
use crate::config::DesignFile;
use crate::convex;
use crate::evaluate;
use crate::family::PlantMember;
use crate::model_set::{Model, ParamPoint, UncertaintyBox};
use crate::nonlinear;
use crate::optimize::{self, SearchProblem, SearchSettings};
use crate::result_file::{ConvexSummary, RoundSummary};
use crate::spec::{Objective, Requirements};
use crate::structure::{PidGains, Structure};
use std::time::Instant;

/// One pass of the search on the scenarios `models`: the global stage
/// (particle swarms seeded by `seed`), the convex warm start, the local
/// stage (with the stabilization stage when it ends unstable), then the
/// box rounds over `continuous`.
pub(super) fn search_pass<'a>(
    file: &'a DesignFile,
    st: &'a dyn Structure,
    models: Vec<Model>,
    continuous: Option<&UncertaintyBox>,
    seed: u64,
    progress: &'a (dyn Fn(&str) + Sync),
) -> Result<Stages<'a>, DesignError> {
    let (req, objective) = (&file.requirements, file.design.objective);
    let plants: Vec<PlantMember> = models.iter().map(|m| m.member.clone()).collect();
    let settings = SearchSettings { seed, ..file.design.search.clone() };
    // The convex path (a warm start) runs on one core while the swarm runs.
    // The nonlinear acceptance is screened only in the final polish:
    // its simulations would dominate the cost of every feasible candidate.
    let problem = new_problem(st, &plants, req, objective, &None);
    // The convex path starts from the swarm's best point when that point
    // stabilizes every scenario (the convex-concave procedure needs a
    // stabilizing start); otherwise it searches its own start on a grid.
    progress(&format!(
        "global search: {} scenarios, {} swarms of {} particles × {} iterations",
        plants.len(),
        settings.swarms,
        (settings.particles / settings.swarms.max(1)).max(4),
        settings.iterations
    ));
    let mut starts = optimize::global_stage(&problem, &settings).map_err(DesignError::Search)?;
    progress(&format!("convex warm start (clarabel), {} evaluations so far", problem.evaluations()));
    let first = starts.first().map(|(u, _)| problem.to_params(u));
    let (warm, convex_summary) = convex_warm_start(file, st, &plants, first.as_deref());
    starts.extend(optimize::extra_starts(&problem, &warm, true));
    progress(&format!(
        "local search: Nelder–Mead from {} starts, {} evaluations so far",
        starts.len(),
        problem.evaluations()
    ));
    let mut stabilization = None;
    let outcome = stabilized_local(&problem, &settings, starts, &mut stabilization, progress)?;
    let evaluations = outcome.evaluations;
    drop(problem);
    let mut stages = Stages {
        file,
        st,
        warm,
        models,
        plants,
        outcome,
        evaluations,
        rounds: Vec::new(),
        stabilization,
        convex: convex_summary,
        restarts: 0,
        box_fails: false,
        progress,
    };
    if let Some(b) = continuous {
        let verdict = stages.box_rounds(b)?;
        // With restarts to come, whether the design holds in the box (the
        // final grid): the rounds' last check when it was of this design,
        // else a check now, whose failing points become scenarios.
        if file.design.search.restarts > 0 {
            stages.box_fails = match verdict {
                Some(fails) => fails,
                None => {
                    let bs = &file.design.box_search;
                    let c = st.controller(&stages.outcome.params)?;
                    let check = box_search::check_box(
                        &c,
                        b,
                        req,
                        objective,
                        bs.final_grid_points,
                        bs.refine_evaluations,
                    )?;
                    !stages.add_worst_points(b, &check)?.0.is_empty()
                }
            };
        }
    }
    Ok(stages)
}

/// What the search stages after the first local stage share and advance:
/// the scenarios so far, the best design, the bookkeeping.
pub(super) struct Stages<'a> {
    pub(super) file: &'a DesignFile,
    pub(super) st: &'a dyn Structure,
    /// Warm starts (physical parameters) of the local stages.
    pub(super) warm: Vec<Vec<f64>>,
    pub(super) models: Vec<Model>,
    pub(super) plants: Vec<PlantMember>,
    pub(super) outcome: optimize::SearchOutcome,
    pub(super) evaluations: usize,
    pub(super) rounds: Vec<RoundSummary>,
    /// The last stabilization stage that ran, if any.
    pub(super) stabilization: Option<optimize::Stabilization>,
    /// The convex warm start's summary.
    pub(super) convex: Option<ConvexSummary>,
    /// Restarts of the whole search that ran (`search.restarts`).
    pub(super) restarts: usize,
    /// The design fails a requirement somewhere in the box (checked only
    /// when restarts are allowed).
    pub(super) box_fails: bool,
    pub(super) progress: &'a (dyn Fn(&str) + Sync),
}

impl Stages<'_> {
    /// Rounds: the box's worst points become scenarios and the design is
    /// re-solved, until none fails. The rounds search the coarse grid; once
    /// it finds nothing, the final grid is searched too, so the
    /// certification grid finds nothing new.
    ///
    /// Returns whether the design fails somewhere in the box when the last
    /// check was of the final design on the final grid (None when the
    /// rounds ran out after a re-solve: the design is then unchecked).
    fn box_rounds(&mut self, b: &UncertaintyBox) -> Result<Option<bool>, DesignError> {
        let (req, objective) = (&self.file.requirements, self.file.design.objective);
        let bs = &self.file.design.box_search;
        let round_settings = SearchSettings { hops: 2, ..self.file.design.search.clone() };
        let mut grid = bs.grid_points;
        for round in 1..=bs.max_rounds {
            (self.progress)(&format!(
                "box search {round}: {grid}-point grid per interval, {} scenarios, {} evaluations so far",
                self.plants.len(),
                self.evaluations
            ));
            let c = self.st.controller(&self.outcome.params)?;
            let check = box_search::check_box(&c, b, req, objective, grid, bs.refine_evaluations)?;
            let (failing, added) = self.add_worst_points(b, &check)?;
            if added.is_empty() {
                if grid < bs.final_grid_points {
                    grid = bs.final_grid_points;
                    continue;
                }
                return Ok((grid == bs.final_grid_points).then_some(!failing.is_empty()));
            }
            let problem = new_problem(self.st, &self.plants, req, objective, &None);
            let mut starts = vec![(problem.to_unit(&self.outcome.params), self.outcome.best_start)];
            // A design that fails the scenarios may sit in the wrong basin:
            // the round explores the structure's start variants again.
            let explore = self.outcome.cost >= optimize::INFEASIBLE_BASE;
            starts.extend(optimize::extra_starts(&problem, &self.warm, explore));
            self.outcome =
                stabilized_local(&problem, &round_settings, starts, &mut self.stabilization, self.progress)?;
            self.evaluations += problem.evaluations();
            self.rounds.push(RoundSummary { failing, added, cost: self.outcome.cost });
        }
        Ok(None)
    }

    /// Polish: when the design fails the nonlinear screen, Nelder–Mead from
    /// it with the screen in the cost (a lazy constraint: only candidates
    /// meeting every linear requirement are simulated) — a short run first
    /// (enough for the default box), longer ones with basin hops only if
    /// needed. A polish moves the design, so the box (when continuous) is
    /// searched again after it: its failing points become scenarios of the
    /// next polish.
    pub(super) fn nonlinear_polish(
        &mut self,
        fj: &plant::FlexibleJoint,
        acc: &crate::spec::NonlinearAcceptance,
        bx: Option<&UncertaintyBox>,
    ) -> Result<(), DesignError> {
        let (req, objective) = (&self.file.requirements, self.file.design.objective);
        let bs = &self.file.design.box_search;
        let screen = Some((fj.clone(), acc.clone()));
        let passes = [(120, 1), (200, 2), (200, 2)];
        for (pass, (iterations, restarts)) in passes.into_iter().enumerate() {
            let c = self.st.controller(&self.outcome.params)?;
            let mut added = false;
            if let (true, Some(b)) = (pass > 0, bx) {
                let check = box_search::check_box(
                    &c,
                    b,
                    req,
                    objective,
                    bs.final_grid_points,
                    bs.refine_evaluations,
                )?;
                let (failing, new) = self.add_worst_points(b, &check)?;
                if !new.is_empty() {
                    added = true;
                    self.rounds.push(RoundSummary { failing, added: new, cost: self.outcome.cost });
                }
            }
            if !added && nonlinear::screen_nonlinear(&c, fj, acc) <= 0.0 {
                break;
            }
            (self.progress)(&format!(
                "nonlinear polish {}, {} evaluations so far",
                pass + 1,
                self.evaluations
            ));
            let problem = new_problem(self.st, &self.plants, req, objective, &screen);
            let polish = SearchSettings {
                local_iterations: iterations,
                local_restarts: restarts,
                restart_best: 1,
                hops: if pass == 0 { 0 } else { 2 },
                ..self.file.design.search.clone()
            };
            let start = vec![(problem.to_unit(&self.outcome.params), self.outcome.best_start)];
            self.outcome = optimize::local_stage(&problem, &polish, start).map_err(DesignError::Search)?;
            self.evaluations += problem.evaluations();
        }
        Ok(())
    }

    /// The points of a box check that become scenarios: every failing
    /// requirement's worst point, and the objective's worst point when it is
    /// well above the scenarios' worst (2 % above the search's cost), each
    /// unless a scenario is already there; they are appended to the
    /// scenarios. Returns the failing requirements ("name at point") and the
    /// labels of the scenarios added.
    fn add_worst_points(
        &mut self,
        b: &UncertaintyBox,
        check: &BoxCheck,
    ) -> Result<(Vec<String>, Vec<String>), DesignError> {
        let cost = self.outcome.cost;
        let mut added = Vec::new();
        let mut failing = Vec::new();
        let mut candidates: Vec<&ParamPoint> = Vec::new();
        for w in check.failing() {
            failing.push(format!("{} at {}", w.requirement, w.at));
            candidates.push(&w.point);
        }
        if let Some(w) = &check.worst_objective {
            if w.value.is_none_or(|v| cost < optimize::INFEASIBLE_BASE && v > 1.02 * cost) {
                candidates.push(&w.point);
            }
        }
        for pt in candidates {
            if self.models.iter().any(|m| same_point(b, m, pt)) || added.contains(&pt.label()) {
                continue;
            }
            let m = b.model_at(pt)?;
            added.push(m.label.clone());
            self.plants.push(m.member.clone());
            self.models.push(m);
        }
        Ok((failing, added))
    }
}

/// The local stage from `starts`; when its best still leaves a scenario
/// unstable, the stabilization stage ([`optimize::stabilize`]) searches the
/// stabilizing set and the local stage runs again from what it found,
/// keeping the better outcome. A design whose search stabilizes at once
/// runs exactly as without it.
fn stabilized_local(
    problem: &SearchProblem,
    settings: &SearchSettings,
    starts: Vec<optimize::Start>,
    stabilization: &mut Option<optimize::Stabilization>,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<optimize::SearchOutcome, DesignError> {
    let mut from = starts.clone();
    let mut outcome = optimize::local_stage(problem, settings, starts).map_err(DesignError::Search)?;
    if outcome.cost < 2.0 * optimize::INFEASIBLE_BASE {
        return Ok(outcome);
    }
    progress(&format!(
        "stabilization: the best candidate leaves a scenario unstable; searching the stabilizing set ({} evaluations so far)",
        problem.evaluations()
    ));
    from.insert(0, (problem.to_unit(&outcome.params), outcome.best_start));
    let (found, summary) = optimize::stabilize(problem, settings, &from).map_err(DesignError::Search)?;
    if !found.is_empty() {
        let again = optimize::local_stage(problem, settings, found).map_err(DesignError::Search)?;
        if again.cost < outcome.cost {
            outcome = again;
        }
    }
    // The stabilization stage's own evaluations (of the spectral abscissa)
    // count with the cost evaluations.
    outcome.evaluations = problem.evaluations() + summary.evaluations;
    *stabilization = Some(summary);
    Ok(outcome)
}

/// The search problem over `plants`, with the nonlinear screen when required.
pub(super) fn new_problem<'a>(
    st: &'a dyn Structure,
    plants: &'a [PlantMember],
    req: &'a Requirements,
    objective: Objective,
    nonlinear: &Option<(plant::FlexibleJoint, crate::spec::NonlinearAcceptance)>,
) -> SearchProblem<'a> {
    let p = SearchProblem::new(st, plants, req, objective);
    match nonlinear {
        Some((fj, acc)) => p.with_nonlinear(fj.clone(), acc.clone()),
        None => p,
    }
}

/// True when model `m` sits at point `pt` of the box (to 1e-9 of each interval's width).
fn same_point(b: &UncertaintyBox, m: &Model, pt: &ParamPoint) -> bool {
    let Some(at) = &m.point else { return false };
    pt.values.iter().all(|&(p, v)| {
        let Some(mv) = at.get(p) else { return false };
        let w = b
            .dims
            .iter()
            .find(|d| d.param == p)
            .map_or(1.0, |d| (d.interval.to - d.interval.from).max(1e-300));
        (mv - v).abs() <= 1e-9 * w
    })
}

/// The convex (clarabel) PID design as a warm start, for structures with a
/// PID form ([`Structure::has_pid_form`]: `pid2`, `pid2z`, or a series that
/// starts with one); also its own certification summary.
fn convex_warm_start(
    file: &DesignFile,
    st: &dyn Structure,
    members: &[PlantMember],
    seed: Option<&[f64]>,
) -> (Vec<Vec<f64>>, Option<ConvexSummary>) {
    let Ok(tfs) = members.iter().map(PlantMember::controlled).collect::<Result<Vec<_>, _>>() else {
        return (Vec::new(), None);
    };
    let plants = tfs.as_slice();
    let req = &file.requirements;
    let objective = file.design.objective;
    let mut warm: Vec<Vec<f64>> = Vec::new();
    let mut convex_summary = None;
    if file.design.convex_warm_start && st.has_pid_form() {
        let t0 = Instant::now();
        if plants.len() > MAX_CONVEX_MODELS {
            let summary = ConvexSummary {
                parameters: vec![],
                certified: false,
                worst_objective: None,
                wall_time_s: 0.0,
                error: Some(format!(
                    "skipped: {} models exceed the convex path's limit of {MAX_CONVEX_MODELS}",
                    plants.len()
                )),
            };
            return (warm, Some(summary));
        }
        let defaults = convex::ConvexPidSettings::default();
        let cs = convex::ConvexPidSettings {
            gm_db: Some(req.gain_margin_db),
            pm_deg: Some(req.phase_margin_deg),
            // With a sensitivity bound of its own, the design's; T is then
            // left to the exact checks.
            ms_max: req.max_ms.unwrap_or(defaults.ms_max),
            mt_max: if req.max_ms.is_some() { f64::INFINITY } else { defaults.mt_max },
            // |C(jω)| → Kd·ωf²/ω above the filter: the noise bound at its band's start.
            max_noise_gain: match (req.max_noise_gain, req.noise_band_from_rad_s) {
                (Some(n), Some(w)) => Some(n * w),
                _ => None,
            },
            // A warm start for the local search, which refines it exactly:
            // Ki to 1e-4 relative is plenty, and costs a third of the solves.
            tol: 1e-4,
            ..defaults
        };
        // The swarm's best as (Kp, Ki, Kd, ωf, ζf), when it stabilizes every scenario.
        let seeded = seed.and_then(|p| {
            let pid = st.pid_gains(p)?;
            let c = st.transfer_function(p).ok()?;
            let stable = plants.iter().all(|g| {
                plant::closed_loop_stability(&c.series(g)).is_ok_and(|s| s == plant::Stability::Stable)
            });
            stable.then_some(pid)
        });
        let attempt = match seeded {
            // From a stabilizing start the forbidden GM/PM disks are left out:
            // on the undamped arm the loop's resonance circles sweep through
            // them at frequencies where no crossover is (the exact checks
            // pass, the disk rows cannot), so phase 1 stalls. Ms (and the
            // noise bound) stay; the local search enforces GM/PM exactly.
            Some(pid) => {
                let cs = convex::ConvexPidSettings { gm_db: None, pm_deg: None, ..cs.clone() };
                convex::design_pid_fixed_filter(plants, pid.wf_rad_s, pid.zf, [pid.kp, pid.ki, pid.kd], &cs)
            }
            None => {
                // A reduced filter grid (the convex path's own default has 24
                // filters): as a warm start, speed matters more than the last bit of Ki.
                let wfs = match convex::default_filter_grid(plants) {
                    Ok((w, _)) => w,
                    Err(_) => return (warm, None),
                };
                let wfs: Vec<f64> = wfs.iter().skip(1).take(4).copied().collect();
                convex::design_pid_convex_over(plants, &wfs, &[0.3, 0.7], &cs)
            }
        };
        match attempt {
            Ok(r) => {
                let pid = PidGains { kp: r.kp, ki: r.ki, kd: r.kd, wf_rad_s: r.wf_rad_s, zf: r.zf };
                let Some(full) = st.pid_warm_start(&pid) else { return (warm, None) };
                let (certified, worst) = match st.controller(&full) {
                    Ok(c) => match evaluate::certify_members(&c, members, req, objective) {
                        Ok(cert) => (cert.certified, worst_objective(&cert, objective)),
                        Err(_) => (false, None),
                    },
                    Err(_) => (false, None),
                };
                warm.push(full);
                convex_summary = Some(ConvexSummary {
                    parameters: pid
                        .named()
                        .into_iter()
                        .map(|(name, value, unit)| NamedValue { name, value, unit: unit.to_string() })
                        .collect(),
                    certified,
                    worst_objective: worst,
                    wall_time_s: t0.elapsed().as_secs_f64(),
                    error: None,
                });
            }
            Err(e) => {
                convex_summary = Some(ConvexSummary {
                    parameters: vec![],
                    certified: false,
                    worst_objective: None,
                    wall_time_s: t0.elapsed().as_secs_f64(),
                    error: Some(e.to_string()),
                });
            }
        }
    }

    (warm, convex_summary)
}
