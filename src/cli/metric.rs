//! `contactplan metric`: the n-best metric of any set of configurations.

use super::common::{finite_or_null, flag_error, load_task, object_pose, print_json, with_threads};
use super::format::{fixed, num, vector};
use anyhow::{Context, Result, anyhow};
use contactplan::model::Model;
use contactplan::sampler::{Admissible, Inadmissible};
use contactplan::trajopt::{TrajoptSettings, evaluate_all, n_best};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Arguments of `contactplan metric`.
#[derive(clap::Args, Debug)]
pub struct MetricArgs {
    /// Task file (or `planar_pushing` / `planar_hand`) [default: planar_pushing].
    #[arg(long)]
    task: Option<PathBuf>,
    /// Object pose x, comma-separated [default: the object part of full configurations, else of the
    /// task file's [query] start].
    #[arg(long, allow_hyphen_values = true)]
    x: Option<String>,
    /// The goal: --goal, --goal-rpy or --goal-points.
    #[command(flatten)]
    goal: super::common::GoalArgs,
    /// JSON file of configurations: the output of `contactplan sample --json`, an array of
    /// configurations, or `{"configs": [...]}`; each a full state q or robot coordinates only (or
    /// an object with a `q` field) (required).
    #[arg(long)]
    configs: PathBuf,
    /// N of the n-best metric, >= 1, at most the number of configurations [default: the N
    /// recorded by `sample --json`, else the task file's [sampler] best, capped at the count].
    #[arg(long)]
    best: Option<usize>,
    /// Command cap of the one-step optimization (m or rad per step) [default: the task file's
    /// [trajopt] u_max].
    #[arg(long)]
    u_max: Option<f64>,
    /// Barrier weight of the linearized smoothed dynamics [default: the task file's [trajopt]
    /// kappa].
    #[arg(long)]
    kappa: Option<f64>,
    /// Worker threads, >= 1 [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// No hints: only results and errors.
    #[arg(long, short)]
    quiet: bool,
}

fn floats(field: &str, v: &Value) -> Result<Vec<f64>> {
    let arr = v.as_array().ok_or_else(|| anyhow!("{field}: expected an array of numbers, got {v}"))?;
    arr.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .filter(|f| f.is_finite())
                .ok_or_else(|| anyhow!("{field}[{i}] = {x}: expected a finite number"))
        })
        .collect()
}

/// Signed distances above `-PENETRATION_TOLERANCE` (m) count as touching, not penetrating: a
/// configuration placed exactly on a face has a signed distance of about -1e-17 from roundoff.
const PENETRATION_TOLERANCE: f64 = 1e-9;

/// Why configuration `q` (full state) is not admissible under `adm` (the model's joint limits,
/// margin `-PENETRATION_TOLERANCE`), in words naming the coordinate or pair.
fn inadmissible(adm: &mut Admissible<'_>, m: &Model, names: &[String], q: &[f64]) -> Option<String> {
    let no = m.n_u_obj;
    match adm.check(&q[..no], &q[no..]) {
        Ok(()) => None,
        Err(Inadmissible::OutOfBounds { coordinate, value, bounds }) => Some(format!(
            "robot coordinate {} = {} is outside its joint limits [{}, {}]",
            names[no + coordinate],
            num(value),
            num(bounds[0]),
            num(bounds[1])
        )),
        Err(Inadmissible::Penetrating { pair, phi }) => {
            let p = &m.pairs[pair];
            Some(format!(
                "{} and {} penetrate (signed distance {} m)",
                m.geometries[p.a].name,
                m.geometries[p.b].name,
                num(phi)
            ))
        }
    }
}

