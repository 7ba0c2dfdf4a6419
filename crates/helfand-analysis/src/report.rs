//! From accumulated mean-square increments to transport coefficients: curves, slope fits,
//! jackknife errors, Enskog ratios, and the serializable result types.

use crate::convergence::{
    self, candidate_windows, decide, nullable, AutomaticChoice, Convergence, Decision, SlopeTable,
    Spread, Status, PLATEAU_BOX_TIMES, SOLID_LAG_RATIO, SOLID_MSD_GROWTH,
};
use crate::error::AnalysisError;
use crate::layout::{SUMS, S_C, S_C_C, S_KE, S_KE_C, S_KE_KE, S_KS, S_KS_C, S_KS_KS};
use crate::multitau::{mean_subtraction_factor, MultiTau};
use crate::notes;
use crate::options::{AnalysisOptions, KineticMode};
use crate::transport::{ByTransport, Components, Source, Transport};
use crate::window::{
    box_relaxation_time, diffusion_max_lag, diffusion_plateau_window, plateau_max_lag,
    AUTO_FIT_RUN_FRACTION,
};
use helfand_engine::moments::PressureSummary;
use helfand_engine::theory::Enskog;
use serde::{Deserialize, Serialize};

/// The mean-square increments of one sampling grid: its interval (absolute time) and its
/// multiple-tau sums.
#[derive(Debug, Clone)]
pub(crate) struct Lags {
    pub dt: f64,
    pub corr: MultiTau,
}

/// Everything a finished replay hands to the report: the report's whole input, so the report
/// depends on the accumulators' layout, never on the replay.
#[derive(Debug, Clone)]
pub(crate) struct Finished {
    pub n: usize,
    pub box_size: [f64; 2],
    pub volume: f64,
    pub nu: f64,
    pub temperature: f64,
    pub t_e: f64,
    pub start: f64,
    pub end: f64,
    pub collisions: u64,
    pub momentum: [f64; 2],
    /// The Helfand-moment grids, the headline Δt first, then the dt scan's.
    pub grids: Vec<Lags>,
    /// D's grid of unfolded positions.
    pub diffusion: Lags,
    pub pressure: PressureSummary,
    /// The Green–Kubo bins, when asked for.
    pub green_kubo: Option<crate::replay::GkGrids>,
}

/// The slope of a coefficient's curve over the two halves of its fit window [A, B], split at the
/// geometric midpoint √(AB) (the lags are log-spaced), and the standard error of their
/// difference (jackknife within a recording, spread over trajectories when combined). A linear
/// regime has equal halves; a difference of several standard errors means the slope still drifts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlopeHalves {
    /// The split point √(AB), in t_E.
    #[serde(rename = "split")]
    pub split_te: f64,
    /// The slope (coefficient units) over the first half [A, √(AB)].
    pub first: f64,
    /// The slope over the second half [√(AB), B].
    pub second: f64,
    /// Standard error of second − first.
    pub difference_stderr: Option<f64>,
}

/// One transport coefficient, split into parts (value = kinetic + collisional + cross).
///
/// `status` says what the convergence rule ([`convergence`](crate::convergence)) found. Without
/// a value (`no_plateau`, `solid`) every value field is NaN, written `null` in the JSON (so no
/// downstream reader can take it for a number), and the error bars are `None`;
/// [`Coefficient::measured`] gives the value only when there is one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coefficient {
    /// `plateau`, `no_plateau`, `solid` (D only), `fixed_window` (the user's), or `not_checked`
    /// (read from a file written before the rule).
    #[serde(default)]
    pub status: Status,
    /// The coefficient (reduced units): the slope of ⟨ΔG²⟩ over the fit window times the prefactor;
    /// NaN without a value.
    #[serde(with = "nullable")]
    pub value: f64,
    /// Jackknife over time blocks (one recording) or standard error over trajectories, with the
    /// window systematic added in quadrature (automatic windows).
    pub stderr: Option<f64>,
    /// Kinetic–kinetic part.
    #[serde(with = "nullable")]
    pub kinetic: f64,
    /// Collisional–collisional part.
    #[serde(with = "nullable")]
    pub collisional: f64,
    /// Cross part, 2⟨ΔG_K ΔG_C⟩.
    #[serde(with = "nullable")]
    pub cross: f64,
    /// Standard error of the kinetic part.
    pub kinetic_stderr: Option<f64>,
    /// Standard error of the collisional part.
    pub collisional_stderr: Option<f64>,
    /// Standard error of the cross part.
    pub cross_stderr: Option<f64>,
    /// Enskog value with Henderson's g₂ (at the measured temperature).
    pub enskog: f64,
    /// value / enskog.
    #[serde(with = "nullable")]
    pub ratio_enskog: f64,
    /// stderr / enskog.
    pub ratio_enskog_stderr: Option<f64>,
    /// Enskog value with Luding's g₂ᴸ.
    pub enskog_luding: f64,
    /// value / enskog_luding.
    #[serde(with = "nullable")]
    pub ratio_enskog_luding: f64,
    /// Fit window [A, B] in t_E (`[null, null]` without a value).
    #[serde(rename = "fit_window", with = "nullable_pair")]
    pub fit_window_te: [f64; 2],
    /// Lags inside the window.
    pub fit_lags: usize,
    /// The rule's candidate windows, choices and notes.
    #[serde(default)]
    pub convergence: Convergence,
}

