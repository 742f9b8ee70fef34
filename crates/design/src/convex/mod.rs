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

mod affine_loop;
mod convex_concave;
mod error;
mod exact_check;
mod filter_search;
mod grid;
mod result;
mod socp;
mod specification;

pub use affine_loop::pid_filter_tf;
pub use convex_concave::{design_pid_fixed_filter, MAX_REFINEMENTS};
pub use error::ConvexError;
pub use exact_check::SEARCH_REL_TOL;
pub use filter_search::{
    default_filter_grid, design_pid_convex, design_pid_convex_over, find_stabilizing_initial_point,
};
pub use result::{ConvexPidResult, ModelCheck};
pub use socp::ACTIVE_FACTOR;
pub use specification::{forbidden_disk, ConvexPidSettings};

#[cfg(test)]
mod tests;

/// Evidence for the known limitation in the module docs: closed-loop damping
/// of the flexible-joint designs reported by the tests (gains rounded to 6
/// digits), for k = 10, 31, 55.
#[cfg(test)]
mod damping_probe;
