//! Sweeps over (N, ν) with K trajectories each: the plan (one task per (N, ν, seed)), running
//! one task ([`run_task`]: [`run_one`](crate::run_one) feeding a
//! [`ReplayObserver`] straight from the engine, no recording needed), and the summary over a
//! sweep's finished tasks ([`summarize`]). The files of a sweep directory (sweep.json, tasks/,
//! summary.json, summary.csv, states/) are written by the `helfand sweep` command; this module
//! holds what they contain, so the library and the command line agree on it.
//!
//! Run lengths (`auto`, [`auto_measure_te`]): 10 windows of the longest fit window, i.e.
//! duration = 10 · max(B*_D, 20 t_E) with D's plateau window [A*, B*] from
//! [`diffusion_plateau_window`] (B* = 4 · max(10 t_E, 3 τ_box)) and 20 t_E the end of the
//! automatic η, ζ, λ window: the automatic windows are capped at a tenth of the run
//! ([`helfand_analysis::AUTO_FIT_RUN_FRACTION`]), so this is the shortest run whose automatic
//! windows are not moved. Equilibration (`auto`, [`auto_equilibrate_per_disk`]).

pub mod budget;
mod drift;
pub mod grid;
mod order_drift;

pub use drift::{drift_of, Drift, HalfZ, ZHalves, ZHalvesObserver, DRIFT_STANDARD_ERRORS};
pub use order_drift::{
    psi6_difference, psi6_drift_floor, psi6_drifts, HalfPsi6, Psi6Halves, Psi6HalvesObserver,
    PSI6_DRIFT_FLOOR, PSI6_DRIFT_STANDARD_ERRORS, PSI6_FRAMES_PER_HALF,
};

use crate::{run_one, RunError, RunSpec, Span, DEFAULT_SAMPLE_DT_TE};
use helfand_analysis::{
    box_relaxation_time, combine, diffusion_plateau_window, Analysis, AnalysisError,
    AnalysisOptions, Interval, ReplayObserver, Transport, AUTO_FIT_RUN_FRACTION, AUTO_FIT_TO,
};
use helfand_engine::{EngineError, Lattice, StopOnFlag, SystemConfig};
use helfand_record::RecordOptions;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// `format` of sweep.json.
pub const PLAN_FORMAT: &str = "helfand-sweep-plan";
/// `format` of a task result in tasks/.
pub const TASK_FORMAT: &str = "helfand-sweep-task";
/// `format` of summary.json.
pub const SUMMARY_FORMAT: &str = "helfand-sweep-summary";
/// Version of all three formats.
pub const FORMAT_VERSION: u32 = 1;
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
    #[error("{0}")]
    Plan(String),
    #[error("task {task} (N = {n}, nu = {nu}, seed {seed}): {source}")]
    Run {
        task: usize,
        n: usize,
        nu: f64,
        seed: u64,
        #[source]
        source: RunError,
    },
    #[error("task {task}: {source} (in a sweep: a longer run, --collisions-per-disk or --time, or auto)")]
    Analysis {
        task: usize,
        #[source]
        source: AnalysisError,
    },
    #[error("state N = {n}, nu = {nu}: {source}")]
    Combine {
        n: usize,
        nu: f64,
        #[source]
        source: AnalysisError,
    },
}

/// How long each task measures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunLength {
    /// [`auto_measure_te`] of each state.
    Auto,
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
    CollisionsPerDisk(f64),
}

/// Which lattice the tasks start from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatticeChoice {
    /// [`auto_lattice`]: square up to its reach, triangular above.
    Auto,
    Square,
    Triangular,
}

/// Which tasks keep an MCAP recording (DIR/recordings/).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordChoice {
    None,
    /// The first seed of every state.
    First,
    All,
}

/// The grid as asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub n: Vec<usize>,
    pub nu: Vec<f64>,
    pub trajectories: u32,
    /// Seeds `seed` … `seed + trajectories − 1`.
    pub seed: u64,
    pub run_length: RunLength,
    pub equilibrate: Equilibration,
    pub lattice: LatticeChoice,
    pub record: RecordChoice,
}

