//! Replays a recording from its first snapshot using only recorded data and checks every event:
//! every collision (contact, separation, approach, elastic change), every later snapshot (event
//! index, positions, velocities, conserved totals), every measurement (where it sits, its time on
//! the sample grid, its collision counts, kinetic energy and momentum of the replayed state), that
//! every snapshot value is finite, that a completed or interrupted run ends with its final
//! snapshot, that the run description's two copies agree, and that an engine checkpoint restores
//! the end snapshot's state exactly.

use crate::error::RecordError;
use crate::format::{EndReason, Measurement, RecordedSnapshot, SnapshotKind, Topic};
use crate::reader::{EndState, Recording};
use crate::stream::{Event, StreamStart};
use helfand_engine::moments::PairVelocities;
use helfand_engine::{CalendarQueue, Collision, FreeFlight, Neumaier, Simulation};

/// Tolerance of every check (σ = 1 units; relative for energies).
pub const TOLERANCE: f64 = 1e-9;

/// Why a recording failed verification.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// The file could not be read as a recording.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The file reads, but its contents break the physics or the format (first violation only).
    #[error("{path}: {message}")]
    Violation {
        /// The file.
        path: String,
        /// What was found where (event, disk, values), in one line.
        message: String,
    },
}

/// What a successful verification checked.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VerifyReport {
    /// Collision events replayed.
    pub events: u64,
    /// Snapshots compared with the replayed state.
    pub snapshots_compared: u64,
    /// Largest | |r_ij| − σ | at a recorded contact, σ.
    pub max_contact_error: f64,
    /// Largest difference between a recorded r_ij and the replayed pair separation (minimum image,
    /// per component), σ.
    pub max_separation_error: f64,
    /// Largest deviation of a snapshot's unfolded positions from the replayed ones, σ.
    pub max_snapshot_position_error: f64,
    /// Largest deviation of a snapshot's velocities from the replayed ones.
    pub max_snapshot_velocity_error: f64,
    /// Largest relative drift of the replayed kinetic energy at a snapshot from its value at the
    /// start.
    pub max_energy_error: f64,
    /// Measurements compared with the replayed state.
    pub measurements_compared: u64,
    /// Largest relative deviation of a measurement's kinetic energy from the replayed one.
    pub max_measurement_energy_error: f64,
    /// Segments after the first (a recovered file with gaps: each replayed from its snapshot).
    pub segments: u64,
    /// The file holds an engine checkpoint, and the state it restores is the end snapshot's
    /// exactly.
    pub checkpoint_checked: bool,
}

/// The replay state: the engine's free flight plus the conserved totals of the start.
struct Replay {
    flight: FreeFlight,
    energy0: f64,
    momentum0: [f64; 2],
}

fn totals(v: impl Iterator<Item = [f64; 2]>) -> (f64, [f64; 2]) {
    let (mut e, mut px, mut py) = (
        Neumaier::default(),
        Neumaier::default(),
        Neumaier::default(),
    );
    for w in v {
        e.add(0.5 * (w[0] * w[0] + w[1] * w[1]));
        px.add(w[0]);
        py.add(w[1]);
    }
    (e.total(), [px.total(), py.total()])
}

