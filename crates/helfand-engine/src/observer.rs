//! The interface through which every executed collision, every sample time and every phase change
//! leaves the engine.

use crate::error::ObserverError;
use crate::state::{Snapshot, State};
use std::sync::atomic::{AtomicBool, Ordering};

/// One executed collision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Simulated time of contact.
    pub time: f64,
    /// First disk.
    pub i: u32,
    /// Second disk.
    pub j: u32,
    /// r_i − r_j at contact, minimum image (points from j to i; |r_ij| = σ up to round-off).
    pub r_ij: [f64; 2],
    /// Velocity change of disk i; disk j changes by −dv_i.
    pub dv_i: [f64; 2],
}

impl Collision {
    /// The record's exact bits (time, i, j, r_ij, dv_i): what "bit for bit the same trajectory"
    /// compares.
    pub fn to_bits(&self) -> [u64; 7] {
        [
            self.time.to_bits(),
            u64::from(self.i),
            u64::from(self.j),
            self.r_ij[0].to_bits(),
            self.r_ij[1].to_bits(),
            self.dv_i[0].to_bits(),
            self.dv_i[1].to_bits(),
        ]
    }
}

/// What an observer wants the run to do next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on with the plan.
    Continue,
    /// Stop after this event (the run ends as stopped early).
    Stop,
}

/// What an observer's methods return: what to do next, or the error that stops the run.
pub type ObserverResult = Result<Control, ObserverError>;

/// The two phases of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Collisions that bring the start to equilibrium; not measured.
    Equilibration,
    /// The measured part of the run.
    Measurement,
}

/// Receives what the engine does. All methods see the state *after* the event; positions in the
/// state are computed on demand at the current time, so observing never changes the trajectory.
pub trait Observer {
    /// A phase begins; the state is the one at its start.
    fn phase_started(&mut self, _phase: Phase, _state: &State) -> ObserverResult {
        Ok(Control::Continue)
    }
    /// A collision was executed; `state` already holds the post-collision velocities.
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult;
    /// A sample time of the measurement phase was reached (state at exactly that time).
    fn sample(&mut self, _state: &State) -> ObserverResult {
        Ok(Control::Continue)
    }
    /// The run ended (limit reached or an observer asked to stop).
    fn finished(&mut self, _state: &State) -> Result<(), ObserverError> {
        Ok(())
    }
    /// Asked every [`crate::POLL_EVERY_EVENTS`] events of any kind (collisions, cell crossings,
    /// stale predictions, samples), also through stretches without a collision: for a check
    /// that must not wait for the next collision, such as a stop flag.
    #[inline]
    fn poll(&mut self) -> Control {
        Control::Continue
    }
}

/// Observes nothing.
impl Observer for () {
    #[inline]
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        Ok(Control::Continue)
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        (**self).phase_started(phase, state)
    }
    #[inline]
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult {
        (**self).collision(event, state)
    }
    fn sample(&mut self, state: &State) -> ObserverResult {
        (**self).sample(state)
    }
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        (**self).finished(state)
    }
    #[inline]
    fn poll(&mut self) -> Control {
        (**self).poll()
    }
}

fn both(a: Control, b: Control) -> Control {
    if a == Control::Stop || b == Control::Stop {
        Control::Stop
    } else {
        Control::Continue
    }
}

/// Two observers in sequence; the run stops if either asks to.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        Ok(both(
            self.0.phase_started(phase, state)?,
            self.1.phase_started(phase, state)?,
        ))
    }
    #[inline]
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult {
        Ok(both(
            self.0.collision(event, state)?,
            self.1.collision(event, state)?,
        ))
    }
    fn sample(&mut self, state: &State) -> ObserverResult {
        Ok(both(self.0.sample(state)?, self.1.sample(state)?))
    }
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        self.0.finished(state)?;
        self.1.finished(state)
    }
    #[inline]
    fn poll(&mut self) -> Control {
        both(self.0.poll(), self.1.poll())
    }
}

