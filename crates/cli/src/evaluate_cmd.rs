//! `flexloop evaluate`: a hand-made controller, given as coefficients or
//! as a catalog structure's parameters, checked over a design file's models and uncertainty box exactly like a
//! design's final certification ([`design::evaluate_controller`]); the
//! result file it writes is read by compare, report, export, sweep and
//! certify like any other.

use crate::args::EvaluateArgs;
use crate::design_cmd;
use crate::{files, CliError};
use design::DesignFile;
use plant::TransferFunction;

pub fn run(a: &EvaluateArgs) -> Result<(), CliError> {
    let file = match &a.file {
        Some(p) => files::read_design_file(p)?,
        None => DesignFile::paper_robust(),
    };
    let (out, force) = design_cmd::output_path(a.output.out.as_ref(), a.output.force);
    let result = match (&a.num, &a.den) {
        (Some(num_text), Some(den_text)) => {
            let num = files::parse_coefficients("--num", num_text)?;
            let den = files::parse_coefficients("--den", den_text)?;
            let c = TransferFunction::new(&num, &den)
                .map_err(|e| CliError::input(format!("--num \"{num_text}\" / --den \"{den_text}\": {e}")))?;
            c.require_proper("--num/--den")?;
            files::check_writable(&out, force)?;
            design::evaluate_controller(&file, &c)
        }
        _ if !a.param.is_empty() => {
            let values = a.param.iter().map(|p| parse_param(p)).collect::<Result<Vec<_>, _>>()?;
            let structure = a.structure.clone().unwrap_or_else(|| file.design.structure.clone());
            files::check_writable(&out, force)?;
            design::evaluate_structure(&file, &structure, &values)
        }
        _ => return Err(CliError::input(
            "give the controller as --num/--den coefficients, or as --param NAME=VALUE (every parameter of \
                 --structure, default the design file's design.structure)",
        )),
    }
    .map_err(|e| CliError::input(e.to_string()))?;
    design_cmd::write_and_print(&result, &file, &out, force, a.output.json, a.output.verbose)
}

/// `NAME=VALUE` of `--param`, the value a finite number.
fn parse_param(text: &str) -> Result<(String, f64), CliError> {
    let bad = |why: &str| CliError::input(format!("--param \"{text}\": {why}"));
    let (name, value) = text.split_once('=').ok_or_else(|| bad("expected NAME=VALUE, e.g. Kp=0.034"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(bad("the parameter name is empty"));
    }
    let v: f64 =
        value.trim().parse().map_err(|_| bad(&format!("value \"{}\" is not a number", value.trim())))?;
    if !v.is_finite() {
        return Err(bad(&format!("value {v} is not finite")));
    }
    Ok((name.to_string(), v))
}
