//! Stability margins of the negative unity-feedback loop around `L(s)`:
//! every gain crossover (phase and delay margins), every phase crossover
//! (gain margins), real-negative bands, Ms, Mt and the balanced disk margin.
//!
//! # Definitions
//! As MATLAB `allmargin` for the crossover lists and headline values:
//! - a gain crossover is an ω > 0 with |L(jω)| = 1; its phase margin is
//!   `180° + ∠L(jω)` wrapped to (−180°, 180°], its delay margin
//!   `(PM mod 360°)·(π/180)/ω` ([`delay_margin_s`]);
//! - a phase crossover is an ω ≥ 0 where L(jω) is real, negative and finite;
//!   its gain margin is `−20·log10|L(jω)|` dB;
//! - the headline gain margin is the one closest to 0 dB (over phase
//!   crossovers and bands), the headline phase margin the one of smallest
//!   magnitude, the delay margin the smallest over the gain crossovers.
//!
//! With `S = 1/(1 + L)` and `T = L/(1 + L)`: `Ms = ‖S‖∞`, `Mt = ‖T‖∞`, and the
//! balanced disk margin of Seiler, Packard & Gahinet (IEEE CSM 2020) is
//! `α = 1/‖S − 1/2‖∞`, with gain margin `(1 + α/2)/(1 − α/2)` and phase
//! margin `2·atan(α/2)` ([`DiskMargin`]).
//!
//! # Method
//! All crossings are real roots of polynomial equations in x = ω², not read
//! off a frequency grid, then polished by Newton's method on the loop itself
//! (the `crossings` submodule):
//! - gain crossovers: `|N(jω)|² − |D(jω)|² = 0`;
//! - phase crossovers: `Im(N(jω)·conj D(jω)) = 0` with `Re L(jω) < 0`. The
//!   jω-axis poles of L are roots of this polynomial too (D vanishes there) and
//!   are deflated out: they are *not* phase crossovers (python-control and
//!   Octave report spurious gain margins near 1e-14 there). The division runs
//!   from whichever end is stable ([`Poly::deflate`]): from the leading
//!   coefficient, an undamped pole far above the other roots would swamp the
//!   low-order coefficients;
//! - beside a pole of L on the axis |L| → ∞, so it crosses 1 on both sides,
//!   often closer to the pole than the root isolation resolves: those two
//!   crossovers come from the local form of |L| and are polished on L, and
//!   their phase margins come from L evaluated in double-double arithmetic
//!   ([`Poly::eval_jw_accurate`]; D(jω) cancels to a few digits there);
//! - if that polynomial vanishes identically, L(jω) is real at every
//!   frequency (an undamped plant like the paper's): the intervals with
//!   `Re L < 0` are reported as bands and the loop is flagged marginal.
//!
//! The peaks of |S|, |T| and |S − 1/2| come from a certified level-set search
//! (the `peaks` submodule): ascent to a local maximum from seed frequencies,
//! then a proof that `(1 + 1e-9)·γ·|den|² − |num|²` (a polynomial in ω² of
//! the loop's degree) has no positive root, i.e. that no frequency exceeds
//! the level γ; a violation found on the way restarts the ascent there. The
//! value is a polished local maximum evaluated on the factors, so it is exact
//! to rounding at its frequency and within 5e-10 of the supremum. Should the
//! iteration not settle, every stationary point (the roots of `a′b − ab′`,
//! degree 2n − 1) is examined instead.
//!
//! Closed-loop stability is decided exactly from the coefficients of D + N
//! ([`crate::exact`]). The poles of L on the axis are the exact ones of D
//! (with multiplicity) whenever the floating-point coefficient test
//! ([`crate::numerics::hurwitz`]) cannot show that D has no root near the
//! axis but those at the origin; the frequencies where Re/Im of D(jω) and
//! χ(jω) vanish tell the root isolation where the polynomials dip
//! ([`real_roots::Search`]).

use crate::analysis::stability::{self, Stability};
use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::model::tf::TransferFunction;
use crate::numerics::hurwitz;
use crate::numerics::real_roots;
use num_complex::Complex64;
use serde::Serialize;

mod crossings;
mod peaks;
#[cfg(test)]
mod tests;

