//! Nonconvex search over a compensator structure's parameters: several
//! independently seeded particle swarms (argmin) over the box of
//! log/linear-scaled bounds, then Nelder–Mead refinement (argmin) from each
//! swarm's best, from any warm starts and from the structure's initial guess
//! (each with its [`Structure::start_variants`]), restarted with fresh
//! simplices while that improves, then a few seeded basin hops from the best
//! point. The cost is the worst-case objective over the model set when every
//! requirement holds with its [`search_interior`] to spare, else a penalty:
//! above all the number of models whose
//! closed loop (or sampled loop) is unstable, then the sum over all models of
//! every requirement's normalized violation, then (when the nonlinear arm is
//! screened) the screen's violation — all computed by
//! [`crate::evaluate`] with the exact kernels, so the optimizer never scores a
//! loop on a grid.

use crate::error::InputError;
use crate::evaluate::{self, Mode};
use crate::family::PlantMember;
use crate::spec::{Objective, Requirements};
use crate::structure::{ParamSpec, Structure};
use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};

mod stabilize;
pub use stabilize::{stabilize, Stabilization, REQUIRED_DECAY};

/// Settings of the global + local search, defaults in one place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchSettings {
    /// Seed of the particle swarm's random generator (same seed, same design).
    pub seed: u64,
    /// Number of particles.
    pub particles: usize,
    /// Particle-swarm iterations.
    pub iterations: usize,
    /// Nelder–Mead iterations per local refinement.
    pub local_iterations: usize,
    /// Number of distinct swarm points refined locally (each swarm's best first).
    pub local_starts: usize,
    /// Evaluate particles on all cores (rayon).
    pub parallel: bool,
    /// Independent swarms the `particles` are split over, each with its own
    /// seed derived from `seed` (1 = one swarm of all particles). Several small
    /// swarms explore several basins instead of collapsing onto one.
    pub swarms: usize,
    /// Nelder–Mead restarts from its own result with a fresh simplex, while a
    /// restart still improves the cost (Nelder–Mead stalls on this landscape).
    pub local_restarts: usize,
    /// How many of the best (distinct) local results get those restarts.
    pub restart_best: usize,
    /// Basin hops after the local stage: Nelder–Mead from seeded random
    /// perturbations (σ = `hop_size` in the unit box) of the best point, two
    /// at a time (in parallel), accepting a hop that lowers the cost.
    pub hops: usize,
    /// Standard deviation of a hop in unit-box coordinates.
    pub hop_size: f64,
    /// Restarts of the whole search (global, local and box stages) from the
    /// seeds `seed + 1`, `seed + 2`, … while the best design still fails a
    /// requirement on its scenarios or in the box, each from the initial
    /// scenarios; the better design is kept (0: none; a design that meets
    /// its requirements never restarts).
    #[serde(skip_serializing_if = "is_zero")]
    pub restarts: usize,
}

/// Whether a count is 0 (serde: a setting or statistic left out when 0).
pub(crate) fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            seed: 1,
            particles: 40,
            iterations: 60,
            local_iterations: 400,
            local_starts: 3,
            parallel: true,
            swarms: 4,
            local_restarts: 3,
            restart_best: 5,
            hops: 4,
            hop_size: 0.06,
            restarts: 0,
        }
    }
}

/// Bounds [`SearchSettings::validate`] holds the settings to, inclusive. The
/// upper bounds keep a search finite and its memory small: at most
/// [`MAX_SWARM_EVALUATIONS`] particle evaluations per swarm stage, each
/// setting well above what any design needs (the defaults are 40 particles,
/// 60 iterations, 400 local iterations).
pub const SEARCH_BOUNDS: &[(&str, f64, f64)] = &[
    ("particles", 1.0, 10_000.0),
    ("iterations", 1.0, 100_000.0),
    ("local_iterations", 0.0, 100_000.0),
    ("local_starts", 0.0, 1_000.0),
    ("swarms", 1.0, 1_000.0),
    ("local_restarts", 0.0, 1_000.0),
    ("restart_best", 0.0, 1_000.0),
    ("hops", 0.0, 10_000.0),
    ("restarts", 0.0, 100.0),
];

/// Upper bound of `particles × iterations` (particle evaluations of the
/// global stage, per model).
pub const MAX_SWARM_EVALUATIONS: f64 = 10_000_000.0;