/// An optional observer (e.g. a recorder only present when asked for).
impl<O: Observer> Observer for Option<O> {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        self.as_mut()
            .map_or(Ok(Control::Continue), |o| o.phase_started(phase, state))
    }
    #[inline]
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult {
        self.as_mut()
            .map_or(Ok(Control::Continue), |o| o.collision(event, state))
    }
    fn sample(&mut self, state: &State) -> ObserverResult {
        self.as_mut()
            .map_or(Ok(Control::Continue), |o| o.sample(state))
    }
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        self.as_mut().map_or(Ok(()), |o| o.finished(state))
    }
    #[inline]
    fn poll(&mut self) -> Control {
        self.as_mut().map_or(Control::Continue, |o| o.poll())
    }
}

/// Stops the run once a shared flag is set: the binary's SIGINT/SIGTERM handler sets it, so any
/// run (recorded or not) ends cleanly at the next check, with `finished` called and
/// [`crate::RunOutcome::stopped_early`] set. The engine does no signal handling itself.
///
/// The flag is read at every phase start and sample and at every [`Observer::poll`], i.e. every
/// [`crate::POLL_EVERY_EVENTS`] events of any kind, so a stop costs at most that many more
/// events (before, it was read every 4096 collisions: a dilute gas crosses hundreds of cells
/// between two collisions).
#[derive(Debug)]
pub struct StopOnFlag<'a> {
    flag: &'a AtomicBool,
}

impl<'a> StopOnFlag<'a> {
    /// Events between two reads of the flag (a few milliseconds of simulation at most).
    pub const POLL_EVERY: u32 = crate::POLL_EVERY_EVENTS;

    /// Stops the run at the first poll after `flag` is set (by the caller's signal handler).
    pub fn new(flag: &'a AtomicBool) -> Self {
        StopOnFlag { flag }
    }

    fn read(&self) -> Control {
        if self.flag.load(Ordering::Relaxed) {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

impl Observer for StopOnFlag<'_> {
    fn phase_started(&mut self, _: Phase, _: &State) -> ObserverResult {
        Ok(self.read())
    }
    #[inline]
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        Ok(Control::Continue)
    }
    fn sample(&mut self, _: &State) -> ObserverResult {
        Ok(self.read())
    }
    #[inline]
    fn poll(&mut self) -> Control {
        self.read()
    }
}

/// The measurement phase kept in memory the way a recording keeps it: the snapshot at its start,
/// every collision after it, its end time and, if asked, the state at every sample (with the
/// number of collisions taped by then). For tests, examples and short in-memory analyses (feed
/// `start` and `collisions` to a replay); long runs belong in a recording.
#[derive(Debug, Clone, Default)]
pub struct MeasurementTape {
    /// The state when the measurement phase began (`None` if it never did).
    pub start: Option<Snapshot>,
    /// Every collision of the measurement phase, in order.
    pub collisions: Vec<Collision>,
    /// (collisions taped so far, state) at each sample, with [`MeasurementTape::with_samples`].
    pub samples: Vec<(usize, Snapshot)>,
    /// Time at which the run ended.
    pub end: Option<f64>,
    keep_samples: bool,
}

impl MeasurementTape {
    /// A tape of the start snapshot, the collisions and the end time.
    pub fn new() -> Self {
        Self::default()
    }

    /// A tape that also keeps the full state at every sample time.
    pub fn with_samples() -> Self {
        MeasurementTape {
            keep_samples: true,
            ..Self::default()
        }
    }
}

impl Observer for MeasurementTape {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            self.start = Some(state.snapshot());
        }
        Ok(Control::Continue)
    }
    #[inline]
    fn collision(&mut self, c: &Collision, _: &State) -> ObserverResult {
        if self.start.is_some() {
            self.collisions.push(*c);
        }
        Ok(Control::Continue)
    }
    fn sample(&mut self, state: &State) -> ObserverResult {
        if self.keep_samples {
            self.samples.push((self.collisions.len(), state.snapshot()));
        }
        Ok(Control::Continue)
    }
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        self.end = Some(state.time());
        Ok(())
    }
}
