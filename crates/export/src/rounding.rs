//! Checked after rounding: the implemented law ([`crate::law`]) with its
//! coefficients as the chosen arithmetic holds them — every part's
//! sections and the integrator rounded, in the ordering exported — is
//! re-evaluated as the sampled loop over the design's uncertainty box.
//!
//! The rounded law's channels are formed in the w-plane from the rounded
//! coefficients themselves ([`crate::wplane::sos_w`]; the integral and the
//! rest of a channel added: `C_link = I + R_link`), so the loop analysed is
//! exactly the one the rounded numbers implement:
//! `L = Σ Cᵢ(w)·ZOH(Gᵢ)(w)·z⁻ᵈ`, the specification's computation delay `d`.
//! At every point of the box's grid (`grid_points` per axis, the result's
//! scenarios too) and of a finer grid around the worst GM and PM points
//! (a quarter of a cell, twice), the closed loop must be stable and every
//! crossover keep the design's GM and PM ([`crate::render::spec_failures`]).
//!
//! The number printed beside each verdict is the worst over those points:
//! the smallest |GM| over every phase crossover, dB, and the smallest |PM|
//! over every gain crossover, degrees.

use crate::fixed::Word;
use crate::fixed_law::{FixedLaw, FixedLawRun};
use crate::law::{ImplementedLaw, Signal};
use crate::{ExportError, ExportModel};
use design::controller::PlantMember;
use design::model_set::ParamPoint;
use design::result_file::ResultFile;
use plant::sampled::wplane::{zoh_w, WTf};
use plant::sampled::{self, SampledMargins};
use serde::Serialize;

/// The worst of one requirement over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Worst {
    /// The value: dB for GM, degrees for PM.
    pub value: f64,
    /// Where (the model's label).
    pub at: String,
}

/// The rounded law over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoundingCheck {
    /// The arithmetic checked: `f64`, `f32`, …
    pub numeric: String,
    /// Points evaluated.
    pub points: usize,
    /// The smallest |GM| over every phase crossover, dB.
    pub worst_gain_margin: Option<Worst>,
    /// The smallest |PM| over every gain crossover, degrees.
    pub worst_phase_margin: Option<Worst>,
    /// Every point that fails, with its failures.
    pub failing: Vec<(String, Vec<String>)>,
    /// No point fails (and, in fixed point, no signal overflows).
    pub pass: bool,
    /// Fixed point: each part's largest stage signal, as a fraction of
    /// its word's full scale, over the headroom runs ([`headroom`]).
    pub headroom: Vec<PartHeadroom>,
    /// Fixed point: the largest departure of the link angle from the f64
    /// law's over the headroom runs, fraction of the run's size, and where.
    pub deviation: Option<(f64, String)>,
    /// Fixed point: the most sensitive coefficient over every part — the
    /// part and the largest relative change of its response for one LSB.
    pub worst_sensitivity: Option<(String, crate::fixed::Sensitivity)>,
}

/// One part's headroom in fixed point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartHeadroom {
    /// The part (`rest`, `ref`, `link`, `motor`).
    pub part: String,
    /// Its largest stage signal over the runs, fraction of full scale.
    pub peak_fraction: f64,
    /// Stage outputs that overflowed the word (saturated or wrapped).
    pub overflows: u64,
    /// The run of that peak.
    pub run: String,
}

/// The law's feedback channels in the w-plane, from its coefficients as
/// they are: `[C_link]` or `[C_link, C_motor]` (the integral added to the
/// link channel; parts on the reference ignored).
pub fn channels_w(law: &ImplementedLaw) -> Vec<WTf> {
    let ts = law.ts_s;
    let integ = law.integral.map(|i| {
        let sos = crate::sos::Sos { sections: vec![i.section], ts_s: ts };
        crate::wplane::sos_w(&sos)
    });
    let mut link: Option<WTf> = integ;
    let mut motor: Option<WTf> = None;
    for p in &law.parts {
        let w = crate::wplane::sos_w(&p.sos);
        let slot = match p.signal {
            Signal::Reference => continue,
            Signal::Error | Signal::Link => &mut link,
            Signal::Motor => &mut motor,
        };
        *slot = Some(match slot.take() {
            None => w,
            Some(a) => crate::wplane::parallel(&a, &w),
        });
    }
    link.into_iter().chain(motor).collect()
}