use crossings::{gain_crossovers, headline_gain_margin, phase_crossovers};
pub use peaks::peak_gain_above;

/// A frequency ω > 0 where |L(jω)| = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainCrossover {
    /// Crossover frequency, rad/s.
    pub freq_rad_s: f64,
    /// `180° + ∠L(jω)` wrapped to (−180°, 180°], degrees.
    pub phase_margin_deg: f64,
    /// Delay margin as MATLAB `allmargin` defines it: the smallest added delay
    /// that brings this crossover's phase to −180°, `(PM mod 360°)·(π/180)/ω`, seconds.
    pub delay_margin_s: f64,
}

/// A finite frequency ω ≥ 0 where L(jω) is real, negative and finite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseCrossover {
    /// Crossover frequency, rad/s.
    pub freq_rad_s: f64,
    /// Gain margin `20·log10(1/|L(jω)|)`, dB (negative: the loop gain must be
    /// *raised* by that factor… i.e. lowering it by |GM| destabilizes).
    pub gain_margin_db: f64,
    /// Gain margin as a factor, `1/|L(jω)|`.
    pub gain_margin: f64,
}

/// An interval of frequencies on which L(jω) is real and negative (every
/// frequency in it is a phase crossover), with the range of gain margins it spans.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandGainMargins {
    /// Lower end of the band, rad/s.
    pub from_rad_s: f64,
    /// Upper end of the band, rad/s (may be `inf`).
    pub to_rad_s: f64,
    /// Smallest gain margin in the band, dB (−inf at a pole of L).
    pub min_gain_margin_db: f64,
    /// Largest gain margin in the band, dB (+inf where L vanishes).
    pub max_gain_margin_db: f64,
    /// Frequency of the largest finite gain margin, rad/s (None if at an end).
    pub max_gain_margin_freq_rad_s: Option<f64>,
}

/// Balanced (σ = 0) disk margin, Seiler–Packard–Gahinet (2020):
/// `α = 1/‖S − 1/2‖∞`, gain margin `(1 + α/2)/(1 − α/2)`, phase margin `2·atan(α/2)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DiskMargin {
    /// Disk size α (0 when the closed loop is not stable).
    pub alpha: f64,
    /// Disk gain margin as a factor (inf when α ≥ 2).
    pub gain_margin: f64,
    /// Disk gain margin, dB.
    pub gain_margin_db: f64,
    /// Disk phase margin, degrees.
    pub phase_margin_deg: f64,
    /// Frequency of the peak of |S − 1/2|, rad/s.
    pub freq_rad_s: f64,
}

impl DiskMargin {
    /// The balanced disk margin of disk size `alpha` = 1/‖S − 1/2‖∞ whose
    /// peak is at `freq_rad_s`: gain margin `(1 + α/2)/(1 − α/2)` (infinite
    /// for α ≥ 2), phase margin `2·atan(α/2)`.
    pub fn from_alpha(alpha: f64, freq_rad_s: f64) -> DiskMargin {
        let dgm = if alpha >= 2.0 { f64::INFINITY } else { (1.0 + alpha / 2.0) / (1.0 - alpha / 2.0) };
        DiskMargin {
            alpha,
            gain_margin: dgm,
            gain_margin_db: 20.0 * dgm.log10(),
            phase_margin_deg: (2.0 * (alpha / 2.0).atan()).to_degrees(),
            freq_rad_s,
        }
    }
}

