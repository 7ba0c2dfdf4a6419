//! The fits of a sweep summary: which points each fit takes, over which range and why, and the
//! [`helfand_analysis::fit`] numerics on them.

use crate::sweep::{StateSummary, Summary};
use helfand_analysis::fit::{self, Fit, FitPoint};
use helfand_analysis::Transport;
use serde::Serialize;
use std::f64::consts::PI;

/// Eq. 32 is fitted over 0 < ν ≤ this (the paper's Table I range).
pub const CUBIC_NU_MAX: f64 = 0.5;
/// Eq. 33's dense range starts here: below it η/η_E − 1 is the ≲ 10 % low-density deviation,
/// not the divergence (the paper's Fig. 6 shows the dense region only).
pub const POLE_NU_FROM: f64 = 0.55;
/// … and ends here: denser states are past the liquid–hexatic coexistence (ν ≈ 0.70–0.72),
/// where the fluid branch the pole describes ends.
pub const POLE_NU_TO: f64 = 0.72;
/// When fewer than 3 states lie in [`POLE_NU_FROM`], [`POLE_NU_TO`], the range is moved down to
/// take the 3 densest states from here on (with a note), when there are 3.
pub const POLE_NU_FALLBACK_FROM: f64 = 0.4;
/// D(N) is studied at this ν (the paper's Fig. 4).
pub const SIZE_STUDY_NU: f64 = 0.5;
/// The paper's N₀ of Fig. 4.
pub const PAPER_N0: f64 = 900.0;
/// Eq. 33 is refitted with the dense range ending at each of these ν (all N ≥ 625 together):
/// a pole fitted to points that end below it moves with the end of the range, and REPRODUCTION.md
/// shows by how much (ν_η is set by the range when it moves by more than its error).
pub const POLE_RANGE_ENDS: [f64; 3] = [0.68, 0.70, 0.72];

/// One fit of the sweep: what it fits, over which points, and its result or why there is none.
#[derive(Debug, Clone, Serialize)]
pub struct FitEntry {
    /// What is fitted, e.g. "D/D_E, Eq. 32".
    pub quantity: String,
    /// The size N, or `None` for a fit over several sizes.
    pub n: Option<usize>,
    /// The range of the points and how it was chosen.
    pub range: String,
    pub fit: Option<Fit>,
    /// Why there is no fit (too few points, …).
    pub missing: Option<String>,
    /// Notes on the selection (range moved, …); the fit's own notes are in `fit.notes`.
    pub notes: Vec<String>,
}

impl FitEntry {
    fn new(
        quantity: &str,
        n: Option<usize>,
        range: String,
        result: Result<Fit, fit::FitError>,
        notes: Vec<String>,
    ) -> FitEntry {
        let (fit, missing) = match result {
            Ok(f) => (Some(f), None),
            Err(e) => (None, Some(e.to_string())),
        };
        FitEntry {
            quantity: quantity.to_string(),
            n,
            range,
            fit,
            missing,
            notes,
        }
    }
}

/// D(N) at ν = 0.5 under the paper's exponential and the finite-box hydrodynamic form.
#[derive(Debug, Clone, Serialize)]
pub struct SizeStudy {
    pub nu: f64,
    /// (N, D/D_E, stderr) of the states at ν.
    pub points: Vec<(usize, f64, Option<f64>)>,
    pub exponential_free_n0: FitEntry,
    pub exponential_paper_n0: FitEntry,
    pub finite_box: FitEntry,
    pub finite_box_free_slope: FitEntry,
    /// Hydrodynamics' slope k_BT/(4π(η + n m D))/D_E per ln L, from the measured η and D
    /// (mean over the states).
    pub predicted_slope_per_ln_l: Option<f64>,
    /// Which form describes the data better, and on what grounds.
    pub verdict: String,
}

/// Every fit of a summary.
#[derive(Debug, Clone, Serialize)]
pub struct SweepFits {
    /// Eq. 32 per coefficient and N (D, η, ζ, λ over ν ≤ 0.5).
    pub cubic: Vec<FitEntry>,
    /// Eq. 33 per N, and over all N ≥ 625 together.
    pub pole: Vec<FitEntry>,
    /// Eq. 33 over all N ≥ 625 with the dense range ending at each of [`POLE_RANGE_ENDS`].
    pub pole_ranges: Vec<(f64, FitEntry)>,
    /// η/η_E − 1 = c·(ν_η − ν)^(−γ) with the exponent free, over the dense range (all N ≥ 625;
    /// the largest N alone when fewer than two sizes reach 625).
    pub pole_free_exponent: Option<FitEntry>,
    /// λ_kin/λ_col = A e^(−ν/b) per N.
    pub heat_ratio: Vec<FitEntry>,
    pub size_study: SizeStudy,
}

