//! Fixed-point cascades in the CMSIS-DSP layout: a [`Sos`] quantized to q15,
//! q31 or any signed word of 8–32 bits, a bit-exact emulator of the CMSIS
//! direct-form-I kernels, the transfer function the rounded integers
//! implement, and the coefficient sensitivity that decides the word length.
//!
//! # CMSIS-DSP conventions (generic C path of `arm_biquad_cascade_df1_*`)
//! Every stage computes `y = b0·x + b1·x1 + b2·x2 + A1·y1 + A2·y2` with
//! `A1 = −a1`, `A2 = −a2` (negated against [`Section`]); the state of a stage
//! is `{x1, x2, y1, y2}`, stages run in the order of [`Sos::sections`].
//! - q15 (`_q15`): 6 coefficients per stage `{b0, 0, b1, b2, A1, A2}`; the
//!   five 16×16 products are summed in 64 bits, shifted right arithmetically
//!   by `15 − postShift` (rounds toward −∞), truncated to 32 bits and
//!   saturated to 16 bits; the saturated value is the output and goes to `y1`.
//! - q31 (`_q31`): 5 per stage `{b0, b1, b2, A1, A2}`; 64-bit sum (wraps),
//!   shifted by `31 − postShift`, cast to 32 bits with no saturation (wraps);
//!   the wrapped value is the output and goes to `y1`.
//! - f32 (`_f32`): 5 per stage, no scaling, `acc = b0·x + b1·x1 + b2·x2 +
//!   A1·y1 + A2·y2` evaluated left to right in single precision.
//!
//! A general word of `B` bits is q(B−1): a value `v` is the integer
//! `v·2^(B−1)` in `[−2^(B−1), 2^(B−1) − 1]`, the accumulator is the 64-bit
//! wrapping sum, the shift `B − 1 − postShift`; words up to 16 bits store
//! like q15 (truncate to 32 bits, saturate), wider ones like q31 (wrap to B
//! bits) — [`Word::with_bits`]. q15 = 16 bits, q31 = 32 bits exactly.
//!
//! # Scaling rule (CMSIS prescribes none; this is ours)
//! The input `u` (physical units) maps onto the word as `u/U`, `U` the stated
//! input full scale ([`Scaling::input_full_scale`]). The signal after section
//! k must carry the peak `P_k·U`, `P_k = max |H₁⋯H_k(e^{jωTs})|` over the
//! frequency grid of [`grid_rad_s`] (DC, Nyquist, 2000 log-spaced points over
//! six decades below Nyquist, and the angle of every complex pole pair). Its
//! full scale is `S_k = U·2^(e_k)`, `e_k` the smallest integer with
//! `2^(e_k) ≥ m·P_k`, `m ≥ 1` the margin; section k's numerator is multiplied
//! by `2^(e_(k−1) − e_k)` (`e_0 = 0`). Powers of two were chosen because the
//! scaling is then exact in f64 (the scaled cascade is the same rational
//! function, only the rounding to integers changes it) and independent of
//! last-digit differences in the peak. From the first section with a pole on
//! or outside the unit circle on (an integrator), no peak exists: those
//! boundaries take the caller's bound ([`Scaling::unbounded_peak`], e.g. the
//! actuator limit that anti-windup enforces) in place of `P_k·U`. `P_k` is a
//! sinusoidal peak (H∞), not the worst case of every bounded input (ℓ1 of
//! the impulse response): transients can exceed it, which the margin covers.
//! postShift is the smallest `s ≥ 0` for which every scaled coefficient `c`
//! rounds (to nearest, ties away from zero) to `round(c·2^(B−1−s))` inside
//! the word; the same shift serves the whole cascade, as in CMSIS.
//!
//! # What is exact
//! The emulator ([`FixedCascade::run`]) reproduces CMSIS bit for bit (q15,
//! q31, any word; [`run_f32`] follows the f32 operation order, which a
//! `-ffast-math` build may reorder). [`FixedCascade::as_sections`] is exactly
//! the rational function the integers implement, scale included; it differs
//! from the input [`Sos`] only by the rounding of the coefficients.

use crate::sos::{Section, Sos};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

/// Log-spaced points of the frequency grid ([`grid_rad_s`]).
pub const GRID_POINTS: usize = 2000;
/// Decades below Nyquist the log-spaced grid starts at.
pub const GRID_DECADES: f64 = 6.0;

/// Why a cascade cannot be quantized or run: the field and what is wrong with its value.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedError {
    /// The offending field, e.g. `sections[1].b[2]` or `input[17]`.
    pub field: String,
    /// What is wrong, with the value.
    pub message: String,
}

impl std::fmt::Display for FixedError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for FixedError {}

fn fail<T>(field: impl Into<String>, message: impl Into<String>) -> Result<T, FixedError> {
    Err(FixedError { field: field.into(), message: message.into() })
}

