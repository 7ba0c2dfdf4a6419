//! Sweeps over (N, ν) with K trajectories each: the plan (one task per (N, ν, seed)), running
//! one task ([`run_task`]: [`run_one`](crate::run_one) feeding a
//! [`ReplayObserver`] straight from the engine, no recording needed), and the summary over a
//! sweep's finished tasks ([`summarize`]). The files of a sweep directory (sweep.json, tasks/,
//! summary.json, summary.csv, states/) are written by the `helfand sweep` command; this module
//! holds what they contain, so the library and the command line agree on it.
//!
//! The plan, its grids and its `auto` rules are in `plan.rs` ([`plan()`]); a task, running it
//! and its result in `task.rs`; the summary in `summary.rs`; the directory in `dir.rs`.

pub mod budget;
pub mod dir;
mod drift;
mod order_drift;
mod plan;
pub mod slurm;
pub mod start;
mod stationarity;
mod summary;
mod task;

pub use dir::{SweepDir, TaskLock};
pub use plan::{
    auto_equilibrate_per_disk, auto_lattice, auto_measure_te, plan, square_reach, Equilibration,
    Grid, LatticeChoice, PlanAnalysis, RecordChoice, SweepPlan, DEFAULT_DT_SCAN_TE,
    EQUILIBRATE_BOX_TIMES, EQUILIBRATE_COEXISTENCE_PER_DISK, EQUILIBRATE_DENSE_PER_DISK,
    EQUILIBRATE_FLUID_PER_DISK,
};
pub use start::{
    fingerprint, run_start, start_check_te, StartChoice, StartJob, StartRecord, StartResult,
    StartRoute, TaskStart, BRANCH_DECORRELATE_PER_DISK, BRANCH_FROM_NU, START_FORMAT,
    START_VERSION,
};
pub use summary::{
    csv_header, csv_row, state_file_name, strain_of, summarize, StateStart, StateSummary, Strain,
    Summary, STRAIN_SE,
};
pub use task::{run_task, Task, TaskResult};

pub use drift::{drift_of, Drift, HalfZ, ZHalves, ZHalvesObserver, DRIFT_STANDARD_ERRORS};
pub use order_drift::{
    psi6_difference, psi6_drift_floor, psi6_drifts, HalfPsi6, Psi6Halves, Psi6HalvesObserver,
    PSI6_DRIFT_FLOOR, PSI6_DRIFT_STANDARD_ERRORS, PSI6_FRAMES_PER_HALF,
};
pub use stationarity::{
    mser_truncation, trend_of, Trend, MIN_TREND_BLOCKS, MSER_MAX_TRUNCATION_FRACTION,
    STATIONARITY_BLOCKS, TREND_STANDARD_ERRORS,
};

use crate::RunError;
use helfand_analysis::AnalysisError;
use helfand_engine::{EngineError, Lattice};
use std::path::PathBuf;

