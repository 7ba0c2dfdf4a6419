//! From accumulated mean-square increments to transport coefficients: curves, slope fits,
//! jackknife errors, Enskog ratios, and the serializable result types.

use crate::error::AnalysisError;
use crate::multitau::MultiTau;
use crate::options::{AnalysisOptions, KineticMode};
use crate::replay::{
    Finished, Grid, COMPONENTS, C_BULK, C_HEAT_X, C_HEAT_Y, C_SHEAR_DIAG, C_SHEAR_XY, SUMS, S_C,
    S_C_C, S_KE, S_KE_C, S_KE_KE, S_KS, S_KS_C, S_KS_KS,
};
use helfand_engine::theory::{self, Enskog};
use serde::{Deserialize, Serialize};

/// Lower end of the automatic fit window of η, ζ, λ, in t_E.
pub const AUTO_FIT_FROM: f64 = 5.0;
/// Upper end of the automatic fit window of η, ζ, λ, in t_E (before the run-length cap).
pub const AUTO_FIT_TO: f64 = 20.0;
/// D's automatic window never starts before this lag, in t_E: the kinetic (Enskog) decay of the
/// velocity correlation, e^(−t/t_E) in the Enskog approximation, is over by then.
pub const AUTO_FIT_FROM_DIFFUSION: f64 = 10.0;
/// D's plateau window starts after this many box relaxation times (see [`box_relaxation_time`]).
pub const AUTO_FIT_DIFFUSION_BOX_TIMES: f64 = 3.0;
/// The automatic windows never reach past this fraction of the recording's duration.
pub const AUTO_FIT_RUN_FRACTION: f64 = 0.1;

/// The relaxation time of the box's slowest hydrodynamic mode, in t_E:
/// τ_box = 1 / (k² (D + η/(m n))) with k = 2π / max(L_x, L_y), evaluated with the Enskog values
/// (Henderson g₂; the ratio to t_E does not depend on the temperature).
///
/// In 2D the velocity autocorrelation of a tagged disk has a hydrodynamic tail
/// (k_BT/m) / (8π n (D + ν_kin) t) that a periodic box cuts off at about τ_box: the local slope
/// of the MSD grows like ln t until then and is flat after a few τ_box (mode-coupling theory;
/// VALIDATION.md compares it with measured curves). τ_box ≈ 59 t_E at N = 625, ν = 0.3; it
/// grows in proportion to N at fixed ν.
pub fn box_relaxation_time(nu: f64, box_size: [f64; 2]) -> f64 {
    let e = Enskog::henderson(nu);
    let l = box_size[0].max(box_size[1]);
    let k = 2.0 * std::f64::consts::PI / l;
    let momentum_diffusivity = e.shear_viscosity / theory::number_density(nu);
    1.0 / (k * k * (e.diffusion + momentum_diffusivity)) / e.mean_free_time
}

/// D's plateau window [A*, B*] in t_E: A* = max(10, 3 τ_box), B* = 4 A*. By mode coupling, the
/// local MSD slope at A* is still ≈ 1 % of D_E below the plateau at ν = 0.3 (≈ 1.5 % at ν ≥ 0.5,
/// more in elongated boxes), and the slope fitted over [A*, B*] ≈ 0.1–0.3 %; a recording of at
/// least 10 B* fills the window (see [`diffusion_fit_window_auto`]). Dense states near
/// crystallization have slower, structural relaxation that τ_box does not cover: there the
/// report's [`SlopeHalves`] check is the guide.
pub fn diffusion_plateau_window(box_relaxation_te: f64) -> [f64; 2] {
    let a = AUTO_FIT_FROM_DIFFUSION.max(AUTO_FIT_DIFFUSION_BOX_TIMES * box_relaxation_te);
    [a, 4.0 * a]
}

