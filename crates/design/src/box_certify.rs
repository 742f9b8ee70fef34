//! Certification over a continuous box of plant parameters: closed-loop
//! stability, gain margin and phase margin decided at *every* point of the
//! box, as a proof, not at sample points.
//!
//! Public items: [`ArmBox`] (the flexible-joint arm over k ∈ [k1, k2],
//! M ∈ [M1, M2], |q0| ≤ qmax), [`certify_arm_box`], the generic
//! [`MultilinearFamily`] with [`certify_family`] (any loop whose plant
//! coefficients are multilinear in a box of parameters, for example a plant
//! with interval coefficients, [`interval_plant_family`]), the `_with`
//! variants taking [`CertifyOptions`], the exact stability boundary along a
//! segment [`slice_crossings`], and the result [`BoxCertificate`].
//!
//! # The family
//! With the plant `G = Ng/Dg` and the controller `C = Nc/Dc`, negative unity
//! feedback, the closed-loop characteristic polynomial is
//! `P(s; p) = D(s; p) + N(s; p)`, `D = Dc·Dg`, `N = Nc·Ng`, where the
//! parameter vector p ranges over a box. For the arm,
//! `Dg = Ja Jm s⁴ + (Ja bm + Jm bl) s³ + (Ja k + Jm m + Jm k + bl bm) s² +
//! (bl k + bm (m + k)) s + m k` and `Ng = k`
//! ([`plant::FlexibleJoint::transfer_function`]), with the
//! gravity stiffness `m = M g l cos q0` ∈ [M1 g l cos qmax, M2 g l]: D and N
//! are multilinear (affine in each parameter separately) in p = (k, m),
//! dampings included. The operating angle enters only through m, so the
//! (k, M, q0) box is the (k, m) rectangle.
//!
//! The three requirements become zero-exclusion problems for one family each:
//! - stability: `P = D + N`;
//! - gain margin ≥ g dB at every phase crossover (upper and lower):
//!   `D + τ·N` for τ ∈ [10^(−g/20), 10^(g/20)] — a root of `D + τN` at jω is
//!   exactly a phase crossover with `|L(jω)| = 1/τ`;
//! - phase margin ≥ φ° at every gain crossover: `D + e^(−jθ)·N` for
//!   |θ| ≤ φ — a root at jω is exactly a gain crossover with PM = θ.
//!
//! In the last two the multiplier enters affinely; its range is one more axis
//! of the box. Given a stable closed loop over the box, GM ≥ g and PM ≥ φ hold
//! everywhere when the extended families have no root on the jω axis (and
//! only then, up to equality at the level: the proof shows |GM_i| > g,
//! |PM_i| > φ).
//!
//! # The proof
//! 1. *Boundary crossing and zero exclusion* (Barmish, *New Tools for
//!    Robustness of Linear Systems*, 1994; Ackermann, *Robust Control*, 2002):
//!    the roots of a polynomial family of invariant degree depend continuously
//!    on the parameters, so over a connected parameter set the number of
//!    right-half-plane roots is constant unless some member has a root on the
//!    jω axis. Degree invariance is checked: the leading coefficients of all
//!    vertex polynomials of every sub-box must lie in one open half-plane
//!    (for the arm with a proper controller the leading coefficient is
//!    `lead(Dc)·Ja·Jm` at every point).
//! 2. *Mapping theorem* (Zadeh & Desoer, *Linear System Theory*, 1963; in
//!    Barmish 1994 for multilinear uncertainty): for a multilinear
//!    family over a box, the value set `{P(jω; p)}` at any ω lies in the convex
//!    hull of the values at the box's vertices. For the phase family the
//!    multiplier arc `{e^(−jθ) : θ ∈ [θa, θb]}` (|θb − θa| ≤ 60°) lies in the
//!    triangle with vertices `e^(−jθa)`, `e^(−jθb)` and
//!    `e^(−j(θa+θb)/2)/cos((θb−θa)/2)`, and the family is affine in the
//!    multiplier, so the hull of the vertex polynomials `D(v) + z_i N(v)`
//!    covers it as well. The phase family has complex coefficients, but
//!    `D + e^(−jθ)N` has a root at −jω exactly when `D + e^(jθ)N` has one at
//!    jω (D, N real), and the θ range is symmetric, so ω ≥ 0 suffices for it
//!    too.
//! 3. *Zero exclusion of a hull for all ω ≥ 0*: at large ω every vertex value
//!    is close to `lead·(jω)ⁿ` (step 1: 0 is outside the hull). If the hull
//!    contained 0 at some ω ≥ 0, then at the largest such ω (a closed set,
//!    bounded) 0 lies on the hull's boundary, i.e. on a segment between two
//!    vertex values. So the hull excludes 0 for every ω ≥ 0 iff no pair of
//!    vertex polynomials (p, q) has `p(jω)`, `q(jω)` pointing in opposite
//!    directions (or one of them zero) at some ω ≥ 0. That happens only where
//!    `f(ω) = Im(p(jω)·conj q(jω))`, a real polynomial in ω (odd, hence a
//!    polynomial in ω², when p and q are real), vanishes; its positive real
//!    roots are isolated by the certified Descartes/Bernstein subdivision of
//!    [`plant::positive_real_roots`], and at each root (and at ω = 0 when f(0) is at
//!    the rounding level) the pair must satisfy
//!    `Re(p·conj q) > TOL·(M_p·|q| + |p|·M_q)`, with `M_p(ω) = Σ|p_i|ωⁱ` the
//!    magnitude sum that bounds the rounding of `p(jω)`. The frequency range [0, ∞) is covered exactly: there is no grid in
//!    ω and no upper frequency bound (the roots of f are all of them; the
//!    variable is scaled by the closed loop's characteristic frequency so
//!    that they cluster near 1). Frequencies of jω-axis poles of L need no
//!    care: the test is on polynomials, never on L.
//! 4. *Branch and bound*: the box is bisected along its relatively widest
//!    axis until each sub-box's hull excludes 0 (step 3). A sub-box whose hull
//!    excludes 0 has no member with a jω root, so all its members have the
//!    right-half-plane root count of any one of them (step 1), which is
//!    decided at its lowest vertex by [`plant::closed_loop_stability`]:
//!    the sub-box is *proved* stable or *proved* unstable. The union of the
//!    proved-unstable sub-boxes is a region where the requirement fails; the
//!    sub-boxes that stay undecided down to the boundary resolution contain
//!    the stability boundary (the bisected boundary). For the margin families
//!    a vertex whose actual margin (computed by [`plant::margins`]) is below
//!    the level is a witness of violation.
//!
//! What is exact and what is conservative: the edges of each sub-box are
//! exact (a segment between two adjacent vertices *is* the family along that
//! edge, by multilinearity); the diagonals and the triangle overbound of the
//! phase arc are conservative, by an amount that shrinks quadratically with
//! the sub-box, which is why bisection converges wherever the requirement
//! holds with any positive margin. Where it holds with zero margin (a
//! stability boundary tangent to the box, a margin exactly at the level), or
//! where a test falls within the tolerances below, the answer is
//! `Undecided`, never `Proved`.
//!
//! Worst cases: the worst GM (smallest |GM_i| in dB over all phase
//! crossovers) and PM (smallest |PM_i|) over the box are bracketed: an upper
//! bound is the margin at a point of the box (a grid, refined by a local
//! search, and the witnesses of the proofs), computed exactly by
//! [`plant::margins`]; a lower bound is the largest level at which the
//! extended family is proved free of jω roots (that level minus the
//! bracket width [`GM_BRACKET_DB`], [`PM_BRACKET_DEG`]).
//!
//! Ms and the disk margin are *not* proved over the box here (the same
//! machinery would need a full-circle multiplier family); they are reported
//! as the worst over a grid ([`GRID_POINTS_PER_AXIS`]² points for the arm),
//! marked as such.
//!
//! Cost (criterion, `cargo bench -p design --bench box_certify`, on the
//! project's 2-core machine): the default box (k ∈ [10, 55] N·m/rad,
//! M ∈ [0.3, 1.2] kg) with a PID with second-order filter takes about 10 ms
//! when all three requirements are proved (4 sub-boxes; most of the time is
//! the 289-point grid of exact margins for the observed worst case), 15 ms for
//! a controller whose instability region is bisected (571 sub-boxes), and
//! about 100 ms when violated margins also get their failing region (15 ms
//! without it, [`CertifyOptions`]). With 0–3 pairs of extra roll-off poles
//! (loop order 7–13) it stays at 10–25 ms; with 1–5 interval coefficients
//! 2–110 ms (2^p vertices and up to 4^p vertex pairs per sub-box: the
//! exponential factor of the mapping theorem).
//!
//! Numerical honesty: the computation is in double precision. A pair test
//! passes only with the relative clearance [`TOL_DIRECTION`]; root isolation
//! reports tangencies with relative tolerance [`TOL_TANGENT`]; bisection
//! stops at a sub-box relative width of [`MIN_REL_WIDTH`] (then
//! `Undecided`), and refines the boundary of a failing region down to
//! [`BOUNDARY_REL_WIDTH`].

use plant::exact::{ComplexExactPoly, ExactPoly};
use plant::margins;
use plant::FlexibleJoint;
use plant::Stability;
use plant::{Complex64, PlantError, Poly, TransferFunction};
use serde::Serialize;
use std::time::Instant;

/// Relative clearance a vertex pair needs at a root of `Im(p·conj q)`:
/// `Re(p·conj q) > TOL_DIRECTION·(M_p·|q| + |p|·M_q)` (magnitude sums
/// `M_p = Σ|p_i|ωⁱ`, which bound the rounding of `p(jω)`): both values point
/// the same way and neither is within about 1e-9 of its rounding scale.
pub const TOL_DIRECTION: f64 = 1e-9;
/// Relative tolerance below which the root isolation reports a tangency
/// (a double root of `Im(p·conj q)`) as a candidate frequency.
pub const TOL_TANGENT: f64 = 1e-9;
/// Bisection stops at this width of a sub-box relative to the box on every
/// axis; a sub-box still undecided there is reported `Undecided`.
pub const MIN_REL_WIDTH: f64 = 1.0 / 1_048_576.0;
/// A sub-box that contains a violating vertex is not refined below this
/// relative width (the resolution of the reported failing region).
pub const BOUNDARY_REL_WIDTH: f64 = 1.0 / 128.0;
/// Cap on the number of sub-boxes one proof may test; past it the remaining
/// sub-boxes are `Undecided`.
pub const MAX_BOXES: usize = 200_000;
/// Cap on the sub-boxes spent resolving a failing region once a violating
/// point is known (each proved sub-box costs exact pair tests; with 4 or
/// more parameters the boundary needs more boxes than this to reach its
/// resolution, and the remaining ones are reported undecided).
pub const MAX_REGION_BOXES: usize = 20_000;
/// Width of the worst-case bracket for the gain margin, dB: the proof is run
/// at the observed worst minus this.
pub const GM_BRACKET_DB: f64 = 0.05;
/// Width of the worst-case bracket for the phase margin, degrees.
pub const PM_BRACKET_DEG: f64 = 0.1;
/// Grid points per parameter axis for the observed worst case (and for Ms and
/// the disk margin, which are not proved) with one or two parameters; with
/// more, as many per axis as keep the grid within [`GRID_POINTS_MAX`] points
/// (at least 3).
pub const GRID_POINTS_PER_AXIS: usize = 17;
/// Largest grid for the observed worst case with three or more parameters.
pub const GRID_POINTS_MAX: usize = 400;

