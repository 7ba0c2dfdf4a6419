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
    /// A write of the MCAP writer failed: the reason with its causes (the mcap crate's own text
    /// hides the I/O error), and for a full disk what to do.
    /// `partial` is the temporary file the writer was writing (what `recover` can save).
    pub(crate) fn write_mcap(
        path: &std::path::Path,
        partial: &std::path::Path,
        e: mcap::McapError,
    ) -> Self {
        let mut reason = e.to_string();
        let mut full = false;
        let mut source = std::error::Error::source(&e);
        while let Some(s) = source {
            if let Some(io) = s.downcast_ref::<std::io::Error>() {
                full |= is_disk_full(io);
            }
            reason.push_str(&format!(": {s}"));
            source = s.source();
        }
        if full {
            reason = format!(
                "no space left on device ({reason}); free some space: `helfand recover {}` makes a valid recording of the events that reached the file",
                partial.display()
            );
        }
        RecordError::write(path, reason)
    }

    pub(crate) fn write(path: &std::path::Path, reason: impl std::fmt::Display) -> Self {
        RecordError::Write {
            path: path.to_path_buf(),
            reason: reason.to_string(),
        }
    }
}

/// ENOSPC (or EDQUOT, a full quota).
pub(crate) fn is_disk_full(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded
    ) || matches!(e.raw_os_error(), Some(28) | Some(122))
}
