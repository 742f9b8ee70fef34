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
    /// The poles that are exact multiple roots (square-free decomposition of
    /// the denominator), each once with its multiplicity.
    #[serde(serialize_with = "serialize_multiple")]
    pub multiple_poles: Vec<(Complex64, usize)>,
    /// The zeros that are exact multiple roots, each once with its multiplicity.
    #[serde(serialize_with = "serialize_multiple")]
    pub multiple_zeros: Vec<(Complex64, usize)>,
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
    let factored = |p: &crate::model::poly::Poly| -> Result<Vec<(Complex64, usize)>, PlantError> {
        if p.degree() == 0 {
            return Ok(Vec::new());
        }
        crate::exact::roots_with_multiplicity(&crate::exact::ExactPoly::from_poly(p))
    };
    let expand = |v: &[(Complex64, usize)]| -> Vec<Complex64> {
        let mut out: Vec<Complex64> = v.iter().flat_map(|&(r, m)| std::iter::repeat_n(r, m)).collect();
        out.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        out
    };
    let (pf, zf) = (factored(l.den())?, factored(l.num())?);
    let mut poles = expand(&pf);
    let zeros = expand(&zf);
    let cl = stability::closed_loop(l)?;
    let ol_stability = if l.den().degree() == 0 {
        Stability::Stable
    } else {
        // The exact axis roots, the others classified as values
        // ([`stability::open_loop_pole_count`]).
        let ex = crate::exact::stability(&crate::exact::ExactPoly::from_poly(l.den()))?;
        stability::snap_axis_roots(&mut poles, &ex);
        stability::classify(&poles)
    };
    let m = margins::margins_opts(
        l,
        &MarginOptions {
            closed_loop_poles: Some(&cl.poles),
            closed_loop_stability: Some(cl.stability),
            ..Default::default()
        },
    )?;
    let t = l.unity_feedback()?;
    let dc = l.dc_gain();
    // The open-loop step from the same poles (exact axis roots, exact multiplicities).
    let ol_step = timeresp::step_info_with_poles(l, &Default::default(), &poles)?;
    Ok(LoopAnalysis {
        open_loop: OpenLoop {
            num: l.num().coeffs().to_vec(),
            den: l.den().coeffs().to_vec(),
            stability: ol_stability,
            multiple_poles: multiple(&pf, &poles),
            multiple_zeros: multiple(&zf, &zeros),
            poles,
            zeros,
            dc_gain: if dc.is_finite() { Some(dc) } else { None },
            step: ol_step,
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

/// The multiple roots of a factored list, at the values the expanded list
/// holds (axis roots snapped there).
fn multiple(factored: &[(Complex64, usize)], expanded: &[Complex64]) -> Vec<(Complex64, usize)> {
    factored
        .iter()
        .filter(|(_, m)| *m > 1)
        .map(|&(r, m)| {
            let at = expanded
                .iter()
                .min_by(|a, b| (**a - r).norm().total_cmp(&(**b - r).norm()))
                .copied()
                .unwrap_or(r);
            (at, m)
        })
        .collect()
}

/// `[[re, im], multiplicity]` pairs.
fn serialize_multiple<S: serde::Serializer>(v: &[(Complex64, usize)], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for (z, m) in v {
        seq.serialize_element(&([z.re, z.im], m))?;
    }
    seq.end()
}
