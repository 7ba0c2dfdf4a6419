//! `helfand sweep`: a grid of (N, ν) states × K trajectories, one task per (N, ν, seed), run in
//! parallel over the cores or as Slurm job arrays of batches of tasks, resumable, summarized per
//! state. The directory is [`helfand_study::sweep::SweepDir`]'s (its module says what is where);
//! this command adds the flags, the progress bar, the Slurm limits of the cluster it runs on
//! (`scontrol show config`) and the table.

use crate::output::write_replacing;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use helfand_study::sweep::dir::RunProgress;
use helfand_study::sweep::slurm;
use helfand_study::sweep::{
    self, budget::Budget, dir::StartReady, Equilibration, Grid, LatticeChoice, PlanAnalysis,
    RecordChoice, StartChoice, StartJob, SweepDir, SweepError, SweepPlan, Task,
};
use helfand_study::RunLength;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

pub mod reproduce;

/// Collisions per second and core [`print_estimate`] assumes when no rate is measured or given:
/// sweep tasks ran at 2.3 M collisions per CPU-second on this project's 2-core VM (BENCHMARKS.md,
/// "Sweep"); cluster cores may be slower and shared.
pub const ASSUMED_COLLISIONS_PER_SECOND: f64 = 1.0e6;

#[derive(Args, Debug)]
#[command(
    args_conflicts_with_subcommands = true,
    after_help = "Plain `helfand sweep --out DIR ...` = `sweep plan DIR ...` + every task + `sweep collect DIR`, in one process; rerun the same command to resume an interrupted sweep."
)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub grid: GridArgs,
    #[command(flatten)]
    pub jobs: JobsArgs,
    /// Replace a DIR/sweep.json that holds a different sweep (finished tasks that differ from
    /// the new plan are rerun; the others are kept).
    #[arg(long)]
    pub force: bool,
}

#[derive(Subcommand, Debug)]
pub enum SweepAction {
    /// Write DIR/sweep.json (the tasks) and the Slurm submission: DIR/batches.json (the tasks in
    /// batches of about --target-minutes each), DIR/sweep.sbatch (the job) and DIR/submit.sh (the
    /// job arrays, within the cluster's MaxArraySize and job limit).
    Plan(Box<PlanArgs>),
    /// Run one task of DIR (--task I, or $SLURM_ARRAY_TASK_ID), a range (--tasks A..B), a batch
    /// (--batch K, what a job array element runs) or every unfinished one (--all); a branched
    /// state's start is made first where missing (or alone: --start-job S).
    Run(RunArgs),
    /// How far DIR is: tasks done, running, failed, not started, and the time left at the
    /// finished tasks' rate.
    Status(StatusArgs),
    /// Merge the finished tasks of DIR into summary.json, summary.csv and states/; list the
    /// missing ones (exit 1 if any, unless --partial).
    Collect(CollectArgs),
}

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// The sweep directory (created if needed).
    pub dir: PathBuf,
    #[command(flatten)]
    pub grid: GridArgs,
    #[command(flatten)]
    pub slurm: SlurmArgs,
    /// Replace a DIR/sweep.json that holds a different sweep.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    pub dir: PathBuf,
    /// The task index (default: $SLURM_ARRAY_TASK_ID).
    #[arg(long, conflicts_with_all = ["all", "tasks", "batch", "start_job"])]
    pub task: Option<usize>,
    /// Make start S of a plan with branched states (DIR/starts/start-S.json), nothing else; with
    /// no S, $SLURM_ARRAY_TASK_ID (what an element of DIR/submit.sh's start array runs).
    #[arg(long, value_name = "S", num_args = 0..=1, default_missing_value = "slurm", conflicts_with_all = ["all", "tasks", "batch"])]
    pub start_job: Option<String>,
    /// The unfinished tasks with an index from A to B (B not included), in parallel.
    #[arg(long, value_name = "A..B", value_parser = task_range, conflicts_with_all = ["all", "batch"])]
    pub tasks: Option<std::ops::Range<usize>>,
    /// Batch K of DIR/batches.json (what element I of a DIR/submit.sh array runs: K = the
    /// array's first batch + I), its unfinished tasks one after the other unless --jobs.
    #[arg(long, value_name = "K", conflicts_with = "all")]
    pub batch: Option<usize>,
    /// Every unfinished task, in parallel.
    #[arg(long)]
    pub all: bool,
    #[command(flatten)]
    pub jobs: JobsArgs,
}

#[derive(Args, Debug)]
pub struct StatusArgs {
    pub dir: PathBuf,
}

/// `A..B`: task indices A to B − 1.
fn task_range(s: &str) -> Result<std::ops::Range<usize>, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("'{s}' is not a range A..B (B not included)"))?;
    let parse = |x: &str| {
        x.trim()
            .parse::<usize>()
            .map_err(|_| format!("'{x}' in '{s}' is not a task index"))
    };
    let (a, b) = (parse(a)?, parse(b)?);
    if b <= a {
        return Err(format!("the range {s} is empty (B must be above A)"));
    }
    Ok(a..b)
}

