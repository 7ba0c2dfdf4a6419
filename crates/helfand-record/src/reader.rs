//! Reading recordings: [`Recording::open`] checks the file and reads the run description and the
//! run end from the start and the summary; [`Recording::items`] and friends stream the messages in
//! file order with memory that does not grow with the file (one chunk at a time).

use crate::error::RecordError;
use crate::format::*;
use crate::parallel::ParallelStream;
use mcap::records::{op, Metadata, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Bytes of the footer record plus the closing magic.
const FOOTER_AND_MAGIC: u64 = 1 + 8 + 20 + 8;

/// What a record reaching past the end of a file that has its footer means.
pub(crate) const CORRUPT_LENGTH: &str =
    "a record's length field is corrupt (the record reaches past the end of the file, which has its footer, so the file is not cut short)";

/// Whether the file ends with the MCAP magic (its footer was written).
fn ends_with_magic(file: &mut File, len: u64) -> bool {
    let mut tail = [0u8; 8];
    len >= 16
        && file.seek(SeekFrom::Start(len - 8)).is_ok()
        && file.read_exact(&mut tail).is_ok()
        && file.seek(SeekFrom::Start(0)).is_ok()
        && tail == *mcap::MAGIC
}

/// A raw item of the record stream.
pub(crate) enum Raw<'a> {
    Header {
        profile: String,
    },
    Metadata(Metadata),
    Message {
        topic: Option<Topic>,
        data: &'a [u8],
    },
}

/// The most a helfand chunk decompresses to per byte of the file it is in: zstd on collision
/// batches, snapshots and JSON measurements gives a few times, far from this; a chunk claiming
/// more has a corrupt size field.
const MAX_CHUNK_RATIO: u64 = 1024;

/// The largest record or uncompressed chunk the streaming reader accepts in a file of
/// `file_bytes`: [`MAX_CHUNK_RATIO`] times the file, at least 1 MiB, at most 2 GiB.
fn chunk_limit(file_bytes: u64) -> u64 {
    file_bytes
        .saturating_mul(MAX_CHUNK_RATIO)
        .clamp(1 << 20, 1 << 31)
}

/// Streams the records of a file from its start: one chunk in memory at a time, chunk CRCs
/// checked before any message of the chunk is handed out (so every message seen is complete).
pub(crate) struct RawStream {
    path: PathBuf,
    file: File,
    reader: LinearReader,
    topics: HashMap<u16, Topic>,
    done: bool,
    file_bytes: u64,
    /// The file ends with the MCAP magic: a record reaching past its end is a corrupt length.
    complete: bool,
    /// Bytes of the file handed to the reader so far (its reads never ask past the end).
    read_bytes: u64,
    /// Collision events handed out so far (all from complete, checked chunks).
    pub events: u64,
}

