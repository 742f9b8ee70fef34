//! The comparison as rows of text (quantity with unit, before, after), shared
//! by the terminal table, the Markdown summary and the HTML report.

use crate::compare::{LoopSummary, ModelComparison, HEADLINE_REQUIREMENTS};

/// One row of the before/after table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Row {
    /// Quantity and unit, e.g. "rise time (s)".
    pub quantity: String,
    /// Plant alone under unity feedback.
    pub before: String,
    /// Compensated loop.
    pub after: String,
}

/// `v` with `digits` significant digits, without trailing zeros; "∞" for infinities.
pub fn fmt_sig(v: f64, digits: usize) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "∞".into() } else { "−∞".into() };
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    let s = if !(-4..6).contains(&mag) {
        format!("{:.*e}", digits.saturating_sub(1), v)
    } else {
        let decimals = (digits as i32 - 1 - mag).max(0) as usize;
        let s = format!("{:.*}", decimals, v);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    s.replace('-', "−")
}

fn opt(v: Option<f64>, none: &str) -> String {
    match v {
        Some(x) => fmt_sig(x, 4),
        None => none.into(),
    }
}

fn at(v: Option<f64>, w: Option<f64>, none: &str) -> String {
    match (v, w) {
        (Some(v), Some(w)) => format!("{} at {} rad/s", fmt_sig(v, 4), fmt_sig(w, 4)),
        (Some(v), None) => fmt_sig(v, 4),
        _ => none.into(),
    }
}

fn gain_margin(s: &LoopSummary) -> String {
    let mut out = at(s.gain_margin_db, s.gain_margin_freq_rad_s, "∞ (no phase crossover)");
    if !s.real_negative_bands.is_empty() {
        let bands: Vec<String> = s
            .real_negative_bands
            .iter()
            .map(|b| format!("{}–{} rad/s", fmt_sig(b[0], 4), fmt_sig(b[1], 4)))
            .collect();
        out = format!("{out}; L real and negative on {} (marginal)", bands.join(", "));
    }
    out
}

fn settling(s: &LoopSummary) -> String {
    match (s.settling_time_s, &s.not_settling_reason) {
        (Some(t), _) => fmt_sig(t, 4),
        // A stable loop settles: a missing time was not computed (the reason says why).
        (None, Some(r)) if s.stability == plant::Stability::Stable => format!("— ({r})"),
        (None, Some(r)) => format!("∞ ({r})"),
        (None, None) => "∞".into(),
    }
}

fn damping(s: &LoopSummary, k: usize) -> String {
    match s.mode_damping.get(k) {
        Some(d) => format!(
            "{} (pole {} {} j{} rad/s)",
            fmt_sig(d.damping_ratio, 3),
            fmt_sig(d.closed_loop_pole.re, 4),
            if d.closed_loop_pole.im < 0.0 { "−" } else { "+" },
            fmt_sig(d.closed_loop_pole.im.abs(), 4)
        ),
        None => "—".into(),
    }
}

