//! The report documents: one self-contained HTML page (plots inline as SVG,
//! styles inline, no scripts, fonts or network references) and a Markdown
//! summary that links the PNG files.

use crate::arm::ArmRun;
use crate::compare::Comparison;
use crate::figure::Figure;
use crate::table::{fmt_sig, rows};
use design::result_file::ResultFile;

/// What the documents are made of.
pub struct Content<'a> {
    /// The result file's name as given by the user.
    pub source: &'a str,
    /// The design result.
    pub result: &'a ResultFile,
    /// The recomputed comparison.
    pub comparison: &'a Comparison,
    /// The nonlinear runs.
    pub runs: &'a [ArmRun],
    /// Figures with their SVG text, in order.
    pub figures: &'a [(Figure, String)],
    /// Indices of the models drawn in the plots and detailed in the tables.
    pub shown: &'a [usize],
    /// Full physical parameters by model index, when the result file has them.
    pub physical: &'a [Option<crate::arm::PhysicalModel>],
}

/// One model's plant parameters as (column, value) pairs: the physical
/// parameters of a flexible-joint model (from the result file, or the
/// nominal plant with the model's stiffness when that reproduces its
/// transfer function), else its transfer function's coefficients.
pub fn model_parameters(c: &Content, i: usize) -> Vec<(String, String)> {
    let m = &c.result.models[i];
    let tf = || {
        vec![
            ("numerator (descending powers of s)".to_string(), poly_text(&m.plant.num)),
            ("denominator".to_string(), poly_text(&m.plant.den)),
        ]
    };
    let g = match plant::TransferFunction::new(&m.plant.num, &m.plant.den) {
        Ok(g) => g,
        Err(_) => return tf(),
    };
    let given = c.physical.get(i).and_then(|p| p.as_ref());
    match crate::arm::physical_model(&c.result.plant, given, m.k, &g) {
        Ok((crate::arm::PhysicalModel { arm: fj, operating_angle_rad: q0 }, source)) => {
            let v = |x: f64| fmt_sig(x, 6);
            vec![
                ("Ja (kg·m²)".into(), v(fj.ja_kg_m2)),
                ("Jm (kg·m²)".into(), v(fj.jm_kg_m2)),
                ("M (kg)".into(), v(fj.mass_kg)),
                ("l (m)".into(), v(fj.l_m)),
                ("g (m/s²)".into(), v(fj.g_m_s2)),
                ("k (N·m/rad)".into(), v(fj.k_nm_per_rad)),
                ("link damping (N·m·s/rad)".into(), v(fj.link_damping_nms_per_rad)),
                ("motor damping (N·m·s/rad)".into(), v(fj.motor_damping_nms_per_rad)),
                ("torque limit (N·m)".into(), fj.torque_limit_nm.map(v).unwrap_or_else(|| "none".into())),
                ("operating angle q0 (rad)".into(), v(q0)),
                ("source".into(), source.to_string()),
            ]
        }
        Err(why) => {
            let mut r = tf();
            if matches!(c.result.plant, design::model_set::PlantSpec::FlexibleJoint(_)) {
                r.push(("physical parameters".into(), why));
            }
            r
        }
    }
}

/// Escape text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// An SVG document made fit to inline in HTML5: without the XML prolog and
/// namespace attributes (HTML parses inline `<svg>` without them), so the page
/// contains no URL at all.
pub fn inline_svg(svg: &str) -> String {
    let start = svg.find("<svg").unwrap_or(0);
    svg[start..].replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1).replacen(
        " xmlns:xlink=\"http://www.w3.org/1999/xlink\"",
        "",
        1,
    )
}

/// The unit of a compensator parameter as shown (the design crate's one mapping).
pub use design::structure::parameter_unit;

fn poly_text(c: &[f64]) -> String {
    c.iter().map(|v| fmt_sig(*v, 6)).collect::<Vec<_>>().join(", ")
}

