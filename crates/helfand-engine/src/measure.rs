//! Online measurements of the measurement phase: collision rate, pressure tensor from the virial,
//! Z with block-average standard errors, and conservation checks.

use crate::error::ObserverError;
use crate::observer::{Collision, Control, Observer, ObserverResult, Phase};
use crate::state::State;
use crate::theory::{self, Enskog};

/// Standard error of the mean of a correlated series by the blocking method (Flyvbjerg &
/// Petersen 1989), online in O(log n) memory: level k holds means of 2^k consecutive values.
#[derive(Debug, Clone, Default)]
pub struct Blocking {
    levels: Vec<BlockLevel>,
}

#[derive(Debug, Clone, Copy, Default)]
struct BlockLevel {
    count: u64,
    sum: f64,
    sum_sq: f64,
    pending: Option<f64>,
}

/// Blocking levels with fewer blocks than this are too noisy to use.
const MIN_BLOCKS: u64 = 32;

impl Blocking {
    pub fn push(&mut self, mut x: f64) {
        let mut level = 0;
        loop {
            if self.levels.len() == level {
                self.levels.push(BlockLevel::default());
            }
            let l = &mut self.levels[level];
            l.count += 1;
            l.sum += x;
            l.sum_sq += x * x;
            match l.pending.take() {
                None => {
                    l.pending = Some(x);
                    return;
                }
                Some(first) => {
                    x = 0.5 * (first + x);
                    level += 1;
                }
            }
        }
    }

    /// Number of values pushed.
    pub fn count(&self) -> u64 {
        self.levels.first().map_or(0, |l| l.count)
    }

    /// The standard error of the mean: the largest estimate over levels with at least 32 blocks
    /// (the plateau of the blocking curve, taken conservatively). `None` with fewer than 32 values.
    pub fn standard_error(&self) -> Option<f64> {
        self.levels
            .iter()
            .filter(|l| l.count >= MIN_BLOCKS)
            .map(|l| {
                let n = l.count as f64;
                let mean = l.sum / n;
                let var = ((l.sum_sq - n * mean * mean) / (n - 1.0)).max(0.0);
                (var / n).sqrt()
            })
            .reduce(f64::max)
    }
}

/// The summary of a measurement phase, reduced units.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurements {
    pub collisions: u64,
    pub duration: f64,
    /// ω = 2 C / (N t).
    pub collision_rate_per_disk: f64,
    /// Z = P/(n k_BT) from the virial (kinetic + collisional pressure).
    pub z_virial: f64,
    pub z_virial_stderr: Option<f64>,
    /// Z from ω by Z − 1 = (√π/4) ω σ √(m/k_BT).
    pub z_from_collision_rate: f64,
    pub z_from_collision_rate_stderr: Option<f64>,
    /// Standard error of Z_virial − Z_collision_rate, from the blocks of their difference.
    pub z_difference_stderr: Option<f64>,
    /// Pressure tensor [xx, yy, xy], kinetic + collisional.
    pub pressure_tensor: [f64; 3],
    pub pressure_tensor_kinetic: [f64; 3],
    pub pressure_tensor_collisional: [f64; 3],
    /// Kinetic temperature k_BT = E_kin / N (2D).
    pub temperature: f64,
    pub momentum: [f64; 2],
    /// |E(end) − E(start)| / E(start) over the measurement phase.
    pub energy_drift_relative: f64,
    pub enskog: Enskog,
    pub block_time: f64,
}

/// Observer collecting [`Measurements`] during the measurement phase. Blocks for the error bars
/// are one Enskog mean free time long.
#[derive(Debug, Clone)]
pub struct OnlineMeasurements {
    active: bool,
    n: usize,
    volume: f64,
    enskog: Enskog,
    start: f64,
    last: f64,
    energy_start: f64,
    collisions: u64,
    /// Σ m v_a v_b now, and its time integral since the start.
    kinetic_now: [f64; 3],
    kinetic_integral: [f64; 3],
    /// Σ m r_ij,a δv_i,b over collisions.
    virial: [f64; 3],
    block_time: f64,
    block_end: f64,
    block_virial: f64,
    block_collisions: u64,
    z_virial_blocks: Blocking,
    z_rate_blocks: Blocking,
    z_difference_blocks: Blocking,
}

impl OnlineMeasurements {
    pub fn new(nu: f64) -> Self {
        let enskog = Enskog::henderson(nu);
        OnlineMeasurements {
            active: false,
            n: 0,
            volume: 0.0,
            enskog,
            start: 0.0,
            last: 0.0,
            energy_start: 0.0,
            collisions: 0,
            kinetic_now: [0.0; 3],
            kinetic_integral: [0.0; 3],
            virial: [0.0; 3],
            block_time: enskog.mean_free_time,
            block_end: 0.0,
            block_virial: 0.0,
            block_collisions: 0,
            z_virial_blocks: Blocking::default(),
            z_rate_blocks: Blocking::default(),
            z_difference_blocks: Blocking::default(),
        }
    }

    fn kinetic_tensor(state: &State) -> [f64; 3] {
        let mut k = [0.0; 3];
        for i in 0..state.n() {
            let [vx, vy] = state.velocity(i);
            k[0] += vx * vx;
            k[1] += vy * vy;
            k[2] += vx * vy;
        }
        k
    }

    fn integrate_to(&mut self, t: f64) {
        let dt = t - self.last;
        for a in 0..3 {
            self.kinetic_integral[a] += self.kinetic_now[a] * dt;
        }
        self.last = t;
    }

    fn temperature_start(&self) -> f64 {
        self.energy_start / self.n as f64
    }

