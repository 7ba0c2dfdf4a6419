//! The verdicts of REPRODUCTION.md and their numbers: every number of the paper beside ours,
//! judged by combined standard errors ([`judge`]), with the derived quantities they need (the
//! D = D_E crossing, λ's maximum, Table I as a curve, Birge-scaled parameters, Sec. IV A's
//! tails).

use crate::reproduction::fits::{measured_ratio, FitEntry, SweepFits, CUBIC_NU_MAX};
use crate::reproduction::paper::{self, Printed};
use crate::sweep::{Summary, SweepDir};
use helfand_analysis::fit::{self, cubic, fit_linear, Fit, FitPoint};
use helfand_analysis::Transport;
use serde::Serialize;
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
    // a pole fitted below it follows the end of the range: when it moves by more than twice its
    // own error over the ends tried, the range sets it, not the data; c, fitted with it, then
    // is not determined either
    let set_by_range = {
        let vals: Vec<f64> = by_range.iter().map(|r| r.1).collect();
        let spread = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - vals.iter().copied().fold(f64::INFINITY, f64::min);
        let se = pole_fit
            .and_then(|f| birge(f, "nu_eta"))
            .and_then(|((_, se), _)| se)
            .unwrap_or(0.0);
        (pole_fit.is_some() && vals.len() > 1 && spread > 2.0 * se).then_some((spread, se))
    };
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
        if let Some((spread, se)) = set_by_range {
            v.verdict = if name == "nu_eta" {
                format!(
                    "not determined: ν_η moves by {spread:.3} with the end of the fit range (its error is {se:.3}); set by the range, not the data"
                )
            } else {
                "not determined: fitted together with ν_η, which the end of the fit range sets (next row)".to_string()
            };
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
            format!(
                " ({} size(s) at ν = {} with a value of D and η; needs ≥ 3)",
                st.points.len(),
                st.nu
            )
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
            v.verdict = if r < 1.0 {
                format!(
                    "contradicted: the early slope is {:.0} % below the plateau ({:.1} SE); the t⁻¹ tail raises the MSD slope until the box cuts it off",
                    100.0 * (1.0 - r),
                    (1.0 - r).abs() / se
                )
            } else {
                format!(
                    "contradicted: the early slope is {:.0} % above the plateau ({:.1} SE): the MSD slope falls with the lag",
                    100.0 * (r - 1.0),
                    (r - 1.0) / se
                )
            };
        }
    }
    // no plateau: D's slope still rises at the largest lag; its 2σ lower bound against the early
    // slope still decides whether the slope grows
    if let (Some(e), None, Some(s)) = (early, plateau, state) {
        let d = &s.analysis.coefficients[Transport::Diffusion];
        if let Some(lower) = d.convergence.lower_bound.map(|l| l / d.enskog) {
            let at = big.map_or(String::new(), |n| format!("N = {n}"));
            let reach = d.convergence.largest_lag_te;
            let rises = lower > e;
            v.ours = format!(
                "≤ {:.3}{}",
                e / lower,
                bracket(&[
                    &at,
                    &format!("slope {e:.3} D_E on [5, 20] t_E; no D plateau to {reach:.0} t_E, D ≥ {lower:.3} D_E there (2σ lower bound)"),
                    if rises { "" } else { "the bound does not exceed the early slope" },
                ])
            );
            v.verdict = if rises {
                format!(
                    "contradicted: the MSD slope rises from {e:.3} D_E on [5, 20] t_E to at least {lower:.3} D_E by {reach:.0} t_E (no plateau); the t⁻¹ tail raises it until the box cuts it off"
                )
            } else {
                "not measured".to_string()
            };
        }
    }
    v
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
