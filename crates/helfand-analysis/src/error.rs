//! Errors of the analysis.

use helfand_engine::text::shortest;

/// Why an analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("invalid snapshot: {0}")]
    Snapshot(String),
    #[error("invalid option {option}: {reason}")]
    Option {
        option: &'static str,
        reason: String,
    },
    #[error("collision #{index} (t = {time}) is invalid: {reason}")]
    Collision {
        index: u64,
        time: f64,
        reason: String,
    },
    #[error("end time {end} is before the last event at t = {last}, or so far after it that the recording's times must be damaged")]
    EndTime { end: f64, last: f64 },
    #[error("{coefficient}: fit window {}..{} t_E holds {points} lag(s) with data; need at least 3 (recording of {duration_te:.1} t_E; choose another --fit-window or record longer)", shortest(*.from), shortest(*.to))]
    FitWindow {
        coefficient: &'static str,
        from: f64,
        to: f64,
        points: usize,
        duration_te: f64,
    },
    #[error("cannot combine analyses: {0}")]
    Combine(String),
    /// A stop flag (SIGINT/SIGTERM) was set during the replay; what was replayed is dropped.
    #[error("the analysis was stopped before the end of the run (interrupted)")]
    Interrupted,
}
