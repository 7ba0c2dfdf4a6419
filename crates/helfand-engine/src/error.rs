//! Errors of the engine. Every inconsistency names the disks and the simulated time.

use std::error::Error;

/// What an observer returns when it fails; wrapped into [`EngineError::Observer`].
pub type ObserverError = Box<dyn Error + Send + Sync>;

#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A configuration value is out of range. `field` names the [`crate::SystemConfig`] field
    /// (`n`, `nu`); front ends map it to their own names (the CLI to `--n`, `--nu`).
    #[error("invalid {field}: {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    #[error("disks {i} and {j} overlap by {overlap:.3e} sigma at t = {time}")]
    Overlap {
        i: u32,
        j: u32,
        time: f64,
        overlap: f64,
    },
    #[error(
        "disks {i} and {j} were scheduled to collide at t = {time} but are {distance} sigma apart"
    )]
    NotInContact {
        i: u32,
        j: u32,
        time: f64,
        distance: f64,
    },
    #[error("event time for disk {i} is not a finite time after t = {time} (got {event_time})")]
    BadEventTime { i: u32, time: f64, event_time: f64 },
    #[error("no further event can happen after t = {time} (are all disks at rest?)")]
    NoEvents { time: f64 },
    #[error("simulation stalled: {events} events at t = {time} without time advancing (last disks {i} and {j})")]
    Stalled {
        events: u64,
        time: f64,
        i: u32,
        j: u32,
    },
    #[error("observer failed: {0}")]
    Observer(#[source] ObserverError),
}

impl EngineError {
    pub(crate) fn config(field: &'static str, reason: impl Into<String>) -> Self {
        EngineError::InvalidConfig {
            field,
            reason: reason.into(),
        }
    }
}