impl SearchSettings {
    /// Checks every setting against its bounds ([`SEARCH_BOUNDS`];
    /// `hop_size` finite in (0, 1], the unit box's scale; `swarms ≤
    /// particles`; `particles × iterations ≤` [`MAX_SWARM_EVALUATIONS`]).
    /// The error is one line naming the field (`search.<name>`) and its
    /// value, with the bound it breaks.
    pub fn validate(&self) -> Result<(), InputError> {
        let values = [
            self.particles,
            self.iterations,
            self.local_iterations,
            self.local_starts,
            self.swarms,
            self.local_restarts,
            self.restart_best,
            self.hops,
            self.restarts,
        ];
        for (&(name, lo, hi), &v) in SEARCH_BOUNDS.iter().zip(values.iter()) {
            let x = v as f64;
            if !(x >= lo && x <= hi) {
                return Err(InputError::field(
                    format!("search.{name}"),
                    format!("value {v} is out of range (must be from {lo} to {hi})"),
                ));
            }
        }
        if !(self.hop_size.is_finite() && self.hop_size > 0.0 && self.hop_size <= 1.0) {
            return Err(InputError::invalid(
                "search.hop_size",
                self.hop_size,
                "must be a finite number in (0, 1], a standard deviation in the unit box",
            ));
        }
        if self.swarms > self.particles {
            return Err(InputError::invalid(
                "search.swarms",
                self.swarms,
                &format!("must be at most search.particles = {}", self.particles),
            ));
        }
        let evals = self.particles as f64 * self.iterations as f64;
        if evals > MAX_SWARM_EVALUATIONS {
            return Err(InputError::field(
                "search.iterations",
                format!(
                    "value {} is too large with search.particles = {} ({evals:e} particle evaluations; at most {MAX_SWARM_EVALUATIONS:e})",
                    self.iterations, self.particles
                ),
            ));
        }
        Ok(())
    }
}

/// Cost value of a candidate that meets every requirement on every model: the
/// worst-case objective. Infeasible candidates cost at least this much.
pub const INFEASIBLE_BASE: f64 = 1e3;

/// The search problem: one structure, a model set, requirements, objective.
pub struct SearchProblem<'a> {
    /// The compensator structure.
    pub structure: &'a dyn Structure,
    /// The plants the design must hold for (each with its disturbance path).
    pub plants: &'a [PlantMember],
    /// Requirements on every plant.
    pub requirements: &'a Requirements,
    /// What to minimize (worst case over plants).
    pub objective: Objective,
    specs: Vec<ParamSpec>,
    /// The plants prepared once for every evaluation (None: preparation failed).
    prepared: Vec<Option<evaluate::PreparedPlant>>,
    evaluations: AtomicUsize,
    /// Longest closed-loop step examined per candidate, seconds: 200 time
    /// units of the nominal plant's characteristic frequency (≈ 9.4 s for the
    /// paper's arm, whose good designs settle in 0.3–3 s).
    horizon_cap_s: f64,
    /// The nominal plant's characteristic frequency, rad/s (the scale of the
    /// stabilization measure, [`stabilize`]).
    w_ref_rad_s: f64,
    /// The nonlinear acceptance screened on candidates that meet every
    /// linear requirement ([`crate::nonlinear::screen_nonlinear`]).
    nonlinear: Option<(plant::FlexibleJoint, crate::spec::NonlinearAcceptance)>,
}

impl<'a> SearchProblem<'a> {
    /// New problem.
    pub fn new(
        structure: &'a dyn Structure,
        plants: &'a [PlantMember],
        requirements: &'a Requirements,
        objective: Objective,
    ) -> Self {
        let w_ref_rad_s = plants
            .first()
            .and_then(|m| m.controlled().ok()?.poles().ok())
            .map(|p| plant::characteristic_frequency(&p))
            .filter(|w| w.is_finite() && *w > 0.0)
            .unwrap_or(0.2);
        SearchProblem {
            specs: structure.params(),
            prepared: plants
                .iter()
                .map(|m| evaluate::PreparedPlant::from_member(m, requirements).ok())
                .collect(),
            structure,
            plants,
            requirements,
            objective,
            evaluations: AtomicUsize::new(0),
            horizon_cap_s: plants
                .first()
                .and_then(|m| m.controlled().ok()?.poles().ok())
                .map(|p| 200.0 / plant::characteristic_frequency(&p))
                .unwrap_or(1e3),
            w_ref_rad_s,
            nonlinear: None,
        }
    }

