//! Sweeps over (N, ν) with K trajectories each: the plan (one task per (N, ν, seed)), running
//! one task ([`run_task`]: [`run_one`](crate::run_one) feeding a
//! [`ReplayObserver`] straight from the engine, no recording needed), and the summary over a
//! sweep's finished tasks ([`summarize`]). The files of a sweep directory (sweep.json, tasks/,
//! summary.json, summary.csv, states/) are written by the `helfand sweep` command; this module
//! holds what they contain, so the library and the command line agree on it.
//!
//! Run lengths (`auto`, [`auto_measure_te`]): the shortest run in which the convergence rule
//! reaches its finite-box cut-off for every coefficient: its candidate windows are capped at a
//! tenth of the run ([`helfand_analysis::AUTO_FIT_RUN_FRACTION`]), and it needs
//! [`PLATEAU_MIN_WINDOWS`](helfand_analysis::convergence::PLATEAU_MIN_WINDOWS) of them starting
//! at or after 3 τ_box on its grid a_k = 5 t_E · √2^k, i.e. lags to
//! [`plateau_reach_te`] (24–34 τ_box, at least 40 t_E): duration = 1.01 · 10 · plateau_reach_te,
//! 240–340 τ_box (the 1 % keeps round-off from capping the last window).
//! Equilibration (`auto`, [`auto_equilibrate_per_disk`]).

pub mod budget;
pub mod dir;
mod drift;
mod order_drift;
pub mod slurm;
pub mod start;
mod stationarity;
mod summary;
mod task;

pub use dir::{SweepDir, TaskLock};
pub use start::{
    fingerprint, run_start, start_check_te, StartChoice, StartJob, StartRecord, StartResult,
    StartRoute, TaskStart, BRANCH_DECORRELATE_PER_DISK, BRANCH_FROM_NU, START_FORMAT,
    START_VERSION,
};
pub use summary::{
    csv_header, csv_row, state_file_name, strain_of, summarize, StateStart, StateSummary, Strain,
    Summary, STRAIN_SE,
};
pub use task::{run_task, TaskResult};

pub use drift::{drift_of, Drift, HalfZ, ZHalves, ZHalvesObserver, DRIFT_STANDARD_ERRORS};
pub use order_drift::{
    psi6_difference, psi6_drift_floor, psi6_drifts, HalfPsi6, Psi6Halves, Psi6HalvesObserver,
    PSI6_DRIFT_FLOOR, PSI6_DRIFT_STANDARD_ERRORS, PSI6_FRAMES_PER_HALF,
};
pub use stationarity::{
    mser_truncation, trend_of, Trend, MIN_TREND_BLOCKS, MSER_MAX_TRUNCATION_FRACTION,
    STATIONARITY_BLOCKS, TREND_STANDARD_ERRORS,
};

use crate::{RunError, RunSpec, Span, DEFAULT_SAMPLE_DT_TE};
use helfand_analysis::{
    box_relaxation_time, plateau_reach_te, AnalysisError, AnalysisOptions, Interval,
    AUTO_FIT_RUN_FRACTION,
};
use helfand_engine::{EngineError, Lattice, SystemConfig};
use serde::{Deserialize, Serialize};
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

/// Equilibration below ν = 0.6, in collisions per disk (the lattice melts within a few tens).
pub const EQUILIBRATE_FLUID_PER_DISK: f64 = 100.0;
/// Equilibration for 0.6 ≤ ν < 0.7: the structural relaxation of a dense fluid is slower.
pub const EQUILIBRATE_DENSE_PER_DISK: f64 = 1000.0;
/// Equilibration for ν ≥ 0.7 (the fluid–hexatic–solid region of hard disks, ν ≈ 0.70–0.72, and
/// beyond): a start far from the equilibrium structure anneals for thousands of collisions.
pub const EQUILIBRATE_COEXISTENCE_PER_DISK: f64 = 5000.0;
/// …and never fewer than this many box relaxation times τ_box (in collisions per disk ≈ t_E),
/// so the lattice start's long-wavelength modes have decayed.
pub const EQUILIBRATE_BOX_TIMES: f64 = 3.0;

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

