//! Sizes, fonts and colours shared by the figures, scaled with the panel size so that a larger
//! image gets proportionally larger text and lines.

use plotters::style::{BLACK, IntoFont, RGBColor, TextStyle};

use super::font::FAMILY;

/// Sizes for one panel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Theme {
    /// 1 for a 450 px panel.
    scale: f64,
}

impl Theme {
    /// The theme of a panel of `width` x `height` pixels.
    pub fn for_panel(width: u32, height: u32) -> Theme {
        Theme { scale: (f64::from(width.min(height)) / 450.0).clamp(1.0, 4.0) }
    }

    /// A length in pixels, scaled.
    pub fn px(&self, base: f64) -> u32 {
        (base * self.scale).round().max(1.0) as u32
    }

    /// A length in pixels, scaled, as a plotters coordinate.
    pub fn ipx(&self, base: f64) -> i32 {
        self.px(base) as i32
    }

    /// Text of a base size, scaled and rounded to an even number of pixels (plotters places
    /// glyphs half a size above the baseline; an odd size would jitter them by a pixel).
    fn text(&self, base: f64) -> TextStyle<'static> {
        let size = (2.0 * (0.5 * base * self.scale).round()).max(8.0);
        (FAMILY, size).into_font().color(&BLACK)
    }

    /// Figure title.
    pub fn title(&self) -> TextStyle<'static> {
        self.text(18.0)
    }

    /// Panel title.
    pub fn caption(&self) -> TextStyle<'static> {
        self.text(16.0)
    }

    /// Axis description ("pusher x (m)").
    pub fn axis_label(&self) -> TextStyle<'static> {
        self.text(14.0)
    }

    /// Tick labels and legend entries.
    pub fn tick(&self) -> TextStyle<'static> {
        self.text(12.0)
    }
}

/// An RGB triple as a plotters colour.
pub(crate) fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}
