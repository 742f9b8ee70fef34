//! Stability margins of the sampled loop `Ld(z) = Cd(z)·Gd(z)` (controller
//! discretized by the chosen method, plant by ZOH, which already contains the
//! hold's half-sample delay), and the sample-time limit.
//!
//! The margins reuse the continuous kernel [`crate::margins`] on the
//! loop in the scaled w-plane `z = (1 + wT/2)/(1 − wT/2)` ([`wplane`]):
//! the unit circle `e^{jωT}` is exactly the imaginary axis
//! `w = j·(2/T)·tan(ωT/2)` and the inside of the circle the left half-plane,
//! so `Lw(w) = Ld(z(w))` takes on the axis exactly the values Ld takes on the
//! circle: every gain and phase crossover, gain and phase margin, Ms, Mt,
//! disk margin and the closed-loop stability (roots of `Dw + Nw` in the LHP ⇔
//! roots of `Dd + Nd` inside the circle) are the discrete ones. Lw is built
//! from the continuous data (ZOH in double-double via `x = z − 1`, Tustin as
//! `C(KT/2·w)`), never from polynomials in z, so it keeps the loop's poles
//! and zeros near the continuous ones at any sample time (at `Ts = 1e-8` s
//! the z-domain route was 6° off and below 1e-9 s called the stable loop
//! unstable; tests/reference/sampled_fixtures.json). Frequencies map back by
//! `ω = (2/T)·atan(ω_w·T/2)`; delay margins are recomputed from the physical
//! crossover frequency (seconds, = MATLAB's value in samples × T). The point
//! z = −1 (ω = π/T) is w = ∞, where the continuous kernel looks for no phase
//! crossover, so a real negative `Lw(∞)` is added as one by hand.
//!
//! What limits the sample time from below is not these margins but the
//! coefficients an export prints (an export checks that separately).

pub mod wplane;

use crate::analysis::margins::{
    margins_opts, DiskMargin, MarginOptions, MarginPeaks, Margins, PhaseCrossover,
};
use crate::{PlantError, TransferFunction};
use num_complex::Complex64;
use serde::Serialize;
use wplane::WTf;

/// Physical frequency (rad/s) of a scaled w-plane frequency: `(2/T)·atan(ω_w·T/2)`.
pub fn freq_from_w(w_w: f64, ts_s: f64) -> f64 {
    2.0 / ts_s * (0.5 * w_w * ts_s).atan()
}

/// Margins of the sampled loop, frequencies in rad/s of the physical signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledMargins {
    /// Sample time, s.
    pub ts_s: f64,
    /// All margins of `Ld(e^{jωT})`, ω ∈ [0, π/T] (module docs).
    pub margins: Margins,
}

/// Margins of the sampled loop given in the w-plane (module docs): every
/// crossover, Ms, Mt, the disk margin and the closed-loop stability:
/// [`sampled_margins_opts`] with the default options.
pub fn sampled_margins(lw: &WTf) -> Result<SampledMargins, PlantError> {
    sampled_margins_opts(lw, &MarginOptions::default())
}

/// Margins of the sampled loop given in the w-plane, with the peaks and
/// closed-loop facts `opts` selects (closed-loop poles, if given, are those
/// of the w-plane loop). With every peak ([`MarginPeaks::All`]) the peaks are
/// also checked against a scan of the loop on the unit circle; with fewer
/// ([`MarginPeaks::Ms`]: the crossovers and the kernel's Ms, unchecked) it
/// costs a fraction of that, enough for a GM/PM requirement.
pub fn sampled_margins_opts(lw: &WTf, opts: &MarginOptions) -> Result<SampledMargins, PlantError> {
    let l = sampled_loop_tf(lw)?;
    let t = lw.ts_s;
    let mut m = margins_opts(&l, opts)?;
    map_to_physical(&mut m, t);
    if opts.peaks == MarginPeaks::All {
        verify_peaks(&mut m, &l, t)?;
    }
    add_nyquist_crossover(&mut m, &l, t);
    Ok(SampledMargins { ts_s: t, margins: m })
}

