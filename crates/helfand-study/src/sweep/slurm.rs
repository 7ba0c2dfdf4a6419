//! Slurm at a real cluster's limits: the plan's tasks packed into batches that each run for about
//! a target wall time at a measured rate, the batches into job arrays within the cluster's
//! `MaxArraySize` (array indices 0 … MaxArraySize − 1) and its limit on queued jobs, and the
//! scripts that submit them ([`Submission`]).
//!
//! Why batches: most tasks of a sweep are short (~5100 of the paper budget's 20430 take under a
//! second), and one array element per task asks the scheduler for tens of thousands of jobs,
//! above the default limits, each far shorter than the scheduling it costs. A batch is a
//! contiguous range of task indices run one after the other by one array element
//! (`helfand sweep run DIR --batch K`); a finished task is never rerun, so resubmitting finishes
//! what is missing.
//!
//! A plan with branched states (start jobs, [`super::start`]) gets one more job script,
//! DIR/starts.sbatch (element I makes start I: `helfand sweep run DIR --start-job I`), submitted
//! first as its own array(s); every task array then waits for it (`--dependency=afterok:<job>`),
//! so no task runs before its start is made, and none runs at all if a start failed.

use super::{StartJob, SweepPlan, Task};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::ops::Range;
use std::path::Path;

/// Slurm's default `MaxArraySize`: array indices run from 0 to 1000.
pub const DEFAULT_MAX_ARRAY_SIZE: usize = 1001;
/// Slurm's default `MaxJobCount` (jobs the controller keeps at once; every array element
/// counts), the limit the submission keeps under when the cluster does not say another.
pub const DEFAULT_MAX_SUBMIT_JOBS: usize = 10_000;
/// Wall time an array element aims at unless told otherwise, s: long against the scheduling of
/// a job (seconds to minutes on a busy cluster), short against typical partition limits.
pub const DEFAULT_TARGET_SECONDS: f64 = 3600.0;
/// The shortest batch the packing makes when there are tasks enough, s: an element shorter than
/// this costs the scheduler more than it computes.
pub const MIN_BATCH_SECONDS: f64 = 60.0;
/// Safety factor of an array's time limit over its longest batch's estimate (cluster cores may
/// be slower or shared than the machine the rate was measured on).
pub const TIME_MARGIN: f64 = 3.0;
/// The shortest time limit asked for, s.
pub const MIN_TIME_LIMIT_SECONDS: f64 = 600.0;
/// `format` of DIR/batches.json.
pub const BATCHES_FORMAT: &str = "helfand-sweep-batches";

/// The cluster's limits and how long an element should run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// `MaxArraySize`: indices of one array are 0 … this − 1.
    pub max_array_size: usize,
    /// Most array elements queued at once (all arrays of the submission together).
    pub max_submit_jobs: usize,
    /// Wall time an element aims at, s.
    pub target_seconds: f64,
    /// Collisions per second of one task on one core (engine + analysis), measured.
    pub rate: f64,
    /// Tasks per batch, fixed, instead of packing by time (a test's many tiny elements).
    pub tasks_per_batch: Option<usize>,
}

/// The batches of a plan (DIR/batches.json): what `sweep run DIR --batch K` runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Batches {
    /// [`BATCHES_FORMAT`].
    pub format: String,
    /// The rate the batches were sized with, collisions per second and core.
    pub rate: f64,
    /// The wall time each batch aims at, s.
    pub target_seconds: f64,
    /// Task index ranges `[first, end)`, contiguous, in index order, covering the plan.
    pub ranges: Vec<[usize; 2]>,
}

impl Batches {
    /// The task indices of batch `k`.
    pub fn range(&self, k: usize) -> Option<Range<usize>> {
        self.ranges.get(k).map(|&[a, b]| a..b)
    }
}

/// One job array of a submission: elements `0 … count − 1` run batches `offset + index`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Array {
    /// The first batch.
    pub offset: usize,
    /// Elements (≤ MaxArraySize).
    pub count: usize,
    /// The time limit of its elements, s.
    pub time_limit_seconds: u64,
}

/// The plan's batches and the arrays that submit them.
#[derive(Debug, Clone, PartialEq)]
pub struct Submission {
    /// The batches.
    pub batches: Batches,
    /// The arrays, in batch order.
    pub arrays: Vec<Array>,
    /// Estimated seconds of each batch at the rate.
    pub batch_seconds: Vec<f64>,
    /// Why the batches are longer than the target, if they are (the job limit).
    pub note: Option<String>,
    /// The start jobs' arrays (element I of an array makes start `offset + I`); empty for a plan
    /// without branched states.
    pub start_arrays: Vec<Array>,
    /// Estimated seconds of each start job at the rate.
    pub start_seconds: Vec<f64>,
}

