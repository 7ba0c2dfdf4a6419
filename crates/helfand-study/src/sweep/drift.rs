//! Z over the two halves of a measurement phase: the smallest check that a state was still
//! relaxing when it was measured (a dense state started from a lattice compresses or melts for a
//! long time, and its pressure drifts while it does). The same observer records Z over
//! [`STATIONARITY_BLOCKS`] equal blocks of the measurement for the trend test
//! ([`super::stationarity`]); the halves are its blocks' two halves.

use helfand_engine::moments::{PairVelocities, VirialPressure};
use helfand_engine::{Clock, Collision, Control, Measure, Observer, ObserverResult, Phase, State};
use serde::{Deserialize, Serialize};

use super::order_drift::{psi6_difference, psi6_drift_floor, psi6_drifts, Psi6Halves};
use super::stationarity::{Trend, STATIONARITY_BLOCKS};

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

/// An engine observer measuring [`ZHalves`] and the Z of [`STATIONARITY_BLOCKS`] equal blocks
/// of the measurement ([`Self::blocks`]): one [`VirialPressure`] per half (split at half the
/// planned time, or half the planned collisions), each with k_BT of the phase's start (collisions
/// are elastic) and blocks of one t_E; a half's Z is its
/// [`VirialPressure::z_virial_of_collisions`], its error the blocks'. The B blocks end at k/B of
/// the planned time (or collisions), k = 1 … B, the halves' split among them; at each end the
/// halves' running virial sum is read ([`VirialPressure::virial_trace`]), so a block's Z is the
/// halves' formula over its stretch and nothing is added per collision (the check for the next
/// block end replaces the check for the split).
#[derive(Debug, Clone)]
pub struct ZHalvesObserver {
    measure: Measure,
    active: bool,
    n: usize,
    temperature: f64,
    block_time: f64,
    /// The next block end (index, planned time, planned collisions; `B`, ∞, `u64::MAX` after
    /// the last).
    next_end: usize,
    next_end_time: f64,
    next_end_collisions: u64,
    collisions: u64,
    /// The halves measured so far: the first, then the second from the split on.
    halves: Vec<VirialPressure>,
    /// Where each half ended.
    ends: [f64; 2],
    /// (time, Σ virial trace of both halves) at the start and at each block end reached.
    marks: Vec<(f64, f64)>,
}

impl ZHalvesObserver {
    /// For a run whose measurement phase is `measure`.
    pub fn new(measure: Measure) -> Self {
        ZHalvesObserver {
            measure,
            active: false,
            n: 0,
            temperature: 0.0,
            block_time: f64::INFINITY,
            next_end: STATIONARITY_BLOCKS,
            next_end_time: f64::INFINITY,
            next_end_collisions: u64::MAX,
            collisions: 0,
            halves: Vec::new(),
            ends: [f64::NAN; 2],
            marks: Vec::new(),
        }
    }

    /// Z (virial route, k_BT of the start) of each of the [`STATIONARITY_BLOCKS`] equal blocks of
    /// the measurement, after the run; `None` if it never measured, stopped before its planned
    /// end, or a block has no duration (a plan of fewer collisions than blocks).
    pub fn blocks(&self) -> Option<Vec<f64>> {
        if self.marks.len() != STATIONARITY_BLOCKS + 1 {
            return None;
        }
        let scale = 2.0 * self.n as f64 * self.temperature;
        self.marks
            .windows(2)
            .map(|w| {
                let duration = w[1].0 - w[0].0;
                (duration > 0.0).then(|| 1.0 + (w[1].1 - w[0].1) / (duration * scale))
            })
            .collect()
    }

    /// Σ virial trace of the halves so far.
    fn virial_trace(&self) -> f64 {
        self.halves.iter().map(VirialPressure::virial_trace).sum()
    }

    /// Sets the planned end of block `k` (0-based) as the next one to wait for.
    fn plan_end(&mut self, k: usize) {
        self.next_end = k;
        (self.next_end_time, self.next_end_collisions) = if k >= STATIONARITY_BLOCKS {
            (f64::INFINITY, u64::MAX)
        } else {
            let fraction = (k + 1) as f64 / STATIONARITY_BLOCKS as f64;
            match self.measure {
                Measure::Time(t) => (self.marks[0].0 + t * fraction, u64::MAX),
                Measure::Collisions(c) => (
                    f64::INFINITY,
                    c.saturating_mul(k as u64 + 1) / STATIONARITY_BLOCKS as u64,
                ),
            }
        };
    }

