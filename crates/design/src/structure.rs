//! Compensator structures: maps from a box-bounded parameter vector to a proper
//! transfer function `C(s)`, so the optimizer can search any structure through
//! the [`Structure`] trait without knowing which one it is.
//!
//! Public items: [`Structure`] (the trait), [`ParamSpec`] (one parameter, its
//! unit and bounds), [`Scale`] (the plant's frequency and gain scale that places
//! the bounds), [`StructureError`], [`structure_from_name`] (parses `"pid2"`,
//! `"pid2+notch"`, …), [`available_structures`] and [`Series`] (the product of
//! any structures).
//!
//! Conventions: coefficients in descending powers of s (BRIEF §3); every
//! transfer function returned here has a **monic denominator** (leading
//! coefficient 1), so coefficients can be compared across structures.
//!
//! Bounds, for a plant scale `W = Scale::w_ref_rad_s`, `K = Scale::gain_ref`:
//! - frequencies (ωf, ωc, ωn, …): `[W/100, 100·W]`, log-scaled;
//! - gains (Kp, K): `K·[1e-3, 1e3]`, log-scaled (positive: a plant with a
//!   negative gain sign is expected to be handled by flipping the plant);
//! - integral gain Ki: `K·W·[1e-4, 1e2]`, derivative gain Kd: `(K/W)·[1e-3, 1e3]`;
//! - times: Ti `[0.01/W, 1000/W]`, Td `[0.001/W, 100/W]`, Tf `[0.01/W, 100/W]`;
//! - damping ratios: `[0.05, 2]`, linear;
//! - lead/lag ratios r = p/z (lead) or z/p (lag): `[1.05, 100]`, log-scaled
//!   (up to asin(99/101) ≈ 78.6° of phase per stage);
//! - notch depth ζz/ζp: `[1e-3, 0.95]`, log-scaled (so the box always gives a notch).

use plant::error::{check_finite, check_non_negative, check_positive};
use plant::{PlantError, Poly, TransferFunction};
use serde::Serialize;
use std::fmt;

/// One parameter of a structure: its name, physical unit, box bounds and
/// whether the optimizer should search it on a logarithmic scale.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Identifier, ASCII with unit suffix where it has one, e.g. `"kp"`,
    /// `"wf_rad_s"`; prefixed by the part in a series, e.g. `"notch.wn_rad_s"`.
    pub name: String,
    /// Physical unit (`"rad/s"`, `"s"`, `"1/s"`, or `""` for dimensionless /
    /// the plant's own gain units).
    pub unit: &'static str,
    /// Lower bound (inclusive).
    pub lower: f64,
    /// Upper bound (inclusive).
    pub upper: f64,
    /// Search on a log scale (the parameter is positive over decades).
    pub log_scale: bool,
}

impl ParamSpec {
    fn new(name: &str, unit: &'static str, lower: f64, upper: f64, log_scale: bool) -> ParamSpec {
        ParamSpec { name: name.to_string(), unit, lower, upper, log_scale }
    }

    /// True when `v` lies within `[lower, upper]`.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.lower && v <= self.upper
    }
}

/// The plant's characteristic frequency and gain, used to place parameter bounds
/// and the initial guess: e.g. `w_ref_rad_s = √(ω1·ω2)` for the arm's two modes and
/// `gain_ref = 1/|G(j·w_ref)|` (the gain that puts the crossover near `w_ref`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scale {
    /// Characteristic frequency of the plant, rad/s (> 0).
    pub w_ref_rad_s: f64,
    /// Compensator gain scale (> 0), e.g. `1/|G(j w_ref)|` or `1/|G(0)|`.
    pub gain_ref: f64,
}

impl Scale {
    /// A validated scale: both values finite and strictly positive.
    pub fn new(w_ref_rad_s: f64, gain_ref: f64) -> Result<Scale, StructureError> {
        let s = Scale { w_ref_rad_s, gain_ref };
        s.validate()?;
        Ok(s)
    }

    /// The scale of a plant `G`: `w_ref_rad_s` is the geometric mean of the
    /// magnitudes of its poles and zeros away from the origin (for the arm, with
    /// lightly damped modes ω1 and ω2 and no other non-zero poles or zeros, √(ω1·ω2)),
    /// and `gain_ref = 1/|G(j·w_ref)|`. Roots with magnitude below 1e-9 times the
    /// largest count as being at the origin.
    ///
    /// When `G(j·w_ref)` is infinite or zero (an undamped pole or zero exactly
    /// at w_ref: 4/(s² + 4) has w_ref = 2 rad/s), the gain is taken at the
    /// nearest of `w_ref·2^(±k/4)`, k = 1, 2, … where it is finite and non-zero.
    /// A plant with no root away from the origin, `G = K·s^m` (1/s, 1/s²), has
    /// its own scale: the frequency where |G(jω)| = 1, `|K|^(−1/m)` (1 rad/s
    /// for a pure gain), and `gain_ref = 1`.
    pub fn from_plant(g: &TransferFunction) -> Result<Scale, StructureError> {
        let mut mags: Vec<f64> = g.poles()?.iter().chain(g.zeros()?.iter()).map(|r| r.norm()).collect();
        let largest = mags.iter().fold(0.0_f64, |m, &v| m.max(v));
        mags.retain(|&v| v > 1e-9 * largest);
        if mags.is_empty() {
            // G = K·s^m: every pole and zero at the origin.
            let num = g.num().coeffs().iter().rev().find(|c| **c != 0.0).copied().unwrap_or(0.0);
            let den = g.den().coeffs().iter().rev().find(|c| **c != 0.0).copied().unwrap_or(1.0);
            let k = (num / den).abs();
            let m = g.num().coeffs().iter().rev().take_while(|c| **c == 0.0).count() as i64
                - g.den().coeffs().iter().rev().take_while(|c| **c == 0.0).count() as i64;
            let w = if m == 0 { 1.0 } else { k.powf(-1.0 / m as f64) };
            if !(w.is_finite() && w > 0.0) {
                return Err(StructureError::Plant(PlantError::Invalid {
                    field: "plant".into(),
                    message: format!(
                        "its gain {k:e} gives no usable frequency scale (|G(jω)| = 1 at ω = {w:e} rad/s)"
                    ),
                }));
            }
            return Scale::new(w, 1.0);
        }
        let w_ref = (mags.iter().map(|v| v.ln()).sum::<f64>() / mags.len() as f64).exp();
        let usable = |w: f64| {
            let m = g.freq_response(w).norm();
            (m.is_finite() && m > 0.0 && (1.0 / m).is_finite()).then_some(1.0 / m)
        };
        for k in 0..=40 {
            let f = (k as f64 / 4.0).exp2();
            for w in [w_ref * f, w_ref / f] {
                if let Some(gain_ref) = usable(w) {
                    return Scale::new(w_ref, gain_ref);
                }
            }
        }
        Err(StructureError::Plant(PlantError::Invalid {
            field: "plant".into(),
            message: format!(
                "|G(jω)| is zero or infinite at every frequency tried around {w_ref:.6e} rad/s: no gain scale"
            ),
        }))
    }

    fn validate(&self) -> Result<(), StructureError> {
        for (field, value) in [("w_ref_rad_s", self.w_ref_rad_s), ("gain_ref", self.gain_ref)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(StructureError::InvalidScale { field, value });
            }
        }
        Ok(())
    }
}

