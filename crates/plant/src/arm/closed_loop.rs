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
    /// Error unless a controller with `channels` feedback channels has one
    /// per angle this arm measures.
    fn check_channels(&self, channels: usize) -> Result<(), PlantError> {
        if channels == self.sensors.len() {
            return Ok(());
        }
        Err(PlantError::Invalid {
            field: "controller".into(),
            message: format!(
                "{channels} feedback channel(s) for an arm measuring {} angle(s)",
                self.sensors.len()
            ),
        })
    }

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
        self.check_channels(feedback.len())?;
        for (i, c) in feedback.iter().enumerate() {
            c.require_proper(&format!("controller.feedback[{i}]"))?;
        }
        if let Some(cr) = reference {
            cr.require_proper("controller.reference")?;
        }
        // With a reference path that shares the link channel's integral
        // action (the same residue K at s = 0: a set-point weighted PID),
        // the integral is realized once, on the error, `K/s·(r − qa)`, and
        // the rest of each path apart: two integrators, one driven by r and
        // one by qa, would both grow with a constant reference, only their
        // difference bounded.
        let shared = match reference {
            Some(cr) => {
                let ((kr, rr), (kl, rl)) = (split_integrator(cr)?, split_integrator(&feedback[0])?);
                if kr != 0.0 && (kr - kl).abs() <= 1e-12 * kr.abs() {
                    Some((TransferFunction::new(&[kr], &[1.0, 0.0])?, rr, rl))
                } else {
                    None
                }
            }
            None => None,
        };
        let mut blocks: Vec<(&TransferFunction, BlockInput)> = Vec::new();
        if let Some((integral, rr, rl)) = &shared {
            blocks.push((integral, BlockInput::Error));
            blocks.push((rr, BlockInput::Reference));
            blocks.push((rl, BlockInput::Measured(ArmSensor::Link)));
            for (c, &s) in feedback.iter().zip(&self.sensors).skip(1) {
                blocks.push((c, BlockInput::Measured(s)));
            }
        } else {
            for (i, (c, &s)) in feedback.iter().zip(&self.sensors).enumerate() {
                let input =
                    if i == 0 && reference.is_none() { BlockInput::Error } else { BlockInput::Measured(s) };
                blocks.push((c, input));
            }
            if let Some(cr) = reference {
                blocks.push((cr, BlockInput::Reference));
            }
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

/// The control law of a planned move (two degrees of freedom): the flat
/// feedforward of `model` along `trajectory` ([`super::motion`]) plus
/// feedback of each measured angle's tracking error,
/// `u = u_ff + Σᵢ Cᵢ(s)·(yᵢ_ref − yᵢ)` (link: `qa_ref − qa`, motor:
/// `qm_ref − qm`), the torque `τ = sat(u)` at the arm's limit.
///
/// Anti-windup by back-calculation: a channel with a simple pole at s = 0
/// is realized as `Cᵢ = Kᵢ/s + Rᵢ(s)` (`Kᵢ = lim s·Cᵢ(s)`), its integrator
/// state driven by `Kᵢ·eᵢ + (τ − u)/T_t`, so that while the torque is
/// saturated the integral is pulled back towards the value that saturation
/// allows instead of growing. The tracking time `T_t` is the channel's
/// integral time `Tᵢ = Rᵢ(0)/Kᵢ` (for a PID `Kp/Ki`; Åström & Hägglund,
/// *Advanced PID Control*, 2006, §3.5, put `T_t` between `Td` and `Tᵢ`),
/// or `tracking_time_s` when given.
#[derive(Debug, Clone)]
pub struct MoveLaw<'a> {
    /// One feedback channel per measured angle of the simulated arm, N·m/rad.
    pub feedback: &'a [TransferFunction],
    /// The reference move of the link angle.
    pub trajectory: super::motion::RestToRest,
    /// The model of the feedforward.
    pub model: &'a FlexibleJoint,
    /// Whether the feedforward torque is applied (false: the references
    /// alone, a feedback-only tracking of the same trajectory).
    pub feedforward: bool,
    /// Anti-windup tracking time, s (None: each channel's integral time;
    /// `Some(f64::INFINITY)`: no anti-windup).
    pub tracking_time_s: Option<f64>,
}

/// One channel of a [`MoveLaw`], split for anti-windup.
struct MoveChannel {
    /// The part without the integrator, realized.
    rest: StateSpace,
    /// Its DC gain `Rᵢ(0)` (infinite with a further integrator).
    rest_dc: f64,
    /// `Kᵢ` of the integrator (0: none).
    integral_gain: f64,
    /// Back-calculation gain `1/T_t` (0: none).
    reset_per_s: f64,
    sensor: ArmSensor,
    /// Where its states start (the integrator's first, then `rest`'s).
    offset: usize,
}

