//! Stability margins of the negative unity-feedback loop around `L(s)`:
//! every gain crossover (phase and delay margins), every phase crossover
//! (gain margins), real-negative bands, Ms, Mt and the balanced disk margin.
//!
//! Definitions are those of BRIEF §3 (MATLAB `allmargin` for the crossover
//! lists and headline values; Seiler, Packard & Gahinet, IEEE CSM 2020 for
//! disk margins). All crossings are found as real roots of polynomial
//! equations in ω² — not read off a frequency grid — and then polished by
//! Newton's method on the loop itself:
//! - gain crossovers: `|N(jω)|² − |D(jω)|² = 0`;
//! - phase crossovers: `Im(N(jω)·conj D(jω)) = 0` with `Re L(jω) < 0`. The
//!   jω-axis poles of L are roots of this polynomial too (D vanishes there) and
//!   are deflated out: they are *not* phase crossovers (python-control and
//!   Octave report spurious gain margins near 1e-14 there). The division runs
//!   from whichever end is stable ([`Poly::deflate`]): from the leading
//!   coefficient, an undamped pole far above the other roots swamps the
//!   low-order coefficients, and genuine phase crossovers were lost that way;
//! - beside a pole of L on the axis |L| → ∞, so it crosses 1 on both sides,
//!   often closer to the pole than the root isolation resolves: those two
//!   crossovers come from the local form of |L| and are polished on L, and
//!   their phase margins come from L evaluated in double-double arithmetic
//!   ([`Poly::eval_jw_accurate`]; D(jω) cancels to a few digits there);
//! - if that polynomial vanishes identically, L(jω) is real at every
//!   frequency (an undamped plant like the paper's): the intervals with
//!   `Re L < 0` are reported as bands and the loop is flagged marginal;
//! - peaks of |S|, |T| and |S − 1/2| by a certified level-set search: ascent
//!   to a local maximum from seed frequencies, then a proof that
//!   `(1 + 1e-9)·γ·|den|² − |num|²` (a polynomial in ω² of the loop's degree)
//!   has no positive root, i.e. that no frequency exceeds the level; a
//!   violation found on the way restarts the ascent there (`peak_in_x`).
//!   The value is a polished local maximum evaluated on the factors, so it is
//!   exact to rounding at its frequency and within 5e-10 of the supremum.
//!   (The former search through every stationary point, the roots of
//!   `a'b − ab'` of degree 2n − 1, is kept as the fallback; it lost flat and
//!   very narrow peaks: up to 1.1e-4 low on random loops, and a |T| peak of
//!   1.18 next to a closed-loop pole at ζ = 3.4e-7.)
//!
//! Closed-loop stability comes from the coefficients of D + N through
//! [`crate::numerics::hurwitz`] (argument principle, no roots) unless a closed-loop
//! pole may lie within the axis tolerance; then from the roots. The poles of
//! L on the axis come from the coefficients of D the same way (an undamped
//! mode is found by Newton's method and deflated), and the frequencies where
//! Re/Im of D(jω) and χ(jω) vanish tell the root isolation where the
//! polynomials dip ([`real_roots::Search`]).

use crate::analysis::stability::{self, Stability};
use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::model::tf::TransferFunction;
use crate::numerics::hurwitz;
use crate::numerics::real_roots::{self, Variable};
use num_complex::Complex64;
use serde::Serialize;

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

