//! Global bond-orientational order Ψ₆ over the two halves of a measurement phase: the structural
//! companion of the Z halves ([`super::ZHalves`]). A dense state started from a triangular crystal
//! melts or anneals for a long time, and while it does its Ψ₆ (≈ 1 for the crystal, ≈ 0.85/√N for
//! a fluid) still changes. The two checks see different things: Z answers to the local packing,
//! Ψ₆ to the long-range orientational order, which can keep changing after Z has settled and
//! vice versa (VALIDATION.md, "Ψ₆ drift check").
//!
//! **Frames.** Each half gets [`PSI6_FRAMES_PER_HALF`] configurations, planned evenly in the half:
//! at the fractions (k + ½)/F of the half (k = 0 … F − 1) of the planned measurement time
//! (`Measure::Time`) or of the planned collisions (`Measure::Collisions`; the Z halves split at
//! half the collisions too). A frame is taken at the engine's first `sample` call at or past its
//! planned point (the state at exactly a sample time, every `DEFAULT_SAMPLE_DT_TE` = 1 t_E in a
//! sweep), so nothing is added to the per-collision path. Planned points that one sample passes
//! together give one frame, which belongs to the half it lies in (only in runs of a few t_E).
//! Each frame's global Ψ₆ = |⟨ψ₆⟩| comes from [`helfand_analysis::orientational_order`] (the
//! `helfand structure` code: Voronoi neighbours of the periodic configuration).
//!
//! **Blocks.** For the trend test ([`super::stationarity`]) the observer also takes one frame in
//! each of the [`STATIONARITY_BLOCKS`] equal blocks of the measurement (the Z blocks'), at the
//! first sample at or past the block's middle, (k + ½)/B, if that sample still lies in the block
//! (it does when samples are at most half a block apart: a sweep's runs of ≥ 2B t_E). With B = 24
//! the halves' planned points (j + ½)/8 are the middles of blocks 3j + 1, so the halves' frames
//! are eight of the blocks' (one triangulation serves both): 24 frames per run instead of 8.
//!
//! **Cost** (`cargo run --release --example psi6_cost`, thread CPU time): one frame is one
//! Delaunay triangulation of the disks and their images in a 4-spacing margin, 0.22, 0.56, 1.0,
//! 1.4 and 3.2 ms at N = 169, 400, 625, 1024 and 2401; 8 frames are 25 ms of the 23 CPU s of the
//! quick budget's N = 2401 task (0.11 %), 0.4 % of the whole quick budget, and at most 9 % of
//! its shortest task (N = 169, ν = 0.05, ~19 ms). The 24 frames of the blocks (the halves' 8
//! among them) cost three times the frames: 0.40 % of the quick budget at its longer auto runs
//! since d9a19a6, ≤ 0.16 % of the N = 2401 task, 15 % of the shortest (BENCHMARKS.md). None of
//! it is per collision.

use super::drift::{difference_of_halves, HalfPair};
use super::stationarity::STATIONARITY_BLOCKS;
use helfand_analysis::orientational_order;
use helfand_engine::{Collision, Control, Measure, Observer, ObserverResult, Phase, State};
use serde::{Deserialize, Serialize};

/// Configurations per half of the measurement phase whose Ψ₆ is measured.
pub const PSI6_FRAMES_PER_HALF: usize = 4;

/// Global Ψ₆ of one half of the measurement phase, over its frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HalfPsi6 {
    /// Mean of the frames' global Ψ₆ = |⟨ψ₆⟩|.
    pub psi6: f64,
    /// Standard deviation of the frames' Ψ₆ (n − 1 normalisation); `None` with one frame.
    pub psi6_frame_scatter: Option<f64>,
    /// Frames (sample times) in the half.
    pub frames: usize,
}

impl HalfPsi6 {
    fn of(frames: &[f64]) -> Option<HalfPsi6> {
        let k = frames.len();
        if k == 0 {
            return None;
        }
        let mean = frames.iter().sum::<f64>() / k as f64;
        let scatter = (k >= 2).then(|| {
            (frames.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1) as f64).sqrt()
        });
        Some(HalfPsi6 {
            psi6: mean,
            psi6_frame_scatter: scatter,
            frames: k,
        })
    }

    /// Standard error of the half's mean from its frame scatter (frames treated as independent:
    /// in a fluid Ψ₆ decorrelates within a few t_E, far shorter than the frame spacing; in a
    /// state still ordering or melting the scatter includes the trend, which only makes the error
    /// larger).
    pub fn standard_error(&self) -> Option<f64> {
        self.psi6_frame_scatter
            .map(|s| s / (self.frames as f64).sqrt())
    }
}

