//! MCAP logs: written with `McapLog`, read back with `inspect` and with mcap's own reader, checked
//! against the official Foxglove schemas, and inspected from the command line.

use assert_cmd::Command;
use contactplan::log::{
    Color, CubePrimitive, FoxgloveMessage, FrameTransform, FrameTransforms, LinePrimitive, LineType, Log,
    LogLevel, McapLog, Point3, Pose, PosesInFrame, SceneEntity, SceneEntityDeletion, SceneUpdate,
    SchemaCheck, SpherePrimitive, Vector3, foxglove_schema_value, inspect, validate,
};
use serde::Serialize;
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// A fresh path for a test's log, under cargo's scratch directory for integration tests.
fn log_path(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join("log_mcap").join(name);
    let _ = std::fs::remove_file(&p);
    p
}

const MS: u64 = 1_000_000;

#[derive(Serialize)]
struct Stats {
    iteration: u64,
    nodes: u64,
    best_distance: f64,
}

fn stats_schema() -> Value {
    json!({
        "title": "contactplan.PlannerStats",
        "type": "object",
        "properties": {
            "iteration": {"type": "integer", "minimum": 0},
            "nodes": {"type": "integer", "minimum": 0},
            "best_distance": {"type": "number"}
        },
        "required": ["iteration", "nodes", "best_distance"]
    })
}

/// A small deterministic pseudo-random sequence in [-1, 1) (no extra dependencies).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// One tree node as the planner will draw it: the edge from its parent (a short rollout strip),
/// a cross marking the node, and the object's outline at the node.
fn tree_node(i: u64, rng: &mut Lcg) -> SceneUpdate {
    let t = i * MS;
    let (x, y, th) = (2.0 * rng.next(), 2.0 * rng.next(), 3.1 * rng.next());
    let (px, py) = (x + 0.2 * rng.next(), y + 0.2 * rng.next());
    let blue = Color::rgba(0.2, 0.4, 1.0, 0.6);
    let strip: Vec<Point3> = (0..=4)
        .map(|k| {
            let s = k as f64 / 4.0;
            Point3::new(px + s * (x - px), py + s * (y - py), 0.0)
        })
        .collect();
    let d = 0.03;
    let cross = vec![
        Point3::new(x - d, y, 0.0),
        Point3::new(x + d, y, 0.0),
        Point3::new(x, y - d, 0.0),
        Point3::new(x, y + d, 0.0),
    ];
    let (c, s) = (th.cos() * 0.5, th.sin() * 0.5);
    let outline = vec![
        Point3::new(x + c - s, y + s + c, 0.0),
        Point3::new(x - c - s, y - s + c, 0.0),
        Point3::new(x - c + s, y - s - c, 0.0),
        Point3::new(x + c + s, y + s - c, 0.0),
    ];
    let e = SceneEntity::new(format!("node/{i}"), "world", t)
        .meta("parent", (i / 2).to_string())
        .line(LinePrimitive::new(LineType::LineStrip, strip, 0.01, blue))
        .line(LinePrimitive::new(LineType::LineList, cross, 0.005, blue))
        .line(LinePrimitive::new(LineType::LineLoop, outline, 0.002, Color::rgba(0.5, 0.5, 0.5, 0.3)));
    SceneUpdate::new(vec![e])
}

