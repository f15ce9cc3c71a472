//! Criterion benchmarks of whole calls: the contact sampler (the reference sizes), cost
//! landscapes, the planner's nearest-node query, 1000 planner iterations, and the same with the
//! MCAP log sink (the cost of logging: at most 1.25x the time without it), and the refinement of
//! planned paths (target: 2 s per planar path).

use contactplan::landscape::{CellAggregation, LandscapeMethod, LandscapeSpec, compute};
use contactplan::log::Recorder;
use contactplan::math::DenseMat;
use contactplan::planner::{NearestIndex, PlanProblem, PlannerSettings, Reachability, plan};
use contactplan::sampler::{self, Method, SamplerProblem, SamplerSettings};
use contactplan::task::Task;
use contactplan::viz::plan_log::PlanLog;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

fn sampler(c: &mut Criterion) {
    let t = Task::builtin("planar_pushing").unwrap();
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let x = [0.0, 0.0, 0.0];
    let mut g = c.benchmark_group("sampler");
    g.sample_size(10);
    let analytic =
        SamplerSettings { method: Method::Analytic, samples: 50, iterations: 700, ..t.sampler.clone() };
    let randomized = SamplerSettings {
        method: Method::Randomized,
        samples: 50,
        iterations: 100,
        pairs: 100,
        increments: 1,
        ..t.sampler.clone()
    };
    for (name, s) in [("analytic_50x700", analytic), ("randomized_50x100x100", randomized)] {
        let p = SamplerProblem {
            model: &t.model,
            dynamics: &t.dynamics,
            x: &x,
            goal: &goal,
            settings: &s,
            trajopt: &t.trajopt,
        };
        g.bench_function(name, |b| b.iter(|| black_box(sampler::run(&p, 1, false, None).unwrap())));
    }
    g.finish();
}

fn landscapes(c: &mut Criterion) {
    let t = Task::builtin("planar_pushing").unwrap();
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let mut g = c.benchmark_group("landscape");
    g.sample_size(10);
    let methods = [
        ("analytic_100x100", LandscapeMethod::Analytic { kappa: 100.0 }),
        (
            "randomized_100x100x100",
            LandscapeMethod::Randomized {
                sigma_u: 0.1,
                samples: 100,
                increments: 1,
                aggregation: CellAggregation::Mean,
            },
        ),
    ];
    for (name, method) in methods {
        let spec = LandscapeSpec {
            margin: 0.0,
            axes: [0, 1],
            ranges: [[-2.0, 2.0], [-2.0, 2.0]],
            resolution: 100,
            base: vec![0.0, 0.0],
            method,
            seed: 0,
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    compute(&t.model, &t.dynamics, &[0.0, 0.0, 0.0], &goal, &spec, None)
                        .expect("a valid landscape"),
                )
            })
        });
    }
    g.finish();
}

fn planner(c: &mut Criterion) {
    let t = Task::builtin("planar_pushing").unwrap();
    let mut g = c.benchmark_group("planner");
    g.sample_size(10);
    // 1000 iterations: a tolerance no node reaches keeps the planner going.
    let s =
        PlannerSettings { tolerance: 1e-9, max_iterations: 1000, max_nodes: 1_000_000, ..t.planner.clone() };
    let goal = t.goal_cost(&[-1.5, -1.5, 1.0]);
    let p = PlanProblem { settings: &s, ..t.plan_problem(&goal) };
    // As the CLI runs it: on a worker of a rayon pool (the regrasp sampler's pool), so that the
    // planner's serial work does not compete with idle workers for the cores.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    g.bench_function("pushing_1000_iterations", |b| {
        b.iter(|| pool.install(|| black_box(plan(&p, 0, None, &mut ()).unwrap())))
    });
    // The same with the log: the SDK's MCAP writer on its own context, the file finished.
    let dir = std::env::temp_dir().join(format!("contactplan-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plan.mcap");
    g.bench_function("pushing_1000_iterations_logged", |b| {
        b.iter(|| {
            pool.install(|| {
                let mut rec = Recorder::new().write_to(&path).unwrap();
                let r = {
                    let mut log = PlanLog::new(&rec, &t.model, &[-1.5, -1.5, 1.0]);
                    plan(&p, 0, None, &mut log).unwrap()
                };
                rec.finish_file().unwrap();
                black_box(r)
            })
        })
    });
    let _ = std::fs::remove_dir_all(&dir);
    // Nearest node among 10,000.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut index = NearestIndex::new(contactplan::model::ObjectLayout::scalar(3));
    for _ in 0..10_000 {
        let cu: Vec<f64> = (0..3).map(|_| rng.random_range(-2.0..2.0)).collect();
        let b = DenseMat { rows: 3, cols: 2, data: (0..6).map(|_| rng.random_range(-0.3..0.3)).collect() };
        index.push(Reachability::new(&cu, &b, 1e-2));
    }
    let queries: Vec<Vec<f64>> =
        (0..64).map(|_| (0..3).map(|_| rng.random_range(-2.0..2.0)).collect()).collect();
    let mut k = 0;
    g.sample_size(50);
    g.bench_function("nearest_of_10000", |b| {
        b.iter(|| {
            k += 1;
            black_box(index.nearest(&queries[k % 64]))
        })
    });
    g.bench_function("nearest_of_10000_brute_force", |b| {
        b.iter(|| {
            k += 1;
            black_box(index.nearest_brute_force(&queries[k % 64]))
        })
    });
    g.finish();
}

fn refinement(c: &mut Criterion) {
    let mut g = c.benchmark_group("refine");
    g.sample_size(10);
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for (name, seed) in [("planar_pushing", 1), ("planar_hand", 1)] {
        let t = Task::builtin(name).unwrap();
        let goal = t.goal_cost(&t.query.goal);
        let r = pool.install(|| plan(&t.plan_problem(&goal), seed, None, &mut ()).unwrap());
        let mut sim = contactplan::dynamics::Simulator::new(&t.model, t.dynamics.clone());
        let traj = contactplan::trajectory::Trajectory::from_path(&mut sim, &r.nodes, &r.path, 1).unwrap();
        let p = t.refine_problem(&goal);
        g.bench_function(format!("{name}_seed_{seed}"), |b| {
            b.iter(|| {
                pool.install(|| {
                    black_box(contactplan::trajectory::refine::refine(&mut sim, &traj, &p, &t.refine))
                })
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = sampler, landscapes, planner, refinement
}
criterion_main!(benches);
