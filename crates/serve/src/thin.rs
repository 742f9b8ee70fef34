//! Curves thinned to what a plot on a screen can show: a report's curves
//! carry thousands of points (a Nyquist curve tens of thousands) so that its
//! PNGs are exact at any zoom; the page redraws them on every slider move and
//! needs only the points that change the drawing. Each line is thinned in the
//! panel's own drawing coordinates (logarithmic axes as drawn), in linear
//! time:
//! - a piece whose x only grows (a step, a Bode curve) keeps, in each column
//!   [`TOLERANCE`] wide, its first, lowest, highest and last point (the "M4"
//!   aggregation of Jugel et al., VLDB 2014: the rasterized line is the same);
//! - any other piece (a Nyquist curve) drops each point within half the
//!   tolerance of the last one kept, then is simplified by Ramer–Douglas–
//!   Peucker (Ramer 1972; Douglas & Peucker 1973) at half the tolerance, so
//!   each dropped point stays within the tolerance of the line drawn.
//!
//! Every coordinate is then rounded to [`DIGITS`] significant digits, far
//! below a pixel, which halves the JSON the page parses.
//!
//! Written here because no maintained crate thins broken polylines in axis
//! coordinates (the `geo` crate's simplification wants its own geometry types
//! and knows nothing of log axes or of NaN breaks).

use report::figure::{Axis, Figure, Item};

/// Tolerance, as a fraction of the panel's width and height: 1/1000 is a
/// pixel of a 1000-pixel-wide plot (the page's plots are narrower).
pub const TOLERANCE: f64 = 1.0 / 1000.0;

/// Significant digits of the coordinates sent to the page.
pub const DIGITS: i32 = 6;

/// Thin every line of every panel of `fig` (markers and areas as they are)
/// and round every coordinate to [`DIGITS`] significant digits.
pub fn thin_figure(fig: &mut Figure) {
    for p in &mut fig.panels {
        let (fx, fy) = (unit_map(&p.x), unit_map(&p.y));
        for item in &mut p.items {
            let points = match item {
                Item::Line { points, .. } => {
                    *points = thin_line(points, &fx, &fy, TOLERANCE);
                    points
                }
                Item::Points { points, .. } | Item::Area { points, .. } => points,
                _ => continue,
            };
            for (x, y) in points.iter_mut() {
                *x = significant(*x, DIGITS);
                *y = significant(*y, DIGITS);
            }
        }
    }
}

/// `v` rounded to `digits` significant digits: the double nearest the
/// decimal, so that it prints as that decimal (one rounding: the integer
/// significand times or over an exact power of ten). Non-finite values, zero
/// and values whose power of ten is not exact in binary64 are returned as
/// they are.
pub fn significant(v: f64, digits: i32) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return v;
    }
    let k = digits - 1 - v.abs().log10().floor() as i32;
    if !(-22..=22).contains(&k) {
        return v;
    }
    let m = (v * 10f64.powi(k)).round();
    if k >= 0 {
        m / 10f64.powi(k)
    } else {
        m * 10f64.powi(-k)
    }
}

/// The map from axis units to [0, 1] across the axis (log10 on a log axis).
fn unit_map(a: &Axis) -> impl Fn(f64) -> f64 {
    let log = a.log;
    let t = move |v: f64| {
        if log {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    };
    let (lo, hi) = (t(a.min), t(a.max));
    let span = if (hi - lo).is_finite() && hi > lo { hi - lo } else { 1.0 };
    move |v| (t(v) - lo) / span
}

/// `points` with the points dropped that lie within `tol` (in the [0, 1]
/// drawing coordinates given by `fx`, `fy`) of the simplified line; a
/// non-finite point breaks the line and is kept, as are both ends of every
/// piece.
pub fn thin_line(
    points: &[(f64, f64)],
    fx: &dyn Fn(f64) -> f64,
    fy: &dyn Fn(f64) -> f64,
    tol: f64,
) -> Vec<(f64, f64)> {
    let drawn: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (fx(x), fy(y))).collect();
    let mut keep = vec![false; points.len()];
    let mut start = 0;
    while start < points.len() {
        if !(drawn[start].0.is_finite() && drawn[start].1.is_finite()) {
            keep[start] = true;
            start += 1;
            continue;
        }
        let mut end = start;
        while end + 1 < points.len() && drawn[end + 1].0.is_finite() && drawn[end + 1].1.is_finite() {
            end += 1;
        }
        if (start..end).all(|k| drawn[k + 1].0 >= drawn[k].0) {
            columns(&drawn, start, end, tol, &mut keep);
        } else {
            radial_then_simplify(&drawn, start, end, tol, &mut keep);
        }
        start = end + 1;
    }
    points.iter().zip(&keep).filter(|(_, &k)| k).map(|(&p, _)| p).collect()
}

