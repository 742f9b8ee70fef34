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

use design::result_file::ResultFile;
use discrete::{Discretized, Method};
use plant::margins::Margins;
use plant::tf::Zpk;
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

/// Samples of the single-precision check: 10 s of operation, at least 1000
/// and at most 100 000 samples.
pub fn precision_check_samples(ts_s: f64) -> usize {
    ((10.0 / ts_s).ceil() as usize).clamp(1000, 100_000)
}

impl ExportModel {
    /// Build from a result file. Errors are one line for the user; a sample
    /// time must be finite, positive and at most `π/ω_max` (see
    /// [`sampled::max_sample_time`]).
    pub fn build(
        result: &ResultFile,
        source: &str,
        sampling: Option<Sampling>,
    ) -> Result<ExportModel, String> {
        let controller = result.controller_tf()?;
        let controller_zpk = controller.zpk().map_err(|e| format!("controller: {e}"))?;
        let mut plants = Vec::new();
        for (i, m) in result.models.iter().enumerate() {
            let g = TransferFunction::new(&m.plant.num, &m.plant.den)
                .map_err(|e| format!("models[{i}].plant: {e}"))?;
            g.require_proper(&format!("models[{i}].plant")).map_err(|e| e.to_string())?;
            plants.push((m.label.clone(), g));
        }
        let discrete = match sampling {
            None => None,
            Some(s) => Some(discretize_controller(&controller, &plants, s)?),
        };
        let mut models = Vec::new();
        for (label, g) in plants {
            let l = controller.series(&g);
            let continuous = plant::margins::margins(&l).map_err(|e| format!("{label}: margins: {e}"))?;
            let (sampled, sampled_f32) = match &discrete {
                None => (None, None),
                Some(d) => {
                    let ts = d.sampling.ts_s;
                    let gd = discrete::zoh(&g, ts).map_err(|e| format!("{label}: ZOH: {e}"))?;
                    let sm = |cz: &discrete::DiscreteZpk| {
                        sampled::sampled_margins(&cz.series(&gd.zpk), ts)
                            .map_err(|e| format!("{label}: sampled margins: {e}"))
                    };
                    let c32 = d.sos.rounded_to_f32().to_zpk().map_err(|e| e.to_string())?;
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
) -> Result<DiscreteExport, String> {
    if !(s.ts_s.is_finite() && s.ts_s > 0.0) {
        return Err(format!("--ts: {} is not a positive sample time in seconds", s.ts_s));
    }
    let (ts_max_s, fastest_rad_s, fastest_in) =
        sampled::max_sample_time(controller, plants).map_err(|e| e.to_string())?;
    if s.ts_s > ts_max_s {
        return Err(format!(
            "--ts: {} s is above the Nyquist limit π/ω_max = {:.6} s (fastest dynamics {:.6} rad/s in the {}); sample at least {:.1} Hz, preferably 10× faster",
            s.ts_s,
            ts_max_s,
            fastest_rad_s,
            fastest_in,
            1.0 / ts_max_s
        ));
    }
    let controller_d = discrete::discretize(controller, s.ts_s, s.method).map_err(|e| e.to_string())?;
    let sos = sos::from_zpk(&controller_d.zpk, s.ts_s).map_err(|e| e.to_string())?;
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
