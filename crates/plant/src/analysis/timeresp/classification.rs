//! Pole classification (parent module docs): where the poles lie and what
//! that means for the step response, with the formatting of poles and
//! frequencies in the reasons given.

use super::REPEAT_TOL;
use num_complex::Complex64;

/// Where the poles lie, and what that means for the step response.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Regime {
    /// All poles strictly in the left half-plane.
    Stable,
    /// Simple non-zero poles on the jω axis (frequencies ω > 0, one per pair,
    /// ascending), the others stable.
    Marginal { undamped_w: Vec<f64> },
    /// Right half-plane poles, repeated axis poles or a pole at s = 0: the step
    /// response grows without bound.
    Growing { reason: String },
}

/// True when `p` is on the imaginary axis: `|Re p| ≤ AXIS_TOL·max(|p|, floor)`
/// with `floor` from [`crate::analysis::stability::axis_floor_rad_s`] of the pole set
/// (relative to the system's own scale: a stable pole at −1e-9 rad/s of a
/// first-order lag is a slow pole, not an integrator).
pub(super) fn on_axis(p: Complex64, floor: f64) -> bool {
    crate::analysis::stability::is_on_axis(p, floor)
}

/// A pole at the origin: on the axis and within the floor of it.
pub(super) fn at_origin(p: Complex64, floor: f64) -> bool {
    p.norm() <= floor && on_axis(p, floor)
}

pub(super) fn classify_poles(poles: &[Complex64]) -> Regime {
    let floor = crate::analysis::stability::axis_floor_rad_s(poles);
    let rhp: Vec<Complex64> = poles.iter().copied().filter(|p| p.re > 0.0 && !on_axis(*p, floor)).collect();
    let origin = poles.iter().filter(|p| at_origin(**p, floor)).count();
    let mut axis_w: Vec<f64> = poles
        .iter()
        .filter(|p| on_axis(**p, floor) && !at_origin(**p, floor) && p.im > 0.0)
        .map(|p| p.im)
        .collect();
    axis_w.sort_by(f64::total_cmp);
    let repeated: Vec<f64> = axis_w
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() <= REPEAT_TOL * w[1].max(1.0))
        .map(|w| w[0])
        .collect();
    let mut reasons = Vec::new();
    if !rhp.is_empty() {
        let list: Vec<String> = rhp.iter().filter(|p| p.im >= 0.0).map(|p| format_pole(*p)).collect();
        reasons.push(format!("unstable poles at s = {} (response grows without bound)", list.join(", ")));
    }
    if !repeated.is_empty() {
        let list: Vec<String> = repeated.iter().map(|w| format!("±j{}", fmt_sig(*w, 5))).collect();
        reasons.push(format!(
            "repeated undamped poles at {} rad/s (response grows without bound)",
            list.join(", ")
        ));
    }
    match origin {
        0 => {}
        1 => reasons.push("response grows without bound (pole at s = 0)".to_string()),
        m => reasons.push(format!("response grows without bound (pole of multiplicity {m} at s = 0)")),
    }
    if !reasons.is_empty() {
        Regime::Growing { reason: reasons.join("; ") }
    } else if !axis_w.is_empty() {
        Regime::Marginal { undamped_w: axis_w }
    } else {
        Regime::Stable
    }
}

pub(super) fn undamped_reason(w: &[f64]) -> String {
    let list: Vec<String> = w.iter().map(|w| format!("±j{}", fmt_sig(*w, 5))).collect();
    format!("undamped modes at {} rad/s", list.join(", "))
}

/// `x` with `sig` significant digits, trailing zeros removed.
fn fmt_sig(x: f64, sig: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        // Scientific notation: never hundreds of digits for a huge or tiny value.
        let s = format!("{x:.prec$e}", prec = sig.saturating_sub(1));
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        return format!("{m}e{e}");
    }
    let decimals = (sig as i32 - 1 - mag).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A pole as `a`, `±jb` or `a ± jb` (the conjugate implied).
pub(super) fn format_pole(p: Complex64) -> String {
    if p.im == 0.0 {
        fmt_sig(p.re, 5)
    } else {
        format!("{} ± j{}", fmt_sig(p.re, 5), fmt_sig(p.im.abs(), 5))
    }
}
