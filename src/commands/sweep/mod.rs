//! `helfand sweep`: a grid of (N, ν) states × K trajectories, one task per (N, ν, seed), run in
//! parallel over the cores or as a Slurm job array, resumable, summarized per state. The
//! directory (the contract shared with `fit`/`plot`):
//!
//! * `DIR/sweep.json`: the plan ([`helfand_study::sweep::SweepPlan`]); `DIR/sweep.sbatch`: its job array;
//! * `DIR/tasks/task-I.json`: one finished task each ([`helfand_study::sweep::TaskResult`]), written
//!   through a temporary name and renamed, so a file there is always complete;
//! * `DIR/summary.json`, `DIR/summary.csv`, `DIR/states/n{N}-nu{NU}.json`: written by `collect`
//!   (and replaced by the next `collect`: they are derived from the tasks);
//! * `DIR/recordings/`: MCAP recordings when `--record` asks; `DIR/slurm/`: the job array's logs.

use crate::output::write_replacing;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use helfand_study::sweep::dir::RunProgress;
use helfand_study::sweep::{
    self, budget::Budget, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice,
    RunLength, SweepDir, SweepError, SweepPlan, Task,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

pub mod reproduce;

/// Collisions per second of one task (engine + analyser with the default Δt scan) on one core
/// that the job array's time limit assumes: sweep tasks ran at 2.3 M collisions per CPU-second on
/// this project's 2-core VM (BENCHMARKS.md, "Sweep"); cluster cores may be slower and shared, so
/// the limit assumes 1 M/s and is [`SBATCH_TIME_MARGIN`] times the longest task's estimate (at
/// least 10 minutes).
pub const SBATCH_COLLISIONS_PER_SECOND: f64 = 1.0e6;
/// Safety factor of the job array's time limit over the estimate.
pub const SBATCH_TIME_MARGIN: f64 = 3.0;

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
    /// Write DIR/sweep.json (the tasks) and DIR/sweep.sbatch (a Slurm job array running them).
    Plan(Box<PlanArgs>),
    /// Run one task of DIR (--task I, or $SLURM_ARRAY_TASK_ID), or every unfinished one (--all).
    Run(RunArgs),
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
    #[arg(long, conflicts_with = "all")]
    pub task: Option<usize>,
    /// Every unfinished task, in parallel.
    #[arg(long)]
    pub all: bool,
    #[command(flatten)]
    pub jobs: JobsArgs,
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
    /// Slurm partition of the job array (#SBATCH --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account of the job array (#SBATCH --account).
    #[arg(long)]
    pub account: Option<String>,
}

#[derive(Args, Debug, Clone)]
pub struct GridArgs {
    /// A named grid instead of the flags below: quick or paper (see `helfand reproduce`).
    #[arg(long, conflicts_with_all = ["n", "nu", "trajectories", "seed", "collisions_per_disk", "time_te", "equilibrate", "lattice", "dt_te", "dt_scan_te"])]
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
    /// Measurement length per task in collisions per disk, or auto: 10 windows of the longest
    /// automatic fit window (D's finite-box plateau window 4·max(10 t_E, 3 τ_box), at least
    /// 20 t_E), so no automatic window is capped.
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
            (Some(t), _) => RunLength::EnskogTimes(t),
            (None, None | Some("auto")) => RunLength::Auto,
            (None, Some(c)) => RunLength::CollisionsPerDisk(
                crate::args::positive(c)
                    .map_err(|e| anyhow::anyhow!("--collisions-per-disk: {e}"))?,
            ),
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
        Ok(Grid {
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
            write_plan(&a.dir, &plan, a.force, &a.slurm)?;
            println!(
                "planned {} tasks in {}; run them with `helfand sweep run {} --all`, or on Slurm with `sbatch {}`",
                plan.tasks.len(),
                a.dir.display(),
                a.dir.display(),
                a.dir.join("sweep.sbatch").display()
            );
            print_estimate(&plan, None);
            Ok(ExitCode::SUCCESS)
        }
        Some(SweepAction::Run(a)) => run_command(a),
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
    write_plan(
        dir,
        plan,
        force,
        &SlurmArgs {
            partition: None,
            account: None,
        },
    )?;
    if run_unfinished(dir, plan, jobs)? {
        return Ok(ExitCode::from(130));
    }
    collect(dir, plan, false)
}

/// Writes the plan and its job array into `dir`, or checks that the plan already there is the
/// same sweep (then nothing is rewritten unless Slurm options are given: a resumed sweep keeps
/// its files).
fn write_plan(dir: &Path, plan: &SweepPlan, force: bool, slurm: &SlurmArgs) -> Result<()> {
    let sweep_dir = SweepDir::new(dir);
    let written = sweep_dir.create(plan, force).map_err(|e| match e {
        e @ SweepError::DifferentSweep { .. } => anyhow::anyhow!(
            "{e}; use another directory, or pass --force to replace the plan (its finished tasks that differ from the new plan are then rerun)"
        ),
        other => crate::args::sweep_error(other),
    })?;
    if !written && slurm.partition.is_none() && slurm.account.is_none() {
        return Ok(());
    }
    std::fs::create_dir_all(sweep_dir.slurm_dir())
        .with_context(|| format!("cannot create {}", sweep_dir.slurm_dir().display()))?;
    let sbatch = sbatch_script(dir, plan, slurm)?;
    write_replacing(&sweep_dir.sbatch_path(), true, |out| {
        Ok(out.write_all(sbatch.as_bytes())?)
    })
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
    if a.all {
        return Ok(if run_unfinished(&a.dir, &plan, a.jobs.jobs)? {
            ExitCode::from(130)
        } else {
            ExitCode::SUCCESS
        });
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
            dir.lock_path(task).display()
        );
        return Ok(ExitCode::SUCCESS);
    };
    let stop = crate::shared::stop_flag()?;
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

/// The progress bar of [`run_unfinished`].
struct Bar {
    dir: PathBuf,
    tasks: usize,
    bar: ProgressBar,
    finished: AtomicUsize,
    todo: AtomicUsize,
}

impl RunProgress for Bar {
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
fn run_unfinished(dir: &Path, plan: &SweepPlan, jobs: Option<u32>) -> Result<bool> {
    let jobs = jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let stop = crate::shared::stop_flag()?;
    let bar = Bar {
        dir: dir.to_path_buf(),
        tasks: plan.tasks.len(),
        bar: ProgressBar::new(0),
        finished: AtomicUsize::new(0),
        todo: AtomicUsize::new(0),
    };
    let result = SweepDir::new(dir).run_unfinished(plan, None, jobs, &stop, &bar);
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
            "{} tasks were left to another `sweep run` of {} that had claimed or finished them",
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
                Some(d) if d.z_drifts && d.psi6_drifts => "Z, Psi6 drift",
                Some(d) if d.z_drifts => "Z drifts",
                Some(d) if d.psi6_drifts => "Psi6 drifts",
                Some(_) => "-",
                None => "?",
            }
        );
    }
}

