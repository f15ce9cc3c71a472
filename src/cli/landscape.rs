//! `contactplan landscape`: cost landscapes over two robot coordinates (report Figs. 1-5, 10-12).

use super::common::{
    finite_or_null, load_task, named, object_and_goal_outlines, object_pose, parse_vec,
    plane_translation_axes, print_json, progress_bar, robot_unit, with_threads,
};
use super::format::{num, vector};
use anyhow::{Context, Result, anyhow};
use contactplan::landscape::{
    CellAggregation, CellState, Landscape, LandscapeError, LandscapeMethod, LandscapeSpec, compute,
};
use contactplan::model::Model;
use contactplan::plot::{Heatmap, MASK_DARK_GREY, MASK_GREY, MaskClass, Outline, render_heatmap};
use contactplan::sampler::Method;
use contactplan::task::Task;
use serde_json::{Value, json};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `contactplan landscape`.
#[derive(clap::Args, Debug)]
pub struct LandscapeArgs {
    /// Task file (or `planar_pushing` / `planar_hand`) [default: planar_pushing].
    #[arg(long)]
    task: Option<PathBuf>,
    /// Object pose x, comma-separated [default: the object part of the task file's [query] start].
    #[arg(long, allow_hyphen_values = true)]
    x: Option<String>,
    /// The goal: --goal, --goal-rpy or --goal-points.
    #[command(flatten)]
    goal: super::common::GoalArgs,
    /// Cost of each cell: `analytic` (the goal cost after one smoothed step with the command u = q,
    /// at --kappa) or `randomized` (the mean or soft-min goal cost after exact rollouts of u = q +
    /// w, w ~ N(0, sigma_u^2), --samples per cell).
    #[arg(long, value_parser = named::<Method>(Method::NAMES), default_value = "analytic")]
    method: Method,
    /// Barrier weight, analytic [default: the task file's [sampler] kappa].
    #[arg(long, allow_hyphen_values = true)]
    kappa: Option<f64>,
    /// Command perturbation standard deviation, randomized (m or rad) [default: the task file's
    /// [sampler] sigma_u].
    #[arg(long, allow_hyphen_values = true)]
    sigma_u: Option<f64>,
    /// Commands per cell (randomized).
    #[arg(long, default_value_t = 100)]
    samples: usize,
    /// Sub-steps per rollout, randomized [default: the task file's [sampler] increments].
    #[arg(long)]
    increments: Option<usize>,
    /// Aggregation of the rolled-out costs (randomized).
    #[arg(long, value_parser = named::<CellAggregation>(CellAggregation::NAMES), default_value = "mean")]
    aggregation: CellAggregation,
    /// Cells per axis.
    #[arg(long, default_value_t = 100)]
    resolution: usize,
    /// The two robot coordinates of the grid, by name or robot index [default: the first two].
    #[arg(long)]
    axes: Option<String>,
    /// The robot configuration the other coordinates keep, comma-separated, each value within its
    /// joint limits (the two axis entries are overwritten) [default: the robot part of the task
    /// file's [query] start].
    #[arg(long, allow_hyphen_values = true)]
    fixed: Option<String>,
    /// Range of the horizontal axis `lo,hi` [default: the task file's [sampler] workspace,
    /// widened to show the object and goal outlines whole].
    #[arg(long, allow_hyphen_values = true)]
    range_x: Option<String>,
    /// Range of the vertical axis `lo,hi` [default: the task file's [sampler] workspace,
    /// widened to show the object and goal outlines whole].
    #[arg(long, allow_hyphen_values = true)]
    range_y: Option<String>,
    /// Rescale the costs to [0, 1] (min-max over the cells with a value; report roadmap item 3),
    /// in the picture, the CSV and the JSON; a constant landscape becomes all zeros.
    #[arg(long)]
    normalize: bool,
    /// Seed of the randomized commands.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads, >= 1 [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Output PNG heat map (required); its folder must exist.
    #[arg(long)]
    out: PathBuf,
    /// Also write the numbers as CSV (columns x, y, cost, cell: value / penetrating /
    /// outside_limits / failed); its folder must exist [default: no CSV].
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Print the numbers and a summary as one JSON object: `values[i][j]` is the cost at
    /// (xs[j], ys[i]), one row per ys value from the bottom, null where masked (field `layout`).
    #[arg(long)]
    json: bool,
    /// No progress bar and no hints: only results and errors.
    #[arg(long, short)]
    quiet: bool,
}

