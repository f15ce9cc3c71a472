//! `contactplan figures`: the report's Figs. 1-16 on planar pushing, one PNG per figure
//! (`fig01.png` ... `fig16.png`), from the table in `contactplan::figures`.

use super::common::{finite_or_null, load_task, print_json, progress_bar, with_threads};
use super::format::{fixed, num};
use super::landscape::{default_ranges, heatmap, method_title, outlines_for};
use anyhow::{Result, anyhow};
use contactplan::figures::{
    DESCENT_ROW, FigureKind, FigureSpec, LANDSCAPE_PANEL, Panel, PanelKind, Scale, select,
};
use contactplan::landscape::LandscapeMethod;
use contactplan::landscape::{LandscapeSpec, compute};
use contactplan::plot::{
    ColorScales, CostHistogram, Outline, render_captioned_heatmap_row_scaled, render_sampler_figure_stack,
};
use contactplan::sampler::{self, Admissible, SamplerProblem, SamplerRun, SamplerSettings};
use contactplan::task::Task;
use contactplan::text::plural;
use contactplan::trajopt::{NBest, OneStep, evaluate_all, n_best};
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

/// The default output folder.
const DEFAULT_OUT: &str = "logs/figures";

/// Arguments of `contactplan figures`.
#[derive(clap::Args, Debug)]
pub struct FiguresArgs {
    /// Output folder, created (with its parents) when missing.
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

/// The output folder: created with its parents when missing (and that is said on stderr); a
/// file in its place, or a folder that cannot be created, is bad input naming `--out`.
fn prepare_out(out: &Path) -> Result<()> {
    if out.is_dir() {
        return Ok(());
    }
    if out.exists() {
        return Err(anyhow!("--out {}: is a file, not a folder", out.display()));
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
        print_json(json!({ "figures": rows }));
        return;
    }
    for f in figs {
        let labels: Vec<&str> = f.panels.iter().map(|p| p.label.as_str()).collect();
        outln!("{}  {:<9}  {}", f.name, f.kind.as_str(), f.caption);
        outln!("       panels: {}", labels.join(" | "));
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
        print_json(json!({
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
            outln!(
                "{}  {:<9}  {:<9}  {} s  {}",
                r["name"].as_str().unwrap_or_default(),
                r["kind"].as_str().unwrap_or_default(),
                plural(r["panels"].as_array().map_or(0, Vec::len), "panel"),
                fixed(r["time_s"].as_f64().unwrap_or(f64::NAN), 2),
                r["file"].as_str().unwrap_or_default()
            );
        }
        outln!("{} in {} s ({} scale)", plural(results.len(), "figure"), fixed(time_s, 1), a.scale.as_str());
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

/// What a multi-row descent figure compares its rows on (the histograms, the row titles and
/// the `compared_on` field of `--json`): each row's descent minimizes its own smoothed cost
/// (another κ or σ is another objective), so the rows are compared on one cost for all.
const COMPARED_ON: &str = "the exact cost: the goal cost after the n-best metric's capped one-step command u_r* on the exact dynamics (the same for every row; the smoothed costs of the descents differ with κ and σ and are not comparable across rows)";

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
    let (size, panels, compared_on) = match f.kind {
        FigureKind::Landscape => {
            let row = landscapes(task, f, scale, seed, normalize, &caption, tick).map_err(failed)?;
            let caption = format!("{}{}", f.caption, row.note);
            let caption = format!("{caption}{rescaled}{}", scale_note(scale));
            let size =
                render_captioned_heatmap_row_scaled(path, &caption, &row.maps, LANDSCAPE_PANEL, row.scales)
                    .map_err(|e| failed(e.to_string()))?;
            (size, row.records, row.scale_text)
        }
        FigureKind::Descent => {
            let (rows, records, note) = descents(task, f, scale, seed, &caption, tick).map_err(failed)?;
            let caption = format!("{}{note}{}", f.caption, scale_note(scale));
            let size = render_sampler_figure_stack(path, &caption, &rows, DESCENT_ROW)
                .map_err(|e| failed(e.to_string()))?;
            let compared_on = if f.panels.len() > 1 { COMPARED_ON } else { "" };
            (size, records, compared_on)
        }
    };
    let key = if f.kind == FigureKind::Landscape { "color_scale" } else { "compared_on" };
    let mut record = json!({
        "name": f.name, "kind": f.kind.as_str(), "caption": f.caption,
        "file": path.display().to_string(), "width": size.0, "height": size.1,
        "panels": panels, "time_s": t0.elapsed().as_secs_f64(),
    });
    if !compared_on.is_empty() {
        record[key] = json!(compared_on);
    }
    Ok(record)
}

/// The box at the origin, the pusher where the task starts (the grid overwrites it).
fn start(task: &Task) -> (Vec<f64>, Vec<f64>) {
    let n = task.model.n_u_obj;
    (task.query.start[..n].to_vec(), task.query.start[n..].to_vec())
}

/// `text` split at the commas that are not inside brackets: `x_g = [2, 0, 0], σ_u = 0.1` is
/// `x_g = [2, 0, 0]` and `σ_u = 0.1`.
fn parts(text: &str) -> Vec<String> {
    let (mut out, mut current, mut depth) = (vec![], String::new(), 0i32);
    for c in text.chars() {
        match c {
            '[' | '(' => depth += 1,
            ']' | ')' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            out.push(current.trim().to_string());
            current.clear();
        } else {
            current.push(c);
        }
    }
    out.push(current.trim().to_string());
    out.into_iter().filter(|p| !p.is_empty()).collect()
}

/// The titles of a row of panels, each described by its parts, and the note the caption gets:
/// with two panels or more, what every panel shares is said once (in the note, unless
/// `caption` says it already) and each title says only what differs (a part contained in an
/// earlier one of the same title is left out); a single panel keeps every part.
fn split_common(caption: &str, described: &[Vec<String>]) -> (String, Vec<String>) {
    let shared = |p: &String| described.len() > 1 && described.iter().all(|d| d.contains(p));
    let mut note: Vec<&String> = vec![];
    for p in described.first().into_iter().flatten().filter(|p| shared(p)) {
        if !caption.contains(p.as_str()) && !note.contains(&p) {
            note.push(p);
        }
    }
    let titles = described
        .iter()
        .map(|d| {
            let mut kept: Vec<&String> = vec![];
            for p in d.iter().filter(|p| !shared(p)) {
                if !kept.iter().any(|k| k.contains(p.as_str()) || p.contains(k.as_str())) {
                    kept.push(p);
                }
            }
            kept.iter().map(|p| p.as_str()).collect::<Vec<_>>().join(", ")
        })
        .collect();
    let note = if note.is_empty() {
        String::new()
    } else {
        format!("; {}", note.iter().map(|p| p.as_str()).collect::<Vec<_>>().join(", "))
    };
    (note, titles)
}

/// The parts of a landscape method's description, as the titles and captions say them (values
/// printed as the table's labels print them, so that equal parts compare equal).
fn method_parts(method: &LandscapeMethod) -> Vec<String> {
    match *method {
        LandscapeMethod::Analytic { kappa } => vec!["analytic smoothing".into(), format!("κ = {kappa}")],
        LandscapeMethod::Randomized { sigma_u, samples, increments, aggregation } => vec![
            "randomized smoothing".into(),
            format!("σ_u = {sigma_u}"),
            format!("{aggregation} of the rolled-out costs"),
            format!("{samples} commands per cell"),
            format!("steps = {increments}"),
        ],
    }
}

/// A landscape figure's row: the heat maps, a record per panel, the caption's note and the
/// colour scales (one shared by panels on the same goal, meant to be compared).
struct LandscapeRow {
    maps: Vec<contactplan::plot::Heatmap>,
    records: Vec<Value>,
    note: String,
    scales: ColorScales,
    /// What the colour scales are, in words (the caption's and `--json`'s `color_scale`).
    scale_text: &'static str,
}

/// The heat maps of a landscape figure, over one common window (the sampler workspace widened
/// to show the object and every panel's goal), and a record per panel.
fn landscapes(
    task: &Task,
    f: &FigureSpec,
    scale: &Scale,
    seed: u64,
    normalize: bool,
    caption: &str,
    tick: &(dyn Fn() + Sync),
) -> Result<LandscapeRow, String> {
    let m = &task.model;
    let (x, base) = start(task);
    let axes = [0, 1];
    let all_outlines: Vec<Outline> =
        f.panels.iter().flat_map(|p| outlines_for(m, axes, &x, &p.goal, &base)).collect();
    let ranges = default_ranges(task, &x, axes, &all_outlines);
    let mut lands = Vec::new();
    let mut records = Vec::new();
    let mut described = Vec::new();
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
        described.push(parts(label).into_iter().chain(method_parts(&method)).collect::<Vec<_>>());
        lands.push((land, goal));
    }
    let same_goal = f.panels.iter().all(|p| p.goal == f.panels[0].goal);
    let (scales, scale_text) = match (same_goal, normalize) {
        (true, false) => (ColorScales::Shared, "one colour scale for all panels"),
        (_, true) => (ColorScales::PerPanel, "each panel rescaled to [0, 1]"),
        (false, false) => (ColorScales::PerPanel, "each panel its own colour scale (other goals)"),
    };
    let (note, titles) = split_common(caption, &described);
    let mut maps = Vec::new();
    for ((land, goal), title) in lands.into_iter().zip(titles) {
        let outlines = outlines_for(m, axes, &x, goal, &base);
        let land = if normalize { land.normalized() } else { land };
        maps.push(heatmap(m, &land, axes, title, outlines, normalize));
    }
    let note = if normalize { note } else { format!("{note}; {scale_text}") };
    Ok(LandscapeRow { maps, records, note, scales, scale_text })
}

/// The n-best metric of some configurations as JSON (as `sample --json` writes it).
fn metric_json(m: &NBest) -> Value {
    json!({ "smoothed": finite_or_null(m.smoothed), "exact": finite_or_null(m.exact), "n": m.indices.len() })
}

/// One descent panel computed: its settings, the run, and the n-best metric's evaluation
/// (smoothed and exact cost after the capped command) of its initial and final configurations.
struct Descent<'p> {
    label: &'p str,
    goal: &'p [f64; 3],
    settings: SamplerSettings,
    run: SamplerRun,
    initial: Vec<OneStep>,
    last: Vec<OneStep>,
}

/// Runs the descent of one panel and evaluates its configurations.
fn descend<'p>(task: &Task, p: &'p Panel, scale: &Scale, seed: u64) -> Result<Descent<'p>, String> {
    let m = &task.model;
    let (x, _) = start(task);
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
    let full = |qa: &[f64]| -> Vec<f64> { x.iter().chain(qa).copied().collect() };
    let evaluate = |qs: Vec<Vec<f64>>| evaluate_all(m, &task.dynamics, &cost, &task.trajopt, &qs);
    let initial = evaluate(run.samples.iter().map(|s| full(&s.initial)).collect());
    let last = evaluate(run.samples.iter().map(|s| full(&s.final_q)).collect());
    Ok(Descent { label, goal, settings, run, initial, last })
}

