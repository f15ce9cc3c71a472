//! The embedded font: DejaVu Sans (licence in `assets/fonts/LICENSE-DejaVu.txt`), registered with
//! plotters' `ab_glyph` text support once per process, so figures render the same on a machine
//! without any system font or fontconfig, and its metrics for text layout.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use super::font_metrics::FontMetrics;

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
}
