//! The one convergence rule of every transport coefficient (D, η, ζ, λ, and each of their
//! kinetic, collisional and cross parts): where the slope of its mean-square increment against
//! lag has levelled off, the window systematic, and what is reported when it has not.
//!
//! # The rule
//!
//! 1. **Candidate windows** `[a_k, 4 a_k]` with `a_k = 5 t_E · √2^k` (k = 0, 1, …), as long as
//!    `4 a_k` ≤ the longest usable lag `B_max = min(duration / 10, longest lag)` (the cap at a
//!    tenth of the run keeps ≥ 10 independent windows per lag, so the jackknife error means
//!    something). 5 t_E is past the kinetic (Enskog) decay e^(−t/t_E) of every correlation. The
//!    slope over each window (least squares over the lags inside) is the *local slope*; its
//!    standard error and the standard error of every difference of two local slopes come from
//!    the same jackknife replicates (within a recording) or trajectories (combined), so their
//!    strong correlation is accounted for.
//! 2. **Finite-box cut-off**: in 2D the velocity, stress and heat-flux correlations have t⁻¹
//!    tails, so the local slope grows like ln t until the periodic box cuts them off at a few box
//!    relaxation times τ_box ([`box_relaxation_time`](crate::box_relaxation_time)). When at least
//!    [`PLATEAU_MIN_WINDOWS`] candidates start at or after `3 τ_box`, only those may start the
//!    plateau (the data cannot overrule a known bias they are too noisy to see); otherwise every
//!    candidate may, and a note says the box cut-off was not reached.
//! 3. **Slope stability**: the plateau starts at the earliest eligible candidate k* whose local
//!    slope agrees with that of every later candidate, with at least [`PLATEAU_MIN_WINDOWS`]
//!    candidates from k* on (a plateau spans at least [a*, 8 a*]). "Agrees" is one test at a
//!    stated false-alarm rate: each of the m differences to the later windows, over the
//!    standard error of that difference, is within Student's t critical value at
//!    [`PLATEAU_FAMILY_ALPHA`]/m (two-sided) with n − 1 degrees of freedom, n the replicates
//!    (blocks or trajectories): a Bonferroni bound, so a true plateau's start is rejected with
//!    probability ≤ 5 % whatever m (measured 3–5 %, VALIDATION.md "Chance rejections"; the
//!    earlier "every |z| ≤ 2" rejected 9–12 % at m = 2). The value is the slope over [a*, 4 a*]
//!    (the most precise window of the plateau).
//! 4. **Window systematic**: half the range of the local slopes of the plateau's windows that
//!    are at most twice as noisy as the chosen one (a noisier window's deviation is its own
//!    noise), added in quadrature to the statistical error.
//! 5. **No plateau**: when no candidate qualifies, the status is `no_plateau`, the value is
//!    `null` (NaN in Rust: [`fit`](crate::fit) leaves such points out, with a note), and the
//!    largest lag reached is given with a bound: for a rising slope (the t⁻¹ tails) a lower
//!    bound, max_k (s_k − 2σ_k); for a falling one an upper bound, min_k (s_k + 2σ_k).
//! 6. **Solid** (D only): when the MSD grows by less than a factor [`SOLID_MSD_GROWTH`] over
//!    the last factor 16 in lag (a fluid's grows ≈ 16-fold), the disks are caged: D is reported
//!    as `solid` (no diffusion, value `null`) with the MSD's bound.
//! 7. **Parts**: the kinetic, collisional and cross parts are fitted over the total's window (so
//!    they add up to it), with their own window systematic; a part whose local slope moves
//!    over the plateau beyond the same family-wise critical value gets a note.
//!
//! A window given by the user (`--fit-window`) is used as given (`fixed_window`), and the
//! automatic choice is computed beside it.

use crate::window::AUTO_FIT_RUN_FRACTION;
use serde::{Deserialize, Serialize};

