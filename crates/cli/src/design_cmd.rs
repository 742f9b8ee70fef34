//! `flexloop design`: robust compensator design, comparison and certification.

use crate::args::DesignArgs;
use crate::render::{num, with_unit};
use crate::{files, CliError, EXIT_INFEASIBLE};
use design::{DesignFile, DesignResult};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Result file written when --out is not given.
const DEFAULT_OUT: &str = "flexloop-result.json";
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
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
    // An explicit --out is never overwritten without --force; the default file
    // may replace an earlier flexloop result (and nothing else), so the main job
    // can be run again as it is.
    let (out, force) = match &a.out {
        Some(p) => (p.clone(), a.force),
        None => {
            let p = PathBuf::from(DEFAULT_OUT);
            // Only a whole earlier result file (it parses as one) may be
            // replaced, never a file that merely mentions the format's name.
            let ours = std::fs::symlink_metadata(&p).is_ok()
                && files::read_text(&p)
                    .ok()
                    .is_some_and(|t| design::result_file::ResultFile::from_json(&t).is_ok());
            (p, a.force || ours)
        }
    };
    // Before the search: an existing or unwritable --out fails now, not
    // after minutes of computing.
    files::check_writable(&out, force)?;
    let result = with_progress(|| design::run(&file)).map_err(|e| CliError::input(e.to_string()))?;
    let json = serde_json::to_string_pretty(&result).map_err(|e| CliError::input(e.to_string()))?;
    files::write_atomic(&out, json.as_bytes(), force)?;
    if a.json {
        crate::outln!("{json}");
    } else {
        print_report(&result, &file);
        crate::outln!();
        crate::outln!("result written to {}", out.display());
    }
    if !result.certified {
        return Err(CliError {
            message: format!(
                "specification not met: {} (best design found written to {})",
                result.binding_requirement.clone().unwrap_or_else(|| "unknown requirement".into()),
                out.display()
            ),
            code: EXIT_INFEASIBLE,
        });
    }
    Ok(())
}

/// Show elapsed time on stderr while `f` runs, after one second, when stderr is a terminal.
fn with_progress<T>(f: impl FnOnce() -> T) -> T {
    if !std::io::stderr().is_terminal() {
        return f();
    }
    let done = Arc::new(AtomicBool::new(false));
    let flag = done.clone();
    let start = Instant::now();
    let h = std::thread::spawn(move || {
        let spin = ['|', '/', '-', '\\'];
        let mut i = 0;
        while !flag.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(100));
            let t = start.elapsed().as_secs_f64();
            if t > 1.0 {
                eprint!("\r{} designing… {:.1} s", spin[i % 4], t);
                i += 1;
            }
        }
        if start.elapsed().as_secs_f64() > 1.0 {
            eprint!("\r{:40}\r", "");
        }
    });
    let out = f();
    done.store(true, Ordering::Relaxed);
    let _ = h.join();
    out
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

fn print_report(r: &DesignResult, file: &DesignFile) {
    crate::outln!(
        "flexloop design — structure {} ({} model{})",
        r.structure,
        r.models.len(),
        if r.models.len() == 1 { "" } else { "s" }
    );
    crate::outln!("C(s) = {}", r.formula);
    for p in &r.parameters {
        crate::outln!("  {:<18} = {:>12} {}", p.name, num(Some(p.value)), p.unit);
    }
    crate::outln!(
        "controller: num = {:?}\n            den = {:?}",
        r.controller.num.iter().map(|v| num(Some(*v))).collect::<Vec<_>>(),
        r.controller.den.iter().map(|v| num(Some(*v))).collect::<Vec<_>>()
    );
    crate::outln!();
    crate::outln!("Open loop (plant alone, unity feedback) vs compensated loop");
    crate::outln!(
        "{:>10} | {:>10} {:>9} {:>9} | {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "model",
        "plant GM",
        "plant PM",
        "plant CL",
        "GM dB",
        "PM °",
        "Ts s",
        "OS %",
        "Ms",
        "min ζ",
        "CL"
    );
    for m in &r.models {
        let g = plant::TransferFunction::new(&m.plant.num, &m.plant.den).ok();
        let before = g.as_ref().and_then(|g| plant::margins::margins(g).ok());
        let e = &m.evaluation;
        crate::outln!(
            "{:>10} | {:>10} {:>9} {:>9} | {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
            m.label,
            before.as_ref().map(|b| num(b.gain_margin_db)).unwrap_or("—".into()),
            before.as_ref().map(|b| num(b.phase_margin_deg)).unwrap_or("—".into()),
            before.as_ref().map(|b| b.closed_loop_stability.to_string()).unwrap_or("—".into()),
            num(e.gain_margin_db),
            num(e.phase_margin_deg),
            e.settling_time_s.map(|v| fixed(v, 3)).unwrap_or("∞".into()),
            e.overshoot_pct.map(|v| fixed(v, 2)).unwrap_or("—".into()),
            e.ms.map(|v| fixed(v, 3)).unwrap_or("—".into()),
            format!("{:.2e}", e.min_damping_ratio),
            e.stability
        );
    }
    let zmin = r.models.iter().map(|m| m.evaluation.min_damping_ratio).fold(f64::INFINITY, f64::min);
    if zmin < 0.01 && r.requirements.min_damping_ratio.is_none() {
        crate::outln!(
            "note: the least damped closed-loop pole has ζ = {zmin:.2e}: a mode is left nearly undamped (typically \
             controller zeros cancelling a plant mode). Reference steps settle, but disturbances ring and small \
             parameter changes can destabilize it (check with `flexloop sweep`); set requirements.min_damping_ratio \
             or widen the model set to rule this out."
        );
    }
    crate::outln!();
    crate::outln!("Certification (exact check on every model)");
    for m in &r.models {
        for c in &m.evaluation.checks {
            crate::outln!(
                "  {:>10}  {:<24} {:<44} achieved {:>12}  {}{}",
                m.label,
                c.requirement,
                c.required,
                num(c.achieved),
                if c.pass { "PASS" } else { "FAIL" },
                c.note.as_ref().map(|n| format!("  ({n})")).unwrap_or_default()
            );
        }
    }
    crate::outln!();
    crate::outln!(
        "worst-case {:?}: {}   certified: {}",
        file.design.objective,
        with_unit(r.worst_objective, "", "—"),
        if r.certified { "YES" } else { "NO" }
    );
    let o = &r.optimizer;
    crate::outln!(
        "optimizer: {} (best from {}), {} evaluations, {:.2} s wall",
        o.path,
        o.best_start,
        o.evaluations,
        o.wall_time_s
    );
    if let Some(c) = &r.convex {
        match &c.error {
            Some(e) => crate::outln!("convex path (clarabel SOCP): no design ({e})"),
            None => crate::outln!(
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
