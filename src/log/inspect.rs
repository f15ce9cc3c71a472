//! [`inspect`]: what an MCAP log holds, and whether Foxglove will read every message of it.
//!
//! Every protobuf message is decoded with the FileDescriptorSet stored in the file as its
//! channel's schema (`prost_reflect`), and every decoded value is checked: floats finite, enum
//! numbers defined by their enum, no fields the schema does not know. The file is read with the
//! `mcap` crate's sans-io reader under a record length limit (see [`read_data_section`]).

use super::error::LogError;
use mcap::records::Record;
use prost_reflect::{DescriptorPool, DynamicMessage, Kind, MessageDescriptor, Value};
use serde::Serialize;
use serde::ser::SerializeStruct;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What the messages of a channel were checked against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SchemaCheck {
    /// Decoded with the protobuf schema (FileDescriptorSet) stored in the file, every value checked.
    Protobuf,
    /// JSON messages: parsed, numbers checked finite, but not validated against their JSON
    /// Schema (contactplan writes protobuf only; see the channel's note).
    JsonOnly,
    /// Not checked: the encodings are unusable (every message counts as invalid, see the note).
    Unusable,
}

/// One channel of an inspected log.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelReport {
    /// MCAP channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Schema name (empty when the channel has none).
    pub schema_name: String,
    /// Schema encoding (`protobuf` for ours).
    pub schema_encoding: String,
    /// Message encoding (`protobuf` for ours).
    pub message_encoding: String,
    /// Messages read.
    pub message_count: u64,
    /// Earliest log time (ns), if any message.
    pub first_log_time: Option<u64>,
    /// Latest log time (ns), if any message.
    pub last_log_time: Option<u64>,
    /// What the messages were checked against.
    pub checked_against: SchemaCheck,
    /// Why the check is weaker than expected, or why the channel is unusable.
    pub note: Option<String>,
    /// Messages that do not decode, or hold a non-finite number, an undefined enum value or an
    /// unknown field.
    pub invalid_count: u64,
    /// The first invalid message's problem, with its index on the channel and the field path.
    pub first_error: Option<String>,
}

/// What [`inspect`] found in a log. Serializes to one JSON object (with a `valid` field).
#[derive(Clone, Debug, PartialEq)]
pub struct InspectReport {
    /// The file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub file_size: u64,
    /// Whether the file has a summary section (a finished writer writes one; an unfinished or
    /// truncated file has none).
    pub summary_present: bool,
    /// Chunks, from the summary's statistics.
    pub chunk_count: Option<u32>,
    /// Messages read, over all channels.
    pub message_count: u64,
    /// Earliest log time (ns) of any message.
    pub start_time: Option<u64>,
    /// Latest log time (ns) of any message.
    pub end_time: Option<u64>,
    /// Channels by id.
    pub channels: Vec<ChannelReport>,
    /// Names of the metadata records, in file order.
    pub metadata: Vec<String>,
    /// Problems of the file as a whole: no summary, a read error (truncation, corruption),
    /// statistics that disagree with the messages read.
    pub problems: Vec<String>,
}

impl InspectReport {
    /// True when the file has a summary, reads to the end and every message is valid.
    pub fn is_valid(&self) -> bool {
        self.problems.is_empty() && self.channels.iter().all(|c| c.invalid_count == 0)
    }
    /// Invalid messages over all channels.
    pub fn invalid_count(&self) -> u64 {
        self.channels.iter().map(|c| c.invalid_count).sum()
    }
}

impl Serialize for InspectReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("InspectReport", 12)?;
        st.serialize_field("path", &self.path.display().to_string())?;
        st.serialize_field("valid", &self.is_valid())?;
        st.serialize_field("file_size", &self.file_size)?;
        st.serialize_field("summary_present", &self.summary_present)?;
        st.serialize_field("chunk_count", &self.chunk_count)?;
        st.serialize_field("message_count", &self.message_count)?;
        st.serialize_field("invalid_count", &self.invalid_count())?;
        st.serialize_field("start_time", &self.start_time)?;
        st.serialize_field("end_time", &self.end_time)?;
        st.serialize_field("channels", &self.channels)?;
        st.serialize_field("metadata", &self.metadata)?;
        st.serialize_field("problems", &self.problems)?;
        st.end()
    }
}