/// The ratio X/X_E ± stderr of a state's coefficient (Henderson g₂); y is NaN when the
/// coefficient has no value (no plateau, or D of a solid), and the fits leave such points out.
pub fn ratio_point(s: &StateSummary, t: Transport) -> FitPoint {
    let c = &s.analysis.coefficients[t];
    FitPoint::new(s.nu, c.ratio_enskog, c.ratio_enskog_stderr)
}

/// [`ratio_point`] only where the coefficient has a value: what tables and figures show.
pub fn measured_ratio(s: &StateSummary, t: Transport) -> Option<FitPoint> {
    let p = ratio_point(s, t);
    p.y.is_finite().then_some(p)
}

/// λ_kin/λ_col ± stderr of a state (kinetic–kinetic over collisional–collisional part; the
/// error propagated from the two parts' errors as if independent).
pub fn heat_ratio_point(s: &StateSummary) -> Option<FitPoint> {
    let c = &s.analysis.coefficients[Transport::HeatConductivity];
    // no value (no plateau: NaN parts) gives no ratio either
    if !(c.collisional > 0.0 && c.kinetic > 0.0) {
        return None;
    }
    let r = c.kinetic / c.collisional;
    let se = match (c.kinetic_stderr, c.collisional_stderr) {
        (Some(a), Some(b)) => {
            Some(r * ((a / c.kinetic).powi(2) + (b / c.collisional).powi(2)).sqrt())
        }
        _ => None,
    };
    Some(FitPoint::new(s.nu, r, se))
}

fn range_of(points: &[FitPoint]) -> String {
    if points.is_empty() {
        return "no states".to_string();
    }
    let lo = points.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let hi = points.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
    format!("ν = {lo}–{hi}, {} states", points.len())
}

/// The dense-range points of Eq. 33 among `states`, the range text and the selection notes.
fn pole_points(states: &[&StateSummary]) -> (Vec<FitPoint>, String, Vec<String>) {
    pole_points_to(states, POLE_NU_TO)
}

/// [`pole_points`] with the dense range ending at `to`.
fn pole_points_to(states: &[&StateSummary], to: f64) -> (Vec<FitPoint>, String, Vec<String>) {
    let eta = |s: &StateSummary| {
        let p = ratio_point(s, Transport::ShearViscosity);
        FitPoint::new(p.x, p.y - 1.0, p.sigma)
    };
    let in_range = |lo: f64| -> Vec<FitPoint> {
        states
            .iter()
            .filter(|s| s.nu >= lo - 1e-12 && s.nu <= to + 1e-12)
            .map(|s| eta(s))
            .filter(|p| p.y.is_finite())
            .collect()
    };
    let mut notes = Vec::new();
    let mut points = in_range(POLE_NU_FROM);
    let mut rule = format!("dense range {POLE_NU_FROM} ≤ ν ≤ {to} (fixed in advance)");
    if points.len() < 3 {
        let mut wider = in_range(POLE_NU_FALLBACK_FROM);
        // moved only when the wider range allows a fit (a note about a move that still
        // leaves too few points says nothing)
        if wider.len() >= 3 {
            wider.sort_by(|a, b| a.x.total_cmp(&b.x));
            let keep = wider.len().min(3);
            points = wider.split_off(wider.len() - keep);
            notes.push(format!(
                "range moved: fewer than 3 states in {POLE_NU_FROM} ≤ ν ≤ {to}, took the {keep} densest from ν ≥ {POLE_NU_FALLBACK_FROM}"
            ));
            rule =
                format!("the {keep} densest states of {POLE_NU_FALLBACK_FROM} ≤ ν ≤ {to} (moved)");
        }
    }
    (
        points.clone(),
        format!("{}; {rule}", range_of(&points)),
        notes,
    )
}

/// Eq. 33 on the dense points: refused below 3 points, where two parameters would pass through
/// the data with no test of the form.
fn pole_fit(points: &[FitPoint]) -> Result<Fit, fit::FitError> {
    if points.len() < 3 {
        return Err(fit::FitError::TooFewPoints {
            model: "c/(ν_η − ν) (c and ν_η are not constrained by fewer than 3 dense states)"
                .to_string(),
            points: points.len(),
            needed: 3,
        });
    }
    fit::fit_pole(points)
}