/// What a stage output outside the word becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Overflow {
    /// Truncated to 32 bits, then clamped to the word (CMSIS q15).
    Saturate,
    /// The low `bits` bits, sign-extended (CMSIS q31).
    Wrap,
}

/// A signed fixed-point word q(bits−1): one sign bit, `bits − 1` fraction bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Word {
    /// Word length, 8..=32 bits.
    pub bits: u32,
    /// Overflow behaviour of a stage output.
    pub overflow: Overflow,
}

impl Word {
    /// CMSIS q15: 16 bits, saturating.
    pub const Q15: Word = Word { bits: 16, overflow: Overflow::Saturate };
    /// CMSIS q31: 32 bits, wrapping.
    pub const Q31: Word = Word { bits: 32, overflow: Overflow::Wrap };

    /// The generic word of `bits` (8..=32): saturating like q15 up to 16
    /// bits, wrapping like q31 above.
    pub fn with_bits(bits: u32) -> Result<Word, FixedError> {
        let w = Word { bits, overflow: if bits <= 16 { Overflow::Saturate } else { Overflow::Wrap } };
        w.check().map(|_| w)
    }
    /// Fraction bits, `bits − 1` (of `bits` clamped to 1..=63: an invalid
    /// word, which every function here refuses, does not panic).
    pub fn frac_bits(self) -> u32 {
        self.bits.clamp(1, 63) - 1
    }
    /// Smallest integer of the word, `−2^(bits−1)` (the value −1).
    pub fn min_int(self) -> i64 {
        -(1i64 << self.frac_bits())
    }
    /// Largest integer of the word, `2^(bits−1) − 1` (the value 1 − LSB).
    pub fn max_int(self) -> i64 {
        (1i64 << self.frac_bits()) - 1
    }
    fn check(self) -> Result<(), FixedError> {
        let b = self.bits;
        if (8..=32).contains(&b) {
            Ok(())
        } else {
            fail("word.bits", format!("{b}: a word has 8 to 32 bits"))
        }
    }
    fn contains(self, v: i64) -> bool {
        (self.min_int()..=self.max_int()).contains(&v)
    }
    /// The stage output stored from the shifted accumulator.
    fn store(self, v: i64) -> i64 {
        match self.overflow {
            Overflow::Saturate => (v as i32 as i64).clamp(self.min_int(), self.max_int()),
            Overflow::Wrap => {
                let s = 64 - self.bits;
                (v << s) >> s
            }
        }
    }
}

/// How the signals of a cascade are scaled onto the word (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scaling {
    /// Input full scale `U`, input units: `|u| ≤ U` spans the word.
    pub input_full_scale: f64,
    /// Headroom `m ≥ 1` on every boundary's peak (2 = 6 dB).
    pub margin: f64,
    /// The peak the caller guarantees for the signal after a pole on or
    /// outside the unit circle (units of that signal, the cascade output's
    /// for the last section); None refuses such a cascade.
    pub unbounded_peak: Option<f64>,
}

impl Scaling {
    fn check(&self) -> Result<(), FixedError> {
        let (m, y) = (self.margin, self.unbounded_peak.unwrap_or(1.0));
        for (field, v) in [("input_full_scale", self.input_full_scale), ("unbounded_peak", y)] {
            if !(v.is_finite() && v > 0.0) {
                return fail(format!("scaling.{field}"), format!("{v}: must be finite and positive"));
            }
        }
        if !(m.is_finite() && m >= 1.0) {
            return fail("scaling.margin", format!("{m}: must be finite and at least 1"));
        }
        Ok(())
    }
}

/// The angle (rad per sample, in (0, π)) of a section's complex pole pair.
fn pole_angle(s: &Section) -> Option<f64> {
    let disc = s.a[1] * s.a[1] - 4.0 * s.a[2];
    (disc < 0.0).then(|| ((-disc).sqrt() / 2.0).atan2(-s.a[1] / 2.0))
}

/// The largest pole magnitude of a section.
fn pole_radius(s: &Section) -> f64 {
    let disc = s.a[1] * s.a[1] - 4.0 * s.a[2];
    if disc >= 0.0 {
        (s.a[1].abs() + disc.sqrt()) / 2.0
    } else {
        s.a[2].sqrt()
    }
}

/// The frequency grid of the scaling and of the sensitivity, rad/s,
/// ascending: 0 (DC), `GRID_POINTS` points `(π/Ts)·10^(−6(1 − i/(N−1)))`,
/// i = 0..N−1 (the last is Nyquist), and the angle/Ts of every section's
/// complex pole pair.
pub fn grid_rad_s(sos: &Sos) -> Vec<f64> {
    let nyq = PI / sos.ts_s;
    let last = (GRID_POINTS - 1) as f64;
    let mut g = vec![0.0];
    g.extend((0..GRID_POINTS).map(|i| nyq * 10f64.powf(-GRID_DECADES * (1.0 - i as f64 / last))));
    g.extend(sos.sections.iter().filter_map(pole_angle).map(|t| t / sos.ts_s));
    g.sort_by(f64::total_cmp);
    g
}

