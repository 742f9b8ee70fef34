//! The complete discrete control law an embedded target runs: every
//! channel of the controller as cascades of second-order sections, the
//! integral action split off and realized once as an accumulator, the
//! output limited to the actuator's range with anti-windup, a bumpless
//! start, and — with a planned move ([`crate::motion`]) — the reference and
//! feedforward of the move.
//!
//! **Parts.** With an integral action (a simple pole at s = 0 of the link
//! channel, residue `K`), the law is
//!
//! ```text
//! u = I + Σ ± R_part(input)     I: K/s on e = r − qa, discretized as the channels are
//! ```
//!
//! (one channel: `C = K/s + R`, `R` on e; several: `C_r = K/s + R_r`,
//! `C_link = K/s + R_link`, [`crate::realization`], `R_r` on r, `R_link` on
//! qa, `C_motor` on qm). The integrator is one section with `a1 = −1`
//! exactly; in transposed direct form II its register `s` is the integral
//! (`I_k = b0·e_k + s`, then `s = b1·e_k + I_k`). Without an integral action,
//! or when it cannot be split off accurately at this sample time
//! ([`ImplementedLaw::split_note`]), each channel is one cascade.
//!
//! **Limit and anti-windup.** `u_sat = clamp(u, −u_max, u_max)`. With
//! back-calculation (the default) the integral register then moves by
//! `(Ts/T_t)·(u_sat − u)`: while saturated the integral is pulled towards
//! the value the limit allows instead of growing; `T_t` is the integral
//! time `R(0)/K` (Kp/Ki of a PID, Åström & Hägglund, *Advanced PID
//! Control*, 2006, §3.5) — the continuous law of `flexloop move` uses the
//! same — or as given; when `R(0)/K ≤ 0` no tracking time follows from the
//! controller and back-calculation is off unless one is given. With
//! conditional integration the register is held (the sample's increment
//! undone) whenever the output is saturated and the error drives it further
//! out. Without a limit the output is not clamped.
//!
//! **Bumpless start.** [`LawRun::start`] sets the integral so that, with
//! zero errors and zero other states, the first output is `u0` (less the
//! move's feedforward at t = 0 for a move).
//!
//! **Moves.** Every feedback part acts on its tracking error (the link's
//! and the integral on `qa_ref − qa`, the motor's on `qm_ref − qm`), the
//! reference path's part is unused, and `u_ff` is added before the limit.

use crate::motion;
use crate::sos::{Real, Section, Sos, SosState};
use crate::{ChannelRole, ExportError, ExportModel};
use design::moves::MovePlan;
use design::result_file::ResultFile;
use plant::TransferFunction;

/// The arithmetic an export implements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Numeric {
    /// IEEE double.
    #[default]
    F64,
    /// IEEE single: every coefficient and operation in `float`.
    F32,
    /// CMSIS-DSP q31 fixed point.
    Q31,
    /// CMSIS-DSP q15 fixed point.
    Q15,
}

impl Numeric {
    /// Its name: `f64`, `f32`, `q31`, `q15`.
    pub fn name(self) -> &'static str {
        match self {
            Numeric::F64 => "f64",
            Numeric::F32 => "f32",
            Numeric::Q31 => "q31",
            Numeric::Q15 => "q15",
        }
    }

    /// The one named `name` (None: not one).
    pub fn named(name: &str) -> Option<Numeric> {
        [Numeric::F64, Numeric::F32, Numeric::Q31, Numeric::Q15].into_iter().find(|n| n.name() == name)
    }
}

/// Anti-windup of the integral action (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AntiWindup {
    /// Back-calculation with tracking time `T_t`, s (None: the integral
    /// time `R(0)/K`).
    BackCalculation(Option<f64>),
    /// Conditional integration (clamping).
    Conditional,
    /// None: the integral runs on while the output is limited.
    Off,
}

