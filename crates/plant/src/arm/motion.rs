//! A planned move of the arm and its model-based feedforward.
//!
//! **Trajectory.** A rest-to-rest move from `q0` to `q1` rad in `T` s:
//! `qa_ref(t) = q0 + (q1 − q0)·p(t/T)` for `0 ≤ t ≤ T` (`q1` after), with
//! `p(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹`, the polynomial of least
//! degree with `p(0) = 0`, `p(1) = 1` and its first four derivatives zero at
//! both ends. The link angle is a flat output of the elastic joint: the
//! motor angle depends on `qa` up to its second derivative and the torque
//! up to its fourth, so a reference whose snap jumps asks for a jumping
//! torque; this one's snap is continuous (zero at both ends).
//!
//! **Flat feedforward.** For a model arm (`Ja`, `Jm`, `k̂`, `M̂`, `l`, `g`;
//! the dampings of the model are taken as zero), eqs. 4–5 solved for the
//! motor angle and the torque along `qa_ref`:
//!
//! ```text
//! qm_ref = qa_ref + (Ja·q̈a_ref + M̂·g·l·sin qa_ref)/k̂
//! q̈m_ref = q̈a_ref + (Ja·qa_ref⁗ + M̂·g·l·(cos qa_ref·q̈a_ref − sin qa_ref·q̇a_ref²))/k̂
//! u_ff   = Jm·q̈m_ref − k̂·(qa_ref − qm_ref)
//! ```
//!
//! so that the model arm, started at rest on the reference, follows it
//! exactly under `τ = u_ff` (at rest at `q`: `u_ff = M̂·g·l·sin q`, the
//! torque that holds the link against gravity).

use super::flexible_joint::FlexibleJoint;
use crate::model::error::{check_finite, check_positive, PlantError};

/// The coefficients `c_i` of `p(τ) = Σ c_i τ^i`, `i = 0 … 9`.
pub const REST_TO_REST_COEFFICIENTS: [f64; 10] =
    [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];

/// A rest-to-rest move of the link angle (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestToRest {
    /// Start angle, rad.
    pub from_rad: f64,
    /// End angle, rad.
    pub to_rad: f64,
    /// Duration, s.
    pub duration_s: f64,
}

/// The reference and its first four time derivatives at one instant:
/// rad, rad/s, rad/s², rad/s³, rad/s⁴.
pub type Derivatives = [f64; 5];

impl RestToRest {
    /// A move from `from_rad` to `to_rad` in `duration_s` (finite angles,
    /// a finite positive duration; the error names the field).
    pub fn new(from_rad: f64, to_rad: f64, duration_s: f64) -> Result<RestToRest, PlantError> {
        check_finite("from_rad", from_rad)?;
        check_finite("to_rad", to_rad)?;
        check_positive("duration_s", duration_s)?;
        check_finite("duration_s", duration_s)?;
        Ok(RestToRest { from_rad, to_rad, duration_s })
    }

    /// `qa_ref` and its first four derivatives at `t_s` (before the move
    /// `from_rad` at rest, after it `to_rad` at rest).
    pub fn at(&self, t_s: f64) -> Derivatives {
        if t_s >= self.duration_s {
            return [self.to_rad, 0.0, 0.0, 0.0, 0.0];
        }
        if t_s <= 0.0 {
            return [self.from_rad, 0.0, 0.0, 0.0, 0.0];
        }
        let tau = t_s / self.duration_s;
        let d = self.to_rad - self.from_rad;
        // p and its τ-derivatives by Horner's rule on the derivative's
        // coefficients; the k-th time derivative is p⁽ᵏ⁾(τ)·d/Tᵏ.
        let mut out = [0.0; 5];
        let mut coeffs: Vec<f64> = REST_TO_REST_COEFFICIENTS.to_vec();
        let mut scale = d;
        for (k, o) in out.iter_mut().enumerate() {
            let v = coeffs.iter().rev().fold(0.0, |acc, &a| acc * tau + a);
            *o = if k == 0 { self.from_rad + d * v } else { scale * v };
            coeffs = coeffs.iter().enumerate().skip(1).map(|(i, &a)| i as f64 * a).collect();
            scale /= self.duration_s;
        }
        out
    }
}

/// The flat feedforward of a model arm along a reference (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedforward {
    /// The link-angle reference `qa_ref`, rad.
    pub link_rad: f64,
    /// The motor-angle reference `qm_ref`, rad.
    pub motor_rad: f64,
    /// The feedforward torque `u_ff`, N·m.
    pub torque_nm: f64,
}