/// Replays and checks the recording; the error names the first violation.
pub fn verify(rec: &Recording) -> Result<VerifyReport, VerifyError> {
    let path = rec.path().display().to_string();
    let fail = |message: String| VerifyError::Violation {
        path: path.clone(),
        message,
    };
    if let Some(mismatch) = rec.description_mismatch() {
        return Err(fail(mismatch.to_string()));
    }
    let d = rec.description();
    let n = d.n;
    let end_reason = rec.end().reason;
    // an aborted run is closed without its final state, a recovered file ends at its last complete
    // event; every other run ends with the end snapshot (also after SIGINT, FORMAT.md §3)
    let needs_end_snapshot = matches!(end_reason, EndReason::Completed | EndReason::Interrupted);
    let mut report = VerifyReport::default();
    let stream = match rec.stream_across_gaps(StreamStart::FirstSnapshot) {
        Ok(stream) => stream,
        // an interrupted run whose recording had not begun (SIGINT during an unrecorded
        // equilibration) leaves a file without any snapshot, FORMAT.md §6; a completed run never
        Err(RecordError::NoStartSnapshot { .. }) if end_reason == EndReason::Completed => {
            return Err(fail(
                "the run end says Completed but the file has no snapshot (a final one is missing)"
                    .into(),
            ))
        }
        Err(RecordError::NoStartSnapshot { .. }) if rec.events() == 0 => return Ok(report),
        Err(RecordError::NoStartSnapshot { .. }) => {
            return Err(fail(
                "collision events but no snapshot to replay from".into(),
            ))
        }
        Err(e) => return Err(e.into()),
    };
    if stream.events_before_start() > 0 {
        return Err(fail(format!(
            "{} collision events come before the first snapshot",
            stream.events_before_start()
        )));
    }
    check_shape(stream.start(), n, d.box_size).map_err(&fail)?;
    let flight = FreeFlight::from_snapshot(stream.snapshot()).map_err(|e| fail(e.to_string()))?;
    let (energy0, momentum0) = totals(flight.velocities());
    let mut replay = Replay {
        flight,
        energy0,
        momentum0,
    };
    let mut measurements = MeasurementCheck::new(d.sample_dt, n);
    measurements.snapshot(stream.start());
    // index of the next event of the replay (jumps at the snapshot after a gap)
    let mut next_index = stream.snapshot().collisions;
    let mut ends_with_end_snapshot = stream.start().kind == SnapshotKind::End;
    let mut stream = stream.with_measurements();
    loop {
        let event = stream.next().transpose()?;
        // the measurements read before this event sit at the replay's current event index
        let at = next_index;
        let next_time = match &event {
            Some(Event::Collision { collision, .. }) => Some(collision.time),
            _ => None,
        };
        while let Some((file_at, m)) = stream.take_measurement() {
            measurements
                .check(&replay, at, file_at, next_time, &m, &mut report)
                .map_err(&fail)?;
        }
        match event {
            None => break,
            Some(Event::Snapshot(s)) if s.snapshot.collisions != next_index => {
                // the stream only jumps at a gap the run end lists: the next segment starts
                // from this snapshot; energy and momentum are still the start's
                check_shape(&s, n, d.box_size).map_err(&fail)?;
                let flight =
                    FreeFlight::from_snapshot(&s.snapshot).map_err(|e| fail(e.to_string()))?;
                let (e, p) = totals(flight.velocities());
                check_totals(&what(&s), e, p, &replay, n).map_err(&fail)?;
                replay.flight = flight;
                next_index = s.snapshot.collisions;
                report.segments += 1;
                measurements.gap();
                measurements.snapshot(&s);
                ends_with_end_snapshot = s.kind == SnapshotKind::End;
            }
            Some(Event::Snapshot(s)) => {
                check_shape(&s, n, d.box_size).map_err(&fail)?;
                check_snapshot(&replay, &s, &mut report).map_err(&fail)?;
                measurements.snapshot(&s);
                ends_with_end_snapshot = s.kind == SnapshotKind::End;
            }
            Some(Event::Collision { index, collision }) => {
                check_collision(&replay, index, &collision, n, &mut report).map_err(&fail)?;
                replay.flight.apply(&collision);
                report.events += 1;
                next_index = index + 1;
                ends_with_end_snapshot = false;
            }
        }
    }
    if report.events != rec.events() {
        return Err(fail(format!(
            "the run end says {} events but {} were read",
            rec.events(),
            report.events
        )));
    }
    if needs_end_snapshot && !ends_with_end_snapshot {
        return Err(fail(format!(
            "the run end says {end_reason:?} but the file does not end with the final (end) snapshot"
        )));
    }
    if report.measurements_compared != rec.end().measurements {
        return Err(fail(format!(
            "the run end says {} measurements but {} were read after the first snapshot",
            rec.end().measurements,
            report.measurements_compared
        )));
    }
    if rec.message_count(Topic::Checkpoint.name()) > 0 {
        // a second pass over the file (decompression only): the checkpoint is what `simulate
        // --resume` continues from, so it must be the engine state of the end snapshot, exactly
        check_end_state(rec, &rec.end_state()?).map_err(&fail)?;
        report.checkpoint_checked = true;
    }
    Ok(report)
}