/// Analysis options of every task (the rest are [`AnalysisOptions::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanAnalysis {
    /// Δt of the headline coefficients, t_E.
    pub dt_te: f64,
    /// The Δt scan (paper Fig. 7), t_E.
    pub dt_scan_te: Vec<f64>,
}

impl Default for PlanAnalysis {
    fn default() -> Self {
        PlanAnalysis {
            dt_te: 0.1,
            dt_scan_te: vec![0.5, 2.0],
        }
    }
}

impl PlanAnalysis {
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
    pub index: usize,
    pub n: usize,
    pub nu: f64,
    pub seed: u64,
    /// "square" or "triangular".
    pub lattice: String,
    pub equilibrate_per_disk: f64,
    /// Exactly one of the two is set.
    pub measure_collisions_per_disk: Option<f64>,
    pub measure_time_te: Option<f64>,
    /// Keep an MCAP recording of this task.
    pub record: bool,
}

impl Task {
    pub fn lattice(&self) -> Lattice {
        self.lattice.parse().unwrap_or(Lattice::Square)
    }

    pub fn config(&self) -> SystemConfig {
        SystemConfig {
            n: self.n,
            nu: self.nu,
            lattice: self.lattice(),
            seed: self.seed,
            cells: None,
        }
    }

    pub fn spec(&self) -> RunSpec {
        let measure = match (self.measure_collisions_per_disk, self.measure_time_te) {
            (Some(c), _) => Span::CollisionsPerDisk(c),
            (None, Some(t)) => Span::EnskogTimes(t),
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
    pub format: String,
    pub version: u32,
    pub helfand_version: String,
    /// The command line that made it (not compared when a plan is checked against a directory).
    #[serde(default)]
    pub command_line: Vec<String>,
    /// The budget it is (`quick`, `paper`), if it is one ([`budget::budget_plan`]).
    #[serde(default)]
    pub budget: Option<String>,
    /// The grids: each the product N × ν × seeds; no (N, ν) is in two of them.
    pub grids: Vec<Grid>,
    pub analysis: PlanAnalysis,
    pub tasks: Vec<Task>,
}

impl SweepPlan {
    /// The same sweep: grid, analysis and tasks (not the version or command line that wrote it).
    pub fn same_sweep(&self, other: &SweepPlan) -> bool {
        self.grids == other.grids
            && self.budget == other.budget
            && self.analysis == other.analysis
            && self.tasks == other.tasks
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

/// The `auto` measurement length of a state in t_E (see the module docs): 10 windows of the
/// longest automatic fit window, plus 1 % so that round-off never caps a window.
pub fn auto_measure_te(nu: f64, box_size: [f64; 2]) -> f64 {
    let tau_box = box_relaxation_time(nu, box_size);
    let longest_window = diffusion_plateau_window(tau_box)[1].max(AUTO_FIT_TO);
    let windows = 1.0 / AUTO_FIT_RUN_FRACTION;
    (1.01 * windows * longest_window).ceil()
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
        return Err(SweepError::Plan(
            "--dt and --dt-scan must be finite numbers > 0".into(),
        ));
    }
    let mut tasks = Vec::new();
    for grid in grids {
        plan_grid(grid, &mut tasks)?;
    }
    if tasks.is_empty() {
        return Err(SweepError::Plan(
            "the grid is empty: give --n and --nu".into(),
        ));
    }
    let mut states: Vec<(usize, f64)> = tasks.iter().map(|t| (t.n, t.nu)).collect();
    states.dedup();
    let mut sorted = states.clone();
    sorted.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(SweepError::Plan(format!(
            "the state N = {}, nu = {} is in two grids",
            w[0].0, w[0].1
        )));
    }
    Ok(SweepPlan {
        format: PLAN_FORMAT.into(),
        version: FORMAT_VERSION,
        helfand_version: HELFAND_VERSION.into(),
        command_line,
        budget: None,
        grids: grids.to_vec(),
        analysis: analysis.clone(),
        tasks,
    })
}

fn plan_grid(grid: &Grid, tasks: &mut Vec<Task>) -> Result<(), SweepError> {
    if grid.n.is_empty() || grid.nu.is_empty() {
        return Err(SweepError::Plan(
            "the grid is empty: give --n and --nu".into(),
        ));
    }
    if grid.trajectories == 0 {
        return Err(SweepError::Plan("--trajectories must be at least 1".into()));
    }
    if grid
        .seed
        .checked_add(grid.trajectories as u64 - 1)
        .is_none()
    {
        return Err(SweepError::Plan("--seed + --trajectories overflows".into()));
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
            let box_size = config.box_size().map_err(|e| match e {
                EngineError::InvalidConfig { reason, .. } => SweepError::Plan(format!(
                    "N = {n}, nu = {nu} ({lattice} start): {}",
                    reason.replace("(cells NX:NY", "(in `simulate`, --cells NX:NY")
                )),
                other => SweepError::Plan(format!("N = {n}, nu = {nu}: {other}")),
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
            for k in 0..grid.trajectories as u64 {
                tasks.push(Task {
                    index: tasks.len(),
                    n,
                    nu,
                    seed: grid.seed + k,
                    lattice: lattice.name().to_string(),
                    equilibrate_per_disk,
                    measure_collisions_per_disk,
                    measure_time_te,
                    record: match grid.record {
                        RecordChoice::None => false,
                        RecordChoice::First => k == 0,
                        RecordChoice::All => true,
                    },
                });
            }
        }
    }
    Ok(())
}

/// A finished task: DIR/tasks/task-I.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    pub format: String,
    pub version: u32,
    pub helfand_version: String,
    /// The task as planned (a result whose task differs from the plan's is stale and rerun).
    pub task: Task,
    /// The analysis of the measurement phase, curves included.
    pub analysis: Analysis,
    /// Z over the two halves of the measurement phase.
    pub z_halves: Option<ZHalves>,
    /// Global Ψ₆ over the two halves ([`Psi6HalvesObserver`]); `None` in task files written
    /// before the Ψ₆ check, which still collect (their state gets no Ψ₆ check).
    #[serde(default)]
    pub psi6_halves: Option<Psi6Halves>,
    /// Collisions of both phases.
    pub total_collisions: u64,
    /// Wall time of the run (engine + analysis); not carried into the summary, which must not
    /// depend on the machine.
    pub wall_seconds: f64,
}

/// Runs one task: the engine feeds the analysis and the Z- and Ψ₆-halves checks directly; a
/// recording is kept at `recording` if given (an existing file there, left by an unfinished
/// earlier attempt of the task, is replaced). `Ok(None)` when `stop` was set before the task finished.
pub fn run_task(
    task: &Task,
    analysis: &PlanAnalysis,
    recording: Option<PathBuf>,
    stop: &AtomicBool,
) -> Result<Option<TaskResult>, SweepError> {
    let mut spec = task.spec();
    if let Some(path) = recording {
        let mut options = RecordOptions::default();
        options.sink.overwrite = true;
        spec = spec.recorded(path, options);
    }
    let mut replay = ReplayObserver::new(analysis.options());
    let mut halves = ZHalvesObserver::new(spec.plan.measure);
    let mut psi6 = Psi6HalvesObserver::new(spec.plan.measure);
    // the analyser first, as in a plain run_one + ReplayObserver (the order of the observers
    // decides how the engine's loop is inlined); the Ψ₆ observer acts only at samples
    let report = run_one(
        &spec,
        &mut (
            &mut replay,
            ((&mut halves, &mut psi6), StopOnFlag::new(stop)),
        ),
    )
    .map_err(|source| SweepError::Run {
        task: task.index,
        n: task.n,
        nu: task.nu,
        seed: task.seed,
        source,
    })?;
    if report.interrupted() {
        return Ok(None);
    }
    let analysis = replay
        .into_result()
        .map_err(|source| SweepError::Analysis {
            task: task.index,
            source,
        })?;
    Ok(Some(TaskResult {
        format: TASK_FORMAT.into(),
        version: FORMAT_VERSION,
        helfand_version: HELFAND_VERSION.into(),
        task: task.clone(),
        analysis,
        z_halves: halves.result(),
        psi6_halves: psi6.result(),
        total_collisions: report.total_collisions,
        wall_seconds: report.wall_seconds,
    }))
}

/// One (N, ν) of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateSummary {
    pub n: usize,
    pub nu: f64,
    pub lattice: String,
    pub seeds: Vec<u64>,
    /// [`combine`] over the seeds, serialized as `analyse --json` prints it (without `curves` in
    /// summary.json; with them in states/).
    pub analysis: Analysis,
    pub drift: Option<Drift>,
    /// One line each: D's window notes, the Z and Ψ₆ drifts, the start used, missing seeds.
    pub notes: Vec<String>,
}

/// summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub format: String,
    pub version: u32,
    pub helfand_version: String,
    pub commands: Vec<String>,
    pub missing_tasks: Vec<usize>,
    pub states: Vec<StateSummary>,
}

