//! Prefetching the coming events' disks and cells (`EngineOptions::prefetch_buckets`) is only a
//! hint to the processor: every trajectory is bitwise the same with it off, on, or reaching
//! far ahead.

use helfand_engine::{EngineOptions, Lattice, Limit, Simulation, SystemConfig, PREFETCH_MIN_DISKS};

/// Runs `collisions` from the seeded start and returns the final snapshot.
fn final_snapshot(
    config: &SystemConfig,
    prefetch_buckets: u64,
    collisions: u64,
) -> helfand_engine::Snapshot {
    let options = EngineOptions {
        prefetch_buckets,
        ..EngineOptions::default()
    };
    let mut sim: Simulation =
        Simulation::from_state(&config.initial_state().unwrap(), options).unwrap();
    sim.advance(Limit::Collisions(collisions), None, &mut ())
        .unwrap();
    sim.state().snapshot()
}

#[test]
fn prefetching_never_changes_a_trajectory() {
    // a dense and a dilute state (few disks per bucket and many empty buckets), both large
    // enough that the engine prefetches at all
    let n = PREFETCH_MIN_DISKS;
    for (nu, lattice, seed) in [(0.7, Lattice::Triangular, 3), (0.2, Lattice::Square, 4)] {
        let config = SystemConfig {
            n,
            nu,
            lattice,
            seed,
            cells: None,
        };
        let collisions = n as u64 / 2;
        let off = final_snapshot(&config, 0, collisions);
        assert_eq!(off.collisions, collisions, "N = {n}, seed {seed}");
        for ahead in [1, 16] {
            let on = final_snapshot(&config, ahead, collisions);
            // bitwise: positions, velocities, images and time compare exactly
            assert!(
                on == off,
                "N = {n}, nu = {nu}, seed {seed}: prefetch {ahead} buckets ahead changed the state"
            );
        }
    }
}