/// `z⁻¹ − 1` at `z = e^{jθ}`, accurate near z = 1.
fn w_at(theta: f64) -> Complex64 {
    let h = (theta / 2.0).sin();
    Complex64::new(-2.0 * h * h, -theta.sin())
}

/// `c0 + c1 z⁻¹ + c2 z⁻²` in powers of `w = z⁻¹ − 1`.
fn poly_w(c: [f64; 3], w: Complex64) -> Complex64 {
    (c[0] + c[1] + c[2]) + w * ((c[1] + 2.0 * c[2]) + w * c[2])
}

/// Smallest integer e with `2^e ≥ x` (x finite, positive).
fn ceil_log2(x: f64) -> i32 {
    let mut e = x.log2().ceil() as i32;
    while pow2(e - 1) >= x {
        e -= 1;
    }
    while pow2(e) < x {
        e += 1;
    }
    e
}

fn pow2(e: i32) -> f64 {
    2f64.powi(e)
}

/// A [`Sos`] quantized to a fixed-point word with the scaling of the module
/// docs. The physical cascade is `y = output_scale·q_n`, `u = input_scale·q_0`
/// with `q` the word values (integer·2^−(bits−1)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixedCascade {
    /// The word.
    pub word: Word,
    /// CMSIS postShift: every coefficient is stored divided by `2^post_shift`.
    pub post_shift: i8,
    /// Integer coefficients per stage `[b0, b1, b2, A1, A2]` (CMSIS signs,
    /// `A = −a`), in q(bits−1) after the division by `2^post_shift`.
    pub coeffs: Vec<[i64; 5]>,
    /// The same before rounding, in LSB (`c·2^(bits−1−post_shift)`): a
    /// coefficient is stored exactly when it equals its integer.
    pub unrounded: Vec<[f64; 5]>,
    /// Input units per word unit: the input full scale `U`.
    pub input_scale: f64,
    /// Output units per word unit: the full scale of the last section's output.
    pub output_scale: f64,
    /// Full scale `S_k = U·2^(e_k)` of each section's output, in that signal's units.
    pub section_scales: Vec<f64>,
    /// The peak each section's output was scaled for, in that signal's units
    /// (`P_k·U`, or [`Scaling::unbounded_peak`] after a pole on or outside the unit circle).
    pub section_peaks: Vec<f64>,
    /// Sample time, s.
    pub ts_s: f64,
    /// The frequency grid the peaks were taken on, rad/s ([`grid_rad_s`]).
    pub grid_rad_s: Vec<f64>,
}

/// The worst one-LSB change of one coefficient ([`FixedCascade::sensitivities`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensitivity {
    /// Section index, execution order.
    pub section: usize,
    /// CMSIS name: "b0", "b1", "b2", "A1" or "A2".
    pub coefficient: &'static str,
    /// Its integer value.
    pub value: i64,
    /// Largest `|ΔH/H|` over the grid when it moves by ±1 LSB.
    pub max_rel_change: f64,
    /// Where that occurs, rad/s.
    pub freq_rad_s: f64,
}

const NAMES: [&str; 5] = ["b0", "b1", "b2", "A1", "A2"];

/// Check that a cascade can be quantized: a positive sample time, at least
/// one section, finite coefficients, `a[0] = 1`.
fn check_sos(sos: &Sos) -> Result<(), FixedError> {
    if !(sos.ts_s.is_finite() && sos.ts_s > 0.0) {
        return fail("ts_s", format!("{}: must be finite and positive", sos.ts_s));
    }
    if sos.sections.is_empty() {
        return fail("sections", "empty: a cascade needs at least one section");
    }
    for (k, s) in sos.sections.iter().enumerate() {
        for (name, v) in [("b", &s.b), ("a", &s.a)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return fail(format!("sections[{k}].{name}[{i}]"), format!("{}: not finite", v[i]));
            }
        }
        if s.a[0] != 1.0 {
            return fail(format!("sections[{k}].a[0]"), format!("{}: must be 1", s.a[0]));
        }
        if s.b.iter().all(|&x| x == 0.0) {
            return fail(format!("sections[{k}].b"), "all zero: the cascade has no output");
        }
    }
    Ok(())
}

