//! The family: a loop whose characteristic polynomial is multilinear in a
//! box of parameters ([`MultilinearFamily`]), the flexible-joint arm's box
//! ([`ArmBox`], [`arm_family`]) and the interval plant
//! ([`interval_plant_family`]).

use super::{MAX_INTERVAL_PARAMETERS, MAX_RANGE_RATIO};
use plant::exact::ExactPoly;
use plant::FlexibleJoint;
use plant::Stability;
use plant::{PlantError, Poly, TransferFunction};
use serde::Serialize;

/// A loop whose characteristic polynomial `D(s; p) + N(s; p)` is multilinear
/// (affine in each parameter separately) over a box of parameters p.
pub struct MultilinearFamily<'a> {
    /// Names of the parameters, with their units (e.g. "k_nm_per_rad").
    pub names: Vec<String>,
    /// Parameter ranges `(lo, hi)`, `lo ≤ hi`, in the units of the names.
    pub ranges: Vec<(f64, f64)>,
    /// `(D, N)` = (denominator, numerator) of the loop `L = C·G` at a
    /// parameter point, no cancellation, in floating point (for the values
    /// computed at points: margins, the grid). Must be multilinear in the point.
    pub loop_at: LoopAt<'a>,
    /// The same `(D, N)` computed exactly from the inputs' binary values
    /// ([`plant::exact::ExactPoly`]): every decision of the proof is taken
    /// on these.
    pub exact_at: ExactLoopAt<'a>,
}

/// The loop of a [`MultilinearFamily`] at a parameter point: `(D, N)`.
pub type LoopAt<'a> = Box<dyn Fn(&[f64]) -> Result<(Poly, Poly), PlantError> + 'a>;

/// The exact loop of a [`MultilinearFamily`] at a parameter point: `(D, N)`.
pub type ExactLoopAt<'a> = Box<dyn Fn(&[f64]) -> Result<(ExactPoly, ExactPoly), PlantError> + 'a>;

/// `v` moved `n` ulps outward (down when `down`): the ends of a range
/// computed in floating point, widened so that the proved range contains
/// the exact one.
pub(super) fn widen(v: f64, n: usize, down: bool) -> f64 {
    (0..n).fold(v, |x, _| if down { x.next_down() } else { x.next_up() })
}

impl MultilinearFamily<'_> {
    pub(super) fn loop_tf(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let (d, n) = (self.loop_at)(p)?;
        TransferFunction::from_polys(n, d)
    }

    /// The closed-loop class at a point, decided exactly on `D + N`.
    pub(super) fn exact_class(&self, p: &[f64]) -> Result<Stability, PlantError> {
        let (d, n) = (self.exact_at)(p)?;
        Ok(plant::exact::stability(&d.add(&n))?.stability)
    }
}

/// The parameter box of the flexible-joint arm: stiffness, payload mass and
/// operating angle ranges around a base arm (whose other parameters, Table 1
/// by default, are held fixed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmBox {
    /// The arm whose inertias, length, g and dampings are used (its own k and
    /// mass are replaced by the ranges).
    pub base: FlexibleJoint,
    /// Joint stiffness range `(k1, k2)`, N·m/rad.
    pub k_nm_per_rad: (f64, f64),
    /// Payload (link) mass range `(M1, M2)`, kg.
    pub mass_kg: (f64, f64),
    /// Largest operating angle |q0|, rad (0 ≤ qmax < π/2): gravity stiffness is
    /// `M g l cos q0`.
    pub angle_max_rad: f64,
}

impl ArmBox {
    /// Range of the gravity stiffness `m = M g l cos q0` over the box,
    /// `(M1 g l cos qmax, M2 g l)`, N·m/rad.
    pub fn gravity_stiffness_range_nm_per_rad(&self) -> (f64, f64) {
        let gl = self.base.g_m_s2 * self.base.l_m;
        (self.mass_kg.0 * gl * self.angle_max_rad.cos(), self.mass_kg.1 * gl)
    }

    /// Check the ranges: finite, positive, ordered; the angle in [0, π/2).
    /// Errors name the field and the value.
    pub fn validate(&self) -> Result<(), PlantError> {
        self.base.validate()?;
        for (name, (a, b)) in [("k_nm_per_rad", self.k_nm_per_rad), ("mass_kg", self.mass_kg)] {
            plant::check_positive(&format!("{name}.from"), a)?;
            plant::check_positive(&format!("{name}.to"), b)?;
            if a > b {
                return Err(PlantError::OutOfRange {
                    field: format!("{name}.from"),
                    value: a,
                    requirement: format!("must be <= {name}.to = {b}"),
                });
            }
            if b > MAX_RANGE_RATIO * a {
                return Err(PlantError::OutOfRange {
                    field: format!("{name}.to"),
                    value: b,
                    requirement: format!(
                        "must be at most {MAX_RANGE_RATIO:e} times {name}.from = {a} (a box spanning more decades is beyond the loop's double-precision evaluation: split it)"
                    ),
                });
            }
        }
        plant::check_non_negative("angle_max_rad", self.angle_max_rad)?;
        if self.angle_max_rad >= std::f64::consts::FRAC_PI_2 {
            return Err(PlantError::OutOfRange {
                field: "angle_max_rad".into(),
                value: self.angle_max_rad,
                requirement: "must be < pi/2 (gravity stiffness must stay positive)".into(),
            });
        }
        Ok(())
    }