/// The sampled loop of `channels` on `member`, its margins.
fn loop_margins(
    channels: &[WTf],
    member: &PlantMember,
    ts: f64,
    delay_samples: u32,
) -> Result<SampledMargins, plant::PlantError> {
    let delay = sampled::delay_w(delay_samples, ts);
    let mut gd = Vec::new();
    for j in 0..channels.len() {
        gd.push(zoh_w(&member.transfer_function(j)?, ts)?.series(&delay));
    }
    sampled::sampled_margins(&sampled::loop_at_input_w(channels, &gd)?)
}

/// Check `law` (rounded as the export implements it) over the box of
/// `result` (module doc).
pub fn check(
    m: &ExportModel,
    law: &ImplementedLaw,
    result: &ResultFile,
    grid_points: usize,
) -> Result<RoundingCheck, ExportError> {
    let res = ExportError::Result;
    let channels = channels_w(law);
    let (ts, d) = (law.ts_s, m.delay_samples);
    let (gm, pm) = (m.required_gain_margin_db, m.required_phase_margin_deg);
    let mut out = RoundingCheck {
        numeric: m.numeric.name().into(),
        points: 0,
        worst_gain_margin: None,
        worst_phase_margin: None,
        failing: Vec::new(),
        pass: true,
        headroom: Vec::new(),
        deviation: None,
        worst_sensitivity: None,
    };
    let ctx = Ctx { channels: &channels, ts, delay_samples: d, gm, pm };
    let eval = |out: &mut RoundingCheck, label: String, member: &PlantMember| ctx.eval(out, label, member);
    for (i, model) in result.models.iter().enumerate() {
        let member = model.member().map_err(|e| res(format!("models[{i}]: {e}")))?;
        eval(&mut out, model.label.clone(), &member)?;
    }
    let bx = result.uncertainty_box().map_err(|e| res(e.to_string()))?;
    if let Some(bx) = bx.filter(|b| b.is_continuous()) {
        let mut points: Vec<ParamPoint> = bx.grid(grid_points);
        let mut by_label = std::collections::BTreeMap::new();
        for round in 0..3 {
            for p in &points {
                let model = bx.model_at(p).map_err(|e| res(format!("box point: {e}")))?;
                by_label.insert(model.label.clone(), p.clone());
                eval(&mut out, model.label.clone(), &model.member)?;
            }
            if round == 2 {
                break;
            }
            // A finer grid about the worst GM and PM points, a quarter of
            // a cell at the first refinement, a sixteenth at the second.
            let frac = 0.25_f64.powi(round + 1) / (grid_points.max(2) - 1) as f64;
            points = Vec::new();
            for w in [&out.worst_gain_margin, &out.worst_phase_margin].into_iter().flatten() {
                let Some(centre) = by_label.get(&w.at) else { continue };
                for offsets in neighbours(centre.values.len()) {
                    let mut p = centre.clone();
                    for ((param, v), o) in p.values.iter_mut().zip(&offsets) {
                        if let Some(dim) = bx.dims.iter().find(|d| d.param == *param) {
                            *v += o * frac * (dim.interval.to - dim.interval.from);
                        }
                    }
                    bx.clamp(&mut p);
                    points.push(p);
                }
            }
        }
    }
    Ok(out)
}

/// What every point is evaluated with.
struct Ctx<'a> {
    channels: &'a [WTf],
    ts: f64,
    delay_samples: u32,
    gm: f64,
    pm: f64,
}