impl RawStream {
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let mut file = File::open(path).map_err(|e| RecordError::io(path, e))?;
        let file_bytes = file.metadata().map_err(|e| RecordError::io(path, e))?.len();
        let complete = ends_with_magic(&mut file, file_bytes);
        let options = LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            // this reader decompresses chunks itself, and the limit also bounds their
            // uncompressed size, which may exceed the file's (not capped at the file size as in
            // parallel.rs), but not by more than MAX_CHUNK_RATIO: a corrupt size field of a
            // 36 kB file made it zero 1.6 GB (issue 19; reads are capped at the file's end below)
            .with_record_length_limit(chunk_limit(file_bytes) as usize);
        Ok(RawStream {
            path: path.to_path_buf(),
            file,
            reader: LinearReader::new_with_options(options),
            topics: HashMap::new(),
            done: false,
            file_bytes,
            complete,
            read_bytes: 0,
            events: 0,
        })
    }

    fn convert(&self, e: McapError) -> RecordError {
        let path = self.path.clone();
        match e {
            McapError::ChunkTooLarge(bytes) => RecordError::malformed(
                &self.path,
                format!(
                    "a chunk after event {} claims {bytes} bytes, more than this {}-byte file can hold ({MAX_CHUNK_RATIO} times its size uncompressed): a corrupt header; `helfand recover` saves the intact chunks",
                    self.events, self.file_bytes
                ),
            ),
            // the length limit is the file's size: a longer record reaches past its end
            McapError::UnexpectedEof
            | McapError::UnexpectedEoc
            | McapError::RecordTooLarge { .. }
                if self.complete =>
            {
                RecordError::malformed(
                    &self.path,
                    format!(
                        "{CORRUPT_LENGTH} after event {}; `helfand recover` saves the intact chunks",
                        self.events
                    ),
                )
            }
            McapError::UnexpectedEof
            | McapError::UnexpectedEoc
            | McapError::RecordTooLarge { .. } => RecordError::Truncated {
                path,
                reason: "the file ends in the middle of a record".into(),
                recoverable_events: self.events,
                file_bytes: self.file_bytes,
            },
            McapError::BadChunkCrc { saved, calculated } => RecordError::ChecksumMismatch {
                path,
                what: format!("a chunk after event {}", self.events),
                stored: saved,
                computed: calculated,
            },
            McapError::BadDataCrc { saved, calculated } => RecordError::ChecksumMismatch {
                path,
                what: "the data section".into(),
                stored: saved,
                computed: calculated,
            },
            McapError::BadSummaryCrc { saved, calculated } => RecordError::ChecksumMismatch {
                path,
                what: "the summary section".into(),
                stored: saved,
                computed: calculated,
            },
            other => RecordError::malformed(&self.path, other.to_string()),
        }
    }

    /// Calls `f` with the next header, metadata or message record; `None` at the end of the file.
    pub fn next_with<R>(
        &mut self,
        f: &mut impl FnMut(Raw<'_>) -> Result<R, RecordError>,
    ) -> Option<Result<R, RecordError>> {
        if self.done {
            return None;
        }
        loop {
            let event = match self.reader.next_event() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    self.done = true;
                    // the reader is borrowed by `e` only through its value
                    let e = self.convert(e);
                    return Some(Err(e));
                }
                Some(Ok(event)) => event,
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    // the bytes the file can still give: a corrupt record length must not make
                    // the reader allocate (and zero) a buffer for data that is not there
                    let left = self.file_bytes.saturating_sub(self.read_bytes).max(1);
                    let buf = self
                        .reader
                        .insert(need.min(usize::try_from(left).unwrap_or(need)));
                    let read = loop {
                        match self.file.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => {
                                self.done = true;
                                return Some(Err(RecordError::io(&self.path, e)));
                            }
                        }
                    };
                    self.read_bytes += read as u64;
                    self.reader.notify_read(read);
                }
                LinearReadEvent::Record { opcode, data } => match opcode {
                    op::MESSAGE => {
                        if data.len() < 22 {
                            self.done = true;
                            return Some(Err(RecordError::malformed(
                                &self.path,
                                "message record shorter than its header",
                            )));
                        }
                        let channel = u16::from_le_bytes([data[0], data[1]]);
                        let topic = self.topics.get(&channel).copied();
                        let payload = &data[22..];
                        if topic == Some(Topic::Collisions) {
                            if let Ok((_, n)) = CollisionBatch::peek(payload) {
                                self.events += n;
                            }
                        }
                        return Some(f(Raw::Message {
                            topic,
                            data: payload,
                        }));
                    }
                    op::CHANNEL | op::HEADER | op::METADATA => {
                        let record = match mcap::parse_record(opcode, data) {
                            Ok(r) => r,
                            Err(e) => {
                                self.done = true;
                                let e = RecordError::malformed(&self.path, e.to_string());
                                return Some(Err(e));
                            }
                        };
                        match record {
                            Record::Channel(c) => {
                                if let Some(t) = Topic::from_name(&c.topic) {
                                    self.topics.insert(c.id, t);
                                }
                            }
                            Record::Header(h) => {
                                return Some(f(Raw::Header { profile: h.profile }))
                            }
                            Record::Metadata(m) => return Some(f(Raw::Metadata(m))),
                            _ => {}
                        }
                    }
                    _ => {}
                },
            }
        }
    }
}

/// A decoded message of a recording.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A full state.
    Snapshot(RecordedSnapshot),
    /// A batch of collision events.
    Batch(CollisionBatch),
    /// A periodic measurement.
    Measurement(Measurement),
    /// The run end message.
    RunEnd(RunEnd),
}

/// Which topics an [`Items`] stream decodes (the others are skipped without decoding).
#[derive(Debug, Clone, Copy)]
pub struct Select {
    /// Decode snapshots.
    pub snapshots: bool,
    /// Decode collision batches.
    pub batches: bool,
    /// Decode measurements.
    pub measurements: bool,
    /// Decode the run end message.
    pub run_end: bool,
}

