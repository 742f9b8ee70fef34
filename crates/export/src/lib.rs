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
//! A controller with several channels (a reference path `C_r` and one
//! feedback channel per measured angle, [`design::controller`]) is exported
//! channel by channel: [`channels`].
//!
//! A planned move (`flexloop move --out MOVE.json`) is exported beside the
//! controller: [`motion`].
//!
//! Modules: [`discrete`] (Tustin/ZOH discretization), [`sos`] (second-order
//! sections and their simulation), [`wplane`] (the sections and z-domain
//! coefficients mapped into the w-plane, to measure how well they reproduce
//! the controller), [`render`] (output formats). The sampled loop itself
//! (the w-plane from the continuous data, its margins and the Nyquist limit)
//! is analysed by [`plant::sampled`].
//!
//! A sample time must be at most π/ω_max (Nyquist, [`sampled::max_sample_time`])
//! and large enough that the coefficients an export prints still describe the
//! controller: see [`CoefficientAccuracy`].

pub mod channels;
pub mod consistency;
pub mod discrete;
pub mod fixed;
pub mod fixed_law;
pub mod formats;
pub mod law;
pub mod motion;
pub mod realization;
pub mod render;
pub mod rounding;
#[cfg(test)]
mod sampled_check;
pub mod sil;
pub mod sos;
pub mod wplane;

pub use channels::{ChannelExport, ChannelRole};
use design::result_file::ResultFile;
use discrete::{Discretized, Method};
use plant::fmt_input;
use plant::sampled::wplane::{max_rel_deviation, zoh_w, WTf};
use plant::sampled::{self, SampledMargins};
use plant::Margins;
use plant::TransferFunction;
use plant::{fmt_g, Zpk};
use serde::Serialize;
use sos::{PrecisionCheck, Sos};
use wplane::{sos_w, z_tf_w};

/// The requested sampling of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Sample time, s.
    pub ts_s: f64,
    /// Discretization of the controller (the plant is always ZOH).
    pub method: Method,
    /// The output prints the controller as expanded polynomials in z
    /// (python, matlab), so those must be accurate too, not only the
    /// sections ([`CoefficientAccuracy`]).
    pub polynomials: bool,
}

/// One model of the set with its loop margins.
#[derive(Debug, Clone)]
pub struct ModelExport {
    /// Label from the result file, e.g. "k=31".
    pub label: String,
    /// The plant (of a controller with several channels: the path to the
    /// link angle, `G_link`).
    pub plant: TransferFunction,
    /// The path from the plant input to the motor angle, `G_motor` (a
    /// model with the motor angle measured, for a controller with a motor
    /// channel; None otherwise).
    pub motor_plant: Option<TransferFunction>,
    /// Margins of the continuous loop `C·G` (several channels: of the loop
    /// broken at the plant input, `L = C_link·G_link + C_motor·G_motor`).
    pub continuous: Margins,
    /// Margins of the sampled loop `Cd·Gd·z⁻ᵈ` (with a sampling; d the
    /// specification's computation delay, [`ExportModel::delay_samples`]).
    pub sampled: Option<SampledMargins>,
    /// Margins of the sampled loop with the controller's section coefficients
    /// rounded to single precision (what a `float` build really implements).
    pub sampled_f32: Option<SampledMargins>,
    /// Step-response metrics of the continuous closed loop `CG/(1+CG)` (MATLAB
    /// `stepinfo` definitions; several channels: of the reference path
    /// `y/r = C_r·G_link/(1 + L)`), None when they cannot be computed.
    pub step: Option<plant::StepInfo>,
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
    /// The sample-time limit `π/ω_max`, s, and where ω_max comes from
    /// (over every channel of the controller and every plant path).
    pub ts_max_s: f64,
    /// The fastest relevant dynamics, rad/s.
    pub fastest_rad_s: f64,
    /// Which system holds them.
    pub fastest_in: String,
    /// How well the printed f64 coefficients reproduce the discretized controller.
    pub accuracy: CoefficientAccuracy,
}

