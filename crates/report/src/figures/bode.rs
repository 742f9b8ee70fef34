//! Bode plot: magnitude and the continuous (branch) phase of every shown
//! loop, crossovers and margins marked.

use super::*;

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
