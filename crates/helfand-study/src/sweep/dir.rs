//! The sweep directory, with one owner: every path in it and every read and write of it go
//! through [`SweepDir`]. The layout (the contract shared with `fit`/`plot`/`report`):
//!
//! * `DIR/sweep.json`: the plan ([`SweepPlan`]); `DIR/sweep.sbatch`: its Slurm submission;
//! * `DIR/tasks/task-I.json`: one finished task each ([`TaskResult`]), written through a
//!   temporary name and renamed, so a file there is always complete;
//! * `DIR/summary.json`, `DIR/summary.csv`, `DIR/states/n{N}-nu{NU}.json`: written by
//!   [`SweepDir::collect`] (and replaced by the next collect: they are derived from the tasks);
//! * `DIR/starts/start-S.json`: the equilibrated start of a branched state ([`StartResult`],
//!   made before its tasks, claimed by `start-S.running` as a task is by `task-I.running`);
//! * `DIR/recordings/`: MCAP recordings when the plan asks; `DIR/slurm/`: the job arrays' logs.

use super::slurm::{Batches, BATCHES_FORMAT};
use super::{
    csv_header, csv_row, fingerprint, run_start, run_task, state_file_name, summarize, StartJob,
    StartResult, Summary, SweepError, SweepPlan, Task, TaskResult, FORMAT_VERSION, PLAN_FORMAT,
    PLAN_VERSION_BRANCHED, START_FORMAT, START_VERSION, TASK_FORMAT,
};
use crate::files::write_replacing;
use helfand_analysis::Analysis;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// A sweep directory (nothing is read or created until a method asks).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepDir {
    path: PathBuf,
}

/// What [`SweepDir::run_unfinished`] reports as it goes (the command line's progress bar).
pub trait RunProgress: Sync {
    /// `todo` start jobs (largest first) are about to be made, before any task.
    fn starts(&self, _todo: &[&StartJob]) {}
    /// `job` is made and its file written.
    fn start_made(&self, _job: &StartJob) {}
    /// `todo` (largest first) are about to run; `done` tasks of the selection were finished before.
    fn start(&self, _done: usize, _todo: &[&Task]) {}
    /// `task` finished and its result is written.
    fn finished(&self, _task: &Task) {}
}

impl RunProgress for () {}

/// What [`SweepDir::run_unfinished`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// Tasks of the selection finished before this run.
    pub already_done: usize,
    /// Tasks of the selection this run was asked to run.
    pub todo: usize,
    /// Tasks this run finished.
    pub ran: usize,
    /// Tasks left to another process that had claimed or finished them ([`SweepDir::claim`]),
    /// or whose start another process was making.
    pub elsewhere: usize,
    /// Start jobs this run made.
    pub starts_made: usize,
    /// A stop was asked for before every task finished.
    pub interrupted: bool,
    /// Wall time of this run, s.
    pub wall_seconds: f64,
}

/// A task or start claimed by this process ([`SweepDir::claim`]); the lock file goes when it is
/// dropped.
#[derive(Debug)]
pub struct TaskLock(PathBuf);

impl Drop for TaskLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// A start asked for by [`SweepDir::ensure_start`].
#[derive(Debug)]
pub enum StartReady {
    /// Its file was there, or has just been made.
    Ready(Box<StartResult>),
    /// Another living process holds its claim and is making it.
    Elsewhere,
    /// The stop flag was set while it was being made (nothing written).
    Interrupted,
}

/// What [`SweepDir::make_starts`] did.
#[derive(Debug, Default)]
struct StartsMade {
    made: usize,
    elsewhere: Vec<usize>,
    interrupted: bool,
    error: Option<SweepError>,
}

/// What [`SweepDir::collect`] did.
#[derive(Debug, Clone)]
pub struct Collected {
    /// The summary written (without the curves, which are in states/).
    pub summary: Summary,
    /// Finished tasks collected.
    pub results: usize,
    /// Collisions of the finished tasks (both phases).
    pub collisions: u64,
    /// The tasks' wall time, s (on a busy machine larger than their CPU time).
    pub task_seconds: f64,
}

/// Who runs a task: written to `DIR/tasks/task-I.running` when it starts and removed when it
/// ends (renamed to `task-I.failed`, with the error, when it fails), so `sweep status` can tell a
/// running task from one whose job is gone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// The host it runs on (`/proc/sys/kernel/hostname`; empty elsewhere).
    pub host: String,
    /// The process.
    pub pid: u32,
    /// `SLURM_JOB_ID` of the job it runs in, if any.
    #[serde(default)]
    pub slurm_job_id: Option<String>,
    /// When it started, s since the Unix epoch.
    pub started_unix: u64,
    /// Why it failed (only in `task-I.failed`).
    #[serde(default)]
    pub error: Option<String>,
}

