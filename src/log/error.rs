//! Errors of the logging layer; every message names the file and, where there is one, the topic,
//! and carries its cause's text.

use std::path::PathBuf;

/// A log that cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file (or its directory) could not be created.
    #[error("{}: cannot create the log: {}", path.display(), chain(cause))]
    Create {
        /// The log file.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// Writing or finishing the MCAP file failed.
    #[error("{}: cannot write the log{}: {}", path.display(), topic_suffix(topic), chain(cause))]
    Write {
        /// The log file.
        path: PathBuf,
        /// The topic being written, if any.
        topic: Option<String>,
        /// Cause.
        cause: mcap::McapError,
    },
    /// Flushing the file to disk failed.
    #[error("{}: cannot write the log: {}", path.display(), chain(cause))]
    Flush {
        /// The log file.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// A Foxglove channel asked for a schema that is not embedded.
    #[error("{}: topic `{topic}`: `{schema}` is not an embedded Foxglove schema (known: {known})", path.display())]
    UnknownSchema {
        /// The log file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The requested schema name.
        schema: String,
        /// The embedded schema names.
        known: String,
    },
    /// A custom channel's schema is unusable (malformed, outside the validator's subset, or a
    /// `foxglove.` name).
    #[error("{}: topic `{topic}`: schema `{schema}`: {reason}", path.display())]
    BadSchema {
        /// The log file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The schema name.
        schema: String,
        /// What is wrong.
        reason: String,
    },
    /// A topic was registered twice with different schemas.
    #[error("{}: topic `{topic}` is already a channel with schema `{existing}`, not `{requested}`", path.display())]
    TopicConflict {
        /// The log file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The schema it has.
        existing: String,
        /// The schema asked for.
        requested: String,
    },
    /// A [`ChannelId`](crate::log::ChannelId) that this log did not hand out.
    #[error("{}: unknown channel id {id}", path.display())]
    UnknownChannel {
        /// The log file.
        path: PathBuf,
        /// The id.
        id: usize,
    },
    /// A message that cannot be written: not serializable, containing `null` (a NaN or infinite
    /// number), or not matching the channel's schema.
    #[error("{}: topic `{topic}`: message rejected: {reason}", path.display())]
    BadMessage {
        /// The log file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What is wrong, with the JSON path of the problem.
        reason: String,
    },
    /// The file could not be read.
    #[error("{}: cannot read the log: {}", path.display(), chain(cause))]
    Read {
        /// The log file.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// The file is not an MCAP file at all (wrong magic, too short).
    #[error("{}: not an MCAP file: {reason}", path.display())]
    NotMcap {
        /// The log file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// An error and its sources on one line, `a: b: c` (the cause is kept out of `Error::source` so
/// that `{:#}` printing does not repeat it).
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        let t = c.to_string();
        if !s.ends_with(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        cur = c.source();
    }
    s
}

fn topic_suffix(topic: &Option<String>) -> String {
    topic.as_ref().map(|t| format!(" (topic `{t}`)")).unwrap_or_default()
}