/// The peak (signal units) and full-scale exponent `e_k` of every section
/// output (module docs).
fn boundaries(sos: &Sos, scaling: &Scaling) -> Result<Vec<(f64, i32)>, FixedError> {
    let u = scaling.input_full_scale;
    let ws: Vec<Complex64> = grid_rad_s(sos).iter().map(|&w| w_at(w * sos.ts_s)).collect();
    let mut cum = vec![Complex64::new(1.0, 0.0); ws.len()];
    let mut unbounded = false;
    let mut out = Vec::new();
    for (k, s) in sos.sections.iter().enumerate() {
        let r = pole_radius(s);
        unbounded |= r >= 1.0;
        let peak = match (unbounded, scaling.unbounded_peak) {
            (true, Some(y)) => y,
            (true, None) => {
                let why = format!("none: section {k} has a pole of magnitude {r}, so no peak; state one");
                return fail("scaling.unbounded_peak", why);
            }
            (false, _) => {
                let mut p = 0f64;
                for (c, &w) in cum.iter_mut().zip(&ws) {
                    *c *= poly_w(s.b, w) / poly_w(s.a, w);
                    p = p.max(c.norm());
                }
                p * u
            }
        };
        let rel = scaling.margin * peak / u;
        let e = if rel.is_finite() && rel > 0.0 { ceil_log2(rel) } else { i32::MAX };
        if !(-1000..=1000).contains(&e) || !(u * pow2(e)).is_normal() {
            return fail(format!("sections[{k}]"), format!("peak {peak}: no full scale in range"));
        }
        out.push((peak, e));
    }
    Ok(out)
}

impl FixedCascade {
    /// Quantize `sos` to `word` with the scaling of the module docs.
    pub fn new(sos: &Sos, word: Word, scaling: &Scaling) -> Result<FixedCascade, FixedError> {
        word.check()?;
        scaling.check()?;
        check_sos(sos)?;
        let u = scaling.input_full_scale;
        let bounds = boundaries(sos, scaling)?;
        let mut prev_e = 0;
        let mut scaled = Vec::new();
        for (s, &(_, e)) in sos.sections.iter().zip(&bounds) {
            let g = pow2(prev_e - e);
            scaled.push([s.b[0] * g, s.b[1] * g, s.b[2] * g, -s.a[1], -s.a[2]]);
            prev_e = e;
        }
        let f = word.frac_bits() as i32;
        let lsb = |sh: i32| -> Vec<[f64; 5]> { scaled.iter().map(|c| c.map(|x| x * pow2(f - sh))).collect() };
        let fits = |x: &f64| (word.min_int() as f64..=word.max_int() as f64).contains(&x.round());
        let Some(sh) = (0..=f).find(|&sh| lsb(sh).iter().flatten().all(fits)) else {
            let big = scaled.iter().flatten().fold(0f64, |m, x| m.max(x.abs()));
            return fail(
                "coefficients",
                format!("largest scaled magnitude {big}: needs a postShift above {f}"),
            );
        };
        let unrounded = lsb(sh);
        let section_scales: Vec<f64> = bounds.iter().map(|&(_, e)| u * pow2(e)).collect();
        Ok(FixedCascade {
            word,
            post_shift: sh as i8,
            coeffs: unrounded.iter().map(|c| c.map(|x| x.round() as i64)).collect(),
            unrounded,
            input_scale: u,
            output_scale: *section_scales.last().unwrap_or(&u),
            section_scales,
            section_peaks: bounds.iter().map(|&(p, _)| p).collect(),
            ts_s: sos.ts_s,
            grid_rad_s: grid_rad_s(sos),
        })
    }

    /// The right shift of the accumulator, `bits − 1 − post_shift`, after
    /// checking the word, the shift and the integers (public fields).
    fn shift(&self) -> Result<u32, FixedError> {
        self.word.check()?;
        let f = self.word.frac_bits() as i32;
        let s = self.post_shift as i32;
        if !(0..=f).contains(&s) {
            return fail("post_shift", format!("{s}: must be in 0..={f}"));
        }
        for (k, c) in self.coeffs.iter().enumerate() {
            if let Some(i) = c.iter().position(|&v| !self.word.contains(v)) {
                return fail(
                    format!("coeffs[{k}][{i}]"),
                    format!("{}: outside the {}-bit word", c[i], self.word.bits),
                );
            }
        }
        Ok((f - s) as u32)
    }

    /// CMSIS q15 coefficients, 6 per stage `{b0, 0, b1, b2, A1, A2}` (the word must be [`Word::Q15`]).
    pub fn cmsis_q15(&self) -> Result<Vec<i16>, FixedError> {
        self.shift()?;
        if self.word != Word::Q15 {
            return fail("word", format!("{:?}: the q15 array needs Word::Q15", self.word));
        }
        Ok(self.coeffs.iter().flat_map(|c| [c[0], 0, c[1], c[2], c[3], c[4]]).map(|v| v as i16).collect())
    }

    /// CMSIS q31 coefficients, 5 per stage `{b0, b1, b2, A1, A2}` (the word must be [`Word::Q31`]).
    pub fn cmsis_q31(&self) -> Result<Vec<i32>, FixedError> {
        self.shift()?;
        if self.word != Word::Q31 {
            return fail("word", format!("{:?}: the q31 array needs Word::Q31", self.word));
        }
        Ok(self.coeffs.iter().flatten().map(|&v| v as i32).collect())
    }

