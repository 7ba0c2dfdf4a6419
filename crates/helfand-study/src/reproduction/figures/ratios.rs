//! Figs. 2/3, 5, 9 and ζ: X/X_E against ν per N, only where the convergence rule found a plateau.

use super::{colour, grid, line, nu_range, points, Chart, Inputs, Panel, Style, GREY};
use crate::reproduction::fits::{self, symbol};
use crate::reproduction::paper;
use helfand_analysis::fit::cubic;
use helfand_analysis::Transport;
use helfand_engine::theory::{Enskog, LudingParams};
use plotters::style::RGBColor;

/// Figs. 2, 3: D/D_E, with our Eq. 32 cubics and Table I's.
pub fn diffusion(inputs: &Inputs) -> Chart {
    ratio(
        inputs,
        Transport::Diffusion,
        "fig02-diffusion",
        "Figs. 2, 3",
    )
}

/// Fig. 5: η/η_E.
pub fn shear(inputs: &Inputs) -> Chart {
    ratio(inputs, Transport::ShearViscosity, "fig05-shear", "Fig. 5")
}

/// ζ/ζ_E (no figure in the paper).
pub fn bulk(inputs: &Inputs) -> Chart {
    ratio(
        inputs,
        Transport::BulkViscosity,
        "fig-bulk",
        "ζ (no figure in the paper)",
    )
}

/// Fig. 9: λ/λ_E.
pub fn heat(inputs: &Inputs) -> Chart {
    ratio(inputs, Transport::HeatConductivity, "fig09-heat", "Fig. 9")
}

// Figs. 2/3, 5, 9 and ζ: X/X_E against ν per N
fn ratio(inputs: &Inputs, t: Transport, stem: &str, fig: &str) -> Chart {
    let (summary, fits) = (inputs.summary, inputs.fits);
    let sizes = summary.sizes();
    let (nu_lo, nu_hi) = nu_range(summary);
    let luding = LudingParams::default();
    let s = symbol(t);
    let mut series = Vec::new();
    for (i, &n) in sizes.iter().enumerate() {
        // only the states with a value (a plateau); the paper fits Eq. 32 to D alone, so only
        // D's cubic (ours, beside Table I's) is drawn
        let data = summary
            .states_of(n)
            .filter_map(|st| fits::measured_ratio(st, t))
            .map(|p| (p.x, p.y, p.sigma))
            .collect();
        series.push(points(format!("N = {n}"), colour(i), data));
        if let Some(f) = fits
            .cubic
            .iter()
            .filter(|_| t == Transport::Diffusion)
            .find(|e| e.n == Some(n) && e.quantity.starts_with(&format!("{s}/")))
            .and_then(|e| e.fit.as_ref())
        {
            let v = f.values();
            series.push(line(
                format!("our Eq. 32 fit, N = {n}"),
                colour(i),
                grid(f.x_range[0], f.x_range[1], 60)
                    .into_iter()
                    .map(|x| (x, cubic(&v, x)))
                    .collect(),
                false,
            ));
        }
    }
    if t == Transport::Diffusion {
        for (i, (n, p, _)) in paper::TABLE_I.iter().enumerate() {
            let colour = sizes
                .iter()
                .position(|m| m == n)
                .map_or(colour(sizes.len() + i), colour);
            series.push(line(
                format!("paper, Table I, N = {n}"),
                colour,
                grid(0.0, 0.5, 60)
                    .into_iter()
                    .map(|x| (x, cubic(p, x)))
                    .collect(),
                true,
            ));
        }
    }
    let enskog =
        |nu: f64, g: fn(&Enskog) -> f64| g(&Enskog::luding(nu, luding)) / g(&Enskog::henderson(nu));
    let field: fn(&Enskog) -> f64 = match t {
        Transport::Diffusion => |e| e.diffusion,
        Transport::ShearViscosity => |e| e.shear_viscosity,
        Transport::BulkViscosity => |e| e.bulk_viscosity,
        Transport::HeatConductivity => |e| e.heat_conductivity,
    };
    series.push(line(
        "Enskog, Henderson g₂",
        RGBColor(0, 0, 0),
        vec![(nu_lo, 1.0), (nu_hi, 1.0)],
        false,
    ));
    series.push(line(
        "Enskog, Luding g₂ (ratio to Henderson)",
        GREY,
        grid(nu_lo, nu_hi, 120)
            .into_iter()
            .map(|x| (x, enskog(x, field)))
            .collect(),
        true,
    ));
    // the insets of the paper's Figs. 3 and 5 (the low density region enlarged): a side panel,
    // drawn only when a measured point lies there
    let measured_low = series.iter().any(|x| {
        matches!(x.style, Style::Points { .. }) && x.data.iter().any(|p| p.0 <= INSET_NU_MAX)
    });
    let (panel, panel_text) = match (paper_inset(t), measured_low) {
        (Some(which), true) => (
            Some(Panel {
                title: format!("ν up to {INSET_NU_MAX} enlarged (the inset of {which})"),
                x_range: (0.0, INSET_NU_MAX),
            }),
            format!(
                "; the side panel enlarges ν ≤ {INSET_NU_MAX}, as the inset of the paper's {which}"
            ),
        ),
        (Some(which), false) => (
            None,
            format!("; no measured point at ν ≤ {INSET_NU_MAX}, so no panel for the inset of the paper's {which}"),
        ),
        (None, _) => (None, String::new()),
    };
    // a size without any value is named as such in the legend (its states had no plateau)
    for x in series.iter_mut() {
        if matches!(x.style, Style::Points { .. }) && x.data.is_empty() {
            x.label.push_str(" (no value)");
        }
    }
    Chart {
        file_stem: stem.to_string(),
        title: format!("{fig} analogue: {s}/{s}_E against ν"),
        x_label: "packing fraction ν".to_string(),
        y_label: format!("{s}/{s}_E (Henderson g₂)"),
        x_log: false,
        y_log: false,
        x_ticks: None,
        panel,
        series,
        description: format!(
            "{s}/{s}_E (Henderson g₂) against ν for each N (one colour and marker each) with standard errors over trajectories, only where the convergence rule found a plateau (a size marked \"no value\" has none){}, Enskog with Henderson's g₂ (1) and Luding's g₂ᴸ (dashed grey){panel_text}",
            if t == Transport::Diffusion { "; our Eq. 32 cubic per N over ν ≤ 0.5 (solid) and the paper's Table I cubics (dashed, same colour per N)" } else { "; the paper fits no curve to it, and neither do we here" }
        ),
    }
}

/// The side panel of Figs. 2/3 and 5 shows ν up to this (the paper's insets enlarge "the low
/// density region").
pub const INSET_NU_MAX: f64 = 0.2;

/// The paper's figure whose inset the chart of `t` reproduces: Fig. 3 (D) and Fig. 5 (η).
fn paper_inset(t: Transport) -> Option<&'static str> {
    match t {
        Transport::Diffusion => Some("Fig. 3"),
        Transport::ShearViscosity => Some("Fig. 5"),
        _ => None,
    }
}
