//! The result file (`RESULT.json`, written by `flexloop design` from
//! [`crate::design::DesignResult`]) and reading it back for comparison,
//! export and reports. The format marker, the version and the entries both
//! sides share ([`NamedValue`], [`ControllerCoefficients`], the plant's
//! [`TfSpec`]) are defined here once. Only what downstream tools need is
//! read; the evaluation itself is recomputed from the controller and the
//! plants, so a result file cannot smuggle in stale numbers.

use crate::controller::{Controller, ReferencePath};
use crate::error::InputError;
use crate::model_set::{PlantSpec, TfSpec};
use crate::spec::{Objective, Requirements};
use crate::structure::{structure_from_name, Scale, Structure};
use plant::fmt_input;
use plant::TransferFunction;
use serde::{Deserialize, Serialize};

/// The format marker every result file carries.
pub const RESULT_FORMAT: &str = "flexloop-design-result";

/// The version of the result files written (version 3 adds the
/// controller's channels, `controller.link`, `controller.motor` and
/// `controller.reference`, and each model's `motor_num`: a version-2 reader
/// would take a controller on two angles for its link channel alone).
pub const RESULT_VERSION: u32 = 3;

/// The oldest version still read (version 1 lacks the uncertainty box, the
/// box check, the nonlinear acceptance and each model's physical parameters).
pub const OLDEST_RESULT_VERSION: u32 = 1;

/// A named parameter value with its unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedValue {
    /// Parameter name: in a result's `parameters`, the report symbol of a
    /// parameter or derived quantity, e.g. "Kp" or "notch.ωn" (see
    /// [`parameter_section`]); in the convex summary, the PID gain's name.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Unit.
    pub unit: String,
}

/// The controller as coefficients (descending powers of s): the control law
/// `u = C_r·r − C_link·qa − C_motor·qm` (for a plant other than the arm,
/// `u = C_r·r − C_link·y`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerCoefficients {
    /// Structure name, e.g. "pid2".
    pub structure: String,
    /// Numerator of the link channel C_link (the controller C of a
    /// one-channel design).
    pub num: Vec<f64>,
    /// Denominator of the link channel.
    pub den: Vec<f64>,
    /// The link channel C_link again, as `{num, den}` (version 3; equal to
    /// `num`/`den`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<TfSpec>,
    /// The motor channel C_motor, on the motor angle (a controller on both
    /// angles; absent for one channel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor: Option<TfSpec>,
    /// The reference path C_r (version 3; equal to the link channel for a
    /// one-degree-of-freedom controller, `u = C·(r − y)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<TfSpec>,
}

impl ControllerCoefficients {
    /// The coefficients of the controller `k` for the structure named
    /// `structure`: every channel and the reference path.
    pub fn of(structure: String, k: &Controller) -> ControllerCoefficients {
        let spec =
            |c: &TransferFunction| TfSpec { num: c.num().coeffs().to_vec(), den: c.den().coeffs().to_vec() };
        let link = spec(&k.feedback()[0]);
        ControllerCoefficients {
            structure,
            num: link.num.clone(),
            den: link.den.clone(),
            motor: k.feedback().get(1).map(spec),
            reference: Some(match k.reference() {
                ReferencePath::Error => link.clone(),
                ReferencePath::Filter(cr) => spec(cr),
            }),
            link: Some(link),
        }
    }

