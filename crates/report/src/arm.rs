//! The nonlinear arm (with `sin qa` and the motor torque limit) under the
//! designed controller, beside the linear prediction: the step responses of
//! the reference paths `y/r` (link angle) and `u/r` (motor torque): for one
//! channel on the error `T = L/(1+L)` and `C·S = C/(1+L)`.

use design::controller::Controller;
use design::model_set::PlantSpec;
use design::result_file::ResultFile;
use plant::OdeOptions;
use plant::TimeResponse;
use plant::{FlexibleJoint, Trajectory};
use plant::{PlantError, TransferFunction};
use serde::Serialize;

/// Number of output samples of each simulation.
pub const SAMPLES: usize = 2000;

/// Settings of the nonlinear check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmOptions {
    /// Reference step of the link angle, rad.
    pub step_rad: f64,
    /// Torque limit used when the plant spec has none, N·m (None: no limit).
    pub default_torque_limit_nm: Option<f64>,
    /// Simulated time span, s.
    pub horizon_s: f64,
}

/// One model simulated: nonlinear trajectory (when it could be run) and the
/// linear prediction on the same time grid.
#[derive(Debug, Clone, Serialize)]
pub struct ArmRun {
    /// Model label.
    pub label: String,
    /// Reference step, rad.
    pub step_rad: f64,
    /// Torque limit in force, N·m (None: unlimited).
    pub torque_limit_nm: Option<f64>,
    /// Nonlinear simulation (None with `note` when it could not be run).
    pub nonlinear: Option<Trajectory>,
    /// Why there is no nonlinear simulation, or what to know about it.
    pub note: Option<String>,
    /// Linear prediction of the link angle: step_rad × step response of T, rad.
    pub linear_link_angle: TimeResponse,
    /// Linear prediction of the motor torque: step_rad × step response of C·S, N·m.
    pub linear_torque: TimeResponse,
    /// Peak |applied torque| of the nonlinear run, N·m.
    pub peak_torque_nm: Option<f64>,
    /// Peak |commanded torque| of the linear prediction, N·m.
    pub linear_peak_torque_nm: f64,
    /// Link angle at the end of the nonlinear run, rad.
    pub final_link_angle_rad: Option<f64>,
    /// Largest |nonlinear − linear| link angle over the run, rad.
    pub max_deviation_rad: Option<f64>,
    /// The gravity stiffness M·g·l·cos q along the move from 0 to the step
    /// (`design::nonlinear::gravity_stiffness_of_move_nm_per_rad`): [least,
    /// largest], N·m/rad.
    pub gravity_stiffness_nm_per_rad: Option<[f64; 2]>,
    /// The move's gravity stiffness leaves the range of the uncertainty box
    /// the design was checked on (see the note).
    pub leaves_checked_models: bool,
}

/// `C·S = Nc·Dg / (Dc·Dg + Nc·Ng)`, formed without cancellation (the design crate's kernel).
pub use design::evaluate::controller_sensitivity;

/// Where a model's physical parameters came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ParameterSource {
    /// The result file's `models[i].physical`.
    ResultFile,
    /// The nominal plant with the model's stiffness.
    NominalWithStiffness,
    /// The nominal plant with the model's stiffness and the mass that
    /// reproduces its transfer function (e.g. a gravity-linearization model,
    /// whose effective mass is M·cos θ).
    MassFromTransferFunction,
}

impl std::fmt::Display for ParameterSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ParameterSource::ResultFile => "result file",
            ParameterSource::NominalWithStiffness => "nominal plant with the model's k",
            ParameterSource::MassFromTransferFunction => {
                "nominal plant with the model's k, M from its transfer function"
            }
        })
    }
}

/// A model's physical arm: its parameters and the operating angle q0 of its
/// linearization (the gravity stiffness there is M·g·l·cos q0).
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalModel {
    /// The arm's parameters.
    pub arm: FlexibleJoint,
    /// Operating angle of the linearization, rad.
    pub operating_angle_rad: f64,
}

/// Whether `fj` linearized at `q0_rad` gives the transfer function `g`
/// (coefficients to 1e-9 relative).
fn reproduces(fj: &FlexibleJoint, q0_rad: f64, g: &TransferFunction) -> bool {
    let Ok(tf) = fj.transfer_function_at_angle(q0_rad) else { return false };
    let (a, b) = (tf.normalized(), g.normalized());
    a.num().coeffs().len() == b.num().coeffs().len()
        && a.den().coeffs().len() == b.den().coeffs().len()
        && a.num()
            .coeffs()
            .iter()
            .chain(a.den().coeffs())
            .zip(b.num().coeffs().iter().chain(b.den().coeffs()))
            .all(|(x, y)| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-300))
}