#[derive(Args, Debug)]
pub struct CollectArgs {
    pub dir: PathBuf,
    /// Succeed even when tasks are missing (they are listed in summary.json's missing_tasks).
    #[arg(long)]
    pub partial: bool,
}

#[derive(Args, Debug, Clone)]
pub struct JobsArgs {
    /// Tasks run at once (default: the cores available).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
}

#[derive(Args, Debug, Clone)]
pub struct SlurmArgs {
    /// Slurm partition of the job arrays (#SBATCH --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account of the job arrays (#SBATCH --account).
    #[arg(long)]
    pub account: Option<String>,
    /// Collisions per second of one task on one core of the cluster, to size the batches
    /// [default: measured here, a ~1 s run of an N = 625 task].
    #[arg(long, value_name = "PER_S", value_parser = crate::args::positive)]
    pub rate: Option<f64>,
    /// Wall time each array element aims at, minutes (at least 1; a task longer than this is a
    /// batch of its own).
    #[arg(long, value_name = "MIN", default_value_t = slurm::DEFAULT_TARGET_SECONDS / 60.0, value_parser = crate::args::positive)]
    pub target_minutes: f64,
    /// The cluster's MaxArraySize (array indices 0 .. N-1) [default: `scontrol show config`, else
    /// Slurm's default 1001].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_array_size: Option<u64>,
    /// Most jobs (array elements) queued at once [default: MaxJobCount of `scontrol show config`,
    /// else Slurm's default 10000].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_submit_jobs: Option<u64>,
    /// Tasks per array element, fixed, instead of sizing batches by time.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub tasks_per_batch: Option<u64>,
}

#[derive(Args, Debug, Clone)]
pub struct GridArgs {
    /// A named grid instead of the flags below: quick or paper (see `helfand reproduce`).
    #[arg(long, conflicts_with_all = ["n", "nu", "trajectories", "seed", "collisions_per_disk", "time_te", "equilibrate", "lattice", "start", "dt_te", "dt_scan_te"])]
    pub budget: Option<Budget>,
    /// Disk numbers: a comma list, e.g. 169,625.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub n: Option<String>,
    /// Packing fractions: a comma list 0.1,0.3 or an inclusive range A:B:STEP.
    #[arg(long, value_name = "LIST|A:B:STEP", allow_hyphen_values = true)]
    pub nu: Option<String>,
    /// Trajectories per state: seeds S … S+K−1.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub trajectories: u32,
    /// First seed S.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Measurement length per task in collisions per disk, or auto: the shortest run in which
    /// the convergence rule reaches its box cut-off (3 candidate windows from 3 τ_box on, lags to
    /// 24–34 τ_box and at least 40 t_E, ×10 since windows are capped at a tenth of the run).
    #[arg(
        long,
        value_name = "C|auto",
        conflicts_with = "time_te",
        allow_hyphen_values = true
    )]
    pub collisions_per_disk: Option<String>,
    /// Measurement length per task in Enskog mean free times t_E (instead of auto).
    #[arg(long = "time", value_name = "T_E", value_parser = crate::args::positive)]
    pub time_te: Option<f64>,
    /// Equilibration per task in collisions per disk, or auto: 100 below nu = 0.6, 1000 below
    /// 0.7, 5000 above, and at least 3 box relaxation times.
    #[arg(
        long,
        value_name = "C|auto",
        default_value = "auto",
        allow_hyphen_values = true
    )]
    pub equilibrate: String,
    /// Start lattice: auto (square up to its reach π/4·N/sites, the triangular crystal in its
    /// commensurate box above; N must then factorise as columns × rows with rows even and an
    /// aspect ratio within [1/2, 2], else the plan is refused naming the nearest N), square or
    /// triangular.
    #[arg(long, default_value = "auto")]
    pub lattice: String,
    /// How a state's trajectories start: lattice (each melts its own lattice start), branch (the
    /// state's lattice equilibrated once by a start job, DIR/starts/; each trajectory branches
    /// from it with its own Maxwell velocities and decorrelates for a fixed span before it
    /// measures), auto: branch at nu >= 0.6, lattice below, or compress: as auto, each start
    /// made by compressing a liquid equilibrated at nu = 0.55 (as `helfand eos run`).
    #[arg(long, value_name = "HOW", default_value = "auto")]
    pub start: String,
    /// Keep MCAP recordings in DIR/recordings/: none, first (the first seed of each state) or
    /// all. The analysis never needs them.
    #[arg(long, value_name = "WHICH", default_value = "none")]
    pub record: String,
    /// Δt of the headline η, ζ, λ, in t_E.
    #[arg(long = "dt", value_name = "T_E", default_value_t = PlanAnalysis::default().dt_te, value_parser = crate::args::positive)]
    pub dt_te: f64,
    /// The Δt scan of every task (paper Fig. 7), in t_E, comma separated.
    #[arg(long = "dt-scan", value_name = "LIST", value_delimiter = ',', default_values_t = sweep::DEFAULT_DT_SCAN_TE, value_parser = crate::args::positive)]
    pub dt_scan_te: Vec<f64>,
}

