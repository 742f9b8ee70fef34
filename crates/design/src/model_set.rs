//! The model set a design must hold for: a nominal plant and the parameter
//! variations around it (by default the paper's six joint stiffnesses).

use plant::flexible_joint::FlexibleJoint;
use plant::{PlantError, TransferFunction};
use serde::{Deserialize, Serialize};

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

impl Range {
    fn values(&self, field: &str) -> Result<Vec<f64>, PlantError> {
        if !(self.from.is_finite() && self.to.is_finite()) || self.points == 0 || self.points > 100_000 {
            return Err(PlantError::Invalid {
                field: field.into(),
                message: format!(
                    "range from {} to {} with {} points is invalid (finite ends, 1–100000 points)",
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

/// Parameter variations of the flexible-joint plant (Cartesian product of all
/// given lists), and/or extra plants given as transfer functions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSetSpec {
    /// Joint stiffness values, N·m/rad.
    pub k_nm_per_rad: Option<Vec<f64>>,
    /// Joint stiffness as a range, N·m/rad (instead of a list).
    pub k_range: Option<Range>,
    /// Link mass values, kg.
    pub mass_kg: Option<Vec<f64>>,
    /// Centre-of-gravity distance values, m.
    pub l_m: Option<Vec<f64>>,
    /// Link viscous damping values, N·m·s/rad.
    pub link_damping_nms_per_rad: Option<Vec<f64>>,
    /// Extra plants as transfer functions.
    pub plants: Vec<TfSpec>,
}

/// One model of the set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Model {
    /// Short label, e.g. "k=31".
    pub label: String,
    /// Stiffness of a flexible-joint model, N·m/rad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// The physical parameters, for flexible-joint models.
    #[serde(skip)]
    pub physical: Option<FlexibleJoint>,
    /// Its transfer function.
    #[serde(skip)]
    pub tf: TransferFunction,
}

impl ModelSetSpec {
    /// The paper's robust set: k ∈ {10, 20, 25, 31, 33, 55} N·m/rad.
    pub fn paper() -> Self {
        ModelSetSpec { k_nm_per_rad: Some(PAPER_K_VALUES_NM_PER_RAD.to_vec()), ..Default::default() }
    }

    /// Expand around the nominal plant. With no variation, the set is the nominal plant alone.
    pub fn expand(&self, nominal: &PlantSpec) -> Result<Vec<Model>, PlantError> {
        let mut out = Vec::new();
        let varied = self.k_nm_per_rad.is_some()
            || self.k_range.is_some()
            || self.mass_kg.is_some()
            || self.l_m.is_some()
            || self.link_damping_nms_per_rad.is_some();
        match nominal {
            PlantSpec::FlexibleJoint(base) => {
                if self.k_nm_per_rad.is_some() && self.k_range.is_some() {
                    return Err(PlantError::Invalid {
                        field: "models".into(),
                        message: "give k_nm_per_rad or k_range, not both".into(),
                    });
                }
                let ks = match (&self.k_nm_per_rad, &self.k_range) {
                    (Some(v), _) => nonempty("models.k_nm_per_rad", v.clone())?,
                    (_, Some(r)) => r.values("models.k_range")?,
                    _ => vec![base.k_nm_per_rad],
                };
                let ms = nonempty("models.mass_kg", self.mass_kg.clone().unwrap_or(vec![base.mass_kg]))?;
                let ls = nonempty("models.l_m", self.l_m.clone().unwrap_or(vec![base.l_m]))?;
                let bs = nonempty(
                    "models.link_damping_nms_per_rad",
                    self.link_damping_nms_per_rad.clone().unwrap_or(vec![base.link_damping_nms_per_rad]),
                )?;
                for &k in &ks {
                    for &m in &ms {
                        for &l in &ls {
                            for &b in &bs {
                                let fj = FlexibleJoint {
                                    k_nm_per_rad: k,
                                    mass_kg: m,
                                    l_m: l,
                                    link_damping_nms_per_rad: b,
                                    ..base.clone()
                                };
                                let mut label = format!("k={}", plant::tf::fmt_g(k));
                                if ms.len() > 1 {
                                    label += &format!(" M={}", plant::tf::fmt_g(m));
                                }
                                if ls.len() > 1 {
                                    label += &format!(" l={}", plant::tf::fmt_g(l));
                                }
                                if bs.len() > 1 {
                                    label += &format!(" b={}", plant::tf::fmt_g(b));
                                }
                                let tf = fj.transfer_function()?;
                                out.push(Model { label, k: Some(k), physical: Some(fj), tf });
                            }
                        }
                    }
                }
            }
            PlantSpec::TransferFunction(_) => {
                if varied {
                    return Err(PlantError::Invalid {
                        field: "models".into(),
                        message: "physical parameter variations need a flexible_joint plant; list extra plants under models.plants".into(),
                    });
                }
                out.push(Model {
                    label: "nominal".into(),
                    k: None,
                    physical: None,
                    tf: nominal.transfer_function()?,
                });
            }
        }
        for (i, p) in self.plants.iter().enumerate() {
            let tf = PlantSpec::TransferFunction(p.clone()).transfer_function().map_err(|e| {
                PlantError::Invalid { field: format!("models.plants[{i}]"), message: e.to_string() }
            })?;
            out.push(Model { label: format!("plant {}", i + 1), k: None, physical: None, tf });
        }
        Ok(out)
    }
}

fn nonempty(field: &str, v: Vec<f64>) -> Result<Vec<f64>, PlantError> {
    if v.is_empty() {
        return Err(PlantError::Empty { field: field.into() });
    }
    Ok(v)
}