impl Marker {
    /// This process, now.
    pub fn here() -> Marker {
        Marker {
            host: hostname(),
            pid: std::process::id(),
            slurm_job_id: std::env::var("SLURM_JOB_ID").ok(),
            started_unix: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            error: None,
        }
    }
}

/// The host name (Linux), or "" where it cannot be read.
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default()
}

/// How far a sweep is ([`SweepDir::status`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// Tasks in the plan.
    pub tasks: usize,
    /// Tasks with a result.
    pub done: usize,
    /// Tasks without a result that started (their marker: who runs them).
    pub started: Vec<(usize, Marker)>,
    /// Tasks that failed (the marker with the error).
    pub failed: Vec<(usize, Marker)>,
    /// Collisions of the finished tasks (both phases).
    pub done_collisions: f64,
    /// Task-seconds of the finished tasks.
    pub done_task_seconds: f64,
    /// Estimated collisions of the unfinished tasks ([`Task::estimated_collisions`]) and starts.
    pub left_collisions: f64,
    /// Start jobs in the plan.
    pub starts: usize,
    /// Start jobs with a (current) start file.
    pub starts_made: usize,
    /// Start jobs being made (their marker).
    pub starts_started: Vec<(usize, Marker)>,
    /// Start jobs that failed (the marker with the error).
    pub starts_failed: Vec<(usize, Marker)>,
}

impl Status {
    /// The finished tasks' rate, collisions per task-second (`None` before any finished).
    pub fn rate(&self) -> Option<f64> {
        (self.done_task_seconds > 0.0).then(|| self.done_collisions / self.done_task_seconds)
    }

    /// Task-seconds the unfinished tasks need at the finished tasks' rate.
    pub fn task_seconds_left(&self) -> Option<f64> {
        self.rate().map(|r| self.left_collisions / r)
    }
}

impl SweepDir {
    /// The sweep directory at `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        SweepDir { path: path.into() }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `DIR/sweep.json`.
    pub fn plan_path(&self) -> PathBuf {
        self.path.join("sweep.json")
    }

    /// `DIR/sweep.sbatch`.
    pub fn sbatch_path(&self) -> PathBuf {
        self.path.join("sweep.sbatch")
    }

    /// `DIR/starts.sbatch`: the Slurm job that makes the starts (plans with branched states).
    pub fn starts_sbatch_path(&self) -> PathBuf {
        self.path.join("starts.sbatch")
    }

    /// `DIR/slurm/`, the job arrays' logs.
    pub fn slurm_dir(&self) -> PathBuf {
        self.path.join("slurm")
    }

    /// `DIR/tasks/`.
    pub fn tasks_dir(&self) -> PathBuf {
        self.path.join("tasks")
    }

    /// `DIR/tasks/task-I.json`.
    pub fn result_path(&self, task: &Task) -> PathBuf {
        self.tasks_dir().join(task.result_name())
    }

    /// `DIR/tasks/task-I.running`: who runs the task ([`Marker`]); also its claim
    /// ([`Self::claim`]): created atomically, so one process runs a task at a time.
    pub fn running_path(&self, task: &Task) -> PathBuf {
        self.tasks_dir()
            .join(format!("task-{}.running", task.index))
    }

    /// `DIR/tasks/task-I.failed`: why the task failed ([`Marker`] with its error).
    pub fn failed_path(&self, task: &Task) -> PathBuf {
        self.tasks_dir().join(format!("task-{}.failed", task.index))
    }

    /// `DIR/starts/`.
    pub fn starts_dir(&self) -> PathBuf {
        self.path.join("starts")
    }

    /// `DIR/starts/start-S.json`.
    pub fn start_path(&self, job: &StartJob) -> PathBuf {
        self.starts_dir().join(job.file_name())
    }

    /// `DIR/starts/start-S.running`: who makes the start, and its claim.
    pub fn start_running_path(&self, job: &StartJob) -> PathBuf {
        self.starts_dir()
            .join(format!("start-{}.running", job.index))
    }

    /// `DIR/starts/start-S.failed`: why making the start failed.
    pub fn start_failed_path(&self, job: &StartJob) -> PathBuf {
        self.starts_dir()
            .join(format!("start-{}.failed", job.index))
    }

    /// `DIR/batches.json`: the plan's batches for Slurm ([`Batches`]).
    pub fn batches_path(&self) -> PathBuf {
        self.path.join("batches.json")
    }

    /// `DIR/submit.sh`: the script that submits the job arrays.
    pub fn submit_path(&self) -> PathBuf {
        self.path.join("submit.sh")
    }