/// The automatic fit window [A, B] in t_E of η, ζ and λ for a recording of `duration_te` t_E and
/// lags up to `max_lag_te`: B = min(20, duration/10, max_lag), A = min(5, B/4). The Helfand
/// moments are linear from a few t_E on at fluid densities (paper Sec. II E), and the noise of
/// ⟨ΔG²⟩ grows as lag^{3/2}, so the window stays short. The cap at a tenth of the run keeps
/// ≥ 10 independent windows per lag.
///
/// `grid_te` is the grid interval of the moments: B is never below 3 intervals (so that a short
/// recording still gets a fit, of a window it can fill).
pub fn fit_window_auto(duration_te: f64, max_lag_te: f64, grid_te: f64) -> [f64; 2] {
    let b = capped(AUTO_FIT_TO, duration_te, max_lag_te, grid_te);
    [AUTO_FIT_FROM.min(0.25 * b), b]
}

/// The automatic fit window [A, B] in t_E of D: the plateau window [A*, B*] of
/// [`diffusion_plateau_window`], with B capped like the other windows (duration/10, max_lag,
/// ≥ 3 grid intervals) and A = min(A*, B/4). When the cap bites, the window starts before the
/// plateau and D comes out low (the 2D tail still raises the slope there); the report says so.
pub fn diffusion_fit_window_auto(
    duration_te: f64,
    max_lag_te: f64,
    grid_te: f64,
    box_relaxation_te: f64,
) -> [f64; 2] {
    let [a, b] = diffusion_plateau_window(box_relaxation_te);
    let b = capped(b, duration_te, max_lag_te, grid_te);
    [a.min(0.25 * b), b]
}

fn capped(to: f64, duration_te: f64, max_lag_te: f64, grid_te: f64) -> f64 {
    to.min(AUTO_FIT_RUN_FRACTION * duration_te)
        .min(max_lag_te)
        .max(3.0 * grid_te)
}

/// The longest lag of D's positions, in t_E: `max_lag`, extended to the end of D's plateau window
/// (the D correlator's memory grows only with the log of it).
pub fn diffusion_max_lag(max_lag_te: f64, box_relaxation_te: f64) -> f64 {
    max_lag_te.max(diffusion_plateau_window(box_relaxation_te)[1])
}

/// The slope of a coefficient's curve over the two halves of its fit window [A, B], split at the
/// geometric midpoint √(AB) (the lags are log-spaced), and the standard error of their
/// difference (jackknife within a recording, spread over trajectories when combined). A linear
/// regime has equal halves; a difference of several standard errors means the slope still drifts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlopeHalves {
    /// The split point √(AB), in t_E.
    pub split: f64,
    pub first: f64,
    pub second: f64,
    pub difference_stderr: Option<f64>,
}

/// One transport coefficient, split into parts (value = kinetic + collisional + cross).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coefficient {
    pub value: f64,
    /// Jackknife over time blocks (one recording) or standard error over trajectories.
    pub stderr: Option<f64>,
    /// Kinetic–kinetic part.
    pub kinetic: f64,
    /// Collisional–collisional part.
    pub collisional: f64,
    /// Cross part, 2⟨ΔG_K ΔG_C⟩.
    pub cross: f64,
    pub kinetic_stderr: Option<f64>,
    pub collisional_stderr: Option<f64>,
    pub cross_stderr: Option<f64>,
    /// Enskog value with Henderson's g₂ (at the measured temperature).
    pub enskog: f64,
    pub ratio_enskog: f64,
    pub ratio_enskog_stderr: Option<f64>,
    /// Enskog value with Luding's g₂ᴸ.
    pub enskog_luding: f64,
    pub ratio_enskog_luding: f64,
    /// Fit window [A, B] in t_E.
    pub fit_window: [f64; 2],
    /// Lags inside the window.
    pub fit_lags: usize,
}

