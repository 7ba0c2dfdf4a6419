//! Reading a damaged file record by record without stopping at the first bad one (what `recover`
//! needs): every chunk is decompressed and CRC-checked on its own, a damaged chunk is skipped,
//! and when the record framing itself is broken (a corrupt length field, a cut in the middle) the
//! scan resynchronises at the next byte offset where an intact chunk starts.
//!
//! MCAP records are `opcode u8, length u64 LE, body`; a chunk body is `message_start_time u64,
//! message_end_time u64, uncompressed_size u64, uncompressed_crc u32, compression (u32 length +
//! text), records_length u64, records`. A chunk found by resynchronisation is only accepted when
//! its compression is `zstd` (or none), its lengths agree, it decompresses to its stated size and
//! its CRC matches: a false match inside compressed data is then practically impossible.

use crate::error::RecordError;
use mcap::records::{op, Metadata, Record};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Largest record the scanner reads into memory (the writer's chunks are ~1 MiB; a snapshot of
/// 10⁷ disks is 400 MB).
const MAX_RECORD: u64 = 1 << 31;
/// Bytes read at a time while searching for the next chunk.
const WINDOW: usize = 1 << 20;

/// One piece of a scanned file, in file order.
pub(crate) enum Piece {
    Header {
        profile: String,
    },
    Metadata(Metadata),
    /// The records of an intact chunk, uncompressed and CRC-checked.
    Chunk(Vec<u8>),
    /// Bytes `start..end` of the file hold no intact record of interest.
    Damaged {
        start: u64,
        end: u64,
        reason: String,
    },
}

pub(crate) struct Scanner {
    path: PathBuf,
    file: File,
    len: u64,
    pos: u64,
    /// End of the last intact chunk (or of the magic): the last offset known to be a record
    /// boundary. The lengths of other records are not CRC-protected, so after damage the search
    /// for the next chunk starts here, not where the damage showed (a corrupt but plausible
    /// header length would otherwise make the scan jump over chunk 1).
    trusted: u64,
    done: bool,
    decompressor: zstd::bulk::Decompressor<'static>,
}

fn le_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
}
fn le_u32(b: &[u8]) -> u32 {
    u32::from_le_bytes(b[..4].try_into().expect("4 bytes"))
}

/// Header fields of a chunk body: (uncompressed size, crc, compression, offset and length of
/// the records in the body), if the body is long enough to hold them.
fn chunk_header(body: &[u8]) -> Option<(u64, u32, &[u8], usize, u64)> {
    let uncompressed_size = le_u64(body.get(16..24)?);
    let crc = le_u32(body.get(24..28)?);
    let name_len = le_u32(body.get(28..32)?) as usize;
    let name = body.get(32..32usize.checked_add(name_len)?)?;
    let at = 32 + name_len;
    let records_len = le_u64(body.get(at..at + 8)?);
    Some((uncompressed_size, crc, name, at + 8, records_len))
}