/// The checks on where a continuation of `rec` starts, shared by `verify` and `simulate
/// --resume` (which must not continue from a state `verify` rejects): the last snapshot holds
/// the run's disks in its box with finite values, sits where the run end says (the end
/// snapshot at its `end_event` and `end_time`, any other one not after them), and has the first
/// snapshot's total energy and momentum; an engine checkpoint comes right after the end snapshot,
/// passes the engine's own checks and restores exactly that snapshot's state. Reads nothing:
/// `end` is [`Recording::end_state`]. The error says what is wrong.
pub fn check_end_state(rec: &Recording, end: &EndState) -> Result<(), String> {
    let d = rec.description();
    let run_end = rec.end();
    let Some(last) = &end.last_snapshot else {
        return match end.checkpoint {
            Some(_) => {
                Err("the engine checkpoint does not come right after the end snapshot".into())
            }
            None => Ok(()),
        };
    };
    check_shape(last, d.n, d.box_size)?;
    let s = &last.snapshot;
    let what = what(last);
    if last.kind == SnapshotKind::End {
        if run_end.end_event.is_some_and(|e| e != s.collisions) {
            return Err(format!(
                "the end {what} is not at the run end's last event {}",
                run_end.end_event.unwrap_or_default()
            ));
        }
        if run_end.end_time.is_some_and(|t| t != s.time) {
            return Err(format!(
                "the end {what} is not at the run end's end time {}",
                run_end.end_time.unwrap_or_default()
            ));
        }
    } else if run_end.end_event.is_some_and(|e| s.collisions > e)
        || run_end.end_time.is_some_and(|t| s.time > t)
    {
        return Err(format!(
            "the {what} is after the run end (event {:?}, t = {:?})",
            run_end.end_event, run_end.end_time
        ));
    }
    if let Some(first) = &end.first_snapshot {
        check_shape(first, d.n, d.box_size)?;
        let (energy0, momentum0) = totals(first.snapshot.velocities.iter().copied());
        let (e, p) = totals(s.velocities.iter().copied());
        let de = ((e - energy0) / energy0).abs();
        if de.is_nan() || de > TOLERANCE {
            return Err(format!(
                "{what}: total energy {e} differs from the first snapshot's {energy0} (relative {de:.3e})"
            ));
        }
        let dp = (p[0] - momentum0[0]).abs().max((p[1] - momentum0[1]).abs());
        if dp.is_nan() || dp > TOLERANCE * (d.n as f64).sqrt().max(1.0) {
            return Err(format!(
                "{what}: total momentum {p:?} differs from the first snapshot's {momentum0:?}"
            ));
        }
    }
    if let Some(c) = &end.checkpoint {
        if last.kind != SnapshotKind::End {
            return Err("the engine checkpoint does not come right after the end snapshot".into());
        }
        let sim = Simulation::<CalendarQueue>::from_checkpoint(c)
            .map_err(|e| format!("the engine checkpoint: {e}"))?;
        if sim.state().snapshot() != *s {
            return Err("the engine checkpoint does not restore the end snapshot's state".into());
        }
    }
    Ok(())
}

/// What the measurements are checked against: the sample grid t₀ + kΔt from the
/// measurement-start snapshot (time t₀, event index e₀) and the replayed state.
struct MeasurementCheck {
    sample_dt: Option<f64>,
    n: usize,
    start: Option<(f64, u64)>,
    /// Index k of the next measurement on the grid; `None` after a gap (the next measurement
    /// may be any later point of the grid).
    next_k: Option<u64>,
    /// Index of the last measurement checked.
    last_k: Option<u64>,
}

