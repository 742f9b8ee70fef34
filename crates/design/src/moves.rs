//! Planned moves of the arm (two degrees of freedom): a rest-to-rest
//! reference of the link angle, the flat feedforward of a model arm along
//! it, and the design's feedback channels on the tracking errors
//! ([`plant::MoveLaw`]), simulated on the nonlinear arm (eqs. 4–5, `sin qa`,
//! the torque limit) at every corner of the design's (k, M) box and at the
//! nominal point.
//!
//! **Feedforward model.** Unless given, the box's softest joint and lightest
//! payload (`k̂ = k_min`, `M̂ = M_min`; the result's nominal values without
//! a box). Linearized, with `G` the true arm and `G_m` the model, the
//! tracking error of the law is `e = S·(1 − G/G_m)·qa_ref` against
//! `S·qa_ref` for the same reference as a one-degree-of-freedom input: at
//! low frequency `1 − G/G_m = 1 − M̂/M`, in `[0, 1)` for every payload of the
//! box when `M̂ = M_min`, so the model error leaves a fraction of the
//! feedback's own error with its sign, where `M̂ > M` reverses it (the arm
//! is pushed past the target: a 1 rad move of the 0.3 kg arm with the
//! 0.6 kg model overshoots about 100 % under a slow link-only loop). Above
//! the joint mode the compliance term `qm_ref − qa_ref ∝ 1/k̂` plays the
//! same role for `k̂ ≤ k`. The gravity ratio `M̂/M` does not depend on the
//! angle, so this holds along the whole move.
//!
//! **Duration.** Unless given, the shortest `T` for which the feedforward
//! torque of the model, with the box's heaviest payload, stays within
//! `torque_fraction` (default 0.8) of the torque limit along the whole
//! move: `max_t |u_ff(t)|` falls with `T` (inertia ∝ 1/T², the joint's
//! compliance ∝ 1/T⁴, gravity not at all), found by bisection to 0.1 % of
//! `T` — and no shorter than [`JOINT_PERIODS`] periods of the box's slowest
//! joint mode `ω_j = √(k_min·(Ja + Jm)/(Ja·Jm))`: the reference's spectrum
//! falls off beyond about `2π/T`, and what is left of it at `ω_j` drives the
//! joint mode wherever `k̂ ≠ k` (a link-only loop leaves that mode almost
//! undamped: a 0.1 rad move in 0.11 s rings for seconds). A move whose
//! holding torque alone exceeds the torque fraction has no duration and is
//! refused.
//!
//! **Against a step.** Each arm is also given the same move as a step of
//! the reference through the design's own (one- or two-degree-of-freedom)
//! reference path, from rest at 0 (moves that start at 0): the planned move
//! is meant to do at least as well.
//!
//! **Metrics** of each run, from the start of the move: the 2 % settling
//! time (|qa − q1| ≤ 2 % of |q1 − q0| from then on), the overshoot (% of
//! |q1 − q0| beyond q1), the peak applied |τ|, and the time the law's
//! output spends beyond the torque limit.
//!
//! **Scope.** A design is certified for the gravity stiffness
//! `M·g·l·cos q` of its box; a move along which that leaves the box (at the
//! box's lightest payload) is outside what the design holds, and is refused
//! with the range it reaches ([`crate::nonlinear::outside_checked`]).

use crate::controller::Controller;
use crate::model_set::UncertaintyBox;
pub use crate::spec::MoveAcceptance;
use plant::{FlexibleJoint, MoveLaw, OdeOptions, PlantError, RestToRest};
use serde::{Deserialize, Serialize};

/// The longest move a plan may hold, s.
pub const MAX_DURATION_S: f64 = 1000.0;

/// Default fraction of the torque limit the feedforward may use.
pub const DEFAULT_TORQUE_FRACTION: f64 = 0.8;

/// The shortest planned duration, in periods of the box's slowest joint
/// mode (module doc).
pub const JOINT_PERIODS: f64 = 3.0;

/// What a move asks for.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveRequest {
    /// Start angle, rad.
    pub from_rad: f64,
    /// End angle, rad.
    pub to_rad: f64,
    /// Duration, s (None: the shortest the torque allows, module doc).
    pub duration_s: Option<f64>,
    /// Fraction of the torque limit for the duration.
    pub torque_fraction: f64,
}