/// Pressure from the virial, and the collision-rate check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pressure {
    /// Z = P/(n k_BT), kinetic + collisional virial, as the engine's online measurement.
    pub z: f64,
    /// Blocking (Flyvbjerg–Petersen) over blocks of one t_E, or over trajectories.
    pub z_stderr: Option<f64>,
    pub z_enskog: f64,
    pub ratio_enskog: f64,
    pub z_enskog_luding: f64,
    pub ratio_enskog_luding: f64,
    /// Z from the collision rate, Z − 1 = (√π/4) ω √(m/k_BT).
    pub z_from_collision_rate: f64,
    pub z_from_collision_rate_stderr: Option<f64>,
    pub collision_rate_per_disk: f64,
    /// [xx, yy, xy].
    pub tensor: [f64; 3],
    pub tensor_kinetic: [f64; 3],
    pub tensor_collisional: [f64; 3],
}

/// The coefficients of one (Δt, mode) pair of a dt scan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScanEntry {
    /// Δt in t_E.
    pub dt: f64,
    pub dt_abs: f64,
    pub mode: KineticMode,
    pub time_origins: u64,
    pub shear_viscosity: Coefficient,
    pub bulk_viscosity: Coefficient,
    pub heat_conductivity: Coefficient,
}

/// Per-component values (slope fits of each component's own mean-square increment).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Components {
    pub diffusion_x: f64,
    pub diffusion_y: f64,
    pub shear_xy: f64,
    /// From the (xx − yy)/2 component.
    pub shear_diagonal: f64,
    pub heat_x: f64,
    pub heat_y: f64,
}

/// ⟨ΔG²⟩ against lag for one coefficient, grid and mode; `total = kinetic + collisional + cross`
/// (cross = 2⟨ΔG_K ΔG_C⟩). Components are averaged (shear: xy and (xx−yy)/2; heat: x and y),
/// the bulk moment has its mean increment removed, and D's curve is the per-disk MSD ⟨|Δr|²⟩.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// "diffusion", "shear_viscosity", "bulk_viscosity" or "heat_conductivity".
    pub coefficient: String,
    /// Grid interval in t_E.
    pub dt: f64,
    pub mode: KineticMode,
    /// Lag in t_E.
    pub lag: Vec<f64>,
    pub lag_abs: Vec<f64>,
    /// Time origins (windows) averaged at each lag.
    pub origins: Vec<f64>,
    pub total: Vec<f64>,
    pub kinetic: Vec<f64>,
    pub collisional: Vec<f64>,
    pub cross: Vec<f64>,
    /// Multiply a slope of this curve by `prefactor` to get the coefficient.
    pub prefactor: f64,
}

/// The analysis of one recording, or the combination of several (see [`combine`](crate::combine)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    pub n: usize,
    pub nu: f64,
    pub box_size: [f64; 2],
    /// k_BT = E_kin/N at the end of the replay.
    pub temperature: f64,
    /// Enskog mean free time t_E (Henderson g₂) in reduced time units.
    pub mean_free_time: f64,
    /// Replayed duration (per trajectory, mean when combined), reduced units and t_E.
    pub duration: f64,
    pub duration_te: f64,
    pub collisions: u64,
    /// Δt of the headline coefficients, in t_E, and absolute.
    pub dt: f64,
    pub dt_abs: f64,
    pub mode: KineticMode,
    pub trajectories: usize,
    /// Grid points (time origins) of the headline grid, summed over trajectories.
    pub time_origins: u64,
    /// Grid interval of D's positions, in t_E.
    pub diffusion_dt: f64,
    /// Relaxation time of the box's slowest hydrodynamic mode, in t_E ([`box_relaxation_time`]).
    pub box_relaxation_time: f64,
    /// Where D's MSD slope has reached its finite-box plateau, in t_E
    /// ([`diffusion_plateau_window`]); a D window starting earlier gives a biased D.
    pub diffusion_plateau_window: [f64; 2],
    /// D over the two halves of its fit window (`None` when a half holds fewer than 3 lags).
    pub diffusion_halves: Option<SlopeHalves>,
    /// Total momentum at the end (the heat moments assume it is zero).
    pub momentum: [f64; 2],
    pub diffusion: Coefficient,
    pub shear_viscosity: Coefficient,
    pub bulk_viscosity: Coefficient,
    pub heat_conductivity: Coefficient,
    pub pressure: Pressure,
    pub components: Components,
    /// Every Δt of the scan (the headline Δt included) in both modes; empty without a scan.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dt_scan: Vec<ScanEntry>,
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

