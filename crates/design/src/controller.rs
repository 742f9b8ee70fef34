//! The controller as channels: one feedback path per measured signal and a
//! reference path,
//!
//! `u = C_r(s)·r − Σᵢ Cᵢ(s)·yᵢ`,
//!
//! around a plant member `yᵢ = (Nᵢ·u + Ndᵢ·d)/Dg` ([`PlantMember`]: the
//! numerators from the control input u and from the disturbance d to each
//! measured signal over the plant's common denominator). Signal 0 is the
//! controlled output (the link angle of the arm). With `Cᵢ = Ncᵢ/Dcᵢ`,
//! `Dc = Πⱼ Dcⱼ` and `Πᵢ' = Πⱼ≠ᵢ Dcⱼ` (shared factors once, below), the loop broken at the plant input is
//! `L = Σᵢ Cᵢ·Gᵢ = (Σᵢ Ncᵢ·Nᵢ·Πᵢ')/(Dg·Dc)` and the closed loop's
//! characteristic polynomial `χ = Dg·Dc + Σᵢ Ncᵢ·Nᵢ·Πᵢ'`, formed without
//! cancellation. The paths to the controlled output and the control input,
//! with `C_r = Ncr/Dcr`:
//!
//! - reference: `y₀/r = G₀·C_r/(1 + L) = N₀·Ncr·Dc/(Dcr·χ)`,
//!   `u/r = C_r/(1 + L) = Ncr·Dg·Dc/(Dcr·χ)`;
//! - disturbance: `y₀/d = (Gd₀·(1 + L) − G₀·Σᵢ Cᵢ·Gdᵢ)/(1 + L)
//!   = (Nd₀·Dc + Σᵢ Ncᵢ·Πᵢ'·Mᵢ)/χ` with the minors
//!   `Mᵢ = (Nd₀·Nᵢ − N₀·Ndᵢ)/Dg`, polynomials for a member of a
//!   state-space model (every 2×2 minor of its transfer matrix has only the
//!   plant's poles); a remainder of the division beyond rounding is an error;
//!   `u/d = −Σᵢ Cᵢ·Gdᵢ/(1 + L) = −(Σᵢ Ncᵢ·Ndᵢ·Πᵢ')/χ` (no reference:
//!   `u = −Σᵢ Cᵢ·yᵢ` with `yᵢ = Gᵢ·u + Gdᵢ·d`).
//!
//! Channels whose denominators are one polynomial up to a power of s (a
//! PID and a PD behind one filter: `s·F_d` and `F_d`) share it: `Dc` holds
//! it once, with the highest power of s, and `Πᵢ' = Dc/Dcᵢ` — the closed
//! loop of a controller that realizes the shared filter once (a realization
//! with a copy per channel has two more modes, stable ones no signal sees).
//! A reference path with the link channel's integral action (`C_r` and
//! `C_link` with the same residue at s = 0) must be realized with that
//! integral once, on the error `r − y₀`: two integrators, driven by r and
//! by y₀, would each grow with a constant reference, their difference alone
//! bounded (the nonlinear arm's simulation and the exports realize it so).
//!
//! The one-degree-of-freedom loop of a single sensor is the case
//! `C_r = C₀` with one channel ([`ReferencePath::Error`]: the controller
//! acts on the error `r − y₀`): `L = C·G`, `y/r = L/(1 + L)`,
//! `u/r = C/(1 + L)`, `y/d = Gd/(1 + L)`, `u/d = −C·Gd/(1 + L) = −Nc·Nd/χ`.
//! Those are formed with exactly the
//! operations they always were (the same coefficients, bit for bit); more
//! channels and a separate reference path are the general formulas above.

use crate::family::ExactPlantMember;
pub use crate::family::PlantMember;
use plant::exact::ExactPoly;
use plant::{PlantError, Poly, TransferFunction};

/// How the reference enters the controller.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferencePath {
    /// `C_r = C₀`: the first channel acts on the error `r − y₀` (one degree
    /// of freedom).
    Error,
    /// A reference path of its own (two degrees of freedom, feedforward).
    Filter(Box<TransferFunction>),
}

/// A controller with one feedback channel per measured signal and a
/// reference path (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    feedback: Vec<TransferFunction>,
    reference: ReferencePath,
}

