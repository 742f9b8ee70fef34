//! What each report plot shows, computed from the comparison, the loops and
//! the nonlinear runs: Bode, closed-loop steps (transient and tail), Nyquist
//! with the forbidden regions of the specification, pole-zero map with a zoom
//! on every lightly damped pole, nonlinear arm.
//!
//! A result may hold thousands of models; the plots show at most
//! [`MAX_SHOWN_MODELS`] of them, chosen by [`shown_models`] (the worst on each
//! headline quantity, then evenly spread), so their size stays bounded.

use crate::arm::ArmRun;
use crate::compare::{Comparison, LoopSummary};
use crate::figure::{
    model_color, model_dash, Axis, Dash, Figure, Item, LegendAt, Panel, Rgb, Shape, BLACK, GREY, RED,
};
use plant::auto_grid;
use plant::{Complex64, PlantError, TransferFunction};

/// The transfer functions of one model: plant `G` and loop `L = C·G`.
#[derive(Debug, Clone)]
pub struct ModelLoops {
    /// Model label.
    pub label: String,
    /// Index of the model in the comparison (and the result file).
    pub index: usize,
    /// The plant.
    pub g: TransferFunction,
    /// The compensated loop, broken at the plant input (`C·G`; with several
    /// channels `Σᵢ Cᵢ·Gᵢ`).
    pub l: TransferFunction,
    /// The closed loop's reference path `y/r` (`L/(1 + L)` for one channel
    /// on the error).
    pub reference: TransferFunction,
    /// Each channel's own loop `Cᵢ·Gᵢ` with its signal's name, when the
    /// controller has several (the Bode figure draws them).
    pub channels: Vec<(String, TransferFunction)>,
    /// The plant with its disturbance path.
    pub member: design::family::PlantMember,
}

/// What the plant's input and output are, for axis labels and titles.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// Output axis label with unit, e.g. "link angle qa (rad)".
    pub output: String,
    /// Input axis label with unit, e.g. "motor torque τ (N·m)".
    pub input: String,
    /// Unit of the output, e.g. "rad" ("" when the plant has no declared unit).
    pub output_unit: String,
}

impl Signals {
    /// The flexible-joint arm: link angle out, motor torque in.
    pub fn arm() -> Signals {
        Signals {
            output: "link angle qa (rad)".into(),
            input: "motor torque τ (N·m)".into(),
            output_unit: "rad".into(),
        }
    }

    /// A plant given by num/den: no physical meaning or unit is known.
    pub fn generic() -> Signals {
        Signals {
            output: "plant output y (plant units)".into(),
            input: "plant input u (plant units)".into(),
            output_unit: String::new(),
        }
    }
}

/// Largest number of models drawn in one plot.
pub const MAX_SHOWN_MODELS: usize = 8;

const THIN: u32 = 1;
const BOLD: u32 = 2;

fn line(label: Option<String>, points: Vec<(f64, f64)>, color: Rgb, dash: Dash, width: u32) -> Item {
    Item::Line { label, points, color, dash, width }
}

/// Before-curve colour: grey for one model, the model colour otherwise.
fn before_color(i: usize, n: usize) -> Rgb {
    if n == 1 {
        GREY
    } else {
        model_color(i)
    }
}

/// `[lo, hi]` of the finite values, padded by `pad` of the span.
fn finite_range<'a>(vals: impl IntoIterator<Item = &'a f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in vals {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(1e-9 * hi.abs().max(1.0));
    (lo - pad * span, hi + pad * span)
}

/// The `q`-quantile of the finite values (0 ≤ q ≤ 1).
fn quantile(vals: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = vals.iter().cloned().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn fmt(v: f64, digits: usize) -> String {
    crate::table::fmt_sig(v, digits)
}

fn opt_fmt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| fmt(x, digits)).unwrap_or_else(|| "none".into())
}

/// The models drawn in the plots: all when there are at most `max`;
/// otherwise the worst model on each headline quantity (smallest gain
/// margin, smallest |phase margin|, longest settling time, least damped
/// closed-loop pole), then models evenly spread over the rest, in file order.
pub fn shown_models(cmp: &Comparison, max: usize) -> Vec<usize> {
    let n = cmp.models.len();
    if n <= max {
        return (0..n).collect();
    }
    let key = |f: &dyn Fn(&LoopSummary) -> Option<f64>| -> Option<usize> {
        (0..n)
            .filter_map(|i| f(&cmp.models[i].after).filter(|v| v.is_finite()).map(|v| (i, v)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    let mut pick: Vec<usize> = Vec::new();
    let worst = [
        key(&|s| s.gain_margin_db),
        key(&|s| s.phase_margin_deg.map(f64::abs)),
        key(&|s| Some(-s.settling_time_s.unwrap_or(f64::INFINITY).min(1e300))),
        key(&|s| s.mode_damping.iter().map(|m| m.damping_ratio).reduce(f64::min)),
    ];
    for i in worst.into_iter().flatten() {
        if !pick.contains(&i) && pick.len() < max {
            pick.push(i);
        }
    }
    let mut j = 0;
    while pick.len() < max && j < max * 4 {
        let i = (j * (n - 1)) / (max * 4 - 1).max(1);
        if !pick.contains(&i) {
            pick.push(i);
        }
        j += 1;
    }
    pick.sort_unstable();
    pick
}

/// The positions in `loops` in drawing order: decreasing balanced disk
/// margin α of the compensated loop (a loop without one last, ties in file
/// order), so that the least robust model is drawn last, on top of the
/// others, and listed last in the legend.
pub fn worst_last(cmp: &Comparison, loops: &[ModelLoops]) -> Vec<usize> {
    let alpha = |i: usize| cmp.models[loops[i].index].after.disk_alpha.filter(|a| a.is_finite());
    let mut order: Vec<usize> = (0..loops.len()).collect();
    order.sort_by(|&a, &b| match (alpha(a), alpha(b)) {
        (Some(x), Some(y)) => y.total_cmp(&x),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    order
}

mod bode;
mod channels;
mod nonlinear;
mod nyquist;
mod planned_move;
mod pole_zero;
mod step;
#[cfg(test)]
mod tests;

pub use bode::{bode, branch_phase_deg};
pub use channels::channels;
pub use nonlinear::nonlinear;
pub use nyquist::{compress, curve_encirclements, encirclement_text, nyquist};
pub use planned_move::{planned_move, MoveCurves};
pub use pole_zero::{pole_zero, MAX_POLE_ZERO_ZOOMS};
pub use step::{horizon_s, step, tail_horizon_s};
