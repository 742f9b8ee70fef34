//! The nominal plant of a design: the flexible-joint arm, a transfer
//! function, or a parametric transfer function (coefficients that are
//! expressions in named parameters), read from the flat `[plant]` table of a
//! design file.

use crate::family::PlantFamily;
use plant::FlexibleJoint;
use plant::{PlantError, TransferFunction};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A plant given physically (the flexible-joint arm) or as a transfer function.
///
/// In files it is one flat table (`[plant]`) with a `type` key
/// (`"flexible_joint"` or `"transfer_function"`; inferred from `num`/`den`
/// when absent). It is read through [`PlantTable`] so that an unknown key or a
/// wrong type is reported by the file parser at its own line. A transfer
/// function whose coefficients are all numbers, without `[plant.parameters]`
/// and `[plant.disturbance]`, is a [`PlantSpec::TransferFunction`]; any other
/// is a [`PlantSpec::Parametric`] (written back with the same
/// `type = "transfer_function"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", try_from = "PlantTable")]
pub enum PlantSpec {
    /// The flexible-joint arm (eq. 6); omitted fields take Table 1 values.
    FlexibleJoint(FlexibleJoint),
    /// Any SISO plant, coefficients in descending powers of s.
    TransferFunction(TfSpec),
    /// A SISO plant whose coefficients are expressions in named parameters
    /// ([`ParametricSpec`]).
    #[serde(rename = "transfer_function")]
    Parametric(ParametricSpec),
}

/// One coefficient as written: a number or an expression in the plant's
/// parameters (grammar: [`crate::expr`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Coefficient {
    /// A number.
    Number(f64),
    /// An expression, e.g. `"2*k"`.
    Expression(String),
}