/// Ψ₆ of the first and second half of one run's measurement phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Psi6Halves {
    /// The first half of the measurement phase.
    pub first: HalfPsi6,
    /// The second half.
    pub second: HalfPsi6,
}

/// An engine observer measuring [`Psi6Halves`] and the Ψ₆ of the [`STATIONARITY_BLOCKS`]
/// blocks ([`Self::blocks`]; module docs: which frames, what they cost). Only its `sample` calls
/// do anything.
#[derive(Debug, Clone)]
pub struct Psi6HalvesObserver {
    measure: Measure,
    active: bool,
    start_time: f64,
    start_collisions: u64,
    /// Index of the next planned frame, 0 … 2F.
    next_frame: usize,
    frames: [Vec<f64>; 2],
    /// Index of the next block whose middle is still ahead, 0 … B.
    next_block: usize,
    block_frames: Vec<Option<f64>>,
}

impl Psi6HalvesObserver {
    /// For a run whose measurement phase is `measure`.
    pub fn new(measure: Measure) -> Self {
        Psi6HalvesObserver {
            measure,
            active: false,
            start_time: 0.0,
            start_collisions: 0,
            next_frame: 2 * PSI6_FRAMES_PER_HALF,
            frames: Default::default(),
            next_block: STATIONARITY_BLOCKS,
            block_frames: Vec::new(),
        }
    }

    /// Global Ψ₆ of one frame in each of the [`STATIONARITY_BLOCKS`] blocks, after the run;
    /// `None` if it never measured or a block has no frame (samples sparser than half a block).
    pub fn blocks(&self) -> Option<Vec<f64>> {
        if self.block_frames.len() != STATIONARITY_BLOCKS {
            return None;
        }
        self.block_frames.iter().copied().collect()
    }

    /// The middle of block k, (k + ½)/B of the measurement.
    fn block_middle(k: usize) -> f64 {
        (k as f64 + 0.5) / STATIONARITY_BLOCKS as f64
    }

    /// Both halves, after the run (`None` if it never measured or a half has no frame).
    pub fn result(&self) -> Option<Psi6Halves> {
        Some(Psi6Halves {
            first: HalfPsi6::of(&self.frames[0])?,
            second: HalfPsi6::of(&self.frames[1])?,
        })
    }

    /// The fraction of the planned measurement reached at `state`.
    fn progress(&self, state: &State) -> f64 {
        match self.measure {
            Measure::Time(t) => (state.time() - self.start_time) / t,
            Measure::Collisions(c) => {
                (state.collisions() - self.start_collisions) as f64 / c as f64
            }
        }
    }

    /// Frame j of 2F sits at (j + ½)/(2F) of the measurement: (k + ½)/F of its half.
    fn planned(frame: usize) -> f64 {
        (frame as f64 + 0.5) / (2 * PSI6_FRAMES_PER_HALF) as f64
    }
}

impl Observer for Psi6HalvesObserver {
    fn phase_started(&mut self, phase: Phase, state: &State) -> ObserverResult {
        if phase == Phase::Measurement {
            self.active = true;
            self.start_time = state.time();
            self.start_collisions = state.collisions();
            self.next_frame = 0;
            self.frames = Default::default();
            self.next_block = 0;
            self.block_frames = vec![None; STATIONARITY_BLOCKS];
        }
        Ok(Control::Continue)
    }

    #[inline]
    fn collision(&mut self, _c: &Collision, _state: &State) -> ObserverResult {
        Ok(Control::Continue)
    }

    fn sample(&mut self, state: &State) -> ObserverResult {
        if !self.active {
            return Ok(Control::Continue);
        }
        let progress = self.progress(state);
        // a zero-length plan (0/0) has no halves and no blocks
        if !progress.is_finite() {
            return Ok(Control::Continue);
        }
        let half_due = self.next_frame < 2 * PSI6_FRAMES_PER_HALF
            && progress >= Self::planned(self.next_frame);
        let block_due = self.next_block < STATIONARITY_BLOCKS
            && progress >= Self::block_middle(self.next_block);
        if !(half_due || block_due) {
            return Ok(Control::Continue);
        }
        let snapshot = state.snapshot();
        let order = orientational_order(&snapshot.positions, snapshot.box_size).map_err(|e| {
            format!(
                "Psi6 of the configuration at t = {} (drift check): {e}",
                snapshot.time
            )
        })?;
        let psi6 = order.global_psi6;
        if half_due {
            // the half by where the frame is (as the Z halves split), not by which planned point
            // it serves: they differ only when samples are sparse against the run
            let half = usize::from(progress >= 0.5);
            self.frames[half].push(psi6);
            // every planned point this sample has passed is served by this one frame
            while self.next_frame < 2 * PSI6_FRAMES_PER_HALF
                && progress >= Self::planned(self.next_frame)
            {
                self.next_frame += 1;
            }
        }
        if block_due {
            // the frame belongs to the block it lies in, if that block's middle is passed (a
            // block whose middle and end one sample both passed gets no frame)
            let k = ((progress * STATIONARITY_BLOCKS as f64) as usize).min(STATIONARITY_BLOCKS - 1);
            if progress >= Self::block_middle(k) && self.block_frames[k].is_none() {
                self.block_frames[k] = Some(psi6);
            }
            while self.next_block < STATIONARITY_BLOCKS
                && progress >= Self::block_middle(self.next_block)
            {
                self.next_block += 1;
            }
        }
        Ok(Control::Continue)
    }

