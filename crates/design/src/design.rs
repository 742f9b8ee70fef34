//! The design pipeline: model set → structure scaled to the plant → optional
//! convex warm start → global + local search → exact certification → result.

use crate::config::DesignFile;
use crate::convex;
use crate::evaluate::{self, Certification};
use crate::model_set::{Model, PlantSpec};
use crate::optimize::{self, SearchProblem, SearchSettings};
use crate::spec::{Objective, Requirements};
use crate::structure::{self, Scale, Structure};
use plant::{PlantError, TransferFunction};
use serde::Serialize;
use std::time::Instant;

/// A named parameter value with its unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NamedValue {
    /// Parameter name, e.g. "kp" or "notch.wn_rad_s".
    pub name: String,
    /// Value.
    pub value: f64,
    /// Unit.
    pub unit: String,
}

/// The controller as coefficients (descending powers of s).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerCoefficients {
    /// Structure name.
    pub structure: String,
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
}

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
    /// Everything measured with the controller in the loop.
    #[serde(flatten)]
    pub evaluation: evaluate::ModelEvaluation,
}

/// Optimizer statistics.
#[derive(Debug, Clone, Serialize)]
pub struct OptimizerStats {
    /// Which path produced the design: "argmin particle swarm + Nelder–Mead" (with its best start).
    pub path: String,
    /// Start that produced the best design: "swarm", "warm start" (convex) or "initial guess".
    pub best_start: String,
    /// Cost evaluations (each = exact evaluation on up to every model).
    pub evaluations: usize,
    /// Wall time of the whole design, seconds.
    pub wall_time_s: f64,
    /// Final cost (worst-case objective when feasible).
    pub cost: f64,
    /// Search settings used.
    pub settings: SearchSettings,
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

/// Everything a design run produces; serialized as the result JSON.
#[derive(Debug, Clone, Serialize)]
pub struct DesignResult {
    /// Format marker for files: always "flexloop-design-result".
    pub format: &'static str,
    /// Format version.
    pub version: u32,
    /// Structure name.
    pub structure: String,
    /// The structure's formula.
    pub formula: String,
    /// Parameter values with units.
    pub parameters: Vec<NamedValue>,
    /// The controller transfer function.
    pub controller: ControllerCoefficients,
    /// Nominal plant specification.
    pub plant: PlantSpec,
    /// Requirements checked.
    pub requirements: Requirements,
    /// Objective minimized.
    pub objective: Objective,
    /// Worst-case objective over the models (seconds for settling time), when defined on all.
    pub worst_objective: Option<f64>,
    /// Per-model evaluation.
    pub models: Vec<ModelResult>,
    /// True only when the exact check confirms every requirement on every model.
    pub certified: bool,
    /// The requirement failing by the most, when not certified.
    pub binding_requirement: Option<String>,
    /// Optimizer statistics.
    pub optimizer: OptimizerStats,
    /// Convex path result, when it ran.
    pub convex: Option<ConvexSummary>,
}

/// A design failure before any search (bad input).
#[derive(Debug, Clone, PartialEq)]
pub struct DesignError(pub String);

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for DesignError {}

impl From<PlantError> for DesignError {
    fn from(e: PlantError) -> Self {
        DesignError(e.to_string())
    }
}

/// Run the whole design described by `file`.
pub fn run(file: &DesignFile) -> Result<DesignResult, DesignError> {
    let start = Instant::now();
    file.requirements.validate().map_err(DesignError)?;
    let models = file.models.expand(&file.plant)?;
    if models.is_empty() {
        return Err(DesignError("models: the model set is empty".into()));
    }
    let plants: Vec<TransferFunction> = models.iter().map(|m| m.tf.clone()).collect();
    // Bounds are placed around the nominal plant's characteristic frequency
    // (√(ω1·ω2) ≈ 21.3 rad/s for the paper's arm) and its inverse gain there.
    let scale = Scale::from_plant(&plants[0]).map_err(|e| DesignError(format!("plant: {e}")))?;
    let st = structure::structure_from_name(&file.design.structure, &scale)
        .map_err(|e| DesignError(format!("design.structure: {e}")))?;
    if file.requirements.zero_steady_state_error && !st.has_integrator() {
        return Err(DesignError(format!(
            "design.structure: \"{}\" has no integral action, but requirements.zero_steady_state_error = true (use a PID/PI structure or set it to false)",
            file.design.structure
        )));
    }
    let objective = file.design.objective;
    let req = &file.requirements;

    // The convex path (a warm start) runs on one core while the swarm runs.
    let problem = SearchProblem::new(st.as_ref(), &plants, req, objective);
    let ((warm, convex_summary), global) = rayon::join(
        || convex_warm_start(file, st.as_ref(), &plants),
        || optimize::global_stage(&problem, &file.design.search),
    );
    let mut starts = global.map_err(DesignError)?;
    starts.extend(optimize::extra_starts(&problem, &warm));
    let outcome = optimize::local_stage(&problem, &file.design.search, starts).map_err(DesignError)?;
    let c = st.transfer_function(&outcome.params)?;
    let cert = evaluate::certify(&c, &plants, req, objective)?;
    let path = if outcome.best_start == "warm start" {
        "clarabel SOCP (convex-concave PID, Hast et al. 2013) refined by argmin Nelder–Mead"
    } else {
        "argmin particle swarm + Nelder–Mead"
    };
    Ok(build_result(
        file,
        st.as_ref(),
        &outcome.params,
        &c,
        &models,
        cert,
        OptimizerStats {
            path: path.into(),
            best_start: outcome.best_start,
            evaluations: outcome.evaluations,
            wall_time_s: start.elapsed().as_secs_f64(),
            cost: outcome.cost,
            settings: file.design.search.clone(),
        },
        convex_summary,
    ))
}

/// The convex (clarabel) PID design as a warm start, for structures whose
/// first part is `pid2` or `pid2z`; also its own certification summary.
fn convex_warm_start(
    file: &DesignFile,
    st: &dyn Structure,
    plants: &[TransferFunction],
) -> (Vec<Vec<f64>>, Option<ConvexSummary>) {
    let req = &file.requirements;
    let objective = file.design.objective;
    let mut warm: Vec<Vec<f64>> = Vec::new();
    let mut convex_summary = None;
    let first_part = file.design.structure.split('+').next().unwrap_or("").trim().to_lowercase();
    if file.design.convex_warm_start && (first_part == "pid2" || first_part == "pid2z") {
        let t0 = Instant::now();
        let cs = convex::ConvexPidSettings {
            gm_db: Some(req.gain_margin_db),
            pm_deg: Some(req.phase_margin_deg),
            ..Default::default()
        };
        // A reduced filter grid (the convex path's own default has 24 filters):
        // as a warm start, speed matters more than the last bit of Ki.
        let wfs = match convex::default_filter_grid(plants) {
            Ok((w, _)) => w,
            Err(_) => return (warm, None),
        };
        let wfs: Vec<f64> = wfs.iter().skip(1).take(4).copied().collect();
        match convex::design_pid_convex_over(plants, &wfs, &[0.3, 0.7], &cs) {
            Ok(r) => {
                let pid = vec![r.kp, r.ki, r.kd, r.wf_rad_s, r.zf];
                let mut full = if first_part == "pid2z" {
                    // Zero form: Kd, ωc = √(Ki/Kd), ζc = Kp/(2 ωc Kd).
                    let wc = (r.ki / r.kd).sqrt();
                    vec![r.kd, wc, r.kp / (2.0 * wc * r.kd), r.wf_rad_s, r.zf]
                } else {
                    pid.clone()
                };
                full.extend(st.initial_guess().into_iter().skip(5));
                let (certified, worst) = match st.transfer_function(&full) {
                    Ok(c) => match evaluate::certify(&c, plants, req, objective) {
                        Ok(cert) => (cert.certified, worst_objective(&cert, objective)),
                        Err(_) => (false, None),
                    },
                    Err(_) => (false, None),
                };
                warm.push(full);
                let names = ["kp", "ki", "kd", "wf_rad_s", "zf"];
                let units = ["N·m/rad", "N·m/(rad·s)", "N·m·s/rad", "rad/s", "1"];
                convex_summary = Some(ConvexSummary {
                    parameters: pid
                        .iter()
                        .zip(names.iter().zip(units))
                        .map(|(v, (n, u))| NamedValue { name: n.to_string(), value: *v, unit: u.to_string() })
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
    st: &dyn Structure,
    p: &[f64],
    c: &TransferFunction,
    models: &[Model],
    cert: Certification,
    optimizer: OptimizerStats,
    convex: Option<ConvexSummary>,
) -> DesignResult {
    let worst = worst_objective(&cert, file.design.objective);
    DesignResult {
        format: "flexloop-design-result",
        version: 1,
        structure: st.name(),
        formula: st.formula(),
        parameters: st
            .describe(p)
            .into_iter()
            .map(|(n, v, u)| NamedValue { name: n, value: v, unit: u.to_string() })
            .collect(),
        controller: ControllerCoefficients {
            structure: st.name(),
            num: c.num().coeffs().to_vec(),
            den: c.den().coeffs().to_vec(),
        },
        plant: file.plant.clone(),
        requirements: file.requirements.clone(),
        objective: file.design.objective,
        worst_objective: worst,
        models: models
            .iter()
            .zip(cert.models)
            .map(|(m, ev)| ModelResult {
                label: m.label.clone(),
                k: m.k,
                plant: crate::model_set::TfSpec {
                    num: m.tf.num().coeffs().to_vec(),
                    den: m.tf.den().coeffs().to_vec(),
                },
                evaluation: ev,
            })
            .collect(),
        certified: cert.certified,
        binding_requirement: cert.binding_requirement,
        optimizer,
        convex,
    }
}