    /// The arm at stiffness k (N·m/rad) and gravity stiffness m (N·m/rad).
    pub fn arm_at(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> FlexibleJoint {
        let mut a = self.base.clone();
        a.k_nm_per_rad = k_nm_per_rad;
        a.mass_kg = m_nm_per_rad / (a.g_m_s2 * a.l_m);
        a
    }

    /// A physical point (k, M, q0) with gravity stiffness m: angle 0 when
    /// `m ≥ M1 g l`, else mass M1 at the angle that gives m.
    pub fn point(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> BoxPoint {
        let gl = self.base.g_m_s2 * self.base.l_m;
        let (mass_kg, angle_rad) = if m_nm_per_rad >= self.mass_kg.0 * gl {
            (m_nm_per_rad / gl, 0.0)
        } else {
            (self.mass_kg.0, (m_nm_per_rad / (self.mass_kg.0 * gl)).clamp(-1.0, 1.0).acos())
        };
        BoxPoint { k_nm_per_rad, mass_kg, angle_rad, gravity_stiffness_nm_per_rad: m_nm_per_rad }
    }
}

/// A point of the arm's box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxPoint {
    /// Joint stiffness, N·m/rad.
    pub k_nm_per_rad: f64,
    /// Payload mass, kg.
    pub mass_kg: f64,
    /// Operating angle, rad.
    pub angle_rad: f64,
    /// Gravity stiffness `M g l cos q0`, N·m/rad.
    pub gravity_stiffness_nm_per_rad: f64,
}

/// The (k, m) family of the arm under the controller `c`. The gravity
/// stiffness range `M g l cos q` is computed in floating point and, when it
/// is an interval, widened by 8 ulps at each end so that it contains the
/// exact range (a single value stays the f64 computed).
pub fn arm_family<'a>(c: &'a TransferFunction, bx: &'a ArmBox) -> MultilinearFamily<'a> {
    let (m1, m2) = bx.gravity_stiffness_range_nm_per_rad();
    let (m1, m2) = if m1 < m2 { (widen(m1, 8, true), widen(m2, 8, false)) } else { (m1, m2) };
    let (dc, nc) = (ExactPoly::from_poly(c.den()), ExactPoly::from_poly(c.num()));
    MultilinearFamily {
        names: vec!["k_nm_per_rad".into(), "gravity_stiffness_nm_per_rad".into()],
        ranges: vec![bx.k_nm_per_rad, (m1, m2)],
        loop_at: Box::new(move |p: &[f64]| {
            let g = bx.arm_at(p[0], p[1]).transfer_function()?;
            Ok((c.den().mul(g.den()), c.num().mul(g.num())))
        }),
        exact_at: Box::new(move |p: &[f64]| {
            Ok((dc.mul(&bx.base.exact_denominator(p[0], p[1])), nc.scale(p[0])))
        }),
    }
}

/// A plant with interval coefficients, `num[i] ∈ [lo, hi]`, `den[i] ∈ [lo, hi]`
/// (descending powers), under the controller `c`: each coefficient whose
/// range has `lo < hi` is one parameter (named `num[i]`/`den[i]`); D and N are
/// affine in each. The cost grows as 2^(number of parameters) per sub-box;
/// more than [`MAX_INTERVAL_PARAMETERS`] are refused.
pub fn interval_plant_family<'a>(
    c: &'a TransferFunction,
    num: &'a [(f64, f64)],
    den: &'a [(f64, f64)],
) -> Result<MultilinearFamily<'a>, PlantError> {
    let mut names = Vec::new();
    let mut ranges = Vec::new();
    for (label, list) in [("num", num), ("den", den)] {
        for (i, &(a, b)) in list.iter().enumerate() {
            plant::check_finite(&format!("{label}[{i}].from"), a)?;
            plant::check_finite(&format!("{label}[{i}].to"), b)?;
            if a > b {
                return Err(PlantError::OutOfRange {
                    field: format!("{label}[{i}].from"),
                    value: a,
                    requirement: format!("must be <= {label}[{i}].to = {b}"),
                });
            }
            if a < b {
                names.push(format!("{label}[{i}]"));
                ranges.push((a, b));
            }
        }
    }
    if ranges.len() > MAX_INTERVAL_PARAMETERS {
        return Err(PlantError::Invalid {
            field: "plant".into(),
            message: format!(
                "{} interval coefficients: at most {MAX_INTERVAL_PARAMETERS} can be certified over the box (only a grid check is possible)",
                ranges.len()
            ),
        });
    }
    Ok(MultilinearFamily {
        names,
        ranges,
        loop_at: Box::new(move |p: &[f64]| {
            let (nn, dd) = interval_plant_at(num, den, p);
            let g = TransferFunction::new(&nn, &dd)?;
            Ok((c.den().mul(g.den()), c.num().mul(g.num())))
        }),
        exact_at: Box::new(move |p: &[f64]| {
            let (nn, dd) = interval_plant_at(num, den, p);
            let nn = ExactPoly::from_f64_desc("plant num", &nn)?;
            let dd = ExactPoly::from_f64_desc("plant den", &dd)?;
            Ok((ExactPoly::from_poly(c.den()).mul(&dd), ExactPoly::from_poly(c.num()).mul(&nn)))
        }),
    })
}

/// The plant coefficients (num, den, descending) of an interval plant at the
/// parameter point `p`: each interval coefficient takes the next value of
/// `p` (numerator first), each fixed one its value.
fn interval_plant_at(num: &[(f64, f64)], den: &[(f64, f64)], p: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut it = p.iter();
    let mut fill = |list: &[(f64, f64)]| -> Vec<f64> {
        list.iter().map(|&(a, b)| if a < b { *it.next().unwrap_or(&a) } else { a }).collect()
    };
    let nn = fill(num);
    (nn, fill(den))
}
