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
//!
//! A parametric transfer-function plant ([`PlantSpec::Parametric`]) varies
//! its own named parameters the same way: `k = { from = 0.5, to = 2 }` or
//! `k = [0.5, 1, 2]` under `[models]`, each declared with its nominal value
//! under `[plant.parameters]`; its scenarios are the corners and the centre
//! of its intervals times every listed value, and its box is every interval
//! continuously times every list value.

use crate::family::PlantMember;
use plant::FlexibleJoint;
use plant::{PlantError, TransferFunction};
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

mod param;
mod parametric;
mod plant_spec;
mod uncertainty_box;

pub use param::ParamPoint;
pub use param::{Interval, Param, ParamValues, Range};
pub use parametric::ParametricPlant;
pub use plant_spec::{Coefficient, ParametricSpec, PlantSpec, PlantTable, TfExprSpec, TfSpec};
pub use uncertainty_box::{BoxDim, BoxPlant, UncertaintyBox};

use uncertainty_box::{gravity_axis, in_order, product};

/// The paper's stiffness values, N·m/rad (Tables 1–2 and the MATLAB listing).
pub const PAPER_K_VALUES_NM_PER_RAD: [f64; 6] = [10.0, 20.0, 25.0, 31.0, 33.0, 55.0];

/// Most models a set may expand to (memory and time grow linearly with it).
pub const MAX_MODELS: usize = 100_000;

/// Parameter variations of the flexible-joint plant or of a parametric
/// plant (lists and intervals, see the module doc), and/or extra plants given
/// as transfer functions.
///
/// Read from a `[models]` table: the arm's fields below by name, and any
/// other key as a parametric plant's parameter ([`ModelSetSpec::named`]),
/// which [`ModelSetSpec::params`] checks against the plant (an unknown key
/// for the arm is refused there, naming it and the fields it may be).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct ModelSetSpec {
    /// Joint stiffness values or interval, N·m/rad.
    pub k_nm_per_rad: Option<ParamValues>,
    /// Joint stiffness as a grid, N·m/rad (instead of `k_nm_per_rad`).
    pub k_range: Option<Range>,
    /// Link mass values or interval, kg.
    pub mass_kg: Option<ParamValues>,
    /// Operating angle q0 values or interval, rad (gravity stiffness M·g·l·cos q0; |q0| ≤ π/2).
    pub angle_rad: Option<ParamValues>,
    /// Centre-of-gravity distance values or interval, m.
    pub l_m: Option<ParamValues>,
    /// Link viscous damping values or interval, N·m·s/rad.
    pub link_damping_nms_per_rad: Option<ParamValues>,
    /// Motor viscous damping values or interval, N·m·s/rad.
    pub motor_damping_nms_per_rad: Option<ParamValues>,
    /// Extra plants as transfer functions.
    pub plants: Vec<TfSpec>,
    /// Values or interval of each named parameter of a parametric plant,
    /// in the plant's units.
    #[serde(flatten)]
    pub named: BTreeMap<String, ParamValues>,
}

/// The keys of `[models]` other than a parametric plant's parameters.
const MODEL_FIELDS: [&str; 8] = [
    "k_nm_per_rad",
    "k_range",
    "mass_kg",
    "angle_rad",
    "l_m",
    "link_damping_nms_per_rad",
    "motor_damping_nms_per_rad",
    "plants",
];

impl<'de> Deserialize<'de> for ModelSetSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ModelSetSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table of parameter variations")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ModelSetSpec, A::Error> {
                // A key given twice is refused by the file's own parser.
                let mut m = ModelSetSpec::default();
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "k_nm_per_rad" => m.k_nm_per_rad = Some(map.next_value()?),
                        "k_range" => m.k_range = Some(map.next_value()?),
                        "mass_kg" => m.mass_kg = Some(map.next_value()?),
                        "angle_rad" => m.angle_rad = Some(map.next_value()?),
                        "l_m" => m.l_m = Some(map.next_value()?),
                        "link_damping_nms_per_rad" => m.link_damping_nms_per_rad = Some(map.next_value()?),
                        "motor_damping_nms_per_rad" => m.motor_damping_nms_per_rad = Some(map.next_value()?),
                        "plants" => m.plants = map.next_value()?,
                        _ => {
                            let v = map.next_value()?;
                            m.named.insert(key, v);
                        }
                    }
                }
                Ok(m)
            }
        }
        d.deserialize_map(V)
    }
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
    /// Every parameter's value, by name (parametric models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<BTreeMap<String, f64>>,
    /// Its transfer function from the control input to the output.
    #[serde(skip)]
    pub tf: TransferFunction,
    /// The plant as a family member: `tf` and the disturbance's path.
    #[serde(skip)]
    pub member: PlantMember,
    /// Where in the box it lies (models of a box; None for extra plants).
    #[serde(skip)]
    pub point: Option<ParamPoint>,
}