impl MeasurementCheck {
    fn new(sample_dt: Option<f64>, n: usize) -> Self {
        MeasurementCheck {
            sample_dt,
            n,
            start: None,
            next_k: Some(0),
            last_k: None,
        }
    }

    /// Measurements were lost in a gap of a recovered file.
    fn gap(&mut self) {
        self.next_k = None;
    }

    fn snapshot(&mut self, rs: &RecordedSnapshot) {
        if rs.kind == SnapshotKind::MeasurementStart && self.start.is_none() {
            self.start = Some((rs.snapshot.time, rs.snapshot.collisions));
        }
    }

    /// One measurement, read when the replay had applied every event before `at` (and the file
    /// was at event `file_at`); `next_time` is the time of event `at`, if there is one.
    fn check(
        &mut self,
        r: &Replay,
        at: u64,
        file_at: u64,
        next_time: Option<f64>,
        m: &Measurement,
        report: &mut VerifyReport,
    ) -> Result<(), String> {
        let what = format!("measurement at t = {} (collision {})", m.time, m.collisions);
        let values = [m.time, m.kinetic_energy, m.momentum.x, m.momentum.y];
        if values.iter().any(|v| !v.is_finite()) || m.z_running.is_some_and(|z| !z.is_finite()) {
            return Err(format!("{what}: a value is not finite"));
        }
        let Some(dt) = self.sample_dt else {
            return Err(format!(
                "{what}: the run description has no sample interval (sample_dt is null)"
            ));
        };
        let Some((t0, e0)) = self.start else {
            return Err(format!(
                "{what} comes before the measurement-start snapshot"
            ));
        };
        if m.collisions != file_at || file_at != at {
            return Err(format!(
                "{what} sits in the file at event {file_at} (events missing or out of order)"
            ));
        }
        if m.collisions.checked_sub(e0) != Some(m.measurement_collisions) {
            return Err(format!(
                "{what}: {} measurement-phase collisions, but the measurement phase started at event {e0}",
                m.measurement_collisions
            ));
        }
        let k = match self.next_k {
            Some(k) => k,
            // after a gap: the nearest point of the grid, later than the last one checked
            None => {
                let k = ((m.time - t0) / dt).round().max(0.0) as u64;
                if self.last_k.is_some_and(|last| k <= last) {
                    return Err(format!(
                        "{what} after a gap is not later on the sample grid than the one before"
                    ));
                }
                k
            }
        };
        let grid = t0 + k as f64 * dt;
        if (m.time - grid).abs() > TOLERANCE * grid.abs().max(1.0) {
            return Err(format!(
                "{what} is not on the sample grid: measurement {k} should be at t = {grid}"
            ));
        }
        // the ordering rule of FORMAT.md §3: after every event before t, before every event at or after t
        let last = r.flight.time();
        if m.time < last || next_time.is_some_and(|t| m.time > t) {
            return Err(format!(
                "{what} is not between its neighbouring events (t = {last} and {})",
                next_time.map_or("the end".into(), |t| t.to_string())
            ));
        }
        // free flight keeps both totals, so they are the replayed state's at any time until the
        // next collision
        let (e, p) = totals(r.flight.velocities());
        let de = ((m.kinetic_energy - e) / e.max(f64::MIN_POSITIVE)).abs();
        report.max_measurement_energy_error = report.max_measurement_energy_error.max(de);
        if de.is_nan() || de > TOLERANCE {
            return Err(format!(
                "{what}: kinetic energy {}, the replayed state has {e} (relative {de:.3e})",
                m.kinetic_energy
            ));
        }
        let dp = (m.momentum.x - p[0]).abs().max((m.momentum.y - p[1]).abs());
        if dp.is_nan() || dp > TOLERANCE * (self.n as f64).sqrt().max(1.0) {
            return Err(format!(
                "{what}: momentum ({}, {}), the replayed state has {p:?}",
                m.momentum.x, m.momentum.y
            ));
        }
        self.next_k = Some(k + 1);
        self.last_k = Some(k);
        report.measurements_compared += 1;
        Ok(())
    }
}

