//! helfand as a library: run one state, feed it to the caller's observers, optionally record it,
//! and return what was measured. The `helfand` binary's commands are thin layers over this; a
//! sweep driver (job arrays, rayon) calls [`run_one`] once per (ν, N, seed) task.
//!
//! ```
//! use helfand_study::{run_one, RunLength, RunSpec, DEFAULT_EQUILIBRATE_PER_DISK};
//! use helfand_engine::{Interval, Lattice, SystemConfig};
//! let config = SystemConfig { n: 100, nu: 0.3, lattice: Lattice::Square, seed: 1, cells: None };
//! let spec = RunSpec::new(config, DEFAULT_EQUILIBRATE_PER_DISK, RunLength::CollisionsPerDisk(200.0), Some(Interval::EnskogTimes(1.0)));
//! let report = run_one(&spec, &mut ()).unwrap();
//! assert_eq!(report.measurements.collisions, 10_000);
//! assert!(!report.interrupted());
//! ```
//!
//! A sweep directory (`summary.json` + `states/*.json`, made by `helfand sweep`) becomes fits,
//! figures and REPRODUCTION.md through [`reproduction`]: [`reproduction::write_reproduction`]
//! `(sweep_dir, out_dir, force)` does all three; [`reproduction::fit_sweep`],
//! [`reproduction::write_figures`] and [`reproduction::reproduction_markdown`] one each. Output
//! files go through [`files::write_replacing`] (temporary name, rename, no overwrite without
//! `force`).
//!
//! Stopping on SIGINT is the caller's observer: pass a [`helfand_engine::StopOnFlag`] on a flag
//! that the caller's signal handler sets; the recording then ends as `interrupted`.

#![deny(missing_docs)]

// the equation of state through melting (issue 21): one honestly started state per nu
#[allow(missing_docs)]
pub mod eos;
pub mod files;
// its fits, figures and report are rewritten by issue 18, which documents them
#[allow(missing_docs)]
pub mod reproduction;

/// A subset of DejaVu Sans (ASCII, Greek, sub/superscript digits, a few math signs; made with
/// fonttools' pyftsubset, see `assets/fonts/README.md`), so plotters draws text without
/// font-kit and the system's fontconfig (`structure --png`, `plot`'s PNG figures).
pub static FONT_DEJAVU_SANS_SUBSET: &[u8] =
    include_bytes!("../../../assets/fonts/DejaVuSans-subset.ttf");

use helfand_engine::measure::{Measurements, OnlineMeasurements};
use helfand_engine::{
    collisions_for, Checkpoint, Clock, EngineError, Interval, Measure, Observer, RunOutcome,
    RunPlan, Simulation, Snapshot, SystemConfig,
};
use helfand_record::{EndReason, RecordError, RecordOptions, Recorder, RecordingStats};
use std::path::PathBuf;
use std::time::Instant;

pub mod sweep;

/// Equilibration length of a run unless told otherwise, in collisions per disk.
pub const DEFAULT_EQUILIBRATE_PER_DISK: f64 = 100.0;
/// Measurement length of a run unless told otherwise, in collisions per disk.
pub const DEFAULT_MEASURE_PER_DISK: f64 = 1000.0;
/// Sample interval of the measurement phase unless told otherwise, in Enskog mean free times t_E.
pub const DEFAULT_SAMPLE_DT_TE: f64 = 1.0;

/// The length of a run's measurement phase, in the unit it was given in: the one run-length
/// type of the command line, a sweep's plan and tasks, and [`RunSpec`]. The engine's
/// [`Measure`] (total collisions or absolute time) is what it becomes, in one place
/// ([`RunLength::measure`]).
///
/// Serialized as `{"collisions_per_disk": c}`, `{"enskog_times": t}` or `{"absolute": t}` (the
/// time variants are [`Interval`]'s own form).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunLength {
    /// Collisions per disk c: c·N/2 collisions (every collision involves two disks).
    CollisionsPerDisk(f64),
    /// A simulated time, in t_E or absolute.
    #[serde(untagged)]
    Time(Interval),
}

impl RunLength {
    /// A length of `t_te` Enskog mean free times.
    pub fn enskog_times(t_te: f64) -> Self {
        RunLength::Time(Interval::EnskogTimes(t_te))
    }