/// How long each task measures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunLength {
    /// [`auto_measure_te`] of each state.
    Auto,
    /// c collisions per disk.
    CollisionsPerDisk(f64),
    /// In Enskog mean free times t_E.
    EnskogTimes(f64),
}

/// How long each task equilibrates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Equilibration {
    /// [`auto_equilibrate_per_disk`] of each state.
    Auto,
    /// c collisions per disk.
    CollisionsPerDisk(f64),
}

/// Which lattice the tasks start from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatticeChoice {
    /// [`auto_lattice`]: square up to its reach, triangular above.
    Auto,
    /// The square lattice.
    Square,
    /// The triangular crystal in its commensurate box.
    Triangular,
}

/// Which tasks keep an MCAP recording (DIR/recordings/).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordChoice {
    /// No recordings.
    None,
    /// The first seed of every state.
    First,
    /// Every task.
    All,
}

/// The grid as asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Disk numbers.
    pub n: Vec<usize>,
    /// Packing fractions.
    pub nu: Vec<f64>,
    /// Trajectories (seeds) per state.
    pub trajectories: u32,
    /// Seeds `seed` … `seed + trajectories − 1`.
    pub seed: u64,
    /// Measurement length of each task.
    pub run_length: RunLength,
    /// Equilibration of each task.
    pub equilibrate: Equilibration,
    /// Start lattice of each state.
    pub lattice: LatticeChoice,
    /// Which tasks are recorded.
    pub record: RecordChoice,
    /// How its states start: a lattice per task, or branches of one equilibrated start
    /// ([`start`]); a plan written before branching has lattice starts.
    #[serde(default = "start::lattice_start")]
    pub start: StartChoice,
}

/// Analysis options of every task (the rest are [`AnalysisOptions::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanAnalysis {
    /// Δt of the headline coefficients, t_E.
    pub dt_te: f64,
    /// The Δt scan (paper Fig. 7), t_E.
    pub dt_scan_te: Vec<f64>,
}

/// The Δt scan of every task unless told otherwise (paper Fig. 7), t_E: written only here (the
/// command line takes its default from it).
pub const DEFAULT_DT_SCAN_TE: [f64; 2] = [0.5, 2.0];

impl Default for PlanAnalysis {
    /// Δt of [`AnalysisOptions::default`] (the one place it is written), the scan
    /// [`DEFAULT_DT_SCAN_TE`].
    fn default() -> Self {
        let Interval::EnskogTimes(dt_te) = AnalysisOptions::default().dt else {
            unreachable!("the analysis's default Δt is given in t_E")
        };
        PlanAnalysis {
            dt_te,
            dt_scan_te: DEFAULT_DT_SCAN_TE.to_vec(),
        }
    }
}

impl PlanAnalysis {
    /// The analysis options of every task.
    pub fn options(&self) -> AnalysisOptions {
        AnalysisOptions {
            dt: Interval::EnskogTimes(self.dt_te),
            dt_scan: self
                .dt_scan_te
                .iter()
                .map(|&x| Interval::EnskogTimes(x))
                .collect(),
            ..AnalysisOptions::default()
        }
    }
}

/// One (N, ν, seed) run, with everything resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// Its index in the plan (its result is tasks/task-I.json).
    pub index: usize,
    /// Disks.
    pub n: usize,
    /// Packing fraction.
    pub nu: f64,
    /// Seed (the initial velocities).
    pub seed: u64,
    /// The start lattice (in sweep.json "square" or "triangular").
    pub lattice: Lattice,
    /// Equilibration, collisions per disk.
    pub equilibrate_per_disk: f64,
    /// Exactly one of the two is set.
    pub measure_collisions_per_disk: Option<f64>,
    /// Measurement length in t_E (with `measure_collisions_per_disk` unset).
    pub measure_time_te: Option<f64>,
    /// Keep an MCAP recording of this task.
    pub record: bool,
    /// `None`: the task melts its own lattice (`lattice`, `seed`) for `equilibrate_per_disk`
    /// collisions per disk. A branch: it starts from its state's start job instead, and
    /// `equilibrate_per_disk` is the decorrelation span after the fresh velocities.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<TaskStart>,
}

impl Task {
    /// The engine configuration of the task.
    pub fn config(&self) -> SystemConfig {
        SystemConfig {
            n: self.n,
            nu: self.nu,
            lattice: self.lattice,
            seed: self.seed,
            cells: None,
        }
    }

