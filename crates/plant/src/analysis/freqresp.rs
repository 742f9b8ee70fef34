//! Frequency response: Bode (magnitude in dB, continuously unwrapped phase in
//! degrees) and Nyquist data on an automatic or user-given grid.

use crate::analysis::stability;
use crate::model::error::PlantError;
use crate::model::tf::TransferFunction;
use num_complex::Complex64;
use serde::Serialize;

/// Bode data of a transfer function.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bode {
    /// Frequencies, rad/s, increasing.
    pub freq_rad_s: Vec<f64>,
    /// Magnitude `20·log10|G(jω)|`, dB (+inf at a pole on the axis).
    pub magnitude_db: Vec<f64>,
    /// Phase, degrees, unwrapped continuously from the lowest frequency. The
    /// branch at the first frequency is chosen in (−360°, 0°] for loops with
    /// poles at the origin and in (−180°, 180°] otherwise.
    pub phase_deg: Vec<f64>,
}

/// Nyquist data: G(jω) for ω ≥ 0 on the grid (the mirror image gives ω < 0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Nyquist {
    /// Frequencies, rad/s.
    pub freq_rad_s: Vec<f64>,
    /// Real part of G(jω).
    pub re: Vec<f64>,
    /// Imaginary part of G(jω).
    pub im: Vec<f64>,
}

/// An automatic frequency grid (rad/s): log-spaced over two decades beyond the
/// extreme pole/zero magnitudes, densified around every pole or zero with
/// damping ratio below 0.3 (undamped ones included, where points are placed
/// symmetrically at relative distances down to 1e-6 without hitting the pole).
pub fn auto_grid(g: &TransferFunction, points_per_decade: usize) -> Result<Vec<f64>, PlantError> {
    let mut roots = g.poles()?;
    roots.extend(g.zeros()?);
    let mags: Vec<f64> = roots.iter().map(|z| z.norm()).filter(|m| *m > 0.0).collect();
    let w0 = stability::characteristic_frequency(&roots);
    let lo = mags.iter().cloned().fold(w0, f64::min) / 100.0;
    let hi = mags.iter().cloned().fold(w0, f64::max) * 100.0;
    let mut w = log_grid(lo, hi, points_per_decade.max(10))?;
    for z in &roots {
        let wn = z.norm();
        if wn == 0.0 {
            continue;
        }
        let zeta = -z.re / wn;
        if zeta.abs() < 0.3 && z.im >= 0.0 {
            let width = zeta.abs().max(1e-6);
            for k in 0..24 {
                let d = width * 10f64.powf(1.5 - 0.25 * k as f64).min(0.5);
                w.push(wn * (1.0 - d));
                w.push(wn * (1.0 + d));
            }
        }
    }
    // Never sample exactly on an undamped pole (|G| = ∞ there).
    w.retain(|&v| v > 0.0 && v.is_finite() && g.den().eval(Complex64::new(0.0, v)).norm() > 0.0);
    w.retain(|&v| roots.iter().all(|r| (Complex64::new(0.0, v) - r).norm() > 1e-9 * v));
    w.sort_by(|a, b| a.total_cmp(b));
    w.dedup();
    Ok(w)
}

/// `n` log-spaced points per decade from `lo` to `hi` (rad/s).
pub fn log_grid(lo: f64, hi: f64, points_per_decade: usize) -> Result<Vec<f64>, PlantError> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(PlantError::Invalid {
            field: "frequency grid".into(),
            message: format!("needs 0 < from < to, got from {lo} to {hi} rad/s"),
        });
    }
    let decades = (hi / lo).log10();
    let n = ((decades * points_per_decade as f64).ceil() as usize).max(2);
    Ok((0..=n).map(|i| lo * 10f64.powf(decades * i as f64 / n as f64)).collect())
}

/// Bode data on the given grid (rad/s, increasing, > 0).
pub fn bode(g: &TransferFunction, freq_rad_s: &[f64]) -> Result<Bode, PlantError> {
    check_grid(freq_rad_s)?;
    let vals: Vec<Complex64> = freq_rad_s.iter().map(|&w| g.freq_response(w)).collect();
    let magnitude_db = vals.iter().map(|v| 20.0 * v.norm().log10()).collect();
    Ok(Bode { freq_rad_s: freq_rad_s.to_vec(), magnitude_db, phase_deg: unwrapped_phase_deg(g, freq_rad_s) })
}

/// Nyquist data on the given grid.
pub fn nyquist(g: &TransferFunction, freq_rad_s: &[f64]) -> Result<Nyquist, PlantError> {
    check_grid(freq_rad_s)?;
    let vals: Vec<Complex64> = freq_rad_s.iter().map(|&w| g.freq_response(w)).collect();
    Ok(Nyquist {
        freq_rad_s: freq_rad_s.to_vec(),
        re: vals.iter().map(|v| v.re).collect(),
        im: vals.iter().map(|v| v.im).collect(),
    })
}

