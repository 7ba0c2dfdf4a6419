//! MCAP recordings of helfand runs: every collision event, full-state snapshots, periodic
//! measurements and the run description, in the format of `recordings/FORMAT.md`.
//!
//! * [`Recorder`] (`recorder.rs`) is an engine [`helfand_engine::Observer`] that writes a
//!   recording; encoding and compression run on a writer thread that owns the [`McapSink`]
//!   (`sink.rs`: the file, one channel per [`Topic`], chunks, flushing, the run-end statistics).
//!   The recorder does not stop runs: the caller passes the end reason to [`Recorder::finish`].
//!   The sink writes under [`partial_path`] and renames the file into place when it is complete
//!   (not for an aborted run); an existing path is refused unless [`SinkOptions::overwrite`].
//! * [`Topic`] and its row of [`TOPICS`] (`format/topics.rs`) are the channels: MCAP topic,
//!   schema, encodings. A new channel is a variant and a row there (plus its schema text in
//!   `schemas.rs` for a JSON channel) and a `write_…` method on the sink.
//! * [`Recording::open`] reads one back, streaming batches of events with flat memory;
//!   [`Recording::measurement_stream`] and [`Recording::stream`] give a replay's input, a
//!   starting snapshot and the collisions after it with their event indices checked.
//! * [`verify()`] replays a recording from its first snapshot and checks every event.
//! * [`recover()`] rewrites a truncated recording as a valid one ([`recover_with`] may replace
//!   an existing output).

#![deny(missing_docs)]

mod error;
pub mod format;
mod moments;
mod parallel;
mod reader;
mod recorder;
mod recover;
mod salvage;
mod same_file;
pub mod schemas;
mod sink;
mod stream;
mod verify;

pub use error::RecordError;
pub use format::{
    decode_checkpoint, encode_checkpoint, CollisionBatch, Continuation, EndReason, Gap,
    HelfandMoments, Measurement, ParentRun, Parts, RecordedSnapshot, RunDescription, RunEnd,
    SnapshotKind, Topic, TopicSpec, FORMAT_VERSION, TOPICS,
};
pub use moments::MomentAccumulator;
pub use reader::{EndState, Item, Items, Recording, Select};
pub use recorder::{describe, thread_cpu_seconds, RecordOptions, Recorder};
pub use recover::{recover, recover_with, Damage, DescriptionSource, RecoverReport};
pub use same_file::{find_same, same_file};
pub use sink::{
    partial_path, McapSink, RecordingStats, SinkOptions, DEFAULT_CHUNK_SIZE,
    DEFAULT_COMPRESSION_LEVEL, MAX_CHUNK_SIZE, MIN_CHUNK_SIZE,
};
pub use stream::{CollisionStream, Collisions, Event, StreamStart};
pub use verify::{check_end_state, verify, VerifyError, VerifyReport, TOLERANCE};
