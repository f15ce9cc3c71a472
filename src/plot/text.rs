//! Lines of text laid out with the embedded font's metrics and drawn glyph by glyph, each at
//! its advance plus its left side bearing (plotters' `ab_glyph` renderer drops the bearing,
//! which makes letter spacing uneven). Anchors refer to the visible text: `Top` is the top of
//! the capitals, `Center` their middle, `Bottom` the bottom of the descenders.

use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontTransform, TextStyle};

use super::font::metrics;
use super::output::{Area, drawing};

/// Which way a line of text runs on the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Direction {
    /// Left to right (normal text).
    Right,
    /// Bottom to top (vertical axis descriptions).
    Up,
}

/// Pixels per font unit at the style's size.
fn scale(style: &TextStyle<'_>) -> Result<f64, String> {
    Ok(style.font.get_size() / metrics()?.height_units)
}

/// A character placed on a line: pen position along the line and left side bearing (pixels).
struct Placed {
    c: char,
    pen: f64,
    bearing: f64,
}

/// A line of text laid out: its characters and its total advance (pixels).
struct Line {
    glyphs: Vec<Placed>,
    advance: f64,
}

/// Lays out a line of text with advances and pair kerning.
fn layout(text: &str, style: &TextStyle<'_>) -> Result<Line, String> {
    let m = metrics()?;
    let s = scale(style)?;
    let mut pen = 0.0;
    let mut previous = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let g = m.glyph(c);
        if let Some(p) = previous {
            pen += m.kern(p, g) * s;
        }
        glyphs.push(Placed { c, pen, bearing: m.bearing(g) * s });
        pen += m.advance(g) * s;
        previous = Some(g);
    }
    Ok(Line { glyphs, advance: pen })
}

/// Width of a line of text along its direction (pixels).
pub(crate) fn width(text: &str, style: &TextStyle<'_>) -> u32 {
    layout(text, style).map(|line| line.advance.ceil() as u32).unwrap_or(0)
}

/// Height of a line of text across its direction, capitals plus descenders (pixels).
pub(crate) fn height(style: &TextStyle<'_>) -> u32 {
    metrics()
        .map(|m| (style.font.get_size() * (m.cap_height + m.descent) / m.height_units).ceil() as u32)
        .unwrap_or(0)
}

/// The widest of several lines (pixels).
pub(crate) fn max_width(texts: &[String], style: &TextStyle<'_>) -> u32 {
    texts.iter().map(|t| width(t, style)).max().unwrap_or(0)
}

/// Draws a line of text on `area` (coordinates relative to the area) anchored at `pos`.
pub(crate) fn draw(
    area: &Area<'_>,
    text: &str,
    style: &TextStyle<'_>,
    pos: (i32, i32),
    anchor: (HPos, VPos),
    direction: Direction,
) -> Result<(), String> {
    let m = metrics()?;
    let s = scale(style)?;
    let size = style.font.get_size();
    let line = layout(text, style)?;
    let dx = match anchor.0 {
        HPos::Left => 0.0,
        HPos::Center => 0.5 * line.advance,
        HPos::Right => line.advance,
    };
    let baseline = match anchor.1 {
        VPos::Top => m.cap_height * s,
        VPos::Center => 0.5 * m.cap_height * s,
        VPos::Bottom => -m.descent * s,
    };
    // plotters puts the baseline half the size below the point it is given.
    let y = (baseline - 0.5 * size).round() as i32;
    let transform = match direction {
        Direction::Right => FontTransform::None,
        Direction::Up => FontTransform::Rotate270,
    };
    let glyph_style = style.transform(transform.clone()).pos(Pos::new(HPos::Left, VPos::Top));
    let mut buf = [0u8; 4];
    for Placed { c, pen, bearing } in line.glyphs {
        if c.is_whitespace() {
            continue;
        }
        let x = (pen - dx).round() as i32 + bearing.floor() as i32;
        let (ox, oy) = transform.transform(x, y);
        area.draw_text(c.encode_utf8(&mut buf), &glyph_style, (pos.0 + ox, pos.1 + oy)).map_err(drawing)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::font::{FAMILY, ensure_registered};
    use super::*;
    use plotters::prelude::*;

    fn style(size: f64) -> TextStyle<'static> {
        ensure_registered().unwrap();
        (FAMILY, size).into_font().color(&BLACK)
    }

    #[test]
    fn widths_add_up_and_match_plotters_estimate() {
        let st = style(20.0);
        assert_eq!(width("", &st), 0);
        assert!(width("mm", &st) > width("m", &st));
        // plotters estimates with the same advances and kerning (truncated to whole pixels).
        let mut buffer = vec![0u8; 3 * 100 * 100];
        let area = BitMapBackend::with_buffer(&mut buffer, (100, 100)).into_drawing_area();
        for text in ["pusher x (m)", "AVATAR 0.25", "σ_u = 0.1"] {
            let (estimate, _) = area.estimate_text_size(text, &st).unwrap();
            assert!(width(text, &st).abs_diff(estimate) <= 1, "{text}: {} vs {estimate}", width(text, &st));
        }
    }

    #[test]
    fn ink_stays_inside_the_anchored_box() {
        let st = style(20.0);
        let (w, h) = (200u32, 60u32);
        let mut buffer = vec![255u8; (3 * w * h) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
            draw(&area, "HxH", &st, (20, 20), (HPos::Left, VPos::Top), Direction::Right).unwrap();
        }
        let inked: Vec<(u32, u32)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| buffer[(3 * (y * w + x)) as usize] < 128)
            .collect();
        let (x_min, x_max) =
            (inked.iter().map(|p| p.0).min().unwrap(), inked.iter().map(|p| p.0).max().unwrap());
        let (y_min, y_max) =
            (inked.iter().map(|p| p.1).min().unwrap(), inked.iter().map(|p| p.1).max().unwrap());
        // Capitals from the anchor's top down by the cap height; the 'H' bearing is > 1 px.
        let m = metrics().unwrap();
        let cap = 20.0 * m.cap_height / m.height_units;
        assert!((20..=21).contains(&y_min), "top {y_min}");
        assert!((f64::from(y_max) - (20.0 + cap - 1.0)).abs() <= 1.0, "bottom {y_max}, cap height {cap}");
        assert!((21..=23).contains(&x_min), "left {x_min}");
        assert!(x_max <= 20 + width("HxH", &st), "right {x_max}");
    }
}