/// Writes the reference log: every message type the planner uses, on five channels, plus metadata.
fn write_full_log(path: &Path) -> PathBuf {
    let mut log = McapLog::create(path).unwrap();
    let scene = log.foxglove_channel("/scene", SceneUpdate::SCHEMA_NAME).unwrap();
    let tf = log.foxglove_channel("/tf", FrameTransforms::SCHEMA_NAME).unwrap();
    let text = log.foxglove_channel("/log", Log::SCHEMA_NAME).unwrap();
    let path_ch = log.foxglove_channel("/path", PosesInFrame::SCHEMA_NAME).unwrap();
    let stats = log.custom_channel("/stats", "contactplan.PlannerStats", &stats_schema()).unwrap();
    let task = BTreeMap::from([
        ("name".to_string(), "planar_pushing".to_string()),
        ("text".into(), "[task]\n".into()),
    ]);
    log.metadata("task", &task).unwrap();
    log.metadata("params", &BTreeMap::from([("seed".to_string(), "7".to_string())])).unwrap();
    let gray = Color::rgb(0.6, 0.6, 0.6);
    for i in 0..10u64 {
        let t = (i + 1) * 100 * MS;
        let th = 0.1 * i as f64;
        let e = SceneEntity::new("box", "box", t)
            .frame_locked(true)
            .cube(CubePrimitive::new(Pose::identity(), Vector3::new(1.0, 1.0, 0.2), gray))
            .sphere(SpherePrimitive::ball(Point3::new(-0.65, 0.0, 0.0), 0.1, Color::rgba(1.0, 0.3, 0.1, 1.0)))
            .line(LinePrimitive::new(
                LineType::LineStrip,
                vec![Point3::new(0.0, 0.0, 0.0), Point3::new(0.1 * i as f64, -0.05, 0.0)],
                0.01,
                Color::rgb(0.0, 0.8, 0.2),
            ));
        let update = if i == 9 {
            SceneUpdate::new(vec![e]).deletion(SceneEntityDeletion::matching_id("old", t))
        } else {
            SceneUpdate::new(vec![e])
        };
        log.write(scene, t, &update).unwrap();
        let transforms = FrameTransforms {
            transforms: vec![FrameTransform::new(
                "world",
                "box",
                t,
                Pose::planar(0.0, -0.1 * i as f64, 0.0, th),
            )],
        };
        log.write(tf, t, &transforms).unwrap();
        log.write(stats, t, &Stats { iteration: i, nodes: 2 * i + 1, best_distance: 1.0 / (i + 1) as f64 })
            .unwrap();
    }
    log.write(text, 100 * MS, &Log::new(LogLevel::Info, "planner", "started", 100 * MS)).unwrap();
    log.write(text, 1000 * MS, &Log::new(LogLevel::Warning, "planner", "goal not reached", 1000 * MS))
        .unwrap();
    let poses = (0..5).map(|k| Pose::planar(0.0, -0.2 * k as f64, 0.0, 0.0)).collect();
    log.write(path_ch, 1000 * MS, &PosesInFrame::new("world", 1000 * MS, poses)).unwrap();
    assert_eq!(log.message_count(), 33);
    assert_eq!(log.path(), path);
    log.finish().unwrap()
}

fn finite(v: &Value) -> bool {
    match v {
        Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
        Value::Array(a) => a.iter().all(finite),
        Value::Object(m) => m.values().all(finite),
        Value::Null => false,
        _ => true,
    }
}

#[test]
fn a_full_log_reads_back_with_inspect() {
    let path = write_full_log(&log_path("full.mcap"));
    let r = inspect(&path).unwrap();
    assert!(r.is_valid(), "{r:#?}");
    assert!(r.summary_present && r.problems.is_empty());
    assert_eq!(r.message_count, 33);
    assert_eq!((r.start_time, r.end_time), (Some(100 * MS), Some(1000 * MS)));
    assert_eq!(r.metadata, ["task", "params"]);
    assert!(r.chunk_count.unwrap() >= 1);
    let by_topic: HashMap<&str, _> = r.channels.iter().map(|c| (c.topic.as_str(), c)).collect();
    let expect = [
        ("/scene", "foxglove.SceneUpdate", 10, SchemaCheck::Official),
        ("/tf", "foxglove.FrameTransforms", 10, SchemaCheck::Official),
        ("/log", "foxglove.Log", 2, SchemaCheck::Official),
        ("/path", "foxglove.PosesInFrame", 1, SchemaCheck::Official),
        ("/stats", "contactplan.PlannerStats", 10, SchemaCheck::InFile),
    ];
    assert_eq!(r.channels.len(), expect.len());
    for (topic, schema, n, check) in expect {
        let c = by_topic[topic];
        assert_eq!(c.schema_name, schema);
        assert_eq!((c.schema_encoding.as_str(), c.message_encoding.as_str()), ("jsonschema", "json"));
        assert_eq!(c.message_count, n, "{topic}");
        assert_eq!(c.checked_against, check, "{topic}");
        assert_eq!((c.invalid_count, &c.first_error, &c.note), (0, &None, &None), "{topic}");
    }
    assert_eq!(by_topic["/log"].first_log_time, Some(100 * MS));
    assert_eq!(by_topic["/log"].last_log_time, Some(1000 * MS));
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["valid"], true);
    assert_eq!(v["channels"][0]["checked_against"], "official");
}

