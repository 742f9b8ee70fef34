//! plant: linear SISO models, the flexible-joint arm of the reference paper, and
//! their evaluation — poles, frequency response, stability margins over all
//! crossings, closed-loop stability and step-response metrics.
//!
//! Conventions (BRIEF §3): coefficients in descending powers of s; negative unity
//! feedback around the loop `L = C·G`; angles in degrees, frequencies in rad/s,
//! times in seconds, gains in dB where the name says so.

pub mod analysis;
pub mod error;
pub mod flexible_joint;
pub mod freqresp;
mod hqr;
pub mod hurwitz;
pub mod margins;
pub mod ode;
pub mod paper;
pub mod poly;
pub mod real_roots;
pub mod roots;
pub mod sampled;
pub mod ss;
pub mod stability;
#[cfg(test)]
mod test_util;
pub mod tf;
pub mod timeresp;

pub use error::PlantError;
pub use num_complex::Complex64;
pub use poly::Poly;
pub use tf::TransferFunction;