fn headline(c: &Content) -> Vec<String> {
    let r = c.result;
    let mut v = vec![
        if r.controller.motor.is_some() {
            format!("Structure: {} — control law {}", r.structure, r.formula)
        } else {
            format!("Structure: {} — C(s) = {}", r.structure, r.formula)
        },
        match (&r.controller.motor, &r.controller.reference) {
            (Some(m), Some(cr)) => format!(
                "Controller coefficients (descending powers of s): C_link num [{}], den [{}]; C_motor num [{}], den [{}]; C_r num [{}], den [{}]",
                poly_text(&r.controller.num),
                poly_text(&r.controller.den),
                poly_text(&m.num),
                poly_text(&m.den),
                poly_text(&cr.num),
                poly_text(&cr.den)
            ),
            _ => format!(
                "Controller coefficients (descending powers of s): num [{}], den [{}]",
                poly_text(&r.controller.num),
                poly_text(&r.controller.den)
            ),
        },
        format!(
            "Specification: closed loop stable, GM ≥ {} dB at every phase crossover, PM ≥ {}° at every gain crossover",
            fmt_sig(r.requirements.gain_margin_db, 4),
            fmt_sig(r.requirements.phase_margin_deg, 4)
        ),
    ];
    // The specification's other requirements, as the acceptance rule checks
    // them on every model (the same rows for each).
    if let Some(first) = c.comparison.models.first() {
        let others: Vec<String> = first
            .after
            .checks
            .iter()
            .filter(|k| !crate::compare::HEADLINE_REQUIREMENTS.contains(&k.requirement))
            .map(|k| format!("{} ({})", k.requirement, k.required))
            .collect();
        if !others.is_empty() {
            v.push(format!("Other requirements, checked on each model: {}", others.join("; ")));
        }
    }
    let met = c.comparison.models.iter().filter(|m| m.after.meets_requirements).count();
    v.push(format!(
        "Recomputed here: the compensated loop meets the specification on {met} of {} models (the file says certified = {}).",
        c.comparison.models.len(),
        r.certified
    ));
    if let Some(rb) = &c.comparison.robustness {
        let failing: Vec<String> = rb
            .box_check
            .failing()
            .map(|w| {
                let val = w.value.map_or("—".to_string(), |x| fmt_sig(x, 6));
                format!("{} = {val} at {} ({})", w.requirement, w.at, w.required)
            })
            .collect();
        v.push(format!(
            "Recomputed over the uncertainty box ({}): {}",
            rb.box_check.method,
            if failing.is_empty() {
                "every requirement holds at every point examined".to_string()
            } else {
                format!("FAILS — {}", failing.join("; "))
            }
        ));
        if let Some(p) = &rb.box_proof {
            v.push(format!("Stability, GM and PM over the continuous box: {}", p.summary));
        }
        if let Some(n) = &rb.nonlinear {
            let pass = n.runs.iter().filter(|r| r.pass).count();
            v.push(format!(
                "Nonlinear arm (±{} N·m, steps {:?} rad at {}): {pass} of {} runs settle within {} s with at most {} % overshoot{}",
                fmt_sig(n.acceptance.torque_limit_nm, 4),
                n.acceptance.steps_rad,
                n.arms_text(),
                n.runs.len(),
                fmt_sig(n.acceptance.max_settling_time_s, 4),
                fmt_sig(n.acceptance.max_overshoot_pct, 4),
                if n.pass { "" } else { " — FAILS" }
            ));
        }
        v.push(format!("Meets the specification over the box: {}", if rb.pass { "yes" } else { "NO" }));
    }
    let simulated: Vec<&ArmRun> = c.runs.iter().filter(|r| r.final_link_angle_rad.is_some()).collect();
    if !simulated.is_empty() {
        let off: Vec<String> = simulated
            .iter()
            .filter(|r| ends_at_reference(r) == Some(false))
            .map(|r| {
                if r.leaves_checked_models {
                    format!("{} (it leaves the models checked, see its note)", r.label)
                } else {
                    r.label.clone()
                }
            })
            .collect();
        v.push(format!(
            "Nonlinear arm, the models drawn (a {} rad step each, beyond the acceptance above): {} of {} end within 2 % of the reference{}",
            fmt_sig(simulated[0].step_rad, 4),
            simulated.len() - off.len(),
            simulated.len(),
            if off.is_empty() { String::new() } else { format!(" — FAILS for {}", off.join(", ")) }
        ));
    }
    v
}

