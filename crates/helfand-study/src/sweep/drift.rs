//! Z over the two halves of a measurement phase: the smallest check that a state was still
//! relaxing when it was measured (a dense state started from a lattice compresses or melts for a
//! long time, and its pressure drifts while it does).

use helfand_engine::moments::{PairVelocities, VirialPressure};
use helfand_engine::{Clock, Collision, Control, Measure, Observer, ObserverResult, Phase, State};
use serde::{Deserialize, Serialize};

use super::order_drift::{psi6_difference, psi6_drift_floor, psi6_drifts, Psi6Halves};

/// Z of one half of the measurement phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HalfZ {
    /// Z of the half (virial route).
    pub z: f64,
    /// Blocking error over blocks of one t_E (as the engine's Z); `None` with fewer than 32 blocks.
    pub z_stderr: Option<f64>,
}

/// Z of the first and second half of one run's measurement phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZHalves {
    /// The first half of the measurement phase.
    pub first: HalfZ,
    /// The second half.
    pub second: HalfZ,
}

/// An engine observer measuring [`ZHalves`]: one [`VirialPressure`] per half (split at half the
/// planned time, or half the planned collisions), each with k_BT of the phase's start (collisions
/// are elastic) and blocks of one t_E; a half's Z is its
/// [`VirialPressure::z_virial_of_collisions`], its error the blocks'.
#[derive(Debug, Clone)]
pub struct ZHalvesObserver {
    measure: Measure,
    active: bool,
    temperature: f64,
    block_time: f64,
    split_time: f64,
    split_collisions: u64,
    collisions: u64,
    /// The halves measured so far: the first, then the second from the split on.
    halves: Vec<VirialPressure>,
    /// Where each half ended.
    ends: [f64; 2],
}

impl ZHalvesObserver {
    /// For a run whose measurement phase is `measure`.
    pub fn new(measure: Measure) -> Self {
        ZHalvesObserver {
            measure,
            active: false,
            temperature: 0.0,
            block_time: f64::INFINITY,
            split_time: f64::INFINITY,
            split_collisions: u64::MAX,
            collisions: 0,
            halves: Vec::new(),
            ends: [f64::NAN; 2],
        }
    }

    /// Both halves, after the run (`None` if it never measured or a half is empty).
    pub fn result(&self) -> Option<ZHalves> {
        let half = |h: usize| {
            let p = self.halves.get(h)?;
            let end = self.ends[h];
            (end - p.start_time() > 0.0).then(|| HalfZ {
                z: p.z_virial_of_collisions(end),
                z_stderr: p.z_virial_stderr(),
            })
        };
        Some(ZHalves {
            first: half(0)?,
            second: half(1)?,
        })
    }

    /// Ends the first half at `t` (the blocks it completed are kept) and starts the second with
    /// the velocities just before collision `c`.
    #[cold]
    fn split(&mut self, t: f64, c: &Collision, state: &State) {
        let first = &mut self.halves[0];
        first.close_blocks_until(t);
        self.ends[0] = t;
        let before = PairVelocities::from_after(
            c,
            state.velocity(c.i as usize),
            state.velocity(c.j as usize),
        )
        .before;
        let (i, j) = (c.i as usize, c.j as usize);
        let velocities = (0..state.n()).map(|k| match k {
            _ if k == i => before[0],
            _ if k == j => before[1],
            _ => state.velocity(k),
        });
        self.halves.push(VirialPressure::new(
            t,
            velocities,
            self.temperature,
            Some(self.block_time),
        ));
    }
}

impl Observer for ZHalvesObserver {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            let t0 = state.time();
            self.active = true;
            self.temperature = state.kinetic_energy() / state.n() as f64;
            self.block_time = Clock::t_e_at(state.packing_fraction());
            self.halves = vec![VirialPressure::new(
                t0,
                (0..state.n()).map(|k| state.velocity(k)),
                self.temperature,
                Some(self.block_time),
            )];
            match self.measure {
                Measure::Time(t) => self.split_time = t0 + 0.5 * t,
                Measure::Collisions(c) => self.split_collisions = c / 2,
            }
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, c: &Collision, state: &State) -> ObserverResult {
        if self.active {
            if self.halves.len() == 1
                && (c.time >= self.split_time || self.collisions == self.split_collisions)
            {
                let at = if c.time >= self.split_time {
                    self.split_time
                } else {
                    c.time
                };
                self.split(at, c, state);
            }
            let v = PairVelocities::from_after(
                c,
                state.velocity(c.i as usize),
                state.velocity(c.j as usize),
            );
            self.halves
                .last_mut()
                .expect("a half while active")
                .collision(c, &v);
            self.collisions += 1;
        }
        Ok(Control::Continue)
    }

    fn finished(&mut self, state: &State) -> Result<(), helfand_engine::ObserverError> {
        if self.active {
            // a run stopped before its middle has one half only
            self.ends[self.halves.len() - 1] = state.time();
            self.active = false;
        }
        Ok(())
    }
}

