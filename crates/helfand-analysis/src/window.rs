//! The finite-box times of the fit-window policy: the box relaxation time, D's plateau window
//! (from theory, used to plan run lengths), and how far the correlators' lags must reach for the
//! convergence rule ([`convergence`](crate::convergence)). Used by the replay (to size the
//! correlators), the report and the sweep.

use helfand_engine::theory::{self, Enskog};

/// Start of the first candidate window of the convergence rule, in t_E (= [`PLATEAU_FROM_TE`](crate::convergence::PLATEAU_FROM_TE)).
pub const AUTO_FIT_FROM: f64 = 5.0;
/// End of the first candidate window of the convergence rule, in t_E: the shortest lags a
/// recording must fill for any automatic value.
pub const AUTO_FIT_TO: f64 = 20.0;
/// D's automatic window never starts before this lag, in t_E: the kinetic (Enskog) decay of the
/// velocity correlation, e^(−t/t_E) in the Enskog approximation, is over by then.
pub const AUTO_FIT_FROM_DIFFUSION: f64 = 10.0;
/// D's plateau window starts after this many box relaxation times (see [`box_relaxation_time`]).
pub const AUTO_FIT_DIFFUSION_BOX_TIMES: f64 = 3.0;
/// The candidate windows never reach past this fraction of the recording's duration.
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
/// least 10 B* fills the window. Dense states near
/// crystallization have slower, structural relaxation that τ_box does not cover: there the
/// report's [`SlopeHalves`](crate::SlopeHalves) check is the guide.
pub fn diffusion_plateau_window(box_relaxation_te: f64) -> [f64; 2] {
    let a = AUTO_FIT_FROM_DIFFUSION.max(AUTO_FIT_DIFFUSION_BOX_TIMES * box_relaxation_te);
    [a, 4.0 * a]
}

/// The longest lag in t_E of every correlator (D's positions and the Helfand moments):
/// `max_lag_te`, extended so that the convergence rule can reach its finite-box cut-off:
/// [`plateau_reach_te`](crate::convergence::plateau_reach_te), the end of the last of the
/// first [`PLATEAU_MIN_WINDOWS`](crate::convergence::PLATEAU_MIN_WINDOWS) candidate windows
/// from 3 τ_box on, 24–34 τ_box on the rule's grid (a correlator's memory grows only with the
/// log of its longest lag; the lags a recording cannot fill cost nothing).
pub fn plateau_max_lag(max_lag_te: f64, box_relaxation_te: f64) -> f64 {
    max_lag_te.max(crate::convergence::plateau_reach_te(box_relaxation_te))
}

/// The longest lag of D's positions, in t_E: [`plateau_max_lag`], and at least the end of D's
/// plateau window [`diffusion_plateau_window`].
pub fn diffusion_max_lag(max_lag_te: f64, box_relaxation_te: f64) -> f64 {
    plateau_max_lag(max_lag_te, box_relaxation_te)
        .max(diffusion_plateau_window(box_relaxation_te)[1])
}
