//! Evaluation of a compensator on one model, and certification over a model
//! set: every requirement checked with the plant crate's exact kernels
//! (closed-loop roots, margins over all crossings, continuous-time step
//! metrics). The optimizer's cost and the final certificate use this same code.

use crate::controller::{Controller, PlantMember, ReferencePath};
use crate::spec::{Objective, Requirements};
use plant::fmt_input;
use plant::Margins;
use plant::Stability;
use plant::{Complex64, PlantError, TransferFunction};
use serde::Serialize;

mod disturbance;
pub use disturbance::disturbance_response;

/// One requirement checked on one model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// Requirement name, e.g. "gain_margin_db".
    pub requirement: &'static str,
    /// The bound, e.g. "≥ 20 dB".
    pub required: String,
    /// Achieved value in the requirement's unit (None when undefined or infinite,
    /// e.g. no phase crossover at all; see `note`).
    pub achieved: Option<f64>,
    /// Explanation of a missing value or of the failure.
    pub note: Option<String>,
    /// True only when the exact check confirms the requirement.
    pub pass: bool,
    /// Normalized amount of violation (0 when met), used by the optimizer.
    #[serde(skip)]
    pub violation: f64,
    /// Signed normalized distance to the bound (negative: slack, positive:
    /// violation), for locating the worst case over a box.
    #[serde(skip)]
    pub margin: f64,
}

/// How much work an evaluation does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every metric, every check (certification and reports).
    Full,
    /// Stop at the first failing stage (stability → margins → sampled loop →
    /// time response), time responses capped: the cheapest screening.
    Search,
    /// The optimizer's inner loop: every stage of a stable loop (so that the
    /// cost sees every violated requirement at once; an unstable loop stops
    /// after the stability stage), time responses capped.
    Graded,
}

/// Evaluation stages, in order: stability, frequency response, sampled
/// loop, time response.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Stability,
    Frequency,
    Sampled,
}

impl Mode {
    /// Whether evaluation stops after `stage`, given the checks so far.
    fn stops(self, stage: Stage, checks: &[Check]) -> bool {
        let failing = !checks.iter().all(|c| c.pass);
        match self {
            Mode::Full => false,
            Mode::Search => failing,
            // Every stage of a stable loop, so that the cost sees every
            // violated requirement at once.
            Mode::Graded => {
                stage == Stage::Stability
                    && checks.iter().any(|c| !c.pass && c.requirement == "closed_loop_stable")
            }
        }
    }
}

/// Everything measured on one model of the set with the compensator in the loop.
#[derive(Debug, Clone, Serialize)]
pub struct ModelEvaluation {
    /// Closed-loop stability from the roots of Dc·Dg + Nc·Ng.
    pub stability: Stability,
    /// Smallest damping ratio −Re p/|p| over the closed-loop poles.
    pub min_damping_ratio: f64,
    /// Closed-loop poles `[re, im]`, rad/s.
    #[serde(serialize_with = "plant::serialize_complex_list")]
    pub closed_loop_poles: Vec<Complex64>,
    /// Headline gain margin (closest to 0 dB over all phase crossovers), dB;
    /// None when there is no phase crossover (infinite margin).
    pub gain_margin_db: Option<f64>,
    /// Its frequency, rad/s.
    pub gain_margin_freq_rad_s: Option<f64>,
    /// Headline phase margin (smallest |PMᵢ|), degrees.
    pub phase_margin_deg: Option<f64>,
    /// Its frequency, rad/s.
    pub phase_margin_freq_rad_s: Option<f64>,
    /// Smallest delay margin, seconds.
    pub delay_margin_s: Option<f64>,
    /// Sensitivity peak ‖S‖∞.
    pub ms: Option<f64>,
    /// Balanced disk margin α (Seiler et al. 2020).
    pub disk_alpha: Option<f64>,
    /// 10–90 % rise time of the closed-loop step, seconds.
    pub rise_time_s: Option<f64>,
    /// 2 % settling time of the closed-loop step, seconds (None: never settles or not computed).
    pub settling_time_s: Option<f64>,
    /// Upper bound on the settling time when the search skipped a step
    /// response longer than its horizon cap, seconds.
    #[serde(skip)]
    pub settling_upper_bound_s: Option<f64>,
    /// Overshoot of the closed-loop step, percent.
    pub overshoot_pct: Option<f64>,
    /// Integrated absolute error of the closed-loop unit step, rad·s (objective `iae` only).
    pub iae: Option<f64>,
    /// Peak |controller output| for the requirement's reference step, N·m (when requested).
    pub peak_torque_nm: Option<f64>,
    /// Smallest damping ratio over the closed-loop poles inside the damping
    /// band (|p| < `damping_band_rad_s`; every pole without a band). None: no
    /// pole in the band.
    pub band_damping_ratio: Option<f64>,
    /// Disturbance response (the requirements' `disturbance_signal`, by
    /// default a unit torque step at the plant input): its peak |y|, output
    /// units per unit of d (rad per N·m for the arm's load step, rad per
    /// N·m·s for an impulse).
    pub disturbance_peak_rad: Option<f64>,
    /// Disturbance settling time to the requirement's band (percent of the
    /// peak, or absolute), seconds (None: not computed or never settles).
    pub disturbance_settling_s: Option<f64>,
    /// Upper bound on the disturbance settling time when a horizon cap or
    /// the sampling budget withheld the exact time, seconds.
    #[serde(skip)]
    pub disturbance_settling_upper_bound_s: Option<f64>,
    /// Peak |u(t)| of the controller output over every t ≥ 0 during the
    /// disturbance response (`max_disturbance_control` only), in the
    /// controller output's unit per unit of d (N·m per N·m of load step for
    /// the arm).
    pub disturbance_control_peak: Option<f64>,
    /// Load-disturbance IAE ∫|y| dt, rad·s per N·m (objective `disturbance_iae` only).
    pub disturbance_iae: Option<f64>,
    /// max |C(jω)| over the noise band, controller units (N·m/rad for the
    /// arm); of the link channel for a controller on two measured signals.
    pub noise_gain: Option<f64>,
    /// max |C_motor(jω)| over the noise band, N·m/rad (a controller that
    /// also feeds back the motor angle, with `max_motor_noise_gain`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_noise_gain: Option<f64>,
    /// max |C·S(jω)| over its band, controller units.
    pub cs_peak: Option<f64>,
    /// The sampled loop's margins, when a sample time is required.
    pub sampled: Option<SampledSummary>,
    /// Every requirement with its achieved value.
    pub checks: Vec<Check>,
    /// All checks pass.
    pub pass: bool,
    /// The full margin set (crossover lists), for reports.
    #[serde(skip)]
    pub margins: Option<Margins>,
}

