//! The design pipeline: model set → structure scaled to the plant → optional
//! convex warm start → global + local search on the scenarios → rounds that
//! search the uncertainty box for each requirement's worst point, add it as a
//! scenario and re-solve → when the nonlinear arm is screened and fails, a
//! polish with the screen in the cost, the box searched again after each
//! → final certification (every scenario, the box on a finer grid, the
//! nonlinear arm) → result.

use crate::box_search::{self, BoxCheck};
use crate::config::DesignFile;
use crate::convex;
use crate::error::InputError;
use crate::evaluate::{self, Certification};
use crate::family::PlantMember;
use crate::model_set::{BoxPlant, Model, ParamPoint, PlantSpec, UncertaintyBox};
use crate::nonlinear::{self, NonlinearCheck};
use crate::optimize::{self, SearchProblem, SearchSettings};
use crate::spec::{Objective, Requirements};
use crate::structure::{self, PidGains, Scale, Structure};
use plant::TransferFunction;
use serde::Serialize;
use std::time::Instant;

mod bounds;
pub use bounds::{at_bound_warnings, is_at_bound_warning};

/// Most models a design runs on (the search evaluates every candidate on each;
/// time grows linearly with the count, memory stays below a few MB per model).
pub const MAX_DESIGN_MODELS: usize = 200;

/// Most models the convex warm start takes (its SOCP grows with models ×
/// frequencies × filters); above it the warm start is skipped, saying why.
pub const MAX_CONVEX_MODELS: usize = 24;

pub use crate::result_file::{
    ControllerCoefficients, ConvexSummary, NamedValue, OptimizerStats, ResultSchema, RoundSummary, Sections,
};

/// One model's evaluation in a result.
#[derive(Debug, Clone, Serialize)]
pub struct ModelResult {
    /// Label, e.g. "k=31".
    pub label: String,
    /// Stiffness, N·m/rad (flexible-joint models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// The plant's transfer function.
    pub plant: crate::model_set::TfSpec,
    /// Every physical parameter of a flexible-joint model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physical: Option<plant::FlexibleJoint>,
    /// Operating angle of its linearization, rad (flexible-joint models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operating_angle_rad: Option<f64>,
    /// Every parameter's value, by name (models of a parametric plant).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<std::collections::BTreeMap<String, f64>>,
    /// The numerator of the disturbance's path to the output over the
    /// plant's denominator, `y/d = disturbance_num/plant.den`, descending
    /// powers of s (absent: the disturbance enters at the plant input,
    /// `y/d = plant.num/plant.den`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disturbance_num: Option<Vec<f64>>,
    /// Everything measured with the controller in the loop.
    #[serde(flatten)]
    pub evaluation: evaluate::ModelEvaluation,
}

/// The sections of the result as a design run writes them: the box, each
/// model's evaluation, and every evaluated section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written;

impl Sections for Written {
    type UncertaintyBox = Option<UncertaintyBox>;
    type Model = ModelResult;
    type Evaluated<T: std::fmt::Debug + Clone> = T;
}

/// Everything a design run produces; serialized as the result JSON (the
/// schema [`ResultSchema`], which [`crate::result_file::ResultFile`] reads back).
pub type DesignResult = ResultSchema<Written>;

pub use crate::error::DesignError;

/// Run the whole design described by `file`.
pub fn run(file: &DesignFile) -> Result<DesignResult, DesignError> {
    run_with_progress(file, &|_| {})
}

