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
    // the points (y, error) of the states that pass their stationarity checks, and of all
    let mut steady = Vec::new();
    let mut off_scale_names = Vec::new();
    for (i, &n) in sizes.iter().enumerate() {
        // only the states with a value (a plateau); the paper fits Eq. 32 to D alone, so only
        // D's cubic (ours, beside Table I's) is drawn
        let dx = dodge(i, sizes.len());
        let data = summary
            .states_of(n)
            .filter_map(|st| {
                let p = fits::measured_ratio(st, t)?;
                if st.stationary() {
                    steady.push((p.y, p.sigma));
                } else {
                    off_scale_names.push((n, st.nu, p.y, p.sigma));
                }
                Some((p.x + dx, p.y, p.sigma))
            })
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
    // the y axis serves the points of the states that pass their stationarity checks: a point
    // of a state that failed one and lies outside their range is drawn at the edge
    let lines: Vec<f64> = series
        .iter()
        .filter(|x| !matches!(x.style, Style::Points { .. }))
        .flat_map(|x| x.data.iter().map(|p| p.1))
        .collect();
    let y_range = steady_range(&steady, &lines);
    let off_scale: Vec<String> = off_scale_names
        .iter()
        .filter(|(_, _, y, _)| y_range.is_some_and(|(lo, hi)| *y < lo || *y > hi))
        .map(|(n, nu, y, e)| match e {
            Some(e) => format!("N = {n}, ν = {nu}: {y:.3} ± {e:.3}"),
            None => format!("N = {n}, ν = {nu}: {y:.3}"),
        })
        .collect();
    let y_range = y_range.filter(|_| !off_scale.is_empty());
    let range_text = if off_scale.is_empty() {
        String::new()
    } else {
        format!(
            "; the y axis spans the points (with their error bars) of the states that pass their stationarity checks (no Z or Ψ₆ drift or trend over the measurement or the start's check, not strained) and the lines: a point of a state that failed a check and lies outside that range is drawn at the axis' edge as an open triangle pointing off the plot, labelled with its value ± error ({})",
            off_scale.join("; ")
        )
    };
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
        y_range,
        series,
        description: format!(
            "{s}/{s}_E (Henderson g₂) against ν for each N (one colour and marker each) with standard errors over trajectories, only where the convergence rule found a plateau (a size marked \"no value\" has none){}, Enskog with Henderson's g₂ (1) and Luding's g₂ᴸ (dashed grey); the points of different N are offset in ν by {DODGE_NU} per N (ascending N left to right, centred on the state's ν) so that none hides another{range_text}{panel_text}",
            if t == Transport::Diffusion { "; our Eq. 32 cubic per N over ν ≤ 0.5 (solid) and the paper's Table I cubics (dashed, same colour per N)" } else { "; the paper fits no curve to it, and neither do we here" }
        ),
    }
}

/// The offset in ν between the points of successive sizes N at one ν (a "dodge": the states are
/// at the grid's ν, the points beside it so that every point and error bar shows).
pub const DODGE_NU: f64 = 0.005;

/// The x offset of the points of the `i`-th of `sizes` sizes: centred on the state's ν.
pub fn dodge(i: usize, sizes: usize) -> f64 {
    (i as f64 - 0.5 * (sizes as f64 - 1.0)) * DODGE_NU
}

