//! `tf<m>/<n>` and `tf<m>/<n>i`: the general fixed-order controller, numerator
//! degree m, denominator degree n (0 ≤ m ≤ n, 1 ≤ n ≤ [`MAX_ORDER`]), with
//! integral action (`i`: one of the n poles at s = 0) or without:
//!
//! `C(s) = K · Πᵢ(s²/ωzᵢ² + 2ζzᵢ·s/ωzᵢ + 1) · (1 + σz·s/ωzr) / ([s·] Πⱼ(s²/ωpⱼ² + 2ζpⱼ·s/ωpⱼ + 1) · (s/ωpr + 1))`
//!
//! with ⌊m/2⌋ quadratic zero factors and the real one when m is odd, and the
//! n poles (n − 1 besides s = 0 with `i`) as ⌊·/2⌋ quadratic factors and the
//! real one when that count is odd. Every factor has unit DC gain, so
//! `K = C(0)` (in the plant-inverse unit, like `Kp`), or `K = lim s·C(s)`
//! with integral action (per second, like `Ki`).
//!
//! Why these coordinates — the optimizer searches a box, each parameter on
//! a log or a linear scale:
//! - **Poles stable by construction.** ωp, ωpr are log-scaled over the
//!   catalog's frequency range and ζp ∈ [0.05, 2] (the catalog's damping
//!   range): every point of the box is a controller with its poles in the
//!   open left half-plane (ζp ∈ [1, 2] gives real pairs with a ratio up to
//!   (2 + √3)² ≈ 13.9).
//! - **Zeros anywhere.** A quadratic zero factor has a signed damping
//!   ζz ∈ [−2, 2] (linear) and a log-scaled ωz: |ζz| < 1 is a complex pair
//!   at ωz, in the right half-plane for ζz < 0 (what good controllers for
//!   two-mass plants use); |ζz| ≥ 1 a real pair of one sign, ζz = 0 a pair on
//!   the jω axis. The path from a left- to a right-half-plane pair is a
//!   straight line through ζz = 0, no coordinate singular on the way.
//! - **The real zero** is `1 + σz·s/ωzr`, at s = −ωzr/σz: ωzr log-scaled, the
//!   sign σz ∈ [−1, 1] linear (σz = 1 a left-, σz = −1 a right-half-plane
//!   zero at ωzr; |σz| < 1 moves it out to ωzr/|σz|, σz = 0 removes it). A
//!   single signed time constant τ = σz/ωzr searched linearly would put
//!   every zero above a tenth of the plant's frequency scale into the 1 % of
//!   its range around τ = 0, which the local search's first step (5 % of
//!   the range) jumps across; the price of the log resolution is one
//!   redundant direction (σz and ωzr scaled together).
//! - **Opposite-sign real pairs** (one zero in each half-plane) are left
//!   out of the quadratic factors: such a factor has a negative constant
//!   term relative to its s² term, so the controller's gain above it has the
//!   opposite sign of its DC gain, and no box of log-scaled frequencies
//!   passes continuously from one sign to the other (the path goes through a
//!   zero at infinity). With every factor normalized to unit DC gain the
//!   sign of the leading coefficient is that of σz: an odd m reaches every
//!   real zero pattern (three real zeros always include a same-sign pair for
//!   a quadratic, and the third takes σz's sign); an even m has an even
//!   number of right-half-plane real zeros. A design that needs the gain
//!   sign to flip above the zeros uses an odd m (`tf3/3` rather than `tf2/2`).
//! - **K positive and log-scaled** like the other structures' gains
//!   ([`LoopGain::Carries`]): `tf3/3+notch` combines, `tf3/3+pid2` is refused.
//!
//! The quadratic factors are interchangeable (the box holds each controller
//! once per ordering of them); the search does not mind.

use super::param::{check_values, ParamSpec};
use super::{FamilyEntry, LoopGain, Scale, Structure, SHAPING_FREQUENCY_FACTORS};
use plant::{check_finite, check_positive, Complex64, PlantError, Poly, TransferFunction};

/// The largest denominator degree n of `tf<m>/<n>`.
pub const MAX_ORDER: usize = 8;

/// The naming rule of the family, as error messages state it.
pub(super) const NAME_RULE: &str =
    "a general controller is named tf<m>/<n> or tf<m>/<n>i (integral action), with \
     whole numbers 0 ≤ m ≤ n and 1 ≤ n ≤ 8 (e.g. tf3/3, tf2/3, tf2/2i)";

/// The catalog rows of the family, each with a name it builds.
pub(super) const FAMILIES: [FamilyEntry; 2] = [
    FamilyEntry {
        pattern: "tf<m>/<n>",
        description:
            "general controller, numerator degree m ≤ n ≤ 8: K·Π(s²/ωz² + 2ζz s/ωz + 1)(1 + σz s/ωzr) / \
                      (Π(s²/ωp² + 2ζp s/ωp + 1)(s/ωpr + 1)), zeros anywhere, poles stable",
        example: "tf3/3",
    },
    FamilyEntry {
        pattern: "tf<m>/<n>i",
        description: "tf<m>/<n> with one of its n poles at s = 0 (integral action), e.g. tf2/3i",
        example: "tf2/3i",
    },
];