/// Start of the first candidate window, in t_E.
pub const PLATEAU_FROM_TE: f64 = 5.0;
/// Ratio of successive candidate starts.
pub const PLATEAU_STEP: f64 = std::f64::consts::SQRT_2;
/// Every candidate window is [a, PLATEAU_WIDTH · a].
pub const PLATEAU_WIDTH: f64 = 4.0;
/// The bounds of a coefficient without a plateau are this many standard errors from a local
/// slope (step 5).
pub const PLATEAU_Z: f64 = 2.0;
/// The family-wise false-alarm rate of the slope-stability test (step 3): the probability that
/// a true plateau's start is rejected, at most.
pub const PLATEAU_FAMILY_ALPHA: f64 = 0.05;
/// The fewest candidate windows a plateau spans.
pub const PLATEAU_MIN_WINDOWS: usize = 3;
/// The plateau may start only from this many box relaxation times on, when the run reaches it.
pub const PLATEAU_BOX_TIMES: f64 = 3.0;
/// D is `solid` when the MSD grows by less than this factor over the last factor 16 in lag.
pub const SOLID_MSD_GROWTH: f64 = 2.0;
/// The lag ratio of the MSD growth test.
pub const SOLID_LAG_RATIO: f64 = 16.0;

/// What the rule found for one coefficient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The local slope has levelled off: the value is the plateau's.
    Plateau,
    /// The local slope never levelled off within the lags reached: no value (`null`).
    NoPlateau,
    /// D of a solid: the MSD is bounded, no diffusion (`null`).
    Solid,
    /// The user's window, taken as given (the automatic choice is beside it).
    FixedWindow,
    /// A result written before the rule existed (read from an old file).
    #[default]
    NotChecked,
}

impl Status {
    /// The status as written in the JSON (`plateau`, `no_plateau`, …).
    pub fn name(self) -> &'static str {
        match self {
            Status::Plateau => "plateau",
            Status::NoPlateau => "no_plateau",
            Status::Solid => "solid",
            Status::FixedWindow => "fixed_window",
            Status::NotChecked => "not_checked",
        }
    }

    /// Whether the status carries a value (plateau or a user's window).
    pub fn has_value(self) -> bool {
        matches!(
            self,
            Status::Plateau | Status::FixedWindow | Status::NotChecked
        )
    }
}

/// The slope of one candidate window, in coefficient units (the prefactor applied): total and
/// parts (`cross` = the 2⟨ΔG_K ΔG_C⟩ part), with the total's standard error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocalSlope {
    /// The window [A, B], t_E.
    #[serde(rename = "window")]
    pub window_te: [f64; 2],
    /// The slope of the total (NaN, `null` in JSON, when the window gives none).
    #[serde(with = "nullable")]
    pub value: f64,
    /// Its standard error (jackknife within a recording, over trajectories when combined).
    pub stderr: Option<f64>,
    /// The kinetic–kinetic part.
    #[serde(with = "nullable")]
    pub kinetic: f64,
    /// The collisional–collisional part.
    #[serde(with = "nullable")]
    pub collisional: f64,
    /// The cross part 2⟨ΔG_K ΔG_C⟩.
    #[serde(with = "nullable")]
    pub cross: f64,
    /// The lags inside the window (of one recording's lag grid; combined, the fewest any
    /// trajectory has there). `None` in files written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lags: Option<usize>,
}

impl LocalSlope {
    pub(crate) fn parts(&self) -> [f64; 4] {
        [self.value, self.kinetic, self.collisional, self.cross]
    }
}

/// The automatic choice, reported beside a user's window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AutomaticChoice {
    /// What the rule found.
    pub status: Status,
    /// The window it would have fitted, t_E (`None` without a plateau).
    #[serde(rename = "fit_window")]
    pub fit_window_te: Option<[f64; 2]>,
    /// The value it would have given (NaN without one).
    #[serde(with = "nullable")]
    pub value: f64,
    /// Its standard error.
    pub stderr: Option<f64>,
}

/// Everything the rule looked at and decided, for one coefficient (JSON `convergence`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Convergence {
    /// The candidate windows and their local slopes, in order.
    pub windows: Vec<LocalSlope>,
    /// Index into `windows` of the plateau's first window (status `plateau`).
    pub plateau_from: Option<usize>,
    /// 3 τ_box in t_E: the finite-box cut-off.
    #[serde(rename = "box_cutoff")]
    pub box_cutoff_te: f64,
    /// Whether at least [`PLATEAU_MIN_WINDOWS`] candidates start after the box cut-off.
    pub box_cutoff_reached: bool,
    /// The end of the last candidate window, in t_E (the largest lag the rule used).
    #[serde(rename = "largest_lag")]
    pub largest_lag_te: f64,
    /// The statistical standard error of the value (before the window systematic).
    pub statistical_stderr: Option<f64>,
    /// Half the range of the plateau's local slopes (see the module docs).
    pub window_systematic: Option<f64>,
    /// No plateau, rising slope: the coefficient is at least this (2σ).
    pub lower_bound: Option<f64>,
    /// No plateau, falling slope: the coefficient is at most this (2σ).
    pub upper_bound: Option<f64>,
    /// D only: MSD(τ)/MSD(τ/16) at the largest lag τ of the solid test.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub msd_growth: Option<f64>,
    /// D only: the largest MSD of the solid test, σ².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub msd_bound: Option<f64>,
    /// With a user's window: what the rule would have chosen.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub automatic: Option<AutomaticChoice>,
    /// Every choice, one line each.
    pub notes: Vec<String>,
}

