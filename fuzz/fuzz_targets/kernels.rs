//! (c) margins / step_info / closed_loop on arbitrary finite coefficients:
//! degree ≤ 12, magnitudes 1e-6…1e6 (signed, some exact zeros). Every call
//! must return Ok or Err, never panic; a wall-clock guard flags slow inputs
//! (run with `-timeout=20` so libFuzzer reports a hang).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::time::{Duration, Instant};

/// One coefficient from 2 bytes: sign, zero, magnitude 10^(−6…6).
fn coeff(b: [u8; 2]) -> f64 {
    let v = u16::from_le_bytes(b);
    if v % 17 == 0 {
        return 0.0;
    }
    let sign = if v & 1 == 0 { 1.0 } else { -1.0 };
    let e = -6.0 + 12.0 * ((v >> 1) as f64 / 32767.0);
    sign * 10f64.powf(e)
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 6 {
        return;
    }
    let nd = 1 + (data[0] as usize % 13); // 1..=13 coefficients: degree 0..=12
    let nn = 1 + (data[1] as usize % nd.max(1)); // numerator no longer than denominator
    let body = &data[2..];
    let mut cs = body.chunks_exact(2).map(|c| coeff([c[0], c[1]]));
    let den: Vec<f64> = (0..nd).map(|_| cs.next().unwrap_or(1.0)).collect();
    let num: Vec<f64> = (0..nn).map(|_| cs.next().unwrap_or(1.0)).collect();
    let Ok(l) = plant::TransferFunction::new(&num, &den) else { return };
    let t0 = Instant::now();
    let _ = plant::closed_loop(&l);
    let _ = plant::margins(&l);
    if let Ok(t) = l.unity_feedback() {
        if t.is_proper() {
            let _ = plant::step_info(&t);
        }
    }
    if l.is_proper() {
        let _ = plant::step_info(&l);
    }
    assert!(
        t0.elapsed() < Duration::from_secs(10),
        "kernels took {:?} on num {num:?} den {den:?}",
        t0.elapsed()
    );
});
