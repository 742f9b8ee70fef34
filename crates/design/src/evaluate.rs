//! Evaluation of a compensator on one model, and certification over a model
//! set: every requirement checked with the plant crate's exact kernels
//! (closed-loop roots, margins over all crossings, continuous-time step
//! metrics). The optimizer's cost and the final certificate use this same code.

use crate::spec::{Objective, Requirements};
use plant::margins::{self, Margins};
use plant::stability::{self, Stability};
use plant::timeresp;
use plant::{Complex64, PlantError, TransferFunction};
use serde::Serialize;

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
}

/// How much work an evaluation does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every metric, every check (certification and reports).
    Full,
    /// Stop at the first failing stage (stability → margins → time response):
    /// the optimizer's inner loop.
    Search,
}

/// Everything measured on one model of the set with the compensator in the loop.
#[derive(Debug, Clone, Serialize)]
pub struct ModelEvaluation {
    /// Closed-loop stability from the roots of Dc·Dg + Nc·Ng.
    pub stability: Stability,
    /// Smallest damping ratio −Re p/|p| over the closed-loop poles.
    pub min_damping_ratio: f64,
    /// Closed-loop poles `[re, im]`, rad/s.
    #[serde(serialize_with = "plant::stability::serialize_complex_list")]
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
    /// Every requirement with its achieved value.
    pub checks: Vec<Check>,
    /// All checks pass.
    pub pass: bool,
    /// The full margin set (crossover lists), for reports.
    #[serde(skip)]
    pub margins: Option<Margins>,
}