/// One listed move as a design's certification checked it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MoveCheck {
    /// The move's end angle (from 0), rad.
    pub to_rad: f64,
    /// Its plan and runs (None when refused).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub report: Option<MoveReport>,
    /// Why it was refused (outside what the design is certified for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
    /// Planned, and every run within the bounds.
    pub pass: bool,
}

/// The listed moves of `acc` for the controller `k` on the arm `base` over `bx`.
pub fn check_moves(
    k: &Controller,
    base: &FlexibleJoint,
    bx: Option<&UncertaintyBox>,
    acc: &MoveAcceptance,
) -> Vec<MoveCheck> {
    acc.to_rad
        .iter()
        .map(|&q| {
            let req = MoveRequest {
                from_rad: 0.0,
                to_rad: q,
                duration_s: None,
                torque_fraction: DEFAULT_TORQUE_FRACTION,
            };
            match run_move(k, base, bx, None, &req, acc) {
                Ok(r) => MoveCheck { to_rad: q, pass: r.pass, report: Some(r), refused: None },
                Err(e) => MoveCheck { to_rad: q, report: None, refused: Some(e.to_string()), pass: false },
            }
        })
        .collect()
}

/// The feedforward's model, as the move's JSON gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedforwardModel {
    /// Link inertia, kg·m².
    pub ja: f64,
    /// Motor inertia, kg·m².
    pub jm: f64,
    /// Stiffness k̂, N·m/rad.
    pub k: f64,
    /// Payload M̂, kg.
    pub mass: f64,
    /// Distance to the centre of mass, m.
    pub l: f64,
    /// Gravity, m/s².
    pub g: f64,
}

impl FeedforwardModel {
    /// The model as an arm (dampings zero, as the feedforward takes them;
    /// no torque limit, the link angle measured).
    pub fn arm(&self) -> FlexibleJoint {
        FlexibleJoint {
            ja_kg_m2: self.ja,
            jm_kg_m2: self.jm,
            k_nm_per_rad: self.k,
            mass_kg: self.mass,
            l_m: self.l,
            g_m_s2: self.g,
            link_damping_nms_per_rad: 0.0,
            motor_damping_nms_per_rad: 0.0,
            ..FlexibleJoint::default()
        }
    }
}

/// The planned reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Start angle q0, rad.
    pub from_rad: f64,
    /// End angle q1, rad.
    pub to_rad: f64,
    /// Duration T, s.
    pub duration_s: f64,
    /// `c_i` with `qa_ref(t) = q0 + (q1 − q0)·Σ c_i·(t/T)^i` for 0 ≤ t ≤ T.
    pub coefficients: Vec<f64>,
}

/// One simulated arm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MoveRun {
    /// Label, e.g. "k=10 M=0.3" or "nominal".
    pub label: String,
    /// Stiffness, N·m/rad.
    pub k_nm_per_rad: f64,
    /// Payload, kg.
    pub mass_kg: f64,
    /// 2 % settling time from the start, s (None: not within the simulated span).
    pub settling_time_s: Option<f64>,
    /// Overshoot, % of the move.
    pub overshoot_pct: f64,
    /// Peak applied |τ|, N·m.
    pub peak_torque_nm: f64,
    /// Time the law's output spends beyond the torque limit, s.
    pub saturated_s: f64,
    /// The same move as a step through the design's reference path, on
    /// the same arm (moves from 0; None otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<StepRun>,
    /// Every bound of `[requirements.move]` holds.
    pub pass: bool,
    /// Why not, when it fails.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The sampled-data law of a move's runs (an export's implemented law).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledLaw {
    /// Sample time, s.
    pub ts_s: f64,
    /// The arithmetic: `f64`, `f32`.
    pub numeric: String,
    /// The anti-windup, in words.
    pub anti_windup: String,
}

/// A reference step of the move's size on one arm (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepRun {
    /// 2 % settling time, s (None: not within the simulated span).
    pub settling_time_s: Option<f64>,
    /// Overshoot, % of the step.
    pub overshoot_pct: f64,
    /// Peak applied |τ|, N·m.
    pub peak_torque_nm: f64,
}

/// The reference and the feedforward at one instant of the move.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSample {
    /// Time from the start of the move, s.
    pub t_s: f64,
    /// `qa_ref`, rad.
    pub link_rad: f64,
    /// `qm_ref`, rad.
    pub motor_rad: f64,
    /// `u_ff`, N·m.
    pub torque_nm: f64,
}

