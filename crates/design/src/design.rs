//! The design pipeline: model set → structure scaled to the plant → optional
//! convex warm start → global + local search on the scenarios → rounds that
//! search the uncertainty box for each requirement's worst point, add it as a
//! scenario and re-solve (the stages in [`stages`]) → while the design still
//! fails on its scenarios or in the box, the whole search again from the
//! next seeds (`search.restarts`, 0 by default) → when the nonlinear arm is screened and fails, a
//! polish with the screen in the cost, the box searched again after each
//! → final certification (every scenario, the box on a finer grid, the
//! nonlinear arm) → result.

use crate::box_search::{self, BoxCheck};
use crate::config::DesignFile;

use crate::controller::Controller;
use crate::error::InputError;
use crate::evaluate::{self, Certification};
use crate::family::PlantMember;
use crate::model_set::{BoxPlant, Model, PlantSpec, UncertaintyBox};
use crate::nonlinear::{self, NonlinearCheck};
use crate::optimize;
use crate::spec::{Objective, Requirements};
use crate::structure::{self, Scale, Structure};
use plant::TransferFunction;
use serde::Serialize;
use std::time::Instant;

mod bounds;
mod stages;
pub use bounds::{at_bound_warnings, is_at_bound_warning};
use stages::{new_problem, search_pass, Stages};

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
    /// The motor angle's numerator over `plant.den`, descending powers of s
    /// (an arm with the motor encoder: `qm/τ = motor_num/plant.den`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_num: Option<Vec<f64>>,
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
    let nonlinear_screen = match (&req.nonlinear, &file.plant) {
        (Some(acc), PlantSpec::FlexibleJoint(fj)) => Some((fj.clone(), acc.clone())),
        _ => None,
    };
    let continuous = bx.as_ref().filter(|b| b.is_continuous());
    let ss = &file.design.search;
    let initial = models.clone();
    let mut stages = search_pass(file, st.as_ref(), models, continuous, ss.seed, progress)?;
    // Restarts (`search.restarts`): while the best design still fails a
    // requirement on its scenarios or in the box, the whole search again
    // from the next seed on the initial scenarios (a swarm over the many
    // scenarios a failing pass accumulated tends to fall back into that
    // pass's basin). The better of the two is kept — one that meets every
    // requirement on both passes' scenarios and in the box before one that
    // does not, then the lower cost over those scenarios — with both
    // passes' scenarios.
    let mut restarts = 0;
    while restarts < ss.restarts && (stages.box_fails || stages.outcome.cost >= optimize::INFEASIBLE_BASE) {
        restarts += 1;
        progress(&format!(
            "restart {restarts} of {}: the design fails on its scenarios or in the box ({} evaluations so far)",
            ss.restarts, stages.evaluations
        ));
        let seed = ss.seed.wrapping_add(restarts as u64);
        let mut next = search_pass(file, st.as_ref(), initial.clone(), continuous, seed, progress)?;
        // Both passes' scenarios (a point one pass found failing stays a
        // scenario of the design kept).
        let mut models = stages.models.clone();
        for m in &next.models {
            if !stages.plants.contains(&m.member) {
                models.push(m.clone());
            }
        }
        let union: Vec<PlantMember> = models.iter().map(|m| m.member.clone()).collect();
        let problem = new_problem(st.as_ref(), &union, req, objective, &None);
        let (previous, latest) =
            (problem.cost_of_params(&stages.outcome.params), problem.cost_of_params(&next.outcome.params));
        let evaluations = stages.evaluations + next.evaluations + 2;
        // Ranked: meeting every requirement on the scenarios and in the box
        // first, then the cost over both passes' scenarios.
        let failing = |box_fails: bool, cost: f64| box_fails || cost >= optimize::INFEASIBLE_BASE;
        if (failing(next.box_fails, latest), latest) < (failing(stages.box_fails, previous), previous) {
            next.outcome.cost = latest;
            stages = next;
        } else {
            stages.outcome.cost = previous;
        }
        stages.models = models;
        stages.plants = union;
        stages.evaluations = evaluations;
    }
    stages.restarts = restarts;
    if let Some((fj, acc)) = &nonlinear_screen {
        stages.nonlinear_polish(fj, acc, continuous)?;
    }
    let Stages {
        models,
        plants,
        outcome,
        evaluations,
        rounds,
        stabilization,
        convex: convex_summary,
        restarts,
        ..
    } = stages;

    progress(&format!(
        "final certification: {} scenarios, the box, the proof, the nonlinear arm ({evaluations} evaluations)",
        plants.len()
    ));
    let c = st.controller(&outcome.params)?;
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
        restarts,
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
    let k = Controller::single(c.clone());
    let start = Instant::now();
    c.require_proper("controller")?;
    let described = Described {
        structure: CUSTOM_STRUCTURE.into(),
        formula: format!("{c} (given as coefficients)"),
        parameters: Vec::new(),
        warnings: Vec::new(),
    };
    evaluate_given(file, &k, described, start)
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
    let scale = design_scale(file, &models)?;
    let st = structure::structure_from_name(structure, &scale)
        .map_err(|e| InputError::field("structure", e.to_string()))?;
    let p = parameter_values(st.as_ref(), values)?;
    let c = st.controller(&p).map_err(|e| InputError::field("parameters", e.to_string()))?;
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
    c: &Controller,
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
        restarts: 0,
    };
    Ok(build_result(file, described, c, &models, checked.into_verdicts(bx, Vec::new()), stats, None))
}

