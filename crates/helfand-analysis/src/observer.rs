//! Feeding the analysis straight from a running engine.

use crate::error::AnalysisError;
use crate::options::AnalysisOptions;
use crate::replay::Replay;
use crate::report::Analysis;
use helfand_engine::{Collision, Control, Observer, ObserverError, ObserverResult, Phase, State};

/// An engine observer that starts a [`Replay`] from the state's snapshot when the measurement
/// phase begins, forwards every collision of that phase, and finishes at the run's end time —
/// the same analysis a recording of the measurement phase would give.
#[derive(Debug)]
pub struct ReplayObserver {
    options: AnalysisOptions,
    replay: Option<Replay>,
    result: Option<Result<Analysis, AnalysisError>>,
}

impl ReplayObserver {
    /// An observer that analyses the measurement phase with `options` (the replay starts at the
    /// phase's first state).
    pub fn new(options: AnalysisOptions) -> Self {
        ReplayObserver {
            options,
            replay: None,
            result: None,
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

impl Observer for ReplayObserver {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            self.replay = Some(Replay::new(&state.snapshot(), &self.options)?);
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, event: &Collision, _state: &State) -> ObserverResult {
        if let Some(r) = self.replay.as_mut() {
            r.push(event)?;
        }
        Ok(Control::Continue)
    }

    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        if let Some(r) = self.replay.take() {
            self.result = Some(r.finish(state.time()));
        }
        Ok(())
    }
}
