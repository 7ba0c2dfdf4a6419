//! The recording format: topics, schema texts, the CDR byte layouts of the binary messages and the
//! JSON documents. `recordings/FORMAT.md` describes the same thing for readers in other languages;
//! the two must agree (the tests check the layouts against the offsets written there).
//!
//! Split as the `mcap` crate splits its records from their reading and writing: `topics` (the
//! channel table, metadata names, `log_time`), `cdr` (the byte codec), `binary` (the CDR
//! messages and their schema texts) and `payload` (the JSON documents). Everything is
//! re-exported here, so `crate::format::X` names each item wherever it lives.

/// Format version written into every recording. Readers accept every version up to this one.
pub const FORMAT_VERSION: u32 = 1;
/// The MCAP header's `profile` field: marks a helfand recording.
pub const PROFILE: &str = "helfand";
/// The `format` field of the run description.
pub const FORMAT_NAME: &str = "helfand-recording";

mod binary;
mod cdr;
mod payload;
mod topics;

pub use binary::*;
pub use payload::*;
pub use topics::*;