/// All stability margins of the loop. Headline values follow MATLAB
/// `allmargin`/`margin`: the gain margin closest to 0 dB (over phase
/// crossovers and bands) and the phase margin of smallest magnitude.
///
/// Serialized with every field in order and, after `phase_crossovers`, the
/// band bounds `real_negative_bands` (`[from_rad_s, to_rad_s]` pairs, from
/// [`Margins::real_negative_bands`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Margins {
    /// Every gain crossover, by increasing frequency.
    pub gain_crossovers: Vec<GainCrossover>,
    /// Every isolated phase crossover, by increasing frequency.
    pub phase_crossovers: Vec<PhaseCrossover>,
    /// Every band of frequencies on which L(jω) is real and negative, by
    /// increasing frequency, with the range of gain margins it spans.
    pub band_gain_margins: Vec<BandGainMargins>,
    /// Headline gain margin, dB (None without phase crossovers).
    pub gain_margin_db: Option<f64>,
    /// Frequency of the headline gain margin, rad/s.
    pub gain_margin_freq_rad_s: Option<f64>,
    /// Headline phase margin, degrees (None without gain crossovers).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of the headline phase margin, rad/s.
    pub phase_margin_freq_rad_s: Option<f64>,
    /// Smallest delay margin over the gain crossovers, seconds.
    pub delay_margin_s: Option<f64>,
    /// Ms = ‖S‖∞, peak of |1/(1+L(jω))| (None when the closed loop is unstable;
    /// infinite when it is marginal).
    pub ms: Option<f64>,
    /// Frequency of the Ms peak, rad/s.
    pub ms_freq_rad_s: Option<f64>,
    /// Mt = ‖T‖∞, peak of |L/(1+L)| (None when the closed loop is unstable).
    pub mt: Option<f64>,
    /// Frequency of the Mt peak, rad/s.
    pub mt_freq_rad_s: Option<f64>,
    /// Balanced disk margin (None when the closed loop is unstable).
    pub disk_margin: Option<DiskMargin>,
    /// Closed-loop stability (roots of D + N).
    pub closed_loop_stability: Stability,
    /// True when the loop sits on the stability boundary: a real-negative band,
    /// or closed-loop poles on the imaginary axis.
    pub marginal: bool,
}

impl Margins {
    /// The bounds `[from_rad_s, to_rad_s]` of each band on which L(jω) is
    /// real and negative (those of [`Margins::band_gain_margins`]).
    pub fn real_negative_bands(&self) -> Vec<[f64; 2]> {
        self.band_gain_margins.iter().map(|b| [b.from_rad_s, b.to_rad_s]).collect()
    }

    /// Replace every frequency (rad/s) by `f` of it — crossovers, bands,
    /// headline frequencies and peak frequencies — and recompute the delay
    /// margins from the new crossover frequencies. The sampled loop maps its
    /// w-plane frequencies to physical ones this way.
    pub fn map_frequencies(&mut self, f: impl Fn(f64) -> f64) {
        for g in self.gain_crossovers.iter_mut() {
            g.freq_rad_s = f(g.freq_rad_s);
            g.delay_margin_s = delay_margin_s(g.phase_margin_deg, g.freq_rad_s);
        }
        for p in self.phase_crossovers.iter_mut() {
            p.freq_rad_s = f(p.freq_rad_s);
        }
        for b in self.band_gain_margins.iter_mut() {
            b.from_rad_s = f(b.from_rad_s);
            b.to_rad_s = f(b.to_rad_s);
            b.max_gain_margin_freq_rad_s = b.max_gain_margin_freq_rad_s.map(&f);
        }
        self.gain_margin_freq_rad_s = self.gain_margin_freq_rad_s.map(&f);
        self.phase_margin_freq_rad_s = self.phase_margin_freq_rad_s.map(&f);
        self.ms_freq_rad_s = self.ms_freq_rad_s.map(&f);
        self.mt_freq_rad_s = self.mt_freq_rad_s.map(&f);
        if let Some(d) = self.disk_margin.as_mut() {
            d.freq_rad_s = f(d.freq_rad_s);
        }
        self.delay_margin_s = min_delay_margin_s(&self.gain_crossovers);
    }
}

impl Serialize for Margins {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Margins", 16)?;
        st.serialize_field("gain_crossovers", &self.gain_crossovers)?;
        st.serialize_field("phase_crossovers", &self.phase_crossovers)?;
        st.serialize_field("real_negative_bands", &self.real_negative_bands())?;
        st.serialize_field("band_gain_margins", &self.band_gain_margins)?;
        st.serialize_field("gain_margin_db", &self.gain_margin_db)?;
        st.serialize_field("gain_margin_freq_rad_s", &self.gain_margin_freq_rad_s)?;
        st.serialize_field("phase_margin_deg", &self.phase_margin_deg)?;
        st.serialize_field("phase_margin_freq_rad_s", &self.phase_margin_freq_rad_s)?;
        st.serialize_field("delay_margin_s", &self.delay_margin_s)?;
        st.serialize_field("ms", &self.ms)?;
        st.serialize_field("ms_freq_rad_s", &self.ms_freq_rad_s)?;
        st.serialize_field("mt", &self.mt)?;
        st.serialize_field("mt_freq_rad_s", &self.mt_freq_rad_s)?;
        st.serialize_field("disk_margin", &self.disk_margin)?;
        st.serialize_field("closed_loop_stability", &self.closed_loop_stability)?;
        st.serialize_field("marginal", &self.marginal)?;
        st.end()
    }
}