fn range(flag: &str, text: Option<&str>, default: [f64; 2]) -> Result<[f64; 2]> {
    match text {
        None => Ok(default),
        Some(t) => {
            let v = parse_vec(flag, t, Some((2, "lo,hi")))?;
            if v[0] >= v[1] {
                return Err(anyhow!("{flag} = {t:?}: lo must be below hi"));
            }
            Ok([v[0], v[1]])
        }
    }
}

pub fn run(a: LandscapeArgs) -> Result<()> {
    // Outputs first: a bad path fails before any work.
    super::common::set_quiet(a.quiet);
    super::output::check_output("--out", &a.out)?;
    super::output::check_optional("--csv", a.csv.as_deref())?;
    super::common::check_threads(a.threads)?;
    let mut task = load_task(a.task.as_deref())?;
    let x = object_pose(&task, "--x", a.x.as_deref(), &task.query.start[..task.model.n_u_obj])?;
    let goal_pose = a.goal.apply(&mut task)?;
    let m = &task.model;
    if m.n_a < 2 {
        return Err(anyhow!("--task {}: a landscape needs two robot coordinates", task.origin));
    }
    let names = m.coordinate_names();
    let robot_names = &names[m.n_u_obj..];
    let axes = parse_axes(a.axes.as_deref(), robot_names)?;
    let base = match a.fixed.as_deref() {
        None => task.query.start[m.n_u_obj..].to_vec(),
        Some(t) => parse_vec("--fixed", t, Some((m.n_a, &robot_names.join(", "))))?,
    };
    // Axes in metres when both are translations along the plane axes (the pusher): then the
    // object outline and the goal pose are drawn in the same coordinates, and the default ranges
    // (the sampler workspace) widen to show both outlines whole.
    let outlines = outlines_for(m, axes, &x, &goal_pose, &base);
    let ws = default_ranges(&task, &x, axes, &outlines);
    let ranges =
        [range("--range-x", a.range_x.as_deref(), ws[0])?, range("--range-y", a.range_y.as_deref(), ws[1])?];
    if a.resolution < 2 || a.resolution > 2000 {
        return Err(anyhow!("--resolution = {}: must be in [2, 2000]", a.resolution));
    }
    let method = method_from(&a, &task)?;
    let spec = LandscapeSpec {
        axes,
        ranges,
        resolution: a.resolution,
        base,
        method,
        seed: a.seed,
        margin: task.sampler.margin,
    };
    validate_spec(&spec, m, a.fixed.is_some())?;
    let goal = task.goal_cost(&goal_pose);
    let pb = progress_bar(a.resolution as u64, "landscape");
    let land = with_threads(a.threads, || compute(m, &task.dynamics, &x, &goal, &spec, Some(&|| pb.inc(1))))?;
    pb.finish_and_clear();
    let land = land.map_err(|e| anyhow!("{e}"))?;
    let (xn, yn) = (&robot_names[axes[0]], &robot_names[axes[1]]);
    if land.finite_cells() == 0 {
        let limits = m.robot_limits();
        return Err(no_value_error(&land, (xn, yn), ranges, [limits[axes[0]], limits[axes[1]]], &x));
    }
    let raw_range = finite_range(&land.values);
    // The lowest cell and its cost before any rescaling.
    let minimum = land.minimum();
    let land = if a.normalize { land.normalized() } else { land };
    if a.normalize && land.is_constant() {
        super::common::hint("--normalize: every cell has the same cost; the rescaled landscape is all zeros");
    }
    let title = title(m, &spec, &x, &goal_pose, a.normalize);
    let map = heatmap(m, &land, axes, title.clone(), outlines, a.normalize);
    render_heatmap(&a.out, &map, (900, 800)).map_err(|e| anyhow!("{e}"))?;
    if let Some(p) = &a.csv {
        write_csv(p, &land, (xn, yn))?;
    }
    let done = Done { axes: (xn, yn), x, goal_pose, spec, title, raw_range, minimum };
    if a.json {
        print_landscape_json(&a, &land, &done)
    } else {
        print_landscape_text(&a, &land, &done)
    }
    // `wrote PATH` is said once for every checked output (cli::output::report_written).
    Ok(())
}