/// η/η_E − 1 = c·(ν_η − ν)^(−γ), the exponent free (Eq. 33 is γ = 1), started from the Eq. 33
/// fit when there is one; needs 4 points (3 parameters and one test).
fn free_exponent_fit(points: &[FitPoint], start: Option<&Fit>) -> Result<Fit, fit::FitError> {
    let x_max = points.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
    let start = match start.map(|f| f.values()) {
        Some(v) if v[1] > x_max => vec![v[0], v[1], 1.0],
        _ => vec![0.04, x_max + 0.02, 1.0],
    };
    // past the pole (ν ≥ ν_η) the model is not defined: NaN, which the minimiser never accepts
    fit::fit_nonlinear(
        "c·(ν_η − ν)^(−γ)",
        &["c", "nu_eta", "gamma"],
        points,
        &start,
        |x, p| {
            if p[1] > x {
                p[0] * (p[1] - x).powf(-p[2])
            } else {
                f64::NAN
            }
        },
    )
}

/// All fits of `summary`.
pub fn fit_sweep(summary: &Summary) -> SweepFits {
    let sizes = summary.sizes();
    let mut cubic = Vec::new();
    for t in Transport::ALL {
        for &n in &sizes {
            let points: Vec<FitPoint> = summary
                .states_of(n)
                .filter(|s| s.nu <= CUBIC_NU_MAX + 1e-12)
                .map(|s| ratio_point(s, t))
                .collect();
            let range = format!(
                "{}; ν ≤ {CUBIC_NU_MAX} (Table I's range)",
                range_of(&points)
            );
            // the paper fits Eq. 32 to D only (Table I); the other cubics are ours
            let quantity = if t == Transport::Diffusion {
                "D/D_E, Eq. 32".to_string()
            } else {
                format!(
                    "{}/{}_E, Eq. 32 form (ours; the paper has no fit)",
                    symbol(t),
                    symbol(t)
                )
            };
            cubic.push(FitEntry::new(
                &quantity,
                Some(n),
                range,
                fit::fit_cubic(&points),
                Vec::new(),
            ));
        }
    }

    let mut pole = Vec::new();
    for &n in &sizes {
        let states: Vec<&StateSummary> = summary.states_of(n).collect();
        let (points, range, notes) = pole_points(&states);
        pole.push(FitEntry::new(
            "η/η_E − 1, Eq. 33",
            Some(n),
            range,
            pole_fit(&points),
            notes,
        ));
    }
    let large: Vec<&StateSummary> = summary.states.iter().filter(|s| s.n >= 625).collect();
    let large_sizes = sizes.iter().filter(|&&n| n >= 625).count();
    if large_sizes > 1 {
        let (points, range, notes) = pole_points(&large);
        pole.push(FitEntry::new(
            "η/η_E − 1, Eq. 33, all N ≥ 625 together (as the paper)",
            None,
            range,
            pole_fit(&points),
            notes,
        ));
    }

    // the pole's dependence on the end of the range, and the free exponent, over the states the
    // paper's Eq. 33 is for (N ≥ 625), or the largest N when fewer sizes reach it
    let pole_states: Vec<&StateSummary> = if large_sizes > 1 {
        large
    } else {
        sizes
            .last()
            .map_or_else(Vec::new, |&n| summary.states_of(n).collect())
    };
    let pole_what = if large_sizes > 1 {
        "all N ≥ 625 together".to_string()
    } else {
        sizes.last().map_or(String::new(), |n| format!("N = {n}"))
    };
    let pole_ranges: Vec<(f64, FitEntry)> = POLE_RANGE_ENDS
        .iter()
        .map(|&to| {
            let (points, range, notes) = pole_points_to(&pole_states, to);
            (
                to,
                FitEntry::new(
                    &format!("η/η_E − 1, Eq. 33, {pole_what}, range ending at ν = {to}"),
                    None,
                    range,
                    pole_fit(&points),
                    notes,
                ),
            )
        })
        .collect();
    let pole_free_exponent = (!pole_states.is_empty()).then(|| {
        let (points, range, notes) = pole_points(&pole_states);
        let start = pole_ranges
            .iter()
            .find(|(to, _)| (*to - POLE_NU_TO).abs() < 1e-9)
            .and_then(|(_, e)| e.fit.as_ref());
        FitEntry::new(
            &format!("η/η_E − 1 = c·(ν_η − ν)^(−γ), exponent free, {pole_what}"),
            None,
            range,
            free_exponent_fit(&points, start),
            notes,
        )
    });

    let mut heat_ratio = Vec::new();
    for &n in &sizes {
        let states: Vec<&StateSummary> = summary.states_of(n).collect();
        let points: Vec<FitPoint> = states.iter().filter_map(|s| heat_ratio_point(s)).collect();
        let mut notes = Vec::new();
        let dropped = states.len() - points.len();
        if dropped > 0 {
            notes.push(format!(
                "{dropped} state(s) with a non-positive part left out (no ratio)"
            ));
        }
        heat_ratio.push(FitEntry::new(
            "λ_kin/λ_col = A·exp(−ν/b), Fig. 8",
            Some(n),
            format!("{}; every ν of the sweep", range_of(&points)),
            fit::fit_exponential_decay(&points),
            notes,
        ));
    }

    SweepFits {
        cubic,
        pole,
        pole_ranges,
        pole_free_exponent,
        heat_ratio,
        size_study: size_study(summary),
    }
}