/// The summary of `results` (the finished tasks of `plan`, any order): one state per (N, ν) with
/// at least one finished seed, sorted by (N, ν), each [`combine`]d over its seeds with its
/// curves (the caller clears them for summary.json). Tasks of the plan without a result are
/// listed in `missing_tasks`.
pub fn summarize(plan: &SweepPlan, results: &[TaskResult]) -> Result<Summary, SweepError> {
    let mut by_index: Vec<Option<&TaskResult>> = vec![None; plan.tasks.len()];
    for r in results {
        if let Some(slot) = by_index.get_mut(r.task.index) {
            *slot = Some(r);
        }
    }
    let missing_tasks: Vec<usize> = (0..plan.tasks.len())
        .filter(|&i| by_index[i].is_none())
        .collect();
    // tasks are planned in (N, ν, seed) order
    let mut states = Vec::new();
    let mut i = 0;
    while i < plan.tasks.len() {
        let first = &plan.tasks[i];
        let mut j = i;
        while j < plan.tasks.len() && plan.tasks[j].n == first.n && plan.tasks[j].nu == first.nu {
            j += 1;
        }
        let done: Vec<&TaskResult> = by_index[i..j].iter().flatten().copied().collect();
        if !done.is_empty() {
            states.push(summarize_state(&plan.tasks[i..j], &done)?);
        }
        i = j;
    }
    states.sort_by(|a, b| a.n.cmp(&b.n).then(a.nu.total_cmp(&b.nu)));
    Ok(Summary {
        format: SUMMARY_FORMAT.into(),
        version: FORMAT_VERSION,
        helfand_version: HELFAND_VERSION.into(),
        commands: plan.commands(),
        missing_tasks,
        states,
    })
}

