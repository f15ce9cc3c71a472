//! Heat maps of a scalar over a regular grid (the report's cost landscapes over the pusher
//! position, Figs. 1-5 and 10-12): viridis cells, masked cells in light grey, a colour bar,
//! outlines and markers on top.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{AxesSpec, PixelRect, build_axes, draw_frame};
use super::output::{Area, MEMORY, check_size, draw_to_buffer, drawing, write_png};
use super::overlay::{
    Bounds, LegendEntry, Mark, cover_outlines, draw_legend_block, draw_markers, draw_outlines, legend_block,
    outline_entries,
};
use super::text::{self, Direction};
use super::theme::{Theme, rgb};
use super::ticks::Ticks;
use super::types::PanelLayout;
use super::types::{Outline, PlotError};

/// Colour of masked (NaN) cells without a [`MaskClass`], of the colour bar of an all-masked map,
/// and of the first mask class of landscapes (penetration), RGB.
pub const MASK_GREY: [u8; 3] = [211, 211, 211];

/// A darker grey for a second kind of masked cells (landscapes: outside the joint limits), RGB.
pub const MASK_DARK_GREY: [u8; 3] = [140, 140, 140];

/// A reason cells are masked: the colour they are drawn in and their legend entry.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskClass {
    /// Legend entry, e.g. "penetrating".
    pub label: String,
    /// Cell colour (RGB, 0-255); keep it apart from viridis, e.g. [`MASK_GREY`].
    pub color: [u8; 3],
}

/// Smallest image of one heat-map panel (pixels).
const MIN_PANEL: (u32, u32) = (240, 180);

/// A scalar field sampled on a regular `nx` x `ny` grid, drawn as coloured cells.
///
/// Cell centres are evenly spaced over the ranges, the first and last centres on the range
/// ends (like `linspace(x_range[0], x_range[1], nx)`), see [`Heatmap::cell_center`]; each cell
/// extends half a spacing on either side, so the axes show the ranges widened by half a cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Heatmap {
    /// Panel title, e.g. "σ_u = 0.1"; one line per `\n`.
    pub title: String,
    /// Horizontal axis description with units, e.g. "pusher x (m)".
    pub x_label: String,
    /// Vertical axis description with units, e.g. "pusher y (m)".
    pub y_label: String,
    /// First and last cell-centre abscissa (plot units, e.g. m); finite, increasing.
    pub x_range: [f64; 2],
    /// First and last cell-centre ordinate (plot units, e.g. m); finite, increasing.
    pub y_range: [f64; 2],
    /// Number of cells along x (> 0).
    pub nx: usize,
    /// Number of cells along y (> 0).
    pub ny: usize,
    /// Cell values, row-major from the bottom row: index `iy * nx + ix`, `nx * ny` of them. NaN
    /// marks a masked cell (light grey, [`MASK_GREY`], "no value" in the legend, unless `mask`
    /// gives its class); +/-inf are drawn in the colour of the largest/smallest finite value.
    pub values: Vec<f64>,
    /// Why cells are masked: empty, or one entry per cell (same indexing as `values`), `None`
    /// for a cell drawn by its value and `Some(k)` for a cell drawn in `mask_classes[k]`.
    pub mask: Vec<Option<usize>>,
    /// The kinds of masked cells; each one present gets a legend entry.
    pub mask_classes: Vec<MaskClass>,
    /// Colour-bar description with units, e.g. "cost (m)".
    pub colorbar_label: String,
    /// Polylines drawn over the cells (e.g. the box at its current and goal poses).
    pub outlines: Vec<Outline>,
    /// Points marked with a filled circle of the given colour (RGB), in plot coordinates.
    pub markers: Vec<([f64; 2], [u8; 3])>,
}

/// Centre and width of cell `i` of `n` along an axis whose centres span `range`.
fn axis_cell(range: [f64; 2], n: usize, i: usize) -> (f64, f64) {
    if n <= 1 {
        (0.5 * (range[0] + range[1]), range[1] - range[0])
    } else {
        let width = (range[1] - range[0]) / (n - 1) as f64;
        (range[0] + i as f64 * width, width)
    }
}

impl Heatmap {
    /// Centre of cell `(ix, iy)` in plot coordinates: `x_range[0] + ix * (x_range[1] -
    /// x_range[0]) / (nx - 1)` and likewise in y (with one cell along an axis, the middle of the
    /// range).
    pub fn cell_center(&self, ix: usize, iy: usize) -> [f64; 2] {
        [axis_cell(self.x_range, self.nx, ix).0, axis_cell(self.y_range, self.ny, iy).0]
    }