/// `--axes`: two different robot coordinates, by name or robot index (default: the first two).
fn parse_axes(text: Option<&str>, robot_names: &[String]) -> Result<[usize; 2]> {
    let Some(t) = text else { return Ok([0, 1]) };
    let parts: Vec<&str> = t.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(anyhow!("--axes = {t:?}: expected two robot coordinates (names or indices)"));
    }
    let mut r = [0; 2];
    for (k, p) in parts.iter().enumerate() {
        r[k] = match robot_names.iter().position(|n| n == p) {
            Some(i) => i,
            None => p.parse::<usize>().ok().filter(|i| *i < robot_names.len()).ok_or_else(|| {
                anyhow!("--axes = {t:?}: `{p}` is no robot coordinate (one of {})", robot_names.join(", "))
            })?,
        };
    }
    if r[0] == r[1] {
        return Err(anyhow!("--axes = {t:?}: the two axes must differ"));
    }
    Ok(r)
}

/// The cost of a cell from `--method` and its parameters (flags over the task's `[sampler]`).
fn method_from(a: &LandscapeArgs, task: &Task) -> Result<LandscapeMethod> {
    Ok(match a.method {
        Method::Analytic => {
            let kappa = a.kappa.unwrap_or(task.sampler.kappa);
            if !(kappa.is_finite() && kappa > 0.0) {
                return Err(anyhow!("--kappa = {kappa}: must be finite and > 0"));
            }
            LandscapeMethod::Analytic { kappa }
        }
        Method::Randomized => {
            let sigma_u = a.sigma_u.unwrap_or(task.sampler.sigma_u);
            if !(sigma_u.is_finite() && sigma_u > 0.0) {
                return Err(anyhow!("--sigma-u = {sigma_u}: must be finite and > 0"));
            }
            let increments = a.increments.unwrap_or(task.sampler.increments);
            if a.samples == 0 || increments == 0 {
                return Err(anyhow!("--samples and --increments must be >= 1"));
            }
            LandscapeMethod::Randomized {
                sigma_u,
                samples: a.samples,
                increments,
                aggregation: a.aggregation,
            }
        }
    })
}

/// Checks the spec against the model; a fixed coordinate outside its limits names `--fixed` (or
/// the task's start, without `--fixed`).
fn validate_spec(spec: &LandscapeSpec, m: &Model, fixed_flag: bool) -> Result<()> {
    spec.validate(m).map_err(|e| match e {
        LandscapeError::FixedOutsideLimits { coordinate, value, limits } => {
            let from = if fixed_flag { "--fixed" } else { "the task's start" };
            anyhow!(
                "{from}: {coordinate} = {} is outside its joint limits [{}, {}]",
                num(value),
                num(limits[0]),
                num(limits[1])
            )
        }
        e => anyhow!("{e}"),
    })
}

/// The picture's title: the method, the object and goal poses, the fixed coordinates, the
/// rescaling.
fn title(m: &Model, spec: &LandscapeSpec, x: &[f64], goal_pose: &[f64], normalize: bool) -> String {
    let names = m.coordinate_names();
    let robot_names = &names[m.n_u_obj..];
    let fixed: Vec<String> = (0..m.n_a)
        .filter(|k| !spec.axes.contains(k))
        .map(|k| format!("{} = {}", robot_names[k], num(spec.base[k])))
        .collect();
    let mut title =
        format!("{}\nobject {} → goal {}", method_title(&spec.method), vector(x), vector(goal_pose));
    if !fixed.is_empty() {
        title.push_str(&format!("\nfixed {}", fixed.join(", ")));
    }
    if normalize {
        title.push_str("\nnormalized: (cost - min) / (max - min) over the cells with a value");
    }
    title
}

/// Writes `--csv`: one row per cell (`x, y, cost, cell`), the cost empty where the cell has no
/// value.
fn write_csv(p: &std::path::Path, land: &Landscape, (xn, yn): (&str, &str)) -> Result<()> {
    let f =
        std::fs::File::create(p).with_context(|| format!("--csv {}: cannot create the file", p.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "{xn},{yn},cost,cell")?;
    let nx = land.xs.len();
    for (iy, y) in land.ys.iter().enumerate() {
        for (ix, xv) in land.xs.iter().enumerate() {
            let k = iy * nx + ix;
            let v = land.values[k];
            let state = cell_name(land.cells[k]);
            if v.is_finite() {
                writeln!(w, "{xv},{y},{v},{state}")?
            } else {
                writeln!(w, "{xv},{y},,{state}")?
            }
        }
    }
    w.flush().with_context(|| format!("--csv {}: cannot write the file", p.display()))?;
    Ok(())
}

/// A computed landscape's context for the report.
struct Done<'a> {
    axes: (&'a str, &'a str),
    x: Vec<f64>,
    goal_pose: Vec<f64>,
    spec: LandscapeSpec,
    title: String,
    /// The cost range before any rescaling.
    raw_range: (f64, f64),
    /// The lowest cell and its cost before any rescaling.
    minimum: Option<([f64; 2], f64)>,
}

