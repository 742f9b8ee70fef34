//! export: a flexloop design result turned into something another tool can
//! run — JSON, a MATLAB/Octave script, a python-control script, a
//! discrete-time C controller (second-order sections, transposed direct
//! form II) — with the margins the sampled loop really has.
//!
//! Data flows one way: [`ExportModel::build`] reads a
//! [`design::result_file::ResultFile`], computes everything once (zpk,
//! continuous margins per model, and for a sample time the discretized
//! controller, its sections, the single-precision check and the sampled-loop
//! margins); the renderers in [`render`] only format that model.
//!
//! Modules: [`discrete`] (Tustin/ZOH discretization), [`sos`] (second-order
//! sections and their simulation), [`sampled`] (sampled-loop margins via the
//! w-transform and the sample-time limit), [`render`] (output formats).

pub mod discrete;
pub mod render;
pub mod sampled;
pub mod sos;

use design::result_file::{fmt_input, ResultFile};
use discrete::{Discretized, Method};
use plant::margins::Margins;
use plant::tf::{fmt_g, Zpk};
use plant::TransferFunction;
use sampled::SampledMargins;
use sos::{PrecisionCheck, Sos};

/// The requested sampling of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Sample time, s.
    pub ts_s: f64,
    /// Discretization of the controller (the plant is always ZOH).
    pub method: Method,
}

/// One model of the set with its loop margins.
#[derive(Debug, Clone)]
pub struct ModelExport {
    /// Label from the result file, e.g. "k=31".
    pub label: String,
    /// The plant.
    pub plant: TransferFunction,
    /// Margins of the continuous loop `C·G`.
    pub continuous: Margins,
    /// Margins of the sampled loop `Cd·Gd` (with a sampling).
    pub sampled: Option<SampledMargins>,
    /// Margins of the sampled loop with the controller's section coefficients
    /// rounded to single precision (what a `float` build really implements).
    pub sampled_f32: Option<SampledMargins>,
    /// Step-response metrics of the continuous closed loop `CG/(1+CG)` (MATLAB
    /// `stepinfo` definitions), None when they cannot be computed.
    pub step: Option<plant::timeresp::StepInfo>,
}

/// The discrete-time controller.
#[derive(Debug, Clone)]
pub struct DiscreteExport {
    /// The sampling used.
    pub sampling: Sampling,
    /// Discretized controller.
    pub controller: Discretized,
    /// Its second-order sections.
    pub sos: Sos,
    /// Float vs double on a unit step through the sections.
    pub precision: PrecisionCheck,
    /// The sample-time limit `π/ω_max`, s, and where ω_max comes from.
    pub ts_max_s: f64,
    /// The fastest relevant dynamics, rad/s.
    pub fastest_rad_s: f64,
    /// Which system holds them.
    pub fastest_in: String,
}

/// Everything an export needs, computed once.
#[derive(Debug, Clone)]
pub struct ExportModel {
    /// Where the result came from (shown in headers).
    pub source: String,
    /// Structure name, e.g. "pid2".
    pub structure: String,
    /// The structure's formula.
    pub formula: String,
    /// Named parameters `(name, value, unit)`.
    pub parameters: Vec<(String, f64, String)>,
    /// Whether the design was certified when written.
    pub certified: bool,
    /// The continuous controller.
    pub controller: TransferFunction,
    /// Its zero-pole-gain form.
    pub controller_zpk: Zpk,
    /// Models of the set.
    pub models: Vec<ModelExport>,
    /// The discrete controller, when a sampling was requested.
    pub discrete: Option<DiscreteExport>,
}

/// Why an export cannot be built: one line for the user.
#[derive(Debug, Clone, PartialEq)]
pub enum ExportError {
    /// The requested sampling does not suit this loop; the message names the
    /// flag (`--ts`, `--prewarp`) and its value.
    Sampling(String),
    /// The result cannot be exported; the message names the model or field
    /// (and the sample time when only the sampled loop fails), not the file.
    Result(String),
}