/// [`run`], calling `progress` with a one-line description at the start of
/// each stage (global search, convex warm start, local search, each box
/// round, the nonlinear polish, the final certification), with the cost
/// evaluations so far.
pub fn run_with_progress(
    file: &DesignFile,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<DesignResult, DesignError> {
    let start = Instant::now();
    let (models, st) = validated_inputs(file)?;
    let objective = file.design.objective;
    let req = &file.requirements;
    let bx = file.models.uncertainty_box(&file.plant)?;
    let plants: Vec<PlantMember> = models.iter().map(|m| m.member.clone()).collect();
    let nonlinear_screen = match (&req.nonlinear, &file.plant) {
        (Some(acc), PlantSpec::FlexibleJoint(fj)) => Some((fj.clone(), acc.clone())),
        _ => None,
    };

    // The convex path (a warm start) runs on one core while the swarm runs.
    // The nonlinear acceptance is screened only in the final polish below:
    // its simulations would dominate the cost of every feasible candidate.
    let problem = new_problem(st.as_ref(), &plants, req, objective, &None);
    // The convex path starts from the swarm's best point when that point
    // stabilizes every scenario (the convex-concave procedure needs a
    // stabilizing start); otherwise it searches its own start on a grid.
    let ss = &file.design.search;
    progress(&format!(
        "global search: {} scenarios, {} swarms of {} particles × {} iterations",
        plants.len(),
        ss.swarms,
        (ss.particles / ss.swarms.max(1)).max(4),
        ss.iterations
    ));
    let mut starts = optimize::global_stage(&problem, &file.design.search).map_err(DesignError::Search)?;
    progress(&format!("convex warm start (clarabel), {} evaluations so far", problem.evaluations()));
    let seed = starts.first().map(|(u, _)| problem.to_params(u));
    let (warm, convex_summary) = convex_warm_start(file, st.as_ref(), &plants, seed.as_deref());
    starts.extend(optimize::extra_starts(&problem, &warm, true));
    progress(&format!(
        "local search: Nelder–Mead from {} starts, {} evaluations so far",
        starts.len(),
        problem.evaluations()
    ));
    let mut stabilization = None;
    let outcome = stabilized_local(&problem, &file.design.search, starts, &mut stabilization, progress)?;
    let evaluations = outcome.evaluations;
    drop(problem);

    let mut stages = Stages {
        file,
        st: st.as_ref(),
        warm,
        models,
        plants,
        outcome,
        evaluations,
        rounds: Vec::new(),
        stabilization,
        progress,
    };
    let continuous = bx.as_ref().filter(|b| b.is_continuous());
    if let Some(b) = continuous {
        stages.box_rounds(b)?;
    }
    if let Some((fj, acc)) = &nonlinear_screen {
        stages.nonlinear_polish(fj, acc, continuous)?;
    }
    let Stages { models, plants, outcome, evaluations, rounds, stabilization, .. } = stages;

    progress(&format!(
        "final certification: {} scenarios, the box, the proof, the nonlinear arm ({evaluations} evaluations)",
        plants.len()
    ));
    let c = st.transfer_function(&outcome.params)?;
    let checked = final_certification(file, &c, &plants, &bx)?;
    let path = if outcome.best_start == optimize::StartKind::WarmStart {
        "clarabel SOCP (convex-concave PID, Hast et al. 2013) refined by argmin Nelder–Mead"
    } else {
        "argmin particle swarm + Nelder–Mead"
    };
    let stats = OptimizerStats {
        path: path.into(),
        best_start: outcome.best_start,
        evaluations,
        wall_time_s: start.elapsed().as_secs_f64(),
        cost: outcome.cost,
        settings: file.design.search.clone(),
        stabilization: stabilization.clone(),
    };
    let mut warnings = at_bound_warnings(st.as_ref(), &outcome.params);
    if let Some(s) = stabilization.as_ref().filter(|_| outcome.cost >= 2.0 * optimize::INFEASIBLE_BASE) {
        warnings.push(format!(
            "no {} controller was found that stabilizes every scenario: the stabilization stage refined {} starts \
             ({} evaluations of the worst closed-loop spectral abscissa); the best reached {} rad/s (stabilizing \
             needs ≤ {} rad/s) — try another structure or a higher order",
            st.name(),
            s.starts,
            s.evaluations,
            plant::fmt_g(s.best_abscissa_rad_s),
            plant::fmt_g(s.required_abscissa_rad_s)
        ));
    }
    let described = Described {
        structure: st.name(),
        formula: st.formula(),
        parameters: crate::result_file::parameter_section(
            st.as_ref(),
            &outcome.params,
            matches!(file.plant, PlantSpec::FlexibleJoint(_)),
        ),
        warnings,
    };
    Ok(build_result(file, described, &c, &models, checked.into_verdicts(bx, rounds), stats, convex_summary))
}

/// Structure name written for a controller given as coefficients
/// ([`evaluate_controller`]): it has no structure and no parameters.
pub const CUSTOM_STRUCTURE: &str = "transfer_function";

/// Evaluate a given controller `c` (e.g. a hand-made PID as coefficients)
/// over the models and the uncertainty box of `file`, checked exactly like
/// a design's final certification: every scenario, the box on the final
/// grid, the proof over an arm box, the nonlinear arm. The result has the
/// structure [`CUSTOM_STRUCTURE`] and no parameters (nothing to rebuild the
/// controller from but its coefficients); no search runs.
pub fn evaluate_controller(file: &DesignFile, c: &TransferFunction) -> Result<DesignResult, DesignError> {
    let start = Instant::now();
    c.require_proper("controller")?;
    let described = Described {
        structure: CUSTOM_STRUCTURE.into(),
        formula: format!("{c} (given as coefficients)"),
        parameters: Vec::new(),
        warnings: Vec::new(),
    };
    evaluate_given(file, c, described, start)
}

/// Evaluate the controller of catalog structure `structure` (a name or a
/// series `a+b`, as in a design file's `design.structure`) at the parameter
/// values `values`, each named by its symbol (`"Kp"`, `"notch.ωn"`) or its
/// ASCII name (`"kp"`, `"notch.wn_rad_s"`), every parameter once; checked
/// like [`evaluate_controller`]. The result names the structure and its
/// parameters, so it reads back as that structure. A value outside the
/// range `flexloop design` searches is accepted and noted in the result's
/// warnings.
pub fn evaluate_structure(
    file: &DesignFile,
    structure: &str,
    values: &[(String, f64)],
) -> Result<DesignResult, DesignError> {
    let start = Instant::now();
    let models = validated_models(file)?;
    let scale = Scale::from_plant(&models[0].tf).map_err(|e| InputError::field("plant", e.to_string()))?;
    let st = structure::structure_from_name(structure, &scale)
        .map_err(|e| InputError::field("structure", e.to_string()))?;
    let p = parameter_values(st.as_ref(), values)?;
    let c = st.transfer_function(&p).map_err(|e| InputError::field("parameters", e.to_string()))?;
    let mut warnings = Vec::new();
    for (spec, &v) in st.params().iter().zip(&p) {
        if !spec.contains(v) {
            let unit = if spec.unit.is_empty() { String::new() } else { format!(" {}", spec.unit) };
            warnings.push(format!(
                "parameter {} = {}{unit} lies outside [{}, {}]{unit}, the range flexloop design searches for this plant",
                spec.symbol,
                plant::fmt_g(v),
                plant::fmt_g(spec.lower),
                plant::fmt_g(spec.upper)
            ));
        }
    }
    let described = Described {
        structure: st.name(),
        formula: st.formula(),
        parameters: crate::result_file::parameter_section(
            st.as_ref(),
            &p,
            matches!(file.plant, PlantSpec::FlexibleJoint(_)),
        ),
        warnings,
    };
    evaluate_given(file, &c, described, start)
}

/// The parameter vector of `st` (in [`Structure::params`] order) from values
/// named by symbol or ASCII name: every parameter exactly once, no unknown
/// name; the errors name the offending entry and list the expected names.
fn parameter_values(st: &dyn Structure, values: &[(String, f64)]) -> Result<Vec<f64>, InputError> {
    let specs = st.params();
    let expected = || specs.iter().map(|s| s.symbol.as_str()).collect::<Vec<_>>().join(", ");
    let mut p: Vec<Option<f64>> = vec![None; specs.len()];
    for (key, v) in values {
        let Some(i) = specs.iter().position(|s| &s.symbol == key || &s.name == key) else {
            return Err(InputError::field(
                format!("parameter {key}"),
                format!("{} has no parameter {key:?}; its parameters are {}", st.name(), expected()),
            ));
        };
        if !v.is_finite() {
            return Err(InputError::field(format!("parameter {key}"), format!("value {v} is not finite")));
        }
        if p[i].is_some() {
            return Err(InputError::field(
                format!("parameter {key}"),
                format!("{} is given twice", specs[i].symbol),
            ));
        }
        p[i] = Some(*v);
    }
    let missing: Vec<&str> =
        specs.iter().zip(&p).filter(|(_, v)| v.is_none()).map(|(s, _)| s.symbol.as_str()).collect();
    if !missing.is_empty() {
        return Err(InputError::field(
            "parameters",
            format!("{} needs every parameter ({}); missing: {}", st.name(), expected(), missing.join(", ")),
        ));
    }
    Ok(p.into_iter().flatten().collect())
}

/// The final certification of the given controller `c` over `file`'s
/// models and box, written as a result described by `described`.
fn evaluate_given(
    file: &DesignFile,
    c: &TransferFunction,
    described: Described,
    start: Instant,
) -> Result<DesignResult, DesignError> {
    let models = validated_models(file)?;
    file.design.box_search.validate()?;
    let bx = file.models.uncertainty_box(&file.plant)?;
    let plants: Vec<PlantMember> = models.iter().map(|m| m.member.clone()).collect();
    let checked = final_certification(file, c, &plants, &bx)?;
    let cost = worst_objective(&checked.cert, file.design.objective).unwrap_or(f64::INFINITY);
    let stats = OptimizerStats {
        path: "none: the controller was evaluated as given".into(),
        best_start: optimize::StartKind::Given,
        evaluations: 0,
        wall_time_s: start.elapsed().as_secs_f64(),
        cost,
        settings: file.design.search.clone(),
        stabilization: None,
    };
    Ok(build_result(file, described, c, &models, checked.into_verdicts(bx, Vec::new()), stats, None))
}

/// What the final certification of a controller found.
struct FinalCheck {
    cert: Certification,
    box_check: Option<BoxCheck>,
    box_proof: Option<crate::box_certify::BoxCertificate>,
    nonlinear: Option<NonlinearCheck>,
}

impl FinalCheck {
    fn into_verdicts(
        self,
        bx: Option<UncertaintyBox>,
        rounds: Vec<RoundSummary>,
    ) -> (Certification, Verdicts) {
        let FinalCheck { cert, box_check, box_proof, nonlinear } = self;
        (cert, Verdicts { bx, box_check, box_proof, nonlinear, rounds })
    }
}

/// The final certification of `c`: every scenario exactly, the continuous
/// box on the final grid with refinement, the proof over an arm box, and
/// the nonlinear arm when required.
fn final_certification(
    file: &DesignFile,
    c: &TransferFunction,
    plants: &[PlantMember],
    bx: &Option<UncertaintyBox>,
) -> Result<FinalCheck, DesignError> {
    let (req, objective) = (&file.requirements, file.design.objective);
    let bs = &file.design.box_search;
    let cert = evaluate::certify_members(c, plants, req, objective)?;
    let box_check = match bx.as_ref().filter(|b| b.is_continuous()) {
        Some(b) => {
            Some(box_search::check_box(c, b, req, objective, bs.final_grid_points, bs.refine_evaluations)?)
        }
        None => None,
    };
    let nonlinear = match (&req.nonlinear, &file.plant) {
        (Some(acc), PlantSpec::FlexibleJoint(fj)) => {
            let mut check = nonlinear::check_nonlinear(c, fj, acc);
            if let Some(range) = bx.as_ref().and_then(|b| b.gravity_stiffness_range_nm_per_rad()) {
                check.mark_outside(range);
            }
            Some(check)
        }
        _ => None,
    };
    let box_proof = match bx.as_ref().filter(|b| b.is_continuous()) {
        Some(b) => box_proof(c, b, req)?,
        None => None,
    };
    Ok(FinalCheck { cert, box_check, box_proof, nonlinear })
}

/// The model set and the structure of `file`, after every check of its
/// inputs (requirements, model count, structure name, integral action,
/// search and box-search settings).
fn validated_inputs(file: &DesignFile) -> Result<(Vec<Model>, Box<dyn Structure>), DesignError> {
    let models = validated_models(file)?;
    // Bounds are placed around the nominal plant's characteristic frequency
    // (√(ω1·ω2) ≈ 21.3 rad/s for the paper's arm) and its inverse gain there.
    let scale = Scale::from_plant(&models[0].tf).map_err(|e| InputError::field("plant", e.to_string()))?;
    let st = structure::structure_from_name(&file.design.structure, &scale)
        .map_err(|e| InputError::field("design.structure", e.to_string()))?;
    if file.requirements.zero_steady_state_error && !st.has_integrator() {
        return Err(InputError::field(
            "design.structure",
            format!(
                "\"{}\" has no integral action, but requirements.zero_steady_state_error = true (use a PID/PI structure or set it to false)",
                file.design.structure
            ),
        )
        .into());
    }
    file.design.box_search.validate()?;
    file.design.search.validate()?;
    Ok((models, st))
}

/// The model set of `file` after the checks of its requirements and of the
/// model count (at least one, at most [`MAX_DESIGN_MODELS`]).
fn validated_models(file: &DesignFile) -> Result<Vec<Model>, DesignError> {
    file.requirements.validate()?;
    let models = file.models.expand(&file.plant)?;
    if models.is_empty() {
        return Err(InputError::field("models", "the model set is empty").into());
    }
    if models.len() > MAX_DESIGN_MODELS {
        return Err(InputError::field(
            "models",
            format!(
                "{} models to design on; at most {MAX_DESIGN_MODELS} are accepted (every candidate is \
                 evaluated exactly on each): give the parameter as an interval {{ from = …, to = … }} instead, \
                 which is designed on its corners and centre and checked over the whole range",
                models.len()
            ),
        )
        .into());
    }
    Ok(models)
}

/// What the search stages after the first local stage share and advance:
/// the scenarios so far, the best design, the bookkeeping.
struct Stages<'a> {
    file: &'a DesignFile,
    st: &'a dyn Structure,
    /// Warm starts (physical parameters) of the local stages.
    warm: Vec<Vec<f64>>,
    models: Vec<Model>,
    plants: Vec<PlantMember>,
    outcome: optimize::SearchOutcome,
    evaluations: usize,
    rounds: Vec<RoundSummary>,
    /// The last stabilization stage that ran, if any.
    stabilization: Option<optimize::Stabilization>,
    progress: &'a (dyn Fn(&str) + Sync),
}

