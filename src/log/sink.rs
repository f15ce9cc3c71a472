//! [`McapLog`]: an MCAP file of JSON messages on Foxglove and custom JSON Schema channels.

use super::error::LogError;
use super::schemas::{foxglove_schema, foxglove_schema_names, foxglove_schema_value};
use super::validate::{check_no_null, check_schema, validate};
use mcap::records::{MessageHeader, Metadata};
use serde::Serialize;
use serde_json::Value;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Target uncompressed size of a chunk (256 KiB). Chunks are zstd-compressed whole. Measured on
/// 10,000 tree-node SceneUpdates (three lines, 13 points each): 128 KiB to 4 MiB chunks all give
/// 290-300 bytes per message at zstd level 3, 256 KiB the smallest; small chunks keep seeking in
/// Foxglove cheap and bound what a killed process loses (the open chunk).
pub const CHUNK_SIZE: u64 = 256 << 10;

/// zstd level: 6 gives 265 bytes per message on the same tree (level 3: 289, level 19: 222 but 40
/// times slower), at about 15 us per message on this machine.
const ZSTD_LEVEL: u32 = 6;

/// A channel of an [`McapLog`], returned by [`McapLog::foxglove_channel`] and
/// [`McapLog::custom_channel`]; valid only for the log that made it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ChannelId(usize);

struct Channel {
    mcap_id: u16,
    topic: String,
    schema_name: String,
    schema: Cow<'static, Value>,
    sequence: u32,
}

/// An MCAP log being written: zstd-compressed chunks, JSON messages (`message_encoding = "json"`),
/// JSON Schemas (`schema encoding = "jsonschema"`), so Foxglove can replay it.
///
/// Every message is checked before it is written: serializable, no `null` anywhere (serde_json
/// writes NaN and infinite numbers as `null`) and valid against its channel's schema (the official
/// one for `foxglove.*` channels), so a log is always valid for `contactplan inspect` and Foxglove.
///
/// Call [`finish`](McapLog::finish) when done: it writes the summary section (indexes, statistics)
/// and reports errors. A log dropped without `finish` (an early return with `?`, a panic that
/// unwinds) is finished by `Drop` on a best-effort basis, errors ignored, so the file is still a
/// complete, indexed MCAP. Nothing can finish it when the process is killed: then the file has no
/// summary and loses the open chunk; [`flush`](McapLog::flush) bounds that loss.
pub struct McapLog {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    channels: Vec<Channel>,
    message_count: u64,
}

impl McapLog {
    /// Creates (or truncates) the log at `path`, creating missing parent directories.
    pub fn create(path: &Path) -> Result<McapLog, LogError> {
        let create_err = |cause| LogError::Create { path: path.to_path_buf(), cause };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(create_err)?;
        }
        let file = File::create(path).map_err(create_err)?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .compression_level(ZSTD_LEVEL)
            // Compress on the calling thread: no worker threads competing with the planner.
            .compression_threads(0)
            .library(concat!("contactplan ", env!("CARGO_PKG_VERSION")));
        let writer = options.create(BufWriter::new(file)).map_err(|cause| LogError::Write {
            path: path.to_path_buf(),
            topic: None,
            cause,
        })?;
        Ok(McapLog { writer: Some(writer), path: path.to_path_buf(), channels: Vec::new(), message_count: 0 })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far, over all channels.
    pub fn message_count(&self) -> u64 {
        self.message_count
    }

    /// A channel on `topic` with the official Foxglove schema `schema_name` (e.g.
    /// `foxglove.SceneUpdate`, see [`crate::log::foxglove_schema`]). Asking again for the same
    /// topic and schema returns the same channel; a topic cannot change its schema.
    pub fn foxglove_channel(&mut self, topic: &str, schema_name: &str) -> Result<ChannelId, LogError> {
        let (Some(text), Some(schema)) = (foxglove_schema(schema_name), foxglove_schema_value(schema_name))
        else {
            return Err(LogError::UnknownSchema {
                path: self.path.clone(),
                topic: topic.into(),
                schema: schema_name.into(),
                known: foxglove_schema_names().collect::<Vec<_>>().join(", "),
            });
        };
        self.add_channel(topic, schema_name, text.as_bytes(), Cow::Borrowed(schema))
    }

