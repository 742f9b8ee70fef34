//! The varied parameters of the flexible-joint arm and their values in a
//! design file: a list, a linearly spaced range, or an interval.

use super::MAX_MODELS;
use plant::FlexibleJoint;
use plant::PlantError;
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;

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

impl Range {
    pub(super) fn values(&self, field: &str) -> Result<Vec<f64>, PlantError> {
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

    pub(super) fn validate(&self, field: &str) -> Result<(), PlantError> {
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

/// A parameter that a model set may vary: one of the flexible-joint arm's,
/// or a named parameter of a parametric transfer-function plant.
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
    /// A parameter of a parametric plant, by its name in the design file
    /// (its unit is the plant's; see [`Param::named`]).
    Named(&'static str),
}

/// The names of parametric-plant parameters, each stored once for the life
/// of the process so that [`Param`] stays `Copy` (a design file declares a
/// handful; the same name read again reuses its entry).
static NAMES: std::sync::Mutex<Vec<&'static str>> = std::sync::Mutex::new(Vec::new());

impl Param {
    /// The parameter of a parametric plant named `name`.
    pub fn named(name: &str) -> Param {
        let mut names = NAMES.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = names.iter().find(|n| **n == name) {
            return Param::Named(n);
        }
        let n: &'static str = Box::leak(name.to_string().into_boxed_str());
        names.push(n);
        Param::Named(n)
    }

    /// The arm's parameters, in the order a model set lists them.
    pub const ARM: [Param; 6] =
        [Param::K, Param::Mass, Param::Angle, Param::Length, Param::LinkDamping, Param::MotorDamping];

    /// Field name in files and results (with its unit suffix; a named
    /// parameter's own name).
    pub fn field(self) -> &'static str {
        match self {
            Param::Named(n) => n,
            Param::K => "k_nm_per_rad",
            Param::Mass => "mass_kg",
            Param::Angle => "angle_rad",
            Param::Length => "l_m",
            Param::LinkDamping => "link_damping_nms_per_rad",
            Param::MotorDamping => "motor_damping_nms_per_rad",
        }
    }

    /// Unit of its values ("" for a parametric plant's parameter: the
    /// plant's own).
    pub fn unit(self) -> &'static str {
        match self {
            Param::Named(_) => "",
            Param::K => "N·m/rad",
            Param::Mass => "kg",
            Param::Angle => "rad",
            Param::Length => "m",
            Param::LinkDamping | Param::MotorDamping => "N·m·s/rad",
        }
    }

    /// Short symbol for labels.
    pub fn symbol(self) -> &'static str {
        match self {
            Param::Named(n) => n,
            Param::K => "k",
            Param::Mass => "M",
            Param::Angle => "q0",
            Param::Length => "l",
            Param::LinkDamping => "bl",
            Param::MotorDamping => "bm",
        }
    }

    /// The value of this parameter in an arm model (`angle`: its operating
    /// angle, rad); None for a named parameter, which the arm does not have.
    pub fn get(self, fj: &FlexibleJoint, angle: f64) -> Option<f64> {
        Some(match self {
            Param::Named(_) => return None,
            Param::K => fj.k_nm_per_rad,
            Param::Mass => fj.mass_kg,
            Param::Angle => angle,
            Param::Length => fj.l_m,
            Param::LinkDamping => fj.link_damping_nms_per_rad,
            Param::MotorDamping => fj.motor_damping_nms_per_rad,
        })
    }

    /// True for the parameters that enter the linear model only through the
    /// gravity stiffness M·g·l·cos q0 (module doc).
    pub fn is_gravity(self) -> bool {
        matches!(self, Param::Mass | Param::Length | Param::Angle)
    }

    /// This parameter's factor of M·l·cos q0 over an interval: (least, largest).
    pub(super) fn gravity_factor_range(self, i: Interval) -> (f64, f64) {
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
    pub(super) fn value_at_gravity_factor(self, i: Interval, f: f64) -> f64 {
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

    /// Set this parameter in an arm model; a named parameter is not the
    /// arm's (refused, naming it).
    pub(super) fn set(self, fj: &mut FlexibleJoint, angle: &mut f64, v: f64) -> Result<(), PlantError> {
        match self {
            Param::Named(n) => {
                return Err(PlantError::Invalid {
                    field: format!("models.{n}"),
                    message: "not a parameter of the flexible-joint arm".into(),
                })
            }
            Param::K => fj.k_nm_per_rad = v,
            Param::Mass => fj.mass_kg = v,
            Param::Angle => *angle = v,
            Param::Length => fj.l_m = v,
            Param::LinkDamping => fj.link_damping_nms_per_rad = v,
            Param::MotorDamping => fj.motor_damping_nms_per_rad = v,
        }
        Ok(())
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
