//! Reading recordings back: finished files and files a crash cut short, messages in log-time
//! order with their channels, the `sondetwin` metadata, and the recorded wind inputs.
//!
//! A killed run leaves no summary, so the reader never relies on one: it walks the data
//! section record by record (each chunk decompressed and its CRC checked). A damaged record
//! (CRC, compression, or its framing) is skipped: the reader looks for the next chunk that
//! reads whole with its CRC and goes on from there, so one flipped bit costs one chunk. Only
//! when nothing readable follows does it stop. [`Recovery`] says how much was read, which
//! byte ranges were skipped and why, and where and why reading stopped.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::records::Record;

use crate::msg::{CdrError, RosMessage, WindField};
use crate::node::topics::Topic;

/// Name of the metadata record the twin writes (keys `config_yaml`, `seed`, `version`,
/// `launch_time_utc`, `launch_utc_ns`).
pub const SONDETWIN_METADATA: &str = "sondetwin";

/// Why a recording could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read recording {path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path} is not an MCAP file (the first 8 bytes are not the MCAP magic)")]
    NotMcap {
        /// Path.
        path: PathBuf,
    },
}

/// A channel of the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// Channel id in the file.
    pub id: u16,
    /// Topic name as recorded (`/radiosonde/telemetry`).
    pub topic: String,
    /// Message encoding (`cdr`).
    pub message_encoding: String,
    /// Schema name (`radiosonde_msgs/msg/Telemetry`), empty without a schema.
    pub schema_name: String,
    /// Schema encoding (`ros2msg`).
    pub schema_encoding: String,
    /// Schema text.
    pub schema_text: String,
    /// Channel metadata (`offered_qos_profiles`, `topic_type_hash`).
    pub metadata: BTreeMap<String, String>,
}

impl ChannelInfo {
    /// The node topic this channel carries: same type and the topic's name as the last
    /// segments of the recorded name (`/radiosonde/telemetry` is [`Topic::Telemetry`]).
    pub fn node_topic(&self) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| {
            t.type_name() == self.schema_name
                && if t.name().starts_with('/') {
                    self.topic == t.name()
                } else {
                    self.topic
                        .strip_suffix(t.name())
                        .is_some_and(|head| head.is_empty() || head.ends_with('/'))
                }
        })
    }
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// Channel id (see [`Recording::channel`]).
    pub channel_id: u16,
    /// Per-channel sequence number.
    pub sequence: u32,
    /// Log time: simulation time as UTC ns.
    pub log_time_ns: u64,
    /// Publish time, ns.
    pub publish_time_ns: u64,
    /// CDR bytes with the encapsulation header.
    pub data: Vec<u8>,
}

/// How completely a recording was read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recovery {
    /// Bytes in the file.
    pub file_len: u64,
    /// Whether the file ends with a data end record, a footer and the closing magic (a
    /// recording that was finished).
    pub finished: bool,
    /// Messages read.
    pub messages: u64,
    /// Chunks read whole (CRC checked).
    pub chunks: u64,
    /// Byte offset of the first record that could not be read (none for a clean file).
    pub stopped_at: Option<u64>,
    /// Why reading stopped there.
    pub reason: Option<String>,
    /// Byte offset just past the last record read whole.
    pub good_until: u64,
    /// Damaged byte ranges skipped, with why; reading went on after each.
    pub skipped: Vec<SkippedRange>,
}

/// A damaged part of a recording the reader skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedRange {
    /// First byte skipped.
    pub from: u64,
    /// First byte read again (the start of the next readable record).
    pub to: u64,
    /// What was wrong at `from`.
    pub reason: String,
}

impl Recovery {
    /// Whether damage was found inside the file (a file merely cut short by a crash is not
    /// damaged: everything it holds was read).
    pub fn damaged(&self) -> bool {
        !self.skipped.is_empty()
            || self
                .reason
                .as_ref()
                .is_some_and(|r| !r.starts_with("cut off"))
    }
}