/// Required agreement of the response of printed coefficients with the
/// discretized controller's ([`CoefficientAccuracy`]): 1e-4 relative, so each
/// printed sampled-loop margin holds for the printed coefficients to about
/// 0.006° and 0.001 dB.
pub const COEFFICIENT_TOLERANCE: f64 = 1e-4;

/// How well the coefficients an export prints, as the f64 values it prints,
/// reproduce the discretized controller `Cd(e^{jωT})` (computed without them,
/// [`plant::sampled::wplane`]): the largest relative deviation `|H − Cd|/|Cd|` of their
/// frequency response over a grid of ω in (0, π/Ts) — 240 log-spaced points
/// from a hundredth of the slowest non-zero pole or zero of the controller and
/// plants, plus every such pole and zero frequency — evaluated exactly from
/// the rounded coefficients (Taylor shift to z − 1 in double-double).
///
/// Why it limits Ts from below: a root `s` sits at `z − 1 ≈ s·Ts`, and an
/// f64 coefficient near ±1 or ±2 resolves that offset only to ε ≈ 2.2e-16;
/// a section with two roots near z = 1 is off by about `ε/|s₁s₂|Ts²`, the
/// expanded polynomial of a cluster of k roots by `ε/Π|sᵢTs|`. The export
/// refuses a sample time at which the sections are off by more than
/// [`COEFFICIENT_TOLERANCE`] (naming `--ts`, its value and the smallest
/// accurate one); python and matlab, which print the expanded polynomials
/// ([`Sampling::polynomials`]), also refuse when those are off; text and json
/// then leave them out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoefficientAccuracy {
    /// Largest relative deviation of the second-order sections (f64).
    pub sos_max_rel_error: f64,
    /// Where it occurs, rad/s.
    pub sos_worst_freq_rad_s: f64,
    /// Largest relative deviation of the expanded num/den in z (f64).
    pub tf_max_rel_error: f64,
    /// Where it occurs, rad/s.
    pub tf_worst_freq_rad_s: f64,
}

