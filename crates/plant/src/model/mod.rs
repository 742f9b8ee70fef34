//! The model layer: polynomials, transfer functions, state-space
//! realizations and the crate's error type. Everything else is built on these.

pub(crate) mod error;
pub(crate) mod fmt;
pub(crate) mod poly;
pub(crate) mod ss;
pub(crate) mod tf;
