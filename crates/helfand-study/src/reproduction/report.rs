//! The text of `helfand fit` and of REPRODUCTION.md: every fit with ± SE, χ²/dof, range and
//! notes, and every number of the paper beside ours with a verdict.

use super::fits::{heat_ratio_point, ratio_point, FitEntry, SweepFits};
use super::paper::{self, Printed};
use super::plots::Figure;
use crate::sweep::{StateSummary, Summary};
use helfand_analysis::fit::{cubic, fit_linear, Fit, FitPoint};
use helfand_analysis::Transport;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// The ν at which our measured D/D_E is compared with Table I's cubic directly.
pub const TABLE_I_CHECK_NUS: [f64; 2] = [0.3, 0.5];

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

/// `note` plus, for a fit whose χ²/dof is far above 1, that its standard errors understate the
/// uncertainty (so a verdict in standard errors from it reads as too sharp).
fn with_fit_quality(note: &str, fit: Option<&Fit>) -> String {
    match fit {
        Some(f) if f.is_poor() => format!(
            "{note} (poor fit, χ²/dof = {:.1}: the ± understates the uncertainty)",
            f.chi2_per_dof.unwrap_or(f64::NAN)
        ),
        _ => note.to_string(),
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

/// Where D/D_E crosses 1 between neighbouring states of size `n` (linear interpolation; SE from
/// the two points' errors): the first downward crossing above ν = 0.5.
fn diffusion_crossing(summary: &Summary, n: usize) -> Option<(f64, Option<f64>)> {
    let pts: Vec<FitPoint> = summary
        .states_of(n)
        .map(|s| ratio_point(s, Transport::Diffusion))
        .collect();
    pts.windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        if a.x < 0.5 || !(a.y >= 1.0 && b.y < 1.0) {
            return None;
        }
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
        Some((nu, se))
    })
}

/// The ν of λ/λ_E's maximum for size `n`: the vertex of the parabola through the highest state
/// and its two neighbours (SE propagated); `None` when the maximum is at an end of the grid.
fn heat_maximum(summary: &Summary, n: usize) -> Option<(f64, Option<f64>)> {
    let pts: Vec<FitPoint> = summary
        .states_of(n)
        .map(|s| ratio_point(s, Transport::HeatConductivity))
        .collect();
    let i = (0..pts.len()).max_by(|&a, &b| pts[a].y.total_cmp(&pts[b].y))?;
    if i == 0 || i + 1 == pts.len() {
        return None;
    }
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
    Some((nu, se))
}

fn fit_param(f: &Fit, name: &str) -> Option<(f64, Option<f64>)> {
    f.parameter(name).map(|p| (p.value, p.stderr))
}