    fn finished(&mut self, _state: &State) -> Result<(), helfand_engine::ObserverError> {
        self.active = false;
        Ok(())
    }
}

/// How many standard errors apart the halves' Ψ₆ must be to flag a drift (as for Z).
pub const PSI6_DRIFT_STANDARD_ERRORS: f64 = 3.0;

/// The smallest floor of [`psi6_drift_floor`].
pub const PSI6_DRIFT_FLOOR: f64 = 0.05;

/// How far apart the halves' Ψ₆ must be in absolute terms, besides the 3 standard errors:
/// max([`PSI6_DRIFT_FLOOR`], 1/√N). The frame scatter of 4 frames per half is a noisy error bar
/// (3 degrees of freedom each), so the 3-σ rule alone flags a settled state now and then; the
/// floor sits above what settled states were measured to do (VALIDATION.md, "Ψ₆ drift check",
/// 400 t_E, 30 trajectories each): a fluid (ν = 0.5) has Ψ₆ ≈ 0.85/√N and per-trajectory
/// |ΔΨ₆| ≤ 0.7/√N (0.055, 0.034, 0.022 at N = 169, 400, 1024), hence the 1/√N; ordered states
/// that stay ordered (triangular starts at ν = 0.71, 0.72, N = 400 and 1024) wander slowly by
/// |ΔΨ₆| ≤ 0.034, hence the 0.05 at large N. A crystal melting during the measurement changes Ψ₆
/// by 0.04–0.24 between the halves on average over trajectories, up to 0.3 in one (ν = 0.69–0.70,
/// same measurements).
pub fn psi6_drift_floor(n: usize) -> f64 {
    PSI6_DRIFT_FLOOR.max(1.0 / (n as f64).sqrt())
}

/// The Ψ₆ part of the drift check over the halves of each trajectory of a state: (first-half
/// mean, second-half mean, mean difference, its standard error). The standard error is the
/// halves' frame errors combined (√(Σ σ₁² + σ₂²)/K) or, with at least
/// [`super::drift::OVER_TRAJECTORIES_FROM`] trajectories, the spread of the differences / √K if
/// larger: the rule of the Z halves.
pub fn psi6_difference(halves: &[Psi6Halves]) -> Option<(f64, f64, f64, Option<f64>)> {
    let pairs: Vec<HalfPair> = halves
        .iter()
        .map(|h| HalfPair {
            first: h.first.psi6,
            second: h.second.psi6,
            first_stderr: h.first.standard_error(),
            second_stderr: h.second.standard_error(),
        })
        .collect();
    difference_of_halves(&pairs)
}

