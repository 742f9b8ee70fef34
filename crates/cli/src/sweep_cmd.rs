//! `flexloop sweep`: evaluate a designed compensator over a grid of joint
//! stiffness (and optionally payload mass) values, recomputing every check.

use crate::args::SweepArgs;
use crate::layout::{Align, Kind, Table};
use crate::render::num;
use crate::{files, CliError};
use design::model_set::{Param, PlantSpec};
use design::spec::{DisturbanceBand, DisturbanceSignal, Requirements};
use design::sweep::{self, Interval, SweepReport, MAX_POINTS};

/// The result's uncertainty box as (stiffness range, mass range), N·m/rad
/// and kg: each the interval of the box's dimension, or the range of its
/// listed values; None where the box does not vary the parameter.
/// A parameter range `(from, to)`.
type Range = Option<(f64, f64)>;

fn box_ranges(r: &design::result_file::ResultFile) -> (Range, Range) {
    let Ok(Some(b)) = r.uncertainty_box() else { return (None, None) };
    let range = |p: Param| -> Option<(f64, f64)> {
        if let Some(d) = b.dims.iter().find(|d| d.param == p) {
            return Some((d.interval.from, d.interval.to));
        }
        let (_, v) = b.lists.iter().find(|(q, _)| *q == p)?;
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo < hi).then_some((lo, hi))
    };
    (range(Param::K), range(Param::Mass))
}

pub fn run(a: &SweepArgs) -> Result<(), CliError> {
    let k_given = match &a.k_range {
        Some(s) => Some(parse_range("--k-range", s)?),
        None => None,
    };
    let nk = check_points("--points", a.points)?;
    let mass_given = match &a.mass_range {
        None => None,
        Some(r) => Some(parse_range("--mass-range", r)?),
    };
    let r = files::read_result(&a.result)?;
    let (box_k, box_m) = box_ranges(&r);
    let (k_from, k_to) = k_given.or(box_k).unwrap_or((5.0, 100.0));
    let masses =
        match mass_given.or(box_m) {
            None if a.mass_points.is_some() => return Err(CliError::input(
                "--mass-points: needs --mass-range FROM:TO (the result's uncertainty box has no mass range)",
            )),
            None => Vec::new(),
            Some((m0, m1)) => {
                let nm = check_points("--mass-points", a.mass_points.unwrap_or(20))?;
                sweep::linspace(m0, m1, nm)
            }
        };
    if nk.saturating_mul(masses.len().max(1)) > MAX_POINTS {
        return Err(CliError::input(format!(
            "--points × --mass-points: {} × {} exceeds {MAX_POINTS} points",
            nk,
            masses.len()
        )));
    }
    if let Some(out) = &a.out {
        files::check_writable(out, a.force)?;
    }
    let base = match &r.plant {
        PlantSpec::FlexibleJoint(fj) => fj.clone(),
        PlantSpec::TransferFunction(_) | PlantSpec::Parametric(_) => {
            return Err(CliError::input(format!(
                "{}: plant is a transfer function, not a flexible_joint arm: a stiffness/mass sweep needs the physical model (a parametric plant's box is checked by `design` and proved by `certify`)",
                a.result.display()
            )))
        }
    };
    let c = r.controller().map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    let ks = sweep::linspace(k_from, k_to, nk);
    let report =
        sweep::sweep(&c, &base, &ks, &masses, &r.requirements, r.objective).map_err(CliError::input)?;
    let json = serde_json::to_string_pretty(&report).map_err(|e| CliError::input(e.to_string()))?;
    if report.points_total > 0 && report.points_error == report.points_total {
        // Nothing was evaluated: no table of "worst cases" (they would all be
        // the placeholders of failed points), and not a success.
        let first = report.points.iter().find_map(|p| p.error.clone()).unwrap_or_default();
        return Err(CliError::input(format!(
            "--k-range {}:{}: every one of the {} grid points failed to evaluate (first: {first})",
            plant::fmt_input(k_from),
            plant::fmt_input(k_to),
            report.points_total
        )));
    }
    if let Some(out) = &a.out {
        files::write_atomic(out, json.as_bytes(), a.force)?;
    }
    if a.json {
        crate::outln!("{json}");
    } else {
        print_report(&report, &r, a);
        for (name, given, boxed, unit) in [("k", k_given, box_k, "N·m/rad"), ("M", mass_given, box_m, "kg")]
        {
            match (given, boxed) {
                (Some((g0, g1)), Some((b0, b1))) if g0 < b0 || g1 > b1 => crate::outln!(
                    "note: the swept {name} range {}…{} {unit} goes beyond the result's uncertainty box ({}…{} {unit}): the design claims nothing outside it",
                    num(Some(g0)),
                    num(Some(g1)),
                    num(Some(b0)),
                    num(Some(b1))
                ),
                (None, Some(_)) => crate::outln!("note: the {name} range is the result's uncertainty box"),
                _ => {}
            }
        }
        if let Some(out) = &a.out {
            crate::outln!("report written to {}", out.display());
        }
    }
    Ok(())
}

