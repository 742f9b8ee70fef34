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
        let rows = report::table::rows(m, cmp.required_gain_margin_db, cmp.required_phase_margin_deg);
        let head = report::table::Row {
            quantity: "quantity".into(),
            before: "before (G alone)".into(),
            after: "after (C·G)".into(),
        };
        let w0 = rows.iter().chain([&head]).map(|r| r.quantity.chars().count()).max().unwrap_or(0);
        // Long cells (lists of crossings) wrap at "; " within CELL_WIDTH columns.
        let w1 = rows
            .iter()
            .chain([&head])
            .flat_map(|r| wrap(&r.before, CELL_WIDTH))
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(0);
        let pad = |s: &str, w: usize| format!("{s}{}", " ".repeat(w.saturating_sub(s.chars().count())));
        for r in [&head].into_iter().chain(rows.iter()) {
            let (b, a) = (wrap(&r.before, CELL_WIDTH), wrap(&r.after, CELL_WIDTH));
            for k in 0..b.len().max(a.len()) {
                let q = if k == 0 { r.quantity.as_str() } else { "" };
                let bl = b.get(k).map(String::as_str).unwrap_or("");
                let al = a.get(k).map(String::as_str).unwrap_or("");
                crate::outln!("  {}  {}  {}", pad(q, w0), pad(bl, w1), al);
            }
        }
    }
    if let Some(r) = &cmp.robustness {
        print_robustness(r);
    }
    Ok(())
}

/// The box section: each requirement's worst case and where, the proof, the
/// nonlinear runs, and one verdict line that never says "meets" beside a failure.
fn print_robustness(r: &report::compare::Robustness) {
    let num = |v: Option<f64>| v.map_or("—".to_string(), |x| report::table::fmt_sig(x, 6));
    crate::outln!();
    crate::outln!("Over the uncertainty box ({})", r.box_check.method);
    for w in &r.box_check.worst {
        crate::outln!(
            "  {:<28} worst {:>12} at {:<18} {}  ({})",
            w.requirement,
            num(w.value),
            w.at,
            if w.pass { "PASS" } else { "FAIL" },
            w.required
        );
    }
    if let Some(w) = &r.box_check.worst_objective {
        crate::outln!("  {:<28} worst {:>12} at {}", "objective", num(w.value), w.at);
    }
    if let Some(p) = &r.box_proof {
        crate::outln!("  proof over the continuous box: {}", p.summary);
        for q in &p.requirements {
            crate::outln!("    {:<14} {}", q.requirement, q.verdict);
        }
    }
    if let Some(n) = &r.nonlinear {
        crate::outln!(
            "  nonlinear arm (±{} N·m): 2 % settling ≤ {} s, overshoot ≤ {} %",
            n.acceptance.torque_limit_nm,
            n.acceptance.max_settling_time_s,
            n.acceptance.max_overshoot_pct
        );
        crate::render::nonlinear_runs(n, "    ");
    }
    let mut failing: Vec<&str> = r.box_check.failing().map(|w| w.requirement.as_str()).collect();
    if r.nonlinear.as_ref().is_some_and(|n| !n.pass) {
        failing.push("nonlinear arm");
    }
    if r.pass {
        crate::outln!("meets the specification over the box: yes");
    } else {
        crate::outln!("meets the specification over the box: NO ({})", failing.join(", "));
    }
}

/// Width a table cell wraps at, characters.
const CELL_WIDTH: usize = 56;

/// `s` split into lines of at most `w` characters at "; " (a single longer
/// part stays whole); continuation lines are indented by two spaces.
fn wrap(s: &str, w: usize) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut cur = String::new();
    for part in s.split("; ") {
        let cand = if cur.is_empty() { part.to_string() } else { format!("{cur}; {part}") };
        if cand.chars().count() > w && !cur.is_empty() {
            out.push(format!("{cur};"));
            cur = format!("  {part}");
        } else {
            cur = cand;
        }
    }
    out.push(cur);
    out
}
