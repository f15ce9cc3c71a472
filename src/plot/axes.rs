//! A panel's axes: a Cartesian chart framed in black, with nice ticks pointing out, uniform
//! tick labels, axis descriptions and a caption, laid out from the sizes of its texts so that
//! nothing overlaps. All text goes through [`super::text`].

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::output::{Area, drawing};
use super::text::{self, Direction};
use super::theme::Theme;
use super::ticks::Ticks;

/// A chart drawn into an in-memory image.
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What a panel's axes show.
#[derive(Clone, Debug)]
pub(crate) struct AxesSpec<'s> {
    /// Panel title (empty for none).
    pub caption: &'s str,
    /// Horizontal axis description, with units.
    pub x_label: &'s str,
    /// Vertical axis description, with units.
    pub y_label: &'s str,
    /// Displayed horizontal range (finite, increasing).
    pub x: [f64; 2],
    /// Displayed vertical range (finite, increasing).
    pub y: [f64; 2],
    /// Ticks at whole numbers only on the horizontal axis.
    pub x_integer: bool,
    /// Ticks at whole numbers only on the vertical axis.
    pub y_integer: bool,
    /// Horizontal ticks at these values with these labels (categories) instead of nice values.
    pub x_ticks: Option<&'s [(f64, String)]>,
    /// A light grid at the major ticks (no minor grid), under the data.
    pub grid: bool,
}

/// A rectangle of pixels (relative to a drawing area, or to the image where said): columns
/// `left..right`, rows `top..bottom`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    /// First column.
    pub left: i32,
    /// First row.
    pub top: i32,
    /// One past the last column.
    pub right: i32,
    /// One past the last row.
    pub bottom: i32,
}

impl PixelRect {
    /// Whether the two rectangles share at least one pixel.
    pub fn intersects(&self, other: &PixelRect) -> bool {
        self.left < other.right
            && other.left < self.right
            && self.top < other.bottom
            && other.top < self.bottom
    }

    /// Whether `other` lies wholly inside.
    pub fn contains_rect(&self, other: &PixelRect) -> bool {
        other.left >= self.left
            && other.right <= self.right
            && other.top >= self.top
            && other.bottom <= self.bottom
    }

    /// The rectangle moved by `(dx, dy)` pixels.
    pub fn shifted(&self, (dx, dy): (i32, i32)) -> PixelRect {
        PixelRect {
            left: self.left + dx,
            top: self.top + dy,
            right: self.right + dx,
            bottom: self.bottom + dy,
        }
    }
}

/// A panel's chart and where its plotting area is.
pub(crate) struct Axes<'a, 'b> {
    /// The chart, ticks and labels drawn, ready for data.
    pub chart: Chart<'a, 'b>,
    /// The plotting area relative to the panel's drawing area.
    pub plot: PixelRect,
    /// The plotting area in absolute image coordinates.
    pub plot_absolute: PixelRect,
    /// The first row below the horizontal axis description (relative to the panel's area),
    /// where a legend reserved with `bottom_margin` goes.
    pub below: i32,
}

/// Ticks for an axis `[lo, hi]` spanning `pixels`, as many as fit without their labels touching.
fn fitting_ticks(range: [f64; 2], pixels: u32, horizontal: bool, integer: bool, theme: &Theme) -> Ticks {
    let style = theme.tick();
    let spacing = if horizontal { theme.px(80.0) } else { theme.px(50.0) };
    let most = (pixels / spacing.max(1)).clamp(2, 8) as usize;
    let mut ticks = Ticks::nice(range[0], range[1], most, integer);
    for target in (2..=most).rev() {
        ticks = Ticks::nice(range[0], range[1], target, integer);
        let extent = if horizontal {
            text::max_width(&ticks.labels(), &style) + theme.px(14.0)
        } else {
            text::height(&style) + theme.px(10.0)
        };
        if extent as usize * ticks.values.len() <= pixels as usize {
            break;
        }
    }
    ticks
}

/// The lines of a panel title (one per `\n`, each fitted to `width` pixels: wrapped onto two
/// lines or set smaller, see [`text::fit`]) with their styles; none for an empty title.
pub(crate) fn caption_layout(caption: &str, width: u32, theme: &Theme) -> Vec<(String, TextStyle<'static>)> {
    if caption.is_empty() {
        return vec![];
    }
    let (style, min_size) = (theme.caption(), theme.tick().font.get_size());
    caption
        .split('\n')
        .flat_map(|part| {
            let fitted = text::fit(part, &style, width, 2, min_size);
            fitted.lines.into_iter().map(move |l| (l, fitted.style.clone()))
        })
        .collect()
}

