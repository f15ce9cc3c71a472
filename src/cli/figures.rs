//! `contactplan figures`: the report's Figs. 1-16 on planar pushing, one PNG per figure
//! (`fig01.png` ... `fig16.png`), from the table in `contactplan::figures`.

use super::common::{finite_or_null, load_task, print_json, progress_bar, with_threads};
use super::format::fixed;
use super::landscape::{default_ranges, heatmap, method_title, outlines_for};
use anyhow::{Result, anyhow};
use contactplan::figures::{
    DESCENT_ROW, FigureKind, FigureSpec, LANDSCAPE_PANEL, Panel, PanelKind, Scale, select,
};
use contactplan::landscape::{LandscapeSpec, compute};
use contactplan::plot::{Outline, render_captioned_heatmap_row, render_sampler_figure_stack};
use contactplan::sampler::{self, Admissible, SamplerProblem};
use contactplan::task::Task;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How much a run of `figures` computes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScaleName {
    /// The report's sizes (100 x 100 cells, 100 commands per cell, 50 samples, 100 pairs).
    Full,
    /// A quick preview: 24 x 24 cells, 10 commands per cell, 8 samples, 10 pairs, a tenth of
    /// the iterations.
    Small,
}

impl ScaleName {
    /// `full` or `small`.
    fn as_str(self) -> &'static str {
        match self {
            ScaleName::Full => "full",
            ScaleName::Small => "small",
        }
    }
}

/// The default output folder (created when missing).
const DEFAULT_OUT: &str = "logs/figures";

/// Arguments of `contactplan figures`.
#[derive(clap::Args, Debug)]
pub struct FiguresArgs {
    /// Output folder; it must exist, except the default, which is created.
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
    /// Only these figures, comma-separated names or numbers (`fig06,fig13` or `6,13`)
    /// [default: all 16].
    #[arg(long)]
    only: Option<String>,
    /// List the figures (name, kind, panels, caption) and exit; with --json as JSON.
    #[arg(long)]
    list: bool,
    /// Sizes: `full` (the report's) or `small` (a quick preview at reduced sizes, said in every
    /// title).
    #[arg(long, value_enum, default_value = "full")]
    scale: ScaleName,
    /// Landscape cells per axis, in [2, 2000] [default: 100 (full), 24 (small)].
    #[arg(long)]
    resolution: Option<usize>,
    /// Initial samples per descent, >= 1 [default: 50 (full), 8 (small)].
    #[arg(long)]
    samples: Option<usize>,
    /// Rescale every landscape panel's costs to [0, 1] (min-max over its cells with a value, as
    /// `landscape --normalize`), so that differences other than scale show up.
    #[arg(long)]
    normalize: bool,
    /// Seed of every random draw (the same seed gives the same PNGs).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads, >= 1 [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Print what was written, with timings, as one JSON object.
    #[arg(long)]
    json: bool,
    /// No progress bar and no hints: only results and errors.
    #[arg(long, short)]
    quiet: bool,
}

/// The scale of a run: the named one with the flags' overrides, checked.
fn scale_of(a: &FiguresArgs) -> Result<Scale> {
    let mut s = match a.scale {
        ScaleName::Full => Scale::FULL,
        ScaleName::Small => Scale::SMALL,
    };
    if let Some(r) = a.resolution {
        if !(2..=2000).contains(&r) {
            return Err(anyhow!("--resolution = {r}: must be in [2, 2000]"));
        }
        s.resolution = r;
    }
    if let Some(n) = a.samples {
        if n == 0 {
            return Err(anyhow!("--samples = 0: must be >= 1"));
        }
        s.samples = n;
    }
    s.validate().map_err(|e| anyhow!("--scale {}: {e}", a.scale.as_str()))?;
    Ok(s)
}

/// The output folder: the default is created (and that is said), an explicit one must exist.
fn prepare_out(out: &Path) -> Result<()> {
    if out.is_dir() {
        return Ok(());
    }
    if out.exists() {
        return Err(anyhow!("--out {}: is not a folder", out.display()));
    }
    if out != Path::new(DEFAULT_OUT) {
        return Err(anyhow!(
            "--out {}: the folder does not exist (create it first: mkdir -p {})",
            out.display(),
            out.display()
        ));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow!("--out {}: cannot create the folder: {e}", out.display()))?;
    super::common::hint(&format!("created the folder {}", out.display()));
    Ok(())
}

fn list(figs: &[FigureSpec], as_json: bool) {
    if as_json {
        let rows: Vec<Value> = figs
            .iter()
            .map(|f| {
                json!({
                    "name": f.name, "kind": f.kind.as_str(), "caption": f.caption,
                    "panels": f.panels.iter().map(|p| p.label.clone()).collect::<Vec<_>>(),
                })
            })
            .collect();
        print_json(&json!({ "figures": rows }));
        return;
    }
    for f in figs {
        let labels: Vec<&str> = f.panels.iter().map(|p| p.label.as_str()).collect();
        println!("{}  {:<9}  {}", f.name, f.kind.as_str(), f.caption);
        println!("       panels: {}", labels.join(" | "));
    }
}

