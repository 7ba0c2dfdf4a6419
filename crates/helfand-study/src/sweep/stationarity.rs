//! Stationarity over the blocks of a measurement: each task records Z and global Ψ₆ over
//! [`STATIONARITY_BLOCKS`] equal blocks of its measurement phase ([`super::ZHalvesObserver`],
//! [`super::Psi6HalvesObserver`]; `z_blocks`, `psi6_blocks` of [`super::TaskResult`]), finer than
//! the two halves of [`super::drift`], so that a slow relaxation through the run can be seen as
//! a trend rather than only as a difference of halves.
//!
//! **The trend test** ([`trend_of`]) runs on the block series averaged over a state's
//! trajectories, x̄_b (b = 0 … B − 1), and has two parts:
//!
//! * **MSER** (White 1997, *Simulation* 69, 323): the truncation d* (in blocks) minimising the
//!   marginal standard error of the remaining mean, MSER(d) = Σ_{b ≥ d} (x̄_b − x̄_{d…})² / (B − d)²,
//!   searched over 0 ≤ d ≤ B/2 ([`MSER_MAX_TRUNCATION_FRACTION`]). MSER's d* alone is noisy: on
//!   stationary series it lands beyond B/4 in 9–20 % of them (synthetic AR(1), VALIDATION.md,
//!   "Stationarity: MSER and trend"), so a state is flagged when d* ≥ 1 block (a warm-up was
//!   found: d* beyond 0 of the series) **and** the truncated blocks differ from the rest by more
//!   than [`TREND_STANDARD_ERRORS`] standard errors: the mean of blocks 0 … d* − 1 minus the mean
//!   of the rest, per trajectory, its error the larger of the blocks' scatter (the rest's
//!   standard deviation × √(1/d* + 1/(B − d*)), blocks taken as independent; with fewer than 5
//!   trajectories widened by √((1 + ρ)/(1 − ρ)), ρ the averaged blocks' lag-1 correlation) and, from
//!   [`super::drift::OVER_TRAJECTORIES_FROM`] trajectories on, the spread of the trajectories'
//!   differences / √K. Reported: d*, and the shift of the state's mean that the truncation
//!   would make (x̄ of all blocks − x̄ of the kept ones = d*/B × the difference) with its error.
//! * **A linear trend**: the least-squares slope of each trajectory's blocks against block
//!   index, as the change over the run (slope × B), averaged over trajectories; its error the
//!   larger of the averaged series' least-squares error and (from 5 trajectories) the spread of
//!   the trajectories' slopes / √K; flagged beyond [`TREND_STANDARD_ERRORS`]. It adds power for
//!   relaxations slower than a few blocks, which MSER does not truncate (VALIDATION.md).
//!
//! A state is flagged (`drifts`) when either part is. A relaxation slower than the run itself
//! (time constant ≳ the run) shifts the mean by a few of its standard errors while changing the
//! series by no more than that across the run: no test inside the run sees it (VALIDATION.md
//! gives the rates); only a longer run does.

use serde::{Deserialize, Serialize};

use super::drift::OVER_TRAJECTORIES_FROM;

/// Equal blocks of a measurement phase whose Z and Ψ₆ a task records. 24: enough points for a
/// truncation search over the series (MSER) and a trend fit, blocks still long (a 500 t_E run
/// gives blocks of ~21 t_E, far past Z's correlation time in a fluid), and a multiple of 8 by
/// an odd number, so that the Ψ₆ halves' planned frames (j + ½)/8 are block middles
/// (3j + 1 + ½)/24 and cost no extra triangulation; even, so the halves are 12 blocks each.
pub const STATIONARITY_BLOCKS: usize = 24;

/// The largest MSER truncation searched, as a fraction of the blocks (White's rule: a warm-up
/// longer than half the run means the run is too short to say).
pub const MSER_MAX_TRUNCATION_FRACTION: f64 = 0.5;

/// How many standard errors the truncated blocks (MSER) or the change over the run (slope) must
/// reach to flag a trend (as the halves' 3).
pub const TREND_STANDARD_ERRORS: f64 = 3.0;

/// Fewer blocks than this get no trend test.
pub const MIN_TREND_BLOCKS: usize = 8;

