//! The flexible-joint robot arm of the reference paper: parameters (Table 1),
//! the linear model (eq. 6, and a state-space form), and the nonlinear model
//! (eqs. 4–5, with the sign of eq. 5 corrected as below) with open- and
//! closed-loop simulation.
//!
//! Equations of motion (link angle `qa`, motor angle `qm`, motor torque `τ`):
//!
//! ```text
//! Ja q̈a + bl q̇a + M g l sin(qa) + k (qa − qm) = 0
//! Jm q̈m + bm q̇m − k (qa − qm)                = τ
//! ```
//!
//! The paper prints `Jm q̈m + k(qa − qm) = τ`; with that sign the spring would
//! push the motor away from the link and the linearization would not give the
//! paper's own eq. (6). `bl`, `bm` are optional viscous dampings (the paper has
//! none). `qa = 0` is the link hanging down (stable equilibrium).

use crate::arm::ode::{integrate, OdeOptions, OdeStats};
use crate::model::error::{check_finite, check_non_negative, check_positive, PlantError};
use crate::model::tf::TransferFunction;
use nalgebra::{Matrix4, RowVector4, Vector4};
use serde::{Deserialize, Serialize};

/// Physical parameters of the single-link flexible-joint arm (SI units, as the
/// field names say). `Default` is the paper's Table 1 with no damping and no
/// torque limit.
///
/// In files (serde), the six physical parameters are required; the dampings
/// default to 0 and the torque limit to none. Unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexibleJoint {
    /// Link inertia `Ja` about the joint axis, kg·m² (Table 1: 0.03).
    pub ja_kg_m2: f64,
    /// Motor (actuator) inertia `Jm`, kg·m² (Table 1: 0.004).
    pub jm_kg_m2: f64,
    /// Gravitational acceleration `g`, m/s² (Table 1: 9.81, printed as "N/m").
    pub g_m_s2: f64,
    /// Distance `l` from the joint axis to the link's centre of gravity, m (Table 1: 0.135).
    pub l_m: f64,
    /// Link mass `M`, kg (Table 1: 0.6).
    pub mass_kg: f64,
    /// Joint stiffness `k`, N·m/rad (Table 1: 31; the paper also uses 10, 20, 25, 33, 55).
    pub k_nm_per_rad: f64,
    /// Viscous damping `bl` of the link against the ground, N·m·s/rad (default 0).
    #[serde(default)]
    pub link_damping_nms_per_rad: f64,
    /// Viscous damping `bm` of the motor against the ground, N·m·s/rad (default 0).
    #[serde(default)]
    pub motor_damping_nms_per_rad: f64,
    /// Symmetric motor torque limit, N·m: the applied torque is clipped to
    /// `[−limit, +limit]` in the nonlinear model. `None` (default): no limit.
    /// Ignored by the linear model.
    #[serde(default)]
    pub torque_limit_nm: Option<f64>,
    /// The measured angles, in feedback order (default `["link"]`): the link
    /// angle `qa` first (the controlled output), then optionally the motor
    /// angle `qm` (an encoder on the motor, collocated with the torque). Not
    /// written when it is the default.
    #[serde(default = "ArmSensor::link_only", skip_serializing_if = "ArmSensor::is_link_only")]
    pub sensors: Vec<ArmSensor>,
}

/// An angle of the arm a sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmSensor {
    /// The link angle `qa`, rad.
    Link,
    /// The motor angle `qm`, rad.
    Motor,
}

impl ArmSensor {
    /// The default measurement: the link angle only.
    pub fn link_only() -> Vec<ArmSensor> {
        vec![ArmSensor::Link]
    }

    /// True for the default measurement, the link angle only.
    pub fn is_link_only(s: &[ArmSensor]) -> bool {
        s == [ArmSensor::Link]
    }

    /// The sensor's name in files: `"link"` or `"motor"`.
    pub fn name(self) -> &'static str {
        match self {
            ArmSensor::Link => "link",
            ArmSensor::Motor => "motor",
        }
    }
}

impl Default for FlexibleJoint {
    fn default() -> Self {
        FlexibleJoint {
            ja_kg_m2: 0.03,
            jm_kg_m2: 0.004,
            g_m_s2: 9.81,
            l_m: 0.135,
            mass_kg: 0.6,
            k_nm_per_rad: 31.0,
            link_damping_nms_per_rad: 0.0,
            motor_damping_nms_per_rad: 0.0,
            torque_limit_nm: None,
            sensors: ArmSensor::link_only(),
        }
    }
}

/// The linear model `ẋ = A x + B τ`, `qa = C x + D τ` with
/// `x = [qa (rad), q̇a (rad/s), qm (rad), q̇m (rad/s)]`, input `τ` (N·m), output `qa` (rad).
#[derive(Debug, Clone, PartialEq)]
pub struct JointStateSpace {
    /// State matrix (1/s and 1/s² entries).
    pub a: Matrix4<f64>,
    /// Input matrix, (rad/s²)/(N·m) in the velocity rows.
    pub b: Vector4<f64>,
    /// Output matrix (selects `qa`).
    pub c: RowVector4<f64>,
    /// Feedthrough, rad/(N·m): always 0.
    pub d: f64,
}