/// Grid points per axis for `dims` parameters.
fn grid_per_axis(dims: usize) -> usize {
    if dims <= 2 {
        GRID_POINTS_PER_AXIS
    } else {
        ((GRID_POINTS_MAX as f64).powf(1.0 / dims as f64).floor() as usize).clamp(3, GRID_POINTS_PER_AXIS)
    }
}
/// Most sub-boxes listed in a [`FailingRegion`] (each list; the counts are complete).
pub const MAX_LISTED_BOXES: usize = 2000;
/// Largest gain-margin level (dB) a proof is attempted at.
const GM_LEVEL_CAP_DB: f64 = 100.0;
/// Largest phase-margin level (degrees) a proof is attempted at.
const PM_LEVEL_CAP_DEG: f64 = 179.0;
/// Largest arc of the phase multiplier covered by one triangle, rad (60°).
const MAX_ARC_RAD: f64 = std::f64::consts::FRAC_PI_3;

// ---------------------------------------------------------------------------
// The family
// ---------------------------------------------------------------------------

/// A loop whose characteristic polynomial `D(s; p) + N(s; p)` is multilinear
/// (affine in each parameter separately) over a box of parameters p.
pub struct MultilinearFamily<'a> {
    /// Names of the parameters, with their units (e.g. "k_nm_per_rad").
    pub names: Vec<String>,
    /// Parameter ranges `(lo, hi)`, `lo ≤ hi`, in the units of the names.
    pub ranges: Vec<(f64, f64)>,
    /// `(D, N)` = (denominator, numerator) of the loop `L = C·G` at a
    /// parameter point, no cancellation, in floating point (for the values
    /// computed at points: margins, the grid). Must be multilinear in the point.
    pub loop_at: LoopAt<'a>,
    /// The same `(D, N)` computed exactly from the inputs' binary values
    /// ([`plant::exact::ExactPoly`]): every decision of the proof is taken
    /// on these.
    pub exact_at: ExactLoopAt<'a>,
}

/// The loop of a [`MultilinearFamily`] at a parameter point: `(D, N)`.
pub type LoopAt<'a> = Box<dyn Fn(&[f64]) -> Result<(Poly, Poly), PlantError> + 'a>;

/// The exact loop of a [`MultilinearFamily`] at a parameter point: `(D, N)`.
pub type ExactLoopAt<'a> = Box<dyn Fn(&[f64]) -> Result<(ExactPoly, ExactPoly), PlantError> + 'a>;

/// `v` moved `n` ulps outward (down when `down`): the ends of a range
/// computed in floating point, widened so that the proved range contains
/// the exact one.
fn widen(v: f64, n: usize, down: bool) -> f64 {
    (0..n).fold(v, |x, _| if down { x.next_down() } else { x.next_up() })
}

impl MultilinearFamily<'_> {
    fn loop_tf(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let (d, n) = (self.loop_at)(p)?;
        TransferFunction::from_polys(n, d)
    }

    /// The closed-loop class at a point, decided exactly on `D + N`.
    fn exact_class(&self, p: &[f64]) -> Result<Stability, PlantError> {
        let (d, n) = (self.exact_at)(p)?;
        Ok(plant::exact::stability(&d.add(&n))?.stability)
    }
}

/// The parameter box of the flexible-joint arm: stiffness, payload mass and
/// operating angle ranges around a base arm (whose other parameters, Table 1
/// by default, are held fixed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmBox {
    /// The arm whose inertias, length, g and dampings are used (its own k and
    /// mass are replaced by the ranges).
    pub base: FlexibleJoint,
    /// Joint stiffness range `(k1, k2)`, N·m/rad.
    pub k_nm_per_rad: (f64, f64),
    /// Payload (link) mass range `(M1, M2)`, kg.
    pub mass_kg: (f64, f64),
    /// Largest operating angle |q0|, rad (0 ≤ qmax < π/2): gravity stiffness is
    /// `M g l cos q0`.
    pub angle_max_rad: f64,
}

impl ArmBox {
    /// Range of the gravity stiffness `m = M g l cos q0` over the box,
    /// `(M1 g l cos qmax, M2 g l)`, N·m/rad.
    pub fn gravity_stiffness_range_nm_per_rad(&self) -> (f64, f64) {
        let gl = self.base.g_m_s2 * self.base.l_m;
        (self.mass_kg.0 * gl * self.angle_max_rad.cos(), self.mass_kg.1 * gl)
    }

    /// Check the ranges: finite, positive, ordered; the angle in [0, π/2).
    /// Errors name the field and the value.
    pub fn validate(&self) -> Result<(), PlantError> {
        self.base.validate()?;
        for (name, (a, b)) in [("k_nm_per_rad", self.k_nm_per_rad), ("mass_kg", self.mass_kg)] {
            plant::check_positive(&format!("{name}.from"), a)?;
            plant::check_positive(&format!("{name}.to"), b)?;
            if a > b {
                return Err(PlantError::OutOfRange {
                    field: format!("{name}.from"),
                    value: a,
                    requirement: format!("must be <= {name}.to = {b}"),
                });
            }
            if b > MAX_RANGE_RATIO * a {
                return Err(PlantError::OutOfRange {
                    field: format!("{name}.to"),
                    value: b,
                    requirement: format!(
                        "must be at most {MAX_RANGE_RATIO:e} times {name}.from = {a} (a box spanning more decades is beyond the loop's double-precision evaluation: split it)"
                    ),
                });
            }
        }
        plant::check_non_negative("angle_max_rad", self.angle_max_rad)?;
        if self.angle_max_rad >= std::f64::consts::FRAC_PI_2 {
            return Err(PlantError::OutOfRange {
                field: "angle_max_rad".into(),
                value: self.angle_max_rad,
                requirement: "must be < pi/2 (gravity stiffness must stay positive)".into(),
            });
        }
        Ok(())
    }

    /// The arm at stiffness k (N·m/rad) and gravity stiffness m (N·m/rad).
    pub fn arm_at(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> FlexibleJoint {
        let mut a = self.base.clone();
        a.k_nm_per_rad = k_nm_per_rad;
        a.mass_kg = m_nm_per_rad / (a.g_m_s2 * a.l_m);
        a
    }

    /// A physical point (k, M, q0) with gravity stiffness m: angle 0 when
    /// `m ≥ M1 g l`, else mass M1 at the angle that gives m.
    pub fn point(&self, k_nm_per_rad: f64, m_nm_per_rad: f64) -> BoxPoint {
        let gl = self.base.g_m_s2 * self.base.l_m;
        let (mass_kg, angle_rad) = if m_nm_per_rad >= self.mass_kg.0 * gl {
            (m_nm_per_rad / gl, 0.0)
        } else {
            (self.mass_kg.0, (m_nm_per_rad / (self.mass_kg.0 * gl)).clamp(-1.0, 1.0).acos())
        };
        BoxPoint { k_nm_per_rad, mass_kg, angle_rad, gravity_stiffness_nm_per_rad: m_nm_per_rad }
    }
}

/// A point of the arm's box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxPoint {
    /// Joint stiffness, N·m/rad.
    pub k_nm_per_rad: f64,
    /// Payload mass, kg.
    pub mass_kg: f64,
    /// Operating angle, rad.
    pub angle_rad: f64,
    /// Gravity stiffness `M g l cos q0`, N·m/rad.
    pub gravity_stiffness_nm_per_rad: f64,
}

/// The (k, m) family of the arm under the controller `c`. The gravity
/// stiffness range `M g l cos q` is computed in floating point and, when it
/// is an interval, widened by 8 ulps at each end so that it contains the
/// exact range (a single value stays the f64 computed).
pub fn arm_family<'a>(c: &'a TransferFunction, bx: &'a ArmBox) -> MultilinearFamily<'a> {
    let (m1, m2) = bx.gravity_stiffness_range_nm_per_rad();
    let (m1, m2) = if m1 < m2 { (widen(m1, 8, true), widen(m2, 8, false)) } else { (m1, m2) };
    let (dc, nc) = (ExactPoly::from_poly(c.den()), ExactPoly::from_poly(c.num()));
    MultilinearFamily {
        names: vec!["k_nm_per_rad".into(), "gravity_stiffness_nm_per_rad".into()],
        ranges: vec![bx.k_nm_per_rad, (m1, m2)],
        loop_at: Box::new(move |p: &[f64]| {
            let g = bx.arm_at(p[0], p[1]).transfer_function()?;
            Ok((c.den().mul(g.den()), c.num().mul(g.num())))
        }),
        exact_at: Box::new(move |p: &[f64]| {
            Ok((dc.mul(&bx.base.exact_denominator(p[0], p[1])), nc.scale(p[0])))
        }),
    }
}

