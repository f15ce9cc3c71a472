//! Cost landscapes reproduce the report's qualitative shapes (Figs. 1-5, 10-12).

mod common;

use common::pushing;
use contactplan::landscape::{CellAggregation, Landscape, LandscapeMethod, LandscapeSpec, compute};
use contactplan::task::Task;

fn land(t: &Task, goal: [f64; 3], method: LandscapeMethod, n: usize) -> Landscape {
    let spec = LandscapeSpec {
        axes: [0, 1],
        ranges: [[-2.0, 2.0], [-2.0, 2.0]],
        resolution: n,
        base: vec![0.0, 0.0],
        method,
        seed: 3,
    };
    compute(&t.model, &t.dynamics, &[0.0, 0.0, 0.0], &t.goal_cost(&goal), &spec, None).unwrap()
}

fn at(l: &Landscape, x: f64, y: f64) -> f64 {
    let n = l.xs.len();
    let nearest = |vs: &[f64], t: f64| {
        (0..vs.len()).min_by(|&a, &b| (vs[a] - t).abs().total_cmp(&(vs[b] - t).abs())).unwrap()
    };
    let (ix, iy) = (nearest(&l.xs, x), nearest(&l.ys, y));
    l.values[iy * n + ix]
}

#[test]
fn penetrating_cells_are_masked() {
    let t = pushing();
    let l = land(&t, [2.0, 0.0, 0.0], LandscapeMethod::Analytic { kappa: 100.0 }, 80);
    // The pusher centre penetrates inside the box grown by the radius: area 1.2^2 - (4 - pi) 0.1^2.
    let area = 1.44 - (4.0 - std::f64::consts::PI) * 0.01;
    let expected = area / 16.0 * 6400.0;
    assert!((l.masked as f64 - expected).abs() < 0.05 * expected, "masked {} vs {expected}", l.masked);
    assert!(at(&l, 0.0, 0.0).is_nan() && at(&l, -1.5, 0.0).is_finite());
    assert_eq!(l.failed, 0);
}

#[test]
fn analytic_landscape_has_its_valley_at_the_left_face() {
    let t = pushing();
    for kappa in [10.0, 100.0, 1000.0] {
        let l = land(&t, [2.0, 0.0, 0.0], LandscapeMethod::Analytic { kappa }, 100);
        let ([x, y], _) = l.minimum().unwrap();
        if kappa <= 100.0 {
            assert!((x + 0.62).abs() < 0.05 && y.abs() < 0.2, "kappa {kappa}: minimum at ({x}, {y})");
        } else {
            // Little smoothing: the grid cell closest to the box wins, on its left side.
            assert!(x < -0.55, "kappa {kappa}: minimum at ({x}, {y})");
        }
        // Far away the cost is the initial distance; next to the right face it is worse.
        assert!((at(&l, -1.9, 1.9) - 4.0).abs() < 1e-2);
        assert!(at(&l, 0.63, 0.0) > 4.0);
    }
    // Smaller kappa contours the landscape more: the left-face valley is deeper.
    let deep =
        |k: f64| at(&land(&t, [2.0, 0.0, 0.0], LandscapeMethod::Analytic { kappa: k }, 100), -0.7, 0.0);
    assert!(deep(10.0) < deep(100.0) && deep(100.0) < deep(1000.0));
}

#[test]
fn randomized_landscape_near_goal_prefers_distance_for_large_sigma_and_the_face_for_small() {
    // Report Figs. 1-2: goal [0.3, 0, 0]. With sigma_u = 0.1 every contact position is worse than
    // staying away; with sigma_u = 0.01 a slight valley appears along the left face.
    let t = pushing();
    let big = land(
        &t,
        [0.3, 0.0, 0.0],
        LandscapeMethod::Randomized {
            sigma_u: 0.1,
            samples: 100,
            increments: 1,
            aggregation: CellAggregation::Mean,
        },
        60,
    );
    let far = at(&big, -1.8, 1.8);
    assert!((far - 0.09).abs() < 1e-9, "far away the box does not move: {far}");
    for (x, y) in [(-0.63, 0.0), (0.0, 0.63), (0.63, 0.0), (0.0, -0.63)] {
        assert!(at(&big, x, y) > far, "contact at ({x}, {y}) is worse: {}", at(&big, x, y));
    }
    let small = land(
        &t,
        [0.3, 0.0, 0.0],
        LandscapeMethod::Randomized {
            sigma_u: 0.01,
            samples: 100,
            increments: 1,
            aggregation: CellAggregation::Mean,
        },
        60,
    );
    let ([x, _], min) = small.minimum().unwrap();
    assert!(min < 0.09 - 1e-6, "a valley below the far-away cost: {min}");
    assert!(x < -0.55 && x > -0.75, "along the left face: x = {x}");
}

#[test]
fn min_aggregation_has_a_sinkhole_at_the_left_face_and_max_is_above_mean() {
    let t = pushing();
    let m = |aggregation| {
        land(
            &t,
            [2.0, 0.0, 0.0],
            LandscapeMethod::Randomized { sigma_u: 0.5, samples: 50, increments: 1, aggregation },
            40,
        )
    };
    let (mean, min, max) = (m(CellAggregation::Mean), m(CellAggregation::Min), m(CellAggregation::Max));
    for i in 0..mean.values.len() {
        if mean.values[i].is_finite() {
            assert!(min.values[i] <= mean.values[i] + 1e-12 && mean.values[i] <= max.values[i] + 1e-12);
        }
    }
    let ([x, _], _) = min.minimum().unwrap();
    assert!(x < -0.5, "min sinkhole on the left: x = {x}");
}

#[test]
fn randomized_landscape_is_the_same_whatever_the_thread_count() {
    let t = pushing();
    let method = LandscapeMethod::Randomized {
        sigma_u: 0.1,
        samples: 20,
        increments: 2,
        aggregation: CellAggregation::Mean,
    };
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| land(&t, [2.0, 0.0, 0.0], method, 24))
    };
    let (a, b) = (go(1), go(2));
    assert_eq!(
        a.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
}
