//! Writing recordings. [`Recorder`] is the engine observer: on the simulation thread it only copies
//! each collision into a batch buffer and keeps the running Helfand moments; full batches go over a
//! bounded channel to a writer thread that owns the [`McapSink`] (CDR encoding, zstd, file I/O).

use crate::error::RecordError;
use crate::format::*;
use crate::moments::MomentAccumulator;
use crate::schemas::*;
use helfand_engine::{
    theory::Enskog, Collision, Control, Measure, Observer, ObserverError, ObserverResult, Phase,
    RunPlan, Snapshot, State, SystemConfig, RNG_NAME,
};
use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Options of the file layout and of durability.
#[derive(Debug, Clone)]
pub struct SinkOptions {
    /// Target uncompressed chunk size in bytes. Chunk boundaries depend only on content.
    pub chunk_size: u64,
    pub compression_level: u32,
    /// Close the open chunk if no bytes reached the file for this long (wall time). Only slow runs
    /// (a chunk filling slower than this) are affected, and then chunk boundaries depend on timing.
    pub max_flush_interval: Option<Duration>,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            chunk_size: 1 << 20,
            compression_level: 1,
            max_flush_interval: Some(Duration::from_secs(1)),
        }
    }
}

/// A file that counts the bytes handed to the OS (so the writer thread can tell when a chunk was
/// last written).
struct CountingFile {
    file: File,
    written: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

#[derive(Debug, Clone, Copy)]
struct Channels {
    run: u16,
    snapshot: u16,
    collisions: u16,
    measurement: u16,
    run_end: u16,
}

/// Which channel a message goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Topic {
    Run,
    Snapshot,
    Collisions,
    Measurement,
    RunEnd,
}

impl Topic {
    pub fn from_name(topic: &str) -> Option<Self> {
        Some(match topic {
            TOPIC_RUN => Topic::Run,
            TOPIC_SNAPSHOT => Topic::Snapshot,
            TOPIC_COLLISIONS => Topic::Collisions,
            TOPIC_MEASUREMENT => Topic::Measurement,
            TOPIC_RUN_END => Topic::RunEnd,
            _ => return None,
        })
    }
}

/// The MCAP file being written: metadata, channels, messages in simulation order, statistics for
/// the run end.
pub struct McapSink {
    path: PathBuf,
    writer: Writer<NoSeek<CountingFile>>,
    written: Arc<AtomicU64>,
    channels: Channels,
    sequence: [u32; 5],
    buf: Vec<u8>,
    end: RunEnd,
    options: SinkOptions,
    messages: u64,
    last_bytes: u64,
    last_change: Instant,
    messages_at_change: u64,
}

fn json_metadata(name: &str, json: &str) -> Metadata {
    let mut metadata = BTreeMap::new();
    metadata.insert("format_version".to_string(), FORMAT_VERSION.to_string());
    metadata.insert("json".to_string(), json.to_string());
    Metadata {
        name: name.to_string(),
        metadata,
    }
}

impl McapSink {
    /// Creates the file and writes the header, the run description (metadata first, then as the
    /// first message) and the channels.
    pub fn create(
        path: &Path,
        description: &RunDescription,
        options: SinkOptions,
    ) -> Result<Self, RecordError> {
        let json = serde_json::to_string(description).expect("serialisable");
        Self::create_with_json(path, &json, options)
    }

