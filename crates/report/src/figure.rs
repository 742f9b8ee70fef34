//! Plot descriptions: what a figure shows (panels, axes with units, series),
//! as plain data. Built from results by [`crate::figures`], drawn by
//! [`crate::plot`] (PNG and SVG files) or, serialized as JSON, by the
//! interactive page's script; neither the numerics nor the drawing know of
//! each other. In JSON a colour is `"#rrggbb"`, a line pattern an SVG
//! `stroke-dasharray` (`""` for a solid line), a point `[x, y]` (`null` for a
//! non-finite coordinate, which breaks a line), an item an object tagged by
//! `"kind"`.

use serde::Serialize;

/// An RGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// The colour as CSS writes it, `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

impl Serialize for Rgb {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.hex())
    }
}

/// Colours for series, one per model: ten hues that stay apart from each other
/// (no two blues or two oranges next to each other) and from the red of the
/// forbidden regions.
pub const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),  // blue
    Rgb(255, 127, 14),  // orange
    Rgb(44, 160, 44),   // green
    Rgb(148, 103, 189), // purple
    Rgb(140, 86, 75),   // brown
    Rgb(227, 119, 194), // pink
    Rgb(23, 190, 207),  // cyan
    Rgb(188, 189, 34),  // olive
    Rgb(70, 70, 70),    // dark grey
    Rgb(0, 0, 128),     // navy
];
/// Colour of "before" (plant-alone) curves when one model is shown.
pub const GREY: Rgb = Rgb(130, 130, 130);
/// Black.
pub const BLACK: Rgb = Rgb(0, 0, 0);
/// Colour of forbidden regions and the critical point.
pub const RED: Rgb = Rgb(200, 30, 30);

/// The colour of model `i`.
pub fn model_color(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// Line pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    /// Continuous.
    Solid,
    /// Long dashes.
    Dashed,
    /// Dots.
    Dotted,
    /// Dashes of `on` px with gaps of `off` px: the per-model patterns of
    /// [`model_dash`], so that a curve drawn over another lets it show.
    Pattern {
        /// Dash length, px.
        on: u32,
        /// Gap length, px.
        off: u32,
    },
}

impl Dash {
    /// The pattern as an SVG `stroke-dasharray` in px (`""`: solid), the
    /// lengths [`crate::plot`] draws for a 1 px line.
    pub fn dasharray(self) -> String {
        match self {
            Dash::Solid => String::new(),
            Dash::Dashed => "11 7".into(),
            Dash::Dotted => "2 6".into(),
            Dash::Pattern { on, off } => format!("{on} {off}"),
        }
    }
}

impl Serialize for Dash {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.dasharray())
    }
}

/// The line pattern of the compensated curve drawn `rank`-th (0: first,
/// at the bottom): solid, then dash patterns of distinct lengths, so that
/// where curves of several models coincide each one drawn on top leaves
/// gaps through which the ones under it show.
pub fn model_dash(rank: usize) -> Dash {
    const PATTERNS: [(u32, u32); 7] = [(16, 6), (7, 5), (26, 7), (12, 9), (20, 4), (10, 3), (30, 10)];
    match rank {
        0 => Dash::Solid,
        r => {
            let (on, off) = PATTERNS[(r - 1) % PATTERNS.len()];
            Dash::Pattern { on, off }
        }
    }
}

/// Marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// × (poles).
    Cross,
    /// ○ (zeros).
    Circle,
    /// Filled dot.
    Dot,
}

