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
    let p = PlanProblem { settings: &settings, ..t.plan_problem(&goal_cost) };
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
    // /scene: the start and goal, then one message per node of the reported path, a regrasp's
    // transition motion step by step.
    let reported = contactplan::planner::collapse_regrasps(&r.nodes, &r.path, 3);
    let replayed: usize = reported.iter().map(|&i| r.nodes[i].motion.len().max(1)).sum();
    assert!(reported.iter().any(|&i| r.nodes[i].motion.len() > 1), "the test wants a motion to replay");
    assert_eq!(by_topic["/scene"].message_count as usize, 1 + replayed);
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

// ---------------------------------------------------------------------------------------------
// 3D tasks: the scene at the model's poses, the tree in rotation-vector space, the sampler log.

use contactplan::dynamics::{Simulator, StepRequest};
use contactplan::math::{M3, Pose as ModelPose, V3, quat_log, quat_to_rot};
use contactplan::model::{Frames, Model, Role, Shape};
use contactplan::planner::{Edge, Iteration, Node, PlanFailures, PlanObserver, PlanStatus, Reachability};
use contactplan::sampler::{SampleTrace, SamplerRun};
use contactplan::viz::sampler_log::SamplerLog;
use contactplan::viz::{ObjectSpace, TRIAD_SCALE, object_space_point};
use foxglove::messages::{Pose, SceneEntity};

fn task_3d() -> Task {
    Task::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ball_finger_3d.toml")).unwrap()
}

/// States along a few exact steps from the task's start: the finger pushes the ball off-centre
/// (below and beside its centre), so that it rolls and turns about a general axis.
fn rolled_states(t: &Task, steps: usize) -> Vec<Vec<f64>> {
    let m = &t.model;
    let mut sim = Simulator::new(m, t.dynamics.clone());
    let mut q = t.query.start.clone();
    let mut out = vec![q.clone()];
    for _ in 0..steps {
        let qa = &q[m.n_u_obj..];
        let u = [qa[0] + 0.03, qa[1] + 0.01, qa[2] - 0.01];
        let r = sim.step(&q, &u, &StepRequest::exact()).unwrap();
        assert!(r.status().is_ok(), "{:?}", r.status());
        q = r.q_next;
        out.push(q.clone());
    }
    out
}

/// A tree node (no linearization: the log draws only its configuration and edge).
fn node(m: &Model, q: Vec<f64>, parent: Option<usize>, edge: Edge, iteration: usize) -> Node {
    let n = m.n_u_obj;
    Node {
        c: q.clone(),
        b: contactplan::math::DenseMat::zeros(m.n_q, m.n_a),
        b_tan: contactplan::math::DenseMat::zeros(m.n_v_obj, m.n_a),
        reach: Reachability { c_u: q[..n].to_vec(), sigma_inv: vec![0.0; n * n], lambda_max: 1.0 },
        q,
        parent,
        edge,
        iteration,
        motion: Vec::new(),
    }
}

/// Every message of `topic` as the SDK's typed scene update.
fn scene_updates(msgs: &[DecodedMessage], topic: &str) -> Vec<SceneUpdate> {
    msgs.iter()
        .filter(|d| d.topic == topic)
        .map(|d| SceneUpdate::decode(d.message.as_ref().unwrap().encode_to_vec().as_slice()).unwrap())
        .collect()
}

/// The entities at the end of `updates` (replacement by id).
fn final_entities(updates: &[SceneUpdate]) -> BTreeMap<String, SceneEntity> {
    let mut out = BTreeMap::new();
    for u in updates {
        for e in &u.entities {
            out.insert(e.id.clone(), e.clone());
        }
    }
    out
}

fn by_id<'a>(u: &'a SceneUpdate, id: &str) -> &'a SceneEntity {
    u.entities.iter().find(|e| e.id == id).unwrap_or_else(|| panic!("no entity {id}"))
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