/// The drift check of one state: the halves' Z averaged over its trajectories and whether they
/// differ by more than [`DRIFT_STANDARD_ERRORS`] standard errors of their difference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Drift {
    /// Z of the first half, mean over the trajectories.
    pub z_first_half: f64,
    /// Z of the second half, mean over the trajectories.
    pub z_second_half: f64,
    /// second − first.
    pub z_difference: f64,
    /// From the halves' blocking errors (√(Σ σ₁² + σ₂²)/K), or the spread of the differences over
    /// trajectories / √K if larger (with at least [`OVER_TRAJECTORIES_FROM`] trajectories).
    /// `None` when neither is available.
    pub z_difference_stderr: Option<f64>,
    /// |difference| > [`DRIFT_STANDARD_ERRORS`] × its standard error.
    pub z_drifts: bool,
    /// Global Ψ₆ of the first half, mean over trajectories ([`super::order_drift`]); `None` when
    /// a trajectory has no Ψ₆ halves (task files written before the Ψ₆ check, a half without a
    /// frame). Read as `None` from summaries written before.
    #[serde(default)]
    pub psi6_first_half: Option<f64>,
    #[serde(default)]
    /// Global Ψ₆ of the second half, mean over trajectories (`None` as the first half's).
    pub psi6_second_half: Option<f64>,
    /// second − first.
    #[serde(default)]
    pub psi6_difference: Option<f64>,
    /// From the halves' frame scatter (√(Σ σ₁² + σ₂²)/K with σ = scatter/√frames), or the
    /// spread of the differences over trajectories / √K if larger (from
    /// [`OVER_TRAJECTORIES_FROM`] trajectories on).
    #[serde(default)]
    pub psi6_difference_stderr: Option<f64>,
    /// The absolute floor |ΔΨ₆| must also exceed ([`super::psi6_drift_floor`] of the state's N).
    #[serde(default)]
    pub psi6_drift_floor: Option<f64>,
    /// |ΔΨ₆| > [`super::PSI6_DRIFT_STANDARD_ERRORS`] × its standard error and
    /// |ΔΨ₆| > `psi6_drift_floor` ([`super::psi6_drifts`]).
    #[serde(default)]
    pub psi6_drifts: bool,
}

/// From this many trajectories on, their spread also enters the drift's standard error.
pub const OVER_TRAJECTORIES_FROM: usize = 5;

/// How many standard errors apart the halves' Z must be to flag a drift.
pub const DRIFT_STANDARD_ERRORS: f64 = 3.0;

/// One trajectory's value of a quantity in the two halves of its measurement, with their errors.
pub(crate) struct HalfPair {
    pub first: f64,
    pub second: f64,
    pub first_stderr: Option<f64>,
    pub second_stderr: Option<f64>,
}

/// Over the trajectories of a state: the mean first and second half, the mean difference
/// (second − first) and its standard error. Within each trajectory the halves' own errors
/// (√(Σ σ₁² + σ₂²)/K); over trajectories the spread of the differences / √K, used from
/// [`OVER_TRAJECTORIES_FROM`] on (with two or three a standard deviation is too noisy to test at
/// 3 standard errors); the larger of the two. `None` without trajectories.
pub(crate) fn difference_of_halves(pairs: &[HalfPair]) -> Option<(f64, f64, f64, Option<f64>)> {
    let k = pairs.len();
    if k == 0 {
        return None;
    }
    let mean = |f: &dyn Fn(&HalfPair) -> f64| pairs.iter().map(f).sum::<f64>() / k as f64;
    let first = mean(&|h| h.first);
    let second = mean(&|h| h.second);
    let d = mean(&|h| h.second - h.first);
    let within = pairs
        .iter()
        .map(|h| match (h.first_stderr, h.second_stderr) {
            (Some(a), Some(b)) => Some(a * a + b * b),
            _ => None,
        })
        .sum::<Option<f64>>()
        .map(|var| var.sqrt() / k as f64);
    let spread = (k >= OVER_TRAJECTORIES_FROM).then(|| {
        let var = pairs
            .iter()
            .map(|h| (h.second - h.first - d).powi(2))
            .sum::<f64>()
            / (k - 1) as f64;
        (var / k as f64).sqrt()
    });
    let stderr = match (within, spread) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    Some((first, second, d, stderr))
}

