//! What to compute: measurement interval Δt, kinetic mode, lag range, fit window, statistics.

use helfand_engine::theory::LudingParams;
use serde::{Deserialize, Serialize};

/// A time interval, in t_E or absolute: the engine's one type ([`helfand_engine::Interval`]).
pub use helfand_engine::Interval;

/// How the kinetic increment of a Helfand moment over one grid interval is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KineticMode {
    /// The time integral of the piecewise-constant rate between collisions (event-resolved).
    Exact,
    /// The paper's Eq. (11): the rate at the window start times Δt.
    Sampled,
}

impl KineticMode {
    /// The mode's name in options and JSON ("exact", "sampled").
    pub fn name(self) -> &'static str {
        match self {
            KineticMode::Exact => "exact",
            KineticMode::Sampled => "sampled",
        }
    }
}

impl std::fmt::Display for KineticMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for KineticMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "exact" => Ok(KineticMode::Exact),
            "sampled" => Ok(KineticMode::Sampled),
            other => Err(format!(
                "unknown mode '{other}' (expected exact or sampled)"
            )),
        }
    }
}

/// Options of an analysis. Times in units of t_E where the name ends in `_te`; an [`Interval`]
/// says its own unit. [`AnalysisOptions::default`] is the one place the defaults are written (the
/// CLI takes its defaults from it).
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisOptions {
    /// Grid interval Δt of the Helfand moments (η, ζ, λ). Default 0.1 t_E.
    pub dt: Interval,
    /// Kinetic increments of the headline coefficients. Both modes are always computed on every
    /// grid; this picks the one reported at top level. Default exact.
    pub mode: KineticMode,
    /// Further Δt values, each analysed in both modes (the paper's Fig. 7 study): η, ζ and λ,
    /// the coefficients of the Helfand moments; D and Z do not depend on Δt or the mode.
    pub dt_scan: Vec<Interval>,
    /// Fit window [A, B] in t_E, taken as given; `None`: the convergence rule
    /// ([`crate::convergence`]).
    pub fit_window_te: Option<[f64; 2]>,
    /// D's fit window [A, B] in t_E, overriding `fit_window_te` for D only; `None`:
    /// `fit_window_te`, else the convergence rule. D's lags reach at
    /// least B.
    pub diffusion_fit_window_te: Option<[f64; 2]>,
    /// Longest lag of the Helfand moments, in t_E (default 200; every correlator reaches at least
    /// [`crate::plateau_max_lag`]). Memory grows with log₂ of it.
    /// D's lags reach at least the end of its plateau window ([`crate::diffusion_max_lag`]).
    pub max_lag_te: f64,
    /// Lags per multiple-tau level of the Helfand moments (default 16: lags Δt·1..16, then
    /// every 2Δt up to 32Δt, every 4Δt up to 64Δt, …).
    pub points_per_level: usize,
    /// Grid interval of the unfolded positions for D, in t_E. `None` (default):
    /// [`DIFFUSION_DT_TE`], or A/2 when an explicit fit window [A, B] (D's own, else the common
    /// one) starts earlier than 2 [`DIFFUSION_DT_TE`] (at least B/8); see
    /// [`AnalysisOptions::effective_diffusion_dt_te`]. D averages over N disks, so few origins
    /// suffice, and each D grid point costs O(N · lags).
    pub diffusion_dt_te: Option<f64>,
    /// Lags per multiple-tau level for D (default 8).
    pub diffusion_points_per_level: usize,
    /// Minimum number of time blocks for the jackknife standard error within one recording
    /// (a long run ends with between this and twice this many). Default 16.
    pub blocks: usize,
    /// Parameters of Luding's g₂ᴸ for the second set of Enskog ratios.
    pub luding: LudingParams,
    /// The Green–Kubo cross-check ([`crate::greenkubo`]); `None` (default): not computed.
    pub green_kubo: Option<crate::greenkubo::GreenKuboOptions>,
}

/// Default grid interval of D's positions, in t_E.
pub const DIFFUSION_DT_TE: f64 = 2.0;

impl AnalysisOptions {
    /// The grid interval of D's positions in t_E (see [`AnalysisOptions::diffusion_dt_te`]).
    pub fn effective_diffusion_dt_te(&self) -> f64 {
        match (
            self.diffusion_dt_te,
            self.diffusion_fit_window_te.or(self.fit_window_te),
        ) {
            (Some(d), _) => d,
            (None, Some([a, b])) => {
                let d = if a > 0.0 { 0.5 * a } else { b / 8.0 };
                d.max(b / 8.0).min(DIFFUSION_DT_TE)
            }
            (None, None) => DIFFUSION_DT_TE,
        }
    }
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            dt: Interval::EnskogTimes(0.1),
            mode: KineticMode::Exact,
            dt_scan: Vec::new(),
            fit_window_te: None,
            diffusion_fit_window_te: None,
            max_lag_te: 200.0,
            points_per_level: 16,
            diffusion_dt_te: None,
            diffusion_points_per_level: 8,
            blocks: 16,
            luding: LudingParams::default(),
            green_kubo: None,
        }
    }
}
