//! `lowpass2`: the second-order low-pass with unit DC gain,
//! `C(s) = ωc²/(s² + 2ζ·ωc·s + ωc²)`.

use super::param::{check_values, ParamSpec};
use super::{filter2, CatalogEntry, LoopGain, Scale, Structure};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};

/// The catalog entry of `lowpass2`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "lowpass2",
    description: "second-order low-pass: ωc²/(s² + 2ζ ωc s + ωc²), unit DC gain",
    build: |s| Box::new(Lowpass2::new(*s)),
};

/// `lowpass2` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Lowpass2 {
    scale: Scale,
}

impl Lowpass2 {
    /// `lowpass2` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Lowpass2 {
        Lowpass2 { scale }
    }
}

impl Structure for Lowpass2 {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        vec![ParamSpec::frequency(&self.scale, "wc_rad_s", "ωc", 10.0), ParamSpec::damping("zeta", "ζ", 0.7)]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let wc = check_positive("wc_rad_s", p[0])?;
        let z = check_non_negative("zeta", p[1])?;
        let (g, den) = filter2(wc, z);
        TransferFunction::from_polys(Poly::constant(g), den)
    }

    fn formula(&self) -> String {
        "ωc²/(s² + 2ζ·ωc·s + ωc²)".into()
    }

    fn has_integrator(&self) -> bool {
        false
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Absent
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn lowpass2_by_hand() {
        assert_tf("lowpass2", &[10.0, 0.5], &[100.0], &[1.0, 10.0, 100.0]);
    }
}