#[test]
fn a_full_log_reads_back_with_the_mcap_reader() {
    let path = write_full_log(&log_path("full_reader.mcap"));
    let buf = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a summary section");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!((stats.message_count, stats.channel_count, stats.metadata_count), (33, 5, 2));
    assert_eq!((stats.message_start_time, stats.message_end_time), (100 * MS, 1000 * MS));
    assert!(summary.chunk_indexes.iter().all(|c| c.compression == "zstd"));
    let mut names: Vec<_> = summary.schemas.values().map(|s| (s.name.clone(), s.encoding.clone())).collect();
    names.sort();
    assert_eq!(
        names.iter().map(|(n, e)| format!("{n}/{e}")).collect::<Vec<_>>(),
        [
            "contactplan.PlannerStats/jsonschema",
            "foxglove.FrameTransforms/jsonschema",
            "foxglove.Log/jsonschema",
            "foxglove.PosesInFrame/jsonschema",
            "foxglove.SceneUpdate/jsonschema",
        ]
    );
    let mut seq: HashMap<String, u32> = HashMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        assert_eq!(m.log_time, m.publish_time);
        let s = seq.entry(m.channel.topic.clone()).or_default();
        assert_eq!(m.sequence, *s, "per-channel sequence numbers");
        *s += 1;
        let v: Value = serde_json::from_slice(&m.data).expect("JSON");
        assert!(finite(&v), "{v}");
        let schema = m.channel.schema.as_ref().unwrap();
        let stored: Value = serde_json::from_slice(&schema.data).unwrap();
        if let Some(official) = foxglove_schema_value(&schema.name) {
            assert_eq!(&stored, official, "the official schema text is stored");
            validate(official, &v).unwrap();
        } else {
            validate(&stored, &v).unwrap();
        }
        // The message timestamp is the log time.
        let ts = match schema.name.as_str() {
            "foxglove.SceneUpdate" => v["entities"][0]["timestamp"].clone(),
            "foxglove.FrameTransforms" => v["transforms"][0]["timestamp"].clone(),
            "contactplan.PlannerStats" => continue,
            _ => v["timestamp"].clone(),
        };
        assert_eq!(ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap(), m.log_time);
    }
    assert_eq!(seq["/scene"], 10);
    assert_eq!(seq["/path"], 1);
    let task = summary.metadata_indexes.iter().find(|m| m.name == "task").unwrap();
    let task = mcap::read::metadata(&buf, task).unwrap();
    assert_eq!(task.metadata["name"], "planar_pushing");
}

#[test]
fn the_validator_rejects_bad_foxglove_messages_naming_the_path() {
    let schema = foxglove_schema_value("foxglove.SceneUpdate").unwrap();
    let good = serde_json::to_value(tree_node(3, &mut Lcg(1))).unwrap();
    validate(schema, &good).unwrap();
    let mut wrong_type = good.clone();
    wrong_type["entities"][0]["lines"][1]["points"][2]["x"] = json!("0.5");
    assert_eq!(
        validate(schema, &wrong_type).unwrap_err(),
        "entities[0].lines[1].points[2].x: expected number, got string \"0.5\""
    );
    let mut missing = good.clone();
    missing["entities"][0].as_object_mut().unwrap().remove("cubes");
    assert_eq!(validate(schema, &missing).unwrap_err(), "entities[0].cubes: missing required field");
    let mut bad_enum = good.clone();
    bad_enum["entities"][0]["lines"][0]["type"] = json!(3);
    let e = validate(schema, &bad_enum).unwrap_err();
    assert!(
        e.starts_with(
            "entities[0].lines[0].type: expected one of 0 (LINE_STRIP), 1 (LINE_LOOP), 2 (LINE_LIST)"
        ),
        "{e}"
    );
    let mut null = good.clone();
    null["entities"][0]["lines"][0]["thickness"] = Value::Null;
    let e = validate(schema, &null).unwrap_err();
    assert!(e.starts_with("entities[0].lines[0].thickness: expected number, got null"), "{e}");
    let mut nsec = good;
    nsec["entities"][0]["timestamp"]["nsec"] = json!(1_000_000_000u64);
    assert!(
        validate(schema, &nsec).unwrap_err().starts_with("entities[0].timestamp.nsec: 1000000000 is above")
    );
    let log = foxglove_schema_value("foxglove.Log").unwrap();
    let mut l = serde_json::to_value(Log::new(LogLevel::Fatal, "n", "m", 0)).unwrap();
    validate(log, &l).unwrap();
    l["level"] = json!(6);
    assert!(validate(log, &l).unwrap_err().starts_with("level: expected one of 0 (UNKNOWN)"));
}