/// Which signal a part reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// The reference r (a move: unused).
    Reference,
    /// The error r − y (a move: qa_ref − qa).
    Error,
    /// The link angle qa, or a plant's output y (a move: qa − qa_ref).
    Link,
    /// The motor angle qm (a move: qm − qm_ref).
    Motor,
}

/// One cascade of the law.
#[derive(Debug, Clone)]
pub struct LawPart {
    /// Identifier in generated code: `rest`, `c`, `ref`, `link`, `motor`.
    pub id: &'static str,
    /// What it is, in words.
    pub what: String,
    /// Its input.
    pub signal: Signal,
    /// Added (true) or subtracted.
    pub plus: bool,
    /// Its sections.
    pub sos: Sos,
}

/// The integral action `K/s`, discretized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegralPart {
    /// `K = lim s·C_link(s)`, N·m/(rad·s).
    pub gain: f64,
    /// Its section (`a1 = −1`, `a2 = 0`).
    pub section: Section,
    /// `R(0)`, the DC gain of the rest of the link channel, N·m/rad.
    pub rest_dc: f64,
}

/// The law an embedded target runs (module doc).
#[derive(Debug, Clone)]
pub struct ImplementedLaw {
    /// Sample time, s.
    pub ts_s: f64,
    /// The measured signals, in the order of the update's arguments after
    /// r: `["y"]`, `["qa"]` or `["qa", "qm"]`.
    pub measured: Vec<&'static str>,
    /// The integral action, when split off.
    pub integral: Option<IntegralPart>,
    /// Why the integral action is not split off (None when it is, or when
    /// the controller has none).
    pub split_note: Option<String>,
    /// The cascades, in the order they run.
    pub parts: Vec<LawPart>,
    /// The output limit `u_max` (None: not limited), N·m for the arm.
    pub limit: Option<f64>,
    /// The anti-windup asked for.
    pub anti_windup: AntiWindup,
    /// The planned move, if any.
    pub motion: Option<MovePlan>,
}

