//! Scaling by powers of two: exact (no rounding) while the result stays in
//! the normal range, used to normalize coefficients without moving a root.

/// `x·2^e` without intermediate overflow of the power.
pub(crate) fn ldexp(mut x: f64, mut e: i64) -> f64 {
    while e > 1000 {
        x *= 2f64.powi(1000);
        e -= 1000;
        if x.is_infinite() {
            return x;
        }
    }
    while e < -1000 {
        x *= 2f64.powi(-1000);
        e += 1000;
        if x == 0.0 {
            return x;
        }
    }
    x * 2f64.powi(e as i32)
}

/// `v·2^e`, exact unless the result leaves the normal range.
pub fn pow2_scale(v: f64, e: i32) -> f64 {
    ldexp(v, e as i64)
}
