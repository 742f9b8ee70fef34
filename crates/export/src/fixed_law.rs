//! The complete law ([`crate::law`]) in fixed point: every part a
//! [`FixedCascade`] (CMSIS q15/q31 layout and arithmetic, or any word of
//! 8–32 bits), the integral, the sum, the limit and the anti-windup in
//! 64-bit integers, and a planned move as tables of its reference.
//!
//! **Signals.** Angles and errors are words at the full scale
//! [`ANGLE_FULL_SCALE_RAD`] (2 rad: |q| ≤ π/2 plus the joint's deflection).
//! The output and everything summed into it are 64-bit integers in q48 of
//! the output scale `u_s` (the power of two at or above twice the torque
//! limit, N·m): a part's word output moves there by a shift (every full
//! scale is a power of two times 2 rad), and the integral accumulates
//! there — a word-wide integral would lose its increments `K·Ts/2·e`, far
//! below one LSB of the output's range. The caller reads the output as q31
//! of `u_s` (`u = out·u_s/2³¹`).
//!
//! **Integral, limit, anti-windup** as [`crate::law`]: `v = (c0·e ≫ X) + I`,
//! `I = (c1·e ≫ X) + v` with `cᵢ = round(bᵢ·2 rad/u_s·2³³)` and
//! `X = bits − 16` (a left shift below 16 bits), so the products land in q48;
//! `u_sat` the clamp at `⌊u_max/u_s·2⁴⁸⌋`, back-calculation
//! `I += ((u_sat − u) ≫ 24)·g`, `g = round(Ts/T_t·2²⁴)`, or conditional
//! integration. The output is that q48 value shifted down to q31.
//!
//! **Moves** are tables, one entry per sample up to the move's end (then
//! its last): qa_ref and qm_ref as words, u_ff in q31 of `u_s` — computed in
//! double and rounded, so the target needs neither floats nor `sin`.
//!
//! **What it implements** ([`FixedLaw::as_law`]): the rational functions of
//! the integers, exactly; [`crate::rounding`] checks that law over the box.

use crate::fixed::{FixedCascade, FixedError, FixedState, Scaling, Word};
use crate::law::{AntiWindup, ImplementedLaw, IntegralPart, LawPart, Signal};
use crate::sos::Section;

/// Full scale of every angle and angle error, rad (a power of two).
pub const ANGLE_FULL_SCALE_RAD: f64 = 2.0;
/// Headroom of each section boundary over its peak ([`Scaling::margin`]).
pub const MARGIN: f64 = 2.0;
/// Fraction bits of the output, the sum and the integral (of `u_s`).
pub const OUTPUT_FRAC: u32 = 48;
/// Fraction bits of the integral's coefficients (of `u_s` per 2 rad).
pub const INTEGRAL_COEF_FRAC: u32 = 33;
/// The longest move table, samples.
pub const MAX_MOVE_SAMPLES: usize = 100_000;
/// Fraction bits of the back-calculation gain.
pub const AW_BITS: u32 = 24;

/// One part in fixed point.
#[derive(Debug, Clone)]
pub struct FixedPart {
    /// The part it quantizes (id, signal, sign).
    pub part: LawPart,
    /// Its cascade.
    pub cascade: FixedCascade,
    /// Left shift from its word output to q(F) of `u_s` (negative: right).
    pub shift: i32,
}

/// The law in fixed point (module doc).
#[derive(Debug, Clone)]
pub struct FixedLaw {
    /// The word of the cascades and the signals.
    pub word: Word,
    /// The law it quantizes.
    pub base: ImplementedLaw,
    /// The output scale `u_s`, N·m (a power of two).
    pub u_scale: f64,
    /// Fraction bits `F` of the output and integral.
    pub frac: u32,
    /// The parts.
    pub parts: Vec<FixedPart>,
    /// The integral's `[c0, c1]`, q(F) of `u_s` per word LSB of the error.
    pub integral: Option<[i64; 2]>,
    /// The limit in q(F) (None: not limited).
    pub limit_q: Option<i64>,
    /// Back-calculation gain in q24 (0: none).
    pub aw_gain_q24: i64,
    /// A move's table: per sample `k·Ts` up to and including its end,
    /// `(qa_ref, qm_ref)` as words and `u_ff` in q31 of `u_s` (empty
    /// without a move).
    pub move_table: Vec<(i64, i64, i64)>,
}