impl FlexibleJoint {
    /// The flat feedforward of this arm as the model (`Ja`, `Jm`, `k`, `M`,
    /// `l`, `g`; its dampings ignored) along the reference `r` (`qa_ref`
    /// and its first four derivatives, [`RestToRest::at`]).
    pub fn flat_feedforward(&self, r: &Derivatives) -> Feedforward {
        let (ja, jm, k) = (self.ja_kg_m2, self.jm_kg_m2, self.k_nm_per_rad);
        let mgl = self.gravity_stiffness_nm_per_rad();
        let [q, qd, qdd, _, q4] = *r;
        let qm = q + (ja * qdd + mgl * q.sin()) / k;
        let qm_dd = qdd + (ja * q4 + mgl * (q.cos() * qdd - q.sin() * qd * qd)) / k;
        Feedforward { link_rad: q, motor_rad: qm, torque_nm: jm * qm_dd - k * (q - qm) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// p(τ) by hand: p(0) = 0, p(1) = 1, p(1/2) = 1/2 (odd symmetry about
    /// the midpoint), the first four derivatives zero at both ends; at
    /// τ = 1/2 the velocity is p'(1/2)·d/T with p'(1/2) = 630·(1/4)⁴ = 315/128.
    #[test]
    fn the_polynomial_is_rest_to_rest_to_the_fourth_derivative() {
        let m = RestToRest::new(0.2, 1.2, 0.5).unwrap();
        assert_eq!(m.at(0.0), [0.2, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(m.at(0.5), [1.2, 0.0, 0.0, 0.0, 0.0]);
        for t in [1e-13, 0.5 - 1e-13] {
            let v = m.at(t);
            for (k, x) in v.iter().enumerate().skip(1) {
                assert!(x.abs() < 1e-6, "derivative {k} at {t}: {x}");
            }
        }
        let mid = m.at(0.25);
        assert!((mid[0] - 0.7).abs() < 1e-15, "{mid:?}");
        // p'(τ) = 630 τ⁴ (1 − τ)⁴: 630/256 at τ = 1/2; d = 1 rad, T = 0.5 s.
        assert!((mid[1] - 630.0 / 256.0 / 0.5).abs() < 1e-12, "{mid:?}");
        // Odd about the midpoint: the acceleration and snap vanish there.
        assert!(mid[2].abs() < 1e-9 && mid[4].abs() < 1e-6, "{mid:?}");
        assert!(RestToRest::new(0.0, 1.0, 0.0).is_err());
        assert!(RestToRest::new(f64::NAN, 1.0, 1.0).is_err());
    }

    /// At rest the feedforward holds the link against gravity
    /// (u = M g l sin q, qm = q + M g l sin q / k), and along a move it
    /// makes eqs. 4–5 hold: Ja q̈a + M g l sin qa = k (qm − qa) and
    /// Jm q̈m = u − k (qm − qa), the second derivative of qm_ref checked by
    /// central differences.
    #[test]
    fn the_feedforward_solves_the_equations_of_motion() {
        let arm = FlexibleJoint::default();
        let mgl = arm.gravity_stiffness_nm_per_rad();
        let rest = arm.flat_feedforward(&[1.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((rest.torque_nm - mgl * 1.0f64.sin()).abs() < 1e-14, "{rest:?}");
        assert!((rest.motor_rad - (1.0 + mgl * 1.0f64.sin() / arm.k_nm_per_rad)).abs() < 1e-15);
        let m = RestToRest::new(0.0, 1.0, 0.6).unwrap();
        let h = 1e-4;
        for t in [0.1, 0.25, 0.3, 0.47] {
            let r = m.at(t);
            let f = arm.flat_feedforward(&r);
            let link = arm.ja_kg_m2 * r[2] + mgl * r[0].sin() - arm.k_nm_per_rad * (f.motor_rad - r[0]);
            assert!(link.abs() < 1e-12, "link equation at {t}: {link}");
            let qm = |t: f64| arm.flat_feedforward(&m.at(t)).motor_rad;
            let qm_dd = (qm(t + h) - 2.0 * qm(t) + qm(t - h)) / (h * h);
            let motor = arm.jm_kg_m2 * qm_dd - (f.torque_nm - arm.k_nm_per_rad * (f.motor_rad - r[0]));
            assert!(motor.abs() < 1e-4, "motor equation at {t}: {motor}");
        }
    }
}