impl Coefficient {
    /// The value, when the status carries one (`plateau`, `fixed_window`, `not_checked`).
    pub fn measured(&self) -> Option<f64> {
        (self.status.has_value() && self.value.is_finite()).then_some(self.value)
    }
}

/// [f64; 2] written as `[null, null]` when not finite, read back as NaN.
mod nullable_pair {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(x: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
        x.map(|v| v.is_finite().then_some(v)).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        Ok(<[Option<f64>; 2]>::deserialize(d)?.map(|v| v.unwrap_or(f64::NAN)))
    }
}

/// Pressure from the virial, and the collision-rate check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pressure {
    /// Z = P/(n k_BT), kinetic + collisional virial, as the engine's online measurement.
    pub z: f64,
    /// Blocking (Flyvbjerg–Petersen) over blocks of one t_E, or over trajectories.
    pub z_stderr: Option<f64>,
    /// Enskog's Z = 1 + 2ν g₂ with Henderson's g₂.
    pub z_enskog: f64,
    /// z / z_enskog.
    pub ratio_enskog: f64,
    /// Enskog's Z with Luding's g₂ᴸ.
    pub z_enskog_luding: f64,
    /// z / z_enskog_luding.
    pub ratio_enskog_luding: f64,
    /// Z from the collision rate, Z − 1 = (√π/4) ω √(m/k_BT).
    pub z_from_collision_rate: f64,
    /// Its standard error (blocks of one t_E, or over trajectories).
    pub z_from_collision_rate_stderr: Option<f64>,
    /// Measured collision frequency per disk ω = 2C/(N t).
    pub collision_rate_per_disk: f64,
    /// [xx, yy, xy].
    pub tensor: [f64; 3],
    /// The kinetic part [xx, yy, xy].
    pub tensor_kinetic: [f64; 3],
    /// The collisional (virial) part [xx, yy, xy].
    pub tensor_collisional: [f64; 3],
}

/// The coefficients of one (Δt, mode) pair of a dt scan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScanEntry {
    /// Δt in t_E.
    #[serde(rename = "dt")]
    pub dt_te: f64,
    /// Δt in absolute time.
    pub dt_abs: f64,
    /// How the kinetic increments were integrated.
    pub mode: KineticMode,
    /// Grid points (time origins) of this Δt, summed over trajectories.
    pub time_origins: u64,
    /// The coefficients [from the Helfand moments](Transport::from_helfand_moments).
    #[serde(flatten)]
    pub coefficients: ByTransport<Coefficient>,
}

/// ⟨ΔG²⟩ against lag for one coefficient, grid and mode; `total = kinetic + collisional + cross`
/// (cross = 2⟨ΔG_K ΔG_C⟩). Components are averaged (shear: xy and (xx−yy)/2; heat: x and y),
/// the bulk moment has its mean increment removed, and D's curve is the per-disk MSD ⟨|Δr|²⟩.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Serialized as its key: "diffusion", "shear_viscosity", ….
    pub coefficient: Transport,
    /// Grid interval in t_E.
    #[serde(rename = "dt")]
    pub dt_te: f64,
    /// How the kinetic increments were integrated.
    pub mode: KineticMode,
    /// Lag in t_E.
    #[serde(rename = "lag")]
    pub lag_te: Vec<f64>,
    /// Lag in absolute time.
    pub lag_abs: Vec<f64>,
    /// Time origins (windows) averaged at each lag.
    pub origins: Vec<f64>,
    /// ⟨ΔG²⟩ at each lag (for D the MSD), total.
    pub total: Vec<f64>,
    /// The standard error of `total` at each lag across the trajectories of a combined curve
    /// (standard deviation over them / √K); empty for one recording and in files written
    /// before it (which still read).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub total_stderr: Vec<f64>,
    /// Its kinetic–kinetic part.
    pub kinetic: Vec<f64>,
    /// Its collisional–collisional part.
    pub collisional: Vec<f64>,
    /// Its cross part 2⟨ΔG_K ΔG_C⟩.
    pub cross: Vec<f64>,
    /// Multiply a slope of this curve by `prefactor` to get the coefficient.
    pub prefactor: f64,
}

