//! The frequency grid: log-spaced over the plants' span, densified around
//! lightly damped plant poles, the filter corner and the controller zeros,
//! never at a jω-axis pole; refined where the exact check finds a violation.

use plant::{PlantError, TransferFunction};

/// Frequencies (rad/s, > 0) of the lightly damped (ζ ≤ 0.1) or jω-axis poles
/// of the plants.
pub(super) fn resonances(plants: &[TransferFunction]) -> Result<Vec<(f64, bool)>, PlantError> {
    let mut out = Vec::new();
    for g in plants {
        let poles = g.poles()?;
        let floor = 1e-6 * plant::characteristic_frequency(&poles);
        for p in poles {
            if p.im > 0.0 && p.norm() > 0.0 && p.re.abs() <= 0.1 * p.norm() {
                out.push((p.norm(), plant::is_on_axis(p, floor)));
            }
        }
    }
    Ok(out)
}

/// Characteristic frequency span (rad/s) of the plant set and filter.
fn freq_span(plants: &[TransferFunction], wf: f64) -> Result<(f64, f64), PlantError> {
    let mut lo = wf;
    let mut hi = wf;
    for g in plants {
        let mut r = g.poles()?;
        r.extend(g.zeros()?);
        for p in r {
            let m = p.norm();
            if m > 0.0 && m.is_finite() {
                lo = lo.min(m);
                hi = hi.max(m);
            }
        }
    }
    Ok((lo, hi))
}

/// The design grid: `n` log-spaced points over `[span_lo/100, span_hi·100]`
/// plus points at relative offsets ±(1e-4 … 0.1) around each lightly damped
/// plant pole; frequencies within 1e-9 relative of a jω-axis pole are removed.
pub(super) fn design_grid(plants: &[TransferFunction], wf: f64, n: usize) -> Result<Vec<f64>, PlantError> {
    let (lo, hi) = freq_span(plants, wf)?;
    let (l0, l1) = ((lo / 100.0).log10(), (hi * 100.0).log10());
    let n = n.max(10);
    let mut w: Vec<f64> = (0..n).map(|i| 10f64.powf(l0 + (l1 - l0) * i as f64 / (n - 1) as f64)).collect();
    let res = resonances(plants)?;
    for &(wr, _) in &res {
        for d in [1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 2e-2, 5e-2, 0.1] {
            w.push(wr * (1.0 - d));
            w.push(wr * (1.0 + d));
        }
    }
    // Around the filter corner as well (a lightly damped filter peaks there).
    for d in [0.05, 0.1, 0.2] {
        w.push(wf * (1.0 - d));
        w.push(wf * (1.0 + d));
    }
    finish_grid(&mut w, &res);
    Ok(w)
}

pub(super) fn finish_grid(w: &mut Vec<f64>, res: &[(f64, bool)]) {
    w.retain(|&x| {
        x > 0.0 && x.is_finite() && !res.iter().any(|&(wr, axis)| axis && (x - wr).abs() <= 1e-9 * wr)
    });
    w.sort_by(|a, b| a.total_cmp(b));
    w.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
}

/// Add `w` and nearby points to a grid (call [`finish_grid`] afterwards).
pub(super) fn add_points(grid: &mut Vec<f64>, w: f64) {
    if w.is_finite() && w > 0.0 {
        for d in [0.0, -1e-3, 1e-3, -1e-2, 1e-2, -3e-2, 3e-2] {
            grid.push(w * (1.0 + d));
        }
    }
}

/// Densify around the natural frequency of the controller zero pair
/// `Kd s² + Kp s + Ki` (when it is lightly damped).
pub(super) fn densify_controller_zeros(grid: &mut Vec<f64>, x: &[f64; 3], res: &[(f64, bool)]) {
    let (kp, ki, kd) = (x[0], x[1], x[2]);
    if kd > 0.0 && ki > 0.0 {
        let wz = (ki / kd).sqrt();
        let zeta = kp / (2.0 * (ki * kd).sqrt());
        if zeta < 0.5 {
            for d in [1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1] {
                grid.push(wz * (1.0 - d));
                grid.push(wz * (1.0 + d));
            }
            grid.push(wz);
        }
    }
    finish_grid(grid, res);
}
