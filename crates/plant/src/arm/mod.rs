//! The flexible-joint arm of the reference paper: its parameters and
//! models, the nonlinear simulation (with the integrator it runs on) and
//! the reproduction of the paper's Table 2.

pub(crate) mod closed_loop;
pub(crate) mod flexible_joint;
pub(crate) mod motion;
pub(crate) mod ode;
pub mod paper;
pub(crate) mod sampled;