/// A compensator structure: a map from a parameter vector (box-bounded, see
/// [`Structure::params`]) to a proper transfer function `C(s)`.
///
/// The optimizer uses only this trait; new structures plug in by implementing it.
pub trait Structure: Send + Sync + fmt::Debug {
    /// Short name, e.g. `"pid2"` or `"pid2+notch"`.
    fn name(&self) -> String;

    /// The parameters in order, with bounds already scaled to the plant.
    fn params(&self) -> Vec<ParamSpec>;

    /// `C(s)` for the parameter vector `p` (same order as [`Structure::params`]):
    /// proper, descending powers of s, monic denominator. Bounds are not enforced
    /// here, only physical validity (length, finiteness, positive frequencies, …).
    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError>;

    /// The formula shown to users, e.g. `"(Kp + Ki/s + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)"`.
    fn formula(&self) -> String;

    /// True when `C` has a pole at s = 0 for every parameter value (integral action,
    /// needed for zero steady-state error to a step).
    fn has_integrator(&self) -> bool;

    /// A physically sensible starting point, inside the bounds.
    fn initial_guess(&self) -> Vec<f64>;

    /// Values for reports and export: `(symbol, value, unit)`, the parameters and
    /// useful derived quantities (e.g. a lead's zero, pole and phase). Empty when
    /// `p` has the wrong length.
    fn describe(&self, p: &[f64]) -> Vec<(String, f64, &'static str)>;

    /// Number of parameters.
    fn n_params(&self) -> usize {
        self.params().len()
    }

    /// True when `p` has the right length and every entry lies within its bounds.
    fn in_bounds(&self, p: &[f64]) -> bool {
        let specs = self.params();
        specs.len() == p.len() && specs.iter().zip(p).all(|(s, &v)| s.contains(v))
    }
}

/// The unit of a compensator parameter as shown: for the flexible-joint arm
/// the controller maps link angle (rad) to motor torque (N·m), so a gain (a
/// name starting with K) carries N·m/rad times its stored unit (Kp N·m/rad,
/// Ki N·m/(rad·s), Kd N·m·s/rad); other parameters and other plants keep the
/// stored unit.
pub fn parameter_unit(name: &str, unit: &str, arm: bool) -> String {
    if !arm || !name.starts_with('K') {
        return unit.to_string();
    }
    match unit {
        "" => "N·m/rad".into(),
        "1/s" => "N·m/(rad·s)".into(),
        "s" => "N·m·s/rad".into(),
        u => format!("N·m/rad × {u}"),
    }
}

/// An error from parsing a structure name or building a scale; one line for users.
#[derive(Debug, Clone, PartialEq)]
pub enum StructureError {
    /// The name (or one part of a `+` combination) is not a known structure.
    Unknown { part: String, input: String, available: Vec<&'static str> },
    /// The name, or one part of a combination, is empty.
    Empty { input: String },
    /// Two parts of a combination each need their own gain (e.g. `pid2+pi`),
    /// which would make the loop gain non-identifiable.
    SeveralGains { input: String, first: &'static str, second: &'static str },
    /// A scale value is not finite and positive.
    InvalidScale { field: &'static str, value: f64 },
    /// The plant could not be analysed to build a scale.
    Plant(PlantError),
}

impl fmt::Display for StructureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StructureError::Unknown { part, input, available } => {
                if part == input {
                    write!(f, "unknown compensator structure '{part}'")?;
                } else {
                    write!(f, "unknown compensator structure '{part}' in '{input}'")?;
                }
                write!(
                    f,
                    "; available: {} (combine in series with '+', e.g. pid2+notch)",
                    available.join(", ")
                )
            }
            StructureError::Empty { input } => {
                write!(f, "empty compensator structure name in '{input}'; expected e.g. pid2 or pid2+notch")
            }
            StructureError::SeveralGains { input, first, second } => write!(
                f,
                "'{input}': parts '{first}' and '{second}' both carry a gain; combine at most \
                 one of pid1, pid2, pid2-std, pi, pd2 with gain-free parts (lead, lag, leadlag, \
                 leadlag2, notch, lowpass2)"
            ),
            StructureError::InvalidScale { field, value } => {
                write!(f, "scale.{field}: value {value} is invalid (must be finite and > 0)")
            }
            StructureError::Plant(e) => write!(f, "cannot scale bounds to the plant: {e}"),
        }
    }
}

impl std::error::Error for StructureError {}

impl From<PlantError> for StructureError {
    fn from(e: PlantError) -> Self {
        StructureError::Plant(e)
    }
}

// ---------------------------------------------------------------------------
// Elementary structures
// ---------------------------------------------------------------------------

/// The elementary structures. Formulas are in [`Elementary::formula`]; every one
/// is built with a monic denominator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// `Kp + Ki/s + Kd·s/(Tf·s + 1)`. Only first-order roll-off: it cannot
    /// stabilize the flexible-joint arm on its own (BRIEF §4), but is valid for
    /// other plants.
    Pid1,
    /// `(Kp + Ki/s + Kd·s)/(s²/ωf² + 2ζf·s/ωf + 1)`.
    Pid2,
    /// `K·(1 + 1/(Ti·s) + Td·s)/(s²/ωf² + 2ζf·s/ωf + 1)`.
    Pid2Std,
    /// `Kd·(s² + 2ζc·ωc·s + ωc²)/(s·(s²/ωf² + 2ζf·s/ωf + 1))`: the PID with
    /// second-order filter parametrized by its zeros (Kp = 2ζc·ωc·Kd, Ki = ωc²·Kd).
    /// Same transfer functions as `pid2` with Kp ≥ 0, but lightly damped
    /// controller zeros near a plant mode — what the flexible arm needs — are a
    /// box in these coordinates rather than a thin sliver in (Kp, Ki, Kd).
    Pid2Zeros,
    /// `Kp + Ki/s`.
    Pi,
    /// `(Kp + Kd·s)/(s²/ωf² + 2ζf·s/ωf + 1)`.
    Pd2,
    /// `K·(s/z + 1)/(s/p + 1)`, `z = ωc/√r`, `p = ωc·√r`.
    Lead,
    /// `K·(s/z + 1)/(s/p + 1)`, `z = ωc·√r`, `p = ωc/√r`.
    Lag,
    /// `K·lead(ωlead, rlead)·lag(ωlag, rlag)`.
    LeadLag,
    /// `K·lead(ωlead1, rlead1)·lead(ωlead2, rlead2)·lag(ωlag, rlag)`.
    LeadLag2,
    /// `(s² + 2ζz·ωn·s + ωn²)/(s² + 2ζp·ωn·s + ωn²)`, `ζp = width`, `ζz = depth·ζp`.
    Notch,
    /// `ωc²/(s² + 2ζ·ωc·s + ωc²)`.
    Lowpass2,
}

