//! Z(ν) against the equations of state, and its ratio to Henderson's (where they differ). No
//! figure of the paper; kept apart from `eos` (the melting study's figures of the `eos` command).

use super::{colour, grid, line, nu_range, points, Chart, Inputs, Style, GREY};
use crate::reproduction::paper;
use helfand_engine::theory::{Enskog, LudingParams};
use plotters::style::RGBColor;

/// Z = P/(n k_BT) against ν for each N, with Henderson's and Luding's EOS and the references.
pub fn pressure(inputs: &Inputs) -> Chart {
    z_chart(inputs, false)
}

/// Z over Henderson's EOS against ν, to show the deviations.
pub fn pressure_ratio(inputs: &Inputs) -> Chart {
    z_chart(inputs, true)
}

fn z_chart(inputs: &Inputs, ratio: bool) -> Chart {
    let summary = inputs.summary;
    let sizes = summary.sizes();
    let (nu_lo, nu_hi) = nu_range(summary);
    let luding = LudingParams::default();
    let scale = |nu: f64| if ratio { Enskog::henderson(nu).z } else { 1.0 };
    let mut series = Vec::new();
    let mut refs = points(
        "accurate fluid references (physics notes)",
        RGBColor(0, 0, 0),
        paper::PRESSURE_REFERENCES
            .iter()
            .map(|&(nu, z, e)| (nu, z / scale(nu), Some(e / scale(nu))))
            .collect(),
    );
    if let Style::Points { hollow, .. } = &mut refs.style {
        *hollow = true;
    }
    for (i, &n) in sizes.iter().enumerate() {
        let data = summary
            .states_of(n)
            .map(|s| {
                let p = &s.analysis.pressure;
                (s.nu, p.z / scale(s.nu), p.z_stderr.map(|e| e / scale(s.nu)))
            })
            .collect();
        series.push(points(format!("N = {n}"), colour(i), data));
    }
    series.push(line(
        "Henderson EOS 1 + 2ν g₂",
        RGBColor(0, 0, 0),
        grid(nu_lo, nu_hi, 120)
            .into_iter()
            .map(|x| (x, Enskog::henderson(x).z / scale(x)))
            .collect(),
        false,
    ));
    series.push(line(
        "Luding EOS 1 + 2ν g₂^L",
        GREY,
        grid(nu_lo, nu_hi, 120)
            .into_iter()
            .map(|x| (x, Enskog::luding(x, luding).z / scale(x)))
            .collect(),
        true,
    ));
    series.push(refs);
    let (stem, title, y_label, description) = if ratio {
        (
            "fig-pressure-ratio",
            "Z over Henderson's EOS against ν",
            "Z / (1 + 2ν g₂)",
            "Z divided by Henderson's EOS, to show the deviations: each N, Luding's EOS (dashed) and the accurate references (open circles)",
        )
    } else {
        (
            "fig-pressure",
            "Compressibility factor Z = P/(n k_BT) against ν",
            "Z = P/(n k_BT)",
            "Z from the virial for each N, Henderson's EOS (solid), Luding's global EOS (dashed) and the accurate fluid-branch references of the physics notes (open circles)",
        )
    };
    Chart {
        file_stem: stem.to_string(),
        title: title.to_string(),
        x_label: "packing fraction ν".to_string(),
        y_label: y_label.to_string(),
        x_log: false,
        y_log: false,
        x_ticks: None,
        panel: None,
        y_range: None,
        series,
        description: description.to_string(),
    }
}
