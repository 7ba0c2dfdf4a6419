//! Rewrites a truncated or damaged recording as a valid one holding every event that can still
//! be replayed: the events of every intact chunk, in segments separated by the gaps where chunks
//! were damaged (FORMAT.md §6.1).

use crate::error::RecordError;
use crate::format::{
    CollisionBatch, EndReason, Gap, RecordedSnapshot, SnapshotKind, Topic, FORMAT_NAME,
    METADATA_RUN, PROFILE,
};
use crate::salvage::{chunk_records, Piece, Scanner};
use crate::sink::{McapSink, RecordingStats, SinkOptions};
use mcap::records::{op, Record};
use std::collections::HashMap;
use std::path::Path;

/// What `recover` did.
#[derive(Debug, Clone)]
pub struct RecoverReport {
    /// The new file; `stats.end.gaps` lists the gaps between its segments.
    pub stats: RecordingStats,
    /// Why reading the input stopped or skipped: the first problem met, `None` if the input was
    /// read to its end without one.
    pub input_problem: Option<String>,
    /// Every damaged byte range of the input, with why it could not be read.
    pub damaged: Vec<Damage>,
    /// Collision events of intact chunks that are not in the output because no snapshot follows
    /// them after a gap (a replay needs a known state to start from).
    pub unreplayable_events: u64,
    /// Where the run description came from.
    pub description_source: DescriptionSource,
    /// Every problem met inside intact chunks (missing or repeated batches, a malformed message,
    /// measurements left out), in file order.
    pub notes: Vec<String>,
}

/// A byte range of the input that could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct Damage {
    /// First byte of the damaged range.
    pub start_byte: u64,
    /// One past its last byte.
    pub end_byte: u64,
    /// Why it could not be read (a bad CRC, a cut record, …).
    pub reason: String,
}

/// Which copy of the run description `recover` used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DescriptionSource {
    /// The run message in chunk 1 (CRC-checked), which the metadata copy matched.
    Both,
    /// The run message in chunk 1; the metadata copy was damaged, missing or different.
    Message,
    /// Only the metadata copy (chunk 1 was damaged).
    Metadata,
}

/// Writes every complete event of `broken` into a new recording `out`, which must not exist yet
/// (see [`recover_with`]).
pub fn recover(broken: &Path, out: &Path) -> Result<RecoverReport, RecordError> {
    recover_with(broken, out, false)
}

/// Where the copying is: in a segment (events must continue it) or in a gap (everything is
/// skipped until the next snapshot).
#[derive(Clone, Copy)]
enum Phase {
    Copying,
    InGap {
        from_event: Option<u64>,
        from_time: Option<f64>,
    },
}