/// Mark, in each column `tol` wide of the x-sorted `d[a..=b]`, the first,
/// lowest, highest and last point.
fn columns(d: &[(f64, f64)], a: usize, b: usize, tol: f64, keep: &mut [bool]) {
    let col = |k: usize| (d[k].0 / tol).floor();
    let mut k = a;
    while k <= b {
        let c = col(k);
        let (mut lo, mut hi, mut last) = (k, k, k);
        while last < b && col(last + 1) == c {
            last += 1;
            if d[last].1 < d[lo].1 {
                lo = last;
            }
            if d[last].1 > d[hi].1 {
                hi = last;
            }
        }
        for i in [k, lo, hi, last] {
            keep[i] = true;
        }
        k = last + 1;
    }
}

/// Drop each point of `d[a..=b]` within `tol/2` of the last one kept, then
/// simplify what remains at `tol/2` (module doc).
fn radial_then_simplify(d: &[(f64, f64)], a: usize, b: usize, tol: f64, keep: &mut [bool]) {
    let mut piece = vec![a];
    for k in a + 1..b {
        let last = d[*piece.last().expect("non-empty")];
        let (ex, ey) = (d[k].0 - last.0, d[k].1 - last.1);
        if ex * ex + ey * ey > 0.25 * tol * tol {
            piece.push(k);
        }
    }
    if b > a {
        piece.push(b);
    }
    let sub: Vec<(f64, f64)> = piece.iter().map(|&k| d[k]).collect();
    let mut sub_keep = vec![false; sub.len()];
    simplify(&sub, 0, sub.len() - 1, 0.5 * tol, &mut sub_keep);
    for (&k, &kept) in piece.iter().zip(&sub_keep) {
        keep[k] = kept;
    }
}