    /// The controller: its channels and reference path, each checked
    /// (finite coefficients, proper; errors name the field). A reference
    /// path equal to the link channel is the one-degree-of-freedom
    /// controller.
    pub fn controller(&self) -> Result<Controller, InputError> {
        let tf = |field: &str, num: &[f64], den: &[f64]| -> Result<TransferFunction, InputError> {
            let c = TransferFunction::new(num, den).map_err(|e| InputError::field(field, e.to_string()))?;
            c.require_proper(field).map_err(InputError::Plant)?;
            Ok(c)
        };
        let link = tf("controller", &self.num, &self.den)?;
        if let Some(l) = &self.link {
            if l.num != self.num || l.den != self.den {
                return Err(InputError::field(
                    "controller.link",
                    "differs from controller.num/den (both are the link channel)",
                ));
            }
        }
        let mut feedback = vec![link];
        if let Some(m) = &self.motor {
            feedback.push(tf("controller.motor", &m.num, &m.den)?);
        }
        let reference = match &self.reference {
            Some(r) if r.num != self.num || r.den != self.den => {
                ReferencePath::Filter(Box::new(tf("controller.reference", &r.num, &r.den)?))
            }
            _ => ReferencePath::Error,
        };
        Controller::new(feedback, reference).map_err(InputError::Plant)
    }
}

/// One model of the set as read back from the result (the label, stiffness
/// and plant of [`crate::design::ModelResult`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ModelEntry {
    /// Label, e.g. "k=31".
    pub label: String,
    /// Stiffness, N·m/rad, for flexible-joint models.
    #[serde(default)]
    pub k: Option<f64>,
    /// The plant transfer function.
    pub plant: TfSpec,
    /// The disturbance path's numerator over `plant.den` (absent: the
    /// disturbance enters at the plant input).
    #[serde(default)]
    pub disturbance_num: Option<Vec<f64>>,
    /// The motor angle's numerator over `plant.den` (an arm with the motor
    /// encoder; the load torque enters at the input of both angles).
    #[serde(default)]
    pub motor_num: Option<Vec<f64>>,
}

impl ModelEntry {
    /// The model as a family member: its plant and disturbance path. The
    /// error names the field.
    pub fn member(&self) -> Result<crate::family::PlantMember, plant::PlantError> {
        let den = plant::Poly::new("plant.den", &self.plant.den)?;
        let num = plant::Poly::new("plant.num", &self.plant.num)?;
        let dist = match &self.disturbance_num {
            Some(d) => plant::Poly::new("disturbance_num", d)?,
            None => num.clone(),
        };
        let (mut measured, mut disturbance) = (vec![num], vec![dist]);
        if let Some(m) = &self.motor_num {
            if self.disturbance_num.is_some() {
                return Err(plant::PlantError::Invalid {
                    field: "disturbance_num".into(),
                    message:
                        "a model with motor_num has the load torque at the plant input (no disturbance_num)"
                            .into(),
                });
            }
            let m = plant::Poly::new("motor_num", m)?;
            measured.push(m.clone());
            disturbance.push(m);
        }
        crate::family::PlantMember::new(den, measured, disturbance)
    }
}

