//! The model set a design must hold for: a nominal plant and the parameter
//! variations around it — lists of values (a finite set of models) and
//! intervals (a continuous box of parameters, [`UncertaintyBox`]).
//!
//! A flexible-joint parameter is given as a list (`k_nm_per_rad = [10, 31]`)
//! or as an interval (`mass_kg = { from = 0.3, to = 1.2 }`); `k_range` is a
//! list written as a linearly spaced grid. The operating angle `angle_rad`
//! (the link angle q0 about which sin qa is linearized: gravity stiffness
//! M·g·l·cos q0) is a parameter like the others. The model set is the
//! Cartesian product of every parameter's values, the intervals contributing
//! their design scenarios: the corners and the centre of the intervals (for a
//! stiffness interval alone also the paper's values inside it). The box itself — every interval
//! continuously, times every list value — is what a design is checked on.
//!
//! The payload mass M, the link length l and the operating angle q0 enter
//! the linear model (eq. 6) only through the gravity stiffness M·g·l·cos q0
//! (the link inertia Ja is a parameter of its own). When two or more of them
//! are intervals, the box is searched along one gravity axis instead of their
//! product: the range of M·l·cos q0 over the box, each value taken at one
//! point of a monotone path through the box (from the corner of least
//! gravity stiffness to the corner of most: first the angle towards 0, then
//! the length, then the mass). Every linear model of the box is a point of
//! that axis, so a grid of n points covers what an n × n grid would, and the
//! scenarios are the two ends of the axis instead of every corner.

use plant::FlexibleJoint;
use plant::{PlantError, TransferFunction};
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;

/// The paper's stiffness values, N·m/rad (Tables 1–2 and the MATLAB listing).
pub const PAPER_K_VALUES_NM_PER_RAD: [f64; 6] = [10.0, 20.0, 25.0, 31.0, 33.0, 55.0];

/// A plant given physically (the flexible-joint arm) or as a transfer function.
///
/// In files it is one flat table (`[plant]`) with a `type` key
/// (`"flexible_joint"` or `"transfer_function"`; inferred from `num`/`den`
/// when absent). It is read through [`PlantTable`] so that an unknown key or a
/// wrong type is reported by the file parser at its own line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", try_from = "PlantTable")]
pub enum PlantSpec {
    /// The flexible-joint arm (eq. 6); omitted fields take Table 1 values.
    FlexibleJoint(FlexibleJoint),
    /// Any SISO plant, coefficients in descending powers of s.
    TransferFunction(TfSpec),
}

/// Numerator and denominator coefficients, descending powers of s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TfSpec {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
}

/// The `[plant]` table as written in a file: every key of either plant kind.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantTable {
    #[serde(rename = "type")]
    kind: Option<PlantKind>,
    ja_kg_m2: Option<f64>,
    jm_kg_m2: Option<f64>,
    g_m_s2: Option<f64>,
    l_m: Option<f64>,
    mass_kg: Option<f64>,
    k_nm_per_rad: Option<f64>,
    link_damping_nms_per_rad: Option<f64>,
    motor_damping_nms_per_rad: Option<f64>,
    torque_limit_nm: Option<f64>,
    num: Option<Vec<f64>>,
    den: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum PlantKind {
    FlexibleJoint,
    TransferFunction,
}

impl TryFrom<PlantTable> for PlantSpec {
    type Error = String;

