//! Plain plotters charts (line plots with legends) with the embedded font: the experiment's
//! curves and the refinement's before/after figure.

use plotters::prelude::*;

/// The text font (DejaVu Sans, embedded: no system font needed).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font as plotters' `sans-serif` (once per process).
pub fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the embedded font could not be parsed".to_string())
    })
    .clone()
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
    /// Shaded vertical bands behind the curves (none: an empty list).
    pub bands: Vec<Band>,
}

/// A shaded vertical band of a [`Panel`], behind its curves: a span of the horizontal axis
/// marked (the refinement figure's regrasps and transition motions). Bands with the same label
/// share one legend entry.
#[derive(Clone, Debug)]
pub struct Band {
    /// Left end.
    pub x0: f64,
    /// Right end.
    pub x1: f64,
    /// Colour (red, green, blue).
    pub color: (u8, u8, u8),
    /// Opacity of the fill, in (0, 1].
    pub opacity: f64,
    /// Legend label (empty: no legend entry).
    pub label: String,
}

/// Draws `panels` stacked vertically into the PNG `path`, `width` x `height_each` pixels each.
pub fn render_panels(
    path: &std::path::Path,
    panels: &[Panel],
    width: u32,
    height_each: u32,
) -> Result<(), String> {
    register_font()?;
    let err = |e: &dyn std::fmt::Debug| format!("{}: cannot draw: {e:?}", path.display());
    let root =
        BitMapBackend::new(path, (width, height_each * panels.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    for (area, p) in root.split_evenly((panels.len().max(1), 1)).iter().zip(panels) {
        let pts =
            p.curves.iter().flat_map(|c| c.points.iter()).filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in pts {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(&p.x_label)
            .y_desc(&p.y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        let mut labelled = false;
        labelled |= draw_bands(&mut chart, &p.bands, (y0 - pad, y1 + pad)).map_err(|e| err(&e))?;
        for c in &p.curves {
            let color = COLORS[c.color % COLORS.len()];
            let style = if c.faint { color.mix(0.45).stroke_width(1) } else { color.stroke_width(2) };
            let series = chart
                .draw_series(std::iter::once(PathElement::new(c.points.clone(), style)))
                .map_err(|e| err(&e))?;
            if !c.label.is_empty() {
                labelled = true;
                series
                    .label(c.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
        if labelled {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Draws `bands` over the vertical range `y` of `chart`; whether one has a legend label.
fn draw_bands<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    bands: &[Band],
    (y0, y1): (f64, f64),
) -> Result<bool, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut labels = std::collections::BTreeSet::new();
    for b in bands {
        let (r, g, bl) = b.color;
        let style = RGBColor(r, g, bl).mix(b.opacity).filled();
        let series = chart.draw_series(std::iter::once(Rectangle::new([(b.x0, y0), (b.x1, y1)], style)))?;
        if !b.label.is_empty() && labels.insert(b.label.clone()) {
            series
                .label(b.label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style));
        }
    }
    Ok(!labels.is_empty())
}