impl CoefficientAccuracy {
    /// The expanded num/den in z reproduce the controller within tolerance.
    pub fn tf_ok(&self) -> bool {
        self.tf_max_rel_error <= COEFFICIENT_TOLERANCE
    }
    /// The sections reproduce the controller within tolerance.
    pub fn sos_ok(&self) -> bool {
        self.sos_max_rel_error <= COEFFICIENT_TOLERANCE
    }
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
    /// Named parameters `(name, value, unit)`, the unit as shown
    /// ([`design::structure::parameter_unit`]).
    pub parameters: Vec<(String, f64, String)>,
    /// Whether the controller meets the requirements on every model,
    /// recomputed here ([`design::evaluate::certify`]) — never the file's
    /// own flag, which an edit of the coefficients would leave stale.
    pub certified: bool,
    /// The continuous controller (several channels: the link channel
    /// `C_link`, as the result file's `controller.num/den`).
    pub controller: TransferFunction,
    /// Its zero-pole-gain form.
    pub controller_zpk: Zpk,
    /// A controller with several channels or a reference path of its own:
    /// every channel, the reference path `C_r` first, then the link and
    /// motor channels ([`channels`]); empty for the one-degree-of-freedom
    /// controller `C` of one sensor (all of it is then in `controller`).
    pub channels: Vec<ChannelExport>,
    /// Models of the set.
    pub models: Vec<ModelExport>,
    /// The discrete controller, when a sampling was requested (several
    /// channels: the link channel's; every channel's is in `channels`).
    pub discrete: Option<DiscreteExport>,
    /// The design's required gain margin (every phase crossover at least this
    /// far from 0 dB), dB.
    pub required_gain_margin_db: f64,
    /// The design's required |PM| at every gain crossover, degrees.
    pub required_phase_margin_deg: f64,
    /// Computation delay of the sampled loop, whole samples: the
    /// specification's `delay_samples` (the sampled loops are
    /// `Cd·ZOH(G)·z⁻ᵈ`, the loop the design's acceptance checks).
    pub delay_samples: u32,
    /// How the control law is implemented ([`realization`]): for a
    /// controller with several channels, the integral action shared by C_r
    /// and C_link realized once, on the error, when it can be.
    pub realization: realization::Realization,
    /// Float vs double of the implemented law of a controller with several
    /// channels on unit steps into its inputs ([`realization::law_precision`];
    /// empty without a sampling or for one channel).
    pub law_precision: Vec<(&'static str, PrecisionCheck)>,
    /// A planned move exported beside the controller ([`motion`]): its
    /// reference and feedforward, and the law that tracks it.
    pub motion: Option<design::moves::MovePlan>,
    /// The complete law an embedded target runs ([`law`]; with a sampling).
    pub law: Option<law::ImplementedLaw>,
    /// Why there is no law despite a sampling.
    pub law_error: Option<String>,
    /// The arithmetic the generated code uses (c, rust).
    pub numeric: law::Numeric,
    /// The law as that arithmetic rounds it, checked over the box
    /// ([`rounding`]; after [`ExportModel::check_rounding`]).
    pub rounding: Option<rounding::RoundingCheck>,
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
    /// The labels of the models whose sampled loop fails the design's
    /// specification (closed loop stable, GM and PM at every crossover,
    /// [`render::spec_failures`]); empty without a sample time.
    pub fn sampled_failing(&self) -> Vec<&str> {
        self.models
            .iter()
            .filter(|x| {
                x.sampled.as_ref().is_some_and(|sm| {
                    !render::spec_failures(
                        &sm.margins,
                        self.required_gain_margin_db,
                        self.required_phase_margin_deg,
                    )
                    .is_empty()
                })
            })
            .map(|x| x.label.as_str())
            .collect()
    }

    /// Build from a result file. A sample time must be finite, positive, at
    /// most `π/ω_max` (see [`sampled::max_sample_time`]) and large enough
    /// for the second-order sections to be accurate ([`CoefficientAccuracy`]);
    /// those errors are [`ExportError::Sampling`], every other one
    /// [`ExportError::Result`].
    pub fn build(
        result: &ResultFile,
        source: &str,
        sampling: Option<Sampling>,
    ) -> Result<ExportModel, ExportError> {
        let res = ExportError::Result;
        let k = result.controller().map_err(|e| res(e.to_string()))?;
        let Some(controller) = k.as_single().cloned() else {
            return channels::build(result, source, sampling, &k);
        };
        consistency::check_parameters(result).map_err(res)?;
        let controller_zpk = controller.zpk().map_err(|e| res(format!("controller: {e}")))?;
        let plants = plant_list(result)?;
        let discrete = match sampling {
            None => None,
            Some(s) => Some(discretize_controller(&controller, &plants, s)?),
        };
        let members = member_list(result)?;
        let certified = certified(&k, &members, result);
        let delay_samples = result.requirements.delay_samples;
        let mut models = Vec::new();
        for (label, g) in plants {
            let l = controller.series(&g);
            let continuous = plant::margins(&l).map_err(|e| res(format!("{label}: margins: {e}")))?;
            let (sampled, sampled_f32) = match &discrete {
                None => (None, None),
                Some(d) => {
                    let ts = d.sampling.ts_s;
                    // The sample time passed the up-front checks: a failure here
                    // comes from this model and this sample time together.
                    let at = |what: &str, e: &dyn std::fmt::Display| {
                        res(format!("{label}: sampled with --ts {} s: {what}: {e}", fmt_input(ts)))
                    };
                    // The plant by ZOH with the specification's computation
                    // delay z⁻ᵈ, formed as the design's acceptance forms it
                    // (design::evaluate::PreparedPlant), so that with Tustin the
                    // loop is the one the design certified.
                    let gd = zoh_w(&g, ts)
                        .map_err(|e| at("ZOH", &e))?
                        .series(&sampled::delay_w(delay_samples, ts));
                    let sm = |cw: &WTf| {
                        sampled::sampled_margins(&cw.series(&gd)).map_err(|e| at("sampled margins", &e))
                    };
                    let c32 = sos_w(&d.sos.rounded_to_f32());
                    (Some(sm(&d.controller.w)?), Some(sm(&c32)?))
                }
            };
            let step = l.unity_feedback().ok().and_then(|t| plant::step_info(&t).ok());
            models.push(ModelExport {
                label,
                plant: g,
                motor_plant: None,
                continuous,
                sampled,
                sampled_f32,
                step,
            });
        }
        Ok(ExportModel {
            source: source.to_string(),
            structure: result.structure.clone(),
            formula: result.formula.clone(),
            parameters: parameter_list(result),
            certified,
            controller,
            controller_zpk,
            channels: Vec::new(),
            models,
            discrete,
            required_gain_margin_db: result.requirements.gain_margin_db,
            required_phase_margin_deg: result.requirements.phase_margin_deg,
            delay_samples,
            realization: realization::Realization::Channels,
            law_precision: Vec::new(),
            motion: None,
            law: None,
            law_error: None,
            numeric: law::Numeric::F64,
            rounding: None,
        }
        .with_law(result))
    }

    /// This model with its complete law built (with a sampling; back-calculation
    /// anti-windup). A law that cannot be built is left out.
    pub(crate) fn with_law(mut self, result: &ResultFile) -> ExportModel {
        if self.discrete.is_some() {
            match law::ImplementedLaw::build(&self, result, law::AntiWindup::BackCalculation(None)) {
                Ok(l) => self.law = Some(l),
                Err(e) => self.law_error = Some(e.to_string()),
            }
        }
        self
    }

    /// Use `aw` for the law's anti-windup.
    pub fn set_anti_windup(&mut self, aw: law::AntiWindup) {
        if let Some(l) = &mut self.law {
            l.anti_windup = aw;
        }
    }
}

/// The plant of the arm (its inputs are angles, its output a torque).
fn is_arm(result: &ResultFile) -> bool {
    matches!(result.plant, design::model_set::PlantSpec::FlexibleJoint(_))
}

/// The named parameters `(name, value, unit as shown)`.
fn parameter_list(result: &ResultFile) -> Vec<(String, f64, String)> {
    let arm = is_arm(result);
    result
        .parameters
        .iter()
        .map(|p| (p.name.clone(), p.value, design::structure::parameter_unit(&p.name, &p.unit, arm)))
        .collect()
}

/// Every model's plant `(label, G)`, checked (errors name `models[i].plant`).
fn plant_list(result: &ResultFile) -> Result<Vec<(String, TransferFunction)>, ExportError> {
    let res = ExportError::Result;
    let mut plants = Vec::new();
    for (i, m) in result.models.iter().enumerate() {
        let g = TransferFunction::new(&m.plant.num, &m.plant.den)
            .map_err(|e| res(format!("models[{i}].plant: {e}")))?;
        g.require_proper(&format!("models[{i}].plant")).map_err(|e| res(e.to_string()))?;
        plants.push((m.label.clone(), g));
    }
    Ok(plants)
}

/// Every model as a family member (errors name `models[i]`).
fn member_list(result: &ResultFile) -> Result<Vec<design::controller::PlantMember>, ExportError> {
    result
        .models
        .iter()
        .enumerate()
        .map(|(i, m)| m.member().map_err(|e| ExportError::Result(format!("models[{i}]: {e}"))))
        .collect()
}

/// Whether `k` meets the requirements on every member, recomputed
/// ([`design::evaluate::certify_members`]); false when it cannot be decided.
fn certified(
    k: &design::controller::Controller,
    members: &[design::controller::PlantMember],
    result: &ResultFile,
) -> bool {
    design::evaluate::certify_members(k, members, &result.requirements, result.objective)
        .map(|c| c.certified)
        .unwrap_or(false)
}

/// A relative error for a message: its value, or, when not finite, what
/// that means.
fn fmt_rel_error(e: f64) -> String {
    if e.is_finite() {
        fmt_g(e)
    } else {
        "no accuracy at all (their evaluation overflows double precision)".into()
    }
}

fn discretize_controller(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
    s: Sampling,
) -> Result<DiscreteExport, ExportError> {
    let limit = sampling_limit(&[("controller".to_string(), controller)], plants, s)?;
    discretize_channel(controller, plants, s, limit, None, "controller", "")
}

/// The sample-time limit `(π/ω_max, ω_max, where)` over every controller
/// channel `(what, C)` and plant, once `s.ts_s` is checked to be a positive
/// sample time at most that limit (Nyquist).
fn sampling_limit(
    controllers: &[(String, &TransferFunction)],
    plants: &[(String, TransferFunction)],
    s: Sampling,
) -> Result<(f64, f64, String), ExportError> {
    let flag = ExportError::Sampling;
    let ts = fmt_input(s.ts_s);
    if !(s.ts_s.is_finite() && s.ts_s > 0.0) {
        return Err(flag(format!("--ts: {ts} is not a positive sample time in seconds")));
    }
    let roots_err = |e: plant::PlantError| ExportError::Result(e.to_string());
    let mut limit: Option<(f64, f64, String)> = None;
    for (what, c) in controllers {
        let (t, w, mut at) = sampled::max_sample_time(c, plants).map_err(roots_err)?;
        if at == "controller" {
            at.clone_from(what);
        }
        if limit.as_ref().is_none_or(|l| t < l.0) {
            limit = Some((t, w, at));
        }
    }
    let (ts_max_s, fastest_rad_s, fastest_in) =
        limit.ok_or_else(|| ExportError::Result("controller: no channel".into()))?;
    if s.ts_s > ts_max_s {
        return Err(flag(format!(
            "--ts: {ts} s is above the Nyquist limit π/ω_max = {:.6} s (fastest dynamics {:.6} rad/s in the {}); sample at least {:.1} Hz, preferably 10× faster",
            ts_max_s,
            fastest_rad_s,
            fastest_in,
            1.0 / ts_max_s
        )));
    }
    Ok((ts_max_s, fastest_rad_s, fastest_in))
}

/// Discretize one controller channel at `s` under the sample-time limit
/// `limit` ([`sampling_limit`]): the discretization, its sections, the
/// coefficient-accuracy check ([`CoefficientAccuracy`]) and the
/// single-precision check. `common_limit`, for a channel of several, is the
/// smallest accepted sample time of them all ([`smallest_accurate_channels_ts`]);
/// None: the channel's own. `field` names the channel in a result error
/// ("controller", "controller.motor"); `of` is appended to what a
/// sampling error says is inaccurate ("" for the one controller, " of the
/// motor channel C_motor").
fn discretize_channel(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
    s: Sampling,
    limit: (f64, f64, String),
    common_limit: Option<Option<f64>>,
    field: &str,
    of: &str,
) -> Result<DiscreteExport, ExportError> {
    let flag = ExportError::Sampling;
    let ts = fmt_input(s.ts_s);
    let roots_err = |e: plant::PlantError| ExportError::Result(e.to_string());
    let (ts_max_s, fastest_rad_s, fastest_in) = limit;
    let hi = accuracy_search_limit(ts_max_s, s)?;
    let roots = root_frequencies(controller, plants).map_err(roots_err)?;
    let at = |e: plant::PlantError| ExportError::Result(format!("{field}: sampled with --ts {ts} s: {e}"));
    let need = |a: &CoefficientAccuracy| a.sos_ok() && (!s.polynomials || a.tf_ok());
    // One rule, the same on every call: the smallest accepted sample time is
    // a function of the controller, plants, method and format alone
    // ([`smallest_accurate_ts`]; of several channels, the largest of theirs,
    // `common_limit`); a --ts below it is refused even when the check at
    // that --ts alone happens to pass.
    let limit = match common_limit {
        Some(l) => l,
        None => smallest_accurate_ts(controller, s, &roots, hi, need),
    };
    let above_limit = limit.is_some_and(|t| s.ts_s >= t);
    let (controller_d, sos, accuracy) = match check_coefficients(controller, s, &roots) {
        Ok((cd, sos, a)) if need(&a) && above_limit => (cd, sos, a),
        checked => {
            let (what, alternative) = match (&checked, limit) {
                (Err(e), None) => return Err(at(e.clone())),
                (Err(e), Some(_)) => {
                    (format!("the discretized controller cannot be formed in double precision ({e})"), "")
                }
                (Ok((_, _, a)), Some(t)) if need(a) => (
                    format!(
                        "it is below {} s, the smallest sample time at which the printed double-precision coefficients reproduce the discretized controller to {COEFFICIENT_TOLERANCE:e} (checked at it and up to twice it; here the worst relative deviation is {})",
                        fmt_ts(t),
                        fmt_rel_error(if s.polynomials { a.sos_max_rel_error.max(a.tf_max_rel_error) } else { a.sos_max_rel_error })
                    ),
                    "",
                ),
                (Ok((_, _, a)), None) if need(a) => (
                    "the printed double-precision coefficients are accurate at this --ts but not reliably so (at the limit π/ω_max they are not)".to_string(),
                    "",
                ),
                (Ok((_, _, a)), _) if !a.sos_ok() => (
                    format!(
                        "in double precision the second-order sections reproduce the discretized controller only to {} (relative, worst at {} rad/s; {COEFFICIENT_TOLERANCE:e} needed)",
                        fmt_rel_error(a.sos_max_rel_error),
                        fmt_g(a.sos_worst_freq_rad_s)
                    ),
                    "",
                ),
                (Ok((_, _, a)), _) => (
                    format!(
                        "in double precision the expanded num/den in z that --format python and matlab print reproduce the discretized controller only to {} (relative, worst at {} rad/s; {COEFFICIENT_TOLERANCE:e} needed)",
                        fmt_rel_error(a.tf_max_rel_error),
                        fmt_g(a.tf_worst_freq_rad_s)
                    ),
                    ", or --format c, json or text, whose second-order sections are accurate at this --ts",
                ),
            };
            // A prewarp frequency near Nyquist is the cause, not the sample
            // time: the map stretches every frequency by tan(ωp·Ts/2)/(ωp·Ts/2).
            if let Method::Tustin { prewarp_rad_s: Some(wp) } = s.method {
                let half = 0.5 * wp * s.ts_s;
                if half > 0.25 * std::f64::consts::PI {
                    return Err(flag(format!(
                        "--prewarp: {} rad/s is {:.4} % of the Nyquist frequency π/Ts = {} rad/s (--ts {ts} s): the prewarped Tustin map stretches frequencies by tan(ωp·Ts/2)/(ωp·Ts/2) = {}, and {what}{of}; use a prewarp frequency well below π/Ts",
                        fmt_g(wp),
                        100.0 * wp * s.ts_s / std::f64::consts::PI,
                        fmt_g(std::f64::consts::PI / s.ts_s),
                        fmt_g(half.tan() / half),
                    )));
                }
            }
            let slowest = slowest_rad_s(controller).map_err(roots_err)?;
            let advice = match limit {
                Some(t) if s.ts_s >= t => format!(
                    "the smallest accurate --ts is {} s, but not every sample time above it is accurate: use a somewhat larger one{alternative}",
                    fmt_ts(t)
                ),
                Some(t) => format!("use --ts ≥ {} s{alternative}", fmt_ts(t)),
                None => {
                    format!("no sample time up to the limit {} s is accurate enough{alternative}", fmt_g(hi))
                }
            };
            return Err(flag(format!(
                "--ts {ts} s is too small for the exported coefficients{of}: {what}, the controller's slowest pole or zero ({} rad/s) lying only |s·Ts| = {} from z = 1; {advice}",
                fmt_g(slowest),
                fmt_g(slowest * s.ts_s),
            )));
        }
    };
    let precision = sos::precision_check(&sos, precision_check_samples(s.ts_s));
    Ok(DiscreteExport {
        sampling: s,
        controller: controller_d,
        sos,
        precision,
        ts_max_s,
        fastest_rad_s,
        fastest_in,
        accuracy,
    })
}

/// The largest sample time the accuracy search considers: the Nyquist limit
/// `ts_max_s`, and with a prewarped Tustin map below π/ωp (whose constant
/// must exist at `s.ts_s`: else a `--prewarp` error).
fn accuracy_search_limit(ts_max_s: f64, s: Sampling) -> Result<f64, ExportError> {
    let mut hi = ts_max_s;
    if let Method::Tustin { prewarp_rad_s: Some(wp) } = s.method {
        discrete::tustin_constant(s.ts_s, Some(wp))
            .map_err(|e| ExportError::Sampling(format!("--prewarp: {e}")))?;
        hi = hi.min(0.999 * std::f64::consts::PI / wp);
    }
    Ok(hi)
}

/// The smallest sample time accepted for every one of `controllers`
/// together: the largest of their own ([`smallest_accurate_ts`]), None when
/// one of them has none up to the limit.
fn smallest_accurate_channels_ts(
    controllers: &[&TransferFunction],
    plants: &[(String, TransferFunction)],
    s: Sampling,
    ts_max_s: f64,
) -> Result<Option<f64>, ExportError> {
    let hi = accuracy_search_limit(ts_max_s, s)?;
    let need = |a: &CoefficientAccuracy| a.sos_ok() && (!s.polynomials || a.tf_ok());
    let mut out = Some(0.0f64);
    for c in controllers {
        let roots = root_frequencies(c, plants).map_err(|e| ExportError::Result(e.to_string()))?;
        out = match (out, smallest_accurate_ts(c, s, &roots, hi, need)) {
            (Some(a), Some(b)) => Some(a.max(b)),
            _ => None,
        };
    }
    Ok(out)
}

/// Magnitudes (rad/s) of every pole and zero of the controller and the plants.
pub(crate) fn root_frequencies(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
) -> Result<Vec<f64>, plant::PlantError> {
    let mut out = Vec::new();
    for g in std::iter::once(controller).chain(plants.iter().map(|(_, g)| g)) {
        out.extend(g.poles()?.into_iter().chain(g.zeros()?).map(|r| r.norm()));
    }
    Ok(out)
}

/// The smallest magnitude (rad/s) of a non-zero pole or zero of `g` (∞ if none).
fn slowest_rad_s(g: &TransferFunction) -> Result<f64, plant::PlantError> {
    Ok(g.poles()?
        .into_iter()
        .chain(g.zeros()?)
        .map(|r| r.norm())
        .filter(|&r| r > 0.0)
        .fold(f64::INFINITY, f64::min))
}

/// The frequencies (rad/s) of the [`CoefficientAccuracy`] grid at `ts_s`.
fn check_frequencies(roots: &[f64], ts_s: f64) -> Vec<f64> {
    let wn = std::f64::consts::PI / ts_s;
    let slowest = roots.iter().copied().filter(|&r| r > 0.0).fold(f64::INFINITY, f64::min);
    let lo = if slowest.is_finite() { 0.01 * slowest } else { 1e-3 * wn }.min(1e-3 * wn);
    let hi = 0.999 * wn;
    let n = 240;
    let mut f: Vec<f64> = (0..n).map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64)).collect();
    f.extend(roots.iter().copied().filter(|&r| r > 0.0 && r < hi));
    f
}

