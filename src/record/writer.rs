//! The MCAP writer thread: ROS 2 profile, zstd chunks, periodic flushes, a clear report of
//! write failures that never stops the flight.
//!
//! Crash safety is by wall time: a chunk is closed and handed to the OS every
//! `flush_interval` of wall time (default 0.5 s) however fast messages come, and only then,
//! so a SIGKILL loses at most the open chunk and `messages_written` counts exactly what a
//! reader can recover.
//!
//! The flight and the publishers hand messages over a bounded channel
//! ([`RECORD_QUEUE_DEPTH`] messages). When it is full the sender *blocks*: the recording must
//! lose nothing, so a slow disk slows the (simulated-time) flight rather than dropping data.
//! Once a write has failed, the thread keeps draining the channel and counts what it could
//! not store, so a full disk never stalls or stops the flight.
//!
//! Memory is bounded by parts: the mcap writer (0.26) keeps one chunk index (with one offset
//! per channel in the chunk) for every chunk until it writes the summary, whether or not the
//! summary is to hold them: 654 bytes per chunk with the node's 17 channels (the test
//! `record_memory` measures it), i.e. per 0.5 s of wall time however slow the flight. So
//! after [`RecorderOptions::chunks_per_file`] chunks the file is finished (summary and all)
//! and the recording goes on in a new part beside it ([`part_path`]), each part a complete
//! indexed MCAP with the same schemas, channels and metadata.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How many messages may wait for the writer before senders block.
pub const RECORD_QUEUE_DEPTH: usize = 4096;

/// One channel of the recording, declared before the first message.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// Topic name as ROS 2 tools show it (`/radiosonde/telemetry`).
    pub topic: String,
    /// Schema name `pkg/msg/Type`.
    pub schema_name: String,
    /// `ros2msg` schema text: the root `.msg` and every dependency.
    pub schema_text: String,
    /// Channel metadata (`offered_qos_profiles`, `topic_type_hash`).
    pub metadata: BTreeMap<String, String>,
}

/// Options of a recording.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Wall-clock interval between flushes (each closes a chunk), bounding what a crash loses
    /// (default 0.5 s).
    pub flush_interval: Duration,
    /// zstd compression of chunks.
    pub compress: bool,
    /// Chunks in one file before the recording goes on in a new part; bounds what the writer
    /// keeps for the summary (default [`DEFAULT_CHUNKS_PER_FILE`]). Writers made with
    /// [`Recorder::start_on`] have no way to make a new part and never split.
    pub chunks_per_file: u64,
}

/// 4 h of wall time at the default 0.5 s flush: a whole flight at real time (about 2.5 h
/// from launch to landing) stays one file, and the writer's index stays below about
/// 28 800 × 654 bytes ≈ 19 MB however long a node runs.
pub const DEFAULT_CHUNKS_PER_FILE: u64 = 28_800;

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            flush_interval: Duration::from_millis(500),
            compress: true,
            chunks_per_file: DEFAULT_CHUNKS_PER_FILE,
        }
    }
}

/// The name of part `part` (2, 3, …) of the recording `first`: `flight.mcap` goes on in
/// `flight.part2.mcap`, `flight.part3.mcap`, …
pub fn part_path(first: &Path, part: u32) -> PathBuf {
    let stem = first
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match first.extension() {
        Some(ext) => format!("{stem}.part{part}.{}", ext.to_string_lossy()),
        None => format!("{stem}.part{part}"),
    };
    first.with_file_name(name)
}

/// What the writer thread did, returned when it finishes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordSummary {
    /// File written (the first part).
    pub path: PathBuf,
    /// The parts after the first, in order, when the recording outgrew
    /// [`RecorderOptions::chunks_per_file`].
    pub more_parts: Vec<PathBuf>,
    /// Messages stored.
    pub messages_written: u64,
    /// Messages received after a write failure and therefore not stored.
    pub messages_lost: u64,
    /// Flushes performed (chunks closed on the wall-clock timer or on request).
    pub flushes: u64,
    /// The first write failure, if any.
    pub error: Option<String>,
}