    /// A channel on `topic` with our own JSON Schema, named `schema_name` (not `foxglove.*`), e.g.
    /// planner statistics for a Plot panel:
    /// `{"type": "object", "properties": {"iteration": {"type": "integer"}, ...}, "required": [...]}`.
    /// The schema may use only the keywords the log validator checks (see [`check_schema`]).
    pub fn custom_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &Value,
    ) -> Result<ChannelId, LogError> {
        let bad = |reason: String| LogError::BadSchema {
            path: self.path.clone(),
            topic: topic.into(),
            schema: schema_name.into(),
            reason,
        };
        if schema_name.starts_with("foxglove.") {
            return Err(bad("`foxglove.` names are the official schemas: use foxglove_channel".into()));
        }
        if schema_name.is_empty() {
            return Err(bad("the schema needs a name".into()));
        }
        check_schema(schema).map_err(bad)?;
        let text = serde_json::to_vec(schema).expect("JSON values serialize");
        self.add_channel(topic, schema_name, &text, Cow::Owned(schema.clone()))
    }

    fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        text: &[u8],
        schema: Cow<'static, Value>,
    ) -> Result<ChannelId, LogError> {
        if let Some(i) = self.channels.iter().position(|c| c.topic == topic) {
            let c = &self.channels[i];
            if c.schema_name == schema_name && c.schema == schema {
                return Ok(ChannelId(i));
            }
            return Err(LogError::TopicConflict {
                path: self.path.clone(),
                topic: topic.into(),
                existing: c.schema_name.clone(),
                requested: schema_name.into(),
            });
        }
        let err = |cause| LogError::Write { path: self.path.clone(), topic: Some(topic.into()), cause };
        let w = self.writer.as_mut().expect("the writer is present until finish");
        let schema_id = w.add_schema(schema_name, "jsonschema", text).map_err(err)?;
        let mcap_id = w.add_channel(schema_id, topic, "json", &BTreeMap::new()).map_err(err)?;
        self.channels.push(Channel {
            mcap_id,
            topic: topic.into(),
            schema_name: schema_name.into(),
            schema,
            sequence: 0,
        });
        Ok(ChannelId(self.channels.len() - 1))
    }

    /// Writes `msg` as JSON on channel `ch` with log time = publish time = `time_ns`.
    ///
    /// Rejected, with an error naming the topic and the JSON path: a message that does not
    /// serialize, one containing `null` (a NaN or infinite number), one not matching the channel's
    /// schema. A rejected message is not written; the log stays usable.
    pub fn write<T: Serialize>(&mut self, ch: ChannelId, time_ns: u64, msg: &T) -> Result<(), LogError> {
        let Some(c) = self.channels.get_mut(ch.0) else {
            return Err(LogError::UnknownChannel { path: self.path.clone(), id: ch.0 });
        };
        let rejected =
            |reason: String| LogError::BadMessage { path: self.path.clone(), topic: c.topic.clone(), reason };
        let value = serde_json::to_value(msg).map_err(|e| rejected(format!("cannot serialize: {e}")))?;
        check_no_null(&value).map_err(&rejected)?;
        validate(&c.schema, &value)
            .map_err(|e| rejected(format!("does not match {}: {e}", c.schema_name)))?;
        let data = serde_json::to_vec(&value).expect("JSON values serialize");
        let header = MessageHeader {
            channel_id: c.mcap_id,
            sequence: c.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        let w = self.writer.as_mut().expect("the writer is present until finish");
        w.write_to_known_channel(&header, &data).map_err(|cause| LogError::Write {
            path: self.path.clone(),
            topic: Some(c.topic.clone()),
            cause,
        })?;
        c.sequence = c.sequence.wrapping_add(1);
        self.message_count += 1;
        Ok(())
    }

    /// Writes an MCAP metadata record `name` (e.g. `task` with the task file's text, `params` with
    /// the run parameters); Foxglove shows them in its metadata view.
    pub fn metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) -> Result<(), LogError> {
        let w = self.writer.as_mut().expect("the writer is present until finish");
        w.write_metadata(&Metadata { name: name.into(), metadata: entries.clone() })
            .map_err(|cause| LogError::Write { path: self.path.clone(), topic: None, cause })
    }

    /// Closes the open chunk and flushes the file, so that everything written so far survives
    /// even if the process is killed (the file then lacks only its summary). Flushing often makes
    /// chunks smaller and compression worse; once every few seconds is plenty.
    pub fn flush(&mut self) -> Result<(), LogError> {
        let w = self.writer.as_mut().expect("the writer is present until finish");
        w.flush().map_err(|cause| LogError::Write { path: self.path.clone(), topic: None, cause })
    }

    /// Writes the summary section and closes the file; returns its path.
    pub fn finish(mut self) -> Result<PathBuf, LogError> {
        let w = self.writer.take().expect("the writer is present until finish");
        finish_writer(w, &self.path)?;
        Ok(std::mem::take(&mut self.path))
    }
}

