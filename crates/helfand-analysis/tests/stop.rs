//! A stop flag ends a replay inside one long emission of grid points (issue 19 item 4).

use helfand_analysis::{AnalysisError, AnalysisOptions, Interval, Replay, MIN_DT_TE};
use helfand_engine::{run, Lattice, Measure, MeasurementTape, RunPlan, Simulation, SystemConfig};
use std::sync::atomic::AtomicBool;

/// A replay on the finest grid accepted and the measurement phase it replays.
fn fine_replay() -> (Replay, MeasurementTape) {
    let config = SystemConfig {
        n: 16,
        nu: 0.3,
        lattice: Lattice::Square,
        seed: 5,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let plan = RunPlan {
        equilibrate_collisions: 200,
        measure: Measure::Collisions(12),
        sample_dt: None,
    };
    let mut tape = MeasurementTape::new();
    run(&mut sim, &plan, &mut tape).unwrap();
    let options = AnalysisOptions {
        dt: Interval::EnskogTimes(MIN_DT_TE),
        dt_scan: vec![],
        ..AnalysisOptions::default()
    };
    let replay = Replay::new(tape.start.as_ref().unwrap(), &options).unwrap();
    (replay, tape)
}

#[test]
fn a_set_flag_stops_the_emission_of_one_long_gap() {
    let (mut replay, tape) = fine_replay();
    // the recording's times damaged but within the gap guard: 10^8 grid intervals after the
    // first collision. Unstopped, the replay emits all 10^8 points (minutes) before it even
    // checks the collision; with the flag set it returns after at most 4096 of them
    let mut far = tape.collisions[0];
    far.time += 1e8 * MIN_DT_TE * replay.mean_free_time();
    let flag = AtomicBool::new(true);
    assert!(!replay.push_unless_stopped(&far, Some(&flag)).unwrap());
    // the half-emitted replay accepts nothing more
    assert!(matches!(
        replay.push(&tape.collisions[0]),
        Err(AnalysisError::Interrupted)
    ));
    assert!(matches!(
        replay.finish(far.time),
        Err(AnalysisError::Interrupted)
    ));
}

#[test]
fn an_unset_flag_changes_nothing() {
    let (mut with_flag, tape) = fine_replay();
    let (mut plain, _) = fine_replay();
    let flag = AtomicBool::new(false);
    for c in &tape.collisions {
        assert!(with_flag.push_unless_stopped(c, Some(&flag)).unwrap());
        plain.push(c).unwrap();
    }
    let end = tape.end.unwrap();
    let a = with_flag.finish(end).unwrap();
    let b = plain.finish(end).unwrap();
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}
