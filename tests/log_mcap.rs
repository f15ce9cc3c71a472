//! MCAP logs written through the Foxglove SDK: read back with `inspect` (every message decoded with
//! the protobuf schema stored in the file), with `read_messages` and with mcap's own reader; their
//! contents (topics, official schema names, counts, timestamps equal to the log time, metadata, a
//! finished file); the size of a 10,000-node tree; damaged and foreign files; the CLI.

use assert_cmd::Command;
use contactplan::log::{DecodedMessage, Recorder, SchemaCheck, inspect, read_messages, timestamp};
use contactplan::planner::{PlanProblem, PlanResult, PlannerSettings, plan};
use contactplan::task::Task;
use contactplan::viz::plan_log::{BLOCK, PlanLog, SUB_BLOCK, TICK_NS, TOPICS};
use contactplan::viz::{RunInfo, entity};
use foxglove::Encode;
use foxglove::messages::{Log, Point3, SceneUpdate};
use prost_reflect::prost::Message;
use prost_reflect::{DynamicMessage, ReflectMessage, Value};
use serde_json::Value as Json;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// A fresh path for a test's log, under cargo's scratch directory for integration tests.
fn log_path(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join("log_mcap").join(name);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    let _ = std::fs::remove_file(&p);
    p
}

/// Plans planar pushing towards `goal` with the log on, into `path`; `tolerance` 1e-9 keeps the
/// planner going until `max_nodes`.
fn plan_into(path: &Path, goal: [f64; 3], seed: u64, max_nodes: usize, tolerance: f64) -> PlanResult {
    let t = Task::builtin("planar_pushing").unwrap();
    let settings =
        PlannerSettings { max_nodes, max_iterations: 100 * max_nodes, tolerance, ..t.planner.clone() };
    let goal_cost = t.goal_cost(&goal);
    let p = PlanProblem {
        model: &t.model,
        dynamics: &t.dynamics,
        trajopt: &t.trajopt,
        sampler: &t.sampler,
        settings: &settings,
        start: &t.query.start,
        goal: &goal_cost,
        object_bounds: &t.query.object_bounds,
    };
    let mut rec = Recorder::new().write_to(path).unwrap();
    let info = RunInfo {
        origin: t.origin.clone(),
        source: t.source.clone(),
        parameters: BTreeMap::from([("seed".to_string(), seed.to_string())]),
    };
    info.write(&rec).unwrap();
    let result = {
        let mut log = PlanLog::new(&rec, &t.model, &goal);
        plan(&p, seed, None, &mut log).unwrap()
    };
    assert_eq!(rec.finish_file().unwrap().as_deref(), Some(path));
    result
}

fn field<'a>(m: &'a DynamicMessage, name: &str) -> std::borrow::Cow<'a, Value> {
    m.get_field_by_name(name).unwrap_or_else(|| panic!("no field {name}"))
}

/// A `google.protobuf.Timestamp` (the SDK's encoding of `foxglove.Timestamp`) in nanoseconds.
fn nanos(ts: &Value) -> u64 {
    let ts = ts.as_message().unwrap();
    assert_eq!(ts.descriptor().full_name(), "google.protobuf.Timestamp");
    let s = ts.get_field_by_name("seconds").map_or(0, |v| v.as_i64().unwrap());
    let n = ts.get_field_by_name("nanos").map_or(0, |v| v.as_i32().unwrap());
    (s * 1_000_000_000 + i64::from(n)) as u64
}

/// The timestamps a message carries (every entity's, or the message's own).
fn timestamps(d: &DecodedMessage) -> Vec<u64> {
    let m = d.message.as_ref().unwrap();
    match d.schema_name.as_str() {
        "foxglove.SceneUpdate" => field(m, "entities")
            .as_list()
            .unwrap()
            .iter()
            .map(|e| nanos(&field(e.as_message().unwrap(), "timestamp")))
            .collect(),
        "foxglove.Log" => vec![nanos(&field(m, "timestamp"))],
        _ => Vec::new(),
    }
}

