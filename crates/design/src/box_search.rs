//! The worst case of every requirement over the continuous uncertainty box
//! (the approach MATLAB `systune` takes for uncertain models: design on
//! scenarios, search the box for the worst point, add it, re-solve).
//!
//! For a fixed controller, every point of a grid over the box (n values per
//! searched axis, both ends included, times every listed value; the payload,
//! length and angle intervals form one gravity axis, see
//! [`crate::model_set`]) is judged by the acceptance rule ([`acceptance`]) —
//! the same exact checks as a single model. Per requirement the grid point with the largest signed
//! normalized distance to its bound ([`crate::evaluate::Check::margin`],
//! positive = violated) is then refined by a compass search over the
//! continuous coordinates (steps of half a grid cell, halved on failure), so
//! a worst case between grid points is located, not just bracketed. The
//! objective (e.g. the reference settling time) is refined the same way.
//!
//! This is a search, not a proof: an instability island narrower than a grid
//! cell away from every refined point can be missed. The box certificate
//! ([`crate::box_certify`]) decides stability and the margins over the whole
//! box where it applies; the result says which method stands behind
//! "certified".

use crate::controller::Controller;
use crate::evaluate::{acceptance_member, ModelEvaluation};
use crate::model_set::{ParamPoint, UncertaintyBox};
use crate::spec::{Objective, Requirements};
use plant::PlantError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the box is searched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoxSearchSettings {
    /// Grid values per continuous dimension during the design rounds (≥ 2).
    pub grid_points: usize,
    /// Grid values per continuous dimension of the final certification (≥ 2).
    pub final_grid_points: usize,
    /// Evaluations of the compass search per refined worst case.
    pub refine_evaluations: usize,
    /// Most design rounds that add the box's worst points as scenarios.
    pub max_rounds: usize,
}

impl Default for BoxSearchSettings {
    fn default() -> Self {
        BoxSearchSettings { grid_points: 7, final_grid_points: 12, refine_evaluations: 24, max_rounds: 5 }
    }
}

impl BoxSearchSettings {
    /// Check the numbers make sense; the error names the field and value.
    pub fn validate(&self) -> Result<(), crate::error::InputError> {
        for (name, v, lo, hi) in [
            ("grid_points", self.grid_points, 2, 200),
            ("final_grid_points", self.final_grid_points, 2, 1000),
            ("refine_evaluations", self.refine_evaluations, 0, 10_000),
            ("max_rounds", self.max_rounds, 0, 100),
        ] {
            if v < lo || v > hi {
                return Err(crate::error::InputError::invalid(
                    format!("design.box_search.{name}"),
                    v,
                    &format!("must be {lo} to {hi}"),
                ));
            }
        }
        Ok(())
    }
}

/// Where a requirement is worst over the box, and by how much.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstCase {
    /// Requirement name (as in the per-model checks), or "objective".
    pub requirement: String,
    /// The bound, as the checks print it.
    pub required: String,
    /// Worst achieved value in the requirement's unit (None: undefined there, see `note`).
    pub value: Option<f64>,
    /// Signed normalized distance to the bound at that point (> 0: violated).
    pub margin: f64,
    /// The requirement holds at every point examined.
    pub pass: bool,
    /// The parameter point where it is worst.
    pub point: ParamPoint,
    /// Label of that point, e.g. "k=10 M=1.2".
    pub at: String,
    /// The check's note at that point.
    pub note: Option<String>,
}

/// The box as checked for one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxCheck {
    /// Grid values per continuous dimension.
    pub grid_points_per_dim: usize,
    /// Grid points evaluated.
    pub grid_evaluations: usize,
    /// Further evaluations of the refinement.
    pub refine_evaluations: usize,
    /// Points where the evaluation itself failed (counted as failures).
    pub errors: usize,
    /// Worst case of each requirement, in the order of the checks.
    pub worst: Vec<WorstCase>,
    /// Worst objective over the points examined (None when undefined somewhere).
    pub worst_objective: Option<WorstCase>,
    /// Every requirement holds at every point examined.
    pub pass: bool,
    /// How it was checked, in words.
    pub method: String,
}

impl BoxCheck {
    /// The failing worst cases.
    pub fn failing(&self) -> impl Iterator<Item = &WorstCase> {
        self.worst.iter().filter(|w| !w.pass)
    }
}

