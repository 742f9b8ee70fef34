//! The plant as a family: its transfer functions — from the control input u
//! and from the disturbance d to each measured signal — as functions of
//! named parameters, with what the box proof needs to know about how the
//! parameters enter.
//!
//! A member ([`PlantMember`]) is written over one common denominator, the
//! characteristic polynomial of the plant:
//! `yᵢ = (Nᵢ(s)·u + Ndᵢ(s)·d)/Dg(s)`. Every transfer matrix of a physical
//! (state-space) model has this form, and it is what keeps the closed loop
//! of several sensors multilinear when each coefficient is: the
//! characteristic polynomial of `u = C_r·r − Σᵢ Cᵢ·yᵢ` is
//! `Dg·Πⱼ Dcⱼ + Σᵢ Ncᵢ·Nᵢ·Πⱼ≠ᵢ Dcⱼ` ([`crate::controller`]).
//!
//! How the parameters enter ([`ParameterEntry`]): a *multilinear* family
//! (every coefficient of Dg, Nᵢ and Ndᵢ affine in each parameter separately)
//! is proved over its whole box by the mapping theorem
//! ([`crate::box_certify`]); a *general* one is checked on grids and at the
//! scenarios only; a *fixed* plant has no parameter. The flexible-joint arm
//! (eq. 6) is multilinear in the stiffness k and the gravity stiffness
//! m = M·g·l·cos q0 ([`PlantFamily::arm`]); a plant with interval
//! coefficients is multilinear in them ([`PlantFamily::interval`]); a plant
//! whose coefficients are expressions in named parameters
//! ([`crate::expr::CoeffExpr`]) is multilinear when each expression is
//! ([`PlantFamily::parametric`]).

use plant::exact::ExactPoly;
use plant::FlexibleJoint;
use plant::{PlantError, Poly, TransferFunction};
use serde::Serialize;
use std::sync::Arc;

mod parametric;

/// Largest ratio `to/from` of a range of [`ArmBox`].
pub const MAX_RANGE_RATIO: f64 = 1e12;

/// The plant's transfer functions at one parameter point, over one common
/// denominator (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantMember {
    den: Poly,
    measured: Vec<Poly>,
    disturbance: Vec<Poly>,
}

impl PlantMember {
    /// A member with the common denominator `den`, the numerators from u
    /// (`measured`, signal 0 the controlled output) and from d
    /// (`disturbance`, in the same order). At least one signal, one
    /// disturbance numerator per signal, no numerator of higher degree than
    /// `den`, `den` not zero.
    pub fn new(den: Poly, measured: Vec<Poly>, disturbance: Vec<Poly>) -> Result<PlantMember, PlantError> {
        if den.is_zero() {
            return Err(PlantError::AllZero { field: "plant.den".into() });
        }
        if measured.is_empty() || measured.len() != disturbance.len() {
            return Err(PlantError::Invalid {
                field: "plant".into(),
                message: format!(
                    "{} measured signal(s) with {} disturbance path(s): one of each per measured signal, at least one",
                    measured.len(),
                    disturbance.len()
                ),
            });
        }
        for (what, list) in [("measured", &measured), ("disturbance", &disturbance)] {
            for (i, n) in list.iter().enumerate() {
                if !n.is_zero() && n.degree() > den.degree() {
                    return Err(PlantError::Invalid {
                        field: format!("plant.{what}[{i}]"),
                        message: format!(
                            "improper: numerator degree {} above the denominator's {}",
                            n.degree(),
                            den.degree()
                        ),
                    });
                }
            }
        }
        Ok(PlantMember { den, measured, disturbance })
    }

    /// One measured signal `g`, the disturbance entering at the plant input
    /// (`Gd = G`: for the arm a load torque added to the motor torque).
    pub fn input_disturbance(g: &TransferFunction) -> PlantMember {
        PlantMember {
            den: g.den().clone(),
            measured: vec![g.num().clone()],
            disturbance: vec![g.num().clone()],
        }
    }

