//! Chance rejections and power of the convergence rule ([`crate::convergence`]), measured on
//! synthetic Helfand moments fed through the crate's own analysis path (VALIDATION.md, "Chance
//! rejections of the convergence rule").
//!
//! Each synthetic trajectory is a set of flux processes whose time integrals are pushed, grid
//! point by grid point, into the same multiple-tau correlators the replay fills (same widths,
//! sums, points per level, blocks and longest lag), in the same sum layout; the report
//! (`report::build`: the slope table with its jackknife replicates, `decide`) analyses each
//! trajectory, and [`combine`](crate::combine) combines K of them (the slope table over
//! trajectories, `decide` again), exactly as a sweep state is analysed. Only the collision
//! stream is replaced.
//!
//! The fluxes are Ornstein–Uhlenbeck processes with correlation time t_E and unit variance,
//! integrated exactly on the grid (the joint Gaussian update of the flux and its integral), so
//! ⟨ΔG²⟩(τ) = 2 t_E (τ − t_E (1 − e^(−τ/t_E))): linear past a few t_E, a true plateau of slope
//! 2. D's unfolded positions are the integrals of such velocities, one per disk and axis.
//! A rising slope adds either OU components with log-spaced correlation times τ_i (weights
//! c_i τ_i equal, so the slope rises by β · 2 per e-fold of lag, the 2D t⁻¹ tail), or a
//! constant drift v of each component, random per trajectory (the slope then rises linearly).

use crate::combine::combine;
use crate::convergence::{
    first_eligible, plateau_reach_te, Status, PLATEAU_FAMILY_ALPHA, PLATEAU_MIN_WINDOWS,
};
use crate::layout::{COMPONENTS, D_X, D_Y, SERIES, SUMS};
use crate::multitau::MultiTau;
use crate::options::{AnalysisOptions, Interval};
use crate::report::{build, Analysis, Finished, Lags};
use crate::stats::{fisher_upper, quantile, student_two_sided};
use crate::transport::Transport;
use crate::window::{box_relaxation_time, diffusion_max_lag, plateau_max_lag};
use helfand_engine::moments::PressureSummary;

/// As the replay's first block length.
const INITIAL_BLOCK: u64 = 64;

/// SplitMix64 with Box–Muller pairs.
pub(crate) struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng {
            state: seed ^ 0x5851_f42d_4c95_7f2d,
            spare: None,
        }
    }
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn gauss(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let phi = 2.0 * std::f64::consts::PI * v;
        self.spare = Some(r * phi.sin());
        r * phi.cos()
    }
}

/// 2x − 3 + 4e^(−x) − e^(−2x), by its series where the closed form cancels.
fn integrated_ou_variance_factor(x: f64) -> f64 {
    if x < 1e-2 {
        x * x * x * (2.0 / 3.0 - 0.5 * x + 7.0 / 30.0 * x * x)
    } else {
        2.0 * x - 3.0 + 4.0 * (-x).exp() - (-2.0 * x).exp()
    }
}

/// The exact grid update of an OU flux X (correlation time τ, stationary variance c) and its
/// integral I over a step h: X' = e^(−h/τ) X + ξ₁, I' = I + τ(1 − e^(−h/τ)) X + ξ₂, with
/// var ξ₁ = c(1 − e^(−2h/τ)), var ξ₂ = c τ² (2h/τ − 3 + 4e^(−h/τ) − e^(−2h/τ)),
/// cov = c τ (1 − e^(−h/τ))².
#[derive(Clone, Copy)]
struct OuStep {
    decay: f64,
    gain: f64,
    s1: f64,
    a21: f64,
    a22: f64,
    stationary_sd: f64,
}

impl OuStep {
    fn new(tau: f64, c: f64, h: f64) -> Self {
        let x = h / tau;
        let e = (-x).exp();
        let v1 = c * (1.0 - e * e);
        let v2 = c * tau * tau * integrated_ou_variance_factor(x);
        let cov = c * tau * (1.0 - e) * (1.0 - e);
        let s1 = v1.sqrt();
        let a21 = if s1 > 0.0 { cov / s1 } else { 0.0 };
        let a22 = (v2 - a21 * a21).max(0.0).sqrt();
        OuStep {
            decay: e,
            gain: tau * (1.0 - e),
            s1,
            a21,
            a22,
            stationary_sd: c.sqrt(),
        }
    }
    /// Advances (x, i) by one step.
    #[inline]
    fn step(&self, x: &mut f64, i: &mut f64, rng: &mut Rng) {
        let (z1, z2) = (rng.gauss(), rng.gauss());
        *i += self.gain * *x + self.a21 * z1 + self.a22 * z2;
        *x = self.decay * *x + self.s1 * z1;
    }
}

