//! Requirements on the loop and the design objective.
//!
//! "GM ≥ g dB, PM ≥ p°" means: the closed loop is asymptotically stable, every
//! phase crossover is at least g dB away from 0 dB (upper and lower gain
//! margins), and every gain crossover has |PMᵢ| ≥ p. The robustness
//! requirements ([`Requirements::paper_robust`]) add the damping of the slow
//! closed-loop poles, load-disturbance settling, sensitivity and disk-margin
//! bounds, sensor-noise amplification, the sampled implementation and the
//! nonlinear arm; each is defined on its field.

use crate::error::InputError;
use plant::fmt_input;
use plant::FlexibleJoint;
use serde::{Deserialize, Serialize};

/// What every model of the set must satisfy. Defaults are the mission's:
/// closed loop asymptotically stable, GM ≥ 20 dB, PM ≥ 40°, zero
/// steady-state error to a step.
///
/// "GM ≥ g dB" means every phase crossover is at least g dB away from 0 dB
/// (upper and lower gain margins) and no real-negative band exists; "PM ≥ p°"
/// means every gain crossover has |PMᵢ| ≥ p. The rule that checks them is
/// [`crate::evaluate::acceptance`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Requirements {
    /// Minimum distance of every phase-crossover gain margin from 0 dB, dB.
    pub gain_margin_db: f64,
    /// Minimum |PMᵢ| over every gain crossover, degrees.
    pub phase_margin_deg: f64,
    /// Maximum 2 % settling time of the closed-loop step, seconds.
    pub max_settling_time_s: Option<f64>,
    /// Maximum overshoot of the closed-loop step, percent.
    pub max_overshoot_pct: Option<f64>,
    /// Require zero steady-state error to a step (closed-loop DC gain 1).
    pub zero_steady_state_error: bool,
    /// Maximum sensitivity peak Ms = ‖S‖∞ (absolute).
    pub max_ms: Option<f64>,
    /// Minimum gain-crossover frequency (lowest crossover), rad/s.
    pub min_crossover_rad_s: Option<f64>,
    /// Maximum controller gain |C(jω)| at and above `noise_band_from_rad_s` (absolute).
    pub max_noise_gain: Option<f64>,
    /// Start of the band where `max_noise_gain` applies, rad/s.
    pub noise_band_from_rad_s: Option<f64>,
    /// Maximum motor-channel gain |C_motor(jω)| (N·m/rad) at and above
    /// `noise_band_from_rad_s`, for a controller that also feeds back the
    /// motor angle (`max_noise_gain` then bounds the link channel).
    pub max_motor_noise_gain: Option<f64>,
    /// Maximum |controller output| (motor torque, N·m) for a reference step of `torque_step_rad`.
    pub max_torque_nm: Option<f64>,
    /// Size of the reference step for `max_torque_nm`, rad.
    pub torque_step_rad: f64,
    /// Minimum delay margin over all gain crossovers, seconds.
    pub min_delay_margin_s: Option<f64>,
    /// Minimum damping ratio ζ = −Re p/|p| of the closed-loop poles (every
    /// pole, or those with |p| below `damping_band_rad_s`): rejects designs
    /// that leave a flexible mode ringing at an amplitude too small to show in
    /// the reference step (a controller zero cancelling the pendulum mode).
    pub min_damping_ratio: Option<f64>,
    /// `min_damping_ratio` applies only to closed-loop poles with |p| below
    /// this, rad/s (None: to every pole). The arm's joint mode (53–125 rad/s)
    /// cannot be damped by link-angle feedback while GM ≥ 20 dB holds, so the
    /// arm's default bounds the poles below 20 rad/s (the pendulum mode).
    pub damping_band_rad_s: Option<f64>,
    /// Disturbance settling, seconds: after a unit `disturbance_signal` of
    /// the plant's disturbance d (for the arm a load torque at the plant
    /// input, `y/d = G/(1 + C·G)`; in general the path
    /// [`crate::controller::ClosedLoopPaths::disturbance`]), the controlled
    /// output y must stay within the band ([`Requirements::disturbance_band`])
    /// around its final value y(∞) from this time on: the settling time is
    /// the smallest T with |y(t) − y(∞)| ≤ band for every t ≥ T (0 when y
    /// never leaves the band).
    pub max_disturbance_settling_s: Option<f64>,
    /// The disturbance that `max_disturbance_settling_s`,
    /// `max_disturbance_control` and the objective `disturbance_settling`
    /// apply to (default a unit step).
    pub disturbance_signal: DisturbanceSignal,
    /// Band of the disturbance settling, percent of the response's peak
    /// max |y(t)| over t ≥ 0, in (0, 100) (default 1 when neither band is
    /// given). Not together with `disturbance_band_abs`.
    pub disturbance_band_pct: Option<f64>,
    /// Band of the disturbance settling in the controlled output's unit
    /// (rad for the arm's link angle, m for a position), > 0: |y(t) − y(∞)|
    /// ≤ this for every later t. Replaces the percentage of the peak; not
    /// together with `disturbance_band_pct`.
    pub disturbance_band_abs: Option<f64>,
    /// Maximum control effort during the disturbance response, in the unit
    /// of the controller output (N·m of motor torque for the arm, N for a
    /// force): the peak |u(t)| over every t ≥ 0 after a unit
    /// `disturbance_signal` of d, with no reference (u = −C·y for one
    /// channel, `u/d = −Nc·Nd/(Dc·Dg + Nc·Ng)`;
    /// [`crate::controller::ClosedLoopPaths::disturbance_effort`]).
    pub max_disturbance_control: Option<f64>,
    /// Minimum balanced disk margin α = 1/‖S − 1/2‖∞ (Seiler, Packard &
    /// Gahinet 2020); α = 0.7 is ±6.3 dB and ±38.6° simultaneously.
    pub min_disk_margin_alpha: Option<f64>,
    /// Maximum of |C(jω)·S(jω)| (controller output per unit of sensor noise)
    /// for ω ≥ `cs_band_from_rad_s` (absolute, N·m/rad for the arm).
    pub max_cs_gain: Option<f64>,
    /// Start of the band of `max_cs_gain`, rad/s.
    pub cs_band_from_rad_s: Option<f64>,
    /// Sample time of the implementation, seconds: when set, the sampled loop
    /// (controller by Tustin, plant by ZOH, `delay_samples` samples of
    /// computation delay z⁻ᵈ) must be stable and meet `gain_margin_db` and
    /// `phase_margin_deg` with the same definitions on z = e^{jωTs}.
    pub sample_time_s: Option<f64>,
    /// Computation delay of the sampled implementation, whole samples (default 1).
    pub delay_samples: u32,
    /// Acceptance on the nonlinear arm (eqs. 4–5 with `sin qa` and a torque
    /// limit); checked by the final certification, not during the search.
    pub nonlinear: Option<NonlinearAcceptance>,
    /// Bounds on planned moves (`flexloop move`, [`crate::moves`]).
    #[serde(rename = "move", skip_serializing_if = "Option::is_none")]
    pub moves: Option<MoveAcceptance>,
}

