//! The binary (CDR) messages: snapshots, collision batches and the engine checkpoint, their
//! `ros2msg` schema texts, and the exact velocity-change factor of a stored collision.

use super::cdr::{Cdr, CdrReader, CdrResult};
use helfand_engine::Collision;
use serde::{Deserialize, Serialize};

/// Schema name of the snapshot message (`/helfand/snapshot`).
pub const SNAPSHOT_SCHEMA_NAME: &str = "helfand_msgs/msg/Snapshot";
/// The snapshot message's `ros2msg` schema text, stored in every recording (FORMAT.md §5.1).
pub const SNAPSHOT_SCHEMA: &str = "\
# Full state of all N disks at one instant (reduced units: sigma = m = k_BT = 1).
float64 time          # simulated time
uint64 event_index    # collisions executed before this instant = index of the next event
float64 box_x         # box side L_x
float64 box_y         # box side L_y
float64[] x           # folded positions in [0, L_x)
float64[] y           # folded positions in [0, L_y)
int32[] image_x       # periodic image counters: unfolded x = x + image_x * L_x
int32[] image_y
float64[] vx          # velocities
float64[] vy
uint8 kind            # 0 recording start, 1 measurement start, 2 periodic, 3 end
";

/// Schema name of the engine checkpoint message (`/helfand/checkpoint`).
pub const CHECKPOINT_SCHEMA_NAME: &str = "helfand_msgs/msg/EngineCheckpoint";
/// The checkpoint message's `ros2msg` schema text (FORMAT.md §5.3).
pub const CHECKPOINT_SCHEMA: &str = "\
# The engine's whole internal state at the end of a run, for an exact continuation (simulate --resume).
float64 box_x
float64 box_y
float64 epoch               # simulated time = epoch + internal time
float64 now                 # internal time now
uint64 collisions           # collisions executed = index of the next event
float64 stall_time          # internal time of the last event
uint64 stall_events         # events at exactly stall_time
uint32 cells_x              # cells of the grid per side
uint32 cells_y
uint32 cell_capacity        # slots per cell
float64[] x                 # position at the disk's own clock t (internal time)
float64[] y
float64[] vx
float64[] vy
float64[] t
float64[] collision         # predicted collision (internal time, inf for none)
float64[] crossing          # next cell crossing (internal time)
uint32[] partner            # partner of the predicted collision (4294967295 for none)
uint32[] partner_count      # the partner's collision count when predicted
uint32[] count              # the disk's collision count (wrapping)
int32[] image_x             # periodic image counters
int32[] image_y
uint8[] direction           # next crossing: 0 +x, 1 -x, 2 +y, 3 -y
uint32[] cell               # cell, packed (cy << 16) | cx
uint32[] slot               # slot in the cell's list
";

/// Schema name of the collision batch message (`/helfand/collisions`).
pub const BATCH_SCHEMA_NAME: &str = "helfand_msgs/msg/CollisionBatch";
/// The collision batch's `ros2msg` schema text (FORMAT.md §5.2).
pub const BATCH_SCHEMA: &str = "\
# A contiguous run of collision events (structure of arrays, all arrays of equal length).
uint64 first_event    # index of the first event in this batch (0 = first collision of the run)
float64[] time        # simulated time of contact
uint32[] i            # first disk
uint32[] j            # second disk
float64[] r_x         # r_ij = r_i - r_j at contact, minimum image (points from j to i)
float64[] r_y
float64[] dv_factor   # velocity change of i: dv_i = dv_factor * r_ij (product in float64); j gets -dv_i
";

/// Kinds of snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SnapshotKind {
    /// The state the recording starts from (after equilibration unless it is recorded too).
    RecordingStart = 0,
    /// The start of the measurement phase: where an analysis replays from.
    MeasurementStart = 1,
    /// Taken every `snapshot_every` of simulated time.
    Periodic = 2,
    /// The state the run ended in.
    End = 3,
}

