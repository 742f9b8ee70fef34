//! `--format text`: the controller for a human — transfer function, zpk, the
//! named gains, continuous (and with a sample time, sampled) margins per
//! model, and the discrete sections.

use super::fmt_complex;
use crate::{ExportModel, ModelExport};
use plant::Margins;
use plant::{fmt_g, format_poly};
use std::fmt::Write;

fn opt(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(x) => format!("{}{unit}", fmt_g(x)),
        None => "none".into(),
    }
}

/// "GM 25.4 dB at 41.3 rad/s, PM 40.7° at 93.4 rad/s" (headline values).
pub fn margin_summary(m: &Margins) -> String {
    let mut s = format!(
        "GM {} at {}, PM {} at {}",
        opt(m.gain_margin_db, " dB"),
        opt(m.gain_margin_freq_rad_s, " rad/s"),
        opt(m.phase_margin_deg, "°"),
        opt(m.phase_margin_freq_rad_s, " rad/s"),
    );
    let _ = write!(s, ", closed loop {}", m.closed_loop_stability);
    if m.marginal {
        s.push_str(" (marginal)");
    }
    s
}

/// Column headings of the sampled-vs-continuous table.
pub const SAMPLED_HEADER: [&str; 9] = [
    "model",
    "GM cont dB",
    "GM samp dB",
    "GM f32 dB",
    "PM cont °",
    "at rad/s",
    "PM samp °",
    "at rad/s",
    "sampled loop vs the specification",
];

/// The cells of the sampled-vs-continuous table, one row per model (none
/// without a sample time), under [`SAMPLED_HEADER`].
pub fn sampled_rows(m: &ExportModel) -> Vec<[String; 9]> {
    if m.discrete.is_none() {
        return Vec::new();
    }
    let f = |v: Option<f64>| v.map(fmt_g).unwrap_or_else(|| "none".into());
    m.models
        .iter()
        .map(|x| {
            let sm = x.sampled.as_ref().map(|s| &s.margins);
            let s32 = x.sampled_f32.as_ref().map(|s| &s.margins);
            let verdict = match sm {
                Some(sm) => {
                    let v = super::spec_verdict(sm, m.required_gain_margin_db, m.required_phase_margin_deg);
                    format!("closed loop {}; {v}", sm.closed_loop_stability)
                }
                None => String::new(),
            };
            [
                x.label.clone(),
                f(x.continuous.gain_margin_db),
                f(sm.and_then(|m| m.gain_margin_db)),
                f(s32.and_then(|m| m.gain_margin_db)),
                f(x.continuous.phase_margin_deg),
                f(x.continuous.phase_margin_freq_rad_s),
                f(sm.and_then(|m| m.phase_margin_deg)),
                f(sm.and_then(|m| m.phase_margin_freq_rad_s)),
                verdict,
            ]
        })
        .collect()
}

/// The sampled-vs-continuous table, one line per model (empty without a
/// sample time): headline GM and PM with their frequencies (PM signed as
/// MATLAB `allmargin` reports it), and whether the sampled loop still meets
/// the design's requirements (every crossover checked, not only the headline).
pub fn sampled_table(m: &ExportModel) -> String {
    let Some(d) = &m.discrete else { return String::new() };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Sampled loop, Ts = {} s: plant ZOH, controller {}, {} sample(s) of computation delay (the specification's delay_samples) (limit π/ω_max = {} s, ω_max = {} rad/s in the {}):",
        fmt_g(d.sampling.ts_s),
        d.sampling.method,
        m.delay_samples,
        fmt_g(d.ts_max_s),
        fmt_g(d.fastest_rad_s),
        d.fastest_in
    );
    let h = SAMPLED_HEADER;
    let _ = writeln!(
        s,
        "  {:<14} {:>10} {:>10} {:>10} {:>9} {:>10} {:>10} {:>9}  {}",
        h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]
    );
    let rows = sampled_rows(m);
    for r in &rows {
        let _ = writeln!(
            s,
            "  {:<14} {:>10} {:>10} {:>10} {:>9} {:>10} {:>10} {:>9}  {}",
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
        );
    }
    let failing = rows.iter().filter(|r| r[8].contains("FAILS")).count();
    if failing > 0 {
        let _ = writeln!(
            s,
            "  {failing} of {} sampled loops FAIL the design's specification at Ts = {} s (the continuous design does not carry over: sample faster or design for the sampled loop).",
            m.models.len(),
            fmt_g(d.sampling.ts_s)
        );
    }
    s
}