/// The landscape as one JSON object: the numbers, the cells, the summary.
fn print_landscape_json(a: &LandscapeArgs, land: &Landscape, d: &Done) {
    let (xn, yn) = d.axes;
    let n = a.resolution;
    let (lo, hi) = finite_range(&land.values);
    let rows: Vec<Vec<Value>> =
        (0..n).map(|iy| (0..n).map(|ix| finite_or_null(land.values[iy * n + ix])).collect()).collect();
    let cells: Vec<Vec<&str>> =
        (0..n).map(|iy| (0..n).map(|ix| cell_name(land.cells[iy * n + ix])).collect()).collect();
    print_json(json!({
        "axes": [xn, yn],
        "layout": format!(
            "values[i][j] is the cost at {yn} = ys[i], {xn} = xs[j]: one row per ys value (bottom to top), \
             one column per xs value (left to right); null where the cell has no value (see cells)"
        ),
        "xs": land.xs, "ys": land.ys, "values": rows, "cells": cells,
        "x": d.x, "goal": d.goal_pose, "fixed": d.spec.base, "title": d.title,
        "masked": land.masked, "penetrating": land.penetrating, "outside_limits": land.outside_limits,
        "failed": land.failed, "min": lo, "max": hi,
        "normalized": a.normalize, "cost_range": [d.raw_range.0, d.raw_range.1],
        "min_at": d.minimum.map(|(at, _)| at),
        "time_s": land.time_s, "png": a.out.display().to_string(),
        "csv": a.csv.as_ref().map(|p| p.display().to_string()),
    }));
}

/// The landscape's summary as text: grid, cost range, minimum, cells.
fn print_landscape_text(a: &LandscapeArgs, land: &Landscape, d: &Done) {
    let (xn, yn) = d.axes;
    let n = a.resolution;
    outln!(
        "{n}x{n} landscape over ({xn}, {yn}) in {} s: cost from {} to {}{}",
        num(land.time_s),
        num(d.raw_range.0),
        num(d.raw_range.1),
        if a.normalize { " (drawn and written rescaled to [0, 1])" } else { "" }
    );
    if let Some(([mx, my], v)) = d.minimum {
        outln!("minimum {} at {xn} = {}, {yn} = {}", num(v), num(mx), num(my));
    }
    outln!(
        "cells: {} with a value, {} penetrating, {} outside the joint limits, {} failed",
        land.finite_cells(),
        land.penetrating,
        land.outside_limits,
        land.failed
    );
}

/// Smallest and largest finite value (`(inf, -inf)` without any).
fn finite_range(values: &[f64]) -> (f64, f64) {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)))
}

/// The outlines of the object at `x` and at `goal` when the axes are the plane translations
/// of the robot (the pusher; drawn in the same coordinates), none otherwise.
pub(super) fn outlines_for(
    m: &Model,
    axes: [usize; 2],
    x: &[f64],
    goal: &[f64],
    base: &[f64],
) -> Vec<Outline> {
    if plane_translation_axes(m, axes) { object_and_goal_outlines(m, x, goal, base) } else { Vec::new() }
}

/// The default ranges of the two axes: the task's sampler workspace around `x`, widened to
/// show the `outlines` whole.
pub(super) fn default_ranges(
    task: &Task,
    x: &[f64],
    axes: [usize; 2],
    outlines: &[Outline],
) -> [[f64; 2]; 2] {
    let ws = task.sampler.bounds(&task.model, x);
    [covering(ws[axes[0]], outlines, 0), covering(ws[axes[1]], outlines, 1)]
}