    /// A zero state to run the cascade sample by sample.
    pub fn state(&self) -> Result<FixedState<'_>, FixedError> {
        let n = self.coeffs.len();
        Ok(FixedState {
            c: self,
            shift: self.shift()?,
            regs: vec![[0; 4]; n],
            peaks: vec![0; n],
            overflows: 0,
        })
    }

    /// Run integer inputs (inside the word) from zero state; integer outputs.
    pub fn run(&self, x: &[i64]) -> Result<Vec<i64>, FixedError> {
        let mut st = self.state()?;
        x.iter()
            .enumerate()
            .map(|(i, &v)| st.step(v).map_err(|e| FixedError { field: format!("input[{i}]"), ..e }))
            .collect()
    }

    /// The word integer of a physical input: `u/input_scale·2^(bits−1)`
    /// rounded to nearest (ties away from zero), saturated to the word.
    pub fn quantize_input(&self, u: f64) -> Result<i64, FixedError> {
        if !u.is_finite() {
            return fail("input", format!("{u}: not finite"));
        }
        let q = (u / self.input_scale * pow2(self.word.frac_bits() as i32)).round();
        Ok(q.clamp(self.word.min_int() as f64, self.word.max_int() as f64) as i64)
    }

    /// The physical value of an output integer: `y·2^−(bits−1)·output_scale`.
    pub fn output_value(&self, y: i64) -> f64 {
        y as f64 * pow2(-(self.word.frac_bits() as i32)) * self.output_scale
    }

    /// Run physical inputs ([`Self::quantize_input`]) from zero state;
    /// physical outputs ([`Self::output_value`]).
    pub fn run_f64(&self, u: &[f64]) -> Result<Vec<f64>, FixedError> {
        let x = u
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                self.quantize_input(v).map_err(|e| FixedError { field: format!("input[{i}]"), ..e })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(self.run(&x)?.into_iter().map(|y| self.output_value(y)).collect())
    }

    /// Gain of section k from its input to its output in physical units, `S_k/S_(k−1)` (a power of two).
    fn ratio(&self, k: usize) -> f64 {
        let prev = if k == 0 { Some(&self.input_scale) } else { self.section_scales.get(k - 1) };
        match (prev, self.section_scales.get(k)) {
            (Some(p), Some(s)) => s / p,
            _ => 1.0,
        }
    }

    /// The sections the integers implement, in physical units (scale
    /// included): exactly `b = int·2^(post_shift−bits+1)·S_k/S_(k−1)`,
    /// `a = [1, −A1, −A2]`.
    pub fn as_sections(&self) -> Vec<Section> {
        let lsb = pow2(self.post_shift as i32 - self.word.frac_bits() as i32);
        self.coeffs
            .iter()
            .enumerate()
            .map(|(k, c)| Section {
                b: [c[0], c[1], c[2]].map(|v| v as f64 * lsb * self.ratio(k)),
                a: [1.0, -(c[3] as f64) * lsb, -(c[4] as f64) * lsb],
            })
            .collect()
    }

    /// [`Self::as_sections`] as a cascade with the sample time.
    pub fn as_sos(&self) -> Sos {
        Sos { sections: self.as_sections(), ts_s: self.ts_s }
    }

    /// The implemented transfer function at a point z (physical units).
    pub fn response(&self, z: Complex64) -> Complex64 {
        self.as_sections().iter().map(|s| s.eval(z)).product()
    }

    /// The implemented frequency response at ω (rad/s), evaluated from the
    /// integers in powers of `z⁻¹ − 1` (accurate near z = 1).
    pub fn freq_response(&self, w_rad_s: f64) -> Complex64 {
        let w = w_at(w_rad_s * self.ts_s);
        (0..self.coeffs.len()).map(|k| self.ratio(k) * num_w(&self.coeffs[k], w) / self.den_w(k, w)).product()
    }

    /// Integer denominator `2^(bits−1−post_shift) − A1 z⁻¹ − A2 z⁻²` in powers of w.
    fn den_w(&self, k: usize, w: Complex64) -> Complex64 {
        let one = 1i64 << (self.word.frac_bits() as i32 - self.post_shift as i32).clamp(0, 62);
        let c = &self.coeffs[k];
        let d = [one, -c[3], -c[4]];
        (d[0] + d[1] + d[2]) as f64 + w * ((d[1] + 2 * d[2]) as f64 + w * d[2] as f64)
    }

    /// For every coefficient not stored exactly (structural zeros and exact
    /// values such as the integrator's A1 never move), the largest relative
    /// change `|ΔH/H|` of the cascade's response over the grid without DC and
    /// Nyquist (a root there makes any change infinite) when its integer
    /// moves by ±1: `1/|N(z)|` for a numerator coefficient,
    /// `max± 1/|D(z) ∓ z⁻ⁱ|` for a denominator one (integer polynomials).
    /// Near a transmission zero of a section the change is large by nature.
    pub fn sensitivities(&self) -> Vec<Sensitivity> {
        let nyq = PI / self.ts_s;
        let pts: Vec<(f64, Complex64)> = self
            .grid_rad_s
            .iter()
            .filter(|&&w| w > 0.0 && w < nyq)
            .map(|&w| (w, w_at(w * self.ts_s)))
            .collect();
        let mut out = Vec::new();
        for (k, c) in self.coeffs.iter().enumerate() {
            for i in 0..5 {
                if self.unrounded.get(k).is_some_and(|u| u[i] == c[i] as f64) {
                    continue;
                }
                let (mut worst, mut at) = (0f64, 0f64);
                for &(wr, w) in &pts {
                    let r = if i < 3 {
                        1.0 / num_w(c, w).norm()
                    } else {
                        let zi = Complex64::from_polar(1.0, -((i - 2) as f64) * wr * self.ts_s);
                        let d = self.den_w(k, w);
                        (1.0 / (d - zi).norm()).max(1.0 / (d + zi).norm())
                    };
                    if r > worst || r.is_nan() {
                        (worst, at) = (if r.is_nan() { f64::INFINITY } else { r }, wr);
                    }
                }
                let (coefficient, value) = (NAMES[i], c[i]);
                out.push(Sensitivity {
                    section: k,
                    coefficient,
                    value,
                    max_rel_change: worst,
                    freq_rad_s: at,
                });
            }
        }
        out
    }

    /// The coefficient whose one-LSB move changes the response most (None
    /// when every coefficient is stored exactly).
    pub fn worst_sensitivity(&self) -> Option<Sensitivity> {
        self.sensitivities().into_iter().max_by(|a, b| a.max_rel_change.total_cmp(&b.max_rel_change))
    }
}

