//! The uncertainty box: the continuous set of flexible-joint models (every
//! interval continuously, times every list value), its points and grids,
//! and the gravity axis along which two or more of M, l and q0 are searched
//! (parent module doc).

use super::param::{Interval, Param, ParamPoint};
use super::parametric::ParametricPlant;
use super::Model;
use crate::family::PlantMember;
use plant::FlexibleJoint;
use plant::PlantError;
use serde::Serialize;
use std::sync::Arc;

/// One dimension of the uncertainty box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxDim {
    /// Which parameter.
    pub param: Param,
    /// Its interval (unit of the parameter's field).
    pub interval: Interval,
}

/// The plant a box varies: the flexible-joint arm or a parametric transfer
/// function.
#[derive(Debug, Clone, PartialEq)]
pub enum BoxPlant {
    /// The arm, at its nominal parameters.
    Arm(FlexibleJoint),
    /// A parametric plant with the box's ranges.
    Parametric(Arc<ParametricPlant>),
}

/// The continuous set of models a design must hold on: every interval of
/// the model set continuously, times every value of its lists.
///
/// Serialized (in result files) as one object: each interval under its
/// field name as `{ "from": …, "to": … }` (e.g. `"k_nm_per_rad"`,
/// `"mass_kg"`, or a parametric plant's parameter name), the listed
/// parameters under `"lists"`, and for the arm `"angle_max_rad"` (the
/// largest |q0| of an angle interval, 0 without one),
/// `"gravity_stiffness_nm_per_rad"` (`[least, largest]` of M·g·l·cos q0 over
/// the box, N·m/rad, see
/// [`UncertaintyBox::gravity_stiffness_range_nm_per_rad`]; written for
/// readers, not read back) and the nominal arm under `"nominal"`; for a
/// parametric plant `"parametric": true` (its nominal plant is the result's
/// `plant`).
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyBox {
    /// The nominal plant (values of the parameters not varied).
    pub base: BoxPlant,
    /// The continuous dimensions.
    pub dims: Vec<BoxDim>,
    /// The listed (discrete) parameters and their values.
    pub lists: Vec<(Param, Vec<f64>)>,
}

impl Serialize for UncertaintyBox {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = ser.serialize_map(None)?;
        for d in &self.dims {
            m.serialize_entry(d.param.field(), &d.interval)?;
        }
        let lists: std::collections::BTreeMap<&str, &Vec<f64>> =
            self.lists.iter().map(|(p, v)| (p.field(), v)).collect();
        let BoxPlant::Arm(base) = &self.base else {
            m.serialize_entry("lists", &lists)?;
            m.serialize_entry("parametric", &true)?;
            return m.end();
        };
        let angle_max = self
            .dims
            .iter()
            .filter(|d| d.param == Param::Angle)
            .map(|d| d.interval.from.abs().max(d.interval.to.abs()))
            .chain(
                self.lists
                    .iter()
                    .filter(|(p, _)| *p == Param::Angle)
                    .flat_map(|(_, v)| v.iter().map(|x| x.abs())),
            )
            .fold(0.0_f64, f64::max);
        m.serialize_entry("angle_max_rad", &angle_max)?;
        let (g_lo, g_hi) = self.gravity_stiffness_range_nm_per_rad().unwrap_or_default();
        m.serialize_entry("gravity_stiffness_nm_per_rad", &[g_lo, g_hi])?;
        m.serialize_entry("lists", &lists)?;
        m.serialize_entry("nominal", base)?;
        m.end()
    }
}

impl UncertaintyBox {
    /// The nominal arm of an arm box (None for a parametric plant).
    pub fn arm(&self) -> Option<&FlexibleJoint> {
        match &self.base {
            BoxPlant::Arm(fj) => Some(fj),
            BoxPlant::Parametric(_) => None,
        }
    }

