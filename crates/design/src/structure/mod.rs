//! Compensator structures: maps from a box-bounded parameter vector to a proper
//! transfer function `C(s)` — or, for a structure on several measured signals
//! ([`Pid2Dual`]: the arm's link and motor angles), to a [`Controller`] with a
//! channel per signal and a reference path ([`Structure::controller`]) — so
//! the optimizer searches any structure through the [`Structure`] trait
//! without knowing which one it is.
//!
//! Each elementary structure is one type in its own file ([`Pid2`], [`Pid2Zeros`],
//! [`Pid1`], [`Pid2Std`], [`Pi`], [`Pd2`], [`Notch`], [`Lowpass2`], and the lead
//! family `lead`, `lag`, `leadlag`, `leadlag2`, each a [`ChainSpec`] of
//! [`LeadLagChain`]), and so is the family of general fixed-order controllers
//! `tf<m>/<n>`, `tf<m>/<n>i` ([`FixedOrder`], one type for every order);
//! [`Series`] composes any of them; the catalog lists them
//! for [`structure_from_name`] (`"pid2"`, `"pid2+notch"`, `"tf3/3"`, …) and
//! [`available_structures`] (a family once, by its pattern). A parameter is a [`ParamSpec`] (name, symbol,
//! unit, bounds, starting value), the only source of parameter units in
//! results; [`Scale`] places the bounds; [`PidGains`] is the PID form that
//! warm starts map from.
//!
//! Conventions: polynomial coefficients in descending powers of s; every
//! transfer function returned here has a **monic denominator** (leading
//! coefficient 1), so coefficients can be compared across structures.
//!
//! Bounds, for a plant scale `W = Scale::w_ref_rad_s`, `K = Scale::gain_ref`
//! (placed by the constructors of [`ParamSpec`]):
//! - frequencies (ωf, ωc, ωn, …): `[W/100, 100·W]`, log-scaled;
//! - gains (Kp, K): `K·[1e-3, 1e3]`, log-scaled (positive: a plant with a
//!   negative gain sign is expected to be handled by flipping the plant);
//! - integral gain Ki: `K·W·[1e-4, 1e2]`, derivative gain Kd: `(K/W)·[1e-3, 1e3]`;
//! - times: Ti `[0.01/W, 1000/W]`, Td `[0.001/W, 100/W]`, Tf `[0.01/W, 100/W]`;
//! - damping ratios: `[0.05, 2]`, linear;
//! - lead/lag ratios r = p/z (lead) or z/p (lag): `[1.05, 100]`, log-scaled
//!   (up to asin(99/101) ≈ 78.6° of phase per stage);
//! - notch depth ζz/ζp: `[1e-3, 0.95]`, log-scaled (so the box always gives a notch).
//!
//! # Adding a structure
//! 1. Write `structure/NAME.rs`: a type holding its [`Scale`] that implements
//!    [`Structure`] (parameters from the [`ParamSpec`] constructors; a
//!    `transfer_function` that starts with [`check_values`] and returns a monic
//!    denominator), a `pub(super) const ENTRY: CatalogEntry` (name, one-line
//!    description, constructor), and a test against hand-derived coefficients.
//!    Where they apply, also `derived` (quantities shown beside the parameters),
//!    `without_gain` (for [`LoopGain::Optional`]) and `pid_gains` /
//!    `pid_warm_start` (the convex PID design then warm-starts it). A chain of
//!    lead and lag stages needs only a [`ChainSpec`].
//! 2. In this file: `mod NAME;`, its type in the `pub use`, `NAME::ENTRY` in `CATALOG`.
//!
//! A family of structures named by a pattern (`tf<m>/<n>`) instead has its
//! [`FamilyEntry`] rows (pattern, description, an example name) in `FAMILIES`
//! and a parser that [`structure_from_name`] asks for names the catalog does
//! not hold.
//!
//! Parsing, series combination, the gain rules, error messages, the result
//! file and the exports then know it.

