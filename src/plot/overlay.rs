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
}

/// One line of a legend.
#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    /// Text.
    pub label: String,
    /// Symbol.
    pub mark: Mark,
}

/// Draws outlines clipped to `bounds`; returns the legend entries of the labelled ones.
pub(crate) fn draw_outlines(
    chart: &mut Chart<'_, '_>,
    outlines: &[Outline],
    bounds: Bounds,
    theme: &Theme,
) -> Result<Vec<LegendEntry>, String> {
    let dash = f64::from(theme.px(8.0));
    let space = f64::from(theme.px(5.0));
    let width = theme.px(2.0);
    let mut legend = vec![];
    for outline in outlines {
        let color = rgb(outline.color);
        let style = color.stroke_width(width);
        for piece in bounds.clip_polyline(&outline.path()) {
            if outline.dashed {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(piece, dash, space, style)))
                    .map_err(drawing)?;
            } else {
                chart.draw_series(std::iter::once(PathElement::new(piece, style))).map_err(drawing)?;
            }
        }
        if let Some(label) = &outline.label {
            legend.push(LegendEntry {
                label: label.clone(),
                mark: Mark::Line { color, width, dashed: outline.dashed },
            });
        }
    }
    Ok(legend)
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

/// Draws a legend box in the upper-right corner of the plotting area `plot` (pixels relative to
/// `area`); nothing without entries.
pub(crate) fn draw_legend(
    area: &Area<'_>,
    plot: &PixelRect,
    entries: &[LegendEntry],
    theme: &Theme,
) -> Result<(), String> {
    if entries.is_empty() {
        return Ok(());
    }
    let style = theme.tick();
    let (inset, pad, mark_w) = (theme.ipx(8.0), theme.ipx(6.0), theme.ipx(24.0));
    let row_h = text::height(&style) as i32 + theme.ipx(6.0);
    let labels: Vec<String> = entries.iter().map(|e| e.label.clone()).collect();
    let text_w = text::max_width(&labels, &style) as i32;
    let (x1, y0) = (plot.right - 1 - inset, plot.top + inset);
    let x0 = (x1 - (3 * pad + mark_w + text_w)).max(plot.left + 1);
    let y1 = y0 + 2 * pad + row_h * entries.len() as i32 - theme.ipx(6.0);
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], WHITE.mix(0.85).filled())).map_err(drawing)?;
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], RGBColor(110, 110, 110).stroke_width(1)))
        .map_err(drawing)?;
    for (i, entry) in entries.iter().enumerate() {
        let y = y0 + pad + row_h * i as i32 + (row_h - theme.ipx(6.0)) / 2;
        let (m0, m1) = (x0 + pad, x0 + pad + mark_w);
        match entry.mark {
            Mark::Line { color, width, dashed } => {
                let style = color.stroke_width(width);
                if dashed {
                    let dash = (mark_w / 4).max(2);
                    area.draw(&DashedPathElement::new(vec![(m0, y), (m1, y)], dash, dash / 2 + 1, style))
                        .map_err(drawing)?;
                } else {
                    area.draw(&PathElement::new(vec![(m0, y), (m1, y)], style)).map_err(drawing)?;
                }
            }
            Mark::Dot(color) => {
                area.draw(&Circle::new(((m0 + m1) / 2, y), theme.ipx(4.0), color.filled()))
                    .map_err(drawing)?;
            }
            Mark::Patch(color) => {
                let half = theme.ipx(6.0);
                let corners = [((m0 + m1) / 2 - 2 * half, y - half), ((m0 + m1) / 2 + 2 * half, y + half)];
                area.draw(&Rectangle::new(corners, color.mix(0.45).filled())).map_err(drawing)?;
                area.draw(&Rectangle::new(corners, color.stroke_width(1))).map_err(drawing)?;
            }
        }
        text::draw(area, &entry.label, &style, (m1 + pad, y), (HPos::Left, VPos::Center), Direction::Right)?;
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
