//! A recording as "starting snapshot + collision stream": what every replay (verify, analysis,
//! structure, viewers) reads. Event indices are checked on the way: batches must continue
//! exactly where the stream is (events before the starting snapshot are skipped), and later
//! snapshots must sit at the stream's event index, and the stream must end where the run end
//! says; a gap or a repeat is an error naming both.

use crate::error::RecordError;
use crate::format::{CollisionBatch, Gap, Measurement, RecordedSnapshot, SnapshotKind};
use crate::reader::{Item, Items, Recording, Select};
use helfand_engine::{Collision, Snapshot};
use std::collections::VecDeque;
use std::path::PathBuf;

/// Which snapshot a stream starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamStart {
    /// The first snapshot of the file, whatever its kind (verify replays from here).
    FirstSnapshot,
    /// The first snapshot of this kind (the analysis starts at the measurement start).
    FirstOf(SnapshotKind),
}

impl StreamStart {
    fn describe(self) -> &'static str {
        match self {
            StreamStart::FirstSnapshot => "snapshot",
            StreamStart::FirstOf(SnapshotKind::RecordingStart) => "recording-start snapshot",
            StreamStart::FirstOf(SnapshotKind::MeasurementStart) => {
                "measurement-start snapshot (no measurement phase was recorded)"
            }
            StreamStart::FirstOf(SnapshotKind::Periodic) => "periodic snapshot",
            StreamStart::FirstOf(SnapshotKind::End) => "end snapshot",
        }
    }

    fn accepts(self, kind: SnapshotKind) -> bool {
        match self {
            StreamStart::FirstSnapshot => true,
            StreamStart::FirstOf(k) => k == kind,
        }
    }
}

/// One item of a [`CollisionStream`] in event order.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Collision event `index` of the run (0 = its first collision).
    Collision {
        /// The event's index in the run.
        index: u64,
        /// The event as the engine reported it.
        collision: Collision,
    },
    /// A later snapshot, taken after every collision before it and before the next.
    Snapshot(RecordedSnapshot),
}

/// The starting snapshot of a recording and the events after it, streamed in event order with
/// memory that does not grow with the file. Iterating yields [`Event`]s (collisions and later
/// snapshots); [`collisions`](Self::collisions) yields only the collisions and skips decoding
/// the snapshots.
///
/// With the engine's [`FreeFlight`](helfand_engine::FreeFlight) this gives the configuration at
/// any time of the measurement phase:
///
/// ```
/// use helfand_engine::FreeFlight;
/// use helfand_record::Recording;
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let rec = Recording::open("../../recordings/fixtures/n64-nu0.5-seed7.mcap")?;
/// let stream = rec.measurement_stream()?;
/// let mut flight = FreeFlight::from_snapshot(stream.snapshot())?;
/// let t = stream.snapshot().time + 5.0;
/// for c in stream.collisions() {
///     let c = c?;
///     if c.time > t {
///         break;
///     }
///     flight.apply(&c);
/// }
/// let state = flight.snapshot_at(t); // folded positions, images, velocities at t
/// assert_eq!(state.positions.len(), 64);
/// # Ok(())
/// # }
/// ```
pub struct CollisionStream {
    path: PathBuf,
    items: Items,
    start: RecordedSnapshot,
    end_time: Option<f64>,
    /// One past the last event of the file's batches, from its run end: where the stream must
    /// end (a file whose last batches are missing would otherwise just end early).
    end_event: Option<u64>,
    events_before_start: u64,
    /// The current batch (at the start an empty one at the snapshot's event index) and the
    /// position in it of the next event handed out.
    batch: CollisionBatch,
    pos: usize,
    done: bool,
    /// Measurements read on the way, in file order, with the event index the stream was at when
    /// each was read (only collected after [`with_measurements`](Self::with_measurements)).
    measurements: VecDeque<(u64, Measurement)>,
    /// The gaps of a recovered file that the stream may jump (only verify's stream: every other
    /// stream refuses a file with a gap after its start when it is opened).
    gaps: Vec<Gap>,
}

impl Recording {
    /// The measurement-start snapshot and the collisions of the measurement phase.
    pub fn measurement_stream(&self) -> Result<CollisionStream, RecordError> {
        self.stream(StreamStart::FirstOf(SnapshotKind::MeasurementStart))
    }

