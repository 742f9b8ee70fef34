//! A controller with several channels ([`design::controller`]): the control
//! law
//!
//! `u = C_r(s)·r − C_link(s)·qa − C_motor(s)·qm`
//!
//! (r the reference of the link angle, qa the measured link angle, qm the
//! measured motor angle, u the motor torque; for a plant other than the arm
//! `u = C_r·r − C_link·y`), exported channel by channel. Each channel is a
//! transfer function of its own: with a sample time it is discretized,
//! factored into second-order sections and checked (coefficient accuracy,
//! single precision) exactly as the one controller of a one-channel design
//! is ([`crate::DiscreteExport`]), under one sample-time limit π/ω_max over
//! every channel and every plant path (link and motor angle); the smallest
//! accepted sample time is the largest of the channels' own, so that the
//! one a refusal suggests is accepted for every channel.
//!
//! The margins of each model are those of the loop broken at the plant
//! input, `L = C_link·G_link + C_motor·G_motor` ([`Controller::loop_gain`]);
//! sampled, `Lw = Σᵢ Cwᵢ·ZOH(Gᵢ)·z⁻ᵈ` ([`plant::sampled::loop_at_input_w`],
//! formed as the design's evaluation forms it), and again with every
//! channel's sections rounded to single precision. The step metrics are
//! those of the reference path `y/r = C_r·G_link/(1 + L)`
//! ([`Controller::closed_loop`]).

use crate::{
    certified, discretize_channel, is_arm, member_list, parameter_list, plant_list, sampling_limit,
    smallest_accurate_channels_ts, DiscreteExport, ExportError, ExportModel, ModelExport, Sampling,
};
use design::controller::{Controller, ReferencePath};
use design::result_file::ResultFile;
use plant::fmt_input;
use plant::sampled::wplane::{zoh_w, WTf};
use plant::sampled::{self, SampledMargins};
use plant::{TransferFunction, Zpk};
use serde::Serialize;

/// Which term of the control law a channel is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChannelRole {
    /// The reference path `C_r`, on the reference r (added).
    Reference,
    /// The link channel `C_link`, on the measured link angle qa (subtracted).
    Link,
    /// The motor channel `C_motor`, on the measured motor angle qm (subtracted).
    Motor,
}

impl ChannelRole {
    /// The key of the channel in the result file and the JSON export.
    pub fn key(self) -> &'static str {
        match self {
            ChannelRole::Reference => "reference",
            ChannelRole::Link => "link",
            ChannelRole::Motor => "motor",
        }
    }

    /// The channel's symbol in the control law.
    pub fn symbol(self) -> &'static str {
        match self {
            ChannelRole::Reference => "C_r",
            ChannelRole::Link => "C_link",
            ChannelRole::Motor => "C_motor",
        }
    }

    /// The result-file field holding its coefficients (errors name it).
    pub fn field(self) -> &'static str {
        match self {
            ChannelRole::Reference => "controller.reference",
            ChannelRole::Link => "controller",
            ChannelRole::Motor => "controller.motor",
        }
    }

    /// +1 for the reference path, −1 for a feedback channel: `u = Σ sign·C(input)`.
    pub fn sign(self) -> f64 {
        match self {
            ChannelRole::Reference => 1.0,
            ChannelRole::Link | ChannelRole::Motor => -1.0,
        }
    }

    /// "the motor channel C_motor".
    pub fn describe(self) -> String {
        format!("{} channel {}", self.key(), self.symbol())
    }
}

/// One channel of the controller.
#[derive(Debug, Clone)]
pub struct ChannelExport {
    /// Which term of the control law it is.
    pub role: ChannelRole,
    /// The name of its input in generated code: "r", "qa", "qm" ("y" for
    /// the output of a plant other than the arm).
    pub input: &'static str,
    /// What that input is, with its unit.
    pub input_doc: &'static str,
    /// The continuous channel (descending powers of s).
    pub tf: TransferFunction,
    /// Its zero-pole-gain form.
    pub zpk: Zpk,
    /// The discretized channel, its sections and checks (with a sampling).
    pub discrete: Option<DiscreteExport>,
}

