//! `flexloop design`: robust compensator design, comparison and certification.

use crate::args::DesignArgs;
use crate::layout::{Align, Kind, Table};
use crate::render::{num, with_unit};
use crate::{files, CliError, EXIT_INFEASIBLE};
use design::{DesignFile, DesignResult};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Result file written when --out is not given.
const DEFAULT_OUT: &str = "flexloop-result.json";
use std::time::{Duration, Instant};

pub fn run(a: &DesignArgs) -> Result<(), CliError> {
    let mut file = match &a.file {
        Some(p) => files::read_design_file(p)?,
        None => DesignFile::paper_robust(),
    };
    if let Some(s) = &a.structure {
        file.design.structure = s.clone();
    }
    if let Some(seed) = a.seed {
        file.design.search.seed = seed;
    }
    let (out, force) = output_path(a.output.out.as_ref(), a.output.force);
    // Before the search: an existing or unwritable --out fails now, not
    // after minutes of computing.
    files::check_writable(&out, force)?;
    let result = run_design(&file, a.progress).map_err(|e| CliError::input(e.to_string()))?;
    write_and_print(&result, &file, &out, force, a.output.json, a.output.verbose)
}

/// Where the result goes and whether it may replace a file there. An
/// explicit --out is never overwritten without --force; the default file
/// may replace an earlier flexloop result (and nothing else), so the main
/// job can be run again as it is.
pub(crate) fn output_path(out: Option<&PathBuf>, force: bool) -> (PathBuf, bool) {
    match out {
        Some(p) => (p.clone(), force),
        None => {
            let p = PathBuf::from(DEFAULT_OUT);
            // Only a whole earlier result file (it parses as one) may be
            // replaced, never a file that merely mentions the format's name.
            let ours = std::fs::symlink_metadata(&p).is_ok()
                && files::read_text(&p)
                    .ok()
                    .is_some_and(|t| design::result_file::ResultFile::from_json(&t).is_ok());
            (p, force || ours)
        }
    }
}

/// Write `result` to `out`, print it (the text report, or the JSON with
/// `json`), and fail with [`EXIT_INFEASIBLE`] naming the failing
/// requirements when it is not certified.
pub(crate) fn write_and_print(
    result: &DesignResult,
    file: &DesignFile,
    out: &std::path::Path,
    force: bool,
    json_out: bool,
    verbose: bool,
) -> Result<(), CliError> {
    let json = serde_json::to_string_pretty(result).map_err(|e| CliError::input(e.to_string()))?;
    files::write_atomic(out, json.as_bytes(), force)?;
    if json_out {
        crate::outln!("{json}");
        // On stderr: stdout is the JSON alone. A run that fails says it in
        // its one error line below instead.
        if result.certified {
            crate::err_line(format_args!("result written to {}", out.display()));
        }
    } else {
        print_report(result, file, verbose);
        crate::outln!();
        crate::outln!("result written to {}", out.display());
    }
    if !result.certified {
        let names: Vec<String> = failing_requirements(result);
        let degenerate = degenerate_signs(result);
        return Err(CliError {
            message: format!(
                "specification not met: {} failing ({}){} ({} written to {})",
                names.len(),
                names.join(", "),
                if degenerate.is_empty() {
                    String::new()
                } else {
                    format!("; degenerate: {}", degenerate.join(", "))
                },
                if given(result) { "result" } else { "best design found" },
                out.display()
            ),
            code: EXIT_INFEASIBLE,
        });
    }
    Ok(())
}