    fn try_from(t: PlantTable) -> Result<Self, String> {
        let kind = t.kind.unwrap_or(if t.num.is_some() || t.den.is_some() {
            PlantKind::TransferFunction
        } else {
            PlantKind::FlexibleJoint
        });
        match kind {
            PlantKind::FlexibleJoint => {
                if t.num.is_some() || t.den.is_some() {
                    return Err("plant: num/den belong to type = \"transfer_function\"".into());
                }
                let need = |name: &str, v: Option<f64>| {
                    v.ok_or_else(|| format!("plant.{name}: missing (required for type = \"flexible_joint\")"))
                };
                Ok(PlantSpec::FlexibleJoint(FlexibleJoint {
                    ja_kg_m2: need("ja_kg_m2", t.ja_kg_m2)?,
                    jm_kg_m2: need("jm_kg_m2", t.jm_kg_m2)?,
                    g_m_s2: need("g_m_s2", t.g_m_s2)?,
                    l_m: need("l_m", t.l_m)?,
                    mass_kg: need("mass_kg", t.mass_kg)?,
                    k_nm_per_rad: need("k_nm_per_rad", t.k_nm_per_rad)?,
                    link_damping_nms_per_rad: t.link_damping_nms_per_rad.unwrap_or(0.0),
                    motor_damping_nms_per_rad: t.motor_damping_nms_per_rad.unwrap_or(0.0),
                    torque_limit_nm: t.torque_limit_nm,
                }))
            }
            PlantKind::TransferFunction => {
                let physical = [
                    ("ja_kg_m2", t.ja_kg_m2),
                    ("jm_kg_m2", t.jm_kg_m2),
                    ("g_m_s2", t.g_m_s2),
                    ("l_m", t.l_m),
                    ("mass_kg", t.mass_kg),
                    ("k_nm_per_rad", t.k_nm_per_rad),
                    ("link_damping_nms_per_rad", t.link_damping_nms_per_rad),
                    ("motor_damping_nms_per_rad", t.motor_damping_nms_per_rad),
                    ("torque_limit_nm", t.torque_limit_nm),
                ];
                if let Some((name, _)) = physical.iter().find(|(_, v)| v.is_some()) {
                    return Err(format!(
                        "plant.{name}: belongs to type = \"flexible_joint\", not a transfer function"
                    ));
                }
                let num = t.num.ok_or("plant.num: missing (required for type = \"transfer_function\")")?;
                let den = t.den.ok_or("plant.den: missing (required for type = \"transfer_function\")")?;
                Ok(PlantSpec::TransferFunction(TfSpec { num, den }))
            }
        }
    }
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec::FlexibleJoint(FlexibleJoint::default())
    }
}

impl PlantSpec {
    /// Validated transfer function of the plant (proper required).
    pub fn transfer_function(&self) -> Result<TransferFunction, PlantError> {
        let g = match self {
            PlantSpec::FlexibleJoint(fj) => fj.transfer_function()?,
            PlantSpec::TransferFunction(t) => {
                let g = TransferFunction::new(&t.num, &t.den).map_err(|e| prefix_field(e, "plant"))?;
                g.require_proper("plant")?;
                g
            }
        };
        Ok(g)
    }
}

fn prefix_field(e: PlantError, prefix: &str) -> PlantError {
    PlantError::Invalid { field: prefix.into(), message: e.to_string() }
}

/// A range of values: `points` values from `from` to `to`, linearly spaced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (≥ 1).
    pub points: usize,
}

/// Most models a set may expand to (memory and time grow linearly with it).
pub const MAX_MODELS: usize = 100_000;

impl Range {
    fn values(&self, field: &str) -> Result<Vec<f64>, PlantError> {
        if !(self.from.is_finite() && self.to.is_finite()) || self.points == 0 || self.points > MAX_MODELS {
            return Err(PlantError::Invalid {
                field: field.into(),
                message: format!(
                    "range from {} to {} with {} points is invalid (finite ends, 1–{MAX_MODELS} points)",
                    self.from, self.to, self.points
                ),
            });
        }
        if self.points == 1 {
            return Ok(vec![self.from]);
        }
        Ok((0..self.points)
            .map(|i| self.from + (self.to - self.from) * i as f64 / (self.points - 1) as f64)
            .collect())
    }
}

/// A closed interval `[from, to]` of a physical parameter (unit of its field).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval {
    /// Lower end.
    pub from: f64,
    /// Upper end (≥ `from`).
    pub to: f64,
}

impl Interval {
    /// Centre of the interval.
    pub fn mid(&self) -> f64 {
        0.5 * (self.from + self.to)
    }

    /// `n` linearly spaced values from `from` to `to` (n ≥ 2; the centre for n = 1).
    pub fn grid(&self, n: usize) -> Vec<f64> {
        if n <= 1 || self.from == self.to {
            return vec![self.mid()];
        }
        (0..n).map(|i| self.from + (self.to - self.from) * i as f64 / (n - 1) as f64).collect()
    }

    fn validate(&self, field: &str) -> Result<(), PlantError> {
        if !(self.from.is_finite() && self.to.is_finite()) {
            return Err(PlantError::Invalid {
                field: field.into(),
                message: format!("interval from {} to {} is invalid (finite ends)", self.from, self.to),
            });
        }
        if self.to < self.from {
            return Err(PlantError::Invalid {
                field: field.into(),
                message: format!(
                    "interval from {} to {} is reversed (from must be ≤ to)",
                    self.from, self.to
                ),
            });
        }
        Ok(())
    }
}

/// A parameter's values in a design file: a list `[a, b, …]` or an interval
/// `{ from = a, to = b }`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValues {
    /// A finite list of values.
    List(Vec<f64>),
    /// Every value of a closed interval.
    Interval(Interval),
}

