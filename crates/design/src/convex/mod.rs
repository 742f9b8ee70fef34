//! Convex design of a PID with a fixed second-order filter, in the manner of
//! Hast, Åström, Bernhardsson & Boyd, "PID design by convex-concave
//! optimization", European Control Conference (ECC) 2013.
//!
//! Controller: `C(s) = (Kp + Ki/s + Kd·s) · F(s)`,
//! `F(s) = 1 / (s²/ωf² + 2ζf·s/ωf + 1)` with ωf (rad/s) and ζf fixed.
//! For a fixed F the loop `L(jω) = C(jω)·G(jω)` is affine in `x = (Kp, Ki, Kd)`:
//! `L = Kp·H + Ki·H/(jω) + Kd·jω·H`, `H = F·G`.
//!
//! Specifications, imposed jointly for every plant of the model set on a
//! frequency grid (log-spaced, densified around lightly damped plant poles,
//! never *at* a jω-axis pole, where G is infinite):
//! - `|S| ≤ Ms` ⇔ `|1 + L| ≥ 1/Ms` (the outside of a disk: nonconvex);
//! - `|T| ≤ Mt` ⇔ `|L| ≤ Mt·|1 + L|`;
//! - optionally "GM ≥ g dB and PM ≥ p°" through a forbidden disk (see
//!   [`forbidden_disk`]): `|L − c| ≥ r`.
//!
//! Convex-concave procedure (Hast et al. 2013, §III–IV): each nonconvex
//! constraint `|z(x)| ≥ ρ`, with z affine in x, is replaced by its
//! linearization around the current iterate, `Re(conj(z_k)/|z_k| · z(x)) ≥ ρ`.
//! Because `Re(conj(u)·z) ≤ |z|` for every unit u, the linearized constraint
//! *implies* the true one: it is an inner (conservative) approximation, and it
//! is tight at `x_k`. So `x_k` is feasible for problem k, every solution is
//! feasible for the true (gridded) constraints, and the objective (maximize
//! Ki, the integrated-error proxy for load disturbances of Hast et al.) is
//! monotonically non-decreasing. With the `|T|` bound the problem is a
//! second-order cone program (SOCP), solved here with clarabel.
//!
//! Stability is preserved from iterate to iterate on the grid: the feasible
//! set of problem k is convex and contains `x_k` and `x_{k+1}`, and every point
//! of it keeps `Re(conj(u)(1 + L)) ≥ 1/Ms > 0`, so as x moves along the segment
//! the Nyquist curve never passes through −1 at a grid frequency (Hast et al.
//! make the same argument). Between grid points nothing is guaranteed, so
//! every iterate is **checked on the exact loop** ([`plant::margins`]
//! with its closed-loop roots) against the solver's own constraints, to the
//! search tolerance [`SEARCH_REL_TOL`]: when a peak or crossing between grid
//! points violates a constraint, its frequency is added to the grid and the
//! procedure continues (a few refinement rounds), and the result flag
//! [`ConvexPidResult::within_constraints`] says whether the final point is
//! within them. That flag steers the search (the outer filter search keeps
//! only designs within it); it is not a certificate. Whether a controller
//! meets a specification is decided by the acceptance rule,
//! [`crate::evaluate::acceptance`]; the design pipeline certifies its convex
//! warm start with it.
//!
//! **Known limitation (undamped plants).** Maximizing Ki alone drives Kp to its
//! bound 0 for the flexible joint, putting the controller zeros
//! `Kd s² + Ki` on the jω axis at ≈ the first plant mode (≈ 4.83 rad/s): a near
//! cancellation. The exact root check then reports "stable" with closed-loop
//! damping ratios of 1e-7…1e-4. The designs meet the stated constraints
//! (Ms, Mt, GM, PM, stability) but are fragile, and they settle extremely
//! slowly; rounding the gains to 6 digits can make them unstable (the ignored
//! test `damping_probe::probe` prints the damping). The convex problem has no
//! damping constraint: a design's `min_damping_ratio` requirement is checked
//! by the acceptance rule on the design the local search refines from this
//! warm start.
//!
//! If the initial point does not meet the specification, a phase-1 problem
//! first minimizes slack variables added to the constraints (again by the
//! convex-concave procedure, again monotone); the Ms-row slack is kept below
//! `1/Ms − min|1 + L₀|`, so −1 stays excluded during phase 1 too.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use num_complex::Complex64;
use plant::Margins;
use plant::Stability;
use plant::{PlantError, TransferFunction};
use rayon::prelude::*;
use std::time::Instant;

/// Relative tolerance of the search (numerical noise of the solver only) when
/// the exact loop is compared with the solver's constraints: e.g. the Ms
/// constraint counts as met when the exact peak is ≤ `ms_max·(1 +
/// SEARCH_REL_TOL)`. It decides where the grid is refined and which designs
/// the outer filter search keeps; acceptance is exact
/// ([`crate::evaluate::acceptance`]).
pub const SEARCH_REL_TOL: f64 = 1e-6;

/// Number of grid-refinement rounds after an exact check finds a violation
/// between grid points.
pub const MAX_REFINEMENTS: usize = 6;

/// Settings of the convex PID design.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPidSettings {
    /// Upper bound on the sensitivity peak `‖S‖∞` (dimensionless, > 0,
    /// finite). Default 1.4.
    pub ms_max: f64,
    /// Upper bound on the complementary sensitivity peak `‖T‖∞`
    /// (dimensionless, > 0; `f64::INFINITY` disables it). Default 1.3.
    pub mt_max: f64,
    /// Gain-margin requirement g in dB (every phase crossover at least g dB
    /// from 0 dB), imposed through the forbidden disk of [`forbidden_disk`].
    /// Default None.
    pub gm_db: Option<f64>,
    /// Phase-margin requirement p in degrees (every gain crossover has
    /// |PM| ≥ p), imposed through the forbidden disk of [`forbidden_disk`].
    /// Default None.
    pub pm_deg: Option<f64>,
    /// Number of log-spaced grid frequencies (densification points around
    /// lightly damped plant poles come on top). Default 300.
    pub grid_points: usize,
    /// Maximum number of SOCP solves per design (phase 1 + phase 2, all
    /// refinement rounds together). Default 100.
    pub max_iterations: usize,
    /// Convergence tolerance: stop when Ki changes by less than `tol`
    /// relative between two iterations. Default 1e-6.
    pub tol: f64,
    /// Optional bound on the controller noise gain `Kd·ωf²` (the coefficient
    /// of the high-frequency asymptote `C(jω) ≈ Kd·ωf²/(jω)`; units of
    /// controller gain × rad/s). Default None.
    pub max_noise_gain: Option<f64>,
}

impl Default for ConvexPidSettings {
    fn default() -> Self {
        ConvexPidSettings {
            ms_max: 1.4,
            mt_max: 1.3,
            gm_db: None,
            pm_deg: None,
            grid_points: 300,
            max_iterations: 100,
            tol: 1e-6,
            max_noise_gain: None,
        }
    }
}

/// Exact evaluation of the designed loop for one plant of the model set.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCheck {
    /// Closed-loop stability from the roots of `D + N` (no cancellation).
    pub stability: Stability,
    /// Headline gain margin (closest to 0 dB), dB; None without phase crossover.
    pub gm_db: Option<f64>,
    /// Smallest |gain margin| over all phase crossovers, dB (None without any).
    pub worst_abs_gm_db: Option<f64>,
    /// Headline phase margin (smallest |PM|), degrees; None without gain crossover.
    pub pm_deg: Option<f64>,
    /// Exact `‖S‖∞` (None unless the closed loop is stable or marginal).
    pub ms: Option<f64>,
    /// Exact `‖T‖∞` (None unless the closed loop is stable or marginal).
    pub mt: Option<f64>,
    /// True when the exact loop is stable and within every constraint of the
    /// settings (Ms, Mt, GM, PM) to [`SEARCH_REL_TOL`].
    pub within_constraints: bool,
}