fn what(rs: &RecordedSnapshot) -> String {
    format!(
        "snapshot at t = {} (event {})",
        rs.snapshot.time, rs.snapshot.collisions
    )
}

/// A snapshot holds the run's disks in the run's box.
fn check_shape(rs: &RecordedSnapshot, n: usize, box_size: [f64; 2]) -> Result<(), String> {
    let s = &rs.snapshot;
    let finite = |v: &[f64; 2]| v[0].is_finite() && v[1].is_finite();
    if !s.time.is_finite() || !s.positions.iter().all(finite) || !s.velocities.iter().all(finite) {
        return Err(format!(
            "{} holds a value that is not finite (time, a position or a velocity)",
            what(rs)
        ));
    }
    if s.positions.len() != n {
        return Err(format!(
            "{} holds {} disks, the run has {n}",
            what(rs),
            s.positions.len()
        ));
    }
    if s.box_size != box_size {
        return Err(format!(
            "{} has box {:?}, the run {:?}",
            what(rs),
            s.box_size,
            box_size
        ));
    }
    Ok(())
}

/// A later snapshot agrees with the replay (the stream has checked its event index).
fn check_snapshot(
    r: &Replay,
    rs: &RecordedSnapshot,
    report: &mut VerifyReport,
) -> Result<(), String> {
    let s = &rs.snapshot;
    let what = what(rs);
    let last_time = r.flight.time();
    if s.time < last_time {
        return Err(format!(
            "{what} is earlier than the last event (t = {last_time})"
        ));
    }
    let dev = r
        .flight
        .deviation_from(s)
        .map_err(|e| format!("{what}: {e}"))?;
    report.max_snapshot_position_error = report.max_snapshot_position_error.max(dev.position);
    report.max_snapshot_velocity_error = report.max_snapshot_velocity_error.max(dev.velocity);
    if dev.position > TOLERANCE {
        let k = dev.position_disk;
        return Err(format!(
            "{what}: disk {k} replays to unfolded position {:?}, recorded {:?} (off by {:.3e})",
            r.flight.unfolded_position(k, s.time),
            s.unfolded_position(k),
            dev.position
        ));
    }
    if dev.velocity > TOLERANCE {
        let k = dev.velocity_disk;
        return Err(format!(
            "{what}: disk {k} replays to velocity {:?}, recorded {:?} (off by {:.3e})",
            r.flight.velocity(k),
            s.velocities[k],
            dev.velocity
        ));
    }
    let (e, p) = totals(r.flight.velocities());
    report.max_energy_error = report
        .max_energy_error
        .max(((e - r.energy0) / r.energy0).abs());
    check_totals(&what, e, p, r, s.positions.len())?;
    report.snapshots_compared += 1;
    Ok(())
}

/// Total energy and momentum `e`, `p` of a snapshot are the start's.
fn check_totals(what: &str, e: f64, p: [f64; 2], r: &Replay, n: usize) -> Result<(), String> {
    let de = ((e - r.energy0) / r.energy0).abs();
    if de.is_nan() || de > TOLERANCE {
        return Err(format!(
            "{what}: total energy {e} differs from the start's {} (relative {de:.3e})",
            r.energy0
        ));
    }
    let dp = (p[0] - r.momentum0[0])
        .abs()
        .max((p[1] - r.momentum0[1]).abs());
    if dp.is_nan() || dp > TOLERANCE * (n as f64).sqrt().max(1.0) {
        return Err(format!(
            "{what}: total momentum {p:?} differs from the start's {:?}",
            r.momentum0
        ));
    }
    Ok(())
}

