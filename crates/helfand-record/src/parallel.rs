//! Streaming a recording with the chunks decompressed on worker threads: one thread reads the
//! file's records (the mcap crate's linear reader, chunks left compressed), two workers decompress
//! and CRC-check chunks, and the consumer walks the records inside each chunk in file order.
//! Memory stays bounded by the few chunks in flight.

use crate::error::RecordError;
use crate::format::Topic;
use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Mutex};

const WORKERS: usize = 2;
/// Largest uncompressed chunk accepted (the reader's record length limit too): chunks are ~1 MiB,
/// a snapshot of 10⁷ disks 400 MB.
const MAX_CHUNK_BYTES: u64 = 1 << 31;

struct Job {
    /// Position of the chunk in the file, from 0 (messages count from 1, as `recover` does).
    seq: u64,
    uncompressed_size: u64,
    crc: u32,
    compression: String,
    data: Vec<u8>,
}

/// What the producer or a worker says about position `seq` of the stream.
enum Done {
    /// The records of one chunk, uncompressed.
    Chunk(Vec<u8>),
    /// The file ended cleanly.
    End,
    /// Reading stopped here; the consumer adds how many events it handed out.
    Truncated,
    Failed(RecordError),
}

fn le_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
}
fn le_u32(b: &[u8]) -> u32 {
    u32::from_le_bytes(b[..4].try_into().expect("4 bytes"))
}

/// Parses a chunk record body: (uncompressed size, crc, compression, compressed records).
fn chunk_parts(body: &[u8]) -> Option<(u64, u32, &str, &[u8])> {
    let uncompressed_size = le_u64(body.get(16..24)?);
    let crc = le_u32(body.get(24..28)?);
    let name_len = le_u32(body.get(28..32)?) as usize;
    let name = std::str::from_utf8(body.get(32..32 + name_len)?).ok()?;
    let at = 32 + name_len;
    let len = le_u64(body.get(at..at + 8)?) as usize;
    let records = body.get(at + 8..at + 8 + len)?;
    Some((uncompressed_size, crc, name, records))
}

fn producer(path: PathBuf, jobs: SyncSender<Job>, done: SyncSender<(u64, Done)>) {
    let mut seq = 0u64;
    let finish = |seq: u64, d: Done| {
        let _ = done.send((seq, d));
    };
    let mut file = match File::open(&path) {
        Ok(f) => f,
        Err(e) => return finish(seq, Done::Failed(RecordError::io(&path, e))),
    };
    // no record is longer than the file: a corrupt length field must not make the reader
    // allocate up to the 2 GiB limit before it meets the end (the fuzzer: 1.9 GB for 32 kB)
    let file_bytes = file.metadata().map_or(1 << 31, |m| m.len());
    let options = LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_validate_data_section_crc(true)
        .with_record_length_limit(file_bytes.min(1 << 31) as usize);
    let mut reader = LinearReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let buf = reader.insert(need.max(1 << 16));
                let n = loop {
                    match file.read(buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        Err(e) => return finish(seq, Done::Failed(RecordError::io(&path, e))),
                    }
                };
                reader.notify_read(n);
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                if opcode != op::CHUNK {
                    continue;
                }
                let Some((uncompressed_size, crc, compression, records)) = chunk_parts(data) else {
                    return finish(
                        seq,
                        Done::Failed(RecordError::malformed(&path, "unreadable chunk header")),
                    );
                };
                let job = Job {
                    seq,
                    uncompressed_size,
                    crc,
                    compression: compression.to_string(),
                    data: records.to_vec(),
                };
                seq += 1;
                if jobs.send(job).is_err() {
                    return; // the consumer went away
                }
            }
            // (the length limit is the file's size: a longer record reaches past its end)
            Err(McapError::UnexpectedEof)
            | Err(McapError::UnexpectedEoc)
            | Err(McapError::RecordTooLarge { .. }) => return finish(seq, Done::Truncated),
            Err(McapError::BadDataCrc { saved, calculated }) => {
                return finish(
                    seq,
                    Done::Failed(RecordError::ChecksumMismatch {
                        path: path.clone(),
                        what: "the data section".into(),
                        stored: saved,
                        computed: calculated,
                    }),
                )
            }
            Err(e) => {
                return finish(
                    seq,
                    Done::Failed(RecordError::malformed(&path, e.to_string())),
                )
            }
        }
    }
    finish(seq, Done::End)
}

fn worker(path: PathBuf, jobs: Arc<Mutex<Receiver<Job>>>, done: SyncSender<(u64, Done)>) {
    let mut decompressor = match zstd::bulk::Decompressor::new() {
        Ok(d) => d,
        Err(e) => {
            let _ = done.send((0, Done::Failed(RecordError::io(&path, e))));
            return;
        }
    };
    loop {
        let job = match jobs.lock().map(|r| r.recv()) {
            Ok(Ok(job)) => job,
            _ => return,
        };
        let result = decode(&path, &mut decompressor, &job);
        if done.send((job.seq, result)).is_err() {
            return;
        }
    }
}