mod chain;
mod error;
mod lag;
mod lead;
mod leadlag;
mod leadlag2;
mod lowpass2;
mod notch;
mod param;
mod pd2;
mod pi;
mod pid1;
mod pid2;
mod pid2_dual;
mod pid2_std;
mod pid2z;
mod scale;
mod series;
mod tf;

pub use chain::{ChainSpec, LeadLagChain, LeadLagStage};
pub use error::StructureError;
pub use lowpass2::Lowpass2;
pub use notch::Notch;
pub use param::{check_values, parameter_unit, ParamSpec};
pub use pd2::Pd2;
pub use pi::Pi;
pub use pid1::Pid1;
pub use pid2::{Pid2, PidGains};
pub use pid2_dual::Pid2Dual;
pub use pid2_std::Pid2Std;
pub use pid2z::Pid2Zeros;
pub use scale::Scale;
pub use series::{Series, SHAPING_FREQUENCY_FACTORS};
pub use tf::{FixedOrder, MAX_ORDER};

use crate::controller::Controller;
use plant::{PlantError, Poly, TransferFunction};
use std::fmt;

/// How a structure carries the loop gain when combined in series: one part
/// carries it, every other part has unit gain, so the loop gain stays
/// identifiable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopGain {
    /// It carries a gain and has no gain-free form (the PID family): at most
    /// one such part in a series.
    Carries,
    /// It has a gain K that is fixed to 1 when another part carries the loop
    /// gain (the lead family); see [`Structure::without_gain`].
    Optional,
    /// It has no gain parameter (unit DC gain: notch, lowpass2): it combines freely.
    Absent,
}

/// A compensator structure: a map from a parameter vector (box-bounded, see
/// [`Structure::params`]) to a proper transfer function `C(s)`.
///
/// The optimizer uses only this trait; new structures plug in by implementing it.
pub trait Structure: Send + Sync + fmt::Debug {
    /// Short name, e.g. `"pid2"` or `"pid2+notch"`.
    fn name(&self) -> String;

    /// The parameters in order, with bounds and starting values already
    /// scaled to the plant.
    fn params(&self) -> Vec<ParamSpec>;

    /// `C(s)` for the parameter vector `p` (same order as [`Structure::params`]):
    /// proper, descending powers of s, monic denominator. Bounds are not enforced
    /// here, only physical validity (length, finiteness, positive frequencies, …).
    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError>;

    /// Number of measured signals the structure feeds back, one channel each
    /// (1: the link angle or the plant's output alone).
    fn channels(&self) -> usize {
        1
    }

    /// The controller for the parameter vector `p`: its feedback channels
    /// and reference path ([`Controller`]). Default: the
    /// one-degree-of-freedom controller `u = C·(r − y)` of
    /// [`Structure::transfer_function`]. A structure with several channels
    /// gives them here (and has no single transfer function).
    fn controller(&self, p: &[f64]) -> Result<Controller, PlantError> {
        Ok(Controller::single(self.transfer_function(p)?))
    }

    /// The formula shown to users, e.g. `"(Kp + Ki/s + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)"`.
    fn formula(&self) -> String;

    /// True when `C` has a pole at s = 0 for every parameter value (integral action,
    /// needed for zero steady-state error to a step).
    fn has_integrator(&self) -> bool;

    /// How this structure carries the loop gain in a series combination.
    fn loop_gain(&self) -> LoopGain;

    /// For [`LoopGain::Optional`]: the same structure with its gain fixed to 1
    /// (the gain parameter removed). `None` for the others.
    fn without_gain(&self) -> Option<Box<dyn Structure>> {
        None
    }

    /// Quantities derived from `p` that reports show after the parameters
    /// (e.g. a lead's zero, pole and phase): `(symbol, value, unit)`. `p` has
    /// the right length when this is called from [`Structure::describe`].
    fn derived(&self, _p: &[f64]) -> Vec<(String, f64, &'static str)> {
        Vec::new()
    }