/// The result file's schema: every field in the order written. A design run
/// writes it with the [`Written`](crate::design::Written) sections ([`crate::design::DesignResult`]);
/// downstream tools read it back with the [`Read`] sections
/// ([`ResultFile`]), which skip what is recomputed from the controller and
/// the plants (the evaluation, the box check and proof, the nonlinear runs,
/// the optimizer statistics). A field that version 1 lacks is optional when
/// read.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound(
    serialize = "S::UncertaintyBox: Serialize, S::Model: Serialize, S::Evaluated<Option<f64>>: Serialize, \
                 S::Evaluated<Option<crate::box_search::BoxCheck>>: Serialize, \
                 S::Evaluated<Option<crate::box_certify::BoxCertificate>>: Serialize, \
                 S::Evaluated<Option<crate::nonlinear::NonlinearCheck>>: Serialize, \
                 S::Evaluated<Option<Vec<crate::moves::MoveCheck>>>: Serialize, \
                 S::Evaluated<Vec<RoundSummary>>: Serialize, S::Evaluated<String>: Serialize, \
                 S::Evaluated<Vec<String>>: Serialize, S::Evaluated<Option<String>>: Serialize, \
                 S::Evaluated<OptimizerStats>: Serialize, \
                 S::Evaluated<Option<ConvexSummary>>: Serialize",
    deserialize = "S::UncertaintyBox: Deserialize<'de> + Default, S::Model: Deserialize<'de>, \
                   S::Evaluated<Option<f64>>: Deserialize<'de> + Default, \
                   S::Evaluated<Option<crate::box_search::BoxCheck>>: Deserialize<'de> + Default, \
                   S::Evaluated<Option<crate::box_certify::BoxCertificate>>: Deserialize<'de> + Default, \
                   S::Evaluated<Option<crate::nonlinear::NonlinearCheck>>: Deserialize<'de> + Default, \
                   S::Evaluated<Option<Vec<crate::moves::MoveCheck>>>: Deserialize<'de> + Default, \
                   S::Evaluated<Vec<RoundSummary>>: Deserialize<'de> + Default, \
                   S::Evaluated<String>: Deserialize<'de> + Default, \
                   S::Evaluated<Vec<String>>: Deserialize<'de> + Default, \
                   S::Evaluated<Option<String>>: Deserialize<'de> + Default, \
                   S::Evaluated<OptimizerStats>: Deserialize<'de> + Default, \
                   S::Evaluated<Option<ConvexSummary>>: Deserialize<'de> + Default"
))]
pub struct ResultSchema<S: Sections> {
    /// Format marker: [`RESULT_FORMAT`].
    pub format: String,
    /// Format version, [`OLDEST_RESULT_VERSION`] to [`RESULT_VERSION`].
    pub version: u32,
    /// Structure name.
    pub structure: String,
    /// The structure's formula.
    #[serde(default)]
    pub formula: String,
    /// Parameter values with units.
    #[serde(default)]
    pub parameters: Vec<NamedValue>,
    /// The controller transfer function.
    pub controller: ControllerCoefficients,
    /// Nominal plant specification (physical parameters for the nonlinear simulation).
    pub plant: PlantSpec,
    /// Requirements checked.
    pub requirements: Requirements,
    /// Objective minimized.
    pub objective: Objective,
    /// Worst-case objective over the models (seconds for settling time), when defined on all.
    #[serde(default)]
    pub worst_objective: S::Evaluated<Option<f64>>,
    /// The continuous uncertainty box the design was made for (flexible-joint
    /// plants with interval parameters; version 2).
    #[serde(default)]
    pub uncertainty_box: S::UncertaintyBox,
    /// Per-scenario evaluation (the models designed on: the model set's
    /// scenarios and the worst points the box search added).
    pub models: Vec<S::Model>,
    /// The box as checked by the final certification (grid with refinement).
    #[serde(default)]
    pub box_check: S::Evaluated<Option<crate::box_search::BoxCheck>>,
    /// The proof over the continuous box of stability, GM and PM
    /// ([`crate::box_certify`]), for an arm box of stiffness, mass and angle.
    #[serde(default)]
    pub box_proof: S::Evaluated<Option<crate::box_certify::BoxCertificate>>,
    /// The nonlinear-arm acceptance, when required.
    #[serde(default)]
    pub nonlinear: S::Evaluated<Option<crate::nonlinear::NonlinearCheck>>,
    /// The planned moves of `requirements.move.to_rad`, when listed.
    #[serde(default)]
    pub moves: S::Evaluated<Option<Vec<crate::moves::MoveCheck>>>,
    /// The design rounds that searched the box and added scenarios.
    #[serde(default)]
    pub rounds: S::Evaluated<Vec<RoundSummary>>,
    /// How "certified" was established, in words.
    #[serde(default)]
    pub certification_method: S::Evaluated<String>,
    /// True only when every requirement holds on every scenario, at every
    /// point of the box as checked, and on the nonlinear arm (when written).
    pub certified: bool,
    /// Every failing requirement, with where and by how much.
    #[serde(default)]
    pub failing: S::Evaluated<Vec<String>>,
    /// The requirement failing by the most, when not certified.
    #[serde(default)]
    pub binding_requirement: S::Evaluated<Option<String>>,
    /// Optimizer statistics.
    #[serde(default)]
    pub optimizer: S::Evaluated<OptimizerStats>,
    /// Convex path result, when it ran.
    #[serde(default)]
    pub convex: S::Evaluated<Option<ConvexSummary>>,
    /// Red flags of the design that do not fail a requirement: a parameter
    /// at (within 0.1 % of, on its search scale) a bound of its search box,
    /// where the optimum may lie beyond.
    #[serde(default)]
    pub warnings: S::Evaluated<Vec<String>>,
}

