//! `helfand sweep`: a grid of (N, ν) states × K trajectories, one task per (N, ν, seed), run in
//! parallel over the cores or as a Slurm job array, resumable, summarized per state. The
//! directory (the contract shared with `fit`/`plot`):
//!
//! * `DIR/sweep.json`: the plan ([`helfand::sweep::SweepPlan`]); `DIR/sweep.sbatch`: its job array;
//! * `DIR/tasks/task-I.json`: one finished task each ([`helfand::sweep::TaskResult`]), written
//!   through a temporary name and renamed, so a file there is always complete;
//! * `DIR/summary.json`, `DIR/summary.csv`, `DIR/states/n{N}-nu{NU}.json`: written by `collect`
//!   (and replaced by the next `collect`: they are derived from the tasks);
//! * `DIR/recordings/`: MCAP recordings when `--record` asks; `DIR/slurm/`: the job array's logs.

use crate::output::write_replacing;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use helfand::sweep::{
    self, budget::Budget, csv_header, csv_row, grid, state_file_name, Equilibration, Grid,
    LatticeChoice, PlanAnalysis, RecordChoice, RunLength, SweepPlan, Task, TaskResult,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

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
    #[arg(long = "dt-scan", value_name = "LIST", value_delimiter = ',', default_value = "0.5,2", value_parser = crate::args::positive)]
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
            n: grid::parse_n_list(n).map_err(anyhow::Error::msg)?,
            nu: grid::parse_nu_list(nu).map_err(anyhow::Error::msg)?,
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
                let plan = sweep::budget::budget_plan(b, command_line)?;
                // --record applies to a budget too
                let record = record_choice(&self.record)?;
                if record == RecordChoice::None {
                    return Ok(plan);
                }
                let mut grids = plan.grids.clone();
                for g in &mut grids {
                    g.record = record;
                }
                let mut recorded = sweep::plan(&grids, &plan.analysis, plan.command_line)?;
                recorded.budget = plan.budget;
                Ok(recorded)
            }
            None => {
                let analysis = PlanAnalysis {
                    dt_te: self.dt_te,
                    dt_scan_te: self.dt_scan_te.clone(),
                };
                Ok(sweep::plan(&[self.grid()?], &analysis, command_line)?)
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
    super::record::stop_flag()?;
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

fn plan_path(dir: &Path) -> PathBuf {
    dir.join("sweep.json")
}

fn task_path(dir: &Path, task: &Task) -> PathBuf {
    dir.join("tasks").join(task.result_name())
}

/// Writes the plan and its job array into `dir`, or checks that the plan already there is the
/// same sweep (then nothing is rewritten: a resumed sweep keeps its files).
fn write_plan(dir: &Path, plan: &SweepPlan, force: bool, slurm: &SlurmArgs) -> Result<()> {
    std::fs::create_dir_all(dir.join("tasks"))
        .with_context(|| format!("cannot create {}", dir.join("tasks").display()))?;
    let path = plan_path(dir);
    if path.exists() {
        let existing = read_plan(dir)?;
        if existing.same_sweep(plan) {
            if slurm.partition.is_none() && slurm.account.is_none() {
                return Ok(());
            }
        } else if !force {
            bail!(
                "{} holds a different sweep ({} tasks, made by `{}`); use another directory, or pass --force to replace the plan (its finished tasks that differ from the new plan are then rerun)",
                path.display(),
                existing.tasks.len(),
                existing.command_line.join(" ")
            );
        }
    }
    let text = serde_json::to_string_pretty(plan)?;
    write_replacing(&path, true, |out| Ok(writeln!(out, "{text}")?))?;
    std::fs::create_dir_all(dir.join("slurm"))
        .with_context(|| format!("cannot create {}", dir.join("slurm").display()))?;
    let sbatch = sbatch_script(dir, plan, slurm)?;
    write_replacing(&dir.join("sweep.sbatch"), true, |out| {
        Ok(out.write_all(sbatch.as_bytes())?)
    })
}

fn read_plan(dir: &Path) -> Result<SweepPlan> {
    let path = plan_path(dir);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {} (is {} a sweep directory? make one with `helfand sweep plan`)",
            path.display(),
            dir.display()
        )
    })?;
    let plan: SweepPlan = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a sweep plan", path.display()))?;
    if plan.format != sweep::PLAN_FORMAT || plan.version != sweep::FORMAT_VERSION {
        bail!(
            "{} is {} version {}, not {} version {}",
            path.display(),
            plan.format,
            plan.version,
            sweep::PLAN_FORMAT,
            sweep::FORMAT_VERSION
        );
    }
    if let Some(t) = plan
        .tasks
        .iter()
        .enumerate()
        .find(|(i, t)| t.index != *i || t.lattice.parse::<helfand_engine::Lattice>().is_err())
    {
        bail!(
            "{}: task {} is malformed (index {}, lattice '{}')",
            path.display(),
            t.0,
            t.1.index,
            t.1.lattice
        );
    }
    Ok(plan)
}

