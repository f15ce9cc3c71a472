//! Things drawn over a panel's data: outlines, markers, the legend box, and the clipping of
//! polylines to the plotting area.

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{Chart, PixelRect};
use super::output::{Area, drawing};
use super::text::{self, Direction};
use super::theme::{Theme, rgb};
use super::types::Outline;

/// A rectangle `[x_min, x_max] x [y_min, y_max]` in plot coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Bounds {
    /// Horizontal range.
    pub x: [f64; 2],
    /// Vertical range.
    pub y: [f64; 2],
}

impl Bounds {
    /// Whether `p` lies inside (boundary included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x[0] && p[0] <= self.x[1] && p[1] >= self.y[0] && p[1] <= self.y[1]
    }

    /// The part of segment `a`-`b` inside the bounds (Liang-Barsky), if any.
    pub fn clip_segment(&self, a: [f64; 2], b: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
        let d = [b[0] - a[0], b[1] - a[1]];
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-d[0], a[0] - self.x[0]),
            (d[0], self.x[1] - a[0]),
            (-d[1], a[1] - self.y[0]),
            (d[1], self.y[1] - a[1]),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
                if t0 > t1 {
                    return None;
                }
            }
        }
        let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
        Some((at(t0), at(t1)))
    }

    /// The pieces of a polyline inside the bounds; non-finite vertices split it too.
    pub fn clip_polyline(&self, points: &[[f64; 2]]) -> Vec<Vec<(f64, f64)>> {
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut current: Vec<(f64, f64)> = Vec::new();
        let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
        for pair in points.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let clipped = if finite(&a) && finite(&b) { self.clip_segment(a, b) } else { None };
            match clipped {
                Some((p, q)) => {
                    let (p, q) = ((p[0], p[1]), (q[0], q[1]));
                    if current.last() != Some(&p) {
                        if current.len() > 1 {
                            pieces.push(std::mem::take(&mut current));
                        }
                        current.clear();
                        current.push(p);
                    }
                    current.push(q);
                }
                None => {
                    if current.len() > 1 {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.clear();
                }
            }
        }
        if current.len() > 1 {
            pieces.push(current);
        }
        pieces
    }
}

/// The symbol of a legend entry.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Mark {
    /// A short line.
    Line {
        /// Colour.
        color: RGBColor,
        /// Width (pixels).
        width: u32,
        /// Dashed instead of solid.
        dashed: bool,
    },
    /// A filled dot.
    Dot(RGBColor),
    /// A filled square with a rim, for histogram bars.
    Patch(RGBColor),
    /// An opaque square with a grey rim, for heat-map cells (e.g. masked ones).
    Cell(RGBColor),
}

/// One line of a legend.
#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    /// Text.
    pub label: String,
    /// Symbol.
    pub mark: Mark,
}

/// The legend entries of the labelled outlines, one per distinct label (an object made of
/// several shapes is listed once).
pub(crate) fn outline_entries(outlines: &[Outline], theme: &Theme) -> Vec<LegendEntry> {
    let mut legend: Vec<LegendEntry> = vec![];
    for outline in outlines {
        if let Some(label) = &outline.label
            && !legend.iter().any(|e| &e.label == label)
        {
            let mark = Mark::Line { color: rgb(outline.color), width: theme.px(2.0), dashed: outline.dashed };
            legend.push(LegendEntry { label: label.clone(), mark });
        }
    }
    legend
}

/// Draws outlines clipped to `bounds`.
pub(crate) fn draw_outlines(
    chart: &mut Chart<'_, '_>,
    outlines: &[Outline],
    bounds: Bounds,
    theme: &Theme,
) -> Result<(), String> {
    let dash = f64::from(theme.px(8.0));
    let space = f64::from(theme.px(5.0));
    let width = theme.px(2.0);
    for outline in outlines {
        let style = rgb(outline.color).stroke_width(width);
        for piece in bounds.clip_polyline(&outline.path()) {
            if outline.dashed {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(piece, dash, space, style)))
                    .map_err(drawing)?;
            } else {
                chart.draw_series(std::iter::once(PathElement::new(piece, style))).map_err(drawing)?;
            }
        }
    }
    Ok(())
}

