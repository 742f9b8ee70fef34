//! Exact decisions on polynomials with binary floating-point coefficients.
//!
//! Every `f64` is an exact dyadic rational `m·2^e`; a polynomial whose
//! coefficients are `f64`s, or sums and products of them, is an exact
//! integer polynomial times a power of two ([`ExactPoly`]). Every decision
//! that a "stable", "unstable", "marginal" or "proved" rests on is taken on
//! that exact polynomial, in big-integer arithmetic (`num-bigint`), never on
//! a rounded value:
//! - [`stability`] counts the roots in the open left and right half-planes
//!   and on the jω axis (with multiplicities) by the Routh–Hurwitz theorem in
//!   its Cauchy-index form, after splitting off the factor `h(−s²)` that holds
//!   every root symmetric about the origin (`h = gcd` of the even and odd parts,
//!   by an exact remainder sequence); a validated interval Routh array decides
//!   first whenever no entry of its first column can be zero;
//! - [`positive_at_nonneg_roots`] decides the sign of one polynomial at every
//!   real root `x ≥ 0` of another (Descartes' rule of signs on dyadic
//!   intervals, the Vincent–Collins–Akritas bisection), the step of the box
//!   proof where two vertex values must never point in opposite directions.
//!
//! Floating point stays for what is only computed and printed (root values,
//! frequencies), never for a verdict.

mod interval;
mod isolate;
mod pair;
mod poly;
mod stability;

use crate::model::error::PlantError;
use crate::model::poly::Poly;
use num_complex::Complex64;

/// The roots of `p` with their multiplicities: the exact square-free
/// factors (Yun), each factor's simple roots computed in floating point
/// (values; a multiple root is found once, exactly as often as it occurs,
/// instead of as a cluster spread by rounding).
pub fn roots_with_multiplicity(p: &ExactPoly) -> Result<Vec<(Complex64, usize)>, PlantError> {
    let mut out = Vec::new();
    for (m, f) in square_free_factors(p) {
        // Scaled by a power of two so the largest coefficient is near 1.
        let top = f.c.iter().map(|v| v.bits() as i64).max().unwrap_or(0);
        let scaled = ExactPoly { c: f.c.clone(), e: -top };
        for r in Poly::from_coeffs(scaled.to_f64_desc()).roots()? {
            out.push((r, m));
        }
    }
    Ok(out)
}

pub use isolate::positive_at_nonneg_roots;
pub use pair::{leading_in_open_half_plane, never_opposite_on_axis, ComplexExactPoly};
pub use poly::{pow2_scale, ExactPoly};
pub use stability::{distinct_positive_roots, square_free_factors, stability, AxisRoot, ExactStability};
