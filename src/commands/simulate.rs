//! `helfand simulate`: one run, online measurements, a table or JSON on stdout.

use crate::args::{non_negative, positive};
use crate::progress::{Goal, Progress};
use anyhow::{bail, Context, Result};
use clap::Args;
use helfand_engine::measure::{Measurements, OnlineMeasurements};
use helfand_engine::{
    collisions_for, theory::Enskog, Lattice, Measure, RunPlan, Simulation, SystemConfig,
};
use helfand_record::RecordingStats;
use rayon::prelude::*;
use serde_json::json;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug, Clone)]
pub struct SimulateArgs {
    /// Number of disks.
    #[arg(long, default_value_t = 1024, allow_negative_numbers = true)]
    pub n: usize,
    /// Packing fraction ν = N π σ² / (4 V).
    #[arg(long, default_value_t = 0.5, value_parser = positive, allow_negative_numbers = true)]
    pub nu: f64,
    /// Initial lattice: square (ν < π/4) or triangular (ν < π/(2√3)).
    #[arg(long, default_value = "square")]
    pub lattice: Lattice,
    /// Seed of the velocity generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Equilibration length in collisions per disk (each collision counts for both disks).
    #[arg(long, default_value_t = 100.0, value_parser = non_negative, allow_negative_numbers = true)]
    pub equilibrate: f64,
    /// Measurement length in collisions per disk [default: 1000].
    #[arg(long, value_parser = positive, conflicts_with = "time", allow_negative_numbers = true)]
    pub collisions_per_disk: Option<f64>,
    /// Measurement length in simulated time (units of σ √(m / k_BT)).
    #[arg(long, value_parser = positive, allow_negative_numbers = true)]
    pub time: Option<f64>,
    /// Sample interval of the measurement phase, in Enskog mean free times t_E.
    #[arg(long, default_value_t = 1.0, value_parser = positive, allow_negative_numbers = true)]
    pub sample_dt: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Record every collision into this MCAP file (a bare file name goes into recordings/).
    #[arg(long, value_name = "PATH.mcap")]
    pub record: Option<std::path::PathBuf>,
    /// With --record: also a full snapshot every T of simulated time.
    #[arg(long, value_name = "T", value_parser = positive, requires = "record", allow_negative_numbers = true)]
    pub snapshot_every: Option<f64>,
    /// With --record: record the equilibration phase too.
    #[arg(long, requires = "record")]
    pub record_equilibration: bool,
    /// Run this many independent trajectories (seeds S … S+K−1) in parallel, one recording each
    /// in the --record folder.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub trajectories: u32,
    /// With --record: target uncompressed size of the file's chunks, in bytes.
    #[arg(long, value_name = "BYTES", default_value_t = 1 << 20, requires = "record")]
    pub chunk_size: u64,
}

impl SimulateArgs {
    pub fn config(&self) -> SystemConfig {
        SystemConfig {
            n: self.n,
            nu: self.nu,
            lattice: self.lattice,
            seed: self.seed,
        }
    }

    pub fn plan(&self) -> RunPlan {
        let measure = match self.time {
            Some(t) => Measure::Time(t),
            None => Measure::Collisions(collisions_for(
                self.collisions_per_disk.unwrap_or(1000.0),
                self.n,
            )),
        };
        RunPlan {
            equilibrate_collisions: collisions_for(self.equilibrate, self.n),
            measure,
            sample_dt: Some(self.sample_dt * Enskog::henderson(self.nu).mean_free_time),
        }
    }
}

/// One finished run.
struct Finished {
    config: SystemConfig,
    plan: RunPlan,
    box_size: [f64; 2],
    measurement_start: f64,
    m: Measurements,
    recording: Option<RecordingStats>,
    interrupted: bool,
    wall: f64,
    total_collisions: u64,
}

impl Finished {
    fn speed(&self) -> f64 {
        self.total_collisions as f64 / self.wall
    }

    fn json(&self) -> serde_json::Value {
        let (config, plan, m) = (&self.config, &self.plan, &self.m);
        json!({
            "n": config.n,
            "nu": config.nu,
            "seed": config.seed,
            "lattice": config.lattice.name(),
            "box": self.box_size,
            "equilibration_collisions": plan.equilibrate_collisions,
            "collisions": m.collisions,
            "time": m.duration,
            "measurement_start": self.measurement_start,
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
            "wall_seconds": self.wall,
            "collisions_per_second": self.speed(),
            "recording": self.recording.as_ref().map(super::record::summary_json),
        })
    }
}

