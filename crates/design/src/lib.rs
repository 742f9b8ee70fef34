//! design: compensator structures, specifications over a model set, and
//! certified optimization of the loop `L = C·G`.

pub mod convex;
pub mod structure;
