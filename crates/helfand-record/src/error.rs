//! Typed errors of recording, reading, verifying and recovering.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} is not an MCAP file (it does not start with the MCAP magic bytes)")]
    NotMcap { path: PathBuf },
    #[error("{path} is an MCAP file but not a helfand recording ({reason})")]
    NotHelfand { path: PathBuf, reason: String },
    #[error("{path} uses recording format version {found}; this helfand reads versions up to {supported} (upgrade helfand)")]
    UnsupportedVersion {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error("{path} is truncated ({reason}; {file_bytes} bytes): {recoverable_events} complete collision events are recoverable with `helfand recover`")]
    Truncated {
        path: PathBuf,
        reason: String,
        recoverable_events: u64,
        file_bytes: u64,
    },
    #[error("{path}: checksum mismatch in {what} (stored {stored:08x}, computed {computed:08x}); the file is corrupt: `helfand recover` saves its intact chunks")]
    ChecksumMismatch {
        path: PathBuf,
        what: String,
        stored: u32,
        computed: u32,
    },
    #[error("{path} was recovered around damage and has a gap after its starting snapshot ({gap}); a replay does not bridge a gap (the time series would jump over the lost events), so it is refused: `helfand info` lists the segments, `helfand verify` checks each")]
    Gap { path: PathBuf, gap: String },
    #[error("{path} has no {what} to replay from")]
    NoStartSnapshot { path: PathBuf, what: &'static str },
    #[error("{path}: malformed recording: {reason}")]
    Malformed { path: PathBuf, reason: String },
    #[error("{path} already exists (not overwritten)")]
    Exists { path: PathBuf },
    #[error("writing {path}: {reason}")]
    Write { path: PathBuf, reason: String },
}

impl RecordError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        RecordError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn malformed(path: &std::path::Path, reason: impl Into<String>) -> Self {
        RecordError::Malformed {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }
    pub(crate) fn write(path: &std::path::Path, reason: impl std::fmt::Display) -> Self {
        RecordError::Write {
            path: path.to_path_buf(),
            reason: reason.to_string(),
        }
    }
}
