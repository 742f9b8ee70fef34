//! What the page shows for one controller, computed by the design and report
//! crates' own functions, so that every number equals the command line's:
//! - [`evaluate`] (while a slider moves): the loops of the drawn models — the
//!   result's scenarios and the worst gain- and phase-margin points of the
//!   grid — with their margins, steps and figures, and the box checked on the
//!   12 × 12 grid (`flexloop compare`'s per-model numbers, the grid without
//!   refinement);
//! - [`prove`] (on release): the proof of stability, GM and PM over the
//!   continuous box (`flexloop certify`'s verdicts);
//! - [`arm`] (while a slider moves, one request at a time, and on release):
//!   the nonlinear arm, the design's largest planned move or else its
//!   reference steps;
//! - [`certify`] (a button): every requirement over the box as `flexloop
//!   compare` recomputes it (the grid with each worst case refined, the proof,
//!   the nonlinear arm, the planned moves).

use crate::workbench::Workbench;
use design::box_certify::{BoxCertificate, Verdict};
use design::box_search::{check_box, BoxCheck};
use design::model_set::{BoxPlant, PlantSpec};
use report::compare::{Compared, LoopSummary};
use report::figure::Figure;
use serde::Serialize;
use std::time::Instant;

/// Points per box dimension of the live grid check.
pub const LIVE_GRID_POINTS: usize = 12;

/// One drawn model's loop, as `flexloop compare` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct ModelRow {
    /// Label, e.g. "k=10 M=0.3".
    pub label: String,
    /// Why it is drawn: "scenario", or the grid's worst point of a margin.
    pub role: String,
    /// Its colour in the figures, `#rrggbb`.
    pub color: String,
    /// "stable", "unstable" or "marginal" (closed loop, exact root count).
    pub stability: String,
    /// Headline gain margin (closest to 0 dB), dB.
    pub gain_margin_db: Option<f64>,
    /// Its frequency, rad/s.
    pub gain_margin_freq_rad_s: Option<f64>,
    /// Headline phase margin (smallest |PMᵢ|), degrees.
    pub phase_margin_deg: Option<f64>,
    /// Its frequency, rad/s.
    pub phase_margin_freq_rad_s: Option<f64>,
    /// Smallest delay margin over the gain crossovers, s.
    pub delay_margin_s: Option<f64>,
    /// Balanced disk margin α.
    pub disk_alpha: Option<f64>,
    /// Peak sensitivity ‖S‖∞.
    pub ms: Option<f64>,
    /// 2 % settling time of the reference step, s.
    pub settling_time_s: Option<f64>,
    /// Overshoot of the reference step, %.
    pub overshoot_pct: Option<f64>,
    /// Stable with GM and PM as required.
    pub meets_spec: bool,
    /// Every requirement of the design holds on this model.
    pub meets_requirements: bool,
}

impl ModelRow {
    fn of(label: &str, role: &str, index: usize, s: &LoopSummary) -> ModelRow {
        ModelRow {
            label: label.to_string(),
            role: role.to_string(),
            color: report::figure::model_color(index).hex(),
            stability: if s.marginal {
                "marginal".into()
            } else {
                format!("{:?}", s.stability).to_lowercase()
            },
            gain_margin_db: s.gain_margin_db,
            gain_margin_freq_rad_s: s.gain_margin_freq_rad_s,
            phase_margin_deg: s.phase_margin_deg,
            phase_margin_freq_rad_s: s.phase_margin_freq_rad_s,
            delay_margin_s: s.delay_margin_s,
            disk_alpha: s.disk_alpha,
            ms: s.ms,
            settling_time_s: s.settling_time_s,
            overshoot_pct: s.overshoot_pct,
            meets_spec: s.meets_spec,
            meets_requirements: s.meets_requirements,
        }
    }
}

/// One row of the certification table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Requirement name, as the checks name it.
    pub requirement: String,
    /// The bound, e.g. "≥ 20 dB".
    pub bound: String,
    /// The worst value over what was examined, in the requirement's unit.
    pub worst: Option<f64>,
    /// The worst value as text (4 significant digits), or why it is undefined.
    pub worst_text: String,
    /// Where it is worst, e.g. "k=10 M=1.2".
    pub at: String,
    /// "pass" / "fail" on a grid; "proved" / "violated" / "undecided" from the proof.
    pub verdict: String,
}

/// A grid check as a table.
#[derive(Debug, Clone, Serialize)]
pub struct GridTable {
    /// How the box was examined, in words.
    pub method: String,
    /// Each requirement's worst case.
    pub rows: Vec<Row>,
    /// Every requirement holds at every point examined.
    pub pass: bool,
}

