//! `flexloop compare`: the plant alone under unity feedback against the
//! compensated loop of a design result, recomputed from the controller and
//! the plants (the `report` crate computes; this file only prints).

use crate::args::CompareArgs;
use crate::layout::{Align, Kind, Table};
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
    crate::textln!(
        "{}: structure {}, specification GM ≥ {} dB, PM ≥ {}°",
        a.result.display(),
        cmp.structure,
        report::table::fmt_sig(cmp.required_gain_margin_db, 4),
        report::table::fmt_sig(cmp.required_phase_margin_deg, 4)
    );
    if cmp.after_loop == "C·G" {
        crate::textln!("before: plant G alone under unity feedback; after: compensated loop C·G");
    } else {
        crate::textln!(
            "before: plant G alone under unity feedback of the link angle; after: the loop broken at the plant input, L = {} (the step: through C_r)",
            cmp.after_loop
        );
    }
    for m in &cmp.models {
        crate::outln!();
        crate::outln!("model {}", m.label);
        let mut t = Table::new("  ")
            .col("quantity", Kind::Label, Align::Left)
            .col("before (G alone)", Kind::Text, Align::Left)
            .col(&format!("after ({})", cmp.after_loop), Kind::Text, Align::Left);
        for r in report::table::rows(m, cmp.required_gain_margin_db, cmp.required_phase_margin_deg) {
            t.row([r.quantity, r.before, r.after]);
        }
        t.print();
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
    crate::textln!("Over the uncertainty box ({})", r.box_check.method);
    let mut t = Table::new("  ")
        .col("requirement", Kind::Key, Align::Left)
        .col("worst", Kind::Num, Align::Right)
        .col("at", Kind::Num, Align::Left)
        .col("verdict", Kind::Num, Align::Left)
        .col("requirement", Kind::Text, Align::Left);
    for w in &r.box_check.worst {
        t.row([
            w.requirement.clone(),
            num(w.value),
            w.at.clone(),
            if w.pass { "PASS" } else { "FAIL" }.into(),
            format!("({})", w.required),
        ]);
    }
    if let Some(w) = &r.box_check.worst_objective {
        t.row(["objective".into(), num(w.value), w.at.clone()]);
    }
    t.print();
    if let Some(p) = &r.box_proof {
        crate::textln!("  proof over the continuous box: {}", p.summary);
        let mut t = Table::new("    ").col("", Kind::Key, Align::Left).col("", Kind::Text, Align::Left);
        for q in &p.requirements {
            t.row([q.requirement.clone(), q.verdict.to_string()]);
        }
        t.print();
    }
    if let Some(n) = &r.nonlinear {
        crate::textln!(
            "  nonlinear arm (±{} N·m): 2 % settling ≤ {} s, overshoot ≤ {} %",
            n.acceptance.torque_limit_nm,
            n.acceptance.max_settling_time_s,
            n.acceptance.max_overshoot_pct
        );
        crate::render::nonlinear_runs(n, "    ");
    }
    for m in r.moves.iter().flatten() {
        let worst = m.report.as_ref().map(|rep| {
            let w = |f: &dyn Fn(&design::moves::MoveRun) -> f64| rep.runs.iter().map(f).fold(0.0, f64::max);
            format!(
                "in {} s: worst settling {} s, overshoot {} %, peak |τ| {} N·m",
                report::table::fmt_sig(rep.trajectory.duration_s, 4),
                report::table::fmt_sig(w(&|r| r.settling_time_s.unwrap_or(f64::INFINITY)), 4),
                report::table::fmt_sig(w(&|r| r.overshoot_pct), 4),
                report::table::fmt_sig(w(&|r| r.peak_torque_nm), 4)
            )
        });
        crate::textln!(
            "  planned move 0 → {} rad {} — {}",
            report::table::fmt_sig(m.to_rad, 4),
            worst.or(m.refused.clone()).unwrap_or_default(),
            if m.pass { "PASS" } else { "FAIL" }
        );
    }
    let mut failing: Vec<&str> = r.box_check.failing().map(|w| w.requirement.as_str()).collect();
    if r.nonlinear.as_ref().is_some_and(|n| !n.pass) {
        failing.push("nonlinear arm");
    }
    if r.moves.as_ref().is_some_and(|m| m.iter().any(|m| !m.pass)) {
        failing.push("planned moves");
    }
    if r.pass {
        crate::outln!("meets the specification over the box: yes");
    } else {
        crate::textln!("meets the specification over the box: NO ({})", failing.join(", "));
    }
}