/// The analysis of one recording, or the combination of several (see [`combine`](crate::combine)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// Number of disks N.
    pub n: usize,
    /// Packing fraction ν (from the box).
    pub nu: f64,
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// k_BT = E_kin/N at the end of the replay.
    pub temperature: f64,
    /// Enskog mean free time t_E (Henderson g₂) in reduced time units.
    pub mean_free_time: f64,
    /// Replayed duration (per trajectory, mean when combined), reduced time units.
    pub duration: f64,
    /// The same in t_E.
    pub duration_te: f64,
    /// Collisions replayed (summed over trajectories).
    pub collisions: u64,
    /// Δt of the headline coefficients, in t_E.
    #[serde(rename = "dt")]
    pub dt_te: f64,
    /// The same in absolute time.
    pub dt_abs: f64,
    /// How the headline coefficients' kinetic increments were integrated.
    pub mode: KineticMode,
    /// Trajectories analysed (1 for one recording, K when combined).
    pub trajectories: usize,
    /// Grid points (time origins) of the headline grid, summed over trajectories.
    pub time_origins: u64,
    /// Grid interval of D's positions, in t_E.
    #[serde(rename = "diffusion_dt")]
    pub diffusion_dt_te: f64,
    /// Relaxation time of the box's slowest hydrodynamic mode, in t_E ([`box_relaxation_time`]).
    #[serde(rename = "box_relaxation_time")]
    pub box_relaxation_time_te: f64,
    /// Where D's MSD slope has reached its finite-box plateau, in t_E
    /// ([`diffusion_plateau_window`]); a D window starting earlier gives a biased D.
    #[serde(rename = "diffusion_plateau_window")]
    pub diffusion_plateau_window_te: [f64; 2],
    /// D over the two halves of its fit window (`None` when a half holds fewer than 3 lags).
    pub diffusion_halves: Option<SlopeHalves>,
    /// Total momentum at the end (the heat moments assume it is zero).
    pub momentum: [f64; 2],
    /// Every coefficient of [`Transport::ALL`] (JSON: one object per key, `diffusion`, …).
    #[serde(flatten)]
    pub coefficients: ByTransport<Coefficient>,
    /// Z from the virial and from the collision rate, and the pressure tensor.
    pub pressure: Pressure,
    /// Each component's own slope (shear xy and (xx−yy)/2, heat x and y, D along x and y).
    pub components: Components,
    /// Every Δt of the scan (the headline Δt included) in both modes; empty without a scan.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dt_scan: Vec<ScanEntry>,
    /// Notes on numbers to read with care, one line each (JSON `notes`, absent when there are
    /// none): the automatic window of η, ζ, λ moved or capped, a window reaching past the lags
    /// with data, a slope over fewer than [`MIN_FIT_LAGS`](crate::MIN_FIT_LAGS) lags, a value
    /// without an error bar (and why), a negative transport coefficient. D's window notes are
    /// [`Analysis::diffusion_window_notes`], apart because they follow from the fields above.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// The Green–Kubo cross-check (`analyse --green-kubo`; absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub green_kubo: Option<crate::greenkubo::GreenKubo>,
    /// ⟨ΔG²⟩(lag) curves, for a CSV file ([`write_curves_csv`](crate::write_curves_csv)); clear them before serializing
    /// if they are not wanted in the JSON.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curves: Vec<Curve>,
}

/// The three part-curves of one coefficient from a set of sums.
struct Parts {
    tau: Vec<f64>,
    origins: Vec<f64>,
    kk: Vec<f64>,
    cc: Vec<f64>,
    kc: Vec<f64>,
}

impl Parts {
    fn total(&self, i: usize) -> f64 {
        self.kk[i] + self.cc[i] + 2.0 * self.kc[i]
    }
}

fn helfand_parts(
    corr: &MultiTau,
    tot: &[f64],
    dt: f64,
    mode: KineticMode,
    comps: &[usize],
    subtract_mean: bool,
) -> Parts {
    let stride = corr.stride_len();
    let (skk, skc, sk) = match mode {
        KineticMode::Exact => (S_KE_KE, S_KE_C, S_KE),
        KineticMode::Sampled => (S_KS_KS, S_KS_C, S_KS),
    };
    let mut p = Parts {
        tau: vec![],
        origins: vec![],
        kk: vec![],
        cc: vec![],
        kc: vec![],
    };
    let w = 1.0 / comps.len() as f64;
    for (idx, &lag) in corr.lags().iter().enumerate() {
        let row = &tot[idx * stride..(idx + 1) * stride];
        let n = row[stride - 1];
        if n <= 0.0 {
            continue;
        }
        let (mut kk, mut cc, mut kc) = (0.0, 0.0, 0.0);
        for &c in comps {
            let s = &row[SUMS * c..SUMS * (c + 1)];
            let (mut a, mut b, mut x) = (s[skk] / n, s[S_C_C] / n, s[skc] / n);
            if subtract_mean {
                // the mean is estimated from the same origins, which biases the slope by
                // ≈ −2τ/T unless the moment is divided by the expected fraction left
                let (mk, mc) = (s[sk] / n, s[S_C] / n);
                let kept = mean_subtraction_factor(n, corr.lag_in_origin_spacings(idx));
                a = (a - mk * mk) / kept;
                b = (b - mc * mc) / kept;
                x = (x - mk * mc) / kept;
            }
            kk += w * a;
            cc += w * b;
            kc += w * x;
        }
        p.tau.push(lag as f64 * dt);
        p.origins.push(n);
        p.kk.push(kk);
        p.cc.push(cc);
        p.kc.push(kc);
    }
    p
}

