//! Figures of the design over its uncertainty box: heat maps over the two
//! continuous parameters (the worst normalized distance to any requirement's
//! bound, the reference settling time, the load-disturbance settling time),
//! each with its worst point marked, and the load-disturbance responses of
//! the models shown beside their reference steps. Every value is recomputed
//! from the controller with the design crate's acceptance rule
//! ([`design::evaluate::acceptance`]), every metric computed.

use crate::error::ReportError;
use crate::figure::{Axis, Figure, Item, LegendAt, Panel, Rgb, Shape, BLACK, RED};
use crate::figures::ModelLoops;
use design::controller::Controller;
use design::evaluate::ModelEvaluation;
use design::model_set::{Param, ParamPoint};
use design::result_file::ResultFile;
use design::spec::{DisturbanceBand, DisturbanceSignal};

use rayon::prelude::*;

/// Grid values per continuous dimension of the heat maps.
pub const HEAT_GRID: usize = 15;

/// One evaluated cell.
struct Cell {
    x: f64,
    y: f64,
    ev: Option<ModelEvaluation>,
}

/// The heat maps of a result whose box has exactly two continuous
/// dimensions (None otherwise).
pub fn heat_maps(result: &ResultFile, c: &Controller) -> Result<Option<Figure>, ReportError> {
    let Some(bx) = result.uncertainty_box()? else { return Ok(None) };
    let dims: Vec<_> = bx.dims.iter().filter(|d| d.interval.from < d.interval.to).copied().collect();
    if dims.len() != 2 || !bx.lists.is_empty() {
        return Ok(None);
    }
    let (dx, dy) = (dims[0], dims[1]);
    let xs = dx.interval.grid(HEAT_GRID);
    let ys = dy.interval.grid(HEAT_GRID);
    let req = &result.requirements;
    let arm = matches!(result.plant, design::model_set::PlantSpec::FlexibleJoint(_));
    let points: Vec<(f64, f64)> = xs.iter().flat_map(|&x| ys.iter().map(move |&y| (x, y))).collect();
    let cells: Vec<Cell> = points
        .par_iter()
        .map(|&(x, y)| {
            let pt = ParamPoint { values: vec![(dx.param, x), (dy.param, y)] };
            let ev = bx
                .model_at(&pt)
                .ok()
                .and_then(|m| design::evaluate::acceptance_member(c, &m.member, req, result.objective).ok());
            Cell { x, y, ev }
        })
        .collect();
    let hx = 0.5 * (xs[1] - xs[0]);
    let hy = 0.5 * (ys[1] - ys[0]);
    let label = |p: Param| match p {
        Param::K => "joint stiffness k (N·m/rad)".to_string(),
        Param::Mass => "link mass M (kg)".to_string(),
        Param::Angle => "operating angle q0 (rad)".to_string(),
        Param::Length => "length l (m)".to_string(),
        Param::LinkDamping => "link damping (N·m·s/rad)".to_string(),
        Param::MotorDamping => "motor damping (N·m·s/rad)".to_string(),
        Param::Named(n) => format!("parameter {n}"),
    };
    // Slack: minus the largest signed normalized distance to a bound over the
    // graded requirements (> 0: they all hold). Stability and zero
    // steady-state error are pass/fail (their failures are the red crosses).
    let slack = |e: &ModelEvaluation| {
        -e.checks
            .iter()
            .filter(|c| {
                !matches!(c.requirement, "closed_loop_stable" | "sampled_stable" | "zero_steady_state_error")
            })
            .map(|c| c.margin)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let panel = |title: &str,
                 value: &dyn Fn(&ModelEvaluation) -> Option<f64>,
                 worst_is_max: bool,
                 unit: &str,
                 bar_label: &str| {
        let vals: Vec<Option<f64>> =
            cells.iter().map(|c| c.ev.as_ref().and_then(value).filter(|v| v.is_finite())).collect();
        let finite: Vec<f64> = vals.iter().flatten().copied().collect();
        let (lo, hi) =
            finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let mut items = Vec::new();
        for (cell, v) in cells.iter().zip(&vals) {
            let color = match v {
                Some(v) => ramp(if hi > lo { (v - lo) / (hi - lo) } else { 0.5 }, worst_is_max),
                None => Rgb(60, 60, 60),
            };
            items.push(Item::Area {
                label: None,
                points: vec![
                    (cell.x - hx, cell.y - hy),
                    (cell.x + hx, cell.y - hy),
                    (cell.x + hx, cell.y + hy),
                    (cell.x - hx, cell.y + hy),
                ],
                color,
                opacity: 1.0,
            });
        }
        // Failing cells (any requirement) get a red cross.
        let failing: Vec<(f64, f64)> =
            cells.iter().filter(|c| c.ev.as_ref().is_none_or(|e| !e.pass)).map(|c| (c.x, c.y)).collect();
        if !failing.is_empty() {
            items.push(Item::Points {
                label: Some(format!("fails a requirement ({} cells)", failing.len())),
                points: failing,
                color: RED,
                shape: Shape::Cross,
                size: 6,
            });
        }
        let worst = cells.iter().zip(&vals).filter_map(|(c, v)| v.map(|v| (c, v))).max_by(|a, b| {
            if worst_is_max {
                a.1.total_cmp(&b.1)
            } else {
                b.1.total_cmp(&a.1)
            }
        });
        if let Some((cell, v)) = worst {
            items.push(Item::Points {
                label: Some(format!(
                    "worst {} {unit} at ({}, {})",
                    crate::table::fmt_sig(v, 4),
                    crate::table::fmt_sig(cell.x, 4),
                    crate::table::fmt_sig(cell.y, 4)
                )),
                points: vec![(cell.x, cell.y)],
                color: BLACK,
                shape: Shape::Circle,
                size: 9,
            });
        }
        // The colour bar: the ramp from the smallest to the largest value.
        if lo <= hi {
            items.push(Item::ColorBar {
                label: bar_label.to_string(),
                lo,
                hi,
                stops: (0..=16).map(|j| ramp(j as f64 / 16.0, worst_is_max)).collect(),
            });
        }
        Panel {
            title: title.to_string(),
            x: Axis::linear(label(dx.param), dx.interval.from - hx, dx.interval.to + hx),
            y: Axis::linear(label(dy.param), dy.interval.from - hy, dy.interval.to + hy),
            items,
            legend: Some(LegendAt::Below),
        }
    };
    let panels = vec![
        panel(
            "smallest normalized slack to a bound (< 0: fails)",
            &|e| Some(slack(e)),
            false,
            "",
            "normalized slack (dimensionless)",
        ),
        panel("reference 2 % settling time", &|e| e.settling_time_s, true, "s", "settling time (s)"),
        panel(
            if arm { "load-disturbance settling time" } else { "disturbance settling time" },
            &|e| e.disturbance_settling_s,
            true,
            "s",
            "disturbance settling time (s)",
        ),
    ];
    Ok(Some(Figure {
        name: "box".into(),
        title: "The design over its uncertainty box".into(),
        caption: format!(
            "Every requirement recomputed on a {HEAT_GRID} × {HEAT_GRID} grid over the box ({} × {}): the \
             smallest normalized distance of any requirement to its bound (negative where one fails, red \
             crosses), the closed-loop reference 2 % settling time and the settling time of the {} \
             {} ({}). Darker is worse (the colour bar beside each map gives \
             the values); the worst cell is circled; dark grey: a cell whose value could not be computed.",
            label(dx.param),
            label(dy.param),
            if arm { "link angle" } else { "output" },
            match (req.disturbance_signal, arm) {
                (DisturbanceSignal::Step, true) => "after a load-torque step",
                (DisturbanceSignal::Impulse, true) => "after a unit load-torque impulse",
                (DisturbanceSignal::Step, false) => "after a unit step of the disturbance",
                (DisturbanceSignal::Impulse, false) => "after a unit impulse of the disturbance",
            },
            match req.disturbance_band() {
                DisturbanceBand::PercentOfPeak(p) =>
                    format!("to {} % of its peak", crate::table::fmt_sig(p, 3)),
                DisturbanceBand::Absolute(b) => format!(
                    "to ±{}{} of its final value",
                    crate::table::fmt_sig(b, 3),
                    if arm { " rad" } else { "" }
                ),
            }
        ),
        width: 1800,
        height: 560,
        rows: 1,
        cols: 3,
        panels,
    }))
}

/// The load-disturbance response y = G/(1 + C·G) to a unit torque step (or
/// impulse, `signal`), for the models shown, over `horizon_s` (long enough
/// to see the ringing),
/// drawn in the order `order` of positions in `loops`
/// ([`crate::figures::worst_last`]: the least robust last, on top; the
/// positions it misses first), each with its own dash pattern.
pub fn disturbance(
    c: &Controller,
    loops: &[ModelLoops],
    order: &[usize],
    horizon_s: f64,
    req: &design::spec::Requirements,
    arm: bool,
) -> Result<Figure, ReportError> {
    let signal = req.disturbance_signal;
    // The final value of each response (0 after an impulse; (y/d)(0) after
    // a step), to draw an absolute band only where it is about 0.
    let mut final_values = Vec::new();
    let mut items = Vec::new();
    let (mut lo, mut hi) = (0.0_f64, 0.0_f64);
    let mut seq: Vec<usize> = (0..loops.len()).filter(|i| !order.contains(i)).collect();
    seq.extend(order.iter().cloned().filter(|&i| i < loops.len()));
    for (rank, m) in seq.into_iter().map(|i| &loops[i]).enumerate() {
        let gd = c.closed_loop_of(&m.member, m.l.clone())?.disturbance;
        let gd = design::evaluate::disturbance_response(&gd, signal, "y/d")?;
        final_values.push(match signal {
            DisturbanceSignal::Impulse => 0.0,
            DisturbanceSignal::Step => gd.eval(plant::Complex64::new(0.0, 0.0)).re,
        });
        let r = crate::compare::bounded_step_response(&gd, horizon_s, 3000)?;
        let pts: Vec<(f64, f64)> = r.time_s.iter().copied().zip(r.output.iter().copied()).collect();
        for &(_, y) in &pts {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        items.push(Item::Line {
            label: Some(m.label.clone()),
            points: pts,
            color: crate::figure::model_color(m.index),
            dash: crate::figure::model_dash(rank),
            width: 2,
        });
    }
    // An absolute settling band is drawn when every final value is 0 (an
    // impulse response, or a step response under integral action).
    let mut band_note = String::new();
    let about_zero = |b: f64| final_values.iter().all(|v| v.abs() <= 1e-9 * b);
    let band = match req.disturbance_band() {
        DisturbanceBand::Absolute(b) => Some(b),
        DisturbanceBand::PercentOfPeak(_) => None,
    };
    if let Some(b) = band.filter(|&b| !about_zero(b)) {
        band_note = format!(
            " The settling band ±{} lies about each response's own final value (not drawn: they differ).",
            crate::table::fmt_sig(b, 3)
        );
    }
    if let Some(b) = band.filter(|&b| about_zero(b)) {
        for y in [b, -b] {
            items.insert(
                0,
                Item::Line {
                    label: (y > 0.0).then(|| format!("band ±{}", crate::table::fmt_sig(b, 3))),
                    points: vec![(0.0, y), (horizon_s, y)],
                    color: RED,
                    dash: crate::figure::model_dash(1),
                    width: 1,
                },
            );
        }
        lo = lo.min(-b);
        hi = hi.max(b);
        band_note = format!(" The red dashed lines are the settling band ±{}.", crate::table::fmt_sig(b, 3));
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    let (title, what, per, panel, y_label) = match (signal, arm) {
        (DisturbanceSignal::Step, true) => (
            "Load-torque disturbance: link angle after a 1 N·m step at the motor".to_string(),
            "a unit step of torque at the plant input",
            "N·m",
            "link angle per N·m of load torque".to_string(),
            "link angle qa (rad per N·m)".to_string(),
        ),
        (DisturbanceSignal::Impulse, true) => (
            "Load-torque disturbance: link angle after a 1 N·m·s impulse at the motor".to_string(),
            "a unit impulse of torque at the plant input",
            "N·m·s",
            "link angle per N·m·s of load torque".to_string(),
            "link angle qa (rad per N·m·s)".to_string(),
        ),
        (s, false) => (
            format!("Disturbance: the output after a unit {} of the disturbance", s.name()),
            if s == DisturbanceSignal::Step {
                "a unit step of the disturbance d"
            } else {
                "a unit impulse of the disturbance d"
            },
            "unit of d",
            format!("output y after a unit {} of d", s.name()),
            "output y (per unit of d)".to_string(),
        ),
    };
    Ok(Figure {
        name: "disturbance".into(),
        title,
        caption: format!(
            "The {} y = Gd/(1 + C·G) after {what}, linear model, over {} s: how far a disturbance \
             pushes it and how long it rings (per {per}). Drawn from the most to the least \
             robust model (balanced disk margin α of the loop; the least robust last, on top, and last in the \
             legend), the first solid and each later one with its own dash pattern, so that responses that \
             coincide all show.{band_note}",
            if arm { "link angle" } else { "output" },
            crate::table::fmt_sig(horizon_s, 3)
        ),
        width: 1100,
        height: 520,
        rows: 1,
        cols: 1,
        panels: vec![Panel {
            title: panel,
            x: Axis::linear("time t (s)", 0.0, horizon_s),
            y: Axis::linear(&y_label, lo - pad, hi + pad),
            items,
            legend: Some(LegendAt::Right),
        }],
    })
}

/// Light (good) to dark (worst): pale yellow to dark purple. `t` ∈ [0, 1]
/// is the position between the smallest and the largest value; when
/// `worst_is_max` is false the scale is reversed.
fn ramp(t: f64, worst_is_max: bool) -> Rgb {
    let t = if worst_is_max { t } else { 1.0 - t }.clamp(0.0, 1.0);
    let (a, b) = ((253.0, 231.0, 160.0), (60.0, 15.0, 100.0));
    let mix = |u: f64, v: f64| (u + (v - u) * t).round() as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
