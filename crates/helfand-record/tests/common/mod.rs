//! Helpers shared by the record crate's integration tests.
#![allow(dead_code)]

use helfand_engine::Collision;
use helfand_record::{EndReason, Item, McapSink, Recording, Select, SinkOptions};
use std::path::Path;

/// Rewrites the recording at `src` into `out` through the public writer API, item by item in
/// file order, after `edit` has seen (and possibly changed) each snapshot and each batch's events
/// (with the batch's first event index). The sink itself refuses batches that do not continue
/// the previous one, so only damage the format allows can be written this way.
pub fn rewrite(
    src: &Path,
    out: &Path,
    mut edit_snapshot: impl FnMut(&mut helfand_record::RecordedSnapshot),
    mut edit_events: impl FnMut(u64, &mut [Collision]),
) {
    let rec = Recording::open(src).unwrap();
    let options = SinkOptions {
        max_flush_interval: None,
        ..SinkOptions::default()
    };
    let mut sink = McapSink::create(out, rec.description(), options).unwrap();
    for item in rec.items(Select::ALL).unwrap() {
        match item.unwrap() {
            Item::Snapshot(mut s) => {
                edit_snapshot(&mut s);
                sink.write_snapshot(&s.snapshot, s.kind).unwrap()
            }
            Item::Batch(b) => {
                let mut events: Vec<Collision> = (0..b.len()).map(|k| b.collision(k)).collect();
                edit_events(b.first_event, &mut events);
                sink.write_events(b.first_event, &events).unwrap();
            }
            Item::Measurement(m) => sink.write_measurement(&m).unwrap(),
            Item::RunEnd(_) => {}
        }
    }
    sink.finish(EndReason::Completed).unwrap();
}