fn xyz(p: &foxglove::messages::Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The position and rotation (rows) of a Foxglove pose.
fn pose_parts(p: &Pose) -> ([f64; 3], [[f64; 3]; 3]) {
    let v = p.position.as_ref().unwrap();
    let q = p.orientation.as_ref().unwrap();
    let r = quat_to_rot(&[q.w, q.x, q.y, q.z]);
    ([v.x, v.y, v.z], [r.r[0].re(), r.r[1].re(), r.r[2].re()])
}

fn rows(m: &M3<f64>) -> [[f64; 3]; 3] {
    [m.r[0].re(), m.r[1].re(), m.r[2].re()]
}

fn same_rot(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> bool {
    a.iter().zip(b).all(|(ra, rb)| close(*ra, rb, 1e-9))
}

/// Checks that `e` draws exactly the geometries of `role` at configuration `q`: a sphere per
/// sphere at its centre, a cube per box at its pose with its full size, a cylinder and two end
/// spheres per capsule; and, for the object, the triad of each ball-joint body along its axes.
fn assert_drawn_at(m: &Model, q: &[f64], role: Role, e: &SceneEntity) {
    let mut frames = Frames::default();
    m.frames_into(q, &mut frames);
    let (mut spheres, mut cubes, mut cylinders) = (Vec::new(), Vec::new(), Vec::new());
    for (g, geom) in m.geometries.iter().enumerate() {
        if geom.body.map(|b| m.bodies[b].role) != Some(role) {
            continue;
        }
        let wp = m.geometry_pose(&frames, g);
        match geom.shape {
            Shape::Sphere { radius } => spheres.push((wp.pos.re(), radius)),
            Shape::Box { half } => cubes.push((wp, half)),
            Shape::Capsule { radius, half_length } => {
                for s in [-1.0, 1.0] {
                    spheres.push((wp.apply(&V3::cst([s * half_length, 0.0, 0.0])).re(), radius));
                }
                cylinders.push((wp, radius, half_length));
            }
        }
    }
    assert_eq!(e.spheres.len(), spheres.len(), "{}: spheres", e.id);
    for (s, (c, r)) in e.spheres.iter().zip(&spheres) {
        let (p, _) = pose_parts(s.pose.as_ref().unwrap());
        assert!(close(p, *c, 1e-9), "{}: sphere at {p:?}, the model's at {c:?}", e.id);
        let size = s.size.as_ref().unwrap();
        assert!(close([size.x, size.y, size.z], [2.0 * r; 3], 1e-12));
    }
    assert_eq!(e.cubes.len(), cubes.len(), "{}: cubes", e.id);
    for (c, (wp, half)) in e.cubes.iter().zip(&cubes) {
        assert!(half.iter().all(|h| h.is_finite()), "3D boxes are finite");
        let (p, r) = pose_parts(c.pose.as_ref().unwrap());
        assert!(close(p, wp.pos.re(), 1e-9) && same_rot(r, rows(&wp.rot)), "{}: cube pose", e.id);
        let size = c.size.as_ref().unwrap();
        assert!(close([size.x, size.y, size.z], half.map(|h| 2.0 * h), 1e-12), "{}: cube size", e.id);
    }
    assert_eq!(e.cylinders.len(), cylinders.len(), "{}: cylinders", e.id);
    for (c, (wp, radius, half_length)) in e.cylinders.iter().zip(&cylinders) {
        // Foxglove cylinders run along their z axis: it is the capsule's x axis.
        let (p, r) = pose_parts(c.pose.as_ref().unwrap());
        let z = [r[0][2], r[1][2], r[2][2]];
        assert!(close(p, wp.pos.re(), 1e-9) && close(z, wp.rot.col(0).re(), 1e-9), "{}: cylinder", e.id);
        let size = c.size.as_ref().unwrap();
        assert!(close([size.x, size.y, size.z], [2.0 * radius, 2.0 * radius, 2.0 * half_length], 1e-12));
    }
    let balls: Vec<usize> = (0..m.bodies.len())
        .filter(|&b| m.bodies[b].role == role && role == Role::Object)
        .filter(|&b| {
            m.bodies[b].joints.iter().any(|&j| m.joints[j].kind == contactplan::model::JointKind::Ball)
        })
        .collect();
    assert_eq!(e.arrows.len(), 3 * balls.len(), "{}: a triad per ball-joint object", e.id);
    for (k, a) in e.arrows.iter().enumerate() {
        let body: &ModelPose<f64> = &frames.body[balls[k / 3]];
        let (p, r) = pose_parts(a.pose.as_ref().unwrap());
        // An arrow points along its pose's x axis: the body's axis k.
        let x = [r[0][0], r[1][0], r[2][0]];
        assert!(close(p, body.pos.re(), 1e-9), "{}: arrow {k} starts at {p:?}", e.id);
        assert!(close(x, body.rot.col(k % 3).re(), 1e-9), "{}: arrow {k} along {x:?}", e.id);
        let size = contactplan::viz::body_size(m, balls[k / 3]);
        assert!((a.shaft_length + a.head_length - TRIAD_SCALE * size).abs() < 1e-12);
        let c = a.color.as_ref().unwrap();
        let rgb = [c.r, c.g, c.b];
        let dominant = (0..3).max_by(|&i, &j| rgb[i].total_cmp(&rgb[j])).unwrap();
        assert_eq!(dominant, k % 3, "{}: x red, y green, z blue", e.id);
    }
}

#[test]
fn the_test_task_is_3d_with_a_ball_joint_and_yaw_pi_is_the_point_0_0_pi() {
    let t = task_3d();
    let m = &t.model;
    assert!(m.has_ball_joint() && (m.n_u_obj, m.n_v_obj, m.n_a) == (7, 6, 3));
    assert_eq!(ObjectSpace::of(m), ObjectSpace::RotationVector { q_index: 0 });
    let yaw_pi = [0.0, 0.0, 0.0, 1.0, 0.1, 0.2, 0.3];
    let p = object_space_point(m, &yaw_pi);
    assert!(close(xyz(&p), [0.0, 0.0, std::f64::consts::PI], 1e-12), "{p:?}");
    // q and -q are the same point (away from angle pi, where r and -r are one rotation); the
    // identity is the origin.
    let (s, c) = 0.6f64.sin_cos();
    let (a, b) = ([c, 0.6 * s, 0.0, 0.8 * s], [-c, -0.6 * s, 0.0, -0.8 * s]);
    let pa = xyz(&object_space_point(m, &[a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0]));
    let pb = xyz(&object_space_point(m, &[b[0], b[1], b[2], b[3], 0.0, 0.0, 0.0]));
    assert!(close(pa, [0.72, 0.0, 0.96], 1e-12) && close(pa, pb, 1e-12), "{pa:?} {pb:?}");
    assert!(close(xyz(&object_space_point(m, &t.query.start[..7])), [0.0; 3], 0.0));
    // Planar tasks keep x, y in the plane and theta along the normal.
    let pushing = Task::builtin("planar_pushing").unwrap();
    assert_eq!(ObjectSpace::of(&pushing.model), ObjectSpace::Planar);
    assert!(ObjectSpace::Planar.axes_entity(0).is_none());
    assert!(close(xyz(&object_space_point(&pushing.model, &[0.3, -0.2, 1.1])), [0.3, -0.2, 1.1], 0.0));
    let hand = Task::builtin("planar_hand").unwrap();
    assert!(close(xyz(&object_space_point(&hand.model, &[0.3, -0.2, 1.1])), [1.1, 0.3, -0.2], 1e-15));
}

/// Logs a hand-made tree of `states` (a command chain, then a regrasp at the last object pose)
/// and its path replay for the 3D task into `path`; returns the tree.
fn log_3d_tree(t: &Task, states: &[Vec<f64>], path: &Path) -> Vec<Node> {
    let m = &t.model;
    let mut tree = vec![node(m, states[0].clone(), None, Edge::Root, 0)];
    for (k, q) in states.iter().enumerate().skip(1) {
        tree.push(node(m, q.clone(), Some(k - 1), Edge::Command(q[m.n_u_obj..].to_vec()), k));
    }
    let mut regrasp = states.last().unwrap().clone();
    regrasp[m.n_u_obj + 2] += 0.05;
    tree.push(node(m, regrasp, Some(states.len() - 1), Edge::Regrasp, states.len()));
    let mut rec = Recorder::new().write_to(path).unwrap();
    {
        let mut log = PlanLog::new(&rec, m, &t.query.goal);
        log.started(&tree[..1]);
        for j in 1..tree.len() {
            let it = Iteration {
                iteration: j - 1,
                subgoal: t.query.goal.clone(),
                towards_goal: true,
                nearest: j - 1,
                added: vec![j],
                failure: None,
                nodes: j + 1,
                best_distance: 1.0 / j as f64,
            };
            log.iteration(&it, &tree[..=j]);
        }
        log.finished(&contactplan::planner::PlanResult {
            status: PlanStatus::NodeLimit,
            nodes: tree.clone(),
            iterations: tree.len() - 1,
            regrasps: 1,
            time_s: 0.0,
            best: tree.len() - 1,
            final_distance: 0.5,
            path: (0..tree.len()).collect(),
            failures: PlanFailures::default(),
            nearest: Default::default(),
        });
    }
    rec.finish_file().unwrap();
    tree
}

#[test]
fn a_3d_plan_log_draws_every_geometry_at_the_models_pose_and_the_tree_in_rotation_vectors() {
    let t = task_3d();
    let m = &t.model;
    let states = rolled_states(&t, 6);
    let turned = quat_log(&[states[6][0], states[6][1], states[6][2], states[6][3]]);
    let angle = turned.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(angle > 0.05 && turned.iter().filter(|x| x.abs() > 1e-3).count() >= 2, "{turned:?}");
    let path = log_path("plan_3d.mcap");
    let tree = log_3d_tree(&t, &states, &path);
    let rep = inspect(&path).unwrap();
    assert!(rep.is_valid(), "{rep:#?}");
    assert_eq!(rep.channels.len(), TOPICS.len());
    let msgs = read_messages(&path).unwrap();

    // /scene: start, goal and table, then the path replayed, every geometry at its pose.
    let scene = scene_updates(&msgs, "/scene");
    assert_eq!(scene.len(), 1 + tree.len());
    let first = &scene[0];
    assert_drawn_at(m, &states[0], Role::Object, by_id(first, "object"));
    assert_drawn_at(m, &states[0], Role::Robot, by_id(first, "robot"));
    let mut goal_q = t.query.goal.clone();
    goal_q.extend_from_slice(&states[0][m.n_u_obj..]);
    let goal = by_id(first, "goal");
    assert_drawn_at(m, &goal_q, Role::Object, goal);
    assert!(goal.arrows.iter().all(|a| a.color.as_ref().unwrap().a < 0.5), "the goal is a ghost");
    let world = by_id(first, "world");
    assert_eq!((world.cubes.len(), world.spheres.len()), (1, 0), "the table");
    let (p, _) = pose_parts(world.cubes[0].pose.as_ref().unwrap());
    let size = world.cubes[0].size.as_ref().unwrap();
    assert!(close(p, [0.0, 0.0, -0.02], 1e-12) && close([size.x, size.y, size.z], [0.6, 0.6, 0.04], 1e-12));
    for (u, n) in scene[1..].iter().zip(&tree) {
        assert_eq!(u.entities.len(), 2);
        assert_drawn_at(m, &n.q, Role::Object, by_id(u, "object"));
        assert_drawn_at(m, &n.q, Role::Robot, by_id(u, "robot"));
    }
    // /rollouts: the newest node's state per iteration.
    let rollouts = scene_updates(&msgs, "/rollouts");
    assert_eq!(rollouts.len(), tree.len() - 1);
    for (u, n) in rollouts.iter().zip(&tree[1..]) {
        assert_drawn_at(m, &n.q, Role::Object, by_id(u, "object"));
    }

    // /tree: the nodes at their quaternions' rotation vectors.
    let rv = |q: &[f64]| quat_log(&[q[0], q[1], q[2], q[3]]);
    let ents = final_entities(&scene_updates(&msgs, "/tree"));
    let ids: Vec<&str> = ents.keys().map(|s| s.as_str()).collect();
    assert_eq!(ids, ["goal", "newest", "path", "subgoal", "tree/axes", "tree/open"]);
    let open = &ents["tree/open"];
    assert_eq!(open.lines.len(), 2, "command edges and regrasp marks");
    let command: Vec<[f64; 3]> = open.lines[0].points.iter().map(xyz).collect();
    let regrasp: Vec<[f64; 3]> = open.lines[1].points.iter().map(xyz).collect();
    let mean = |p: &[[f64; 3]]| {
        let n = p.len() as f64;
        [0, 1, 2].map(|k| p.iter().map(|v| v[k]).sum::<f64>() / n)
    };
    // The root's cross, then one segment per command edge from its parent.
    assert_eq!(command.len(), 6 + 2 * (states.len() - 1));
    assert!(close(mean(&command[..6]), rv(&states[0]), 1e-12));
    for (k, seg) in command[6..].chunks(2).enumerate() {
        assert!(close(seg[0], rv(&states[k]), 1e-12) && close(seg[1], rv(&states[k + 1]), 1e-12), "edge {k}");
    }
    assert_eq!(regrasp.len(), 6);
    assert!(close(mean(&regrasp), rv(states.last().unwrap()), 1e-12));
    let goal_rv = rv(&t.query.goal);
    assert!(close(goal_rv, [0.0, 0.0, 0.2], 1e-12), "{goal_rv:?}");
    let goal_mark = &ents["goal"];
    assert!(close(pose_parts(goal_mark.spheres[0].pose.as_ref().unwrap()).0, goal_rv, 1e-12));
    assert_eq!(goal_mark.texts[0].text, "goal");
    let path_pts: Vec<[f64; 3]> = ents["path"].lines[0].points.iter().map(xyz).collect();
    assert_eq!(path_pts.len(), tree.len());
    for (p, n) in path_pts.iter().zip(&tree) {
        assert!(close(*p, rv(&n.q), 1e-12));
    }
    let newest = pose_parts(ents["newest"].spheres[0].pose.as_ref().unwrap()).0;
    assert!(close(newest, rv(&tree.last().unwrap().q), 1e-12));
    // The axes say what the space is.
    let labels: Vec<&str> = ents["tree/axes"].texts.iter().map(|t| t.text.as_str()).collect();
    for l in ["rx (rad)", "ry (rad)", "rz (rad)"] {
        assert!(labels.contains(&l), "{labels:?}");
    }
    assert!(labels.iter().any(|l| l.contains("rotation vector")), "{labels:?}");
}

#[test]
fn a_3d_sampler_log_draws_each_samples_robot_at_its_pose() {
    let t = task_3d();
    let m = &t.model;
    let x = t.query.start[..m.n_u_obj].to_vec();
    let qa0 = t.query.start[m.n_u_obj..].to_vec();
    let trace = |dy: f64| {
        let trajectory: Vec<Vec<f64>> =
            (0..4).map(|k| vec![qa0[0] + 0.005 * k as f64, qa0[1] + dy, qa0[2] - 0.004 * k as f64]).collect();
        SampleTrace {
            initial: trajectory[0].clone(),
            final_q: trajectory[3].clone(),
            initial_cost: 2.0,
            cost: 1.0 + dy,
            trajectory,
            costs: vec![2.0, 1.6, 1.3, 1.0 + dy],
            failures: 0,
            blocked_steps: 0,
            signed_distance: 0.001,
            in_contact: true,
        }
    };
    let run = SamplerRun {
        samples: vec![trace(0.0), trace(0.03)],
        no_admissible_start: 0,
        ranking: vec![0, 1],
        time_s: 0.1,
    };
    let path = log_path("sampler_3d.mcap");
    let mut rec = Recorder::new().write_to(&path).unwrap();
    SamplerLog::new(&rec).log(m, &x, &t.query.goal, &run);
    rec.finish_file().unwrap();
    let rep = inspect(&path).unwrap();
    assert!(rep.is_valid(), "{rep:#?}");
    let msgs = read_messages(&path).unwrap();
    let full = |qa: &[f64]| x.iter().chain(qa).copied().collect::<Vec<f64>>();
    let scene = scene_updates(&msgs, "/sampler/scene");
    assert_eq!(scene.len(), 1);
    assert_drawn_at(m, &full(&qa0), Role::Object, by_id(&scene[0], "object"));
    let mut goal_q = t.query.goal.clone();
    goal_q.extend_from_slice(&qa0);
    assert_drawn_at(m, &goal_q, Role::Object, by_id(&scene[0], "goal"));
    assert_eq!(by_id(&scene[0], "world").cubes.len(), 1);
    let robots = scene_updates(&msgs, "/sampler/robots");
    let paths = scene_updates(&msgs, "/sampler/paths");
    assert_eq!((robots.len(), paths.len()), (4, 4), "one tick per iteration");
    for (it, (u, p)) in robots.iter().zip(&paths).enumerate() {
        for (i, s) in run.samples.iter().enumerate() {
            let q = full(&s.trajectory[it]);
            assert_drawn_at(m, &q, Role::Robot, by_id(u, &format!("sample/{i}")));
            // The tip's path so far ends at the tip's centre.
            let tip = by_id(p, &format!("path/{i}"));
            assert_eq!(tip.lines.len(), 1, "one robot leaf body: the finger");
            let end = xyz(tip.lines[0].points.last().unwrap());
            let mut frames = Frames::default();
            m.frames_into(&q, &mut frames);
            let g = m.bodies[m.body_index("finger").unwrap()].geometries.last().copied().unwrap();
            assert!(close(end, m.geometry_pose(&frames, g).pos.re(), 1e-12));
        }
    }
}

#[test]
fn planar_logs_have_no_triads_axes_or_world_entity() {
    let path = log_path("plan_planar_entities.mcap");
    plan_into(&path, [0.0, -1.0, 0.0], 0, 300, 0.1);
    let msgs = read_messages(&path).unwrap();
    for topic in ["/tree", "/scene", "/rollouts"] {
        for u in scene_updates(&msgs, topic) {
            for e in &u.entities {
                assert!(e.arrows.is_empty() && e.texts.is_empty(), "{topic}: {}", e.id);
                assert!(!["world", "tree/axes"].contains(&e.id.as_str()), "{topic}: {}", e.id);
            }
        }
    }
    // The planar drawing: the box a prism of the planar thickness, the pusher a sphere.
    let scene = scene_updates(&msgs, "/scene");
    let object = by_id(&scene[0], "object");
    assert_eq!((object.cubes.len(), object.spheres.len()), (1, 0));
    let size = object.cubes[0].size.as_ref().unwrap();
    assert_eq!([size.x, size.y, size.z], [1.0, 1.0, contactplan::viz::PRISM_THICKNESS]);
}

#[test]
fn every_layout_is_json_with_the_logs_topics_and_3d_tasks_get_a_perspective_close_up() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("planners");
    let t3 = task_3d();
    let planar = Task::builtin("planar_pushing").unwrap();
    assert_eq!(contactplan::viz::layout_file(&planar.model), "foxglove_layout.json");
    assert_eq!(contactplan::viz::layout_file(&t3.model), "foxglove_layout_3d.json");
    for file in ["foxglove_layout.json", "foxglove_layout_3d.json"] {
        let v: Json = serde_json::from_str(&std::fs::read_to_string(dir.join(file)).unwrap()).unwrap();
        let c = &v["configById"];
        for topic in TOPICS.iter().filter(|t| t.starts_with("/tree") || t.starts_with("/scene")) {
            let shown = ["3D!tree", "3D!scene"].iter().any(|p| c[p]["topics"][topic]["visible"] == true);
            assert!(shown, "{file}: {topic} shown nowhere");
        }
        assert_eq!(c["3D!tree"]["topics"]["/tree"]["visible"], true);
    }
    let v: Json =
        serde_json::from_str(&std::fs::read_to_string(dir.join("foxglove_layout_3d.json")).unwrap()).unwrap();
    let cam = &v["configById"]["3D!scene"]["cameraState"];
    assert_eq!(cam["perspective"], true);
    let d = cam["distance"].as_f64().unwrap();
    // The camera frames the task's scene: a few times its largest body.
    let size =
        (0..t3.model.bodies.len()).map(|b| contactplan::viz::body_size(&t3.model, b)).fold(0.0, f64::max);
    assert!((2.0 * size..40.0 * size).contains(&d), "distance {d} for bodies of {size} m");
}

/// With goal points, the scene draws each target as a ball and a line from where each point is
/// to its target, with the start and with every state of the replayed path; the last state's
/// lines end at the points of the path's last state.
#[test]
fn goal_points_are_drawn_with_every_state() {
    let path = log_path("goal_points");
    let text = contactplan::task::PLANAR_PUSHING.replace(
        "goal = [0.0, -1.0, 0.0]",
        r#"goal_points = [{ body = "box", point = [0.5, 0.5], target = [0.5, -0.5] },
  { body = "box", point = [-0.5, -0.5], target = [-0.5, -1.5] }]"#,
    );
    let task = Task::parse(&text, "goal_points").unwrap();
    let goal = task.goal_cost(&task.query.goal);
    let mut rec = Recorder::new().write_to(&path).unwrap();
    let r = {
        let mut log =
            PlanLog::new(&rec, &task.model, &task.query.goal).with_goal_points(&task.query.goal_points);
        plan(&task.plan_problem(&goal), 1, None, &mut log).unwrap()
    };
    rec.finish_file().unwrap();
    let msgs = read_messages(&path).unwrap();
    let scene = scene_updates(&msgs, "/scene");
    let drawn: Vec<&SceneEntity> =
        scene.iter().flat_map(|u| &u.entities).filter(|e| e.id == "goal_points").collect();
    assert!(
        drawn.len() > r.path.len(),
        "{} goal point entities for {} path states",
        drawn.len(),
        r.path.len()
    );
    let last = final_entities(&scene)["goal_points"].clone();
    assert_eq!(last.spheres.len(), 2);
    let centre = last.spheres[1].pose.as_ref().and_then(|p| p.position.as_ref()).unwrap();
    assert!(close([centre.x, centre.y, centre.z], [-0.5, -1.5, 0.0], 1e-12), "{centre:?}");
    let corners = goal.points.as_ref().unwrap().positions(&r.nodes[*r.path.last().unwrap()].q);
    let ends = &last.lines[0].points;
    assert!(
        close(xyz(&ends[0]), corners[0], 1e-9) && close(xyz(&ends[2]), corners[1], 1e-9),
        "{ends:?} vs {corners:?}"
    );
}