impl std::fmt::Display for Recovery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for s in &self.skipped {
            write!(
                f,
                "skipped damaged bytes {}..{} ({} bytes): {}; ",
                s.from,
                s.to,
                s.to - s.from,
                s.reason
            )?;
        }
        match (&self.stopped_at, &self.reason) {
            (Some(at), Some(reason)) => write!(
                f,
                "recovered {} messages in {} chunks; stopped at byte {at} of {}: {reason}",
                self.messages, self.chunks, self.file_len
            ),
            _ if self.finished => write!(
                f,
                "complete: {} messages in {} chunks",
                self.messages, self.chunks
            ),
            _ => write!(
                f,
                "recovered {} messages in {} chunks; the file ends after byte {} without a summary",
                self.messages, self.chunks, self.good_until
            ),
        }
    }
}

/// A recording read into memory.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Channels by id.
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// Messages in log-time order (ties keep file order).
    pub messages: Vec<RecordedMessage>,
    /// Metadata records (name, entries) in file order.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// What was recovered and where reading stopped.
    pub recovery: Recovery,
}

const MAGIC: &[u8] = mcap::MAGIC;

impl Recording {
    /// Reads a recording, finished or cut short.
    pub fn open(path: &Path) -> Result<Recording, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Reads a recording held in memory (`path` names it in messages).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Recording, ReadError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(ReadError::NotMcap {
                path: path.to_owned(),
            });
        }
        let mut rec = Recording {
            path: path.to_owned(),
            recovery: Recovery {
                file_len: bytes.len() as u64,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut schemas: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
        let mut pending_channels: Vec<mcap::records::Channel> = Vec::new();
        let mut at = MAGIC.len();
        let mut data_ended = false;
        let mut footer = false;
        rec.recovery.good_until = at as u64;
        loop {
            if at == bytes.len() {
                break;
            }
            if footer {
                if &bytes[at..] == MAGIC {
                    rec.recovery.finished = data_ended;
                    rec.recovery.good_until = bytes.len() as u64;
                } else {
                    rec.stop(at, "bytes after the footer are not the closing magic");
                }
                break;
            }
            let Some((op, body, next)) = frame(bytes, at) else {
                // A damaged length looks like a cut-off record; a readable chunk further on
                // tells the two apart.
                if let Some(to) = resync(bytes, at + 1) {
                    rec.skip(at, to, "record length runs past the end of the file");
                    at = to;
                    continue;
                }
                let remain = bytes.len() - at;
                let need = if remain >= 9 {
                    format!(
                        "a record of {} bytes, only {} remain",
                        u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes")),
                        remain - 9
                    )
                } else {
                    format!("a record header, only {remain} bytes remain")
                };
                rec.stop(at, &format!("cut off: expected {need}"));
                break;
            };
            let record = match mcap::read::parse_record(op, body) {
                Ok(r) => r,
                Err(e) => {
                    let why = format!("damaged record (opcode 0x{op:02x}): {e}");
                    if let Some(to) = resync(bytes, at + 1) {
                        rec.skip(at, to, &why);
                        at = to;
                        continue;
                    }
                    rec.stop(at, &why);
                    break;
                }
            };
            let mut messages = Vec::new();
            match record {
                Record::Chunk { header, data } => {
                    let records = match chunk_records(header, &data) {
                        Ok(r) => r,
                        Err(e) => {
                            // The framing held (the record's length led here), so the next
                            // record is most likely right after it; else search.
                            let why = format!("damaged chunk: {e}");
                            let to = if readable_at(bytes, next) {
                                Some(next)
                            } else {
                                resync(bytes, at + 1)
                            };
                            match to {
                                Some(to) => {
                                    rec.skip(at, to, &why);
                                    at = to;
                                    continue;
                                }
                                None => {
                                    rec.stop(at, &why);
                                    break;
                                }
                            }
                        }
                    };
                    for r in records {
                        rec.take(r, &mut schemas, &mut pending_channels, &mut messages);
                    }
                    rec.recovery.chunks += 1;
                }
                Record::DataEnd(_) => data_ended = true,
                Record::Footer(_) => footer = true,
                other => rec.take(other, &mut schemas, &mut pending_channels, &mut messages),
            }
            if data_ended && !footer {
                // Summary records repeat the data section; they are read only for framing.
                messages.clear();
            }
            rec.recovery.messages += messages.len() as u64;
            rec.messages.extend(messages);
            at = next;
            rec.recovery.good_until = at as u64;
        }
        for ch in pending_channels {
            let (schema_name, schema_encoding, schema_text) =
                schemas.get(&ch.schema_id).cloned().unwrap_or_default();
            rec.channels.entry(ch.id).or_insert(ChannelInfo {
                id: ch.id,
                topic: ch.topic,
                message_encoding: ch.message_encoding,
                schema_name,
                schema_encoding,
                schema_text,
                metadata: ch.metadata,
            });
        }
        rec.messages.sort_by_key(|m| m.log_time_ns);
        Ok(rec)
    }

    fn skip(&mut self, from: usize, to: usize, reason: &str) {
        self.recovery.skipped.push(SkippedRange {
            from: from as u64,
            to: to as u64,
            reason: reason.to_owned(),
        });
    }

    fn stop(&mut self, at: usize, reason: &str) {
        self.recovery.stopped_at = Some(at as u64);
        self.recovery.reason = Some(reason.to_owned());
    }

    fn take(
        &mut self,
        record: Record<'_>,
        schemas: &mut BTreeMap<u16, (String, String, String)>,
        channels: &mut Vec<mcap::records::Channel>,
        messages: &mut Vec<RecordedMessage>,
    ) {
        match record {
            Record::Schema { header, data } => {
                schemas.entry(header.id).or_insert((
                    header.name,
                    header.encoding,
                    String::from_utf8_lossy(&data).into_owned(),
                ));
            }
            Record::Channel(ch) => channels.push(ch),
            Record::Message { header, data } => messages.push(RecordedMessage {
                channel_id: header.channel_id,
                sequence: header.sequence,
                log_time_ns: header.log_time,
                publish_time_ns: header.publish_time,
                data: match data {
                    Cow::Borrowed(b) => b.to_vec(),
                    Cow::Owned(v) => v,
                },
            }),
            // The summary may repeat a record; keep one of each.
            Record::Metadata(m)
                if !self
                    .metadata
                    .iter()
                    .any(|(n, e)| *n == m.name && *e == m.metadata) =>
            {
                self.metadata.push((m.name, m.metadata));
            }
            _ => {}
        }
    }

    /// The channel of a message.
    pub fn channel(&self, id: u16) -> Option<&ChannelInfo> {
        self.channels.get(&id)
    }

    /// Messages with their channels, in log-time order.
    pub fn iter(&self) -> impl Iterator<Item = (&ChannelInfo, &RecordedMessage)> {
        self.messages
            .iter()
            .filter_map(|m| self.channels.get(&m.channel_id).map(|c| (c, m)))
    }

    /// The channel recorded for a node topic.
    pub fn channel_of(&self, topic: Topic) -> Option<&ChannelInfo> {
        self.channels
            .values()
            .find(|c| c.node_topic() == Some(topic))
    }

    /// Messages of one node topic decoded as `M`, with their log times; messages that do not
    /// decode are skipped and counted in the second value.
    pub fn decoded<M: RosMessage>(&self, topic: Topic) -> (Vec<(u64, M)>, usize) {
        let Some(id) = self.channel_of(topic).map(|c| c.id) else {
            return (Vec::new(), 0);
        };
        let mut bad = 0;
        let out = self
            .messages
            .iter()
            .filter(|m| m.channel_id == id)
            .filter_map(|m| match M::from_cdr(&m.data) {
                Ok(v) => Some((m.log_time_ns, v)),
                Err(_) => {
                    bad += 1;
                    None
                }
            })
            .collect();
        (out, bad)
    }

    /// The `sondetwin` metadata record (the first, if several).
    pub fn sondetwin_metadata(&self) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == SONDETWIN_METADATA)
            .map(|(_, e)| e)
    }

    /// Log time of the first and the last message, ns.
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        Some((
            self.messages.first()?.log_time_ns,
            self.messages.last()?.log_time_ns,
        ))
    }

    /// Messages per channel id.
    pub fn counts(&self) -> BTreeMap<u16, u64> {
        let mut counts: BTreeMap<u16, u64> = self.channels.keys().map(|&k| (k, 0)).collect();
        for m in &self.messages {
            *counts.entry(m.channel_id).or_default() += 1;
        }
        counts
    }
}