#[test]
fn a_plan_log_holds_the_documented_channels_and_reads_back() {
    let path = log_path("plan.mcap");
    let r = plan_into(&path, [-1.5, -1.5, 1.0], 1, 2000, 0.1);
    let rep = inspect(&path).unwrap();
    assert!(rep.is_valid(), "{rep:#?}");
    assert!(rep.summary_present && rep.problems.is_empty());
    assert_eq!(rep.metadata, ["task", "parameters"]);
    let by_topic: HashMap<&str, _> = rep.channels.iter().map(|c| (c.topic.as_str(), c)).collect();
    let expect = [
        ("/tree", "foxglove.SceneUpdate"),
        ("/rollouts", "foxglove.SceneUpdate"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/stats", "plannerstats.PlannerStats"),
        ("/log", "foxglove.Log"),
    ];
    assert_eq!(rep.channels.len(), TOPICS.len());
    for (topic, schema) in expect {
        let c = by_topic[topic];
        assert_eq!(c.schema_name, schema, "{topic}");
        assert_eq!((c.schema_encoding.as_str(), c.message_encoding.as_str()), ("protobuf", "protobuf"));
        assert_eq!(c.checked_against, SchemaCheck::Protobuf);
        assert_eq!((c.invalid_count, &c.first_error, &c.note), (0, &None, &None), "{topic}");
    }
    assert_eq!(by_topic["/stats"].message_count as usize, r.iterations, "one stats message per iteration");
    let rollouts = by_topic["/rollouts"].message_count as usize;
    assert!(rollouts > 0 && rollouts <= r.iterations, "one per iteration that added a node");
    // /scene: the start and goal, then one message per path node.
    assert_eq!(by_topic["/scene"].message_count as usize, 1 + r.path.len());
    assert_eq!(by_topic["/stats"].last_log_time, Some(r.iterations as u64 * TICK_NS));

    // Every message decodes; its timestamps are its log time; sequence numbers grow per channel.
    let msgs = read_messages(&path).unwrap();
    assert_eq!(msgs.len() as u64, rep.message_count);
    let mut seq: HashMap<&str, u32> = HashMap::new();
    let mut stats_nodes = Vec::new();
    for d in &msgs {
        let m = d.message.as_ref().unwrap_or_else(|e| panic!("{}: {e}", d.topic));
        assert_eq!(d.log_time, d.publish_time);
        for t in timestamps(d) {
            assert_eq!(t, d.log_time, "{}", d.topic);
        }
        let s = seq.entry(&d.topic).or_default();
        assert!(d.sequence > *s || *s == 0, "{}: sequence {} after {s}", d.topic, d.sequence);
        *s = d.sequence;
        if d.topic == "/stats" {
            stats_nodes.push(field(m, "nodes").as_u64().unwrap());
        }
    }
    assert_eq!(stats_nodes.last().copied(), Some(r.nodes.len() as u64));
    assert!(stats_nodes.windows(2).all(|w| w[0] <= w[1]));
    // The final path is drawn on /tree, the final event names the status.
    let last_tree = msgs.iter().rev().find(|d| d.topic == "/tree").unwrap();
    let ents = field(last_tree.message.as_ref().unwrap(), "entities");
    let e0 = ents.as_list().unwrap()[0].as_message().unwrap().clone();
    assert_eq!(field(&e0, "id").as_str(), Some("path"));
    let last_log = msgs.iter().rev().find(|d| d.topic == "/log").unwrap();
    let text = field(last_log.message.as_ref().unwrap(), "message").as_str().unwrap().to_string();
    assert!(text.starts_with("reached"), "{text}");

    // mcap's own reader agrees: zstd chunks, statistics, metadata content.
    let buf = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a summary section");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!((stats.message_count, stats.channel_count, stats.metadata_count), (rep.message_count, 5, 2));
    assert!(summary.chunk_indexes.iter().all(|c| c.compression == "zstd"));
    let task = summary.metadata_indexes.iter().find(|m| m.name == "task").unwrap();
    let task = mcap::read::metadata(&buf, task).unwrap();
    assert_eq!(task.metadata["origin"], "built-in:planar_pushing");
    assert!(task.metadata["task_toml"].contains("[planner]"));
    let params = summary.metadata_indexes.iter().find(|m| m.name == "parameters").unwrap();
    assert_eq!(mcap::read::metadata(&buf, params).unwrap().metadata["seed"], "1");
}

/// The tree's entities at the end: Foxglove's replacement by id over all `/tree` updates.
fn final_tree_entities(msgs: &[DecodedMessage]) -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    for d in msgs.iter().filter(|d| d.topic == "/tree") {
        for e in field(d.message.as_ref().unwrap(), "entities").as_list().unwrap() {
            ids.insert(field(e.as_message().unwrap(), "id").as_str().unwrap().to_string());
        }
    }
    ids
}

