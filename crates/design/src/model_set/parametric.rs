//! A parametric plant over its uncertainty box: the family of
//! [`ParametricSpec`] with the box's ranges, its members at points of the
//! box, and the family a proof runs on (the varied parameters only).

use super::param::{Param, ParamPoint};
use super::plant_spec::ParametricSpec;
use crate::family::{ExactPlantMember, FamilyParameter, ParameterEntry, PlantFamily, PlantMember, Signal};
use plant::PlantError;
use std::collections::BTreeMap;
use std::sync::Arc;

/// A [`ParametricSpec`] with the range of every parameter the box varies
/// (an interval, or the hull of a list); the others keep their nominal
/// values.
#[derive(Debug, Clone)]
pub struct ParametricPlant {
    /// The plant as written.
    pub spec: ParametricSpec,
    /// The range of each varied parameter, by name: `(lo, hi)`.
    pub ranges: BTreeMap<String, (f64, f64)>,
    family: PlantFamily,
}

impl PartialEq for ParametricPlant {
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec && self.ranges == other.ranges
    }
}

impl ParametricPlant {
    /// The plant `spec` with the varied parameters' ranges `ranges` (every
    /// check of [`ParametricSpec::family`]).
    pub fn new(spec: ParametricSpec, ranges: BTreeMap<String, (f64, f64)>) -> Result<Self, PlantError> {
        let family = spec.family(&ranges)?;
        Ok(ParametricPlant { spec, ranges, family })
    }

    /// How the parameters enter the coefficients.
    pub fn entry(&self) -> ParameterEntry {
        self.family.entry
    }

    /// Why the parameters do not enter multilinearly (None when they do).
    pub fn general_reason(&self) -> Option<&str> {
        self.family.general_reason.as_deref()
    }

    /// Why the box proof does not apply to this box (None when it does):
    /// the varied parameters do not enter multilinearly (or the degree
    /// changes in the box), or more of them vary than the proof takes
    /// ([`crate::box_certify::MAX_INTERVAL_PARAMETERS`]: its cost grows as
    /// 2ⁿ vertices per sub-box).
    pub fn proof_obstacle(&self) -> Option<String> {
        if let Some(r) = self.general_reason() {
            return Some(format!("the parameters do not enter multilinearly ({r})"));
        }
        let varied = self.ranges.values().filter(|(a, b)| a < b).count();
        let max = crate::box_certify::MAX_INTERVAL_PARAMETERS;
        (varied > max).then(|| {
            format!("{varied} parameters vary; at most {max} can be proved over the box (the cost grows as 2^n per sub-box)")
        })
    }

    /// Every parameter's value at `point` (the nominal value of those it
    /// does not give), in the family's order; with their names.
    pub fn values_at(&self, point: &ParamPoint) -> Vec<(String, f64)> {
        self.spec
            .parameters
            .iter()
            .map(|(n, &v)| (n.clone(), point.get(Param::named(n)).unwrap_or(v)))
            .collect()
    }

    /// The member at `point`.
    pub fn member_at(&self, point: &ParamPoint) -> Result<PlantMember, PlantError> {
        let v: Vec<f64> = self.values_at(point).into_iter().map(|(_, v)| v).collect();
        self.family.member(&v)
    }

    /// The family over the varied parameters only (in name order), the
    /// others fixed at their nominal values: what the box proof runs on.
    pub fn proof_family(&self) -> PlantFamily {
        let full = self.family.clone();
        let slots: Vec<Option<usize>> = {
            let mut j = 0;
            self.spec
                .parameters
                .keys()
                .map(|n| {
                    self.ranges.contains_key(n).then(|| {
                        j += 1;
                        j - 1
                    })
                })
                .collect()
        };
        let nominal = self.spec.nominal_point();
        let expand = move |p: &[f64]| -> Vec<f64> {
            slots.iter().zip(&nominal).map(|(s, &v)| s.map_or(v, |j| p[j])).collect()
        };
        let parameters: Vec<FamilyParameter> =
            self.ranges.iter().map(|(n, &range)| FamilyParameter { name: n.clone(), range }).collect();
        let (fm, fe) = (full.clone(), full.clone());
        let xm = Arc::new(expand);
        let xe = xm.clone();
        let mut fam = PlantFamily::new(
            Signal::new("plant input u", ""),
            vec![Signal::new("plant output y", "")],
            parameters,
            if self.ranges.is_empty() { ParameterEntry::Fixed } else { full.entry },
            Arc::new(move |p: &[f64]| fm.member(&xm(p))),
            Arc::new(move |p: &[f64]| -> Result<ExactPlantMember, PlantError> { fe.exact_member(&xe(p)) }),
        );
        fam.general_reason = full.general_reason.clone();
        fam
    }
}
