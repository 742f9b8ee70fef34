//! How the control law of a controller with several channels is
//! implemented ([`crate::channels`]).
//!
//! `C_r` and `C_link` of a two-degree-of-freedom PID both hold the integral
//! action: realized as two cascades, each carries its own integrator, and
//! with a constant reference r both integrator states ramp at ≈ K·r per
//! second while only their difference stays bounded — in single precision
//! the increments then round away (after ~80 min at 1 kHz the link settles
//! far from r). When both channels have a simple pole at s = 0 with the
//! same residue `K = lim s·C(s)` (to [`RESIDUE_TOLERANCE`], relative), the
//! law is realized as
//!
//! `u = K/s·(r − qa) + R_r(r) − R_link(qa) − C_motor(qm)`,
//!
//! `R = C − K/s` (proper, no pole at 0): one integrator on the error
//! `e = r − qa`, discretized by the export's own method (Tustin of K/s:
//! `K/Kt·(z + 1)/(z − 1)`, `Kt = 2/Ts`: `x += K·Ts/2·(e_k + e_{k−1})`), and
//! R_r on r, R_link on qa, C_motor on qm as section cascades. Every map the
//! export uses (Tustin, ZOH) is linear, so the realization has exactly the
//! discretized channels' transfer functions; the margins and the sampled
//! loop are those of the channels. Otherwise the channels stay separate
//! and [`Realization::Separate`] says why.

use crate::sos::{self, PrecisionCheck, Real, Section, Sos, SosState};
use crate::{ChannelExport, ChannelRole, ExportError, Sampling};
use plant::TransferFunction;

/// Two residues of a pole at s = 0 are the same integral action when they
/// agree to this, relative.
pub const RESIDUE_TOLERANCE: f64 = 1e-12;

/// How the control law is implemented.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per export
pub enum Realization {
    /// Channel by channel, no integral action shared (a one-channel
    /// controller, or neither C_r nor C_link has a pole at s = 0).
    Channels,
    /// The integral action of C_r and C_link realized once, on the error.
    Shared(SharedIntegral),
    /// Channel by channel although C_r or C_link integrates: why.
    Separate(String),
}

/// `C_r = K/s + R_r`, `C_link = K/s + R_link` (module doc).
#[derive(Debug, Clone)]
pub struct SharedIntegral {
    /// The residue K of both channels' pole at s = 0 (the link channel's).
    pub gain: f64,
    /// `R_r = C_r − K/s` (None: zero).
    pub reference_rest: Option<TransferFunction>,
    /// `R_link = C_link − K/s` (None: zero).
    pub link_rest: Option<TransferFunction>,
    /// With a sampling: the discrete realization.
    pub discrete: Option<SharedDiscrete>,
}

/// The discrete realization of [`SharedIntegral`].
#[derive(Debug, Clone)]
pub struct SharedDiscrete {
    /// `K/s` discretized (one section, pole z = 1 exactly), on e = r − qa.
    pub integrator: Sos,
    /// `R_r` discretized, on r (a zero section when R_r = 0).
    pub reference_rest: Sos,
    /// `R_link` discretized, on qa.
    pub link_rest: Sos,
    /// Largest relative deviation of the printed coefficients of R_r and
    /// R_link from their discretization ([`crate::CoefficientAccuracy`]).
    pub rest_max_rel_error: f64,
}

/// The scenarios of [`law_precision`]: unit steps `(what, r, qa, qm)`.
pub const PRECISION_SCENARIOS: [(&str, f64, f64, f64); 4] = [
    ("step in r", 1.0, 0.0, 0.0),
    ("step in qa", 0.0, 1.0, 0.0),
    ("step in qm", 0.0, 0.0, 1.0),
    ("r = qa = 1", 1.0, 1.0, 0.0),
];

/// `c − K/s` ([`TransferFunction::minus_integral`]); None when it is zero.
fn rest(c: &TransferFunction, k: f64) -> Result<Option<TransferFunction>, ExportError> {
    c.minus_integral(k)
        .ok_or_else(|| ExportError::Result("controller: C − K/s: no simple pole at s = 0".into()))
}