impl SnapshotKind {
    /// The kind stored as byte `k` in a snapshot payload; `None` for a byte no kind has.
    pub fn from_u8(k: u8) -> Option<Self> {
        Some(match k {
            0 => SnapshotKind::RecordingStart,
            1 => SnapshotKind::MeasurementStart,
            2 => SnapshotKind::Periodic,
            3 => SnapshotKind::End,
            _ => return None,
        })
    }
}

/// The factor s with s·r = dv exactly in f64 (the engine computes dv_i = −(b/r²)·r), found by
/// trying the nearest doubles of dv_k/r_k. Returns the factor and whether it is exact; an inexact
/// factor still reproduces dv to about one ulp.
pub fn dv_factor(r: [f64; 2], dv: [f64; 2]) -> (f64, bool) {
    let k = if r[0].abs() >= r[1].abs() { 0 } else { 1 };
    let s0 = dv[k] / r[k];
    let exact = |s: f64| s * r[0] == dv[0] && s * r[1] == dv[1];
    if exact(s0) {
        return (s0, true);
    }
    if s0.is_finite() && s0 != 0.0 {
        let bits = s0.to_bits();
        for step in 1..=4u64 {
            for candidate in [bits.wrapping_add(step), bits.wrapping_sub(step)] {
                let s = f64::from_bits(candidate);
                if exact(s) {
                    return (s, true);
                }
            }
        }
    }
    (s0, false)
}

/// The engine checkpoint message (`/helfand/checkpoint`): [`helfand_engine::Checkpoint`] field by
/// field. Decoding checks only the layout; whether the state is one the engine can continue is
/// [`helfand_engine::Simulation::from_checkpoint`]'s to say.
pub fn encode_checkpoint(c: &helfand_engine::Checkpoint, buf: &mut Vec<u8>) {
    let mut cdr = Cdr::new(buf);
    cdr.f64(c.box_size[0]);
    cdr.f64(c.box_size[1]);
    cdr.f64(c.epoch);
    cdr.f64(c.now);
    cdr.u64(c.collisions);
    cdr.f64(c.stall_time);
    cdr.u64(c.stall_events);
    cdr.u32(c.cells[0]);
    cdr.u32(c.cells[1]);
    cdr.u32(c.cell_capacity);
    for column in [&c.x, &c.y, &c.vx, &c.vy, &c.t, &c.collision, &c.crossing] {
        cdr.f64s(column.iter().copied());
    }
    for column in [&c.partner, &c.partner_count, &c.count] {
        cdr.u32s(column.iter().copied());
    }
    cdr.i32s(c.image_x.iter().copied());
    cdr.i32s(c.image_y.iter().copied());
    cdr.u8s(&c.direction);
    cdr.u32s(c.cell.iter().copied());
    cdr.u32s(c.slot.iter().copied());
}

/// The mirror of [`encode_checkpoint`].
pub fn decode_checkpoint(data: &[u8]) -> CdrResult<helfand_engine::Checkpoint> {
    let mut r = CdrReader::new(data)?;
    let box_size = [r.f64()?, r.f64()?];
    let (epoch, now) = (r.f64()?, r.f64()?);
    let collisions = r.u64()?;
    let stall_time = r.f64()?;
    let stall_events = r.u64()?;
    let cells = [r.u32()?, r.u32()?];
    let cell_capacity = r.u32()?;
    Ok(helfand_engine::Checkpoint {
        box_size,
        epoch,
        now,
        collisions,
        stall_time,
        stall_events,
        cells,
        cell_capacity,
        x: r.f64s()?,
        y: r.f64s()?,
        vx: r.f64s()?,
        vy: r.f64s()?,
        t: r.f64s()?,
        collision: r.f64s()?,
        crossing: r.f64s()?,
        partner: r.u32s()?,
        partner_count: r.u32s()?,
        count: r.u32s()?,
        image_x: r.i32s()?,
        image_y: r.i32s()?,
        direction: r.u8s()?,
        cell: r.u32s()?,
        slot: r.u32s()?,
    })
}