/// Peak of |F(jω)| over ω ≥ 0 (value may be `inf` for a pole on the axis).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peak {
    /// Peak magnitude (absolute, not dB).
    pub value: f64,
    /// Frequency of the peak, rad/s (`inf` when approached as ω → ∞).
    pub freq_rad_s: f64,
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
    /// them already: the closed-loop stability is then their class
    /// ([`crate::classify`]). Default `None`: the stability comes from the
    /// coefficients of `D + N` when they decide it (the argument principle,
    /// no roots), from its roots otherwise (a closed-loop pole within about
    /// 1e-6 relative of the axis).
    pub closed_loop_poles: Option<&'a [Complex64]>,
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
        Some(poles) => ClFacts::from_poles(stability::classify(poles), poles),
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
    /// From the coefficients of `D + N` ([`hurwitz`]) when they decide the
    /// stability, else from its roots.
    fn from_coefficients(l: &TransferFunction) -> Result<ClFacts, PlantError> {
        let chi = stability::characteristic_polynomial(l)?;
        let cs = hurwitz::stability_from_coefficients(chi.coeffs());
        Ok(match cs.stability {
            Some(stability) => {
                // A lightly damped closed-loop pole puts a zero of Re χ(jω) or
                // Im χ(jω) next to its frequency: the peak search's seeds.
                // Marginal here means exact roots at the origin only.
                let mut seeds = cs.re_zero_freqs_rad_s;
                seeds.extend(cs.im_zero_freqs_rad_s);
                ClFacts { stability, peak_seeds_rad_s: seeds, axis_freq_rad_s: 0.0 }
            }
            None => {
                let poles = chi.roots()?;
                ClFacts::from_poles(stability::classify(&poles), &poles)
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
        let d = &sc.den;
        let n = &sc.num;
        let dn = d.add(n);
        // Peaks sit near lightly damped closed-loop poles or near crossover.
        let seeds: Vec<f64> = cl
            .peak_seeds_rad_s
            .iter()
            .chain(gain_crossovers.iter().map(|g| &g.freq_rad_s))
            .map(|w| w / w0)
            .collect();
        // Where the certificate polynomials may dip towards zero: beside the
        // lightly damped closed-loop and open-loop modes.
        let mut hints: Vec<f64> = seeds.iter().map(|w| w * w).chain(ol.mode_x.iter().copied()).collect();
        hints.sort_by(|a, b| a.total_cmp(b));
        // |F(jω)|² = a(ω²)/b(ω²) for F = S, T and S − 1/2 (denominator |D + N|²,
        // times 4 for the last), with the limit of |F| as ω → ∞.
        let chi2 = mag2_in_x(&dn);
        // D and N at the seeds, evaluated once for the three peaks; each peak's
        // ascent starts from its highest seed.
        let at_seeds: Vec<(f64, Complex64, Complex64)> = seeds
            .iter()
            .filter(|w| **w > 0.0 && w.is_finite())
            .map(|&w| {
                let s = Complex64::new(0.0, w);
                (w * w, d.eval(s), n.eval(s))
            })
            .collect();
        let start = |f: fn(Complex64, Complex64) -> f64| {
            at_seeds
                .iter()
                .map(|&(x, dv, nv)| (f(dv, nv), x))
                .filter(|(v, _)| v.is_finite())
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, x)| x)
        };
        let peak =
            |a: &Poly, b: &Poly, num: &Poly, den: &Poly, x0: Option<f64>| -> Result<Peak, PlantError> {
                if marginal_cl {
                    Ok(Peak { value: f64::INFINITY, freq_rad_s: cl.axis_freq_rad_s })
                } else {
                    let lim =
                        if num.degree() == den.degree() { (num.lead() / den.lead()).abs() } else { 0.0 };
                    let (v, w) = peak_in_x(&Ratio { a, b, num, den }, lim * lim, x0, &hints)?;
                    Ok(Peak { value: v.sqrt(), freq_rad_s: w * w0 })
                }
            };
        let ms = peak(&sc.den2, &chi2, d, &dn, start(|dv, nv| (dv / (dv + nv)).norm_sqr()))?;
        if peaks == MarginPeaks::Ms {
            (Some(ms), None, None)
        } else {
            let mt = peak(&sc.num2, &chi2, n, &dn, start(|dv, nv| (nv / (dv + nv)).norm_sqr()))?;
            let d_minus_n = d.sub(n);
            let half = peak(
                &mag2_in_x(&d_minus_n),
                &chi2.scale(4.0),
                &d_minus_n,
                &dn.scale(2.0),
                start(|dv, nv| ((dv - nv) / (dv + nv)).norm_sqr()),
            )?;
            let alpha = if half.value.is_finite() && half.value > 0.0 { 1.0 / half.value } else { 0.0 };
            let disk = DiskMargin::from_alpha(alpha, half.freq_rad_s);
            (Some(ms), Some(mt), Some(disk))
        }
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
    // An undamped mode (the arm's own): deflated from the coefficients.
    if let Some(w) = hurwitz::axis_root_frequencies_given(l.den().coeffs(), &cs) {
        return Ok(OpenLoopFacts { axis_w: w.into_iter().map(|w| w * inv_w0).collect(), mode_x });
    }
    let poles = l.poles()?;
    let floor = stability::axis_floor_rad_s(&poles);
    let axis_w = poles
        .iter()
        .filter(|p| stability::is_on_axis(**p, floor) && p.im >= 0.0)
        .map(|p| p.im * inv_w0)
        .collect();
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

/// `N'/N − D'/D` at s (so that d/dω ln L(jω) = j·r(jω)).
fn log_derivative(l: &TransferFunction, s: Complex64) -> (Complex64, Complex64) {
    let (n, dn) = l.num().eval_with_derivative(s);
    let (d, dd) = l.den().eval_with_derivative(s);
    (n / d, dn / n - dd / d)
}

/// Newton on f(ω) with f' given, keeping only improving steps; returns ω.
/// The start is a root of the crossing polynomial, already accurate to a few
/// ulps of the polynomial's conditioning, so a handful of steps suffice.
/// `curved`: f may bend on the scale of the step itself (next to a pole of
/// L), so a small step is not taken as converged without checking it.
fn newton_1d(mut w: f64, curved: bool, f: impl Fn(f64) -> (f64, f64)) -> f64 {
    let (mut v, mut dv) = f(w);
    for _ in 0..12 {
        if v == 0.0 || dv == 0.0 || !dv.is_finite() {
            break;
        }
        let cand = w - v / dv;
        if !(cand > 0.0) {
            break;
        }
        // A step this small in the quadratic regime leaves an error of its
        // square: the result is exact to rounding without another evaluation.
        if !curved && (cand - w).abs() <= 1e-12 * w {
            return cand;
        }
        let (vc, dvc) = f(cand);
        if !(vc.abs() < v.abs()) {
            break;
        }
        let done = (cand - w).abs() <= 4.0 * f64::EPSILON * w;
        w = cand;
        v = vc;
        dv = dvc;
        if done {
            break;
        }
    }
    w
}

fn dedupe_sorted(v: &mut Vec<f64>) {
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1e-300));
}

/// Every gain crossover of L.
fn gain_crossovers(
    l: &TransferFunction,
    sc: &Scaled,
    hints: &[f64],
    axis_w: &[f64],
) -> Result<Vec<GainCrossover>, PlantError> {
    let polish = |w: f64, curved: bool| {
        newton_1d(w, curved, |w| {
            let s = Complex64::new(0.0, w);
            let (lv, r) = log_derivative(l, s);
            (lv.norm().ln(), -r.im)
        })
    };
    let q = sc.num2.sub(&sc.den2);
    let mut ws: Vec<f64> = positive_real_roots(&q, hints)?
        .into_iter()
        .map(|x| polish(x.sqrt() * sc.w0, false))
        .filter(|&w| (l.freq_response(w).norm().ln()).abs() < 1e-7)
        .collect();
    dedupe_sorted(&mut ws);
    // |L| → ∞ at a pole on the axis, so it crosses 1 on both sides; when
    // |N| is small there the two crossovers are closer together than the
    // root isolation resolves (|N|²−|D|² has a near-double root), and their
    // phase margins differ by 180°. They are found from the local form
    // |L(jω)| ≈ |N(jωp)|/(|D′(jωp)|·|ω − ωp|), polished on L, and replace the
    // candidates found beside the pole; |ln|L|| there is resolved only to its
    // sensitivity to a rounding of ω, ε·ω/|ω − ωp|.
    for &wa in axis_w {
        let wp = wa * sc.w0;
        if wp <= 0.0 {
            continue;
        }
        let s = Complex64::new(0.0, wp);
        let (_, dd) = l.den().eval_with_derivative(s);
        let delta = l.num().eval(s).norm() / dd.norm();
        if !(delta.is_finite() && delta > 0.0 && delta <= 1e-6 * wp) {
            continue;
        }
        let mut beside = Vec::with_capacity(2);
        for side in [-1.0, 1.0] {
            let w = polish(wp + side * delta, true);
            let tol = 1e-7_f64.max(16.0 * f64::EPSILON * w / (w - wp).abs());
            if (w - wp) * side > 0.0
                && (w - wp).abs() <= 4.0 * delta
                && (l.freq_response(w).norm().ln()).abs() < tol
            {
                beside.push(w);
            }
        }
        if let (Some(&lo), Some(&hi)) = (beside.first(), beside.last()) {
            ws.retain(|&w| w < lo * (1.0 - 1e-9) || w > hi * (1.0 + 1e-9));
            ws.extend(beside);
            ws.sort_by(|a, b| a.total_cmp(b));
        }
    }
    Ok(ws
        .into_iter()
        .map(|w| {
            // Within 1e-5 of a pole on the axis D(jω) cancels to a few digits
            // (1e-11 relative leaves 5), so L is evaluated there as if in
            // twice the precision.
            let arg = if axis_w.iter().any(|&wa| (w - wa * sc.w0).abs() <= 1e-5 * w) {
                (l.num().eval_jw_accurate(w) / l.den().eval_jw_accurate(w)).arg()
            } else {
                l.freq_response(w).arg()
            };
            let pm = wrap_deg(180.0 + arg.to_degrees());
            GainCrossover { freq_rad_s: w, phase_margin_deg: pm, delay_margin_s: delay_margin_s(pm, w) }
        })
        .collect())
}