/// Parse "FROM:TO" (two finite numbers, 0 < FROM < TO).
fn parse_range(flag: &str, s: &str) -> Result<(f64, f64), CliError> {
    let bad = || {
        CliError::input(format!("{flag}: \"{s}\" is not FROM:TO (two numbers separated by ':', e.g. 5:100)"))
    };
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    if a >= b {
        return Err(CliError::input(format!("{flag}: \"{s}\": FROM must be less than TO")));
    }
    if a <= 0.0 {
        return Err(CliError::input(format!("{flag}: \"{s}\": values must be > 0")));
    }
    Ok((a, b))
}

fn check_points(flag: &str, n: i64) -> Result<usize, CliError> {
    if n < 1 || n as u64 > MAX_POINTS as u64 {
        return Err(CliError::input(format!("{flag}: {n} is invalid (1 to {MAX_POINTS})")));
    }
    Ok(n as usize)
}

fn requirements_line(q: &Requirements) -> String {
    let mut v = vec![
        "closed loop stable".to_string(),
        format!("GM ≥ {} dB", num(Some(q.gain_margin_db))),
        format!("PM ≥ {}°", num(Some(q.phase_margin_deg))),
    ];
    if let Some(t) = q.max_settling_time_s {
        v.push(format!("Ts ≤ {} s", num(Some(t))));
    }
    if let Some(o) = q.max_overshoot_pct {
        v.push(format!("OS ≤ {} %", num(Some(o))));
    }
    if q.zero_steady_state_error {
        v.push("zero steady-state error".into());
    }
    // Every other requirement the acceptance rule checks, by name.
    let opt = |v: Option<f64>, text: &dyn Fn(f64) -> String| v.map(text);
    let more: Vec<Option<String>> = vec![
        opt(q.max_ms, &|v| format!("Ms ≤ {}", num(Some(v)))),
        opt(q.min_crossover_rad_s, &|v| format!("crossover ≥ {} rad/s", num(Some(v)))),
        opt(q.max_noise_gain, &|v| {
            format!("|C| ≤ {} above {} rad/s", num(Some(v)), num(q.noise_band_from_rad_s))
        }),
        opt(q.max_torque_nm, &|v| format!("torque ≤ {} N·m", num(Some(v)))),
        opt(q.min_delay_margin_s, &|v| format!("delay margin ≥ {} s", num(Some(v)))),
        opt(q.min_damping_ratio, &|v| match q.damping_band_rad_s {
            Some(b) => format!("ζ ≥ {} below {} rad/s", num(Some(v)), num(Some(b))),
            None => format!("ζ ≥ {}", num(Some(v))),
        }),
        opt(q.max_disturbance_settling_s, &|v| {
            let band = match q.disturbance_band() {
                DisturbanceBand::PercentOfPeak(p) => format!("{} %", num(Some(p))),
                DisturbanceBand::Absolute(b) => format!("±{} rad", num(Some(b))),
            };
            format!("{} settling ({band}) ≤ {} s", disturbance_name(q.disturbance_signal), num(Some(v)))
        }),
        opt(q.max_disturbance_control, &|v| {
            format!("peak |u| after a {} ≤ {} N·m", disturbance_name(q.disturbance_signal), num(Some(v)))
        }),
        opt(q.min_disk_margin_alpha, &|v| format!("disk margin α ≥ {}", num(Some(v)))),
        opt(q.max_cs_gain, &|v| {
            format!("|C·S| ≤ {} above {} rad/s", num(Some(v)), num(q.cs_band_from_rad_s))
        }),
        opt(q.sample_time_s, &|v| {
            format!(
                "sampled loop (Ts = {} s, {} sample(s) of delay) stable with GM/PM",
                num(Some(v)),
                q.delay_samples
            )
        }),
    ];
    v.extend(more.into_iter().flatten());
    v.join(", ")
}

/// The arm's disturbance, in words: "load-torque" (a step, as before) or
/// "load-torque impulse".
fn disturbance_name(s: DisturbanceSignal) -> &'static str {
    match s {
        DisturbanceSignal::Step => "load-torque",
        DisturbanceSignal::Impulse => "load-torque impulse",
    }
}

fn interval(i: &Interval) -> String {
    format!(
        "[{}{}, {}{}]",
        num(Some(i.from)),
        if i.from_is_range_edge { " (range edge)" } else { "" },
        num(Some(i.to)),
        if i.to_is_range_edge { " (range edge)" } else { "" }
    )
}