/// Integer numerator `b0 + b1 z⁻¹ + b2 z⁻²` in powers of w.
fn num_w(c: &[i64; 5], w: Complex64) -> Complex64 {
    (c[0] + c[1] + c[2]) as f64 + w * ((c[1] + 2 * c[2]) as f64 + w * c[2] as f64)
}

/// The running state of a [`FixedCascade`]: `{x1, x2, y1, y2}` per stage.
#[derive(Debug, Clone)]
pub struct FixedState<'a> {
    c: &'a FixedCascade,
    shift: u32,
    regs: Vec<[i64; 4]>,
    /// Per stage, the largest |shifted accumulator| seen (before it is
    /// stored: a value beyond the word saturated or wrapped).
    pub peaks: Vec<i64>,
    /// Stage outputs that did not fit the word (saturated or wrapped).
    pub overflows: u64,
}

impl FixedState<'_> {
    /// One sample through every stage with the CMSIS arithmetic (module
    /// docs); `x` must lie inside the word.
    pub fn step(&mut self, x: i64) -> Result<i64, FixedError> {
        let w = self.c.word;
        if !w.contains(x) {
            let (lo, hi) = (w.min_int(), w.max_int());
            return fail("input", format!("{x}: outside the {}-bit word [{lo}, {hi}]", w.bits));
        }
        let mut v = x;
        for (k, (c, r)) in self.c.coeffs.iter().zip(self.regs.iter_mut()).enumerate() {
            let p = |a: i64, b: i64| a as i128 * b as i128;
            let acc = p(c[0], v) + p(c[1], r[0]) + p(c[2], r[1]) + p(c[3], r[2]) + p(c[4], r[3]);
            // 64-bit wrapping accumulator, arithmetic shift (floor).
            let raw = (acc as i64) >> self.shift;
            let y = w.store(raw);
            self.overflows += u64::from(y != raw);
            self.peaks[k] = self.peaks[k].max(raw.saturating_abs());
            *r = [v, r[0], y, r[2]];
            v = y;
        }
        Ok(v)
    }
}

/// CMSIS f32 coefficients of the unscaled cascade, 5 per stage `{b0, b1, b2, A1, A2}` (`A = −a`).
pub fn cmsis_f32_coeffs(sos: &Sos) -> Result<Vec<f32>, FixedError> {
    check_sos(sos)?;
    let c: Vec<f32> = sos
        .sections
        .iter()
        .flat_map(|s| [s.b[0], s.b[1], s.b[2], -s.a[1], -s.a[2]])
        .map(|v| v as f32)
        .collect();
    match c.iter().position(|v| v.is_infinite()) {
        Some(i) => fail(format!("sections[{}]", i / 5), format!("{} overflows f32", NAMES[i % 5])),
        None => Ok(c),
    }
}

/// The CMSIS f32 direct-form-I cascade (`arm_biquad_cascade_df1_f32`) on
/// `x` from zero state, `acc = b0·x + b1·x1 + b2·x2 + A1·y1 + A2·y2` left to right.
pub fn run_f32(coeffs: &[f32], x: &[f32]) -> Result<Vec<f32>, FixedError> {
    if coeffs.is_empty() || !coeffs.len().is_multiple_of(5) {
        return fail("coeffs", format!("{} values: must be 5 per stage", coeffs.len()));
    }
    let mut regs = vec![[0f32; 4]; coeffs.len() / 5];
    let mut out = Vec::with_capacity(x.len());
    for &x in x {
        let mut v = x;
        for (c, r) in coeffs.chunks(5).zip(regs.iter_mut()) {
            let y = c[0] * v + c[1] * r[0] + c[2] * r[1] + c[3] * r[2] + c[4] * r[3];
            *r = [v, r[0], y, r[2]];
            v = y;
        }
        out.push(v);
    }
    Ok(out)
}