/// The closed loop of a [`Controller`] around a [`PlantMember`], every path
/// over the same characteristic polynomial (no cancellation).
#[derive(Debug, Clone)]
pub struct ClosedLoopPaths {
    /// The loop broken at the plant input, `L = Σᵢ Cᵢ·Gᵢ`.
    pub loop_gain: TransferFunction,
    /// `y₀/r`, the controlled output's response to the reference.
    pub reference: TransferFunction,
    /// `u/r`, the control input's response to the reference.
    pub effort: TransferFunction,
    /// `y₀/d`, the controlled output's response to the disturbance.
    pub disturbance: TransferFunction,
    /// `u/d`, the control input's response to the disturbance (no
    /// reference): `−(Σᵢ Ncᵢ·Ndᵢ·Πᵢ')/χ`, one channel `−Nc·Nd/χ`.
    pub disturbance_effort: TransferFunction,
}

impl Controller {
    /// The one-degree-of-freedom controller of a single sensor:
    /// `u = C·(r − y)`.
    pub fn single(c: TransferFunction) -> Controller {
        Controller { feedback: vec![c], reference: ReferencePath::Error }
    }

    /// A controller with the feedback channels `feedback` (one per measured
    /// signal, in the plant's order) and the reference path `reference`;
    /// every transfer function proper, at least one channel.
    pub fn new(feedback: Vec<TransferFunction>, reference: ReferencePath) -> Result<Controller, PlantError> {
        if feedback.is_empty() {
            return Err(PlantError::Invalid {
                field: "controller".into(),
                message: "no feedback channel: a controller needs at least one".into(),
            });
        }
        for (i, c) in feedback.iter().enumerate() {
            c.require_proper(&format!("controller.feedback[{i}]"))?;
        }
        if let ReferencePath::Filter(cr) = &reference {
            cr.require_proper("controller.reference")?;
        }
        Ok(Controller { feedback, reference })
    }

    /// The feedback channels, one per measured signal.
    pub fn feedback(&self) -> &[TransferFunction] {
        &self.feedback
    }

    /// The reference path.
    pub fn reference(&self) -> &ReferencePath {
        &self.reference
    }

    /// The single transfer function of a one-degree-of-freedom controller
    /// of one sensor (`None` with more channels or a reference path).
    pub fn as_single(&self) -> Option<&TransferFunction> {
        match (&self.feedback[..], &self.reference) {
            ([c], ReferencePath::Error) => Some(c),
            _ => None,
        }
    }

    /// Check that the plant member has one measured signal per channel.
    fn check_member(&self, p: &PlantMember) -> Result<(), PlantError> {
        self.check_signals(p.signals())
    }

    /// Check that a plant with `signals` measured signals has one per channel.
    fn check_signals(&self, signals: usize) -> Result<(), PlantError> {
        if signals != self.feedback.len() {
            return Err(PlantError::Invalid {
                field: "controller".into(),
                message: format!(
                    "{} feedback channel(s) for a plant with {signals} measured signal(s)",
                    self.feedback.len()
                ),
            });
        }
        Ok(())
    }

    /// The loop broken at the plant input, `L = Σᵢ Cᵢ·Gᵢ`, over `Dg·Dc`
    /// (no cancellation); one channel: `C·G`.
    pub fn loop_gain(&self, p: &PlantMember) -> Result<TransferFunction, PlantError> {
        self.check_member(p)?;
        if let [c] = &self.feedback[..] {
            return Ok(c.series(&p.controlled()?));
        }
        let (num, dc) = self.weighted_sum(p.measured());
        TransferFunction::from_polys(num, p.den().mul(&dc))
    }

    /// `(D, N)` with `L = N/D` (no cancellation), the polynomials the box
    /// proof works on: one channel `(Dc·Dg, Nc·N₀)`; several
    /// `(Dg·Dc, Σᵢ Ncᵢ·Nᵢ·Πᵢ')`. Multilinear in the plant's parameters when
    /// the member's coefficients are.
    pub fn loop_polys(&self, p: &PlantMember) -> Result<(Poly, Poly), PlantError> {
        self.check_member(p)?;
        if let [c] = &self.feedback[..] {
            return Ok((c.den().mul(p.den()), c.num().mul(&p.measured()[0])));
        }
        let (num, dc) = self.weighted_sum(p.measured());
        Ok((p.den().mul(&dc), num))
    }

