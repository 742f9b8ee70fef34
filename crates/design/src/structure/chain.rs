//! Chains of lead and lag stages with one gain, `C(s) = K·Π (s/zᵢ + 1)/(s/pᵢ + 1)`:
//! the kernel of `lead`, `lag`, `leadlag` and `leadlag2`, each of which is a
//! [`ChainSpec`] in its own file. A stage is centred at ωc with ratio r ≥ 1: a
//! lead has `z = ωc/√r`, `p = ωc·√r` (phase lead `asin((r − 1)/(r + 1))` at
//! ωc, its maximum), a lag `z = ωc·√r`, `p = ωc/√r` (the same phase lag).

use super::param::{check_values, ParamSpec};
use super::{LoopGain, Scale, Structure};
use plant::check_positive;
use plant::{PlantError, Poly, TransferFunction};

/// One stage of a chain: its parameter names, symbols and starting values.
#[derive(Debug)]
pub struct LeadLagStage {
    /// Name of the centre frequency parameter, e.g. `"wlead_rad_s"`.
    pub freq: &'static str,
    /// Report symbol of the centre frequency, e.g. `"ωlead"`.
    pub freq_symbol: &'static str,
    /// Name of the ratio parameter, e.g. `"rlead"`.
    pub ratio: &'static str,
    /// Report symbol of the ratio.
    pub ratio_symbol: &'static str,
    /// A lag stage (zero above the pole) rather than a lead.
    pub lag: bool,
    /// Starting centre frequency, in units of the scale's `w_ref_rad_s`.
    pub freq_guess: f64,
    /// Starting ratio.
    pub ratio_guess: f64,
}

/// A named chain of stages: everything that defines one lead-family structure.
#[derive(Debug)]
pub struct ChainSpec {
    /// Structure name, e.g. `"leadlag"`.
    pub name: &'static str,
    /// The stages in parameter order.
    pub stages: &'static [LeadLagStage],
    /// The formula without the gain factor, e.g. `"(s/z + 1)/(s/p + 1), …"`.
    pub formula: &'static str,
}

/// A lead-family structure: a [`ChainSpec`] with bounds placed by a
/// [`Scale`], and its gain K as the first parameter unless it is gain-free
/// (K = 1, when it sits in series with a part that carries the loop gain).
#[derive(Debug, Clone)]
pub struct LeadLagChain {
    spec: &'static ChainSpec,
    scale: Scale,
    with_gain: bool,
}

/// Zero and pole (rad/s) of a stage centred at `wc` with ratio `r`.
fn zero_pole(wc: f64, r: f64, lag: bool) -> (f64, f64) {
    if lag {
        (wc * r.sqrt(), wc / r.sqrt())
    } else {
        (wc / r.sqrt(), wc * r.sqrt())
    }
}

/// The stage `(s/z + 1)/(s/p + 1)` with a monic denominator: `(p/z)·(s + z)/(s + p)`,
/// that is `r·(s + z)/(s + p)` for a lead and `(s + z)/(r·(s + p))` for a lag.
fn stage_polys(wc: f64, r: f64, lag: bool) -> (Poly, Poly) {
    let (z, p) = zero_pole(wc, r, lag);
    let num = if lag { vec![1.0 / r, z / r] } else { vec![r, r * z] };
    (Poly::from_coeffs(num), Poly::from_coeffs(vec![1.0, p]))
}

/// Phase (degrees) of a lead stage of ratio r at its centre frequency:
/// `asin((r − 1)/(r + 1))`, its maximum.
fn lead_phase_deg(r: f64) -> f64 {
    ((r - 1.0) / (r + 1.0)).asin().to_degrees()
}

impl LeadLagChain {
    /// The chain `spec` with its gain, bounds placed by `scale`.
    pub fn new(spec: &'static ChainSpec, scale: Scale) -> LeadLagChain {
        LeadLagChain { spec, scale, with_gain: true }
    }

    /// Split off the gain (1 when gain-free).
    fn split_gain<'a>(&self, p: &'a [f64]) -> (f64, &'a [f64]) {
        if self.with_gain {
            (p[0], &p[1..])
        } else {
            (1.0, p)
        }
    }
}