impl std::fmt::Display for ExportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExportError::Sampling(m) | ExportError::Result(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for ExportError {}

/// Samples of the single-precision check: 10 s of operation, at least 1000
/// and at most 100 000 samples.
pub fn precision_check_samples(ts_s: f64) -> usize {
    ((10.0 / ts_s).ceil() as usize).clamp(1000, 100_000)
}

impl ExportModel {
    /// Build from a result file. A sample time must be finite, positive, at
    /// most `π/ω_max` (see [`sampled::max_sample_time`]) and at least
    /// [`sampled::min_sample_time`]; those errors are
    /// [`ExportError::Sampling`], every other one [`ExportError::Result`].
    pub fn build(
        result: &ResultFile,
        source: &str,
        sampling: Option<Sampling>,
    ) -> Result<ExportModel, ExportError> {
        let res = ExportError::Result;
        let controller = result.controller_tf().map_err(res)?;
        let controller_zpk = controller.zpk().map_err(|e| res(format!("controller: {e}")))?;
        let mut plants = Vec::new();
        for (i, m) in result.models.iter().enumerate() {
            let g = TransferFunction::new(&m.plant.num, &m.plant.den)
                .map_err(|e| res(format!("models[{i}].plant: {e}")))?;
            g.require_proper(&format!("models[{i}].plant")).map_err(|e| res(e.to_string()))?;
            plants.push((m.label.clone(), g));
        }
        let discrete = match sampling {
            None => None,
            Some(s) => Some(discretize_controller(&controller, &plants, s)?),
        };
        let mut models = Vec::new();
        for (label, g) in plants {
            let l = controller.series(&g);
            let continuous =
                plant::margins::margins(&l).map_err(|e| res(format!("{label}: margins: {e}")))?;
            let (sampled, sampled_f32) = match &discrete {
                None => (None, None),
                Some(d) => {
                    let ts = d.sampling.ts_s;
                    // The sample time passed the up-front checks: a failure here
                    // comes from this model and this sample time together.
                    let at = |what: &str, e: &dyn std::fmt::Display| {
                        res(format!("{label}: sampled with --ts {} s: {what}: {e}", fmt_input(ts)))
                    };
                    let gd = discrete::zoh(&g, ts).map_err(|e| at("ZOH", &e))?;
                    let sm = |cz: &discrete::DiscreteZpk| {
                        sampled::sampled_margins(&cz.series(&gd.zpk), ts)
                            .map_err(|e| at("sampled margins", &e))
                    };
                    let c32 =
                        d.sos.rounded_to_f32().to_zpk().map_err(|e| at("single-precision sections", &e))?;
                    (Some(sm(&d.controller.zpk)?), Some(sm(&c32)?))
                }
            };
            let step = l.unity_feedback().ok().and_then(|t| plant::timeresp::step_info(&t).ok());
            models.push(ModelExport { label, plant: g, continuous, sampled, sampled_f32, step });
        }
        Ok(ExportModel {
            source: source.to_string(),
            structure: result.structure.clone(),
            formula: result.formula.clone(),
            parameters: result.parameters.iter().map(|p| (p.name.clone(), p.value, p.unit.clone())).collect(),
            certified: result.certified,
            controller,
            controller_zpk,
            models,
            discrete,
        })
    }
}

fn discretize_controller(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
    s: Sampling,
) -> Result<DiscreteExport, ExportError> {
    let flag = ExportError::Sampling;
    let ts = fmt_input(s.ts_s);
    if !(s.ts_s.is_finite() && s.ts_s > 0.0) {
        return Err(flag(format!("--ts: {ts} is not a positive sample time in seconds")));
    }
    let roots_err = |e: plant::PlantError| ExportError::Result(e.to_string());
    let (ts_max_s, fastest_rad_s, fastest_in) =
        sampled::max_sample_time(controller, plants).map_err(roots_err)?;
    if s.ts_s > ts_max_s {
        return Err(flag(format!(
            "--ts: {ts} s is above the Nyquist limit π/ω_max = {:.6} s (fastest dynamics {:.6} rad/s in the {}); sample at least {:.1} Hz, preferably 10× faster",
            ts_max_s,
            fastest_rad_s,
            fastest_in,
            1.0 / ts_max_s
        )));
    }
    let (ts_min_s, slowest_rad_s, slowest_in) =
        sampled::min_sample_time(controller, plants).map_err(roots_err)?;
    if s.ts_s < ts_min_s {
        return Err(flag(format!(
            "--ts {ts} s is too small: the slowest dynamics ({} rad/s, in the {slowest_in}) move a discrete pole or zero only |s·Ts| = {} from z = 1, which double precision cannot resolve (|s·Ts| ≥ {:e} needed); use --ts ≥ {} s",
            fmt_g(slowest_rad_s),
            fmt_g(slowest_rad_s * s.ts_s),
            sampled::MIN_SLOWEST_STEP,
            fmt_g(ts_min_s)
        )));
    }
    if let Method::Tustin { prewarp_rad_s: Some(wp) } = s.method {
        discrete::tustin_constant(s.ts_s, Some(wp)).map_err(|e| flag(format!("--prewarp: {e}")))?;
    }
    let at = |e: plant::PlantError| ExportError::Result(format!("controller: sampled with --ts {ts} s: {e}"));
    let controller_d = discrete::discretize(controller, s.ts_s, s.method).map_err(at)?;
    let sos = sos::from_zpk(&controller_d.zpk, s.ts_s).map_err(at)?;
    let precision = sos::precision_check(&sos, precision_check_samples(s.ts_s));
    Ok(DiscreteExport {
        sampling: s,
        controller: controller_d,
        sos,
        precision,
        ts_max_s,
        fastest_rad_s,
        fastest_in,
    })
}
