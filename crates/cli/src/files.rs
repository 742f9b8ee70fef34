//! Reading input files and writing outputs whole or not at all.

use crate::CliError;
use std::io::Write;
use std::path::Path;

/// The marker file every report directory holds: `--force` replaces only a
/// directory that has it (an earlier flexloop report), never anything else,
/// and [`clean_stale_temps`] removes a stale temporary directory only when
/// it holds it.
pub const REPORT_MARKER: &str = ".flexloop-report";

/// Largest input file read (design files, RESULT.json, plant files), bytes:
/// far above any real one (a 10,000-model result is a few MB), small enough
/// that a wrong path (`/dev/zero`, a disk image) fails at once.
pub const MAX_INPUT_BYTES: u64 = 64 * 1024 * 1024;

/// An I/O failure on `path` (exit code [`crate::EXIT_IO`]).
pub fn io_error(path: &Path, what: &str, e: std::io::Error) -> CliError {
    CliError { message: format!("{}: cannot {what}: {e}", path.display()), code: crate::EXIT_IO }
}

/// Read a UTF-8 text file, naming it in the error. Only regular files of at
/// most [`MAX_INPUT_BYTES`] are read (a device, FIFO or directory is refused,
/// so `--plant /dev/zero` cannot hang or fill memory).
pub fn read_text(path: &Path) -> Result<String, CliError> {
    use std::io::Read;
    let bad = |why: String| CliError::input(format!("{}: cannot read: {why}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| bad(e.to_string()))?;
    if !meta.is_file() {
        return Err(bad("not a regular file".into()));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(bad(format!(
            "{} bytes is more than the {MAX_INPUT_BYTES}-byte limit for input files",
            meta.len()
        )));
    }
    let f = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
    let mut buf = Vec::new();
    f.take(MAX_INPUT_BYTES + 1).read_to_end(&mut buf).map_err(|e| bad(e.to_string()))?;
    if buf.len() as u64 > MAX_INPUT_BYTES {
        return Err(bad(format!("more than the {MAX_INPUT_BYTES}-byte limit for input files")));
    }
    String::from_utf8(buf).map_err(|_| bad("not UTF-8 text".into()))
}

/// Read and validate a design result (RESULT.json) for compare, export,
/// report and sweep; every failure is one line naming the file and the field.
pub fn read_result(path: &Path) -> Result<design::result_file::ResultFile, CliError> {
    let text = read_text(path)?;
    let r = design::result_file::ResultFile::from_json(&text)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    // Parameters edited apart from the coefficients (or the reverse) would
    // put two controllers into every output: refused, naming both.
    export::consistency::check_parameters(&r)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    Ok(r)
}

/// Parse a design file (TOML). Errors name the file, the line and the key.
pub fn read_design_file(path: &Path) -> Result<design::DesignFile, CliError> {
    let text = read_text(path)?;
    let f = parse_design_file(path, &text)?;
    // [models] keys are checked against the plant (a named parameter is one
    // the plant declares), which the parser cannot do: the error names the
    // key's line as the parser's own errors do.
    if let Err(e) = f.models.params(&f.plant) {
        let line = match &e {
            plant::PlantError::Invalid { field, .. } => {
                field.strip_prefix("models.").and_then(|k| line_of_key(&text, "models", k))
            }
            _ => None,
        };
        return Err(match line {
            Some(n) => CliError::input(format!("{}: line {n}: {e}", path.display())),
            None => CliError::input(format!("{}: {e}", path.display())),
        });
    }
    Ok(f)
}

/// The 1-based line of `key = …` in the table `[table]` of a TOML text (a
/// plain scan: the file has already parsed), None when not found there.
fn line_of_key(text: &str, table: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(h) = t.strip_prefix('[').and_then(|h| h.split(']').next()) {
            current = h.trim().to_string();
        } else if current == table {
            let k = t.split('=').next().unwrap_or("").trim().trim_matches(|c| c == '"' || c == '\'');
            if t.contains('=') && k == key {
                return Some(i + 1);
            }
        }
    }
    None
}

/// Parse a design file's text, a failure naming its line and key.
fn parse_design_file(path: &Path, text: &str) -> Result<design::DesignFile, CliError> {
    toml::from_str::<design::DesignFile>(text).map_err(|e| {
        // One line: the parser's message can span several.
        let msg = e.message().lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ");
        match e.span() {
            Some(span) => {
                let start = span.start.min(text.len());
                let line_no = text[..start].matches('\n').count() + 1;
                let line = text.lines().nth(line_no - 1).unwrap_or("");
                // Name the key when the message does not (e.g. a wrong type).
                let key = line
                    .split_once('=')
                    .map(|(k, _)| k.trim())
                    .filter(|k| !k.is_empty() && !msg.contains(*k));
                match key {
                    Some(k) => CliError::input(format!("{}: line {line_no}: {k}: {msg}", path.display())),
                    None => CliError::input(format!("{}: line {line_no}: {msg}", path.display())),
                }
            }
            None => CliError::input(format!("{}: {msg}", path.display())),
        }
    })
}

/// The directory an output path lives in ("." for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// A fresh hidden temporary path in `dir` (created by `make`, which must fail
/// with `AlreadyExists` when the name is taken): `.flexloop-<pid>-<n>.tmp`,
/// short whatever the target's name (a 250-byte file name still works).
pub fn fresh_temp(
    dir: &Path,
    mut make: impl FnMut(&Path) -> std::io::Result<()>,
) -> std::io::Result<std::path::PathBuf> {
    let pid = std::process::id();
    for n in 0..1000 {
        let p = dir.join(format!(".flexloop-{pid}-{n}.tmp"));
        match make(&p) {
            Ok(()) => return Ok(p),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::new(std::io::ErrorKind::AlreadyExists, "no free temporary name"))
}

/// Rename `from` to `to` only if `to` does not exist, atomically
/// (renameat2 with RENAME_NOREPLACE on Linux; elsewhere, or on a file
/// system without it, link(2) for files, which is atomic as well, and for
/// directories a check before the rename). Err(AlreadyExists) when `to`
/// exists: of concurrent writers exactly one succeeds.
pub fn rename_noreplace(from: &Path, to: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::ffi::CString;
        use std::os::unix::ffi::OsStrExt;
        let a = CString::new(from.as_os_str().as_bytes())?;
        let b = CString::new(to.as_os_str().as_bytes())?;
        // SAFETY: two valid NUL-terminated paths; no memory is shared.
        let r = unsafe {
            libc::renameat2(libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), libc::RENAME_NOREPLACE)
        };
        if r == 0 {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::EOPNOTSUPP) => {}
            _ => return Err(e),
        }
    }
    if from.is_dir() {
        if std::fs::symlink_metadata(to).is_ok() {
            return Err(std::io::Error::new(std::io::ErrorKind::AlreadyExists, "exists"));
        }
        return std::fs::rename(from, to);
    }
    std::fs::hard_link(from, to)?;
    std::fs::remove_file(from)
}

