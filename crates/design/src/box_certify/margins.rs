//! Gain and phase margins over the box: exact margins at points, the
//! observed worst case on a grid, the proof that a margin level holds
//! (zero exclusion of the extended families `D + τN` and `D + e^(−jθ)N`),
//! the bracket of the worst case, and the failing region of a violated margin.

use super::certificate::{FailingRegion, ProofCost, RequirementResult, SubBox, Verdict};
use super::exclusion::{corners, Ctx, Multiplier};
use super::family::MultilinearFamily;
use super::subdivision::{branch_and_bound, full_box, rel_widths, split_widest, volume_fraction};
use super::{
    grid_per_axis, Budget, BRACKET_BUDGET, MARGIN_REGION_REL_WIDTH, MAX_ARC_RAD, MAX_LISTED_BOXES,
    MAX_REGION_BOXES,
};
use crate::family::widen;
use plant::margins;
use plant::{PlantError, Stability};

/// Margins of the loop at a point: (stable, min |GM_i| dB, min |PM_i| deg, Ms, disk GM dB, disk PM deg).
pub(super) struct PointMargins {
    pub(super) stable: bool,
    pub(super) gm_db: f64,
    pub(super) pm_deg: f64,
    pub(super) ms: Option<f64>,
    pub(super) disk_gm_db: Option<f64>,
    pub(super) disk_pm_deg: Option<f64>,
}

pub(super) fn point_margins(fam: &MultilinearFamily, p: &[f64]) -> Result<PointMargins, PlantError> {
    let l = fam.loop_tf(p)?;
    let m = margins(&l)?;
    let stable = m.closed_loop_stability == Stability::Stable && !m.marginal;
    let gm_db = m.phase_crossovers.iter().map(|c| c.gain_margin_db.abs()).fold(f64::INFINITY, f64::min);
    let gm_db = m.band_gain_margins.iter().fold(gm_db, |acc, b| {
        if b.min_gain_margin_db <= 0.0 && b.max_gain_margin_db >= 0.0 {
            0.0
        } else {
            acc.min(b.min_gain_margin_db.abs()).min(b.max_gain_margin_db.abs())
        }
    });
    let pm_deg = m.gain_crossovers.iter().map(|c| c.phase_margin_deg.abs()).fold(f64::INFINITY, f64::min);
    Ok(PointMargins {
        stable,
        gm_db,
        pm_deg,
        ms: m.ms,
        disk_gm_db: m.disk_margin.as_ref().map(|d| d.gain_margin_db),
        disk_pm_deg: m.disk_margin.as_ref().map(|d| d.phase_margin_deg),
    })
}