    /// The model at a point (parameters not in the point keep their nominal value).
    pub fn model_at(&self, point: &ParamPoint) -> Result<Model, PlantError> {
        let fj = match &self.base {
            BoxPlant::Arm(fj) => fj,
            BoxPlant::Parametric(pp) => {
                let member = pp.member_at(point)?;
                return Ok(Model {
                    label: point.label(),
                    k: None,
                    physical: None,
                    operating_angle_rad: None,
                    parameters: Some(pp.values_at(point).into_iter().collect()),
                    tf: member.controlled()?,
                    member,
                    point: Some(point.clone()),
                });
            }
        };
        let mut fj = fj.clone();
        let mut angle = 0.0;
        for &(p, v) in &point.values {
            p.set(&mut fj, &mut angle, v)?;
        }
        let tf = fj.transfer_function_at_angle(angle)?;
        let member = PlantMember::arm(&FlexibleJoint { mass_kg: fj.mass_kg * angle.cos(), ..fj.clone() })?;
        Ok(Model {
            label: point.label(),
            k: Some(fj.k_nm_per_rad),
            physical: Some(fj),
            operating_angle_rad: Some(angle),
            parameters: None,
            member,
            tf,
            point: Some(point.clone()),
        })
    }

    /// Number of grid points for `n` values per searched axis.
    pub fn grid_size(&self, n: usize) -> usize {
        self.grid(n).len()
    }

    /// Number of searched axes: the continuous dimensions, with two or more
    /// gravity dimensions counted as one gravity axis (module doc).
    pub fn grid_axes(&self) -> usize {
        let continuous = self.dims.iter().filter(|d| d.interval.from < d.interval.to).count();
        continuous - self.gravity_dims().len().saturating_sub(1)
    }

    /// True when two or more gravity dimensions are intervals, searched along
    /// one axis of M·l·cos q0 (module doc).
    pub fn has_gravity_axis(&self) -> bool {
        !self.gravity_dims().is_empty()
    }

    /// The continuous gravity dimensions when there are two or more (the ones
    /// searched along one gravity axis), else none.
    fn gravity_dims(&self) -> Vec<BoxDim> {
        gravity_axis(self.dims.iter().copied())
    }

    /// Range of M·l·cos q0 over the gravity dimensions `g`: (least, largest).
    pub(super) fn gravity_range(g: &[BoxDim]) -> (f64, f64) {
        g.iter().fold((1.0, 1.0), |(lo, hi), d| {
            let (a, b) = d.param.gravity_factor_range(d.interval);
            (lo * a, hi * b)
        })
    }

    /// The point of the monotone path through the gravity dimensions `g`
    /// (angle, then length, then mass) where M·l·cos q0 = `m`.
    pub(super) fn gravity_point(g: &[BoxDim], m: f64) -> Vec<(Param, f64)> {
        let order = [Param::Angle, Param::Length, Param::Mass];
        let mut dims: Vec<BoxDim> = g.to_vec();
        dims.sort_by_key(|d| order.iter().position(|p| *p == d.param));
        let (mut prod, _) = Self::gravity_range(&dims);
        let mut factors: Vec<f64> = dims.iter().map(|d| d.param.gravity_factor_range(d.interval).0).collect();
        for (j, d) in dims.iter().enumerate() {
            let (lo, hi) = d.param.gravity_factor_range(d.interval);
            if prod / lo * hi >= m {
                factors[j] = (m / (prod / lo)).clamp(lo, hi);
                break;
            }
            factors[j] = hi;
            prod = prod / lo * hi;
        }
        // Back in the box's own order.
        g.iter()
            .map(|d| {
                let j = dims.iter().position(|e| e.param == d.param).expect("same dimensions");
                (d.param, d.param.value_at_gravity_factor(d.interval, factors[j]))
            })
            .collect()
    }