    /// The run of the task: equilibration, measurement, a sample every t_E (unrecorded).
    pub fn spec(&self) -> RunSpec {
        let measure = match (self.measure_collisions_per_disk, self.measure_time_te) {
            (Some(c), _) => Span::CollisionsPerDisk(c),
            (None, Some(t)) => Span::EnskogTimes(t),
            // refused when a plan is read (SweepDir::plan); a Task built by hand measures nothing
            (None, None) => Span::CollisionsPerDisk(0.0),
        };
        RunSpec::new(
            self.config(),
            self.equilibrate_per_disk,
            measure,
            Span::EnskogTimes(DEFAULT_SAMPLE_DT_TE),
        )
    }

    /// Collisions of both phases (a time is converted at one collision per disk per t_E, the
    /// Enskog rate).
    pub fn estimated_collisions(&self) -> f64 {
        let per_disk = self.equilibrate_per_disk
            + self
                .measure_collisions_per_disk
                .or(self.measure_time_te)
                .unwrap_or(0.0);
        per_disk * self.n as f64 / 2.0
    }

    /// The recording's file name, in DIR/recordings/.
    pub fn recording_name(&self) -> String {
        format!("n{}-nu{}-seed{}.mcap", self.n, self.nu, self.seed)
    }

    /// The result's file name, in DIR/tasks/.
    pub fn result_name(&self) -> String {
        format!("task-{}.json", self.index)
    }
}

/// A sweep's plan: DIR/sweep.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// The helfand version that wrote it.
    pub helfand_version: String,
    /// The command line that made it (not compared when a plan is checked against a directory).
    #[serde(default)]
    pub command_line: Vec<String>,
    /// The budget it is (`quick`, `paper`), if it is one ([`budget::budget_plan`]).
    #[serde(default)]
    pub budget: Option<String>,
    /// The grids: each the product N × ν × seeds; no (N, ν) is in two of them.
    pub grids: Vec<Grid>,
    /// The analysis options of every task.
    pub analysis: PlanAnalysis,
    /// The tasks, in (N, ν, seed) order.
    pub tasks: Vec<Task>,
    /// The start jobs of the branched states, in state order (none: every task melts its own
    /// lattice, and the plan is version 1 as before branching).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub starts: Vec<StartJob>,
}

impl SweepPlan {
    /// The same sweep: grid, analysis and tasks (not the version or command line that wrote it).
    pub fn same_sweep(&self, other: &SweepPlan) -> bool {
        self.grids == other.grids
            && self.budget == other.budget
            && self.analysis == other.analysis
            && self.tasks == other.tasks
            && self.starts == other.starts
    }

    /// The command lines that make this sweep's summary, with DIR for its directory: written
    /// into summary.json, the same whether it was made by `plan`/`run`/`collect` or by one
    /// `helfand sweep --out DIR` (whose flags mean the same).
    pub fn commands(&self) -> Vec<String> {
        let list = |v: Vec<String>| v.join(",");
        let mut plans = Vec::new();
        if let Some(b) = &self.budget {
            plans.push(format!("helfand sweep plan DIR --budget {b}"));
        }
        for g in self.grids.iter().filter(|_| self.budget.is_none()) {
            let mut plan = format!(
                "helfand sweep plan DIR --n {} --nu {} --trajectories {} --seed {}",
                list(g.n.iter().map(|x| x.to_string()).collect()),
                list(g.nu.iter().map(|x| x.to_string()).collect()),
                g.trajectories,
                g.seed
            );
            plan += &match g.run_length {
                RunLength::Auto => " --collisions-per-disk auto".to_string(),
                RunLength::CollisionsPerDisk(c) => format!(" --collisions-per-disk {c}"),
                RunLength::EnskogTimes(t) => format!(" --time {t}"),
            };
            plan += &match g.equilibrate {
                Equilibration::Auto => " --equilibrate auto".to_string(),
                Equilibration::CollisionsPerDisk(c) => format!(" --equilibrate {c}"),
            };
            plan += match g.lattice {
                LatticeChoice::Auto => " --lattice auto",
                LatticeChoice::Square => " --lattice square",
                LatticeChoice::Triangular => " --lattice triangular",
            };
            plan += match g.record {
                RecordChoice::None => " --record none",
                RecordChoice::First => " --record first",
                RecordChoice::All => " --record all",
            };
            plan += &format!(" --start {}", g.start.name());
            plan += &format!(
                " --dt {} --dt-scan {}",
                self.analysis.dt_te,
                list(
                    self.analysis
                        .dt_scan_te
                        .iter()
                        .map(|x| x.to_string())
                        .collect()
                )
            );
            plans.push(plan);
        }
        if !self.starts.is_empty() {
            plans.push(format!(
                "helfand sweep run DIR --start-job S   (S = 0..{}, each once, before the tasks)",
                self.starts.len() - 1
            ));
        }
        plans.extend([
            format!(
                "helfand sweep run DIR --task I   (I = 0..{}, each once)",
                self.tasks.len().saturating_sub(1)
            ),
            "helfand sweep collect DIR".to_string(),
        ]);
        plans
    }
}