/// The sampled loop (controller by Tustin, plant by ZOH, computation delay)
/// on one model: the same margin definitions on z = e^{jωTs}.
#[derive(Debug, Clone, Serialize)]
pub struct SampledSummary {
    /// Sample time, s.
    pub ts_s: f64,
    /// Computation delay, samples.
    pub delay_samples: u32,
    /// Stability of the sampled closed loop (roots inside the unit circle).
    pub stability: Stability,
    /// Smallest distance from 0 dB over the sampled phase crossovers, dB (None: none).
    pub gain_margin_db: Option<f64>,
    /// Smallest |PMᵢ| over the sampled gain crossovers, degrees (None: none).
    pub phase_margin_deg: Option<f64>,
    /// The sampled margins, for reports.
    #[serde(skip)]
    pub margins: Margins,
}

impl ModelEvaluation {
    /// Objective value on this model (seconds for the settling times, rad·s
    /// for the IAEs), None when undefined. The disturbance settling time is
    /// its upper bound when a horizon cap withheld it, None when it never
    /// settles (then it scores worse than any that settles).
    pub fn objective(&self, o: Objective) -> Option<f64> {
        match o {
            Objective::SettlingTime => self.settling_time_s,
            Objective::Iae => self.iae,
            Objective::DisturbanceIae => self.disturbance_iae,
            Objective::DisturbanceSettling => {
                self.disturbance_settling_s.or(self.disturbance_settling_upper_bound_s)
            }
        }
    }

    /// Sum of normalized violations over the checks.
    pub fn total_violation(&self) -> f64 {
        self.checks.iter().map(|c| c.violation).sum()
    }
}

fn check(requirement: &'static str, required: String, achieved: Option<f64>, violation: f64) -> Check {
    Check {
        requirement,
        required,
        achieved,
        note: None,
        pass: violation <= 0.0,
        violation: violation.max(0.0),
        margin: violation,
    }
}

/// Evaluate compensator `c` on plant `g` against `req`.
pub fn evaluate(
    c: &TransferFunction,
    g: &TransferFunction,
    req: &Requirements,
    objective: Objective,
    mode: Mode,
) -> Result<ModelEvaluation, PlantError> {
    evaluate_capped(c, g, req, objective, mode, None)
}

/// As [`evaluate`], with the closed-loop step examined over at most
/// `horizon_cap_s` seconds (in [`Mode::Search`] and [`Mode::Graded`]; see
/// [`plant::StepInfoOptions::max_horizon_s`]): a candidate that
/// settles later gets no settling time, which the optimizer scores as a
/// plateau instead of paying for its long simulation.
pub fn evaluate_capped(
    c: &TransferFunction,
    g: &TransferFunction,
    req: &Requirements,
    objective: Objective,
    mode: Mode,
    horizon_cap_s: Option<f64>,
) -> Result<ModelEvaluation, PlantError> {
    evaluate_prepared(c, &PreparedPlant::new(g, req)?, req, objective, mode, horizon_cap_s)
}

/// A plant with what every evaluation of it needs regardless of the
/// controller, computed once: its ZOH equivalent with the computation delay
/// in the w-plane, when the requirements ask for the sampled loop.
#[derive(Debug, Clone)]
pub struct PreparedPlant {
    /// The plant.
    pub tf: TransferFunction,
    /// The plant as a family member (from [`PreparedPlant::new`]: one
    /// measured signal, the disturbance at its input; from
    /// [`PreparedPlant::from_member`]: the member given).
    pub member: PlantMember,
    /// ZOH(Gᵢ)·z⁻ᵈ in the w-plane, one per measured signal (None without
    /// a sample-time requirement).
    sampled_w: Option<Vec<plant::sampled::wplane::WTf>>,
    /// The largest magnitude of a pole or zero of the paths to the measured
    /// signals, rad/s (with a sample-time requirement; for its Nyquist check).
    plant_fastest_rad_s: Option<f64>,
}