/// The realization of `channels` ([`crate::channels`] order), discretized
/// with `s` when given (`plants`: every plant path, for the accuracy grid).
pub(crate) fn realize(
    channels: &[ChannelExport],
    plants: &[(String, TransferFunction)],
    s: Option<Sampling>,
) -> Result<Realization, ExportError> {
    let find = |role| channels.iter().find(|c| c.role == role);
    let (Some(cr), Some(cl)) = (find(ChannelRole::Reference), find(ChannelRole::Link)) else {
        return Ok(Realization::Channels);
    };
    let (ir, il) = (cr.tf.integral_residue(), cl.tf.integral_residue());
    let (kr, kl) = match (ir, il) {
        (None, None) => return Ok(Realization::Channels),
        (Some(r), Some(l)) => (r, l),
        (r, _) => {
            let (has, lacks) = if r.is_some() { ("C_r", "C_link") } else { ("C_link", "C_r") };
            return Ok(Realization::Separate(format!(
                "{has} has an integrator (a pole at s = 0), {lacks} none"
            )));
        }
    };
    if (kr - kl).abs() > RESIDUE_TOLERANCE * kr.abs().max(kl.abs()) {
        return Ok(Realization::Separate(format!(
            "the residues of their poles at s = 0 differ: K_r = {} and K_link = {}",
            super::render::lit(kr),
            super::render::lit(kl)
        )));
    }
    let (rr, rl) = (rest(&cr.tf, kl)?, rest(&cl.tf, kl)?);
    let discrete = match s {
        None => None,
        Some(s) => {
            let at = |e: plant::PlantError| {
                ExportError::Result(format!("controller: shared integrator at --ts {}: {e}", s.ts_s))
            };
            let integrator = integrator_sos(kl, s).map_err(at)?;
            let mut worst: f64 = 0.0;
            let mut part = |r: &Option<TransferFunction>| -> Result<Option<Sos>, ExportError> {
                let (sos, e) = rest_sos(r.as_ref(), s, plants).map_err(at)?;
                worst = worst.max(e);
                Ok((e <= crate::COEFFICIENT_TOLERANCE).then_some(sos))
            };
            match (part(&rr)?, part(&rl)?) {
                (Some(reference_rest), Some(link_rest)) => {
                    Some(SharedDiscrete { integrator, reference_rest, link_rest, rest_max_rel_error: worst })
                }
                _ => {
                    return Ok(Realization::Separate(format!(
                        "at this --ts the coefficients of C − K/s reproduce it only to {worst:.3e}, relative"
                    )))
                }
            }
        }
    };
    Ok(Realization::Shared(SharedIntegral { gain: kl, reference_rest: rr, link_rest: rl, discrete }))
}

/// `K/s` discretized by the export's method: one section, its pole at
/// z = 1 exactly.
pub(crate) fn integrator_sos(k: f64, s: Sampling) -> Result<Sos, plant::PlantError> {
    let ki = TransferFunction::new(&[k], &[1.0, 0.0])?;
    let cd = crate::discrete::discretize(&ki, s.ts_s, s.method)?;
    sos::from_zpk(&cd.zpk, s.ts_s)
}

/// The rest `R = C − K/s` of a channel (None: zero, one zero section)
/// discretized, with the largest relative deviation of its printed
/// coefficients from the discretization ([`crate::CoefficientAccuracy`]:
/// the sections', and with `s.polynomials` the expanded form's too).
pub(crate) fn rest_sos(
    r: Option<&TransferFunction>,
    s: Sampling,
    plants: &[(String, TransferFunction)],
) -> Result<(Sos, f64), plant::PlantError> {
    let Some(r) = r else {
        let zero = Section { b: [0.0; 3], a: [1.0, 0.0, 0.0] };
        return Ok((Sos { sections: vec![zero], ts_s: s.ts_s }, 0.0));
    };
    let roots = crate::root_frequencies(r, plants)?;
    let (_, sos, a) = crate::check_coefficients(r, s, &roots)?;
    let e = if s.polynomials { a.sos_max_rel_error.max(a.tf_max_rel_error) } else { a.sos_max_rel_error };
    Ok((sos, e))
}

/// The running discrete law in precision `T`, with exactly the operations
/// and order of the generated C code.
pub struct LawState<T: Real> {
    /// Shared: the integrator on r − qa; None: separate channels.
    integ: Option<SosState<T>>,
    /// `(sign, input index, cascade)`: input 0 = r, 1 = qa, 2 = qm.
    parts: Vec<(bool, usize, SosState<T>)>,
}