/// Every comparison with the paper, in the order of REPRODUCTION.md's table.
pub fn verdicts(summary: &Summary, fits: &SweepFits) -> Vec<Verdict> {
    let mut out = Vec::new();
    // Table I
    for (n, coeffs, errs) in paper::TABLE_I {
        let ours = fits
            .cubic
            .iter()
            .find(|e| e.n == Some(n) && e.quantity.starts_with("D/"))
            .and_then(|e| e.fit.as_ref());
        for (k, name) in ["a", "b", "c", "d"].iter().enumerate() {
            out.push(verdict(
                format!("Table I, N = {n}: {name}"),
                Printed {
                    value: coeffs[k],
                    stderr: Some(errs[k]),
                    rounding: errs[k] / 2.0,
                    source: paper::TABLE_I_SOURCE,
                },
                ours.and_then(|f| fit_param(f, name)),
                &with_fit_quality("", ours),
            ));
        }
    }
    // Table I's cubic against our measured D/D_E at ν = 0.3 and 0.5 (a sharper test than the
    // coefficients, whose errors are large on few states); the cubic's value taken with the
    // rounding of its coefficients propagated
    for nu in TABLE_I_CHECK_NUS {
        for (n, coeffs, errs) in paper::TABLE_I {
            let ours = summary
                .states_of(n)
                .find(|s| (s.nu - nu).abs() < 1e-9)
                .map(|s| {
                    let p = ratio_point(s, Transport::Diffusion);
                    (p.y, p.sigma)
                });
            let rounding = (0..4)
                .map(|k| (errs[k] * nu.powi(k as i32)).powi(2))
                .sum::<f64>()
                .sqrt();
            out.push(verdict(
                format!("Table I cubic at ν = {nu}, N = {n}: D/D_E"),
                Printed {
                    value: (cubic(&coeffs, nu) * 1e4).round() / 1e4,
                    stderr: Some((rounding * 1e4).ceil() / 1e4),
                    rounding,
                    source: paper::TABLE_I_SOURCE,
                },
                ours,
                "",
            ));
        }
    }
    // Eq. 33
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
    let pole_note = pole.map_or(String::new(), |e| {
        let unconstrained = e.fit.as_ref().is_some_and(|f| {
            f.notes
                .iter()
                .any(|n| n.contains("do not constrain") || n.contains("inside"))
        });
        format!(
            " ({}{})",
            e.n.map_or("all N ≥ 625".to_string(), |n| format!("N = {n}")),
            if unconstrained {
                "; not constrained by the points, see the fit notes"
            } else {
                ""
            }
        )
    });
    let pole_fit = pole.and_then(|e| e.fit.as_ref());
    let pole_note = with_fit_quality(&pole_note, pole_fit);
    for (item, printed, name) in [
        ("Eq. 33: c", paper::POLE_C, "c"),
        ("Eq. 33: ν_η", paper::POLE_NU_ETA, "nu_eta"),
    ] {
        let mut v = verdict(
            item,
            printed,
            pole_fit.and_then(|f| fit_param(f, name)),
            &pole_note,
        );
        if pole_note.contains("not constrained") {
            v.verdict = "not determined: the points do not constrain the fit".to_string();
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
    let heat_note = heat.and_then(|e| e.n).map_or(String::new(), |n| {
        if n == paper::HEAT_RATIO_N {
            String::new()
        } else {
            format!(" (N = {n}; the paper's is N = {})", paper::HEAT_RATIO_N)
        }
    });
    let heat_fit = heat.and_then(|e| e.fit.as_ref());
    let heat_note = with_fit_quality(&heat_note, heat_fit);
    out.push(verdict(
        "Fig. 8: A of λ_kin/λ_col = A·exp(−ν/b)",
        paper::HEAT_RATIO_A,
        heat_fit.and_then(|f| fit_param(f, "A")),
        &heat_note,
    ));
    out.push(verdict(
        "Fig. 8: b",
        paper::HEAT_RATIO_B,
        heat_fit.and_then(|f| fit_param(f, "b")),
        &heat_note,
    ));
    let equal = heat_fit.and_then(|f| {
        let v = f.values();
        // A e^(−ν/b) = 1 at ν = b ln A
        (v[0] > 0.0).then(|| {
            (
                v[1] * v[0].ln(),
                f.propagated_stderr(&[v[1] / v[0], v[0].ln()]),
            )
        })
    });
    out.push(verdict(
        "λ_kin = λ_col at ν",
        paper::HEAT_PARTS_EQUAL_NU,
        equal,
        &heat_note,
    ));
    // Fig. 4
    let n0_fit = fits.size_study.exponential_free_n0.fit.as_ref();
    let n0 = n0_fit.and_then(|f| fit_param(f, "N0"));
    out.push(verdict(
        "Fig. 4: N₀ of D_∞ − D₀·exp(−N/N₀) at ν = 0.5",
        paper::SIZE_N0,
        n0,
        &if n0.is_none() {
            " (needs ≥ 3 sizes at ν = 0.5)".to_string()
        } else {
            with_fit_quality("", n0_fit)
        },
    ));
    // Fig. 2, Fig. 9 and Z, at the largest N of the widest density sweep
    let big = summary.density_sweep_size();
    let at = big.map_or(String::new(), |n| format!(" (N = {n})"));
    let crossing = big.and_then(|n| diffusion_crossing(summary, n));
    out.push(verdict(
        "Fig. 2: D = D_E crossing at ν",
        paper::DIFFUSION_CROSSING_NU,
        crossing,
        &if crossing.is_none() {
            format!("{at}: D/D_E does not fall through 1 between two states above ν = 0.5")
        } else {
            at.clone()
        },
    ));
    let maximum = big.and_then(|n| heat_maximum(summary, n));
    out.push(verdict(
        "Fig. 9: ν of λ/λ_E's maximum",
        paper::HEAT_MAXIMUM_NU,
        maximum,
        &if maximum.is_none() {
            format!("{at}: the largest λ/λ_E is at an end of the ν grid")
        } else {
            at.clone()
        },
    ));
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
            &at,
        ));
    }
    out
}