    /// The PID gains equivalent to `p` when this structure is a PID with
    /// second-order filter in some coordinates (pid2, pid2z, or a series that
    /// starts with one); `None` for the others or a wrong length.
    fn pid_gains(&self, _p: &[f64]) -> Option<PidGains> {
        None
    }

    /// The parameter vector for PID gains `g` (the inverse of
    /// [`Structure::pid_gains`]; parameters that the gains do not fix take
    /// their starting values), used to start the search from the convex PID
    /// design; `None` for a structure without that mapping.
    fn pid_warm_start(&self, _g: &PidGains) -> Option<Vec<f64>> {
        None
    }

    /// True when the structure maps to and from PID gains (see
    /// [`Structure::pid_gains`]), so the convex PID design can warm-start it.
    fn has_pid_form(&self) -> bool {
        self.pid_gains(&self.initial_guess()).is_some()
    }

    /// Further starting points for the local search around a start `p` (the
    /// initial guess, or a warm start), each in another basin of the
    /// landscape. Default: none. A series moves the frequencies of its
    /// shaping parts ([`Series`]).
    fn start_variants(&self, _p: &[f64]) -> Vec<Vec<f64>> {
        Vec::new()
    }

    /// A physically sensible starting point, inside the bounds.
    fn initial_guess(&self) -> Vec<f64> {
        self.params().iter().map(|s| s.initial).collect()
    }

    /// Values for reports and export: `(symbol, value, unit)`, the parameters
    /// followed by the [`Structure::derived`] quantities. Empty when `p` has
    /// the wrong length.
    fn describe(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        let specs = self.params();
        if specs.len() != p.len() {
            return vec![];
        }
        let mut out: Vec<(String, f64, &'static str)> =
            specs.into_iter().zip(p).map(|(s, &v)| (s.symbol, v, s.unit)).collect();
        out.extend(self.derived(p));
        out
    }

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

/// One elementary structure offered to users: its name, a one-line description
/// and its constructor. Each structure's file defines its entry.
#[derive(Clone, Copy)]
pub struct CatalogEntry {
    /// Name as typed by users, e.g. `"pid2"`; the built structure's [`Structure::name`].
    pub name: &'static str,
    /// One-line description with the formula.
    pub description: &'static str,
    /// The structure with its bounds placed by a scale.
    pub build: fn(&Scale) -> Box<dyn Structure>,
}

/// Every elementary structure, in the order offered to users.
const CATALOG: &[CatalogEntry] = &[
    pid2::ENTRY,
    pid1::ENTRY,
    pid2_std::ENTRY,
    pid2z::ENTRY,
    pi::ENTRY,
    pd2::ENTRY,
    lead::ENTRY,
    lag::ENTRY,
    leadlag::ENTRY,
    leadlag2::ENTRY,
    notch::ENTRY,
    lowpass2::ENTRY,
    pid2_dual::ENTRY,
];

/// A family of elementary structures named by a pattern, e.g. `tf<m>/<n>`
/// (`tf3/3`, `tf2/3`, …): one row of the catalog offered to users.
#[derive(Clone, Copy)]
pub struct FamilyEntry {
    /// The names' pattern as shown to users, e.g. `"tf<m>/<n>"`.
    pub pattern: &'static str,
    /// One-line description with the formula.
    pub description: &'static str,
    /// A name of the family that builds, e.g. `"tf3/3"`.
    pub example: &'static str,
}

/// Every family, in the order offered to users (after the [`CATALOG`]).
const FAMILIES: &[FamilyEntry] = &tf::FAMILIES;

/// Names and one-line descriptions of the elementary structures, in the order
/// they are offered to users; a family appears once, by its pattern
/// (`tf<m>/<n>`, `tf<m>/<n>i`: not a name that builds, see
/// [`structure_examples`]). Any of them can be combined in series with `+`.
pub fn available_structures() -> Vec<(&'static str, &'static str)> {
    CATALOG
        .iter()
        .map(|e| (e.name, e.description))
        .chain(FAMILIES.iter().map(|f| (f.pattern, f.description)))
        .collect()
}

/// One name that builds per row of [`available_structures`], in the same
/// order: an elementary structure's name, a family's example (`tf3/3` for
/// `tf<m>/<n>`).
pub fn structure_examples() -> Vec<&'static str> {
    CATALOG.iter().map(|e| e.name).chain(FAMILIES.iter().map(|f| f.example)).collect()
}

/// The names and patterns of [`available_structures`].
fn catalog_names() -> Vec<&'static str> {
    available_structures().into_iter().map(|(n, _)| n).collect()
}

