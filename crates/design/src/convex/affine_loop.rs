//! The PID with its fixed filter, and the loop `L(jω) = a·x`, affine in the
//! gains `x = (Kp, Ki, Kd)` for a fixed filter.

use num_complex::Complex64;
use plant::{PlantError, TransferFunction};

/// The compensator `C(s) = (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζf s/ωf + 1)` as a
/// transfer function: `ωf²(Kd s² + Kp s + Ki) / (s (s² + 2ζf ωf s + ωf²))`.
pub fn pid_filter_tf(x: [f64; 3], wf_rad_s: f64, zf: f64) -> Result<TransferFunction, PlantError> {
    let w2 = wf_rad_s * wf_rad_s;
    TransferFunction::new(&[x[2] * w2, x[0] * w2, x[1] * w2], &[1.0, 2.0 * zf * wf_rad_s, w2, 0.0])
}

/// Coefficients `a` with `L(jω) = a·x` for every (model, frequency) pair.
pub(super) fn loop_coeffs(
    plants: &[TransferFunction],
    wf: f64,
    zf: f64,
    grid: &[f64],
) -> Vec<[Complex64; 3]> {
    let j = Complex64::new(0.0, 1.0);
    let mut out = Vec::with_capacity(plants.len() * grid.len());
    for g in plants {
        for &w in grid {
            let s = j * w;
            let f = 1.0 / (s * s / (wf * wf) + 2.0 * zf * s / wf + 1.0);
            let h = f * g.freq_response(w);
            out.push([h, h / s, h * s]);
        }
    }
    out
}

pub(super) fn eval_l(a: &[Complex64; 3], x: &[f64; 3]) -> Complex64 {
    a[0] * x[0] + a[1] * x[1] + a[2] * x[2]
}