impl Select {
    /// Every topic.
    pub const ALL: Select = Select {
        snapshots: true,
        batches: true,
        measurements: true,
        run_end: true,
    };
}

/// Streaming iterator over the decoded messages of a recording, in file order (= simulation order).
/// Chunks are decompressed on two worker threads.
pub struct Items {
    stream: ParallelStream,
    select: Select,
    path: PathBuf,
    /// Time of the last snapshot read (decoded or not).
    pub(crate) last_snapshot_time: Option<f64>,
}

impl Items {
    /// Collision events handed out so far.
    pub fn events_read(&self) -> u64 {
        self.stream.events
    }

    /// Changes which topics are decoded from the next message on.
    pub(crate) fn select(&mut self, select: Select) {
        self.select = select;
    }
}

impl Iterator for Items {
    type Item = Result<Item, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        let select = self.select;
        let path = self.path.clone();
        let bad = |what: &str, e: String| RecordError::malformed(&path, format!("{what}: {e}"));
        loop {
            let r = self.stream.next_with(&mut |raw| {
                let data = raw.data;
                Ok(match raw.topic {
                    Topic::Collisions => {
                        if select.batches {
                            let b = CollisionBatch::decode(data)
                                .map_err(|e| bad("collision batch", e))?;
                            let n = b.len() as u64;
                            (Some(Item::Batch(b)), n, None)
                        } else {
                            let (_, n) = CollisionBatch::peek(data)
                                .map_err(|e| bad("collision batch", e))?;
                            (None, n, None)
                        }
                    }
                    Topic::Snapshot if select.snapshots => (
                        Some(Item::Snapshot(
                            RecordedSnapshot::decode(data).map_err(|e| bad("snapshot", e))?,
                        )),
                        0,
                        None,
                    ),
                    // not decoded, but its time is noted (FORMAT.md §5.1: the first field, after
                    // the 4-byte CDR header): a stream checks the last one against the run end
                    Topic::Snapshot => {
                        let time = data
                            .get(4..12)
                            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")));
                        (None, 0, time)
                    }
                    Topic::Measurement if select.measurements => (
                        Some(Item::Measurement(
                            serde_json::from_slice(data)
                                .map_err(|e| bad("measurement", e.to_string()))?,
                        )),
                        0,
                        None,
                    ),
                    Topic::RunEnd if select.run_end => (
                        Some(Item::RunEnd(
                            serde_json::from_slice(data)
                                .map_err(|e| bad("run end", e.to_string()))?,
                        )),
                        0,
                        None,
                    ),
                    _ => (None, 0, None),
                })
            })?;
            match r {
                Ok((item, events, snapshot_time)) => {
                    if let Some(Item::Snapshot(s)) = &item {
                        self.last_snapshot_time = Some(s.snapshot.time);
                    }
                    if snapshot_time.is_some() {
                        self.last_snapshot_time = snapshot_time;
                    }
                    self.stream.events += events;
                    if let Some(item) = item {
                        return Some(Ok(item));
                    }
                }
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

/// An opened, complete recording.
#[derive(Debug, Clone)]
pub struct Recording {
    path: PathBuf,
    file_bytes: u64,
    description: RunDescription,
    description_json: String,
    end: RunEnd,
    chunks: u32,
    message_counts: HashMap<String, u64>,
    description_mismatch: Option<String>,
}

/// Reads the start of a file up to the run description: checks the magic, the profile and the
/// format version. Returns the description as stored (parsed by the caller, which may prefer the
/// run message of chunk 1) and the stream positioned after it.
pub(crate) fn read_start(path: &Path) -> Result<(String, RawStream), RecordError> {
    let mut file = File::open(path).map_err(|e| RecordError::io(path, e))?;
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < 8 {
        match file.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) => return Err(RecordError::io(path, e)),
        }
    }
    if got < 8 || magic != mcap::MAGIC {
        return Err(RecordError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut stream = RawStream::open(path)?;
    let not_helfand = |reason: String| RecordError::NotHelfand {
        path: path.to_path_buf(),
        reason,
    };
    // the header record comes first
    match stream.next_with(&mut |raw| {
        Ok(match raw {
            Raw::Header { profile } => Some(profile),
            _ => None,
        })
    }) {
        Some(Ok(Some(profile))) if profile == PROFILE => {}
        Some(Ok(Some(profile))) => return Err(not_helfand(format!("its profile is '{profile}'"))),
        Some(Ok(None)) => return Err(not_helfand("it has no header record".into())),
        Some(Err(e)) => return Err(e),
        None => return Err(not_helfand("it is empty".into())),
    }
    // then the run description metadata, before any message
    let json = match stream.next_with(&mut |raw| {
        Ok(match raw {
            Raw::Metadata(m) if m.name == METADATA_RUN => m.metadata.get("json").cloned(),
            _ => None,
        })
    }) {
        Some(Ok(Some(json))) => json,
        Some(Ok(None)) | None => {
            return Err(not_helfand(format!(
                "no '{METADATA_RUN}' metadata record before the first message"
            )))
        }
        Some(Err(RecordError::Truncated { .. })) if !stream.complete => {
            return Err(RecordError::Truncated {
                path: path.to_path_buf(),
                reason: "the file ends before the run description".into(),
                recoverable_events: 0,
                file_bytes: stream.file_bytes,
            })
        }
        Some(Err(e)) => return Err(e),
    };
    Ok((json, stream))
}

pub(crate) fn parse_description(path: &Path, json: &str) -> Result<RunDescription, RecordError> {
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| RecordError::malformed(path, format!("run description: {e}")))?;
    if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT_NAME) {
        return Err(RecordError::NotHelfand {
            path: path.to_path_buf(),
            reason: format!("its run description has no \"format\": \"{FORMAT_NAME}\""),
        });
    }
    let version = value
        .get("format_version")
        .and_then(|v| v.as_u64())
        .ok_or_else(|| RecordError::malformed(path, "run description has no format_version"))?;
    if version > FORMAT_VERSION as u64 || version == 0 {
        return Err(RecordError::UnsupportedVersion {
            path: path.to_path_buf(),
            found: version.min(u32::MAX as u64) as u32,
            supported: FORMAT_VERSION,
        });
    }
    let d: RunDescription = serde_json::from_value(value)
        .map_err(|e| RecordError::malformed(path, format!("run description: {e}")))?;
    // nu, N and the box are written together (nu = N pi sigma^2 / (4 L_x L_y)); a change to one
    // would make every Enskog-normalised result wrong
    let [lx, ly] = d.box_size;
    let nu_of_box = d.n as f64 * std::f64::consts::PI / (4.0 * lx * ly);
    // written so that NaN anywhere is inconsistent
    let consistent = lx > 0.0 && ly > 0.0 && (d.nu / nu_of_box - 1.0).abs() <= 1e-9;
    if !consistent {
        return Err(RecordError::malformed(
            path,
            format!(
                "run description: nu = {} does not match N = {} disks in its box {lx} x {ly} (nu = {nu_of_box})",
                d.nu, d.n
            ),
        ));
    }
    Ok(d)
}

/// The payload of the first message, when it is the run description (FORMAT.md: the first
/// message of chunk 1, CRC-checked with its chunk). `None` when the file cannot be read that far
/// or does not start that way: the comparison is then skipped and streaming reports any damage.
fn first_run_message(stream: &mut RawStream) -> Option<String> {
    let message = stream.next_with(&mut |raw| {
        Ok(match raw {
            Raw::Message {
                topic: Some(Topic::Run),
                data,
                ..
            } => Some(String::from_utf8_lossy(data).into_owned()),
            _ => None,
        })
    });
    message?.ok().flatten()
}

/// The metadata copy of the run description differs from the message copy: use the message
/// (CRC-protected) when it parses and say which fields differ.
fn prefer_run_message(
    path: &Path,
    metadata: RunDescription,
    metadata_json: String,
    message_json: String,
) -> (RunDescription, String, Option<String>) {
    let fields = |json: &str| match serde_json::from_str::<serde_json::Value>(json) {
        Ok(serde_json::Value::Object(map)) => map,
        _ => serde_json::Map::new(),
    };
    let (meta_fields, message_fields) = (fields(&metadata_json), fields(&message_json));
    let mut differing: Vec<String> = message_fields
        .iter()
        .filter(|(k, v)| meta_fields.get(*k) != Some(*v))
        .map(|(k, v)| match meta_fields.get(k) {
            Some(m) => format!("{k} = {m} in the metadata, {v} in the message"),
            None => format!("{k} missing from the metadata"),
        })
        .collect();
    differing.extend(
        meta_fields
            .keys()
            .filter(|k| !message_fields.contains_key(*k))
            .map(|k| format!("{k} only in the metadata")),
    );
    if differing.is_empty() {
        differing.push("the texts differ".into());
    }
    let differing = differing.join("; ");
    match parse_description(path, &message_json) {
        Ok(message) => (
            message,
            message_json,
            Some(format!(
                "the '{METADATA_RUN}' metadata differs from the run message in chunk 1 ({differing}); using the message (CRC-checked)"
            )),
        ),
        Err(e) => (
            metadata,
            metadata_json,
            Some(format!(
                "the '{METADATA_RUN}' metadata differs from the run message in chunk 1 ({differing}), which is unreadable ({e}); using the metadata"
            )),
        ),
    }
}

fn read_exact_at(
    file: &mut File,
    path: &Path,
    offset: u64,
    len: u64,
) -> Result<Vec<u8>, RecordError> {
    let mut buf = vec![0u8; len as usize];
    file.seek(SeekFrom::Start(offset))
        .and_then(|_| file.read_exact(&mut buf))
        .map_err(|e| RecordError::io(path, e))?;
    Ok(buf)
}

impl Recording {
    /// Opens a complete recording. A file without its footer gives [`RecordError::Truncated`]
    /// (after counting the complete events in it); a corrupt summary gives
    /// [`RecordError::ChecksumMismatch`]. Chunk checksums are checked while streaming.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, RecordError> {
        let path = path.as_ref();
        let (metadata_json, mut stream) = read_start(path)?;
        let metadata = parse_description(path, &metadata_json);
        let mut file = File::open(path).map_err(|e| RecordError::io(path, e))?;
        let file_bytes = file.metadata().map_err(|e| RecordError::io(path, e))?.len();
        let truncated = |stream: &mut RawStream, reason: &str| -> RecordError {
            // count every complete event: stream to the first error
            while let Some(Ok(())) = stream.next_with(&mut |_| Ok(())) {}
            RecordError::Truncated {
                path: path.to_path_buf(),
                reason: reason.to_string(),
                recoverable_events: stream.events,
                file_bytes,
            }
        };
        if file_bytes < 8 + FOOTER_AND_MAGIC {
            return Err(truncated(&mut stream, "no footer"));
        }
        let tail = read_exact_at(
            &mut file,
            path,
            file_bytes - FOOTER_AND_MAGIC,
            FOOTER_AND_MAGIC,
        )?;
        if tail[29..] != *mcap::MAGIC
            || tail[0] != op::FOOTER
            || u64::from_le_bytes(tail[1..9].try_into().expect("8")) != 20
        {
            return Err(truncated(&mut stream, "no footer"));
        }
        let summary_start = u64::from_le_bytes(tail[9..17].try_into().expect("8"));
        let summary_crc = u32::from_le_bytes(tail[25..29].try_into().expect("4"));
        let footer_start = file_bytes - FOOTER_AND_MAGIC;
        if summary_start == 0 || summary_start > footer_start {
            return Err(RecordError::malformed(
                path,
                "the footer points to no summary section",
            ));
        }
        // summary section + footer record (so the record reader ends cleanly at the footer)
        let summary = read_exact_at(
            &mut file,
            path,
            summary_start,
            file_bytes - 8 - summary_start,
        )?;
        // 0 ("not computed" in MCAP) is checked too: helfand always writes the CRC
        {
            let computed = crc32fast::hash(&summary[..summary.len() - 4]);
            if computed != summary_crc {
                return Err(RecordError::ChecksumMismatch {
                    path: path.to_path_buf(),
                    what: "the summary section".into(),
                    stored: summary_crc,
                    computed,
                });
            }
        }
        let mut topics: HashMap<u16, String> = HashMap::new();
        let mut counts = None;
        let mut chunks = 0;
        let mut end_index = None;
        for record in mcap::read::LinearReader::sans_magic(&summary) {
            match record.map_err(|e| RecordError::malformed(path, format!("summary: {e}")))? {
                Record::Channel(c) => {
                    topics.insert(c.id, c.topic);
                }
                Record::Statistics(s) => {
                    chunks = s.chunk_count;
                    counts = Some(s.channel_message_counts);
                }
                Record::MetadataIndex(m) if m.name == METADATA_RUN_END => end_index = Some(m),
                Record::Footer(_) => break,
                _ => {}
            }
        }
        let end_index = end_index.ok_or_else(|| {
            RecordError::malformed(
                path,
                format!("no '{METADATA_RUN_END}' metadata in the summary"),
            )
        })?;
        let record = read_exact_at(&mut file, path, end_index.offset, end_index.length)?;
        if record.len() < 9 || record[0] != op::METADATA {
            return Err(RecordError::malformed(
                path,
                "run end metadata index points elsewhere",
            ));
        }
        let end_json = match mcap::parse_record(op::METADATA, &record[9..]) {
            Ok(Record::Metadata(m)) => m.metadata.get("json").cloned(),
            _ => None,
        }
        .ok_or_else(|| RecordError::malformed(path, "unreadable run end metadata"))?;
        let end: RunEnd = serde_json::from_str(&end_json)
            .map_err(|e| RecordError::malformed(path, format!("run end: {e}")))?;
        let message_counts = counts
            .unwrap_or_default()
            .into_iter()
            .filter_map(|(id, n)| topics.get(&id).map(|t| (t.clone(), n)))
            .collect();
        let (description, description_json, description_mismatch) =
            match (metadata, first_run_message(&mut stream)) {
                (Ok(d), Some(message)) if message != metadata_json => {
                    prefer_run_message(path, d, metadata_json, message)
                }
                (Ok(d), _) => (d, metadata_json, None),
                // the metadata copy is unusable (not CRC-protected): the message may be fine
                (Err(e), Some(message)) => match parse_description(path, &message) {
                    Ok(d) => {
                        // name the differing fields as for a usable copy, then why it is not
                        let (d, json, note) = prefer_run_message(path, d, metadata_json, message);
                        let note =
                            note.map(|n| format!("{n}; the metadata copy is unusable ({e})"));
                        (d, json, note)
                    }
                    Err(_) => return Err(e),
                },
                (Err(e), None) => return Err(e),
            };
        Ok(Recording {
            path: path.to_path_buf(),
            file_bytes,
            description,
            description_json,
            end,
            chunks,
            message_counts,
            description_mismatch,
        })
    }

