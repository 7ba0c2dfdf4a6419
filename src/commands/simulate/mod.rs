//! `helfand simulate`: one run (or K trajectories), online measurements, a table or JSON on
//! stdout. The run itself is [`helfand_study::run_one`].
//!
//! Time options follow one rule, like `analyse --dt` / `--dt-abs`: a plain option is in Enskog
//! mean free times t_E, its `-abs` twin in absolute simulated time σ √(m / k_BT).

use crate::args::{cells, chunk_size, cli_error, non_negative, positive};
use crate::progress::{Goal, Progress};
use anyhow::{bail, Context, Result};
use clap::Args;
use helfand_engine::{Clock, Interval, Lattice, Measure, StopOnFlag, SystemConfig};
use helfand_record::{ParentRun, RecordOptions, SinkOptions, DEFAULT_CHUNK_SIZE};
use helfand_study::{
    run_one, RunLength, RunReport, RunSpec, RunStart, DEFAULT_EQUILIBRATE_PER_DISK,
    DEFAULT_MEASURE_PER_DISK, DEFAULT_SAMPLE_DT_TE,
};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub mod limits;
pub mod live;
pub mod resume;

#[derive(Args, Debug, Clone)]
#[command(
    after_help = "Time options: a plain option (--time, --sample-dt, --snapshot-every) is in Enskog \
mean free times t_E; its -abs twin is in absolute simulated time σ √(m / k_BT)."
)]
pub struct SimulateArgs {
    /// Number of disks.
    #[arg(long, default_value_t = 1024, allow_negative_numbers = true)]
    pub n: usize,
    /// Packing fraction ν = N π σ² / (4 V).
    #[arg(long, default_value_t = 0.5, value_parser = positive, allow_negative_numbers = true)]
    pub nu: f64,
    /// Initial lattice: square (ν < π/4) or triangular (ν < π/(2√3)). A triangular start is a
    /// perfect crystal that fits its box: NX columns × NY rows (NX·NY = N, NY even), box
    /// NX·a × NY·a·√3/2, the most nearly square such box, which must have L_x/L_y within [1/2, 2]
    /// (else the error names the nearest N that work); see --cells.
    #[arg(long, default_value = "square")]
    pub lattice: Lattice,
    /// Triangular start only: the crystal's columns and rows instead of the most nearly square
    /// choice (NX·NY must equal N, NY even; any aspect ratio).
    #[arg(long, value_name = "NX:NY", value_parser = cells)]
    pub cells: Option<[usize; 2]>,
    /// Seed of the velocity generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Equilibration length in collisions per disk (each collision counts for both disks)
    /// [default: 100; 0 with --resume].
    #[arg(long = "equilibrate", value_name = "C", value_parser = non_negative, allow_negative_numbers = true)]
    pub equilibrate_per_disk: Option<f64>,
    /// Continue the run recorded in REC.mcap from its end, with N, ν, lattice and seed taken
    /// from it: exactly (the collisions are those the recorded run would have gone on with)
    /// when the file ends with an engine checkpoint, as every completed or interrupted recording
    /// does; else, with a note, afresh from its last snapshot. The new recording (--record)
    /// names its parent and the event index it starts at; event indices and times go on from
    /// the parent's.
    #[arg(long, value_name = "REC.mcap", conflicts_with_all = ["n", "nu", "lattice", "cells", "seed"])]
    pub resume: Option<PathBuf>,
    /// With --resume: branch instead of continuing: REC's last positions with Maxwell–Boltzmann
    /// velocities drawn afresh from seed S (zero momentum, kinetic energy N k_BT), an independent
    /// equilibrium trajectory of the same configuration. With --trajectories K --record-dir DIR:
    /// K branches, seeds S … S+K−1 (a dense state equilibrated once, K trajectories from it).
    #[arg(long, value_name = "S", requires = "resume")]
    pub branch_seed: Option<u64>,
    /// Measurement length in collisions per disk.
    #[arg(long = "collisions-per-disk", value_name = "C", default_value_t = DEFAULT_MEASURE_PER_DISK, value_parser = positive, conflicts_with_all = ["time_te", "time_abs"], allow_negative_numbers = true)]
    pub measure_per_disk: f64,
    /// Measurement length in Enskog mean free times t_E (instead of --collisions-per-disk).
    #[arg(long = "time", value_name = "T_E", value_parser = positive, conflicts_with = "time_abs", allow_negative_numbers = true)]
    pub time_te: Option<f64>,
    /// Measurement length in absolute simulated time (instead of --collisions-per-disk).
    #[arg(long = "time-abs", value_name = "T", value_parser = positive, allow_negative_numbers = true)]
    pub time_abs: Option<f64>,
    /// Sample interval of the measurement phase, in Enskog mean free times t_E.
    #[arg(long = "sample-dt", value_name = "T_E", default_value_t = DEFAULT_SAMPLE_DT_TE, value_parser = positive, conflicts_with = "sample_dt_abs", allow_negative_numbers = true)]
    pub sample_dt_te: f64,
    /// Sample interval of the measurement phase, in absolute simulated time.
    #[arg(long = "sample-dt-abs", value_name = "T", value_parser = positive, allow_negative_numbers = true)]
    pub sample_dt_abs: Option<f64>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Record every collision of the run into this MCAP file (a bare file name goes into
    /// recordings/).
    #[arg(long, value_name = "FILE.mcap", group = "recording")]
    pub record: Option<PathBuf>,
    /// With --trajectories K: record each trajectory into this folder, as seed-S.mcap.
    #[arg(long, value_name = "DIR", group = "recording")]
    pub record_dir: Option<PathBuf>,
    /// When recording: also a full snapshot every this many Enskog mean free times t_E.
    #[arg(long = "snapshot-every", value_name = "T_E", value_parser = positive, requires = "recording", conflicts_with = "snapshot_every_abs", allow_negative_numbers = true)]
    pub snapshot_every_te: Option<f64>,
    /// When recording: also a full snapshot every this much absolute simulated time.
    #[arg(long = "snapshot-every-abs", value_name = "T", value_parser = positive, requires = "recording", allow_negative_numbers = true)]
    pub snapshot_every_abs: Option<f64>,
    /// When recording: record the equilibration phase too.
    #[arg(long, requires = "recording")]
    pub record_equilibration: bool,
    /// Run this many independent trajectories (seeds S … S+K−1) in parallel, one recording each
    /// in the --record-dir folder.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub trajectories: u32,
    /// When recording: replace an existing --record file, or record into a --record-dir folder
    /// that is not empty (its seed-S.mcap files of these seeds are replaced, each only by a
    /// trajectory that reached its measurement phase).
    #[arg(long, requires = "recording")]
    pub force: bool,
    /// When recording: target uncompressed size of the file's chunks, in bytes.
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_CHUNK_SIZE, value_parser = chunk_size, requires = "recording")]
    pub chunk_size: u64,
    /// Run even when the memory estimate exceeds what the machine has available (MemAvailable
    /// in /proc/meminfo; the check is Linux only).
    #[arg(long)]
    pub allow_large: bool,
    /// Stream the run live to a Rerun viewer spawned from `rerun` on PATH (as `helfand view`:
    /// disks coloured by ψ₆, collisions, Ψ₆, Z; needs a build with `--features viz`, a display
    /// and a GPU).
    #[arg(long, group = "viewing")]
    pub view: bool,
    /// Stream the run live to a running Rerun viewer or server at this gRPC URL instead, e.g.
    /// rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "URL", group = "viewing")]
    pub view_connect: Option<String>,
    /// What the live view's disk colours show: ψ₆ or the local packing fraction (as `view
    /// --colour`).
    #[arg(long = "view-colour", value_enum, default_value_t = crate::shared::ViewColour::Psi6, requires = "viewing")]
    pub view_colour: crate::shared::ViewColour,
    /// Frame interval of the live view, in Enskog mean free times t_E [default: 2].
    #[arg(long = "view-every", value_name = "T_E", value_parser = positive, requires = "viewing", conflicts_with = "view_every_abs", allow_negative_numbers = true)]
    pub view_every_te: Option<f64>,
    /// Frame interval of the live view, in absolute simulated time.
    #[arg(long, value_name = "T", value_parser = positive, requires = "viewing", allow_negative_numbers = true)]
    pub view_every_abs: Option<f64>,
    /// With --resume: the state the run starts from (set from the recording, not a flag).
    #[arg(skip)]
    pub start: RunStart,
    /// With --resume: the parent named in the new recording's run description.
    #[arg(skip)]
    pub parent: Option<ParentRun>,
}

