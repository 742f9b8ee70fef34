//! `pid2`: the PID with second-order derivative filter,
//! `C(s) = (Kp + Ki/s + Kd·s)/(s²/ωf² + 2ζf·s/ωf + 1)`, and [`PidGains`], its
//! parameters as the PID form that warm starts use.

use super::param::{check_values, ParamSpec};
use super::{filter2, s_poly, CatalogEntry, LoopGain, Scale, Structure};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};

/// The catalog entry of `pid2`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pid2",
    description: "PID with second-order derivative filter: (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζf s/ωf + 1)",
    build: |s| Box::new(Pid2::new(*s)),
};

/// PID gains with a second-order roll-off filter,
/// `C(s) = (Kp + Ki/s + Kd·s)/(s²/ωf² + 2ζf·s/ωf + 1)`: the parameters of
/// `pid2` and the form the convex PID design returns. Gains are in the plant's
/// gain units (for the arm N·m/rad times the unit given).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Proportional gain Kp (plant gain units).
    pub kp: f64,
    /// Integral gain Ki (plant gain units / s).
    pub ki: f64,
    /// Derivative gain Kd (plant gain units · s).
    pub kd: f64,
    /// Filter natural frequency ωf, rad/s.
    pub wf_rad_s: f64,
    /// Filter damping ratio ζf (dimensionless).
    pub zf: f64,
}

impl PidGains {
    /// The gains as `pid2`'s parameter vector `[kp, ki, kd, wf_rad_s, zf]`.
    pub fn values(&self) -> [f64; 5] {
        [self.kp, self.ki, self.kd, self.wf_rad_s, self.zf]
    }

    /// The gains from `pid2`'s parameter vector; `None` unless `p` has 5 entries.
    pub fn from_values(p: &[f64]) -> Option<PidGains> {
        match *p {
            [kp, ki, kd, wf_rad_s, zf] => Some(PidGains { kp, ki, kd, wf_rad_s, zf }),
            _ => None,
        }
    }

    /// `(name, value, unit)` of each gain, with the names and units of `pid2`'s
    /// parameters (`kp` …, `zf`).
    pub fn named(&self) -> Vec<(String, f64, &'static str)> {
        let specs = Pid2::new(Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 }).params();
        specs.into_iter().zip(self.values()).map(|(s, v)| (s.name, v, s.unit)).collect()
    }
}

/// `pid2` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pid2 {
    scale: Scale,
}

impl Pid2 {
    /// `pid2` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pid2 {
        Pid2 { scale }
    }
}

impl Structure for Pid2 {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        vec![
            ParamSpec::gain(s, "kp", "Kp"),
            ParamSpec::integral_gain(s),
            ParamSpec::derivative_gain(s),
            ParamSpec::frequency(s, "wf_rad_s", "ωf", 10.0),
            ParamSpec::damping("zf", "ζf", 0.7),
        ]
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let (kp, ki, kd) = (p[0], p[1], p[2]);
        let wf = check_positive("wf_rad_s", p[3])?;
        let zf = check_non_negative("zf", p[4])?;
        let (g, den) = filter2(wf, zf);
        let num = Poly::from_coeffs(vec![kd * g, kp * g, ki * g]);
        TransferFunction::from_polys(num, den.mul(&s_poly()))
    }

    fn formula(&self) -> String {
        "(Kp + Ki/s + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)".into()
    }

    fn has_integrator(&self) -> bool {
        true
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Carries
    }

    fn pid_gains(&self, p: &[f64]) -> Option<PidGains> {
        PidGains::from_values(p)
    }

    fn pid_warm_start(&self, g: &PidGains) -> Option<Vec<f64>> {
        Some(g.values().to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::test_util::{assert_tf, build};

    #[test]
    fn pid2_by_hand() {
        // (0.5 s² + 2 s + 3)/s · 100/(s² + 2·0.7·10 s + 100)
        assert_tf("pid2", &[2.0, 3.0, 0.5, 10.0, 0.7], &[50.0, 200.0, 300.0], &[1.0, 14.0, 100.0, 0.0]);
    }

    #[test]
    fn pid_gains_are_the_parameters() {
        let st = build("pid2");
        let g = st.pid_gains(&[2.0, 3.0, 0.5, 10.0, 0.7]).unwrap();
        assert_eq!(g, PidGains { kp: 2.0, ki: 3.0, kd: 0.5, wf_rad_s: 10.0, zf: 0.7 });
        assert_eq!(st.pid_warm_start(&g).unwrap(), [2.0, 3.0, 0.5, 10.0, 0.7]);
        assert!(st.pid_gains(&[1.0, 2.0]).is_none());
        assert!(st.has_pid_form());
        let named = g.named();
        let units: Vec<(&str, &str)> = named.iter().map(|(n, _, u)| (n.as_str(), *u)).collect();
        assert_eq!(units, [("kp", ""), ("ki", "1/s"), ("kd", "s"), ("wf_rad_s", "rad/s"), ("zf", "")]);
    }
}