/// The plan of a grid: tasks in the order N, then ν, then seed. Every state is checked (its
/// lattice fits, its box is large enough) before anything runs.
pub fn plan(
    grids: &[Grid],
    analysis: &PlanAnalysis,
    command_line: Vec<String>,
) -> Result<SweepPlan, SweepError> {
    if !(analysis.dt_te > 0.0 && analysis.dt_te.is_finite())
        || analysis
            .dt_scan_te
            .iter()
            .any(|x| !(*x > 0.0 && x.is_finite()))
    {
        return Err(SweepError::BadInterval {
            dt_te: analysis.dt_te,
            dt_scan_te: analysis.dt_scan_te.clone(),
        });
    }
    // the same limit as each task's replay (before, --dt 1e-9 was planned and each task
    // refused it only after its whole simulation)
    let headline = std::iter::once(("dt", analysis.dt_te));
    let scan = analysis.dt_scan_te.iter().map(|&x| ("dt scan", x));
    if let Some((option, dt_te)) = headline
        .chain(scan)
        .find(|&(_, x)| x < helfand_analysis::MIN_DT_TE)
    {
        return Err(SweepError::FineInterval {
            option,
            dt_te,
            min_te: helfand_analysis::MIN_DT_TE,
        });
    }
    let mut tasks = Vec::new();
    let mut starts = Vec::new();
    for grid in grids {
        plan_grid(grid, &mut tasks, &mut starts)?;
    }
    if tasks.is_empty() {
        return Err(SweepError::EmptyGrid);
    }
    let mut states: Vec<(usize, f64)> = tasks.iter().map(|t| (t.n, t.nu)).collect();
    states.dedup();
    let mut sorted = states.clone();
    sorted.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(SweepError::StateTwice {
            n: w[0].0,
            nu: w[0].1,
        });
    }
    Ok(SweepPlan {
        format: PLAN_FORMAT.into(),
        version: if starts.is_empty() {
            FORMAT_VERSION
        } else {
            PLAN_VERSION_BRANCHED
        },
        helfand_version: HELFAND_VERSION.into(),
        command_line,
        budget: None,
        grids: grids.to_vec(),
        analysis: analysis.clone(),
        tasks,
        starts,
    })
}

