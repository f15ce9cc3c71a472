//! Line charts in the look of the landscape and sampler figures (the embedded font laid out
//! with its metrics, black frame, ticks pointing out, a light grid at the major ticks only, the
//! legend below the axes): the experiment's curves and metrics and the refinement's
//! before/after figure.

use std::path::Path;

use plotters::prelude::*;

use super::axes::{AxesSpec, build_axes, draw_frame};
use super::output::{Area, draw_to_buffer, drawing, write_png};
use super::overlay::{Bounds, LegendEntry, Mark, draw_legend_block, legend_block};
use super::theme::Theme;

/// Registers the embedded font as plotters' `sans-serif` (once per process).
pub fn register_font() -> Result<(), String> {
    super::font::ensure_registered()
}

/// Line colours (matplotlib's tab10).
pub const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// One curve of a [`Panel`]: `(x, y)` points, a legend label, a colour index into [`COLORS`]
/// and whether it is drawn faint (thin and light: a "before" curve) or solid.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// Colour index.
    pub color: usize,
    /// Faint (thin and light: a "before" curve) rather than solid.
    pub faint: bool,
}

/// A chart: title, axis labels, curves.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// Curves.
    pub curves: Vec<Curve>,
    /// Shaded vertical spans behind the curves (none: an empty list).
    pub spans: Vec<Span>,
}

/// A shaded vertical span of a chart, behind its curves: a stretch of the horizontal axis
/// marked over the whole height (the refinement figure's regrasps and transition motions).
/// Spans with the same label share one legend entry.
#[derive(Clone, Debug)]
pub struct Span {
    /// Left end, in the horizontal axis' unit.
    pub x0: f64,
    /// Right end, in the horizontal axis' unit.
    pub x1: f64,
    /// Colour (red, green, blue).
    pub color: (u8, u8, u8),
    /// Opacity of the fill, in (0, 1].
    pub opacity: f64,
    /// Legend label (empty: no legend entry).
    pub label: String,
}

impl Span {
    /// The fill colour as drawn over white (also the legend's patch).
    fn fill(&self) -> RGBColor {
        let (r, g, b) = self.color;
        let over_white = |v: u8| (f64::from(v) * self.opacity + 255.0 * (1.0 - self.opacity)).round() as u8;
        RGBColor(over_white(r), over_white(g), over_white(b))
    }
}

/// A filled band between two curves (e.g. one standard deviation around a mean), drawn light
/// under the curves.
#[derive(Clone, Debug)]
pub struct Band {
    /// Upper edge, by increasing x.
    pub upper: Vec<(f64, f64)>,
    /// Lower edge, by increasing x.
    pub lower: Vec<(f64, f64)>,
    /// Colour index into [`COLORS`].
    pub color: usize,
}

/// A marked point with an optional vertical bar (e.g. a median and its interquartile range).
#[derive(Clone, Debug)]
pub struct Point {
    /// Position.
    pub at: (f64, f64),
    /// The bar's low and high ends, if any.
    pub bar: Option<[f64; 2]>,
    /// Colour index into [`COLORS`].
    pub color: usize,
    /// Legend label (one entry per distinct label; empty: none).
    pub label: String,
}

/// A line chart with everything a [`Panel`] has and more: bands, points with bars, fixed
/// ranges, category labels on the horizontal axis.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    /// Title (one line per `\n`; long lines are wrapped or set smaller to fit).
    pub title: String,
    /// Horizontal axis description, with units.
    pub x_label: String,
    /// Vertical axis description, with units.
    pub y_label: String,
    /// Curves, drawn over the bands.
    pub curves: Vec<Curve>,
    /// Bands, drawn over the spans.
    pub bands: Vec<Band>,
    /// Vertical spans, drawn first.
    pub spans: Vec<Span>,
    /// Points, drawn last.
    pub points: Vec<Point>,
    /// Horizontal range; `None`: the data's.
    pub x_range: Option<[f64; 2]>,
    /// Vertical range; `None`: the data's, padded by 5 %.
    pub y_range: Option<[f64; 2]>,
    /// Labels of the horizontal positions 0, 1, ... (categories) instead of numeric ticks.
    pub x_categories: Vec<String>,
    /// Numeric horizontal ticks at whole numbers only (iterations).
    pub x_integer: bool,
}

impl From<&Panel> for Chart {
    fn from(p: &Panel) -> Chart {
        Chart {
            title: p.title.clone(),
            x_label: p.x_label.clone(),
            y_label: p.y_label.clone(),
            curves: p.curves.clone(),
            spans: p.spans.clone(),
            ..Chart::default()
        }
    }
}