impl<T: Real> LawState<T> {
    /// Zero state of the realization of `m` (None without a sampling or
    /// for a one-channel controller).
    pub fn new(m: &crate::ExportModel) -> Option<LawState<T>> {
        let sos_of = |role| m.channel(role).and_then(|c| c.discrete.as_ref()).map(|d| &d.sos);
        let idx = |role| match role {
            ChannelRole::Reference => 0,
            ChannelRole::Link => 1,
            ChannelRole::Motor => 2,
        };
        let mut parts = Vec::new();
        let integ = match &m.realization {
            Realization::Shared(SharedIntegral { discrete: Some(d), .. }) => {
                parts.push((true, 0, SosState::new(&d.reference_rest)));
                parts.push((false, 1, SosState::new(&d.link_rest)));
                Some(SosState::new(&d.integrator))
            }
            Realization::Shared(_) => return None,
            _ => {
                for role in [ChannelRole::Reference, ChannelRole::Link] {
                    parts.push((role.sign() > 0.0, idx(role), SosState::new(sos_of(role)?)));
                }
                None
            }
        };
        if let Some(sm) = sos_of(ChannelRole::Motor) {
            parts.push((false, 2, SosState::new(sm)));
        }
        Some(LawState { integ, parts })
    }

    /// One sample: u for the inputs r, qa, qm.
    pub fn step(&mut self, r: T, qa: T, qm: T) -> T {
        let x = [r, qa, qm];
        let mut u = self.integ.as_mut().map(|i| i.step(r - qa));
        for (plus, i, c) in &mut self.parts {
            let y = c.step(x[*i]);
            u = Some(match (u, *plus) {
                (None, true) => y,
                (None, false) => T::zero() - y,
                (Some(u), true) => u + y,
                (Some(u), false) => u - y,
            });
        }
        u.unwrap_or_else(T::zero)
    }
}

/// Run the discrete law of `m` on constant inputs `(r, qa, qm)` for `n`
/// samples in precision `T` (None as [`LawState::new`]).
pub fn simulate_law<T: Real>(m: &crate::ExportModel, input: (f64, f64, f64), n: usize) -> Option<Vec<T>> {
    let mut st = LawState::<T>::new(m)?;
    let (r, qa, qm) = (T::from_f64(input.0), T::from_f64(input.1), T::from_f64(input.2));
    Some((0..n).map(|_| st.step(r, qa, qm)).collect())
}

