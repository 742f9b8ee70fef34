//! `pid2-dual`: a PID on the link angle with the derivative on the
//! measurement, a PD on the motor angle, one second-order filter for both,
//! and a set-point weight on the proportional action — a controller on two
//! measured signals (the arm with its motor encoder):
//!
//! ```text
//! F(s)       = ωf²/(s² + 2ζf·ωf·s + ωf²)
//! C_link(s)  = (Kp + Ki/s + Kd·s)·F(s)
//! C_motor(s) = (Kpm + Kdm·s)·F(s)
//! C_r(s)     = (b·Kp + Ki/s)·F(s)
//! u = C_r·r − C_link·qa − C_motor·qm
//! ```
//!
//! The integral acts on the error `r − qa` (C_r and C_link share `Ki/s`, so
//! the link angle follows a constant reference exactly); the derivative acts
//! on the link angle alone (a reference step does not kick the torque); `b`
//! weighs the reference in the proportional action, which sets the
//! reference step's overshoot without changing the loop. The motor PD is
//! collocated with the torque: it damps the joint mode that feedback of the
//! link angle alone cannot. Gains are in N·m/rad (Kp, Kpm), N·m/(rad·s) (Ki)
//! and N·m·s/rad (Kd, Kdm) for the arm.

use super::param::{check_values, ParamSpec};
use super::{filter2, s_poly, CatalogEntry, LoopGain, Scale, Structure};
use crate::controller::{Controller, ReferencePath};
use plant::{check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};

/// The catalog entry of `pid2-dual`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "pid2-dual",
    description: "two sensors: link PID, derivative on the measurement, + motor PD, common filter F = 1/(s²/ωf² + 2ζf s/ωf + 1), \
                  set-point weight b: C_link = (Kp + Ki/s + Kd s)F, C_motor = (Kpm + Kdm s)F, C_r = (b Kp + Ki/s)F",
    build: |s| Box::new(Pid2Dual::new(*s)),
};

/// `pid2-dual` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pid2Dual {
    scale: Scale,
}

impl Pid2Dual {
    /// `pid2-dual` with bounds placed by `scale`.
    pub fn new(scale: Scale) -> Pid2Dual {
        Pid2Dual { scale }
    }

    /// The three transfer functions `(C_link, C_motor, C_r)` for `p`, each
    /// over a monic denominator.
    pub fn channels_at(&self, p: &[f64]) -> Result<[TransferFunction; 3], PlantError> {
        let p = check_values(ENTRY.name, &self.params(), p)?;
        let (kp, ki, kd, kpm, kdm) = (p[0], p[1], p[2], p[3], p[4]);
        let wf = check_positive("wf_rad_s", p[5])?;
        let zf = check_non_negative("zf", p[6])?;
        let b = check_non_negative("b", p[7])?;
        let (g, den) = filter2(wf, zf);
        let den_i = den.mul(&s_poly());
        let link =
            TransferFunction::from_polys(Poly::from_coeffs(vec![kd * g, kp * g, ki * g]), den_i.clone())?;
        let motor = TransferFunction::from_polys(Poly::from_coeffs(vec![kdm * g, kpm * g]), den)?;
        let reference = TransferFunction::from_polys(Poly::from_coeffs(vec![b * kp * g, ki * g]), den_i)?;
        Ok([link, motor, reference])
    }
}

impl Structure for Pid2Dual {
    fn name(&self) -> String {
        ENTRY.name.into()
    }