/// The trend test of one quantity (Z or Ψ₆) of a state, over its trajectories' blocks (module
/// docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trend {
    /// Blocks per trajectory.
    pub blocks: usize,
    /// Trajectories averaged.
    pub trajectories: usize,
    /// MSER's truncation d*, in blocks (0 … B/2).
    pub mser_truncation_blocks: usize,
    /// The mean over all blocks minus the mean over blocks d* … B − 1 (0 when d* = 0): how far
    /// the warm-up MSER found moves the state's value.
    pub mser_shift: f64,
    /// Its standard error (`None` when d* = 0, or without an error: one trajectory of constant
    /// blocks).
    pub mser_shift_stderr: Option<f64>,
    /// d* ≥ 1 and |shift| > [`TREND_STANDARD_ERRORS`] × its standard error.
    pub mser_drifts: bool,
    /// The least-squares change over the run (slope per block × B), mean over trajectories.
    pub change_over_run: f64,
    /// Its standard error.
    pub change_over_run_stderr: Option<f64>,
    /// |change| > [`TREND_STANDARD_ERRORS`] × its standard error.
    pub slope_drifts: bool,
    /// Either part flags the state.
    pub drifts: bool,
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (n − 1); `None` below 2 values.
fn std_dev(x: &[f64]) -> Option<f64> {
    (x.len() >= 2).then(|| {
        let m = mean(x);
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
    })
}

/// The larger of an error from within the series and (from [`OVER_TRAJECTORIES_FROM`]
/// trajectories) one from the spread over trajectories of the per-trajectory values.
fn larger_error(within: Option<f64>, per_trajectory: &[f64]) -> Option<f64> {
    let k = per_trajectory.len();
    let spread = if k >= OVER_TRAJECTORIES_FROM {
        std_dev(per_trajectory).map(|s| s / (k as f64).sqrt())
    } else {
        None
    };
    match (within, spread) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
    .filter(|e| *e > 0.0 && e.is_finite())
}

/// MSER's truncation of `x`: the d in 0 ..= `max_d` minimising Σ_{b ≥ d} (x_b − mean)² / (n − d)²
/// (the first on ties).
pub fn mser_truncation(x: &[f64], max_d: usize) -> usize {
    let n = x.len();
    let mut best = (0, f64::INFINITY);
    for d in 0..=max_d.min(n.saturating_sub(2)) {
        let rest = &x[d..];
        let m = mean(rest);
        let statistic =
            rest.iter().map(|v| (v - m).powi(2)).sum::<f64>() / ((n - d) as f64).powi(2);
        if statistic < best.1 {
            best = (d, statistic);
        }
    }
    best.0
}

/// The factor √((1 + ρ)/(1 − ρ)) by which correlated blocks widen an error computed as if they
/// were independent, ρ the lag-1 autocorrelation of `x`'s residuals about its least-squares line
/// (taken in [0, 0.9]: 24 blocks measure ρ poorly, and a negative one would shrink the error).
fn correlation_factor(x: &[f64]) -> f64 {
    let n = x.len();
    let centre = (n as f64 - 1.0) / 2.0;
    let (b, _) = slope(x);
    let m = mean(x);
    let r: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| v - m - b * (i as f64 - centre))
        .collect();
    let var: f64 = r.iter().map(|v| v * v).sum();
    if var <= 0.0 {
        return 1.0;
    }
    let rho = (r.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / var).clamp(0.0, 0.9);
    ((1.0 + rho) / (1.0 - rho)).sqrt()
}

/// Least-squares slope of `x` against its index, and its standard error from the residuals
/// (`None` below 3 points).
fn slope(x: &[f64]) -> (f64, Option<f64>) {
    let n = x.len() as f64;
    let centre = (n - 1.0) / 2.0;
    let sxx: f64 = (0..x.len()).map(|i| (i as f64 - centre).powi(2)).sum();
    let m = mean(x);
    let b = x
        .iter()
        .enumerate()
        .map(|(i, v)| (i as f64 - centre) * (v - m))
        .sum::<f64>()
        / sxx;
    let stderr = (x.len() >= 3).then(|| {
        let residuals: f64 = x
            .iter()
            .enumerate()
            .map(|(i, v)| (v - m - b * (i as f64 - centre)).powi(2))
            .sum();
        (residuals / (n - 2.0) / sxx).sqrt()
    });
    (b, stderr)
}

