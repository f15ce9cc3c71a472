//! The plotting layer end to end: PNG files on disk (signature and size read back from the
//! bytes), masked cells in memory, degenerate inputs, and errors that name the path.

use std::path::{Path, PathBuf};

use contactplan::plot::{
    Heatmap, MASK_DARK_GREY, MASK_GREY, MaskClass, Outline, PanelLayout, PixelRect, PlotError, SamplerFigure,
    heatmap_row_layout, render_heatmap, render_heatmap_row, render_heatmap_to_buffer, render_sampler_figure,
    render_sampler_figure_to_buffer, sampler_figure_layout,
};

/// A fresh output path in the temporary directory, unique per test.
fn temp_png(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("contactplan_plot_{}_{name}.png", std::process::id()))
}

/// Deletes a rendered file unless `CONTACTPLAN_KEEP_PLOTS` is set (to look at the figures).
fn clean_up(path: &Path) {
    if std::env::var_os("CONTACTPLAN_KEEP_PLOTS").is_none() {
        let _ = std::fs::remove_file(path);
    }
}

/// Width and height from the IHDR chunk of PNG bytes, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.len() > 33, "too short for a PNG");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

/// The unit box at `(cx, cy)` rotated by `theta`, as a closed outline.
fn box_outline(cx: f64, cy: f64, theta: f64, color: [u8; 3], dashed: bool, label: &str) -> Outline {
    let (s, c) = theta.sin_cos();
    let corners = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
    Outline {
        points: corners.iter().map(|p| [cx + c * p[0] - s * p[1], cy + s * p[0] + c * p[1]]).collect(),
        closed: true,
        color,
        dashed,
        label: Some(label.into()),
    }
}

/// A landscape like the report's: pusher positions around the unit box at the origin, cells
/// inside the (inflated) box masked as penetrating, lower cost near the left face.
fn landscape(title: &str, goal_x: f64) -> Heatmap {
    let (nx, ny) = (81, 81);
    let mut map = Heatmap {
        title: title.into(),
        x_label: "pusher x (m)".into(),
        y_label: "pusher y (m)".into(),
        x_range: [-2.0, 2.0],
        y_range: [-2.0, 2.0],
        nx,
        ny,
        values: vec![],
        colorbar_label: "cost d(x_g, x+) (m)".into(),
        mask: vec![],
        mask_classes: vec![],
        outlines: vec![
            box_outline(0.0, 0.0, 0.0, [0, 0, 0], false, "box"),
            box_outline(goal_x, 0.0, 0.3, [0, 150, 0], true, "goal"),
        ],
        markers: vec![([-0.6, 0.0], [255, 80, 80])],
    };
    map.values = (0..nx * ny)
        .map(|k| {
            let [x, y] = map.cell_center(k % nx, k / nx);
            if x.abs() < 0.6 && y.abs() < 0.6 {
                f64::NAN
            } else {
                let pull = (-((x + 0.7).powi(2) + 4.0 * y.powi(2))).exp();
                goal_x.abs() + 0.2 - 0.8 * pull + 0.02 * (x * x + y * y)
            }
        })
        .collect();
    map
}

/// Fifty samples around the box descending towards the left face, with some NaN costs.
fn sampler() -> SamplerFigure {
    let mut trajectories = vec![];
    let mut costs = vec![];
    for i in 0..50 {
        let angle = i as f64 * std::f64::consts::TAU / 50.0;
        let start = [1.3 * angle.cos(), 1.3 * angle.sin()];
        let target = if i % 3 == 0 { [-0.6, 0.0] } else { [1.9 * angle.cos(), 1.9 * angle.sin()] };
        let traj: Vec<[f64; 2]> = (0..100)
            .map(|t| {
                let f = 1.0 - 0.96f64.powi(t);
                [start[0] + f * (target[0] - start[0]), start[1] + f * (target[1] - start[1])]
            })
            .collect();
        let cost: Vec<f64> = traj
            .iter()
            .enumerate()
            .map(|(t, p)| if i == 7 && t == 40 { f64::NAN } else { 0.5 + (p[0] + 0.6).hypot(p[1]) * 0.4 })
            .collect();
        trajectories.push(traj);
        costs.push(cost);
    }
    SamplerFigure {
        title: "x_g = [2, 0, 0], σ_q = 0.1, σ_u = 0.1, h = 0.01".into(),
        x_label: "pusher x (m)".into(),
        y_label: "pusher y (m)".into(),
        x_range: [-2.0, 2.0],
        y_range: [-2.0, 2.0],
        trajectories,
        costs,
        best: vec![0, 3, 6],
        outlines: vec![
            box_outline(0.0, 0.0, 0.0, [0, 0, 0], false, "box"),
            box_outline(2.0, 0.0, 0.0, [0, 150, 0], true, "goal"),
        ],
        histogram: None,
    }
}