/// The finished result of `task`, if DIR/tasks holds one for exactly this task. A result of a
/// different task (an earlier plan replaced with --force) is not finished; a file that does not
/// parse is an error (results are renamed into place whole, so it was edited by hand).
fn read_result(dir: &Path, task: &Task) -> Result<Option<TaskResult>> {
    let path = task_path(dir, task);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let result: TaskResult = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a task result; delete it to rerun task {}",
            path.display(),
            task.index
        )
    })?;
    // a result of another format or version is not read as this one's (a future version was
    // collected as if it were version 1)
    if result.format != sweep::TASK_FORMAT || result.version != sweep::FORMAT_VERSION {
        bail!(
            "{} is {} version {} (written by helfand {}); this helfand reads {} version {}: collect it with that helfand, or delete it to rerun task {}",
            path.display(),
            result.format,
            result.version,
            result.helfand_version,
            sweep::TASK_FORMAT,
            sweep::FORMAT_VERSION,
            task.index
        );
    }
    Ok((result.task == *task).then_some(result))
}

/// A claim on a task by one `sweep run` process: `DIR/tasks/RESULT.lock`, created atomically
/// (`create_new`), holding the claimant's process id; removed when the task ends. Two
/// concurrent `sweep run --all` ran every task twice; now each task is run by one of them. A
/// lock whose process is gone (killed) is stale and taken over.
struct TaskLock(PathBuf);

impl TaskLock {
    /// The lock of `task`, or `None` if another living process holds it.
    fn claim(dir: &Path, task: &Task) -> Result<Option<TaskLock>> {
        let path = dir
            .join("tasks")
            .join(format!("{}.lock", task.result_name()));
        if let Some(folder) = path.parent() {
            std::fs::create_dir_all(folder)
                .with_context(|| format!("cannot create {}", folder.display()))?;
        }
        for _ in 0..2 {
            match std::fs::File::options()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{}", std::process::id())
                        .with_context(|| format!("cannot write {}", path.display()))?;
                    return Ok(Some(TaskLock(path)));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    // alive unless its /proc entry is gone (where /proc exists at all); a lock
                    // being written (no id yet) is alive too
                    let gone = holder.is_some_and(|pid| {
                        Path::new("/proc/self").exists()
                            && !Path::new(&format!("/proc/{pid}")).exists()
                    });
                    if !gone {
                        return Ok(None);
                    }
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", path.display()))
                }
            }
        }
        Ok(None)
    }
}