impl SimulateArgs {
    /// The equilibration in collisions per disk: as given, else the default (none for a resumed
    /// run, whose parent was equilibrated).
    pub fn equilibrate(&self) -> f64 {
        let default = if self.resume.is_some() {
            0.0
        } else {
            DEFAULT_EQUILIBRATE_PER_DISK
        };
        self.equilibrate_per_disk.unwrap_or(default)
    }

    pub fn config(&self, seed: u64) -> SystemConfig {
        SystemConfig {
            n: self.n,
            nu: self.nu,
            lattice: self.lattice,
            seed,
            cells: self.cells,
        }
    }

    fn measure(&self) -> RunLength {
        match (self.time_te, self.time_abs) {
            (Some(t_te), _) => RunLength::enskog_times(t_te),
            (None, Some(t)) => RunLength::Time(Interval::Absolute(t)),
            (None, None) => RunLength::CollisionsPerDisk(self.measure_per_disk),
        }
    }

    /// The sample interval in the unit it was given in (`--sample-dt` or `--sample-dt-abs`).
    pub fn sample_dt(&self) -> Interval {
        match self.sample_dt_abs {
            Some(dt) => Interval::Absolute(dt),
            None => Interval::EnskogTimes(self.sample_dt_te),
        }
    }

    /// The snapshot interval in absolute time (what the recorder takes), if one was given.
    pub fn snapshot_every_abs(&self) -> Option<f64> {
        let every = match (self.snapshot_every_te, self.snapshot_every_abs) {
            (Some(t_te), _) => Interval::EnskogTimes(t_te),
            (None, Some(t)) => Interval::Absolute(t),
            (None, None) => return None,
        };
        Some(every.absolute(Clock::t_e_at(self.nu)))
    }