/// A plant with interval coefficients, `num[i] ∈ [lo, hi]`, `den[i] ∈ [lo, hi]`
/// (descending powers), under the controller `c`: each coefficient whose
/// range has `lo < hi` is one parameter (named `num[i]`/`den[i]`); D and N are
/// affine in each. The cost grows as 2^(number of parameters) per sub-box;
/// more than [`MAX_INTERVAL_PARAMETERS`] are refused.
pub fn interval_plant_family<'a>(
    c: &'a TransferFunction,
    num: &'a [(f64, f64)],
    den: &'a [(f64, f64)],
) -> Result<MultilinearFamily<'a>, PlantError> {
    let mut names = Vec::new();
    let mut ranges = Vec::new();
    for (label, list) in [("num", num), ("den", den)] {
        for (i, &(a, b)) in list.iter().enumerate() {
            plant::check_finite(&format!("{label}[{i}].from"), a)?;
            plant::check_finite(&format!("{label}[{i}].to"), b)?;
            if a > b {
                return Err(PlantError::OutOfRange {
                    field: format!("{label}[{i}].from"),
                    value: a,
                    requirement: format!("must be <= {label}[{i}].to = {b}"),
                });
            }
            if a < b {
                names.push(format!("{label}[{i}]"));
                ranges.push((a, b));
            }
        }
    }
    if ranges.len() > MAX_INTERVAL_PARAMETERS {
        return Err(PlantError::Invalid {
            field: "plant".into(),
            message: format!(
                "{} interval coefficients: at most {MAX_INTERVAL_PARAMETERS} can be certified over the box (only a grid check is possible)",
                ranges.len()
            ),
        });
    }
    Ok(MultilinearFamily {
        names,
        ranges,
        loop_at: Box::new(move |p: &[f64]| {
            let (nn, dd) = interval_plant_at(num, den, p);
            let g = TransferFunction::new(&nn, &dd)?;
            Ok((c.den().mul(g.den()), c.num().mul(g.num())))
        }),
        exact_at: Box::new(move |p: &[f64]| {
            let (nn, dd) = interval_plant_at(num, den, p);
            let nn = ExactPoly::from_f64_desc("plant num", &nn)?;
            let dd = ExactPoly::from_f64_desc("plant den", &dd)?;
            Ok((ExactPoly::from_poly(c.den()).mul(&dd), ExactPoly::from_poly(c.num()).mul(&nn)))
        }),
    })
}

/// The plant coefficients (num, den, descending) of an interval plant at the
/// parameter point `p`: each interval coefficient takes the next value of
/// `p` (numerator first), each fixed one its value.
fn interval_plant_at(num: &[(f64, f64)], den: &[(f64, f64)], p: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut it = p.iter();
    let mut fill = |list: &[(f64, f64)]| -> Vec<f64> {
        list.iter().map(|&(a, b)| if a < b { *it.next().unwrap_or(&a) } else { a }).collect()
    };
    let nn = fill(num);
    (nn, fill(den))
}

/// Largest ratio `to/from` of a range of [`ArmBox`].
pub const MAX_RANGE_RATIO: f64 = 1e12;

/// Largest number of interval coefficients [`interval_plant_family`] accepts.
pub const MAX_INTERVAL_PARAMETERS: usize = 6;

// ---------------------------------------------------------------------------
// Results
// ---------------------------------------------------------------------------

/// Outcome of one requirement over the box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Holds at every point of the box (proof).
    Proved,
    /// Fails at some point of the box (a point where it fails is given).
    Violated,
    /// Neither proved nor refuted within the tolerances.
    Undecided,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Proved => "proved",
            Verdict::Violated => "violated",
            Verdict::Undecided => "undecided",
        })
    }
}

/// A sub-box of the parameter box (each axis `[lo, hi]`, the family's units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubBox {
    /// Lower corner.
    pub lo: Vec<f64>,
    /// Upper corner.
    pub hi: Vec<f64>,
}

/// Where a requirement fails: proved-failing sub-boxes and the sub-boxes
/// along the boundary (bisected down to the boundary resolution).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailingRegion {
    /// Names of the axes (the family's parameter names).
    pub axes: Vec<String>,
    /// Bounding box of everything below (failing and boundary sub-boxes).
    pub bounding_box: SubBox,
    /// Fraction of the box's volume proved to fail.
    pub proved_failing_fraction: f64,
    /// Fraction of the box's volume in boundary sub-boxes (neither proved).
    pub boundary_fraction: f64,
    /// Relative width (per axis) to which the boundary was bisected.
    pub boundary_rel_width: f64,
    /// Proved-failing sub-boxes (at most [`MAX_LISTED_BOXES`], largest first).
    pub failing_boxes: Vec<SubBox>,
    /// Boundary sub-boxes (at most [`MAX_LISTED_BOXES`]): neither proved to
    /// hold nor to fail (for a margin, every sub-box not proved to hold; those
    /// whose vertices all violate are not refined further).
    pub boundary_boxes: Vec<SubBox>,
    /// Number of failing sub-boxes in all (before the cap above).
    pub failing_box_count: usize,
    /// The exact boundary along a few slices: the last axis varies, the first
    /// is fixed at evenly spaced values (for the arm: gravity stiffness m at
    /// fixed k).
    pub slices: Vec<BoundarySlice>,
    /// Number of boundary sub-boxes in all.
    pub boundary_box_count: usize,
}

/// The points of one slice of the box (a segment along one axis) where a
/// closed-loop root is on the jω axis: the stability boundary, exactly (the
/// family is affine along the segment, so the crossings are the real roots of
/// one polynomial; see [`slice_crossings`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundarySlice {
    /// The slice's fixed parameter values (family units; the varying axis
    /// holds its lower bound).
    pub point: Vec<f64>,
    /// Index of the varying axis.
    pub axis: usize,
    /// Crossings, ascending in the varying parameter.
    pub crossings: Vec<Crossing>,
    /// Stability class at the lower end of the slice and after each crossing.
    pub classes: Vec<Stability>,
}

/// A value of the varying parameter where a closed-loop root is at `jω`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossing {
    /// The parameter value (family units).
    pub value: f64,
    /// The root's frequency ω ≥ 0, rad/s.
    pub freq_rad_s: f64,
}

/// Cost of one proof.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ProofCost {
    /// Sub-boxes whose hull was tested.
    pub boxes: usize,
    /// Vertex pairs screened in floating point (one polynomial `Im(p·conj q)` each).
    pub pair_tests: usize,
    /// Vertex pairs decided exactly (big-integer arithmetic) after the screen passed.
    pub exact_pair_tests: usize,
    /// Candidate frequencies (roots of those polynomials, and ω = 0) checked.
    pub candidate_frequencies: usize,
    /// Exact point evaluations (stability class or margins at a vertex).
    pub point_evaluations: usize,
}

impl ProofCost {
    fn add(&mut self, o: &ProofCost) {
        self.boxes += o.boxes;
        self.pair_tests += o.pair_tests;
        self.exact_pair_tests += o.exact_pair_tests;
        self.candidate_frequencies += o.candidate_frequencies;
        self.point_evaluations += o.point_evaluations;
    }
}

/// The verdict on one requirement, with its worst case over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RequirementResult {
    /// "stability", "gain_margin" or "phase_margin".
    pub requirement: String,
    /// What was required (e.g. "GM >= 20 dB at every phase crossover").
    pub required: String,
    /// The verdict.
    pub verdict: Verdict,
    /// Unit of the worst values ("dB", "deg", or "" for stability).
    pub unit: String,
    /// Worst value observed at a point of the box (an upper bound of the true
    /// worst; `None` when the loop is unstable there or for stability).
    pub worst_observed: Option<f64>,
    /// Proved lower bound of the worst value over the whole box (`None` when
    /// not proved).
    pub worst_lower_bound: Option<f64>,
    /// Parameter point (family units) of the observed worst or of the witness
    /// of violation.
    pub worst_point: Option<Vec<f64>>,
    /// The same point as (k, M, angle) for the arm.
    pub worst_arm_point: Option<BoxPoint>,
    /// Where the requirement fails when it is violated. For stability:
    /// proved-unstable sub-boxes, boundary sub-boxes and exact slices; for a
    /// margin: the sub-boxes not proved to meet it (see `boundary_boxes`).
    pub failing_region: Option<FailingRegion>,
    /// The argument, e.g. "proof: zero exclusion over 412 sub-boxes …".
    pub method: String,
    /// Work done.
    pub cost: ProofCost,
    /// Wall-clock time of this requirement (proof, witnesses and the local
    /// search for the worst point), s.
    pub time_s: f64,
}

/// Ms and disk margin over a grid of the box (not a proof).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridPeaks {
    /// Number of grid points evaluated.
    pub points: usize,
    /// Largest Ms = ‖S‖∞ over the grid (None if some point is unstable).
    pub worst_ms: Option<f64>,
    /// Point of the largest Ms (family units).
    pub worst_ms_point: Option<Vec<f64>>,
    /// Smallest balanced disk gain margin over the grid, dB.
    pub worst_disk_gain_margin_db: Option<f64>,
    /// Smallest balanced disk phase margin over the grid, degrees.
    pub worst_disk_phase_margin_deg: Option<f64>,
    /// "checked on an N-point grid (not a proof)".
    pub method: String,
    /// Wall-clock time of the grid's point evaluations (margins, Ms, disk margin), s.
    pub time_s: f64,
}

/// The certificate of a controller over a parameter box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxCertificate {
    /// True when every requirement is `Proved`.
    pub certified: bool,
    /// "certified over the box (proof)", "not certified: …".
    pub summary: String,
    /// The parameter names (family units) and ranges.
    pub parameters: Vec<(String, f64, f64)>,
    /// For the arm: the box as given (k range N·m/rad, mass range kg, angle rad).
    pub arm_box: Option<ArmBox>,
    /// Stability, gain margin, phase margin.
    pub requirements: Vec<RequirementResult>,
    /// Ms and disk margin on a grid (not proved).
    pub grid_peaks: GridPeaks,
    /// Loop order (degree of the characteristic polynomial).
    pub loop_order: usize,
    /// Total work.
    pub cost: ProofCost,
    /// Wall-clock time, s.
    pub time_s: f64,
}

// ---------------------------------------------------------------------------
// Complex polynomials and the pair test
// ---------------------------------------------------------------------------

/// Polynomial with complex coefficients, ascending powers.
type CPoly = Vec<Complex64>;

/// Real and imaginary parts of p(jω) as real polynomials in ω (ascending).
fn jw_parts(p: &CPoly) -> (Vec<f64>, Vec<f64>) {
    let mut re = vec![0.0; p.len()];
    let mut im = vec![0.0; p.len()];
    for (i, c) in p.iter().enumerate() {
        // c·jⁱ
        let (r, m) = match i % 4 {
            0 => (c.re, c.im),
            1 => (-c.im, c.re),
            2 => (-c.re, -c.im),
            _ => (c.im, -c.re),
        };
        re[i] = r;
        im[i] = m;
    }
    (re, im)
}

