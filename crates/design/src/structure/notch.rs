//! `notch`: the notch filter at ωn with unit DC gain,
//! `C(s) = (s² + 2ζz·ωn·s + ωn²)/(s² + 2ζp·ωn·s + ωn²)`, parametrized by its
//! width ζp and depth ζz/ζp (|C(jωn)| = depth).

use super::param::{check_values, ParamSpec};
use super::{CatalogEntry, LoopGain, Scale, Structure};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, TransferFunction};

/// The catalog entry of `notch`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "notch",
    description: "notch at ωn: (s² + 2ζz ωn s + ωn²)/(s² + 2ζp ωn s + ωn²), depth ζz/ζp, unit DC gain",
    build: |s| Box::new(Notch::new(*s)),
};

/// `notch` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Notch {
    scale: Scale,
}

impl Notch {
    /// `notch` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Notch {
        Notch { scale }
    }
}

impl Structure for Notch {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        vec![
            ParamSpec::frequency(&self.scale, "wn_rad_s", "ωn", 1.0),
            ParamSpec::damping("width", "ζp", 0.5),
            ParamSpec::new("depth", "ζz/ζp", "", (1e-3, 0.95), true, 0.1),
        ]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let wn = check_positive("wn_rad_s", p[0])?;
        let zp = check_non_negative("width", p[1])?;
        let depth = check_non_negative("depth", p[2])?;
        if depth > 1.0 {
            return Err(PlantError::OutOfRange {
                field: "depth".into(),
                value: depth,
                requirement: "must be <= 1 (ζz <= ζp)".into(),
            });
        }
        let zz = depth * zp;
        TransferFunction::new(&[1.0, 2.0 * zz * wn, wn * wn], &[1.0, 2.0 * zp * wn, wn * wn])
    }

    fn formula(&self) -> String {
        "(s² + 2ζz·ωn·s + ωn²)/(s² + 2ζp·ωn·s + ωn²), ζp = width, ζz = depth·ζp".into()
    }

    fn has_integrator(&self) -> bool {
        false
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Absent
    }

    /// The zeros' damping ζz = depth·ζp and the depth in dB, 20·log10(depth).
    fn derived(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        vec![("ζz".into(), p[1] * p[2], ""), ("depth".into(), 20.0 * p[2].log10(), "dB")]
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::{assert_tf, build};

    #[test]
    fn notch_by_hand() {
        // ωn = 10, ζp = 0.5, depth 0.2 → ζz = 0.1
        assert_tf("notch", &[10.0, 0.5, 0.2], &[1.0, 2.0, 100.0], &[1.0, 10.0, 100.0]);
    }

    #[test]
    fn notch_unit_dc_gain_and_depth_at_centre() {
        let n = build("notch");
        for &(wn, zp, depth) in &[(10.0, 0.5, 0.2), (93.7, 0.1, 0.01), (4.83, 1.5, 0.9)] {
            let c = n.transfer_function(&[wn, zp, depth]).unwrap();
            assert!((c.dc_gain() - 1.0).abs() < 1e-12);
            assert!((c.freq_response(wn).norm() - depth).abs() < 1e-12);
            // attenuates everywhere (ζz < ζp), least at ωn
            for k in -30..=30 {
                let w = wn * 10f64.powf(k as f64 / 10.0);
                let m = c.freq_response(w).norm();
                assert!(m <= 1.0 + 1e-12 && m >= depth - 1e-12, "w {w}: |C| = {m}");
            }
        }
    }
}