/// The smallest delay margin over the gain crossovers, seconds.
fn min_delay_margin_s(gc: &[GainCrossover]) -> Option<f64> {
    gc.iter().map(|g| g.delay_margin_s).min_by(|a, b| a.total_cmp(b))
}

/// Which of the peaks of |S|, |T| and |S − 1/2| [`margins_opts`] computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarginPeaks {
    /// The crossings only: Ms, Mt and the disk margin are left `None` (an
    /// optimizer's inner loop when no requirement needs the peaks).
    None,
    /// Ms only, besides the crossings: what python-control's
    /// `stability_margins(returnall=True)` and MATLAB's `allmargin` report
    /// (python's "stability margin" is 1/Ms). Mt and the disk margin are `None`.
    Ms,
    /// Ms, Mt and the balanced disk margin.
    #[default]
    All,
}

/// Settings of [`margins_opts`]. The default computes every peak and decides
/// the closed-loop stability itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct MarginOptions<'a> {
    /// Which peaks to compute (default [`MarginPeaks::All`]).
    pub peaks: MarginPeaks,
    /// The closed-loop poles, roots of `D + N` in rad/s, when the caller has
    /// them already (the peak searches' seeds). Default `None`: they come
    /// from the coefficients of `D + N`, or its roots.
    pub closed_loop_poles: Option<&'a [Complex64]>,
    /// The closed-loop class, when the caller has decided it already with
    /// [`crate::closed_loop_stability`] (it is exact); default `None`: decided here.
    pub closed_loop_stability: Option<Stability>,
}

impl MarginOptions<'_> {
    /// Check the settings: every given closed-loop pole must be finite.
    pub fn validate(&self) -> Result<(), PlantError> {
        for (i, p) in self.closed_loop_poles.unwrap_or(&[]).iter().enumerate() {
            if !(p.re.is_finite() && p.im.is_finite()) {
                return Err(PlantError::Invalid {
                    field: format!("closed_loop_poles[{i}]"),
                    message: format!("{p} is not a finite complex number"),
                });
            }
        }
        Ok(())
    }
}

/// Every margin of the proper loop `l`, with every peak:
/// [`margins_opts`] with the default [`MarginOptions`].
pub fn margins(l: &TransferFunction) -> Result<Margins, PlantError> {
    margins_opts(l, &MarginOptions::default())
}

/// The margins of the proper loop `l` (MATLAB `allmargin` for the crossover
/// lists and headline values, module docs), with the peaks and closed-loop
/// facts that `opts` selects.
pub fn margins_opts(l: &TransferFunction, opts: &MarginOptions) -> Result<Margins, PlantError> {
    opts.validate()?;
    l.require_proper("loop")?;
    let facts = match opts.closed_loop_poles {
        Some(poles) => {
            let class = match opts.closed_loop_stability {
                Some(c) => c,
                None => stability::closed_loop_stability(l)?,
            };
            ClFacts::from_poles(class, poles)
        }
        None => ClFacts::from_coefficients(l)?,
    };
    compute(l, facts, opts.peaks)
}

/// What the margins need to know about the closed loop.
struct ClFacts {
    stability: Stability,
    /// Frequencies (rad/s) near which the |S|, |T| peaks are likely.
    peak_seeds_rad_s: Vec<f64>,
    /// For a marginal loop, the frequency (rad/s) of a pole on the axis.
    axis_freq_rad_s: f64,
}

