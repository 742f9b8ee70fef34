//! Reproduction of the reference paper's Table 2: each printed number beside
//! what flexloop computes, with what the number really is. The open-loop arm
//! is undamped, so its step response never settles and G(jω) is real at every
//! frequency: the printed gain margins are −20·log10|G(j√(ω1ω2))| (the limit
//! for equal vanishing modal damping), and the printed phase margins of about
//! 1e-12° are rounding residue of an exact 0°.

use crate::analysis::loop_analysis;
use crate::analysis::stability::Stability;
use crate::arm::flexible_joint::FlexibleJoint;
use crate::model::error::PlantError;
use serde::Serialize;

/// What the paper printed for one stiffness (None where it printed nothing).
#[derive(Debug, Clone, Serialize)]
pub struct PaperValues {
    /// Where the row comes from in the paper.
    pub source: &'static str,
    /// Printed settling time.
    pub settling_time: Option<&'static str>,
    /// Printed overshoot.
    pub overshoot: Option<&'static str>,
    /// Printed gain margin, dB.
    pub gain_margin_db: Option<f64>,
    /// Printed phase margin, degrees.
    pub phase_margin_deg: Option<f64>,
}

/// One row of the reproduced table.
#[derive(Debug, Clone, Serialize)]
pub struct Table2Row {
    /// Joint stiffness, N·m/rad.
    pub k_nm_per_rad: f64,
    /// The paper's numbers.
    pub paper: PaperValues,
    /// Undamped mode frequencies ω1, ω2, rad/s.
    pub mode_frequencies_rad_s: [f64; 2],
    /// 2 % settling time of the open-loop step, seconds (None: never settles).
    pub settling_time_s: Option<f64>,
    /// Why it never settles.
    pub settling_reason: Option<String>,
    /// Overshoot of the open-loop step relative to the DC gain, percent (over the examined horizon).
    pub overshoot_pct: Option<f64>,
    /// DC gain 1/(M g l), rad/(N·m).
    pub dc_gain_rad_per_nm: f64,
    /// −20·log10|G(j√(ω1ω2))|: the gain-margin limit for equal vanishing modal damping, dB (what the paper printed).
    pub gm_equal_damping_limit_db: f64,
    /// The band [ω1, ω2] where G(jω) is real and negative, rad/s.
    pub real_negative_band_rad_s: [f64; 2],
    /// Largest gain margin inside the band, dB (margins range from −∞ up to this).
    pub band_max_gain_margin_db: f64,
    /// Headline gain margin (closest to 0 dB), dB: 0 because |G| = 1 inside the band.
    pub headline_gain_margin_db: Option<f64>,
    /// Headline phase margin, degrees (exactly 0).
    pub phase_margin_deg: Option<f64>,
    /// Lowest gain-crossover frequency, rad/s (where G(jω) = −1).
    pub gain_crossover_rad_s: Option<f64>,
    /// Unity-feedback closed-loop stability.
    pub closed_loop_stability: Stability,
    /// One line per printed quantity saying what it is.
    pub explanation: Vec<String>,
}

const ROWS: [(f64, PaperValues); 6] = [
    (
        33.0,
        PaperValues {
            source: "Table 2",
            settling_time: Some("Infinity"),
            overshoot: Some("Infinity"),
            gain_margin_db: Some(22.8),
            phase_margin_deg: Some(3.21e-12),
        },
    ),
    (
        25.0,
        PaperValues {
            source: "Table 2",
            settling_time: Some("Infinity"),
            overshoot: Some("Infinity"),
            gain_margin_db: Some(21.8),
            phase_margin_deg: Some(-7.51e-12),
        },
    ),
    (
        20.0,
        PaperValues {
            source: "Table 2",
            settling_time: Some("Infinity"),
            overshoot: Some("Infinity"),
            gain_margin_db: Some(20.7),
            phase_margin_deg: Some(2.06e-12),
        },
    ),
    (
        10.0,
        PaperValues {
            source: "Table 2",
            settling_time: Some("Infinity"),
            overshoot: Some("Infinity"),
            gain_margin_db: Some(17.2),
            phase_margin_deg: Some(-7.12e-13),
        },
    ),
    (
        31.0,
        PaperValues {
            source: "Table 1 plant, text and abstract",
            settling_time: Some("infinity"),
            overshoot: None,
            gain_margin_db: Some(22.8),
            phase_margin_deg: Some(3.21e-12),
        },
    ),
    (
        55.0,
        PaperValues {
            source: "MATLAB listing (no result printed)",
            settling_time: None,
            overshoot: None,
            gain_margin_db: None,
            phase_margin_deg: None,
        },
    ),
];

