//! The page's downloads: the result file of the controller on the page, and
//! each export format, made by the same library calls as `flexloop evaluate`
//! and `flexloop export`.

use crate::workbench::Workbench;
use export::discrete::Method;
use export::{ExportModel, Sampling};

/// A file to download: its name, media type and text, and what its checks
/// found against the specification (empty: nothing).
#[derive(Debug, Clone)]
pub struct Download {
    /// File name, e.g. "flexloop-result.json".
    pub name: String,
    /// Media type.
    pub media_type: &'static str,
    /// Contents.
    pub text: String,
    /// A failed check of the exported law (after rounding, sampled), in words.
    pub warning: Option<String>,
}

/// The result file of the controller at `values`: the loaded file itself when
/// the values are its own, else re-certified from the design file like
/// `flexloop evaluate --param` (every scenario, the box, the proof, the
/// nonlinear arm). Without a design file only the loaded values can be
/// written.
pub fn result_file(wb: &Workbench, values: &[f64]) -> Result<Download, String> {
    let done = |text: String| Download {
        name: "flexloop-result.json".into(),
        media_type: "application/json",
        text,
        warning: None,
    };
    if values == wb.values.as_slice() {
        return Ok(done(wb.text.clone()));
    }
    let (Some(file), Some(st)) = (&wb.design_file, &wb.structure) else {
        return Err(format!(
            "a result for other parameter values is re-certified from its design file: start the page with it \
             (flexloop serve {} --design DESIGN.toml)",
            wb.source
        ));
    };
    wb.at(values)?;
    let named: Vec<(String, f64)> =
        wb.parameters.iter().zip(values).map(|(p, &v)| (p.name.clone(), v)).collect();
    let r = design::evaluate_structure(file, &st.name(), &named).map_err(|e| e.to_string())?;
    Ok(done(serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?))
}

/// Where the controller at `values` comes from, as an export names its
/// source: the loaded file, a design on the page, or either with the
/// parameters set on the page (those that differ, named).
fn source_of(wb: &Workbench, values: &[f64]) -> String {
    let base = match wb.origin {
        crate::Origin::Design => format!("a design on flexloop serve's page from {}", wb.source),
        _ => wb.source.clone(),
    };
    let set: Vec<String> = wb
        .parameters
        .iter()
        .zip(values.iter().zip(&wb.values))
        .filter(|(_, (v, w))| v != w)
        .map(|(p, (v, _))| format!("{}={}", p.symbol, plant::fmt_g(*v)))
        .collect();
    if set.is_empty() {
        base
    } else {
        format!("{base} with {} set on flexloop serve's page", set.join(", "))
    }
}

/// Default sample time of an embedded export when the design names none, s.
pub const DEFAULT_EMBEDDED_TS_S: f64 = 1e-3;

/// The controller at `values` in `format` (see [`export::formats::FORMATS`]); the
/// embedded formats (c, rust, cmsis) sampled at `ts_s` (default: the design's
/// sample time, else [`DEFAULT_EMBEDDED_TS_S`]) in `numeric` arithmetic and
/// checked after rounding as `flexloop export` checks them.
pub fn export_file(
    wb: &Workbench,
    values: &[f64],
    format: &str,
    numeric: &str,
    ts_s: Option<f64>,
) -> Result<Download, String> {
    if !export::formats::FORMATS.contains(&format) {
        return Err(format!("format: {format:?} is not one of {}", export::formats::FORMATS.join(", ")));
    }
    let embedded = matches!(format, "c" | "rust" | "cmsis");
    if !["f64", "f32", "q31", "q15"].contains(&numeric) || (format == "cmsis" && numeric == "f64") {
        return Err(format!(
            "numeric: {numeric:?} is not an arithmetic of {format} (f64, f32, q31, q15; cmsis: f32, q31, q15)"
        ));
    }
    let (_, result) = wb.at(values)?;
    let ts = match ts_s {
        Some(t) if !(t.is_finite() && t > 0.0) => return Err(format!("ts_s: {t} s is not a sample time")),
        Some(t) => Some(t),
        None if embedded => Some(result.requirements.sample_time_s.unwrap_or(DEFAULT_EMBEDDED_TS_S)),
        None => None,
    };
    let polynomials = format == "python" || format == "matlab";
    let sampling =
        ts.map(|ts_s| Sampling { ts_s, method: Method::Tustin { prewarp_rad_s: None }, polynomials });
    let name = "flexloop_ctrl";
    let mut model =
        ExportModel::build(&result, &source_of(wb, values), sampling).map_err(|e| e.to_string())?;
    model.numeric = export::law::Numeric::named(numeric).unwrap_or_default();
    let mut warning = None;
    if embedded {
        model.check_rounding(&result).map_err(|e| e.to_string())?;
        if let Some(c) = model.rounding.as_ref().filter(|c| !c.pass) {
            warning = Some(format!(
                "specification not met after rounding: the {} law fails {} (e.g. {}: {})",
                c.numeric,
                export::rounding::failing_count(c),
                c.failing[0].0,
                c.failing[0].1.join("; ")
            ));
        }
    }
    let failing = model.sampled_failing();
    if warning.is_none() && !failing.is_empty() {
        warning = Some(format!("the sampled loop fails the specification on {}", failing.join(", ")));
    }
    let text = export::formats::render_format(&model, format, numeric, name)?;
    let (ext, media_type) = match format {
        "json" => ("json", "application/json"),
        "matlab" => ("m", "text/plain"),
        "python" => ("py", "text/x-python"),
        "c" | "cmsis" => ("h", "text/x-c"),
        "rust" => ("rs", "text/x-rust"),
        _ => ("txt", "text/plain"),
    };
    // The C header includes itself by this name ("#include \"flexloop_ctrl.h\"").
    Ok(Download { name: format!("{name}.{ext}"), media_type, text, warning })
}