impl RecordSummary {
    /// ", recorded N messages to FILE", with what was lost after a write failure.
    pub fn describe(&self) -> String {
        let mut text = format!(
            ", recorded {} messages to {}",
            self.messages_written,
            self.path.display()
        );
        if let Some(last) = self.more_parts.last() {
            text.push_str(&format!(
                " and {} more parts up to {}",
                self.more_parts.len(),
                last.display()
            ));
        }
        if self.error.is_some() {
            text.push_str(&format!(
                " (readable; {} more lost after a write failure)",
                self.messages_lost
            ));
        }
        text
    }
}

/// Why a recording could not start.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created.
    #[error(
        "cannot create recording {path}: {source} (check that the folder exists and is writable, or pass --record FILE / --no-record)"
    )]
    Create {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The MCAP header, schemas or channels could not be written.
    #[error("cannot start recording {path}: {source}")]
    Mcap {
        /// Path.
        path: PathBuf,
        /// Cause.
        source: mcap::McapError,
    },
}

enum Command {
    Message {
        channel: usize,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    },
    Metadata {
        name: String,
        entries: BTreeMap<String, String>,
    },
    Flush,
    /// A flush whose completion the sender waits for.
    FlushAndReply(SyncSender<()>),
}

/// The senders' side of a recording. Cloneable; the recording finishes when every handle is
/// dropped or [`Recorder::finish`] is called.
#[derive(Debug, Clone)]
pub struct RecordHandle {
    tx: SyncSender<Command>,
}

impl RecordHandle {
    /// Queues one message (CDR bytes with encapsulation header) on a declared channel.
    /// Blocks while the queue is full; returns false if the writer thread is gone.
    pub fn message(
        &self,
        channel: usize,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    ) -> bool {
        self.tx
            .send(Command::Message {
                channel,
                log_time_ns,
                publish_time_ns,
                data,
            })
            .is_ok()
    }

    /// Queues an MCAP metadata record.
    pub fn metadata(&self, name: &str, entries: BTreeMap<String, String>) -> bool {
        self.tx
            .send(Command::Metadata {
                name: name.to_owned(),
                entries,
            })
            .is_ok()
    }

    /// Asks for a flush now (closes the current chunk).
    pub fn flush(&self) -> bool {
        self.tx.send(Command::Flush).is_ok()
    }

    /// Flushes and waits until the writer has: everything queued before is on disk (or
    /// counted lost). For callers that must know the queue is empty, such as a measurement of
    /// what the writer keeps per chunk. Returns false if the writer thread is gone.
    pub fn flush_and_wait(&self) -> bool {
        let (done_tx, done_rx) = mpsc::sync_channel(1);
        self.tx.send(Command::FlushAndReply(done_tx)).is_ok() && done_rx.recv().is_ok()
    }
}

/// A running recording: its handle and its thread.
#[derive(Debug)]
pub struct Recorder {
    handle: Option<RecordHandle>,
    thread: JoinHandle<RecordSummary>,
    path: PathBuf,
}