    /// [`Controller::loop_polys`] computed exactly on an exact member (the
    /// controller's coefficients taken as the exact binary values they are).
    pub fn exact_loop_polys(&self, p: &ExactPlantMember) -> Result<(ExactPoly, ExactPoly), PlantError> {
        self.check_signals(p.measured.len())?;
        if let [c] = &self.feedback[..] {
            let (cn, cd) = (ExactPoly::from_poly(c.num()), ExactPoly::from_poly(c.den()));
            return Ok((cd.mul(&p.den), cn.mul(&p.measured[0])));
        }
        let common = self.common_denominator();
        let exact = |f: &Factors| {
            f.cores.iter().fold(ExactPoly::constant(1.0), |acc, &(g, q)| {
                let core = match common.cores.get(g) {
                    Some(c) => ExactPoly::from_poly(c),
                    None => ExactPoly::constant(1.0),
                };
                acc.mul(&core.shift_up(q))
            })
        };
        let mut num = ExactPoly::zero();
        for ((c, ni), cof) in self.feedback.iter().zip(&p.measured).zip(&common.cofactors) {
            num = num.add(&ExactPoly::from_poly(c.num()).mul(ni).mul(&exact(cof)));
        }
        Ok((exact(&common.dc).mul(&p.den), num))
    }

    /// `(Σᵢ Ncᵢ·Xᵢ·Πᵢ', Dc)` for the numerators `x` (one per channel), over
    /// the channels' common denominator ([`Controller::common_denominator`]).
    fn weighted_sum(&self, x: &[Poly]) -> (Poly, Poly) {
        let common = self.common_denominator();
        let mut num = Poly::from_coeffs(vec![0.0]);
        for ((c, xi), cof) in self.feedback.iter().zip(x).zip(&common.cofactors) {
            num = num.add(&c.num().mul(xi).mul(&common.product(cof)));
        }
        (num, common.product(&common.dc))
    }

    /// The channels' common denominator `Dc` and each channel's cofactor
    /// `Πᵢ' = Dc/Dcᵢ`. Channels whose denominators are the same polynomial
    /// up to a power of s (bit for bit: a PID and a PD behind one filter,
    /// `s·F_d` and `F_d`) share it: it enters `Dc` once, with the highest
    /// power of s, so the closed loop has the poles of a controller that
    /// realizes the shared filter once (a second copy would only add modes
    /// that no signal sees). Other denominators multiply.
    fn common_denominator(&self) -> CommonDenominator {
        let mut cores: Vec<Poly> = Vec::new();
        let mut power: Vec<usize> = Vec::new();
        let mut of_channel: Vec<(usize, usize)> = Vec::new();
        for c in &self.feedback {
            let d = c.den().coeffs();
            let q = d.iter().rev().take_while(|&&v| v == 0.0).count().min(d.len() - 1);
            let core = Poly::from_coeffs(d[..d.len() - q].to_vec());
            let g = match cores.iter().position(|k| *k == core) {
                Some(g) => g,
                None => {
                    cores.push(core);
                    power.push(0);
                    cores.len() - 1
                }
            };
            power[g] = power[g].max(q);
            of_channel.push((g, q));
        }
        let all = |skip: Option<usize>| Factors {
            cores: (0..cores.len()).filter(|&g| Some(g) != skip).map(|g| (g, power[g])).collect(),
        };
        let cofactors = of_channel
            .iter()
            .map(|&(g, q)| {
                let mut f = all(Some(g));
                f.cores.push((usize::MAX, power[g] - q));
                f
            })
            .collect();
        CommonDenominator { dc: all(None), cofactors, cores }
    }

    /// Every closed-loop path to the controlled output and the control
    /// input (module doc), over the characteristic polynomial `D + N` of
    /// `L = N/D`.
    pub fn closed_loop(&self, p: &PlantMember) -> Result<ClosedLoopPaths, PlantError> {
        self.closed_loop_of(p, self.loop_gain(p)?)
    }