fn summarize_state(planned: &[Task], done: &[&TaskResult]) -> Result<StateSummary, SweepError> {
    let first = &planned[0];
    let analyses: Vec<Analysis> = done.iter().map(|r| r.analysis.clone()).collect();
    let analysis = combine(&analyses).map_err(|source| SweepError::Combine {
        n: first.n,
        nu: first.nu,
        source,
    })?;
    let halves: Vec<ZHalves> = done.iter().filter_map(|r| r.z_halves).collect();
    // Ψ₆ only when every trajectory has it (a state mixing task files from before the Ψ₆ check
    // with newer ones gets none rather than a mean over some of its seeds)
    let psi6_halves: Vec<Psi6Halves> = done.iter().filter_map(|r| r.psi6_halves).collect();
    let psi6_halves = if psi6_halves.len() == done.len() {
        psi6_halves
    } else {
        Vec::new()
    };
    let drift = if halves.len() == done.len() {
        drift_of(&halves, &psi6_halves, first.n)
    } else {
        None
    };
    let mut notes = analysis.diffusion_window_notes();
    if let Some(d) = &drift {
        if d.z_difference_stderr.is_none() {
            notes.push(
                "note: no Z drift check: the halves of the measurement are too short for error bars (fewer than 32 t_E each)"
                    .into(),
            );
        }
        if d.z_drifts {
            notes.push(format!(
                "note: Z drifts between the halves of the measurement ({:.5} then {:.5}, {:.1} standard errors apart): the state was not equilibrated; equilibrate longer (--equilibrate) or start from the other lattice (--lattice)",
                d.z_first_half,
                d.z_second_half,
                d.z_difference.abs() / d.z_difference_stderr.unwrap_or(f64::NAN)
            ));
        }
        match (d.psi6_first_half, d.psi6_second_half, d.psi6_difference) {
            (Some(a), Some(b), Some(diff)) if d.psi6_drifts => notes.push(format!(
                "note: Ψ₆ drifts between the halves of the measurement ({:.4} then {:.4}, {:.1} standard errors and more than the floor {:.3} apart): the ordering was still changing (a crystal melting or growing); equilibrate longer (--equilibrate) or start from the other lattice (--lattice)",
                a,
                b,
                diff.abs() / d.psi6_difference_stderr.unwrap_or(f64::NAN),
                d.psi6_drift_floor.unwrap_or(f64::NAN)
            )),
            (Some(_), Some(_), Some(_)) if d.psi6_difference_stderr.is_none() => notes.push(
                "note: no Ψ₆ drift check: a half of a trajectory's measurement has fewer than 2 configurations (sample times, one per t_E) for an error bar"
                    .into(),
            ),
            (Some(_), Some(_), Some(_)) => {}
            _ => notes.push(
                "note: no Ψ₆ drift check (a trajectory has no Ψ₆ halves: a task result written before the check, or a half without a sample time)"
                    .into(),
            ),
        }
    } else {
        notes.push("note: no Z drift check (a trajectory has no complete halves)".into());
    }
    if first.lattice() == Lattice::Triangular {
        notes.push(format!(
            "note: started from a triangular crystal in its commensurate box (nu {} is at or above the square lattice's reach {:.6} for N = {}, or --lattice triangular)",
            first.nu,
            square_reach(first.n),
            first.n
        ));
    }
    if done.len() < planned.len() {
        notes.push(format!(
            "note: {} of {} trajectories finished; the others are missing",
            done.len(),
            planned.len()
        ));
    }
    Ok(StateSummary {
        n: first.n,
        nu: first.nu,
        lattice: first.lattice.clone(),
        seeds: done.iter().map(|r| r.task.seed).collect(),
        analysis,
        drift,
        notes,
    })
}

