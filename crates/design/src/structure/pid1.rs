//! `pid1`: the parallel PID with first-order derivative filter,
//! `C(s) = Kp + Ki/s + Kd·s/(Tf·s + 1)`. Its roll-off is only first order: it
//! cannot stabilize the flexible-joint arm on its own, but suits other plants.

use super::param::{check_values, ParamSpec};
use super::{CatalogEntry, LoopGain, Scale, Structure};
use plant::check_positive;
use plant::{PlantError, TransferFunction};

/// The catalog entry of `pid1`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pid1",
    description: "parallel PID with first-order derivative filter: Kp + Ki/s + Kd s/(Tf s + 1)",
    build: |s| Box::new(Pid1::new(*s)),
};

/// `pid1` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pid1 {
    scale: Scale,
}

impl Pid1 {
    /// `pid1` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pid1 {
        Pid1 { scale }
    }
}

impl Structure for Pid1 {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        vec![
            ParamSpec::gain(s, "kp", "Kp"),
            ParamSpec::integral_gain(s),
            ParamSpec::derivative_gain(s),
            ParamSpec::time(s, "tf_s", "Tf", (0.01, 100.0), 0.1),
        ]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let (kp, ki, kd) = (p[0], p[1], p[2]);
        let tf = check_positive("tf_s", p[3])?;
        // [Kp·s(Tf s + 1) + Ki(Tf s + 1) + Kd s²] / (s(Tf s + 1)), divided by Tf.
        let num = vec![(kp * tf + kd) / tf, (kp + ki * tf) / tf, ki / tf];
        TransferFunction::new(&num, &[1.0, 1.0 / tf, 0.0])
    }

    fn formula(&self) -> String {
        "Kp + Ki/s + Kd·s/(Tf·s + 1)".into()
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
    fn pid1_by_hand() {
        // 2 + 3/s + 0.5 s/(0.1 s + 1) = (0.7 s² + 2.3 s + 3)/(0.1 s² + s)
        assert_tf("pid1", &[2.0, 3.0, 0.5, 0.1], &[7.0, 23.0, 30.0], &[1.0, 10.0, 0.0]);
    }
}