fn finish_writer(mut w: mcap::Writer<BufWriter<File>>, path: &Path) -> Result<(), LogError> {
    w.finish().map_err(|cause| LogError::Write { path: path.to_path_buf(), topic: None, cause })?;
    w.into_inner()
        .into_inner()
        .map_err(|e| LogError::Flush { path: path.to_path_buf(), cause: e.into_error() })?;
    Ok(())
}

impl Drop for McapLog {
    /// Finishes a log that was not finished (best effort, errors ignored).
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            let _ = finish_writer(w, &self.path);
        }
    }
}

impl std::fmt::Debug for McapLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog")
            .field("path", &self.path)
            .field("topics", &self.channels.iter().map(|c| c.topic.as_str()).collect::<Vec<_>>())
            .field("message_count", &self.message_count)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::foxglove::{FoxgloveMessage, Log, LogLevel};
    use serde_json::json;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("contactplan-sink-{}-{name}", std::process::id()))
    }

    #[test]
    fn channels_are_checked_when_created() {
        let p = tmp("channels.mcap");
        let mut log = McapLog::create(&p).unwrap();
        let a = log.foxglove_channel("/log", Log::SCHEMA_NAME).unwrap();
        assert_eq!(log.foxglove_channel("/log", "foxglove.Log").unwrap(), a);
        let e = log.foxglove_channel("/log", "foxglove.SceneUpdate").unwrap_err().to_string();
        assert!(e.contains("topic `/log` is already a channel with schema `foxglove.Log`"), "{e}");
        let e = log.foxglove_channel("/x", "foxglove.Nope").unwrap_err().to_string();
        assert!(
            e.contains("`foxglove.Nope` is not an embedded Foxglove schema")
                && e.contains(&p.display().to_string())
        );
        let e = log.custom_channel("/s", "foxglove.Log", &json!({"type": "object"})).unwrap_err().to_string();
        assert!(e.contains("use foxglove_channel"), "{e}");
        let e = log
            .custom_channel("/s", "stats", &json!({"type": "object", "patternProperties": {}}))
            .unwrap_err();
        assert!(e.to_string().contains("patternProperties: unsupported keyword"), "{e}");
        let s = log.custom_channel("/s", "stats", &json!({"type": "object"})).unwrap();
        assert_ne!(s, a);
        log.write(a, 5, &Log::new(LogLevel::Info, "t", "m", 5)).unwrap();
        assert_eq!(log.message_count(), 1);
        assert_eq!(log.finish().unwrap(), p);
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn bad_messages_are_rejected_naming_topic_and_path() {
        let p = tmp("bad.mcap");
        let mut log = McapLog::create(&p).unwrap();
        let s = log
            .custom_channel(
                "/stats",
                "contactplan.Stats",
                &json!({"type": "object", "properties": {"d": {"type": "number"}, "n": {"type": "integer"}}}),
            )
            .unwrap();
        let e = log.write(s, 0, &json!({"d": f64::NAN})).unwrap_err().to_string();
        assert!(e.contains("topic `/stats`") && e.contains("d: null"), "{e}");
        let e = log.write(s, 0, &BTreeMap::from([("d", f64::INFINITY)])).unwrap_err().to_string();
        assert!(e.contains("d: null"), "{e}");
        let e = log.write(s, 0, &json!({"n": 1.5})).unwrap_err().to_string();
        assert!(e.contains("does not match contactplan.Stats: n: expected integer"), "{e}");
        assert_eq!(log.message_count(), 0);
        log.write(s, 0, &json!({"d": 1.0, "n": 2})).unwrap();
        assert_eq!(log.message_count(), 1);
        drop(log);
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn create_names_the_path_it_cannot_create() {
        let blocker = tmp("blocker");
        std::fs::write(&blocker, b"a file, not a directory").unwrap();
        let p = blocker.join("sub").join("x.mcap");
        let e = McapLog::create(&p).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}: cannot create the log", p.display())), "{e}");
        std::fs::remove_file(&blocker).unwrap();
    }
}