/// The structure named `part` (lower-cased, trimmed) when it is a name of the
/// family: `None` when it does not start with `tf`, an error (the reason,
/// without the rule) when it does but is not well formed.
pub(super) fn from_name(part: &str, scale: &Scale) -> Option<Result<FixedOrder, String>> {
    let rest = part.strip_prefix("tf")?;
    let (rest, integral) = match rest.strip_suffix('i') {
        Some(r) => (r, true),
        None => (rest, false),
    };
    let degree = |t: &str, what: &str| -> Result<usize, String> {
        let canonical =
            !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit()) && (t == "0" || !t.starts_with('0'));
        if !canonical {
            return Err(format!(
                "the {what} degree '{t}' is not a whole number written without leading zeros"
            ));
        }
        t.parse().map_err(|_| format!("the {what} degree {t} is too large"))
    };
    let parsed = match rest.split_once('/') {
        None => Err("expected '/' between the numerator and the denominator degree".to_string()),
        Some((m, n)) => degree(m, "numerator").and_then(|m| Ok((m, degree(n, "denominator")?))),
    };
    Some(parsed.and_then(|(m, n)| FixedOrder::new(m, n, integral, *scale)))
}

/// `tf<m>/<n>` or `tf<m>/<n>i` with its bounds placed by a [`Scale`].
#[derive(Debug, Clone, PartialEq)]
pub struct FixedOrder {
    m: usize,
    n: usize,
    integral: bool,
    scale: Scale,
}

/// What the initial guess does with each factor (see [`FixedOrder::guess`]).
struct Guess {
    /// Per numerator quadratic: (ωz, ζz), rad/s.
    zero_quads: Vec<(f64, f64)>,
    /// The real zero's (ωzr rad/s, σz), when m is odd.
    zero_real: Option<(f64, f64)>,
    /// Per denominator quadratic: (ωp, ζp), rad/s.
    pole_quads: Vec<(f64, f64)>,
    /// The real pole ωpr (rad/s), when the pole count besides s = 0 is odd.
    pole_real: Option<f64>,
}

/// The factor `s²/ω² + 2ζ·s/ω + 1` as coefficients.
fn quad_factor(w: f64, zeta: f64) -> Poly {
    Poly::from_coeffs(vec![1.0 / (w * w), 2.0 * zeta / w, 1.0])
}

/// The roots of a quadratic factor.
enum QuadRoots {
    /// A complex pair: natural frequency (rad/s) and damping ratio.
    Pair(f64, f64),
    /// Two real roots (rad/s).
    Real(f64, f64),
}

/// The roots of `s²/ω² + 2ζ·s/ω + 1`: a complex pair (natural frequency ω,
/// damping ζ) when |ζ| < 1, else the two real roots `ω·(−ζ ∓ √(ζ² − 1))`.
fn quad_roots(w: f64, zeta: f64) -> QuadRoots {
    if zeta.abs() < 1.0 {
        QuadRoots::Pair(w, zeta)
    } else {
        let d = (zeta * zeta - 1.0).sqrt();
        QuadRoots::Real(w * (-zeta - d), w * (-zeta + d))
    }
}

impl FixedOrder {
    /// `tf<m>/<n>` (`integral`: `tf<m>/<n>i`) with bounds placed by `scale`;
    /// an error saying which degree breaks the rule
    /// (0 ≤ m ≤ n, 1 ≤ n ≤ [`MAX_ORDER`]).
    pub fn new(m: usize, n: usize, integral: bool, scale: Scale) -> Result<FixedOrder, String> {
        if n == 0 {
            return Err("the denominator degree must be at least 1".into());
        }
        if n > MAX_ORDER {
            return Err(format!("denominator degree {n} exceeds the largest, {MAX_ORDER}"));
        }
        if m > n {
            return Err(format!(
                "numerator degree {m} exceeds denominator degree {n} (the controller must be proper)"
            ));
        }
        Ok(FixedOrder { m, n, integral, scale })
    }

    /// Numerator quadratic factors.
    fn zero_quads(&self) -> usize {
        self.m / 2
    }

    /// Whether the numerator has the real factor.
    fn has_zero_real(&self) -> bool {
        self.m % 2 == 1
    }

    /// Poles besides the one at s = 0.
    fn free_poles(&self) -> usize {
        self.n - usize::from(self.integral)
    }

    /// Denominator quadratic factors.
    fn pole_quads(&self) -> usize {
        self.free_poles() / 2
    }

    /// Whether the denominator has the real factor.
    fn has_pole_real(&self) -> bool {
        self.free_poles() % 2 == 1
    }

    /// `base` with the factor number `i` (from 1) when there are several.
    fn tag(base: &str, i: usize, count: usize) -> String {
        if count > 1 {
            format!("{base}{i}")
        } else {
            base.to_string()
        }
    }

