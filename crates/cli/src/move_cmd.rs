//! `flexloop move`: plan a rest-to-rest move for a design and simulate it
//! on the nonlinear arm at the corners of the design's box
//! ([`design::moves`]).

use crate::args::MoveArgs;
use crate::layout::{Align, Kind, Table};
use crate::render::num;
use crate::{files, CliError, EXIT_INFEASIBLE};
use design::model_set::PlantSpec;
use design::moves::{self, MoveRequest};

pub fn run(a: &MoveArgs) -> Result<(), CliError> {
    let r = files::read_result(&a.result)?;
    let PlantSpec::FlexibleJoint(base) = &r.plant else {
        return Err(CliError::input(format!(
            "{}: plant is not the flexible-joint arm: a move is planned on the arm's equations of motion",
            a.result.display()
        )));
    };
    if !(a.torque_fraction > 0.0 && a.torque_fraction <= 1.0) {
        return Err(CliError::input(format!(
            "--torque-fraction: value {} must be in (0, 1]",
            a.torque_fraction
        )));
    }
    if let Some(t) = a.duration {
        if !(t.is_finite() && t > 0.0) {
            return Err(CliError::input(format!("--duration: value {t} must be finite and > 0 s")));
        }
    }
    if a.ts.is_none() && (a.numeric != "f64" || a.anti_windup != "back-calculation") {
        return Err(CliError::input(
            "--numeric, --anti-windup: they set the sampled law, which runs with --ts SECONDS",
        ));
    }
    if let Some(out) = &a.out {
        files::check_writable(out, a.force)?;
    }
    let k = r.controller().map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    let bx = r.uncertainty_box().map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    let req = MoveRequest {
        from_rad: a.from,
        to_rad: a.to,
        duration_s: a.duration,
        torque_fraction: a.torque_fraction,
    };
    let acc = r.requirements.moves.clone().unwrap_or_default();
    for (flag, v) in [("--ff-k", a.ff_k), ("--ff-mass", a.ff_mass)] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(CliError::input(format!("{flag}: value {v} must be finite and > 0")));
        }
    }
    let mut ff_model = base.clone();
    if let Some(v) = a.ff_k {
        ff_model.k_nm_per_rad = v;
    }
    if let Some(v) = a.ff_mass {
        ff_model.mass_kg = v;
    }
    let model = (a.ff_k.is_some() || a.ff_mass.is_some()).then_some(&ff_model);
    // The library names its fields; the command names its flags.
    let report = moves::run_move(&k, base, bx.as_ref(), model, &req, &acc).map_err(|e| {
        let text = e.to_string();
        for (field, flag) in [("to_rad", "--to"), ("from_rad", "--from"), ("duration_s", "--duration")] {
            if let Some(rest) = text.strip_prefix(field) {
                return CliError::input(format!("{flag}{rest}"));
            }
        }
        CliError::input(format!("{}: {text}", a.result.display()))
    })?;
    let report = match a.ts {
        None => report,
        Some(ts) => sampled(a, &r, base, report, ts)?,
    };
    let json = serde_json::to_string_pretty(&report).map_err(|e| CliError::input(e.to_string()))?;
    if let Some(out) = &a.out {
        files::write_atomic(out, json.as_bytes(), a.force)?;
    }
    if a.json {
        crate::outln!("{json}");
    } else {
        let t = &report.trajectory;
        if let Some(sl) = &report.sampled {
            crate::textln!(
                "sampled-data law at Ts = {} s ({}; anti-windup: {}), the torque held between samples",
                plant::fmt_g(sl.ts_s),
                sl.numeric,
                sl.anti_windup
            );
        }
        crate::textln!(
            "move {} → {} rad in {} s (9th-order rest-to-rest reference), flat feedforward of the model arm k̂ = {} N·m/rad, M̂ = {} kg, feedback on {}",
            num(Some(t.from_rad)),
            num(Some(t.to_rad)),
            num(Some(t.duration_s)),
            num(Some(report.feedforward.k)),
            num(Some(report.feedforward.mass)),
            report.channels.join(" and ")
        );
        let mut tab = Table::new("  ")
            .col("arm", Kind::Key, Align::Left)
            .col("settling 2 % (s)", Kind::Num, Align::Right)
            .col("overshoot (%)", Kind::Num, Align::Right)
            .col("peak |τ| (N·m)", Kind::Num, Align::Right)
            .col("saturated (s)", Kind::Num, Align::Right)
            .col("step: settling (s)", Kind::Num, Align::Right)
            .col("step: overshoot (%)", Kind::Num, Align::Right)
            .col("verdict", Kind::Text, Align::Left);
        for run in &report.runs {
            tab.row([
                run.label.clone(),
                run.settling_time_s.map_or("never".into(), |v| num(Some(v))),
                num(Some(run.overshoot_pct)),
                num(Some(run.peak_torque_nm)),
                num(Some(run.saturated_s)),
                run.step.map_or("-".into(), |s| s.settling_time_s.map_or("never".into(), |v| num(Some(v)))),
                run.step.map_or("-".into(), |s| num(Some(s.overshoot_pct))),
                match (&run.note, run.pass) {
                    (_, true) => "PASS".into(),
                    (Some(n), false) => format!("FAIL: {n}"),
                    (None, false) => "FAIL".into(),
                },
            ]);
        }
        tab.print();
        let worst = |f: &dyn Fn(&moves::MoveRun) -> Option<f64>| {
            report.runs.iter().map(f).try_fold(0.0_f64, |a, v| v.map(|v| a.max(v)))
        };
        crate::textln!(
            "worst: settling {} s, overshoot {} %, peak |τ| {} N·m",
            worst(&|r| r.settling_time_s).map_or("never".into(), |v| num(Some(v))),
            num(worst(&|r| Some(r.overshoot_pct))),
            num(worst(&|r| Some(r.peak_torque_nm)))
        );
    }
    if report.pass {
        Ok(())
    } else {
        let failing: Vec<&str> = report.runs.iter().filter(|r| !r.pass).map(|r| r.label.as_str()).collect();
        Err(CliError {
            message: format!("move requirements not met at {}", failing.join(", ")),
            code: EXIT_INFEASIBLE,
        })
    }
}

