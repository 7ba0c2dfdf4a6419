//! `helfand bench`: collisions per second and heap bytes per disk on the standard states.

use crate::alloc_count::live_bytes;
use anyhow::Result;
use clap::Args;
use helfand_engine::{EngineOptions, Lattice, Limit, Simulation, SystemConfig};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Only the states with at most this many disks.
    #[arg(long, default_value_t = 1_000_000)]
    pub max_n: usize,
    /// Collisions per disk to time on each state (after 20 per disk of warm-up).
    #[arg(long, default_value_t = 100.0)]
    pub collisions_per_disk: f64,
    /// Target disks per cell (tuning; cells are never narrower than sigma).
    #[arg(long, default_value_t = EngineOptions::default().cell_occupancy)]
    pub cell_occupancy: f64,
}

pub const STATES: [(usize, f64); 5] = [
    (1024, 0.5),
    (10_000, 0.5),
    (10_000, 0.7),
    (100_000, 0.5),
    (1_000_000, 0.5),
];

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    println!("| N | nu | collisions timed | seconds | M collisions/s | heap bytes/disk | crossings/collision | stale/collision |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    for &(n, nu) in STATES.iter().filter(|s| s.0 <= args.max_n) {
        let config = SystemConfig {
            n,
            nu,
            lattice: Lattice::Triangular,
            seed: 1,
        };
        let before = live_bytes();
        let mut sim: Simulation = Simulation::from_state(
            &config.initial_state()?,
            EngineOptions {
                cell_occupancy: args.cell_occupancy,
                ..EngineOptions::default()
            },
        )?;
        let bytes = live_bytes().saturating_sub(before);
        let warm = (20.0 * n as f64 / 2.0) as u64;
        sim.advance(Limit::Collisions(warm), None, &mut ())?;
        let timed = (args.collisions_per_disk * n as f64 / 2.0) as u64;
        let before_counts = sim.event_counters();
        let start = Instant::now();
        sim.advance(Limit::Collisions(timed), None, &mut ())?;
        let secs = start.elapsed().as_secs_f64();
        let counts = sim.event_counters();
        let per = |a: u64, b: u64| (a - b) as f64 / timed as f64;
        println!(
            "| {n} | {nu} | {timed} | {secs:.3} | {:.3} | {:.1} | {:.3} | {:.3} |",
            timed as f64 / secs / 1e6,
            bytes as f64 / n as f64,
            per(counts.cell_crossings, before_counts.cell_crossings),
            per(counts.stale_predictions, before_counts.stale_predictions),
        );
    }
    Ok(ExitCode::SUCCESS)
}