/// Name, kind and one-line description of every elementary structure.
const CATALOG: &[(&str, Kind, &str)] = &[
    (
        "pid2",
        Kind::Pid2,
        "PID with second-order derivative filter: (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζf s/ωf + 1)",
    ),
    ("pid1", Kind::Pid1, "parallel PID with first-order derivative filter: Kp + Ki/s + Kd s/(Tf s + 1)"),
    (
        "pid2-std",
        Kind::Pid2Std,
        "standard-form PID with second-order filter: K(1 + 1/(Ti s) + Td s)/(s²/ωf² + 2ζf s/ωf + 1)",
    ),
    (
        "pid2z",
        Kind::Pid2Zeros,
        "PID with second-order filter in zero form: Kd(s² + 2ζc ωc s + ωc²)/(s(s²/ωf² + 2ζf s/ωf + 1))",
    ),
    ("pi", Kind::Pi, "proportional-integral: Kp + Ki/s"),
    ("pd2", Kind::Pd2, "PD with second-order filter: (Kp + Kd s)/(s²/ωf² + 2ζf s/ωf + 1)"),
    ("lead", Kind::Lead, "lead: K(s/z + 1)/(s/p + 1), p > z, centred at ωc = √(zp) with ratio r = p/z"),
    ("lag", Kind::Lag, "lag: K(s/z + 1)/(s/p + 1), p < z, centred at ωc = √(zp) with ratio r = z/p"),
    ("leadlag", Kind::LeadLag, "one lead stage times one lag stage, one gain K"),
    ("leadlag2", Kind::LeadLag2, "two lead stages times one lag stage, one gain K"),
    (
        "notch",
        Kind::Notch,
        "notch at ωn: (s² + 2ζz ωn s + ωn²)/(s² + 2ζp ωn s + ωn²), depth ζz/ζp, unit DC gain",
    ),
    ("lowpass2", Kind::Lowpass2, "second-order low-pass: ωc²/(s² + 2ζ ωc s + ωc²), unit DC gain"),
];

impl Kind {
    fn name(self) -> &'static str {
        CATALOG.iter().find(|(_, k, _)| *k == self).map(|(n, _, _)| *n).unwrap_or("?")
    }

    /// Parts of the PID family: they carry the loop gain and have no gain-free form.
    fn is_pid_family(self) -> bool {
        matches!(self, Kind::Pid1 | Kind::Pid2 | Kind::Pid2Std | Kind::Pid2Zeros | Kind::Pi | Kind::Pd2)
    }

    /// Parts of the lead family: they have a gain K that can be dropped (K = 1).
    fn is_lead_family(self) -> bool {
        matches!(self, Kind::Lead | Kind::Lag | Kind::LeadLag | Kind::LeadLag2)
    }
}

/// An elementary structure with its bounds placed by a [`Scale`]. Lead-family
/// parts can be gain-free (K fixed to 1) when they sit in series with a part
/// that carries the gain.
#[derive(Debug, Clone, PartialEq)]
struct Elementary {
    kind: Kind,
    scale: Scale,
    /// For lead-family parts: whether the gain K is a parameter.
    with_gain: bool,
}