fn check_grid(w: &[f64]) -> Result<(), PlantError> {
    if w.is_empty() {
        return Err(PlantError::Empty { field: "frequency grid".into() });
    }
    for (i, &v) in w.iter().enumerate() {
        if !(v.is_finite() && v > 0.0) {
            return Err(PlantError::OutOfRange {
                field: format!("frequency grid[{i}]"),
                value: v,
                requirement: "frequencies must be finite and > 0 rad/s".into(),
            });
        }
    }
    Ok(())
}

/// Phase of G(jω) in degrees, unwrapped by summing the phase contributions of
/// each zero and pole factor (each continuous in ω except where a factor
/// passes through zero, i.e. a root on the axis, which adds its exact ±180°
/// jump). This is exact, unlike unwrapping sampled angles, which fails where
/// the grid is coarse near an undamped mode.
pub fn unwrapped_phase_deg(g: &TransferFunction, freq_rad_s: &[f64]) -> Vec<f64> {
    let (zeros, poles) = match (g.zeros(), g.poles()) {
        (Ok(z), Ok(p)) => (z, p),
        _ => return naive_unwrap(g, freq_rad_s),
    };
    let k = g.num().lead() / g.den().lead();
    let base = if k < 0.0 { 180.0 } else { 0.0 };
    let phases = freq_rad_s
        .iter()
        .map(|&w| {
            let s = Complex64::new(0.0, w);
            let mut ph = base;
            for z in &zeros {
                ph += factor_phase_deg(s, *z);
            }
            for p in &poles {
                ph -= factor_phase_deg(s, *p);
            }
            ph
        })
        .collect::<Vec<f64>>();
    shift_start(phases)
}

/// Phase of (jω − r), continuous in ω for fixed r: for Re r < 0 in (−90°, 90°),
/// for Re r > 0 in (90°, 270°), for r on the axis ±90° with the jump at ω = Im r.
fn factor_phase_deg(s: Complex64, r: Complex64) -> f64 {
    let v = s - r;
    let a = v.im.atan2(v.re).to_degrees();
    if r.re > 0.0 && a < 0.0 {
        a + 360.0
    } else {
        a
    }
}

fn shift_start(mut v: Vec<f64>) -> Vec<f64> {
    if let Some(&p0) = v.first() {
        // Put the first value in (−360, 180]: shift everything by whole turns.
        let mut shift = 0.0;
        while p0 + shift > 180.0 {
            shift -= 360.0;
        }
        while p0 + shift <= -360.0 {
            shift += 360.0;
        }
        for x in v.iter_mut() {
            *x += shift;
        }
    }
    v
}

fn naive_unwrap(g: &TransferFunction, w: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(w.len());
    for &wi in w {
        let mut a = g.freq_response(wi).arg().to_degrees();
        if let Some(&prev) = out.last() {
            while a - prev > 180.0 {
                a -= 360.0;
            }
            while a - prev < -180.0 {
                a += 360.0;
            }
        }
        out.push(a);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_plant_phase_steps_by_180() {
        let g = TransferFunction::new(&[258333.33], &[1.0, 0.0, 8809.8, 0.0, 205274.0]).unwrap();
        let w = [1.0, 10.0, 200.0];
        let ph = unwrapped_phase_deg(&g, &w);
        assert!(ph[0].abs() < 1e-9, "{ph:?}");
        assert!((ph[1] + 180.0).abs() < 1e-9, "{ph:?}");
        assert!((ph[2] + 360.0).abs() < 1e-9, "{ph:?}");
    }

    #[test]
    fn integrator_and_lag() {
        // 1/(s(s+1)): −90° − atan(ω).
        let g = TransferFunction::new(&[1.0], &[1.0, 1.0, 0.0]).unwrap();
        let b = bode(&g, &[0.5, 1.0, 3.0]).unwrap();
        for (w, p) in b.freq_rad_s.iter().zip(&b.phase_deg) {
            assert!((p - (-90.0 - w.atan().to_degrees())).abs() < 1e-9);
        }
        assert!((b.magnitude_db[1] - 20.0 * (0.5f64.sqrt()).log10()).abs() < 1e-12);
    }

    #[test]
    fn grid_is_dense_around_undamped_modes() {
        let g = TransferFunction::new(&[1.0], &[1.0, 0.0, 100.0]).unwrap();
        let w = auto_grid(&g, 20).unwrap();
        assert!(w.iter().any(|&v| (v - 10.0).abs() < 1e-4 && v != 10.0));
        assert!(w.iter().all(|&v| v != 10.0));
    }
}