    /// The engine's measurement of N = `n` disks at packing fraction `nu`: c·N/2 collisions
    /// (rounded), or the time in absolute units (t_E of `nu`, converted by [`Interval`]).
    pub fn measure(self, n: usize, nu: f64) -> Measure {
        match self {
            RunLength::CollisionsPerDisk(c) => Measure::Collisions(collisions_for(c, n)),
            RunLength::Time(t) => Measure::Time(t.absolute(Clock::t_e_at(nu))),
        }
    }

    /// This length's time in t_E at packing fraction `nu` (as given when given in t_E); `None`
    /// for collisions per disk.
    pub fn time_te(self, nu: f64) -> Option<f64> {
        match self {
            RunLength::CollisionsPerDisk(_) => None,
            RunLength::Time(t) => Some(t.in_te(Clock::t_e_at(nu))),
        }
    }

    /// The simulated time this length is at packing fraction `nu`; `None` for collisions per
    /// disk.
    pub fn time_abs(self, nu: f64) -> Option<f64> {
        match self {
            RunLength::CollisionsPerDisk(_) => None,
            RunLength::Time(t) => Some(t.absolute(Clock::t_e_at(nu))),
        }
    }
}

/// What to run: the state, the plan, and where to record it (if at all).
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The state: N, ν, lattice, seed.
    pub config: SystemConfig,
    /// Equilibration, measurement and sample interval, in the engine's units.
    pub plan: RunPlan,
    /// The sample interval as the caller gave it (t_E or absolute); `plan.sample_dt` is it in
    /// absolute time, converted once by [`Interval::absolute`]. Kept so that what is reported
    /// back in t_E is the caller's number, not a round trip through absolute time.
    pub sample: Option<Interval>,
    /// Where to record it (`None`: not recorded).
    pub recording: Option<RecordingSpec>,
    /// Where the run starts: the configuration's initial state, or an earlier run's end.
    pub start: RunStart,
}

/// The state a run starts from.
#[derive(Debug, Clone, Default)]
pub enum RunStart {
    /// The configuration's initial lattice and velocities ([`SystemConfig::initial_state`]).
    #[default]
    Initial,
    /// An earlier run's engine checkpoint: the run continues it exactly.
    Checkpoint(Box<Checkpoint>),
    /// An earlier run's snapshot: a fresh start from its positions and velocities.
    Snapshot(Box<Snapshot>),
    /// An earlier run's snapshot with new velocities: its positions (and image counters), and
    /// Maxwell–Boltzmann velocities drawn from the configuration's seed (zero momentum, kinetic
    /// energy N k_BT). In equilibrium positions and velocities are independent, so this is an
    /// equilibrium state of its own: a branch, an independent trajectory of the configuration.
    Branch(Box<Snapshot>),
}

/// Where and how to record a run.
#[derive(Debug, Clone)]
pub struct RecordingSpec {
    /// The MCAP file, used as given (its folder must exist). It must not exist yet unless
    /// `options.sink.overwrite`; it is written under a temporary name and appears only when
    /// complete.
    pub path: PathBuf,
    /// The recorder's options (chunk size, snapshots, overwrite).
    pub options: RecordOptions,
}

impl RunSpec {
    /// A run of `config` without a recording: `equilibrate_per_disk` collisions per disk, then a
    /// measurement phase of `measure` (collisions per disk, or a time) sampled every `sample`
    /// (`None`: no samples).
    pub fn new(
        config: SystemConfig,
        equilibrate_per_disk: f64,
        measure: RunLength,
        sample: Option<Interval>,
    ) -> Self {
        let measure = measure.measure(config.n, config.nu);
        let plan = RunPlan {
            equilibrate_collisions: collisions_for(equilibrate_per_disk, config.n),
            measure,
            sample_dt: sample.map(|s| s.absolute(Clock::t_e_at(config.nu))),
        };
        RunSpec {
            config,
            plan,
            sample,
            recording: None,
            start: RunStart::Initial,
        }
    }

    /// The same run, started from `start` instead of the initial state.
    pub fn starting_from(self, start: RunStart) -> Self {
        RunSpec { start, ..self }
    }

    /// The same run, recorded.
    pub fn recorded(self, path: impl Into<PathBuf>, options: RecordOptions) -> Self {
        RunSpec {
            recording: Some(RecordingSpec {
                path: path.into(),
                options,
            }),
            ..self
        }
    }
}

/// Heap bytes one snapshot costs per disk while it is recorded: the engine's copy (positions,
/// images, velocities: 40 B/disk) handed to the writer thread, its encoded message, the chunk's
/// uncompressed buffer and the compressed output (each about as large).
const RECORDED_SNAPSHOT_BYTES_PER_DISK: u64 = 4 * 40;