    pub(crate) fn create_with_json(
        path: &Path,
        description_json: &str,
        options: SinkOptions,
    ) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|e| RecordError::io(path, e))?;
        let written = Arc::new(AtomicU64::new(0));
        let sink = CountingFile {
            file,
            written: written.clone(),
        };
        let w = |e: mcap::McapError| RecordError::write(path, e);
        let opts = WriteOptions::new()
            .profile(PROFILE)
            .library(format!("helfand-record/{}", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .compression_level(options.compression_level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .disable_seeking(true);
        let mut writer = opts.create(NoSeek::new(sink)).map_err(w)?;
        // metadata before any channel record: writing it later would close a chunk
        writer
            .write_metadata(&json_metadata(METADATA_RUN, description_json))
            .map_err(w)?;
        let none = BTreeMap::new();
        let json_schema = |writer: &mut Writer<_>, name: &str, text: &str| {
            writer.add_schema(name, "jsonschema", text.as_bytes())
        };
        let run_schema = json_schema(&mut writer, RUN_SCHEMA_NAME, RUN_SCHEMA).map_err(w)?;
        let snap_schema = writer
            .add_schema(SNAPSHOT_SCHEMA_NAME, "ros2msg", SNAPSHOT_SCHEMA.as_bytes())
            .map_err(w)?;
        let batch_schema = writer
            .add_schema(BATCH_SCHEMA_NAME, "ros2msg", BATCH_SCHEMA.as_bytes())
            .map_err(w)?;
        let meas_schema =
            json_schema(&mut writer, MEASUREMENT_SCHEMA_NAME, MEASUREMENT_SCHEMA).map_err(w)?;
        let end_schema =
            json_schema(&mut writer, RUN_END_SCHEMA_NAME, RUN_END_SCHEMA).map_err(w)?;
        let channels = Channels {
            run: writer
                .add_channel(run_schema, TOPIC_RUN, "json", &none)
                .map_err(w)?,
            snapshot: writer
                .add_channel(snap_schema, TOPIC_SNAPSHOT, "cdr", &none)
                .map_err(w)?,
            collisions: writer
                .add_channel(batch_schema, TOPIC_COLLISIONS, "cdr", &none)
                .map_err(w)?,
            measurement: writer
                .add_channel(meas_schema, TOPIC_MEASUREMENT, "json", &none)
                .map_err(w)?,
            run_end: writer
                .add_channel(end_schema, TOPIC_RUN_END, "json", &none)
                .map_err(w)?,
        };
        let mut s = McapSink {
            path: path.to_path_buf(),
            writer,
            written,
            channels,
            sequence: [0; 5],
            buf: Vec::new(),
            end: RunEnd {
                reason: EndReason::Aborted,
                events: 0,
                first_event: None,
                end_event: None,
                first_event_time: None,
                last_event_time: None,
                start_time: None,
                end_time: None,
                batches: 0,
                snapshots: 0,
                measurements: 0,
                dv_inexact: 0,
            },
            options,
            messages: 0,
            last_bytes: 0,
            last_change: Instant::now(),
            messages_at_change: 0,
        };
        s.message(
            Topic::Run,
            0,
            description_json.as_bytes().to_vec().as_slice(),
        )?;
        Ok(s)
    }

    fn message(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> Result<(), RecordError> {
        let (channel_id, k) = match topic {
            Topic::Run => (self.channels.run, 0),
            Topic::Snapshot => (self.channels.snapshot, 1),
            Topic::Collisions => (self.channels.collisions, 2),
            Topic::Measurement => (self.channels.measurement, 3),
            Topic::RunEnd => (self.channels.run_end, 4),
        };
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence[k],
            log_time,
            publish_time: log_time,
        };
        self.sequence[k] = self.sequence[k].wrapping_add(1);
        self.messages += 1;
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| RecordError::write(&self.path, e))
    }

    fn note_batch(&mut self, first: u64, n: u64, t0: f64, t1: f64) -> Result<(), RecordError> {
        if let Some(end) = self.end.end_event {
            if first != end {
                return Err(RecordError::write(
                    &self.path,
                    format!("collision batch starts at event {first}, expected {end}"),
                ));
            }
        }
        self.end.first_event.get_or_insert(first);
        self.end.first_event_time.get_or_insert(t0);
        self.end.end_event = Some(first + n);
        self.end.last_event_time = Some(t1);
        self.end.events += n;
        self.end.batches += 1;
        Ok(())
    }

    /// A batch of events as the engine reported them; `first_event` is the index of the first.
    pub fn write_events(
        &mut self,
        first_event: u64,
        events: &[Collision],
    ) -> Result<(), RecordError> {
        if events.is_empty() {
            return Ok(());
        }
        let mut buf = std::mem::take(&mut self.buf);
        self.end.dv_inexact += CollisionBatch::encode_events(first_event, events, &mut buf);
        let (t0, t1) = (events[0].time, events[events.len() - 1].time);
        self.note_batch(first_event, events.len() as u64, t0, t1)?;
        let r = self.message(Topic::Collisions, log_time(t0), &buf);
        self.buf = buf;
        r
    }

    /// A batch already encoded (used by recover).
    pub(crate) fn write_batch_raw(
        &mut self,
        batch: &CollisionBatch,
        data: &[u8],
        log_time: u64,
    ) -> Result<(), RecordError> {
        if batch.is_empty() {
            return Ok(());
        }
        self.note_batch(
            batch.first_event,
            batch.len() as u64,
            batch.time[0],
            batch.time[batch.len() - 1],
        )?;
        self.message(Topic::Collisions, log_time, data)
    }

    fn note_snapshot(&mut self, time: f64) {
        self.end.snapshots += 1;
        self.end.start_time.get_or_insert(time);
        self.end.end_time = Some(time);
    }

    pub fn write_snapshot(&mut self, s: &Snapshot, kind: SnapshotKind) -> Result<(), RecordError> {
        let mut buf = std::mem::take(&mut self.buf);
        RecordedSnapshot::encode(s, kind, &mut buf);
        self.note_snapshot(s.time);
        let r = self.message(Topic::Snapshot, log_time(s.time), &buf);
        self.buf = buf;
        r
    }

    pub(crate) fn write_snapshot_raw(
        &mut self,
        time: f64,
        data: &[u8],
        log_time: u64,
    ) -> Result<(), RecordError> {
        self.note_snapshot(time);
        self.message(Topic::Snapshot, log_time, data)
    }

    pub fn write_measurement(&mut self, m: &Measurement) -> Result<(), RecordError> {
        let json = serde_json::to_vec(m).expect("serialisable");
        self.write_measurement_raw(&json, log_time(m.time))
    }

    pub(crate) fn write_measurement_raw(
        &mut self,
        data: &[u8],
        log_time: u64,
    ) -> Result<(), RecordError> {
        self.end.measurements += 1;
        self.message(Topic::Measurement, log_time, data)
    }

    /// Durability: closes the open chunk if nothing reached the file for the flush interval.
    pub fn tick(&mut self) -> Result<(), RecordError> {
        let Some(interval) = self.options.max_flush_interval else {
            return Ok(());
        };
        let bytes = self.written.load(Ordering::Relaxed);
        let now = Instant::now();
        if bytes != self.last_bytes {
            self.last_bytes = bytes;
            self.last_change = now;
            // the message that made the writer close a chunk went into the next one
            self.messages_at_change = self.messages.saturating_sub(1);
        } else if self.messages > self.messages_at_change
            && now.duration_since(self.last_change) >= interval
        {
            self.writer
                .flush()
                .map_err(|e| RecordError::write(&self.path, e))?;
            self.last_bytes = self.written.load(Ordering::Relaxed);
            self.last_change = now;
            self.messages_at_change = self.messages;
        }
        Ok(())
    }

    /// Events written so far.
    pub fn events(&self) -> u64 {
        self.end.events
    }

    /// Writes the run end (message and metadata), the summary and the footer.
    pub fn finish(mut self, reason: EndReason) -> Result<RecordingStats, RecordError> {
        self.end.reason = reason;
        let json = serde_json::to_string(&self.end).expect("serialisable");
        let t = self
            .end
            .end_time
            .or(self.end.last_event_time)
            .unwrap_or(0.0);
        self.message(Topic::RunEnd, log_time(t), json.as_bytes())?;
        let w = |e: mcap::McapError| RecordError::write(&self.path, e);
        self.writer
            .write_metadata(&json_metadata(METADATA_RUN_END, &json))
            .map_err(w)?;
        self.writer.finish().map_err(w)?;
        // everything is with the OS now (the file is unbuffered), which is what survives a crash
        // of the process; no fsync, which would only add power-loss safety at a price
        drop(self.writer.into_inner());
        Ok(RecordingStats {
            path: self.path,
            bytes: self.written.load(Ordering::Relaxed),
            end: self.end,
            writer_cpu_seconds: None,
        })
    }
}