fn nonlinear_rows(run: &ArmRun) -> Vec<(String, String)> {
    let o =
        |v: Option<f64>, u: &str| v.map(|x| format!("{} {u}", fmt_sig(x, 4))).unwrap_or_else(|| "—".into());
    vec![
        ("reference step".into(), format!("{} rad", fmt_sig(run.step_rad, 4))),
        ("torque limit".into(), o(run.torque_limit_nm, "N·m").replace('—', "none")),
        ("peak |τ| nonlinear".into(), o(run.peak_torque_nm, "N·m")),
        ("peak |τ| linear prediction".into(), format!("{} N·m", fmt_sig(run.linear_peak_torque_nm, 4))),
        ("link angle at the end".into(), o(run.final_link_angle_rad, "rad")),
        (
            "ends at the reference (within 2 %)".into(),
            match ends_at_reference(run) {
                Some(true) => "yes".into(),
                Some(false) => "NO".into(),
                None => "— (not simulated)".into(),
            },
        ),
        ("largest |nonlinear − linear| link angle".into(), o(run.max_deviation_rad, "rad")),
        (
            "gravity stiffness M·g·l·cos q along the move".into(),
            run.gravity_stiffness_nm_per_rad
                .map(|[lo, hi]| format!("{}–{} N·m/rad", fmt_sig(lo, 4), fmt_sig(hi, 4)))
                .unwrap_or_else(|| "—".into()),
        ),
        ("note".into(), run.note.clone().unwrap_or_else(|| "—".into())),
    ]
}

/// Whether a nonlinear run's link angle ends within 2 % of its reference
/// step (None when it was not simulated). An end-state check of the runs the
/// report draws, not the acceptance's settling-for-good.
fn ends_at_reference(run: &ArmRun) -> Option<bool> {
    run.final_link_angle_rad.map(|q| (q - run.step_rad).abs() <= 0.02 * run.step_rad.abs())
}

fn is_arm(c: &Content) -> bool {
    matches!(c.result.plant, design::model_set::PlantSpec::FlexibleJoint(_))
}