/// `(name, unit, symbol for reports, lower, upper, log, initial guess)`.
type Row = (&'static str, &'static str, &'static str, f64, f64, bool, f64);

/// The lead stage `(s/z + 1)/(s/p + 1)` with `z = ωc/√r`, `p = ωc·√r`, monic
/// denominator: `r·(s + z)/(s + p)`.
fn lead_stage(wc: f64, r: f64) -> (Poly, Poly) {
    let z = wc / r.sqrt();
    let p = wc * r.sqrt();
    (Poly::from_coeffs(vec![r, r * z]), Poly::from_coeffs(vec![1.0, p]))
}

/// The lag stage `(s/z + 1)/(s/p + 1)` with `z = ωc·√r`, `p = ωc/√r`, monic
/// denominator: `(s + z)/(r·(s + p))`.
fn lag_stage(wc: f64, r: f64) -> (Poly, Poly) {
    let z = wc * r.sqrt();
    let p = wc / r.sqrt();
    (Poly::from_coeffs(vec![1.0 / r, z / r]), Poly::from_coeffs(vec![1.0, p]))
}

/// The second-order filter `1/(s²/ωf² + 2ζ·s/ωf + 1)` as `ωf²/(s² + 2ζωf·s + ωf²)`.
fn filter2(wf: f64, zeta: f64) -> (f64, Poly) {
    (wf * wf, Poly::from_coeffs(vec![1.0, 2.0 * zeta * wf, wf * wf]))
}

/// Phase (degrees) of a lead stage of ratio r at its centre frequency:
/// `asin((r − 1)/(r + 1))`, its maximum.
fn lead_phase_deg(r: f64) -> f64 {
    ((r - 1.0) / (r + 1.0)).asin().to_degrees()
}

impl Elementary {
    fn new(kind: Kind, scale: Scale) -> Elementary {
        Elementary { kind, scale, with_gain: true }
    }

    fn rows(&self) -> Vec<Row> {
        let w = self.scale.w_ref_rad_s;
        let k = self.scale.gain_ref;
        let gain = |n, sym| -> Row { (n, "", sym, k * 1e-3, k * 1e3, true, k) };
        let ki = ("ki", "1/s", "Ki", k * w * 1e-4, k * w * 1e2, true, k * w / 10.0);
        let kd = ("kd", "s", "Kd", k / w * 1e-3, k / w * 1e3, true, k / w);
        let freq = |n, sym, guess: f64| -> Row { (n, "rad/s", sym, w / 100.0, w * 100.0, true, guess * w) };
        let damping = |n, sym, guess| -> Row { (n, "", sym, 0.05, 2.0, false, guess) };
        let ratio = |n, sym, guess| -> Row { (n, "", sym, 1.05, 100.0, true, guess) };
        let mut rows = match self.kind {
            Kind::Pid1 => {
                vec![gain("kp", "Kp"), ki, kd, ("tf_s", "s", "Tf", 0.01 / w, 100.0 / w, true, 0.1 / w)]
            }
            Kind::Pid2 => {
                vec![gain("kp", "Kp"), ki, kd, freq("wf_rad_s", "ωf", 10.0), damping("zf", "ζf", 0.7)]
            }
            Kind::Pid2Std => vec![
                gain("k", "K"),
                ("ti_s", "s", "Ti", 0.01 / w, 1000.0 / w, true, 10.0 / w),
                ("td_s", "s", "Td", 0.001 / w, 100.0 / w, true, 1.0 / w),
                freq("wf_rad_s", "ωf", 10.0),
                damping("zf", "ζf", 0.7),
            ],
            Kind::Pid2Zeros => vec![
                kd,
                freq("wc_rad_s", "ωc", 0.3),
                ("zc", "", "ζc", 1e-3, 5.0, true, 0.5),
                freq("wf_rad_s", "ωf", 10.0),
                damping("zf", "ζf", 0.7),
            ],
            Kind::Pi => vec![gain("kp", "Kp"), ki],
            Kind::Pd2 => vec![gain("kp", "Kp"), kd, freq("wf_rad_s", "ωf", 10.0), damping("zf", "ζf", 0.7)],
            Kind::Lead => vec![gain("k", "K"), freq("wc_rad_s", "ωc", 1.0), ratio("ratio", "r", 10.0)],
            Kind::Lag => vec![gain("k", "K"), freq("wc_rad_s", "ωc", 0.1), ratio("ratio", "r", 10.0)],
            Kind::LeadLag => vec![
                gain("k", "K"),
                freq("wlead_rad_s", "ωlead", 1.0),
                ratio("rlead", "rlead", 10.0),
                freq("wlag_rad_s", "ωlag", 0.1),
                ratio("rlag", "rlag", 10.0),
            ],
            Kind::LeadLag2 => vec![
                gain("k", "K"),
                freq("wlead1_rad_s", "ωlead1", 0.5),
                ratio("rlead1", "rlead1", 4.0),
                freq("wlead2_rad_s", "ωlead2", 2.0),
                ratio("rlead2", "rlead2", 4.0),
                freq("wlag_rad_s", "ωlag", 0.1),
                ratio("rlag", "rlag", 10.0),
            ],
            Kind::Notch => vec![
                freq("wn_rad_s", "ωn", 1.0),
                damping("width", "ζp", 0.5),
                ("depth", "", "ζz/ζp", 1e-3, 0.95, true, 0.1),
            ],
            Kind::Lowpass2 => vec![freq("wc_rad_s", "ωc", 10.0), damping("zeta", "ζ", 0.7)],
        };
        if self.kind.is_lead_family() && !self.with_gain {
            rows.remove(0);
        }
        rows
    }

    /// Check the length and finiteness of `p`, returning the values.
    fn check<'a>(&self, p: &'a [f64]) -> Result<&'a [f64], PlantError> {
        let rows = self.rows();
        if p.len() != rows.len() {
            let names: Vec<&str> = rows.iter().map(|r| r.0).collect();
            return Err(PlantError::Invalid {
                field: self.kind.name().to_string(),
                message: format!(
                    "expected {} parameters ({}), got {}",
                    rows.len(),
                    names.join(", "),
                    p.len()
                ),
            });
        }
        for (r, &v) in rows.iter().zip(p) {
            check_finite(r.0, v)?;
        }
        Ok(p)
    }

    /// Split off the lead-family gain (1 when gain-free).
    fn split_gain<'a>(&self, p: &'a [f64]) -> (f64, &'a [f64]) {
        if self.with_gain {
            (p[0], &p[1..])
        } else {
            (1.0, p)
        }
    }

    fn build(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let p = self.check(p)?;
        let s = Poly::from_coeffs(vec![1.0, 0.0]);
        match self.kind {
            Kind::Pid1 => {
                let (kp, ki, kd) = (p[0], p[1], p[2]);
                let tf = check_positive("tf_s", p[3])?;
                // [Kp·s(Tf s + 1) + Ki(Tf s + 1) + Kd s²] / (s(Tf s + 1)), divided by Tf.
                let num = vec![(kp * tf + kd) / tf, (kp + ki * tf) / tf, ki / tf];
                TransferFunction::new(&num, &[1.0, 1.0 / tf, 0.0])
            }
            Kind::Pid2 => {
                let (kp, ki, kd) = (p[0], p[1], p[2]);
                let wf = check_positive("wf_rad_s", p[3])?;
                let zf = check_non_negative("zf", p[4])?;
                let (g, den) = filter2(wf, zf);
                let num = Poly::from_coeffs(vec![kd * g, kp * g, ki * g]);
                TransferFunction::from_polys(num, den.mul(&s))
            }
            Kind::Pid2Std => {
                let k = p[0];
                let ti = check_positive("ti_s", p[1])?;
                let td = check_non_negative("td_s", p[2])?;
                let wf = check_positive("wf_rad_s", p[3])?;
                let zf = check_non_negative("zf", p[4])?;
                let (g, den) = filter2(wf, zf);
                let num = Poly::from_coeffs(vec![k * td * g, k * g, k / ti * g]);
                TransferFunction::from_polys(num, den.mul(&s))
            }
            Kind::Pid2Zeros => {
                let kd = p[0];
                let wc = check_positive("wc_rad_s", p[1])?;
                let zc = check_non_negative("zc", p[2])?;
                let wf = check_positive("wf_rad_s", p[3])?;
                let zf = check_non_negative("zf", p[4])?;
                let (g, den) = filter2(wf, zf);
                let num = Poly::from_coeffs(vec![kd * g, 2.0 * zc * wc * kd * g, wc * wc * kd * g]);
                TransferFunction::from_polys(num, den.mul(&s))
            }
            Kind::Pi => TransferFunction::new(&[p[0], p[1]], &[1.0, 0.0]),
            Kind::Pd2 => {
                let (kp, kd) = (p[0], p[1]);
                let wf = check_positive("wf_rad_s", p[2])?;
                let zf = check_non_negative("zf", p[3])?;
                let (g, den) = filter2(wf, zf);
                TransferFunction::from_polys(Poly::from_coeffs(vec![kd * g, kp * g]), den)
            }
            Kind::Lead | Kind::Lag | Kind::LeadLag | Kind::LeadLag2 => {
                let (k, rest) = self.split_gain(p);
                let mut num = Poly::constant(k);
                let mut den = Poly::constant(1.0);
                for (i, pair) in rest.chunks(2).enumerate() {
                    let names = self.stage_names();
                    let wc = check_positive(names[i].0, pair[0])?;
                    let r = pair[1];
                    if r < 1.0 {
                        return Err(PlantError::OutOfRange {
                            field: names[i].1.into(),
                            value: r,
                            requirement: "ratio must be >= 1".into(),
                        });
                    }
                    let is_lag = self.stage_is_lag(i);
                    let (n, d) = if is_lag { lag_stage(wc, r) } else { lead_stage(wc, r) };
                    num = num.mul(&n);
                    den = den.mul(&d);
                }
                TransferFunction::from_polys(num, den)
            }
            Kind::Notch => {
                let wn = check_positive("wn_rad_s", p[0])?;
                let zp = check_non_negative("width", p[1])?;
                let depth = check_non_negative("depth", p[2])?;
                if depth > 1.0 {
                    return Err(PlantError::OutOfRange {
                        field: "depth".into(),
                        value: depth,
                        requirement: "must be <= 1 (ζz <= ζp)".into(),
                    });
                }
                let zz = depth * zp;
                TransferFunction::new(&[1.0, 2.0 * zz * wn, wn * wn], &[1.0, 2.0 * zp * wn, wn * wn])
            }
            Kind::Lowpass2 => {
                let wc = check_positive("wc_rad_s", p[0])?;
                let z = check_non_negative("zeta", p[1])?;
                let (g, den) = filter2(wc, z);
                TransferFunction::from_polys(Poly::constant(g), den)
            }
        }
    }

    /// `(frequency name, ratio name)` of each lead/lag stage, in parameter order.
    fn stage_names(&self) -> &'static [(&'static str, &'static str)] {
        match self.kind {
            Kind::Lead | Kind::Lag => &[("wc_rad_s", "ratio")],
            Kind::LeadLag => &[("wlead_rad_s", "rlead"), ("wlag_rad_s", "rlag")],
            Kind::LeadLag2 => {
                &[("wlead1_rad_s", "rlead1"), ("wlead2_rad_s", "rlead2"), ("wlag_rad_s", "rlag")]
            }
            _ => &[],
        }
    }

    fn stage_is_lag(&self, i: usize) -> bool {
        match self.kind {
            Kind::Lag => true,
            Kind::LeadLag => i == 1,
            Kind::LeadLag2 => i == 2,
            _ => false,
        }
    }

    fn formula_text(&self) -> String {
        let k = if self.with_gain { "K·" } else { "" };
        match self.kind {
            Kind::Pid1 => "Kp + Ki/s + Kd·s/(Tf·s + 1)".into(),
            Kind::Pid2 => "(Kp + Ki/s + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)".into(),
            Kind::Pid2Std => "K·(1 + 1/(Ti·s) + Td·s) / (s²/ωf² + 2ζf·s/ωf + 1)".into(),
            Kind::Pid2Zeros => "Kd·(s² + 2ζc·ωc·s + ωc²) / (s·(s²/ωf² + 2ζf·s/ωf + 1))".into(),
            Kind::Pi => "Kp + Ki/s".into(),
            Kind::Pd2 => "(Kp + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)".into(),
            Kind::Lead => {
                format!("{k}(s/z + 1)/(s/p + 1), z = ωc/√r, p = ωc·√r (phase lead asin((r−1)/(r+1)) at ωc)")
            }
            Kind::Lag => format!("{k}(s/z + 1)/(s/p + 1), z = ωc·√r, p = ωc/√r"),
            Kind::LeadLag => format!(
                "{k}(s/z1 + 1)/(s/p1 + 1)·(s/z2 + 1)/(s/p2 + 1), z1 = ωlead/√rlead, \
                 p1 = ωlead·√rlead, z2 = ωlag·√rlag, p2 = ωlag/√rlag"
            ),
            Kind::LeadLag2 => format!(
                "{k}(s/z1 + 1)/(s/p1 + 1)·(s/z2 + 1)/(s/p2 + 1)·(s/z3 + 1)/(s/p3 + 1), \
                 z1 = ωlead1/√rlead1, p1 = ωlead1·√rlead1, z2 = ωlead2/√rlead2, \
                 p2 = ωlead2·√rlead2, z3 = ωlag·√rlag, p3 = ωlag/√rlag"
            ),
            Kind::Notch => "(s² + 2ζz·ωn·s + ωn²)/(s² + 2ζp·ωn·s + ωn²), ζp = width, ζz = depth·ζp".into(),
            Kind::Lowpass2 => "ωc²/(s² + 2ζ·ωc·s + ωc²)".into(),
        }
    }

    fn describe_values(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        let rows = self.rows();
        if p.len() != rows.len() {
            return vec![];
        }
        let mut out: Vec<(String, f64, &'static str)> =
            rows.iter().zip(p).map(|(r, &v)| (r.2.to_string(), v, r.1)).collect();
        match self.kind {
            Kind::Pid2Std => {
                let (k, ti, td) = (p[0], p[1], p[2]);
                out.push(("Kp".into(), k, ""));
                out.push(("Ki".into(), k / ti, "1/s"));
                out.push(("Kd".into(), k * td, "s"));
            }
            Kind::Pid2Zeros => {
                let (kd, wc, zc) = (p[0], p[1], p[2]);
                out.push(("Kp".into(), 2.0 * zc * wc * kd, ""));
                out.push(("Ki".into(), wc * wc * kd, "1/s"));
            }
            Kind::Lead | Kind::Lag | Kind::LeadLag | Kind::LeadLag2 => {
                let (_, rest) = self.split_gain(p);
                let n = rest.len() / 2;
                for (i, pair) in rest.chunks(2).enumerate() {
                    let (wc, r) = (pair[0], pair[1]);
                    let lag = self.stage_is_lag(i);
                    let tag = if n == 1 { String::new() } else { (i + 1).to_string() };
                    let (z, pole) =
                        if lag { (wc * r.sqrt(), wc / r.sqrt()) } else { (wc / r.sqrt(), wc * r.sqrt()) };
                    out.push((format!("z{tag}"), z, "rad/s"));
                    out.push((format!("p{tag}"), pole, "rad/s"));
                    let phase = if lag { -lead_phase_deg(r) } else { lead_phase_deg(r) };
                    out.push((format!("phase{tag} at centre"), phase, "deg"));
                }
            }
            Kind::Notch => {
                out.push(("ζz".into(), p[1] * p[2], ""));
                out.push(("depth".into(), 20.0 * p[2].log10(), "dB"));
            }
            _ => {}
        }
        out
    }
}

