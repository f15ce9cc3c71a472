//! Cost landscapes reproduce the report's qualitative shapes (Figs. 1-5, 10-12).

mod common;

use common::{hand, pushing};
use contactplan::landscape::{
    CellAggregation, CellState, Landscape, LandscapeError, LandscapeMethod, LandscapeSpec, compute,
};
use contactplan::task::Task;

fn land(t: &Task, goal: [f64; 3], method: LandscapeMethod, n: usize) -> Landscape {
    let spec = LandscapeSpec {
        margin: 0.0,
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

fn spec(ranges: [[f64; 2]; 2], base: Vec<f64>, n: usize) -> LandscapeSpec {
    LandscapeSpec {
        margin: 0.0,
        axes: [0, 1],
        ranges,
        resolution: n,
        base,
        method: LandscapeMethod::Analytic { kappa: 100.0 },
        seed: 0,
    }
}

#[test]
fn cells_outside_the_joint_limits_are_masked_apart_from_penetrating_ones() {
    let t = pushing();
    let limits = t.model.robot_limits();
    let s = spec([[-4.0, 4.0], [-4.0, 4.0]], vec![0.0, 0.0], 40);
    let l =
        compute(&t.model, &t.dynamics, &[0.0, 0.0, 0.0], &t.goal_cost(&[2.0, 0.0, 0.0]), &s, None).unwrap();
    let outside = |v: f64, k: usize| v < limits[k][0] || v > limits[k][1];
    let mut expected_outside = 0;
    for (k, state) in l.cells.iter().enumerate() {
        let (x, y) = (l.xs[k % 40], l.ys[k / 40]);
        if outside(x, 0) || outside(y, 1) {
            expected_outside += 1;
            assert_eq!(*state, CellState::OutsideLimits, "cell ({x}, {y})");
            assert!(l.values[k].is_nan());
        } else if x.abs() < 0.5 && y.abs() < 0.5 {
            assert_eq!(*state, CellState::Penetrating, "cell ({x}, {y}) is inside the box");
        } else if x.abs() > 0.7 || y.abs() > 0.7 {
            assert_eq!(*state, CellState::Value, "cell ({x}, {y}) is free");
            assert!(l.values[k].is_finite());
        }
    }
    assert!(expected_outside > 0, "the ranges reach beyond the limits");
    assert_eq!(l.outside_limits, expected_outside);
    assert_eq!(l.masked, l.outside_limits + l.penetrating);
    assert_eq!(l.finite_cells() + l.masked + l.failed, 1600);
}

#[test]
fn every_cell_penetrating_gives_an_empty_landscape() {
    let t = pushing();
    let s = spec([[-0.3, 0.3], [-0.3, 0.3]], vec![0.0, 0.0], 10);
    let l =
        compute(&t.model, &t.dynamics, &[0.0, 0.0, 0.0], &t.goal_cost(&[2.0, 0.0, 0.0]), &s, None).unwrap();
    assert_eq!((l.finite_cells(), l.penetrating, l.outside_limits), (0, 100, 0));
    assert!(l.minimum().is_none());
}

#[test]
fn fixed_values_outside_the_joint_limits_are_refused_by_name() {
    let t = hand();
    let names = t.model.coordinate_names();
    let robot = &names[t.model.n_u_obj..];
    let limits = t.model.robot_limits();
    let mut base = t.query.start[t.model.n_u_obj..].to_vec();
    base[2] = limits[2][1] + 0.5;
    let s = spec([[0.0, 0.5], [0.0, 0.5]], base.clone(), 4);
    let x = &t.query.start[..t.model.n_u_obj];
    let err = compute(&t.model, &t.dynamics, x, &t.goal_cost(&t.query.goal), &s, None).unwrap_err();
    assert_eq!(
        err,
        LandscapeError::FixedOutsideLimits {
            coordinate: robot[2].clone(),
            value: base[2],
            limits: limits[2]
        }
    );
    assert!(err.to_string().contains(&robot[2]), "{err}");
    let short = spec([[0.0, 0.5], [0.0, 0.5]], vec![0.0], 4);
    assert!(matches!(short.validate(&t.model), Err(LandscapeError::Input(_))));
    let flat = spec([[0.5, 0.5], [0.0, 0.5]], t.query.start[t.model.n_u_obj..].to_vec(), 4);
    assert!(matches!(flat.validate(&t.model), Err(LandscapeError::Input(_))));
}

mod cli {
    use assert_cmd::Command;
    use serde_json::Value;
    use std::path::PathBuf;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("contactplan-landscape-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn run(args: &[&str]) -> (i32, String, String) {
        let out = Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
        let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
        (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
    }

    /// No decimal number printed with more than 6 significant digits, no Rust debug formatting.
    fn assert_readable(text: &str) {
        for bad in ["Some(", "None", "Os {", "Error(", "inf", "NaN"] {
            assert!(!text.contains(bad), "`{bad}` in: {text}");
        }
        for token in text.split(|c: char| !(c.is_ascii_digit() || c == '.')) {
            let token = token.trim_matches('.');
            if token.contains('.') {
                let digits = token.replace('.', "");
                let significant = digits.trim_start_matches('0').len();
                assert!(significant <= 6, "`{token}` has {significant} significant digits in: {text}");
            }
        }
    }

    #[test]
    fn an_all_masked_landscape_is_an_error_that_says_why_and_writes_nothing() {
        let png = tmp("all_masked.png");
        let (code, out, err) = run(&[
            "landscape",
            "--x",
            "0,0,0",
            "--goal",
            "2,0,0",
            "--range-x",
            "-0.3,0.3",
            "--range-y",
            "-0.3,0.3",
            "--resolution",
            "10",
            "--out",
            png.to_str().unwrap(),
        ]);
        assert!(code != 0 && code != 101, "exit {code}: {out}{err}");
        assert!(err.contains("penetrates") && err.contains("every cell"), "{err}");
        assert!(!png.exists());
        assert_readable(&err);
        let (code, _, err) =
            run(&["landscape", "--range-x", "4,5", "--resolution", "10", "--out", png.to_str().unwrap()]);
        assert!(code != 0 && code != 101);
        assert!(err.contains("outside the joint limits") && err.contains("pusher_x in [-3, 3]"), "{err}");
        assert!(!png.exists());
    }

    #[test]
    fn fixed_outside_the_joint_limits_names_coordinate_value_and_limits() {
        let png = tmp("fixed.png");
        let (code, _, err) = run(&[
            "landscape",
            "--task",
            "planar_hand",
            "--axes",
            "right_j1,right_j2",
            "--fixed",
            "9,0,0,0",
            "--resolution",
            "4",
            "--out",
            png.to_str().unwrap(),
        ]);
        assert!(code != 0 && code != 101);
        assert!(
            err.contains("--fixed") && err.contains("left_j1 = 9") && err.contains("[-1.571, 0]"),
            "{err}"
        );
        assert!(!png.exists());
    }

    #[test]
    fn json_documents_its_layout_and_the_title_and_summary_read_cleanly() {
        let png = tmp("hand.png");
        let args = [
            "landscape",
            "--task",
            "planar_hand",
            "--goal",
            "0,0.35,3.14159",
            "--axes",
            "right_j1,right_j2",
            "--resolution",
            "12",
            "--out",
            png.to_str().unwrap(),
        ];
        let (code, out, err) = run(&args);
        assert_eq!(code, 0, "{err}");
        assert_readable(&out);
        assert!(err.contains(&format!("wrote {}", png.display())), "{err}");
        let mut with_json = args.to_vec();
        with_json.push("--json");
        let (code, out, _) = run(&with_json);
        assert_eq!(code, 0);
        let v: Value = serde_json::from_str(&out).unwrap();
        let title = v["title"].as_str().unwrap();
        assert_readable(title);
        assert!(title.contains("3.142") && title.contains("object (") && title.contains("fixed"), "{title}");
        let layout = v["layout"].as_str().unwrap();
        assert!(layout.contains("right_j2 = ys[i]") && layout.contains("right_j1 = xs[j]"), "{layout}");
        // values[i][j] is at (xs[j], ys[i]): the reported minimum is there.
        let (xs, ys, values) =
            (v["xs"].as_array().unwrap(), v["ys"].as_array().unwrap(), v["values"].as_array().unwrap());
        let at = v["min_at"].as_array().unwrap();
        let j = xs.iter().position(|x| x == &at[0]).unwrap();
        let i = ys.iter().position(|y| y == &at[1]).unwrap();
        assert_eq!(values[i][j], v["min"]);
        assert_eq!(values.len(), ys.len());
        assert_eq!(values[0].as_array().unwrap().len(), xs.len());
        assert_eq!(v["cells"][i][j], "value");
        let penetrating = v["cells"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|r| r.as_array().unwrap())
            .filter(|c| *c == "penetrating")
            .count();
        assert_eq!(penetrating as u64, v["penetrating"].as_u64().unwrap());
    }
}