    /// The run of one seed, recorded into `record` if given (a path used as given).
    pub fn spec(&self, seed: u64, record: Option<&Path>) -> RunSpec {
        let spec = RunSpec::new(
            self.config(seed),
            self.equilibrate(),
            self.measure(),
            Some(self.sample_dt()),
        )
        .starting_from(self.start.clone());
        match record {
            Some(path) => spec.recorded(
                path,
                RecordOptions {
                    record_equilibration: self.record_equilibration,
                    snapshot_every: self.snapshot_every_abs(),
                    sink: SinkOptions {
                        chunk_size: self.chunk_size,
                        overwrite: self.force,
                        ..SinkOptions::default()
                    },
                    parent: self.parent.clone(),
                    ..RecordOptions::default()
                },
            ),
            None => spec,
        }
    }
}

/// Runs one trajectory with a progress bar (if asked) and the SIGINT observer.
/// Refuses, before anything is allocated, runs whose estimated memory (`concurrent` of them at
/// once) exceeds what the machine has available, unless --allow-large.
fn check_memory(args: &SimulateArgs, spec: &RunSpec, concurrent: usize) -> Result<()> {
    if args.allow_large {
        return Ok(());
    }
    // an invalid configuration is reported by the run itself, with its flag names
    let Ok(one) = spec.estimated_memory_bytes() else {
        return Ok(());
    };
    let needed = one.saturating_mul(concurrent as u64);
    helfand_study::check_memory(needed, helfand_study::available_memory_bytes())
        .map_err(crate::args::memory_hint)
}

