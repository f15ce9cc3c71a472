//! The live view: `plan --live` serves the run with the Foxglove SDK's WebSocket server. A plain
//! WebSocket client (subprotocol `foxglove.sdk.v1`) connects, receives `serverInfo` and an
//! `advertise` that lists `/tree`, subscribes, and receives message data; a second client that
//! connects after the run still receives the final tree with its path (the latched entities).
//! The test waits for the address line the program prints on stderr, never a fixed time.

use foxglove::messages::SceneUpdate;
use prost_reflect::prost::Message as _;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, ChildStderr, Command, Stdio};
use std::time::Duration;
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

/// Reads stderr lines until one starts with `prefix`; returns it.
fn wait_for_line(stderr: &mut BufReader<ChildStderr>, prefix: &str) -> String {
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the program ended before `{prefix}`:\n{seen}");
        if line.starts_with(prefix) {
            return line;
        }
        seen.push_str(&line);
    }
}

/// Starts `contactplan ARGS --json` and reads its stderr until the live view's address line;
/// returns the process, the rest of its stderr, and the address (with the actual port).
fn spawn_live(args: &[&str]) -> (Child, BufReader<ChildStderr>, String) {
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("contactplan"))
        .args(args)
        .arg("--json")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let line = wait_for_line(&mut stderr, "live view: ws://");
    let addr = line.trim_start_matches("live view: ws://").split_whitespace().next().unwrap().to_string();
    assert!(!addr.ends_with(":0"), "the actual port is printed: {line}");
    (child, stderr, addr)
}

fn connect(addr: &str) -> Ws {
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    req.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (ws, resp) = tungstenite::connect(req).expect("the live server accepts the connection");
    assert_eq!(resp.headers()["Sec-WebSocket-Protocol"], "foxglove.sdk.v1");
    if let MaybeTlsStream::Plain(s) = ws.get_ref() {
        // A safety net against a hung test, not a wait: every read below expects data.
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    }
    ws
}

/// Reads until `serverInfo` and an `advertise` listing `topic`; returns that channel's id.
fn handshake(ws: &mut Ws, topic: &str) -> u64 {
    let mut server_info = false;
    loop {
        match ws.read().unwrap() {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                match v["op"].as_str() {
                    Some("serverInfo") => {
                        assert!(v["name"].as_str().unwrap().starts_with("contactplan"), "{v}");
                        server_info = true;
                    }
                    Some("advertise") => {
                        assert!(server_info, "serverInfo comes first");
                        let channels = v["channels"].as_array().unwrap();
                        if let Some(c) = channels.iter().find(|c| c["topic"] == topic) {
                            assert_eq!(c["encoding"], "protobuf");
                            assert_eq!(c["schemaName"], "foxglove.SceneUpdate");
                            return c["id"].as_u64().unwrap();
                        }
                    }
                    _ => {}
                }
            }
            Message::Close(f) => panic!("closed: {f:?}"),
            _ => {}
        }
    }
}

/// Subscribes to `channel` and returns the first message data frame's payload (after the
/// opcode, subscription id and timestamp) and its timestamp.
fn first_message(ws: &mut Ws, channel: u64) -> (u64, Vec<u8>) {
    let sub = json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel}]});
    ws.send(Message::Text(sub.to_string().into())).unwrap();
    loop {
        if let Message::Binary(b) = ws.read().unwrap() {
            // Message data: opcode 1, u32 subscription id, u64 log time, payload.
            if b[0] == 1 {
                assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7);
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                return (t, b[13..].to_vec());
            }
        }
    }
}

fn end(mut child: Child, mut stderr: BufReader<ChildStderr>) {
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "{status}: {rest}");
}

#[test]
fn plan_live_serves_the_tree_while_planning_and_the_final_path_after() {
    let (child, mut stderr, addr) = spawn_live(&["plan", "--live", "127.0.0.1:0", "--live-wait", "--no-log"]);

    // While planning: the planner waits for this subscription (--live-wait), then streams.
    let mut ws = connect(&addr);
    let tree = handshake(&mut ws, "/tree");
    let (t, payload) = first_message(&mut ws, tree);
    let first = SceneUpdate::decode(payload.as_slice()).expect("a SceneUpdate");
    assert_eq!(t, 0, "the first /tree message is the root at time 0");
    assert!(first.entities.iter().any(|e| e.id == "goal"), "{:?}", first.entities);

    // After the run (the server lingers until Ctrl-C): a new client gets the final tree at once.
    wait_for_line(&mut stderr, "live view: serving the final state");
    let mut late = connect(&addr);
    let tree = handshake(&mut late, "/tree");
    let (_, payload) = first_message(&mut late, tree);
    let last = SceneUpdate::decode(payload.as_slice()).unwrap();
    let ids: Vec<&str> = last.entities.iter().map(|e| e.id.as_str()).collect();
    assert!(ids.contains(&"path") && ids.contains(&"tree/block/0"), "{ids:?}");
    drop((ws, late));
    end(child, stderr);
}

#[test]
fn live_flags_are_checked() {
    let out = Command::new(assert_cmd::cargo::cargo_bin("contactplan"))
        .args(["plan", "--live", "nonsense", "--no-log"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "bad input");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--live = \"nonsense\": expected HOST:PORT"));
    let out = Command::new(assert_cmd::cargo::cargo_bin("contactplan"))
        .args(["plan", "--live-wait", "--no-log"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "--live-wait needs --live");
    let out = Command::new(assert_cmd::cargo::cargo_bin("contactplan"))
        .args(["plan", "--live", "127.0.0.1:0", "--live-linger", "-1", "--no-log"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--live-linger = -1"));
    // --live-linger 0: the run ends, the process exits on its own.
    let out = Command::new(assert_cmd::cargo::cargo_bin("contactplan"))
        .args(["plan", "--live", "127.0.0.1:0", "--live-linger", "0", "--no-log"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn sample_live_serves_the_descent() {
    let (child, stderr, addr) = spawn_live(&[
        "sample",
        "--samples",
        "4",
        "--iterations",
        "30",
        "--live",
        "127.0.0.1:0",
        "--live-wait",
    ]);
    let mut ws = connect(&addr);
    let robots = handshake(&mut ws, "/sampler/robots");
    let (_, payload) = first_message(&mut ws, robots);
    let u = SceneUpdate::decode(payload.as_slice()).unwrap();
    assert_eq!(u.entities.len(), 4, "one robot per sample");
    drop(ws);
    end(child, stderr);
}