fn intervals(v: &[Interval]) -> String {
    if v.is_empty() {
        "nowhere in the swept range".into()
    } else {
        v.iter().map(interval).collect::<Vec<_>>().join(" ∪ ")
    }
}

fn print_report(s: &SweepReport, r: &design::result_file::ResultFile, a: &SweepArgs) {
    let m_desc = if s.masses_kg.len() == 1 {
        format!("M = {} kg", num(Some(s.masses_kg[0])))
    } else {
        format!(
            "M {}…{} kg ({} values)",
            num(s.masses_kg.first().copied()),
            num(s.masses_kg.last().copied()),
            s.masses_kg.len()
        )
    };
    crate::textln!(
        "flexloop sweep — {} controller from {}, k {}…{} N·m/rad ({} values) × {}",
        r.structure,
        a.result.display(),
        num(Some(s.k_from)),
        num(Some(s.k_to)),
        s.k_points,
        m_desc
    );
    crate::textln!("requirements: {}", requirements_line(&s.requirements));
    crate::textln!(
        "passing: {} of {} points   (closed loop stable {}, marginal {}, unstable {}{})",
        s.points_passing,
        s.points_total,
        s.points_stable,
        s.points_marginal,
        s.points_unstable,
        if s.points_error > 0 { format!(", evaluation errors {}", s.points_error) } else { String::new() }
    );
    crate::outln!();
    let mut t = Table::new("")
        .col("worst case", Kind::Key, Align::Left)
        .col("value", Kind::Num, Align::Right)
        .col("at k", Kind::Num, Align::Right)
        .col("M kg", Kind::Num, Align::Right)
        .sep("   ")
        .col("meaning", Kind::Text, Align::Left);
    for w in &s.worst {
        let v = match (w.value, w.metric) {
            (None, _) if w.unstable => "unstable".into(),
            (Some(v), _) => num(Some(v)),
            (None, "gain_margin_db") | (None, "phase_margin_deg") => "∞".into(),
            (None, "settling_time_s") => "∞".into(),
            (None, _) => "unbounded".into(),
        };
        t.row([
            w.metric.to_string(),
            v,
            num(Some(w.k_nm_per_rad)),
            num(Some(w.mass_kg)),
            format!(
                "{}{}",
                w.note,
                if w.undefined_points > 0 {
                    format!(" [{} undefined]", w.undefined_points)
                } else {
                    String::new()
                }
            ),
        ]);
    }
    t.print();
    crate::outln!();
    crate::textln!("where the specification holds (k in N·m/rad; boundaries bisected to 1e-6 relative):");
    for row in &s.rows {
        crate::textln!(
            "  M = {} kg: {} of {} points pass; holds for k ∈ {}",
            num(Some(row.mass_kg)),
            row.passing_points,
            row.points,
            intervals(&row.pass_intervals)
        );
        if row.pass_intervals.is_empty() {
            // Say why: the requirements that fail, with the number of points each.
            let mut counts: Vec<(&str, usize)> = Vec::new();
            for p in s.points.iter().filter(|p| p.mass_kg == row.mass_kg) {
                for f in &p.failed {
                    match counts.iter_mut().find(|(n, _)| n == f) {
                        Some(c) => c.1 += 1,
                        None => counts.push((f, 1)),
                    }
                }
            }
            counts.sort_by_key(|c| std::cmp::Reverse(c.1));
            let why: Vec<String> = counts.iter().map(|(n, c)| format!("{n} at {c} points")).collect();
            crate::textln!(
                "      because: {}",
                if why.is_empty() { "every point failed to evaluate".into() } else { why.join(", ") }
            );
        }
        for b in &row.boundaries {
            crate::textln!(
                "      {} at k = {}  (passes at {}, fails at {}: {})",
                b.kind.replace('_', " "),
                num(Some(b.k_nm_per_rad)),
                fmt10(b.k_pass),
                fmt10(b.k_fail),
                b.failing_requirements.join(", ")
            );
        }
    }
    if s.rows.len() > 1 {
        crate::textln!("  for every swept mass: k ∈ {}", intervals(&s.pass_for_all_masses));
    }
    let t = &s.timing;
    crate::outln!();
    crate::textln!(
        "time: {:.3} s total wall on {} threads — grid {:.3} s ({:.3} ms/point wall, {:.3} ms/point per core), \
         bisection {:.3} s; {} evaluations",
        t.total_wall_time_s,
        t.threads,
        t.grid_wall_time_s,
        t.wall_ms_per_point,
        t.core_ms_per_point,
        t.refine_wall_time_s,
        t.evaluations
    );
}

fn fmt10(v: f64) -> String {
    format!("{v:.10}").trim_end_matches('0').trim_end_matches('.').to_string()
}
