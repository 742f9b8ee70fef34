//! The plant's frequency and gain scale, which places every structure's
//! parameter bounds and starting values.

use super::StructureError;
use plant::{PlantError, TransferFunction};
use serde::Serialize;

/// The plant's characteristic frequency and gain, used to place parameter bounds
/// and the initial guess: e.g. `w_ref_rad_s = √(ω1·ω2)` for the arm's two modes and
/// `gain_ref = 1/|G(j·w_ref)|` (the gain that puts the crossover near `w_ref`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scale {
    /// Characteristic frequency of the plant, rad/s (> 0).
    pub w_ref_rad_s: f64,
    /// Compensator gain scale (> 0), e.g. `1/|G(j w_ref)|` or `1/|G(0)|`.
    pub gain_ref: f64,
}

impl Scale {
    /// A validated scale: both values finite and strictly positive.
    pub fn new(w_ref_rad_s: f64, gain_ref: f64) -> Result<Scale, StructureError> {
        let s = Scale { w_ref_rad_s, gain_ref };
        s.validate()?;
        Ok(s)
    }

    /// The scale of a plant `G`: `w_ref_rad_s` is the geometric mean of the
    /// magnitudes of its poles and zeros away from the origin (for the arm, with
    /// lightly damped modes ω1 and ω2 and no other non-zero poles or zeros, √(ω1·ω2)),
    /// and `gain_ref = 1/|G(j·w_ref)|`. Roots with magnitude below 1e-9 times the
    /// largest count as being at the origin.
    ///
    /// When `G(j·w_ref)` is infinite or zero (an undamped pole or zero exactly
    /// at w_ref: 4/(s² + 4) has w_ref = 2 rad/s), the gain is taken at the
    /// nearest of `w_ref·2^(±k/4)`, k = 1, 2, … where it is finite and non-zero.
    /// A plant with no root away from the origin, `G = K·s^m` (1/s, 1/s²), has
    /// its own scale: the frequency where |G(jω)| = 1, `|K|^(−1/m)` (1 rad/s
    /// for a pure gain), and `gain_ref = 1`.
    pub fn from_plant(g: &TransferFunction) -> Result<Scale, StructureError> {
        let mut mags: Vec<f64> = g.poles()?.iter().chain(g.zeros()?.iter()).map(|r| r.norm()).collect();
        let largest = mags.iter().fold(0.0_f64, |m, &v| m.max(v));
        mags.retain(|&v| v > 1e-9 * largest);
        if mags.is_empty() {
            // G = K·s^m: every pole and zero at the origin.
            let num = g.num().coeffs().iter().rev().find(|c| **c != 0.0).copied().unwrap_or(0.0);
            let den = g.den().coeffs().iter().rev().find(|c| **c != 0.0).copied().unwrap_or(1.0);
            let k = (num / den).abs();
            let m = g.num().coeffs().iter().rev().take_while(|c| **c == 0.0).count() as i64
                - g.den().coeffs().iter().rev().take_while(|c| **c == 0.0).count() as i64;
            let w = if m == 0 { 1.0 } else { k.powf(-1.0 / m as f64) };
            if !(w.is_finite() && w > 0.0) {
                return Err(StructureError::Plant(PlantError::Invalid {
                    field: "plant".into(),
                    message: format!(
                        "its gain {k:e} gives no usable frequency scale (|G(jω)| = 1 at ω = {w:e} rad/s)"
                    ),
                }));
            }
            return Scale::new(w, 1.0);
        }
        let w_ref = (mags.iter().map(|v| v.ln()).sum::<f64>() / mags.len() as f64).exp();
        let usable = |w: f64| {
            let m = g.freq_response(w).norm();
            (m.is_finite() && m > 0.0 && (1.0 / m).is_finite()).then_some(1.0 / m)
        };
        for k in 0..=40 {
            let f = (k as f64 / 4.0).exp2();
            for w in [w_ref * f, w_ref / f] {
                if let Some(gain_ref) = usable(w) {
                    return Scale::new(w_ref, gain_ref);
                }
            }
        }
        Err(StructureError::Plant(PlantError::Invalid {
            field: "plant".into(),
            message: format!(
                "|G(jω)| is zero or infinite at every frequency tried around {w_ref:.6e} rad/s: no gain scale"
            ),
        }))
    }