impl PreparedPlant {
    /// Prepare `g` for evaluations against `req`, the disturbance at its input.
    pub fn new(g: &TransferFunction, req: &Requirements) -> Result<PreparedPlant, PlantError> {
        PreparedPlant::from_member(&PlantMember::input_disturbance(g), req)
    }

    /// Prepare the family member `member` (its controlled output and its
    /// disturbance path) for evaluations against `req`.
    pub fn from_member(member: &PlantMember, req: &Requirements) -> Result<PreparedPlant, PlantError> {
        let g = member.controlled()?;
        let sampled_w = match req.sample_time_s {
            Some(ts) => Some(sampled_paths(member, ts, req.delay_samples)?),
            None => None,
        };
        let plant_fastest_rad_s = match req.sample_time_s {
            Some(_) => Some(fastest_rad_s(member)?),
            None => None,
        };
        Ok(PreparedPlant { tf: g, member: member.clone(), sampled_w, plant_fastest_rad_s })
    }
}

/// The largest magnitude of a finite pole or zero of the paths from the
/// plant input to the measured signals of `member`, rad/s.
fn fastest_rad_s(member: &PlantMember) -> Result<f64, PlantError> {
    let mut w: f64 = 0.0;
    for i in 0..member.signals() {
        let g = member.transfer_function(i)?;
        w = g.poles()?.iter().chain(&g.zeros()?).fold(w, |a, r| a.max(r.norm()));
    }
    Ok(w)
}

/// ZOH(Gᵢ)·z⁻ᵈ in the w-plane for every measured signal i of `member`.
fn sampled_paths(
    member: &PlantMember,
    ts: f64,
    delay_samples: u32,
) -> Result<Vec<plant::sampled::wplane::WTf>, PlantError> {
    let delay = plant::sampled::delay_w(delay_samples, ts);
    (0..member.signals())
        .map(|i| Ok(plant::sampled::wplane::zoh_w(&member.transfer_function(i)?, ts)?.series(&delay)))
        .collect()
}

/// As [`evaluate_capped`], on a [`PreparedPlant`] (the optimizer prepares
/// each model once): the one-channel controller `c` in
/// [`evaluate_controller`].
pub fn evaluate_prepared(
    c: &TransferFunction,
    pg: &PreparedPlant,
    req: &Requirements,
    objective: Objective,
    mode: Mode,
    horizon_cap_s: Option<f64>,
) -> Result<ModelEvaluation, PlantError> {
    evaluate_controller(&Controller::single(c.clone()), pg, req, objective, mode, horizon_cap_s)
}

/// Evaluate the controller `k` (its channels and reference path,
/// [`crate::controller`]) on a [`PreparedPlant`]. The stages run in order —
/// closed-loop stability, margins and frequency-domain bounds, the sampled
/// loop, time responses — and `mode` says after which stage a failing loop
/// stops. The margins are those of the loop broken at the plant input,
/// continuous and sampled (each channel by Tustin, each measured signal's
/// path by ZOH, the computation delay at the input); `max_noise_gain`
/// bounds the first (link) channel and `max_motor_noise_gain` the second;
/// |C·S|, defined for one channel only, is refused, naming the requirement,
/// for a controller with several. The time responses are those of the
/// reference path (`y₀/r`) and of the disturbance.
pub fn evaluate_controller(
    k: &Controller,
    pg: &PreparedPlant,
    req: &Requirements,
    objective: Objective,
    mode: Mode,
    horizon_cap_s: Option<f64>,
) -> Result<ModelEvaluation, PlantError> {
    let l = k.loop_gain(&pg.member)?;
    // Only the closed-loop roots: the open-loop pole counts of a full
    // `ClosedLoop` would cost a second eigenvalue problem nobody reads here.
    let cl_poles = plant::closed_loop_poles(&l)?;
    let mut ev = ModelEvaluation::unevaluated(plant::closed_loop_stability(&l)?, cl_poles);
    let lp = Loop { k, member: &pg.member, g: &pg.tf, l: &l };
    stability_checks(&mut ev, req);
    if !mode.stops(Stage::Stability, &ev.checks) {
        frequency_checks(&mut ev, &lp, req, mode)?;
        if !mode.stops(Stage::Frequency, &ev.checks) {
            let sampled_done = match req.sample_time_s {
                Some(ts) => {
                    sampled_checks(&mut ev, &lp, pg, req, ts)?;
                    !mode.stops(Stage::Sampled, &ev.checks)
                }
                None => true,
            };
            if sampled_done {
                let cap = if mode == Mode::Full { None } else { horizon_cap_s };
                time_response_checks(&mut ev, &lp, req, objective, mode, cap)?;
            }
        }
    }
    ev.pass = ev.checks.iter().all(|c| c.pass);
    Ok(ev)
}