    /// The chosen starting snapshot and every event after it. Reads the file up to that
    /// snapshot (without decoding the collision batches before it).
    pub fn stream(&self, start: StreamStart) -> Result<CollisionStream, RecordError> {
        let stream = self.stream_across_gaps(start)?;
        let from = stream.start.snapshot.collisions;
        // a gap that starts inside the replayed range (one before the start is harmless: the
        // stream skips those events anyway)
        if let Some(gap) = stream
            .gaps
            .iter()
            .find(|g| g.from_event.is_some() && g.to_event > from)
        {
            return Err(RecordError::Gap {
                path: self.path().to_path_buf(),
                gap: gap.describe(),
            });
        }
        Ok(stream)
    }

    /// [`stream`](Self::stream) that continues across the gaps of a recovered file: at the
    /// snapshot after a gap the stream jumps to that snapshot's event index (verify replays each
    /// segment from its snapshot).
    pub(crate) fn stream_across_gaps(
        &self,
        start: StreamStart,
    ) -> Result<CollisionStream, RecordError> {
        let mut items = self.items(Select {
            snapshots: true,
            batches: false,
            measurements: false,
            run_end: false,
        })?;
        let first = loop {
            match items.next() {
                None => {
                    return Err(RecordError::NoStartSnapshot {
                        path: self.path().to_path_buf(),
                        what: start.describe(),
                    })
                }
                Some(Err(e)) => return Err(e),
                Some(Ok(Item::Snapshot(s))) if start.accepts(s.kind) => break s,
                Some(Ok(_)) => {}
            }
        };
        let d = self.description();
        if first.snapshot.positions.len() != d.n || first.snapshot.box_size != d.box_size {
            return Err(RecordError::malformed(
                self.path(),
                format!(
                    "the snapshot at t = {} holds {} disks in a box {:?}; the run description says N = {} in {:?}",
                    first.snapshot.time,
                    first.snapshot.positions.len(),
                    first.snapshot.box_size,
                    d.n,
                    d.box_size
                ),
            ));
        }
        let events_before_start = items.events_read();
        items.select(Select {
            snapshots: true,
            batches: true,
            measurements: false,
            run_end: false,
        });
        Ok(CollisionStream {
            path: self.path().to_path_buf(),
            items,
            batch: CollisionBatch {
                first_event: first.snapshot.collisions,
                ..CollisionBatch::default()
            },
            start: first,
            end_time: self.end().end_time,
            end_event: self.end().end_event,
            events_before_start,
            pos: 0,
            done: false,
            measurements: VecDeque::new(),
            gaps: self.end().gaps.clone(),
        })
    }
}

impl CollisionStream {
    /// The starting snapshot with its kind.
    pub fn start(&self) -> &RecordedSnapshot {
        &self.start
    }

    /// The starting state.
    pub fn snapshot(&self) -> &Snapshot {
        &self.start.snapshot
    }

    /// Time of the recording's last snapshot (from its run end), if it has one: where a replay
    /// of the whole stream should end.
    pub fn end_time(&self) -> Option<f64> {
        self.end_time
    }

    /// Collision events in batches before the starting snapshot (skipped).
    pub fn events_before_start(&self) -> u64 {
        self.events_before_start
    }

    /// Index of the next event the stream will hand out.
    pub fn next_event(&self) -> u64 {
        self.batch.first_event.saturating_add(self.pos as u64)
    }

    /// Only the collisions, in event order (later snapshots are not even decoded).
    pub fn collisions(mut self) -> Collisions {
        self.items.select(Select {
            snapshots: false,
            batches: true,
            measurements: false,
            run_end: false,
        });
        Collisions { stream: self }
    }

    /// Also decodes the measurements (verify checks them against the replay); they queue up in
    /// [`take_measurement`](Self::take_measurement).
    pub(crate) fn with_measurements(mut self) -> Self {
        self.items.select(Select {
            snapshots: true,
            batches: true,
            measurements: true,
            run_end: false,
        });
        self
    }

    /// The oldest measurement read so far that was not taken, with the index of the next event
    /// the stream held when it was read (the events of batches read after it are not counted).
    pub(crate) fn take_measurement(&mut self) -> Option<(u64, Measurement)> {
        self.measurements.pop_front()
    }

