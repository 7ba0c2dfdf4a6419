//! One (N, ν, seed) task as planned ([`Task`], in sweep.json), running it ([`run_task`]) and its
//! result (DIR/tasks/task-I.json).

use super::{
    PlanAnalysis, Psi6Halves, Psi6HalvesObserver, StartRecord, StartResult, SweepError, TaskStart,
    ZHalves, ZHalvesObserver, FORMAT_VERSION, HELFAND_VERSION, TASK_FORMAT,
};
use crate::{run_one, RunLength, RunSpec, RunStart, DEFAULT_SAMPLE_DT_TE};
use helfand_analysis::{Analysis, ReplayObserver};
use helfand_engine::StopOnFlag;
use helfand_engine::{Interval, Lattice, SystemConfig};
use helfand_record::RecordOptions;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// A task's measurement length in sweep.json and tasks/task-I.json: the two fields a task has
/// always had, `measure_collisions_per_disk` and `measure_time_te` (exactly one set), and
/// `measure_time_abs` for an absolute time (absent otherwise, so no file written before it
/// changes). Neither or two set is a parse error, never a run of 0 collisions.
mod task_length {
    use crate::RunLength;
    use helfand_engine::Interval;
    use serde::{de::Error, Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Form {
        measure_collisions_per_disk: Option<f64>,
        measure_time_te: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        measure_time_abs: Option<f64>,
    }

    pub fn serialize<S: Serializer>(length: &RunLength, s: S) -> Result<S::Ok, S::Error> {
        let (c, te, abs) = match *length {
            RunLength::CollisionsPerDisk(c) => (Some(c), None, None),
            RunLength::Time(Interval::EnskogTimes(t)) => (None, Some(t), None),
            RunLength::Time(Interval::Absolute(t)) => (None, None, Some(t)),
        };
        Form {
            measure_collisions_per_disk: c,
            measure_time_te: te,
            measure_time_abs: abs,
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<RunLength, D::Error> {
        let f = Form::deserialize(d)?;
        match (
            f.measure_collisions_per_disk,
            f.measure_time_te,
            f.measure_time_abs,
        ) {
            (Some(c), None, None) => Ok(RunLength::CollisionsPerDisk(c)),
            (None, Some(t), None) => Ok(RunLength::enskog_times(t)),
            (None, None, Some(t)) => Ok(RunLength::Time(Interval::Absolute(t))),
            (None, None, None) => Err(D::Error::custom(
                "a task has no measurement length (it needs collisions per disk or a time)",
            )),
            _ => Err(D::Error::custom(
                "a task has two measurement lengths (it needs exactly one)",
            )),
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
    /// Measurement length (in the JSON as `measure_collisions_per_disk` or `measure_time_te`,
    /// the other `null`).
    #[serde(flatten, with = "task_length")]
    pub measure: RunLength,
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
        RunSpec::new(
            self.config(),
            self.equilibrate_per_disk,
            self.measure,
            Some(Interval::EnskogTimes(DEFAULT_SAMPLE_DT_TE)),
        )
    }

    /// Collisions of both phases (a time is converted at one collision per disk per t_E, the
    /// Enskog rate).
    pub fn estimated_collisions(&self) -> f64 {
        let measure_per_disk = match self.measure {
            RunLength::CollisionsPerDisk(c) => c,
            time => time.time_te(self.nu).expect("a time"),
        };
        let per_disk = self.equilibrate_per_disk + measure_per_disk;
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

/// A finished task: DIR/tasks/task-I.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    /// [`super::TASK_FORMAT`].
    pub format: String,
    /// [`super::FORMAT_VERSION`].
    pub version: u32,
    /// The helfand version that wrote it.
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
    /// Z (virial route) of each of the [`super::STATIONARITY_BLOCKS`] equal blocks of the
    /// measurement phase ([`ZHalvesObserver::blocks`]); `None` in task files written before.
    #[serde(default)]
    pub z_blocks: Option<Vec<f64>>,
    /// Global Ψ₆ of one frame in each block ([`Psi6HalvesObserver::blocks`]); `None` in task
    /// files written before, or when a block had no sample time.
    #[serde(default)]
    pub psi6_blocks: Option<Vec<f64>>,
    /// The start a branched task branched from (`None`: a lattice start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartRecord>,
    /// Collisions of both phases (a branch's own: not its start's).
    pub total_collisions: u64,
    /// Wall time of the run (engine + analysis); not carried into the summary, which must not
    /// depend on the machine.
    pub wall_seconds: f64,
}

/// Runs one task: the engine feeds the analysis and the Z- and Ψ₆-halves checks directly; a
/// recording is kept at `recording` if given (an existing file there, left by an unfinished
/// earlier attempt of the task, is replaced). A branched task (`task.start`) needs the start it
/// branches from (its job must be the task's). `Ok(None)` when `stop` was set before the task
/// finished.
pub fn run_task(
    task: &Task,
    analysis: &PlanAnalysis,
    recording: Option<PathBuf>,
    start: Option<&StartResult>,
    stop: &AtomicBool,
) -> Result<Option<TaskResult>, SweepError> {
    let mut spec = task.spec();
    let start = match (&task.start, start) {
        (None, _) => None,
        (Some(s), Some(made)) if made.job == *s.job() => {
            let snapshot = made.configuration.snapshot();
            spec = spec.starting_from(RunStart::Branch(Box::new(snapshot)));
            Some(made)
        }
        (Some(s), _) => {
            return Err(SweepError::StartMissing {
                task: task.index,
                start: s.job().index,
                path: PathBuf::from(s.job().file_name()),
            })
        }
    };
    if let Some(path) = recording {
        let mut options = RecordOptions::default();
        options.sink.overwrite = true;
        spec = spec.recorded(path, options);
    }
    // the replay reads the flag too: on a fine grid one collision's grid points can take longer
    // than a prompt stop allows
    let mut replay = ReplayObserver::new(analysis.options()).stopping_on(stop);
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
        z_blocks: halves.blocks(),
        psi6_blocks: psi6.blocks(),
        start: start.map(StartResult::record),
        // a branch's engine counts on from its start's collisions
        total_collisions: report.total_collisions - start.map_or(0, |s| s.configuration.collisions),
        wall_seconds: report.wall_seconds,
    }))
}