/// The self-contained HTML page.
pub fn html(c: &Content) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    h.push_str(&format!("<title>flexloop report — {}</title>\n", esc(c.source)));
    h.push_str(
        "<style>\nbody{font-family:sans-serif;margin:2em auto;max-width:1540px;padding:0 1em;color:#111;line-height:1.4}\n\
         table{border-collapse:collapse;margin:0.6em 0 1.4em}\nth,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:left;vertical-align:top}\n\
         th{background:#eef2f7}\nfigure{margin:1.5em 0}\nfigure svg{max-width:100%;height:auto;border:1px solid #ddd}\n\
         figcaption{max-width:70em;color:#333;margin-top:0.4em}\ncode{font-family:monospace}\n.files{color:#555;font-size:0.9em}\n</style>\n",
    );
    h.push_str("</head>\n<body>\n");
    h.push_str(&format!("<h1>flexloop report: {}</h1>\n<ul>\n", esc(c.source)));
    for line in headline(c) {
        h.push_str(&format!("<li>{}</li>\n", esc(&line)));
    }
    h.push_str("</ul>\n");
    if !c.result.parameters.is_empty() {
        h.push_str("<h2>Compensator parameters</h2>\n<table><tr><th>parameter</th><th>value</th><th>unit</th></tr>\n");
        for p in &c.result.parameters {
            h.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                esc(&p.name),
                fmt_sig(p.value, 6),
                esc(&parameter_unit(&p.name, &p.unit, is_arm(c)))
            ));
        }
        h.push_str("</table>\n");
    }
    h.push_str(&html_model_parameters(c));
    h.push_str("<h2>Before and after</h2>\n<p>Before: the plant alone under negative unity feedback (L = G). After: the compensated loop (L = C·G). Every number is recomputed from the controller and the plants.</p>\n");
    if c.shown.len() < c.comparison.models.len() {
        h.push_str(&html_summary_table(c));
    }
    for m in c.shown.iter().filter_map(|&i| c.comparison.models.get(i)) {
        h.push_str(&format!(
            "<h3>Model {}</h3>\n<table><tr><th>quantity</th><th>before (G alone)</th><th>after ({})</th></tr>\n",
            esc(&m.label),
            esc(&c.comparison.after_loop)
        ));
        for r in rows(m, c.comparison.required_gain_margin_db, c.comparison.required_phase_margin_deg) {
            h.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                esc(&r.quantity),
                esc(&r.before),
                esc(&r.after)
            ));
        }
        h.push_str("</table>\n");
    }
    if !c.runs.is_empty() {
        h.push_str("<h2>Nonlinear arm</h2>\n<table><tr><th>model</th>");
        let header = c.runs.first().map(nonlinear_rows).unwrap_or_default();
        for (k, _) in &header {
            h.push_str(&format!("<th>{}</th>", esc(k)));
        }
        h.push_str("</tr>\n");
        for run in c.runs {
            h.push_str(&format!("<tr><td>{}</td>", esc(&run.label)));
            for (_, v) in nonlinear_rows(run) {
                h.push_str(&format!("<td>{}</td>", esc(&v)));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Plots</h2>\n");
    for (fig, svg) in c.figures {
        h.push_str(&format!("<figure id=\"{}\">\n", esc(&fig.name)));
        h.push_str(&inline_svg(svg));
        h.push_str(&format!(
            "\n<figcaption><strong>{}.</strong> {} <span class=\"files\">Files: <a href=\"{n}.png\">{n}.png</a>, <a href=\"{n}.svg\">{n}.svg</a>.</span></figcaption>\n</figure>\n",
            esc(&fig.title),
            esc(&fig.caption),
            n = esc(&fig.name)
        ));
    }
    h.push_str("</body>\n</html>\n");
    h
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The Markdown summary (links the PNG plots next to it).
pub fn markdown(c: &Content) -> String {
    let mut m = String::new();
    m.push_str(&format!("# flexloop report: {}\n\n", c.source));
    for line in headline(c) {
        m.push_str(&format!("- {line}\n"));
    }
    m.push('\n');
    if !c.result.parameters.is_empty() {
        m.push_str("## Compensator parameters\n\n| parameter | value | unit |\n|---|---|---|\n");
        for p in &c.result.parameters {
            m.push_str(&format!(
                "| {} | {} | {} |\n",
                md_cell(&p.name),
                fmt_sig(p.value, 6),
                md_cell(&parameter_unit(&p.name, &p.unit, is_arm(c)))
            ));
        }
        m.push('\n');
    }
    m.push_str(&md_model_parameters(c));
    m.push_str("## Before and after\n\nBefore: the plant alone under negative unity feedback (L = G). After: the compensated loop (L = C·G). Recomputed from the controller and the plants.\n\n");
    for mc in c.shown.iter().filter_map(|&i| c.comparison.models.get(i)) {
        m.push_str(&format!(
            "### Model {}\n\n| quantity | before (G alone) | after ({}) |\n|---|---|---|\n",
            mc.label, c.comparison.after_loop
        ));
        for r in rows(mc, c.comparison.required_gain_margin_db, c.comparison.required_phase_margin_deg) {
            m.push_str(&format!(
                "| {} | {} | {} |\n",
                md_cell(&r.quantity),
                md_cell(&r.before),
                md_cell(&r.after)
            ));
        }
        m.push('\n');
    }
    if !c.runs.is_empty() {
        m.push_str("## Nonlinear arm\n\n");
    }
    for run in c.runs {
        m.push_str(&format!("- **{}**: ", run.label));
        let parts: Vec<String> = nonlinear_rows(run).into_iter().map(|(k, v)| format!("{k}: {v}")).collect();
        m.push_str(&parts.join("; "));
        m.push('\n');
    }
    m.push_str("\n## Plots\n\n");
    for (fig, _) in c.figures {
        m.push_str(&format!(
            "### {}\n\n![{}]({}.png)\n\n{} (also [{}.svg]({}.svg))\n\n",
            fig.title, fig.name, fig.name, fig.caption, fig.name, fig.name
        ));
    }
    m
}

/// The models' plant parameters, one table row per model, grouped by the
/// columns they have (flexible-joint parameters or num/den).
fn parameter_table(c: &Content) -> (Vec<String>, Vec<(String, Vec<String>)>) {
    let mut header: Vec<String> = Vec::new();
    let mut rows = Vec::new();
    for i in 0..c.result.models.len() {
        let p = model_parameters(c, i);
        for (k, _) in &p {
            if !header.contains(k) {
                header.push(k.clone());
            }
        }
        rows.push((c.result.models[i].label.clone(), p));
    }
    let rows = rows
        .into_iter()
        .map(|(l, p)| {
            let cells = header
                .iter()
                .map(|h| p.iter().find(|(k, _)| k == h).map(|(_, v)| v.clone()).unwrap_or_else(|| "—".into()))
                .collect();
            (l, cells)
        })
        .collect();
    (header, rows)
}

fn html_model_parameters(c: &Content) -> String {
    let (header, rows) = parameter_table(c);
    let mut h = String::from("<h2>Models</h2>\n<table><tr><th>model</th>");
    for k in &header {
        h.push_str(&format!("<th>{}</th>", esc(k)));
    }
    h.push_str("</tr>\n");
    for (l, cells) in rows {
        h.push_str(&format!("<tr><td>{}</td>", esc(&l)));
        for v in cells {
            h.push_str(&format!("<td>{}</td>", esc(&v)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

fn md_model_parameters(c: &Content) -> String {
    let (header, rows) = parameter_table(c);
    let mut m = String::from("## Models\n\n| model |");
    for k in &header {
        m.push_str(&format!(" {} |", md_cell(k)));
    }
    m.push_str("\n|---|");
    for _ in &header {
        m.push_str("---|");
    }
    m.push('\n');
    for (l, cells) in rows {
        m.push_str(&format!("| {} |", md_cell(&l)));
        for v in cells {
            m.push_str(&format!(" {} |", md_cell(&v)));
        }
        m.push('\n');
    }
    m.push('\n');
    m
}

/// One row per model (for results with more models than the plots show).
fn html_summary_table(c: &Content) -> String {
    let mut h = format!(
        "<p>{} models; the plots and the detailed tables below show {} of them (the worst on each headline \
         quantity, then evenly spread).</p>\n<table><tr><th>model</th><th>stability</th><th>settling time 2 % (s)</th>\
         <th>gain margin (dB)</th><th>phase margin (°)</th><th>meets the specification</th></tr>\n",
        c.comparison.models.len(),
        c.shown.len()
    );
    for m in &c.comparison.models {
        let a = &m.after;
        let o = |v: Option<f64>| v.map(|x| fmt_sig(x, 4)).unwrap_or_else(|| "—".into());
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(&m.label),
            a.stability,
            o(a.settling_time_s),
            o(a.gain_margin_db),
            o(a.phase_margin_deg),
            if a.meets_requirements { "yes" } else { "no" }
        ));
    }
    h.push_str("</table>\n");
    h
}
