//! Before/after comparison of a design: for every model of the set, the plant
//! alone under unity feedback (`L = G`) against the compensated loop
//! (`L = C·G`). Every number is recomputed from the controller and the plants
//! with the plant crate's kernels (margins, closed-loop roots, step metrics);
//! nothing stored in the result file's evaluation is reused. Each loop is
//! judged against every requirement of the design's specification by the
//! design crate's acceptance rule ([`design::evaluate::acceptance`]).

use design::controller::Controller;
use design::evaluate::{self, Check};
use design::family::PlantMember;
use design::result_file::ResultFile;
use design::spec::{Objective, Requirements};
use plant::Margins;
use plant::StepInfo;
use plant::{serialize_complex_list, Stability};
use plant::{Complex64, PlantError, TransferFunction};
use serde::Serialize;

/// Damping-ratio threshold below which a plant pole counts as a flexible
/// (lightly damped or undamped) mode.
pub const FLEXIBLE_MODE_MAX_DAMPING: f64 = 0.3;

/// The whole comparison: one entry per model of the result file.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Compensator structure name, e.g. "pid2".
    pub structure: String,
    /// Controller numerator, descending powers of s.
    pub controller_num: Vec<f64>,
    /// Controller denominator, descending powers of s.
    pub controller_den: Vec<f64>,
    /// Every channel of the controller and its reference path, descending
    /// powers of s (`link`, `motor`, `reference`; the result file's).
    pub controller: design::result_file::ControllerCoefficients,
    /// The compensated loop's name: `C·G`, or for a controller on several
    /// measured signals the loop broken at the plant input, `Σ Cᵢ·Gᵢ`.
    pub after_loop: String,
    /// Required gain margin (distance of every phase crossover from 0 dB), dB.
    pub required_gain_margin_db: f64,
    /// Required |PM| at every gain crossover, degrees.
    pub required_phase_margin_deg: f64,
    /// One comparison per model.
    pub models: Vec<ModelComparison>,
    /// Every requirement of the design over its uncertainty box and on the
    /// nonlinear arm, recomputed (None when the design had no box).
    pub robustness: Option<Robustness>,
}

/// The design's requirements over its continuous uncertainty box,
/// recomputed from the controller: the box on a 12-point-per-interval grid
/// with each worst case refined, the proof of stability/GM/PM where it
/// applies, and the nonlinear acceptance.
#[derive(Debug, Clone, Serialize)]
pub struct Robustness {
    /// The grid check (worst point of every requirement).
    pub box_check: design::box_search::BoxCheck,
    /// The proof over the continuous box (arm boxes of stiffness, mass and angle).
    pub box_proof: Option<design::box_certify::BoxCertificate>,
    /// The nonlinear-arm acceptance, when required.
    pub nonlinear: Option<design::nonlinear::NonlinearCheck>,
    /// The planned moves of `requirements.move.to_rad`, when listed.
    pub moves: Option<Vec<design::moves::MoveCheck>>,
    /// Everything above passes.
    pub pass: bool,
}

/// Before (plant alone) and after (compensated) on one model.
#[derive(Debug, Clone, Serialize)]
pub struct ModelComparison {
    /// Model label, e.g. "k=31".
    pub label: String,
    /// Joint stiffness of a flexible-joint model, N·m/rad.
    pub k_nm_per_rad: Option<f64>,
    /// Lightly damped plant poles (ζ < [`FLEXIBLE_MODE_MAX_DAMPING`], Im > 0),
    /// by increasing frequency: the flexible modes.
    pub flexible_modes: Vec<FlexibleMode>,
    /// Unity feedback around the plant alone, `L = G`.
    pub before: LoopSummary,
    /// The compensated loop, `L = C·G`.
    pub after: LoopSummary,
}

/// A lightly damped plant pole.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FlexibleMode {
    /// Natural frequency |p|, rad/s.
    pub freq_rad_s: f64,
    /// Damping ratio −Re p / |p|.
    pub damping_ratio: f64,
}