/// Per-disk MSD from the diffusion sums; `axes` selects x (`D_X`), y (`D_Y`) or both.
fn diffusion_parts(corr: &MultiTau, tot: &[f64], dt: f64, n_disks: usize, axes: &[usize]) -> Parts {
    let stride = corr.stride_len();
    let mut p = Parts {
        tau: vec![],
        origins: vec![],
        kk: vec![],
        cc: vec![],
        kc: vec![],
    };
    for (idx, &lag) in corr.lags().iter().enumerate() {
        let row = &tot[idx * stride..(idx + 1) * stride];
        let n = row[stride - 1];
        if n <= 0.0 {
            continue;
        }
        let s: f64 = axes.iter().map(|&a| row[a]).sum();
        p.tau.push(lag as f64 * dt);
        p.origins.push(n);
        p.kk.push(s / (n * n_disks as f64));
        p.cc.push(0.0);
        p.kc.push(0.0);
    }
    p
}

/// Least-squares slope of y against τ over the points with τ in [from, to].
fn slope(tau: &[f64], y: impl Fn(usize) -> f64, from: f64, to: f64) -> (f64, usize) {
    let lo = from * (1.0 - 1e-9);
    let hi = to * (1.0 + 1e-9);
    let idx: Vec<usize> = (0..tau.len())
        .filter(|&i| tau[i] >= lo && tau[i] <= hi)
        .collect();
    let m = idx.len();
    if m < 3 {
        return (f64::NAN, m);
    }
    let tm = idx.iter().map(|&i| tau[i]).sum::<f64>() / m as f64;
    let ym = idx.iter().map(|&i| y(i)).sum::<f64>() / m as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &i in &idx {
        let dx = tau[i] - tm;
        sxy += dx * (y(i) - ym);
        sxx += dx * dx;
    }
    (sxy / sxx, m)
}

/// value, kinetic, collisional, cross, lags.
type Fit = ([f64; 4], usize);

fn fit_parts(p: &Parts, window_abs: [f64; 2], prefactor: f64) -> Fit {
    let (total, m) = slope(&p.tau, |i| p.total(i), window_abs[0], window_abs[1]);
    let (kk, _) = slope(&p.tau, |i| p.kk[i], window_abs[0], window_abs[1]);
    let (cc, _) = slope(&p.tau, |i| p.cc[i], window_abs[0], window_abs[1]);
    let (kc, _) = slope(&p.tau, |i| p.kc[i], window_abs[0], window_abs[1]);
    (
        [
            prefactor * total,
            prefactor * kk,
            prefactor * cc,
            prefactor * 2.0 * kc,
        ],
        m,
    )
}

/// Jackknife standard errors of `fit` (up to four values) over the correlator's block groups.
fn jackknife_of(
    corr: &MultiTau,
    parts_of: impl Fn(&[f64]) -> Parts,
    fit: impl Fn(&Parts) -> [f64; 4],
) -> [Option<f64>; 4] {
    let replicates: Vec<[f64; 4]> = corr
        .jackknife_groups()
        .iter()
        .map(|g| fit(&parts_of(&corr.totals_without(g))))
        .collect();
    jackknife(&replicates)
}

fn jackknife(replicates: &[[f64; 4]]) -> [Option<f64>; 4] {
    let nb = replicates.len();
    let mut out = [None; 4];
    if nb < 2 {
        return out;
    }
    for (k, o) in out.iter_mut().enumerate() {
        let vals: Vec<f64> = replicates.iter().map(|r| r[k]).collect();
        if vals.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let mean = vals.iter().sum::<f64>() / nb as f64;
        let ss: f64 = vals.iter().map(|v| (v - mean) * (v - mean)).sum();
        *o = Some(((nb as f64 - 1.0) / nb as f64 * ss).sqrt());
    }
    out
}

struct Context {
    volume: f64,
    temperature: f64,
    t_e: f64,
    duration_te: f64,
    /// The user's windows in t_E: Helfand moments, D (`None`: the convergence rule).
    window_te: Option<[f64; 2]>,
    diffusion_window_te: Option<[f64; 2]>,
    /// Longest lags in t_E: Helfand moments, D.
    max_lag_te: f64,
    diffusion_max_lag_te: f64,
    /// The finite-box cut-off 3 τ_box, in t_E.
    box_cutoff_te: f64,
    n: usize,
}