/// A simulated time history of the nonlinear arm (all vectors share `time_s`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Link angle `qa`, rad.
    pub link_angle_rad: Vec<f64>,
    /// Motor angle `qm`, rad.
    pub motor_angle_rad: Vec<f64>,
    /// Torque applied to the motor (after the torque limit), N·m.
    pub torque_nm: Vec<f64>,
    /// Torque commanded by the controller (open loop: by the torque function),
    /// before the torque limit, N·m.
    pub controller_output_nm: Vec<f64>,
    /// Integrator work counters.
    pub solver: OdeStats,
}

impl FlexibleJoint {
    /// Table 1 of the paper (same as `Default`).
    pub fn table1() -> Self {
        Self::default()
    }

    /// The same arm with joint stiffness `k` (N·m/rad).
    pub fn with_stiffness(mut self, k_nm_per_rad: f64) -> Self {
        self.k_nm_per_rad = k_nm_per_rad;
        self
    }

    /// Check the parameters. Inertias, stiffness, mass and length must be
    /// finite and strictly positive; g finite and non-negative: g = 0 is the
    /// arm moving in a horizontal plane (gravity perpendicular to it, no
    /// gravity stiffness: the link and motor form a double integrator with the
    /// joint mode), while g < 0 would make `qa = 0` the inverted, unstable
    /// equilibrium, another model. Dampings must be finite and non-negative; a
    /// torque limit, if given, finite and strictly positive. Errors name the
    /// field and value.
    pub fn validate(&self) -> Result<(), PlantError> {
        check_positive("ja_kg_m2", self.ja_kg_m2)?;
        check_positive("jm_kg_m2", self.jm_kg_m2)?;
        check_non_negative("g_m_s2", self.g_m_s2)?;
        check_positive("l_m", self.l_m)?;
        check_positive("mass_kg", self.mass_kg)?;
        check_positive("k_nm_per_rad", self.k_nm_per_rad)?;
        check_non_negative("link_damping_nms_per_rad", self.link_damping_nms_per_rad)?;
        check_non_negative("motor_damping_nms_per_rad", self.motor_damping_nms_per_rad)?;
        if let Some(lim) = self.torque_limit_nm {
            check_positive("torque_limit_nm", lim)?;
        }
        let names =
            || self.sensors.iter().map(|s| format!("\"{}\"", s.name())).collect::<Vec<_>>().join(", ");
        if !matches!(self.sensors[..], [ArmSensor::Link] | [ArmSensor::Link, ArmSensor::Motor]) {
            return Err(PlantError::Invalid {
                field: "sensors".into(),
                message: format!(
                    "[{}] is not a supported measurement: [\"link\"] or [\"link\", \"motor\"] (the link angle, the controlled output, is measured and comes first)",
                    names()
                ),
            });
        }
        Ok(())
    }

    /// Gravity stiffness `M g l`, N·m/rad (small-angle restoring torque per radian).
    pub fn gravity_stiffness_nm_per_rad(&self) -> f64 {
        self.mass_kg * self.g_m_s2 * self.l_m
    }

    /// Linear transfer function `G(s) = qa(s)/τ(s)` in rad/(N·m), coefficients in
    /// descending powers of s, not normalized.
    ///
    /// Derivation: linearizing `sin qa ≈ qa`, the Laplace transforms of
    /// `Ja q̈a + bl q̇a + Mgl qa + k(qa − qm) = 0` and `Jm q̈m + bm q̇m − k(qa − qm) = τ` are
    ///
    /// ```text
    /// (Ja s² + bl s + Mgl + k) Qa − k Qm = 0
    /// −k Qa + (Jm s² + bm s + k) Qm       = T
    /// ```
    ///
    /// The first gives `Qm = (Ja s² + bl s + Mgl + k) Qa / k`; substituting,
    /// `Qa/T = k / [(Jm s² + bm s + k)(Ja s² + bl s + Mgl + k) − k²]`, i.e.
    ///
    /// ```text
    /// G(s) = k / ( Ja Jm s⁴ + (Ja bm + Jm bl) s³ + (Ja k + Mgl Jm + k Jm + bl bm) s²
    ///              + (bl k + bm (Mgl + k)) s + Mgl k )
    /// ```
    ///
    /// With `bl = bm = 0` this is exactly eq. (6) of the paper (and the coefficients
    /// are computed bit-for-bit as eq. 6 writes them). For Table 1, normalized:
    /// `258333.33 / (s⁴ + 8809.82 s² + 205274.25)` (the paper's eq. 7 prints 206667).
    pub fn transfer_function(&self) -> Result<TransferFunction, PlantError> {
        self.validate()?;
        let (ja, jm, k) = (self.ja_kg_m2, self.jm_kg_m2, self.k_nm_per_rad);
        let (bl, bm) = (self.link_damping_nms_per_rad, self.motor_damping_nms_per_rad);
        let mgl = self.gravity_stiffness_nm_per_rad();
        let den = [
            ja * jm,
            ja * bm + jm * bl,
            ja * k + mgl * jm + k * jm + bl * bm,
            bl * k + bm * (mgl + k),
            mgl * k,
        ];
        TransferFunction::new(&[k], &den)
    }