    /// The starting shape, in rad/s: a lead at the plant's frequency W
    /// (`Scale::w_ref_rad_s`) — without integral action the real zero at W/3
    /// when m is odd (about +72° at W), else a quadratic at W with ζz = 0.7
    /// (+90°); with it a quadratic at W/3 with ζz = 0.7 (a PID shape, about
    /// +62° at W), or for m = 1 the real zero at W/3 (a PI shape) — in series
    /// with roll-off poles above W (ζp = 0.7, the j-th quadratic at
    /// 10·√2^(j−1)·W, the real pole at 10·W). Every further zero factor
    /// starts on a pole factor's frequency (and damping), so those pairs
    /// nearly cancel: the shape is the lead's, and the search is free to
    /// pull them apart.
    fn guess(&self) -> Guess {
        let w = self.scale.w_ref_rad_s;
        let pole_quads: Vec<(f64, f64)> =
            (0..self.pole_quads()).map(|j| (10.0 * w * 2f64.sqrt().powi(j as i32), 0.7)).collect();
        let pole_real = self.has_pole_real().then_some(10.0 * w);
        // Which factor is the lead: the real zero, or the first quadratic.
        let real_leads = self.has_zero_real() && (!self.integral || self.m == 1);
        let mut zero_quads = Vec::new();
        let mut spare_poles = pole_quads.iter().copied();
        for i in 0..self.zero_quads() {
            if i == 0 && !real_leads {
                zero_quads.push((if self.integral { w / 3.0 } else { w }, 0.7));
            } else {
                zero_quads.push(spare_poles.next().unwrap_or((10.0 * w, 0.7)));
            }
        }
        // A real zero at W/3 is σz = 1/2 at ωzr = W/6: the search can move
        // σz either way without meeting its bound.
        let zero_real = self.has_zero_real().then(|| {
            if real_leads {
                (w / 6.0, 0.5)
            } else {
                (pole_real.unwrap_or(10.0 * w), 1.0)
            }
        });
        Guess { zero_quads, zero_real, pole_quads, pole_real }
    }

    /// The index in the parameter vector of the lead factor's frequency and
    /// damping or sign (see [`FixedOrder::guess`]); `None` for m = 0.
    fn lead_factor(&self) -> Option<(usize, usize)> {
        let real_leads = self.has_zero_real() && (!self.integral || self.m == 1);
        if self.m == 0 {
            None
        } else if real_leads {
            let at = 1 + 2 * self.zero_quads();
            Some((at, at + 1))
        } else {
            Some((1, 2))
        }
    }

    /// `C(jω)/K`: the shape at `p` (the parameter vector, K ignored).
    fn shape_at(&self, p: &[f64], w_rad_s: f64) -> Complex64 {
        let s = Complex64::new(0.0, w_rad_s);
        let quad = |w: f64, z: f64| s * s / (w * w) + s * (2.0 * z / w) + 1.0;
        let mut at = 1;
        let mut c = Complex64::new(1.0, 0.0);
        for _ in 0..self.zero_quads() {
            c *= quad(p[at], p[at + 1]);
            at += 2;
        }
        if self.has_zero_real() {
            c *= s * (p[at + 1] / p[at]) + 1.0;
            at += 2;
        }
        for _ in 0..self.pole_quads() {
            c /= quad(p[at], p[at + 1]);
            at += 2;
        }
        if self.has_pole_real() {
            c /= s / p[at] + 1.0;
        }
        if self.integral {
            c /= s;
        }
        c
    }

    /// The parameter specs starting at `g`, K at its constructor's start.
    fn specs(&self, g: &Guess) -> Vec<ParamSpec> {
        let s = &self.scale;
        let w = s.w_ref_rad_s;
        let k = if self.integral {
            ParamSpec { name: "k".into(), symbol: "K".into(), ..ParamSpec::integral_gain(s) }
        } else {
            ParamSpec::gain(s, "k", "K")
        };
        let mut out = vec![k];
        let nq = g.zero_quads.len();
        for (i, &(wz, zz)) in g.zero_quads.iter().enumerate() {
            let t = |b: &str| Self::tag(b, i + 1, nq);
            out.push(ParamSpec::frequency(s, &format!("{}_rad_s", t("wz")), &t("ωz"), wz / w));
            out.push(ParamSpec::new(&t("zz"), &t("ζz"), "", (-2.0, 2.0), false, zz));
        }
        if let Some((wzr, sz)) = g.zero_real {
            out.push(ParamSpec::frequency(s, "wzr_rad_s", "ωzr", wzr / w));
            out.push(ParamSpec::new("sz", "σz", "", (-1.0, 1.0), false, sz));
        }
        let np = g.pole_quads.len();
        for (j, &(wp, zp)) in g.pole_quads.iter().enumerate() {
            let t = |b: &str| Self::tag(b, j + 1, np);
            out.push(ParamSpec::frequency(s, &format!("{}_rad_s", t("wp")), &t("ωp"), wp / w));
            out.push(ParamSpec::damping(&t("zp"), &t("ζp"), zp));
        }
        if let Some(wpr) = g.pole_real {
            out.push(ParamSpec::frequency(s, "wpr_rad_s", "ωpr", wpr / w));
        }
        out
    }

    /// The factor strings of the formula: `(quadratic)` or `Πᵢ(quadratic)`.
    fn quad_text(count: usize, w: &str, z: &str) -> String {
        match count {
            0 => String::new(),
            1 => format!("(s²/{w}² + 2{z}·s/{w} + 1)"),
            c => format!("Π[i=1..{c}](s²/{w}i² + 2{z}i·s/{w}i + 1)"),
        }
    }

    /// `p` with K rescaled so that |C(jW)| is what it is at `reference`.
    fn keep_gain_at_w(&self, reference: &[f64], mut p: Vec<f64>) -> Vec<f64> {
        let w = self.scale.w_ref_rad_s;
        let (before, after) = (self.shape_at(reference, w).norm(), self.shape_at(&p, w).norm());
        if before.is_finite() && after.is_finite() && after > 0.0 {
            let k = &self.params()[0];
            p[0] = (reference[0] * before / after).clamp(k.lower, k.upper);
        }
        p
    }
}