pub fn run(a: MetricArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    super::common::check_threads(a.threads)?;
    let mut task = load_task(a.task.as_deref())?;
    let goal_pose = a.goal.apply(&mut task)?;
    let m = &task.model;
    let file = a.configs.display().to_string();
    let (data, list, key) = read_configs(&a.configs)?;
    let x_flag = match a.x.as_deref() {
        Some(t) => Some(object_pose(&task, "--x", Some(t), &[])?),
        None => None,
    };
    // The flags before the configurations' contents.
    let mut adm = Admissible::new(m, m.robot_limits(), -PENETRATION_TOLERANCE);
    let qs = configurations(&task, &mut adm, &list, &format!("{file}: {key}"), x_flag.as_deref())?;
    // `sample --json` records its goal: say so when this evaluation uses another one.
    if let Some(g) = data.get("goal").and_then(|g| floats("goal", g).ok())
        && (g.len() != goal_pose.len() || g.iter().zip(&goal_pose).any(|(a, b)| (a - b).abs() > 1e-12))
    {
        errln!(
            "note: {file} was sampled towards goal {}; evaluating towards {} (choose with --goal)",
            vector(&g),
            vector(&goal_pose)
        );
    }
    let goal = task.goal_cost(&goal_pose);
    let settings = TrajoptSettings {
        u_max: a.u_max.unwrap_or(task.trajopt.u_max),
        kappa: a.kappa.unwrap_or(task.trajopt.kappa),
        ..task.trajopt.clone()
    };
    settings.validate().map_err(|e| flag_error(e, "trajopt"))?;
    let n = metric_n(&a, &task, &data, qs.len(), &file)?;
    let evals = with_threads(a.threads, || evaluate_all(m, &task.dynamics, &goal, &settings, &qs))?;
    let phis: Vec<f64> = qs.iter().map(|q| adm.object_phi(&q[..m.n_u_obj], &q[m.n_u_obj..])).collect();
    let e =
        Evaluated { nb: n_best(&evals, n), qs, evals, phis, contact_distance: task.sampler.contact_distance };
    if a.json {
        print_metric_json(&e, n, &goal_pose, &settings)
    } else {
        print_metric_text(&e, &goal_pose, &settings)
    }
    Ok(())
}

/// The configurations file: its JSON, the list of configurations and the key that holds them
/// (`configs`, or `best` in the output of `sample --json`).
fn read_configs(path: &std::path::Path) -> Result<(Value, Vec<Value>, &'static str)> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("{file}: cannot read"))?;
    let data: Value = serde_json::from_str(&text).map_err(|e| anyhow!("{file}: not JSON: {e}"))?;
    let (list, key) = match &data {
        Value::Array(v) => (v.clone(), "configs"),
        // `sample --json` writes its configurations under `best`; `metric --json` under
        // `configs` (its `best` is N).
        Value::Object(o) if o.get("best").is_some_and(Value::is_array) => {
            (o["best"].as_array().cloned().unwrap_or_default(), "best")
        }
        Value::Object(o) if o.contains_key("configs") => {
            (o["configs"].as_array().cloned().unwrap_or_default(), "configs")
        }
        _ => {
            return Err(anyhow!(
                "{file}: expected an array of configurations, {{\"configs\": [...]}} or the output of `contactplan sample --json`"
            ));
        }
    };
    if list.is_empty() {
        return Err(anyhow!("{file}: `{key}` holds no configurations"));
    }
    Ok((data, list, key))
}

/// The configurations as full states, each checked: its length (full state or robot
/// coordinates, completed with `--x` or the task's start), its object part (against `--x` and
/// the object bounds), its admissibility. `list_name` names the list in the errors.
fn configurations(
    task: &contactplan::task::Task,
    adm: &mut Admissible<'_>,
    list: &[Value],
    list_name: &str,
    x_flag: Option<&[f64]>,
) -> Result<Vec<Vec<f64>>> {
    let m = &task.model;
    let default_x = &task.query.start[..m.n_u_obj];
    let names = m.coordinate_names();
    let mut qs = Vec::new();
    for (i, c) in list.iter().enumerate() {
        let field = format!("{list_name}[{i}]");
        let v = match c {
            Value::Object(o) => {
                floats(&format!("{field}.q"), o.get("q").ok_or_else(|| anyhow!("{field}: no `q` field"))?)?
            }
            other => floats(&field, other)?,
        };
        let q: Vec<f64> = if v.len() == m.n_q {
            if let Some(x) = x_flag
                && v[..m.n_u_obj].iter().zip(x).any(|(a, b)| (a - b).abs() > 1e-9)
            {
                return Err(anyhow!(
                    "{field}: object part {} differs from --x {}",
                    vector(&v[..m.n_u_obj]),
                    vector(x)
                ));
            }
            task.check_object_pose(&format!("{field} object part"), &v[..m.n_u_obj])
                .map_err(|e| anyhow!("{e}"))?;
            v
        } else if v.len() == m.n_a {
            x_flag.unwrap_or(default_x).iter().chain(&v).copied().collect()
        } else {
            return Err(anyhow!(
                "{field} = {}: expected {} values (full state) or {} (robot coordinates)",
                vector(&v),
                m.n_q,
                m.n_a
            ));
        };
        if let Some(why) = inadmissible(adm, m, &names, &q) {
            return Err(anyhow!("{field} = {}: not admissible: {why}", vector(&q)));
        }
        qs.push(q);
    }
    Ok(qs)
}