impl<'de> Deserialize<'de> for ParamValues {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ParamValues;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of numbers or an interval { from = …, to = … }")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ParamValues, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(ParamValues::List(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ParamValues, A::Error> {
                let (mut from, mut to) = (None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "from" => from = Some(map.next_value::<f64>()?),
                        "to" => to = Some(map.next_value::<f64>()?),
                        other => return Err(de::Error::unknown_field(other, &["from", "to"])),
                    }
                }
                match (from, to) {
                    (Some(from), Some(to)) => Ok(ParamValues::Interval(Interval { from, to })),
                    (None, _) => Err(de::Error::missing_field("from")),
                    (_, None) => Err(de::Error::missing_field("to")),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The parameters of the flexible-joint arm that a model set may vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Joint stiffness k, N·m/rad.
    K,
    /// Link mass M, kg.
    Mass,
    /// Operating angle q0 of the linearization, rad.
    Angle,
    /// Centre-of-gravity distance l, m.
    Length,
    /// Link viscous damping, N·m·s/rad.
    LinkDamping,
    /// Motor viscous damping, N·m·s/rad.
    MotorDamping,
}

impl Param {
    /// Field name in files and results (with its unit suffix).
    pub fn field(self) -> &'static str {
        match self {
            Param::K => "k_nm_per_rad",
            Param::Mass => "mass_kg",
            Param::Angle => "angle_rad",
            Param::Length => "l_m",
            Param::LinkDamping => "link_damping_nms_per_rad",
            Param::MotorDamping => "motor_damping_nms_per_rad",
        }
    }

    /// Short symbol for labels.
    pub fn symbol(self) -> &'static str {
        match self {
            Param::K => "k",
            Param::Mass => "M",
            Param::Angle => "q0",
            Param::Length => "l",
            Param::LinkDamping => "bl",
            Param::MotorDamping => "bm",
        }
    }

    /// The value of this parameter in a model (`angle`: its operating angle, rad).
    pub fn get(self, fj: &FlexibleJoint, angle: f64) -> f64 {
        match self {
            Param::K => fj.k_nm_per_rad,
            Param::Mass => fj.mass_kg,
            Param::Angle => angle,
            Param::Length => fj.l_m,
            Param::LinkDamping => fj.link_damping_nms_per_rad,
            Param::MotorDamping => fj.motor_damping_nms_per_rad,
        }
    }

    /// True for the parameters that enter the linear model only through the
    /// gravity stiffness M·g·l·cos q0 (module doc).
    pub fn is_gravity(self) -> bool {
        matches!(self, Param::Mass | Param::Length | Param::Angle)
    }

    /// This parameter's factor of M·l·cos q0 over an interval: (least, largest).
    fn gravity_factor_range(self, i: Interval) -> (f64, f64) {
        match self {
            Param::Angle => {
                let far = i.from.abs().max(i.to.abs());
                let near = if i.from <= 0.0 && i.to >= 0.0 { 0.0 } else { i.from.abs().min(i.to.abs()) };
                (far.cos(), near.cos())
            }
            _ => (i.from, i.to),
        }
    }

    /// The value of this parameter in `i` whose gravity factor is `f`
    /// (between the ends of [`Param::gravity_factor_range`]).
    fn value_at_gravity_factor(self, i: Interval, f: f64) -> f64 {
        match self {
            Param::Angle => {
                let q = f.clamp(-1.0, 1.0).acos();
                if q <= i.to {
                    q.max(i.from)
                } else {
                    (-q).clamp(i.from, i.to)
                }
            }
            _ => f.clamp(i.from, i.to),
        }
    }

    fn set(self, fj: &mut FlexibleJoint, angle: &mut f64, v: f64) {
        match self {
            Param::K => fj.k_nm_per_rad = v,
            Param::Mass => fj.mass_kg = v,
            Param::Angle => *angle = v,
            Param::Length => fj.l_m = v,
            Param::LinkDamping => fj.link_damping_nms_per_rad = v,
            Param::MotorDamping => fj.motor_damping_nms_per_rad = v,
        }
    }
}