/// The true local slope's shape: flat at 2 (per component), or rising.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Shape {
    /// A true plateau.
    Flat,
    /// s(t) ≈ 2 (1 + β ln t) past the first tail time (the 2D tail), β per e-fold.
    LogRise { beta: f64 },
    /// s(t) = 2 (1 + r t / B_max): the slope rises by a fraction r up to the longest usable lag.
    Linear { rise: f64 },
}

/// The processes of one flux component (or one disk axis) on a grid of step h.
struct Flux {
    steps: Vec<OuStep>,
    drift_sd: f64,
}

impl Flux {
    fn new(shape: Shape, h: f64, run_te: f64, b_max_te: f64) -> Self {
        let mut steps = vec![OuStep::new(1.0, 1.0, h)];
        let mut drift_sd = 0.0;
        match shape {
            Shape::Flat => {}
            Shape::LogRise { beta } => {
                // τ_i = 2, 4, … t_E up to 4 × the run; c_i τ_i = β Δ (Δ = ln 2) adds
                // 2 β Δ to the slope as the lag passes each τ_i: 2 β per e-fold
                let delta = std::f64::consts::LN_2;
                let mut tau = 2.0;
                while tau <= 4.0 * run_te {
                    steps.push(OuStep::new(tau, beta * delta / tau, h));
                    tau *= 2.0;
                }
            }
            Shape::Linear { rise } => {
                // ⟨ΔG²⟩ gains σ_v² τ²: slope + 2σ_v² τ = 2 r τ / B_max
                drift_sd = (rise / b_max_te).sqrt();
            }
        }
        Flux { steps, drift_sd }
    }

    /// The expected ⟨ΔG²⟩(τ) of this flux's integral.
    fn expected_msd(&self, tau_lag: f64) -> f64 {
        let mut m = self.drift_sd * self.drift_sd * tau_lag * tau_lag;
        for s in &self.steps {
            let c = s.stationary_sd * s.stationary_sd;
            let t = s.gain / (1.0 - s.decay); // τ, recovered
            let x = tau_lag / t;
            m += 2.0 * c * t * t * (x - 1.0 + (-x).exp());
        }
        m
    }

    /// A trajectory of the integral at n + 1 grid points (from 0), into `out` with stride
    /// `stride` at offset `at`, added to what is there.
    fn sample_into(
        &self,
        n: usize,
        h: f64,
        rng: &mut Rng,
        out: &mut [f64],
        stride: usize,
        at: usize,
    ) {
        if self.drift_sd > 0.0 {
            let v = self.drift_sd * rng.gauss();
            for m in 0..=n {
                out[m * stride + at] += v * h * m as f64;
            }
        }
        for s in &self.steps {
            let mut x = s.stationary_sd * rng.gauss();
            let mut i = 0.0;
            for m in 0..=n {
                out[m * stride + at] += i;
                s.step(&mut x, &mut i, rng);
            }
        }
    }
}

/// One synthetic configuration of a sweep state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Case {
    /// Trajectories per state.
    pub k: usize,
    /// τ_box in t_E (its cut-off 3 τ_box sets the eligible windows).
    pub tau_box_te: f64,
    /// Run length per trajectory, t_E.
    pub run_te: f64,
    /// The Helfand grid interval, t_E.
    pub dt_te: f64,
    /// Disks (D's walks: 2 per disk).
    pub disks: usize,
    pub shape: Shape,
}

impl Case {
    /// The run length that gives `eligible` candidate windows past the box cut-off
    /// (`eligible` = 3: the sweep's `auto` run length, 10 × [`plateau_reach_te`]).
    pub fn reaching(k: usize, tau_box_te: f64, eligible: usize, dt_te: f64, shape: Shape) -> Case {
        let reach = plateau_reach_te(tau_box_te);
        let run_te = 10.0
            * reach
            * crate::convergence::PLATEAU_STEP.powi((eligible - PLATEAU_MIN_WINDOWS) as i32);
        Case {
            k,
            tau_box_te,
            run_te,
            dt_te,
            disks: 16,
            shape,
        }
    }

