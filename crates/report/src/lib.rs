//! report: the before/after comparison of a design and its self-contained
//! reports (HTML with inline SVG, Markdown, PNG and SVG plots).
//!
//! Data flows one way: a design result ([`design::result_file::ResultFile`])
//! → [`compare`] (margins, step metrics, damping, recomputed with the plant
//! crate) → [`table`] (the comparison as rows of text).

pub mod compare;
pub mod table;

pub use compare::{compare, Comparison};
