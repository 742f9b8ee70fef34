//! The design file (TOML in `designs/`): plant, model set, requirements and
//! design settings. Unknown keys are rejected so a typo never goes unnoticed.

use crate::box_search::BoxSearchSettings;
use crate::model_set::{ModelSetSpec, PlantSpec};
use crate::optimize::SearchSettings;
use crate::spec::{Objective, Requirements};
use serde::{Deserialize, Serialize};

/// A whole design problem as written in a design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignFile {
    /// The nominal plant (default: the paper's arm, Table 1).
    #[serde(default)]
    pub plant: PlantSpec,
    /// Variations the design must hold for (default: the nominal plant alone).
    #[serde(default)]
    pub models: ModelSetSpec,
    /// Requirements on every model (default: stable, GM ≥ 20 dB, PM ≥ 40°, zero steady-state error).
    #[serde(default)]
    pub requirements: Requirements,
    /// Structure, objective and optimizer settings.
    #[serde(default)]
    pub design: DesignSettings,
}

/// Structure, objective and optimizer settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DesignSettings {
    /// Compensator structure name, e.g. "pid2" or "pid2+notch".
    pub structure: String,
    /// What to minimize, worst case over the model set.
    pub objective: Objective,
    /// Run the convex (clarabel) PID path first and use it as a warm start
    /// (only for structures starting with a `pid2` part).
    pub convex_warm_start: bool,
    /// Particle swarm + Nelder–Mead settings.
    pub search: SearchSettings,
    /// How the uncertainty box is searched and checked.
    pub box_search: BoxSearchSettings,
}

impl Default for DesignSettings {
    fn default() -> Self {
        DesignSettings {
            structure: "pid2z".into(),
            objective: Objective::SettlingTime,
            convex_warm_start: true,
            search: SearchSettings::default(),
            box_search: BoxSearchSettings::default(),
        }
    }
}

impl DesignFile {
    /// The default problem: the paper's arm over its real uncertainty, the
    /// continuous box k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg, with the
    /// robustness requirements of [`Requirements::paper_robust`] (the same as
    /// `designs/paper-robust.toml`).
    pub fn paper_robust() -> Self {
        let arm = plant::FlexibleJoint { torque_limit_nm: Some(2.0), ..Default::default() };
        DesignFile {
            plant: PlantSpec::FlexibleJoint(arm),
            models: ModelSetSpec::paper_box(),
            requirements: Requirements::paper_robust(),
            design: DesignSettings::default(),
        }
    }

    /// The paper's six stiffness values at the nominal payload, GM/PM only
    /// (`designs/paper-six-k.toml`): certified on six points, not on a range.
    pub fn paper_six_k() -> Self {
        DesignFile {
            plant: PlantSpec::default(),
            models: ModelSetSpec::paper(),
            requirements: Requirements::default(),
            design: DesignSettings::default(),
        }
    }
}