/// `format` of sweep.json.
pub const PLAN_FORMAT: &str = "helfand-sweep-plan";
/// `format` of a task result in tasks/.
pub const TASK_FORMAT: &str = "helfand-sweep-task";
/// `format` of summary.json.
pub const SUMMARY_FORMAT: &str = "helfand-sweep-summary";
/// Version of all three formats (a plan without start jobs included).
pub const FORMAT_VERSION: u32 = 1;
/// Version of a plan with start jobs (branched states): a helfand that reads only version 1
/// refuses it instead of running its branched tasks as lattice starts.
pub const PLAN_VERSION_BRANCHED: u32 = 2;
/// The helfand version that wrote a file.
pub const HELFAND_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Why a sweep could not be planned, run or summarized.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The Δt of the headline coefficients or of the scan is not a finite number > 0.
    #[error("the analysis intervals (dt {dt_te}, dt scan {dt_scan_te:?}, in t_E) must be finite numbers > 0")]
    BadInterval {
        /// The headline Δt, t_E.
        dt_te: f64,
        /// The Δt scan, t_E.
        dt_scan_te: Vec<f64>,
    },
    /// A grid's run length is an absolute time: a sweep's states have different t_E, so a run
    /// length is per disk or in t_E.
    #[error("a sweep's run length is in collisions per disk or in t_E, not an absolute time ({time_abs})")]
    AbsoluteRunLength {
        /// The time given.
        time_abs: f64,
    },
    /// A Δt finer than the analysis accepts ([`helfand_analysis::MIN_DT_TE`]): refused when
    /// planned, as every task would refuse it when it runs.
    #[error("the analysis interval {dt_te:e} t_E ({option}) is finer than {min_te:e} t_E, the finest grid the analysis accepts")]
    FineInterval {
        /// The option: "dt" or "dt scan".
        option: &'static str,
        /// Its value, t_E.
        dt_te: f64,
        /// The limit, t_E.
        min_te: f64,
    },
    /// A grid has no N or no ν.
    #[error("the grid is empty (no disk number N or no packing fraction nu)")]
    EmptyGrid,
    /// A grid asks for no trajectories.
    #[error("a grid needs at least 1 trajectory per state")]
    NoTrajectories,
    /// The seeds `seed … seed + trajectories − 1` do not fit in a u64.
    #[error("the seeds {seed} + {trajectories} trajectories overflow a 64-bit seed")]
    SeedOverflow {
        /// The first seed.
        seed: u64,
        /// Trajectories per state.
        trajectories: u32,
    },
    /// The same (N, ν) is in two grids.
    #[error("the state N = {n}, nu = {nu} is in two grids")]
    StateTwice {
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
    },
    /// A state cannot be built (its lattice does not fit, its box is too small, …).
    #[error("N = {n}, nu = {nu} ({lattice} start): {source}")]
    Unbuildable {
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
        /// The start lattice.
        lattice: Lattice,
        /// The engine's reason.
        #[source]
        source: EngineError,
    },
    /// A task's run failed.
    #[error("task {task} (N = {n}, nu = {nu}, seed {seed}): {source}")]
    Run {
        /// The task index.
        task: usize,
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
        /// Seed.
        seed: u64,
        /// Why.
        #[source]
        source: RunError,
    },
    /// A task's analysis failed (a run too short for its fit windows, …).
    #[error("task {task}: {source}")]
    Analysis {
        /// The task index.
        task: usize,
        /// Why.
        #[source]
        source: AnalysisError,
    },
    /// A task's analysis holds a value JSON cannot store (NaN or infinity).
    #[error("task {task} (N = {n}, nu = {nu}, seed {seed}): its analysis holds a value that is not a finite number, which a task result (JSON) cannot store; run it longer")]
    NotFinite {
        /// The task index.
        task: usize,
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
        /// Seed.
        seed: u64,
    },
    /// The trajectories of a state could not be combined.
    #[error("state N = {n}, nu = {nu}: {source}")]
    Combine {
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
        /// Why.
        #[source]
        source: AnalysisError,
    },
    /// A file or folder of the sweep directory could not be created, read or written.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// "create", "read", "write".
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A result file could not be written (see [`crate::files::write_replacing`]).
    #[error(transparent)]
    Output(#[from] crate::files::OutputFileError),
    /// The directory is not a sweep directory: its plan cannot be read.
    #[error("cannot read {} (is {} a sweep directory?): {source}", path.display(), dir.display())]
    NoPlan {
        /// The plan's path.
        path: PathBuf,
        /// The directory.
        dir: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The plan does not parse, is of another format or version, or has a malformed task.
    #[error("{}: {message}", path.display())]
    BadPlan {
        /// The plan's path.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The directory holds the plan of a different sweep.
    #[error("{} holds a different sweep ({tasks} tasks, made by `{command_line}`)", path.display())]
    DifferentSweep {
        /// The plan's path.
        path: PathBuf,
        /// Its tasks.
        tasks: usize,
        /// The command line that made it.
        command_line: String,
    },
    /// A task index outside the plan.
    #[error("task {index} is not in {} ({tasks} tasks: 0..{})", path.display(), tasks.saturating_sub(1))]
    NoSuchTask {
        /// The index asked for.
        index: usize,
        /// The plan's path.
        path: PathBuf,
        /// Tasks in the plan.
        tasks: usize,
    },
    /// A task result that does not parse (results are renamed into place whole, so it was edited).
    #[error("{} is not a task result; delete it to rerun task {task}: {message}", path.display())]
    BadResult {
        /// The result's path.
        path: PathBuf,
        /// The task index.
        task: usize,
        /// The parser's message.
        message: String,
    },
    /// A task result of another format or version (a future helfand's): not read as this one's.
    #[error("{} is {format} version {version} (written by helfand {helfand_version}); this helfand reads {} version {}: collect it with that helfand, or delete it to rerun task {task}", path.display(), TASK_FORMAT, FORMAT_VERSION)]
    ResultVersion {
        /// The result's path.
        path: PathBuf,
        /// The task index.
        task: usize,
        /// Its format name.
        format: String,
        /// Its format version.
        version: u32,
        /// The helfand version that wrote it.
        helfand_version: String,
    },
    /// A file that is not JSON or not the sweep file it should be.
    #[error("{} is not valid JSON or not a sweep summary: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A summary of another format or version.
    #[error("{} is not a helfand sweep summary (found {found}; expected format \"helfand-sweep-summary\", version 1)", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Its format and version.
        found: String,
    },
    /// The path is not a directory.
    #[error("{} is not a directory (expected a sweep directory with summary.json)", path.display())]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// The tasks to run at once would not fit in memory.
    #[error("{jobs} tasks at once: {source}")]
    Memory {
        /// Tasks at once.
        jobs: usize,
        /// The estimate against what is available.
        #[source]
        source: crate::MemoryError,
    },
    /// A start job's run failed.
    #[error("start {start} (N = {n}, nu = {nu}): {source}")]
    Start {
        /// The start's index.
        start: usize,
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
        /// Why.
        #[source]
        source: RunError,
    },
    /// A branched task's start file is missing (or made for another start job).
    #[error("task {task} branches from start {start}, whose file {} is missing; make it with `helfand sweep run DIR --start-job {start}` (or `--all`)", path.display())]
    StartMissing {
        /// The task index.
        task: usize,
        /// The start's index.
        start: usize,
        /// The start file.
        path: PathBuf,
    },
    /// A start file that does not parse, is of another version, or whose configuration does not
    /// match its fingerprint (starts are renamed into place whole, so it was edited or damaged).
    #[error("{} is not a usable start: {message}; delete it to remake start {start}", path.display())]
    BadStart {
        /// The start file.
        path: PathBuf,
        /// The start's index.
        start: usize,
        /// What is wrong.
        message: String,
    },
    /// A start index outside the plan.
    #[error("start {index} is not in {} ({starts} starts{})", path.display(), if *starts == 0 { String::new() } else { format!(": 0..{}", starts - 1) })]
    NoSuchStart {
        /// The index asked for.
        index: usize,
        /// The plan's path.
        path: PathBuf,
        /// Starts in the plan.
        starts: usize,
    },
    /// Another process is making a start this run needs.
    #[error("start {start} (N = {n}, nu = {nu}) is being made by another `sweep run` ({}); run again when it is done", path.display())]
    StartElsewhere {
        /// The start's index.
        start: usize,
        /// Disks.
        n: usize,
        /// Packing fraction.
        nu: f64,
        /// Its claim.
        path: PathBuf,
    },
    /// Running stopped at an error; the tasks finished before it are kept.
    #[error("{ran} tasks finished and were kept: {source}")]
    Stopped {
        /// Tasks finished (and written) in this run.
        ran: usize,
        /// The first error.
        #[source]
        source: Box<SweepError>,
    },
}