impl ClFacts {
    /// The class decided exactly ([`stability::closed_loop_exact`]); the
    /// peak seeds from the coefficients of `D + N` ([`hurwitz`], values
    /// only) when they are found there, else from its roots.
    fn from_coefficients(l: &TransferFunction) -> Result<ClFacts, PlantError> {
        let ex = stability::closed_loop_exact(l)?;
        let chi = stability::characteristic_polynomial(l)?;
        let cs = hurwitz::stability_from_coefficients(chi.coeffs());
        Ok(match cs.stability {
            Some(_) if ex.axis_pairs.is_empty() => {
                // A lightly damped closed-loop pole puts a zero of Re χ(jω) or
                // Im χ(jω) next to its frequency: the peak search's seeds.
                let mut seeds = cs.re_zero_freqs_rad_s;
                seeds.extend(cs.im_zero_freqs_rad_s);
                ClFacts { stability: ex.stability, peak_seeds_rad_s: seeds, axis_freq_rad_s: 0.0 }
            }
            _ => {
                let mut poles = chi.roots()?;
                stability::snap_axis_roots(&mut poles, &ex);
                let mut f = ClFacts::from_poles(ex.stability, &poles);
                if let Some(a) = ex.axis_pairs.first() {
                    f.axis_freq_rad_s = a.freq_rad_s;
                }
                f
            }
        })
    }

    fn from_poles(stability: Stability, poles: &[Complex64]) -> ClFacts {
        let axis_freq_rad_s = poles
            .iter()
            .filter(|p| stability::is_on_axis(**p, 0.0) || p.re.abs() <= 1e-8 * p.norm())
            .map(|p| p.im.abs())
            .next()
            .unwrap_or(0.0);
        let peak_seeds_rad_s = poles.iter().filter(|p| p.im > 0.0).map(|p| p.im).collect();
        ClFacts { stability, peak_seeds_rad_s, axis_freq_rad_s }
    }
}

/// Geometric mean of the magnitudes of the non-zero roots of `num` and `den`
/// together, from the coefficients alone (the product of a polynomial's
/// non-zero root magnitudes is |last non-zero coefficient / leading one|);
/// 1 when there are none. The frequency scale of the crossing polynomials.
fn root_scale(num: &Poly, den: &Poly) -> f64 {
    let (mut log_sum, mut count) = (0.0, 0usize);
    for p in [num, den] {
        let c = p.coeffs();
        if p.is_zero() {
            continue;
        }
        let trailing = c.iter().rev().take_while(|&&v| v == 0.0).count();
        let k = c.len() - 1 - trailing;
        if k > 0 {
            log_sum += (c[k] / c[0]).abs().ln();
            count += k;
        }
    }
    let w = (log_sum / count.max(1) as f64).exp();
    if count > 0 && w.is_finite() && w > 0.0 {
        w
    } else {
        1.0
    }
}

fn compute(l: &TransferFunction, cl: ClFacts, peaks: MarginPeaks) -> Result<Margins, PlantError> {
    let cl_stability = cl.stability;
    let w0 = root_scale(l.num(), l.den());
    let sc = Scaled::new(l, w0);
    let ol = open_loop_facts(l, &sc)?;

    let gain_crossovers = gain_crossovers(l, &sc, &ol.mode_x, &ol.axis_w)?;
    let (phase_crossovers, bands) = phase_crossovers(l, &sc, &ol.axis_w)?;

    // Band mode: L(jω) is real, so each crossover's phase is exactly 0° or 180°.
    let gain_crossovers: Vec<GainCrossover> = if bands.is_empty() {
        gain_crossovers
    } else {
        gain_crossovers
            .into_iter()
            .map(|g| {
                let re = l.freq_response(g.freq_rad_s).re;
                let pm: f64 = if re < 0.0 { 0.0 } else { 180.0 };
                GainCrossover { phase_margin_deg: pm, delay_margin_s: delay_margin_s(pm, g.freq_rad_s), ..g }
            })
            .collect()
    };

    let (gm, gm_w) = headline_gain_margin(&phase_crossovers, &bands, &gain_crossovers);
    let pm =
        gain_crossovers.iter().min_by(|a, b| a.phase_margin_deg.abs().total_cmp(&b.phase_margin_deg.abs()));
    let dm = min_delay_margin_s(&gain_crossovers);

    let stable = cl_stability == Stability::Stable;
    let marginal_cl = cl_stability == Stability::Marginal;
    let (ms, mt, disk) = if peaks != MarginPeaks::None && (stable || marginal_cl) {
        peaks::loop_peaks(&sc, &cl, &ol.mode_x, &gain_crossovers, peaks)?
    } else {
        (None, None, None)
    };

    Ok(Margins {
        marginal: !bands.is_empty() || marginal_cl,
        gain_margin_db: gm,
        gain_margin_freq_rad_s: gm_w,
        phase_margin_deg: pm.map(|g| g.phase_margin_deg),
        phase_margin_freq_rad_s: pm.map(|g| g.freq_rad_s),
        delay_margin_s: dm,
        gain_crossovers,
        phase_crossovers,
        band_gain_margins: bands,
        ms: ms.map(|p| p.value),
        ms_freq_rad_s: ms.map(|p| p.freq_rad_s),
        mt: mt.map(|p| p.value),
        mt_freq_rad_s: mt.map(|p| p.freq_rad_s),
        disk_margin: disk,
        closed_loop_stability: cl_stability,
    })
}