    /// Every point of the grid with `n` values per searched axis (both ends
    /// included) times every list value; two or more gravity dimensions are
    /// one axis of `n` values of M·l·cos q0 (module doc).
    pub fn grid(&self, n: usize) -> Vec<ParamPoint> {
        let g = self.gravity_dims();
        if g.is_empty() {
            let mut axes: Vec<(Param, Vec<f64>)> =
                self.dims.iter().map(|d| (d.param, d.interval.grid(n))).collect();
            axes.extend(self.lists.iter().cloned());
            return product(&axes);
        }
        let (lo, hi) = Self::gravity_range(&g);
        let gravity: Vec<Vec<(Param, f64)>> =
            Interval { from: lo, to: hi }.grid(n).into_iter().map(|m| Self::gravity_point(&g, m)).collect();
        let mut axes: Vec<(Param, Vec<f64>)> = self
            .dims
            .iter()
            .filter(|d| !g.iter().any(|e| e.param == d.param))
            .map(|d| (d.param, d.interval.grid(n)))
            .collect();
        axes.extend(self.lists.iter().cloned());
        let rest = product(&axes);
        let order: Vec<Param> =
            self.dims.iter().map(|d| d.param).chain(self.lists.iter().map(|l| l.0)).collect();
        let mut out = Vec::with_capacity(gravity.len() * rest.len());
        for gp in &gravity {
            for r in &rest {
                out.push(in_order(&order, gp.iter().chain(r.values.iter()).copied()));
            }
        }
        out
    }

    /// Clamp a point's continuous coordinates into the box.
    pub fn clamp(&self, point: &mut ParamPoint) {
        for (p, v) in point.values.iter_mut() {
            if let Some(d) = self.dims.iter().find(|d| d.param == *p) {
                *v = v.clamp(d.interval.from, d.interval.to);
            }
        }
    }

    /// The range of the gravity stiffness M·g·l·cos q0 over the box (every
    /// interval and list of M, l and q0; the nominal value of those not
    /// varied, q0 = 0 when the angle is not varied): (least, largest),
    /// N·m/rad. A nonlinear arm whose link angle qa makes M·g·l·cos qa leave
    /// this range runs outside the models the design was checked on. None
    /// for a parametric plant (no gravity stiffness).
    pub fn gravity_stiffness_range_nm_per_rad(&self) -> Option<(f64, f64)> {
        let base = self.arm()?;
        let factor = |p: Param| -> (f64, f64) {
            if let Some(d) = self.dims.iter().find(|d| d.param == p) {
                return p.gravity_factor_range(d.interval);
            }
            if let Some((_, v)) = self.lists.iter().find(|(q, _)| *q == p) {
                return v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                    let f = if p == Param::Angle { x.cos() } else { x };
                    (lo.min(f), hi.max(f))
                });
            }
            let f = if p == Param::Angle { 1.0 } else { p.get(base, 0.0).unwrap_or(1.0) };
            (f, f)
        };
        let (lo, hi) = [Param::Mass, Param::Length, Param::Angle]
            .into_iter()
            .map(factor)
            .fold((1.0, 1.0), |(lo, hi), (a, b)| (lo * a, hi * b));
        Some((lo * base.g_m_s2, hi * base.g_m_s2))
    }

    /// True when the box has at least one continuous dimension.
    pub fn is_continuous(&self) -> bool {
        self.dims.iter().any(|d| d.interval.from < d.interval.to)
    }
}

/// Cartesian product of the axes, the first axis varying slowest.
pub(super) fn product(axes: &[(Param, Vec<f64>)]) -> Vec<ParamPoint> {
    let mut out = vec![ParamPoint { values: vec![] }];
    for (p, vals) in axes {
        let mut next = Vec::with_capacity(out.len() * vals.len());
        for pt in &out {
            for &v in vals {
                let mut q = pt.clone();
                q.values.push((*p, v));
                next.push(q);
            }
        }
        out = next;
    }
    out
}

/// The gravity dimensions searched along one axis of M·l·cos q0 (module
/// doc): the continuous gravity dimensions among `dims` when there are two or
/// more, else none.
pub(super) fn gravity_axis(dims: impl IntoIterator<Item = BoxDim>) -> Vec<BoxDim> {
    let g: Vec<BoxDim> =
        dims.into_iter().filter(|d| d.param.is_gravity() && d.interval.from < d.interval.to).collect();
    if g.len() >= 2 {
        g
    } else {
        Vec::new()
    }
}

/// A point of the coordinates `values`, sorted in the parameter order `order`.
pub(super) fn in_order(order: &[Param], values: impl Iterator<Item = (Param, f64)>) -> ParamPoint {
    let mut values: Vec<(Param, f64)> = values.collect();
    values.sort_by_key(|(p, _)| order.iter().position(|q| q == p));
    ParamPoint { values }
}