/// The instants of [`MoveReport::reference`]: `T·i/10`, `i = 0 … 10`, and
/// `1.25·T` (at rest after the move).
pub fn reference_instants_s(duration_s: f64) -> Vec<f64> {
    (0..=10).map(|i| duration_s * i as f64 / 10.0).chain([1.25 * duration_s]).collect()
}

/// A planned move, simulated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MoveReport {
    /// The sampled-data law the runs used (None: the continuous law).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampled: Option<SampledLaw>,
    /// The reference.
    pub trajectory: TrajectorySpec,
    /// The feedforward's model.
    pub feedforward: FeedforwardModel,
    /// The reference and feedforward at [`reference_instants_s`], for
    /// checking an implementation of them.
    pub reference: Vec<ReferenceSample>,
    /// The feedback channels used (`link`, `motor`).
    pub channels: Vec<&'static str>,
    /// Every arm simulated.
    pub runs: Vec<MoveRun>,
    /// Every run passes.
    pub pass: bool,
}

/// The period of the slowest joint mode over the box, s: the two inertias
/// on the softest spring `k_min` (gravity left out), `2π/√(k_min·(Ja + Jm)/(Ja·Jm))`.
pub fn slowest_joint_period_s(arm: &FlexibleJoint, k_min_nm_per_rad: f64) -> f64 {
    let (ja, jm) = (arm.ja_kg_m2, arm.jm_kg_m2);
    2.0 * std::f64::consts::PI / (k_min_nm_per_rad * (ja + jm) / (ja * jm)).sqrt()
}

fn invalid(field: &str, message: String) -> PlantError {
    PlantError::Invalid { field: field.into(), message }
}

/// Set `run.pass` and `run.note` from its metrics against the bounds of `acc`.
pub fn judge(acc: &MoveAcceptance, run: &mut MoveRun) {
    let mut why = Vec::new();
    match (acc.max_settling_time_s, run.settling_time_s) {
        (Some(b), Some(t)) if t > b => why.push(format!("settles in {t:.3} s > {b} s")),
        (Some(_), None) => why.push("does not settle within the simulated span".into()),
        _ => {}
    }
    if let Some(b) = acc.max_overshoot_pct.filter(|&b| run.overshoot_pct > b) {
        why.push(format!("overshoot {:.2} % > {b} %", run.overshoot_pct));
    }
    if let Some(b) = acc.max_torque_nm.filter(|&b| run.peak_torque_nm > b) {
        why.push(format!("peak |τ| {:.3} N·m > {b} N·m", run.peak_torque_nm));
    }
    run.pass = why.is_empty();
    run.note = (!why.is_empty()).then(|| why.join("; "));
}