fn mul_asc(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        if *x == 0.0 {
            continue;
        }
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn abs_vec(a: &[f64]) -> Vec<f64> {
    a.iter().map(|x| x.abs()).collect()
}

fn eval_c(p: &CPoly, w: f64) -> (Complex64, f64) {
    let s = Complex64::new(0.0, w);
    let mut v = Complex64::new(0.0, 0.0);
    let mut m = 0.0;
    for c in p.iter().rev() {
        v = v * s + c;
        m = m * w.abs() + c.norm();
    }
    (v, m)
}

/// Outcome of the pair test.
enum Pair {
    /// No ω ≥ 0 where the segment between p(jω) and q(jω) contains 0.
    Clear,
    /// Not shown (a crossing, or too close to call).
    NotClear,
}

/// Vertex values p(jω), q(jω) never point in opposite directions for ω ≥ 0.
fn pair_clear(p: &CPoly, q: &CPoly, cost: &mut ProofCost) -> Pair {
    cost.pair_tests += 1;
    let (pr, pi) = jw_parts(p);
    let (qr, qi) = jw_parts(q);
    // f = Im(p conj q) = pi·qr − pr·qi, and a bound of its rounding.
    let a = mul_asc(&pi, &qr);
    let b = mul_asc(&pr, &qi);
    let f: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    let bound: Vec<f64> = mul_asc(&abs_vec(&pi), &abs_vec(&qr))
        .iter()
        .zip(mul_asc(&abs_vec(&pr), &abs_vec(&qi)))
        .map(|(x, y)| x + y)
        .collect();
    if f.iter().any(|v| !v.is_finite()) {
        return Pair::NotClear;
    }
    let noise = 64.0 * f64::EPSILON;
    if f.iter().zip(&bound).all(|(v, m)| v.abs() <= noise * m) {
        // p ∥ q at every ω: the test cannot separate them.
        return Pair::NotClear;
    }
    let check = |w: f64, cost: &mut ProofCost| -> bool {
        cost.candidate_frequencies += 1;
        let (vp, mp) = eval_c(p, w);
        let (vq, mq) = eval_c(q, w);
        // Rounding moves p(jω) by at most ~nε·M_p: same direction beyond
        // TOL_DIRECTION of that.
        (vp * vq.conj()).re > TOL_DIRECTION * (mp * vq.norm() + vp.norm() * mq)
    };
    // ω = 0: a candidate when f(0) is at its rounding level.
    if (f[0].abs() <= TOL_TANGENT * bound[0].max(f64::MIN_POSITIVE) || f[0] == 0.0) && !check(0.0, cost) {
        return Pair::NotClear;
    }
    // Positive roots of f: strip the exact factor ωʳ, use x = ω² when f is odd/even.
    let lo = f.iter().position(|v| *v != 0.0).unwrap_or(0);
    let core = &f[lo..];
    let even = core.iter().skip(1).step_by(2).all(|v| *v == 0.0);
    let (desc, squared): (Vec<f64>, bool) = if even && core.len() > 2 {
        (core.iter().step_by(2).rev().copied().collect(), true)
    } else {
        (core.iter().rev().copied().collect(), false)
    };
    if desc.len() <= 1 {
        return Pair::Clear;
    }
    let roots = match plant::positive_real_roots(&desc, TOL_TANGENT) {
        Some(r) => r,
        None => return Pair::NotClear,
    };
    for x in roots {
        let w = if squared { x.sqrt() } else { x };
        if !check(w, cost) {
            return Pair::NotClear;
        }
    }
    Pair::Clear
}

/// 0 lies outside the convex hull of {p_v(jω)} for every ω ≥ 0, and the
/// leading coefficients lie in one open half-plane (degree invariance).
fn hull_clear(polys: &[CPoly], cost: &mut ProofCost) -> bool {
    let n = polys[0].len();
    if polys.iter().any(|p| p.len() != n) {
        return false;
    }
    let l0 = polys[0][n - 1];
    if polys.iter().any(|p| (p[n - 1] * l0.conj()).re <= 1e-12 * p[n - 1].norm() * l0.norm()) {
        return false;
    }
    for i in 0..polys.len() {
        for j in i + 1..polys.len() {
            if let Pair::NotClear = pair_clear(&polys[i], &polys[j], cost) {
                return false;
            }
        }
    }
    true
}

// ---------------------------------------------------------------------------
// Branch and bound
// ---------------------------------------------------------------------------

/// The multiplier axis of an extended family.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Multiplier {
    /// `D + N`.
    None,
    /// `D + τ·N`, τ on the extra axis.
    Gain,
    /// `D + e^(−jθ)·N`, θ (rad) on the extra axis.
    Phase,
}

/// What one branch-and-bound run found.
#[derive(Default)]
struct Bnb {
    /// Sub-boxes proved free of jω roots, with the class of their members.
    proved: Vec<(SubBox, Stability)>,
    /// Sub-boxes with a violating vertex, at the boundary resolution.
    boundary_violating: Vec<SubBox>,
    /// Sub-boxes undecided at the minimum width (or past the box cap).
    undecided: Vec<SubBox>,
    /// First witness (parameter point, value) for margin runs.
    witness: Option<(Vec<f64>, f64)>,
    cost: ProofCost,
}

/// Scaled evaluation context: the variable is s = w0·z and each polynomial is
/// divided by a common factor (directions, which are all the test needs, are
/// unchanged by positive scaling; D and N share the factor).
struct Ctx<'f, 'a> {
    fam: &'f MultilinearFamily<'a>,
    w0: f64,
    mult: Multiplier,
}

impl Ctx<'_, '_> {
    fn scaled(&self, p: &Poly, len: usize) -> Vec<f64> {
        // Ascending, padded to len, coefficient i scaled by w0^i.
        let c = p.coeffs();
        let mut out = vec![0.0; len];
        let mut f = 1.0;
        for (i, o) in out.iter_mut().enumerate() {
            if i < c.len() {
                *o = c[c.len() - 1 - i] * f;
            }
            f *= self.w0;
        }
        out
    }

    /// Vertex polynomials of a sub-box (params + multiplier axis if any).
    fn vertices(&self, b: &SubBox) -> Result<Vec<CPoly>, PlantError> {
        let np = self.fam.ranges.len();
        let free: Vec<usize> = (0..np).filter(|&i| b.lo[i] < b.hi[i]).collect();
        let mut out: Vec<CPoly> = Vec::new();
        let mults: Vec<Complex64> = match self.mult {
            Multiplier::None => vec![Complex64::new(1.0, 0.0)],
            Multiplier::Gain => {
                let (a, c) = (b.lo[np], b.hi[np]);
                if a < c {
                    vec![Complex64::new(a, 0.0), Complex64::new(c, 0.0)]
                } else {
                    vec![Complex64::new(a, 0.0)]
                }
            }
            Multiplier::Phase => {
                let (a, c) = (b.lo[np], b.hi[np]);
                if a < c {
                    let mid = 0.5 * (a + c);
                    let half = 0.5 * (c - a);
                    vec![
                        Complex64::from_polar(1.0, -a),
                        Complex64::from_polar(1.0, -c),
                        Complex64::from_polar(1.0 / half.cos(), -mid),
                    ]
                } else {
                    vec![Complex64::from_polar(1.0, -a)]
                }
            }
        };
        let mut point = b.lo[..np].to_vec();
        for corner in 0..(1usize << free.len()) {
            for (bit, &ax) in free.iter().enumerate() {
                point[ax] = if corner >> bit & 1 == 1 { b.hi[ax] } else { b.lo[ax] };
            }
            let (d, n) = (self.fam.loop_at)(&point)?;
            let len = d.coeffs().len().max(n.coeffs().len());
            let ds = self.scaled(&d, len);
            let ns = self.scaled(&n, len);
            let scale = ds.iter().chain(&ns).fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = if scale > 0.0 { 1.0 / scale } else { 1.0 };
            for z in &mults {
                let mut p: CPoly =
                    ds.iter().zip(&ns).map(|(x, y)| (Complex64::new(*x, 0.0) + z * y) * scale).collect();
                while p.len() > 1 && p[p.len() - 1] == Complex64::new(0.0, 0.0) {
                    p.pop();
                }
                if !out.contains(&p) {
                    out.push(p);
                }
            }
        }
        Ok(out)
    }
}