/// What the margins need to know about the poles of L.
struct OpenLoopFacts {
    /// Frequencies (scaled by w0, ω ≥ 0, with multiplicity) of the poles of L
    /// on the imaginary axis, classified as [`stability::is_on_axis`] does.
    axis_w: Vec<f64>,
    /// x = (ω/w0)² where Re D(jω) or Im D(jω) vanishes, ascending: a lightly
    /// damped pole of L sits next to one (hints for the root isolation).
    mode_x: Vec<f64>,
}

/// The poles of L on the axis, and where its lightly damped ones are.
///
/// Computing every pole of L for this costs an eigenvalue problem; usually
/// there is no axis pole but the integrators (trailing zero coefficients of
/// D), and the coefficient test of [`crate::numerics::hurwitz`] settles that: when it
/// decides the class of D's roots, no root but those at the origin is within
/// the axis tolerance. With an undamped mode, [`hurwitz::axis_root_frequencies_given`]
/// deflates it and decides the rest. Otherwise all poles are computed and
/// classified.
fn open_loop_facts(l: &TransferFunction, sc: &Scaled) -> Result<OpenLoopFacts, PlantError> {
    if l.den().degree() == 0 {
        return Ok(OpenLoopFacts { axis_w: vec![], mode_x: vec![] });
    }
    let cs = hurwitz::stability_from_coefficients(l.den().coeffs());
    let inv_w0 = 1.0 / sc.w0;
    let mut mode_x: Vec<f64> = cs
        .re_zero_freqs_rad_s
        .iter()
        .chain(&cs.im_zero_freqs_rad_s)
        .map(|w| (w * inv_w0) * (w * inv_w0))
        .collect();
    mode_x.sort_by(|a, b| a.total_cmp(b));
    if cs.stability.is_some() {
        return Ok(OpenLoopFacts { axis_w: vec![0.0; cs.origin_roots], mode_x });
    }
    // An undamped mode (the arm's own): deflated from the coefficients
    // when its frequencies are found that way (values, checked by the
    // deflation), else the exact axis roots of D with multiplicity.
    if let Some(w) = hurwitz::axis_root_frequencies_given(l.den().coeffs(), &cs) {
        return Ok(OpenLoopFacts { axis_w: w.into_iter().map(|w| w * inv_w0).collect(), mode_x });
    }
    let ex = crate::exact::stability(&crate::exact::ExactPoly::from_poly(l.den()))?;
    let mut axis_w = vec![0.0; ex.origin_roots];
    for a in &ex.axis_pairs {
        axis_w.extend(std::iter::repeat_n(a.freq_rad_s * inv_w0, a.multiplicity));
    }
    Ok(OpenLoopFacts { axis_w, mode_x })
}

/// MATLAB's delay margin for a crossover: `(PM mod 360°)·(π/180)/ω`, seconds.
pub fn delay_margin_s(phase_margin_deg: f64, freq_rad_s: f64) -> f64 {
    phase_margin_deg.rem_euclid(360.0).to_radians() / freq_rad_s
}