/// The trend test over the block series of a state's trajectories (one series each, all of the
/// same length; module docs). `None` without trajectories, with series of unequal length or of
/// fewer than [`MIN_TREND_BLOCKS`] blocks, or with a value that is not finite.
pub fn trend_of(series: &[Vec<f64>]) -> Option<Trend> {
    let k = series.len();
    let b = series.first()?.len();
    if b < MIN_TREND_BLOCKS
        || series.iter().any(|s| s.len() != b)
        || series.iter().flatten().any(|v| !v.is_finite())
    {
        return None;
    }
    let averaged: Vec<f64> = (0..b)
        .map(|i| series.iter().map(|s| s[i]).sum::<f64>() / k as f64)
        .collect();
    let max_d = (MSER_MAX_TRUNCATION_FRACTION * b as f64).floor() as usize;
    let d = mser_truncation(&averaged, max_d);
    // with the trajectories' spread in the error (K ≥ 5) the blocks' correlation is in it; below,
    // the blocks' own scatter is the error and is widened for their correlation (a drift makes
    // residuals correlated too, which would cost power if applied always: VALIDATION.md)
    let correlation = if k < OVER_TRAJECTORIES_FROM {
        correlation_factor(&averaged)
    } else {
        1.0
    };
    let (shift, shift_stderr) = if d == 0 {
        (0.0, None)
    } else {
        let difference = |x: &[f64]| mean(&x[..d]) - mean(&x[d..]);
        let per_trajectory: Vec<f64> = series.iter().map(|s| difference(s)).collect();
        let within = std_dev(&averaged[d..])
            .map(|s| correlation * s * (1.0 / d as f64 + 1.0 / (b - d) as f64).sqrt());
        let fraction = d as f64 / b as f64;
        (
            fraction * difference(&averaged),
            larger_error(within, &per_trajectory).map(|e| fraction * e),
        )
    };
    let mser_drifts = shift_stderr.is_some_and(|e| shift.abs() > TREND_STANDARD_ERRORS * e);
    let blocks = b as f64;
    let slopes: Vec<f64> = series.iter().map(|s| slope(s).0 * blocks).collect();
    let change = mean(&slopes);
    let change_stderr = larger_error(
        slope(&averaged).1.map(|e| correlation * e * blocks),
        &slopes,
    );
    let slope_drifts = change_stderr.is_some_and(|e| change.abs() > TREND_STANDARD_ERRORS * e);
    Some(Trend {
        blocks: b,
        trajectories: k,
        mser_truncation_blocks: d,
        mser_shift: shift,
        mser_shift_stderr: shift_stderr,
        mser_drifts,
        change_over_run: change,
        change_over_run_stderr: change_stderr,
        slope_drifts,
        drifts: mser_drifts || slope_drifts,
    })
}

/// Seeded synthetic block series for measuring the trend test (VALIDATION.md, "Stationarity:
/// MSER and trend"): K trajectories of B blocks, each a stationary AR(1) series of unit variance
/// and lag-1 correlation φ, plus a planted exponential relaxation A·e^(−t/τ) (t over the run
/// 0 … 1, τ in units of the run) whose amplitude is set so that it biases the trajectory-averaged
/// mean by `bias_se` of the mean's standard error (σ of the mean of K·B AR(1) values).
#[cfg(test)]
pub(crate) mod synthetic {
    use super::STATIONARITY_BLOCKS;
    use crate::sweep::drift::{difference_of_halves, HalfPair, DRIFT_STANDARD_ERRORS};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha20Rng;

    /// What to generate.
    #[derive(Debug, Clone, Copy)]
    pub struct Spec {
        pub trajectories: usize,
        /// Lag-1 correlation of the blocks.
        pub phi: f64,
        /// Bias of the mean, in its standard errors (0: stationary).
        pub bias_se: f64,
        /// Relaxation time / run length.
        pub tau_run: f64,
    }

    /// Standard error of the mean of K AR(1) series of B blocks (unit variance, lag-1 φ).
    pub fn mean_stderr(k: usize, phi: f64) -> f64 {
        let b = STATIONARITY_BLOCKS;
        let factor: f64 = 1.0
            + 2.0
                * (1..b)
                    .map(|j| (1.0 - j as f64 / b as f64) * phi.powi(j as i32))
                    .sum::<f64>();
        (factor / (b * k) as f64).sqrt()
    }

    /// The planted relaxation's mean over each block.
    pub fn planted(spec: &Spec) -> Vec<f64> {
        let b = STATIONARITY_BLOCKS as f64;
        let tau = spec.tau_run;
        let bias_per_amplitude = tau * (1.0 - (-1.0 / tau).exp());
        let amplitude =
            spec.bias_se * mean_stderr(spec.trajectories, spec.phi) / bias_per_amplitude;
        (0..STATIONARITY_BLOCKS)
            .map(|i| {
                let (t0, t1) = (i as f64 / b, (i + 1) as f64 / b);
                amplitude * tau * b * ((-t0 / tau).exp() - (-t1 / tau).exp())
            })
            .collect()
    }