/// [`recover`], replacing an existing `out` if `overwrite` (never the input itself). `out` is
/// written under a temporary name and renamed when complete.
pub fn recover_with(
    broken: &Path,
    out: &Path,
    overwrite: bool,
) -> Result<RecoverReport, RecordError> {
    // by device and inode: a hard link or a bind mount of the input is the input
    if crate::same_file(broken, out) {
        return Err(RecordError::write(
            out,
            "the output must be a different file than the input",
        ));
    }
    let mut scanner = Scanner::open(broken)?;
    let mut head = [0u8; 8];
    let magic_ok = std::fs::File::open(broken)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok()
        && head == *mcap::MAGIC;

    // the pieces up to and including the first chunk: header, run metadata, chunk 1
    let mut damaged = Vec::new();
    let mut foreign_profile = None;
    let mut metadata_json = None;
    let mut pending = Vec::new();
    let not_helfand = |reason: String| RecordError::NotHelfand {
        path: broken.to_path_buf(),
        reason,
    };
    while let Some(piece) = scanner.next_piece()? {
        match piece {
            // a damaged profile is not fatal when a run description is found (checked below)
            Piece::Header { profile } if profile != PROFILE => foreign_profile = Some(profile),
            Piece::Header { .. } => {}
            Piece::Metadata(m) if m.name == METADATA_RUN && metadata_json.is_none() => {
                metadata_json = m.metadata.get("json").cloned()
            }
            Piece::Metadata(_) => {}
            Piece::Damaged { start, end, reason } => {
                damaged.push(Damage {
                    start_byte: start,
                    end_byte: end,
                    reason,
                });
                pending.push(None);
            }
            Piece::Chunk(data) => {
                pending.push(Some(data));
                break;
            }
        }
    }
    // the run message is the first message of chunk 1 (FORMAT.md §2), CRC-checked with it
    let message_json = pending.iter().flatten().next().and_then(|data| {
        chunk_records(data)
            .find(|(opcode, _)| *opcode == op::MESSAGE)
            .and_then(|(_, body)| body.get(22..))
            .and_then(|payload| String::from_utf8(payload.to_vec()).ok())
            .filter(|json| is_run_description(json))
    });
    let metadata_json = metadata_json.filter(|json| is_run_description(json));
    let (json, description_source) =
        match (message_json, metadata_json) {
            (Some(m), Some(d)) if m == d => (m, DescriptionSource::Both),
            (Some(m), _) => (m, DescriptionSource::Message),
            (None, Some(d)) => (d, DescriptionSource::Metadata),
            (None, None) if foreign_profile.is_some() => {
                return Err(not_helfand(format!(
                    "its profile is '{}'",
                    foreign_profile.unwrap_or_default()
                )))
            }
            (None, None) if !magic_ok => {
                return Err(RecordError::NotMcap {
                    path: broken.to_path_buf(),
                })
            }
            (None, None) => return Err(match damaged.first() {
                Some(d) if scanner.file_bytes() < 4096 || d.end_byte == scanner.file_bytes() => {
                    RecordError::Truncated {
                        path: broken.to_path_buf(),
                        reason: format!("the file ends before the run description ({})", d.reason),
                        recoverable_events: 0,
                        file_bytes: scanner.file_bytes(),
                    }
                }
                _ => not_helfand(
                    "neither the 'helfand.run' metadata nor the run message in chunk 1 is readable"
                        .into(),
                ),
            }),
        };
    // validates the version and the fields before anything is written
    crate::reader::parse_description(broken, &json)?;

    let options = SinkOptions {
        max_flush_interval: None,
        overwrite,
        ..SinkOptions::default()
    };
    // a failed recovery leaves nothing behind: its temporary file holds no event the input
    // does not (unlike a simulation's, which `recover` can save)
    let partial = crate::sink::partial_path(out);
    let result = (|| {
        let mut sink = McapSink::create_with_json(out, &json, options)?;
        // the writer's channel ids follow Topic::ALL from 1 (sink.rs); used when chunk 1, which
        // holds the channel records, is lost
        let mut topics: HashMap<u16, Topic> = Topic::ALL
            .into_iter()
            .enumerate()
            .map(|(k, t)| (k as u16 + 1, t))
            .collect();
        let mut copier = Copier {
            phase: Phase::Copying,
            expected: None,
            last_time: None,
            unreplayable_events: 0,
            skipped: 0,
            held: Vec::new(),
            measurement_started: false,
            measurements_before_start: 0,
            notes: Vec::new(),
            started: false,
        };
        let mut handle =
            |copier: &mut Copier, sink: &mut McapSink, piece: Option<Vec<u8>>| match piece {
                None => {
                    copier.damage();
                    Ok(())
                }
                Some(data) => copier.chunk(sink, &mut topics, &data),
            };
        for piece in pending {
            handle(&mut copier, &mut sink, piece)?;
        }
        while let Some(piece) = scanner.next_piece()? {
            match piece {
                Piece::Chunk(data) => handle(&mut copier, &mut sink, Some(data))?,
                Piece::Damaged { start, end, reason } => {
                    damaged.push(Damage {
                        start_byte: start,
                        end_byte: end,
                        reason,
                    });
                    // a cut at the very end loses only what was in flight: no gap follows it
                    handle(&mut copier, &mut sink, None)?;
                }
                Piece::Header { .. } | Piece::Metadata(_) => {}
            }
        }
        if let Phase::InGap { .. } = copier.phase {
            copier.unreplayable_events += copier.skipped;
        }
        if copier.measurements_before_start > 0 {
            // FORMAT.md §6.1: measurements count from the measurement-start snapshot; without it
            // they cannot be placed on their grid or checked, and are left out (said, not silent)
            copier.notes.push(format!(
                "{} measurements are left out: the measurement-start snapshot they count from was lost",
                copier.measurements_before_start
            ));
        }
        let input_problem = damaged
            .first()
            .map(|d| format!("{} at byte {}", d.reason, d.start_byte))
            .or_else(|| copier.notes.first().cloned());
        let stats = sink.finish(EndReason::Recovered)?;
        Ok(RecoverReport {
            stats,
            input_problem,
            damaged,
            unreplayable_events: copier.unreplayable_events,
            description_source,
            notes: copier.notes,
        })
    })();
    if let Err(e) = &result {
        let _ = std::fs::remove_file(&partial);
        if let RecordError::Write { reason, .. } = e {
            if reason.starts_with("no space left on device") {
                return Err(RecordError::write(
                    out,
                    "no space left on device; free some space (or recover into another file system) and run `helfand recover` again: the input is unchanged and nothing was written",
                ));
            }
        }
    }
    result
}

