//! Closed-loop stability of the negative unity-feedback loop around `L = N/D`,
//! from the roots of the characteristic polynomial `D + N` (the conventions of the crate docs).
//!
//! No common factor of N and D is cancelled first: a compensator zero that
//! cancels an undamped plant pole leaves that mode in `D + N`, and the loop is
//! reported marginal, as it physically is.
//!
//! The class is decided exactly for the given coefficients ([`crate::exact`]:
//! binary floats are exact rationals; `D + N` is formed without rounding and
//! its roots counted by half-plane in big-integer arithmetic, after a
//! validated interval Routh array that settles most loops at once).
//! "Marginal" means a root exactly on the jω axis (the paper's undamped
//! plant: an even polynomial), nothing else. The computed roots are only
//! values: the axis roots are replaced by their exact frequencies, with
//! multiplicity, and a loop stable or unstable by a hair says so
//! ([`ClosedLoop::near_axis`], [`ClosedLoop::verdict`]).

use crate::exact::{self, AxisRoot, ExactPoly, ExactStability};
use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::model::tf::TransferFunction;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Relative tolerance for "near the imaginary axis" among *computed* roots
/// (values, not verdicts): a root p is near the axis when
/// `|Re p| ≤ AXIS_REL_TOL · max(|p|, floor)`, with the floor of
/// [`axis_floor_rad_s`]. Used where computed roots are sorted into modes
/// (time responses) and to say that an exact verdict is "by a hair"; every
/// stability verdict is exact ([`closed_loop`], [`closed_loop_stability`]).
pub const AXIS_REL_TOL: f64 = 1e-8;

/// A computed root this close to the axis, relative to its magnitude, makes
/// an exact verdict "by a hair" ([`ClosedLoop::verdict`]).
pub const HAIR_REL: f64 = 1e-6;

/// Stability class of a set of poles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stability {
    /// Every pole strictly in the open left half-plane (beyond the axis tolerance).
    Stable,
    /// No pole in the right half-plane but at least one on the imaginary axis.
    Marginal,
    /// At least one pole in the open right half-plane.
    Unstable,
}

impl std::fmt::Display for Stability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stability::Stable => "stable",
            Stability::Marginal => "marginal",
            Stability::Unstable => "unstable",
        })
    }
}

/// Where each pole of a set lies relative to the imaginary axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PoleCount {
    /// Poles with Re p < 0 (beyond tolerance).
    pub lhp: usize,
    /// Poles on the imaginary axis (within tolerance), origin included.
    pub axis: usize,
    /// Poles with Re p > 0 (beyond tolerance).
    pub rhp: usize,
}

/// The floor (rad/s) of the axis test for the pole set `poles`: 1e-6 times
/// its slowest non-zero pole (1e-6 when there is none). The axis test is thus
/// relative to each pole's own magnitude: "near s = 0" is judged on the
/// loop's own scale, never against an absolute or averaged frequency (a lag
/// with its only pole at −1e-12 rad/s is stable, not an integrator; an
/// undamped mode at 14 rad/s beside a parasitic one at 5e25 rad/s is a mode,
/// not s = 0). Roots are found group by group at their own scale
/// (the crate's companion-matrix root finder), so a non-zero computed root is not rounding noise of
/// a zero one; exact zeros (a zero constant term) are exact. Stability, the
/// step metrics and the margins' open-loop axis poles all use this floor.
pub fn axis_floor_rad_s(poles: &[Complex64]) -> f64 {
    let slowest = poles.iter().map(|p| p.norm()).filter(|&m| m > 0.0).fold(f64::INFINITY, f64::min);
    if slowest.is_finite() {
        1e-6 * slowest
    } else {
        1e-6
    }
}

/// Count poles by half-plane with the tolerance of [`AXIS_REL_TOL`].
pub fn count_poles(poles: &[Complex64]) -> PoleCount {
    let floor = axis_floor_rad_s(poles);
    let mut c = PoleCount { lhp: 0, axis: 0, rhp: 0 };
    for p in poles {
        if is_on_axis(*p, floor) {
            c.axis += 1;
        } else if p.re < 0.0 {
            c.lhp += 1;
        } else {
            c.rhp += 1;
        }
    }
    c
}