/// Reference steps on the nonlinear arm that a design must pass: for every
/// step size and stiffness listed, the link angle's 2 % settling time and
/// overshoot (MATLAB `stepinfo` definitions applied to the simulated qa, the
/// final value being the reference) within the bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NonlinearAcceptance {
    /// Reference step sizes, rad.
    pub steps_rad: Vec<f64>,
    /// Joint stiffness values simulated, N·m/rad (the other parameters are the
    /// nominal plant's).
    pub k_nm_per_rad: Vec<f64>,
    /// Payload masses simulated at each stiffness, kg (absent: the nominal
    /// plant's mass alone).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<Vec<f64>>,
    /// Symmetric motor torque limit, N·m.
    pub torque_limit_nm: f64,
    /// Maximum 2 % settling time, seconds.
    pub max_settling_time_s: f64,
    /// Maximum overshoot, percent.
    pub max_overshoot_pct: f64,
}

impl Default for NonlinearAcceptance {
    fn default() -> Self {
        NonlinearAcceptance {
            steps_rad: vec![0.1, 0.5, 1.0],
            k_nm_per_rad: vec![10.0, 31.0, 55.0],
            mass_kg: None,
            torque_limit_nm: 2.0,
            max_settling_time_s: 5.0,
            max_overshoot_pct: 10.0,
        }
    }
}