/// CPU time the calling thread has used, in seconds (Linux: /proc/thread-self/schedstat; `None`
/// elsewhere). Used to report what the writer thread costs.
pub fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingStats {
    pub path: PathBuf,
    pub bytes: u64,
    pub end: RunEnd,
    /// CPU seconds the writer thread used (encoding, compression, I/O), where measurable.
    pub writer_cpu_seconds: Option<f64>,
}

impl RecordingStats {
    pub fn bytes_per_collision(&self) -> f64 {
        self.bytes as f64 / self.end.events.max(1) as f64
    }
}

/// Options of a [`Recorder`].
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// Also record the equilibration phase (with a snapshot at its start).
    pub record_equilibration: bool,
    /// Extra snapshots every this much simulated time (at the first collision at or after).
    pub snapshot_every: Option<f64>,
    /// Events per collision batch message.
    pub batch_size: usize,
    pub sink: SinkOptions,
    /// When set (e.g. by a SIGINT handler), the recorder stops the run at the next batch or sample.
    pub stop: Option<Arc<AtomicBool>>,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            record_equilibration: false,
            snapshot_every: None,
            batch_size: 4096,
            sink: SinkOptions::default(),
            stop: None,
        }
    }
}

/// The run description of a configuration and plan.
pub fn describe(
    config: &SystemConfig,
    plan: &RunPlan,
    box_size: [f64; 2],
    options: &RecordOptions,
) -> RunDescription {
    let (measure_collisions, measure_time) = match plan.measure {
        Measure::Collisions(c) => (Some(c), None),
        Measure::Time(t) => (None, Some(t)),
    };
    RunDescription {
        format: FORMAT_NAME.to_string(),
        format_version: FORMAT_VERSION,
        helfand_version: env!("CARGO_PKG_VERSION").to_string(),
        n: config.n,
        nu: config.nu,
        lattice: config.lattice.name().to_string(),
        seed: config.seed,
        rng: RNG_NAME.to_string(),
        box_size,
        sigma: 1.0,
        mass: 1.0,
        k_b_t: 1.0,
        sample_dt: plan.sample_dt,
        equilibration_collisions: plan.equilibrate_collisions,
        measure_collisions,
        measure_time,
        record_equilibration: options.record_equilibration,
        snapshot_every: options.snapshot_every,
        batch_size: options.batch_size as u32,
        enskog: Enskog::henderson(config.nu),
    }
}

