//! Drawing [`Figure`]s with plotters to SVG text and PNG bytes. No system font
//! library is used: DejaVu Sans, embedded in the binary by the `dejavu`
//! crate, is registered with plotters' ab_glyph text backend under
//! "sans-serif" before anything is drawn, and PNG text is drawn by
//! [`TextFix`].
//!
//! Plotters does not clip series to the plotting area, so every line is
//! clipped here (Liang–Barsky, in the axis' own scale: log10 for log axes).
//! Legends are drawn here too, beside or below the plotting area (never on
//! it), and [`render_png_layout`] returns where everything went.

use crate::figure::{Axis, Dash, Figure, Item, LegendAt, Panel, PanelLayout, PxRect, Rgb, Shape};
use crate::glyphs::TextFix;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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
    render_png_layout(fig).map(|(png, _)| png)
}

fn color(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Render a figure as PNG bytes and return where each panel was drawn.
pub fn render_png_layout(fig: &Figure) -> Result<(Vec<u8>, Vec<PanelLayout>), String> {
    register_fonts();
    let (w, h) = (fig.width, fig.height);
    let mut rgb = vec![255u8; (w as usize) * (h as usize) * 3];
    let layout;
    {
        let root = TextFix::new(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
        layout = draw_figure(&root, fig)?;
        root.present().map_err(|e| format!("{}: {e}", fig.name))?;
    }
    Ok((encode_png(fig, &rgb)?, layout))
}

fn encode_png(fig: &Figure, rgb: &[u8]) -> Result<Vec<u8>, String> {
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, fig.width, fig.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| format!("{}: PNG: {e}", fig.name))?;
        writer.write_image_data(rgb).map_err(|e| format!("{}: PNG: {e}", fig.name))?;
    }
    Ok(png_bytes)
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<Vec<PanelLayout>, String>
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
    // One width for every right-hand legend of the figure, so the panels' axes line up.
    let legend_w = fig
        .panels
        .iter()
        .filter(|p| p.legend == Some(LegendAt::Right))
        .flat_map(|p| legend_entries(p).into_iter().map(|(t, _)| entry_width(root, &t)))
        .max()
        .unwrap_or(0)
        + 2 * LEGEND_PAD_PX
        + 10;
    let mut layout = Vec::new();
    for (area, panel) in areas.iter().zip(&fig.panels) {
        layout.push(
            draw_panel(area, panel, legend_w).map_err(|e| format!("{}: {}: {e}", fig.name, panel.title))?,
        );
    }
    Ok(layout)
}

