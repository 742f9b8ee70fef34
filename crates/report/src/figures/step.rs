//! Closed-loop step responses: the transient (plant alone vs compensated)
//! and the tail, with the horizons they are drawn over.

use super::*;

/// Time span for the transient plots: 1.5 × the slowest compensated settling
/// time of the shown models, within [1 s, 60 s]; 10 s when none settles.
pub fn horizon_s(cmp: &Comparison) -> f64 {
    let ts: Vec<f64> = cmp.models.iter().filter_map(|m| m.after.settling_time_s).collect();
    if ts.is_empty() {
        return 10.0;
    }
    (1.5 * ts.iter().cloned().fold(0.0, f64::max)).clamp(1.0, 60.0)
}

/// Time span of the tail plots: five time constants 1/|Re p| of the slowest
/// decaying closed-loop pole that shows in the step response (its residue
/// N(p)/(p·D′(p)) of T(s)/s at least 1e-3 of the final value; a pole cancelled
/// by a zero does not set the horizon), at least the transient span and at
/// most 600 s (20 × the transient span when a pole does not decay).
pub fn tail_horizon_s(cmp: &Comparison, loops: &[ModelLoops], transient_s: f64) -> f64 {
    let mut slow = f64::INFINITY;
    let mut undecaying = false;
    for ml in loops {
        let t = ml.reference.clone();
        let (n, d) = (t.num(), t.den());
        let yf = (n.constant_term() / d.constant_term()).abs();
        let yf = if yf.is_finite() && yf > 0.0 { yf } else { 1.0 };
        for p in &cmp.models[ml.index].after.closed_loop_poles {
            if p.re >= 0.0 {
                undecaying = true;
                continue;
            }
            let (_, dd) = d.eval_with_derivative(*p);
            let r = n.eval(*p) / (p * dd);
            let shows = !r.norm().is_finite() || r.norm() >= 1e-3 * yf;
            if shows {
                slow = slow.min(-p.re);
            }
        }
    }
    let h = if undecaying || !slow.is_finite() { 20.0 * transient_s } else { 5.0 / slow };
    h.clamp(transient_s, 600.0)
}

/// Samples of a response over `horizon` s: 20 per period of the fastest
/// closed-loop oscillation below 200 rad/s, within [2000, 20000].
fn samples(cmp_poles: &[Complex64], horizon: f64) -> usize {
    let w = cmp_poles.iter().map(|p| p.im.abs()).filter(|w| *w < 200.0).fold(1.0f64, f64::max);
    ((horizon * w / std::f64::consts::TAU * 20.0) as usize).clamp(2000, 20000)
}