/// The sections of a [`ResultSchema`] that differ between the result a
/// design run writes and the one tools read back.
pub trait Sections {
    /// The uncertainty box.
    type UncertaintyBox: std::fmt::Debug + Clone;
    /// One model of the set.
    type Model: std::fmt::Debug + Clone;
    /// A section computed by the design run (its evaluation and statistics).
    type Evaluated<T: std::fmt::Debug + Clone>: std::fmt::Debug + Clone;
}

/// The sections as read back: the uncertainty box as JSON (parsed and
/// validated by [`ResultFile::uncertainty_box`]), each model's label,
/// stiffness and plant ([`ModelEntry`]), and the evaluated sections skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Read;

impl Sections for Read {
    type UncertaintyBox = Option<serde_json::Value>;
    type Model = ModelEntry;
    type Evaluated<T: std::fmt::Debug + Clone> = serde::de::IgnoredAny;
}

/// What downstream tools read from a result file.
pub type ResultFile = ResultSchema<Read>;

impl ResultFile {
    /// The uncertainty box of the result (None when the design had no
    /// continuous parameter range); the error names the field and value.
    pub fn uncertainty_box(&self) -> Result<Option<crate::model_set::UncertaintyBox>, InputError> {
        use crate::model_set::{BoxDim, BoxPlant, Interval, Param, ParametricPlant, UncertaintyBox};
        let Some(v) = &self.uncertainty_box else { return Ok(None) };
        if v.is_null() {
            return Ok(None);
        }
        // The parameters: the arm's, or the parametric plant's by name.
        let (arm, params): (Option<plant::FlexibleJoint>, Vec<Param>) = match &self.plant {
            PlantSpec::Parametric(spec) => (None, spec.names().into_iter().map(Param::named).collect()),
            _ => {
                let base = serde_json::from_value(v["nominal"].clone())
                    .map_err(|e| InputError::field("uncertainty_box.nominal", e.to_string()))?;
                (Some(base), Param::ARM.to_vec())
            }
        };
        let mut dims = Vec::new();
        let mut lists = Vec::new();
        for p in params {
            if let Some(iv) = v.get(p.field()) {
                let interval: Interval = serde_json::from_value(iv.clone()).map_err(|e| {
                    InputError::field(format!("uncertainty_box.{}", p.field()), e.to_string())
                })?;
                if !(interval.from.is_finite() && interval.to.is_finite() && interval.from <= interval.to) {
                    return Err(InputError::field(
                        format!("uncertainty_box.{}", p.field()),
                        format!("interval from {} to {} is invalid", interval.from, interval.to),
                    ));
                }
                dims.push(BoxDim { param: p, interval });
            }
            if let Some(l) = v.get("lists").and_then(|l| l.get(p.field())) {
                let vals: Vec<f64> = serde_json::from_value(l.clone()).map_err(|e| {
                    InputError::field(format!("uncertainty_box.lists.{}", p.field()), e.to_string())
                })?;
                if vals.is_empty() || vals.iter().any(|x| !x.is_finite()) {
                    return Err(InputError::field(
                        format!("uncertainty_box.lists.{}", p.field()),
                        "must be a non-empty list of finite numbers",
                    ));
                }
                lists.push((p, vals));
            }
        }
        let base = match (arm, &self.plant) {
            (Some(fj), _) => BoxPlant::Arm(fj),
            (None, PlantSpec::Parametric(spec)) => {
                let mut ranges = std::collections::BTreeMap::new();
                for d in &dims {
                    ranges.insert(d.param.field().to_string(), (d.interval.from, d.interval.to));
                }
                for (p, l) in &lists {
                    let hull =
                        l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                    ranges.insert(p.field().to_string(), hull);
                }
                let pp = ParametricPlant::new(spec.clone(), ranges)
                    .map_err(|e| InputError::field("uncertainty_box", e.to_string()))?;
                BoxPlant::Parametric(std::sync::Arc::new(pp))
            }
            (None, _) => {
                return Err(InputError::field("uncertainty_box", "no nominal plant for its parameters"))
            }
        };
        Ok(Some(UncertaintyBox { base, dims, lists }))
    }

