//! The nonlinear arm beside the linear prediction.

use super::*;

/// The nonlinear arm beside the linear prediction: link angle and motor torque.
/// `order` lists the positions in `runs` in drawing order ([`worst_last`]
/// of their models: the least robust last, on top); positions it misses
/// are drawn first.
pub fn nonlinear(runs: &[ArmRun], horizon: f64, order: &[usize]) -> Figure {
    let n = runs.len();
    let mut qa = Vec::new();
    let mut tau = Vec::new();
    let step = runs.first().map(|r| r.step_rad).unwrap_or(1.0);
    qa.push(line(
        Some(format!("reference r = {} rad", fmt(step, 3))),
        vec![(0.0, step), (horizon, step)],
        BLACK,
        Dash::Dotted,
        THIN,
    ));
    let mut qa_vals = vec![0.0, step];
    let mut tau_vals = vec![0.0];
    let mut limits = Vec::new();
    let mut seq: Vec<usize> = (0..runs.len()).filter(|i| !order.contains(i)).collect();
    seq.extend(order.iter().cloned().filter(|&i| i < runs.len()));
    for (rank, i) in seq.into_iter().enumerate() {
        let r = &runs[i];
        let c = model_color(i);
        let lin_q: Vec<(f64, f64)> = r
            .linear_link_angle
            .time_s
            .iter()
            .cloned()
            .zip(r.linear_link_angle.output.iter().cloned())
            .collect();
        let lin_t: Vec<(f64, f64)> =
            r.linear_torque.time_s.iter().cloned().zip(r.linear_torque.output.iter().cloned()).collect();
        qa_vals.extend(r.linear_link_angle.output.iter());
        tau_vals.extend(r.linear_torque.output.iter());
        let limit_text = match r.torque_limit_nm {
            Some(t) => format!("|τ| ≤ {} N·m", fmt(t, 3)),
            None => "no torque limit".into(),
        };
        let (l_nl, l_lin) = if n == 1 {
            (Some(format!("nonlinear arm (sin qa, {limit_text})")), Some("linear prediction".to_string()))
        } else {
            (Some(format!("{} nonlinear ({limit_text})", r.label)), None)
        };
        if let Some(tr) = &r.nonlinear {
            let q: Vec<(f64, f64)> =
                tr.time_s.iter().cloned().zip(tr.link_angle_rad.iter().cloned()).collect();
            let t: Vec<(f64, f64)> = tr.time_s.iter().cloned().zip(tr.torque_nm.iter().cloned()).collect();
            qa_vals.extend(tr.link_angle_rad.iter());
            tau_vals.extend(tr.torque_nm.iter());
            qa.push(line(l_nl.clone(), q, c, model_dash(rank), BOLD + 1));
            tau.push(line(l_nl, t, c, model_dash(rank), BOLD + 1));
        }
        qa.push(line(l_lin.clone(), lin_q, c, Dash::Dotted, THIN + 1));
        tau.push(line(l_lin, lin_t, c, Dash::Dotted, THIN + 1));
        if let Some(t) = r.torque_limit_nm {
            limits.push(t);
        }
    }
    if n > 1 {
        let dotted = Some("dotted, model colour: linear prediction".to_string());
        qa.push(line(dotted.clone(), vec![], GREY, Dash::Dotted, THIN + 1));
        tau.push(line(dotted, vec![], GREY, Dash::Dotted, THIN + 1));
    }
    limits.sort_by(|a, b| a.total_cmp(b));
    limits.dedup();
    let (tlo, thi) = finite_range(tau_vals.iter(), 0.08);
    for (j, t) in limits.iter().enumerate() {
        let label = if j == 0 { Some(format!("torque limit ±{} N·m", fmt(*t, 3))) } else { None };
        if *t <= 1.5 * thi.abs().max(tlo.abs()) {
            tau.push(line(label.clone(), vec![(0.0, *t), (horizon, *t)], RED, Dash::Dotted, BOLD));
            tau.push(line(None, vec![(0.0, -*t), (horizon, -*t)], RED, Dash::Dotted, BOLD));
        }
    }
    let (qlo, qhi) = finite_range(qa_vals.iter(), 0.06);
    Figure {
        name: "nonlinear".into(),
        title: "Nonlinear arm under the designed controller vs the linear prediction".into(),
        caption: format!(
            "Reference step of {} rad. Bold: the nonlinear arm (gravity term M·g·l·sin qa, motor torque clipped \
             at the limit, no anti-windup), integrated by Dormand–Prince 5(4), drawn from the most to the least robust model (balanced disk \
             margin α of the loop; the least robust last, on top), the first solid and each later one with its \
             own dash pattern, so that runs that coincide all show. Dotted: the linear prediction — \
             the step response of the reference path y/r for the link angle and of u/r for the motor torque \
             (T = L/(1+L) and C·S = C/(1+L) for one channel on the error), \
             scaled by the step.",
            fmt(step, 3)
        ),
        width: 1500,
        height: 1000,
        rows: 2,
        cols: 1,
        panels: vec![
            Panel {
                title: "link angle".into(),
                x: Axis::linear("time t (s)", 0.0, horizon),
                y: Axis::linear("link angle qa (rad)", qlo, qhi),
                items: qa,
                legend: Some(LegendAt::Right),
            },
            Panel {
                title: "motor torque".into(),
                x: Axis::linear("time t (s)", 0.0, horizon),
                y: Axis::linear("motor torque τ (N·m)", tlo, thi),
                items: tau,
                legend: Some(LegendAt::Right),
            },
        ],
    }
}