    /// Linear transfer function of the motor angle, `qm(s)/τ(s)` in
    /// rad/(N·m), over the same denominator as [`FlexibleJoint::transfer_function`]
    /// (coefficients in descending powers of s, not normalized). From the
    /// first row of the derivation there, `Qm = (Ja s² + bl s + Mgl + k)·Qa/k`:
    ///
    /// ```text
    /// qm/τ = (Ja s² + bl s + Mgl + k) / D(s),   qa/τ = k / D(s)
    /// ```
    ///
    /// The motor encoder sits on the driven side of the spring: this path is
    /// collocated with the torque (its zeros, the pendulum's ±j√((Mgl + k)/Ja)
    /// without damping, interlace the poles). Its static gain is
    /// `(Mgl + k)/(Mgl·k) = 1/k + 1/(Mgl)` (Table 1: 1.29074 rad/(N·m)).
    pub fn motor_transfer_function(&self) -> Result<TransferFunction, PlantError> {
        let g = self.transfer_function()?;
        let mgl = self.gravity_stiffness_nm_per_rad();
        let num = [self.ja_kg_m2, self.link_damping_nms_per_rad, mgl + self.k_nm_per_rad];
        TransferFunction::new(&num, g.den().coeffs())
    }

    /// The denominator of eq. 6 at stiffness `k_nm_per_rad` and gravity
    /// stiffness `m_nm_per_rad` (N·m/rad), with this arm's inertias and
    /// dampings, computed exactly (no rounding: [`crate::exact`]), for the
    /// box proof. The numerator is `k`.
    pub fn exact_denominator(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> crate::exact::ExactPoly {
        use crate::exact::ExactPoly;
        let c = ExactPoly::constant;
        let (ja, jm) = (c(self.ja_kg_m2), c(self.jm_kg_m2));
        let (bl, bm) = (c(self.link_damping_nms_per_rad), c(self.motor_damping_nms_per_rad));
        let (k, m) = (c(k_nm_per_rad), c(m_nm_per_rad));
        let coeffs = [
            ja.mul(&jm),
            ja.mul(&bm).add(&jm.mul(&bl)),
            ja.mul(&k).add(&m.mul(&jm)).add(&k.mul(&jm)).add(&bl.mul(&bm)),
            bl.mul(&k).add(&bm.mul(&m.add(&k))),
            m.mul(&k),
        ];
        coeffs.iter().enumerate().fold(ExactPoly::zero(), |acc, (i, v)| acc.add(&v.shift_up(4 - i)))
    }

    /// The linear transfer function about the operating angle `qa = q0_rad`
    /// (an equilibrium held by a constant motor torque): linearizing
    /// `M g l sin qa` there gives the gravity stiffness `M g l cos q0`, and
    /// since M enters eq. 6 only through `M g l`, the model is
    /// [`FlexibleJoint::transfer_function`] with the mass replaced by
    /// `M cos q0`. Valid for `|q0| ≤ π/2` (at π/2 the link is horizontal and
    /// the gravity stiffness vanishes; beyond, gravity destabilizes the
    /// linearization: refused here).
    pub fn transfer_function_at_angle(&self, q0_rad: f64) -> Result<TransferFunction, PlantError> {
        check_finite("operating_angle_rad", q0_rad)?;
        if q0_rad.abs() > std::f64::consts::FRAC_PI_2 {
            return Err(PlantError::Invalid {
                field: "operating_angle_rad".into(),
                message: format!("value {q0_rad} is invalid (|q0| must be at most π/2 rad)"),
            });
        }
        FlexibleJoint { mass_kg: self.mass_kg * q0_rad.cos(), ..self.clone() }.transfer_function()
    }

    /// Undamped mode frequencies `(ω1, ω2)`, rad/s, `ω1 < ω2`: the roots in ω² of
    /// `Ja Jm ω⁴ − (Ja k + Mgl Jm + k Jm) ω² + Mgl k = 0` (poles `±jω1`, `±jω2` of
    /// eq. 6). Damping is ignored. Table 1: 4.8335 and 93.736 rad/s.
    ///
    /// The discriminant is always positive for valid parameters (AM–GM), so both
    /// are real; ω2² comes from the quadratic formula without cancellation and
    /// ω1² from the product of the roots. Parameters are not validated here
    /// (invalid ones give NaN).
    pub fn mode_frequencies_rad_s(&self) -> (f64, f64) {
        let (ja, jm, k) = (self.ja_kg_m2, self.jm_kg_m2, self.k_nm_per_rad);
        let mgl = self.gravity_stiffness_nm_per_rad();
        let a = ja * jm;
        let b = ja * k + mgl * jm + k * jm;
        let c = mgl * k;
        let disc = b * b - 4.0 * a * c;
        let w2_sq = (b + disc.sqrt()) / (2.0 * a);
        let w1_sq = c / (a * w2_sq);
        (w1_sq.sqrt(), w2_sq.sqrt())
    }

    /// Static gain `G(0) = 1/(M g l)`, rad per N·m (Table 1: 1.2585). The same with
    /// damping.
    pub fn dc_gain_rad_per_nm(&self) -> f64 {
        1.0 / self.gravity_stiffness_nm_per_rad()
    }

    /// Linear state-space model (see [`JointStateSpace`]), linearized at `qa = 0`,
    /// with damping and without the torque limit.
    pub fn linear_state_space(&self) -> Result<JointStateSpace, PlantError> {
        self.validate()?;
        let (ja, jm, k) = (self.ja_kg_m2, self.jm_kg_m2, self.k_nm_per_rad);
        let (bl, bm) = (self.link_damping_nms_per_rad, self.motor_damping_nms_per_rad);
        let mgl = self.gravity_stiffness_nm_per_rad();
        #[rustfmt::skip]
        let a = Matrix4::new(
            0.0,               1.0,      0.0,      0.0,
            -(mgl + k) / ja,   -bl / ja, k / ja,   0.0,
            0.0,               0.0,      0.0,      1.0,
            k / jm,            0.0,      -k / jm,  -bm / jm,
        );
        Ok(JointStateSpace {
            a,
            b: Vector4::new(0.0, 0.0, 0.0, 1.0 / jm),
            c: RowVector4::new(1.0, 0.0, 0.0, 0.0),
            d: 0.0,
        })
    }

    /// Apply the torque limit: `τ` clipped to `±torque_limit_nm` (unchanged without a limit). N·m.
    pub fn saturate(&self, tau_nm: f64) -> f64 {
        match self.torque_limit_nm {
            Some(lim) => tau_nm.clamp(-lim, lim),
            None => tau_nm,
        }
    }

    /// Nonlinear state derivative `ẋ` for `x = [qa, q̇a, qm, q̇m]` (rad, rad/s) and
    /// commanded motor torque `tau_nm` (N·m, clipped by [`Self::saturate`]):
    ///
    /// ```text
    /// q̈a = (−bl q̇a − M g l sin qa − k (qa − qm)) / Ja
    /// q̈m = (τ − bm q̇m + k (qa − qm)) / Jm
    /// ```
    ///
    /// Parameters are not validated here (hot path); simulations validate first.
    pub fn derivatives(&self, x: &[f64; 4], tau_nm: f64) -> [f64; 4] {
        let tau = self.saturate(tau_nm);
        let spring = self.k_nm_per_rad * (x[0] - x[2]);
        let qa_dd = (-self.link_damping_nms_per_rad * x[1]
            - self.gravity_stiffness_nm_per_rad() * x[0].sin()
            - spring)
            / self.ja_kg_m2;
        let qm_dd = (tau - self.motor_damping_nms_per_rad * x[3] + spring) / self.jm_kg_m2;
        [x[1], qa_dd, x[3], qm_dd]
    }

    /// Simulate the nonlinear arm from state `x0` (`[qa, q̇a, qm, q̇m]`, rad and
    /// rad/s) at t = 0 under the open-loop commanded torque `torque(t)` (N·m, t in
    /// s; clipped by the torque limit), reporting at the times `t_out` (s,
    /// non-decreasing, ≥ 0). Discontinuities in `torque` are handled by step
    /// rejection (correct but slower; tighter near the jump than elsewhere).
    pub fn simulate_open_loop(
        &self,
        torque: impl Fn(f64) -> f64,
        x0: [f64; 4],
        t_out: &[f64],
        opts: &OdeOptions,
    ) -> Result<Trajectory, PlantError> {
        self.validate()?;
        let sol = integrate(
            |t, y, dy| {
                let x = [y[0], y[1], y[2], y[3]];
                dy.copy_from_slice(&self.derivatives(&x, torque(t)));
            },
            0.0,
            &x0,
            t_out,
            opts,
        )?;
        let mut traj = Trajectory::with_capacity(t_out.len(), sol.stats);
        for (&t, y) in sol.t.iter().zip(&sol.y) {
            let u = torque(t);
            traj.push(t, y[0], y[2], self.saturate(u), u);
        }
        Ok(traj)
    }
}

impl Trajectory {
    pub(crate) fn with_capacity(n: usize, solver: OdeStats) -> Self {
        Trajectory {
            time_s: Vec::with_capacity(n),
            link_angle_rad: Vec::with_capacity(n),
            motor_angle_rad: Vec::with_capacity(n),
            torque_nm: Vec::with_capacity(n),
            controller_output_nm: Vec::with_capacity(n),
            solver,
        }
    }

