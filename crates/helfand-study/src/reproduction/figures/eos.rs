//! The figures of `helfand eos report`: βPσ²(ν) with the references and the loop's cubic and
//! equal-area line, the g₆(r) envelopes, and the sub-box packing distributions of the final
//! configurations. Data only ([`Chart`]); drawn by the reproduction's renderer.

use super::render::{sequential, Chart, Series, Style, PALETTE};
use crate::eos::{EosStart, EosState, Ordering, Reference};
use helfand_analysis::eos::{area_per_disk, LoopAnalysis};
use plotters::style::RGBColor;

/// The reference curves drawn beside ours: (source, method, N, legend). Li et al.'s N = 128²
/// only in our box's aspect 1 : √3/2; Alder, Hoover & Young's is their high-density fit
/// (N = 0 in the file), drawn only over the solid branch that our states reach.
const REFERENCE_CURVES: [(&str, &str, usize, &str); 4] = [
    (
        "engel2013",
        "EDMD",
        65536,
        "Engel et al. 2013 EDMD, N = 256²",
    ),
    (
        "engel2013",
        "MPMC",
        1048576,
        "Engel et al. 2013 MPMC, N = 1024²",
    ),
    (
        "li2022",
        "MPMC",
        16384,
        "Li et al. 2022 MPMC, N = 128² (1 : √3/2)",
    ),
    ("ahy1968", "FIT", 0, "Alder, Hoover & Young 1968, solid fit"),
];

/// A state's legend in the ordering charts: its ν, and its start when it is a crystal's.
fn ordering_label(o: &Ordering) -> String {
    match o.start {
        EosStart::Melt => format!("ν = {:.3}", o.nu),
        EosStart::Crystal => format!("ν = {:.3}, crystal start", o.nu),
    }
}

