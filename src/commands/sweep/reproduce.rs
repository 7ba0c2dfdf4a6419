//! `helfand reproduce --budget quick|paper`: plans, runs and collects the budget's sweep
//! ([`helfand_study::sweep::budget`]) in one process, after printing its estimated cost from a
//! throughput measured on this machine, then writes REPRODUCTION.md and the figures
//! ([`helfand_study::reproduction::write_reproduction`]).

use anyhow::{bail, Result};
use clap::Args;
use helfand_study::sweep::{self, budget::Budget};
use std::path::PathBuf;
use std::process::ExitCode;

/// Above this many CPU hours, `reproduce` asks for --yes.
pub const CONFIRM_ABOVE_CPU_HOURS: f64 = 1.0;

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// quick (about 30 minutes on 2 idle cores) or paper (the paper's N and ensembles; for Slurm).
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
    /// Replace a DIR/sweep.json that holds a different sweep, and an existing REPRODUCTION.md
    /// or figures.
    #[arg(long)]
    pub force: bool,
    /// Where REPRODUCTION.md and figures/ go (default: the sweep directory).
    #[arg(long, value_name = "DIR")]
    pub report_dir: Option<PathBuf>,
}

pub fn run(args: ReproduceArgs) -> Result<ExitCode> {
    let plan = sweep::budget::budget_plan(args.budget, std::env::args().collect())
        .map_err(crate::args::sweep_error)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("reproduce-{}", args.budget.name())));
    let rate = super::measure_throughput()?;
    let cpu_hours = super::print_estimate(&plan, Some(rate));
    if cpu_hours > CONFIRM_ABOVE_CPU_HOURS && !args.yes {
        bail!(
            "the {} budget needs about {cpu_hours:.1} CPU hours; pass --yes to start it here, or run it on a cluster: `helfand sweep plan DIR --budget {}` then `DIR/submit.sh`",
            args.budget.name(),
            args.budget.name()
        );
    }
    let code = super::sweep_all(&dir, &plan, args.force, args.jobs)?;
    if code != ExitCode::SUCCESS {
        // interrupted (130) or tasks missing: the sweep resumes on the next call; a report of
        // part of the budget would read like a result
        return Ok(code);
    }
    let report_dir = args.report_dir.unwrap_or_else(|| dir.clone());
    let written = helfand_study::reproduction::write_reproduction(&dir, &report_dir, args.force)?;
    println!(
        "wrote {} and {} figures in {}",
        written.markdown.display(),
        written.figures.len(),
        report_dir.join("figures").display()
    );
    Ok(ExitCode::SUCCESS)
}
