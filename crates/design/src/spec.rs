//! Requirements on the loop and the design objective (BRIEF §3 "Specification").

use serde::{Deserialize, Serialize};

/// What every model of the set must satisfy. Defaults are the mission's:
/// closed loop asymptotically stable, GM ≥ 20 dB, PM ≥ 40°, zero
/// steady-state error to a step.
///
/// "GM ≥ g dB" means every phase crossover is at least g dB away from 0 dB
/// (upper and lower gain margins) and no real-negative band exists; "PM ≥ p°"
/// means every gain crossover has |PMᵢ| ≥ p (BRIEF §3).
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
    /// Maximum |controller output| (motor torque, N·m) for a reference step of `torque_step_rad`.
    pub max_torque_nm: Option<f64>,
    /// Size of the reference step for `max_torque_nm`, rad.
    pub torque_step_rad: f64,
    /// Minimum delay margin over all gain crossovers, seconds.
    pub min_delay_margin_s: Option<f64>,
    /// Minimum damping ratio −Re p/|p| of every closed-loop pole (rejects
    /// designs that leave a flexible mode ringing at an amplitude too small to
    /// show in the step response).
    pub min_damping_ratio: Option<f64>,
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
            max_torque_nm: None,
            torque_step_rad: 1.0,
            min_delay_margin_s: None,
            min_damping_ratio: None,
        }
    }
}

impl Requirements {
    /// Check the numbers make sense; the error names the field and value.
    pub fn validate(&self) -> Result<(), String> {
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("requirements.{name}: value {v} is invalid (must be finite and >= 0)"))
            }
        };
        let pos = |name: &str, v: Option<f64>| match v {
            Some(v) if !(v.is_finite() && v > 0.0) => {
                Err(format!("requirements.{name}: value {v} is invalid (must be finite and > 0)"))
            }
            _ => Ok(()),
        };
        nonneg("gain_margin_db", self.gain_margin_db)?;
        nonneg("phase_margin_deg", self.phase_margin_deg)?;
        if self.phase_margin_deg > 180.0 {
            return Err(format!(
                "requirements.phase_margin_deg: value {} is invalid (a phase margin cannot exceed 180°)",
                self.phase_margin_deg
            ));
        }
        pos("max_settling_time_s", self.max_settling_time_s)?;
        if let Some(v) = self.max_overshoot_pct {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "requirements.max_overshoot_pct: value {v} is invalid (must be finite and >= 0)"
                ));
            }
        }
        if let Some(ms) = self.max_ms {
            if !(ms.is_finite() && ms >= 1.0) {
                return Err(format!("requirements.max_ms: value {ms} is invalid (Ms ≥ 1 for every loop)"));
            }
        }
        pos("min_crossover_rad_s", self.min_crossover_rad_s)?;
        pos("max_noise_gain", self.max_noise_gain)?;
        pos("noise_band_from_rad_s", self.noise_band_from_rad_s)?;
        if self.max_noise_gain.is_some() && self.noise_band_from_rad_s.is_none() {
            return Err("requirements.noise_band_from_rad_s: required when max_noise_gain is set".into());
        }
        pos("max_torque_nm", self.max_torque_nm)?;
        pos("torque_step_rad", Some(self.torque_step_rad))?;
        pos("min_delay_margin_s", self.min_delay_margin_s)?;
        if let Some(z) = self.min_damping_ratio {
            if !(z.is_finite() && z > 0.0 && z <= 1.0) {
                return Err(format!(
                    "requirements.min_damping_ratio: value {z} is invalid (must be in (0, 1])"
                ));
            }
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
}
