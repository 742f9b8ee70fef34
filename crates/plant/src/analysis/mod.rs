//! The analysis layer: what a loop `L = C·G` does — frequency response,
//! stability margins, closed-loop stability, time responses and their
//! `stepinfo` metrics, the same margins for the sampled loop, and the
//! one-call evaluation of a loop.

pub(crate) mod freqresp;
pub(crate) mod loop_analysis;
pub(crate) mod margins;
pub mod sampled;
pub(crate) mod stability;
pub(crate) mod timeresp;