    /// A run that does not reach the box cut-off, with `windows` candidate windows from 5 t_E.
    pub fn short(k: usize, windows: usize, dt_te: f64, shape: Shape) -> Case {
        let run_te = 10.0
            * plateau_reach_te(0.0)
            * crate::convergence::PLATEAU_STEP.powi((windows - PLATEAU_MIN_WINDOWS) as i32);
        Case {
            k,
            tau_box_te: 1e6,
            run_te,
            dt_te,
            disks: 16,
            shape,
        }
    }

    /// The longest usable lag (a tenth of the run).
    pub fn b_max_te(&self) -> f64 {
        0.1 * self.run_te
    }

    /// The options: the sweep's (Δt, no scan), with the longest lag raised to a tenth of the run
    /// when that exceeds the default (as `--max-lag` would), so that a longer run has more
    /// windows.
    pub fn options(&self) -> AnalysisOptions {
        let o = AnalysisOptions {
            dt: Interval::EnskogTimes(self.dt_te),
            ..AnalysisOptions::default()
        };
        AnalysisOptions {
            max_lag_te: o.max_lag_te.max(self.b_max_te() * (1.0 + 1e-9)),
            ..o
        }
    }

    /// The true local slope over [a, 4a] of one component, per unit prefactor (2 on a plateau).
    pub fn true_slope(&self, window_te: [f64; 2]) -> f64 {
        let f = Flux::new(self.shape, self.dt_te, self.run_te, self.b_max_te());
        (f.expected_msd(window_te[1]) - f.expected_msd(window_te[0]))
            / (window_te[1] - window_te[0])
    }

    /// One trajectory's analysis, through `report::build`.
    pub fn trajectory(&self, seed: u64) -> Analysis {
        let mut rng = Rng::new(seed);
        let o = self.options();
        let nu = 0.3;
        // the box whose relaxation time is τ_box: τ_box ∝ L²
        let tau1 = box_relaxation_time(nu, [1.0, 1.0]);
        let l = (self.tau_box_te / tau1).sqrt();
        let tau_box = box_relaxation_time(nu, [l, l]);
        let h = self.dt_te;
        let n_grid = (self.run_te / h - 1e-6).ceil() as usize;
        let b_max = self.b_max_te();
        // Helfand moments: the kinetic exact series of each component (the others stay 0)
        let flux = Flux::new(self.shape, h, self.run_te, b_max);
        let width = COMPONENTS * SERIES;
        let mut series = vec![0.0; (n_grid + 1) * width];
        for c in 0..COMPONENTS {
            flux.sample_into(n_grid, h, &mut rng, &mut series, width, SERIES * c);
        }
        let max_lag = plateau_max_lag(o.max_lag_te, tau_box);
        let mut corr = MultiTau::new(
            width,
            COMPONENTS * SUMS,
            o.points_per_level,
            (max_lag / h).ceil() as u64,
            o.blocks,
            INITIAL_BLOCK,
        );
        for m in 0..=n_grid {
            // the replay's exact-mode accumulation itself
            corr.push(
                &series[m * width..(m + 1) * width],
                crate::replay::accumulate_exact,
            );
        }
        // D: unfolded positions on D's grid
        let dh = o.effective_diffusion_dt_te();
        let nd = (self.run_te / dh - 1e-6).ceil() as usize;
        let dflux = Flux::new(self.shape, dh, self.run_te, b_max);
        let dwidth = 2 * self.disks;
        let mut pos = vec![0.0; (nd + 1) * dwidth];
        for w in 0..dwidth {
            dflux.sample_into(nd, dh, &mut rng, &mut pos, dwidth, w);
        }
        let dmax = diffusion_max_lag(o.max_lag_te, tau_box);
        let mut dcorr = MultiTau::new(
            dwidth,
            2,
            o.diffusion_points_per_level,
            (dmax / dh).ceil() as u64,
            o.blocks,
            INITIAL_BLOCK,
        );
        for m in 0..=nd {
            dcorr.push(&pos[m * dwidth..(m + 1) * dwidth], |a, b, s| {
                let (mut sx, mut sy) = (0.0, 0.0);
                for (p, q) in a.chunks_exact(2).zip(b.chunks_exact(2)) {
                    sx += (p[0] - q[0]) * (p[0] - q[0]);
                    sy += (p[1] - q[1]) * (p[1] - q[1]);
                }
                s[D_X] += sx;
                s[D_Y] += sy;
            });
        }
        let finished = Finished {
            n: self.disks,
            box_size: [l, l],
            volume: l * l,
            nu,
            temperature: 1.0,
            t_e: 1.0,
            start: 0.0,
            end: n_grid as f64 * h,
            collisions: 0,
            momentum: [0.0, 0.0],
            grids: vec![Lags { dt: h, corr }],
            diffusion: Lags {
                dt: dh,
                corr: dcorr,
            },
            pressure: PressureSummary {
                duration: self.run_te,
                collisions: 0,
                collision_rate_per_disk: 0.0,
                tensor: [0.0; 3],
                tensor_kinetic: [0.0; 3],
                tensor_collisional: [0.0; 3],
                z_virial: 1.0,
                z_virial_stderr: None,
                z_from_collision_rate: 1.0,
                z_from_collision_rate_stderr: None,
                z_difference_stderr: None,
            },
            green_kubo: None,
        };
        build(&finished, &o).expect("a synthetic trajectory analyses")
    }