/// Every phase crossover of L, or the real-negative bands when L(jω) is real
/// at all frequencies. `axis_w` are the scaled frequencies (≥ 0) of jω-axis poles.
fn phase_crossovers(
    l: &TransferFunction,
    sc: &Scaled,
    axis_w: &[f64],
) -> Result<(Vec<PhaseCrossover>, Vec<BandGainMargins>), PlantError> {
    let (nr, ni) = sc.num.jw_parts();
    let (dr, di) = sc.den.jw_parts();
    let a = ni.mul(&dr);
    let b = nr.mul(&di);
    let p = a.sub(&b);
    let scale = a.max_abs().max(b.max_abs());
    let mut out = Vec::new();

    // ω = 0: a phase crossover when L(0) is finite and negative.
    let d0 = l.den().constant_term();
    if d0 != 0.0 {
        let l0 = l.num().constant_term() / d0;
        if l0 < 0.0 {
            out.push(phase_crossover_at(0.0, l0.abs()));
        }
    }

    if p.max_abs() <= 1e-11 * scale {
        let bands = real_negative_bands(l, sc, &nr, &ni, &dr, &di, axis_w)?;
        return Ok((out, bands));
    }

    // Deflate the jω-axis poles out of q(x): each pole at ±jωp contributes (x − ωp²)
    // (a pole at the origin contributes no factor to q: P = ω·q).
    let mut q = odd_over_w_in_x(&p);
    for &wp in axis_w {
        if wp > 0.0 {
            q = q.deflate(&Poly::from_coeffs(vec![1.0, -wp * wp])).0;
        }
    }
    let mut ws: Vec<f64> = positive_real_roots(&q, &[])?
        .into_iter()
        .map(|x| x.sqrt() * sc.w0)
        // L is real at a root of q: where it is clearly positive there is no
        // phase crossover to polish.
        .filter(|&w| {
            let lv = l.freq_response(w);
            !(lv.re > 0.0 && lv.im.abs() <= 1e-3 * lv.re)
        })
        .map(|w| {
            newton_1d(w, false, |w| {
                let s = Complex64::new(0.0, w);
                let (lv, r) = log_derivative(l, s);
                ((-lv).arg(), r.re)
            })
        })
        .filter(|&w| {
            let lv = l.freq_response(w);
            lv.re < 0.0 && lv.norm().is_finite() && (-lv).arg().abs() < 1e-7 && phase_changes_sign(l, w)
        })
        .collect();
    dedupe_sorted(&mut ws);
    for w in ws {
        if w > 0.0 {
            out.push(phase_crossover_at(w, l.freq_response(w).norm()));
        }
    }
    Ok((out, vec![]))
}

/// True when arg(−L(jω)) changes sign across ω (relative step 1e-6): a
/// genuine crossing of the negative real axis. Far above every pole and zero
/// the phase of a loop with relative degree 2 only *approaches* −180°, and the
/// crossing polynomial, whose leading coefficients are rounding residue there,
/// can have spurious roots (seen at 1e10 rad/s); those have no sign change.
/// Tangential touches (even multiplicity) are not crossings either.
fn phase_changes_sign(l: &TransferFunction, w: f64) -> bool {
    let d = 1e-6 * w;
    let a = (-l.freq_response(w - d)).arg();
    let b = (-l.freq_response(w + d)).arg();
    a * b < 0.0
}

fn phase_crossover_at(w: f64, mag: f64) -> PhaseCrossover {
    PhaseCrossover { freq_rad_s: w, gain_margin_db: -20.0 * mag.log10(), gain_margin: 1.0 / mag }
}

/// Bands where the everywhere-real L(jω) is negative, split at the roots of
/// Re L and at jω-axis poles, each with the range of −20·log10|L| it spans.
fn real_negative_bands(
    l: &TransferFunction,
    sc: &Scaled,
    nr: &Poly,
    ni: &Poly,
    dr: &Poly,
    di: &Poly,
    axis_w: &[f64],
) -> Result<Vec<BandGainMargins>, PlantError> {
    // Re(N conj D) = Nr·Dr + Ni·Di, even in ω.
    let re = even_in_x(&nr.mul(dr).add(&ni.mul(di)));
    let mut breaks: Vec<f64> = positive_real_roots(&re, &[])?.into_iter().map(|x| x.sqrt()).collect();
    breaks.extend(axis_w.iter().copied().filter(|&w| w > 0.0));
    dedupe_sorted(&mut breaks);
    let mut edges = vec![0.0];
    edges.extend(breaks);
    edges.push(f64::INFINITY);

    // Stationary points of |L|² in x (scaled), to find the GM extremes inside bands.
    let stat: Vec<f64> = stationary_points_x(&sc.num2, &sc.den2)?.into_iter().map(|x| x.sqrt()).collect();

    let w0 = sc.w0;
    let gm_db = |w_scaled: f64| -> f64 {
        // Limit values at the ends: a pole gives −inf, a zero of L gives +inf.
        if w_scaled.is_infinite() {
            let lead = if l.num().degree() == l.den().degree() {
                (l.num().lead() / l.den().lead()).abs()
            } else {
                0.0
            };
            return -20.0 * lead.log10();
        }
        -20.0 * l.freq_response(w_scaled * w0).norm().log10()
    };
    let mut bands = Vec::new();
    for win in edges.windows(2) {
        let (lo, hi) = (win[0], win[1]);
        let mid = if hi.is_infinite() {
            (lo.max(1.0)) * 2.0
        } else if lo == 0.0 {
            hi / 2.0
        } else {
            (lo * hi).sqrt()
        };
        if l.freq_response(mid * w0).re >= 0.0 {
            continue;
        }
        let is_pole = |w: f64| axis_w.iter().any(|&p| (p - w).abs() <= 1e-9 * w.max(1e-300));
        let end_value = |w: f64| -> f64 {
            if w.is_finite() && w > 0.0 && is_pole(w) {
                f64::NEG_INFINITY
            } else if w.is_finite() && w > 0.0 {
                f64::INFINITY // a root of Re L with L real: L = 0 there
            } else {
                gm_db(w)
            }
        };
        let mut lo_v = end_value(lo);
        if lo == 0.0 && axis_w.iter().any(|&p| p == 0.0) {
            lo_v = f64::NEG_INFINITY;
        }
        let hi_v = end_value(hi);
        let mut min_v = lo_v.min(hi_v);
        let mut max_v = lo_v.max(hi_v);
        let mut max_w: Option<f64> = None;
        for &ws in stat.iter().filter(|&&w| w > lo && w < hi) {
            let v = gm_db(ws);
            if v < min_v {
                min_v = v;
            }
            if v > max_v
                || (max_w.is_none() && !max_v.is_finite() && v.is_finite() && max_v == f64::NEG_INFINITY)
            {
                max_v = v;
                max_w = Some(ws * w0);
            }
        }
        if max_w.is_none() && max_v.is_finite() {
            max_w = None;
        }
        bands.push(BandGainMargins {
            from_rad_s: lo * w0,
            to_rad_s: hi * w0,
            min_gain_margin_db: min_v,
            max_gain_margin_db: max_v,
            max_gain_margin_freq_rad_s: max_w,
        });
    }
    Ok(bands)
}