    /// The flexible-joint arm `fj` (eq. 6 with its dampings, linearized at
    /// angle 0; an operating angle is a reduced mass) with its measured
    /// angles ([`FlexibleJoint::sensors`]): the link angle `qa = k/D·τ`,
    /// then, with the motor encoder, the motor angle
    /// `qm = (Ja s² + bl s + M g l + k)/D·τ`; the load torque enters at the
    /// input of both (`Ndᵢ = Nᵢ`).
    pub fn arm(fj: &FlexibleJoint) -> Result<PlantMember, PlantError> {
        let link = fj.transfer_function()?;
        let mut measured = vec![link.num().clone()];
        for s in &fj.sensors[1..] {
            match s {
                plant::ArmSensor::Motor => {
                    let motor = fj.motor_transfer_function()?;
                    if link.den() != motor.den() {
                        return Err(PlantError::Invalid {
                            field: "plant".into(),
                            message: "the link and motor paths came out over different denominators".into(),
                        });
                    }
                    measured.push(motor.num().clone());
                }
                plant::ArmSensor::Link => {
                    return Err(PlantError::Invalid {
                        field: "plant.sensors".into(),
                        message: "the link angle is measured once, first".into(),
                    })
                }
            }
        }
        PlantMember::new(link.den().clone(), measured.clone(), measured)
    }

    /// The common denominator Dg.
    pub fn den(&self) -> &Poly {
        &self.den
    }

    /// The numerators from u, one per measured signal.
    pub fn measured(&self) -> &[Poly] {
        &self.measured
    }

    /// The numerators from d, one per measured signal.
    pub fn disturbance(&self) -> &[Poly] {
        &self.disturbance
    }

    /// Number of measured signals.
    pub fn signals(&self) -> usize {
        self.measured.len()
    }

    /// The member measuring its controlled output only (signal 0 with its
    /// disturbance path): the plant under unity feedback of that output.
    pub fn controlled_only(&self) -> PlantMember {
        PlantMember {
            den: self.den.clone(),
            measured: vec![self.measured[0].clone()],
            disturbance: vec![self.disturbance[0].clone()],
        }
    }

    /// The transfer function from u to measured signal `i`.
    pub fn transfer_function(&self, i: usize) -> Result<TransferFunction, PlantError> {
        TransferFunction::from_polys(self.measured[i].clone(), self.den.clone())
    }

    /// The transfer function from u to the controlled output (signal 0).
    pub fn controlled(&self) -> Result<TransferFunction, PlantError> {
        self.transfer_function(0)
    }
}

/// A member computed exactly ([`ExactPoly`]), for the box proof.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactPlantMember {
    /// The common denominator.
    pub den: ExactPoly,
    /// The numerators from u, one per measured signal.
    pub measured: Vec<ExactPoly>,
}

/// A signal of the plant: what it is and its unit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Signal {
    /// Name, e.g. "link angle qa".
    pub name: String,
    /// Unit, e.g. "rad" ("" when the plant declares none).
    pub unit: String,
}

impl Signal {
    /// A signal named `name` in `unit`.
    pub fn new(name: &str, unit: &str) -> Signal {
        Signal { name: name.into(), unit: unit.into() }
    }
}

/// One parameter of a family.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyParameter {
    /// Name with its unit suffix, e.g. "k_nm_per_rad".
    pub name: String,
    /// Its range `(lo, hi)`, `lo ≤ hi`.
    pub range: (f64, f64),
}

/// How the parameters enter the plant's coefficients (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterEntry {
    /// No parameter: one plant.
    Fixed,
    /// Every coefficient affine in each parameter separately: proved over
    /// the box.
    Multilinear,
    /// Anything else: checked on grids and scenarios, not proved.
    General,
}

/// The members of a family at a parameter point, in floating point.
pub type MemberAt = Arc<dyn Fn(&[f64]) -> Result<PlantMember, PlantError> + Send + Sync>;

/// The members of a family at a parameter point, exactly.
pub type ExactMemberAt = Arc<dyn Fn(&[f64]) -> Result<ExactPlantMember, PlantError> + Send + Sync>;

/// A plant family (module doc).
#[derive(Clone)]
pub struct PlantFamily {
    /// The control input.
    pub input: Signal,
    /// The measured signals, the controlled output first.
    pub outputs: Vec<Signal>,
    /// The parameters, in the order the member functions take them.
    pub parameters: Vec<FamilyParameter>,
    /// How they enter the coefficients.
    pub entry: ParameterEntry,
    /// For a [`ParameterEntry::General`] family, why: the first coefficient
    /// of degree above 1 in a parameter, e.g. `plant.den[1] = "k^2" is of
    /// degree 2 in k`.
    pub general_reason: Option<String>,
    member_at: MemberAt,
    exact_at: ExactMemberAt,
}