    fn params(&self) -> Vec<ParamSpec> {
        let s = &self.scale;
        let (w, k) = (s.w_ref_rad_s, s.gain_ref);
        // The bounds of the catalog's kinds; the starting point a loop
        // whose motor PD damps the joint mode and whose link PID holds the
        // link (the arm's, in the plant's scale: Kp ≈ 0.6·K, Ki ≈ 0.4·K·W,
        // Kd ≈ 1.5·K/W, Kpm ≈ 0.7·K, Kdm ≈ 0.8·K/W).
        let at = |mut p: ParamSpec, v: f64| {
            p.initial = v;
            p
        };
        let mut kdm = ParamSpec::derivative_gain(s);
        (kdm.name, kdm.symbol) = ("kdm".into(), "Kdm".into());
        vec![
            at(ParamSpec::gain(s, "kp", "Kp"), 0.6 * k),
            at(ParamSpec::integral_gain(s), 0.4 * k * w),
            at(ParamSpec::derivative_gain(s), 1.5 * k / w),
            at(ParamSpec::gain(s, "kpm", "Kpm"), 0.7 * k),
            at(kdm, 0.8 * k / w),
            // The filter may sit higher than the catalog's 100·W: it only
            // rolls off the derivatives, and placed low its lag moves the
            // collocated loop's high-frequency phase crossover down to
            // where |L| is large (the arm's sampled GM falls from 20.4 dB
            // with ωf = 3100 rad/s to 15.8 dB at 1000 rad/s, same gains).
            ParamSpec::new("wf_rad_s", "ωf", "rad/s", (w / 100.0, 300.0 * w), true, 100.0 * w),
            ParamSpec::damping("zf", "ζf", 0.5),
            ParamSpec::new("b", "b", "", (0.0, 1.5), false, 1.0),
        ]
    }

    fn channels(&self) -> usize {
        2
    }

    /// A controller on two signals has no single transfer function: the
    /// error says so (every caller that evaluates a loop takes
    /// [`Structure::controller`]).
    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        check_values(ENTRY.name, &self.params(), p)?;
        Err(PlantError::Invalid {
            field: ENTRY.name.into(),
            message: "feeds back two measured signals (link and motor angle): it has a channel per signal, \
                      not one transfer function"
                .into(),
        })
    }

    fn controller(&self, p: &[f64]) -> Result<Controller, PlantError> {
        let [link, motor, reference] = self.channels_at(p)?;
        Controller::new(vec![link, motor], ReferencePath::Filter(Box::new(reference)))
    }

    fn formula(&self) -> String {
        "u = (b·Kp + Ki/s)·F·r − (Kp + Ki/s + Kd·s)·F·qa − (Kpm + Kdm·s)·F·qm, F = 1/(s²/ωf² + 2ζf·s/ωf + 1)"
            .into()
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
    use super::*;
    use crate::structure::test_util::{assert_coeffs, build};

    #[test]
    fn channels_by_hand() {
        // Kp 2, Ki 3, Kd 0.5, Kpm 4, Kdm 0.25, ωf 10, ζf 0.7, b 0.5:
        // F = 100/(s² + 14 s + 100).
        let st = build("pid2-dual");
        assert_eq!(st.channels(), 2);
        let p = [2.0, 3.0, 0.5, 4.0, 0.25, 10.0, 0.7, 0.5];
        let k = st.controller(&p).unwrap();
        let (link, motor) = (&k.feedback()[0], &k.feedback()[1]);
        assert_coeffs(link.num().coeffs(), &[50.0, 200.0, 300.0]);
        assert_coeffs(link.den().coeffs(), &[1.0, 14.0, 100.0, 0.0]);
        assert_coeffs(motor.num().coeffs(), &[25.0, 400.0]);
        assert_coeffs(motor.den().coeffs(), &[1.0, 14.0, 100.0]);
        let ReferencePath::Filter(r) = k.reference() else { panic!("a reference path") };
        assert_coeffs(r.num().coeffs(), &[100.0, 300.0]);
        assert_coeffs(r.den().coeffs(), &[1.0, 14.0, 100.0, 0.0]);
        let e = st.transfer_function(&p).unwrap_err().to_string();
        assert!(e.contains("two measured signals"), "{e}");
        assert!(st.controller(&p[..7]).is_err());
    }
}