impl Structure for FixedOrder {
    fn name(&self) -> String {
        format!("tf{}/{}{}", self.m, self.n, if self.integral { "i" } else { "" })
    }

    /// K, the zero factors (ωzᵢ, ζzᵢ, then ωzr, σz), the pole factors (ωpⱼ,
    /// ζpⱼ, then ωpr). Quadratic factors are numbered from 1 when there are
    /// several. The starting K puts |C(jW)| at the scale's gain, the loop
    /// gain 1 at W.
    fn params(&self) -> Vec<ParamSpec> {
        let g = self.guess();
        let mut specs = self.specs(&g);
        let p: Vec<f64> = specs.iter().map(|s| s.initial).collect();
        let shape = self.shape_at(&p, self.scale.w_ref_rad_s).norm();
        if shape.is_finite() && shape > 0.0 {
            specs[0].initial = (self.scale.gain_ref / shape).clamp(specs[0].lower, specs[0].upper);
        }
        specs
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let specs = self.params();
        let p = check_values(&self.name(), &specs, p)?;
        let k = check_positive(&specs[0].name, p[0])?;
        let mut num = Poly::constant(1.0);
        let mut den = if self.integral { super::s_poly() } else { Poly::constant(1.0) };
        // The denominator's DC normalization, Πωp²·ωpr, moves to the numerator
        // so that the denominator is monic.
        let mut gain = k;
        let mut at = 1;
        for _ in 0..self.zero_quads() {
            let w = check_positive(&specs[at].name, p[at])?;
            let z = check_finite(&specs[at + 1].name, p[at + 1])?;
            num = num.mul(&quad_factor(w, z));
            at += 2;
        }
        if self.has_zero_real() {
            let w = check_positive(&specs[at].name, p[at])?;
            let sz = check_finite(&specs[at + 1].name, p[at + 1])?;
            num = num.mul(&Poly::from_coeffs(vec![sz / w, 1.0]));
            at += 2;
        }
        for _ in 0..self.pole_quads() {
            let w = check_positive(&specs[at].name, p[at])?;
            let z = check_positive(&specs[at + 1].name, p[at + 1])?;
            den = den.mul(&Poly::from_coeffs(vec![1.0, 2.0 * z * w, w * w]));
            gain *= w * w;
            at += 2;
        }
        if self.has_pole_real() {
            let w = check_positive(&specs[at].name, p[at])?;
            den = den.mul(&Poly::from_coeffs(vec![1.0, w]));
            gain *= w;
        }
        TransferFunction::from_polys(num.scale(gain), den)
    }

    fn formula(&self) -> String {
        let mut num = vec!["K".to_string()];
        num.push(Self::quad_text(self.zero_quads(), "ωz", "ζz"));
        if self.has_zero_real() {
            num.push("(1 + σz·s/ωzr)".into());
        }
        let mut den = Vec::new();
        if self.integral {
            den.push("s".to_string());
        }
        den.push(Self::quad_text(self.pole_quads(), "ωp", "ζp"));
        if self.has_pole_real() {
            den.push("(s/ωpr + 1)".into());
        }
        let factors = |v: Vec<String>| v.into_iter().filter(|f| !f.is_empty()).collect::<Vec<_>>();
        let den = factors(den);
        let den = if den.len() > 1 { format!("({})", den.join("·")) } else { den.join("") };
        format!("{} / {den}", factors(num).join("·"))
    }

    fn has_integrator(&self) -> bool {
        self.integral
    }

    fn loop_gain(&self) -> LoopGain {
        LoopGain::Carries
    }