    pub(super) fn validate(&self) -> Result<(), StructureError> {
        for (field, value) in [("w_ref_rad_s", self.w_ref_rad_s), ("gain_ref", self.gain_ref)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(StructureError::InvalidScale { field, value });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::structure_from_name;
    use plant::Poly;

    #[test]
    fn arm_scale_covers_the_known_pid2_filter() {
        // Surrogate of the arm's mode structure: poles ±j4.83, ±j93.7 rad/s.
        let (w1, w2) = (4.83_f64, 93.7_f64);
        let den = Poly::from_coeffs(vec![1.0, 0.0, w1 * w1]).mul(&Poly::from_coeffs(vec![1.0, 0.0, w2 * w2]));
        let g = TransferFunction::from_polys(Poly::constant(1.0e4), den).unwrap();
        let scale = Scale::from_plant(&g).unwrap();
        assert!((scale.w_ref_rad_s - (w1 * w2).sqrt()).abs() < 1e-9);
        let gw = g.freq_response(scale.w_ref_rad_s).norm();
        assert!((scale.gain_ref * gw - 1.0).abs() < 1e-12);
        let s = structure_from_name("pid2", &scale).unwrap();
        let wf = s.params().into_iter().find(|p| p.name == "wf_rad_s").unwrap();
        assert!(wf.lower <= 10.0 && wf.upper >= 300.0, "{wf:?}");
        // a plant with only poles at the origin takes its scale from its gain:
        // |1/(jω)²| = 1 at ω = 1 rad/s
        let int2 = TransferFunction::new(&[1.0], &[1.0, 0.0, 0.0]).unwrap();
        assert_eq!(Scale::from_plant(&int2).unwrap(), Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 });
    }

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    /// Textbook plants with an undamped pole at the reference frequency or no
    /// root away from the origin (hand derivation of each scale).
    #[test]
    fn textbook_plants_have_a_scale() {
        // 4/(s²+4): w_ref = 2 (the pole pair), where |G| is infinite; the gain
        // is taken at 2·2^(1/4) or 2·2^(−1/4): |G(jω)| = 4/|4 − ω²|.
        let s = Scale::from_plant(&tf(&[4.0], &[1.0, 0.0, 4.0])).unwrap();
        assert_eq!(s.w_ref_rad_s, 2.0);
        let w = 2.0 * 2f64.powf(0.25);
        assert!((s.gain_ref - (w * w - 4.0).abs() / 4.0).abs() < 1e-12, "{s:?}");
        // 4/(s(s²+4)): non-zero roots ±j2 only → w_ref = 2 again.
        let s = Scale::from_plant(&tf(&[4.0], &[1.0, 0.0, 4.0, 0.0])).unwrap();
        assert_eq!(s.w_ref_rad_s, 2.0);
        assert!(s.gain_ref.is_finite() && s.gain_ref > 0.0);
        // 1/s: |G(jω)| = 1 at ω = 1; 10/s²: at √10.
        let s = Scale::from_plant(&tf(&[1.0], &[1.0, 0.0])).unwrap();
        assert_eq!((s.w_ref_rad_s, s.gain_ref), (1.0, 1.0));
        let s = Scale::from_plant(&tf(&[10.0], &[1.0, 0.0, 0.0])).unwrap();
        assert!((s.w_ref_rad_s - 10f64.sqrt()).abs() < 1e-12, "{s:?}");
        // A pure gain has no frequency scale: 1 rad/s.
        let s = Scale::from_plant(&tf(&[3.0], &[1.0])).unwrap();
        assert_eq!((s.w_ref_rad_s, s.gain_ref), (1.0, 1.0));
    }

    /// Every structure builds its bounds from those scales.
    #[test]
    fn structures_build_on_textbook_plants() {
        for (num, den) in [
            (vec![4.0], vec![1.0, 0.0, 4.0]),
            (vec![4.0], vec![1.0, 0.0, 4.0, 0.0]),
            (vec![1.0], vec![1.0, 0.0]),
            (vec![1.0], vec![1.0, 0.0, 0.0]),
        ] {
            let scale = Scale::from_plant(&tf(&num, &den)).unwrap();
            let st = structure_from_name("pid2z", &scale).unwrap();
            let p = st.initial_guess();
            assert!(st.transfer_function(&p).is_ok(), "{num:?}/{den:?}");
        }
    }
}