    /// Width and height of a cell in plot units (the spacing of the centres; with one cell
    /// along an axis, the whole range).
    pub fn cell_size(&self) -> [f64; 2] {
        [axis_cell(self.x_range, self.nx, 0).1, axis_cell(self.y_range, self.ny, 0).1]
    }

    /// The region the cells cover, i.e. the axes' ranges: `([x_min, x_max], [y_min, y_max])`.
    pub fn extent(&self) -> ([f64; 2], [f64; 2]) {
        let [w, h] = self.cell_size();
        let widen = |r: [f64; 2], n: usize, s: f64| if n <= 1 { r } else { [r[0] - 0.5 * s, r[1] + 0.5 * s] };
        (widen(self.x_range, self.nx, w), widen(self.y_range, self.ny, h))
    }

    /// The mask class of cell `index`, if `mask` gives one.
    fn class_of(&self, index: usize) -> Option<usize> {
        self.mask.get(index).copied().flatten()
    }

    /// The displayed ranges `([x_min, x_max], [y_min, y_max])`: the cells' [`Heatmap::extent`]
    /// widened to hold every outline vertex (so that no outline is cut at the border), the
    /// widening padded by 2 % of the span.
    pub fn axes_range(&self) -> ([f64; 2], [f64; 2]) {
        let (x, y) = self.extent();
        let covered = cover_outlines(Bounds { x, y }, &self.outlines);
        let pad = |inner: [f64; 2], outer: [f64; 2]| {
            let margin = 0.02 * (outer[1] - outer[0]);
            [
                if outer[0] < inner[0] { outer[0] - margin } else { inner[0] },
                if outer[1] > inner[1] { outer[1] + margin } else { inner[1] },
            ]
        };
        (pad(x, covered.x), pad(y, covered.y))
    }

    /// Smallest and largest finite value of the unmasked cells, `None` when every cell is
    /// masked or infinite.
    pub fn value_range(&self) -> Option<[f64; 2]> {
        let unmasked = self.values.iter().enumerate().filter(|(i, _)| self.class_of(*i).is_none());
        unmasked.map(|(_, v)| v).filter(|v| v.is_finite()).fold(None, |acc, &v| match acc {
            None => Some([v, v]),
            Some([lo, hi]) => Some([lo.min(v), hi.max(v)]),
        })
    }

    /// Checks the grid description; the error says what is wrong.
    fn validate(&self) -> Result<(), String> {
        if self.nx == 0 || self.ny == 0 {
            return Err(format!("grid {} x {} has no cells", self.nx, self.ny));
        }
        if self.values.len() != self.nx * self.ny {
            return Err(format!(
                "{} values for a {} x {} grid (expected {})",
                self.values.len(),
                self.nx,
                self.ny,
                self.nx * self.ny
            ));
        }
        if !self.mask.is_empty() && self.mask.len() != self.values.len() {
            return Err(format!("{} mask entries for {} cells", self.mask.len(), self.values.len()));
        }
        if let Some(k) = self.mask.iter().flatten().find(|&&k| k >= self.mask_classes.len()) {
            return Err(format!("mask class {k} out of range ({} classes)", self.mask_classes.len()));
        }
        check_range("x_range", self.x_range)?;
        check_range("y_range", self.y_range)
    }

    /// The legend: the labelled outlines, then each kind of masked cell present.
    fn legend(&self, theme: &Theme) -> Vec<LegendEntry> {
        let mut legend = outline_entries(&self.outlines, theme);
        for (k, class) in self.mask_classes.iter().enumerate() {
            if self.mask.contains(&Some(k)) {
                legend.push(LegendEntry { label: class.label.clone(), mark: Mark::Cell(rgb(class.color)) });
            }
        }
        let unclassed_nan =
            self.values.iter().enumerate().any(|(i, v)| v.is_nan() && self.class_of(i).is_none());
        if unclassed_nan {
            legend.push(LegendEntry { label: "no value".into(), mark: Mark::Cell(rgb(MASK_GREY)) });
        }
        legend
    }
}