/// f64 that is written `null` when not finite and read back as NaN from `null`.
pub(crate) mod nullable {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// The starts a_k = 5 t_E · √2^k of every candidate window, k = 0, 1, … (unbounded): the one
/// enumeration of the grid, so that the windows fitted and the run lengths planned for them
/// carry the same round-off.
fn candidate_starts() -> impl Iterator<Item = f64> {
    std::iter::successors(Some(PLATEAU_FROM_TE), |a| Some(a * PLATEAU_STEP))
}

/// The candidate windows in t_E for a longest usable lag `b_max_te`.
pub fn candidate_windows(b_max_te: f64) -> Vec<[f64; 2]> {
    candidate_starts()
        .take_while(|&a| PLATEAU_WIDTH * a <= b_max_te * (1.0 + 1e-9))
        .map(|a| [a, PLATEAU_WIDTH * a])
        .collect()
}

/// Whether a candidate window starting at `start_te` may start the plateau once the run reaches
/// the box cut-off `box_cutoff_te` (module docs, step 2).
fn eligible(start_te: f64, box_cutoff_te: f64) -> bool {
    start_te >= box_cutoff_te * (1.0 - 1e-9)
}

/// The index of the first of `windows` that may start the plateau past the box cut-off
/// (`windows.len()` when none may); the rule reaches the cut-off when at least
/// [`PLATEAU_MIN_WINDOWS`] windows from it on are candidates.
pub fn first_eligible(windows_te: &[[f64; 2]], box_cutoff_te: f64) -> usize {
    windows_te
        .iter()
        .position(|w| eligible(w[0], box_cutoff_te))
        .unwrap_or(windows_te.len())
}

/// The end 4 a, in t_E, of the last of the first [`PLATEAU_MIN_WINDOWS`] candidates on the grid
/// a_k that start at or after the box cut-off `box_cutoff_te`: the longest usable lag the rule
/// needs to reach the cut-off (≥ 40 t_E, the end of the third window from 5 t_E).
fn reach_from_cutoff_te(box_cutoff_te: f64) -> f64 {
    if box_cutoff_te.is_nan() {
        return f64::NAN;
    }
    candidate_starts()
        .filter(|&a| eligible(a, box_cutoff_te))
        .nth(PLATEAU_MIN_WINDOWS - 1)
        .map_or(f64::INFINITY, |a| PLATEAU_WIDTH * a)
}

/// The longest usable lag, in t_E, at which the rule reaches its finite-box cut-off
/// [`PLATEAU_BOX_TIMES`] · τ_box with [`PLATEAU_MIN_WINDOWS`] candidate windows, on the actual
/// grid a_k = 5 t_E · √2^k: between 24 and 34 τ_box (the first eligible a lies in
/// [3 τ_box, 3√2 τ_box)), and at least 40 t_E. The correlators' lags
/// ([`plateau_max_lag`](crate::plateau_max_lag)) and the sweep's `auto` run length (a tenth of
/// the run is the longest usable lag, [`AUTO_FIT_RUN_FRACTION`](crate::AUTO_FIT_RUN_FRACTION))
/// are both this, so neither can fall short of the rule.
pub fn plateau_reach_te(box_relaxation_te: f64) -> f64 {
    reach_from_cutoff_te(PLATEAU_BOX_TIMES * box_relaxation_te)
}

/// How replicates turn into a standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Spread {
    /// Jackknife replicates (leave one block out): √((n−1)/n Σ (r − r̄)²).
    Jackknife,
    /// Independent trajectories: the standard error of their mean, √(Σ (x − x̄)² / (n(n−1))).
    Independent,
}

