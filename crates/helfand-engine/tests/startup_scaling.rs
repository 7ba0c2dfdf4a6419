//! Start-up cost of `Simulation::new` as N grows: initial state, build (cell grid, queue, first
//! predictions) and the first collision (the queue's tuning) each take time linear in N.

use helfand_engine::{CalendarQueue, EngineOptions, Lattice, Limit, Simulation, SystemConfig};
use std::time::Instant;

/// Prints the time of each start-up stage for N = 10⁵ … 1.6·10⁶, for BENCHMARKS.md (a print,
/// not a timed assertion: the machine is shared).
/// `cargo test --release -p helfand-engine --test startup_scaling -- --ignored --nocapture`
#[test]
#[ignore]
fn start_up_times() {
    for n in [100_000, 400_000, 1_600_000] {
        let config = SystemConfig {
            n,
            nu: 0.5,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let t = Instant::now();
        let init = config.initial_state().unwrap();
        let initial_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut sim =
            Simulation::<CalendarQueue>::from_state(&init, EngineOptions::default()).unwrap();
        let build_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        sim.advance(Limit::Collisions(1), None, &mut ()).unwrap();
        let first_s = t.elapsed().as_secs_f64();
        println!(
            "N = {n}: initial state {initial_s:.3} s, build {build_s:.3} s ({:.0} ns/disk), first collision {first_s:.3} s",
            build_s * 1e9 / n as f64
        );
    }
}
