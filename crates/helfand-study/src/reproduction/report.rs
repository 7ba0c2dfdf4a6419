//! The text of `helfand fit` and of REPRODUCTION.md: every fit with ± SE, χ²/dof, range and
//! notes, and every number of the paper beside ours with a verdict.

use super::fits::{heat_ratio_point, measured_ratio, FitEntry, SweepFits, CUBIC_NU_MAX};
use super::paper::{self, Printed};
use super::plots::Figure;
use crate::sweep::{StateSummary, Summary, SweepDir};
use helfand_analysis::fit::{self, cubic, fit_linear, Fit, FitPoint};
use helfand_analysis::{Status, Transport};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// Two values agree when they differ by at most this many combined standard errors.
pub const AGREEMENT_SE: f64 = 2.0;

/// `value ± se` with the digits the error bar supports (two significant digits of the error).
pub fn pm(value: f64, se: Option<f64>) -> String {
    match se.filter(|s| s.is_finite() && *s > 0.0) {
        Some(s) => {
            let digits = (1 - s.log10().floor() as i32).clamp(0, 9) as usize;
            format!("{value:.digits$} ± {s:.digits$}")
        }
        None => format!("{value:.4} (no error bar)"),
    }
}

/// One comparison of REPRODUCTION.md.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    pub item: String,
    pub paper: String,
    pub source: String,
    pub ours: String,
    /// "agrees (0.4 SE)", "differs (12.0 SE)", "not measured", ….
    pub verdict: String,
}

/// The verdict of ours against a printed number: agrees within [`AGREEMENT_SE`] combined
/// standard errors, or differs by how many; without any error bar, only the difference.
pub fn judge(
    ours: Option<(f64, Option<f64>)>,
    printed_value: f64,
    printed_se: Option<f64>,
) -> String {
    let Some((v, se)) = ours else {
        return "not measured".to_string();
    };
    let combined = (se.unwrap_or(0.0).powi(2) + printed_se.unwrap_or(0.0).powi(2)).sqrt();
    let diff = v - printed_value;
    if combined > 0.0 && combined.is_finite() {
        let n = diff.abs() / combined;
        if n <= AGREEMENT_SE {
            format!("agrees ({n:.1} SE)")
        } else {
            format!("differs ({n:.1} SE)")
        }
    } else {
        format!("no error bar on either side: difference {diff:+.4}, not judged")
    }
}

fn verdict(
    item: impl Into<String>,
    p: Printed,
    ours: Option<(f64, Option<f64>)>,
    note: &str,
) -> Verdict {
    Verdict {
        item: item.into(),
        paper: match p.stderr {
            Some(se) => format!("{} ± {se}", p.value),
            None => format!("{} (no error printed; rounding ± {})", p.value, p.rounding),
        },
        source: p.source.to_string(),
        ours: match ours {
            Some((v, se)) => format!("{}{note}", pm(v, se)),
            None => format!("—{note}"),
        },
        verdict: judge(ours, p.value, Some(p.uncertainty())),
    }
}

/// One fit as text lines: model, parameters ± SE, χ²/dof, points, range and notes.
pub fn fit_text(e: &FitEntry) -> String {
    let mut s = format!(
        "{}{}: ",
        e.quantity,
        e.n.map_or(String::new(), |n| format!(", N = {n}"))
    );
    match &e.fit {
        Some(f) => {
            let params: Vec<String> = f
                .parameters
                .iter()
                .map(|p| format!("{} = {}", p.name, pm(p.value, p.stderr)))
                .collect();
            let _ = write!(
                s,
                "{}; χ²/dof = {} ({} points, dof {}); {}",
                params.join(", "),
                f.chi2_per_dof
                    .map_or("—".to_string(), |c| format!("{c:.2}")),
                f.points,
                f.dof,
                e.range
            );
            for n in e.notes.iter().chain(&f.notes) {
                let _ = write!(s, "\n    note: {n}");
            }
        }
        None => {
            let _ = write!(
                s,
                "no fit: {}; {}",
                e.missing.as_deref().unwrap_or("unknown"),
                e.range
            );
            for n in &e.notes {
                let _ = write!(s, "\n    note: {n}");
            }
        }
    }
    s
}

/// Every fit of the sweep as text (the output of `helfand fit`).
pub fn fits_text(fits: &SweepFits) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "Eq. 32 cubics (X/X_E, Henderson g₂, ν ≤ 0.5):");
    for e in &fits.cubic {
        let _ = writeln!(out, "  {}", fit_text(e));
    }
    let _ = writeln!(out, "Eq. 33 (η/η_E − 1 = c/(ν_η − ν)):");
    for e in &fits.pole {
        let _ = writeln!(out, "  {}", fit_text(e));
    }
    let _ = writeln!(out, "Fig. 8 (λ_kin/λ_col = A·exp(−ν/b)):");
    for e in &fits.heat_ratio {
        let _ = writeln!(out, "  {}", fit_text(e));
    }
    let st = &fits.size_study;
    let _ = writeln!(out, "Fig. 4 (D/D_E against N at ν = {}):", st.nu);
    for e in [
        &st.exponential_free_n0,
        &st.exponential_paper_n0,
        &st.finite_box,
        &st.finite_box_free_slope,
    ] {
        let _ = writeln!(out, "  {}", fit_text(e));
    }
    if let Some(s) = st.predicted_slope_per_ln_l {
        let _ = writeln!(
            out,
            "  hydrodynamics' slope k_BT/(4π(η + n m D))/D_E = {s:.5} per ln L (mean over the states, from the measured η and D)"
        );
    }
    let _ = writeln!(out, "  {}", st.verdict);
    out
}