/// One batch of collision events as stored (structure of arrays).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CollisionBatch {
    /// Index of the batch's first event (0 = the run's first collision); the others follow without
    /// gaps.
    pub first_event: u64,
    /// Simulated time of each contact.
    pub time: Vec<f64>,
    /// First disk of each event.
    pub i: Vec<u32>,
    /// Second disk of each event.
    pub j: Vec<u32>,
    /// x of r_ij = r_i − r_j at contact (minimum image), σ.
    pub r_x: Vec<f64>,
    /// y of r_ij, σ.
    pub r_y: Vec<f64>,
    /// The factor s of dv_i = s · r_ij ([`dv_factor`]); disk j gets −dv_i.
    pub dv_factor: Vec<f64>,
}

impl CollisionBatch {
    /// Events in the batch.
    pub fn len(&self) -> usize {
        self.time.len()
    }
    /// A batch without events.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
    /// r_ij of event k of the batch.
    #[inline]
    pub fn r_ij(&self, k: usize) -> [f64; 2] {
        [self.r_x[k], self.r_y[k]]
    }
    /// Velocity change of disk i in event k: dv_factor · r_ij.
    #[inline]
    pub fn dv_i(&self, k: usize) -> [f64; 2] {
        let s = self.dv_factor[k];
        [s * self.r_x[k], s * self.r_y[k]]
    }
    /// Event k as the engine reported it (dv_i reconstructed).
    #[inline]
    pub fn collision(&self, k: usize) -> Collision {
        Collision {
            time: self.time[k],
            i: self.i[k],
            j: self.j[k],
            r_ij: self.r_ij(k),
            dv_i: self.dv_i(k),
        }
    }

    /// Encodes events (as the engine reported them) into a CDR payload. Returns the number of
    /// events whose dv factor is not bit-exact.
    pub fn encode_events(first_event: u64, events: &[Collision], buf: &mut Vec<u8>) -> u64 {
        let mut inexact = 0;
        let mut cdr = Cdr::new(buf);
        cdr.u64(first_event);
        cdr.f64s(events.iter().map(|c| c.time));
        cdr.u32s(events.iter().map(|c| c.i));
        cdr.u32s(events.iter().map(|c| c.j));
        cdr.f64s(events.iter().map(|c| c.r_ij[0]));
        cdr.f64s(events.iter().map(|c| c.r_ij[1]));
        cdr.f64s(events.iter().map(|c| {
            let (s, exact) = dv_factor(c.r_ij, c.dv_i);
            inexact += u64::from(!exact);
            s
        }));
        inexact
    }

    /// The mirror of [`CollisionBatch::encode_events`]; arrays of different lengths are an error.
    pub fn decode(data: &[u8]) -> CdrResult<Self> {
        let mut r = CdrReader::new(data)?;
        let b = CollisionBatch {
            first_event: r.u64()?,
            time: r.f64s()?,
            i: r.u32s()?,
            j: r.u32s()?,
            r_x: r.f64s()?,
            r_y: r.f64s()?,
            dv_factor: r.f64s()?,
        };
        let n = b.time.len();
        if [
            b.i.len(),
            b.j.len(),
            b.r_x.len(),
            b.r_y.len(),
            b.dv_factor.len(),
        ]
        .iter()
        .any(|&l| l != n)
        {
            return Err("collision batch arrays have different lengths".into());
        }
        Ok(b)
    }

    /// `first_event` and the event count read from a payload without decoding the arrays.
    pub fn peek(data: &[u8]) -> CdrResult<(u64, u64)> {
        let mut r = CdrReader::new(data)?;
        let first = r.u64()?;
        let n = r.len()? as u64;
        Ok((first, n))
    }
}

/// A recorded full state.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedSnapshot {
    /// Why it was taken.
    pub kind: SnapshotKind,
    /// The state: time, event index, box, positions, image counters, velocities.
    pub snapshot: helfand_engine::Snapshot,
}