    /// [`Controller::closed_loop`] with the loop gain `l` already formed
    /// by [`Controller::loop_gain`] on `p` (an evaluation forms it first for
    /// the stability and margin stages).
    pub fn closed_loop_of(
        &self,
        p: &PlantMember,
        l: TransferFunction,
    ) -> Result<ClosedLoopPaths, PlantError> {
        // χ from the member's own polynomials, as the effort and disturbance
        // numerators are (`l` may carry a power-of-two normalization of
        // extreme coefficients, which would scale those paths wrongly).
        let (d, n) = self.loop_polys(p)?;
        let chi = d.add(&n);
        if let Some(c) = self.as_single() {
            // One channel, error feedback: exactly the formulas of the
            // single loop (T from L, u/r = Nc·Dg/χ, y/d = Nd·Dc/χ,
            // u/d = −Nc·Nd/χ).
            let reference = l.unity_feedback()?;
            let effort = TransferFunction::from_polys(c.num().mul(p.den()), chi.clone())?;
            let disturbance_effort =
                TransferFunction::from_polys(c.num().mul(&p.disturbance()[0]).scale(-1.0), chi.clone())?;
            let disturbance = TransferFunction::from_polys(p.disturbance()[0].mul(c.den()), chi)?;
            return Ok(ClosedLoopPaths { loop_gain: l, reference, effort, disturbance, disturbance_effort });
        }
        let common = self.common_denominator();
        let dc = common.product(&common.dc);
        let (ncr, dcr) = match &self.reference {
            ReferencePath::Error => (self.feedback[0].num().clone(), self.feedback[0].den().clone()),
            ReferencePath::Filter(cr) => (cr.num().clone(), cr.den().clone()),
        };
        let (n0, nd0) = (&p.measured()[0], &p.disturbance()[0]);
        // When the reference path has exactly the denominator of a channel
        // (a set-point weighted PID: C_r and C_link over one s·F), `Dc/Dcr`
        // is that product without the channel's factor, formed exactly: the
        // paths then have χ's poles only.
        let (over, path_den) = match self.feedback.iter().position(|c| *c.den() == dcr) {
            Some(j) => (common.product(&common.cofactors[j]), chi.clone()),
            None => (dc.clone(), dcr.mul(&chi)),
        };
        let reference = TransferFunction::from_polys(n0.mul(&ncr).mul(&over), path_den.clone())?;
        let effort = TransferFunction::from_polys(ncr.mul(p.den()).mul(&over), path_den)?;
        let mut minors = Vec::with_capacity(p.signals());
        for (i, (ni, ndi)) in p.measured().iter().zip(p.disturbance()).enumerate() {
            let m = nd0.mul(ni).sub(&n0.mul(ndi));
            minors.push(divide_exactly(&m, p.den(), i)?);
        }
        let (sum, _) = self.weighted_sum(&minors);
        let (to_u, _) = self.weighted_sum(p.disturbance());
        let disturbance_effort = TransferFunction::from_polys(to_u.scale(-1.0), chi.clone())?;
        let disturbance = TransferFunction::from_polys(nd0.mul(&dc).add(&sum), chi)?;
        Ok(ClosedLoopPaths { loop_gain: l, reference, effort, disturbance, disturbance_effort })
    }
}

/// A product of the shared denominator factors: `(factor, power of s)`
/// pairs, [`usize::MAX`] standing for the factor 1 (a power of s alone).
#[derive(Debug, Clone)]
struct Factors {
    cores: Vec<(usize, usize)>,
}

/// The channels' common denominator ([`Controller::common_denominator`]):
/// the distinct denominators without their factors of s (`cores`), `Dc`
/// and each channel's cofactor as products of them.
#[derive(Debug, Clone)]
struct CommonDenominator {
    cores: Vec<Poly>,
    dc: Factors,
    cofactors: Vec<Factors>,
}

impl CommonDenominator {
    /// The polynomial of a product of factors.
    fn product(&self, f: &Factors) -> Poly {
        let one = Poly::from_coeffs(vec![1.0]);
        f.cores.iter().fold(one.clone(), |acc, &(g, q)| {
            let core = if g == usize::MAX { &one } else { &self.cores[g] };
            let mut c = core.coeffs().to_vec();
            c.extend(std::iter::repeat_n(0.0, q));
            acc.mul(&Poly::from_coeffs(c))
        })
    }
}

