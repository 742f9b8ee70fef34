//! The paper's evaluation of a loop in one call: open-loop poles and step
//! response, margins over all crossings, and the unity-feedback closed loop.

use crate::analysis::margins::{self, MarginOptions, Margins};
use crate::analysis::stability::{self, serialize_complex_list, Stability};
use crate::analysis::timeresp::{self, StepInfo};
use crate::model::error::PlantError;
use crate::model::tf::TransferFunction;
use num_complex::Complex64;
use serde::Serialize;

/// Open-loop facts of L.
#[derive(Debug, Clone, Serialize)]
pub struct OpenLoop {
    /// Numerator coefficients, descending powers of s.
    pub num: Vec<f64>,
    /// Denominator coefficients, descending powers of s.
    pub den: Vec<f64>,
    /// Poles `[re, im]`, rad/s.
    #[serde(serialize_with = "serialize_complex_list")]
    pub poles: Vec<Complex64>,
    /// Zeros `[re, im]`, rad/s.
    #[serde(serialize_with = "serialize_complex_list")]
    pub zeros: Vec<Complex64>,
    /// Stability class of the open loop itself.
    pub stability: Stability,
    /// DC gain L(0) (null when infinite).
    pub dc_gain: Option<f64>,
    /// Step-response metrics of L itself (MATLAB `stepinfo`).
    pub step: StepInfo,
}

/// Unity-feedback closed loop T = L/(1+L).
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopReport {
    /// Roots of D + N `[re, im]`, rad/s.
    #[serde(serialize_with = "serialize_complex_list")]
    pub poles: Vec<Complex64>,
    /// stable / marginal / unstable, decided exactly.
    pub stability: Stability,
    /// The exact verdict with "by a hair" beside it when a computed pole is
    /// within [`crate::HAIR_REL`]·|p| of the axis ([`crate::ClosedLoop::verdict`]).
    pub verdict: String,
    /// The poles exactly on the jω axis, `±jω` with multiplicity.
    pub axis_pairs: Vec<crate::exact::AxisRoot>,
    /// Open-loop poles in the right half-plane.
    pub open_loop_rhp_poles: usize,
    /// Step-response metrics of T.
    pub step: StepInfo,
}

/// Full evaluation of a loop.
#[derive(Debug, Clone, Serialize)]
pub struct LoopAnalysis {
    /// The open loop L.
    pub open_loop: OpenLoop,
    /// Every margin of L under negative unity feedback.
    pub margins: Margins,
    /// The closed loop.
    pub closed_loop: ClosedLoopReport,
}

/// Evaluate the loop `l` (proper) as the paper does, but correctly.
pub fn analyze_loop(l: &TransferFunction) -> Result<LoopAnalysis, PlantError> {
    l.require_proper("loop")?;
    // Poles and zeros with their multiplicities from the exact square-free
    // factors (a repeated pole is printed once per occurrence at one value,
    // not as a cluster spread by rounding), the axis ones exact.
    let with_mult = |p: &crate::model::poly::Poly| -> Result<Vec<num_complex::Complex64>, PlantError> {
        Ok(crate::exact::roots_with_multiplicity(&crate::exact::ExactPoly::from_poly(p))?
            .into_iter()
            .flat_map(|(r, m)| std::iter::repeat_n(r, m))
            .collect())
    };
    let mut poles = with_mult(l.den())?;
    let zeros = with_mult(l.num())?;
    let cl = stability::closed_loop(l)?;
    let ol_stability = if l.den().degree() == 0 {
        Stability::Stable
    } else {
        let ex = crate::exact::stability(&crate::exact::ExactPoly::from_poly(l.den()))?;
        stability::snap_axis_roots(&mut poles, &ex);
        ex.stability
    };
    let m = margins::margins_opts(
        l,
        &MarginOptions { closed_loop_poles: Some(&cl.poles), ..Default::default() },
    )?;
    let t = l.unity_feedback()?;
    let dc = l.dc_gain();
    Ok(LoopAnalysis {
        open_loop: OpenLoop {
            num: l.num().coeffs().to_vec(),
            den: l.den().coeffs().to_vec(),
            stability: ol_stability,
            poles,
            zeros,
            dc_gain: if dc.is_finite() { Some(dc) } else { None },
            step: timeresp::step_info(l)?,
        },
        margins: m,
        closed_loop: ClosedLoopReport {
            poles: cl.poles.clone(),
            stability: cl.stability,
            verdict: cl.verdict(),
            axis_pairs: cl.axis_pairs.clone(),
            open_loop_rhp_poles: cl.open_loop_rhp_poles,
            step: timeresp::step_info(&t)?,
        },
    })
}