fn is_run_description(json: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(json)
        .ok()
        .and_then(|v| v.get("format")?.as_str().map(|f| f == FORMAT_NAME))
        .unwrap_or(false)
}

/// Copies the messages of intact chunks into the sink, segment by segment.
struct Copier {
    phase: Phase,
    /// The next event the current segment continues with (None before the first batch or
    /// snapshot).
    expected: Option<u64>,
    /// Time of the last event or snapshot written.
    last_time: Option<f64>,
    unreplayable_events: u64,
    /// Events of intact chunks skipped in the current gap.
    skipped: u64,
    /// Measurements met in a gap, with the event index each sits at: written if the segment
    /// turns out to continue there (the damage held no event), dropped if a new segment starts.
    held: Vec<(Option<u64>, u64, Vec<u8>)>,
    /// The measurement-start snapshot was written (measurements count from it).
    measurement_started: bool,
    /// Measurements of intact chunks left out because no measurement-start snapshot was
    /// written before them (it was lost with a damaged chunk).
    measurements_before_start: u64,
    /// Problems met inside intact chunks (missing or repeated batches).
    notes: Vec<String>,
    /// Whether anything of the simulation (a snapshot or batch) was written yet.
    started: bool,
}

impl Copier {
    /// A damaged piece: what follows must start again from a snapshot.
    fn damage(&mut self) {
        if let Phase::Copying = self.phase {
            self.phase = Phase::InGap {
                from_event: self.expected,
                from_time: self.last_time,
            };
        }
    }