impl Structure for Elementary {
    fn name(&self) -> String {
        self.kind.name().to_string()
    }

    fn params(&self) -> Vec<ParamSpec> {
        self.rows().iter().map(|r| ParamSpec::new(r.0, r.1, r.3, r.4, r.5)).collect()
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        self.build(p)
    }

    fn formula(&self) -> String {
        self.formula_text()
    }

    fn has_integrator(&self) -> bool {
        matches!(self.kind, Kind::Pid1 | Kind::Pid2 | Kind::Pid2Std | Kind::Pid2Zeros | Kind::Pi)
    }

    fn initial_guess(&self) -> Vec<f64> {
        self.rows().iter().map(|r| r.6).collect()
    }

    fn describe(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        self.describe_values(p)
    }
}

// ---------------------------------------------------------------------------
// Series combination and parsing
// ---------------------------------------------------------------------------

/// The series (product) combination `C(s) = C1(s)·C2(s)·…` of any structures.
/// The parameter vector is the concatenation of the parts'; parameter names are
/// prefixed by the part name (`"notch.wn_rad_s"`), with `_1`, `_2`, … appended
/// to a part name that occurs more than once (`"notch_2.wn_rad_s"`).
#[derive(Debug)]
pub struct Series {
    name: String,
    parts: Vec<(String, Box<dyn Structure>)>,
}

impl Series {
    /// The product of `parts` (in order). The name is the parts' names joined by `+`.
    pub fn new(parts: Vec<Box<dyn Structure>>) -> Series {
        let names: Vec<String> = parts.iter().map(|p| p.name()).collect();
        let prefixes: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                if names.iter().filter(|m| *m == n).count() > 1 {
                    let k = names[..=i].iter().filter(|m| *m == n).count();
                    format!("{n}_{k}")
                } else {
                    n.clone()
                }
            })
            .collect();
        Series { name: names.join("+"), parts: prefixes.into_iter().zip(parts).collect() }
    }

    /// Split `p` into the parts' slices; error on a wrong total length.
    fn split<'a>(&self, p: &'a [f64]) -> Result<Vec<&'a [f64]>, PlantError> {
        let sizes: Vec<usize> = self.parts.iter().map(|(_, s)| s.n_params()).collect();
        let total: usize = sizes.iter().sum();
        if p.len() != total {
            return Err(PlantError::Invalid {
                field: self.name.clone(),
                message: format!("expected {total} parameters, got {}", p.len()),
            });
        }
        let mut out = Vec::with_capacity(sizes.len());
        let mut at = 0;
        for n in sizes {
            out.push(&p[at..at + n]);
            at += n;
        }
        Ok(out)
    }
}

/// Prefix the field named in a part's error with the part, e.g. `notch.wn_rad_s`.
fn prefix_error(prefix: &str, e: PlantError) -> PlantError {
    let pre = |f: String| format!("{prefix}.{f}");
    match e {
        PlantError::Empty { field } => PlantError::Empty { field: pre(field) },
        PlantError::AllZero { field } => PlantError::AllZero { field: pre(field) },
        PlantError::NonFinite { field, value } => PlantError::NonFinite { field: pre(field), value },
        PlantError::OutOfRange { field, value, requirement } => {
            PlantError::OutOfRange { field: pre(field), value, requirement }
        }
        PlantError::Improper { field, num_degree, den_degree } => {
            PlantError::Improper { field: pre(field), num_degree, den_degree }
        }
        PlantError::Invalid { field, message } => PlantError::Invalid { field: pre(field), message },
        other => other,
    }
}

impl Structure for Series {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn params(&self) -> Vec<ParamSpec> {
        self.parts
            .iter()
            .flat_map(|(pre, s)| {
                s.params().into_iter().map(move |mut spec| {
                    spec.name = format!("{pre}.{}", spec.name);
                    spec
                })
            })
            .collect()
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let slices = self.split(p)?;
        let mut c = TransferFunction::gain(1.0)?;
        for ((pre, s), q) in self.parts.iter().zip(slices) {
            c = c.series(&s.transfer_function(q).map_err(|e| prefix_error(pre, e))?);
        }
        Ok(c)
    }

