//! A running engine seen live: an engine [`Observer`] that logs a [`Scene`] frame every frame
//! interval and a measurement at every sample time.

use crate::error::VizError;
use crate::scene::{Scene, SceneOptions};
use helfand_engine::moments::virial_tensor;
use helfand_engine::{Collision, Control, Observer, ObserverError, ObserverResult, Phase, State};

/// Streams a run to a [`Scene`]: a frame at the first collision at or after each multiple of the
/// frame interval (logged at that collision's time, the configuration just after it: no replay
/// and no extrapolation needed), and at every sample time of the measurement phase the running
/// virial Z (the definition of the recording's `z_running`: 1 + Σ r_ij·δv_i / (2 E_kin Δt) since
/// the measurement start) and the collision rate per disk since the previous sample.
///
/// Per collision it only marks the two disks and, in the measurement phase, adds the virial of
/// the collision: the engine's loop is unchanged and the rest happens once per frame.
pub struct LiveView {
    /// The stream until the run's first callback, which knows N and the box.
    pending: Option<(rerun::RecordingStream, String)>,
    scene: Option<Scene>,
    options: SceneOptions,
    every: f64,
    next_frame: f64,
    /// Σ r_ij·δv_i / 2 over the measurement phase's collisions.
    half_virial: f64,
    measurement_start: Option<f64>,
    /// Time and collision count of the previous sample.
    previous_sample: Option<(f64, u64)>,
}

impl LiveView {
    /// Frames every `every` of simulated time (> 0), starting at the run's start, into `rec`;
    /// `description` (markdown) becomes the run's description document.
    pub fn new(
        rec: rerun::RecordingStream,
        description: String,
        options: SceneOptions,
        every: f64,
    ) -> Result<Self, VizError> {
        if !(every.is_finite() && every > 0.0) {
            return Err(VizError::Rerun(format!(
                "the frame interval must be finite and > 0, got {every}"
            )));
        }
        Ok(LiveView {
            pending: Some((rec, description)),
            scene: None,
            options,
            every,
            next_frame: 0.0,
            half_virial: 0.0,
            measurement_start: None,
            previous_sample: None,
        })
    }

    /// Sends what is left and closes the stream.
    pub fn finish(self) -> Result<(), VizError> {
        match (self.scene, self.pending) {
            (Some(scene), _) => scene.finish(),
            (None, Some((rec, _))) => rec.flush_blocking().map_err(VizError::rerun),
            (None, None) => Ok(()),
        }
    }

    /// The scene, made at the first callback.
    fn scene(&mut self, state: &State) -> Result<&mut Scene, VizError> {
        if let Some((rec, description)) = self.pending.take() {
            let scene = Scene::new(rec, state.n(), state.box_size(), self.options)?;
            scene.log_description(&description)?;
            self.scene = Some(scene);
        }
        Ok(self.scene.as_mut().expect("made above"))
    }

    fn frame(&mut self, state: &State) -> Result<(), ObserverError> {
        let snapshot = state.snapshot();
        self.scene(state)?.log_frame(
            snapshot.time,
            snapshot.collisions,
            snapshot.box_size,
            &snapshot.positions,
            &snapshot.velocities,
        )?;
        // the next multiple of the interval after now (computed, not accumulated, so a long run
        // has no drift and a long gap between collisions gives one frame, not many)
        self.next_frame = ((snapshot.time / self.every).floor() + 1.0) * self.every;
        Ok(())
    }
}

impl Observer for LiveView {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            self.measurement_start = Some(state.time());
            self.half_virial = 0.0;
            self.previous_sample = None;
        }
        if state.time() >= self.next_frame || phase == Phase::Equilibration {
            self.frame(state)?;
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult {
        if let Some(scene) = self.scene.as_mut() {
            scene.mark_collision(event.i, event.j);
        }
        if self.measurement_start.is_some() {
            let [xx, yy, _] = virial_tensor(event);
            self.half_virial += 0.5 * (xx + yy);
        }
        if event.time >= self.next_frame {
            self.frame(state)?;
        }
        Ok(Control::Continue)
    }

    fn sample(&mut self, state: &State) -> ObserverResult {
        let (t, collisions) = (state.time(), state.collisions());
        let z = self
            .measurement_start
            .map(|t0| t - t0)
            .filter(|&dt| dt > 0.0)
            .map(|dt| 1.0 + self.half_virial / (state.kinetic_energy() * dt));
        let n = state.n() as f64;
        let rate = self.previous_sample.and_then(|(t_prev, c_prev)| {
            let dt = t - t_prev;
            (dt > 0.0).then(|| 2.0 * (collisions - c_prev) as f64 / (n * dt))
        });
        self.scene(state)?.log_measurement(t, collisions, z, rate)?;
        self.previous_sample = Some((t, collisions));
        Ok(Control::Continue)
    }
}
