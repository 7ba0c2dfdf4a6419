//! Shared helpers: record an engine run in memory (snapshot at the start of the measurement phase
//! plus every collision of that phase), the way a recording would.
#![allow(dead_code)]

use helfand_engine::{
    run, Collision, Control, Lattice, Measure, Observer, ObserverError, ObserverResult, Phase,
    RunPlan, Simulation, Snapshot, State, SystemConfig,
};

#[derive(Default)]
pub struct Recorder {
    pub snapshot: Option<Snapshot>,
    pub collisions: Vec<Collision>,
    pub end: f64,
}

impl Observer for Recorder {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            self.snapshot = Some(state.snapshot());
        }
        Ok(Control::Continue)
    }
    fn collision(&mut self, c: &Collision, _: &State) -> ObserverResult {
        if self.snapshot.is_some() {
            self.collisions.push(*c);
        }
        Ok(Control::Continue)
    }
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        self.end = state.time();
        Ok(())
    }
}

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
    };
    let mut sim = Simulation::new(&config).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let plan = RunPlan {
        equilibrate_collisions: equilibrate,
        measure: Measure::Collisions(measure),
        sample_dt: None,
    };
    let mut rec = Recorder::default();
    run(&mut sim, &plan, &mut rec).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    Recording {
        snapshot: rec.snapshot.expect("measurement phase"),
        collisions: rec.collisions,
        end: rec.end,
    }
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}