/// The estimated seconds of `task` at `rate` collisions per second.
pub fn task_seconds(task: &Task, rate: f64) -> f64 {
    task.estimated_collisions() / rate
}

/// The estimated seconds of start `job` at `rate` collisions per second.
pub fn start_seconds(job: &StartJob, rate: f64) -> f64 {
    job.estimated_collisions() / rate
}

/// Arrays of at most `per_array` elements over `seconds` (one per element), each with
/// [`TIME_MARGIN`] × its longest element as time limit (at least [`MIN_TIME_LIMIT_SECONDS`]).
fn arrays_of(seconds: &[f64], per_array: usize) -> Vec<Array> {
    let per_array = per_array.max(1);
    (0..seconds.len())
        .step_by(per_array)
        .map(|offset| {
            let count = per_array.min(seconds.len() - offset);
            let longest = seconds[offset..offset + count]
                .iter()
                .fold(0.0, |a: f64, &b| a.max(b));
            Array {
                offset,
                count,
                time_limit_seconds: (TIME_MARGIN * longest).max(MIN_TIME_LIMIT_SECONDS).ceil()
                    as u64,
            }
        })
        .collect()
}

/// Packs `seconds` (one per task, in index order) into contiguous batches of about `target`
/// seconds each: a batch closes when adding the next task would take it past the target (a task
/// longer than the target is a batch of its own). A last batch shorter than
/// [`MIN_BATCH_SECONDS`] joins the one before.
fn pack(seconds: &[f64], target: f64) -> Vec<[usize; 2]> {
    let mut ranges = Vec::new();
    let mut start = 0;
    let mut sum = 0.0;
    for (i, &s) in seconds.iter().enumerate() {
        if i > start && sum + s > target {
            ranges.push([start, i]);
            start = i;
            sum = 0.0;
        }
        sum += s;
    }
    if start < seconds.len() {
        if sum < MIN_BATCH_SECONDS && !ranges.is_empty() {
            ranges.last_mut().expect("a batch")[1] = seconds.len();
        } else {
            ranges.push([start, seconds.len()]);
        }
    }
    ranges
}

/// The submission of `plan` within `limits`: batches of about the target wall time (at least
/// [`MIN_BATCH_SECONDS`]; longer where more elements than `max_submit_jobs` would be needed),
/// split into arrays of at most `max_array_size` elements. Each array's time limit is
/// [`TIME_MARGIN`] × its longest batch (at least [`MIN_TIME_LIMIT_SECONDS`]).
pub fn submission(plan: &SweepPlan, limits: &Limits) -> Submission {
    let rate = limits.rate;
    let seconds: Vec<f64> = plan.tasks.iter().map(|t| task_seconds(t, rate)).collect();
    let max_jobs = limits.max_submit_jobs.max(1);
    let mut note = None;
    let ranges = match limits.tasks_per_batch {
        Some(k) => {
            let k = k.max(1).max(plan.tasks.len().div_ceil(max_jobs));
            (0..plan.tasks.len())
                .step_by(k)
                .map(|a| [a, (a + k).min(plan.tasks.len())])
                .collect()
        }
        None => {
            let mut target = limits.target_seconds.max(MIN_BATCH_SECONDS);
            let mut ranges = pack(&seconds, target);
            // more elements than may be queued: longer batches until they fit
            while ranges.len() > max_jobs {
                target *= 1.5;
                ranges = pack(&seconds, target);
            }
            if target > limits.target_seconds.max(MIN_BATCH_SECONDS) {
                note = Some(format!(
                    "batches aim at {:.0} s instead of {:.0} s: at most {max_jobs} jobs may be queued",
                    target, limits.target_seconds
                ));
            }
            ranges
        }
    };
    let batch_seconds: Vec<f64> = ranges
        .iter()
        .map(|&[a, b]| seconds[a..b].iter().sum())
        .collect();
    let arrays = arrays_of(&batch_seconds, limits.max_array_size);
    let start_seconds: Vec<f64> = plan.starts.iter().map(|j| start_seconds(j, rate)).collect();
    let start_arrays = arrays_of(&start_seconds, limits.max_array_size);
    Submission {
        batches: Batches {
            format: BATCHES_FORMAT.into(),
            rate,
            target_seconds: limits.target_seconds,
            ranges,
        },
        arrays,
        batch_seconds,
        note,
        start_arrays,
        start_seconds,
    }
}

