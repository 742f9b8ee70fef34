//! The outer search over the filter (ωf, ζf): a stabilizing initial point for
//! each filter, the convex-concave design from it, the best design kept.

use super::affine_loop::{eval_l, loop_coeffs, pid_filter_tf};
use super::convex_concave::design_pid_fixed_filter;
use super::error::ConvexError;
use super::grid::design_grid;
use super::result::ConvexPidResult;
use super::specification::ConvexPidSettings;
use plant::TransferFunction;
use rayon::prelude::*;
use std::time::Instant;

/// Search a small grid of gains for an initial point `[Kp, Ki, Kd]` that
/// stabilizes every plant exactly with the filter (ωf, ζf), preferring the
/// one with the smallest gridded sensitivity peak. Gains are scaled by
/// `1/|G(jω_c)|` and ω_c, the geometric mean of the plants' characteristic
/// frequencies. Respects `max_noise_gain` (as `Kd·ωf²`) when given.
pub fn find_stabilizing_initial_point(
    plants: &[TransferFunction],
    wf_rad_s: f64,
    zf: f64,
    max_noise_gain: Option<f64>,
) -> Result<Option<[f64; 3]>, ConvexError> {
    let mut lw = 0.0;
    let mut gs = Vec::new();
    for g in plants {
        let mut r = g.poles()?;
        r.extend(g.zeros()?);
        let w = plant::characteristic_frequency(&r);
        lw += w.ln();
        gs.push(w);
    }
    let wc = (lw / plants.len() as f64).exp();
    let mut mags: Vec<f64> = plants
        .iter()
        .map(|g| g.freq_response(wc * 1.000123).norm())
        .filter(|m| m.is_finite() && *m > 0.0)
        .collect();
    mags.sort_by(|a, b| a.total_cmp(b));
    let ks = if mags.is_empty() { 1.0 } else { 1.0 / mags[mags.len() / 2] };
    let grid = design_grid(plants, wf_rad_s, 120)?;
    let coeffs = loop_coeffs(plants, wf_rad_s, zf, &grid);
    let kd_max = max_noise_gain.map(|n| n / (wf_rad_s * wf_rad_s));
    let mut best: Option<([f64; 3], f64)> = None;
    for ia in 0..=10 {
        let kp = ks * 10f64.powf(-3.0 + 0.4 * ia as f64);
        for ib in 0..=8 {
            let kd = if ib == 0 { 0.0 } else { kp / wc * 10f64.powf(-2.5 + 0.5 * (ib - 1) as f64) };
            if let Some(m) = kd_max {
                if kd > m {
                    continue;
                }
            }
            for ic in 0..3 {
                let ki = kp * wc * 10f64.powf(-3.0 + ic as f64);
                let x = [kp, ki, kd];
                let min_d = coeffs.iter().map(|a| (1.0 + eval_l(a, &x)).norm()).fold(f64::INFINITY, f64::min);
                if let Some((_, b)) = best {
                    if min_d <= b {
                        continue;
                    }
                }
                let c = pid_filter_tf(x, wf_rad_s, zf)?;
                let mut ok = true;
                for g in plants {
                    if !plant::closed_loop_clearly_stable(&c.series(g))? {
                        ok = false;
                        break;
                    }
                }
                if ok {
                    best = Some((x, min_d));
                }
            }
        }
    }
    Ok(best.map(|(x, _)| x))
}

/// Default outer search filters: ωf ∈ ω_c·{0.5, 1, 2, 4, 8, 16} relative to
/// the geometric mean ω_c of the plants' characteristic frequencies, and
/// ζf ∈ {0.3, 0.5, 0.7, 1.0}.
pub fn default_filter_grid(plants: &[TransferFunction]) -> Result<(Vec<f64>, Vec<f64>), ConvexError> {
    let mut lw = 0.0;
    for g in plants {
        let mut r = g.poles()?;
        r.extend(g.zeros()?);
        lw += plant::characteristic_frequency(&r).ln();
    }
    let wc = (lw / plants.len().max(1) as f64).exp();
    let wfs = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0].iter().map(|m| m * wc).collect();
    Ok((wfs, vec![0.3, 0.5, 0.7, 1.0]))
}

/// Convex PID design with an outer search over the given filter values
/// (ωf in rad/s, ζf): for each, find a stabilizing initial point, run
/// [`design_pid_fixed_filter`], and return the design within the constraints
/// with the largest Ki. Err when no filter gives one.
pub fn design_pid_convex_over(
    plants: &[TransferFunction],
    wfs: &[f64],
    zfs: &[f64],
    s: &ConvexPidSettings,
) -> Result<ConvexPidResult, ConvexError> {
    let start = Instant::now();
    // The filters are independent: designed in parallel (rayon; in `design`
    // they share the cores with the global search), then taken in order, so
    // the result is that of the sequential loop.
    let filters: Vec<(f64, f64)> = wfs.iter().flat_map(|&wf| zfs.iter().map(move |&zf| (wf, zf))).collect();
    let outcomes: Vec<Result<Option<Result<ConvexPidResult, ConvexError>>, ConvexError>> = filters
        .par_iter()
        .map(|&(wf, zf)| {
            Ok(find_stabilizing_initial_point(plants, wf, zf, s.max_noise_gain)?
                .map(|x0| design_pid_fixed_filter(plants, wf, zf, x0, s)))
        })
        .collect();
    let mut best: Option<ConvexPidResult> = None;
    let mut last = String::from("nothing tried");
    let mut tried = 0usize;
    let mut total_iter = 0usize;
    let mut total_solver = 0.0;
    for (&(wf, zf), outcome) in filters.iter().zip(outcomes) {
        tried += 1;
        match outcome? {
            None => {
                last = ConvexError::NoStabilizingInitialPoint { wf_rad_s: wf, zf }.to_string();
            }
            Some(Ok(r)) => {
                total_iter += r.iterations;
                total_solver += r.solver_time_s;
                if r.within_constraints {
                    if best.as_ref().is_none_or(|b| r.ki > b.ki) {
                        best = Some(r);
                    }
                } else {
                    last = format!("ωf = {wf}, ζf = {zf}: design not certified by the exact check");
                }
            }
            Some(Err(e @ ConvexError::Invalid { .. })) => return Err(e),
            Some(Err(e)) => last = format!("ωf = {wf}, ζf = {zf}: {e}"),
        }
    }
    match best {
        Some(mut b) => {
            b.iterations = total_iter;
            b.solver_time_s = total_solver;
            b.wall_time_s = start.elapsed().as_secs_f64();
            Ok(b)
        }
        None => Err(ConvexError::NoCertifiedDesign { tried, last }),
    }
}

/// Convex PID design over the default filter grid of [`default_filter_grid`];
/// see [`design_pid_convex_over`]. `iterations` and `solver_time_s` of the
/// result are totals over the whole search.
pub fn design_pid_convex(
    plants: &[TransferFunction],
    s: &ConvexPidSettings,
) -> Result<ConvexPidResult, ConvexError> {
    let (wfs, zfs) = default_filter_grid(plants)?;
    design_pid_convex_over(plants, &wfs, &zfs, s)
}