impl GridArgs {
    fn grid(&self) -> Result<Grid> {
        let n = self
            .n
            .as_deref()
            .context("--n is required (a list such as 169,625), or --budget")?;
        let nu = self
            .nu
            .as_deref()
            .context("--nu is required (a list 0.1,0.3 or a range A:B:STEP), or --budget")?;
        let run_length = match (self.time_te, self.collisions_per_disk.as_deref()) {
            (Some(t), _) => Some(RunLength::enskog_times(t)),
            (None, None | Some("auto")) => None,
            (None, Some(c)) => Some(RunLength::CollisionsPerDisk(
                crate::args::positive(c)
                    .map_err(|e| anyhow::anyhow!("--collisions-per-disk: {e}"))?,
            )),
        };
        let equilibrate = match self.equilibrate.as_str() {
            "auto" => Equilibration::Auto,
            c => Equilibration::CollisionsPerDisk(
                crate::args::non_negative(c).map_err(|e| anyhow::anyhow!("--equilibrate: {e}"))?,
            ),
        };
        let lattice = match self.lattice.as_str() {
            "auto" => LatticeChoice::Auto,
            "square" => LatticeChoice::Square,
            "triangular" => LatticeChoice::Triangular,
            other => {
                bail!("--lattice: unknown lattice '{other}' (expected auto, square or triangular)")
            }
        };
        let start = match self.start.as_str() {
            "auto" => StartChoice::Auto,
            "lattice" => StartChoice::Lattice,
            "branch" => StartChoice::Branch,
            "compress" => StartChoice::Compress,
            other => {
                bail!(
                    "--start: unknown start '{other}' (expected auto, lattice, branch or compress)"
                )
            }
        };
        Ok(Grid {
            start,
            n: crate::grid::parse_n_list(n).map_err(anyhow::Error::msg)?,
            nu: crate::grid::parse_nu_list(nu).map_err(anyhow::Error::msg)?,
            trajectories: self.trajectories,
            seed: self.seed,
            run_length,
            equilibrate,
            lattice,
            record: record_choice(&self.record)?,
        })
    }

    /// The plan these flags ask for.
    pub fn plan(&self) -> Result<SweepPlan> {
        let command_line: Vec<String> = std::env::args().collect();
        match self.budget {
            Some(b) => {
                let plan = sweep::budget::budget_plan(b, command_line)
                    .map_err(crate::args::sweep_error)?;
                // --record applies to a budget too
                let record = record_choice(&self.record)?;
                if record == RecordChoice::None {
                    return Ok(plan);
                }
                let mut grids = plan.grids.clone();
                for g in &mut grids {
                    g.record = record;
                }
                let mut recorded = sweep::plan(&grids, &plan.analysis, plan.command_line)
                    .map_err(crate::args::sweep_error)?;
                recorded.budget = plan.budget;
                Ok(recorded)
            }
            None => {
                let analysis = PlanAnalysis {
                    dt_te: self.dt_te,
                    dt_scan_te: self.dt_scan_te.clone(),
                };
                sweep::plan(&[self.grid()?], &analysis, command_line)
                    .map_err(crate::args::sweep_error)
            }
        }
    }
}

fn record_choice(s: &str) -> Result<RecordChoice> {
    Ok(match s {
        "none" => RecordChoice::None,
        "first" => RecordChoice::First,
        "all" => RecordChoice::All,
        other => bail!("--record: unknown choice '{other}' (expected none, first or all)"),
    })
}

pub fn run(args: SweepArgs) -> Result<ExitCode> {
    match args.action {
        Some(SweepAction::Plan(a)) => {
            let plan = a.grid.plan()?;
            write_plan(&a.dir, &plan, a.force)?;
            let (sub, rate) = write_submission(&a.dir, &plan, &a.slurm)?;
            let starts = if plan.starts.is_empty() {
                String::new()
            } else {
                format!(
                    " after {} starts of branched states in {} array(s) they wait for",
                    plan.starts.len(),
                    sub.start_arrays.len()
                )
            };
            println!(
                "planned {} tasks in {}; run them with `helfand sweep run {} --all`, or on Slurm with `{}` ({} batches in {} job arrays{starts})",
                plan.tasks.len(),
                a.dir.display(),
                a.dir.display(),
                SweepDir::new(&a.dir).submit_path().display(),
                sub.batches.ranges.len(),
                sub.arrays.len()
            );
            print_estimate(&plan, Some(rate));
            Ok(ExitCode::SUCCESS)
        }
        Some(SweepAction::Run(a)) => run_command(a),
        Some(SweepAction::Status(a)) => status(&a.dir),
        Some(SweepAction::Collect(a)) => {
            let plan = read_plan(&a.dir)?;
            collect(&a.dir, &plan, a.partial)
        }
        None => {
            let Some(dir) = &args.out else {
                bail!("give --out DIR for the sweep (or a subcommand: plan, run, collect)");
            };
            let plan = args.grid.plan()?;
            sweep_all(dir, &plan, args.force, args.jobs.jobs)
        }
    }
}

