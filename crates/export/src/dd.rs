//! Double-double arithmetic: the kernel lives in the plant crate ([`plant::sampled::dd`]).

pub use plant::sampled::dd::*;