impl Model {
    /// A fixed plant `tf` labelled `label`, the disturbance at its input.
    fn fixed(label: String, tf: TransferFunction) -> Model {
        Model {
            label,
            k: None,
            physical: None,
            operating_angle_rad: None,
            parameters: None,
            member: PlantMember::input_disturbance(&tf),
            tf,
            point: None,
        }
    }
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
        !self.named.is_empty()
            || self.k_nm_per_rad.is_some()
            || self.k_range.is_some()
            || self.mass_kg.is_some()
            || self.angle_rad.is_some()
            || self.l_m.is_some()
            || self.link_damping_nms_per_rad.is_some()
            || self.motor_damping_nms_per_rad.is_some()
    }

    /// Every varied parameter with its file values, validated: the arm's
    /// fields for a flexible-joint `plant`, the named parameters for a
    /// parametric one (each declared by the plant); a key that is not the
    /// plant's is refused, naming it.
    pub fn params(&self, plant: &PlantSpec) -> Result<Vec<(Param, ParamValues)>, PlantError> {
        if let PlantSpec::Parametric(spec) = plant {
            let arm_field = Param::ARM
                .iter()
                .filter(|p| self.arm_values(**p).is_some() && !spec.parameters.contains_key(p.field()))
                .map(|p| p.field())
                .chain(self.k_range.as_ref().map(|_| "k_range"))
                .next();
            if let Some(f) = arm_field {
                return Err(PlantError::Invalid {
                    field: format!("models.{f}"),
                    message: "a flexible-joint parameter, but the plant is a parametric transfer function (vary its parameters by name)".into(),
                });
            }
        } else if let Some(name) = self.named.keys().next() {
            return Err(PlantError::Invalid {
                field: format!("models.{name}"),
                message: format!(
                    "unknown key (expected one of {}; a named parameter needs a transfer_function plant that declares it under [plant.parameters])",
                    MODEL_FIELDS.join(", ")
                ),
            });
        }
        let mut out = self.arm_params()?;
        if let PlantSpec::Parametric(spec) = plant {
            // An arm field that names one of the plant's parameters is that parameter.
            out = out.into_iter().map(|(p, v)| (Param::named(p.field()), v)).collect();
            for (name, v) in &self.named {
                if !spec.parameters.contains_key(name) {
                    return Err(PlantError::Invalid {
                        field: format!("models.{name}"),
                        message: format!(
                            "not a parameter of the plant (declare it with its nominal value under [plant.parameters]; declared: {})",
                            if spec.parameters.is_empty() { "none".to_string() } else { spec.names().join(", ") }
                        ),
                    });
                }
                let field = format!("models.{name}");
                validate_values(&field, v)?;
                out.push((Param::named(name), v.clone()));
            }
        }
        Ok(out)
    }

    fn arm_values(&self, p: Param) -> Option<&ParamValues> {
        match p {
            Param::K => self.k_nm_per_rad.as_ref(),
            Param::Mass => self.mass_kg.as_ref(),
            Param::Angle => self.angle_rad.as_ref(),
            Param::Length => self.l_m.as_ref(),
            Param::LinkDamping => self.link_damping_nms_per_rad.as_ref(),
            Param::MotorDamping => self.motor_damping_nms_per_rad.as_ref(),
            Param::Named(n) => self.named.get(n),
        }
    }

    /// The arm's varied parameters with their file values, validated.
    fn arm_params(&self) -> Result<Vec<(Param, ParamValues)>, PlantError> {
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
            validate_values(&field, v)?;
            if p == Param::Angle {
                let ends: Vec<f64> = match v {
                    ParamValues::List(l) => l.clone(),
                    ParamValues::Interval(i) => vec![i.from, i.to],
                };
                if let Some(bad) = ends.iter().find(|q| q.abs() > std::f64::consts::FRAC_PI_2) {
                    return Err(PlantError::Invalid {
                        field,
                        message: format!("value {bad} is invalid (|q0| must be at most π/2 rad)"),
                    });
                }
            }
            out.push((p, v.clone()));
        }
        Ok(out)
    }

    /// The uncertainty box of a flexible-joint or parametric plant (None
    /// for a fixed transfer-function plant, which has no parameters).
    pub fn uncertainty_box(&self, nominal: &PlantSpec) -> Result<Option<UncertaintyBox>, PlantError> {
        let mut dims = Vec::new();
        let mut lists = Vec::new();
        let base = match nominal {
            PlantSpec::FlexibleJoint(base) => BoxPlant::Arm(base.clone()),
            PlantSpec::Parametric(spec) => BoxPlant::Parametric(Arc::new(self.parametric_plant(spec)?)),
            PlantSpec::TransferFunction(_) => return Ok(None),
        };
        for (p, v) in self.params(nominal)? {
            match v {
                ParamValues::Interval(i) => dims.push(BoxDim { param: p, interval: i }),
                ParamValues::List(l) => lists.push((p, l)),
            }
        }
        Ok(Some(UncertaintyBox { base, dims, lists }))
    }

    /// The parametric plant `spec` with the ranges of this model set: each
    /// interval, and the hull of each list.
    fn parametric_plant(&self, spec: &ParametricSpec) -> Result<ParametricPlant, PlantError> {
        let plant = PlantSpec::Parametric(spec.clone());
        let mut ranges = BTreeMap::new();
        for (p, v) in self.params(&plant)? {
            let r = match v {
                ParamValues::Interval(i) => (i.from, i.to),
                ParamValues::List(l) => {
                    l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)))
                }
            };
            ranges.insert(p.field().to_string(), r);
        }
        ParametricPlant::new(spec.clone(), ranges)
    }

    /// The design scenarios (module doc) around the nominal plant, with the
    /// point of each in the box. With no variation, the nominal plant alone.
    pub fn expand(&self, nominal: &PlantSpec) -> Result<Vec<Model>, PlantError> {
        let mut out = Vec::new();
        match nominal {
            PlantSpec::FlexibleJoint(base) => {
                base.validate()?;
                let points = scenario_points(&self.params(nominal)?);
                at_most_max_models(points.len())?;
                let only_k = points.iter().all(|p| p.values.len() == 1 && p.values[0].0 == Param::K);
                let bx = UncertaintyBox { base: BoxPlant::Arm(base.clone()), dims: vec![], lists: vec![] };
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
            PlantSpec::Parametric(spec) => {
                let pp = self.parametric_plant(spec)?;
                let points = scenario_points(&self.params(nominal)?);
                at_most_max_models(points.len())?;
                let bx =
                    UncertaintyBox { base: BoxPlant::Parametric(Arc::new(pp)), dims: vec![], lists: vec![] };
                for pt in &points {
                    out.push(bx.model_at(pt).map_err(|e| PlantError::Invalid {
                        field: "models".into(),
                        message: format!("model {}: {e}", pt.label()),
                    })?);
                }
            }
            PlantSpec::TransferFunction(_) => {
                if self.varied() {
                    // Names the first key: an arm field or an unknown one.
                    self.params(nominal)?;
                    return Err(PlantError::Invalid {
                        field: "models".into(),
                        message: "physical parameter variations need a flexible_joint plant; list extra plants under models.plants".into(),
                    });
                }
                out.push(Model::fixed("nominal".into(), nominal.transfer_function()?));
            }
        }
        for (i, p) in self.plants.iter().enumerate() {
            let tf = PlantSpec::TransferFunction(p.clone()).transfer_function().map_err(|e| {
                PlantError::Invalid { field: format!("models.plants[{i}]"), message: e.to_string() }
            })?;
            out.push(Model::fixed(format!("plant {}", i + 1), tf));
        }
        Ok(out)
    }
}

/// A model set of `n` models is refused above [`MAX_MODELS`].
fn at_most_max_models(n: usize) -> Result<(), PlantError> {
    if n > MAX_MODELS {
        return Err(PlantError::Invalid {
            field: "models".into(),
            message: format!(
                "the model set has {n} models; at most {MAX_MODELS} are accepted (use intervals for a continuous range)"
            ),
        });
    }
    Ok(())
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

/// A list must be non-empty and finite, an interval finite and ordered.
fn validate_values(field: &str, v: &ParamValues) -> Result<(), PlantError> {
    match v {
        ParamValues::List(l) => {
            nonempty(field, l.clone())?;
            if let Some(bad) = l.iter().find(|x| !x.is_finite()) {
                return Err(PlantError::Invalid {
                    field: field.into(),
                    message: format!("value {bad} is invalid (must be finite)"),
                });
            }
            Ok(())
        }
        ParamValues::Interval(i) => i.validate(field),
    }
}

fn nonempty(field: &str, v: Vec<f64>) -> Result<Vec<f64>, PlantError> {
    if v.is_empty() {
        return Err(PlantError::Empty { field: field.into() });
    }
    Ok(v)
}

#[cfg(test)]
mod tests;