pub fn run(a: FiguresArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    let figs = select(a.only.as_deref()).map_err(|e| anyhow!("{e}"))?;
    if a.list {
        list(&figs, a.json);
        return Ok(());
    }
    super::common::check_threads(a.threads)?;
    let scale = scale_of(&a)?;
    prepare_out(&a.out)?;
    let paths: Vec<PathBuf> = figs.iter().map(|f| a.out.join(format!("{}.png", f.name))).collect();
    for p in &paths {
        super::output::check_output("--out", p)?;
    }
    let task = load_task(None)?;
    let panels: u64 = figs.iter().map(|f| f.panels.len() as u64).sum();
    let pb = progress_bar(panels, "figures");
    let t0 = Instant::now();
    let results = with_threads(a.threads, || -> Result<Vec<Value>> {
        figs.iter()
            .zip(&paths)
            .map(|(f, path)| draw_figure(&task, f, path, &scale, a.seed, a.normalize, &|| pb.inc(1)))
            .collect()
    })??;
    pb.finish_and_clear();
    let time_s = t0.elapsed().as_secs_f64();
    if a.json {
        print_json(&json!({
            "figures": results,
            "time_s": time_s,
            "scale": a.scale.as_str(),
            "resolution": scale.resolution,
            "cell_samples": scale.cell_samples,
            "samples": scale.samples,
            "pairs": scale.pairs,
            "iteration_divisor": scale.iteration_divisor,
            "seed": a.seed,
            "normalize": a.normalize,
            "out": a.out.display().to_string(),
        }));
    } else {
        for r in &results {
            println!(
                "{}  {:<9}  {} panel(s)  {} s  {}",
                r["name"].as_str().unwrap_or_default(),
                r["kind"].as_str().unwrap_or_default(),
                r["panels"].as_array().map_or(0, Vec::len),
                fixed(r["time_s"].as_f64().unwrap_or(f64::NAN), 2),
                r["file"].as_str().unwrap_or_default()
            );
        }
        println!("{} figure(s) in {} s ({} scale)", results.len(), fixed(time_s, 1), a.scale.as_str());
    }
    Ok(())
}

/// The note the titles carry when the sizes are not the report's.
fn scale_note(scale: &Scale) -> String {
    if *scale == Scale::FULL {
        String::new()
    } else {
        format!(
            " [reduced: {0}x{0} cells, {1} commands per cell, {2} samples, {3} pairs, iterations / {4}]",
            scale.resolution, scale.cell_samples, scale.samples, scale.pairs, scale.iteration_divisor
        )
    }
}

