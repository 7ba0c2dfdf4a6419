//! The memory estimate that `simulate` checks against the machine's available memory agrees with
//! the heap the engine really allocates (counted by the binary's counting allocator), so the
//! refusal of an oversized run is neither a false alarm nor a thrashing machine.

#[path = "../src/alloc_count.rs"]
mod alloc_count;

use alloc_count::{live_bytes, CountingAllocator};
use helfand_engine::{
    estimated_memory_bytes, CalendarQueue, EngineOptions, Lattice, Simulation, SystemConfig,
};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

// one test function only: the allocator counts every thread of this binary
#[test]
fn the_estimate_matches_the_counted_heap_of_the_start_up() {
    let cases = [
        (1_000, 0.5, Lattice::Square),
        (10_000, 0.5, Lattice::Square),
        (100_000, 0.5, Lattice::Triangular),
        (40_000, 0.05, Lattice::Square),
        (20_000, 0.85, Lattice::Triangular),
        (250_000, 0.7, Lattice::Square),
    ];
    let mut per_disk = Vec::new();
    for (n, nu, lattice) in cases {
        let config = SystemConfig {
            n,
            nu,
            lattice,
            seed: 3,
            cells: None,
        };
        let estimate = estimated_memory_bytes(&config, EngineOptions::default()).unwrap();
        let before = live_bytes();
        let init = config.initial_state().unwrap();
        let sim = Simulation::<CalendarQueue>::from_state(&init, EngineOptions::default()).unwrap();
        // the peak: the simulation with the initial state it was built from
        let counted = (live_bytes() - before) as f64;
        drop(init);
        drop(sim);
        let ratio = estimate as f64 / counted;
        assert!(
            (0.99..=1.01).contains(&ratio),
            "N = {n}, nu = {nu}: estimate {estimate} B, counted {counted} B"
        );
        per_disk.push(estimate as f64 / n as f64);
    }
    // dilute states use wider cells with more slots, but every state stays near the
    // BENCHMARKS.md 127–136 B/disk plus the 32 B/disk of the initial state
    for b in per_disk {
        assert!((120.0..250.0).contains(&b), "{b} bytes per disk");
    }
    // and the estimate is linear in N (a pure function: no need to allocate 10⁸ disks)
    let per_disk_at = |n: usize| {
        let config = SystemConfig {
            n,
            nu: 0.5,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        estimated_memory_bytes(&config, EngineOptions::default()).unwrap() as f64 / n as f64
    };
    let small = per_disk_at(10_000);
    for n in [1_000_000, 100_000_000] {
        let b = per_disk_at(n);
        assert!(
            (b / small - 1.0).abs() < 0.1,
            "N = {n}: {b} B/disk, N = 10^4: {small}"
        );
    }
}
