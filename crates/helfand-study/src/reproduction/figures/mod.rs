//! `helfand plot`: the analogues of the paper's Figs. 1–10 from a sweep directory, as SVG and/or
//! PNG. Each figure is a function of the loaded [`Inputs`] returning its [`Chart`] (data only,
//! or the note why it is not drawn), one module per kind of figure; [`render`] loads the inputs
//! before anything is drawn and draws every chart with one renderer for both formats.
//!
//! * [`curves`]: Fig. 1, the scaled Helfand curves of D, η, λ against the lag;
//! * [`ratios`]: Figs. 2/3, 5, 9 and ζ, X/X_E against ν per N;
//! * [`pole`]: Fig. 6, η/η_E − 1 against the distance to the pole;
//! * [`dt_scan`]: Fig. 7, η/η_E against the grid interval Δt;
//! * [`heat`]: Figs. 8 and 10, λ_kin/λ_col and λ/λ_E − 1 of the dense states;
//! * [`size`]: Fig. 4, D/D_E against N;
//! * [`pressure`]: Z against the equations of state (no figure in the paper; the `eos`
//!   command's figures are another study's).

pub mod curves;
pub mod dt_scan;
pub mod eos;
pub mod heat;
pub mod pole;
pub mod pressure;
pub mod ratios;
pub mod render;
pub mod size;

pub use heat::FIG10_NU_FROM;
pub use render::{
    charts, figure_size, missing_state_curves, off_scale, render_png, render_svg, sequential,
    write_figures, Chart, Drawn, Figure, FigureFormat, Inputs, OffScale, Panel, Series, Style,
    FIGURE_SIZE, GREY, PALETTE, PLOT_WIDTH,
};

use crate::sweep::Summary;
use plotters::style::RGBColor;

// the series builders every figure uses

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn grid(from: f64, to: f64, steps: usize) -> Vec<f64> {
    (0..=steps)
        .map(|i| from + (to - from) * i as f64 / steps as f64)
        .collect()
}

fn log_grid(from: f64, to: f64, steps: usize) -> Vec<f64> {
    grid(from.ln(), to.ln(), steps)
        .into_iter()
        .map(f64::exp)
        .collect()
}

fn line(label: impl Into<String>, colour: RGBColor, data: Vec<(f64, f64)>, dashed: bool) -> Series {
    Series {
        label: label.into(),
        colour,
        data,
        style: if dashed { Style::Dashed } else { Style::Line },
    }
}

fn points(
    label: impl Into<String>,
    colour: RGBColor,
    data: Vec<(f64, f64, Option<f64>)>,
) -> Series {
    Series {
        label: label.into(),
        colour,
        data: data.iter().map(|&(x, y, _)| (x, y)).collect(),
        style: Style::Points {
            errors: data.iter().map(|&(_, _, e)| e).collect(),
            hollow: false,
        },
    }
}

fn nu_range(summary: &Summary) -> (f64, f64) {
    let lo = summary
        .states
        .iter()
        .map(|s| s.nu)
        .fold(f64::INFINITY, f64::min);
    let hi = summary
        .states
        .iter()
        .map(|s| s.nu)
        .fold(f64::NEG_INFINITY, f64::max);
    (lo.min(0.05), hi.max(0.5))
}