/// The local slopes of the candidate windows: the central values and the replicates, each
/// `[total, kinetic, collisional, cross]` per window.
pub(crate) struct SlopeTable {
    pub windows_te: Vec<[f64; 2]>,
    /// The lags inside each window (`None` where unknown: combined files written before).
    pub lags: Vec<Option<usize>>,
    pub center: Vec<[f64; 4]>,
    pub replicates: Vec<Vec<[f64; 4]>>,
    pub spread: Spread,
}

impl SlopeTable {
    /// The standard error of a scalar g of the per-window slopes.
    pub fn se(&self, g: impl Fn(&[[f64; 4]]) -> f64) -> Option<f64> {
        let n = self.replicates.len();
        if n < 2 {
            return None;
        }
        let v: Vec<f64> = self.replicates.iter().map(|r| g(r)).collect();
        if v.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let ss: f64 = v.iter().map(|x| (x - mean) * (x - mean)).sum();
        let nf = n as f64;
        let var = match self.spread {
            Spread::Jackknife => (nf - 1.0) / nf * ss,
            Spread::Independent => ss / (nf * (nf - 1.0)),
        };
        Some(var.sqrt())
    }

    fn se_of(&self, k: usize, p: usize) -> Option<f64> {
        self.se(|r| r[k][p])
    }

    fn se_diff(&self, j: usize, k: usize, p: usize) -> Option<f64> {
        self.se(|r| r[j][p] - r[k][p])
    }

    /// The critical |difference| / standard error of the slope-stability test with `m` later
    /// windows (step 3): Student's t at PLATEAU_FAMILY_ALPHA / m, n − 1 degrees of freedom.
    pub fn stability_critical(&self, m: usize) -> f64 {
        let dof = (self.replicates.len().max(2) - 1) as f64;
        crate::stats::student_critical(PLATEAU_FAMILY_ALPHA / m.max(1) as f64, dof)
    }

    pub fn local_slopes(&self) -> Vec<LocalSlope> {
        (0..self.windows_te.len())
            .map(|k| LocalSlope {
                window_te: self.windows_te[k],
                value: self.center[k][0],
                stderr: self.se_of(k, 0),
                kinetic: self.center[k][1],
                collisional: self.center[k][2],
                cross: self.center[k][3],
                lags: self.lags.get(k).copied().flatten(),
            })
            .collect()
    }
}

/// The rule's decision for one coefficient.
#[derive(Debug, Clone)]
pub(crate) struct Decision {
    pub status: Status,
    /// The window of the value (plateau).
    pub window_te: Option<[f64; 2]>,
    /// value and parts (NaN without a plateau).
    pub value: [f64; 4],
    /// total errors (statistical ⊕ systematic), per part.
    pub stderr: [Option<f64>; 4],
    pub convergence: Convergence,
}

fn fmt_w(w: [f64; 2]) -> String {
    format!("[{:.1}, {:.1}] t_E", w[0], w[1])
}