    /// Screen the nonlinear acceptance `acc` on the arm `base` for candidates
    /// that meet every linear requirement (a lazy constraint: only feasible
    /// candidates pay for the simulations).
    pub fn with_nonlinear(
        mut self,
        base: plant::FlexibleJoint,
        acc: crate::spec::NonlinearAcceptance,
    ) -> Self {
        self.nonlinear = Some((base, acc));
        self
    }

    /// Number of cost evaluations so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// Map unit-box coordinates to physical parameters (log or linear per parameter).
    pub fn to_params(&self, u: &[f64]) -> Vec<f64> {
        self.specs
            .iter()
            .zip(u)
            .map(|(s, &ui)| {
                let t = ui.clamp(0.0, 1.0);
                if s.log_scale {
                    (s.lower.ln() + t * (s.upper.ln() - s.lower.ln())).exp()
                } else {
                    s.lower + t * (s.upper - s.lower)
                }
            })
            .collect()
    }

    /// Map physical parameters to unit-box coordinates.
    pub fn to_unit(&self, p: &[f64]) -> Vec<f64> {
        self.specs
            .iter()
            .zip(p)
            .map(|(s, &pi)| {
                let t = if s.log_scale {
                    (pi.ln() - s.lower.ln()) / (s.upper.ln() - s.lower.ln())
                } else {
                    (pi - s.lower) / (s.upper - s.lower)
                };
                t.clamp(0.0, 1.0)
            })
            .collect()
    }

    /// Cost of physical parameters `p` (see the module doc).
    pub fn cost_of_params(&self, p: &[f64]) -> f64 {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let c = match self.structure.controller(p) {
            Ok(c) => c,
            Err(_) => return 10.0 * INFEASIBLE_BASE,
        };
        // Every model is evaluated ([`Mode::Graded`]): an unstable model
        // counts most, then the sum of every violated requirement's
        // normalized violation over all models, so the search is graded on
        // all of them at once; a candidate meeting everything costs its
        // worst-case objective.
        let mut unstable = 0usize;
        let mut instability = 0.0;
        let mut violation = 0.0;
        let mut worst: f64 = 0.0;
        let mut undefined = false;
        for pg in self.prepared.iter() {
            let Some(pg) = pg else { return 10.0 * INFEASIBLE_BASE };
            let ev = match evaluate::evaluate_controller(
                &c,
                pg,
                self.requirements,
                self.objective,
                Mode::Graded,
                Some(self.horizon_cap_s),
            ) {
                Ok(ev) => ev,
                Err(_) => return 10.0 * INFEASIBLE_BASE,
            };
            let stab = ev.checks.iter().filter(|c| {
                !c.pass && (c.requirement == "closed_loop_stable" || c.requirement == "sampled_stable")
            });
            let mut this_unstable = false;
            for ck in stab {
                this_unstable = true;
                instability += ck.violation.min(10.0);
            }
            if this_unstable {
                unstable += 1;
                continue;
            }
            if !ev.checks.iter().all(|c| c.pass) {
                violation += ev.total_violation().min(50.0);
                continue;
            }
            let short = interior_shortfall(&ev.checks);
            if short > 0.0 {
                violation += short;
                continue;
            }
            match ev.objective(self.objective) {
                Some(v) if v.is_finite() => worst = worst.max(v),
                // Settles after the search horizon: score it by the exact upper
                // bound on its settling time (no band exit after it), which keeps
                // the landscape graded without simulating the long response.
                _ if ev.settling_upper_bound_s.is_some() && self.objective == Objective::SettlingTime => {
                    worst = worst.max(ev.settling_upper_bound_s.unwrap_or(f64::INFINITY))
                }
                _ => undefined = true,
            }
        }
        if unstable > 0 {
            return 2.0 * INFEASIBLE_BASE + 100.0 * unstable as f64 + instability;
        }
        if violation > 0.0 {
            return INFEASIBLE_BASE + 10.0 * violation.min(90.0);
        }
        if undefined {
            return INFEASIBLE_BASE;
        }
        if let Some((base, acc)) = &self.nonlinear {
            let v = crate::nonlinear::screen_nonlinear(&c, base, acc);
            // Below every linear violation (≥ INFEASIBLE_BASE), above every
            // design that meets everything: the polish that screens the arm
            // never trades a linear requirement for the nonlinear one.
            if v > 0.0 {
                return 0.5 * INFEASIBLE_BASE + 10.0 * v.min(45.0);
            }
        }
        worst
    }
}

