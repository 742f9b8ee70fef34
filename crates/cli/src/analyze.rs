//! `flexloop analyze`: the paper's evaluation of a plant, done correctly.

use crate::args::{AnalyzeArgs, PhysicalArgs};
use crate::render::{num, roots, with_unit};
use crate::{files, CliError};
use design::model_set::PlantSpec;
use plant::FlexibleJoint;
use plant::LoopAnalysis;
use plant::StepInfo;
use plant::TransferFunction;
use serde::Serialize;

#[derive(Serialize)]
struct Report {
    plant: PlantReport,
    /// The controller C of the loop C·G, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    controller: Option<design::model_set::TfSpec>,
    #[serde(flatten)]
    analysis: LoopAnalysis,
}

#[derive(Serialize)]
struct PlantReport {
    description: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    parameters: Option<FlexibleJoint>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mode_frequencies_rad_s: Option<[f64; 2]>,
}

/// Apply command-line overrides to flexible-joint parameters.
pub fn apply_overrides(mut fj: FlexibleJoint, p: &PhysicalArgs) -> FlexibleJoint {
    if let Some(v) = p.k {
        fj.k_nm_per_rad = v;
    }
    if let Some(v) = p.mass {
        fj.mass_kg = v;
    }
    if let Some(v) = p.ja {
        fj.ja_kg_m2 = v;
    }
    if let Some(v) = p.jm {
        fj.jm_kg_m2 = v;
    }
    if let Some(v) = p.length {
        fj.l_m = v;
    }
    if let Some(v) = p.gravity {
        fj.g_m_s2 = v;
    }
    if let Some(v) = p.link_damping {
        fj.link_damping_nms_per_rad = v;
    }
    if let Some(v) = p.motor_damping {
        fj.motor_damping_nms_per_rad = v;
    }
    fj
}

/// The flag that set a flexible-joint field, when one did.
fn flag_of(field: &str, p: &PhysicalArgs) -> Option<&'static str> {
    let (value, flag) = match field {
        "k_nm_per_rad" => (p.k, "--k"),
        "mass_kg" => (p.mass, "--mass"),
        "ja_kg_m2" => (p.ja, "--ja"),
        "jm_kg_m2" => (p.jm, "--jm"),
        "l_m" => (p.length, "--length"),
        "g_m_s2" => (p.gravity, "--gravity"),
        "link_damping_nms_per_rad" => (p.link_damping, "--link-damping"),
        "motor_damping_nms_per_rad" => (p.motor_damping, "--motor-damping"),
        _ => (None, ""),
    };
    value.map(|_| flag)
}

/// A bad physical parameter, naming the flag when the value came from one
/// (`--k: k_nm_per_rad: value -inf is not a finite number`).
fn physical_error(e: plant::PlantError, p: &PhysicalArgs) -> CliError {
    let field = match &e {
        plant::PlantError::NonFinite { field, .. } | plant::PlantError::OutOfRange { field, .. } => {
            field.as_str()
        }
        _ => "",
    };
    match flag_of(field, p) {
        Some(flag) => CliError::input(format!("{flag}: {e}")),
        None => e.into(),
    }
}

/// The physical flags given, with their values ("--mass 1e308, --k 31"), or
/// "the plant file" when none was.
fn given_flags(p: &PhysicalArgs) -> String {
    let all = [
        ("--k", p.k),
        ("--mass", p.mass),
        ("--ja", p.ja),
        ("--jm", p.jm),
        ("--length", p.length),
        ("--gravity", p.gravity),
        ("--link-damping", p.link_damping),
        ("--motor-damping", p.motor_damping),
    ];
    let list: Vec<String> =
        all.iter().filter_map(|(f, v)| v.map(|v| format!("{f} {}", plant::fmt_input(v)))).collect();
    if list.is_empty() {
        "the plant's parameters".into()
    } else {
        list.join(", ")
    }
}

fn any_override(p: &PhysicalArgs) -> bool {
    p.k.is_some()
        || p.mass.is_some()
        || p.ja.is_some()
        || p.jm.is_some()
        || p.length.is_some()
        || p.gravity.is_some()
        || p.link_damping.is_some()
        || p.motor_damping.is_some()
}