impl Ctx<'_> {
    /// Evaluate one point into `out`.
    fn eval(&self, out: &mut RoundingCheck, label: String, member: &PlantMember) -> Result<(), ExportError> {
        let sm = loop_margins(self.channels, member, self.ts, self.delay_samples)
            .map_err(|e| ExportError::Result(format!("{label}: rounded law: {e}")))?;
        out.points += 1;
        let mg = &sm.margins;
        if let Some(v) = mg.phase_crossovers.iter().map(|c| c.gain_margin_db.abs()).reduce(f64::min) {
            if out.worst_gain_margin.as_ref().is_none_or(|w| v < w.value) {
                out.worst_gain_margin = Some(Worst { value: v, at: label.clone() });
            }
        }
        if let Some(v) = mg.gain_crossovers.iter().map(|c| c.phase_margin_deg.abs()).reduce(f64::min) {
            if out.worst_phase_margin.as_ref().is_none_or(|w| v < w.value) {
                out.worst_phase_margin = Some(Worst { value: v, at: label.clone() });
            }
        }
        let f = crate::render::spec_failures(mg, self.gm, self.pm);
        if !f.is_empty() {
            // Every point with its failures; the headroom's entry comes last.
            out.pass = false;
            out.failing.push((label, f));
        }
        Ok(())
    }
}

/// Offsets in {−1, 0, 1}ⁿ (without the origin) for a point of `n` axes.
fn neighbours(n: usize) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new()];
    for _ in 0..n {
        out = out.into_iter().flat_map(|v| [-1.0, 0.0, 1.0].map(|o| [v.clone(), vec![o]].concat())).collect();
    }
    out.retain(|v| v.iter().any(|&o| o != 0.0));
    out
}

/// Grid points per axis of the check (as the design's final certification).
pub const GRID_POINTS: usize = 12;

impl ExportModel {
    /// Check the law as [`ExportModel::numeric`] rounds it over the box of
    /// `result` ([`check`]) into [`ExportModel::rounding`]; no law, no check.
    pub fn check_rounding(&mut self, result: &ResultFile) -> Result<(), ExportError> {
        use crate::law::Numeric;
        let Some(law) = &self.law else { return Ok(()) };
        let (rounded, fixed) = match self.numeric {
            Numeric::F32 => (law.rounded::<f32>(), None),
            Numeric::F64 => (law.clone(), None),
            Numeric::Q15 | Numeric::Q31 => {
                let word = if self.numeric == Numeric::Q15 { Word::Q15 } else { Word::Q31 };
                let f = FixedLaw::new(law, word)
                    .map_err(|e| ExportError::Result(format!("{}: {e}", self.numeric.name())))?;
                (f.as_law(), Some(f))
            }
        };
        let mut c = check(self, &rounded, result, GRID_POINTS)?;
        if let Some(f) = &fixed {
            let (h, dev) = headroom_runs(f, result)
                .map_err(|e| ExportError::Result(format!("{}: {e}", self.numeric.name())))?;
            c.headroom = h;
            c.deviation = Some(dev.clone());
            c.worst_sensitivity = f
                .parts
                .iter()
                .filter_map(|p| p.cascade.worst_sensitivity().map(|w| (p.part.id.to_string(), w)))
                .max_by(|a, b| a.1.max_rel_change.total_cmp(&b.1.max_rel_change));
            if let Some(h) = c.headroom.iter().find(|h| h.overflows > 0) {
                c.pass = false;
                c.failing.push((
                    h.run.clone(),
                    vec![format!("{} overflows of {} in {}", h.overflows, h.part, self.numeric.name())],
                ));
            }
            if dev.0 > MAX_DEVIATION_FRACTION {
                c.pass = false;
                c.failing.push((
                    dev.1.clone(),
                    vec![format!(
                        "the link angle departs from the f64 law's by {:.3} % of the run (the signals' quantization; at most {} %)",
                        100.0 * dev.0,
                        100.0 * MAX_DEVIATION_FRACTION
                    )],
                ));
            }
        }
        self.rounding = Some(c);
        Ok(())
    }
}

/// The smallest significand (bits, 11 … 53) whose rounding of `law`
/// passes [`check`] over the box of `result` (None: not even 53), by
/// bisection between a failing and a passing length.
pub fn smallest_significand(
    m: &ExportModel,
    law: &ImplementedLaw,
    result: &ResultFile,
) -> Result<Option<u32>, ExportError> {
    let passes = |bits: u32| -> Result<bool, ExportError> {
        Ok(check(m, &law.rounded_to_significand(bits), result, GRID_POINTS)?.pass)
    };
    smallest_passing(11, 53, passes)
}