impl ModelEvaluation {
    /// Objective value on this model (seconds or rad·s), None when undefined.
    pub fn objective(&self, o: Objective) -> Option<f64> {
        match o {
            Objective::SettlingTime => self.settling_time_s,
            Objective::Iae => self.iae,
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
/// `horizon_cap_s` seconds (in [`Mode::Search`] only; see
/// [`plant::timeresp::StepInfoOptions::max_horizon_s`]): a candidate that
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
    let l = c.series(g);
    // Only the closed-loop roots: the open-loop pole counts of a full
    // `ClosedLoop` would cost a second eigenvalue problem nobody reads here.
    let cl_poles = stability::closed_loop_poles(&l)?;
    let cl_stability = stability::classify(&cl_poles);
    let zeta_min = cl_poles.iter().map(|p| -p.re / p.norm().max(1e-300)).fold(f64::INFINITY, f64::min);
    let mut ev = ModelEvaluation {
        stability: cl_stability,
        min_damping_ratio: zeta_min,
        closed_loop_poles: cl_poles.clone(),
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
        checks: Vec::new(),
        pass: false,
        margins: None,
    };

    // 1. Asymptotic stability. Violation grows with the worst relative real part.
    let worst = cl_poles.iter().map(|p| p.re / p.norm().max(1e-300)).fold(f64::NEG_INFINITY, f64::max);
    let stable = cl_stability == Stability::Stable;
    let mut st = check(
        "closed_loop_stable",
        "asymptotically stable".into(),
        Some(worst),
        if stable { 0.0 } else { 1.0 + worst.max(0.0) * 10.0 },
    );
    if !stable {
        st.note = Some(format!("closed loop is {cl_stability}"));
    }
    ev.checks.push(st);
    if let Some(zmin) = req.min_damping_ratio {
        ev.checks.push(check(
            "min_damping_ratio",
            format!("≥ {zmin} for every closed-loop pole"),
            Some(zeta_min),
            (zmin - zeta_min) / zmin,
        ));
    }
    if !ev.checks.iter().all(|c| c.pass) && mode == Mode::Search {
        return Ok(ev);
    }

    // 2. Margins over all crossings.
    let peaks = mode == Mode::Full || req.max_ms.is_some();
    let m = margins::margins_given(&l, cl_stability, &cl_poles, peaks)?;
    ev.gain_margin_db = m.gain_margin_db;
    ev.gain_margin_freq_rad_s = m.gain_margin_freq_rad_s;
    ev.phase_margin_deg = m.phase_margin_deg;
    ev.phase_margin_freq_rad_s = m.phase_margin_freq_rad_s;
    ev.delay_margin_s = m.delay_margin_s;
    ev.ms = m.ms;
    ev.disk_alpha = m.disk_margin.map(|d| d.alpha);

    // GM: every phase crossover at least g dB from 0 dB; a band fails outright.
    let gm_worst = if m.real_negative_bands.is_empty() {
        m.phase_crossovers
            .iter()
            .map(|p| p.gain_margin_db.abs())
            .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.min(v))))
    } else {
        Some(0.0)
    };
    let g_req = req.gain_margin_db;
    let mut gm = check(
        "gain_margin_db",
        format!("≥ {g_req} dB from 0 dB at every phase crossover"),
        gm_worst,
        gm_worst.map_or(0.0, |v| (g_req - v) / g_req.max(1.0)),
    );
    if gm_worst.is_none() {
        gm.note = Some("no phase crossover (infinite gain margin)".into());
    } else if !m.real_negative_bands.is_empty() {
        gm.note = Some("L(jω) is real and negative over a band".into());
    }
    ev.checks.push(gm);

    let pm_worst = m
        .gain_crossovers
        .iter()
        .map(|g| g.phase_margin_deg.abs())
        .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.min(v))));
    let p_req = req.phase_margin_deg;
    let mut pm = check(
        "phase_margin_deg",
        format!("≥ {p_req}° at every gain crossover"),
        pm_worst,
        pm_worst.map_or(0.0, |v| (p_req - v) / p_req.max(1.0)),
    );
    if pm_worst.is_none() {
        pm.note = Some("no gain crossover (infinite phase margin)".into());
    }
    ev.checks.push(pm);

    if let Some(ms_max) = req.max_ms {
        let v = ev.ms;
        ev.checks.push(check("max_ms", format!("≤ {ms_max}"), v, v.map_or(1.0, |v| (v - ms_max) / ms_max)));
    }
    if let Some(wmin) = req.min_crossover_rad_s {
        let v = m.gain_crossovers.first().map(|g| g.freq_rad_s);
        ev.checks.push(check(
            "min_crossover_rad_s",
            format!("≥ {wmin} rad/s"),
            v,
            v.map_or(1.0, |v| (wmin - v) / wmin),
        ));
    }
    if let Some(dmin) = req.min_delay_margin_s {
        let v = m.delay_margin_s;
        ev.checks.push(check(
            "min_delay_margin_s",
            format!("≥ {dmin} s"),
            v,
            v.map_or(1.0, |v| (dmin - v) / dmin),
        ));
    }
    if req.zero_steady_state_error {
        let t0 = {
            let n0 = l.num().constant_term();
            let d0 = l.den().constant_term();
            n0 / (d0 + n0)
        };
        let err = (1.0 - t0).abs();
        let mut c0 = check(
            "zero_steady_state_error",
            "closed-loop DC gain = 1".into(),
            Some(err),
            if err <= 1e-9 { 0.0 } else { 1.0 },
        );
        c0.note = Some("achieved: |1 − T(0)|".into());
        ev.checks.push(c0);
    }
    if let (Some(nmax), Some(wn)) = (req.max_noise_gain, req.noise_band_from_rad_s) {
        let v = high_frequency_gain(c, wn);
        ev.checks.push(check(
            "max_noise_gain",
            format!("≤ {nmax} for ω ≥ {wn} rad/s"),
            Some(v),
            (v - nmax) / nmax,
        ));
    }
    ev.margins = Some(m);
    let freq_ok = ev.checks.iter().all(|c| c.pass);
    if !freq_ok && mode == Mode::Search {
        return Ok(ev);
    }

    // 3. Time response of T = L/(1+L).
    let t = l.unity_feedback()?;
    let search = mode == Mode::Search;
    let opts = timeresp::StepInfoOptions {
        max_horizon_s: if search { horizon_cap_s } else { None },
        // The search needs the exact peak only to check an overshoot bound.
        exact_peak: !search || req.max_overshoot_pct.is_some(),
        ..Default::default()
    };
    // T's poles are the roots of D + N, found above.
    let info = timeresp::step_info_with_poles(&t, &opts, &cl_poles)?;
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
            format!("≤ {tmax} s"),
            v,
            v.map_or(1.0, |v| (v - tmax) / tmax),
        ));
    }
    if let Some(omax) = req.max_overshoot_pct {
        let v = info.overshoot_pct;
        ev.checks.push(check(
            "max_overshoot_pct",
            format!("≤ {omax} %"),
            v,
            v.map_or(1.0, |v| (v - omax) / omax.max(1.0)),
        ));
    }
    if objective == Objective::Iae {
        ev.iae = Some(iae(&t)?);
    }
    if let Some(umax) = req.max_torque_nm {
        // u = C·S·r: numerator Nc·Dg, denominator Dc·Dg + Nc·Ng.
        let u = TransferFunction::from_polys(c.num().mul(g.den()), l.den().add(l.num()))?;
        let ui = timeresp::step_info(&u)?;
        let v = ui.peak.map(|p| p * req.torque_step_rad);
        ev.peak_torque_nm = v;
        ev.checks.push(check(
            "max_torque_nm",
            format!("≤ {umax} N·m for a {} rad step", req.torque_step_rad),
            v,
            v.map_or(1.0, |v| (v - umax) / umax),
        ));
    }
    ev.pass = ev.checks.iter().all(|c| c.pass);
    Ok(ev)
}