/// Float vs double of the implemented law on each of [`PRECISION_SCENARIOS`]
/// (`samples` samples each; empty as [`LawState::new`]).
pub fn law_precision(m: &crate::ExportModel, samples: usize) -> Vec<(&'static str, PrecisionCheck)> {
    let mut out = Vec::new();
    for (what, r, qa, qm) in PRECISION_SCENARIOS {
        let (Some(yd), Some(yf)) =
            (simulate_law::<f64>(m, (r, qa, qm), samples), simulate_law::<f32>(m, (r, qa, qm), samples))
        else {
            return Vec::new();
        };
        let max_abs_diff = yd.iter().zip(&yf).map(|(d, f)| (d - f64::from(*f)).abs()).fold(0.0, f64::max);
        let scale = yd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let max_rel_diff = if scale > 0.0 { max_abs_diff / scale } else { max_abs_diff };
        out.push((what, PrecisionCheck { samples, max_abs_diff, max_rel_diff }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrete::Method;
    use num_complex::Complex64;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    fn channel(role: ChannelRole, c: TransferFunction) -> ChannelExport {
        let zpk = c.zpk().unwrap();
        ChannelExport { role, input: "r", input_doc: "", tf: c, zpk, discrete: None }
    }

    /// A pid2-dual pair: C_r = (b·Kp·s + Ki)/(s·D), C_link = (Kd·s² + Kp·s + Ki)/(s·D).
    fn pair(ki_r: f64) -> Vec<ChannelExport> {
        let d = [1.0, 3749.6, 1.8195e6, 0.0];
        let f = 1.8195e6;
        vec![
            channel(ChannelRole::Reference, tf(&[0.3 * 1.7 * f, ki_r * f], &d)),
            channel(ChannelRole::Link, tf(&[0.18 * f, 1.7 * f, 7.1 * f], &d)),
        ]
    }

    const TUSTIN: Sampling =
        Sampling { ts_s: 5e-4, method: Method::Tustin { prewarp_rad_s: None }, polynomials: true };

    #[test]
    fn shared_integral_reproduces_both_channels() {
        let ch = pair(7.1);
        let Realization::Shared(sh) = realize(&ch, &[], Some(TUSTIN)).unwrap() else { panic!("not shared") };
        assert!((sh.gain - 7.1).abs() <= 1e-14 * 7.1);
        // Continuous: K/s + R = C.
        for (c, r) in [(&ch[0].tf, &sh.reference_rest), (&ch[1].tf, &sh.link_rest)] {
            let r = r.as_ref().unwrap();
            assert_eq!(r.den().degree(), 2);
            for w in [1e-3, 0.1, 10.0, 1e3, 1e5] {
                let s = Complex64::new(0.0, w);
                let (a, b) = (c.eval(s), sh.gain / s + r.eval(s));
                assert!((a - b).norm() <= 1e-12 * a.norm(), "{w}: {a} vs {b}");
            }
        }
        // Discrete: the integrator is Tustin's K·Ts/2·(z + 1)/(z − 1) exactly,
        // and integrator + rest equals the Tustin discretization of the channel.
        // (Tustin's gain K/Kt, Kt = 2/Ts: K·Ts/2 to one rounding.)
        let d = sh.discrete.unwrap();
        let [sec] = d.integrator.sections[..] else { panic!("{:?}", d.integrator) };
        let g = sec.b[0];
        assert!((g - sh.gain * TUSTIN.ts_s / 2.0).abs() <= 2.0 * f64::EPSILON * g, "{g}");
        assert_eq!(sec, Section { b: [g, g, 0.0], a: [1.0, -1.0, 0.0] });
        for (c, rest) in [(&ch[0].tf, &d.reference_rest), (&ch[1].tf, &d.link_rest)] {
            let cd = crate::discrete::discretize(c, TUSTIN.ts_s, TUSTIN.method).unwrap();
            for w in [1e-2, 1.0, 100.0, 3000.0, 6000.0] {
                let a = cd.zpk.freq_response(w, TUSTIN.ts_s);
                let b = d.integrator.freq_response(w) + rest.freq_response(w);
                assert!((a - b).norm() <= 1e-9 * a.norm(), "{w}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn differing_or_missing_integrators_stay_separate() {
        let ch = pair(7.1 * (1.0 + 1e-9));
        let Realization::Separate(why) = realize(&ch, &[], None).unwrap() else { panic!() };
        assert!(why.contains("residues") && why.contains("differ"), "{why}");
        // Equal to rounding: shared.
        let ch = pair(7.1 * (1.0 + 1e-15));
        assert!(matches!(realize(&ch, &[], None).unwrap(), Realization::Shared(_)));
        let mut ch = pair(7.1);
        ch[0] = channel(ChannelRole::Reference, tf(&[2.0], &[1.0, 3.0]));
        let Realization::Separate(why) = realize(&ch, &[], None).unwrap() else { panic!() };
        assert!(why.contains("C_link has an integrator"), "{why}");
        let ch = vec![
            channel(ChannelRole::Reference, tf(&[2.0], &[1.0, 3.0])),
            channel(ChannelRole::Link, tf(&[2.0, 1.0], &[1.0, 3.0])),
        ];
        assert!(matches!(realize(&ch, &[], None).unwrap(), Realization::Channels));
    }

    #[test]
    fn a_pure_integral_reference_path_has_a_zero_rest() {
        let ch = vec![
            channel(ChannelRole::Reference, tf(&[7.1], &[1.0, 0.0])),
            channel(ChannelRole::Link, tf(&[2.0, 7.1], &[1.0, 0.0])),
        ];
        let Realization::Shared(sh) = realize(&ch, &[], Some(TUSTIN)).unwrap() else { panic!() };
        assert!(sh.reference_rest.is_none());
        let d = sh.discrete.unwrap();
        assert_eq!(d.reference_rest.sections[0].b, [0.0; 3]);
    }
}