    /// The file, as it was opened.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// Length of the file, bytes.
    pub fn file_bytes(&self) -> u64 {
        self.file_bytes
    }
    /// The run description (the CRC-checked message's copy when it and the metadata differ).
    pub fn description(&self) -> &RunDescription {
        &self.description
    }
    /// The run description exactly as stored (the run message's copy when the two differ).
    pub fn description_json(&self) -> &str {
        &self.description_json
    }
    /// How the `helfand.run` metadata record differs from the run-description message in chunk 1,
    /// if it does. The metadata is outside every chunk and not CRC-protected, the message is, so
    /// [`description`](Self::description) is the message's copy then; `info` warns and `verify`
    /// fails on a mismatch.
    pub fn description_mismatch(&self) -> Option<&str> {
        self.description_mismatch.as_deref()
    }
    /// The run end: why the recording ended and what it holds.
    pub fn end(&self) -> &RunEnd {
        &self.end
    }
    /// Collision events in the file.
    pub fn events(&self) -> u64 {
        self.end.events
    }
    /// MCAP chunks in the file.
    pub fn chunks(&self) -> u32 {
        self.chunks
    }
    /// Messages on a topic, from the summary statistics.
    pub fn message_count(&self, topic: &str) -> u64 {
        self.message_counts.get(topic).copied().unwrap_or(0)
    }
    /// File bytes per collision event (the whole file over its events; at least one event counted).
    pub fn bytes_per_collision(&self) -> f64 {
        self.file_bytes as f64 / self.end.events.max(1) as f64
    }