#[test]
fn ten_thousand_tree_nodes_are_few_entities_and_a_log_linear_in_the_nodes() {
    let mut sizes = Vec::new();
    for n in [2_500, 10_000] {
        let path = log_path(&format!("tree{n}.mcap"));
        let t0 = std::time::Instant::now();
        let r = plan_into(&path, [-1.5, -1.5, 1.0], 0, n, 1e-9);
        let elapsed = t0.elapsed().as_secs_f64();
        assert_eq!(r.nodes.len(), n);
        let size = std::fs::metadata(&path).unwrap().len();
        let msgs = read_messages(&path).unwrap();
        let tree_bytes: usize = msgs
            .iter()
            .filter(|d| d.topic == "/tree")
            .map(|d| d.message.as_ref().unwrap().encoded_len())
            .sum();
        let ids = final_tree_entities(&msgs);
        let blocks = ids.iter().filter(|i| i.starts_with("tree/block/")).count();
        println!(
            "{n} nodes, {} iterations: {size} bytes ({:.0} B per node), /tree protobuf {:.0} B per node before compression, {} entities on /tree ({blocks} blocks), {elapsed:.2} s planning + logging",
            r.iterations,
            size as f64 / n as f64,
            tree_bytes as f64 / n as f64,
            ids.len()
        );
        // Nodes join their block SUB_BLOCK at a time; the rest stay in `tree/open`.
        assert_eq!(blocks, (n / SUB_BLOCK * SUB_BLOCK).div_ceil(BLOCK));
        assert!(ids.len() <= blocks + 5, "{ids:?}");
        let rep = inspect(&path).unwrap();
        assert!(rep.is_valid(), "{:?}", rep.problems);
        sizes.push(size as f64 / n as f64);
    }
    // Linear growth: bytes per node do not grow with the tree.
    assert!(sizes[1] < 1.25 * sizes[0], "bytes per node {sizes:?}");
    assert!(sizes[1] < 600.0, "bytes per node {sizes:?}");
}

#[test]
fn a_recorder_dropped_without_finishing_still_leaves_a_finished_file() {
    let path = log_path("dropped.mcap");
    {
        let rec = Recorder::new().write_to(&path).unwrap();
        let tree = rec.scene_channel("/tree");
        for i in 0..50u64 {
            tree.log(
                i * TICK_NS,
                &SceneUpdate { deletions: vec![], entities: vec![entity(format!("e{i}"), i * TICK_NS)] },
            );
        }
        // An early return or a panic: the recorder is dropped here.
    }
    let r = inspect(&path).unwrap();
    assert!(r.summary_present && r.is_valid(), "{r:#?}");
    assert_eq!(r.message_count, 50);
}