impl GridTable {
    fn of(b: &BoxCheck) -> GridTable {
        let rows = b
            .worst
            .iter()
            .map(|w| Row {
                requirement: w.requirement.clone(),
                bound: w.required.clone(),
                worst: w.value,
                worst_text: w
                    .value
                    .map(|v| report::table::fmt_sig(v, 4))
                    .or(w.note.clone())
                    .unwrap_or_else(|| "undefined".into()),
                at: w.at.clone(),
                verdict: if w.pass { "pass" } else { "fail" }.into(),
            })
            .collect();
        GridTable { method: b.method.clone(), rows, pass: b.pass }
    }
}

/// The page's numbers and plots for one controller.
#[derive(Debug, Clone, Serialize)]
pub struct View {
    /// The parameter values evaluated.
    pub values: Vec<f64>,
    /// The controller's coefficients (descending powers of s).
    pub controller: design::result_file::ControllerCoefficients,
    /// The controller's parameters and derived quantities, with units.
    pub parameters: Vec<design::result_file::NamedValue>,
    /// A parameter outside the range a design searches.
    pub warnings: Vec<String>,
    /// The drawn models, scenarios first.
    pub models: Vec<ModelRow>,
    /// The box on the 12 × 12 grid (None without a continuous box).
    pub grid: Option<GridTable>,
    /// Bode, steps, Nyquist, pole-zero map, load response.
    pub figures: Vec<Figure>,
    /// Time to compute this view, ms.
    pub compute_ms: f64,
}