fn pow2(e: i32) -> f64 {
    2f64.powi(e)
}

impl FixedLaw {
    /// Quantize `law` to `word`.
    pub fn new(law: &ImplementedLaw, word: Word) -> Result<FixedLaw, FixedError> {
        let limit = law.limit;
        if limit.is_none() {
            return Err(FixedError {
                field: "plant.torque_limit_nm".into(),
                message: "fixed point needs the output's range: the arm's torque limit (a result without one, or a transfer-function plant, has none)".into(),
            });
        }
        let u_scale = pow2((2.0 * limit.unwrap_or(1.0)).log2().ceil() as i32);
        let frac = OUTPUT_FRAC;
        let mut parts = Vec::new();
        for p in &law.parts {
            let scaling = Scaling {
                input_full_scale: ANGLE_FULL_SCALE_RAD,
                margin: MARGIN,
                unbounded_peak: Some(limit.unwrap_or(u_scale)),
            };
            let cascade = FixedCascade::new(&p.sos, word, &scaling)
                .map_err(|e| FixedError { field: format!("{}.{}", p.id, e.field), ..e })?;
            let k = (cascade.output_scale / u_scale).log2().round() as i32;
            let shift = frac as i32 - word.frac_bits() as i32 + k;
            // The part's full-scale output in q(F) must fit 63 bits.
            if shift + word.frac_bits() as i32 > 62 {
                return Err(FixedError {
                    field: p.id.to_string(),
                    message: format!(
                        "its output full scale {} N·m is 2^{k} times the output scale {u_scale} N·m: beyond 64-bit sums",
                        cascade.output_scale
                    ),
                });
            }
            parts.push(FixedPart { part: p.clone(), cascade, shift });
        }
        let q =
            |b: f64| (b * ANGLE_FULL_SCALE_RAD / u_scale * pow2(INTEGRAL_COEF_FRAC as i32)).round() as i64;
        let integral = law.integral.map(|i| [q(i.section.b[0]), q(i.section.b[1])]);
        let limit_q = limit.map(|l| (l / u_scale * pow2(frac as i32)).floor() as i64);
        let aw_gain_q24 =
            law.back_calculation().map_or(0, |(g, _)| (g * pow2(AW_BITS as i32)).round() as i64);
        let mut f = FixedLaw {
            word,
            base: law.clone(),
            u_scale,
            frac,
            parts,
            integral,
            limit_q,
            aw_gain_q24,
            move_table: Vec::new(),
        };
        f.move_table = f.tabulate_move()?;
        Ok(f)
    }