#[test]
fn a_killed_writer_leaves_what_was_flushed_and_no_summary() {
    let path = log_path("killed.mcap");
    let rec = Recorder::new().write_to(&path).unwrap();
    let tree = rec.scene_channel("/tree");
    let point = |i: u64| Point3 { x: i as f64 * 1e-3, y: (i as f64).sin(), z: 0.0 };
    let update = |i: u64| {
        let mut e = entity(format!("e{i}"), i);
        e.lines.push(contactplan::viz::line(
            foxglove::messages::line_primitive::Type::LineStrip,
            (0..50).map(|k| point(i + k)).collect(),
            0.01,
            contactplan::viz::rgba(0.1, 0.2, 0.3, 1.0),
        ));
        SceneUpdate { deletions: vec![], entities: vec![e] }
    };
    for i in 0..20 {
        tree.log(i, &update(i));
    }
    rec.flush().unwrap();
    let flushed = std::fs::metadata(&path).unwrap().len();
    for i in 20..2000 {
        tree.log(i, &update(i));
    }
    std::mem::forget(tree);
    std::mem::forget(rec); // as if the process were killed: no drop, no finish
    assert!(std::fs::metadata(&path).unwrap().len() >= flushed);
    let r = inspect(&path).unwrap();
    assert!(!r.summary_present && !r.is_valid());
    assert!((20..2000).contains(&r.message_count), "{}", r.message_count);
    assert!(r.problems[0].contains("no summary"), "{:?}", r.problems);
    assert_eq!(r.channels[0].invalid_count, 0);
}