/// Where D/D_E crosses 1 between neighbouring states of size `n`: the first downward crossing
/// above ν = 0.5, interpolated linearly (SE from the two points' errors). The interpolation
/// error is the distance to the crossing of the parabola through these two states and the next
/// one beyond (or before) them; it is added to the SE in quadrature and returned apart.
fn diffusion_crossing(summary: &Summary, n: usize) -> Option<(f64, Option<f64>, Option<f64>)> {
    let pts: Vec<FitPoint> = summary
        .states_of(n)
        .filter_map(|s| measured_ratio(s, Transport::Diffusion))
        .collect();
    let i = (0..pts.len().saturating_sub(1))
        .find(|&i| pts[i].x >= 0.5 && pts[i].y >= 1.0 && pts[i + 1].y < 1.0)?;
    let (a, b) = (pts[i], pts[i + 1]);
    let t = (a.y - 1.0) / (a.y - b.y);
    let nu = a.x + t * (b.x - a.x);
    // ∂ν/∂y_a = (b.x − a.x)(1 − b.y)/(a.y − b.y)², ∂ν/∂y_b = (b.x − a.x)(a.y − 1)/(a.y − b.y)²
    let d2 = (a.y - b.y).powi(2);
    let se = match (a.sigma, b.sigma) {
        (Some(sa), Some(sb)) => Some(
            (b.x - a.x) / d2 * (((1.0 - b.y) * sa).powi(2) + ((a.y - 1.0) * sb).powi(2)).sqrt(),
        ),
        _ => None,
    };
    let third = if i + 2 < pts.len() {
        Some(pts[i + 2])
    } else if i > 0 {
        Some(pts[i - 1])
    } else {
        None
    };
    let interp = third.and_then(|c| {
        let three = [a, b, c].map(|p| FitPoint::new(p.x, p.y, None));
        let f = fit_linear("parabola", &["p0", "p1", "p2"], &three, |x| {
            vec![1.0, x, x * x]
        })
        .ok()?;
        let v = f.values();
        // the root of p0 − 1 + p1 x + p2 x² between a and b
        let (qa, qb, qc) = (v[2], v[1], v[0] - 1.0);
        let roots: Vec<f64> = if qa.abs() < 1e-12 {
            vec![-qc / qb]
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc < 0.0 {
                return None;
            }
            vec![
                (-qb + disc.sqrt()) / (2.0 * qa),
                (-qb - disc.sqrt()) / (2.0 * qa),
            ]
        };
        roots
            .into_iter()
            .filter(|r| *r >= a.x - 1e-12 && *r <= b.x + 1e-12)
            .map(|r| (r - nu).abs())
            .next()
    });
    let total = match (se, interp) {
        (Some(s), Some(e)) => Some((s * s + e * e).sqrt()),
        (s, None) => s,
        (None, Some(e)) => Some(e),
    };
    Some((nu, total, interp))
}

/// The ν of λ/λ_E's maximum for size `n`: the vertex of the parabola through the highest state
/// and its two neighbours (SE propagated), and by how many combined SE the highest state
/// exceeds the higher of its neighbours; `None` when the maximum is at an end of the grid.
fn heat_maximum(summary: &Summary, n: usize) -> Option<(f64, Option<f64>, f64)> {
    let pts: Vec<FitPoint> = summary
        .states_of(n)
        .filter_map(|s| measured_ratio(s, Transport::HeatConductivity))
        .collect();
    let i = (0..pts.len()).max_by(|&a, &b| pts[a].y.total_cmp(&pts[b].y))?;
    if i == 0 || i + 1 == pts.len() {
        return None;
    }
    let rise = [pts[i - 1], pts[i + 1]]
        .iter()
        .map(|q| {
            let s = (pts[i].sigma.unwrap_or(0.0).powi(2) + q.sigma.unwrap_or(0.0).powi(2)).sqrt();
            if s > 0.0 {
                (pts[i].y - q.y) / s
            } else {
                f64::INFINITY
            }
        })
        .fold(f64::INFINITY, f64::min);
    let f = fit_linear("parabola", &["p0", "p1", "p2"], &pts[i - 1..=i + 1], |x| {
        vec![1.0, x, x * x]
    })
    .ok()?;
    let v = f.values();
    if v[2] >= 0.0 {
        return None;
    }
    let nu = -v[1] / (2.0 * v[2]);
    let se = f.propagated_stderr(&[0.0, -1.0 / (2.0 * v[2]), v[1] / (2.0 * v[2] * v[2])]);
    Some((nu, se, rise))
}

/// The standard error of a fit's parameter, scaled by √(χ²/dof) when the fit is poor (Birge):
/// the scatter of the points about the model, not their error bars, is then the uncertainty.
/// Returns the value ± scaled SE and the note saying so.
fn birge(fit: &Fit, name: &str) -> Option<((f64, Option<f64>), String)> {
    let p = fit.parameter(name)?;
    match fit.chi2_per_dof {
        Some(c) if fit.is_poor() => Some((
            (p.value, p.stderr.map(|s| s * c.sqrt())),
            format!(
                "poor fit, χ²/dof = {c:.1}: ± scaled by √(χ²/dof) = {:.1} (Birge)",
                c.sqrt()
            ),
        )),
        _ => Some(((p.value, p.stderr), String::new())),
    }
}

fn sign(x: f64) -> &'static str {
    if x < 0.0 {
        "−"
    } else {
        "+"
    }
}

/// " (a; b)" of the non-empty parts, or "".
fn bracket(parts: &[&str]) -> String {
    let v: Vec<&str> = parts.iter().copied().filter(|p| !p.is_empty()).collect();
    if v.is_empty() {
        String::new()
    } else {
        format!(" ({})", v.join("; "))
    }
}