impl Structure for LeadLagChain {
    fn name(&self) -> String {
        self.spec.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        let gain = self.with_gain.then(|| ParamSpec::gain(s, "k", "K"));
        gain.into_iter()
            .chain(self.spec.stages.iter().flat_map(|st| {
                [
                    ParamSpec::frequency(s, st.freq, st.freq_symbol, st.freq_guess),
                    ParamSpec::ratio(st.ratio, st.ratio_symbol, st.ratio_guess),
                ]
            }))
            .collect()
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = check_values(self.spec.name, &self.params(), p)?;
        let (k, rest) = self.split_gain(p);
        let mut num = Poly::constant(k);
        let mut den = Poly::constant(1.0);
        for (st, pair) in self.spec.stages.iter().zip(rest.chunks(2)) {
            let wc = check_positive(st.freq, pair[0])?;
            let r = pair[1];
            if r < 1.0 {
                return Err(PlantError::OutOfRange {
                    field: st.ratio.into(),
                    value: r,
                    requirement: "ratio must be >= 1".into(),
                });
            }
            let (n, d) = stage_polys(wc, r, st.lag);
            num = num.mul(&n);
            den = den.mul(&d);
        }
        TransferFunction::from_polys(num, den)
    }

    fn formula(&self) -> String {
        let k = if self.with_gain { "K·" } else { "" };
        format!("{k}{}", self.spec.formula)
    }

    fn has_integrator(&self) -> bool {
        false
    }

    fn loop_gain(&self) -> LoopGain {
        if self.with_gain {
            LoopGain::Optional
        } else {
            LoopGain::Absent
        }
    }

    fn without_gain(&self) -> Option<Box<dyn Structure>> {
        Some(Box::new(LeadLagChain { with_gain: false, ..self.clone() }))
    }

    /// Each stage's zero `z`, pole `p` (rad/s) and phase at its centre (deg),
    /// numbered from 1 when there are several stages.
    fn derived(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        let (_, rest) = self.split_gain(p);
        let n = self.spec.stages.len();
        let mut out = Vec::new();
        for (i, (st, pair)) in self.spec.stages.iter().zip(rest.chunks(2)).enumerate() {
            let (wc, r) = (pair[0], pair[1]);
            let tag = if n == 1 { String::new() } else { (i + 1).to_string() };
            let (z, pole) = zero_pole(wc, r, st.lag);
            out.push((format!("z{tag}"), z, "rad/s"));
            out.push((format!("p{tag}"), pole, "rad/s"));
            let phase = if st.lag { -lead_phase_deg(r) } else { lead_phase_deg(r) };
            out.push((format!("phase{tag} at centre"), phase, "deg"));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::build;

    #[test]
    fn lead_phase_at_centre_is_asin_ratio() {
        let lead = build("lead");
        for &r in &[1.05, 2.0, 4.0, 10.0, 100.0] {
            let wc = 3.0;
            let c = lead.transfer_function(&[1.7, wc, r]).unwrap();
            let phase = c.freq_response(wc).arg().to_degrees();
            let want = ((r - 1.0) / (r + 1.0)).asin().to_degrees();
            assert!(phase > 0.0 && (phase - want).abs() < 1e-10, "r {r}: {phase} vs {want}");
            // and it is the maximum
            for f in [0.9, 1.1] {
                assert!(c.freq_response(wc * f).arg().to_degrees() < phase);
            }
            let lag = build("lag").transfer_function(&[1.7, wc, r]).unwrap();
            assert!((lag.freq_response(wc).arg().to_degrees() + want).abs() < 1e-10);
        }
    }

    #[test]
    fn gain_free_chain_drops_k() {
        let lead = build("lead");
        let free = lead.without_gain().unwrap();
        assert_eq!(free.n_params(), 2);
        assert_eq!(free.params()[0].name, "wc_rad_s");
        assert!(!free.formula().starts_with("K·"), "{}", free.formula());
        // lead K = 1, ωc = 2, r = 4 → z = 1, p = 4: 4(s + 1)/(s + 4), unit DC gain
        let c = free.transfer_function(&[2.0, 4.0]).unwrap();
        assert_eq!(c.num().coeffs(), &[4.0, 4.0]);
        assert_eq!(c.den().coeffs(), &[1.0, 4.0]);
        let d = free.describe(&[2.0, 4.0]);
        assert_eq!(d[2], ("z".to_string(), 1.0, "rad/s"));
        assert_eq!(d[3], ("p".to_string(), 4.0, "rad/s"));
    }
}
