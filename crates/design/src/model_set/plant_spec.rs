//! The nominal plant of a design: the flexible-joint arm or a transfer
//! function, read from the flat `[plant]` table of a design file.

use plant::FlexibleJoint;
use plant::{PlantError, TransferFunction};
use serde::{Deserialize, Serialize};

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
