//! What each report plot shows, computed from the comparison, the loops and
//! the nonlinear runs: Bode, closed-loop steps (transient and tail), Nyquist
//! with the forbidden regions of the specification, pole-zero map with a zoom
//! on every lightly damped pole, nonlinear arm.
//!
//! A result may hold thousands of models; the plots show at most
//! [`MAX_SHOWN_MODELS`] of them, chosen by [`shown_models`] (the worst on each
//! headline quantity, then evenly spread), so their size stays bounded.

use crate::arm::ArmRun;
use crate::compare::{Comparison, LoopSummary};
use crate::figure::{
    model_color, model_dash, Axis, Dash, Figure, Item, LegendAt, Panel, Rgb, Shape, BLACK, GREY, RED,
};
use plant::auto_grid;
use plant::{Complex64, PlantError, TransferFunction};

/// The transfer functions of one model: plant `G` and loop `L = C·G`.
#[derive(Debug, Clone)]
pub struct ModelLoops {
    /// Model label.
    pub label: String,
    /// Index of the model in the comparison (and the result file).
    pub index: usize,
    /// The plant.
    pub g: TransferFunction,
    /// The compensated loop.
    pub l: TransferFunction,
}

/// What the plant's input and output are, for axis labels and titles.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// Output axis label with unit, e.g. "link angle qa (rad)".
    pub output: String,
    /// Input axis label with unit, e.g. "motor torque τ (N·m)".
    pub input: String,
    /// Unit of the output, e.g. "rad" ("" when the plant has no declared unit).
    pub output_unit: String,
}

impl Signals {
    /// The flexible-joint arm: link angle out, motor torque in.
    pub fn arm() -> Signals {
        Signals {
            output: "link angle qa (rad)".into(),
            input: "motor torque τ (N·m)".into(),
            output_unit: "rad".into(),
        }
    }

    /// A plant given by num/den: no physical meaning or unit is known.
    pub fn generic() -> Signals {
        Signals {
            output: "plant output y (plant units)".into(),
            input: "plant input u (plant units)".into(),
            output_unit: String::new(),
        }
    }
}

/// Largest number of models drawn in one plot.
pub const MAX_SHOWN_MODELS: usize = 8;

const THIN: u32 = 1;
const BOLD: u32 = 2;

fn line(label: Option<String>, points: Vec<(f64, f64)>, color: Rgb, dash: Dash, width: u32) -> Item {
    Item::Line { label, points, color, dash, width }
}

/// Before-curve colour: grey for one model, the model colour otherwise.
fn before_color(i: usize, n: usize) -> Rgb {
    if n == 1 {
        GREY
    } else {
        model_color(i)
    }
}

/// `[lo, hi]` of the finite values, padded by `pad` of the span.
fn finite_range<'a>(vals: impl IntoIterator<Item = &'a f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in vals {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(1e-9 * hi.abs().max(1.0));
    (lo - pad * span, hi + pad * span)
}

/// The `q`-quantile of the finite values (0 ≤ q ≤ 1).
fn quantile(vals: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = vals.iter().cloned().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn fmt(v: f64, digits: usize) -> String {
    crate::table::fmt_sig(v, digits)
}

fn opt_fmt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| fmt(x, digits)).unwrap_or_else(|| "none".into())
}

