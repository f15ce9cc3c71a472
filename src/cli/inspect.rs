//! `contactplan inspect`: the channels, time range and validity of an MCAP log.

use anyhow::{Result, anyhow};
use contactplan::log::{InspectReport, SchemaCheck, inspect};
use std::path::PathBuf;

/// Arguments of `contactplan inspect`.
#[derive(clap::Args, Debug)]
pub struct InspectArgs {
    /// The MCAP log (required).
    log: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The units of the report's numbers, printed with `--json` as its `units` field.
#[derive(serde::Serialize)]
struct Units {
    file_size: &'static str,
    start_time: &'static str,
    end_time: &'static str,
    first_log_time: &'static str,
    last_log_time: &'static str,
}

const UNITS: Units = Units {
    file_size: "bytes",
    start_time: "ns (MCAP log time)",
    end_time: "ns (MCAP log time)",
    first_log_time: "ns (MCAP log time, per channel)",
    last_log_time: "ns (MCAP log time, per channel)",
};

/// The report with its units.
#[derive(serde::Serialize)]
struct WithUnits<'a> {
    #[serde(flatten)]
    report: &'a InspectReport,
    units: &'a Units,
}

pub fn run(a: InspectArgs) -> Result<()> {
    // A log that is not there is bad input (exit 2); one that cannot be decoded a failed check.
    if let Err(e) = std::fs::metadata(&a.log) {
        return Err(anyhow!("{}: cannot read the log: {e}", a.log.display()));
    }
    super::common::start_work();
    let report = inspect(&a.log)?;
    if a.json {
        // Field order as in the report (`valid` near the top), not sorted as a `Value` would be.
        outln!("{}", serde_json::to_string_pretty(&WithUnits { report: &report, units: &UNITS })?);
    } else {
        print_table(&report);
    }
    if report.is_valid() {
        return Ok(());
    }
    let mut why: Vec<String> = report.problems.clone();
    let bad: Vec<&str> =
        report.channels.iter().filter(|c| c.invalid_count > 0).map(|c| c.topic.as_str()).collect();
    if !bad.is_empty() {
        why.push(format!("{} invalid messages on {}", report.invalid_count(), bad.join(", ")));
    }
    Err(anyhow!("{}: invalid log: {}", a.log.display(), why.join("; ")))
}

fn secs(ns: Option<u64>) -> String {
    ns.map(|t| format!("{}.{:09}", t / 1_000_000_000, t % 1_000_000_000)).unwrap_or_else(|| "-".into())
}

fn print_table(r: &InspectReport) {
    outln!(
        "file      {} ({} bytes, {})",
        r.path.display(),
        r.file_size,
        if r.summary_present { "summary present" } else { "no summary" }
    );
    if let Some(n) = r.chunk_count {
        outln!("chunks    {n}");
    }
    outln!(
        "messages  {} from {} s to {} s (log time)",
        r.message_count,
        secs(r.start_time),
        secs(r.end_time)
    );
    outln!("metadata  {}", if r.metadata.is_empty() { "-".to_string() } else { r.metadata.join(", ") });
    let tw = r.channels.iter().map(|c| c.topic.len()).max().unwrap_or(0).max(5);
    let sw = r.channels.iter().map(|c| c.schema_name.len()).max().unwrap_or(0).max(6);
    let encodings: Vec<String> =
        r.channels.iter().map(|c| format!("{}/{}", c.message_encoding, c.schema_encoding)).collect();
    let ew = encodings.iter().map(String::len).max().unwrap_or(0).max(8);
    outln!("channels");
    outln!(
        "  {:<tw$}  {:<sw$}  {:<ew$}  {:>8}  {:>14}  {:>14}  {:>7}  checked against",
        "topic",
        "schema",
        "encoding",
        "messages",
        "first (s)",
        "last (s)",
        "invalid"
    );
    for (c, enc) in r.channels.iter().zip(&encodings) {
        let against = match c.checked_against {
            SchemaCheck::Protobuf => "protobuf schema in file",
            SchemaCheck::JsonOnly => "JSON only (no schema check)",
            SchemaCheck::Unusable => "nothing (unusable)",
        };
        outln!(
            "  {:<tw$}  {:<sw$}  {:<ew$}  {:>8}  {:>14}  {:>14}  {:>7}  {against}",
            c.topic,
            c.schema_name,
            enc,
            c.message_count,
            secs(c.first_log_time),
            secs(c.last_log_time),
            c.invalid_count
        );
        if let Some(n) = &c.note {
            outln!("  {:<tw$}  note: {n}", "");
        }
        if let Some(e) = &c.first_error {
            outln!("  {:<tw$}  first error: {e}", "");
        }
    }
    for p in &r.problems {
        outln!("problem   {p}");
    }
    outln!("verdict   {}", if r.is_valid() { "valid" } else { "INVALID" });
}