#[test]
fn write_rejects_nan_and_the_log_stays_valid() {
    let path = log_path("nan.mcap");
    let mut log = McapLog::create(&path).unwrap();
    let tree = log.foxglove_channel("/tree", "foxglove.SceneUpdate").unwrap();
    let stats = log.custom_channel("/stats", "contactplan.PlannerStats", &stats_schema()).unwrap();
    let mut u = tree_node(0, &mut Lcg(3));
    u.entities[0].lines[0].points[1].y = f64::NAN;
    let e = log.write(tree, 0, &u).unwrap_err().to_string();
    assert!(e.contains(&path.display().to_string()), "{e}");
    assert!(e.contains("topic `/tree`") && e.contains("entities[0].lines[0].points[1].y: null"), "{e}");
    let e = log.write(stats, 0, &Stats { iteration: 0, nodes: 1, best_distance: f64::INFINITY }).unwrap_err();
    assert!(e.to_string().contains("topic `/stats`: message rejected: best_distance: null"), "{e}");
    let e = log.write(stats, 0, &json!({"iteration": 0, "nodes": -1, "best_distance": 1.0})).unwrap_err();
    assert!(e.to_string().contains("nodes: -1 is below the minimum 0"), "{e}");
    log.write(tree, 0, &tree_node(0, &mut Lcg(3))).unwrap();
    assert_eq!(log.message_count(), 1);
    log.finish().unwrap();
    let r = inspect(&path).unwrap();
    assert!(r.is_valid(), "{r:#?}");
    assert_eq!(r.message_count, 1);
}

fn write_some(path: &Path, n: u64) -> Result<(), contactplan::log::LogError> {
    let mut log = McapLog::create(path)?;
    let tree = log.foxglove_channel("/tree", "foxglove.SceneUpdate")?;
    let mut rng = Lcg(5);
    for i in 0..n {
        log.write(tree, i * MS, &tree_node(i, &mut rng))?;
    }
    // An early return: the log is dropped here without finish().
    log.foxglove_channel("/broken", "foxglove.NotASchema")?;
    unreachable!()
}

#[test]
fn a_log_dropped_without_finish_is_still_complete() {
    let path = log_path("dropped.mcap");
    let e = write_some(&path, 50).unwrap_err();
    assert!(e.to_string().contains("foxglove.NotASchema"));
    let r = inspect(&path).unwrap();
    assert!(r.summary_present, "{r:#?}");
    assert!(r.is_valid(), "{r:#?}");
    assert_eq!(r.message_count, 50);
    let buf = std::fs::read(&path).unwrap();
    let s = mcap::Summary::read(&buf).unwrap().expect("summary");
    assert_eq!(s.stats.unwrap().message_count, 50);
}

#[test]
fn a_killed_writer_leaves_what_was_flushed_and_no_summary() {
    let path = log_path("killed.mcap");
    let mut log = McapLog::create(&path).unwrap();
    let tree = log.foxglove_channel("/tree", "foxglove.SceneUpdate").unwrap();
    let mut rng = Lcg(9);
    for i in 0..20 {
        log.write(tree, i * MS, &tree_node(i, &mut rng)).unwrap();
    }
    log.flush().unwrap();
    let flushed = std::fs::metadata(&path).unwrap().len();
    // Enough for part of the next chunk to reach the file before the "kill".
    for i in 20..400 {
        log.write(tree, i * MS, &tree_node(i, &mut rng)).unwrap();
    }
    std::mem::forget(log); // as if the process were killed: no drop, no finish
    assert!(std::fs::metadata(&path).unwrap().len() > flushed, "a partial chunk is on disk");
    let r = inspect(&path).unwrap();
    assert!(!r.summary_present && !r.is_valid());
    // Everything flushed and every closed chunk is readable; the open chunk is lost.
    assert!((20..400).contains(&r.message_count), "{}", r.message_count);
    assert!(r.problems[0].contains("no summary"), "{:?}", r.problems);
    assert_eq!(r.channels[0].invalid_count, 0);
}