/// The models drawn in the plots: all when there are at most `max`;
/// otherwise the worst model on each headline quantity (smallest gain
/// margin, smallest |phase margin|, longest settling time, least damped
/// closed-loop pole), then models evenly spread over the rest, in file order.
pub fn shown_models(cmp: &Comparison, max: usize) -> Vec<usize> {
    let n = cmp.models.len();
    if n <= max {
        return (0..n).collect();
    }
    let key = |f: &dyn Fn(&LoopSummary) -> Option<f64>| -> Option<usize> {
        (0..n)
            .filter_map(|i| f(&cmp.models[i].after).filter(|v| v.is_finite()).map(|v| (i, v)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    let mut pick: Vec<usize> = Vec::new();
    let worst = [
        key(&|s| s.gain_margin_db),
        key(&|s| s.phase_margin_deg.map(f64::abs)),
        key(&|s| Some(-s.settling_time_s.unwrap_or(f64::INFINITY).min(1e300))),
        key(&|s| s.mode_damping.iter().map(|m| m.damping_ratio).reduce(f64::min)),
    ];
    for i in worst.into_iter().flatten() {
        if !pick.contains(&i) && pick.len() < max {
            pick.push(i);
        }
    }
    let mut j = 0;
    while pick.len() < max && j < max * 4 {
        let i = (j * (n - 1)) / (max * 4 - 1).max(1);
        if !pick.contains(&i) {
            pick.push(i);
        }
        j += 1;
    }
    pick.sort_unstable();
    pick
}

/// Whether root `r` lies on the imaginary axis (relative tolerance 1e-9).
fn on_axis(r: Complex64) -> bool {
    r.re.abs() <= 1e-9 * r.norm()
}

/// Phase of (jω − r) in degrees, continuous in ω: in (−90°, 90°) for Re r < 0,
/// in (90°, 270°) for Re r > 0; a root on the axis is taken as its
/// left-half-plane limit (−90° below Im r, +90° above).
fn factor_phase_deg(w: f64, r: Complex64) -> f64 {
    if on_axis(r) {
        return if w > r.im {
            90.0
        } else if w < r.im {
            -90.0
        } else {
            0.0
        };
    }
    let a = (w - r.im).atan2(-r.re).to_degrees();
    if r.re > 0.0 && a < 0.0 {
        a + 360.0
    } else {
        a
    }
}

/// Phase of `g(jω)` in degrees on the branch fixed at ω → 0: the gain's sign
/// (0° or −180°) plus the phase of every zero factor minus that of every pole
/// factor, each continuous in ω. Every model of a set therefore starts on the
/// same branch (−90° per integrator, …), and each undamped pole pair of the
/// plant drops the phase by 180° where it is crossed, as the limit of
/// vanishing positive damping does.
pub fn branch_phase_deg(g: &TransferFunction, freq_rad_s: &[f64]) -> Result<Vec<f64>, PlantError> {
    let zeros = g.zeros()?;
    let poles = g.poles()?;
    let base = if g.num().lead() / g.den().lead() < 0.0 { -180.0 } else { 0.0 };
    Ok(freq_rad_s
        .iter()
        .map(|&w| {
            base + zeros.iter().map(|z| factor_phase_deg(w, *z)).sum::<f64>()
                - poles.iter().map(|p| factor_phase_deg(w, *p)).sum::<f64>()
        })
        .collect())
}

/// Phase of the nearest −180° + k·360° line to `phase_deg`.
fn nearest_critical_phase(phase_deg: f64) -> f64 {
    -180.0 + 360.0 * ((phase_deg + 180.0) / 360.0).round()
}

/// The positions in `loops` in drawing order: decreasing balanced disk
/// margin α of the compensated loop (a loop without one last, ties in file
/// order), so that the least robust model is drawn last, on top of the
/// others, and listed last in the legend.
pub fn worst_last(cmp: &Comparison, loops: &[ModelLoops]) -> Vec<usize> {
    let alpha = |i: usize| cmp.models[loops[i].index].after.disk_alpha.filter(|a| a.is_finite());
    let mut order: Vec<usize> = (0..loops.len()).collect();
    order.sort_by(|&a, &b| match (alpha(a), alpha(b)) {
        (Some(x), Some(y)) => y.total_cmp(&x),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    order
}

/// "GM … dB at … rad/s, PM …° at … rad/s" of a compensated loop (headline values,
/// MATLAB `allmargin` convention: PM signed).
fn margin_text(a: &LoopSummary) -> String {
    format!(
        "GM {} dB at {} rad/s, PM {}° at {} rad/s",
        opt_fmt(a.gain_margin_db, 4),
        opt_fmt(a.gain_margin_freq_rad_s, 3),
        opt_fmt(a.phase_margin_deg, 4),
        opt_fmt(a.phase_margin_freq_rad_s, 3)
    )
}

/// Bode magnitude and phase of the plant (before) and of C·G (after), with
/// the headline GM and PM of each compensated loop marked and given in the legend.
pub fn bode(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let mut mag_items = Vec::new();
    let mut ph_items = Vec::new();
    let (mut wlo, mut whi) = (f64::INFINITY, 0.0f64);
    let mut after_mag = Vec::new();
    let mut curves = Vec::new();
    for (i, ml) in loops.iter().enumerate() {
        for (which, tf) in [(0, &ml.g), (1, &ml.l)] {
            let w = auto_grid(tf, 80)?;
            let b = plant::bode(tf, &w)?;
            let ph = branch_phase_deg(tf, &w)?;
            wlo = wlo.min(w[0]);
            whi = whi.max(*w.last().unwrap_or(&1.0));
            if which == 1 {
                after_mag.extend(b.magnitude_db.iter().cloned());
            }
            curves.push((i, which, w, b.magnitude_db, ph));
        }
    }
    // Margin markers of the compensated loops (computed first: they set the ranges).
    let mut gm_pts = Vec::new();
    let mut pm_bars = Vec::new();
    for (i, ml) in loops.iter().enumerate() {
        let a = &cmp.models[ml.index].after;
        if let (Some(gm), Some(w)) = (a.gain_margin_db, a.gain_margin_freq_rad_s) {
            if gm.is_finite() && w > 0.0 {
                gm_pts.push((i, w, 20.0 * ml.l.freq_response(w).norm().log10(), gm));
            }
        }
        if let (Some(pm), Some(w)) = (a.phase_margin_deg, a.phase_margin_freq_rad_s) {
            let ph = branch_phase_deg(&ml.l, &[w])?[0];
            pm_bars.push((i, w, ph, nearest_critical_phase(ph), pm));
        }
    }
    // Magnitude: from 50 dB below the lowest phase-crossover magnitude (at
    // least −70 dB) to the body of the loop's low-frequency gain (at most +80
    // dB); undamped resonance peaks are infinite and cut at the top.
    let low_marker = gm_pts.iter().map(|p| p.2).fold(-20.0f64, f64::min);
    let bottom = ((low_marker - 50.0) / 20.0).floor() * 20.0;
    let top = ((quantile(&after_mag, 0.97) + 10.0).clamp(20.0, 80.0) / 20.0).ceil() * 20.0;
    // Phase: every curve from its common low-frequency branch.
    let all_ph: Vec<f64> = curves.iter().flat_map(|c| c.4.iter().cloned()).collect();
    let (plo, phi) = finite_range(all_ph.iter(), 0.04);
    let (plo, phi) = ((plo / 90.0).floor() * 90.0, (phi / 90.0).ceil() * 90.0);
    // Up to the decade above 3 × the fastest crossover or lightly damped mode.
    let fastest = cmp
        .models
        .iter()
        .flat_map(|m| {
            m.flexible_modes.iter().map(|f| f.freq_rad_s).chain(
                m.after
                    .margins
                    .gain_crossovers
                    .iter()
                    .map(|c| c.freq_rad_s)
                    .chain(m.after.margins.phase_crossovers.iter().map(|c| c.freq_rad_s)),
            )
        })
        .filter(|w| w.is_finite() && *w > 0.0)
        .fold(0.0f64, f64::max);
    let whi = if fastest > 0.0 { whi.min(10f64.powf((3.0 * fastest).log10().ceil())) } else { whi };
    let xa = || Axis::log("frequency ω (rad/s)", wlo, whi);

    mag_items.push(line(None, vec![(wlo, 0.0), (whi, 0.0)], BLACK, Dash::Solid, THIN));
    let mut k = ((plo + 180.0) / 360.0).floor() as i64;
    while -180.0 + 360.0 * k as f64 <= phi {
        let p = -180.0 + 360.0 * k as f64;
        if p >= plo {
            let label = if k == 0 { Some("−180° + k·360° (phase crossover)".to_string()) } else { None };
            ph_items.push(line(label, vec![(wlo, p), (whi, p)], BLACK, Dash::Dotted, THIN));
        }
        k += 1;
    }
    // The plants first, then the compensated loops from the most to the
    // least robust (drawn last, on top), each with its own dash pattern.
    let order = worst_last(cmp, loops);
    let rank = |i: usize| order.iter().position(|&j| j == i).unwrap_or(i);
    let mut drawn: Vec<_> = curves.iter().collect();
    drawn.sort_by_key(|c| (c.1, if c.1 == 0 { c.0 } else { rank(c.0) }));
    for (i, which, w, mag, ph) in drawn {
        let color = if *which == 0 { before_color(*i, n) } else { model_color(*i) };
        let a = &cmp.models[loops[*i].index].after;
        let label = match (n, which) {
            (1, 0) => Some(format!("before: plant G ({})", loops[*i].label)),
            (1, _) => Some(format!("after: loop C·G — {}", margin_text(a))),
            (_, 0) => None,
            (_, _) => Some(format!("{}: {}", loops[*i].label, margin_text(a))),
        };
        let (dash, width) = if *which == 0 { (Dash::Dashed, THIN) } else { (model_dash(rank(*i)), BOLD) };
        let mp: Vec<(f64, f64)> = w.iter().cloned().zip(mag.iter().cloned()).collect();
        let pp: Vec<(f64, f64)> = w.iter().cloned().zip(ph.iter().cloned()).collect();
        mag_items.push(line(label.clone(), mp, color, dash, width));
        ph_items.push(line(None, pp, color, dash, width));
    }
    if n > 1 {
        mag_items.push(line(
            Some("thin dashed, model colour: plant G alone (before)".into()),
            vec![],
            GREY,
            Dash::Dashed,
            THIN,
        ));
    }
    for &(i, w, m, gm) in &gm_pts {
        mag_items.push(line(None, vec![(w, m), (w, 0.0)], model_color(i), Dash::Solid, BOLD + 1));
        if n <= 2 {
            mag_items.push(Item::Text {
                at: (w * 1.12, 0.5 * m),
                text: format!("GM {} dB", fmt(gm, 3)),
                color: model_color(i),
            });
        }
    }
    for &(i, w, ph, r, pm) in &pm_bars {
        ph_items.push(line(None, vec![(w, r), (w, ph)], model_color(i), Dash::Solid, BOLD + 1));
        if n <= 2 {
            ph_items.push(Item::Text {
                at: (w * 1.12, 0.5 * (r + ph)),
                text: format!("PM {}°", fmt(pm, 3)),
                color: model_color(i),
            });
        }
    }
    mag_items.push(Item::Points {
        label: Some("bar: gain margin, |L| to 0 dB at the phase crossover".into()),
        points: gm_pts.iter().map(|p| (p.1, p.2)).collect(),
        color: BLACK,
        shape: Shape::Dot,
        size: 4,
    });
    ph_items.push(Item::Points {
        label: Some("bar: phase margin, ∠L to the −180° line at the gain crossover".into()),
        points: pm_bars.iter().map(|p| (p.1, p.2)).collect(),
        color: BLACK,
        shape: Shape::Dot,
        size: 4,
    });
    Ok(Figure {
        name: "bode".into(),
        title: "Bode diagram: plant alone (before) vs compensated loop C·G (after)".into(),
        caption: "Magnitude and phase. The phase of every curve is the sum of its zero and pole factors' phases, \
                  all on the branch fixed at low frequency (−90° per integrator), so all models are on the same \
                  branch; an undamped pole pair drops it by 180° where it is crossed (the limit of vanishing \
                  damping). Thin dashed: the plant G alone (the loop before compensation); bold: the loop C·G, \
                  drawn from the most to the least robust model (balanced disk margin α; the least robust last, \
                  on top, and last in the legend), the first solid and each later one with its own dash \
                  pattern, so that curves that coincide (same mass at low, same stiffness at high frequency) \
                  all show. Vertical bars mark the headline gain margin (from |L| to 0 dB at the phase crossover) and \
                  phase margin (from ∠L to the nearest −180° + k·360° line at the gain crossover); their values \
                  are in the legend (PM signed as MATLAB allmargin reports it). The magnitude axis is chosen \
                  around the crossovers; peaks of undamped modes are infinite and cut at the top."
            .into(),
        width: 1500,
        height: 950,
        rows: 2,
        cols: 1,
        panels: vec![
            Panel {
                title: "magnitude".into(),
                x: xa(),
                y: Axis::linear("magnitude |L(jω)| (dB)", bottom, top),
                items: mag_items,
                legend: Some(LegendAt::Right),
            },
            Panel {
                title: "phase".into(),
                x: xa(),
                y: Axis::linear("phase ∠L(jω) (degrees)", plo, phi),
                items: ph_items,
                legend: Some(LegendAt::Right),
            },
        ],
    })
}

/// Time span for the transient plots: 1.5 × the slowest compensated settling
/// time of the shown models, within [1 s, 60 s]; 10 s when none settles.
pub fn horizon_s(cmp: &Comparison) -> f64 {
    let ts: Vec<f64> = cmp.models.iter().filter_map(|m| m.after.settling_time_s).collect();
    if ts.is_empty() {
        return 10.0;
    }
    (1.5 * ts.iter().cloned().fold(0.0, f64::max)).clamp(1.0, 60.0)
}

/// Time span of the tail plots: five time constants 1/|Re p| of the slowest
/// decaying closed-loop pole that shows in the step response (its residue
/// N(p)/(p·D′(p)) of T(s)/s at least 1e-3 of the final value; a pole cancelled
/// by a zero does not set the horizon), at least the transient span and at
/// most 600 s (20 × the transient span when a pole does not decay).
pub fn tail_horizon_s(cmp: &Comparison, loops: &[ModelLoops], transient_s: f64) -> f64 {
    let mut slow = f64::INFINITY;
    let mut undecaying = false;
    for ml in loops {
        let Ok(t) = ml.l.unity_feedback() else { continue };
        let (n, d) = (t.num(), t.den());
        let yf = (n.constant_term() / d.constant_term()).abs();
        let yf = if yf.is_finite() && yf > 0.0 { yf } else { 1.0 };
        for p in &cmp.models[ml.index].after.closed_loop_poles {
            if p.re >= 0.0 {
                undecaying = true;
                continue;
            }
            let (_, dd) = d.eval_with_derivative(*p);
            let r = n.eval(*p) / (p * dd);
            let shows = !r.norm().is_finite() || r.norm() >= 1e-3 * yf;
            if shows {
                slow = slow.min(-p.re);
            }
        }
    }
    let h = if undecaying || !slow.is_finite() { 20.0 * transient_s } else { 5.0 / slow };
    h.clamp(transient_s, 600.0)
}

/// Samples of a response over `horizon` s: 20 per period of the fastest
/// closed-loop oscillation below 200 rad/s, within [2000, 20000].
fn samples(cmp_poles: &[Complex64], horizon: f64) -> usize {
    let w = cmp_poles.iter().map(|p| p.im.abs()).filter(|w| *w < 200.0).fold(1.0f64, f64::max);
    ((horizon * w / std::f64::consts::TAU * 20.0) as usize).clamp(2000, 20000)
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

/// Closed-loop unit-step responses, one row per shown model: the transient
/// (plant alone under unity feedback vs the compensated loop) and the tail
/// (the compensated loop's deviation from its final value, up to five time
/// constants of its slowest closed-loop pole).
pub fn step(
    cmp: &Comparison,
    loops: &[ModelLoops],
    horizon: f64,
    tail: f64,
    sig: &Signals,
) -> Result<Figure, PlantError> {
    let mut panels = Vec::new();
    let unit = if sig.output_unit.is_empty() { String::new() } else { format!(" {}", sig.output_unit) };
    for (i, ml) in loops.iter().enumerate() {
        let mc = &cmp.models[ml.index];
        let tb = ml.g.unity_feedback()?;
        let ta = ml.l.unity_feedback()?;
        let rb = bounded_step_response(&tb, horizon, 4000)?;
        let ra = bounded_step_response(&ta, horizon, samples(&mc.after.closed_loop_poles, horizon))?;
        let (mut lo, mut hi) =
            finite_range(rb.output.iter().chain(&ra.output).chain([0.0, 1.0].iter()), 0.06);
        lo = lo.min(-0.05);
        hi = hi.max(1.1);
        let pts = |r: &plant::TimeResponse| r.time_s.iter().cloned().zip(r.output.iter().cloned()).collect();
        let mut items = vec![line(
            Some(format!("reference r = 1{unit}")),
            vec![(0.0, 1.0), (horizon, 1.0)],
            BLACK,
            Dash::Dotted,
            THIN,
        )];
        if let Some(yf) = mc.after.final_value {
            for (j, b) in [0.98, 1.02].into_iter().enumerate() {
                items.push(line(
                    if j == 0 { Some("±2 % settling band".into()) } else { None },
                    vec![(0.0, b * yf), (horizon, b * yf)],
                    model_color(i),
                    Dash::Dashed,
                    THIN,
                ));
            }
        }
        items.push(line(
            Some(format!("before: G alone, unity feedback ({})", mc.before.stability)),
            pts(&rb),
            GREY,
            Dash::Solid,
            THIN,
        ));
        items.push(line(
            Some(format!("after: with C ({}, ts = {})", mc.after.stability, settle_text(&mc.after))),
            pts(&ra),
            model_color(i),
            Dash::Solid,
            BOLD,
        ));
        panels.push(Panel {
            title: format!("closed-loop step, {}", ml.label),
            x: Axis::linear("time t (s)", 0.0, horizon),
            y: Axis::linear(sig.output.clone(), lo, hi),
            items,
            legend: Some(LegendAt::Below),
        });
        // The tail: deviation from the final value.
        let rt = bounded_step_response(&ta, tail, samples(&mc.after.closed_loop_poles, tail))?;
        let yf = mc.after.final_value.unwrap_or(1.0);
        let dev: Vec<(f64, f64)> = rt.time_s.iter().cloned().zip(rt.output.iter().map(|y| y - yf)).collect();
        let late: Vec<f64> = dev.iter().filter(|p| p.0 >= horizon).map(|p| p.1.abs()).collect();
        let amp = late.iter().cloned().fold(0.0f64, f64::max).max(0.03 * yf.abs()).min(1e3);
        let band = 0.02 * yf.abs();
        let mut ti = vec![
            line(
                Some("±2 % of the final value".into()),
                vec![(0.0, band), (tail, band)],
                model_color(i),
                Dash::Dashed,
                THIN,
            ),
            line(None, vec![(0.0, -band), (tail, -band)], model_color(i), Dash::Dashed, THIN),
            line(None, vec![(0.0, 0.0), (tail, 0.0)], BLACK, Dash::Dotted, THIN),
        ];
        ti.push(line(Some("after: y − y_final".into()), dev, model_color(i), Dash::Solid, THIN + 1));
        panels.push(Panel {
            title: format!("tail, {} (5 time constants of its slowest visible closed-loop pole)", ml.label),
            x: Axis::linear("time t (s)", 0.0, tail),
            y: Axis::linear(
                format!(
                    "deviation y − y_final{}",
                    if unit.is_empty() { String::new() } else { format!(" ({})", sig.output_unit) }
                ),
                -1.2 * amp,
                1.2 * amp,
            ),
            items: ti,
            legend: Some(LegendAt::Below),
        });
    }
    let rows = loops.len().max(1);
    Ok(Figure {
        name: "step".into(),
        title: format!("Closed-loop step response, reference step of 1{unit}: before vs after"),
        caption: format!(
            "Left: the {} for a unit step of the reference under negative unity feedback. Grey: the plant alone \
             (an undamped plant never settles: its closed loop has undamped poles). Coloured: with the \
             compensator; dashed lines are the 2 % settling band. Right: the tail of the compensated response, \
             its deviation from the final value over five time constants of the slowest closed-loop pole that shows in it ({} s), \
             where slowly decaying ringing shows.",
            sig.output, fmt(tail, 3)
        ),
        width: 1500,
        height: (380 * rows as u32 + 60).max(640),
        rows,
        cols: 2,
        panels,
    })
}

fn settle_text(s: &LoopSummary) -> String {
    match s.settling_time_s {
        Some(t) => format!("{} s", fmt(t, 3)),
        None => "∞".into(),
    }
}

/// Radius beyond which the Nyquist overview draws arcs at infinity.
const NYQUIST_CLIP: f64 = 1e6;

/// The overview's radial compression: the unit disc unchanged, a radius
/// r > 1 drawn at 1 + log10 r (so 10 → 2, 1000 → 4), angle kept. Radial and
/// monotone: it keeps every encirclement of −1.
pub fn compress(p: (f64, f64)) -> (f64, f64) {
    let r = p.0.hypot(p.1);
    if r.is_nan() || r <= 1.0 || !r.is_finite() {
        return p;
    }
    let s = (1.0 + r.log10()) / r;
    (p.0 * s, p.1 * s)
}

/// The closed Nyquist contour of `l`: ω from −∞ to 0⁻ (mirror image), the
/// indentation around the poles of L at s = 0 and every pole on the jω axis
/// (drawn as clockwise arcs at large radius, clipped at [`NYQUIST_CLIP`]), and
/// ω from 0⁺ to +∞. Returns (ω > 0 part with its arcs, mirror part, arc at ω = 0).
type Contour = (Vec<(f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>);

fn arc(r: f64, a0: f64, a1: f64) -> Vec<(f64, f64)> {
    // Clockwise from a0 to a1: the angle change in (−2π, 0].
    let mut d = (a1 - a0).rem_euclid(std::f64::consts::TAU);
    if d > 0.0 {
        d -= std::f64::consts::TAU;
    }
    let steps = 48;
    (0..=steps).map(|j| a0 + d * j as f64 / steps as f64).map(|a| (r * a.cos(), r * a.sin())).collect()
}

fn nyquist_contour(l: &TransferFunction) -> Result<Contour, PlantError> {
    let w = auto_grid(l, 300)?;
    let ny = plant::nyquist(l, &w)?;
    let clip = |(x, y): (f64, f64)| {
        let r = x.hypot(y);
        if r > NYQUIST_CLIP {
            (x / r * NYQUIST_CLIP, y / r * NYQUIST_CLIP)
        } else {
            (x, y)
        }
    };
    let mut pos: Vec<(f64, f64)> = Vec::with_capacity(w.len() + 64);
    for (re, im) in ny.re.iter().cloned().zip(ny.im.iter().cloned()) {
        if !(re.is_finite() && im.is_finite()) {
            continue;
        }
        let p = clip((re, im));
        if let Some(&q) = pos.last() {
            let (a, b) = (q.0.hypot(q.1), p.0.hypot(p.1));
            let d = (p.0 - q.0).hypot(p.1 - q.1);
            // Through infinity (a pole of L on the jω axis): the indentation
            // to its right maps to a clockwise arc at large radius.
            if a.min(b) > 100.0 && d > a.min(b) {
                pos.extend(arc(a.max(b), q.1.atan2(q.0), p.1.atan2(p.0)));
            }
        }
        pos.push(p);
    }
    let mirror: Vec<(f64, f64)> = pos.iter().map(|&(x, y)| (x, -y)).collect();
    let mut origin = Vec::new();
    if let Some(&p) = pos.first() {
        let r = p.0.hypot(p.1);
        if r > 100.0 {
            origin = arc(r, (-p.1).atan2(p.0), p.1.atan2(p.0));
        }
    }
    Ok((pos, mirror, origin))
}

/// Clockwise encirclements of −1 by L(s) as s runs once round the Nyquist
/// contour, counted from the curve: up the jω axis from −jR to +jR, passing
/// every open-loop pole on the axis (origin included; within
/// [`plant::AXIS_REL_TOL`], the tolerance of [`plant::open_loop_pole_count`])
/// on its right along a half circle of radius 1e-5·|p| (1e-5 times the
/// slowest non-zero root for the origin), then back along the half circle
/// |s| = R in the right half plane (R = 1e4 times the largest root
/// magnitude). The winding of 1 + L is summed along that path, sampled
/// adaptively: a step is halved until the argument of 1 + L turns by less
/// than 0.25 rad on it and on each of its halves. The half circles carry the
/// arcs at infinity of the axis poles, so no heuristic decides where the
/// sampled curve "goes through infinity". None when the count cannot be
/// read: an improper loop, 1 + L (numerically) zero or not finite on the
/// path, a step that does not resolve, or a total winding that is not
/// within 0.05 turn of an integer.
pub fn curve_encirclements(l: &TransferFunction) -> Result<Option<i64>, PlantError> {
    if !l.is_proper() {
        return Ok(None);
    }
    let poles = l.poles()?;
    let zeros = l.zeros()?;
    let roots: Vec<Complex64> = poles.iter().chain(&zeros).cloned().collect();
    let biggest = roots.iter().map(|p| p.norm()).fold(0.0f64, f64::max);
    let slowest = roots.iter().map(|p| p.norm()).filter(|&m| m > 0.0).fold(f64::INFINITY, f64::min);
    let scale = if slowest.is_finite() { slowest } else { 1.0 };
    let big_r = 1e4 * biggest.max(scale);
    // The axis poles' frequencies (rad/s, both signs) and indentation radii.
    let floor = plant::axis_floor_rad_s(&poles);
    let mut dents: Vec<(f64, f64)> = Vec::new();
    for p in poles.iter().filter(|p| plant::is_on_axis(**p, floor)) {
        let w = if p.norm() <= floor { 0.0 } else { p.im };
        let r = 1e-5 * if w == 0.0 { scale } else { w.abs() };
        if !dents.iter().any(|&(v, _)| (v - w).abs() <= r) {
            dents.push((w, r));
        }
    }
    dents.sort_by(|a, b| a.0.total_cmp(&b.0));
    let f = |s: Complex64| Complex64::new(1.0, 0.0) + l.eval(s);
    // Seeds on the axis: a log grid over ±[scale·1e-6, R] and the
    // neighbourhood of every root near the axis.
    let mut seeds: Vec<f64> = vec![0.0, -big_r, big_r];
    let (lo, hi) = ((1e-6 * scale).ln(), big_r.ln());
    let n = 4000;
    for j in 0..=n {
        let w = (lo + (hi - lo) * j as f64 / n as f64).exp();
        seeds.push(w);
        seeds.push(-w);
    }
    for z in &roots {
        for m in [0.0, 0.5, 1.0, 2.0, 5.0, 20.0] {
            for sg in [-1.0, 1.0] {
                seeds.push(sg * (z.im.abs() + m * z.re.abs()));
                seeds.push(sg * (z.im.abs() - m * z.re.abs()));
            }
        }
    }
    seeds.retain(|w| w.is_finite() && w.abs() <= big_r);
    // The path as pieces s(t), t ∈ [0, 1] (axis pieces with their seeds).
    let mut total = 0.0;
    let mut ok = true;
    let axis_piece = |a: f64, b: f64, total: &mut f64, ok: &mut bool| {
        let mut ts: Vec<f64> = seeds.iter().cloned().filter(|&w| w > a && w < b).collect();
        ts.push(a);
        ts.push(b);
        ts.sort_by(|x, y| x.total_cmp(y));
        ts.dedup();
        let g = |w: f64| f(Complex64::new(0.0, w));
        for k in 1..ts.len() {
            wind(&g, ts[k - 1], ts[k], 0, total, ok);
        }
    };
    let mut start = -big_r;
    for &(w, r) in &dents {
        axis_piece(start, w - r, &mut total, &mut ok);
        // The indentation: s = jω + r·e^{jθ}, θ from −π/2 to π/2 (to the right).
        let g = |t: f64| f(Complex64::new(0.0, w) + Complex64::from_polar(r, t));
        let h = std::f64::consts::FRAC_PI_2;
        for k in 0..16 {
            let (t0, t1) = (-h + 2.0 * h * k as f64 / 16.0, -h + 2.0 * h * (k + 1) as f64 / 16.0);
            wind(&g, t0, t1, 0, &mut total, &mut ok);
        }
        start = w + r;
    }
    axis_piece(start, big_r, &mut total, &mut ok);
    // The half circle at radius R, clockwise from +jR to −jR.
    let g = |t: f64| f(Complex64::from_polar(big_r, t));
    let h = std::f64::consts::FRAC_PI_2;
    for k in 0..16 {
        let (t0, t1) = (h - 2.0 * h * k as f64 / 16.0, h - 2.0 * h * (k + 1) as f64 / 16.0);
        wind(&g, t0, t1, 0, &mut total, &mut ok);
    }
    let turns = total / std::f64::consts::TAU;
    if !ok || (turns - turns.round()).abs() > 0.05 {
        return Ok(None);
    }
    // Counter-clockwise winding is positive: clockwise encirclements are its negative.
    Ok(Some(-(turns.round() as i64)))
}

/// Add the turn of the argument of g(t) from t0 to t1 to `total`, halving
/// the step until it and each of its halves turn by less than 0.25 rad;
/// `ok` is cleared when g is zero or not finite or 60 halvings do not do.
fn wind(g: &dyn Fn(f64) -> Complex64, t0: f64, t1: f64, depth: u32, total: &mut f64, ok: &mut bool) {
    if !*ok {
        return;
    }
    let (a, b, tm) = (g(t0), g(t1), 0.5 * (t0 + t1));
    let m = g(tm);
    let good = |z: Complex64| z.re.is_finite() && z.im.is_finite() && z.norm() > 0.0;
    if !(good(a) && good(b) && good(m)) {
        *ok = false;
        return;
    }
    let turn = |p: Complex64, q: Complex64| (q / p).arg();
    let (d, d1, d2) = (turn(a, b), turn(a, m), turn(m, b));
    if d.abs() < 0.25 && d1.abs() < 0.25 && d2.abs() < 0.25 && (d1 + d2 - d).abs() < 1e-9 {
        *total += d;
    } else if depth >= 60 {
        *ok = false;
    } else {
        wind(g, t0, tm, depth + 1, total, ok);
        wind(g, tm, t1, depth + 1, total, ok);
    }
}

/// The legend's count of clockwise encirclements of −1 by the Nyquist
/// contour of `l` (jω-axis poles passed on the right), e.g.
/// "N = Z − P = 0 − 0 = 0 clockwise encirclements of −1": by the Nyquist
/// theorem N = Z − P, with Z the closed-loop poles in the right half plane
/// (roots of D + N, counted exactly: [`plant::closed_loop`]) and P the
/// open-loop poles there ([`plant::open_loop_pole_count`], axis poles not
/// counted: the contour passes them on the right). The count read from the
/// curve ([`curve_encirclements`]) is a cross-check: where it differs or
/// cannot be read, the text says so and keeps Z − P. With closed-loop poles
/// on the jω axis, −1 lies on the curve and there is no count.
pub fn encirclement_text(l: &TransferFunction) -> Result<String, PlantError> {
    let cl = plant::closed_loop(l)?;
    if cl.pole_count.axis > 0 {
        return Ok(format!(
            "−1 on the curve: {} closed-loop poles on the jω axis, no encirclement count",
            cl.pole_count.axis
        ));
    }
    let (z, p) = (cl.pole_count.rhp as i64, cl.open_loop_rhp_poles as i64);
    let n = z - p;
    // Negative counts with the minus sign of the text (−1, not -1).
    let signed = |v: i64| if v < 0 { format!("−{}", -v) } else { v.to_string() };
    let head = format!("N = Z − P = {z} − {p} = {} clockwise encirclements of −1", signed(n));
    Ok(match curve_encirclements(l)? {
        Some(c) if c == n => head,
        Some(c) => format!("{head}; the sampled curve winds {} times: unreliable", signed(c)),
        None => format!("{head}; the sampled curve's winding cannot be read"),
    })
}

/// Nyquist plots with the unit circle, the critical point and the regions the
/// specification forbids: an overview with the radius compressed beyond 1
/// (1 + log10 r) that shows the encirclements of −1 made through the arcs at
/// infinity of undamped poles, and a linear view near −1.
pub fn nyquist(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let g_req = cmp.required_gain_margin_db;
    let p_req = cmp.required_phase_margin_deg;
    let outer = 10f64.powf(g_req / 20.0);
    let inner = 1.0 / outer;
    let mut regions = Vec::new();
    // PM sector: the unit-circle arc within ±p of −1, shaded to the origin.
    if p_req > 0.0 {
        let mut sector = vec![(0.0, 0.0)];
        let steps = 60;
        for j in 0..=steps {
            let a = (180.0 - p_req + 2.0 * p_req * j as f64 / steps as f64).to_radians();
            sector.push((a.cos(), a.sin()));
        }
        let arc_pts: Vec<(f64, f64)> = sector[1..].to_vec();
        regions.push(Item::Area {
            label: Some(format!("forbidden: |PM| < {}° (arc of the unit circle)", fmt(p_req, 3))),
            points: sector,
            color: RED,
            opacity: 0.12,
        });
        regions.push(line(None, arc_pts, RED, Dash::Solid, 4));
    }
    if g_req > 0.0 {
        regions.push(line(
            Some(format!("forbidden: GM < {} dB (−{} … −{})", fmt(g_req, 3), fmt(outer, 3), fmt(inner, 3))),
            vec![(-outer, 0.0), (-inner, 0.0)],
            RED,
            Dash::Solid,
            4,
        ));
    }
    let circle = |r: f64| -> Vec<(f64, f64)> {
        (0..=240)
            .map(|j| j as f64 * std::f64::consts::TAU / 240.0)
            .map(|a| (r * a.cos(), r * a.sin()))
            .collect()
    };
    regions.push(line(Some("unit circle |L| = 1".into()), circle(1.0), GREY, Dash::Dotted, THIN));
    let mut curves = Vec::new();
    let mut rmax = 1.0f64;
    // From the most to the least robust loop (drawn last, on top), each
    // compensated curve with its own dash pattern.
    for (rank, i) in worst_last(cmp, loops).into_iter().enumerate() {
        let ml = &loops[i];
        let before = nyquist_contour(&ml.g)?;
        let after = nyquist_contour(&ml.l)?;
        rmax = rmax.max(after.0.iter().chain(&before.0).map(|p| p.0.hypot(p.1)).fold(0.0, f64::max));
        let na = encirclement_text(&ml.l)?;
        let (lb, la) = if n == 1 {
            (Some(format!("before: G ({})", ml.label)), Some(format!("after: C·G, ω > 0 ({na})")))
        } else {
            (None, Some(format!("{} C·G ({na})", ml.label)))
        };
        curves.push((lb, before.0, before_color(i, n), Dash::Dashed, THIN));
        curves.push((None, before.1, before_color(i, n), Dash::Dashed, THIN));
        curves.push((la, after.0, model_color(i), model_dash(rank), BOLD));
        curves.push((
            if rank == 0 { Some("ω < 0 (mirror image) and arcs at infinity".into()) } else { None },
            after.1,
            model_color(i),
            Dash::Dotted,
            THIN,
        ));
        curves.push((None, after.2, model_color(i), Dash::Dotted, THIN));
    }
    if n > 1 {
        curves.push((
            Some("thin dashed, model colour: plant G alone".into()),
            vec![],
            GREY,
            Dash::Dashed,
            THIN,
        ));
    }
    let critical = Item::Points {
        label: Some("critical point −1".into()),
        points: vec![(-1.0, 0.0)],
        color: RED,
        shape: Shape::Cross,
        size: 7,
    };
    let mk = |title: &str, x: (f64, f64), y: (f64, f64), squash: bool, legend: Option<LegendAt>| {
        let map = |v: &Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            if squash {
                v.iter().map(|p| compress(*p)).collect()
            } else {
                v.clone()
            }
        };
        let mut items = Vec::new();
        for it in &regions {
            items.push(match it {
                Item::Line { label, points, color, dash, width } => {
                    line(label.clone(), map(points), *color, *dash, *width)
                }
                Item::Area { label, points, color, opacity } => {
                    Item::Area { label: label.clone(), points: map(points), color: *color, opacity: *opacity }
                }
                other => other.clone(),
            });
        }
        if squash {
            let mut r = 10.0;
            let mut first = true;
            while r <= rmax.min(NYQUIST_CLIP) * 1.0001 {
                items.push(line(
                    if first {
                        Some("|L| = 10, 100, 1000, … (compressed radius 2, 3, 4, …)".into())
                    } else {
                        None
                    },
                    map(&circle(r)),
                    GREY,
                    Dash::Dotted,
                    THIN,
                ));
                first = false;
                r *= 10.0;
            }
        }
        items.push(line(None, vec![(x.0, 0.0), (x.1, 0.0)], BLACK, Dash::Solid, THIN));
        items.push(line(None, vec![(0.0, y.0), (0.0, y.1)], BLACK, Dash::Solid, THIN));
        for (label, pts, c, d, w) in &curves {
            items.push(line(if legend.is_some() { label.clone() } else { None }, map(pts), *c, *d, *w));
        }
        let mut crit = critical.clone();
        if legend.is_none() {
            if let Item::Points { label, .. } = &mut crit {
                *label = None;
            }
        }
        items.push(crit);
        let (xl, yl) = if squash {
            (
                "real part, radius r > 1 drawn at 1 + log10 r (dimensionless)",
                "imaginary part, compressed (dimensionless)",
            )
        } else {
            ("real part Re L(jω) (dimensionless)", "imaginary part Im L(jω) (dimensionless)")
        };
        Panel {
            title: title.into(),
            x: Axis::linear(xl, x.0, x.1),
            y: Axis::linear(yl, y.0, y.1),
            items,
            legend,
        }
    };
    let rc = 1.0 + rmax.min(NYQUIST_CLIP).max(outer).log10();
    let rc = rc * 1.05;
    Ok(Figure {
        name: "nyquist".into(),
        title: "Nyquist diagram with the regions the specification forbids".into(),
        caption: format!(
            "L(jω) for ω > 0 (bold; from the most to the least robust model, by balanced disk margin α, the \
             least robust last and on top, the first solid and each later one with its own dash pattern) and \
             its mirror image for ω < 0 (dotted); thin dashed: the plant alone. Where L has \
             a pole on the jω axis (an undamped mode, an integrator) the contour passes it on the right, which \
             L maps to a clockwise arc at infinity, drawn dotted at large radius; the number of clockwise \
             encirclements of −1 by the closed contour is in the legend (the closed loop is stable when it equals \
             minus the number of open-loop poles in the right half plane). Left: overview with the radius \
             compressed beyond the unit circle (r drawn at 1 + log10 r, angles kept, so encirclements are kept); \
             right: linear view near −1. Red: the regions the specification GM ≥ {} dB, PM ≥ {}° forbids — the \
             segment of the negative real axis from −{} to −{} (a phase crossover there is less than {} dB from \
             0 dB) and the arc of the unit circle within ±{}° of −1 (a gain crossover there has |PM| below {}°).",
            fmt(g_req, 3),
            fmt(p_req, 3),
            fmt(outer, 3),
            fmt(inner, 3),
            fmt(g_req, 3),
            fmt(p_req, 3),
            fmt(p_req, 3)
        ),
        width: 1500,
        height: 1400,
        rows: 2,
        cols: 1,
        panels: vec![
            // x spans about 1.6 × y: equal scales on the drawn panels.
            mk("overview, compressed radius", (-1.6 * rc, 1.6 * rc), (-rc, rc), true, Some(LegendAt::Right)),
            mk("near the critical point −1 (linear)", (-4.6, 2.6), (-1.6, 1.6), false, None),
        ],
    })
}

/// A cluster of lightly damped open-loop poles of similar frequency.
struct Cluster {
    poles: Vec<Complex64>,
}

/// Lightly damped (ζ < 0.3) open-loop poles with Im > 0, grouped by
/// frequency (a gap of more than 3 % starts a new group).
fn light_clusters(loops: &[ModelLoops]) -> Result<Vec<Cluster>, PlantError> {
    let mut ps: Vec<Complex64> = Vec::new();
    for ml in loops {
        for p in ml.l.poles()? {
            if p.im > 0.0 && -p.re / p.norm() < crate::compare::FLEXIBLE_MODE_MAX_DAMPING {
                ps.push(p);
            }
        }
    }
    ps.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut out: Vec<Cluster> = Vec::new();
    for p in ps {
        match out.last_mut() {
            Some(c) if p.norm() <= 1.03 * c.poles.last().map_or(0.0, |q| q.norm()) => c.poles.push(p),
            _ => out.push(Cluster { poles: vec![p] }),
        }
    }
    Ok(out)
}

/// Most zoom panels of the pole-zero map (with the "all roots" panel: five
/// rows of two).
pub const MAX_POLE_ZERO_ZOOMS: usize = 9;

/// The groups the pole-zero map zooms on, as (index into `clusters`, least
/// damping ratio ζ of the closed-loop poles in the group), in frequency
/// order. A closed-loop pole with Im > 0 belongs to the group holding the
/// open-loop pole nearest it ([`cluster_of`]). All groups when there are at most `max`;
/// else the `max` whose closed-loop poles are least damped (groups without
/// one last), so the least-damped closed-loop pole's group is always shown.
fn zoomed_clusters(clusters: &[Cluster], cl: &[Complex64], max: usize) -> Vec<(usize, Option<f64>)> {
    let mut least: Vec<Option<f64>> = vec![None; clusters.len()];
    for q in cl.iter().filter(|q| q.im > 0.0) {
        if let Some(i) = cluster_of(clusters, *q) {
            let z = -q.re / q.norm();
            least[i] = Some(least[i].map_or(z, |v: f64| v.min(z)));
        }
    }
    let mut order: Vec<usize> = (0..clusters.len()).collect();
    order.sort_by(|&a, &b| least[a].unwrap_or(f64::INFINITY).total_cmp(&least[b].unwrap_or(f64::INFINITY)));
    order.truncate(max);
    order.sort_unstable();
    order.into_iter().map(|i| (i, least[i])).collect()
}

/// The group holding the open-loop pole p nearest `q`, when q is within
/// 0.5·|p| of it (the reach of a zoom).
fn cluster_of(clusters: &[Cluster], q: Complex64) -> Option<usize> {
    clusters
        .iter()
        .enumerate()
        .flat_map(|(i, c)| c.poles.iter().map(move |p| (i, (p - q).norm(), p.norm())))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|&(_, d, m)| d < 0.5 * m)
        .map(|(i, _, _)| i)
}

/// Pole-zero map of the compensated loop: open-loop poles and zeros of C·G
/// and closed-loop poles, every root, and a zoom on each group of lightly
/// damped open-loop poles with the zeros and closed-loop poles nearest them
/// (where a zero–pole near-cancellation shows).
pub fn pole_zero(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let mut items = Vec::new();
    let mut all: Vec<(f64, f64)> = Vec::new();
    let mut ol_p = Vec::new();
    let mut ol_z = Vec::new();
    let mut zeros_c: Vec<Complex64> = Vec::new();
    let mut cl_c: Vec<Complex64> = Vec::new();
    for ml in loops {
        for p in ml.l.poles()? {
            ol_p.push((p.re, p.im));
        }
        for z in ml.l.zeros()? {
            ol_z.push((z.re, z.im));
            zeros_c.push(z);
        }
    }
    all.extend(ol_p.iter().chain(&ol_z));
    items.push(Item::Points {
        label: Some("open-loop poles of C·G (×)".into()),
        points: ol_p,
        color: BLACK,
        shape: Shape::Cross,
        size: 7,
    });
    items.push(Item::Points {
        label: Some("open-loop zeros of C·G (○)".into()),
        points: ol_z,
        color: BLACK,
        shape: Shape::Circle,
        size: 6,
    });
    for (i, ml) in loops.iter().enumerate() {
        let mc = &cmp.models[ml.index];
        cl_c.extend(mc.after.closed_loop_poles.iter().cloned());
        let pts: Vec<(f64, f64)> = mc.after.closed_loop_poles.iter().map(|p| (p.re, p.im)).collect();
        all.extend(pts.iter());
        let least = mc
            .after
            .closed_loop_poles
            .iter()
            .filter(|p| p.norm() > 0.0)
            .map(|p| -p.re / p.norm())
            .fold(f64::INFINITY, f64::min);
        let label = if n == 1 {
            format!("closed-loop poles (●), least damping ratio ζ {}", fmt(least, 3))
        } else {
            format!("{} closed loop (●), least ζ {}", mc.label, fmt(least, 3))
        };
        items.push(Item::Points {
            label: Some(label),
            points: pts,
            color: model_color(i),
            shape: Shape::Dot,
            size: 4,
        });
    }
    let re_lo = all.iter().map(|p| p.0).fold(0.0f64, f64::min);
    let re_hi = all.iter().map(|p| p.0).fold(0.0f64, f64::max);
    let im_hi = all.iter().map(|p| p.1.abs()).fold(0.0f64, f64::max).max(1e-3);
    let span = (re_hi - re_lo).max(0.2 * im_hi);
    let full_x = (re_lo - 0.1 * span, re_hi + 0.15 * span);
    let full_y = (-1.1 * im_hi, 1.1 * im_hi);
    let mk = |title: String, x: (f64, f64), y: (f64, f64), legend: Option<LegendAt>| {
        let mut it = vec![
            line(None, vec![(0.0, y.0), (0.0, y.1)], BLACK, Dash::Dashed, THIN),
            line(None, vec![(x.0, 0.0), (x.1, 0.0)], GREY, Dash::Solid, THIN),
        ];
        it.extend(items.iter().cloned().map(|mut i| {
            if legend.is_none() {
                if let Item::Points { label, .. } = &mut i {
                    *label = None;
                }
            }
            i
        }));
        Panel {
            title,
            x: Axis::linear("real part Re s (1/s)", x.0, x.1),
            y: Axis::linear("imaginary part Im s (rad/s)", y.0, y.1),
            items: it,
            legend,
        }
    };
    let mut panels = vec![mk("all roots".into(), full_x, full_y, Some(LegendAt::Right))];
    let nearest = |set: &[Complex64], p: Complex64| -> Option<Complex64> {
        set.iter().filter(|z| z.im >= 0.0).cloned().min_by(|a, b| (a - p).norm().total_cmp(&(b - p).norm()))
    };
    let clusters = light_clusters(loops)?;
    let zoomed = zoomed_clusters(&clusters, &cl_c, MAX_POLE_ZERO_ZOOMS);
    for (ci, least_cl) in zoomed.iter().cloned() {
        let c = &clusters[ci];
        let mut pts: Vec<Complex64> = c.poles.clone();
        let mut gap = f64::INFINITY;
        for &p in &c.poles {
            if let Some(z) = nearest(&zeros_c, p) {
                if (z - p).norm() < 0.5 * p.norm() {
                    pts.push(z);
                }
                gap = gap.min((z - p).norm());
            }
            if let Some(q) = nearest(&cl_c, p) {
                if (q - p).norm() < 0.5 * p.norm() {
                    pts.push(q);
                }
            }
        }
        // The closed-loop poles of the group (the least damped among them is in the title).
        pts.extend(cl_c.iter().filter(|q| q.im > 0.0 && cluster_of(&clusters, **q) == Some(ci)));
        let cre = pts.iter().map(|p| p.re).sum::<f64>() / pts.len() as f64;
        let cim = pts.iter().map(|p| p.im).sum::<f64>() / pts.len() as f64;
        let fmid = c.poles.iter().map(|p| p.norm()).sum::<f64>() / c.poles.len() as f64;
        let reach = pts.iter().map(|p| (p.re - cre).abs().max((p.im - cim).abs())).fold(0.0f64, f64::max);
        let h = (1.3 * reach).max(2e-3 * fmid).min(0.5 * fmid);
        let gap_text = if gap.is_finite() {
            format!(", nearest zero {} rad/s away", fmt(gap, 3))
        } else {
            String::new()
        };
        let cl_text = match least_cl {
            Some(z) => format!(", closed-loop ζ ≥ {}", fmt(z, 3)),
            None => String::new(),
        };
        panels.push(mk(
            format!("zoom: lightly damped poles near {} rad/s{gap_text}{cl_text}", fmt(fmid, 3)),
            (cre - h, cre + h),
            (cim - h, cim + h),
            None,
        ));
    }
    let left_out: Vec<String> = (0..clusters.len())
        .filter(|i| !zoomed.iter().any(|z| z.0 == *i))
        .map(|i| {
            fmt(clusters[i].poles.iter().map(|p| p.norm()).sum::<f64>() / clusters[i].poles.len() as f64, 3)
        })
        .collect();
    let np = panels.len();
    let (rows, cols) = if np <= 1 { (1, 1) } else { (np.div_ceil(2), 2) };
    Ok(Figure {
        name: "pole_zero".into(),
        title: "Pole-zero map: open loop C·G and closed loop".into(),
        caption: format!(
            "× open-loop poles and ○ zeros of the loop C·G; ● closed-loop poles (roots of Dc·Dg + Nc·Ng, \
             no cancellation). Dashed: the imaginary axis. First panel: every root; then a zoom (equal \
             scales) on {} with the zeros and closed-loop poles nearest them (a closed-loop pole belongs to the \
             group of the open-loop pole nearest it, when within half its magnitude; the panel title gives \
             the least damping ratio ζ among them): a zero on top of a lightly damped pole cancels it in C·G but leaves a closed-loop pole \
             there, as little damped as the plant's.{}",
            if left_out.is_empty() {
                format!("each of the {} groups of lightly damped open-loop poles (ζ < 0.3)", clusters.len())
            } else {
                format!(
                    "{} of the {} groups of lightly damped open-loop poles (ζ < 0.3), those whose closed-loop \
                     poles are least damped",
                    zoomed.len(),
                    clusters.len()
                )
            },
            if left_out.is_empty() {
                String::new()
            } else {
                format!(" Not zoomed (better damped): the groups near {} rad/s.", left_out.join(", "))
            }
        ),
        width: 1600,
        height: 640 * rows as u32 + 60,
        rows,
        cols,
        panels,
    })
}

/// The nonlinear arm beside the linear prediction: link angle and motor torque.
/// `order` lists the positions in `runs` in drawing order ([`worst_last`]
/// of their models: the least robust last, on top); positions it misses
/// are drawn first.
pub fn nonlinear(runs: &[ArmRun], horizon: f64, order: &[usize]) -> Figure {
    let n = runs.len();
    let mut qa = Vec::new();
    let mut tau = Vec::new();
    let step = runs.first().map(|r| r.step_rad).unwrap_or(1.0);
    qa.push(line(
        Some(format!("reference r = {} rad", fmt(step, 3))),
        vec![(0.0, step), (horizon, step)],
        BLACK,
        Dash::Dotted,
        THIN,
    ));
    let mut qa_vals = vec![0.0, step];
    let mut tau_vals = vec![0.0];
    let mut limits = Vec::new();
    let mut seq: Vec<usize> = (0..runs.len()).filter(|i| !order.contains(i)).collect();
    seq.extend(order.iter().cloned().filter(|&i| i < runs.len()));
    for (rank, i) in seq.into_iter().enumerate() {
        let r = &runs[i];
        let c = model_color(i);
        let lin_q: Vec<(f64, f64)> = r
            .linear_link_angle
            .time_s
            .iter()
            .cloned()
            .zip(r.linear_link_angle.output.iter().cloned())
            .collect();
        let lin_t: Vec<(f64, f64)> =
            r.linear_torque.time_s.iter().cloned().zip(r.linear_torque.output.iter().cloned()).collect();
        qa_vals.extend(r.linear_link_angle.output.iter());
        tau_vals.extend(r.linear_torque.output.iter());
        let limit_text = match r.torque_limit_nm {
            Some(t) => format!("|τ| ≤ {} N·m", fmt(t, 3)),
            None => "no torque limit".into(),
        };
        let (l_nl, l_lin) = if n == 1 {
            (Some(format!("nonlinear arm (sin qa, {limit_text})")), Some("linear prediction".to_string()))
        } else {
            (Some(format!("{} nonlinear ({limit_text})", r.label)), None)
        };
        if let Some(tr) = &r.nonlinear {
            let q: Vec<(f64, f64)> =
                tr.time_s.iter().cloned().zip(tr.link_angle_rad.iter().cloned()).collect();
            let t: Vec<(f64, f64)> = tr.time_s.iter().cloned().zip(tr.torque_nm.iter().cloned()).collect();
            qa_vals.extend(tr.link_angle_rad.iter());
            tau_vals.extend(tr.torque_nm.iter());
            qa.push(line(l_nl.clone(), q, c, model_dash(rank), BOLD + 1));
            tau.push(line(l_nl, t, c, model_dash(rank), BOLD + 1));
        }
        qa.push(line(l_lin.clone(), lin_q, c, Dash::Dotted, THIN + 1));
        tau.push(line(l_lin, lin_t, c, Dash::Dotted, THIN + 1));
        if let Some(t) = r.torque_limit_nm {
            limits.push(t);
        }
    }
    if n > 1 {
        let dotted = Some("dotted, model colour: linear prediction".to_string());
        qa.push(line(dotted.clone(), vec![], GREY, Dash::Dotted, THIN + 1));
        tau.push(line(dotted, vec![], GREY, Dash::Dotted, THIN + 1));
    }
    limits.sort_by(|a, b| a.total_cmp(b));
    limits.dedup();
    let (tlo, thi) = finite_range(tau_vals.iter(), 0.08);
    for (j, t) in limits.iter().enumerate() {
        let label = if j == 0 { Some(format!("torque limit ±{} N·m", fmt(*t, 3))) } else { None };
        if *t <= 1.5 * thi.abs().max(tlo.abs()) {
            tau.push(line(label.clone(), vec![(0.0, *t), (horizon, *t)], RED, Dash::Dotted, BOLD));
            tau.push(line(None, vec![(0.0, -*t), (horizon, -*t)], RED, Dash::Dotted, BOLD));
        }
    }
    let (qlo, qhi) = finite_range(qa_vals.iter(), 0.06);
    Figure {
        name: "nonlinear".into(),
        title: "Nonlinear arm under the designed controller vs the linear prediction".into(),
        caption: format!(
            "Reference step of {} rad. Bold: the nonlinear arm (gravity term M·g·l·sin qa, motor torque clipped \
             at the limit, no anti-windup), integrated by Dormand–Prince 5(4), drawn from the most to the least robust model (balanced disk \
             margin α of the loop; the least robust last, on top), the first solid and each later one with its \
             own dash pattern, so that runs that coincide all show. Dotted: the linear prediction — \
             the step response of T = L/(1+L) for the link angle and of C·S = C/(1+L) for the motor torque, \
             scaled by the step.",
            fmt(step, 3)
        ),
        width: 1500,
        height: 1000,
        rows: 2,
        cols: 1,
        panels: vec![
            Panel {
                title: "link angle".into(),
                x: Axis::linear("time t (s)", 0.0, horizon),
                y: Axis::linear("link angle qa (rad)", qlo, qhi),
                items: qa,
                legend: Some(LegendAt::Right),
            },
            Panel {
                title: "motor torque".into(),
                x: Axis::linear("time t (s)", 0.0, horizon),
                y: Axis::linear("motor torque τ (N·m)", tlo, thi),
                items: tau,
                legend: Some(LegendAt::Right),
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn branch_phase_of_an_undamped_plant_is_exact() {
        // G = 1/((s² + 1)(s² + 100)): 0° below 1 rad/s, −180° between, −360° above,
        // whatever sign the root finder gives the (zero) real parts.
        let g = TransferFunction::new(&[1.0], &[1.0, 0.0, 101.0, 0.0, 100.0]).unwrap();
        let ph = branch_phase_deg(&g, &[0.5, 3.0, 20.0]).unwrap();
        assert_eq!(ph, vec![0.0, -180.0, -360.0]);
        // An integrator and a lag: −90° − atan(ω).
        let l = TransferFunction::new(&[1.0], &[1.0, 1.0, 0.0]).unwrap();
        let ph = branch_phase_deg(&l, &[1.0]).unwrap();
        assert!((ph[0] + 135.0).abs() < 1e-12, "{ph:?}");
    }

    #[test]
    fn compression_keeps_the_unit_disc_and_logs_the_rest() {
        assert_eq!(compress((-0.5, 0.0)), (-0.5, 0.0));
        let (x, y) = compress((0.0, 1000.0));
        assert!(x.abs() < 1e-12 && (y - 4.0).abs() < 1e-12);
    }

    #[test]
    fn encirclements_of_an_unstable_loop() {
        // L = 2/(s − 1): one open-loop pole in the right half plane (P = 1),
        // the closed loop s + 1 is stable (Z = 0), so N = Z − P = −1: the
        // contour encircles −1 once counter-clockwise.
        let l = TransferFunction::new(&[2.0], &[1.0, -1.0]).unwrap();
        assert_eq!(curve_encirclements(&l).unwrap(), Some(-1));
        assert_eq!(encirclement_text(&l).unwrap(), "N = Z − P = 0 − 1 = −1 clockwise encirclements of −1");
        // L = 0.5/(s + 1): no encirclement.
        let l = TransferFunction::new(&[0.5], &[1.0, 1.0]).unwrap();
        assert_eq!(curve_encirclements(&l).unwrap(), Some(0));
    }

    #[test]
    fn encirclements_with_undamped_open_loop_poles() {
        // L = K/((s² + 1)(s + 1)): poles ±j on the axis (passed on the right), P = 0.
        // D + N = s³ + s² + s + 1 + K; Routh (hand): first column 1, 1, −K, 1 + K.
        // K = 2: two sign changes, Z = 2, so N = 2. K = −0.5: no sign change, N = 0.
        let den = [1.0, 1.0, 1.0, 1.0];
        let l = TransferFunction::new(&[2.0], &den).unwrap();
        assert_eq!(curve_encirclements(&l).unwrap(), Some(2));
        assert_eq!(encirclement_text(&l).unwrap(), "N = Z − P = 2 − 0 = 2 clockwise encirclements of −1");
        let l = TransferFunction::new(&[-0.5], &den).unwrap();
        assert_eq!(curve_encirclements(&l).unwrap(), Some(0));
        // With an integrator as well: L = K/(s (s² + 1)(s + 1)), D + N =
        // s⁴ + s³ + s² + s + K; Routh (hand): 1, 1, 0 → ε, 1 − K/ε < 0: two sign
        // changes for every K > 0 (Z = 2), N = 2.
        let l = TransferFunction::new(&[0.1], &[1.0, 1.0, 1.0, 1.0, 0.0]).unwrap();
        assert_eq!(curve_encirclements(&l).unwrap(), Some(2));
        // Closed-loop poles on the axis (L = 1/(s² + 1): s² + 2): −1 is on the curve.
        let l = TransferFunction::new(&[1.0], &[1.0, 0.0, 1.0]).unwrap();
        assert!(encirclement_text(&l).unwrap().starts_with("−1 on the curve"));
    }

    /// The controller of the default design (`flexloop design
    /// designs/paper-robust.toml`, seed 1: pid2z), as its result file
    /// stores it, on the arm of Table 1 at each (k N·m/rad, M kg) of
    /// `models`: a result file (only the sections the report reads).
    fn default_design(models: &[(f64, f64)]) -> design::result_file::ResultFile {
        let ms: Vec<serde_json::Value> = models
            .iter()
            .map(|&(k, m)| {
                let arm =
                    plant::FlexibleJoint { mass_kg: m, ..plant::FlexibleJoint::default() }.with_stiffness(k);
                let g = arm.transfer_function().unwrap();
                serde_json::json!({
                    "label": format!("k={k} M={m}"),
                    "k": k,
                    "plant": {"num": g.num().coeffs(), "den": g.den().coeffs()},
                })
            })
            .collect();
        let v = serde_json::json!({
            "format": design::result_file::RESULT_FORMAT,
            "version": design::result_file::RESULT_VERSION,
            "structure": "pid2z",
            "controller": {
                "structure": "pid2z",
                "num": [62.44045508419392, 17.538796083826885, 484.07913270961075],
                "den": [1.0, 52.00900335966363, 510.91883978324876, 0.0],
            },
            "plant": {"type": "flexible_joint", "ja_kg_m2": 0.03, "jm_kg_m2": 0.004, "g_m_s2": 9.81,
                      "l_m": 0.135, "mass_kg": 0.6, "k_nm_per_rad": 31.0, "torque_limit_nm": 2.0},
            "requirements": {"gain_margin_db": 20.0, "phase_margin_deg": 40.0, "zero_steady_state_error": true},
            "objective": "settling_time",
            "models": ms,
            "certified": false,
        });
        design::result_file::ResultFile::from_json(&v.to_string()).unwrap()
    }

    fn loops_of(rf: &design::result_file::ResultFile) -> Vec<ModelLoops> {
        let c = rf.controller_tf().unwrap();
        rf.models
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let g = TransferFunction::new(&m.plant.num, &m.plant.den).unwrap();
                ModelLoops { label: m.label.clone(), index: i, l: c.series(&g), g }
            })
            .collect()
    }

    fn labels(fig: &Figure) -> Vec<String> {
        fig.panels
            .iter()
            .flat_map(|p| p.items.iter())
            .filter_map(|i| match i {
                Item::Line { label: Some(l), .. } => Some(l.clone()),
                _ => None,
            })
            .collect()
    }

    /// Issue 24: "k=10 M=0.3 C·G (2 clockwise encirclements of −1)" on a
    /// loop that is closed-loop stable with no open-loop pole in the right
    /// half plane. By the Nyquist theorem the count is Z − P = 0 − 0 = 0,
    /// Z and P counted exactly (Routh–Hurwitz on D + N and on D).
    #[test]
    fn nyquist_legend_of_the_default_design_claims_no_encirclement() {
        for models in
            [vec![(10.0, 0.3)], vec![(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]]
        {
            let rf = default_design(&models);
            let cmp = crate::compare(&rf).unwrap();
            let loops = loops_of(&rf);
            for ml in &loops {
                let cl = plant::closed_loop(&ml.l).unwrap();
                assert_eq!(
                    (cl.pole_count.rhp, cl.pole_count.axis, cl.open_loop_rhp_poles),
                    (0, 0, 0),
                    "{}",
                    ml.label
                );
            }
            let fig = nyquist(&cmp, &loops).unwrap();
            let counts: Vec<String> =
                labels(&fig).into_iter().filter(|l| l.contains("encirclement")).collect();
            assert_eq!(counts.len(), models.len(), "{counts:?}");
            for l in &counts {
                assert!(l.contains(" 0 clockwise encirclements of −1)"), "{l}");
                assert!(!l.contains("unreliable") && !l.contains("cannot be read"), "{l}");
            }
        }
    }

    /// Issue 24: the pole-zero map dropped every zoom after the fifth, and
    /// with it the joint mode of k = 55 N·m/rad, M = 0.3 kg near 124.8 rad/s
    /// (hand, eq. 6: Ja·Jm·ω⁴ − (Ja·k + M·g·l·Jm + k·Jm)·ω² + M·g·l·k = 0,
    /// 1.2e-4·ω⁴ − 1.87158922·ω² + 21.851775 = 0, ω² = 15584.9, ω = 124.84 rad/s),
    /// where the least-damped closed-loop pole of the five models sits.
    #[test]
    fn pole_zero_map_zooms_on_every_group() {
        let rf = default_design(&[(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]);
        let cmp = crate::compare(&rf).unwrap();
        let loops = loops_of(&rf);
        let fig = pole_zero(&cmp, &loops).unwrap();
        let zooms: Vec<&Panel> = fig.panels.iter().filter(|p| p.title.starts_with("zoom")).collect();
        let groups = light_clusters(&loops).unwrap().len();
        assert!(groups > 5 && groups <= MAX_POLE_ZERO_ZOOMS, "{groups} groups");
        assert_eq!(zooms.len(), groups);
        assert!(fig.caption.contains(&format!("each of the {groups} groups")), "{}", fig.caption);
        let inside = |p: &Panel, s: Complex64| {
            p.x.min <= s.re && s.re <= p.x.max && p.y.min <= s.im && s.im <= p.y.max
        };
        let w = 124.84;
        assert!(
            zooms.iter().any(|p| inside(p, Complex64::new(0.0, w)) || p.title.contains("near 124.8 rad/s")),
            "{:?}",
            zooms.iter().map(|p| &p.title).collect::<Vec<_>>()
        );
        // The least-damped closed-loop pole (Im > 0) of all models is in a zoom.
        let least = loops
            .iter()
            .flat_map(|ml| plant::closed_loop(&ml.l).unwrap().poles)
            .filter(|p| p.im > 0.0)
            .min_by(|a, b| (-a.re / a.norm()).total_cmp(&(-b.re / b.norm())))
            .unwrap();
        assert!((least.im - w).abs() < 0.05 * w, "least-damped closed-loop pole {least}");
        assert!(zooms.iter().any(|p| inside(p, least)), "{least} in no zoom");
    }

    /// With fewer zooms than groups, the least-damped closed-loop pole's
    /// group is kept and the caption names the groups left out.
    #[test]
    fn pole_zero_ranking_keeps_the_least_damped_group() {
        let rf = default_design(&[(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]);
        let loops = loops_of(&rf);
        let clusters = light_clusters(&loops).unwrap();
        let cl: Vec<Complex64> =
            loops.iter().flat_map(|ml| plant::closed_loop(&ml.l).unwrap().poles).collect();
        let z = zoomed_clusters(&clusters, &cl, 2);
        assert_eq!(z.len(), 2);
        let least = cl.iter().filter(|p| p.im > 0.0).map(|p| -p.re / p.norm()).fold(f64::INFINITY, f64::min);
        assert!(z.iter().any(|(_, d)| *d == Some(least)), "{z:?} {least}");
        assert!(z[0].0 < z[1].0, "frequency order");
    }

    /// Issue 24, item 12: k=10 M=0.3 was hidden under the other models in
    /// the Bode and disturbance plots (same mass: same low-frequency gain;
    /// same stiffness: same high-frequency gain). The compensated curves are
    /// drawn with distinct patterns, the least robust (smallest disk margin
    /// α) last, on top, and last in the legend.
    #[test]
    fn overlapping_curves_have_distinct_patterns_and_the_least_robust_last() {
        let rf = default_design(&[(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]);
        let cmp = crate::compare(&rf).unwrap();
        let loops = loops_of(&rf);
        let alpha = |label: &str| {
            cmp.models
                .iter()
                .find(|m| label.starts_with(&format!("{}:", m.label)) || label == m.label)
                .unwrap()
                .after
                .disk_alpha
                .unwrap()
        };
        let least = cmp.models.iter().map(|m| m.after.disk_alpha.unwrap()).fold(f64::INFINITY, f64::min);
        let check = |items: &[Item]| {
            let bold: Vec<(String, Dash)> = items
                .iter()
                .filter_map(|i| match i {
                    Item::Line { label: Some(l), dash, width: 2, .. } => Some((l.clone(), *dash)),
                    _ => None,
                })
                .collect();
            assert_eq!(bold.len(), 5, "{bold:?}");
            let mut dashes: Vec<Dash> = bold.iter().map(|b| b.1).collect();
            dashes.dedup();
            for (a, d) in dashes.iter().enumerate() {
                assert!(dashes[a + 1..].iter().all(|e| e != d), "repeated pattern {d:?} in {bold:?}");
            }
            assert_eq!(dashes.len(), 5, "{bold:?}");
            // Drawn (and listed) in decreasing α: the least robust last.
            let alphas: Vec<f64> = bold.iter().map(|b| alpha(&b.0)).collect();
            assert!(alphas.windows(2).all(|w| w[0] >= w[1]), "{alphas:?}");
            assert_eq!(*alphas.last().unwrap(), least);
            assert!(bold.last().unwrap().0.starts_with("k=10 M=0.3"), "{bold:?}");
        };
        let bode = bode(&cmp, &loops).unwrap();
        check(&bode.panels[0].items);
        let c = rf.controller_tf().unwrap();
        let dist = crate::robustness::disturbance(&c, &loops, &worst_last(&cmp, &loops), 30.0).unwrap();
        check(&dist.panels[0].items);
    }

    /// The winding of the indented contour agrees with the Nyquist theorem
    /// (N = Z − P, Z and P counted exactly) for the default design over its
    /// box, and for the loop with its gain raised ×20 (unstable, Z = 2).
    #[test]
    fn curve_winding_agrees_with_z_minus_p_over_the_box() {
        let mut unstable = 0;
        for k in [10.0, 19.0, 28.0, 37.0, 46.0, 55.0] {
            for m in [0.3, 0.6, 0.9, 1.2] {
                let rf = default_design(&[(k, m)]);
                let l = loops_of(&rf).remove(0).l;
                for l in [l.clone(), l.scale(20.0).unwrap()] {
                    let cl = plant::closed_loop(&l).unwrap();
                    if cl.pole_count.axis > 0 {
                        continue;
                    }
                    let n = cl.pole_count.rhp as i64 - cl.open_loop_rhp_poles as i64;
                    unstable += usize::from(n > 0);
                    assert_eq!(curve_encirclements(&l).unwrap(), Some(n), "k={k} M={m}");
                }
            }
        }
        assert!(unstable > 0, "no unstable loop was checked");
    }
}
