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

/// A line of text fitted to a width: the lines to draw, top to bottom, and their common style.
#[derive(Clone)]
pub(crate) struct Fitted {
    /// The lines (one, or the text wrapped at spaces).
    pub lines: Vec<String>,
    /// The style, the given one or a smaller size of it.
    pub style: TextStyle<'static>,
}

/// `style` at another size (rounded to an even number of pixels, as the theme's sizes).
fn resized(style: &TextStyle<'static>, size: f64) -> TextStyle<'static> {
    let size = 2.0 * (0.5 * size).round();
    TextStyle { font: style.font.resize(size), ..style.clone() }
}

/// The best break of `text` into two lines no wider than `max_width`: the break at a space
/// that makes the wider line narrowest, preferring a break after a comma, a semicolon or a
/// colon, or before an arrow, when one fits; `None` when no break fits.
fn two_lines(text: &str, style: &TextStyle<'_>, max_width: u32) -> Option<Vec<String>> {
    let mut best: Option<(bool, u32, usize)> = None;
    for (at, _) in text.match_indices(' ') {
        let (a, b) = (text[..at].trim_end(), text[at..].trim_start());
        if a.is_empty() || b.is_empty() {
            continue;
        }
        let widest = width(a, style).max(width(b, style));
        if widest > max_width {
            continue;
        }
        let plain = !(a.ends_with([',', ';', ':']) || b.starts_with('→'));
        if best.is_none_or(|(p, w, _)| (plain, widest) < (p, w)) {
            best = Some((plain, widest, at));
        }
    }
    best.map(|(_, _, at)| vec![text[..at].trim_end().to_string(), text[at..].trim_start().to_string()])
}

/// Greedy wrap of `text` into lines no wider than `max_width`: at the spaces after commas and
/// semicolons where it can, else at any space, a word wider than that split between characters.
fn wrap(text: &str, style: &TextStyle<'_>, max_width: u32) -> Vec<String> {
    let mut chunks: Vec<String> = vec![];
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        match chunks.last_mut() {
            Some(last) if !last.ends_with([',', ';']) => {
                last.push(' ');
                last.push_str(word);
            }
            _ => chunks.push(word.to_string()),
        }
    }
    let words = |chunk: &str| -> Vec<String> {
        if width(chunk, style) <= max_width {
            vec![chunk.to_string()]
        } else {
            chunk.split(' ').map(str::to_string).collect()
        }
    };
    let mut lines: Vec<String> = vec![];
    let mut current = String::new();
    for piece in chunks.iter().flat_map(|c| words(c)) {
        let joined = if current.is_empty() { piece.clone() } else { format!("{current} {piece}") };
        if width(&joined, style) <= max_width {
            current = joined;
            continue;
        }
        if !current.is_empty() {
            lines.push(std::mem::take(&mut current));
        }
        for c in piece.chars() {
            current.push(c);
            if width(&current, style) > max_width && current.chars().count() > 1 {
                current.pop();
                lines.push(std::mem::replace(&mut current, c.to_string()));
            }
        }
    }
    if !current.is_empty() || lines.is_empty() {
        lines.push(current);
    }
    lines
}

/// Fits one line of text into `max_width` pixels, measured with the font metrics: the text as
/// it is when it fits; else wrapped at a space onto two lines; else the font shrunk by steps of
/// 2 px down to `min_size` until it fits on one line, or on two when `max_lines` >= 2; at the
/// smallest size it is wrapped onto as many lines as it takes (at most `max_lines` unless a
/// line cannot be made to fit otherwise).
pub(crate) fn fit(
    text: &str,
    style: &TextStyle<'static>,
    max_width: u32,
    max_lines: usize,
    min_size: f64,
) -> Fitted {
    let base = style.font.get_size();
    let mut size = base;
    loop {
        let st = if size == base { style.clone() } else { resized(style, size) };
        if width(text, &st) <= max_width {
            return Fitted { lines: vec![text.to_string()], style: st };
        }
        if max_lines >= 2
            && let Some(lines) = two_lines(text, &st, max_width)
        {
            return Fitted { lines, style: st };
        }
        if size - 2.0 < min_size {
            let lines = if max_lines >= 2 { wrap(text, &st, max_width) } else { vec![text.to_string()] };
            return Fitted { lines, style: st };
        }
        size -= 2.0;
    }
}

/// The centre column of a line `text_width` pixels wide, as close to `centre` as keeps the line
/// inside the columns `bounds` (the middle of them when it is wider).
pub(crate) fn centre_within(centre: i32, text_width: u32, bounds: (i32, i32)) -> i32 {
    let half = (text_width / 2) as i32;
    let (lo, hi) = (bounds.0 + half, bounds.1 - (text_width as i32 - half));
    if lo > hi { (bounds.0 + bounds.1) / 2 } else { centre.clamp(lo, hi) }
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
    fn long_lines_wrap_onto_two_lines_then_shrink_and_short_ones_stay() {
        let st = style(16.0);
        let short = fit("κ = 100", &st, 300, 2, 8.0);
        assert_eq!((short.lines.len(), short.style.font.get_size()), (1, 16.0));
        let text = "object (1, 0, 0, 0, -0.081, 0.001, 0.071) → goal (0, 0, 0, 1, -0.081, 0.001, 0.071)";
        let two = fit(text, &st, width(text, &st) * 6 / 10, 2, 8.0);
        assert_eq!(two.lines.len(), 2, "{:?}", two.lines);
        assert!(two.lines[1].starts_with('→'), "broken before the arrow: {:?}", two.lines);
        assert_eq!(two.style.font.get_size(), 16.0);
        let narrow = width(text, &st) / 3;
        let small = fit(text, &st, narrow, 2, 8.0);
        assert!(small.style.font.get_size() < 16.0 && small.lines.len() <= 2);
        for line in &small.lines {
            assert!(width(line, &small.style) <= narrow, "{line}");
        }
        // One line only: set smaller, never wrapped.
        let one = fit(text, &st, narrow * 2, 1, 8.0);
        assert_eq!(one.lines.len(), 1);
        assert!(width(text, &one.style) <= narrow * 2);
        // At the smallest size, as many lines as it takes, each within the width.
        let many = fit(text, &st, 60, 2, 12.0);
        assert!(
            many.lines.len() > 2 && many.lines.iter().all(|l| width(l, &many.style) <= 60),
            "{:?}",
            many.lines
        );
        assert_eq!(many.lines.join(" ").replace("  ", " "), text);
        assert_eq!(centre_within(10, 40, (0, 100)), 20);
        assert_eq!(centre_within(90, 40, (0, 100)), 80);
        assert_eq!(centre_within(50, 400, (0, 100)), 50);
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