impl Default for Requirements {
    fn default() -> Self {
        Requirements {
            gain_margin_db: 20.0,
            phase_margin_deg: 40.0,
            max_settling_time_s: None,
            max_overshoot_pct: None,
            zero_steady_state_error: true,
            max_ms: None,
            min_crossover_rad_s: None,
            max_noise_gain: None,
            noise_band_from_rad_s: None,
            max_motor_noise_gain: None,
            max_torque_nm: None,
            torque_step_rad: 1.0,
            min_delay_margin_s: None,
            min_damping_ratio: None,
            damping_band_rad_s: None,
            max_disturbance_settling_s: None,
            disturbance_signal: DisturbanceSignal::Step,
            disturbance_band_pct: None,
            disturbance_band_abs: None,
            max_disturbance_control: None,
            min_disk_margin_alpha: None,
            max_cs_gain: None,
            cs_band_from_rad_s: None,
            sample_time_s: None,
            delay_samples: 1,
            nonlinear: None,
            moves: None,
        }
    }
}

impl Requirements {
    /// The robustness requirements for the paper's arm (the default design):
    /// GM ≥ 20 dB and PM ≥ 40° at every crossover; closed-loop poles below
    /// 20 rad/s with ζ ≥ 0.15; a load-torque step settled to 1 % of its peak
    /// within 8 s; Ms ≤ 1.7 and disk margin α ≥ 0.7; |C(jω)| ≤ 0.1 N·m/rad
    /// from 1000 rad/s and |C·S| ≤ 2 above 30 rad/s; GM/PM held by the
    /// implementation sampled at 1 ms with one sample of delay; reference
    /// steps of 0.1, 0.5 and 1 rad on the nonlinear arm (±2 N·m) settled
    /// within 5 s with at most 10 % overshoot at k = 10, 31, 55 N·m/rad.
    pub fn paper_robust() -> Self {
        Requirements {
            min_damping_ratio: Some(0.15),
            damping_band_rad_s: Some(20.0),
            max_disturbance_settling_s: Some(8.0),
            disturbance_band_pct: Some(1.0),
            max_ms: Some(1.7),
            min_disk_margin_alpha: Some(0.7),
            max_noise_gain: Some(0.1),
            noise_band_from_rad_s: Some(1000.0),
            max_cs_gain: Some(2.0),
            cs_band_from_rad_s: Some(30.0),
            sample_time_s: Some(1e-3),
            delay_samples: 1,
            nonlinear: Some(NonlinearAcceptance::default()),
            ..Requirements::default()
        }
    }
}