/// The drift check over the halves of each trajectory of a state of `n` disks: Z from `halves`,
/// Ψ₆ from `psi6_halves` (one per trajectory, or empty for no Ψ₆ check).
pub fn drift_of(halves: &[ZHalves], psi6_halves: &[Psi6Halves], n: usize) -> Option<Drift> {
    let pairs: Vec<HalfPair> = halves
        .iter()
        .map(|h| HalfPair {
            first: h.first.z,
            second: h.second.z,
            first_stderr: h.first.z_stderr,
            second_stderr: h.second.z_stderr,
        })
        .collect();
    let (first, second, d, stderr) = difference_of_halves(&pairs)?;
    let psi6 = psi6_difference(psi6_halves);
    Some(Drift {
        z_first_half: first,
        z_second_half: second,
        z_difference: d,
        z_difference_stderr: stderr,
        z_drifts: stderr.is_some_and(|s| d.abs() > DRIFT_STANDARD_ERRORS * s),
        psi6_first_half: psi6.map(|p| p.0),
        psi6_second_half: psi6.map(|p| p.1),
        psi6_difference: psi6.map(|p| p.2),
        psi6_difference_stderr: psi6.and_then(|p| p.3),
        psi6_drift_floor: psi6.map(|_| psi6_drift_floor(n)),
        psi6_drifts: psi6.is_some_and(|p| psi6_drifts(p.2, p.3, n)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn halves(a: f64, b: f64) -> ZHalves {
        ZHalves {
            first: HalfZ {
                z: a,
                z_stderr: Some(0.01),
            },
            second: HalfZ {
                z: b,
                z_stderr: Some(0.01),
            },
        }
    }

    #[test]
    fn a_drift_is_flagged_only_beyond_three_standard_errors() {
        // one trajectory: the halves' blocking errors, √2 · 0.01 each way
        assert!(drift_of(&[halves(4.0, 4.05)], &[], 100).unwrap().z_drifts);
        assert!(!drift_of(&[halves(4.0, 4.03)], &[], 100).unwrap().z_drifts);
        // several: the blocking errors shrink as 1/√K …
        let d = drift_of(
            &[halves(4.0, 4.03), halves(4.0, 4.03), halves(4.0, 4.03)],
            &[],
            100,
        )
        .unwrap();
        assert!(d.z_drifts && (d.z_difference - 0.03).abs() < 1e-12, "{d:?}");
        let d = drift_of(&[halves(4.0, 4.1), halves(4.0, 3.9)], &[], 100).unwrap();
        assert!(!d.z_drifts, "{d:?}");
        // … and from 5 on a larger spread over trajectories wins
        let spread: Vec<ZHalves> = [0.2, -0.1, 0.15, -0.05, 0.1]
            .iter()
            .map(|&x| halves(4.0, 4.0 + x))
            .collect();
        let d = drift_of(&spread, &[], 100).unwrap();
        assert!(
            !d.z_drifts && d.z_difference_stderr.unwrap() > 0.05,
            "{d:?}"
        );
    }

    #[test]
    fn a_drift_written_before_the_psi6_check_still_reads() {
        // from reproduction/quick/summary.json (N = 169, ν = 0.05)
        let old = r#"{"z_first_half": 1.1083081940066803, "z_second_half": 1.1080655160727446,
            "z_difference": -0.00024267793393604556,
            "z_difference_stderr": 0.0002766392352854558, "z_drifts": false}"#;
        let d: Drift = serde_json::from_str(old).unwrap();
        assert_eq!(d.z_first_half, 1.1083081940066803);
        assert!(d.psi6_first_half.is_none() && d.psi6_drift_floor.is_none() && !d.psi6_drifts);
        // and the Z check alone, without Ψ₆ halves, fills no Ψ₆ field
        let z_only = drift_of(&[halves(4.0, 4.0)], &[], 100).unwrap();
        assert!(z_only.psi6_difference.is_none() && !z_only.psi6_drifts);
    }
}
