//! Fig. 6: η/η_E − 1 against the distance to the pole, log–log.

use super::{colour, line, log_grid, points, Chart, Inputs, GREY};
use crate::reproduction::fits;
use crate::reproduction::paper;
use helfand_analysis::Transport;
use plotters::style::RGBColor;

/// Fig. 6: η/η_E − 1 against the distance to the pole, log–log (a power law is a straight
/// line there): x = ν_η − ν with ν_η of our Eq. 33 fit over all N ≥ 625 (or the largest N);
/// states at or past that pole are left out.
pub fn shear_divergence(inputs: &Inputs) -> Chart {
    let (summary, fits) = (inputs.summary, inputs.fits);
    let sizes = summary.sizes();
    let main = fits
        .pole
        .iter()
        .find(|e| e.n.is_none() && e.fit.is_some())
        .or_else(|| fits.pole.iter().rev().find(|e| e.fit.is_some()))
        .and_then(|e| e.fit.as_ref());
    // without an Eq. 33 fit the paper's pole is the reference of the axis
    let (nu_eta, whose) = match main {
        Some(f) => (f.values()[1], "our Eq. 33 fit"),
        None => (
            paper::POLE_NU_ETA.value,
            "the paper's, no Eq. 33 fit of ours",
        ),
    };
    let mut series = Vec::new();
    let mut past = 0;
    for (i, &n) in sizes.iter().enumerate() {
        let mut data: Vec<(f64, f64, Option<f64>)> = Vec::new();
        for s in summary
            .states_of(n)
            .filter(|s| s.nu >= fits::POLE_NU_FROM - 1e-12)
        {
            let Some(p) = fits::measured_ratio(s, Transport::ShearViscosity) else {
                continue;
            };
            if s.nu >= nu_eta || p.y <= 1.0 {
                past += 1;
                continue;
            }
            data.push((nu_eta - s.nu, p.y - 1.0, p.sigma));
        }
        if !data.is_empty() {
            series.push(points(format!("N = {n}"), colour(i), data));
        }
    }
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.data.iter().map(|p| p.0))
        .collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min).min(0.005);
    let hi = xs.iter().copied().fold(0.0, f64::max).max(0.2);
    if let Some(main) = main {
        let v = main.values();
        series.push(line(
            format!("our Eq. 33: {:.4}/(ν_η − ν), ν_η = {:.4}", v[0], v[1]),
            RGBColor(0, 0, 0),
            log_grid(lo, hi, 60)
                .into_iter()
                .map(|x| (x, v[0] / x))
                .collect(),
            false,
        ));
    }
    if let Some(f) = fits
        .pole_free_exponent
        .as_ref()
        .and_then(|e| e.fit.as_ref())
    {
        let w = f.values();
        // its own pole: y = c (ν_η' − ν)^(−γ) with ν = ν_η − x
        let data: Vec<(f64, f64)> = log_grid(lo, hi, 80)
            .into_iter()
            .filter_map(|x| {
                let d = w[1] - (nu_eta - x);
                (d > 0.0).then(|| (x, w[0] * d.powf(-w[2])))
            })
            .collect();
        series.push(line(
            format!(
                "free exponent: c·(ν_η − ν)^(−γ), ν_η = {:.3}, γ = {:.2}",
                w[1], w[2]
            ),
            // a colour no size of the sweep has
            colour(sizes.len()),
            data,
            false,
        ));
    }
    let (c, paper_nu) = (paper::POLE_C.value, paper::POLE_NU_ETA.value);
    series.push(line(
        "paper, Eq. 33: 0.037/(0.71 − ν)",
        GREY,
        log_grid(lo, hi, 80)
            .into_iter()
            .filter_map(|x| {
                let d = paper_nu - (nu_eta - x);
                (d > 0.0).then(|| (x, c / d))
            })
            .collect(),
        true,
    ));
    Chart {
        file_stem: "fig06-shear-divergence".to_string(),
        title: "Fig. 6 analogue: η/η_E − 1 against ν_η − ν".to_string(),
        x_label: format!("ν_η − ν (ν_η = {nu_eta:.4}, {whose})"),
        y_label: "η/η_E − 1".to_string(),
        x_log: true,
        y_log: true,
        x_ticks: None,
        panel: None,
        y_range: None,
        series,
        description: format!(
            "η/η_E − 1 of the dense states (ν ≥ {}, with a plateau) against the distance to the pole ν_η = {nu_eta:.4} ({whose}), log–log, so that Eq. 33 (slope −1, black) and the free-exponent fit (solid, coloured) can be told apart; the paper's 0.037/(0.71 − ν) dashed (it ends at its own pole). {past} state(s) at or past our pole, or with η/η_E ≤ 1, are left out",
            fits::POLE_NU_FROM
        ),
    }
}
