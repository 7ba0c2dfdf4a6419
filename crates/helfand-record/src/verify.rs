//! Replays a recording from its first snapshot using only recorded data and checks every event.

use crate::error::RecordError;
use crate::format::{CollisionBatch, RecordedSnapshot};
use crate::reader::{Item, Recording, Select};
use helfand_engine::Neumaier;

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

struct Replay {
    box_size: [f64; 2],
    pos: Vec<[f64; 2]>,
    t: Vec<f64>,
    v: Vec<[f64; 2]>,
    next_event: u64,
    last_time: f64,
    energy0: f64,
    momentum0: [f64; 2],
}

fn unfolded(s: &helfand_engine::Snapshot, i: usize) -> [f64; 2] {
    [
        s.positions[i][0] + s.images[i][0] as f64 * s.box_size[0],
        s.positions[i][1] + s.images[i][1] as f64 * s.box_size[1],
    ]
}

fn totals(v: &[[f64; 2]]) -> (f64, [f64; 2]) {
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

impl Replay {
    fn new(s: &helfand_engine::Snapshot) -> Self {
        let n = s.positions.len();
        let (energy0, momentum0) = totals(&s.velocities);
        Replay {
            box_size: s.box_size,
            pos: (0..n).map(|i| unfolded(s, i)).collect(),
            t: vec![s.time; n],
            v: s.velocities.clone(),
            next_event: s.collisions,
            last_time: s.time,
            energy0,
            momentum0,
        }
    }

    fn at(&self, i: usize, t: f64) -> [f64; 2] {
        let dt = t - self.t[i];
        [
            self.pos[i][0] + self.v[i][0] * dt,
            self.pos[i][1] + self.v[i][1] * dt,
        ]
    }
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
    let mut replay: Option<Replay> = None;
    for item in rec.items(Select::ALL)? {
        match item? {
            Item::Snapshot(s) => {
                check_snapshot(&mut replay, &s, n, d.box_size, &mut report).map_err(&fail)?
            }
            Item::Batch(b) => {
                let r = replay.as_mut().ok_or_else(|| {
                    fail(format!(
                        "collision batch (first event {}) before the first snapshot",
                        b.first_event
                    ))
                })?;
                check_batch(r, &b, n, &mut report).map_err(&fail)?;
            }
            Item::Measurement(_) | Item::RunEnd(_) => {}
        }
    }
    if replay.is_none() && rec.events() > 0 {
        return Err(fail(
            "collision events but no snapshot to replay from".into(),
        ));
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

fn check_snapshot(
    replay: &mut Option<Replay>,
    rs: &RecordedSnapshot,
    n: usize,
    box_size: [f64; 2],
    report: &mut VerifyReport,
) -> Result<(), String> {
    let s = &rs.snapshot;
    let what = format!("snapshot at t = {} (event {})", s.time, s.collisions);
    if s.positions.len() != n {
        return Err(format!(
            "{what} holds {} disks, the run has {n}",
            s.positions.len()
        ));
    }
    if s.box_size != box_size {
        return Err(format!(
            "{what} has box {:?}, the run {:?}",
            s.box_size, box_size
        ));
    }
    let Some(r) = replay.as_mut() else {
        *replay = Some(Replay::new(s));
        return Ok(());
    };
    if s.collisions != r.next_event {
        return Err(format!("{}: the replay is at event {}", what, r.next_event));
    }
    if s.time < r.last_time {
        return Err(format!(
            "{what} is earlier than the last event (t = {})",
            r.last_time
        ));
    }
    for i in 0..n {
        let p = r.at(i, s.time);
        let q = unfolded(s, i);
        let dp = (p[0] - q[0]).abs().max((p[1] - q[1]).abs());
        let dv = (r.v[i][0] - s.velocities[i][0])
            .abs()
            .max((r.v[i][1] - s.velocities[i][1]).abs());
        report.max_snapshot_position_error = report.max_snapshot_position_error.max(dp);
        report.max_snapshot_velocity_error = report.max_snapshot_velocity_error.max(dv);
        if dp > TOLERANCE {
            return Err(format!(
                "{}: disk {i} replays to unfolded position {p:?}, recorded {q:?} (off by {dp:.3e})",
                what
            ));
        }
        if dv > TOLERANCE {
            return Err(format!(
                "{}: disk {i} replays to velocity {:?}, recorded {:?} (off by {dv:.3e})",
                what, r.v[i], s.velocities[i]
            ));
        }
    }
    let (e, p) = totals(&r.v);
    let de = ((e - r.energy0) / r.energy0).abs();
    report.max_energy_error = report.max_energy_error.max(de);
    if de > TOLERANCE {
        return Err(format!(
            "{}: total energy {e} differs from the start's {} (relative {de:.3e})",
            what, r.energy0
        ));
    }
    let dp = (p[0] - r.momentum0[0])
        .abs()
        .max((p[1] - r.momentum0[1]).abs());
    if dp > TOLERANCE * (n as f64).sqrt().max(1.0) {
        return Err(format!(
            "{}: total momentum {p:?} differs from the start's {:?}",
            what, r.momentum0
        ));
    }
    report.snapshots_compared += 1;
    Ok(())
}

fn check_batch(
    r: &mut Replay,
    b: &CollisionBatch,
    n: usize,
    report: &mut VerifyReport,
) -> Result<(), String> {
    if b.first_event != r.next_event {
        return Err(format!(
            "collision batch starts at event {}, expected {} (events missing or repeated)",
            b.first_event, r.next_event
        ));
    }
    let [lx, ly] = r.box_size;
    for k in 0..b.len() {
        let e = b.first_event + k as u64;
        let (t, i, j) = (b.time[k], b.i[k] as usize, b.j[k] as usize);
        let what = || format!("event {e} (t = {t}, disks {i} and {j})");
        if i >= n || j >= n || i == j {
            return Err(format!("{}: bad disk indices for N = {n}", what()));
        }
        if t.is_nan() || t < r.last_time {
            return Err(format!("{}: time goes back from {}", what(), r.last_time));
        }
        let rij = b.r_ij(k);
        let dist = (rij[0] * rij[0] + rij[1] * rij[1]).sqrt();
        report.max_contact_error = report.max_contact_error.max((dist - 1.0).abs());
        if (dist - 1.0).abs() > TOLERANCE {
            return Err(format!(
                "{}: |r_ij| = {dist}, not sigma = 1 within {TOLERANCE:e}",
                what()
            ));
        }
        let (pi, pj) = (r.at(i, t), r.at(j, t));
        let mut d = [pi[0] - pj[0], pi[1] - pj[1]];
        d[0] -= lx * (d[0] / lx).round();
        d[1] -= ly * (d[1] / ly).round();
        let sep = (d[0] - rij[0]).abs().max((d[1] - rij[1]).abs());
        report.max_separation_error = report.max_separation_error.max(sep);
        if sep > TOLERANCE {
            return Err(format!(
                "{}: replayed separation {d:?} differs from the recorded r_ij {rij:?} by {sep:.3e}",
                what()
            ));
        }
        let (vi, vj) = (r.v[i], r.v[j]);
        let bdot = (vi[0] - vj[0]) * rij[0] + (vi[1] - vj[1]) * rij[1];
        if bdot.is_nan() || bdot >= 0.0 {
            return Err(format!(
                "{}: the pair was not approaching (v_ij . r_ij = {bdot:e})",
                what()
            ));
        }
        let s = b.dv_factor[k];
        let dv = b.dv_i(k);
        // dv = s r_ij lies along r_ij by construction; elastic means s = −b/|r|²
        let elastic = -bdot / (dist * dist);
        if s.is_nan() || s <= 0.0 || (s - elastic).abs() > TOLERANCE * elastic.max(1.0) {
            return Err(format!(
                "{}: velocity change {dv:?} along r_ij is not the elastic one (factor {s}, elastic {elastic})", what()
            ));
        }
        let ui = [vi[0] + dv[0], vi[1] + dv[1]];
        let uj = [vj[0] - dv[0], vj[1] - dv[1]];
        let sq = |v: [f64; 2]| 0.5 * (v[0] * v[0] + v[1] * v[1]);
        let (before, after) = (sq(vi) + sq(vj), sq(ui) + sq(uj));
        if (after - before).abs() > TOLERANCE * before.max(1.0) {
            return Err(format!(
                "{}: pair energy changes from {before} to {after}",
                what()
            ));
        }
        r.pos[i] = pi;
        r.pos[j] = pj;
        r.t[i] = t;
        r.t[j] = t;
        r.v[i] = ui;
        r.v[j] = uj;
        r.last_time = t;
    }
    r.next_event += b.len() as u64;
    report.events += b.len() as u64;
    Ok(())
}
