//! Inconsistent input and failing observers are reported as errors, never panics.

mod common;

use helfand_engine::{
    run, Collision, Control, EngineError, EngineOptions, InitialState, Limit, Measure, Observer,
    ObserverResult, RunPlan, Simulation, State, StopOnFlag,
};
use std::sync::atomic::{AtomicBool, Ordering};

fn state(positions: Vec<[f64; 2]>, velocities: Vec<[f64; 2]>) -> InitialState {
    InitialState {
        box_size: [10.0, 10.0],
        positions,
        velocities,
    }
}

#[test]
fn overlapping_start_names_the_disks() {
    let init = state(vec![[1.0, 1.0], [5.0, 5.0], [5.5, 5.0]], vec![[0.0; 2]; 3]);
    let err = Simulation::<helfand_engine::HeapQueue>::from_state(&init, EngineOptions::default())
        .unwrap_err();
    match err {
        EngineError::Overlap { i, j, .. } => assert_eq!((i.min(j), i.max(j)), (1, 2)),
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn non_finite_and_too_small_boxes_are_rejected() {
    let init = state(vec![[1.0, 1.0], [f64::NAN, 5.0]], vec![[0.0; 2]; 2]);
    assert!(
        Simulation::<helfand_engine::HeapQueue>::from_state(&init, EngineOptions::default())
            .is_err()
    );
    let mut init = state(vec![[0.5, 0.5], [1.5, 1.5]], vec![[0.0; 2]; 2]);
    init.box_size = [1.9, 10.0];
    let e = Simulation::<helfand_engine::HeapQueue>::from_state(&init, EngineOptions::default())
        .unwrap_err();
    assert!(e.to_string().contains("2 sigma"), "{e}");
}

#[test]
fn disks_at_rest_report_no_events_instead_of_hanging() {
    let init = state(vec![[1.0, 1.0], [5.0, 5.0]], vec![[0.0; 2]; 2]);
    let mut sim: Simulation = Simulation::from_state(&init, EngineOptions::default()).unwrap();
    let e = sim
        .advance(Limit::Collisions(1), None, &mut ())
        .unwrap_err();
    assert!(matches!(e, EngineError::NoEvents { .. }), "{e}");
    // with a time limit, resting disks are simply at rest until then
    sim.advance(Limit::Until(5.0), None, &mut ()).unwrap();
    assert_eq!(sim.state().time(), 5.0);
}

struct FailAfter(u32);
impl Observer for FailAfter {
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        self.0 -= 1;
        if self.0 == 0 {
            return Err("disk full".into());
        }
        Ok(Control::Continue)
    }
}

struct StopAfter(u32);
impl Observer for StopAfter {
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        self.0 -= 1;
        Ok(if self.0 == 0 {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}

fn gas() -> Simulation {
    let config = helfand_engine::SystemConfig {
        n: 100,
        nu: 0.3,
        lattice: helfand_engine::Lattice::Square,
        seed: 1,
        cells: None,
    };
    Simulation::new(&config).unwrap()
}

#[test]
fn observer_errors_end_the_run_with_their_message() {
    let mut sim = gas();
    let e = sim
        .advance(Limit::Collisions(1000), None, &mut FailAfter(10))
        .unwrap_err();
    assert!(e.to_string().contains("disk full"), "{e}");
    assert_eq!(sim.state().collisions(), 10);
}

#[test]
fn observers_can_stop_the_run() {
    let mut sim = gas();
    let r = sim
        .advance(Limit::Collisions(1000), None, &mut StopAfter(7))
        .unwrap();
    assert_eq!(r, helfand_engine::Advanced::StoppedByObserver);
    assert_eq!(sim.state().collisions(), 7);
}

/// Sets a shared flag at its `k`-th collision, as a signal handler would at some instant.
struct SetFlagAt<'a>(u64, &'a AtomicBool);
impl Observer for SetFlagAt<'_> {
    fn collision(&mut self, _: &Collision, state: &State) -> ObserverResult {
        if state.collisions() == self.0 {
            self.1.store(true, Ordering::Relaxed);
        }
        Ok(Control::Continue)
    }
}

#[test]
fn a_set_stop_flag_ends_the_run_within_one_poll_interval() {
    let plan = RunPlan {
        equilibrate_collisions: 1000,
        measure: Measure::Collisions(1_000_000),
        sample_dt: None,
    };
    // an unset flag changes nothing
    let flag = AtomicBool::new(false);
    let mut sim = gas();
    let short = RunPlan {
        measure: Measure::Collisions(20_000),
        ..plan
    };
    let outcome = run(&mut sim, &short, &mut StopOnFlag::new(&flag)).unwrap();
    assert!(!outcome.stopped_early);
    assert_eq!(sim.state().collisions(), 21_000);
    // set in the measurement phase: stops at the next poll, finished is still called
    let mut sim = gas();
    let at = 10_000;
    let mut observers = (SetFlagAt(at, &flag), StopOnFlag::new(&flag));
    let outcome = run(&mut sim, &plan, &mut observers).unwrap();
    assert!(outcome.stopped_early);
    let ran = sim.state().collisions();
    assert!(
        ran >= at && ran <= at + StopOnFlag::POLL_EVERY as u64,
        "stopped after {ran} collisions, flag set at {at}"
    );
    // set before the run: not a single collision of the measurement phase
    let mut sim = gas();
    let outcome = run(&mut sim, &plan, &mut StopOnFlag::new(&flag)).unwrap();
    assert!(outcome.stopped_early);
    assert_eq!(sim.state().collisions(), 0);
}

#[test]
fn a_set_stop_flag_ends_a_dilute_run_within_one_poll_interval_of_events() {
    // ν = 1e-6: a disk crosses hundreds of cells between two collisions, so a flag read only
    // at collisions (every 4096 of them, as before) let a stop wait for about a million events
    let config = helfand_engine::SystemConfig {
        n: 100,
        nu: 1e-6,
        lattice: helfand_engine::Lattice::Square,
        seed: 3,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    // the premise: crossings far outnumber collisions here
    sim.advance(Limit::Collisions(200), None, &mut ()).unwrap();
    let crossings = sim.event_counters().cell_crossings;
    assert!(
        crossings > 20 * 200,
        "{crossings} crossings in 200 collisions"
    );
    let events = |s: &Simulation| {
        let c = s.event_counters();
        s.state().collisions() + c.cell_crossings + c.stale_predictions
    };
    let before = events(&sim);
    let flag = AtomicBool::new(true);
    let r = sim
        .advance(
            Limit::Collisions(1_000_000),
            None,
            &mut StopOnFlag::new(&flag),
        )
        .unwrap();
    assert_eq!(r, helfand_engine::Advanced::StoppedByObserver);
    let ran = events(&sim) - before;
    assert!(
        ran <= StopOnFlag::POLL_EVERY as u64,
        "stopped after {ran} events, more than {}",
        StopOnFlag::POLL_EVERY
    );
}
