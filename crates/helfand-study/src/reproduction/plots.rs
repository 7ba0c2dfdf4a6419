//! `helfand plot`: the analogues of the paper's Figs. 1–10 from a sweep directory, as SVG and/or
//! PNG (plotters; PNG through its bitmap backend with the DejaVu subset compiled into the binary,
//! as `structure --png`). Each figure is a [`Chart`] (data only), drawn by one renderer for both
//! formats.

use super::fits::{self, heat_ratio_point, symbol, SweepFits};
use super::paper;
use super::ReproductionError;
use crate::sweep::{Summary, SweepDir};
use helfand_analysis::fit::{cubic, Fit};
use helfand_analysis::{Analysis, KineticMode, Transport};
use helfand_engine::theory::{Enskog, LudingParams};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::{DashedPathElement, ErrorBar};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::{Path, PathBuf};

/// Width and height of a figure in pixels (PNG) or SVG units.
pub const FIGURE_SIZE: (u32, u32) = (1200, 640);
/// The width of the plot; the legend is drawn to its right, outside the data.
pub const PLOT_WIDTH: u32 = 820;

/// Which files `plot` writes per figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    Svg,
    Png,
    Both,
}

impl FigureFormat {
    fn extensions(self) -> &'static [&'static str] {
        match self {
            FigureFormat::Svg => &["svg"],
            FigureFormat::Png => &["png"],
            FigureFormat::Both => &["svg", "png"],
        }
    }
}

/// How one series is drawn.
#[derive(Debug, Clone)]
pub enum Style {
    /// Markers with vertical error bars (`None`: no error bar known for that point); `hollow`
    /// draws open circles (a second series of the same colour).
    Points {
        errors: Vec<Option<f64>>,
        hollow: bool,
    },
    /// A solid line (our fits, theory).
    Line,
    /// A dashed line (the paper's fits, second theory).
    Dashed,
}

/// One series of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub colour: RGBColor,
    pub data: Vec<(f64, f64)>,
    pub style: Style,
}

/// One figure: its file name (without extension), texts, axes and series.
#[derive(Debug, Clone)]
pub struct Chart {
    pub file_stem: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_log: bool,
    pub y_log: bool,
    /// Tick positions of a log x axis (plotters' own choice can label only part of it).
    pub x_ticks: Option<Vec<f64>>,
    pub series: Vec<Series>,
    /// What the figure shows, one sentence (README, REPRODUCTION.md).
    pub description: String,
}

/// A figure written, or why it was not.
#[derive(Debug, Clone)]
pub struct Figure {
    pub file_stem: String,
    pub title: String,
    pub description: String,
    /// The files written (empty when skipped).
    pub files: Vec<PathBuf>,
    /// Why the figure is missing or incomplete.
    pub note: Option<String>,
}

/// Ten distinct colours (matplotlib's tab10), so that no two series of a figure share one.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(60, 60, 60),
];