    /// Closes every block that ends at or before `t`.
    fn close_blocks_until(&mut self, t: f64) {
        while t >= self.block_end {
            let kt = self.temperature_start();
            let z_virial = 1.0 + self.block_virial / (2.0 * self.block_time * self.n as f64 * kt);
            let rate = 2.0 * self.block_collisions as f64 / (self.n as f64 * self.block_time);
            let z_rate = theory::z_from_collision_rate(rate, kt);
            self.z_virial_blocks.push(z_virial);
            self.z_rate_blocks.push(z_rate);
            self.z_difference_blocks.push(z_virial - z_rate);
            self.block_virial = 0.0;
            self.block_collisions = 0;
            self.block_end += self.block_time;
        }
    }

    /// The measurements so far, with the state at the end of the phase.
    pub fn report(&self, state: &State) -> Measurements {
        let end = state.time();
        let duration = end - self.start;
        let n = self.n as f64;
        let kt = state.kinetic_energy() / n;
        let mut kinetic_integral = self.kinetic_integral;
        for (a, integral) in kinetic_integral.iter_mut().enumerate() {
            *integral += self.kinetic_now[a] * (end - self.last);
        }
        let per = |x: f64| {
            if duration > 0.0 {
                x / (duration * self.volume)
            } else {
                f64::NAN
            }
        };
        let kinetic = kinetic_integral.map(per);
        let collisional = self.virial.map(per);
        let total = [
            kinetic[0] + collisional[0],
            kinetic[1] + collisional[1],
            kinetic[2] + collisional[2],
        ];
        let density = n / self.volume;
        let rate = 2.0 * self.collisions as f64 / (n * duration);
        Measurements {
            collisions: self.collisions,
            duration,
            collision_rate_per_disk: rate,
            z_virial: 0.5 * (total[0] + total[1]) / (density * kt),
            z_virial_stderr: self.z_virial_blocks.standard_error(),
            z_from_collision_rate: theory::z_from_collision_rate(rate, kt),
            z_from_collision_rate_stderr: self.z_rate_blocks.standard_error(),
            z_difference_stderr: self.z_difference_blocks.standard_error(),
            pressure_tensor: total,
            pressure_tensor_kinetic: kinetic,
            pressure_tensor_collisional: collisional,
            temperature: kt,
            momentum: state.momentum(),
            energy_drift_relative: ((state.kinetic_energy() - self.energy_start)
                / self.energy_start)
                .abs(),
            enskog: self.enskog,
            block_time: self.block_time,
        }
    }
}

impl Observer for OnlineMeasurements {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        self.active = phase == Phase::Measurement;
        if self.active {
            let [lx, ly] = state.box_size();
            *self = OnlineMeasurements::new(state.packing_fraction());
            self.active = true;
            self.n = state.n();
            self.volume = lx * ly;
            self.start = state.time();
            self.last = self.start;
            self.block_end = self.start + self.block_time;
            self.energy_start = state.kinetic_energy();
            self.kinetic_now = Self::kinetic_tensor(state);
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, c: &Collision, state: &State) -> ObserverResult {
        if !self.active {
            return Ok(Control::Continue);
        }
        self.integrate_to(c.time);
        self.close_blocks_until(c.time);
        // update Σ v_a v_b from the pre- and post-collision velocities of the pair
        let vi = state.velocity(c.i as usize);
        let vj = state.velocity(c.j as usize);
        let dv = c.dv_i;
        let ui = [vi[0] - dv[0], vi[1] - dv[1]];
        let uj = [vj[0] + dv[0], vj[1] + dv[1]];
        self.kinetic_now[0] += vi[0] * vi[0] + vj[0] * vj[0] - ui[0] * ui[0] - uj[0] * uj[0];
        self.kinetic_now[1] += vi[1] * vi[1] + vj[1] * vj[1] - ui[1] * ui[1] - uj[1] * uj[1];
        self.kinetic_now[2] += vi[0] * vi[1] + vj[0] * vj[1] - ui[0] * ui[1] - uj[0] * uj[1];
        let r = c.r_ij;
        self.virial[0] += r[0] * dv[0];
        self.virial[1] += r[1] * dv[1];
        self.virial[2] += r[0] * dv[1];
        self.block_virial += r[0] * dv[0] + r[1] * dv[1];
        self.block_collisions += 1;
        self.collisions += 1;
        Ok(Control::Continue)
    }

    fn sample(&mut self, state: &State) -> ObserverResult {
        // re-sum the kinetic tensor from scratch so incremental round-off cannot build up
        if self.active {
            self.integrate_to(state.time());
            self.kinetic_now = Self::kinetic_tensor(state);
        }
        Ok(Control::Continue)
    }

    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        if self.active {
            self.integrate_to(state.time());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Blocking;

    #[test]
    fn blocking_error_of_independent_values_matches_sigma_over_root_n() {
        // a deterministic, uncorrelated ±1 sequence (bits of a LCG) has σ = 1
        let mut x: u64 = 12345;
        let mut b = Blocking::default();
        let n = 1 << 14;
        for _ in 0..n {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            b.push(if x >> 63 == 1 { 1.0 } else { -1.0 });
        }
        let se = b.standard_error().unwrap();
        let expected = 1.0 / (n as f64).sqrt();
        assert!(
            se > 0.8 * expected && se < 1.5 * expected,
            "{se} vs {expected}"
        );
    }

    #[test]
    fn blocking_sees_correlation() {
        // each value repeated 64 times: the naive error is 8x too small
        let mut x: u64 = 99;
        let mut b = Blocking::default();
        for _ in 0..512 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = if x >> 63 == 1 { 1.0 } else { -1.0 };
            for _ in 0..64 {
                b.push(v);
            }
        }
        let se = b.standard_error().unwrap();
        let expected = 1.0 / 512f64.sqrt();
        assert!(se > 0.7 * expected, "{se} vs {expected}");
    }
}