pub fn run(a: &AnalyzeArgs) -> Result<(), CliError> {
    let controller = match (&a.controller_num, &a.controller_den) {
        (Some(n), Some(d)) => {
            let num = files::parse_coefficients("--controller-num", n)?;
            let den = files::parse_coefficients("--controller-den", d)?;
            let c = TransferFunction::new(&num, &den).map_err(|e| {
                CliError::input(format!("--controller-num \"{n}\" / --controller-den \"{d}\": {e}"))
            })?;
            c.require_proper("--controller-num/--controller-den")?;
            Some(c)
        }
        _ => None,
    };
    let (plant_tf, mut plant) = if let (Some(n), Some(d)) = (&a.num, &a.den) {
        let what = if controller.is_some() { "the plant" } else { "the whole loop" };
        if a.plant.is_some() || any_override(&a.physical) {
            return Err(CliError::input(format!(
                "--num/--den give {what}; they cannot be combined with --plant or physical parameters"
            )));
        }
        let num = files::parse_coefficients("--num", n)?;
        let den = files::parse_coefficients("--den", d)?;
        let l = TransferFunction::new(&num, &den)?;
        l.require_proper("--num/--den")?;
        (
            l,
            PlantReport {
                description: if controller.is_some() {
                    "plant G(s) given by --num/--den".into()
                } else {
                    "loop L(s) given by --num/--den".into()
                },
                parameters: None,
                mode_frequencies_rad_s: None,
            },
        )
    } else {
        let spec = match &a.plant {
            Some(path) => files::read_design_file(path)?.plant,
            None => PlantSpec::default(),
        };
        match spec {
            PlantSpec::FlexibleJoint(fj) => {
                let fj = apply_overrides(fj, &a.physical);
                fj.validate().map_err(|e| physical_error(e, &a.physical))?;
                let beyond = |what: String| {
                    CliError::input(format!(
                        "{}: the arm's model leaves double precision ({what}): use physical values of ordinary size",
                        given_flags(&a.physical)
                    ))
                };
                let g = fj.transfer_function().map_err(|e| beyond(e.to_string()))?;
                let (w1, w2) = fj.mode_frequencies_rad_s();
                // Without gravity (g = 0) the lower mode is the rigid-body one at ω1 = 0.
                let rigid = w1 == 0.0 && fj.gravity_stiffness_nm_per_rad() == 0.0;
                if !(w1.is_finite() && w2.is_finite() && (w1 > 0.0 || rigid) && w2 > 0.0) {
                    let show = |w: f64| {
                        if w.is_nan() {
                            "undefined (0/0)".to_string()
                        } else {
                            format!("{} rad/s", num(Some(w)))
                        }
                    };
                    return Err(beyond(format!("mode frequencies ω1 = {}, ω2 = {}", show(w1), show(w2))));
                }
                let description = if a.plant.is_none() && !any_override(&a.physical) {
                    "flexible-joint arm, Table 1 (eq. 6), unity feedback".to_string()
                } else {
                    "flexible-joint arm (eq. 6), unity feedback".to_string()
                };
                (g, PlantReport { description, parameters: Some(fj), mode_frequencies_rad_s: Some([w1, w2]) })
            }
            spec @ (PlantSpec::TransferFunction(_) | PlantSpec::Parametric(_)) => {
                if any_override(&a.physical) {
                    return Err(CliError::input(
                        "physical parameters (--k, --mass, …) apply only to a flexible_joint plant",
                    ));
                }
                let g = spec.transfer_function()?;
                let description = match spec {
                    PlantSpec::Parametric(_) => {
                        "parametric plant from file at its nominal parameters, unity feedback"
                    }
                    _ => "plant from file, unity feedback",
                };
                (
                    g,
                    PlantReport {
                        description: description.into(),
                        parameters: None,
                        mode_frequencies_rad_s: None,
                    },
                )
            }
        }
    };
    let loop_tf = match &controller {
        Some(c) => {
            plant.description = format!(
                "loop L = C·G, controller C(s) = {c} from --controller-num/--controller-den, {}",
                plant.description
            );
            c.series(&plant_tf)
        }
        None => plant_tf,
    };
    let an = plant::analyze_loop(&loop_tf).map_err(|e| {
        let mut source = if a.num.is_some() { "--num/--den".to_string() } else { given_flags(&a.physical) };
        if controller.is_some() {
            source = format!("--controller-num/--controller-den with {source}");
        }
        match e {
            plant::PlantError::Numerical { .. } => {
                CliError::input(format!("{source}: the loop cannot be analysed in double precision ({e})"))
            }
            _ => CliError::input(format!("{source}: {e}")),
        }
    })?;
    let controller = controller.map(|c| design::model_set::TfSpec {
        num: c.num().coeffs().to_vec(),
        den: c.den().coeffs().to_vec(),
    });
    let report = Report { plant, controller, analysis: an };
    if a.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| CliError::input(e.to_string()))?
        );
    } else {
        print_text(&report, &loop_tf);
    }
    Ok(())
}

fn step_lines(s: &StepInfo) -> Vec<String> {
    let mut v = vec![
        format!("rise time (10→90 %)    {}", with_unit(s.rise_time_s, "s", "—")),
        format!(
            "settling time (2 %)    {}",
            match (s.settling_time_s, &s.not_settling_reason) {
                (Some(t), _) => format!("{} s", num(Some(t))),
                // A stable response settles: a missing time was not computed, and says why.
                (None, Some(r)) if s.settles => format!("— (the response settles) {r}"),
                (None, Some(r)) => format!("∞ — never settles: {r}"),
                (None, None) => "—".into(),
            }
        ),
        format!("overshoot              {}", with_unit(s.overshoot_pct, "%", "—")),
        format!("undershoot             {}", with_unit(s.undershoot_pct, "%", "—")),
        format!("peak                   {} at {}", num(s.peak), with_unit(s.peak_time_s, "s", "—")),
        format!("final value (DC gain)  {}", num(s.final_value)),
    ];
    if s.settling_time_s.is_none() && !s.settles {
        v.push(format!("(peak and overshoot over the first {} s)", num(Some(s.horizon_s))));
    }
    v.extend(s.notes.iter().map(|n| format!("({n})")));
    v
}

