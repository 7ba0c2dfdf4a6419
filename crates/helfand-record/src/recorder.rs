//! The recording observer. [`Recorder`] runs on the simulation thread: it only copies each
//! collision into a batch buffer and keeps the running Helfand moments; full batches go over a
//! bounded channel to a writer thread that owns the [`McapSink`] (CDR encoding, zstd, file I/O).
//! Stopping a run (SIGINT) is not its business: whoever ends the run tells [`Recorder::finish`]
//! why it ended.

use crate::error::RecordError;
use crate::format::*;
use crate::moments::MomentAccumulator;
use crate::sink::{McapSink, RecordingStats, SinkOptions};
use helfand_engine::{
    theory::Enskog, Checkpoint, Collision, Control, Measure, Observer, ObserverError,
    ObserverResult, Phase, RunOutcome, RunPlan, Snapshot, State, SystemConfig, RNG_NAME,
};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::thread::JoinHandle;
use std::time::Duration;

/// CPU time the calling thread has used, in seconds (Linux: /proc/thread-self/schedstat; `None`
/// elsewhere). Used to report what the writer thread costs.
pub fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

impl EndReason {
    /// Why a run that returned `outcome` ended: the plan was completed, or an observer (the
    /// SIGINT observer, a time budget, …) stopped it early.
    pub fn of_run(outcome: &RunOutcome) -> Self {
        if outcome.stopped_early {
            EndReason::Interrupted
        } else {
            EndReason::Completed
        }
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
    /// Options of the file writer (chunk size, compression, overwrite).
    pub sink: SinkOptions,
    /// The recording a resumed run continues, named in the run description.
    pub parent: Option<ParentRun>,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            record_equilibration: false,
            snapshot_every: None,
            batch_size: 4096,
            sink: SinkOptions::default(),
            parent: None,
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
        lattice: config.lattice,
        seed: config.seed,
        cells: config.cells,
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
        parent: options.parent.clone(),
    }
}

enum ToWriter {
    Batch(u64, Vec<Collision>),
    Snapshot(Box<Snapshot>, SnapshotKind),
    Measurement(Box<Measurement>),
    Checkpoint(Box<Checkpoint>),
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
            Ok(ToWriter::Checkpoint(c)) => sink.write_checkpoint(&c)?,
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
        })
    }

    /// The path the recording will have when finished (it is written under [`crate::partial_path`]
    /// until then).
    pub fn path(&self) -> &Path {
        &self.path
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

    /// Writes the run end with `reason` (see [`EndReason::of_run`]), waits for the file to be
    /// complete and returns what it holds. After a run that failed (so `finished` was never called)
    /// pass [`EndReason::Aborted`]: the file is closed without a final snapshot.
    pub fn finish(self, reason: EndReason) -> Result<RecordingStats, RecordError> {
        self.finish_with(reason, None)
    }

    /// [`Recorder::finish`], writing first the engine's `checkpoint` of the state the run ended
    /// in (after the end snapshot: `simulate --resume` continues from it exactly). Pass it only
    /// for a run that completed or was interrupted between events; it is left out when the file
    /// has no end snapshot (nothing of the run was recorded).
    pub fn finish_with(
        mut self,
        reason: EndReason,
        checkpoint: Option<&Checkpoint>,
    ) -> Result<RecordingStats, RecordError> {
        if let Some(r) = self.result.take() {
            return r;
        }
        if self.flush_batch().is_err() {
            return self.result.take().expect("send failure stores the error");
        }
        if let Some(c) = checkpoint.filter(|_| self.active && reason != EndReason::Aborted) {
            if self
                .send(ToWriter::Checkpoint(Box::new(c.clone())))
                .is_err()
            {
                return self.result.take().expect("send failure stores the error");
            }
        }
        if self.send(ToWriter::End(reason)).is_err() {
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
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, c: &Collision, state: &State) -> ObserverResult {
        if !self.active {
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
        if self.batch.len() >= self.batch_size {
            self.flush_batch()?;
        }
        if c.time >= self.next_snapshot {
            self.snapshot(state, SnapshotKind::Periodic)?;
            let every = self.snapshot_every.unwrap_or(f64::INFINITY);
            while self.next_snapshot <= c.time {
                self.next_snapshot += every;
            }
        }
        Ok(Control::Continue)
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
        Ok(Control::Continue)
    }

    /// The final snapshot; the run end follows in [`Recorder::finish`], which learns why the run
    /// ended from its caller.
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        if self.handle.is_none() || !self.active {
            return Ok(());
        }
        self.snapshot(state, SnapshotKind::End)
    }
}