    fn order_error(&self, reason: String) -> RecordError {
        RecordError::malformed(&self.path, format!("events out of order: {reason}"))
    }

    /// Checks a new batch against the stream position and makes it current.
    fn take_batch(&mut self, b: CollisionBatch) -> Result<(), RecordError> {
        let skip = events_to_skip(
            self.next_event(),
            self.start.snapshot.collisions,
            b.first_event,
            b.len() as u64,
        )
        .map_err(|reason| self.order_error(reason))?;
        if skip == b.len() as u64 {
            // wholly before the start: the stream stays where it is (the current batch is used
            // up), so the next batch is still checked against the start, not against this one
            return Ok(());
        }
        self.pos = skip as usize;
        self.batch = b;
        Ok(())
    }

    /// The next collision of the current batch, if any (the hot path: no allocation, no
    /// large enum moved per collision).
    #[inline(always)]
    fn next_in_batch(&mut self) -> Option<(u64, Collision)> {
        (self.pos < self.batch.len()).then(|| {
            let k = self.pos;
            self.pos += 1;
            (
                self.batch.first_event.saturating_add(k as u64),
                self.batch.collision(k),
            )
        })
    }

    /// Reads items until a new batch is current (`Ok(None)`) or a later snapshot arrives;
    /// `None` at the end of the file.
    #[cold]
    fn refill(&mut self) -> Option<Result<Option<RecordedSnapshot>, RecordError>> {
        loop {
            if self.done {
                return None;
            }
            let item = match self.items.next() {
                None => {
                    self.done = true;
                    let at = self.next_event();
                    return match (self.end_event, self.end_time, self.items.last_snapshot_time) {
                        (Some(end), ..) if end != at => Some(Err(self.order_error(format!(
                            "the file ends at event {at}, its run end at event {end} (events missing or repeated)"
                        )))),
                        // a replay runs to the run end's end_time: it must be the last snapshot's
                        (_, Some(end), Some(last)) if end != last => Some(Err(RecordError::malformed(
                            &self.path,
                            format!("the run end says the last snapshot is at t = {end}, the file's is at t = {last}"),
                        ))),
                        _ => None,
                    };
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Some(Ok(item)) => item,
            };
            match item {
                Item::Batch(b) => {
                    return match self.take_batch(b) {
                        Ok(()) => Some(Ok(None)),
                        Err(e) => {
                            self.done = true;
                            Some(Err(e))
                        }
                    }
                }
                Item::Snapshot(s) => {
                    let at = self.next_event();
                    let gap = self
                        .gaps
                        .iter()
                        .any(|g| g.from_event == Some(at) && g.to_event == s.snapshot.collisions);
                    if gap {
                        // the next segment of a recovered file: its events follow this snapshot
                        self.batch = CollisionBatch {
                            first_event: s.snapshot.collisions,
                            ..CollisionBatch::default()
                        };
                        self.pos = 0;
                    } else if s.snapshot.collisions != at {
                        self.done = true;
                        return Some(Err(self.order_error(format!(
                            "snapshot at t = {} is at event {}, the stream at event {at} (events missing or repeated)",
                            s.snapshot.time, s.snapshot.collisions
                        ))));
                    }
                    return Some(Ok(Some(s)));
                }
                Item::Measurement(m) => {
                    let at = self
                        .batch
                        .first_event
                        .saturating_add(self.batch.len() as u64);
                    self.measurements.push_back((at, m));
                }
                Item::RunEnd(_) => {}
            }
        }
    }
}

impl Iterator for CollisionStream {
    type Item = Result<Event, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some((index, collision)) = self.next_in_batch() {
                return Some(Ok(Event::Collision { index, collision }));
            }
            match self.refill()? {
                Ok(None) => {}
                Ok(Some(s)) => return Some(Ok(Event::Snapshot(s))),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

/// How many leading events of a batch `[first, first + len)` to skip when the stream is at event
/// `expected` and started at event `start`: the events before the start are not part of the
/// stream; any other batch must begin exactly at `expected`.
fn events_to_skip(expected: u64, start: u64, first: u64, len: u64) -> Result<u64, String> {
    if first > expected {
        return Err(format!(
            "collision batch starts at event {first}, expected {expected} (events {expected}..{first} are missing)"
        ));
    }
    let skip = expected - first;
    if skip > 0 && expected > start {
        return Err(format!(
            "collision batch starts at event {first}, expected {expected} (events {first}..{} are repeated)",
            first.saturating_add(len).min(expected)
        ));
    }
    Ok(skip.min(len))
}

/// The collisions of a [`CollisionStream`], in event order.
pub struct Collisions {
    stream: CollisionStream,
}

impl Collisions {
    /// Index of the next event.
    pub fn next_event(&self) -> u64 {
        self.stream.next_event()
    }
}

impl Iterator for Collisions {
    type Item = Result<Collision, RecordError>;

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some((_, c)) = self.stream.next_in_batch() {
                return Some(Ok(c));
            }
            // snapshots are not decoded here, so a refill only ever loads a batch
            if let Err(e) = self.stream.refill()? {
                return Some(Err(e));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::events_to_skip;
    use crate::format::{log_time, CollisionBatch, EndReason, Topic};
    use crate::reader::{Item, Recording, Select};
    use crate::sink::{McapSink, SinkOptions};
    use helfand_engine::Collision;
    use std::path::Path;

    #[test]
    fn a_stream_that_does_not_end_where_the_run_end_says_is_an_error() {
        // the fixture rewritten with one more batch after everything, written past the sink's
        // bookkeeping (as a writer bug would): the run end still says event 9920
        let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../recordings/fixtures/n64-nu0.5-seed7.mcap");
        let rec = Recording::open(&fixture).unwrap();
        let dir = std::env::temp_dir().join(format!("helfand-stream-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("stream-extra-batch.mcap");
        let mut sink = McapSink::create(&out, rec.description(), SinkOptions::default()).unwrap();
        let mut last = Vec::new();
        for item in rec.items(Select::ALL).unwrap() {
            match item.unwrap() {
                Item::Snapshot(s) => sink.write_snapshot(&s.snapshot, s.kind).unwrap(),
                Item::Batch(b) => {
                    last = (0..b.len())
                        .map(|k| b.collision(k))
                        .collect::<Vec<Collision>>();
                    sink.write_events(b.first_event, &last).unwrap();
                }
                Item::Measurement(m) => sink.write_measurement(&m).unwrap(),
                Item::RunEnd(_) => {}
            }
        }
        let mut buf = Vec::new();
        CollisionBatch::encode_events(rec.events(), &last, &mut buf);
        sink.message(Topic::Collisions, log_time(last[0].time), &buf)
            .unwrap();
        sink.finish(EndReason::Completed).unwrap();

        let rec = Recording::open(&out).unwrap();
        assert_eq!(rec.end().end_event, Some(9920));
        let err = rec
            .measurement_stream()
            .unwrap()
            .collisions()
            .find_map(|c| c.err())
            .expect("more events than the run end counts is an error");
        let text = err.to_string();
        let extra = 9920 + last.len();
        assert!(
            text.contains(&format!(
                "the file ends at event {extra}, its run end at event 9920"
            )),
            "{text}"
        );
        // the untouched fixture ends where its run end says
        let rec = Recording::open(&fixture).unwrap();
        assert!(rec
            .measurement_stream()
            .unwrap()
            .collisions()
            .all(|c| c.is_ok()));
    }

    #[test]
    fn batches_must_continue_the_stream_and_only_pre_start_events_are_skipped() {
        // contiguous
        assert_eq!(events_to_skip(100, 100, 100, 50), Ok(0));
        assert_eq!(events_to_skip(150, 100, 150, 50), Ok(0));
        // before the start: skipped, wholly or in part
        assert_eq!(events_to_skip(100, 100, 20, 50), Ok(50));
        assert_eq!(events_to_skip(100, 100, 80, 50), Ok(20));
        // a gap
        let gap = events_to_skip(150, 100, 160, 10).unwrap_err();
        assert!(
            gap.contains("expected 150") && gap.contains("events 150..160 are missing"),
            "{gap}"
        );
        // a repeat once the stream has handed out events
        let repeat = events_to_skip(150, 100, 120, 50).unwrap_err();
        assert!(repeat.contains("events 120..150 are repeated"), "{repeat}");
        let repeat = events_to_skip(150, 100, 100, 20).unwrap_err();
        assert!(repeat.contains("events 100..120 are repeated"), "{repeat}");
    }
}