/// A colour along a sequential scale (viridis, t in [0, 1]): for many curves ordered by a
/// parameter (ν), each its own colour and the order readable from it.
pub fn sequential(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + f * (y - x)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
/// Fig. 10 shows the states from this ν on (the paper's transition region is ν > 0.65).
pub const FIG10_NU_FROM: f64 = 0.6;
const GREY: RGBColor = RGBColor(110, 110, 110);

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

/// The states of the curve figures (the largest N of the widest density sweep) whose
/// `states/*.json` is missing or does not read: `(N, ν)`.
pub fn missing_state_curves(dir: &Path, summary: &Summary) -> Vec<(usize, f64)> {
    summary
        .density_sweep_size()
        .map(|n| {
            summary
                .states_of(n)
                .filter(|s| SweepDir::new(dir).state_curves(s.n, s.nu).is_none())
                .map(|s| (s.n, s.nu))
                .collect()
        })
        .unwrap_or_default()
}

/// The charts of a sweep (those with data).
pub fn charts(dir: &Path, summary: &Summary, fits: &SweepFits) -> (Vec<Chart>, Vec<Figure>) {
    let mut charts = Vec::new();
    let mut skipped = Vec::new();
    let sizes = summary.sizes();
    let (nu_lo, nu_hi) = nu_range(summary);
    let luding = LudingParams::default();

    // Figs. 1 (and the Helfand curves of Fig. 7's kind): scaled curves of the largest N of the
    // widest density sweep
    let curve_n = summary.density_sweep_size();
    let curve_states: Vec<(f64, Analysis)> = curve_n
        .map(|n| {
            summary
                .states_of(n)
                .filter_map(|s| {
                    SweepDir::new(dir)
                        .state_curves(s.n, s.nu)
                        .map(|a| (s.nu, a))
                })
                .collect()
        })
        .unwrap_or_default();
    // a state whose states/*.json is missing or damaged is left out of the curves: said in the
    // caption (it was dropped silently)
    let lost = missing_state_curves(dir, summary);
    let lost_note = if lost.is_empty() {
        String::new()
    } else {
        format!(
            ". Left out: {} (its states/*.json file is missing or unreadable)",
            lost.iter()
                .map(|(n, nu)| format!("N = {n}, ν = {nu}"))
                .collect::<Vec<_>>()
                .join("; ")
        )
    };
    for (t, stem, fig) in [
        (Transport::Diffusion, "fig01-msd", "Fig. 1"),
        (
            Transport::ShearViscosity,
            "fig01-shear-helfand",
            "Fig. 1 (η)",
        ),
        (
            Transport::HeatConductivity,
            "fig01-heat-helfand",
            "Fig. 1 (λ)",
        ),
    ] {
        let title = format!(
            "{fig} analogue: {} curve scaled by Enskog, N = {}",
            symbol(t),
            curve_n.unwrap_or(0)
        );
        let description = format!(
            "the mean-square increment of {} scaled by its Enskog value, prefactor·⟨ΔG²⟩/(X_E t_E), against the lag in t_E for each ν of the largest N with a full ν grid (log–log); its slope is X/X_E, the dashed line is Enskog (slope 1); one colour per ν, dark (dilute) to light (dense). The curves are means over time origins and trajectories: the sweep keeps no per-lag error, so they carry no band (the coefficients' errors are in the tables)",
            symbol(t)
        ) + &lost_note;
        let mut series = Vec::new();
        let mut lag_hi: f64 = 1.0;
        let mut lag_lo: f64 = f64::INFINITY;
        for (i, (nu, a)) in curve_states.iter().enumerate() {
            let Some(c) = a.curves.iter().find(|c| {
                c.coefficient == t
                    && (t == Transport::Diffusion || (c.dt_te == a.dt_te && c.mode == a.mode))
            }) else {
                continue;
            };
            let enskog = a.coefficients[t].enskog;
            let data: Vec<(f64, f64)> = c
                .lag_te
                .iter()
                .zip(&c.total)
                .map(|(&lag, &g)| (lag, c.prefactor * g / (enskog * a.mean_free_time)))
                .filter(|&(lag, y)| lag > 0.0 && y > 0.0)
                .collect();
            if let (Some(f), Some(l)) = (data.first(), data.last()) {
                lag_lo = lag_lo.min(f.0);
                lag_hi = lag_hi.max(l.0);
            }
            let t = if curve_states.len() > 1 {
                i as f64 / (curve_states.len() - 1) as f64
            } else {
                0.0
            };
            series.push(line(format!("ν = {nu}"), sequential(t), data, false));
        }
        if series.is_empty() {
            skipped.push(Figure {
                file_stem: stem.to_string(),
                title,
                description,
                files: vec![],
                note: Some("no states/*.json with curves in the sweep directory".to_string()),
            });
            continue;
        }
        series.push(line(
            "Enskog (slope 1)",
            GREY,
            vec![(lag_lo, lag_lo), (lag_hi, lag_hi)],
            true,
        ));
        charts.push(Chart {
            file_stem: stem.to_string(),
            title,
            x_label: "lag / t_E".to_string(),
            y_label: if t == Transport::Diffusion {
                "<|Δr|^2>/(4 D_E t_E)".to_string()
            } else {
                format!("prefactor·<ΔG^2>/({}_E t_E)", symbol(t))
            },
            x_log: true,
            y_log: true,
            x_ticks: None,
            series,
            description,
        });
    }

    // Figs. 2/3, 5, 9 and ζ: X/X_E against ν per N
    for (t, stem, fig) in [
        (Transport::Diffusion, "fig02-diffusion", "Figs. 2, 3"),
        (Transport::ShearViscosity, "fig05-shear", "Fig. 5"),
        (
            Transport::BulkViscosity,
            "fig-bulk",
            "ζ (no figure in the paper)",
        ),
        (Transport::HeatConductivity, "fig09-heat", "Fig. 9"),
    ] {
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
        let enskog = |nu: f64, g: fn(&Enskog) -> f64| {
            g(&Enskog::luding(nu, luding)) / g(&Enskog::henderson(nu))
        };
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
        charts.push(Chart {
            file_stem: stem.to_string(),
            title: format!("{fig} analogue: {s}/{s}_E against ν"),
            x_label: "packing fraction ν".to_string(),
            y_label: format!("{s}/{s}_E (Henderson g₂)"),
            x_log: false,
            y_log: false,
            x_ticks: None,
            series,
            description: format!(
                "{s}/{s}_E (Henderson g₂) against ν for each N (one colour and marker each) with standard errors over trajectories, only where the convergence rule found a plateau{}, Enskog with Henderson's g₂ (1) and Luding's g₂ᴸ (dashed grey)",
                if t == Transport::Diffusion { "; our Eq. 32 cubic per N over ν ≤ 0.5 (solid) and the paper's Table I cubics (dashed, same colour per N)" } else { "; the paper fits no curve to it, and neither do we here" }
            ),
        });
    }

    // Fig. 6: η/η_E − 1 against the distance to the pole, log–log (a power law is a straight
    // line there): x = ν_η − ν with ν_η of our Eq. 33 fit over all N ≥ 625 (or the largest N);
    // states at or past that pole are left out
    {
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
        {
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
                    colour(4),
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
            charts.push(Chart {
                file_stem: "fig06-shear-divergence".to_string(),
                title: "Fig. 6 analogue: η/η_E − 1 against ν_η − ν".to_string(),
                x_label: format!("ν_η − ν (ν_η = {nu_eta:.4}, {whose})"),
                y_label: "η/η_E − 1".to_string(),
                x_log: true,
                y_log: true,
                x_ticks: None,
                series,
                description: format!(
                    "η/η_E − 1 of the dense states (ν ≥ {}, with a plateau) against the distance to the pole ν_η = {nu_eta:.4} ({whose}), log–log, so that Eq. 33 (slope −1, black) and the free-exponent fit (orange) can be told apart; the paper's 0.037/(0.71 − ν) dashed (it ends at its own pole). {past} state(s) at or past our pole, or with η/η_E ≤ 1, are left out",
                    fits::POLE_NU_FROM
                ),
            });
        }
    }

    // Fig. 7: the Δt study of one state (the paper's Fig. 7 shows one state): the state with a
    // dt scan nearest ν = 0.5 at the largest N
    {
        let mut series = Vec::new();
        let chosen = summary
            .states
            .iter()
            .filter(|s| !s.analysis.dt_scan.is_empty())
            .min_by(|a, b| {
                (a.nu - 0.5)
                    .abs()
                    .total_cmp(&(b.nu - 0.5).abs())
                    .then(b.n.cmp(&a.n))
            });
        let scans = summary
            .states
            .iter()
            .filter(|s| !s.analysis.dt_scan.is_empty())
            .count();
        for st in chosen.into_iter() {
            for (k, (mode, dashed)) in [(KineticMode::Exact, false), (KineticMode::Sampled, true)]
                .into_iter()
                .enumerate()
            {
                let mut data: Vec<(f64, f64, Option<f64>)> = st
                    .analysis
                    .dt_scan
                    .iter()
                    .filter(|e| e.mode == mode)
                    .filter_map(|e| {
                        let c = e.coefficients.get(Transport::ShearViscosity)?;
                        c.ratio_enskog.is_finite().then_some((
                            e.dt_te,
                            c.ratio_enskog,
                            c.ratio_enskog_stderr,
                        ))
                    })
                    .collect();
                data.sort_by(|a, b| a.0.total_cmp(&b.0));
                if data.is_empty() {
                    continue;
                }
                let label = match mode {
                    KineticMode::Exact => "exact (event-resolved) kinetic increments".to_string(),
                    KineticMode::Sampled => "sampled, the paper's Eq. 11 (dashed)".to_string(),
                };
                series.push(line(
                    String::new(),
                    colour(k),
                    data.iter().map(|p| (p.0, p.1)).collect(),
                    dashed,
                ));
                let mut marks = points(label, colour(k), data);
                if let Style::Points { hollow, .. } = &mut marks.style {
                    *hollow = dashed;
                }
                series.push(marks);
            }
        }
        match (chosen, series.is_empty()) {
            (Some(st), false) => {
                let dts: Vec<f64> = series
                    .iter()
                    .flat_map(|s| s.data.iter().map(|p| p.0))
                    .collect();
                let (lo, hi) = (
                    dts.iter().copied().fold(f64::INFINITY, f64::min),
                    dts.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                );
                series.push(line(
                    "Enskog",
                    RGBColor(0, 0, 0),
                    vec![(lo, 1.0), (hi, 1.0)],
                    false,
                ));
                charts.push(Chart {
                    file_stem: "fig07-dt-scan".to_string(),
                    title: format!(
                        "Fig. 7 analogue: η/η_E against Δt, N = {}, ν = {}",
                        st.n, st.nu
                    ),
                    x_label: "Δt / t_E".to_string(),
                    y_label: "η/η_E".to_string(),
                    x_log: true,
                    y_log: false,
                    x_ticks: None,
                    series,
                    description: format!(
                        "η/η_E against the grid interval Δt for one state (N = {}, ν = {}; {scans} states of the sweep have a dt scan, all in summary.json), with exact (event-resolved, solid) and sampled (the paper's Eq. 11, dashed) kinetic increments and standard errors over trajectories: the sampled mode drifts once Δt approaches t_E",
                        st.n, st.nu
                    ),
                });
            }
            _ => skipped.push(Figure {
                file_stem: "fig07-dt-scan".to_string(),
                title: "Fig. 7 analogue".to_string(),
                description: String::new(),
                files: vec![],
                note: Some("no state of the summary has a dt_scan".to_string()),
            }),
        }
    }

    // Fig. 8: λ_kin/λ_col on a log axis
    {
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
        charts.push(Chart {
            file_stem: "fig08-heat-ratio".to_string(),
            title: "Fig. 8 analogue: λ_kin/λ_col against ν".to_string(),
            x_label: "packing fraction ν".to_string(),
            y_label: "λ_kin/λ_col (kinetic–kinetic over collisional–collisional part)".to_string(),
            x_log: false,
            y_log: true,
            x_ticks: None,
            series,
            description: "the ratio of the kinetic–kinetic to the collisional–collisional part of λ (log axis) with our fit A·exp(−ν/b) per N and the paper's 45·exp(−ν/0.083) at N = 2401 (dashed)".to_string(),
        });
    }

    // Fig. 10: λ/λ_E − 1 of the dense states, with Henderson's g₂ and with Luding's (tagged:
    // ν_c = 0.71, m₀ = 0.01, as the paper's starred series)
    {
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
            series.push(points(
                format!("N = {n}, Henderson g₂"),
                colour(i),
                henderson,
            ));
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
            let mut l = points(
                format!("N = {n}*, Luding g₂ (ν_c = 0.71, m₀ = 0.01)"),
                colour(i),
                luding_data,
            );
            if let Style::Points { hollow, .. } = &mut l.style {
                *hollow = true;
            }
            series.push(l);
        }
        if series.is_empty() {
            skipped.push(Figure {
                file_stem: "fig10-heat-dense".to_string(),
                title: "Fig. 10 analogue".to_string(),
                description: String::new(),
                files: vec![],
                note: Some(format!("no state at ν ≥ {FIG10_NU_FROM}")),
            });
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
            charts.push(Chart {
                file_stem: "fig10-heat-dense".to_string(),
                title: "Fig. 10 analogue: λ/λ_E − 1 of the dense states".to_string(),
                x_label: "packing fraction ν".to_string(),
                y_label: "λ/λ_E − 1".to_string(),
                x_log: false,
                y_log: true,
                x_ticks: None,
                series,
                description: format!("λ/λ_E − 1 for ν ≥ 0.6 with Henderson's g₂ and with Luding's g₂ᴸ at the paper's ν_c = 0.71, m₀ = 0.01 (its starred series; same colour per N, another marker), and the paper's constant 0.15 (dashed); log axis as the paper's, so the {not_positive} point(s) at or below Enskog (λ/λ_E ≤ 1) are not drawn: they are in the table of states"),
            });
        }
    }

    // Z(ν) against the equations of state, and its ratio to Henderson's (where they differ)
    for ratio in [false, true] {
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
        charts.push(Chart {
            file_stem: stem.to_string(),
            title: title.to_string(),
            x_label: "packing fraction ν".to_string(),
            y_label: y_label.to_string(),
            x_log: false,
            y_log: false,
            x_ticks: None,
            series,
            description: description.to_string(),
        });
    }

    // Fig. 4: D(N) at ν = 0.5
    {
        let study = &fits.size_study;
        if study.points.is_empty() {
            skipped.push(Figure {
                file_stem: "fig04-diffusion-size".to_string(),
                title: "Fig. 4 analogue".to_string(),
                description: String::new(),
                files: vec![],
                note: Some(format!("no state at ν = {}", study.nu)),
            });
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
            charts.push(Chart {
                file_stem: "fig04-diffusion-size".to_string(),
                title: format!("Fig. 4 analogue: D/D_E against N at ν = {}", study.nu),
                x_label: "number of disks N".to_string(),
                y_label: "D/D_E".to_string(),
                x_log: true,
                y_log: false,
                // a tick at every size measured (plotters would label only 1000–3000)
                x_ticks: Some(study.points.iter().map(|p| p.0 as f64).collect()),
                series,
                description: "D/D_E against N at ν = 0.5 (log N axis) with the paper's exponential form (N₀ = 900 and free) and the finite-box hydrodynamic ln L form whose slope follows from the measured η and D".to_string(),
            });
        }
    }
    (charts, skipped)
}

