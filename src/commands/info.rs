//! `helfand info FILE [--json]`: what a recording holds.

use anyhow::Result;
use clap::Args;
use helfand_record::format::Topic;
use helfand_record::Recording;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: InfoArgs) -> Result<ExitCode> {
    let rec = Recording::open(crate::shared::find_recording(&args.file))?;
    // the metadata copy of the run description is not CRC-protected; the reader took the
    // message's copy, so the numbers below are right, but the damage is worth knowing
    if let Some(mismatch) = rec.description_mismatch() {
        eprintln!("warning: {}: {mismatch}", rec.path().display());
    }
    let d = rec.description();
    let e = rec.end();
    let span = match (e.start_time, e.end_time.or(e.last_event_time)) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    if args.json {
        let description: serde_json::Value =
            serde_json::from_str(rec.description_json()).unwrap_or(serde_json::Value::Null);
        let value = json!({
            "path": rec.path().display().to_string(),
            "format_version": d.format_version,
            "helfand_version": d.helfand_version,
            "n": d.n,
            "nu": d.nu,
            "lattice": d.lattice,
            "seed": d.seed,
            "box_size": d.box_size,
            "collisions": e.events,
            "first_event": e.first_event,
            "end_event": e.end_event,
            "snapshots": rec.message_count(Topic::Snapshot.name()),
            "measurements": rec.message_count(Topic::Measurement.name()),
            "batches": rec.message_count(Topic::Collisions.name()),
            "chunks": rec.chunks(),
            "checkpoint": rec.message_count(Topic::Checkpoint.name()) > 0,
            "start_time": e.start_time,
            "end_time": e.end_time,
            "time_span": span,
            "end_reason": e.reason,
            "file_bytes": rec.file_bytes(),
            "bytes_per_collision": rec.bytes_per_collision(),
            "description": description,
            "description_mismatch": rec.description_mismatch(),
            // a file written by `recover` around damage: where events were lost (FORMAT.md §6.1)
            "gaps": e.gaps,
        });
        println!("{value}");
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}: helfand recording, format version {} (written by helfand {})",
        rec.path().display(),
        d.format_version,
        d.helfand_version
    );
    println!(
        "N = {}, nu = {}, {} lattice, seed {}, box {:.6} x {:.6}",
        d.n, d.nu, d.lattice, d.seed, d.box_size[0], d.box_size[1]
    );
    let measure = match (d.measure_collisions, d.measure_time) {
        (Some(c), _) => format!("{c} collisions"),
        (_, Some(t)) => format!("time {t}"),
        _ => "?".into(),
    };
    println!(
        "equilibration {} collisions ({}), measurement {}, sample dt {}",
        d.equilibration_collisions,
        if d.record_equilibration {
            "recorded"
        } else {
            "not recorded"
        },
        measure,
        d.sample_dt.map_or("none".into(), |t| format!("{t}"))
    );
    if let Some(p) = &d.parent {
        let how = match p.continuation {
            helfand_record::Continuation::Checkpoint => "exactly, from its engine checkpoint",
            helfand_record::Continuation::Snapshot => "afresh from its last snapshot",
            helfand_record::Continuation::Branch => {
                "a branch: its last positions, new velocities from this run's seed"
            }
        };
        println!(
            "resumed from {} at event {}, t = {} ({how}){}",
            p.file,
            p.event_index,
            p.time,
            p.grandparent
                .as_ref()
                .map_or(String::new(), |g| format!("; that run resumed {g}"))
        );
    }
    println!(
        "collisions: {} (events {}..{}), end: {:?}",
        e.events,
        e.first_event.unwrap_or(0),
        e.end_event.unwrap_or(0),
        e.reason
    );
    if !e.gaps.is_empty() {
        println!(
            "segments: {} (recovered around damage; replays do not cross a gap)",
            e.gaps.iter().filter(|g| g.from_event.is_some()).count() + 1
        );
        for gap in &e.gaps {
            println!("  gap: {}", gap.describe());
        }
    }
    println!(
        "snapshots: {}, measurements: {}, collision batches: {}, chunks: {}",
        rec.message_count(Topic::Snapshot.name()),
        rec.message_count(Topic::Measurement.name()),
        rec.message_count(Topic::Collisions.name()),
        rec.chunks()
    );
    if let (Some(a), Some(s)) = (e.start_time, span) {
        println!("simulated time: {a:.6} to {:.6} (span {s:.6})", a + s);
    }
    println!(
        "engine checkpoint: {}",
        if rec.message_count(Topic::Checkpoint.name()) > 0 {
            "yes (simulate --resume continues this run exactly)"
        } else {
            "none (simulate --resume starts afresh from the last snapshot)"
        }
    );
    println!(
        "file: {} bytes, {:.2} bytes per collision",
        rec.file_bytes(),
        rec.bytes_per_collision()
    );
    Ok(ExitCode::SUCCESS)
}