/// Discretize, build the sections and measure how well the printed
/// coefficients reproduce the controller ([`CoefficientAccuracy`]).
pub(crate) fn check_coefficients(
    controller: &TransferFunction,
    s: Sampling,
    roots: &[f64],
) -> Result<(Discretized, Sos, CoefficientAccuracy), plant::PlantError> {
    // Offsets |s·Ts| below 1e-30 underflow the x = z − 1 form long before
    // anything is computed (and are 20 decades below what f64 sections hold).
    let slowest = slowest_rad_s(controller)?;
    if slowest * s.ts_s < 1e-30 {
        return Err(plant::PlantError::Numerical {
            what: "the x = z − 1 form underflows below |s·Ts| = 1e-30".into(),
        });
    }
    let cd = discrete::discretize(controller, s.ts_s, s.method)?;
    let sos = sos::from_zpk(&cd.zpk, s.ts_s)?;
    let freqs = check_frequencies(roots, s.ts_s);
    let (sos_e, sos_w) = max_rel_deviation(&sos_w(&sos), &cd.w, &freqs);
    let (tf_e, tf_w) = max_rel_deviation(&z_tf_w(&cd.tf), &cd.w, &freqs);
    let accuracy = CoefficientAccuracy {
        sos_max_rel_error: sos_e,
        sos_worst_freq_rad_s: sos_w,
        tf_max_rel_error: tf_e,
        tf_worst_freq_rad_s: tf_w,
    };
    Ok((cd, sos, accuracy))
}