fn model_lines(s: &mut String, x: &ModelExport) {
    let _ = writeln!(s, "  {}: G(s) = {}", x.label, x.plant);
    let _ = writeln!(s, "    continuous loop: {}", margin_summary(&x.continuous));
    if let Some(sm) = &x.sampled {
        let _ = writeln!(s, "    sampled loop:    {}", margin_summary(&sm.margins));
    }
}

/// Render the model as text.
pub fn render(m: &ExportModel) -> String {
    let mut s = render_law(m);
    if let Some(plan) = &m.motion {
        s.push_str(&super::moves::text(plan));
    }
    s
}

/// The controller, its models and its sampled loops as text.
fn render_law(m: &ExportModel) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Controller from {} — structure {}{}",
        m.source,
        m.structure,
        if m.certified { " (certified)" } else { " (not certified)" }
    );
    if !m.formula.is_empty() {
        if m.channels.is_empty() {
            let _ = writeln!(s, "  C(s) = {}", m.formula);
        } else {
            let _ = writeln!(s, "  {}", m.formula);
        }
    }
    for (name, v, unit) in &m.parameters {
        let _ = writeln!(
            s,
            "  {name:<3} = {}{}",
            super::lit(*v),
            if unit.is_empty() { String::new() } else { format!(" {unit}") }
        );
    }
    if !m.channels.is_empty() {
        return render_channels(m, s);
    }
    let _ = writeln!(s, "\nTransfer function (descending powers of s):");
    tf_lines(&mut s, &m.controller, &m.controller_zpk, "C");
    let _ = writeln!(s, "\nModels:");
    for x in &m.models {
        model_lines(&mut s, x);
    }
    if let Some(d) = &m.discrete {
        let _ = writeln!(
            s,
            "\nDiscrete controller ({}, Ts = {} s), descending powers of z:",
            d.sampling.method,
            super::lit(d.sampling.ts_s)
        );
        discrete_lines(&mut s, d);
        let _ = writeln!(s);
        s.push_str(&sampled_table(m));
    }
    s
}

/// A continuous transfer function `name(s)`: num, den, the formula and its
/// zero-pole-gain form.
fn tf_lines(s: &mut String, tf: &plant::TransferFunction, z: &plant::Zpk, name: &str) {
    let _ = writeln!(s, "  num = [{}]", super::lits(tf.num().coeffs(), ", "));
    let _ = writeln!(s, "  den = [{}]", super::lits(tf.den().coeffs(), ", "));
    let _ = writeln!(s, "  {name}(s) = {tf}");
    let _ = writeln!(s, "\nZero-pole-gain: {name}(s) = k·Π(s − zᵢ)/Π(s − pᵢ)");
    let _ = writeln!(
        s,
        "  zeros (rad/s): {}",
        z.zeros.iter().map(|&v| fmt_complex(v)).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "  poles (rad/s): {}",
        z.poles.iter().map(|&v| fmt_complex(v)).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(s, "  k = {}", super::lit(z.gain));
}

/// A discretized controller: num/den in z (when accurate), poles and
/// zeros, the sections and the precision checks.
fn discrete_lines(s: &mut String, d: &crate::DiscreteExport) {
    let tf = d.controller.tf.normalized();
    if d.accuracy.tf_ok() {
        let _ = writeln!(s, "  num = [{}]", super::lits(tf.num().coeffs(), ", "));
        let _ = writeln!(s, "  den = [{}]", super::lits(tf.den().coeffs(), ", "));
        let _ = writeln!(s, "  Cd(z) = ({}) / ({})", format_poly(tf.num(), "z"), format_poly(tf.den(), "z"));
    } else {
        let _ = writeln!(
            s,
            "  num/den not shown: expanded in z, their double-precision coefficients reproduce the controller only to {} (relative, at {} rad/s; {:e} needed); the poles, zeros and sections below are accurate",
            fmt_g(d.accuracy.tf_max_rel_error),
            fmt_g(d.accuracy.tf_worst_freq_rad_s),
            crate::COEFFICIENT_TOLERANCE
        );
    }
    let _ = writeln!(
        s,
        "  poles (z): {}",
        d.controller.zpk.poles.iter().map(|&v| fmt_complex(v)).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "  zeros (z): {}",
        d.controller.zpk.zeros.iter().map(|&v| fmt_complex(v)).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "Second-order sections, in execution order: (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)"
    );
    for (i, sec) in d.sos.sections.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {}: b = [{}]  a = [{}]",
            i + 1,
            super::lits(&sec.b, ", "),
            super::lits(&sec.a, ", ")
        );
    }
    let _ = writeln!(
        s,
        "Double precision: the sections reproduce the discretized controller's response to {:.1e} (relative, worst at {} rad/s).",
        d.accuracy.sos_max_rel_error,
        fmt_g(d.accuracy.sos_worst_freq_rad_s)
    );
    let _ = writeln!(
        s,
        "Single precision: float vs double on a unit step over {} samples differ by at most {:.3e} ({:.3e} of the peak output).",
        d.precision.samples, d.precision.max_abs_diff, d.precision.max_rel_diff
    );
}