/// The channels of `k`: the reference path (C_link again for error
/// feedback, `u = C_link·(r − qa) − …`), then one per feedback signal.
fn channel_list(k: &Controller) -> Result<Vec<(ChannelRole, TransferFunction)>, ExportError> {
    if k.feedback().len() > 2 {
        return Err(ExportError::Result(format!(
            "controller: {} feedback channels; an export handles the link and the motor channel",
            k.feedback().len()
        )));
    }
    let reference = match k.reference() {
        ReferencePath::Error => k.feedback()[0].clone(),
        ReferencePath::Filter(cr) => (**cr).clone(),
    };
    let mut out = vec![(ChannelRole::Reference, reference)];
    out.push((ChannelRole::Link, k.feedback()[0].clone()));
    if let Some(m) = k.feedback().get(1) {
        out.push((ChannelRole::Motor, m.clone()));
    }
    Ok(out)
}

/// The input of a channel and what it is.
fn input_of(role: ChannelRole, arm: bool) -> (&'static str, &'static str) {
    match (role, arm) {
        (ChannelRole::Reference, true) => ("r", "reference of the link angle, rad"),
        (ChannelRole::Reference, false) => ("r", "reference of the plant output"),
        (ChannelRole::Link, true) => ("qa", "measured link angle, rad"),
        (ChannelRole::Link, false) => ("y", "measured plant output"),
        (ChannelRole::Motor, _) => ("qm", "measured motor angle, rad"),
    }
}

