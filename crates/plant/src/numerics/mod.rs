//! The numeric kernels: polynomial roots (companion eigenvalues, Hessenberg
//! QR), certified isolation of positive real roots, root-free stability
//! tests from the coefficients (argument principle), double-double
//! arithmetic and the safeguarded Newton iteration on a bracket. Private to
//! the crate: the analysis layer is their interface.

pub(crate) mod bracketed;
pub(crate) mod dd;
pub(crate) mod hqr;
pub(crate) mod hurwitz;
pub(crate) mod pow2;
pub(crate) mod real_roots;
pub(crate) mod roots;
