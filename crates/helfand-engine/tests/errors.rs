//! Inconsistent input and failing observers are reported as errors, never panics.

mod common;

use helfand_engine::{
    Collision, Control, EngineError, EngineOptions, InitialState, Limit, Observer, ObserverResult,
    Simulation, State,
};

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