/// Which Helfand coefficient, its components, and whether its mean increment is removed.
#[derive(Clone, Copy)]
enum Helfand {
    Shear,
    Bulk,
    Heat,
}

impl Helfand {
    fn components(self) -> &'static [usize] {
        match self {
            Helfand::Shear => &[C_SHEAR_XY, C_SHEAR_DIAG],
            Helfand::Bulk => &[C_BULK],
            Helfand::Heat => &[C_HEAT_X, C_HEAT_Y],
        }
    }
    fn name(self) -> &'static str {
        match self {
            Helfand::Shear => "shear_viscosity",
            Helfand::Bulk => "bulk_viscosity",
            Helfand::Heat => "heat_conductivity",
        }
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
                let (mk, mc) = (s[sk] / n, s[S_C] / n);
                a -= mk * mk;
                b -= mc * mc;
                x -= mk * mc;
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

/// Per-disk MSD from the diffusion sums; `axes` selects x (0), y (1) or both.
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
    /// Windows in t_E: Helfand moments, D.
    window_te: [f64; 2],
    diffusion_window_te: [f64; 2],
    n: usize,
}

impl Context {
    fn window(&self, diffusion: bool) -> [f64; 2] {
        if diffusion {
            self.diffusion_window_te
        } else {
            self.window_te
        }
    }
    fn window_abs(&self, diffusion: bool) -> [f64; 2] {
        let w = self.window(diffusion);
        [w[0] * self.t_e, w[1] * self.t_e]
    }
    fn prefactor(&self, h: Option<Helfand>) -> f64 {
        match h {
            None => 0.25, // 1/(2d), d = 2
            Some(Helfand::Heat) => 1.0 / (2.0 * self.volume * self.temperature * self.temperature),
            Some(_) => 1.0 / (2.0 * self.volume * self.temperature),
        }
    }
}

/// Fits one coefficient on the full sums and on every jackknife replicate.
fn coefficient(
    ctx: &Context,
    name: &'static str,
    corr: &MultiTau,
    parts_of: impl Fn(&[f64]) -> Parts,
    prefactor: f64,
    enskog: f64,
    enskog_luding: f64,
) -> Result<(Coefficient, Parts), AnalysisError> {
    let diffusion = name == "diffusion";
    let w = ctx.window_abs(diffusion);
    let window_te = ctx.window(diffusion);
    let full = parts_of(&corr.totals(None));
    let (v, m) = fit_parts(&full, w, prefactor);
    if m < 3 || !v[0].is_finite() {
        return Err(AnalysisError::FitWindow {
            coefficient: name,
            from: window_te[0],
            to: window_te[1],
            points: m,
            duration_te: ctx.duration_te,
        });
    }
    let se = jackknife_of(corr, &parts_of, |p| fit_parts(p, w, prefactor).0);
    Ok((
        Coefficient {
            value: v[0],
            stderr: se[0],
            kinetic: v[1],
            collisional: v[2],
            cross: v[3],
            kinetic_stderr: se[1],
            collisional_stderr: se[2],
            cross_stderr: se[3],
            enskog,
            ratio_enskog: v[0] / enskog,
            ratio_enskog_stderr: se[0].map(|s| s / enskog),
            enskog_luding,
            ratio_enskog_luding: v[0] / enskog_luding,
            fit_window: window_te,
            fit_lags: m,
        },
        full,
    ))
}

/// See [`SlopeHalves`].
fn halves(
    ctx: &Context,
    corr: &MultiTau,
    parts_of: impl Fn(&[f64]) -> Parts,
    prefactor: f64,
    window_te: [f64; 2],
) -> Option<SlopeHalves> {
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
        split,
        first: v1[0],
        second: v2[0],
        difference_stderr: jackknife_of(corr, &parts_of, difference)[0],
    })
}

