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

mod certificate;
mod exclusion;
mod family;
mod margins;
mod stability;
mod subdivision;

pub use certificate::{
    BoundarySlice, BoxCertificate, Crossing, FailingRegion, GridPeaks, ProofCost, RequirementResult, SubBox,
    Verdict,
};
pub use family::{arm_family, arm_family_of, interval_plant_family, ExactLoopAt, LoopAt, MultilinearFamily};
pub use stability::slice_crossings;

use crate::controller::Controller;
use exclusion::{characteristic_frequency, corners, Multiplier};
use margins::{certify_margin, grid_points, point_margins, MarginSpec};
use plant::{PlantError, TransferFunction};
use stability::certify_stability;
use std::time::Instant;
use subdivision::full_box;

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
/// Cap on the exact (big-integer) vertex-pair tests one proof may spend:
/// the work budget that bounds a proof's time whatever the controller (an
/// exact test costs about 1 µs for the default design's loops and up to a
/// millisecond for loops with lightly damped notch zeros, whose hulls pass
/// the floating-point screen on many sub-boxes). Past it the remaining
/// sub-boxes are `Undecided` — a proof is never claimed unfinished. Counted,
/// not timed, so that a certificate is the same on every machine.
pub const MAX_EXACT_PAIR_TESTS: usize = 20_000;
/// The smaller budget of an attempt to prove a margin level above the
/// requirement (the bracket of the worst case from below, which is
/// information, not the verdict): sub-boxes and exact pair tests.
pub const BRACKET_BUDGET: Budget = Budget { boxes: 2_000, exact_pair_tests: 4_000 };
/// The budget of a proof that decides a verdict (stability, a margin at the
/// required level).
pub const VERDICT_BUDGET: Budget = Budget { boxes: MAX_BOXES, exact_pair_tests: MAX_EXACT_PAIR_TESTS };

/// How much work one branch-and-bound run may do before the sub-boxes left
/// are reported `Undecided`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Sub-boxes tested.
    pub boxes: usize,
    /// Exact vertex-pair tests.
    pub exact_pair_tests: usize,
}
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

pub use crate::family::{ArmBox, BoxPoint, MAX_RANGE_RATIO};

/// Largest number of interval coefficients [`interval_plant_family`] accepts.
pub const MAX_INTERVAL_PARAMETERS: usize = 6;

/// Resolution (relative width per axis) of the failing region of a margin.
pub const MARGIN_REGION_REL_WIDTH: f64 = 1.0 / 32.0;

/// What [`certify_family_with`] computes besides the verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CertifyOptions {
    /// Bisect the failing region of a violated margin (GM, PM) to
    /// [`MARGIN_REGION_REL_WIDTH`]; without it a violated margin has a witness
    /// point only. The failing region of stability is always computed (it is
    /// the proof's by-product). Default: true.
    pub margin_regions: bool,
    /// The work budget of each proof that decides a verdict (stability, a
    /// margin at its required level; the failing region of a margin in
    /// all). Default: [`VERDICT_BUDGET`].
    pub budget: Budget,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        CertifyOptions { margin_regions: true, budget: VERDICT_BUDGET }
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
    let mut stability = certify_stability(fam, w0, opts.budget)?;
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
        opts.budget,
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
        opts.budget,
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
    c.require_proper("controller")?;
    certify_arm_box_controller(&Controller::single(c.clone()), bx, gain_margin_db, phase_margin_deg, opts)
}

/// As [`certify_arm_box_with`], for a controller with one channel per
/// angle the arm measures ([`plant::FlexibleJoint::sensors`]): GM and PM of
/// the loop broken at the plant input.
pub fn certify_arm_box_controller(
    k: &Controller,
    bx: &ArmBox,
    gain_margin_db: f64,
    phase_margin_deg: f64,
    opts: CertifyOptions,
) -> Result<BoxCertificate, PlantError> {
    bx.validate()?;
    if k.feedback().len() != bx.base.sensors.len() {
        return Err(PlantError::Invalid {
            field: "controller".into(),
            message: format!(
                "{} feedback channel(s) for an arm measuring {} angle(s)",
                k.feedback().len(),
                bx.base.sensors.len()
            ),
        });
    }
    let fam = arm_family_of(k.clone(), bx);
    let mut cert = certify_family_with(&fam, gain_margin_db, phase_margin_deg, opts)?;
    for r in &mut cert.requirements {
        r.worst_arm_point = r.worst_point.as_ref().map(|p| bx.point(p[0], p[1]));
    }
    cert.arm_box = Some(bx.clone());
    Ok(cert)
}

#[cfg(test)]
mod tests;