fn print_text(r: &Report, l: &TransferFunction) {
    let an = &r.analysis;
    crate::textln!("flexloop analyze — {}", r.plant.description);
    crate::outln!();
    crate::textln!("L(s) = {l}");
    if let Some(p) = &r.plant.parameters {
        crate::textln!(
            "parameters: Ja = {} kg·m², Jm = {} kg·m², M = {} kg, l = {} m, g = {} m/s², k = {} N·m/rad",
            num(Some(p.ja_kg_m2)),
            num(Some(p.jm_kg_m2)),
            num(Some(p.mass_kg)),
            num(Some(p.l_m)),
            num(Some(p.g_m_s2)),
            num(Some(p.k_nm_per_rad))
        );
    }
    crate::textln!(
        "poles: {} rad/s ({})",
        crate::render::roots_with_multiplicity(&an.open_loop.poles, &an.open_loop.multiple_poles),
        an.open_loop.stability
    );
    crate::textln!(
        "zeros: {}",
        crate::render::roots_with_multiplicity(&an.open_loop.zeros, &an.open_loop.multiple_zeros)
    );
    if let Some([w1, w2]) = r.plant.mode_frequencies_rad_s {
        crate::textln!("mode frequencies: ω1 = {} rad/s, ω2 = {} rad/s", num(Some(w1)), num(Some(w2)));
    }
    crate::textln!("DC gain: {}", num(an.open_loop.dc_gain));
    crate::outln!();
    crate::textln!("Open-loop step response");
    for s in step_lines(&an.open_loop.step) {
        crate::textln!("  {s}");
    }
    crate::outln!();
    let m = &an.margins;
    crate::textln!("Margins (negative unity feedback; every crossing)");
    if m.gain_crossovers.is_empty() {
        crate::textln!("  gain crossovers: none");
    }
    for g in &m.gain_crossovers {
        crate::textln!(
            "  gain crossover  ω = {:>10} rad/s   PM = {:>9}°   delay margin = {} s",
            num(Some(g.freq_rad_s)),
            num(Some(g.phase_margin_deg)),
            num(Some(g.delay_margin_s))
        );
    }
    if m.phase_crossovers.is_empty() && m.band_gain_margins.is_empty() {
        crate::textln!("  phase crossovers: none");
    }
    for p in &m.phase_crossovers {
        crate::textln!(
            "  phase crossover ω = {:>10} rad/s   GM = {:>9} dB",
            num(Some(p.freq_rad_s)),
            num(Some(p.gain_margin_db))
        );
    }
    for b in &m.band_gain_margins {
        crate::textln!(
            "  real-negative band {}–{} rad/s: L(jω) is real and negative throughout; GM ranges from {} to {} dB{}",
            num(Some(b.from_rad_s)),
            num(Some(b.to_rad_s)),
            num(Some(b.min_gain_margin_db)),
            num(Some(b.max_gain_margin_db)),
            b.max_gain_margin_freq_rad_s.map(|w| format!(" (max at {} rad/s)", num(Some(w)))).unwrap_or_default()
        );
    }
    crate::textln!(
        "  headline: GM = {} (at {}), PM = {} (at {})",
        with_unit(m.gain_margin_db, "dB", "∞ (no phase crossover)"),
        with_unit(m.gain_margin_freq_rad_s, "rad/s", "—"),
        with_unit(m.phase_margin_deg, "°", "∞ (no gain crossover)"),
        with_unit(m.phase_margin_freq_rad_s, "rad/s", "—")
    );
    if let Some(d) = &m.disk_margin {
        crate::textln!(
            "  Ms = {}  Mt = {}  disk margin α = {} (disk GM ±{} dB, disk PM ±{}°)",
            num(m.ms),
            num(m.mt),
            num(Some(d.alpha)),
            num(Some(d.gain_margin_db)),
            num(Some(d.phase_margin_deg))
        );
    }
    if m.marginal {
        crate::textln!("  the loop is MARGINAL: it sits on the stability boundary");
    }
    crate::outln!();
    crate::textln!("Unity-feedback closed loop");
    crate::textln!("  poles: {} rad/s", roots(&an.closed_loop.poles));
    crate::textln!("  stability: {} (decided exactly for the coefficients)", an.closed_loop.verdict);
    for a in &an.closed_loop.axis_pairs {
        crate::textln!(
            "  on the jω axis exactly: ±j{} rad/s{}",
            plant::fmt_g(a.freq_rad_s),
            if a.multiplicity > 1 { format!(" (multiplicity {})", a.multiplicity) } else { String::new() }
        );
    }
    for s in step_lines(&an.closed_loop.step) {
        crate::textln!("  {s}");
    }
}