/// Result of a convex PID design.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPidResult {
    /// Proportional gain Kp (dimensionless controller gain units).
    pub kp: f64,
    /// Integral gain Ki (gain·rad/s).
    pub ki: f64,
    /// Derivative gain Kd (gain·s).
    pub kd: f64,
    /// Filter natural frequency ωf, rad/s.
    pub wf_rad_s: f64,
    /// Filter damping ratio ζf (dimensionless).
    pub zf: f64,
    /// Number of SOCP solves (phase 1 and 2, all refinement rounds).
    pub iterations: usize,
    /// Total clarabel solve time over all SOCPs, seconds.
    pub solver_time_s: f64,
    /// Total wall time of the design including the exact checks, seconds.
    pub wall_time_s: f64,
    /// True when the convex-concave iteration converged (Ki change < tol)
    /// before `max_iterations`.
    pub converged: bool,
    /// Exact closed-loop stability per model (same order as the plants).
    pub per_model_stable: Vec<bool>,
    /// Exact margins and peaks per model (same order as the plants).
    pub per_model: Vec<ModelCheck>,
    /// True only when every model's exact loop is stable and within every
    /// constraint of the settings to [`SEARCH_REL_TOL`] (the search's
    /// criterion; certify the controller with [`crate::evaluate::certify`]).
    /// Callers must check this flag.
    pub within_constraints: bool,
    /// Number of grid frequencies used in the last round.
    pub grid_size: usize,
}

impl ConvexPidResult {
    /// The compensator `C(s) = (Kd s² + Kp s + Ki)·ωf² / (s·(s² + 2ζf ωf s + ωf²))`.
    pub fn controller(&self) -> Result<TransferFunction, PlantError> {
        pid_filter_tf([self.kp, self.ki, self.kd], self.wf_rad_s, self.zf)
    }
}

/// Errors of the convex design.
#[derive(Debug, Clone, PartialEq)]
pub enum ConvexError {
    /// Invalid settings or arguments.
    Invalid {
        /// Offending field.
        field: String,
        /// Explanation.
        message: String,
    },
    /// No initial point stabilizing every model was found.
    NoStabilizingInitialPoint {
        /// ωf of the attempted filter, rad/s.
        wf_rad_s: f64,
        /// ζf of the attempted filter.
        zf: f64,
    },
    /// The given initial point does not stabilize a model exactly.
    InitialPointNotStabilizing {
        /// Index of the first model not stabilized.
        model: usize,
    },
    /// The SOCP solver did not return a solution.
    Socp {
        /// Iteration (1-based SOCP solve count).
        iteration: usize,
        /// Solver status.
        status: String,
    },
    /// Phase 1 could not reach the specification: the slack stalled above 0.
    SpecificationInfeasible {
        /// SOCP solves done.
        iterations: usize,
        /// Remaining slack on the |S| rows (in units of |1 + L|).
        slack_ms: f64,
        /// Remaining slack on the |T| / disk rows (in units of |L|).
        slack_other: f64,
    },
    /// No filter of the outer search gave a design within the constraints.
    NoCertifiedDesign {
        /// Filters tried.
        tried: usize,
        /// Last error or reason met.
        last: String,
    },
    /// An error from the plant crate (building or evaluating a loop).
    Plant(PlantError),
}

