//! `pid2-std`: the standard-form PID with second-order filter,
//! `C(s) = K·(1 + 1/(Ti·s) + Td·s)/(s²/ωf² + 2ζf·s/ωf + 1)`.

use super::param::{check_values, ParamSpec};
use super::{filter2, s_poly, CatalogEntry, LoopGain, Scale, Structure};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};

/// The catalog entry of `pid2-std`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pid2-std",
    description: "standard-form PID with second-order filter: K(1 + 1/(Ti s) + Td s)/(s²/ωf² + 2ζf s/ωf + 1)",
    build: |s| Box::new(Pid2Std::new(*s)),
};

/// `pid2-std` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pid2Std {
    scale: Scale,
}

impl Pid2Std {
    /// `pid2-std` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pid2Std {
        Pid2Std { scale }
    }
}

impl Structure for Pid2Std {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        vec![
            ParamSpec::gain(s, "k", "K"),
            ParamSpec::time(s, "ti_s", "Ti", (0.01, 1000.0), 10.0),
            ParamSpec::time(s, "td_s", "Td", (0.001, 100.0), 1.0),
            ParamSpec::frequency(s, "wf_rad_s", "ωf", 10.0),
            ParamSpec::damping("zf", "ζf", 0.7),
        ]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let k = p[0];
        let ti = check_positive("ti_s", p[1])?;
        let td = check_non_negative("td_s", p[2])?;
        let wf = check_positive("wf_rad_s", p[3])?;
        let zf = check_non_negative("zf", p[4])?;
        let (g, den) = filter2(wf, zf);
        let num = Poly::from_coeffs(vec![k * td * g, k * g, k / ti * g]);
        TransferFunction::from_polys(num, den.mul(&s_poly()))
    }

    fn formula(&self) -> String {
        "K·(1 + 1/(Ti·s) + Td·s) / (s²/ωf² + 2ζf·s/ωf + 1)".into()
    }

    fn has_integrator(&self) -> bool {
        true
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Carries
    }

    /// The parallel gains Kp = K, Ki = K/Ti, Kd = K·Td.
    fn derived(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        let (k, ti, td) = (p[0], p[1], p[2]);
        vec![("Kp".into(), k, ""), ("Ki".into(), k / ti, "1/s"), ("Kd".into(), k * td, "s")]
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::{assert_tf, build};

    #[test]
    fn pid2_std_by_hand() {
        // K = 2, Ti = 0.5, Td = 0.25 → Kp = 2, Ki = 4, Kd = 0.5; ωf = 10, ζ = 0.5.
        assert_tf("pid2-std", &[2.0, 0.5, 0.25, 10.0, 0.5], &[50.0, 200.0, 400.0], &[1.0, 10.0, 100.0, 0.0]);
        let d = build("pid2-std").describe(&[2.0, 0.5, 0.25, 10.0, 0.5]);
        assert_eq!(
            &d[5..],
            [("Kp".to_string(), 2.0, ""), ("Ki".into(), 4.0, "1/s"), ("Kd".into(), 0.5, "s")]
        );
    }
}