    /// Writes DIR/batches.json.
    pub fn write_batches(&self, batches: &Batches) -> Result<(), SweepError> {
        let text = serde_json::to_string_pretty(batches).expect("batches serialize");
        Self::write_text(&self.batches_path(), &text)
    }

    /// Reads DIR/batches.json (written with the Slurm scripts by `sweep plan`).
    pub fn batches(&self) -> Result<Batches, SweepError> {
        let path = self.batches_path();
        let text = std::fs::read_to_string(&path).map_err(|source| SweepError::Io {
            action: "read",
            path: path.clone(),
            source,
        })?;
        let batches: Batches = serde_json::from_str(&text).map_err(|e| SweepError::Json {
            path: path.clone(),
            message: e.to_string(),
        })?;
        if batches.format != BATCHES_FORMAT {
            return Err(SweepError::Json {
                path,
                message: format!("format {}, not {BATCHES_FORMAT}", batches.format),
            });
        }
        Ok(batches)
    }

    /// `DIR/recordings/`.
    pub fn recordings_dir(&self) -> PathBuf {
        self.path.join("recordings")
    }

    /// `DIR/summary.json`.
    pub fn summary_path(&self) -> PathBuf {
        self.path.join("summary.json")
    }

    /// `DIR/summary.csv`.
    pub fn summary_csv_path(&self) -> PathBuf {
        self.path.join("summary.csv")
    }

    /// `DIR/states/`.
    pub fn states_dir(&self) -> PathBuf {
        self.path.join("states")
    }

    /// `DIR/states/n{N}-nu{NU}.json` (NU printed with `{}` of f64).
    pub fn state_path(&self, n: usize, nu: f64) -> PathBuf {
        self.states_dir().join(state_file_name(n, nu))
    }

    fn create_dir(path: &Path) -> Result<(), SweepError> {
        std::fs::create_dir_all(path).map_err(|source| SweepError::Io {
            action: "create",
            path: path.to_path_buf(),
            source,
        })
    }

    fn write_text(path: &Path, text: &str) -> Result<(), SweepError> {
        write_replacing::<SweepError>(path, true, |out| {
            writeln!(out, "{text}").map_err(|source| SweepError::Io {
                action: "write",
                path: path.to_path_buf(),
                source,
            })
        })
    }

    /// Makes the directory (and tasks/, slurm/) for `plan` and writes sweep.json, or checks
    /// that the plan already there is the same sweep: then nothing is rewritten (a resumed
    /// sweep keeps its files) and `false` is returned. A different plan is refused unless
    /// `force` (its finished tasks that differ from the new plan are then rerun).
    pub fn create(&self, plan: &SweepPlan, force: bool) -> Result<bool, SweepError> {
        Self::create_dir(&self.tasks_dir())?;
        let path = self.plan_path();
        if path.exists() {
            let existing = self.plan()?;
            if existing.same_sweep(plan) {
                return Ok(false);
            }
            if !force {
                return Err(SweepError::DifferentSweep {
                    path,
                    tasks: existing.tasks.len(),
                    command_line: existing.command_line.join(" "),
                });
            }
        }
        let text = serde_json::to_string_pretty(plan).expect("a plan serializes");
        Self::write_text(&path, &text)?;
        Self::create_dir(&self.slurm_dir())?;
        Ok(true)
    }

    /// Reads and checks DIR/sweep.json.
    pub fn plan(&self) -> Result<SweepPlan, SweepError> {
        let path = self.plan_path();
        let text = std::fs::read_to_string(&path).map_err(|source| SweepError::NoPlan {
            path: path.clone(),
            dir: self.path.clone(),
            source,
        })?;
        let bad = |message: String| SweepError::BadPlan {
            path: path.clone(),
            message,
        };
        let plan: SweepPlan =
            serde_json::from_str(&text).map_err(|e| bad(format!("not a sweep plan: {e}")))?;
        // version 1: lattice starts only; 2: with start jobs (branched states)
        let version_ok = match plan.version {
            FORMAT_VERSION => plan.starts.is_empty(),
            PLAN_VERSION_BRANCHED => true,
            _ => false,
        };
        if plan.format != PLAN_FORMAT || !version_ok {
            return Err(bad(format!(
                "is {} version {}{}, not {PLAN_FORMAT} version {FORMAT_VERSION} or {PLAN_VERSION_BRANCHED}",
                plan.format,
                plan.version,
                if plan.version == FORMAT_VERSION { " with start jobs" } else { "" }
            )));
        }
        if let Some((i, j)) = plan.starts.iter().enumerate().find(|(i, j)| j.index != *i) {
            return Err(bad(format!("start {i} is malformed (index {})", j.index)));
        }
        if let Some(t) = plan.tasks.iter().find(|t| {
            t.start
                .as_ref()
                .is_some_and(|s| plan.starts.get(s.job().index) != Some(s.job()))
        }) {
            return Err(bad(format!(
                "task {} branches from a start that is not the plan's start {}",
                t.index,
                t.start.as_ref().map_or(0, |s| s.job().index)
            )));
        }
        if let Some((i, t)) = plan.tasks.iter().enumerate().find(|(i, t)| t.index != *i) {
            return Err(bad(format!("task {i} is malformed (index {})", t.index)));
        }
        Ok(plan)
    }

