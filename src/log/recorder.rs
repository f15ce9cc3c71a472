//! [`Recorder`]: the channels of one run on its own `foxglove::Context`, feeding an MCAP file
//! (the SDK's writer), a live WebSocket server (the SDK's server), or both.
//!
//! An explicit context per run, never the SDK's global default one: two runs (or two tests) in
//! one process then never see each other's channels or sinks.

use super::error::LogError;
use super::live::{Latch, Live, Wakeup};
use foxglove::messages::{SceneUpdate, Timestamp};
use foxglove::{Channel, Context, Encode, McapWriterHandle};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

/// Target uncompressed size of a chunk (1 MiB). Chunks are zstd-compressed whole, so the tree
/// blocks re-sent while they fill compress against their previous versions in the same chunk;
/// an open chunk is all that a killed process loses. Measured on 1000 pushing iterations (1.3 MB
/// of protobuf): 1 MiB chunks give 214 kB, 4 MiB 209 kB; without compression 1.98 MB.
pub const CHUNK_SIZE: u64 = 1 << 20;

/// zstd level 1, the fastest: the messages are mostly doubles, which higher levels barely shrink
/// (level 3: 210 kB instead of 214 kB on the run above, for about 5% more planning time).
pub const ZSTD_LEVEL: u32 = 1;

/// The time `ns` nanoseconds after the timeline's origin as a Foxglove timestamp (saturating
/// after 2^32 s).
pub fn timestamp(ns: u64) -> Timestamp {
    const NS: u64 = 1_000_000_000;
    match u32::try_from(ns / NS) {
        Ok(sec) => Timestamp::new(sec, (ns % NS) as u32),
        Err(_) => Timestamp::MAX,
    }
}

struct McapFile {
    path: PathBuf,
    handle: McapWriterHandle<BufWriter<File>>,
}

/// The sinks of one run: an MCAP file, a live server, both or none, on one context.
///
/// Messages are encoded (protobuf, by the SDK) only when at least one sink listens. The MCAP
/// file is finished by [`Recorder::finish_file`], or when the recorder is dropped (an early
/// return, a panic that unwinds): either way it has its summary. A killed process leaves the
/// file without a summary and loses the open chunk.
pub struct Recorder {
    ctx: Arc<Context>,
    file: Option<McapFile>,
    live: Option<Live>,
    latches: Mutex<Vec<Arc<Latch>>>,
}

impl Default for Recorder {
    fn default() -> Self {
        Recorder::new()
    }
}

impl Recorder {
    /// A recorder with no sinks yet.
    pub fn new() -> Recorder {
        Recorder { ctx: Context::new(), file: None, live: None, latches: Mutex::default() }
    }

    /// Also writes an MCAP file at `path` (created or truncated; its folder must exist, none is
    /// created: the CLI creates only its default `logs/` folder, and says so): zstd chunks of [`CHUNK_SIZE`] at level [`ZSTD_LEVEL`], compressed on the
    /// logging thread. zstd worker threads (`compression_threads`) do not help here: a chunk is
    /// smaller than one zstd job, so the planner would wait for the job at the chunk's end anyway,
    /// and the regrasp sampler already uses both cores of the reference machine.
    pub fn write_to(mut self, path: &Path) -> Result<Recorder, LogError> {
        let create_err = |cause| LogError::Create { path: path.to_path_buf(), cause };
        let file = File::create(path).map_err(create_err)?;
        let options = foxglove::McapWriteOptions::new()
            .compression(Some(foxglove::McapCompression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0);
        let handle = self
            .ctx
            .mcap_writer_with_options(options)
            .create(BufWriter::new(file))
            .map_err(|cause| LogError::Write { path: path.to_path_buf(), cause })?;
        self.file = Some(McapFile { path: path.to_path_buf(), handle });
        Ok(self)
    }

    /// Serves the run live on `addr` (port 0: the OS picks one, see [`Recorder::live_addr`])
    /// with the SDK's Foxglove WebSocket server. `wakeup` is notified whenever a client
    /// subscribes to a channel.
    ///
    /// Make every channel first: a channel made while a client is connected is advertised to it
    /// before the SDK 0.30 server can route the client's subscription to it (the server answers
    /// "Unknown channel ID" when the client is quick).
    pub fn serve(&mut self, addr: SocketAddr, wakeup: Arc<Wakeup>) -> Result<(), LogError> {
        let live = Live::start(&self.ctx, addr, wakeup)?;
        for l in self.latches.lock().unwrap_or_else(PoisonError::into_inner).iter() {
            live.register(l);
        }
        self.live = Some(live);
        Ok(())
    }

    /// The address the live server listens on (with the actual port), if serving.
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.live.as_ref().map(Live::addr)
    }