enum ToWriter {
    Batch(u64, Vec<Collision>),
    Snapshot(Box<Snapshot>, SnapshotKind),
    Measurement(Box<Measurement>),
    End(EndReason),
}

fn writer_thread(
    sink: McapSink,
    rx: Receiver<ToWriter>,
    recycle: mpsc::Sender<Vec<Collision>>,
) -> Result<RecordingStats, RecordError> {
    let cpu = thread_cpu_seconds();
    let mut stats = writer_loop(sink, rx, recycle)?;
    stats.writer_cpu_seconds = cpu.zip(thread_cpu_seconds()).map(|(a, b)| b - a);
    Ok(stats)
}

fn writer_loop(
    mut sink: McapSink,
    rx: Receiver<ToWriter>,
    recycle: mpsc::Sender<Vec<Collision>>,
) -> Result<RecordingStats, RecordError> {
    let poll = sink
        .options
        .max_flush_interval
        .map_or(Duration::from_secs(3600), |d| {
            (d / 4).max(Duration::from_millis(1))
        });
    loop {
        match rx.recv_timeout(poll) {
            Ok(ToWriter::Batch(first, mut events)) => {
                sink.write_events(first, &events)?;
                events.clear();
                let _ = recycle.send(events);
            }
            Ok(ToWriter::Snapshot(s, kind)) => sink.write_snapshot(&s, kind)?,
            Ok(ToWriter::Measurement(m)) => sink.write_measurement(&m)?,
            Ok(ToWriter::End(reason)) => return sink.finish(reason),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return sink.finish(EndReason::Aborted),
        }
        sink.tick()?;
    }
}

