//! The sampler figure (the report's Fig. 6 and Figs. 7-9, 13-16): gradient-descent trajectories
//! of the sampled robot positions, the histogram of initial and final costs, and the cost of
//! every sample against the iteration.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{AxesSpec, build_axes, draw_frame};
use super::heatmap::check_range;
use super::output::{Area, MEMORY, check_size, draw_to_buffer, drawing, write_png};
use super::overlay::{Bounds, LegendEntry, Mark, draw_legend, draw_outlines};
use super::text::{self, Direction};
use super::theme::{Theme, rgb};
use super::types::{Outline, PlotError};

/// Smallest image of a sampler figure (pixels).
const MIN_SIZE: (u32, u32) = (600, 200);

/// Colour of the initial costs (histogram) and of the first iteration (trajectories).
const INITIAL: [u8; 3] = [204, 0, 0];
/// Colour of the final costs (histogram) and of the last iteration (trajectories).
const FINAL: [u8; 3] = [0, 170, 0];
/// Colour of the cost curves of the samples that are not highlighted.
const OTHER: [u8; 3] = [190, 190, 190];
/// Colours of the highlighted samples, in order (cycled): neither red, green nor grey.
const HIGHLIGHT: [[u8; 3]; 6] =
    [[31, 119, 180], [255, 127, 14], [148, 103, 189], [23, 190, 207], [227, 119, 194], [140, 86, 75]];

/// Gradient descent of a batch of samples, as drawn in the report's Fig. 6.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerFigure {
    /// Figure title above the three panels, e.g. "x_g = [2, 0, 0], σ_u = 0.1, h = 0.01".
    pub title: String,
    /// Horizontal axis description of the trajectory panel with units, e.g. "pusher x (m)".
    pub x_label: String,
    /// Vertical axis description of the trajectory panel with units, e.g. "pusher y (m)".
    pub y_label: String,
    /// Horizontal range of the trajectory panel (plot units); finite, increasing.
    pub x_range: [f64; 2],
    /// Vertical range of the trajectory panel (plot units); finite, increasing.
    pub y_range: [f64; 2],
    /// Per sample, its position at every iteration (plot coordinates); points with a
    /// non-finite coordinate are skipped.
    pub trajectories: Vec<Vec<[f64; 2]>>,
    /// Per sample (same order and count as `trajectories`), its cost at every iteration;
    /// non-finite costs are skipped.
    pub costs: Vec<Vec<f64>>,
    /// Indices (into `costs`) of the samples highlighted in colour in the cost panel, e.g. the
    /// 3 with the lowest final cost.
    pub best: Vec<usize>,
    /// Polylines drawn under the trajectories (e.g. the box at its current and goal poses).
    pub outlines: Vec<Outline>,
}

impl SamplerFigure {
    /// Checks the description; the error says what is wrong.
    fn validate(&self) -> Result<(), String> {
        check_range("x_range", self.x_range)?;
        check_range("y_range", self.y_range)?;
        if self.trajectories.len() != self.costs.len() {
            return Err(format!(
                "{} trajectories but {} cost histories (one of each per sample)",
                self.trajectories.len(),
                self.costs.len()
            ));
        }
        if let Some(&bad) = self.best.iter().find(|&&i| i >= self.costs.len()) {
            return Err(format!("best sample {bad} out of range ({} samples)", self.costs.len()));
        }
        Ok(())
    }
}

/// Colour of iteration `t` of `n`: from red (first) through orange and yellow to green (last).
fn iteration_color(t: usize, n: usize) -> RGBColor {
    let f = if n <= 1 { 1.0 } else { t as f64 / (n - 1) as f64 };
    let hue = 120.0 * f.clamp(0.0, 1.0);
    let v = 0.8 * 255.0;
    let (r, g) = if hue < 60.0 { (v, v * hue / 60.0) } else { (v * (120.0 - hue) / 60.0, v) };
    RGBColor(r.round() as u8, g.round() as u8, 0)
}

/// Smallest and largest of the finite values, `None` without any.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<[f64; 2]> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some([v, v]),
        Some([lo, hi]) => Some([lo.min(v), hi.max(v)]),
    })
}

/// `[lo, hi]` widened by `fraction` of its span on each side (by a fixed amount when flat).
fn padded([lo, hi]: [f64; 2], fraction: f64) -> [f64; 2] {
    let span = hi - lo;
    if span > 0.0 {
        [lo - fraction * span, hi + fraction * span]
    } else {
        let half = if lo == 0.0 { 0.5 } else { 0.1 * lo.abs() };
        [lo - half, hi + half]
    }
}

