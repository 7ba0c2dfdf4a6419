//! Fig. 4: D/D_E against N at ν = 0.5.

use super::{colour, line, log_grid, points, Chart, Drawn, Figure, Inputs};
use crate::reproduction::{fits, paper};
use helfand_analysis::fit::Fit;
use helfand_analysis::Transport;

/// Fig. 4: D(N) at ν = 0.5 with the exponential forms and the finite-box ln L form.
pub fn diffusion_size(inputs: &Inputs) -> Drawn {
    let fits = inputs.fits;
    let study = &fits.size_study;
    if study.points.is_empty() {
        Drawn::Skipped(Figure {
            file_stem: "fig04-diffusion-size".to_string(),
            title: "Fig. 4 analogue".to_string(),
            description: String::new(),
            files: vec![],
            note: Some(format!(
                "no state at ν = {} with a value of D and η{}",
                study.nu,
                without_value(inputs, study.nu)
            )),
        })
    } else {
        let n_lo = study.points.first().unwrap().0 as f64 * 0.8;
        let n_hi = study.points.last().unwrap().0 as f64 * 1.25;
        let ns = log_grid(n_lo, n_hi, 80);
        let mut series = vec![points(
            format!("ν = {}", study.nu),
            colour(0),
            study
                .points
                .iter()
                .map(|&(n, y, e)| (n as f64, y, e))
                .collect(),
        )];
        let draw = |f: &Fit, model: &dyn Fn(f64, &[f64]) -> f64| -> Vec<(f64, f64)> {
            let v = f.values();
            ns.iter().map(|&n| (n, model(n, &v))).collect()
        };
        let exp_model = |n: f64, v: &[f64]| {
            v[0] - v[1] * (-n / v.get(2).copied().unwrap_or(paper::SIZE_N0.value)).exp()
        };
        if let Some(f) = &study.exponential_paper_n0.fit {
            series.push(line(
                "D_inf − D₀·exp(−N/900) (paper's form and N₀)",
                colour(1),
                draw(f, &exp_model),
                true,
            ));
        }
        if let Some(f) = &study.exponential_free_n0.fit {
            series.push(line(
                "D_inf − D₀·exp(−N/N₀), N₀ free",
                colour(3),
                draw(f, &exp_model),
                true,
            ));
        }
        if let (Some(f), Some(s)) = (&study.finite_box.fit, study.predicted_slope_per_ln_l) {
            let n_ref = study.points.first().unwrap().0 as f64;
            series.push(line(
                "finite-box hydrodynamics, slope from η and D",
                colour(2),
                draw(f, &|n, v| v[0] + s * 0.5 * (n / n_ref).ln()),
                false,
            ));
        }
        Drawn::Chart(Chart {
            file_stem: "fig04-diffusion-size".to_string(),
            title: format!("Fig. 4 analogue: D/D_E against N at ν = {}", study.nu),
            x_label: "number of disks N".to_string(),
            y_label: "D/D_E".to_string(),
            x_log: true,
            y_log: false,
            // a tick at every size measured (plotters would label only 1000–3000)
            x_ticks: Some(study.points.iter().map(|p| p.0 as f64).collect()),
            panel: None,
            y_range: None,
            series,
            description: format!("D/D_E against N at ν = 0.5 (log N axis) with the paper's exponential form (N₀ = 900 and free) and the finite-box hydrodynamic ln L form whose slope follows from the measured η and D{}", without_value(inputs, study.nu)),
        })
    }
}

/// "; no value of D or η (no plateau, or a solid) at N = …" for the sizes with a state at `nu`
/// that the size study leaves out, or "".
fn without_value(inputs: &Inputs, nu: f64) -> String {
    let missing: Vec<String> = inputs
        .summary
        .states
        .iter()
        .filter(|s| (s.nu - nu).abs() < 1e-9)
        .filter(|s| {
            fits::measured_ratio(s, Transport::Diffusion).is_none()
                || fits::measured_ratio(s, Transport::ShearViscosity).is_none()
        })
        .map(|s| s.n.to_string())
        .collect();
    if missing.is_empty() {
        String::new()
    } else {
        format!(
            "; left out for want of a value of D or η (no plateau, or a solid): N = {}",
            missing.join(", ")
        )
    }
}