/// What the final certification of a controller found.
struct FinalCheck {
    cert: Certification,
    box_check: Option<BoxCheck>,
    box_proof: Option<crate::box_certify::BoxCertificate>,
    nonlinear: Option<NonlinearCheck>,
    moves: Option<Vec<crate::moves::MoveCheck>>,
}

impl FinalCheck {
    fn into_verdicts(
        self,
        bx: Option<UncertaintyBox>,
        rounds: Vec<RoundSummary>,
    ) -> (Certification, Verdicts) {
        let FinalCheck { cert, box_check, box_proof, nonlinear, moves } = self;
        (cert, Verdicts { bx, box_check, box_proof, nonlinear, moves, rounds })
    }
}

/// The final certification of `c`: every scenario exactly, the continuous
/// box on the final grid with refinement, the proof over an arm box, and
/// the nonlinear arm when required.
fn final_certification(
    file: &DesignFile,
    c: &Controller,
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
    // The listed moves (on the arm, from 0): planned and simulated at the
    // box's corners and the nominal arm.
    let moves = match (&req.moves, &file.plant) {
        (Some(acc), PlantSpec::FlexibleJoint(fj)) if !acc.to_rad.is_empty() => {
            Some(crate::moves::check_moves(c, fj, bx.as_ref(), acc))
        }
        _ => None,
    };
    Ok(FinalCheck { cert, box_check, box_proof, nonlinear, moves })
}

/// The model set and the structure of `file`, after every check of its
/// inputs (requirements, model count, structure name, integral action,
/// search and box-search settings).
fn validated_inputs(file: &DesignFile) -> Result<(Vec<Model>, Box<dyn Structure>), DesignError> {
    let models = validated_models(file)?;
    let scale = design_scale(file, &models)?;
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
    let signals = models[0].member.signals();
    // Every model measures what the first does (an extra transfer-function
    // plant measures one signal).
    if let Some((i, m)) = models.iter().enumerate().find(|(_, m)| m.member.signals() != signals) {
        return Err(InputError::field(
            "models.plants",
            format!(
                "model {i} ({}) measures {} signal(s), the plant {signals}: a transfer function under models.plants measures one output; with plant.sensors = [\"link\", \"motor\"] give the arm's variations as parameters instead",
                m.label,
                m.member.signals()
            ),
        )
        .into());
    }
    if file.requirements.max_motor_noise_gain.is_some() && st.channels() < 2 {
        return Err(InputError::field(
            "requirements.max_motor_noise_gain",
            format!(
                "bounds the motor channel, but \"{}\" feeds back one signal (measure the motor angle, plant.sensors = [\"link\", \"motor\"], with a structure such as pid2-dual)",
                file.design.structure
            ),
        )
        .into());
    }
    if st.channels() != signals {
        return Err(InputError::field(
            "design.structure",
            format!(
                "\"{}\" feeds back {} measured signal(s), but the plant measures {signals} ({}): {}",
                file.design.structure,
                st.channels(),
                match &file.plant {
                    PlantSpec::FlexibleJoint(fj) => format!(
                        "plant.sensors = [{}]",
                        fj.sensors.iter().map(|s| format!("\"{}\"", s.name())).collect::<Vec<_>>().join(", ")
                    ),
                    _ => "one output".into(),
                },
                if signals > st.channels() {
                    "choose a structure with a channel per sensor (pid2-dual for the link and motor angles)"
                } else {
                    "measure the motor angle too (plant.sensors = [\"link\", \"motor\"]) or choose a one-channel structure"
                }
            ),
        )
        .into());
    }
    file.design.box_search.validate()?;
    file.design.search.validate()?;
    Ok((models, st))
}

/// The scale the structure's bounds are placed by ([`bounds_scale`] of the
/// first scenario).
fn design_scale(file: &DesignFile, models: &[Model]) -> Result<Scale, DesignError> {
    bounds_scale(&file.plant, &models[0].tf)
}

