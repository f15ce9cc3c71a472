//! Rollouts: a command reached over several sub-steps.

use super::status::StepStatus;
use super::step::{Simulator, StepInputError, StepOutput, StepRequest};

/// Result of a rollout.
#[derive(Clone, Debug, PartialEq)]
pub struct RolloutOutcome {
    /// Configuration after the last sub-step.
    pub q: Vec<f64>,
    /// The first status that was not `Solved` (or `Solved`).
    pub status: StepStatus,
    /// Total solver iterations.
    pub iterations: usize,
}

/// Moves the robot command from the current robot configuration to `u` in `n_increments`
/// equal sub-steps (sub-step `k` commands `q_a0 + k / n (u - q_a0)`), stepping with `req`
/// (gradients are not computed). Stops at the first failed sub-step, returning its state.
pub fn rollout(
    sim: &mut Simulator<'_>,
    q: &[f64],
    u: &[f64],
    n_increments: usize,
    req: &StepRequest,
    out: &mut StepOutput,
) -> Result<RolloutOutcome, StepInputError> {
    let model = sim.model();
    let n = n_increments.max(1);
    let qa0: Vec<f64> = q[model.n_u_obj..].to_vec();
    let mut cur = q.to_vec();
    let mut cmd = vec![0.0; model.n_a];
    let mut status = StepStatus::Solved;
    let mut iterations = 0;
    let req = StepRequest { gradients: super::step::Gradients::None, ..*req };
    for k in 1..=n {
        let t = k as f64 / n as f64;
        for i in 0..model.n_a {
            cmd[i] = qa0[i] + t * (u[i] - qa0[i]);
        }
        sim.step_into(&cur, &cmd, &req, out)?;
        iterations += out.iterations;
        let st = out.status();
        if st != StepStatus::Solved && status == StepStatus::Solved {
            status = st;
        }
        if !st.is_ok() {
            break;
        }
        cur.copy_from_slice(&out.q_next);
    }
    Ok(RolloutOutcome { q: cur, status, iterations })
}

/// Command `u` from `q` over `n` steps with `req`: [`rollout`] when `n > 1`, else the step itself
/// (bit for bit: [`rollout`] commands `q_a + (u - q_a)`, which may differ from `u` in its last
/// bit). `out` holds the last step's output. The state reached, or why a step failed (its input
/// error or its status).
pub fn command_over(
    sim: &mut Simulator<'_>,
    q: &[f64],
    u: &[f64],
    n: usize,
    req: &StepRequest,
    out: &mut StepOutput,
) -> Result<Vec<f64>, String> {
    if n <= 1 {
        sim.step_into(q, u, req, out).map_err(|e| e.to_string())?;
        return if out.status().is_ok() { Ok(out.q_next.clone()) } else { Err(out.status().to_string()) };
    }
    let r = rollout(sim, q, u, n, req, out).map_err(|e| e.to_string())?;
    if r.status.is_ok() { Ok(r.q) } else { Err(r.status.to_string()) }
}