/// Left panel: every trajectory, faint line plus points coloured by iteration, over the outlines.
fn draw_trajectories(area: &Area<'_>, fig: &SamplerFigure, theme: &Theme) -> Result<(), String> {
    let spec = AxesSpec {
        caption: "descent iterations",
        x_label: &fig.x_label,
        y_label: &fig.y_label,
        x: fig.x_range,
        y: fig.y_range,
        x_integer: false,
        y_integer: false,
    };
    let axes = build_axes(area, &spec, theme, 0)?;
    let (mut chart, plot) = (axes.chart, axes.plot);
    let bounds = Bounds { x: fig.x_range, y: fig.y_range };
    let mut legend = draw_outlines(&mut chart, &fig.outlines, bounds, theme)?;
    let faint = RGBColor(120, 120, 120).mix(0.35).stroke_width(1);
    for trajectory in &fig.trajectories {
        chart
            .draw_series(
                bounds.clip_polyline(trajectory).into_iter().map(|piece| PathElement::new(piece, faint)),
            )
            .map_err(drawing)?;
    }
    let longest = fig.trajectories.iter().map(Vec::len).max().unwrap_or(0);
    let (small, large) = (theme.ipx(2.0), theme.ipx(3.0));
    for t in 0..longest {
        let points = fig.trajectories.iter().filter_map(|traj| {
            let p = *traj.get(t)?;
            let visible = p[0].is_finite() && p[1].is_finite() && bounds.contains(p);
            let radius = if t == 0 || t + 1 == traj.len() { large } else { small };
            visible.then(|| Circle::new((p[0], p[1]), radius, iteration_color(t, traj.len()).filled()))
        });
        chart.draw_series(points).map_err(drawing)?;
    }
    legend.push(LegendEntry { label: "first iteration".into(), mark: Mark::Dot(iteration_color(0, 2)) });
    legend.push(LegendEntry { label: "last iteration".into(), mark: Mark::Dot(iteration_color(1, 2)) });
    draw_frame(area, &plot, theme)?;
    draw_legend(area, &plot, &legend, theme)
}

/// Middle panel: histograms of the initial and of the final costs, overlaid.
fn draw_histogram(area: &Area<'_>, fig: &SamplerFigure, theme: &Theme) -> Result<(), String> {
    let initial: Vec<f64> =
        fig.costs.iter().filter_map(|c| c.first().copied()).filter(|v| v.is_finite()).collect();
    let last: Vec<f64> =
        fig.costs.iter().filter_map(|c| c.last().copied()).filter(|v| v.is_finite()).collect();
    let range = finite_range(initial.iter().chain(&last).copied());
    let [lo, hi] = padded(range.unwrap_or([0.0, 1.0]), 0.0);
    let n_bins = ((initial.len().max(last.len()) as f64).sqrt() * 1.5).round().clamp(5.0, 30.0) as usize;
    let width = (hi - lo) / n_bins as f64;
    let count = |values: &[f64]| {
        let mut counts = vec![0usize; n_bins];
        for &v in values {
            counts[(((v - lo) / width).floor().max(0.0) as usize).min(n_bins - 1)] += 1;
        }
        counts
    };
    let (initial_counts, last_counts) = (count(&initial), count(&last));
    let tallest = initial_counts.iter().chain(&last_counts).copied().max().unwrap_or(0).max(1);
    let spec = AxesSpec {
        caption: "initial and final costs",
        x_label: "cost",
        y_label: "samples",
        x: padded([lo, hi], 0.04),
        y: [0.0, (tallest as f64 * 1.12).max(1.0)],
        x_integer: false,
        y_integer: true,
    };
    let axes = build_axes(area, &spec, theme, 0)?;
    let (mut chart, plot) = (axes.chart, axes.plot);
    let mut legend = vec![];
    for (counts, color, label) in [(&initial_counts, INITIAL, "initial"), (&last_counts, FINAL, "final")] {
        let color = rgb(color);
        let bars: Vec<_> = counts
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0)
            .map(|(k, &n)| {
                let x0 = lo + k as f64 * width;
                [(x0, 0.0), (x0 + width, n as f64)]
            })
            .collect();
        chart
            .draw_series(bars.iter().map(|&c| Rectangle::new(c, color.mix(0.45).filled())))
            .map_err(drawing)?;
        chart.draw_series(bars.iter().map(|&c| Rectangle::new(c, color.stroke_width(1)))).map_err(drawing)?;
        legend.push(LegendEntry { label: label.into(), mark: Mark::Patch(color) });
    }
    if range.is_none() {
        let centre = ((plot.left + plot.right) / 2, (plot.top + plot.bottom) / 2);
        text::draw(
            area,
            "no finite cost",
            &theme.axis_label(),
            centre,
            (HPos::Center, VPos::Center),
            Direction::Right,
        )?;
    }
    draw_frame(area, &plot, theme)?;
    draw_legend(area, &plot, &legend, theme)
}