/// The acceptance rule: whether the loop `C·G` meets `req`, decided exactly
/// (no tolerance) with every metric computed ([`Mode::Full`]). The result's
/// `checks` are the per-requirement rows — requirement, bound, achieved
/// value, signed normalized margin, pass — and `pass` is true only when every
/// row passes. Certification (of a design and of its convex warm start),
/// the comparison and report, the box search and the sweep all decide with
/// this function and read its rows; the optimizer's cost runs the same
/// stages in a cheaper [`Mode`].
pub fn acceptance(
    c: &TransferFunction,
    g: &TransferFunction,
    req: &Requirements,
    objective: Objective,
) -> Result<ModelEvaluation, PlantError> {
    evaluate(c, g, req, objective, Mode::Full)
}

/// The pieces of one loop: the controller, the plant member and the loop
/// gain `L` broken at the plant input.
struct Loop<'a> {
    k: &'a Controller,
    member: &'a PlantMember,
    /// The controlled output's plant `G₀`.
    g: &'a TransferFunction,
    l: &'a TransferFunction,
}

impl Loop<'_> {
    /// The controller's single transfer function, for the stages defined
    /// for one channel only; an error naming `requirement` otherwise.
    fn single(&self, requirement: &str) -> Result<&TransferFunction, PlantError> {
        self.k.as_single().ok_or_else(|| PlantError::Invalid {
            field: requirement.into(),
            message: format!(
                "defined for a one-channel controller; this one has {} feedback channel(s){}",
                self.k.feedback().len(),
                if matches!(self.k.reference(), ReferencePath::Error) { "" } else { " and a reference path" }
            ),
        })
    }
}

impl ModelEvaluation {
    /// An evaluation with only the closed-loop poles known.
    fn unevaluated(stability: Stability, poles: Vec<Complex64>) -> ModelEvaluation {
        let zeta_min = poles.iter().map(|p| -p.re / p.norm().max(1e-300)).fold(f64::INFINITY, f64::min);
        ModelEvaluation {
            stability,
            min_damping_ratio: zeta_min,
            closed_loop_poles: poles,
            gain_margin_db: None,
            gain_margin_freq_rad_s: None,
            phase_margin_deg: None,
            phase_margin_freq_rad_s: None,
            delay_margin_s: None,
            ms: None,
            disk_alpha: None,
            rise_time_s: None,
            settling_time_s: None,
            settling_upper_bound_s: None,
            overshoot_pct: None,
            iae: None,
            peak_torque_nm: None,
            band_damping_ratio: None,
            disturbance_peak_rad: None,
            disturbance_settling_s: None,
            disturbance_settling_upper_bound_s: None,
            disturbance_control_peak: None,
            disturbance_iae: None,
            noise_gain: None,
            motor_noise_gain: None,
            cs_peak: None,
            sampled: None,
            checks: Vec::new(),
            pass: false,
            margins: None,
        }
    }
}

/// Stage 1: asymptotic stability (violation grows with the worst relative
/// real part) and the damping of the closed-loop poles in the damping band.
fn stability_checks(ev: &mut ModelEvaluation, req: &Requirements) {
    let worst =
        ev.closed_loop_poles.iter().map(|p| p.re / p.norm().max(1e-300)).fold(f64::NEG_INFINITY, f64::max);
    let stable = ev.stability == Stability::Stable;
    let mut st = check(
        "closed_loop_stable",
        "asymptotically stable".into(),
        Some(worst),
        if stable { 0.0 } else { 1.0 + worst.max(0.0) * 10.0 },
    );
    st.margin = worst;
    if stable {
        st.note = Some(format!("least relative damping: max Re p/|p| = {worst:.4e}"));
    } else {
        st.note = Some(format!("closed loop is {}", ev.stability));
    }
    ev.checks.push(st);
    if let Some(zmin) = req.min_damping_ratio {
        let band = req.damping_band_rad_s.unwrap_or(f64::INFINITY);
        let z = band_damping_ratio(&ev.closed_loop_poles, band);
        ev.band_damping_ratio = z;
        let required = match req.damping_band_rad_s {
            Some(b) => {
                format!("≥ {} for closed-loop poles with |p| < {} rad/s", fmt_input(zmin), fmt_input(b))
            }
            None => format!("≥ {} for every closed-loop pole", fmt_input(zmin)),
        };
        let mut c = check("min_damping_ratio", required, z, z.map_or(0.0, |z| (zmin - z) / zmin));
        if z.is_none() {
            c.note = Some("no closed-loop pole in the band".into());
        }
        ev.checks.push(c);
    }
}

