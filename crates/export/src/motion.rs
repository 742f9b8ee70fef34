//! A planned move exported beside the controller: the rest-to-rest
//! reference `qa_ref(t)`, the flat feedforward of its model arm (`qm_ref`,
//! `u_ff`) and the law that tracks it,
//!
//! ```text
//! u = u_ff + C_link·(qa_ref − qa) [+ C_motor·(qm_ref − qm)]
//! ```
//!
//! (every feedback channel on its tracking error; the reference path `C_r`
//! of a step is not used during a move). The move comes from
//! `flexloop move --out MOVE.json` ([`design::moves::MovePlan`]); it must
//! have been planned for this result's arm and channels.
//!
//! The reference, for `0 ≤ t ≤ T` (`q0` before, `q1` after, every
//! derivative zero there):
//!
//! ```text
//! qa_ref = q0 + (q1 − q0)·p(t/T),  p(x) = Σ c_i x^i
//! qm_ref = qa_ref + (Ja·q̈a_ref + M̂·g·l·sin qa_ref)/k̂
//! u_ff   = Jm·q̈m_ref − k̂·(qa_ref − qm_ref),
//! q̈m_ref = q̈a_ref + (Ja·qa_ref⁗ + M̂·g·l·(cos qa_ref·q̈a_ref − sin qa_ref·q̇a_ref²))/k̂
//! ```
//!
//! The generated code evaluates `p` and its derivatives of order 1, 2 and
//! 4 by Horner's rule on the coefficients listed by [`derivative_rows`],
//! clamping `x` to [0, 1] (where those derivatives vanish).

use crate::{ExportError, ExportModel};
use design::model_set::PlantSpec;
use design::moves::MovePlan;
use design::result_file::ResultFile;

/// Relative tolerance of the arm check: the move's model inertias, length
/// and gravity must be the result's (they are printed by `flexloop move`
/// in full precision).
const SAME_ARM_REL: f64 = 1e-12;

impl ExportModel {
    /// Export `plan` beside the controller. Refused (naming the field of the
    /// move file) when it was planned for another arm (Ja, Jm, l, g) or
    /// other channels than the result's.
    pub fn attach_move(&mut self, result: &ResultFile, plan: MovePlan) -> Result<(), ExportError> {
        let res = ExportError::Result;
        let PlantSpec::FlexibleJoint(arm) = &result.plant else {
            return Err(res("plant: a move is planned for the flexible-joint arm; this result's plant is a transfer function".into()));
        };
        let m = &plan.feedforward;
        for (field, got, want) in [
            ("feedforward.ja", m.ja, arm.ja_kg_m2),
            ("feedforward.jm", m.jm, arm.jm_kg_m2),
            ("feedforward.l", m.l, arm.l_m),
            ("feedforward.g", m.g, arm.g_m_s2),
        ] {
            if (got - want).abs() > SAME_ARM_REL * want.abs() {
                return Err(res(format!(
                    "{field}: the move's model has {got}, the result's arm {want}: the move was planned for another arm"
                )));
            }
        }
        let bx = result.uncertainty_box().map_err(|e| res(e.to_string()))?;
        let t = &plan.trajectory;
        design::moves::check_scope(arm, bx.as_ref(), t.from_rad, t.to_rad)
            .map_err(|e| res(format!("trajectory.{e}")))?;
        let names: Vec<&str> = arm.sensors.iter().map(|s| s.name()).collect();
        if plan.channels != names {
            return Err(res(format!(
                "channels: the move was planned for feedback on {:?}, the result's controller feeds back {:?}",
                plan.channels, names
            )));
        }
        if let Some(l) = &mut self.law {
            l.motion = Some(plan.clone());
        }
        self.motion = Some(plan);
        Ok(())
    }
}

/// Rows of coefficients, ascending powers of x, of `p`, `p'`, `p''` and
/// `p''''` (the derivatives the feedforward uses).
pub fn derivative_rows(c: &[f64]) -> [Vec<f64>; 4] {
    let der = |v: &[f64]| -> Vec<f64> { v.iter().enumerate().skip(1).map(|(i, &a)| i as f64 * a).collect() };
    let d1 = der(c);
    let d2 = der(&d1);
    let d4 = der(&der(&d2));
    [c.to_vec(), d1, d2, d4]
}

/// `M̂·g·l` of the plan's model, N·m/rad (its gravity stiffness at 0 rad).
pub fn model_mgl(plan: &MovePlan) -> f64 {
    plan.model_arm().gravity_stiffness_nm_per_rad()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// p = 126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹: p' = 630x⁴(1 − x)⁴ by hand,
    /// so p'(1/2) = 630/256; p'' and p'''' integer rows that sum to 0
    /// (they vanish at x = 1 exactly).
    #[test]
    fn derivative_rows_by_hand() {
        let [p, d1, d2, d4] = derivative_rows(&plant::REST_TO_REST_COEFFICIENTS);
        assert_eq!(p.len(), 10);
        assert_eq!(d1, vec![0.0, 0.0, 0.0, 0.0, 630.0, -2520.0, 3780.0, -2520.0, 630.0]);
        let eval = |v: &[f64], x: f64| v.iter().rev().fold(0.0, |a, &c| a * x + c);
        assert!((eval(&d1, 0.5) - 630.0 / 256.0).abs() < 1e-12);
        assert_eq!(d2.iter().sum::<f64>(), 0.0);
        assert_eq!(d4, vec![0.0, 15120.0, -151200.0, 453600.0, -529200.0, 211680.0]);
    }
}
