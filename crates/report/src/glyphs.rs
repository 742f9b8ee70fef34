//! Correct text for the PNG plots. plotters 0.3.7's ab_glyph text backend
//! places each glyph's outline at the pen position without its left side
//! bearing and truncates the pen position to whole pixels per glyph, so narrow
//! and wide letters drift apart ("tim e", "referencer"). [`TextFix`] wraps a
//! drawing backend and draws text itself: pen advanced by the font's advance
//! widths and kerning in sub-pixel units, each outline positioned at its exact
//! pen position (bearing included) and rasterized with its coverage as alpha.
//! Everything else is passed through unchanged.

use ab_glyph::{point, Font, FontRef, ScaleFont};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind, FontStyle,
};

/// A drawing backend whose text is laid out and rasterized by [`draw_text`](TextFix::draw_text).
pub struct TextFix<B: DrawingBackend> {
    inner: B,
    regular: FontRef<'static>,
    bold: FontRef<'static>,
}

impl<B: DrawingBackend> TextFix<B> {
    /// Wrap `inner`; text is drawn in the embedded DejaVu Sans.
    pub fn new(inner: B) -> Self {
        // The dejavu crate ships valid TrueType files.
        let regular = FontRef::try_from_slice(dejavu::sans::regular()).expect("DejaVu Sans parses");
        let bold = FontRef::try_from_slice(dejavu::sans::bold()).expect("DejaVu Sans Bold parses");
        TextFix { inner, regular, bold }
    }
}

/// Pen positions of every glyph of `text` at `size` px (advance + kerning),
/// and the total advance width, px.
pub fn layout(font: &FontRef<'static>, size: f32, text: &str) -> (Vec<(ab_glyph::GlyphId, f32)>, f32) {
    let f = font.as_scaled(size);
    let mut pen = 0f32;
    let mut prev = None;
    let mut out = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        out.push((id, pen));
        pen += f.h_advance(id);
        prev = Some(id);
    }
    (out, pen)
}

impl<B: DrawingBackend> DrawingBackend for TextFix<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }
    fn draw_pixel(
        &mut self,
        p: BackendCoord,
        c: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(p, c)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(a, b, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(c, r, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (w, h): (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, (w, h), src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let font = self.font(style.style());
        let (_, w) = layout(font, style.size() as f32, text);
        Ok((w.ceil() as u32, (style.size() / 1.24) as u32))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let size = style.size() as f32;
        let font = self.font(style.style()).clone();
        let (glyphs, width) = layout(&font, size, text);
        // The same box plotters' own layout uses (its height is size / 1.24),
        // so anchoring matches the SVG output.
        let height = (size / 1.24).floor();
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Right => -width,
            HPos::Center => -width / 2.0,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -(height / 2.0).floor(),
            VPos::Bottom => -height,
        };
        // Baseline: plotters puts the glyph tops so that y = size/2 + bounds.min.y,
        // i.e. the baseline at size/2 below the box top; kept for the same look.
        let baseline = size / 2.0;
        let trans = style.transform();
        let (w, h) = self.inner.get_size();
        let scaled = font.as_scaled(size);
        for (id, pen) in glyphs {
            let g = id.with_scale_and_position(scaled.scale(), point(pen + dx, baseline + dy));
            let Some(outline) = font.outline_glyph(g) else { continue };
            let b = outline.px_bounds();
            let mut px = Vec::new();
            outline.draw(|x, y, cov| px.push((x as i32 + b.min.x as i32, y as i32 + b.min.y as i32, cov)));
            for (x, y, cov) in px {
                if cov <= 0.0 {
                    continue;
                }
                let (x, y) = trans.transform(x, y);
                let (x, y) = (pos.0 + x, pos.1 + y);
                if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                    let c = BackendColor { alpha: color.alpha * f64::from(cov.min(1.0)), rgb: color.rgb };
                    self.inner.draw_pixel((x, y), c)?;
                }
            }
        }
        Ok(())
    }
}

impl<B: DrawingBackend> TextFix<B> {
    fn font(&self, s: FontStyle) -> &FontRef<'static> {
        match s {
            FontStyle::Bold => &self.bold,
            _ => &self.regular,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pen_advances_by_the_font_widths() {
        let f = FontRef::try_from_slice(dejavu::sans::regular()).unwrap();
        let (g, w) = layout(&f, 13.0, "time");
        // Each pen position is the previous one plus its advance (DejaVu has no
        // kerning pairs among these letters), so "m" starts after "i"'s advance.
        let s = f.as_scaled(13.0);
        let adv: f32 = "time".chars().map(|c| s.h_advance(s.glyph_id(c))).sum();
        assert!((w - adv).abs() < 1e-4, "{w} vs {adv}");
        assert!(g[2].1 > g[1].1 + 2.0, "{g:?}");
    }
}
