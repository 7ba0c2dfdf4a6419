//! Figs. 8 and 10: λ_kin/λ_col against ν, and λ/λ_E − 1 of the dense states.

use super::{colour, grid, line, nu_range, points, Chart, Drawn, Figure, Inputs, Style, GREY};
use crate::reproduction::fits::{self, heat_ratio_point};
use crate::reproduction::paper;
use helfand_analysis::Transport;
use helfand_engine::theory::{Enskog, LudingParams};

/// Fig. 10 shows the states from this ν on (the paper's transition region is ν > 0.65).
pub const FIG10_NU_FROM: f64 = 0.6;

/// Fig. 8: λ_kin/λ_col on a log axis.
pub fn heat_ratio(inputs: &Inputs) -> Chart {
    let (summary, fits) = (inputs.summary, inputs.fits);
    let sizes = summary.sizes();
    let (nu_lo, nu_hi) = nu_range(summary);
    let mut series = Vec::new();
    for (i, &n) in sizes.iter().enumerate() {
        let data: Vec<(f64, f64, Option<f64>)> = summary
            .states_of(n)
            .filter_map(heat_ratio_point)
            .map(|p| (p.x, p.y, p.sigma))
            .collect();
        series.push(points(format!("N = {n}"), colour(i), data));
        if let Some(f) = fits
            .heat_ratio
            .iter()
            .find(|e| e.n == Some(n))
            .and_then(|e| e.fit.as_ref())
        {
            let v = f.values();
            series.push(line(
                format!("fit A·exp(−ν/b), N = {n}"),
                colour(i),
                grid(f.x_range[0], f.x_range[1], 60)
                    .into_iter()
                    .map(|x| (x, v[0] * (-x / v[1]).exp()))
                    .collect(),
                false,
            ));
        }
    }
    let (a, b) = (paper::HEAT_RATIO_A.value, paper::HEAT_RATIO_B.value);
    series.push(line(
        "paper, Fig. 8: 45·exp(−ν/0.083)",
        GREY,
        grid(nu_lo, nu_hi, 80)
            .into_iter()
            .map(|x| (x, a * (-x / b).exp()))
            .collect(),
        true,
    ));
    Chart {
        file_stem: "fig08-heat-ratio".to_string(),
        title: "Fig. 8 analogue: λ_kin/λ_col against ν".to_string(),
        x_label: "packing fraction ν".to_string(),
        y_label: "λ_kin/λ_col (kinetic–kinetic over collisional–collisional part)".to_string(),
        x_log: false,
        y_log: true,
        x_ticks: None,
        panel: None,
        y_range: None,
        series,
        description: "the ratio of the kinetic–kinetic to the collisional–collisional part of λ (log axis) with our fit A·exp(−ν/b) per N and the paper's 45·exp(−ν/0.083) at N = 2401 (dashed)".to_string(),
    }
}

/// Fig. 10: λ/λ_E − 1 of the dense states, with Henderson's g₂ and with Luding's (tagged:
/// ν_c = 0.71, m₀ = 0.01, as the paper's starred series).
pub fn heat_dense(inputs: &Inputs) -> Drawn {
    let summary = inputs.summary;
    let sizes = summary.sizes();
    let tagged = LudingParams {
        nu_c: 0.71,
        m0: 0.01,
    };
    let mut series = Vec::new();
    let mut not_positive = 0;
    for (i, &n) in sizes.iter().enumerate() {
        let dense: Vec<_> = summary
            .states_of(n)
            .filter(|s| s.nu >= FIG10_NU_FROM - 1e-12)
            .collect();
        if dense.is_empty() {
            continue;
        }
        // the paper's axis is logarithmic: only positive deviations can be drawn
        let henderson: Vec<(f64, f64, Option<f64>)> = dense
            .iter()
            .filter_map(|s| fits::measured_ratio(s, Transport::HeatConductivity))
            .map(|p| (p.x, p.y - 1.0, p.sigma))
            .collect();
        not_positive += henderson.iter().filter(|p| p.1 <= 0.0).count();
        let henderson: Vec<_> = henderson.into_iter().filter(|p| p.1 > 0.0).collect();
        // the paper's symbols: open with Henderson's g₂, filled with Luding's (its starred series)
        let mut h = points(format!("N = {n}, Henderson g₂"), colour(i), henderson);
        if let Style::Points { hollow, .. } = &mut h.style {
            *hollow = true;
        }
        series.push(h);
        let luding_data: Vec<(f64, f64, Option<f64>)> = dense
            .iter()
            .filter_map(|s| {
                let p = fits::measured_ratio(s, Transport::HeatConductivity)?;
                let k = Enskog::henderson(s.nu).heat_conductivity
                    / Enskog::luding(s.nu, tagged).heat_conductivity;
                Some((p.x, p.y * k - 1.0, p.sigma.map(|e| e * k)))
            })
            .collect();
        not_positive += luding_data.iter().filter(|p| p.1 <= 0.0).count();
        let luding_data: Vec<_> = luding_data.into_iter().filter(|p| p.1 > 0.0).collect();
        series.push(points(
            format!("N = {n}*, Luding g₂ (ν_c = 0.71, m₀ = 0.01)"),
            colour(i),
            luding_data,
        ));
    }
    if series.is_empty() {
        Drawn::Skipped(Figure {
            file_stem: "fig10-heat-dense".to_string(),
            title: "Fig. 10 analogue".to_string(),
            description: String::new(),
            files: vec![],
            note: Some(format!("no state at ν ≥ {FIG10_NU_FROM}")),
        })
    } else {
        let hi = summary
            .states
            .iter()
            .map(|s| s.nu)
            .fold(FIG10_NU_FROM, f64::max);
        series.push(line(
            "paper: λ/λ_E − 1 = 0.15",
            GREY,
            vec![(FIG10_NU_FROM, 0.15), (hi, 0.15)],
            true,
        ));
        Drawn::Chart(Chart {
            file_stem: "fig10-heat-dense".to_string(),
            title: "Fig. 10 analogue: λ/λ_E − 1 of the dense states".to_string(),
            x_label: "packing fraction ν".to_string(),
            y_label: "λ/λ_E − 1".to_string(),
            x_log: false,
            y_log: true,
            x_ticks: None,
            panel: None,
            y_range: None,
            series,
            description: format!("λ/λ_E − 1 for ν ≥ 0.6 with Henderson's g₂ and with Luding's g₂ᴸ at the paper's ν_c = 0.71, m₀ = 0.01 (its starred series; same colour per N, another marker; open symbols with Henderson's g₂ and filled with Luding's, as the paper's), and the paper's constant 0.15 (dashed); log axis as the paper's, so the {not_positive} point(s) at or below Enskog (λ/λ_E ≤ 1) are not drawn: they are in the table of states"),
        })
    }
}