/// Integrated absolute error ∫|1 − y(t)| dt of the unit step of T (trapezoid
/// rule on the exact samples of the continuous response over the automatic horizon).
fn iae(t: &TransferFunction) -> Result<f64, PlantError> {
    let r = timeresp::step_response(t, None, Some(4000))?;
    let mut s = 0.0;
    for i in 1..r.time_s.len() {
        let dt = r.time_s[i] - r.time_s[i - 1];
        s += 0.5 * dt * ((1.0 - r.output[i]).abs() + (1.0 - r.output[i - 1]).abs());
    }
    Ok(s)
}

/// max |C(jω)| over ω ≥ `from_rad_s`: the limit at ∞ and a log grid over six
/// decades refined by golden-section search around the largest sample.
pub fn high_frequency_gain(c: &TransferFunction, from_rad_s: f64) -> f64 {
    let at_inf =
        if c.num().degree() == c.den().degree() { (c.num().lead() / c.den().lead()).abs() } else { 0.0 };
    let n = 600;
    let f = |lw: f64| c.freq_response(10f64.powf(lw)).norm();
    let l0 = from_rad_s.log10();
    let mut best = (l0, f(l0));
    for i in 1..=n {
        let lw = l0 + 6.0 * i as f64 / n as f64;
        let v = f(lw);
        if v > best.1 {
            best = (lw, v);
        }
    }
    // Golden-section refinement on the bracket around the best sample.
    let h = 6.0 / n as f64;
    let (mut a, mut b) = ((best.0 - h).max(l0), best.0 + h);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let x1 = b - gr * (b - a);
        let x2 = a + gr * (b - a);
        if f(x1) > f(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    best.1.max(f(0.5 * (a + b))).max(at_inf)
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

/// Evaluate `c` on every plant with every metric and decide certification.
pub fn certify(
    c: &TransferFunction,
    plants: &[TransferFunction],
    req: &Requirements,
    objective: Objective,
) -> Result<Certification, PlantError> {
    let models =
        plants.iter().map(|g| evaluate(c, g, req, objective, Mode::Full)).collect::<Result<Vec<_>, _>>()?;
    let certified = models.iter().all(|m| m.pass);
    let binding = models
        .iter()
        .flat_map(|m| m.checks.iter())
        .filter(|c| !c.pass)
        .max_by(|a, b| a.violation.total_cmp(&b.violation))
        .map(|c| format!("{} ({})", c.requirement, c.required));
    Ok(Certification { certified, models, binding_requirement: binding })
}