    pub(crate) fn push(&mut self, t: f64, qa: f64, qm: f64, tau: f64, u: f64) {
        self.time_s.push(t);
        self.link_angle_rad.push(qa);
        self.motor_angle_rad.push(qm);
        self.torque_nm.push(tau);
        self.controller_output_nm.push(u);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// qm/τ against the 2×2 linear system of the two equations solved at
    /// points s (Cramer's rule, complex arithmetic, no polynomial), and its
    /// static gain by hand: 1/k + 1/(M g l) = 1/31 + 1/0.794610 = 1.290737
    /// rad/(N·m) for Table 1 (M g l = 0.6·9.81·0.135).
    #[test]
    fn motor_angle_path_solves_the_two_equations() {
        use num_complex::Complex64 as C;
        for fj in [
            FlexibleJoint::default(),
            FlexibleJoint {
                link_damping_nms_per_rad: 0.02,
                motor_damping_nms_per_rad: 0.05,
                ..Default::default()
            },
            FlexibleJoint { g_m_s2: 0.0, ..Default::default() },
        ] {
            let g = fj.motor_transfer_function().unwrap();
            let (ja, jm, k) = (fj.ja_kg_m2, fj.jm_kg_m2, fj.k_nm_per_rad);
            let (bl, bm, mgl) = (
                fj.link_damping_nms_per_rad,
                fj.motor_damping_nms_per_rad,
                fj.gravity_stiffness_nm_per_rad(),
            );
            for s in [C::new(0.0, 3.0), C::new(-1.0, 50.0), C::new(0.5, 200.0)] {
                let a11 = s * s * ja + s * bl + mgl + k;
                let a22 = s * s * jm + s * bm + k;
                let det = a11 * a22 - k * k;
                let qm = a11 / det; // (T = 1, first equation's right side 0)
                let got = g.eval(s);
                assert!((got - qm).norm() <= 1e-12 * qm.norm(), "{fj:?} at {s}: {got} vs {qm}");
            }
        }
        let fj = FlexibleJoint::default();
        let dc = fj.motor_transfer_function().unwrap().eval(C::new(0.0, 0.0)).re;
        assert!((dc - (1.0 / 31.0 + 1.0 / (0.6 * 9.81 * 0.135))).abs() <= 1e-12, "{dc}");
        assert!((dc - 1.290737).abs() <= 1e-6, "{dc}");
    }
    use nalgebra::{DMatrix, DVector, Matrix4 as M4};
    use num_complex::Complex64;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    /// PD with a second-order roll-off, C = (0.5 s + 5)/(s²/50² + s/50 + 1):
    /// closed-loop poles −2.26 ± 92.6j, −13.8 ± 39.9j, −8.94 ± 12.8j for Table 1.
    fn pd_rolloff() -> TransferFunction {
        let wf: f64 = 50.0;
        TransferFunction::new(&[0.5, 5.0], &[1.0 / (wf * wf), 2.0 * 0.5 / wf, 1.0]).unwrap()
    }

    fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
    }