fn plan_grid(
    grid: &Grid,
    tasks: &mut Vec<Task>,
    starts: &mut Vec<StartJob>,
) -> Result<(), SweepError> {
    if grid.n.is_empty() || grid.nu.is_empty() {
        return Err(SweepError::EmptyGrid);
    }
    if grid.trajectories == 0 {
        return Err(SweepError::NoTrajectories);
    }
    if grid
        .seed
        .checked_add(grid.trajectories as u64 - 1)
        .is_none()
    {
        return Err(SweepError::SeedOverflow {
            seed: grid.seed,
            trajectories: grid.trajectories,
        });
    }
    for &n in &grid.n {
        for &nu in &grid.nu {
            let lattice = match grid.lattice {
                LatticeChoice::Auto => auto_lattice(n, nu),
                LatticeChoice::Square => Lattice::Square,
                LatticeChoice::Triangular => Lattice::Triangular,
            };
            let config = SystemConfig {
                n,
                nu,
                lattice,
                seed: grid.seed,
                cells: None,
            };
            let box_size = config
                .box_size()
                .map_err(|source| SweepError::Unbuildable {
                    n,
                    nu,
                    lattice,
                    source,
                })?;
            let (measure_collisions_per_disk, measure_time_te) = match grid.run_length {
                RunLength::Auto => (None, Some(auto_measure_te(nu, box_size))),
                RunLength::CollisionsPerDisk(c) => (Some(c), None),
                RunLength::EnskogTimes(t) => (None, Some(t)),
            };
            let equilibrate_per_disk = match grid.equilibrate {
                Equilibration::Auto => auto_equilibrate_per_disk(nu, box_size),
                Equilibration::CollisionsPerDisk(c) => c,
            };
            // a branched state: its lattice equilibrated once by the start job, each task a branch
            // that decorrelates for BRANCH_DECORRELATE_PER_DISK before it measures
            let (start, task_equilibrate_per_disk) = if grid.start.branches(nu) {
                let job = StartJob {
                    index: starts.len(),
                    n,
                    nu,
                    lattice,
                    seed: grid.seed,
                    equilibrate_per_disk,
                    check_te: start_check_te(equilibrate_per_disk),
                    route: if grid.start == StartChoice::Compress {
                        start::StartRoute::Compress {
                            melt_nu: start::COMPRESS_MELT_NU,
                            melt_per_disk: start::COMPRESS_MELT_PER_DISK,
                        }
                    } else {
                        start::StartRoute::Lattice
                    },
                };
                starts.push(job.clone());
                (Some(TaskStart::Branch { job }), BRANCH_DECORRELATE_PER_DISK)
            } else {
                (None, equilibrate_per_disk)
            };
            for k in 0..grid.trajectories as u64 {
                tasks.push(Task {
                    index: tasks.len(),
                    n,
                    nu,
                    seed: grid.seed + k,
                    lattice,
                    equilibrate_per_disk: task_equilibrate_per_disk,
                    measure_collisions_per_disk,
                    measure_time_te,
                    record: match grid.record {
                        RecordChoice::None => false,
                        RecordChoice::First => k == 0,
                        RecordChoice::All => true,
                    },
                    start: start.clone(),
                });
            }
        }
    }
    Ok(())
}

/// The packing fraction the square start of N disks reaches: π/4 · N / (cols · rows) of its
/// near-square grid (π/4 when N is a perfect square).
pub fn square_reach(n: usize) -> f64 {
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    helfand_engine::theory::NU_SQUARE_MAX * n as f64 / (cols * rows) as f64
}

/// The start of `auto`: the square lattice below its reach ([`square_reach`]; the paper starts
/// every state from a square lattice), the triangular crystal in its commensurate box above. A
/// triangular start needs N = columns × rows with an even number of rows and a box aspect ratio
/// within [1/2, 2] ([`helfand_engine::triangular_cells`]); otherwise the plan is refused and the
/// error names the nearest N that work.
pub fn auto_lattice(n: usize, nu: f64) -> Lattice {
    if nu < square_reach(n) {
        Lattice::Square
    } else {
        Lattice::Triangular
    }
}

/// The `auto` measurement length of a state in t_E (see the module docs): the run whose tenth
/// reaches the convergence rule's box cut-off windows ([`plateau_reach_te`]), plus 1 % so that
/// round-off never caps a window.
pub fn auto_measure_te(nu: f64, box_size: [f64; 2]) -> f64 {
    let reach = plateau_reach_te(box_relaxation_time(nu, box_size));
    (1.01 * reach / AUTO_FIT_RUN_FRACTION).ceil()
}

