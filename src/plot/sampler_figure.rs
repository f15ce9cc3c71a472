//! The sampler figure (the report's Fig. 6 and Figs. 7-9, 13-16): gradient-descent trajectories
//! of the sampled robot positions, the histogram of initial and final costs, and the cost of
//! every sample against the iteration.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{Axes, AxesSpec, build_axes, draw_frame};
use super::heatmap::check_range;
use super::output::{Area, MEMORY, check_size, draw_to_buffer, drawing, write_png};
use super::overlay::{
    Bounds, LegendEntry, Mark, cover_outlines, draw_legend_block, draw_outlines, legend_block,
    outline_entries,
};
use super::text::{self, Direction};
use super::theme::{Theme, rgb};
use super::types::{Outline, PanelLayout, PlotError};

/// Smallest image of a sampler figure (pixels).
const MIN_SIZE: (u32, u32) = (600, 200);

/// Colour of the initial costs (histogram) and of the first iteration (trajectories).
const INITIAL: [u8; 3] = [204, 0, 0];
/// Colour of the final costs (histogram) and of the last iteration (trajectories).
const FINAL: [u8; 3] = [0, 170, 0];
/// Colour of the cost curves of the samples that are not highlighted.
const OTHER: [u8; 3] = [190, 190, 190];
/// Colours of the highlighted samples, in order (cycled, dashed from the second round on):
/// neither red, green nor grey.
const HIGHLIGHT: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [148, 103, 189],
    [23, 190, 207],
    [227, 119, 194],
    [140, 86, 75],
    [188, 189, 34],
    [0, 0, 128],
    [255, 187, 120],
    [0, 128, 128],
];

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
    /// Indices (into `costs`) of the samples highlighted in colour in the cost panel, in order,
    /// e.g. the N best a run reports; each gets a legend entry with its final cost, printed
    /// with as many digits as it takes to tell the entries apart. No index twice.
    pub best: Vec<usize>,
    /// Polylines drawn under the trajectories (e.g. the box at its current and goal poses).
    pub outlines: Vec<Outline>,
    /// What the histogram panel shows when not the first and last of `costs` (e.g. a cost
    /// that is comparable across figures, on a range shared by them); `None`: `costs`.
    pub histogram: Option<CostHistogram>,
}

/// The histogram panel of a [`SamplerFigure`] drawn from other costs than the descent's.
#[derive(Clone, Debug, PartialEq)]
pub struct CostHistogram {
    /// Panel title, e.g. "initial and final exact costs".
    pub caption: String,
    /// Horizontal axis description, e.g. "exact cost".
    pub x_label: String,
    /// The initial costs (non-finite ones are left out).
    pub initial: Vec<f64>,
    /// The final costs (non-finite ones are left out).
    pub last: Vec<f64>,
    /// The cost range of the bins (finite, lo <= hi), e.g. one shared by several figures;
    /// `None`: the range of `initial` and `last`.
    pub range: Option<[f64; 2]>,
}