impl Ctx<'_, '_> {
    /// The vertex polynomials of a sub-box, exactly, each up to a positive
    /// factor (which changes no direction). The phase multiplier `e^(−jθ)`
    /// is parametrized by `t = tan(θ/2)` (an f64, hence exact):
    /// `e^(−jθ) = ((1 − t²) − 2jt)/(1 + t²)`, a rational point of the unit
    /// circle, and the third vertex of the triangle over the arc between
    /// `z₁` and `z₂` is the tangents' intersection `(z₁ + z₂)/(1 + Re(z₁·conj z₂))`:
    /// the triangle contains the exact arc between two exact points, and
    /// adjacent sub-boxes share their end points.
    fn exact_vertices(&self, b: &SubBox) -> Result<Vec<ComplexExactPoly>, PlantError> {
        let np = self.fam.ranges.len();
        let c = ExactPoly::constant;
        let mut out: Vec<ComplexExactPoly> = Vec::new();
        for point in corners(b, np) {
            let (d, n) = (self.fam.exact_at)(&point)?;
            let mut push = |p: ComplexExactPoly| {
                if !out.contains(&p) {
                    out.push(p);
                }
            };
            match self.mult {
                Multiplier::None => push(ComplexExactPoly::real(d.add(&n))),
                Multiplier::Gain => {
                    push(ComplexExactPoly::real(d.add(&n.scale(b.lo[np]))));
                    if b.lo[np] < b.hi[np] {
                        push(ComplexExactPoly::real(d.add(&n.scale(b.hi[np]))));
                    }
                }
                Multiplier::Phase => {
                    let t1 = (0.5 * b.lo[np]).tan();
                    let t2 = (0.5 * b.hi[np]).tan();
                    // (1 + t²)·(D + z(t)·N) = (1 + t²)D + (1 − t²)N − 2jt·N.
                    let at = |t: f64| {
                        let t2 = c(t).mul(&c(t));
                        ComplexExactPoly {
                            re: d.mul(&c(1.0).add(&t2)).add(&n.mul(&c(1.0).sub(&t2))),
                            im: n.mul(&c(t)).scale(-2.0),
                        }
                    };
                    push(at(t1));
                    if b.lo[np] < b.hi[np] {
                        push(at(t2));
                        // With uᵢ = (1 − tᵢ²) − 2jtᵢ, nᵢ = 1 + tᵢ²: the tangents'
                        // intersection times (n₁n₂ + Re(u₁·conj u₂)) > 0 is
                        // (n₁n₂ + Re(u₁ ū₂))·D + (u₁n₂ + u₂n₁)·N.
                        let (s1, s2) = (c(t1).mul(&c(t1)), c(t2).mul(&c(t2)));
                        let (n1, n2) = (c(1.0).add(&s1), c(1.0).add(&s2));
                        let (r1, r2) = (c(1.0).sub(&s1), c(1.0).sub(&s2));
                        let re_u = r1.mul(&r2).add(&c(t1).mul(&c(t2)).scale(4.0));
                        let den = n1.mul(&n2).add(&re_u);
                        let zr = r1.mul(&n2).add(&r2.mul(&n1));
                        let zi = c(t1).mul(&n2).add(&c(t2).mul(&n1)).scale(-2.0);
                        push(ComplexExactPoly { re: d.mul(&den).add(&n.mul(&zr)), im: n.mul(&zi) });
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The exact form of [`hull_clear`]: degree invariance and every vertex pair
/// decided in big-integer arithmetic ([`plant::exact`]); undecided counts as
/// not clear.
fn exact_hull_clear(polys: &[ComplexExactPoly], cost: &mut ProofCost) -> bool {
    if !plant::exact::leading_in_open_half_plane(polys) {
        return false;
    }
    for i in 0..polys.len() {
        for j in i + 1..polys.len() {
            cost.exact_pair_tests += 1;
            if plant::exact::never_opposite_on_axis(&polys[i], &polys[j]) != Some(true) {
                return false;
            }
        }
    }
    true
}

fn corners(b: &SubBox, np: usize) -> Vec<Vec<f64>> {
    let free: Vec<usize> = (0..np).filter(|&i| b.lo[i] < b.hi[i]).collect();
    (0..(1usize << free.len()))
        .map(|corner| {
            let mut p = b.lo[..np].to_vec();
            for (bit, &ax) in free.iter().enumerate() {
                if corner >> bit & 1 == 1 {
                    p[ax] = b.hi[ax];
                }
            }
            p
        })
        .collect()
}

fn rel_widths(b: &SubBox, full: &SubBox) -> Vec<f64> {
    b.lo.iter()
        .zip(&b.hi)
        .zip(full.lo.iter().zip(&full.hi))
        .map(|((l, h), (fl, fh))| if fh > fl { (h - l) / (fh - fl) } else { 0.0 })
        .collect()
}

fn volume_fraction(b: &SubBox, full: &SubBox) -> f64 {
    rel_widths(b, full)
        .iter()
        .zip(b.lo.iter().zip(&full.lo).zip(b.hi.iter().zip(&full.hi)))
        .map(|(r, ((_, fl), (_, fh)))| if fh > fl { *r } else { 1.0 })
        .product()
}

/// A point check at a vertex: `Some(value)` when it violates (margin runs:
/// the margin value; stability runs: NaN).
type Witness<'w> = dyn FnMut(&[f64]) -> Result<Option<f64>, PlantError> + 'w;

/// Bisect `full` until every sub-box is proved, or holds a witness at the
/// boundary resolution, or is undecided at the minimum width.
fn branch_and_bound(
    ctx: &Ctx,
    full: &SubBox,
    initial: Vec<SubBox>,
    witness: &mut Witness,
    stop_at_witness: bool,
) -> Result<Bnb, PlantError> {
    let np = ctx.fam.ranges.len();
    let mut out = Bnb::default();
    let mut stack = initial;
    while let Some(b) = stack.pop() {
        // Once a violation is known the verdict is settled; the failing
        // region is resolved within a smaller budget (the rest is reported
        // undecided, never proved).
        let cap = if out.witness.is_some() { MAX_REGION_BOXES } else { MAX_BOXES };
        if out.cost.boxes >= cap {
            out.undecided.push(b);
            continue;
        }
        out.cost.boxes += 1;
        let polys = ctx.vertices(&b)?;
        // The floating-point test screens; the exact one decides.
        if hull_clear(&polys, &mut out.cost) && exact_hull_clear(&ctx.exact_vertices(&b)?, &mut out.cost) {
            let class = if ctx.mult == Multiplier::None {
                out.cost.point_evaluations += 1;
                ctx.fam.exact_class(&b.lo[..np])?
            } else {
                Stability::Stable
            };
            out.proved.push((b, class));
            continue;
        }
        let widths = rel_widths(&b, full);
        let wmax = widths.iter().cloned().fold(0.0, f64::max);
        let mut violating = None;
        for c in corners(&b, np) {
            out.cost.point_evaluations += 1;
            if let Some(v) = witness(&c)? {
                violating = Some((c, v));
                break;
            }
        }
        if let Some((c, v)) = violating {
            if out.witness.is_none() {
                out.witness = Some((c, v));
            }
            if stop_at_witness {
                out.undecided.push(b);
                out.undecided.append(&mut stack);
                return Ok(out);
            }
            if wmax <= BOUNDARY_REL_WIDTH {
                out.boundary_violating.push(b);
                continue;
            }
        } else if wmax <= MIN_REL_WIDTH {
            out.undecided.push(b);
            continue;
        }
        // Split the relatively widest axis.
        let ax = widths.iter().enumerate().fold(0, |best, (i, w)| if *w > widths[best] { i } else { best });
        let mid = 0.5 * (b.lo[ax] + b.hi[ax]);
        let mut left = b.clone();
        left.hi[ax] = mid;
        let mut right = b;
        right.lo[ax] = mid;
        stack.push(right);
        stack.push(left);
    }
    Ok(out)
}

/// Exact stability boundary along the segment from `point` (with its `axis`
/// entry replaced by the range's lower bound) to the range's upper bound on
/// that axis. There `P = A + λ·B`, λ ∈ [0, 1], is affine; a root at jω needs
/// `Im(A(jω)·conj B(jω)) = 0` (a real polynomial in ω², isolated by the
/// certified subdivision) and then `λ = −Re(A·conj B)/|B|²`; ω = 0 gives
/// `λ = −A(0)/B(0)`. Each candidate is kept when |P(jω; λ)| is within 1e-7
/// of its magnitude sum. The class between crossings is computed at the
/// midpoints.
pub fn slice_crossings(
    fam: &MultilinearFamily,
    point: &[f64],
    axis: usize,
) -> Result<BoundarySlice, PlantError> {
    let (w0, _) = characteristic_frequency(fam)?;
    let ctx = Ctx { fam, w0, mult: Multiplier::None };
    let (lo, hi) = fam.ranges[axis];
    let at = |v: f64| -> Result<Vec<f64>, PlantError> {
        let mut p = point.to_vec();
        p[axis] = v;
        let (d, n) = (fam.loop_at)(&p)?;
        let len = d.coeffs().len().max(n.coeffs().len());
        Ok(ctx.scaled(&d, len).iter().zip(ctx.scaled(&n, len)).map(|(a, b)| a + b).collect())
    };
    let a = at(lo)?;
    let b1 = at(hi)?;
    let len = a.len().max(b1.len());
    let pad = |v: Vec<f64>| -> Vec<f64> {
        let mut v = v;
        v.resize(len, 0.0);
        v
    };
    let (a, b1) = (pad(a), pad(b1));
    let b: Vec<f64> = b1.iter().zip(&a).map(|(x, y)| x - y).collect();
    let ac: CPoly = a.iter().map(|v| Complex64::new(*v, 0.0)).collect();
    let bc: CPoly = b.iter().map(|v| Complex64::new(*v, 0.0)).collect();
    let mut cand: Vec<(f64, f64)> = Vec::new(); // (λ, ω scaled)
    if b[0] != 0.0 {
        cand.push((-a[0] / b[0], 0.0));
    }
    let (ar, ai) = jw_parts(&ac);
    let (br, bi) = jw_parts(&bc);
    let f: Vec<f64> = mul_asc(&ai, &br).iter().zip(mul_asc(&ar, &bi)).map(|(x, y)| x - y).collect();
    let lo_i = f.iter().position(|v| *v != 0.0);
    if let Some(lo_i) = lo_i {
        let core = &f[lo_i..];
        let even = core.iter().skip(1).step_by(2).all(|v| *v == 0.0);
        let (desc, squared): (Vec<f64>, bool) = if even && core.len() > 2 {
            (core.iter().step_by(2).rev().copied().collect(), true)
        } else {
            (core.iter().rev().copied().collect(), false)
        };
        if desc.len() > 1 {
            let roots = plant::positive_real_roots(&desc, TOL_TANGENT).ok_or_else(|| {
                PlantError::Numerical { what: "slice boundary: root isolation exceeded its budget".into() }
            })?;
            for x in roots {
                let w = if squared { x.sqrt() } else { x };
                let (va, _) = eval_c(&ac, w);
                let (vb, _) = eval_c(&bc, w);
                if vb.norm() > 0.0 {
                    cand.push((-(va * vb.conj()).re / vb.norm_sqr(), w));
                }
            }
        }
    }
    let mut crossings: Vec<Crossing> = Vec::new();
    for (lam, w) in cand {
        if !(-1e-12..=1.0 + 1e-12).contains(&lam) {
            continue;
        }
        let lam = lam.clamp(0.0, 1.0);
        let pc: CPoly = a.iter().zip(&b).map(|(x, y)| Complex64::new(x + lam * y, 0.0)).collect();
        let (v, m) = eval_c(&pc, w);
        if v.norm() <= 1e-7 * m {
            crossings.push(Crossing { value: lo + lam * (hi - lo), freq_rad_s: w * w0 });
        }
    }
    crossings.sort_by(|x, y| x.value.total_cmp(&y.value));
    let mut edges = vec![lo];
    edges.extend(crossings.iter().map(|c| c.value));
    edges.push(hi);
    let mut classes = Vec::new();
    for wnd in edges.windows(2) {
        let mut p = point.to_vec();
        p[axis] = if wnd[1] > wnd[0] { 0.5 * (wnd[0] + wnd[1]) } else { wnd[0] };
        classes.push(fam.exact_class(&p)?);
    }
    let mut pt = point.to_vec();
    pt[axis] = lo;
    Ok(BoundarySlice { point: pt, axis, crossings, classes })
}

// ---------------------------------------------------------------------------
// Point evaluations
// ---------------------------------------------------------------------------

/// Margins of the loop at a point: (stable, min |GM_i| dB, min |PM_i| deg, Ms, disk GM dB, disk PM deg).
struct PointMargins {
    stable: bool,
    gm_db: f64,
    pm_deg: f64,
    ms: Option<f64>,
    disk_gm_db: Option<f64>,
    disk_pm_deg: Option<f64>,
}

fn point_margins(fam: &MultilinearFamily, p: &[f64]) -> Result<PointMargins, PlantError> {
    let l = fam.loop_tf(p)?;
    let m = margins(&l)?;
    let stable = m.closed_loop_stability == Stability::Stable && !m.marginal;
    let gm_db = m.phase_crossovers.iter().map(|c| c.gain_margin_db.abs()).fold(f64::INFINITY, f64::min);
    let gm_db = m.band_gain_margins.iter().fold(gm_db, |acc, b| {
        if b.min_gain_margin_db <= 0.0 && b.max_gain_margin_db >= 0.0 {
            0.0
        } else {
            acc.min(b.min_gain_margin_db.abs()).min(b.max_gain_margin_db.abs())
        }
    });
    let pm_deg = m.gain_crossovers.iter().map(|c| c.phase_margin_deg.abs()).fold(f64::INFINITY, f64::min);
    Ok(PointMargins {
        stable,
        gm_db,
        pm_deg,
        ms: m.ms,
        disk_gm_db: m.disk_margin.as_ref().map(|d| d.gain_margin_db),
        disk_pm_deg: m.disk_margin.as_ref().map(|d| d.phase_margin_deg),
    })
}

fn grid_points(ranges: &[(f64, f64)], n: usize) -> Vec<Vec<f64>> {
    let mut pts = vec![Vec::new()];
    for &(a, b) in ranges {
        let vals: Vec<f64> =
            if a < b { (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect() } else { vec![a] };
        pts = pts.iter().flat_map(|p| vals.iter().map(move |v| [p.clone(), vec![*v]].concat())).collect();
    }
    pts
}

/// Observed worst of a margin (by `pick`) over a grid, refined by a compass
/// search around the worst grid point. Returns (value, point).
fn observed_worst(
    fam: &MultilinearFamily,
    grid: &[(Vec<f64>, PointMargins)],
    pick: fn(&PointMargins) -> f64,
    cost: &mut ProofCost,
) -> Result<(f64, Vec<f64>), PlantError> {
    let (mut best_p, mut best_v) = (grid[0].0.clone(), f64::INFINITY);
    for (p, m) in grid {
        let v = pick(m);
        if v < best_v {
            best_v = v;
            best_p = p.clone();
        }
    }
    if !best_v.is_finite() {
        return Ok((best_v, best_p));
    }
    let n = grid_per_axis(fam.ranges.len());
    let mut step: Vec<f64> = fam.ranges.iter().map(|(a, b)| (b - a) / (n - 1) as f64).collect();
    for _ in 0..40 {
        let mut improved = false;
        for ax in 0..step.len() {
            for sgn in [-1.0, 1.0] {
                let mut q = best_p.clone();
                q[ax] = (q[ax] + sgn * step[ax]).clamp(fam.ranges[ax].0, fam.ranges[ax].1);
                if q == best_p {
                    continue;
                }
                cost.point_evaluations += 1;
                let m = point_margins(fam, &q)?;
                if m.stable && pick(&m) < best_v {
                    best_v = pick(&m);
                    best_p = q;
                    improved = true;
                }
            }
        }
        if !improved {
            step.iter_mut().for_each(|s| *s *= 0.5);
            if step.iter().zip(&fam.ranges).all(|(s, (a, b))| *s <= 1e-6 * (b - a)) {
                break;
            }
        }
    }
    Ok((best_v, best_p))
}

// ---------------------------------------------------------------------------
// The certificate
// ---------------------------------------------------------------------------

fn full_box(fam: &MultilinearFamily, extra: Option<(f64, f64)>) -> SubBox {
    let mut lo: Vec<f64> = fam.ranges.iter().map(|r| r.0).collect();
    let mut hi: Vec<f64> = fam.ranges.iter().map(|r| r.1).collect();
    if let Some((a, b)) = extra {
        lo.push(a);
        hi.push(b);
    }
    SubBox { lo, hi }
}

fn characteristic_frequency(fam: &MultilinearFamily) -> Result<(f64, usize), PlantError> {
    let mid: Vec<f64> = fam.ranges.iter().map(|(a, b)| 0.5 * (a + b)).collect();
    let (d, n) = (fam.loop_at)(&mid)?;
    let p = d.add(&n);
    let c = p.coeffs();
    let deg = p.degree();
    let last = c.iter().rposition(|v| *v != 0.0).unwrap_or(0);
    let low_power = deg - last;
    let w0 = if deg > low_power { (c[last] / c[0]).abs().powf(1.0 / (deg - low_power) as f64) } else { 1.0 };
    Ok((if w0.is_finite() && w0 > 0.0 { w0 } else { 1.0 }, deg))
}

/// Decide a margin family at `level` (dB for Gain, degrees for Phase).
enum LevelOutcome {
    Proved,
    Witness(Vec<f64>, f64),
    Undecided,
}

fn prove_level(
    ctx_fam: &MultilinearFamily,
    w0: f64,
    mult: Multiplier,
    level: f64,
    pick: fn(&PointMargins) -> f64,
    cost: &mut ProofCost,
) -> Result<LevelOutcome, PlantError> {
    let (extra, initial_split) = match mult {
        // The multiplier ranges are widened outward (a few ulps) so that the
        // exact range proved contains the level's.
        Multiplier::Gain => {
            let t = 10f64.powf(level / 20.0);
            ((widen(1.0 / t, 4, true), widen(t, 4, false)), 1usize)
        }
        Multiplier::Phase => {
            let th = level.to_radians() * (1.0 + 1e-14);
            ((-th, th), ((2.0 * th) / MAX_ARC_RAD).ceil().max(1.0) as usize)
        }
        Multiplier::None => unreachable!("margin levels need a multiplier"),
    };
    let full = full_box(ctx_fam, Some(extra));
    let np = ctx_fam.ranges.len();
    let initial: Vec<SubBox> = (0..initial_split)
        .map(|i| {
            let mut b = full.clone();
            let (a, c) = extra;
            b.lo[np] = a + (c - a) * i as f64 / initial_split as f64;
            b.hi[np] = a + (c - a) * (i + 1) as f64 / initial_split as f64;
            b
        })
        .collect();
    let ctx = Ctx { fam: ctx_fam, w0, mult };
    let mut wit = |p: &[f64]| -> Result<Option<f64>, PlantError> {
        let m = point_margins(ctx_fam, p)?;
        let v = pick(&m);
        Ok(if !m.stable || v < level { Some(v) } else { None })
    };
    let r = branch_and_bound(&ctx, &full, initial, &mut wit, true)?;
    cost.add(&r.cost);
    Ok(match (r.witness, r.undecided.is_empty()) {
        (Some((p, v)), _) => LevelOutcome::Witness(p, v),
        (None, true) => LevelOutcome::Proved,
        (None, false) => LevelOutcome::Undecided,
    })
}

struct MarginSpec {
    name: &'static str,
    unit: &'static str,
    required: f64,
    bracket: f64,
    cap: f64,
    mult: Multiplier,
    pick: fn(&PointMargins) -> f64,
}

fn certify_margin(
    fam: &MultilinearFamily,
    w0: f64,
    spec: &MarginSpec,
    grid: &[(Vec<f64>, PointMargins)],
    stability_result: &RequirementResult,
    region: bool,
) -> Result<RequirementResult, PlantError> {
    let stability = stability_result.verdict;
    let mut cost = ProofCost::default();
    let required = match spec.mult {
        Multiplier::Gain => format!("GM >= {} dB at every phase crossover (upper and lower)", spec.required),
        _ => format!("|PM| >= {} deg at every gain crossover", spec.required),
    };
    let mut res = RequirementResult {
        requirement: spec.name.into(),
        required,
        verdict: Verdict::Undecided,
        unit: spec.unit.into(),
        worst_observed: None,
        worst_lower_bound: None,
        worst_point: None,
        worst_arm_point: None,
        failing_region: None,
        method: String::new(),
        cost,
        time_s: 0.0,
    };
    let stable_grid: Vec<&(Vec<f64>, PointMargins)> = grid.iter().filter(|(_, m)| m.stable).collect();
    if stability != Verdict::Proved {
        // Observed worst over the stable grid points only; no proof without stability.
        if let Some((p, m)) =
            stable_grid.iter().min_by(|a, b| (spec.pick)(&a.1).total_cmp(&(spec.pick)(&b.1)))
        {
            res.worst_observed = Some((spec.pick)(m));
            res.worst_point = Some(p.clone());
        }
        res.verdict = stability;
        if stability == Verdict::Violated {
            // A margin is only a margin of a stable loop: the worst case is
            // the unstable point, not the smallest margin elsewhere.
            let seen = res.worst_observed.take();
            res.worst_point = stability_result.worst_point.clone();
            res.method = format!(
                "violated: the closed loop is unstable at a point of the box (no margin there); {}",
                match seen {
                    Some(v) => format!(
                        "the smallest margin over the stable points of a {}-point grid is {} {}",
                        grid.len(),
                        fmt_num(v),
                        spec.unit
                    ),
                    None => format!("no point of the {}-point grid is stable", grid.len()),
                }
            );
        } else {
            res.method = format!(
                "not attempted: the closed loop is not proved stable over the box ({stability}); worst over the stable points of a {}-point grid",
                grid.len()
            );
        }
        return Ok(res);
    }
    let (mut v, mut p) = observed_worst(fam, grid, spec.pick, &mut cost)?;
    if spec.required <= 0.0 {
        // A margin of at least 0 holds trivially once the loop is stable.
        res.verdict = Verdict::Proved;
        res.worst_observed = Some(v);
        res.worst_lower_bound = Some(0.0);
        res.worst_point = Some(p);
        res.method = "trivial: a requirement of 0 holds wherever the closed loop is stable (proved above); worst observed at a point".into();
        res.cost = cost;
        return Ok(res);
    }
    let mut attempts = Vec::new();
    let mut verdict = Verdict::Undecided;
    let mut lower = None;
    for _ in 0..6 {
        if v < spec.required {
            verdict = Verdict::Violated;
            // Bracket the worst from below where it is cheap.
            let level = v - spec.bracket;
            if level > 0.0 {
                match prove_level(fam, w0, spec.mult, level, spec.pick, &mut cost)? {
                    LevelOutcome::Proved => lower = Some(level),
                    LevelOutcome::Witness(q, w) if w < v => {
                        v = w;
                        p = q;
                        continue;
                    }
                    _ => {}
                }
            } else {
                // Margins are magnitudes: the worst is at least 0.
                lower = Some(0.0);
            }
            break;
        }
        let level = if v.is_finite() { (v - spec.bracket).min(spec.cap) } else { spec.cap };
        let level = level.max(spec.required);
        attempts.push(level);
        match prove_level(fam, w0, spec.mult, level, spec.pick, &mut cost)? {
            LevelOutcome::Proved => {
                verdict = Verdict::Proved;
                lower = Some(level);
                break;
            }
            LevelOutcome::Witness(q, w) => {
                if w < v {
                    v = w;
                    p = q;
                    continue;
                }
                // A vertex at the level without being worse than the observed
                // worst: prove at the requirement itself.
                if level > spec.required {
                    if let LevelOutcome::Proved =
                        prove_level(fam, w0, spec.mult, spec.required, spec.pick, &mut cost)?
                    {
                        verdict = Verdict::Proved;
                        lower = Some(spec.required);
                    }
                }
                break;
            }
            LevelOutcome::Undecided => {
                if level > spec.required {
                    if let LevelOutcome::Proved =
                        prove_level(fam, w0, spec.mult, spec.required, spec.pick, &mut cost)?
                    {
                        verdict = Verdict::Proved;
                        lower = Some(spec.required);
                    }
                }
                break;
            }
        }
    }
    res.verdict = verdict;
    res.worst_observed = Some(v);
    res.worst_lower_bound = lower;
    res.worst_point = Some(p);
    if region && verdict == Verdict::Violated && !fam.ranges.is_empty() {
        res.failing_region = Some(margin_region(fam, w0, spec, &mut cost)?);
    }
    let fam_word = match spec.mult {
        Multiplier::Gain => "D + τN, τ ∈ [10^(−L/20), 10^(L/20)]",
        _ => "D + e^(−jθ)N, |θ| ≤ L",
    };
    res.method = match verdict {
        Verdict::Proved => format!(
            "proof: zero exclusion of {fam_word} over the box at L = {} {} (mapping theorem, exact pair tests over ω ∈ [0, ∞)); worst observed {} {} at a point",
            fmt_num(lower.unwrap_or(f64::NAN)), spec.unit, fmt_num(v), spec.unit
        ),
        Verdict::Violated => format!(
            "violated at a point: {} {} < {} {} (exact margins at that point){}",
            fmt_num(v), spec.unit, spec.required, spec.unit,
            lower.map(|l| format!("; worst over the box proved >= {} {}", fmt_num(l), spec.unit)).unwrap_or_default()
        ),
        Verdict::Undecided => format!(
            "undecided: zero exclusion of {fam_word} not shown at L = {} {} within the tolerances; worst observed {} {}",
            spec.required, spec.unit, fmt_num(v), spec.unit
        ),
    };
    res.cost = cost;
    Ok(res)
}

/// Resolution (relative width per axis) of the failing region of a margin.
pub const MARGIN_REGION_REL_WIDTH: f64 = 1.0 / 32.0;

/// Where a margin requirement fails: the parameter box is bisected; a
/// sub-box where the extended family is proved free of jω roots at the
/// required level holds the requirement everywhere; the others (down to
/// [`MARGIN_REGION_REL_WIDTH`], and not refined once all their vertices
/// violate) are reported as boundary boxes — each holds a failing point or is
/// undecided. No sub-box is claimed to fail everywhere.
fn margin_region(
    fam: &MultilinearFamily,
    w0: f64,
    spec: &MarginSpec,
    cost: &mut ProofCost,
) -> Result<FailingRegion, PlantError> {
    let full = full_box(fam, None);
    let np = fam.ranges.len();
    let mut stack = vec![full.clone()];
    let mut bad: Vec<SubBox> = Vec::new();
    while let Some(b) = stack.pop() {
        let sub = MultilinearFamily {
            names: fam.names.clone(),
            ranges: b.lo.iter().zip(&b.hi).map(|(a, c)| (*a, *c)).collect(),
            loop_at: Box::new(|p: &[f64]| (fam.loop_at)(p)),
            exact_at: Box::new(|p: &[f64]| (fam.exact_at)(p)),
        };
        if let LevelOutcome::Proved = prove_level(&sub, w0, spec.mult, spec.required, spec.pick, cost)? {
            continue;
        }
        let widths = rel_widths(&b, &full);
        let wmax = widths.iter().cloned().fold(0.0, f64::max);
        let mut all_violate = true;
        for c in corners(&b, np) {
            cost.point_evaluations += 1;
            let m = point_margins(fam, &c)?;
            if m.stable && (spec.pick)(&m) >= spec.required {
                all_violate = false;
                break;
            }
        }
        if wmax <= MARGIN_REGION_REL_WIDTH || (all_violate && wmax <= 0.25) {
            bad.push(b);
            continue;
        }
        let ax = widths.iter().enumerate().fold(0, |best, (i, w)| if *w > widths[best] { i } else { best });
        let mid = 0.5 * (b.lo[ax] + b.hi[ax]);
        let mut left = b.clone();
        left.hi[ax] = mid;
        let mut right = b;
        right.lo[ax] = mid;
        stack.push(right);
        stack.push(left);
    }
    let mut lo = vec![f64::INFINITY; np];
    let mut hi = vec![f64::NEG_INFINITY; np];
    for b in &bad {
        for i in 0..np {
            lo[i] = lo[i].min(b.lo[i]);
            hi[i] = hi[i].max(b.hi[i]);
        }
    }
    let count = bad.len();
    Ok(FailingRegion {
        axes: fam.names.clone(),
        bounding_box: SubBox { lo, hi },
        proved_failing_fraction: 0.0,
        boundary_fraction: bad.iter().map(|b| volume_fraction(b, &full)).sum(),
        boundary_rel_width: MARGIN_REGION_REL_WIDTH,
        failing_boxes: Vec::new(),
        boundary_boxes: bad.into_iter().take(MAX_LISTED_BOXES).collect(),
        failing_box_count: 0,
        boundary_box_count: count,
        slices: Vec::new(),
    })
}

fn fmt_num(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{:.4}", v)
    } else {
        format!("{:.4e}", v)
    }
}

fn certify_stability(fam: &MultilinearFamily, w0: f64) -> Result<RequirementResult, PlantError> {
    let full = full_box(fam, None);
    let ctx = Ctx { fam, w0, mult: Multiplier::None };
    let mut wit = |p: &[f64]| -> Result<Option<f64>, PlantError> {
        let st = fam.exact_class(p)?;
        Ok(if st == Stability::Stable { None } else { Some(f64::NAN) })
    };
    let r = branch_and_bound(&ctx, &full, vec![full.clone()], &mut wit, false)?;
    let failing: Vec<&SubBox> =
        r.proved.iter().filter(|(_, s)| *s != Stability::Stable).map(|(b, _)| b).collect();
    let proved_stable = r.proved.len() - failing.len();
    let verdict = if !failing.is_empty() || !r.boundary_violating.is_empty() || r.witness.is_some() {
        Verdict::Violated
    } else if r.undecided.is_empty() {
        Verdict::Proved
    } else {
        Verdict::Undecided
    };
    let mut region = None;
    let mut worst_point = None;
    if verdict != Verdict::Proved {
        let mut all: Vec<&SubBox> = failing.clone();
        all.extend(r.boundary_violating.iter());
        all.extend(r.undecided.iter());
        let np = fam.ranges.len();
        let mut lo = vec![f64::INFINITY; np];
        let mut hi = vec![f64::NEG_INFINITY; np];
        for b in &all {
            for i in 0..np {
                lo[i] = lo[i].min(b.lo[i]);
                hi[i] = hi[i].max(b.hi[i]);
            }
        }
        let mut fb: Vec<SubBox> = failing.iter().map(|b| (*b).clone()).collect();
        fb.sort_by(|a, b| volume_fraction(b, &full).total_cmp(&volume_fraction(a, &full)));
        let mut bb: Vec<SubBox> = r.boundary_violating.clone();
        bb.extend(r.undecided.iter().cloned());
        let failing_box_count = fb.len();
        let boundary_box_count = bb.len();
        let mut slices = Vec::new();
        if np >= 1 {
            let axis = np - 1;
            let n = if np >= 2 && fam.ranges[0].0 < fam.ranges[0].1 { 5 } else { 1 };
            for i in 0..n {
                let mut p: Vec<f64> = fam.ranges.iter().map(|r| r.0).collect();
                if np >= 2 && n > 1 {
                    let (a, c) = fam.ranges[0];
                    p[0] = a + (c - a) * i as f64 / (n - 1) as f64;
                }
                if let Ok(sl) = slice_crossings(fam, &p, axis) {
                    slices.push(sl);
                }
            }
        }
        region = Some(FailingRegion {
            axes: fam.names.clone(),
            bounding_box: SubBox { lo, hi },
            proved_failing_fraction: failing.iter().map(|b| volume_fraction(b, &full)).sum(),
            boundary_fraction: bb.iter().map(|b| volume_fraction(b, &full)).sum(),
            boundary_rel_width: BOUNDARY_REL_WIDTH,
            failing_boxes: fb.into_iter().take(MAX_LISTED_BOXES).collect(),
            boundary_boxes: bb.into_iter().take(MAX_LISTED_BOXES).collect(),
            failing_box_count,
            boundary_box_count,
            slices,
        });
        worst_point = r.witness.as_ref().map(|(p, _)| p.clone()).or_else(|| {
            failing.first().map(|b| b.lo.iter().zip(&b.hi).map(|(a, c)| 0.5 * (a + c)).collect())
        });
    }
    let method = format!(
        "proof: boundary crossing with zero exclusion over {} sub-boxes ({} proved stable, {} proved unstable, {} on the boundary, {} undecided); mapping theorem hull of the vertex polynomials, exact pair tests over ω ∈ [0, ∞)",
        r.cost.boxes, proved_stable, failing.len(), r.boundary_violating.len(), r.undecided.len()
    );
    Ok(RequirementResult {
        requirement: "stability".into(),
        required: "closed loop asymptotically stable at every point".into(),
        verdict,
        unit: String::new(),
        worst_observed: None,
        worst_lower_bound: None,
        worst_point,
        worst_arm_point: None,
        failing_region: region,
        method,
        cost: r.cost,
        time_s: 0.0,
    })
}

/// What [`certify_family_with`] computes besides the verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CertifyOptions {
    /// Bisect the failing region of a violated margin (GM, PM) to
    /// [`MARGIN_REGION_REL_WIDTH`]; without it a violated margin has a witness
    /// point only. The failing region of stability is always computed (it is
    /// the proof's by-product). Default: true.
    pub margin_regions: bool,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        CertifyOptions { margin_regions: true }
    }
}

/// Certify a controller over a multilinear family: stability, GM ≥
/// `gain_margin_db` dB and |PM| ≥ `phase_margin_deg` at every point (see the
/// module doc for the method), with the default [`CertifyOptions`].
pub fn certify_family(
    fam: &MultilinearFamily,
    gain_margin_db: f64,
    phase_margin_deg: f64,
) -> Result<BoxCertificate, PlantError> {
    certify_family_with(fam, gain_margin_db, phase_margin_deg, CertifyOptions::default())
}

/// As [`certify_family`], with options (a design loop that only needs the
/// verdicts can skip the margin regions).
pub fn certify_family_with(
    fam: &MultilinearFamily,
    gain_margin_db: f64,
    phase_margin_deg: f64,
    opts: CertifyOptions,
) -> Result<BoxCertificate, PlantError> {
    let t0 = Instant::now();
    plant::check_non_negative("gain_margin_db", gain_margin_db)?;
    plant::check_non_negative("phase_margin_deg", phase_margin_deg)?;
    if phase_margin_deg > PM_LEVEL_CAP_DEG {
        return Err(PlantError::OutOfRange {
            field: "phase_margin_deg".into(),
            value: phase_margin_deg,
            requirement: format!("must be <= {PM_LEVEL_CAP_DEG}"),
        });
    }
    if gain_margin_db > GM_LEVEL_CAP_DB {
        return Err(PlantError::OutOfRange {
            field: "gain_margin_db".into(),
            value: gain_margin_db,
            requirement: format!("must be <= {GM_LEVEL_CAP_DB}"),
        });
    }
    for (i, (a, b)) in fam.ranges.iter().enumerate() {
        plant::check_finite(&fam.names[i], *a)?;
        plant::check_finite(&fam.names[i], *b)?;
        if a > b {
            return Err(PlantError::OutOfRange {
                field: fam.names[i].clone(),
                value: *a,
                requirement: format!("range must have from <= to = {b}"),
            });
        }
    }
    // Every loop in the family must be proper (checked at the box centre and
    // at the corners, where the degrees are those of the whole family).
    let full = full_box(fam, None);
    for c in corners(&full, fam.ranges.len()) {
        fam.loop_tf(&c)?.require_proper("loop")?;
    }
    let (w0, order) = characteristic_frequency(fam)?;
    let t = Instant::now();
    let mut stability = certify_stability(fam, w0)?;
    stability.time_s = t.elapsed().as_secs_f64();
    let mut cost = stability.cost;
    let t = Instant::now();
    let grid_pts = grid_points(&fam.ranges, grid_per_axis(fam.ranges.len()));
    let mut grid = Vec::with_capacity(grid_pts.len());
    for p in grid_pts {
        let m = point_margins(fam, &p)?;
        grid.push((p, m));
    }
    let grid_time_s = t.elapsed().as_secs_f64();
    cost.point_evaluations += grid.len();
    let t = Instant::now();
    let mut gm = certify_margin(
        fam,
        w0,
        &MarginSpec {
            name: "gain_margin",
            unit: "dB",
            required: gain_margin_db,
            bracket: GM_BRACKET_DB,
            cap: GM_LEVEL_CAP_DB,
            mult: Multiplier::Gain,
            pick: |m| m.gm_db,
        },
        &grid,
        &stability,
        opts.margin_regions,
    )?;
    gm.time_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut pm = certify_margin(
        fam,
        w0,
        &MarginSpec {
            name: "phase_margin",
            unit: "deg",
            required: phase_margin_deg,
            bracket: PM_BRACKET_DEG,
            cap: PM_LEVEL_CAP_DEG,
            mult: Multiplier::Phase,
            pick: |m| m.pm_deg,
        },
        &grid,
        &stability,
        opts.margin_regions,
    )?;
    pm.time_s = t.elapsed().as_secs_f64();
    cost.add(&gm.cost);
    cost.add(&pm.cost);
    let all_stable = grid.iter().all(|(_, m)| m.stable);
    let worst_ms = grid.iter().filter_map(|(p, m)| m.ms.map(|v| (p, v))).max_by(|a, b| a.1.total_cmp(&b.1));
    let grid_peaks = GridPeaks {
        points: grid.len(),
        worst_ms: if all_stable { worst_ms.map(|w| w.1) } else { None },
        worst_ms_point: if all_stable { worst_ms.map(|w| w.0.clone()) } else { None },
        worst_disk_gain_margin_db: if all_stable {
            grid.iter().filter_map(|(_, m)| m.disk_gm_db).reduce(f64::min)
        } else {
            None
        },
        worst_disk_phase_margin_deg: if all_stable {
            grid.iter().filter_map(|(_, m)| m.disk_pm_deg).reduce(f64::min)
        } else {
            None
        },
        method: format!("checked on a {}-point grid (not a proof)", grid.len()),
        time_s: grid_time_s,
    };
    let reqs = vec![stability, gm, pm];
    let certified = reqs.iter().all(|r| r.verdict == Verdict::Proved);
    let summary = if certified {
        "certified over the box (proof)".to_string()
    } else {
        let failed: Vec<String> = reqs
            .iter()
            .filter(|r| r.verdict != Verdict::Proved)
            .map(|r| format!("{} {}", r.requirement, r.verdict))
            .collect();
        format!("not certified: {}", failed.join(", "))
    };
    Ok(BoxCertificate {
        certified,
        summary,
        parameters: fam.names.iter().cloned().zip(fam.ranges.iter()).map(|(n, (a, b))| (n, *a, *b)).collect(),
        arm_box: None,
        requirements: reqs,
        grid_peaks,
        loop_order: order,
        cost,
        time_s: t0.elapsed().as_secs_f64(),
    })
}

/// Certify the controller `c` on the flexible-joint arm over the box `bx`:
/// closed-loop stability, GM ≥ `gain_margin_db` dB at every phase crossover
/// and |PM| ≥ `phase_margin_deg` at every gain crossover, at every point of
/// the continuous box (see the module doc). Points are reported as (k, M,
/// angle) too.
pub fn certify_arm_box(
    c: &TransferFunction,
    bx: &ArmBox,
    gain_margin_db: f64,
    phase_margin_deg: f64,
) -> Result<BoxCertificate, PlantError> {
    certify_arm_box_with(c, bx, gain_margin_db, phase_margin_deg, CertifyOptions::default())
}

/// As [`certify_arm_box`], with options.
pub fn certify_arm_box_with(
    c: &TransferFunction,
    bx: &ArmBox,
    gain_margin_db: f64,
    phase_margin_deg: f64,
    opts: CertifyOptions,
) -> Result<BoxCertificate, PlantError> {
    bx.validate()?;
    c.require_proper("controller")?;
    let fam = arm_family(c, bx);
    let mut cert = certify_family_with(&fam, gain_margin_db, phase_margin_deg, opts)?;
    for r in &mut cert.requirements {
        r.worst_arm_point = r.worst_point.as_ref().map(|p| bx.point(p[0], p[1]));
    }
    cert.arm_box = Some(bx.clone());
    Ok(cert)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpoly(re: &[f64]) -> CPoly {
        re.iter().map(|v| Complex64::new(*v, 0.0)).collect()
    }

    fn robust_pid2_on_default_box() -> (TransferFunction, ArmBox) {
        let (kd, kp, ki, wf, zf) = (
            0.036560768468155036,
            0.01610631305769003,
            0.1045323276723853,
            19.26208307247704,
            0.9242294236450981,
        );
        let c = TransferFunction::new(&[kd, kp, ki], &[1.0 / (wf * wf), 2.0 * zf / wf, 1.0, 0.0]).unwrap();
        let bx = ArmBox {
            base: FlexibleJoint::table1(),
            k_nm_per_rad: (10.0, 55.0),
            mass_kg: (0.3, 1.2),
            angle_max_rad: 0.0,
        };
        (c, bx)
    }

    #[test]
    fn margin_proofs_hold_below_the_worst_point_and_fail_above_it() {
        // The worst margins at a point of the box (exact point margins at the
        // corner k = 10, M = 1.2, where the grid puts them): a proof at a level
        // above them must fail, one slightly below must succeed.
        let (c, bx) = robust_pid2_on_default_box();
        let fam = arm_family(&c, &bx);
        let (w0, _) = characteristic_frequency(&fam).unwrap();
        let corner = [10.0, bx.gravity_stiffness_range_nm_per_rad().1];
        let pm = point_margins(&fam, &corner).unwrap();
        assert!(pm.stable && pm.gm_db.is_finite() && pm.pm_deg.is_finite());
        let mut cost = ProofCost::default();
        for (mult, worst, pick) in [
            (Multiplier::Gain, pm.gm_db, (|m: &PointMargins| m.gm_db) as fn(&PointMargins) -> f64),
            (Multiplier::Phase, pm.pm_deg, |m: &PointMargins| m.pm_deg),
        ] {
            let above = prove_level(&fam, w0, mult, worst + 0.2, pick, &mut cost).unwrap();
            assert!(!matches!(above, LevelOutcome::Proved), "{mult:?}: proved above the worst {worst}");
            let below = prove_level(&fam, w0, mult, worst - 0.2, pick, &mut cost).unwrap();
            assert!(matches!(below, LevelOutcome::Proved), "{mult:?}: not proved below the worst {worst}");
        }
    }

    #[test]
    fn pair_of_stable_polynomials_with_stable_segment_is_clear() {
        // (s+1)(s+2) = s²+3s+2 and (s+1)(s+3) = s²+4s+3: every convex combination
        // s² + (3+λ)s + (2+λ) is Hurwitz.
        let mut cost = ProofCost::default();
        assert!(matches!(
            pair_clear(&cpoly(&[2.0, 3.0, 1.0]), &cpoly(&[3.0, 4.0, 1.0]), &mut cost),
            Pair::Clear
        ));
    }

    #[test]
    fn segment_through_an_axis_root_is_not_clear() {
        // s² + 2s + 1 and s² − 2s + 1: the midpoint s² + 1 has roots ±j.
        let mut cost = ProofCost::default();
        assert!(matches!(
            pair_clear(&cpoly(&[1.0, 2.0, 1.0]), &cpoly(&[1.0, -2.0, 1.0]), &mut cost),
            Pair::NotClear
        ));
        // s + 1 and s − 1: the midpoint s has a root at 0.
        assert!(matches!(pair_clear(&cpoly(&[1.0, 1.0]), &cpoly(&[-1.0, 1.0]), &mut cost), Pair::NotClear));
    }
}