    fn formula(&self) -> String {
        let product: Vec<String> = self.parts.iter().map(|(pre, _)| format!("C_{pre}(s)")).collect();
        let defs: Vec<String> =
            self.parts.iter().map(|(pre, s)| format!("C_{pre}(s) = {}", s.formula())).collect();
        format!("{}; {}", product.join("·"), defs.join("; "))
    }

    fn has_integrator(&self) -> bool {
        self.parts.iter().any(|(_, s)| s.has_integrator())
    }

    fn initial_guess(&self) -> Vec<f64> {
        self.parts.iter().flat_map(|(_, s)| s.initial_guess()).collect()
    }

    fn describe(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        let Ok(slices) = self.split(p) else {
            return vec![];
        };
        self.parts
            .iter()
            .zip(slices)
            .flat_map(|((pre, s), q)| {
                s.describe(q).into_iter().map(move |(n, v, u)| (format!("{pre}.{n}"), v, u))
            })
            .collect()
    }
}

/// Names and one-line descriptions of the elementary structures, in the order
/// they are offered to users. Any of them can be combined in series with `+`.
pub fn available_structures() -> Vec<(&'static str, &'static str)> {
    CATALOG.iter().map(|(n, _, d)| (*n, *d)).collect()
}

/// Build a structure from its name, with bounds placed by `scale`.
///
/// `name` is an elementary name (see [`available_structures`]) or a series
/// combination `"a+b+c"` (case and surrounding spaces ignored), whose transfer
/// function is the product of the parts'. In a combination the loop gain is
/// carried by one part: by the PID-family part (pid1, pid2, pid2-std, pi, pd2;
/// at most one allowed) if there is one, otherwise by the first lead-family part
/// (lead, lag, leadlag, leadlag2); every other lead-family part is then gain-free
/// (K = 1, unit DC gain). Notch and lowpass2 have no gain and combine freely.
pub fn structure_from_name(name: &str, scale: &Scale) -> Result<Box<dyn Structure>, StructureError> {
    scale.validate()?;
    let input = name.trim().to_lowercase();
    let mut kinds = Vec::new();
    for part in input.split('+').map(str::trim) {
        if part.is_empty() {
            return Err(StructureError::Empty { input: name.to_string() });
        }
        match CATALOG.iter().find(|(n, _, _)| *n == part) {
            Some((_, k, _)) => kinds.push(*k),
            None => {
                return Err(StructureError::Unknown {
                    part: part.to_string(),
                    input: input.clone(),
                    available: CATALOG.iter().map(|(n, _, _)| *n).collect(),
                })
            }
        }
    }
    if kinds.len() == 1 {
        return Ok(Box::new(Elementary::new(kinds[0], *scale)));
    }
    let pids: Vec<Kind> = kinds.iter().copied().filter(|k| k.is_pid_family()).collect();
    if pids.len() > 1 {
        return Err(StructureError::SeveralGains { input, first: pids[0].name(), second: pids[1].name() });
    }
    let mut gain_taken = !pids.is_empty();
    let parts: Vec<Box<dyn Structure>> = kinds
        .into_iter()
        .map(|k| {
            let mut e = Elementary::new(k, *scale);
            if k.is_lead_family() {
                e.with_gain = !gain_taken;
                gain_taken = true;
            }
            Box::new(e) as Box<dyn Structure>
        })
        .collect();
    Ok(Box::new(Series::new(parts)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_scale() -> Scale {
        Scale::new(1.0, 1.0).unwrap()
    }

    fn build(name: &str) -> Box<dyn Structure> {
        structure_from_name(name, &unit_scale()).unwrap()
    }

    fn assert_coeffs(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len(), "got {got:?}, want {want:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "got {got:?}, want {want:?}");
        }
    }

    fn assert_tf(name: &str, p: &[f64], num: &[f64], den: &[f64]) {
        let c = build(name).transfer_function(p).unwrap();
        assert_coeffs(c.num().coeffs(), num);
        assert_coeffs(c.den().coeffs(), den);
    }

    // Hand-derived coefficients. Every denominator is monic.

    #[test]
    fn pid2_by_hand() {
        // (0.5 s² + 2 s + 3)/s · 100/(s² + 2·0.7·10 s + 100)
        assert_tf("pid2", &[2.0, 3.0, 0.5, 10.0, 0.7], &[50.0, 200.0, 300.0], &[1.0, 14.0, 100.0, 0.0]);
    }

    #[test]
    fn pid1_by_hand() {
        // 2 + 3/s + 0.5 s/(0.1 s + 1) = (0.7 s² + 2.3 s + 3)/(0.1 s² + s)
        assert_tf("pid1", &[2.0, 3.0, 0.5, 0.1], &[7.0, 23.0, 30.0], &[1.0, 10.0, 0.0]);
    }

    #[test]
    fn pid2_std_by_hand() {
        // K = 2, Ti = 0.5, Td = 0.25 → Kp = 2, Ki = 4, Kd = 0.5; ωf = 10, ζ = 0.5.
        assert_tf("pid2-std", &[2.0, 0.5, 0.25, 10.0, 0.5], &[50.0, 200.0, 400.0], &[1.0, 10.0, 100.0, 0.0]);
    }

    #[test]
    fn pi_and_pd2_by_hand() {
        assert_tf("pi", &[2.0, 3.0], &[2.0, 3.0], &[1.0, 0.0]);
        // (0.5 s + 2)·100/(s² + 14 s + 100)
        assert_tf("pd2", &[2.0, 0.5, 10.0, 0.7], &[50.0, 200.0], &[1.0, 14.0, 100.0]);
    }

    #[test]
    fn lead_lag_by_hand() {
        // lead K = 3, ωc = 2, r = 4 → z = 1, p = 4: 3(s + 1)/(s/4 + 1) = 12(s + 1)/(s + 4)
        assert_tf("lead", &[3.0, 2.0, 4.0], &[12.0, 12.0], &[1.0, 4.0]);
        // lag K = 3, ωc = 2, r = 4 → z = 4, p = 1: 3(s/4 + 1)/(s + 1) = 0.75(s + 4)/(s + 1)
        assert_tf("lag", &[3.0, 2.0, 4.0], &[0.75, 3.0], &[1.0, 1.0]);
        // lead (z 1, p 4) · lag ωc = 0.5, r = 4 (z 1, p 0.25), K = 3:
        // 3·4(s + 1)/(s + 4)·(s + 1)/(4(s + 0.25)) = 3(s² + 2s + 1)/(s² + 4.25 s + 1)
        assert_tf("leadlag", &[3.0, 2.0, 4.0, 0.5, 4.0], &[3.0, 6.0, 3.0], &[1.0, 4.25, 1.0]);
        // leads (z 1, p 4) and ωc = 6, r = 9 (z 2, p 18), lag (z 1, p 0.25), K = 1:
        // 4·9/4 (s + 1)²(s + 2)/((s + 4)(s + 18)(s + 0.25))
        assert_tf(
            "leadlag2",
            &[1.0, 2.0, 4.0, 6.0, 9.0, 0.5, 4.0],
            &[9.0, 36.0, 45.0, 18.0],
            &[1.0, 22.25, 77.5, 18.0],
        );
    }

    #[test]
    fn notch_and_lowpass_by_hand() {
        // ωn = 10, ζp = 0.5, depth 0.2 → ζz = 0.1
        assert_tf("notch", &[10.0, 0.5, 0.2], &[1.0, 2.0, 100.0], &[1.0, 10.0, 100.0]);
        assert_tf("lowpass2", &[10.0, 0.5], &[100.0], &[1.0, 10.0, 100.0]);
    }

    #[test]
    fn notch_unit_dc_gain_and_depth_at_centre() {
        let n = build("notch");
        for &(wn, zp, depth) in &[(10.0, 0.5, 0.2), (93.7, 0.1, 0.01), (4.83, 1.5, 0.9)] {
            let c = n.transfer_function(&[wn, zp, depth]).unwrap();
            assert!((c.dc_gain() - 1.0).abs() < 1e-12);
            assert!((c.freq_response(wn).norm() - depth).abs() < 1e-12);
            // attenuates everywhere (ζz < ζp), least at ωn
            for k in -30..=30 {
                let w = wn * 10f64.powf(k as f64 / 10.0);
                let m = c.freq_response(w).norm();
                assert!(m <= 1.0 + 1e-12 && m >= depth - 1e-12, "w {w}: |C| = {m}");
            }
        }
    }

    #[test]
    fn lead_phase_at_centre_is_asin_ratio() {
        let lead = build("lead");
        for &r in &[1.05, 2.0, 4.0, 10.0, 100.0] {
            let wc = 3.0;
            let c = lead.transfer_function(&[1.7, wc, r]).unwrap();
            let phase = c.freq_response(wc).arg().to_degrees();
            let want = ((r - 1.0) / (r + 1.0)).asin().to_degrees();
            assert!(phase > 0.0 && (phase - want).abs() < 1e-10, "r {r}: {phase} vs {want}");
            // and it is the maximum
            for f in [0.9, 1.1] {
                assert!(c.freq_response(wc * f).arg().to_degrees() < phase);
            }
            let lag = build("lag").transfer_function(&[1.7, wc, r]).unwrap();
            assert!((lag.freq_response(wc).arg().to_degrees() + want).abs() < 1e-10);
        }
    }

    #[test]
    fn series_is_the_product_with_prefixed_names() {
        let s = build("pid2+notch");
        let names: Vec<String> = s.params().into_iter().map(|p| p.name).collect();
        assert_eq!(
            names,
            [
                "pid2.kp",
                "pid2.ki",
                "pid2.kd",
                "pid2.wf_rad_s",
                "pid2.zf",
                "notch.wn_rad_s",
                "notch.width",
                "notch.depth"
            ]
        );
        let c = s.transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7, 10.0, 0.5, 0.2]).unwrap();
        // (50 s² + 200 s + 300)(s² + 2 s + 100) / ((s³ + 14 s² + 100 s)(s² + 10 s + 100))
        assert_coeffs(c.num().coeffs(), &[50.0, 300.0, 5700.0, 20600.0, 30000.0]);
        assert_coeffs(c.den().coeffs(), &[1.0, 24.0, 340.0, 2400.0, 10000.0, 0.0]);
        let a = build("pid2").transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7]).unwrap();
        let b = build("notch").transfer_function(&[10.0, 0.5, 0.2]).unwrap();
        assert_eq!(c, a.series(&b));
        assert!(s.has_integrator());
        assert!(s.formula().contains("C_pid2(s)·C_notch(s)"));
        let d = s.describe(&[2.0, 3.0, 0.5, 10.0, 0.7, 10.0, 0.5, 0.2]);
        assert_eq!(d[0], ("pid2.Kp".to_string(), 2.0, ""));
        assert!(d.iter().any(|(n, v, _)| n == "notch.ζz" && (v - 0.1).abs() < 1e-15));
    }

    #[test]
    fn series_gain_rules_and_repeated_parts() {
        // lead after a PID is gain-free; the first lead-family part keeps the gain otherwise.
        let s = build("pid2+lead");
        assert_eq!(s.n_params(), 7);
        assert_eq!(s.params()[5].name, "lead.wc_rad_s");
        let c = s.transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7, 2.0, 4.0]).unwrap();
        let lead = build("lead").transfer_function(&[1.0, 2.0, 4.0]).unwrap();
        let pid = build("pid2").transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7]).unwrap();
        assert_eq!(c, pid.series(&lead));
        let ll = build("lag+lead");
        let names: Vec<String> = ll.params().into_iter().map(|p| p.name).collect();
        assert_eq!(names, ["lag.k", "lag.wc_rad_s", "lag.ratio", "lead.wc_rad_s", "lead.ratio"]);
        assert!(!ll.has_integrator());
        let nn = build("pid2 + Notch + notch");
        assert_eq!(nn.name(), "pid2+notch+notch");
        assert_eq!(nn.params()[5].name, "notch_1.wn_rad_s");
        assert_eq!(nn.params()[8].name, "notch_2.wn_rad_s");
        let p = nn.initial_guess();
        let c = nn.transfer_function(&p).unwrap();
        assert_eq!(c.num().degree(), 6);
        assert_eq!(c.den().degree(), 7);
    }

    #[test]
    fn parse_errors_are_clear() {
        let e = structure_from_name("pid3", &unit_scale()).unwrap_err().to_string();
        assert!(e.contains("unknown compensator structure 'pid3'"), "{e}");
        for (name, _) in available_structures() {
            assert!(e.contains(name), "{e}");
        }
        let e = structure_from_name("pid2+notchh", &unit_scale()).unwrap_err().to_string();
        assert!(e.contains("'notchh' in 'pid2+notchh'"), "{e}");
        let e = structure_from_name("pid2++notch", &unit_scale()).unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
        assert!(structure_from_name("", &unit_scale()).is_err());
        let e = structure_from_name("pid2+pi", &unit_scale()).unwrap_err().to_string();
        assert!(e.contains("'pid2' and 'pi' both carry a gain"), "{e}");
        let bad = Scale { w_ref_rad_s: 0.0, gain_ref: 1.0 };
        let e = structure_from_name("pid2", &bad).unwrap_err().to_string();
        assert!(e.contains("w_ref_rad_s"), "{e}");
    }

    #[test]
    fn bad_parameter_vectors_are_reported() {
        let e = build("pid2").transfer_function(&[1.0, 2.0]).unwrap_err().to_string();
        assert!(e.contains("expected 5 parameters (kp, ki, kd, wf_rad_s, zf), got 2"), "{e}");
        let e = build("pid2").transfer_function(&[1.0, 2.0, f64::NAN, 1.0, 0.5]).unwrap_err();
        assert!(e.to_string().contains("kd"), "{e}");
        let e = build("pid2+notch")
            .transfer_function(&[1.0, 1.0, 1.0, 1.0, 0.5, -1.0, 0.5, 0.1])
            .unwrap_err()
            .to_string();
        assert!(e.contains("notch.wn_rad_s"), "{e}");
        let e = build("lead").transfer_function(&[1.0, 1.0, 0.5]).unwrap_err().to_string();
        assert!(e.contains("ratio"), "{e}");
        assert!(build("pid2").describe(&[1.0]).is_empty());
    }

    fn all_names() -> Vec<String> {
        let mut v: Vec<String> = available_structures().iter().map(|(n, _)| n.to_string()).collect();
        v.extend(
            ["pid2+notch", "pid2+notch+lowpass2", "pid1+lead", "leadlag+notch", "pi+lag+notch+notch"]
                .map(String::from),
        );
        v
    }

    #[test]
    fn every_structure_is_proper_and_guesses_lie_in_bounds() {
        let scale = Scale::new(21.3, 4.0e3).unwrap();
        for name in all_names() {
            let s = structure_from_name(&name, &scale).unwrap();
            let specs = s.params();
            let guess = s.initial_guess();
            assert_eq!(guess.len(), specs.len(), "{name}");
            assert!(s.in_bounds(&guess), "{name}: {guess:?}");
            for spec in &specs {
                assert!(spec.lower < spec.upper, "{name} {}", spec.name);
                assert!(!spec.log_scale || spec.lower > 0.0, "{name} {}", spec.name);
            }
            assert!(s.describe(&guess).len() >= specs.len(), "{name}");
            assert!(!s.formula().is_empty());
            // proper at the guess, at both corners and at pseudo-random interior points
            let mut points = vec![
                guess.clone(),
                specs.iter().map(|p| p.lower).collect(),
                specs.iter().map(|p| p.upper).collect(),
            ];
            let mut x = 0.123_f64;
            for _ in 0..20 {
                points.push(
                    specs
                        .iter()
                        .map(|p| {
                            x = (x * 997.0 + 0.31).fract();
                            if p.log_scale {
                                (p.lower.ln() + x * (p.upper / p.lower).ln()).exp()
                            } else {
                                p.lower + x * (p.upper - p.lower)
                            }
                        })
                        .collect(),
                );
            }
            for p in points {
                let c = s.transfer_function(&p).unwrap();
                assert!(c.is_proper(), "{name} at {p:?}: {c}");
                assert_eq!(c.den().lead(), 1.0, "{name}: monic denominator");
                assert_eq!(c.den().constant_term() == 0.0, s.has_integrator(), "{name}");
            }
        }
    }

    #[test]
    fn integrators() {
        for (name, want) in [
            ("pid1", true),
            ("pid2", true),
            ("pid2-std", true),
            ("pi", true),
            ("pd2", false),
            ("lead", false),
            ("leadlag2", false),
            ("notch", false),
            ("lowpass2+notch", false),
            ("notch+pi", true),
        ] {
            assert_eq!(build(name).has_integrator(), want, "{name}");
        }
    }

    #[test]
    fn arm_scale_covers_the_known_pid2_filter() {
        // Surrogate of the arm's mode structure: poles ±j4.83, ±j93.7 rad/s.
        let (w1, w2) = (4.83_f64, 93.7_f64);
        let den = Poly::from_coeffs(vec![1.0, 0.0, w1 * w1]).mul(&Poly::from_coeffs(vec![1.0, 0.0, w2 * w2]));
        let g = TransferFunction::from_polys(Poly::constant(1.0e4), den).unwrap();
        let scale = Scale::from_plant(&g).unwrap();
        assert!((scale.w_ref_rad_s - (w1 * w2).sqrt()).abs() < 1e-9);
        let gw = g.freq_response(scale.w_ref_rad_s).norm();
        assert!((scale.gain_ref * gw - 1.0).abs() < 1e-12);
        let s = structure_from_name("pid2", &scale).unwrap();
        let wf = s.params().into_iter().find(|p| p.name == "wf_rad_s").unwrap();
        assert!(wf.lower <= 10.0 && wf.upper >= 300.0, "{wf:?}");
        // a plant with only poles at the origin takes its scale from its gain:
        // |1/(jω)²| = 1 at ω = 1 rad/s
        let int2 = TransferFunction::new(&[1.0], &[1.0, 0.0, 0.0]).unwrap();
        assert_eq!(Scale::from_plant(&int2).unwrap(), Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 });
    }

    #[test]
    fn pid2_zero_form_by_hand() {
        // Kd = 0.5, ωc = 2, ζc = 0.25, ωf = 10, ζf = 0.7:
        // num = Kd·ωf²·(s² + 2·0.25·2·s + 4) = [50, 50, 200]; den = s(s² + 14 s + 100).
        let st = structure_from_name("pid2z", &Scale::new(21.3, 10.0).unwrap()).unwrap();
        let c = st.transfer_function(&[0.5, 2.0, 0.25, 10.0, 0.7]).unwrap();
        assert_eq!(c.num().coeffs(), &[50.0, 50.0, 200.0]);
        assert_eq!(c.den().coeffs(), &[1.0, 14.0, 100.0, 0.0]);
        assert!(st.has_integrator());
        let d = st.describe(&[0.5, 2.0, 0.25, 10.0, 0.7]);
        let get = |n: &str| d.iter().find(|x| x.0 == n).unwrap().1;
        assert!((get("Kp") - 0.5).abs() < 1e-15 && (get("Ki") - 2.0).abs() < 1e-15);
    }
}

