//! Replays a recording from its first snapshot using only recorded data and checks every event.

use crate::error::RecordError;
use crate::format::RecordedSnapshot;
use crate::reader::Recording;
use crate::stream::{Event, StreamStart};
use helfand_engine::moments::PairVelocities;
use helfand_engine::{Collision, FreeFlight, Neumaier};

/// Tolerance of every check (σ = 1 units; relative for energies).
pub const TOLERANCE: f64 = 1e-9;

#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error("{path}: {message}")]
    Violation { path: String, message: String },
}

/// What a successful verification checked.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VerifyReport {
    pub events: u64,
    pub snapshots_compared: u64,
    pub max_contact_error: f64,
    pub max_separation_error: f64,
    pub max_snapshot_position_error: f64,
    pub max_snapshot_velocity_error: f64,
    pub max_energy_error: f64,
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
    let d = rec.description();
    let n = d.n;
    let mut report = VerifyReport::default();
    let stream = match rec.stream(StreamStart::FirstSnapshot) {
        Ok(stream) => stream,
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
    for event in stream {
        match event? {
            Event::Snapshot(s) => {
                check_shape(&s, n, d.box_size).map_err(&fail)?;
                check_snapshot(&replay, &s, &mut report).map_err(&fail)?
            }
            Event::Collision { index, collision } => {
                check_collision(&replay, index, &collision, n, &mut report).map_err(&fail)?;
                replay.flight.apply(&collision);
                report.events += 1;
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
    Ok(report)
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
    let n = s.positions.len();
    let (e, p) = totals(r.flight.velocities());
    let de = ((e - r.energy0) / r.energy0).abs();
    report.max_energy_error = report.max_energy_error.max(de);
    if de > TOLERANCE {
        return Err(format!(
            "{what}: total energy {e} differs from the start's {} (relative {de:.3e})",
            r.energy0
        ));
    }
    let dp = (p[0] - r.momentum0[0])
        .abs()
        .max((p[1] - r.momentum0[1]).abs());
    if dp > TOLERANCE * (n as f64).sqrt().max(1.0) {
        return Err(format!(
            "{what}: total momentum {p:?} differs from the start's {:?}",
            r.momentum0
        ));
    }
    report.snapshots_compared += 1;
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
    use helfand_engine::Snapshot;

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