impl Drop for TaskLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn run_command(a: RunArgs) -> Result<ExitCode> {
    let plan = read_plan(&a.dir)?;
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
    let Some(task) = plan.tasks.get(index) else {
        bail!(
            "task {index} is not in {} ({} tasks: 0..{})",
            plan_path(&a.dir).display(),
            plan.tasks.len(),
            plan.tasks.len().saturating_sub(1)
        );
    };
    if read_result(&a.dir, task)?.is_some() {
        eprintln!(
            "task {index} is already finished: {}",
            task_path(&a.dir, task).display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    // the estimate `run --all` and `simulate` check, before anything is allocated
    if let Ok(bytes) = task.spec().estimated_memory_bytes() {
        helfand::check_memory(bytes, helfand::available_memory_bytes())?;
    }
    let Some(_lock) = TaskLock::claim(&a.dir, task)? else {
        eprintln!(
            "task {index} is being run by another `sweep run` of {}",
            a.dir.display()
        );
        return Ok(ExitCode::SUCCESS);
    };
    let stop = super::record::stop_flag()?;
    match run_and_write(&a.dir, &plan, task, &stop)? {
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

/// Runs `task` and writes its result atomically; `None` if interrupted.
fn run_and_write(
    dir: &Path,
    plan: &SweepPlan,
    task: &Task,
    stop: &AtomicBool,
) -> Result<Option<TaskResult>> {
    let recording = if task.record {
        let folder = dir.join("recordings");
        std::fs::create_dir_all(&folder)
            .with_context(|| format!("cannot create {}", folder.display()))?;
        Some(folder.join(task.recording_name()))
    } else {
        None
    };
    let Some(result) = sweep::run_task(task, &plan.analysis, recording, stop)? else {
        return Ok(None);
    };
    let text = serde_json::to_string(&result)?;
    // JSON has no NaN or infinity (serde writes null, which does not read back as a number): a
    // result that would not load again is refused now, not when it is collected
    if serde_json::from_str::<TaskResult>(&text).is_err() {
        bail!(
            "task {} (N = {}, nu = {}, seed {}): its analysis holds a value that is not a finite number, which a task result (JSON) cannot store; run it longer",
            task.index,
            task.n,
            task.nu,
            task.seed
        );
    }
    // a stale result (of an earlier plan) is replaced; a finished one was never rerun
    write_replacing(&task_path(dir, task), true, |out| {
        Ok(writeln!(out, "{text}")?)
    })?;
    Ok(Some(result))
}

/// Runs every unfinished task of the plan in parallel; true if interrupted (finished tasks are
/// kept, the others left for the next run).
fn run_unfinished(dir: &Path, plan: &SweepPlan, jobs: Option<u32>) -> Result<bool> {
    let mut todo = Vec::new();
    for task in &plan.tasks {
        if read_result(dir, task)?.is_none() {
            todo.push(task);
        }
    }
    let done = plan.tasks.len() - todo.len();
    if done > 0 {
        eprintln!(
            "{}: {done} of {} tasks already finished, running the other {}",
            dir.display(),
            plan.tasks.len(),
            todo.len()
        );
    }
    if todo.is_empty() {
        return Ok(false);
    }
    // the largest first: the cores stay busy to the end
    todo.sort_by(|a, b| {
        b.estimated_collisions()
            .total_cmp(&a.estimated_collisions())
    });
    let jobs = jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let largest = todo[0].spec().estimated_memory_bytes();
    if let Ok(bytes) = largest {
        helfand::check_memory(
            bytes.saturating_mul(jobs.min(todo.len()) as u64),
            helfand::available_memory_bytes(),
        )
        .context("with --jobs tasks at once")?;
    }
    let stop = super::record::stop_flag()?;
    let total: f64 = todo.iter().map(|t| t.estimated_collisions()).sum();
    let bar = ProgressBar::new(total.ceil() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg} eta {eta}")
            .expect("valid template"),
    );
    bar.set_message(format!("0/{} tasks", todo.len()));
    bar.enable_steady_tick(Duration::from_millis(500));
    let finished = Mutex::new(0usize);
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the worker threads")?;
    // one worker per job, each taking the next task of the list (largest first) when it is
    // free: a parallel iterator would split the list in halves and start one worker mid-list
    let next = AtomicUsize::new(0);
    let claimed_elsewhere = AtomicUsize::new(0);
    let outcome: Mutex<Vec<Result<bool>>> = Mutex::new(Vec::new());
    pool.scope(|scope| {
        for _ in 0..jobs.min(todo.len()) {
            scope.spawn(|_| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&task) = todo.get(i) else { break };
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                // another `sweep run` may hold it, or have finished it since the list was made
                let lock = match TaskLock::claim(dir, task) {
                    Ok(Some(lock)) => lock,
                    Ok(None) => {
                        claimed_elsewhere.fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                    Err(e) => {
                        outcome.lock().expect("outcome lock").push(Err(e));
                        continue;
                    }
                };
                let r = match read_result(dir, task) {
                    Ok(Some(_)) => {
                        claimed_elsewhere.fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                    Ok(None) => run_and_write(dir, plan, task, &stop),
                    Err(e) => Err(e),
                };
                drop(lock);
                if let Ok(Some(_)) = &r {
                    let mut k = finished.lock().expect("progress lock");
                    *k += 1;
                    bar.inc(task.estimated_collisions().round() as u64);
                    bar.set_message(format!("{k}/{} tasks", todo.len()));
                }
                outcome
                    .lock()
                    .expect("outcome lock")
                    .push(r.map(|r| r.is_some()));
            });
        }
    });
    let outcome = outcome.into_inner().expect("outcome lock");
    bar.finish_and_clear();
    let mut errors = Vec::new();
    let mut ran = 0;
    for o in outcome {
        match o {
            Ok(true) => ran += 1,
            Ok(false) => {}
            Err(e) => errors.push(e),
        }
    }
    if let Some(e) = errors.into_iter().next() {
        return Err(e.context(format!(
            "{ran} tasks finished and were kept; rerun to resume"
        )));
    }
    let elsewhere = claimed_elsewhere.into_inner();
    if elsewhere > 0 {
        eprintln!(
            "{elsewhere} tasks were left to another `sweep run` of {} that had claimed or finished them",
            dir.display()
        );
    }
    if ran + elsewhere < todo.len() {
        eprintln!(
            "interrupted: {} of {} tasks finished and are kept in {}; rerun the same command to resume",
            done + ran,
            plan.tasks.len(),
            dir.join("tasks").display()
        );
        return Ok(true);
    }
    eprintln!(
        "{} tasks in {:.1} s of wall time",
        ran,
        started.elapsed().as_secs_f64()
    );
    Ok(false)
}

/// Reads every finished task, writes the summary files, lists what is missing.
fn collect(dir: &Path, plan: &SweepPlan, partial: bool) -> Result<ExitCode> {
    let mut results = Vec::new();
    for task in &plan.tasks {
        if let Some(r) = read_result(dir, task)? {
            results.push(r);
        }
    }
    let mut summary = sweep::summarize(plan, &results)?;
    let states_dir = dir.join("states");
    std::fs::create_dir_all(&states_dir)
        .with_context(|| format!("cannot create {}", states_dir.display()))?;
    for s in &summary.states {
        let text = serde_json::to_string(&s.analysis)?;
        write_replacing(&states_dir.join(state_file_name(s.n, s.nu)), true, |out| {
            Ok(writeln!(out, "{text}")?)
        })?;
    }
    for s in &mut summary.states {
        s.analysis.curves.clear();
    }
    let text = serde_json::to_string_pretty(&summary)?;
    write_replacing(&dir.join("summary.json"), true, |out| {
        Ok(writeln!(out, "{text}")?)
    })?;
    write_replacing(&dir.join("summary.csv"), true, |out| {
        writeln!(out, "{}", csv_header())?;
        for s in &summary.states {
            writeln!(out, "{}", csv_row(s))?;
        }
        Ok(())
    })?;
    print_table(&summary);
    // wall time of each task (on a busy machine larger than its CPU time)
    let task_seconds: f64 = results.iter().map(|r| r.wall_seconds).sum();
    let collisions: u64 = results.iter().map(|r| r.total_collisions).sum();
    eprintln!(
        "collected {} of {} tasks into {} ({} states): {:.3} M collisions in {:.1} s of task wall time ({:.2} M collisions per task-second)",
        results.len(),
        plan.tasks.len(),
        dir.join("summary.json").display(),
        summary.states.len(),
        collisions as f64 / 1e6,
        task_seconds,
        collisions as f64 / task_seconds.max(1e-9) / 1e6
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
            .filter(|&&i| task_path(dir, &plan.tasks[i]).exists())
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