/// The computation delay `z⁻ᵈ` in the w-plane: `((1 − wT/2)/(1 + wT/2))ᵈ`, exact.
pub fn delay_w(samples: u32, ts_s: f64) -> WTf {
    let one = wplane::z_polys_w(&[1.0], &[1.0], ts_s);
    let z_inv = wplane::z_polys_w(&[1.0], &[1.0, 0.0], ts_s);
    (0..samples).fold(one, |acc, _| acc.series(&z_inv))
}

/// The sampled loop of a continuous controller and plant: controller by
/// Tustin (no prewarping), plant by ZOH, `delay_samples` samples of
/// computation delay, in the w-plane.
pub fn sampled_loop_w(
    c: &TransferFunction,
    g: &TransferFunction,
    ts_s: f64,
    delay_samples: u32,
) -> Result<WTf, PlantError> {
    let cw = wplane::tustin_w(c, ts_s, 2.0 / ts_s);
    let gw = wplane::zoh_w(g, ts_s)?;
    Ok(cw.series(&gw).series(&delay_w(delay_samples, ts_s)))
}

/// The sampled loop broken at the plant input of a controller with one
/// channel per measured signal, `Lw = Σᵢ Cwᵢ·Gwᵢ`: `controllers[i]` the
/// i-th channel's discrete controller and `plants[i]` the discrete path
/// from the plant input to signal i (the ZOH of the i-th output with the
/// computation delay), every `plants[i]` over the one denominator that the
/// ZOH of the common plant denominator gives (checked). Formed over that
/// denominator once and the controllers' common denominator `Cd`,
/// `(Σᵢ Cnᵢ·Gnᵢ·(Cd/Cdᵢ))/(Gd·Cd)`, so the plant's poles are not repeated;
/// `Cd` is the product of the channels' denominators, one that several
/// channels share up to a power of w entering once; one channel is `Cw·Gw`
/// exactly.
pub fn loop_at_input_w(controllers: &[WTf], plants: &[WTf]) -> Result<WTf, PlantError> {
    let invalid = |message: String| PlantError::Invalid { field: "sampled loop".into(), message };
    if controllers.is_empty() || controllers.len() != plants.len() {
        return Err(invalid(format!(
            "{} controller channel(s) for {} plant path(s): one of each per measured signal",
            controllers.len(),
            plants.len()
        )));
    }
    if controllers.len() == 1 {
        return Ok(controllers[0].series(&plants[0]));
    }
    let (den_g, ts_s) = (&plants[0].den, plants[0].ts_s);
    if plants.iter().any(|p| p.den != *den_g || p.ts_s != ts_s) || controllers.iter().any(|c| c.ts_s != ts_s)
    {
        return Err(invalid(
            "the paths to the measured signals are not over one denominator and sample time".into(),
        ));
    }
    // Channels whose denominators are one polynomial up to a power of w
    // (a PID and a PD behind one filter: Tustin at K = 2/T keeps the
    // coefficients, so s·F_d and F_d stay so) share it, as the continuous
    // loop does (design's `Controller`): it enters once, with the highest
    // power of w.
    let split = |d: &wplane::TPoly| -> (wplane::TPoly, usize) {
        let q = d.0.iter().rev().take_while(|v| v.is_zero()).count().min(d.0.len() - 1);
        (wplane::TPoly(d.0[..d.0.len() - q].to_vec()), q)
    };
    let mut cores: Vec<(wplane::TPoly, usize)> = Vec::new();
    let mut of_channel = Vec::with_capacity(controllers.len());
    for c in controllers {
        let (core, q) = split(&c.den);
        let g = match cores.iter().position(|(k, _)| *k == core) {
            Some(g) => g,
            None => {
                cores.push((core, 0));
                cores.len() - 1
            }
        };
        cores[g].1 = cores[g].1.max(q);
        of_channel.push((g, q));
    }
    let w_power = |q: usize| {
        let mut v = vec![crate::numerics::dd::Tv::exact(1.0)];
        v.extend(std::iter::repeat_n(crate::numerics::dd::Tv::ZERO, q));
        wplane::TPoly(v)
    };
    let product = |skip: Option<usize>| {
        cores
            .iter()
            .enumerate()
            .filter(|&(g, _)| Some(g) != skip)
            .fold(wplane::TPoly::exact(&[1.0]), |acc, (_, (k, q))| acc.mul(k).mul(&w_power(*q)))
    };
    let mut num: Option<wplane::TPoly> = None;
    for ((c, g), &(grp, q)) in controllers.iter().zip(plants).zip(&of_channel) {
        let term = c.num.mul(&g.num).mul(&product(Some(grp))).mul(&w_power(cores[grp].1 - q));
        num = Some(match num {
            None => term,
            Some(n) => n.add(&term),
        });
    }
    let den = den_g.mul(&product(None));
    Ok(WTf { num: num.expect("at least one channel"), den, ts_s })
}

