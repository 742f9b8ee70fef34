//! Closed-loop stability over the box: the proof by branch and bound on
//! `D + N`, its failing region, and the exact stability boundary along a
//! slice of the box.

use super::certificate::{BoundarySlice, Crossing, FailingRegion, RequirementResult, SubBox, Verdict};
use super::exclusion::{characteristic_frequency, eval_c, jw_parts, mul_asc, CPoly, Ctx, Multiplier};
use super::family::MultilinearFamily;
use super::subdivision::{branch_and_bound, full_box, volume_fraction};
use super::{Budget, BOUNDARY_REL_WIDTH, MAX_LISTED_BOXES, TOL_TANGENT};
use plant::{Complex64, PlantError, Stability};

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

pub(super) fn certify_stability(
    fam: &MultilinearFamily,
    w0: f64,
    budget: Budget,
) -> Result<RequirementResult, PlantError> {
    let full = full_box(fam, None);
    let ctx = Ctx { fam, w0, mult: Multiplier::None };
    let mut wit = |p: &[f64]| -> Result<Option<f64>, PlantError> {
        let st = fam.exact_class(p)?;
        Ok(if st == Stability::Stable { None } else { Some(f64::NAN) })
    };
    let r = branch_and_bound(&ctx, &full, vec![full.clone()], &mut wit, false, budget)?;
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
        "proof: boundary crossing with zero exclusion over {} sub-boxes ({} proved stable, {} proved unstable, {} on the boundary, {} undecided{}); mapping theorem hull of the vertex polynomials, exact pair tests over ω ∈ [0, ∞)",
        r.cost.boxes,
        proved_stable,
        failing.len(),
        r.boundary_violating.len(),
        r.undecided.len(),
        if r.cost.budget_exhausted {
            format!(", the work budget of {} exact pair tests spent", budget.exact_pair_tests)
        } else {
            String::new()
        }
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