/// How one channel's messages are decoded and checked.
#[derive(Clone)]
enum Decoder {
    Protobuf(MessageDescriptor),
    Json,
    /// Every message fails with this reason (e.g. an unknown encoding, a schema that is no
    /// FileDescriptorSet).
    Reject(String),
}

impl Decoder {
    fn for_channel(c: &mcap::Channel) -> (Decoder, SchemaCheck, Option<String>) {
        let schema = c.schema.as_ref();
        match (c.message_encoding.as_str(), schema.map(|s| s.encoding.as_str())) {
            ("protobuf", Some("protobuf")) => {
                let s = schema.expect("matched Some");
                let desc = DescriptorPool::decode(s.data.as_ref())
                    .map_err(|e| format!("the schema data is not a protobuf FileDescriptorSet: {e}"))
                    .and_then(|pool| {
                        pool.get_message_by_name(&s.name).ok_or_else(|| {
                            format!("the schema's FileDescriptorSet does not define `{}`", s.name)
                        })
                    });
                match desc {
                    Ok(d) => (Decoder::Protobuf(d), SchemaCheck::Protobuf, None),
                    Err(e) => (Decoder::Reject(e.clone()), SchemaCheck::Unusable, Some(e)),
                }
            }
            ("protobuf", other) => {
                let e = format!(
                    "protobuf messages need a `protobuf` schema, the channel has {}",
                    other.map_or("none".to_string(), |o| format!("`{o}`"))
                );
                (Decoder::Reject(e.clone()), SchemaCheck::Unusable, Some(e))
            }
            ("json", _) => (
                Decoder::Json,
                SchemaCheck::JsonOnly,
                Some("JSON channel: messages parsed and numbers checked, but not validated against a JSON Schema (contactplan writes protobuf)".into()),
            ),
            (enc, _) => {
                let e = format!("message encoding `{enc}` cannot be checked (expected `protobuf`)");
                (Decoder::Reject(e.clone()), SchemaCheck::Unusable, Some(e))
            }
        }
    }

    fn check(&self, data: &[u8]) -> Result<(), String> {
        match self {
            Decoder::Reject(reason) => Err(reason.clone()),
            Decoder::Json => {
                // serde_json rejects NaN, Infinity and out-of-range numbers such as 1e400.
                let v: serde_json::Value =
                    serde_json::from_slice(data).map_err(|e| format!("not JSON with finite numbers: {e}"))?;
                if json_has_null(&v) {
                    Err("JSON with a null (a NaN or infinite number)".into())
                } else {
                    Ok(())
                }
            }
            Decoder::Protobuf(desc) => {
                let m = DynamicMessage::decode(desc.clone(), data)
                    .map_err(|e| format!("does not decode as {}: {e}", desc.full_name()))?;
                check_message(&m).map_err(|p| format!("{}: {}: {}", desc.full_name(), p.path, p.reason))
            }
        }
    }
}

fn json_has_null(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(a) => a.iter().any(json_has_null),
        serde_json::Value::Object(o) => o.values().any(json_has_null),
        _ => false,
    }
}

/// A problem at a field path such as `entities[0].lines[1].points[2].x`.
struct Problem {
    path: String,
    reason: String,
}

impl Problem {
    fn under(mut self, prefix: &str) -> Problem {
        self.path = if self.path.is_empty() || self.path.starts_with('[') {
            format!("{prefix}{}", self.path)
        } else {
            format!("{prefix}.{}", self.path)
        };
        self
    }
}

/// Checks every set field of `m`, recursively: floats finite, enum numbers defined, no unknown
/// fields.
fn check_message(m: &DynamicMessage) -> Result<(), Problem> {
    if let Some(u) = m.unknown_fields().next() {
        return Err(Problem {
            path: String::new(),
            reason: format!("field number {} is not in the schema", u.number()),
        });
    }
    for (f, v) in m.fields() {
        let kind = if f.is_map() {
            f.kind().as_message().map(|e| e.map_entry_value_field().kind()).unwrap_or(f.kind())
        } else {
            f.kind()
        };
        check_value(v, &kind).map_err(|p| p.under(f.name()))?;
    }
    Ok(())
}

