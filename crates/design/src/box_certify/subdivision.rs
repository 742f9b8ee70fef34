//! Branch and bound (step 4 of the method in the module doc of [`super`]):
//! bisection of the box into sub-boxes until each is proved, holds a witness
//! at the boundary resolution, or is undecided at the minimum width; widths
//! and volume fractions of sub-boxes.

use super::certificate::{ProofCost, SubBox};
use super::exclusion::{corners, exact_hull_clear, hull_clear, Ctx, Multiplier};
use super::family::MultilinearFamily;
use super::{Budget, BOUNDARY_REL_WIDTH, MAX_REGION_BOXES, MIN_REL_WIDTH};
use plant::{PlantError, Stability};

/// What one branch-and-bound run found.
#[derive(Default)]
pub(super) struct Bnb {
    /// Sub-boxes proved free of jω roots, with the class of their members.
    pub(super) proved: Vec<(SubBox, Stability)>,
    /// Sub-boxes with a violating vertex, at the boundary resolution.
    pub(super) boundary_violating: Vec<SubBox>,
    /// Sub-boxes undecided at the minimum width (or past the box cap).
    pub(super) undecided: Vec<SubBox>,
    /// First witness (parameter point, value) for margin runs.
    pub(super) witness: Option<(Vec<f64>, f64)>,
    pub(super) cost: ProofCost,
}

pub(super) fn rel_widths(b: &SubBox, full: &SubBox) -> Vec<f64> {
    b.lo.iter()
        .zip(&b.hi)
        .zip(full.lo.iter().zip(&full.hi))
        .map(|((l, h), (fl, fh))| if fh > fl { (h - l) / (fh - fl) } else { 0.0 })
        .collect()
}

pub(super) fn volume_fraction(b: &SubBox, full: &SubBox) -> f64 {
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
/// boundary resolution, or is undecided at the minimum width or past the
/// `budget`.
pub(super) fn branch_and_bound(
    ctx: &Ctx,
    full: &SubBox,
    initial: Vec<SubBox>,
    witness: &mut Witness,
    stop_at_witness: bool,
    budget: Budget,
) -> Result<Bnb, PlantError> {
    let np = ctx.fam.ranges.len();
    let mut out = Bnb::default();
    let mut stack = initial;
    while let Some(b) = stack.pop() {
        // Once a violation is known the verdict is settled; the failing
        // region is resolved within a smaller budget (the rest is reported
        // undecided, never proved).
        let cap = if out.witness.is_some() { MAX_REGION_BOXES.min(budget.boxes) } else { budget.boxes };
        if out.cost.boxes >= cap || out.cost.exact_pair_tests >= budget.exact_pair_tests {
            out.cost.budget_exhausted = true;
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
        let (left, right) = split_widest(b, &widths);
        stack.push(right);
        stack.push(left);
    }
    Ok(out)
}

/// `b` halved across its relatively widest axis (`widths`, from
/// [`rel_widths`]): (lower half, upper half).
pub(super) fn split_widest(b: SubBox, widths: &[f64]) -> (SubBox, SubBox) {
    let ax = widths.iter().enumerate().fold(0, |best, (i, w)| if *w > widths[best] { i } else { best });
    let mid = 0.5 * (b.lo[ax] + b.hi[ax]);
    let mut left = b.clone();
    left.hi[ax] = mid;
    let mut right = b;
    right.lo[ax] = mid;
    (left, right)
}

pub(super) fn full_box(fam: &MultilinearFamily, extra: Option<(f64, f64)>) -> SubBox {
    let mut lo: Vec<f64> = fam.ranges.iter().map(|r| r.0).collect();
    let mut hi: Vec<f64> = fam.ranges.iter().map(|r| r.1).collect();
    if let Some((a, b)) = extra {
        lo.push(a);
        hi.push(b);
    }
    SubBox { lo, hi }
}
