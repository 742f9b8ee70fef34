//! report: the before/after comparison of a design and its self-contained
//! reports (HTML with inline SVG, Markdown, PNG and SVG plots).
//!
//! Data flows one way: a design result ([`design::result_file::ResultFile`])
//! → [`mod@compare`] (margins, step metrics, damping, recomputed with the plant
//! crate) and [`arm`] (the nonlinear arm) → [`figures`] (what each plot
//! shows, as [`figure::Figure`] data) → [`plot`] (drawing) and [`document`]
//! (HTML and Markdown). Nothing here writes files: [`build`] returns the
//! files' names and bytes, and the caller writes them.

pub mod arm;
pub mod compare;
pub mod document;
pub mod error;
pub mod figure;
pub mod figures;
pub mod glyphs;
pub mod plot;
pub mod robustness;
pub mod table;

pub use compare::{compare, Comparison};
pub use error::ReportError;
/// The PNG codec the plots are encoded with, for callers that read them back
/// (the end-to-end tests decode the PNGs and a browser screenshot with it).
pub use png;

use design::result_file::ResultFile;

/// Settings of a report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReportOptions {
    /// Motor torque limit for the nonlinear arm when the plant spec has none, N·m.
    pub torque_limit_nm: Option<f64>,
    /// Reference step of the nonlinear run, rad (default: the requirements'
    /// `torque_step_rad`).
    pub step_rad: Option<f64>,
    /// Full physical parameters of each model, by model index, when the
    /// result file carries them (`models[i].physical` and
    /// `models[i].operating_angle_rad`); a missing entry or None falls back to
    /// the nominal plant with the model's stiffness.
    pub physical: Vec<Option<arm::PhysicalModel>>,
}

/// Read `models[i].physical` (a flexible-joint parameter object) and
/// `models[i].operating_angle_rad` (rad, 0 when absent) of every model from
/// the result file's JSON text; a model without `physical`, or with one that
/// does not parse, gets None.
pub fn physical_from_json(text: &str) -> Vec<Option<arm::PhysicalModel>> {
    let v: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(_) => return Vec::new(),
    };
    v.get("models")
        .and_then(|m| m.as_array())
        .map(|ms| {
            ms.iter()
                .map(|m| {
                    let arm = m.get("physical").and_then(|p| serde_json::from_value(p.clone()).ok())?;
                    let angle = m.get("operating_angle_rad").and_then(|a| a.as_f64()).unwrap_or(0.0);
                    Some(arm::PhysicalModel { arm, operating_angle_rad: angle })
                })
                .collect()
        })
        .unwrap_or_default()
}

/// One output file: name relative to the report directory, and contents.
#[derive(Debug, Clone)]
pub struct OutputFile {
    /// File name, e.g. "bode.png".
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
}

/// A built report.
#[derive(Debug, Clone)]
pub struct Report {
    /// The recomputed comparison.
    pub comparison: Comparison,
    /// The nonlinear runs (of the shown models, flexible-joint plants only).
    pub runs: Vec<arm::ArmRun>,
    /// Indices of the models drawn in the plots (all up to
    /// [`figures::MAX_SHOWN_MODELS`], else a selection: [`figures::shown_models`]).
    pub shown: Vec<usize>,
    /// Every figure and where its panels were drawn in its PNG.
    pub layouts: Vec<(figure::Figure, Vec<figure::PanelLayout>)>,
    /// Every file of the report: report.html, summary.md, comparison.json and
    /// each plot as .svg and .png.
    pub files: Vec<OutputFile>,
}

/// Name of the HTML page in the report directory.
pub const HTML_FILE: &str = "report.html";
/// Name of the Markdown summary.
pub const MARKDOWN_FILE: &str = "summary.md";
/// Name of the comparison as JSON.
pub const JSON_FILE: &str = "comparison.json";

