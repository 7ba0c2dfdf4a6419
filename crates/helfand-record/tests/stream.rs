//! The "snapshot + collision stream" reader: on the committed fixture it hands out exactly the
//! events the batches hold after the starting snapshot, and a gap or a repeat in the event
//! indices is a clear error.

mod common;

use helfand_engine::Collision;
use helfand_record::{
    verify, EndReason, Event, Item, McapSink, RecordError, Recording, Select, SinkOptions,
    SnapshotKind, StreamStart,
};
use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../recordings/fixtures/n64-nu0.5-seed7.mcap")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helfand-stream-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The collisions from the first snapshot of `kind` on, read the long way: every message in
/// file order, events before the snapshot's index dropped.
fn collisions_the_long_way(rec: &Recording, kind: SnapshotKind) -> (u64, Vec<Collision>) {
    let mut start = None;
    let mut out = Vec::new();
    for item in rec.items(Select::ALL).unwrap() {
        match item.unwrap() {
            Item::Snapshot(s) if start.is_none() && s.kind == kind => {
                start = Some(s.snapshot.collisions)
            }
            Item::Batch(b) => {
                let Some(first) = start else { continue };
                for k in 0..b.len() {
                    if b.first_event + k as u64 >= first {
                        out.push(b.collision(k));
                    }
                }
            }
            _ => {}
        }
    }
    (start.expect("the fixture has the snapshot"), out)
}

#[test]
fn the_fixture_streams_exactly_the_events_after_its_measurement_start() {
    let rec = Recording::open(fixture()).unwrap();
    let (first, want) = collisions_the_long_way(&rec, SnapshotKind::MeasurementStart);
    let stream = rec.measurement_stream().unwrap();
    assert_eq!(stream.start().kind, SnapshotKind::MeasurementStart);
    assert_eq!(stream.snapshot().collisions, first);
    // the equilibration (10 collisions per disk of 64, i.e. 320 events) is recorded before it
    assert_eq!(stream.events_before_start(), 320);
    assert_eq!(stream.end_time(), rec.end().end_time);
    let got: Vec<Collision> = stream.collisions().map(|c| c.unwrap()).collect();
    assert_eq!(got.len() as u64, rec.events() - first);
    assert_eq!(got, want);
}

#[test]
fn the_event_form_interleaves_later_snapshots_at_their_event_index() {
    let rec = Recording::open(fixture()).unwrap();
    let (first, want) = collisions_the_long_way(&rec, SnapshotKind::RecordingStart);
    assert_eq!(first, 0);
    let snapshots: Vec<_> = rec.snapshots().unwrap().map(|s| s.unwrap()).collect();
    let stream = rec.stream(StreamStart::FirstSnapshot).unwrap();
    assert_eq!(stream.start().kind, SnapshotKind::RecordingStart);
    assert_eq!(stream.events_before_start(), 0);
    let (mut collisions, mut later) = (Vec::new(), Vec::new());
    for event in stream {
        match event.unwrap() {
            Event::Collision { index, collision } => {
                assert_eq!(index, collisions.len() as u64);
                collisions.push(collision);
            }
            Event::Snapshot(s) => {
                // taken after every collision before it and before the next
                assert_eq!(s.snapshot.collisions, collisions.len() as u64);
                later.push(s);
            }
        }
    }
    assert_eq!(collisions, want);
    assert_eq!(later, snapshots[1..]);
    assert_eq!(later.last().unwrap().kind, SnapshotKind::End);
}

/// Rewrites the fixture through the public writer API (which itself refuses batches that do
/// not continue the previous one) with the event index of one snapshot changed.
fn with_snapshot_index(name: &str, kind: SnapshotKind, nth: usize, delta: i64) -> PathBuf {
    let out = temp(name);
    let mut seen = 0;
    common::rewrite(
        &fixture(),
        &out,
        |s| {
            if s.kind == kind {
                if seen == nth {
                    s.snapshot.collisions = s.snapshot.collisions.saturating_add_signed(delta);
                }
                seen += 1;
            }
        },
        |_, _| {},
    );
    out
}