impl Requirements {
    /// Check the numbers make sense; the error names the field
    /// (`requirements.<name>`) and its value.
    pub fn validate(&self) -> Result<(), InputError> {
        let field = |name: &str| format!("requirements.{name}");
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(InputError::invalid(field(name), v, "must be finite and >= 0"))
            }
        };
        let pos = |name: &str, v: Option<f64>| match v {
            Some(v) if !(v.is_finite() && v > 0.0) => {
                Err(InputError::invalid(field(name), v, "must be finite and > 0"))
            }
            _ => Ok(()),
        };
        nonneg("gain_margin_db", self.gain_margin_db)?;
        nonneg("phase_margin_deg", self.phase_margin_deg)?;
        if self.phase_margin_deg > 180.0 {
            return Err(InputError::invalid(
                field("phase_margin_deg"),
                self.phase_margin_deg,
                "a phase margin cannot exceed 180°",
            ));
        }
        pos("max_settling_time_s", self.max_settling_time_s)?;
        if let Some(v) = self.max_overshoot_pct {
            nonneg("max_overshoot_pct", v)?;
        }
        if let Some(ms) = self.max_ms {
            if !(ms.is_finite() && ms >= 1.0) {
                return Err(InputError::invalid(field("max_ms"), ms, "Ms ≥ 1 for every loop"));
            }
        }
        pos("min_crossover_rad_s", self.min_crossover_rad_s)?;
        pos("max_noise_gain", self.max_noise_gain)?;
        pos("noise_band_from_rad_s", self.noise_band_from_rad_s)?;
        pos("max_motor_noise_gain", self.max_motor_noise_gain)?;
        if (self.max_noise_gain.is_some() || self.max_motor_noise_gain.is_some())
            && self.noise_band_from_rad_s.is_none()
        {
            return Err(InputError::field(
                field("noise_band_from_rad_s"),
                "required when max_noise_gain or max_motor_noise_gain is set",
            ));
        }
        pos("max_torque_nm", self.max_torque_nm)?;
        if let Some(m) = &self.moves {
            m.validate()?;
        }
        pos("torque_step_rad", Some(self.torque_step_rad))?;
        pos("min_delay_margin_s", self.min_delay_margin_s)?;
        if let Some(z) = self.min_damping_ratio {
            if !(z.is_finite() && z > 0.0 && z <= 1.0) {
                return Err(InputError::invalid(field("min_damping_ratio"), z, "must be in (0, 1]"));
            }
        }
        pos("damping_band_rad_s", self.damping_band_rad_s)?;
        if self.damping_band_rad_s.is_some() && self.min_damping_ratio.is_none() {
            return Err(InputError::field(field("damping_band_rad_s"), "needs min_damping_ratio"));
        }
        pos("max_disturbance_settling_s", self.max_disturbance_settling_s)?;
        if let Some(p) = self.disturbance_band_pct {
            if !(p.is_finite() && p > 0.0 && p < 100.0) {
                return Err(InputError::invalid(field("disturbance_band_pct"), p, "must be in (0, 100)"));
            }
        }
        pos("disturbance_band_abs", self.disturbance_band_abs)?;
        if let (Some(p), Some(a)) = (self.disturbance_band_pct, self.disturbance_band_abs) {
            return Err(InputError::field(
                field("disturbance_band_abs"),
                format!(
                    "value {} given together with requirements.disturbance_band_pct = {}: give one band \
                     (the absolute band replaces the percentage of the peak)",
                    fmt_input(a),
                    fmt_input(p)
                ),
            ));
        }
        pos("max_disturbance_control", self.max_disturbance_control)?;
        if let Some(a) = self.min_disk_margin_alpha {
            if !(a.is_finite() && a > 0.0 && a < 2.0) {
                return Err(InputError::invalid(field("min_disk_margin_alpha"), a, "must be in (0, 2)"));
            }
        }
        pos("max_cs_gain", self.max_cs_gain)?;
        pos("cs_band_from_rad_s", self.cs_band_from_rad_s)?;
        if self.max_cs_gain.is_some() != self.cs_band_from_rad_s.is_some() {
            return Err(InputError::field(field("cs_band_from_rad_s"), "give it together with max_cs_gain"));
        }
        pos("sample_time_s", self.sample_time_s)?;
        if let Some(ts) = self.sample_time_s {
            // The sampled loop is evaluated from the continuous one (w-plane),
            // verified from 1e-2 down to 1e-12 s.
            if ts < MIN_SAMPLE_TIME_S {
                return Err(InputError::invalid(
                    field("sample_time_s"),
                    ts,
                    &format!("must be at least {MIN_SAMPLE_TIME_S:e} s (the sampled loop's verified range)"),
                ));
            }
        }
        if self.delay_samples > 100 {
            return Err(InputError::invalid(
                field("delay_samples"),
                self.delay_samples,
                "at most 100 samples",
            ));
        }
        if let Some(n) = &self.nonlinear {
            n.validate()?;
        }
        Ok(())
    }
}