impl Recorder {
    /// Creates the file, writes the header, schemas and channels, and starts the thread.
    pub fn start(
        path: &Path,
        channels: &[ChannelSpec],
        options: RecorderOptions,
    ) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_owned(),
            source,
        })?;
        Self::start_with_parts(BufWriter::new(file), path, channels, options)
    }

    /// As [`Recorder::start`], but never over an existing file: a taken name gets a suffix
    /// ([`super::naming::create_exclusive`]); [`Recorder::path`] tells the name it got.
    pub fn start_exclusive(
        path: &Path,
        channels: &[ChannelSpec],
        options: RecorderOptions,
    ) -> Result<Self, RecordError> {
        let (file, path) =
            super::naming::create_exclusive(path).map_err(|source| RecordError::Create {
                path: path.to_owned(),
                source,
            })?;
        Self::start_with_parts(BufWriter::new(file), &path, channels, options)
    }

    /// As [`Recorder::start`], on any seekable writer (tests use a file that fails). Such a
    /// recording never splits into parts.
    pub fn start_on<W: Write + Seek + Send + 'static>(
        sink: W,
        path: &Path,
        channels: &[ChannelSpec],
        options: RecorderOptions,
    ) -> Result<Self, RecordError> {
        Self::spawn(sink, path, channels, options, None)
    }

    /// A file recording whose later parts are created beside `path`, never over a file.
    fn start_with_parts(
        sink: BufWriter<File>,
        path: &Path,
        channels: &[ChannelSpec],
        options: RecorderOptions,
    ) -> Result<Self, RecordError> {
        let first = path.to_owned();
        let next_part: PartOpener<BufWriter<File>> = Box::new(move |part| {
            let (file, path) = super::naming::create_exclusive(&part_path(&first, part))?;
            Ok((BufWriter::new(file), path))
        });
        Self::spawn(sink, path, channels, options, Some(next_part))
    }

    fn spawn<W: Write + Seek + Send + 'static>(
        sink: W,
        path: &Path,
        channels: &[ChannelSpec],
        options: RecorderOptions,
        next_part: Option<PartOpener<W>>,
    ) -> Result<Self, RecordError> {
        let (writer, ids) =
            open_mcap(sink, channels, options.compress).map_err(|source| RecordError::Mcap {
                path: path.to_owned(),
                source,
            })?;
        let (tx, rx) = mpsc::sync_channel(RECORD_QUEUE_DEPTH);
        let path = path.to_owned();
        let part = Part {
            writer,
            ids,
            path: path.clone(),
            chunks: 0,
        };
        let parts = Parts {
            next_part,
            channels: channels.to_vec(),
            options: options.clone(),
            metadata: Vec::new(),
            first: path.clone(),
            count: 1,
        };
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || write_loop(part, parts, rx, options.flush_interval))
            .expect("spawn the MCAP writer thread");
        Ok(Self {
            handle: Some(RecordHandle { tx }),
            thread,
            path,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A new sender.
    pub fn handle(&self) -> RecordHandle {
        self.handle.clone().expect("recorder not finished")
    }

    /// Drops this side's sender and waits for the thread to write the summary. Other handles
    /// must have been dropped first, or this waits for them.
    pub fn finish(mut self) -> RecordSummary {
        self.handle.take();
        self.thread.join().unwrap_or_else(|_| RecordSummary {
            error: Some("the MCAP writer thread panicked".into()),
            ..Default::default()
        })
    }
}

/// Makes part `n` (2, 3, …) of a recording: its sink and the name it got.
type PartOpener<W> = Box<dyn FnMut(u32) -> std::io::Result<(W, PathBuf)> + Send>;

/// The file being written now.
struct Part<W: Write + Seek> {
    writer: mcap::Writer<W>,
    ids: Vec<u16>,
    path: PathBuf,
    /// Chunks closed in this file.
    chunks: u64,
}

/// What the next part needs, and what every part repeats.
struct Parts<W> {
    next_part: Option<PartOpener<W>>,
    channels: Vec<ChannelSpec>,
    options: RecorderOptions,
    /// The metadata records written so far, so that each part describes its run alone.
    metadata: Vec<mcap::records::Metadata>,
    first: PathBuf,
    /// Parts made so far, this one included.
    count: u32,
}

/// The MCAP writer with the header, the schemas and the channels written.
fn open_mcap<W: Write + Seek>(
    sink: W,
    channels: &[ChannelSpec],
    compress: bool,
) -> Result<(mcap::Writer<W>, Vec<u16>), mcap::McapError> {
    let mut writer = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("sondetwin ", env!("CARGO_PKG_VERSION")))
        .compression(compress.then_some(mcap::Compression::Zstd))
        // Chunks close only on the wall-clock flush (or finish), so what a flush reports
        // written is exactly what is on disk.
        .chunk_size(None)
        .create(sink)?;
    let mut ids = Vec::with_capacity(channels.len());
    for spec in channels {
        let schema =
            writer.add_schema(&spec.schema_name, "ros2msg", spec.schema_text.as_bytes())?;
        ids.push(writer.add_channel(schema, &spec.topic, "cdr", &spec.metadata)?);
    }
    Ok((writer, ids))
}