/// The `auto` equilibration of a state in collisions per disk: [`EQUILIBRATE_FLUID_PER_DISK`]
/// below ν = 0.6, [`EQUILIBRATE_DENSE_PER_DISK`] below 0.7, [`EQUILIBRATE_COEXISTENCE_PER_DISK`]
/// above, and never fewer than [`EQUILIBRATE_BOX_TIMES`] τ_box. The summary's Z and Ψ₆ drift
/// checks ([`Drift`]) say where this was not enough.
pub fn auto_equilibrate_per_disk(nu: f64, box_size: [f64; 2]) -> f64 {
    let by_density = if nu < 0.6 {
        EQUILIBRATE_FLUID_PER_DISK
    } else if nu < 0.7 {
        EQUILIBRATE_DENSE_PER_DISK
    } else {
        EQUILIBRATE_COEXISTENCE_PER_DISK
    };
    by_density.max((EQUILIBRATE_BOX_TIMES * box_relaxation_time(nu, box_size)).ceil())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            n: vec![64, 100],
            nu: vec![0.3, 0.78],
            trajectories: 2,
            seed: 5,
            run_length: RunLength::Auto,
            equilibrate: Equilibration::Auto,
            lattice: LatticeChoice::Auto,
            record: RecordChoice::First,
            start: StartChoice::Lattice,
        }
    }

    #[test]
    fn tasks_cover_the_grid_in_order_with_lattice_and_seeds_resolved() {
        let p = plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(p.tasks.len(), 8);
        let t: Vec<(usize, f64, u64, &str, bool)> = p
            .tasks
            .iter()
            .map(|t| (t.n, t.nu, t.seed, t.lattice.name(), t.record))
            .collect();
        assert_eq!(t[0], (64, 0.3, 5, "square", true));
        assert_eq!(t[1], (64, 0.3, 6, "square", false));
        // 0.78 is below π/4, the reach of the full 8 × 8 and 10 × 10 square grids
        assert_eq!(t[2].3, "square");
        assert!(p.tasks.iter().all(|t| t.index < 8));
        assert!(square_reach(64) > 0.785 && square_reach(60) < 0.785);
        assert_eq!(auto_lattice(60, 0.77), Lattice::Triangular);
    }

    #[test]
    fn dense_states_branch_from_one_start_and_a_lattice_plan_is_written_as_before() {
        let mut g = grid();
        g.nu = vec![0.3, 0.65];
        g.start = StartChoice::Auto;
        let p = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(p.version, PLAN_VERSION_BRANCHED);
        // one start per dense state (N = 64 and 100 at ν = 0.65), none below BRANCH_FROM_NU
        assert_eq!(p.starts.len(), 2);
        for t in &p.tasks {
            match &t.start {
                Some(TaskStart::Branch { job }) => {
                    assert!(t.nu >= BRANCH_FROM_NU);
                    assert_eq!((job.n, job.nu), (t.n, t.nu));
                    assert_eq!(p.starts[job.index], *job);
                    // the start equilibrates as a lattice task did; the task only decorrelates
                    let b = job.config().box_size().unwrap();
                    assert_eq!(job.equilibrate_per_disk, auto_equilibrate_per_disk(t.nu, b));
                    assert_eq!(t.equilibrate_per_disk, BRANCH_DECORRELATE_PER_DISK);
                    assert!(job.check_te >= start::START_CHECK_MIN_TE);
                }
                None => assert!(t.nu < BRANCH_FROM_NU, "{}", t.nu),
            }
        }
        // the same grid with lattice starts: version 1, and its JSON has no start anywhere
        g.start = StartChoice::Lattice;
        let l = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(l.version, FORMAT_VERSION);
        assert!(l.starts.is_empty() && l.tasks.iter().all(|t| t.start.is_none()));
        let json = serde_json::to_value(&l.tasks).unwrap();
        assert!(!json.to_string().contains("\"start\""), "{json}");
        // below the threshold auto is the lattice start, task for task
        g.nu = vec![0.3];
        let lattice = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        g.start = StartChoice::Auto;
        let auto = plan(&[g], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(lattice.tasks, auto.tasks);
        assert_eq!(auto.version, FORMAT_VERSION);
        // a plan of the task list before branching (no start fields) reads as lattice starts
        let mut old = serde_json::to_value(&lattice).unwrap();
        for g in old["grids"].as_array_mut().unwrap() {
            g.as_object_mut().unwrap().remove("start");
        }
        let old: SweepPlan = serde_json::from_value(old).unwrap();
        assert_eq!(old.grids[0].start, StartChoice::Lattice);
        assert_eq!(old.tasks, lattice.tasks);
    }

    #[test]
    fn the_quick_budget_branches_its_dense_states() {
        let p = budget::budget_plan(budget::Budget::Quick, vec![]).unwrap();
        let dense: Vec<(usize, f64)> = p
            .tasks
            .iter()
            .filter(|t| t.nu >= BRANCH_FROM_NU)
            .map(|t| (t.n, t.nu))
            .collect();
        assert!(!dense.is_empty());
        let mut states = dense.clone();
        states.dedup();
        // one start per dense state, every dense task a branch of its state's start
        assert_eq!(p.starts.len(), states.len());
        for t in &p.tasks {
            let branched = t.start.is_some();
            assert_eq!(
                branched,
                t.nu >= BRANCH_FROM_NU,
                "N = {}, nu = {}",
                t.n,
                t.nu
            );
            if let Some(s) = &t.start {
                assert_eq!((s.job().n, s.job().nu), (t.n, t.nu));
            }
        }
        assert!(p.commands()[0].contains("--budget quick"));
    }

    #[test]
    fn a_triangular_state_without_a_fitting_crystal_is_refused_naming_the_nearest_n() {
        let mut g = grid();
        g.n = vec![97];
        g.lattice = LatticeChoice::Triangular;
        let e = plan(&[g], &PlanAnalysis::default(), vec![])
            .unwrap_err()
            .to_string();
        assert!(e.contains("N = 97") && e.contains("use N ="), "{e}");
    }

    /// A run of exactly `auto_measure_te` gives the convergence rule (its own candidate windows
    /// and box cut-off test, with the longest usable lag the analysis uses: a tenth of the run,
    /// capped by the correlators' lags) PLATEAU_MIN_WINDOWS candidates past 3 τ_box, at every
    /// state of the budgets (τ_box from a few t_E to thousands); a run 2 % shorter does not.
    #[test]
    fn the_auto_run_length_reaches_the_box_cut_off_with_enough_windows() {
        use helfand_analysis::convergence::{
            candidate_windows, first_eligible, PLATEAU_BOX_TIMES, PLATEAU_MIN_WINDOWS,
        };
        let eligible = |duration_te: f64, tau: f64| {
            let b_max = (AUTO_FIT_RUN_FRACTION * duration_te).min(
                helfand_analysis::plateau_max_lag(AnalysisOptions::default().max_lag_te, tau),
            );
            let w = candidate_windows(b_max);
            w.len() - first_eligible(&w, PLATEAU_BOX_TIMES * tau)
        };
        let mut taus = Vec::new();
        for n in [64, 169, 400, 625, 1024, 2401, 10_000] {
            for nu in [0.05, 0.1, 0.3, 0.5, 0.68, 0.72, 0.74] {
                let config = SystemConfig {
                    n,
                    nu,
                    lattice: auto_lattice(n, nu),
                    seed: 1,
                    cells: None,
                };
                let Ok(b) = config.box_size() else { continue };
                let tau = box_relaxation_time(nu, b);
                let t = auto_measure_te(nu, b);
                let k = eligible(t, tau);
                assert!(
                    k >= PLATEAU_MIN_WINDOWS,
                    "N = {n}, nu = {nu}: tau_box {tau} t_E, run {t} t_E, {k} eligible windows"
                );
                let k = eligible(0.98 * t, tau);
                assert!(
                    k < PLATEAU_MIN_WINDOWS,
                    "N = {n}, nu = {nu}: a run of {} t_E already has {k} eligible windows",
                    0.98 * t
                );
                // 24–34 τ_box of lags, and never below the rule's three windows from 5 t_E
                assert!(
                    t >= 400.0 && t <= (1.01 * 340.0 * tau).max(404.0) + 1.0,
                    "{t}"
                );
                taus.push(tau);
            }
        }
        // the states span both regimes: 3 τ_box below and far above the first window's 5 t_E
        assert!(taus.iter().any(|&t| 3.0 * t < 5.0) && taus.iter().any(|&t| t > 1000.0));
        let config = SystemConfig {
            n: 625,
            nu: 0.3,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let b = config.box_size().unwrap();
        let tau = box_relaxation_time(0.3, b);
        assert!((tau - 59.0).abs() < 2.0, "{tau}");
        // dense states equilibrate longer
        assert!(auto_equilibrate_per_disk(0.72, b) >= 5000.0);
        assert!(auto_equilibrate_per_disk(0.3, b) >= 3.0 * tau);
    }
}
