//! `helfand reproduce --budget quick|paper`: plans, runs and collects the budget's sweep
//! ([`helfand::sweep::budget`]) in one process, after printing its estimated cost from a
//! throughput measured on this machine.

use anyhow::{bail, Result};
use clap::Args;
use helfand::sweep::{self, budget::Budget, PlanAnalysis, Task};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

/// Above this many CPU hours, `reproduce` asks for --yes.
pub const CONFIRM_ABOVE_CPU_HOURS: f64 = 1.0;

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// quick (about 20 minutes on 2 cores) or paper (the paper's N and ensembles; for Slurm).
    #[arg(long)]
    pub budget: Budget,
    /// The sweep directory (default: reproduce-BUDGET).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Start even when the estimate exceeds an hour of CPU time.
    #[arg(long)]
    pub yes: bool,
    /// Tasks at once (default: the cores available).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Replace a DIR/sweep.json that holds a different sweep.
    #[arg(long)]
    pub force: bool,
}

/// Collisions per second of one task here and now: a short run (N = 625, ν = 0.5, about
/// 2 · 10⁶ collisions, ~1 s) through the same engine + analyser as every task.
pub fn measure_throughput() -> Result<f64> {
    let task = Task {
        index: 0,
        n: 625,
        nu: 0.5,
        seed: 1,
        lattice: "square".into(),
        equilibrate_per_disk: 100.0,
        measure_collisions_per_disk: Some(6000.0),
        measure_time_te: None,
        record: false,
    };
    let never = AtomicBool::new(false);
    let r = sweep::run_task(&task, &PlanAnalysis::default(), None, &never)?
        .expect("a run without a stop flag finishes");
    Ok(r.total_collisions as f64 / r.wall_seconds)
}

pub fn run(args: ReproduceArgs) -> Result<ExitCode> {
    let plan = sweep::budget::budget_plan(args.budget, std::env::args().collect())?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("reproduce-{}", args.budget.name())));
    let rate = measure_throughput()?;
    let cpu_hours = super::sweep::print_estimate(&plan, Some(rate));
    if cpu_hours > CONFIRM_ABOVE_CPU_HOURS && !args.yes {
        bail!(
            "the {} budget needs about {cpu_hours:.1} CPU hours; pass --yes to start it here, or run it on a cluster: `helfand sweep plan DIR --budget {}` then `sbatch DIR/sweep.sbatch`",
            args.budget.name(),
            args.budget.name()
        );
    }
    super::sweep::sweep_all(&dir, &plan, args.force, args.jobs)
}