/// The runs of consecutive finite costs of a history, as `(iteration, cost)` polylines.
fn finite_runs(costs: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![];
    let mut current = vec![];
    for (t, &c) in costs.iter().enumerate() {
        if c.is_finite() {
            current.push((t as f64, c));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

/// Right panel: cost against iteration, every sample in grey, the best ones in colour.
fn draw_cost_curves(area: &Area<'_>, fig: &SamplerFigure, theme: &Theme) -> Result<(), String> {
    let longest = fig.costs.iter().map(Vec::len).max().unwrap_or(0);
    let range = finite_range(fig.costs.iter().flatten().copied());
    let spec = AxesSpec {
        caption: "cost per iteration",
        x_label: "iteration",
        y_label: "cost",
        x: [0.0, (longest.saturating_sub(1)).max(1) as f64],
        y: padded(range.unwrap_or([0.0, 1.0]), 0.05),
        x_integer: true,
        y_integer: false,
    };
    let axes = build_axes(area, &spec, theme, 0)?;
    let (mut chart, plot) = (axes.chart, axes.plot);
    let grey = rgb(OTHER).stroke_width(1);
    let mut legend = vec![];
    for (i, costs) in fig.costs.iter().enumerate() {
        if fig.best.contains(&i) {
            continue;
        }
        // A lone finite cost has no segment: it shows as a dot.
        let runs = finite_runs(costs);
        let dots: Vec<(f64, f64)> = runs.iter().filter(|r| r.len() == 1).map(|r| r[0]).collect();
        chart
            .draw_series(dots.into_iter().map(|p| Circle::new(p, theme.ipx(2.0), rgb(OTHER).filled())))
            .map_err(drawing)?;
        chart.draw_series(runs.into_iter().map(|run| PathElement::new(run, grey))).map_err(drawing)?;
    }
    for (k, &i) in fig.best.iter().enumerate() {
        let color = rgb(HIGHLIGHT[k % HIGHLIGHT.len()]);
        let style = color.stroke_width(theme.px(2.0));
        let runs = finite_runs(&fig.costs[i]);
        let dots: Vec<(f64, f64)> = runs.iter().filter(|r| r.len() == 1).map(|r| r[0]).collect();
        chart
            .draw_series(dots.into_iter().map(|p| Circle::new(p, theme.ipx(3.0), color.filled())))
            .map_err(drawing)?;
        let last = fig.costs[i].iter().rev().find(|c| c.is_finite());
        let label = match last {
            Some(c) => format!("sample {i}: final {}", format_cost(*c)),
            None => format!("sample {i}: no finite cost"),
        };
        chart.draw_series(runs.into_iter().map(|run| PathElement::new(run, style))).map_err(drawing)?;
        legend.push(LegendEntry { label, mark: Mark::Line { color, width: theme.px(2.0), dashed: false } });
    }
    draw_frame(area, &plot, theme)?;
    draw_legend(area, &plot, &legend, theme)
}

/// A cost for a legend: 3 significant digits.
fn format_cost(c: f64) -> String {
    let text =
        if c != 0.0 && (c.abs() >= 1e4 || c.abs() < 1e-2) { format!("{c:.2e}") } else { format!("{c:.3}") };
    text.replace('-', "\u{2212}")
}

/// Draws the whole figure into memory.
fn draw(path: &Path, fig: &SamplerFigure, size: (u32, u32)) -> Result<Vec<u8>, PlotError> {
    fig.validate().map_err(|reason| PlotError::InvalidFigure { path: path.to_path_buf(), reason })?;
    check_size(path, size, MIN_SIZE)?;
    draw_to_buffer(path, size, |root| {
        root.fill(&WHITE).map_err(drawing)?;
        let theme = Theme::for_panel(size.0 / 3, size.1);
        let body = if fig.title.is_empty() {
            root.clone()
        } else {
            let style = theme.title();
            let strip = text::height(&style) + theme.px(14.0);
            let (top, body) = root.split_vertically(strip);
            let at = (size.0 as i32 / 2, theme.ipx(10.0));
            text::draw(&top, &fig.title, &style, at, (HPos::Center, VPos::Top), Direction::Right)?;
            body
        };
        let panels = body.split_evenly((1, 3));
        let theme = Theme::for_panel(panels[0].dim_in_pixel().0, panels[0].dim_in_pixel().1);
        draw_trajectories(&panels[0], fig, &theme)?;
        draw_histogram(&panels[1], fig, &theme)?;
        draw_cost_curves(&panels[2], fig, &theme)
    })
}

/// Renders a sampler figure as a PNG file of `size` = (width, height) pixels at `path` (whose
/// name must end in `.png`), three panels side by side: left, every trajectory with points
/// coloured from red (first iteration) to green (last) over the outlines; middle, histograms of
/// the initial and of the final costs; right, cost against iteration, grey for every sample and
/// in colour (with a legend) for `best`. Needs at least 600 x 200 pixels.
pub fn render_sampler_figure(path: &Path, fig: &SamplerFigure, size: (u32, u32)) -> Result<(), PlotError> {
    let buffer = draw(path, fig, size)?;
    write_png(path, size, &buffer)
}

/// Renders a sampler figure into memory instead of a file: the returned buffer holds `3 *
/// width * height` bytes, RGB, row by row from the top-left pixel. Errors name `<in-memory
/// buffer>`.
pub fn render_sampler_figure_to_buffer(fig: &SamplerFigure, size: (u32, u32)) -> Result<Vec<u8>, PlotError> {
    draw(Path::new(MEMORY), fig, size)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three samples walking towards the origin, one of them with a NaN cost.
    fn walk() -> SamplerFigure {
        let starts = [[-1.5, 0.5], [1.0, 1.2], [0.2, -1.4]];
        let trajectories: Vec<Vec<[f64; 2]>> = starts
            .iter()
            .map(|s| (0..30).map(|t| [s[0] * 0.95f64.powi(t), s[1] * 0.95f64.powi(t)]).collect())
            .collect();
        let mut costs: Vec<Vec<f64>> =
            trajectories.iter().map(|tr| tr.iter().map(|p| p[0].hypot(p[1])).collect()).collect();
        costs[1][7] = f64::NAN;
        costs[2][29] = f64::INFINITY;
        SamplerFigure {
            title: "walk".into(),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            x_range: [-2.0, 2.0],
            y_range: [-2.0, 2.0],
            trajectories,
            costs,
            best: vec![0],
            outlines: vec![],
        }
    }

    #[test]
    fn iteration_colours_run_from_red_to_green() {
        assert_eq!(iteration_color(0, 10), RGBColor(204, 0, 0));
        assert_eq!(iteration_color(9, 10), RGBColor(0, 204, 0));
        assert_eq!(iteration_color(0, 1), RGBColor(0, 204, 0));
    }

    #[test]
    fn runs_split_at_non_finite_costs() {
        let runs = finite_runs(&[1.0, 2.0, f64::NAN, 3.0, f64::INFINITY]);
        assert_eq!(runs, vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(3.0, 3.0)]]);
    }

    #[test]
    fn figure_with_non_finite_costs_renders() {
        let buffer = render_sampler_figure_to_buffer(&walk(), (900, 300)).unwrap();
        assert_eq!(buffer.len(), 900 * 300 * 3);
    }

    #[test]
    fn empty_and_all_nan_figures_render() {
        let mut fig = walk();
        fig.costs.iter_mut().flatten().for_each(|c| *c = f64::NAN);
        assert!(render_sampler_figure_to_buffer(&fig, (900, 300)).is_ok());
        let empty = SamplerFigure { trajectories: vec![], costs: vec![], best: vec![], ..walk() };
        assert!(render_sampler_figure_to_buffer(&empty, (900, 300)).is_ok());
    }

    #[test]
    fn inconsistent_figures_are_refused() {
        let mut fig = walk();
        fig.best = vec![3];
        assert!(matches!(
            render_sampler_figure_to_buffer(&fig, (900, 300)),
            Err(PlotError::InvalidFigure { .. })
        ));
        let mut fig = walk();
        fig.costs.pop();
        assert!(matches!(
            render_sampler_figure_to_buffer(&fig, (900, 300)),
            Err(PlotError::InvalidFigure { .. })
        ));
    }
}