    /// The decoded messages of the chosen topics, streamed in file order.
    pub fn items(&self, select: Select) -> Result<Items, RecordError> {
        Ok(Items {
            stream: ParallelStream::open(&self.path),
            select,
            path: self.path.clone(),
            last_snapshot_time: None,
        })
    }

    /// Every collision batch, streamed.
    pub fn batches(
        &self,
    ) -> Result<impl Iterator<Item = Result<CollisionBatch, RecordError>>, RecordError> {
        let items = self.items(Select {
            snapshots: false,
            batches: true,
            measurements: false,
            run_end: false,
        })?;
        Ok(items.filter_map(|r| match r {
            Ok(Item::Batch(b)) => Some(Ok(b)),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        }))
    }

    /// Every snapshot, streamed.
    pub fn snapshots(
        &self,
    ) -> Result<impl Iterator<Item = Result<RecordedSnapshot, RecordError>>, RecordError> {
        let items = self.items(Select {
            snapshots: true,
            batches: false,
            measurements: false,
            run_end: false,
        })?;
        Ok(items.filter_map(|r| match r {
            Ok(Item::Snapshot(s)) => Some(Ok(s)),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        }))
    }

    /// Where a continuation of this recording starts: its last snapshot and the engine
    /// checkpoint written right after it (`None` for a run that did not end normally, a file
    /// recovered past a gap, or one written before checkpoints existed). Reads the whole file
    /// (snapshots and checkpoint are decoded, batches skipped).
    pub fn end_state(&self) -> Result<EndState, RecordError> {
        let mut stream = ParallelStream::open(&self.path);
        let path = self.path.clone();
        let mut end = EndState::default();
        while let Some(r) = stream.next_with(&mut |raw| {
            let bad = |what: &str, e: String| RecordError::malformed(&path, format!("{what}: {e}"));
            match raw.topic {
                Topic::Snapshot => Ok(Some(Item::Snapshot(
                    RecordedSnapshot::decode(raw.data).map_err(|e| bad("snapshot", e))?,
                ))),
                Topic::Checkpoint => {
                    let c = crate::format::decode_checkpoint(raw.data)
                        .map_err(|e| bad("engine checkpoint", e))?;
                    end.checkpoint = Some(c);
                    Ok(None)
                }
                _ => Ok(None),
            }
        }) {
            if let Some(Item::Snapshot(s)) = r? {
                // a checkpoint belongs to the snapshot right before it
                end.checkpoint = None;
                if end.first_snapshot.is_none() {
                    end.first_snapshot = Some(s.clone());
                }
                end.last_snapshot = Some(s);
            }
        }
        Ok(end)
    }
}