/// The y range of the points `steady` ((value, error) of the states that pass their
/// stationarity checks; a point spans value ± error) and of the lines' values: `None` without
/// a steady point.
pub fn steady_range(steady: &[(f64, Option<f64>)], lines: &[f64]) -> Option<(f64, f64)> {
    let ends = steady
        .iter()
        .flat_map(|&(y, e)| {
            let e = e.unwrap_or(0.0);
            [y - e, y + e]
        })
        .filter(|v| v.is_finite());
    let (lo, hi) = ends.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !lo.is_finite() {
        return None;
    }
    let (lo, hi) = lines
        .iter()
        .filter(|v| v.is_finite())
        .fold((lo, hi), |(l, h), &v| (l.min(v), h.max(v)));
    Some((lo, hi))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduction::figures::{off_scale, render_svg, Inputs};
    use crate::reproduction::fits::fit_sweep;
    use crate::sweep::{StateSummary, Summary};
    use helfand_analysis::Status;
    use std::path::Path;

    fn committed() -> Summary {
        Summary::read(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../reproduction/quick/summary.json"
        )))
        .expect("the committed quick summary reads")
    }

    /// Two sizes (N = 100, 200) at ν = 0.1 … 0.4 with ζ/ζ_E = 1 + 0.01 j ± 0.05, all stationary,
    /// except, with `outlier`, N = 200 at ν = 0.3: ζ/ζ_E = 50 ± 5, and a start that drifted
    /// when `drifted` (the committed N = 1024, ν = 0.7 state's start).
    fn synthetic(outlier: bool, drifted: bool) -> Summary {
        let base = committed();
        let find = |n: usize, nu: f64| -> StateSummary {
            base.states
                .iter()
                .find(|s| s.n == n && (s.nu - nu).abs() < 1e-9)
                .expect("state")
                .clone()
        };
        let proto = find(169, 0.3);
        let unsteady = find(1024, 0.7);
        assert!(
            !unsteady.stationary(),
            "the committed N = 1024, ν = 0.7 start drifted"
        );
        let mut states = Vec::new();
        for n in [100, 200] {
            for (j, nu) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
                let mut st = proto.clone();
                st.n = n;
                st.nu = nu;
                st.drift = None;
                st.strain = None;
                st.start = None;
                let odd = outlier && n == 200 && j == 2;
                let (y, e) = if odd {
                    (50.0, 5.0)
                } else {
                    (1.0 + 0.01 * j as f64, 0.05)
                };
                let mut c = st.analysis.coefficients[Transport::BulkViscosity].clone();
                c.status = Status::Plateau;
                c.ratio_enskog = y;
                c.ratio_enskog_stderr = Some(e);
                c.value = y * c.enskog;
                st.analysis.coefficients.insert(Transport::BulkViscosity, c);
                if odd && drifted {
                    st.start = unsteady.start.clone();
                }
                states.push(st);
            }
        }
        Summary { states, ..base }
    }

    fn bulk_chart(s: &Summary) -> Chart {
        let fits = fit_sweep(s);
        let inputs = Inputs {
            summary: s,
            fits: &fits,
            curve_n: None,
            curve_states: Vec::new(),
            lost: Vec::new(),
        };
        bulk(&inputs)
    }

    /// One point of a state that failed its stationarity check, far above the others: the y
    /// axis spans the stationary points (and the lines), the point is off scale at the top with
    /// its value ± error as the label, and the caption names it.
    #[test]
    fn a_point_of_an_unsteady_state_far_outside_is_drawn_at_the_edge() {
        let s = synthetic(true, true);
        let chart = bulk_chart(&s);
        let (lo, hi) = chart.y_range.expect("an off-scale range");
        // the stationary points span 0.95 … 1.08 with their error bars
        assert!((1.08 - 1e-9..2.0).contains(&hi), "{lo} {hi}");
        assert!(lo > 0.5 && lo <= 0.95 + 1e-9, "{lo} {hi}");
        let off: Vec<_> = chart
            .series
            .iter()
            .flat_map(|x| off_scale(x, (lo, hi)))
            .collect();
        assert_eq!(off.len(), 1, "{off:?}");
        assert!(off[0].above && off[0].label == "50 ± 5", "{off:?}");
        assert!((off[0].x - (0.3 + dodge(1, 2))).abs() < 1e-12);
        assert!(
            chart
                .description
                .contains("N = 200, ν = 0.3: 50.000 ± 5.000"),
            "{}",
            chart.description
        );
        let svg = render_svg(&chart).unwrap();
        assert!(svg.contains("50 ± 5"), "the label is drawn");
    }

    /// The same point from a state that passed its checks is data: it sets the axis (no range,
    /// nothing off scale); without it the figure has no range either.
    #[test]
    fn a_stationary_outlier_sets_the_axis() {
        assert_eq!(bulk_chart(&synthetic(true, false)).y_range, None);
        assert_eq!(bulk_chart(&synthetic(false, false)).y_range, None);
        assert!(!bulk_chart(&synthetic(false, false))
            .description
            .contains("off the plot"));
    }

    /// The points of different N at one ν are offset by DODGE_NU per N, centred on the ν.
    #[test]
    fn points_of_different_sizes_are_dodged_around_their_nu() {
        let s = synthetic(false, false);
        let chart = bulk_chart(&s);
        let xs = |label: &str| -> Vec<f64> {
            chart
                .series
                .iter()
                .find(|x| x.label == label)
                .expect("series")
                .data
                .iter()
                .map(|p| p.0)
                .collect()
        };
        let (a, b) = (xs("N = 100"), xs("N = 200"));
        for (k, nu) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
            assert!((a[k] - (nu - 0.5 * DODGE_NU)).abs() < 1e-12, "{a:?}");
            assert!((b[k] - a[k] - DODGE_NU).abs() < 1e-12, "{b:?}");
        }
        assert!(chart.description.contains("offset in ν by 0.005 per N"));
        // three sizes: the middle one at its ν
        assert_eq!(dodge(1, 3), 0.0);
        assert!((dodge(0, 3) + DODGE_NU).abs() < 1e-15);
    }
}