/// Checks that an axis range is finite and increasing.
pub(crate) fn check_range(name: &str, r: [f64; 2]) -> Result<(), String> {
    if r[0].is_finite() && r[1].is_finite() && r[0] < r[1] {
        Ok(())
    } else {
        Err(format!("{name} = [{}, {}] must be finite and increasing", r[0], r[1]))
    }
}

/// How the panels of a row of heat maps colour their values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorScales {
    /// Each panel's colour bar spans its own finite values.
    PerPanel,
    /// One colour bar range for every panel: the smallest to the largest finite unmasked value
    /// over all of them ([`shared_value_range`]), for panels meant to be compared.
    Shared,
}

/// The smallest and largest finite unmasked value over every map (see
/// [`Heatmap::value_range`]), `None` when no map has one.
pub fn shared_value_range(maps: &[Heatmap]) -> Option<[f64; 2]> {
    maps.iter().filter_map(Heatmap::value_range).reduce(|a, b| [a[0].min(b[0]), a[1].max(b[1])])
}

/// The colour scale of a map: a finite value range, widened when constant.
#[derive(Clone, Copy, Debug)]
struct ColorScale {
    lo: f64,
    hi: f64,
}

impl ColorScale {
    /// The scale over `range` (a map's value range, or one shared by a row), `None` without one.
    fn over(range: Option<[f64; 2]>) -> Option<ColorScale> {
        let [lo, hi] = range?;
        if hi > lo {
            Some(ColorScale { lo, hi })
        } else {
            let half = if lo == 0.0 { 0.5 } else { 0.1 * lo.abs() };
            Some(ColorScale { lo: lo - half, hi: hi + half })
        }
    }

    /// Viridis colour of a value (clamped to the scale); `None` for NaN.
    fn color(&self, v: f64) -> Option<RGBColor> {
        if v.is_nan() {
            return None;
        }
        let t = ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        Some(ViridisRGB::get_color(t))
    }
}

/// The colour bar's sizes right of the plot: gap, bar, ticks and labels, description.
struct ColorBar {
    ticks: Ticks,
    labels: Vec<String>,
    gap: u32,
    bar_w: u32,
    tick_len: u32,
    small: u32,
    /// Tick marks and their labels (pixels).
    tick_area: u32,
    /// The whole strip (pixels).
    strip: u32,
}

impl ColorBar {
    /// The colour bar of a map `height` pixels high on `scale`.
    fn layout(map: &Heatmap, scale: Option<ColorScale>, height: u32, theme: &Theme) -> ColorBar {
        let ticks = match scale {
            Some(s) => Ticks::nice(s.lo, s.hi, (height / theme.px(55.0)).clamp(3, 8) as usize, false),
            None => Ticks::none(),
        };
        let labels = ticks.labels();
        let (gap, bar_w, tick_len, small) = (theme.px(14.0), theme.px(18.0), theme.px(5.0), theme.px(5.0));
        let tick_area = tick_len + small + text::max_width(&labels, &theme.tick());
        let desc =
            if map.colorbar_label.is_empty() { 0 } else { 2 * small + text::height(&theme.axis_label()) };
        ColorBar {
            ticks,
            labels,
            gap,
            bar_w,
            tick_len,
            small,
            tick_area,
            strip: gap + bar_w + tick_area + desc,
        }
    }

    /// Draws the bar as tall as the plotting area `plot`, one row of pixels per colour, with
    /// its ticks, labels and description (set smaller when longer than the bar).
    fn draw(
        &self,
        area: &Area<'_>,
        map: &Heatmap,
        scale: Option<ColorScale>,
        plot: &PixelRect,
        theme: &Theme,
    ) -> Result<(), String> {
        let bar = PixelRect {
            left: plot.right + self.gap as i32,
            top: plot.top,
            right: plot.right + (self.gap + self.bar_w) as i32,
            bottom: plot.bottom,
        };
        let rows = (bar.bottom - bar.top).max(1);
        let (lo, hi) = scale.map_or((0.0, 1.0), |s| (s.lo, s.hi));
        let value_at = |row: f64| hi - (hi - lo) * row / f64::from(rows - 1).max(1.0);
        let mask = rgb(MASK_GREY);
        for r in 0..rows {
            let color = scale.and_then(|s| s.color(value_at(f64::from(r)))).unwrap_or(mask);
            area.draw(&PathElement::new(
                vec![(bar.left, bar.top + r), (bar.right - 1, bar.top + r)],
                color.stroke_width(1),
            ))
            .map_err(drawing)?;
        }
        draw_frame(area, &bar, theme)?;
        let (tick_style, tick_line) = (theme.tick(), BLACK.stroke_width(theme.px(1.0)));
        for (&v, label) in self.ticks.values.iter().zip(&self.labels) {
            let y = bar.top + ((hi - v) / (hi - lo) * f64::from(rows - 1)).round() as i32;
            let tick = vec![(bar.right, y), (bar.right + self.tick_len as i32 - 1, y)];
            area.draw(&PathElement::new(tick, tick_line)).map_err(drawing)?;
            let at = (bar.right + (self.tick_len + self.small) as i32, y);
            text::draw(area, label, &tick_style, at, (HPos::Left, VPos::Center), Direction::Right)?;
        }
        if !map.colorbar_label.is_empty() {
            let min_size = theme.tick().font.get_size();
            let fitted =
                text::fit(&map.colorbar_label, &theme.axis_label(), (rows as u32).max(1), 1, min_size);
            let at = (bar.right + (self.tick_area + 2 * self.small) as i32, (bar.top + bar.bottom) / 2);
            text::draw(
                area,
                &map.colorbar_label,
                &fitted.style,
                at,
                (HPos::Center, VPos::Top),
                Direction::Up,
            )?;
        }
        Ok(())
    }
}