/// The closed-loop pole nearest to a flexible mode of the plant.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ModeDamping {
    /// Natural frequency of the plant mode, rad/s.
    pub plant_mode_freq_rad_s: f64,
    /// The nearest closed-loop pole `[re, im]` (Im ≥ 0), rad/s.
    #[serde(serialize_with = "serialize_complex")]
    pub closed_loop_pole: Complex64,
    /// Its natural frequency |p|, rad/s.
    pub closed_loop_freq_rad_s: f64,
    /// Its damping ratio −Re p / |p| (0: undamped, negative: growing).
    pub damping_ratio: f64,
}

/// What is compared for one loop `L` under negative unity feedback.
#[derive(Debug, Clone, Serialize)]
pub struct LoopSummary {
    /// Closed-loop stability from the roots of D + N (no cancellation).
    pub stability: Stability,
    /// True on the stability boundary: closed-loop poles on the jω axis or a
    /// band where L(jω) is real and negative.
    pub marginal: bool,
    /// Closed-loop poles `[re, im]`, rad/s.
    #[serde(serialize_with = "serialize_complex_list")]
    pub closed_loop_poles: Vec<Complex64>,
    /// 10–90 % rise time of the closed-loop step, s.
    pub rise_time_s: Option<f64>,
    /// 2 % settling time of the closed-loop step, s (None: never settles).
    pub settling_time_s: Option<f64>,
    /// Why the step never settles, when it does not.
    pub not_settling_reason: Option<String>,
    /// Overshoot of the closed-loop step, % (over the examined horizon when marginal).
    pub overshoot_pct: Option<f64>,
    /// Final value of the closed-loop step (T(0)).
    pub final_value: Option<f64>,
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
    /// Bands `[from, to]` (rad/s) where L(jω) is real and negative.
    pub real_negative_bands: Vec<[f64; 2]>,
    /// Balanced disk margin α = 1/‖S − 1/2‖∞ (Seiler et al. 2020); None when unstable.
    pub disk_alpha: Option<f64>,
    /// Disk gain margin (1 + α/2)/(1 − α/2), dB.
    pub disk_gain_margin_db: Option<f64>,
    /// Disk phase margin 2·atan(α/2), degrees.
    pub disk_phase_margin_deg: Option<f64>,
    /// Ms = ‖S‖∞ (None when unstable, ∞ when marginal — serialized as null).
    pub ms: Option<f64>,
    /// Frequency of the Ms peak, rad/s.
    pub ms_freq_rad_s: Option<f64>,
    /// Closed-loop pole nearest to each flexible mode of the plant.
    pub mode_damping: Vec<ModeDamping>,
    /// The headline specification holds: the acceptance rows
    /// `closed_loop_stable`, `gain_margin_db` and `phase_margin_deg` (stable,
    /// every phase crossover ≥ g dB from 0 dB, every |PM| ≥ p°) all pass.
    pub meets_spec: bool,
    /// Every requirement of the design's specification on this loop, as the
    /// acceptance rule checks it (requirement, bound, achieved value, note, pass).
    pub checks: Vec<Check>,
    /// Every row of `checks` passes.
    pub meets_requirements: bool,
    /// The full margin set, for plots.
    #[serde(skip)]
    pub margins: Margins,
}

fn serialize_complex<S: serde::Serializer>(z: &Complex64, s: S) -> Result<S::Ok, S::Error> {
    use serde::Serialize as _;
    [z.re, z.im].serialize(s)
}

/// A model a comparison is made on: its label, stiffness (flexible-joint
/// models, N·m/rad) and plant.
#[derive(Debug, Clone)]
pub struct Compared {
    /// Label, e.g. "k=10 M=0.3".
    pub label: String,
    /// Joint stiffness, N·m/rad (flexible-joint models).
    pub k_nm_per_rad: Option<f64>,
    /// The plant and its disturbance path.
    pub member: PlantMember,
}

