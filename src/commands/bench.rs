//! `helfand bench`: collisions per CPU-second and heap bytes per disk on the standard states;
//! `helfand bench record`: what recording costs (`bench_record.rs`).

use crate::alloc_count::live_bytes;
use crate::args::cli_error;
use anyhow::Result;
use clap::{Args, Subcommand};
use helfand_engine::{EngineOptions, Lattice, Limit, Simulation, SystemConfig};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: Option<BenchCommand>,
    #[command(flatten)]
    pub engine: EngineBenchArgs,
}

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Measure what recording costs: throughput with and without it, bytes/collision, read rate.
    Record(super::bench_record::BenchRecordArgs),
}

/// Without a subcommand: the engine on the standard states.
#[derive(Args, Debug)]
pub struct EngineBenchArgs {
    /// Only the states with at most this many disks.
    #[arg(long, default_value_t = 1_000_000)]
    pub max_n: usize,
    /// Collisions per disk to time on each state, at least 2·10⁶ collisions (after 20 per disk
    /// of warm-up).
    #[arg(long, default_value_t = 100.0)]
    pub collisions_per_disk: f64,
    /// Timed repetitions per state; the best is reported (other load on the machine only slows).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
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

/// CPU time of this thread, so other processes on the machine do not count; wall time since
/// `fallback` where that is unavailable.
fn cpu_seconds(fallback: Instant) -> f64 {
    helfand_record::thread_cpu_seconds().unwrap_or_else(|| fallback.elapsed().as_secs_f64())
}

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    match args.what {
        Some(BenchCommand::Record(a)) => super::bench_record::run(a),
        None => run_engine(args.engine),
    }
}

fn run_engine(args: EngineBenchArgs) -> Result<ExitCode> {
    let options = EngineOptions {
        cell_occupancy: args.cell_occupancy,
    };
    println!(
        "| N | nu | collisions timed | CPU s | M collisions / CPU s | heap bytes/disk | crossings/collision | stale/collision |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    let origin = Instant::now();
    for &(n, nu) in STATES.iter().filter(|s| s.0 <= args.max_n) {
        let config = SystemConfig {
            n,
            nu,
            lattice: Lattice::Triangular,
            seed: 1,
            cells: None,
        };
        let before = live_bytes();
        let mut sim: Simulation =
            Simulation::from_state(&config.initial_state().map_err(cli_error)?, options)?;
        let bytes = live_bytes().saturating_sub(before);
        sim.advance(Limit::Collisions(10 * n as u64), None, &mut ())?;
        // at least 2·10⁶ collisions: the CPU clock advances in scheduler ticks (~4 ms)
        let timed = ((args.collisions_per_disk * n as f64 / 2.0) as u64).max(2_000_000);
        let mut best = f64::INFINITY;
        let mut per_collision = (0.0, 0.0);
        for _ in 0..args.repeat {
            let counts = sim.event_counters();
            let start = cpu_seconds(origin);
            sim.advance(Limit::Collisions(timed), None, &mut ())?;
            let secs = cpu_seconds(origin) - start;
            let after = sim.event_counters();
            per_collision = (
                (after.cell_crossings - counts.cell_crossings) as f64 / timed as f64,
                (after.stale_predictions - counts.stale_predictions) as f64 / timed as f64,
            );
            best = best.min(secs);
        }
        println!(
            "| {n} | {nu} | {timed} | {best:.3} | {:.3} | {:.1} | {:.3} | {:.3} |",
            timed as f64 / best / 1e6,
            bytes as f64 / n as f64,
            per_collision.0,
            per_collision.1,
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_standard_state_has_a_triangular_crystal_that_fits() {
        for (n, _) in super::STATES {
            assert!(helfand_engine::triangular_cells(n).is_some(), "N = {n}");
        }
    }
}
