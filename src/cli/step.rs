//! `contactplan step`: one step, the scripting interface to the dynamics.

use super::common::{load_task, parse_vec, print_json};
use super::format::{fixed, num, num_sig, plural};
use anyhow::{Result, anyhow};
use contactplan::dynamics::{Gradients, Mode, Simulator, StepOutput, StepRequest, StepStatus};
use contactplan::model::Model;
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
    let request = request(&a, task.dynamics.kappa)?;
    let mut sim = Simulator::new(m, task.dynamics.clone());
    let out = sim.step(&q, &u, &request)?;
    let status = out.status();
    if status == StepStatus::Infeasible {
        return Err(infeasible_error(m, &a.q, &out));
    }
    super::common::start_work();
    if a.json {
        print_step_json(m, &out);
    } else {
        outln!("task      {} ({})", m.name, task.origin);
        print_step_text(m, request.mode, &q, &out);
    }
    if !status.is_ok() {
        errln!("warning: the step ended with status {status}");
    }
    Ok(())
}

/// The step asked for: `--mode` with `--kappa` (default: the task's `kappa`), the gradients with
/// `--gradients` (smoothed mode only), the contacts.
fn request(a: &StepArgs, task_kappa: f64) -> Result<StepRequest> {
    let kappa = a.kappa.unwrap_or(task_kappa);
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
    Ok(StepRequest { mode, gradients, contacts: true, ..StepRequest::exact() })
}

/// The names of the two geometries of contact pair `i`.
fn pair_name(m: &Model, i: usize) -> (String, String) {
    let p = &m.pairs[i];
    (m.geometries[p.a].name.clone(), m.geometries[p.b].name.clone())
}

/// An infeasible step from a penetrating `--q` (`q_text` as given): names the penetrating pairs.
fn infeasible_error(m: &Model, q_text: &str, out: &StepOutput) -> anyhow::Error {
    let pen: Vec<String> = out
        .contacts
        .iter()
        .filter(|c| c.phi < 0.0)
        .map(|c| {
            let (x, y) = pair_name(m, c.pair);
            format!("{x} - {y}: phi = {} m", num(c.phi))
        })
        .collect();
    anyhow!(
        "--q = \"{q_text}\": the start penetrates ({}) and no velocity resolves it in one step (status infeasible); fix: move the bodies apart in --q",
        pen.join("; ")
    )
}

/// The step as one JSON object: q_next, status, contacts (and A, B).
fn print_step_json(m: &Model, out: &StepOutput) {
    let plane = m.plane;
    let contacts: Vec<_> = out
        .contacts
        .iter()
        .map(|c| {
            let (x, y) = pair_name(m, c.pair);
            json!({
                "a": x, "b": y, "phi": c.phi,
                "normal": plane.project(c.normal), "force": plane.project(c.force),
                "point_a": plane.project(c.p_a), "point_b": plane.project(c.p_b),
            })
        })
        .collect();
    let mut obj = json!({
        "q_next": out.q_next,
        "status": out.status().as_str(),
        "iterations": out.iterations,
        "contacts": contacts,
    });
    if let (Some(am), Some(bm)) = (&out.a, &out.b) {
        let rows =
            |d: &contactplan::math::DenseMat| (0..d.rows).map(|r| d.row(r).to_vec()).collect::<Vec<_>>();
        obj["A"] = json!(rows(am));
        obj["B"] = json!(rows(bm));
    }
    print_json(obj);
}

/// The step as text: mode, status, q and q_next, the contacts (and A, B).
fn print_step_text(m: &Model, mode: Mode, q: &[f64], out: &StepOutput) {
    let (names, plane) = (m.coordinate_names(), m.plane);
    outln!(
        "mode      {}",
        match mode {
            Mode::Exact => "exact".to_string(),
            Mode::Smoothed { kappa } => format!("smoothed, kappa = {}", num(kappa)),
        }
    );
    outln!("status    {} after {}", out.status(), plural(out.iterations, "iteration"));
    outln!("q         {}", fmt_named(&names, q));
    outln!("q_next    {}", fmt_named(&names, &out.q_next));
    outln!("contacts  (vectors in task coordinates; force on the first body)");
    for c in &out.contacts {
        let (x, y) = pair_name(m, c.pair);
        outln!(
            "  {x:>14} - {y:<14} phi {:>10}  normal {:>18}  force {}",
            fixed(c.phi, 6),
            fmt_vec(&plane.project(c.normal)),
            fmt_vec(&plane.project(c.force))
        );
    }
    if let (Some(am), Some(bm)) = (&out.a, &out.b) {
        outln!("A = dq+/dq");
        for r in 0..am.rows {
            outln!("  {}", fmt_vec(am.row(r)));
        }
        outln!("B = dq+/du");
        for r in 0..bm.rows {
            outln!("  {}", fmt_vec(bm.row(r)));
        }
    }
}

/// A table row: every entry with 5 decimals in a column of 9.
fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| format!("{:>9}", fixed(x, 5))).collect();
    format!("[{}]", parts.join(", "))
}

fn fmt_named(names: &[String], v: &[f64]) -> String {
    names.iter().zip(v).map(|(n, &x)| format!("{n}={}", num_sig(x, 6))).collect::<Vec<_>>().join(" ")
}