    fn chunk(
        &mut self,
        sink: &mut McapSink,
        topics: &mut HashMap<u16, Topic>,
        data: &[u8],
    ) -> Result<(), RecordError> {
        for (opcode, body) in chunk_records(data) {
            match opcode {
                op::CHANNEL => {
                    if let Ok(Record::Channel(c)) = mcap::parse_record(opcode, body) {
                        if let Some(t) = Topic::from_name(&c.topic) {
                            topics.insert(c.id, t);
                        }
                    }
                }
                op::MESSAGE if body.len() >= 22 => {
                    let channel = u16::from_le_bytes([body[0], body[1]]);
                    let log_time = u64::from_le_bytes(body[6..14].try_into().expect("8 bytes"));
                    if let Some(&topic) = topics.get(&channel) {
                        self.message(sink, topic, log_time, &body[22..])?;
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn message(
        &mut self,
        sink: &mut McapSink,
        topic: Topic,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        // a message that does not decode although its chunk's CRC matched (a writer bug, or a
        // file rewritten by another tool): like damage, the rest of the chunk is still copied
        // from the next snapshot on
        let malformed = |copier: &mut Self, what: &str, e: String| {
            copier.notes.push(format!(
                "a {what} in an intact chunk does not decode ({e}); what follows it starts again from the next snapshot"
            ));
            copier.damage();
        };
        match topic {
            // the sink writes its own run description and run end
            Topic::Run | Topic::RunEnd => Ok(()),
            Topic::Collisions => {
                let b = match CollisionBatch::decode(data) {
                    Ok(b) => b,
                    Err(e) => {
                        malformed(self, "collision batch", e);
                        return Ok(());
                    }
                };
                if b.is_empty() {
                    return Ok(());
                }
                let n = b.len() as u64;
                if let Phase::InGap { from_event, .. } = self.phase {
                    if from_event != Some(b.first_event) {
                        self.skipped += n;
                        return Ok(());
                    }
                    // the damage held no event (a message index, a chunk of measurements):
                    // the segment simply continues
                    self.phase = Phase::Copying;
                    for (at, log_time, data) in std::mem::take(&mut self.held) {
                        if at == Some(b.first_event) {
                            sink.write_raw(Topic::Measurement, &data, log_time)?;
                        }
                    }
                }
                match self.expected {
                    Some(e) if b.first_event > e => {
                        // a batch missing inside intact chunks (CRCs valid): a gap like damage
                        self.notes.push(format!(
                            "events {e}..{} are missing from the input",
                            b.first_event
                        ));
                        self.damage();
                        self.skipped += n;
                        Ok(())
                    }
                    Some(e) if b.first_event < e => {
                        self.notes.push(format!(
                            "events {}..{} are repeated in the input; the repeat is left out",
                            b.first_event,
                            (b.first_event + n).min(e)
                        ));
                        Ok(())
                    }
                    _ if !self.started => {
                        // events before the first snapshot cannot be replayed
                        self.skipped += n;
                        Ok(())
                    }
                    _ => {
                        self.expected = Some(b.first_event + n);
                        self.last_time = Some(b.time[b.len() - 1]);
                        sink.write_batch_raw(&b, data, log_time)
                    }
                }
            }
            Topic::Snapshot => {
                let s = match RecordedSnapshot::decode(data) {
                    Ok(s) => s,
                    Err(e) => {
                        malformed(self, "snapshot", e);
                        return Ok(());
                    }
                };
                let (at, time) = (s.snapshot.collisions, s.snapshot.time);
                match self.phase {
                    Phase::InGap {
                        from_event,
                        from_time,
                    } => {
                        if from_event.is_some_and(|f| at < f) {
                            // older than what was kept: not a place to continue from
                            return Ok(());
                        }
                        // nothing replayable lost: the damage held no event, or it came
                        // before the file's first snapshot (header, run metadata)
                        let file_start = !self.started
                            && self.skipped == 0
                            && matches!(
                                s.kind,
                                SnapshotKind::RecordingStart | SnapshotKind::MeasurementStart
                            );
                        if from_event != Some(at) && !file_start {
                            sink.begin_segment(Gap {
                                from_event,
                                from_time,
                                to_event: at,
                                to_time: time,
                            });
                        }
                        self.phase = Phase::Copying;
                        self.skipped = 0;
                        self.held.clear();
                    }
                    Phase::Copying => match self.expected {
                        Some(e) if at > e => {
                            self.notes
                                .push(format!("events {e}..{at} are missing from the input"));
                            sink.begin_segment(Gap {
                                from_event: Some(e),
                                from_time: self.last_time,
                                to_event: at,
                                to_time: time,
                            });
                        }
                        Some(e) if at < e => {
                            self.notes.push(format!(
                                "a snapshot at event {at} comes after event {e}; left out"
                            ));
                            return Ok(());
                        }
                        _ => {}
                    },
                }
                self.started = true;
                self.measurement_started |= s.kind == SnapshotKind::MeasurementStart;
                self.expected = Some(at);
                self.last_time = Some(time);
                sink.write_snapshot_raw(time, data, log_time)
            }
            Topic::Checkpoint => {
                // the engine state after the last event: kept only where it still is that (the
                // events up to it were all copied, no gap since), else resuming from it would
                // skip what the recovered file lacks
                let at = crate::format::decode_checkpoint(data).map(|c| c.collisions);
                match (self.phase, at) {
                    (Phase::Copying, Ok(at)) if Some(at) == self.expected => {
                        sink.write_raw(Topic::Checkpoint, data, log_time)
                    }
                    _ => {
                        self.notes.push(
                            "the engine checkpoint is left out: it does not follow the last event kept"
                                .into(),
                        );
                        Ok(())
                    }
                }
            }
            Topic::Measurement => {
                // a measurement sits at event `collisions` and counts from the measurement-start
                // snapshot: without that snapshot, or after events the file lacks, it cannot be
                // checked or used
                let at = serde_json::from_slice::<serde_json::Value>(data)
                    .ok()
                    .and_then(|v| v.get("collisions")?.as_u64());
                if !self.measurement_started {
                    self.measurements_before_start += 1;
                    return Ok(());
                }
                match self.phase {
                    Phase::InGap { .. } => {
                        self.held.push((at, log_time, data.to_vec()));
                        Ok(())
                    }
                    Phase::Copying if at.is_some() && at == self.expected => {
                        sink.write_raw(Topic::Measurement, data, log_time)
                    }
                    Phase::Copying => {
                        // events before it are missing (a batch lost inside intact chunks)
                        self.notes.push(format!(
                            "a measurement at event {} follows event {:?}: events are missing",
                            at.map_or("?".into(), |a| a.to_string()),
                            self.expected
                        ));
                        self.damage();
                        Ok(())
                    }
                }
            }
        }
    }
}
