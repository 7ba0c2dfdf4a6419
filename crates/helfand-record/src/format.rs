//! The recording format: topics, schema texts, the CDR byte layouts of the binary messages and the
//! JSON documents. `recordings/FORMAT.md` describes the same thing for readers in other languages;
//! the two must agree (the tests check the layouts against the offsets written there).

use helfand_engine::Collision;
use serde::{Deserialize, Serialize};

/// Format version written into every recording. Readers accept every version up to this one.
pub const FORMAT_VERSION: u32 = 1;
/// The MCAP header's `profile` field: marks a helfand recording.
pub const PROFILE: &str = "helfand";
/// The `format` field of the run description.
pub const FORMAT_NAME: &str = "helfand-recording";

/// The channels of a recording. Each has one row in [`TOPICS`] (its MCAP topic, schema and
/// encodings); channel ids and sequence counters are arrays indexed by `topic as usize`.
///
/// Adding a channel: a variant here, in [`Topic::ALL`] and its row in [`TOPICS`] (plus, for a
/// JSON channel, its schema text in `schemas.rs`), and a `write_…` method on the sink (`sink.rs`)
/// that calls `McapSink::message`. The sink creates the channel, readers skip it until they
/// decode it (`reader.rs`, `Item`), `recover` copies it. Channels are created in the order of
/// [`Topic::ALL`]: append, never reorder (the channel ids and so the bytes of every recording
/// follow it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    Run,
    Snapshot,
    Collisions,
    Measurement,
    RunEnd,
    Checkpoint,
}

/// How one topic appears in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    /// The MCAP channel topic.
    pub name: &'static str,
    pub schema_name: &'static str,
    /// `jsonschema` or `ros2msg`.
    pub schema_encoding: &'static str,
    pub schema: &'static str,
    /// `json` or `cdr`.
    pub message_encoding: &'static str,
}

/// The row of each [`Topic`], in the order of [`Topic::ALL`].
pub const TOPICS: [TopicSpec; Topic::COUNT] = [
    TopicSpec {
        name: "/helfand/run",
        schema_name: crate::schemas::RUN_SCHEMA_NAME,
        schema_encoding: "jsonschema",
        schema: crate::schemas::RUN_SCHEMA,
        message_encoding: "json",
    },
    TopicSpec {
        name: "/helfand/snapshot",
        schema_name: SNAPSHOT_SCHEMA_NAME,
        schema_encoding: "ros2msg",
        schema: SNAPSHOT_SCHEMA,
        message_encoding: "cdr",
    },
    TopicSpec {
        name: "/helfand/collisions",
        schema_name: BATCH_SCHEMA_NAME,
        schema_encoding: "ros2msg",
        schema: BATCH_SCHEMA,
        message_encoding: "cdr",
    },
    TopicSpec {
        name: "/helfand/measurement",
        schema_name: crate::schemas::MEASUREMENT_SCHEMA_NAME,
        schema_encoding: "jsonschema",
        schema: crate::schemas::MEASUREMENT_SCHEMA,
        message_encoding: "json",
    },
    TopicSpec {
        name: "/helfand/run_end",
        schema_name: crate::schemas::RUN_END_SCHEMA_NAME,
        schema_encoding: "jsonschema",
        schema: crate::schemas::RUN_END_SCHEMA,
        message_encoding: "json",
    },
    TopicSpec {
        name: "/helfand/checkpoint",
        schema_name: CHECKPOINT_SCHEMA_NAME,
        schema_encoding: "ros2msg",
        schema: CHECKPOINT_SCHEMA,
        message_encoding: "cdr",
    },
];

impl Topic {
    /// Every topic, in channel order.
    pub const ALL: [Topic; 6] = [
        Topic::Run,
        Topic::Snapshot,
        Topic::Collisions,
        Topic::Measurement,
        Topic::RunEnd,
        Topic::Checkpoint,
    ];
    pub const COUNT: usize = Self::ALL.len();

    /// This topic's row of [`TOPICS`].
    pub const fn spec(self) -> &'static TopicSpec {
        &TOPICS[self as usize]
    }

    /// The MCAP channel topic.
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// The topic of an MCAP channel topic name; `None` for a foreign channel.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// Metadata record names: the run description (before the first message) and the run end
/// (after the last message).
pub const METADATA_RUN: &str = "helfand.run";
pub const METADATA_RUN_END: &str = "helfand.run_end";