impl std::fmt::Display for ConvexError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConvexError::Invalid { field, message } => write!(f, "{field}: {message}"),
            ConvexError::NoStabilizingInitialPoint { wf_rad_s, zf } => write!(
                f,
                "no stabilizing initial point found (filter ωf = {wf_rad_s:.4} rad/s, ζf = {zf:.3})"
            ),
            ConvexError::InitialPointNotStabilizing { model } => write!(
                f,
                "the initial point does not stabilize model {model} (exact closed-loop check)"
            ),
            ConvexError::Socp { iteration, status } => {
                if status.contains("Infeasible") {
                    write!(f, "SOCP infeasible at iteration {iteration} ({status})")
                } else {
                    write!(f, "SOCP failed at iteration {iteration}: solver status {status}")
                }
            }
            ConvexError::SpecificationInfeasible {
                iterations,
                slack_ms,
                slack_other,
            } => write!(
                f,
                "specification appears infeasible: phase-1 slack stalled at {slack_ms:.3e} (|S| rows), {slack_other:.3e} (|T|/disk rows) after {iterations} SOCP solves"
            ),
            ConvexError::NoCertifiedDesign { tried, last } => write!(
                f,
                "no certified design over {tried} filter settings (last: {last})"
            ),
            ConvexError::Plant(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ConvexError {}

impl From<PlantError> for ConvexError {
    fn from(e: PlantError) -> Self {
        ConvexError::Plant(e)
    }
}

/// The forbidden disk for "GM ≥ g dB and PM ≥ p°": returns `(c, r)`, centre c
/// (a real number ≤ 0, on the negative real axis) and radius r > 0.
///
/// Geometry: with `A = 10^{g/20}` the disk must contain the real segment
/// `[−A, −1/A]` (a phase crossover there would have a gain margin below g dB,
/// upper or lower), and the unit-circle arc `e^{j(π±θ)}`, θ ∈ [0, p] (a gain
/// crossover there would have |PM| < p). For the centre `c = −c₀`, c₀ ≥ 0, the
/// segment needs `r ≥ max(A − c₀, c₀ − 1/A)`; the squared distance from −c₀ to
/// the arc point at angle θ is `c₀² − 2c₀ cos θ + 1`, increasing in θ, so the
/// arc needs `r ≥ √(c₀² − 2c₀ cos p + 1)`. The smallest disk minimizes the
/// maximum of these (a convex function of c₀), found by golden-section search.
/// With only a PM requirement the segment degenerates to the point −1 and, for
/// p ≤ 90°, the disk is the one with the arc's chord as diameter (c₀ = cos p,
/// r = sin p). With only a GM requirement it is the disk on the segment as
/// diameter. Note this single disk is conservative: for g = 20 dB it excludes
/// the unit circle within ±78.6° of −1 and implies |1 + L| ≥ 0.9.
/// Returns None when neither requirement is given.
pub fn forbidden_disk(gm_db: Option<f64>, pm_deg: Option<f64>) -> Option<(f64, f64)> {
    if gm_db.is_none() && pm_deg.is_none() {
        return None;
    }
    let a = 10f64.powf(gm_db.unwrap_or(0.0).max(0.0) / 20.0);
    let cp = pm_deg.map(|p| p.to_radians().cos());
    let phi = |c0: f64| -> f64 {
        let mut r = (a - c0).max(c0 - 1.0 / a);
        if let Some(cp) = cp {
            r = r.max((c0 * c0 - 2.0 * c0 * cp + 1.0).max(0.0).sqrt());
        }
        r
    };
    let (mut lo, mut hi) = (0.0, a + 2.0);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let m1 = hi - g * (hi - lo);
        let m2 = lo + g * (hi - lo);
        if phi(m1) <= phi(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let c0 = 0.5 * (lo + hi);
    Some((-c0, phi(c0)))
}

/// The compensator `C(s) = (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζf s/ωf + 1)` as a
/// transfer function: `ωf²(Kd s² + Kp s + Ki) / (s (s² + 2ζf ωf s + ωf²))`.
pub fn pid_filter_tf(x: [f64; 3], wf_rad_s: f64, zf: f64) -> Result<TransferFunction, PlantError> {
    let w2 = wf_rad_s * wf_rad_s;
    TransferFunction::new(&[x[2] * w2, x[0] * w2, x[1] * w2], &[1.0, 2.0 * zf * wf_rad_s, w2, 0.0])
}

/// Frequencies (rad/s, > 0) of the lightly damped (ζ ≤ 0.1) or jω-axis poles
/// of the plants.
fn resonances(plants: &[TransferFunction]) -> Result<Vec<(f64, bool)>, PlantError> {
    let mut out = Vec::new();
    for g in plants {
        let poles = g.poles()?;
        let floor = 1e-6 * plant::characteristic_frequency(&poles);
        for p in poles {
            if p.im > 0.0 && p.norm() > 0.0 && p.re.abs() <= 0.1 * p.norm() {
                out.push((p.norm(), plant::is_on_axis(p, floor)));
            }
        }
    }
    Ok(out)
}

/// Characteristic frequency span (rad/s) of the plant set and filter.
fn freq_span(plants: &[TransferFunction], wf: f64) -> Result<(f64, f64), PlantError> {
    let mut lo = wf;
    let mut hi = wf;
    for g in plants {
        let mut r = g.poles()?;
        r.extend(g.zeros()?);
        for p in r {
            let m = p.norm();
            if m > 0.0 && m.is_finite() {
                lo = lo.min(m);
                hi = hi.max(m);
            }
        }
    }
    Ok((lo, hi))
}

/// The design grid: `n` log-spaced points over `[span_lo/100, span_hi·100]`
/// plus points at relative offsets ±(1e-4 … 0.1) around each lightly damped
/// plant pole; frequencies within 1e-9 relative of a jω-axis pole are removed.
fn design_grid(plants: &[TransferFunction], wf: f64, n: usize) -> Result<Vec<f64>, PlantError> {
    let (lo, hi) = freq_span(plants, wf)?;
    let (l0, l1) = ((lo / 100.0).log10(), (hi * 100.0).log10());
    let n = n.max(10);
    let mut w: Vec<f64> = (0..n).map(|i| 10f64.powf(l0 + (l1 - l0) * i as f64 / (n - 1) as f64)).collect();
    let res = resonances(plants)?;
    for &(wr, _) in &res {
        for d in [1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 2e-2, 5e-2, 0.1] {
            w.push(wr * (1.0 - d));
            w.push(wr * (1.0 + d));
        }
    }
    // Around the filter corner as well (a lightly damped filter peaks there).
    for d in [0.05, 0.1, 0.2] {
        w.push(wf * (1.0 - d));
        w.push(wf * (1.0 + d));
    }
    finish_grid(&mut w, &res);
    Ok(w)
}

fn finish_grid(w: &mut Vec<f64>, res: &[(f64, bool)]) {
    w.retain(|&x| {
        x > 0.0 && x.is_finite() && !res.iter().any(|&(wr, axis)| axis && (x - wr).abs() <= 1e-9 * wr)
    });
    w.sort_by(|a, b| a.total_cmp(b));
    w.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
}

/// Add `w` and nearby points to a grid (call [`finish_grid`] afterwards).
fn add_points(grid: &mut Vec<f64>, w: f64) {
    if w.is_finite() && w > 0.0 {
        for d in [0.0, -1e-3, 1e-3, -1e-2, 1e-2, -3e-2, 3e-2] {
            grid.push(w * (1.0 + d));
        }
    }
}

/// Densify around the natural frequency of the controller zero pair
/// `Kd s² + Kp s + Ki` (when it is lightly damped).
fn densify_controller_zeros(grid: &mut Vec<f64>, x: &[f64; 3], res: &[(f64, bool)]) {
    let (kp, ki, kd) = (x[0], x[1], x[2]);
    if kd > 0.0 && ki > 0.0 {
        let wz = (ki / kd).sqrt();
        let zeta = kp / (2.0 * (ki * kd).sqrt());
        if zeta < 0.5 {
            for d in [1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1] {
                grid.push(wz * (1.0 - d));
                grid.push(wz * (1.0 + d));
            }
            grid.push(wz);
        }
    }
    finish_grid(grid, res);
}

/// Frequencies |Im p| (rad/s) of the closed-loop poles that are not strictly
/// stable, over all models (empty when every closed loop is stable).
fn unstable_pole_freqs(
    plants: &[TransferFunction],
    x: [f64; 3],
    wf: f64,
    zf: f64,
) -> Result<Vec<f64>, ConvexError> {
    let c = pid_filter_tf(x, wf, zf)?;
    let mut out = Vec::new();
    for g in plants {
        let l = c.series(g);
        if !plant::closed_loop_clearly_stable(&l)? {
            let poles = plant::closed_loop_poles(&l)?;
            let floor = 1e-6 * plant::characteristic_frequency(&poles);
            for p in &poles {
                if (p.re >= 0.0 || plant::is_on_axis(*p, floor)) && p.im >= 0.0 {
                    out.push(p.im.max(1e-12));
                }
            }
            if out.is_empty() {
                out.push(f64::NAN);
            }
        }
    }
    Ok(out)
}

/// Coefficients `a` with `L(jω) = a·x` for every (model, frequency) pair.
fn loop_coeffs(plants: &[TransferFunction], wf: f64, zf: f64, grid: &[f64]) -> Vec<[Complex64; 3]> {
    let j = Complex64::new(0.0, 1.0);
    let mut out = Vec::with_capacity(plants.len() * grid.len());
    for g in plants {
        for &w in grid {
            let s = j * w;
            let f = 1.0 / (s * s / (wf * wf) + 2.0 * zf * s / wf + 1.0);
            let h = f * g.freq_response(w);
            out.push([h, h / s, h * s]);
        }
    }
    out
}

fn eval_l(a: &[Complex64; 3], x: &[f64; 3]) -> Complex64 {
    a[0] * x[0] + a[1] * x[1] + a[2] * x[2]
}

/// Scaled specification constants used by the SOCP rows.
struct Spec {
    inv_ms: f64,
    mt: Option<f64>,
    disk: Option<(f64, f64)>,
    kd_max: Option<f64>,
}

/// Largest violations `(ms rows, other rows)` of the true gridded constraints at x.
fn violations(coeffs: &[[Complex64; 3]], x: &[f64; 3], sp: &Spec) -> (f64, f64) {
    let mut v1 = f64::NEG_INFINITY;
    let mut v2 = f64::NEG_INFINITY;
    for a in coeffs {
        let l = eval_l(a, x);
        v1 = v1.max(sp.inv_ms - (1.0 + l).norm());
        if let Some(mt) = sp.mt {
            v2 = v2.max(l.norm() - mt * (1.0 + l).norm());
        }
        if let Some((c, r)) = sp.disk {
            v2 = v2.max(r - (l - c).norm());
        }
    }
    (v1, v2)
}

const ROW_MS: u8 = 1;
const ROW_MT: u8 = 2;
const ROW_DISK: u8 = 4;

/// Initial active set at x: the rows whose true constraint is within a factor
/// [`ACTIVE_FACTOR`] of its bound (the others are far from active).
fn active_rows(coeffs: &[[Complex64; 3]], x: &[f64; 3], sp: &Spec) -> Vec<u8> {
    let k = ACTIVE_FACTOR;
    coeffs
        .iter()
        .map(|a| {
            let l = eval_l(a, x);
            let z = (1.0 + l).norm();
            let mut m = 0u8;
            if z <= k * sp.inv_ms {
                m |= ROW_MS;
            }
            if let Some(mt) = sp.mt {
                if l.norm() * k >= mt * z {
                    m |= ROW_MT;
                }
            }
            if let Some((c, r)) = sp.disk {
                if (l - c).norm() <= k * r {
                    m |= ROW_DISK;
                }
            }
            m
        })
        .collect()
}

/// Rows whose true constraint is violated (beyond `eps`) at x, as a mask.
fn violated_rows(coeffs: &[[Complex64; 3]], x: &[f64; 3], sp: &Spec, eps: (f64, f64)) -> Vec<u8> {
    coeffs
        .iter()
        .map(|a| {
            let l = eval_l(a, x);
            let z = (1.0 + l).norm();
            let mut m = 0u8;
            if sp.inv_ms - z > eps.0 {
                m |= ROW_MS;
            }
            if let Some(mt) = sp.mt {
                if l.norm() - mt * z > eps.1 {
                    m |= ROW_MT;
                }
            }
            if let Some((c, r)) = sp.disk {
                if r - (l - c).norm() > eps.1 {
                    m |= ROW_DISK;
                }
            }
            m
        })
        .collect()
}

/// Rows within this factor of their bound enter the SOCP from the start; the
/// others are added when the solution violates them (cutting planes).
pub const ACTIVE_FACTOR: f64 = 2.0;

/// Solve the linearized SOCP with an active set of rows: start from the
/// near-active rows, add every row the solution violates (true constraint),
/// and re-solve until the solution meets every gridded constraint (or the
/// full linearized problem was solved). Returns the solution and solver time.
fn solve_socp_active(
    coeffs: &[[Complex64; 3]],
    xk: &[f64; 3],
    sp: &Spec,
    slack: Option<(f64, f64, f64, f64)>,
    iteration: usize,
) -> Result<SocpOut, ConvexError> {
    let mut sel = active_rows(coeffs, xk, sp);
    let mut time = 0.0;
    // Slack values shift the true constraints in phase 1; allow them.
    let eps = match slack {
        Some((t1, t2, _, _)) => (t1 + 1e-9, t2 + 1e-9),
        None => (1e-9, 1e-9),
    };
    loop {
        let out = solve_socp(coeffs, xk, sp, slack, &sel, iteration)?;
        time += out.time;
        let xn = [out.x[0].max(0.0), out.x[1].max(0.0), out.x[2].max(0.0)];
        let viol = violated_rows(coeffs, &xn, sp, eps);
        let mut added = false;
        for (m, v) in sel.iter_mut().zip(&viol) {
            if *v & !*m != 0 {
                *m |= *v;
                added = true;
            }
        }
        if !added {
            return Ok(SocpOut { x: out.x, time });
        }
    }
}

/// One affine row of a cone constraint: sparse coefficients (variable index,
/// value) and the constant term.
type ConeRow = (Vec<(usize, f64)>, f64);

/// Outcome of one SOCP.
struct SocpOut {
    x: Vec<f64>,
    time: f64,
}

/// Build and solve the linearized SOCP around `xk`.
/// Phase 1 (`slack = Some((t1max, t2max, t1min, t2min))`): variables
/// (kp, ki, kd, t1, t2), minimize t1 + t2. Phase 2: variables (kp, ki, kd),
/// maximize ki.
fn solve_socp(
    coeffs: &[[Complex64; 3]],
    xk: &[f64; 3],
    sp: &Spec,
    slack: Option<(f64, f64, f64, f64)>,
    sel: &[u8],
    iteration: usize,
) -> Result<SocpOut, ConvexError> {
    let n = if slack.is_some() { 5 } else { 3 };
    // Nonnegative-cone rows first, then 3-dimensional SOC blocks.
    let mut lin: Vec<ConeRow> = Vec::new();
    let mut soc: Vec<[ConeRow; 3]> = Vec::new();
    let has_t = slack.is_some();
    for (a, &mask) in coeffs.iter().zip(sel) {
        if mask == 0 {
            continue;
        }
        let lk = eval_l(a, xk);
        let z = 1.0 + lk;
        let zn = z.norm();
        let u = if zn > 0.0 { z / zn } else { Complex64::new(1.0, 0.0) };
        // Re(conj(u)·(1 + L)) = Re(conj u) + g·x
        let g: [f64; 3] = [(u.conj() * a[0]).re, (u.conj() * a[1]).re, (u.conj() * a[2]).re];
        let ure = u.re;
        let sc = 1.0 / (g[0].abs() + g[1].abs() + g[2].abs() + 1.0);
        // |S| row: g·x + t1 ≥ 1/Ms − Re u  →  −g·x − t1 + s = Re u − 1/Ms.
        let mut row: Vec<(usize, f64)> = (0..3).map(|i| (i, -g[i] * sc)).collect();
        if has_t {
            row.push((3, -sc));
        }
        if mask & ROW_MS != 0 {
            lin.push((row, (ure - sp.inv_ms) * sc));
        }
        if let (Some(mt), true) = (sp.mt, mask & ROW_MT != 0) {
            // ‖(Re L, Im L)‖ ≤ Mt(Re u + g·x) + t2
            let sc2 = 1.0
                / (mt * (g[0].abs() + g[1].abs() + g[2].abs())
                    + a.iter().map(|c| c.norm()).sum::<f64>()
                    + 1.0);
            let mut r0: Vec<(usize, f64)> = (0..3).map(|i| (i, -mt * g[i] * sc2)).collect();
            if has_t {
                r0.push((4, -sc2));
            }
            let r1: Vec<(usize, f64)> = (0..3).map(|i| (i, -a[i].re * sc2)).collect();
            let r2: Vec<(usize, f64)> = (0..3).map(|i| (i, -a[i].im * sc2)).collect();
            soc.push([(r0, mt * ure * sc2), (r1, 0.0), (r2, 0.0)]);
        }
        if let (Some((c, r)), true) = (sp.disk, mask & ROW_DISK != 0) {
            // Re(conj(v)(L − c)) ≥ r − t2, v = (L_k − c)/|L_k − c|
            let d = lk - c;
            let dn = d.norm();
            let v = if dn > 0.0 { d / dn } else { Complex64::new(1.0, 0.0) };
            let gd: [f64; 3] = [(v.conj() * a[0]).re, (v.conj() * a[1]).re, (v.conj() * a[2]).re];
            let hd = r + (v.conj() * c).re;
            let sc3 = 1.0 / (gd[0].abs() + gd[1].abs() + gd[2].abs() + 1.0);
            let mut row: Vec<(usize, f64)> = (0..3).map(|i| (i, -gd[i] * sc3)).collect();
            if has_t {
                row.push((4, -sc3));
            }
            lin.push((row, -hd * sc3));
        }
    }
    // Bounds: x ≥ 0.
    for i in 0..3 {
        lin.push((vec![(i, -1.0)], 0.0));
    }
    if let Some(kdm) = sp.kd_max {
        lin.push((vec![(2, 1.0)], kdm));
    }
    if let Some((t1max, t2max, t1min, t2min)) = slack {
        lin.push((vec![(3, 1.0)], t1max));
        lin.push((vec![(3, -1.0)], -t1min));
        lin.push((vec![(4, 1.0)], t2max));
        lin.push((vec![(4, -1.0)], -t2min));
    }
    let m = lin.len() + 3 * soc.len();
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(m);
    let mut r = 0usize;
    for (row, rhs) in &lin {
        for &(j, v) in row {
            ii.push(r);
            jj.push(j);
            vv.push(v);
        }
        b.push(*rhs);
        r += 1;
    }
    for blk in &soc {
        for (row, rhs) in blk {
            for &(j, v) in row {
                ii.push(r);
                jj.push(j);
                vv.push(v);
            }
            b.push(*rhs);
            r += 1;
        }
    }
    let amat = CscMatrix::new_from_triplets(m, n, ii, jj, vv);
    let p = CscMatrix::zeros((n, n));
    let mut q = vec![0.0; n];
    if has_t {
        q[3] = 1.0;
        q[4] = 1.0;
    } else {
        q[1] = -1.0;
    }
    let mut cones: Vec<SupportedConeT<f64>> = vec![SupportedConeT::NonnegativeConeT(lin.len())];
    cones.extend(soc.iter().map(|_| SupportedConeT::SecondOrderConeT(3)));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .map_err(|e| ConvexError::Socp { iteration, status: format!("settings: {e:?}") })?;
    let t_setup = Instant::now();
    let mut solver = DefaultSolver::new(&p, &q, &amat, &b, &cones, settings)
        .map_err(|e| ConvexError::Socp { iteration, status: format!("setup: {e:?}") })?;
    solver.solve();
    let st = solver.solution.status;
    match st {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Ok(SocpOut { x: solver.solution.x.clone(), time: t_setup.elapsed().as_secs_f64() })
        }
        other => Err(ConvexError::Socp { iteration, status: format!("{other:?}") }),
    }
}

/// The exact loop of x on every model against the settings' constraints, to
/// [`SEARCH_REL_TOL`]: each model's check, and the frequencies of the peaks
/// and crossings outside the constraints (where the grid is refined).
fn exact_check(
    plants: &[TransferFunction],
    x: [f64; 3],
    wf: f64,
    zf: f64,
    s: &ConvexPidSettings,
) -> Result<(Vec<ModelCheck>, Vec<f64>), ConvexError> {
    let c = pid_filter_tf(x, wf, zf)?;
    let mut checks = Vec::new();
    let mut bad_freqs = Vec::new();
    for g in plants {
        let l = c.series(g);
        let m: Margins = plant::margins(&l)?;
        let stable = m.closed_loop_stability == Stability::Stable;
        let ms = m.ms;
        let mt = m.mt;
        let mut ok = stable;
        if let (Some(v), Some(w)) = (m.ms, m.ms_freq_rad_s) {
            if v > s.ms_max * (1.0 + SEARCH_REL_TOL) {
                ok = false;
                bad_freqs.push(w);
            }
        } else {
            ok = false;
        }
        if s.mt_max.is_finite() {
            match (m.mt, m.mt_freq_rad_s) {
                (Some(v), _) if v <= s.mt_max * (1.0 + SEARCH_REL_TOL) => {}
                (Some(_), Some(w)) => {
                    ok = false;
                    bad_freqs.push(w);
                }
                _ => ok = false,
            }
        }
        let worst_gm =
            m.phase_crossovers.iter().map(|p| p.gain_margin_db.abs()).min_by(|a, b| a.total_cmp(b));
        if let Some(gdb) = s.gm_db {
            if !m.band_gain_margins.is_empty() {
                ok = false;
            }
            for pc in &m.phase_crossovers {
                if pc.gain_margin_db.abs() < gdb * (1.0 - SEARCH_REL_TOL) {
                    ok = false;
                    bad_freqs.push(pc.freq_rad_s);
                }
            }
        }
        if let Some(pdeg) = s.pm_deg {
            for gc in &m.gain_crossovers {
                if gc.phase_margin_deg.abs() < pdeg * (1.0 - SEARCH_REL_TOL) {
                    ok = false;
                    bad_freqs.push(gc.freq_rad_s);
                }
            }
        }
        checks.push(ModelCheck {
            stability: m.closed_loop_stability,
            gm_db: m.gain_margin_db,
            worst_abs_gm_db: worst_gm,
            pm_deg: m.phase_margin_deg,
            ms,
            mt,
            within_constraints: ok,
        });
    }
    Ok((checks, bad_freqs))
}

fn validate(plants: &[TransferFunction], wf: f64, zf: f64, s: &ConvexPidSettings) -> Result<(), ConvexError> {
    let inv =
        |field: &str, message: &str| ConvexError::Invalid { field: field.into(), message: message.into() };
    if plants.is_empty() {
        return Err(inv("plants", "the model set is empty"));
    }
    for (i, g) in plants.iter().enumerate() {
        if !g.is_proper() {
            return Err(inv(&format!("plants[{i}]"), "the plant must be proper"));
        }
    }
    if !(wf.is_finite() && wf > 0.0) {
        return Err(inv("wf_rad_s", "must be finite and > 0"));
    }
    if !(zf.is_finite() && zf > 0.0) {
        return Err(inv("zf", "must be finite and > 0"));
    }
    if !(s.ms_max.is_finite() && s.ms_max > 0.0) {
        return Err(inv("ms_max", "must be finite and > 0"));
    }
    if !(s.mt_max > 0.0) {
        return Err(inv("mt_max", "must be > 0 (infinity disables it)"));
    }
    if let Some(g) = s.gm_db {
        if !(g.is_finite() && g >= 0.0) {
            return Err(inv("gm_db", "must be finite and ≥ 0"));
        }
    }
    if let Some(p) = s.pm_deg {
        if !(p.is_finite() && (0.0..180.0).contains(&p)) {
            return Err(inv("pm_deg", "must be in [0, 180)"));
        }
    }
    if let Some(n) = s.max_noise_gain {
        if !(n.is_finite() && n > 0.0) {
            return Err(inv("max_noise_gain", "must be finite and > 0"));
        }
    }
    if !(s.tol.is_finite() && s.tol > 0.0) {
        return Err(inv("tol", "must be finite and > 0"));
    }
    if s.max_iterations == 0 {
        return Err(inv("max_iterations", "must be ≥ 1"));
    }
    Ok(())
}

/// Design the PID gains for a fixed filter (ωf rad/s, ζf) by the
/// convex-concave procedure of Hast et al. (2013), starting from `x0 =
/// [Kp, Ki, Kd]`, which must stabilize every plant exactly (Ki > 0 is needed:
/// with Ki = 0 the controller zero cancels its own integrator and the exact
/// check reports the loop marginal). Maximizes Ki subject to the gridded
/// specification of `s` and Kp, Ki, Kd ≥ 0.
///
/// Returns Ok with `within_constraints = false` when the iteration ends on a
/// point that the exact checks do not confirm; returns Err when the SOCP fails or
/// phase 1 cannot reach the specification.
pub fn design_pid_fixed_filter(
    plants: &[TransferFunction],
    wf_rad_s: f64,
    zf: f64,
    x0: [f64; 3],
    s: &ConvexPidSettings,
) -> Result<ConvexPidResult, ConvexError> {
    let start = Instant::now();
    validate(plants, wf_rad_s, zf, s)?;
    let kd_max = check_initial_point(plants, wf_rad_s, zf, x0, s)?;
    let sp = Spec {
        inv_ms: 1.0 / s.ms_max,
        mt: if s.mt_max.is_finite() { Some(s.mt_max) } else { None },
        disk: forbidden_disk(s.gm_db, s.pm_deg),
        kd_max,
    };
    let res = resonances(plants)?;
    let grid = design_grid(plants, wf_rad_s, s.grid_points)?;
    let mut it = Iteration {
        plants,
        wf: wf_rad_s,
        zf,
        sp,
        res,
        grid,
        x: x0,
        iterations: 0,
        solver_time: 0.0,
        stalled_phase1: 0,
        last_slack: f64::INFINITY,
    };
    let mut round = 0usize;
    let (converged, checks) = loop {
        let converged = it.run(s)?;
        let (checks, bad) = exact_check(plants, it.x, wf_rad_s, zf, s)?;
        let all_ok = checks.iter().all(|m| m.within_constraints);
        if all_ok || round >= MAX_REFINEMENTS || it.iterations >= s.max_iterations {
            break (converged, checks);
        }
        // Refine the grid at the frequencies where the exact check failed.
        round += 1;
        let before = it.grid.len();
        for w in bad {
            add_points(&mut it.grid, w);
        }
        finish_grid(&mut it.grid, &it.res);
        if it.grid.len() == before {
            break (converged, checks);
        }
    };
    let per_model_stable: Vec<bool> = checks.iter().map(|m| m.stability == Stability::Stable).collect();
    let within_constraints = checks.iter().all(|m| m.within_constraints);
    Ok(ConvexPidResult {
        kp: it.x[0],
        ki: it.x[1],
        kd: it.x[2],
        wf_rad_s,
        zf,
        iterations: it.iterations,
        solver_time_s: it.solver_time,
        wall_time_s: start.elapsed().as_secs_f64(),
        converged,
        per_model_stable,
        per_model: checks,
        within_constraints,
        grid_size: it.grid.len(),
    })
}

/// Check the initial point `x0` (finite gains ≥ 0, Kd within the noise
/// bound, every loop clearly stable: `plant::closed_loop_clearly_stable`); returns the Kd bound implied by
/// `max_noise_gain` (Kd·ωf² ≤ it).
fn check_initial_point(
    plants: &[TransferFunction],
    wf_rad_s: f64,
    zf: f64,
    x0: [f64; 3],
    s: &ConvexPidSettings,
) -> Result<Option<f64>, ConvexError> {
    if x0.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(ConvexError::Invalid {
            field: "x0".into(),
            message: "gains must be finite and ≥ 0".into(),
        });
    }
    let kd_max = s.max_noise_gain.map(|n| n / (wf_rad_s * wf_rad_s));
    if let Some(kdm) = kd_max {
        if x0[2] > kdm {
            return Err(ConvexError::Invalid {
                field: "x0".into(),
                message: "the initial Kd violates max_noise_gain".into(),
            });
        }
    }
    let c0 = pid_filter_tf(x0, wf_rad_s, zf)?;
    for (i, g) in plants.iter().enumerate() {
        if !plant::closed_loop_clearly_stable(&c0.series(g))? {
            return Err(ConvexError::InitialPointNotStabilizing { model: i });
        }
    }
    Ok(kd_max)
}

