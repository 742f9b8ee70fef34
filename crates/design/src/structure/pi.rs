//! `pi`: the proportional-integral controller `C(s) = Kp + Ki/s`.

use super::param::{check_values, ParamSpec};
use super::{CatalogEntry, LoopGain, Scale, Structure};
use plant::{PlantError, TransferFunction};

/// The catalog entry of `pi`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pi",
    description: "proportional-integral: Kp + Ki/s",
    build: |s| Box::new(Pi::new(*s)),
};

/// `pi` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pi {
    scale: Scale,
}

impl Pi {
    /// `pi` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pi {
        Pi { scale }
    }
}

impl Structure for Pi {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        vec![ParamSpec::gain(&self.scale, "kp", "Kp"), ParamSpec::integral_gain(&self.scale)]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        TransferFunction::new(&[p[0], p[1]], &[1.0, 0.0])
    }

    fn formula(&self) -> String {
        "Kp + Ki/s".into()
    }

    fn has_integrator(&self) -> bool {
        true
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Carries
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn pi_by_hand() {
        assert_tf("pi", &[2.0, 3.0], &[2.0, 3.0], &[1.0, 0.0]);
    }
}