pub(super) fn grid_points(ranges: &[(f64, f64)], n: usize) -> Vec<Vec<f64>> {
    let mut pts = vec![Vec::new()];
    for &(a, b) in ranges {
        let vals: Vec<f64> =
            if a < b { (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect() } else { vec![a] };
        pts = pts.iter().flat_map(|p| vals.iter().map(move |v| [p.clone(), vec![*v]].concat())).collect();
    }
    pts
}

/// Observed worst of a margin (by `pick`) over a grid, refined by a compass
/// search around the worst grid point. Returns (value, point).
fn observed_worst(
    fam: &MultilinearFamily,
    grid: &[(Vec<f64>, PointMargins)],
    pick: fn(&PointMargins) -> f64,
    cost: &mut ProofCost,
) -> Result<(f64, Vec<f64>), PlantError> {
    let (mut best_p, mut best_v) = (grid[0].0.clone(), f64::INFINITY);
    for (p, m) in grid {
        let v = pick(m);
        if v < best_v {
            best_v = v;
            best_p = p.clone();
        }
    }
    if !best_v.is_finite() {
        return Ok((best_v, best_p));
    }
    let n = grid_per_axis(fam.ranges.len());
    let mut step: Vec<f64> = fam.ranges.iter().map(|(a, b)| (b - a) / (n - 1) as f64).collect();
    for _ in 0..40 {
        let mut improved = false;
        for ax in 0..step.len() {
            for sgn in [-1.0, 1.0] {
                let mut q = best_p.clone();
                q[ax] = (q[ax] + sgn * step[ax]).clamp(fam.ranges[ax].0, fam.ranges[ax].1);
                if q == best_p {
                    continue;
                }
                cost.point_evaluations += 1;
                let m = point_margins(fam, &q)?;
                if m.stable && pick(&m) < best_v {
                    best_v = pick(&m);
                    best_p = q;
                    improved = true;
                }
            }
        }
        if !improved {
            step.iter_mut().for_each(|s| *s *= 0.5);
            if step.iter().zip(&fam.ranges).all(|(s, (a, b))| *s <= 1e-6 * (b - a)) {
                break;
            }
        }
    }
    Ok((best_v, best_p))
}

/// Decide a margin family at `level` (dB for Gain, degrees for Phase).
pub(super) enum LevelOutcome {
    Proved,
    Witness(Vec<f64>, f64),
    Undecided,
}

pub(super) fn prove_level(
    ctx_fam: &MultilinearFamily,
    w0: f64,
    mult: Multiplier,
    level: f64,
    pick: fn(&PointMargins) -> f64,
    cost: &mut ProofCost,
    budget: Budget,
) -> Result<LevelOutcome, PlantError> {
    let (extra, initial_split) = match mult {
        // The multiplier ranges are widened outward (a few ulps) so that the
        // exact range proved contains the level's.
        Multiplier::Gain => {
            let t = 10f64.powf(level / 20.0);
            ((widen(1.0 / t, 4, true), widen(t, 4, false)), 1usize)
        }
        Multiplier::Phase => {
            let th = level.to_radians() * (1.0 + 1e-14);
            ((-th, th), ((2.0 * th) / MAX_ARC_RAD).ceil().max(1.0) as usize)
        }
        Multiplier::None => unreachable!("margin levels need a multiplier"),
    };
    let full = full_box(ctx_fam, Some(extra));
    let np = ctx_fam.ranges.len();
    let initial: Vec<SubBox> = (0..initial_split)
        .map(|i| {
            let mut b = full.clone();
            let (a, c) = extra;
            b.lo[np] = a + (c - a) * i as f64 / initial_split as f64;
            b.hi[np] = a + (c - a) * (i + 1) as f64 / initial_split as f64;
            b
        })
        .collect();
    let ctx = Ctx { fam: ctx_fam, w0, mult };
    let mut wit = |p: &[f64]| -> Result<Option<f64>, PlantError> {
        let m = point_margins(ctx_fam, p)?;
        let v = pick(&m);
        Ok(if !m.stable || v < level { Some(v) } else { None })
    };
    let r = branch_and_bound(&ctx, &full, initial, &mut wit, true, budget)?;
    cost.add(&r.cost);
    Ok(match (r.witness, r.undecided.is_empty()) {
        (Some((p, v)), _) => LevelOutcome::Witness(p, v),
        (None, true) => LevelOutcome::Proved,
        (None, false) => LevelOutcome::Undecided,
    })
}

pub(super) struct MarginSpec {
    pub(super) name: &'static str,
    pub(super) unit: &'static str,
    pub(super) required: f64,
    pub(super) bracket: f64,
    pub(super) cap: f64,
    pub(super) mult: Multiplier,
    pub(super) pick: fn(&PointMargins) -> f64,
}

pub(super) fn certify_margin(
    fam: &MultilinearFamily,
    w0: f64,
    spec: &MarginSpec,
    grid: &[(Vec<f64>, PointMargins)],
    stability_result: &RequirementResult,
    region: bool,
    budget: Budget,
) -> Result<RequirementResult, PlantError> {
    let bracket = Budget {
        boxes: BRACKET_BUDGET.boxes.min(budget.boxes),
        exact_pair_tests: BRACKET_BUDGET.exact_pair_tests.min(budget.exact_pair_tests),
    };
    let stability = stability_result.verdict;
    let mut cost = ProofCost::default();
    let required = match spec.mult {
        Multiplier::Gain => format!("GM >= {} dB at every phase crossover (upper and lower)", spec.required),
        _ => format!("|PM| >= {} deg at every gain crossover", spec.required),
    };
    let mut res = RequirementResult {
        requirement: spec.name.into(),
        required,
        verdict: Verdict::Undecided,
        unit: spec.unit.into(),
        worst_observed: None,
        worst_lower_bound: None,
        worst_point: None,
        worst_arm_point: None,
        failing_region: None,
        method: String::new(),
        cost,
        time_s: 0.0,
    };
    let stable_grid: Vec<&(Vec<f64>, PointMargins)> = grid.iter().filter(|(_, m)| m.stable).collect();
    if stability != Verdict::Proved {
        // Observed worst over the stable grid points only; no proof without stability.
        if let Some((p, m)) =
            stable_grid.iter().min_by(|a, b| (spec.pick)(&a.1).total_cmp(&(spec.pick)(&b.1)))
        {
            res.worst_observed = Some((spec.pick)(m));
            res.worst_point = Some(p.clone());
        }
        res.verdict = stability;
        if stability == Verdict::Violated {
            // A margin is only a margin of a stable loop: the worst case is
            // the unstable point, not the smallest margin elsewhere.
            let seen = res.worst_observed.take();
            res.worst_point = stability_result.worst_point.clone();
            res.method = format!(
                "violated: the closed loop is unstable at a point of the box (no margin there); {}",
                match seen {
                    Some(v) => format!(
                        "the smallest margin over the stable points of a {}-point grid is {} {}",
                        grid.len(),
                        fmt_num(v),
                        spec.unit
                    ),
                    None => format!("no point of the {}-point grid is stable", grid.len()),
                }
            );
        } else {
            res.method = format!(
                "not attempted: the closed loop is not proved stable over the box ({stability}); worst over the stable points of a {}-point grid",
                grid.len()
            );
        }
        return Ok(res);
    }
    let (mut v, mut p) = observed_worst(fam, grid, spec.pick, &mut cost)?;
    if spec.required <= 0.0 {
        // A margin of at least 0 holds trivially once the loop is stable.
        res.verdict = Verdict::Proved;
        res.worst_observed = Some(v);
        res.worst_lower_bound = Some(0.0);
        res.worst_point = Some(p);
        res.method = "trivial: a requirement of 0 holds wherever the closed loop is stable (proved above); worst observed at a point".into();
        res.cost = cost;
        return Ok(res);
    }
    let mut attempts = Vec::new();
    let mut verdict = Verdict::Undecided;
    let mut lower = None;
    for _ in 0..6 {
        if v < spec.required {
            verdict = Verdict::Violated;
            // Bracket the worst from below where it is cheap.
            let level = v - spec.bracket;
            if level > 0.0 {
                match prove_level(fam, w0, spec.mult, level, spec.pick, &mut cost, bracket)? {
                    LevelOutcome::Proved => lower = Some(level),
                    LevelOutcome::Witness(q, w) if w < v => {
                        v = w;
                        p = q;
                        continue;
                    }
                    _ => {}
                }
            } else {
                // Margins are magnitudes: the worst is at least 0.
                lower = Some(0.0);
            }
            break;
        }
        let level = if v.is_finite() { (v - spec.bracket).min(spec.cap) } else { spec.cap };
        let level = level.max(spec.required);
        attempts.push(level);
        let level_budget = if level > spec.required { bracket } else { budget };
        match prove_level(fam, w0, spec.mult, level, spec.pick, &mut cost, level_budget)? {
            LevelOutcome::Proved => {
                verdict = Verdict::Proved;
                lower = Some(level);
                break;
            }
            LevelOutcome::Witness(q, w) if w < v => {
                v = w;
                p = q;
                continue;
            }
            // A vertex at the level not worse than the observed worst, or no
            // decision at the level: prove at the requirement itself.
            LevelOutcome::Witness(..) | LevelOutcome::Undecided => {
                if level > spec.required {
                    if let LevelOutcome::Proved =
                        prove_level(fam, w0, spec.mult, spec.required, spec.pick, &mut cost, budget)?
                    {
                        verdict = Verdict::Proved;
                        lower = Some(spec.required);
                    }
                }
                break;
            }
        }
    }
    res.verdict = verdict;
    res.worst_observed = Some(v);
    res.worst_lower_bound = lower;
    res.worst_point = Some(p);
    if region && verdict == Verdict::Violated && !fam.ranges.is_empty() {
        res.failing_region = Some(margin_region(fam, w0, spec, &mut cost, budget)?);
    }
    let fam_word = match spec.mult {
        Multiplier::Gain => "D + τN, τ ∈ [10^(−L/20), 10^(L/20)]",
        _ => "D + e^(−jθ)N, |θ| ≤ L",
    };
    res.method = match verdict {
        Verdict::Proved => format!(
            "proof: zero exclusion of {fam_word} over the box at L = {} {} (mapping theorem, exact pair tests over ω ∈ [0, ∞)); worst observed {} {} at a point",
            fmt_num(lower.unwrap_or(f64::NAN)), spec.unit, fmt_num(v), spec.unit
        ),
        Verdict::Violated => format!(
            "violated at a point: {} {} < {} {} (exact margins at that point){}",
            fmt_num(v), spec.unit, spec.required, spec.unit,
            lower.map(|l| format!("; worst over the box proved >= {} {}", fmt_num(l), spec.unit)).unwrap_or_default()
        ),
        Verdict::Undecided => format!(
            "undecided: zero exclusion of {fam_word} not shown at L = {} {} within the tolerances{}; worst observed {} {}",
            spec.required,
            spec.unit,
            if cost.budget_exhausted {
                format!(" and the work budget ({} exact pair tests per proof)", budget.exact_pair_tests)
            } else {
                String::new()
            },
            fmt_num(v),
            spec.unit
        ),
    };
    res.cost = cost;
    Ok(res)
}

/// Where a margin requirement fails: the parameter box is bisected; a
/// sub-box where the extended family is proved free of jω roots at the
/// required level holds the requirement everywhere; the others (down to
/// [`MARGIN_REGION_REL_WIDTH`], and not refined once all their vertices
/// violate) are reported as boundary boxes — each holds a failing point or is
/// undecided. No sub-box is claimed to fail everywhere.
fn margin_region(
    fam: &MultilinearFamily,
    w0: f64,
    spec: &MarginSpec,
    cost: &mut ProofCost,
    total: Budget,
) -> Result<FailingRegion, PlantError> {
    let full = full_box(fam, None);
    let np = fam.ranges.len();
    let mut stack = vec![full.clone()];
    let mut bad: Vec<SubBox> = Vec::new();
    // The whole region search spends at most one verdict's budget of exact
    // pair tests; the sub-boxes left then are reported with the boundary
    // boxes (each holds a failing point or is undecided).
    let spent_before = cost.exact_pair_tests;
    while let Some(b) = stack.pop() {
        let spent = cost.exact_pair_tests - spent_before;
        if spent >= total.exact_pair_tests {
            cost.budget_exhausted = true;
            bad.push(b);
            continue;
        }
        let budget = Budget { boxes: MAX_REGION_BOXES, exact_pair_tests: total.exact_pair_tests - spent };
        let sub = MultilinearFamily {
            names: fam.names.clone(),
            ranges: b.lo.iter().zip(&b.hi).map(|(a, c)| (*a, *c)).collect(),
            loop_at: Box::new(|p: &[f64]| (fam.loop_at)(p)),
            exact_at: Box::new(|p: &[f64]| (fam.exact_at)(p)),
        };
        if let LevelOutcome::Proved =
            prove_level(&sub, w0, spec.mult, spec.required, spec.pick, cost, budget)?
        {
            continue;
        }
        let widths = rel_widths(&b, &full);
        let wmax = widths.iter().cloned().fold(0.0, f64::max);
        let mut all_violate = true;
        for c in corners(&b, np) {
            cost.point_evaluations += 1;
            let m = point_margins(fam, &c)?;
            if m.stable && (spec.pick)(&m) >= spec.required {
                all_violate = false;
                break;
            }
        }
        if wmax <= MARGIN_REGION_REL_WIDTH || (all_violate && wmax <= 0.25) {
            bad.push(b);
            continue;
        }
        let (left, right) = split_widest(b, &widths);
        stack.push(right);
        stack.push(left);
    }
    let mut lo = vec![f64::INFINITY; np];
    let mut hi = vec![f64::NEG_INFINITY; np];
    for b in &bad {
        for i in 0..np {
            lo[i] = lo[i].min(b.lo[i]);
            hi[i] = hi[i].max(b.hi[i]);
        }
    }
    let count = bad.len();
    Ok(FailingRegion {
        axes: fam.names.clone(),
        bounding_box: SubBox { lo, hi },
        proved_failing_fraction: 0.0,
        boundary_fraction: bad.iter().map(|b| volume_fraction(b, &full)).sum(),
        boundary_rel_width: MARGIN_REGION_REL_WIDTH,
        failing_boxes: Vec::new(),
        boundary_boxes: bad.into_iter().take(MAX_LISTED_BOXES).collect(),
        failing_box_count: 0,
        boundary_box_count: count,
        slices: Vec::new(),
    })
}

fn fmt_num(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{:.4}", v)
    } else {
        format!("{:.4e}", v)
    }
}