impl Stages<'_> {
    /// Rounds: the box's worst points become scenarios and the design is
    /// re-solved, until none fails. The rounds search the coarse grid; once
    /// it finds nothing, the final grid is searched too, so the
    /// certification grid finds nothing new.
    fn box_rounds(&mut self, b: &UncertaintyBox) -> Result<(), DesignError> {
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
            let c = self.st.transfer_function(&self.outcome.params)?;
            let check = box_search::check_box(&c, b, req, objective, grid, bs.refine_evaluations)?;
            let (failing, added) = self.add_worst_points(b, &check)?;
            if added.is_empty() {
                if grid < bs.final_grid_points {
                    grid = bs.final_grid_points;
                    continue;
                }
                break;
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
        Ok(())
    }

    /// Polish: when the design fails the nonlinear screen, Nelder–Mead from
    /// it with the screen in the cost (a lazy constraint: only candidates
    /// meeting every linear requirement are simulated) — a short run first
    /// (enough for the default box), longer ones with basin hops only if
    /// needed. A polish moves the design, so the box (when continuous) is
    /// searched again after it: its failing points become scenarios of the
    /// next polish.
    fn nonlinear_polish(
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
            let c = self.st.transfer_function(&self.outcome.params)?;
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

/// The box of the proof for an uncertainty box of the arm's stiffness, mass
/// and operating angle intervals (no lists, no other intervals); the angle
/// interval is widened to |q0| ≤ its largest |q0| (a superset, so a proof over
/// it holds on the box).
pub fn arm_box_of(b: &UncertaintyBox) -> Option<crate::box_certify::ArmBox> {
    use crate::model_set::Param;
    let base = b.arm()?;
    if !b.lists.is_empty() || b.dims.iter().any(|d| !matches!(d.param, Param::K | Param::Mass | Param::Angle))
    {
        return None;
    }
    let range = |p: Param, nominal: f64| {
        b.dims.iter().find(|d| d.param == p).map_or((nominal, nominal), |d| (d.interval.from, d.interval.to))
    };
    let angle = range(Param::Angle, 0.0);
    Some(crate::box_certify::ArmBox {
        base: base.clone(),
        k_nm_per_rad: range(Param::K, base.k_nm_per_rad),
        mass_kg: range(Param::Mass, base.mass_kg),
        angle_max_rad: angle.0.abs().max(angle.1.abs()),
    })
}

/// The proof over the box `b` of stability, GM and PM: the arm's (k, m)
/// box when [`arm_box_of`] gives one; a parametric plant's family over its
/// varied parameters when they enter multilinearly (a list is proved over
/// its hull, a superset); none otherwise (the grid check stands alone, and
/// the result's method says so).
fn box_proof(
    c: &TransferFunction,
    b: &UncertaintyBox,
    req: &Requirements,
) -> Result<Option<crate::box_certify::BoxCertificate>, DesignError> {
    let (gm, pm) = (req.gain_margin_db, req.phase_margin_deg);
    match &b.base {
        BoxPlant::Arm(_) => match arm_box_of(b) {
            Some(ab) => Ok(Some(crate::box_certify::certify_arm_box(c, &ab, gm, pm)?)),
            None => Ok(None),
        },
        BoxPlant::Parametric(pp) => {
            if pp.entry() == crate::family::ParameterEntry::General {
                return Ok(None);
            }
            let fam = crate::box_certify::MultilinearFamily::of(
                pp.proof_family(),
                crate::controller::Controller::single(c.clone()),
            )?;
            Ok(Some(crate::box_certify::certify_family(&fam, gm, pm)?))
        }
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
    outcome.evaluations = problem.evaluations();
    *stabilization = Some(summary);
    Ok(outcome)
}

/// The search problem over `plants`, with the nonlinear screen when required.
fn new_problem<'a>(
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

/// What the final certification found beyond the scenarios.
struct Verdicts {
    bx: Option<UncertaintyBox>,
    box_check: Option<BoxCheck>,
    box_proof: Option<crate::box_certify::BoxCertificate>,
    nonlinear: Option<NonlinearCheck>,
    rounds: Vec<RoundSummary>,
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
                let (certified, worst) = match st.transfer_function(&full) {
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

fn worst_objective(cert: &Certification, o: Objective) -> Option<f64> {
    let mut worst: f64 = 0.0;
    for m in &cert.models {
        worst = worst.max(m.objective(o)?);
    }
    Some(worst)
}

fn build_result(
    file: &DesignFile,
    described: Described,
    c: &TransferFunction,
    models: &[Model],
    (cert, v): (Certification, Verdicts),
    optimizer: OptimizerStats,
    convex: Option<ConvexSummary>,
) -> DesignResult {
    let worst = worst_objective(&cert, file.design.objective);
    let mut failing: Vec<String> = Vec::new();
    for (m, ev) in models.iter().zip(&cert.models) {
        for ck in ev.checks.iter().filter(|c| !c.pass) {
            failing.push(format!(
                "{} ({}) at scenario {}: achieved {}",
                ck.requirement,
                ck.required,
                m.label,
                ck.achieved.map_or("—".to_string(), |a| format!("{a:.6}"))
            ));
        }
    }
    if let Some(b) = &v.box_check {
        for w in b.failing() {
            failing.push(format!(
                "{} ({}) over the box, worst at {}: achieved {}",
                w.requirement,
                w.required,
                w.at,
                w.value.map_or("—".to_string(), |a| format!("{a:.6}"))
            ));
        }
        if b.errors > 0 {
            failing.push(format!("{} box points could not be evaluated", b.errors));
        }
    }
    if let Some(p) = &v.box_proof {
        for r in &p.requirements {
            if r.verdict == crate::box_certify::Verdict::Violated {
                failing.push(format!(
                    "{} ({}) over the continuous box: violated (proof)",
                    r.requirement, r.required
                ));
            }
        }
    }
    if let Some(n) = &v.nonlinear {
        for r in n.runs.iter().filter(|r| !r.pass) {
            failing.push(format!(
                "nonlinear arm, {}, {} rad step: {}",
                r.arm_label(n.masses_listed()),
                r.step_rad,
                r.note.clone().unwrap_or_default()
            ));
        }
    }
    let certified = failing.is_empty();
    let nl = if v.nonlinear.is_some() { "; nonlinear arm simulated" } else { "" };
    let method = match (&v.box_check, &v.box_proof) {
        (Some(b), Some(p)) => {
            let proved = p.requirements.iter().all(|r| r.verdict == crate::box_certify::Verdict::Proved);
            format!(
                "{} scenarios exact; {} over the continuous box{}; the other requirements {}{nl}",
                models.len(),
                if proved {
                    "stability, GM and PM proved".to_string()
                } else {
                    format!("stability, GM and PM not proved ({})", p.summary)
                },
                " (proof)",
                b.method
            )
        }
        (Some(b), None) => {
            // A parametric box the proof cannot take says why.
            let why = v
                .bx
                .as_ref()
                .and_then(|bx| match &bx.base {
                    BoxPlant::Parametric(pp) => pp.general_reason(),
                    BoxPlant::Arm(_) => None,
                })
                .map(|r| {
                    format!(
                        "; stability, GM and PM not proved over the box: the parameters do not enter multilinearly ({r})"
                    )
                })
                .unwrap_or_default();
            format!("{} scenarios exact; the box {}{why}{nl}", models.len(), b.method)
        }
        (None, _) => format!(
            "checked on the {} listed model{} only (no continuous parameter range was given){nl}",
            models.len(),
            if models.len() == 1 { "" } else { "s" },
        ),
    };
    DesignResult {
        format: crate::result_file::RESULT_FORMAT.into(),
        version: crate::result_file::RESULT_VERSION,
        structure: described.structure.clone(),
        formula: described.formula,
        parameters: described.parameters,
        controller: ControllerCoefficients {
            structure: described.structure,
            num: c.num().coeffs().to_vec(),
            den: c.den().coeffs().to_vec(),
        },
        plant: file.plant.clone(),
        requirements: file.requirements.clone(),
        objective: file.design.objective,
        worst_objective: worst,
        uncertainty_box: v.bx.filter(|b| b.is_continuous()),
        models: models
            .iter()
            .zip(cert.models)
            .map(|(m, ev)| ModelResult {
                label: m.label.clone(),
                k: m.k,
                plant: crate::model_set::TfSpec {
                    num: m.member.measured()[0].coeffs().to_vec(),
                    den: m.member.den().coeffs().to_vec(),
                },
                physical: m.physical.clone(),
                operating_angle_rad: m.operating_angle_rad,
                parameters: m.parameters.clone(),
                disturbance_num: (m.member.disturbance()[0] != m.member.measured()[0])
                    .then(|| m.member.disturbance()[0].coeffs().to_vec()),
                evaluation: ev,
            })
            .collect(),
        box_check: v.box_check,
        box_proof: v.box_proof,
        nonlinear: v.nonlinear,
        rounds: v.rounds,
        certification_method: method,
        certified,
        binding_requirement: if certified {
            None
        } else {
            cert.binding_requirement.or(failing.first().cloned())
        },
        failing,
        optimizer,
        convex,
        warnings: described.warnings,
    }
}

/// How a result names and describes its controller.
struct Described {
    structure: String,
    formula: String,
    parameters: Vec<NamedValue>,
    warnings: Vec<String>,
}