/// The reproduced Table 2 (k = 33, 25, 20, 10 as printed, then 31 and 55).
pub fn table2() -> Result<Vec<Table2Row>, PlantError> {
    ROWS.iter().map(|(k, paper)| row(*k, paper.clone())).collect()
}

fn row(k: f64, paper: PaperValues) -> Result<Table2Row, PlantError> {
    let fj = FlexibleJoint { k_nm_per_rad: k, ..FlexibleJoint::default() };
    let g = fj.transfer_function()?;
    let (w1, w2) = fj.mode_frequencies_rad_s();
    let an = loop_analysis::analyze_loop(&g)?;
    let wstar = (w1 * w2).sqrt();
    let limit = -20.0 * g.freq_response(wstar).norm().log10();
    let band = an.margins.band_gain_margins.first().copied();
    let band_max = band.map(|b| b.max_gain_margin_db).unwrap_or(f64::NAN);
    let step = &an.open_loop.step;
    let wc = an.margins.gain_crossovers.first().map(|g| g.freq_rad_s);
    let mut ex = Vec::new();
    ex.push(format!(
        "settling \"Infinity\": true — the step response is a sum of undamped cosines at {:.4} and {:.4} rad/s around the DC gain {:.4} rad/(N·m) and never stays in a 2 % band",
        w1, w2, fj.dc_gain_rad_per_nm()
    ));
    if paper.overshoot.is_some() {
        ex.push(format!(
            "overshoot \"Infinity\": wrong — the response is bounded; its peak approaches twice the DC gain (overshoot {} % over the first {:.0} s)",
            step.overshoot_pct.map(|v| format!("{v:.1}")).unwrap_or("—".into()),
            step.horizon_s
        ));
    }
    if let Some(gm) = paper.gain_margin_db {
        let own = if (gm - limit).abs() < 0.06 {
            format!("matches −20·log10|G(j√(ω1ω2))| = {limit:.2} dB")
        } else {
            format!("does not match this k ({limit:.2} dB here); it is the k = 31 value")
        };
        ex.push(format!(
            "GM {gm} dB: {own}, the limit for equal vanishing damping of both modes; for the undamped model every ω in ({w1:.3}, {w2:.3}) rad/s is a phase crossover, with gain margins from −∞ up to {band_max:.2} dB"
        ));
    }
    if let Some(pm) = paper.phase_margin_deg {
        ex.push(format!(
            "PM {pm:e}°: a rounding residue of exactly 0° — G(jω) = −1 at {} rad/s, and the unity-feedback loop is {} (poles on the jω axis)",
            wc.map(|w| format!("{w:.4}")).unwrap_or("—".into()),
            an.closed_loop.stability
        ));
    }
    Ok(Table2Row {
        k_nm_per_rad: k,
        paper,
        mode_frequencies_rad_s: [w1, w2],
        settling_time_s: step.settling_time_s,
        settling_reason: step.not_settling_reason.clone(),
        overshoot_pct: step.overshoot_pct,
        dc_gain_rad_per_nm: fj.dc_gain_rad_per_nm(),
        gm_equal_damping_limit_db: limit,
        real_negative_band_rad_s: band.map(|b| [b.from_rad_s, b.to_rad_s]).unwrap_or([w1, w2]),
        band_max_gain_margin_db: band_max,
        headline_gain_margin_db: an.margins.gain_margin_db,
        phase_margin_deg: an.margins.phase_margin_deg,
        gain_crossover_rad_s: wc,
        closed_loop_stability: an.closed_loop.stability,
        explanation: ex,
    })
}