fn curve(name: &str, p: &Parts, dt_te: f64, mode: KineticMode, t_e: f64, prefactor: f64) -> Curve {
    Curve {
        coefficient: name.to_string(),
        dt: dt_te,
        mode,
        lag: p.tau.iter().map(|t| t / t_e).collect(),
        lag_abs: p.tau.clone(),
        origins: p.origins.clone(),
        total: (0..p.tau.len()).map(|i| p.total(i)).collect(),
        kinetic: p.kk.clone(),
        collisional: p.cc.clone(),
        cross: p.kc.iter().map(|x| 2.0 * x).collect(),
        prefactor,
    }
}

struct EnskogPair {
    henderson: Enskog,
    luding: Enskog,
    /// √(k_BT): Enskog transport coefficients scale with it.
    scale: f64,
}

impl EnskogPair {
    fn get(&self, f: impl Fn(&Enskog) -> f64) -> (f64, f64) {
        (
            f(&self.henderson) * self.scale,
            f(&self.luding) * self.scale,
        )
    }
}

fn helfand_coefficient(
    ctx: &Context,
    grid: &Grid,
    mode: KineticMode,
    h: Helfand,
    enskog: &EnskogPair,
) -> Result<(Coefficient, Parts), AnalysisError> {
    let (e, el) = match h {
        Helfand::Shear => enskog.get(|e| e.shear_viscosity),
        Helfand::Bulk => enskog.get(|e| e.bulk_viscosity),
        Helfand::Heat => enskog.get(|e| e.heat_conductivity),
    };
    let subtract = matches!(h, Helfand::Bulk);
    coefficient(
        ctx,
        h.name(),
        &grid.corr,
        |tot| helfand_parts(&grid.corr, tot, grid.dt, mode, h.components(), subtract),
        ctx.prefactor(Some(h)),
        e,
        el,
    )
}

fn component_value(ctx: &Context, p: &Parts, prefactor: f64, diffusion: bool) -> f64 {
    fit_parts(p, ctx.window_abs(diffusion), prefactor).0[0]
}

