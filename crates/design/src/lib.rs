//! design: compensator structures, specifications over a model set, and
//! certified optimization of the loop `L = C·G`.
//!
//! Data flows one way: [`model_set`] (plants) → [`structure`] (parameters →
//! compensator) → [`evaluate`] (exact checks of one loop) → [`optimize`] /
//! [`convex`] (search) → [`design`] (pipeline and certified result).
//! [`box_certify`] proves stability and margins over a continuous box of
//! plant parameters (the arm's stiffness, payload and angle, or interval
//! coefficients) instead of at sample points.

// `!(x > 0.0)` is how the input checks reject NaN together with the values out
// of range (`x <= 0.0` would let NaN through).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod box_certify;
pub mod box_search;
pub mod config;
pub mod controller;
pub mod convex;
pub mod design;
pub mod error;
pub mod evaluate;
pub mod expr;
pub mod family;
pub mod model_set;
pub mod moves;
pub mod nonlinear;
pub mod optimize;
pub mod result_file;
pub mod spec;
pub mod structure;
pub mod sweep;

pub use config::DesignFile;
pub use design::{evaluate_controller, evaluate_structure, run, run_with_progress, DesignResult};
