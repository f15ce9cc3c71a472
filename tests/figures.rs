//! `contactplan figures` (the report's Figs. 1-16) and rescaled landscapes (`--normalize`).

use assert_cmd::Command;
use contactplan::figures::{DESCENT_ROW, LANDSCAPE_PANEL, figures};
use contactplan::landscape::{LandscapeMethod, LandscapeSpec, compute, normalize};
use contactplan::plot::FIGURE_CAPTION_HEIGHT;
use contactplan::task::Task;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn bin() -> Command {
    Command::cargo_bin("contactplan").unwrap()
}

/// A fresh empty folder under the system temp folder.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-figures-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Width and height from a PNG file's header, after checking its signature and IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() > 33, "{}: too short for a PNG", path.display());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}: not a PNG signature", path.display());
    assert_eq!(&bytes[12..16], b"IHDR", "{}: no IHDR chunk first", path.display());
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn run_small(dir: &Path, only: &str, seed: &str) -> Value {
    run_small_on(dir, only, seed, "2")
}

fn run_small_on(dir: &Path, only: &str, seed: &str, threads: &str) -> Value {
    let out = bin()
        .args(["figures", "--only", only, "--scale", "small", "--seed", seed, "--threads", threads, "--json"])
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

#[test]
fn one_landscape_and_one_descent_figure_are_written_with_their_names_and_sizes() {
    let dir = fresh_dir("two");
    let v = run_small(&dir, "fig13,fig02", "4");
    let specs = figures();
    let written: Vec<&str> =
        v["figures"].as_array().unwrap().iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(written, ["fig02", "fig13"], "table order");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["fig02.png", "fig13.png"]);
    for f in v["figures"].as_array().unwrap() {
        let name = f["name"].as_str().unwrap();
        let spec = specs.iter().find(|s| s.name == name).unwrap();
        let n = spec.panels.len() as u32;
        let expected = match f["kind"].as_str().unwrap() {
            "landscape" => (n * LANDSCAPE_PANEL.0, FIGURE_CAPTION_HEIGHT + LANDSCAPE_PANEL.1),
            "descent" => (DESCENT_ROW.0, FIGURE_CAPTION_HEIGHT + n * DESCENT_ROW.1),
            k => panic!("unknown kind {k}"),
        };
        let size = png_size(&dir.join(format!("{name}.png")));
        assert_eq!(size, expected, "{name}");
        assert_eq!((f["width"].as_u64().unwrap() as u32, f["height"].as_u64().unwrap() as u32), expected);
        assert_eq!(f["panels"].as_array().unwrap().len(), spec.panels.len(), "{name}");
    }
    // Fig. 2 has three sigma_u panels of 24 x 24 cells at the small scale; the larger sigma_u
    // spreads the costs over a wider range (the report: "greater smoothing").
    let fig02 = &v["figures"][0]["panels"];
    let spread = |k: usize| fig02[k]["max"].as_f64().unwrap() - fig02[k]["min"].as_f64().unwrap();
    assert!(spread(2) > spread(0), "sigma_u 0.3 spread {} vs 0.01 {}", spread(2), spread(0));
    assert_eq!(v["resolution"], 24);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_same_seed_gives_the_same_pngs_whatever_the_threads_and_another_seed_other_ones() {
    let (a, b, c) = (fresh_dir("seed-a"), fresh_dir("seed-b"), fresh_dir("seed-c"));
    run_small(&a, "fig06", "7");
    run_small_on(&b, "fig06", "7", "1");
    run_small(&c, "fig06", "8");
    let read = |d: &Path| std::fs::read(d.join("fig06.png")).unwrap();
    assert_eq!(read(&a), read(&b), "same seed, same picture, on 2 threads or 1");
    assert_ne!(read(&a), read(&c), "another seed draws other initial samples");
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn list_names_the_sixteen_figures() {
    let out = bin().args(["figures", "--list"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let names: Vec<&str> =
        text.lines().filter_map(|l| l.split_whitespace().next()).filter(|w| w.starts_with("fig")).collect();
    let expected: Vec<String> = (1..=16).map(|k| format!("fig{k:02}")).collect();
    assert_eq!(names, expected);
    let out = bin().args(["figures", "--list", "--json"]).output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let kinds: Vec<&str> =
        v["figures"].as_array().unwrap().iter().map(|f| f["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds.len(), 16);
    assert_eq!(kinds.iter().filter(|k| **k == "landscape").count(), 8, "Figs. 1-5 and 10-12");
}

#[test]
fn a_missing_out_folder_is_created_with_its_parents_and_said() {
    let dir = fresh_dir("create");
    let missing = dir.join("no").join("such");
    let out = bin()
        .args(["figures", "--only", "fig06,fig13", "--scale", "small", "--json", "--out"])
        .arg(&missing)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("created the folder {}", missing.display())), "{err}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    assert_eq!(v["figures"].as_array().unwrap().len(), 2);
    assert_eq!(png_size(&missing.join("fig06.png")), (DESCENT_ROW.0, FIGURE_CAPTION_HEIGHT + DESCENT_ROW.1));
    assert!(missing.join("fig13.png").is_file());
    // The second time the folder exists: nothing is said about it.
    let again = bin()
        .args(["figures", "--only", "fig13", "--scale", "small", "--out"])
        .arg(&missing)
        .output()
        .unwrap();
    assert!(again.status.success());
    assert!(!String::from_utf8_lossy(&again.stderr).contains("created the folder"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_at_out_or_a_folder_that_cannot_be_created_is_bad_input_naming_out() {
    let dir = fresh_dir("file");
    let file = dir.join("plain");
    std::fs::write(&file, "x").unwrap();
    for out_dir in [file.clone(), file.join("below")] {
        let out = bin().args(["figures", "--only", "fig13", "--out"]).arg(&out_dir).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{}", out_dir.display());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--out") && err.contains(&out_dir.display().to_string()), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x", "the file is left alone");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn kappa_descents_are_compared_on_the_exact_cost_and_kappa_landscapes_share_one_colour_scale() {
    let dir = fresh_dir("exact");
    let v = run_small(&dir, "fig01,fig12,fig13,fig16", "0");
    let figs = v["figures"].as_array().unwrap();
    let by_name = |n: &str| figs.iter().find(|f| f["name"] == n).unwrap();
    let fig16 = by_name("fig16");
    assert!(fig16["compared_on"].as_str().unwrap().contains("exact dynamics"), "{fig16}");
    assert!(by_name("fig13").get("compared_on").is_none(), "a single row is not compared");
    for p in fig16["panels"].as_array().unwrap() {
        let exact = p["metric"]["exact"].as_f64().expect("the n-best metric on the exact cost");
        let initial = p["initial_metric"]["exact"].as_f64().unwrap();
        assert!(exact.is_finite() && initial.is_finite(), "{p}");
        assert_eq!(p["metric"]["n"], 3);
        let best = p["best_cost_exact"].as_f64().unwrap();
        assert!(best <= p["mean_final_cost_exact"].as_f64().unwrap(), "{p}");
        // The fields that were there before are still there.
        for key in ["mean_final_cost", "best_cost", "mean_initial_cost", "in_contact"] {
            assert!(p.get(key).is_some(), "{key} in {p}");
        }
    }
    assert_eq!(by_name("fig12")["color_scale"], "one colour scale for all panels");
    assert!(by_name("fig01")["color_scale"].as_str().unwrap().starts_with("each panel its own"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unknown_figure_is_bad_input_and_writes_nothing() {
    let dir = fresh_dir("bad");
    let out = bin().args(["figures", "--only", "fig06,fig99"]).arg("--out").arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--only") && err.contains("fig99") && err.contains("fig16"), "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "nothing written");
    let missing = dir.join("no").join("such");
    let out = bin().args(["figures", "--only", "fig99"]).arg("--out").arg(&missing).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!missing.exists(), "bad input creates no folder");
    let out = bin()
        .args(["figures", "--scale", "small", "--resolution", "1"])
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resolution = 1"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn normalized_landscapes_span_zero_to_one_and_keep_the_order_of_cells() {
    let t = Task::builtin("planar_pushing").unwrap();
    let spec = LandscapeSpec {
        axes: [0, 1],
        ranges: [[-2.0, 2.0], [-2.0, 2.0]],
        resolution: 30,
        base: vec![0.0, 0.0],
        method: LandscapeMethod::Analytic { kappa: 10.0 },
        seed: 0,
        margin: 0.0,
    };
    let land =
        compute(&t.model, &t.dynamics, &[0.0; 3], &t.goal_cost(&[2.0, 0.0, 0.0]), &spec, None).unwrap();
    let n = land.normalized();
    assert_eq!(n.cells, land.cells);
    let pairs: Vec<(f64, f64)> =
        land.values.iter().zip(&n.values).filter(|(v, _)| v.is_finite()).map(|(v, w)| (*v, *w)).collect();
    assert!(pairs.len() > 100 && pairs.len() < land.values.len(), "masked cells stay out");
    assert!(land.values.iter().zip(&n.values).all(|(v, w)| v.is_finite() == w.is_finite()));
    assert!(pairs.iter().all(|(_, w)| (0.0..=1.0).contains(w)));
    let lo = pairs.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = pairs.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!((lo, hi), (0.0, 1.0));
    for (k, a) in pairs.iter().enumerate().step_by(7) {
        for b in pairs.iter().skip(k + 1).step_by(11) {
            assert_eq!(a.0.total_cmp(&b.0), a.1.total_cmp(&b.1), "order of {a:?} and {b:?}");
        }
    }
    // A constant landscape becomes all zeros, never NaN; masked cells stay NaN.
    let c = normalize(&[3.5, f64::NAN, 3.5, 3.5]);
    assert_eq!(c[0], 0.0);
    assert!(c[1].is_nan() && c[2] == 0.0 && c[3] == 0.0);
    assert!(normalize(&[f64::NAN]).iter().all(|v| v.is_nan()));
}

#[test]
fn landscape_normalize_writes_costs_in_zero_to_one() {
    let dir = fresh_dir("norm");
    let png = dir.join("land.png");
    let out = bin()
        .args(["landscape", "--goal", "2,0,0", "--resolution", "20", "--normalize", "--json", "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["normalized"], true);
    assert_eq!((v["min"].as_f64(), v["max"].as_f64()), (Some(0.0), Some(1.0)));
    let raw = v["cost_range"].as_array().unwrap();
    assert!(raw[0].as_f64().unwrap() < raw[1].as_f64().unwrap() && raw[1].as_f64().unwrap() > 3.9);
    let values: Vec<f64> = v["values"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap())
        .filter_map(Value::as_f64)
        .collect();
    assert!(!values.is_empty() && values.iter().all(|c| (0.0..=1.0).contains(c)));
    assert!(v["title"].as_str().unwrap().contains("normalized"));
    assert_eq!(png_size(&png), (900, 800));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_flag_values_are_bad_input_before_the_default_folder_is_created() {
    let dir = fresh_dir("flags");
    for (flag, value) in [
        ("--resolution", "-1"),
        ("--resolution", "5000"),
        ("--samples", "0"),
        ("--seed", "-1"),
        ("--threads", "0"),
        ("--scale", "huge"),
        ("--only", "-1"),
    ] {
        let out = bin().current_dir(&dir).args(["figures", flag, value]).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) || err.contains(value), "{flag} {value}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no logs/figures created on bad input");
    let help = bin().args(["figures", "--help"]).output().unwrap();
    let page = String::from_utf8_lossy(&help.stdout);
    for flag in
        ["--out", "--only", "--scale", "--resolution", "--samples", "--seed", "--threads", "--normalize"]
    {
        assert!(page.contains(flag), "{flag} missing from --help");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