    /// Exact response of `ẋ = A x + B u`, u constant, from x0, sampled every `dt`
    /// (`n` samples from t = 0) via the augmented exponential
    /// `exp([[A, B u], [0, 0]] dt) = [[Φ, Γ u], [0, 1]]`.
    fn exact_linear(
        a: &DMatrix<f64>,
        bu: &DVector<f64>,
        x0: &DVector<f64>,
        dt: f64,
        n: usize,
    ) -> Vec<DVector<f64>> {
        let m = a.nrows();
        let mut aug = DMatrix::zeros(m + 1, m + 1);
        aug.view_mut((0, 0), (m, m)).copy_from(a);
        aug.view_mut((0, m), (m, 1)).copy_from(bu);
        let e = (aug * dt).exp();
        let phi = e.view((0, 0), (m, m)).into_owned();
        let gam = e.view((0, m), (m, 1)).into_owned();
        let mut out = vec![x0.clone()];
        for _ in 1..n {
            let next = &phi * out.last().unwrap() + &gam;
            out.push(next);
        }
        out
    }

    #[test]
    fn table1_transfer_function_matches_eq6_and_hand_numbers() {
        let p = FlexibleJoint::default();
        let g = p.transfer_function().unwrap();
        let (ja, jm, gr, l, m, k) = (0.03, 0.004, 9.81, 0.135, 0.6, 31.0);
        // Exactly eq. (6), evaluated as printed.
        assert_eq!(g.num().coeffs(), &[k]);
        assert_eq!(g.den().coeffs(), &[ja * jm, 0.0, ja * k + m * gr * l * jm + k * jm, 0.0, m * gr * l * k]);
        // Hand computation: Mgl = 0.79461; JaJm = 1.2e-4;
        // s²: (0.93 + 0.00317844 + 0.124)/1.2e-4 = 8809.8203; s⁰: 24.63291/1.2e-4 = 205274.25.
        let gn = g.normalized();
        assert!(close(gn.num().coeffs()[0], 258_333.333_333, 1e-10));
        let d = gn.den().coeffs();
        assert_eq!(d[0], 1.0);
        assert!(close(d[2], 8_809.820_333_333, 1e-10), "{}", d[2]);
        assert!(close(d[4], 205_274.25, 1e-10), "{}", d[4]);
        // The paper's 206667 is wrong (it corresponds to Mgl = 0.8).
        assert!((d[4] - 206667.0).abs() > 1000.0);
        assert!(close(p.dc_gain_rad_per_nm(), 1.258_479_002, 1e-8));
        assert!(close(g.dc_gain(), p.dc_gain_rad_per_nm(), 1e-14));
    }

    #[test]
    fn damped_transfer_function_reduces_and_expands() {
        // Compare to Cramer's rule on the 2×2 Laplace system at a few points.
        let p = FlexibleJoint {
            link_damping_nms_per_rad: 0.02,
            motor_damping_nms_per_rad: 0.05,
            ..FlexibleJoint::default()
        };
        let g = p.transfer_function().unwrap();
        // Hand-expanded coefficients: s³: 0.03·0.05 + 0.004·0.02 = 0.00158;
        // s: 0.02·31 + 0.05·(0.79461 + 31) = 2.2097305.
        assert!(close(g.den().coeffs()[1], 0.00158, 1e-12));
        assert!(close(g.den().coeffs()[3], 2.209_730_5, 1e-12));
        assert_eq!(g.order(), 4);
        let mgl = p.gravity_stiffness_nm_per_rad();
        for &s in &[Complex64::new(0.3, 2.0), Complex64::new(-1.0, 50.0), Complex64::new(0.0, 200.0)] {
            let a11 = s * s * 0.03 + s * 0.02 + mgl + 31.0;
            let a22 = s * s * 0.004 + s * 0.05 + 31.0;
            // Cramer: Qa = (0·a22 − (−k)·1)/det = k/det.
            let qa = Complex64::new(31.0, 0.0) / (a11 * a22 - 31.0 * 31.0);
            let v = g.eval(s);
            assert!((v - qa).norm() <= 1e-12 * qa.norm(), "s={s}: {v} vs {qa}");
        }
        assert!(close(g.dc_gain(), p.dc_gain_rad_per_nm(), 1e-14));
    }