impl ImplementedLaw {
    /// The law of `m` (which must be sampled) for the plant of `result`:
    /// for the arm limited at its torque limit (when it has one).
    pub fn build(m: &ExportModel, result: &ResultFile, anti_windup: AntiWindup) -> Result<Self, ExportError> {
        let res = |s: String| ExportError::Result(s);
        let arm = match &result.plant {
            design::model_set::PlantSpec::FlexibleJoint(a) => Some(a),
            _ => None,
        };
        let limit = arm.and_then(|a| a.torque_limit_nm);
        let d = m.discrete.as_ref().ok_or_else(|| res("the law needs a sample time (--ts)".into()))?;
        if let Some(l) = limit {
            if !(l.is_finite() && l > 0.0) {
                return Err(res(format!("plant.torque_limit_nm: value {l} must be finite and > 0")));
            }
        }
        if let AntiWindup::BackCalculation(Some(t)) = anti_windup {
            if t.is_nan() || t <= 0.0 {
                return Err(res(format!("tracking time: value {t} must be > 0 s")));
            }
        }
        let ts = d.sampling.ts_s;
        let mut law = ImplementedLaw {
            ts_s: ts,
            measured: Vec::new(),
            integral: None,
            split_note: None,
            parts: Vec::new(),
            limit,
            anti_windup,
            motion: m.motion.clone(),
        };
        if m.channels.is_empty() {
            law.measured = vec![if arm.is_some() { "qa" } else { "y" }];
            let plants: Vec<(String, TransferFunction)> =
                m.models.iter().map(|x| (x.label.clone(), x.plant.clone())).collect();
            match split(&m.controller, d.sampling, &plants)? {
                Ok((integral, rest)) => {
                    law.integral = Some(integral);
                    law.parts.push(LawPart {
                        id: "rest",
                        what: "R = C − K/s on e".into(),
                        signal: Signal::Error,
                        plus: true,
                        sos: rest,
                    });
                }
                Err(note) => {
                    law.split_note = note;
                    law.parts.push(LawPart {
                        id: "c",
                        what: "C on e".into(),
                        signal: Signal::Error,
                        plus: true,
                        sos: d.sos.clone(),
                    });
                }
            }
            return Ok(law);
        }
        use crate::realization::{Realization, SharedDiscrete, SharedIntegral};
        law.measured = m.channels.iter().map(|c| c.input).filter(|i| *i != "r").collect();
        let motor = m.channel(ChannelRole::Motor).and_then(|c| c.discrete.as_ref()).map(|d| d.sos.clone());
        match &m.realization {
            Realization::Shared(SharedIntegral {
                gain,
                link_rest,
                discrete: Some(SharedDiscrete { integrator, reference_rest, link_rest: lr, .. }),
                ..
            }) => {
                let rest_dc = link_rest.as_ref().map_or(0.0, |r| r.dc_gain());
                law.integral = Some(IntegralPart { gain: *gain, section: integrator.sections[0], rest_dc });
                law.parts.push(LawPart {
                    id: "ref",
                    what: "R_r = C_r − K/s on r".into(),
                    signal: Signal::Reference,
                    plus: true,
                    sos: reference_rest.clone(),
                });
                law.parts.push(LawPart {
                    id: "link",
                    what: "R_link = C_link − K/s on qa".into(),
                    signal: Signal::Link,
                    plus: false,
                    sos: lr.clone(),
                });
            }
            other => {
                if let Realization::Separate(why) = other {
                    law.split_note = Some(why.clone());
                }
                for (role, id, signal) in [
                    (ChannelRole::Reference, "ref", Signal::Reference),
                    (ChannelRole::Link, "link", Signal::Link),
                ] {
                    let c = m.channel(role).and_then(|c| c.discrete.as_ref()).ok_or_else(|| {
                        res(format!("controller: the {} is not discretized", role.describe()))
                    })?;
                    law.parts.push(LawPart {
                        id,
                        what: format!("{} on {}", role.symbol(), if id == "ref" { "r" } else { "qa" }),
                        signal,
                        plus: role.sign() > 0.0,
                        sos: c.sos.clone(),
                    });
                }
            }
        }
        if let Some(sos) = motor {
            law.parts.push(LawPart {
                id: "motor",
                what: "C_motor on qm".into(),
                signal: Signal::Motor,
                plus: false,
                sos,
            });
        }
        Ok(law)
    }

    /// The back-calculation gain `Ts/T_t` per sample (0: none), with the
    /// tracking time used, s.
    pub fn back_calculation(&self) -> Option<(f64, f64)> {
        let AntiWindup::BackCalculation(given) = self.anti_windup else { return None };
        let i = self.integral?;
        let tt = given.or_else(|| (i.rest_dc / i.gain > 0.0).then(|| i.rest_dc / i.gain))?;
        tt.is_finite().then(|| (self.ts_s / tt, tt))
    }

    /// The same law with every coefficient rounded to `T` (what a build in
    /// that precision holds).
    pub fn rounded<T: Real>(&self) -> ImplementedLaw {
        self.rounded_with(|v| T::from_f64(v).to_f64())
    }

    /// The same law with every coefficient rounded to a binary float of
    /// `bits` significand bits (24: f32, 53: f64), to nearest, ties to even.
    pub fn rounded_to_significand(&self, bits: u32) -> ImplementedLaw {
        self.rounded_with(|v| round_significand(v, bits))
    }

    fn rounded_with(&self, r: impl Fn(f64) -> f64) -> ImplementedLaw {
        let sec = |s: &Section| Section { b: s.b.map(&r), a: s.a.map(&r) };
        let mut out = self.clone();
        if let Some(i) = &mut out.integral {
            i.section = sec(&i.section);
        }
        for p in &mut out.parts {
            p.sos.sections = p.sos.sections.iter().map(sec).collect();
        }
        out
    }
}