/// Draws one heat-map panel filling `area`, coloured over `range` (its own value range, or
/// one shared by the row); returns where its plotting area landed (absolute image coordinates).
fn draw_heatmap(area: &Area<'_>, map: &Heatmap, range: Option<[f64; 2]>) -> Result<PanelLayout, String> {
    let (width, height) = area.dim_in_pixel();
    let theme = Theme::for_panel(width, height);
    let scale = ColorScale::over(range);
    let (x_extent, y_extent) = map.axes_range();
    let legend = map.legend(&theme);
    let block = legend_block(&legend, width as i32, &theme);
    let colorbar = ColorBar::layout(map, scale, height, &theme);
    let spec = AxesSpec {
        caption: &map.title,
        x_label: &map.x_label,
        y_label: &map.y_label,
        x: x_extent,
        y: y_extent,
        x_integer: false,
        y_integer: false,
        x_ticks: None,
        grid: false,
    };
    let axes = build_axes(area, &spec, &theme, colorbar.strip, block.height as u32)?;
    let (mut chart, plot, below) = (axes.chart, axes.plot, axes.below);

    // Cells.
    let [cw, ch] = map.cell_size();
    let mask = rgb(MASK_GREY);
    let cells = (0..map.ny).flat_map(|iy| (0..map.nx).map(move |ix| (ix, iy)));
    chart
        .draw_series(cells.map(|(ix, iy)| {
            let [cx, cy] = map.cell_center(ix, iy);
            let k = iy * map.nx + ix;
            let color = match map.class_of(k) {
                Some(c) => rgb(map.mask_classes[c].color),
                None => scale.and_then(|s| s.color(map.values[k])).unwrap_or(mask),
            };
            Rectangle::new([(cx - 0.5 * cw, cy - 0.5 * ch), (cx + 0.5 * cw, cy + 0.5 * ch)], color.filled())
        }))
        .map_err(drawing)?;

    // Overlays.
    let bounds = Bounds { x: x_extent, y: y_extent };
    draw_outlines(&mut chart, &map.outlines, bounds, &theme)?;
    draw_markers(&mut chart, &map.markers, bounds, &theme)?;
    if map.value_range().is_none() {
        let centre = ((plot.left + plot.right) / 2, (plot.top + plot.bottom) / 2);
        let style = theme.axis_label();
        text::draw(
            area,
            "every cell masked",
            &style,
            centre,
            (HPos::Center, VPos::Center),
            Direction::Right,
        )?;
    }
    draw_frame(area, &plot, &theme)?;
    let centre_x = (plot.left + plot.right) / 2;
    let legend_rect = draw_legend_block(area, &legend, &block, centre_x, below, &theme)?;
    colorbar.draw(area, map, scale, &plot, &theme)?;
    let shift = (axes.plot_absolute.left - plot.left, axes.plot_absolute.top - plot.top);
    Ok(PanelLayout {
        plot: axes.plot_absolute,
        legend: legend_rect.map(|r| r.shifted(shift)),
        legend_labels: legend.into_iter().map(|e| e.label).collect(),
    })
}

