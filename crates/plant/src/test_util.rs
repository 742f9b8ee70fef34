//! Helpers shared by the unit tests: deterministic pseudo-random numbers and
//! products of coefficient lists (test builds only).

/// A uniform generator on [0, 1) seeded with `state` (xorshift64, Marsaglia
/// 2003; the top 53 bits of each state).
pub(crate) fn uniform(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The product of two polynomials given by their coefficients (either order,
/// the same for both).
pub(crate) fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}