/// The elementary structure named `part` (lower-cased and trimmed), from the
/// catalog or a family; `input` is the whole name, for the error.
fn elementary(part: &str, input: &str, scale: &Scale) -> Result<Box<dyn Structure>, StructureError> {
    if let Some(e) = CATALOG.iter().find(|e| e.name == part) {
        return Ok((e.build)(scale));
    }
    match tf::from_name(part, scale) {
        Some(Ok(s)) => Ok(Box::new(s)),
        Some(Err(reason)) => Err(StructureError::BadFamilyName {
            part: part.to_string(),
            input: input.to_string(),
            reason,
            rule: tf::NAME_RULE,
        }),
        None => Err(StructureError::Unknown {
            part: part.to_string(),
            input: input.to_string(),
            available: catalog_names(),
        }),
    }
}

/// The second-order filter `1/(s²/ωf² + 2ζ·s/ωf + 1)` as `ωf²/(s² + 2ζωf·s + ωf²)`:
/// returns the numerator gain `ωf²` and the monic denominator.
pub(crate) fn filter2(wf: f64, zeta: f64) -> (f64, Poly) {
    (wf * wf, Poly::from_coeffs(vec![1.0, 2.0 * zeta * wf, wf * wf]))
}

/// The polynomial `s`.
pub(crate) fn s_poly() -> Poly {
    Poly::from_coeffs(vec![1.0, 0.0])
}

/// Build a structure from its name, with bounds placed by `scale`.
///
/// `name` is an elementary name (see [`available_structures`]; a family's
/// name such as `tf3/3`, `tf2/3i`) or a series
/// combination `"a+b+c"` (case and surrounding spaces ignored), whose transfer
/// function is the product of the parts'. In a combination the loop gain is
/// carried by one part (see [`LoopGain`]): by the part that carries its own
/// gain (the PID family, `tf<m>/<n>`; at most one allowed) if there is one, otherwise by
/// the first part with an optional gain (the lead family); every other part
/// with an optional gain is then gain-free (K = 1, unit DC gain). Parts without
/// a gain (notch, lowpass2) combine freely.
pub fn structure_from_name(name: &str, scale: &Scale) -> Result<Box<dyn Structure>, StructureError> {
    scale.validate()?;
    let input = name.trim().to_lowercase();
    let mut parts: Vec<Box<dyn Structure>> = Vec::new();
    for part in input.split('+').map(str::trim) {
        if part.is_empty() {
            return Err(StructureError::Empty { input: name.to_string() });
        }
        parts.push(elementary(part, &input, scale)?);
    }
    if parts.len() == 1 {
        return Ok(parts.pop().expect("one part"));
    }
    if let Some(p) = parts.iter().find(|p| p.channels() > 1) {
        return Err(StructureError::SeveralChannels {
            input: input.clone(),
            part: p.name(),
            channels: p.channels(),
        });
    }
    let carriers: Vec<String> =
        parts.iter().filter(|s| s.loop_gain() == LoopGain::Carries).map(|s| s.name()).collect();
    if carriers.len() > 1 {
        let by_role = |role: fn(LoopGain) -> bool| -> Vec<&'static str> {
            let unit = Scale { w_ref_rad_s: 1.0, gain_ref: 1.0 };
            catalog_names()
                .into_iter()
                .zip(structure_examples())
                .filter(|(_, example)| {
                    structure_from_name(example, &unit)
                        .is_ok_and(|s| s.channels() == 1 && role(s.loop_gain()))
                })
                .map(|(name, _)| name)
                .collect()
        };
        return Err(StructureError::SeveralGains {
            input,
            first: carriers[0].clone(),
            second: carriers[1].clone(),
            with_gain: by_role(|g| g == LoopGain::Carries),
            gain_free: by_role(|g| g != LoopGain::Carries),
        });
    }
    let mut gain_taken = !carriers.is_empty();
    let parts: Vec<Box<dyn Structure>> = parts
        .into_iter()
        .map(|s| {
            if s.loop_gain() != LoopGain::Optional {
                return s;
            }
            let keep = !gain_taken;
            gain_taken = true;
            if keep {
                s
            } else {
                s.without_gain().unwrap_or(s)
            }
        })
        .collect();
    Ok(Box::new(Series::new(parts)))
}