/// Stage 2: the margins over all crossings and every frequency-domain bound
/// (Ms, disk margin, crossover, delay margin, steady-state error,
/// controller noise gain, |C·S|).
fn frequency_checks(
    ev: &mut ModelEvaluation,
    lp: &Loop,
    req: &Requirements,
    mode: Mode,
) -> Result<(), PlantError> {
    let peaks = mode == Mode::Full || req.max_ms.is_some() || req.min_disk_margin_alpha.is_some();
    let peaks = if peaks { plant::MarginPeaks::All } else { plant::MarginPeaks::None };
    let m = plant::margins_opts(
        lp.l,
        &plant::MarginOptions {
            peaks,
            closed_loop_poles: Some(&ev.closed_loop_poles),
            closed_loop_stability: Some(ev.stability),
        },
    )?;
    ev.gain_margin_db = m.gain_margin_db;
    ev.gain_margin_freq_rad_s = m.gain_margin_freq_rad_s;
    ev.phase_margin_deg = m.phase_margin_deg;
    ev.phase_margin_freq_rad_s = m.phase_margin_freq_rad_s;
    ev.delay_margin_s = m.delay_margin_s;
    ev.ms = m.ms;
    ev.disk_alpha = m.disk_margin.map(|d| d.alpha);

    ev.checks.extend(margin_checks(&m, req, MarginNames::CONTINUOUS));
    if let Some(ms_max) = req.max_ms {
        let v = ev.ms;
        ev.checks.push(check(
            "max_ms",
            format!("≤ {}", fmt_input(ms_max)),
            v,
            v.map_or(1.0, |v| (v - ms_max) / ms_max),
        ));
    }
    if let Some(amin) = req.min_disk_margin_alpha {
        let v = ev.disk_alpha;
        let mut c = check(
            "min_disk_margin_alpha",
            format!("≥ {} (balanced disk margin α)", fmt_input(amin)),
            v,
            v.map_or(1.0, |v| (amin - v) / amin),
        );
        if let Some(d) = m.disk_margin {
            c.note = Some(format!("±{:.3} dB, ±{:.2}°", d.gain_margin_db, d.phase_margin_deg));
        }
        ev.checks.push(c);
    }
    if let Some(wmin) = req.min_crossover_rad_s {
        let v = m.gain_crossovers.first().map(|g| g.freq_rad_s);
        ev.checks.push(check(
            "min_crossover_rad_s",
            format!("≥ {} rad/s", fmt_input(wmin)),
            v,
            v.map_or(1.0, |v| (wmin - v) / wmin),
        ));
    }
    if let Some(dmin) = req.min_delay_margin_s {
        let v = m.delay_margin_s;
        ev.checks.push(check(
            "min_delay_margin_s",
            format!("≥ {} s", fmt_input(dmin)),
            v,
            v.map_or(1.0, |v| (dmin - v) / dmin),
        ));
    }
    if req.zero_steady_state_error {
        ev.checks.push(match lp.k.as_single() {
            Some(_) => steady_state_check(lp.l),
            None => reference_dc_check(&lp.k.closed_loop_of(lp.member, lp.l.clone())?.reference),
        });
    }
    // The motor channel's bound: of a controller that has one (a loop
    // without it, e.g. the plant alone in a comparison, has no such row; a
    // design refuses the bound for a one-channel structure up front).
    if let (Some(nmax), Some(wn), Some(c)) =
        (req.max_motor_noise_gain, req.noise_band_from_rad_s, lp.k.feedback().get(1))
    {
        let v = high_frequency_gain(c, wn)?;
        ev.motor_noise_gain = Some(v);
        ev.checks.push(check(
            "max_motor_noise_gain",
            format!("≤ {} for ω ≥ {} rad/s (max |C_motor(jω)|)", fmt_input(nmax), fmt_input(wn)),
            Some(v),
            (v - nmax) / nmax,
        ));
    }
    if let (Some(nmax), Some(wn)) = (req.max_noise_gain, req.noise_band_from_rad_s) {
        // The link channel (signal 0): the controller itself for one channel.
        let v = high_frequency_gain(&lp.k.feedback()[0], wn)?;
        ev.noise_gain = Some(v);
        ev.checks.push(check(
            "max_noise_gain",
            format!("≤ {} for ω ≥ {} rad/s (max |C(jω)|)", fmt_input(nmax), fmt_input(wn)),
            Some(v),
            (v - nmax) / nmax,
        ));
    }
    if let (Some(cmax), Some(wc)) = (req.max_cs_gain, req.cs_band_from_rad_s) {
        let cs = controller_sensitivity(lp.single("max_cs")?, lp.g)?;
        let (v, w) = plant::peak_gain_above(&cs, wc)?;
        ev.cs_peak = Some(v);
        let mut ck = check(
            "max_cs_gain",
            format!("≤ {} for ω ≥ {} rad/s (max |C·S(jω)|)", fmt_input(cmax), fmt_input(wc)),
            Some(v),
            (v - cmax) / cmax,
        );
        ck.note = Some(if w.is_finite() { format!("at {w:.4} rad/s") } else { "as ω → ∞".into() });
        ev.checks.push(ck);
    }
    ev.margins = Some(m);
    Ok(())
}

/// Zero steady-state error to a step: |1 − T(0)| ≤ 1e-9, T(0) = N(0)/(D(0) + N(0)).
fn steady_state_check(l: &TransferFunction) -> Check {
    let n0 = l.num().constant_term();
    let d0 = l.den().constant_term();
    dc_gain_check(n0 / (d0 + n0), "achieved: |1 − T(0)|")
}