/// `C = K/s + R` at sampling `s` (Ok), or why not (Err(None): no integral
/// action; Err(Some(why)): R is not accurate at this sample time).
#[allow(clippy::type_complexity)]
fn split(
    c: &TransferFunction,
    s: crate::Sampling,
    plants: &[(String, TransferFunction)],
) -> Result<Result<(IntegralPart, Sos), Option<String>>, ExportError> {
    let at = |e: plant::PlantError| {
        ExportError::Result(format!("controller: integral split at --ts {}: {e}", s.ts_s))
    };
    let Some((k, rest)) = c.integral_split() else { return Ok(Err(None)) };
    let section = crate::realization::integrator_sos(k, s).map_err(at)?.sections[0];
    let s = crate::Sampling { polynomials: false, ..s };
    let (sos, e) = crate::realization::rest_sos(rest.as_ref(), s, plants).map_err(at)?;
    if e > crate::COEFFICIENT_TOLERANCE {
        return Ok(Err(Some(format!(
            "at this --ts the sections of C − K/s reproduce it only to {e:.3e}, relative"
        ))));
    }
    let rest_dc = rest.as_ref().map_or(0.0, |r| r.dc_gain());
    Ok(Ok((IntegralPart { gain: k, section, rest_dc }, sos)))
}

/// `v` rounded to `bits` significand bits (1 ≤ bits ≤ 53), to nearest.
pub fn round_significand(v: f64, bits: u32) -> f64 {
    if v == 0.0 || !v.is_finite() || bits >= 53 {
        return v;
    }
    let e = v.abs().log2().floor() as i32;
    let scale = 2f64.powi(bits as i32 - 1 - e);
    (v * scale).round_ties_even() / scale
}

/// The running law in precision `T`, with the operations and order of the
/// generated code.
#[derive(Debug, Clone)]
pub struct LawRun<'a, T: Real> {
    law: &'a ImplementedLaw,
    /// The integral register (TDF-II `s1` of the integrator section).
    integ: T,
    /// Each part's cascade.
    parts: Vec<SosState<T>>,
    /// The last sample's output before the limit.
    pub unlimited: f64,
}

/// The measured inputs of one sample: (qa or y, qm).
pub type Measured = (f64, f64);

impl<'a, T: Real> LawRun<'a, T> {
    /// Zero state.
    pub fn new(law: &'a ImplementedLaw) -> Self {
        let parts = law.parts.iter().map(|p| SosState::new(&p.sos)).collect();
        LawRun { law, integ: T::zero(), parts, unlimited: 0.0 }
    }

    /// Bumpless start (module doc): zero state, the integral at `u0` (less
    /// the move's feedforward at t = 0 when the law has a move and
    /// `for_move`). Without an integral action the state stays zero.
    pub fn start(&mut self, u0: f64, for_move: bool) {
        *self = LawRun::new(self.law);
        if self.law.integral.is_some() {
            let uff = match (&self.law.motion, for_move) {
                (Some(p), true) => p.at(0.0).torque_nm,
                _ => 0.0,
            };
            self.integ = T::from_f64(u0 - uff);
        }
    }

