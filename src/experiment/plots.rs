//! The experiment's PNG plots: per task, the closest distance to the goal against iteration of
//! each planner variant (mean over seeds with a band of one standard deviation, as in Pang et al.
//! Fig. 11), or the n-best metric of each sampler variant (median with the interquartile range).

use super::summary::{Group, Summary};
use std::path::Path;

use crate::plot::simple::{Band, Chart, Curve, Point, register_font, render_charts};

/// A file-name-safe version of a label.
pub fn file_label(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

/// Draws the plots of `s` into `dir`; returns the file names written.
pub fn draw(s: &Summary, dir: &Path) -> Result<Vec<String>, String> {
    register_font()?;
    let mut tasks: Vec<&str> = Vec::new();
    for g in &s.groups {
        if !tasks.contains(&g.task.as_str()) {
            tasks.push(&g.task);
        }
    }
    let mut written = Vec::new();
    for task in tasks {
        let gs: Vec<&Group> = s.groups.iter().filter(|g| g.task == task).collect();
        if s.kind == "planner" {
            let name = format!("curve-{}.png", file_label(task));
            if curve_plot(&dir.join(&name), task, &gs)? {
                written.push(name);
            }
        } else {
            let name = format!("metric-{}.png", file_label(task));
            if metric_plot(&dir.join(&name), task, &gs)? {
                written.push(name);
            }
        }
    }
    Ok(written)
}

/// The closest distance to the goal against iteration of each planner variant: the mean over
/// seeds with a band of one standard deviation.
fn curve_plot(path: &Path, task: &str, gs: &[&Group]) -> Result<bool, String> {
    let curves: Vec<(&str, &super::summary::Curve)> = gs
        .iter()
        .filter_map(|g| g.curve.as_ref().map(|c| (g.variant.as_str(), c)))
        .filter(|(_, c)| !c.iterations.is_empty())
        .collect();
    if curves.is_empty() {
        return Ok(false);
    }
    let x_max =
        curves.iter().filter_map(|(_, c)| c.iterations.last()).copied().max().unwrap_or(1).max(1) as f64;
    let y_max = curves
        .iter()
        .flat_map(|(_, c)| c.mean.iter().zip(&c.std).map(|(m, s)| m + s))
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.05;
    let mut chart = Chart {
        title: format!("{task}: closest distance to the goal (mean, band: +-1 std over seeds)"),
        x_label: "iteration".into(),
        y_label: "closest distance to the goal".into(),
        x_range: Some([0.0, x_max]),
        y_range: Some([0.0, y_max]),
        x_integer: true,
        ..Chart::default()
    };
    for (k, (name, c)) in curves.iter().enumerate() {
        let at = |f: &dyn Fn(f64, f64) -> f64| -> Vec<(f64, f64)> {
            c.iterations
                .iter()
                .zip(c.mean.iter().zip(&c.std))
                .map(|(&i, (&m, &s))| (i as f64, f(m, s)))
                .collect()
        };
        chart.bands.push(Band { upper: at(&|m, s| m + s), lower: at(&|m, s| (m - s).max(0.0)), color: k });
        chart.curves.push(Curve { points: at(&|m, _| m), label: name.to_string(), color: k, faint: false });
    }
    render_charts(path, &[chart], 900, 600)?;
    Ok(true)
}

/// The n-best metric of each sampler variant, smoothed and exact: the median over seeds with a
/// bar over the interquartile range.
fn metric_plot(path: &Path, task: &str, gs: &[&Group]) -> Result<bool, String> {
    let vals: Vec<(f64, f64, f64)> = gs
        .iter()
        .flat_map(|g| [&g.metric_smoothed, &g.metric_exact])
        .filter_map(|s| s.as_ref())
        .filter_map(|s| Some((s.median?, s.q1?, s.q3?)))
        .collect();
    if vals.is_empty() {
        return Ok(false);
    }
    let y_max = vals.iter().map(|v| v.2).fold(0.0f64, f64::max).max(1e-9) * 1.1;
    let n = gs.len();
    let mut chart = Chart {
        title: format!("{task}: n-best metric (median, bars: interquartile range)"),
        y_label: "n-best metric (cost after the capped command)".into(),
        x_range: Some([-0.5, n as f64 - 0.5]),
        y_range: Some([0.0, y_max]),
        x_categories: gs.iter().map(|g| g.variant.clone()).collect(),
        ..Chart::default()
    };
    for (k, (what, off)) in [("smoothed", -0.12), ("exact", 0.12)].into_iter().enumerate() {
        for (i, g) in gs.iter().enumerate() {
            let stats = if k == 0 { g.metric_smoothed.as_ref() } else { g.metric_exact.as_ref() };
            if let Some((m, q1, q3)) = stats.and_then(|s| Some((s.median?, s.q1?, s.q3?))) {
                chart.points.push(Point {
                    at: (i as f64 + off, m),
                    bar: Some([q1, q3]),
                    color: k,
                    label: what.into(),
                });
            }
        }
    }
    render_charts(path, &[chart], 900, 600)?;
    Ok(true)
}