/// The axis range of `values` with a margin; on a log axis only the positive values count.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.ln(), hi.ln().max(lo.ln() + 0.1));
        let m = 0.05 * (b - a);
        ((a - m).exp(), (b + m).exp())
    } else {
        // one value (a single state): a window of ±5 % around it
        let span = if hi - lo > 1e-9 * hi.abs().max(1.0) {
            hi - lo
        } else if hi != 0.0 {
            hi.abs()
        } else {
            1.0
        };
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

type DrawResult = Result<(), String>;

/// A tick label: four significant digits at most, no trailing zeros (log axes put ticks at
/// values such as 0.30000000000000004).
fn tick(v: f64) -> String {
    // a tick meant to be 0 can come out as ±1e-17
    if v.abs() < 1e-12 || !v.is_finite() {
        return if v.is_finite() {
            "0".to_string()
        } else {
            format!("{v}")
        };
    }
    let magnitude = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&magnitude) {
        return format!("{v:.1e}");
    }
    let decimals = (3 - magnitude).max(0) as usize;
    let text = format!("{v:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

fn draw_chart<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, chart: &Chart) -> DrawResult {
    // both backends lay text out with the font (the SVG names it "sans-serif" for the viewer)
    register_font(
        "sans-serif",
        FontStyle::Normal,
        crate::FONT_DEJAVU_SANS_SUBSET,
    )
    .map_err(|_| "the built-in font does not load".to_string())?;
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let xs = chart.series.iter().flat_map(|s| s.data.iter().map(|p| p.0));
    let ys = chart.series.iter().flat_map(|s| {
        let errs: Vec<Option<f64>> = match &s.style {
            Style::Points { errors, .. } => errors.clone(),
            _ => vec![None; s.data.len()],
        };
        s.data
            .iter()
            .zip(errs)
            .flat_map(|(p, e)| {
                let e = e.unwrap_or(0.0);
                [p.1 - e, p.1 + e, p.1]
            })
            .collect::<Vec<_>>()
    });
    // a log axis spanning less than a decade gets no labelled tick from plotters: draw it linear
    let xs: Vec<f64> = xs.collect();
    let ys: Vec<f64> = ys.collect();
    let decade = |v: &[f64]| {
        let pos = v.iter().copied().filter(|x| *x > 0.0 && x.is_finite());
        let lo = pos.clone().fold(f64::INFINITY, f64::min);
        let hi = pos.fold(f64::NEG_INFINITY, f64::max);
        hi / lo >= 10.0
    };
    let x_log = chart.x_log && decade(&xs);
    let y_log = chart.y_log && decade(&ys);
    let (x0, x1) = axis_range(xs.into_iter(), x_log);
    let (y0, y1) = axis_range(ys.into_iter(), y_log);
    // a log x axis gets its ticks at 1, 2, 5 × 10^k (plotters crowds labels between decades),
    // or at the chart's own positions
    let ticks: Vec<f64> = match &chart.x_ticks {
        Some(t) => t.clone(),
        None => one_two_five(x0, x1),
    }
    .into_iter()
    .filter(|v| *v >= x0 && *v <= x1)
    .collect();
    match (x_log, y_log) {
        (false, false) => draw_on(root, chart, x0..x1, y0..y1, (y0, y1)),
        (true, false) => draw_on(
            root,
            chart,
            (x0..x1).log_scale().with_key_points(ticks),
            y0..y1,
            (y0, y1),
        ),
        (false, true) => draw_on(root, chart, x0..x1, (y0..y1).log_scale(), (y0, y1)),
        (true, true) => draw_on(
            root,
            chart,
            (x0..x1).log_scale().with_key_points(ticks),
            (y0..y1).log_scale(),
            (y0, y1),
        ),
    }
}

/// 1, 2, 5 × 10^k between `lo` and `hi` (> 0): the ticks of a log axis.
fn one_two_five(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
        for m in [1.0, 2.0, 5.0] {
            let v = m * 10f64.powi(k);
            if v >= lo && v <= hi {
                out.push(v);
            }
        }
    }
    out
}