/// The measured D/D_E points (ν ≤ [`CUBIC_NU_MAX`]) of size `n` against Table I's cubic: χ², the
/// number of points and the range of Table I − ours.
fn table_i_curve(summary: &Summary, n: usize, coeffs: &[f64; 4]) -> Option<(f64, usize, f64, f64)> {
    let pts: Vec<FitPoint> = summary
        .states_of(n)
        .filter(|s| s.nu <= CUBIC_NU_MAX + 1e-12)
        .filter_map(|s| measured_ratio(s, Transport::Diffusion))
        .filter(|p| p.sigma.is_some_and(|e| e > 0.0))
        .collect();
    if pts.is_empty() {
        return None;
    }
    let diffs: Vec<f64> = pts.iter().map(|p| cubic(coeffs, p.x) - p.y).collect();
    let chi2 = pts
        .iter()
        .zip(&diffs)
        .map(|(p, d)| (d / p.sigma.unwrap()).powi(2))
        .sum();
    let lo = diffs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = diffs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((chi2, pts.len(), lo, hi))
}

/// The local MSD slope over [a, b] t_E of a state's D curve, in D_E (least squares of
/// MSD/(4 D_E t_E) against the lag in t_E over the lags inside).
fn msd_slope(a: &helfand_analysis::Analysis, from_te: f64, to_te: f64) -> Option<f64> {
    let c = a
        .curves
        .iter()
        .find(|c| c.coefficient == Transport::Diffusion)?;
    let enskog = a.coefficients[Transport::Diffusion].enskog;
    let pts: Vec<FitPoint> = c
        .lag_te
        .iter()
        .zip(&c.total)
        .filter(|(l, _)| **l >= from_te && **l <= to_te)
        .map(|(&l, &g)| FitPoint::new(l, c.prefactor * g / (enskog * a.mean_free_time), None))
        .collect();
    let f = fit_linear("line", &["i", "s"], &pts, |x| vec![1.0, x]).ok()?;
    Some(f.values()[1])
}