/// The scale a structure's search bounds are placed by, for the nominal
/// plant `plant` and the first scenario `first`: `first`'s characteristic
/// frequency and its inverse gain there ([`Scale::from_plant`]), unless that
/// plant is all but an integrator (a pole below 1e-4 of its fastest: the arm
/// horizontal, without gravity stiffness, has no characteristic low
/// frequency), when the nominal plant's is taken. A design and the tools
/// that show its parameters within their bounds (the interactive page) call
/// it alike.
pub fn bounds_scale(plant: &PlantSpec, first: &TransferFunction) -> Result<Scale, DesignError> {
    let scale_of =
        |g: &TransferFunction| Scale::from_plant(g).map_err(|e| InputError::field("plant", e.to_string()));
    let mags: Vec<f64> = first.poles()?.iter().map(|p| p.norm()).collect();
    let fastest = mags.iter().fold(0.0_f64, |a, &v| a.max(v));
    if mags.iter().any(|&v| v > 0.0 && v < 1e-4 * fastest) {
        if let Ok(nominal) = plant.transfer_function() {
            return Ok(scale_of(&nominal)?);
        }
    }
    Ok(scale_of(first)?)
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
/// the result's method says so). A design's final certification, `flexloop
/// compare` and the interactive page all prove through it.
pub fn box_proof(
    c: &Controller,
    b: &UncertaintyBox,
    req: &Requirements,
) -> Result<Option<crate::box_certify::BoxCertificate>, DesignError> {
    let (gm, pm) = (req.gain_margin_db, req.phase_margin_deg);
    match &b.base {
        BoxPlant::Arm(_) => match arm_box_of(b) {
            Some(ab) => Ok(Some(crate::box_certify::certify_arm_box_controller(
                c,
                &ab,
                gm,
                pm,
                crate::box_certify::CertifyOptions::default(),
            )?)),
            None => Ok(None),
        },
        BoxPlant::Parametric(pp) => {
            if pp.proof_obstacle().is_some() {
                return Ok(None);
            }
            let fam = crate::box_certify::MultilinearFamily::of(pp.proof_family(), c.clone())?;
            Ok(Some(crate::box_certify::certify_family(&fam, gm, pm)?))
        }
    }
}

/// What the final certification found beyond the scenarios.
struct Verdicts {
    bx: Option<UncertaintyBox>,
    box_check: Option<BoxCheck>,
    box_proof: Option<crate::box_certify::BoxCertificate>,
    nonlinear: Option<NonlinearCheck>,
    moves: Option<Vec<crate::moves::MoveCheck>>,
    rounds: Vec<RoundSummary>,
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
    c: &Controller,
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
    for m in v.moves.iter().flatten().filter(|m| !m.pass) {
        let why = match (&m.refused, &m.report) {
            (Some(r), _) => format!("refused: {r}"),
            (None, Some(rep)) => rep
                .runs
                .iter()
                .filter(|r| !r.pass)
                .map(|r| format!("{}: {}", r.label, r.note.clone().unwrap_or_default()))
                .collect::<Vec<_>>()
                .join("; "),
            (None, None) => String::new(),
        };
        failing.push(format!("planned move 0 → {} rad: {why}", plant::fmt_g(m.to_rad)));
    }
    let certified = failing.is_empty();
    let nl = match (v.nonlinear.is_some(), v.moves.is_some()) {
        (true, true) => "; nonlinear arm simulated, planned moves too",
        (true, false) => "; nonlinear arm simulated",
        (false, true) => "; planned moves simulated on the nonlinear arm",
        (false, false) => "",
    };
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
            let why =
                v.bx.as_ref()
                    .and_then(|bx| match &bx.base {
                        BoxPlant::Parametric(pp) => pp.proof_obstacle(),
                        BoxPlant::Arm(_) => None,
                    })
                    .map(|r| format!("; stability, GM and PM not proved over the box: {r}"))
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
        controller: ControllerCoefficients::of(described.structure, c),
        plant: file.plant.clone(),
        requirements: file.requirements.clone(),
        objective: file.design.objective,
        worst_objective: worst,
        // An arm's box is written when continuous; a parametric plant's
        // whenever it varies a parameter (lists too), so that `certify`
        // proves over what the design varied, not the nominal plant.
        uncertainty_box: v.bx.filter(|b| {
            b.is_continuous()
                || (matches!(b.base, BoxPlant::Parametric(_)) && !(b.dims.is_empty() && b.lists.is_empty()))
        }),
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
                motor_num: m.member.measured().get(1).map(|n| n.coeffs().to_vec()),
                evaluation: ev,
            })
            .collect(),
        box_check: v.box_check,
        box_proof: v.box_proof,
        nonlinear: v.nonlinear,
        moves: v.moves,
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
