//! What the page works on: a design result (read from a file, or the
//! evaluation of a design file's structure at its starting point), its
//! structure with the parameters' search bounds, its models and its box; and
//! the result of the same design with the controller at other parameter values.

use design::controller::Controller;
use design::model_set::UncertaintyBox;
use design::result_file::{parameter_section, ControllerCoefficients, ResultFile};
use design::structure::{structure_from_name, ParamSpec, Structure};
use design::DesignFile;
use report::arm::PhysicalModel;
use report::compare::Compared;
use serde::Serialize;

/// Where the page's controller came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// A result file.
    Result,
    /// The design file's structure at its starting point (no design run yet).
    StartingPoint,
    /// A design run from the page.
    Design,
}

/// The loaded design.
#[derive(Debug)]
pub struct Workbench {
    /// What was loaded, for the page's title (a file name).
    pub source: String,
    /// The design file, when one was given: the design runs from it, and a
    /// downloaded result is re-certified by its settings.
    pub design_file: Option<DesignFile>,
    /// The result the page shows, its controller at [`Workbench::values`].
    pub result: ResultFile,
    /// The result's structure, its bounds placed as a design places them
    /// (None: a controller given as coefficients, with nothing to tune).
    pub structure: Option<Box<dyn Structure>>,
    /// The structure's parameters (empty without one).
    pub parameters: Vec<ParamSpec>,
    /// The parameter values of [`Workbench::result`], in the order of
    /// [`Workbench::parameters`].
    pub values: Vec<f64>,
    /// The continuous uncertainty box, when the result has one.
    pub uncertainty_box: Option<UncertaintyBox>,
    /// The result's models (its scenarios), in file order.
    pub models: Vec<Compared>,
    /// Each model's physical arm, for the nonlinear runs.
    pub physical: Vec<Option<PhysicalModel>>,
    /// Where the controller came from.
    pub origin: Origin,
    /// The result's JSON text as loaded.
    pub text: String,
}

impl Workbench {
    /// The workbench of the result file `text`, named `source` (its
    /// parameters must give its coefficients, as every command requires),
    /// with the design file it was made from when known.
    pub fn from_result(
        source: &str,
        text: &str,
        design_file: Option<DesignFile>,
        origin: Origin,
    ) -> Result<Workbench, String> {
        let result = ResultFile::from_json(text).map_err(|e| format!("{source}: {e}"))?;
        export::consistency::check_parameters(&result).map_err(|e| format!("{source}: {e}"))?;
        if let Some(file) = &design_file {
            same_design(file, &result).map_err(|e| format!("{source}: {e}"))?;
        }
        let models = report::compare::result_models(&result).map_err(|e| format!("{source}: {e}"))?;
        let first = models.first().ok_or_else(|| format!("{source}: models: the result has no model"))?;
        let uncertainty_box = result.uncertainty_box().map_err(|e| format!("{source}: {e}"))?;
        let uncertainty_box = uncertainty_box.filter(|b| b.is_continuous());
        // The structure with the bounds a design of this plant searches; its
        // values as the result stores them.
        let stored = result.stored_parameters().map_err(|e| format!("{source}: {e}"))?;
        let (structure, values) = match stored {
            Some(s) => {
                let g = first.member.controlled().map_err(|e| format!("{source}: models[0]: {e}"))?;
                let scale =
                    design::design::bounds_scale(&result.plant, &g).map_err(|e| format!("{source}: {e}"))?;
                let st =
                    structure_from_name(&result.structure, &scale).map_err(|e| format!("{source}: {e}"))?;
                (Some(st), s.values)
            }
            None => (None, Vec::new()),
        };
        let parameters = structure.as_ref().map(|s| s.params()).unwrap_or_default();
        Ok(Workbench {
            source: source.to_string(),
            design_file,
            physical: report::physical_from_json(text),
            result,
            structure,
            parameters,
            values,
            uncertainty_box,
            models,
            origin,
            text: text.to_string(),
        })
    }

    /// The workbench of a design file, before any design: its structure at
    /// the starting point of the search, evaluated like `flexloop evaluate`.
    pub fn from_design(source: &str, file: DesignFile) -> Result<Workbench, String> {
        let named = starting_point(&file)?;
        let result = design::evaluate_structure(&file, &file.design.structure, &named)
            .map_err(|e| format!("{source}: {e}"))?;
        let text = serde_json::to_string(&result).map_err(|e| e.to_string())?;
        Workbench::from_result(source, &text, Some(file), Origin::StartingPoint)
    }

