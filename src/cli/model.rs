//! `contactplan model`: what a task's model is and what the dynamics sees of it at one
//! configuration (coordinates, bodies, contact pairs with their signed distances, the object
//! mass matrix, gravity and spring forces), for debugging a model file.

use super::common::{load_task, parse_vec, print_json};
use super::format::{num_sig, plural_of};
use anyhow::Result;
use contactplan::dynamics::{ModelReport, model_report};
use contactplan::model::Role;
use std::path::PathBuf;

/// Arguments of `contactplan model`.
#[derive(clap::Args, Debug)]
pub struct ModelArgs {
    /// Task file or built-in name [default: planar_pushing].
    task: Option<PathBuf>,
    /// Configuration q, comma-separated, objects then robots [default: the task's start].
    #[arg(long, allow_hyphen_values = true)]
    q: Option<String>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: ModelArgs) -> Result<()> {
    let task = load_task(a.task.as_deref())?;
    let m = &task.model;
    let names = m.coordinate_names();
    let q = match &a.q {
        Some(text) => {
            let mut q = parse_vec("--q", text, Some((m.n_q, &names.join(", "))))?;
            m.normalize_q(&mut q);
            q
        }
        None => task.query.start.clone(),
    };
    let r = model_report(m, task.dynamics.h, &q);
    let points = goal_points_at(&task, &q);
    if a.json {
        let mut v = serde_json::to_value(&r)?;
        v["goal_points"] = serde_json::Value::Array(points);
        print_json(v);
    } else {
        print_text(&r, &task.origin);
        for p in &points {
            outln!(
                "goal point on {} at {}: target {}, weight {}, distance {}",
                p["body"].as_str().unwrap_or(""),
                p["at"],
                p["target"],
                p["weight"],
                num_sig(p["distance"].as_f64().unwrap_or(f64::NAN), 6)
            );
        }
    }
    Ok(())
}

/// Each goal point of the task at `q`: body, point, target, weight, where it is and its
/// distance from the target (m).
fn goal_points_at(task: &contactplan::task::Task, q: &[f64]) -> Vec<serde_json::Value> {
    let m = &task.model;
    let mut frames = contactplan::model::Frames::default();
    m.frames_into(q, &mut frames);
    let round = |v: [f64; 3]| v.map(|x| (x * 1e12).round() / 1e12);
    task.query
        .goal_points
        .iter()
        .map(|p| {
            let at = p.position(&frames).re();
            let d = (0..3).map(|k| (at[k] - p.target[k]).powi(2)).sum::<f64>().sqrt();
            serde_json::json!({
                "body": m.bodies[p.body].name, "point": p.point, "target": p.target,
                "weight": p.weight, "at": round(at), "distance": d,
            })
        })
        .collect()
}

fn print_text(r: &ModelReport, origin: &str) {
    outln!("task {} ({origin})", r.task);
    outln!("coordinates ({}):", r.coordinates.len());
    for (c, q) in r.coordinates.iter().zip(&r.q) {
        let limits = c
            .limits
            .map_or("unlimited".to_string(), |l| format!("[{}, {}]", num_sig(l[0], 6), num_sig(l[1], 6)));
        let mut extra = String::new();
        if c.kp != 0.0 {
            extra += &format!(" kp {}", num_sig(c.kp, 6));
        }
        if c.stiffness != 0.0 || c.damping != 0.0 {
            extra += &format!(
                " spring {} (rest {}) damping {}",
                num_sig(c.stiffness, 6),
                num_sig(c.rest, 6),
                num_sig(c.damping, 6)
            );
        }
        outln!(
            "  {:<20} {:<10} {:<6} {:<14} q = {:<12} {limits}{extra}",
            c.name,
            c.kind,
            role(c.role),
            c.body,
            num_sig(*q, 6)
        );
    }
    outln!("bodies ({}):", r.bodies.len());
    for b in &r.bodies {
        let parent = b.parent.as_deref().unwrap_or("world");
        let mass = if b.mass > 0.0 {
            format!(" mass {} kg, com {:?}", num_sig(b.mass, 6), b.com)
        } else {
            String::new()
        };
        outln!(
            "  {:<20} {} on {parent}{mass}, {}",
            b.name,
            role(b.role),
            plural_of(b.geometries.len(), "geometry", "geometries")
        );
    }
    outln!("contact pairs ({}), signed distance at q:", r.pairs.len());
    for p in &r.pairs {
        outln!("  {:<28} {:<28} mu {:<6} phi {}", p.a, p.b, num_sig(p.mu, 6), num_sig(p.phi, 6));
    }
    let rows = |title: &str, m: &[Vec<f64>]| {
        outln!("{title}:");
        for row in m {
            outln!(
                "  [{}]",
                row.iter().map(|x| format!("{:>11}", num_sig(*x, 6))).collect::<Vec<_>>().join(" ")
            );
        }
    };
    rows("object mass matrix M_u(q)", &r.mass_matrix);
    rows(
        &format!("the step's object cost block eps M_u + h^2 K + h D (eps {})", num_sig(r.mass_scale, 6)),
        &r.cost_matrix,
    );
    let vector = |v: &[f64]| v.iter().map(|x| num_sig(*x, 6)).collect::<Vec<_>>().join(", ");
    outln!("gravity force tau_g(q): [{}]", vector(&r.gravity_force));
    outln!("spring forces -K (q - rest): [{}]", vector(&r.elastic_force));
    outln!(
        "M_u {} and the object forces {} with q",
        if r.varies[0] { "varies" } else { "is constant" },
        if r.varies[1] { "vary" } else { "are constant" }
    );
    if let Some(s) = &r.support {
        outln!("support friction {} (gravity {} m/s^2):", num_sig(s.friction, 6), num_sig(s.gravity, 6));
        for (name, points, force) in &s.bodies {
            outln!("  {name:<20} {points} support points, friction up to {} N", num_sig(*force, 6));
        }
    }
}

fn role(r: Role) -> &'static str {
    match r {
        Role::Object => "object",
        Role::Robot => "robot",
    }
}
