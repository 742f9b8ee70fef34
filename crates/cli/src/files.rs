//! Reading input files and writing outputs whole or not at all.

use crate::CliError;
use std::io::Write;
use std::path::Path;

/// Read a UTF-8 text file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path)
        .map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))
}

/// Read and validate a design result (RESULT.json) for compare, export,
/// report and sweep; every failure is one line naming the file and the field.
pub fn read_result(path: &Path) -> Result<design::result_file::ResultFile, CliError> {
    let text = read_text(path)?;
    design::result_file::ResultFile::from_json(&text)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))
}

/// Parse a design file (TOML). Errors name the file, the line and the key.
pub fn read_design_file(path: &Path) -> Result<design::DesignFile, CliError> {
    let text = read_text(path)?;
    toml::from_str::<design::DesignFile>(&text).map_err(|e| {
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

/// Write `contents` to `path` atomically: a temporary file in the same
/// directory, flushed, then renamed over the target. An existing file is
/// only replaced with `force`.
pub fn write_atomic(path: &Path, contents: &[u8], force: bool) -> Result<(), CliError> {
    if path.exists() && !force {
        return Err(CliError::input(format!(
            "{}: already exists (use --force to overwrite)",
            path.display()
        )));
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name =
        path.file_name().ok_or_else(|| CliError::input(format!("{}: not a file path", path.display())))?;
    let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(CliError { message: format!("{}: cannot write: {e}", path.display()), code: 1 });
    }
    Ok(())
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