/// `C = K/s + R` for a `c` with a simple pole at s = 0
/// ([`TransferFunction::integral_split`]; `K` 0 and `R = c` otherwise, and
/// for a pure integrator, which is realized whole).
fn split_integrator(c: &TransferFunction) -> Result<(f64, TransferFunction), PlantError> {
    Ok(match c.integral_split() {
        Some((k, Some(r))) => (k, r),
        _ => (0.0, c.clone()),
    })
}

/// What a planned move's simulation gives: the arm's trajectory and the
/// references it tracked.
#[derive(Debug, Clone)]
pub struct MoveSimulation {
    /// The arm (link, motor angle; applied torque; the law's unsaturated output).
    pub trajectory: Trajectory,
    /// `qa_ref` at the same instants, rad.
    pub link_ref_rad: Vec<f64>,
    /// `qm_ref`, rad.
    pub motor_ref_rad: Vec<f64>,
    /// `u_ff`, N·m.
    pub feedforward_nm: Vec<f64>,
}

impl FlexibleJoint {
    /// Simulate the nonlinear arm (eqs. 4–5, `sin qa`, the torque limit)
    /// through the planned move of `law` ([`MoveLaw`]), starting at rest at
    /// the move's start (motor angle and controller states at their
    /// equilibrium there: the feedforward's motor reference, the integrators
    /// holding the gravity torque the feedforward does not), results at
    /// `t_out` (s).
    pub fn simulate_move(
        &self,
        law: &MoveLaw,
        t_out: &[f64],
        opts: &OdeOptions,
    ) -> Result<MoveSimulation, PlantError> {
        self.validate()?;
        self.check_channels(law.feedback.len())?;
        if let Some(t) = law.tracking_time_s {
            check_positive_or_inf("tracking_time_s", t)?;
        }
        let mut channels = Vec::new();
        let mut offset = 4;
        for (i, (c, &sensor)) in law.feedback.iter().zip(&self.sensors).enumerate() {
            c.require_proper(&format!("controller.feedback[{i}]"))?;
            let (k, rest) = split_integrator(c)?;
            let rest_dc = rest.num().constant_term() / rest.den().constant_term();
            let tt = law.tracking_time_s.unwrap_or(if k != 0.0 && rest_dc / k > 0.0 {
                rest_dc / k
            } else {
                f64::INFINITY
            });
            let n = rest.den().degree() + usize::from(k != 0.0);
            channels.push(MoveChannel {
                rest: StateSpace::from_tf(&rest)?,
                rest_dc,
                integral_gain: k,
                reset_per_s: if k != 0.0 && tt.is_finite() { 1.0 / tt } else { 0.0 },
                sensor,
                offset,
            });
            offset += n;
        }
        let refs = |t: f64| {
            let r = law.trajectory.at(t);
            let f = law.model.flat_feedforward(&r);
            (f.link_rad, f.motor_rad, if law.feedforward { f.torque_nm } else { 0.0 })
        };
        let error = |ch: &MoveChannel, y: &[f64], (ra, rm): (f64, f64)| match ch.sensor {
            ArmSensor::Link => ra - y[0],
            ArmSensor::Motor => rm - y[2],
        };
        let output = |y: &[f64], t: f64| -> f64 {
            let (ra, rm, uff) = refs(t);
            channels
                .iter()
                .map(|ch| {
                    let e = error(ch, y, (ra, rm));
                    let i0 = ch.offset + usize::from(ch.integral_gain != 0.0);
                    let xi = &y[i0..i0 + ch.rest.order()];
                    let integ = if ch.integral_gain != 0.0 { y[ch.offset] } else { 0.0 };
                    integ + ch.rest.d * e + (0..xi.len()).map(|j| ch.rest.c[j] * xi[j]).sum::<f64>()
                })
                .sum::<f64>()
                + uff
        };
        // Start at rest at the move's start: the arm where the model's
        // feedforward puts it there; the integrators hold the torque the
        // real arm needs beyond the feedforward (its gravity torque minus
        // the model's).
        let q0 = law.trajectory.from_rad;
        let (_, rm0, uff0) = refs(0.0);
        let hold = self.gravity_stiffness_nm_per_rad() * q0.sin();
        let qm0 = q0 + hold / self.k_nm_per_rad;
        let mut y0 = vec![0.0; offset];
        y0[0] = q0;
        y0[2] = qm0;
        // Each channel's rest part at equilibrium for its static error
        // (x = −A⁻¹·B·e; the motor channel sees the real arm's motor angle
        // against the model's), and the first integrator holding what the
        // feedforward and those parts leave of the holding torque.
        let mut held = uff0;
        for ch in &channels {
            let e = error(ch, &y0, (q0, rm0));
            if e != 0.0 && ch.rest_dc.is_finite() {
                held += ch.rest_dc * e;
                if let Some(ai) = ch.rest.a.clone().try_inverse() {
                    let x = -(&ai * &ch.rest.b) * e;
                    let i0 = ch.offset + usize::from(ch.integral_gain != 0.0);
                    for j in 0..ch.rest.order() {
                        y0[i0 + j] = x[j];
                    }
                }
            }
        }
        if let Some(ch) = channels.iter().find(|ch| ch.integral_gain != 0.0) {
            y0[ch.offset] = hold - held;
        }
        let sol = integrate(
            |t, y, dy| {
                let x = [y[0], y[1], y[2], y[3]];
                let u = output(y, t);
                let tau = self.saturate(u);
                dy[..4].copy_from_slice(&self.derivatives(&x, u));
                let (ra, rm, _) = refs(t);
                for ch in &channels {
                    let e = error(ch, y, (ra, rm));
                    let mut o = ch.offset;
                    if ch.integral_gain != 0.0 {
                        dy[o] = ch.integral_gain * e + ch.reset_per_s * (tau - u);
                        o += 1;
                    }
                    let n = ch.rest.order();
                    for i in 0..n {
                        dy[o + i] =
                            ch.rest.b[i] * e + (0..n).map(|j| ch.rest.a[(i, j)] * y[o + j]).sum::<f64>();
                    }
                }
            },
            0.0,
            &y0,
            t_out,
            opts,
        )?;
        let mut run = MoveSimulation {
            trajectory: Trajectory::with_capacity(t_out.len(), sol.stats),
            link_ref_rad: Vec::with_capacity(t_out.len()),
            motor_ref_rad: Vec::with_capacity(t_out.len()),
            feedforward_nm: Vec::with_capacity(t_out.len()),
        };
        for (&t, y) in sol.t.iter().zip(&sol.y) {
            let u = output(y, t);
            run.trajectory.push(t, y[0], y[2], self.saturate(u), u);
            let (ra, rm, uff) = refs(t);
            run.link_ref_rad.push(ra);
            run.motor_ref_rad.push(rm);
            run.feedforward_nm.push(uff);
        }
        Ok(run)
    }
}