fn check_value(v: &Value, kind: &Kind) -> Result<(), Problem> {
    let bad = |reason: String| Err(Problem { path: String::new(), reason });
    match v {
        Value::F64(x) if !x.is_finite() => bad(format!("{x} is not finite")),
        Value::F32(x) if !x.is_finite() => bad(format!("{x} is not finite")),
        Value::EnumNumber(n) => match kind {
            Kind::Enum(e) if e.get_value(*n).is_none() => {
                bad(format!("{n} is not a value of {}", e.full_name()))
            }
            _ => Ok(()),
        },
        Value::Message(m) => check_message(m),
        Value::List(items) => items
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_value(x, kind).map_err(|p| p.under(&format!("[{i}]")))),
        Value::Map(entries) => entries.values().try_for_each(|x| check_value(x, kind)),
        _ => Ok(()),
    }
}

struct ChannelAcc {
    report: ChannelReport,
    decoder: Decoder,
}

impl ChannelAcc {
    fn new(c: &mcap::Channel) -> ChannelAcc {
        let (schema_name, schema_encoding) =
            c.schema.as_ref().map(|s| (s.name.clone(), s.encoding.clone())).unwrap_or_default();
        let (decoder, checked_against, note) = Decoder::for_channel(c);
        ChannelAcc {
            report: ChannelReport {
                id: c.id,
                topic: c.topic.clone(),
                schema_name,
                schema_encoding,
                message_encoding: c.message_encoding.clone(),
                message_count: 0,
                first_log_time: None,
                last_log_time: None,
                checked_against,
                note,
                invalid_count: 0,
                first_error: None,
            },
            decoder,
        }
    }

    fn add(&mut self, log_time: u64, data: &[u8]) {
        let r = &mut self.report;
        let index = r.message_count;
        r.message_count += 1;
        r.first_log_time = Some(r.first_log_time.map_or(log_time, |t| t.min(log_time)));
        r.last_log_time = Some(r.last_log_time.map_or(log_time, |t| t.max(log_time)));
        if let Err(e) = self.decoder.check(data) {
            let r = &mut self.report;
            r.invalid_count += 1;
            if r.first_error.is_none() {
                r.first_error = Some(format!("message {index} (log time {log_time} ns): {e}"));
            }
        }
    }
}