/// Every gain crossover: frequency, signed PM (MATLAB `allmargin`) and the
/// distance |PM| the requirement checks, against `pm_req`.
fn gain_crossovers(s: &LoopSummary, pm_req: f64) -> String {
    if s.margins.gain_crossovers.is_empty() {
        return "none (|L| ≠ 1 everywhere)".into();
    }
    s.margins
        .gain_crossovers
        .iter()
        .map(|c| {
            let d = c.phase_margin_deg.abs();
            format!(
                "{} rad/s: PM {}°, |PM| {} {} {}",
                fmt_sig(c.freq_rad_s, 4),
                fmt_sig(c.phase_margin_deg, 6),
                fmt_sig(d, 6),
                if d >= pm_req { "≥" } else { "<" },
                fmt_sig(pm_req, 4)
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Every phase crossover: frequency, GM and its distance from 0 dB against `gm_req`.
fn phase_crossovers(s: &LoopSummary, gm_req: f64) -> String {
    let mut parts: Vec<String> = s
        .margins
        .phase_crossovers
        .iter()
        .map(|c| {
            let d = c.gain_margin_db.abs();
            format!(
                "{} rad/s: GM {} dB, {} dB from 0 dB {} {}",
                fmt_sig(c.freq_rad_s, 4),
                fmt_sig(c.gain_margin_db, 6),
                fmt_sig(d, 6),
                if d >= gm_req { "≥" } else { "<" },
                fmt_sig(gm_req, 4)
            )
        })
        .collect();
    for b in s.margins.real_negative_bands() {
        parts.push(format!("band {}–{} rad/s (marginal)", fmt_sig(b[0], 4), fmt_sig(b[1], 4)));
    }
    if parts.is_empty() {
        return "none".into();
    }
    parts.join("; ")
}

/// One acceptance row as a cell: PASS or FAIL, the achieved value and the note.
fn requirement_cell(s: &LoopSummary, name: &str) -> String {
    let Some(c) = s.checks.iter().find(|c| c.requirement == name) else { return "—".into() };
    let value = c.achieved.map(|v| fmt_sig(v, 6)).unwrap_or_else(|| "—".into());
    let note = c.note.as_ref().map(|n| format!(" ({n})")).unwrap_or_default();
    format!("{} {value}{note}", if c.pass { "PASS" } else { "FAIL" })
}

/// Whether the loop meets every requirement of the specification (the
/// acceptance rows), with the reasons on the same line: the closed loop's
/// stability, each crossover short of the GM/PM bound, and every other
/// failing requirement by name.
fn verdict(s: &LoopSummary, gm_req: f64, pm_req: f64) -> String {
    let mut why = Vec::new();
    if s.stability != plant::Stability::Stable || s.marginal {
        let extra = s.marginal && s.stability != plant::Stability::Marginal;
        why.push(format!("closed loop {}{}", s.stability, if extra { " (marginal)" } else { "" }));
    }
    for c in &s.margins.phase_crossovers {
        if c.gain_margin_db.abs() < gm_req {
            why.push(format!("GM {} dB at {} rad/s", fmt_sig(c.gain_margin_db, 6), fmt_sig(c.freq_rad_s, 4)));
        }
    }
    for c in &s.margins.gain_crossovers {
        if c.phase_margin_deg.abs() < pm_req {
            why.push(format!(
                "|PM| {}° at {} rad/s",
                fmt_sig(c.phase_margin_deg.abs(), 6),
                fmt_sig(c.freq_rad_s, 4)
            ));
        }
    }
    for c in s.checks.iter().filter(|c| !c.pass && !HEADLINE_REQUIREMENTS.contains(&c.requirement)) {
        why.push(c.requirement.to_string());
    }
    match (s.meets_requirements, why.is_empty()) {
        (true, _) => format!(
            "yes (stable, every phase crossover ≥ {} dB from 0 dB, every |PM| ≥ {}°)",
            fmt_sig(gm_req, 4),
            fmt_sig(pm_req, 4)
        ),
        (false, false) => format!("no: {}", why.join("; ")),
        (false, true) => "no".into(),
    }
}

/// The rows of one model's comparison, checked against the specification
/// GM ≥ `gm_req` dB (every phase crossover) and |PM| ≥ `pm_req`° (every gain
/// crossover) and the design's other requirements (one row each).
pub fn rows(m: &ModelComparison, gm_req: f64, pm_req: f64) -> Vec<Row> {
    let (b, a) = (&m.before, &m.after);
    let mut rows = Vec::new();
    let mut push = |q: String, f: &dyn Fn(&LoopSummary) -> String| {
        rows.push(Row { quantity: q, before: f(b), after: f(a) });
    };
    push("closed-loop stability".into(), &|s| s.stability.to_string());
    push("rise time 10–90 % (s)".into(), &|s| opt(s.rise_time_s, "—"));
    push("settling time 2 % (s)".into(), &settling);
    push("overshoot (%)".into(), &|s| opt(s.overshoot_pct, "unbounded"));
    push("gain margin, closest to 0 dB (dB)".into(), &gain_margin);
    push("phase margin, smallest |PM| (°)".into(), &|s| {
        at(s.phase_margin_deg, s.phase_margin_freq_rad_s, "∞ (no gain crossover)")
    });
    push("delay margin (s)".into(), &|s| opt(s.delay_margin_s, "—"));
    push("disk margin α".into(), &|s| opt(s.disk_alpha, "— (not stable)"));
    push("disk gain margin (dB)".into(), &|s| opt(s.disk_gain_margin_db, "—"));
    push("disk phase margin (°)".into(), &|s| opt(s.disk_phase_margin_deg, "—"));
    push("Ms = ‖S‖∞".into(), &|s| match s.stability {
        plant::Stability::Stable => at(s.ms, s.ms_freq_rad_s, "—"),
        plant::Stability::Marginal => "∞ (marginal)".into(),
        plant::Stability::Unstable => "— (unstable)".into(),
    });
    for (k, fm) in m.flexible_modes.iter().enumerate() {
        push(format!("damping ζ near mode {} ({} rad/s)", k + 1, fmt_sig(fm.freq_rad_s, 4)), &|s| {
            damping(s, k)
        });
    }
    push("gain crossovers: ω, PM, |PM| checked (°)".into(), &|s| gain_crossovers(s, pm_req));
    push("phase crossovers: ω, GM, distance checked (dB)".into(), &|s| phase_crossovers(s, gm_req));
    // Every other requirement of the design's specification (stability, GM
    // and PM are the rows above), in the order the acceptance rule checks
    // them: a row for each requirement either loop has.
    let mut names: Vec<(&'static str, String)> = Vec::new();
    for c in a.checks.iter().chain(&b.checks) {
        if !HEADLINE_REQUIREMENTS.contains(&c.requirement) && !names.iter().any(|(n, _)| *n == c.requirement)
        {
            names.push((c.requirement, c.required.clone()));
        }
    }
    for (name, required) in &names {
        push(format!("{name} ({required})"), &|s| requirement_cell(s, name));
    }
    push("meets the specification".into(), &|s| verdict(s, gm_req, pm_req));
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(fmt_sig(1.23456, 4), "1.235");
        assert_eq!(fmt_sig(-40.0, 4), "−40");
        assert_eq!(fmt_sig(0.0278, 3), "0.0278");
        assert_eq!(fmt_sig(1234567.0, 3), "1.23e6");
        assert_eq!(fmt_sig(f64::INFINITY, 3), "∞");
    }
}
