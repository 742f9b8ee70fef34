//! Output formats. Each renderer formats an [`ExportModel`](crate::ExportModel)
//! and computes nothing of its own.
//!
//! Numbers meant to be read back by a program are written as the shortest
//! decimal that round-trips to the same binary64 value (Rust `{:?}`), i.e. the
//! exact value `%.17g` would give, in a syntax valid in JSON, MATLAB, Python and C.

pub mod c;
pub mod c_fixed;
pub mod c_law;
pub mod cmsis;
pub mod json;
pub mod matlab;
pub mod moves;
pub mod python;
pub mod rust;
pub mod rust_fixed;
pub mod text;

use num_complex::Complex64;

/// A number at full precision, valid as a MATLAB, Python or C literal.
pub fn lit(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "Inf".into()
        } else {
            "-Inf".into()
        }
    } else {
        format!("{v:?}")
    }
}

/// A list of full-precision literals separated by `sep`.
pub fn lits(v: &[f64], sep: &str) -> String {
    v.iter().map(|&x| lit(x)).collect::<Vec<_>>().join(sep)
}

/// A complex number for humans, 6 significant digits.
pub fn fmt_complex(z: Complex64) -> String {
    use plant::fmt_g;
    if z.im == 0.0 {
        fmt_g(z.re)
    } else {
        format!("{} {} {}j", fmt_g(z.re), if z.im < 0.0 { "-" } else { "+" }, fmt_g(z.im.abs()))
    }
}

/// The step-response horizon used by script fallbacks: 1.5 × the longest
/// flexloop step horizon over the models' closed loops (10 s if none).
pub(crate) fn step_horizon_s(m: &crate::ExportModel) -> f64 {
    let h = m.models.iter().filter_map(|x| x.step.as_ref()).map(|s| s.horizon_s).fold(0.0, f64::max);
    if h > 0.0 && h.is_finite() {
        1.5 * h
    } else {
        10.0
    }
}

/// Which requirements of the design a loop's margins fail, one phrase each
/// (empty when it meets them): closed loop asymptotically stable (not
/// marginal), every phase crossover at least `gm_db` from 0 dB, every gain
/// crossover with |PM| ≥ `pm_deg`.
pub fn spec_failures(m: &plant::Margins, gm_db: f64, pm_deg: f64) -> Vec<String> {
    use plant::fmt_g;
    let mut out = Vec::new();
    if m.closed_loop_stability != plant::Stability::Stable || m.marginal {
        out.push(format!(
            "closed loop {}{}",
            m.closed_loop_stability,
            if m.marginal { " (marginal)" } else { "" }
        ));
    }
    for c in &m.phase_crossovers {
        if c.gain_margin_db.abs() < gm_db {
            out.push(format!(
                "GM {} dB at {} rad/s < {} dB",
                fmt_g(c.gain_margin_db),
                fmt_g(c.freq_rad_s),
                fmt_g(gm_db)
            ));
        }
    }
    for c in &m.gain_crossovers {
        if c.phase_margin_deg.abs() < pm_deg {
            out.push(format!(
                "|PM| {}° at {} rad/s < {}°",
                fmt_g(c.phase_margin_deg.abs()),
                fmt_g(c.freq_rad_s),
                fmt_g(pm_deg)
            ));
        }
    }
    out
}

/// "meets GM ≥ 20 dB, PM ≥ 40°" or "FAILS the specification: …" for a loop.
pub fn spec_verdict(m: &plant::Margins, gm_db: f64, pm_deg: f64) -> String {
    use plant::fmt_g;
    let f = spec_failures(m, gm_db, pm_deg);
    if f.is_empty() {
        format!("meets GM ≥ {} dB, PM ≥ {}°", fmt_g(gm_db), fmt_g(pm_deg))
    } else {
        format!("FAILS the specification: {}", f.join("; "))
    }
}

/// The law as implemented with the integral action shared
/// ([`crate::realization`]): `u = K/s·(r − qa) + R_r·r − R_link·qa − C_motor·qm`.
pub(crate) fn realized_law(m: &crate::ExportModel) -> String {
    let y = m.channel(crate::ChannelRole::Link).map_or("qa", |c| c.input);
    let mut t = format!("u = K/s·(r − {y}) + R_r·r − R_link·{y}");
    if m.channel(crate::ChannelRole::Motor).is_some() {
        t.push_str(" − C_motor·qm");
    }
    t
}

/// A cascade of sections as one `(num, den)` in descending powers of z
/// (both of the same degree, `den` monic).
pub(crate) fn sos_polys(sos: &crate::sos::Sos) -> (Vec<f64>, Vec<f64>) {
    let mut num = plant::Poly::constant(1.0);
    let mut den = plant::Poly::constant(1.0);
    for sec in &sos.sections {
        num = num.mul(&plant::Poly::from_slice(&sec.b));
        den = den.mul(&plant::Poly::from_slice(&sec.a));
    }
    let n = sos.sections.len() * 2 + 1;
    let pad = |p: &plant::Poly| {
        let c = p.coeffs();
        let mut v = vec![0.0; n.saturating_sub(c.len())];
        v.extend_from_slice(c);
        v
    };
    let (mut num, mut den) = (pad(&num), pad(&den));
    // Common factors z (a section's a2 = b2 = 0) cancel.
    while num.len() > 1 && num.last() == Some(&0.0) && den.last() == Some(&0.0) {
        num.pop();
        den.pop();
    }
    (num, den)
}
