//! What each report plot shows, computed from the comparison, the loops and
//! the nonlinear runs: Bode, closed-loop steps, Nyquist with the forbidden
//! regions of the specification, pole-zero map, nonlinear arm.

use crate::arm::ArmRun;
use crate::compare::{Comparison, LoopSummary};
use crate::figure::{model_color, Axis, Dash, Figure, Item, LegendAt, Panel, Shape, BLACK, GREY, RED};
use plant::freqresp::{self, auto_grid};
use plant::timeresp;
use plant::{PlantError, TransferFunction};

/// The transfer functions of one model: plant `G` and loop `L = C·G`.
#[derive(Debug, Clone)]
pub struct ModelLoops {
    /// Model label.
    pub label: String,
    /// The plant.
    pub g: TransferFunction,
    /// The compensated loop.
    pub l: TransferFunction,
}

const THIN: u32 = 1;
const BOLD: u32 = 2;

fn line(
    label: Option<String>,
    points: Vec<(f64, f64)>,
    color: crate::figure::Rgb,
    dash: Dash,
    width: u32,
) -> Item {
    Item::Line { label, points, color, dash, width }
}

/// Before-curve colour: grey for one model, the model colour otherwise.
fn before_color(i: usize, n: usize) -> crate::figure::Rgb {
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

/// Phase of the nearest −180° + k·360° line to `phase_deg`.
fn nearest_critical_phase(phase_deg: f64) -> f64 {
    -180.0 + 360.0 * ((phase_deg + 180.0) / 360.0).round()
}

/// Bode magnitude and phase of the plant (before) and of C·G (after), with
/// the headline GM and PM of each compensated loop marked.
pub fn bode(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let mut mag_items = Vec::new();
    let mut ph_items = Vec::new();
    let (mut wlo, mut whi) = (f64::INFINITY, 0.0f64);
    let mut all_mag = Vec::new();
    let mut all_ph = Vec::new();
    let mut curves = Vec::new();
    for (i, ml) in loops.iter().enumerate() {
        for (which, tf) in [(0, &ml.g), (1, &ml.l)] {
            let w = auto_grid(tf, 80)?;
            let b = freqresp::bode(tf, &w)?;
            wlo = wlo.min(w[0]);
            whi = whi.max(*w.last().unwrap());
            all_mag.extend(b.magnitude_db.iter().cloned());
            all_ph.extend(b.phase_deg.iter().cloned());
            curves.push((i, which, b));
        }
    }
    // Resonance peaks of undamped modes go to +∞ dB: show the body of the curves.
    let finite_max = all_mag.iter().cloned().filter(|v| v.is_finite()).fold(f64::MIN, f64::max);
    let top = (quantile(&all_mag, 0.99) + 15.0).min(finite_max + 5.0).min(100.0);
    let bottom = quantile(&all_mag, 0.01) - 10.0;
    let (top, bottom) = ((top / 20.0).ceil() * 20.0, (bottom / 20.0).floor() * 20.0);
    let (plo, phi) = finite_range(all_ph.iter(), 0.05);
    let (plo, phi) = ((plo / 90.0).floor() * 90.0, (phi / 90.0).ceil() * 90.0);
    let xa = |_: ()| Axis::log("frequency ω (rad/s)", wlo, whi);

    mag_items.push(line(None, vec![(wlo, 0.0), (whi, 0.0)], BLACK, Dash::Solid, THIN));
    let mut k = ((plo + 180.0) / 360.0).floor() as i64;
    while -180.0 + 360.0 * k as f64 <= phi {
        let p = -180.0 + 360.0 * k as f64;
        if p >= plo {
            ph_items.push(line(None, vec![(wlo, p), (whi, p)], BLACK, Dash::Dotted, THIN));
        }
        k += 1;
    }
    for (i, which, b) in &curves {
        let color = if *which == 0 { before_color(*i, n) } else { model_color(*i) };
        let label = match (n, which) {
            (1, 0) => Some(format!("before: plant G ({})", loops[*i].label)),
            (1, _) => Some("after: loop C·G".to_string()),
            (_, 0) => None,
            (_, _) => Some(format!("{} (C·G)", loops[*i].label)),
        };
        let (dash, width) = if *which == 0 { (Dash::Dashed, THIN) } else { (Dash::Solid, BOLD) };
        let mag: Vec<(f64, f64)> = b.freq_rad_s.iter().cloned().zip(b.magnitude_db.iter().cloned()).collect();
        let ph: Vec<(f64, f64)> = b.freq_rad_s.iter().cloned().zip(b.phase_deg.iter().cloned()).collect();
        mag_items.push(line(label.clone(), mag, color, dash, width));
        ph_items.push(line(label, ph, color, dash, width));
    }
    if n > 1 {
        mag_items.push(line(Some("plant G alone (dashed)".into()), vec![], GREY, Dash::Dashed, THIN));
    }
    // Margin markers of the compensated loops.
    let mut gm_pts = Vec::new();
    let mut pm_pts = Vec::new();
    for (i, (ml, mc)) in loops.iter().zip(&cmp.models).enumerate() {
        let a = &mc.after;
        if let (Some(gm), Some(w)) = (a.gain_margin_db, a.gain_margin_freq_rad_s) {
            if gm.is_finite() && w > 0.0 {
                let m = 20.0 * ml.l.freq_response(w).norm().log10();
                mag_items.push(line(None, vec![(w, m), (w, 0.0)], model_color(i), Dash::Solid, BOLD + 1));
                gm_pts.push((w, m));
                if n <= 2 {
                    mag_items.push(Item::Text {
                        at: (w * 1.15, 0.5 * m),
                        text: format!("GM {} dB at {} rad/s", fmt(gm, 3), fmt(w, 3)),
                        color: model_color(i),
                    });
                }
            }
        }
        if let (Some(pm), Some(w)) = (a.phase_margin_deg, a.phase_margin_freq_rad_s) {
            let ph = freqresp::unwrapped_phase_deg(&ml.l, &[w])[0];
            let r = nearest_critical_phase(ph);
            ph_items.push(line(None, vec![(w, r), (w, ph)], model_color(i), Dash::Solid, BOLD + 1));
            pm_pts.push((w, ph));
            if n <= 2 {
                ph_items.push(Item::Text {
                    at: (w * 1.15, 0.5 * (r + ph)),
                    text: format!("PM {}° at {} rad/s", fmt(pm, 3), fmt(w, 3)),
                    color: model_color(i),
                });
            }
        }
    }
    mag_items.push(Item::Points {
        label: Some("gain margin (phase crossover)".into()),
        points: gm_pts,
        color: BLACK,
        shape: Shape::Dot,
        size: 4,
    });
    ph_items.push(Item::Points {
        label: Some("phase margin (gain crossover)".into()),
        points: pm_pts,
        color: BLACK,
        shape: Shape::Dot,
        size: 4,
    });
    Ok(Figure {
        name: "bode".into(),
        title: "Bode diagram: plant alone (before) vs compensated loop C·G (after)".into(),
        caption: "Magnitude and continuously unwrapped phase. Dashed: the plant G alone (the loop before compensation); \
                  solid: the loop C·G. Vertical bars mark the headline gain margin (from |L| to 0 dB at the phase \
                  crossover) and phase margin (from ∠L to the −180° line at the gain crossover) of the compensated loop. \
                  Magnitude peaks of undamped modes are infinite and cut at the top of the plot."
            .into(),
        width: 1200,
        height: 900,
        rows: 2,
        cols: 1,
        panels: vec![
            Panel {
                title: "magnitude".into(),
                x: xa(()),
                y: Axis::linear("magnitude |L(jω)| (dB)", bottom, top),
                items: mag_items,
                legend: Some(LegendAt::LowerLeft),
            },
            Panel {
                title: "phase".into(),
                x: xa(()),
                y: Axis::linear("phase ∠L(jω) (degrees)", plo, phi),
                items: ph_items,
                legend: Some(LegendAt::LowerLeft),
            },
        ],
    })
}

/// Time span for the time-domain plots: 1.5 × the slowest compensated
/// settling time, within [1 s, 60 s]; 10 s when none settles.
pub fn horizon_s(cmp: &Comparison) -> f64 {
    let ts: Vec<f64> = cmp.models.iter().filter_map(|m| m.after.settling_time_s).collect();
    if ts.is_empty() {
        return 10.0;
    }
    (1.5 * ts.iter().cloned().fold(0.0, f64::max)).clamp(1.0, 60.0)
}

/// Closed-loop unit-step responses, one panel per model: plant alone under
/// unity feedback vs the compensated loop.
pub fn step(cmp: &Comparison, loops: &[ModelLoops], horizon: f64) -> Result<Figure, PlantError> {
    let n = loops.len();
    let cols = n.clamp(1, 3);
    let rows = n.div_ceil(cols);
    let mut panels = Vec::new();
    for (i, (ml, mc)) in loops.iter().zip(&cmp.models).enumerate() {
        let tb = ml.g.unity_feedback()?;
        let ta = ml.l.unity_feedback()?;
        let rb = timeresp::step_response(&tb, Some(horizon), Some(4000))?;
        let ra = timeresp::step_response(&ta, Some(horizon), Some(2000))?;
        let (mut lo, mut hi) =
            finite_range(rb.output.iter().chain(&ra.output).chain([0.0, 1.0].iter()), 0.06);
        lo = lo.min(-0.05);
        hi = hi.max(1.1);
        let pts =
            |r: &timeresp::TimeResponse| r.time_s.iter().cloned().zip(r.output.iter().cloned()).collect();
        let mut items = vec![line(
            Some("reference r = 1 rad".into()),
            vec![(0.0, 1.0), (horizon, 1.0)],
            BLACK,
            Dash::Dotted,
            THIN,
        )];
        if let Some(yf) = mc.after.final_value {
            for b in [0.98, 1.02] {
                items.push(line(
                    None,
                    vec![(0.0, b * yf), (horizon, b * yf)],
                    model_color(i),
                    Dash::Dotted,
                    THIN,
                ));
            }
        }
        items.push(line(
            Some(format!("before: G alone, unity feedback ({})", stability_word(&mc.before))),
            pts(&rb),
            GREY,
            Dash::Solid,
            THIN,
        ));
        items.push(line(
            Some(format!("after: with C ({}, ts = {})", stability_word(&mc.after), settle_text(&mc.after))),
            pts(&ra),
            model_color(i),
            Dash::Solid,
            BOLD,
        ));
        panels.push(Panel {
            title: format!("closed-loop step, {}", ml.label),
            x: Axis::linear("time t (s)", 0.0, horizon),
            y: Axis::linear("link angle qa (rad)", lo, hi),
            items,
            legend: Some(LegendAt::LowerRight),
        });
    }
    let (w, h) = if n == 1 { (1200, 700) } else { (1500, 420 * rows as u32 + 60) };
    Ok(Figure {
        name: "step".into(),
        title: "Closed-loop step response, 1 rad reference: before vs after".into(),
        caption: "Link angle for a unit step of the reference under negative unity feedback. Grey: the plant alone \
                  (for the paper's arm it never settles: the closed loop has undamped poles). Coloured: with the \
                  compensator; dotted lines are the 2 % settling band."
            .into(),
        width: w,
        height: h,
        rows,
        cols,
        panels,
    })
}

fn stability_word(s: &LoopSummary) -> String {
    s.stability.to_string()
}

fn settle_text(s: &LoopSummary) -> String {
    match s.settling_time_s {
        Some(t) => format!("{} s", fmt(t, 3)),
        None => "∞".into(),
    }
}

/// L(jω) on a dense grid for ω > 0, with NaN inserted where the curve passes
/// through infinity (a pole of L on the jω axis) so it is not drawn across.
fn nyquist_points(l: &TransferFunction) -> Result<Vec<(f64, f64)>, PlantError> {
    let w = auto_grid(l, 300)?;
    let ny = freqresp::nyquist(l, &w)?;
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(w.len() + 8);
    for (re, im) in ny.re.iter().cloned().zip(ny.im.iter().cloned()) {
        if let Some(&(pr, pi)) = out.last() {
            let (a, b) = (pr.hypot(pi), re.hypot(im));
            let d = (re - pr).hypot(im - pi);
            if a.max(b) > 100.0 && d > a.max(b) {
                out.push((f64::NAN, f64::NAN));
            }
        }
        out.push((re, im));
    }
    Ok(out)
}

/// Nyquist plots (overview and near −1) with the unit circle, the critical
/// point and the regions the specification forbids.
pub fn nyquist(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let g_req = cmp.required_gain_margin_db;
    let p_req = cmp.required_phase_margin_deg;
    let outer = 10f64.powf(g_req / 20.0);
    let inner = 1.0 / outer;
    let mut common = Vec::new();
    // PM sector: the unit-circle arc within ±p of −1, shaded to the origin.
    if p_req > 0.0 {
        let mut sector = vec![(0.0, 0.0)];
        let steps = 60;
        for j in 0..=steps {
            let a = (180.0 - p_req + 2.0 * p_req * j as f64 / steps as f64).to_radians();
            sector.push((a.cos(), a.sin()));
        }
        let arc: Vec<(f64, f64)> = sector[1..].to_vec();
        common.push(Item::Area {
            label: Some(format!("forbidden: |PM| < {}°", fmt(p_req, 3))),
            points: sector,
            color: RED,
            opacity: 0.12,
        });
        common.push(line(None, arc, RED, Dash::Solid, 4));
    }
    if g_req > 0.0 {
        common.push(line(
            Some(format!("forbidden: |GM| < {} dB (−{} … −{})", fmt(g_req, 3), fmt(outer, 3), fmt(inner, 3))),
            vec![(-outer, 0.0), (-inner, 0.0)],
            RED,
            Dash::Solid,
            4,
        ));
    }
    let circle: Vec<(f64, f64)> =
        (0..=240).map(|j| j as f64 * std::f64::consts::TAU / 240.0).map(|a| (a.cos(), a.sin())).collect();
    common.push(line(Some("unit circle".into()), circle, GREY, Dash::Dotted, THIN));
    let mut curves = Vec::new();
    for (i, ml) in loops.iter().enumerate() {
        let before = nyquist_points(&ml.g)?;
        let after = nyquist_points(&ml.l)?;
        let mirror: Vec<(f64, f64)> = after.iter().map(|&(x, y)| (x, -y)).collect();
        let (lb, la) = if n == 1 {
            (Some(format!("before: G ({})", ml.label)), Some("after: C·G, ω > 0".to_string()))
        } else {
            (None, Some(format!("{} (C·G)", ml.label)))
        };
        curves.push(line(lb, before, before_color(i, n), Dash::Dashed, THIN));
        curves.push(line(la, after, model_color(i), Dash::Solid, BOLD));
        curves.push(line(
            if n == 1 { Some("after: ω < 0 (mirror)".into()) } else { None },
            mirror,
            model_color(i),
            Dash::Dotted,
            THIN,
        ));
    }
    if n > 1 {
        curves.push(line(Some("plant G alone (dashed)".into()), vec![], GREY, Dash::Dashed, THIN));
    }
    let critical = Item::Points {
        label: Some("critical point −1".into()),
        points: vec![(-1.0, 0.0)],
        color: RED,
        shape: Shape::Cross,
        size: 7,
    };
    let mk = |title: &str, x: (f64, f64), y: (f64, f64), legend: Option<LegendAt>| {
        let mut items = common.clone();
        items.push(line(None, vec![(x.0, 0.0), (x.1, 0.0)], BLACK, Dash::Solid, THIN));
        items.push(line(None, vec![(0.0, y.0), (0.0, y.1)], BLACK, Dash::Solid, THIN));
        items.extend(curves.iter().cloned());
        items.push(critical.clone());
        Panel {
            title: title.into(),
            x: Axis::linear("real part Re L(jω) (dimensionless)", x.0, x.1),
            y: Axis::linear("imaginary part Im L(jω) (dimensionless)", y.0, y.1),
            items,
            legend,
        }
    };
    let r = outer.max(3.0);
    Ok(Figure {
        name: "nyquist".into(),
        title: "Nyquist diagram with the regions the specification forbids".into(),
        caption: format!(
            "L(jω) for ω > 0 (solid) and its mirror image for ω < 0 (dotted); dashed: the plant alone. Red: the \
             regions the specification GM ≥ {} dB, PM ≥ {}° forbids — the segment of the negative real axis \
             from −{} to −{} (a phase crossover there has |GM| below {} dB) and the arc of the unit circle \
             within ±{}° of −1 (a gain crossover there has |PM| below {}°). Left: overview; right: near −1. \
             Curves through infinity (poles of L on the jω axis) leave the frame.",
            fmt(g_req, 3),
            fmt(p_req, 3),
            fmt(outer, 3),
            fmt(inner, 3),
            fmt(g_req, 3),
            fmt(p_req, 3),
            fmt(p_req, 3)
        ),
        width: 1500,
        height: 800,
        rows: 1,
        cols: 2,
        panels: vec![
            mk("overview", (-1.3 * r, 0.5 * r), (-0.95 * r, 0.95 * r), None),
            mk("near the critical point −1", (-2.4, 1.2), (-1.9, 1.9), Some(LegendAt::UpperRight)),
        ],
    })
}

/// Pole-zero map of the compensated loop: open-loop poles and zeros of C·G
/// and closed-loop poles, full view and zoom near the origin.
pub fn pole_zero(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let mut items = Vec::new();
    let mut all: Vec<(f64, f64)> = Vec::new();
    let mut ol_p = Vec::new();
    let mut ol_z = Vec::new();
    for ml in loops {
        for p in ml.l.poles()? {
            ol_p.push((p.re, p.im));
        }
        for z in ml.l.zeros()? {
            ol_z.push((z.re, z.im));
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
    for (i, mc) in cmp.models.iter().enumerate() {
        let pts: Vec<(f64, f64)> = mc.after.closed_loop_poles.iter().map(|p| (p.re, p.im)).collect();
        all.extend(pts.iter());
        let label = if n == 1 {
            "closed-loop poles (●)".to_string()
        } else {
            format!("{} closed loop (●)", mc.label)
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
    let slow = cmp
        .models
        .iter()
        .filter_map(|m| m.flexible_modes.first().map(|f| f.freq_rad_s))
        .fold(f64::INFINITY, f64::min);
    let r = if slow.is_finite() { 2.5 * slow } else { 0.25 * im_hi.max(span) };
    let mk = |title: &str, x: (f64, f64), y: (f64, f64), legend| {
        let mut it = vec![
            line(None, vec![(0.0, y.0), (0.0, y.1)], BLACK, Dash::Dashed, THIN),
            line(None, vec![(x.0, 0.0), (x.1, 0.0)], GREY, Dash::Solid, THIN),
        ];
        it.extend(items.iter().cloned());
        Panel {
            title: title.into(),
            x: Axis::linear("real part Re s (1/s)", x.0, x.1),
            y: Axis::linear("imaginary part Im s (rad/s)", y.0, y.1),
            items: it,
            legend,
        }
    };
    Ok(Figure {
        name: "pole_zero".into(),
        title: "Pole-zero map: open loop C·G and closed loop".into(),
        caption: "× open-loop poles and ○ zeros of the loop C·G; ● closed-loop poles (roots of Dc·Dg + Nc·Ng, \
                  no cancellation). Dashed: the imaginary axis. Left: every root; right: zoom near the origin, \
                  where the flexible modes and the dominant closed-loop poles are."
            .into(),
        width: 1500,
        height: 760,
        rows: 1,
        cols: 2,
        panels: vec![
            mk("all roots", full_x, full_y, Some(LegendAt::UpperLeft)),
            mk("near the origin", (-1.3 * r, 0.3 * r), (-r, r), None),
        ],
    })
}

/// The nonlinear arm beside the linear prediction: link angle and motor torque.
pub fn nonlinear(runs: &[ArmRun], horizon: f64) -> Figure {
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
    for (i, r) in runs.iter().enumerate() {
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
        let (l_nl, l_lin) = if n == 1 {
            (
                Some(format!(
                    "nonlinear arm (sin qa, {})",
                    match r.torque_limit_nm {
                        Some(t) => format!("|τ| ≤ {} N·m", fmt(t, 3)),
                        None => "no torque limit".into(),
                    }
                )),
                Some("linear prediction".to_string()),
            )
        } else {
            (Some(format!("{} nonlinear", r.label)), None)
        };
        if let Some(tr) = &r.nonlinear {
            let q: Vec<(f64, f64)> =
                tr.time_s.iter().cloned().zip(tr.link_angle_rad.iter().cloned()).collect();
            let t: Vec<(f64, f64)> = tr.time_s.iter().cloned().zip(tr.torque_nm.iter().cloned()).collect();
            qa_vals.extend(tr.link_angle_rad.iter());
            tau_vals.extend(tr.torque_nm.iter());
            qa.push(line(l_nl.clone(), q, c, Dash::Solid, BOLD));
            tau.push(line(l_nl, t, c, Dash::Solid, BOLD));
        }
        qa.push(line(l_lin.clone(), lin_q, c, Dash::Dashed, THIN + 1));
        tau.push(line(l_lin, lin_t, c, Dash::Dashed, THIN + 1));
        if let Some(t) = r.torque_limit_nm {
            limits.push(t);
        }
    }
    if n > 1 {
        qa.push(line(Some("linear prediction (dashed)".into()), vec![], GREY, Dash::Dashed, THIN + 1));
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
            "Reference step of {} rad. Solid: the nonlinear arm (gravity term M·g·l·sin qa, motor torque clipped \
             at the limit, no anti-windup), integrated by Dormand–Prince 5(4). Dashed: the linear prediction — \
             the step response of T = L/(1+L) for the link angle and of C·S = C/(1+L) for the motor torque, \
             scaled by the step.",
            fmt(step, 3)
        ),
        width: 1200,
        height: 950,
        rows: 2,
        cols: 1,
        panels: vec![
            Panel {
                title: "link angle".into(),
                x: Axis::linear("time t (s)", 0.0, horizon),
                y: Axis::linear("link angle qa (rad)", qlo, qhi),
                items: qa,
                legend: Some(LegendAt::LowerRight),
            },
            Panel {
                title: "motor torque".into(),
                x: Axis::linear("time t (s)", 0.0, horizon),
                y: Axis::linear("motor torque τ (N·m)", tlo, thi),
                items: tau,
                legend: Some(LegendAt::UpperRight),
            },
        ],
    }
}
