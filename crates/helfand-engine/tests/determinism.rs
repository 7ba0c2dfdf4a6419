//! Same configuration and seed give a bitwise identical trajectory; queues agree; observing does
//! not change the trajectory.

mod common;

use common::Log;
use helfand_engine::{
    run, Collision, EngineOptions, HeapQueue, Lattice, Limit, Measure, ReferenceQueue, RunPlan,
    SampleClock, Simulation, SystemConfig,
};

fn bits(log: &[Collision]) -> Vec<[u64; 7]> {
    log.iter().map(Collision::to_bits).collect()
}

fn config(seed: u64) -> SystemConfig {
    SystemConfig {
        n: 500,
        nu: 0.6,
        lattice: Lattice::Triangular,
        seed,
        cells: None,
    }
}

#[test]
fn two_runs_are_bitwise_identical() {
    let seed = 21;
    let plan = RunPlan {
        equilibrate_collisions: 20_000,
        measure: Measure::Collisions(100_000),
        sample_dt: Some(0.05),
    };
    let mut logs = Vec::new();
    let mut finals = Vec::new();
    for _ in 0..2 {
        let mut sim = Simulation::new(&config(seed)).unwrap();
        let mut log = Log::default();
        run(&mut sim, &plan, &mut log).unwrap();
        logs.push(bits(&log.0));
        let snap = sim.state().snapshot();
        finals.push(
            snap.positions
                .iter()
                .chain(&snap.velocities)
                .flat_map(|p| [p[0].to_bits(), p[1].to_bits()])
                .chain([snap.time.to_bits()])
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(logs[0].len(), 120_000);
    assert!(
        logs[0] == logs[1],
        "seed {seed}: collision sequences differ"
    );
    assert!(finals[0] == finals[1], "seed {seed}: final states differ");
}

#[test]
fn other_seed_other_trajectory() {
    let mut a = Simulation::new(&config(1)).unwrap();
    let mut b = Simulation::new(&config(2)).unwrap();
    let (mut la, mut lb) = (Log::default(), Log::default());
    a.advance(Limit::Collisions(100), None, &mut la).unwrap();
    b.advance(Limit::Collisions(100), None, &mut lb).unwrap();
    assert_ne!(bits(&la.0), bits(&lb.0));
}

#[test]
fn fast_and_reference_queues_give_the_same_event_sequence() {
    let seed = 8;
    let init = config(seed).initial_state().unwrap();
    let mut fast: Simulation = Simulation::from_state(&init, EngineOptions::default()).unwrap();
    let mut reference: Simulation<ReferenceQueue> =
        Simulation::from_state(&init, EngineOptions::default()).unwrap();
    let (mut lf, mut lr) = (Log::default(), Log::default());
    fast.advance(Limit::Collisions(200_000), None, &mut lf)
        .unwrap();
    reference
        .advance(Limit::Collisions(200_000), None, &mut lr)
        .unwrap();
    assert!(
        bits(&lf.0) == bits(&lr.0),
        "seed {seed}: calendar and reference queues disagree"
    );
    assert_eq!(
        fast.event_counters(),
        reference.event_counters(),
        "seed {seed}"
    );
    let mut heap: Simulation<HeapQueue> =
        Simulation::from_state(&init, EngineOptions::default()).unwrap();
    let mut lh = Log::default();
    heap.advance(Limit::Collisions(200_000), None, &mut lh)
        .unwrap();
    assert!(
        bits(&lh.0) == bits(&lr.0),
        "seed {seed}: heap and reference queues disagree"
    );
}

#[test]
fn sampling_does_not_change_the_trajectory() {
    let seed = 9;
    let mut plain = Simulation::new(&config(seed)).unwrap();
    let mut sampled = Simulation::new(&config(seed)).unwrap();
    let (mut lp, mut ls) = (Log::default(), Log::default());
    plain
        .advance(Limit::Collisions(50_000), None, &mut lp)
        .unwrap();
    let mut clock = SampleClock::new(0.0, 0.003);
    sampled
        .advance(Limit::Collisions(50_000), Some(&mut clock), &mut ls)
        .unwrap();
    assert!(clock.next > 100);
    assert!(bits(&lp.0) == bits(&ls.0), "seed {seed}");
}