    /// The move's table ([`FixedLaw::move_table`]; empty without a move),
    /// refused unless its references lie within the words and its
    /// feedforward within the output range, at most [`MAX_MOVE_SAMPLES`] long.
    fn tabulate_move(&self) -> Result<Vec<(i64, i64, i64)>, FixedError> {
        let Some(plan) = &self.base.motion else { return Ok(Vec::new()) };
        let n = (plan.trajectory.duration_s / self.base.ts_s).ceil() + 1.0;
        if n > MAX_MOVE_SAMPLES as f64 {
            return Err(FixedError {
                field: "move".into(),
                message: format!("its table would have {n} samples, more than {MAX_MOVE_SAMPLES}: a move that long is not tabulated"),
            });
        }
        let range = ANGLE_FULL_SCALE_RAD * (1.0 - pow2(-(self.word.frac_bits() as i32)));
        let mut table = Vec::with_capacity(n as usize);
        for k in 0..n as usize {
            let r = plan.at(k as f64 * self.base.ts_s);
            for (what, v) in [("qa_ref", r.link_rad), ("qm_ref", r.motor_rad)] {
                if v.abs() > range {
                    return Err(FixedError {
                        field: "move".into(),
                        message: format!("its {what} reaches {} rad, beyond the ±{ANGLE_FULL_SCALE_RAD} rad of the angle words", plant::fmt_g(v)),
                    });
                }
            }
            if r.torque_nm.abs() >= self.u_scale {
                return Err(FixedError {
                    field: "move".into(),
                    message: format!(
                        "its feedforward reaches {} N·m, beyond the output range ±{} N·m: the move asks more than the motor gives (plan it longer)",
                        plant::fmt_g(r.torque_nm),
                        self.u_scale
                    ),
                });
            }
            let uff = (r.torque_nm / self.u_scale * pow2(31)).round() as i64;
            table.push((self.angle_q(r.link_rad), self.angle_q(r.motor_rad), uff));
        }
        Ok(table)
    }

    /// The right shift `X` of the integral's products (negative: left).
    pub fn integral_shift(&self) -> i32 {
        self.word.frac_bits() as i32 + INTEGRAL_COEF_FRAC as i32 - OUTPUT_FRAC as i32
    }

    /// A signal (rad) as a word integer: rounded, saturated.
    pub fn angle_q(&self, v: f64) -> i64 {
        let q = (v / ANGLE_FULL_SCALE_RAD * pow2(self.word.frac_bits() as i32)).round();
        q.clamp(self.word.min_int() as f64, self.word.max_int() as f64) as i64
    }

    /// A torque (N·m) in q(F) of `u_s`.
    pub fn torque_q(&self, v: f64) -> i64 {
        (v / self.u_scale * pow2(self.frac as i32)).round() as i64
    }

    /// The output the generated code returns for the q48 value `q`: q31
    /// of `u_s` (`q >> 17`, rounded down), in N·m.
    pub fn output(&self, q: i64) -> f64 {
        (q >> (self.frac - 31)) as f64 * pow2(-31) * self.u_scale
    }

    /// A torque (N·m) as the q31 of `u_s` the generated code takes, rounded.
    pub fn torque_q31(&self, v: f64) -> i64 {
        (v / self.u_scale * pow2(31)).round() as i64
    }

    /// A q(F) value in N·m.
    pub fn torque(&self, q: i64) -> f64 {
        q as f64 * pow2(-(self.frac as i32)) * self.u_scale
    }

    /// The law the integers implement, exactly (module doc): each part's
    /// sections as its integers give them, the integral's coefficients as
    /// rounded; limit, anti-windup and move as the base law's.
    pub fn as_law(&self) -> ImplementedLaw {
        let mut law = self.base.clone();
        for (lp, fp) in law.parts.iter_mut().zip(&self.parts) {
            lp.sos = fp.cascade.as_sos();
        }
        if let (Some(i), Some(c)) = (&mut law.integral, self.integral) {
            let b =
                |q: i64| q as f64 * self.u_scale / ANGLE_FULL_SCALE_RAD * pow2(-(INTEGRAL_COEF_FRAC as i32));
            *i = IntegralPart { section: Section { b: [b(c[0]), b(c[1]), 0.0], ..i.section }, ..*i };
        }
        law
    }

    /// The move's table ([`FixedLaw::move_table`]), None without a move.
    pub fn move_tables(&self) -> Option<&[(i64, i64, i64)]> {
        self.base.motion.as_ref().map(|_| self.move_table.as_slice())
    }
}

/// The running fixed-point law, with the operations of the generated code.
#[derive(Debug, Clone)]
pub struct FixedLawRun<'a> {
    law: &'a FixedLaw,
    states: Vec<FixedState<'a>>,
    integ: i64,
    /// The last output before the limit, N·m.
    pub unlimited_nm: f64,
}

