//! Pole-zero map: open- and closed-loop poles and zeros, with a zoom on
//! each cluster of lightly damped poles.

use super::*;

/// A cluster of lightly damped open-loop poles of similar frequency.
pub(super) struct Cluster {
    poles: Vec<Complex64>,
}

/// Lightly damped (ζ < 0.3) open-loop poles with Im > 0, grouped by
/// frequency (a gap of more than 3 % starts a new group).
pub(super) fn light_clusters(loops: &[ModelLoops]) -> Result<Vec<Cluster>, PlantError> {
    let mut ps: Vec<Complex64> = Vec::new();
    for ml in loops {
        for p in ml.l.poles()? {
            if p.im > 0.0 && -p.re / p.norm() < crate::compare::FLEXIBLE_MODE_MAX_DAMPING {
                ps.push(p);
            }
        }
    }
    ps.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut out: Vec<Cluster> = Vec::new();
    for p in ps {
        match out.last_mut() {
            Some(c) if p.norm() <= 1.03 * c.poles.last().map_or(0.0, |q| q.norm()) => c.poles.push(p),
            _ => out.push(Cluster { poles: vec![p] }),
        }
    }
    Ok(out)
}

/// Most zoom panels of the pole-zero map (with the "all roots" panel: five
/// rows of two).
pub const MAX_POLE_ZERO_ZOOMS: usize = 9;

/// The groups the pole-zero map zooms on, as (index into `clusters`, least
/// damping ratio ζ of the closed-loop poles in the group), in frequency
/// order. A closed-loop pole with Im > 0 belongs to the group holding the
/// open-loop pole nearest it ([`cluster_of`]). All groups when there are at most `max`;
/// else the `max` whose closed-loop poles are least damped (groups without
/// one last), so the least-damped closed-loop pole's group is always shown.
pub(super) fn zoomed_clusters(
    clusters: &[Cluster],
    cl: &[Complex64],
    max: usize,
) -> Vec<(usize, Option<f64>)> {
    let mut least: Vec<Option<f64>> = vec![None; clusters.len()];
    for q in cl.iter().filter(|q| q.im > 0.0) {
        if let Some(i) = cluster_of(clusters, *q) {
            let z = -q.re / q.norm();
            least[i] = Some(least[i].map_or(z, |v: f64| v.min(z)));
        }
    }
    let mut order: Vec<usize> = (0..clusters.len()).collect();
    order.sort_by(|&a, &b| least[a].unwrap_or(f64::INFINITY).total_cmp(&least[b].unwrap_or(f64::INFINITY)));
    order.truncate(max);
    order.sort_unstable();
    order.into_iter().map(|i| (i, least[i])).collect()
}

/// The group holding the open-loop pole p nearest `q`, when q is within
/// 0.5·|p| of it (the reach of a zoom).
fn cluster_of(clusters: &[Cluster], q: Complex64) -> Option<usize> {
    clusters
        .iter()
        .enumerate()
        .flat_map(|(i, c)| c.poles.iter().map(move |p| (i, (p - q).norm(), p.norm())))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|&(_, d, m)| d < 0.5 * m)
        .map(|(i, _, _)| i)
}