/// The planned-move figure of the largest move `requirements.move.to_rad`
/// lists (None without one, or when the move is refused).
pub fn planned_move_figure(
    result: &ResultFile,
    c: &design::controller::Controller,
) -> Result<Option<figure::Figure>, ReportError> {
    let (Some(acc), design::model_set::PlantSpec::FlexibleJoint(base)) =
        (&result.requirements.moves, &result.plant)
    else {
        return Ok(None);
    };
    let Some(&to) = acc.to_rad.iter().max_by(|a, b| a.abs().total_cmp(&b.abs())) else { return Ok(None) };
    let bx = result.uncertainty_box()?;
    let req = design::moves::MoveRequest {
        from_rad: 0.0,
        to_rad: to,
        duration_s: None,
        torque_fraction: design::moves::DEFAULT_TORQUE_FRACTION,
    };
    let Ok(rep) = design::moves::run_move(c, base, bx.as_ref(), None, &req, acc) else { return Ok(None) };
    let t = rep.trajectory.duration_s;
    let horizon = (3.0 * t).max(t + 1.5);
    let t_out: Vec<f64> = (0..=1500).map(|i| horizon * i as f64 / 1500.0).collect();
    let opts = plant::OdeOptions { rtol: 1e-8, atol: 1e-10, max_steps: 2_000_000, ..Default::default() };
    let trajectory = plant::RestToRest::new(0.0, to, t)?;
    let model = rep.feedforward.arm();
    let mut curves = Vec::new();
    for run in &rep.runs {
        let arm =
            plant::FlexibleJoint { k_nm_per_rad: run.k_nm_per_rad, mass_kg: run.mass_kg, ..base.clone() };
        let law = plant::MoveLaw {
            feedback: c.feedback(),
            trajectory,
            model: &model,
            feedforward: true,
            tracking_time_s: None,
        };
        let Ok(planned) = arm.simulate_move(&law, &t_out, &opts) else { continue };
        let step = design::nonlinear::simulate(c, &arm, to, &t_out, &opts).ok();
        curves.push(figures::MoveCurves { label: run.label.clone(), planned, step });
    }
    Ok((!curves.is_empty())
        .then(|| figures::planned_move(&curves, to, t, (model.k_nm_per_rad, model.mass_kg), horizon)))
}

/// The loops under `c` of the models at positions `shown` of `models`.
pub fn model_loops(
    c: &design::controller::Controller,
    models: &[compare::Compared],
    shown: &[usize],
) -> Result<Vec<figures::ModelLoops>, ReportError> {
    shown
        .iter()
        .map(|&i| {
            let m = &models[i];
            let member = m.member.clone();
            let g = member.controlled()?;
            let l = c.loop_gain(&member)?;
            let reference = c.closed_loop_of(&member, l.clone())?.reference;
            let channels = if c.feedback().len() > 1 {
                let names = ["C_link·G_link", "C_motor·G_motor"];
                c.feedback()
                    .iter()
                    .enumerate()
                    .map(|(j, cj)| {
                        let name = names.get(j).map_or(format!("C{j}·G{j}"), |n| n.to_string());
                        Ok((name, cj.series(&member.transfer_function(j)?)))
                    })
                    .collect::<Result<Vec<_>, plant::PlantError>>()?
            } else {
                Vec::new()
            };
            Ok(figures::ModelLoops { label: m.label.clone(), index: i, l, reference, channels, member, g })
        })
        .collect()
}

/// The figures of the linear loops `loops` (their models in `cmp`): Bode, each
/// channel's loop (a controller on several signals), the closed-loop steps,
/// Nyquist, pole-zero map.
pub fn loop_figures(
    cmp: &Comparison,
    loops: &[figures::ModelLoops],
    is_arm: bool,
) -> Result<Vec<figure::Figure>, ReportError> {
    let signals = if is_arm { figures::Signals::arm() } else { figures::Signals::generic() };
    let horizon = figures::horizon_s(cmp);
    let tail = figures::tail_horizon_s(cmp, loops, horizon);
    let mut figs = vec![
        figures::bode(cmp, loops)?,
        figures::step(cmp, loops, horizon, tail, &signals)?,
        figures::nyquist(cmp, loops)?,
        figures::pole_zero(cmp, loops)?,
    ];
    if let Some(f) = figures::channels(cmp, loops)? {
        figs.insert(1, f);
    }
    Ok(figs)
}

/// The load-disturbance responses of `loops` under `c`, watched long enough
/// to see them ring (three times the settling bound, ≥ 30 s), when `result`
/// has an uncertainty box or a disturbance requirement (None otherwise).
pub fn disturbance_figure(
    result: &ResultFile,
    c: &design::controller::Controller,
    cmp: &Comparison,
    loops: &[figures::ModelLoops],
) -> Result<Option<figure::Figure>, ReportError> {
    let q = &result.requirements;
    if result.uncertainty_box.is_none()
        && q.max_disturbance_settling_s.is_none()
        && q.max_disturbance_control.is_none()
    {
        return Ok(None);
    }
    let h = (3.0 * q.max_disturbance_settling_s.unwrap_or(10.0)).max(30.0);
    let order = figures::worst_last(cmp, loops);
    let arm = matches!(result.plant, design::model_set::PlantSpec::FlexibleJoint(_));
    Ok(Some(robustness::disturbance(c, loops, &order, h, q, arm)?))
}

