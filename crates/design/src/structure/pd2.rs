//! `pd2`: the PD with second-order filter, `C(s) = (Kp + Kd·s)/(s²/ωf² + 2ζf·s/ωf + 1)`.

use super::param::{check_values, ParamSpec};
use super::{filter2, CatalogEntry, LoopGain, Scale, Structure};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};

/// The catalog entry of `pd2`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pd2",
    description: "PD with second-order filter: (Kp + Kd s)/(s²/ωf² + 2ζf s/ωf + 1)",
    build: |s| Box::new(Pd2::new(*s)),
};

/// `pd2` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pd2 {
    scale: Scale,
}

impl Pd2 {
    /// `pd2` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pd2 {
        Pd2 { scale }
    }
}

impl Structure for Pd2 {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        vec![
            ParamSpec::gain(s, "kp", "Kp"),
            ParamSpec::derivative_gain(s),
            ParamSpec::frequency(s, "wf_rad_s", "ωf", 10.0),
            ParamSpec::damping("zf", "ζf", 0.7),
        ]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let (kp, kd) = (p[0], p[1]);
        let wf = check_positive("wf_rad_s", p[2])?;
        let zf = check_non_negative("zf", p[3])?;
        let (g, den) = filter2(wf, zf);
        TransferFunction::from_polys(Poly::from_coeffs(vec![kd * g, kp * g]), den)
    }

    fn formula(&self) -> String {
        "(Kp + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)".into()
    }

    fn has_integrator(&self) -> bool {
        false
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Carries
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn pd2_by_hand() {
        // (0.5 s + 2)·100/(s² + 14 s + 100)
        assert_tf("pd2", &[2.0, 0.5, 10.0, 0.7], &[50.0, 200.0], &[1.0, 14.0, 100.0]);
    }
}
