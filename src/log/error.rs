//! Errors of the logging layer; every message names the file (or the address) and carries its
//! cause's text.

use std::path::PathBuf;

/// A log that cannot be written or read, or a live server that cannot start.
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
    /// Starting, writing or finishing the MCAP file failed (the SDK's writer reports write errors
    /// when the file is finished).
    #[error("{}: cannot write the log: {}", path.display(), chain(cause))]
    Write {
        /// The log file.
        path: PathBuf,
        /// Cause.
        cause: foxglove::FoxgloveError,
    },
    /// Flushing the file to disk failed.
    #[error("{}: cannot write the log: {}", path.display(), chain(cause))]
    Flush {
        /// The log file.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// The live WebSocket server could not start (e.g. the address is in use).
    #[error("live view on {addr}: cannot start the server: {}", chain(cause))]
    Serve {
        /// The requested address.
        addr: String,
        /// Cause.
        cause: foxglove::FoxgloveError,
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