/// One thing drawn in a panel.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Item {
    /// A polyline; non-finite points break it.
    Line {
        /// Legend entry (None: not in the legend).
        label: Option<String>,
        /// Points (x, y) in axis units.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Pattern.
        dash: Dash,
        /// Width, px.
        width: u32,
    },
    /// Markers.
    Points {
        /// Legend entry.
        label: Option<String>,
        /// Points (x, y).
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Shape.
        shape: Shape,
        /// Size, px.
        size: u32,
    },
    /// A filled polygon (translucent).
    Area {
        /// Legend entry.
        label: Option<String>,
        /// Vertices (x, y).
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Opacity 0–1.
        opacity: f64,
    },
    /// A text annotation anchored at its left end.
    Text {
        /// Anchor (x, y).
        at: (f64, f64),
        /// Text.
        text: String,
        /// Colour.
        color: Rgb,
    },
    /// The colour bar of a heat map, drawn beside the plotting area (right):
    /// a vertical gradient from `lo` (bottom) to `hi` (top) with ticks in
    /// the value's unit. Not a series: it is never on the data.
    ColorBar {
        /// Axis label of the bar, with unit, e.g. "settling time (s)".
        label: String,
        /// Value at the bottom end.
        lo: f64,
        /// Value at the top end.
        hi: f64,
        /// Colours at evenly spaced values from `lo` to `hi` (at least two).
        stops: Vec<Rgb>,
    },
}

/// An axis: label with unit, range, scale.
#[derive(Debug, Clone, Serialize)]
pub struct Axis {
    /// Label including the unit, e.g. "frequency ω (rad/s)".
    pub label: String,
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
    /// Logarithmic scale.
    pub log: bool,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: impl Into<String>, min: f64, max: f64) -> Axis {
        let (min, max) = sane_range(min, max);
        Axis { label: label.into(), min, max, log: false }
    }

    /// The (sanitized) range `(min, max)`.
    pub fn range(&self) -> (f64, f64) {
        (self.min, self.max)
    }

    /// A logarithmic axis (both ends > 0).
    pub fn log(label: impl Into<String>, min: f64, max: f64) -> Axis {
        let min = if min > 0.0 && min.is_finite() { min } else { 1e-3 };
        let max = if max > min && max.is_finite() { max } else { min * 1e3 };
        Axis { label: label.into(), min, max, log: true }
    }
}

/// Largest |axis end| drawn: plotters computes tick positions in integers,
/// which overflow for ranges near the double limit (a diverging response).
const AXIS_LIMIT: f64 = 1e12;

/// A range that plotters can draw: finite, non-empty, within ±[`AXIS_LIMIT`]
/// (a curve beyond it is clipped, and its divergence shows at the edge).
fn sane_range(min: f64, max: f64) -> (f64, f64) {
    let (mut a, mut b) = (min.clamp(-AXIS_LIMIT, AXIS_LIMIT), max.clamp(-AXIS_LIMIT, AXIS_LIMIT));
    if !a.is_finite() {
        a = -1.0;
    }
    if !b.is_finite() {
        b = 1.0;
    }
    if b <= a {
        let c = 0.5 * (a + b);
        let h = (c.abs() * 0.1).max(1e-9);
        a = c - h;
        b = c + h;
    }
    (a, b)
}

/// Where a panel's legend goes: always outside the plotting area, so it never
/// covers data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LegendAt {
    /// A column to the right of the plotting area.
    Right,
    /// Rows below the plotting area (under the x-axis label).
    Below,
}

/// A pixel rectangle `[x0, y0, x1, y1]` (x0 ≤ x1, y0 ≤ y1) in the figure's image.
pub type PxRect = [i32; 4];

/// Whether two pixel rectangles share any pixel.
pub fn overlaps(a: PxRect, b: PxRect) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// Where one panel was drawn, in image pixels: what a test needs to check the
/// layout (legend off the data, curves inside their plotting area).
#[derive(Debug, Clone, PartialEq)]
pub struct PanelLayout {
    /// Panel title.
    pub title: String,
    /// The plotting area (inside the axes).
    pub plot_px: PxRect,
    /// The legend box, when one was drawn.
    pub legend_px: Option<PxRect>,
    /// Bounding box of each drawn series (lines, markers, areas) after
    /// clipping to the plotting area; None for a series with nothing visible.
    pub series_px: Vec<Option<PxRect>>,
}

/// One chart.
#[derive(Debug, Clone, Serialize)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// What is drawn, in order.
    pub items: Vec<Item>,
    /// Legend position (None: no legend).
    pub legend: Option<LegendAt>,
}

/// A figure: panels on a grid.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    /// File stem, e.g. "bode".
    pub name: String,
    /// Title drawn at the top.
    pub title: String,
    /// One-paragraph explanation for the documents.
    pub caption: String,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Panels, row-major.
    pub panels: Vec<Panel>,
}