impl RunSpec {
    /// Heap bytes this run needs at its peak: [`helfand_engine::estimated_memory_bytes`] (the
    /// simulation and the initial state it is built from) plus, when recording, the snapshots on
    /// their way to the file. The online measurements hold nothing per disk.
    pub fn estimated_memory_bytes(&self) -> Result<u64, EngineError> {
        let engine = helfand_engine::estimated_memory_bytes(&self.config, Default::default())?;
        let recording = match self.recording {
            Some(_) => self.config.n as u64 * RECORDED_SNAPSHOT_BYTES_PER_DISK,
            None => 0,
        };
        Ok(engine + recording)
    }
}

/// A run would not fit in the memory the machine has available.
#[derive(Debug, thiserror::Error)]
#[error("this run needs about {} of memory but only {} is available (MemAvailable in /proc/meminfo)", human_bytes(*.needed), human_bytes(*.available))]
pub struct MemoryError {
    /// Bytes the run needs at its peak.
    pub needed: u64,
    /// Bytes available (MemAvailable).
    pub available: u64,
}

/// Bytes as "1.23 GiB" (binary units, three significant figures).
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.3} {}", UNITS[unit])
    }
}

/// Memory the kernel says can be allocated without swapping: `MemAvailable` of /proc/meminfo
/// (Linux); `None` elsewhere or when it cannot be read, and the check is then skipped.
pub fn available_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_mem_available(&text)
}

fn parse_mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line.split_whitespace().skip(1);
    let value: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => value.checked_mul(1024),
        _ => None,
    }
}

/// Refuses a run needing `needed` bytes when `available` (see [`available_memory_bytes`]) is
/// known and smaller, before anything is allocated: an oversized run otherwise allocates until
/// the machine thrashes. `None` (not Linux) passes.
pub fn check_memory(needed: u64, available: Option<u64>) -> Result<(), MemoryError> {
    match available {
        Some(available) if needed > available => Err(MemoryError { needed, available }),
        _ => Ok(()),
    }
}

/// What one run measured.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The state run.
    pub config: SystemConfig,
    /// The plan run.
    pub plan: RunPlan,
    /// The sample interval as the spec gave it ([`RunSpec::sample`]).
    pub sample: Option<Interval>,
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// How the run ended (completed, or stopped early by an observer).
    pub outcome: RunOutcome,
    /// The online measurements of the measurement phase (as far as it ran).
    pub measurements: Measurements,
    /// The finished recording, if the spec asked for one.
    pub recording: Option<RecordingStats>,
    /// Collisions of both phases.
    pub total_collisions: u64,
    /// Wall time of the run, s.
    pub wall_seconds: f64,
}

impl RunReport {
    /// An observer (e.g. the SIGINT observer) stopped the run before its plan was complete.
    pub fn interrupted(&self) -> bool {
        self.outcome.stopped_early
    }