/// Plan (or resume) in `dir`, run every unfinished task, collect: the one-process sweep, also
/// `helfand reproduce`.
pub fn sweep_all(dir: &Path, plan: &SweepPlan, force: bool, jobs: Option<u32>) -> Result<ExitCode> {
    // the Ctrl-C handler first, so a signal during planning is a clean stop too
    crate::shared::stop_flag()?;
    write_plan(dir, plan, force)?;
    if run_unfinished(dir, plan, None, jobs)? {
        return Ok(ExitCode::from(130));
    }
    collect(dir, plan, false)
}

/// Writes the plan into `dir`, or checks that the plan already there is the same sweep (then
/// nothing is rewritten: a resumed sweep keeps its files).
fn write_plan(dir: &Path, plan: &SweepPlan, force: bool) -> Result<()> {
    SweepDir::new(dir).create(plan, force).map_err(|e| match e {
        e @ SweepError::DifferentSweep { .. } => anyhow::anyhow!(
            "{e}; use another directory, or pass --force to replace the plan (its finished tasks that differ from the new plan are then rerun)"
        ),
        other => crate::args::sweep_error(other),
    })?;
    Ok(())
}

/// MaxArraySize and MaxJobCount of `scontrol show config`, where Slurm is installed.
fn cluster_limits() -> (Option<usize>, Option<usize>) {
    let Ok(out) = std::process::Command::new("scontrol")
        .args(["show", "config"])
        .output()
    else {
        return (None, None);
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let value = |key: &str| {
        text.lines().find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == key)
                .then(|| v.trim().parse::<usize>().ok())
                .flatten()
        })
    };
    (value("MaxArraySize"), value("MaxJobCount"))
}

/// Writes DIR/batches.json, DIR/sweep.sbatch and DIR/submit.sh (replacing earlier ones: they
/// are derived from the plan); returns the submission and the rate it was sized with.
fn write_submission(
    dir: &Path,
    plan: &SweepPlan,
    args: &SlurmArgs,
) -> Result<(slurm::Submission, f64)> {
    let sweep_dir = SweepDir::new(dir);
    let rate = match args.rate {
        Some(r) => r,
        None => {
            let r = measure_throughput()?;
            eprintln!(
                "measured {:.2} M collisions per CPU-second here; the batches are sized with it (--rate for the cluster's)",
                r / 1e6
            );
            r
        }
    };
    let (array_size, job_count) = cluster_limits();
    let limits = slurm::Limits {
        max_array_size: args
            .max_array_size
            .map(|x| x as usize)
            .or(array_size)
            .unwrap_or(slurm::DEFAULT_MAX_ARRAY_SIZE),
        max_submit_jobs: args
            .max_submit_jobs
            .map(|x| x as usize)
            .or(job_count)
            .unwrap_or(slurm::DEFAULT_MAX_SUBMIT_JOBS),
        target_seconds: (args.target_minutes * 60.0).max(slurm::MIN_BATCH_SECONDS),
        rate,
        tasks_per_batch: args.tasks_per_batch.map(|x| x as usize),
    };
    let sub = slurm::submission(plan, &limits);
    let abs_dir = std::path::absolute(dir)
        .with_context(|| format!("cannot make {} absolute", dir.display()))?;
    let binary = std::env::current_exe().context("cannot find the helfand binary's path")?;
    let largest_bytes = plan
        .tasks
        .iter()
        .filter_map(|t| t.spec().estimated_memory_bytes().ok())
        .max()
        .unwrap_or(0);
    let max_n = plan.tasks.iter().map(|t| t.n).max().unwrap_or(0) as u64;
    // the engine's estimate, the analysis (D's multiple-tau positions: ~2 KiB per disk), the
    // program itself; at least 256 MiB
    let mem_mib = ((largest_bytes + max_n * 2048 + (64 << 20)) >> 20).max(256);
    let job = slurm::JobOptions {
        partition: args.partition.clone(),
        account: args.account.clone(),
        mem_mib,
    };
    std::fs::create_dir_all(sweep_dir.slurm_dir())
        .with_context(|| format!("cannot create {}", sweep_dir.slurm_dir().display()))?;
    sweep_dir
        .write_batches(&sub.batches)
        .map_err(crate::args::sweep_error)?;
    let job_script = sub.job_script(&binary, &abs_dir, &job);
    write_replacing(&sweep_dir.sbatch_path(), true, |out| {
        Ok(out.write_all(job_script.as_bytes())?)
    })?;
    if !plan.starts.is_empty() {
        let start_script = sub.start_job_script(&binary, &abs_dir, &job);
        write_replacing(&sweep_dir.starts_sbatch_path(), true, |out| {
            Ok(out.write_all(start_script.as_bytes())?)
        })?;
    }
    let submit = sub.submit_script(&abs_dir, &limits);
    let submit_path = sweep_dir.submit_path();
    write_replacing(&submit_path, true, |out| {
        Ok(out.write_all(submit.as_bytes())?)
    })?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&submit_path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", submit_path.display()))?;
    }
    if let Some(note) = &sub.note {
        eprintln!("note: {note}");
    }
    Ok((sub, rate))
}

