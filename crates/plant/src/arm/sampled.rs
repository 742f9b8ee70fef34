//! The nonlinear arm under a sampled-data controller: at each sample
//! `t_k = k·Ts` the controller reads the measured angles and returns a
//! torque command, held constant (zero-order hold) until the next sample;
//! the arm (eqs. 4–5, `sin qa`, the torque limit) is integrated between
//! samples by the adaptive Dormand–Prince solver. This is the loop an
//! embedded controller closes, and what its generated code is compared with.

use super::flexible_joint::FlexibleJoint;
use super::ode::{integrate, OdeOptions};
use crate::model::error::{check_finite, check_positive, PlantError};

/// A sampled-data run: the values at the sample instants.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledRun {
    /// Sample times `k·Ts`, s (`k = 0 … samples`).
    pub time_s: Vec<f64>,
    /// Link angle at each sample, rad.
    pub link_angle_rad: Vec<f64>,
    /// Motor angle at each sample, rad.
    pub motor_angle_rad: Vec<f64>,
    /// The torque applied from each sample to the next (after the limit),
    /// N·m (the last sample's is not applied).
    pub torque_nm: Vec<f64>,
    /// The controller's command at each sample, N·m.
    pub controller_output_nm: Vec<f64>,
}

impl FlexibleJoint {
    /// Run `samples` sample periods of `ts_s` from the state `x0`
    /// (`[qa, q̇a, qm, q̇m]`), the controller `law(k, qa, qm)` returning the
    /// command at sample `k` (module doc).
    pub fn simulate_sampled(
        &self,
        x0: [f64; 4],
        ts_s: f64,
        samples: usize,
        mut law: impl FnMut(usize, f64, f64) -> f64,
        opts: &OdeOptions,
    ) -> Result<SampledRun, PlantError> {
        self.validate()?;
        check_positive("ts_s", ts_s)?;
        check_finite("ts_s", ts_s)?;
        let mut x = x0;
        let mut run = SampledRun {
            time_s: Vec::with_capacity(samples + 1),
            link_angle_rad: Vec::with_capacity(samples + 1),
            motor_angle_rad: Vec::with_capacity(samples + 1),
            torque_nm: Vec::with_capacity(samples + 1),
            controller_output_nm: Vec::with_capacity(samples + 1),
        };
        for k in 0..=samples {
            let t = k as f64 * ts_s;
            let u = law(k, x[0], x[2]);
            check_finite("controller output", u)?;
            let tau = self.saturate(u);
            run.time_s.push(t);
            run.link_angle_rad.push(x[0]);
            run.motor_angle_rad.push(x[2]);
            run.torque_nm.push(tau);
            run.controller_output_nm.push(u);
            if k == samples {
                break;
            }
            let f = |_t: f64, y: &[f64], dy: &mut [f64]| {
                let d = self.derivatives(&[y[0], y[1], y[2], y[3]], tau);
                dy.copy_from_slice(&d);
            };
            let sol = integrate(f, t, &x, &[(k + 1) as f64 * ts_s], opts)?;
            let y = &sol.y[0];
            x = [y[0], y[1], y[2], y[3]];
        }
        Ok(run)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant command held over every sample is the open-loop response:
    /// the rigid arm without gravity (g = 0, k large) under τ = 0.01 N·m
    /// from rest accelerates as one body, qa ≈ τ t²/(2 (Ja + Jm)).
    #[test]
    fn a_held_command_is_the_open_loop_response() {
        let arm = FlexibleJoint {
            g_m_s2: 0.0,
            k_nm_per_rad: 1e4,
            torque_limit_nm: None,
            ..FlexibleJoint::default()
        };
        let opts = OdeOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() };
        let run = arm.simulate_sampled([0.0; 4], 1e-2, 100, |_, _, _| 0.01, &opts).unwrap();
        let t = run.time_s[100];
        let rigid = 0.01 * t * t / (2.0 * (arm.ja_kg_m2 + arm.jm_kg_m2));
        assert!(
            (run.link_angle_rad[100] - rigid).abs() < 1e-4 * rigid,
            "{} vs {rigid}",
            run.link_angle_rad[100]
        );
        assert_eq!(run.time_s.len(), 101);
        // The limit clips what is applied, not what is commanded.
        let limited = FlexibleJoint { torque_limit_nm: Some(0.005), ..arm.clone() };
        let r = limited.simulate_sampled([0.0; 4], 1e-2, 3, |_, _, _| 0.01, &opts).unwrap();
        assert_eq!((r.torque_nm[0], r.controller_output_nm[0]), (0.005, 0.01));
        assert!(arm.simulate_sampled([0.0; 4], 0.0, 3, |_, _, _| 0.0, &opts).is_err());
    }
}
