//! Nyquist plot: the contour with its arcs at infinity, the exact
//! encirclement count of −1, the regions the specification forbids.

use super::*;

/// Radius beyond which the Nyquist overview draws arcs at infinity.
const NYQUIST_CLIP: f64 = 1e6;

/// The overview's radial compression: the unit disc unchanged, a radius
/// r > 1 drawn at 1 + log10 r (so 10 → 2, 1000 → 4), angle kept. Radial and
/// monotone: it keeps every encirclement of −1.
pub fn compress(p: (f64, f64)) -> (f64, f64) {
    let r = p.0.hypot(p.1);
    if r.is_nan() || r <= 1.0 || !r.is_finite() {
        return p;
    }
    let s = (1.0 + r.log10()) / r;
    (p.0 * s, p.1 * s)
}

/// The closed Nyquist contour of `l`: ω from −∞ to 0⁻ (mirror image), the
/// indentation around the poles of L at s = 0 and every pole on the jω axis
/// (drawn as clockwise arcs at large radius, clipped at [`NYQUIST_CLIP`]), and
/// ω from 0⁺ to +∞. Returns (ω > 0 part with its arcs, mirror part, arc at ω = 0).
type Contour = (Vec<(f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>);

fn arc(r: f64, a0: f64, a1: f64) -> Vec<(f64, f64)> {
    // Clockwise from a0 to a1: the angle change in (−2π, 0].
    let mut d = (a1 - a0).rem_euclid(std::f64::consts::TAU);
    if d > 0.0 {
        d -= std::f64::consts::TAU;
    }
    let steps = 48;
    (0..=steps).map(|j| a0 + d * j as f64 / steps as f64).map(|a| (r * a.cos(), r * a.sin())).collect()
}

fn nyquist_contour(l: &TransferFunction) -> Result<Contour, PlantError> {
    let w = auto_grid(l, 300)?;
    let ny = plant::nyquist(l, &w)?;
    let clip = |(x, y): (f64, f64)| {
        let r = x.hypot(y);
        if r > NYQUIST_CLIP {
            (x / r * NYQUIST_CLIP, y / r * NYQUIST_CLIP)
        } else {
            (x, y)
        }
    };
    let mut pos: Vec<(f64, f64)> = Vec::with_capacity(w.len() + 64);
    for (re, im) in ny.re.iter().cloned().zip(ny.im.iter().cloned()) {
        if !(re.is_finite() && im.is_finite()) {
            continue;
        }
        let p = clip((re, im));
        if let Some(&q) = pos.last() {
            let (a, b) = (q.0.hypot(q.1), p.0.hypot(p.1));
            let d = (p.0 - q.0).hypot(p.1 - q.1);
            // Through infinity (a pole of L on the jω axis): the indentation
            // to its right maps to a clockwise arc at large radius.
            if a.min(b) > 100.0 && d > a.min(b) {
                pos.extend(arc(a.max(b), q.1.atan2(q.0), p.1.atan2(p.0)));
            }
        }
        pos.push(p);
    }
    let mirror: Vec<(f64, f64)> = pos.iter().map(|&(x, y)| (x, -y)).collect();
    let mut origin = Vec::new();
    if let Some(&p) = pos.first() {
        let r = p.0.hypot(p.1);
        if r > 100.0 {
            origin = arc(r, (-p.1).atan2(p.0), p.1.atan2(p.0));
        }
    }
    Ok((pos, mirror, origin))
}

/// Clockwise encirclements of −1 by L(s) as s runs once round the Nyquist
/// contour, counted from the curve: up the jω axis from −jR to +jR, passing
/// every open-loop pole on the axis (origin included; within
/// [`plant::AXIS_REL_TOL`], the tolerance of [`plant::open_loop_pole_count`])
/// on its right along a half circle of radius 1e-5·|p| (1e-5 times the
/// slowest non-zero root for the origin), then back along the half circle
/// |s| = R in the right half plane (R = 1e4 times the largest root
/// magnitude). The winding of 1 + L is summed along that path, sampled
/// adaptively: a step is halved until the argument of 1 + L turns by less
/// than 0.25 rad on it and on each of its halves. The half circles carry the
/// arcs at infinity of the axis poles, so no heuristic decides where the
/// sampled curve "goes through infinity". None when the count cannot be
/// read: an improper loop, 1 + L (numerically) zero or not finite on the
/// path, a step that does not resolve, or a total winding that is not
/// within 0.05 turn of an integer.
pub fn curve_encirclements(l: &TransferFunction) -> Result<Option<i64>, PlantError> {
    if !l.is_proper() {
        return Ok(None);
    }
    let poles = l.poles()?;
    let zeros = l.zeros()?;
    let roots: Vec<Complex64> = poles.iter().chain(&zeros).cloned().collect();
    let biggest = roots.iter().map(|p| p.norm()).fold(0.0f64, f64::max);
    let slowest = roots.iter().map(|p| p.norm()).filter(|&m| m > 0.0).fold(f64::INFINITY, f64::min);
    let scale = if slowest.is_finite() { slowest } else { 1.0 };
    let big_r = 1e4 * biggest.max(scale);
    // The axis poles' frequencies (rad/s, both signs) and indentation radii.
    let floor = plant::axis_floor_rad_s(&poles);
    let mut dents: Vec<(f64, f64)> = Vec::new();
    for p in poles.iter().filter(|p| plant::is_on_axis(**p, floor)) {
        let w = if p.norm() <= floor { 0.0 } else { p.im };
        let r = 1e-5 * if w == 0.0 { scale } else { w.abs() };
        if !dents.iter().any(|&(v, _)| (v - w).abs() <= r) {
            dents.push((w, r));
        }
    }
    dents.sort_by(|a, b| a.0.total_cmp(&b.0));
    let f = |s: Complex64| Complex64::new(1.0, 0.0) + l.eval(s);
    // Seeds on the axis: a log grid over ±[scale·1e-6, R] and the
    // neighbourhood of every root near the axis.
    let mut seeds: Vec<f64> = vec![0.0, -big_r, big_r];
    let (lo, hi) = ((1e-6 * scale).ln(), big_r.ln());
    let n = 4000;
    for j in 0..=n {
        let w = (lo + (hi - lo) * j as f64 / n as f64).exp();
        seeds.push(w);
        seeds.push(-w);
    }
    for z in &roots {
        for m in [0.0, 0.5, 1.0, 2.0, 5.0, 20.0] {
            for sg in [-1.0, 1.0] {
                seeds.push(sg * (z.im.abs() + m * z.re.abs()));
                seeds.push(sg * (z.im.abs() - m * z.re.abs()));
            }
        }
    }
    seeds.retain(|w| w.is_finite() && w.abs() <= big_r);
    // The path as pieces s(t), t ∈ [0, 1] (axis pieces with their seeds).
    let mut total = 0.0;
    let mut ok = true;
    let axis_piece = |a: f64, b: f64, total: &mut f64, ok: &mut bool| {
        let mut ts: Vec<f64> = seeds.iter().cloned().filter(|&w| w > a && w < b).collect();
        ts.push(a);
        ts.push(b);
        ts.sort_by(|x, y| x.total_cmp(y));
        ts.dedup();
        let g = |w: f64| f(Complex64::new(0.0, w));
        for k in 1..ts.len() {
            wind(&g, ts[k - 1], ts[k], 0, total, ok);
        }
    };
    let mut start = -big_r;
    for &(w, r) in &dents {
        axis_piece(start, w - r, &mut total, &mut ok);
        // The indentation: s = jω + r·e^{jθ}, θ from −π/2 to π/2 (to the right).
        let g = |t: f64| f(Complex64::new(0.0, w) + Complex64::from_polar(r, t));
        let h = std::f64::consts::FRAC_PI_2;
        for k in 0..16 {
            let (t0, t1) = (-h + 2.0 * h * k as f64 / 16.0, -h + 2.0 * h * (k + 1) as f64 / 16.0);
            wind(&g, t0, t1, 0, &mut total, &mut ok);
        }
        start = w + r;
    }
    axis_piece(start, big_r, &mut total, &mut ok);
    // The half circle at radius R, clockwise from +jR to −jR.
    let g = |t: f64| f(Complex64::from_polar(big_r, t));
    let h = std::f64::consts::FRAC_PI_2;
    for k in 0..16 {
        let (t0, t1) = (h - 2.0 * h * k as f64 / 16.0, h - 2.0 * h * (k + 1) as f64 / 16.0);
        wind(&g, t0, t1, 0, &mut total, &mut ok);
    }
    let turns = total / std::f64::consts::TAU;
    if !ok || (turns - turns.round()).abs() > 0.05 {
        return Ok(None);
    }
    // Counter-clockwise winding is positive: clockwise encirclements are its negative.
    Ok(Some(-(turns.round() as i64)))
}

/// Add the turn of the argument of g(t) from t0 to t1 to `total`, halving
/// the step until it and each of its halves turn by less than 0.25 rad;
/// `ok` is cleared when g is zero or not finite or 60 halvings do not do.
fn wind(g: &dyn Fn(f64) -> Complex64, t0: f64, t1: f64, depth: u32, total: &mut f64, ok: &mut bool) {
    if !*ok {
        return;
    }
    let (a, b, tm) = (g(t0), g(t1), 0.5 * (t0 + t1));
    let m = g(tm);
    let good = |z: Complex64| z.re.is_finite() && z.im.is_finite() && z.norm() > 0.0;
    if !(good(a) && good(b) && good(m)) {
        *ok = false;
        return;
    }
    let turn = |p: Complex64, q: Complex64| (q / p).arg();
    let (d, d1, d2) = (turn(a, b), turn(a, m), turn(m, b));
    if d.abs() < 0.25 && d1.abs() < 0.25 && d2.abs() < 0.25 && (d1 + d2 - d).abs() < 1e-9 {
        *total += d;
    } else if depth >= 60 {
        *ok = false;
    } else {
        wind(g, t0, tm, depth + 1, total, ok);
        wind(g, tm, t1, depth + 1, total, ok);
    }
}

/// The legend's count of clockwise encirclements of −1 by the Nyquist
/// contour of `l` (jω-axis poles passed on the right), e.g.
/// "N = Z − P = 0 − 0 = 0 clockwise encirclements of −1": by the Nyquist
/// theorem N = Z − P, with Z the closed-loop poles in the right half plane
/// (roots of D + N, counted exactly: [`plant::closed_loop`]) and P the
/// open-loop poles there ([`plant::open_loop_pole_count`], axis poles not
/// counted: the contour passes them on the right). The count read from the
/// curve ([`curve_encirclements`]) is a cross-check: where it differs or
/// cannot be read, the text says so and keeps Z − P. With closed-loop poles
/// on the jω axis, −1 lies on the curve and there is no count.
pub fn encirclement_text(l: &TransferFunction) -> Result<String, PlantError> {
    let cl = plant::closed_loop(l)?;
    if cl.pole_count.axis > 0 {
        return Ok(format!(
            "−1 on the curve: {} closed-loop poles on the jω axis, no encirclement count",
            cl.pole_count.axis
        ));
    }
    let (z, p) = (cl.pole_count.rhp as i64, cl.open_loop_rhp_poles as i64);
    let n = z - p;
    // Negative counts with the minus sign of the text (−1, not -1).
    let signed = |v: i64| if v < 0 { format!("−{}", -v) } else { v.to_string() };
    let head = format!("N = Z − P = {z} − {p} = {} clockwise encirclements of −1", signed(n));
    Ok(match curve_encirclements(l)? {
        Some(c) if c == n => head,
        Some(c) => format!("{head}; the sampled curve winds {} times: unreliable", signed(c)),
        None => format!("{head}; the sampled curve's winding cannot be read"),
    })
}

/// Nyquist plots with the unit circle, the critical point and the regions the
/// specification forbids: an overview with the radius compressed beyond 1
/// (1 + log10 r) that shows the encirclements of −1 made through the arcs at
/// infinity of undamped poles, and a linear view near −1.
pub fn nyquist(cmp: &Comparison, loops: &[ModelLoops]) -> Result<Figure, PlantError> {
    let n = loops.len();
    let g_req = cmp.required_gain_margin_db;
    let p_req = cmp.required_phase_margin_deg;
    let outer = 10f64.powf(g_req / 20.0);
    let inner = 1.0 / outer;
    let mut regions = Vec::new();
    // PM sector: the unit-circle arc within ±p of −1, shaded to the origin.
    if p_req > 0.0 {
        let mut sector = vec![(0.0, 0.0)];
        let steps = 60;
        for j in 0..=steps {
            let a = (180.0 - p_req + 2.0 * p_req * j as f64 / steps as f64).to_radians();
            sector.push((a.cos(), a.sin()));
        }
        let arc_pts: Vec<(f64, f64)> = sector[1..].to_vec();
        regions.push(Item::Area {
            label: Some(format!("forbidden: |PM| < {}° (arc of the unit circle)", fmt(p_req, 3))),
            points: sector,
            color: RED,
            opacity: 0.12,
        });
        regions.push(line(None, arc_pts, RED, Dash::Solid, 4));
    }
    if g_req > 0.0 {
        regions.push(line(
            Some(format!("forbidden: GM < {} dB (−{} … −{})", fmt(g_req, 3), fmt(outer, 3), fmt(inner, 3))),
            vec![(-outer, 0.0), (-inner, 0.0)],
            RED,
            Dash::Solid,
            4,
        ));
    }
    let circle = |r: f64| -> Vec<(f64, f64)> {
        (0..=240)
            .map(|j| j as f64 * std::f64::consts::TAU / 240.0)
            .map(|a| (r * a.cos(), r * a.sin()))
            .collect()
    };
    regions.push(line(Some("unit circle |L| = 1".into()), circle(1.0), GREY, Dash::Dotted, THIN));
    let mut curves = Vec::new();
    let mut rmax = 1.0f64;
    // From the most to the least robust loop (drawn last, on top), each
    // compensated curve with its own dash pattern.
    for (rank, i) in worst_last(cmp, loops).into_iter().enumerate() {
        let ml = &loops[i];
        let before = nyquist_contour(&ml.g)?;
        let after = nyquist_contour(&ml.l)?;
        rmax = rmax.max(after.0.iter().chain(&before.0).map(|p| p.0.hypot(p.1)).fold(0.0, f64::max));
        let na = encirclement_text(&ml.l)?;
        let (lb, la) = if n == 1 {
            (Some(format!("before: G ({})", ml.label)), Some(format!("after: C·G, ω > 0 ({na})")))
        } else {
            (None, Some(format!("{} C·G ({na})", ml.label)))
        };
        curves.push((lb, before.0, before_color(i, n), Dash::Dashed, THIN));
        curves.push((None, before.1, before_color(i, n), Dash::Dashed, THIN));
        curves.push((la, after.0, model_color(i), model_dash(rank), BOLD));
        curves.push((
            if rank == 0 { Some("ω < 0 (mirror image) and arcs at infinity".into()) } else { None },
            after.1,
            model_color(i),
            Dash::Dotted,
            THIN,
        ));
        curves.push((None, after.2, model_color(i), Dash::Dotted, THIN));
    }
    if n > 1 {
        curves.push((
            Some("thin dashed, model colour: plant G alone".into()),
            vec![],
            GREY,
            Dash::Dashed,
            THIN,
        ));
    }
    let critical = Item::Points {
        label: Some("critical point −1".into()),
        points: vec![(-1.0, 0.0)],
        color: RED,
        shape: Shape::Cross,
        size: 7,
    };
    let mk = |title: &str, x: (f64, f64), y: (f64, f64), squash: bool, legend: Option<LegendAt>| {
        let map = |v: &Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            if squash {
                v.iter().map(|p| compress(*p)).collect()
            } else {
                v.clone()
            }
        };
        let mut items = Vec::new();
        for it in &regions {
            items.push(match it {
                Item::Line { label, points, color, dash, width } => {
                    line(label.clone(), map(points), *color, *dash, *width)
                }
                Item::Area { label, points, color, opacity } => {
                    Item::Area { label: label.clone(), points: map(points), color: *color, opacity: *opacity }
                }
                other => other.clone(),
            });
        }
        if squash {
            let mut r = 10.0;
            let mut first = true;
            while r <= rmax.min(NYQUIST_CLIP) * 1.0001 {
                items.push(line(
                    if first {
                        Some("|L| = 10, 100, 1000, … (compressed radius 2, 3, 4, …)".into())
                    } else {
                        None
                    },
                    map(&circle(r)),
                    GREY,
                    Dash::Dotted,
                    THIN,
                ));
                first = false;
                r *= 10.0;
            }
        }
        items.push(line(None, vec![(x.0, 0.0), (x.1, 0.0)], BLACK, Dash::Solid, THIN));
        items.push(line(None, vec![(0.0, y.0), (0.0, y.1)], BLACK, Dash::Solid, THIN));
        for (label, pts, c, d, w) in &curves {
            items.push(line(if legend.is_some() { label.clone() } else { None }, map(pts), *c, *d, *w));
        }
        let mut crit = critical.clone();
        if legend.is_none() {
            if let Item::Points { label, .. } = &mut crit {
                *label = None;
            }
        }
        items.push(crit);
        let (xl, yl) = if squash {
            (
                "real part, radius r > 1 drawn at 1 + log10 r (dimensionless)",
                "imaginary part, compressed (dimensionless)",
            )
        } else {
            ("real part Re L(jω) (dimensionless)", "imaginary part Im L(jω) (dimensionless)")
        };
        Panel {
            title: title.into(),
            x: Axis::linear(xl, x.0, x.1),
            y: Axis::linear(yl, y.0, y.1),
            items,
            legend,
        }
    };
    let rc = 1.0 + rmax.min(NYQUIST_CLIP).max(outer).log10();
    let rc = rc * 1.05;
    Ok(Figure {
        name: "nyquist".into(),
        title: "Nyquist diagram with the regions the specification forbids".into(),
        caption: format!(
            "L(jω) for ω > 0 (bold; from the most to the least robust model, by balanced disk margin α, the \
             least robust last and on top, the first solid and each later one with its own dash pattern) and \
             its mirror image for ω < 0 (dotted); thin dashed: the plant alone. Where L has \
             a pole on the jω axis (an undamped mode, an integrator) the contour passes it on the right, which \
             L maps to a clockwise arc at infinity, drawn dotted at large radius; the number of clockwise \
             encirclements of −1 by the closed contour is in the legend (the closed loop is stable when it equals \
             minus the number of open-loop poles in the right half plane). Left: overview with the radius \
             compressed beyond the unit circle (r drawn at 1 + log10 r, angles kept, so encirclements are kept); \
             right: linear view near −1. Red: the regions the specification GM ≥ {} dB, PM ≥ {}° forbids — the \
             segment of the negative real axis from −{} to −{} (a phase crossover there is less than {} dB from \
             0 dB) and the arc of the unit circle within ±{}° of −1 (a gain crossover there has |PM| below {}°).",
            fmt(g_req, 3),
            fmt(p_req, 3),
            fmt(outer, 3),
            fmt(inner, 3),
            fmt(g_req, 3),
            fmt(p_req, 3),
            fmt(p_req, 3)
        ),
        width: 1500,
        height: 1400,
        rows: 2,
        cols: 1,
        panels: vec![
            // x spans about 1.6 × y: equal scales on the drawn panels.
            mk("overview, compressed radius", (-1.6 * rc, 1.6 * rc), (-rc, rc), true, Some(LegendAt::Right)),
            mk("near the critical point −1 (linear)", (-4.6, 2.6), (-1.6, 1.6), false, None),
        ],
    })
}
