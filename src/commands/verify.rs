//! `helfand verify FILE`: replays a recording and checks every collision.

use anyhow::Result;
use clap::Args;
use helfand_record::{verify, Recording};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
}

pub fn run(args: VerifyArgs) -> Result<ExitCode> {
    let started = Instant::now();
    let rec = Recording::open(crate::shared::find_recording(&args.file))?;
    let r = verify(&rec)?;
    println!(
        "ok: {} collisions replayed, {} later snapshots and {} measurements matched ({:.2} s)",
        r.events,
        r.snapshots_compared,
        r.measurements_compared,
        started.elapsed().as_secs_f64()
    );
    if r.segments > 0 {
        println!(
            "{} segments (a recovered file with gaps): each replayed from its first snapshot, whose energy and momentum match the start",
            r.segments + 1
        );
    }
    if r.checkpoint_checked {
        println!(
            "engine checkpoint: restores the end snapshot's state exactly (simulate --resume continues this run bit for bit)"
        );
    }
    println!(
        "largest deviations: ||r_ij| - sigma| {:.1e}, separation {:.1e}, snapshot positions {:.1e}, velocities {:.1e}, relative energy {:.1e}, measured kinetic energy {:.1e} (tolerance {:.0e})",
        r.max_contact_error,
        r.max_separation_error,
        r.max_snapshot_position_error,
        r.max_snapshot_velocity_error,
        r.max_energy_error,
        r.max_measurement_energy_error,
        helfand_record::TOLERANCE
    );
    Ok(ExitCode::SUCCESS)
}