/// The rest of [`render`] for a controller with several channels: the
/// control law and its inputs, every channel (continuous, and with a sample
/// time discretized with its own sections and checks), the models with the
/// margins of the loop at the plant input.
fn render_channels(m: &ExportModel, mut s: String) -> String {
    let _ = writeln!(s, "\nControl law: {}", m.control_law());
    for c in &m.channels {
        let _ = writeln!(s, "  {:<3} {}", c.input, c.input_doc);
    }
    let _ = writeln!(s, "  u   control input (the motor torque of the arm, N·m)");
    for c in &m.channels {
        let _ =
            writeln!(s, "\n{} (on {}), descending powers of s:", capitalized(&c.role.describe()), c.input);
        tf_lines(&mut s, &c.tf, &c.zpk, c.role.symbol());
    }
    realization_lines(&mut s, m);
    let _ = writeln!(s, "\nModels (margins of the loop broken at the plant input, L = {}):", loop_formula(m));
    for x in &m.models {
        let _ = writeln!(s, "  {}: G_link(s) = {}", x.label, x.plant);
        if let Some(gm) = &x.motor_plant {
            let _ = writeln!(s, "    G_motor(s) = {gm}");
        }
        let _ = writeln!(s, "    continuous loop: {}", margin_summary(&x.continuous));
        if let Some(sm) = &x.sampled {
            let _ = writeln!(s, "    sampled loop:    {}", margin_summary(&sm.margins));
        }
    }
    if let Some(d) = &m.discrete {
        let _ = writeln!(
            s,
            "\nDiscrete controller ({}, Ts = {} s), every channel, descending powers of z:",
            d.sampling.method,
            super::lit(d.sampling.ts_s)
        );
        for c in &m.channels {
            let Some(cd) = &c.discrete else { continue };
            let _ = writeln!(s, "{} (on {}):", capitalized(&c.role.describe()), c.input);
            discrete_lines(&mut s, cd);
        }
        let _ = writeln!(s);
        s.push_str(&sampled_table(m));
    }
    s
}

/// How the law is implemented ([`crate::realization`]).
fn realization_lines(s: &mut String, m: &ExportModel) {
    use crate::realization::Realization;
    match &m.realization {
        Realization::Channels => {}
        Realization::Separate(why) => {
            let _ = writeln!(s, "\nWarning: C_r and C_link each carry their own integral action ({why});");
            let _ =
                writeln!(s, "  realized separately, both integrator states grow with a constant reference.");
        }
        Realization::Shared(sh) => {
            let tf =
                |t: &Option<plant::TransferFunction>| t.as_ref().map_or("0".to_string(), |t| t.to_string());
            let _ = writeln!(
                s,
                "\nImplementation, the integral action shared on the error: {}",
                super::realized_law(m)
            );
            let _ =
                writeln!(s, "  K = {} (residue of the pole at s = 0 of C_r and C_link)", super::lit(sh.gain));
            let _ = writeln!(s, "  R_r(s) = C_r(s) − K/s = {}", tf(&sh.reference_rest));
            let _ = writeln!(s, "  R_link(s) = C_link(s) − K/s = {}", tf(&sh.link_rest));
            for (what, p) in &m.law_precision {
                let _ = writeln!(
                    s,
                    "  float vs double, {what}: {:.3e} over {} samples ({:.3e} of the peak)",
                    p.max_abs_diff, p.samples, p.max_rel_diff
                );
            }
        }
    }
}

/// "C_link·G_link + C_motor·G_motor" (the feedback channels of `m`).
pub fn loop_formula(m: &ExportModel) -> String {
    m.channels
        .iter()
        .filter(|c| c.role != crate::ChannelRole::Reference)
        .map(|c| format!("{}·G_{}", c.role.symbol(), c.role.key()))
        .collect::<Vec<_>>()
        .join(" + ")
}

fn capitalized(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}