    /// Collisions of both phases per second of wall time.
    pub fn collisions_per_second(&self) -> f64 {
        self.total_collisions as f64 / self.wall_seconds
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The configuration is invalid or the simulation failed (an observer's failure included).
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The recording could not be created or completed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The simulation failed during a recorded run; the recording so far was kept under its
    /// temporary name `partial`, and the file at the path asked for is untouched.
    #[error("{source} (the recording up to the failure is kept as {}; the recording path was not touched)", partial.display())]
    Aborted {
        /// The simulation's error.
        source: EngineError,
        /// The recording so far, under its temporary name.
        partial: PathBuf,
    },
}

/// Runs one state from its initial configuration: online measurements, the caller's `observers`
/// (alone, a tuple, `()` for none) and the recorder if `spec.recording` asks for one. The
/// recording's end reason is the run's: completed, or interrupted if an observer stopped it.
pub fn run_one<O: Observer>(spec: &RunSpec, observers: &mut O) -> Result<RunReport, RunError> {
    let config = spec.config.clone();
    let mut sim = match &spec.start {
        RunStart::Initial => Simulation::new(&config)?,
        RunStart::Checkpoint(c) => Simulation::from_checkpoint(c)?,
        RunStart::Snapshot(s) => Simulation::from_snapshot(s, Default::default())?,
        RunStart::Branch(s) => {
            let branch = Snapshot {
                velocities: helfand_engine::maxwell_boltzmann(config.n, config.seed),
                ..(**s).clone()
            };
            Simulation::from_snapshot(&branch, Default::default())?
        }
    };
    let box_size = sim.state().box_size();
    let mut measurements = OnlineMeasurements::new(config.nu);
    let mut recorder = match &spec.recording {
        Some(r) => Some(Recorder::create(
            &r.path,
            &config,
            &spec.plan,
            box_size,
            r.options.clone(),
        )?),
        None => None,
    };
    let started = Instant::now();
    let outcome = helfand_engine::run(
        &mut sim,
        &spec.plan,
        &mut ((&mut measurements, &mut *observers), &mut recorder),
    );
    let outcome = match outcome {
        Ok(outcome) => outcome,
        Err(e) => {
            // the run's error says what went wrong. The file is closed as aborted and stays under
            // its temporary name (never over the path asked for); one without any event holds
            // nothing worth keeping
            let Some(r) = recorder else {
                return Err(e.into());
            };
            let partial = helfand_record::partial_path(r.path());
            return match r.finish(EndReason::Aborted) {
                Ok(stats) if stats.end.events == 0 => {
                    let _ = std::fs::remove_file(&stats.path);
                    Err(e.into())
                }
                Ok(stats) => Err(RunError::Aborted {
                    source: e,
                    partial: stats.path,
                }),
                // the writer failed too (disk full): what reached the file is there, for
                // `recover`
                Err(_) => Err(RunError::Aborted { source: e, partial }),
            };
        }
    };
    // the engine state the run ended in goes into the file, for an exact `simulate --resume`
    let recording = recorder
        .map(|r| r.finish_with(EndReason::of_run(&outcome), Some(&sim.checkpoint())))
        .transpose()?;
    Ok(RunReport {
        config,
        plan: spec.plan,
        sample: spec.sample,
        box_size,
        outcome,
        measurements: measurements.report(sim.state()),
        recording,
        total_collisions: sim.state().collisions(),
        wall_seconds: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use helfand_engine::{Lattice, SystemConfig};

    #[test]
    fn a_run_length_is_written_as_the_plans_always_were() {
        use crate::RunLength;
        use helfand_engine::{Clock, Interval, Measure};
        // the forms sweep.json has held since its first version (Grid::run_length)
        for (length, json) in [
            (
                RunLength::CollisionsPerDisk(10.0),
                r#"{"collisions_per_disk":10.0}"#,
            ),
            (
                RunLength::enskog_times(2400.0),
                r#"{"enskog_times":2400.0}"#,
            ),
            (
                RunLength::Time(Interval::Absolute(3.5)),
                r#"{"absolute":3.5}"#,
            ),
        ] {
            assert_eq!(serde_json::to_string(&length).unwrap(), json);
            assert_eq!(serde_json::from_str::<RunLength>(json).unwrap(), length);
        }
        assert!(serde_json::from_str::<RunLength>(r#"{"collisions":10}"#).is_err());
        // the one conversion: c·N/2 collisions, t · t_E(ν)
        assert_eq!(
            RunLength::CollisionsPerDisk(3.0).measure(5, 0.4),
            Measure::Collisions(8)
        );
        assert_eq!(
            RunLength::enskog_times(7.0).measure(5, 0.4),
            Measure::Time(7.0 * Clock::t_e_at(0.4))
        );
    }

    #[test]
    fn mem_available_is_read_in_bytes() {
        let meminfo =
            "MemTotal:       24683536 kB\nMemFree:  100 kB\nMemAvailable:   23699804 kB\n";
        assert_eq!(super::parse_mem_available(meminfo), Some(23699804 * 1024));
        assert_eq!(super::parse_mem_available("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn an_impossible_run_is_refused_with_its_estimate_before_anything_is_allocated() {
        // 10⁹ disks need ~146 GiB: refused against 16 GiB available, whatever the machine has
        let spec = crate::RunSpec::new(
            SystemConfig {
                n: 1_000_000_000,
                nu: 0.5,
                lattice: Lattice::Square,
                seed: 1,
                cells: None,
            },
            0.0,
            crate::RunLength::CollisionsPerDisk(1.0),
            Some(helfand_engine::Interval::EnskogTimes(1.0)),
        );
        let needed = spec.estimated_memory_bytes().unwrap();
        assert!(needed > 100 << 30, "{needed}");
        let e = crate::check_memory(needed, Some(16 << 30)).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("GiB") && text.contains("16.000 GiB") && !text.contains("--"),
            "{text}"
        );
        crate::check_memory(needed, None).unwrap();
        crate::check_memory(1 << 20, Some(16 << 30)).unwrap();
    }
}
