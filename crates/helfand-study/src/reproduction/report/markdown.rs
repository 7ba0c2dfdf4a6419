//! The text of `helfand fit` and of REPRODUCTION.md: every fit with ± SE, χ²/dof, range and
//! notes, the verdict table ([`super::verdict`]), the states and the figures.

use super::verdict::{pm, verdicts, Verdict, AGREEMENT_SE};
use crate::reproduction::figures::Figure;
use crate::reproduction::fits::{heat_ratio_point, measured_ratio, FitEntry, SweepFits};
use crate::reproduction::paper;
use crate::sweep::{StateSummary, Summary};
use helfand_analysis::fit::cubic;
use helfand_analysis::{Status, Transport};
use std::fmt::Write;
use std::path::Path;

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
        crate::reproduction::fits::POLE_NU_FROM,
        crate::reproduction::fits::POLE_NU_TO,
        crate::reproduction::fits::POLE_RANGE_ENDS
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
    fn a_symbol_at_a_sentence_start_is_not_upper_cased() {
        assert_eq!(capitalised("η/η_E against ν"), "η/η_E against ν");
        assert_eq!(capitalised("the ratio"), "The ratio");
    }
}