/// Headline GM: the phase-crossover (or band) gain margin closest to 0 dB.
fn headline_gain_margin(
    pc: &[PhaseCrossover],
    bands: &[BandGainMargins],
    gc: &[GainCrossover],
) -> (Option<f64>, Option<f64>) {
    let mut best: Option<(f64, f64)> = None;
    let mut consider = |gm: f64, w: f64| {
        if best.map_or(true, |(b, _)| gm.abs() < b.abs()) {
            best = Some((gm, w));
        }
    };
    for p in pc {
        consider(p.gain_margin_db, p.freq_rad_s);
    }
    for b in bands {
        if b.min_gain_margin_db <= 0.0 && b.max_gain_margin_db >= 0.0 {
            // |L| = 1 inside the band: a gain margin of exactly 0 dB, at the
            // band's first gain crossover (where L = −1).
            let w = gc
                .iter()
                .map(|g| g.freq_rad_s)
                .find(|&w| w > b.from_rad_s && w < b.to_rad_s)
                .unwrap_or(b.from_rad_s);
            consider(0.0, w);
        } else if b.min_gain_margin_db > 0.0 {
            consider(b.min_gain_margin_db, b.from_rad_s);
        } else {
            consider(b.max_gain_margin_db, b.max_gain_margin_freq_rad_s.unwrap_or(b.from_rad_s));
        }
    }
    (best.map(|b| b.0), best.map(|b| b.1))
}

/// Stationary points x > 0 of a(x)/b(x): positive real roots of a'b − ab'.
fn stationary_points_x(a: &Poly, b: &Poly) -> Result<Vec<f64>, PlantError> {
    let d = a.derivative().mul(b).sub(&a.mul(&b.derivative()));
    positive_real_roots(&d, &[])
}

/// Peak gain `max |H(jω)|` over `ω ≥ from_rad_s` (rad/s) of a proper `h`,
/// with its frequency (rad/s; infinite when the supremum is the limit at
/// ω → ∞). Exact: the candidates are ω = `from_rad_s`, the limit and every
/// stationary point of |H(jω)|² above it (the positive real roots in x = ω²
/// of a′b − ab′, a = |N|², b = |D|², by certified real-root isolation), each
/// evaluated on the factors N(jω)/D(jω). Used for bounds on the controller
/// gain and on C·S over a noise band. Errors for an improper `h`; a pole of
/// `h` on the axis inside the band gives an infinite peak.
pub fn peak_gain_above(h: &TransferFunction, from_rad_s: f64) -> Result<(f64, f64), PlantError> {
    crate::model::error::check_non_negative("from_rad_s", from_rad_s)?;
    h.require_proper("h")?;
    let (num, den) = (h.num(), h.den());
    let at = |w: f64| (num.eval(Complex64::new(0.0, w)) / den.eval(Complex64::new(0.0, w))).norm();
    let f_inf = if num.degree() == den.degree() { (num.lead() / den.lead()).abs() } else { 0.0 };
    let mut best = (at(from_rad_s), from_rad_s);
    if !best.0.is_finite() {
        return Ok((f64::INFINITY, from_rad_s));
    }
    if f_inf > best.0 {
        best = (f_inf, f64::INFINITY);
    }
    if num.is_zero() {
        return Ok(best);
    }
    let (a, b) = (mag2_in_x(num), mag2_in_x(den));
    let x0 = from_rad_s * from_rad_s;
    for x in stationary_points_x(&a, &b)? {
        if x >= x0 {
            let w = x.sqrt();
            let v = at(w);
            if !v.is_finite() {
                return Ok((f64::INFINITY, w));
            }
            if v > best.0 {
                best = (v, w);
            }
        }
    }
    Ok(best)
}

/// Relative slack of the peak certificate: no frequency has |F|² above
/// (1 + PEAK_CERT_REL)·(reported peak)², so the reported ‖F‖∞ is within
/// 5e-10 relative of the true one (it is itself a polished local maximum,
/// exact to rounding at its frequency).
const PEAK_CERT_REL: f64 = 1e-9;

/// Rounds of the level-set iteration before the stationary-point method is
/// used instead (each round raises the level past a new, higher peak; two or
/// three suffice in practice).
const PEAK_MAX_ROUNDS: usize = 12;

/// f(x) = |num(jω)/den(jω)|² at x = ω², as the ratio a(x)/b(x) of the
/// polynomials in x (for the certificate) and, for values and derivatives,
/// from the factors themselves: the expanded a and b lose about twice as many
/// digits as num(jω) and den(jω) near a lightly damped root (the rounding of
/// |χ|² relative to Σ|cₖ|²ω²ᵏ instead of that of χ relative to Σ|cₖ|ωᵏ),
/// enough to make up a spurious peak next to a closed-loop pole at ζ ≈ 1e-7.
struct Ratio<'a> {
    a: &'a Poly,
    b: &'a Poly,
    num: &'a Poly,
    den: &'a Poly,
}