fn decode(path: &Path, z: &mut zstd::bulk::Decompressor<'_>, job: &Job) -> Done {
    let records = match job.compression.as_str() {
        "" => job.data.clone(),
        // the size field is not CRC-protected: a corrupt one must not allocate exabytes
        "zstd" if job.uncompressed_size > MAX_CHUNK_BYTES => {
            return Done::Failed(RecordError::malformed(
                path,
                format!(
                    "chunk {} claims an uncompressed size of {} bytes, more than {MAX_CHUNK_BYTES} (a corrupt header)",
                    job.seq + 1, job.uncompressed_size
                ),
            ))
        }
        "zstd" => {
            let mut out = Vec::with_capacity(job.uncompressed_size as usize);
            if let Err(e) = z.decompress_to_buffer(&job.data, &mut out) {
                return Done::Failed(RecordError::malformed(
                    path,
                    format!("chunk {} does not decompress: {e}", job.seq + 1),
                ));
            }
            out
        }
        other => {
            return Done::Failed(RecordError::malformed(
                path,
                format!(
                    "chunk {} uses compression '{other}': helfand writes and reads zstd chunks only ('{other}' is not a helfand compression); rewrite the file with zstd chunks, e.g. with the mcap CLI",
                    job.seq + 1
                ),
            ))
        }
    };
    if records.len() as u64 != job.uncompressed_size {
        return Done::Failed(RecordError::malformed(
            path,
            format!("chunk {} has the wrong uncompressed size", job.seq + 1),
        ));
    }
    // MCAP lets a writer store CRC 0 for "not computed"; helfand's writer always computes it,
    // so 0 is checked like any value (a zeroed field must not switch the check off)
    {
        let computed = crc32fast::hash(&records);
        if computed != job.crc {
            return Done::Failed(RecordError::ChecksumMismatch {
                path: path.to_path_buf(),
                what: format!("chunk {}", job.seq + 1),
                stored: job.crc,
                computed,
            });
        }
    }
    Done::Chunk(records)
}

/// A message inside a chunk, handed to the consumer's callback.
pub(crate) struct RawMessage<'a> {
    pub topic: Topic,
    pub data: &'a [u8],
}

/// The consumer side: messages of known topics in file order.
pub(crate) struct ParallelStream {
    path: PathBuf,
    done: Receiver<(u64, Done)>,
    pending: BTreeMap<u64, Done>,
    next_seq: u64,
    current: Vec<u8>,
    pos: usize,
    topics: HashMap<u16, Topic>,
    finished: bool,
    /// Collision events in the messages handed out so far (set by the caller).
    pub events: u64,
}

impl ParallelStream {
    pub fn open(path: &Path) -> Self {
        let (jobs_tx, jobs_rx) = mpsc::sync_channel(WORKERS);
        let (done_tx, done_rx) = mpsc::sync_channel(2 * WORKERS);
        let jobs_rx = Arc::new(Mutex::new(jobs_rx));
        for _ in 0..WORKERS {
            let (p, j, d) = (path.to_path_buf(), jobs_rx.clone(), done_tx.clone());
            std::thread::spawn(move || worker(p, j, d));
        }
        let p = path.to_path_buf();
        std::thread::spawn(move || producer(p, jobs_tx, done_tx));
        ParallelStream {
            path: path.to_path_buf(),
            done: done_rx,
            pending: BTreeMap::new(),
            next_seq: 0,
            current: Vec::new(),
            pos: 0,
            topics: HashMap::new(),
            finished: false,
            events: 0,
        }
    }

    fn next_chunk(&mut self) -> Result<bool, RecordError> {
        loop {
            if let Some(d) = self.pending.remove(&self.next_seq) {
                self.next_seq += 1;
                return match d {
                    Done::Chunk(records) => {
                        self.current = records;
                        self.pos = 0;
                        Ok(true)
                    }
                    Done::End => Ok(false),
                    // only complete files (footer read at open) are streamed this way, so a
                    // record reaching past the end is a corrupt length field, not a cut
                    Done::Truncated => Err(RecordError::malformed(
                        &self.path,
                        format!(
                            "{} after event {}; `helfand recover` saves the intact chunks",
                            crate::reader::CORRUPT_LENGTH,
                            self.events
                        ),
                    )),
                    Done::Failed(e) => Err(e),
                };
            }
            match self.done.recv() {
                Ok((seq, d)) => {
                    self.pending.insert(seq, d);
                }
                Err(_) => {
                    return Err(RecordError::malformed(
                        &self.path,
                        "the reading threads stopped unexpectedly",
                    ))
                }
            }
        }
    }

    /// Calls `f` with the next message of a known topic; `None` at the end.
    pub fn next_with<R>(
        &mut self,
        f: &mut impl FnMut(RawMessage<'_>) -> Result<R, RecordError>,
    ) -> Option<Result<R, RecordError>> {
        if self.finished {
            return None;
        }
        loop {
            if self.pos >= self.current.len() {
                match self.next_chunk() {
                    Ok(true) => continue,
                    Ok(false) => {
                        self.finished = true;
                        return None;
                    }
                    Err(e) => {
                        self.finished = true;
                        return Some(Err(e));
                    }
                }
            }
            let buf = &self.current[self.pos..];
            let bad = |what: &str| RecordError::malformed(&self.path, what.to_string());
            if buf.len() < 9 {
                self.finished = true;
                return Some(Err(bad("chunk ends inside a record header")));
            }
            let opcode = buf[0];
            let len = le_u64(&buf[1..9]) as usize;
            let Some(body) = buf.get(9..9 + len) else {
                self.finished = true;
                return Some(Err(bad("chunk ends inside a record")));
            };
            self.pos += 9 + len;
            match opcode {
                op::CHANNEL if body.len() >= 8 => {
                    let id = u16::from_le_bytes([body[0], body[1]]);
                    let n = le_u32(&body[4..8]) as usize;
                    if let Some(topic) = body
                        .get(8..8 + n)
                        .and_then(|t| std::str::from_utf8(t).ok())
                        .and_then(Topic::from_name)
                    {
                        self.topics.insert(id, topic);
                    }
                }
                op::MESSAGE if body.len() >= 22 => {
                    let id = u16::from_le_bytes([body[0], body[1]]);
                    if let Some(&topic) = self.topics.get(&id) {
                        return Some(f(RawMessage {
                            topic,
                            data: &body[22..],
                        }));
                    }
                }
                _ => {}
            }
        }
    }
}