/// Finishes `part` and opens the next one in its place. The old part is complete on disk
/// before the new one exists, so a crash between them loses nothing.
fn open_next_part<W: Write + Seek>(
    part: &mut Part<W>,
    parts: &mut Parts<W>,
) -> Result<(), (&'static str, Box<dyn std::error::Error>)> {
    let Some(opener) = parts.next_part.as_mut() else {
        return Ok(());
    };
    part.writer.finish().map_err(|e| ("finish", e.into()))?;
    let number = parts.count + 1;
    let (sink, path) = opener(number).map_err(|e| ("new part", e.into()))?;
    let (mut writer, ids) = open_mcap(sink, &parts.channels, parts.options.compress)
        .map_err(|e| ("new part", e.into()))?;
    let continues = mcap::records::Metadata {
        name: "sondetwin_part".into(),
        metadata: BTreeMap::from([
            ("part".to_owned(), number.to_string()),
            (
                "first".to_owned(),
                parts
                    .first
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            ),
        ]),
    };
    for m in parts.metadata.iter().chain([&continues]) {
        writer
            .write_metadata(m)
            .map_err(|e| ("new part", e.into()))?;
    }
    parts.count = number;
    // The finished writer is dropped here, and with it the index of every chunk it wrote.
    *part = Part {
        writer,
        ids,
        path,
        // The schemas and channels, closed by the metadata.
        chunks: 1,
    };
    Ok(())
}