    /// K trajectories (seeds `seed · 1000 + i`) and their combination.
    pub fn state(&self, seed: u64) -> (Vec<Analysis>, Analysis) {
        let runs: Vec<Analysis> = (0..self.k as u64)
            .map(|i| self.trajectory(seed.wrapping_mul(1000).wrapping_add(i)))
            .collect();
        let combined = combine(&runs).expect("synthetic trajectories combine");
        (runs, combined)
    }
}

/// The slope of a coefficient per unit of its prefactor, as the synthetic moments are built
/// (each Helfand coefficient averages its components' ⟨ΔG²⟩; D sums x and y per disk).
pub(crate) fn per_component(t: Transport, volume: f64) -> f64 {
    match t {
        Transport::Diffusion => 2.0 * t.prefactor(volume, 1.0),
        _ => t.prefactor(volume, 1.0),
    }
}

// ---------------------------------------------------------------------------------------------
// the rule's test and the alternatives measured beside it

/// An acceptance test of a plateau start k against its m later windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Test {
    /// The rule as it is (`convergence.rs`, step 3): max_j |t_j| below Student's t_(K−1)
    /// quantile at a family-wise PLATEAU_FAMILY_ALPHA (Bonferroni over m).
    Current,
    /// The rule before 2026-12-20: every |z_j| ≤ 2 (normal standard errors of the differences).
    TwoSigmaEach,
    /// max_j |t_j| below Student's t_(K−1) quantile at a family-wise level α (Bonferroni over m).
    BonferroniT { alpha: f64 },
    /// Hotelling's T² of the m differences (their covariance over trajectories) at level α.
    Hotelling { alpha: f64 },
}

impl Test {
    pub fn name(self) -> String {
        match self {
            Test::Current => format!("the rule (max |t| Bonferroni, FWER {PLATEAU_FAMILY_ALPHA})"),
            Test::TwoSigmaEach => "the old rule (|z| <= 2 each)".into(),
            Test::BonferroniT { alpha } => format!("max |t| Bonferroni, FWER {alpha}"),
            Test::Hotelling { alpha } => format!("Hotelling T^2, {alpha}"),
        }
    }

    /// Whether the start `k` passes, from the per-trajectory slopes `s[i][j]` (trajectory i,
    /// window j).
    fn passes(self, s: &[Vec<f64>], k: usize) -> bool {
        let kk = s.len();
        let n = s[0].len();
        let m = n - 1 - k;
        let kf = kk as f64;
        // differences per trajectory, their means and covariance of the mean
        let d: Vec<Vec<f64>> = s
            .iter()
            .map(|r| (k + 1..n).map(|j| r[j] - r[k]).collect())
            .collect();
        let mean: Vec<f64> = (0..m)
            .map(|j| d.iter().map(|r| r[j]).sum::<f64>() / kf)
            .collect();
        let cov = |a: usize, b: usize| {
            d.iter()
                .map(|r| (r[a] - mean[a]) * (r[b] - mean[b]))
                .sum::<f64>()
                / (kf - 1.0)
                / kf
        };
        match self {
            Test::Current => Test::BonferroniT {
                alpha: PLATEAU_FAMILY_ALPHA,
            }
            .passes(s, k),
            Test::TwoSigmaEach => (0..m).all(|j| mean[j].abs() <= 2.0 * cov(j, j).sqrt()),
            Test::BonferroniT { alpha } => {
                let crit = quantile(alpha / m as f64, |t| student_two_sided(t, kf - 1.0));
                (0..m).all(|j| mean[j].abs() <= crit * cov(j, j).sqrt())
            }
            Test::Hotelling { alpha } => {
                if kk <= m {
                    return false;
                }
                let c = nalgebra::DMatrix::from_fn(m, m, cov);
                let v = nalgebra::DVector::from_vec(mean);
                let Some(inv) = c.try_inverse() else {
                    return false;
                };
                // T² = d̄ᵀ (S/K)⁻¹ d̄ ; (K − m)/(m (K − 1)) T² ~ F(m, K − m)
                let t2 = (v.transpose() * inv * &v)[(0, 0)];
                let f = (kf - m as f64) / (m as f64 * (kf - 1.0)) * t2;
                fisher_upper(f, m as f64, kf - m as f64) > alpha
            }
        }
    }
}

