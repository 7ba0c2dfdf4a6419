//! `helfand bench`: collisions per second and heap bytes per disk on the standard states.

use crate::alloc_count::live_bytes;
use anyhow::Result;
use clap::Args;
use helfand_engine::{Lattice, Limit, Simulation, SystemConfig};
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
}

pub const STATES: [(usize, f64); 5] = [
    (1024, 0.5),
    (10_000, 0.5),
    (10_000, 0.7),
    (100_000, 0.5),
    (1_000_000, 0.5),
];

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    println!("| N | nu | collisions timed | seconds | M collisions/s | heap bytes/disk |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for &(n, nu) in STATES.iter().filter(|s| s.0 <= args.max_n) {
        let config = SystemConfig {
            n,
            nu,
            lattice: Lattice::Triangular,
            seed: 1,
        };
        let before = live_bytes();
        let mut sim = Simulation::new(&config)?;
        let bytes = live_bytes().saturating_sub(before);
        let warm = (20.0 * n as f64 / 2.0) as u64;
        sim.advance(Limit::Collisions(warm), None, &mut ())?;
        let timed = (args.collisions_per_disk * n as f64 / 2.0) as u64;
        let start = Instant::now();
        sim.advance(Limit::Collisions(timed), None, &mut ())?;
        let secs = start.elapsed().as_secs_f64();
        println!(
            "| {n} | {nu} | {timed} | {secs:.3} | {:.3} | {:.1} |",
            timed as f64 / secs / 1e6,
            bytes as f64 / n as f64
        );
    }
    Ok(ExitCode::SUCCESS)
}