/// Runs one trajectory with the given seed, recording into `record` if given.
fn run_one(
    args: &SimulateArgs,
    seed: u64,
    record: Option<&Path>,
    show_progress: bool,
) -> Result<Finished> {
    let config = SystemConfig {
        seed,
        ..args.config()
    };
    let plan = args.plan();
    let mut sim = Simulation::new(&config)?;
    let goal = match plan.measure {
        Measure::Collisions(c) => Goal::Collisions(c + plan.equilibrate_collisions),
        Measure::Time(t) => Goal::Time(t),
    };
    let mut progress = show_progress.then(|| Progress::new(goal, sim.state()));
    let mut measurements = OnlineMeasurements::new(config.nu);
    let mut recorder = match record {
        Some(path) => Some(super::record::start(
            path,
            &config,
            &plan,
            sim.state().box_size(),
            args.snapshot_every,
            args.record_equilibration,
            args.chunk_size,
        )?),
        None => None,
    };
    let started = Instant::now();
    let outcome = helfand_engine::run(
        &mut sim,
        &plan,
        &mut ((&mut measurements, &mut progress), &mut recorder),
    )?;
    let interrupted = recorder.as_ref().is_some_and(|r| r.interrupted());
    let recording = recorder.map(|r| r.finish()).transpose()?;
    Ok(Finished {
        m: measurements.report(sim.state()),
        box_size: sim.state().box_size(),
        measurement_start: outcome.measurement_start,
        total_collisions: sim.state().collisions(),
        wall: started.elapsed().as_secs_f64(),
        config,
        plan,
        recording,
        interrupted,
    })
}

pub fn run(args: SimulateArgs) -> Result<ExitCode> {
    if args.trajectories > 1 {
        return run_many(&args);
    }
    let run = run_one(&args, args.seed, args.record.as_deref(), true)?;
    if args.json {
        println!("{}", run.json());
    } else {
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
    if let (true, Some(r)) = (run.interrupted, &run.recording) {
        eprintln!(
            "interrupted: the run stopped early; {} is complete with {} collisions",
            r.path.display(),
            r.end.events
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// `--trajectories K`: seeds S … S+K−1 in parallel over the machine's cores, one recording each
/// in the `--record` folder.
fn run_many(args: &SimulateArgs) -> Result<ExitCode> {
    let Some(dir) = &args.record else {
        bail!(
            "--trajectories {} needs --record FOLDER for the recordings",
            args.trajectories
        );
    };
    let dir = super::record::resolve_dir(dir)?;
    let seeds: Vec<u64> = (0..args.trajectories as u64)
        .map(|k| args.seed.checked_add(k))
        .collect::<Option<_>>()
        .context("--seed + --trajectories overflows")?;
    let runs: Vec<Result<Finished>> = seeds
        .par_iter()
        .map(|&seed| {
            let path = dir.join(format!("seed-{seed}.mcap"));
            let run = run_one(args, seed, Some(&path), false)
                .with_context(|| format!("trajectory with seed {seed}"))?;
            if !args.json {
                eprintln!(
                    "seed {seed}: {} collisions, Z = {:.5} -> {}",
                    run.m.collisions,
                    run.m.z_virial,
                    path.display()
                );
            }
            Ok(run)
        })
        .collect();
    let runs: Vec<Finished> = runs.into_iter().collect::<Result<_>>()?;
    let z: Vec<f64> = runs.iter().map(|r| r.m.z_virial).collect();
    let k = z.len() as f64;
    let mean = z.iter().sum::<f64>() / k;
    let se = (z.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1.0) / k).sqrt();
    if args.json {
        let value = json!({
            "trajectories": runs.len(),
            "record_dir": dir.display().to_string(),
            "z_virial_mean": mean,
            "z_virial_stderr_over_trajectories": se,
            "runs": runs.iter().map(Finished::json).collect::<Vec<_>>(),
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
        println!("Z (virial) over trajectories: {mean:.5} ± {se:.5}");
        println!("analyse them with: helfand analyse {}", dir.display());
    }
    if runs.iter().any(|r| r.interrupted) {
        eprintln!("interrupted: the runs stopped early; every recording is complete");
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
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

fn print_table(run: &Finished) {
    let (config, plan, m, box_size) = (&run.config, &run.plan, &run.m, run.box_size);
    let e = &m.enskog;
    println!(
        "helfand simulate: N = {}, nu = {}, {} lattice, seed {}",
        config.n, config.nu, config.lattice, config.seed
    );
    println!(
        "box {:.4} x {:.4}, equilibration {} collisions, sample interval {:.4}",
        box_size[0],
        box_size[1],
        plan.equilibrate_collisions,
        plan.sample_dt.unwrap_or(f64::NAN)
    );
    println!();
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
        run.wall,
        run.speed() / 1e6
    );
}