/// What a test decides for one coefficient of one synthetic state: the accepted window index
/// (None: no plateau) and the combined value there.
pub(crate) fn decide_with(
    test: Test,
    runs: &[Analysis],
    combined: &Analysis,
    t: Transport,
) -> Option<(usize, f64)> {
    let conv = &combined.coefficient(t).convergence;
    let n = conv.windows.len();
    if n < PLATEAU_MIN_WINDOWS {
        return None;
    }
    let s: Vec<Vec<f64>> = runs
        .iter()
        .map(|a| {
            a.coefficient(t).convergence.windows[..n]
                .iter()
                .map(|w| w.value)
                .collect()
        })
        .collect();
    let windows: Vec<[f64; 2]> = conv.windows.iter().map(|w| w.window_te).collect();
    let first = first_eligible(&windows, conv.box_cutoff_te);
    let k_min = if n - first >= PLATEAU_MIN_WINDOWS {
        first
    } else {
        0
    };
    (k_min..=n - PLATEAU_MIN_WINDOWS)
        .find(|&k| test.passes(&s, k))
        .map(|k| (k, conv.windows[k].value))
}

/// Whether the combined rule found a plateau.
pub(crate) fn has_plateau(combined: &Analysis, t: Transport) -> bool {
    combined.coefficient(t).status == Status::Plateau
}

/// P(X ≥ x) for a sum of independent Bernoulli(p_i).
pub(crate) fn poisson_binomial_tail(ps: &[f64], x: usize) -> f64 {
    let mut dist = vec![1.0];
    for &p in ps {
        let mut next = vec![0.0; dist.len() + 1];
        for (k, &q) in dist.iter().enumerate() {
            next[k] += q * (1.0 - p);
            next[k + 1] += q * p;
        }
        dist = next;
    }
    dist.iter().skip(x).sum()
}