    fn normal(rng: &mut ChaCha20Rng) -> f64 {
        // Box–Muller from two uniforms in (0, 1]
        let u = |rng: &mut ChaCha20Rng| ((rng.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
        let (a, b) = (u(rng), u(rng));
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// One state's block series.
    pub fn series(spec: &Spec, rng: &mut ChaCha20Rng) -> Vec<Vec<f64>> {
        let drift = planted(spec);
        let innovation = (1.0 - spec.phi * spec.phi).sqrt();
        (0..spec.trajectories)
            .map(|_| {
                let mut x = normal(rng);
                drift
                    .iter()
                    .enumerate()
                    .map(|(i, d)| {
                        if i > 0 {
                            x = spec.phi * x + innovation * normal(rng);
                        }
                        x + d
                    })
                    .collect()
            })
            .collect()
    }

    /// The halves check of the same series (the rule of the Z halves, [`difference_of_halves`]):
    /// each half's error its blocks' scatter / √(B/2).
    pub fn halves_flag(series: &[Vec<f64>]) -> bool {
        let half = STATIONARITY_BLOCKS / 2;
        let stats = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
            (m, (var / x.len() as f64).sqrt())
        };
        let pairs: Vec<HalfPair> = series
            .iter()
            .map(|s| {
                let (a, ea) = stats(&s[..half]);
                let (b, eb) = stats(&s[half..]);
                HalfPair {
                    first: a,
                    second: b,
                    first_stderr: Some(ea),
                    second_stderr: Some(eb),
                }
            })
            .collect();
        let (_, _, d, se) = difference_of_halves(&pairs).expect("trajectories");
        se.is_some_and(|s| d.abs() > DRIFT_STANDARD_ERRORS * s)
    }

    /// Fractions of `count` seeded states (seeds `seed` …) flagged by: the halves, MSER, the
    /// slope, the trend test (MSER or slope), either check (halves or trend); and the fraction
    /// whose MSER truncation alone is past B/4 (what a rule on d* only would flag).
    pub fn rates(spec: &Spec, count: usize, seed: u64) -> [f64; 6] {
        let mut flagged = [0usize; 6];
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        for _ in 0..count {
            let s = series(spec, &mut rng);
            let t = super::trend_of(&s).expect("a trend");
            let h = halves_flag(&s);
            for (f, on) in flagged.iter_mut().zip([
                h,
                t.mser_drifts,
                t.slope_drifts,
                t.drifts,
                h || t.drifts,
                4 * t.mser_truncation_blocks > t.blocks,
            ]) {
                *f += usize::from(on);
            }
        }
        flagged.map(|f| f as f64 / count as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::synthetic::{rates, Spec};
    use super::*;
    use crate::sweep::{run_task, PlanAnalysis, Task, TaskResult};
    use helfand_engine::Lattice;
    use std::sync::atomic::AtomicBool;

    #[test]
    fn mser_truncates_a_warm_up_and_not_a_flat_series() {
        let mut x = vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0];
        assert_eq!(mser_truncation(&x, 5), 0);
        x[0] = 20.0;
        x[1] = 10.0;
        assert_eq!(mser_truncation(&x, 5), 2);
        // never past max_d
        assert!(mser_truncation(&x, 1) <= 1);
    }

    #[test]
    fn a_trend_needs_equal_finite_series_of_enough_blocks() {
        assert!(trend_of(&[]).is_none());
        assert!(trend_of(&[vec![1.0; 7]]).is_none());
        assert!(trend_of(&[vec![1.0; 24], vec![1.0; 23]]).is_none());
        let mut nan = vec![1.0; 24];
        nan[3] = f64::NAN;
        assert!(trend_of(&[nan]).is_none());
        // constant blocks: no error bar, nothing flagged
        let t = trend_of(&[vec![2.0; 24]]).unwrap();
        assert!(!t.drifts && t.change_over_run_stderr.is_none(), "{t:?}");
        // a clean ramp is a trend of its size
        let ramp: Vec<f64> = (0..24)
            .map(|i| i as f64 / 24.0 + 0.01 * (i % 2) as f64)
            .collect();
        let t = trend_of(&[ramp]).unwrap();
        assert!(
            t.slope_drifts && (t.change_over_run - 1.0).abs() < 0.02,
            "{t:?}"
        );
    }

    /// The table of VALIDATION.md, "Stationarity: MSER and trend": detection rates of planted
    /// relaxations and false-alarm rates of stationary series, 2000 seeded states per row.
    /// `cargo test --release -p helfand-study -- --ignored --nocapture stationarity_table`
    #[test]
    #[ignore]
    fn stationarity_table() {
        const SEED: u64 = 1997;
        const STATES: usize = 2000;
        let header = "| K | φ | bias (σ of the mean) | τ / run | halves | MSER | slope | trend (MSER or slope) | halves or trend | d* > B/4 alone |\n|---|---|---|---|---|---|---|---|---|---|";
        println!("{header}");
        let mut row = 0u64;
        let mut run = |spec: Spec| {
            row += 1;
            let r = rates(&spec, STATES, SEED + 1000 * row);
            println!(
                "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                spec.trajectories,
                spec.phi,
                spec.bias_se,
                if spec.bias_se == 0.0 {
                    "–".to_string()
                } else {
                    spec.tau_run.to_string()
                },
                r[0],
                r[1],
                r[2],
                r[3],
                r[4],
                r[5]
            );
            r
        };
        for trajectories in [24, 10] {
            for bias_se in [1.0, 2.0, 2.6, 3.0] {
                for tau_run in [0.03, 0.1, 0.3, 1.0] {
                    let r = run(Spec {
                        trajectories,
                        phi: 0.3,
                        bias_se,
                        tau_run,
                    });
                    if bias_se >= 3.0 && tau_run <= 0.1 {
                        assert!(r[3] > 0.85, "seed {SEED}, row {row}: {r:?}");
                    }
                }
            }
        }
        for trajectories in [24, 10, 4] {
            for phi in [0.0, 0.3, 0.6] {
                let r = run(Spec {
                    trajectories,
                    phi,
                    bias_se: 0.0,
                    tau_run: 1.0,
                });
                // fewer than 5 trajectories: the blocks' own scatter, widened for a correlation
                // that 24 blocks measure poorly, is the error; more false alarms (reported)
                if trajectories >= 5 {
                    assert!(r[3] < 0.05, "seed {SEED}, row {row}: stationary {r:?}");
                }
            }
        }
    }

    /// The issue-18 case: a ν = 0.70 state 2.6 σ from its long-run value, relaxing within the run
    /// (here τ = a tenth of the run), with the quick budget's K = 24 trajectories and blocks of
    /// lag-1 correlation 0.3: the halves alone catch it in less than half the states, the trend
    /// test in most; stationary series are rarely flagged. 400 seeded states each.
    #[test]
    fn the_issue_case_is_flagged_and_stationary_series_are_not() {
        const SEED: u64 = 18;
        let case = Spec {
            trajectories: 24,
            phi: 0.3,
            bias_se: 2.6,
            tau_run: 0.1,
        };
        let [halves, _, _, trend, _, _] = rates(&case, 400, SEED);
        assert!(
            trend > 0.8 && halves < 0.6 && trend > halves + 0.3,
            "seed {SEED}: flagged by the trend test {trend}, by the halves {halves}"
        );
        let stationary = Spec {
            bias_se: 0.0,
            ..case
        };
        let [halves, _, _, trend, either, _] = rates(&stationary, 400, SEED + 1);
        assert!(
            trend < 0.05 && halves < 0.03 && either < 0.06,
            "seed {}: stationary series flagged by the trend test {trend}, the halves {halves}",
            SEED + 1
        );
    }

    /// A task records B blocks of Z and Ψ₆; its file, written before the blocks, still reads.
    #[test]
    fn a_task_records_its_blocks_and_an_older_file_still_reads() {
        let task = Task {
            index: 0,
            n: 64,
            nu: 0.4,
            seed: 7,
            lattice: Lattice::Square,
            equilibrate_per_disk: 50.0,
            measure: crate::RunLength::enskog_times(60.0),
            record: false,
            start: None,
        };
        let r = run_task(
            &task,
            &PlanAnalysis::default(),
            None,
            None,
            &AtomicBool::new(false),
        )
        .unwrap()
        .unwrap();
        let (z, psi6) = (r.z_blocks.clone().unwrap(), r.psi6_blocks.clone().unwrap());
        assert_eq!(
            (z.len(), psi6.len()),
            (STATIONARITY_BLOCKS, STATIONARITY_BLOCKS)
        );
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let halves = r.z_halves.unwrap();
        let halves_mean = 0.5 * (halves.first.z + halves.second.z);
        assert!(
            (mean - halves_mean).abs() < 1e-9,
            "seed 7: {mean} {halves:?}"
        );
        let mut v = serde_json::to_value(&r).unwrap();
        let object = v.as_object_mut().unwrap();
        object.remove("z_blocks");
        object.remove("psi6_blocks");
        let old: TaskResult = serde_json::from_value(v).expect("an old task file reads");
        assert!(old.z_blocks.is_none() && old.psi6_blocks.is_none());
        assert_eq!(old.z_halves, r.z_halves);
    }
}
