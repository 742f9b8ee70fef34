//! The loop of a controller on several measured signals, channel by
//! channel: for the least robust model shown, the Bode magnitude and phase
//! of the loop broken at the plant input, `L = Σᵢ Cᵢ·Gᵢ`, beside each
//! channel's own loop `Cᵢ·Gᵢ` (for the arm `C_link·G_link`, the link angle's,
//! and `C_motor·G_motor`, the motor encoder's, collocated with the torque).

use super::*;

/// The channel figure (None for a controller on one signal).
pub fn channels(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Option<Figure>, PlantError> {
    let order = worst_last(cmp, loops);
    let Some(ml) = order.last().map(|&i| &loops[i]).filter(|ml| !ml.channels.is_empty()) else {
        return Ok(None);
    };
    let mut curves: Vec<(String, &TransferFunction, Rgb, Dash, u32)> =
        vec![(format!("L = Σ Cᵢ·Gᵢ at the plant input ({})", ml.label), &ml.l, BLACK, Dash::Solid, BOLD)];
    for (j, (name, t)) in ml.channels.iter().enumerate() {
        let dash = if j == 0 { Dash::Dashed } else { Dash::Dotted };
        curves.push((format!("channel {name}"), t, model_color(j + 1), dash, BOLD));
    }
    let (mut wlo, mut whi) = (f64::INFINITY, 0.0f64);
    let mut drawn = Vec::new();
    for (label, tf, color, dash, width) in &curves {
        let w = auto_grid(tf, 80)?;
        let mag = plant::bode(tf, &w)?.magnitude_db;
        // Continuous in ω, shifted by whole turns so that it starts in
        // (−270°, 90°]: a sum of channels can have right-half-plane zeros,
        // which put the low-frequency branch a turn away.
        let mut ph = branch_phase_deg(tf, &w)?;
        let turns = ((ph[0] - 90.0) / 360.0).ceil();
        ph.iter_mut().for_each(|p| *p -= 360.0 * turns);
        wlo = wlo.min(w[0]);
        whi = whi.max(*w.last().unwrap_or(&1.0));
        drawn.push((label.clone(), w, mag, ph, *color, *dash, *width));
    }
    let all_mag: Vec<f64> = drawn.iter().flat_map(|d| d.2.iter().cloned()).collect();
    let all_ph: Vec<f64> = drawn.iter().flat_map(|d| d.3.iter().cloned()).collect();
    let top = ((quantile(&all_mag, 0.97) + 10.0).clamp(20.0, 80.0) / 20.0).ceil() * 20.0;
    let bottom = ((quantile(&all_mag, 0.03) - 10.0).clamp(-120.0, -20.0) / 20.0).floor() * 20.0;
    let (plo, phi) = finite_range(all_ph.iter(), 0.04);
    let (plo, phi) = ((plo / 90.0).floor() * 90.0, (phi / 90.0).ceil() * 90.0);
    let mut mag_items = vec![line(None, vec![(wlo, 0.0), (whi, 0.0)], GREY, Dash::Solid, THIN)];
    let mut ph_items = Vec::new();
    for (label, w, mag, ph, color, dash, width) in drawn {
        mag_items.push(line(Some(label), w.iter().cloned().zip(mag).collect(), color, dash, width));
        ph_items.push(line(None, w.iter().cloned().zip(ph).collect(), color, dash, width));
    }
    let xa = || Axis::log("frequency ω (rad/s)", wlo, whi);
    Ok(Some(Figure {
        name: "channels".into(),
        title: format!("The loop at the plant input and its channels ({})", ml.label),
        caption: "For the least robust model shown: the loop broken at the plant input, L = Σ Cᵢ·Gᵢ (bold), \
                  whose margins the requirements bound, beside each channel's own loop Cᵢ·Gᵢ (the link angle's \
                  dashed, the motor angle's dotted). Where the motor channel dominates, the loop is collocated \
                  (its phase stays above −180° through the joint mode, which it damps); the link channel \
                  carries the low frequencies (integral action, the reference). Phases continuous in ω, each \
                  started within (−270°, 90°] at low frequency; peaks of undamped plant modes are cut at the top."
            .into(),
        width: 1500,
        height: 950,
        rows: 2,
        cols: 1,
        panels: vec![
            Panel {
                title: "magnitude".into(),
                x: xa(),
                y: Axis::linear("magnitude (dB)", bottom, top),
                items: mag_items,
                legend: Some(LegendAt::Right),
            },
            Panel {
                title: "phase".into(),
                x: xa(),
                y: Axis::linear("phase (degrees)", plo, phi),
                items: ph_items,
                legend: Some(LegendAt::Right),
            },
        ],
    }))
}