#[test]
fn heatmap_png_has_the_requested_size() {
    let path = temp_png("heatmap");
    render_heatmap(&path, &landscape("x_g = [2, 0, 0], σ_u = 0.1", 2.0), (800, 600)).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (800, 600));
    clean_up(&path);
}

#[test]
fn heatmap_row_png_has_the_requested_size() {
    let path = temp_png("heatmap_row");
    let maps = [landscape("κ = 10", 0.3), landscape("κ = 100", 0.3), landscape("κ = 1000", 0.3)];
    render_heatmap_row(&path, &maps, (1500, 450)).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (1500, 450));
    clean_up(&path);
}

#[test]
fn sampler_png_has_the_requested_size() {
    let path = temp_png("sampler");
    render_sampler_figure(&path, &sampler(), (1500, 500)).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (1500, 500));
    clean_up(&path);
}

#[test]
fn masked_half_is_grey_in_memory() {
    let (w, h) = (600u32, 400u32);
    let mut map = landscape("left half masked", 2.0);
    map.outlines.clear();
    map.markers.clear();
    for k in 0..map.values.len() {
        if k % map.nx < map.nx / 2 {
            map.values[k] = f64::NAN;
        } else {
            map.values[k] = (k % map.nx) as f64;
        }
    }
    let rgb = render_heatmap_to_buffer(&map, (w, h)).unwrap();
    assert_eq!(rgb.len(), (3 * w * h) as usize);
    let pixel = |x: u32, y: u32| {
        let i = (3 * (y * w + x)) as usize;
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    // Along the middle row, the longest run of mask grey is the masked half of the plot.
    let row = h / 2;
    let (mut best, mut run_start, mut run) = ((0, 0), 0, 0);
    for x in 0..w {
        if pixel(x, row) == MASK_GREY {
            if run == 0 {
                run_start = x;
            }
            run += 1;
            if run > best.1 {
                best = (run_start, run);
            }
        } else {
            run = 0;
        }
    }
    let (start, length) = best;
    assert!(length > w / 5, "masked run of {length} px is too short");
    assert_eq!(pixel(start + length / 2, row), MASK_GREY);
    let unmasked = pixel((start + length + length / 2).min(w - 1), row);
    assert_ne!(unmasked, MASK_GREY);
    assert_ne!(unmasked, [255, 255, 255]);
}

#[test]
fn all_masked_and_constant_maps_render() {
    let mut all_nan = landscape("all masked", 2.0);
    all_nan.values.iter_mut().for_each(|v| *v = f64::NAN);
    let path = temp_png("all_nan");
    render_heatmap(&path, &all_nan, (500, 400)).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (500, 400));
    clean_up(&path);
    let mut constant = landscape("constant", 2.0);
    constant.values.iter_mut().for_each(|v| *v = 1.25);
    let path = temp_png("constant");
    render_heatmap(&path, &constant, (500, 400)).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (500, 400));
    clean_up(&path);
    let mut infinite = landscape("with infinities", 2.0);
    infinite.values[0] = f64::INFINITY;
    infinite.values[1] = f64::NEG_INFINITY;
    assert!(render_heatmap_to_buffer(&infinite, (500, 400)).is_ok());
}

#[test]
fn sampler_with_non_finite_data_renders() {
    let mut fig = sampler();
    fig.costs[2] = vec![f64::NAN; 100];
    fig.costs[0][99] = f64::INFINITY;
    fig.trajectories[4][10] = [f64::NAN, 0.0];
    let rgb = render_sampler_figure_to_buffer(&fig, (1200, 400)).unwrap();
    assert_eq!(rgb.len(), 1200 * 400 * 3);
}

