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
    /// No point fails.
    pub pass: bool,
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
        let Some(law) = &self.law else { return Ok(()) };
        let rounded = match self.numeric {
            crate::law::Numeric::F32 => law.rounded::<f32>(),
            _ => law.clone(),
        };
        self.rounding = Some(check(self, &rounded, result, GRID_POINTS)?);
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
    if !passes(53)? {
        return Ok(None);
    }
    let (mut lo, mut hi) = (11u32, 53u32);
    if passes(lo)? {
        return Ok(Some(lo));
    }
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
            format!("meets GM ≥ {} dB, PM ≥ {}° everywhere", plant::fmt_g(gm_db), plant::fmt_g(pm_deg))
        } else {
            format!(
                "FAILS at {} point(s), e.g. {}: {}",
                c.failing.len(),
                c.failing[0].0,
                c.failing[0].1.join("; ")
            )
        }
    )
}