/// Evaluate `c` over the grid of `bx` and refine every worst case (module doc).
pub fn check_box(
    c: &Controller,
    bx: &UncertaintyBox,
    req: &Requirements,
    objective: Objective,
    grid_points: usize,
    refine_evaluations: usize,
) -> Result<BoxCheck, PlantError> {
    let points = bx.grid(grid_points);
    let evals: Vec<(ParamPoint, Option<ModelEvaluation>)> = points
        .into_par_iter()
        .map(|pt| {
            let ev = eval_at(c, bx, &pt, req, objective);
            (pt, ev)
        })
        .collect();
    let grid_evaluations = evals.len();
    let errors = evals.iter().filter(|(_, e)| e.is_none()).count();
    let ok: Vec<(&ParamPoint, &ModelEvaluation)> =
        evals.iter().filter_map(|(p, e)| e.as_ref().map(|e| (p, e))).collect();
    let Some((_, first)) = ok.first() else {
        return Err(PlantError::Invalid {
            field: "models".into(),
            message: format!("no point of the {grid_evaluations}-point grid over the box could be evaluated"),
        });
    };
    let names: Vec<&'static str> = first.checks.iter().map(|c| c.requirement).collect();
    let mut worst = Vec::new();
    let mut refined = 0;
    for name in names {
        let margin_of =
            |e: &ModelEvaluation| e.checks.iter().find(|c| c.requirement == name).map(|c| c.margin);
        let Some((p0, e0)) = ok
            .iter()
            .filter(|(_, e)| margin_of(e).is_some())
            .max_by(|a, b| margin_of(a.1).unwrap_or(f64::MIN).total_cmp(&margin_of(b.1).unwrap_or(f64::MIN)))
        else {
            continue;
        };
        let score = |e: &ModelEvaluation| margin_of(e).unwrap_or(f64::MIN);
        let (pt, ev, n) = refine(
            c,
            bx,
            req,
            objective,
            (*p0).clone(),
            (*e0).clone(),
            grid_points,
            refine_evaluations,
            &score,
        );
        refined += n;
        let ck = ev.checks.iter().find(|c| c.requirement == name).cloned().unwrap_or_else(|| {
            e0.checks
                .iter()
                .find(|c| c.requirement == name)
                .cloned()
                .expect("the check exists at its grid point")
        });
        worst.push(WorstCase {
            requirement: name.to_string(),
            required: ck.required.clone(),
            value: ck.achieved,
            margin: ck.margin,
            pass: ck.pass,
            at: pt.label(),
            point: pt,
            note: ck.note.clone(),
        });
    }
    // The objective: its largest value (undefined counts as worst).
    let obj = |e: &ModelEvaluation| e.objective(objective).unwrap_or(f64::INFINITY);
    let worst_objective = ok.iter().max_by(|a, b| obj(a.1).total_cmp(&obj(b.1))).map(|(p, e)| {
        let (pt, ev, n) =
            refine(c, bx, req, objective, (*p).clone(), (*e).clone(), grid_points, refine_evaluations, &obj);
        refined += n;
        let v = ev.objective(objective);
        WorstCase {
            requirement: "objective".into(),
            required: format!("minimized: {objective:?}"),
            value: v,
            margin: 0.0,
            pass: true,
            at: pt.label(),
            point: pt,
            note: if v.is_none() { Some("undefined (never settles or not computed)".into()) } else { None },
        }
    });
    let pass = errors == 0 && worst.iter().all(|w| w.pass);
    let axes = bx.grid_axes();
    let method = format!(
        "checked on a {} grid ({grid_evaluations} points{}{}), {}",
        if axes == 0 { "list".to_string() } else { vec![grid_points.to_string(); axes].join(" × ") },
        if bx.lists.is_empty() { String::new() } else { " with every listed value".into() },
        if bx.has_gravity_axis() { ", payload and angle along one axis of M·l·cos q0" } else { "" },
        if refine_evaluations == 0 {
            "the grid points only (no refinement)".to_string()
        } else {
            format!("each requirement's worst point refined by compass search ({refined} evaluations)")
        }
    );
    Ok(BoxCheck {
        grid_points_per_dim: grid_points,
        grid_evaluations,
        refine_evaluations: refined,
        errors,
        worst,
        worst_objective: worst_objective.filter(|w| w.value.is_some() || errors == 0),
        pass,
        method,
    })
}

fn eval_at(
    c: &Controller,
    bx: &UncertaintyBox,
    pt: &ParamPoint,
    req: &Requirements,
    objective: Objective,
) -> Option<ModelEvaluation> {
    let m = bx.model_at(pt).ok()?;
    acceptance_member(c, &m.member, req, objective).ok()
}

/// Compass search maximizing `score` over the continuous coordinates, from a
/// grid point, with steps of half a grid cell halved on failure; at most
/// `budget` evaluations. Returns the best point, its evaluation and the
/// evaluations used.
#[allow(clippy::too_many_arguments)] // one call site per kind of worst case; a struct would only rename them
fn refine(
    c: &Controller,
    bx: &UncertaintyBox,
    req: &Requirements,
    objective: Objective,
    mut pt: ParamPoint,
    mut ev: ModelEvaluation,
    grid_points: usize,
    budget: usize,
    score: &dyn Fn(&ModelEvaluation) -> f64,
) -> (ParamPoint, ModelEvaluation, usize) {
    let dims: Vec<(usize, f64)> = bx
        .dims
        .iter()
        .filter(|d| d.interval.from < d.interval.to)
        .filter_map(|d| {
            let idx = pt.values.iter().position(|(p, _)| *p == d.param)?;
            Some((idx, 0.5 * (d.interval.to - d.interval.from) / (grid_points.max(2) - 1) as f64))
        })
        .collect();
    if dims.is_empty() || budget == 0 {
        return (pt, ev, 0);
    }
    let mut best = score(&ev);
    let mut steps: Vec<f64> = dims.iter().map(|d| d.1).collect();
    let mut used = 0;
    while used < budget && steps.iter().any(|&s| s > 0.0) {
        let mut improved = false;
        for (j, &(idx, _)) in dims.iter().enumerate() {
            for dir in [1.0, -1.0] {
                if used >= budget {
                    break;
                }
                let mut cand = pt.clone();
                cand.values[idx].1 += dir * steps[j];
                bx.clamp(&mut cand);
                if cand.values[idx].1 == pt.values[idx].1 {
                    continue;
                }
                used += 1;
                if let Some(e) = eval_at(c, bx, &cand, req, objective) {
                    let s = score(&e);
                    if s > best {
                        best = s;
                        pt = cand;
                        ev = e;
                        improved = true;
                        break;
                    }
                }
            }
        }
        if !improved {
            for s in steps.iter_mut() {
                *s *= 0.5;
            }
            if steps.iter().zip(&dims).all(|(s, d)| *s < 1e-3 * d.1) {
                break;
            }
        }
    }
    (pt, ev, used)
}