impl std::fmt::Debug for PlantFamily {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlantFamily")
            .field("input", &self.input)
            .field("outputs", &self.outputs)
            .field("parameters", &self.parameters)
            .field("entry", &self.entry)
            .finish_non_exhaustive()
    }
}

impl PlantFamily {
    /// A family from its parts: `member_at` and `exact_at` give the member
    /// at a point of `parameters` (in their order).
    pub fn new(
        input: Signal,
        outputs: Vec<Signal>,
        parameters: Vec<FamilyParameter>,
        entry: ParameterEntry,
        member_at: MemberAt,
        exact_at: ExactMemberAt,
    ) -> PlantFamily {
        PlantFamily { input, outputs, parameters, entry, general_reason: None, member_at, exact_at }
    }

    /// One plant `g`: no parameter, one measured signal, the disturbance at
    /// its input.
    pub fn fixed(g: &TransferFunction, input: Signal, output: Signal) -> PlantFamily {
        let member = PlantMember::input_disturbance(g);
        let exact = ExactPlantMember {
            den: ExactPoly::from_poly(g.den()),
            measured: vec![ExactPoly::from_poly(g.num())],
        };
        PlantFamily {
            input,
            outputs: vec![output],
            parameters: Vec::new(),
            entry: ParameterEntry::Fixed,
            general_reason: None,
            member_at: Arc::new(move |_| Ok(member.clone())),
            exact_at: Arc::new(move |_| Ok(exact.clone())),
        }
    }

    /// The flexible-joint arm over the (k, m) box of `bx`, measuring the
    /// base arm's sensors: the link angle alone, or with the motor encoder
    /// ([`PlantFamily::arm_link_and_motor`]).
    pub fn arm(bx: &ArmBox) -> PlantFamily {
        if bx.base.sensors.contains(&plant::ArmSensor::Motor) {
            PlantFamily::arm_link_and_motor(bx)
        } else {
            PlantFamily::arm_link_only(bx)
        }
    }

    /// The flexible-joint arm over the (k, m) box of `bx`: link angle
    /// measured, motor torque in, a load torque as the disturbance. The
    /// gravity stiffness range `M g l cos q` is computed in floating point
    /// and, when it is an interval, widened by 8 ulps at each end so that it
    /// contains the exact range (a single value stays the f64 computed).
    fn arm_link_only(bx: &ArmBox) -> PlantFamily {
        let (m1, m2) = bx.gravity_stiffness_range_nm_per_rad();
        let (m1, m2) = if m1 < m2 { (widen(m1, 8, true), widen(m2, 8, false)) } else { (m1, m2) };
        let (fb, eb) = (bx.clone(), bx.clone());
        PlantFamily {
            input: Signal::new("motor torque τ", "N·m"),
            outputs: vec![Signal::new("link angle qa", "rad")],
            parameters: vec![
                FamilyParameter { name: "k_nm_per_rad".into(), range: bx.k_nm_per_rad },
                FamilyParameter { name: "gravity_stiffness_nm_per_rad".into(), range: (m1, m2) },
            ],
            entry: ParameterEntry::Multilinear,
            general_reason: None,
            member_at: Arc::new(move |p: &[f64]| {
                Ok(PlantMember::input_disturbance(&fb.arm_at(p[0], p[1]).transfer_function()?))
            }),
            exact_at: Arc::new(move |p: &[f64]| {
                Ok(ExactPlantMember {
                    den: eb.base.exact_denominator(p[0], p[1]),
                    measured: vec![ExactPoly::constant(p[0])],
                })
            }),
        }
    }

