//! Errors of the analysis.

use helfand_engine::text::shortest;

/// Why an analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// The starting snapshot cannot start a replay (its reason).
    #[error("invalid snapshot: {0}")]
    Snapshot(String),
    /// An analysis option is out of range.
    #[error("invalid option {option}: {reason}")]
    Option {
        /// The [`crate::AnalysisOptions`] field (front ends map it to their flag).
        option: &'static str,
        /// What is wrong with its value.
        reason: String,
    },
    /// A collision of the stream does not fit the replayed state (bad disks, time going back).
    #[error("collision #{index} (t = {time}) is invalid: {reason}")]
    Collision {
        /// Its index in the stream.
        index: u64,
        /// Its time.
        time: f64,
        /// What does not fit.
        reason: String,
    },
    /// The end time given to the replay does not follow its last event.
    #[error("end time {end} is before the last event at t = {last}, or so far after it that the recording's times must be damaged")]
    EndTime {
        /// The end time given.
        end: f64,
        /// Time of the last event replayed.
        last: f64,
    },
    /// A user's fit window holds fewer than 3 lags with data.
    #[error("{coefficient}: fit window {}..{} t_E holds {points} lag(s) with data; need at least 3 (recording of {duration_te:.1} t_E; choose another --fit-window or record longer)", shortest(*.from), shortest(*.to))]
    FitWindow {
        /// The coefficient's key.
        coefficient: &'static str,
        /// Start of the window, t_E.
        from: f64,
        /// End of the window, t_E.
        to: f64,
        /// Lags with data inside it.
        points: usize,
        /// Length of the recording's measurement, t_E.
        duration_te: f64,
    },
    /// Analyses that cannot be combined (different states or options, or none).
    #[error("cannot combine analyses: {0}")]
    Combine(String),
    /// A stop flag (SIGINT/SIGTERM) was set during the replay; what was replayed is dropped.
    #[error("the analysis was stopped before the end of the run (interrupted)")]
    Interrupted,
}