fn state_row(s: &StateSummary) -> String {
    let r = |t: Transport| {
        let c = &s.analysis.coefficients[t];
        pm(c.ratio_enskog, c.ratio_enskog_stderr)
    };
    let heat = heat_ratio_point(s).map_or("—".to_string(), |p| pm(p.y, p.sigma));
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        s.n,
        s.nu,
        s.lattice.map_or("—", |l| l.name()),
        s.seeds.len().max(s.analysis.trajectories),
        r(Transport::Diffusion),
        r(Transport::ShearViscosity),
        r(Transport::BulkViscosity),
        r(Transport::HeatConductivity),
        heat,
        pm(s.analysis.pressure.z, s.analysis.pressure.z_stderr),
    )
}

fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    match chars.next() {
        Some(c) => c.to_uppercase().chain(chars).collect(),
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
    let v = verdicts(summary, fits);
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
        "Error bars are standard errors over trajectories (one trajectory: jackknife over time blocks). A verdict says *agrees* when ours and the paper's differ by at most {AGREEMENT_SE} combined standard errors (the paper's printed uncertainty where it gives one, else none), *differs* otherwise, with the number of standard errors; *not measured* when the sweep lacks the states.\n"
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
        "* **D and Table I.** Our D is the plateau of the MSD slope in the finite periodic box: in 2D the slope grows like ln t (the t⁻¹ velocity tail) until the box cuts the tail off, so D grows like ln L with the box. In the validation runs of the helfand repository (its VALIDATION.md, sections \"The D discrepancy\" and \"Density dependence of the gap\", and docs/physics-notes.md) Table I lies ≈ 0.08 σ√(k_BT/m) above our plateaus at every ν and N measured there, no analysis choice tried reproduces it, and an independently written EDMD gets our values; we report our plateau and never tune the procedure towards Table I. The cubic coefficients therefore differ by many of the paper's (tiny) printed uncertainties, and so may the D = D_E crossing.\n\
* **D(N) at ν = 0.5.** The paper reads a saturation D_∞ − D₀ e^(−N/N₀) into its data; hydrodynamics predicts a ln L growth without a limit in 2D. The fits below say which describes our data better.\n\
* **Eq. 33 and the dense states.** The divergence is fitted over a dense range fixed in advance ({}–{}); with few dense states, or states that are not equilibrated (see the state notes), c and ν_η are poorly constrained: the fit notes say so.\n\
* **Numbers printed without an uncertainty** (Fig. 8's 45 and 0.083, N₀ = 900, ν ≈ 0.30, 0.69, 0.55) are given half a unit of their last printed digit as uncertainty; the paper's Fig. 8 fit is for N = 2401, ours for the N named. The D = D_E crossing is interpolated linearly between the two states it falls between, λ's maximum is the vertex of the parabola through the highest state and its neighbours: both depend on the ν grid.\n\
* **Z.** The pressure references are the accurate fluid-branch values of the physics notes (not the paper); finite-size effects appear near ν ≈ 0.70.\n",
        super::fits::POLE_NU_FROM,
        super::fits::POLE_NU_TO
    );

    let _ = writeln!(w, "## Table I beside our Eq. 32 fits of D/D_E\n");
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
            let m = ratio_point(s, Transport::Diffusion);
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
    let notes: Vec<String> = summary
        .states
        .iter()
        .flat_map(|s| {
            s.notes
                .iter()
                .chain(&s.analysis.notes)
                .chain(s.analysis.diffusion_window_notes().iter())
                .map(move |n| format!("* N = {}, ν = {}: {n}", s.n, s.nu))
                .collect::<Vec<_>>()
        })
        .collect();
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