    /// The task `index` of `plan`.
    pub fn task<'p>(&self, plan: &'p SweepPlan, index: usize) -> Result<&'p Task, SweepError> {
        plan.tasks.get(index).ok_or_else(|| SweepError::NoSuchTask {
            index,
            path: self.plan_path(),
            tasks: plan.tasks.len(),
        })
    }

    /// The start job `index` of `plan`.
    pub fn start_job<'p>(
        &self,
        plan: &'p SweepPlan,
        index: usize,
    ) -> Result<&'p StartJob, SweepError> {
        plan.starts
            .get(index)
            .ok_or_else(|| SweepError::NoSuchStart {
                index,
                path: self.plan_path(),
                starts: plan.starts.len(),
            })
    }

    /// The made start of `job`, if DIR/starts holds one for exactly this job (one of another job,
    /// from an earlier plan replaced with force, is not made). A file that does not parse, is of
    /// another format or version, or whose configuration does not match its fingerprint is an
    /// error naming it.
    pub fn start(&self, job: &StartJob) -> Result<Option<StartResult>, SweepError> {
        let path = self.start_path(job);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(SweepError::Io {
                    action: "read",
                    path,
                    source,
                })
            }
        };
        let bad = |message: String| SweepError::BadStart {
            path: path.clone(),
            start: job.index,
            message,
        };
        // the header first, so a future version is named as such rather than as a parse error
        #[derive(serde::Deserialize)]
        struct Header {
            format: String,
            version: u32,
            #[serde(default)]
            helfand_version: String,
        }
        let header: Header =
            serde_json::from_str(&text).map_err(|e| bad(format!("not a sweep start: {e}")))?;
        if header.format != START_FORMAT || header.version != START_VERSION {
            return Err(bad(format!(
                "it is {} version {} (written by helfand {}); this helfand reads {START_FORMAT} version {START_VERSION}",
                header.format, header.version, header.helfand_version
            )));
        }
        let start: StartResult =
            serde_json::from_str(&text).map_err(|e| bad(format!("not a sweep start: {e}")))?;
        if start.job != *job {
            return Ok(None);
        }
        let c = &start.configuration;
        if c.positions.len() != job.n || c.images.len() != job.n || c.velocities.len() != job.n {
            return Err(bad(format!(
                "it holds {} positions, {} images and {} velocities for N = {}",
                c.positions.len(),
                c.images.len(),
                c.velocities.len(),
                job.n
            )));
        }
        if fingerprint(c) != start.fingerprint {
            return Err(bad(
                "its configuration does not match its fingerprint (edited or damaged)".into(),
            ));
        }
        Ok(Some(start))
    }

    /// Makes `job`'s start and writes it atomically (a stale file of another job is replaced);
    /// `Ok(None)` if `stop` was set before it was made. The caller holds its claim
    /// ([`Self::claim_start`]).
    pub fn make_start(
        &self,
        job: &StartJob,
        stop: &AtomicBool,
    ) -> Result<Option<StartResult>, SweepError> {
        Self::create_dir(&self.starts_dir())?;
        let marker = Marker::here();
        let _ = std::fs::remove_file(self.start_failed_path(job));
        let made = match run_start(job, stop) {
            Ok(Some(m)) => m,
            Ok(None) => return Ok(None),
            Err(e) => {
                let failed = Marker {
                    error: Some(e.to_string()),
                    ..marker
                };
                let _ = Self::write_text(
                    &self.start_failed_path(job),
                    &serde_json::to_string(&failed).expect("a marker serializes"),
                );
                return Err(e);
            }
        };
        let text = serde_json::to_string(&made).expect("a start serializes");
        Self::write_text(&self.start_path(job), &text)?;
        Ok(Some(made))
    }

    /// The start of `job`, made here if it is missing: [`Ready`](StartReady::Ready) with it,
    /// [`Elsewhere`](StartReady::Elsewhere) when another living process holds its claim, or
    /// [`Interrupted`](StartReady::Interrupted).
    pub fn ensure_start(
        &self,
        job: &StartJob,
        stop: &AtomicBool,
    ) -> Result<StartReady, SweepError> {
        if let Some(s) = self.start(job)? {
            return Ok(StartReady::Ready(Box::new(s)));
        }
        let Some(lock) = self.claim_start(job)? else {
            return Ok(StartReady::Elsewhere);
        };
        // made by another process between the look and the claim
        if let Some(s) = self.start(job)? {
            return Ok(StartReady::Ready(Box::new(s)));
        }
        let made = self.make_start(job, stop)?;
        drop(lock);
        Ok(match made {
            Some(s) => StartReady::Ready(Box::new(s)),
            None => StartReady::Interrupted,
        })
    }

    /// The start jobs of `tasks` without a start file, each once, in plan order.
    pub fn missing_starts<'p>(
        &self,
        plan: &'p SweepPlan,
        tasks: &[&Task],
    ) -> Result<Vec<&'p StartJob>, SweepError> {
        let mut wanted: Vec<usize> = tasks
            .iter()
            .filter_map(|t| t.start.as_ref().map(|s| s.job().index))
            .collect();
        wanted.sort_unstable();
        wanted.dedup();
        let mut missing = Vec::new();
        for i in wanted {
            let job = self.start_job(plan, i)?;
            if self.start(job)?.is_none() {
                missing.push(job);
            }
        }
        Ok(missing)
    }

    /// The finished result of `task`, if DIR/tasks holds one for exactly this task. A result of a
    /// different task (an earlier plan replaced with force) is not finished; a file that does not
    /// parse is an error (results are renamed into place whole, so it was edited by hand).
    pub fn result(&self, task: &Task) -> Result<Option<TaskResult>, SweepError> {
        let path = self.result_path(task);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(SweepError::Io {
                    action: "read",
                    path,
                    source,
                })
            }
        };
        let result: TaskResult =
            serde_json::from_str(&text).map_err(|e| SweepError::BadResult {
                path: path.clone(),
                task: task.index,
                message: e.to_string(),
            })?;
        // a future version was collected as if it were this one
        if result.format != TASK_FORMAT || result.version != FORMAT_VERSION {
            return Err(SweepError::ResultVersion {
                path,
                task: task.index,
                format: result.format,
                version: result.version,
                helfand_version: result.helfand_version,
            });
        }
        Ok((result.task == *task).then_some(result))
    }

    /// Claims `task` for this process: its `task-I.running` file ([`Self::running_path`]),
    /// created atomically (`create_new`) with this process's [`Marker`], removed when the
    /// [`TaskLock`] is dropped. `None` if another living process holds it (two concurrent
    /// `sweep run --all` ran every task twice). A marker of this host whose process is gone
    /// (killed: its /proc entry is missing) is stale and taken over; one of another host cannot
    /// be checked from here and counts as held (`sweep status` lists it with its host and job).
    pub fn claim(&self, task: &Task) -> Result<Option<TaskLock>, SweepError> {
        Self::create_dir(&self.tasks_dir())?;
        Self::claim_path(self.running_path(task))
    }

    /// Claims the start `job` for this process (`starts/start-S.running`), as [`Self::claim`]
    /// does a task.
    pub fn claim_start(&self, job: &StartJob) -> Result<Option<TaskLock>, SweepError> {
        Self::create_dir(&self.starts_dir())?;
        Self::claim_path(self.start_running_path(job))
    }

    fn claim_path(path: PathBuf) -> Result<Option<TaskLock>, SweepError> {
        let marker = serde_json::to_string(&Marker::here()).expect("a marker serializes");
        for _ in 0..2 {
            match std::fs::File::options()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{marker}").map_err(|source| SweepError::Io {
                        action: "write",
                        path: path.clone(),
                        source,
                    })?;
                    return Ok(Some(TaskLock(path)));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| serde_json::from_str::<Marker>(t.trim()).ok());
                    // alive unless it is this host's and /proc exists and lacks it; a marker
                    // still being written (not yet readable) is alive too
                    let gone = holder.is_some_and(|m| {
                        m.host == hostname()
                            && Path::new("/proc/self").exists()
                            && !Path::new(&format!("/proc/{}", m.pid)).exists()
                    });
                    if !gone {
                        return Ok(None);
                    }
                    let _ = std::fs::remove_file(&path);
                }
                Err(source) => {
                    return Err(SweepError::Io {
                        action: "create",
                        path,
                        source,
                    })
                }
            }
        }
        Ok(None)
    }

    /// Runs `task` of `plan` and writes its result atomically (a stale result of an earlier plan
    /// is replaced); `Ok(None)` if `stop` was set before it finished (nothing is written).
    pub fn run_task(
        &self,
        plan: &SweepPlan,
        task: &Task,
        stop: &AtomicBool,
    ) -> Result<Option<TaskResult>, SweepError> {
        let recording = if task.record {
            let folder = self.recordings_dir();
            Self::create_dir(&folder)?;
            Some(folder.join(task.recording_name()))
        } else {
            None
        };
        // a branch needs its start's file (the runners make it first: [`Self::ensure_start`])
        let start = match &task.start {
            Some(s) => {
                let job = s.job();
                let start = self.start(job)?.ok_or_else(|| SweepError::StartMissing {
                    task: task.index,
                    start: job.index,
                    path: self.start_path(job),
                })?;
                Some(start)
            }
            None => None,
        };
        let marker = Marker::here();
        let _ = std::fs::remove_file(self.failed_path(task));
        let result = match run_task(task, &plan.analysis, recording, start.as_ref(), stop) {
            Ok(r) => r,
            Err(e) => {
                let failed = Marker {
                    error: Some(e.to_string()),
                    ..marker
                };
                let _ = Self::write_text(
                    &self.failed_path(task),
                    &serde_json::to_string(&failed).expect("a marker serializes"),
                );
                return Err(e);
            }
        };
        let Some(result) = result else {
            return Ok(None);
        };
        let text = serde_json::to_string(&result).expect("a task result serializes");
        // JSON has no NaN or infinity (serde writes null, which does not read back as a number): a
        // result that would not load again is refused now, not when it is collected
        if serde_json::from_str::<TaskResult>(&text).is_err() {
            return Err(SweepError::NotFinite {
                task: task.index,
                n: task.n,
                nu: task.nu,
                seed: task.seed,
            });
        }
        Self::write_text(&self.result_path(task), &text)?;
        Ok(Some(result))
    }

    /// The tasks of `plan` (those with an index in `range`, or all) without a result.
    pub fn unfinished<'p>(
        &self,
        plan: &'p SweepPlan,
        range: Option<Range<usize>>,
    ) -> Result<Vec<&'p Task>, SweepError> {
        let range = range.unwrap_or(0..plan.tasks.len());
        let mut todo = Vec::new();
        for task in plan.tasks.get(range).unwrap_or_default() {
            if self.result(task)?.is_none() {
                todo.push(task);
            }
        }
        Ok(todo)
    }

    /// Runs the unfinished tasks of `plan` (of `range`, or all), `jobs` at once, largest first
    /// (the cores stay busy to the end), each worker taking the next task when it is free.
    /// Finished tasks are kept when `stop` is set or a task fails; the next call resumes. The
    /// memory of `jobs` of the largest task is checked first against what the machine has.
    pub fn run_unfinished(
        &self,
        plan: &SweepPlan,
        range: Option<Range<usize>>,
        jobs: usize,
        stop: &AtomicBool,
        progress: &dyn RunProgress,
    ) -> Result<RunSummary, SweepError> {
        let selected = range.as_ref().map_or(plan.tasks.len(), |r| {
            r.end.min(plan.tasks.len()).saturating_sub(r.start)
        });
        let mut todo = self.unfinished(plan, range)?;
        let already_done = selected - todo.len();
        let mut summary = RunSummary {
            already_done,
            todo: todo.len(),
            ran: 0,
            elsewhere: 0,
            starts_made: 0,
            interrupted: false,
            wall_seconds: 0.0,
        };
        let started = Instant::now();
        // the starts the unfinished tasks branch from, first (in parallel, as tasks are)
        let mut missing = self.missing_starts(plan, &todo)?;
        if !missing.is_empty() {
            missing.sort_by(|a, b| {
                b.estimated_collisions()
                    .total_cmp(&a.estimated_collisions())
            });
            progress.starts(&missing);
            let made = self.make_starts(&missing, jobs, stop, progress);
            summary.starts_made = made.made;
            if let Some(e) = made.error {
                return Err(SweepError::Stopped {
                    ran: 0,
                    source: Box::new(e),
                });
            }
            if made.interrupted {
                summary.interrupted = true;
                summary.wall_seconds = started.elapsed().as_secs_f64();
                return Ok(summary);
            }
            // tasks whose start another process is making are left to it
            let before = todo.len();
            todo.retain(|t| {
                t.start
                    .as_ref()
                    .is_none_or(|s| !made.elsewhere.contains(&s.job().index))
            });
            summary.elsewhere = before - todo.len();
        }
        progress.start(already_done, &todo);
        if todo.is_empty() {
            summary.wall_seconds = started.elapsed().as_secs_f64();
            return Ok(summary);
        }
        todo.sort_by(|a, b| {
            b.estimated_collisions()
                .total_cmp(&a.estimated_collisions())
        });
        let jobs = jobs.clamp(1, todo.len());
        if let Ok(bytes) = todo[0].spec().estimated_memory_bytes() {
            crate::check_memory(
                bytes.saturating_mul(jobs as u64),
                crate::available_memory_bytes(),
            )
            .map_err(|source| SweepError::Memory { jobs, source })?;
        }
        // one worker per job, each taking the next task of the list (largest first) when it is
        // free: a parallel iterator would split the list in halves and start one worker mid-list
        let next = AtomicUsize::new(0);
        let elsewhere = AtomicUsize::new(0);
        let outcome: Mutex<Vec<Result<bool, SweepError>>> = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..jobs {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&task) = todo.get(i) else { break };
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    // another `sweep run` may hold it, or have finished it since the list
                    let lock = match self.claim(task) {
                        Ok(Some(lock)) => lock,
                        Ok(None) => {
                            elsewhere.fetch_add(1, Ordering::Relaxed);
                            continue;
                        }
                        Err(e) => {
                            outcome.lock().expect("outcome lock").push(Err(e));
                            continue;
                        }
                    };
                    let r = match self.result(task) {
                        Ok(Some(_)) => {
                            elsewhere.fetch_add(1, Ordering::Relaxed);
                            continue;
                        }
                        Ok(None) => self.run_task(plan, task, stop),
                        Err(e) => Err(e),
                    };
                    drop(lock);
                    if let Ok(Some(_)) = &r {
                        progress.finished(task);
                    }
                    outcome
                        .lock()
                        .expect("outcome lock")
                        .push(r.map(|r| r.is_some()));
                });
            }
        });
        summary.wall_seconds = started.elapsed().as_secs_f64();
        let mut first_error = None;
        for o in outcome.into_inner().expect("outcome lock") {
            match o {
                Ok(true) => summary.ran += 1,
                Ok(false) => {}
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        if let Some(e) = first_error {
            return Err(SweepError::Stopped {
                ran: summary.ran,
                source: Box::new(e),
            });
        }
        summary.elsewhere += elsewhere.into_inner();
        summary.interrupted = summary.ran + summary.elsewhere < summary.todo;
        Ok(summary)
    }

    /// Makes the start `jobs`, `parallel` at once, each under its claim; a start another process
    /// claimed is left to it (listed in `elsewhere`).
    fn make_starts(
        &self,
        todo: &[&StartJob],
        parallel: usize,
        stop: &AtomicBool,
        progress: &dyn RunProgress,
    ) -> StartsMade {
        let next = AtomicUsize::new(0);
        let out = Mutex::new(StartsMade::default());
        std::thread::scope(|scope| {
            for _ in 0..parallel.clamp(1, todo.len().max(1)) {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&job) = todo.get(i) else { break };
                    if stop.load(Ordering::Relaxed) {
                        out.lock().expect("starts lock").interrupted = true;
                        break;
                    }
                    let r = self.ensure_start(job, stop);
                    let mut out = out.lock().expect("starts lock");
                    match r {
                        Ok(StartReady::Ready(_)) => {
                            out.made += 1;
                            progress.start_made(job);
                        }
                        Ok(StartReady::Elsewhere) => out.elsewhere.push(job.index),
                        Ok(StartReady::Interrupted) => out.interrupted = true,
                        Err(e) => {
                            out.error.get_or_insert(e);
                        }
                    }
                });
            }
        });
        out.into_inner().expect("starts lock")
    }

    /// Reads every finished task of `plan`, writes summary.json, summary.csv and states/ (the
    /// states with their curves), and returns the summary; tasks without a result are listed in
    /// its `missing_tasks`.
    pub fn collect(&self, plan: &SweepPlan) -> Result<Collected, SweepError> {
        let mut results = Vec::new();
        for task in &plan.tasks {
            if let Some(r) = self.result(task)? {
                results.push(r);
            }
        }
        let mut summary = summarize(plan, &results)?;
        Self::create_dir(&self.states_dir())?;
        for s in &summary.states {
            let text = serde_json::to_string(&s.analysis).expect("an analysis serializes");
            Self::write_text(&self.state_path(s.n, s.nu), &text)?;
        }
        for s in &mut summary.states {
            s.analysis.curves.clear();
        }
        let text = serde_json::to_string_pretty(&summary).expect("a summary serializes");
        Self::write_text(&self.summary_path(), &text)?;
        let csv_path = self.summary_csv_path();
        write_replacing::<SweepError>(&csv_path, true, |out| {
            let io = |source| SweepError::Io {
                action: "write",
                path: csv_path.clone(),
                source,
            };
            writeln!(out, "{}", csv_header()).map_err(io)?;
            for s in &summary.states {
                writeln!(out, "{}", csv_row(s)).map_err(io)?;
            }
            Ok(())
        })?;
        Ok(Collected {
            summary,
            results: results.len(),
            collisions: results.iter().map(|r| r.total_collisions).sum(),
            task_seconds: results.iter().map(|r| r.wall_seconds).sum(),
        })
    }

    /// Reads DIR/summary.json ([`Summary::read`]).
    pub fn summary(&self) -> Result<Summary, SweepError> {
        if !self.path.is_dir() {
            return Err(SweepError::NotADirectory {
                path: self.path.clone(),
            });
        }
        Summary::read(&self.summary_path())
    }

    /// The state's combined analysis with its curves, if its file exists and reads.
    pub fn state_curves(&self, n: usize, nu: f64) -> Option<Analysis> {
        let text = std::fs::read_to_string(self.state_path(n, nu)).ok()?;
        // the file is the Analysis itself, or wraps it as the summary's states do
        let value: serde_json::Value = serde_json::from_str(&text).ok()?;
        let inner = value.get("analysis").cloned().unwrap_or(value);
        serde_json::from_value(inner).ok()
    }

    /// How far the sweep of `plan` is: the tasks with a result, their rate, the tasks started
    /// (with who runs them) or failed (with why), and the collisions left for an estimate of the
    /// time left. Whether a started task still runs is for the caller to ask (its job in the
    /// queue, its process on its host).
    pub fn status(&self, plan: &SweepPlan) -> Result<Status, SweepError> {
        let mut status = Status {
            tasks: plan.tasks.len(),
            done: 0,
            started: Vec::new(),
            failed: Vec::new(),
            done_collisions: 0.0,
            done_task_seconds: 0.0,
            left_collisions: 0.0,
            starts: plan.starts.len(),
            starts_made: 0,
            starts_started: Vec::new(),
            starts_failed: Vec::new(),
        };
        let marker = |path: &Path| -> Option<Marker> {
            serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
        };
        for task in &plan.tasks {
            match self.result(task)? {
                Some(r) => {
                    status.done += 1;
                    status.done_collisions += r.total_collisions as f64;
                    status.done_task_seconds += r.wall_seconds;
                }
                None => {
                    status.left_collisions += task.estimated_collisions();
                    if let Some(m) = marker(&self.running_path(task)) {
                        status.started.push((task.index, m));
                    } else if let Some(m) = marker(&self.failed_path(task)) {
                        status.failed.push((task.index, m));
                    }
                }
            }
        }
        for job in &plan.starts {
            // a damaged start file counts as not made (running a task names it)
            if matches!(self.start(job), Ok(Some(_))) {
                status.starts_made += 1;
            } else {
                status.left_collisions += job.estimated_collisions();
                if let Some(m) = marker(&self.start_running_path(job)) {
                    status.starts_started.push((job.index, m));
                } else if let Some(m) = marker(&self.start_failed_path(job)) {
                    status.starts_failed.push((job.index, m));
                }
            }
        }
        Ok(status)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{plan, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice};
    use crate::RunLength;

    #[test]
    fn a_plan_task_without_a_measurement_length_is_refused() {
        let grid = Grid {
            n: vec![16],
            nu: vec![0.3],
            trajectories: 1,
            seed: 1,
            run_length: Some(RunLength::CollisionsPerDisk(10.0)),
            equilibrate: Equilibration::CollisionsPerDisk(0.0),
            lattice: LatticeChoice::Square,
            record: RecordChoice::None,
            start: crate::sweep::StartChoice::Lattice,
        };
        let mut p = plan(&[grid], &PlanAnalysis::default(), vec![]).unwrap();
        let dir = SweepDir::new(
            std::env::temp_dir().join(format!("helfand-study-dir-{}", std::process::id())),
        );
        dir.create(&p, false).unwrap();
        assert!(dir.plan().is_ok());
        // exactly one measurement length (the task's RunLength): neither would measure nothing
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.plan_path()).unwrap()).unwrap();
        for (edit, message) in [
            (serde_json::Value::Null, "has no measurement length"),
            (serde_json::json!(5.0), "has two measurement lengths"),
        ] {
            let mut bad = json.clone();
            let task = &mut bad["tasks"][0];
            match edit {
                serde_json::Value::Null => task["measure_collisions_per_disk"] = edit,
                _ => task["measure_time_te"] = edit,
            }
            std::fs::write(dir.plan_path(), bad.to_string()).unwrap();
            let e = dir.plan().unwrap_err().to_string();
            assert!(e.contains(message) && !e.contains('\n'), "{e}");
        }
        // a good plan replaces it, and a time in t_E reads back as given
        std::fs::write(dir.plan_path(), json.to_string()).unwrap();
        p.tasks[0].measure = RunLength::enskog_times(5.0);
        dir.create(&p, true).unwrap();
        assert_eq!(
            dir.plan().unwrap().tasks[0].measure,
            RunLength::enskog_times(5.0)
        );
        std::fs::remove_dir_all(dir.path()).unwrap();
    }
}