/// One collision event is possible from the replayed state (checked before it is applied).
fn check_collision(
    r: &Replay,
    e: u64,
    c: &Collision,
    n: usize,
    report: &mut VerifyReport,
) -> Result<(), String> {
    let (t, i, j) = (c.time, c.i as usize, c.j as usize);
    let what = || format!("event {e} (t = {t}, disks {i} and {j})");
    if i >= n || j >= n || i == j {
        return Err(format!("{}: bad disk indices for N = {n}", what()));
    }
    let last_time = r.flight.time();
    if !t.is_finite() || t < last_time {
        return Err(format!(
            "{}: time is not finite or goes back from {last_time}",
            what()
        ));
    }
    let rij = c.r_ij;
    let dist2 = rij[0] * rij[0] + rij[1] * rij[1];
    let dist = dist2.sqrt();
    report.max_contact_error = report.max_contact_error.max((dist - 1.0).abs());
    // NaN must fail every check, so each is written as "not within"
    if (dist - 1.0).abs().is_nan() || (dist - 1.0).abs() > TOLERANCE {
        return Err(format!(
            "{}: |r_ij| = {dist}, not sigma = 1 within {TOLERANCE:e}",
            what()
        ));
    }
    let [lx, ly] = r.flight.box_size();
    let (pi, pj) = (
        r.flight.unfolded_position(i, t),
        r.flight.unfolded_position(j, t),
    );
    let mut d = [pi[0] - pj[0], pi[1] - pj[1]];
    d[0] -= lx * (d[0] / lx).round();
    d[1] -= ly * (d[1] / ly).round();
    let sep = (d[0] - rij[0]).abs().max((d[1] - rij[1]).abs());
    report.max_separation_error = report.max_separation_error.max(sep);
    if sep.is_nan() || sep > TOLERANCE {
        return Err(format!(
            "{}: replayed separation {d:?} differs from the recorded r_ij {rij:?} by {sep:.3e}",
            what()
        ));
    }
    let (vi, vj) = (r.flight.velocity(i), r.flight.velocity(j));
    let bdot = (vi[0] - vj[0]) * rij[0] + (vi[1] - vj[1]) * rij[1];
    if bdot.is_nan() || bdot >= 0.0 {
        return Err(format!(
            "{}: the pair was not approaching (v_ij . r_ij = {bdot:e})",
            what()
        ));
    }
    // a recorded dv is s·r_ij by construction (FORMAT.md); elastic means s = −b/|r|²
    let dv = c.dv_i;
    let s = (dv[0] * rij[0] + dv[1] * rij[1]) / dist2;
    let across = (dv[0] * rij[1] - dv[1] * rij[0]).abs() / dist;
    let elastic = -bdot / dist2;
    if s.is_nan()
        || s <= 0.0
        || (s - elastic).abs() > TOLERANCE * elastic.max(1.0)
        || across > TOLERANCE * elastic.max(1.0)
    {
        return Err(format!(
            "{}: velocity change {dv:?} along r_ij is not the elastic one (factor {s}, elastic {elastic})", what()
        ));
    }
    let pair = PairVelocities::from_before(c, vi, vj);
    let sq = |v: [f64; 2]| 0.5 * (v[0] * v[0] + v[1] * v[1]);
    let before = sq(pair.before[0]) + sq(pair.before[1]);
    let after = sq(pair.after[0]) + sq(pair.after[1]);
    if (after - before).abs() > TOLERANCE * before.max(1.0) {
        return Err(format!(
            "{}: pair energy changes from {before} to {after}",
            what()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::{Item, Select};
    use crate::sink::{McapSink, SinkOptions};
    use helfand_engine::Snapshot;
    use std::path::{Path, PathBuf};

    fn fixture() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../recordings/fixtures/n64-nu0.5-seed7.mcap")
    }

    /// The fixture written again through the sink (so every CRC is valid) with `edit` applied to
    /// each message: `None` drops it. The run end is the sink's own, with `reason`.
    fn rewritten(
        name: &str,
        reason: EndReason,
        mut edit: impl FnMut(Item) -> Option<Item>,
    ) -> Recording {
        let rec = Recording::open(fixture()).unwrap();
        let dir = std::env::temp_dir().join(format!("helfand-verify-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join(format!("{name}.mcap"));
        let _ = std::fs::remove_file(&out);
        let mut sink = McapSink::create(&out, rec.description(), SinkOptions::default()).unwrap();
        for item in rec.items(Select::ALL).unwrap() {
            match edit(item.unwrap()) {
                Some(Item::Snapshot(s)) => sink.write_snapshot(&s.snapshot, s.kind).unwrap(),
                Some(Item::Batch(b)) => {
                    let events: Vec<Collision> = (0..b.len()).map(|k| b.collision(k)).collect();
                    sink.write_events(b.first_event, &events).unwrap();
                }
                Some(Item::Measurement(m)) => sink.write_measurement(&m).unwrap(),
                Some(Item::RunEnd(_)) | None => {}
            }
        }
        sink.finish(reason).unwrap();
        Recording::open(&out).unwrap()
    }

    fn violation(rec: &Recording) -> String {
        match verify(rec) {
            Err(VerifyError::Violation { message, .. }) => message,
            other => panic!("expected a violation, got {other:?}"),
        }
    }

    #[test]
    fn the_untouched_fixture_rewritten_verifies_with_every_measurement() {
        let rec = rewritten("same", EndReason::Completed, Some);
        let report = verify(&rec).unwrap();
        assert_eq!(report.events, 9920);
        assert_eq!(report.measurements_compared, rec.end().measurements);
        assert!(report.measurements_compared > 0);
        assert!(report.max_measurement_energy_error < 1e-12);
    }

    #[test]
    fn a_snapshot_holding_nan_fails() {
        let mut first = true;
        let rec = rewritten("nan-start", EndReason::Completed, |item| match item {
            Item::Snapshot(mut s) if first => {
                first = false;
                s.snapshot.velocities[5][1] = f64::NAN;
                Some(Item::Snapshot(s))
            }
            other => Some(other),
        });
        let e = violation(&rec);
        assert!(e.contains("not finite"), "{e}");
        // a NaN in a later snapshot is named as such, not as a replay deviation
        let rec = rewritten("nan-end", EndReason::Completed, |item| match item {
            Item::Snapshot(mut s) if s.kind == SnapshotKind::End => {
                s.snapshot.positions[3][0] = f64::NAN;
                Some(Item::Snapshot(s))
            }
            other => Some(other),
        });
        let e = violation(&rec);
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn a_completed_or_interrupted_run_without_its_end_snapshot_fails() {
        for reason in [EndReason::Completed, EndReason::Interrupted] {
            let rec = rewritten("no-end", reason, |item| match item {
                Item::Snapshot(s) if s.kind == SnapshotKind::End => None,
                other => Some(other),
            });
            let e = violation(&rec);
            assert!(
                e.contains("does not end with the final (end) snapshot"),
                "{e}"
            );
        }
        // SIGINT during an unrecorded equilibration: no snapshot at all, which only a completed
        // run may not be
        let rec = rewritten("nothing-interrupted", EndReason::Interrupted, |_| None);
        assert_eq!(verify(&rec).unwrap().events, 0);
        let rec = rewritten("nothing-completed", EndReason::Completed, |_| None);
        let e = violation(&rec);
        assert!(e.contains("has no snapshot"), "{e}");
        // a recovered file ends at its last complete event, without one
        let rec = rewritten(
            "no-end-recovered",
            EndReason::Recovered,
            |item| match item {
                Item::Snapshot(s) if s.kind == SnapshotKind::End => None,
                other => Some(other),
            },
        );
        verify(&rec).unwrap();
    }

    /// The fixture with measurement `k` edited.
    fn with_measurement(name: &str, k: usize, edit: impl Fn(&mut Measurement)) -> Recording {
        let mut seen = 0;
        rewritten(name, EndReason::Completed, |item| match item {
            Item::Measurement(mut m) => {
                if seen == k {
                    edit(&mut m);
                }
                seen += 1;
                Some(Item::Measurement(m))
            }
            other => Some(other),
        })
    }

    #[test]
    fn measurements_must_agree_with_the_replay_and_the_sample_grid() {
        let e = violation(&with_measurement("ke", 7, |m| {
            m.kinetic_energy *= 1.0 + 1e-6
        }));
        assert!(e.contains("kinetic energy"), "{e}");
        let e = violation(&with_measurement("p", 7, |m| m.momentum.x += 1e-6));
        assert!(e.contains("momentum"), "{e}");
        let e = violation(&with_measurement("grid", 7, |m| m.time += 1e-6));
        assert!(e.contains("not on the sample grid"), "{e}");
        let e = violation(&with_measurement("count", 7, |m| m.collisions += 1));
        assert!(e.contains("sits in the file at event"), "{e}");
        let e = violation(&with_measurement("phase", 7, |m| {
            m.measurement_collisions += 1
        }));
        assert!(e.contains("measurement-phase collisions"), "{e}");
        // a measurement left out: the next one is off the grid
        let mut seen = 0;
        let rec = rewritten("dropped", EndReason::Completed, |item| match item {
            Item::Measurement(m) => {
                seen += 1;
                (seen != 4).then_some(Item::Measurement(m))
            }
            other => Some(other),
        });
        let e = violation(&rec);
        assert!(e.contains("not on the sample grid"), "{e}");
    }

    #[test]
    fn a_run_description_metadata_that_differs_from_the_run_message_fails() {
        // the metadata record is outside every chunk and not CRC-protected: change ν there only
        let bytes = std::fs::read(fixture()).unwrap();
        let at = bytes.windows(9).position(|w| w == b"\"nu\":0.5,").unwrap();
        let mut damaged = bytes.clone();
        damaged[at + 7] = b'6';
        let dir = std::env::temp_dir().join(format!("helfand-verify-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("metadata-nu.mcap");
        std::fs::write(&out, &damaged).unwrap();
        let rec = Recording::open(&out).unwrap();
        // the CRC-checked message wins
        assert_eq!(rec.description().nu, 0.5);
        assert!(rec.description_json().contains("\"nu\":0.5,"));
        let mismatch = rec
            .description_mismatch()
            .expect("the mismatch is reported");
        // nu = 0.6 does not fit N and the box: the metadata copy cannot even be used
        assert!(
            mismatch.contains("nu = 0.6 in the metadata, 0.5 in the message")
                && mismatch.contains("metadata copy is unusable")
                && mismatch.contains("nu = 0.6 does not match"),
            "{mismatch}"
        );
        let e = violation(&rec);
        assert!(e.contains("differs from the run message"), "{e}");
        // the untouched file has no mismatch
        assert_eq!(
            Recording::open(fixture()).unwrap().description_mismatch(),
            None
        );
    }

    fn replay() -> Replay {
        let s = Snapshot {
            time: 0.0,
            collisions: 0,
            box_size: [10.0, 10.0],
            positions: vec![[1.0, 5.0], [3.0, 5.0]],
            images: vec![[0, 0], [0, 0]],
            velocities: vec![[1.0, 0.0], [-1.0, 0.0]],
        };
        let flight = FreeFlight::from_snapshot(&s).unwrap();
        let (energy0, momentum0) = totals(flight.velocities());
        Replay {
            flight,
            energy0,
            momentum0,
        }
    }

    #[test]
    fn an_event_at_an_infinite_time_fails() {
        let r = replay();
        let mut report = VerifyReport::default();
        // head-on at t = 0.5 is the real event
        let good = Collision {
            time: 0.5,
            i: 0,
            j: 1,
            r_ij: [-1.0, 0.0],
            dv_i: [-2.0, 0.0],
        };
        check_collision(&r, 0, &good, 2, &mut report).unwrap();
        // at t = ∞ the replayed separation is NaN, which passed the "> tolerance" checks
        let never = Collision {
            time: f64::INFINITY,
            ..good
        };
        let e = check_collision(&r, 0, &never, 2, &mut report).unwrap_err();
        assert!(e.contains("time is not finite"), "{e}");
    }
}
