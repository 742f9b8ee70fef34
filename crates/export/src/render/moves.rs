//! The planned move of an export ([`crate::motion`]) in each format: its
//! constants, the reference and feedforward at a time `t` from the start,
//! and in python and MATLAB a table of them at the move's check instants
//! (the instants `flexloop move` lists in its `reference`).

use super::lit;
use crate::motion::{derivative_rows, model_mgl};
use design::moves::{reference_instants_s, MovePlan};
use serde_json::{json, Value};
use std::fmt::Write;

/// The law that tracks the move, in words.
pub fn law(plan: &MovePlan) -> &'static str {
    if plan.channels.iter().any(|c| c == "motor") {
        "u = u_ff + C_link·(qa_ref − qa) + C_motor·(qm_ref − qm)"
    } else {
        "u = u_ff + C·(qa_ref − qa)"
    }
}

/// Named constants `(name, value, doc)` of the move, in the order printed.
fn constants(plan: &MovePlan) -> [(&'static str, f64, &'static str); 7] {
    let (t, f) = (&plan.trajectory, &plan.feedforward);
    [
        ("from_rad", t.from_rad, "start angle q0, rad"),
        ("to_rad", t.to_rad, "end angle q1, rad"),
        ("duration_s", t.duration_s, "duration T, s"),
        ("ja", f.ja, "model link inertia Ja, kg·m²"),
        ("jm", f.jm, "model motor inertia Jm, kg·m²"),
        ("k", f.k, "model stiffness k̂, N·m/rad"),
        ("mgl", model_mgl(plan), "model M̂·g·l, N·m/rad"),
    ]
}

/// The python block: `move_ref(t)` and a printed table.
pub fn python(plan: &MovePlan) -> String {
    let rows = derivative_rows(&plan.trajectory.coefficients);
    let mut s = String::new();
    let _ = writeln!(s, "\n# Planned move (flexloop move): qa_ref rest to rest from MOVE['from_rad'] to");
    let _ =
        writeln!(s, "# MOVE['to_rad'] in MOVE['duration_s'] s, the flat feedforward of the model arm, and");
    let _ = writeln!(s, "# the law {} (not limited here).", law(plan));
    let _ = writeln!(s, "MOVE = {{");
    for (k, v, doc) in constants(plan) {
        let _ = writeln!(s, "    \"{k}\": {},  # {doc}", lit(v));
    }
    let _ = writeln!(s, "}}");
    let _ = writeln!(s, "# Ascending coefficients of p(x), p'(x), p''(x), p''''(x), x = t/T.");
    let _ = writeln!(s, "MOVE_P = [");
    for r in &rows {
        let _ = writeln!(s, "    [{}],", super::lits(r, ", "));
    }
    let _ = writeln!(s, "]");
    let _ = writeln!(s, "\n\ndef move_ref(t):");
    let _ =
        writeln!(s, "    \"\"\"(qa_ref rad, qm_ref rad, u_ff N·m) at t s from the start of the move.\"\"\"");
    let _ = writeln!(s, "    T, d = MOVE[\"duration_s\"], MOVE[\"to_rad\"] - MOVE[\"from_rad\"]");
    let _ = writeln!(s, "    x = min(max(t / T, 0.0), 1.0)");
    let _ = writeln!(s, "    p = [0.0] * 4");
    let _ = writeln!(s, "    for i, row in enumerate(MOVE_P):");
    let _ = writeln!(s, "        for c in reversed(row):");
    let _ = writeln!(s, "            p[i] = p[i] * x + c");
    let _ = writeln!(s, "    q = MOVE[\"from_rad\"] + d * p[0]");
    let _ = writeln!(s, "    qd, qdd, q4 = d * p[1] / T, d * p[2] / T**2, d * p[3] / T**4");
    let _ = writeln!(s, "    ja, jm, k, mgl = MOVE[\"ja\"], MOVE[\"jm\"], MOVE[\"k\"], MOVE[\"mgl\"]");
    let _ = writeln!(s, "    qm = q + (ja * qdd + mgl * np.sin(q)) / k");
    let _ = writeln!(s, "    qm_dd = qdd + (ja * q4 + mgl * (np.cos(q) * qdd - np.sin(q) * qd * qd)) / k");
    let _ = writeln!(s, "    return q, qm, jm * qm_dd - k * (q - qm)");
    let _ = writeln!(s, "\n");
    let ts = reference_instants_s(plan.trajectory.duration_s);
    let _ = writeln!(s, "for t in [{}]:", super::lits(&ts, ", "));
    let _ = writeln!(s, "    qa_r, qm_r, u_ff = move_ref(t)");
    let _ = writeln!(
        s,
        "    print(\"move_ref: t_s=%.17g qa_ref_rad=%.17g qm_ref_rad=%.17g u_ff_nm=%.17g\" % (t, qa_r, qm_r, u_ff))"
    );
    s
}