/// Reads the MCAP file at `path` and reports its channels (topic, schema, encodings, message
/// count, time range), its metadata record names, whether it has a summary, and whether every
/// message is valid: decoded with the protobuf schema stored in the file, every float finite,
/// every enum value defined, no unknown field.
///
/// A file that cannot be read or is no MCAP file at all is an error; a damaged MCAP file (no
/// summary, truncated, corrupt chunk) gives a report with [`InspectReport::problems`] listing what
/// is wrong, and everything that could be read before the damage.
pub fn inspect(path: &Path) -> Result<InspectReport, LogError> {
    let buf = read_mcap(path)?;
    let magic = mcap::MAGIC;
    let mut problems = Vec::new();
    let summary = if buf.len() >= 2 * magic.len() && buf.ends_with(magic) {
        let (summary_intact, damage) = check_crcs(&buf);
        problems.extend(damage);
        // A corrupt summary is not parsed: its lengths cannot be trusted.
        let read = if summary_intact { mcap::Summary::read(&buf) } else { Ok(None) };
        match read {
            Ok(None) if !summary_intact => None,
            Ok(Some(s)) => Some(s),
            Ok(None) => {
                problems.push("no summary section (written without one)".to_string());
                None
            }
            Err(e) => {
                problems.push(format!("the summary section is unreadable: {e}"));
                None
            }
        }
    } else {
        problems.push("no summary section: the file does not end with the MCAP magic bytes (the writer was not finished, or the file is truncated)".to_string());
        None
    };

    let mut channels: BTreeMap<u16, ChannelAcc> = BTreeMap::new();
    let mut chunk_count = None;
    if let Some(s) = &summary {
        for (id, c) in &s.channels {
            channels.insert(*id, ChannelAcc::new(c));
        }
        chunk_count = s.stats.as_ref().map(|st| st.chunk_count);
    }
    let mut metadata = Vec::new();
    let mut count = 0u64;
    let mut range: Option<(u64, u64)> = None;
    let mut orphans = 0u64;
    let scan = scan_messages(&buf, |item| match item {
        Scanned::Channel(c) => {
            channels.entry(c.id).or_insert_with(|| ChannelAcc::new(c));
        }
        Scanned::Message(header, data) => {
            count += 1;
            let t = header.log_time;
            range = Some(range.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
            match channels.get_mut(&header.channel_id) {
                Some(acc) => acc.add(t, data),
                None => orphans += 1,
            }
        }
        Scanned::Metadata(name) => metadata.push(name),
    });
    if let Err(e) = &scan {
        problems.push(format!("reading stopped after {count} messages: {e}"));
    }
    if orphans > 0 {
        problems.push(format!("{orphans} messages on channels that have no channel record"));
    }
    if let (Ok(()), Some(stats)) = (&scan, summary.as_ref().and_then(|s| s.stats.as_ref())) {
        if stats.message_count != count {
            problems
                .push(format!("the summary counts {} messages, the file holds {count}", stats.message_count));
        }
        for (id, n) in &stats.channel_message_counts {
            let held = channels.get(id).map_or(0, |c| c.report.message_count);
            if *n != held {
                problems
                    .push(format!("the summary counts {n} messages on channel {id}, the file holds {held}"));
            }
        }
    }

    Ok(InspectReport {
        path: path.to_path_buf(),
        file_size: buf.len() as u64,
        summary_present: summary.is_some(),
        chunk_count,
        message_count: count,
        start_time: range.map(|r| r.0),
        end_time: range.map(|r| r.1),
        channels: channels.into_values().map(|c| c.report).collect(),
        metadata,
        problems,
    })
}

/// One message of a log, decoded with the protobuf schema stored in the file.
#[derive(Clone, Debug)]
pub struct DecodedMessage {
    /// Topic.
    pub topic: String,
    /// Schema name.
    pub schema_name: String,
    /// Log time (ns).
    pub log_time: u64,
    /// Publish time (ns).
    pub publish_time: u64,
    /// Sequence number on its channel.
    pub sequence: u32,
    /// The message, or why it does not decode (not protobuf, no usable schema, bad bytes).
    pub message: Result<DynamicMessage, String>,
}

/// Every message of the MCAP file at `path`, in file order, decoded (for tests and tools that
/// check what a log holds). Reading stops at the first damaged record, with an error.
pub fn read_messages(path: &Path) -> Result<Vec<DecodedMessage>, LogError> {
    let buf = read_mcap(path)?;
    let mut decoders: BTreeMap<u16, (String, String, Decoder)> = BTreeMap::new();
    let mut out = Vec::new();
    scan_messages(&buf, |item| match item {
        Scanned::Channel(c) => {
            let schema = c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            decoders.insert(c.id, (c.topic.clone(), schema, Decoder::for_channel(c).0));
        }
        Scanned::Metadata(_) => {}
        Scanned::Message(h, data) => {
            let (topic, schema_name, message) = match decoders.get(&h.channel_id) {
                Some((t, s, Decoder::Protobuf(d))) => {
                    (t.clone(), s.clone(), DynamicMessage::decode(d.clone(), data).map_err(|e| e.to_string()))
                }
                Some((t, s, _)) => (t.clone(), s.clone(), Err("not a protobuf channel".to_string())),
                None => (String::new(), String::new(), Err("no channel record".to_string())),
            };
            out.push(DecodedMessage {
                topic,
                schema_name,
                log_time: h.log_time,
                publish_time: h.publish_time,
                sequence: h.sequence,
                message,
            });
        }
    })
    .map_err(|e| LogError::NotMcap { path: path.to_path_buf(), reason: e.to_string() })?;
    Ok(out)
}

fn read_mcap(path: &Path) -> Result<Vec<u8>, LogError> {
    let buf = std::fs::read(path).map_err(|cause| LogError::Read { path: path.to_path_buf(), cause })?;
    if buf.is_empty() {
        return Err(LogError::NotMcap { path: path.to_path_buf(), reason: "the file is empty".into() });
    }
    if !buf.starts_with(mcap::MAGIC) {
        return Err(LogError::NotMcap {
            path: path.to_path_buf(),
            reason: "it does not start with the MCAP magic bytes".into(),
        });
    }
    Ok(buf)
}

/// What [`scan_messages`] hands on.
enum Scanned<'a> {
    /// A channel record, with its schema resolved.
    Channel(&'a mcap::Channel<'a>),
    /// A message.
    Message(&'a mcap::records::MessageHeader, &'a [u8]),
    /// A metadata record's name.
    Metadata(String),
}

