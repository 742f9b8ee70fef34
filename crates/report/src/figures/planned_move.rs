//! A planned move (flat feedforward, [`design::moves`]) beside the step of
//! the same size through the design's reference path, on the nonlinear arm at the
//! corners of the design's box and the nominal arm.

use super::*;

/// One arm's runs: label, the planned move and the step (time, link angle,
/// motor angle, torque), the references of the move.
pub struct MoveCurves {
    /// The arm, e.g. "k=10 M=0.3".
    pub label: String,
    /// The planned move on the nonlinear arm.
    pub planned: plant::MoveSimulation,
    /// The step of the same size through the design's reference path (no
    /// feedforward).
    pub step: Option<plant::Trajectory>,
}

/// The planned move's figure: link angle (with its reference), motor angle
/// (with the feedforward's motor reference) and torque against time.
pub fn planned_move(
    curves: &[MoveCurves],
    to_rad: f64,
    duration_s: f64,
    (model_k, model_mass): (f64, f64),
    horizon: f64,
) -> Figure {
    let mut panels: Vec<(Vec<Item>, Vec<f64>)> = vec![(Vec::new(), vec![0.0, to_rad]); 3];
    for (i, c) in curves.iter().enumerate() {
        let color = model_color(i);
        let tr = &c.planned.trajectory;
        let series = [&tr.link_angle_rad, &tr.motor_angle_rad, &tr.torque_nm];
        for (p, ys) in series.iter().enumerate() {
            let pts: Vec<(f64, f64)> = tr.time_s.iter().cloned().zip(ys.iter().cloned()).collect();
            panels[p].1.extend(ys.iter());
            let label = (p == 0).then(|| format!("{}: planned move", c.label));
            panels[p].0.push(line(label, pts, color, model_dash(i), BOLD));
        }
        if let Some(st) = &c.step {
            let sseries = [&st.link_angle_rad, &st.motor_angle_rad, &st.torque_nm];
            for (p, ys) in sseries.iter().enumerate() {
                let pts: Vec<(f64, f64)> = st.time_s.iter().cloned().zip(ys.iter().cloned()).collect();
                panels[p].1.extend(ys.iter());
                panels[p].0.push(line(None, pts, color, Dash::Dotted, THIN + 1));
            }
        }
    }
    if let Some(c) = curves.first() {
        let t = &c.planned.trajectory.time_s;
        let refs = [&c.planned.link_ref_rad, &c.planned.motor_ref_rad];
        let names = ["reference qa_ref", "feedforward's qm_ref (model arm)"];
        for (p, (ys, name)) in refs.iter().zip(names).enumerate() {
            let pts: Vec<(f64, f64)> = t.iter().cloned().zip(ys.iter().cloned()).collect();
            panels[p].0.push(line(Some(name.into()), pts, BLACK, Dash::Dashed, THIN));
        }
    }
    panels[0].0.push(line(
        Some("dotted, arm colour: a step of the same size, no feedforward".into()),
        vec![],
        GREY,
        Dash::Dotted,
        THIN + 1,
    ));
    let titles = [
        ("link angle", "link angle qa (rad)"),
        ("motor angle", "motor angle qm (rad)"),
        ("torque", "motor torque τ (N·m)"),
    ];
    Figure {
        name: "planned_move".into(),
        title: format!("Planned move 0 → {} rad in {} s vs a step, nonlinear arm", fmt(to_rad, 3), fmt(duration_s, 3)),
        caption: format!(
            "Bold: the planned move — a 9th-order rest-to-rest reference of the link angle over {} s with the \
             flat feedforward of the model arm (k̂ = {} N·m/rad, M̂ = {} kg) and the design's feedback on the \
             tracking errors (torque clipped at the limit, back-calculation anti-windup) — on the nonlinear arm at \
             each corner of the box and the nominal arm; dashed black: the references. Dotted, the arm's colour: \
             a step of the same size through the design's reference path (no feedforward, no anti-windup).",
            fmt(duration_s, 3),
            fmt(model_k, 3),
            fmt(model_mass, 3)
        ),
        width: 1500,
        height: 1300,
        rows: 3,
        cols: 1,
        panels: panels
            .into_iter()
            .zip(titles)
            .map(|((items, vals), (title, y))| {
                let (lo, hi) = finite_range(vals.iter(), 0.06);
                Panel {
                    title: title.into(),
                    x: Axis::linear("time t (s)", 0.0, horizon),
                    y: Axis::linear(y, lo, hi),
                    items,
                    legend: Some(LegendAt::Right),
                }
            })
            .collect(),
    }
}