/// Prints the sweep's estimated cost (collisions at `rate` per second and core, default
/// [`SBATCH_COLLISIONS_PER_SECOND`]); returns the CPU hours.
pub fn print_estimate(plan: &SweepPlan, rate: Option<f64>) -> f64 {
    let rate = rate.unwrap_or(SBATCH_COLLISIONS_PER_SECOND);
    let collisions: f64 = plan.tasks.iter().map(Task::estimated_collisions).sum();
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

/// The job array: one task per index, one CPU each, memory and time from the largest task.
pub fn sbatch_script(dir: &Path, plan: &SweepPlan, slurm: &SlurmArgs) -> Result<String> {
    let abs_dir = std::path::absolute(dir)
        .with_context(|| format!("cannot make {} absolute", dir.display()))?;
    let binary = std::env::current_exe().context("cannot find the helfand binary's path")?;
    let largest_collisions = plan
        .tasks
        .iter()
        .map(Task::estimated_collisions)
        .fold(0.0, f64::max);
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
    let seconds = (SBATCH_TIME_MARGIN * largest_collisions / SBATCH_COLLISIONS_PER_SECOND)
        .max(600.0)
        .ceil() as u64;
    let time = format!(
        "{}-{:02}:{:02}:{:02}",
        seconds / 86400,
        seconds % 86400 / 3600,
        seconds % 3600 / 60,
        seconds % 60
    );
    let tasks = plan.tasks.len();
    let mut s = String::from("#!/bin/bash\n");
    s += &format!(
        "# helfand sweep job array, written by `helfand sweep plan` ({} {}): {tasks} tasks, one per\n\
         # array index, each `helfand sweep run DIR` with SLURM_ARRAY_TASK_ID. A finished task is never\n\
         # rerun, so resubmitting the array (or a slice of it) finishes what is missing.\n\
         # Resources of the largest task: {:.3e} collisions, about {:.0} s at {:.1} M collisions/s per\n\
         # core; the time limit is {SBATCH_TIME_MARGIN}x that (at least 10 minutes); memory: the engine's\n\
         # estimate plus the analysis and the program.\n\
         # If the cluster's MaxArraySize is below {tasks}, submit slices: sbatch --array=0-999 ...\n\
         # After the array: helfand sweep collect DIR\n",
        sweep::HELFAND_VERSION,
        plan.budget.as_deref().map_or("custom grid".to_string(), |b| format!("budget {b}")),
        largest_collisions,
        largest_collisions / SBATCH_COLLISIONS_PER_SECOND,
        SBATCH_COLLISIONS_PER_SECOND / 1e6
    );
    s += "#SBATCH --job-name=helfand-sweep\n";
    s += &format!("#SBATCH --array=0-{}\n", tasks.saturating_sub(1));
    s += "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n";
    s += &format!("#SBATCH --mem={mem_mib}M\n");
    s += &format!("#SBATCH --time={time}\n");
    s += &format!("#SBATCH --output={}/slurm/%A_%a.out\n", abs_dir.display());
    if let Some(p) = &slurm.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(a) = &slurm.account {
        s += &format!("#SBATCH --account={a}\n");
    }
    s += &format!(
        "exec {} sweep run {}\n",
        shell_quote(&binary.display().to_string()),
        shell_quote(&abs_dir.display().to_string())
    );
    Ok(s)
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}