/// The smallest bounds holding `bounds` and every finite outline vertex.
pub(crate) fn cover_outlines(bounds: Bounds, outlines: &[Outline]) -> Bounds {
    let mut b = bounds;
    for p in outlines.iter().flat_map(|o| &o.points).filter(|p| p[0].is_finite() && p[1].is_finite()) {
        b.x = [b.x[0].min(p[0]), b.x[1].max(p[0])];
        b.y = [b.y[0].min(p[1]), b.y[1].max(p[1])];
    }
    b
}

/// Draws markers (filled circles with a black rim) at the points inside `bounds`.
pub(crate) fn draw_markers(
    chart: &mut Chart<'_, '_>,
    markers: &[([f64; 2], [u8; 3])],
    bounds: Bounds,
    theme: &Theme,
) -> Result<(), String> {
    let radius = theme.ipx(5.0);
    let visible: Vec<_> = markers.iter().filter(|(p, _)| bounds.contains(*p)).collect();
    chart
        .draw_series(visible.iter().map(|(p, c)| Circle::new((p[0], p[1]), radius, rgb(*c).filled())))
        .map_err(drawing)?;
    chart
        .draw_series(visible.iter().map(|(p, _)| Circle::new((p[0], p[1]), radius, BLACK.stroke_width(1))))
        .map_err(drawing)?;
    Ok(())
}

/// Where the entries of a legend go: rows of entry indices and the pixel size of the block.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LegendBlock {
    /// Entry indices per row, left to right.
    rows: Vec<Vec<usize>>,
    /// Width of each entry (mark and text, pixels).
    widths: Vec<i32>,
    /// Width of the widest row (pixels).
    pub width: i32,
    /// Height of the whole block (pixels), 0 without entries.
    pub height: i32,
}

/// Lays out legend entries in rows no wider than `max_width` pixels (at least one entry a row).
pub(crate) fn legend_block(entries: &[LegendEntry], max_width: i32, theme: &Theme) -> LegendBlock {
    let style = theme.tick();
    let (pad, mark_w, column_gap) = (theme.ipx(6.0), theme.ipx(24.0), theme.ipx(14.0));
    let row_h = text::height(&style) as i32 + theme.ipx(6.0);
    let widths: Vec<i32> =
        entries.iter().map(|e| mark_w + pad + text::width(&e.label, &style) as i32).collect();
    let mut rows: Vec<Vec<usize>> = vec![];
    let mut used = 0;
    for (i, &w) in widths.iter().enumerate() {
        match rows.last_mut() {
            Some(row) if used + column_gap + w <= max_width - 2 * pad => {
                row.push(i);
                used += column_gap + w;
            }
            _ => {
                rows.push(vec![i]);
                used = w;
            }
        }
    }
    let row_width = |row: &Vec<usize>| {
        row.iter().map(|&i| widths[i]).sum::<i32>() + column_gap * (row.len() as i32 - 1) + 2 * pad
    };
    let width = rows.iter().map(row_width).max().unwrap_or(0);
    let height = if rows.is_empty() { 0 } else { 2 * pad + row_h * rows.len() as i32 - theme.ipx(6.0) };
    LegendBlock { rows, widths, width, height }
}