/// How the samples of a run moved relative to the object: `(did not move, towards, away)` —
/// towards it (their smallest signed distance fell by more than 1 cm), away from it (rose by
/// more than 1 cm), or not at all (travelled less than 1 cm).
fn movements(task: &Task, d: &Descent<'_>) -> (usize, usize, usize) {
    let (x, _) = start(task);
    let mut adm = Admissible::new(&task.model, d.settings.bounds(&task.model, &x), 0.0);
    let (mut still, mut towards, mut away) = (0usize, 0usize, 0usize);
    for s in &d.run.samples {
        let travel: f64 = s.trajectory.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
        let change = s.signed_distance - adm.min_phi(&x, &s.initial);
        if travel < 0.01 {
            still += 1;
        } else if change < -0.01 {
            towards += 1;
        } else if change > 0.01 {
            away += 1;
        }
    }
    (still, towards, away)
}

/// The JSON record of a descent panel.
fn descent_record(task: &Task, d: &Descent<'_>, best: &[usize]) -> Value {
    let (run, settings) = (&d.run, &d.settings);
    let (still, towards, away) = movements(task, d);
    let finals: Vec<f64> = run.samples.iter().map(|s| s.signed_distance).filter(|v| v.is_finite()).collect();
    let exact = |e: &[OneStep]| e.iter().map(|e| e.cost_exact).collect::<Vec<f64>>();
    let lowest = exact(&d.last).into_iter().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
    json!({
        "label": d.label, "goal": d.goal, "method": settings.method.as_str(),
        "samples": run.samples.len(), "iterations": settings.iterations,
        "in_contact": run.samples.iter().filter(|s| s.in_contact).count(),
        "moved_towards_object": towards, "moved_away_from_object": away, "did_not_move": still,
        "median_final_distance": finite_or_null(median(finals)),
        "mean_initial_cost": finite_or_null(mean(run.samples.iter().map(|s| s.initial_cost))),
        "mean_final_cost": finite_or_null(mean(run.samples.iter().map(|s| s.cost))),
        "best_cost": finite_or_null(best.first().map_or(f64::NAN, |&i| run.samples[i].cost)),
        "time_s": run.time_s,
        "mean_initial_cost_exact": finite_or_null(mean(exact(&d.initial).into_iter())),
        "mean_final_cost_exact": finite_or_null(mean(exact(&d.last).into_iter())),
        "best_cost_exact": finite_or_null(lowest),
        "metric": metric_json(&n_best(&d.last, settings.best)),
        "initial_metric": metric_json(&n_best(&d.initial, settings.best)),
    })
}