/// Mark the points of `d[a..=b]` that the simplification keeps (iterative,
/// so a long curve cannot overflow the stack).
fn simplify(d: &[(f64, f64)], a: usize, b: usize, tol: f64, keep: &mut [bool]) {
    keep[a] = true;
    keep[b] = true;
    let mut stack = vec![(a, b)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (x0, y0) = d[i];
        let (dx, dy) = (d[j].0 - x0, d[j].1 - y0);
        let len2 = dx * dx + dy * dy;
        let mut worst = (0.0, i);
        for (k, &(x, y)) in d.iter().enumerate().take(j).skip(i + 1) {
            // Distance to the segment (to the end point when the chord is a point).
            let t = if len2 > 0.0 { (((x - x0) * dx + (y - y0) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let (ex, ey) = (x - (x0 + t * dx), y - (y0 + t * dy));
            let dist2 = ex * ex + ey * ey;
            if dist2 > worst.0 {
                worst = (dist2, k);
            }
        }
        if worst.0 > tol * tol {
            keep[worst.1] = true;
            stack.push((i, worst.1));
            stack.push((worst.1, j));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(v: f64) -> f64 {
        v
    }

    /// Distance from `p` to the polyline `line`.
    fn distance(p: (f64, f64), line: &[(f64, f64)]) -> f64 {
        line.windows(2)
            .map(|w| {
                let ((x0, y0), (x1, y1)) = (w[0], w[1]);
                let (dx, dy) = (x1 - x0, y1 - y0);
                let len2 = dx * dx + dy * dy;
                let t = if len2 > 0.0 {
                    (((p.0 - x0) * dx + (p.1 - y0) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                ((p.0 - x0 - t * dx).powi(2) + (p.1 - y0 - t * dy).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_rising_curve_keeps_every_columns_extremes_and_a_resonance_its_top() {
        let tol = 1e-3;
        let peak: Vec<(f64, f64)> = (0..=100_000)
            .map(|i| i as f64 / 100_000.0)
            .map(|x| (x, 1.0 / (1.0 + 1e4 * (x - 0.5).powi(2))))
            .collect();
        let thin = thin_line(&peak, &id, &id, tol);
        assert!(thin.len() <= 4 * 1001 && thin.len() < peak.len() / 20, "{} points", thin.len());
        assert!(thin.contains(&(0.5, 1.0)));
        assert_eq!((thin[0], *thin.last().unwrap()), (peak[0], *peak.last().unwrap()));
        // In every column the thinned curve reaches the same lowest and highest value.
        let col = |x: f64| (x / tol).floor() as i64;
        let extremes = |pts: &[(f64, f64)]| {
            let mut m = std::collections::BTreeMap::new();
            for &(x, y) in pts {
                let e = m.entry(col(x)).or_insert((y, y));
                e.0 = f64::min(e.0, y);
                e.1 = f64::max(e.1, y);
            }
            m
        };
        assert_eq!(extremes(&thin), extremes(&peak));
    }

    #[test]
    fn a_closed_curve_is_simplified_within_the_tolerance() {
        let tol = 1e-3;
        let circle: Vec<(f64, f64)> = (0..=20_000)
            .map(|i| 2.0 * std::f64::consts::PI * i as f64 / 20_000.0)
            .map(|t| (0.5 + 0.4 * t.cos(), 0.5 + 0.4 * t.sin()))
            .collect();
        let thin = thin_line(&circle, &id, &id, tol);
        assert!(thin.len() < 200, "{} points", thin.len());
        for &p in &circle {
            assert!(distance(p, &thin) <= tol, "{p:?} is {} from the thinned circle", distance(p, &thin));
        }
    }

    #[test]
    fn a_log_axis_is_thinned_as_drawn() {
        // 1/ω on a log-log plot is a straight line: its two ends suffice.
        let a = Axis::log("ω", 1e-2, 1e2);
        let (fx, fy) = (unit_map(&a), unit_map(&a));
        let line: Vec<(f64, f64)> =
            (0..=4000).map(|i| 10f64.powf(-2.0 + i as f64 / 1000.0)).map(|w| (w, 1.0 / w)).collect();
        let thin = thin_line(&line, &fx, &fy, 1e-3);
        assert!(thin.len() <= 4 * 1001, "{} points", thin.len());
        for &(x, y) in &thin {
            assert!((x * y - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn coordinates_print_with_six_significant_digits() {
        for (v, text) in [
            (0.123456789, "0.123457"),
            (-98765.4321, "-98765.4"),
            (1.0 / 3.0, "0.333333"),
            (2.5e-7, "0.00000025"),
            (123456789.0, "123457000"),
        ] {
            assert_eq!(format!("{}", significant(v, 6)), text);
        }
        assert!(significant(f64::NAN, 6).is_nan());
        assert_eq!(significant(0.0, 6), 0.0);
    }

    #[test]
    fn a_break_is_kept_and_splits_the_line() {
        let mut line: Vec<(f64, f64)> = (0..10).map(|i| (i as f64 * 1e-5, 0.0)).collect();
        line.push((1e-4, f64::NAN));
        line.extend((11..20).map(|i| (0.5 + i as f64 * 1e-5, 1.0)));
        let thin = thin_line(&line, &id, &id, 1e-3);
        assert_eq!(thin.len(), 5, "{thin:?}");
        assert_eq!((thin[0], thin[1]), (line[0], line[9]));
        assert!(thin[2].1.is_nan());
        assert_eq!((thin[3], thin[4]), (line[11], line[19]));
    }
}