impl SamplerFigure {
    /// Checks the description; the error says what is wrong.
    fn validate(&self) -> Result<(), String> {
        check_range("x_range", self.x_range)?;
        check_range("y_range", self.y_range)?;
        if let Some(r) = self.histogram.as_ref().and_then(|h| h.range)
            && !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1])
        {
            return Err(format!("histogram range [{}, {}] must be finite and ordered", r[0], r[1]));
        }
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
        if let Some((k, &i)) = self.best.iter().enumerate().find(|(k, i)| self.best[..*k].contains(i)) {
            return Err(format!(
                "best sample {i} listed twice (at positions {} and {k})",
                self.best.iter().position(|j| *j == i).unwrap_or(0)
            ));
        }
        Ok(())
    }

    /// The displayed range of the trajectory panel: `x_range` x `y_range` widened to hold every
    /// outline vertex (so that no outline is cut at the border), the widening padded by 2 %.
    pub fn trajectory_range(&self) -> ([f64; 2], [f64; 2]) {
        let inner = Bounds { x: self.x_range, y: self.y_range };
        let covered = cover_outlines(inner, &self.outlines);
        let pad = |inner: [f64; 2], outer: [f64; 2]| {
            let margin = 0.02 * (outer[1] - outer[0]);
            [
                if outer[0] < inner[0] { outer[0] - margin } else { inner[0] },
                if outer[1] > inner[1] { outer[1] + margin } else { inner[1] },
            ]
        };
        (pad(inner.x, covered.x), pad(inner.y, covered.y))
    }

    /// The legend labels of the highlighted samples, in `best` order: `#rank sample i: final c`
    /// with the final cost printed with the fewest significant digits (4 to 12) that tell apart
    /// every pair of different costs.
    pub fn best_labels(&self) -> Vec<String> {
        let finals: Vec<Option<f64>> =
            self.best.iter().map(|&i| self.costs[i].iter().rev().find(|c| c.is_finite()).copied()).collect();
        let values: Vec<f64> = finals.iter().flatten().copied().collect();
        let digits = distinguishing_digits(&values);
        self.best
            .iter()
            .zip(&finals)
            .enumerate()
            .map(|(k, (i, c))| match c {
                Some(c) => format!("#{} sample {i}: final {}", k + 1, format_cost(*c, digits)),
                None => format!("#{} sample {i}: no finite cost", k + 1),
            })
            .collect()
    }
}