/// The symbol of a coefficient in the fits' text.
pub fn symbol(t: Transport) -> &'static str {
    match t {
        Transport::Diffusion => "D",
        Transport::ShearViscosity => "η",
        Transport::BulkViscosity => "ζ",
        Transport::HeatConductivity => "λ",
    }
}

fn size_study(summary: &Summary) -> SizeStudy {
    let nu = SIZE_STUDY_NU;
    let states: Vec<&StateSummary> = summary
        .states
        .iter()
        .filter(|s| (s.nu - nu).abs() < 1e-9)
        // a size whose D (or η, for the slope) has no value does not enter the study
        .filter(|s| {
            measured_ratio(s, Transport::Diffusion).is_some()
                && measured_ratio(s, Transport::ShearViscosity).is_some()
        })
        .collect();
    let points: Vec<FitPoint> = states
        .iter()
        .map(|s| {
            let p = ratio_point(s, Transport::Diffusion);
            FitPoint::new(s.n as f64, p.y, p.sigma)
        })
        .collect();
    let range = if points.is_empty() {
        format!("no state at ν = {nu}")
    } else {
        format!(
            "N = {} at ν = {nu}",
            states
                .iter()
                .map(|s| s.n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    // hydrodynamics: slope per ln L of D is k_BT/(4π(η + n m D)), here over D_E
    let slopes: Vec<f64> = states
        .iter()
        .map(|s| {
            let a = &s.analysis;
            let density = a.n as f64 / (a.box_size[0] * a.box_size[1]);
            let d = &a.coefficients[Transport::Diffusion];
            let eta = a.coefficients[Transport::ShearViscosity].value;
            a.temperature / (4.0 * PI * (eta + density * d.value)) / d.enskog
        })
        .collect();
    let predicted = (!slopes.is_empty()).then(|| slopes.iter().sum::<f64>() / slopes.len() as f64);
    let n_ref = states.first().map_or(625.0, |s| s.n as f64);
    let finite_box = match predicted {
        Some(s) => fit::fit_finite_box_fixed_slope(&points, s, n_ref),
        None => Err(fit::FitError::TooFewPoints {
            model: "finite-box D(N)".to_string(),
            points: 0,
            needed: 1,
        }),
    };
    let entry = |q: &str, r| FitEntry::new(q, None, range.clone(), r, Vec::new());
    let study = SizeStudy {
        nu,
        points: states
            .iter()
            .zip(&points)
            .map(|(s, p)| (s.n, p.y, p.sigma))
            .collect(),
        exponential_free_n0: entry(
            "D/D_E = D_∞ − D₀·exp(−N/N₀), N₀ free",
            fit::fit_saturating_exponential(&points),
        ),
        exponential_paper_n0: entry(
            "D/D_E = D_∞ − D₀·exp(−N/900), the paper's N₀",
            fit::fit_saturating_exponential_fixed(&points, PAPER_N0),
        ),
        finite_box: entry(
            "D/D_E, finite-box hydrodynamics (slope from η, D)",
            finite_box,
        ),
        finite_box_free_slope: entry(
            "D/D_E = D_ref + s·ln(L/L_ref), slope free",
            fit::fit_finite_box_free_slope(&points, n_ref),
        ),
        predicted_slope_per_ln_l: predicted,
        verdict: String::new(),
    };
    let verdict = size_verdict(&study);
    SizeStudy { verdict, ..study }
}

fn size_verdict(s: &SizeStudy) -> String {
    let score = |e: &FitEntry| {
        e.fit
            .as_ref()
            .and_then(|f| f.chi2_per_dof.map(|c| (c, f.dof)))
    };
    let exp = score(&s.exponential_paper_n0);
    let hydro = score(&s.finite_box);
    match (exp, hydro) {
        (Some((ce, de)), Some((ch, dh))) => {
            let better = if ch <= ce {
                "the finite-box hydrodynamic form"
            } else {
                "the paper's exponential (N₀ = 900)"
            };
            format!(
                "{better} describes the data better: χ²/dof {ch:.2} (dof {dh}, 1 free parameter) for hydrodynamics against {ce:.2} (dof {de}, 2 free parameters) for the exponential, over {} sizes",
                s.points.len()
            )
        }
        _ => format!(
            "not decided: {} size(s) at ν = {} give no χ² test for both forms (need ≥ 3 sizes)",
            s.points.len(),
            s.nu
        ),
    }
}
