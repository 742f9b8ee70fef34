//! The export formats by name: one entry point for `flexloop export` and the
//! interactive page's downloads, choosing the renderer (and, in fixed point,
//! the integer law it renders).

use crate::render;

/// The formats [`render_format`] writes.
pub const FORMATS: [&str; 7] = ["json", "matlab", "python", "c", "rust", "cmsis", "text"];

/// `model` in `format` (one of [`FORMATS`]); the embedded formats (c, rust,
/// cmsis) in `numeric` arithmetic (`f64`, `f32`, `q31`, `q15`; fixed point
/// needs the model's complete law) with C identifiers prefixed `name`. The
/// one rendering of `flexloop export` and of the interactive page's downloads.
pub fn render_format(
    model: &crate::ExportModel,
    format: &str,
    numeric: &str,
    name: &str,
) -> Result<String, String> {
    Ok(match format {
        "json" => render::json::render(model),
        "matlab" => render::matlab::render(model),
        "python" => render::python::render(model),
        "c" | "cmsis" | "rust" if numeric.starts_with('q') => {
            let law = model.law.as_ref().ok_or_else(|| model.law_error.clone().unwrap_or("no law".into()))?;
            let word = if numeric == "q15" { crate::fixed::Word::Q15 } else { crate::fixed::Word::Q31 };
            let f = crate::fixed_law::FixedLaw::new(law, word).map_err(|e| format!("{numeric}: {e}"))?;
            if format == "rust" {
                render::rust_fixed::render(model, &f)?
            } else {
                render::c_fixed::render(model, &f, name, format == "cmsis")?
            }
        }
        "c" => render::c::render(model, name)?,
        "rust" => render::rust::render(model, numeric)?,
        "cmsis" => render::cmsis::render(model, name)?,
        "text" => render::text::render(model),
        other => return Err(format!("unknown format {other:?}; the formats are {}", FORMATS.join(", "))),
    })
}
