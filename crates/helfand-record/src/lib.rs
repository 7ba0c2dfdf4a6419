//! MCAP recordings of helfand runs: every collision event, full-state snapshots, periodic
//! measurements and the run description, in the format of `recordings/FORMAT.md`.
//!
//! * [`Recorder`] is an engine [`helfand_engine::Observer`] that writes a recording; encoding and
//!   compression run on a writer thread.
//! * [`Recording::open`] reads one back, streaming batches of events with flat memory;
//!   [`Recording::measurement_stream`] and [`Recording::stream`] give a replay's input, a
//!   starting snapshot and the collisions after it with their event indices checked.
//! * [`verify()`] replays a recording from its first snapshot and checks every event.
//! * [`recover()`] rewrites a truncated recording as a valid one.

mod error;
pub mod format;
mod moments;
mod parallel;
mod reader;
mod recover;
pub mod schemas;
mod stream;
mod verify;
mod writer;

pub use error::RecordError;
pub use format::{
    CollisionBatch, EndReason, HelfandMoments, Measurement, Parts, RecordedSnapshot,
    RunDescription, RunEnd, SnapshotKind, FORMAT_VERSION,
};
pub use moments::MomentAccumulator;
pub use reader::{Item, Items, Recording, Select};
pub use recover::{recover, RecoverReport};
pub use stream::{CollisionStream, Collisions, Event, StreamStart};
pub use verify::{verify, VerifyError, VerifyReport, TOLERANCE};
pub use writer::{
    describe, thread_cpu_seconds, McapSink, RecordOptions, Recorder, RecordingStats, SinkOptions,
};