/// The binomial 99.9 % interval of a count out of n at rate p (normal approximation with a
/// continuity correction, widened to at least ±1).
pub(crate) fn binomial_interval_999(p: f64, n: usize) -> (f64, f64) {
    let nf = n as f64;
    let half = 3.29 * (p * (1.0 - p) * nf).sqrt() + 0.5;
    ((p * nf - half.max(1.0)).max(0.0), p * nf + half.max(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_poisson_binomial_tail_matches_a_count() {
        let tail = poisson_binomial_tail(&[0.5; 4], 2);
        assert!((tail - 11.0 / 16.0).abs() < 1e-15);
    }

    /// The synthetic OU integral has the variance it is built with: ⟨ΔG²⟩(τ) over many
    /// independent samples matches 2 (τ − 1 + e^(−τ)) at τ = 0.5, 3 and 20 t_E, within 4σ.
    #[test]
    fn the_synthetic_flux_integral_has_its_expected_msd() {
        let seed = 11;
        let h = 0.5;
        let f = Flux::new(Shape::Flat, h, 100.0, 10.0);
        let mut rng = Rng::new(seed);
        let samples = 4000;
        for (lag_steps, tau) in [(1usize, 0.5), (6, 3.0), (40, 20.0)] {
            let mut acc = Vec::with_capacity(samples);
            for _ in 0..samples {
                let mut out = vec![0.0; lag_steps + 1];
                f.sample_into(lag_steps, h, &mut rng, &mut out, 1, 0);
                acc.push(out[lag_steps] * out[lag_steps]);
            }
            let mean = acc.iter().sum::<f64>() / samples as f64;
            let expected = f.expected_msd(tau);
            let sd = (2.0f64).sqrt() * expected / (samples as f64).sqrt();
            assert!(
                (mean - expected).abs() < 4.0 * sd,
                "seed {seed}, lag {tau}: {mean} vs {expected} ± {sd}"
            );
        }
    }
}

#[cfg(test)]
mod measure {
    use super::*;

    /// Counts over replicas of one case, per coefficient.
    #[derive(Debug, Default, Clone)]
    pub(crate) struct Tally {
        pub replicas: usize,
        /// `no_plateau` under the rule (the combined analysis' status).
        pub no_plateau: usize,
        /// per alternative test: no plateau count, and the relative bias of the values found
        /// (against the true slope over the chosen window, and over the last window).
        pub alt_no_plateau: Vec<usize>,
        pub bias_window: Vec<Vec<f64>>,
        pub bias_last: Vec<Vec<f64>>,
        /// the rule's values: bias against the chosen window's and the last window's true slope
        pub rule_bias_window: Vec<f64>,
        pub rule_bias_last: Vec<f64>,
        /// replicas where `Test::Current` disagreed with the rule (must be 0)
        pub mismatches: usize,
        /// the relative standard error of the first eligible window's slope
        pub rel_se: Vec<f64>,
        pub eligible: usize,
        pub windows: usize,
    }

    pub(crate) fn run(
        case: &Case,
        replicas: usize,
        seed0: u64,
        tests: &[Test],
    ) -> Vec<(Transport, Tally)> {
        let mut out: Vec<(Transport, Tally)> = Transport::ALL
            .iter()
            .map(|&t| {
                (
                    t,
                    Tally {
                        alt_no_plateau: vec![0; tests.len()],
                        bias_window: vec![Vec::new(); tests.len()],
                        bias_last: vec![Vec::new(); tests.len()],
                        ..Tally::default()
                    },
                )
            })
            .collect();
        for r in 0..replicas as u64 {
            let seed = seed0 + r;
            let (runs, combined) = case.state(seed);
            let volume = combined.box_size[0] * combined.box_size[1];
            for (t, tally) in out.iter_mut() {
                let t = *t;
                let conv = &combined.coefficient(t).convergence;
                let windows: Vec<[f64; 2]> = conv.windows.iter().map(|w| w.window_te).collect();
                tally.windows = windows.len();
                tally.eligible = windows.len() - first_eligible(&windows, conv.box_cutoff_te);
                tally.replicas += 1;
                let unit = per_component(t, volume);
                let last = *windows.last().expect("windows");
                let truth_last = unit * case.true_slope(last);
                let rule = has_plateau(&combined, t);
                let first = windows.len() - tally.eligible;
                if let Some(se) = conv.windows.get(first).and_then(|w| w.stderr) {
                    tally
                        .rel_se
                        .push(se / (unit * case.true_slope(windows[first])));
                }
                if rule {
                    let c = combined.coefficient(t);
                    tally
                        .rule_bias_window
                        .push(c.value / (unit * case.true_slope(c.fit_window_te)) - 1.0);
                    tally.rule_bias_last.push(c.value / truth_last - 1.0);
                } else {
                    tally.no_plateau += 1;
                }
                for (i, &test) in tests.iter().enumerate() {
                    match decide_with(test, &runs, &combined, t) {
                        None => tally.alt_no_plateau[i] += 1,
                        Some((k, v)) => {
                            tally.bias_window[i]
                                .push(v / (unit * case.true_slope(windows[k])) - 1.0);
                            tally.bias_last[i].push(v / truth_last - 1.0);
                        }
                    }
                    if test == Test::Current
                        && decide_with(test, &runs, &combined, t).is_some() != rule
                    {
                        tally.mismatches += 1;
                    }
                }
            }
        }
        out
    }

    /// One case's lines of the validation run's output.
    fn report(
        name: &str,
        case: &Case,
        reps: usize,
        seed0: u64,
        r: &[(Transport, Tally)],
    ) -> String {
        let mut s = format!(
            "\n## {name}: {reps} replicas, seeds {seed0}.., run {:.0} t_E, dt {} t_E, tau_box {} t_E, B_max {:.1} t_E, windows {} ({} eligible)\n",
            case.run_te,
            case.dt_te,
            case.tau_box_te,
            case.b_max_te(),
            r[0].1.windows,
            r[0].1.eligible
        );
        for (t, tally) in r {
            let (p, e) = rate(tally.no_plateau, tally.replicas);
            let (bw, bws) = mean_sd(&tally.rule_bias_window);
            let (bl, bls) = mean_sd(&tally.rule_bias_last);
            s += &format!(
                "{:<8} rel. stderr {:.4}; rule no_plateau {:.3} ± {:.3}; value/true-1 over its window {:+.4} (sd {:.4}), vs last window {:+.4} (sd {:.4}); mismatches {}",
                t.label(),
                mean_sd(&tally.rel_se).0,
                p,
                e,
                bw,
                bws,
                bl,
                bls,
                tally.mismatches
            );
            for (j, test) in TESTS.iter().enumerate().skip(1) {
                let (p, e) = rate(tally.alt_no_plateau[j], tally.replicas);
                let (bl, _) = mean_sd(&tally.bias_last[j]);
                s += &format!(
                    " | {}: {:.3} ± {:.3} (vs last {:+.4})",
                    test.name(),
                    p,
                    e,
                    bl
                );
            }
            s.push('\n');
        }
        s
    }

    pub(crate) fn rate(count: usize, n: usize) -> (f64, f64) {
        let p = count as f64 / n as f64;
        (p, (p * (1.0 - p) / n as f64).sqrt())
    }

    pub(crate) fn mean_sd(v: &[f64]) -> (f64, f64) {
        if v.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
        (m, var.sqrt())
    }

    const TESTS: [Test; 5] = [
        Test::Current,
        Test::TwoSigmaEach,
        Test::BonferroniT { alpha: 0.01 },
        Test::Hotelling { alpha: 0.05 },
        Test::Hotelling { alpha: 0.01 },
    ];

    /// The validation run: every case, `replicas` seeded states each (two threads), printed.
    /// `cargo test --release -p helfand-analysis --lib chance_rejections_of_the_convergence_rule
    /// -- --ignored --nocapture` (≈ 40 min on 2 cores); results in VALIDATION.md.
    #[test]
    #[ignore]
    fn chance_rejections_of_the_convergence_rule() {
        let replicas: usize = std::env::var("HELFAND_CHANCE_REPLICAS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1000);
        let dt = 0.4;
        let flat = Shape::Flat;
        let mut cases: Vec<(String, Case, usize)> = vec![
            (
                "reach, 3 eligible, K=24".into(),
                Case::reaching(24, 3.0, 3, dt, flat),
                replicas,
            ),
            (
                "reach, 3 eligible, K=10".into(),
                Case::reaching(10, 3.0, 3, dt, flat),
                replicas,
            ),
            (
                "reach, 3 eligible, K=20".into(),
                Case::reaching(20, 3.0, 3, dt, flat),
                replicas,
            ),
            (
                "reach, 4 eligible, K=24".into(),
                Case::reaching(24, 3.0, 4, dt, flat),
                replicas,
            ),
            (
                "reach, 5 eligible, K=24".into(),
                Case::reaching(24, 3.0, 5, dt, flat),
                replicas,
            ),
            (
                "reach, 6 eligible, K=24".into(),
                Case::reaching(24, 3.0, 6, dt, flat),
                replicas,
            ),
            (
                "short, 3 windows, K=24".into(),
                Case::short(24, 3, dt, flat),
                replicas,
            ),
            (
                "short, 4 windows, K=24".into(),
                Case::short(24, 4, dt, flat),
                replicas,
            ),
            (
                "short, 6 windows, K=24".into(),
                Case::short(24, 6, dt, flat),
                replicas,
            ),
            (
                "scale: reach, 3 eligible from 80 t_E, dt 1.6, K=24".into(),
                Case::reaching(24, 24.0, 3, 1.6, flat),
                replicas / 3,
            ),
        ];
        for beta in [0.01, 0.02, 0.05] {
            cases.push((
                format!("ln rise beta={beta}, reach, 3 eligible, K=24"),
                Case::reaching(24, 3.0, 3, dt, Shape::LogRise { beta }),
                replicas / 2,
            ));
        }
        for rise in [0.1, 0.3] {
            cases.push((
                format!("linear rise {rise} to B_max, reach, 3 eligible, K=24"),
                Case::reaching(24, 3.0, 3, dt, Shape::Linear { rise }),
                replicas / 2,
            ));
        }
        // the sweep's cases and the power first, the rest after (a long run is read as it goes)
        let order = [0, 1, 2, 10, 11, 12, 13, 14, 3, 6, 4, 7, 5, 8, 9];
        let cases: Vec<(String, Case, usize)> = order.iter().map(|&i| cases[i].clone()).collect();
        let next = std::sync::atomic::AtomicUsize::new(0);
        let results = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|sc| {
            for _ in 0..2 {
                sc.spawn(|| loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some((name, case, reps)) = cases.get(i) else {
                        break;
                    };
                    let seed0 = 1_000_000 * (i as u64 + 1);
                    let r = run(case, *reps, seed0, &TESTS);
                    // printed as each case ends (a long run can be read before it finishes)
                    let text = report(name, case, *reps, seed0, &r);
                    {
                        use std::io::Write;
                        let mut out = std::io::stdout().lock();
                        let _ = writeln!(out, "{text}");
                        let _ = out.flush();
                    }
                    results.lock().unwrap().push((i, r));
                });
            }
        });
        let results = results.into_inner().unwrap();
        let mut rate_at: std::collections::HashMap<(usize, Transport), f64> = Default::default();
        for (i, r) in &results {
            for (t, tally) in r {
                assert_eq!(
                    tally.mismatches, 0,
                    "{} {t}: Test::Current disagrees with the rule",
                    cases[*i].0
                );
                if *i <= 2 {
                    rate_at.insert(
                        (cases[*i].1.k, *t),
                        rate(tally.no_plateau, tally.replicas).0,
                    );
                }
            }
        }
        // the quick reproduction's counts against these rates
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../reproduction/quick/summary.json"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).expect("summary.json")).unwrap();
        println!("\n## the quick reproduction (fluid states, nu <= 0.65) under the null");
        for t in Transport::ALL {
            let mut ps = Vec::new();
            let mut seen = 0;
            for st in summary["states"].as_array().unwrap() {
                let a = &st["analysis"];
                if a["nu"].as_f64().unwrap() > 0.65 + 1e-9 {
                    continue;
                }
                let k = a["trajectories"].as_u64().unwrap() as usize;
                ps.push(rate_at[&(k, t)]);
                if a[t.key()]["status"] == "no_plateau" {
                    seen += 1;
                }
            }
            let expected: f64 = ps.iter().sum();
            println!(
                "{:<8} {seen} of {} no_plateau; expected {expected:.2} by chance; P(X >= {seen}) = {:.3e}, P(X <= {seen}) = {:.3e}",
                t.label(),
                ps.len(),
                poisson_binomial_tail(&ps, seen),
                1.0 - poisson_binomial_tail(&ps, seen + 1)
            );
        }
    }
}

/// The fast check of the measured chance rate and of the power (not ignored): it can fail.
#[cfg(test)]
mod fast {
    use super::measure::run;
    use super::*;

    /// The chance-rejection rate of the rule at the sweep's configuration (3 eligible windows,
    /// K = 10, 1000 replicas of the ignored `chance_rejections_of_the_convergence_rule`, seeds
    /// 2 000 000…), per coefficient in the order of [`Transport::ALL`] (VALIDATION.md, "Chance
    /// rejections of the convergence rule").
    const MEASURED_K10: [f64; 4] = [0.036, 0.045, 0.029, 0.031];

    /// 200 other seeded replicas of the same configuration: each coefficient's no-plateau count
    /// lies within the binomial 99.9 % interval of the measured rate; and D's slope that keeps
    /// rising linearly (doubling up to the longest lag) is rejected in ≥ 90 % of 100 replicas.
    /// (η's and λ's power against the same rise is far lower, as the trajectories' drifts spread
    /// their slopes; ζ's mean subtraction removes a drift's rise exactly: both are measured by
    /// the ignored run, not asserted here.)
    #[test]
    fn the_rules_chance_rejections_match_the_measured_rate_and_a_linear_rise_is_rejected() {
        let seed0 = 77_000_000;
        let case = Case::reaching(10, 3.0, 3, 0.4, Shape::Flat);
        let n = 200;
        for (k, (t, tally)) in run(&case, n, seed0, &[]).iter().enumerate() {
            assert_eq!(tally.eligible, 3);
            let (lo, hi) = binomial_interval_999(MEASURED_K10[k], n);
            let c = tally.no_plateau as f64;
            assert!(
                c >= lo && c <= hi,
                "seeds {seed0}..: {t} no plateau {c} of {n}, expected {lo:.1}..{hi:.1}"
            );
        }
        let seed0 = 78_000_000;
        let case = Case::reaching(10, 3.0, 3, 0.4, Shape::Linear { rise: 1.0 });
        let n = 100;
        for (t, tally) in run(&case, n, seed0, &[]) {
            if t != Transport::Diffusion {
                continue;
            }
            assert!(
                tally.no_plateau * 10 >= 9 * n,
                "seeds {seed0}..: {t}: a linear rise passed as a plateau in {} of {n}",
                n - tally.no_plateau
            );
        }
    }
}