/// Run the design showing its stage: on a terminal a spinner with the
/// elapsed time and the current stage (indicatif); otherwise, with
/// `--progress`, one `flexloop: progress: [t s] stage` line per stage on
/// stderr (without it nothing, so that a failing run's stderr stays one line).
fn run_design(file: &DesignFile, lines: bool) -> Result<DesignResult, design::design::DesignError> {
    use std::io::Write;
    let start = Instant::now();
    if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new_spinner();
        if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {elapsed:>4} {msg}") {
            pb.set_style(style);
        }
        pb.enable_steady_tick(Duration::from_millis(120));
        let r = design::run_with_progress(file, &|stage| pb.set_message(stage.to_string()));
        pb.finish_and_clear();
        return r;
    }
    if lines {
        return design::run_with_progress(file, &|stage| {
            let _ = writeln!(
                std::io::stderr(),
                "flexloop: progress: [{:.1} s] {stage}",
                start.elapsed().as_secs_f64()
            );
        });
    }
    design::run(file)
}

/// `v` with `decimals` decimals when finite and of ordinary size, else as
/// [`num`] prints it ("∞" for an infinite Ms, never "inf"; 1e300 in
/// scientific notation, never 300 digits).
fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() < 1e6 {
        format!("{v:.decimals$}")
    } else {
        num(Some(v))
    }
}

/// True for a result of `flexloop evaluate` (a given controller, no search).
fn given(r: &DesignResult) -> bool {
    r.optimizer.best_start == design::optimize::StartKind::Given
}

