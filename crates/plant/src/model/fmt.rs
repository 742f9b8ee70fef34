//! How numbers are printed: [`fmt_g`] for computed values (6 significant
//! digits), [`fmt_input`] for values read from input (as short as they
//! round-trip). The one place every crate's text output takes them from.

/// Format a number with 6 significant digits, trimming trailing zeros.
pub fn fmt_g(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let decimals = (5 - e).max(0) as usize;
        let s = format!("{:.*}", decimals, v);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{:.5e}", v)
    }
}

/// A number read from input, as short as it round-trips: `0.034`, `1e-300`,
/// `1e308` (Rust's `{}` would print 1e-300 with 300 zeros).
pub fn fmt_input(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() || (1e-4..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
