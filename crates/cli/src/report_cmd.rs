//! `flexloop report`: a self-contained report directory (HTML with inline
//! SVG, Markdown summary, comparison JSON, every plot as PNG and SVG),
//! written whole or not at all: rendered into a temporary sibling directory,
//! then renamed to DIR.

use crate::args::ReportArgs;
use crate::files::{self, read_result, REPORT_MARKER};
use crate::CliError;
use std::io::Write;
use std::path::Path;

pub fn run(a: &ReportArgs) -> Result<(), CliError> {
    // The flags first, so that their errors name the flag rather than the file.
    if let Some(t) = a.torque_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(CliError::input(format!(
                "--torque-limit: {t} N·m is invalid (must be finite and > 0)"
            )));
        }
    }
    if let Some(s) = a.step_rad {
        if !(s.is_finite() && s != 0.0) {
            return Err(CliError::input(format!(
                "--step-rad: {s} rad is not a usable reference step (must be finite and non-zero)"
            )));
        }
    }
    check_target(&a.out, a.force)?;
    let mut result = read_result(&a.result)?;
    // Full model parameters (`models[i].physical`), where the file carries them.
    let mut physical =
        std::fs::read_to_string(&a.result).map(|t| report::physical_from_json(&t)).unwrap_or_default();
    // --torque-limit is what the nonlinear runs use: it replaces a limit the
    // plant has (a what-if on the motor), and the report says so.
    let mut replaced: Vec<f64> = Vec::new();
    if let Some(t) = a.torque_limit {
        let mut set = |l: &mut Option<f64>| {
            if let Some(old) = l.replace(t) {
                if old != t && !replaced.contains(&old) {
                    replaced.push(old);
                }
            }
        };
        if let design::model_set::PlantSpec::FlexibleJoint(fj) = &mut result.plant {
            set(&mut fj.torque_limit_nm);
        }
        for p in physical.iter_mut().flatten() {
            set(&mut p.arm.torque_limit_nm);
        }
    }
    let opts = report::ReportOptions { torque_limit_nm: a.torque_limit, step_rad: a.step_rad, physical };
    let source = a.result.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let rep = report::build(&result, &source, &opts)
        .map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    write_dir(&a.out, &rep.files, a.force)?;
    crate::outln!("report written to {}", a.out.display());
    for f in &rep.files {
        crate::outln!("  {}", f.name);
    }
    if let (Some(t), false) = (a.torque_limit, replaced.is_empty()) {
        let old: Vec<String> = replaced.iter().map(|v| format!("{} N·m", plant::fmt_g(*v))).collect();
        crate::outln!(
            "note: --torque-limit {} N·m replaces the plant's motor torque limit {} in the nonlinear runs",
            plant::fmt_g(t),
            old.join(", ")
        );
    }
    for run in &rep.runs {
        if let Some(n) = &run.note {
            crate::outln!("note ({}): {n}", run.label);
        }
    }
    Ok(())
}

/// True when `dir` is an earlier flexloop report (it holds [`REPORT_MARKER`]
/// as a regular file).
fn is_report_dir(dir: &Path) -> bool {
    std::fs::symlink_metadata(dir.join(REPORT_MARKER)).is_ok_and(|m| m.is_file())
}

/// DIR must not exist, or, with --force, be an earlier flexloop report.
fn check_target(dir: &Path, force: bool) -> Result<(), CliError> {
    match std::fs::symlink_metadata(dir) {
        Err(_) => Ok(()),
        Ok(m) if m.is_dir() && force && is_report_dir(dir) => Ok(()),
        Ok(m) if m.is_dir() && force => Err(CliError::input(format!(
            "{}: is not a flexloop report directory (no {REPORT_MARKER} file): --force replaces only an earlier report",
            dir.display()
        ))),
        Ok(m) if m.is_dir() => {
            Err(CliError::input(format!("{}: already exists (use --force to replace it)", dir.display())))
        }
        Ok(_) => Err(CliError::input(format!("{}: exists and is not a directory", dir.display()))),
    }
}

fn io_err(path: &Path, what: &str, e: std::io::Error) -> CliError {
    files::io_error(path, what, e)
}

/// Write `files` (and the marker) into a fresh hidden temporary sibling of
/// `dir`, then publish it: by an atomic no-clobber rename when `dir` does
/// not exist (of concurrent runs one wins, the others say it exists), or,
/// with force over an earlier report, by moving that one aside first and
/// removing it after. Stale temporaries of killed runs are removed first.
fn write_dir(dir: &Path, files: &[report::OutputFile], force: bool) -> Result<(), CliError> {
    let parent = files::parent_dir(dir);
    if dir.file_name().is_none() {
        return Err(CliError::input(format!("{}: not a directory path", dir.display())));
    }
    files::clean_stale_temps(parent, REPORT_MARKER);
    let tmp = files::fresh_temp(parent, |p| std::fs::create_dir(p))
        .map_err(|e| io_err(dir, "create directory", e))?;
    let written = (|| -> Result<(), CliError> {
        // The marker first: a killed run's directory is recognisable as ours.
        let marker = tmp.join(REPORT_MARKER);
        std::fs::write(&marker, b"flexloop report directory\n").map_err(|e| io_err(&marker, "write", e))?;
        for f in files {
            let p = tmp.join(&f.name);
            let mut h = std::fs::File::create(&p).map_err(|e| io_err(&p, "write", e))?;
            h.write_all(&f.bytes).map_err(|e| io_err(&p, "write", e))?;
            h.sync_all().map_err(|e| io_err(&p, "write", e))?;
        }
        check_target(dir, force)?;
        if std::fs::symlink_metadata(dir).is_err() {
            return files::rename_noreplace(&tmp, dir).map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    CliError::input(format!("{}: already exists (use --force to replace it)", dir.display()))
                } else {
                    io_err(dir, "create", e)
                }
            });
        }
        let old = files::fresh_temp(parent, |p| files::rename_noreplace(dir, p))
            .map_err(|e| io_err(dir, "move aside", e))?;
        if let Err(e) = files::rename_noreplace(&tmp, dir) {
            let _ = std::fs::rename(&old, dir);
            return Err(io_err(dir, "create", e));
        }
        let _ = std::fs::remove_dir_all(&old);
        Ok(())
    })();
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    written
}