impl Context {
    /// The user's fit window in t_E of a source, if any.
    fn user_window(&self, source: Source) -> Option<[f64; 2]> {
        match source {
            Source::Positions { .. } => self.diffusion_window_te,
            Source::Helfand { .. } => self.window_te,
        }
    }
    fn abs(&self, w: [f64; 2]) -> [f64; 2] {
        [w[0] * self.t_e, w[1] * self.t_e]
    }
    fn max_lag(&self, source: Source) -> f64 {
        match source {
            Source::Positions { .. } => self.diffusion_max_lag_te,
            Source::Helfand { .. } => self.max_lag_te,
        }
    }
    fn prefactor(&self, t: Transport) -> f64 {
        t.prefactor(self.volume, self.temperature)
    }
}

/// The sums a coefficient's parts are built from: D's positions or one Helfand grid in one mode.
#[derive(Clone, Copy)]
struct Accumulated<'a> {
    positions: &'a Lags,
    grid: &'a Lags,
    mode: KineticMode,
}

impl Accumulated<'_> {
    fn corr(&self, source: Source) -> &MultiTau {
        match source {
            Source::Positions { .. } => &self.positions.corr,
            Source::Helfand { .. } => &self.grid.corr,
        }
    }

    /// The part-curves of `source` (or of its single component or axis `only`) from `tot`.
    fn parts(&self, ctx: &Context, source: Source, only: Option<usize>, tot: &[f64]) -> Parts {
        match source {
            Source::Positions { axes } => {
                let p = &self.positions;
                let axes = match only {
                    Some(k) => &axes[k..=k],
                    None => axes,
                };
                diffusion_parts(&p.corr, tot, p.dt, ctx.n, axes)
            }
            Source::Helfand {
                components,
                subtract_mean,
            } => {
                let g = self.grid;
                let components = match only {
                    Some(k) => &components[k..=k],
                    None => components,
                };
                helfand_parts(&g.corr, tot, g.dt, self.mode, components, subtract_mean)
            }
        }
    }

    /// The grid interval of `source`'s sums, absolute.
    fn dt(&self, source: Source) -> f64 {
        match source {
            Source::Positions { .. } => self.positions.dt,
            Source::Helfand { .. } => self.grid.dt,
        }
    }
}

/// The slopes over `windows_te` of the full sums' parts and of every jackknife replicate's.
fn slope_table(
    ctx: &Context,
    full: &Parts,
    reps: &[Parts],
    windows_te: Vec<[f64; 2]>,
    prefactor: f64,
) -> SlopeTable {
    let fits = |p: &Parts| -> Vec<[f64; 4]> {
        windows_te
            .iter()
            .map(|&w| fit_parts(p, ctx.abs(w), prefactor).0)
            .collect()
    };
    let (center, lags) = windows_te
        .iter()
        .map(|&w| {
            let (v, m) = fit_parts(full, ctx.abs(w), prefactor);
            (v, Some(m))
        })
        .unzip();
    SlopeTable {
        center,
        lags,
        replicates: reps.iter().map(fits).collect(),
        windows_te,
        spread: Spread::Jackknife,
    }
}

/// D of a solid (module [`convergence`], step 6): the MSD growth test on the full curve, up to
/// the longest usable lag. Turns `c` into `solid` when the MSD is bounded.
fn solid_check(label: &str, lags_te: &[f64], msd: &[f64], b_max_te: f64, c: &mut Coefficient) {
    let Some((growth, bound)) = convergence::msd_growth(lags_te, msd, b_max_te) else {
        return;
    };
    c.convergence.msd_growth = Some(growth);
    c.convergence.msd_bound = Some(bound);
    if growth < SOLID_MSD_GROWTH {
        c.convergence.notes.push(format!(
            "{label}: solid, no diffusion: the MSD grows by a factor {growth:.2} over the last factor {SOLID_LAG_RATIO} in lag up to {b_max_te:.1} t_E (a fluid's grows ≈ {SOLID_LAG_RATIO}-fold; the rule calls below {SOLID_MSD_GROWTH} bounded); MSD ≤ {bound:.4} σ²"
        ));
        if c.status != Status::FixedWindow {
            c.status = Status::Solid;
            clear_value(c);
        }
    }
}

/// Sets every value field of `c` to NaN and its error bars to `None` (no value to report).
pub(crate) fn clear_value(c: &mut Coefficient) {
    c.value = f64::NAN;
    c.kinetic = f64::NAN;
    c.collisional = f64::NAN;
    c.cross = f64::NAN;
    c.stderr = None;
    c.kinetic_stderr = None;
    c.collisional_stderr = None;
    c.cross_stderr = None;
    c.ratio_enskog = f64::NAN;
    c.ratio_enskog_stderr = None;
    c.ratio_enskog_luding = f64::NAN;
    c.fit_window_te = [f64::NAN; 2];
    c.fit_lags = 0;
}