/// Zero steady-state error of a reference path `t = y₀/r` (several channels
/// or a reference filter): `|1 − t(0)| ≤ 1e-9`, t(0) the limit at s = 0 —
/// the lowest-order coefficients of numerator and denominator after the
/// exact factors of s both carry (the integrators of the channels and of the
/// reference path) are removed.
fn reference_dc_check(t: &TransferFunction) -> Check {
    let lowest = |p: &plant::Poly| -> (usize, f64) {
        let c = p.coeffs();
        let zeros = c.iter().rev().take_while(|&&v| v == 0.0).count();
        (zeros, if zeros < c.len() { c[c.len() - 1 - zeros] } else { 0.0 })
    };
    let ((zn, n0), (zd, d0)) = (lowest(t.num()), lowest(t.den()));
    let t0 = match zn.cmp(&zd) {
        std::cmp::Ordering::Equal => n0 / d0,
        std::cmp::Ordering::Greater => 0.0,
        std::cmp::Ordering::Less => f64::INFINITY,
    };
    dc_gain_check(t0, "achieved: |1 − T(0)|, T the reference path y/r")
}

/// The `zero_steady_state_error` row for the closed-loop DC gain `t0`.
fn dc_gain_check(t0: f64, note: &str) -> Check {
    let err = (1.0 - t0).abs();
    let mut c = check(
        "zero_steady_state_error",
        "closed-loop DC gain = 1".into(),
        Some(err),
        if err <= 1e-9 { 0.0 } else { 1.0 },
    );
    c.note = Some(note.into());
    c
}

/// Stage 3: the sampled implementation at `ts` seconds (controller by
/// Tustin, plant by ZOH, computation delay): stable, and GM/PM with the
/// continuous definitions on z = e^{jωTs}.
fn sampled_checks(
    ev: &mut ModelEvaluation,
    lp: &Loop,
    pg: &PreparedPlant,
    req: &Requirements,
    ts: f64,
) -> Result<(), PlantError> {
    let computed;
    let paths = match &pg.sampled_w {
        Some(gw) => gw,
        None => {
            computed = sampled_paths(lp.member, ts, req.delay_samples)?;
            &computed
        }
    };
    // The Nyquist limit an export holds the implementation to: every pole
    // and zero of each channel, of the reference path and of the plant
    // below π/Ts (`plant::sampled::max_sample_time`).
    let plant_w = match pg.plant_fastest_rad_s {
        Some(w) => w,
        None => fastest_rad_s(lp.member)?,
    };
    let mut fastest = (plant_w, "the plant".to_string());
    let names = ["C_link", "C_motor"];
    let mut consider = |c: &TransferFunction, what: &str| -> Result<(), PlantError> {
        for r in c.poles()?.iter().chain(&c.zeros()?) {
            if r.norm() > fastest.0 {
                fastest = (r.norm(), what.to_string());
            }
        }
        Ok(())
    };
    match lp.k.feedback() {
        [c] => consider(c, "the controller")?,
        cs => {
            for (i, c) in cs.iter().enumerate() {
                consider(c, names.get(i).copied().unwrap_or("a channel"))?;
            }
        }
    }
    if let ReferencePath::Filter(cr) = lp.k.reference() {
        consider(cr, "C_r")?;
    }
    let nyquist = std::f64::consts::PI / ts;
    let mut ny = check(
        "sampled_nyquist",
        format!("every pole and zero below π/Ts = {} rad/s", plant::fmt_g(nyquist)),
        Some(fastest.0),
        (fastest.0 - nyquist) / nyquist,
    );
    ny.note = Some(format!("fastest: {} rad/s, of {}", plant::fmt_g(fastest.0), fastest.1));
    ev.checks.push(ny);
    let cw: Vec<_> =
        lp.k.feedback().iter().map(|c| plant::sampled::wplane::tustin_w(c, ts, 2.0 / ts)).collect();
    let lw = plant::sampled::loop_at_input_w(&cw, paths)?;
    let ms_only = plant::MarginOptions { peaks: plant::MarginPeaks::Ms, ..Default::default() };
    let sm = plant::sampled::sampled_margins_opts(&lw, &ms_only)?.margins;
    let stab = sm.closed_loop_stability;
    let mut st = check(
        "sampled_stable",
        format!("stable at Ts = {} s with {} sample(s) of delay", fmt_input(ts), req.delay_samples),
        None,
        if stab == Stability::Stable { 0.0 } else { 1.0 },
    );
    st.note = Some(format!("sampled closed loop is {stab}"));
    ev.checks.push(st);
    let mc = margin_checks(&sm, req, MarginNames::SAMPLED);
    ev.sampled = Some(SampledSummary {
        ts_s: ts,
        delay_samples: req.delay_samples,
        stability: stab,
        gain_margin_db: mc[0].achieved,
        phase_margin_deg: mc[1].achieved,
        margins: sm,
    });
    ev.checks.extend(mc);
    Ok(())
}

