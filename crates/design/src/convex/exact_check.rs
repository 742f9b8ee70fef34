//! The exact check of an iterate: the closed loop of every model, its
//! stability, margins and peaks against the settings, to the search tolerance.

use super::affine_loop::pid_filter_tf;
use super::error::ConvexError;
use super::result::ModelCheck;
use super::specification::ConvexPidSettings;
use plant::Margins;
use plant::Stability;
use plant::TransferFunction;

/// Relative tolerance of the search (numerical noise of the solver only) when
/// the exact loop is compared with the solver's constraints: e.g. the Ms
/// constraint counts as met when the exact peak is ≤ `ms_max·(1 +
/// SEARCH_REL_TOL)`. It decides where the grid is refined and which designs
/// the outer filter search keeps; acceptance is exact
/// ([`crate::evaluate::acceptance`]).
pub const SEARCH_REL_TOL: f64 = 1e-6;

/// Frequencies |Im p| (rad/s) of the closed-loop poles that are not strictly
/// stable, over all models (empty when every closed loop is stable).
pub(super) fn unstable_pole_freqs(
    plants: &[TransferFunction],
    x: [f64; 3],
    wf: f64,
    zf: f64,
) -> Result<Vec<f64>, ConvexError> {
    let c = pid_filter_tf(x, wf, zf)?;
    let mut out = Vec::new();
    for g in plants {
        let l = c.series(g);
        if !plant::closed_loop_clearly_stable(&l)? {
            let poles = plant::closed_loop_poles(&l)?;
            let floor = 1e-6 * plant::characteristic_frequency(&poles);
            for p in &poles {
                if (p.re >= 0.0 || plant::is_on_axis(*p, floor)) && p.im >= 0.0 {
                    out.push(p.im.max(1e-12));
                }
            }
            if out.is_empty() {
                out.push(f64::NAN);
            }
        }
    }
    Ok(out)
}

/// The exact loop of x on every model against the settings' constraints, to
/// [`SEARCH_REL_TOL`]: each model's check, and the frequencies of the peaks
/// and crossings outside the constraints (where the grid is refined).
pub(super) fn exact_check(
    plants: &[TransferFunction],
    x: [f64; 3],
    wf: f64,
    zf: f64,
    s: &ConvexPidSettings,
) -> Result<(Vec<ModelCheck>, Vec<f64>), ConvexError> {
    let c = pid_filter_tf(x, wf, zf)?;
    let mut checks = Vec::new();
    let mut bad_freqs = Vec::new();
    for g in plants {
        let l = c.series(g);
        let m: Margins = plant::margins(&l)?;
        let stable = m.closed_loop_stability == Stability::Stable;
        let ms = m.ms;
        let mt = m.mt;
        let mut ok = stable;
        if let (Some(v), Some(w)) = (m.ms, m.ms_freq_rad_s) {
            if v > s.ms_max * (1.0 + SEARCH_REL_TOL) {
                ok = false;
                bad_freqs.push(w);
            }
        } else {
            ok = false;
        }
        if s.mt_max.is_finite() {
            match (m.mt, m.mt_freq_rad_s) {
                (Some(v), _) if v <= s.mt_max * (1.0 + SEARCH_REL_TOL) => {}
                (Some(_), Some(w)) => {
                    ok = false;
                    bad_freqs.push(w);
                }
                _ => ok = false,
            }
        }
        let worst_gm =
            m.phase_crossovers.iter().map(|p| p.gain_margin_db.abs()).min_by(|a, b| a.total_cmp(b));
        if let Some(gdb) = s.gm_db {
            if !m.band_gain_margins.is_empty() {
                ok = false;
            }
            for pc in &m.phase_crossovers {
                if pc.gain_margin_db.abs() < gdb * (1.0 - SEARCH_REL_TOL) {
                    ok = false;
                    bad_freqs.push(pc.freq_rad_s);
                }
            }
        }
        if let Some(pdeg) = s.pm_deg {
            for gc in &m.gain_crossovers {
                if gc.phase_margin_deg.abs() < pdeg * (1.0 - SEARCH_REL_TOL) {
                    ok = false;
                    bad_freqs.push(gc.freq_rad_s);
                }
            }
        }
        checks.push(ModelCheck {
            stability: m.closed_loop_stability,
            gm_db: m.gain_margin_db,
            worst_abs_gm_db: worst_gm,
            pm_deg: m.phase_margin_deg,
            ms,
            mt,
            within_constraints: ok,
        });
    }
    Ok((checks, bad_freqs))
}