#[test]
fn a_batch_that_does_not_continue_the_stream_is_an_error_naming_the_events() {
    // an untouched rewrite streams and verifies
    let same = with_snapshot_index("stream-same.mcap", SnapshotKind::End, 0, 0);
    let rec = Recording::open(&same).unwrap();
    assert!(rec
        .measurement_stream()
        .unwrap()
        .collisions()
        .all(|c| c.is_ok()));
    verify(&rec).unwrap();

    // the measurement start claims event 300: the batch after it starts at 320
    let gap = with_snapshot_index("stream-gap.mcap", SnapshotKind::MeasurementStart, 0, -20);
    let rec = Recording::open(&gap).unwrap();
    let err = rec
        .measurement_stream()
        .unwrap()
        .collisions()
        .find_map(|c| c.err())
        .expect("a gap is an error");
    assert!(matches!(err, RecordError::Malformed { .. }), "{err:?}");
    let text = err.to_string();
    assert!(
        text.contains("collision batch starts at event 320, expected 300")
            && text.contains("events 300..320 are missing"),
        "{text}"
    );
}

#[test]
fn events_before_the_start_are_skipped_over_several_batches() {
    // the measurement start claims event 420: the batches after it in the file begin at 320,
    // and more than one of them lies wholly before 420
    let ahead = with_snapshot_index("stream-ahead.mcap", SnapshotKind::MeasurementStart, 0, 100);
    let rec = Recording::open(&ahead).unwrap();
    let first_batches: Vec<(u64, usize)> = rec
        .batches()
        .unwrap()
        .map(|b| b.unwrap())
        .filter(|b| b.first_event >= 320)
        .take(3)
        .map(|b| (b.first_event, b.len()))
        .collect();
    assert_eq!(first_batches[0].0, 320);
    assert!(
        first_batches[1].0 + first_batches[1].1 as u64 <= 420,
        "the test needs two batches before event 420: {first_batches:?}"
    );
    let (first, want) = collisions_the_long_way(&rec, SnapshotKind::MeasurementStart);
    assert_eq!(first, 420);
    let stream = rec.measurement_stream().unwrap();
    let got: Vec<Collision> = stream.collisions().map(|c| c.unwrap()).collect();
    assert_eq!(got.len() as u64, rec.events() - 420);
    assert_eq!(got, want);
}

#[test]
fn a_later_snapshot_off_the_stream_position_is_an_error() {
    for delta in [-1, 1] {
        let path = with_snapshot_index(
            &format!("stream-snapshot{delta}.mcap"),
            SnapshotKind::Periodic,
            3,
            delta,
        );
        let rec = Recording::open(&path).unwrap();
        let err = rec
            .stream(StreamStart::FirstSnapshot)
            .unwrap()
            .find_map(|e| e.err())
            .expect("a misplaced snapshot is an error");
        let text = err.to_string();
        assert!(
            text.contains("events missing or repeated"),
            "{delta}: {text}"
        );
        // verify reads the same stream
        let v = verify(&rec).unwrap_err().to_string();
        assert!(v.contains("events missing or repeated"), "{delta}: {v}");
        // the collisions alone are still in order
        assert!(rec
            .measurement_stream()
            .unwrap()
            .collisions()
            .all(|c| c.is_ok()));
    }
}

#[test]
fn a_recording_without_the_snapshot_says_so() {
    // only the equilibration's snapshot and batches: no measurement phase
    let rec = Recording::open(fixture()).unwrap();
    let out = temp("stream-no-measurement.mcap");
    let mut sink = McapSink::create(&out, rec.description(), SinkOptions::default()).unwrap();
    let mut start = None;
    for item in rec.items(Select::ALL).unwrap() {
        match item.unwrap() {
            Item::Snapshot(s) if s.kind == SnapshotKind::RecordingStart => {
                sink.write_snapshot(&s.snapshot, s.kind).unwrap();
                start = Some(s.snapshot.collisions);
            }
            Item::Batch(b) if b.first_event < 320 => {
                let events: Vec<Collision> = (0..b.len()).map(|k| b.collision(k)).collect();
                sink.write_events(b.first_event, &events).unwrap();
            }
            _ => {}
        }
    }
    assert_eq!(start, Some(0));
    sink.finish(EndReason::Completed).unwrap();
    let rec = Recording::open(&out).unwrap();
    let err = rec
        .measurement_stream()
        .err()
        .expect("no measurement start");
    assert!(
        matches!(err, RecordError::NoStartSnapshot { .. }),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("measurement-start snapshot"),
        "{err}"
    );
    // the first snapshot still starts a stream of all its events
    let n = rec
        .stream(StreamStart::FirstSnapshot)
        .unwrap()
        .collisions()
        .count();
    assert_eq!(n as u64, rec.events());
}