/// The anti-windup named by `--anti-windup`.
pub fn anti_windup(name: &str) -> export::law::AntiWindup {
    use export::law::AntiWindup;
    match name {
        "conditional" => AntiWindup::Conditional,
        "off" => AntiWindup::Off,
        _ => AntiWindup::BackCalculation(None),
    }
}

/// `report`'s runs with the sampled law the export implements at `ts`.
fn sampled(
    a: &MoveArgs,
    r: &design::result_file::ResultFile,
    base: &plant::FlexibleJoint,
    report: moves::MoveReport,
    ts: f64,
) -> Result<moves::MoveReport, CliError> {
    use export::discrete::Method;
    let src = a.result.display().to_string();
    let sampling =
        export::Sampling { ts_s: ts, method: Method::Tustin { prewarp_rad_s: None }, polynomials: false };
    let mut model = export::ExportModel::build(r, &src, Some(sampling)).map_err(|e| match e {
        export::ExportError::Sampling(m) => CliError::input(m),
        export::ExportError::Result(m) => CliError::input(format!("{src}: {m}")),
    })?;
    let input = |e: export::ExportError| CliError::input(format!("{src}: {e}"));
    model.attach_move(r, moves::MovePlan::of(&report)).map_err(input)?;
    let law = export::law::ImplementedLaw::build(&model, r, anti_windup(&a.anti_windup)).map_err(input)?;
    let acc = r.requirements.moves.clone().unwrap_or_default();
    let sim = |e: plant::PlantError| CliError::input(format!("{src}: sampled simulation: {e}"));
    let mut out = match a.numeric.as_str() {
        "f32" => export::sil::sampled_report::<f32>(&law, &report, base, &acc).map_err(sim)?,
        q @ ("q15" | "q31") => {
            let word = if q == "q15" { export::fixed::Word::Q15 } else { export::fixed::Word::Q31 };
            let f = export::fixed_law::FixedLaw::new(&law, word)
                .map_err(|e| CliError::input(format!("{src}: --numeric {q}: {e}")))?;
            export::sil::sampled_report_fixed(&f, &report, base, &acc).map_err(sim)?
        }
        _ => export::sil::sampled_report::<f64>(&law, &report, base, &acc).map_err(sim)?,
    };
    let aw = match (law.integral.is_some(), law.back_calculation()) {
        (false, _) => "none (no integral action split off)".to_string(),
        (true, Some((_, tt))) => format!("back-calculation, T_t = {} s", plant::fmt_g(tt)),
        (true, None) => a.anti_windup.clone(),
    };
    out.sampled = Some(moves::SampledLaw { ts_s: ts, numeric: a.numeric.clone(), anti_windup: aw });
    Ok(out)
}