/// Stage 4: the time responses — the reference step of T = L/(1+L)
/// (settling time, overshoot, IAE), the disturbance responses of y and u
/// (the `disturbance` submodule) and the controller output — examined over
/// at most `cap` seconds.
fn time_response_checks(
    ev: &mut ModelEvaluation,
    lp: &Loop,
    req: &Requirements,
    objective: Objective,
    mode: Mode,
    cap: Option<f64>,
) -> Result<(), PlantError> {
    let paths = lp.k.closed_loop_of(lp.member, lp.l.clone())?;
    let t = &paths.reference;
    let search = mode != Mode::Full;
    let opts = plant::StepInfoOptions {
        max_horizon_s: cap,
        // The search needs the exact peak only to check an overshoot bound.
        exact_peak: !search || req.max_overshoot_pct.is_some(),
        ..Default::default()
    };
    // T's poles are the roots of D + N, found in stage 1 (with a reference
    // path whose poles are not the loop's, T has those too: found here).
    let info = if t.den().degree() == ev.closed_loop_poles.len() {
        plant::step_info_with_poles(t, &opts, &ev.closed_loop_poles)?
    } else {
        plant::step_info_with(t, &opts)?
    };
    ev.rise_time_s = info.rise_time_s;
    ev.settling_time_s = info.settling_time_s;
    if info.settling_time_s.is_none() && info.settles {
        ev.settling_upper_bound_s = Some(info.horizon_s);
    }
    ev.overshoot_pct = info.overshoot_pct;
    if let Some(tmax) = req.max_settling_time_s {
        let v = info.settling_time_s;
        ev.checks.push(check(
            "max_settling_time_s",
            format!("≤ {} s", fmt_input(tmax)),
            v,
            v.map_or(1.0, |v| (v - tmax) / tmax),
        ));
    }
    if let Some(omax) = req.max_overshoot_pct {
        let v = info.overshoot_pct;
        ev.checks.push(check(
            "max_overshoot_pct",
            format!("≤ {} %", fmt_input(omax)),
            v,
            v.map_or(1.0, |v| (v - omax) / omax.max(1.0)),
        ));
    }
    if objective == Objective::Iae {
        ev.iae = Some(iae(t, 1.0)?);
    }
    disturbance::disturbance_checks(ev, &paths, req, objective, !search, cap)?;
    if let Some(umax) = req.max_torque_nm {
        // u/r: for one channel numerator Nc·Dg, denominator Dc·Dg + Nc·Ng.
        let ui = plant::step_info(&paths.effort)?;
        let v = ui.peak.map(|p| p * req.torque_step_rad);
        ev.peak_torque_nm = v;
        ev.checks.push(check(
            "max_torque_nm",
            format!("≤ {} N·m for a {} rad step", fmt_input(umax), fmt_input(req.torque_step_rad)),
            v,
            v.map_or(1.0, |v| (v - umax) / umax),
        ));
    }
    Ok(())
}

/// Integrated absolute error ∫|r − y(t)| dt of the unit step of `t` about
/// the level `r` (1 for a reference step, 0 for a disturbance): trapezoid
/// rule on the exact samples of the continuous response over the automatic horizon.
fn iae(t: &TransferFunction, r: f64) -> Result<f64, PlantError> {
    let resp = plant::step_response(t, None, Some(4000))?;
    let mut s = 0.0;
    for i in 1..resp.time_s.len() {
        let dt = resp.time_s[i] - resp.time_s[i - 1];
        s += 0.5 * dt * ((r - resp.output[i]).abs() + (r - resp.output[i - 1]).abs());
    }
    Ok(s)
}

/// `C·S = Nc·Dg / (Dc·Dg + Nc·Ng)`: controller output per unit of sensor
/// noise (or of reference), formed without cancellation.
pub fn controller_sensitivity(
    c: &TransferFunction,
    g: &TransferFunction,
) -> Result<TransferFunction, PlantError> {
    let num = c.num().mul(g.den());
    let den = c.den().mul(g.den()).add(&c.num().mul(g.num()));
    TransferFunction::from_polys(num, den)
}

/// Smallest damping ratio ζ = −Re p/|p| over the poles with |p| < `band_rad_s`
/// (None when no pole lies in the band).
pub fn band_damping_ratio(poles: &[Complex64], band_rad_s: f64) -> Option<f64> {
    poles
        .iter()
        .filter(|p| p.norm() < band_rad_s)
        .map(|p| -p.re / p.norm().max(1e-300))
        .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.min(v))))
}

/// Requirement names of the margin checks of one loop.
struct MarginNames {
    gm: &'static str,
    pm: &'static str,
    what: &'static str,
}

impl MarginNames {
    const CONTINUOUS: MarginNames = MarginNames { gm: "gain_margin_db", pm: "phase_margin_deg", what: "" };
    const SAMPLED: MarginNames = MarginNames {
        gm: "sampled_gain_margin_db",
        pm: "sampled_phase_margin_deg",
        what: " of the sampled loop",
    };
}

/// Smallest distance from 0 dB over the phase crossovers of `m`, dB: the
/// value a gain-margin requirement bounds (0 when L(jω) is real and negative
/// over a band; None without any phase crossover, an infinite margin).
pub fn worst_gain_margin_distance_db(m: &Margins) -> Option<f64> {
    if m.band_gain_margins.is_empty() {
        m.phase_crossovers
            .iter()
            .map(|p| p.gain_margin_db.abs())
            .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.min(v))))
    } else {
        Some(0.0)
    }
}