fn run_spec(spec: &RunSpec, show_progress: bool, live: &mut live::Live) -> Result<RunReport> {
    let stop = crate::shared::stop_flag()?;
    let plan = &spec.plan;
    let goal = match plan.measure {
        Measure::Collisions(c) => Goal::Collisions(c + plan.equilibrate_collisions),
        Measure::Time(t) => Goal::Time(t),
    };
    let mut progress = show_progress.then(|| Progress::new(goal));
    run_one(spec, &mut ((StopOnFlag::new(&stop), &mut progress), live)).map_err(cli_error)
}

fn report_json(r: &RunReport, parent: Option<&ParentRun>) -> serde_json::Value {
    let (config, plan, m) = (&r.config, &r.plan, &r.measurements);
    json!({
        "n": config.n,
        "nu": config.nu,
        "seed": config.seed,
        "lattice": config.lattice.name(),
        "box": r.box_size,
        "equilibration_collisions": plan.equilibrate_collisions,
        "collisions": m.collisions,
        "time": m.duration,
        "measurement_start": r.outcome.measurement_start,
        "collision_rate_per_disk": m.collision_rate_per_disk,
        "z_virial": m.z_virial,
        "z_virial_stderr": m.z_virial_stderr,
        "z_from_collision_rate": m.z_from_collision_rate,
        "z_from_collision_rate_stderr": m.z_from_collision_rate_stderr,
        "z_difference_stderr": m.z_difference_stderr,
        "pressure_tensor": tensor(m.pressure_tensor),
        "pressure_tensor_kinetic": tensor(m.pressure_tensor_kinetic),
        "pressure_tensor_collisional": tensor(m.pressure_tensor_collisional),
        "temperature": m.temperature,
        "momentum": m.momentum,
        "energy_drift_relative": m.energy_drift_relative,
        "enskog": {
            "z": m.enskog.z,
            "g2": m.enskog.g2,
            "collision_rate_per_disk": m.enskog.collision_rate_per_disk,
            "mean_free_time": m.enskog.mean_free_time,
        },
        "block_time": m.block_time,
        "wall_seconds": r.wall_seconds,
        "collisions_per_second": r.collisions_per_second(),
        "interrupted": r.interrupted(),
        "recording": r.recording.as_ref().map(crate::shared::summary_json),
        "resumed_from": parent,
    })
}

