//! `helfand bench`: collisions per CPU-second and heap bytes per disk on the standard states;
//! `helfand bench record`: what recording costs (`bench_record.rs`).

use crate::alloc_count::live_bytes;
use crate::args::cli_error;
use crate::shared::cpu_seconds;
use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use helfand_engine::{EngineOptions, Lattice, Limit, Simulation, SystemConfig};
use std::process::ExitCode;
use std::time::Instant;

pub mod record;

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
    Record(record::BenchRecordArgs),
}

/// Without a subcommand: the engine on the standard states.
#[derive(Args, Debug)]
pub struct EngineBenchArgs {
    /// Only the states with at most this many disks (all five take minutes, mostly at 10⁶;
    /// the plan and its rough duration go to stderr first).
    #[arg(long, default_value_t = 1_000_000, conflicts_with = "n")]
    pub max_n: usize,
    /// Time this one state instead of the standard ones: N disks (with `--nu`; triangular start,
    /// same method as the standard states).
    #[arg(long, requires = "nu")]
    pub n: Option<usize>,
    /// Packing fraction of the one state of `--n`.
    #[arg(long, requires = "n")]
    pub nu: Option<f64>,
    /// Start lattice of the one state of `--n`: triangular (the standard states') or square
    /// (what sweeps use for N = 625 or 2401, which have no triangular crystal that fits).
    #[arg(long, default_value = "triangular", requires = "n")]
    pub lattice: Lattice,
    /// Collisions per disk to time on each state, at least 2·10⁶ collisions (after 20 per disk
    /// of warm-up).
    #[arg(long, default_value_t = 100.0, value_parser = crate::args::positive)]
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

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    match args.what {
        Some(BenchCommand::Record(a)) => record::run(a),
        None => run_engine(args.engine),
    }
}

/// Collisions of the warm-up (20 per disk) and of one timed repetition on a state of `n` disks.
fn collisions_of(args: &EngineBenchArgs, n: usize) -> (u64, u64) {
    // at least 2·10⁶ collisions: the CPU clock advances in scheduler ticks (~4 ms)
    let timed = ((args.collisions_per_disk * n as f64 / 2.0) as u64).max(2_000_000);
    (10 * n as u64, timed)
}

/// A rough rate of the engine on an idle core, collisions per second, from BENCHMARKS.md
/// (3.1–2.7 M/s up to 10⁴ disks, 1.3 M/s at 10⁵, 0.4 M/s at 10⁶: cache misses grow with N);
/// only for the estimate of how long the benchmark takes.
fn rough_collisions_per_second(n: usize) -> f64 {
    match n {
        0..=10_000 => 2.7e6,
        10_001..=100_000 => 1.3e6,
        _ => 0.4e6,
    }
}

/// What the benchmark will run and about how long it takes, one line for stderr (the table on
/// stdout stays a table): the full run takes minutes, mostly at 10⁶ disks.
fn plan(args: &EngineBenchArgs) -> String {
    let states = states(args);
    let mut collisions = 0u64;
    let mut seconds = 0.0;
    let mut nus: Vec<f64> = states.iter().map(|s| s.1).collect();
    nus.sort_by(f64::total_cmp);
    nus.dedup();
    let references = nus.iter().map(|&nu| (LOCALITY_REFERENCE_N, nu));
    for (n, _) in states.iter().copied().chain(references) {
        let (warm_up, timed) = collisions_of(args, n);
        let c = warm_up + u64::from(args.repeat) * timed;
        collisions += c;
        // plus the start: about 2 µs per disk to place and sort the disks
        seconds += c as f64 / rough_collisions_per_second(n) + 2e-6 * n as f64;
    }
    let list = states
        .iter()
        .map(|(n, nu)| format!("N = {n} at nu = {nu}"))
        .collect::<Vec<_>>()
        .join(", ");
    let duration = if seconds < 90.0 {
        format!("{:.0} s", seconds.max(1.0))
    } else {
        format!("{:.0} minutes", seconds / 60.0)
    };
    format!(
        "helfand bench: {} state(s) ({list}), each 20 collisions per disk of warm-up and {} timed \
         run(s) of max({} collisions per disk, 2e6 collisions), and the same at N = \
         {LOCALITY_REFERENCE_N} for each nu (the locality figure is a state's rate over that one): \
         {:.2e} collisions, about {duration} on an idle core (longer on a busy machine; --max-n, \
         --collisions-per-disk and --repeat make it shorter)",
        states.len(),
        args.repeat,
        crate::shared::shortest(args.collisions_per_disk),
        collisions as f64
    )
}

/// The states to time: the one of `--n`/`--nu`, or the standard ones up to `--max-n`.
fn states(args: &EngineBenchArgs) -> Vec<(usize, f64)> {
    match (args.n, args.nu) {
        (Some(n), Some(nu)) => vec![(n, nu)],
        _ => STATES
            .iter()
            .copied()
            .filter(|s| s.0 <= args.max_n)
            .collect(),
    }
}

