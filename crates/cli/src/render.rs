//! Text rendering helpers: numbers, pole lists, optional values, the
//! nonlinear-arm runs.

use plant::fmt_g;
use plant::Complex64;

/// A number with 6 significant digits; "—" for None, "∞" for infinities.
pub fn num(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(x) if x == f64::INFINITY => "∞".into(),
        Some(x) if x == f64::NEG_INFINITY => "−∞".into(),
        Some(x) => fmt_g(x),
    }
}

/// A number with a unit, or the fallback text when None.
pub fn with_unit(v: Option<f64>, unit: &str, none: &str) -> String {
    match v {
        None => none.into(),
        Some(_) => format!("{} {unit}", num(v)),
    }
}

/// Poles as "−1 ± j2, −3" (conjugate pairs merged), rad/s.
pub fn roots(r: &[Complex64]) -> String {
    roots_with_multiplicity(r, &[])
}

/// [`roots`], a root listed in `multiple` (an exact multiple root, with its
/// multiplicity m) printed once with "(multiplicity m)".
pub fn roots_with_multiplicity(r: &[Complex64], multiple: &[(Complex64, usize)]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut done: Vec<Complex64> = Vec::new();
    for z in r {
        if z.im < 0.0 || done.contains(z) {
            continue;
        }
        let p = if z.im == 0.0 {
            fmt_g(z.re)
        } else if z.re == 0.0 {
            format!("±j{}", fmt_g(z.im))
        } else {
            format!("{} ± j{}", fmt_g(z.re), fmt_g(z.im))
        };
        match multiple.iter().find(|(w, m)| w == z && *m > 1) {
            Some((_, m)) => {
                done.push(*z);
                parts.push(format!("{p} (multiplicity {m})"));
            }
            None => parts.push(p),
        }
    }
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
}

/// The nonlinear-arm runs of an acceptance check as a table, one row per run
/// (arm, step, settling time, overshoot, peak torque, verdict and note),
/// indented by `indent`; `design` and `compare` both print it.
pub fn nonlinear_runs(n: &design::nonlinear::NonlinearCheck, indent: &str) {
    use crate::layout::{Align, Kind, Table};
    let mut t = Table::new(indent)
        .col("arm", Kind::Key, Align::Left)
        .col("step rad", Kind::Num, Align::Right)
        .col("settling s", Kind::Num, Align::Right)
        .col("overshoot %", Kind::Num, Align::Right)
        .col("peak torque N·m", Kind::Num, Align::Right)
        .col("verdict", Kind::Text, Align::Left);
    for run in &n.runs {
        let note = run.note.as_ref().map(|n| format!("  ({n})")).unwrap_or_default();
        t.row([
            run.arm_label_aligned(n.masses_listed(), 5, 4),
            num(Some(run.step_rad)),
            run.settling_time_s.map_or("never".into(), |v| num(Some(v))),
            num(run.overshoot_pct),
            num(run.peak_torque_nm),
            format!("{}{note}", if run.pass { "PASS" } else { "FAIL" }),
        ]);
    }
    t.print();
}