/// `m / dg`, which for a state-space member is a polynomial; an error names
/// signal `i` when the remainder exceeds rounding (1e-9 of `m`'s scale).
fn divide_exactly(m: &Poly, dg: &Poly, i: usize) -> Result<Poly, PlantError> {
    let scale = m.max_abs();
    if scale == 0.0 {
        return Ok(Poly::from_coeffs(vec![0.0]));
    }
    if m.degree() < dg.degree() {
        return Err(not_divisible(i));
    }
    let (q, r) = m.div_rem(dg);
    if r.max_abs() > 1e-9 * scale {
        return Err(not_divisible(i));
    }
    Ok(q)
}

fn not_divisible(i: usize) -> PlantError {
    {
        PlantError::Invalid {
            field: format!("plant.disturbance[{i}]"),
            message: format!(
                "the disturbance and control paths of signals 0 and {i} do not share the plant's poles \
                 (Nd₀·N{i} − N₀·Nd{i} is not divisible by the common denominator): not a member of one state-space model"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    fn poly(c: &[f64]) -> Poly {
        Poly::from_coeffs(c.to_vec())
    }

    /// `a` and `b` are the same rational function: `Na·Db = Nb·Da` to
    /// `tol` of the coefficients' scale.
    fn same(a: &TransferFunction, b: &TransferFunction, tol: f64) {
        let l = a.num().mul(b.den());
        let r = b.num().mul(a.den());
        let d = l.sub(&r);
        let scale = l.coeffs().iter().chain(r.coeffs()).fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(d.coeffs().iter().all(|v| v.abs() <= tol * scale), "{a} vs {b}: {d:?}");
    }

    #[test]
    fn one_channel_is_the_single_loop_bit_for_bit() {
        let g = tf(&[31.0], &[0.00012, 0.0005, 1.05717844, 0.2, 24.63291]);
        let c = tf(&[62.44, 17.54, 484.08], &[1.0, 52.0, 510.9, 0.0]);
        let k = Controller::single(c.clone());
        let cl = k.closed_loop(&PlantMember::input_disturbance(&g)).unwrap();
        let l = c.series(&g);
        assert_eq!(cl.loop_gain, l);
        assert_eq!(cl.reference, l.unity_feedback().unwrap());
        let chi = l.den().add(l.num());
        assert_eq!(cl.effort, TransferFunction::from_polys(c.num().mul(g.den()), chi.clone()).unwrap());
        assert_eq!(
            cl.disturbance_effort,
            TransferFunction::from_polys(c.num().mul(g.num()).scale(-1.0), chi.clone()).unwrap()
        );
        assert_eq!(cl.disturbance, TransferFunction::from_polys(g.num().mul(c.den()), chi).unwrap());
        assert_eq!(k.as_single(), Some(&c));
    }

    /// Two sensors by hand: Dg = s(s+1), position N₀ = 1, velocity N₁ = s,
    /// the disturbance at the input (Ndᵢ = Nᵢ), position gain kp, velocity
    /// gain kv: L = (kp + kv·s)/(s(s+1)), χ = s² + (1+kv)s + kp; with
    /// C_r = kp: y₀/r = kp/χ, u/r = kp·s(s+1)/χ; the minors vanish, so
    /// y₀/d = 1/χ; u/d = −(kp·1 + kv·s)/χ.
    #[test]
    fn two_channels_give_the_hand_derived_paths() {
        let (kp, kv) = (4.0, 3.0);
        let p = PlantMember::new(
            poly(&[1.0, 1.0, 0.0]),
            vec![poly(&[1.0]), poly(&[1.0, 0.0])],
            vec![poly(&[1.0]), poly(&[1.0, 0.0])],
        )
        .unwrap();
        let fb = vec![tf(&[kp], &[1.0]), tf(&[kv], &[1.0])];
        let k = Controller::new(fb.clone(), ReferencePath::Filter(Box::new(tf(&[kp], &[1.0])))).unwrap();
        assert!(k.as_single().is_none());
        let cl = k.closed_loop(&p).unwrap();
        same(&cl.loop_gain, &tf(&[kv, kp], &[1.0, 1.0, 0.0]), 1e-14);
        let chi = [1.0, 1.0 + kv, kp];
        same(&cl.reference, &tf(&[kp], &chi), 1e-14);
        same(&cl.effort, &tf(&[kp, kp, 0.0], &chi), 1e-14);
        same(&cl.disturbance, &tf(&[1.0], &chi), 1e-14);
        same(&cl.disturbance_effort, &tf(&[-kv, -kp], &chi), 1e-14);
        // Error feedback on the first channel: C_r = C₀ = kp, the same paths.
        let e = Controller::new(fb, ReferencePath::Error).unwrap();
        same(&e.closed_loop(&p).unwrap().reference, &tf(&[kp], &chi), 1e-14);
    }

    /// Two masses m₁ = m₂ = 1 joined by a spring k (the ACC benchmark),
    /// force u on mass 1, disturbance d on mass 2, both positions measured:
    /// Dg = s²(s² + 2k); y₁ = x₂: N₀ = k, Nd₀ = s² + k; y₂ = x₁:
    /// N₁ = s² + k, Nd₁ = k. Feedback on x₂ only (C₁ = 0 would be a
    /// zero TF, so a tiny gain stands in below) reduces to one sensor:
    /// y₀/d = (Nd₀·Dc + Nc₁·M₁)/χ with M₁ = (Nd₀·N₁ − N₀·Nd₁)/Dg = 1 —
    /// by hand, (s²+k)² − k² = s²(s² + 2k).
    #[test]
    fn a_disturbance_on_the_second_mass_follows_the_minor_formula() {
        let k = 1.5;
        let dg = poly(&[1.0, 0.0, 2.0 * k, 0.0, 0.0]);
        let p = PlantMember::new(
            dg.clone(),
            vec![poly(&[k]), poly(&[1.0, 0.0, k])],
            vec![poly(&[1.0, 0.0, k]), poly(&[k])],
        )
        .unwrap();
        let c0 = tf(&[2.0, 1.0], &[0.1, 1.0]);
        let c1 = tf(&[0.5], &[1.0]);
        let ctl = Controller::new(vec![c0.clone(), c1.clone()], ReferencePath::Error).unwrap();
        let cl = ctl.closed_loop(&p).unwrap();
        // By hand: y₀/d = (Nd₀·Dc₀ + Nc₀·0 + Nc₁·Dc₀·1)/χ, Dc₁ = 1, M₀ = 0.
        let chi = cl.loop_gain.den().add(cl.loop_gain.num());
        let want = poly(&[1.0, 0.0, k]).mul(c0.den()).add(&c1.num().mul(c0.den()));
        same(&cl.disturbance, &TransferFunction::from_polys(want, chi).unwrap(), 1e-13);
        // And from the loop equations themselves at a few points s:
        // u = −Σ Cᵢ·yᵢ, yᵢ = Gᵢ·u + Gdᵢ (d = 1), so
        // u = −Σ Cᵢ·Gdᵢ / (1 + Σ Cᵢ·Gᵢ) and y₀ = G₀·u + Gd₀.
        let over = |n: &Poly, s: plant::Complex64| n.eval(s) / dg.eval(s);
        for s in [plant::Complex64::new(0.3, 0.7), plant::Complex64::new(-0.2, 2.5)] {
            let (g0, g1) = (over(&poly(&[k]), s), over(&poly(&[1.0, 0.0, k]), s));
            let (gd0, gd1) = (over(&poly(&[1.0, 0.0, k]), s), over(&poly(&[k]), s));
            let (c0s, c1s) = (c0.eval(s), c1.eval(s));
            let u = -(c0s * gd0 + c1s * gd1) / (1.0 + c0s * g0 + c1s * g1);
            let y0 = g0 * u + gd0;
            let got = cl.disturbance.eval(s);
            assert!((got - y0).norm() <= 1e-12 * y0.norm(), "at {s}: {got} vs {y0}");
            let got_u = cl.disturbance_effort.eval(s);
            assert!((got_u - u).norm() <= 1e-12 * u.norm(), "u at {s}: {got_u} vs {u}");
        }
        // A disturbance numerator that is not of the same model is refused.
        let bad = PlantMember::new(
            dg,
            vec![poly(&[k]), poly(&[1.0, 0.0, k])],
            vec![poly(&[1.0, 0.0, k]), poly(&[1.0, 1.0])],
        )
        .unwrap();
        let e = ctl.closed_loop(&bad).unwrap_err().to_string();
        assert!(e.contains("do not share the plant's poles"), "{e}");
    }

    /// The box proof's polynomials: exactly `(D, N)` of `L` (checked as the
    /// same rational function as `loop_gain`), and the exact ones the same
    /// numbers (every input is a small binary fraction, so no rounding).
    #[test]
    fn loop_polynomials_float_and_exact_agree_for_two_channels() {
        let dg = poly(&[1.0, 0.5, 2.0, 0.0]);
        let (n0, n1) = (poly(&[3.0]), poly(&[1.0, 0.25]));
        let p =
            PlantMember::new(dg.clone(), vec![n0.clone(), n1.clone()], vec![n0.clone(), n1.clone()]).unwrap();
        let k = Controller::new(
            vec![tf(&[2.0, 1.0], &[0.5, 1.0]), tf(&[0.75], &[1.0, 4.0])],
            ReferencePath::Error,
        )
        .unwrap();
        let (d, n) = k.loop_polys(&p).unwrap();
        same(&TransferFunction::from_polys(n.clone(), d.clone()).unwrap(), &k.loop_gain(&p).unwrap(), 1e-15);
        let exact = ExactPlantMember {
            den: ExactPoly::from_poly(&dg),
            measured: vec![ExactPoly::from_poly(&n0), ExactPoly::from_poly(&n1)],
        };
        let (de, ne) = k.exact_loop_polys(&exact).unwrap();
        assert_eq!(de.to_f64_desc(), d.coeffs().to_vec());
        assert_eq!(ne.to_f64_desc(), n.coeffs().to_vec());
    }

    /// A PID (over s·F) and a PD (over F) behind one filter F share it:
    /// by hand, Dc = s·F, Π_link' = 1, Π_motor' = s, so
    /// χ = Dg·s·F + Nc_link·N0 + Nc_motor·N1·s (degree deg Dg + 3, not + 5),
    /// and the exact polynomials agree with the float ones.
    #[test]
    fn channels_behind_one_filter_share_its_poles() {
        let dg = poly(&[1.0, 0.5, 2.0, 0.0]);
        let (n0, n1) = (poly(&[3.0]), poly(&[1.0, 0.25]));
        let p =
            PlantMember::new(dg.clone(), vec![n0.clone(), n1.clone()], vec![n0.clone(), n1.clone()]).unwrap();
        let f = [1.0, 3.0, 4.0];
        let k = Controller::new(
            vec![tf(&[2.0, 1.0, 0.5], &[1.0, 3.0, 4.0, 0.0]), tf(&[0.75, 1.5], &f)],
            ReferencePath::Error,
        )
        .unwrap();
        let (d, n) = k.loop_polys(&p).unwrap();
        assert_eq!(d.coeffs(), dg.mul(&poly(&[1.0, 3.0, 4.0, 0.0])).coeffs());
        let want = poly(&[2.0, 1.0, 0.5]).mul(&n0).add(&poly(&[0.75, 1.5]).mul(&n1).mul(&poly(&[1.0, 0.0])));
        assert_eq!(n.coeffs(), want.coeffs());
        let exact = ExactPlantMember {
            den: ExactPoly::from_poly(&dg),
            measured: vec![ExactPoly::from_poly(&n0), ExactPoly::from_poly(&n1)],
        };
        let (de, ne) = k.exact_loop_polys(&exact).unwrap();
        assert_eq!(de.to_f64_desc(), d.coeffs().to_vec());
        assert_eq!(ne.to_f64_desc(), n.coeffs().to_vec());
        let cl = k.closed_loop(&p).unwrap();
        assert_eq!(cl.disturbance.den().degree(), dg.degree() + 3);
    }

    #[test]
    fn mismatched_channels_and_signals_are_refused_naming_both_counts() {
        let g = tf(&[1.0], &[1.0, 1.0]);
        let k = Controller::new(vec![g.clone(), g.clone()], ReferencePath::Error).unwrap();
        let e = k.loop_gain(&PlantMember::input_disturbance(&g)).unwrap_err().to_string();
        assert!(e.contains("2 feedback channel(s) for a plant with 1 measured signal(s)"), "{e}");
        let e = Controller::new(vec![], ReferencePath::Error).unwrap_err().to_string();
        assert!(e.contains("no feedback channel"), "{e}");
        let improper = tf(&[1.0, 0.0, 0.0], &[1.0, 1.0]);
        assert!(Controller::new(vec![improper], ReferencePath::Error).is_err());
    }
}
