//! `flexloop export RESULT.json --format F`: read a design result and write it
//! in another tool's language (see the `export` crate). The output is written
//! whole or not at all; without `--out` it goes to standard output. For
//! `--format c` with `--out`, the sampled-vs-continuous margin table is also
//! printed on standard output (it is in the header comment as well). With
//! `--ts`, when a sampled loop fails the design's specification the output
//! is still written and the exit code is 3. With `--move MOVE.json` the
//! planned move's reference, feedforward and tracking law are exported too.

use crate::args::ExportArgs;
use crate::files;
use crate::CliError;
use export::discrete::Method;
use export::{render, ExportError, ExportModel, Sampling};

/// Run the export command.
pub fn run(a: &ExportArgs) -> Result<(), CliError> {
    let result = files::read_result(&a.result)?;
    let source = a.result.display().to_string();
    let method = match (a.method.as_str(), a.prewarp) {
        ("zoh", Some(_)) => return Err(CliError::input("--prewarp: only with --method tustin")),
        ("zoh", None) => Method::Zoh,
        (_, prewarp_rad_s) => Method::Tustin { prewarp_rad_s },
    };
    if a.ts.is_none() && a.prewarp.is_some() {
        return Err(CliError::input("--prewarp: needs a sample time (--ts SECONDS)"));
    }
    let embedded = matches!(a.format.as_str(), "c" | "rust" | "cmsis");
    if embedded && a.ts.is_none() {
        return Err(CliError::input(format!("--format {}: needs a sample time (--ts SECONDS)", a.format)));
    }
    let numeric = match (a.numeric.as_deref(), a.format.as_str()) {
        (Some(n), _) if !embedded => {
            return Err(CliError::input(format!("--numeric {n}: only with --format c, rust or cmsis")))
        }
        (Some("f64"), "cmsis") => {
            return Err(CliError::input("--numeric f64: CMSIS-DSP's biquad cascades are f32, q31 or q15"))
        }
        (Some(n), _) => n,
        (None, "cmsis") => "f32",
        (None, _) => "f64",
    };
    if a.format == "c" || a.format == "cmsis" {
        render::c::check_name(&a.name).map_err(CliError::input)?;
    }
    // python and matlab print the discrete controller as expanded polynomials in z.
    let polynomials = a.format == "python" || a.format == "matlab";
    let sampling = a.ts.map(|ts_s| Sampling { ts_s, method, polynomials });
    let name = result_name(&source);
    let mut model = ExportModel::build(&result, &name, sampling).map_err(|e| match e {
        ExportError::Sampling(m) => CliError::input(m),
        ExportError::Result(m) => CliError::input(format!("{}: {m}", a.result.display())),
    })?;
    model.set_anti_windup(crate::move_cmd::anti_windup(&a.anti_windup));
    model.numeric = export::law::Numeric::named(numeric).unwrap_or_default();
    if let Some(path) = &a.move_file {
        let text = files::read_text(path)?;
        let plan = design::moves::MovePlan::from_json(&text)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        model.attach_move(&result, plan).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    }
    if embedded {
        model.check_rounding(&result).map_err(|e| CliError::input(format!("{}: {e}", a.result.display())))?;
    }
    let out = export::formats::render_format(&model, &a.format, numeric, &a.name).map_err(|e| {
        match a.format.as_str() {
            "c" | "cmsis" | "rust" if numeric.starts_with('q') => {
                CliError::input(format!("{}: {e}", a.result.display()))
            }
            _ => CliError::input(e),
        }
    })?;
    match &a.out {
        Some(path) => {
            files::write_atomic(path, out.as_bytes(), a.force)?;
            if embedded {
                print_fitted(&render::text::sampled_table(&model), &model);
            }
        }
        None if a.format == "text" => print_fitted(&out, &model),
        None => crate::out!("{out}"),
    }
    if let (Some(c), Some(_)) = (&model.rounding, &a.out) {
        crate::textln!(
            "{}",
            export::rounding::summary(c, model.required_gain_margin_db, model.required_phase_margin_deg)
        );
    }
    if let Some(c) = model.rounding.as_ref().filter(|c| !c.pass) {
        let law = model.law.as_ref().expect("a checked law");
        let input = |e: export::ExportError| CliError::input(format!("{}: {e}", a.result.display()));
        let f64_fails = c.numeric != "f64"
            && !{
                let mut m64 = model.clone();
                m64.numeric = export::law::Numeric::F64;
                m64.check_rounding(&result).map_err(input)?;
                m64.rounding.is_some_and(|c| c.pass)
            };
        let keeps = if f64_fails {
            "the f64 law fails too: no arithmetic keeps it at this sample time".to_string()
        } else if c.numeric.starts_with('q') {
            match export::rounding::smallest_word(&model, law, &result).map_err(input)? {
                Some(bits) if bits <= 16 => format!("a {bits}-bit word keeps it"),
                Some(bits) if bits <= 32 => {
                    format!("the smallest word that keeps it has {bits} bits: --numeric q31")
                }
                _ => "no word up to 32 bits keeps it: --numeric f32 or f64".into(),
            }
        } else {
            match export::rounding::smallest_significand(&model, law, &result).map_err(input)? {
                Some(bits) if bits <= 24 => format!("a {bits}-bit significand keeps it"),
                Some(bits) => format!("a {bits}-bit significand keeps it: --numeric f64"),
                None => "no float arithmetic keeps it (the f64 law itself fails: a sample time the design was not made for?)".into(),
            }
        };
        return Err(CliError {
            message: format!(
                "specification not met after rounding: the {} law fails {} (e.g. {}: {}); the export was written; {}",
                c.numeric,
                export::rounding::failing_count(c),
                c.failing[0].0,
                c.failing[0].1.join("; "),
                keeps
            ),
            code: crate::EXIT_INFEASIBLE,
        });
    }
    // The output is written; a sampled loop that loses the specification
    // is still a failure a CI job must see (exit 3, as design and certify).
    let failing = model.sampled_failing();
    if let (false, Some(d)) = (failing.is_empty(), &model.discrete) {
        return Err(CliError {
            message: format!(
                "specification not met: {} of {} sampled loops fail the design's specification at --ts {} s ({}); the export was written",
                failing.len(),
                model.models.len(),
                plant::fmt_input(d.sampling.ts_s),
                failing.join(", ")
            ),
            code: crate::EXIT_INFEASIBLE,
        });
    }
    Ok(())
}