/// Slurm's time format, `D-HH:MM:SS`.
pub fn slurm_time(seconds: u64) -> String {
    format!(
        "{}-{:02}:{:02}:{:02}",
        seconds / 86400,
        seconds % 86400 / 3600,
        seconds % 3600 / 60,
        seconds % 60
    )
}

/// Quotes `s` for a POSIX shell.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// What the job script asks for besides the arrays.
#[derive(Debug, Clone, Default)]
pub struct JobOptions {
    /// `#SBATCH --partition`.
    pub partition: Option<String>,
    /// `#SBATCH --account`.
    pub account: Option<String>,
    /// `#SBATCH --mem`, MiB.
    pub mem_mib: u64,
}

impl Submission {
    /// DIR/sweep.sbatch: one array element runs batch `$1 + SLURM_ARRAY_TASK_ID` (`$1` the
    /// array's first batch, 0 when submitted by hand). Its own `--array` and `--time` are the
    /// first array's; [`Submission::submit_script`] sets both for every array.
    pub fn job_script(&self, binary: &Path, dir: &Path, job: &JobOptions) -> String {
        let first = self.arrays.first().copied().unwrap_or(Array {
            offset: 0,
            count: 0,
            time_limit_seconds: MIN_TIME_LIMIT_SECONDS as u64,
        });
        let mut s = String::from("#!/bin/bash\n");
        let _ = writeln!(
            s,
            "# helfand sweep job: array element I runs batch ${{1:-0}} + I of {} ({} batches of\n\
             # the plan's tasks, DIR/batches.json), the tasks one after the other. Submit every array\n\
             # with DIR/submit.sh; a finished task is never rerun, so resubmitting finishes what is missing.",
            dir.display(),
            self.batches.ranges.len()
        );
        s += "#SBATCH --job-name=helfand-sweep\n";
        let _ = writeln!(s, "#SBATCH --array=0-{}", first.count.saturating_sub(1));
        s += "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n";
        let _ = writeln!(s, "#SBATCH --mem={}M", job.mem_mib);
        let _ = writeln!(s, "#SBATCH --time={}", slurm_time(first.time_limit_seconds));
        let _ = writeln!(s, "#SBATCH --output={}/slurm/%A_%a.out", dir.display());
        if let Some(p) = &job.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(a) = &job.account {
            let _ = writeln!(s, "#SBATCH --account={a}");
        }
        let _ = writeln!(
            s,
            "exec {} sweep run {} --batch \"$(( ${{1:-0}} + SLURM_ARRAY_TASK_ID ))\"",
            shell_quote(&binary.display().to_string()),
            shell_quote(&dir.display().to_string())
        );
        s
    }

    /// DIR/starts.sbatch (only for a plan with start jobs): element I makes start `$1 + I`.
    pub fn start_job_script(&self, binary: &Path, dir: &Path, job: &JobOptions) -> String {
        let first = self.start_arrays.first().copied().unwrap_or(Array {
            offset: 0,
            count: 0,
            time_limit_seconds: MIN_TIME_LIMIT_SECONDS as u64,
        });
        let mut s = String::from("#!/bin/bash\n");
        let _ = writeln!(
            s,
            "# helfand sweep start job: array element I makes start ${{1:-0}} + I of {} ({} starts of\n\
             # branched states, DIR/starts/), which the task arrays wait for (afterok). Submitted by DIR/submit.sh.",
            dir.display(),
            self.start_seconds.len()
        );
        s += "#SBATCH --job-name=helfand-start\n";
        let _ = writeln!(s, "#SBATCH --array=0-{}", first.count.saturating_sub(1));
        s += "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n";
        let _ = writeln!(s, "#SBATCH --mem={}M", job.mem_mib);
        let _ = writeln!(s, "#SBATCH --time={}", slurm_time(first.time_limit_seconds));
        let _ = writeln!(
            s,
            "#SBATCH --output={}/slurm/start_%A_%a.out",
            dir.display()
        );
        if let Some(p) = &job.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(a) = &job.account {
            let _ = writeln!(s, "#SBATCH --account={a}");
        }
        let _ = writeln!(
            s,
            "exec {} sweep run {} --start-job \"$(( ${{1:-0}} + SLURM_ARRAY_TASK_ID ))\"",
            shell_quote(&binary.display().to_string()),
            shell_quote(&dir.display().to_string())
        );
        s
    }