/// Draws a legend block with its top edge at row `top`, centred on column `centre` and kept
/// inside the area's width; returns where it landed (relative to `area`), `None` without entries.
pub(crate) fn draw_legend_block(
    area: &Area<'_>,
    entries: &[LegendEntry],
    block: &LegendBlock,
    centre: i32,
    top: i32,
    theme: &Theme,
) -> Result<Option<PixelRect>, String> {
    if block.rows.is_empty() {
        return Ok(None);
    }
    let style = theme.tick();
    let (pad, mark_w, column_gap) = (theme.ipx(6.0), theme.ipx(24.0), theme.ipx(14.0));
    let row_h = text::height(&style) as i32 + theme.ipx(6.0);
    let area_w = area.dim_in_pixel().0 as i32;
    let x0 = (centre - block.width / 2).clamp(0, (area_w - block.width).max(0));
    let rect = PixelRect { left: x0, top, right: x0 + block.width, bottom: top + block.height };
    area.draw(&Rectangle::new(
        [(rect.left, rect.top), (rect.right - 1, rect.bottom - 1)],
        RGBColor(110, 110, 110).stroke_width(1),
    ))
    .map_err(drawing)?;
    for (r, row) in block.rows.iter().enumerate() {
        let y = top + pad + row_h * r as i32 + (row_h - theme.ipx(6.0)) / 2;
        let mut x = x0 + pad;
        for &i in row {
            let entry = &entries[i];
            let (m0, m1) = (x, x + mark_w);
            draw_mark(area, entry.mark, (m0, m1), y, theme)?;
            text::draw(
                area,
                &entry.label,
                &style,
                (m1 + pad, y),
                (HPos::Left, VPos::Center),
                Direction::Right,
            )?;
            x += block.widths[i] + column_gap;
        }
    }
    Ok(Some(rect))
}

/// Draws the symbol of a legend entry between columns `m0` and `m1`, centred on row `y`.
fn draw_mark(area: &Area<'_>, mark: Mark, (m0, m1): (i32, i32), y: i32, theme: &Theme) -> Result<(), String> {
    match mark {
        Mark::Line { color, width, dashed } => {
            let style = color.stroke_width(width);
            if dashed {
                let dash = ((m1 - m0) / 4).max(2);
                area.draw(&DashedPathElement::new(vec![(m0, y), (m1, y)], dash, dash / 2 + 1, style))
                    .map_err(drawing)?;
            } else {
                area.draw(&PathElement::new(vec![(m0, y), (m1, y)], style)).map_err(drawing)?;
            }
        }
        Mark::Dot(color) => {
            area.draw(&Circle::new(((m0 + m1) / 2, y), theme.ipx(4.0), color.filled())).map_err(drawing)?;
        }
        Mark::Patch(color) => {
            let half = theme.ipx(6.0);
            let corners = [((m0 + m1) / 2 - 2 * half, y - half), ((m0 + m1) / 2 + 2 * half, y + half)];
            area.draw(&Rectangle::new(corners, color.mix(0.45).filled())).map_err(drawing)?;
            area.draw(&Rectangle::new(corners, color.stroke_width(1))).map_err(drawing)?;
        }
        Mark::Cell(color) => {
            let half = theme.ipx(6.0);
            let corners = [((m0 + m1) / 2 - 2 * half, y - half), ((m0 + m1) / 2 + 2 * half, y + half)];
            area.draw(&Rectangle::new(corners, color.filled())).map_err(drawing)?;
            area.draw(&Rectangle::new(corners, RGBColor(110, 110, 110).stroke_width(1))).map_err(drawing)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: Bounds = Bounds { x: [0.0, 1.0], y: [0.0, 1.0] };

    #[test]
    fn segments_are_clipped_to_the_bounds() {
        assert_eq!(UNIT.clip_segment([-1.0, 0.5], [2.0, 0.5]), Some(([0.0, 0.5], [1.0, 0.5])));
        assert_eq!(UNIT.clip_segment([0.2, 0.2], [0.4, 0.6]), Some(([0.2, 0.2], [0.4, 0.6])));
        assert_eq!(UNIT.clip_segment([-1.0, 2.0], [2.0, 2.0]), None);
    }

    #[test]
    fn polylines_split_where_they_leave_or_hit_nan() {
        let pieces = UNIT.clip_polyline(&[
            [0.5, 0.5],
            [0.5, 2.0],
            [0.7, 2.0],
            [0.7, 0.5],
            [f64::NAN, 0.0],
            [0.1, 0.1],
        ]);
        assert_eq!(pieces, vec![vec![(0.5, 0.5), (0.5, 1.0)], vec![(0.7, 1.0), (0.7, 0.5)]]);
    }

    #[test]
    fn closed_outlines_repeat_their_first_vertex() {
        let square = Outline {
            points: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            closed: true,
            color: [0, 0, 0],
            dashed: false,
            label: None,
        };
        assert_eq!(square.path().len(), 5);
        assert_eq!(square.path()[4], [0.0, 0.0]);
    }
}
