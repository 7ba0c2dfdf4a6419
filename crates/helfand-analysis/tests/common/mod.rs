//! Shared helpers: record an engine run in memory (snapshot at the start of the measurement phase
//! plus every collision of that phase), the way a recording would.
#![allow(dead_code)]

use helfand_engine::{
    run, Collision, Lattice, Measure, MeasurementTape, RunPlan, Simulation, Snapshot, SystemConfig,
};

pub struct Recording {
    pub snapshot: Snapshot,
    pub collisions: Vec<Collision>,
    pub end: f64,
}

pub fn record(
    n: usize,
    nu: f64,
    lattice: Lattice,
    seed: u64,
    equilibrate: u64,
    measure: u64,
) -> Recording {
    let config = SystemConfig {
        n,
        nu,
        lattice,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let plan = RunPlan {
        equilibrate_collisions: equilibrate,
        measure: Measure::Collisions(measure),
        sample_dt: None,
    };
    let mut tape = MeasurementTape::new();
    run(&mut sim, &plan, &mut tape).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    Recording {
        snapshot: tape.start.expect("measurement phase"),
        collisions: tape.collisions,
        end: tape.end.expect("the run ended"),
    }
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// The shared synthetic collision stream.
#[allow(unused_imports)]
pub use helfand_test_support::synthetic_stream as synthetic;