/// Every comparison with the paper, in the order of REPRODUCTION.md's table. `dir` is the sweep
/// directory (its states/ curves give Sec. IV A's tails).
pub fn verdicts(dir: &Path, summary: &Summary, fits: &SweepFits) -> Vec<Verdict> {
    let mut out = Vec::new();
    // Table I as curves: its four coefficients are strongly correlated, so each alone says
    // nothing; the cubic is compared with our measured D/D_E at every ν ≤ 0.5 of the same N
    for (n, coeffs, _) in paper::TABLE_I {
        let curve = table_i_curve(summary, n, &coeffs);
        let (ours, verdict) = match curve {
            Some((chi2, k, lo, hi)) => {
                let per = chi2 / k as f64;
                (
                    format!(
                        "χ² = {chi2:.0} over {k} states (χ²/k = {per:.1}); Table I − ours from {lo:+.3} to {hi:+.3}"
                    ),
                    if per <= fit::poor_fit_threshold(k) {
                        format!("agrees (χ²/k = {per:.1})")
                    } else {
                        format!("differs (χ²/k = {per:.1}); not expected to agree, see \"Why we differ\"")
                    },
                )
            }
            None => (
                "— (no measured D/D_E at ν ≤ 0.5 for this N)".to_string(),
                "not measured".to_string(),
            ),
        };
        out.push(Verdict {
            item: format!("Table I's cubic as a curve, N = {n}: D/D_E at ν ≤ {CUBIC_NU_MAX}"),
            paper: format!(
                "{} {} {}ν {} {}ν² {} {}ν³",
                coeffs[0],
                sign(coeffs[1]),
                coeffs[1].abs(),
                sign(coeffs[2]),
                coeffs[2].abs(),
                sign(coeffs[3]),
                coeffs[3].abs()
            ),
            source: paper::TABLE_I_SOURCE.to_string(),
            ours,
            verdict,
        });
    }
    // Eq. 33: c and ν_η from the fit over all N ≥ 625 (as the paper), with the dependence on the
    // end of the dense range and the free-exponent fit beside
    let pole = fits
        .pole
        .iter()
        .find(|e| e.n.is_none() && e.fit.is_some())
        .or_else(|| {
            fits.pole
                .iter()
                .rev()
                .find(|e| e.n.is_some_and(|n| n >= 625) && e.fit.is_some())
        })
        .or_else(|| fits.pole.iter().rev().find(|e| e.fit.is_some()));
    let pole_fit = pole.and_then(|e| e.fit.as_ref());
    let who = pole.map_or(String::new(), |e| {
        e.n.map_or("all N ≥ 625".to_string(), |n| format!("N = {n}"))
    });
    let unconstrained = pole_fit.is_some_and(|f| {
        f.notes
            .iter()
            .any(|n| n.contains("do not constrain") || n.contains("inside"))
    });
    let by_range: Vec<(f64, f64, Option<f64>)> = fits
        .pole_ranges
        .iter()
        .filter_map(|(to, e)| {
            let f = e.fit.as_ref()?;
            let ((v, se), _) = birge(f, "nu_eta")?;
            Some((*to, v, se))
        })
        .collect();
    let range_text = if by_range.is_empty() {
        String::new()
    } else {
        format!(
            "ν_η by the end of the range: {}",
            by_range
                .iter()
                .map(|(to, v, se)| format!("{to}: {}", pm(*v, *se)))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let free = fits
        .pole_free_exponent
        .as_ref()
        .and_then(|e| e.fit.as_ref());
    let free_text = free.map_or(String::new(), |f| {
        let get = |n: &str| birge(f, n).map_or("—".to_string(), |((v, se), _)| pm(v, se));
        format!(
            "free exponent: ν_η = {}, γ = {}, χ²/dof = {}",
            get("nu_eta"),
            get("gamma"),
            f.chi2_per_dof
                .map_or("—".to_string(), |c| format!("{c:.2}"))
        )
    });
    for (item, printed, name) in [
        ("Eq. 33: c", paper::POLE_C, "c"),
        ("Eq. 33: ν_η", paper::POLE_NU_ETA, "nu_eta"),
    ] {
        let scaled = pole_fit.and_then(|f| birge(f, name));
        let ours = scaled.as_ref().map(|(o, _)| *o);
        let quality = scaled.as_ref().map_or("", |(_, q)| q.as_str());
        let extra: &str = if name == "nu_eta" { &range_text } else { "" };
        let free_extra: &str = if name == "nu_eta" { &free_text } else { "" };
        let mut v = verdict(
            item,
            printed,
            ours,
            &bracket(&[&who, quality, extra, free_extra]),
        );
        if unconstrained {
            v.verdict = "not determined: the points do not constrain the fit".to_string();
        }
        if name == "nu_eta" {
            // a pole fitted below it follows the end of the range: when it moves by more than its
            // own error over the ends tried, the range sets it, not the data
            let vals: Vec<f64> = by_range.iter().map(|r| r.1).collect();
            let spread = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - vals.iter().copied().fold(f64::INFINITY, f64::min);
            let se = ours.and_then(|o| o.1).unwrap_or(0.0);
            if vals.len() > 1 && spread > 2.0 * se {
                v.verdict = format!(
                    "not determined: ν_η moves by {spread:.3} with the end of the fit range (its error is {se:.3}); set by the range, not the data"
                );
            }
        }
        if pole_fit.is_none() {
            v.ours = format!(
                "— ({})",
                fits.pole
                    .iter()
                    .rev()
                    .find_map(|e| e.missing.clone())
                    .unwrap_or_else(|| "no dense states".to_string())
            );
        }
        out.push(v);
    }
    // Fig. 8
    let heat = fits
        .heat_ratio
        .iter()
        .find(|e| e.n == Some(paper::HEAT_RATIO_N) && e.fit.is_some())
        .or_else(|| fits.heat_ratio.iter().rev().find(|e| e.fit.is_some()));
    let heat_who = heat.and_then(|e| e.n).map_or(String::new(), |n| {
        if n == paper::HEAT_RATIO_N {
            String::new()
        } else {
            format!("N = {n}; the paper's is N = {}", paper::HEAT_RATIO_N)
        }
    });
    let heat_fit = heat.and_then(|e| e.fit.as_ref());
    for (item, printed, name) in [
        (
            "Fig. 8: A of λ_kin/λ_col = A·exp(−ν/b)",
            paper::HEAT_RATIO_A,
            "A",
        ),
        ("Fig. 8: b", paper::HEAT_RATIO_B, "b"),
    ] {
        let scaled = heat_fit.and_then(|f| birge(f, name));
        out.push(verdict(
            item,
            printed,
            scaled.as_ref().map(|s| s.0),
            &bracket(&[&heat_who, scaled.as_ref().map_or("", |s| s.1.as_str())]),
        ));
    }
    let equal = heat_fit.and_then(|f| {
        let v = f.values();
        let k = match f.chi2_per_dof {
            Some(c) if f.is_poor() => c.sqrt(),
            _ => 1.0,
        };
        // A e^(−ν/b) = 1 at ν = b ln A
        (v[0] > 0.0).then(|| {
            (
                v[1] * v[0].ln(),
                f.propagated_stderr(&[v[1] / v[0], v[0].ln()])
                    .map(|s| s * k),
            )
        })
    });
    out.push(verdict(
        "λ_kin = λ_col at ν",
        paper::HEAT_PARTS_EQUAL_NU,
        equal,
        &bracket(&[
            &heat_who,
            heat_fit
                .and_then(|f| birge(f, "A"))
                .map_or(String::new(), |s| s.1)
                .as_str(),
        ]),
    ));
    // Fig. 4: N₀ is a parameter of the exponential; when the ln L form describes the data
    // better, the exponential is rejected and its N₀ is not compared
    let st = &fits.size_study;
    let n0_fit = st.exponential_free_n0.fit.as_ref();
    let n0 = n0_fit.and_then(|f| birge(f, "N0"));
    let score = |e: &FitEntry| e.fit.as_ref().and_then(|f| f.chi2_per_dof);
    let rejected = match (score(&st.exponential_paper_n0), score(&st.finite_box)) {
        (Some(ce), Some(ch)) => ch <= ce,
        _ => false,
    };
    let mut v = verdict(
        "Fig. 4: N₀ of D_∞ − D₀·exp(−N/N₀) at ν = 0.5",
        paper::SIZE_N0,
        n0.as_ref().map(|s| s.0),
        &if n0.is_none() {
            " (needs ≥ 3 sizes at ν = 0.5)".to_string()
        } else {
            bracket(&[n0.as_ref().map_or("", |s| s.1.as_str())])
        },
    );
    if rejected && n0.is_some() {
        v.verdict = format!(
            "not compared: the data reject the exponential model ({})",
            st.verdict
        );
    }
    out.push(v);
    // Fig. 2, Fig. 9 and Z, at the largest N of the widest density sweep
    let big = summary.density_sweep_size();
    let at = big.map_or(String::new(), |n| format!("N = {n}"));
    let crossing = big.and_then(|n| diffusion_crossing(summary, n));
    out.push(verdict(
        "Fig. 2: D = D_E crossing at ν",
        paper::DIFFUSION_CROSSING_NU,
        crossing.map(|c| (c.0, c.1)),
        &match crossing {
            None => format!(" ({at}: D/D_E does not fall through 1 between two states above ν = 0.5)"),
            Some((_, _, Some(interp))) => bracket(&[
                &at,
                &format!("± includes the interpolation error {interp:.4}: linear against the parabola through three states"),
            ]),
            Some(_) => bracket(&[&at]),
        },
    ));
    out.extend(heat_verdicts(summary, big));
    out.push(tails_verdict(dir, summary, big));
    // pressure references
    for (nu, z, e) in paper::PRESSURE_REFERENCES {
        let ours = big.and_then(|n| {
            summary
                .states_of(n)
                .find(|s| (s.nu - nu).abs() < 1e-9)
                .map(|s| (s.analysis.pressure.z, s.analysis.pressure.z_stderr))
        });
        out.push(verdict(
            format!("Z at ν = {nu}"),
            Printed {
                value: z,
                stderr: Some(e),
                rounding: e / 2.0,
                source: paper::PRESSURE_SOURCE,
            },
            ours,
            &bracket(&[&at]),
        ));
    }
    out
}

/// Fig. 9's three claims at size `big`: the maximum near ν ≈ 0.55, deviations of the order of
/// 10 %, no N dependence (λ/λ_E against ln N at ν = 0.5, every size there).
fn heat_verdicts(summary: &Summary, big: Option<usize>) -> Vec<Verdict> {
    let mut out = Vec::new();
    let at = big.map_or(String::new(), |n| format!("N = {n}"));
    let pts: Vec<FitPoint> = big.map_or_else(Vec::new, |n| {
        summary
            .states_of(n)
            .filter_map(|s| measured_ratio(s, Transport::HeatConductivity))
            .collect()
    });
    // the fluid below the transition, where the paper's "of the order of 10 %" applies
    let fluid: Vec<&FitPoint> = pts.iter().filter(|p| p.x <= 0.65 + 1e-12).collect();
    let maximum = big.and_then(|n| heat_maximum(summary, n));
    let flat = fluid.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let top = fluid.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    let range_text = if fluid.is_empty() {
        String::new()
    } else {
        format!(
            "λ/λ_E from {flat:.3} to {top:.3} over ν = {}–{}",
            fluid.first().unwrap().x,
            fluid.last().unwrap().x
        )
    };
    let mut v = verdict(
        "Fig. 9: ν of λ/λ_E's maximum",
        paper::HEAT_MAXIMUM_NU,
        maximum.map(|m| (m.0, m.1)),
        &bracket(&[&at, &range_text]),
    );
    match maximum {
        None if !pts.is_empty() => {
            v.verdict = "no maximum: the largest λ/λ_E is at an end of the ν grid".to_string();
        }
        Some((_, _, rise)) if rise < AGREEMENT_SE => {
            v.verdict = format!(
                "no maximum resolved: the highest state exceeds its neighbours by {rise:.1} SE (flat within errors)"
            );
        }
        _ => {}
    }
    out.push(v);
    // magnitude: the largest |λ/λ_E − 1| of the fluid states, with its error
    let dev = fluid
        .iter()
        .max_by(|a, b| (a.y - 1.0).abs().total_cmp(&(b.y - 1.0).abs()))
        .map(|p| ((p.y - 1.0).abs(), p.sigma, p.x));
    out.push(verdict(
        "Fig. 9: size of λ's deviation from Enskog, the largest of λ/λ_E − 1 in absolute value for ν ≤ 0.65",
        paper::HEAT_DEVIATION,
        dev.map(|d| (d.0, d.1)),
        &dev.map_or(String::new(), |d| {
            bracket(&[&at, &format!("at ν = {}", d.2)])
        }),
    ));
    // N dependence: λ/λ_E = a + s·ln N at ν = 0.5 over every size there
    let sizes: Vec<FitPoint> = summary
        .states
        .iter()
        .filter(|s| (s.nu - 0.5).abs() < 1e-9)
        .filter_map(|s| {
            measured_ratio(s, Transport::HeatConductivity)
                .map(|p| FitPoint::new((s.n as f64).ln(), p.y, p.sigma))
        })
        .collect();
    let slope = fit_linear("a + s·ln N", &["a", "s"], &sizes, |x| vec![1.0, x]).ok();
    let scaled = slope.as_ref().and_then(|f| birge(f, "s"));
    out.push(verdict(
        "Fig. 9: N dependence of λ/λ_E, slope per ln N at ν = 0.5",
        paper::HEAT_SIZE_SLOPE,
        scaled.as_ref().map(|s| s.0),
        &if sizes.len() < 3 {
            format!(" ({} size(s) at ν = 0.5; need ≥ 3)", sizes.len())
        } else {
            bracket(&[
                &format!(
                    "N = {}",
                    summary
                        .states
                        .iter()
                        .filter(|s| (s.nu - 0.5).abs() < 1e-9)
                        .map(|s| s.n.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                scaled.as_ref().map_or("", |s| s.1.as_str()),
            ])
        },
    ));
    if let Some(last) = out.last_mut() {
        last.paper = "no systematic N dependence (slope 0)".to_string();
    }
    if sizes.len() < 3 {
        if let Some(last) = out.last_mut() {
            last.ours = "—".to_string() + &last.ours.replace('—', "");
            last.verdict = "not measured".to_string();
        }
    }
    out
}

/// Sec. IV A: "the long-time tails are negligible". The MSD slope over [5, 20] t_E against
/// D's plateau (the convergence rule's value) at ν = 0.3 of size `big`: negligible tails give a
/// ratio of 1.
fn tails_verdict(dir: &Path, summary: &Summary, big: Option<usize>) -> Verdict {
    let nu = 0.3;
    let state = big.and_then(|n| summary.states_of(n).find(|s| (s.nu - nu).abs() < 1e-9));
    let curves = state.and_then(|s| SweepDir::new(dir).state_curves(s.n, s.nu));
    let plateau = state.and_then(|s| measured_ratio(s, Transport::Diffusion));
    let early = curves.as_ref().and_then(|a| msd_slope(a, 5.0, 20.0));
    let ours = match (early, plateau) {
        (Some(e), Some(p)) => Some((e / p.y, p.sigma.map(|s| e * s / (p.y * p.y)))),
        _ => None,
    };
    let window = state.map_or(String::new(), |s| {
        let w = s.analysis.coefficients[Transport::Diffusion].fit_window_te;
        format!("{:.0}:{:.0}", w[0], w[1])
    });
    let mut v = verdict(
        format!(
            "Sec. IV A: tails negligible, MSD slope on [5, 20] t_E over D's plateau at ν = {nu}"
        ),
        paper::TAILS_NEGLIGIBLE,
        ours,
        &match (early, plateau) {
            (Some(e), Some(p)) => bracket(&[
                &big.map_or(String::new(), |n| format!("N = {n}")),
                &format!(
                    "slope {e:.3} D_E on [5, 20] t_E, plateau {} D_E on [{window}] t_E",
                    pm(p.y, p.sigma)
                ),
            ]),
            _ => " (needs the state's curves in states/ and a D plateau at ν = 0.3)".to_string(),
        },
    );
    v.paper = "negligible (a ratio of 1)".to_string();
    if let Some((r, Some(se))) = ours {
        if (1.0 - r).abs() > AGREEMENT_SE * se {
            v.verdict = format!(
                "contradicted: the early slope is {:.0} % below the plateau ({:.1} SE); the t⁻¹ tail raises the MSD slope until the box cuts it off",
                100.0 * (1.0 - r),
                (1.0 - r).abs() / se
            );
        }
    }
    v
}

/// A coefficient's cell: X/X_E ± SE, or why there is none (no plateau with its bound, solid).
fn ratio_cell(s: &StateSummary, t: Transport) -> String {
    let c = &s.analysis.coefficients[t];
    if c.measured().is_some() {
        return pm(c.ratio_enskog, c.ratio_enskog_stderr);
    }
    let conv = &c.convergence;
    match c.status {
        Status::Solid => "solid: no diffusion".to_string(),
        _ => match (conv.lower_bound, conv.upper_bound) {
            (Some(l), _) => format!(
                "no plateau to {:.0} t_E (≥ {:.3})",
                conv.largest_lag_te,
                l / c.enskog
            ),
            (_, Some(u)) => format!(
                "no plateau to {:.0} t_E (≤ {:.3})",
                conv.largest_lag_te,
                u / c.enskog
            ),
            _ => format!("no plateau to {:.0} t_E", conv.largest_lag_te),
        },
    }
}

fn state_row(s: &StateSummary) -> String {
    let heat = heat_ratio_point(s).map_or("—".to_string(), |p| pm(p.y, p.sigma));
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        s.n,
        s.nu,
        s.lattice.map_or("—", |l| l.name()),
        s.seeds.len().max(s.analysis.trajectories),
        ratio_cell(s, Transport::Diffusion),
        ratio_cell(s, Transport::ShearViscosity),
        ratio_cell(s, Transport::BulkViscosity),
        ratio_cell(s, Transport::HeatConductivity),
        heat,
        pm(s.analysis.pressure.z, s.analysis.pressure.z_stderr),
    )
}

/// The first letter upper-cased when it is a Latin one: a sentence that starts with a symbol
/// (η/η_E) keeps it as it is ("Η/η_E" would be another symbol).
fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    match chars.next() {
        Some(c) if c.is_ascii_lowercase() => c.to_uppercase().chain(chars).collect(),
        Some(c) => std::iter::once(c).chain(chars).collect(),
        None => String::new(),
    }
}

/// REPRODUCTION.md for the sweep in `sweep_dir`, linking `figures` (relative to the markdown
/// file through `figure_dir` when given), and its verdicts.
pub fn reproduction_markdown(
    sweep_dir: &Path,
    summary: &Summary,
    fits: &SweepFits,
    figures: &[Figure],
    figure_dir: Option<&Path>,
) -> (String, Vec<Verdict>) {
    let v = verdicts(sweep_dir, summary, fits);
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Reproduction of García-Rojo, Luding & Brey (2006)\n");
    let _ = writeln!(
        w,
        "Written by `helfand report` (helfand {}) from the sweep directory `{}` (summary made by helfand {}).\n",
        env!("CARGO_PKG_VERSION"),
        sweep_dir.display(),
        if summary.helfand_version.is_empty() { "?" } else { &summary.helfand_version }
    );
    let _ = writeln!(w, "## The data\n");
    if summary.commands.is_empty() {
        let _ = writeln!(w, "The summary records no command line.\n");
    } else {
        let _ = writeln!(
            w,
            "Made by (the command line carries the budget and the run lengths):\n\n```sh"
        );
        for c in &summary.commands {
            let _ = writeln!(w, "{c}");
        }
        let _ = writeln!(w, "```\n");
    }
    let sizes = summary.sizes();
    let _ = writeln!(
        w,
        "{} states: N = {}; ν from {} to {}.{}\n",
        summary.states.len(),
        sizes
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        summary
            .states
            .iter()
            .map(|s| s.nu)
            .fold(f64::INFINITY, f64::min),
        summary
            .states
            .iter()
            .map(|s| s.nu)
            .fold(f64::NEG_INFINITY, f64::max),
        if summary.missing_tasks.is_empty() {
            " Every task finished.".to_string()
        } else {
            format!(
                " **{} task(s) missing** (the sweep is incomplete): {:?}.",
                summary.missing_tasks.len(),
                summary.missing_tasks
            )
        }
    );
    let _ = writeln!(
        w,
        "Error bars are standard errors over trajectories (one trajectory: jackknife over time blocks), with the window systematic of the convergence rule added (each coefficient is the plateau of its Helfand slope; a coefficient whose slope never levels off, and D of a solid, has no value and enters no fit, table or figure). A verdict says *agrees* when ours and the paper's differ by at most {AGREEMENT_SE} combined standard errors (the paper's printed uncertainty where it gives one, else half a unit of its last digit), *differs* otherwise, with the number of standard errors; *not measured* when the sweep lacks the states. A parameter of a poor fit (χ²/dof above 1 + 3√(2/dof)) is judged with its standard error scaled by √(χ²/dof) (Birge), and a parameter of a model the data reject is not judged.\n"
    );

    let _ = writeln!(w, "## Every number of the paper beside ours\n");
    let _ = writeln!(
        w,
        "| item | paper | where printed | ours | verdict |\n|---|---|---|---|---|"
    );
    for x in &v {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} |",
            x.item, x.paper, x.source, x.ours, x.verdict
        );
    }
    let _ = writeln!(w);

    let _ = writeln!(w, "## Why we differ where we do\n");
    let _ = writeln!(
        w,
        "* **D and Table I — not expected to agree.** Our D is the plateau of the MSD slope in the finite periodic box: in 2D the slope grows like ln t (the t⁻¹ velocity tail) until the box cuts the tail off, so D grows like ln L with the box. Table I lies 0.05–0.09 σ√(k_BT/m) above our plateaus (≈ 0.077 at ν = 0.3, 0.050 at ν = 0.5 in the helfand repository's validation runs: VALIDATION.md, \"The D discrepancy\", and docs/physics-notes.md, \"What the paper reports\"), about what a box of twice the side would give; no analysis choice tried (early windows, MSD/4t, one time origin, velocity × Δt sums, other k_BT or D_E conventions) reproduces it, and an independently written EDMD gets our values. We report our plateau beside Table I and never tune the procedure towards it. Table I is compared as a curve (χ² of its cubic against our points), not coefficient by coefficient: the four coefficients of a cubic fitted over ν ≤ 0.5 are strongly correlated, so one of them agreeing says nothing.\n\
* **D(N) at ν = 0.5.** The paper reads a saturation D_∞ − D₀ e^(−N/N₀) into its data; hydrodynamics predicts a ln L growth without a limit in 2D. The fits below say which describes our data better; when it is ln L, the exponential's N₀ is not compared.\n\
* **Eq. 33 and the dense states.** The divergence is fitted over a dense range fixed in advance ({}–{}). A pole fitted to points that all lie below it follows the end of the range: the table gives ν_η for ranges ending at {}, with the free-exponent fit c·(ν_η − ν)^(−γ) beside it (Fig. 6 analogue, log–log); when ν_η moves by more than its error with the range, the range, not the data, sets it.\n\
* **λ.** Fig. 9's maximum is judged by whether the highest state stands above its neighbours by more than {AGREEMENT_SE} SE; its magnitude by the largest |λ/λ_E − 1| of the fluid (ν ≤ 0.65) against the paper's \"of the order of 10 %\"; its N dependence by the slope of λ/λ_E against ln N at ν = 0.5.\n\
* **Sec. IV A's tails.** The paper finds the t⁻¹ tails negligible in the Helfand moments; the MSD slope on [5, 20] t_E is compared with D's plateau at ν = 0.3: a ratio below 1 beyond its error contradicts the claim.\n\
* **Numbers printed without an uncertainty** (Fig. 8's 45 and 0.083, N₀ = 900, ν ≈ 0.30, 0.69, 0.55) are given half a unit of their last printed digit as uncertainty; the paper's Fig. 8 fit is for N = 2401, ours for the N named. The D = D_E crossing is interpolated linearly between the two states it falls between, its error including the distance to the parabola's crossing through a third state (the interpolation error); λ's maximum is the vertex of the parabola through the highest state and its neighbours: both depend on the ν grid.\n\
* **Z.** The pressure references are the accurate fluid-branch values of the physics notes (not the paper); finite-size effects appear near ν ≈ 0.70. A state whose pressure tensor is anisotropic beyond {} SE is flagged as strained in the state notes.\n",
        super::fits::POLE_NU_FROM,
        super::fits::POLE_NU_TO,
        super::fits::POLE_RANGE_ENDS
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        crate::sweep::STRAIN_SE,
    );

    let _ = writeln!(
        w,
        "## Table I beside our Eq. 32 fits of D/D_E\n\nThe coefficients side by side, not judged one by one (they are correlated; the curves are compared in the table above and in the Figs. 2, 3 analogue).\n"
    );
    let _ = writeln!(
        w,
        "| N | | a | b | c | d | χ²/dof |\n|---|---|---|---|---|---|---|"
    );
    for (n, p, _) in paper::TABLE_I {
        let _ = writeln!(
            w,
            "| {n} | paper | {} | {} | {} | {} | |",
            p[0], p[1], p[2], p[3]
        );
        match fits
            .cubic
            .iter()
            .find(|e| e.n == Some(n) && e.quantity.starts_with("D/"))
        {
            Some(FitEntry { fit: Some(f), .. }) => {
                let c: Vec<String> = f.parameters.iter().map(|p| pm(p.value, p.stderr)).collect();
                let _ = writeln!(
                    w,
                    "| {n} | ours | {} | {} | {} | {} | {} |",
                    c[0],
                    c[1],
                    c[2],
                    c[3],
                    f.chi2_per_dof
                        .map_or("—".to_string(), |x| format!("{x:.2}"))
                );
            }
            Some(e) => {
                let _ = writeln!(
                    w,
                    "| {n} | ours | not measured: {} | | | | |",
                    e.missing.as_deref().unwrap_or("")
                );
            }
            None => {
                let _ = writeln!(
                    w,
                    "| {n} | ours | not measured (no states of this N) | | | | |"
                );
            }
        }
    }
    let _ = writeln!(
        w,
        "\nMeasured D/D_E beside Table I's cubic at the same N and ν (ν ≤ 0.5):\n"
    );
    let _ = writeln!(
        w,
        "| N | ν | D/D_E measured | Table I cubic | Table I − measured |\n|---|---|---|---|---|"
    );
    for s in summary.states.iter().filter(|s| s.nu <= 0.5 + 1e-12) {
        if let Some((_, p, _)) = paper::TABLE_I.iter().find(|(n, _, _)| *n == s.n) {
            let Some(m) = measured_ratio(s, Transport::Diffusion) else {
                continue;
            };
            let t = cubic(p, s.nu);
            let _ = writeln!(
                w,
                "| {} | {} | {} | {t:.4} | {:+.4} |",
                s.n,
                s.nu,
                pm(m.y, m.sigma),
                t - m.y
            );
        }
    }
    let _ = writeln!(w);

    let _ = writeln!(w, "## Every fit\n\n```text\n{}```\n", fits_text(fits));

    let _ = writeln!(w, "## The states\n");
    let _ = writeln!(
        w,
        "| N | ν | lattice | trajectories | D/D_E | η/η_E | ζ/ζ_E | λ/λ_E | λ_kin/λ_col | Z |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for s in &summary.states {
        let _ = writeln!(w, "{}", state_row(s));
    }
    // the summary's notes already hold D's window notes: each note once per state
    let mut notes: Vec<String> = Vec::new();
    for s in &summary.states {
        for n in s
            .notes
            .iter()
            .chain(&s.analysis.notes)
            .chain(s.analysis.diffusion_window_notes().iter())
        {
            let line = format!("* N = {}, ν = {}: {n}", s.n, s.nu);
            if !notes.contains(&line) {
                notes.push(line);
            }
        }
    }
    if !notes.is_empty() {
        let _ = writeln!(w, "\nNotes on the states (numbers to read with care):\n");
        for n in notes {
            let _ = writeln!(w, "{n}");
        }
    }
    let _ = writeln!(w);

    let _ = writeln!(w, "## Figures\n");
    for f in figures {
        let link = |p: &std::path::Path| {
            let name = p
                .file_name()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            match figure_dir {
                Some(d) => d.join(&name).display().to_string(),
                None => name,
            }
        };
        match (
            &f.note,
            f.files
                .iter()
                .find(|p| p.extension().is_some_and(|e| e == "png"))
                .or(f.files.first()),
        ) {
            (None, Some(p)) => {
                let all: Vec<String> = f
                    .files
                    .iter()
                    .map(|p| {
                        format!(
                            "[{}]({})",
                            p.extension().unwrap().to_string_lossy(),
                            link(p)
                        )
                    })
                    .collect();
                let _ = writeln!(
                    w,
                    "### {}\n\n{} ({}).\n\n![{}]({})\n",
                    f.title,
                    capitalised(&f.description),
                    all.join(", "),
                    f.file_stem,
                    link(p)
                );
            }
            (note, _) => {
                let _ = writeln!(
                    w,
                    "### {}\n\nNot drawn: {}.\n",
                    f.title,
                    note.as_deref().unwrap_or("no data")
                );
            }
        }
    }
    (md, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_carry_the_digits_of_their_error_bar() {
        assert_eq!(pm(1.234_56, Some(0.012)), "1.235 ± 0.012");
        assert_eq!(pm(40.21, Some(1.3)), "40.2 ± 1.3");
        assert_eq!(pm(2.0, None), "2.0000 (no error bar)");
    }

    fn poor_line_fit() -> Fit {
        // a straight line through points that scatter far beyond their error bars
        let pts: Vec<FitPoint> = [(0.0, 0.0), (1.0, 2.0), (2.0, 1.0), (3.0, 4.0), (4.0, 3.0)]
            .iter()
            .map(|&(x, y)| FitPoint::new(x, y, Some(0.1)))
            .collect();
        fit_linear("line", &["a", "b"], &pts, |x| vec![1.0, x]).unwrap()
    }

    #[test]
    fn a_poor_fit_is_judged_with_birge_scaled_errors() {
        let f = poor_line_fit();
        assert!(f.is_poor());
        let c = f.chi2_per_dof.unwrap();
        let raw = f.parameter("b").unwrap().stderr.unwrap();
        let ((v, se), note) = birge(&f, "b").unwrap();
        assert_eq!(v, f.parameter("b").unwrap().value);
        assert!((se.unwrap() - raw * c.sqrt()).abs() < 1e-12 * raw.max(1.0));
        assert!(note.contains("Birge"), "{note}");
    }

    #[test]
    fn a_good_fit_keeps_its_errors() {
        let pts: Vec<FitPoint> = [(0.0, 0.05), (1.0, 0.98), (2.0, 2.03), (3.0, 2.96)]
            .iter()
            .map(|&(x, y)| FitPoint::new(x, y, Some(0.05)))
            .collect();
        let f = fit_linear("line", &["a", "b"], &pts, |x| vec![1.0, x]).unwrap();
        assert!(!f.is_poor());
        let ((_, se), note) = birge(&f, "b").unwrap();
        assert_eq!(se, f.parameter("b").unwrap().stderr);
        assert!(note.is_empty());
    }

    #[test]
    fn a_symbol_at_a_sentence_start_is_not_upper_cased() {
        assert_eq!(capitalised("η/η_E against ν"), "η/η_E against ν");
        assert_eq!(capitalised("the ratio"), "The ratio");
    }

    #[test]
    fn verdicts_count_combined_standard_errors() {
        assert_eq!(
            judge(Some((1.0, Some(0.03))), 1.05, Some(0.04)),
            "agrees (1.0 SE)"
        );
        assert_eq!(
            judge(Some((1.49, Some(0.02))), 1.6761, Some(0.0004)),
            "differs (9.3 SE)"
        );
        assert_eq!(judge(None, 1.0, None), "not measured");
        assert!(judge(Some((1.0, None)), 1.1, None).starts_with("no error bar"));
    }
}