impl Scanner {
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let file = File::open(path).map_err(|e| RecordError::io(path, e))?;
        let len = file.metadata().map_err(|e| RecordError::io(path, e))?.len();
        let decompressor = zstd::bulk::Decompressor::new().map_err(|e| RecordError::io(path, e))?;
        Ok(Scanner {
            path: path.to_path_buf(),
            file,
            len,
            pos: 8,
            trusted: 8,
            done: false,
            decompressor,
        })
    }

    pub fn file_bytes(&self) -> u64 {
        self.len
    }

    fn read_at(&mut self, offset: u64, len: usize) -> Result<Vec<u8>, RecordError> {
        let mut buf = vec![0u8; len];
        self.file
            .seek(SeekFrom::Start(offset))
            .and_then(|_| self.file.read_exact(&mut buf))
            .map_err(|e| RecordError::io(&self.path, e))?;
        Ok(buf)
    }

    /// The uncompressed records of the chunk record at `at`, or why it is not an intact chunk.
    fn try_chunk(&mut self, at: u64) -> Result<Result<(Vec<u8>, u64), String>, RecordError> {
        if at + 9 > self.len {
            return Ok(Err("the file ends in the middle of a record".into()));
        }
        let head = self.read_at(at, 9)?;
        if head[0] != op::CHUNK {
            return Ok(Err(format!(
                "opcode {:#04x} where a chunk was expected",
                head[0]
            )));
        }
        let length = le_u64(&head[1..]);
        if length > self.len - at - 9 {
            return Ok(Err(format!(
                "record length {length} reaches past the end of the file ({} bytes)",
                self.len
            )));
        }
        if length > MAX_RECORD {
            return Ok(Err(format!("record length {length} is implausible")));
        }
        let body = self.read_at(at + 9, length as usize)?;
        let Some((size, crc, name, records_at, records_len)) = chunk_header(&body) else {
            return Ok(Err("unreadable chunk header".into()));
        };
        if records_at as u64 + records_len != length {
            return Ok(Err("the chunk's lengths disagree".into()));
        }
        if size > MAX_RECORD {
            return Ok(Err(format!("uncompressed size {size} is implausible")));
        }
        let records = &body[records_at..];
        let data = match name {
            b"zstd" => match self.decompressor.decompress(records, size as usize) {
                Ok(d) if d.len() as u64 == size => d,
                Ok(d) => {
                    return Ok(Err(format!(
                        "the chunk decompresses to {} bytes, not {size}",
                        d.len()
                    )))
                }
                Err(e) => return Ok(Err(format!("the chunk does not decompress ({e})"))),
            },
            b"" if records_len == size => records.to_vec(),
            // a well-formed chunk in MCAP's other compression: not damage, a file rewritten by
            // another tool, which `recover` must name instead of calling every chunk damaged
            b"lz4" => {
                return Err(RecordError::malformed(
                    &self.path,
                    format!(
                        "the chunk at byte {at} is lz4-compressed: helfand writes and reads zstd chunks only (lz4 is not a helfand compression); rewrite the file with zstd chunks, e.g. with the mcap CLI"
                    ),
                ))
            }
            other => {
                return Ok(Err(format!(
                    "unknown chunk compression '{}'",
                    String::from_utf8_lossy(other)
                )))
            }
        };
        // a stored 0 is checked too (parallel.rs: helfand always writes the CRC)
        if crc32fast::hash(&data) != crc {
            return Ok(Err("chunk checksum mismatch".into()));
        }
        Ok(Ok((data, 9 + length)))
    }

    /// The offset of the next intact chunk at or after `from`, if any.
    fn resync(&mut self, from: u64) -> Result<Option<u64>, RecordError> {
        let mut start = from;
        while start + 9 < self.len {
            let n = ((self.len - start) as usize).min(WINDOW + 64);
            let window = self.read_at(start, n)?;
            for k in 0..window.len().saturating_sub(9 + 36).min(WINDOW) {
                // cheap tests first: chunk opcode, a length inside the file, a 4-byte "zstd"
                // (or empty) compression name
                if window[k] != op::CHUNK {
                    continue;
                }
                let at = start + k as u64;
                let length = le_u64(&window[k + 1..]);
                if length > self.len - at - 9 || length < 40 {
                    continue;
                }
                let name_len = le_u32(&window[k + 9 + 28..]);
                // 3: "lz4", found to be reported as what it is (see try_chunk)
                if name_len != 4 && name_len != 3 && name_len != 0 {
                    continue;
                }
                if let Ok((..)) = self.try_chunk(at)? {
                    return Ok(Some(at));
                }
            }
            start += WINDOW as u64;
        }
        Ok(None)
    }

    /// After damage at `start`: a Damaged piece up to the next intact chunk (or the end).
    fn damaged(&mut self, start: u64, reason: String) -> Result<Piece, RecordError> {
        // search from the last trusted boundary (see `trusted`); the damage is reported from where
        // it showed, unless an intact chunk was found before that (a length that jumped over it)
        let from = start.min(self.trusted);
        let (end, reason) = match self.resync(from + 1)? {
            Some(at) => (at, reason),
            None => {
                self.done = true;
                // nothing intact after it: a file cut short (or damaged to its end)
                (self.len, format!("{reason}; no intact chunk follows (the file is cut short or damaged to its end)"))
            }
        };
        self.pos = end;
        let start = if end < start { from } else { start };
        Ok(Piece::Damaged { start, end, reason })
    }

    /// The next piece; `None` at the data end record or the end of the file.
    pub fn next_piece(&mut self) -> Result<Option<Piece>, RecordError> {
        loop {
            if self.done || self.pos >= self.len {
                return Ok(None);
            }
            let at = self.pos;
            if at + 9 > self.len {
                self.done = true;
                return Ok(Some(Piece::Damaged {
                    start: at,
                    end: self.len,
                    reason: "the file ends in the middle of a record".into(),
                }));
            }
            let head = self.read_at(at, 9)?;
            let (opcode, length) = (head[0], le_u64(&head[1..]));
            if opcode == op::CHUNK {
                return Ok(Some(match self.try_chunk(at)? {
                    Ok((data, size)) => {
                        self.pos = at + size;
                        self.trusted = self.pos;
                        Piece::Chunk(data)
                    }
                    Err(reason) => self.damaged(at, reason)?,
                }));
            }
            let known = matches!(
                opcode,
                op::HEADER
                    | op::SCHEMA
                    | op::CHANNEL
                    | op::MESSAGE
                    | op::MESSAGE_INDEX
                    | op::METADATA
                    | op::ATTACHMENT
                    | op::DATA_END
            );
            if !known || length > self.len - at - 9 || length > MAX_RECORD {
                let reason = if length > self.len - at - 9 {
                    "the file ends in the middle of a record (or a record length is corrupt)"
                } else {
                    "unreadable record framing (a corrupt opcode or length)"
                };
                return self.damaged(at, reason.into()).map(Some);
            }
            self.pos = at + 9 + length;
            match opcode {
                // the summary after it repeats what the data section holds
                op::DATA_END => {
                    self.done = true;
                    return Ok(None);
                }
                op::HEADER | op::METADATA => {
                    let body = self.read_at(at + 9, length as usize)?;
                    match mcap::parse_record(opcode, &body) {
                        Ok(Record::Header(h)) => {
                            return Ok(Some(Piece::Header { profile: h.profile }))
                        }
                        Ok(Record::Metadata(m)) => return Ok(Some(Piece::Metadata(m))),
                        _ => {
                            return Ok(Some(Piece::Damaged {
                                start: at,
                                end: self.pos,
                                reason: "an unreadable header or metadata record".into(),
                            }))
                        }
                    }
                }
                _ => {}
            }
        }
    }
}

/// The records inside an uncompressed chunk: (opcode, body), stopping at the first one that does
/// not fit (the chunk's CRC matched, so that only happens with a writer bug).
pub(crate) fn chunk_records(data: &[u8]) -> impl Iterator<Item = (u8, &[u8])> {
    let mut at = 0usize;
    std::iter::from_fn(move || {
        let head = data.get(at..at.checked_add(9)?)?;
        let len = usize::try_from(le_u64(&head[1..])).ok()?;
        let body = data.get(at + 9..(at + 9).checked_add(len)?)?;
        at += 9 + len;
        Some((head[0], body))
    })
}