/// Applies the rule (module docs, steps 1–5 and 7) to a table of candidate local slopes.
/// `label` names the coefficient in the notes; `b_max_te` is the longest usable lag.
pub(crate) fn decide(
    table: &SlopeTable,
    label: &str,
    box_cutoff_te: f64,
    b_max_te: f64,
) -> Decision {
    let n = table.windows_te.len();
    let mut conv = Convergence {
        windows: table.local_slopes(),
        box_cutoff_te,
        largest_lag_te: table.windows_te.last().map_or(b_max_te, |w| w[1]),
        ..Convergence::default()
    };
    let usable = |k: usize| table.center[k][0].is_finite() && table.se_of(k, 0).is_some();
    let nan = [f64::NAN; 4];
    let no_plateau = |conv: &mut Convergence, why: String| {
        conv.notes.push(why);
        Decision {
            status: Status::NoPlateau,
            window_te: None,
            value: nan,
            stderr: [None; 4],
            convergence: conv.clone(),
        }
    };
    if n < PLATEAU_MIN_WINDOWS || (0..n).any(|k| !usable(k)) {
        let why = if n < PLATEAU_MIN_WINDOWS {
            format!(
                "{label}: no plateau test: {n} candidate window(s) [a, 4a] from {PLATEAU_FROM_TE} t_E fit below the longest usable lag {b_max_te:.1} t_E (a tenth of the run, or --max-lag); the rule needs {PLATEAU_MIN_WINDOWS}, i.e. lags to {:.1} t_E and a run {:.0} t_E long",
                reach_from_cutoff_te(0.0),
                reach_from_cutoff_te(0.0) / AUTO_FIT_RUN_FRACTION,
            )
        } else {
            format!("{label}: no plateau test: a candidate window has no slope or no error bar (too few lags or blocks)")
        };
        bound(table, &mut conv);
        return no_plateau(&mut conv, why);
    }
    // step 2: the box cut-off
    let first_after_box = first_eligible(&table.windows_te, box_cutoff_te);
    conv.box_cutoff_reached = n - first_after_box >= PLATEAU_MIN_WINDOWS;
    let k_min = if conv.box_cutoff_reached {
        if first_after_box > 0 {
            conv.notes.push(format!(
                "{label}: the plateau may start only from the box cut-off 3 τ_box = {box_cutoff_te:.1} t_E on (the 2D t⁻¹ tails raise the slope until then): {first_after_box} earlier window(s) not eligible"
            ));
        }
        first_after_box
    } else {
        conv.notes.push(format!(
            "{label}: the run does not reach the box cut-off 3 τ_box = {box_cutoff_te:.1} t_E with {PLATEAU_MIN_WINDOWS} windows (lags to {:.0} t_E, a run of {:.0} t_E): earlier windows are accepted where the slope is flat within its errors, a slower rise cannot be excluded",
            reach_from_cutoff_te(box_cutoff_te),
            reach_from_cutoff_te(box_cutoff_te) / AUTO_FIT_RUN_FRACTION
        ));
        0
    };
    // step 3: slope stability
    let critical = |k: usize| table.stability_critical(n - 1 - k);
    let disagreement = |k: usize, p: usize| -> Option<(usize, f64)> {
        let crit = critical(k);
        (k + 1..n)
            .filter_map(|j| {
                let d = table.center[j][p] - table.center[k][p];
                let se = table.se_diff(j, k, p)?;
                (d.abs() > crit * se).then_some((j, d / se))
            })
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    };
    let mut rejected: Vec<String> = Vec::new();
    let mut start = None;
    for k in k_min..=n.saturating_sub(PLATEAU_MIN_WINDOWS) {
        match disagreement(k, 0) {
            None => {
                start = Some(k);
                break;
            }
            Some((j, z)) => rejected.push(format!(
                "{} differs from {} by {z:+.1}σ (critical {:.2}σ)",
                fmt_w(table.windows_te[k]),
                fmt_w(table.windows_te[j]),
                critical(k)
            )),
        }
    }
    let Some(k) = start else {
        bound(table, &mut conv);
        let why = format!(
            "{label}: no plateau up to {:.1} t_E: every eligible start disagrees with a later window beyond the critical value of a family-wise {:.0} % test ({}); {}",
            conv.largest_lag_te,
            100.0 * PLATEAU_FAMILY_ALPHA,
            rejected.join("; "),
            match (conv.lower_bound, conv.upper_bound) {
                (Some(l), _) => format!("the slope still rises: {label} ≥ {l:.5} (2σ)"),
                (_, Some(u)) => format!("the slope still falls: {label} ≤ {u:.5} (2σ)"),
                _ => String::new(),
            }
        );
        return no_plateau(&mut conv, why);
    };
    conv.plateau_from = Some(k);
    if !rejected.is_empty() {
        conv.notes.push(format!(
            "{label}: {} earlier start(s) rejected: {}",
            rejected.len(),
            rejected.join("; ")
        ));
    }
    // step 4: the window systematic over the plateau's windows at most twice as noisy
    let se_k = table.se_of(k, 0).unwrap_or(0.0);
    let close: Vec<usize> = (k..n)
        .filter(|&j| table.se_of(j, 0).is_some_and(|s| s <= 2.0 * se_k))
        .collect();
    let mut value = [0.0; 4];
    let mut stderr = [None; 4];
    let mut systematic = [0.0; 4];
    for p in 0..4 {
        value[p] = table.center[k][p];
        let (lo, hi) = close
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &j| {
                (l.min(table.center[j][p]), h.max(table.center[j][p]))
            });
        systematic[p] = 0.5 * (hi - lo);
        stderr[p] = table
            .se_of(k, p)
            .map(|s| (s * s + systematic[p] * systematic[p]).sqrt());
    }
    conv.statistical_stderr = table.se_of(k, 0);
    conv.window_systematic = Some(systematic[0]);
    conv.notes.push(format!(
        "{label}: plateau from {:.1} t_E: the slope over {} agrees with every later window up to {:.1} t_E ({} windows) within {:.2}σ (Student's t, {} dof, family-wise {:.0} % over {} differences); value over {}, window systematic ±{:.5} (half the range over the {} plateau window(s) at most twice as noisy) added in quadrature to the statistical ±{:.5}",
        table.windows_te[k][0],
        fmt_w(table.windows_te[k]),
        conv.largest_lag_te,
        n - k,
        critical(k),
        table.replicates.len().max(2) - 1,
        100.0 * PLATEAU_FAMILY_ALPHA,
        n - 1 - k,
        fmt_w(table.windows_te[k]),
        systematic[0],
        close.len(),
        se_k
    ));
    // step 7: the parts
    for (p, name) in [(1, "kinetic"), (2, "collisional"), (3, "cross")] {
        if let Some((j, z)) = disagreement(k, p) {
            conv.notes.push(format!(
                "{label}: its {name} part has not levelled off: its slope over {} differs from {} by {z:+.1}σ (the parts are reported over the total's window; they may trade off)",
                fmt_w(table.windows_te[k]),
                fmt_w(table.windows_te[j])
            ));
        }
    }
    Decision {
        status: Status::Plateau,
        window_te: Some(table.windows_te[k]),
        value,
        stderr,
        convergence: conv,
    }
}

