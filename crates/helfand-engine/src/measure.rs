//! Online measurements of the measurement phase: collision rate, pressure tensor from the virial,
//! Z with block-average standard errors, and conservation checks.

use crate::moments::{PairVelocities, VirialPressure};
use crate::observer::{Collision, Control, Observer, ObserverResult, Phase};
use crate::state::State;
use crate::theory::Enskog;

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
    /// Adds the next value of the series.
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
    /// Collisions of the measurement phase.
    pub collisions: u64,
    /// Simulated time of the measurement phase.
    pub duration: f64,
    /// ω = 2 C / (N t).
    pub collision_rate_per_disk: f64,
    /// Z = P/(n k_BT) from the virial (kinetic + collisional pressure).
    pub z_virial: f64,
    /// Standard error of `z_virial` from its block averages (`None` with too few blocks for one).
    pub z_virial_stderr: Option<f64>,
    /// Z from ω by Z − 1 = (√π/4) ω σ √(m/k_BT).
    pub z_from_collision_rate: f64,
    /// Standard error of `z_from_collision_rate`, likewise.
    pub z_from_collision_rate_stderr: Option<f64>,
    /// Standard error of Z_virial − Z_collision_rate, from the blocks of their difference.
    pub z_difference_stderr: Option<f64>,
    /// Pressure tensor [xx, yy, xy], kinetic + collisional.
    pub pressure_tensor: [f64; 3],
    /// Its kinetic part [xx, yy, xy] (Σ m v_a v_b / V, time-averaged).
    pub pressure_tensor_kinetic: [f64; 3],
    /// Its collisional part [xx, yy, xy] (the virial of the collisions / (V t)).
    pub pressure_tensor_collisional: [f64; 3],
    /// Kinetic temperature k_BT = E_kin / N (2D).
    pub temperature: f64,
    /// Total momentum at the end (conserved: zero for an initial state).
    pub momentum: [f64; 2],
    /// |E(end) − E(start)| / E(start) over the measurement phase.
    pub energy_drift_relative: f64,
    /// Enskog theory (Henderson's g₂) at the run's ν, for comparison.
    pub enskog: Enskog,
    /// Length of the blocks of the error bars: t_E, simulated time.
    pub block_time: f64,
}

/// Observer collecting [`Measurements`] during the measurement phase. Blocks for the error bars
/// are one Enskog mean free time long.
#[derive(Debug, Clone)]
pub struct OnlineMeasurements {
    active: bool,
    volume: f64,
    enskog: Enskog,
    energy_start: f64,
    pressure: VirialPressure,
}

impl OnlineMeasurements {
    /// An observer for a run at packing fraction `nu` (its Enskog values and t_E, the block
    /// length).
    pub fn new(nu: f64) -> Self {
        OnlineMeasurements {
            active: false,
            volume: 0.0,
            enskog: Enskog::henderson(nu),
            energy_start: 0.0,
            pressure: VirialPressure::default(),
        }
    }

    fn velocities(state: &State) -> impl Iterator<Item = [f64; 2]> + '_ {
        (0..state.n()).map(|i| state.velocity(i))
    }

    /// The measurements so far, with the state at the end of the phase.
    pub fn report(&self, state: &State) -> Measurements {
        let kt = state.kinetic_energy() / state.n() as f64;
        let p = self.pressure.summary(state.time(), self.volume, kt);
        Measurements {
            collisions: p.collisions,
            duration: p.duration,
            collision_rate_per_disk: p.collision_rate_per_disk,
            z_virial: p.z_virial,
            z_virial_stderr: p.z_virial_stderr,
            z_from_collision_rate: p.z_from_collision_rate,
            z_from_collision_rate_stderr: p.z_from_collision_rate_stderr,
            z_difference_stderr: p.z_difference_stderr,
            pressure_tensor: p.tensor,
            pressure_tensor_kinetic: p.tensor_kinetic,
            pressure_tensor_collisional: p.tensor_collisional,
            temperature: kt,
            momentum: state.momentum(),
            energy_drift_relative: ((state.kinetic_energy() - self.energy_start)
                / self.energy_start)
                .abs(),
            enskog: self.enskog,
            block_time: self.enskog.mean_free_time,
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
            self.volume = lx * ly;
            self.energy_start = state.kinetic_energy();
            self.pressure = VirialPressure::new(
                state.time(),
                Self::velocities(state),
                self.energy_start / state.n() as f64,
                Some(self.enskog.mean_free_time),
            );
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, c: &Collision, state: &State) -> ObserverResult {
        if self.active {
            let v = PairVelocities::from_after(
                c,
                state.velocity(c.i as usize),
                state.velocity(c.j as usize),
            );
            self.pressure.collision(c, &v);
        }
        Ok(Control::Continue)
    }

    fn sample(&mut self, state: &State) -> ObserverResult {
        // re-sum the kinetic tensor from scratch so incremental round-off cannot build up
        if self.active {
            self.pressure
                .resum_kinetic(state.time(), Self::velocities(state));
        }
        Ok(Control::Continue)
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