/// A coefficient from its value, parts and errors, and the rule's record.
#[allow(clippy::too_many_arguments)]
pub(crate) fn assemble(
    status: Status,
    value: [f64; 4],
    stderr: [Option<f64>; 4],
    enskog: (f64, f64),
    window_te: Option<[f64; 2]>,
    fit_lags: usize,
    convergence: Convergence,
) -> Coefficient {
    let (enskog, enskog_luding) = enskog;
    let mut c = Coefficient {
        status,
        value: value[0],
        stderr: stderr[0],
        kinetic: value[1],
        collisional: value[2],
        cross: value[3],
        kinetic_stderr: stderr[1],
        collisional_stderr: stderr[2],
        cross_stderr: stderr[3],
        enskog,
        ratio_enskog: value[0] / enskog,
        ratio_enskog_stderr: stderr[0].map(|s| s / enskog),
        enskog_luding,
        ratio_enskog_luding: value[0] / enskog_luding,
        fit_window_te: window_te.unwrap_or([f64::NAN; 2]),
        fit_lags,
        convergence,
    };
    if !status.has_value() {
        clear_value(&mut c);
    }
    c
}

/// Fits one coefficient: the convergence rule over the candidate windows (or the user's
/// window, with the rule's choice beside it), on the full sums and every jackknife replicate.
fn coefficient(
    ctx: &Context,
    t: Transport,
    sums: Accumulated,
    enskog: &EnskogPair,
) -> Result<(Coefficient, Parts), AnalysisError> {
    let source = t.descriptor().source;
    let corr = sums.corr(source);
    let parts_of = |tot: &[f64]| sums.parts(ctx, source, None, tot);
    let prefactor = ctx.prefactor(t);
    let full = parts_of(&corr.totals(None));
    let reps: Vec<Parts> = corr
        .jackknife_groups()
        .iter()
        .map(|g| parts_of(&corr.totals_without(g)))
        .collect();
    let last_lag_te = full.tau.last().map_or(0.0, |l| l / ctx.t_e);
    let b_max_te = (AUTO_FIT_RUN_FRACTION * ctx.duration_te)
        .min(ctx.max_lag(source))
        .min(last_lag_te);
    let table = slope_table(ctx, &full, &reps, candidate_windows(b_max_te), prefactor);
    let d = decide(&table, t.label(), ctx.box_cutoff_te, b_max_te);
    let mut c = match ctx.user_window(source) {
        None => {
            let m = d
                .window_te
                .map_or(0, |w| fit_parts(&full, ctx.abs(w), prefactor).1);
            assemble(
                d.status,
                d.value,
                d.stderr,
                enskog.get(t),
                d.window_te,
                m,
                d.convergence,
            )
        }
        Some(w) => {
            let (v, m) = fit_parts(&full, ctx.abs(w), prefactor);
            if m < 3 || !v[0].is_finite() {
                return Err(AnalysisError::FitWindow {
                    coefficient: t.key(),
                    from: w[0],
                    to: w[1],
                    points: m,
                    duration_te: ctx.duration_te,
                });
            }
            let user = slope_table(ctx, &full, &reps, vec![w], prefactor);
            let se = [0, 1, 2, 3].map(|p| user.se(|r| r[0][p]));
            let conv = beside_user_window(t, w, d);
            assemble(Status::FixedWindow, v, se, enskog.get(t), Some(w), m, conv)
        }
    };
    if let Source::Positions { .. } = source {
        let lags: Vec<f64> = full.tau.iter().map(|x| x / ctx.t_e).collect();
        solid_check(t.label(), &lags, &full.kk, b_max_te, &mut c);
    }
    Ok((c, full))
}

/// The rule's record of a coefficient fitted over the user's window `w`: the automatic choice
/// `d` kept beside it, as a note and as [`AutomaticChoice`] (one trajectory and a combination
/// alike).
pub(crate) fn beside_user_window(t: Transport, w: [f64; 2], d: Decision) -> Convergence {
    let mut conv = d.convergence;
    conv.notes.push(format!(
        "{}: fitted over the given window [{:.1}, {:.1}] t_E; the convergence rule would give {}",
        t.label(),
        w[0],
        w[1],
        automatic_text(d.status, d.window_te, d.value[0], d.stderr[0], &conv)
    ));
    conv.automatic = Some(AutomaticChoice {
        status: d.status,
        fit_window_te: d.window_te,
        value: d.value[0],
        stderr: d.stderr[0],
    });
    conv
}

