//! Text rendering with the embedded font, and a backend wrapper that uses it.
//!
//! plotters' `ab_glyph` text path places every glyph at its advance position
//! but ignores the glyph's left side bearing, which gives visibly uneven
//! letter spacing ("h orizontal"). [`TextBackend`] wraps the bitmap backend
//! and renders all text itself, positioning each outlined glyph by its real
//! pixel bounds. Everything else is passed straight through.

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use plotters::prelude::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontStyle,
};

struct Fonts {
    regular: FontRef<'static>,
    bold: FontRef<'static>,
}

fn fonts() -> &'static Fonts {
    static FONTS: OnceLock<Fonts> = OnceLock::new();
    FONTS.get_or_init(|| Fonts {
        regular: FontRef::try_from_slice(dejavu::sans::regular())
            .expect("embedded DejaVu Sans is a valid font"),
        bold: FontRef::try_from_slice(dejavu::sans::bold())
            .expect("embedded DejaVu Sans Bold is a valid font"),
    })
}

fn font_for(style: FontStyle) -> &'static FontRef<'static> {
    match style {
        FontStyle::Bold => &fonts().bold,
        _ => &fonts().regular,
    }
}

/// Width and height in pixels of `text` at `size` px (line height).
pub(crate) fn text_size(text: &str, size: f64, style: FontStyle) -> (u32, u32) {
    let font = font_for(style).as_scaled(PxScale::from(size as f32));
    let mut width = 0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            width += font.kern(p, id);
        }
        width += font.h_advance(id);
        prev = Some(id);
    }
    let height = font.ascent() - font.descent();
    (width.ceil().max(0.0) as u32, height.ceil().max(0.0) as u32)
}

/// Calls `put(x, y, coverage)` for every pixel of `text`, with `(0, 0)` the
/// top-left corner of its layout box (baseline at the font's ascent).
pub(crate) fn render_text(
    text: &str,
    size: f64,
    style: FontStyle,
    mut put: impl FnMut(i32, i32, f32),
) {
    let font = font_for(style).as_scaled(PxScale::from(size as f32));
    let baseline = font.ascent();
    let mut caret = 0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            caret += font.kern(p, id);
        }
        let glyph = id.with_scale_and_position(font.scale(), point(caret, baseline));
        if let Some(outline) = font.outline_glyph(glyph) {
            let b = outline.px_bounds();
            let (bx, by) = (b.min.x as i32, b.min.y as i32);
            outline.draw(|x, y, cov| put(bx + x as i32, by + y as i32, cov));
        }
        caret += font.h_advance(id);
        prev = Some(id);
    }
}

/// The bitmap backend with text drawn by [`render_text`].
pub(crate) struct TextBackend<'a>(pub(crate) BitMapBackend<'a>);

type Res<T> = Result<T, DrawingErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

impl DrawingBackend for TextBackend<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }

    fn ensure_prepared(&mut self) -> Res<()> {
        self.0.ensure_prepared()
    }

    fn present(&mut self) -> Res<()> {
        self.0.present()
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Res<()> {
        self.0.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Res<()> {
        self.0.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Res<()> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Res<()> {
        self.0.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Res<()> {
        self.0.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Res<()> {
        self.0.fill_polygon(vert, style)
    }

    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Res<()> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Res<(u32, u32)> {
        Ok(text_size(text, style.size(), style.style()))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Res<()> {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let (w, h) = text_size(text, style.size(), style.style());
        let (w, h) = (w as i32, h as i32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Center => -w / 2,
            HPos::Right => -w,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -h / 2,
            VPos::Bottom => -h,
        };
        let trans = style.transform();
        let (bw, bh) = self.0.get_size();
        let mut result = Ok(());
        render_text(text, style.size(), style.style(), |x, y, cov| {
            if result.is_err() || cov <= 0.0 {
                return;
            }
            let (tx, ty) = trans.transform(x + dx, y + dy);
            let (px, py) = (pos.0 + tx, pos.1 + ty);
            if px >= 0 && py >= 0 && (px as u32) < bw && (py as u32) < bh {
                let c = BackendColor {
                    alpha: color.alpha * f64::from(cov.min(1.0)),
                    rgb: color.rgb,
                };
                result = self.0.draw_pixel((px, py), c);
            }
        });
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_has_size_and_ink() {
        let (w, h) = text_size("Quartz 90°", 20.0, FontStyle::Normal);
        assert!(w > 60 && w < 200, "{w}");
        assert!((18..=24).contains(&h), "{h}");
        let mut ink = 0.0;
        let mut max_x = 0;
        render_text("Quartz 90°", 20.0, FontStyle::Normal, |x, _, c| {
            ink += c;
            max_x = max_x.max(x);
        });
        assert!(ink > 50.0);
        assert!(max_x <= w as i32 + 2);
        let (wb, _) = text_size("Quartz", 20.0, FontStyle::Bold);
        let (wr, _) = text_size("Quartz", 20.0, FontStyle::Normal);
        assert!(wb > wr);
    }
}
