//! The JSON documents: the run description, the periodic measurement, the run end and the gaps
//! of a recovered file (their JSON schemas are in `schemas.rs`).

use serde::{Deserialize, Serialize};

/// The run description: everything needed to re-run or re-analyse the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDescription {
    /// Always [`crate::format::FORMAT_NAME`] ("helfand-recording"): what marks the file as a
    /// helfand recording.
    pub format: String,
    /// The format version the file was written in ([`crate::FORMAT_VERSION`] today).
    pub format_version: u32,
    /// The helfand crate version that wrote it.
    pub helfand_version: String,
    /// Number of disks N.
    pub n: usize,
    /// Packing fraction ν = N π σ² / (4 L_x L_y), as asked for (it matches the box to 1e-9).
    pub nu: f64,
    /// The start lattice, stored as its name ("square", "triangular"); an unknown name makes the
    /// run description unreadable (a one-line error), not a silent square start.
    pub lattice: helfand_engine::Lattice,
    /// Seed of the initial state ([`rng`](Self::rng) says which generator).
    pub seed: u64,
    /// `[columns, rows]` of a triangular start given explicitly (`SystemConfig::cells`); absent
    /// when the start chose its own (the box then says which), so older files read unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<[usize; 2]>,
    /// The random number generator behind the seed ([`helfand_engine::RNG_NAME`]), so a seed means
    /// the same thing forever.
    pub rng: String,
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// Disk diameter σ: 1 (reduced units).
    pub sigma: f64,
    /// Disk mass m: 1 (reduced units).
    pub mass: f64,
    /// k_BT of the initial velocities: 1 (reduced units).
    #[serde(rename = "k_B_T")]
    pub k_b_t: f64,
    /// Interval of the periodic measurements (simulated time), if any.
    pub sample_dt: Option<f64>,
    /// Collisions of the equilibration phase before the measurement.
    pub equilibration_collisions: u64,
    /// Length of the measurement phase as a number of collisions (else `measure_time`).
    pub measure_collisions: Option<u64>,
    /// Length of the measurement phase as simulated time (else `measure_collisions`).
    pub measure_time: Option<f64>,
    /// Whether the equilibration phase is in the file too (else it starts at the measurement).
    pub record_equilibration: bool,
    /// Interval of the periodic snapshots (simulated time), if any.
    pub snapshot_every: Option<f64>,
    /// Largest number of events in one collision batch.
    pub batch_size: u32,
    /// Enskog predictions with Henderson's g₂ at `nu`.
    pub enskog: helfand_engine::theory::Enskog,
    /// The recording this run continues (`simulate --resume`); absent for a run from its
    /// initial state, so older files read unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<ParentRun>,
}

/// Where a resumed run starts: its parent recording and the state it continues from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParentRun {
    /// The parent recording's file name, as it was given.
    pub file: String,
    /// The parent's end: the event index of this run's first collision.
    pub event_index: u64,
    /// The parent's end time (simulated), this run's start.
    pub time: f64,
    /// `checkpoint`: continued from the parent's engine checkpoint, so the collisions are
    /// exactly those the parent run would have gone on with; `snapshot`: started afresh from the
    /// parent's last snapshot (the parent has no checkpoint), a new trajectory of that state;
    /// `branch`: the parent's last positions with new velocities from this run's seed.
    pub continuation: Continuation,
    /// The parent's run description had its own parent (a chain of resumed runs): its file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grandparent: Option<String>,
}

/// How a resumed run continues its parent ([`ParentRun::continuation`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Continuation {
    /// From the parent's engine checkpoint: exactly the collisions the parent would have gone on
    /// with.
    Checkpoint,
    /// From the parent's last snapshot (it has no checkpoint): a new trajectory of that state.
    Snapshot,
    /// The parent's last positions with velocities drawn afresh from this run's seed
    /// (`simulate --resume REC --branch-seed S`): an independent trajectory.
    Branch,
}

/// One periodic measurement (JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Simulated time of the measurement.
    pub time: f64,
    /// Collisions since the start of the run (both phases).
    pub collisions: u64,
    /// Collisions since the start of the measurement phase.
    pub measurement_collisions: u64,
    /// Total kinetic energy Σ m|v|²/2 (conserved: N k_BT).
    pub kinetic_energy: f64,
    /// Total momentum Σ m v (conserved: zero for an initial state).
    pub momentum: XY,
    /// Z = P/(n k_BT) from the virial since the start of the measurement phase (null at its start).
    pub z_running: Option<f64>,
    /// The Helfand moments since the start of the measurement phase.
    pub helfand: HelfandMoments,
}