/// Helpers shared by the structures' unit tests.
#[cfg(test)]
pub(crate) mod test_util {
    use super::*;

    /// The scale w_ref = 1 rad/s, gain_ref = 1.
    pub fn unit_scale() -> Scale {
        Scale::new(1.0, 1.0).unwrap()
    }

    /// The structure named `name` on the unit scale.
    pub fn build(name: &str) -> Box<dyn Structure> {
        structure_from_name(name, &unit_scale()).unwrap()
    }

    /// Coefficients equal to 1e-12 relative.
    pub fn assert_coeffs(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len(), "got {got:?}, want {want:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "got {got:?}, want {want:?}");
        }
    }

    /// The transfer function of `name` at `p` has numerator `num` and denominator `den`.
    pub fn assert_tf(name: &str, p: &[f64], num: &[f64], den: &[f64]) {
        let c = build(name).transfer_function(p).unwrap();
        assert_coeffs(c.num().coeffs(), num);
        assert_coeffs(c.den().coeffs(), den);
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;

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
        let mut v: Vec<String> = structure_examples().iter().map(|n| n.to_string()).collect();
        v.extend(
            [
                "pid2+notch",
                "pid2+notch+lowpass2",
                "pid1+lead",
                "leadlag+notch",
                "pi+lag+notch+notch",
                "tf0/1",
                "tf1/1i",
                "tf1/2",
                "tf2/2",
                "tf2/2i",
                "tf4/4",
                "tf5/7i",
                "tf8/8",
                "tf8/8i",
                "tf3/3+notch",
                "notch+tf4/5i",
                "lead+tf2/3",
            ]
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
                // Every channel of the controller (one for the one-channel
                // structures, whose transfer function it is).
                let k = s.controller(&p).unwrap();
                assert_eq!(k.feedback().len(), s.channels(), "{name}");
                if s.channels() == 1 {
                    assert_eq!(Some(&s.transfer_function(&p).unwrap()), k.as_single(), "{name}");
                }
                for c in k.feedback() {
                    assert!(c.is_proper(), "{name} at {p:?}: {c}");
                    assert_eq!(c.den().lead(), 1.0, "{name}: monic denominator");
                }
                let c = &k.feedback()[0];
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
            ("tf3/3", false),
            ("tf2/3i", true),
            ("tf1/1i", true),
            ("notch+tf2/2", false),
        ] {
            assert_eq!(build(name).has_integrator(), want, "{name}");
        }
    }

    #[test]
    fn catalog_names_are_the_structures_names() {
        for e in CATALOG {
            assert_eq!((e.build)(&unit_scale()).name(), e.name);
        }
        for f in FAMILIES {
            assert_eq!(build(f.example).name(), f.example);
        }
        assert_eq!(structure_examples().len(), available_structures().len());
    }

    #[test]
    fn several_gains_lists_the_roles_from_the_catalog() {
        let e = structure_from_name("pid2z+pd2", &unit_scale()).unwrap_err().to_string();
        assert!(
            e.contains(
                "combine at most one of pid2, pid1, pid2-std, pid2z, pi, pd2, tf<m>/<n>, tf<m>/<n>i \
                 with gain-free parts (lead, lag, leadlag, leadlag2, notch, lowpass2)"
            ),
            "{e}"
        );
    }
}