    /// The controller at `values` (one per parameter, finite) and the result
    /// with it in place of the loaded one: its coefficients and parameters
    /// replaced, everything else (plant, models, box, requirements) as loaded.
    /// The error names the parameter.
    pub fn at(&self, values: &[f64]) -> Result<(Controller, ResultFile), String> {
        let Some(st) = &self.structure else {
            if !values.is_empty() {
                return Err(format!(
                    "values: the controller was given as coefficients ({}): it has no parameters to set",
                    self.result.structure
                ));
            }
            let c = self.result.controller().map_err(|e| e.to_string())?;
            return Ok((c, self.result.clone()));
        };
        if values.len() != self.parameters.len() {
            return Err(format!(
                "values: {} given, {} has {} parameters ({})",
                values.len(),
                st.name(),
                self.parameters.len(),
                self.parameters.iter().map(|p| p.symbol.as_str()).collect::<Vec<_>>().join(", ")
            ));
        }
        for (p, &v) in self.parameters.iter().zip(values) {
            if !v.is_finite() {
                return Err(format!("parameter {}: value {v} is not a finite number", p.symbol));
            }
        }
        let c = st.controller(values).map_err(|e| format!("parameters: {e}"))?;
        let mut result = self.result.clone();
        result.controller = ControllerCoefficients::of(st.name(), &c);
        result.parameters = parameter_section(
            st.as_ref(),
            values,
            matches!(result.plant, design::model_set::PlantSpec::FlexibleJoint(_)),
        );
        Ok((c, result))
    }
}

impl Workbench {
    /// Each parameter's unit, the plant's physical one for the arm (Kd in
    /// N·m·s/rad rather than the generic s), by the rule a result file's
    /// parameters are written with ([`design::structure::parameter_unit`]).
    pub fn units(&self) -> Vec<String> {
        let arm = matches!(self.result.plant, design::model_set::PlantSpec::FlexibleJoint(_));
        self.parameters.iter().map(|p| design::structure::parameter_unit(&p.symbol, p.unit, arm)).collect()
    }
}

/// Whether `file` is the design `result` was made from: the same plant,
/// requirements, objective, uncertainty box and structure (a result the page
/// re-certifies or re-designs from another file would mix two designs). The
/// error names the first section that differs.
fn same_design(file: &DesignFile, result: &ResultFile) -> Result<(), String> {
    // Compared by their JSON form (the sections have no `PartialEq`).
    fn json<T: serde::Serialize>(v: &T) -> serde_json::Value {
        serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
    }
    let file_box = file.models.uncertainty_box(&file.plant).map_err(|e| format!("the design file: {e}"))?;
    let result_box = result.uncertainty_box().map_err(|e| e.to_string())?;
    // A result writes the continuous box only.
    let (file_box, result_box) =
        (file_box.filter(|b| b.is_continuous()), result_box.filter(|b| b.is_continuous()));
    let unit = design::structure::Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 };
    let structure = structure_from_name(&file.design.structure, &unit).map(|s| s.name()).unwrap_or_default();
    let differs = [
        ("[plant]", json(&file.plant) != json(&result.plant)),
        ("[requirements]", json(&file.requirements) != json(&result.requirements)),
        ("design.objective", json(&file.design.objective) != json(&result.objective)),
        ("[models] (its uncertainty box)", json(&file_box) != json(&result_box)),
        ("design.structure", structure != result.structure),
    ];
    match differs.iter().find(|(_, d)| *d) {
        Some((section, _)) => Err(format!(
            "--design: its {section} differs from the result's: give the design file the result was made from"
        )),
        None => Ok(()),
    }
}

/// The design file's structure at its search's starting point, by parameter
/// name (what [`design::evaluate_structure`] takes).
fn starting_point(file: &DesignFile) -> Result<Vec<(String, f64)>, String> {
    let models = file.models.expand(&file.plant).map_err(|e| e.to_string())?;
    let first = models.first().ok_or("models: the model set is empty")?;
    let scale = design::design::bounds_scale(&file.plant, &first.tf).map_err(|e| e.to_string())?;
    let st =
        structure_from_name(&file.design.structure, &scale).map_err(|e| format!("design.structure: {e}"))?;
    Ok(st.params().iter().zip(st.initial_guess()).map(|(p, v)| (p.name.clone(), v)).collect())
}
