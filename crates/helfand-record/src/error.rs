//! Typed errors of recording, reading, verifying and recovering.

use std::path::PathBuf;

/// What went wrong with a recording; every variant names the file, and its message says what a
/// user can do about it (`helfand recover`, upgrade, another path).
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The operating system refused a read or write of `path`.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{path} is not an MCAP file (it does not start with the MCAP magic bytes)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// An MCAP file of another profile, or without a helfand run description.
    #[error("{path} is an MCAP file but not a helfand recording ({reason})")]
    NotHelfand {
        /// The file.
        path: PathBuf,
        /// What it lacks (the profile it has, the missing `format` field).
        reason: String,
    },
    /// A recording of a newer format version than this build reads.
    #[error("{path} uses recording format version {found}; this helfand reads versions up to {supported} (upgrade helfand)")]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// The run description's `format_version`.
        found: u32,
        /// The newest version this build reads ([`crate::FORMAT_VERSION`]).
        supported: u32,
    },
    /// The file ends early (a killed run, a cut copy); what is complete can be recovered.
    #[error("{path} is truncated ({reason}; {file_bytes} bytes): {recoverable_events} complete collision events are recoverable with `helfand recover`")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Where the file stops (the record that is cut).
        reason: String,
        /// Collision events in the complete chunks before the cut.
        recoverable_events: u64,
        /// The file's length, bytes.
        file_bytes: u64,
    },
    /// A stored CRC-32 does not match the bytes it covers: the file is corrupt.
    #[error("{path}: checksum mismatch in {what} (stored {stored:08x}, computed {computed:08x}); the file is corrupt: `helfand recover` saves its intact chunks")]
    ChecksumMismatch {
        /// The file.
        path: PathBuf,
        /// The part checked ("the data section", "chunk 3", …).
        what: String,
        /// The CRC-32 written in the file.
        stored: u32,
        /// The CRC-32 of the bytes read.
        computed: u32,
    },
    /// A recovered file with lost events after the snapshot a replay would start from.
    #[error("{path} was recovered around damage and has a gap after its starting snapshot ({gap}); a replay does not bridge a gap (the time series would jump over the lost events), so it is refused: `helfand info` lists the segments, `helfand verify` checks each")]
    Gap {
        /// The file.
        path: PathBuf,
        /// The gap, as [`crate::Gap::describe`] says it.
        gap: String,
    },
    /// The snapshot a replay starts from (the measurement start, or any) is not in the file.
    #[error("{path} has no {what} to replay from")]
    NoStartSnapshot {
        /// The file.
        path: PathBuf,
        /// The snapshot asked for ("measurement-start snapshot", …).
        what: &'static str,
    },
    /// The file is a helfand recording but its contents break the format (FORMAT.md).
    #[error("{path}: malformed recording: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The rule broken, in one line.
        reason: String,
    },
    /// The output path exists and overwriting was not asked for.
    #[error("{path} already exists (not overwritten)")]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
    /// The writer refused its options or its input (before or while writing `path`).
    #[error("writing {path}: {reason}")]
    Write {
        /// The file being written.
        path: PathBuf,
        /// What was refused.
        reason: String,
    },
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