/// True when `p` is on the imaginary axis within [`AXIS_REL_TOL`] (floor in rad/s).
pub fn is_on_axis(p: Complex64, floor_rad_s: f64) -> bool {
    p.re.abs() <= AXIS_REL_TOL * p.norm().max(floor_rad_s)
}

/// Geometric mean of the non-zero root magnitudes (1 if there are none), rad/s.
pub fn characteristic_frequency(roots: &[Complex64]) -> f64 {
    let (s, n) =
        roots.iter().filter(|p| p.norm() > 0.0).fold((0.0, 0usize), |(s, n), p| (s + p.norm().ln(), n + 1));
    if n == 0 {
        1.0
    } else {
        (s / n as f64).exp()
    }
}

/// Classify a set of *computed* poles with the tolerance [`AXIS_REL_TOL`]
/// (a value, not a verdict: the verdicts of this crate are exact, see
/// [`closed_loop_stability`] and [`crate::exact::stability`]).
pub fn classify(poles: &[Complex64]) -> Stability {
    let c = count_poles(poles);
    if c.rhp > 0 {
        Stability::Unstable
    } else if c.axis > 0 {
        Stability::Marginal
    } else {
        Stability::Stable
    }
}

/// Closed-loop facts of the unity-feedback loop around L.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoop {
    /// Roots of `D + N` (rad/s), no cancellation; the roots on the jω axis
    /// are the exact ones (`±jω` of [`ClosedLoop::axis_pairs`], 0 for the
    /// origin), the others computed values.
    #[serde(serialize_with = "crate::analysis::stability::serialize_complex_list")]
    pub poles: Vec<Complex64>,
    /// Stability class of `D + N`, decided exactly.
    pub stability: Stability,
    /// Closed-loop poles by half-plane (exact counts, with multiplicity).
    pub pole_count: PoleCount,
    /// The non-zero closed-loop poles exactly on the axis, `±jω` with multiplicity.
    pub axis_pairs: Vec<AxisRoot>,
    /// The computed pole off the axis closest to it relative to its
    /// magnitude, `(pole, |Re p|/|p|)`, when that ratio is below [`HAIR_REL`]:
    /// the verdict then holds by a hair.
    #[serde(skip)]
    pub near_axis: Option<(Complex64, f64)>,
    /// Number of open-loop poles (roots of D) in the open right half-plane
    /// ([`open_loop_pole_count`]).
    pub open_loop_rhp_poles: usize,
    /// Number of open-loop poles on the imaginary axis, origin included
    /// ([`open_loop_pole_count`]).
    pub open_loop_axis_poles: usize,
}

impl ClosedLoop {
    /// The exact verdict, with "by a hair" beside it when a computed pole
    /// off the axis is within [`HAIR_REL`] of it, e.g.
    /// "unstable (max Re p = 2.5e-9, within 2.5e-9·|p| of the jω axis)".
    pub fn verdict(&self) -> String {
        let Some((p, r)) = self.near_axis else { return self.stability.to_string() };
        let how = if r == 0.0 {
            " is on the jω axis to double precision".to_string()
        } else {
            format!(", Re p within {r:.2e}·|p| of the jω axis")
        };
        format!(
            "{} (by a hair: a pole at {} {} j{}{how})",
            self.stability,
            crate::model::fmt::fmt_g(p.re),
            if p.im < 0.0 { "-" } else { "+" },
            crate::model::fmt::fmt_g(p.im.abs()),
        )
    }
}

/// The exact half-plane counts of `D + N` (formed without rounding).
pub fn closed_loop_exact(l: &TransferFunction) -> Result<ExactStability, PlantError> {
    characteristic_polynomial(l)?;
    let chi = ExactPoly::from_poly(l.den()).add(&ExactPoly::from_poly(l.num()));
    exact::stability(&chi)
}