/// How far inside each continuous bound the search keeps a design, as a
/// normalized distance ([`evaluate::Check::margin`]): 5e-4 is 0.01 dB of a
/// 20 dB gain margin, 0.02° of a 40° phase margin, 4 ms of an 8 s settling
/// bound. The optimum of the search sits on some bounds, and over a
/// continuous box the worst case between the scenarios is then a hair worse
/// than on them (e.g. 19.99999996 dB); keeping this interior lets the final
/// certification, which is exact, confirm the design the search found.
pub const SEARCH_INTERIOR: f64 = 5e-4;

/// The interior kept for the disturbance settling time, normalized: 0.5 %
/// (40 ms of an 8 s bound). This metric is not continuous in the plant
/// parameters — it jumps where a peak of the decaying tail crosses the 1 %
/// band — so between two scenarios it rises above both by more than the
/// others do (the box search finds such a peak 0.05–0.3 % above the
/// scenarios' worst on the arm's light end), and a design sitting on its
/// bound at the scenarios fails the box.
pub const SETTLING_INTERIOR: f64 = 5e-3;

/// The interior the search keeps inside `requirement`'s bound
/// ([`SEARCH_INTERIOR`], or [`SETTLING_INTERIOR`] for the disturbance
/// settling time).
pub fn search_interior(requirement: &str) -> f64 {
    match requirement {
        "max_disturbance_settling_s" => SETTLING_INTERIOR,
        _ => SEARCH_INTERIOR,
    }
}

/// Sum over the passing continuous checks (those with a value; not the
/// stability and steady-state checks, which are exact yes/no) of how far each
/// is short of its [`search_interior`] inside its bound.
fn interior_shortfall(checks: &[evaluate::Check]) -> f64 {
    checks
        .iter()
        .filter(|c| c.pass && c.achieved.is_some())
        .filter(|c| {
            !matches!(c.requirement, "closed_loop_stable" | "sampled_stable" | "zero_steady_state_error")
        })
        .map(|c| (c.margin + search_interior(c.requirement)).max(0.0))
        .sum()
}

/// One swarm's distinct best points: (unit-box coordinates, cost).
type SwarmBests = Vec<(Vec<f64>, f64)>;

/// argmin's executor owns its problem; this borrows ours.
/// A cost in unit-box coordinates, for argmin's solvers.
struct Cost<'f>(&'f (dyn Fn(&[f64]) -> f64 + Sync));

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Self::Param) -> Result<f64, ArgminError> {
        Ok((self.0)(u))
    }

    fn parallelize(&self) -> bool {
        true
    }
}

impl SearchProblem<'_> {
    /// Cost in unit-box coordinates.
    pub fn unit_cost(&self, u: &[f64]) -> f64 {
        // Outside the box (Nelder–Mead can step out): clamp and add a distance penalty.
        let out: f64 = u.iter().map(|&x| (x - x.clamp(0.0, 1.0)).abs()).sum();
        let p = self.to_params(u);
        self.cost_of_params(&p) + 100.0 * out
    }
}

/// Outcome of a search.
#[derive(Debug, Clone)]
pub struct SearchOutcome {
    /// Best physical parameters found.
    pub params: Vec<f64>,
    /// Their cost (worst-case objective when below [`INFEASIBLE_BASE`]).
    pub cost: f64,
    /// Cost evaluations used.
    pub evaluations: usize,
    /// Which start produced the best result.
    pub best_start: StartKind,
}

/// Where a start of the local stage came from; serialized and shown as
/// "swarm", "warm start" or "initial guess".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum StartKind {
    /// A point of the particle swarms.
    #[serde(rename = "swarm")]
    Swarm,
    /// A warm start, e.g. the convex PID design.
    #[serde(rename = "warm start")]
    WarmStart,
    /// The structure's initial guess.
    #[serde(rename = "initial guess")]
    InitialGuess,
    /// No search: the controller was given (`flexloop evaluate`).
    #[serde(rename = "given")]
    Given,
}

