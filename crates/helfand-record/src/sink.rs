//! The MCAP file of a recording: header, run description, one channel per [`Topic`], messages in
//! simulation order, chunking and flushing, and the statistics of the run end. [`McapSink`] is used
//! by the recorder's writer thread and by `recover`.

use crate::error::RecordError;
use crate::format::*;
use helfand_engine::{Collision, Snapshot};
use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Default target uncompressed chunk size in bytes (1 MiB).
pub const DEFAULT_CHUNK_SIZE: u64 = 1 << 20;
/// Default zstd level of the chunks: level 3 saves ~1.5 % of the bytes for ~70 % more writer CPU
/// (BENCHMARKS.md, "Recording").
pub const DEFAULT_COMPRESSION_LEVEL: u32 = 1;
/// The smallest chunk size accepted: below this, chunk and message-index overhead dominates the
/// file and a chunk holds only a few messages.
pub const MIN_CHUNK_SIZE: u64 = 1024;
/// The largest chunk size accepted (1 GiB): a chunk is held in memory whole while it is written
/// and read, and the readers refuse a chunk that claims more than 2 GiB (a corrupt header).
pub const MAX_CHUNK_SIZE: u64 = 1 << 30;

/// Options of the file layout and of durability.
#[derive(Debug, Clone)]
pub struct SinkOptions {
    /// Target uncompressed chunk size in bytes, at least [`MIN_CHUNK_SIZE`]. Chunk boundaries
    /// depend only on content.
    pub chunk_size: u64,
    /// zstd level of the chunks.
    pub compression_level: u32,
    /// Close the open chunk if no bytes reached the file for this long (wall time). Only slow runs
    /// (a chunk filling slower than this) are affected, and then chunk boundaries depend on timing.
    pub max_flush_interval: Option<Duration>,
    /// Replace a file already at the path. Off by default: an existing file (an earlier
    /// recording, or anything else) is refused with [`RecordError::Exists`] when the sink is
    /// created and again before the finished file is moved into place.
    pub overwrite: bool,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            chunk_size: DEFAULT_CHUNK_SIZE,
            compression_level: DEFAULT_COMPRESSION_LEVEL,
            max_flush_interval: Some(Duration::from_secs(1)),
            overwrite: false,
        }
    }
}

