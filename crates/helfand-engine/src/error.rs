//! Errors of the engine. Every inconsistency names the disks and the simulated time.

use std::error::Error;

/// What an observer returns when it fails; wrapped into [`EngineError::Observer`].
pub type ObserverError = Box<dyn Error + Send + Sync>;

/// Why the engine refused a configuration or stopped a run. The physical inconsistencies
/// (overlap, a contact that is not one, a bad event time, a stall) mean the trajectory cannot be
/// trusted from that point; each names the disks and the simulated time.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A configuration value is out of range. `field` names the [`crate::SystemConfig`] field
    /// (`n`, `nu`); front ends map it to their own names (the CLI to `--n`, `--nu`).
    #[error("invalid {field}: {reason}")]
    InvalidConfig {
        /// The [`crate::SystemConfig`] field (`n`, `nu`, `cells`, …).
        field: &'static str,
        /// What is wrong with its value, in one line.
        reason: String,
    },
    /// Two disks overlap by more than the tolerance (1e-9 σ).
    #[error("disks {i} and {j} overlap by {overlap:.3e} sigma at t = {time}")]
    Overlap {
        /// One disk.
        i: u32,
        /// The other disk.
        j: u32,
        /// Simulated time.
        time: f64,
        /// σ − distance, σ.
        overlap: f64,
    },
    /// A predicted collision found the pair not at contact distance σ.
    #[error(
        "disks {i} and {j} were scheduled to collide at t = {time} but are {distance} sigma apart"
    )]
    NotInContact {
        /// One disk.
        i: u32,
        /// The other disk.
        j: u32,
        /// Simulated time of the predicted collision.
        time: f64,
        /// Their distance then, σ.
        distance: f64,
    },
    /// A predicted event time is NaN, infinite or in the past.
    #[error("event time for disk {i} is not a finite time after t = {time} (got {event_time})")]
    BadEventTime {
        /// The disk.
        i: u32,
        /// Simulated time now.
        time: f64,
        /// The event time predicted.
        event_time: f64,
    },
    /// The event queue is empty: nothing moves (every velocity zero).
    #[error("no further event can happen after t = {time} (are all disks at rest?)")]
    NoEvents {
        /// Simulated time now.
        time: f64,
    },
    /// More than 10⁶ + 100 N events at one instant without time advancing: an endless cascade
    /// (round-off in a corrupted state), reported instead of looped on.
    #[error("simulation stalled: {events} events at t = {time} without time advancing (last disks {i} and {j})")]
    Stalled {
        /// Events executed at that instant.
        events: u64,
        /// The instant (simulated time).
        time: f64,
        /// A disk of the last event.
        i: u32,
        /// The other disk of the last event.
        j: u32,
    },
    /// The domain-local prototype executed events out of global order whose footprints overlap
    /// (`Simulation::advance_domains`): the trajectory is no longer the global order's from
    /// disk `i`'s event at `time` on, so the run stops.
    #[error("domain-local order broken: disk {i}'s event at t = {time} reads cells an event at t = {later} already changed")]
    OutOfOrder {
        /// The disk whose event came too late.
        i: u32,
        /// Simulated time of that event.
        time: f64,
        /// Simulated time of the latest event that had already touched its cells.
        later: f64,
    },
    /// An observer returned an error; the run stops there.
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