/// The last state of a recording ([`Recording::end_state`]).
#[derive(Debug, Clone, Default)]
pub struct EndState {
    /// The file's first snapshot: the conserved totals the end must still have.
    pub first_snapshot: Option<RecordedSnapshot>,
    /// The file's last snapshot: the state the run ended in (or a recovered file's last intact
    /// one).
    pub last_snapshot: Option<RecordedSnapshot>,
    /// The engine checkpoint after the end snapshot, if the run wrote one (for an exact resume).
    pub checkpoint: Option<helfand_engine::Checkpoint>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The run description of a small square start, as the recorder writes it.
    fn description_json() -> String {
        let config = helfand_engine::SystemConfig {
            n: 64,
            nu: 0.5,
            lattice: helfand_engine::Lattice::Square,
            seed: 7,
            cells: None,
        };
        let plan = helfand_engine::RunPlan {
            equilibrate_collisions: 0,
            measure: helfand_engine::Measure::Collisions(100),
            sample_dt: None,
        };
        let l = (64.0 * std::f64::consts::PI / (4.0 * 0.5)).sqrt();
        let d = crate::describe(&config, &plan, [l, l], &crate::RecordOptions::default());
        serde_json::to_string(&d).unwrap()
    }

    #[test]
    fn the_lattice_is_stored_by_name_and_read_back() {
        let json = description_json();
        // the bytes a String field wrote before the field became the engine's Lattice
        assert!(json.contains(r#""lattice":"square""#), "{json}");
        let d = parse_description(Path::new("r.mcap"), &json).unwrap();
        assert_eq!(d.lattice, helfand_engine::Lattice::Square);
        let triangular = json.replace(r#""lattice":"square""#, r#""lattice":"triangular""#);
        let d = parse_description(Path::new("r.mcap"), &triangular).unwrap();
        assert_eq!(d.lattice, helfand_engine::Lattice::Triangular);
    }

    #[test]
    fn an_unknown_lattice_is_a_one_line_error() {
        let json = description_json().replace(r#""lattice":"square""#, r#""lattice":"hexagonal""#);
        match parse_description(Path::new("r.mcap"), &json) {
            Err(e @ RecordError::Malformed { .. }) => {
                let text = e.to_string();
                assert!(!text.contains('\n'), "{text}");
                assert!(
                    text.contains("r.mcap") && text.contains("hexagonal"),
                    "{text}"
                );
                assert!(
                    text.contains("square") && text.contains("triangular"),
                    "{text}"
                );
            }
            other => panic!("expected Malformed, got {other:?}"),
        }
    }
}