fn sampled_loop_tf(lw: &WTf) -> Result<TransferFunction, PlantError> {
    let l = lw.to_tf()?;
    if !l.is_proper() {
        return Err(PlantError::Invalid {
            field: "sampled loop".into(),
            message: "has a pole at z = −1 (a mode exactly at the Nyquist frequency π/Ts)".into(),
        });
    }
    Ok(l)
}

/// Map every frequency of margins computed in the w-plane to the physical
/// frequency, and recompute the delay margins from it.
fn map_to_physical(m: &mut Margins, t: f64) {
    m.map_frequencies(|w| freq_from_w(w, t));
}

/// z = −1 (Nyquist) is w = ∞: a phase crossover when Lw(∞) is finite and negative.
fn add_nyquist_crossover(m: &mut Margins, l: &TransferFunction, t: f64) {
    if l.num().degree() == l.den().degree() {
        let linf = l.num().lead() / l.den().lead();
        if linf < 0.0 {
            let pc = PhaseCrossover {
                freq_rad_s: std::f64::consts::PI / t,
                gain_margin_db: -20.0 * linf.abs().log10(),
                gain_margin: 1.0 / linf.abs(),
            };
            m.phase_crossovers.push(pc);
            if m.gain_margin_db.is_none_or(|g| pc.gain_margin_db.abs() < g.abs()) {
                m.gain_margin_db = Some(pc.gain_margin_db);
                m.gain_margin_freq_rad_s = Some(pc.freq_rad_s);
            }
        }
    }
}