/// Remove the hidden temporaries (`.flexloop-PID-N.tmp`, see
/// [`fresh_temp`]) that a killed run left in `dir`: those whose process is
/// gone (no /proc/PID; Linux only, elsewhere nothing is removed). A file of
/// that name is removed; a directory only when it holds the report marker
/// `marker` (so nothing but flexloop's own output is ever deleted).
pub fn clean_stale_temps(dir: &Path, marker: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(".flexloop-").and_then(|r| r.strip_suffix(".tmp")) else {
            continue;
        };
        let Some((pid, n)) = rest.split_once('-') else { continue };
        let (Ok(pid), Ok(_)) = (pid.parse::<u32>(), n.parse::<u32>()) else { continue };
        if pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists() {
            continue;
        }
        let path = e.path();
        match std::fs::symlink_metadata(&path) {
            Ok(m) if m.is_file() => {
                let _ = std::fs::remove_file(&path);
            }
            Ok(m)
                if m.is_dir() && std::fs::symlink_metadata(path.join(marker)).is_ok_and(|m| m.is_file()) =>
            {
                let _ = std::fs::remove_dir_all(&path);
            }
            _ => {}
        }
    }
}

/// The refusal to replace an existing `path`; a dangling symbolic link says so.
fn exists_error(path: &Path) -> CliError {
    let dangling =
        std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) && !path.exists();
    if dangling {
        let target = std::fs::read_link(path).map(|t| t.display().to_string()).unwrap_or_default();
        CliError::input(format!(
            "{}: is a symbolic link to {target}, which does not exist (remove the link, or use --force to replace it)",
            path.display()
        ))
    } else {
        CliError::input(format!("{}: already exists (use --force to overwrite)", path.display()))
    }
}