/// The shortest duration (module doc) of a move from `q0` to `q1` for the
/// feedforward `model` with payload `mass_kg`, within `fraction` of `limit_nm`.
pub fn shortest_duration_s(
    model: &FlexibleJoint,
    mass_kg: f64,
    q0: f64,
    q1: f64,
    limit_nm: f64,
    fraction: f64,
) -> Result<f64, PlantError> {
    let heavy = FlexibleJoint { mass_kg, ..model.clone() };
    let budget = fraction * limit_nm;
    let peak = |t: f64| -> f64 {
        let m = RestToRest { from_rad: q0, to_rad: q1, duration_s: t };
        (0..=400)
            .map(|i| heavy.flat_feedforward(&m.at(t * i as f64 / 400.0)).torque_nm.abs())
            .fold(0.0, f64::max)
    };
    // Holding torque alone (T → ∞).
    let (lo_q, hi_q) = (q0.min(q1), q0.max(q1));
    let hold = (0..=400)
        .map(|i| heavy.gravity_stiffness_nm_per_rad() * (lo_q + (hi_q - lo_q) * i as f64 / 400.0).sin().abs())
        .fold(0.0, f64::max);
    if hold >= budget {
        return Err(invalid(
            "to_rad",
            format!(
                "holding the arm along the move takes {} N·m at M = {} kg, beyond {} of the {} N·m limit: no duration",
                plant::fmt_g(hold),
                plant::fmt_g(mass_kg),
                plant::fmt_g(fraction),
                plant::fmt_g(limit_nm)
            ),
        ));
    }
    if q0 == q1 {
        return Ok(0.0);
    }
    let (mut lo, mut hi) = (1e-3, 1.0);
    while peak(hi) > budget {
        hi *= 2.0;
        if hi > 1e4 {
            return Err(invalid(
                "duration_s",
                "no duration up to 10⁴ s keeps the torque within the budget".into(),
            ));
        }
    }
    while hi - lo > 1e-3 * hi {
        let mid = 0.5 * (lo + hi);
        if peak(mid) > budget {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(hi)
}

/// The (k, M) ranges of the box, N·m/rad and kg (an axis the box lacks:
/// the arm's own value).
pub fn box_ranges(base: &FlexibleJoint, bx: Option<&UncertaintyBox>) -> ((f64, f64), (f64, f64)) {
    let range = |p: crate::model_set::Param, nominal: f64| {
        bx.and_then(|b| b.dims.iter().find(|d| d.param == p))
            .map_or((nominal, nominal), |d| (d.interval.from, d.interval.to))
    };
    (range(crate::model_set::Param::K, base.k_nm_per_rad), range(crate::model_set::Param::Mass, base.mass_kg))
}

/// Refuse a move from `from_rad` to `to_rad` along which the gravity
/// stiffness `M·g·l·cos q` of the box's arms (lightest and heaviest
/// payload) leaves what the design was certified for (module doc).
pub fn check_scope(
    base: &FlexibleJoint,
    bx: Option<&UncertaintyBox>,
    from_rad: f64,
    to_rad: f64,
) -> Result<(), PlantError> {
    let Some((lo, hi)) = bx.and_then(|b| b.gravity_stiffness_range_nm_per_rad()) else { return Ok(()) };
    let (_, mr) = box_ranges(base, bx);
    let light = FlexibleJoint { mass_kg: mr.0, ..base.clone() };
    let far = from_rad.abs().max(to_rad.abs());
    let crosses = from_rad.signum() != to_rad.signum();
    let least = light.gravity_stiffness_nm_per_rad() * far.cos();
    let most = FlexibleJoint { mass_kg: mr.1, ..base.clone() }.gravity_stiffness_nm_per_rad()
        * if crosses { 1.0 } else { from_rad.abs().min(to_rad.abs()).cos() };
    match crate::nonlinear::outside_checked([least, most], (lo, hi)) {
        Some(why) => Err(invalid(
            "to_rad",
            format!("the design cannot hold this move ({why}); design over the angles it visits (models.angle_rad)"),
        )),
        None => Ok(()),
    }
}

/// Plan and simulate the move `req` for the controller `k` (one channel
/// per angle `base` measures) over the corners of `bx` (k × M) and the
/// nominal arm `base`, the feedforward from `model` (default: `base`),
/// checked against `acc`.
pub fn run_move(
    k: &Controller,
    base: &FlexibleJoint,
    bx: Option<&UncertaintyBox>,
    model: Option<&FlexibleJoint>,
    req: &MoveRequest,
    acc: &MoveAcceptance,
) -> Result<MoveReport, PlantError> {
    plant::check_finite("from_rad", req.from_rad)?;
    plant::check_finite("to_rad", req.to_rad)?;
    for (f, q) in [("from_rad", req.from_rad), ("to_rad", req.to_rad)] {
        if q.abs() > std::f64::consts::FRAC_PI_2 {
            return Err(invalid(f, format!("{q} rad is beyond the horizontal (|q| ≤ π/2)")));
        }
    }
    if req.to_rad == req.from_rad {
        return Err(invalid(
            "to_rad",
            format!("{} rad is where the move starts: nothing to move", req.to_rad),
        ));
    }
    let limit = base.torque_limit_nm.ok_or_else(|| {
        invalid("plant.torque_limit_nm", "a move is planned against the torque limit: give it".into())
    })?;
    // The corners of the box in (k, M), and the nominal arm.
    let (kr, mr) = box_ranges(base, bx);
    let default_model = FlexibleJoint { k_nm_per_rad: kr.0, mass_kg: mr.0, ..base.clone() };
    let model = model.unwrap_or(&default_model);
    check_scope(base, bx, req.from_rad, req.to_rad)?;
    let duration = match req.duration_s {
        Some(t) => {
            plant::check_positive("duration_s", t)?;
            t
        }
        None => shortest_duration_s(model, mr.1, req.from_rad, req.to_rad, limit, req.torque_fraction)?
            .max(JOINT_PERIODS * slowest_joint_period_s(base, kr.0)),
    };
    let trajectory = RestToRest::new(req.from_rad, req.to_rad, duration.max(1e-6))?;
    let mut arms = Vec::new();
    for &kk in &[kr.0, kr.1] {
        for &mm in &[mr.0, mr.1] {
            arms.push((format!("k={} M={}", plant::fmt_g(kk), plant::fmt_g(mm)), kk, mm));
        }
    }
    arms.dedup_by(|a, b| a.1 == b.1 && a.2 == b.2);
    arms.push(("nominal".into(), base.k_nm_per_rad, base.mass_kg));
    // Long enough for a link-only loop's step to settle too.
    let span = (duration + 15.0).max(3.0 * duration);
    let n = (span / 2.5e-3).ceil() as usize;
    let t_out: Vec<f64> = (0..=n).map(|i| span * i as f64 / n as f64).collect();
    let opts = OdeOptions { rtol: 1e-8, atol: 1e-10, max_steps: 2_000_000, ..Default::default() };
    let runs: Vec<MoveRun> = arms
        .iter()
        .map(|(label, kk, mm)| {
            let arm = FlexibleJoint { k_nm_per_rad: *kk, mass_kg: *mm, ..base.clone() };
            let law = MoveLaw {
                feedback: k.feedback(),
                trajectory,
                model,
                feedforward: true,
                tracking_time_s: None,
            };
            let mut run = MoveRun {
                label: label.clone(),
                k_nm_per_rad: *kk,
                mass_kg: *mm,
                settling_time_s: None,
                overshoot_pct: 0.0,
                peak_torque_nm: 0.0,
                saturated_s: 0.0,
                step: None,
                pass: false,
                note: None,
            };
            if req.from_rad == 0.0 {
                run.step = crate::nonlinear::simulate(k, &arm, req.to_rad, &t_out, &opts).ok().map(|tr| {
                    let (settling_time_s, overshoot_pct) =
                        crate::nonlinear::step_metrics(&tr.time_s, &tr.link_angle_rad, req.to_rad, 0.02);
                    let peak_torque_nm = tr.torque_nm.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
                    StepRun { settling_time_s, overshoot_pct, peak_torque_nm }
                });
            }
            match arm.simulate_move(&law, &t_out, &opts) {
                Err(e) => run.note = Some(format!("simulation failed: {e}")),
                Ok(r) => {
                    let tr = &r.trajectory;
                    // As a step of q1 − q0 from q0: the crossing of the 2 %
                    // band interpolated between samples.
                    let shifted: Vec<f64> = tr.link_angle_rad.iter().map(|v| v - req.from_rad).collect();
                    let (settle, overshoot) =
                        crate::nonlinear::step_metrics(&tr.time_s, &shifted, req.to_rad - req.from_rad, 0.02);
                    run.settling_time_s = settle;
                    run.overshoot_pct = overshoot;
                    run.peak_torque_nm = tr.torque_nm.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
                    run.saturated_s = tr
                        .time_s
                        .windows(2)
                        .zip(&tr.controller_output_nm)
                        .filter(|(_, u)| u.abs() > limit)
                        .map(|(w, _)| w[1] - w[0])
                        .sum();
                    judge(acc, &mut run);
                }
            }
            run
        })
        .collect();
    let names: Vec<&'static str> = base.sensors.iter().map(|s| s.name()).collect();
    let reference = reference_instants_s(duration)
        .into_iter()
        .map(|t_s| {
            let f = model.flat_feedforward(&trajectory.at(t_s));
            ReferenceSample { t_s, link_rad: f.link_rad, motor_rad: f.motor_rad, torque_nm: f.torque_nm }
        })
        .collect();
    Ok(MoveReport {
        sampled: None,
        reference,
        trajectory: TrajectorySpec {
            from_rad: req.from_rad,
            to_rad: req.to_rad,
            duration_s: duration,
            coefficients: plant::REST_TO_REST_COEFFICIENTS.to_vec(),
        },
        feedforward: FeedforwardModel {
            ja: model.ja_kg_m2,
            jm: model.jm_kg_m2,
            k: model.k_nm_per_rad,
            mass: model.mass_kg,
            l: model.l_m,
            g: model.g_m_s2,
        },
        channels: names,
        pass: runs.iter().all(|r| r.pass),
        runs,
    })
}

/// A planned move as `flexloop move --out` writes it, read back for an
/// export: the reference, the feedforward's model and the channels it was
/// planned for (the runs and samples are not needed and not read).
#[derive(Debug, Clone, PartialEq)]
pub struct MovePlan {
    /// The reference.
    pub trajectory: TrajectorySpec,
    /// The feedforward's model.
    pub feedforward: FeedforwardModel,
    /// The feedback channels (`link`, `motor`).
    pub channels: Vec<String>,
    /// The samples the file gives, when it gives them.
    pub reference: Vec<ReferenceSample>,
}

#[derive(Deserialize)]
struct PlanFile {
    trajectory: TrajectorySpec,
    feedforward: FeedforwardModel,
    channels: Vec<String>,
    #[serde(default)]
    reference: Vec<ReferenceSample>,
}

impl MovePlan {
    /// The plan of a report (its trajectory, model, channels and samples).
    pub fn of(report: &MoveReport) -> MovePlan {
        MovePlan {
            trajectory: report.trajectory.clone(),
            feedforward: report.feedforward,
            channels: report.channels.iter().map(|c| c.to_string()).collect(),
            reference: report.reference.clone(),
        }
    }

    /// Read and check a move's JSON: every number finite, the angles within
    /// ±π/2, a positive duration, the 9th-order rest-to-rest coefficients,
    /// a physical model arm, known channels (the error names the field).
    pub fn from_json(text: &str) -> Result<MovePlan, String> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let f: PlanFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            if path == "." {
                e.inner().to_string()
            } else {
                format!("{path}: {}", e.inner())
            }
        })?;
        let t = &f.trajectory;
        for (field, v) in [("trajectory.from_rad", t.from_rad), ("trajectory.to_rad", t.to_rad)] {
            if !(v.is_finite() && v.abs() <= std::f64::consts::FRAC_PI_2) {
                return Err(format!("{field}: value {v} must be finite and within ±π/2 rad"));
            }
        }
        if !(t.duration_s.is_finite() && t.duration_s > 0.0 && t.duration_s <= MAX_DURATION_S) {
            return Err(format!(
                "trajectory.duration_s: value {} must be finite, > 0 s and at most {MAX_DURATION_S} s",
                t.duration_s
            ));
        }
        if t.from_rad == t.to_rad {
            return Err(format!(
                "trajectory.to_rad: {} rad is where the move starts: nothing to move",
                t.to_rad
            ));
        }
        if t.coefficients.as_slice() != plant::REST_TO_REST_COEFFICIENTS {
            return Err(format!(
                "trajectory.coefficients: {:?} are not the 9th-order rest-to-rest polynomial {:?} (the only reference flexloop plans)",
                t.coefficients,
                plant::REST_TO_REST_COEFFICIENTS
            ));
        }
        let m = &f.feedforward;
        for (field, v) in [
            ("feedforward.ja", m.ja),
            ("feedforward.jm", m.jm),
            ("feedforward.k", m.k),
            ("feedforward.l", m.l),
            ("feedforward.g", m.g),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{field}: value {v} must be finite and > 0"));
            }
        }
        if !(m.mass.is_finite() && m.mass >= 0.0) {
            return Err(format!("feedforward.mass: value {} must be finite and ≥ 0 kg", m.mass));
        }
        if f.channels.is_empty()
            || f.channels.iter().any(|c| c != "link" && c != "motor")
            || f.channels[0] != "link"
        {
            return Err(format!("channels: {:?} must be [\"link\"] or [\"link\", \"motor\"]", f.channels));
        }
        Ok(MovePlan {
            trajectory: f.trajectory,
            feedforward: f.feedforward,
            channels: f.channels,
            reference: f.reference,
        })
    }

    /// The feedforward's model as an arm ([`FeedforwardModel::arm`]).
    pub fn model_arm(&self) -> FlexibleJoint {
        self.feedforward.arm()
    }

    /// The reference and feedforward at `t_s` from the start of the move.
    pub fn at(&self, t_s: f64) -> ReferenceSample {
        let t = &self.trajectory;
        let r = RestToRest { from_rad: t.from_rad, to_rad: t.to_rad, duration_s: t.duration_s };
        let f = self.model_arm().flat_feedforward(&r.at(t_s));
        ReferenceSample { t_s, link_rad: f.link_rad, motor_rad: f.motor_rad, torque_nm: f.torque_nm }
    }
}