/// The bound of a coefficient without a plateau (module docs, step 5).
fn bound(table: &SlopeTable, conv: &mut Convergence) {
    let ok: Vec<(f64, f64)> = (0..table.windows_te.len())
        .filter_map(|k| {
            let v = table.center[k][0];
            let s = table.se_of(k, 0)?;
            v.is_finite().then_some((v, s))
        })
        .collect();
    if ok.len() < 2 {
        return;
    }
    let rising = ok[ok.len() - 1].0 >= ok[0].0;
    if rising {
        conv.lower_bound = ok.iter().map(|(v, s)| v - PLATEAU_Z * s).reduce(f64::max);
    } else {
        conv.upper_bound = ok.iter().map(|(v, s)| v + PLATEAU_Z * s).reduce(f64::min);
    }
}

/// The MSD growth test of a solid (module docs, step 6): MSD(τ)/MSD(τ/16) with τ the largest lag
/// of `lags` ≤ `tau_max`, and the largest MSD up to τ. `None` when the lags do not span the ratio.
pub(crate) fn msd_growth(lags: &[f64], msd: &[f64], tau_max: f64) -> Option<(f64, f64)> {
    let hi = (0..lags.len())
        .rev()
        .find(|&i| lags[i] <= tau_max * (1.0 + 1e-9) && msd[i].is_finite())?;
    let target = lags[hi] / SOLID_LAG_RATIO;
    let lo = (0..hi).rev().find(|&i| lags[i] <= target * (1.0 + 1e-9))?;
    if msd[lo] <= 0.0 {
        return None;
    }
    let bound = msd[..=hi].iter().copied().fold(0.0, f64::max);
    Some((msd[hi] / msd[lo], bound))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 + Box–Muller.
    struct Noise(u64);
    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        }
    }

    /// A table of local slopes of a moment whose true local slope is `slope(a)` over the window
    /// starting at a, with independent-trajectory noise of relative size `noise · √(a/5)` (the
    /// noise of a Helfand slope grows like √lag), `k` trajectories, correlated between
    /// overlapping windows through a random walk in ln a (as real overlapping windows are).
    fn table(
        slope: impl Fn(f64) -> f64,
        noise: f64,
        k: usize,
        b_max: f64,
        seed: u64,
    ) -> SlopeTable {
        let windows = candidate_windows(b_max);
        let mut rng = Noise(seed);
        let replicates: Vec<Vec<[f64; 4]>> = (0..k)
            .map(|_| {
                let mut walk = 0.0;
                windows
                    .iter()
                    .map(|w| {
                        // correlated: each window shares most of its noise with the previous
                        walk = 0.8 * walk + 0.6 * rng.gauss();
                        let s = slope(w[0]) * (1.0 + noise * (w[0] / 5.0).sqrt() * walk);
                        [s, 0.5 * s, 0.5 * s, 0.0]
                    })
                    .collect()
            })
            .collect();
        let center = (0..windows.len())
            .map(|i| {
                let mut c = [0.0; 4];
                for r in &replicates {
                    for p in 0..4 {
                        c[p] += r[i][p] / k as f64;
                    }
                }
                c
            })
            .collect();
        SlopeTable {
            lags: vec![Some(10); windows.len()],
            windows_te: windows,
            center,
            replicates,
            spread: Spread::Independent,
        }
    }

    #[test]
    fn candidate_windows_step_by_root_two_below_the_longest_lag() {
        let w = candidate_windows(100.0);
        assert_eq!(w[0], [5.0, 20.0]);
        assert!((w[1][0] - 5.0 * 2f64.sqrt()).abs() < 1e-12);
        assert!(w.iter().all(|w| w[1] <= 100.0 + 1e-9 && w[1] == 4.0 * w[0]));
        assert_eq!(w.len(), 5); // 5, 7.1, 10, 14.1, 20 → ends 20 … 80; 28.3·4 > 100
        assert!(candidate_windows(19.0).is_empty());
    }

    /// A ln t rise that never levels off, measured precisely: no plateau, value NaN, and a lower
    /// bound below the true slope at the largest lag.
    #[test]
    fn a_logarithmic_rise_that_never_levels_has_no_plateau() {
        for seed in 1..=5u64 {
            let slope = |a: f64| 1.0 + 0.1 * (a / 5.0).ln();
            let t = table(slope, 0.004, 32, 2000.0, seed);
            let d = decide(&t, "eta", 1e9, 2000.0);
            assert_eq!(
                d.status,
                Status::NoPlateau,
                "seed {seed}: {:?}",
                d.convergence.notes
            );
            assert!(d.value[0].is_nan() && d.stderr[0].is_none(), "seed {seed}");
            let lb = d.convergence.lower_bound.unwrap();
            let last = *t.windows_te.last().unwrap();
            assert!(
                lb < slope(last[0]) && lb > slope(5.0),
                "seed {seed}: bound {lb}"
            );
            assert!(d.convergence.upper_bound.is_none());
        }
    }

    /// A rise that levels off at 1.5 from ~40 t_E on: a plateau, found after the rise, whose value
    /// covers the true one within its error bar.
    #[test]
    fn a_rise_that_levels_off_gives_its_plateau() {
        let mut pulls = Vec::new();
        for seed in 1..=20u64 {
            let slope = |a: f64| 1.5 - 0.5 * (-a / 8.0).exp();
            let t = table(slope, 0.01, 32, 2000.0, seed);
            let d = decide(&t, "eta", 1e9, 2000.0);
            assert_eq!(
                d.status,
                Status::Plateau,
                "seed {seed}: {:?}",
                d.convergence.notes
            );
            let w = d.window_te.unwrap();
            assert!(w[0] >= 14.0, "seed {seed}: plateau from {w:?}");
            let se = d.stderr[0].unwrap();
            assert!(se >= d.convergence.statistical_stderr.unwrap());
            pulls.push((d.value[0] - 1.5) / se);
            // the parts share the window and add up
            let parts = d.value[1] + d.value[2] + d.value[3];
            assert!((parts - d.value[0]).abs() < 1e-12, "seed {seed}");
        }
        let bad = pulls.iter().filter(|p| p.abs() > 3.0).count();
        assert!(bad <= 1, "pulls {pulls:?}");
    }

    /// The box cut-off: a flat slope is taken only from 3 τ_box on when the run reaches it, and
    /// from the first window when it does not (with a note).
    #[test]
    fn the_box_cut_off_limits_the_start_when_reached() {
        let t = table(|_| 2.0, 0.01, 32, 2000.0, 3);
        let d = decide(&t, "D", 60.0, 2000.0);
        assert_eq!(d.status, Status::Plateau);
        assert!(d.window_te.unwrap()[0] >= 60.0 - 1e-9, "{:?}", d.window_te);
        assert!(d.convergence.box_cutoff_reached);
        let d = decide(&t, "D", 600.0, 2000.0);
        assert!(!d.convergence.box_cutoff_reached);
        assert_eq!(d.window_te.unwrap()[0], 5.0);
        assert!(d.convergence.notes[0].contains("does not reach the box cut-off"));
    }

    /// plateau_reach_te is where the rule itself (decide, on a flat slope) first reaches the box
    /// cut-off: a longest usable lag of exactly the reach gives PLATEAU_MIN_WINDOWS eligible
    /// windows, the last ending there; 1 % less gives one fewer, over τ_box from 0.1 to 5000
    /// t_E (both sides of the first window's 5 t_E, cut-offs on and between grid points).
    #[test]
    fn the_plateau_reach_is_where_the_rule_reaches_the_box_cut_off() {
        let mut taus: Vec<f64> = (0..60).map(|i| 0.1 * 1.2f64.powi(i)).collect();
        // cut-offs exactly on the grid: 3 τ_box = 5 · √2^k
        taus.extend((0..12).map(|k| PLATEAU_FROM_TE * PLATEAU_STEP.powi(k) / PLATEAU_BOX_TIMES));
        for (i, &tau) in taus.iter().enumerate() {
            let reach = plateau_reach_te(tau);
            let cutoff = PLATEAU_BOX_TIMES * tau;
            // noiseless: every window agrees, so the plateau starts at the first eligible one
            let t = table(|_| 2.0, 0.0, 4, reach, 7 + i as u64);
            assert_eq!(t.windows_te.last().unwrap()[1], reach, "tau {tau}");
            let d = decide(&t, "D", cutoff, reach);
            let first = first_eligible(&t.windows_te, cutoff);
            assert_eq!(
                t.windows_te.len() - first,
                PLATEAU_MIN_WINDOWS,
                "tau {tau}: {:?}",
                t.windows_te
            );
            if cutoff > PLATEAU_FROM_TE {
                // the cut-off is reached: the plateau starts past it
                assert!(d.convergence.box_cutoff_reached, "tau {tau}");
                assert_eq!(d.window_te, Some(t.windows_te[first]), "tau {tau}");
                assert!(t.windows_te[first][0] >= cutoff * (1.0 - 1e-9), "tau {tau}");
                assert!(
                    first == 0 || t.windows_te[first - 1][0] < cutoff,
                    "tau {tau}"
                );
                assert!(
                    reach >= 8.0 * cutoff * (1.0 - 1e-9) && reach < 8.0 * PLATEAU_STEP * cutoff,
                    "tau {tau}: reach {reach}"
                );
            } else {
                assert!((reach - 40.0).abs() < 1e-9, "tau {tau}: reach {reach}");
            }
            let t = table(|_| 2.0, 0.0, 4, 0.99 * reach, 7 + i as u64);
            let d = decide(&t, "D", cutoff, 0.99 * reach);
            assert!(!d.convergence.box_cutoff_reached, "tau {tau}");
        }
        assert!(plateau_reach_te(f64::NAN).is_nan());
    }

    #[test]
    fn too_few_windows_is_no_plateau_with_the_run_length_it_needs() {
        let t = table(|_| 2.0, 0.01, 32, 30.0, 3);
        let d = decide(&t, "lambda", 1e9, 30.0);
        assert_eq!(d.status, Status::NoPlateau);
        assert!(
            d.convergence.notes[0].contains("needs 3"),
            "{:?}",
            d.convergence.notes
        );
    }

    #[test]
    fn bounded_and_linear_msd_growth() {
        let lags: Vec<f64> = (1..=200).map(|i| i as f64).collect();
        let linear: Vec<f64> = lags.iter().map(|t| 0.01 * t).collect();
        let caged: Vec<f64> = lags.iter().map(|t| 0.02 * (1.0 - (-t).exp())).collect();
        let (g, _) = msd_growth(&lags, &linear, 160.0).unwrap();
        assert!((g - 16.0).abs() < 1e-9);
        let (g, b) = msd_growth(&lags, &caged, 160.0).unwrap();
        assert!(g < 1.01 && (b - 0.02).abs() < 1e-3);
        assert!(msd_growth(&lags, &linear, 10.0).is_none());
    }

    #[test]
    fn nan_is_written_null_and_read_back() {
        let s = LocalSlope {
            window_te: [5.0, 20.0],
            value: f64::NAN,
            stderr: None,
            kinetic: 1.0,
            collisional: f64::NAN,
            cross: 0.0,
            lags: Some(12),
        };
        let j = serde_json::to_string(&s).unwrap();
        assert!(j.contains(r#""value":null"#), "{j}");
        assert!(j.contains(r#""lags":12"#), "{j}");
        let back: LocalSlope = serde_json::from_str(&j).unwrap();
        assert!(back.value.is_nan() && back.kinetic == 1.0 && back.lags == Some(12));
        // a window written before the lag count was recorded is read without it
        let old = r#"{"window":[5.0,20.0],"value":1.0,"stderr":null,"kinetic":1.0,"collisional":0.0,"cross":0.0}"#;
        let back: LocalSlope = serde_json::from_str(old).unwrap();
        assert_eq!(back.lags, None);
        assert!(!serde_json::to_string(&back).unwrap().contains("lags"));
    }
}