/// The record at `at`: opcode, body, and the offset after it; `None` when it is cut off.
/// Largest uncompressed chunk the reader accepts: a damaged size field must not make it
/// allocate without bound (the twin's chunks hold half a second of a flight, well under this).
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// The records of a chunk, decompressed and CRC-checked here, with every length bounded by
/// the bytes actually there: the mcap crate's chunk reader trusts record lengths inside a
/// chunk and reserved 4e18 bytes for a damaged one (found by `tests/fuzz.rs`).
fn chunk_records(
    header: mcap::records::ChunkHeader,
    data: &[u8],
) -> Result<Vec<Record<'static>>, String> {
    use std::io::Read;
    if header.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "uncompressed size {} bytes exceeds the bound of {MAX_CHUNK_BYTES}",
            header.uncompressed_size
        ));
    }
    let raw: Vec<u8> = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => {
            let mut out = Vec::new();
            zstd::stream::read::Decoder::new(data)
                .map_err(|e| format!("zstd: {e}"))?
                .take(header.uncompressed_size + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("zstd: {e}"))?;
            out
        }
        other => return Err(format!("unsupported compression `{other}`")),
    };
    if raw.len() as u64 != header.uncompressed_size {
        return Err(format!(
            "decompressed to {} bytes, the header says {}",
            raw.len(),
            header.uncompressed_size
        ));
    }
    if header.uncompressed_crc != 0 {
        let calculated = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw);
        if calculated != header.uncompressed_crc {
            return Err(format!(
                "Chunk CRC failed (expected {:08X}, got {calculated:08X})",
                header.uncompressed_crc
            ));
        }
    }
    let mut records = Vec::new();
    let mut at = 0;
    while at < raw.len() {
        let (op, body, next) = frame(&raw, at)
            .ok_or_else(|| format!("a record at byte {at} of the chunk runs past its end"))?;
        let record = mcap::read::parse_record(op, body).map_err(|e| e.to_string())?;
        records.push(record.into_owned());
        at = next;
    }
    Ok(records)
}

