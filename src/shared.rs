//! What more than one command needs, in one place (commands never import each other): where a
//! recording named on the command line is and where `--record` puts one, the SIGINT/SIGTERM flag
//! (which stops any run, recorded or not, through [`helfand_engine::StopOnFlag`]), the CPU clock
//! of the benchmarks, numbers printed short, the frame times of `structure` and `view` and the
//! clock they place frames with.

use crate::args::{non_negative, positive};
use anyhow::{bail, Context, Result};
use clap::Args;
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

/// CPU time of this thread, so other processes on the machine do not count; wall time since
/// `fallback` where that is unavailable.
pub fn cpu_seconds(fallback: std::time::Instant) -> f64 {
    helfand_record::thread_cpu_seconds().unwrap_or_else(|| fallback.elapsed().as_secs_f64())
}

/// Frames every this many t_E when neither `--every` nor `--every-abs` is given: a default run of
/// N = 4096 at ν = 0.72 (1000 collisions per disk, ~1400 t_E) gives 706 frames, a 53 MB .rrd
/// (~75 KB a frame: f32 positions, colours and the collision rings).
#[cfg(feature = "viz")]
pub const DEFAULT_VIEW_EVERY_TE: f64 = 2.0;

/// The one line that `view` and `simulate --view` print when the binary has no viewer.
#[cfg(not(feature = "viz"))]
pub const BUILD_HINT: &str = "this helfand was built without the Rerun viewer; rebuild with `cargo build --release --features viz` (Rerun takes ~12 min to build the first time)";

/// A float in its shortest round-trip form, with an exponent when it is very large or small
/// (1e-9, 0.05, 37, 1e7).
pub use helfand_engine::text::shortest;

/// A value computed from what the user gave (a time in t_E converted to absolute time and back)
/// in its shortest form after rounding to 12 significant digits, so the round-off of the
/// conversion does not show: 1.0000000000000002 prints as 1, 0.30000000000000004 as 0.3.
pub fn shortest_12(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    shortest(format!("{x:.11e}").parse().unwrap_or(x))
}

/// Which configurations of a recording to rebuild (`structure` and `view`): a frame every
/// `--every` from `--from` to `--to`, in Enskog mean free times t_E after the measurement start,
/// or their `-abs` twins in absolute simulated time.
#[derive(Args, Debug, Clone, Default)]
pub struct FrameTimes {
    /// A frame every this many Enskog mean free times t_E [default: 10 for structure, 2 for view].
    #[arg(long = "every", value_name = "T_E", value_parser = positive, conflicts_with = "every_abs", allow_negative_numbers = true)]
    pub every_te: Option<f64>,
    /// A frame every this much absolute simulated time instead.
    #[arg(long, value_name = "T", value_parser = positive, allow_negative_numbers = true)]
    pub every_abs: Option<f64>,
    /// First frame this many t_E after the measurement start [default: 0].
    #[arg(long = "from", value_name = "T_E", value_parser = non_negative, conflicts_with = "from_abs", allow_negative_numbers = true)]
    pub from_te: Option<f64>,
    /// First frame this much absolute time after the measurement start instead.
    #[arg(long, value_name = "T", value_parser = non_negative, allow_negative_numbers = true)]
    pub from_abs: Option<f64>,
    /// No frame later than this many t_E after the measurement start [default: the end].
    #[arg(long = "to", value_name = "T_E", value_parser = non_negative, conflicts_with = "to_abs", allow_negative_numbers = true)]
    pub to_te: Option<f64>,
    /// No frame later than this much absolute time after the measurement start instead.
    #[arg(long, value_name = "T", value_parser = non_negative, allow_negative_numbers = true)]
    pub to_abs: Option<f64>,
}

impl FrameTimes {
    /// True if any of the six options was given.
    pub fn any_given(&self) -> bool {
        [self.every_te, self.every_abs, self.from_te, self.from_abs]
            .iter()
            .chain([&self.to_te, &self.to_abs])
            .any(Option::is_some)
    }

    /// The frame interval in absolute time; `default_te` t_E when neither option is given.
    pub fn every(&self, default_te: f64, t_e: f64) -> f64 {
        self.every_abs
            .unwrap_or(self.every_te.unwrap_or(default_te) * t_e)
    }

    /// The first and the last frame time after the measurement start, in absolute time, within
    /// a recording whose measurement lasts `span`: `--from` past the end, or `--to` before
    /// `--from`, is an error (no option is silently clamped; `--to` past the end means the end).
    pub fn span(&self, span: f64, t_e: f64) -> Result<(f64, f64)> {
        let from = self
            .from_abs
            .or(self.from_te.map(|x| x * t_e))
            .unwrap_or(0.0);
        let to = self.to_abs.or(self.to_te.map(|x| x * t_e));
        check_frame_span(from, to, span, t_e)
    }
}

/// See [`FrameTimes::span`].
pub fn check_frame_span(from: f64, to: Option<f64>, span: f64, t_e: f64) -> Result<(f64, f64)> {
    if from > span {
        bail!(
            "--from is {} t_E after the measurement start, past the recording's end ({} t_E)",
            shortest_12(from / t_e),
            shortest_12(span / t_e)
        );
    }
    let last = to.map_or(span, |t| t.min(span));
    if last < from {
        bail!("--to is before --from");
    }
    Ok((from, last))
}

/// The clock of a recording's measurement-start snapshot ([`helfand_engine::Clock::of_snapshot`]:
/// t_E as in `analyse`, Henderson's g₂ at the recording's ν, scaled with √(k_BT)). Shared by
/// `structure` and `view`, so both place their frames alike.
pub fn recording_clock(
    start: &helfand_engine::Snapshot,
    path: &std::path::Path,
) -> Result<helfand_engine::Clock> {
    helfand_engine::Clock::of_snapshot(start)
        .with_context(|| format!("{}: all disks are at rest", path.display()))
}

/// How `view` and `simulate --view` colour the disks (mapped onto `helfand_viz::Colouring`; here,
/// outside the `viz` feature, so `simulate`'s flags are the same in every build).
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ViewColour {
    /// Bond-orientational order ψ₆: hue arg ψ₆, brightness |ψ₆| (as `structure --png`).
    #[default]
    Psi6,
    /// Local packing fraction (π/4)/(Voronoi cell area): blue (≤ 0.55) to red (≥ 0.85).
    Density,
}

#[cfg(feature = "viz")]
impl From<ViewColour> for helfand_viz::Colouring {
    fn from(c: ViewColour) -> Self {
        match c {
            ViewColour::Psi6 => helfand_viz::Colouring::Psi6,
            ViewColour::Density => helfand_viz::Colouring::Density,
        }
    }
}