pub(crate) fn build(f: &Finished, o: &AnalysisOptions) -> Result<Analysis, AnalysisError> {
    let duration = f.end - f.start;
    let duration_te = duration / f.t_e;
    let primary_dt_te = f.grids[0].dt / f.t_e;
    let box_relaxation_te = box_relaxation_time(f.nu, f.box_size);
    let window_te = o
        .fit_window
        .unwrap_or_else(|| fit_window_auto(duration_te, o.max_lag, primary_dt_te));
    let diffusion_window_te = o.diffusion_fit_window.or(o.fit_window).unwrap_or_else(|| {
        diffusion_fit_window_auto(
            duration_te,
            diffusion_max_lag(o.max_lag, box_relaxation_te),
            f.diffusion.dt / f.t_e,
            box_relaxation_te,
        )
    });
    let ctx = Context {
        volume: f.volume,
        temperature: f.temperature,
        t_e: f.t_e,
        duration_te,
        window_te,
        diffusion_window_te,
        n: f.n,
    };
    let enskog = EnskogPair {
        henderson: Enskog::henderson(f.nu),
        luding: Enskog::luding(f.nu, o.luding),
        scale: f.temperature.sqrt(),
    };
    let primary = &f.grids[0];
    let mut curves = Vec::new();

    // D from the unfolded positions
    let d = &f.diffusion;
    let (de, del) = enskog.get(|e| e.diffusion);
    let msd_parts = |tot: &[f64]| diffusion_parts(&d.corr, tot, d.dt, ctx.n, &[0, 1]);
    let (diffusion, dparts) = coefficient(
        &ctx,
        "diffusion",
        &d.corr,
        msd_parts,
        ctx.prefactor(None),
        de,
        del,
    )?;
    let diffusion_halves = halves(
        &ctx,
        &d.corr,
        msd_parts,
        ctx.prefactor(None),
        diffusion_window_te,
    );
    curves.push(curve(
        "diffusion",
        &dparts,
        d.dt / f.t_e,
        KineticMode::Exact,
        f.t_e,
        ctx.prefactor(None),
    ));

    let mut headline = Vec::new();
    for h in [Helfand::Shear, Helfand::Bulk, Helfand::Heat] {
        let (c, p) = helfand_coefficient(&ctx, primary, o.mode, h, &enskog)?;
        curves.push(curve(
            h.name(),
            &p,
            primary.dt / f.t_e,
            o.mode,
            f.t_e,
            ctx.prefactor(Some(h)),
        ));
        headline.push(c);
    }
    let heat = headline.pop().expect("three coefficients");
    let bulk = headline.pop().expect("three coefficients");
    let shear = headline.pop().expect("three coefficients");

    // per-component values
    let tot = primary.corr.totals(None);
    let comp = |c: usize, h: Helfand| {
        let p = helfand_parts(&primary.corr, &tot, primary.dt, o.mode, &[c], false);
        component_value(&ctx, &p, ctx.prefactor(Some(h)), false)
    };
    let dtot = d.corr.totals(None);
    let daxis = |a: usize| {
        // one axis: the MSD of one Cartesian component grows as 2Dt
        let p = diffusion_parts(&d.corr, &dtot, d.dt, ctx.n, &[a]);
        component_value(&ctx, &p, 0.5, true)
    };
    let components = Components {
        diffusion_x: daxis(0),
        diffusion_y: daxis(1),
        shear_xy: comp(C_SHEAR_XY, Helfand::Shear),
        shear_diagonal: comp(C_SHEAR_DIAG, Helfand::Shear),
        heat_x: comp(C_HEAT_X, Helfand::Heat),
        heat_y: comp(C_HEAT_Y, Helfand::Heat),
    };
    debug_assert_eq!(COMPONENTS, 5);

    // dt scan: every grid in both modes
    let mut dt_scan = Vec::new();
    if !o.dt_scan.is_empty() {
        let mut order: Vec<usize> = (0..f.grids.len()).collect();
        order.sort_by(|&a, &b| f.grids[a].dt.total_cmp(&f.grids[b].dt));
        for g in order {
            let grid = &f.grids[g];
            for mode in [KineticMode::Exact, KineticMode::Sampled] {
                let mut cs = Vec::new();
                for h in [Helfand::Shear, Helfand::Bulk, Helfand::Heat] {
                    let (c, p) = helfand_coefficient(&ctx, grid, mode, h, &enskog)?;
                    if !(g == 0 && mode == o.mode) {
                        curves.push(curve(
                            h.name(),
                            &p,
                            grid.dt / f.t_e,
                            mode,
                            f.t_e,
                            ctx.prefactor(Some(h)),
                        ));
                    }
                    cs.push(c);
                }
                let heat_conductivity = cs.pop().expect("three");
                let bulk_viscosity = cs.pop().expect("three");
                let shear_viscosity = cs.pop().expect("three");
                dt_scan.push(ScanEntry {
                    dt: grid.dt / f.t_e,
                    dt_abs: grid.dt,
                    mode,
                    time_origins: grid.corr.points(),
                    shear_viscosity,
                    bulk_viscosity,
                    heat_conductivity,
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

    Ok(Analysis {
        n: f.n,
        nu: f.nu,
        box_size: f.box_size,
        temperature: f.temperature,
        mean_free_time: f.t_e,
        duration,
        duration_te,
        collisions: f.collisions,
        dt: primary.dt / f.t_e,
        dt_abs: primary.dt,
        mode: o.mode,
        trajectories: 1,
        time_origins: primary.corr.points(),
        diffusion_dt: d.dt / f.t_e,
        box_relaxation_time: box_relaxation_te,
        diffusion_plateau_window: diffusion_plateau_window(box_relaxation_te),
        diffusion_halves,
        momentum: f.momentum,
        diffusion,
        shear_viscosity: shear,
        bulk_viscosity: bulk,
        heat_conductivity: heat,
        pressure,
        components,
        dt_scan,
        curves,
    })
}
