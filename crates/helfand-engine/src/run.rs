//! A run: an equilibration phase then a measurement phase, with observers told of both.

use crate::error::EngineError;
use crate::observer::{Control, Observer, Phase};
use crate::queue::EventQueue;
use crate::sim::{Advanced, Limit, SampleClock, Simulation};

/// Length of the measurement phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measure {
    /// This many collisions in total.
    Collisions(u64),
    /// This much simulated time.
    Time(f64),
}

/// What to run. "Collisions per disk" c means c·N/2 collisions: every collision involves two disks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPlan {
    /// Collisions of the equilibration phase (0: measure from the start).
    pub equilibrate_collisions: u64,
    /// Length of the measurement phase.
    pub measure: Measure,
    /// Observers' `sample` is called every `sample_dt` from the start of the measurement phase.
    pub sample_dt: Option<f64>,
}

/// Collisions for a number of collisions per disk.
pub fn collisions_for(per_disk: f64, n: usize) -> u64 {
    (per_disk * n as f64 / 2.0).round() as u64
}

/// How a run ended: where its measurement began and ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOutcome {
    /// Simulated time the measurement phase started.
    pub measurement_start: f64,
    /// Simulated time of the run's end.
    pub end_time: f64,
    /// Collisions of the measurement phase (fewer than planned if stopped early).
    pub measured_collisions: u64,
    /// An observer asked to stop before the plan was complete.
    pub stopped_early: bool,
}

/// Runs the plan. The observer sees `phase_started` for each phase (equilibration only if it has
/// any collisions), every collision, the samples of the measurement phase and `finished`.
pub fn run<Q: EventQueue, O: Observer>(
    sim: &mut Simulation<Q>,
    plan: &RunPlan,
    observer: &mut O,
) -> Result<RunOutcome, EngineError> {
    let mut stopped = false;
    if plan.equilibrate_collisions > 0 {
        sim.set_phase(Phase::Equilibration);
        stopped = observer
            .phase_started(Phase::Equilibration, sim.state())
            .map_err(EngineError::Observer)?
            == Control::Stop;
        if !stopped {
            stopped = sim.advance(
                Limit::Collisions(plan.equilibrate_collisions),
                None,
                observer,
            )? == Advanced::StoppedByObserver;
        }
    }
    let start = sim.state().time();
    let start_collisions = sim.state().collisions();
    if !stopped {
        sim.set_phase(Phase::Measurement);
        stopped = observer
            .phase_started(Phase::Measurement, sim.state())
            .map_err(EngineError::Observer)?
            == Control::Stop;
    }
    if !stopped {
        let limit = match plan.measure {
            Measure::Collisions(c) => Limit::Collisions(c),
            Measure::Time(t) => Limit::Until(start + t),
        };
        let mut clock = plan.sample_dt.map(|dt| SampleClock::new(start, dt));
        stopped = sim.advance(limit, clock.as_mut(), observer)? == Advanced::StoppedByObserver;
    }
    observer
        .finished(sim.state())
        .map_err(EngineError::Observer)?;
    Ok(RunOutcome {
        measurement_start: start,
        end_time: sim.state().time(),
        measured_collisions: sim.state().collisions() - start_collisions,
        stopped_early: stopped,
    })
}