/// Collisions per CPU-second of one task here: a short run (N = 625, ν = 0.5, about
/// 2 · 10⁶ collisions, ~1 s) through the same engine + analyser as every task, timed by the
/// thread's CPU clock (other load on the machine slows the wall clock, not this).
pub fn measure_throughput() -> Result<f64> {
    let task = Task {
        index: 0,
        n: 625,
        nu: 0.5,
        seed: 1,
        lattice: helfand_engine::Lattice::Square,
        equilibrate_per_disk: 100.0,
        measure: RunLength::CollisionsPerDisk(6000.0),
        record: false,
        start: None,
    };
    let never = std::sync::atomic::AtomicBool::new(false);
    let wall = std::time::Instant::now();
    let t0 = crate::shared::cpu_seconds(wall);
    let r = sweep::run_task(&task, &PlanAnalysis::default(), None, None, &never)
        .map_err(crate::args::sweep_error)?
        .expect("a run without a stop flag finishes");
    let seconds = (crate::shared::cpu_seconds(wall) - t0).max(1e-6);
    Ok(r.total_collisions as f64 / seconds)
}

fn read_plan(dir: &Path) -> Result<SweepPlan> {
    SweepDir::new(dir).plan().map_err(|e| match e {
        SweepError::NoPlan { path, dir, source } => anyhow::anyhow!(
            "cannot read {} (is {} a sweep directory? make one with `helfand sweep plan`): {source}",
            path.display(),
            dir.display()
        ),
        other => crate::args::sweep_error(other),
    })
}