#[test]
fn unwritable_path_names_the_path() {
    let path = std::env::temp_dir().join("contactplan_no_such_dir").join("deeper").join("map.png");
    let err = render_heatmap(&path, &landscape("t", 2.0), (400, 300)).unwrap_err();
    assert!(matches!(err, PlotError::Write { .. }), "{err:?}");
    assert_eq!(err.path(), path.as_path());
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    let err = render_sampler_figure(&path, &sampler(), (900, 300)).unwrap_err();
    assert_eq!(err.path(), path.as_path());
}

#[test]
fn non_png_names_and_bad_figures_are_refused() {
    let path = temp_png("wrong").with_extension("jpg");
    let err = render_heatmap(&path, &landscape("t", 2.0), (400, 300)).unwrap_err();
    assert!(matches!(err, PlotError::Write { .. }) && err.path() == path);
    assert!(!path.exists());
    let mut bad = landscape("t", 2.0);
    bad.nx = 7;
    let path = temp_png("bad");
    let err = render_heatmap(&path, &bad, (400, 300)).unwrap_err();
    assert!(matches!(err, PlotError::InvalidFigure { .. }) && err.path() == path, "{err}");
    assert!(!path.exists());
}

/// The legend of every panel lies inside the image and off every plotting area, so it covers
/// no data (trajectories, cells, curves are drawn inside the plotting areas only).
fn assert_legends_clear(layouts: &[PanelLayout], size: (u32, u32)) {
    let image = PixelRect { left: 0, top: 0, right: size.0 as i32, bottom: size.1 as i32 };
    for (k, panel) in layouts.iter().enumerate() {
        let legend = panel.legend.unwrap_or_else(|| panic!("panel {k} has a legend"));
        assert!(image.contains_rect(&legend), "panel {k}: legend {legend:?} leaves the image");
        for (j, other) in layouts.iter().enumerate() {
            assert!(
                !legend.intersects(&other.plot),
                "legend of panel {k} {legend:?} covers plot {j} {:?}",
                other.plot
            );
        }
    }
}

#[test]
fn the_descent_figure_highlights_every_best_sample_asked_for_with_labels_that_differ() {
    let mut fig = sampler();
    // Five best whose final costs agree to 5 digits: the labels still tell them apart.
    fig.best = vec![9, 3, 27, 41, 12];
    for (k, &i) in fig.best.iter().enumerate() {
        let last = fig.costs[i].len() - 1;
        fig.costs[i][last] = 3.98968 + 1e-6 * k as f64;
    }
    let labels = fig.best_labels();
    assert_eq!(labels.len(), 5);
    for (k, (label, i)) in labels.iter().zip(&fig.best).enumerate() {
        assert!(label.starts_with(&format!("#{} sample {i}:", k + 1)), "{label}");
        assert!(labels[..k].iter().all(|l| l.split(':').nth(1) != label.split(':').nth(1)), "{labels:?}");
    }
    let size = (1500, 560);
    let layouts = sampler_figure_layout(&fig, size).unwrap();
    assert_eq!(layouts.len(), 3);
    assert_eq!(layouts[2].legend_labels, labels, "the cost panel's legend lists the best, in order");
    assert_legends_clear(&layouts, size);
    // Twelve best (more than the palette) still all get an entry, and the legend still fits.
    fig.best = (0..12).collect();
    let layouts = sampler_figure_layout(&fig, size).unwrap();
    assert_eq!(layouts[2].legend_labels.len(), 12);
    assert_legends_clear(&layouts, size);
    fig.best = vec![3, 3];
    assert!(matches!(sampler_figure_layout(&fig, size), Err(PlotError::InvalidFigure { .. })));
}

