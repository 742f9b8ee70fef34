//! `pid2z`: the PID with second-order filter parametrized by its zeros,
//! `C(s) = Kd·(s² + 2ζc·ωc·s + ωc²)/(s·(s²/ωf² + 2ζf·s/ωf + 1))`, so
//! `Kp = 2ζc·ωc·Kd` and `Ki = ωc²·Kd`. It gives the same transfer functions as
//! `pid2` with Kp ≥ 0, but lightly damped controller zeros near a plant mode —
//! what the flexible arm needs — are a box in these coordinates rather than a
//! thin sliver in (Kp, Ki, Kd).

use super::param::{check_values, ParamSpec};
use super::{filter2, s_poly, CatalogEntry, LoopGain, PidGains, Scale, Structure};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};

/// The catalog entry of `pid2z`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pid2z",
    description:
        "PID with second-order filter in zero form: Kd(s² + 2ζc ωc s + ωc²)/(s(s²/ωf² + 2ζf s/ωf + 1))",
    build: |s| Box::new(Pid2Zeros::new(*s)),
};

/// `pid2z` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pid2Zeros {
    scale: Scale,
}

impl Pid2Zeros {
    /// `pid2z` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pid2Zeros {
        Pid2Zeros { scale }
    }
}

impl Structure for Pid2Zeros {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        vec![
            ParamSpec::derivative_gain(s),
            ParamSpec::frequency(s, "wc_rad_s", "ωc", 0.3),
            ParamSpec::new("zc", "ζc", "", (1e-3, 5.0), true, 0.5),
            ParamSpec::frequency(s, "wf_rad_s", "ωf", 10.0),
            ParamSpec::damping("zf", "ζf", 0.7),
        ]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let kd = p[0];
        let wc = check_positive("wc_rad_s", p[1])?;
        let zc = check_non_negative("zc", p[2])?;
        let wf = check_positive("wf_rad_s", p[3])?;
        let zf = check_non_negative("zf", p[4])?;
        let (g, den) = filter2(wf, zf);
        let num = Poly::from_coeffs(vec![kd * g, 2.0 * zc * wc * kd * g, wc * wc * kd * g]);
        TransferFunction::from_polys(num, den.mul(&s_poly()))
    }

    fn formula(&self) -> String {
        "Kd·(s² + 2ζc·ωc·s + ωc²) / (s·(s²/ωf² + 2ζf·s/ωf + 1))".into()
    }

    fn has_integrator(&self) -> bool {
        true
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Carries
    }

    /// The parallel gains Kp = 2ζc·ωc·Kd and Ki = ωc²·Kd.
    fn derived(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        match self.pid_gains(p) {
            Some(g) => vec![("Kp".into(), g.kp, ""), ("Ki".into(), g.ki, "1/s")],
            None => vec![],
        }
    }

    /// Kp = 2ζc·ωc·Kd, Ki = ωc²·Kd, Kd, ωf, ζf.
    fn pid_gains(&self, p: &[f64]) -> Option<PidGains> {
        match *p {
            [kd, wc, zc, wf_rad_s, zf] => {
                Some(PidGains { kp: 2.0 * zc * wc * kd, ki: wc * wc * kd, kd, wf_rad_s, zf })
            }
            _ => None,
        }
    }

    /// Kd, ωc = √(Ki/Kd), ζc = Kp/(2·ωc·Kd), ωf, ζf.
    fn pid_warm_start(&self, g: &PidGains) -> Option<Vec<f64>> {
        let wc = (g.ki / g.kd).sqrt();
        Some(vec![g.kd, wc, g.kp / (2.0 * wc * g.kd), g.wf_rad_s, g.zf])
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::{structure_from_name, PidGains, Scale};

    #[test]
    fn pid2_zero_form_by_hand() {
        // Kd = 0.5, ωc = 2, ζc = 0.25, ωf = 10, ζf = 0.7:
        // num = Kd·ωf²·(s² + 2·0.25·2·s + 4) = [50, 50, 200]; den = s(s² + 14 s + 100).
        let st = structure_from_name("pid2z", &Scale::new(21.3, 10.0).unwrap()).unwrap();
        let c = st.transfer_function(&[0.5, 2.0, 0.25, 10.0, 0.7]).unwrap();
        assert_eq!(c.num().coeffs(), &[50.0, 50.0, 200.0]);
        assert_eq!(c.den().coeffs(), &[1.0, 14.0, 100.0, 0.0]);
        assert!(st.has_integrator());
        let d = st.describe(&[0.5, 2.0, 0.25, 10.0, 0.7]);
        let get = |n: &str| d.iter().find(|x| x.0 == n).unwrap().1;
        assert!((get("Kp") - 0.5).abs() < 1e-15 && (get("Ki") - 2.0).abs() < 1e-15);
    }

    #[test]
    fn pid_gains_by_hand() {
        // Kd = 0.5, ωc = 2, ζc = 0.25: Kp = 2·0.25·2·0.5 = 0.5, Ki = 4·0.5 = 2.
        let st = structure_from_name("pid2z", &Scale::new(1.0, 1.0).unwrap()).unwrap();
        let g = st.pid_gains(&[0.5, 2.0, 0.25, 10.0, 0.7]).unwrap();
        assert_eq!(g, PidGains { kp: 0.5, ki: 2.0, kd: 0.5, wf_rad_s: 10.0, zf: 0.7 });
        // and back: ωc = √(2/0.5) = 2, ζc = 0.5/(2·2·0.5) = 0.25
        assert_eq!(st.pid_warm_start(&g).unwrap(), [0.5, 2.0, 0.25, 10.0, 0.7]);
        assert!(st.has_pid_form());
    }
}