pub fn run(mut args: SimulateArgs) -> Result<ExitCode> {
    // the handler first, so that a SIGINT at any later moment stops the run cleanly
    crate::shared::stop_flag()?;
    resume::prepare(&mut args)?;
    limits::check(&args)?;
    if args.trajectories > 1 {
        if args.view || args.view_connect.is_some() {
            bail!("--view and --view-connect show one run; they do not go with --trajectories");
        }
        return run_many(&args);
    }
    if let Some(dir) = &args.record_dir {
        bail!(
            "--record-dir {} is for --trajectories K >= 2; record one run with --record FILE.mcap",
            dir.display()
        );
    }
    let path = args
        .record
        .as_deref()
        .map(crate::shared::resolve_path)
        .transpose()?;
    let spec = args.spec(args.seed, path.as_deref());
    check_memory(&args, &spec, 1)?;
    // without the viz feature the live view is `()`, the engine's "observes nothing"
    #[cfg_attr(not(feature = "viz"), allow(clippy::let_unit_value))]
    let mut live = live::live_view(&args)?;
    let run = run_spec(&spec, true, &mut live)?;
    // what the viewer did not receive is an error, reported after the run's results
    let viewed = live::finish(live);
    if args.json {
        println!("{}", report_json(&run, args.parent.as_ref()));
    } else {
        if let Some(p) = &args.parent {
            println!("{}", resumed_line(p));
        }
        print_table(&run);
        if let Some(r) = &run.recording {
            println!(
                "recorded {} collisions into {} ({} bytes, {:.2} bytes/collision)",
                r.end.events,
                r.path.display(),
                r.bytes,
                r.bytes_per_collision()
            );
        }
    }
    viewed?;
    if run.interrupted() {
        match &run.recording {
            _ if run.outcome.measured_collisions == 0 => eprintln!(
                "interrupted during the equilibration ({} collisions): nothing was measured",
                run.total_collisions
            ),
            Some(r) => eprintln!(
                "interrupted: the run stopped early; {} is complete with {} collisions",
                r.path.display(),
                r.end.events
            ),
            None => eprintln!(
                "interrupted: the run stopped early; the measurements above cover {} collisions",
                run.measurements.collisions
            ),
        }
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// `--trajectories K`: seeds S … S+K−1 in parallel over the machine's cores, one recording each
/// in the `--record-dir` folder.
fn run_many(args: &SimulateArgs) -> Result<ExitCode> {
    let Some(dir) = &args.record_dir else {
        match &args.record {
            Some(file) => bail!(
                "--record {} names one file; --trajectories {} records into a folder: use --record-dir DIR",
                file.display(),
                args.trajectories
            ),
            None => bail!(
                "--trajectories {} needs --record-dir DIR for the recordings",
                args.trajectories
            ),
        }
    };
    let dir = crate::shared::resolve_dir(dir)?;
    // recordings of another run in the same folder would be analysed as trajectories of this one
    let not_empty = std::fs::read_dir(&dir)
        .with_context(|| format!("cannot read folder {}", dir.display()))?
        .next()
        .is_some();
    if not_empty && !args.force {
        bail!(
            "--record-dir {} is not empty; record into a new folder, or pass --force to add to it (replacing its seed-S.mcap files of these seeds)",
            dir.display()
        );
    }
    let seeds: Vec<u64> = (0..args.trajectories as u64)
        .map(|k| args.seed.checked_add(k))
        .collect::<Option<_>>()
        .context("--seed + --trajectories overflows")?;
    // `--force` replaces seed-S.mcap files: never the recording the branches start from
    // (also under another name: a hard link or a bind mount of it)
    if let Some(parent) = args.resume.as_deref().map(crate::shared::find_recording) {
        for &seed in &seeds {
            let path = dir.join(format!("seed-{seed}.mcap"));
            if helfand_record::same_file(&path, &parent) {
                bail!(
                    "--record-dir {}: {} is the recording being resumed; branch into another folder",
                    dir.display(),
                    path.display()
                );
            }
        }
    }
    // every trajectory has the same size; as many run at once as rayon has threads
    let concurrent = rayon::current_num_threads().min(seeds.len());
    check_memory(
        args,
        &args.spec(args.seed, Some(&dir.join("estimate"))),
        concurrent,
    )?;
    let stop = crate::shared::stop_flag()?;
    let runs: Vec<Result<Option<RunReport>>> = seeds
        .par_iter()
        .map(|&seed| {
            // after SIGINT/SIGTERM no trajectory starts: the batch stops with the running ones
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                return Ok(None);
            }
            let path = dir.join(format!("seed-{seed}.mcap"));
            // recorded under a hidden staging name (not *.mcap) and moved to seed-S.mcap only
            // when it measured: with --force, a run stopped before measuring must not have
            // replaced the folder's earlier seed-S.mcap by a file that is then deleted
            let staging = dir.join(format!(".seed-{seed}.mcap.run-{}", std::process::id()));
            let mut run = run_spec(
                &args.spec(seed, Some(&staging)),
                false,
                &mut Default::default(),
            )
            .map_err(|e| {
                // the user asked for seed-S.mcap: name it, not the staging name (which never
                // exists: the writer's own temporary file, named for `recover`, holds the data)
                let writing = |p: &Path| format!("writing {}: ", p.display());
                let mut parts: Vec<String> = Vec::new();
                for cause in e.chain() {
                    let part = cause
                        .to_string()
                        .replace(&writing(&staging), &writing(&path));
                    if !parts.iter().any(|p| p.contains(&part)) {
                        parts.push(part);
                    }
                }
                anyhow::anyhow!("{}", parts.join(": "))
            })
            .with_context(|| format!("trajectory with seed {seed}"))?;
            if run.outcome.measured_collisions > 0 {
                if let Some(r) = &mut run.recording {
                    std::fs::rename(&staging, &path).with_context(|| {
                        format!("cannot rename {} to {}", staging.display(), path.display())
                    })?;
                    r.path = path.clone();
                }
            }
            if run.outcome.measured_collisions == 0 {
                // a recording without a measurement phase would make `analyse DIR` fail: none
                // is kept (with --record-equilibration, its equilibration is lost)
                if let Some(r) = &run.recording {
                    std::fs::remove_file(&r.path)
                        .with_context(|| format!("cannot remove {}", r.path.display()))?;
                }
                if !args.json {
                    eprintln!("seed {seed}: stopped before measuring, no recording kept");
                }
            } else if !args.json {
                eprintln!(
                    "seed {seed}: {} collisions, Z = {:.5} -> {}",
                    run.measurements.collisions,
                    run.measurements.z_virial,
                    path.display()
                );
            }
            Ok(Some(run))
        })
        .collect();
    let runs: Vec<Option<RunReport>> = runs.into_iter().collect::<Result<_>>()?;
    let not_started: Vec<u64> = seeds
        .iter()
        .zip(&runs)
        .filter(|(_, r)| r.is_none())
        .map(|(&seed, _)| seed)
        .collect();
    let runs: Vec<RunReport> = runs.into_iter().flatten().collect();
    // a run interrupted before its measurement phase measured nothing (its Z is NaN) and its
    // recording holds no measurement phase: it is left out of the mean and named
    let unmeasured: Vec<u64> = runs
        .iter()
        .filter(|r| r.outcome.measured_collisions == 0)
        .map(|r| r.config.seed)
        .collect();
    let z: Vec<f64> = runs
        .iter()
        .filter(|r| r.outcome.measured_collisions > 0)
        .map(|r| r.measurements.z_virial)
        .collect();
    let k = z.len() as f64;
    let mean = (k > 0.0).then(|| z.iter().sum::<f64>() / k);
    let se = mean.filter(|_| k >= 2.0).map(|mean| {
        (z.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1.0) / k).sqrt()
    });
    if args.json {
        let value = json!({
            "trajectories": runs.len(),
            "trajectories_not_started": not_started.len(),
            "trajectories_measured": z.len(),
            "record_dir": dir.display().to_string(),
            "z_virial_mean": mean,
            "z_virial_stderr_over_trajectories": se,
            "runs": runs.iter().map(|r| report_json(r, args.parent.as_ref())).collect::<Vec<_>>(),
        });
        println!("{value}");
    } else {
        println!(
            "{} trajectories of N = {}, nu = {} recorded in {}",
            runs.len(),
            args.n,
            args.nu,
            dir.display()
        );
        match (mean, se) {
            (Some(mean), Some(se)) => {
                println!(
                    "Z (virial) over {} trajectories: {mean:.5} ± {se:.5}",
                    z.len()
                )
            }
            (Some(mean), None) => println!("Z (virial) of the one measured trajectory: {mean:.5}"),
            (None, _) => println!("no measurements: every run was interrupted before measuring"),
        }
        if unmeasured.is_empty() {
            println!("analyse them with: helfand analyse {}", dir.display());
        }
    }
    if runs.iter().any(RunReport::interrupted) || !not_started.is_empty() {
        eprintln!("interrupted: the runs stopped early; every recording kept is complete");
        if !not_started.is_empty() {
            eprintln!(
                "{} of the {} trajectories were not started (no recording of their seeds)",
                not_started.len(),
                seeds.len()
            );
        }
        if !unmeasured.is_empty() {
            let seeds: Vec<String> = unmeasured.iter().map(u64::to_string).collect();
            eprintln!(
                "seeds {} stopped before their measurement phase: no recording of them was kept",
                seeds.join(", ")
            );
        }
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

fn resumed_line(p: &ParentRun) -> String {
    let how = match p.continuation {
        helfand_record::Continuation::Checkpoint => "its exact continuation",
        helfand_record::Continuation::Snapshot => "afresh from its last snapshot",
        helfand_record::Continuation::Branch => "a branch: its last positions, new velocities",
    };
    format!(
        "resumed from {} at event {}, t = {}: {how}",
        p.file, p.event_index, p.time
    )
}

fn tensor(p: [f64; 3]) -> serde_json::Value {
    json!({ "xx": p[0], "yy": p[1], "xy": p[2] })
}

fn pm(value: f64, err: Option<f64>) -> String {
    match err {
        Some(e) => format!("{value:.5} ± {e:.5}"),
        None => format!("{value:.5} (too short for an error bar)"),
    }
}

fn print_table(run: &RunReport) {
    let (config, plan, m, box_size) = (&run.config, &run.plan, &run.measurements, run.box_size);
    let e = &m.enskog;
    println!(
        "helfand simulate: N = {}, nu = {}, {} lattice, seed {}",
        config.n, config.nu, config.lattice, config.seed
    );
    println!(
        "box {:.4} x {:.4}, equilibration {} collisions, sample interval {} ({} t_E)",
        box_size[0],
        box_size[1],
        plan.equilibrate_collisions,
        helfand_engine::text::fixed(plan.sample_dt.unwrap_or(f64::NAN), 4),
        // as given when given in t_E; an absolute interval divided once
        match run.sample {
            Some(Interval::EnskogTimes(dt_te)) => crate::shared::shortest(dt_te),
            Some(sample) => crate::shared::shortest_12(sample.in_te(m.enskog.mean_free_time)),
            None => "no".to_string(),
        }
    );
    println!();
    if run.interrupted() && run.outcome.measured_collisions == 0 {
        // the measurement phase never ran: no table of NaNs
        println!("no measurements: the run was interrupted before the measurement phase");
        return;
    }
    println!(
        "{:<28} {:<34} Enskog (Henderson g2)",
        "quantity", "measured"
    );
    let row = |name: &str, measured: String, theory: String| {
        println!("{name:<28} {measured:<34} {theory}");
    };
    row("collisions", m.collisions.to_string(), String::new());
    row("time", format!("{:.5}", m.duration), String::new());
    row(
        "collision rate per disk",
        format!("{:.5}", m.collision_rate_per_disk),
        format!("{:.5}", e.collision_rate_per_disk),
    );
    row(
        "Z (virial)",
        pm(m.z_virial, m.z_virial_stderr),
        format!("{:.5}", e.z),
    );
    row(
        "Z (collision rate)",
        pm(m.z_from_collision_rate, m.z_from_collision_rate_stderr),
        format!("{:.5}", e.z),
    );
    let p = m.pressure_tensor;
    row(
        "pressure P_xx P_yy P_xy",
        format!("{:.5} {:.5} {:.2e}", p[0], p[1], p[2]),
        format!("{:.5}", e.z * 4.0 * config.nu / std::f64::consts::PI),
    );
    row("temperature", format!("{:.12}", m.temperature), "1".into());
    row(
        "momentum",
        format!("{:.1e} {:.1e}", m.momentum[0], m.momentum[1]),
        "0".into(),
    );
    row(
        "relative energy drift",
        format!("{:.1e}", m.energy_drift_relative),
        "0".into(),
    );
    println!();
    println!(
        "{} collisions in {:.3} s: {:.3} M collisions/s",
        run.total_collisions,
        run.wall_seconds,
        run.collisions_per_second() / 1e6
    );
}
