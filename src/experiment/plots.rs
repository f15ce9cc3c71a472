//! The experiment's PNG plots: per task, the closest distance to the goal against iteration of
//! each planner variant (mean over seeds with a band of one standard deviation, as in Pang et al.
//! Fig. 11), or the n-best metric of each sampler variant (median with the interquartile range).

use super::summary::{Group, Summary};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

use crate::plot::simple::{COLORS, register_font};

/// A file-name-safe version of a label.
pub fn file_label(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("{}: cannot draw: {e:?}", path.display())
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
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{task}: closest distance to the goal (mean, band: +-1 std over seeds)"),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .x_label_formatter(&|x| format!("{}", x.round() as i64))
        .y_desc("closest distance to the goal")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(err(path))?;
    for (k, (name, c)) in curves.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let mut band: Vec<(f64, f64)> = c
            .iterations
            .iter()
            .zip(c.mean.iter().zip(&c.std))
            .map(|(&i, (m, s))| (i as f64, m + s))
            .collect();
        band.extend(
            c.iterations
                .iter()
                .zip(c.mean.iter().zip(&c.std))
                .rev()
                .map(|(&i, (m, s))| (i as f64, (m - s).max(0.0))),
        );
        chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.18)))).map_err(err(path))?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                c.iterations.iter().zip(&c.mean).map(|(&i, &m)| (i as f64, m)).collect::<Vec<_>>(),
                color.stroke_width(2),
            )))
            .map_err(err(path))?
            .label(name.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend_and_present(&mut chart, &root, path)
}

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
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let labels: Vec<String> = gs.iter().map(|g| g.variant.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{task}: n-best metric (median, bars: interquartile range)"), ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..y_max)
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_labels(n.max(1))
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .y_desc("n-best metric (cost after the capped command)")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .disable_x_mesh()
        .draw()
        .map_err(err(path))?;
    for (k, (what, off)) in [("smoothed", -0.12), ("exact", 0.12)].into_iter().enumerate() {
        let color = COLORS[k];
        let pts: Vec<(f64, f64, f64, f64)> = gs
            .iter()
            .enumerate()
            .filter_map(|(i, g)| {
                let s = if k == 0 { g.metric_smoothed.as_ref() } else { g.metric_exact.as_ref() }?;
                Some((i as f64 + off, s.median?, s.q1?, s.q3?))
            })
            .collect();
        chart
            .draw_series(
                pts.iter()
                    .map(|&(x, _, q1, q3)| PathElement::new(vec![(x, q1), (x, q3)], color.stroke_width(2))),
            )
            .map_err(err(path))?;
        chart
            .draw_series(pts.iter().map(|&(x, m, _, _)| Circle::new((x, m), 5, color.filled())))
            .map_err(err(path))?
            .label(what)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
    }
    legend_and_present(&mut chart, &root, path)
}

/// Draws the series legend of `chart` and writes `root` to `path`.
fn legend_and_present<'a, 'b: 'a>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    root: &DrawingArea<BitMapBackend<'b>, Shift>,
    path: &Path,
) -> Result<bool, String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err(path))?;
    root.present().map_err(err(path))?;
    Ok(true)
}
