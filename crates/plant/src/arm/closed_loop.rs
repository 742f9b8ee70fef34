//! The nonlinear arm (eqs. 4–5, `sin qa`, the torque limit) in closed loop
//! with a linear controller: one degree of freedom on the link angle, or a
//! controller with a feedback channel per measured angle and a reference
//! path of its own.

use super::flexible_joint::{ArmSensor, FlexibleJoint, Trajectory};
use crate::arm::ode::{integrate, OdeOptions};
use crate::model::error::{check_finite, PlantError};
use crate::model::ss::StateSpace;
use crate::model::tf::TransferFunction;

/// What a block of the control law acts on.
#[derive(Debug, Clone, Copy)]
enum BlockInput {
    /// The error `r − qa` (one degree of freedom).
    Error,
    /// The reference `r`.
    Reference,
    /// A measured angle, fed back negatively.
    Measured(ArmSensor),
}

/// One linear block of the control law, realized in state space.
struct Block {
    ss: StateSpace,
    input: BlockInput,
    /// Where its states start in the integrated vector.
    offset: usize,
}

impl Block {
    fn input(&self, r: f64, x: &[f64]) -> f64 {
        match self.input {
            BlockInput::Error => r - x[0],
            BlockInput::Reference => r,
            BlockInput::Measured(ArmSensor::Link) => x[0],
            BlockInput::Measured(ArmSensor::Motor) => x[2],
        }
    }

    /// The block's output for input `v` and the integrated vector `y`,
    /// signed as it enters u (a measured angle is fed back negatively).
    fn output(&self, v: f64, y: &[f64]) -> f64 {
        let xi = &y[self.offset..self.offset + self.ss.order()];
        let out = self.ss.d * v + (0..xi.len()).map(|j| self.ss.c[j] * xi[j]).sum::<f64>();
        match self.input {
            BlockInput::Measured(_) => -out,
            _ => out,
        }
    }
}

impl FlexibleJoint {
    /// Simulate the nonlinear arm, starting at rest at `qa = qm = 0` with zero
    /// controller state, under negative unity feedback of the link angle through
    /// the proper LTI controller `C(s)` (N·m per rad):
    /// `τ = sat(u)`, `u = C(s)·(r − qa)`, with `r(t) = step_rad` for t ≥ 0.
    /// Plant and controller states are integrated together by the adaptive
    /// Dormand–Prince method; results at `t_out` (s, non-decreasing, ≥ 0).
    ///
    /// The controller is realized internally in controllable canonical form
    /// (with a diagonal frequency scaling of its states for good conditioning).
    ///
    /// Windup: there is no anti-windup. With a torque limit active, an integrating
    /// controller keeps integrating the error while the torque is saturated, so `u`
    /// (reported as `controller_output_nm`) can grow far beyond the limit and the
    /// response overshoots more than the linear design predicts.
    ///
    /// Errors: invalid parameters, an improper controller, a non-finite step,
    /// integration failures (e.g. an unstable loop blowing up to non-finite values).
    pub fn simulate_closed_loop(
        &self,
        controller: &TransferFunction,
        step_rad: f64,
        t_out: &[f64],
        opts: &OdeOptions,
    ) -> Result<Trajectory, PlantError> {
        controller.require_proper("controller")?;
        self.simulate(&[(controller, BlockInput::Error)], step_rad, t_out, opts)
    }

    /// As [`FlexibleJoint::simulate_closed_loop`], under the control law
    /// `u = C_r(s)·r − Σᵢ Cᵢ(s)·yᵢ` with one feedback channel per measured
    /// angle of [`FlexibleJoint::sensors`] (`feedback[0]` on the link angle
    /// qa, `feedback[1]` on the motor angle qm) and the reference path
    /// `reference` (N·m per rad each); `reference = None` is the
    /// one-degree-of-freedom law `u = C₀·(r − qa) − Σᵢ≥₁ Cᵢ·yᵢ`. No
    /// anti-windup.
    pub fn simulate_control_law(
        &self,
        feedback: &[TransferFunction],
        reference: Option<&TransferFunction>,
        step_rad: f64,
        t_out: &[f64],
        opts: &OdeOptions,
    ) -> Result<Trajectory, PlantError> {
        self.validate()?;
        if feedback.len() != self.sensors.len() {
            return Err(PlantError::Invalid {
                field: "controller".into(),
                message: format!(
                    "{} feedback channel(s) for an arm measuring {} angle(s)",
                    feedback.len(),
                    self.sensors.len()
                ),
            });
        }
        let mut blocks: Vec<(&TransferFunction, BlockInput)> = Vec::new();
        for (i, (c, &s)) in feedback.iter().zip(&self.sensors).enumerate() {
            c.require_proper(&format!("controller.feedback[{i}]"))?;
            let input =
                if i == 0 && reference.is_none() { BlockInput::Error } else { BlockInput::Measured(s) };
            blocks.push((c, input));
        }
        if let Some(cr) = reference {
            cr.require_proper("controller.reference")?;
            blocks.push((cr, BlockInput::Reference));
        }
        self.simulate(&blocks, step_rad, t_out, opts)
    }

    /// The closed loop of the blocks (each realized by the crate's one
    /// realization kernel: scaled, balanced controllable canonical form, see
    /// `ss`), their outputs summed into u.
    fn simulate(
        &self,
        blocks: &[(&TransferFunction, BlockInput)],
        step_rad: f64,
        t_out: &[f64],
        opts: &OdeOptions,
    ) -> Result<Trajectory, PlantError> {
        self.validate()?;
        check_finite("step_rad", step_rad)?;
        let mut realized = Vec::with_capacity(blocks.len());
        let mut offset = 4;
        for &(c, input) in blocks {
            let ss = StateSpace::from_tf(c)?;
            let n = ss.order();
            realized.push(Block { ss, input, offset });
            offset += n;
        }
        let control =
            |y: &[f64]| -> f64 { realized.iter().map(|b| b.output(b.input(step_rad, y), y)).sum::<f64>() };
        let y0 = vec![0.0; offset];
        let sol = integrate(
            |_, y, dy| {
                let x = [y[0], y[1], y[2], y[3]];
                let u = control(y);
                dy[..4].copy_from_slice(&self.derivatives(&x, u));
                for b in &realized {
                    let v = b.input(step_rad, y);
                    let (o, n) = (b.offset, b.ss.order());
                    for i in 0..n {
                        dy[o + i] = b.ss.b[i] * v + (0..n).map(|j| b.ss.a[(i, j)] * y[o + j]).sum::<f64>();
                    }
                }
            },
            0.0,
            &y0,
            t_out,
            opts,
        )?;
        let mut traj = Trajectory::with_capacity(t_out.len(), sol.stats);
        for (&t, y) in sol.t.iter().zip(&sol.y) {
            let u = control(y);
            traj.push(t, y[0], y[2], self.saturate(u), u);
        }
        Ok(traj)
    }
}