/// The result's file name, as shown in generated headers.
fn result_name(source: &str) -> String {
    std::path::Path::new(source)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| source.to_string())
}

/// Text for a reader on standard output, fitted to the output width: the
/// lines wrapped as prose, the sampled-vs-continuous table (when `text`
/// holds it) laid out as a table. With `--wide`, `text` as it is.
fn print_fitted(text: &str, model: &ExportModel) {
    use crate::layout::{self, Align, Kind, Table};
    if layout::width().is_none() {
        crate::out!("{text}");
        return;
    }
    let rows = render::text::sampled_rows(model);
    let block = render::text::sampled_table(model);
    // The table's heading and rows as `sampled_table` writes them.
    let table_text: String = block.lines().skip(1).take(1 + rows.len()).map(|l| format!("{l}\n")).collect();
    let found = if rows.is_empty() { None } else { text.find(&table_text) };
    let (before, after) = match found {
        Some(i) => (&text[..i], &text[i + table_text.len()..]),
        None => (text, ""),
    };
    let prose = |s: &str| {
        for line in s.lines() {
            crate::textln!("{line}");
        }
    };
    prose(before);
    if found.is_some() {
        let h = render::text::SAMPLED_HEADER;
        let mut t = Table::new("  ").col(h[0], Kind::Key, Align::Left);
        for head in &h[1..8] {
            t = t.col(head, Kind::Num, Align::Right);
        }
        t = t.col(h[8], Kind::Text, Align::Left);
        for r in rows {
            t.row(r);
        }
        t.print();
        prose(after);
    }
}