/// The first offset from `from` on where a chunk reads whole with its CRC, or the data-end
/// record followed by more records: where reading can go on after damage. A chunk's CRC
/// makes a false match in damaged bytes practically impossible.
fn resync(bytes: &[u8], from: usize) -> Option<usize> {
    (from..bytes.len()).find(|&p| readable_at(bytes, p))
}

/// Whether a chunk that reads whole (CRC checked), or a data end record followed by a whole
/// record, starts at `at`.
fn readable_at(bytes: &[u8], at: usize) -> bool {
    const CHUNK: u8 = 0x06;
    const DATA_END: u8 = 0x0F;
    let Some((op, body, next)) = frame(bytes, at) else {
        return false;
    };
    match op {
        CHUNK => match mcap::read::parse_record(op, body) {
            Ok(Record::Chunk { header, data }) => {
                header.uncompressed_crc != 0 && chunk_records(header, &data).is_ok()
            }
            _ => false,
        },
        DATA_END => body.len() == 4 && frame(bytes, next).is_some(),
        _ => false,
    }
}

fn frame(bytes: &[u8], at: usize) -> Option<(u8, &[u8], usize)> {
    let op = *bytes.get(at)?;
    let len = u64::from_le_bytes(bytes.get(at + 1..at + 9)?.try_into().ok()?);
    let start = at + 9;
    let end = start.checked_add(usize::try_from(len).ok()?)?;
    Some((op, bytes.get(start..end)?, end))
}

/// The wind fields a recorded run accepted, each with its log time (the simulation time, as
/// UTC ns, from which the flight applied it), in log-time order. Rejected fields live on
/// `wind_field/rejected` and are not returned.
pub fn recorded_winds(path: &Path) -> Result<Vec<(u64, WindField)>, RecordedWindError> {
    let rec = Recording::open(path)?;
    winds_of(&rec)
}

/// [`recorded_winds`] of a recording already read.
pub fn winds_of(rec: &Recording) -> Result<Vec<(u64, WindField)>, RecordedWindError> {
    let Some(id) = rec.channel_of(Topic::WindField).map(|c| c.id) else {
        return Ok(Vec::new());
    };
    rec.messages
        .iter()
        .filter(|m| m.channel_id == id)
        .map(|m| {
            WindField::from_cdr(&m.data)
                .map(|w| (m.log_time_ns, w))
                .map_err(|source| RecordedWindError::Decode {
                    path: rec.path.clone(),
                    log_time_ns: m.log_time_ns,
                    source,
                })
        })
        .collect()
}