/// The fewest significant digits (4 to 12) at which different values print differently.
fn distinguishing_digits(values: &[f64]) -> usize {
    (4..=12)
        .find(|&d| {
            values.iter().enumerate().all(|(a, &va)| {
                values[..a].iter().all(|&vb| va == vb || format_cost(va, d) != format_cost(vb, d))
            })
        })
        .unwrap_or(12)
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
fn draw_trajectories(area: &Area<'_>, fig: &SamplerFigure, theme: &Theme) -> Result<PanelLayout, String> {
    let mut legend = outline_entries(&fig.outlines, theme);
    legend.push(LegendEntry { label: "first iteration".into(), mark: Mark::Dot(iteration_color(0, 2)) });
    legend.push(LegendEntry { label: "last iteration".into(), mark: Mark::Dot(iteration_color(1, 2)) });
    let block = legend_block(&legend, area.dim_in_pixel().0 as i32, theme);
    let (x, y) = fig.trajectory_range();
    let spec = AxesSpec {
        caption: "descent iterations",
        x_label: &fig.x_label,
        y_label: &fig.y_label,
        x,
        y,
        x_integer: false,
        y_integer: false,
        x_ticks: None,
        grid: false,
    };
    let axes = build_axes(area, &spec, theme, 0, block.height as u32)?;
    let (mut chart, plot) = (axes.chart, axes.plot);
    let bounds = Bounds { x, y };
    draw_outlines(&mut chart, &fig.outlines, bounds, theme)?;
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
    draw_frame(area, &plot, theme)?;
    finish(area, (plot, axes.plot_absolute, axes.below), &legend, &block, theme)
}

/// Draws a panel's legend below its axes; returns the panel's layout in image coordinates.
fn finish(
    area: &Area<'_>,
    (plot, plot_absolute, below): (super::axes::PixelRect, super::axes::PixelRect, i32),
    legend: &[LegendEntry],
    block: &super::overlay::LegendBlock,
    theme: &Theme,
) -> Result<PanelLayout, String> {
    let centre = (plot.left + plot.right) / 2;
    let rect = draw_legend_block(area, legend, block, centre, below, theme)?;
    let shift = (plot_absolute.left - plot.left, plot_absolute.top - plot.top);
    Ok(PanelLayout {
        plot: plot_absolute,
        legend: rect.map(|r| r.shifted(shift)),
        legend_labels: legend.iter().map(|e| e.label.clone()).collect(),
    })
}

/// Middle panel: histograms of the initial and of the final costs, overlaid.
fn draw_histogram(area: &Area<'_>, fig: &SamplerFigure, theme: &Theme) -> Result<PanelLayout, String> {
    let finite = |v: &[f64]| v.iter().copied().filter(|v| v.is_finite()).collect::<Vec<f64>>();
    let (caption, x_label, initial, last, given) = match &fig.histogram {
        Some(h) => (h.caption.as_str(), h.x_label.as_str(), finite(&h.initial), finite(&h.last), h.range),
        None => {
            let firsts: Vec<f64> = fig.costs.iter().filter_map(|c| c.first().copied()).collect();
            let lasts: Vec<f64> = fig.costs.iter().filter_map(|c| c.last().copied()).collect();
            ("initial and final costs", "cost", finite(&firsts), finite(&lasts), None)
        }
    };
    let range = given.or_else(|| finite_range(initial.iter().chain(&last).copied()));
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
        caption,
        x_label,
        y_label: "samples",
        x: padded([lo, hi], 0.04),
        y: [0.0, (tallest as f64 * 1.12).max(1.0)],
        x_integer: false,
        y_integer: true,
        x_ticks: None,
        grid: false,
    };
    let kinds = [(&initial_counts, INITIAL, "initial"), (&last_counts, FINAL, "final")];
    let legend: Vec<LegendEntry> = kinds
        .iter()
        .map(|(_, c, l)| LegendEntry { label: (*l).into(), mark: Mark::Patch(rgb(*c)) })
        .collect();
    let block = legend_block(&legend, area.dim_in_pixel().0 as i32, theme);
    let axes = build_axes(area, &spec, theme, 0, block.height as u32)?;
    let Axes { mut chart, plot, plot_absolute, below } = axes;
    for (counts, color, _) in kinds {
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
    finish(area, (plot, plot_absolute, below), &legend, &block, theme)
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
fn draw_cost_curves(area: &Area<'_>, fig: &SamplerFigure, theme: &Theme) -> Result<PanelLayout, String> {
    let width = theme.px(2.0);
    let highlight = |k: usize| (rgb(HIGHLIGHT[k % HIGHLIGHT.len()]), k >= HIGHLIGHT.len());
    let legend: Vec<LegendEntry> = fig
        .best_labels()
        .into_iter()
        .enumerate()
        .map(|(k, label)| {
            let (color, dashed) = highlight(k);
            LegendEntry { label, mark: Mark::Line { color, width, dashed } }
        })
        .collect();
    let block = legend_block(&legend, area.dim_in_pixel().0 as i32, theme);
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
        x_ticks: None,
        grid: false,
    };
    let axes = build_axes(area, &spec, theme, 0, block.height as u32)?;
    let Axes { mut chart, plot, plot_absolute, below } = axes;
    let grey = rgb(OTHER).stroke_width(1);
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
    let (dash, space) = (f64::from(theme.px(8.0)), f64::from(theme.px(5.0)));
    for (k, &i) in fig.best.iter().enumerate() {
        let (color, dashed) = highlight(k);
        let style = color.stroke_width(width);
        let runs = finite_runs(&fig.costs[i]);
        let dots: Vec<(f64, f64)> = runs.iter().filter(|r| r.len() == 1).map(|r| r[0]).collect();
        chart
            .draw_series(dots.into_iter().map(|p| Circle::new(p, theme.ipx(3.0), color.filled())))
            .map_err(drawing)?;
        if dashed {
            chart
                .draw_series(runs.into_iter().map(|run| DashedPathElement::new(run, dash, space, style)))
                .map_err(drawing)?;
        } else {
            chart.draw_series(runs.into_iter().map(|run| PathElement::new(run, style))).map_err(drawing)?;
        }
    }
    draw_frame(area, &plot, theme)?;
    finish(area, (plot, plot_absolute, below), &legend, &block, theme)
}

/// A cost for a legend with `digits` significant digits (fixed notation for magnitudes in
/// [1e-2, 1e4), scientific otherwise), trailing zeros kept so that the entries line up.
fn format_cost(c: f64, digits: usize) -> String {
    let digits = digits.max(1);
    let text = if c != 0.0 && (c.abs() >= 1e4 || c.abs() < 1e-2) {
        format!("{c:.*e}", digits - 1)
    } else {
        let magnitude = if c == 0.0 { 0 } else { c.abs().log10().floor() as i32 };
        format!("{c:.*}", (digits as i32 - 1 - magnitude).max(0) as usize)
    };
    text.replace('-', "\u{2212}")
}

/// Draws the whole figure into memory; returns the pixels and the three panels' layouts.
fn draw(
    path: &Path,
    fig: &SamplerFigure,
    size: (u32, u32),
) -> Result<(Vec<u8>, Vec<PanelLayout>), PlotError> {
    fig.validate().map_err(|reason| PlotError::InvalidFigure { path: path.to_path_buf(), reason })?;
    check_size(path, size, MIN_SIZE)?;
    let mut layouts = Vec::with_capacity(3);
    let buffer = draw_to_buffer(path, size, |root| {
        root.fill(&WHITE).map_err(drawing)?;
        let theme = Theme::for_panel(size.0 / 3, size.1);
        let body = if fig.title.is_empty() {
            root.clone()
        } else {
            let min_size = theme.tick().font.get_size();
            let fitted =
                text::fit(&fig.title, &theme.title(), size.0.saturating_sub(theme.px(20.0)), 2, min_size);
            let (line_h, gap) = (text::height(&fitted.style), theme.px(5.0));
            let n = fitted.lines.len() as u32;
            let strip = n * line_h + (n - 1) * gap + theme.px(14.0);
            let (top, body) = root.split_vertically(strip);
            for (k, line) in fitted.lines.iter().enumerate() {
                let at = (size.0 as i32 / 2, (theme.px(10.0) + k as u32 * (line_h + gap)) as i32);
                text::draw(&top, line, &fitted.style, at, (HPos::Center, VPos::Top), Direction::Right)?;
            }
            body
        };
        let panels = body.split_evenly((1, 3));
        let theme = Theme::for_panel(panels[0].dim_in_pixel().0, panels[0].dim_in_pixel().1);
        layouts.push(draw_trajectories(&panels[0], fig, &theme)?);
        layouts.push(draw_histogram(&panels[1], fig, &theme)?);
        layouts.push(draw_cost_curves(&panels[2], fig, &theme)?);
        Ok(())
    })?;
    Ok((buffer, layouts))
}

/// Renders a sampler figure as a PNG file of `size` = (width, height) pixels at `path` (whose
/// name must end in `.png`), three panels side by side: left, every trajectory with points
/// coloured from red (first iteration) to green (last) over the outlines; middle, histograms of
/// the initial and of the final costs; right, cost against iteration, grey for every sample and
/// in colour for `best`. Each panel's legend sits below its axes, off the data. Needs at least
/// 600 x 200 pixels.
pub fn render_sampler_figure(path: &Path, fig: &SamplerFigure, size: (u32, u32)) -> Result<(), PlotError> {
    let (buffer, _) = draw(path, fig, size)?;
    write_png(path, size, &buffer)
}

/// Where the parts of the three panels (trajectories, histogram, cost curves) land in a `size`
/// image, the same layout as [`render_sampler_figure`] draws, without writing anything.
pub fn sampler_figure_layout(fig: &SamplerFigure, size: (u32, u32)) -> Result<Vec<PanelLayout>, PlotError> {
    Ok(draw(Path::new(MEMORY), fig, size)?.1)
}

/// Renders a sampler figure into memory instead of a file: the returned buffer holds `3 *
/// width * height` bytes, RGB, row by row from the top-left pixel. Errors name `<in-memory
/// buffer>`.
pub fn render_sampler_figure_to_buffer(fig: &SamplerFigure, size: (u32, u32)) -> Result<Vec<u8>, PlotError> {
    Ok(draw(Path::new(MEMORY), fig, size)?.0)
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
            histogram: None,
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
