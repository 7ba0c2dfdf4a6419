//! `helfand bench record`: what recording every collision costs (simulation throughput with and
//! without the recorder), bytes per collision on disk, and the streamed read rate.

use crate::args::cli_error;
use crate::shared::resolve_path;
use anyhow::Result;
use clap::Args;
use helfand_engine::{Clock, Interval, Lattice, Limit, Measure, RunPlan, Simulation, SystemConfig};
use helfand_record::{thread_cpu_seconds, EndReason, RecordOptions, Recorder, Recording};
use helfand_study::DEFAULT_SAMPLE_DT_TE;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchRecordArgs {
    #[arg(long, default_value_t = 10_000)]
    pub n: usize,
    #[arg(long, default_value_t = 0.5)]
    pub nu: f64,
    /// Collisions per disk to time (after 20 per disk of warm-up).
    #[arg(long, default_value_t = 200.0, value_parser = crate::args::positive)]
    pub collisions_per_disk: f64,
    /// Timed repetitions of each variant (the best is reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
    /// Where the benchmark recording goes (deleted afterwards unless --keep).
    #[arg(long, default_value = "bench-record.mcap")]
    pub out: PathBuf,
    #[arg(long)]
    pub keep: bool,
    /// Replace an existing --out file (which is deleted afterwards unless --keep).
    #[arg(long)]
    pub force: bool,
    /// Only measure the streamed read rate of this existing recording.
    #[arg(long, value_name = "FILE")]
    pub read: Option<PathBuf>,
    /// zstd level of the chunks.
    #[arg(long, default_value_t = helfand_record::DEFAULT_COMPRESSION_LEVEL)]
    pub level: u32,
}

/// Streams every batch of a recording, touching every event; returns (events, seconds).
fn read_rate(path: &std::path::Path) -> Result<(u64, f64)> {
    let t = Instant::now();
    let recording = Recording::open(path)?;
    let (mut events, mut checksum) = (0u64, 0.0f64);
    for b in recording.batches()? {
        let b = b?;
        events += b.len() as u64;
        checksum +=
            b.time.last().copied().unwrap_or(0.0) + b.dv_factor.first().copied().unwrap_or(0.0);
    }
    std::hint::black_box(checksum);
    Ok((events, t.elapsed().as_secs_f64()))
}

pub fn run(args: BenchRecordArgs) -> Result<ExitCode> {
    if let Some(path) = &args.read {
        let mut best = f64::INFINITY;
        let mut events = 0;
        for _ in 0..args.repeat {
            let (e, secs) = read_rate(path)?;
            events = e;
            best = best.min(secs);
        }
        println!(
            "read {events} collisions in {best:.3} s: {:.1} M collisions/s",
            events as f64 / best / 1e6
        );
        return Ok(ExitCode::SUCCESS);
    }
    let config = SystemConfig {
        n: args.n,
        nu: args.nu,
        lattice: Lattice::Triangular,
        seed: 1,
        cells: None,
    };
    super::check_timed(args.collisions_per_disk, args.n)?;
    let timed = (args.collisions_per_disk * args.n as f64 / 2.0) as u64;
    let plan = RunPlan {
        equilibrate_collisions: 0,
        measure: Measure::Collisions(timed),
        // the sampling of `simulate --record`
        sample_dt: Some(
            Interval::EnskogTimes(DEFAULT_SAMPLE_DT_TE).absolute(Clock::t_e_at(args.nu)),
        ),
    };
    let path = resolve_path(&args.out)?;
    // the benchmark deletes its file afterwards: it must not be someone's recording
    crate::output::check_output(&path, "--out", &[], args.force)?;
    let fresh = || -> Result<Simulation> {
        let mut sim = Simulation::new(&config).map_err(cli_error)?;
        sim.advance(Limit::Collisions(20 * args.n as u64 / 2), None, &mut ())?;
        Ok(sim)
    };
    // best of `repeat` for each: wall time and the simulation thread's CPU time
    let (mut base, mut with) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::INFINITY, f64::INFINITY),
    );
    let mut writer_cpu = f64::INFINITY;
    let mut stats = None;
    let cpu = || thread_cpu_seconds().unwrap_or(f64::NAN);
    for _ in 0..args.repeat {
        let mut sim = fresh()?;
        let (t, c) = (Instant::now(), cpu());
        helfand_engine::run(&mut sim, &plan, &mut ())?;
        base.0 = base.0.min(t.elapsed().as_secs_f64());
        base.1 = base.1.min(cpu() - c);

        let mut sim = fresh()?;
        let (t, c) = (Instant::now(), cpu());
        let mut rec = Recorder::create(
            &path,
            &config,
            &plan,
            sim.state().box_size(),
            RecordOptions {
                sink: helfand_record::SinkOptions {
                    compression_level: args.level,
                    // checked above; every repetition replaces the previous one's file
                    overwrite: true,
                    ..Default::default()
                },
                ..Default::default()
            },
        )?;
        let outcome = helfand_engine::run(&mut sim, &plan, &mut rec)?;
        let s = rec.finish(EndReason::of_run(&outcome))?;
        with.0 = with.0.min(t.elapsed().as_secs_f64());
        with.1 = with.1.min(cpu() - c);
        writer_cpu = writer_cpu.min(s.writer_cpu_seconds.unwrap_or(f64::NAN));
        stats = Some(s);
    }
    let stats = stats.expect("at least one repetition");
    // streamed read: every batch decoded, every event touched
    let (events, read) = read_rate(&path)?;
    let recording = Recording::open(&path)?;
    let t = Instant::now();
    let report = helfand_record::verify(&recording)?;
    let verify_secs = t.elapsed().as_secs_f64();
    let ns = |secs: f64| secs / timed as f64 * 1e9;
    println!("| N | nu | collisions | sim only M/s | recording M/s | throughput loss | sim thread ns/collision (alone, recording) | writer thread ns/collision | bytes/collision | read M collisions/s | verify M collisions/s |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {} | {} | {} | {:.3} | {:.3} | {:.1} % | {:.0}, {:.0} (+{:.1} %) | {:.0} | {:.2} | {:.1} | {:.1} |",
        args.n,
        args.nu,
        timed,
        timed as f64 / base.0 / 1e6,
        timed as f64 / with.0 / 1e6,
        100.0 * (1.0 - base.0 / with.0),
        ns(base.1),
        ns(with.1),
        100.0 * (with.1 / base.1 - 1.0),
        ns(writer_cpu),
        stats.bytes_per_collision(),
        events as f64 / read / 1e6,
        report.events as f64 / verify_secs / 1e6,
    );
    if !args.keep {
        let _ = std::fs::remove_file(&path);
    }
    Ok(ExitCode::SUCCESS)
}