/// The smallest length in `lo..=hi` that `passes` (None: not even `hi`),
/// by bisection (the check is taken as monotone in the length).
fn smallest_passing(
    lo: u32,
    hi: u32,
    passes: impl Fn(u32) -> Result<bool, ExportError>,
) -> Result<Option<u32>, ExportError> {
    if !passes(hi)? {
        return Ok(None);
    }
    if passes(lo)? {
        return Ok(Some(lo));
    }
    let (mut lo, mut hi) = (lo, hi);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if passes(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(hi))
}

/// The fixed-point law on the nonlinear arm of `result` at the corners of
/// its (k, M) box: the largest step the design file lists
/// (`[requirements.nonlinear]`, else 1 rad) and, when the law holds one,
/// its move — 10 s each (a move: its duration and 5 s, at least 10 s); per
/// part the largest stage signal and the overflows. Not an arm: no runs.
pub fn headroom(f: &FixedLaw, result: &ResultFile) -> Result<Vec<PartHeadroom>, String> {
    Ok(headroom_runs(f, result)?.0)
}

/// The largest departure of the fixed-point law's link angle from the
/// float law's (f64, the same runs) as a fraction of the run's size: the
/// signals' quantization, which the coefficients' check does not see.
pub const MAX_DEVIATION_FRACTION: f64 = 0.005;

/// [`headroom`] and the largest |qa(fixed) − qa(f64)| / run size with its run.
pub fn headroom_runs(
    f: &FixedLaw,
    result: &ResultFile,
) -> Result<(Vec<PartHeadroom>, (f64, String)), String> {
    let design::model_set::PlantSpec::FlexibleJoint(base) = &result.plant else {
        return Ok((Vec::new(), (0.0, String::new())));
    };
    let mut deviation = (0.0, String::new());
    let bx = result.uncertainty_box().map_err(|e| e.to_string())?;
    let (kr, mr) = design::moves::box_ranges(base, bx.as_ref());
    let step = result
        .requirements
        .nonlinear
        .as_ref()
        .and_then(|n| n.steps_rad.iter().copied().reduce(|a, b| if b.abs() > a.abs() { b } else { a }))
        .unwrap_or(1.0);
    let ts = f.base.ts_s;
    let span = f.base.motion.as_ref().map_or(10.0, |p| (p.trajectory.duration_s + 5.0).max(10.0));
    let samples = (span / ts).ceil() as usize;
    let mut out: Vec<PartHeadroom> = f
        .parts
        .iter()
        .map(|p| PartHeadroom {
            part: p.part.id.into(),
            peak_fraction: 0.0,
            overflows: 0,
            run: String::new(),
        })
        .collect();
    for k in [kr.0, kr.1] {
        for m in [mr.0, mr.1] {
            let arm = plant::FlexibleJoint { k_nm_per_rad: k, mass_kg: m, ..base.clone() };
            let mut runs = vec![(
                format!("step of {} rad at k={} M={}", plant::fmt_g(step), plant::fmt_g(k), plant::fmt_g(m)),
                false,
            )];
            if f.base.motion.is_some() {
                runs.push((format!("move at k={} M={}", plant::fmt_g(k), plant::fmt_g(m)), true));
            }
            for (label, is_move) in runs {
                let what = match (is_move, &f.base.motion) {
                    (true, Some(p)) => crate::sil::Run::Move { from_rad: p.trajectory.from_rad },
                    _ => crate::sil::Run::Step(step),
                };
                let mut run = FixedLawRun::new(f).map_err(|e| e.to_string())?;
                let (fixed_run, _) =
                    crate::sil::run(&mut run, &arm, what, ts, samples).map_err(|e| e.to_string())?;
                // The same run with the f64 law.
                let mut fl = crate::law::LawRun::<f64>::new(&f.base);
                let (reference, _) =
                    crate::sil::run(&mut fl, &arm, what, ts, samples).map_err(|e| e.to_string())?;
                let size = match (is_move, &f.base.motion) {
                    (true, Some(p)) => (p.trajectory.to_rad - p.trajectory.from_rad).abs(),
                    _ => step.abs(),
                };
                let d = fixed_run
                    .link_angle_rad
                    .iter()
                    .zip(&reference.link_angle_rad)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
                    / size;
                if d > deviation.0 {
                    deviation = (d, label.clone());
                }
                for (h, (_, peaks, overflows)) in out.iter_mut().zip(run.headroom()) {
                    let frac =
                        peaks.iter().copied().max().unwrap_or(0) as f64 / (f.word.max_int() + 1) as f64;
                    h.overflows += overflows;
                    if frac > h.peak_fraction {
                        h.peak_fraction = frac;
                        h.run = label.clone();
                    }
                }
            }
        }
    }
    Ok((out, deviation))
}