    /// The zeros, then the poles, numbered in factor order: a complex pair
    /// (roots k and k+1) as its natural frequency `ωn(zk,zk+1)` (rad/s) and
    /// damping `ζ(zk,zk+1)` (negative: a right-half-plane pair), a real root
    /// as its location `zk` (rad/s, signed: positive is the right
    /// half-plane); poles likewise as `p…`, the integrator as `p1` = 0. A
    /// real zero at infinity (σz = 0) is not listed.
    fn derived(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        fn push_quad(out: &mut Vec<(String, f64, &'static str)>, r: &str, k: &mut usize, w: f64, z: f64) {
            match quad_roots(w, z) {
                QuadRoots::Pair(w, z) => {
                    out.push((format!("ωn({r}{},{r}{})", *k, *k + 1), w, "rad/s"));
                    out.push((format!("ζ({r}{},{r}{})", *k, *k + 1), z, ""));
                }
                QuadRoots::Real(a, b) => {
                    out.push((format!("{r}{}", *k), a, "rad/s"));
                    out.push((format!("{r}{}", *k + 1), b, "rad/s"));
                }
            }
            *k += 2;
        }
        let mut out = Vec::new();
        let (mut kz, mut at) = (1, 1);
        for _ in 0..self.zero_quads() {
            push_quad(&mut out, "z", &mut kz, p[at], p[at + 1]);
            at += 2;
        }
        if self.has_zero_real() {
            if p[at + 1] != 0.0 {
                out.push((format!("z{kz}"), -p[at] / p[at + 1], "rad/s"));
            }
            at += 2;
        }
        let mut kp = 1;
        if self.integral {
            out.push(("p1".into(), 0.0, "rad/s"));
            kp = 2;
        }
        for _ in 0..self.pole_quads() {
            push_quad(&mut out, "p", &mut kp, p[at], p[at + 1]);
            at += 2;
        }
        if self.has_pole_real() {
            out.push((format!("p{kp}"), -p[at], "rad/s"));
        }
        out
    }

    /// From a start `p`: the lead factor's frequency (see the initial
    /// guess) at [`SHAPING_FREQUENCY_FACTORS`] times its value in `p`
    /// (lower: where the flexible arm's pendulum mode sits), and the lead's
    /// zeros mirrored into the right half-plane (ζz or σz negated: the same
    /// |C(jω)|, the non-minimum-phase basin); K rescaled in each so that
    /// |C(jW)| stays as at `p`. None for m = 0 or a `p` of the wrong length.
    fn start_variants(&self, p: &[f64]) -> Vec<Vec<f64>> {
        let specs = self.params();
        let Some((wi, zi)) = self.lead_factor() else { return Vec::new() };
        if p.len() != specs.len() || self.transfer_function(p).is_err() {
            return Vec::new();
        }
        let mut out = Vec::new();
        for f in SHAPING_FREQUENCY_FACTORS {
            let mut v = p.to_vec();
            v[wi] = (p[wi] * f).clamp(specs[wi].lower, specs[wi].upper);
            out.push(self.keep_gain_at_w(p, v));
        }
        let mut v = p.to_vec();
        v[zi] = (-p[zi]).clamp(specs[zi].lower, specs[zi].upper);
        out.push(self.keep_gain_at_w(p, v));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::test_util::{assert_coeffs, assert_tf, build, unit_scale};
    use crate::structure::{parameter_unit, structure_from_name, StructureError};

    /// The derived value named `name`.
    fn derived(st: &dyn Structure, p: &[f64], name: &str) -> f64 {
        let d = st.derived(p);
        d.iter().find(|x| x.0 == name).unwrap_or_else(|| panic!("no {name} in {d:?}")).1
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn tf1_2_by_hand() {
        // K = 2, ωzr = 4, σz = 1, ωp = 10, ζp = 0.5:
        // C = 2·(1 + s/4)/(s²/100 + 2·0.5·s/10 + 1) = 200·(s/4 + 1)/(s² + 10 s + 100)
        //   = (50 s + 200)/(s² + 10 s + 100).
        let p = [2.0, 4.0, 1.0, 10.0, 0.5];
        assert_tf("tf1/2", &p, &[50.0, 200.0], &[1.0, 10.0, 100.0]);
        let st = build("tf1/2");
        let names: Vec<String> = st.params().into_iter().map(|s| s.name).collect();
        assert_eq!(names, ["k", "wzr_rad_s", "sz", "wp_rad_s", "zp"]);
        assert_eq!(st.formula(), "K·(1 + σz·s/ωzr) / (s²/ωp² + 2ζp·s/ωp + 1)");
        // zero at −ωzr/σz = −4; poles −5 ± j5√3 (ωn 10, ζ 0.5)
        assert_eq!(derived(st.as_ref(), &p, "z1"), -4.0);
        assert_eq!(derived(st.as_ref(), &p, "ωn(p1,p2)"), 10.0);
        assert_eq!(derived(st.as_ref(), &p, "ζ(p1,p2)"), 0.5);
        assert!(!st.has_integrator());
    }

    #[test]
    fn tf2_2i_by_hand() {
        // K = 3, ωz = 2, ζz = −0.25 (a right-half-plane pair), ωpr = 5:
        // C = 3·(s²/4 − 0.25 s + 1)/(s·(s/5 + 1)) = 15·(s²/4 − s/4 + 1)/(s² + 5 s)
        //   = (3.75 s² − 3.75 s + 15)/(s² + 5 s).
        let p = [3.0, 2.0, -0.25, 5.0];
        assert_tf("tf2/2i", &p, &[3.75, -3.75, 15.0], &[1.0, 5.0, 0.0]);
        let st = build("tf2/2i");
        assert!(st.has_integrator());
        assert_eq!(st.formula(), "K·(s²/ωz² + 2ζz·s/ωz + 1) / (s·(s/ωpr + 1))");
        let units: Vec<&str> = st.params().iter().map(|s| s.unit).collect();
        assert_eq!(units, ["1/s", "rad/s", "", "rad/s"]);
        assert_eq!(derived(st.as_ref(), &p, "ωn(z1,z2)"), 2.0);
        assert_eq!(derived(st.as_ref(), &p, "ζ(z1,z2)"), -0.25);
        assert_eq!(derived(st.as_ref(), &p, "p1"), 0.0);
        assert_eq!(derived(st.as_ref(), &p, "p2"), -5.0);
        // The zeros 1/4 ± j·√15/4·… lie in the right half-plane: s² − s + 4 = 0, s = (1 ± j√15)/2.
        for z in st.transfer_function(&p).unwrap().zeros().unwrap() {
            assert!((z.re - 0.5).abs() < 1e-12 && (z.im.abs() - 15f64.sqrt() / 2.0).abs() < 1e-12, "{z}");
        }
    }

    #[test]
    fn tf3_3_by_hand_with_real_pairs_and_a_right_half_plane_zero() {
        // K = 1, ωz = 1, ζz = 2 (real pair at −2 ∓ √3), ωzr = 2, σz = −1 (zero at +2),
        // ωp = 3, ζp = 1 (double pole at −3), ωpr = 4. The denominator's DC gain
        // 3²·4 = 36 moves to the numerator:
        // num = 36·(s² + 4 s + 1)·(1 − s/2) = 36·(−0.5 s³ − s² + 3.5 s + 1)
        //     = −18 s³ − 36 s² + 126 s + 36;
        // den = (s² + 6 s + 9)(s + 4) = s³ + 10 s² + 33 s + 36.
        let p = [1.0, 1.0, 2.0, 2.0, -1.0, 3.0, 1.0, 4.0];
        assert_tf("tf3/3", &p, &[-18.0, -36.0, 126.0, 36.0], &[1.0, 10.0, 33.0, 36.0]);
        let st = build("tf3/3");
        let s3 = 3f64.sqrt();
        assert!(close(derived(st.as_ref(), &p, "z1"), -2.0 - s3));
        assert!(close(derived(st.as_ref(), &p, "z2"), -2.0 + s3));
        assert_eq!(derived(st.as_ref(), &p, "z3"), 2.0);
        assert_eq!(derived(st.as_ref(), &p, "p1"), -3.0);
        assert_eq!(derived(st.as_ref(), &p, "p2"), -3.0);
        assert_eq!(derived(st.as_ref(), &p, "p3"), -4.0);
        // σz = 0 removes the real zero: no z3 listed, numerator degree 2.
        let q = [1.0, 1.0, 2.0, 2.0, 0.0, 3.0, 1.0, 4.0];
        assert!(st.derived(&q).iter().all(|d| d.0 != "z3"));
        assert_eq!(st.transfer_function(&q).unwrap().num().degree(), 2);
    }

    #[test]
    fn a_pure_lowpass_and_numbered_factors() {
        // tf0/1: K/(s/ωpr + 1) = K·ωpr/(s + ωpr); K = 2, ωpr = 5 → 10/(s + 5).
        assert_tf("tf0/1", &[2.0, 5.0], &[10.0], &[1.0, 5.0]);
        assert_eq!(build("tf0/1").formula(), "K / (s/ωpr + 1)");
        // tf1/1i: the PI K·(1 + σz·s/ωzr)/s.
        assert_tf("tf1/1i", &[2.0, 4.0, 1.0], &[0.5, 2.0], &[1.0, 0.0]);
        let st = build("tf4/5i");
        let names: Vec<String> = st.params().into_iter().map(|s| s.symbol).collect();
        assert_eq!(names, ["K", "ωz1", "ζz1", "ωz2", "ζz2", "ωp1", "ζp1", "ωp2", "ζp2"]);
        assert_eq!(
            st.formula(),
            "K·Π[i=1..2](s²/ωzi² + 2ζzi·s/ωzi + 1) / (s·Π[i=1..2](s²/ωpi² + 2ζpi·s/ωpi + 1))"
        );
        // tf4/5i at ωz = 1, 2 (ζz 0.5, −0.5), ωp = 1, 2 (ζp 0.5): the first
        // zero pair cancels the first pole pair, the second is mirrored:
        // C = K·(s²/4 − s/2 + 1)/(s·(s²/4 + s/2 + 1)) = K·(s² − 2 s + 4)/(s³ + 2 s² + 4 s)·(1·4/4)…
        // with the monic denominator: num = K·1·4·(s² + s + 1)(s²/4 − s/2 + 1),
        // den = s(s² + s + 1)(s² + 2 s + 4); K = 1.
        let c = st.transfer_function(&[1.0, 1.0, 0.5, 2.0, -0.5, 1.0, 0.5, 2.0, 0.5]).unwrap();
        let want_num = Poly::from_coeffs(vec![4.0, 4.0, 4.0]).mul(&Poly::from_coeffs(vec![0.25, -0.5, 1.0]));
        let want_den =
            Poly::from_coeffs(vec![1.0, 1.0, 1.0, 0.0]).mul(&Poly::from_coeffs(vec![1.0, 2.0, 4.0]));
        assert_coeffs(c.num().coeffs(), want_num.coeffs());
        assert_coeffs(c.den().coeffs(), want_den.coeffs());
    }

    /// Pseudo-random points of the box (log or linear per parameter).
    fn random_points(st: &dyn Structure, count: usize, seed: f64) -> Vec<Vec<f64>> {
        let specs = st.params();
        let mut x = seed;
        (0..count)
            .map(|_| {
                specs
                    .iter()
                    .map(|s| {
                        x = (x * 997.0 + 0.31).fract();
                        if s.log_scale {
                            (s.lower.ln() + x * (s.upper / s.lower).ln()).exp()
                        } else {
                            s.lower + x * (s.upper - s.lower)
                        }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_poles_are_stable_at_every_point_of_the_box() {
        let scale = Scale::new(21.3, 4.0e3).unwrap();
        for name in ["tf0/1", "tf1/2", "tf3/3", "tf2/3i", "tf4/4i", "tf5/6", "tf7/7i", "tf8/8"] {
            let st = structure_from_name(name, &scale).unwrap();
            let n: usize = name[name.find('/').unwrap() + 1..].trim_end_matches('i').parse().unwrap();
            let specs = st.params();
            let mut points = random_points(st.as_ref(), 40, 0.123);
            points.push(specs.iter().map(|s| s.lower).collect());
            points.push(specs.iter().map(|s| s.upper).collect());
            for p in points {
                let c = st.transfer_function(&p).unwrap();
                assert_eq!(c.den().degree(), n, "{name}");
                let count = plant::open_loop_pole_count(&c).unwrap();
                let at_zero = usize::from(st.has_integrator());
                assert_eq!((count.rhp, count.axis, count.lhp), (0, at_zero, n - at_zero), "{name} at {p:?}");
                // the derived poles say the same
                for (sym, v, _) in st.derived(&p) {
                    if sym.starts_with('p') {
                        assert!(
                            v < 0.0 || (v == 0.0 && sym == "p1" && st.has_integrator()),
                            "{name}: {sym} = {v}"
                        );
                    }
                    if sym.starts_with("ζ(p") {
                        assert!(v > 0.0, "{name}: {sym} = {v}");
                    }
                }
            }
        }
    }

    #[test]
    fn right_half_plane_zeros_are_in_the_box() {
        let st = build("tf3/3");
        let mut p = st.initial_guess();
        // a complex pair at 2 rad/s with ζz = −0.3 and the real zero at +5 rad/s
        p[1] = 2.0;
        p[2] = -0.3;
        p[3] = 5.0;
        p[4] = -1.0;
        assert!(st.in_bounds(&p), "{p:?}");
        let zeros = st.transfer_function(&p).unwrap().zeros().unwrap();
        assert_eq!(zeros.iter().filter(|z| z.re > 0.0).count(), 3, "{zeros:?}");
        assert!(zeros.iter().any(|z| (z.re - 5.0).abs() < 1e-9 && z.im.abs() < 1e-9), "{zeros:?}");
        assert_eq!(derived(st.as_ref(), &p, "z3"), 5.0);
        assert_eq!(derived(st.as_ref(), &p, "ζ(z1,z2)"), -0.3);
        // the derived zeros are the numerator's roots at random points
        for p in random_points(st.as_ref(), 10, 0.77) {
            let mut roots = st.transfer_function(&p).unwrap().zeros().unwrap();
            let d = st.derived(&p);
            for (sym, v, _) in d.iter().filter(|x| x.0.starts_with('z')) {
                let (i, nearest) = roots
                    .iter()
                    .enumerate()
                    .map(|(i, r)| (i, (r - Complex64::new(*v, 0.0)).norm()))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                assert!(nearest <= 1e-6 * v.abs().max(1.0), "{sym} = {v}: roots {roots:?}");
                roots.remove(i);
            }
        }
    }

    #[test]
    fn the_guess_is_a_lead_with_loop_gain_one_at_the_reference_frequency() {
        let scale = Scale::new(21.3, 4.0e3).unwrap();
        let w = scale.w_ref_rad_s;
        for (name, phase_lo, phase_hi) in [
            ("tf1/1", 50.0, 75.0),
            ("tf2/2", 60.0, 90.0),
            ("tf3/3", 50.0, 75.0),
            ("tf4/4", 60.0, 90.0),
            ("tf2/3i", 40.0, 70.0),
            ("tf2/2i", 40.0, 70.0),
            ("tf3/4i", 40.0, 70.0),
            ("tf8/8i", 40.0, 70.0),
            ("tf1/2i", -40.0, 0.0),
            ("tf0/2", -20.0, 0.0),
        ] {
            let st = structure_from_name(name, &scale).unwrap();
            let p = st.initial_guess();
            assert!(st.in_bounds(&p), "{name}: {p:?}");
            let c = st.transfer_function(&p).unwrap().freq_response(w);
            assert!((c.norm() / scale.gain_ref - 1.0).abs() < 1e-9, "{name}: |C(jW)| = {}", c.norm());
            let phase = c.arg().to_degrees();
            assert!(phase > phase_lo && phase < phase_hi, "{name}: phase {phase}° at W");
            for v in st.start_variants(&p) {
                assert!(st.in_bounds(&v), "{name}: variant {v:?}");
                let cv = st.transfer_function(&v).unwrap().freq_response(w);
                assert!((cv.norm() / c.norm() - 1.0).abs() < 1e-9, "{name}: variant |C(jW)| {}", cv.norm());
            }
        }
        // the variants: the lead at 0.1× and 0.3×, and mirrored
        let st = structure_from_name("tf2/3i", &scale).unwrap();
        let p = st.initial_guess();
        let v = st.start_variants(&p);
        assert_eq!(v.len(), 3);
        assert!(close(v[0][1], 0.1 * p[1]) && close(v[1][1], 0.3 * p[1]));
        assert_eq!(v[2][2], -p[2]);
        let zeros = st.transfer_function(&v[2]).unwrap().zeros().unwrap();
        assert!(zeros.iter().all(|z| z.re > 0.0), "{zeros:?}");
        assert!(structure_from_name("tf0/3", &scale).unwrap().start_variants(&[1.0]).is_empty());
    }

    #[test]
    fn names_parse_case_insensitively_and_bad_names_state_the_rule() {
        for (name, want) in
            [("TF4/4", "tf4/4"), (" Tf2/3I ", "tf2/3i"), ("tf0/1", "tf0/1"), ("tf8/8i", "tf8/8i")]
        {
            assert_eq!(structure_from_name(name, &unit_scale()).unwrap().name(), want);
        }
        for (name, reason) in [
            ("tf5/3", "numerator degree 5 exceeds denominator degree 3"),
            ("tf0/0", "the denominator degree must be at least 1"),
            ("tf0/0i", "the denominator degree must be at least 1"),
            ("tf9/9", "denominator degree 9 exceeds the largest, 8"),
            ("tfx/3", "the numerator degree 'x' is not a whole number"),
            ("tf3/", "the denominator degree '' is not a whole number"),
            ("tf03/3", "the numerator degree '03' is not a whole number written without leading zeros"),
            ("tf-3/3", "the numerator degree '-3'"),
            ("tf3/3ii", "the denominator degree '3i'"),
            ("tf3", "expected '/' between the numerator and the denominator degree"),
            ("tf", "expected '/'"),
            ("tf3/99999999999999999999999", "the denominator degree 99999999999999999999999 is too large"),
        ] {
            let e = structure_from_name(name, &unit_scale()).unwrap_err();
            assert!(matches!(e, StructureError::BadFamilyName { .. }), "{name}: {e:?}");
            let e = e.to_string();
            assert!(e.starts_with(&format!("compensator structure '{name}': {reason}")), "{e}");
            assert!(e.contains("0 ≤ m ≤ n and 1 ≤ n ≤ 8"), "{e}");
        }
        assert!(NAME_RULE.contains(&format!("1 ≤ n ≤ {MAX_ORDER}")), "{NAME_RULE}");
        let e = structure_from_name("pid2+TF5/3", &unit_scale()).unwrap_err().to_string();
        assert!(e.starts_with("compensator structure 'tf5/3' in 'pid2+tf5/3': numerator degree 5"), "{e}");
        // not a tf name at all: the catalog's unknown-name error, listing the family
        let e = structure_from_name("tg3/3", &unit_scale()).unwrap_err().to_string();
        assert!(e.contains("unknown compensator structure 'tg3/3'") && e.contains("tf<m>/<n>i"), "{e}");
    }

    #[test]
    fn the_gain_combines_like_the_pid_familys() {
        let s = build("tf3/3+notch");
        assert_eq!(s.loop_gain(), LoopGain::Carries);
        assert_eq!(s.params()[0].name, "tf3/3.k");
        // a lead beside it gives up its gain
        let s = build("lead+tf2/3");
        assert_eq!(s.n_params(), 2 + build("tf2/3").n_params());
        for name in ["tf3/3+pid2", "tf2/2+tf1/1", "pi+tf1/1i"] {
            let e = structure_from_name(name, &unit_scale()).unwrap_err().to_string();
            let (a, b) = name.split_once('+').unwrap();
            assert!(e.contains(&format!("parts '{a}' and '{b}' both carry a gain")), "{e}");
            assert!(e.contains("pd2, tf<m>/<n>, tf<m>/<n>i with gain-free parts"), "{e}");
        }
    }

    #[test]
    fn units_follow_the_catalog_rule() {
        for name in ["tf3/3", "tf4/5i"] {
            let st = build(name);
            let specs = st.params();
            for s in &specs {
                let want = match s.symbol.chars().next().unwrap() {
                    'K' if st.has_integrator() => "1/s",
                    'K' | 'ζ' | 'σ' => "",
                    'ω' => "rad/s",
                    c => panic!("{name}: unexpected symbol {c}"),
                };
                assert_eq!(s.unit, want, "{name} {}", s.symbol);
            }
            let k = if st.has_integrator() { "N·m/(rad·s)" } else { "N·m/rad" };
            assert_eq!(parameter_unit(&specs[0].symbol, specs[0].unit, true), k);
            // derived names are no parameter's and carry no gain unit
            let p = st.initial_guess();
            for (sym, _, unit) in st.derived(&p) {
                assert!(specs.iter().all(|s| s.symbol != sym), "{name}: {sym}");
                assert_eq!(parameter_unit(&sym, unit, true), unit, "{name}: {sym}");
            }
        }
    }

    #[test]
    fn bad_values_are_named() {
        let st = build("tf2/3");
        let e = st.transfer_function(&[1.0]).unwrap_err().to_string();
        assert!(
            e.contains("tf2/3")
                && e.contains("expected 6 parameters (k, wz_rad_s, zz, wp_rad_s, zp, wpr_rad_s)"),
            "{e}"
        );
        let e = st.transfer_function(&[1.0, 1.0, 0.5, 1.0, -0.1, 1.0]).unwrap_err().to_string();
        assert!(e.contains("zp") && e.contains("-0.1"), "{e}");
        let e = st.transfer_function(&[-1.0, 1.0, 0.5, 1.0, 0.5, 1.0]).unwrap_err().to_string();
        assert!(e.contains('k') && e.contains("must be > 0"), "{e}");
        let e = st.transfer_function(&[1.0, 0.0, 0.5, 1.0, 0.5, 1.0]).unwrap_err().to_string();
        assert!(e.contains("wz_rad_s"), "{e}");
        assert!(st.transfer_function(&[1.0, 1.0, f64::NAN, 1.0, 0.5, 1.0]).is_err());
    }
}