#[cfg(test)]
mod scale_tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    /// Textbook plants with an undamped pole at the reference frequency or no
    /// root away from the origin (hand derivation of each scale).
    #[test]
    fn textbook_plants_have_a_scale() {
        // 4/(s²+4): w_ref = 2 (the pole pair), where |G| is infinite; the gain
        // is taken at 2·2^(1/4) or 2·2^(−1/4): |G(jω)| = 4/|4 − ω²|.
        let s = Scale::from_plant(&tf(&[4.0], &[1.0, 0.0, 4.0])).unwrap();
        assert_eq!(s.w_ref_rad_s, 2.0);
        let w = 2.0 * 2f64.powf(0.25);
        assert!((s.gain_ref - (w * w - 4.0).abs() / 4.0).abs() < 1e-12, "{s:?}");
        // 4/(s(s²+4)): non-zero roots ±j2 only → w_ref = 2 again.
        let s = Scale::from_plant(&tf(&[4.0], &[1.0, 0.0, 4.0, 0.0])).unwrap();
        assert_eq!(s.w_ref_rad_s, 2.0);
        assert!(s.gain_ref.is_finite() && s.gain_ref > 0.0);
        // 1/s: |G(jω)| = 1 at ω = 1; 10/s²: at √10.
        let s = Scale::from_plant(&tf(&[1.0], &[1.0, 0.0])).unwrap();
        assert_eq!((s.w_ref_rad_s, s.gain_ref), (1.0, 1.0));
        let s = Scale::from_plant(&tf(&[10.0], &[1.0, 0.0, 0.0])).unwrap();
        assert!((s.w_ref_rad_s - 10f64.sqrt()).abs() < 1e-12, "{s:?}");
        // A pure gain has no frequency scale: 1 rad/s.
        let s = Scale::from_plant(&tf(&[3.0], &[1.0])).unwrap();
        assert_eq!((s.w_ref_rad_s, s.gain_ref), (1.0, 1.0));
    }

    /// Every structure builds its bounds from those scales.
    #[test]
    fn structures_build_on_textbook_plants() {
        for (num, den) in [
            (vec![4.0], vec![1.0, 0.0, 4.0]),
            (vec![4.0], vec![1.0, 0.0, 4.0, 0.0]),
            (vec![1.0], vec![1.0, 0.0]),
            (vec![1.0], vec![1.0, 0.0, 0.0]),
        ] {
            let scale = Scale::from_plant(&tf(&num, &den)).unwrap();
            let st = structure_from_name("pid2z", &scale).unwrap();
            let p = st.initial_guess();
            assert!(st.transfer_function(&p).is_ok(), "{num:?}/{den:?}");
        }
    }
}