impl Ratio<'_> {
    fn at(&self, x: f64) -> f64 {
        let s = Complex64::new(0.0, x.sqrt());
        let v = (self.num.eval(s) / self.den.eval(s)).norm_sqr();
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }

    /// Local maximum of f reached by ascent from x0 > 0, in u = ln x (peaks
    /// decades apart converge alike): Newton on (ln f)′ where ln f is concave,
    /// a bounded gradient step elsewhere, each step halved until f does not
    /// decrease. Returns (x, f(x)) at a converged interior maximum, or None
    /// when the ascent runs towards 0 or ∞ (f monotone there: those limits
    /// are candidates of their own) or does not converge.
    ///
    /// With g(ω) = ln f = 2·Re ln F(jω) and r = N′/N − D′/D at s = jω:
    /// g′ = −2·Im r, g″ = −2·Re(N″/N − (N′/N)² − D″/D + (D′/D)²); in u = 2 ln ω,
    /// g_u = ω·g′/2 and g_uu = ω·g′/4 + ω²·g″/4.
    fn ascend(&self, x0: f64) -> Option<(f64, f64)> {
        let mut x = x0;
        let mut fx = self.at(x);
        for _ in 0..60 {
            let w = x.sqrt();
            let s = Complex64::new(0.0, w);
            let (n0, n1, n2) = self.num.eval_with_two_derivatives(s);
            let (d0, d1, d2) = self.den.eval_with_two_derivatives(s);
            if n0.norm_sqr() == 0.0 || d0.norm_sqr() == 0.0 {
                return None;
            }
            let (rn, rd) = (n1 / n0, d1 / d0);
            let g1 = -2.0 * (rn - rd).im;
            let g2 = -2.0 * (n2 / n0 - rn * rn - d2 / d0 + rd * rd).re;
            let gu = 0.5 * w * g1;
            let huu = 0.25 * w * g1 + 0.25 * w * w * g2;
            let newton = huu < 0.0;
            let mut step = if newton { -gu / huu } else { 0.5 * gu.signum() };
            if !step.is_finite() {
                return None;
            }
            if newton && step.abs() <= 1e-12 {
                return Some((x, fx));
            }
            if newton && step.abs() <= 1e-8 {
                // Newton converges quadratically: after this step the error
                // in u is of order step² (times the ratio of the third to the
                // second derivative, ≲ 1/ζ), at the rounding level. f is flat
                // to rounding there, so comparing values would only see noise
                // (and halve the step down to nothing): take the step and
                // keep the better point.
                let cand = x * step.exp();
                let fc = self.at(cand);
                return Some(if fc >= fx && cand.is_finite() { (cand, fc) } else { (x, fx) });
            }
            step = step.clamp(-1.0, 1.0);
            let mut moved = false;
            while step.abs() > 1e-15 {
                let cand = x * step.exp();
                let fc = self.at(cand);
                if fc >= fx && cand.is_finite() && cand > 0.0 {
                    x = cand;
                    fx = fc;
                    moved = true;
                    break;
                }
                step *= 0.5;
            }
            if !moved {
                // Rounding level: converged if Newton was in charge.
                return newton.then_some((x, fx));
            }
            if !(1e-30..=1e30).contains(&x) {
                return None;
            }
        }
        None
    }
}

/// Maximum over x = ω² ∈ [0, ∞] of f = a/b (b > 0 on x ≥ 0; `f_inf` the limit
/// x → ∞), returned as (f, ω) with ω = ∞ for the limit. The ascent starts
/// from `start` (x, where a peak is likely; x = 1 without one); `hints` are
/// where the certificate polynomial may dip ([`real_roots::Search`]).
///
/// Level-set method in the spirit of Bruinsma & Steinbuch (1990), on
/// polynomials in x instead of Hamiltonian eigenvalues: take the best of f at
/// 0, ∞ and the local maximum ascended from the start as the level γ; the
/// polynomial (1 + ε)·γ·b − a (degree ≤ deg b, not the 2·deg b − 1 of the
/// stationary-point equation) then has no positive real root exactly when no
/// frequency exceeds the level, which the certified real-root isolation of
/// [`real_roots`] decides. Otherwise f exceeds the level between two of its
/// roots; ascending from there raises γ, and the test is repeated. Falls back
/// to all the stationary points (roots of a′b − ab′) if that does not settle.
fn peak_in_x(ratio: &Ratio, f_inf: f64, start: Option<f64>, hints: &[f64]) -> Result<(f64, f64), PlantError> {
    let (a, b) = (ratio.a, ratio.b);
    let mut best = (ratio.at(0.0), 0.0); // (f, x), x = ∞ for the limit
    if f_inf > best.0 {
        best = (f_inf, f64::INFINITY);
    }
    if a.is_zero() {
        return Ok((best.0, best.1.sqrt()));
    }
    // A local maximum ascended from x0 (or x0 itself, if the ascent does
    // not settle on one) replaces the best when higher — than the value at
    // 0 or ∞ by more than the certificate's slack, since far out f flattens
    // onto its limit and rounding can put a "maximum" a few ulps above it.
    let consider = |best: &mut (f64, f64), x0: f64| {
        let (x, v) = ratio.ascend(x0).unwrap_or((x0, ratio.at(x0)));
        let end = best.1 == 0.0 || best.1.is_infinite();
        if v > best.0 * if end { 1.0 + PEAK_CERT_REL } else { 1.0 } {
            *best = (v, x);
        }
    };
    // Ascend from the start (the other seeds only matter when they lead to
    // a higher peak, which the certificate would find anyway).
    consider(&mut best, start.unwrap_or(1.0));
    for _ in 0..PEAK_MAX_ROUNDS {
        let level = (1.0 + PEAK_CERT_REL) * best.0;
        let q = b.scale(level).sub(a);
        let Some(roots) = level_crossings(&q, best.1, hints) else {
            break;
        };
        // Where f exceeds the level: between consecutive roots (and, against
        // rounding, at the roots themselves).
        let mut above: Option<(f64, f64)> = None;
        let mut check = |x: f64| {
            let v = ratio.at(x);
            if v > level && above.is_none_or(|(av, _)| v > av) {
                above = Some((v, x));
            }
        };
        for (i, &r) in roots.iter().enumerate() {
            check(r);
            if let Some(&next) = roots.get(i + 1) {
                check(0.5 * (r + next));
            }
        }
        match above {
            None => return Ok((best.0, best.1.sqrt())),
            Some((_, x)) => consider(&mut best, x),
        }
    }
    // Not settled: every stationary point.
    peak_by_stationary_points(ratio, f_inf)
}

/// max f over x ∈ [0, ∞] from f(0), the limit and every stationary point
/// (positive real roots of a′b − ab′, degree up to 2·deg b − 1), as (f, ω).
fn peak_by_stationary_points(ratio: &Ratio, f_inf: f64) -> Result<(f64, f64), PlantError> {
    let mut best = (ratio.at(0.0), 0.0);
    if f_inf > best.0 {
        best = (f_inf, f64::INFINITY);
    }
    for x in stationary_points_x(ratio.a, ratio.b)? {
        let v = ratio.at(x);
        if v > best.0 {
            best = (v, x);
        }
    }
    Ok((best.0, best.1.sqrt()))
}