/// The recording observer. Create it before the run, pass it (alone or in a tuple) to
/// [`helfand_engine::run`], then call [`Recorder::finish`].
pub struct Recorder {
    path: PathBuf,
    tx: Option<SyncSender<ToWriter>>,
    recycled: Receiver<Vec<Collision>>,
    handle: Option<JoinHandle<Result<RecordingStats, RecordError>>>,
    result: Option<Result<RecordingStats, RecordError>>,
    batch: Vec<Collision>,
    batch_first: u64,
    batch_size: usize,
    active: bool,
    measuring: bool,
    moments: MomentAccumulator,
    snapshot_every: Option<f64>,
    next_snapshot: f64,
    record_equilibration: bool,
    stop: Option<Arc<AtomicBool>>,
    interrupted: bool,
    /// Collisions seen while not recording.
    idle: u32,
}

impl Recorder {
    /// Creates the file (the run description is written at once) and starts the writer thread.
    pub fn create(
        path: &Path,
        config: &SystemConfig,
        plan: &RunPlan,
        box_size: [f64; 2],
        options: RecordOptions,
    ) -> Result<Self, RecordError> {
        if options.batch_size == 0 {
            return Err(RecordError::write(path, "batch size must be at least 1"));
        }
        if let Some(every) = options.snapshot_every {
            if !(every.is_finite() && every > 0.0) {
                return Err(RecordError::write(
                    path,
                    format!("snapshot interval must be a finite time > 0, got {every}"),
                ));
            }
        }
        let description = describe(config, plan, box_size, &options);
        let sink = McapSink::create(path, &description, options.sink.clone())?;
        let (tx, rx) = mpsc::sync_channel(8);
        let (recycle_tx, recycled) = mpsc::channel();
        let handle = std::thread::Builder::new()
            .name("helfand-record".into())
            .spawn(move || writer_thread(sink, rx, recycle_tx))
            .map_err(|e| RecordError::io(path, e))?;
        Ok(Recorder {
            path: path.to_path_buf(),
            tx: Some(tx),
            recycled,
            handle: Some(handle),
            result: None,
            batch: Vec::with_capacity(options.batch_size),
            batch_first: 0,
            batch_size: options.batch_size,
            active: false,
            measuring: false,
            moments: MomentAccumulator::default(),
            snapshot_every: options.snapshot_every,
            next_snapshot: f64::INFINITY,
            record_equilibration: options.record_equilibration,
            stop: options.stop,
            interrupted: false,
            idle: 0,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the run was stopped through the stop flag.
    pub fn interrupted(&self) -> bool {
        self.interrupted
    }

    /// Joins the writer thread and returns its result.
    fn join(&mut self) -> Result<RecordingStats, RecordError> {
        self.tx = None;
        match self.handle.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err(RecordError::write(&self.path, "writer thread panicked"))),
            None => Err(RecordError::write(&self.path, "recorder already finished")),
        }
    }

    fn send(&mut self, msg: ToWriter) -> Result<(), ObserverError> {
        let sent = match &self.tx {
            Some(tx) => tx.send(msg).is_ok(),
            None => false,
        };
        if sent {
            return Ok(());
        }
        // the writer thread stopped: its error says why
        let e = match self.join() {
            Err(e) => e,
            Ok(_) => RecordError::write(&self.path, "writer thread ended early"),
        };
        let text = e.to_string();
        self.result = Some(Err(e));
        Err(text.into())
    }

    fn flush_batch(&mut self) -> Result<(), ObserverError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let fresh = self
            .recycled
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.batch_size));
        let full = std::mem::replace(&mut self.batch, fresh);
        self.send(ToWriter::Batch(self.batch_first, full))
    }

    fn snapshot(&mut self, state: &State, kind: SnapshotKind) -> Result<(), ObserverError> {
        self.flush_batch()?;
        self.send(ToWriter::Snapshot(Box::new(state.snapshot()), kind))
    }

    fn check_stop(&mut self) -> Control {
        if self
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
        {
            self.interrupted = true;
            Control::Stop
        } else {
            Control::Continue
        }
    }

    /// Waits for the file to be complete and returns what it holds. After a run that failed
    /// (so `finished` was never called) the file is closed without a final snapshot.
    pub fn finish(mut self) -> Result<RecordingStats, RecordError> {
        if let Some(r) = self.result.take() {
            return r;
        }
        if self.flush_batch().is_err() {
            return self.result.take().expect("send failure stores the error");
        }
        if self.send(ToWriter::End(EndReason::Aborted)).is_err() {
            return self.result.take().expect("send failure stores the error");
        }
        self.join()
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.handle.is_some() {
            let _ = self.flush_batch();
            let _ = self.join();
        }
    }
}