/// The candidate sample times of [`smallest_accurate_ts`]: every decimal of
/// two significant digits, index `i` ↦ `(10 + i mod 90)/10 · 10^(i div 90)`,
/// as the f64 nearest that decimal (what `--ts` parses the printed
/// suggestion to, so that the suggestion itself is accepted).
fn ts_candidate(i: i64) -> f64 {
    let (e, m) = (i.div_euclid(90), 10 + i.rem_euclid(90));
    format!("{}.{}e{}", m / 10, m % 10, e).parse().unwrap_or(f64::NAN)
}

/// The index of the largest candidate ≤ `t` (t finite and positive).
fn ts_candidate_floor(t: f64) -> i64 {
    let e = t.log10().floor() as i64;
    let mut i = e * 90 + ((t / 10f64.powi(e as i32) * 10.0).floor() as i64 - 10).clamp(0, 89);
    while ts_candidate(i) > t {
        i -= 1;
    }
    while ts_candidate(i + 1) <= t {
        i += 1;
    }
    i
}

/// The smallest sample time an export accepts, a deterministic function of
/// the controller, the plants' root frequencies, the method, the format
/// (`ok`) and the upper limit `hi` — not of the `--ts` asked for: the
/// smallest two-significant-digit candidate ([`ts_candidate`]) at which the
/// check `ok` ([`check_coefficients`]) holds at it and at 1.25, 1.6 and 2
/// times it (just above the boundary the error is rounding noise), found by
/// bisection over the fixed candidate grid between the underflow bound
/// |s·Ts| = 1e-30 and `hi`. When no candidate up to `hi` qualifies, `hi`
/// itself if it passes, else None.
fn smallest_accurate_ts(
    controller: &TransferFunction,
    s: Sampling,
    roots: &[f64],
    hi: f64,
    ok: impl Fn(&CoefficientAccuracy) -> bool,
) -> Option<f64> {
    let good = |t: f64| matches!(check_coefficients(controller, Sampling { ts_s: t, ..s }, roots), Ok((_, _, a)) if ok(&a));
    if !(hi.is_finite() && hi > 0.0) {
        return None;
    }
    let robust = |i: i64| {
        let t = ts_candidate(i);
        t <= hi && [1.0, 1.25, 1.6, 2.0].iter().all(|&f| good((t * f).min(hi)))
    };
    let slowest = slowest_rad_s(controller).ok()?;
    let floor = if slowest.is_finite() { (1e-30 / slowest).max(hi * 1e-300) } else { hi * 1e-300 };
    let mut top = ts_candidate_floor(hi);
    if !robust(top) {
        return good(hi).then_some(hi);
    }
    let mut bottom = ts_candidate_floor(floor.max(f64::MIN_POSITIVE));
    if robust(bottom) {
        return Some(ts_candidate(bottom));
    }
    // robust(top), !robust(bottom)
    while top - bottom > 1 {
        let mid = bottom + (top - bottom) / 2;
        if robust(mid) {
            top = mid;
        } else {
            bottom = mid;
        }
    }
    Some(ts_candidate(top))
}

/// A suggested sample time: 2 significant digits (`2.3e-6`) when that is
/// the value (a [`ts_candidate`]), else every digit (the limit itself), so
/// that the printed value parses back to the accepted one.
fn fmt_ts(t: f64) -> String {
    let short = format!("{t:.1e}");
    if short.parse::<f64>() == Ok(t) {
        short
    } else {
        fmt_input(t)
    }
}