/// Smallest |PMᵢ| over the gain crossovers of `m`, degrees: the value a
/// phase-margin requirement bounds (None without any gain crossover).
pub fn worst_phase_margin_deg(m: &Margins) -> Option<f64> {
    m.gain_crossovers
        .iter()
        .map(|g| g.phase_margin_deg.abs())
        .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.min(v))))
}

/// The GM and PM checks of one loop's margins (in that order). "GM ≥ g dB,
/// PM ≥ p°" means: every phase crossover at least g dB from 0 dB (upper and
/// lower gain margins), a band where L(jω) is real and negative counting as
/// a crossover at 0 dB (it fails every g > 0); every gain crossover with
/// |PMᵢ| ≥ p. The normalized violation is (bound − worst)/max(bound, 1).
fn margin_checks(m: &Margins, req: &Requirements, names: MarginNames) -> Vec<Check> {
    let gm_worst = worst_gain_margin_distance_db(m);
    let g_req = req.gain_margin_db;
    let mut gm = check(
        names.gm,
        format!("≥ {} dB from 0 dB at every phase crossover{}", fmt_input(g_req), names.what),
        gm_worst,
        gm_worst.map_or(0.0, |v| (g_req - v) / g_req.max(1.0)),
    );
    if gm_worst.is_none() {
        gm.note = Some("no phase crossover (infinite gain margin)".into());
    } else if !m.band_gain_margins.is_empty() {
        gm.note = Some("L(jω) is real and negative over a band".into());
    }
    let pm_worst = worst_phase_margin_deg(m);
    let p_req = req.phase_margin_deg;
    let mut pm = check(
        names.pm,
        format!("≥ {}° (|PMᵢ|) at every gain crossover{}", fmt_input(p_req), names.what),
        pm_worst,
        pm_worst.map_or(0.0, |v| (p_req - v) / p_req.max(1.0)),
    );
    if pm_worst.is_none() {
        pm.note = Some("no gain crossover (infinite phase margin)".into());
    } else if let Some(g) =
        m.gain_crossovers.iter().min_by(|a, b| a.phase_margin_deg.abs().total_cmp(&b.phase_margin_deg.abs()))
    {
        pm.note = Some(format!("PM {:+.4}° at {:.4} rad/s", g.phase_margin_deg, g.freq_rad_s));
    }
    if m.closed_loop_stability == Stability::Unstable {
        // A margin is only a margin of a stable loop: the requirement fails
        // and no value is shown (the search's graded violation is kept). A
        // marginal loop keeps its values (0 dB across a real-negative band).
        for c in [&mut gm, &mut pm] {
            c.pass = false;
            c.achieved = None;
            c.note = Some(format!(
                "the{} closed loop is {}: no margin (a margin is only a margin of a stable loop)",
                if names.gm == MarginNames::SAMPLED.gm { " sampled" } else { "" },
                m.closed_loop_stability
            ));
        }
    }
    vec![gm, pm]
}

/// max |C(jω)| over ω ≥ `from_rad_s`, exactly ([`plant::peak_gain_above`]).
pub fn high_frequency_gain(c: &TransferFunction, from_rad_s: f64) -> Result<f64, PlantError> {
    Ok(plant::peak_gain_above(c, from_rad_s)?.0)
}

/// Results over a whole model set.
#[derive(Debug, Clone, Serialize)]
pub struct Certification {
    /// True only when every check on every model passes the exact evaluation.
    pub certified: bool,
    /// Per-model evaluations, in model-set order.
    pub models: Vec<ModelEvaluation>,
    /// The requirement that fails by the largest normalized amount (None if certified).
    pub binding_requirement: Option<String>,
}

/// Decide certification of `c` on every plant by the [`acceptance`] rule.
pub fn certify(
    c: &TransferFunction,
    plants: &[TransferFunction],
    req: &Requirements,
    objective: Objective,
) -> Result<Certification, PlantError> {
    let members: Vec<PlantMember> = plants.iter().map(PlantMember::input_disturbance).collect();
    certify_members(&Controller::single(c.clone()), &members, req, objective)
}

/// The [`acceptance`] rule on a plant member: its controlled output and its
/// own disturbance path.
pub fn acceptance_member(
    k: &Controller,
    m: &PlantMember,
    req: &Requirements,
    objective: Objective,
) -> Result<ModelEvaluation, PlantError> {
    let pg = PreparedPlant::from_member(m, req)?;
    evaluate_controller(k, &pg, req, objective, Mode::Full, None)
}

/// [`certify`] of the controller `k` on plant members (each with its
/// disturbance path and one measured signal per channel of `k`).
pub fn certify_members(
    k: &Controller,
    plants: &[PlantMember],
    req: &Requirements,
    objective: Objective,
) -> Result<Certification, PlantError> {
    let models =
        plants.iter().map(|m| acceptance_member(k, m, req, objective)).collect::<Result<Vec<_>, _>>()?;
    let certified = models.iter().all(|m| m.pass);
    let binding = models
        .iter()
        .flat_map(|m| m.checks.iter())
        .filter(|c| !c.pass)
        .max_by(|a, b| a.violation.total_cmp(&b.violation))
        .map(|c| format!("{} ({})", c.requirement, c.required));
    Ok(Certification { certified, models, binding_requirement: binding })
}