    /// Parse and validate a result file's JSON text. The error names the problem.
    pub fn from_json(text: &str) -> Result<ResultFile, InputError> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| InputError::Other(format!("not valid JSON: {e}")))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(RESULT_FORMAT) => {}
            Some(other) => {
                return Err(InputError::field(
                    "format",
                    format!("\"{other}\" is not a flexloop design result"),
                ))
            }
            None => return Err(InputError::field("format", "missing — not a flexloop design result")),
        }
        // The version first, whatever its JSON type, so that `-1` or `"1"` is
        // reported as an unsupported version rather than as a type error.
        let supported = format!("expected {OLDEST_RESULT_VERSION} to {RESULT_VERSION}");
        let readable = |n: u64| (u64::from(OLDEST_RESULT_VERSION)..=u64::from(RESULT_VERSION)).contains(&n);
        match v.get("version") {
            Some(n) if n.as_u64().is_some_and(readable) => {}
            Some(other) => {
                return Err(InputError::field("version", format!("{other} is not supported ({supported})")))
            }
            None => return Err(InputError::field("version", format!("missing ({supported})"))),
        }
        // A type error names its JSON path, e.g. `controller.num[0]: invalid type: null, expected f64`.
        let r: ResultFile = serde_path_to_error::deserialize(v).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            if path == "." {
                InputError::Other(inner.to_string())
            } else {
                InputError::field(path, inner.to_string())
            }
        })?;
        let k = r.controller.controller()?;
        r.requirements.validate()?;
        if let PlantSpec::FlexibleJoint(fj) = &r.plant {
            fj.validate().map_err(|e| InputError::field("plant", e.to_string()))?;
        }
        if r.models.is_empty() {
            return Err(InputError::field("models", "empty"));
        }
        for (i, m) in r.models.iter().enumerate() {
            let g = TransferFunction::new(&m.plant.num, &m.plant.den)
                .map_err(|e| InputError::field(format!("models[{i}].plant"), e.to_string()))?;
            let member =
                m.member().map_err(|e| InputError::field(format!("models[{i}].plant"), e.to_string()))?;
            if member.signals() != k.feedback().len() {
                return Err(InputError::field(
                    format!("models[{i}]"),
                    format!(
                        "{} measured signal(s) for a controller with {} feedback channel(s)",
                        member.signals(),
                        k.feedback().len()
                    ),
                ));
            }
            let l =
                k.loop_gain(&member).map_err(|e| InputError::field(format!("models[{i}]"), e.to_string()))?;
            r.check_numerical_range(i, &l, &g)?;
        }
        Ok(r)
    }

    /// Every command analyses the plant `G` of each model under unity
    /// feedback and the loop `C·G` (margins, closed-loop poles). Coefficients
    /// far outside double precision's range (a gain of 1e308, a pole at
    /// −1e200 rad/s) make that analysis fail; it is done here once so that the
    /// error names the model and the coefficient responsible (the one
    /// farthest from 1 in orders of magnitude) instead of surfacing later as a
    /// bare numerical failure.
    fn check_numerical_range(
        &self,
        i: usize,
        l: &TransferFunction,
        g: &TransferFunction,
    ) -> Result<(), InputError> {
        let m = &self.models[i];
        let model = || format!("models[{i}] ({})", m.label);
        let culprit = || {
            let lists: [(String, &[f64]); 4] = [
                ("controller.num".into(), &self.controller.num),
                ("controller.den".into(), &self.controller.den),
                (format!("models[{i}].plant.num"), &m.plant.num),
                (format!("models[{i}].plant.den"), &m.plant.den),
            ];
            let mut worst: Option<(f64, String, f64)> = None;
            for (field, list) in &lists {
                for (j, &v) in list.iter().enumerate() {
                    let decades = if v == 0.0 { 0.0 } else { v.abs().log10().abs() };
                    if worst.as_ref().is_none_or(|w| decades > w.0) {
                        worst = Some((decades, format!("{field}[{j}]"), v));
                    }
                }
            }
            worst.map(|(_, f, v)| format!("{f} = {}", fmt_input(v))).unwrap_or_default()
        };
        if l.num().coeffs().iter().chain(l.den().coeffs()).any(|v| !v.is_finite()) {
            return Err(InputError::field(
                model(),
                format!(
                    "the loop C·G overflows double precision (its coefficients reach ±inf); the most extreme coefficient is {}",
                    culprit()
                ),
            ));
        }
        let analyse = |t: &TransferFunction| -> Result<(), plant::PlantError> {
            t.poles()?;
            plant::margins(t)?;
            let closed = t.unity_feedback()?;
            closed.poles()?;
            // The time responses' realization (balanced state space).
            plant::StateSpace::from_tf(&closed)?;
            Ok(())
        };
        for (what, t) in [("the plant G", g), ("the loop C·G", l)] {
            if let Err(e) = analyse(t) {
                return Err(InputError::field(
                    model(),
                    format!(
                        "{what} cannot be analysed in double precision; the most extreme coefficient is {} ({e})",
                        culprit()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The controller as a transfer function: the one-degree-of-freedom
    /// controller of one measured signal (an error for a controller with
    /// several channels or a reference path: [`ResultFile::controller`]).
    pub fn controller_tf(&self) -> Result<TransferFunction, InputError> {
        let k = self.controller()?;
        k.as_single().cloned().ok_or_else(|| {
            InputError::field(
                "controller",
                format!(
                    "has {} feedback channel(s){}: not one transfer function C(s)",
                    k.feedback().len(),
                    if matches!(k.reference(), ReferencePath::Error) { "" } else { " and a reference path" }
                ),
            )
        })
    }

    /// The controller: every channel and the reference path.
    pub fn controller(&self) -> Result<Controller, InputError> {
        self.controller.controller()
    }

    /// The plants of the model set.
    pub fn plant_tfs(&self) -> Vec<TransferFunction> {
        self.models.iter().filter_map(|m| TransferFunction::new(&m.plant.num, &m.plant.den).ok()).collect()
    }
}

/// Optimizer statistics.
#[derive(Debug, Clone, Serialize)]
pub struct OptimizerStats {
    /// Which path produced the design: "argmin particle swarm + Nelder–Mead" (with its best start).
    pub path: String,
    /// Start that produced the best design (the convex path's is the warm start).
    pub best_start: crate::optimize::StartKind,
    /// Cost evaluations (each = exact evaluation on up to every model).
    pub evaluations: usize,
    /// Wall time of the whole design, seconds.
    pub wall_time_s: f64,
    /// Final cost (worst-case objective when feasible).
    pub cost: f64,
    /// Search settings used.
    pub settings: crate::optimize::SearchSettings,
    /// The stabilization stage, when the search's best candidate left a
    /// scenario unstable ([`crate::optimize::stabilize`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stabilization: Option<crate::optimize::Stabilization>,
    /// Restarts of the whole search that ran (`search.restarts`; omitted
    /// when none).
    #[serde(skip_serializing_if = "crate::optimize::is_zero", default)]
    pub restarts: usize,
}

/// Result of the convex path, when it ran.
#[derive(Debug, Clone, Serialize)]
pub struct ConvexSummary {
    /// PID gains and filter found by the SOCP sequence.
    pub parameters: Vec<NamedValue>,
    /// Whether the convex design itself is certified by the exact check.
    pub certified: bool,
    /// Its worst-case objective if certified.
    pub worst_objective: Option<f64>,
    /// Wall time, seconds.
    pub wall_time_s: f64,
    /// Failure message, if the convex path found nothing.
    pub error: Option<String>,
}

/// One design round: the box searched for the current design, the worst
/// points added as scenarios.
#[derive(Debug, Clone, Serialize)]
pub struct RoundSummary {
    /// Requirements failing somewhere in the box before this round's re-solve.
    pub failing: Vec<String>,
    /// Scenarios added (their labels).
    pub added: Vec<String>,
    /// Cost after the re-solve (worst-case objective when feasible on the scenarios).
    pub cost: f64,
}

/// The `parameters` section of a result file for the controller `st` at
/// `p`: [`Structure::describe`], each parameter by its report symbol (in a
/// series prefixed by its part, e.g. "notch.ωn") followed by its part's
/// derived quantities (e.g. "pid2z.Kp", "pid2z.Ki"), part after part. Read
/// back by name with [`find_parameters`]. Units follow
/// [`parameter_unit`](crate::structure::parameter_unit) (`arm`: the plant is
/// the flexible-joint arm). Empty when `p` has the wrong length.
pub fn parameter_section(st: &dyn Structure, p: &[f64], arm: bool) -> Vec<NamedValue> {
    st.describe(p)
        .into_iter()
        .map(|(n, v, u)| {
            let unit = crate::structure::parameter_unit(&n, u, arm);
            NamedValue { name: n, value: v, unit }
        })
        .collect()
}

/// Where each parameter of `st` is in a `parameters` section (as
/// [`parameter_section`] writes it): one index into `section` per parameter,
/// in the order of [`Structure::params`], found by name (the parameter's
/// report symbol, [`ParamSpec::symbol`](crate::structure::ParamSpec)). Not
/// by position: in a series each part's derived quantities follow that
/// part's parameters (`pid2z.Kp` before `notch.ωn` in `pid2z+notch`), and a
/// hand-edited file may order them otherwise. `None` when the section does
/// not name every parameter (a hand-written file listing a few derived gains
/// only cannot rebuild the controller); an error when it names one twice,
/// which makes the controller ambiguous.
pub fn find_parameters(st: &dyn Structure, section: &[NamedValue]) -> Result<Option<Vec<usize>>, InputError> {
    let shown = |i: usize| {
        let e = &section[i];
        let unit = if e.unit.is_empty() { String::new() } else { format!(" {}", e.unit) };
        format!("{} = {}{unit}", e.name, fmt_input(e.value))
    };
    let mut positions = Vec::new();
    for spec in st.params() {
        let mut hits = section.iter().enumerate().filter(|(_, e)| e.name == spec.symbol).map(|(i, _)| i);
        let Some(first) = hits.next() else { return Ok(None) };
        if let Some(again) = hits.next() {
            return Err(InputError::field(
                format!("parameters[{again}]"),
                format!(
                    "{} names the {} parameter {} again (parameters[{first}] is {}): which value the controller has is ambiguous",
                    shown(again),
                    st.name(),
                    spec.symbol,
                    shown(first)
                ),
            ));
        }
        positions.push(first);
    }
    Ok(Some(positions))
}

/// A structure's own parameters as read back from a result file (see
/// [`ResultFile::stored_parameters`]).
#[derive(Debug)]
pub struct StoredParameters {
    /// The result's structure, built on the unit scale (the scale places
    /// only the search bounds, which a stored controller need not respect).
    pub structure: Box<dyn Structure>,
    /// For each parameter of `structure`, in its order, its index in the
    /// result's `parameters`.
    pub positions: Vec<usize>,
    /// The parameter vector, in the order [`Structure::transfer_function`] takes.
    pub values: Vec<f64>,
}

impl ResultFile {
    /// The structure's parameters read by name from `parameters`. `None`
    /// when the list is empty, the structure is not one flexloop knows, or
    /// the list does not name every parameter: such a file cannot rebuild
    /// its controller, only show its coefficients.
    pub fn stored_parameters(&self) -> Result<Option<StoredParameters>, InputError> {
        if self.parameters.is_empty() {
            return Ok(None);
        }
        let scale = Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 };
        let Ok(structure) = structure_from_name(&self.structure, &scale) else { return Ok(None) };
        let Some(positions) = find_parameters(structure.as_ref(), &self.parameters)? else { return Ok(None) };
        let values = positions.iter().map(|&i| self.parameters[i].value).collect();
        Ok(Some(StoredParameters { structure, positions, values }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(name: &str) -> Box<dyn Structure> {
        structure_from_name(name, &Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 }).unwrap()
    }

    #[test]
    fn a_series_writes_derived_values_between_its_parts_and_is_read_by_name() {
        // pid2z+notch (issue 24): pid2z's Kp and Ki sit between pid2z's
        // parameters and the notch's, so the notch's are at 7, 8 and 9.
        let st = build("pid2z+notch");
        let p = [0.5, 2.0, 0.25, 10.0, 0.7, 2.4625, 0.5, 0.2];
        let section = parameter_section(st.as_ref(), &p, true);
        let names: Vec<&str> = section.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(&names[5..8], ["pid2z.Kp", "pid2z.Ki", "notch.ωn"]);
        let at = find_parameters(st.as_ref(), &section).unwrap().unwrap();
        assert_eq!(at, [0, 1, 2, 3, 4, 7, 8, 9]);
        let read: Vec<f64> = at.iter().map(|&i| section[i].value).collect();
        assert_eq!(read, p);
        // Any order, e.g. a hand-edited file with the derived values first.
        let mut reversed = section.clone();
        reversed.reverse();
        let at = find_parameters(st.as_ref(), &reversed).unwrap().unwrap();
        assert_eq!(at.iter().map(|&i| reversed[i].value).collect::<Vec<_>>(), p);
    }

    #[test]
    fn a_section_missing_a_parameter_is_not_read_and_a_repeated_one_is_refused() {
        let st = build("pid2z+notch");
        let section = parameter_section(st.as_ref(), &st.initial_guess(), true);
        // Only derived gains (a hand-written file): nothing to rebuild from.
        let gains: Vec<NamedValue> = section.iter().filter(|e| e.name.ends_with(".Kp")).cloned().collect();
        assert_eq!(find_parameters(st.as_ref(), &gains).unwrap(), None);
        let without_depth: Vec<NamedValue> =
            section.iter().filter(|e| e.name != "notch.ζz/ζp").cloned().collect();
        assert_eq!(find_parameters(st.as_ref(), &without_depth).unwrap(), None);
        // notch.ωn twice, with two values: which one is meant is unknown.
        let mut twice = section.clone();
        twice.push(NamedValue { name: "notch.ωn".into(), value: 5.0, unit: "rad/s".into() });
        let e = find_parameters(st.as_ref(), &twice).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "parameters[{}]: notch.ωn = 5 rad/s names the pid2z+notch parameter notch.ωn again \
                 (parameters[7] is notch.ωn = 1 rad/s): which value the controller has is ambiguous",
                section.len()
            )
        );
    }
}