/// Axis tick text: plain decimals for moderate values, powers of ten otherwise.
fn fmt_tick(v: &f64) -> String {
    let v = *v;
    // A tick at zero computed as a rounding residue (6.9e-18) is zero.
    if v.abs() < 1e-13 {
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

/// One legend entry: the sample drawn before its text.
#[derive(Clone)]
enum Sample {
    Line(Rgb, Dash, u32),
    Marker(Rgb, Shape, u32),
    Fill(Rgb, f64),
}

fn legend_entries(p: &Panel) -> Vec<(String, Sample)> {
    p.items
        .iter()
        .filter_map(|it| match it {
            Item::Line { label: Some(l), color, dash, width, .. } => {
                Some((l.clone(), Sample::Line(*color, *dash, *width)))
            }
            Item::Points { label: Some(l), color, shape, size, .. } => {
                Some((l.clone(), Sample::Marker(*color, *shape, *size)))
            }
            Item::Area { label: Some(l), color, opacity, .. } => {
                Some((l.clone(), Sample::Fill(*color, *opacity)))
            }
            _ => None,
        })
        .collect()
}

const LEGEND_ROW_PX: i32 = 19;
const LEGEND_SAMPLE_PX: i32 = 30;
const LEGEND_PAD_PX: i32 = 8;
const LEGEND_GAP_PX: i32 = 18;

/// Width of a legend entry (sample, gap, text), px.
fn entry_width<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str) -> i32 {
    let font: TextStyle = (FONT, 13).into_font().into();
    let w = area.estimate_text_size(text, &font).map(|(w, _)| w as i32).unwrap_or(7 * text.len() as i32);
    LEGEND_SAMPLE_PX + 6 + w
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
        let mut series = Vec::new();
        for item in &$p.items {
            series.push(draw_item(&mut chart, &$p.x, &$p.y, item)?);
        }
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        ([xr.start, yr.start, xr.end - 1, yr.end - 1], series)
    }};
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    legend_w: i32,
) -> Result<PanelLayout, String>
where
    DB::ErrorType: 'static,
{
    let entries = legend_entries(p);
    let (aw, ah) = area.dim_in_pixel();
    let (aw, ah) = (aw as i32, ah as i32);
    // Split off the legend: it lives beside or below the chart, never on it.
    let (chart_area, legend_area, rows) = match (p.legend, entries.is_empty()) {
        (Some(LegendAt::Right), false) => {
            let lw = legend_w.min(aw / 2);
            let (c, l) = area.split_horizontally(aw - lw);
            let rows: Vec<Vec<usize>> = (0..entries.len()).map(|i| vec![i]).collect();
            (c, Some(l), rows)
        }
        (Some(LegendAt::Below), false) => {
            // Pack entries into lines of the panel's width.
            let avail = aw - 2 * LEGEND_PAD_PX - 12;
            let mut rows: Vec<Vec<usize>> = vec![vec![]];
            let mut used = 0;
            for (i, (t, _)) in entries.iter().enumerate() {
                let w = entry_width(area, t) + LEGEND_GAP_PX;
                if used + w > avail && !rows.last().is_none_or(|r| r.is_empty()) {
                    rows.push(vec![]);
                    used = 0;
                }
                if let Some(r) = rows.last_mut() {
                    r.push(i);
                }
                used += w;
            }
            let lh = rows.len() as i32 * LEGEND_ROW_PX + 2 * LEGEND_PAD_PX;
            let (c, l) = area.split_vertically((ah - lh - 4).max(ah / 2));
            (c, Some(l), rows)
        }
        _ => (area.clone(), None, vec![]),
    };
    // A colour bar takes a strip at the right of the chart.
    let bar = p.items.iter().find_map(|i| match i {
        Item::ColorBar { label, lo, hi, stops } => Some((label, *lo, *hi, stops)),
        _ => None,
    });
    let (chart_area, bar_area) = match bar {
        Some(_) => {
            let (cw, _) = chart_area.dim_in_pixel();
            let (c, b) = chart_area.split_horizontally(cw as i32 - COLORBAR_STRIP_PX);
            (c, Some(b))
        }
        None => (chart_area, None),
    };
    if let (Some(ba), Some((label, lo, hi, stops))) = (&bar_area, bar) {
        draw_colorbar(ba, label, lo, hi, stops)?;
    }
    let mut b = ChartBuilder::on(&chart_area);
    b.caption(p.title.as_str(), (FONT, 17).into_font().color(&BLACK))
        .margin(8)
        // Room for the last log-axis label, which plotters centres on the axis end.
        .margin_right(36)
        .x_label_area_size(48)
        .y_label_area_size(78);
    let (plot_px, series_px) = match p.x.log {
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
    };
    let legend_px = match legend_area {
        Some(la) => Some(draw_legend(&la, &entries, &rows, p.legend == Some(LegendAt::Right))?),
        None => None,
    };
    Ok(PanelLayout { title: p.title.clone(), plot_px, legend_px, series_px })
}

/// Width of the strip a colour bar takes at the right of its chart, px.
const COLORBAR_STRIP_PX: i32 = 120;