/// Bytes of this process's memory on transparent huge pages (Linux `AnonHugePages`), or `None`
/// where the system does not say. The engine asks for them for its large arrays; whether it got
/// them moves the rate at N = 10⁶ by about 5 % (BENCHMARKS.md, issue 12), so a figure is only
/// comparable with one taken with the same share.
fn huge_page_bytes() -> Option<u64> {
    let rollup = std::fs::read_to_string("/proc/self/smaps_rollup").ok()?;
    let line = rollup.lines().find(|l| l.starts_with("AnonHugePages:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// N of the state every rate is compared with (the locality figure): 10³ disks, whose whole
/// state (≈ 130 kB) sits in the L2 of every machine measured.
pub const LOCALITY_REFERENCE_N: usize = 1000;

/// What timing one state gives.
struct Timing {
    timed: u64,
    best_seconds: f64,
    heap_bytes: usize,
    on_huge_pages: String,
    crossings_per_collision: f64,
    stale_per_collision: f64,
}

impl Timing {
    /// Collisions per CPU-second of the best repetition.
    fn rate(&self) -> f64 {
        self.timed as f64 / self.best_seconds
    }
}

/// Times the start of `n` disks at `nu` on `lattice` (seed 1): warm-up, then `--repeat` stretches.
fn time_state(
    args: &EngineBenchArgs,
    options: EngineOptions,
    (n, nu, lattice): (usize, f64, Lattice),
    origin: Instant,
) -> Result<Timing> {
    let config = SystemConfig {
        n,
        nu,
        lattice,
        seed: 1,
        cells: None,
    };
    let before = live_bytes();
    let huge_before = huge_page_bytes();
    let mut sim: Simulation =
        Simulation::from_state(&config.initial_state().map_err(cli_error)?, options)?;
    let heap_bytes = live_bytes().saturating_sub(before);
    let on_huge_pages = match (huge_before, huge_page_bytes()) {
        (Some(a), Some(b)) if heap_bytes > 0 => {
            format!(
                "{:.0} %",
                100.0 * b.saturating_sub(a) as f64 / heap_bytes as f64
            )
        }
        _ => "unknown".to_string(),
    };
    let (warm_up, timed) = collisions_of(args, n);
    sim.advance(Limit::Collisions(warm_up), None, &mut ())?;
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
    Ok(Timing {
        timed,
        best_seconds: best,
        heap_bytes,
        on_huge_pages,
        crossings_per_collision: per_collision.0,
        stale_per_collision: per_collision.1,
    })
}

/// Most collisions one timed repetition may ask for: 10¹² takes days at the engine's rate, so a
/// larger one is a typo (`1e300` otherwise saturated to 2⁶⁴ − 1 and never ended).
pub const MAX_TIMED_COLLISIONS: f64 = 1e12;

/// Refuses a `--collisions-per-disk` whose timed repetition at `n` disks exceeds
/// [`MAX_TIMED_COLLISIONS`], in one line naming the flag.
pub fn check_timed(collisions_per_disk: f64, n: usize) -> Result<()> {
    let timed = collisions_per_disk * n as f64 / 2.0;
    if timed > MAX_TIMED_COLLISIONS {
        bail!(
            "--collisions-per-disk {} at N = {n} times {} collisions per repetition, more than {} \
             (days of CPU): give fewer",
            crate::shared::shortest(collisions_per_disk),
            crate::shared::shortest(timed),
            crate::shared::shortest(MAX_TIMED_COLLISIONS)
        );
    }
    Ok(())
}

fn run_engine(args: EngineBenchArgs) -> Result<ExitCode> {
    let largest_n = states(&args).iter().map(|s| s.0).max().unwrap_or(0);
    check_timed(
        args.collisions_per_disk,
        largest_n.max(LOCALITY_REFERENCE_N),
    )?;
    if let (Some(n), Some(nu)) = (args.n, args.nu) {
        // the configuration checks ν's range and whether N has a triangular crystal; check it
        // before the plan is announced, so a bad state is one error line and nothing else
        let config = SystemConfig {
            n,
            nu,
            lattice: args.lattice,
            seed: 1,
            cells: None,
        };
        config.box_size().map_err(|e| {
            // bench has no --cells: drop the engine's hint at it, keep the nearest good N
            let e = cli_error(e);
            match e.to_string().split_once(", or give the cells") {
                Some((named_fix, _)) => anyhow::anyhow!("{named_fix}"),
                None => e,
            }
        })?;
        // the estimate `simulate` checks, before anything is allocated (10⁹ disks aborted on
        // allocation at 16 GB)
        let options = EngineOptions {
            cell_occupancy: args.cell_occupancy,
        };
        let needed = helfand_engine::estimated_memory_bytes(&config, options).map_err(cli_error)?;
        if let Err(e) = helfand_study::check_memory(needed, helfand_study::available_memory_bytes())
        {
            bail!(
                "--n {n}: this state needs about {} of memory but only {} is available (MemAvailable in /proc/meminfo); time fewer disks",
                helfand_study::human_bytes(e.needed),
                helfand_study::human_bytes(e.available)
            );
        }
    } else if let Some(&(smallest, _)) = STATES.iter().min_by_key(|s| s.0) {
        if args.max_n < smallest {
            bail!(
                "--max-n {} selects no state: the smallest standard state has {smallest} disks",
                args.max_n
            );
        }
    }
    eprintln!("{}", plan(&args));
    let options = EngineOptions {
        cell_occupancy: args.cell_occupancy,
    };
    println!(
        "| N | nu | collisions timed | CPU s | M collisions / CPU s | rate / rate at N = 1000 | heap bytes/disk | heap on huge pages | crossings/collision | stale/collision |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let origin = Instant::now();
    // the rate of the same method at N = 10³ and the same ν (whole state in the L2): the
    // locality figure is a state's rate over this one, timed once per ν
    let mut reference: Vec<(f64, f64)> = Vec::new();
    for (n, nu) in states(&args) {
        let small = match reference.iter().find(|r| r.0 == nu) {
            Some(&(_, rate)) => rate,
            None => {
                let reference_state = (LOCALITY_REFERENCE_N, nu, Lattice::Triangular);
                let rate = time_state(&args, options, reference_state, origin)?.rate();
                reference.push((nu, rate));
                rate
            }
        };
        let lattice = if args.n.is_some() {
            args.lattice
        } else {
            Lattice::Triangular
        };
        let timing = time_state(&args, options, (n, nu, lattice), origin)?;
        println!(
            "| {n} | {nu} | {} | {:.3} | {:.3} | {:.2} | {:.1} | {} | {:.3} | {:.3} |",
            timing.timed,
            timing.best_seconds,
            timing.rate() / 1e6,
            timing.rate() / small,
            timing.heap_bytes as f64 / n as f64,
            timing.on_huge_pages,
            timing.crossings_per_collision,
            timing.stale_per_collision,
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    /// The default benchmark announces all five states and minutes; a small one seconds.
    #[test]
    fn the_plan_names_the_states_and_a_duration() {
        use super::{plan, EngineBenchArgs};
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            bench: EngineBenchArgs,
        }
        let full = plan(&Cli::parse_from(["bench"]).bench);
        assert!(
            full.contains("5 state(s)") && full.contains("N = 1000000"),
            "{full}"
        );
        // 1.6·10⁸ collisions at 10⁶ disks alone: 0.4 M/s gives about 7 minutes in all
        assert!(full.contains("about 7 minutes"), "{full}");
        let small = plan(&Cli::parse_from(["bench", "--max-n", "1024", "--repeat", "1"]).bench);
        assert!(
            small.contains("1 state(s) (N = 1024 at nu = 0.5)"),
            "{small}"
        );
        // the state and its reference at N = 1000: 2·(2·10⁶ + 10⁴) collisions
        assert!(small.contains("4.02e6 collisions, about 1 s"), "{small}");
        assert!(
            small.contains("the same at N = 1000 for each nu"),
            "{small}"
        );
    }

    /// `--n`/`--nu` replace the standard states by that one state; without them `--max-n` picks.
    #[test]
    fn one_state_from_n_and_nu_replaces_the_standard_states() {
        use super::{states, EngineBenchArgs};
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            bench: EngineBenchArgs,
        }
        let parse = |args: &[&str]| Cli::try_parse_from(args).map(|c| c.bench);
        let one = parse(&["bench", "--n", "4096", "--nu", "0.7"]).unwrap();
        assert_eq!(states(&one), vec![(4096, 0.7)]);
        let plan = super::plan(&one);
        assert!(plan.contains("1 state(s) (N = 4096 at nu = 0.7)"), "{plan}");
        let standard = parse(&["bench", "--max-n", "10000"]).unwrap();
        assert_eq!(
            states(&standard),
            vec![(1024, 0.5), (10_000, 0.5), (10_000, 0.7)]
        );
        // the lattice is the triangular crystal unless asked, and only for one state
        assert_eq!(one.lattice, helfand_engine::Lattice::Triangular);
        let square = parse(&["bench", "--n", "625", "--nu", "0.5", "--lattice", "square"]).unwrap();
        assert_eq!(square.lattice, helfand_engine::Lattice::Square);
        assert!(parse(&["bench", "--lattice", "square"]).is_err());
        // each needs the other, and a single state has no --max-n
        assert!(parse(&["bench", "--n", "4096"]).is_err());
        assert!(parse(&["bench", "--nu", "0.5"]).is_err());
        assert!(parse(&["bench", "--n", "4096", "--nu", "0.5", "--max-n", "10"]).is_err());
    }

    #[test]
    fn every_standard_state_has_a_triangular_crystal_that_fits() {
        for (n, _) in super::STATES {
            assert!(helfand_engine::triangular_cells(n).is_some(), "N = {n}");
        }
    }
}