/// Check before any long computation that `path` can be written: its
/// directory exists and accepts a new file, and (without `force`) `path`
/// does not exist yet. The final write is still atomic and no-clobber.
pub fn check_writable(path: &Path, force: bool) -> Result<(), CliError> {
    if !force && std::fs::symlink_metadata(path).is_ok() {
        return Err(exists_error(path));
    }
    if path.file_name().is_none() {
        return Err(CliError::input(format!("{}: not a file path", path.display())));
    }
    let dir = parent_dir(path);
    let probe =
        fresh_temp(dir, |p| std::fs::OpenOptions::new().write(true).create_new(true).open(p).map(|_| ()))
            .map_err(|e| io_error(path, "write", e))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// Write `contents` to `path` whole or not at all: a hidden temporary file in
/// the same directory (created exclusively), flushed, then published by an
/// atomic rename — over an existing file only with `force`, otherwise with
/// [`rename_noreplace`], so that of concurrent writers without `--force`
/// one succeeds and the others report that the file exists. I/O failures
/// exit with [`crate::EXIT_IO`].
pub fn write_atomic(path: &Path, contents: &[u8], force: bool) -> Result<(), CliError> {
    let exists = || exists_error(path);
    if !force && std::fs::symlink_metadata(path).is_ok() {
        return Err(exists());
    }
    if path.file_name().is_none() {
        return Err(CliError::input(format!("{}: not a file path", path.display())));
    }
    let dir = parent_dir(path);
    clean_stale_temps(dir, REPORT_MARKER);
    let mut file = None;
    let tmp = fresh_temp(dir, |p| {
        file = Some(std::fs::OpenOptions::new().write(true).create_new(true).open(p)?);
        Ok(())
    })
    .map_err(|e| io_error(path, "write", e))?;
    let result = (|| -> std::io::Result<()> {
        let mut f = file.take().expect("created by fresh_temp");
        f.write_all(contents)?;
        f.sync_all()?;
        drop(f);
        if force {
            std::fs::rename(&tmp, path)
        } else {
            rename_noreplace(&tmp, path)
        }
    })();
    match result {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                Err(exists())
            } else {
                Err(io_error(path, "write", e))
            }
        }
    }
}

/// Parse a coefficient list: numbers separated by spaces and/or commas,
/// optionally in brackets ("[1, 2, 3]").
pub fn parse_coefficients(field: &str, s: &str) -> Result<Vec<f64>, CliError> {
    let cleaned = s.trim().trim_start_matches('[').trim_end_matches(']');
    let mut out = Vec::new();
    for tok in cleaned.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty()) {
        let v: f64 =
            tok.parse().map_err(|_| CliError::input(format!("{field}: \"{tok}\" is not a number")))?;
        if !v.is_finite() {
            return Err(CliError::input(format!("{field}: value {tok} is not a finite number")));
        }
        out.push(v);
    }
    if out.is_empty() {
        return Err(CliError::input(format!("{field}: no coefficients given")));
    }
    Ok(out)
}