/// Parameter variations of the flexible-joint plant (lists and intervals, see
/// the module doc), and/or extra plants given as transfer functions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSetSpec {
    /// Joint stiffness values or interval, N·m/rad.
    pub k_nm_per_rad: Option<ParamValues>,
    /// Joint stiffness as a grid, N·m/rad (instead of `k_nm_per_rad`).
    pub k_range: Option<Range>,
    /// Link mass values or interval, kg.
    pub mass_kg: Option<ParamValues>,
    /// Operating angle q0 values or interval, rad (gravity stiffness M·g·l·cos q0; |q0| < π/2).
    pub angle_rad: Option<ParamValues>,
    /// Centre-of-gravity distance values or interval, m.
    pub l_m: Option<ParamValues>,
    /// Link viscous damping values or interval, N·m·s/rad.
    pub link_damping_nms_per_rad: Option<ParamValues>,
    /// Motor viscous damping values or interval, N·m·s/rad.
    pub motor_damping_nms_per_rad: Option<ParamValues>,
    /// Extra plants as transfer functions.
    pub plants: Vec<TfSpec>,
}

/// One model of the set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Model {
    /// Short label, e.g. "k=31" or "k=10 M=0.3".
    pub label: String,
    /// Stiffness of a flexible-joint model, N·m/rad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// The physical parameters, for flexible-joint models.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physical: Option<FlexibleJoint>,
    /// Operating angle of the linearization, rad (flexible-joint models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operating_angle_rad: Option<f64>,
    /// Its transfer function.
    #[serde(skip)]
    pub tf: TransferFunction,
}

/// One dimension of the uncertainty box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxDim {
    /// Which parameter.
    pub param: Param,
    /// Its interval (unit of the parameter's field).
    pub interval: Interval,
}

/// The continuous set of flexible-joint models a design must hold on: every
/// interval of the model set continuously, times every value of its lists.
///
/// Serialized (in result files) as one object: each interval under its
/// field name as `{ "from": …, "to": … }` (e.g. `"k_nm_per_rad"`,
/// `"mass_kg"`), `"angle_max_rad"` (the largest |q0| of an angle interval, 0
/// without one), `"gravity_stiffness_nm_per_rad"` (`[least, largest]` of
/// M·g·l·cos q0 over the box, N·m/rad, see
/// [`UncertaintyBox::gravity_stiffness_range_nm_per_rad`]; written for
/// readers, not read back), the listed parameters under `"lists"` and the
/// nominal plant under `"nominal"`.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyBox {
    /// The nominal plant (values of the parameters not varied).
    pub base: FlexibleJoint,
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
        let (g_lo, g_hi) = self.gravity_stiffness_range_nm_per_rad();
        m.serialize_entry("gravity_stiffness_nm_per_rad", &[g_lo, g_hi])?;
        let lists: std::collections::BTreeMap<&str, &Vec<f64>> =
            self.lists.iter().map(|(p, v)| (p.field(), v)).collect();
        m.serialize_entry("lists", &lists)?;
        m.serialize_entry("nominal", &self.base)?;
        m.end()
    }
}

/// A point of the box: the value of every varied parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamPoint {
    /// `(parameter, value)` for the box dimensions then the listed parameters.
    pub values: Vec<(Param, f64)>,
}

impl ParamPoint {
    /// Label such as "k=10 M=0.3" (values to 4 significant digits).
    pub fn label(&self) -> String {
        let v: Vec<String> =
            self.values.iter().map(|(p, v)| format!("{}={}", p.symbol(), plant::fmt_g(*v))).collect();
        if v.is_empty() {
            "nominal".into()
        } else {
            v.join(" ")
        }
    }

    /// Value of parameter `p`, if varied.
    pub fn get(&self, p: Param) -> Option<f64> {
        self.values.iter().find(|(q, _)| *q == p).map(|(_, v)| *v)
    }
}