fn write_loop<W: Write + Seek>(
    mut part: Part<W>,
    mut parts: Parts<W>,
    rx: mpsc::Receiver<Command>,
    flush_interval: Duration,
) -> RecordSummary {
    let mut summary = RecordSummary {
        path: parts.first.clone(),
        ..Default::default()
    };
    let mut sequences = vec![0u32; part.ids.len()];
    // Messages handed to the writer since the last successful flush: they sit in the open
    // chunk and count as written only once a flush (or finish) has put them on disk.
    let mut since_flush = 0u64;
    // Whether a chunk is open: a flush or a metadata record closes it. The mcap writer put
    // the schemas and channels in the first chunk.
    let mut chunk_open = true;
    let mut next_flush = Instant::now() + flush_interval;
    let fail = |summary: &mut RecordSummary, path: &Path, what: &str, e: &dyn std::error::Error| {
        if summary.error.is_none() {
            let mut cause = e.to_string();
            let mut source = e.source();
            while let Some(s) = source {
                cause.push_str(&format!(": {s}"));
                source = s.source();
            }
            let msg = format!(
                "writing {} failed ({what}): {cause}; the flight goes on unrecorded",
                path.display()
            );
            tracing::error!("{msg}");
            summary.error = Some(msg);
        }
    };
    loop {
        // A steady stream never lets `recv_timeout` time out, so the flush is due by the clock
        // whatever is queued.
        let now = Instant::now();
        let command = if now >= next_flush {
            None
        } else {
            match rx.recv_timeout(next_flush - now) {
                Ok(c) => Some(c),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            }
        };
        let failed = summary.error.is_some();
        match command {
            Some(Command::Message {
                channel,
                log_time_ns,
                publish_time_ns,
                data,
            }) => {
                if failed {
                    summary.messages_lost += 1;
                    continue;
                }
                let Some(&channel_id) = part.ids.get(channel) else {
                    let e = std::io::Error::other(format!("undeclared channel index {channel}"));
                    fail(&mut summary, &part.path, "message", &e);
                    summary.messages_lost += 1;
                    continue;
                };
                sequences[channel] = sequences[channel].wrapping_add(1);
                let header = mcap::records::MessageHeader {
                    channel_id,
                    sequence: sequences[channel],
                    log_time: log_time_ns,
                    publish_time: publish_time_ns,
                };
                match part.writer.write_to_known_channel(&header, &data) {
                    Ok(()) => {
                        since_flush += 1;
                        chunk_open = true;
                    }
                    Err(e) => {
                        fail(&mut summary, &part.path, "message", &e);
                        summary.messages_lost += 1 + since_flush;
                        since_flush = 0;
                    }
                }
            }
            Some(Command::Metadata { name, entries }) if !failed => {
                let record = mcap::records::Metadata {
                    name,
                    metadata: entries,
                };
                match part.writer.write_metadata(&record) {
                    Ok(()) => {
                        part.chunks += u64::from(std::mem::take(&mut chunk_open));
                        parts.metadata.push(record);
                    }
                    Err(e) => fail(&mut summary, &part.path, "metadata", &e),
                }
            }
            Some(Command::Metadata { .. }) => {}
            flush @ (Some(Command::Flush | Command::FlushAndReply(_)) | None) => {
                if !failed {
                    match part.writer.flush() {
                        Ok(()) => {
                            summary.flushes += 1;
                            summary.messages_written += since_flush;
                            part.chunks += u64::from(std::mem::take(&mut chunk_open));
                        }
                        Err(e) => {
                            fail(&mut summary, &part.path, "flush", &e);
                            summary.messages_lost += since_flush;
                        }
                    }
                    since_flush = 0;
                }
                if summary.error.is_none()
                    && part.chunks >= parts.options.chunks_per_file
                    && parts.next_part.is_some()
                {
                    let old = part.path.clone();
                    match open_next_part(&mut part, &mut parts) {
                        Ok(()) => {
                            tracing::info!(
                                "recording goes on in {} ({} chunks in {})",
                                part.path.display(),
                                parts.options.chunks_per_file,
                                old.display()
                            );
                            summary.more_parts.push(part.path.clone());
                        }
                        Err((what, e)) => fail(&mut summary, &old, what, e.as_ref()),
                    }
                }
                next_flush = Instant::now() + flush_interval;
                if let Some(Command::FlushAndReply(done)) = flush {
                    // The waiter may have given up; nothing to do then.
                    let _ = done.send(());
                }
            }
        }
    }
    if summary.error.is_none() {
        match part.writer.finish() {
            Ok(_) => summary.messages_written += since_flush,
            Err(e) => {
                fail(&mut summary, &part.path, "finish", &e);
                summary.messages_lost += since_flush;
            }
        }
    } else {
        // The summary section cannot be trusted after a failed write; readers still stream
        // the chunks that were flushed before it.
        std::mem::forget(part.writer);
    }
    summary
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(topic: &str) -> ChannelSpec {
        ChannelSpec {
            topic: topic.into(),
            schema_name: "std_msgs/msg/String".into(),
            schema_text: "string data\n".into(),
            metadata: BTreeMap::new(),
        }
    }

    fn cdr_string(s: &str) -> Vec<u8> {
        let mut v = vec![0, 1, 0, 0];
        v.extend_from_slice(&((s.len() + 1) as u32).to_le_bytes());
        v.extend_from_slice(s.as_bytes());
        v.push(0);
        v
    }

    #[test]
    fn writes_a_file_mcap_can_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        let rec =
            Recorder::start(&path, &[spec("/a"), spec("/b")], RecorderOptions::default()).unwrap();
        let h = rec.handle();
        for i in 0..100u64 {
            assert!(h.message(
                (i % 2) as usize,
                i * 1_000_000,
                i * 1_000_000,
                cdr_string("x")
            ));
        }
        h.metadata(
            "sondetwin",
            BTreeMap::from([("seed".to_string(), "7".to_string())]),
        );
        drop(h);
        let summary = rec.finish();
        assert_eq!(summary.messages_written, 100);
        assert_eq!(summary.error, None);
        let bytes = std::fs::read(&path).unwrap();
        let n = mcap::MessageStream::new(&bytes).unwrap().count();
        assert_eq!(n, 100);
    }

    #[test]
    fn a_long_recording_goes_on_in_complete_parts_that_each_describe_the_run() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        let options = RecorderOptions {
            flush_interval: Duration::from_secs(3600),
            chunks_per_file: 10,
            ..RecorderOptions::default()
        };
        let rec = Recorder::start(&path, &[spec("/a"), spec("/b")], options).unwrap();
        let h = rec.handle();
        h.metadata(
            "sondetwin",
            BTreeMap::from([("seed".to_string(), "7".to_string())]),
        );
        for i in 0..25u64 {
            assert!(h.message(0, i, i, cdr_string("a")));
            assert!(h.message(1, i, i, cdr_string("b")));
            assert!(h.flush());
        }
        drop(h);
        let summary = rec.finish();
        assert_eq!(summary.error, None);
        assert_eq!(summary.messages_written, 50);
        let parts = [
            dir.path().join("a.part2.mcap"),
            dir.path().join("a.part3.mcap"),
        ];
        assert_eq!(summary.more_parts, parts);
        assert!(summary.describe().contains("and 2 more parts up to"));
        // Each part: a chunk of schemas and channels, then the chunks of messages.
        let mut counts = Vec::new();
        for (i, file) in std::iter::once(&path).chain(&parts).enumerate() {
            let r = crate::record::Recording::open(file).unwrap();
            assert!(r.recovery.finished, "{}: {}", file.display(), r.recovery);
            assert_eq!(r.sondetwin_metadata().unwrap()["seed"], "7");
            let bytes = std::fs::read(file).unwrap();
            let indexed = mcap::Summary::read(&bytes).unwrap().unwrap();
            counts.push(indexed.chunk_indexes.len());
            assert_eq!(
                mcap::MessageStream::new(&bytes).unwrap().count(),
                2 * (indexed.chunk_indexes.len() - 1),
                "part {}",
                i + 1
            );
        }
        assert_eq!(counts, [10, 10, 8]);
    }

    /// A sink that accepts the header and then fails, like a disk that fills up.
    struct FailingSink {
        budget: usize,
        pos: u64,
    }
    impl Write for FailingSink {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if buf.len() > self.budget {
                return Err(std::io::Error::other("No space left on device"));
            }
            self.budget -= buf.len();
            self.pos += buf.len() as u64;
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl Seek for FailingSink {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            if let std::io::SeekFrom::Start(p) = pos {
                self.pos = p;
            }
            Ok(self.pos)
        }
    }

    #[test]
    fn a_full_disk_is_reported_and_never_blocks_the_senders() {
        let sink = FailingSink {
            budget: 2000,
            pos: 0,
        };
        let options = RecorderOptions {
            flush_interval: Duration::from_millis(1),
            compress: false,
            ..RecorderOptions::default()
        };
        let rec = Recorder::start_on(sink, Path::new("full.mcap"), &[spec("/a")], options).unwrap();
        let h = rec.handle();
        for i in 0..20_000u64 {
            assert!(
                h.message(0, i, i, cdr_string("payload payload payload")),
                "sender blocked or writer gone"
            );
            if i % 1000 == 0 {
                h.flush();
            }
        }
        drop(h);
        let summary = rec.finish();
        let err = summary.error.expect("the failure must be reported");
        assert!(
            err.contains("full.mcap") && err.contains("No space left"),
            "{err}"
        );
        assert!(summary.messages_lost > 0);
        assert_eq!(summary.messages_written + summary.messages_lost, 20_000);
    }

    #[test]
    fn a_missing_folder_is_a_clear_error() {
        let err = Recorder::start(
            Path::new("/nonexistent/dir/x.mcap"),
            &[],
            RecorderOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("/nonexistent/dir/x.mcap") && err.contains("--no-record"),
            "{err}"
        );
    }
}
