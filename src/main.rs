//! `helfand`: event-driven hard-disk simulations and Einstein–Helfand transport analysis.

mod alloc_count;
mod args;
mod commands;
mod grid;
mod output;
mod picture;
mod progress;
mod shared;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[global_allocator]
static ALLOCATOR: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[derive(Parser)]
#[command(name = "helfand", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run an event-driven simulation of elastic hard disks and report online measurements.
    Simulate(commands::simulate::SimulateArgs),
    /// Print Enskog-theory predictions for a packing fraction.
    Theory(commands::theory::TheoryArgs),
    /// Measure engine speed and memory on the standard benchmark states (`bench record`: what
    /// recording costs).
    Bench(commands::bench::BenchArgs),
    /// Describe a recording: run parameters, collisions, snapshots, time span, size.
    Info(commands::info::InfoArgs),
    /// Transport coefficients (D, eta, zeta, lambda, Z) from recordings, by Einstein-Helfand.
    #[command(alias = "analyze")]
    Analyse(commands::analyse::AnalyseArgs),
    /// Bond-orientational order (psi6) and g(r), g6(r) of a recording's configurations over time.
    Structure(commands::structure::StructureArgs),
    /// Show a recording in Rerun (disks coloured by psi6, collisions, Z) or write it as an .rrd
    /// file; needs a build with `--features viz`.
    View(commands::view::ViewArgs),
    /// Replay a recording from its first snapshot and check every collision.
    Verify(commands::verify::VerifyArgs),
    /// Write a valid recording holding every complete event of a truncated one.
    Recover(commands::recover::RecoverArgs),
    // sweeps (issue 10)
    /// A grid of (N, nu) states x K trajectories, in parallel or as a Slurm job array
    /// (plan/run/collect), resumable, summarized per state.
    Sweep(Box<commands::sweep::SweepArgs>),
    /// Run the paper's sweep at a budget (quick: ~30 min on 2 idle cores; paper: for a cluster).
    Reproduce(commands::sweep::reproduce::ReproduceArgs),
    // --- fits, figures and REPRODUCTION.md of a sweep directory (issue 10 §3, §4) ---
    /// Fit a sweep directory's summary (Eq. 32 cubics, Eq. 33, Fig. 8, D(N)) with standard errors.
    Fit(commands::fit::FitArgs),
    /// Draw the analogues of the paper's figures from a sweep directory (SVG and PNG).
    Plot(commands::plot::PlotArgs),
    /// Write REPRODUCTION.md: the paper's numbers beside a sweep's, with verdicts.
    Report(commands::report::ReportArgs),
    /// The equation of state through melting: honestly started states (melt, compress,
    /// equilibrate, stationarity-checked blocks), and the loop's equal-area analysis.
    Eos(commands::eos::EosArgs),
}

/// Writing into a pipe whose reader is gone (`helfand analyse x.mcap | head -c1`) should end the
/// program quietly, as it ends `cat` or `grep`. Rust ignores SIGPIPE, so `println!` would panic on
/// EPIPE instead; restore the default action. Files are never pipes, so a recording being written
/// is unaffected (the writer thread only writes files).
#[cfg(unix)]
fn restore_default_sigpipe() {
    // SAFETY: called first thing in main, before any other thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    restore_default_sigpipe();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return args::report_clap_error(e),
    };
    let result = match cli.command {
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Theory(a) => commands::theory::run(a),
        Command::Analyse(a) => commands::analyse::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Info(a) => commands::info::run(a),
        Command::Structure(a) => commands::structure::run(a),
        Command::View(a) => commands::view::run(a),
        Command::Verify(a) => commands::verify::run(a),
        Command::Recover(a) => commands::recover::run(a),
        Command::Sweep(a) => commands::sweep::run(*a),
        Command::Reproduce(a) => commands::sweep::reproduce::run(a),
        Command::Fit(a) => commands::fit::run(a),
        Command::Plot(a) => commands::plot::run(a),
        Command::Report(a) => commands::report::run(a),
        Command::Eos(a) => commands::eos::dispatch(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", args::one_line(&e));
            ExitCode::FAILURE
        }
    }
}
