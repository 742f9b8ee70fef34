//! `flexloop compare`: the plant alone under unity feedback against the
//! compensated loop of a design result, recomputed from the controller and
//! the plants (the `report` crate computes; this file only prints).

use crate::args::CompareArgs;
use crate::{files, CliError};

pub fn run(a: &CompareArgs) -> Result<(), CliError> {
    let result = files::read_result(&a.result)?;
    let cmp =
        report::compare(&result).map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    if a.json {
        let json = serde_json::to_string_pretty(&cmp).map_err(|e| CliError::input(e.to_string()))?;
        crate::outln!("{json}");
        return Ok(());
    }
    crate::outln!(
        "{}: structure {}, specification GM ≥ {} dB, PM ≥ {}°",
        a.result.display(),
        cmp.structure,
        report::table::fmt_sig(cmp.required_gain_margin_db, 4),
        report::table::fmt_sig(cmp.required_phase_margin_deg, 4)
    );
    crate::outln!("before: plant G alone under unity feedback; after: compensated loop C·G");
    for m in &cmp.models {
        crate::outln!();
        crate::outln!("model {}", m.label);
        let rows = report::table::rows(m);
        let head = ("quantity", "before (G alone)", "after (C·G)");
        let w0 = rows.iter().map(|r| r.quantity.chars().count()).chain([head.0.len()]).max().unwrap_or(0);
        let w1 = rows.iter().map(|r| r.before.chars().count()).chain([head.1.len()]).max().unwrap_or(0);
        let pad = |s: &str, w: usize| format!("{s}{}", " ".repeat(w.saturating_sub(s.chars().count())));
        crate::outln!("  {}  {}  {}", pad(head.0, w0), pad(head.1, w1), head.2);
        for r in &rows {
            crate::outln!("  {}  {}  {}", pad(&r.quantity, w0), pad(&r.before, w1), r.after);
        }
    }
    Ok(())
}