/// The parts of a descent row's description, as the titles and captions say them.
fn descent_parts(d: &Descent<'_>) -> Vec<String> {
    let s = &d.settings;
    let mut out = parts(d.label);
    out.push(format!("{} descent (Adam, step h)", s.method));
    out.push(format!("{} samples × {} iterations", s.samples, s.iterations));
    if s.method == sampler::Method::Randomized {
        out.push(format!("{} pairs", s.pairs));
    }
    out
}

/// The descent rows of a descent figure (each drawn like `sample --plot`, the 3 lowest final
/// costs in colour), a record per panel, and the caption's note. With several rows, the
/// histograms show the exact cost ([`COMPARED_ON`]) on one range for all rows, and the row
/// titles give the n-best metric on it.
fn descents(
    task: &Task,
    f: &FigureSpec,
    scale: &Scale,
    seed: u64,
    caption: &str,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<contactplan::plot::SamplerFigure>, Vec<Value>, String), String> {
    let (x, _) = start(task);
    let mut runs = Vec::new();
    for p in &f.panels {
        runs.push(descend(task, p, scale, seed)?);
        tick();
    }
    let compare = runs.len() > 1;
    let exact_values = runs.iter().flat_map(|d| d.initial.iter().chain(&d.last)).map(|e| e.cost_exact);
    let shared = exact_values.filter(|v| v.is_finite()).fold(None, |acc: Option<[f64; 2]>, v| match acc {
        None => Some([v, v]),
        Some([lo, hi]) => Some([lo.min(v), hi.max(v)]),
    });
    let described: Vec<Vec<String>> = runs.iter().map(descent_parts).collect();
    let (note, titles) = split_common(caption, &described);
    let mut rows = Vec::new();
    let mut records = Vec::new();
    for (d, title) in runs.iter().zip(titles) {
        let best = d.run.best(d.settings.best).to_vec();
        // Highlighted as in `sample --plot` (and as the title says): the N best by the n-best
        // metric's cost; `best` (by the sampler's cost) stays what the JSON reports.
        let highlighted = n_best(&d.last, d.settings.best).indices;
        let mut fig = super::sample_output::figure(task, &x, d.goal, &d.settings, &d.run, &highlighted);
        let in_contact = d.run.samples.iter().filter(|s| s.in_contact).count();
        fig.title = format!("{title}; in contact at the end: {in_contact} of {}", d.run.samples.len());
        if compare {
            let (fm, im) = (n_best(&d.last, d.settings.best), n_best(&d.initial, d.settings.best));
            fig.title += &format!(
                "; n-best metric (N = {}) on the exact cost: {} → {}",
                fm.indices.len(),
                num(im.exact),
                num(fm.exact)
            );
            let exact = |e: &[OneStep]| e.iter().map(|e| e.cost_exact).collect::<Vec<f64>>();
            fig.histogram = Some(CostHistogram {
                caption: "initial and final exact costs (one range for all rows)".into(),
                x_label: "exact cost after the capped command u_r*".into(),
                initial: exact(&d.initial),
                last: exact(&d.last),
                range: shared,
            });
        }
        records.push(descent_record(task, d, &best));
        rows.push(fig);
    }
    let note = if compare {
        format!(
            "{note}; rows compared on the exact cost (histograms), the curves show each row's own smoothed cost"
        )
    } else {
        note
    };
    Ok((rows, records, note))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_split_at_commas_outside_brackets() {
        assert_eq!(parts("x_g = [2, 0, 0], σ_u = 0.1"), ["x_g = [2, 0, 0]", "σ_u = 0.1"]);
        assert_eq!(parts("κ = 1000"), ["κ = 1000"]);
    }

    #[test]
    fn titles_say_what_differs_and_the_caption_the_rest_once() {
        let fig12 = contactplan::figures::select(Some("fig12")).unwrap().remove(0);
        let described: Vec<Vec<String>> = fig12
            .panels
            .iter()
            .map(|p| {
                let PanelKind::Landscape(m) = p.kind else { panic!("a landscape") };
                parts(&p.label).into_iter().chain(method_parts(&m)).collect()
            })
            .collect();
        let (note, titles) = split_common(&fig12.caption, &described);
        assert_eq!(titles, ["κ = 1000", "κ = 100", "κ = 10"]);
        assert_eq!(note, "", "the caption says analytic smoothing already");
        // Fig. 4: the aggregation differs, the rest is shared.
        let described = [
            parts("mean, σ_u = 0.1")
                .into_iter()
                .chain(["mean of the rolled-out costs".to_string()])
                .collect(),
            parts("min, σ_u = 0.1").into_iter().chain(["min of the rolled-out costs".to_string()]).collect(),
        ];
        let (note, titles) = split_common("Fig. 4: aggregation, σ_u = 0.1", &described);
        assert_eq!((note.as_str(), titles), ("", vec!["mean".to_string(), "min".to_string()]));
        // A single panel keeps everything.
        let (note, titles) = split_common("Fig. 6", &[vec!["a".into(), "b".into()]]);
        assert_eq!((note.as_str(), titles), ("", vec!["a, b".to_string()]));
        let (note, _) = split_common("Fig.", &[vec!["a".into(), "b".into()], vec!["a".into(), "c".into()]]);
        assert_eq!(note, "; a");
    }
}
