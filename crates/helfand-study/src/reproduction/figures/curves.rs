//! Fig. 1 and its η, λ kin: the Helfand curves of the largest N of the widest density sweep,
//! scaled by Enskog, against the lag.

use super::{line, sequential, Chart, Drawn, Figure, Inputs, Style, GREY};
use crate::reproduction::fits::symbol;
use helfand_analysis::{Analysis, Curve, Transport};

/// Fig. 1: the mean-square displacement.
pub fn msd(inputs: &Inputs) -> Drawn {
    scaled_curves(inputs, Transport::Diffusion, "fig01-msd", "Fig. 1")
}

/// Fig. 1's kind for η: the Helfand moment of the shear stress.
pub fn shear_helfand(inputs: &Inputs) -> Drawn {
    scaled_curves(
        inputs,
        Transport::ShearViscosity,
        "fig01-shear-helfand",
        "Fig. 1 (η)",
    )
}

/// Fig. 1's kind for λ: the Helfand moment of the heat flux.
pub fn heat_helfand(inputs: &Inputs) -> Drawn {
    scaled_curves(
        inputs,
        Transport::HeatConductivity,
        "fig01-heat-helfand",
        "Fig. 1 (λ)",
    )
}

// Figs. 1 (and the Helfand curves of Fig. 7's kind): scaled curves of the largest N of the
// widest density sweep
/// The curve of `t` a figure draws: D's, or the one at the headline Δt and mode.
fn curve_of(a: &Analysis, t: Transport) -> Option<&Curve> {
    a.curves.iter().find(|c| {
        c.coefficient == t
            && (t == Transport::Diffusion || (c.dt_te == a.dt_te && c.mode == a.mode))
    })
}

fn scaled_curves(inputs: &Inputs, t: Transport, stem: &str, fig: &str) -> Drawn {
    let curve_n = inputs.curve_n;
    let curve_states = &inputs.curve_states;
    let lost = &inputs.lost;
    // a state whose states/*.json is missing or damaged is left out of the curves: said in the
    // caption (it was dropped silently)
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
    // the states whose curve has no per-lag error to draw
    let unbanded: Vec<String> = curve_states
        .iter()
        .filter(|(_, a)| curve_of(a, t).is_some_and(|c| c.total_stderr.len() != c.total.len()))
        .map(|(nu, _)| nu.to_string())
        .collect();
    let title = format!(
        "{fig} analogue: {} curve scaled by Enskog, N = {}",
        symbol(t),
        curve_n.unwrap_or(0)
    );
    let description = format!(
        "the mean-square increment of {} scaled by its Enskog value, prefactor·⟨ΔG²⟩/(X_E t_E), against the lag in t_E for each ν of the largest N with a full ν grid (log–log); its slope is X/X_E, the dashed line is Enskog (slope 1); one colour per ν, dark (dilute) to light (dense). The curves are means over time origins and trajectories; the shaded band is ± one standard error across the trajectories at each lag (pointwise: neighbouring lags are correlated){}",
        symbol(t),
        if unbanded.is_empty() {
            String::new()
        } else {
            format!(
                ". No band for ν = {} (one trajectory, or a states/*.json written before the per-lag error)",
                unbanded.join(", ")
            )
        }
    ) + &lost_note;
    let mut series = Vec::new();
    let mut lag_hi: f64 = 1.0;
    let mut lag_lo: f64 = f64::INFINITY;
    for (i, (nu, a)) in curve_states.iter().enumerate() {
        let Some(c) = curve_of(a, t) else {
            continue;
        };
        let enskog = a.coefficients[t].enskog;
        let scale = c.prefactor / (enskog * a.mean_free_time);
        let banded = c.total_stderr.len() == c.total.len();
        let points: Vec<(f64, f64, f64)> = c
            .lag_te
            .iter()
            .zip(&c.total)
            .enumerate()
            .map(|(i, (&lag, &g))| {
                let se = if banded { c.total_stderr[i] } else { 0.0 };
                (lag, scale * g, scale * se)
            })
            .filter(|&(lag, y, _)| lag > 0.0 && y > 0.0)
            .collect();
        let data: Vec<(f64, f64)> = points.iter().map(|p| (p.0, p.1)).collect();
        if let (Some(f), Some(l)) = (data.first(), data.last()) {
            lag_lo = lag_lo.min(f.0);
            lag_hi = lag_hi.max(l.0);
        }
        let t = if curve_states.len() > 1 {
            i as f64 / (curve_states.len() - 1) as f64
        } else {
            0.0
        };
        let mut curve = line(format!("ν = {nu}"), sequential(t), data, false);
        if banded {
            curve.style = Style::Band {
                stderr: points.iter().map(|p| p.2).collect(),
            };
        }
        series.push(curve);
    }
    if series.is_empty() {
        return Drawn::Skipped(Figure {
            file_stem: stem.to_string(),
            title,
            description,
            files: vec![],
            note: Some("no states/*.json with curves in the sweep directory".to_string()),
        });
    }
    series.push(line(
        "Enskog (slope 1)",
        GREY,
        vec![(lag_lo, lag_lo), (lag_hi, lag_hi)],
        true,
    ));
    Drawn::Chart(Chart {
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
        panel: None,
        y_range: None,
        series,
        description,
    })
}