/// `v` positive (infinity allowed: no anti-windup).
fn check_positive_or_inf(field: &str, v: f64) -> Result<(), PlantError> {
    if v > 0.0 {
        Ok(())
    } else {
        Err(PlantError::OutOfRange { field: field.into(), value: v, requirement: "must be > 0".into() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::motion::RestToRest;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    /// `C = K/s + R` by hand: (0.3 s² + 2 s + 5)/(s (s/500 + 1)) has K = 5
    /// and R = (0.3 s + 2 − 5/500)/(s/500 + 1).
    #[test]
    fn the_integrator_splits_off_with_its_residue() {
        let (k, r) = split_integrator(&tf(&[0.3, 2.0, 5.0], &[1.0 / 500.0, 1.0, 0.0])).unwrap();
        assert!((k - 5.0).abs() < 1e-12, "{k}");
        let want = tf(&[0.3, 2.0 - 5.0 / 500.0], &[1.0 / 500.0, 1.0]);
        for w in [0.1, 3.0, 700.0] {
            let s = num_complex::Complex64::new(0.0, w);
            assert!((r.eval(s) - want.eval(s)).norm() < 1e-12 * want.eval(s).norm(), "{w}");
        }
        let (k, _) = split_integrator(&tf(&[1.0, 2.0], &[1.0, 3.0])).unwrap();
        assert_eq!(k, 0.0);
    }

    /// With the arm itself as the feedforward's model the arm follows the
    /// reference exactly: the feedback has nothing to correct (both angles
    /// within the integration tolerance of their references), and the torque
    /// is the feedforward's.
    #[test]
    fn an_exact_model_tracks_the_move_without_feedback_action() {
        let arm = FlexibleJoint {
            sensors: vec![ArmSensor::Link, ArmSensor::Motor],
            torque_limit_nm: Some(2.0),
            ..FlexibleJoint::default()
        };
        let feedback = [tf(&[0.3, 2.0, 5.0], &[1.0 / 500.0, 1.0, 0.0]), tf(&[0.3, 1.0], &[1.0 / 500.0, 1.0])];
        let law = MoveLaw {
            feedback: &feedback,
            trajectory: RestToRest::new(0.2, 1.2, 1.0).unwrap(),
            model: &arm,
            feedforward: true,
            tracking_time_s: None,
        };
        let t: Vec<f64> = (0..=300).map(|i| i as f64 * 0.01).collect();
        let opts = OdeOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() };
        let run = arm.simulate_move(&law, &t, &opts).unwrap();
        let tr = &run.trajectory;
        for (i, ti) in t.iter().enumerate() {
            assert!((tr.link_angle_rad[i] - run.link_ref_rad[i]).abs() < 1e-7, "qa at {ti}");
            assert!((tr.motor_angle_rad[i] - run.motor_ref_rad[i]).abs() < 1e-7, "qm at {ti}");
            assert!((tr.torque_nm[i] - run.feedforward_nm[i]).abs() < 1e-5, "τ at {ti}");
        }
        assert!((tr.link_angle_rad.last().unwrap() - 1.2).abs() < 1e-7);
    }
}