/// The disturbance of the disturbance requirements
/// ([`Requirements::disturbance_signal`]), applied at t = 0 to the loop at
/// rest with no reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DisturbanceSignal {
    /// A unit step, d(t) = 1 for t ≥ 0 (1 N·m of load torque for the arm):
    /// y(t) is the step response of y/d, whose final value is (y/d)(0) (0
    /// under integral action).
    #[default]
    Step,
    /// A unit impulse, d(t) = δ(t) (a kick of 1 N·m·s for the arm): y(t) is
    /// the impulse response of y/d for t > 0, i.e. the step response of
    /// s·(y/d), whose final value is 0 for a stable loop. Needs a strictly
    /// proper y/d (and u/d for `max_disturbance_control`); otherwise the
    /// impulse passes to the output through the feedthrough and the
    /// evaluation is refused, naming `requirements.disturbance_signal`.
    Impulse,
}

impl DisturbanceSignal {
    /// "step" or "impulse", as in the design file.
    pub fn name(self) -> &'static str {
        match self {
            DisturbanceSignal::Step => "step",
            DisturbanceSignal::Impulse => "impulse",
        }
    }
}

/// The settling band of the disturbance response
/// ([`Requirements::disturbance_band`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DisturbanceBand {
    /// A percentage of the response's peak max |y(t)| over t ≥ 0.
    PercentOfPeak(f64),
    /// An absolute band in the controlled output's unit.
    Absolute(f64),
}

impl Requirements {
    /// The settling band of the disturbance response: `disturbance_band_abs`
    /// when given, else `disturbance_band_pct` % of the peak (1 % when
    /// neither is given; [`Requirements::validate`] refuses both).
    pub fn disturbance_band(&self) -> DisturbanceBand {
        match self.disturbance_band_abs {
            Some(a) => DisturbanceBand::Absolute(a),
            None => DisturbanceBand::PercentOfPeak(self.disturbance_band_pct.unwrap_or(1.0)),
        }
    }
}

/// The smallest sample time a requirement may name, s.
pub const MIN_SAMPLE_TIME_S: f64 = 1e-12;

impl NonlinearAcceptance {
    /// The arms simulated: every listed stiffness (outer) times every listed
    /// mass (or `base`'s), each with the acceptance's torque limit and
    /// `base`'s other parameters.
    pub fn arms(&self, base: &FlexibleJoint) -> Vec<FlexibleJoint> {
        let masses = self.mass_kg.clone().unwrap_or_else(|| vec![base.mass_kg]);
        self.k_nm_per_rad
            .iter()
            .flat_map(|&k| {
                masses.iter().map(move |&m| FlexibleJoint {
                    k_nm_per_rad: k,
                    mass_kg: m,
                    torque_limit_nm: Some(self.torque_limit_nm),
                    ..base.clone()
                })
            })
            .collect()
    }