/// Peaks of |S|, |T| and |S − 1/2| checked against a scan of the loop itself.
///
/// The kernel takes them from the stationary-point polynomial of |F(jω)|²,
/// whose roots span the loop's dynamics and 2/Ts; at `|s|·Ts` ≲ 1e-9 that
/// polynomial can lose a narrow peak near a lightly damped closed-loop pole
/// (seen: Mt 1.547 instead of 1.607 at Ts = 1e-10 s for the pid2z design). So
/// the peaks are also sought on 3000 log-spaced frequencies in (0, π/Ts) plus
/// 200 around every closed-loop pole, the five largest local maxima refined by
/// golden-section search on `Lw(j·(2/T)·tan(ωT/2))`; a larger value than the
/// kernel's replaces it (the kernel's value is |F| at a frequency, so it never
/// exceeds the true peak).
fn verify_peaks(m: &mut Margins, l: &TransferFunction, t: f64) -> Result<(), PlantError> {
    if !m.ms.is_some_and(f64::is_finite) {
        return Ok(());
    }
    let wn = std::f64::consts::PI / t;
    let to_w = |om: f64| 2.0 / t * (0.5 * om * t).tan();
    let lw = |om: f64| l.eval(Complex64::new(0.0, to_w(om)));
    let cl = crate::analysis::stability::closed_loop(l)?;
    let mut mags: Vec<f64> = l
        .poles()?
        .into_iter()
        .chain(l.zeros()?)
        .chain(cl.poles.iter().copied())
        .map(|r| r.norm())
        .filter(|&r| r > 0.0)
        .collect();
    mags.retain(|r| r.is_finite());
    let lo = 1e-3 * mags.iter().copied().fold(f64::INFINITY, f64::min).min(1e-3 * wn);
    let hi = wn * (1.0 - 1e-12);
    let n = 3000;
    let mut grid: Vec<f64> = (0..n).map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64)).collect();
    for p in &cl.poles {
        let hw = (50.0 * p.re.abs()).max(1e-3 * p.norm());
        let (a, b) = (freq_from_w((p.norm() - hw).max(0.0), t), freq_from_w(p.norm() + hw, t));
        grid.extend((0..=200).map(|k| a + (b - a) * k as f64 / 200.0).filter(|&w| w > 0.0 && w < hi));
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let vals: Vec<Complex64> = grid.iter().map(|&w| lw(w)).collect();
    let peak = |f: &dyn Fn(Complex64) -> f64| -> (f64, f64) {
        let fv: Vec<f64> = vals.iter().map(|&v| f(v)).collect();
        let mut local: Vec<usize> =
            (1..fv.len() - 1).filter(|&i| fv[i] >= fv[i - 1] && fv[i] >= fv[i + 1]).collect();
        local.extend([0, fv.len() - 1]);
        local.sort_by(|&i, &j| fv[j].total_cmp(&fv[i]));
        let mut best = (f64::NEG_INFINITY, f64::NAN);
        for &k in local.iter().take(5) {
            let (mut a, mut b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(grid.len() - 1)]);
            let g = 0.5 * (5f64.sqrt() - 1.0);
            let h = |w: f64| f(lw(w));
            let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
            let (mut fc, mut fd) = (h(c), h(d));
            for _ in 0..80 {
                if fc > fd {
                    b = d;
                    d = c;
                    fd = fc;
                    c = b - g * (b - a);
                    fc = h(c);
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    d = a + g * (b - a);
                    fd = h(d);
                }
            }
            let w = 0.5 * (a + b);
            for (v, w) in [(h(w), w), (fv[k], grid[k])] {
                if v > best.0 {
                    best = (v, w);
                }
            }
        }
        best
    };
    let better = |kernel: Option<f64>, scan: (f64, f64)| kernel.is_none_or(|k| scan.0 > k * (1.0 + 1e-9));
    let ms = peak(&|v| (1.0 / (1.0 + v)).norm());
    if better(m.ms, ms) {
        (m.ms, m.ms_freq_rad_s) = (Some(ms.0), Some(ms.1));
    }
    let mt = peak(&|v| (v / (1.0 + v)).norm());
    if better(m.mt, mt) {
        (m.mt, m.mt_freq_rad_s) = (Some(mt.0), Some(mt.1));
    }
    if let Some(d) = m.disk_margin.as_mut() {
        let half = peak(&|v| (1.0 / (1.0 + v) - 0.5).norm());
        if half.0 > 0.0 && half.0.is_finite() && 1.0 / half.0 < d.alpha * (1.0 - 1e-9) {
            *d = DiskMargin::from_alpha(1.0 / half.0, half.1);
        }
    }
    Ok(())
}

/// The largest admissible sample time: `π / ω_max`, ω_max the largest
/// magnitude of any finite pole or zero of the controller and the plants
/// (sampling slower aliases that dynamics). Returns `(ts_max_s, ω_max_rad_s,
/// which system)`; `ts_max_s` is infinite when every pole and zero is at the origin.
pub fn max_sample_time(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
) -> Result<(f64, f64, String), PlantError> {
    let mut best = (0.0, "controller".to_string());
    let mut consider = |g: &TransferFunction, what: &str| -> Result<(), PlantError> {
        for r in g.poles()?.into_iter().chain(g.zeros()?) {
            if r.norm() > best.0 {
                best = (r.norm(), what.to_string());
            }
        }
        Ok(())
    };
    consider(controller, "controller")?;
    for (label, g) in plants {
        consider(g, &format!("plant {label}"))?;
    }
    let ts = if best.0 > 0.0 { std::f64::consts::PI / best.0 } else { f64::INFINITY };
    Ok((ts, best.0, best.1))
}
