//! The linearized second-order cone program of one convex-concave step: the
//! |S|, |T| and forbidden-disk rows around the current iterate, solved by
//! clarabel over an active set of rows (cutting planes).

use super::affine_loop::eval_l;
use super::error::ConvexError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use num_complex::Complex64;
use std::time::Instant;

/// Scaled specification constants used by the SOCP rows.
pub(super) struct Spec {
    pub(super) inv_ms: f64,
    pub(super) mt: Option<f64>,
    pub(super) disk: Option<(f64, f64)>,
    pub(super) kd_max: Option<f64>,
}

/// Largest violations `(ms rows, other rows)` of the true gridded constraints at x.
pub(super) fn violations(coeffs: &[[Complex64; 3]], x: &[f64; 3], sp: &Spec) -> (f64, f64) {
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
pub(super) fn solve_socp_active(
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
pub(super) struct SocpOut {
    pub(super) x: Vec<f64>,
    pub(super) time: f64,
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