/// The state of the convex-concave procedure for one filter: the current
/// iterate, the frequency grid, and the phase-1 progress.
struct Iteration<'a> {
    plants: &'a [TransferFunction],
    wf: f64,
    zf: f64,
    sp: Spec,
    /// The plants' lightly damped poles ([`resonances`]): frequency, rad/s,
    /// and whether the pole is on the jω axis.
    res: Vec<(f64, bool)>,
    grid: Vec<f64>,
    /// Current [Kp, Ki, Kd].
    x: [f64; 3],
    /// SOCP solves so far.
    iterations: usize,
    /// Solver time so far, seconds.
    solver_time: f64,
    /// Consecutive phase-1 steps without slack progress.
    stalled_phase1: usize,
    last_slack: f64,
}

impl Iteration<'_> {
    /// Convex-concave steps on the current grid until Ki changes by less
    /// than `tol` relative (true), the solver fails after progress or no
    /// stable step is found, or the SOCP budget ends (false).
    fn run(&mut self, s: &ConvexPidSettings) -> Result<bool, ConvexError> {
        // Phase-1 slacks must beat the spec by this much before phase 2 starts.
        let d1 = 1e-3 * self.sp.inv_ms;
        let d2 = 1e-3;
        while self.iterations < s.max_iterations {
            // The grid of this iteration: base grid plus points around the
            // controller's zero pair, where a near-cancellation of a plant
            // mode could otherwise slip between grid points.
            let mut g_it = self.grid.clone();
            densify_controller_zeros(&mut g_it, &self.x, &self.res);
            let coeffs = loop_coeffs(self.plants, self.wf, self.zf, &g_it);
            let (v1, v2) = violations(&coeffs, &self.x, &self.sp);
            // Residual violations at solver accuracy do not need phase 1.
            let phase1 = v1 > 1e-7 || v2 > 1e-7;
            if phase1 {
                self.phase1_progress(v1, v2)?;
            }
            self.iterations += 1;
            let slack = if phase1 {
                // t1 ≤ current |S|-row violation < 1/Ms keeps −1 excluded.
                Some((v1.max(0.0) + 1e-9, v2.max(0.0) + 1e-9, -d1, -d2))
            } else {
                None
            };
            let out = match solve_socp_active(&coeffs, &self.x, &self.sp, slack, self.iterations) {
                Ok(o) => o,
                // A numerical failure after progress: keep the last iterate.
                Err(_) if !phase1 && self.iterations > 1 => return Ok(false),
                Err(e) => return Err(e),
            };
            self.solver_time += out.time;
            let xn = [out.x[0].max(0.0), out.x[1].max(0.0), out.x[2].max(0.0)];
            // No stable point on the step: x is the last exactly stable iterate.
            let Some((xt, theta)) = self.stable_step(xn)? else { return Ok(false) };
            let dk = (xt[1] - self.x[1]).abs();
            self.x = xt;
            if !phase1 && theta == 1.0 && dk <= s.tol * self.x[1].abs().max(1e-300) {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Phase-1 bookkeeping at the violations `v1` (|S| rows) and `v2` (the
    /// other rows): an error when −1 is no longer excluded, or when the slack
    /// has not decreased for three steps (the specification looks infeasible).
    fn phase1_progress(&mut self, v1: f64, v2: f64) -> Result<(), ConvexError> {
        if v1 >= self.sp.inv_ms {
            return Err(ConvexError::InitialPointNotStabilizing { model: 0 });
        }
        let slack = v1.max(0.0) + v2.max(0.0);
        if slack >= self.last_slack - 1e-6 * (1.0 + self.last_slack) {
            self.stalled_phase1 += 1;
        } else {
            self.stalled_phase1 = 0;
        }
        self.last_slack = slack;
        if self.stalled_phase1 >= 3 {
            return Err(ConvexError::SpecificationInfeasible {
                iterations: self.iterations,
                slack_ms: v1.max(0.0),
                slack_other: v2.max(0.0),
            });
        }
        Ok(())
    }

    /// The step from x toward the solution `xn`, with exact stability:
    /// backtracked along the segment (every point of it is feasible for this
    /// convex problem), halving at most 8 times, the frequencies of the
    /// offending closed-loop poles added to the grid. The stable point and
    /// its fraction θ of the step, or None when no tried point is stable.
    fn stable_step(&mut self, xn: [f64; 3]) -> Result<Option<([f64; 3], f64)>, ConvexError> {
        let x = self.x;
        let mut theta = 1.0;
        let mut accepted = None;
        for _ in 0..8 {
            let xt =
                [x[0] + theta * (xn[0] - x[0]), x[1] + theta * (xn[1] - x[1]), x[2] + theta * (xn[2] - x[2])];
            let bad = unstable_pole_freqs(self.plants, xt, self.wf, self.zf)?;
            if bad.is_empty() {
                accepted = Some((xt, theta));
                break;
            }
            for w in bad {
                add_points(&mut self.grid, w);
            }
            theta *= 0.5;
        }
        finish_grid(&mut self.grid, &self.res);
        Ok(accepted)
    }
}

/// Search a small grid of gains for an initial point `[Kp, Ki, Kd]` that
/// stabilizes every plant exactly with the filter (ωf, ζf), preferring the
/// one with the smallest gridded sensitivity peak. Gains are scaled by
/// `1/|G(jω_c)|` and ω_c, the geometric mean of the plants' characteristic
/// frequencies. Respects `max_noise_gain` (as `Kd·ωf²`) when given.
pub fn find_stabilizing_initial_point(
    plants: &[TransferFunction],
    wf_rad_s: f64,
    zf: f64,
    max_noise_gain: Option<f64>,
) -> Result<Option<[f64; 3]>, ConvexError> {
    let mut lw = 0.0;
    let mut gs = Vec::new();
    for g in plants {
        let mut r = g.poles()?;
        r.extend(g.zeros()?);
        let w = plant::characteristic_frequency(&r);
        lw += w.ln();
        gs.push(w);
    }
    let wc = (lw / plants.len() as f64).exp();
    let mut mags: Vec<f64> = plants
        .iter()
        .map(|g| g.freq_response(wc * 1.000123).norm())
        .filter(|m| m.is_finite() && *m > 0.0)
        .collect();
    mags.sort_by(|a, b| a.total_cmp(b));
    let ks = if mags.is_empty() { 1.0 } else { 1.0 / mags[mags.len() / 2] };
    let grid = design_grid(plants, wf_rad_s, 120)?;
    let coeffs = loop_coeffs(plants, wf_rad_s, zf, &grid);
    let kd_max = max_noise_gain.map(|n| n / (wf_rad_s * wf_rad_s));
    let mut best: Option<([f64; 3], f64)> = None;
    for ia in 0..=10 {
        let kp = ks * 10f64.powf(-3.0 + 0.4 * ia as f64);
        for ib in 0..=8 {
            let kd = if ib == 0 { 0.0 } else { kp / wc * 10f64.powf(-2.5 + 0.5 * (ib - 1) as f64) };
            if let Some(m) = kd_max {
                if kd > m {
                    continue;
                }
            }
            for ic in 0..3 {
                let ki = kp * wc * 10f64.powf(-3.0 + ic as f64);
                let x = [kp, ki, kd];
                let min_d = coeffs.iter().map(|a| (1.0 + eval_l(a, &x)).norm()).fold(f64::INFINITY, f64::min);
                if let Some((_, b)) = best {
                    if min_d <= b {
                        continue;
                    }
                }
                let c = pid_filter_tf(x, wf_rad_s, zf)?;
                let mut ok = true;
                for g in plants {
                    if !plant::closed_loop_clearly_stable(&c.series(g))? {
                        ok = false;
                        break;
                    }
                }
                if ok {
                    best = Some((x, min_d));
                }
            }
        }
    }
    Ok(best.map(|(x, _)| x))
}

/// Default outer search filters: ωf ∈ ω_c·{0.5, 1, 2, 4, 8, 16}… relative to
/// the geometric mean ω_c of the plants' characteristic frequencies, and
/// ζf ∈ {0.5, 0.7, 1.0}.
pub fn default_filter_grid(plants: &[TransferFunction]) -> Result<(Vec<f64>, Vec<f64>), ConvexError> {
    let mut lw = 0.0;
    for g in plants {
        let mut r = g.poles()?;
        r.extend(g.zeros()?);
        lw += plant::characteristic_frequency(&r).ln();
    }
    let wc = (lw / plants.len().max(1) as f64).exp();
    let wfs = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0].iter().map(|m| m * wc).collect();
    Ok((wfs, vec![0.3, 0.5, 0.7, 1.0]))
}

/// Convex PID design with an outer search over the given filter values
/// (ωf in rad/s, ζf): for each, find a stabilizing initial point, run
/// [`design_pid_fixed_filter`], and return the design within the constraints
/// with the largest Ki. Err when no filter gives one.
pub fn design_pid_convex_over(
    plants: &[TransferFunction],
    wfs: &[f64],
    zfs: &[f64],
    s: &ConvexPidSettings,
) -> Result<ConvexPidResult, ConvexError> {
    let start = Instant::now();
    // The filters are independent: designed in parallel (rayon; in `design`
    // they share the cores with the global search), then taken in order, so
    // the result is that of the sequential loop.
    let filters: Vec<(f64, f64)> = wfs.iter().flat_map(|&wf| zfs.iter().map(move |&zf| (wf, zf))).collect();
    let outcomes: Vec<Result<Option<Result<ConvexPidResult, ConvexError>>, ConvexError>> = filters
        .par_iter()
        .map(|&(wf, zf)| {
            Ok(find_stabilizing_initial_point(plants, wf, zf, s.max_noise_gain)?
                .map(|x0| design_pid_fixed_filter(plants, wf, zf, x0, s)))
        })
        .collect();
    let mut best: Option<ConvexPidResult> = None;
    let mut last = String::from("nothing tried");
    let mut tried = 0usize;
    let mut total_iter = 0usize;
    let mut total_solver = 0.0;
    for (&(wf, zf), outcome) in filters.iter().zip(outcomes) {
        tried += 1;
        match outcome? {
            None => {
                last = ConvexError::NoStabilizingInitialPoint { wf_rad_s: wf, zf }.to_string();
            }
            Some(Ok(r)) => {
                total_iter += r.iterations;
                total_solver += r.solver_time_s;
                if r.within_constraints {
                    if best.as_ref().is_none_or(|b| r.ki > b.ki) {
                        best = Some(r);
                    }
                } else {
                    last = format!("ωf = {wf}, ζf = {zf}: design not certified by the exact check");
                }
            }
            Some(Err(e @ ConvexError::Invalid { .. })) => return Err(e),
            Some(Err(e)) => last = format!("ωf = {wf}, ζf = {zf}: {e}"),
        }
    }
    match best {
        Some(mut b) => {
            b.iterations = total_iter;
            b.solver_time_s = total_solver;
            b.wall_time_s = start.elapsed().as_secs_f64();
            Ok(b)
        }
        None => Err(ConvexError::NoCertifiedDesign { tried, last }),
    }
}

/// Convex PID design over the default filter grid of [`default_filter_grid`];
/// see [`design_pid_convex_over`]. `iterations` and `solver_time_s` of the
/// result are totals over the whole search.
pub fn design_pid_convex(
    plants: &[TransferFunction],
    s: &ConvexPidSettings,
) -> Result<ConvexPidResult, ConvexError> {
    let (wfs, zfs) = default_filter_grid(plants)?;
    design_pid_convex_over(plants, &wfs, &zfs, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flex(k: f64) -> TransferFunction {
        let (ja, jm, g, l, m) = (0.03, 0.004, 9.81, 0.135, 0.6);
        TransferFunction::new(&[k], &[ja * jm, 0.0, ja * k + m * g * l * jm + k * jm, 0.0, m * g * l * k])
            .unwrap()
    }

    fn report(name: &str, r: &ConvexPidResult) {
        eprintln!(
            "{name}: kp={:.6} ki={:.6} kd={:.6} wf={} zf={} iters={} solver={:.3}s wall={:.3}s conv={} cert={} grid={}",
            r.kp, r.ki, r.kd, r.wf_rad_s, r.zf, r.iterations, r.solver_time_s, r.wall_time_s, r.converged, r.within_constraints, r.grid_size
        );
        for (i, m) in r.per_model.iter().enumerate() {
            eprintln!(
                "  model {i}: {} GM={:?} dB worst|GM|={:?} PM={:?} deg Ms={:?} Mt={:?} ok={}",
                m.stability, m.gm_db, m.worst_abs_gm_db, m.pm_deg, m.ms, m.mt, m.within_constraints
            );
        }
    }

    #[test]
    fn disk_geometry() {
        let (c, r) = forbidden_disk(Some(20.0), None).unwrap();
        assert!((c + 5.05).abs() < 1e-6 && (r - 4.95).abs() < 1e-6);
        let p = 40f64.to_radians();
        let (c, r) = forbidden_disk(None, Some(40.0)).unwrap();
        assert!((c + p.cos()).abs() < 1e-6 && (r - p.sin()).abs() < 1e-6);
        let (c, r) = forbidden_disk(Some(20.0), Some(40.0)).unwrap();
        assert!((c + 5.05).abs() < 1e-6 && (r - 4.95).abs() < 1e-6);
        assert!(forbidden_disk(None, None).is_none());
    }

    /// Dense independent sample of max |S| over [1e-3, 1e4] rad/s.
    fn sampled_ms(r: &ConvexPidResult, g: &TransferFunction) -> f64 {
        let l = r.controller().unwrap().series(g);
        (0..20000)
            .map(|i| 10f64.powf(-3.0 + 7.0 * (i as f64 + 0.5) / 20000.0))
            .map(|w| 1.0 / (1.0 + l.freq_response(w)).norm())
            .fold(0.0, f64::max)
    }

    #[test]
    fn third_order_meets_ms_on_dense_grid() {
        let g = TransferFunction::new(&[1.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
        let s = ConvexPidSettings::default();
        let (wf, zf) = (16.0, 0.5);
        let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
        let r = design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s).unwrap();
        report("1/(s+1)^3", &r);
        assert!(r.within_constraints && r.per_model_stable == vec![true]);
        assert!(sampled_ms(&r, &g) <= s.ms_max * (1.0 + 1e-3));
        assert!(r.per_model[0].mt.unwrap() <= s.mt_max * (1.0 + 1e-5));
        assert!(r.ki > x0[1]);
    }

    #[test]
    fn flexible_joint_k31_ms_mt() {
        let g = flex(31.0);
        let s = ConvexPidSettings::default();
        let (wf, zf) = (10.0, 0.5);
        let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
        let r = design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s).unwrap();
        report("k=31 Ms 1.4 Mt 1.3", &r);
        assert!(r.within_constraints && r.per_model_stable == vec![true]);
        assert!(sampled_ms(&r, &g) <= s.ms_max * (1.0 + 1e-3));
    }

    #[test]
    fn flexible_joint_k31_forbidden_disk() {
        let g = flex(31.0);
        let s = ConvexPidSettings {
            gm_db: Some(20.0),
            pm_deg: Some(40.0),
            mt_max: f64::INFINITY,
            ..Default::default()
        };
        let (wf, zf) = (20.0, 0.3);
        let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
        let r = design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s).unwrap();
        report("k=31 GM 20 dB PM 40 deg (disk)", &r);
        assert!(r.within_constraints && r.per_model_stable == vec![true]);
        let m = &r.per_model[0];
        assert!(m.worst_abs_gm_db.is_none_or(|g| g >= 20.0));
        assert!(m.pm_deg.is_none_or(|p| p.abs() >= 40.0));
    }

    #[test]
    fn flexible_joint_six_k_jointly() {
        let six: Vec<TransferFunction> =
            [10.0, 20.0, 25.0, 31.0, 33.0, 55.0].iter().map(|&k| flex(k)).collect();
        let s = ConvexPidSettings { grid_points: 200, ..Default::default() };
        let (wf, zf) = (20.0, 0.5);
        let x0 = find_stabilizing_initial_point(&six, wf, zf, None).unwrap().unwrap();
        let r = design_pid_fixed_filter(&six, wf, zf, x0, &s).unwrap();
        report("six k, Ms 1.4 Mt 1.3", &r);
        assert!(r.per_model_stable.iter().all(|&b| b));
        assert!(r.within_constraints);
    }

    #[test]
    fn infeasible_spec_is_not_a_success() {
        let g = TransferFunction::new(&[1.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
        let (wf, zf) = (16.0, 0.5);
        let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
        // Ms = 1.0001 is feasible (tiny gains); an answer within the
        // constraints must then really meet it (to the search tolerance).
        let near = ConvexPidSettings { ms_max: 1.0001, ..Default::default() };
        match design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &near) {
            Ok(r) if r.within_constraints => {
                assert!(r.per_model[0].ms.unwrap() <= 1.0001 * (1.0 + SEARCH_REL_TOL))
            }
            _ => {}
        }
        // Impossible: Mt < 1 (T(0) = 1 with the integrator), Ms < 1 (S(j∞) = 1).
        for s in [
            ConvexPidSettings { mt_max: 0.99, ..Default::default() },
            ConvexPidSettings { ms_max: 0.999, ..Default::default() },
        ] {
            match design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s) {
                Err(e) => eprintln!("infeasible spec: {e}"),
                Ok(r) => assert!(!r.within_constraints, "false success: {r:?}"),
            }
        }
    }

    #[test]
    #[ignore = "exploration over filters, slow"]
    fn explore() {
        let six: Vec<TransferFunction> =
            [10.0, 20.0, 25.0, 31.0, 33.0, 55.0].iter().map(|&k| flex(k)).collect();
        let specs = [
            ("ms-mt", ConvexPidSettings::default()),
            (
                "disk",
                ConvexPidSettings {
                    gm_db: Some(20.0),
                    pm_deg: Some(40.0),
                    mt_max: f64::INFINITY,
                    ..Default::default()
                },
            ),
        ];
        for (name, s) in &specs {
            for (set, plants) in [("k31", vec![flex(31.0)]), ("six", six.clone())] {
                for wf in [5.0, 10.0, 20.0, 40.0] {
                    for zf in [0.3, 0.5, 0.7] {
                        let x0 = find_stabilizing_initial_point(&plants, wf, zf, None).unwrap();
                        let Some(x0) = x0 else {
                            eprintln!("{name} {set} wf {wf} zf {zf}: no x0");
                            continue;
                        };
                        match design_pid_fixed_filter(&plants, wf, zf, x0, s) {
                            Ok(r) => report(&format!("{name} {set}"), &r),
                            Err(e) => eprintln!("{name} {set} wf {wf} zf {zf}: err {e}"),
                        }
                    }
                }
            }
        }
    }
}
/// Evidence for the known limitation in the module docs: closed-loop damping
/// of the flexible-joint designs reported by the tests (gains rounded to 6
/// digits), for k = 10, 31, 55.
#[cfg(test)]
mod damping_probe {
    use super::*;
    #[test]
    #[ignore = "diagnostic probe, prints closed-loop damping"]
    fn probe() {
        let (ja, jm, g, l, m) = (0.03, 0.004, 9.81, 0.135, 0.6);
        for (x, wf, zf) in [
            ([0.0, 1.580219, 0.067639], 10.0, 0.5),
            ([0.0, 3.314860, 0.141994], 20.0, 0.5),
            ([0.0, 0.837019, 0.035827], 20.0, 0.3),
        ] {
            for k in [10.0, 31.0, 55.0] {
                let p = TransferFunction::new(
                    &[k],
                    &[ja * jm, 0.0, ja * k + m * g * l * jm + k * jm, 0.0, m * g * l * k],
                )
                .unwrap();
                let cl = plant::closed_loop(&pid_filter_tf(x, wf, zf).unwrap().series(&p)).unwrap();
                let zmin = cl.poles.iter().map(|p| -p.re / p.norm()).fold(f64::INFINITY, f64::min);
                let slow = cl.poles.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
                eprintln!("x {x:?} k {k}: {} min zeta {zmin:.2e} min decay {slow:.3e} 1/s", cl.stability);
            }
        }
    }
}