pub const SNAPSHOT_SCHEMA_NAME: &str = "helfand_msgs/msg/Snapshot";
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

pub const CHECKPOINT_SCHEMA_NAME: &str = "helfand_msgs/msg/EngineCheckpoint";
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

pub const BATCH_SCHEMA_NAME: &str = "helfand_msgs/msg/CollisionBatch";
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
    RecordingStart = 0,
    MeasurementStart = 1,
    Periodic = 2,
    End = 3,
}

impl SnapshotKind {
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

/// Simulated time to MCAP `log_time`: 1 time unit = 1 s, rounded to the nanosecond. The exact
/// time is in the payload.
pub fn log_time(t: f64) -> u64 {
    if t <= 0.0 {
        0
    } else {
        (t * 1e9).round() as u64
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

/// Little-endian CDR writer (encapsulation 00 01 00 00; alignment relative to the byte after it).
pub(crate) struct Cdr<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> Cdr<'a> {
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        Cdr { buf }
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    pub fn u8(&mut self, x: u8) {
        self.buf.push(x);
    }
    pub fn u32(&mut self, x: u32) {
        self.align(4);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn u64(&mut self, x: u64) {
        self.align(8);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.align(8);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    fn len(&mut self, n: usize) {
        self.align(4);
        self.buf.extend_from_slice(&(n as u32).to_le_bytes());
    }
    pub fn f64s(&mut self, xs: impl ExactSizeIterator<Item = f64>) {
        self.len(xs.len());
        self.align(8);
        for x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn u32s(&mut self, xs: impl ExactSizeIterator<Item = u32>) {
        self.len(xs.len());
        for x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn i32s(&mut self, xs: impl ExactSizeIterator<Item = i32>) {
        self.len(xs.len());
        for x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn u8s(&mut self, xs: &[u8]) {
        self.len(xs.len());
        self.buf.extend_from_slice(xs);
    }
}

/// Little-endian CDR reader, the mirror of [`Cdr`].
pub(crate) struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

pub(crate) type CdrResult<T> = Result<T, String>;

impl<'a> CdrReader<'a> {
    pub fn new(data: &'a [u8]) -> CdrResult<Self> {
        if data.len() < 4 || data[..2] != [0x00, 0x01] {
            return Err("payload is not little-endian CDR (encapsulation 00 01)".into());
        }
        Ok(CdrReader { data, pos: 4 })
    }
    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }
    fn take(&mut self, n: usize) -> CdrResult<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(format!(
                "payload ends at byte {} but a field needs bytes {}..{}",
                self.data.len(),
                self.pos,
                self.pos.saturating_add(n)
            )),
        }
    }
    pub fn u8(&mut self) -> CdrResult<u8> {
        Ok(self.take(1)?[0])
    }
    pub fn u32(&mut self) -> CdrResult<u32> {
        self.align(4);
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    pub fn u64(&mut self) -> CdrResult<u64> {
        self.align(8);
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    pub fn f64(&mut self) -> CdrResult<f64> {
        self.align(8);
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn len(&mut self) -> CdrResult<usize> {
        self.align(4);
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")) as usize)
    }
    pub fn f64s(&mut self) -> CdrResult<Vec<f64>> {
        let n = self.len()?;
        self.align(8);
        let bytes = self.take(n.checked_mul(8).ok_or("sequence too long")?)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }
    pub fn u32s(&mut self) -> CdrResult<Vec<u32>> {
        let n = self.len()?;
        let bytes = self.take(n.checked_mul(4).ok_or("sequence too long")?)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect())
    }
    pub fn i32s(&mut self) -> CdrResult<Vec<i32>> {
        Ok(self.u32s()?.into_iter().map(|x| x as i32).collect())
    }
    pub fn u8s(&mut self) -> CdrResult<Vec<u8>> {
        let n = self.len()?;
        Ok(self.take(n)?.to_vec())
    }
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
    pub first_event: u64,
    pub time: Vec<f64>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub r_x: Vec<f64>,
    pub r_y: Vec<f64>,
    pub dv_factor: Vec<f64>,
}

impl CollisionBatch {
    pub fn len(&self) -> usize {
        self.time.len()
    }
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
    pub kind: SnapshotKind,
    pub snapshot: helfand_engine::Snapshot,
}

impl RecordedSnapshot {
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

/// The run description: everything needed to re-run or re-analyse the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDescription {
    pub format: String,
    pub format_version: u32,
    pub helfand_version: String,
    pub n: usize,
    pub nu: f64,
    /// The start lattice, stored as its name ("square", "triangular"); an unknown name makes the
    /// run description unreadable (a one-line error), not a silent square start.
    pub lattice: helfand_engine::Lattice,
    pub seed: u64,
    /// `[columns, rows]` of a triangular start given explicitly (`SystemConfig::cells`); absent
    /// when the start chose its own (the box then says which), so older files read unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<[usize; 2]>,
    pub rng: String,
    pub box_size: [f64; 2],
    pub sigma: f64,
    pub mass: f64,
    #[serde(rename = "k_B_T")]
    pub k_b_t: f64,
    /// Interval of the periodic measurements (simulated time), if any.
    pub sample_dt: Option<f64>,
    pub equilibration_collisions: u64,
    /// Length of the measurement phase: a number of collisions or a simulated time.
    pub measure_collisions: Option<u64>,
    pub measure_time: Option<f64>,
    pub record_equilibration: bool,
    pub snapshot_every: Option<f64>,
    /// Largest number of events in one collision batch.
    pub batch_size: u32,
    /// Enskog predictions with Henderson's g₂ at `nu`.
    pub enskog: helfand_engine::theory::Enskog,
    /// The recording this run continues (`simulate --resume`); absent for a run from its
    /// initial state, so older files read unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<ParentRun>,
}

/// Where a resumed run starts: its parent recording and the state it continues from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParentRun {
    /// The parent recording's file name, as it was given.
    pub file: String,
    /// The parent's end: the event index of this run's first collision, and the time.
    pub event_index: u64,
    pub time: f64,
    /// `checkpoint`: continued from the parent's engine checkpoint, so the collisions are
    /// exactly those the parent run would have gone on with; `snapshot`: started afresh from the
    /// parent's last snapshot (the parent has no checkpoint), a new trajectory of that state;
    /// `branch`: the parent's last positions with new velocities from this run's seed.
    pub continuation: Continuation,
    /// The parent's run description had its own parent (a chain of resumed runs): its file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grandparent: Option<String>,
}

/// How a resumed run continues its parent ([`ParentRun::continuation`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Continuation {
    Checkpoint,
    Snapshot,
    /// The parent's last positions with velocities drawn afresh from this run's seed
    /// (`simulate --resume REC --branch-seed S`): an independent trajectory.
    Branch,
}

/// One periodic measurement (JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    pub time: f64,
    /// Collisions since the start of the run (both phases).
    pub collisions: u64,
    /// Collisions since the start of the measurement phase.
    pub measurement_collisions: u64,
    pub kinetic_energy: f64,
    pub momentum: XY,
    /// Z = P/(n k_BT) from the virial since the start of the measurement phase (null at its start).
    pub z_running: Option<f64>,
    pub helfand: HelfandMoments,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XY {
    pub x: f64,
    pub y: f64,
}

/// Kinetic part (time integral of the rate) and collisional part (sum of jumps) of one moment,
/// both zero at the start of the measurement phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Parts {
    pub kinetic: f64,
    pub collisional: f64,
}

/// The Helfand moments of `docs/physics-notes.md` (m = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HelfandMoments {
    /// rate Σ v_x v_y, jump (x_ij δv_y,i + y_ij δv_x,i)/2 (= y_ij δv_x,i for δv_i ∥ r_ij)
    pub shear_xy: Parts,
    /// rate Σ (v_x² − v_y²)/2, jump (x_ij δv_x,i − y_ij δv_y,i)/2
    pub shear_xx_yy: Parts,
    /// raw trace: rate Σ |v|²/2, jump r_ij·δv_i/2 (the analyser subtracts the mean P V t)
    pub bulk_trace: Parts,
    /// rate Σ v_x e, jump x_ij δe_i (e = |v|²/2)
    pub heat_x: Parts,
    /// rate Σ v_y e, jump y_ij δe_i
    pub heat_y: Parts,
}

/// Why a recording ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The run plan was completed.
    Completed,
    /// Stopped by SIGINT/SIGTERM (or an observer) before the plan was complete.
    Interrupted,
    /// The simulation failed or the recorder was dropped without a final state.
    Aborted,
    /// Written by `helfand recover` from a truncated recording.
    Recovered,
}

/// What the recording holds, written at its end (JSON, also as metadata).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEnd {
    pub reason: EndReason,
    /// Collision events in the file.
    pub events: u64,
    /// Index of the first recorded event and one past the last (events = end − first, unless
    /// the file has [`gaps`](Self::gaps)).
    pub first_event: Option<u64>,
    pub end_event: Option<u64>,
    pub first_event_time: Option<f64>,
    pub last_event_time: Option<f64>,
    /// Time of the first and last snapshot.
    pub start_time: Option<f64>,
    pub end_time: Option<f64>,
    pub batches: u64,
    pub snapshots: u64,
    pub measurements: u64,
    /// Events whose dv_factor reproduces the engine's dv_i only to about one ulp.
    pub dv_inexact: u64,
    /// Only in a file written by `helfand recover` from a damaged one: where events were lost,
    /// in file order. Each gap ends at a snapshot from which the next segment of the file starts
    /// (FORMAT.md §6.1). Absent (empty) in every other file, so their bytes do not change.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gaps: Vec<Gap>,
}