/// Draw a vertical colour bar in `ba`: the gradient of `stops` from `lo`
/// (bottom) to `hi` (top), ticks and `label` on its right. Its top and
/// bottom line up with the plotting area beside it (same caption height and
/// x-label area).
fn draw_colorbar<DB: DrawingBackend>(
    ba: &DrawingArea<DB, Shift>,
    label: &str,
    lo: f64,
    hi: f64,
    stops: &[Rgb],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = crate::figure::Axis::linear("", lo, hi).range();
    let mut b = ChartBuilder::on(ba);
    // An empty caption of the chart's title size keeps the bar level with the plot.
    b.caption(" ", (FONT, 17).into_font().color(&BLACK))
        .margin(8)
        .margin_left(0)
        .x_label_area_size(48)
        .set_label_area_size(LabelAreaPosition::Left, 82);
    let mut chart = b.build_cartesian_2d(0f64..1f64, lo..hi).map_err(|e| e.to_string())?;
    let n = 64;
    let at = |t: f64| -> RGBColor {
        if stops.len() < 2 {
            return stops.first().map_or(BLACK, |c| color(*c));
        }
        let u = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
        let k = (u.floor() as usize).min(stops.len() - 2);
        let f = u - k as f64;
        let (a, c) = (stops[k], stops[k + 1]);
        let mix = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * f).round() as u8;
        RGBColor(mix(a.0, c.0), mix(a.1, c.1), mix(a.2, c.2))
    };
    chart
        .draw_series((0..n).map(|j| {
            let (t0, t1) = (j as f64 / n as f64, (j + 1) as f64 / n as f64);
            let (v0, v1) = (lo + (hi - lo) * t0, lo + (hi - lo) * t1);
            Rectangle::new([(0.0, v0), (1.0, v1)], at(0.5 * (t0 + t1)).filled())
        }))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: 1 },
        )))
        .map_err(|e| e.to_string())?;
    // Ticks and labels last, over the gradient's edge.
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_formatter(&fmt_tick)
        .y_labels(6)
        .label_style((FONT, 13).into_font().color(&BLACK))
        .axis_desc_style((FONT, 14).into_font().color(&BLACK))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Draw the legend box in `la` (entries in `rows`); returns its pixel box.
fn draw_legend<DB: DrawingBackend>(
    la: &DrawingArea<DB, Shift>,
    entries: &[(String, Sample)],
    rows: &[Vec<usize>],
    right: bool,
) -> Result<PxRect, String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (x0, y0) = la.get_base_pixel();
    let (lw, _) = la.dim_in_pixel();
    let widths: Vec<i32> = entries.iter().map(|(t, _)| entry_width(la, t)).collect();
    let row_w = |r: &Vec<usize>| r.iter().map(|&i| widths[i] + LEGEND_GAP_PX).sum::<i32>() - LEGEND_GAP_PX;
    let box_w = rows.iter().map(row_w).max().unwrap_or(0) + 2 * LEGEND_PAD_PX;
    let box_h = rows.len() as i32 * LEGEND_ROW_PX + 2 * LEGEND_PAD_PX - 4;
    // Local coordinates of the legend's area: a right legend starts at its
    // left edge, below the panel caption; a bottom one is centred.
    let (bx, by) = if right { (4, 40) } else { (((lw as i32 - box_w) / 2).max(4), 2) };
    la.draw(&Rectangle::new(
        [(bx, by), (bx + box_w, by + box_h)],
        ShapeStyle { color: RGBColor(160, 160, 160).to_rgba(), filled: false, stroke_width: 1 },
    ))
    .map_err(e)?;
    let font = (FONT, 13).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    for (r, row) in rows.iter().enumerate() {
        let cy = by + LEGEND_PAD_PX + r as i32 * LEGEND_ROW_PX + LEGEND_ROW_PX / 2 - 2;
        let mut cx = bx + LEGEND_PAD_PX;
        for &i in row {
            let (text, sample) = &entries[i];
            match sample {
                Sample::Line(c, dash, width) => {
                    let st = ShapeStyle { color: color(*c).to_rgba(), filled: false, stroke_width: *width };
                    let segs: Vec<(i32, i32)> = match dash {
                        Dash::Solid => vec![(0, LEGEND_SAMPLE_PX - 4)],
                        Dash::Dashed => vec![(0, 9), (15, 26)],
                        Dash::Dotted => vec![(0, 2), (6, 8), (12, 14), (18, 20), (24, 26)],
                        Dash::Pattern { on, off } => {
                            let (on, off) = (*on as i32, *off as i32);
                            let span = LEGEND_SAMPLE_PX - 4;
                            // At least two dashes in the sample: scaled down when long.
                            let k = ((2 * (on + off)) as f64 / span as f64).max(1.0);
                            let (on, off) = (
                                ((on as f64 / k).round() as i32).max(1),
                                ((off as f64 / k).round() as i32).max(1),
                            );
                            (0..)
                                .map(|j| j * (on + off))
                                .take_while(|a| *a < span)
                                .map(|a| (a, (a + on).min(span)))
                                .collect()
                        }
                    };
                    for (a, b) in segs {
                        la.draw(&PathElement::new(vec![(cx + a, cy), (cx + b, cy)], st)).map_err(e)?;
                    }
                }
                Sample::Marker(c, shape, size) => {
                    let s = *size as i32;
                    let at = (cx + 12, cy);
                    let stroke = ShapeStyle { color: color(*c).to_rgba(), filled: false, stroke_width: 2 };
                    let fill = ShapeStyle { color: color(*c).to_rgba(), filled: true, stroke_width: 1 };
                    match shape {
                        Shape::Cross => la.draw(&Cross::new(at, s, stroke)).map_err(e)?,
                        Shape::Circle => la.draw(&Circle::new(at, s, stroke)).map_err(e)?,
                        Shape::Dot => la.draw(&Circle::new(at, s, fill)).map_err(e)?,
                    }
                }
                Sample::Fill(c, op) => {
                    la.draw(&Rectangle::new([(cx, cy - 6), (cx + 26, cy + 6)], color(*c).mix(*op).filled()))
                        .map_err(e)?;
                }
            }
            la.draw(&Text::new(text.clone(), (cx + LEGEND_SAMPLE_PX + 6, cy), font.clone())).map_err(e)?;
            cx += widths[i] + LEGEND_GAP_PX;
        }
    }
    Ok([x0 + bx, y0 + by, x0 + bx + box_w, y0 + by + box_h])
}

