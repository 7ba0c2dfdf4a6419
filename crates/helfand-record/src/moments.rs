//! Running Helfand moments of the measurement phase, accumulated from the collision stream:
//! kinetic part = exact time integral of the piecewise-constant kinetic rate, collisional part =
//! sum of the jumps at collisions (physics notes, m = 1).

use crate::format::{HelfandMoments, Parts};
use helfand_engine::{Collision, State};

/// Components in the order shear_xy, shear_xx_yy, bulk_trace, heat_x, heat_y.
const K: usize = 5;

#[inline(always)]
fn rates(v: [f64; 2]) -> [f64; K] {
    let e = 0.5 * (v[0] * v[0] + v[1] * v[1]);
    [
        v[0] * v[1],
        0.5 * (v[0] * v[0] - v[1] * v[1]),
        e,
        v[0] * e,
        v[1] * e,
    ]
}

#[derive(Debug, Clone, Default)]
pub struct MomentAccumulator {
    start: f64,
    last: f64,
    rate: [f64; K],
    kinetic: [f64; K],
    collisional: [f64; K],
    /// Σ r_ij·δv_i since the start.
    virial: f64,
    /// Total momentum at the last re-sum.
    momentum: [f64; 2],
    collisions: u64,
}

impl MomentAccumulator {
    /// Starts all moments at zero at the state's time.
    pub fn start(state: &State) -> Self {
        let mut m = MomentAccumulator {
            start: state.time(),
            last: state.time(),
            ..Default::default()
        };
        m.resum(state);
        m
    }

    fn integrate_to(&mut self, t: f64) {
        let dt = t - self.last;
        for k in 0..K {
            self.kinetic[k] += self.rate[k] * dt;
        }
        self.last = t;
    }

    /// Integrates to the state's time and recomputes the rates from scratch (bounds round-off).
    pub fn resum(&mut self, state: &State) {
        self.integrate_to(state.time());
        let mut rate = [0.0; K];
        let mut p = [0.0; 2];
        for i in 0..state.n() {
            let v = state.velocity(i);
            let r = rates(v);
            for k in 0..K {
                rate[k] += r[k];
            }
            p[0] += v[0];
            p[1] += v[1];
        }
        self.rate = rate;
        self.momentum = p;
    }

    /// A collision with the post-collision velocities of its two disks.
    #[inline]
    pub fn collision(&mut self, c: &Collision, vi: [f64; 2], vj: [f64; 2]) {
        self.integrate_to(c.time);
        let dv = c.dv_i;
        let ui = [vi[0] - dv[0], vi[1] - dv[1]];
        let uj = [vj[0] + dv[0], vj[1] + dv[1]];
        let (a, b, p, q) = (rates(vi), rates(vj), rates(ui), rates(uj));
        for k in 0..K {
            self.rate[k] += (a[k] - p[k]) + (b[k] - q[k]);
        }
        let r = c.r_ij;
        let de = a[2] - p[2];
        let rdv = r[0] * dv[0] + r[1] * dv[1];
        self.collisional[0] += r[1] * dv[0];
        self.collisional[1] += 0.5 * (r[0] * dv[0] - r[1] * dv[1]);
        self.collisional[2] += 0.5 * rdv;
        self.collisional[3] += r[0] * de;
        self.collisional[4] += r[1] * de;
        self.virial += rdv;
        self.collisions += 1;
    }

    /// Kinetic energy Σ|v|²/2 and momentum Σv as of the last [`resum`](Self::resum) (one pass
    /// over the disks serves all three).
    pub fn kinetic_energy(&self) -> f64 {
        self.rate[2]
    }
    pub fn momentum(&self) -> [f64; 2] {
        self.momentum
    }

    /// Collisions since the start.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Z from the virial since the start: 1 + Σ r·δv / (2 E_kin Δt); `None` before time passed.
    pub fn z_running(&self, t: f64, kinetic_energy: f64) -> Option<f64> {
        let dt = t - self.start;
        (dt > 0.0).then(|| 1.0 + self.virial / (2.0 * kinetic_energy * dt))
    }

    /// The moments at time t ≥ the last collision.
    pub fn at(&self, t: f64) -> HelfandMoments {
        let dt = t - self.last;
        let p = |k: usize| Parts {
            kinetic: self.kinetic[k] + self.rate[k] * dt,
            collisional: self.collisional[k],
        };
        HelfandMoments {
            shear_xy: p(0),
            shear_xx_yy: p(1),
            bulk_trace: p(2),
            heat_x: p(3),
            heat_y: p(4),
        }
    }
}