/// The smallest word (bits, 8 … 32) whose fixed-point law passes the
/// check and the headroom runs (None: not even 32), by bisection.
pub fn smallest_word(
    m: &ExportModel,
    law: &ImplementedLaw,
    result: &ResultFile,
) -> Result<Option<u32>, ExportError> {
    let passes = |bits: u32| -> Result<bool, ExportError> {
        let Ok(word) = Word::with_bits(bits) else { return Ok(false) };
        let Ok(f) = FixedLaw::new(law, word) else { return Ok(false) };
        if !check(m, &f.as_law(), result, GRID_POINTS)?.pass {
            return Ok(false);
        }
        let (h, dev) = headroom_runs(&f, result).map_err(ExportError::Result)?;
        Ok(h.iter().all(|h| h.overflows == 0) && dev.0 <= MAX_DEVIATION_FRACTION)
    };
    smallest_passing(8, 32, passes)
}

/// How much fails, in words: "at 12 of 254 points of the box" and/or
/// "with 3 overflows in the headroom runs".
pub fn failing_count(c: &RoundingCheck) -> String {
    let overflows: u64 = c.headroom.iter().map(|h| h.overflows).sum();
    let deviates = c.deviation.as_ref().is_some_and(|d| d.0 > MAX_DEVIATION_FRACTION);
    let points = c.failing.len() - usize::from(overflows > 0) - usize::from(deviates);
    let mut parts = Vec::new();
    if points > 0 {
        parts.push(format!("at {points} of {} points of the box", c.points));
    }
    if overflows > 0 {
        parts.push(format!("with {overflows} overflows in the headroom runs"));
    }
    if deviates {
        parts.push("with the signals' quantization moving the arm".to_string());
    }
    parts.join(" and ")
}

/// One line on the check, for headers and the terminal.
pub fn summary(c: &RoundingCheck, gm_db: f64, pm_deg: f64) -> String {
    let w = |x: &Option<Worst>, unit: &str| {
        x.as_ref().map_or("none".to_string(), |w| format!("{} {unit} at {}", plant::fmt_g(w.value), w.at))
    };
    format!(
        "checked after rounding ({} coefficients, as exported) over the box, {} points: worst |GM| {}, worst |PM| {}: {}",
        c.numeric,
        c.points,
        w(&c.worst_gain_margin, "dB"),
        w(&c.worst_phase_margin, "°"),
        if c.pass {
            let head = c
                .headroom
                .iter()
                .map(|h| format!("{} {:.0} %", h.part, 100.0 * h.peak_fraction))
                .collect::<Vec<_>>()
                .join(", ");
            format!(
                "meets GM ≥ {} dB, PM ≥ {}° everywhere{}",
                plant::fmt_g(gm_db),
                plant::fmt_g(pm_deg),
                if head.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; largest signal of each part (of full scale): {head}, no overflow; link angle within {:.3} % of the f64 law's{}",
                        100.0 * c.deviation.as_ref().map_or(0.0, |d| d.0),
                        c.worst_sensitivity.as_ref().map_or(String::new(), |(p, w)| format!(
                            "; most sensitive coefficient: {p} stage {} {}, one LSB moves the response by {:.2e}",
                            w.section, w.coefficient, w.max_rel_change
                        ))
                    )
                }
            )
        } else {
            format!(
                "FAILS {}, e.g. {}: {}",
                failing_count(c),
                c.failing[0].0,
                c.failing[0].1.join("; ")
            )
        }
    )
}