/// The rule's choice in words, for the note beside a user's window.
pub(crate) fn automatic_text(
    status: Status,
    window: Option<[f64; 2]>,
    value: f64,
    stderr: Option<f64>,
    conv: &Convergence,
) -> String {
    match (status, window) {
        (Status::Plateau, Some(w)) => format!(
            "{:.5}{} over [{:.1}, {:.1}] t_E (plateau)",
            value,
            stderr.map_or(String::new(), |s| format!(" ± {s:.5}")),
            w[0],
            w[1]
        ),
        _ => format!(
            "no plateau up to {:.1} t_E{}",
            conv.largest_lag_te,
            match (conv.lower_bound, conv.upper_bound) {
                (Some(l), _) => format!(" (at least {l:.5})"),
                (_, Some(u)) => format!(" (at most {u:.5})"),
                _ => String::new(),
            }
        ),
    }
}

/// See [`SlopeHalves`]; over the coefficient's window (none without one).
fn halves(
    ctx: &Context,
    t: Transport,
    sums: Accumulated,
    window_te: [f64; 2],
) -> Option<SlopeHalves> {
    if !(window_te[0].is_finite() && window_te[1].is_finite()) {
        return None;
    }
    let source = t.descriptor().source;
    let corr = sums.corr(source);
    let parts_of = |tot: &[f64]| sums.parts(ctx, source, None, tot);
    let prefactor = ctx.prefactor(t);
    let [a, b] = window_te;
    let split = if a > 0.0 { (a * b).sqrt() } else { 0.5 * b };
    let w1 = [a * ctx.t_e, split * ctx.t_e];
    let w2 = [split * ctx.t_e, b * ctx.t_e];
    let full = parts_of(&corr.totals(None));
    let (v1, m1) = fit_parts(&full, w1, prefactor);
    let (v2, m2) = fit_parts(&full, w2, prefactor);
    if m1 < 3 || m2 < 3 || !(v1[0].is_finite() && v2[0].is_finite()) {
        return None;
    }
    let difference = |p: &Parts| {
        let d = fit_parts(p, w2, prefactor).0[0] - fit_parts(p, w1, prefactor).0[0];
        [d, 0.0, 0.0, 0.0]
    };
    Some(SlopeHalves {
        split_te: split,
        first: v1[0],
        second: v2[0],
        difference_stderr: jackknife_of(corr, parts_of, difference)[0],
    })
}

fn curve(ctx: &Context, t: Transport, sums: Accumulated, p: &Parts) -> Curve {
    let source = t.descriptor().source;
    let mode = match source {
        // positions are exact at every grid point: D has no sampled mode
        Source::Positions { .. } => KineticMode::Exact,
        Source::Helfand { .. } => sums.mode,
    };
    Curve {
        coefficient: t,
        dt_te: sums.dt(source) / ctx.t_e,
        mode,
        lag_te: p.tau.iter().map(|t| t / ctx.t_e).collect(),
        lag_abs: p.tau.clone(),
        origins: p.origins.clone(),
        total: (0..p.tau.len()).map(|i| p.total(i)).collect(),
        total_stderr: Vec::new(),
        kinetic: p.kk.clone(),
        collisional: p.cc.clone(),
        cross: p.kc.iter().map(|x| 2.0 * x).collect(),
        prefactor: ctx.prefactor(t),
    }
}

struct EnskogPair {
    henderson: Enskog,
    luding: Enskog,
    /// √(k_BT): Enskog transport coefficients scale with it.
    scale: f64,
}

impl EnskogPair {
    /// The Enskog values of `t` with Henderson's and Luding's g₂ at the measured temperature.
    fn get(&self, t: Transport) -> (f64, f64) {
        (
            t.enskog(&self.henderson) * self.scale,
            t.enskog(&self.luding) * self.scale,
        )
    }
}

/// The per-component values of `t` (empty for a single-component coefficient).
fn component_values(
    ctx: &Context,
    t: Transport,
    sums: Accumulated,
    window_te: [f64; 2],
    out: &mut Components,
) {
    let d = t.descriptor();
    if d.component_keys.is_empty() {
        return;
    }
    let tot = sums.corr(d.source).totals(None);
    // a positions curve sums its axes (the MSD of one Cartesian component grows as 2Dt), a
    // Helfand curve averages its components
    let prefactor = match d.source {
        Source::Positions { axes } => ctx.prefactor(t) * axes.len() as f64,
        Source::Helfand { .. } => ctx.prefactor(t),
    };
    for (k, key) in d.component_keys.iter().enumerate() {
        let p = sums.parts(ctx, d.source, Some(k), &tot);
        let v = if window_te[0].is_finite() {
            fit_parts(&p, ctx.abs(window_te), prefactor).0[0]
        } else {
            f64::NAN
        };
        out.push(key, v);
    }
}

