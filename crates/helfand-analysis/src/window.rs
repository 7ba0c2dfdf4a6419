//! The fit-window policy: where the slope of each mean-square increment is fitted when the user
//! gives no window, and how far D's lags must reach for it. Used by the replay (to size D's
//! correlator) and by the report (to fit).

use helfand_engine::theory::{self, Enskog};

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
/// report's [`SlopeHalves`](crate::SlopeHalves) check is the guide.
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
/// [`diffusion_plateau_window`], with B capped like the other windows (duration/10, max_lag_te,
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

/// The longest lag of D's positions, in t_E: `max_lag_te`, extended to the end of D's plateau window
/// (the D correlator's memory grows only with the log of it).
pub fn diffusion_max_lag(max_lag_te: f64, box_relaxation_te: f64) -> f64 {
    max_lag_te.max(diffusion_plateau_window(box_relaxation_te)[1])
}