/// A file that counts the bytes handed to the OS (so the writer thread can tell when a chunk was
/// last written).
struct CountingFile {
    file: File,
    written: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

/// The temporary name a file is written under until it is complete: hidden, in the same folder
/// (so the final rename stays on one file system and is atomic), not ending in `.mcap` (so
/// `analyse DIR` never picks up a half-written file), and naming the process that writes it.
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

/// Refuses an existing `path` unless `overwrite`.
fn refuse_existing(path: &Path, overwrite: bool) -> Result<(), RecordError> {
    // symlink_metadata: a dangling symlink is an existing name too
    if !overwrite && std::fs::symlink_metadata(path).is_ok() {
        return Err(RecordError::Exists {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// The MCAP file being written: metadata, channels, messages in simulation order, statistics for
/// the run end. It is written under [`partial_path`] and renamed to its path by
/// [`McapSink::finish`], so a run that fails never replaces a good file.
pub struct McapSink {
    path: PathBuf,
    /// Where the bytes go until the file is complete.
    partial: PathBuf,
    /// The largest log time written so far: the run end's log time is never below it.
    max_log_time: u64,
    writer: Writer<NoSeek<CountingFile>>,
    written: Arc<AtomicU64>,
    /// Channel id and next sequence number of each topic, indexed by `topic as usize`.
    channel_ids: [u16; Topic::COUNT],
    sequence: [u32; Topic::COUNT],
    buf: Vec<u8>,
    end: RunEnd,
    pub(crate) options: SinkOptions,
    messages: u64,
    last_bytes: u64,
    last_change: Instant,
    messages_at_change: u64,
}

fn json_metadata(name: &str, json: &str) -> Metadata {
    let mut metadata = BTreeMap::new();
    metadata.insert("format_version".to_string(), FORMAT_VERSION.to_string());
    metadata.insert("json".to_string(), json.to_string());
    Metadata {
        name: name.to_string(),
        metadata,
    }
}

impl McapSink {
    /// Creates the file and writes the header, the run description (metadata first, then as the
    /// first message) and the channels.
    pub fn create(
        path: &Path,
        description: &RunDescription,
        options: SinkOptions,
    ) -> Result<Self, RecordError> {
        let json = serde_json::to_string(description).expect("serialisable");
        Self::create_with_json(path, &json, options)
    }

    pub(crate) fn create_with_json(
        path: &Path,
        description_json: &str,
        options: SinkOptions,
    ) -> Result<Self, RecordError> {
        if options.chunk_size > MAX_CHUNK_SIZE {
            return Err(RecordError::write(
                path,
                format!(
                    "chunk size must be at most {MAX_CHUNK_SIZE} bytes (1 GiB), got {}",
                    options.chunk_size
                ),
            ));
        }
        if options.chunk_size < MIN_CHUNK_SIZE {
            return Err(RecordError::write(
                path,
                format!(
                    "chunk size must be at least {MIN_CHUNK_SIZE} bytes, got {}",
                    options.chunk_size
                ),
            ));
        }
        refuse_existing(path, options.overwrite)?;
        let partial = partial_path(path);
        // create_new: a file of that name is another writer's (or a killed run's, which
        // `recover` can still save); never truncate it
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&partial)
            .map_err(|e| match e.kind() {
                // the path asked for is what the user knows, unless the temporary name is the trouble
                std::io::ErrorKind::AlreadyExists => RecordError::io(&partial, e),
                _ => RecordError::io(path, e),
            })?;
        let written = Arc::new(AtomicU64::new(0));
        let sink = CountingFile {
            file,
            written: written.clone(),
        };
        let w = |e: mcap::McapError| RecordError::write_mcap(path, &partial, e);
        let opts = WriteOptions::new()
            .profile(PROFILE)
            .library(format!("helfand-record/{}", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .compression_level(options.compression_level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .disable_seeking(true);
        let mut writer = opts.create(NoSeek::new(sink)).map_err(w)?;
        // metadata before any channel record: writing it later would close a chunk
        writer
            .write_metadata(&json_metadata(METADATA_RUN, description_json))
            .map_err(w)?;
        // all schemas, then all channels, in the order of Topic::ALL: the ids follow it
        let mut schema_ids = [0u16; Topic::COUNT];
        for topic in Topic::ALL {
            let spec = topic.spec();
            schema_ids[topic as usize] = writer
                .add_schema(
                    spec.schema_name,
                    spec.schema_encoding,
                    spec.schema.as_bytes(),
                )
                .map_err(w)?;
        }
        let no_metadata = BTreeMap::new();
        let mut channel_ids = [0u16; Topic::COUNT];
        for topic in Topic::ALL {
            let spec = topic.spec();
            channel_ids[topic as usize] = writer
                .add_channel(
                    schema_ids[topic as usize],
                    spec.name,
                    spec.message_encoding,
                    &no_metadata,
                )
                .map_err(w)?;
        }
        let mut s = McapSink {
            path: path.to_path_buf(),
            partial,
            max_log_time: 0,
            writer,
            written,
            channel_ids,
            sequence: [0; Topic::COUNT],
            buf: Vec::new(),
            end: RunEnd {
                reason: EndReason::Aborted,
                events: 0,
                first_event: None,
                end_event: None,
                first_event_time: None,
                last_event_time: None,
                start_time: None,
                end_time: None,
                batches: 0,
                snapshots: 0,
                measurements: 0,
                dv_inexact: 0,
                gaps: Vec::new(),
            },
            options,
            messages: 0,
            last_bytes: 0,
            last_change: Instant::now(),
            messages_at_change: 0,
        };
        s.message(
            Topic::Run,
            0,
            description_json.as_bytes().to_vec().as_slice(),
        )?;
        Ok(s)
    }

    /// One message on a topic's channel (the payload already encoded as the topic's schema says).
    pub(crate) fn message(
        &mut self,
        topic: Topic,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let k = topic as usize;
        let header = MessageHeader {
            channel_id: self.channel_ids[k],
            sequence: self.sequence[k],
            log_time,
            publish_time: log_time,
        };
        self.sequence[k] = self.sequence[k].wrapping_add(1);
        self.messages += 1;
        self.max_log_time = self.max_log_time.max(log_time);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| RecordError::write_mcap(&self.path, &self.partial, e))
    }

    /// Starts a new segment after events were lost (used by recover): the gap goes into the run
    /// end, and the next batch must start at `gap.to_event`, where the snapshot written next is.
    pub(crate) fn begin_segment(&mut self, gap: Gap) {
        self.end.end_event = Some(gap.to_event);
        self.end.gaps.push(gap);
    }

    fn note_batch(&mut self, first: u64, n: u64, t0: f64, t1: f64) -> Result<(), RecordError> {
        if let Some(end) = self.end.end_event {
            if first != end {
                return Err(RecordError::write(
                    &self.path,
                    format!("collision batch starts at event {first}, expected {end}"),
                ));
            }
        }
        self.end.first_event.get_or_insert(first);
        self.end.first_event_time.get_or_insert(t0);
        self.end.end_event = Some(first + n);
        self.end.last_event_time = Some(t1);
        self.end.events += n;
        self.end.batches += 1;
        Ok(())
    }

    /// A batch of events as the engine reported them; `first_event` is the index of the first.
    pub fn write_events(
        &mut self,
        first_event: u64,
        events: &[Collision],
    ) -> Result<(), RecordError> {
        if events.is_empty() {
            return Ok(());
        }
        let mut buf = std::mem::take(&mut self.buf);
        self.end.dv_inexact += CollisionBatch::encode_events(first_event, events, &mut buf);
        let (t0, t1) = (events[0].time, events[events.len() - 1].time);
        self.note_batch(first_event, events.len() as u64, t0, t1)?;
        let r = self.message(Topic::Collisions, log_time(t0), &buf);
        self.buf = buf;
        r
    }

    /// A batch already encoded (used by recover).
    pub(crate) fn write_batch_raw(
        &mut self,
        batch: &CollisionBatch,
        data: &[u8],
        log_time: u64,
    ) -> Result<(), RecordError> {
        if batch.is_empty() {
            return Ok(());
        }
        self.note_batch(
            batch.first_event,
            batch.len() as u64,
            batch.time[0],
            batch.time[batch.len() - 1],
        )?;
        self.message(Topic::Collisions, log_time, data)
    }

    fn note_snapshot(&mut self, time: f64) {
        self.end.snapshots += 1;
        self.end.start_time.get_or_insert(time);
        self.end.end_time = Some(time);
    }

    /// Writes a snapshot message of `s`, logged at its time.
    pub fn write_snapshot(&mut self, s: &Snapshot, kind: SnapshotKind) -> Result<(), RecordError> {
        let mut buf = std::mem::take(&mut self.buf);
        RecordedSnapshot::encode(s, kind, &mut buf);
        self.note_snapshot(s.time);
        let r = self.message(Topic::Snapshot, log_time(s.time), &buf);
        self.buf = buf;
        r
    }

    pub(crate) fn write_snapshot_raw(
        &mut self,
        time: f64,
        data: &[u8],
        log_time: u64,
    ) -> Result<(), RecordError> {
        self.note_snapshot(time);
        self.message(Topic::Snapshot, log_time, data)
    }

    /// The engine checkpoint, right after the end snapshot (FORMAT.md §5.3).
    pub fn write_checkpoint(&mut self, c: &helfand_engine::Checkpoint) -> Result<(), RecordError> {
        let mut buf = std::mem::take(&mut self.buf);
        crate::format::encode_checkpoint(c, &mut buf);
        let log_time = log_time(c.time()).max(self.max_log_time);
        let r = self.message(Topic::Checkpoint, log_time, &buf);
        self.buf = buf;
        r
    }

    /// Writes a measurement message (JSON), logged at its time.
    pub fn write_measurement(&mut self, m: &Measurement) -> Result<(), RecordError> {
        let json = serde_json::to_vec(m).expect("serialisable");
        self.write_raw(Topic::Measurement, &json, log_time(m.time))
    }

    /// A message already encoded, on a channel without statistics of its own beyond a count
    /// (used by recover for every channel but the collisions and snapshots).
    pub(crate) fn write_raw(
        &mut self,
        topic: Topic,
        data: &[u8],
        log_time: u64,
    ) -> Result<(), RecordError> {
        if topic == Topic::Measurement {
            self.end.measurements += 1;
        }
        self.message(topic, log_time, data)
    }

    /// Durability: closes the open chunk if nothing reached the file for the flush interval.
    pub fn tick(&mut self) -> Result<(), RecordError> {
        let Some(interval) = self.options.max_flush_interval else {
            return Ok(());
        };
        let bytes = self.written.load(Ordering::Relaxed);
        let now = Instant::now();
        if bytes != self.last_bytes {
            self.last_bytes = bytes;
            self.last_change = now;
            // the message that made the writer close a chunk went into the next one
            self.messages_at_change = self.messages.saturating_sub(1);
        } else if self.messages > self.messages_at_change
            && now.duration_since(self.last_change) >= interval
        {
            self.writer
                .flush()
                .map_err(|e| RecordError::write_mcap(&self.path, &self.partial, e))?;
            self.last_bytes = self.written.load(Ordering::Relaxed);
            self.last_change = now;
            self.messages_at_change = self.messages;
        }
        Ok(())
    }

    /// Events written so far.
    pub fn events(&self) -> u64 {
        self.end.events
    }

    /// Writes the run end (message and metadata), the summary and the footer, and moves the
    /// complete file to its path — unless the run was [`EndReason::Aborted`]: an engine error
    /// means the trajectory is wrong from some point on, so that file stays under its temporary
    /// name ([`RecordingStats::path`] says where) and never replaces what is at the path.
    pub fn finish(mut self, reason: EndReason) -> Result<RecordingStats, RecordError> {
        self.end.reason = reason;
        let json = serde_json::to_string(&self.end).expect("serialisable");
        let t = self
            .end
            .end_time
            .or(self.end.last_event_time)
            .unwrap_or(0.0);
        // log times never decrease (FORMAT.md §3): a file whose last snapshot is older than its
        // last batch (recovered, aborted) ends at that batch's log time
        let end_log_time = log_time(t).max(self.max_log_time);
        self.message(Topic::RunEnd, end_log_time, json.as_bytes())?;
        let w = |e: mcap::McapError| RecordError::write_mcap(&self.path, &self.partial, e);
        self.writer
            .write_metadata(&json_metadata(METADATA_RUN_END, &json))
            .map_err(w)?;
        self.writer.finish().map_err(w)?;
        // everything is with the OS now (the file is unbuffered), which is what survives a crash
        // of the process; no fsync, which would only add power-loss safety at a price
        drop(self.writer.into_inner());
        let path = if reason == EndReason::Aborted {
            self.partial
        } else {
            // checked again: the file may have appeared during the run. The temporary file is
            // kept on refusal (the error names the path; the data is not lost)
            if !self.options.overwrite && std::fs::symlink_metadata(&self.path).is_ok() {
                return Err(RecordError::write(
                    &self.path,
                    format!(
                        "a file appeared at this path during the run (another run writing it?) and is not replaced; this run's complete recording is kept as {}",
                        self.partial.display()
                    ),
                ));
            }
            std::fs::rename(&self.partial, &self.path)
                .map_err(|e| RecordError::io(&self.path, e))?;
            self.path
        };
        Ok(RecordingStats {
            path,
            bytes: self.written.load(Ordering::Relaxed),
            end: self.end,
            writer_cpu_seconds: None,
        })
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingStats {
    /// Where the file is: the path asked for, or for an aborted run its temporary name
    /// ([`partial_path`]).
    pub path: PathBuf,
    /// Length of the file, bytes.
    pub bytes: u64,
    /// The run end written into it.
    pub end: RunEnd,
    /// CPU seconds the writer thread used (encoding, compression, I/O), where measurable.
    pub writer_cpu_seconds: Option<f64>,
}

impl RecordingStats {
    /// File bytes per collision event (at least one event counted).
    pub fn bytes_per_collision(&self) -> f64 {
        self.bytes as f64 / self.end.events.max(1) as f64
    }
}
