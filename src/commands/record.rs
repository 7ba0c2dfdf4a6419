//! `--record` support for `helfand simulate`: where the file goes, and the SIGINT/SIGTERM flag
//! (which stops any run, recorded or not, through [`helfand_engine::StopOnFlag`]).

use anyhow::{bail, Context, Result};
use helfand_record::RecordingStats;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Folder that bare recording file names go into.
pub const RECORDINGS_DIR: &str = "recordings";

/// A bare file name goes into `recordings/` (created if needed); any path with a folder is used as
/// given. A folder is refused: `--record` names one file (`--record-dir` is for several).
pub fn resolve_path(path: &Path) -> Result<PathBuf> {
    if path.is_dir() {
        bail!(
            "--record {} is a folder; --record names one FILE.mcap (a folder of trajectories is --record-dir DIR with --trajectories K)",
            path.display()
        );
    }
    let bare = path.parent().is_none_or(|p| p.as_os_str().is_empty());
    let path = if bare {
        Path::new(RECORDINGS_DIR).join(path)
    } else {
        path.to_path_buf()
    };
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create folder {}", dir.display()))?;
    }
    Ok(path)
}

/// A folder for several recordings, used as given (unlike a bare file name), created if needed.
pub fn resolve_dir(dir: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;
    Ok(dir.to_path_buf())
}

/// Where a recording named on the command line is: as given, or for a bare file name that is not
/// in the current folder, in `recordings/` (where `simulate --record NAME` puts it).
pub fn find_recording(path: &Path) -> PathBuf {
    let bare = path.parent().is_none_or(|p| p.as_os_str().is_empty());
    let in_recordings = Path::new(RECORDINGS_DIR).join(path);
    if bare && !path.exists() && in_recordings.exists() {
        in_recordings
    } else {
        path.to_path_buf()
    }
}

/// The flag set by SIGINT/SIGTERM/SIGHUP (the handler is installed once per process, also when
/// several trajectories start recording at the same time).
pub fn stop_flag() -> Result<Arc<AtomicBool>> {
    static FLAG: OnceLock<Result<Arc<AtomicBool>, String>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let handler_flag = flag.clone();
        ctrlc::set_handler(move || handler_flag.store(true, Ordering::Relaxed))
            .map(|()| flag)
            .map_err(|e| format!("cannot install the SIGINT/SIGTERM handler: {e}"))
    })
    .clone()
    .map_err(anyhow::Error::msg)
}

pub fn summary_json(stats: &RecordingStats) -> serde_json::Value {
    serde_json::json!({
        "path": stats.path.display().to_string(),
        "bytes": stats.bytes,
        "collisions": stats.end.events,
        "snapshots": stats.end.snapshots,
        "bytes_per_collision": stats.bytes_per_collision(),
        "end_reason": stats.end.reason,
    })
}