    /// The arm over the box of `bx` with both angles measured, the motor
    /// encoder beside the link sensor: signal 0 the link angle qa = k/D·τ,
    /// signal 1 the motor angle qm = (Ja s² + bl s + m + k)/D·τ
    /// ([`FlexibleJoint::motor_transfer_function`]), the load torque at the
    /// input of both. Both numerators are affine in k and m, so the closed
    /// loop of a controller on both angles,
    /// `Dc_link·Dc_motor·D + Nc_link·Dc_motor·k + Nc_motor·Dc_link·(Ja s² + bl s + m + k)`,
    /// stays multilinear and the box proof applies.
    pub fn arm_link_and_motor(bx: &ArmBox) -> PlantFamily {
        let mut fam = PlantFamily::arm_link_only(bx);
        let (fb, eb) = (bx.clone(), bx.clone());
        fam.outputs.push(Signal::new("motor angle qm", "rad"));
        fam.member_at = Arc::new(move |p: &[f64]| {
            let mut a = fb.arm_at(p[0], p[1]);
            a.sensors = vec![plant::ArmSensor::Link, plant::ArmSensor::Motor];
            PlantMember::arm(&a)
        });
        fam.exact_at = Arc::new(move |p: &[f64]| {
            let b = &eb.base;
            let c = ExactPoly::constant;
            let (k, m) = (c(p[0]), c(p[1]));
            let motor =
                c(b.ja_kg_m2).shift_up(2).add(&c(b.link_damping_nms_per_rad).shift_up(1)).add(&m.add(&k));
            Ok(ExactPlantMember { den: b.exact_denominator(p[0], p[1]), measured: vec![k, motor] })
        });
        fam
    }