impl std::fmt::Display for StartKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StartKind::Swarm => "swarm",
            StartKind::WarmStart => "warm start",
            StartKind::InitialGuess => "initial guess",
            StartKind::Given => "given",
        })
    }
}

/// Run the swarm then the local refinements. `warm_starts` are physical
/// parameter vectors (e.g. from the convex path) refined as extra starts.
pub fn search(
    problem: &SearchProblem,
    settings: &SearchSettings,
    warm_starts: &[Vec<f64>],
) -> Result<SearchOutcome, String> {
    let mut starts = global_stage(problem, settings)?;
    starts.extend(extra_starts(problem, warm_starts, true));
    local_stage(problem, settings, starts)
}

/// A start for the local stage: unit-box coordinates and where it came from.
pub type Start = (Vec<f64>, StartKind);

/// Seed of swarm `j` of `seed` (splitmix64 of both, so neighbouring seeds
/// and swarms get unrelated streams).
fn swarm_seed(seed: u64, j: usize) -> u64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(j as u64 + 1);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One seeded swarm: its best point and final population (position, cost).
fn run_swarm(
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
    dim: usize,
    particles: usize,
    iterations: usize,
    seed: u64,
) -> Result<Vec<(Vec<f64>, f64)>, String> {
    let rng = rand::rngs::StdRng::seed_from_u64(seed);
    let pso = ParticleSwarm::new((vec![0.0; dim], vec![1.0; dim]), particles.max(4)).with_rng_generator(rng);
    // argmin evaluates the particles of an iteration in parallel (rayon).
    let res = Executor::new(Cost(cost), pso)
        .configure(|s| s.max_iters(iterations as u64))
        .run()
        .map_err(|e| format!("particle swarm failed: {e}"))?;
    let state = res.state();
    let mut out: Vec<(Vec<f64>, f64)> = Vec::new();
    if let Some(b) = state.get_best_param() {
        out.push((b.position.clone(), b.cost));
    }
    if let Some(pop) = state.get_population() {
        let mut pop: Vec<(Vec<f64>, f64)> = pop.iter().map(|p| (p.position.to_vec(), p.cost)).collect();
        pop.sort_by(|a, b| a.1.total_cmp(&b.1));
        out.extend(pop);
    }
    Ok(out)
}

/// The seeded particle swarms (`swarms` independent ones sharing the
/// `particles`); returns up to `local_starts` distinct good points in
/// unit-box coordinates: first each swarm's best (best swarm first), then the
/// best remaining particles of all swarms, skipping points within 0.05 of one
/// already taken.
pub fn global_stage(problem: &SearchProblem, settings: &SearchSettings) -> Result<Vec<Start>, String> {
    use rayon::prelude::*;
    let swarms = settings.swarms.max(1);
    let per_swarm = (settings.particles / swarms).max(4);
    let runs: Vec<Result<SwarmBests, String>> = (0..swarms)
        .into_par_iter()
        .map(|j| {
            // One swarm keeps the historical seed so swarms = 1 reproduces old designs.
            let seed = if swarms == 1 { settings.seed } else { swarm_seed(settings.seed, j) };
            run_swarm(&|u| problem.unit_cost(u), problem.specs.len(), per_swarm, settings.iterations, seed)
        })
        .collect();
    let mut runs: Vec<Vec<(Vec<f64>, f64)>> = runs.into_iter().collect::<Result<_, _>>()?;
    // Best swarm first (stable sort: ties keep swarm order).
    runs.sort_by(|a, b| {
        let ca = a.first().map_or(f64::INFINITY, |x| x.1);
        let cb = b.first().map_or(f64::INFINITY, |x| x.1);
        ca.total_cmp(&cb)
    });
    let want = settings.local_starts.max(1);
    let mut starts: Vec<Start> = Vec::new();
    let push = |starts: &mut Vec<Start>, pos: &Vec<f64>| {
        if starts.len() < want && starts.iter().all(|(s, _)| dist(s, pos) > 0.05) {
            starts.push((pos.clone(), StartKind::Swarm));
        }
    };
    for r in &runs {
        if let Some((b, _)) = r.first() {
            push(&mut starts, b);
        }
    }
    let mut rest: Vec<&(Vec<f64>, f64)> = runs.iter().flat_map(|r| r.iter().skip(1)).collect();
    rest.sort_by(|a, b| a.1.total_cmp(&b.1));
    for (pos, _) in rest {
        push(&mut starts, pos);
    }
    Ok(starts)
}