impl Observer for Recorder {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        match phase {
            Phase::Equilibration => {
                if self.record_equilibration {
                    self.active = true;
                    self.snapshot(state, SnapshotKind::RecordingStart)?;
                    self.next_snapshot =
                        state.time() + self.snapshot_every.unwrap_or(f64::INFINITY);
                }
            }
            Phase::Measurement => {
                self.active = true;
                self.measuring = true;
                self.moments = MomentAccumulator::start(state);
                self.snapshot(state, SnapshotKind::MeasurementStart)?;
                self.next_snapshot = state.time() + self.snapshot_every.unwrap_or(f64::INFINITY);
            }
        }
        Ok(self.check_stop())
    }

    #[inline]
    fn collision(&mut self, c: &Collision, state: &State) -> ObserverResult {
        if !self.active {
            // an unrecorded equilibration still stops on SIGINT/SIGTERM
            self.idle = self.idle.wrapping_add(1);
            if self.idle % 4096 == 0 {
                return Ok(self.check_stop());
            }
            return Ok(Control::Continue);
        }
        if self.measuring {
            self.moments.collision(
                c,
                state.velocity(c.i as usize),
                state.velocity(c.j as usize),
            );
        }
        if self.batch.is_empty() {
            self.batch_first = state.collisions() - 1;
        }
        self.batch.push(*c);
        let mut control = Control::Continue;
        if self.batch.len() >= self.batch_size {
            self.flush_batch()?;
            control = self.check_stop();
        }
        if c.time >= self.next_snapshot {
            self.snapshot(state, SnapshotKind::Periodic)?;
            let every = self.snapshot_every.unwrap_or(f64::INFINITY);
            while self.next_snapshot <= c.time {
                self.next_snapshot += every;
            }
        }
        Ok(control)
    }

    fn sample(&mut self, state: &State) -> ObserverResult {
        if !self.measuring {
            return Ok(Control::Continue);
        }
        self.flush_batch()?;
        self.moments.resum(state);
        let t = state.time();
        let ke = self.moments.kinetic_energy();
        let p = self.moments.momentum();
        let m = Measurement {
            time: t,
            collisions: state.collisions(),
            measurement_collisions: self.moments.collisions(),
            kinetic_energy: ke,
            momentum: XY { x: p[0], y: p[1] },
            z_running: self.moments.z_running(t, ke),
            helfand: self.moments.at(t),
        };
        self.send(ToWriter::Measurement(Box::new(m)))?;
        Ok(self.check_stop())
    }

    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        if self.handle.is_none() {
            return Ok(());
        }
        let reason = if self.interrupted {
            EndReason::Interrupted
        } else {
            EndReason::Completed
        };
        if self.active {
            self.snapshot(state, SnapshotKind::End)?;
        }
        self.send(ToWriter::End(reason))?;
        let r = self.join();
        let out = match &r {
            Ok(_) => Ok(()),
            Err(e) => Err(e.to_string().into()),
        };
        self.result = Some(r);
        out
    }
}