/// The four charts (`eos`, `eos_loop`: the same over `loop_range` only, `g6`,
/// `sub_box_densities`) of the states of N disks; the loop's cubic is drawn over the melted
/// states in `loop_range` (the states it was fitted to).
pub fn eos_charts(
    n: usize,
    states: &[EosState],
    refs: &[Reference],
    loop_analysis: Option<&LoopAnalysis>,
    loop_range: [f64; 2],
    orderings: &[Ordering],
) -> Vec<Chart> {
    let colours = &PALETTE;
    let pts = |label: String, c: RGBColor, d: Vec<(f64, f64, f64)>| Series {
        label,
        colour: c,
        data: d.iter().map(|p| (p.0, p.1)).collect(),
        style: Style::Points {
            errors: d.iter().map(|p| Some(p.2)).collect(),
            hollow: false,
        },
    };
    let of_start = |start: EosStart| -> Vec<(f64, f64, f64)> {
        states
            .iter()
            .filter(|s| s.start == start)
            .map(|s| (s.nu, s.pressure, s.pressure_stderr))
            .collect()
    };
    let mut series = vec![pts(
        format!("helfand EDMD, N = {n}"),
        colours[0],
        of_start(EosStart::Melt),
    )];
    let crystal = of_start(EosStart::Crystal);
    if !crystal.is_empty() {
        // the solid branch started as a single crystal: open markers beside the melted states
        let mut s = pts(
            format!("helfand EDMD, N = {n}, crystal start"),
            colours[0],
            crystal,
        );
        if let Style::Points { hollow, .. } = &mut s.style {
            *hollow = true;
        }
        series.push(s);
    }
    let hi = states.last().map_or(0.74, |s| s.nu);
    for (k, (src, method, rn, label)) in REFERENCE_CURVES.iter().enumerate() {
        let d: Vec<(f64, f64)> = refs
            .iter()
            .filter(|r| {
                r.source == *src
                    && r.method == *method
                    && r.n == *rn
                    && (r.n != 16384 || r.in_crystal_box())
                    // a fit is drawn only where our states are, not to its last tabulated ν
                    && (r.n != 0 || r.nu <= hi + 1e-9)
            })
            .map(|r| (r.nu, r.pressure))
            .collect();
        if d.is_empty() {
            continue;
        }
        series.push(Series {
            label: label.to_string(),
            colour: colours[k + 1],
            data: d,
            style: if k == 0 { Style::Dashed } else { Style::Line },
        });
    }
    if let Some(a) = loop_analysis {
        let c = a.coefficients;
        let fitted = || {
            states.iter().filter(|s| {
                s.start == EosStart::Melt
                    && s.nu >= loop_range[0] - 1e-12
                    && s.nu <= loop_range[1] + 1e-12
            })
        };
        let fit_from = fitted().map(|s| s.nu).fold(f64::INFINITY, f64::min);
        let fit_to = fitted().map(|s| s.nu).fold(f64::NEG_INFINITY, f64::max);
        let curve: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let nu = fit_from + (fit_to - fit_from) * i as f64 / 100.0;
                let v = area_per_disk(nu);
                (nu, c[0] + v * (c[1] + v * (c[2] + v * c[3])))
            })
            .collect();
        series.push(Series {
            label: "cubic fit in v".into(),
            colour: colours[5],
            data: curve,
            style: Style::Dashed,
        });
        if let Some(e) = &a.central {
            series.push(Series {
                label: match a.pressure_stderr {
                    Some(se) => format!("equal area βP*σ² = {:.3} ± {se:.3}", e.pressure),
                    None => format!("equal area βP*σ² = {:.3} (no error)", e.pressure),
                },
                colour: colours[6],
                data: vec![(e.nu_liquid, e.pressure), (e.nu_hexatic, e.pressure)],
                style: Style::Line,
            });
        }
    }
    // the loop region alone: its pressure differences (~0.02) are lost on the full axis
    let in_loop = |x: f64| x >= loop_range[0] - 1e-12 && x <= loop_range[1] + 1e-12;
    let loop_series: Vec<Series> = series
        .iter()
        .filter(|s| !s.label.contains("crystal start") && !s.label.starts_with("Alder"))
        .map(|s| {
            let keep: Vec<usize> = (0..s.data.len())
                .filter(|&k| in_loop(s.data[k].0))
                .collect();
            Series {
                label: s.label.clone(),
                colour: s.colour,
                data: keep.iter().map(|&k| s.data[k]).collect(),
                style: match &s.style {
                    Style::Points { errors, hollow } => Style::Points {
                        errors: keep.iter().map(|&k| errors[k]).collect(),
                        hollow: *hollow,
                    },
                    other => other.clone(),
                },
            }
        })
        .filter(|s| !s.data.is_empty())
        .collect();
    // βPσ² against ν, linear axes: the whole range and the loop's
    let pressure_chart = |file_stem: &str, title: String, series, description: &str| Chart {
        file_stem: file_stem.into(),
        title,
        x_label: "packing fraction ν".into(),
        y_label: "βPσ²".into(),
        x_log: false,
        y_log: false,
        x_ticks: None,
        panel: None,
        y_range: None,
        series,
        description: description.into(),
    };
    let eos_loop = pressure_chart(
        "eos_loop",
        format!(
            "The Mayer–Wood loop, N = {n}: melted states in ν = {}–{}",
            loop_range[0], loop_range[1]
        ),
        loop_series,
        "βPσ²(ν) over the loop's fit range: the states fitted, the cubic, the equal-area line and the references there",
    );
    let eos = pressure_chart(
        "eos",
        format!("Hard-disk equation of state through melting, N = {n}"),
        series,
        "βPσ²(ν) of honestly started states with the references of docs/hard-disk-eos-references.csv",
    );
    // one colour per state along the sequential scale, dilute dark to dense light: nine or more
    // states would repeat a cycle of distinct colours
    let by_nu = |k: usize| sequential(k as f64 / orderings.len().saturating_sub(1).max(1) as f64);
    let mut g6_series = Vec::new();
    for (k, o) in orderings.iter().enumerate() {
        if let Some(f) = &o.orientational {
            g6_series.push(Series {
                label: ordering_label(o),
                colour: by_nu(k),
                data: f.r.iter().zip(&f.y).map(|(a, b)| (*a, *b)).collect(),
                style: Style::Points {
                    errors: vec![None; f.r.len()],
                    hollow: false,
                },
            });
        }
    }
    let g6 = Chart {
        file_stem: "g6".into(),
        title: format!("Envelope of g₆(r), N = {n} (power law: hexatic, exponential: liquid)"),
        x_label: "r / σ".into(),
        y_label: "g₆(r)".into(),
        x_log: true,
        y_log: true,
        x_ticks: None,
        panel: None,
        y_range: None,
        series: g6_series,
        description: "g6 envelopes of the final configurations".into(),
    };
    let mut density_series = Vec::new();
    for (k, o) in orderings.iter().enumerate() {
        if let Some(d) = o.sub_boxes.iter().find(|d| d.divisions == 8) {
            let total: u64 = d.histogram.iter().sum();
            density_series.push(Series {
                label: ordering_label(o),
                colour: by_nu(k),
                data: d
                    .histogram
                    .iter()
                    .enumerate()
                    .filter(|(b, _)| (*b as f64 + 0.5) * d.bin_width > 0.6)
                    .map(|(b, &c)| {
                        (
                            (b as f64 + 0.5) * d.bin_width,
                            c as f64 / total as f64 / d.bin_width,
                        )
                    })
                    .collect(),
                style: Style::Line,
            });
        }
    }
    let densities = Chart {
        file_stem: "sub_box_densities".into(),
        title: format!("Packing fraction in 8 × 8 sub-boxes, N = {n}"),
        x_label: "local ν".into(),
        y_label: "probability density".into(),
        x_log: false,
        y_log: false,
        x_ticks: None,
        panel: None,
        y_range: None,
        series: density_series,
        description: "sub-box packing distributions of the final configurations".into(),
    };
    vec![eos, eos_loop, g6, densities]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eos::{references, EosConfiguration};

    fn state(nu: f64, pressure: f64) -> EosState {
        EosState {
            n: 64,
            nu,
            seed: 1,
            box_size: [8.0, 8.0],
            start: crate::eos::EosStart::Melt,
            melt_nu: 0.55,
            melt_per_disk: 1.0,
            melted_psi6: 0.1,
            compression_steps: 1,
            compression_pushes: 0,
            compression_per_disk: 1.0,
            equilibrate_per_disk: 1.0,
            block_per_disk: 1.0,
            blocks: vec![],
            z: pressure * std::f64::consts::PI / (4.0 * nu),
            z_stderr: 0.01,
            pressure,
            pressure_stderr: 0.01,
            psi6: 0.5,
            psi6_stderr: 0.01,
            z_halves: None,
            psi6_halves: None,
            anisotropy: 0.0,
            anisotropy_stderr: 0.0,
            wall_seconds: 0.0,
            collisions: 0,
        }
    }

    /// A perfect triangular crystal of 16 × 16 disks (spacing 1.1), labelled ν.
    fn crystal(nu_label: f64) -> Ordering {
        let (a, nx, ny) = (1.1, 16usize, 16usize);
        let h = a * 3f64.sqrt() / 2.0;
        let positions = (0..nx * ny)
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                [(i as f64 + 0.5 * (j % 2) as f64) * a, j as f64 * h]
            })
            .collect();
        let c = EosConfiguration {
            n: nx * ny,
            nu: nu_label,
            box_size: [nx as f64 * a, ny as f64 * h],
            positions,
        };
        crate::eos::ordering_of(&c, crate::eos::EosStart::Melt).unwrap()
    }

    /// Every character of the charts' texts has a glyph in the bundled font: a missing one
    /// draws as an empty box or nothing (the eos PNGs once lost their "²" and "√" this way).
    #[test]
    fn every_character_of_the_eos_charts_is_in_the_font() {
        use ab_glyph::Font;
        let font = ab_glyph::FontRef::try_from_slice(crate::FONT_DEJAVU_SANS_SUBSET).unwrap();
        let states: Vec<EosState> = [0.70, 0.72, 0.74]
            .iter()
            .map(|&nu| state(nu, 9.0 + (nu - 0.70) * 30.0))
            .collect();
        let orderings = vec![crystal(0.70), crystal(0.74)];
        let charts = eos_charts(64, &states, &references(), None, [0.69, 0.72], &orderings);
        let mut texts = Vec::new();
        for c in &charts {
            texts.extend([c.title.clone(), c.x_label.clone(), c.y_label.clone()]);
            texts.extend(c.series.iter().map(|s| s.label.clone()));
        }
        let all: String = texts.concat();
        assert!(all.contains('²') && all.contains('√'), "{all}");
        let missing: Vec<char> = all.chars().filter(|&c| font.glyph_id(c).0 == 0).collect();
        assert!(missing.is_empty(), "no glyph for {missing:?} in: {texts:?}");
    }

    /// The references are drawn where they exist: the solid fit (ahy1968) over ν ≤ the last
    /// state only, and each state of the ordering charts in its own colour.
    #[test]
    fn crystal_starts_are_their_own_open_series_and_the_melted_ones_stay_filled() {
        let mut states: Vec<EosState> = [0.70, 0.72].iter().map(|&nu| state(nu, 9.2)).collect();
        for nu in [0.73, 0.74] {
            let mut s = state(nu, 10.0);
            s.start = crate::eos::EosStart::Crystal;
            states.push(s);
        }
        let charts = eos_charts(64, &states, &references(), None, [0.69, 0.72], &[]);
        let points = |label: &str| {
            let s = charts[0]
                .series
                .iter()
                .find(|s| s.label == label)
                .unwrap_or_else(|| panic!("no series {label}"));
            let hollow = matches!(s.style, Style::Points { hollow: true, .. });
            (s.data.iter().map(|p| p.0).collect::<Vec<f64>>(), hollow)
        };
        assert_eq!(points("helfand EDMD, N = 64"), (vec![0.70, 0.72], false));
        assert_eq!(
            points("helfand EDMD, N = 64, crystal start"),
            (vec![0.73, 0.74], true)
        );
    }

    #[test]
    fn the_solid_fit_stops_at_the_last_state_and_each_state_has_its_colour() {
        let states: Vec<EosState> = [0.70, 0.73, 0.74]
            .iter()
            .map(|&nu| state(nu, 9.0))
            .collect();
        let orderings: Vec<Ordering> = (0..10).map(|k| crystal(0.68 + 0.01 * k as f64)).collect();
        let charts = eos_charts(64, &states, &references(), None, [0.69, 0.72], &orderings);
        let fit = charts[0]
            .series
            .iter()
            .find(|s| s.label.starts_with("Alder"))
            .expect("the solid fit is drawn");
        let nus: Vec<f64> = fit.data.iter().map(|p| p.0).collect();
        assert_eq!(nus, vec![0.725, 0.73, 0.74]);
        let densities = &charts[2].series;
        assert_eq!(densities.len(), 10);
        let colours: std::collections::BTreeSet<(u8, u8, u8)> = densities
            .iter()
            .map(|s| (s.colour.0, s.colour.1, s.colour.2))
            .collect();
        assert_eq!(colours.len(), densities.len());
    }
}