/// summary.csv's header: one row per state (documented in README.md).
pub fn csv_header() -> String {
    let mut cols: Vec<String> = ["n", "nu", "lattice", "trajectories", "duration_te"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for t in Transport::ALL {
        let k = t.key();
        for part in [
            "",
            "_stderr",
            "_kinetic",
            "_kinetic_stderr",
            "_collisional",
            "_collisional_stderr",
            "_cross",
            "_cross_stderr",
            "_enskog",
            "_ratio_enskog",
            "_ratio_enskog_stderr",
            "_enskog_luding",
            "_ratio_enskog_luding",
            "_fit_from_te",
            "_fit_to_te",
        ] {
            cols.push(format!("{k}{part}"));
        }
    }
    for c in [
        "z",
        "z_stderr",
        "z_enskog",
        "z_ratio_enskog",
        "z_enskog_luding",
        "z_ratio_enskog_luding",
        "collision_rate_per_disk",
        "diffusion_plateau_from_te",
        "diffusion_plateau_to_te",
        "box_relaxation_time_te",
        "z_first_half",
        "z_second_half",
        "z_difference_stderr",
        "z_drifts",
        "psi6_first_half",
        "psi6_second_half",
        "psi6_difference_stderr",
        "psi6_drifts",
        "notes",
    ] {
        cols.push(c.into());
    }
    cols.join(",")
}

/// One row of summary.csv (numbers with `{}` of f64: shortest exact; empty for none).
pub fn csv_row(s: &StateSummary) -> String {
    let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    let a = &s.analysis;
    let mut cols = vec![
        s.n.to_string(),
        s.nu.to_string(),
        s.lattice.clone(),
        a.trajectories.to_string(),
        a.duration_te.to_string(),
    ];
    for t in Transport::ALL {
        match a.coefficients.get(t) {
            Some(c) => cols.extend([
                c.value.to_string(),
                opt(c.stderr),
                c.kinetic.to_string(),
                opt(c.kinetic_stderr),
                c.collisional.to_string(),
                opt(c.collisional_stderr),
                c.cross.to_string(),
                opt(c.cross_stderr),
                c.enskog.to_string(),
                c.ratio_enskog.to_string(),
                opt(c.ratio_enskog_stderr),
                c.enskog_luding.to_string(),
                c.ratio_enskog_luding.to_string(),
                c.fit_window_te[0].to_string(),
                c.fit_window_te[1].to_string(),
            ]),
            None => cols.extend(std::iter::repeat_n(String::new(), 15)),
        }
    }
    let p = &a.pressure;
    cols.extend([
        p.z.to_string(),
        opt(p.z_stderr),
        p.z_enskog.to_string(),
        p.ratio_enskog.to_string(),
        p.z_enskog_luding.to_string(),
        p.ratio_enskog_luding.to_string(),
        p.collision_rate_per_disk.to_string(),
        a.diffusion_plateau_window_te[0].to_string(),
        a.diffusion_plateau_window_te[1].to_string(),
        a.box_relaxation_time_te.to_string(),
    ]);
    match &s.drift {
        Some(d) => cols.extend([
            d.z_first_half.to_string(),
            d.z_second_half.to_string(),
            opt(d.z_difference_stderr),
            d.z_drifts.to_string(),
            opt(d.psi6_first_half),
            opt(d.psi6_second_half),
            opt(d.psi6_difference_stderr),
            // "" without a Ψ₆ check, as the numbers
            d.psi6_first_half
                .map(|_| d.psi6_drifts.to_string())
                .unwrap_or_default(),
        ]),
        None => cols.extend(std::iter::repeat_n(String::new(), 8)),
    }
    // one field: quoted, inner quotes doubled, notes joined by " | "
    let notes = s
        .notes
        .iter()
        .chain(&a.notes)
        .cloned()
        .collect::<Vec<_>>()
        .join(" | ");
    cols.push(format!("\"{}\"", notes.replace('"', "\"\"")));
    cols.join(",")
}

/// The state file name in DIR/states/: `n{N}-nu{NU}.json`, NU with `{}` of f64.
pub fn state_file_name(n: usize, nu: f64) -> String {
    format!("n{n}-nu{nu}.json")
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
        }
    }

    #[test]
    fn tasks_cover_the_grid_in_order_with_lattice_and_seeds_resolved() {
        let p = plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(p.tasks.len(), 8);
        let t: Vec<(usize, f64, u64, &str, bool)> = p
            .tasks
            .iter()
            .map(|t| (t.n, t.nu, t.seed, t.lattice.as_str(), t.record))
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
    fn a_triangular_state_without_a_fitting_crystal_is_refused_naming_the_nearest_n() {
        let mut g = grid();
        g.n = vec![97];
        g.lattice = LatticeChoice::Triangular;
        let e = plan(&[g], &PlanAnalysis::default(), vec![])
            .unwrap_err()
            .to_string();
        assert!(e.contains("N = 97") && e.contains("use N ="), "{e}");
    }

    #[test]
    fn the_auto_run_length_fills_the_plateau_window_ten_times() {
        let config = SystemConfig {
            n: 625,
            nu: 0.3,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let b = config.box_size().unwrap();
        let tau = box_relaxation_time(0.3, b);
        let t = auto_measure_te(0.3, b);
        assert!((tau - 59.0).abs() < 2.0, "{tau}");
        // B* = 4 · 3 τ_box ≈ 708 t_E, ten of them
        assert!(t >= 10.0 * 12.0 * tau && t < 10.2 * 12.0 * tau, "{t}");
        // dense states equilibrate longer
        assert!(auto_equilibrate_per_disk(0.72, b) >= 5000.0);
        assert!(auto_equilibrate_per_disk(0.3, b) >= 3.0 * tau);
    }
}
