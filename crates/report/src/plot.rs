//! Drawing [`Figure`]s with plotters to SVG text and PNG bytes. No system font
//! library is used: DejaVu Sans, embedded in the binary by the `dejavu`
//! crate, is registered with plotters' ab_glyph text backend under
//! "sans-serif" before anything is drawn (BRIEF §5).
//!
//! Plotters does not clip series to the plotting area, so every line is
//! clipped here (Liang–Barsky, in the axis' own scale: log10 for log axes).

use crate::glyphs::TextFix;
use crate::figure::{Axis, Dash, Figure, Item, LegendAt, Panel, Rgb, Shape};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::sync::Once;

const FONT: &str = "sans-serif";
static FONTS: Once = Once::new();

/// Register the embedded DejaVu Sans (regular and bold) as "sans-serif".
pub fn register_fonts() {
    FONTS.call_once(|| {
        // The bytes are valid TrueType fonts shipped by the `dejavu` crate.
        let _ = register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Render a figure as an SVG document (text is drawn as SVG `<text>` in the
/// generic "sans-serif" family; no font file is referenced).
pub fn render_svg(fig: &Figure) -> Result<String, String> {
    register_fonts();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (fig.width, fig.height)).into_drawing_area();
        draw_figure(&root, fig)?;
        root.present().map_err(|e| format!("{}: {e}", fig.name))?;
    }
    Ok(out)
}

/// Render a figure as PNG bytes (8-bit RGB); text through [`TextFix`].
pub fn render_png(fig: &Figure) -> Result<Vec<u8>, String> {
    register_fonts();
    let (w, h) = (fig.width, fig.height);
    let mut rgb = vec![255u8; (w as usize) * (h as usize) * 3];
    {
        let root = TextFix::new(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
        draw_figure(&root, fig)?;
        root.present().map_err(|e| format!("{}: {e}", fig.name))?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| format!("{}: PNG: {e}", fig.name))?;
        writer.write_image_data(&rgb).map_err(|e| format!("{}: PNG: {e}", fig.name))?;
    }
    Ok(png_bytes)
}

fn color(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn draw_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{}: {e}", fig.name);
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(44);
    top.draw(&Text::new(
        fig.title.clone(),
        (16, 12),
        (FONT, 22).into_font().style(FontStyle::Bold).color(&BLACK),
    ))
    .map_err(err)?;
    let areas = body.split_evenly((fig.rows.max(1), fig.cols.max(1)));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel).map_err(|e| format!("{}: {}: {e}", fig.name, panel.title))?;
    }
    Ok(())
}

/// Axis tick text: plain decimals for moderate values, powers of ten otherwise.
fn fmt_tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let e = a.log10().round();
        if (a / 10f64.powf(e) - 1.0).abs() < 1e-6 {
            return format!("{}1e{}", if v < 0.0 { "−" } else { "" }, e as i32);
        }
        return format!("{v:.1e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    s.replace('-', "−")
}