    /// A plant with interval coefficients, `num[i] ∈ [lo, hi]`,
    /// `den[i] ∈ [lo, hi]` (descending powers): each coefficient whose
    /// range has `lo < hi` is one parameter (named `num[i]`/`den[i]`, the
    /// numerator's first), multilinear (affine) in each. The ranges must be
    /// finite with `lo ≤ hi`.
    pub fn interval(num: &[(f64, f64)], den: &[(f64, f64)]) -> Result<PlantFamily, PlantError> {
        let mut parameters = Vec::new();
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
                    parameters.push(FamilyParameter { name: format!("{label}[{i}]"), range: (a, b) });
                }
            }
        }
        let (fnum, fden) = (num.to_vec(), den.to_vec());
        let (enum_, eden) = (num.to_vec(), den.to_vec());
        Ok(PlantFamily {
            input: Signal::new("plant input u", ""),
            outputs: vec![Signal::new("plant output y", "")],
            parameters,
            entry: ParameterEntry::Multilinear,
            general_reason: None,
            member_at: Arc::new(move |p: &[f64]| {
                let (nn, dd) = interval_plant_at(&fnum, &fden, p);
                Ok(PlantMember::input_disturbance(&TransferFunction::new(&nn, &dd)?))
            }),
            exact_at: Arc::new(move |p: &[f64]| {
                let (nn, dd) = interval_plant_at(&enum_, &eden, p);
                Ok(ExactPlantMember {
                    den: ExactPoly::from_f64_desc("plant den", &dd)?,
                    measured: vec![ExactPoly::from_f64_desc("plant num", &nn)?],
                })
            }),
        })
    }

    /// The member at the parameter point `p` (one value per parameter).
    pub fn member(&self, p: &[f64]) -> Result<PlantMember, PlantError> {
        self.check_point(p)?;
        (self.member_at)(p)
    }

    /// The member at `p`, computed exactly.
    pub fn exact_member(&self, p: &[f64]) -> Result<ExactPlantMember, PlantError> {
        self.check_point(p)?;
        (self.exact_at)(p)
    }

    /// The parameter ranges, in order.
    pub fn ranges(&self) -> Vec<(f64, f64)> {
        self.parameters.iter().map(|p| p.range).collect()
    }

    fn check_point(&self, p: &[f64]) -> Result<(), PlantError> {
        if p.len() != self.parameters.len() {
            let names: Vec<&str> = self.parameters.iter().map(|q| q.name.as_str()).collect();
            return Err(PlantError::Invalid {
                field: "plant family".into(),
                message: format!(
                    "{} value(s) for {} parameter(s) ({})",
                    p.len(),
                    self.parameters.len(),
                    names.join(", ")
                ),
            });
        }
        Ok(())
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
    /// Largest operating angle |q0|, rad (0 ≤ qmax ≤ π/2): gravity stiffness is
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

    /// Check the ranges: finite, positive, ordered; the angle in [0, π/2].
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
        if self.angle_max_rad > std::f64::consts::FRAC_PI_2 {
            return Err(PlantError::OutOfRange {
                field: "angle_max_rad".into(),
                value: self.angle_max_rad,
                requirement: "must be <= pi/2 (gravity stiffness must stay non-negative)".into(),
            });
        }
        Ok(())
    }

    /// The arm at stiffness k (N·m/rad) and gravity stiffness m (N·m/rad).
    /// Without gravity (g = 0: a horizontal arm, m = 0 throughout) the mass
    /// does not enter the model and the base arm's is kept.
    pub fn arm_at(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> FlexibleJoint {
        let mut a = self.base.clone();
        a.k_nm_per_rad = k_nm_per_rad;
        let gl = a.g_m_s2 * a.l_m;
        if gl > 0.0 {
            a.mass_kg = m_nm_per_rad / gl;
        }
        a
    }

    /// A physical point (k, M, q0) with gravity stiffness m: angle 0 when
    /// `m ≥ M1 g l`, else mass M1 at the angle that gives m (without gravity,
    /// M1 at angle 0).
    pub fn point(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> BoxPoint {
        let gl = self.base.g_m_s2 * self.base.l_m;
        let (mass_kg, angle_rad) = if gl == 0.0 {
            // No gravity: every mass and angle give the same model.
            (self.mass_kg.0, 0.0)
        } else if m_nm_per_rad >= self.mass_kg.0 * gl {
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

/// `v` moved `n` ulps outward (down when `down`): the ends of a range
/// computed in floating point, widened so that the proved range contains
/// the exact one.
pub(crate) fn widen(v: f64, n: usize, down: bool) -> f64 {
    (0..n).fold(v, |x, _| if down { x.next_down() } else { x.next_up() })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arm_family_at_a_point_is_eq_6_there_and_its_exact_member_agrees() {
        let bx = ArmBox {
            base: plant::FlexibleJoint::default(),
            k_nm_per_rad: (10.0, 55.0),
            mass_kg: (0.3, 1.2),
            angle_max_rad: 0.0,
        };
        let fam = PlantFamily::arm(&bx);
        assert_eq!(fam.entry, ParameterEntry::Multilinear);
        assert_eq!(fam.parameters.len(), 2);
        let (k, m) = (31.0, 0.6 * 9.81 * 0.135);
        let member = fam.member(&[k, m]).unwrap();
        let g = bx.arm_at(k, m).transfer_function().unwrap();
        assert_eq!(member.controlled().unwrap(), g);
        assert_eq!(member.disturbance(), member.measured());
        let exact = fam.exact_member(&[k, m]).unwrap();
        assert_eq!(exact.den, bx.base.exact_denominator(k, m));
        assert_eq!(exact.measured, vec![ExactPoly::constant(k)]);
        // The widened gravity range contains the computed one.
        let (m1, m2) = bx.gravity_stiffness_range_nm_per_rad();
        let r = fam.parameters[1].range;
        assert!(r.0 < m1 && r.1 > m2);
        let e = fam.member(&[31.0]).unwrap_err().to_string();
        assert!(
            e.contains("1 value(s) for 2 parameter(s) (k_nm_per_rad, gravity_stiffness_nm_per_rad)"),
            "{e}"
        );
    }

    /// Both angles measured: the motor path is qm/τ of the plant crate, the
    /// exact member's motor numerator is Ja s² + bl s + m + k, and the loop
    /// at the plant input of a controller on both angles is, at complex
    /// points, C_link·k/D + C_motor·(Ja s² + m + k)/D with D evaluated from
    /// its factors (Jm s² + k)(Ja s² + m + k) − k² (no damping), by hand.
    #[test]
    fn the_arm_with_a_motor_encoder_has_the_collocated_second_path() {
        use crate::controller::{Controller, ReferencePath};
        use plant::Complex64 as C;
        let bx = ArmBox {
            base: plant::FlexibleJoint::default(),
            k_nm_per_rad: (10.0, 55.0),
            mass_kg: (0.3, 1.2),
            angle_max_rad: 0.0,
        };
        let fam = PlantFamily::arm_link_and_motor(&bx);
        assert_eq!(fam.entry, ParameterEntry::Multilinear);
        assert_eq!(fam.outputs.len(), 2);
        let (k, m) = (31.0, 0.6 * 9.81 * 0.135);
        let member = fam.member(&[k, m]).unwrap();
        assert_eq!(member.signals(), 2);
        assert_eq!(member.transfer_function(1).unwrap(), bx.arm_at(k, m).motor_transfer_function().unwrap());
        assert_eq!(member.disturbance(), member.measured());
        let exact = fam.exact_member(&[k, m]).unwrap();
        assert_eq!(exact.measured[1].to_f64_desc(), [0.03, 0.0, m + k]);
        let c_link = TransferFunction::new(&[2.0], &[1.0]).unwrap();
        let c_motor = TransferFunction::new(&[0.5, 0.0], &[0.01, 1.0]).unwrap();
        let ctl = Controller::new(vec![c_link.clone(), c_motor.clone()], ReferencePath::Error).unwrap();
        let l = ctl.loop_gain(&member).unwrap();
        let (ja, jm) = (0.03, 0.004);
        for s in [C::new(0.0, 1.0), C::new(-2.0, 40.0), C::new(0.3, 150.0)] {
            let d = (s * s * jm + k) * (s * s * ja + m + k) - k * k;
            let want = (c_link.eval(s) * k + c_motor.eval(s) * (s * s * ja + m + k)) / d;
            let got = l.eval(s);
            assert!((got - want).norm() <= 1e-10 * want.norm(), "at {s}: {got} vs {want}");
        }
        // The box proof of the two-channel loop over the whole box: stable,
        // and GM and PM bracketed about python-control's smallest values on
        // a 10 × 10 grid (tests/reference/two_sensor_arm.py: GM 13.9794 dB,
        // PM 32.2308°): the proved bound at most that, within the proof's
        // 0.05 dB / 0.1° resolution below it.
        let proof = crate::box_certify::MultilinearFamily::of(fam, ctl).unwrap();
        let cert = crate::box_certify::certify_family(&proof, 6.0, 30.0).unwrap();
        assert!(cert.certified, "{}", cert.summary);
        for (name, grid_min, resolution) in [("gain_margin", 13.9794, 0.05), ("phase_margin", 32.2308, 0.1)] {
            let r = cert.requirements.iter().find(|r| r.requirement == name).unwrap();
            let lower = r.worst_lower_bound.unwrap();
            assert!(lower <= grid_min + 1e-4 && lower >= grid_min - resolution - 1e-3, "{name}: {lower}");
        }
    }

    #[test]
    fn a_fixed_plant_has_no_parameter_and_an_interval_plant_one_per_interval() {
        let g = TransferFunction::new(&[2.0], &[1.0, 3.0, 0.0]).unwrap();
        let fam = PlantFamily::fixed(&g, Signal::new("u", ""), Signal::new("y", ""));
        assert_eq!(fam.entry, ParameterEntry::Fixed);
        assert_eq!(fam.member(&[]).unwrap().controlled().unwrap(), g);
        let fam = PlantFamily::interval(&[(1.0, 2.0)], &[(1.0, 1.0), (0.5, 1.5), (3.0, 3.0)]).unwrap();
        let names: Vec<&str> = fam.parameters.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["num[0]", "den[1]"]);
        let m = fam.member(&[1.5, 0.75]).unwrap();
        assert_eq!(m.controlled().unwrap(), TransferFunction::new(&[1.5], &[1.0, 0.75, 3.0]).unwrap());
        assert!(PlantFamily::interval(&[(2.0, 1.0)], &[(1.0, 1.0)]).is_err());
    }

    #[test]
    fn a_member_needs_one_disturbance_path_per_signal_and_proper_numerators() {
        let d = Poly::from_coeffs(vec![1.0, 1.0]);
        let n = Poly::from_coeffs(vec![1.0]);
        let e =
            PlantMember::new(d.clone(), vec![n.clone(), n.clone()], vec![n.clone()]).unwrap_err().to_string();
        assert!(e.contains("2 measured signal(s) with 1 disturbance path(s)"), "{e}");
        let e = PlantMember::new(d.clone(), vec![Poly::from_coeffs(vec![1.0, 0.0, 0.0])], vec![n.clone()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("plant.measured[0]") && e.contains("improper"), "{e}");
        assert!(PlantMember::new(d, vec![n.clone()], vec![n]).is_ok());
    }
}
