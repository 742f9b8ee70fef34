//! `flexloop report`: a self-contained report directory (HTML with inline
//! SVG, Markdown summary, comparison JSON, every plot as PNG and SVG),
//! written whole or not at all: rendered into a temporary sibling directory,
//! then renamed to DIR.

use crate::args::ReportArgs;
use crate::files::read_result;
use crate::CliError;
use std::io::Write;
use std::path::{Path, PathBuf};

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
    let result = read_result(&a.result)?;
    // Full model parameters (`models[i].physical`), where the file carries them.
    let physical =
        std::fs::read_to_string(&a.result).map(|t| report::physical_from_json(&t)).unwrap_or_default();
    let opts = report::ReportOptions { torque_limit_nm: a.torque_limit, step_rad: a.step_rad, physical };
    let source = a.result.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let rep = report::build(&result, &source, &opts)
        .map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    write_dir(&a.out, &rep.files, a.force)?;
    crate::outln!("report written to {}", a.out.display());
    for f in &rep.files {
        crate::outln!("  {}", f.name);
    }
    for run in &rep.runs {
        if let Some(n) = &run.note {
            crate::outln!("note ({}): {n}", run.label);
        }
    }
    Ok(())
}

/// DIR must not exist (or, with --force, be a directory that may be replaced).
fn check_target(dir: &Path, force: bool) -> Result<(), CliError> {
    match std::fs::symlink_metadata(dir) {
        Err(_) => Ok(()),
        Ok(m) if m.is_dir() && force => Ok(()),
        Ok(m) if m.is_dir() => {
            Err(CliError::input(format!("{}: already exists (use --force to replace it)", dir.display())))
        }
        Ok(_) => Err(CliError::input(format!("{}: exists and is not a directory", dir.display()))),
    }
}

fn io_err(path: &Path, what: &str, e: std::io::Error) -> CliError {
    CliError { message: format!("{}: cannot {what}: {e}", path.display()), code: 1 }
}

/// Write `files` into a fresh temporary sibling of `dir`, then rename it to
/// `dir` (an existing `dir` is moved aside first and removed after, with force).
fn write_dir(dir: &Path, files: &[report::OutputFile], force: bool) -> Result<(), CliError> {
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = dir
        .file_name()
        .ok_or_else(|| CliError::input(format!("{}: not a directory path", dir.display())))?
        .to_string_lossy()
        .into_owned();
    let pid = std::process::id();
    let tmp: PathBuf = parent.join(format!(".{name}.tmp-{pid}"));
    let old: PathBuf = parent.join(format!(".{name}.old-{pid}"));
    let _ = std::fs::remove_dir_all(&tmp);
    let written = (|| -> Result<(), CliError> {
        std::fs::create_dir(&tmp).map_err(|e| io_err(&tmp, "create directory", e))?;
        for f in files {
            let p = tmp.join(&f.name);
            let mut h = std::fs::File::create(&p).map_err(|e| io_err(&p, "write", e))?;
            h.write_all(&f.bytes).map_err(|e| io_err(&p, "write", e))?;
            h.sync_all().map_err(|e| io_err(&p, "write", e))?;
        }
        check_target(dir, force)?;
        let replaced = dir.exists();
        if replaced {
            std::fs::rename(dir, &old).map_err(|e| io_err(dir, "move aside", e))?;
        }
        if let Err(e) = std::fs::rename(&tmp, dir) {
            if replaced {
                let _ = std::fs::rename(&old, dir);
            }
            return Err(io_err(dir, "create", e));
        }
        if replaced {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    })();
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    written
}
