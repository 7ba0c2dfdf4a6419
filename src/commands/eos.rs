//! `helfand eos run`: the hard-disk equation of state through melting, one honestly started
//! state per ν ([`helfand::eos`]), each written to `DIR/states/nu<ν>.json` (and its final
//! configuration to `DIR/configurations/nu<ν>.json`) as soon as it is done; states already in
//! the folder are skipped, so a stopped run resumes.

use crate::args::positive;
use anyhow::{bail, Context, Result};
use clap::Args;
use helfand::eos::{run_eos_state, EosSpec};
use helfand::files::write_replacing;
use helfand_engine::StopOnFlag;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Packing fractions of `eos run` unless told otherwise: both branches and the loop between.
pub const DEFAULT_NUS: &str = "0.68,0.69,0.695,0.70,0.705,0.71,0.715,0.72,0.725,0.73,0.74";

#[derive(Args, Debug)]
pub struct EosRunArgs {
    /// Output folder (created if missing).
    pub dir: PathBuf,
    /// Disks (128^2 = 16384 fits this machine; 256^2 = 65536 is the cluster size).
    #[arg(long, default_value_t = 16384)]
    pub n: usize,
    /// Packing fractions, comma separated.
    #[arg(long, default_value = DEFAULT_NUS, value_delimiter = ',', value_parser = positive)]
    pub nu: Vec<f64>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where the triangular start is melted before the compression.
    #[arg(long, default_value_t = 0.55, value_parser = positive)]
    pub melt_nu: f64,
    /// Collisions per disk at --melt-nu.
    #[arg(long, default_value_t = 100.0, value_parser = positive)]
    pub melt_per_disk: f64,
    /// Collisions per disk at ν after compressing, before measuring.
    #[arg(long, default_value_t = 2000.0, value_parser = positive)]
    pub equilibrate_per_disk: f64,
    /// Measurement blocks (at least 4: the stationarity check compares halves).
    #[arg(long, default_value_t = 8)]
    pub blocks: usize,
    /// Collisions per disk per block.
    #[arg(long, default_value_t = 250.0, value_parser = positive)]
    pub block_per_disk: f64,
    /// States run at once.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Re-run states whose file exists.
    #[arg(long)]
    pub force: bool,
}

pub fn state_file(dir: &Path, sub: &str, nu: f64) -> PathBuf {
    dir.join(sub).join(format!("nu{nu:.4}.json"))
}

pub fn run(args: EosRunArgs) -> Result<ExitCode> {
    if args.blocks < 4 {
        bail!("--blocks must be at least 4 (the stationarity check compares two halves)");
    }
    if args.jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    for sub in ["states", "configurations"] {
        std::fs::create_dir_all(args.dir.join(sub))
            .with_context(|| format!("cannot create {}", args.dir.join(sub).display()))?;
    }
    let todo: Vec<f64> = args
        .nu
        .iter()
        .copied()
        .filter(|&nu| args.force || !state_file(&args.dir, "states", nu).exists())
        .collect();
    eprintln!(
        "eos: N = {}, {} states to run ({} already done)",
        args.n,
        todo.len(),
        args.nu.len() - todo.len()
    );
    let stop = super::record::stop_flag()?;
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs)
        .build()
        .context("cannot start the worker threads")?;
    pool.scope(|scope| {
        for _ in 0..args.jobs.min(todo.len()) {
            scope.spawn(|_| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&nu) = todo.get(i) else { break };
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let spec = EosSpec {
                    n: args.n,
                    nu,
                    seed: args.seed,
                    melt_nu: args.melt_nu,
                    melt_per_disk: args.melt_per_disk,
                    equilibrate_per_disk: args.equilibrate_per_disk,
                    blocks: args.blocks,
                    block_per_disk: args.block_per_disk,
                };
                let r = (|| -> Result<()> {
                    let (state, config) = run_eos_state(&spec, &mut StopOnFlag::new(&stop))
                        .with_context(|| format!("nu = {nu}"))?;
                    let write = |sub: &str, value: serde_json::Value| -> Result<()> {
                        write_replacing::<anyhow::Error>(
                            &state_file(&args.dir, sub, nu),
                            args.force,
                            |out| Ok(serde_json::to_writer(out, &value)?),
                        )
                    };
                    write("configurations", serde_json::to_value(&config)?)?;
                    write("states", serde_json::to_value(&state)?)?;
                    eprintln!(
                        "nu = {nu:.4}: Z = {:.4} ± {:.4}, Psi6 = {:.3} ± {:.3}, stationary Z {:?} Psi6 {:?}, {:.0} s",
                        state.z,
                        state.z_stderr,
                        state.psi6,
                        state.psi6_stderr,
                        state.z_halves.as_ref().map(|h| h.stationary),
                        state.psi6_halves.as_ref().map(|h| h.stationary),
                        state.wall_seconds
                    );
                    Ok(())
                })();
                if let Err(e) = r {
                    failures.lock().expect("lock").push(format!("{e:#}"));
                }
            });
        }
    });
    let failures = failures.into_inner().expect("lock");
    if let Some(first) = failures.first() {
        bail!(
            "{} of {} states failed; first: {first}",
            failures.len(),
            todo.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct EosArgs {
    #[command(subcommand)]
    pub command: EosCommand,
}

#[derive(clap::Subcommand, Debug)]
pub enum EosCommand {
    /// Run the states (resumable: states already in DIR are skipped).
    Run(EosRunArgs),
}

pub fn dispatch(args: EosArgs) -> Result<ExitCode> {
    match args.command {
        EosCommand::Run(a) => run(a),
    }
}
