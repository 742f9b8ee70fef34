//! Output formats. Each renderer formats an [`ExportModel`](crate::ExportModel)
//! and computes nothing of its own.
//!
//! Numbers meant to be read back by a program are written as the shortest
//! decimal that round-trips to the same binary64 value (Rust `{:?}`), i.e. the
//! exact value `%.17g` would give, in a syntax valid in JSON, MATLAB, Python and C.

pub mod c;
pub mod json;
pub mod matlab;
pub mod python;
pub mod text;

use num_complex::Complex64;

/// A number at full precision, valid as a MATLAB, Python or C literal.
pub fn lit(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "Inf".into()
        } else {
            "-Inf".into()
        }
    } else {
        format!("{v:?}")
    }
}

/// A list of full-precision literals separated by `sep`.
pub fn lits(v: &[f64], sep: &str) -> String {
    v.iter().map(|&x| lit(x)).collect::<Vec<_>>().join(sep)
}

/// A complex number for humans, 6 significant digits.
pub fn fmt_complex(z: Complex64) -> String {
    use plant::tf::fmt_g;
    if z.im == 0.0 {
        fmt_g(z.re)
    } else {
        format!("{} {} {}j", fmt_g(z.re), if z.im < 0.0 { "-" } else { "+" }, fmt_g(z.im.abs()))
    }
}

/// The step-response horizon used by script fallbacks: 1.5 × the longest
/// flexloop step horizon over the models' closed loops (10 s if none).
pub(crate) fn step_horizon_s(m: &crate::ExportModel) -> f64 {
    let h = m.models.iter().filter_map(|x| x.step.as_ref()).map(|s| s.horizon_s).fold(0.0, f64::max);
    if h > 0.0 && h.is_finite() {
        1.5 * h
    } else {
        10.0
    }
}