/// Grow `bb` to hold `p` (pixels).
fn grow(bb: &mut Option<PxRect>, p: (i32, i32), r: i32) {
    let b = bb.get_or_insert([p.0 - r, p.1 - r, p.0 + r, p.1 + r]);
    b[0] = b[0].min(p.0 - r);
    b[1] = b[1].min(p.1 - r);
    b[2] = b[2].max(p.0 + r);
    b[3] = b[3].max(p.1 + r);
}

/// Draw one item; returns the pixel bounding box of what was drawn.
fn draw_item<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    x: &Axis,
    y: &Axis,
    item: &Item,
) -> Result<Option<PxRect>, String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = (f64, f64)>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut bb = None;
    match item {
        Item::Line { points, color: c, dash, width, .. } => {
            let style = ShapeStyle { color: color(*c).to_rgba(), filled: false, stroke_width: *width };
            for piece in clip_polyline(points, x, y) {
                // Clipped points lie on the axes up to rounding; clamp them so
                // that plotters' pixel mapping (i32) cannot overflow.
                let piece: Vec<(f64, f64)> = piece.into_iter().map(|p| clamp_point(x, y, p)).collect();
                for p in &piece {
                    grow(&mut bb, chart.plotting_area().map_coordinate(p), (*width as i32 + 1) / 2);
                }
                match dash {
                    Dash::Solid => chart.draw_series(LineSeries::new(piece, style)).map(|_| ()),
                    Dash::Dashed => chart
                        .draw_series(DashedLineSeries::new(piece, 9 + 2 * *width, 6 + *width, style))
                        .map(|_| ()),
                    Dash::Dotted => chart
                        .draw_series(DashedLineSeries::new(piece, *width + 1, 3 * *width + 3, style))
                        .map(|_| ()),
                    Dash::Pattern { on, off } => {
                        chart.draw_series(DashedLineSeries::new(piece, *on, *off, style)).map(|_| ())
                    }
                }
                .map_err(e)?;
            }
        }
        Item::Points { points, color: c, shape, size, .. } => {
            let col = color(*c);
            let inside: Vec<(f64, f64)> = points.iter().cloned().filter(|p| contains(x, y, *p)).collect();
            let s = *size as i32;
            for p in &inside {
                grow(&mut bb, chart.plotting_area().map_coordinate(p), s);
            }
            let stroke = ShapeStyle { color: col.to_rgba(), filled: false, stroke_width: 2 };
            let fill = ShapeStyle { color: col.to_rgba(), filled: true, stroke_width: 1 };
            match shape {
                Shape::Cross => {
                    chart.draw_series(inside.iter().map(|p| Cross::new(*p, s, stroke))).map_err(e)?;
                }
                Shape::Circle => {
                    chart.draw_series(inside.iter().map(|p| Circle::new(*p, s, stroke))).map_err(e)?;
                }
                Shape::Dot => {
                    chart.draw_series(inside.iter().map(|p| Circle::new(*p, s, fill))).map_err(e)?;
                }
            }
        }
        Item::Area { points, color: c, opacity, .. } => {
            let pts: Vec<(f64, f64)> = points.iter().map(|p| clamp_point(x, y, *p)).collect();
            for p in &pts {
                grow(&mut bb, chart.plotting_area().map_coordinate(p), 0);
            }
            let st = color(*c).mix(*opacity).filled();
            chart.draw_series(std::iter::once(Polygon::new(pts, st))).map_err(e)?;
        }
        // Drawn beside the chart by `draw_colorbar`.
        Item::ColorBar { .. } => {}
        Item::Text { at, text, color: c } => {
            if contains(x, y, *at) {
                let font = (FONT, 13).into_font().color(&color(*c));
                chart.draw_series(std::iter::once(Text::new(text.clone(), *at, font))).map_err(e)?;
            }
        }
    }
    Ok(bb)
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

    /// A heat map's colour bar is drawn beside its plotting area (never on
    /// it), its gradient running from the first stop (bottom) to the last (top).
    #[test]
    fn colour_bar_is_drawn_beside_the_plot() {
        use crate::figure::{Figure, Panel};
        let (red, blue) = (Rgb(255, 0, 0), Rgb(0, 0, 255));
        let fig = Figure {
            name: "bar".into(),
            title: "bar".into(),
            caption: String::new(),
            width: 700,
            height: 500,
            rows: 1,
            cols: 1,
            panels: vec![Panel {
                title: "map".into(),
                x: Axis::linear("x (m)", 0.0, 1.0),
                y: Axis::linear("y (m)", 0.0, 1.0),
                items: vec![Item::ColorBar {
                    label: "value (s)".into(),
                    lo: 2.0,
                    hi: 7.0,
                    stops: vec![red, blue],
                }],
                legend: None,
            }],
        };
        let (png_bytes, layout) = render_png_layout(&fig).unwrap();
        let plot = layout[0].plot_px;
        let dec = png::Decoder::new(std::io::Cursor::new(png_bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let px = |x: i32, y: i32| {
            let k = (y as usize * info.width as usize + x as usize) * 3;
            (buf[k], buf[k + 1], buf[k + 2])
        };
        // Rows near the bottom and the top of the plotting area, right of it.
        let find = |y: i32, want: (u8, u8, u8)| {
            (plot[2] + 1..info.width as i32).any(|x| {
                let p = px(x, y);
                (p.0 as i32 - want.0 as i32).abs() < 30 && (p.2 as i32 - want.2 as i32).abs() < 30 && p.1 < 30
            })
        };
        assert!(find(plot[3] - 3, (255, 0, 0)), "no red at the bottom of the bar");
        assert!(find(plot[1] + 3, (0, 0, 255)), "no blue at the top of the bar");
        // Nothing of the bar inside the plotting area.
        for y in [plot[1] + 3, plot[3] - 3] {
            for x in plot[0] + 2..plot[2] - 1 {
                let p = px(x, y);
                assert!(!(p.1 < 30 && (p.0 > 200 || p.2 > 200)), "bar colour at ({x}, {y}) inside the plot");
            }
        }
    }
}