/// Wrap an angle in degrees to (−180°, 180°].
pub fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// The loop with s scaled by w0 (s = w0·z) and both polynomials divided by the
/// same constant, so the crossing polynomials are well conditioned.
struct Scaled {
    num: Poly,
    den: Poly,
    /// |N(jω)|² and |D(jω)|² as polynomials in x = ω².
    num2: Poly,
    den2: Poly,
    w0: f64,
}

impl Scaled {
    fn new(l: &TransferFunction, w0: f64) -> Scaled {
        let d = l.den().scale_variable(w0);
        let n = l.num().scale_variable(w0);
        let c = d.max_abs().max(n.max_abs());
        let (num, den) = (n.scale(1.0 / c), d.scale(1.0 / c));
        Scaled { num2: mag2_in_x(&num), den2: mag2_in_x(&den), num, den, w0 }
    }
}

/// |p(jω)|² as a polynomial in x = ω²: with ascending coefficients pₖ, the
/// coefficient of xᵐ is `Σ_{k+l=2m} pₖ·p_l·(−1)^((k−l)/2)` =
/// `p_m² + 2·Σ_{i≥1} (−1)ⁱ·p_{m+i}·p_{m−i}` (the odd-power terms cancel).
fn mag2_in_x(p: &Poly) -> Poly {
    let c = p.coeffs();
    let n = c.len() - 1;
    let asc = |k: usize| c[n - k];
    let out: Vec<f64> = (0..=n)
        .rev()
        .map(|m| {
            let mut v = asc(m) * asc(m);
            for i in 1..=m.min(n - m) {
                let t = 2.0 * asc(m + i) * asc(m - i);
                v += if i % 2 == 0 { t } else { -t };
            }
            v
        })
        .collect();
    Poly::from_coeffs(out)
}

/// The coefficients of p(ω) multiplying powers of one parity, as a polynomial
/// in x = ω²: for an even p(ω) = q(ω²) (`odd` false) or an odd p(ω) = ω·q(ω²)
/// (`odd` true), the polynomial q.
fn parity_in_x(p: &Poly, odd: bool) -> Poly {
    let n = p.degree();
    let want = usize::from(odd);
    let out: Vec<f64> =
        p.coeffs().iter().enumerate().filter(|(i, _)| (n - i) % 2 == want).map(|(_, &a)| a).collect();
    Poly::from_coeffs(if out.is_empty() { vec![0.0] } else { out })
}

/// For an even polynomial p(ω) = q(ω²), the polynomial q in x = ω².
fn even_in_x(p: &Poly) -> Poly {
    parity_in_x(p, false)
}

/// For an odd polynomial p(ω) = ω·q(ω²), the polynomial q in x = ω².
fn odd_over_w_in_x(p: &Poly) -> Poly {
    parity_in_x(p, true)
}

/// Relative size of |q(x)| at a critical point below which it counts as a
/// double root (tangency) candidate; each candidate is verified on L itself.
const TANGENT_REL_TOL: f64 = 1e-10;

/// Candidate positive real roots x > 0 of q (double roots included as
/// candidates, for polishing and verification by the caller), with `hints`
/// (ascending) where q may dip towards zero ([`real_roots::Search`]).
fn positive_real_roots(q: &Poly, hints: &[f64]) -> Result<Vec<f64>, PlantError> {
    if q.is_zero() || q.degree() == 0 {
        return Ok(vec![]);
    }
    let mut out = Vec::new();
    let search = real_roots::Search { tangent_rel_tol: TANGENT_REL_TOL, hints };
    if real_roots::positive_real_roots_with(q.coeffs(), &search, &mut out) {
        return Ok(out);
    }
    // Pathological coefficients defeated the subdivision: all complex roots,
    // keeping the nearly real ones (a double root splits into a pair with a
    // small imaginary part).
    Ok(q.roots()?.into_iter().filter(|z| z.re > 0.0 && z.im.abs() <= 1e-5 * z.norm()).map(|z| z.re).collect())
}

/// Stationary points x > 0 of a(x)/b(x): positive real roots of a'b − ab'.
fn stationary_points_x(a: &Poly, b: &Poly) -> Result<Vec<f64>, PlantError> {
    let d = a.derivative().mul(b).sub(&a.mul(&b.derivative()));
    positive_real_roots(&d, &[])
}
