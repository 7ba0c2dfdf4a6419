//! The topic table: the channels of a recording (MCAP topic, schema, encodings), the metadata
//! record names, and the mapping of simulated time to MCAP `log_time`.

use super::binary::{
    BATCH_SCHEMA, BATCH_SCHEMA_NAME, CHECKPOINT_SCHEMA, CHECKPOINT_SCHEMA_NAME, SNAPSHOT_SCHEMA,
    SNAPSHOT_SCHEMA_NAME,
};

/// The channels of a recording. Each has one row in [`TOPICS`] (its MCAP topic, schema and
/// encodings); channel ids and sequence counters are arrays indexed by `topic as usize`.
///
/// Adding a channel: a variant here, in [`Topic::ALL`] and its row in [`TOPICS`] (plus, for a
/// JSON channel, its schema text in `schemas.rs`), and a `write_…` method on the sink (`sink.rs`)
/// that calls `McapSink::message`. The sink creates the channel, readers skip it until they
/// decode it (`reader.rs`, `Item`), `recover` copies it. Channels are created in the order of
/// [`Topic::ALL`]: append, never reorder (the channel ids and so the bytes of every recording
/// follow it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// The run description (JSON), the first message of the file.
    Run,
    /// Full states (CDR, [`crate::RecordedSnapshot`]).
    Snapshot,
    /// Batches of collision events (CDR, [`crate::CollisionBatch`]).
    Collisions,
    /// Periodic measurements (JSON, [`crate::Measurement`]).
    Measurement,
    /// The run end (JSON, [`crate::RunEnd`]), the last message.
    RunEnd,
    /// The engine's whole state at the end, for an exact resume (CDR).
    Checkpoint,
}

/// How one topic appears in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    /// The MCAP channel topic.
    pub name: &'static str,
    /// The schema's name (`helfand.RunDescription`, `helfand_msgs/msg/Snapshot`, …).
    pub schema_name: &'static str,
    /// `jsonschema` or `ros2msg`.
    pub schema_encoding: &'static str,
    /// The schema text stored in the file.
    pub schema: &'static str,
    /// `json` or `cdr`.
    pub message_encoding: &'static str,
}

/// The row of each [`Topic`], in the order of [`Topic::ALL`].
pub const TOPICS: [TopicSpec; Topic::COUNT] = [
    TopicSpec {
        name: "/helfand/run",
        schema_name: crate::schemas::RUN_SCHEMA_NAME,
        schema_encoding: "jsonschema",
        schema: crate::schemas::RUN_SCHEMA,
        message_encoding: "json",
    },
    TopicSpec {
        name: "/helfand/snapshot",
        schema_name: SNAPSHOT_SCHEMA_NAME,
        schema_encoding: "ros2msg",
        schema: SNAPSHOT_SCHEMA,
        message_encoding: "cdr",
    },
    TopicSpec {
        name: "/helfand/collisions",
        schema_name: BATCH_SCHEMA_NAME,
        schema_encoding: "ros2msg",
        schema: BATCH_SCHEMA,
        message_encoding: "cdr",
    },
    TopicSpec {
        name: "/helfand/measurement",
        schema_name: crate::schemas::MEASUREMENT_SCHEMA_NAME,
        schema_encoding: "jsonschema",
        schema: crate::schemas::MEASUREMENT_SCHEMA,
        message_encoding: "json",
    },
    TopicSpec {
        name: "/helfand/run_end",
        schema_name: crate::schemas::RUN_END_SCHEMA_NAME,
        schema_encoding: "jsonschema",
        schema: crate::schemas::RUN_END_SCHEMA,
        message_encoding: "json",
    },
    TopicSpec {
        name: "/helfand/checkpoint",
        schema_name: CHECKPOINT_SCHEMA_NAME,
        schema_encoding: "ros2msg",
        schema: CHECKPOINT_SCHEMA,
        message_encoding: "cdr",
    },
];

impl Topic {
    /// Every topic, in channel order.
    pub const ALL: [Topic; 6] = [
        Topic::Run,
        Topic::Snapshot,
        Topic::Collisions,
        Topic::Measurement,
        Topic::RunEnd,
        Topic::Checkpoint,
    ];
    /// Number of topics: the length of the per-channel arrays.
    pub const COUNT: usize = Self::ALL.len();

    /// This topic's row of [`TOPICS`].
    pub const fn spec(self) -> &'static TopicSpec {
        &TOPICS[self as usize]
    }

    /// The MCAP channel topic.
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// The topic of an MCAP channel topic name; `None` for a foreign channel.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// Name of the run-description metadata record, written before the first message (outside
/// every chunk, so a reader finds it without decompressing; the run message in chunk 1 is the
/// CRC-protected copy).
pub const METADATA_RUN: &str = "helfand.run";
/// Name of the run-end metadata record, written after the last message.
pub const METADATA_RUN_END: &str = "helfand.run_end";

/// Simulated time to MCAP `log_time`: 1 time unit = 1 s, rounded to the nanosecond. The exact
/// time is in the payload.
pub fn log_time(t: f64) -> u64 {
    if t <= 0.0 {
        0
    } else {
        (t * 1e9).round() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_its_own_row_and_name() {
        for (k, topic) in Topic::ALL.into_iter().enumerate() {
            assert_eq!(topic as usize, k, "Topic::ALL is in declaration order");
            assert_eq!(Topic::from_name(topic.name()), Some(topic));
            assert!(topic.name().starts_with("/helfand/"), "{topic:?}");
            let spec = topic.spec();
            let json = spec.message_encoding == "json";
            assert_eq!(spec.schema_encoding == "jsonschema", json, "{topic:?}");
            assert!(json || spec.message_encoding == "cdr", "{topic:?}");
        }
        assert_eq!(Topic::from_name("/chatter"), None);
        // a new variant stops this match compiling; listed here, the assertion checks that it is
        // in Topic::ALL (and so has a row and a channel)
        let every = |t: Topic| match t {
            Topic::Run
            | Topic::Snapshot
            | Topic::Collisions
            | Topic::Measurement
            | Topic::RunEnd
            | Topic::Checkpoint => t,
        };
        for t in [
            Topic::Run,
            Topic::Snapshot,
            Topic::Collisions,
            Topic::Measurement,
            Topic::RunEnd,
            Topic::Checkpoint,
        ] {
            assert!(
                Topic::ALL.contains(&every(t)),
                "{t:?} is missing from Topic::ALL"
            );
        }
    }
}
