//! Fig. 7: the Δt study of one state.

use super::{colour, line, points, Chart, Drawn, Figure, Inputs, Style};
use helfand_analysis::{KineticMode, Transport};
use plotters::style::RGBColor;

/// Fig. 7: η/η_E against Δt for one state (the paper's Fig. 7 shows one state): the state with
/// a dt scan nearest ν = 0.5 at the largest N.
pub fn shear_dt_scan(inputs: &Inputs) -> Drawn {
    let summary = inputs.summary;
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
            Drawn::Chart(Chart {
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
                panel: None,
                y_range: None,
                series,
                description: format!(
                    "η/η_E against the grid interval Δt for one state (N = {}, ν = {}; {scans} states of the sweep have a dt scan, all in summary.json), with exact (event-resolved, solid) and sampled (the paper's Eq. 11, dashed) kinetic increments and standard errors over trajectories: the sampled mode drifts once Δt approaches t_E",
                    st.n, st.nu
                ),
            })
        }
        _ => Drawn::Skipped(Figure {
            file_stem: "fig07-dt-scan".to_string(),
            title: "Fig. 7 analogue".to_string(),
            description: String::new(),
            files: vec![],
            note: Some("no state of the summary has a dt_scan".to_string()),
        }),
    }
}