/// [`ExportModel::build`] for a controller with several channels or a
/// reference path of its own (module doc).
pub(crate) fn build(
    result: &ResultFile,
    source: &str,
    sampling: Option<Sampling>,
    k: &Controller,
) -> Result<ExportModel, ExportError> {
    let res = ExportError::Result;
    crate::consistency::check_parameters(result).map_err(res)?;
    let arm = is_arm(result);
    let list = channel_list(k)?;
    let mut zpks = Vec::new();
    for (role, tf) in &list {
        zpks.push(tf.zpk().map_err(|e| res(format!("{}: {e}", role.field())))?);
    }
    let plants = plant_list(result)?;
    let members = member_list(result)?;
    let signals = k.feedback().len();
    for (i, m) in members.iter().enumerate() {
        if m.signals() != signals {
            let field = if signals > m.signals() { "motor_num" } else { "plant" };
            return Err(res(format!(
                "models[{i}].{field}: the model measures {} signal(s), the controller has {signals} feedback channel(s) (controller.motor is the motor angle's)",
                m.signals()
            )));
        }
    }
    // Every plant path: the link angle's and the motor angle's.
    let mut paths = plants.clone();
    for ((label, _), m) in plants.iter().zip(&members) {
        for j in 1..m.signals() {
            let g = m.transfer_function(j).map_err(|e| res(format!("{label}: motor_num: {e}")))?;
            paths.push((format!("{label} (motor angle)"), g));
        }
    }
    let discrete: Option<Vec<DiscreteExport>> = match sampling {
        None => None,
        Some(s) => {
            let named: Vec<(String, &TransferFunction)> =
                list.iter().map(|(r, tf)| (format!("controller's {}", r.describe()), tf)).collect();
            let limit = sampling_limit(&named, &paths, s)?;
            let tfs: Vec<&TransferFunction> = list.iter().map(|(_, tf)| tf).collect();
            let common = smallest_accurate_channels_ts(&tfs, &paths, s, limit.0)?;
            let mut out = Vec::new();
            for (role, tf) in &list {
                let of = format!(" of the {}", role.describe());
                out.push(discretize_channel(tf, &paths, s, limit.clone(), Some(common), role.field(), &of)?);
            }
            Some(out)
        }
    };
    let channels: Vec<ChannelExport> = list
        .into_iter()
        .zip(zpks)
        .enumerate()
        .map(|(i, ((role, tf), zpk))| {
            let (input, input_doc) = input_of(role, arm);
            let discrete = discrete.as_ref().map(|d| d[i].clone());
            ChannelExport { role, input, input_doc, tf, zpk, discrete }
        })
        .collect();
    let feedback: Vec<&ChannelExport> =
        channels.iter().filter(|c| c.role != ChannelRole::Reference).collect();
    let delay_samples = result.requirements.delay_samples;
    let mut models = Vec::new();
    for ((label, g), member) in plants.into_iter().zip(&members) {
        let l = k.loop_gain(member).map_err(|e| res(format!("{label}: loop at the plant input: {e}")))?;
        let continuous = plant::margins(&l).map_err(|e| res(format!("{label}: margins: {e}")))?;
        let (sampled, sampled_f32) = match feedback[0].discrete.as_ref() {
            None => (None, None),
            Some(d) => {
                let ts = d.sampling.ts_s;
                let at = |what: &str, e: &dyn std::fmt::Display| {
                    res(format!("{label}: sampled with --ts {} s: {what}: {e}", fmt_input(ts)))
                };
                // ZOH(Gᵢ)·z⁻ᵈ for every measured signal, as the design's
                // acceptance forms them (design::evaluate), over one denominator.
                let delay = sampled::delay_w(delay_samples, ts);
                let mut gd = Vec::new();
                for j in 0..member.signals() {
                    let gj = member.transfer_function(j).map_err(|e| at("plant path", &e))?;
                    gd.push(zoh_w(&gj, ts).map_err(|e| at("ZOH", &e))?.series(&delay));
                }
                let sm = |cw: &[WTf]| -> Result<SampledMargins, ExportError> {
                    let lw =
                        sampled::loop_at_input_w(cw, &gd).map_err(|e| at("loop at the plant input", &e))?;
                    sampled::sampled_margins(&lw).map_err(|e| at("sampled margins", &e))
                };
                let fd: Vec<&DiscreteExport> = feedback
                    .iter()
                    .map(|c| c.discrete.as_ref().expect("every channel discretized"))
                    .collect();
                let cw: Vec<WTf> = fd.iter().map(|d| d.controller.w.clone()).collect();
                let c32: Vec<WTf> =
                    fd.iter().map(|d| crate::wplane::sos_w(&d.sos.rounded_to_f32())).collect();
                (Some(sm(&cw)?), Some(sm(&c32)?))
            }
        };
        let step = k.closed_loop_of(member, l).ok().and_then(|p| plant::step_info(&p.reference).ok());
        let motor_plant = (member.signals() > 1).then(|| member.transfer_function(1).ok()).flatten();
        models.push(ModelExport { label, plant: g, motor_plant, continuous, sampled, sampled_f32, step });
    }
    let realization = crate::realization::realize(&channels, &paths, sampling)?;
    let link = &channels[1];
    let mut model = ExportModel {
        source: source.to_string(),
        structure: result.structure.clone(),
        formula: result.formula.clone(),
        parameters: parameter_list(result),
        certified: certified(k, &members, result),
        controller: link.tf.clone(),
        controller_zpk: link.zpk.clone(),
        discrete: link.discrete.clone(),
        channels,
        models,
        required_gain_margin_db: result.requirements.gain_margin_db,
        required_phase_margin_deg: result.requirements.phase_margin_deg,
        delay_samples,
        realization,
        law_precision: Vec::new(),
        motion: None,
        law: None,
        law_error: None,
        numeric: crate::law::Numeric::F64,
        rounding: None,
    };
    if let Some(s) = sampling {
        model.law_precision =
            crate::realization::law_precision(&model, crate::precision_check_samples(s.ts_s));
    }
    Ok(model.with_law(result))
}

impl ExportModel {
    /// The channel playing `role`, for a controller with several channels.
    pub fn channel(&self, role: ChannelRole) -> Option<&ChannelExport> {
        self.channels.iter().find(|c| c.role == role)
    }

    /// The control law, e.g. `u = C_r(s)·r − C_link(s)·qa − C_motor(s)·qm`
    /// (empty for a one-channel controller).
    pub fn control_law(&self) -> String {
        if self.channels.is_empty() {
            return String::new();
        }
        let mut s = "u =".to_string();
        for (i, c) in self.channels.iter().enumerate() {
            let sign = if c.role.sign() > 0.0 {
                if i == 0 {
                    ""
                } else {
                    " +"
                }
            } else {
                " −"
            };
            s.push_str(&format!("{sign} {}(s)·{}", c.role.symbol(), c.input));
        }
        s
    }
}
