//! Linear SISO models, the flexible-joint arm of the reference paper, and
//! their evaluation: poles, frequency response, stability margins over every
//! crossing, closed-loop stability and step-response metrics.
//!
//! # Conventions
//! - Polynomial coefficients are in descending powers of s (as in MATLAB and
//!   python-control): `[1.0, 3.0, 2.0]` is `s² + 3s + 2`.
//! - Loops are closed by negative unity feedback around `L = C·G`:
//!   `S = 1/(1 + L)`, `T = L/(1 + L)`, closed-loop poles the roots of
//!   `D + N` (no cancellation of common factors).
//! - Units are in the names: frequencies in rad/s (`freq_rad_s`), times in
//!   seconds (`settling_time_s`), angles in degrees (`phase_margin_deg`),
//!   gains as factors or in dB where the name says so (`gain_margin_db`).
//! - Bad input is an [`Err`] naming the field and the value ([`PlantError`]),
//!   never a panic.
//!
//! # Layers
//! - model: [`Poly`], [`TransferFunction`], [`StateSpace`], [`PlantError`];
//! - [`exact`]: exact decisions on polynomials with binary floating-point
//!   coefficients (big integers) — every stability verdict;
//! - numerics (private): polynomial roots, certified real-root isolation,
//!   root-free stability tests, double-double arithmetic, bracketed Newton;
//! - analysis: [`margins`] (MATLAB `allmargin`, disk margins after Seiler,
//!   Packard & Gahinet 2020), [`closed_loop`] and [`Stability`],
//!   [`step_info`] (MATLAB `stepinfo`), [`bode`]/[`nyquist`],
//!   [`analyze_loop`], and the sampled loop in [`sampled`];
//! - arm: [`FlexibleJoint`] (the paper's model, linear and nonlinear) and the
//!   reproduction of the paper's Table 2 in [`paper`].
//!
//! # Example
//! The margins of `L = 25/(s³ + 10s² + 10s + 10)`: the phase crossover is
//! where `Im D(jω) = 10ω − ω³` vanishes, ω = √10 rad/s, with
//! `D(j√10) = 10 − 100 = −90`, so the gain margin is 90/25 = 3.6.
//! ```
//! use plant::{margins, Stability, TransferFunction};
//!
//! let l = TransferFunction::new(&[25.0], &[1.0, 10.0, 10.0, 10.0])?;
//! let m = margins(&l)?;
//! let pc = m.phase_crossovers[0];
//! assert!((pc.freq_rad_s - 10f64.sqrt()).abs() < 1e-12);
//! assert!((pc.gain_margin - 3.6).abs() < 1e-12);
//! assert_eq!(m.closed_loop_stability, Stability::Stable);
//! # Ok::<(), plant::PlantError>(())
//! ```

#![deny(missing_docs)]
// `!(x > 0.0)` is how the input checks reject NaN together with the values out
// of range (`x <= 0.0` would let NaN through); clippy's suggested
// `partial_cmp` spelling says the same thing less plainly.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub use crate::{
    analysis::{
        freqresp::{auto_grid, bode, log_grid, nyquist, unwrapped_phase_deg, Bode, Nyquist},
        loop_analysis::{analyze_loop, ClosedLoopReport, LoopAnalysis, OpenLoop},
        margins::{
            delay_margin_s, margins, margins_opts, peak_gain_above, wrap_deg, BandGainMargins, DiskMargin,
            GainCrossover, MarginOptions, MarginPeaks, Margins, PhaseCrossover,
        },
        sampled,
        stability::{
            axis_floor_rad_s, characteristic_frequency, characteristic_polynomial, classify, closed_loop,
            closed_loop_clearly_stable, closed_loop_exact, closed_loop_poles, closed_loop_stability,
            count_poles, is_on_axis, open_loop_pole_count, serialize_complex_list, snap_axis_roots,
            ClosedLoop, PoleCount, Stability, AXIS_REL_TOL, HAIR_REL,
        },
        timeresp::{
            impulse_response, step_info, step_info_with, step_info_with_poles, step_response, StepInfo,
            StepInfoOptions, TimeResponse, STIFF_GAP,
        },
    },
    arm::{
        closed_loop::{MoveLaw, MoveSimulation},
        flexible_joint::{ArmSensor, FlexibleJoint, JointStateSpace, Trajectory},
        motion::{Derivatives, Feedforward, RestToRest, REST_TO_REST_COEFFICIENTS},
        ode::{OdeOptions, OdeStats},
        paper,
        sampled::SampledRun,
    },
    model::{
        error::{check_finite, check_non_negative, check_positive, PlantError},
        fmt::{fmt_g, fmt_input},
        poly::Poly,
        ss::{StateSpace, ZohPair},
        tf::{format_poly, TransferFunction, Zpk},
    },
    numerics::real_roots::positive_real_roots,
};
pub use num_complex::Complex64;

mod analysis;
mod arm;
pub mod exact;
mod model;
mod numerics;
#[cfg(test)]
mod test_util;
