//! Running Helfand moments of the measurement phase for the measurement channel, accumulated
//! from the collision stream with the engine's one implementation of the physics
//! ([`helfand_engine::moments`]): kinetic part = exact time integral of the piecewise-constant
//! kinetic rate, collisional part = sum of the jumps at collisions (m = 1).

use crate::format::{HelfandMoments, Parts};
use helfand_engine::moments::{Component, HelfandAccumulator, PairVelocities};
use helfand_engine::{Collision, State};

/// The Helfand moments of the measurement phase, kept up to date collision by collision for the
/// recorder's measurement messages (the same accumulator as the analysis replay, so the channel and
/// a replay agree).
#[derive(Debug, Clone, Default)]
pub struct MomentAccumulator {
    /// The raw moments (no bulk offset: the analyser subtracts the mean P V t).
    helfand: HelfandAccumulator,
    /// Start of the measurement phase.
    start: f64,
    /// Collisions since the start.
    collisions: u64,
    /// Total momentum at the last re-sum.
    momentum: [f64; 2],
}

fn velocities(state: &State) -> impl Iterator<Item = [f64; 2]> + '_ {
    (0..state.n()).map(|i| state.velocity(i))
}

impl MomentAccumulator {
    /// Starts all moments at zero at the state's time.
    pub fn start(state: &State) -> Self {
        let t = state.time();
        let mut m = MomentAccumulator {
            helfand: HelfandAccumulator::new(t, velocities(state), 0.0),
            start: t,
            collisions: 0,
            momentum: [0.0; 2],
        };
        m.resum(state);
        m
    }

    /// Integrates to the state's time and recomputes the rates from scratch (bounds round-off).
    pub fn resum(&mut self, state: &State) {
        self.helfand.resum(state.time(), velocities(state));
        self.momentum = velocities(state).fold([0.0; 2], |p, v| [p[0] + v[0], p[1] + v[1]]);
    }

    /// A collision with the post-collision velocities of its two disks.
    #[inline]
    pub fn collision(&mut self, c: &Collision, vi: [f64; 2], vj: [f64; 2]) {
        let v = PairVelocities::from_after(c, vi, vj);
        self.helfand.collision(c, &v);
        self.collisions += 1;
    }

    /// Kinetic energy Σ|v|²/2 (the raw bulk rate) as of the last [`resum`](Self::resum) (one
    /// pass over the disks serves the rates, the energy and the momentum).
    pub fn kinetic_energy(&self) -> f64 {
        self.helfand.rates()[Component::BulkTrace.index()]
    }
    /// Total momentum Σv as of the last [`resum`](Self::resum).
    pub fn momentum(&self) -> [f64; 2] {
        self.momentum
    }

    /// Collisions since the start.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Z from the virial since the start: 1 + Σ r·δv / (2 E_kin Δt); `None` before time passed.
    /// Σ r·δv / 2 is the collisional bulk (trace/2) moment, so the running Z needs no
    /// accumulator of its own (and the recorder's per-collision work stays the moments').
    pub fn z_running(&self, t: f64, kinetic_energy: f64) -> Option<f64> {
        let dt = t - self.start;
        let half_virial = self.helfand.collisional()[Component::BulkTrace.index()];
        (dt > 0.0).then(|| 1.0 + half_virial / (kinetic_energy * dt))
    }

    /// The moments at time t ≥ the last collision.
    pub fn at(&self, t: f64) -> HelfandMoments {
        let kinetic = self.helfand.kinetic_at(t);
        let collisional = self.helfand.collisional();
        let p = |c: Component| Parts {
            kinetic: kinetic[c.index()],
            collisional: collisional[c.index()],
        };
        HelfandMoments {
            shear_xy: p(Component::ShearXy),
            shear_xx_yy: p(Component::ShearDiagonal),
            bulk_trace: p(Component::BulkTrace),
            heat_x: p(Component::HeatX),
            heat_y: p(Component::HeatY),
        }
    }
}
