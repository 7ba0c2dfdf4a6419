//! Feeding the analysis straight from a running engine.

use crate::error::AnalysisError;
use crate::options::AnalysisOptions;
use crate::replay::Replay;
use crate::report::Analysis;
use helfand_engine::{Collision, Control, Observer, ObserverError, ObserverResult, Phase, State};
use std::sync::atomic::{AtomicBool, Ordering};

/// An engine observer that starts a [`Replay`] from the state's snapshot when the measurement
/// phase begins, forwards every collision of that phase, and finishes at the run's end time —
/// the same analysis a recording of the measurement phase would give.
///
/// With [`ReplayObserver::stopping_on`] it also reads a stop flag while it emits grid points (one
/// collision's gap can hold millions of them on a fine grid, and the engine's own checks wait
/// for the collision to return) and stops the run when it is set; the analysis is then
/// [`AnalysisError::Interrupted`].
#[derive(Debug)]
pub struct ReplayObserver<'a> {
    options: AnalysisOptions,
    replay: Option<Replay>,
    result: Option<Result<Analysis, AnalysisError>>,
    stop: Option<&'a AtomicBool>,
}

impl<'a> ReplayObserver<'a> {
    /// An observer that analyses the measurement phase with `options` (the replay starts at the
    /// phase's first state).
    pub fn new(options: AnalysisOptions) -> Self {
        ReplayObserver {
            options,
            replay: None,
            result: None,
            stop: None,
        }
    }

    /// Also stops the run (and the analysis, [`AnalysisError::Interrupted`]) once `flag` is set.
    pub fn stopping_on(self, flag: &'a AtomicBool) -> Self {
        ReplayObserver {
            stop: Some(flag),
            ..self
        }
    }

    /// The analysis (after the run finished).
    pub fn into_result(self) -> Result<Analysis, AnalysisError> {
        self.result.unwrap_or_else(|| {
            Err(AnalysisError::Snapshot(
                "the run never reached its measurement phase or did not finish".into(),
            ))
        })
    }
}

impl Observer for ReplayObserver<'_> {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            self.replay = Some(Replay::new(&state.snapshot(), &self.options)?);
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, event: &Collision, _state: &State) -> ObserverResult {
        if let Some(r) = self.replay.as_mut() {
            if !r.push_unless_stopped(event, self.stop)? {
                return Ok(Control::Stop);
            }
        }
        Ok(Control::Continue)
    }

    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        if let Some(r) = self.replay.take() {
            // a run stopped by the flag is not analysed (its grids may be half emitted)
            let stopped = self.stop.is_some_and(|f| f.load(Ordering::Relaxed));
            self.result = Some(if stopped {
                Err(AnalysisError::Interrupted)
            } else {
                r.finish(state.time())
            });
        }
        Ok(())
    }
}