/// Draws with `$draw` the marker of shape `$k` (circle, triangle, square, diamond, in turn) at
/// each of `$points` (an iterator of positions), filled or open: one concrete element type per
/// shape, as plotters' series need.
macro_rules! with_marker {
    ($k:expr, $style:expr, $points:expr, $draw:expr) => {{
        let style = $style;
        match $k % 4 {
            0 => $draw($points.map(|p| EmptyElement::at(p) + Circle::new((0, 0), 4, style))),
            1 => {
                $draw($points.map(|p| EmptyElement::at(p) + TriangleMarker::new((0, 0), 6, style)))
            }
            2 => $draw(
                $points.map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
            ),
            _ => $draw($points.map(|p| {
                EmptyElement::at(p) + Polygon::new(vec![(0, -6), (5, 0), (0, 6), (-5, 0)], style)
            })),
        }
    }};
}

fn marker_style(colour: RGBColor, hollow: bool) -> ShapeStyle {
    if hollow {
        colour.stroke_width(2)
    } else {
        colour.filled()
    }
}

fn draw_on<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    x: X,
    y: Y,
    (y0, y1): (f64, f64),
) -> DrawResult
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    // the legend goes to the right of the plot, never over the data
    let (plot, legend) = root.split_horizontally(PLOT_WIDTH);
    let mut cc = ChartBuilder::on(&plot)
        .caption(&chart.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    cc.configure_mesh()
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    let clamp = |v: f64| v.clamp(y0, y1);
    // each point series gets its own marker shape, in order
    let mut shapes = Vec::new();
    let mut next_shape = 0;
    for s in &chart.series {
        if matches!(s.style, Style::Points { .. }) {
            shapes.push(next_shape);
            next_shape += 1;
        } else {
            shapes.push(0);
        }
    }
    for (s, &shape) in chart.series.iter().zip(&shapes) {
        let c = s.colour;
        match &s.style {
            Style::Line => {
                cc.draw_series(LineSeries::new(s.data.iter().copied(), c.stroke_width(2)))
                    .map_err(err)?;
            }
            Style::Dashed => {
                cc.draw_series(DashedLineSeries::new(
                    s.data.iter().copied(),
                    8,
                    5,
                    c.stroke_width(2),
                ))
                .map_err(err)?;
            }
            Style::Points { errors, hollow } => {
                cc.draw_series(s.data.iter().zip(errors).filter_map(|(&(px, py), e)| {
                    e.map(|e| {
                        ErrorBar::new_vertical(
                            px,
                            clamp(py - e),
                            py,
                            clamp(py + e),
                            c.stroke_width(1),
                            8,
                        )
                    })
                }))
                .map_err(err)?;
                let style = marker_style(c, *hollow);
                with_marker!(shape, style, s.data.iter().copied(), |it| cc
                    .draw_series(it)
                    .map(|_| ())
                    .map_err(err))?;
            }
        }
    }
    // the legend: one row per labelled series
    let font = ("sans-serif", 14).into_font();
    let mut row = 0;
    for (s, &shape) in chart.series.iter().zip(&shapes) {
        if s.label.is_empty() {
            continue;
        }
        let y = 60 + 22 * row;
        row += 1;
        let c = s.colour;
        match &s.style {
            Style::Line => legend
                .draw(&PathElement::new(vec![(8, y), (34, y)], c.stroke_width(2)))
                .map_err(err)?,
            Style::Dashed => legend
                .draw(&DashedPathElement::new(
                    vec![(8, y), (34, y)],
                    6,
                    3,
                    c.stroke_width(2),
                ))
                .map_err(err)?,
            Style::Points { hollow, .. } => {
                let style = marker_style(c, *hollow);
                with_marker!(
                    shape,
                    style,
                    std::iter::once((21, y)),
                    |mut it: std::iter::Map<_, _>| {
                        legend.draw(&it.next().unwrap()).map_err(err)
                    }
                )?
            }
        }
        legend
            .draw(&Text::new(
                s.label.clone(),
                (42, y - 8),
                font.clone().color(&BLACK),
            ))
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The chart as SVG text.
pub fn render_svg(chart: &Chart) -> Result<String, ReproductionError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, FIGURE_SIZE).into_drawing_area();
        draw_chart(&root, chart).map_err(|m| ReproductionError::Plot {
            figure: chart.file_stem.clone(),
            message: m,
        })?;
    }
    Ok(text)
}