/// Warm starts (physical parameters) and the structure's initial guess as
/// starts; with `variants`, each followed by its
/// [`Structure::start_variants`] (the first local stage explores them; a box
/// round, which restarts from a design, only when that design fails).
pub fn extra_starts(problem: &SearchProblem, warm_starts: &[Vec<f64>], variants: bool) -> Vec<Start> {
    let mut v: Vec<Start> = Vec::new();
    let bases = warm_starts
        .iter()
        .map(|w| (w.clone(), StartKind::WarmStart))
        .chain(std::iter::once((problem.structure.initial_guess(), StartKind::InitialGuess)));
    for (p, kind) in bases {
        v.push((problem.to_unit(&p), kind));
        if variants {
            v.extend(problem.structure.start_variants(&p).iter().map(|q| (problem.to_unit(q), kind)));
        }
    }
    v
}

/// Nelder–Mead from every start, in parallel; then the budget goes where it
/// pays: the `restart_best` best results (distinct, ≥ 0.05 apart) are
/// restarted with fresh simplices while that still improves them (at most
/// `local_restarts` times). The best result wins (ties go to the earlier
/// start, so the outcome does not depend on thread timing).
pub fn local_stage(
    problem: &SearchProblem,
    settings: &SearchSettings,
    starts: Vec<Start>,
) -> Result<SearchOutcome, String> {
    use rayon::prelude::*;
    let first: Vec<Result<(Vec<f64>, f64), String>> =
        starts.par_iter().map(|(u0, _)| nelder_mead(problem, u0, settings.local_iterations)).collect();
    let mut results: Vec<(Vec<f64>, f64, StartKind)> = Vec::new();
    for (r, (_, label)) in first.into_iter().zip(starts) {
        let (u, c) = r?;
        results.push((u, c, label));
    }
    if settings.local_restarts > 0 {
        // Indices of the best distinct results (stable: ties keep start order).
        let mut order: Vec<usize> = (0..results.len()).collect();
        order.sort_by(|&i, &j| results[i].1.total_cmp(&results[j].1));
        let mut chosen: Vec<usize> = Vec::new();
        for i in order {
            if chosen.len() >= settings.restart_best.max(1) {
                break;
            }
            if chosen.iter().all(|&j| dist(&results[i].0, &results[j].0) > 0.05) {
                chosen.push(i);
            }
        }
        let refined: Vec<Result<(Vec<f64>, f64), String>> = chosen
            .par_iter()
            .map(|&i| restart_loop(problem, &results[i].0, results[i].1, settings))
            .collect();
        for (r, &i) in refined.into_iter().zip(&chosen) {
            let (u, c) = r?;
            results[i].0 = u;
            results[i].1 = c;
        }
    }
    let mut best: Option<(Vec<f64>, f64, StartKind)> = None;
    for (u, c, label) in results {
        if best.as_ref().is_none_or(|b| c < b.1) {
            best = Some((u, c, label));
        }
    }
    let (mut u, mut cost, label) = best.ok_or("no start")?;
    // Basin hopping: perturbations drawn in a fixed order from a generator
    // seeded by `seed`, refined in parallel, accepted in order.
    let mut rng = rand::rngs::StdRng::seed_from_u64(swarm_seed(settings.seed, usize::MAX / 2));
    let mut left = settings.hops;
    while left > 0 {
        let n = left.min(2);
        left -= n;
        let trials: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                u.iter().map(|&x| (x + settings.hop_size * gaussian(&mut rng)).clamp(0.0, 1.0)).collect()
            })
            .collect();
        let hopped: Vec<Result<(Vec<f64>, f64), String>> =
            trials.par_iter().map(|t| nelder_mead(problem, t, settings.local_iterations)).collect();
        for r in hopped {
            let (u2, c2) = r?;
            if c2 < cost {
                u = u2;
                cost = c2;
            }
        }
    }
    Ok(SearchOutcome {
        params: problem.to_params(&u),
        cost,
        evaluations: problem.evaluations(),
        best_start: label,
    })
}

