//! One task run and its result (DIR/tasks/task-I.json).

use super::{
    PlanAnalysis, Psi6Halves, Psi6HalvesObserver, StartRecord, StartResult, SweepError, Task,
    ZHalves, ZHalvesObserver, FORMAT_VERSION, HELFAND_VERSION, TASK_FORMAT,
};
use crate::{run_one, RunStart};
use helfand_analysis::{Analysis, ReplayObserver};
use helfand_engine::StopOnFlag;
use helfand_record::RecordOptions;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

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
