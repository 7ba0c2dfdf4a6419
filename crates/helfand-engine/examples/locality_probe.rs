//! Times one state of the engine and fingerprints where it ends, for A/B comparisons of engine
//! internals that must not change the trajectory (BENCHMARKS.md, issue 20):
//!
//! `cargo run --release -p helfand-engine --example locality_probe -- N NU WARM_PER_DISK
//! TIMED_COLLISIONS REPEATS [morton|square]`
//!
//! Triangular start (`square`: the square one, for N = 625 and 2401), seed 1, `WARM_PER_DISK` collisions per disk of warm-up, then `REPEATS`
//! stretches of `TIMED_COLLISIONS`, each timed by the thread's CPU clock. The fingerprint is a
//! hash of every bit of the final snapshot and collision count: two builds with the same
//! fingerprint ran the same trajectory. Under `valgrind --tool=cachegrind` run it twice with
//! different `TIMED_COLLISIONS` and divide the difference of the counts by the difference of the
//! collisions: misses per collision of the steady state, free of the start-up.
use helfand_engine::{EngineOptions, Lattice, Limit, Simulation, SystemConfig};
use std::hash::{Hash, Hasher};

/// Relabels the disks of a start along a Morton curve over cells of side ≈ σ (a different
/// start: the labels break ties): how fast the engine runs when a neighbourhood's disks are
/// stored close together, without any re-sorting machinery.
fn morton_order(state: &mut helfand_engine::InitialState) {
    let spread = |mut v: u64| {
        let mut out = 0;
        for bit in 0..21 {
            out |= (v & 1) << (2 * bit);
            v >>= 1;
        }
        out
    };
    let cells = state.box_size.map(|l| l.floor().max(1.0));
    let key = |p: &[f64; 2]| {
        let c = [0, 1].map(|a| (p[a] / state.box_size[a] * cells[a]).floor() as u64);
        spread(c[0]) | spread(c[1]) << 1
    };
    let mut order: Vec<usize> = (0..state.positions.len()).collect();
    order.sort_by_key(|&i| key(&state.positions[i]));
    state.positions = order.iter().map(|&i| state.positions[i]).collect();
    state.velocities = order.iter().map(|&i| state.velocities[i]).collect();
}

#[path = "support/cpu_time.rs"]
mod cpu_time;
use cpu_time::thread_cpu_seconds;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: locality_probe N NU WARM_PER_DISK TIMED_COLLISIONS REPEATS [morton|square]";
    let arg = |k: usize| args.get(k).expect(usage);
    let n: usize = arg(0).parse().expect(usage);
    let nu: f64 = arg(1).parse().expect(usage);
    let warm: f64 = arg(2).parse().expect(usage);
    let timed: u64 = arg(3).parse().expect(usage);
    let repeats: u32 = arg(4).parse().expect(usage);
    let config = SystemConfig {
        n,
        nu,
        lattice: if args.get(5).map(String::as_str) == Some("square") {
            Lattice::Square
        } else {
            Lattice::Triangular
        },
        seed: 1,
        cells: None,
    };
    let mut state = config.initial_state().expect("a valid state");
    if args.get(5).map(String::as_str) == Some("morton") {
        morton_order(&mut state);
    }
    let mut sim: Simulation =
        Simulation::from_state(&state, EngineOptions::default()).expect("a valid start");
    sim.advance(
        Limit::Collisions((warm * n as f64 / 2.0) as u64),
        None,
        &mut (),
    )
    .expect("warm-up");
    let (counters_before, collisions_before) = (sim.event_counters(), sim.state().collisions());
    #[cfg(feature = "scan-counts")]
    helfand_engine::scan_counts::reset_scan_counts();
    let mut rates = Vec::new();
    for _ in 0..repeats {
        let start = thread_cpu_seconds();
        sim.advance(Limit::Collisions(timed), None, &mut ())
            .expect("timed stretch");
        rates.push(timed as f64 / (thread_cpu_seconds() - start) / 1e6);
    }
    let snapshot = sim.state().snapshot();
    let mut hash = std::collections::hash_map::DefaultHasher::new();
    snapshot.collisions.hash(&mut hash);
    snapshot.time.to_bits().hash(&mut hash);
    for (p, v) in snapshot.positions.iter().zip(&snapshot.velocities) {
        for c in p.iter().chain(v) {
            c.to_bits().hash(&mut hash);
        }
    }
    snapshot.images.hash(&mut hash);
    let timed_collisions = (sim.state().collisions() - collisions_before) as f64;
    let counters = sim.event_counters();
    println!(
        "per collision of the timed stretches: {:.4} crossings, {:.4} stale predictions",
        (counters.cell_crossings - counters_before.cell_crossings) as f64 / timed_collisions,
        (counters.stale_predictions - counters_before.stale_predictions) as f64 / timed_collisions
    );
    #[cfg(feature = "scan-counts")]
    {
        let counts = helfand_engine::scan_counts::scan_counts();
        let per = |x: u64| x as f64 / timed_collisions;
        let mut total = 0;
        for (name, k) in [
            ("collision", counts.collision),
            ("stale", counts.stale),
            ("crossing", counts.crossing),
        ] {
            total += k.pairs;
            println!(
                "{name:>9}: {:.4} scans, {:.3} cells, {:.3} pair tests per collision; \
                 {:.3} pairs per scan, reusable {:.3} of the pairs, winner reusable in {:.3} of the scans",
                per(k.scans),
                per(k.cells),
                per(k.pairs),
                k.pairs as f64 / k.scans as f64,
                k.reusable as f64 / k.pairs as f64,
                k.reusable_winners as f64 / k.scans as f64
            );
        }
        println!("pair tests per collision, all kinds: {:.3}", per(total));
    }
    let best = rates.iter().cloned().fold(0.0, f64::max);
    let list: Vec<String> = rates.iter().map(|r| format!("{r:.3}")).collect();
    println!(
        "N {n} nu {nu}: best {best:.3} M collisions/CPU s [{}] fingerprint {:016x}",
        list.join(" "),
        hash.finish()
    );
}