    /// One sample from the signals `(r, e, link, motor)` each part reads
    /// (module doc), plus `extra` (the feedforward) before the limit: the
    /// limited output.
    fn sample(&mut self, r: T, e: T, link: T, motor: T, extra: T) -> T {
        let mut u = extra;
        let before = self.integ;
        if let Some(i) = &self.law.integral {
            let (b0, b1) = (T::from_f64(i.section.b[0]), T::from_f64(i.section.b[1]));
            let y = b0 * e + self.integ;
            self.integ = b1 * e + y;
            u = u + y;
        }
        for (p, cascade) in self.law.parts.iter().zip(&mut self.parts) {
            let x = match p.signal {
                Signal::Reference => r,
                Signal::Error => e,
                Signal::Link => link,
                Signal::Motor => motor,
            };
            let v = cascade.step(x);
            u = if p.plus { u + v } else { u - v };
        }
        self.unlimited = u.to_f64();
        let Some(lim) = self.law.limit else { return u };
        let lim = T::from_f64(lim);
        let sat = if u > lim {
            lim
        } else if u < T::zero() - lim {
            T::zero() - lim
        } else {
            u
        };
        if self.law.integral.is_some() {
            match self.law.anti_windup {
                AntiWindup::BackCalculation(_) => {
                    if let Some((g, _)) = self.law.back_calculation() {
                        self.integ = self.integ + T::from_f64(g) * (sat - u);
                    }
                }
                AntiWindup::Conditional => {
                    // The error drives u further out: hold the integral.
                    if sat != u && (e > T::zero()) == (u > sat) {
                        self.integ = before;
                    }
                }
                AntiWindup::Off => {}
            }
        }
        sat
    }

    /// One sample of the step law for reference `r` and the measured
    /// signals: the limited output.
    pub fn update(&mut self, r: f64, (y, qm): Measured) -> f64 {
        let (r, y, qm) = (T::from_f64(r), T::from_f64(y), T::from_f64(qm));
        self.sample(r, r - y, y, qm, T::zero()).to_f64()
    }

    /// One sample of the move at `t_s` from its start (the law must hold a
    /// move): the limited output.
    pub fn move_update(&mut self, t_s: f64, (qa, qm): Measured) -> f64 {
        let p = self.law.motion.as_ref().expect("a law with a move");
        let (qa_r, qm_r, uff) = move_ref::<T>(p, T::from_f64(t_s));
        let (qa, qm) = (T::from_f64(qa), T::from_f64(qm));
        self.sample(T::zero(), qa_r - qa, qa - qa_r, qm - qm_r, uff).to_f64()
    }
}

/// The move's `(qa_ref, qm_ref, u_ff)` at `t_s` in precision `T`, with the
/// operations of the generated C (`NAME_move_ref`): Horner on the rows of
/// [`motion::derivative_rows`] at `x = t/T` clamped to [0, 1], `sin`/`cos`
/// in double rounded to `T`.
pub fn move_ref<T: Real>(plan: &MovePlan, t_s: T) -> (T, T, T) {
    let tr = &plan.trajectory;
    let f = &plan.feedforward;
    let rows = motion::derivative_rows(&tr.coefficients);
    let c = T::from_f64;
    let (dur, from) = (c(tr.duration_s), c(tr.from_rad));
    let d = c(tr.to_rad) - from;
    let (ja, jm, k, mgl) = (c(f.ja), c(f.jm), c(f.k), c(motion::model_mgl(plan)));
    let mut x = t_s / dur;
    if x < T::zero() {
        x = T::zero();
    }
    if x > c(1.0) {
        x = c(1.0);
    }
    let width = rows[0].len();
    let poly = |row: usize| {
        let mut v = T::zero();
        for i in (0..width).rev() {
            v = v * x + c(*rows[row].get(i).unwrap_or(&0.0));
        }
        v
    };
    let q = from + d * poly(0);
    let qd = d * poly(1) / dur;
    let qdd = d * poly(2) / (dur * dur);
    let q4 = d * poly(3) / (dur * dur * dur * dur);
    let (sq, cq) = (c(q.to_f64().sin()), c(q.to_f64().cos()));
    let qm = q + (ja * qdd + mgl * sq) / k;
    let qm_dd = qdd + (ja * q4 + mgl * (cq * qdd - sq * qd * qd)) / k;
    (q, qm, jm * qm_dd - k * (q - qm))
}

/// The coefficients of the move's polynomial rows ([`motion::derivative_rows`]).
pub fn move_rows(plan: &MovePlan) -> [Vec<f64>; 4] {
    motion::derivative_rows(&plan.trajectory.coefficients)
}