/// Computes and writes one figure; returns its JSON record.
fn draw_figure(
    task: &Task,
    f: &FigureSpec,
    path: &Path,
    scale: &Scale,
    seed: u64,
    normalize: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<Value> {
    let t0 = Instant::now();
    let rescaled =
        if normalize && f.kind == FigureKind::Landscape { " (costs rescaled to [0, 1])" } else { "" };
    let caption = format!("{}{rescaled}{}", f.caption, scale_note(scale));
    let failed = |e: String| anyhow!("{}: {e}", f.name);
    let (size, panels) = match f.kind {
        FigureKind::Landscape => {
            let (maps, records) = landscapes(task, f, scale, seed, normalize, tick).map_err(failed)?;
            let size = render_captioned_heatmap_row(path, &caption, &maps, LANDSCAPE_PANEL)
                .map_err(|e| failed(e.to_string()))?;
            (size, records)
        }
        FigureKind::Descent => {
            let (rows, records) = descents(task, f, scale, seed, tick).map_err(failed)?;
            let size = render_sampler_figure_stack(path, &caption, &rows, DESCENT_ROW)
                .map_err(|e| failed(e.to_string()))?;
            (size, records)
        }
    };
    Ok(json!({
        "name": f.name, "kind": f.kind.as_str(), "caption": f.caption,
        "file": path.display().to_string(), "width": size.0, "height": size.1,
        "panels": panels, "time_s": t0.elapsed().as_secs_f64(),
    }))
}

/// The box at the origin, the pusher where the task starts (the grid overwrites it).
fn start(task: &Task) -> (Vec<f64>, Vec<f64>) {
    let n = task.model.n_u_obj;
    (task.query.start[..n].to_vec(), task.query.start[n..].to_vec())
}

/// The heat maps of a landscape figure, over one common window (the sampler workspace widened
/// to show the object and every panel's goal), and a record per panel.
fn landscapes(
    task: &Task,
    f: &FigureSpec,
    scale: &Scale,
    seed: u64,
    normalize: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<contactplan::plot::Heatmap>, Vec<Value>), String> {
    let m = &task.model;
    let (x, base) = start(task);
    let axes = [0, 1];
    let all_outlines: Vec<Outline> =
        f.panels.iter().flat_map(|p| outlines_for(m, axes, &x, &p.goal, &base)).collect();
    let ranges = default_ranges(task, &x, axes, &all_outlines);
    let mut maps = Vec::new();
    let mut records = Vec::new();
    for p in &f.panels {
        let Panel { label, goal, kind: PanelKind::Landscape(method) } = p else {
            return Err(format!("panel {:?} is not a landscape", p.label));
        };
        let method = scale.landscape_method(*method);
        let spec = LandscapeSpec {
            axes,
            ranges,
            resolution: scale.resolution,
            base: base.clone(),
            method,
            seed,
            margin: task.sampler.margin,
        };
        let cost = task.goal_cost(goal);
        let land = compute(m, &task.dynamics, &x, &cost, &spec, None).map_err(|e| e.to_string())?;
        tick();
        if land.finite_cells() == 0 {
            return Err(format!("panel {label:?}: no cell has a value"));
        }
        let finite: Vec<f64> = land.values.iter().copied().filter(|v| v.is_finite()).collect();
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        records.push(json!({
            "label": label, "goal": goal, "method": method_title(&method),
            "min": lo, "max": hi, "min_at": land.minimum().map(|(at, _)| at),
            "penetrating": land.penetrating, "failed": land.failed, "time_s": land.time_s,
        }));
        let title = format!("{label}\n{}", method_title(&method));
        let outlines = outlines_for(m, axes, &x, goal, &base);
        let land = if normalize { land.normalized() } else { land };
        maps.push(heatmap(m, &land, axes, title, outlines, normalize));
    }
    Ok((maps, records))
}

/// The descent rows of a descent figure (each drawn like `sample --plot`, the 3 lowest final
/// costs in colour) and a record per panel.
fn descents(
    task: &Task,
    f: &FigureSpec,
    scale: &Scale,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<contactplan::plot::SamplerFigure>, Vec<Value>), String> {
    let m = &task.model;
    let (x, _) = start(task);
    let mut rows = Vec::new();
    let mut records = Vec::new();
    for p in &f.panels {
        let Panel { label, goal, kind: PanelKind::Descent(params) } = p else {
            return Err(format!("panel {:?} is not a descent", p.label));
        };
        let settings = scale.descent_settings(&task.sampler, params);
        settings.validate(m.n_a).map_err(|e| format!("panel {label:?}: {e}"))?;
        let cost = task.goal_cost(goal);
        let problem = SamplerProblem {
            model: m,
            dynamics: &task.dynamics,
            x: &x,
            goal: &cost,
            settings: &settings,
            trajopt: &task.trajopt,
        };
        let run = sampler::run(&problem, seed, true, None).map_err(|e| e.to_string())?;
        tick();
        let best = run.best(settings.best).to_vec();
        let mut fig = super::sample_output::figure(task, &x, goal, &settings, &run, &best);
        let extra = match settings.method {
            sampler::Method::Randomized => format!(", {} pairs", settings.pairs),
            sampler::Method::Analytic => String::new(),
        };
        fig.title = format!(
            "{label}: {} descent (Adam, step h), {} samples × {} iterations{extra}; in contact at the end: {} of {}",
            settings.method,
            settings.samples,
            settings.iterations,
            run.samples.iter().filter(|s| s.in_contact).count(),
            run.samples.len()
        );
        // How the samples moved relative to the object: towards it (their smallest signed
        // distance fell by more than 1 cm), away from it (rose by more than 1 cm), or not at
        // all (travelled less than 1 cm).
        let mut adm = Admissible::new(m, settings.bounds(m, &x), 0.0);
        let (mut still, mut towards, mut away) = (0usize, 0usize, 0usize);
        for s in &run.samples {
            let travel: f64 =
                s.trajectory.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
            let change = s.signed_distance - adm.min_phi(&x, &s.initial);
            if travel < 0.01 {
                still += 1;
            } else if change < -0.01 {
                towards += 1;
            } else if change > 0.01 {
                away += 1;
            }
        }
        let finals: Vec<f64> =
            run.samples.iter().map(|s| s.signed_distance).filter(|v| v.is_finite()).collect();
        let median_distance = median(finals);
        records.push(json!({
            "label": label, "goal": goal, "method": settings.method.as_str(),
            "samples": run.samples.len(), "iterations": settings.iterations,
            "in_contact": run.samples.iter().filter(|s| s.in_contact).count(),
            "moved_towards_object": towards, "moved_away_from_object": away, "did_not_move": still,
            "median_final_distance": finite_or_null(median_distance),
            "mean_initial_cost": finite_or_null(mean(run.samples.iter().map(|s| s.initial_cost))),
            "mean_final_cost": finite_or_null(mean(run.samples.iter().map(|s| s.cost))),
            "best_cost": finite_or_null(best.first().map_or(f64::NAN, |&i| run.samples[i].cost)),
            "time_s": run.time_s,
        }));
        rows.push(fig);
    }
    Ok((rows, records))
}

/// Mean of the finite values (NaN without any).
fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = values.filter(|v| v.is_finite()).fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Median (NaN of an empty set).
fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}