/// Why the recorded wind inputs could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordedWindError {
    /// The recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A recorded wind field does not decode.
    #[error("{path}: the wind field logged at {log_time_ns} ns does not decode: {source}")]
    Decode {
        /// Path.
        path: PathBuf,
        /// Its log time.
        log_time_ns: u64,
        /// Cause.
        source: CdrError,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{Recorder, RecorderOptions};

    fn write(path: &Path, n: u64, flush_every: u64) -> Vec<u64> {
        let specs = [
            Topic::Clock.channel_spec("/clock"),
            Topic::WindField.channel_spec("/radiosonde/wind_field"),
        ];
        let rec = Recorder::start(path, &specs, RecorderOptions::default()).unwrap();
        let h = rec.handle();
        let mut flushed_after = Vec::new();
        for i in 0..n {
            let clock = crate::msg::rosgraph_msgs::Clock {
                clock: crate::msg::builtin_interfaces::Time::from_nanos(i as i64 * 100),
            };
            h.message(0, i * 100, i * 100, clock.to_cdr());
            if (i + 1) % flush_every == 0 {
                h.flush();
                flushed_after.push(i + 1);
            }
        }
        h.message(
            1,
            5,
            5,
            WindField {
                altitude_m: vec![0.0],
                u_mps: vec![1.0],
                v_mps: vec![2.0],
                ..Default::default()
            }
            .to_cdr(),
        );
        drop(h);
        assert_eq!(rec.finish().error, None);
        flushed_after
    }

    #[test]
    fn a_finished_file_reads_whole_and_sorted() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        write(&path, 50, 10);
        let rec = Recording::open(&path).unwrap();
        assert!(rec.recovery.finished, "{}", rec.recovery);
        assert_eq!(rec.recovery.stopped_at, None);
        assert_eq!(rec.messages.len(), 51);
        assert!(
            rec.messages
                .windows(2)
                .all(|w| w[0].log_time_ns <= w[1].log_time_ns)
        );
        let winds = winds_of(&rec).unwrap();
        assert_eq!(winds.len(), 1);
        assert_eq!(winds[0].0, 5);
        assert_eq!(winds[0].1.v_mps, vec![2.0]);
        assert_eq!(
            rec.channel_of(Topic::Clock).map(|c| c.topic.as_str()),
            Some("/clock")
        );
    }

    #[test]
    fn a_cut_file_keeps_what_was_flushed_and_says_where_it_stopped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        write(&path, 50, 10);
        let bytes = std::fs::read(&path).unwrap();
        let full = Recording::from_bytes(&bytes, &path).unwrap();
        // Cut inside the summary: everything is still there, but the file is not finished.
        let cut = &bytes[..bytes.len() - 30];
        let rec = Recording::from_bytes(cut, &path).unwrap();
        assert!(!rec.recovery.finished);
        assert_eq!(rec.messages, full.messages);
        assert!(rec.recovery.stopped_at.is_some(), "{}", rec.recovery);
        // Cut in the middle of the data section: a prefix of the messages survives.
        let data_end = mcap::read::footer(&bytes).unwrap().summary_start as usize;
        let cut = &bytes[..data_end * 3 / 4];
        let rec = Recording::from_bytes(cut, &path).unwrap();
        let clocks = |r: &Recording| -> Vec<RecordedMessage> {
            r.messages
                .iter()
                .filter(|m| m.channel_id == r.channel_of(Topic::Clock).unwrap().id)
                .cloned()
                .collect()
        };
        let (got, all) = (clocks(&rec), clocks(&full));
        assert!(got.len() < 50, "{}", got.len());
        assert_eq!(got.len() % 10, 0, "whole flushed chunks only");
        assert_eq!(got[..], all[..got.len()]);
        let text = rec.recovery.to_string();
        assert!(text.contains("cut off"), "{text}");
    }

    #[test]
    fn not_an_mcap_is_named() {
        let err = Recording::from_bytes(b"hello world", Path::new("x.mcap")).unwrap_err();
        assert!(err.to_string().contains("x.mcap"), "{err}");
    }
}