/// Closed-loop unit-step responses, one row per shown model: the transient
/// (plant alone under unity feedback vs the compensated loop) and the tail
/// (the compensated loop's deviation from its final value, up to five time
/// constants of its slowest closed-loop pole).
pub fn step(
    cmp: &Comparison,
    loops: &[ModelLoops],
    horizon: f64,
    tail: f64,
    sig: &Signals,
) -> Result<Figure, PlantError> {
    let mut panels = Vec::new();
    let unit = if sig.output_unit.is_empty() { String::new() } else { format!(" {}", sig.output_unit) };
    for (i, ml) in loops.iter().enumerate() {
        let mc = &cmp.models[ml.index];
        let tb = ml.g.unity_feedback()?;
        let ta = ml.reference.clone();
        let rb = crate::compare::bounded_step_response(&tb, horizon, 4000)?;
        let ra = crate::compare::bounded_step_response(
            &ta,
            horizon,
            samples(&mc.after.closed_loop_poles, horizon),
        )?;
        let (mut lo, mut hi) =
            finite_range(rb.output.iter().chain(&ra.output).chain([0.0, 1.0].iter()), 0.06);
        lo = lo.min(-0.05);
        hi = hi.max(1.1);
        let pts = |r: &plant::TimeResponse| r.time_s.iter().cloned().zip(r.output.iter().cloned()).collect();
        let mut items = vec![line(
            Some(format!("reference r = 1{unit}")),
            vec![(0.0, 1.0), (horizon, 1.0)],
            BLACK,
            Dash::Dotted,
            THIN,
        )];
        if let Some(yf) = mc.after.final_value {
            for (j, b) in [0.98, 1.02].into_iter().enumerate() {
                items.push(line(
                    if j == 0 { Some("±2 % settling band".into()) } else { None },
                    vec![(0.0, b * yf), (horizon, b * yf)],
                    model_color(i),
                    Dash::Dashed,
                    THIN,
                ));
            }
        }
        items.push(line(
            Some(format!("before: G alone, unity feedback ({})", mc.before.stability)),
            pts(&rb),
            GREY,
            Dash::Solid,
            THIN,
        ));
        items.push(line(
            Some(format!("after: with C ({}, ts = {})", mc.after.stability, settle_text(&mc.after))),
            pts(&ra),
            model_color(i),
            Dash::Solid,
            BOLD,
        ));
        panels.push(Panel {
            title: format!("closed-loop step, {}", ml.label),
            x: Axis::linear("time t (s)", 0.0, horizon),
            y: Axis::linear(sig.output.clone(), lo, hi),
            items,
            legend: Some(LegendAt::Below),
        });
        // The tail: deviation from the final value.
        let rt =
            crate::compare::bounded_step_response(&ta, tail, samples(&mc.after.closed_loop_poles, tail))?;
        let yf = mc.after.final_value.unwrap_or(1.0);
        let dev: Vec<(f64, f64)> = rt.time_s.iter().cloned().zip(rt.output.iter().map(|y| y - yf)).collect();
        let late: Vec<f64> = dev.iter().filter(|p| p.0 >= horizon).map(|p| p.1.abs()).collect();
        let amp = late.iter().cloned().fold(0.0f64, f64::max).max(0.03 * yf.abs()).min(1e3);
        let band = 0.02 * yf.abs();
        let mut ti = vec![
            line(
                Some("±2 % of the final value".into()),
                vec![(0.0, band), (tail, band)],
                model_color(i),
                Dash::Dashed,
                THIN,
            ),
            line(None, vec![(0.0, -band), (tail, -band)], model_color(i), Dash::Dashed, THIN),
            line(None, vec![(0.0, 0.0), (tail, 0.0)], BLACK, Dash::Dotted, THIN),
        ];
        ti.push(line(Some("after: y − y_final".into()), dev, model_color(i), Dash::Solid, THIN + 1));
        panels.push(Panel {
            title: format!("tail, {} (5 time constants of its slowest visible closed-loop pole)", ml.label),
            x: Axis::linear("time t (s)", 0.0, tail),
            y: Axis::linear(
                format!(
                    "deviation y − y_final{}",
                    if unit.is_empty() { String::new() } else { format!(" ({})", sig.output_unit) }
                ),
                -1.2 * amp,
                1.2 * amp,
            ),
            items: ti,
            legend: Some(LegendAt::Below),
        });
    }
    let rows = loops.len().max(1);
    Ok(Figure {
        name: "step".into(),
        title: format!("Closed-loop step response, reference step of 1{unit}: before vs after"),
        caption: format!(
            "Left: the {} for a unit step of the reference under negative unity feedback. Grey: the plant alone \
             (an undamped plant never settles: its closed loop has undamped poles). Coloured: with the \
             compensator; dashed lines are the 2 % settling band. Right: the tail of the compensated response, \
             its deviation from the final value over five time constants of the slowest closed-loop pole that shows in it ({} s), \
             where slowly decaying ringing shows.",
            sig.output, fmt(tail, 3)
        ),
        width: 1500,
        height: (380 * rows as u32 + 60).max(640),
        rows,
        cols: 2,
        panels,
    })
}

fn settle_text(s: &LoopSummary) -> String {
    match s.settling_time_s {
        Some(t) => format!("{} s", fmt(t, 3)),
        None => "∞".into(),
    }
}