#[test]
fn truncated_files_never_panic_the_reader() {
    let path = write_full_log(&log_path("to_truncate.mcap"));
    let buf = std::fs::read(&path).unwrap();
    let cut = log_path("truncated.mcap");
    let mut lengths: Vec<usize> = (0..buf.len()).step_by(97).collect();
    lengths.extend([buf.len() - 1, buf.len() - 8, buf.len() - 30]);
    for n in lengths {
        std::fs::write(&cut, &buf[..n]).unwrap();
        match inspect(&cut) {
            Ok(r) => assert!(!r.is_valid(), "a file cut at {n} of {} bytes must be invalid", buf.len()),
            Err(e) => assert!(e.to_string().contains("not an MCAP file"), "{e}"),
        }
    }
    // A flipped byte anywhere is caught: magic, chunk CRC, data or summary section CRC, JSON.
    for at in (0..buf.len()).step_by(331) {
        let mut bad = buf.clone();
        bad[at] ^= 0x55;
        std::fs::write(&cut, &bad).unwrap();
        match inspect(&cut) {
            Ok(r) => assert!(!r.is_valid(), "a flipped byte at {at} of {} is not noticed", buf.len()),
            Err(e) => assert!(e.to_string().contains("not an MCAP file"), "{e}"),
        }
    }
}