/// Events lost in a recovered file: the file continues from the snapshot at event `to_event`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// The first lost event: one past the last event kept before the gap; `None` when nothing
    /// before the gap was kept (the file's beginning was lost).
    pub from_event: Option<u64>,
    /// Time of the last event or snapshot kept before the gap, if any.
    pub from_time: Option<f64>,
    /// Event index of the snapshot the next segment starts from (its first event, if it has any).
    pub to_event: u64,
    /// Time of that snapshot.
    pub to_time: f64,
}

impl Gap {
    /// Events lost in the gap (`None` when the file's beginning was lost: unknown).
    pub fn lost_events(&self) -> Option<u64> {
        self.from_event.map(|f| self.to_event.saturating_sub(f))
    }

    /// One line saying what was lost.
    pub fn describe(&self) -> String {
        match (self.from_event, self.from_time) {
            (Some(f), Some(t)) => format!(
                "events {f}..{} lost (t = {t} to {}); continues from the snapshot at t = {}",
                self.to_event, self.to_time, self.to_time
            ),
            (Some(f), None) => format!(
                "events {f}..{} lost; continues from the snapshot at t = {}",
                self.to_event, self.to_time
            ),
            _ => format!(
                "the beginning was lost; the file starts from the snapshot at t = {} (event {})",
                self.to_time, self.to_event
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_its_own_row_and_name() {
        for (k, topic) in Topic::ALL.into_iter().enumerate() {
            assert_eq!(topic as usize, k, "Topic::ALL is in declaration order");
            assert_eq!(Topic::from_name(topic.name()), Some(topic));
            assert!(topic.name().starts_with("/helfand/"), "{topic:?}");
            let spec = topic.spec();
            let json = spec.message_encoding == "json";
            assert_eq!(spec.schema_encoding == "jsonschema", json, "{topic:?}");
            assert!(json || spec.message_encoding == "cdr", "{topic:?}");
        }
        assert_eq!(Topic::from_name("/chatter"), None);
        // a new variant stops this match compiling; listed here, the assertion checks that it is
        // in Topic::ALL (and so has a row and a channel)
        let every = |t: Topic| match t {
            Topic::Run
            | Topic::Snapshot
            | Topic::Collisions
            | Topic::Measurement
            | Topic::RunEnd
            | Topic::Checkpoint => t,
        };
        for t in [
            Topic::Run,
            Topic::Snapshot,
            Topic::Collisions,
            Topic::Measurement,
            Topic::RunEnd,
            Topic::Checkpoint,
        ] {
            assert!(
                Topic::ALL.contains(&every(t)),
                "{t:?} is missing from Topic::ALL"
            );
        }
    }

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