/// The physical arm of a model: its full parameters and operating angle when
/// the result file carries them (`models[i].physical`, given here as
/// `physical`); else the nominal flexible-joint spec with the model's
/// stiffness (at q0 = 0); else that with the mass M for which the model's
/// constant term M·g·l·k/(Ja·Jm) matches. Each only when it reproduces the
/// model's transfer function (to 1e-9 relative); otherwise the physical
/// parameters are not known.
pub fn physical_model(
    spec: &PlantSpec,
    physical: Option<&PhysicalModel>,
    k: Option<f64>,
    g: &TransferFunction,
) -> Result<(PhysicalModel, ParameterSource), String> {
    let at_zero = |arm: FlexibleJoint| PhysicalModel { arm, operating_angle_rad: 0.0 };
    if let Some(p) = physical {
        return if reproduces(&p.arm, p.operating_angle_rad, g) {
            Ok((p.clone(), ParameterSource::ResultFile))
        } else {
            Err(format!(
                "the physical parameters in the result file (linearized at q0 = {} rad) do not give this model's transfer function",
                plant::fmt_g(p.operating_angle_rad)
            ))
        };
    }
    let base = match spec {
        PlantSpec::FlexibleJoint(fj) => fj.clone(),
        PlantSpec::TransferFunction(_) | PlantSpec::Parametric(_) => {
            return Err("the plant is a transfer function: no nonlinear model to simulate".into())
        }
    };
    let fj = match k {
        Some(k) => base.with_stiffness(k),
        None => base,
    };
    if reproduces(&fj, 0.0, g) {
        return Ok((at_zero(fj), ParameterSource::NominalWithStiffness));
    }
    // Normalized den: s⁴ + … + M·g·l·k/(Ja·Jm); the numerator k/(Ja·Jm).
    let n = g.normalized();
    if let (Some(&c0), Some(&k0)) = (n.den().coeffs().last(), n.num().coeffs().last()) {
        // Without gravity (g = 0) the mass does not enter the model and
        // cannot be recovered: 0/0 is refused below.
        let mass = c0 / k0 / (fj.g_m_s2 * fj.l_m);
        if mass.is_finite() && mass > 0.0 {
            let mut m = fj.clone();
            m.mass_kg = mass;
            if reproduces(&m, 0.0, g) {
                return Ok((at_zero(m), ParameterSource::MassFromTransferFunction));
            }
        }
    }
    Err("the physical parameters of this model are not in the result file (only its stiffness)".into())
}