/// Checks a row of heat maps and the image size before drawing.
fn validate_row(path: &Path, maps: &[Heatmap], size: (u32, u32)) -> Result<(), PlotError> {
    let invalid = |reason: String| PlotError::InvalidFigure { path: path.to_path_buf(), reason };
    if maps.is_empty() {
        return Err(invalid("no heat map to draw".into()));
    }
    for (i, map) in maps.iter().enumerate() {
        map.validate().map_err(|e| invalid(format!("heat map {i} (\"{}\"): {e}", map.title)))?;
    }
    check_size(path, size, (MIN_PANEL.0 * maps.len() as u32, MIN_PANEL.1))
}

/// Draws heat maps side by side into memory; returns the RGB pixels and each panel's plotting area.
fn draw_row(
    path: &Path,
    maps: &[Heatmap],
    size: (u32, u32),
    scales: ColorScales,
) -> Result<(Vec<u8>, Vec<PanelLayout>), PlotError> {
    validate_row(path, maps, size)?;
    let shared = shared_value_range(maps);
    let mut pixels = Vec::with_capacity(maps.len());
    let buffer = draw_to_buffer(path, size, |root| {
        root.fill(&WHITE).map_err(drawing)?;
        for (panel, map) in root.split_evenly((1, maps.len())).iter().zip(maps) {
            let range = match scales {
                ColorScales::PerPanel => map.value_range(),
                ColorScales::Shared => shared.filter(|_| map.value_range().is_some()),
            };
            pixels.push(draw_heatmap(panel, map, range)?);
        }
        Ok(())
    })?;
    Ok((buffer, pixels))
}

/// Renders a heat map as a PNG file of `size` = (width, height) pixels at `path` (whose name must
/// end in `.png`): viridis cells over the grid, masked cells in their class's colour (or light
/// grey, [`MASK_GREY`]), a colour bar spanning the finite values, axes with ticks and the given
/// descriptions over [`Heatmap::axes_range`] (the cells widened to show every outline whole),
/// outlines and markers on top, the title above and a legend (outlines, then each kind of masked
/// cell present) below the axes, off the data.
pub fn render_heatmap(path: &Path, map: &Heatmap, size: (u32, u32)) -> Result<(), PlotError> {
    render_heatmap_row(path, std::slice::from_ref(map), size)
}

/// Renders several heat maps side by side in one PNG file (like the report's figures, one
/// panel per parameter value), each panel with its own title and colour bar. `size` is the
/// whole image; each panel needs at least 240 x 180 pixels.
pub fn render_heatmap_row(path: &Path, maps: &[Heatmap], size: (u32, u32)) -> Result<(), PlotError> {
    let (buffer, _) = draw_row(path, maps, size, ColorScales::PerPanel)?;
    write_png(path, size, &buffer)
}

/// Where the parts of each panel of a row of heat maps land in a `size` image (the same layout
/// as [`render_heatmap_row`] draws), without writing anything.
pub fn heatmap_row_layout(maps: &[Heatmap], size: (u32, u32)) -> Result<Vec<PanelLayout>, PlotError> {
    Ok(draw_row(Path::new(MEMORY), maps, size, ColorScales::PerPanel)?.1)
}

/// Renders a row of heat maps (as [`render_heatmap_row`]) into memory: `3 * width * height`
/// bytes, RGB, row by row from the top-left pixel. Errors name `<in-memory buffer>`.
pub fn render_heatmap_row_to_buffer(maps: &[Heatmap], size: (u32, u32)) -> Result<Vec<u8>, PlotError> {
    render_heatmap_row_scaled_to_buffer(maps, size, ColorScales::PerPanel)
}

/// Renders a row of heat maps into memory (as [`render_heatmap_row_to_buffer`]) with the colour
/// scales `scales`: each panel its own, or one shared range.
pub fn render_heatmap_row_scaled_to_buffer(
    maps: &[Heatmap],
    size: (u32, u32),
    scales: ColorScales,
) -> Result<Vec<u8>, PlotError> {
    Ok(draw_row(Path::new(MEMORY), maps, size, scales)?.0)
}