impl Chart {
    /// The displayed ranges: the given ones, else the finite data's (y padded by 5 %).
    fn ranges(&self) -> ([f64; 2], [f64; 2]) {
        let curves = self.curves.iter().flat_map(|c| c.points.iter().copied());
        let bands = self.bands.iter().flat_map(|b| b.upper.iter().chain(&b.lower).copied());
        let bars = self.points.iter().flat_map(|p| {
            let ends = p.bar.map(|[lo, hi]| [(p.at.0, lo), (p.at.0, hi)]);
            std::iter::once(p.at).chain(ends.into_iter().flatten())
        });
        let (mut x0, mut x1, mut y0, mut y1) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (x, y) in curves.chain(bands).chain(bars).filter(|(x, y)| x.is_finite() && y.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        let x = self.x_range.unwrap_or([x0, x1.max(x0 + 1e-9)]);
        let y = self.y_range.unwrap_or([y0 - pad, y1 + pad]);
        (x, [y[0], y[1].max(y[0] + 1e-9)])
    }

    /// The legend: the labelled curves, then one entry per distinct point label.
    fn legend(&self, theme: &Theme) -> Vec<LegendEntry> {
        let mut legend: Vec<LegendEntry> = vec![];
        for c in self.curves.iter().filter(|c| !c.label.is_empty()) {
            let (color, width) = curve_style(c, theme);
            legend.push(LegendEntry {
                label: c.label.clone(),
                mark: Mark::Line { color, width, dashed: false },
            });
        }
        for s in &self.spans {
            if !s.label.is_empty() && !legend.iter().any(|e| e.label == s.label) {
                legend.push(LegendEntry { label: s.label.clone(), mark: Mark::Cell(s.fill()) });
            }
        }
        for p in &self.points {
            if !p.label.is_empty() && !legend.iter().any(|e| e.label == p.label) {
                legend.push(LegendEntry { label: p.label.clone(), mark: Mark::Dot(color(p.color)) });
            }
        }
        legend
    }
}

/// Colour `k` of [`COLORS`], cycled.
fn color(k: usize) -> RGBColor {
    COLORS[k % COLORS.len()]
}

/// Colour and width of a curve: faint ones light and thin.
fn curve_style(c: &Curve, theme: &Theme) -> (RGBColor, u32) {
    let base = color(c.color);
    if c.faint {
        let light = |v: u8| (f64::from(v) * 0.45 + 255.0 * 0.55).round() as u8;
        (RGBColor(light(base.0), light(base.1), light(base.2)), 1)
    } else {
        (base, theme.px(2.0))
    }
}

/// Draws one chart filling `area`.
fn draw_chart(area: &Area<'_>, c: &Chart) -> Result<(), String> {
    let (width, height) = area.dim_in_pixel();
    let theme = Theme::for_panel(width, height);
    let legend = c.legend(&theme);
    let block = legend_block(&legend, width as i32, &theme);
    let (x, y) = c.ranges();
    let categories: Vec<(f64, String)> =
        c.x_categories.iter().enumerate().map(|(i, l)| (i as f64, l.clone())).collect();
    let spec = AxesSpec {
        caption: &c.title,
        x_label: &c.x_label,
        y_label: &c.y_label,
        x,
        y,
        x_integer: c.x_integer,
        y_integer: false,
        x_ticks: if categories.is_empty() { None } else { Some(&categories) },
        grid: true,
    };
    let axes = build_axes(area, &spec, &theme, 0, block.height as u32)?;
    let (mut chart, plot) = (axes.chart, axes.plot);
    let bounds = Bounds { x, y };
    for s in &c.spans {
        let (x0, x1) = (s.x0.max(x[0]), s.x1.min(x[1]));
        if x0 < x1 {
            let rect = Rectangle::new([(x0, y[0]), (x1, y[1])], s.fill().filled());
            chart.draw_series(std::iter::once(rect)).map_err(drawing)?;
        }
    }
    for b in &c.bands {
        let base = color(b.color);
        let polygon: Vec<(f64, f64)> = b.upper.iter().chain(b.lower.iter().rev()).copied().collect();
        chart.draw_series(std::iter::once(Polygon::new(polygon, base.mix(0.18)))).map_err(drawing)?;
    }
    for curve in &c.curves {
        let (color, width) = curve_style(curve, &theme);
        let points: Vec<[f64; 2]> = curve.points.iter().map(|&(x, y)| [x, y]).collect();
        let pieces = bounds.clip_polyline(&points);
        chart
            .draw_series(pieces.into_iter().map(|piece| PathElement::new(piece, color.stroke_width(width))))
            .map_err(drawing)?;
    }
    let radius = theme.ipx(5.0);
    for p in &c.points {
        let style = color(p.color);
        if let Some([lo, hi]) = p.bar {
            let bar = vec![(p.at.0, lo), (p.at.0, hi)];
            chart
                .draw_series(std::iter::once(PathElement::new(bar, style.stroke_width(theme.px(2.0)))))
                .map_err(drawing)?;
        }
        chart.draw_series(std::iter::once(Circle::new(p.at, radius, style.filled()))).map_err(drawing)?;
    }
    draw_frame(area, &plot, &theme)?;
    draw_legend_block(area, &legend, &block, (plot.left + plot.right) / 2, axes.below, &theme)?;
    Ok(())
}

/// Draws `charts` stacked vertically into the PNG `path`, `width` x `height_each` pixels each.
pub fn render_charts(path: &Path, charts: &[Chart], width: u32, height_each: u32) -> Result<(), String> {
    let size = (width, height_each * charts.len().max(1) as u32);
    let err = |e: super::types::PlotError| e.to_string();
    let buffer = draw_to_buffer(path, size, |root| {
        root.fill(&WHITE).map_err(drawing)?;
        for (area, c) in root.split_evenly((charts.len().max(1), 1)).iter().zip(charts) {
            draw_chart(area, c)?;
        }
        Ok(())
    })
    .map_err(err)?;
    write_png(path, size, &buffer).map_err(err)
}

/// Draws `panels` stacked vertically into the PNG `path`, `width` x `height_each` pixels each.
pub fn render_panels(path: &Path, panels: &[Panel], width: u32, height_each: u32) -> Result<(), String> {
    let charts: Vec<Chart> = panels.iter().map(Chart::from).collect();
    render_charts(path, &charts, width, height_each)
}