/// The chart as PNG bytes (8-bit RGB).
pub fn render_png(chart: &Chart) -> Result<Vec<u8>, ReproductionError> {
    let failed = |m: String| ReproductionError::Plot {
        figure: chart.file_stem.clone(),
        message: m,
    };
    let (w, h) = FIGURE_SIZE;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_chart(&root, chart).map_err(failed)?;
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header().map_err(|e| failed(e.to_string()))?;
    writer
        .write_image_data(&rgb)
        .map_err(|e| failed(e.to_string()))?;
    writer.finish().map_err(|e| failed(e.to_string()))?;
    Ok(bytes)
}

/// Draws every figure of the sweep in `dir` into `out_dir` (created if missing) in `format`.
/// Refuses, before writing anything, when a figure file exists and `force` is false.
pub fn write_figures(
    dir: &Path,
    summary: &Summary,
    fits: &SweepFits,
    out_dir: &Path,
    format: FigureFormat,
    force: bool,
) -> Result<Vec<Figure>, ReproductionError> {
    let (charts, skipped) = charts(dir, summary, fits);
    std::fs::create_dir_all(out_dir).map_err(|source| ReproductionError::Write {
        path: out_dir.to_path_buf(),
        message: source.to_string(),
    })?;
    if !force {
        for c in &charts {
            for ext in format.extensions() {
                let path = out_dir.join(format!("{}.{ext}", c.file_stem));
                if std::fs::symlink_metadata(&path).is_ok() {
                    return Err(crate::files::OutputFileError::Exists { path }.into());
                }
            }
        }
    }
    let mut figures = Vec::new();
    for c in &charts {
        let mut files = Vec::new();
        for ext in format.extensions() {
            let path = out_dir.join(format!("{}.{ext}", c.file_stem));
            let bytes = match *ext {
                "svg" => render_svg(c)?.into_bytes(),
                _ => render_png(c)?,
            };
            crate::files::write_replacing::<ReproductionError>(&path, force, |w| {
                use std::io::Write;
                w.write_all(&bytes).map_err(|e| ReproductionError::Write {
                    path: path.clone(),
                    message: e.to_string(),
                })
            })?;
            files.push(path);
        }
        figures.push(Figure {
            file_stem: c.file_stem.clone(),
            title: c.title.clone(),
            description: c.description.clone(),
            files,
            note: None,
        });
    }
    figures.extend(skipped);
    Ok(figures)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(0.300_000_000_000_000_04), "0.3");
        assert_eq!(tick(-5.6e-17), "0");
        assert_eq!(tick(2000.0), "2000");
        assert_eq!(tick(0.0125), "0.0125");
        assert_eq!(tick(1.0e7), "1.0e7");
    }

    #[test]
    fn log_ticks_are_one_two_five_per_decade() {
        assert_eq!(
            one_two_five(150.0, 3000.0),
            vec![200.0, 500.0, 1000.0, 2000.0]
        );
        let t = one_two_five(0.004, 0.25);
        assert_eq!(t.len(), 6, "{t:?}");
        assert!(
            (t[0] - 0.005).abs() < 1e-15 && (t[5] - 0.2).abs() < 1e-15,
            "{t:?}"
        );
        assert!(one_two_five(-1.0, 1.0).is_empty());
    }

    #[test]
    fn the_sequential_scale_runs_dark_to_light() {
        let lum = |c: RGBColor| 0.3 * c.0 as f64 + 0.59 * c.1 as f64 + 0.11 * c.2 as f64;
        let steps: Vec<f64> = (0..=10).map(|i| lum(sequential(i as f64 / 10.0))).collect();
        assert!(steps.windows(2).all(|w| w[1] > w[0]), "{steps:?}");
    }

    #[test]
    fn a_single_value_gets_a_window_around_it() {
        let (lo, hi) = axis_range([0.6].into_iter(), false);
        assert!(lo < 0.6 && hi > 0.6 && hi - lo > 0.05, "{lo} {hi}");
        let (lo, hi) = axis_range([0.1, -1.0, 10.0].into_iter(), true);
        assert!(lo > 0.0 && lo < 0.1 && hi > 10.0, "{lo} {hi}");
    }
}