fn print_report(r: &DesignResult, file: &DesignFile, verbose: bool) {
    crate::textln!(
        "flexloop {} — structure {} ({} model{})",
        if given(r) { "evaluate" } else { "design" },
        r.structure,
        r.models.len(),
        if r.models.len() == 1 { "" } else { "s" }
    );
    let two_dof = r.controller.motor.is_some()
        || r.controller
            .reference
            .as_ref()
            .is_some_and(|c| c.num != r.controller.num || c.den != r.controller.den);
    if two_dof {
        crate::textln!("control law: {}", r.formula);
    } else {
        crate::textln!("C(s) = {}", r.formula);
    }
    let arm = matches!(r.plant, design::model_set::PlantSpec::FlexibleJoint(_));
    for p in &r.parameters {
        let unit = design::structure::parameter_unit(&p.name, &p.unit, arm);
        crate::textln!("  {:<18} = {:>12} {}", p.name, num(Some(p.value)), unit);
    }
    let coeffs = |v: &[f64]| v.iter().map(|v| num(Some(*v))).collect::<Vec<_>>();
    if two_dof {
        let (link, motor, reference) = (&r.controller.link, &r.controller.motor, &r.controller.reference);
        for (name, c) in [("C_link", link), ("C_motor", motor), ("C_r", reference)] {
            if let Some(c) = c {
                crate::textln!("{name:<8} num = {:?}\n         den = {:?}", coeffs(&c.num), coeffs(&c.den));
            }
        }
    } else {
        crate::textln!(
            "controller: num = {:?}\n            den = {:?}",
            coeffs(&r.controller.num),
            coeffs(&r.controller.den)
        );
    }
    crate::outln!();
    crate::textln!("Open loop (plant alone, unity feedback) vs compensated loop");
    let mut t = Table::new("")
        .col("model", Kind::Key, Align::Right)
        .sep(" | ")
        .col("plant GM", Kind::Num, Align::Right)
        .col("plant PM", Kind::Num, Align::Right)
        .col("plant CL", Kind::Num, Align::Right)
        .sep(" | ")
        .col("GM dB", Kind::Num, Align::Right)
        .col("PM ° ±", Kind::Num, Align::Right)
        .col("Ts s", Kind::Num, Align::Right)
        .col("OS %", Kind::Num, Align::Right)
        .col("Ms", Kind::Num, Align::Right)
        .col("min ζ", Kind::Num, Align::Right)
        .col("CL", Kind::Num, Align::Left);
    for m in &r.models {
        let g = plant::TransferFunction::new(&m.plant.num, &m.plant.den).ok();
        let before = g.as_ref().and_then(|g| plant::margins(g).ok());
        let e = &m.evaluation;
        t.row([
            m.label.clone(),
            before.as_ref().map(|b| num(b.gain_margin_db)).unwrap_or("—".into()),
            before.as_ref().map(|b| num(b.phase_margin_deg)).unwrap_or("—".into()),
            before.as_ref().map(|b| b.closed_loop_stability.to_string()).unwrap_or("—".into()),
            num(e.gain_margin_db),
            num(e.phase_margin_deg),
            e.settling_time_s.map(|v| fixed(v, 3)).unwrap_or("∞".into()),
            e.overshoot_pct.map(|v| fixed(v, 2)).unwrap_or("—".into()),
            e.ms.map(|v| fixed(v, 3)).unwrap_or("—".into()),
            format!("{:.2e}", e.min_damping_ratio),
            e.stability.to_string(),
        ]);
    }
    t.print();
    let zmin = r.models.iter().map(|m| m.evaluation.min_damping_ratio).fold(f64::INFINITY, f64::min);
    if zmin < 0.01 && r.requirements.min_damping_ratio.is_none() {
        crate::textln!(
            "note: the least damped closed-loop pole has ζ = {zmin:.2e}: a mode is left nearly undamped (typically \
             controller zeros cancelling a plant mode). Reference steps settle, but disturbances ring and small \
             parameter changes can destabilize it (check with `flexloop sweep`); set requirements.min_damping_ratio \
             or widen the model set to rule this out."
        );
    }
    crate::outln!();
    print_certification(r, verbose);
    crate::outln!();
    crate::textln!(
        "worst-case {} over the scenarios: {}{}",
        objective_name(file.design.objective),
        with_unit(r.worst_objective, objective_unit(file.design.objective), "—"),
        r.box_check
            .as_ref()
            .and_then(|b| b.worst_objective.as_ref())
            .map(|w| format!(
                "; over the box: {} at {}",
                with_unit(w.value, objective_unit(file.design.objective), "—"),
                w.at
            ))
            .unwrap_or_default()
    );
    crate::textln!("certified: {} — {}", if r.certified { "YES" } else { "NO" }, r.certification_method);
    for w in &r.warnings {
        crate::textln!("warning: {w}");
    }
    if let Some(b) = r.uncertainty_box.as_ref().filter(|b| b.is_continuous()) {
        // What the certificate covers of the arm's moves: the linearization
        // about the link angle q has gravity stiffness M·g·l·cos q.
        let fmt_g = |x: f64| num(Some(x));
        if let (Some((lo, hi)), Some(arm)) = (b.gravity_stiffness_range_nm_per_rad(), b.arm()) {
            let gl = arm.g_m_s2 * arm.l_m;
            if gl > 0.0 {
                crate::textln!(
                "scope: gravity stiffness M·g·l·cos q0 from {} to {} N·m/rad (M·cos q0 from {} to {} kg at l = {} m); \
                 a move of the arm along which M·cos q leaves that range is outside the certificate",
                fmt_g(lo),
                fmt_g(hi),
                fmt_g(lo / gl),
                fmt_g(hi / gl),
                fmt_g(arm.l_m)
            );
            } else {
                crate::textln!(
                "scope: no gravity stiffness (g = 0 m/s²: a horizontal arm), so every move and payload has the model the certificate covers"
            );
            }
        }
    }
    if !r.certified {
        crate::textln!("failing ({}):", r.failing.len());
        for f in &r.failing {
            crate::textln!("  - {f}");
        }
    }
    let o = &r.optimizer;
    if given(r) {
        crate::textln!("no search: the controller was evaluated as given ({:.2} s wall)", o.wall_time_s);
        return;
    }
    crate::textln!(
        "optimizer: {} (best from {}), {} evaluations, {:.2} s wall",
        o.path,
        o.best_start,
        o.evaluations,
        o.wall_time_s
    );
    if let Some(c) = &r.convex {
        match &c.error {
            Some(e) => crate::textln!("convex path (clarabel SOCP): no design ({e})"),
            None => crate::textln!(
                "convex path (clarabel SOCP): {} in {:.2} s, certified: {}, worst-case objective {}",
                c.parameters
                    .iter()
                    .map(|p| format!("{}={}", p.name, num(Some(p.value))))
                    .collect::<Vec<_>>()
                    .join(" "),
                c.wall_time_s,
                c.certified,
                num(c.worst_objective)
            ),
        }
    }
}

