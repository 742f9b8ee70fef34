//! (b) Coefficient lists as the CLI reads them (`--num "…" --den "…"`):
//! the bytes are split at the first NUL into two lists, tokenized like
//! `files::parse_coefficients` (commas/whitespace, optional brackets, `f64`
//! parse, finite only), then `TransferFunction::new` + `require_proper` +
//! `margins`. The binary's own parser is private; tests/hardening_fuzz.rs
//! also drives the real one through the binary.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::time::{Duration, Instant};

fn parse(s: &str) -> Option<Vec<f64>> {
    let cleaned = s.trim().trim_start_matches('[').trim_end_matches(']');
    let mut out = Vec::new();
    for tok in cleaned.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty()) {
        let v: f64 = tok.parse().ok()?;
        if !v.is_finite() {
            return None;
        }
        out.push(v);
    }
    if out.is_empty() || out.len() > 40 {
        return None;
    }
    // Known open bug (fuzz/regressions/bug-margins-1e78.txt): coefficients beyond
    // ~1e77 make the squared crossing polynomials overflow and poly_roots hang in
    // nalgebra's balancing. Skipped so the run can look for other findings;
    // set FLEXLOOP_FUZZ_ALL=1 to keep them.
    if std::env::var_os("FLEXLOOP_FUZZ_ALL").is_none() && out.iter().any(|v| v.abs() > 1e60) {
        return None;
    }
    Some(out)
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Some((n, d)) = text.split_once('\0') else { return };
    let (Some(num), Some(den)) = (parse(n), parse(d)) else { return };
    let Ok(l) = plant::TransferFunction::new(&num, &den) else { return };
    if l.require_proper("loop").is_err() {
        return;
    }
    let t0 = Instant::now();
    let _ = plant::margins(&l);
    // Wall-clock guard: a slow input is a finding too (libFuzzer's -timeout catches a hang).
    assert!(t0.elapsed() < Duration::from_secs(5), "margins took {:?} on {num:?}/{den:?}", t0.elapsed());
});