pub(crate) fn build(f: &Finished, o: &AnalysisOptions) -> Result<Analysis, AnalysisError> {
    let duration = f.end - f.start;
    let duration_te = duration / f.t_e;
    let box_relaxation_te = box_relaxation_time(f.nu, f.box_size);
    let ctx = Context {
        volume: f.volume,
        temperature: f.temperature,
        t_e: f.t_e,
        duration_te,
        window_te: o.fit_window_te,
        diffusion_window_te: o.diffusion_fit_window_te.or(o.fit_window_te),
        max_lag_te: plateau_max_lag(o.max_lag_te, box_relaxation_te),
        diffusion_max_lag_te: diffusion_max_lag(o.max_lag_te, box_relaxation_te),
        box_cutoff_te: PLATEAU_BOX_TIMES * box_relaxation_te,
        n: f.n,
    };
    let enskog = EnskogPair {
        henderson: Enskog::henderson(f.nu),
        luding: Enskog::luding(f.nu, o.luding),
        scale: f.temperature.sqrt(),
    };
    let primary = &f.grids[0];
    let headline = Accumulated {
        positions: &f.diffusion,
        grid: primary,
        mode: o.mode,
    };

    let mut coefficients = ByTransport::new();
    let mut curves = Vec::new();
    let mut components = Components::default();
    for t in Transport::ALL {
        let (c, p) = coefficient(&ctx, t, headline, &enskog)?;
        curves.push(curve(&ctx, t, headline, &p));
        component_values(&ctx, t, headline, c.fit_window_te, &mut components);
        coefficients.insert(t, c);
    }
    let diffusion_halves = halves(
        &ctx,
        Transport::Diffusion,
        headline,
        coefficients[Transport::Diffusion].fit_window_te,
    );

    // dt scan: every grid in both modes
    let mut dt_scan = Vec::new();
    if !o.dt_scan.is_empty() {
        let mut order: Vec<usize> = (0..f.grids.len()).collect();
        order.sort_by(|&a, &b| f.grids[a].dt.total_cmp(&f.grids[b].dt));
        for g in order {
            let grid = &f.grids[g];
            for mode in [KineticMode::Exact, KineticMode::Sampled] {
                let sums = Accumulated {
                    positions: &f.diffusion,
                    grid,
                    mode,
                };
                let mut cs = ByTransport::new();
                for t in Transport::ALL
                    .into_iter()
                    .filter(|t| t.from_helfand_moments())
                {
                    let (c, p) = coefficient(&ctx, t, sums, &enskog)?;
                    // the headline grid and mode already has its curves
                    if !(g == 0 && mode == o.mode) {
                        curves.push(curve(&ctx, t, sums, &p));
                    }
                    cs.insert(t, c);
                }
                dt_scan.push(ScanEntry {
                    dt_te: grid.dt / f.t_e,
                    dt_abs: grid.dt,
                    mode,
                    time_origins: grid.corr.points(),
                    coefficients: cs,
                });
            }
        }
    }

    // pressure and Z, from the engine's accumulator (as in its OnlineMeasurements)
    let p = &f.pressure;
    let z = p.z_virial;
    let pressure = Pressure {
        z,
        z_stderr: p.z_virial_stderr,
        z_enskog: enskog.henderson.z,
        ratio_enskog: z / enskog.henderson.z,
        z_enskog_luding: enskog.luding.z,
        ratio_enskog_luding: z / enskog.luding.z,
        z_from_collision_rate: p.z_from_collision_rate,
        z_from_collision_rate_stderr: p.z_from_collision_rate_stderr,
        collision_rate_per_disk: p.collision_rate_per_disk,
        tensor: p.tensor,
        tensor_kinetic: p.tensor_kinetic,
        tensor_collisional: p.tensor_collisional,
    };

    let mut analysis = Analysis {
        n: f.n,
        nu: f.nu,
        box_size: f.box_size,
        temperature: f.temperature,
        mean_free_time: f.t_e,
        duration,
        duration_te,
        collisions: f.collisions,
        dt_te: primary.dt / f.t_e,
        dt_abs: primary.dt,
        mode: o.mode,
        trajectories: 1,
        time_origins: primary.corr.points(),
        diffusion_dt_te: f.diffusion.dt / f.t_e,
        box_relaxation_time_te: box_relaxation_te,
        diffusion_plateau_window_te: diffusion_plateau_window(box_relaxation_te),
        diffusion_halves,
        momentum: f.momentum,
        coefficients,
        pressure,
        components,
        dt_scan,
        notes: Vec::new(),
        green_kubo: None,
        curves,
    };
    if let Some(g) = &f.green_kubo {
        let gctx = crate::greenkubo::Context {
            volume: f.volume,
            temperature: f.temperature,
            t_e: f.t_e,
            n: f.n,
            box_relaxation_te,
        };
        analysis.green_kubo = Some(crate::greenkubo::build(g, &gctx, &analysis.coefficients));
    }
    analysis.notes.extend(notes::result_notes(&analysis));
    Ok(analysis)
}
