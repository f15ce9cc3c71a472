//! The embedded font: DejaVu Sans (licence in `assets/fonts/LICENSE-DejaVu.txt`), registered with
//! plotters' `ab_glyph` text support once per process, so figures render the same on a machine
//! without any system font or fontconfig; and its metrics for text layout, read with `ab_glyph`
//! (the crate plotters renders with): advances, side bearings, kerning, ascent and descent.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, GlyphId};
use plotters::style::FontStyle;

/// The family name every text style of the plot layer uses (also plotters' default family).
pub(crate) const FAMILY: &str = "sans-serif";

/// The font file.
pub(crate) static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font under [`FAMILY`] (every style falls back to it); idempotent and
/// thread safe. Errors only if the embedded file is not a valid font.
pub(crate) fn ensure_registered() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            metrics()?;
            plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS)
                .map_err(|_| "the embedded DejaVu Sans font could not be parsed".to_string())
        })
        .clone()
}

/// The metrics of a font needed to lay out a line of text, in font units.
#[derive(Clone, Debug)]
pub(crate) struct FontMetrics {
    face: FontRef<'static>,
    /// Ascent minus descent: the font units that make one "pixel size" in plotters/ab_glyph,
    /// whose size is the line height.
    pub height_units: f64,
    /// Height of capital letters above the baseline (the top of the ink of 'H').
    pub cap_height: f64,
    /// Depth of descenders below the baseline (positive).
    pub descent: f64,
}

impl FontMetrics {
    /// Reads the metrics of a TrueType font file.
    pub fn parse(font: &'static [u8]) -> Result<FontMetrics, String> {
        let face = FontRef::try_from_slice(font).map_err(|e| format!("not a valid font: {e}"))?;
        let h = face.glyph_id('H');
        let cap_height = face
            .outline(h)
            .map(|o| f64::from(o.bounds.min.y.max(o.bounds.max.y)))
            .ok_or("the font has no outline for 'H'")?;
        Ok(FontMetrics {
            height_units: f64::from(face.height_unscaled()),
            cap_height,
            descent: -f64::from(face.descent_unscaled()),
            face,
        })
    }

    /// Glyph of a character (0, the missing glyph, when the font lacks it).
    pub fn glyph(&self, c: char) -> GlyphId {
        self.face.glyph_id(c)
    }

    /// Advance width of a glyph.
    pub fn advance(&self, glyph: GlyphId) -> f64 {
        f64::from(self.face.h_advance_unscaled(glyph))
    }

    /// Left side bearing of a glyph.
    pub fn bearing(&self, glyph: GlyphId) -> f64 {
        f64::from(self.face.h_side_bearing_unscaled(glyph))
    }

    /// Kerning between two consecutive glyphs (usually negative or zero).
    pub fn kern(&self, left: GlyphId, right: GlyphId) -> f64 {
        f64::from(self.face.kern_unscaled(left, right))
    }
}

/// The embedded font's metrics, read once.
pub(crate) fn metrics() -> Result<&'static FontMetrics, String> {
    static METRICS: OnceLock<Result<FontMetrics, String>> = OnceLock::new();
    METRICS
        .get_or_init(|| FontMetrics::parse(DEJAVU_SANS))
        .as_ref()
        .map_err(|e| format!("embedded font: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_registers_twice() {
        assert_eq!(ensure_registered(), Ok(()));
        assert_eq!(ensure_registered(), Ok(()));
        assert!(metrics().is_ok());
    }

    #[test]
    fn dejavu_metrics_are_read() {
        let m = metrics().unwrap();
        // DejaVu Sans: hhea ascender 1901, descender -483; capitals 1493 units high (2048/em).
        assert_eq!(m.height_units, 1901.0 + 483.0);
        assert_eq!(m.descent, 483.0);
        assert_eq!(m.cap_height, 1493.0);
        let (a, v, sigma) = (m.glyph('A'), m.glyph('V'), m.glyph('σ'));
        assert!(a.0 != 0 && v.0 != 0 && sigma.0 != 0);
        assert_eq!(m.glyph('\u{e000}').0, 0);
        // Digits share one advance; 'A' then 'V' kerns tighter.
        let digits: Vec<f64> = "0123456789".chars().map(|c| m.advance(m.glyph(c))).collect();
        assert!(digits.iter().all(|&w| w == digits[0] && w > 0.0));
        assert!(m.kern(a, v) < 0.0);
        assert!(m.bearing(m.glyph('n')) > m.bearing(m.glyph('o')));
    }

    #[test]
    fn truncated_fonts_are_errors() {
        assert!(FontMetrics::parse(&DEJAVU_SANS[..100]).is_err());
        assert!(FontMetrics::parse(&[]).is_err());
    }
}