/// Builds the axes of a panel on `area`, leaving `right_margin` pixels free on the right (for a
/// colour bar) and `bottom_margin` below the horizontal axis description (for a legend), and
/// draws the caption (one line per `\n`), ticks, tick labels, axis descriptions and, when asked,
/// a light grid at the major ticks.
pub(crate) fn build_axes<'a, 'b>(
    area: &'a Area<'b>,
    spec: &AxesSpec<'_>,
    theme: &Theme,
    right_margin: u32,
    bottom_margin: u32,
) -> Result<Axes<'a, 'b>, String> {
    let (width, height) = area.dim_in_pixel();
    let (tick_style, desc_style) = (theme.tick(), theme.axis_label());
    let (tick_len, gap, margin) = (theme.px(5.0), theme.px(5.0), theme.px(10.0));
    let (tick_h, desc_h) = (text::height(&tick_style), text::height(&desc_style));
    let caption_lines = caption_layout(spec.caption, width.saturating_sub(2 * margin), theme);
    let caption_h: u32 = caption_lines.iter().map(|(_, st)| text::height(st) + gap).sum::<u32>()
        + if caption_lines.is_empty() { 0 } else { gap };
    let desc_block = |label: &str| if label.is_empty() { 0 } else { 2 * gap + desc_h };

    // Vertical layout first: it fixes the plot height, which fixes the vertical ticks.
    let x_area = tick_len + gap + tick_h + desc_block(spec.x_label);
    let top = margin + caption_h;
    let bottom = margin + x_area + bottom_margin;
    let plot_h = height.saturating_sub(top + bottom).max(10);
    let y_ticks = fitting_ticks(spec.y, plot_h, false, spec.y_integer, theme);
    let y_labels = y_ticks.labels();
    let y_label_w = text::max_width(&y_labels, &tick_style);
    let y_area = tick_len + gap + y_label_w + desc_block(spec.y_label);
    let left = margin + y_area;
    let right = margin + right_margin;
    let plot_w = width.saturating_sub(left + right).max(10);
    let x_ticks: Vec<(f64, String)> = match spec.x_ticks {
        Some(given) => given.iter().filter(|(v, _)| *v >= spec.x[0] && *v <= spec.x[1]).cloned().collect(),
        None => {
            let ticks = fitting_ticks(spec.x, plot_w, true, spec.x_integer, theme);
            ticks.values.iter().copied().zip(ticks.labels()).collect()
        }
    };

    let chart = ChartBuilder::on(area)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_left(left)
        .margin_right(right)
        .build_cartesian_2d(spec.x[0]..spec.x[1], spec.y[0]..spec.y[1])
        .map_err(drawing)?;
    let (base_x, base_y) = area.get_base_pixel();
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let plot_absolute = PixelRect { left: xs.start, top: ys.start, right: xs.end, bottom: ys.end };
    let plot = PixelRect {
        left: xs.start - base_x,
        top: ys.start - base_y,
        right: xs.end - base_x,
        bottom: ys.end - base_y,
    };

    let x_at: Vec<i32> =
        x_ticks.iter().map(|(v, _)| chart.backend_coord(&(*v, spec.y[0])).0 - base_x).collect();
    let y_at: Vec<i32> =
        y_ticks.values.iter().map(|v| chart.backend_coord(&(spec.x[0], *v)).1 - base_y).collect();
    if spec.grid {
        draw_grid(area, &plot, &x_at, &y_at)?;
    }
    let tick_line = BLACK.stroke_width(theme.px(1.0));
    let (tick_len, gap) = (tick_len as i32, gap as i32);
    for ((_, label), &x) in x_ticks.iter().zip(&x_at) {
        area.draw(&PathElement::new(vec![(x, plot.bottom), (x, plot.bottom + tick_len)], tick_line))
            .map_err(drawing)?;
        let at = (x, plot.bottom + tick_len + gap);
        text::draw(area, label, &tick_style, at, (HPos::Center, VPos::Top), Direction::Right)?;
    }
    for (label, &y) in y_labels.iter().zip(&y_at) {
        area.draw(&PathElement::new(vec![(plot.left - tick_len, y), (plot.left - 1, y)], tick_line))
            .map_err(drawing)?;
        let at = (plot.left - tick_len - gap, y);
        text::draw(area, label, &tick_style, at, (HPos::Right, VPos::Center), Direction::Right)?;
    }
    let centre_x = (plot.left + plot.right) / 2;
    let centre_y = (plot.top + plot.bottom) / 2;
    let min_size = theme.tick().font.get_size().min(desc_style.font.get_size());
    if !spec.x_label.is_empty() {
        let fitted = text::fit(spec.x_label, &desc_style, plot_w, 1, min_size);
        let at = (centre_x, plot.bottom + tick_len + gap + tick_h as i32 + 2 * gap);
        text::draw(area, spec.x_label, &fitted.style, at, (HPos::Center, VPos::Top), Direction::Right)?;
    }
    if !spec.y_label.is_empty() {
        let fitted = text::fit(spec.y_label, &desc_style, plot_h, 1, min_size);
        let at = (margin as i32, centre_y);
        text::draw(area, spec.y_label, &fitted.style, at, (HPos::Center, VPos::Top), Direction::Up)?;
    }
    let mut y = margin as i32;
    for (line, style) in &caption_lines {
        let x =
            text::centre_within(centre_x, text::width(line, style), (margin as i32, (width - margin) as i32));
        text::draw(area, line, style, (x, y), (HPos::Center, VPos::Top), Direction::Right)?;
        y += (text::height(style) + gap as u32) as i32;
    }
    let below = plot.bottom + x_area as i32 + gap;
    Ok(Axes { chart, plot, plot_absolute, below })
}

/// Draws a light grid over the plotting area `plot` at the tick columns `xs` and rows `ys`.
fn draw_grid(area: &Area<'_>, plot: &PixelRect, xs: &[i32], ys: &[i32]) -> Result<(), String> {
    let grid = RGBColor(225, 225, 225).stroke_width(1);
    for &x in xs {
        area.draw(&PathElement::new(vec![(x, plot.top), (x, plot.bottom - 1)], grid)).map_err(drawing)?;
    }
    for &y in ys {
        area.draw(&PathElement::new(vec![(plot.left, y), (plot.right - 1, y)], grid)).map_err(drawing)?;
    }
    Ok(())
}

/// Draws the black frame around the plotting area (after the data, so it stays on top).
pub(crate) fn draw_frame(area: &Area<'_>, plot: &PixelRect, theme: &Theme) -> Result<(), String> {
    let corners = [(plot.left, plot.top), (plot.right - 1, plot.bottom - 1)];
    area.draw(&Rectangle::new(corners, BLACK.stroke_width(theme.px(1.0)))).map_err(drawing)
}
