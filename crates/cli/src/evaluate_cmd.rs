//! `flexloop evaluate`: a hand-made controller, given as coefficients,
//! checked over a design file's models and uncertainty box exactly like a
//! design's final certification ([`design::evaluate_controller`]); the
//! result file it writes is read by compare, report, export, sweep and
//! certify like any other.

use crate::args::EvaluateArgs;
use crate::design_cmd;
use crate::{files, CliError};
use design::DesignFile;
use plant::TransferFunction;

pub fn run(a: &EvaluateArgs) -> Result<(), CliError> {
    let num = files::parse_coefficients("--num", &a.num)?;
    let den = files::parse_coefficients("--den", &a.den)?;
    let c = TransferFunction::new(&num, &den)
        .map_err(|e| CliError::input(format!("--num \"{}\" / --den \"{}\": {e}", a.num, a.den)))?;
    c.require_proper("--num/--den")?;
    let file = match &a.file {
        Some(p) => files::read_design_file(p)?,
        None => DesignFile::paper_robust(),
    };
    let (out, force) = design_cmd::output_path(a.output.out.as_ref(), a.output.force);
    files::check_writable(&out, force)?;
    let result = design::evaluate_controller(&file, &c).map_err(|e| CliError::input(e.to_string()))?;
    design_cmd::write_and_print(&result, &file, &out, force, a.output.json, a.output.verbose)
}