/// Replace the computed roots nearest the exact axis roots by them: the
/// origin roots by 0, each pair `±jω` of multiplicity μ by μ copies of each.
pub fn snap_axis_roots(roots: &mut [Complex64], ex: &ExactStability) {
    let mut taken = vec![false; roots.len()];
    let place = |target: Complex64, roots: &mut [Complex64], taken: &mut [bool]| {
        if let Some((i, _)) = roots
            .iter()
            .enumerate()
            .filter(|(i, _)| !taken[*i])
            .min_by(|a, b| (a.1 - target).norm().total_cmp(&(b.1 - target).norm()))
        {
            roots[i] = target;
            taken[i] = true;
        }
    };
    for _ in 0..ex.origin_roots {
        place(Complex64::new(0.0, 0.0), roots, &mut taken);
    }
    for a in &ex.axis_pairs {
        for _ in 0..a.multiplicity {
            place(Complex64::new(0.0, a.freq_rad_s), roots, &mut taken);
            place(Complex64::new(0.0, -a.freq_rad_s), roots, &mut taken);
        }
    }
}

/// The computed root off the axis closest to it, relative to its magnitude,
/// when within [`HAIR_REL`].
fn near_axis(roots: &[Complex64], ex: &ExactStability) -> Option<(Complex64, f64)> {
    let on: Vec<bool> = roots
        .iter()
        .map(|p| {
            (p.re == 0.0 && p.im == 0.0 && ex.origin_roots > 0)
                || (p.re == 0.0 && ex.axis_pairs.iter().any(|a| a.freq_rad_s == p.im.abs()))
        })
        .collect();
    roots
        .iter()
        .zip(&on)
        .filter(|(p, o)| !**o && p.norm() > 0.0)
        .map(|(p, _)| (*p, p.re.abs() / p.norm()))
        .filter(|(_, r)| *r < HAIR_REL)
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The open-loop poles (roots of D) by half-plane: the exact axis roots of
/// D with their multiplicity, and the other computed poles classified with
/// the tolerance [`AXIS_REL_TOL`]. A value, not a verdict: a loop's
/// denominator is usually a rounded product `Dc·Dg`, whose undamped plant
/// modes sit within rounding of the axis on either side; they are counted
/// on the axis, as the factors have them.
pub fn open_loop_pole_count(l: &TransferFunction) -> Result<PoleCount, PlantError> {
    if l.den().degree() == 0 {
        return Ok(PoleCount { lhp: 0, axis: 0, rhp: 0 });
    }
    let mut poles = l.poles()?;
    snap_axis_roots(&mut poles, &exact::stability(&ExactPoly::from_poly(l.den()))?);
    Ok(count_poles(&poles))
}

/// Closed-loop poles and stability of `L/(1+L)` from the roots of `D + N`,
/// the class and the counts decided exactly.
pub fn closed_loop(l: &TransferFunction) -> Result<ClosedLoop, PlantError> {
    let ex = closed_loop_exact(l)?;
    let mut poles = closed_loop_poles(l)?;
    snap_axis_roots(&mut poles, &ex);
    let ol = open_loop_pole_count(l)?;
    Ok(ClosedLoop {
        stability: ex.stability,
        pole_count: PoleCount { lhp: ex.lhp_roots, axis: ex.axis_roots, rhp: ex.rhp_roots },
        near_axis: near_axis(&poles, &ex),
        axis_pairs: ex.axis_pairs,
        poles,
        open_loop_rhp_poles: ol.rhp,
        open_loop_axis_poles: ol.axis,
    })
}

/// The stability class of the closed loop, decided exactly for the loop's
/// coefficients ([`closed_loop_exact`]) without computing any root.
pub fn closed_loop_stability(l: &TransferFunction) -> Result<Stability, PlantError> {
    Ok(closed_loop_exact(l)?.stability)
}

/// True when the closed loop is stable (decided exactly) *and* no computed
/// pole lies within [`AXIS_REL_TOL`] of the axis: the test a search uses to
/// keep away from loops that are stable only by a hair (it is not a
/// verdict; the verdict is [`closed_loop_stability`]).
pub fn closed_loop_clearly_stable(l: &TransferFunction) -> Result<bool, PlantError> {
    if closed_loop_stability(l)? != Stability::Stable {
        return Ok(false);
    }
    Ok(classify(&closed_loop_poles(l)?) == Stability::Stable)
}

/// The roots of `D + N` (rad/s), after checking that the loop is well posed.
pub fn closed_loop_poles(l: &TransferFunction) -> Result<Vec<Complex64>, PlantError> {
    characteristic_polynomial(l)?.roots()
}

/// The characteristic polynomial `D + N` of the loop, after checking that
/// the loop is well posed (`D + N` not constant, `L(∞) ≠ −1`).
pub fn characteristic_polynomial(l: &TransferFunction) -> Result<Poly, PlantError> {
    let char_poly = l.den().add(l.num());
    if char_poly.is_zero() || char_poly.degree() == 0 {
        return Err(PlantError::Invalid {
            field: "loop".into(),
            message: if l.den().degree() >= 1 {
                "D + N is a constant: 1 + L(s) has no poles and the closed loop L/(1 + L) is improper (for an all-pass such as (1 − s)/(1 + s), |L(jω)| = 1 at every frequency and L(∞) = −1)".into()
            } else {
                "1 + L(s) has no poles (D + N is constant): the closed loop is degenerate".into()
            },
        });
    }
    if char_poly.degree() < l.den().degree() {
        return Err(PlantError::Invalid {
            field: "loop".into(),
            message: "L(∞) = −1: the feedback loop is not well posed".into(),
        });
    }
    Ok(char_poly)
}

/// Serialize complex numbers as `[re, im]` pairs (the JSON convention of flexloop).
pub fn serialize_complex_list<S: serde::Serializer>(v: &[Complex64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for z in v {
        seq.serialize_element(&[z.re, z.im])?;
    }
    seq.end()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_plant_under_unity_feedback_is_marginal() {
        // G = 258333.33/(s⁴ + 8809.8 s² + 205274): D + N has only even powers → roots on the axis.
        let g = TransferFunction::new(
            &[31.0],
            &[0.03 * 0.004, 0.0, 0.93 + 0.6 * 9.81 * 0.135 * 0.004 + 0.124, 0.0, 0.6 * 9.81 * 0.135 * 31.0],
        )
        .unwrap();
        let cl = closed_loop(&g).unwrap();
        assert_eq!(cl.stability, Stability::Marginal);
        assert_eq!(cl.pole_count.axis, 4);
        assert_eq!(cl.open_loop_axis_poles, 4);
    }

    #[test]
    fn cancellation_of_an_axis_pole_stays_marginal() {
        // L = (s²+1)/((s²+1)(s+1)): the (s²+1) factor survives in D + N.
        let l = TransferFunction::new(&[1.0, 0.0, 1.0], &[1.0, 1.0, 1.0, 1.0]).unwrap();
        assert_eq!(closed_loop(&l).unwrap().stability, Stability::Marginal);
    }

    #[test]
    fn classic_cases() {
        // 1/(s(s+1)) closed loop s² + s + 1: stable, one open-loop axis pole.
        let l = TransferFunction::new(&[1.0], &[1.0, 1.0, 0.0]).unwrap();
        let cl = closed_loop(&l).unwrap();
        assert_eq!(cl.stability, Stability::Stable);
        assert_eq!(cl.open_loop_axis_poles, 1);
        // 10/(s+1)^3 → s³+3s²+3s+11: Routh 3·3 < 11 → unstable.
        let l = TransferFunction::new(&[10.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
        assert_eq!(closed_loop(&l).unwrap().stability, Stability::Unstable);
        // 8/(s+1)^3 → s³+3s²+3s+9 = (s+3)(s²+3): marginal at ±j√3.
        let l = TransferFunction::new(&[8.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
        assert_eq!(closed_loop(&l).unwrap().stability, Stability::Marginal);
        // (s+2)/(s−1): open-loop unstable, closed loop 2s+1 stable.
        let l = TransferFunction::new(&[1.0, 2.0], &[1.0, -1.0]).unwrap();
        let cl = closed_loop(&l).unwrap();
        assert_eq!(cl.stability, Stability::Stable);
        assert_eq!(cl.open_loop_rhp_poles, 1);
    }
}