/// Evaluate the controller at `values` (see the module doc).
pub fn evaluate(wb: &Workbench, values: &[f64]) -> Result<View, String> {
    let start = Instant::now();
    let (c, result) = wb.at(values)?;
    let (req, objective) = (&result.requirements, result.objective);
    // The grid and the scenarios' loops at once (two cores: the grid's points
    // and the scenarios share them), then the grid's worst points beside.
    let (grid, scenarios) = rayon::join(
        || {
            wb.uncertainty_box
                .as_ref()
                .map(|bx| check_box(&c, bx, req, objective, LIVE_GRID_POINTS, 0))
                .transpose()
        },
        || report::compare::compare_on(&result, &wb.models),
    );
    let grid = grid.map_err(|e| e.to_string())?;
    let mut cmp = scenarios.map_err(|e| e.to_string())?;
    let mut drawn: Vec<Compared> = wb.models.clone();
    let mut roles = vec!["scenario".to_string(); drawn.len()];
    if let (Some(g), Some(bx)) = (&grid, &wb.uncertainty_box) {
        let mut extra = Vec::new();
        for (name, role) in [
            ("gain_margin_db", "worst gain margin on the grid"),
            ("phase_margin_deg", "worst phase margin on the grid"),
        ] {
            let Some(w) = g.worst.iter().find(|w| w.requirement == name) else { continue };
            if drawn.iter().chain(&extra).any(|m: &Compared| m.label == w.at) {
                continue;
            }
            let m = bx.model_at(&w.point).map_err(|e| e.to_string())?;
            extra.push(Compared { label: m.label, k_nm_per_rad: m.k, member: m.member });
            roles.push(role.to_string());
        }
        if !extra.is_empty() {
            cmp.models
                .extend(report::compare::compare_on(&result, &extra).map_err(|e| e.to_string())?.models);
            drawn.extend(extra);
        }
    }
    let all: Vec<usize> = (0..drawn.len()).collect();
    let loops = report::model_loops(&c, &drawn, &all).map_err(|e| e.to_string())?;
    let is_arm = matches!(result.plant, PlantSpec::FlexibleJoint(_));
    let mut figures = report::loop_figures(&cmp, &loops, is_arm).map_err(|e| e.to_string())?;
    figures.extend(report::disturbance_figure(&result, &c, &cmp, &loops).map_err(|e| e.to_string())?);
    {
        use rayon::prelude::*;
        figures.par_iter_mut().for_each(crate::thin::thin_figure);
    }
    let models = cmp
        .models
        .iter()
        .zip(&roles)
        .enumerate()
        .map(|(i, (m, role))| ModelRow::of(&m.label, role, i, &m.after))
        .collect();
    Ok(View {
        values: values.to_vec(),
        warnings: out_of_bounds(wb, values),
        controller: result.controller.clone(),
        parameters: result.parameters.clone(),
        models,
        grid: grid.as_ref().map(GridTable::of),
        figures,
        compute_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// Each value outside its parameter's search range, in words.
fn out_of_bounds(wb: &Workbench, values: &[f64]) -> Vec<String> {
    let units = wb.units();
    wb.parameters
        .iter()
        .zip(values)
        .zip(&units)
        .filter(|((p, &v), _)| !p.contains(v))
        .map(|((p, &v), unit)| {
            let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
            format!(
                "{} = {}{unit} lies outside [{}, {}]{unit}, the range a design searches",
                p.symbol,
                plant::fmt_g(v),
                plant::fmt_g(p.lower),
                plant::fmt_g(p.upper)
            )
        })
        .collect()
}

/// The proof over the box, as `flexloop certify` states it.
#[derive(Debug, Clone, Serialize)]
pub struct Proof {
    /// The parameter values proved (the page shows a proof only for the
    /// values its sliders hold).
    pub values: Vec<f64>,
    /// Every requirement proved.
    pub certified: bool,
    /// The certificate's one-line summary.
    pub summary: String,
    /// Stability, gain margin, phase margin: bound, proved lower bound or
    /// worst value seen, where, verdict ("proved", "violated", "undecided").
    pub rows: Vec<Row>,
    /// Time to prove, ms.
    pub compute_ms: f64,
}

impl Proof {
    fn of(cert: &BoxCertificate, values: &[f64], start: Instant) -> Proof {
        let rows = cert
            .requirements
            .iter()
            .map(|r| {
                let at = match (&r.worst_arm_point, &r.worst_point) {
                    // The angle only for a box that varies it (the local
                    // search leaves a fixed q0 = 0 at rounding noise).
                    (Some(p), _) if cert.arm_box.as_ref().is_some_and(|b| b.angle_max_rad > 0.0) => format!(
                        "k={} M={} q0={}",
                        plant::fmt_g(p.k_nm_per_rad),
                        plant::fmt_g(p.mass_kg),
                        plant::fmt_g(p.angle_rad)
                    ),
                    (Some(p), _) => {
                        format!("k={} M={}", plant::fmt_g(p.k_nm_per_rad), plant::fmt_g(p.mass_kg))
                    }
                    (None, Some(p)) => cert
                        .parameters
                        .iter()
                        .zip(p)
                        .map(|((n, _, _), v)| format!("{n}={}", plant::fmt_g(*v)))
                        .collect::<Vec<_>>()
                        .join(" "),
                    _ => String::new(),
                };
                let shown = if r.verdict == Verdict::Proved { r.worst_lower_bound } else { r.worst_observed };
                let worst_text = match (r.requirement.as_str(), shown) {
                    ("stability", _) => String::new(),
                    (_, Some(v)) if r.verdict == Verdict::Proved => {
                        format!("≥ {} {}", report::table::fmt_sig(v, 5), r.unit)
                    }
                    (_, Some(v)) => format!("{} {} seen", report::table::fmt_sig(v, 5), r.unit),
                    (_, None) if r.verdict == Verdict::Violated => "unstable".into(),
                    (_, None) => String::new(),
                };
                Row {
                    requirement: r.requirement.clone(),
                    bound: r.required.clone(),
                    worst: shown,
                    worst_text,
                    at,
                    verdict: r.verdict.to_string(),
                }
            })
            .collect();
        Proof {
            values: values.to_vec(),
            certified: cert.certified,
            summary: cert.summary.clone(),
            rows,
            compute_ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// Prove stability, GM and PM over the result's box for the controller at
/// `values` (None: no box the proof applies to, with the reason).
pub fn prove(wb: &Workbench, values: &[f64]) -> Result<Result<Proof, String>, String> {
    let start = Instant::now();
    let (c, result) = wb.at(values)?;
    Ok(certificate(&c, &result, wb).map(|cert| Proof::of(&cert, values, start)))
}

/// The box certificate of `c` over `result`'s box, by the proof a design's
/// certification and `flexloop certify` run ([`design::design::box_proof`]:
/// the arm's (k, M, angle) box, or a parametric plant's multilinear family);
/// Err with the reason when none applies.
fn certificate(
    c: &design::controller::Controller,
    result: &design::result_file::ResultFile,
    wb: &Workbench,
) -> Result<BoxCertificate, String> {
    let Some(bx) = &wb.uncertainty_box else {
        return Err("the result has no continuous uncertainty box to prove over".into());
    };
    match design::design::box_proof(c, bx, &result.requirements).map_err(|e| e.to_string())? {
        Some(cert) => Ok(cert),
        None => Err(match &bx.base {
            BoxPlant::Parametric(pp) => {
                format!("the proof does not apply: {}", pp.proof_obstacle().unwrap_or_default())
            }
            BoxPlant::Arm(_) => {
                "the box varies more than the arm's stiffness, mass and angle: the proof does not apply"
                    .into()
            }
        }),
    }
}

/// The nonlinear arm under the controller.
#[derive(Debug, Clone, Serialize)]
pub struct ArmView {
    /// The parameter values simulated.
    pub values: Vec<f64>,
    /// The figure (None: the plant is not the arm, or nothing could be simulated).
    pub figure: Option<Figure>,
    /// What is shown or why nothing is.
    pub note: String,
    /// Time to simulate, ms.
    pub compute_ms: f64,
}

/// The nonlinear arm: the largest planned move the design lists beside a step
/// of its size, or the reference steps of its scenarios.
pub fn arm(wb: &Workbench, values: &[f64]) -> Result<ArmView, String> {
    let start = Instant::now();
    let (c, result) = wb.at(values)?;
    let PlantSpec::FlexibleJoint(_) = &result.plant else {
        return Ok(ArmView {
            values: values.to_vec(),
            figure: None,
            note: "the plant is not the arm".into(),
            compute_ms: 0.0,
        });
    };
    let done = |mut figure: Option<Figure>, note: String| ArmView {
        values: values.to_vec(),
        figure: {
            figure.iter_mut().for_each(crate::thin::thin_figure);
            figure
        },
        note,
        compute_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    if let Some(f) = report::planned_move_figure(&result, &c).map_err(|e| e.to_string())? {
        return Ok(done(
            Some(f),
            "the largest planned move the design lists, beside a step of its size".into(),
        ));
    }
    let cmp = report::compare::compare_on(&result, &wb.models).map_err(|e| e.to_string())?;
    let all: Vec<usize> = (0..wb.models.len()).collect();
    let loops = report::model_loops(&c, &wb.models, &all).map_err(|e| e.to_string())?;
    let horizon = report::figures::horizon_s(&cmp);
    let step_rad = result.requirements.torque_step_rad;
    let opts = report::arm::ArmOptions {
        step_rad,
        default_torque_limit_nm: None,
        horizon_s: (3.0 * horizon).clamp(5.0, 120.0),
    };
    let (_, fig) = report::nonlinear_figure(&result, &c, &cmp, &loops, &opts, &wb.physical)
        .map_err(|e| e.to_string())?;
    let note =
        format!("reference steps of {} rad on the nonlinear arm of each scenario", plant::fmt_g(step_rad));
    Ok(done(fig, note))
}

/// Every requirement over the box, recomputed as `flexloop compare` does.
#[derive(Debug, Clone, Serialize)]
pub struct Certification {
    /// The parameter values certified.
    pub values: Vec<f64>,
    /// The grid with each worst case refined.
    pub grid: GridTable,
    /// The proof, when one applies.
    pub proof: Option<Proof>,
    /// The nonlinear arm's acceptance and the planned moves, in words, each
    /// with its verdict.
    pub arm: Vec<Row>,
    /// Everything passes (no requirement violated).
    pub pass: bool,
    /// Time, ms.
    pub compute_ms: f64,
}

/// Certify the controller at `values` over the box (see [`Certification`]).
pub fn certify(wb: &Workbench, values: &[f64]) -> Result<Certification, String> {
    let start = Instant::now();
    let (_, result) = wb.at(values)?;
    let cmp = report::compare::compare_models(&result, &wb.models).map_err(|e| e.to_string())?;
    let Some(r) = cmp.robustness else {
        return Err("the result has no continuous uncertainty box to certify over".into());
    };
    let mut arm = Vec::new();
    if let Some(n) = &r.nonlinear {
        // The slowest run; a run that never settles is the worst.
        let worst = n
            .runs
            .iter()
            .map(|r| r.settling_time_s.unwrap_or(f64::INFINITY))
            .fold(f64::NEG_INFINITY, f64::max);
        arm.push(Row {
            requirement: "nonlinear arm: 2 % settling".into(),
            bound: format!("≤ {} s", plant::fmt_g(n.acceptance.max_settling_time_s)),
            worst: Some(worst).filter(|v| v.is_finite()),
            worst_text: if worst.is_finite() {
                report::table::fmt_sig(worst, 4)
            } else {
                "never settles".into()
            },
            at: format!("{} runs", n.runs.len()),
            verdict: if n.pass { "pass" } else { "fail" }.into(),
        });
    }
    for m in r.moves.iter().flatten() {
        arm.push(Row {
            requirement: format!("planned move 0 → {} rad", plant::fmt_g(m.to_rad)),
            bound: "settling and overshoot bounds".into(),
            worst: None,
            worst_text: m.refused.clone().unwrap_or_default(),
            at: String::new(),
            verdict: if m.pass { "pass" } else { "fail" }.into(),
        });
    }
    Ok(Certification {
        values: values.to_vec(),
        grid: GridTable::of(&r.box_check),
        proof: r.box_proof.as_ref().map(|p| Proof::of(p, values, start)),
        arm,
        pass: r.pass,
        compute_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}