impl<'a> FixedLawRun<'a> {
    /// Zero state.
    pub fn new(law: &'a FixedLaw) -> Result<Self, FixedError> {
        let states = law.parts.iter().map(|p| p.cascade.state()).collect::<Result<_, _>>()?;
        Ok(FixedLawRun { law, states, integ: 0, unlimited_nm: 0.0 })
    }

    /// Bumpless start at `u0_nm` (less the move's first feedforward when `for_move`).
    pub fn start(&mut self, u0_nm: f64, for_move: bool) -> Result<(), FixedError> {
        *self = FixedLawRun::new(self.law)?;
        let uff0 = match (self.law.move_tables(), for_move) {
            (Some(t), true) => t[0].2 << (self.law.frac - 31),
            _ => 0,
        };
        if self.law.integral.is_some() {
            // u0 as the generated code takes it: q31 of u_s.
            self.integ = (self.law.torque_q31(u0_nm) << (self.law.frac - 31)) - uff0;
        }
        Ok(())
    }

    /// The per-stage peaks (|word integer|) and overflow count of each part.
    pub fn headroom(&self) -> Vec<(&'static str, Vec<i64>, u64)> {
        self.law
            .parts
            .iter()
            .zip(&self.states)
            .map(|(p, s)| (p.part.id, s.peaks.clone(), s.overflows))
            .collect()
    }

    fn sample(&mut self, r: i64, e: i64, link: i64, motor: i64, extra: i64) -> Result<i64, FixedError> {
        let l = self.law;
        let w = l.word;
        let sat_word = |v: i64| v.clamp(w.min_int(), w.max_int());
        let e = sat_word(e);
        let mut u = extra;
        let before = self.integ;
        if let Some([c0, c1]) = l.integral {
            let x = l.integral_shift();
            let term = |c: i64| if x >= 0 { (c * e) >> x } else { (c * e) << -x };
            let v = term(c0) + self.integ;
            self.integ = term(c1) + v;
            u += v;
        }
        for (p, st) in l.parts.iter().zip(&mut self.states) {
            let x = match p.part.signal {
                Signal::Reference => r,
                Signal::Error => e,
                Signal::Link => link,
                Signal::Motor => motor,
            };
            let y = st.step(sat_word(x))?;
            let y = if p.shift >= 0 { y << p.shift } else { y >> -p.shift };
            u = if p.part.plus { u + y } else { u - y };
        }
        self.unlimited_nm = l.torque(u);
        let Some(lim) = l.limit_q else { return Ok(u) };
        let sat = u.clamp(-lim, lim);
        if l.integral.is_some() {
            match l.base.anti_windup {
                AntiWindup::Conditional => {
                    if sat != u && (e > 0) == (u > sat) {
                        self.integ = before;
                    }
                }
                _ => self.integ += ((sat - u) >> AW_BITS) * l.aw_gain_q24,
            }
        }
        Ok(sat)
    }

    /// One sample of the step law (rad in, N·m out).
    pub fn update(&mut self, r: f64, (y, qm): (f64, f64)) -> Result<f64, FixedError> {
        let l = self.law;
        let (r, y, qm) = (l.angle_q(r), l.angle_q(y), l.angle_q(qm));
        Ok(l.output(self.sample(r, r - y, y, qm, 0)?))
    }

    /// One sample `k` of the move (rad in, N·m out).
    pub fn move_update(&mut self, k: usize, (qa, qm): (f64, f64)) -> Result<f64, FixedError> {
        let l = self.law;
        let t = l.move_tables().ok_or_else(|| FixedError {
            field: "move".into(),
            message: "the law holds no planned move".into(),
        })?;
        let (qa_r, qm_r, uff) = t[k.min(t.len() - 1)];
        let (qa, qm) = (l.angle_q(qa), l.angle_q(qm));
        Ok(l.output(self.sample(0, qa_r - qa, qa - qa_r, qm - qm_r, uff << (l.frac - 31))?))
    }
}