/// The MATLAB/Octave block: anonymous functions (valid in a script in
/// both) and a printed table.
pub fn matlab(plan: &MovePlan) -> String {
    let rows = derivative_rows(&plan.trajectory.coefficients);
    let mut s = String::new();
    let _ = writeln!(s, "\n% Planned move (flexloop move): qa_ref rest to rest from move_from_rad to");
    let _ = writeln!(s, "% move_to_rad in move_duration_s s, the flat feedforward of the model arm, and");
    let _ = writeln!(s, "% the law {} (not limited here).", law(plan));
    for (k, v, doc) in constants(plan) {
        let _ = writeln!(s, "move_{k} = {};  % {doc}", lit(v));
    }
    let _ = writeln!(s, "% p(x), p'(x), p''(x), p''''(x) as polyval coefficients (descending), x = t/T.");
    for (i, r) in rows.iter().enumerate() {
        let desc: Vec<f64> = r.iter().rev().copied().collect();
        let _ = writeln!(s, "move_p{} = [{}];", [0, 1, 2, 4][i], super::lits(&desc, " "));
    }
    let _ = writeln!(s, "move_x = @(t) min(max(t / move_duration_s, 0), 1);");
    let _ = writeln!(s, "move_d = move_to_rad - move_from_rad;");
    let _ = writeln!(s, "move_qa = @(t) move_from_rad + move_d * polyval(move_p0, move_x(t));");
    let _ = writeln!(s, "move_qa1 = @(t) move_d * polyval(move_p1, move_x(t)) / move_duration_s;");
    let _ = writeln!(s, "move_qa2 = @(t) move_d * polyval(move_p2, move_x(t)) / move_duration_s^2;");
    let _ = writeln!(s, "move_qa4 = @(t) move_d * polyval(move_p4, move_x(t)) / move_duration_s^4;");
    let _ = writeln!(
        s,
        "move_qm = @(t) move_qa(t) + (move_ja * move_qa2(t) + move_mgl * sin(move_qa(t))) / move_k;"
    );
    let _ = writeln!(
        s,
        "move_qm2 = @(t) move_qa2(t) + (move_ja * move_qa4(t) + move_mgl * (cos(move_qa(t)) * move_qa2(t) - sin(move_qa(t)) * move_qa1(t)^2)) / move_k;"
    );
    let _ = writeln!(s, "move_uff = @(t) move_jm * move_qm2(t) - move_k * (move_qa(t) - move_qm(t));");
    let ts = reference_instants_s(plan.trajectory.duration_s);
    let _ = writeln!(s, "for t = [{}]", super::lits(&ts, " "));
    let _ = writeln!(
        s,
        "  printf('move_ref: t_s=%.17g qa_ref_rad=%.17g qm_ref_rad=%.17g u_ff_nm=%.17g\\n', t, move_qa(t), move_qm(t), move_uff(t));"
    );
    let _ = writeln!(s, "end");
    s
}

/// The text block.
pub fn text(plan: &MovePlan) -> String {
    let (t, f) = (&plan.trajectory, &plan.feedforward);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nPlanned move: {} → {} rad in {} s (9th-order rest-to-rest reference), flat feedforward of the model arm k̂ = {} N·m/rad, M̂ = {} kg; {}.",
        plant::fmt_g(t.from_rad),
        plant::fmt_g(t.to_rad),
        plant::fmt_g(t.duration_s),
        plant::fmt_g(f.k),
        plant::fmt_g(f.mass),
        law(plan)
    );
    let _ = writeln!(s, "  t (s)  qa_ref (rad)  qm_ref (rad)  u_ff (N·m)");
    for t in reference_instants_s(t.duration_s) {
        let r = plan.at(t);
        let _ = writeln!(
            s,
            "  {}  {}  {}  {}",
            plant::fmt_g(t),
            plant::fmt_g(r.link_rad),
            plant::fmt_g(r.motor_rad),
            plant::fmt_g(r.torque_nm)
        );
    }
    s
}

/// The JSON value: the trajectory, the feedforward's model, the law and
/// the reference at the check instants.
pub fn json(plan: &MovePlan) -> Value {
    let reference: Vec<Value> = reference_instants_s(plan.trajectory.duration_s)
        .into_iter()
        .map(|t| {
            let r = plan.at(t);
            json!({"t_s": r.t_s, "link_rad": r.link_rad, "motor_rad": r.motor_rad, "torque_nm": r.torque_nm})
        })
        .collect();
    json!({
        "trajectory": plan.trajectory,
        "feedforward": {"model": plan.feedforward},
        "channels": plan.channels,
        "law": law(plan),
        "reference": reference,
    })
}