    /// Collision `c` is at or past the next planned block end: ends every block it passed (at
    /// its planned time, or at `c` for a plan of collisions), the first half at the middle one.
    #[cold]
    #[inline(never)]
    fn end_blocks(&mut self, c: &Collision, state: &State) {
        while c.time >= self.next_end_time || self.collisions >= self.next_end_collisions {
            let at = if c.time >= self.next_end_time {
                self.next_end_time
            } else {
                c.time
            };
            if self.next_end + 1 == STATIONARITY_BLOCKS / 2 {
                self.split(at, c, state);
            }
            self.marks.push((at, self.virial_trace()));
            self.plan_end(self.next_end + 1);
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
            self.n = state.n();
            self.temperature = state.kinetic_energy() / state.n() as f64;
            self.block_time = Clock::t_e_at(state.packing_fraction());
            self.halves = vec![VirialPressure::new(
                t0,
                (0..state.n()).map(|k| state.velocity(k)),
                self.temperature,
                Some(self.block_time),
            )];
            self.marks = vec![(t0, 0.0)];
            self.plan_end(0);
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, c: &Collision, state: &State) -> ObserverResult {
        if self.active {
            if c.time >= self.next_end_time || self.collisions >= self.next_end_collisions {
                self.end_blocks(c, state);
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
            // the last block ends with the run (at its planned end unless it stopped early)
            if self.next_end + 1 == STATIONARITY_BLOCKS {
                self.marks.push((state.time(), self.virial_trace()));
            }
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
    /// The trend test (MSER and a linear trend) of Z over the blocks of the trajectories
    /// ([`super::stationarity`]); `None` when a trajectory has no Z blocks (a task file written
    /// before them) and in summaries written before.
    #[serde(default)]
    pub z_trend: Option<Box<Trend>>,
    /// The trend test of the global Ψ₆ over the blocks (`None` as for Z, or when a block had no
    /// frame).
    #[serde(default)]
    pub psi6_trend: Option<Box<Trend>>,
}

impl Drift {
    /// Z is flagged by the halves or by the trend test.
    pub fn z_unsteady(&self) -> bool {
        self.z_drifts || self.z_trend.as_ref().is_some_and(|t| t.drifts)
    }

    /// Ψ₆ is flagged by the halves or by the trend test.
    pub fn psi6_unsteady(&self) -> bool {
        self.psi6_drifts || self.psi6_trend.as_ref().is_some_and(|t| t.drifts)
    }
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
        z_trend: None,
        psi6_trend: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{Psi6HalvesObserver, PSI6_FRAMES_PER_HALF};
    use crate::{run_one, RunLength, RunSpec};
    use helfand_engine::Interval;
    use helfand_engine::{Lattice, SystemConfig};

    /// The blocks of a run, for a plan of time and of collisions: B of them, each half's Z the
    /// duration-weighted mean of its B/2 blocks (the same virial sum, split finer), blocks that
    /// scatter about the mean; the Ψ₆ halves' frames are blocks 3j + 1 of the Ψ₆ blocks.
    #[test]
    fn the_blocks_split_the_halves_finer() {
        const SEED: u64 = 3;
        let config = SystemConfig {
            n: 100,
            nu: 0.5,
            lattice: Lattice::Square,
            seed: SEED,
            cells: None,
        };
        for measure in [
            RunLength::enskog_times(96.0),
            RunLength::CollisionsPerDisk(96.0),
        ] {
            let spec = RunSpec::new(
                config.clone(),
                50.0,
                measure,
                Some(Interval::EnskogTimes(1.0)),
            );
            let mut z = ZHalvesObserver::new(spec.plan.measure);
            let mut psi6 = Psi6HalvesObserver::new(spec.plan.measure);
            let report = run_one(&spec, &mut (&mut z, &mut psi6)).unwrap();
            let context = format!("seed {SEED}, {measure:?}");
            let halves = z.result().expect("both halves");
            let blocks = z.blocks().expect("every block");
            assert_eq!(blocks.len(), STATIONARITY_BLOCKS, "{context}");
            // the block durations, from the marks, sum to each half's
            let durations: Vec<f64> = z.marks.windows(2).map(|w| w[1].0 - w[0].0).collect();
            let b = STATIONARITY_BLOCKS / 2;
            let weighted = |range: std::ops::Range<usize>| {
                let t: f64 = durations[range.clone()].iter().sum();
                let zt: f64 = range.map(|k| blocks[k] * durations[k]).sum();
                zt / t
            };
            let (first, second) = (weighted(0..b), weighted(b..2 * b));
            assert!(
                (first - halves.first.z).abs() < 1e-12 && (second - halves.second.z).abs() < 1e-12,
                "{context}: blocks {first} {second}, halves {halves:?}"
            );
            assert_eq!(
                z.marks[b].0, z.ends[0],
                "{context}: the split is a block end"
            );
            let total: f64 = durations.iter().sum();
            assert!(
                (z.marks[0].0 + total - report.outcome.end_time).abs()
                    < 1e-9 * report.outcome.end_time,
                "{context}"
            );
            if let RunLength::Time(_) = measure {
                // equal blocks of the planned time
                let d0 = durations[0];
                assert!(
                    durations.iter().all(|d| (d - d0).abs() < 1e-9 * d0),
                    "{context}: {durations:?}"
                );
            }
            // blocks of 4 t_E at N = 100, ν = 0.5 (Henderson's Z = 4.125) scatter by ~5 %, not
            // zero, not 25 %
            let mean = blocks.iter().sum::<f64>() / blocks.len() as f64;
            let spread = blocks.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max);
            assert!(
                mean > 3.9 && mean < 4.4 && spread > 0.0 && spread < 1.0,
                "{context}: {blocks:?}"
            );
            let p = psi6.blocks().expect("a frame in every block");
            let h = psi6.result().expect("both halves");
            assert_eq!(p.len(), STATIONARITY_BLOCKS, "{context}");
            let of = |js: std::ops::Range<usize>| {
                js.map(|j| p[3 * j + 1]).sum::<f64>() / PSI6_FRAMES_PER_HALF as f64
            };
            let f = PSI6_FRAMES_PER_HALF;
            assert!(
                (of(0..f) - h.first.psi6).abs() < 1e-15
                    && (of(f..2 * f) - h.second.psi6).abs() < 1e-15,
                "{context}: {p:?} {h:?}"
            );
            assert!(p.iter().all(|x| *x >= 0.0 && *x < 0.5), "{context}: {p:?}");
        }
    }

    /// Too few collisions for the blocks, or samples too sparse for a frame in each: no blocks
    /// (the halves as before).
    #[test]
    fn a_run_too_short_for_its_blocks_has_none() {
        let config = SystemConfig {
            n: 64,
            nu: 0.3,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let spec = RunSpec::new(
            config,
            0.0,
            RunLength::enskog_times(10.0),
            Some(Interval::EnskogTimes(1.0)),
        );
        let mut z = ZHalvesObserver::new(spec.plan.measure);
        let mut psi6 = Psi6HalvesObserver::new(spec.plan.measure);
        run_one(&spec, &mut (&mut z, &mut psi6)).unwrap();
        // 24 blocks of 10 t_E each have collisions: Z blocks exist
        assert_eq!(z.blocks().map(|b| b.len()), Some(STATIONARITY_BLOCKS));
        // samples every t_E cannot put a frame into blocks of 0.42 t_E
        assert!(psi6.blocks().is_none());
        assert!(psi6.result().is_some());
        assert!(ZHalvesObserver::new(Measure::Collisions(10))
            .blocks()
            .is_none());
        let mut few = ZHalvesObserver::new(Measure::Collisions(10));
        let spec = RunSpec {
            plan: helfand_engine::RunPlan {
                measure: Measure::Collisions(10),
                ..spec.plan
            },
            ..spec
        };
        run_one(&spec, &mut few).unwrap();
        // 10 collisions for 24 blocks: most blocks last no time
        assert!(few.blocks().is_none());
    }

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
