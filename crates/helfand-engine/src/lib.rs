//! Event-driven molecular dynamics of elastic hard disks in a periodic box.
//!
//! Reduced units throughout: disk diameter σ = 1, mass m = 1, k_BT = 1. The engine does no I/O;
//! everything it does leaves through an [`Observer`]: one [`Collision`] record per executed
//! collision, sample calls at fixed times and phase boundaries.
//!
//! The collision stream's physics lives here once, for the engine, the recorder and the analysis:
//! [`moments`] (Helfand components, kinetic rates, collisional jumps, the virial pressure / Z
//! accumulator) and [`FreeFlight`] (replaying a [`Snapshot`] collision by collision, with
//! configurations at any later time).
//!
//! ```
//! use helfand_engine::{run, Lattice, Measure, RunPlan, Simulation, SystemConfig};
//! let config = SystemConfig { n: 100, nu: 0.3, lattice: Lattice::Square, seed: 1, cells: None };
//! let mut sim = Simulation::new(&config).unwrap();
//! let plan = RunPlan { equilibrate_collisions: 1000, measure: Measure::Collisions(5000), sample_dt: None };
//! let outcome = run(&mut sim, &plan, &mut ()).unwrap();
//! assert_eq!(outcome.measured_collisions, 5000);
//! ```

#![deny(missing_docs)]

pub mod clock;
mod compress;
mod config;
mod error;
mod flight;
pub mod measure;
mod memory;
pub mod moments;
mod observer;
pub mod queue;
mod run;
mod sim;
mod state;
pub mod text;
pub mod theory;

pub use clock::{Clock, Interval};
pub use compress::{compress, Compressed, CompressionPlan};
pub use config::{
    maxwell_boltzmann, nearest_triangular_n, triangular_aspect, triangular_cells, InitialState,
    Lattice, SystemConfig, MAX_TRIANGULAR_ASPECT, MIN_PACKING, RNG_NAME,
};
pub use error::{EngineError, ObserverError};
pub use flight::{Deviation, FlightDisk, FreeFlight, SnapshotError};
pub use observer::{
    Collision, Control, MeasurementTape, Observer, ObserverResult, Phase, StopOnFlag,
};
pub use queue::{CalendarQueue, EventQueue, HeapQueue, ReferenceQueue};
pub use run::{collisions_for, run, Measure, RunOutcome, RunPlan};
#[cfg(feature = "scan-counts")]
pub use sim::scan_counts;
pub use sim::{
    estimated_memory_bytes, pair_collision_time, Advanced, Checkpoint, EngineOptions,
    EventCounters, Limit, SampleClock, Simulation, POLL_EVERY_EVENTS,
};
pub use sim::{DomainQueue, DomainRun, EdgeOrder, OnConflict, MIN_DOMAIN_CELLS};
pub use state::{Neumaier, Snapshot, State};