/// The models of `result`, in file order; the error names the model.
pub fn result_models(result: &ResultFile) -> Result<Vec<Compared>, PlantError> {
    result
        .models
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let member = m.member().map_err(|e| PlantError::Invalid {
                field: format!("models[{i}].plant"),
                message: e.to_string(),
            })?;
            Ok(Compared { label: m.label.clone(), k_nm_per_rad: m.k, member })
        })
        .collect()
}

/// Compare plant alone and compensated loop on every model of `result`, and
/// every requirement over its uncertainty box ([`Robustness`]).
pub fn compare(result: &ResultFile) -> Result<Comparison, PlantError> {
    compare_models(result, &result_models(result)?)
}

/// [`compare`] with `result`'s models already read ([`result_models`]).
pub fn compare_models(result: &ResultFile, models: &[Compared]) -> Result<Comparison, PlantError> {
    let mut cmp = compare_on(result, models)?;
    let c = result
        .controller()
        .map_err(|m| PlantError::Invalid { field: "controller".into(), message: m.to_string() })?;
    cmp.robustness = robustness(result, &c)?;
    Ok(cmp)
}

/// Compare plant alone and the loop of `result`'s controller on `models`
/// (the result's own or any others, e.g. points of its box), judged by
/// `result`'s requirements; the box is not examined (`robustness` None).
pub fn compare_on(result: &ResultFile, models: &[Compared]) -> Result<Comparison, PlantError> {
    let c = result
        .controller()
        .map_err(|m| PlantError::Invalid { field: "controller".into(), message: m.to_string() })?;
    let mut out = Vec::with_capacity(models.len());
    for m in models {
        let g = m.member.controlled()?;
        let modes = flexible_modes(&g)?;
        let before = summarize(None, &m.member, &modes, &result.requirements, result.objective)?;
        let after = summarize(Some(&c), &m.member, &modes, &result.requirements, result.objective)?;
        out.push(ModelComparison {
            label: m.label.clone(),
            k_nm_per_rad: m.k_nm_per_rad,
            flexible_modes: modes,
            before,
            after,
        });
    }
    Ok(Comparison {
        robustness: None,
        structure: result.structure.clone(),
        controller_num: result.controller.num.clone(),
        controller_den: result.controller.den.clone(),
        controller: result.controller.clone(),
        after_loop: if c.feedback().len() > 1 { "Σ Cᵢ·Gᵢ".into() } else { "C·G".into() },
        required_gain_margin_db: result.requirements.gain_margin_db,
        required_phase_margin_deg: result.requirements.phase_margin_deg,
        models: out,
    })
}

/// The requirements over the result's uncertainty box (see [`Robustness`]).
fn robustness(result: &ResultFile, c: &Controller) -> Result<Option<Robustness>, PlantError> {
    let bx = result
        .uncertainty_box()
        .map_err(|m| PlantError::Invalid { field: "uncertainty_box".into(), message: m.to_string() })?;
    let Some(bx) = bx.filter(|b| b.is_continuous()) else { return Ok(None) };
    let req = &result.requirements;
    let box_check = design::box_search::check_box(c, &bx, req, result.objective, 12, 24)?;
    let box_proof = design::design::box_proof(c, &bx, req)
        .map_err(|e| PlantError::Invalid { field: "box proof".into(), message: e.to_string() })?;
    let nonlinear = match (&req.nonlinear, &result.plant) {
        (Some(acc), design::model_set::PlantSpec::FlexibleJoint(fj)) => {
            let mut check = design::nonlinear::check_nonlinear(c, fj, acc);
            if let Some(range) = bx.gravity_stiffness_range_nm_per_rad() {
                check.mark_outside(range);
            }
            Some(check)
        }
        _ => None,
    };
    let moves = match (&req.moves, &result.plant) {
        (Some(acc), design::model_set::PlantSpec::FlexibleJoint(fj)) if !acc.to_rad.is_empty() => {
            Some(design::moves::check_moves(c, fj, Some(&bx), acc))
        }
        _ => None,
    };
    let pass = box_check.pass
        && moves.as_ref().is_none_or(|m| m.iter().all(|m| m.pass))
        && box_proof.as_ref().is_none_or(|p| {
            p.requirements.iter().all(|r| r.verdict != design::box_certify::Verdict::Violated)
        })
        && nonlinear.as_ref().is_none_or(|n| n.pass);
    Ok(Some(Robustness { box_check, box_proof, nonlinear, moves, pass }))
}