impl RecordedSnapshot {
    /// Appends the CDR payload of `s` (FORMAT.md §5.1) to `buf`.
    pub fn encode(s: &helfand_engine::Snapshot, kind: SnapshotKind, buf: &mut Vec<u8>) {
        let mut cdr = Cdr::new(buf);
        cdr.f64(s.time);
        cdr.u64(s.collisions);
        cdr.f64(s.box_size[0]);
        cdr.f64(s.box_size[1]);
        cdr.f64s(s.positions.iter().map(|p| p[0]));
        cdr.f64s(s.positions.iter().map(|p| p[1]));
        cdr.i32s(s.images.iter().map(|p| p[0]));
        cdr.i32s(s.images.iter().map(|p| p[1]));
        cdr.f64s(s.velocities.iter().map(|p| p[0]));
        cdr.f64s(s.velocities.iter().map(|p| p[1]));
        cdr.u8(kind as u8);
    }

    /// The mirror of [`RecordedSnapshot::encode`]; arrays of different lengths or an unknown kind
    /// are an error.
    pub fn decode(data: &[u8]) -> CdrResult<Self> {
        let mut r = CdrReader::new(data)?;
        let time = r.f64()?;
        let collisions = r.u64()?;
        let box_size = [r.f64()?, r.f64()?];
        let (x, y) = (r.f64s()?, r.f64s()?);
        let (ix, iy) = (r.i32s()?, r.i32s()?);
        let (vx, vy) = (r.f64s()?, r.f64s()?);
        let kind = r.u8()?;
        let kind = SnapshotKind::from_u8(kind).ok_or(format!("unknown snapshot kind {kind}"))?;
        let n = x.len();
        if [y.len(), ix.len(), iy.len(), vx.len(), vy.len()]
            .iter()
            .any(|&l| l != n)
        {
            return Err("snapshot arrays have different lengths".into());
        }
        let zip = |a: Vec<f64>, b: Vec<f64>| a.into_iter().zip(b).map(|(a, b)| [a, b]).collect();
        Ok(RecordedSnapshot {
            kind,
            snapshot: helfand_engine::Snapshot {
                time,
                collisions,
                box_size,
                positions: zip(x, y),
                images: ix.into_iter().zip(iy).map(|(a, b)| [a, b]).collect(),
                velocities: zip(vx, vy),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoint_round_trips_and_its_header_matches_format_md() {
        use helfand_engine::{Simulation, SystemConfig};
        let config = SystemConfig {
            n: 50,
            nu: 0.4,
            lattice: helfand_engine::Lattice::Square,
            seed: 2,
            cells: None,
        };
        let mut sim = Simulation::new(&config).unwrap();
        sim.advance(helfand_engine::Limit::Collisions(2000), None, &mut ())
            .unwrap();
        let c = sim.checkpoint();
        let mut buf = Vec::new();
        encode_checkpoint(&c, &mut buf);
        assert_eq!(decode_checkpoint(&buf).unwrap(), c);
        // FORMAT.md §5.3: scalars at 0..68, the first sequence's count at 68, x from 72
        let at = |offset: usize, len: usize| &buf[4 + offset..4 + offset + len];
        assert_eq!(at(0, 8), c.box_size[0].to_le_bytes());
        assert_eq!(at(24, 8), c.now.to_le_bytes());
        assert_eq!(at(32, 8), c.collisions.to_le_bytes());
        assert_eq!(at(64, 4), c.cell_capacity.to_le_bytes());
        assert_eq!(at(68, 4), 50u32.to_le_bytes());
        assert_eq!(at(72, 8), c.x[0].to_le_bytes());
        // 7 float64, 3 uint32, 2 int32, 1 uint8 and 2 uint32 sequences of n, with their counts
        let n = 50;
        assert!(buf.len() >= 4 + 72 + 7 * 8 * n + 7 * 4 * n + n);
        // a cut payload is an error, not a panic
        assert!(decode_checkpoint(&buf[..buf.len() - 3]).is_err());
    }

    #[test]
    fn batch_layout_matches_format_md_offsets() {
        let events: Vec<Collision> = (0..3)
            .map(|k| Collision {
                time: k as f64,
                i: k,
                j: k + 10,
                r_ij: [0.6, 0.8],
                dv_i: [0.6 * 0.5, 0.8 * 0.5],
            })
            .collect();
        let mut buf = Vec::new();
        CollisionBatch::encode_events(7, &events, &mut buf);
        let n = 3usize;
        // FORMAT.md: 4-byte header, payload 48 + 40 n bytes
        assert_eq!(buf.len(), 4 + 48 + 40 * n);
        let at = |o: usize| &buf[4 + o..];
        assert_eq!(u64::from_le_bytes(at(0)[..8].try_into().unwrap()), 7);
        assert_eq!(u32::from_le_bytes(at(8)[..4].try_into().unwrap()), 3);
        assert_eq!(f64::from_le_bytes(at(16 + 8)[..8].try_into().unwrap()), 1.0);
        assert_eq!(
            u32::from_le_bytes(at(20 + 8 * n + 4)[..4].try_into().unwrap()),
            1
        );
        assert_eq!(
            u32::from_le_bytes(at(24 + 12 * n)[..4].try_into().unwrap()),
            10
        );
        assert_eq!(
            f64::from_le_bytes(at(32 + 16 * n)[..8].try_into().unwrap()),
            0.6
        );
        assert_eq!(
            f64::from_le_bytes(at(40 + 24 * n)[..8].try_into().unwrap()),
            0.8
        );
        assert_eq!(
            f64::from_le_bytes(at(48 + 32 * n)[..8].try_into().unwrap()),
            0.5
        );
        let b = CollisionBatch::decode(&buf).unwrap();
        assert_eq!(b.first_event, 7);
        for (k, e) in events.iter().enumerate() {
            assert_eq!(&b.collision(k), e);
        }
        assert_eq!(CollisionBatch::peek(&buf).unwrap(), (7, 3));
    }

    #[test]
    fn snapshot_layout_matches_format_md_offsets() {
        let s = helfand_engine::Snapshot {
            time: 1.5,
            collisions: 42,
            box_size: [3.0, 4.0],
            positions: vec![[0.1, 0.2], [0.3, 0.4]],
            images: vec![[-1, 2], [3, -4]],
            velocities: vec![[1.0, 2.0], [-1.0, -2.0]],
        };
        let mut buf = Vec::new();
        RecordedSnapshot::encode(&s, SnapshotKind::Periodic, &mut buf);
        let n = 2;
        assert_eq!(buf.len(), 4 + 72 + 40 * n + 1);
        let at = |o: usize| &buf[4 + o..];
        assert_eq!(f64::from_le_bytes(at(40)[..8].try_into().unwrap()), 0.1);
        assert_eq!(
            f64::from_le_bytes(at(48 + 8 * n)[..8].try_into().unwrap()),
            0.2
        );
        assert_eq!(
            i32::from_le_bytes(at(52 + 16 * n)[..4].try_into().unwrap()),
            -1
        );
        assert_eq!(
            i32::from_le_bytes(at(56 + 20 * n)[..4].try_into().unwrap()),
            2
        );
        assert_eq!(
            f64::from_le_bytes(at(64 + 24 * n)[..8].try_into().unwrap()),
            1.0
        );
        assert_eq!(
            f64::from_le_bytes(at(72 + 32 * n)[..8].try_into().unwrap()),
            2.0
        );
        assert_eq!(buf[4 + 72 + 40 * n], 2);
        let d = RecordedSnapshot::decode(&buf).unwrap();
        assert_eq!(d.snapshot, s);
        assert_eq!(d.kind, SnapshotKind::Periodic);
    }

    #[test]
    fn dv_factor_is_exact_for_engine_style_products() {
        // the engine computes dv = [-f·rx, -f·ry] with f = b / r²
        let mut x: u64 = 0x9E3779B97F4A7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut inexact = 0;
        for _ in 0..100_000 {
            let a = next() * std::f64::consts::TAU;
            let r = [a.cos(), a.sin()];
            let r2 = r[0] * r[0] + r[1] * r[1];
            let b = -(next() * 5.0 + 1e-6);
            let f = b / r2;
            let dv = [-f * r[0], -f * r[1]];
            let (s, exact) = dv_factor(r, dv);
            inexact += u64::from(!exact);
            for k in 0..2 {
                assert!((s * r[k] - dv[k]).abs() <= 1e-15 * dv[k].abs().max(1.0));
            }
        }
        assert_eq!(inexact, 0);
    }
}