    /// Channel subscriptions live clients have made so far (0 when not serving).
    pub fn live_subscriptions(&self) -> usize {
        self.live.as_ref().map_or(0, Live::subscriptions)
    }

    /// Sends the newest entities of every scene channel again to the live clients subscribed to
    /// it (call at the end of a run: a slow client may have dropped messages of a long run).
    pub fn resend_live(&self) {
        if let Some(l) = &self.live {
            l.resend();
        }
    }

    /// The MCAP file being written, if any.
    pub fn path(&self) -> Option<&Path> {
        self.file.as_ref().map(|f| f.path.as_path())
    }

    /// A channel on `topic` for messages of type `T` (a `foxglove::messages` type, or a struct
    /// with `#[derive(foxglove::Encode)]`, whose schema the SDK stores in the file). Log with
    /// `log_with_time` so that the log time is the timeline's.
    pub fn channel<T: Encode>(&self, topic: &str) -> Channel<T> {
        self.ctx.channel_builder(topic).build()
    }

    /// A `foxglove.SceneUpdate` channel on `topic`. When serving live, the channel remembers the
    /// newest version of every entity, and a client that subscribes late (while the run goes on,
    /// or after it) receives them at once.
    pub fn scene_channel(&self, topic: &str) -> SceneChannel {
        let ch = Arc::new(self.channel::<SceneUpdate>(topic));
        let latch = Latch::new(ch.clone());
        if let Some(l) = &self.live {
            l.register(&latch);
        }
        self.latches.lock().unwrap_or_else(PoisonError::into_inner).push(latch.clone());
        SceneChannel { ch, latch }
    }

    /// Writes an MCAP metadata record `name` (e.g. `task`, `parameters`) when writing a file.
    pub fn metadata(&self, name: &str, entries: BTreeMap<String, String>) -> Result<(), LogError> {
        match &self.file {
            Some(f) => f
                .handle
                .write_metadata(name, entries)
                .map_err(|cause| LogError::Write { path: f.path.clone(), cause }),
            None => Ok(()),
        }
    }

    /// Closes the open chunk and flushes the file, so that everything logged so far survives a
    /// killed process (the file then lacks only its summary).
    pub fn flush(&self) -> Result<(), LogError> {
        match &self.file {
            Some(f) => f.handle.flush().map_err(|cause| LogError::Write { path: f.path.clone(), cause }),
            None => Ok(()),
        }
    }

    /// Finishes the MCAP file (summary, indexes) and returns its path; the live server, if any,
    /// keeps serving. `None` when no file was written.
    pub fn finish_file(&mut self) -> Result<Option<PathBuf>, LogError> {
        let Some(McapFile { path, handle }) = self.file.take() else { return Ok(None) };
        let w = handle.close().map_err(|cause| LogError::Write { path: path.clone(), cause })?;
        w.into_inner().map_err(|e| LogError::Flush { path: path.clone(), cause: e.into_error() })?;
        Ok(Some(path))
    }
}

/// A `foxglove.SceneUpdate` channel of a [`Recorder`] (see [`Recorder::scene_channel`]).
pub struct SceneChannel {
    ch: Arc<Channel<SceneUpdate>>,
    latch: Arc<Latch>,
}

impl SceneChannel {
    /// Logs `update` with log time `time_ns` (the entities' timestamps should be the same).
    pub fn log(&self, time_ns: u64, update: &SceneUpdate) {
        self.latch.apply(time_ns, update);
        self.ch.log_with_time(update, time_ns);
    }

    /// Whether any sink listens (messages are built for nothing otherwise).
    pub fn has_sinks(&self) -> bool {
        self.ch.has_sinks()
    }

    /// The topic.
    pub fn topic(&self) -> &str {
        self.ch.topic()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_split_into_seconds_and_nanoseconds() {
        let t = timestamp(3_250_000_001);
        assert_eq!((t.sec(), t.nsec()), (3, 250_000_001));
        assert_eq!(t.total_nanos(), 3_250_000_001);
        assert_eq!(timestamp(u64::MAX), Timestamp::MAX);
    }

    #[test]
    fn create_names_the_path_it_cannot_create() {
        let blocker = std::env::temp_dir().join(format!("contactplan-rec-{}-blocker", std::process::id()));
        std::fs::write(&blocker, b"a file, not a directory").unwrap();
        let p = blocker.join("sub").join("x.mcap");
        let e = Recorder::new().write_to(&p).err().unwrap().to_string();
        assert!(e.starts_with(&format!("{}: cannot create the log", p.display())), "{e}");
        std::fs::remove_file(&blocker).unwrap();
    }
}