/// By hand rather than `untagged`, so that a wrong type is named as what
/// it is ("invalid type: boolean `true`, expected a number or an expression
/// string") instead of serde's "did not match any variant".
impl<'de> Deserialize<'de> for Coefficient {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Coefficient;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an expression string such as \"2*k\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Coefficient, E> {
                Ok(Coefficient::Number(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Coefficient, E> {
                Ok(Coefficient::Number(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Coefficient, E> {
                Ok(Coefficient::Number(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Coefficient, E> {
                Ok(Coefficient::Expression(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

/// Numerator and denominator coefficients as written (numbers or
/// expressions), descending powers of s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TfExprSpec {
    /// Numerator coefficients.
    pub num: Vec<Coefficient>,
    /// Denominator coefficients.
    pub den: Vec<Coefficient>,
}

/// A parametric plant: `num(s; p)/den(s; p)` with the nominal value of each
/// parameter p, and optionally the open-loop transfer function from the
/// disturbance to the output (without it the disturbance enters at the
/// plant input, `Gd = G`). The parameters' units are the plant's own: a
/// parameter's name is what the design file calls it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParametricSpec {
    /// Numerator coefficients.
    pub num: Vec<Coefficient>,
    /// Denominator coefficients.
    pub den: Vec<Coefficient>,
    /// Nominal value of every parameter the expressions use, by name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, f64>,
    /// The disturbance's open-loop transfer function to the output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<TfExprSpec>,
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
    sensors: Option<Vec<plant::ArmSensor>>,
    num: Option<Vec<Coefficient>>,
    den: Option<Vec<Coefficient>>,
    parameters: Option<BTreeMap<String, f64>>,
    disturbance: Option<TfExprSpec>,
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
                if t.parameters.is_some() || t.disturbance.is_some() {
                    return Err(
                        "plant: parameters/disturbance belong to type = \"transfer_function\" (the arm's parameters are its own fields)"
                            .into(),
                    );
                }
                let need = |name: &str, v: Option<f64>| {
                    v.ok_or_else(|| format!("plant.{name}: missing (required for type = \"flexible_joint\")"))
                };
                let arm = FlexibleJoint {
                    ja_kg_m2: need("ja_kg_m2", t.ja_kg_m2)?,
                    jm_kg_m2: need("jm_kg_m2", t.jm_kg_m2)?,
                    g_m_s2: need("g_m_s2", t.g_m_s2)?,
                    l_m: need("l_m", t.l_m)?,
                    mass_kg: need("mass_kg", t.mass_kg)?,
                    k_nm_per_rad: need("k_nm_per_rad", t.k_nm_per_rad)?,
                    link_damping_nms_per_rad: t.link_damping_nms_per_rad.unwrap_or(0.0),
                    motor_damping_nms_per_rad: t.motor_damping_nms_per_rad.unwrap_or(0.0),
                    torque_limit_nm: t.torque_limit_nm,
                    sensors: t.sensors.unwrap_or_else(plant::ArmSensor::link_only),
                };
                // The sensors are checked here, at the file's line; the
                // numbers when the model set is built (naming the model).
                if let Err(PlantError::Invalid { field, message }) = arm.validate() {
                    if field == "sensors" {
                        return Err(format!("plant.sensors: {message}"));
                    }
                }
                Ok(PlantSpec::FlexibleJoint(arm))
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
                    ("sensors", t.sensors.as_ref().map(|_| 0.0)),
                ];
                if let Some((name, _)) = physical.iter().find(|(_, v)| v.is_some()) {
                    return Err(format!(
                        "plant.{name}: belongs to type = \"flexible_joint\", not a transfer function"
                    ));
                }
                let num = t.num.ok_or("plant.num: missing (required for type = \"transfer_function\")")?;
                let den = t.den.ok_or("plant.den: missing (required for type = \"transfer_function\")")?;
                let numbers = |l: &[Coefficient]| -> Option<Vec<f64>> {
                    l.iter()
                        .map(|c| match c {
                            Coefficient::Number(v) => Some(*v),
                            Coefficient::Expression(_) => None,
                        })
                        .collect()
                };
                match (numbers(&num), numbers(&den), &t.parameters, &t.disturbance) {
                    (Some(num), Some(den), None, None) => {
                        Ok(PlantSpec::TransferFunction(TfSpec { num, den }))
                    }
                    _ => Ok(PlantSpec::Parametric(ParametricSpec {
                        num,
                        den,
                        parameters: t.parameters.unwrap_or_default(),
                        disturbance: t.disturbance,
                    })),
                }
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
            PlantSpec::Parametric(p) => {
                let fam = p.family(&BTreeMap::new())?;
                fam.member(&p.nominal_point())?.controlled()?
            }
        };
        Ok(g)
    }
}

impl ParametricSpec {
    /// The parameters' names, in the order the family takes their values
    /// (sorted).
    pub fn names(&self) -> Vec<&str> {
        self.parameters.keys().map(String::as_str).collect()
    }

    /// The nominal values, in [`ParametricSpec::names`]' order.
    pub fn nominal_point(&self) -> Vec<f64> {
        self.parameters.values().copied().collect()
    }

    /// The plant family ([`PlantFamily::parametric`]) over every parameter,
    /// each ranging over `ranges[name]` (lo, hi) or, when absent, fixed at
    /// its nominal value. Errors name the coefficient or the parameter: an
    /// expression that does not parse or uses an undeclared parameter, a
    /// nominal value that is not finite, a range given for a parameter not
    /// declared under `plant.parameters`.
    pub fn family(&self, ranges: &BTreeMap<String, (f64, f64)>) -> Result<PlantFamily, PlantError> {
        for (name, v) in &self.parameters {
            plant::check_finite(&format!("plant.parameters.{name}"), *v)?;
            let mut chars = name.chars();
            let first_ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
            if !first_ok || !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(PlantError::Invalid {
                    field: format!("plant.parameters.{name}"),
                    message: "a parameter's name is a letter or _ followed by letters, digits or _".into(),
                });
            }
            if RESERVED_NAMES.contains(&name.as_str()) {
                return Err(PlantError::Invalid {
                    field: format!("plant.parameters.{name}"),
                    message: format!(
                        "a reserved name (the result file's uncertainty_box uses {}): choose another",
                        RESERVED_NAMES.join(", ")
                    ),
                });
            }
        }
        if let Some(name) = ranges.keys().find(|n| !self.parameters.contains_key(*n)) {
            return Err(PlantError::Invalid {
                field: format!("models.{name}"),
                message: format!(
                    "not a parameter of the plant (declare it with its nominal value under [plant.parameters]; declared: {})",
                    if self.parameters.is_empty() { "none".to_string() } else { self.names().join(", ") }
                ),
            });
        }
        let names = self.names();
        let list = |l: &[Coefficient], field: &str| -> Result<Vec<crate::expr::CoeffExpr>, PlantError> {
            l.iter()
                .enumerate()
                .map(|(i, c)| {
                    let label = format!("{field}[{i}]");
                    Ok(match c {
                        Coefficient::Number(v) => {
                            plant::check_finite(&label, *v)?;
                            crate::expr::CoeffExpr::number(&label, *v, &names)?
                        }
                        Coefficient::Expression(e) => crate::expr::CoeffExpr::parse(&label, e, &names)?,
                    })
                })
                .collect()
        };
        let num = list(&self.num, "plant.num")?;
        let den = list(&self.den, "plant.den")?;
        let dist = match &self.disturbance {
            Some(d) => Some((list(&d.num, "plant.disturbance.num")?, list(&d.den, "plant.disturbance.den")?)),
            None => None,
        };
        let params: Vec<(String, (f64, f64))> = self
            .parameters
            .iter()
            .map(|(n, &v)| (n.clone(), ranges.get(n).copied().unwrap_or((v, v))))
            .collect();
        PlantFamily::parametric(&num, &den, dist.as_ref().map(|(n, d)| (n.as_slice(), d.as_slice())), &params)
    }
}

/// Names a parameter may not take: the keys the result file writes beside
/// the intervals of a parametric uncertainty box.
pub const RESERVED_NAMES: [&str; 3] = ["lists", "nominal", "parametric"];

fn prefix_field(e: PlantError, prefix: &str) -> PlantError {
    PlantError::Invalid { field: prefix.into(), message: e.to_string() }
}