/// A standard normal draw (Box–Muller), from the seeded generator only.
fn gaussian(rng: &mut rand::rngs::StdRng) -> f64 {
    use rand::Rng;
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// Nelder–Mead again from `(u, c)` with a fresh simplex, up to
/// `local_restarts` times, stopping at the first restart that does not lower
/// the cost by more than 1e-9 relative.
fn restart_loop(
    problem: &SearchProblem,
    u: &[f64],
    c: f64,
    settings: &SearchSettings,
) -> Result<(Vec<f64>, f64), String> {
    let (mut u, mut c) = (u.to_vec(), c);
    for _ in 0..settings.local_restarts {
        let (u2, c2) = nelder_mead(problem, &u, settings.local_iterations)?;
        let improved = c2 < c - 1e-9 * c.abs().max(1.0);
        if c2 < c {
            u = u2;
            c = c2;
        }
        if !improved {
            break;
        }
    }
    Ok((u, c))
}

/// Nelder–Mead on the problem's cost from `u0` ([`nelder_mead_on`]).
fn nelder_mead(problem: &SearchProblem, u0: &[f64], iters: usize) -> Result<(Vec<f64>, f64), String> {
    nelder_mead_on(&|u| problem.unit_cost(u), u0, iters)
}

/// Nelder–Mead on `cost` from `u0` with an initial simplex of size 0.05 in
/// the unit box; the result clamped into the box and its cost there.
fn nelder_mead_on(
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
    u0: &[f64],
    iters: usize,
) -> Result<(Vec<f64>, f64), String> {
    let mut simplex = vec![u0.to_vec()];
    for i in 0..u0.len() {
        let mut v = u0.to_vec();
        v[i] = if v[i] > 0.5 { v[i] - 0.05 } else { v[i] + 0.05 };
        simplex.push(v);
    }
    let nm = NelderMead::new(simplex).with_sd_tolerance(1e-6).map_err(|e| e.to_string())?;
    let res = Executor::new(Cost(cost), nm)
        .configure(|s| s.max_iters(iters as u64))
        .run()
        .map_err(|e| format!("Nelder–Mead failed: {e}"))?;
    let st = res.state();
    let u = st.get_best_param().cloned().unwrap_or_else(|| u0.to_vec());
    let u: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
    let c = cost(&u);
    Ok((u, c))
}

#[cfg(test)]
mod validate_tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(SearchSettings::default().validate(), Ok(()));
    }

    #[test]
    fn every_bad_setting_is_named_with_its_value() {
        let base = SearchSettings::default();
        let cases: Vec<(SearchSettings, &str)> = vec![
            (
                SearchSettings { particles: 1_000_000_000_000, ..base.clone() },
                "search.particles: value 1000000000000",
            ),
            (SearchSettings { particles: 0, ..base.clone() }, "search.particles: value 0"),
            (
                SearchSettings { swarms: 1_000_000_000_000, ..base.clone() },
                "search.swarms: value 1000000000000",
            ),
            (SearchSettings { swarms: 0, ..base.clone() }, "search.swarms: value 0"),
            (
                SearchSettings { iterations: 100_000_000_000, ..base.clone() },
                "search.iterations: value 100000000000",
            ),
            (SearchSettings { hops: 1_000_000_000, ..base.clone() }, "search.hops: value 1000000000"),
            (SearchSettings { local_iterations: 1 << 40, ..base.clone() }, "search.local_iterations"),
            (SearchSettings { hop_size: f64::NAN, ..base.clone() }, "search.hop_size: value NaN"),
            (SearchSettings { hop_size: 0.0, ..base.clone() }, "search.hop_size: value 0"),
            (SearchSettings { hop_size: f64::INFINITY, ..base.clone() }, "search.hop_size: value inf"),
            (SearchSettings { swarms: 50, particles: 40, ..base.clone() }, "search.swarms: value 50"),
            (
                SearchSettings { particles: 10_000, iterations: 100_000, ..base.clone() },
                "search.iterations: value 100000 is too large",
            ),
        ];
        for (s, want) in cases {
            let e = s.validate().unwrap_err().to_string();
            assert!(e.starts_with(want), "{e:?} should start with {want:?}");
            assert!(!e.contains('\n'));
        }
    }
}