fn run_command(a: RunArgs) -> Result<ExitCode> {
    let plan = read_plan(&a.dir)?;
    let dir = SweepDir::new(&a.dir);
    if a.all || a.tasks.is_some() || a.batch.is_some() {
        let (range, jobs) = match (&a.tasks, a.batch) {
            (Some(r), _) => (Some(r.clone()), a.jobs.jobs),
            (None, Some(k)) => {
                let batches = dir.batches().map_err(crate::args::sweep_error)?;
                let range = batches.range(k).with_context(|| {
                    format!(
                        "batch {k} is not in {} ({} batches)",
                        dir.batches_path().display(),
                        batches.ranges.len()
                    )
                })?;
                // an array element asks for one CPU
                (Some(range), Some(a.jobs.jobs.unwrap_or(1)))
            }
            (None, None) => (None, a.jobs.jobs),
        };
        if let Some(r) = &range {
            if r.end > plan.tasks.len() {
                bail!(
                    "tasks {}..{} are not in {} ({} tasks: 0..{})",
                    r.start,
                    r.end,
                    dir.plan_path().display(),
                    plan.tasks.len(),
                    plan.tasks.len()
                );
            }
        }
        return Ok(if run_unfinished(&a.dir, &plan, range, jobs)? {
            ExitCode::from(130)
        } else {
            ExitCode::SUCCESS
        });
    }
    if let Some(s) = &a.start_job {
        return make_start_command(&dir, &plan, s);
    }
    let index = match a.task {
        Some(i) => i,
        None => match std::env::var("SLURM_ARRAY_TASK_ID") {
            Ok(v) => v.trim().parse().with_context(|| {
                format!("SLURM_ARRAY_TASK_ID is '{v}', not a task index")
            })?,
            Err(_) => bail!(
                "which task? give --task I (0..{}), run inside a Slurm job array (SLURM_ARRAY_TASK_ID), or --all",
                plan.tasks.len().saturating_sub(1)
            ),
        },
    };
    let task = dir.task(&plan, index)?;
    if dir.result(task)?.is_some() {
        eprintln!(
            "task {index} is already finished: {}",
            dir.result_path(task).display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    // the estimate `run --all` and `simulate` check, before anything is allocated
    if let Ok(bytes) = task.spec().estimated_memory_bytes() {
        helfand_study::check_memory(bytes, helfand_study::available_memory_bytes())
            .map_err(crate::args::memory_hint)?;
    }
    let Some(_lock) = dir.claim(task).map_err(crate::args::sweep_error)? else {
        eprintln!(
            "task {index} is being run by another `sweep run`: {}",
            dir.running_path(task).display()
        );
        return Ok(ExitCode::SUCCESS);
    };
    let stop = crate::shared::stop_flag()?;
    // a branch's start first, made here under its claim if it is missing
    if let Some(s) = &task.start {
        let job = s.job();
        match dir.ensure_start(job, &stop).map_err(crate::args::sweep_error)? {
            StartReady::Ready(_) => {}
            StartReady::Elsewhere => bail!(
                "task {index} branches from start {} (N = {}, nu = {}), which another `sweep run` is making ({}); run task {index} again when it is done",
                job.index,
                job.n,
                job.nu,
                dir.start_running_path(job).display()
            ),
            StartReady::Interrupted => {
                eprintln!("interrupted: start {} of task {index} was not made and left no file", job.index);
                return Ok(ExitCode::from(130));
            }
        }
    }
    match dir
        .run_task(&plan, task, &stop)
        .map_err(crate::args::sweep_error)?
    {
        Some(r) => {
            eprintln!(
                "task {index} (N = {}, nu = {}, seed {}): {} collisions in {:.1} s",
                task.n, task.nu, task.seed, r.total_collisions, r.wall_seconds
            );
            Ok(ExitCode::SUCCESS)
        }
        None => {
            eprintln!("interrupted: task {index} did not finish and left no result");
            Ok(ExitCode::from(130))
        }
    }
}

/// `sweep run DIR --start-job [S]`: makes start S (or $SLURM_ARRAY_TASK_ID's) unless it is there.
fn make_start_command(dir: &SweepDir, plan: &SweepPlan, s: &str) -> Result<ExitCode> {
    let index: usize = if s == "slurm" {
        let v = std::env::var("SLURM_ARRAY_TASK_ID").map_err(|_| {
            anyhow::anyhow!(
                "which start? give --start-job S (0..{}) or run inside a Slurm job array (SLURM_ARRAY_TASK_ID)",
                plan.starts.len().saturating_sub(1)
            )
        })?;
        v.trim()
            .parse()
            .with_context(|| format!("SLURM_ARRAY_TASK_ID is '{v}', not a start index"))?
    } else {
        s.parse()
            .map_err(|_| anyhow::anyhow!("--start-job: '{s}' is not a start index"))?
    };
    let job: &StartJob = dir
        .start_job(plan, index)
        .map_err(crate::args::sweep_error)?;
    if dir.start(job).map_err(crate::args::sweep_error)?.is_some() {
        eprintln!(
            "start {index} is already made: {}",
            dir.start_path(job).display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    if let Ok(bytes) = job.spec().estimated_memory_bytes() {
        helfand_study::check_memory(bytes, helfand_study::available_memory_bytes())
            .map_err(crate::args::memory_hint)?;
    }
    let stop = crate::shared::stop_flag()?;
    match dir
        .ensure_start(job, &stop)
        .map_err(crate::args::sweep_error)?
    {
        StartReady::Ready(r) => {
            eprintln!(
                "start {index} (N = {}, nu = {}): {} collisions in {:.1} s, {}",
                job.n,
                job.nu,
                r.total_collisions,
                r.wall_seconds,
                dir.start_path(job).display()
            );
            Ok(ExitCode::SUCCESS)
        }
        StartReady::Elsewhere => bail!(
            "start {index} is being made by another `sweep run`: {}",
            dir.start_running_path(job).display()
        ),
        StartReady::Interrupted => {
            eprintln!("interrupted: start {index} was not made and left no file");
            Ok(ExitCode::from(130))
        }
    }
}

/// The progress bar of [`run_unfinished`].
struct Bar {
    dir: PathBuf,
    tasks: usize,
    bar: ProgressBar,
    finished: AtomicUsize,
    todo: AtomicUsize,
}

impl RunProgress for Bar {
    fn starts(&self, todo: &[&StartJob]) {
        eprintln!(
            "{}: making {} equilibrated starts of branched states first (DIR/starts/)",
            self.dir.display(),
            todo.len()
        );
    }

    fn start(&self, done: usize, todo: &[&Task]) {
        if done > 0 {
            eprintln!(
                "{}: {done} of {} tasks already finished, running the other {}",
                self.dir.display(),
                self.tasks,
                todo.len()
            );
        }
        if todo.is_empty() {
            return;
        }
        let total: f64 = todo.iter().map(|t| t.estimated_collisions()).sum();
        self.todo.store(todo.len(), Ordering::Relaxed);
        self.bar.set_length(total.ceil() as u64);
        self.bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {msg} eta {eta}",
            )
            .expect("valid template"),
        );
        self.bar.set_message(format!("0/{} tasks", todo.len()));
        self.bar.enable_steady_tick(Duration::from_millis(500));
    }

    fn finished(&self, task: &Task) {
        let k = self.finished.fetch_add(1, Ordering::Relaxed) + 1;
        self.bar.inc(task.estimated_collisions().round() as u64);
        self.bar
            .set_message(format!("{k}/{} tasks", self.todo.load(Ordering::Relaxed)));
    }
}

/// Runs every unfinished task of the plan in parallel; true if interrupted (finished tasks are
/// kept, the others left for the next run).
fn run_unfinished(
    dir: &Path,
    plan: &SweepPlan,
    range: Option<std::ops::Range<usize>>,
    jobs: Option<u32>,
) -> Result<bool> {
    let jobs = jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let stop = crate::shared::stop_flag()?;
    let selected = range.as_ref().map_or(plan.tasks.len(), |r| r.len());
    let bar = Bar {
        dir: dir.to_path_buf(),
        tasks: selected,
        bar: ProgressBar::new(0),
        finished: AtomicUsize::new(0),
        todo: AtomicUsize::new(0),
    };
    let result = SweepDir::new(dir).run_unfinished(plan, range, jobs, &stop, &bar);
    bar.bar.finish_and_clear();
    let ran = match result {
        Ok(r) => r,
        Err(SweepError::Stopped { ran, source }) => {
            return Err(crate::args::sweep_error(*source).context(format!(
                "{ran} tasks finished and were kept; rerun to resume"
            )));
        }
        Err(SweepError::Memory { source, .. }) => {
            return Err(crate::args::memory_hint(source).context("with --jobs tasks at once"));
        }
        Err(e) => return Err(crate::args::sweep_error(e)),
    };
    if ran.todo == 0 {
        return Ok(false);
    }
    if ran.elsewhere > 0 {
        eprintln!(
            "{} tasks were left to another `sweep run` of {} that had claimed or finished them (or was making their start)",
            ran.elsewhere,
            dir.display()
        );
    }
    if ran.interrupted {
        eprintln!(
            "interrupted: {} of {} tasks finished and are kept in {}; rerun the same command to resume",
            ran.already_done + ran.ran,
            plan.tasks.len(),
            SweepDir::new(dir).tasks_dir().display()
        );
        return Ok(true);
    }
    eprintln!(
        "{} tasks in {:.1} s of wall time",
        ran.ran, ran.wall_seconds
    );
    Ok(false)
}

/// Reads every finished task, writes the summary files, lists what is missing.
fn collect(dir: &Path, plan: &SweepPlan, partial: bool) -> Result<ExitCode> {
    let sweep_dir = SweepDir::new(dir);
    let collected = sweep_dir.collect(plan).map_err(crate::args::sweep_error)?;
    let summary = &collected.summary;
    print_table(summary);
    eprintln!(
        "collected {} of {} tasks into {} ({} states): {:.3} M collisions in {:.1} s of task wall time ({:.2} M collisions per task-second)",
        collected.results,
        plan.tasks.len(),
        sweep_dir.summary_path().display(),
        summary.states.len(),
        collected.collisions as f64 / 1e6,
        collected.task_seconds,
        collected.collisions as f64 / collected.task_seconds.max(1e-9) / 1e6
    );
    if !summary.missing_tasks.is_empty() {
        let list: Vec<String> = summary
            .missing_tasks
            .iter()
            .map(|i| i.to_string())
            .collect();
        // a result file that is there but of another task (an earlier plan) is not this one's
        let stale: Vec<String> = summary
            .missing_tasks
            .iter()
            .filter(|&&i| sweep_dir.result_path(&plan.tasks[i]).exists())
            .map(|i| i.to_string())
            .collect();
        let why = if stale.is_empty() {
            String::new()
        } else {
            format!(
                " ({} of them, task {}, has a result file of a task that differs from the plan, e.g. of an earlier plan: it is rerun)",
                stale.len(),
                stale.join(",")
            )
        };
        eprintln!(
            "missing {} tasks: {}{why}",
            summary.missing_tasks.len(),
            list.join(",")
        );
        if !partial {
            eprintln!("run them (`helfand sweep run {} --all`, or resubmit the job array) and collect again, or pass --partial", dir.display());
            return Ok(ExitCode::FAILURE);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(summary: &sweep::Summary) {
    use helfand_analysis::Transport;
    let ratio = |a: &helfand_analysis::Analysis, t: Transport| {
        let c = a.coefficient(t);
        match c.ratio_enskog_stderr {
            Some(e) => format!("{:.4}±{:.4}", c.ratio_enskog, e),
            None => format!("{:.4}", c.ratio_enskog),
        }
    };
    println!(
        "{:>6} {:>6} {:>4} {:>16} {:>16} {:>16} {:>16} {:>18} drift",
        "N", "nu", "K", "D/D_E", "eta/eta_E", "zeta/zeta_E", "lambda/lambda_E", "Z"
    );
    for s in &summary.states {
        let a = &s.analysis;
        let p = &a.pressure;
        println!(
            "{:>6} {:>6} {:>4} {:>16} {:>16} {:>16} {:>16} {:>18} {}",
            s.n,
            s.nu,
            a.trajectories,
            ratio(a, Transport::Diffusion),
            ratio(a, Transport::ShearViscosity),
            ratio(a, Transport::BulkViscosity),
            ratio(a, Transport::HeatConductivity),
            match p.z_stderr {
                Some(e) => format!("{:.4}±{:.4}", p.z, e),
                None => format!("{:.4}", p.z),
            },
            match &s.drift {
                Some(d) if d.z_unsteady() && d.psi6_unsteady() => "Z, Psi6 drift",
                Some(d) if d.z_unsteady() => "Z drifts",
                Some(d) if d.psi6_unsteady() => "Psi6 drifts",
                Some(_) => "-",
                None => "?",
            }
        );
    }
}

/// Prints the sweep's estimated cost (collisions at `rate` per second and core, default
/// [`ASSUMED_COLLISIONS_PER_SECOND`]); returns the CPU hours.
pub fn print_estimate(plan: &SweepPlan, rate: Option<f64>) -> f64 {
    let rate = rate.unwrap_or(ASSUMED_COLLISIONS_PER_SECOND);
    let collisions: f64 = plan
        .tasks
        .iter()
        .map(Task::estimated_collisions)
        .sum::<f64>()
        + plan
            .starts
            .iter()
            .map(StartJob::estimated_collisions)
            .sum::<f64>();
    let cpu_hours = collisions / rate / 3600.0;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    eprintln!(
        "estimated cost: {} tasks, {:.3e} collisions, {:.2} CPU hours at {:.2} M collisions/s per core ({:.2} h of wall time on {cores} idle cores)",
        plan.tasks.len(),
        collisions,
        cpu_hours,
        rate / 1e6,
        cpu_hours / cores as f64
    );
    cpu_hours
}

/// `sweep status DIR`.
fn status(dir: &Path) -> Result<ExitCode> {
    let plan = read_plan(dir)?;
    let st = SweepDir::new(dir)
        .status(&plan)
        .map_err(crate::args::sweep_error)?;
    let squeue = |job: &str| -> Option<bool> {
        let out = std::process::Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%T"])
            .output()
            .ok()?;
        // an unknown job id is an error of squeue (the job ended long ago): not running
        Some(out.status.success() && !String::from_utf8_lossy(&out.stdout).trim().is_empty())
    };
    let here = helfand_study::sweep::dir::hostname();
    let mut running = Vec::new();
    let mut gone = Vec::new();
    let mut unknown = Vec::new();
    for (i, m) in &st.started {
        let alive = match &m.slurm_job_id {
            Some(job) => squeue(job),
            None if m.host == here => {
                Some(std::path::Path::new(&format!("/proc/{}", m.pid)).exists())
            }
            None => None,
        };
        match alive {
            Some(true) => running.push(*i),
            Some(false) => gone.push(*i),
            None => unknown.push(*i),
        }
    }
    let list = |v: &[usize]| {
        let mut s: Vec<String> = v.iter().take(20).map(|i| i.to_string()).collect();
        if v.len() > 20 {
            s.push(format!("… ({} more)", v.len() - 20));
        }
        s.join(",")
    };
    let not_started = st.tasks - st.done - st.started.len() - st.failed.len();
    println!("{}: {} tasks", dir.display(), st.tasks);
    println!("done        {}", st.done);
    println!("running     {} {}", running.len(), list(&running));
    if !unknown.is_empty() {
        println!(
            "started     {} {} (on another host, without Slurm: not known whether still running)",
            unknown.len(),
            list(&unknown)
        );
    }
    let failed: Vec<usize> = st
        .failed
        .iter()
        .map(|(i, _)| *i)
        .chain(gone.iter().copied())
        .collect();
    println!("failed      {} {}", failed.len(), list(&failed));
    for (i, m) in st.failed.iter().take(5) {
        println!(
            "  task {i}: {}",
            m.error.as_deref().unwrap_or("(no message)")
        );
    }
    if !gone.is_empty() {
        println!(
            "  {} started but their job or process is gone without a result (killed, timed out or crashed)",
            gone.len()
        );
    }
    println!("not started {not_started}");
    if st.starts > 0 {
        let started: Vec<usize> = st.starts_started.iter().map(|(i, _)| *i).collect();
        let failed: Vec<usize> = st.starts_failed.iter().map(|(i, _)| *i).collect();
        println!(
            "starts      {} of {} made; {} being made {}; {} failed {}",
            st.starts_made,
            st.starts,
            started.len(),
            list(&started),
            failed.len(),
            list(&failed)
        );
        for (i, m) in st.starts_failed.iter().take(5) {
            println!(
                "  start {i}: {}",
                m.error.as_deref().unwrap_or("(no message)")
            );
        }
    }
    match st.task_seconds_left() {
        Some(left) if st.done < st.tasks => {
            let at_once = running.len().max(1);
            println!(
                "time left   {:.2} task-hours at the finished tasks' {:.2} M collisions per task-second; {:.2} h of wall time with {at_once} running at once",
                left / 3600.0,
                st.rate().unwrap_or(0.0) / 1e6,
                left / 3600.0 / at_once as f64
            );
        }
        Some(_) => println!(
            "time left   0 (every task is done: `helfand sweep collect {}`)",
            dir.display()
        ),
        None => println!("time left   unknown until a task has finished"),
    }
    Ok(ExitCode::SUCCESS)
}