/// Plant poles in the upper half-plane with damping ratio below
/// [`FLEXIBLE_MODE_MAX_DAMPING`] (undamped ones included), by frequency.
pub fn flexible_modes(g: &TransferFunction) -> Result<Vec<FlexibleMode>, PlantError> {
    let mut out: Vec<FlexibleMode> = g
        .poles()?
        .into_iter()
        .filter(|p| p.im > 0.0)
        .map(|p| FlexibleMode { freq_rad_s: p.norm(), damping_ratio: -p.re / p.norm() })
        .filter(|m| m.damping_ratio.abs() < FLEXIBLE_MODE_MAX_DAMPING)
        .collect();
    out.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
    Ok(out)
}

/// Names of the acceptance rows that make up the headline specification
/// "stable, GM ≥ g dB, PM ≥ p°".
pub const HEADLINE_REQUIREMENTS: [&str; 3] = ["closed_loop_stable", "gain_margin_db", "phase_margin_deg"];

/// Summarize the loop of the plant member under the controller `c`, broken
/// at the plant input (`L = C·G` for one channel, `L = Σᵢ Cᵢ·Gᵢ` for
/// several; `L = G` for the plant alone, `c` None: unity feedback of the
/// controlled output; the disturbance through the member's own path) and
/// judge it against `req` with the acceptance rule. The step is the
/// reference path's (`y/r`).
pub fn summarize(
    c: Option<&Controller>,
    member: &PlantMember,
    modes: &[FlexibleMode],
    req: &Requirements,
    objective: Objective,
) -> Result<LoopSummary, PlantError> {
    let unity;
    let alone;
    let (c, member) = match c {
        Some(c) => (c, member),
        None => {
            unity = Controller::single(TransferFunction::gain(1.0)?);
            alone = member.controlled_only();
            (&unity, &alone)
        }
    };
    let compensated = c.loop_gain(member)?;
    let l = &compensated;
    let cl = plant::closed_loop(l)?;
    let m = plant::margins_opts(
        l,
        &plant::MarginOptions {
            closed_loop_poles: Some(&cl.poles),
            closed_loop_stability: Some(cl.stability),
            ..Default::default()
        },
    )?;
    let step: StepInfo = match c.as_single() {
        Some(_) => plant::step_info(&l.unity_feedback()?)?,
        None => plant::step_info(&c.closed_loop_of(member, l.clone())?.reference)?,
    };
    let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
    let mode_damping = modes.iter().filter_map(|fm| nearest_pole(fm, &cl.poles)).collect();
    let verdict = evaluate::acceptance_member(c, member, req, objective)?;
    let meets_spec =
        verdict.checks.iter().filter(|k| HEADLINE_REQUIREMENTS.contains(&k.requirement)).all(|k| k.pass);
    Ok(LoopSummary {
        stability: cl.stability,
        marginal: m.marginal,
        closed_loop_poles: cl.poles.clone(),
        rise_time_s: step.rise_time_s,
        settling_time_s: step.settling_time_s,
        not_settling_reason: step.not_settling_reason.clone(),
        overshoot_pct: step.overshoot_pct,
        final_value: step.final_value,
        gain_margin_db: m.gain_margin_db,
        gain_margin_freq_rad_s: m.gain_margin_freq_rad_s,
        phase_margin_deg: m.phase_margin_deg,
        phase_margin_freq_rad_s: m.phase_margin_freq_rad_s,
        delay_margin_s: finite(m.delay_margin_s),
        real_negative_bands: m.real_negative_bands(),
        disk_alpha: m.disk_margin.map(|d| d.alpha),
        disk_gain_margin_db: m.disk_margin.map(|d| d.gain_margin_db).filter(|v| v.is_finite()),
        disk_phase_margin_deg: m.disk_margin.map(|d| d.phase_margin_deg),
        ms: finite(m.ms),
        ms_freq_rad_s: m.ms.filter(|v| v.is_finite()).and(m.ms_freq_rad_s),
        mode_damping,
        meets_spec,
        meets_requirements: verdict.pass,
        checks: verdict.checks,
        margins: m,
    })
}