/// The smallest word length in 8..=32 bits ([`Word::with_bits`]) whose
/// quantization of `sos` with `scaling` is accepted by `accept` (e.g. its
/// sampled-loop margins, [`FixedCascade::as_sos`]); None if none is. Every
/// length is tried in turn (acceptance need not be monotonic).
pub fn smallest_bits(sos: &Sos, scaling: &Scaling, accept: impl Fn(&FixedCascade) -> bool) -> Option<u32> {
    (8..=32).find(|&b| {
        Word::with_bits(b).and_then(|w| FixedCascade::new(sos, w, scaling)).is_ok_and(|c| accept(&c))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sos(sections: &[([f64; 3], [f64; 3])]) -> Sos {
        Sos { sections: sections.iter().map(|&(b, a)| Section { b, a }).collect(), ts_s: 1e-3 }
    }
    const ONE: Scaling = Scaling { input_full_scale: 1.0, margin: 1.0, unbounded_peak: None };

    #[test]
    fn first_order_section_gives_hand_computed_integers() {
        // H = 0.3/(1 − 0.5 z⁻¹): peak 0.6 at DC (0.2 at Nyquist).
        let s = sos(&[([0.3, 0.0, 0.0], [1.0, -0.5, 0.0])]);
        let c = FixedCascade::new(&s, Word::Q15, &ONE).unwrap();
        assert!((c.section_peaks[0] - 0.6).abs() < 1e-12);
        assert_eq!((c.post_shift, c.output_scale), (0, 1.0)); // 2^0 ≥ 0.6 > 2^−1
        assert_eq!(c.coeffs, vec![[9830, 0, 0, 16384, 0]]); // 0.3·32768 = 9830.4
        assert_eq!(c.cmsis_q15().unwrap(), vec![9830, 0, 0, 0, 16384, 0]);
        assert!(c.cmsis_q31().is_err());
        // Margin 2: 1.2 → full scale 2, numerator halved.
        let c2 = FixedCascade::new(&s, Word::Q15, &Scaling { margin: 2.0, ..ONE }).unwrap();
        assert_eq!((c2.coeffs[0][0], c2.output_scale), (4915, 2.0));
        let q = FixedCascade::new(&s, Word::Q31, &ONE).unwrap();
        assert_eq!(q.cmsis_q31().unwrap(), vec![644245094, 0, 0, 1 << 30, 0]);
        // Floor shift: −9830 >> 15 = −1 (not 0), then y1 = −1 feeds back.
        assert_eq!(c.run(&[-1, 0, 0]).unwrap(), vec![-1, -1, -1]);
        assert_eq!(c.run(&[32767, 0]).unwrap(), vec![9829, 9829 / 2]);
        // The implemented response is exactly the rounded section.
        let sec = c.as_sections()[0];
        assert_eq!(sec.b, [9830.0 / 32768.0, 0.0, 0.0]);
        assert_eq!(sec.a, [1.0, -0.5, 0.0]);
        // b0 is rounded, A1 exact: only b0 has a sensitivity, 1/|N| = 1/9830.
        let w = c.worst_sensitivity().unwrap();
        assert_eq!((w.section, w.coefficient, w.value), (0, "b0", 9830));
        assert!((w.max_rel_change - 1.0 / 9830.0).abs() < 1e-15);
        assert_eq!(c.sensitivities().len(), 1);
    }

    #[test]
    fn integrator_stays_exact_with_post_shift_one() {
        let s = sos(&[([0.01, 0.0, 0.0], [1.0, -1.0, 0.0])]);
        let e = FixedCascade::new(&s, Word::Q15, &ONE).unwrap_err();
        assert_eq!(e.field, "scaling.unbounded_peak");
        let sc = Scaling { unbounded_peak: Some(1.0), ..ONE };
        let c = FixedCascade::new(&s, Word::Q15, &sc).unwrap();
        assert_eq!(c.post_shift, 1); // A1 = +1 is stored as 0.5
        assert_eq!(c.coeffs, vec![[164, 0, 0, 16384, 0]]); // 0.01·2^14 = 163.84
        assert_eq!(c.as_sections()[0].a, [1.0, -1.0, 0.0]);
        assert!(c.sensitivities().iter().all(|x| x.coefficient == "b0"));
        let q = FixedCascade::new(&s, Word::Q31, &sc).unwrap();
        assert_eq!(q.coeffs[0][3], 1 << 30);
    }

    #[test]
    fn q15_saturates_and_q31_wraps() {
        // y = x/2 + y1 (b0 = 0.5, A1 = 1, postShift 1) on a step of 0.5.
        let s = sos(&[([0.5, 0.0, 0.0], [1.0, -1.0, 0.0])]);
        let sc = Scaling { unbounded_peak: Some(1.0), ..ONE };
        let c = FixedCascade::new(&s, Word::Q15, &sc).unwrap();
        assert_eq!(c.coeffs, vec![[8192, 0, 0, 16384, 0]]);
        assert_eq!(c.run(&[16384; 5]).unwrap(), vec![8192, 16384, 24576, 32767, 32767]);
        let q = FixedCascade::new(&s, Word::Q31, &sc).unwrap();
        let y = q.run(&[1 << 30; 5]).unwrap();
        let m = 1i64 << 29;
        assert_eq!(y, vec![m, 2 * m, 3 * m, -4 * m, -3 * m]);
        // Out-of-word integer input and non-finite physical input are refused by index.
        assert_eq!(c.run(&[0, 40000]).unwrap_err().field, "input[1]");
        assert_eq!(c.run_f64(&[0.0, f64::NAN]).unwrap_err().field, "input[1]");
        // Physical inputs saturate to the word; outputs are de-scaled.
        assert_eq!(c.quantize_input(3.0).unwrap(), 32767);
        assert_eq!(c.run_f64(&[0.5]).unwrap(), vec![0.25]);
    }

    #[test]
    fn bad_input_is_named() {
        let e = FixedCascade::new(&sos(&[([0.3, f64::NAN, 0.0], [1.0, -0.5, 0.0])]), Word::Q15, &ONE);
        assert_eq!(e.unwrap_err().field, "sections[0].b[1]");
        let e = FixedCascade::new(&sos(&[([0.3, 0.0, 0.0], [2.0, -0.5, 0.0])]), Word::Q15, &ONE);
        assert_eq!(e.unwrap_err().to_string(), "sections[0].a[0]: 2: must be 1");
        let e = FixedCascade::new(
            &sos(&[([0.3, 0.0, 0.0], [1.0, 0.0, 0.0])]),
            Word::Q15,
            &Scaling { margin: 0.5, ..ONE },
        );
        assert_eq!(e.unwrap_err().field, "scaling.margin");
        assert_eq!(Word::with_bits(40).unwrap_err().field, "word.bits");
        assert!(run_f32(&[1.0; 4], &[1.0]).is_err());
    }

    #[test]
    fn pole_pair_near_one_response_and_word_length() {
        // Poles at 0.9994·e^{±j0.02}, zeros at 0.98·e^{±j0.03}; then a real pole at 0.9.
        let (r, t, rz, tz) = (0.9994f64, 0.02f64, 0.98f64, 0.03f64);
        let s = sos(&[
            ([0.05, -0.1 * rz * tz.cos(), 0.05 * rz * rz], [1.0, -2.0 * r * t.cos(), r * r]),
            ([0.1, 0.0, 0.0], [1.0, -0.9, 0.0]),
        ]);
        let c = FixedCascade::new(&s, Word::Q31, &Scaling { margin: 2.0, ..ONE }).unwrap();
        assert_eq!(c.post_shift, 1); // A1 ≈ 1.9990
        for &w in &[0.0, 1.0, 20.0, 500.0, 3000.0] {
            let z = Complex64::from_polar(1.0, w * 1e-3);
            let (a, b) = (c.freq_response(w), c.response(z));
            assert!((a - b).norm() < 1e-6 * a.norm(), "{w}: {a} vs {b}");
            // First order: each rounding error (in LSB) times its one-LSB change bounds the deviation.
            let bound: f64 = c
                .sensitivities()
                .iter()
                .map(|x| {
                    let un = c.unrounded[x.section][NAMES.iter().position(|&n| n == x.coefficient).unwrap()];
                    (un - x.value as f64).abs() * x.max_rel_change
                })
                .sum();
            let dev = (a - s.freq_response(w)).norm() / a.norm();
            assert!(dev <= 1.01 * bound + 1e-12 && bound < 1e-3, "{w}: {dev} vs {bound}");
        }
        // The f32 path runs the unscaled coefficients.
        let f = cmsis_f32_coeffs(&s).unwrap();
        assert_eq!(f[3], (2.0 * r * t.cos()) as f32);
        let y = run_f32(&f, &[1.0; 3]).unwrap();
        assert_eq!(y[0], 0.05f32 * 0.1f32);
        // Smallest word whose response is within 1e-3 of the f64 cascade.
        let close = |c: &FixedCascade| {
            c.grid_rad_s.iter().all(|&w| {
                let h = s.freq_response(w);
                (c.freq_response(w) - h).norm() <= 1e-3 * h.norm()
            })
        };
        let b = smallest_bits(&s, &ONE, close).unwrap();
        assert!((9..=32).contains(&b));
        let fails = FixedCascade::new(&s, Word::with_bits(b - 1).unwrap(), &ONE).unwrap();
        assert!(!close(&fails));
        assert!(c.worst_sensitivity().unwrap().max_rel_change > 0.0);
    }
}