/// Renders a heat map into memory instead of a file: the returned buffer holds `3 * width *
/// height` bytes, RGB, row by row from the top-left pixel. Errors name `<in-memory buffer>`.
pub fn render_heatmap_to_buffer(map: &Heatmap, size: (u32, u32)) -> Result<Vec<u8>, PlotError> {
    Ok(draw_row(Path::new(MEMORY), std::slice::from_ref(map), size, ColorScales::PerPanel)?.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20 x 10 ramp over [-1, 1] x [0, 1], optionally with the left half masked.
    fn ramp(mask_left: bool) -> Heatmap {
        let (nx, ny) = (20, 10);
        let values = (0..nx * ny)
            .map(|k| {
                let (ix, iy) = (k % nx, k / nx);
                if mask_left && ix < nx / 2 { f64::NAN } else { (ix + iy) as f64 }
            })
            .collect();
        Heatmap {
            title: "ramp".into(),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            x_range: [-1.0, 1.0],
            y_range: [0.0, 1.0],
            nx,
            ny,
            values,
            colorbar_label: "cost (m)".into(),
            mask: vec![],
            mask_classes: vec![],
            outlines: vec![],
            markers: vec![],
        }
    }

    fn pixel(buffer: &[u8], width: u32, x: i32, y: i32) -> [u8; 3] {
        let i = 3 * (y as usize * width as usize + x as usize);
        [buffer[i], buffer[i + 1], buffer[i + 2]]
    }

    #[test]
    fn cell_centres_span_the_ranges() {
        let map = ramp(false);
        assert_eq!(map.cell_center(0, 0), [-1.0, 0.0]);
        assert_eq!(map.cell_center(19, 9), [1.0, 1.0]);
        let [w, h] = map.cell_size();
        assert!((w - 2.0 / 19.0).abs() < 1e-12 && (h - 1.0 / 9.0).abs() < 1e-12);
        let (x, y) = map.extent();
        assert!((x[0] + 1.0 + w / 2.0).abs() < 1e-12 && (y[1] - 1.0 - h / 2.0).abs() < 1e-12);
    }

    #[test]
    fn masked_cells_are_grey_and_others_are_not() {
        let size = (640, 480);
        let (buffer, areas) =
            draw_row(Path::new(MEMORY), &[ramp(true)], size, ColorScales::PerPanel).unwrap();
        let area = &areas[0].plot;
        let (x0, x1) = (area.left, area.right);
        let ym = (area.top + area.bottom) / 2;
        let quarter = x0 + (x1 - x0) / 4;
        let three_quarters = x0 + 3 * (x1 - x0) / 4;
        assert_eq!(pixel(&buffer, size.0, quarter, ym), MASK_GREY);
        let unmasked = pixel(&buffer, size.0, three_quarters, ym);
        assert_ne!(unmasked, MASK_GREY);
        assert_ne!(unmasked, [255, 255, 255]);
    }

    #[test]
    fn lowest_and_highest_cells_get_the_ends_of_viridis() {
        let size = (640, 480);
        let (buffer, areas) =
            draw_row(Path::new(MEMORY), &[ramp(false)], size, ColorScales::PerPanel).unwrap();
        let area = &areas[0].plot;
        let low = pixel(&buffer, size.0, area.left + 3, area.bottom - 4);
        let high = pixel(&buffer, size.0, area.right - 4, area.top + 3);
        assert_eq!(low, [68, 1, 84]);
        assert_eq!(high, [254, 232, 37]);
    }

    #[test]
    fn degenerate_maps_render() {
        let mut all_nan = ramp(false);
        all_nan.values.iter_mut().for_each(|v| *v = f64::NAN);
        assert!(render_heatmap_to_buffer(&all_nan, (400, 300)).is_ok());
        let mut constant = ramp(false);
        constant.values.iter_mut().for_each(|v| *v = 3.0);
        assert!(render_heatmap_to_buffer(&constant, (400, 300)).is_ok());
        let mut single = ramp(false);
        (single.nx, single.ny, single.values) = (1, 1, vec![0.0]);
        assert!(render_heatmap_to_buffer(&single, (400, 300)).is_ok());
    }

    #[test]
    fn inconsistent_maps_are_refused() {
        let mut short = ramp(false);
        short.values.pop();
        assert!(matches!(render_heatmap_to_buffer(&short, (400, 300)), Err(PlotError::InvalidFigure { .. })));
        let mut flat = ramp(false);
        flat.x_range = [1.0, 1.0];
        assert!(matches!(render_heatmap_to_buffer(&flat, (400, 300)), Err(PlotError::InvalidFigure { .. })));
        assert!(matches!(
            render_heatmap_to_buffer(&ramp(false), (50, 50)),
            Err(PlotError::InvalidFigure { .. })
        ));
    }
}
