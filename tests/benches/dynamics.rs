//! Criterion benchmarks of the step operations on the reference tasks' representative in-contact
//! states (the same states as `contactplan bench`).

use contactplan::bench::representative_states;
use contactplan::dynamics::{DynamicsSettings, ExactSolver, Gradients, Simulator, StepOutput, StepRequest};
use contactplan::task::Task;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn dynamics(c: &mut Criterion) {
    let allegro = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_ball.toml");
    let tasks = [
        Task::builtin("planar_pushing").unwrap(),
        Task::builtin("planar_hand").unwrap(),
        Task::load(&allegro).unwrap(),
    ];
    for task in &tasks {
        let name = task.model.name.as_str();
        let states = representative_states(task);
        let kappa = task.dynamics.kappa;
        let clarabel = DynamicsSettings { exact_solver: ExactSolver::Clarabel, ..task.dynamics.clone() };
        let ops = [
            ("exact_step", task.dynamics.clone(), StepRequest::exact()),
            ("exact_step_clarabel", clarabel, StepRequest::exact()),
            ("smoothed_step", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::None)),
            ("smoothed_step_b", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::B)),
            ("smoothed_step_ab", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::AB)),
        ];
        let mut group = c.benchmark_group(name);
        for (op, settings, req) in ops {
            let mut sim = Simulator::new(&task.model, settings);
            let mut out = StepOutput::default();
            let mut k = 0;
            group.bench_function(op, |b| {
                b.iter(|| {
                    let s = &states[k % states.len()];
                    k += 1;
                    sim.step_into(black_box(&s.q), black_box(&s.u), &req, &mut out).unwrap();
                    black_box(&out.q_next);
                })
            });
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = dynamics
}
criterion_main!(benches);