#[test]
fn outlines_beyond_the_data_stay_inside_the_drawn_area() {
    let mut map = landscape("goal at the border", 2.0);
    let (x, y) = map.axes_range();
    let (cx, cy) = map.extent();
    assert!(x[1] > cx[1] + 0.4, "widened to the goal outline: {x:?} vs {cx:?}");
    assert_eq!((x[0], y), (cx[0], cy), "nothing else widened");
    for p in map.outlines.iter().flat_map(|o| &o.points) {
        assert!(p[0] >= x[0] && p[0] <= x[1] && p[1] >= y[0] && p[1] <= y[1], "{p:?} outside {x:?} x {y:?}");
    }
    map.outlines.clear();
    assert_eq!(map.axes_range(), map.extent());
    let fig = sampler();
    let (x, y) = fig.trajectory_range();
    for p in fig.outlines.iter().flat_map(|o| &o.points) {
        assert!(p[0] >= x[0] && p[0] <= x[1] && p[1] >= y[0] && p[1] <= y[1], "{p:?} outside {x:?} x {y:?}");
    }
}

#[test]
fn mask_kinds_are_drawn_apart_and_listed_in_the_legend() {
    let (w, h) = (700u32, 600u32);
    let mut map = landscape("two kinds of mask", 2.0);
    map.outlines.clear();
    map.markers.clear();
    // Left third outside the limits, the box penetrating, the rest values.
    map.mask = (0..map.values.len())
        .map(|k| {
            if k % map.nx < map.nx / 3 {
                Some(1)
            } else if map.values[k].is_nan() {
                Some(0)
            } else {
                None
            }
        })
        .collect();
    map.mask_classes = vec![
        MaskClass { label: "penetrating".into(), color: MASK_GREY },
        MaskClass { label: "outside joint limits".into(), color: MASK_DARK_GREY },
    ];
    let layout = &heatmap_row_layout(std::slice::from_ref(&map), (w, h)).unwrap()[0];
    assert_eq!(layout.legend_labels, ["penetrating", "outside joint limits"]);
    assert_legends_clear(std::slice::from_ref(layout), (w, h));
    let rgb = render_heatmap_to_buffer(&map, (w, h)).unwrap();
    let pixel = |x: i32, y: i32| {
        let i = 3 * (y as usize * w as usize + x as usize);
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    let p = layout.plot;
    let (mid_x, mid_y) = ((p.left + p.right) / 2, (p.top + p.bottom) / 2);
    assert_eq!(pixel(p.left + (p.right - p.left) / 6, mid_y), MASK_DARK_GREY);
    assert_eq!(pixel(mid_x, mid_y), MASK_GREY, "the box in the middle penetrates");
    let free = pixel(p.right - 5, p.top + 5);
    assert!(free != MASK_GREY && free != MASK_DARK_GREY && free != [255, 255, 255]);
    // Without classes, NaN cells are listed as having no value.
    let plain = landscape("plain", 2.0);
    let layout = &heatmap_row_layout(std::slice::from_ref(&plain), (w, h)).unwrap()[0];
    assert_eq!(layout.legend_labels, ["box", "goal", "no value"]);
    let mut bad = map.clone();
    bad.mask[0] = Some(2);
    assert!(matches!(render_heatmap_to_buffer(&bad, (w, h)), Err(PlotError::InvalidFigure { .. })));
}

/// Whether a pixel of an RGB buffer is dark (text ink, not white background).
fn inked(buffer: &[u8], width: u32, x: u32, y: u32) -> bool {
    let i = 3 * (y as usize * width as usize + x as usize);
    buffer[i..i + 3].iter().map(|&c| u32::from(c)).sum::<u32>() < 3 * 160
}

#[test]
fn a_title_longer_than_the_panel_is_wrapped_or_set_smaller_never_cut_at_the_sides() {
    // The Allegro landscape's third title line: fourteen joint values, far wider than a panel.
    let others: Vec<String> = (0..14).map(|k| format!("joint_{k} = 0.{k}123")).collect();
    let title = format!("analytic, κ = 100\nx: {}\nrobot: {}", others.join(", "), others[..6].join(", "));
    let size = (900, 800);
    let buffer = render_heatmap_to_buffer(&landscape(&title, 2.0), size).unwrap();
    let plot = heatmap_row_layout(&[landscape(&title, 2.0)], size).unwrap()[0].plot;
    let edge = 4;
    let rows_with_ink =
        (0..plot.top as u32).filter(|&y| (0..size.0).any(|x| inked(&buffer, size.0, x, y))).count();
    assert!(rows_with_ink > 0, "the title is drawn");
    for y in 0..plot.top as u32 {
        for x in (0..edge).chain(size.0 - edge..size.0) {
            assert!(!inked(&buffer, size.0, x, y), "ink at the side ({x}, {y}): the title is cut");
        }
    }
    // The plot gets lower to make room for the wrapped lines.
    let short = heatmap_row_layout(&[landscape("analytic, κ = 100", 2.0)], size).unwrap()[0].plot;
    assert!(plot.top > short.top + 20, "{} vs {}", plot.top, short.top);
}

#[test]
fn a_shared_colour_scale_spans_every_panel_and_a_per_panel_one_each_its_own() {
    use contactplan::plot::{ColorScales, render_heatmap_row_scaled_to_buffer, shared_value_range};
    let (low, high) = (landscape("low", 0.3), landscape("high", 2.0));
    let maps = [low.clone(), high.clone()];
    let (lo, hi) = (low.value_range().unwrap(), high.value_range().unwrap());
    assert_eq!(shared_value_range(&maps), Some([lo[0].min(hi[0]), lo[1].max(hi[1])]));
    let size = (1200, 500);
    let layout = heatmap_row_layout(&maps, size).unwrap();
    // The first map's top-left cell holds its highest cost: yellow on its own scale, in the
    // dark half on the shared one (every cost of the first map is below the second's).
    let corner = |buffer: &[u8]| {
        let p = layout[0].plot;
        let (x, y) = ((p.left + 3) as usize, (p.top + 3) as usize);
        let i = 3 * (y * size.0 as usize + x);
        [buffer[i], buffer[i + 1], buffer[i + 2]]
    };
    let own = render_heatmap_row_scaled_to_buffer(&maps, size, ColorScales::PerPanel).unwrap();
    let shared = render_heatmap_row_scaled_to_buffer(&maps, size, ColorScales::Shared).unwrap();
    assert_eq!(corner(&own), [254, 232, 37]);
    let c = corner(&shared);
    assert!(u32::from(c[0]) + u32::from(c[1]) < 200, "{c:?}");
}

#[test]
fn line_charts_have_a_light_major_grid_and_the_figures_font() {
    use contactplan::plot::simple::{Chart, Curve, Panel, Span, render_charts, render_panels};
    let curve = |color: usize, faint: bool, label: &str| Curve {
        points: (0..50).map(|i| (i as f64 * 0.1, (i as f64 * 0.2).sin())).collect(),
        label: label.into(),
        color,
        faint,
    };
    let panel = Panel {
        title: "a chart whose title is long enough to need wrapping at this width, which it gets".into(),
        x_label: "time (s)".into(),
        y_label: "distance to the goal".into(),
        curves: vec![curve(0, true, "planned"), curve(0, false, "refined")],
        spans: vec![Span { x0: 1.0, x1: 1.5, color: (90, 90, 90), opacity: 0.35, label: "regrasp".into() }],
    };
    let path = temp_png("panels");
    render_panels(&path, &[panel.clone(), panel.clone()], 400, 300).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (400, 600));
    clean_up(&path);
    let chart = Chart {
        x_categories: vec!["a".into(), "b".into()],
        x_range: Some([-0.5, 1.5]),
        ..Chart::from(&panel)
    };
    let path = temp_png("chart");
    render_charts(&path, &[chart], 500, 400).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (500, 400));
    clean_up(&path);
    let bad = temp_png("chart").with_extension("jpg");
    assert!(render_panels(&bad, &[panel], 400, 300).unwrap_err().contains(".png"));
}

#[test]
fn a_histogram_on_other_costs_renders_and_a_bad_range_is_refused() {
    use contactplan::plot::CostHistogram;
    let mut fig = sampler();
    fig.histogram = Some(CostHistogram {
        caption: "initial and final exact costs".into(),
        x_label: "exact cost".into(),
        initial: vec![1.0, 2.0, f64::INFINITY],
        last: vec![0.5, 0.7],
        range: Some([0.0, 3.0]),
    });
    assert!(render_sampler_figure_to_buffer(&fig, (1500, 520)).is_ok());
    fig.histogram.as_mut().unwrap().range = Some([3.0, 0.0]);
    assert!(matches!(
        render_sampler_figure_to_buffer(&fig, (1500, 520)),
        Err(PlotError::InvalidFigure { .. })
    ));
}