    #[test]
    fn mode_frequencies_table1() {
        let p = FlexibleJoint::default();
        let (w1, w2) = p.mode_frequencies_rad_s();
        assert!((w1 - 4.8335).abs() < 5e-4, "{w1}");
        assert!((w2 - 93.736).abs() < 5e-3, "{w2}");
        // They are poles of the transfer function.
        let g = p.transfer_function().unwrap();
        for w in [w1, w2] {
            let d = g.den().eval(Complex64::new(0.0, w));
            assert!(d.norm() < 1e-9 * g.den().max_abs(), "{w}: {d}");
        }
    }

    #[test]
    fn state_space_matches_transfer_function() {
        for p in [
            FlexibleJoint::default(),
            FlexibleJoint {
                link_damping_nms_per_rad: 0.01,
                motor_damping_nms_per_rad: 0.03,
                ..FlexibleJoint::default().with_stiffness(55.0)
            },
        ] {
            let ss = p.linear_state_space().unwrap();
            let g = p.transfer_function().unwrap();
            for &w in &[0.0, 0.1, 1.0, 3.0, 7.276, 20.0, 150.0, 1000.0] {
                let s = Complex64::new(0.0, w);
                let m: M4<Complex64> = M4::identity() * s - ss.a.map(|v| Complex64::new(v, 0.0));
                let bc = ss.b.map(|v| Complex64::new(v, 0.0));
                let x = m.lu().solve(&bc).unwrap();
                let y = ss.c.map(|v| Complex64::new(v, 0.0)) * x;
                let gv = g.freq_response(w);
                assert!((y[0] - gv).norm() <= 1e-10 * gv.norm(), "ω={w}: {} vs {gv}", y[0]);
            }
            assert_eq!(ss.d, 0.0);
        }
    }