#[test]
fn inspect_reports_invalid_messages_from_other_writers() {
    // A log written with mcap directly, bypassing McapLog's checks.
    let path = log_path("foreign.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let fox = foxglove_schema_value("foxglove.Log").unwrap().to_string();
    let s1 = w.add_schema("foxglove.Log", "jsonschema", fox.as_bytes()).unwrap();
    let c1 = w.add_channel(s1, "/log", "json", &BTreeMap::new()).unwrap();
    let s2 = w.add_schema("stats", "jsonschema", stats_schema().to_string().as_bytes()).unwrap();
    let c2 = w.add_channel(s2, "/stats", "json", &BTreeMap::new()).unwrap();
    let c3 = w.add_channel(0, "/raw", "json", &BTreeMap::new()).unwrap();
    let msg = |ch: u16, seq: u32, data: &str| {
        let header =
            mcap::records::MessageHeader { channel_id: ch, sequence: seq, log_time: 5, publish_time: 5 };
        (header, data.to_string())
    };
    let good_log = serde_json::to_string(&Log::new(LogLevel::Info, "n", "m", 5)).unwrap();
    let bad_log = good_log.replace("\"level\":2", "\"level\":9");
    for (h, d) in [
        msg(c1, 0, &good_log),
        msg(c1, 1, &bad_log),
        msg(c1, 2, "{not json"),
        msg(c2, 0, r#"{"iteration": 1, "nodes": 2, "best_distance": 0.5}"#),
        msg(c2, 1, r#"{"iteration": 1, "nodes": 2}"#),
        msg(c3, 0, r#"{"x": 1e400}"#),
        msg(c3, 1, r#"{"x": [1, null]}"#),
        msg(c3, 2, r#"{"x": 1}"#),
    ] {
        w.write_to_known_channel(&h, d.as_bytes()).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let r = inspect(&path).unwrap();
    assert!(!r.is_valid());
    assert!(r.problems.is_empty(), "{:?}", r.problems);
    let c: HashMap<&str, _> = r.channels.iter().map(|c| (c.topic.as_str(), c)).collect();
    assert_eq!((c["/log"].message_count, c["/log"].invalid_count), (3, 2));
    let e = c["/log"].first_error.as_deref().unwrap();
    assert!(
        e.starts_with("message 1 (log time 5 ns): foxglove.Log: level: expected one of 0 (UNKNOWN)"),
        "{e}"
    );
    assert_eq!(c["/stats"].invalid_count, 1);
    assert!(c["/stats"].first_error.as_deref().unwrap().contains("best_distance: missing required field"));
    assert_eq!(c["/raw"].checked_against, SchemaCheck::JsonOnly);
    assert_eq!(c["/raw"].invalid_count, 2);
    assert!(c["/raw"].first_error.as_deref().unwrap().contains("not JSON with finite numbers"));
    assert_eq!(r.invalid_count(), 5);
}

#[test]
fn ten_thousand_tree_nodes_stay_small() {
    let path = log_path("tree10k.mcap");
    let mut log = McapLog::create(&path).unwrap();
    let tree = log.foxglove_channel("/tree", SceneUpdate::SCHEMA_NAME).unwrap();
    let stats = log.custom_channel("/stats", "contactplan.PlannerStats", &stats_schema()).unwrap();
    let mut rng = Lcg(11);
    let mut json_bytes = 0usize;
    let start = std::time::Instant::now();
    for i in 0..10_000u64 {
        let u = tree_node(i, &mut rng);
        json_bytes += serde_json::to_vec(&u).unwrap().len();
        log.write(tree, i * MS, &u).unwrap();
        log.write(stats, i * MS, &Stats { iteration: i, nodes: i + 1, best_distance: 1.0 / (i + 1) as f64 })
            .unwrap();
    }
    log.finish().unwrap();
    let elapsed = start.elapsed();
    let size = std::fs::metadata(&path).unwrap().len();
    let per_node = size as f64 / 10_000.0;
    println!(
        "10,000 tree nodes (+ stats): {size} bytes, {per_node:.0} B per node, JSON {:.0} B per SceneUpdate, {:.1} s",
        json_bytes as f64 / 10_000.0,
        elapsed.as_secs_f64()
    );
    assert!(per_node < 400.0, "{per_node} bytes per node (measured: 300)");
    let r = inspect(&path).unwrap();
    assert!(r.is_valid(), "{r:#?}");
    assert_eq!(r.message_count, 20_000);
}

#[test]
fn the_inspect_command_prints_the_channels_of_a_good_log() {
    let path = write_full_log(&log_path("cli_good.mcap"));
    let out = Command::cargo_bin("contactplan").unwrap().arg("inspect").arg(&path).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for s in [
        "/scene",
        "foxglove.SceneUpdate",
        "/stats",
        "contactplan.PlannerStats",
        "summary present",
        "task, params",
    ] {
        assert!(stdout.contains(s), "`{s}` missing from:\n{stdout}");
    }
    assert!(stdout.contains("verdict   valid"), "{stdout}");
    let out =
        Command::cargo_bin("contactplan").unwrap().arg("inspect").arg(&path).arg("--json").output().unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["valid"], true);
    assert_eq!(v["message_count"], 33);
    assert_eq!(v["channels"].as_array().unwrap().len(), 5);
}

#[test]
fn the_inspect_command_fails_cleanly_on_bad_files() {
    let good = std::fs::read(write_full_log(&log_path("cli_src.mcap"))).unwrap();
    let truncated = log_path("cli_truncated.mcap");
    std::fs::write(&truncated, &good[..good.len() / 2]).unwrap();
    let garbage = log_path("cli_garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    let missing = log_path("cli_missing.mcap");
    for (p, needle) in [
        (&truncated, "invalid log: no summary section"),
        (&garbage, "not an MCAP file"),
        (&missing, "cannot read the log"),
    ] {
        for json in [false, true] {
            let mut cmd = Command::cargo_bin("contactplan").unwrap();
            cmd.arg("inspect").arg(p);
            if json {
                cmd.arg("--json");
            }
            let out = cmd.output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{}: {stderr}", p.display());
            assert!(!stderr.contains("panicked"), "{stderr}");
            assert!(stderr.starts_with(&format!("error: {}", p.display())), "{stderr}");
            assert!(stderr.contains(needle), "`{needle}` missing from: {stderr}");
        }
    }
}

#[test]
fn the_log_layer_is_a_sink_that_imports_nothing_else_of_the_crate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/log");
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "rs") {
            files += 1;
            let text = std::fs::read_to_string(&p).unwrap();
            for line in text.lines() {
                let l = line.trim();
                if let Some(pos) = l.find("crate::") {
                    let rest = &l[pos + "crate::".len()..];
                    assert!(rest.starts_with("log"), "{}: `{l}` reaches outside the log layer", p.display());
                }
            }
        }
    }
    assert!(files >= 6);
}