    /// Check the numbers make sense; the error names the field
    /// (`requirements.nonlinear.<name>`) and its value.
    pub fn validate(&self) -> Result<(), InputError> {
        let field = |f: &str| format!("requirements.nonlinear.{f}");
        if self.steps_rad.is_empty() || self.steps_rad.len() > 20 {
            return Err(InputError::field(field("steps_rad"), "give 1 to 20 step sizes"));
        }
        for &v in &self.steps_rad {
            // Up to the horizontal: a step past π/2 turns the gravity torque's
            // sign, outside every linearization the design holds.
            if !(v.is_finite() && v != 0.0 && v.abs() <= std::f64::consts::FRAC_PI_2) {
                return Err(InputError::invalid(field("steps_rad"), v, "non-zero, |step| ≤ π/2 rad"));
            }
        }
        if self.k_nm_per_rad.is_empty() || self.k_nm_per_rad.len() > 20 {
            return Err(InputError::field(field("k_nm_per_rad"), "give 1 to 20 stiffness values"));
        }
        for &v in &self.k_nm_per_rad {
            if !(v.is_finite() && v > 0.0) {
                return Err(InputError::invalid(field("k_nm_per_rad"), v, "must be finite and > 0"));
            }
        }
        if let Some(masses) = &self.mass_kg {
            if masses.is_empty() || masses.len() > 20 {
                return Err(InputError::field(field("mass_kg"), "give 1 to 20 masses"));
            }
            if let Some(v) = masses.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(InputError::invalid(field("mass_kg"), v, "must be finite and > 0"));
            }
        }
        for (name, v) in
            [("torque_limit_nm", self.torque_limit_nm), ("max_settling_time_s", self.max_settling_time_s)]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(InputError::invalid(field(name), v, "must be finite and > 0"));
            }
        }
        if !(self.max_overshoot_pct.is_finite() && self.max_overshoot_pct >= 0.0) {
            return Err(InputError::invalid(
                field("max_overshoot_pct"),
                self.max_overshoot_pct,
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }
}

/// What the optimizer minimizes, worst case over the model set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Worst-case 2 % settling time of the closed-loop step (default), seconds.
    #[default]
    SettlingTime,
    /// Worst-case integrated absolute error of the closed-loop unit step, rad·s.
    Iae,
    /// Worst-case load-disturbance IAE ∫|y(t)| dt of the link angle after a
    /// unit torque step at the plant input, rad·s/(N·m) (Åström & Hägglund,
    /// Advanced PID Control, 2006, §4.2). Always the step, whatever
    /// `disturbance_signal` says.
    DisturbanceIae,
    /// Worst-case disturbance settling time, seconds: that of
    /// `max_disturbance_settling_s` (the requirements' `disturbance_signal`
    /// and band), computed whether or not that bound is given. A response
    /// that never settles has no value and scores worse than any that does.
    DisturbanceSettling,
}

/// Planned moves a design must make and their bounds
/// (`[requirements.move]`): each move of `to_rad` (from 0, its duration the
/// shortest within [`crate::moves::DEFAULT_TORQUE_FRACTION`] of the torque limit) is
/// simulated by the final certification, `compare` and `report`; `flexloop
/// move` holds any move to the bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MoveAcceptance {
    /// The moves checked, each from 0 to the angle listed, rad.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub to_rad: Vec<f64>,
    /// Maximum 2 % settling time from the start of the move, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_settling_time_s: Option<f64>,
    /// Maximum overshoot, % of the move.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_overshoot_pct: Option<f64>,
    /// Maximum applied |τ|, N·m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_torque_nm: Option<f64>,
}

impl MoveAcceptance {
    /// Check the numbers; the error names the field
    /// (`requirements.move.<name>`) and its value.
    pub fn validate(&self) -> Result<(), crate::error::InputError> {
        use crate::error::InputError;
        let field = |f: &str| format!("requirements.move.{f}");
        if self.to_rad.len() > 20 {
            return Err(InputError::field(field("to_rad"), "give at most 20 moves"));
        }
        for &q in &self.to_rad {
            if !(q.is_finite() && q != 0.0 && q.abs() <= std::f64::consts::FRAC_PI_2) {
                return Err(InputError::invalid(field("to_rad"), q, "non-zero, |q| ≤ π/2 rad"));
            }
        }
        for (name, v) in [
            ("max_settling_time_s", self.max_settling_time_s),
            ("max_overshoot_pct", self.max_overshoot_pct),
            ("max_torque_nm", self.max_torque_nm),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(InputError::invalid(field(name), v, "must be finite and ≥ 0"));
                }
            }
        }
        Ok(())
    }
}