    #[test]
    fn validate_names_fields() {
        let p = FlexibleJoint { jm_kg_m2: 0.0, ..FlexibleJoint::default() };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("jm_kg_m2") && e.contains('0'), "{e}");
        let p = FlexibleJoint { g_m_s2: -9.81, ..FlexibleJoint::default() };
        assert!(p.validate().unwrap_err().to_string().contains("g_m_s2"));
        let p = FlexibleJoint { motor_damping_nms_per_rad: -0.1, ..FlexibleJoint::default() };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("motor_damping_nms_per_rad") && e.contains("-0.1"), "{e}");
        let p = FlexibleJoint { k_nm_per_rad: f64::NAN, ..FlexibleJoint::default() };
        assert!(p.transfer_function().unwrap_err().to_string().contains("k_nm_per_rad"));
        let p = FlexibleJoint { torque_limit_nm: Some(0.0), ..FlexibleJoint::default() };
        assert!(p.validate().unwrap_err().to_string().contains("torque_limit_nm"));
        assert!(FlexibleJoint::default().validate().is_ok());
    }

    #[test]
    fn serde_round_trip_and_strictness() {
        let p = FlexibleJoint { torque_limit_nm: Some(2.0), ..FlexibleJoint::default() };
        let s = serde_json::to_string(&p).unwrap();
        let q: FlexibleJoint = serde_json::from_str(&s).unwrap();
        assert_eq!(p, q);
        let minimal = r#"{"ja_kg_m2":0.03,"jm_kg_m2":0.004,"g_m_s2":9.81,"l_m":0.135,"mass_kg":0.6,"k_nm_per_rad":31.0}"#;
        let q: FlexibleJoint = serde_json::from_str(minimal).unwrap();
        assert_eq!(q, FlexibleJoint::default());
        let typo = minimal.replace("k_nm_per_rad", "k");
        assert!(serde_json::from_str::<FlexibleJoint>(&typo).is_err());
    }

    #[test]
    fn derivatives_and_saturation() {
        let p = FlexibleJoint { torque_limit_nm: Some(1.0), ..FlexibleJoint::default() };
        let x = [0.5, 0.1, 0.2, -0.3];
        let d = p.derivatives(&x, 5.0);
        let mgl = p.gravity_stiffness_nm_per_rad();
        assert_eq!(d[0], 0.1);
        assert_eq!(d[2], -0.3);
        assert!(close(d[1], (-mgl * 0.5f64.sin() - 31.0 * 0.3) / 0.03, 1e-14));
        // Corrected sign: the spring pulls the motor toward the link.
        assert!(close(d[3], (1.0 + 31.0 * 0.3) / 0.004, 1e-14));
        assert_eq!(p.saturate(-7.0), -1.0);
        assert_eq!(FlexibleJoint::default().saturate(-7.0), -7.0);
    }

    #[test]
    fn open_loop_small_torque_matches_exact_linear() {
        // Constant torque 1e-3 N·m from rest: undamped, qa oscillates between 0 and
        // ≈ 2·τ/Mgl = 2.5e-3 rad. Nonlinearity ~ qa²/6 ≈ 1e-6 relative.
        let p = FlexibleJoint::default();
        let tau = 1e-3;
        let dt = 0.01;
        let n = 501; // 5 s
        let t_out: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let opts = OdeOptions { rtol: 1e-10, atol: 1e-14, ..OdeOptions::default() };
        let traj = p.simulate_open_loop(|_| tau, [0.0; 4], &t_out, &opts).unwrap();
        let ss = p.linear_state_space().unwrap();
        let a = DMatrix::from_iterator(4, 4, ss.a.iter().copied());
        let bu = DVector::from_iterator(4, ss.b.iter().map(|v| v * tau));
        let xs = exact_linear(&a, &bu, &DVector::zeros(4), dt, n);
        let peak = xs.iter().map(|x| x[0].abs()).fold(0.0, f64::max);
        assert!(peak > 2.0e-3 && peak < 2.6e-3, "{peak}");
        let err = xs.iter().zip(&traj.link_angle_rad).map(|(x, q)| (x[0] - q).abs()).fold(0.0, f64::max);
        eprintln!("max |Δqa| = {err:e}, peak {peak:e}, solver {:?}", traj.solver);
        assert!(err < 1e-4 * peak, "max |Δqa| = {err:e}, peak {peak:e}");
        let err_m = xs.iter().zip(&traj.motor_angle_rad).map(|(x, q)| (x[2] - q).abs()).fold(0.0, f64::max);
        assert!(err_m < 1e-4 * peak, "{err_m:e}");
        assert!(traj.torque_nm.iter().all(|&v| v == tau));
    }

    /// Closed-loop matrices built independently of the `ss` realization: the
    /// controller in observable canonical form.
    fn linear_closed_loop(p: &FlexibleJoint, c: &TransferFunction) -> (DMatrix<f64>, DVector<f64>) {
        let ss = p.linear_state_space().unwrap();
        let den = c.den().coeffs();
        let n = den.len() - 1;
        let a: Vec<f64> = den.iter().map(|v| v / den[0]).collect();
        let mut b = vec![0.0; n + 1];
        for (i, &v) in c.num().coeffs().iter().rev().enumerate() {
            b[n - i] = v / den[0];
        }
        let d = b[0];
        // Observable form: w' = Ao w + Bo e, u = Co w + d e,
        // Ao = [[-a1,1,0..],[-a2,0,1..],..,[-an,0..0]], Bo_i = b_i − d a_i, Co = [1,0,..].
        let m = 4 + n;
        let mut acl = DMatrix::zeros(m, m);
        let mut bcl = DVector::zeros(m);
        for i in 0..4 {
            for j in 0..4 {
                acl[(i, j)] = ss.a[(i, j)];
            }
        }
        // e = r − qa. Plant input τ = u = w1 + d (r − qa).
        for i in 0..4 {
            if n > 0 {
                acl[(i, 4)] += ss.b[i];
            }
            acl[(i, 0)] -= ss.b[i] * d;
            bcl[i] += ss.b[i] * d;
        }
        for i in 0..n {
            acl[(4 + i, 4)] = -a[i + 1];
            if i + 1 < n {
                acl[(4 + i, 4 + i + 1)] = 1.0;
            }
            let bo = b[i + 1] - d * a[i + 1];
            acl[(4 + i, 0)] -= bo;
            bcl[4 + i] += bo;
        }
        (acl, bcl)
    }

    #[test]
    fn closed_loop_small_step_matches_exact_linear() {
        let p = FlexibleJoint::default();
        let c = pd_rolloff();
        let r = 1e-3;
        let dt = 0.01;
        let n = 501;
        let t_out: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let opts = OdeOptions { rtol: 1e-10, atol: 1e-15, ..OdeOptions::default() };
        let traj = p.simulate_closed_loop(&c, r, &t_out, &opts).unwrap();
        let (acl, bcl) = linear_closed_loop(&p, &c);
        let xs = exact_linear(&acl, &(bcl * r), &DVector::zeros(acl.nrows()), dt, n);
        let peak = xs.iter().map(|x| x[0].abs()).fold(0.0, f64::max);
        let err = xs.iter().zip(&traj.link_angle_rad).map(|(x, q)| (x[0] - q).abs()).fold(0.0, f64::max);
        eprintln!("max |Δqa| = {err:e}, peak {peak:e}, solver {:?}", traj.solver);
        assert!(err < 1e-4 * peak, "max |Δqa| = {err:e}, peak {peak:e}");
        // Final value: Kp/(Kp + Mgl) · r (PD, no integrator).
        let final_lin = 5.0 / (5.0 + p.gravity_stiffness_nm_per_rad()) * r;
        assert!(close(*traj.link_angle_rad.last().unwrap(), final_lin, 1e-3));
        // Controller output equals the torque without a limit.
        assert_eq!(traj.torque_nm, traj.controller_output_nm);
    }

    #[test]
    fn closed_loop_tiny_gain_pid_matches_exact_linear() {
        // A biproper, integrating controller of low gain (marginal/unstable loop
        // does not matter over a short horizon): C = 0.01 (s² + 2s + 3)/(s (s + 40)).
        let p = FlexibleJoint::default();
        let c = TransferFunction::new(&[0.01, 0.02, 0.03], &[1.0, 40.0, 0.0]).unwrap();
        let r = 1e-3;
        let dt = 0.005;
        let n = 201;
        let t_out: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let opts = OdeOptions { rtol: 1e-10, atol: 1e-16, ..OdeOptions::default() };
        let traj = p.simulate_closed_loop(&c, r, &t_out, &opts).unwrap();
        let (acl, bcl) = linear_closed_loop(&p, &c);
        let xs = exact_linear(&acl, &(bcl * r), &DVector::zeros(acl.nrows()), dt, n);
        let peak = xs.iter().map(|x| x[0].abs()).fold(0.0, f64::max);
        assert!(peak > 0.0);
        let err = xs.iter().zip(&traj.link_angle_rad).map(|(x, q)| (x[0] - q).abs()).fold(0.0, f64::max);
        eprintln!("max |Δqa| = {err:e}, peak {peak:e}, solver {:?}", traj.solver);
        assert!(err < 1e-4 * peak, "max |Δqa| = {err:e}, peak {peak:e}");
        // u(0) = d·r = 0.01·1e-3.
        assert!(close(traj.controller_output_nm[0], 1e-5, 1e-12));
    }

    #[test]
    fn large_angle_differs_from_linear() {
        // Damped arm under constant torque τ0 = Mgl·sin(1): the nonlinear arm settles
        // where Mgl sin qa = τ0, i.e. qa = 1 rad; the linear model at τ0/Mgl = sin 1
        // = 0.8415 rad. Difference 1 − sin 1 = 0.1585 rad.
        let p = FlexibleJoint {
            link_damping_nms_per_rad: 0.15,
            motor_damping_nms_per_rad: 0.4,
            ..FlexibleJoint::default()
        };
        let mgl = p.gravity_stiffness_nm_per_rad();
        let tau0 = mgl * 1.0f64.sin();
        let t_out = linspace(0.0, 15.0, 301);
        let opts = OdeOptions { rtol: 1e-9, atol: 1e-12, ..OdeOptions::default() };
        let traj = p.simulate_open_loop(|_| tau0, [0.0; 4], &t_out, &opts).unwrap();
        let ss = p.linear_state_space().unwrap();
        let a = DMatrix::from_iterator(4, 4, ss.a.iter().copied());
        let bu = DVector::from_iterator(4, ss.b.iter().map(|v| v * tau0));
        let xs = exact_linear(&a, &bu, &DVector::zeros(4), 0.05, 301);
        let qa_nl = *traj.link_angle_rad.last().unwrap();
        let qa_lin = xs.last().unwrap()[0];
        assert!((qa_nl - 1.0).abs() < 1e-3, "{qa_nl}");
        assert!((qa_lin - 1.0f64.sin()).abs() < 1e-3, "{qa_lin}");
        assert!((qa_nl - qa_lin).abs() > 0.15);
        // Motor angle at rest: qm = qa + τ0/k.
        let qm = *traj.motor_angle_rad.last().unwrap();
        assert!((qm - (1.0 + tau0 / 31.0)).abs() < 1e-3, "{qm}");

        // Closed loop with the PD controller and a 1 rad step: at rest
        // Kp (r − qa) = Mgl sin qa (nonlinear) vs Kp (r − qa) = Mgl qa (linear).
        let pu = FlexibleJoint::default();
        let c = pd_rolloff();
        let t_out = linspace(0.0, 8.0, 161);
        let traj = pu.simulate_closed_loop(&c, 1.0, &t_out, &opts).unwrap();
        let lin_final = 5.0 / (5.0 + mgl);
        // Solve 5 (1 − q) = Mgl sin q by Newton.
        let mut q = lin_final;
        for _ in 0..50 {
            let f = 5.0 * (1.0 - q) - mgl * q.sin();
            let df = -5.0 - mgl * q.cos();
            q -= f / df;
        }
        let nl = *traj.link_angle_rad.last().unwrap();
        assert!((nl - q).abs() < 1e-3, "{nl} vs {q}");
        assert!((q - lin_final).abs() > 0.01, "{q} vs {lin_final}");
        assert!((nl - lin_final).abs() > 0.01);
    }

    #[test]
    fn saturation_and_windup_are_visible() {
        let p = FlexibleJoint { torque_limit_nm: Some(0.5), ..FlexibleJoint::default() };
        // PID with roll-off: (0.5 s² + 5 s + 8) / (s (s²/2500 + s/50 + 1)).
        let c = TransferFunction::new(&[0.5, 5.0, 8.0], &[1.0 / 2500.0, 1.0 / 50.0, 1.0, 0.0]).unwrap();
        let t_out = linspace(0.0, 5.0, 501);
        let traj = p.simulate_closed_loop(&c, 1.0, &t_out, &OdeOptions::default()).unwrap();
        assert!(traj.torque_nm.iter().all(|v| v.abs() <= 0.5));
        let umax = traj.controller_output_nm.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(umax > 0.5, "{umax}");
        for (t, u) in traj.torque_nm.iter().zip(&traj.controller_output_nm) {
            assert_eq!(*t, p.saturate(*u));
        }
    }

    #[test]
    fn improper_controller_is_refused() {
        let improper = TransferFunction::new(&[1.0, 0.0, 0.0], &[1.0, 1.0]).unwrap();
        let e = FlexibleJoint::default()
            .simulate_closed_loop(&improper, 0.1, &[0.0, 0.1], &OdeOptions::default())
            .unwrap_err();
        assert!(e.to_string().contains("controller"), "{e}");
    }

    #[test]
    fn five_second_closed_loop_work() {
        let p = FlexibleJoint::default();
        let t_out = linspace(0.0, 5.0, 501);
        let traj = p.simulate_closed_loop(&pd_rolloff(), 0.1, &t_out, &OdeOptions::default()).unwrap();
        let s = traj.solver;
        eprintln!("5 s closed loop (PD + roll-off, default options): {s:?}");
        let tight = OdeOptions { rtol: 1e-10, atol: 1e-13, ..OdeOptions::default() };
        let t2 = p.simulate_closed_loop(&pd_rolloff(), 0.1, &t_out, &tight).unwrap();
        let dev = t2
            .link_angle_rad
            .iter()
            .zip(&traj.link_angle_rad)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("rtol 1e-10: {:?}; default-vs-tight max |Δqa| = {dev:e} rad", t2.solver);
        // Default tolerances are accurate to about rtol relative to the 0.1 rad step.
        assert!(dev < 1e-5 * 0.1, "{dev}");
        assert!(s.n_steps > 10 && s.n_steps < 5000, "{s:?}");
    }
}