macro_rules! draw_chart {
    ($chart:ident, $p:ident) => {{
        let mut chart = $chart;
        chart
            .configure_mesh()
            .x_desc($p.x.label.as_str())
            .y_desc($p.y.label.as_str())
            .x_label_formatter(&fmt_tick)
            .y_label_formatter(&fmt_tick)
            .x_labels(8)
            .y_labels(8)
            .label_style((FONT, 13).into_font().color(&BLACK))
            .axis_desc_style((FONT, 15).into_font().color(&BLACK))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(|e| e.to_string())?;
        let mut labelled = false;
        for item in &$p.items {
            labelled |= draw_item(&mut chart, &$p.x, &$p.y, item)?;
        }
        if let (Some(at), true) = ($p.legend, labelled) {
            let pos = match at {
                LegendAt::UpperRight => SeriesLabelPosition::UpperRight,
                LegendAt::LowerRight => SeriesLabelPosition::LowerRight,
                LegendAt::UpperLeft => SeriesLabelPosition::UpperLeft,
                LegendAt::LowerLeft => SeriesLabelPosition::LowerLeft,
            };
            chart
                .configure_series_labels()
                .position(pos)
                .background_style(WHITE.mix(0.88))
                .border_style(RGBColor(160, 160, 160))
                .label_font((FONT, 13).into_font().color(&BLACK))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }};
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let mut b = ChartBuilder::on(area);
    b.caption(p.title.as_str(), (FONT, 17).into_font().color(&BLACK))
        .margin(8)
        // Room for the last log-axis label, which plotters centres on the axis end.
        .margin_right(36)
        .x_label_area_size(48)
        .y_label_area_size(78);
    match p.x.log {
        true => {
            let chart = b
                .build_cartesian_2d((p.x.min..p.x.max).log_scale(), p.y.min..p.y.max)
                .map_err(|e| e.to_string())?;
            draw_chart!(chart, p)
        }
        false => {
            let chart =
                b.build_cartesian_2d(p.x.min..p.x.max, p.y.min..p.y.max).map_err(|e| e.to_string())?;
            draw_chart!(chart, p)
        }
    }
}

/// Draw one item; true when it added a legend entry.
fn draw_item<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    x: &Axis,
    y: &Axis,
    item: &Item,
) -> Result<bool, String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = (f64, f64)>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    match item {
        Item::Line { label, points, color: c, dash, width } => {
            let style = ShapeStyle { color: color(*c).to_rgba(), filled: false, stroke_width: *width };
            let pieces = clip_polyline(points, x, y);
            let mut first = true;
            let mut labelled = false;
            let draw_piece = |chart: &mut ChartContext<'a, DB, CT>, piece: Vec<(f64, f64)>| match dash {
                Dash::Solid => chart.draw_series(LineSeries::new(piece, style)).map(|_| ()),
                Dash::Dashed => chart
                    .draw_series(DashedLineSeries::new(piece, 9 + 2 * *width, 6 + *width, style))
                    .map(|_| ()),
                Dash::Dotted => chart
                    .draw_series(DashedLineSeries::new(piece, *width + 1, 3 * *width + 3, style))
                    .map(|_| ()),
            };
            for piece in pieces {
                if first {
                    if let Some(l) = label {
                        // The legend entry hangs on an empty series drawn once.
                        register_legend(chart, l, style, *dash)?;
                        labelled = true;
                    }
                    first = false;
                }
                draw_piece(chart, piece).map_err(e)?;
            }
            if first {
                if let Some(l) = label {
                    register_legend(chart, l, style, *dash)?;
                    labelled = true;
                }
            }
            Ok(labelled)
        }
        Item::Points { label, points, color: c, shape, size } => {
            let col = color(*c);
            let inside: Vec<(f64, f64)> = points.iter().cloned().filter(|p| contains(x, y, *p)).collect();
            let s = *size as i32;
            let stroke = ShapeStyle { color: col.to_rgba(), filled: false, stroke_width: 2 };
            let fill = ShapeStyle { color: col.to_rgba(), filled: true, stroke_width: 1 };
            let anno = match shape {
                Shape::Cross => {
                    chart.draw_series(inside.iter().map(|p| Cross::new(*p, s, stroke))).map_err(e)?
                }
                Shape::Circle => {
                    chart.draw_series(inside.iter().map(|p| Circle::new(*p, s, stroke))).map_err(e)?
                }
                Shape::Dot => {
                    chart.draw_series(inside.iter().map(|p| Circle::new(*p, s, fill))).map_err(e)?
                }
            };
            if let Some(l) = label {
                let anno = anno.label(l.as_str());
                match shape {
                    Shape::Cross => anno.legend(move |(px, py)| Cross::new((px + 10, py), s, stroke)),
                    Shape::Circle => anno.legend(move |(px, py)| Circle::new((px + 10, py), s, stroke)),
                    Shape::Dot => anno.legend(move |(px, py)| Circle::new((px + 10, py), s, fill)),
                };
                return Ok(true);
            }
            Ok(false)
        }
        Item::Area { label, points, color: c, opacity } => {
            let pts: Vec<(f64, f64)> = points.iter().map(|p| clamp_point(x, y, *p)).collect();
            let st = color(*c).mix(*opacity).filled();
            let anno = chart.draw_series(std::iter::once(Polygon::new(pts, st))).map_err(e)?;
            if let Some(l) = label {
                anno.label(l.as_str())
                    .legend(move |(px, py)| Rectangle::new([(px, py - 6), (px + 18, py + 6)], st));
                return Ok(true);
            }
            Ok(false)
        }
        Item::Text { at, text, color: c } => {
            if contains(x, y, *at) {
                let font = (FONT, 13).into_font().color(&color(*c));
                chart.draw_series(std::iter::once(Text::new(text.clone(), *at, font))).map_err(e)?;
            }
            Ok(false)
        }
    }
}