/// Walks the data section and hands every channel, message and metadata record to `f`.
fn scan_messages(buf: &[u8], mut f: impl FnMut(Scanned<'_>)) -> Result<(), mcap::McapError> {
    let mut schemas: BTreeMap<u16, Arc<mcap::Schema<'static>>> = BTreeMap::new();
    read_data_section(buf, |record| {
        match record {
            Record::Schema { header, data } => {
                let schema = mcap::Schema {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: Cow::Owned(data.into_owned()),
                };
                schemas.insert(header.id, Arc::new(schema));
            }
            Record::Channel(c) => {
                let channel = mcap::Channel {
                    id: c.id,
                    topic: c.topic,
                    schema: schemas.get(&c.schema_id).cloned(),
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                };
                f(Scanned::Channel(&channel));
            }
            Record::Message { header, data } => f(Scanned::Message(&header, &data)),
            Record::Metadata(m) => f(Scanned::Metadata(m.name)),
            Record::DataEnd(_) => return false,
            _ => {}
        }
        true
    })
}

/// Reads the data section record by record (chunks decompressed, chunk CRCs checked) and hands
/// each record to `f` until it returns false or the data ends.
///
/// mcap's `MessageStream` sets no record length limit, so one corrupt length in a chunk makes it
/// allocate exabytes and abort the process; this reader bounds every record and chunk by
/// `max(256 MiB, 16 x file size)` (at most 4 GiB) and reports an error instead.
fn read_data_section(buf: &[u8], mut f: impl FnMut(Record<'_>) -> bool) -> Result<(), mcap::McapError> {
    let limit = buf.len().saturating_mul(16).clamp(256 << 20, 4 << 30);
    let mut reader = mcap::sans_io::LinearReader::new_with_options(
        mcap::sans_io::LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut rest = buf;
    while let Some(event) = reader.next_event() {
        match event? {
            mcap::sans_io::LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            mcap::sans_io::LinearReadEvent::Record { data, opcode } => {
                if !f(mcap::parse_record(opcode, data)?) {
                    break;
                }
            }
        }
    }
    Ok(())
}

/// Checks the data section CRC (in the data end record) and the summary section CRC (in the
/// footer) of a file that ends with the MCAP magic; chunk CRCs are checked while reading. A CRC of
/// zero means "not computed" and is skipped.
fn check_crcs(buf: &[u8]) -> (bool, Vec<String>) {
    const FOOTER_RECORD: usize = 1 + 8 + 20;
    const DATA_END_RECORD: usize = 1 + 8 + 4;
    let Ok(footer) = mcap::read::footer(buf) else {
        return (false, vec!["the footer is unreadable".into()]);
    };
    let magic = mcap::MAGIC.len();
    let footer_start = buf.len() - magic - FOOTER_RECORD;
    let summary_start = footer.summary_start as usize;
    if summary_start > footer_start || buf[footer_start] != 0x02 {
        return (false, vec![format!("the footer is corrupt (summary start {summary_start})")]);
    }
    let mut problems = Vec::new();
    let mut summary_intact = true;
    if footer.summary_crc != 0 && summary_start != 0 {
        let crc = crc32(&buf[summary_start..buf.len() - magic - 4]);
        if crc != footer.summary_crc {
            summary_intact = false;
            problems.push(format!(
                "summary section CRC mismatch (stored {:08x}, computed {crc:08x}): the file is corrupt",
                footer.summary_crc
            ));
        }
    }
    let data_end = if summary_start != 0 { summary_start } else { footer_start }.checked_sub(DATA_END_RECORD);
    match data_end.map(|d| (d, &buf[d..d + DATA_END_RECORD])) {
        Some((d, r)) if r[0] == 0x0F && r[1..9] == 4u64.to_le_bytes() => {
            let stored = u32::from_le_bytes([r[9], r[10], r[11], r[12]]);
            let crc = crc32(&buf[..d]);
            if stored != 0 && stored != crc {
                problems.push(format!(
                    "data section CRC mismatch (stored {stored:08x}, computed {crc:08x}): the file is corrupt"
                ));
            }
        }
        _ => problems.push("no data end record before the summary section: the file is corrupt".into()),
    }
    (summary_intact, problems)
}

/// CRC-32 (IEEE 802.3, reflected, as MCAP uses).
fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    !bytes.iter().fold(!0u32, |c, &b| TABLE[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8))
}

#[cfg(test)]
mod tests {
    use super::crc32;

    #[test]
    fn crc32_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