/// The closed-loop pole (Im ≥ 0) nearest, in the s-plane, to the plant mode
/// `j·ω_mode·√(1−ζ²) − ζ·ω_mode`.
fn nearest_pole(mode: &FlexibleMode, poles: &[Complex64]) -> Option<ModeDamping> {
    let z = mode.damping_ratio;
    let target = Complex64::new(-z * mode.freq_rad_s, mode.freq_rad_s * (1.0 - z * z).max(0.0).sqrt());
    poles
        .iter()
        .filter(|p| p.im >= 0.0)
        .min_by(|a, b| (*a - target).norm().total_cmp(&(*b - target).norm()))
        .map(|p| ModeDamping {
            plant_mode_freq_rad_s: mode.freq_rad_s,
            closed_loop_pole: *p,
            closed_loop_freq_rad_s: p.norm(),
            damping_ratio: if p.norm() > 0.0 { -p.re / p.norm() } else { 1.0 },
        })
}

/// The step response of `g` over `[0, horizon_s]`, or — when it grows past
/// the double range there (an unstable loop) — over the longest span, halving
/// the horizon, on which it stays finite; the response is then drawn as far
/// as it can be, and its divergence shows in the plot.
pub fn bounded_step_response(
    g: &TransferFunction,
    horizon_s: f64,
    n_points: usize,
) -> Result<plant::TimeResponse, PlantError> {
    let mut h = horizon_s;
    for _ in 0..60 {
        match plant::step_response(g, Some(h), Some(n_points)) {
            Err(PlantError::Numerical { .. }) if h > 1e-9 => h *= 0.5,
            r => return r,
        }
    }
    plant::step_response(g, Some(h), Some(n_points))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_plant() -> TransferFunction {
        plant::FlexibleJoint::table1().transfer_function().unwrap()
    }

    #[test]
    fn paper_plant_alone_is_marginal_with_two_undamped_modes() {
        let g = paper_plant();
        let modes = flexible_modes(&g).unwrap();
        assert_eq!(modes.len(), 2);
        assert!((modes[0].freq_rad_s - 4.8335).abs() < 1e-3, "{modes:?}");
        assert!((modes[1].freq_rad_s - 93.736).abs() < 1e-2, "{modes:?}");
        let s = summarize(
            None,
            &PlantMember::input_disturbance(&g),
            &modes,
            &Requirements::default(),
            Objective::SettlingTime,
        )
        .unwrap();
        assert_eq!(s.stability, Stability::Marginal);
        assert!(!s.meets_spec);
        assert!(!s.meets_requirements);
        let stable = s.checks.iter().find(|c| c.requirement == "closed_loop_stable").unwrap();
        assert!(!stable.pass);
        assert!(s.settling_time_s.is_none());
        // Unit feedback of the undamped arm: closed-loop poles ±j7.276 and ±j93.58, both on the jω axis.
        assert_eq!(s.mode_damping.len(), 2);
        assert!((s.mode_damping[0].closed_loop_freq_rad_s - 7.276).abs() < 1e-2);
        assert!((s.mode_damping[1].closed_loop_freq_rad_s - 93.58).abs() < 1e-1);
        assert!(s.mode_damping.iter().all(|d| d.damping_ratio.abs() < 1e-6));
    }
}