/// A 2-vector in JSON as `{"x": …, "y": …}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XY {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
}

/// Kinetic part (time integral of the rate) and collisional part (sum of jumps) of one moment,
/// both zero at the start of the measurement phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Parts {
    /// Time integral of the moment's kinetic rate.
    pub kinetic: f64,
    /// Sum of the moment's collisional jumps.
    pub collisional: f64,
}

/// The Helfand moments of `docs/physics-notes.md` (m = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HelfandMoments {
    /// rate Σ v_x v_y, jump (x_ij δv_y,i + y_ij δv_x,i)/2 (= y_ij δv_x,i for δv_i ∥ r_ij)
    pub shear_xy: Parts,
    /// rate Σ (v_x² − v_y²)/2, jump (x_ij δv_x,i − y_ij δv_y,i)/2
    pub shear_xx_yy: Parts,
    /// raw trace: rate Σ |v|²/2, jump r_ij·δv_i/2 (the analyser subtracts the mean P V t)
    pub bulk_trace: Parts,
    /// rate Σ v_x e, jump x_ij δe_i (e = |v|²/2)
    pub heat_x: Parts,
    /// rate Σ v_y e, jump y_ij δe_i
    pub heat_y: Parts,
}

/// Why a recording ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The run plan was completed.
    Completed,
    /// Stopped by SIGINT/SIGTERM (or an observer) before the plan was complete.
    Interrupted,
    /// The simulation failed or the recorder was dropped without a final state.
    Aborted,
    /// Written by `helfand recover` from a truncated recording.
    Recovered,
}

/// What the recording holds, written at its end (JSON, also as metadata).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEnd {
    /// Why the recording ended.
    pub reason: EndReason,
    /// Collision events in the file.
    pub events: u64,
    /// Index of the first recorded event (events = end − first, unless the file has
    /// [`gaps`](Self::gaps)); `None` without events.
    pub first_event: Option<u64>,
    /// Index one past the last recorded event; `None` without events.
    pub end_event: Option<u64>,
    /// Simulated time of the first recorded event.
    pub first_event_time: Option<f64>,
    /// Simulated time of the last recorded event.
    pub last_event_time: Option<f64>,
    /// Time of the first snapshot.
    pub start_time: Option<f64>,
    /// Time of the last snapshot.
    pub end_time: Option<f64>,
    /// Collision batch messages in the file.
    pub batches: u64,
    /// Snapshot messages in the file.
    pub snapshots: u64,
    /// Measurement messages in the file.
    pub measurements: u64,
    /// Events whose dv_factor reproduces the engine's dv_i only to about one ulp.
    pub dv_inexact: u64,
    /// Only in a file written by `helfand recover` from a damaged one: where events were lost,
    /// in file order. Each gap ends at a snapshot from which the next segment of the file starts
    /// (FORMAT.md §6.1). Absent (empty) in every other file, so their bytes do not change.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gaps: Vec<Gap>,
}

/// Events lost in a recovered file: the file continues from the snapshot at event `to_event`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// The first lost event: one past the last event kept before the gap; `None` when nothing
    /// before the gap was kept (the file's beginning was lost).
    pub from_event: Option<u64>,
    /// Time of the last event or snapshot kept before the gap, if any.
    pub from_time: Option<f64>,
    /// Event index of the snapshot the next segment starts from (its first event, if it has any).
    pub to_event: u64,
    /// Time of that snapshot.
    pub to_time: f64,
}

impl Gap {
    /// Events lost in the gap (`None` when the file's beginning was lost: unknown).
    pub fn lost_events(&self) -> Option<u64> {
        self.from_event.map(|f| self.to_event.saturating_sub(f))
    }

    /// One line saying what was lost.
    pub fn describe(&self) -> String {
        match (self.from_event, self.from_time) {
            (Some(f), Some(t)) => format!(
                "events {f}..{} lost (t = {t} to {}); continues from the snapshot at t = {}",
                self.to_event, self.to_time, self.to_time
            ),
            (Some(f), None) => format!(
                "events {f}..{} lost; continues from the snapshot at t = {}",
                self.to_event, self.to_time
            ),
            _ => format!(
                "the beginning was lost; the file starts from the snapshot at t = {} (event {})",
                self.to_time, self.to_event
            ),
        }
    }
}