/// Names of the failing requirements, each once, in the order found.
/// What makes a failed result degenerate rather than merely short of the
/// specification, for the exit line: a closed loop exactly on the stability
/// boundary (the limit a vanishing gain tends to), parameters the search
/// left at a bound of their range.
fn degenerate_signs(r: &DesignResult) -> Vec<String> {
    let mut out = Vec::new();
    let marginal: Vec<&str> = r
        .models
        .iter()
        .filter(|m| m.evaluation.stability == plant::Stability::Marginal)
        .map(|m| m.label.as_str())
        .collect();
    if let Some(first) = marginal.first() {
        out.push(match marginal.len() {
            1 => format!("marginal closed loop at {first}"),
            n => format!("marginal closed loop at {first} and {} more", n - 1),
        });
    }
    let at_bound = r.warnings.iter().filter(|w| design::design::is_at_bound_warning(w)).count();
    if at_bound > 0 {
        out.push(format!(
            "{at_bound} parameter{} at {} search bound{}",
            if at_bound == 1 { "" } else { "s" },
            if at_bound == 1 { "its" } else { "their" },
            if at_bound == 1 { "" } else { "s" }
        ));
    }
    out
}

fn failing_requirements(r: &DesignResult) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    let mut add = |n: &str| {
        if !names.iter().any(|x| x == n) {
            names.push(n.to_string());
        }
    };
    for m in &r.models {
        for c in m.evaluation.checks.iter().filter(|c| !c.pass) {
            add(c.requirement);
        }
    }
    if let Some(b) = &r.box_check {
        for w in b.failing() {
            add(&w.requirement);
        }
    }
    if r.nonlinear.as_ref().is_some_and(|n| !n.pass) {
        add("nonlinear");
    }
    if r.moves.as_ref().is_some_and(|m| m.iter().any(|m| !m.pass)) {
        add("move");
    }
    names
}

fn objective_name(o: design::spec::Objective) -> &'static str {
    match o {
        design::spec::Objective::SettlingTime => "reference settling time (2 %)",
        design::spec::Objective::Iae => "reference IAE",
        design::spec::Objective::DisturbanceIae => "load-disturbance IAE",
        design::spec::Objective::DisturbanceSettling => "disturbance settling time",
    }
}

fn objective_unit(o: design::spec::Objective) -> &'static str {
    match o {
        design::spec::Objective::SettlingTime => "s",
        design::spec::Objective::Iae => "rad·s",
        design::spec::Objective::DisturbanceIae => "rad·s/(N·m)",
        design::spec::Objective::DisturbanceSettling => "s",
    }
}

/// A value with enough digits to show why a bound fails: 6 significant
/// digits, 10 when it sits within 1e-4 (relative, `margin` being the signed
/// normalized distance to the bound) of the bound.
fn exact_enough(v: Option<f64>, margin: f64) -> String {
    match v {
        Some(x) if x.is_finite() && margin.abs() < 1e-4 && x != 0.0 => {
            let digits = (9 - x.abs().log10().floor() as i32).clamp(0, 16) as usize;
            format!("{x:.digits$}")
        }
        other => num(other),
    }
}