/// Pole-zero map of the compensated loop: open-loop poles and zeros of C·G
/// and closed-loop poles, every root, and a zoom on each group of lightly
/// damped open-loop poles with the zeros and closed-loop poles nearest them
/// (where a zero–pole near-cancellation shows).
pub fn pole_zero(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let mut items = Vec::new();
    let mut all: Vec<(f64, f64)> = Vec::new();
    let mut ol_p = Vec::new();
    let mut ol_z = Vec::new();
    let mut zeros_c: Vec<Complex64> = Vec::new();
    let mut cl_c: Vec<Complex64> = Vec::new();
    for ml in loops {
        for p in ml.l.poles()? {
            ol_p.push((p.re, p.im));
        }
        for z in ml.l.zeros()? {
            ol_z.push((z.re, z.im));
            zeros_c.push(z);
        }
    }
    all.extend(ol_p.iter().chain(&ol_z));
    items.push(Item::Points {
        label: Some("open-loop poles of C·G (×)".into()),
        points: ol_p,
        color: BLACK,
        shape: Shape::Cross,
        size: 7,
    });
    items.push(Item::Points {
        label: Some("open-loop zeros of C·G (○)".into()),
        points: ol_z,
        color: BLACK,
        shape: Shape::Circle,
        size: 6,
    });
    for (i, ml) in loops.iter().enumerate() {
        let mc = &cmp.models[ml.index];
        cl_c.extend(mc.after.closed_loop_poles.iter().cloned());
        let pts: Vec<(f64, f64)> = mc.after.closed_loop_poles.iter().map(|p| (p.re, p.im)).collect();
        all.extend(pts.iter());
        let least = mc
            .after
            .closed_loop_poles
            .iter()
            .filter(|p| p.norm() > 0.0)
            .map(|p| -p.re / p.norm())
            .fold(f64::INFINITY, f64::min);
        let label = if n == 1 {
            format!("closed-loop poles (●), least damping ratio ζ {}", fmt(least, 3))
        } else {
            format!("{} closed loop (●), least ζ {}", mc.label, fmt(least, 3))
        };
        items.push(Item::Points {
            label: Some(label),
            points: pts,
            color: model_color(i),
            shape: Shape::Dot,
            size: 4,
        });
    }
    let re_lo = all.iter().map(|p| p.0).fold(0.0f64, f64::min);
    let re_hi = all.iter().map(|p| p.0).fold(0.0f64, f64::max);
    let im_hi = all.iter().map(|p| p.1.abs()).fold(0.0f64, f64::max).max(1e-3);
    let span = (re_hi - re_lo).max(0.2 * im_hi);
    let full_x = (re_lo - 0.1 * span, re_hi + 0.15 * span);
    let full_y = (-1.1 * im_hi, 1.1 * im_hi);
    let mk = |title: String, x: (f64, f64), y: (f64, f64), legend: Option<LegendAt>| {
        let mut it = vec![
            line(None, vec![(0.0, y.0), (0.0, y.1)], BLACK, Dash::Dashed, THIN),
            line(None, vec![(x.0, 0.0), (x.1, 0.0)], GREY, Dash::Solid, THIN),
        ];
        it.extend(items.iter().cloned().map(|mut i| {
            if legend.is_none() {
                if let Item::Points { label, .. } = &mut i {
                    *label = None;
                }
            }
            i
        }));
        Panel {
            title,
            x: Axis::linear("real part Re s (1/s)", x.0, x.1),
            y: Axis::linear("imaginary part Im s (rad/s)", y.0, y.1),
            items: it,
            legend,
        }
    };
    let mut panels = vec![mk("all roots".into(), full_x, full_y, Some(LegendAt::Right))];
    let nearest = |set: &[Complex64], p: Complex64| -> Option<Complex64> {
        set.iter().filter(|z| z.im >= 0.0).cloned().min_by(|a, b| (a - p).norm().total_cmp(&(b - p).norm()))
    };
    let clusters = light_clusters(loops)?;
    let zoomed = zoomed_clusters(&clusters, &cl_c, MAX_POLE_ZERO_ZOOMS);
    for (ci, least_cl) in zoomed.iter().cloned() {
        let c = &clusters[ci];
        let mut pts: Vec<Complex64> = c.poles.clone();
        let mut gap = f64::INFINITY;
        for &p in &c.poles {
            if let Some(z) = nearest(&zeros_c, p) {
                if (z - p).norm() < 0.5 * p.norm() {
                    pts.push(z);
                }
                gap = gap.min((z - p).norm());
            }
            if let Some(q) = nearest(&cl_c, p) {
                if (q - p).norm() < 0.5 * p.norm() {
                    pts.push(q);
                }
            }
        }
        // The closed-loop poles of the group (the least damped among them is in the title).
        pts.extend(cl_c.iter().filter(|q| q.im > 0.0 && cluster_of(&clusters, **q) == Some(ci)));
        let cre = pts.iter().map(|p| p.re).sum::<f64>() / pts.len() as f64;
        let cim = pts.iter().map(|p| p.im).sum::<f64>() / pts.len() as f64;
        let fmid = c.poles.iter().map(|p| p.norm()).sum::<f64>() / c.poles.len() as f64;
        let reach = pts.iter().map(|p| (p.re - cre).abs().max((p.im - cim).abs())).fold(0.0f64, f64::max);
        let h = (1.3 * reach).max(2e-3 * fmid).min(0.5 * fmid);
        let gap_text = if gap.is_finite() {
            format!(", nearest zero {} rad/s away", fmt(gap, 3))
        } else {
            String::new()
        };
        let cl_text = match least_cl {
            Some(z) => format!(", closed-loop ζ ≥ {}", fmt(z, 3)),
            None => String::new(),
        };
        panels.push(mk(
            format!("zoom: lightly damped poles near {} rad/s{gap_text}{cl_text}", fmt(fmid, 3)),
            (cre - h, cre + h),
            (cim - h, cim + h),
            None,
        ));
    }
    let left_out: Vec<String> = (0..clusters.len())
        .filter(|i| !zoomed.iter().any(|z| z.0 == *i))
        .map(|i| {
            fmt(clusters[i].poles.iter().map(|p| p.norm()).sum::<f64>() / clusters[i].poles.len() as f64, 3)
        })
        .collect();
    let np = panels.len();
    let (rows, cols) = if np <= 1 { (1, 1) } else { (np.div_ceil(2), 2) };
    Ok(Figure {
        name: "pole_zero".into(),
        title: "Pole-zero map: open loop C·G and closed loop".into(),
        caption: format!(
            "× open-loop poles and ○ zeros of the loop C·G; ● closed-loop poles (roots of Dc·Dg + Nc·Ng, \
             no cancellation). Dashed: the imaginary axis. First panel: every root; then a zoom (equal \
             scales) on {} with the zeros and closed-loop poles nearest them (a closed-loop pole belongs to the \
             group of the open-loop pole nearest it, when within half its magnitude; the panel title gives \
             the least damping ratio ζ among them): a zero on top of a lightly damped pole cancels it in C·G but leaves a closed-loop pole \
             there, as little damped as the plant's.{}",
            if left_out.is_empty() {
                format!("each of the {} groups of lightly damped open-loop poles (ζ < 0.3)", clusters.len())
            } else {
                format!(
                    "{} of the {} groups of lightly damped open-loop poles (ζ < 0.3), those whose closed-loop \
                     poles are least damped",
                    zoomed.len(),
                    clusters.len()
                )
            },
            if left_out.is_empty() {
                String::new()
            } else {
                format!(" Not zoomed (better damped): the groups near {} rad/s.", left_out.join(", "))
            }
        ),
        width: 1600,
        height: 640 * rows as u32 + 60,
        rows,
        cols,
        panels,
    })
}
