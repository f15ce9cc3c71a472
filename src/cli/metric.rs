//! `contactplan metric`: the n-best metric of any set of configurations.

use super::common::{flag_error, load_task, object_pose, print_json, with_threads};
use anyhow::{Context, Result, anyhow};
use contactplan::trajopt::{TrajoptSettings, evaluate_all, metric};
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
    /// Goal object pose, comma-separated [default: the task file's [query] goal].
    #[arg(long, allow_hyphen_values = true)]
    goal: Option<String>,
    /// JSON file of configurations: the output of `contactplan sample --json`, an array of
    /// configurations, or `{"configs": [...]}`; each a full state q or robot coordinates only (or
    /// an object with a `q` field) (required).
    #[arg(long)]
    configs: PathBuf,
    /// N of the n-best metric, >= 1 [default: the task file's [sampler] best].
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

pub fn run(a: MetricArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    super::common::check_threads(a.threads)?;
    let task = load_task(a.task.as_deref())?;
    let m = &task.model;
    let file = a.configs.display().to_string();
    let text = std::fs::read_to_string(&a.configs).with_context(|| format!("{file}: cannot read"))?;
    let data: Value = serde_json::from_str(&text).map_err(|e| anyhow!("{file}: not JSON: {e}"))?;
    let (list, key) = match &data {
        Value::Array(v) => (v.clone(), "configs"),
        Value::Object(o) if o.contains_key("best") => {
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
    let x_flag = match a.x.as_deref() {
        Some(t) => Some(object_pose(&task, "--x", Some(t), &[])?),
        None => None,
    };
    let default_x = &task.query.start[..m.n_u_obj];
    let mut qs = Vec::new();
    for (i, c) in list.iter().enumerate() {
        let field = format!("{file}: {key}[{i}]");
        let v = match c {
            Value::Object(o) => {
                floats(&format!("{field}.q"), o.get("q").ok_or_else(|| anyhow!("{field}: no `q` field"))?)?
            }
            other => floats(&field, other)?,
        };
        let q: Vec<f64> = if v.len() == m.n_q {
            if let Some(x) = &x_flag
                && v[..m.n_u_obj].iter().zip(x).any(|(a, b)| (a - b).abs() > 1e-9)
            {
                return Err(anyhow!("{field}: object part {:?} differs from --x {x:?}", &v[..m.n_u_obj]));
            }
            task.check_object_pose(&format!("{field} object part"), &v[..m.n_u_obj])
                .map_err(|e| anyhow!("{e}"))?;
            v
        } else if v.len() == m.n_a {
            x_flag.as_deref().unwrap_or(default_x).iter().chain(&v).copied().collect()
        } else {
            return Err(anyhow!(
                "{field} = {v:?}: expected {} values (full state) or {} (robot coordinates)",
                m.n_q,
                m.n_a
            ));
        };
        qs.push(q);
    }
    let goal_pose = object_pose(&task, "--goal", a.goal.as_deref(), &task.query.goal)?;
    let goal = task.goal_cost(&goal_pose);
    let settings = TrajoptSettings {
        u_max: a.u_max.unwrap_or(task.trajopt.u_max),
        kappa: a.kappa.unwrap_or(task.trajopt.kappa),
        ..task.trajopt.clone()
    };
    settings.validate().map_err(|e| flag_error(e, "trajopt"))?;
    let n = a.best.unwrap_or(task.sampler.best);
    if n == 0 {
        return Err(anyhow!("--best = 0: must be >= 1"));
    }
    let evals = with_threads(a.threads, || evaluate_all(m, &task.dynamics, &goal, &settings, &qs))?;
    let (ms, me) = metric(&evals, n);
    let failures = evals.iter().filter(|e| !e.status.is_ok()).count();
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    if a.json {
        let rows: Vec<_> = qs
            .iter()
            .zip(&evals)
            .map(|(q, e)| json!({"q": q, "u_r": e.u_r, "cost_smoothed": num(e.cost_smoothed), "cost_exact": num(e.cost_exact), "status": e.status.as_str()}))
            .collect();
        print_json(
            &json!({"configs": rows, "metric": {"smoothed": num(ms), "exact": num(me)}, "best": n, "failures": failures, "u_max": settings.u_max, "kappa": settings.kappa}),
        );
    } else {
        println!(
            "{} configurations, goal {goal_pose:?}, u_max {}, kappa {}",
            qs.len(),
            settings.u_max,
            settings.kappa
        );
        for (q, e) in qs.iter().zip(&evals) {
            println!(
                "  q {:?}  u_r {:?}  smoothed {:.6}  exact {:.6}  {}",
                q, e.u_r, e.cost_smoothed, e.cost_exact, e.status
            );
        }
        println!("n-best metric (N = {n}): smoothed {ms:.6}, exact {me:.6} ({failures} failed evaluations)");
    }
    Ok(())
}