    /// DIR/submit.sh: one `sbatch` per array (indices 0 … count − 1, each within MaxArraySize),
    /// all queued at once (their elements together within the job limit), each with its time
    /// limit. Extra arguments are passed to every `sbatch` (e.g. `--wait`).
    pub fn submit_script(&self, dir: &Path, limits: &Limits) -> String {
        let mut s = String::from("#!/bin/bash\n");
        let total: f64 = self.batch_seconds.iter().sum();
        let _ = writeln!(
            s,
            "# helfand sweep submission of {}: {} batches in {} job arrays (MaxArraySize {}, at\n\
             # most {} jobs queued), batches of about {:.0} s at {:.3} M collisions/s per core\n\
             # ({:.2} CPU hours in all). Arguments are passed to every sbatch (e.g. --wait).\n\
             # After the arrays: helfand sweep collect DIR (helfand sweep status DIR meanwhile).",
            dir.display(),
            self.batches.ranges.len(),
            self.arrays.len(),
            limits.max_array_size,
            limits.max_submit_jobs,
            self.batches.target_seconds,
            self.batches.rate / 1e6,
            total / 3600.0
        );
        if let Some(n) = &self.note {
            let _ = writeln!(s, "# note: {n}");
        }
        s += "set -euo pipefail\n";
        let script = shell_quote(&dir.join("sweep.sbatch").display().to_string());
        // the starts first, each array's job id kept: the task arrays wait for all of them
        let mut dependency = String::new();
        if !self.start_arrays.is_empty() {
            let starts = shell_quote(&dir.join("starts.sbatch").display().to_string());
            let _ = writeln!(
                s,
                "# the {} starts of the branched states first; every task array waits for them (afterok).\n\
                 # With --wait this returns when they are done (and stops here if one failed).",
                self.start_seconds.len()
            );
            // sbatch --quiet would suppress the job id that --parsable prints: not passed here
            s += "args=()\nfor a in \"$@\"; do case \"$a\" in --quiet|-Q) ;; *) args+=(\"$a\") ;; esac; done\n";
            let mut ids = Vec::new();
            for (k, a) in self.start_arrays.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "start{k}=$(sbatch ${{args[@]+\"${{args[@]}}\"}} --parsable --array=0-{} --time={} {starts} {})\nstart{k}=${{start{k}%%;*}}",
                    a.count - 1,
                    slurm_time(a.time_limit_seconds),
                    a.offset
                );
                ids.push(format!("${{start{k}}}"));
            }
            // a failed start cancels the task arrays (their dependency can never be satisfied)
            // instead of leaving them pending for ever
            dependency = format!(
                " --dependency=afterok:{} --kill-on-invalid-dep=yes",
                ids.join(":")
            );
        }
        // `wait` for every sbatch (with --wait they run at once, not one after the other)
        for a in &self.arrays {
            let _ = writeln!(
                s,
                "sbatch \"$@\"{dependency} --array=0-{} --time={} {script} {} &",
                a.count - 1,
                slurm_time(a.time_limit_seconds),
                a.offset
            );
        }
        s += "status=0\nfor job in $(jobs -p); do wait \"$job\" || status=$?; done\nexit \"$status\"\n";
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::budget::{budget_plan, Budget};

    #[test]
    fn packing_keeps_order_covers_every_task_and_merges_a_short_tail() {
        let s = [10.0, 20.0, 30.0, 40.0, 100.0, 5.0, 5.0];
        let r = pack(&s, 60.0);
        assert_eq!(r, vec![[0, 3], [3, 4], [4, 7]]);
        // a tail under a minute joins the batch before
        assert_eq!(pack(&[70.0, 10.0], 60.0), vec![[0, 2]]);
        assert_eq!(pack(&[], 60.0), Vec::<[usize; 2]>::new());
    }

    #[test]
    fn the_paper_budget_stays_within_slurms_default_limits_with_minute_long_elements() {
        let plan = budget_plan(Budget::Paper, vec![]).unwrap();
        for rate in [1.0e6, 2.3e6, 5.0e6] {
            let limits = Limits {
                max_array_size: DEFAULT_MAX_ARRAY_SIZE,
                max_submit_jobs: DEFAULT_MAX_SUBMIT_JOBS,
                target_seconds: DEFAULT_TARGET_SECONDS,
                rate,
                tasks_per_batch: None,
            };
            let sub = submission(&plan, &limits);
            let covered: usize = sub.batches.ranges.iter().map(|[a, b]| b - a).sum();
            assert_eq!(covered, plan.tasks.len(), "rate {rate}");
            assert!(sub.batches.ranges.windows(2).all(|w| w[0][1] == w[1][0]));
            let jobs: usize = sub.arrays.iter().map(|a| a.count).sum();
            assert!(jobs <= DEFAULT_MAX_SUBMIT_JOBS, "rate {rate}: {jobs} jobs");
            assert!(
                sub.arrays.iter().all(|a| a.count <= DEFAULT_MAX_ARRAY_SIZE),
                "rate {rate}"
            );
            let shortest = sub
                .batch_seconds
                .iter()
                .fold(f64::INFINITY, |a, &b| a.min(b));
            assert!(shortest >= MIN_BATCH_SECONDS, "rate {rate}: {shortest} s");
            let script = sub.submit_script(Path::new("/d"), &limits);
            for line in script.lines().filter(|l| l.starts_with("sbatch")) {
                let last: usize = line
                    .split("--array=0-")
                    .nth(1)
                    .and_then(|r| r.split_whitespace().next())
                    .and_then(|n| n.parse().ok())
                    .expect("an array range");
                assert!(last <= 1000, "rate {rate}: {line}");
            }
        }
    }

    #[test]
    fn branched_states_submit_their_starts_first_and_the_task_arrays_wait_for_them() {
        let plan = budget_plan(Budget::Quick, vec![]).unwrap();
        assert!(!plan.starts.is_empty());
        let limits = Limits {
            max_array_size: 5,
            max_submit_jobs: DEFAULT_MAX_SUBMIT_JOBS,
            target_seconds: DEFAULT_TARGET_SECONDS,
            rate: 1e6,
            tasks_per_batch: None,
        };
        let sub = submission(&plan, &limits);
        // every start in an array of at most MaxArraySize elements
        let covered: usize = sub.start_arrays.iter().map(|a| a.count).sum();
        assert_eq!(covered, plan.starts.len());
        assert!(sub.start_arrays.iter().all(|a| a.count <= 5));
        let script = sub.submit_script(Path::new("/d"), &limits);
        let lines: Vec<&str> = script.lines().collect();
        let starts: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].contains("starts.sbatch"))
            .collect();
        assert_eq!(starts.len(), sub.start_arrays.len(), "{script}");
        let tasks: Vec<&str> = lines
            .iter()
            .copied()
            .filter(|l| l.starts_with("sbatch") && l.contains("sweep.sbatch"))
            .collect();
        assert_eq!(tasks.len(), sub.arrays.len());
        let ids: Vec<String> = (0..sub.start_arrays.len())
            .map(|k| format!("${{start{k}}}"))
            .collect();
        let dependency = format!("--dependency=afterok:{}", ids.join(":"));
        for l in &tasks {
            assert!(l.contains(&dependency), "{l}");
        }
        // the starts are submitted before any task array
        let first_task = lines
            .iter()
            .position(|l| l.contains("sweep.sbatch'"))
            .unwrap();
        assert!(starts.iter().all(|&i| i < first_task), "{script}");
        assert!(lines[starts[0]].contains("--parsable"));
        let job = sub.start_job_script(
            Path::new("/bin/helfand"),
            Path::new("/d"),
            &JobOptions::default(),
        );
        assert!(
            job.contains("--start-job \"$(( ${1:-0} + SLURM_ARRAY_TASK_ID ))\""),
            "{job}"
        );
        assert!(job.contains("#SBATCH --array=0-4\n"), "{job}");

        // a plan without branched states: no start array, no dependency (as before branching)
        let mut lattice = plan.clone();
        lattice.starts.clear();
        let sub = submission(&lattice, &limits);
        assert!(sub.start_arrays.is_empty());
        let script = sub.submit_script(Path::new("/d"), &limits);
        assert!(!script.contains("starts.sbatch") && !script.contains("--dependency"));
    }

    #[test]
    fn many_tiny_batches_split_into_arrays_within_max_array_size() {
        let plan = budget_plan(Budget::Quick, vec![]).unwrap();
        let limits = Limits {
            max_array_size: 100,
            max_submit_jobs: 250,
            target_seconds: 1.0,
            rate: 1e6,
            tasks_per_batch: Some(1),
        };
        let sub = submission(&plan, &limits);
        // the job limit makes batches of more than one task
        let per = plan.tasks.len().div_ceil(250);
        assert_eq!(sub.batches.ranges[0], [0, per]);
        assert!(sub.arrays.iter().all(|a| a.count <= 100));
        let jobs: usize = sub.arrays.iter().map(|a| a.count).sum();
        assert_eq!(jobs, sub.batches.ranges.len());
        assert!(jobs <= 250);
        assert_eq!(sub.arrays[1].offset, 100);
    }
}