#[test]
fn truncated_or_corrupt_files_never_panic_the_reader() {
    let path = log_path("to_truncate.mcap");
    plan_into(&path, [0.0, -1.0, 0.0], 0, 2000, 0.1);
    let buf = std::fs::read(&path).unwrap();
    let cut = log_path("truncated.mcap");
    let mut lengths: Vec<usize> = (0..buf.len()).step_by(buf.len() / 150).collect();
    lengths.extend([buf.len() - 1, buf.len() - 8, buf.len() - 30]);
    for n in lengths {
        std::fs::write(&cut, &buf[..n]).unwrap();
        match inspect(&cut) {
            Ok(r) => assert!(!r.is_valid(), "a file cut at {n} of {} bytes must be invalid", buf.len()),
            Err(e) => assert!(e.to_string().contains("not an MCAP file"), "{e}"),
        }
    }
    // A flipped byte anywhere is caught: magic, chunk CRC, data or summary section CRC.
    for at in (0..buf.len()).step_by(buf.len() / 120) {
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
    // A log written with mcap directly, bypassing the SDK's typed channels.
    let path = log_path("foreign.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let schema = |s: Option<foxglove::Schema>| s.unwrap();
    let log_schema = schema(Log::get_schema());
    let scene_schema = schema(SceneUpdate::get_schema());
    let s1 = w.add_schema(&log_schema.name, "protobuf", &log_schema.data).unwrap();
    let c1 = w.add_channel(s1, "/log", "protobuf", &BTreeMap::new()).unwrap();
    let s2 = w.add_schema(&scene_schema.name, "protobuf", &scene_schema.data).unwrap();
    let c2 = w.add_channel(s2, "/tree", "protobuf", &BTreeMap::new()).unwrap();
    let c3 = w.add_channel(0, "/raw", "json", &BTreeMap::new()).unwrap();
    let s4 = w.add_schema("foxglove.Log", "protobuf", b"not a descriptor set").unwrap();
    let c4 = w.add_channel(s4, "/broken", "protobuf", &BTreeMap::new()).unwrap();
    let c5 = w.add_channel(0, "/cbor", "cbor", &BTreeMap::new()).unwrap();
    let enc = |m: &dyn Fn(&mut Vec<u8>)| {
        let mut v = Vec::new();
        m(&mut v);
        v
    };
    let good_log = Log { timestamp: Some(timestamp(5)), level: 2, message: "m".into(), ..Default::default() };
    let bad_level = Log { level: 9, ..good_log.clone() };
    let mut nan = entity("e", 5);
    nan.lines.push(contactplan::viz::line(
        foxglove::messages::line_primitive::Type::LineList,
        vec![Point3::default(), Point3 { x: 1.0, y: f64::NAN, z: 0.0 }],
        0.01,
        contactplan::viz::rgba(1.0, 0.0, 0.0, 1.0),
    ));
    let nan_update = SceneUpdate { deletions: vec![], entities: vec![nan] };
    let good_update = SceneUpdate { deletions: vec![], entities: vec![entity("ok", 5)] };
    let msgs: Vec<(u16, Vec<u8>)> = vec![
        (c1, enc(&|b| Encode::encode(&good_log, b).unwrap())),
        (c1, enc(&|b| Encode::encode(&bad_level, b).unwrap())),
        (c1, vec![0xff, 0xff, 0xff]),
        (c2, enc(&|b| Encode::encode(&good_update, b).unwrap())),
        (c2, enc(&|b| Encode::encode(&nan_update, b).unwrap())),
        (c3, br#"{"x": 1e400}"#.to_vec()),
        (c3, br#"{"x": 1}"#.to_vec()),
        (c4, enc(&|b| Encode::encode(&good_log, b).unwrap())),
        (c5, vec![0xa0]),
    ];
    for (seq, (ch, data)) in msgs.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: *ch,
            sequence: seq as u32,
            log_time: 5,
            publish_time: 5,
        };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let r = inspect(&path).unwrap();
    assert!(!r.is_valid());
    assert!(r.problems.is_empty(), "{:?}", r.problems);
    let c: HashMap<&str, _> = r.channels.iter().map(|c| (c.topic.as_str(), c)).collect();
    assert_eq!((c["/log"].message_count, c["/log"].invalid_count), (3, 2));
    let e = c["/log"].first_error.as_deref().unwrap();
    assert_eq!(e, "message 1 (log time 5 ns): foxglove.Log: level: 9 is not a value of foxglove.Log.Level");
    assert_eq!(c["/tree"].invalid_count, 1);
    let e = c["/tree"].first_error.as_deref().unwrap();
    assert!(e.ends_with("entities[0].lines[0].points[1].y: NaN is not finite"), "{e}");
    assert_eq!(c["/raw"].checked_against, SchemaCheck::JsonOnly);
    assert!(c["/raw"].note.as_deref().unwrap().contains("not validated against a JSON Schema"));
    assert_eq!(c["/raw"].invalid_count, 1);
    assert_eq!(c["/broken"].checked_against, SchemaCheck::Unusable);
    assert!(c["/broken"].note.as_deref().unwrap().contains("not a protobuf FileDescriptorSet"));
    assert_eq!(c["/cbor"].checked_against, SchemaCheck::Unusable);
    assert_eq!(r.invalid_count(), 2 + 1 + 1 + 1 + 1);
}

#[test]
fn the_inspect_command_prints_the_channels_of_a_good_log() {
    let path = log_path("cli_good.mcap");
    plan_into(&path, [0.0, -1.0, 0.0], 0, 2000, 0.1);
    let out = Command::cargo_bin("contactplan").unwrap().arg("inspect").arg(&path).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for s in [
        "/tree",
        "foxglove.SceneUpdate",
        "/stats",
        "plannerstats.PlannerStats",
        "protobuf/protobuf",
        "summary present",
        "task, parameters",
    ] {
        assert!(stdout.contains(s), "`{s}` missing from:\n{stdout}");
    }
    assert!(stdout.contains("verdict   valid"), "{stdout}");
    let out =
        Command::cargo_bin("contactplan").unwrap().arg("inspect").arg(&path).arg("--json").output().unwrap();
    assert!(out.status.success());
    let v: Json = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["valid"], true);
    assert_eq!(v["channels"].as_array().unwrap().len(), 5);
    assert_eq!(v["channels"][0]["checked_against"], "protobuf");
}

#[test]
fn the_inspect_command_fails_cleanly_on_bad_files() {
    let src = log_path("cli_src.mcap");
    plan_into(&src, [0.0, -1.0, 0.0], 0, 2000, 0.1);
    let good = std::fs::read(&src).unwrap();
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
            // A missing log is bad input (2), one that cannot be decoded a failed check (1).
            let code = if p == &missing { 2 } else { 1 };
            assert_eq!(out.status.code(), Some(code), "{}: {stderr}", p.display());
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
    assert!(files >= 5);
}