/// The Ψ₆ drift rule for N disks: |ΔΨ₆| > [`PSI6_DRIFT_STANDARD_ERRORS`] standard errors AND
/// |ΔΨ₆| > [`psi6_drift_floor`]`(n)`; never without a standard error.
pub fn psi6_drifts(difference: f64, stderr: Option<f64>, n: usize) -> bool {
    stderr.is_some_and(|s| {
        difference.abs() > PSI6_DRIFT_STANDARD_ERRORS * s && difference.abs() > psi6_drift_floor(n)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{run_one, RunLength, RunSpec};
    use helfand_engine::{Interval, Lattice, SystemConfig};

    fn half(psi6: f64, scatter: f64) -> HalfPsi6 {
        HalfPsi6 {
            psi6,
            psi6_frame_scatter: Some(scatter),
            frames: PSI6_FRAMES_PER_HALF,
        }
    }

    fn halves(a: f64, b: f64, scatter: f64) -> Psi6Halves {
        Psi6Halves {
            first: half(a, scatter),
            second: half(b, scatter),
        }
    }

    fn flagged(h: &[Psi6Halves], n: usize) -> bool {
        let (_, _, d, se) = psi6_difference(h).unwrap();
        psi6_drifts(d, se, n)
    }

    #[test]
    fn psi6_drift_needs_three_standard_errors_and_the_floor() {
        assert_eq!(psi6_drift_floor(169), 1.0 / 13.0);
        assert_eq!(psi6_drift_floor(400), PSI6_DRIFT_FLOOR);
        assert_eq!(psi6_drift_floor(2401), PSI6_DRIFT_FLOOR);
        // a melting crystal: 0.7 → 0.4 with a frame scatter of 0.05 (σ of the difference 0.035)
        assert!(flagged(&[halves(0.7, 0.4, 0.05)], 1024));
        // the same difference inside a scatter of 0.3 (σ 0.21) is 1.4 σ: not flagged
        assert!(!flagged(&[halves(0.7, 0.4, 0.3)], 1024));
        // 0.07 at 20 σ: above the floor 0.05 of N = 1024, below the 1/13 of N = 169, whose
        // fluids fluctuate that much
        let h = [halves(0.06, 0.13, 0.005)];
        assert!(flagged(&h, 1024) && !flagged(&h, 169));
        // 0.04 is below the floor at every N, however many standard errors
        assert!(!flagged(&[halves(0.70, 0.74, 0.001)], 10_000));
        // from 5 trajectories a large spread of the differences is the error bar: mean 0.07,
        // each trajectory's frames say ±0.004, the trajectories disagree by ±0.2
        let spread: Vec<Psi6Halves> = [0.3, -0.2, 0.25, -0.1, 0.1]
            .iter()
            .map(|&x| halves(0.5, 0.5 + x, 0.01))
            .collect();
        let (_, _, d, se) = psi6_difference(&spread).unwrap();
        assert!((d - 0.07).abs() < 1e-12 && se.unwrap() > 0.05, "{d} {se:?}");
        assert!(!psi6_drifts(d, se, 1024));
        // …and trajectories that agree on a drift are flagged through it
        let agree: Vec<Psi6Halves> = [0.2, 0.22, 0.18, 0.21, 0.19]
            .iter()
            .map(|&x| halves(0.5, 0.5 - x, 0.1))
            .collect();
        assert!(flagged(&agree, 1024));
    }

    #[test]
    fn without_a_frame_scatter_there_is_no_psi6_check() {
        let one = HalfPsi6::of(&[0.9]).unwrap();
        assert_eq!(one.psi6_frame_scatter, None);
        let h = Psi6Halves {
            first: one,
            second: HalfPsi6::of(&[0.1]).unwrap(),
        };
        let (_, _, d, se) = psi6_difference(&[h]).unwrap();
        assert!(se.is_none() && !psi6_drifts(d, se, 1024));
        assert!(psi6_difference(&[]).is_none());
        assert!(HalfPsi6::of(&[]).is_none());
    }

    /// The frames of a run: F per half at the planned points, whether the measurement is a time
    /// or a number of collisions; a triangular crystal (seed 4) starts highly ordered.
    #[test]
    fn each_half_gets_its_frames_for_time_and_collision_plans() {
        let config = SystemConfig {
            n: 64,
            nu: 0.72,
            lattice: Lattice::Triangular,
            seed: 4,
            cells: None,
        };
        for measure in [
            RunLength::enskog_times(40.0),
            RunLength::CollisionsPerDisk(40.0),
        ] {
            let spec = RunSpec::new(
                config.clone(),
                0.0,
                measure,
                Some(Interval::EnskogTimes(1.0)),
            );
            let mut observer = Psi6HalvesObserver::new(spec.plan.measure);
            run_one(&spec, &mut observer).unwrap();
            let h = observer.result().expect("both halves");
            assert_eq!(
                (h.first.frames, h.second.frames),
                (PSI6_FRAMES_PER_HALF, PSI6_FRAMES_PER_HALF),
                "{measure:?}: {h:?}"
            );
            for half in [h.first, h.second] {
                assert!(half.psi6 > 0.3 && half.psi6 <= 1.0, "{measure:?}: {h:?}");
                assert!(half.psi6_frame_scatter.unwrap() >= 0.0);
            }
        }
        // a run of 3 t_E has samples at 0, 1/3, 2/3 and 1 of it: the one at 1/3 serves all the
        // first half's planned points, 2/3 and the end are in the second half (a frame belongs to
        // the half it lies in), so the first half has no scatter and the state no Ψ₆ check
        let spec = RunSpec::new(
            config,
            0.0,
            RunLength::enskog_times(3.0),
            Some(Interval::EnskogTimes(1.0)),
        );
        let mut observer = Psi6HalvesObserver::new(spec.plan.measure);
        run_one(&spec, &mut observer).unwrap();
        let h = observer.result().expect("both halves");
        assert_eq!((h.first.frames, h.second.frames), (1, 2), "{h:?}");
        assert_eq!(h.first.psi6_frame_scatter, None);
    }
}