/// Per requirement: the bound, the worst value over the scenarios and over
/// the box with where it occurs, and the verdict; then the nonlinear runs.
fn print_certification(r: &DesignResult, verbose: bool) {
    crate::textln!("Certification: every requirement, worst case (exact checks)");
    let mut names: Vec<(&'static str, String)> = Vec::new();
    for m in &r.models {
        for c in &m.evaluation.checks {
            if !names.iter().any(|(n, _)| *n == c.requirement) {
                names.push((c.requirement, c.required.clone()));
            }
        }
    }
    let mut t = Table::new("  ")
        .col("requirement", Kind::Key, Align::Left)
        .col("bound", Kind::Text, Align::Left)
        .col("worst scenario", Kind::Num, Align::Right)
        .col("at", Kind::Num, Align::Left)
        .col("worst in box", Kind::Num, Align::Right)
        .col("at", Kind::Num, Align::Left)
        .col("verdict", Kind::Text, Align::Left);
    for (name, required) in &names {
        let mut worst: Option<(&design::evaluate::Check, &str)> = None;
        for m in &r.models {
            if let Some(c) = m.evaluation.checks.iter().find(|c| c.requirement == *name) {
                if worst.is_none_or(|(w, _)| c.margin > w.margin) {
                    worst = Some((c, m.label.as_str()));
                }
            }
        }
        let bw = r.box_check.as_ref().and_then(|b| b.worst.iter().find(|w| w.requirement == *name));
        let pass = worst.is_none_or(|(c, _)| c.pass) && bw.is_none_or(|w| w.pass);
        let (sv, sat) =
            worst.map_or(("—".to_string(), ""), |(c, at)| (exact_enough(c.achieved, c.margin), at));
        let (bv, bat) = bw
            .map_or(("—".to_string(), String::new()), |w| (exact_enough(w.value, w.margin), w.at.clone()));
        let note = worst.and_then(|(c, _)| c.note.clone()).map(|n| format!("  ({n})")).unwrap_or_default();
        t.row([
            name.to_string(),
            required.clone(),
            sv,
            sat.to_string(),
            bv,
            bat,
            format!("{}{note}", if pass { "PASS" } else { "FAIL" }),
        ]);
    }
    t.print();
    if let Some(n) = &r.nonlinear {
        crate::textln!(
            "  nonlinear arm (sin qa, ±{} N·m): steps {:?} rad at {}, 2 % settling ≤ {} s, overshoot ≤ {} %",
            n.acceptance.torque_limit_nm,
            n.acceptance.steps_rad,
            n.arms_text(),
            n.acceptance.max_settling_time_s,
            n.acceptance.max_overshoot_pct
        );
        crate::render::nonlinear_runs(n, "    ");
    }
    for m in r.moves.iter().flatten() {
        match (&m.report, &m.refused) {
            (Some(rep), _) => {
                let worst = |f: &dyn Fn(&design::moves::MoveRun) -> Option<f64>| {
                    rep.runs.iter().map(f).try_fold(0.0_f64, |a, v| v.map(|v| a.max(v)))
                };
                crate::textln!(
                    "  planned move 0 → {} rad in {} s (flat feedforward): worst settling {} s, overshoot {} %, peak |τ| {} N·m over {} arms — {}",
                    num(Some(m.to_rad)),
                    num(Some(rep.trajectory.duration_s)),
                    worst(&|r| r.settling_time_s).map_or("never".into(), |v| num(Some(v))),
                    num(worst(&|r| Some(r.overshoot_pct))),
                    num(worst(&|r| Some(r.peak_torque_nm))),
                    rep.runs.len(),
                    if m.pass { "PASS" } else { "FAIL" }
                );
            }
            (None, Some(why)) => {
                crate::textln!("  planned move 0 → {} rad: refused — {why}", num(Some(m.to_rad)))
            }
            (None, None) => {}
        }
    }
    if verbose {
        crate::outln!();
        crate::textln!("Every requirement on every scenario");
        let mut t = Table::new("  ")
            .col("model", Kind::Key, Align::Right)
            .col("requirement", Kind::Key, Align::Left)
            .col("bound", Kind::Text, Align::Left)
            .col("achieved", Kind::Num, Align::Right)
            .col("verdict", Kind::Text, Align::Left);
        for m in &r.models {
            for c in &m.evaluation.checks {
                t.row([
                    m.label.clone(),
                    c.requirement.to_string(),
                    c.required.clone(),
                    exact_enough(c.achieved, c.margin),
                    format!(
                        "{}{}",
                        if c.pass { "PASS" } else { "FAIL" },
                        c.note.as_ref().map(|n| format!("  ({n})")).unwrap_or_default()
                    ),
                ]);
            }
        }
        t.print();
    }
}