/// Candidate positive roots of q = (1 + ε)·γ·b − a, the polynomial whose
/// sign says whether f = a/b exceeds the level (1 + ε)·γ, where γ = f(x*) at a
/// polished local maximum x* (0 or ∞ for a limit). None when the root
/// isolation gives up.
///
/// At an interior x*, q has a near-double root (its minimum, ε·γ·b(x*) above
/// zero), which bisection resolves only down to a width of about √ε: the
/// costly part of a plain search. That neighbourhood is excluded by Taylor's
/// theorem instead: with q(x* + h) = Σ tₖhᵏ,
/// q ≥ t₀ − |t₁|·r + h²·(t₂ − Σ_{k≥3} |tₖ|·r^(k−2)) for |h| ≤ r, positive when
/// t₂ ≥ Σ_{k≥3} |tₖ|·r^(k−2) and t₀ > |t₁|·r (t₁ is at rounding level at a
/// maximum) with t₀ above the rounding level of the evaluation. Only
/// [0, x* − r] and [x* + r, ∞) are then searched, each mapped onto (0, 1] by
/// scaling alone (x = (x* − r)·t, and x = (x* + r)/t on the reversed
/// polynomial), which keeps the coefficients' rounding exact in relative
/// terms. When no r ≥ x*/64 qualifies, the whole half-line is searched.
fn level_crossings(q: &Poly, x_star: f64, hints: &[f64]) -> Option<Vec<f64>> {
    let c = q.coeffs();
    let d = q.degree();
    let search = real_roots::Search { tangent_rel_tol: TANGENT_REL_TOL, hints };
    let whole_half_line = || {
        let mut out = Vec::new();
        real_roots::positive_real_roots_with(c, &search, &mut out).then_some(out)
    };
    if !(x_star > 0.0 && x_star.is_finite()) || d < 2 {
        return whole_half_line();
    }
    // Taylor coefficients at x* (ascending), by repeated synthetic division,
    // and the magnitude Σ|cᵢ|x*ⁱ the rounding of t₀ is relative to.
    let mut t: Vec<f64> = c.to_vec();
    for k in 0..d {
        for i in 1..=d - k {
            t[i] += x_star * t[i - 1];
        }
    }
    t.reverse();
    let mag = c.iter().fold(0.0, |acc, &v| acc * x_star + v.abs());
    let noise = 8.0 * f64::EPSILON * (d as f64 + 2.0) * mag;
    let mut r = 0.5 * x_star;
    for _ in 0..6 {
        let tail: f64 = r * t[3..].iter().rev().fold(0.0, |acc, &v| acc * r + v.abs());
        if t[2] >= tail && t[0] - t[1].abs() * r > noise {
            let lo = x_star - r;
            let hi = x_star + r;
            // p(lo·t) and t^d·p(hi/t): descending coefficients in t.
            let mut low: Vec<f64> = c.to_vec();
            let mut high: Vec<f64> = c.iter().rev().copied().collect();
            let (mut pl, mut ph) = (1.0, 1.0);
            for i in 0..=d {
                low[d - i] *= pl;
                high[i] *= ph;
                pl *= lo;
                ph *= hi;
            }
            if low.iter().chain(&high).all(|v| v.is_finite()) {
                let mut out: Vec<f64> =
                    real_roots::roots_in_unit_interval(&low, &search, Variable::Scaled(lo))?
                        .into_iter()
                        .map(|y| y * lo)
                        .collect();
                let mut up: Vec<f64> =
                    real_roots::roots_in_unit_interval(&high, &search, Variable::Reciprocal(hi))?
                        .into_iter()
                        .filter(|&y| y > 0.0)
                        .map(|y| hi / y)
                        .collect();
                up.reverse();
                out.extend(up);
                return Some(out);
            }
            break;
        }
        r *= 0.5;
    }
    whole_half_line()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    #[test]
    fn matlab_allmargin_doc_example() {
        // L = 25/(s³ + 10s² + 10s + 10). Hand derivation: phase crossover where
        // Im D(jω) = 10ω − ω³ = 0 → ω = √10; D(j√10) = 10 − 100 = −90 → GM = 90/25 = 3.6.
        let m = margins(&tf(&[25.0], &[1.0, 10.0, 10.0, 10.0])).unwrap();
        assert_eq!(m.phase_crossovers.len(), 1);
        let pc = m.phase_crossovers[0];
        assert!((pc.freq_rad_s - 10f64.sqrt()).abs() < 1e-12);
        assert!((pc.gain_margin - 3.6).abs() < 1e-12);
        // Gain crossover: |D(jω)|² = 625 → (10 − 10ω²)² + (10ω − ω³)² = 625; MATLAB prints
        // PM 29.1104° at 1.7844 rad/s, DM 0.2847 s.
        assert_eq!(m.gain_crossovers.len(), 1);
        let g = m.gain_crossovers[0];
        let w = g.freq_rad_s;
        let lhs = (10.0 - 10.0 * w * w).powi(2) + (10.0 * w - w * w * w).powi(2);
        assert!((lhs - 625.0).abs() < 1e-9);
        assert!((g.phase_margin_deg - 29.1104).abs() < 1e-4);
        assert!((g.delay_margin_s - 0.2847).abs() < 1e-4);
        assert_eq!(m.closed_loop_stability, Stability::Stable);
    }

    #[test]
    fn axis_poles_are_not_phase_crossovers() {
        // L = 1/(s(s²+4)): D(jω) = j(4ω − ω³)... L(jω) = 1/(j ω (4 − ω²)) is imaginary
        // everywhere except at its poles: no phase crossover at all.
        let m = margins(&tf(&[1.0], &[1.0, 0.0, 4.0, 0.0])).unwrap();
        assert!(m.phase_crossovers.is_empty(), "{:?}", m.phase_crossovers);
        // (s+1)/(s²+1)/(s+2)... L = (s+3)/((s²+1)(s+2)): the pole at ω = 1 is deflated.
        let l = tf(&[1.0, 3.0], &[1.0, 2.0, 1.0, 2.0]);
        let m = margins(&l).unwrap();
        for p in &m.phase_crossovers {
            assert!((p.freq_rad_s - 1.0).abs() > 1e-3, "{:?}", p);
            let v = l.freq_response(p.freq_rad_s);
            assert!(v.im.abs() < 1e-9 * v.norm() && v.re < 0.0);
        }
    }

    #[test]
    fn paper_plant_is_a_band() {
        let (ja, jm, g, ll, mm, k) = (0.03, 0.004, 9.81, 0.135, 0.6, 31.0);
        let mgl = mm * g * ll;
        let den = [ja * jm, 0.0, ja * k + mgl * jm + k * jm, 0.0, mgl * k];
        let l = tf(&[k], &den);
        let m = margins(&l).unwrap();
        assert!(m.marginal);
        assert_eq!(m.band_gain_margins.len(), 1, "{:?}", m.band_gain_margins);
        let [lo, hi] = m.real_negative_bands()[0];
        // Mode frequencies from the quadratic in s².
        let (a, b, c): (f64, f64, f64) = (den[0], den[2], den[4]);
        let disc = (b * b - 4.0 * a * c).sqrt();
        let w1 = ((b - disc) / (2.0 * a)).sqrt();
        let w2 = ((b + disc) / (2.0 * a)).sqrt();
        assert!((lo - w1).abs() < 1e-9 * w1 && (hi - w2).abs() < 1e-9 * w2);
        // Largest GM in the band: |G| minimal where D(jω) is most negative: ω² = b/(2a).
        let wstar = (b / (2.0 * a)).sqrt();
        let gmax = -20.0 * (k / (c - b * b / (4.0 * a))).abs().log10();
        let bg = m.band_gain_margins[0];
        assert!((bg.max_gain_margin_db - gmax).abs() < 1e-9, "{} vs {}", bg.max_gain_margin_db, gmax);
        assert!((bg.max_gain_margin_freq_rad_s.unwrap() - wstar).abs() < 1e-6 * wstar);
        assert!((gmax - 37.4).abs() < 0.05);
        // |G(jω)| = 1 ⇔ D(ω) = ±k: D = −k twice inside the band (L = −1, PM exactly 0,
        // the closed-loop poles ±j7.276 and ±j93.58) and D = +k once above ω2 (L = +1, PM 180°).
        assert_eq!(m.gain_crossovers.len(), 3);
        let dw = |w: f64| a * w.powi(4) - b * w * w + c;
        for (gc, (target, pm)) in m.gain_crossovers.iter().zip([(-k, 0.0), (-k, 0.0), (k, 180.0)]) {
            assert!((dw(gc.freq_rad_s) - target).abs() < 1e-9 * k, "{gc:?}");
            assert_eq!(gc.phase_margin_deg, pm);
        }
        assert!((m.gain_crossovers[0].freq_rad_s - 7.276).abs() < 1e-3);
        assert!(m.gain_crossovers[1].freq_rad_s < w2 && m.gain_crossovers[2].freq_rad_s > w2);
        assert_eq!(m.gain_margin_db, Some(0.0));
        assert_eq!(m.gain_margin_freq_rad_s, Some(m.gain_crossovers[0].freq_rad_s));
        assert_eq!(m.closed_loop_stability, Stability::Marginal);
    }

    #[test]
    fn first_order_peaks_by_hand() {
        // L = 1/(s+1): S = (s+1)/(s+2), |S| rises to 1 as ω→∞ (Ms = 1 at ∞);
        // T = 1/(s+2): Mt = 1/2 at ω = 0. S − 1/2 = s/(2(s+2)) → peak 1/2 → α = 2.
        let m = margins(&tf(&[1.0], &[1.0, 1.0])).unwrap();
        assert!((m.ms.unwrap() - 1.0).abs() < 1e-12);
        assert!((m.mt.unwrap() - 0.5).abs() < 1e-12);
        assert!((m.disk_margin.unwrap().alpha - 2.0).abs() < 1e-12);
        assert!(m.gain_crossovers.is_empty() && m.phase_crossovers.is_empty());
    }

    #[test]
    fn negative_dc_is_a_phase_crossover_at_zero() {
        // L = −0.5/(s+1): L(0) = −0.5 → GM = 2 (6.02 dB) at ω = 0.
        let m = margins(&tf(&[-0.5], &[1.0, 1.0])).unwrap();
        assert_eq!(m.phase_crossovers.len(), 1);
        assert_eq!(m.phase_crossovers[0].freq_rad_s, 0.0);
        assert!((m.phase_crossovers[0].gain_margin - 2.0).abs() < 1e-15);
    }

    /// The level-set peak search against the plain stationary-point search
    /// and a dense frequency grid, on random stable loops with lightly damped
    /// modes: an attained value, never below either.
    #[test]
    fn peaks_match_stationary_points_and_grid() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        let mut missed_by_stationary = 0;
        let mut worst_low: f64 = 0.0;
        for _ in 0..400 {
            let modes = 1 + (rnd() * 5.0) as usize;
            let mut den = Poly::from_coeffs(vec![1.0, 0.0]);
            if rnd() < 0.5 {
                den = Poly::from_coeffs(vec![1.0, 10f64.powf(rnd() * 2.0 - 1.0)]);
            }
            for _ in 0..modes {
                let w = 10f64.powf(rnd() * 3.0 - 1.0);
                let z = 10f64.powf(-3.0 * rnd());
                den = den.mul(&Poly::from_coeffs(vec![1.0, 2.0 * z * w, w * w]));
            }
            let zero = 10f64.powf(rnd() * 2.0 - 1.0);
            let num = Poly::from_coeffs(vec![1.0, zero]).scale(10f64.powf(rnd() * 4.0 - 2.0));
            let l = TransferFunction::from_polys(num, den).unwrap();
            let Ok(cl) = stability::closed_loop(&l) else { continue };
            if cl.stability != Stability::Stable {
                continue;
            }
            let sc = Scaled::new(&l, root_scale(l.num(), l.den()));
            let dn = sc.den.add(&sc.num);
            for (num, den) in [
                (sc.den.clone(), dn.clone()),
                (sc.num.clone(), dn.clone()),
                (sc.den.sub(&sc.num), dn.scale(2.0)),
            ] {
                let a = even_in_x(&num.mag2_jw());
                let b = even_in_x(&den.mag2_jw());
                let lim = if num.degree() == den.degree() { (num.lead() / den.lead()).abs() } else { 0.0 };
                let ratio = Ratio { a: &a, b: &b, num: &num, den: &den };
                // |F(jω)|² by complex evaluation of the factors (an independent path
                // from the expanded polynomials in x, better conditioned).
                let f_direct = |w: f64| {
                    let s = Complex64::new(0.0, w);
                    (num.eval(s) / den.eval(s)).norm_sqr()
                };
                let grid = (0..4000)
                    .map(|i| f_direct(10f64.powf(-4.0 + 8.0 * i as f64 / 3999.0)))
                    .fold(0.0, f64::max);
                let (v_new, w_new) = peak_in_x(&ratio, lim * lim, None, &[]).unwrap();
                // Hints for the root isolation change its cost, not the peak: any
                // points, on or off the modes.
                let hints: Vec<f64> = (0..12).map(|i| 10f64.powf(-3.0 + 0.55 * i as f64)).collect();
                let (v_hinted, _) = peak_in_x(&ratio, lim * lim, None, &hints).unwrap();
                assert!((v_hinted - v_new).abs() <= 1e-9 * v_new, "{v_hinted} vs {v_new}");
                let (v_old, _) = peak_by_stationary_points(&ratio, lim * lim).unwrap();
                // A value f attains (checked below), and never below what the
                // stationary-point search or the grid finds. Where it is higher, the
                // stationary-point search was low (a flat peak: a′b − ab′ has a
                // near-double root there, located only to √ε).
                assert!(
                    v_new >= v_old * (1.0 - 1e-8),
                    "{l:?}: level set {v_new} at {w_new} below stationary {v_old}"
                );
                missed_by_stationary += usize::from(v_new > v_old * (1.0 + 1e-8));
                worst_low = worst_low.max((v_new / v_old).sqrt() - 1.0);
                // Both paths agree to the conditioning of the expanded |F|² (≈ 1e-8 at worst here).
                if w_new.is_finite() {
                    let d = f_direct(w_new);
                    assert!((d - v_new).abs() <= 1e-7 * v_new, "{l:?}: {d} vs {v_new} at {w_new}");
                }
                assert!(grid <= v_new * (1.0 + 1e-7), "{l:?}: grid {grid} above {v_new}");
                checked += 1;
            }
        }
        assert!(checked > 300, "only {checked} peaks checked");
        eprintln!("{checked} peaks; the stationary-point search was low on {missed_by_stationary} (worst: ‖F‖∞ {worst_low:.2e} relative)");
    }

    #[test]
    fn peak_gain_above_by_hand() {
        // H = 1/(s² + 0.2 s + 1): |H|² = 1/((1 − x)² + 0.04 x), x = ω²; the
        // stationary point is x = 1 − 0.02 = 0.98, |H| = 1/√(0.04·0.99) (hand).
        let h = tf(&[1.0], &[1.0, 0.2, 1.0]);
        let (v, w) = peak_gain_above(&h, 0.0).unwrap();
        assert!((w - 0.98f64.sqrt()).abs() < 1e-12, "{w}");
        assert!((v - 1.0 / (0.04f64 * 0.99).sqrt()).abs() < 1e-12 * v, "{v}");
        // Above the resonance the gain falls: the peak is at the band's start.
        let (v2, w2) = peak_gain_above(&h, 2.0).unwrap();
        assert_eq!(w2, 2.0);
        assert!((v2 - 1.0 / (9.0f64 + 0.16).sqrt()).abs() < 1e-14, "{v2}");
        // A biproper high-pass: the supremum is the limit at ∞.
        let hp = tf(&[2.0, 0.0], &[1.0, 1.0]);
        let (v3, w3) = peak_gain_above(&hp, 1.0).unwrap();
        assert!(w3.is_infinite() && (v3 - 2.0).abs() < 1e-15);
    }

    #[test]
    fn mag2_in_x_by_hand_and_against_parts() {
        // p = s² + 3s + 2: p(jω) = (2 − ω²) + 3jω → |p|² = ω⁴ + 5ω² + 4.
        let p = Poly::from_coeffs(vec![1.0, 3.0, 2.0]);
        assert_eq!(mag2_in_x(&p).coeffs(), &[1.0, 5.0, 4.0]);
        let q = Poly::from_coeffs(vec![0.3, -1.7, 2.9, 0.4, -5.0, 1.1, 0.25]);
        let (a, b) = (mag2_in_x(&q), even_in_x(&q.mag2_jw()));
        for (x, y) in a.coeffs().iter().zip(b.coeffs()) {
            assert!((x - y).abs() <= 1e-13 * y.abs().max(1.0), "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn ms_only_is_margins_without_mt_and_disk() {
        let l = tf(&[500.0], &[1.0, 1.4, 100.4, 100.0, 0.0]);
        let ms_only = MarginOptions { peaks: MarginPeaks::Ms, ..Default::default() };
        let (a, b) = (margins(&l).unwrap(), margins_opts(&l, &ms_only).unwrap());
        assert_eq!(a.gain_crossovers, b.gain_crossovers);
        assert_eq!(a.phase_crossovers, b.phase_crossovers);
        assert_eq!((a.ms, a.ms_freq_rad_s), (b.ms, b.ms_freq_rad_s));
        assert_eq!(a.closed_loop_stability, b.closed_loop_stability);
        assert!(a.mt.is_some() && b.mt.is_none() && b.disk_margin.is_none());
    }

    /// A |T| peak ≈ 1e-6 rad/s wide: the paper's arm (k = 31) under a PID
    /// with a second-order filter from the convex design (kp ≈ 0), whose
    /// closed loop keeps a pole at ζ ≈ 3.4e-7 next to the undamped pendulum
    /// mode. The stationary-point search reported Mt = 1.0058 at 93.7 rad/s
    /// (a 200 000-point log grid finds 1.0 too); an independent fine scan of
    /// |T(jω)| by complex evaluation around the reported frequency confirms
    /// the peak of 1.1823.
    /// Both gain crossovers beside an undamped pole, 7e-10 relative from it
    /// (the root isolation alone resolves neither: |N|² − |D|² has a
    /// near-double root there). L = K/((s² + 1)(s + 1)), K = 1e-9: by hand,
    /// x = ω² solves (1 − x)²(x + 1) = K², x ≈ 1 ± K/√2; the phase of L is
    /// −atan ω below the pole and 180° more above it, PM 135° and −45°.
    #[test]
    fn crossovers_beside_a_pole_on_the_axis() {
        let k = 1e-9;
        let l = tf(&[k], &[1.0, 1.0, 1.0, 1.0]);
        let m = margins(&l).unwrap();
        let root = |x0: f64| {
            let mut x: f64 = x0;
            for _ in 0..50 {
                let f = (1.0 - x).powi(2) * (x + 1.0) - k * k;
                let df = -2.0 * (1.0 - x) * (x + 1.0) + (1.0 - x).powi(2);
                x -= f / df;
            }
            x.sqrt()
        };
        let want = [root(1.0 - k / 2f64.sqrt()), root(1.0 + k / 2f64.sqrt())];
        assert!(want[0] < 1.0 && want[1] > 1.0 && want[1] - want[0] < 2e-9);
        let got: Vec<f64> = m.gain_crossovers.iter().map(|g| g.freq_rad_s).collect();
        assert_eq!(got.len(), 2, "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-13, "{got:?} vs {want:?}");
        }
        let pm: Vec<f64> = m.gain_crossovers.iter().map(|g| g.phase_margin_deg).collect();
        assert!((pm[0] - 135.0).abs() < 1e-4 && (pm[1] + 45.0).abs() < 1e-4, "{pm:?}");
        assert!((m.phase_margin_deg.unwrap() + 45.0).abs() < 1e-4);
    }

    #[test]
    fn narrow_t_peak_next_to_an_undamped_mode() {
        let (ja, jm, g, ll, mm, k) = (0.03, 0.004, 9.81, 0.135, 0.6, 31.0);
        let plant = tf(&[k], &[ja * jm, 0.0, ja * k + mm * g * ll * jm + k * jm, 0.0, mm * g * ll * k]);
        let (ki, kd, wf, zf) = (1.580219, 0.067639, 10.0, 0.5);
        let w2 = wf * wf;
        let c = tf(&[kd * w2, 0.0, ki * w2], &[1.0, 2.0 * zf * wf, w2, 0.0]);
        let l = c.series(&plant);
        let m = margins(&l).unwrap();
        assert_eq!(m.closed_loop_stability, Stability::Stable);
        let (mt, w) = (m.mt.unwrap(), m.mt_freq_rad_s.unwrap());
        let t_at = |w: f64| {
            let v = l.freq_response(w);
            (v / (1.0 + v)).norm()
        };
        let scan = (-2000..=2000).map(|i| t_at(w * (1.0 + i as f64 * 1e-9))).fold(0.0, f64::max);
        assert!(scan > 1.18 && (mt - scan).abs() <= 1e-8 * scan, "Mt {mt} at {w} vs scan {scan}");
        assert!((w - 4.833485).abs() < 1e-5, "{w}");
    }
}