/// The heat map of a computed landscape over the robot coordinates `axes`: cells with their
/// mask classes (penetrating, outside the joint limits, failed), axis labels with units, the
/// outlines; the colour bar says whether the costs are rescaled (`normalized`).
pub(super) fn heatmap(
    m: &Model,
    land: &Landscape,
    axes: [usize; 2],
    title: String,
    outlines: Vec<Outline>,
    normalized: bool,
) -> Heatmap {
    let names = m.coordinate_names();
    let robot_names = &names[m.n_u_obj..];
    let unit = |k: usize| robot_unit(m, axes[k]);
    let mask: Vec<Option<usize>> = land
        .cells
        .iter()
        .map(|c| match c {
            CellState::Penetrating => Some(0),
            CellState::OutsideLimits => Some(1),
            CellState::Failed => Some(2),
            CellState::Value => None,
        })
        .collect();
    let (nx, ny) = (land.xs.len(), land.ys.len());
    Heatmap {
        title,
        x_label: format!("{} ({})", robot_names[axes[0]], unit(0)),
        y_label: format!("{} ({})", robot_names[axes[1]], unit(1)),
        // The heat map takes the range of the cell centres.
        x_range: [land.xs[0], land.xs[nx - 1]],
        y_range: [land.ys[0], land.ys[ny - 1]],
        nx,
        ny,
        values: land.values.clone(),
        mask,
        mask_classes: vec![
            MaskClass { label: "penetrating".into(), color: MASK_GREY },
            MaskClass { label: "outside joint limits".into(), color: MASK_DARK_GREY },
            MaskClass { label: "dynamics failed".into(), color: FAILED_PINK },
        ],
        colorbar_label: if normalized {
            "cost rescaled to [0, 1]".into()
        } else {
            "cost (x_g - x')' W (x_g - x')".into()
        },
        outlines,
        markers: Vec::new(),
    }
}

/// `range` widened to hold coordinate `k` of every outline vertex, with 5 % of the outlines'
/// extent to spare.
fn covering(range: [f64; 2], outlines: &[Outline], k: usize) -> [f64; 2] {
    let values = outlines.iter().flat_map(|o| &o.points).map(|p| p[k]).filter(|v| v.is_finite());
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if lo > hi {
        return range;
    }
    let margin = 0.05 * (hi - lo);
    [range[0].min(lo - margin), range[1].max(hi + margin)]
}

/// Colour of the cells whose dynamics failed (RGB): apart from viridis and the greys.
const FAILED_PINK: [u8; 3] = [255, 170, 190];

/// The name of a cell state in the CSV and JSON output.
fn cell_name(c: CellState) -> &'static str {
    match c {
        CellState::Value => "value",
        CellState::Penetrating => "penetrating",
        CellState::OutsideLimits => "outside_limits",
        CellState::Failed => "failed",
    }
}

/// The method and its parameters, for the title.
pub(super) fn method_title(method: &LandscapeMethod) -> String {
    match *method {
        LandscapeMethod::Analytic { kappa } => format!("analytic, κ = {}", num(kappa)),
        LandscapeMethod::Randomized { sigma_u, samples, increments, aggregation } => {
            let inc = if increments > 1 { format!(", {increments} increments") } else { String::new() };
            format!("randomized ({aggregation} of {samples} rollouts{inc}), σ_u = {}", num(sigma_u))
        }
    }
}

/// The error of a landscape in which no cell has a value, saying why.
fn no_value_error(
    land: &Landscape,
    (xn, yn): (&str, &str),
    ranges: [[f64; 2]; 2],
    limits: [[f64; 2]; 2],
    x: &[f64],
) -> anyhow::Error {
    let n = land.values.len();
    let box_of = |r: [[f64; 2]; 2]| {
        format!("{xn} in [{}, {}], {yn} in [{}, {}]", num(r[0][0]), num(r[0][1]), num(r[1][0]), num(r[1][1]))
    };
    let window = box_of(ranges);
    let why = if land.outside_limits == n {
        format!(
            "every cell is outside the joint limits ({}); choose --range-x/--range-y within them",
            box_of(limits)
        )
    } else if land.penetrating == n {
        format!(
            "the robot penetrates the object at {} in every cell; move the ranges or the object (--x)",
            vector(x)
        )
    } else {
        format!(
            "no cell has a value: {} penetrating, {} outside the joint limits, {} with failed dynamics",
            land.penetrating, land.outside_limits, land.failed
        )
    };
    anyhow!("landscape over {window}: {why}; no file written")
}