/// The reference steps of the nonlinear arm (a flexible-joint result) of the
/// models of `loops` under `c` (positions in `result.models`), and their
/// figure, drawn in the loops' order, the least robust model last (None when
/// no run could be simulated); no runs for another plant.
pub fn nonlinear_figure(
    result: &ResultFile,
    c: &design::controller::Controller,
    cmp: &Comparison,
    loops: &[figures::ModelLoops],
    opts: &arm::ArmOptions,
    physical: &[Option<arm::PhysicalModel>],
) -> Result<(Vec<arm::ArmRun>, Option<figure::Figure>), ReportError> {
    if !matches!(result.plant, design::model_set::PlantSpec::FlexibleJoint(_)) {
        return Ok((Vec::new(), None));
    }
    let shown: Vec<usize> = loops.iter().map(|l| l.index).collect();
    let runs = arm::simulate_all(result, c, opts, &shown, physical)?;
    if !runs.iter().any(|r| r.nonlinear.is_some()) {
        return Ok((runs, None));
    }
    let order: Vec<usize> = figures::worst_last(cmp, loops)
        .into_iter()
        .filter_map(|i| runs.iter().position(|r| r.label == loops[i].label))
        .collect();
    let fig = figures::nonlinear(&runs, opts.horizon_s, &order);
    Ok((runs, Some(fig)))
}

/// Build the whole report of `result` (`source` names it in the documents).
pub fn build(result: &ResultFile, source: &str, opts: &ReportOptions) -> Result<Report, ReportError> {
    let models = compare::result_models(result)?;
    let comparison = compare::compare_models(result, &models)?;
    let c = result.controller()?;
    let shown = figures::shown_models(&comparison, figures::MAX_SHOWN_MODELS);
    let loops = model_loops(&c, &models, &shown)?;
    let is_arm = matches!(result.plant, design::model_set::PlantSpec::FlexibleJoint(_));
    let horizon = figures::horizon_s(&comparison);
    let step_rad = opts.step_rad.unwrap_or(result.requirements.torque_step_rad);
    if !(step_rad.is_finite() && step_rad != 0.0) {
        return Err(ReportError::Option {
            option: "step",
            message: format!("{step_rad} rad is not a usable reference step"),
        });
    }
    if let Some(t) = opts.torque_limit_nm {
        if !(t.is_finite() && t > 0.0) {
            return Err(ReportError::Option {
                option: "torque limit",
                message: format!("{t} N·m is invalid (must be finite and > 0)"),
            });
        }
    }
    // The nonlinear arm is watched longer: gravity (sin qa) is only undone by the integral action.
    let arm_horizon = (3.0 * horizon).clamp(5.0, 120.0);
    let arm_opts =
        arm::ArmOptions { step_rad, default_torque_limit_nm: opts.torque_limit_nm, horizon_s: arm_horizon };
    let (runs, nonlinear) = nonlinear_figure(result, &c, &comparison, &loops, &arm_opts, &opts.physical)?;
    let mut figs = loop_figures(&comparison, &loops, is_arm)?;
    figs.extend(nonlinear);
    // The largest listed planned move beside a step of its size.
    if let (Some(f), true) = (planned_move_figure(result, &c)?, is_arm) {
        figs.push(f);
    }
    // Over the box: heat maps, and the load-disturbance responses watched
    // long enough to see them ring (three times the settling bound, ≥ 30 s).
    if let Some(f) = robustness::heat_maps(result, &c)? {
        figs.push(f);
    }
    if let Some(f) = disturbance_figure(result, &c, &comparison, &loops)? {
        figs.push(f);
    }
    let mut files = Vec::new();
    let mut rendered = Vec::new();
    let mut layouts = Vec::new();
    for f in figs {
        let svg = plot::render_svg(&f).map_err(ReportError::Render)?;
        let (png, layout) = plot::render_png_layout(&f).map_err(ReportError::Render)?;
        layouts.push((f.clone(), layout));
        files.push(OutputFile { name: format!("{}.svg", f.name), bytes: svg.clone().into_bytes() });
        files.push(OutputFile { name: format!("{}.png", f.name), bytes: png });
        rendered.push((f, svg));
    }
    let content = document::Content {
        source,
        result,
        comparison: &comparison,
        runs: &runs,
        figures: &rendered,
        shown: &shown,
        physical: &opts.physical,
    };
    files.push(OutputFile { name: HTML_FILE.into(), bytes: document::html(&content).into_bytes() });
    files.push(OutputFile { name: MARKDOWN_FILE.into(), bytes: document::markdown(&content).into_bytes() });
    let json = serde_json::to_string_pretty(&comparison).map_err(|e| ReportError::Render(e.to_string()))?;
    files.push(OutputFile { name: JSON_FILE.into(), bytes: json.into_bytes() });
    Ok(Report { comparison, runs, shown, layouts, files })
}