fn register_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    label: &str,
    style: ShapeStyle,
    dash: Dash,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = (f64, f64)>,
{
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(|e| e.to_string())?
        .label(label)
        .legend(move |(px, py)| {
            // Two strokes: touching for a solid line, with a gap for a pattern.
            let gap = if dash == Dash::Solid { 0 } else { 5 };
            EmptyElement::at((0, 0))
                + PathElement::new(vec![(px, py), (px + 9, py)], style)
                + PathElement::new(vec![(px + 9 + gap, py), (px + 22, py)], style)
        });
    Ok(())
}

/// Position along an axis in its drawing scale (log10 for log axes).
fn to_scale(a: &Axis, v: f64) -> f64 {
    if a.log {
        if v > 0.0 {
            v.log10()
        } else {
            f64::NAN
        }
    } else {
        v
    }
}

fn from_scale(a: &Axis, v: f64) -> f64 {
    if a.log {
        10f64.powf(v)
    } else {
        v
    }
}

fn contains(x: &Axis, y: &Axis, p: (f64, f64)) -> bool {
    p.0 >= x.min && p.0 <= x.max && p.1 >= y.min && p.1 <= y.max
}

fn clamp_point(x: &Axis, y: &Axis, p: (f64, f64)) -> (f64, f64) {
    (p.0.clamp(x.min, x.max), p.1.clamp(y.min, y.max))
}

/// Split a polyline at non-finite points and clip each segment to the axes'
/// box; returns the visible pieces (each with at least two points).
pub fn clip_polyline(points: &[(f64, f64)], x: &Axis, y: &Axis) -> Vec<Vec<(f64, f64)>> {
    let (x0, x1) = (to_scale(x, x.min), to_scale(x, x.max));
    let (y0, y1) = (to_scale(y, y.min), to_scale(y, y.max));
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let flush = |cur: &mut Vec<(f64, f64)>, out: &mut Vec<Vec<(f64, f64)>>| {
        if cur.len() >= 2 {
            out.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    let scaled: Vec<(f64, f64)> = points.iter().map(|&(a, b)| (to_scale(x, a), to_scale(y, b))).collect();
    for w in scaled.windows(2) {
        let (p, q) = (w[0], w[1]);
        if !(p.0.is_finite() && p.1.is_finite() && q.0.is_finite() && q.1.is_finite()) {
            flush(&mut cur, &mut out);
            continue;
        }
        match liang_barsky(p, q, (x0, x1), (y0, y1)) {
            None => flush(&mut cur, &mut out),
            Some((a, b, clipped_end)) => {
                let a = (from_scale(x, a.0), from_scale(y, a.1));
                let b = (from_scale(x, b.0), from_scale(y, b.1));
                match cur.last() {
                    Some(last) if *last == a => {}
                    _ => {
                        flush(&mut cur, &mut out);
                        cur.push(a);
                    }
                }
                cur.push(b);
                if clipped_end {
                    flush(&mut cur, &mut out);
                }
            }
        }
    }
    flush(&mut cur, &mut out);
    out
}

/// The visible part of a segment, and whether its end was cut off.
type ClippedSegment = ((f64, f64), (f64, f64), bool);

/// Clip segment p→q to the box; returns the visible part and whether q was cut off.
fn liang_barsky(
    p: (f64, f64),
    q: (f64, f64),
    (xmin, xmax): (f64, f64),
    (ymin, ymax): (f64, f64),
) -> Option<ClippedSegment> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (pk, qk) in [(-dx, p.0 - xmin), (dx, xmax - p.0), (-dy, p.1 - ymin), (dy, ymax - p.1)] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let a = if t0 > 0.0 { (p.0 + t0 * dx, p.1 + t0 * dy) } else { p };
    let b = if t1 < 1.0 { (p.0 + t1 * dx, p.1 + t1 * dy) } else { q };
    Some((a, b, t1 < 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_cuts_at_the_box_and_breaks_at_nan() {
        let x = Axis::linear("x", 0.0, 1.0);
        let y = Axis::linear("y", 0.0, 1.0);
        let pts = [(-1.0, 0.5), (0.5, 0.5), (2.0, 0.5), (f64::NAN, 0.0), (0.2, 0.2), (0.3, 0.3)];
        let pieces = clip_polyline(&pts, &x, &y);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 0.5), (0.5, 0.5), (1.0, 0.5)]);
        assert_eq!(pieces[1], vec![(0.2, 0.2), (0.3, 0.3)]);
    }

    #[test]
    fn tick_text() {
        assert_eq!(fmt_tick(&1000.0), "1000");
        assert_eq!(fmt_tick(&0.5), "0.5");
        assert_eq!(fmt_tick(&-180.0), "−180");
        assert_eq!(fmt_tick(&1e5), "1e5");
    }
}