/// Simulate the models `shown` (indices into `result.models`) with `c` in the
/// loop; `physical[i]` is model i's full parameter set when the result file
/// has it (missing entries count as None).
pub fn simulate_all(
    result: &ResultFile,
    c: &Controller,
    opts: &ArmOptions,
    shown: &[usize],
    physical: &[Option<PhysicalModel>],
) -> Result<Vec<ArmRun>, PlantError> {
    let n = SAMPLES;
    let t_out: Vec<f64> = (0..n).map(|i| opts.horizon_s * i as f64 / (n - 1) as f64).collect();
    // The gravity stiffness range the design was checked on, when the result
    // has an uncertainty box.
    let checked =
        result.uncertainty_box().ok().flatten().and_then(|b| b.gravity_stiffness_range_nm_per_rad());
    let mut runs = Vec::new();
    for &i in shown {
        let Some(m) = result.models.get(i) else { continue };
        let g = TransferFunction::new(&m.plant.num, &m.plant.den)?;
        // The reference paths y/r and u/r (one channel: T = CG/(1 + CG)
        // and C·S).
        let paths = c.closed_loop(&m.member()?)?;
        let (t, cs) = (paths.reference, paths.effort);
        let scale = |mut r: TimeResponse| {
            r.output.iter_mut().for_each(|v| *v *= opts.step_rad);
            r
        };
        let lin_qa = scale(crate::compare::bounded_step_response(&t, opts.horizon_s, n)?);
        let lin_tau = scale(crate::compare::bounded_step_response(&cs, opts.horizon_s, n)?);
        let linear_peak_torque_nm = lin_tau.output.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut run = ArmRun {
            label: m.label.clone(),
            step_rad: opts.step_rad,
            torque_limit_nm: None,
            nonlinear: None,
            note: None,
            linear_link_angle: lin_qa,
            linear_torque: lin_tau,
            peak_torque_nm: None,
            linear_peak_torque_nm,
            final_link_angle_rad: None,
            max_deviation_rad: None,
            gravity_stiffness_nm_per_rad: None,
            leaves_checked_models: false,
        };
        match physical_model(&result.plant, physical.get(i).and_then(|p| p.as_ref()), m.k, &g) {
            Err(why) => run.note = Some(why),
            Ok((PhysicalModel { arm: mut fj, operating_angle_rad: q0 }, _)) => {
                if fj.torque_limit_nm.is_none() {
                    fj.torque_limit_nm = opts.default_torque_limit_nm;
                }
                run.torque_limit_nm = fj.torque_limit_nm;
                let ode = OdeOptions { max_steps: 2_000_000, ..OdeOptions::default() };
                match design::nonlinear::simulate(c, &fj, opts.step_rad, &t_out, &ode) {
                    Err(e) => run.note = Some(format!("nonlinear simulation failed: {e}")),
                    Ok(tr) => {
                        run.peak_torque_nm = Some(tr.torque_nm.iter().fold(0.0f64, |a, v| a.max(v.abs())));
                        run.final_link_angle_rad = tr.link_angle_rad.last().copied();
                        run.max_deviation_rad = Some(
                            tr.link_angle_rad
                                .iter()
                                .zip(&run.linear_link_angle.output)
                                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs())),
                        );
                        let saturated =
                            tr.controller_output_nm.iter().zip(&tr.torque_nm).any(|(u, t)| u != t);
                        let mut notes = Vec::new();
                        if q0 != 0.0 {
                            // The arm is the same whatever the linearization
                            // point: its step from rest passes through q0.
                            notes.push(format!(
                                "the model is linearized at q0 = {} rad; the nonlinear arm steps from rest at 0 rad",
                                plant::fmt_g(q0)
                            ));
                        }
                        if saturated {
                            notes.push("the torque limit is reached (no anti-windup)".to_string());
                        }
                        let visited =
                            design::nonlinear::gravity_stiffness_of_move_nm_per_rad(&fj, opts.step_rad);
                        run.gravity_stiffness_nm_per_rad = Some(visited);
                        if let Some(why) =
                            checked.and_then(|c| design::nonlinear::outside_checked(visited, c))
                        {
                            run.leaves_checked_models = true;
                            notes.push(why);
                        }
                        if !notes.is_empty() {
                            run.note = Some(notes.join("; "));
                        }
                        run.nonlinear = Some(tr);
                    }
                }
            }
        }
        runs.push(run);
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mass_of_a_gravity_linearization_model_is_recovered() {
        // Eq. (6) written out by hand for Table 1 with M·cos(1 rad) = 0.6·0.5403 = 0.32418 kg, k = 10.
        let (ja, jm, k, m, g, l) = (0.03, 0.004, 10.0, 0.6 * 1f64.cos(), 9.81, 0.135);
        let mgl = m * g * l;
        let tf =
            TransferFunction::new(&[k], &[ja * jm, 0.0, ja * k + mgl * jm + k * jm, 0.0, mgl * k]).unwrap();
        let spec = PlantSpec::FlexibleJoint(FlexibleJoint::default());
        let (p, src) = physical_model(&spec, None, Some(k), &tf).unwrap();
        let fj = p.arm;
        assert_eq!(src, ParameterSource::MassFromTransferFunction);
        assert!((fj.mass_kg - m).abs() < 1e-12 * m, "{}", fj.mass_kg);
        assert_eq!(fj.k_nm_per_rad, k);
        // The nominal model needs no inference; a foreign transfer function is refused.
        let nominal = FlexibleJoint::default().with_stiffness(k).transfer_function().unwrap();
        assert_eq!(
            physical_model(&spec, None, Some(k), &nominal).unwrap().1,
            ParameterSource::NominalWithStiffness
        );
        let other = TransferFunction::new(&[1.0], &[1.0, 2.0, 1.0]).unwrap();
        assert!(physical_model(&spec, None, Some(k), &other).is_err());
    }

    #[test]
    fn a_model_linearized_at_an_angle_is_recognized() {
        // Eq. (6) by hand at q0 = 0.7 rad: the gravity term uses M·cos q0.
        let (ja, jm, k, m, g, l, q0) = (0.03, 0.004, 20.0, 0.9, 9.81, 0.135, 0.7f64);
        let mgl = m * q0.cos() * g * l;
        let tf =
            TransferFunction::new(&[k], &[ja * jm, 0.0, ja * k + mgl * jm + k * jm, 0.0, mgl * k]).unwrap();
        let arm = FlexibleJoint { mass_kg: m, k_nm_per_rad: k, ..FlexibleJoint::default() };
        let spec = PlantSpec::FlexibleJoint(FlexibleJoint::default());
        let given = PhysicalModel { arm: arm.clone(), operating_angle_rad: q0 };
        let (p, src) = physical_model(&spec, Some(&given), Some(k), &tf).unwrap();
        assert_eq!(src, ParameterSource::ResultFile);
        assert_eq!(p, given);
        // The same parameters read at q0 = 0 do not give it.
        let wrong = PhysicalModel { arm, operating_angle_rad: 0.0 };
        let err = physical_model(&spec, Some(&wrong), Some(k), &tf).unwrap_err();
        assert!(err.contains("q0 = 0 rad"), "{err}");
    }
}
