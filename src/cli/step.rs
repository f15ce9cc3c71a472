//! `contactplan step`: one step, the scripting interface to the dynamics.

use super::common::{load_task, parse_vec, print_json};
use super::format::{fixed, num, num_sig};
use anyhow::{Result, anyhow};
use contactplan::dynamics::{Gradients, Mode, Simulator, StepRequest, StepStatus};
use serde_json::json;
use std::path::PathBuf;

/// Step mode.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeArg {
    /// The log-barrier smoothed step.
    Smoothed,
    /// The exact step.
    Exact,
}

/// Arguments of `contactplan step`.
#[derive(clap::Args, Debug)]
pub struct StepArgs {
    /// Task file (or `planar_pushing` / `planar_hand`) [default: planar_pushing].
    #[arg(long)]
    task: Option<PathBuf>,
    /// Configuration q, comma-separated, objects then robots (required).
    #[arg(long, allow_hyphen_values = true)]
    q: String,
    /// Command u (absolute robot positions), comma-separated (required).
    #[arg(long, allow_hyphen_values = true)]
    u: String,
    /// Exact or smoothed dynamics.
    #[arg(long, value_enum, default_value = "smoothed")]
    mode: ModeArg,
    /// Barrier weight of the smoothed step, > 0 [default: the task file's [dynamics] kappa].
    #[arg(long, allow_hyphen_values = true)]
    kappa: Option<f64>,
    /// Also compute A = dq+/dq and B = dq+/du (smoothed mode).
    #[arg(long)]
    gradients: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: StepArgs) -> Result<()> {
    let task = load_task(a.task.as_deref())?;
    let m = &task.model;
    let names = m.coordinate_names();
    let q = parse_vec("--q", &a.q, Some((m.n_q, &names.join(", "))))?;
    let u = parse_vec("--u", &a.u, Some((m.n_a, &names[m.n_u_obj..].join(", "))))?;
    let kappa = a.kappa.unwrap_or(task.dynamics.kappa);
    if !(kappa.is_finite() && kappa > 0.0) {
        return Err(anyhow!("--kappa = {}: must be finite and > 0", num(kappa)));
    }
    let mode = match a.mode {
        ModeArg::Exact => Mode::Exact,
        ModeArg::Smoothed => Mode::Smoothed { kappa },
    };
    if a.gradients && mode == Mode::Exact {
        return Err(anyhow!("--gradients: A and B are computed for the smoothed step; use --mode smoothed"));
    }
    let gradients = if a.gradients { Gradients::AB } else { Gradients::None };
    let mut sim = Simulator::new(m, task.dynamics.clone());
    let out = sim.step(&q, &u, &StepRequest { mode, gradients, contacts: true, ..StepRequest::exact() })?;
    let status = out.status();
    let pair_name = |i: usize| {
        let p = &m.pairs[i];
        (m.geometries[p.a].name.clone(), m.geometries[p.b].name.clone())
    };
    if status == StepStatus::Infeasible {
        let pen: Vec<String> = out
            .contacts
            .iter()
            .filter(|c| c.phi < 0.0)
            .map(|c| {
                let (x, y) = pair_name(c.pair);
                format!("{x} - {y}: phi = {} m", num(c.phi))
            })
            .collect();
        return Err(anyhow!(
            "--q = \"{}\": the start penetrates ({}) and no velocity resolves it in one step (status infeasible); fix: move the bodies apart in --q",
            a.q,
            pen.join("; ")
        ));
    }
    super::common::start_work();
    let plane = m.plane;
    if a.json {
        let contacts: Vec<_> = out
            .contacts
            .iter()
            .map(|c| {
                let (x, y) = pair_name(c.pair);
                json!({
                    "a": x, "b": y, "phi": c.phi,
                    "normal": plane.project(c.normal), "force": plane.project(c.force),
                    "point_a": plane.project(c.p_a), "point_b": plane.project(c.p_b),
                })
            })
            .collect();
        let mut obj = json!({
            "q_next": out.q_next,
            "status": status.as_str(),
            "iterations": out.iterations,
            "contacts": contacts,
        });
        if let (Some(am), Some(bm)) = (&out.a, &out.b) {
            let rows =
                |d: &contactplan::math::DenseMat| (0..d.rows).map(|r| d.row(r).to_vec()).collect::<Vec<_>>();
            obj["A"] = json!(rows(am));
            obj["B"] = json!(rows(bm));
        }
        print_json(&obj);
    } else {
        println!("task      {} ({})", m.name, task.origin);
        println!(
            "mode      {}",
            match mode {
                Mode::Exact => "exact".to_string(),
                Mode::Smoothed { kappa } => format!("smoothed, kappa = {}", num(kappa)),
            }
        );
        println!("status    {status} after {} iterations", out.iterations);
        println!("q         {}", fmt_named(&names, &q));
        println!("q_next    {}", fmt_named(&names, &out.q_next));
        println!("contacts  (vectors in task coordinates; force on the first body)");
        for c in &out.contacts {
            let (x, y) = pair_name(c.pair);
            println!(
                "  {x:>14} - {y:<14} phi {:>10}  normal {:>18}  force {}",
                fixed(c.phi, 6),
                fmt_vec(&plane.project(c.normal)),
                fmt_vec(&plane.project(c.force))
            );
        }
        if let (Some(am), Some(bm)) = (&out.a, &out.b) {
            println!("A = dq+/dq");
            for r in 0..am.rows {
                println!("  {}", fmt_vec(am.row(r)));
            }
            println!("B = dq+/du");
            for r in 0..bm.rows {
                println!("  {}", fmt_vec(bm.row(r)));
            }
        }
    }
    if !status.is_ok() {
        eprintln!("warning: the step ended with status {status}");
    }
    Ok(())
}

/// A table row: every entry with 5 decimals in a column of 9.
fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| format!("{:>9}", fixed(x, 5))).collect();
    format!("[{}]", parts.join(", "))
}

fn fmt_named(names: &[String], v: &[f64]) -> String {
    names.iter().zip(v).map(|(n, &x)| format!("{n}={}", num_sig(x, 6))).collect::<Vec<_>>().join(" ")
}