impl UncertaintyBox {
    /// The model at a point (parameters not in the point keep their nominal value).
    pub fn model_at(&self, point: &ParamPoint) -> Result<Model, PlantError> {
        let mut fj = self.base.clone();
        let mut angle = 0.0;
        for &(p, v) in &point.values {
            p.set(&mut fj, &mut angle, v);
        }
        let tf = fj.transfer_function_at_angle(angle)?;
        Ok(Model {
            label: point.label(),
            k: Some(fj.k_nm_per_rad),
            physical: Some(fj),
            operating_angle_rad: Some(angle),
            tf,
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
    fn gravity_range(g: &[BoxDim]) -> (f64, f64) {
        g.iter().fold((1.0, 1.0), |(lo, hi), d| {
            let (a, b) = d.param.gravity_factor_range(d.interval);
            (lo * a, hi * b)
        })
    }

    /// The point of the monotone path through the gravity dimensions `g`
    /// (angle, then length, then mass) where M·l·cos q0 = `m`.
    fn gravity_point(g: &[BoxDim], m: f64) -> Vec<(Param, f64)> {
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
    /// this range runs outside the models the design was checked on.
    pub fn gravity_stiffness_range_nm_per_rad(&self) -> (f64, f64) {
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
            let f = if p == Param::Angle { 1.0 } else { p.get(&self.base, 0.0) };
            (f, f)
        };
        let (lo, hi) = [Param::Mass, Param::Length, Param::Angle]
            .into_iter()
            .map(factor)
            .fold((1.0, 1.0), |(lo, hi), (a, b)| (lo * a, hi * b));
        (lo * self.base.g_m_s2, hi * self.base.g_m_s2)
    }

    /// True when the box has at least one continuous dimension.
    pub fn is_continuous(&self) -> bool {
        self.dims.iter().any(|d| d.interval.from < d.interval.to)
    }
}

/// Cartesian product of the axes, the first axis varying slowest.
fn product(axes: &[(Param, Vec<f64>)]) -> Vec<ParamPoint> {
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

impl ModelSetSpec {
    /// The paper's six stiffness values: k ∈ {10, 20, 25, 31, 33, 55} N·m/rad.
    pub fn paper() -> Self {
        ModelSetSpec {
            k_nm_per_rad: Some(ParamValues::List(PAPER_K_VALUES_NM_PER_RAD.to_vec())),
            ..Default::default()
        }
    }

    /// The arm's real uncertainty: k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg.
    pub fn paper_box() -> Self {
        ModelSetSpec {
            k_nm_per_rad: Some(ParamValues::Interval(Interval { from: 10.0, to: 55.0 })),
            mass_kg: Some(ParamValues::Interval(Interval { from: 0.3, to: 1.2 })),
            ..Default::default()
        }
    }

    fn varied(&self) -> bool {
        self.k_nm_per_rad.is_some()
            || self.k_range.is_some()
            || self.mass_kg.is_some()
            || self.angle_rad.is_some()
            || self.l_m.is_some()
            || self.link_damping_nms_per_rad.is_some()
            || self.motor_damping_nms_per_rad.is_some()
    }

    /// Every varied parameter with its file values, validated.
    fn params(&self) -> Result<Vec<(Param, ParamValues)>, PlantError> {
        if self.k_nm_per_rad.is_some() && self.k_range.is_some() {
            return Err(PlantError::Invalid {
                field: "models".into(),
                message: "give k_nm_per_rad or k_range, not both".into(),
            });
        }
        let mut out = Vec::new();
        if let Some(r) = &self.k_range {
            out.push((Param::K, ParamValues::List(r.values("models.k_range")?)));
        }
        for (p, v) in [
            (Param::K, &self.k_nm_per_rad),
            (Param::Mass, &self.mass_kg),
            (Param::Angle, &self.angle_rad),
            (Param::Length, &self.l_m),
            (Param::LinkDamping, &self.link_damping_nms_per_rad),
            (Param::MotorDamping, &self.motor_damping_nms_per_rad),
        ] {
            let Some(v) = v else { continue };
            let field = format!("models.{}", p.field());
            match v {
                ParamValues::List(l) => {
                    nonempty(&field, l.clone())?;
                    if let Some(bad) = l.iter().find(|x| !x.is_finite()) {
                        return Err(PlantError::Invalid {
                            field,
                            message: format!("value {bad} is invalid (must be finite)"),
                        });
                    }
                }
                ParamValues::Interval(i) => i.validate(&field)?,
            }
            if p == Param::Angle {
                let ends: Vec<f64> = match v {
                    ParamValues::List(l) => l.clone(),
                    ParamValues::Interval(i) => vec![i.from, i.to],
                };
                if let Some(bad) = ends.iter().find(|q| q.abs() >= 0.5 * std::f64::consts::PI) {
                    return Err(PlantError::Invalid {
                        field,
                        message: format!("value {bad} is invalid (|q0| must be below π/2 rad)"),
                    });
                }
            }
            out.push((p, v.clone()));
        }
        Ok(out)
    }

    /// The uncertainty box of a flexible-joint plant (None for a
    /// transfer-function plant, which has no physical parameters).
    pub fn uncertainty_box(&self, nominal: &PlantSpec) -> Result<Option<UncertaintyBox>, PlantError> {
        let PlantSpec::FlexibleJoint(base) = nominal else { return Ok(None) };
        let mut dims = Vec::new();
        let mut lists = Vec::new();
        for (p, v) in self.params()? {
            match v {
                ParamValues::Interval(i) => dims.push(BoxDim { param: p, interval: i }),
                ParamValues::List(l) => lists.push((p, l)),
            }
        }
        Ok(Some(UncertaintyBox { base: base.clone(), dims, lists }))
    }

    /// The design scenarios (module doc) around the nominal plant, with the
    /// point of each in the box. With no variation, the nominal plant alone.
    pub fn expand(&self, nominal: &PlantSpec) -> Result<Vec<Model>, PlantError> {
        let mut out = Vec::new();
        match nominal {
            PlantSpec::FlexibleJoint(base) => {
                base.validate()?;
                let points = scenario_points(&self.params()?);
                if points.len() > MAX_MODELS {
                    return Err(PlantError::Invalid {
                        field: "models".into(),
                        message: format!(
                            "the model set has {} models; at most {MAX_MODELS} are accepted (use intervals for a continuous range)",
                            points.len()
                        ),
                    });
                }
                let only_k = points.iter().all(|p| p.values.len() == 1 && p.values[0].0 == Param::K);
                let bx = UncertaintyBox { base: base.clone(), dims: vec![], lists: vec![] };
                for pt in &points {
                    let mut m = bx.model_at(pt).map_err(|e| PlantError::Invalid {
                        field: "models".into(),
                        message: format!("model {}: {e}", pt.label()),
                    })?;
                    if only_k || pt.values.is_empty() {
                        m.label = format!("k={}", plant::fmt_g(m.k.unwrap_or(base.k_nm_per_rad)));
                    }
                    out.push(m);
                }
            }
            PlantSpec::TransferFunction(_) => {
                if self.varied() {
                    return Err(PlantError::Invalid {
                        field: "models".into(),
                        message: "physical parameter variations need a flexible_joint plant; list extra plants under models.plants".into(),
                    });
                }
                out.push(Model {
                    label: "nominal".into(),
                    k: None,
                    physical: None,
                    operating_angle_rad: None,
                    tf: nominal.transfer_function()?,
                });
            }
        }
        for (i, p) in self.plants.iter().enumerate() {
            let tf = PlantSpec::TransferFunction(p.clone()).transfer_function().map_err(|e| {
                PlantError::Invalid { field: format!("models.plants[{i}]"), message: e.to_string() }
            })?;
            out.push(Model {
                label: format!("plant {}", i + 1),
                k: None,
                physical: None,
                operating_angle_rad: None,
                tf,
            });
        }
        Ok(out)
    }
}

/// The gravity dimensions searched along one axis of M·l·cos q0 (module
/// doc): the continuous gravity dimensions among `dims` when there are two or
/// more, else none.
fn gravity_axis(dims: impl IntoIterator<Item = BoxDim>) -> Vec<BoxDim> {
    let g: Vec<BoxDim> =
        dims.into_iter().filter(|d| d.param.is_gravity() && d.interval.from < d.interval.to).collect();
    if g.len() >= 2 {
        g
    } else {
        Vec::new()
    }
}

/// A point of the coordinates `values`, sorted in the parameter order `order`.
fn in_order(order: &[Param], values: impl Iterator<Item = (Param, f64)>) -> ParamPoint {
    let mut values: Vec<(Param, f64)> = values.collect();
    values.sort_by_key(|(p, _)| order.iter().position(|q| q == p));
    ParamPoint { values }
}

/// The design scenarios of the varied parameters: the corners of the
/// intervals, their centre, and — when the stiffness is the only interval —
/// the paper's stiffness values strictly inside it; each times every
/// combination of the listed values.
fn scenario_points(params: &[(Param, ParamValues)]) -> Vec<ParamPoint> {
    let intervals: Vec<(Param, Interval)> = params
        .iter()
        .filter_map(|(p, v)| match v {
            ParamValues::Interval(i) => Some((*p, *i)),
            ParamValues::List(_) => None,
        })
        .collect();
    let lists: Vec<(Param, Vec<f64>)> = params
        .iter()
        .filter_map(|(p, v)| match v {
            ParamValues::List(l) => Some((*p, l.clone())),
            ParamValues::Interval(_) => None,
        })
        .collect();
    // Two or more gravity intervals are one axis (module doc): its two ends
    // are the corners, its midpoint in M·l·cos q0 the centre.
    let gravity = gravity_axis(intervals.iter().map(|&(param, interval)| BoxDim { param, interval }));
    let in_gravity = |p: &Param| gravity.iter().any(|d| d.param == *p);
    let corner_axes: Vec<(Param, Vec<f64>)> = intervals
        .iter()
        .filter(|(p, _)| !in_gravity(p))
        .map(|(p, i)| (*p, if i.from == i.to { vec![i.from] } else { vec![i.from, i.to] }))
        .collect();
    let mut centre = ParamPoint {
        values: intervals.iter().filter(|(p, _)| !in_gravity(p)).map(|(p, i)| (*p, i.mid())).collect(),
    };
    let mut cont = product(&corner_axes);
    if !gravity.is_empty() {
        let (lo, hi) = UncertaintyBox::gravity_range(&gravity);
        let order: Vec<Param> = intervals.iter().map(|(p, _)| *p).collect();
        let merged =
            |base: &ParamPoint, g: Vec<(Param, f64)>| in_order(&order, base.values.iter().copied().chain(g));
        cont = cont
            .iter()
            .flat_map(|c| [lo, hi].map(|m| merged(c, UncertaintyBox::gravity_point(&gravity, m))))
            .collect();
        centre = merged(&centre, UncertaintyBox::gravity_point(&gravity, 0.5 * (lo + hi)));
    }
    if intervals.iter().any(|(_, i)| i.from < i.to) {
        cont.push(centre.clone());
    }
    // With other intervals beside the stiffness, the interior points are left
    // to the box search, which adds whichever is worst: each scenario costs
    // a full evaluation per candidate.
    let paper_k = intervals.len() == 1;
    if let Some((_, ki)) = intervals.iter().find(|(p, _)| *p == Param::K && paper_k) {
        for &k in PAPER_K_VALUES_NM_PER_RAD.iter().filter(|&&k| k > ki.from && k < ki.to) {
            let mut pt = centre.clone();
            for (p, v) in pt.values.iter_mut() {
                if *p == Param::K {
                    *v = k;
                }
            }
            cont.push(pt);
        }
    }
    let mut out = Vec::new();
    for l in product(&lists) {
        for c in &cont {
            let mut pt = c.clone();
            pt.values.extend(l.values.iter().copied());
            out.push(pt);
        }
    }
    out
}

fn nonempty(field: &str, v: Vec<f64>) -> Result<Vec<f64>, PlantError> {
    if v.is_empty() {
        return Err(PlantError::Empty { field: field.into() });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// M·l·cos q0 of a point, with the base plant's values where the point has none.
    fn gravity(bx: &UncertaintyBox, p: &ParamPoint) -> f64 {
        let m = p.get(Param::Mass).unwrap_or(bx.base.mass_kg);
        let l = p.get(Param::Length).unwrap_or(bx.base.l_m);
        let q = p.get(Param::Angle).unwrap_or(0.0);
        m * l * q.cos()
    }

    fn paper_box_with_angle(from: f64, to: f64) -> UncertaintyBox {
        let spec = ModelSetSpec {
            angle_rad: Some(ParamValues::Interval(Interval { from, to })),
            ..ModelSetSpec::paper_box()
        };
        spec.uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default())).unwrap().unwrap()
    }

    #[test]
    fn payload_and_angle_are_one_gravity_axis() {
        // k × M × q0 ∈ [10, 55] × [0.3, 1.2] × [0, 1]: two searched axes,
        // n² points, and the gravity values evenly spaced from
        // 0.3·cos 1 = 0.16209 to 1.2·cos 0 = 1.2 (times l = 0.135 m).
        let bx = paper_box_with_angle(0.0, 1.0);
        assert_eq!(bx.grid_axes(), 2);
        assert!(bx.has_gravity_axis());
        let grid = bx.grid(5);
        assert_eq!(grid.len(), 25);
        assert_eq!(bx.grid_size(5), 25);
        let l = bx.base.l_m;
        let mut g: Vec<f64> = grid.iter().map(|p| gravity(&bx, p) / l).collect();
        g.sort_by(f64::total_cmp);
        g.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let lo = 0.3 * 1f64.cos();
        assert_eq!(g.len(), 5);
        for (i, v) in g.iter().enumerate() {
            let want = lo + (1.2 - lo) * i as f64 / 4.0;
            assert!((v - want).abs() < 1e-12, "gravity value {i}: {v} vs {want}");
        }
        // Every point lies in the box, k takes its 5 grid values.
        for p in &grid {
            let (m, q, k) =
                (p.get(Param::Mass).unwrap(), p.get(Param::Angle).unwrap(), p.get(Param::K).unwrap());
            assert!((0.3..=1.2).contains(&m) && (0.0..=1.0).contains(&q) && (10.0..=55.0).contains(&k));
        }
        // The path: the angle goes to 0 first, then the mass grows, so the
        // light end is (M 0.3, q0 1) and the heavy end (M 1.2, q0 0).
        let ends: Vec<(f64, f64)> = grid
            .iter()
            .filter(|p| p.get(Param::K) == Some(10.0))
            .map(|p| (p.get(Param::Mass).unwrap(), p.get(Param::Angle).unwrap()))
            .collect();
        assert!((ends[0].0 - 0.3).abs() < 1e-12 && (ends[0].1 - 1.0).abs() < 1e-12, "{ends:?}");
        assert!((ends[4].0 - 1.2).abs() < 1e-12 && ends[4].1.abs() < 1e-12, "{ends:?}");
    }

    #[test]
    fn angle_interval_across_zero_reaches_full_gravity() {
        // q0 ∈ [−0.5, 0.8]: cos q0 from cos 0.8 to 1 (at q0 = 0).
        let bx = paper_box_with_angle(-0.5, 0.8);
        let l = bx.base.l_m;
        let g: Vec<f64> = bx.grid(3).iter().map(|p| gravity(&bx, p) / l).collect();
        let (lo, hi) = g.iter().fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        assert!((lo - 0.3 * 0.8f64.cos()).abs() < 1e-12, "{lo}");
        assert!((hi - 1.2).abs() < 1e-12, "{hi}");
    }

    #[test]
    fn one_gravity_interval_keeps_the_product_grid() {
        let spec = ModelSetSpec::paper_box();
        let bx = spec.uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default())).unwrap().unwrap();
        assert_eq!(bx.grid_axes(), 2);
        assert!(!bx.has_gravity_axis());
        let grid = bx.grid(4);
        assert_eq!(grid.len(), 16);
        let masses: Vec<f64> = grid
            .iter()
            .filter(|p| p.get(Param::K) == Some(10.0))
            .map(|p| p.get(Param::Mass).unwrap())
            .collect();
        for (m, want) in masses.iter().zip([0.3, 0.6, 0.9, 1.2]) {
            assert!((m - want).abs() < 1e-12, "{masses:?}");
        }
        assert_eq!(masses.len(), 4);
    }

    #[test]
    fn scenarios_are_the_gravity_axis_ends_and_midpoint() {
        let spec = ModelSetSpec {
            angle_rad: Some(ParamValues::Interval(Interval { from: 0.0, to: 1.0 })),
            ..ModelSetSpec::paper_box()
        };
        let pts = scenario_points(&spec.params().unwrap());
        // Two k corners × two gravity ends, plus the centre (the paper's k
        // values inside the stiffness interval are not added: k is not alone).
        let grav: Vec<f64> =
            pts.iter().map(|p| p.get(Param::Mass).unwrap() * p.get(Param::Angle).unwrap().cos()).collect();
        let lo = 0.3 * 1f64.cos();
        assert!(grav.iter().any(|g| (g - lo).abs() < 1e-12), "{grav:?}");
        assert!(grav.iter().any(|g| (g - 1.2).abs() < 1e-12), "{grav:?}");
        assert!(grav.iter().any(|g| (g - 0.5 * (lo + 1.2)).abs() < 1e-12), "{grav:?}");
        assert_eq!(pts.len(), 5, "{:?}", pts.iter().map(|p| p.label()).collect::<Vec<_>>());
    }

    #[test]
    fn gravity_stiffness_range_of_the_box_by_hand() {
        // Table 1: g = 9.81 m/s², l = 0.135 m. k × M: M·g·l from 0.3·g·l to
        // 1.2·g·l; with q0 ∈ [0, 1] the least is 0.3·g·l·cos 1.
        let gl = 9.81 * 0.135;
        let plain = ModelSetSpec::paper_box()
            .uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default()))
            .unwrap()
            .unwrap();
        let (lo, hi) = plain.gravity_stiffness_range_nm_per_rad();
        assert!((lo - 0.3 * gl).abs() < 1e-12 && (hi - 1.2 * gl).abs() < 1e-12, "{lo} {hi}");
        let (lo, hi) = paper_box_with_angle(0.0, 1.0).gravity_stiffness_range_nm_per_rad();
        assert!((lo - 0.3 * gl * 1f64.cos()).abs() < 1e-12 && (hi - 1.2 * gl).abs() < 1e-12, "{lo} {hi}");
        // A list of angles and the nominal mass 0.6 kg: 0.6·g·l·cos 0.5 to 0.6·g·l.
        let listed =
            ModelSetSpec { angle_rad: Some(ParamValues::List(vec![0.0, 0.5])), ..ModelSetSpec::paper() }
                .uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default()))
                .unwrap()
                .unwrap();
        let (lo, hi) = listed.gravity_stiffness_range_nm_per_rad();
        assert!((lo - 0.6 * gl * 0.5f64.cos()).abs() < 1e-12 && (hi - 0.6 * gl).abs() < 1e-12, "{lo} {hi}");
    }
}