/// N of the metric: `--best`, else the N that `sample --json` recorded with its metric, else the
/// task's, capped at the number `count` of configurations (an explicit --best is never changed);
/// at least 1 and at most `count`.
fn metric_n(
    a: &MetricArgs,
    task: &contactplan::task::Task,
    data: &Value,
    count: usize,
    file: &str,
) -> Result<usize> {
    let recorded = data.pointer("/metric/n").and_then(Value::as_u64).map(|n| n as usize);
    let (n, n_from) = match (a.best, recorded) {
        (Some(n), _) => (n, "--best"),
        (None, Some(n)) => (n, "the N recorded in the file"),
        (None, None) if task.sampler.best > count => {
            errln!(
                "note: N = {} (all configurations of {file}; the task's sampler.best is {})",
                count,
                task.sampler.best
            );
            (count, "the number of configurations")
        }
        (None, None) => (task.sampler.best, "the task's sampler.best"),
    };
    if n == 0 {
        return Err(anyhow!("--best = 0: must be >= 1"));
    }
    if n > count {
        return Err(anyhow!(
            "N = {n} ({n_from}) but {file} holds {}: the n-best metric needs at least N; pass --best {count} or fewer",
            super::format::plural(count, "configuration")
        ));
    }
    Ok(n)
}

/// The evaluated configurations and their metric.
struct Evaluated {
    qs: Vec<Vec<f64>>,
    evals: Vec<contactplan::trajopt::OneStep>,
    nb: contactplan::trajopt::NBest,
    /// The robot's signed distance to the object at each configuration (m).
    phis: Vec<f64>,
    /// The task's contact distance (m): within it a configuration is in contact.
    contact_distance: f64,
}

impl Evaluated {
    fn failures(&self) -> usize {
        self.evals.iter().filter(|e| !e.status.is_ok()).count()
    }
}

/// The evaluation as one JSON object.
fn print_metric_json(e: &Evaluated, n: usize, goal_pose: &[f64], settings: &TrajoptSettings) {
    let nb = &e.nb;
    let rows: Vec<_> =
        e.qs.iter()
            .zip(&e.evals)
            .enumerate()
            .map(|(i, (q, ev))| {
                json!({
                    "q": q, "u_r": ev.u_r, "cost_smoothed": finite_or_null(ev.cost_smoothed),
                    "cost_exact": finite_or_null(ev.cost_exact), "status": ev.status.as_str(),
                    "in_best": nb.indices.contains(&i), "in_contact": e.phis[i] <= e.contact_distance,
                    "signed_distance": finite_or_null(e.phis[i]),
                })
            })
            .collect();
    print_json(json!({
        "configs": rows,
        "metric": {"smoothed": finite_or_null(nb.smoothed), "exact": finite_or_null(nb.exact), "n": nb.indices.len()},
        "metric_definition": super::sample::METRIC_DEFINITION,
        "best": n,
        "best_indices": nb.indices,
        "goal": goal_pose,
        "failures": e.failures(),
        "u_max": settings.u_max,
        "kappa": settings.kappa,
    }));
}

/// The evaluation as text: one line per configuration (the best marked), then the metric.
fn print_metric_text(e: &Evaluated, goal_pose: &[f64], settings: &TrajoptSettings) {
    let nb = &e.nb;
    outln!(
        "{}, goal {}, u_max {}, kappa {}; n-best metric over the N = {} lowest smoothed costs (marked *)",
        super::format::plural(e.qs.len(), "configuration"),
        vector(goal_pose),
        num(settings.u_max),
        num(settings.kappa),
        nb.indices.len()
    );
    for (i, (q, ev)) in e.qs.iter().zip(&e.evals).enumerate() {
        outln!(
            "{} q {}  u_r {}  smoothed {}  exact {}  {}  {}",
            if nb.indices.contains(&i) { "*" } else { " " },
            vector(q),
            vector(&ev.u_r),
            fixed(ev.cost_smoothed, 6),
            fixed(ev.cost_exact, 6),
            super::sample::contact_text(e.phis[i] <= e.contact_distance, e.phis[i]),
            ev.status
        );
    }
    outln!(
        "n-best metric (N = {}): smoothed {}, exact on the same configurations {} ({})",
        nb.indices.len(),
        fixed(nb.smoothed, 6),
        fixed(nb.exact, 6),
        super::format::plural(e.failures(), "failed evaluation")
    );
}
