//! The shared drawing of the reproduction's figures: the chart model ([`Chart`], [`Series`],
//! [`Style`]), the palette, axes, ticks, markers, the legend beside the plot, SVG and PNG output
//! (plotters; PNG through its bitmap backend with the DejaVu subset compiled into the binary, as
//! `structure --png`), and [`Inputs`]: everything a figure reads, loaded before any is drawn.

use super::{curves, dt_scan, heat, pole, pressure, ratios, size};
use crate::reproduction::fits::SweepFits;
use crate::reproduction::ReproductionError;
use crate::sweep::{Summary, SweepDir};
use helfand_analysis::Analysis;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::{DashedPathElement, ErrorBar};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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
    /// A solid line in a shaded band of ± `stderr` (one per point): a measured curve with its
    /// standard error at each point.
    Band { stderr: Vec<f64> },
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
    /// A side panel below the legend: the series again over part of the x axis, enlarged (the
    /// insets of the paper's Figs. 3 and 5).
    pub panel: Option<Panel>,
    /// The y axis' data range when some points must not set it (`None`: every point and line
    /// sets it). A point outside it is drawn at the axis' edge as an open triangle pointing off
    /// the plot, labelled with its value ± error ([`off_scale`]); its error bar is not drawn.
    pub y_range: Option<(f64, f64)>,
    /// What the figure shows, one sentence (README, REPRODUCTION.md).
    pub description: String,
}

/// A side panel of a chart: its caption and the x range it shows (its y range follows the
/// series there).
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_range: (f64, f64),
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
/// The grey of theory lines and the paper's curves.
pub const GREY: RGBColor = RGBColor(110, 110, 110);

/// Everything the figures read, loaded before any is drawn: the summary, the fits, and the
/// combined curves (states/*.json) of the largest N of the widest density sweep.
pub struct Inputs<'a> {
    pub summary: &'a Summary,
    pub fits: &'a SweepFits,
    /// The N of the curve figures (Fig. 1), if the summary has a density sweep.
    pub curve_n: Option<usize>,
    /// `(ν, combined analysis with curves)` of each state of `curve_n` whose states/*.json reads.
    pub curve_states: Vec<(f64, Analysis)>,
    /// The states of `curve_n` whose states/*.json is missing or does not read: `(N, ν)`.
    pub lost: Vec<(usize, f64)>,
}

impl<'a> Inputs<'a> {
    /// Reads the states/*.json files of the curve figures from the sweep directory `dir`.
    pub fn load(dir: &Path, summary: &'a Summary, fits: &'a SweepFits) -> Self {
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
        Inputs {
            summary,
            fits,
            curve_n,
            curve_states,
            lost: missing_state_curves(dir, summary),
        }
    }
}

/// A figure's chart, or the figure with the note saying why it is not drawn.
#[derive(Debug, Clone)]
pub enum Drawn {
    Chart(Chart),
    Skipped(Figure),
}

impl From<Chart> for Drawn {
    fn from(c: Chart) -> Self {
        Drawn::Chart(c)
    }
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

/// The charts of a sweep (those with data), and the figures not drawn, in the order of
/// REPRODUCTION.md.
pub fn charts(dir: &Path, summary: &Summary, fits: &SweepFits) -> (Vec<Chart>, Vec<Figure>) {
    let inputs = Inputs::load(dir, summary, fits);
    let i = &inputs;
    let all: Vec<Drawn> = vec![
        curves::msd(i),
        curves::shear_helfand(i),
        curves::heat_helfand(i),
        ratios::diffusion(i).into(),
        ratios::shear(i).into(),
        ratios::bulk(i).into(),
        ratios::heat(i).into(),
        pole::shear_divergence(i).into(),
        dt_scan::shear_dt_scan(i),
        heat::heat_ratio(i).into(),
        heat::heat_dense(i),
        pressure::pressure(i).into(),
        pressure::pressure_ratio(i).into(),
        size::diffusion_size(i),
    ];
    let mut charts = Vec::new();
    let mut skipped = Vec::new();
    for d in all {
        match d {
            Drawn::Chart(c) => charts.push(c),
            Drawn::Skipped(f) => skipped.push(f),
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

/// The size of a chart's figure: [`FIGURE_SIZE`], taller when a side panel needs room below
/// the legend.
pub fn figure_size(chart: &Chart) -> (u32, u32) {
    let (w, h) = FIGURE_SIZE;
    match chart.panel {
        Some(_) => (w, h.max(legend_height(chart) + PANEL_HEIGHT)),
        None => (w, h),
    }
}

/// The height of a side panel (below the legend), pixels.
pub const PANEL_HEIGHT: u32 = 300;

fn legend_height(chart: &Chart) -> u32 {
    let rows = chart.series.iter().filter(|s| !s.label.is_empty()).count() as u32;
    60 + 22 * rows
}

/// The marker shape of each series: each point series its own, in order.
fn marker_shapes(chart: &Chart) -> Vec<usize> {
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
    shapes
}

fn draw_chart<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, chart: &Chart) -> DrawResult {
    // both backends lay text out with the font (the SVG names it "sans-serif" for the viewer)
    register_font(
        "sans-serif",
        FontStyle::Normal,
        crate::FONT_DEJAVU_SANS_SUBSET,
    )
    .map_err(|_| "the built-in font does not load".to_string())?;
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let shapes = marker_shapes(chart);
    // the legend goes to the right of the plot, never over the data; a side panel below it
    let (plot, side) = root.split_horizontally(PLOT_WIDTH);
    let frame = Frame {
        title: &chart.title,
        title_size: 20,
        x_range: None,
    };
    draw_plot(&plot, chart, &frame, &shapes)?;
    match &chart.panel {
        Some(panel) => {
            let (legend, pane) = side.split_vertically(legend_height(chart));
            draw_legend(&legend, chart, &shapes)?;
            let frame = Frame {
                title: &panel.title,
                title_size: 15,
                x_range: Some(panel.x_range),
            };
            draw_plot(&pane, chart, &frame, &shapes)?;
        }
        None => draw_legend(&side, chart, &shapes)?,
    }
    root.present().map_err(err)?;
    Ok(())
}

/// What one plot of a chart shows: its caption and the x range of the series drawn (all of
/// them, or a side panel's part).
struct Frame<'a> {
    title: &'a str,
    title_size: u32,
    x_range: Option<(f64, f64)>,
}

/// The series of `chart` restricted to `x_range` (every point of a series inside it).
fn series_in(chart: &Chart, x_range: Option<(f64, f64)>) -> Vec<Series> {
    let Some((lo, hi)) = x_range else {
        return chart.series.clone();
    };
    let inside = |x: f64| x >= lo && x <= hi;
    chart
        .series
        .iter()
        .map(|s| {
            let keep: Vec<bool> = s.data.iter().map(|p| inside(p.0)).collect();
            let pick = |v: &[f64]| -> Vec<f64> {
                v.iter()
                    .zip(&keep)
                    .filter(|(_, k)| **k)
                    .map(|(x, _)| *x)
                    .collect()
            };
            let style = match &s.style {
                Style::Points { errors, hollow } => Style::Points {
                    errors: errors
                        .iter()
                        .zip(&keep)
                        .filter(|(_, k)| **k)
                        .map(|(e, _)| *e)
                        .collect(),
                    hollow: *hollow,
                },
                Style::Band { stderr } => Style::Band {
                    stderr: pick(stderr),
                },
                other => other.clone(),
            };
            // a line is cut at the range's ends (a two-point line across it stays drawn); points
            // and bands keep the values inside
            let data = match s.style {
                Style::Line | Style::Dashed => clip_line(&s.data, lo, hi),
                _ => s.data.iter().copied().filter(|p| inside(p.0)).collect(),
            };
            Series {
                label: s.label.clone(),
                colour: s.colour,
                data,
                style,
            }
        })
        .collect()
}

/// The part of the polyline `data` (x increasing) with x in [lo, hi], with the points where it
/// crosses lo and hi interpolated.
fn clip_line(data: &[(f64, f64)], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let at =
        |a: (f64, f64), b: (f64, f64), x: f64| (x, a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0));
    let mut out = Vec::new();
    for (k, &p) in data.iter().enumerate() {
        if let Some(&q) = k.checked_sub(1).map(|j| &data[j]) {
            for edge in [lo, hi] {
                if (q.0 < edge && p.0 > edge) || (q.0 > edge && p.0 < edge) {
                    out.push(at(q, p, edge));
                }
            }
        }
        if p.0 >= lo && p.0 <= hi {
            out.push(p);
        }
    }
    out
}

fn draw_plot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart,
    frame: &Frame,
    shapes: &[usize],
) -> DrawResult {
    let series = series_in(chart, frame.x_range);
    let xs = series.iter().flat_map(|s| s.data.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| {
        let errs: Vec<Option<f64>> = match &s.style {
            Style::Points { errors, .. } => errors.clone(),
            Style::Band { stderr } => stderr.iter().map(|e| Some(*e)).collect(),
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
    // a chart's own y range bounds what its points may stretch (off-scale points sit at its edge)
    let ys: Vec<f64> = match chart.y_range {
        Some((lo, hi)) => ys.map(|y| y.clamp(lo, hi)).collect(),
        None => ys.collect(),
    };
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
        None => log_ticks(x0, x1),
    }
    .into_iter()
    .filter(|v| *v >= x0 && *v <= x1)
    .collect();
    // and a log y axis likewise (plotters labels 0.01–0.09 one by one, and nothing above)
    let y_ticks = log_ticks(y0, y1);
    let on = Plot {
        chart,
        frame,
        series: &series,
        shapes,
        y_bounds: (y0, y1),
        x_mid: if x_log {
            (x0 * x1).sqrt()
        } else {
            0.5 * (x0 + x1)
        },
    };
    match (x_log, y_log) {
        (false, false) => draw_on(area, &on, x0..x1, y0..y1),
        (true, false) => draw_on(
            area,
            &on,
            (x0..x1).log_scale().with_key_points(ticks),
            y0..y1,
        ),
        (false, true) => draw_on(
            area,
            &on,
            x0..x1,
            (y0..y1).log_scale().with_key_points(y_ticks),
        ),
        (true, true) => draw_on(
            area,
            &on,
            (x0..x1).log_scale().with_key_points(ticks),
            (y0..y1).log_scale().with_key_points(y_ticks),
        ),
    }
}

/// The ticks of a log axis from `lo` to `hi` (> 0): 1, 2, 5 × 10^k over up to four decades,
/// only the powers of ten over more (or the labels crowd).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if lo > 0.0 && hi / lo > 1e4 {
        ticks_of(lo, hi, &[1.0])
    } else {
        one_two_five(lo, hi)
    }
}

/// 1, 2, 5 × 10^k between `lo` and `hi` (> 0): the ticks of a log axis.
fn one_two_five(lo: f64, hi: f64) -> Vec<f64> {
    ticks_of(lo, hi, &[1.0, 2.0, 5.0])
}

/// m × 10^k for each m of `mantissas` between `lo` and `hi` (> 0).
fn ticks_of(lo: f64, hi: f64, mantissas: &[f64]) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
        for m in mantissas {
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

/// A point of a series outside the y bounds of its plot: drawn at the edge it lies beyond.
#[derive(Debug, Clone, PartialEq)]
pub struct OffScale {
    /// Its x.
    pub x: f64,
    /// Its value and error.
    pub y: f64,
    pub error: Option<f64>,
    /// Above the top (true) or below the bottom.
    pub above: bool,
    /// The label drawn beside its marker: the value ± error.
    pub label: String,
}

/// The points of a point series outside `(y0, y1)`, with their labels; every other series has
/// none.
pub fn off_scale(series: &Series, (y0, y1): (f64, f64)) -> Vec<OffScale> {
    let Style::Points { errors, .. } = &series.style else {
        return Vec::new();
    };
    series
        .data
        .iter()
        .zip(errors)
        .filter(|(p, _)| p.1 > y1 || p.1 < y0)
        .map(|(&(x, y), &e)| OffScale {
            x,
            y,
            error: e,
            above: y > y1,
            label: match e {
                Some(e) => format!("{} ± {}", tick(y), tick(e)),
                None => tick(y),
            },
        })
        .collect()
}

/// One plot's series, already restricted to its x range, and the axis' y bounds.
struct Plot<'a> {
    chart: &'a Chart,
    frame: &'a Frame<'a>,
    series: &'a [Series],
    shapes: &'a [usize],
    y_bounds: (f64, f64),
    /// The middle of the x axis (geometric on a log axis): an off-scale label goes to the side
    /// of its marker facing it.
    x_mid: f64,
}

fn draw_on<DB, X, Y>(area: &DrawingArea<DB, Shift>, on: &Plot, x: X, y: Y) -> DrawResult
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let chart = on.chart;
    let small = on.frame.x_range.is_some();
    let mut cc = ChartBuilder::on(area)
        .caption(on.frame.title, ("sans-serif", on.frame.title_size))
        .margin(if small { 8 } else { 16 })
        .margin_right(if small { 20 } else { 16 })
        .x_label_area_size(if small { 40 } else { 50 })
        .y_label_area_size(if small { 60 } else { 80 })
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    let mut mesh = cc.configure_mesh();
    mesh.x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .label_style(("sans-serif", if small { 12 } else { 15 }))
        .axis_desc_style(("sans-serif", if small { 13 } else { 17 }))
        .light_line_style(TRANSPARENT);
    if small {
        // a panel a third of the plot's size: fewer labels, or they crowd
        mesh.x_labels(6).y_labels(6);
    }
    mesh.draw().map_err(err)?;
    let (y0, y1) = on.y_bounds;
    let clamp = |v: f64| v.clamp(y0, y1);
    // the bands first, so that every line and marker is drawn over them
    for s in on.series {
        if let Style::Band { stderr } = &s.style {
            if s.data.len() < 2 {
                continue;
            }
            let upper = s
                .data
                .iter()
                .zip(stderr)
                .map(|(p, e)| (p.0, clamp(p.1 + e)));
            let lower = s
                .data
                .iter()
                .zip(stderr)
                .map(|(p, e)| (p.0, clamp(p.1 - e)));
            let outline: Vec<(f64, f64)> = upper.chain(lower.rev()).collect();
            cc.draw_series(std::iter::once(Polygon::new(
                outline,
                s.colour.mix(BAND_OPACITY).filled(),
            )))
            .map_err(err)?;
        }
    }
    // off-scale labels at one edge take successive rows, so that two near in x do not overprint
    let mut label_rows = [0i32; 2];
    for (s, &shape) in on.series.iter().zip(on.shapes) {
        let c = s.colour;
        match &s.style {
            Style::Line | Style::Band { .. } => {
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
                let inside = |py: f64| py >= y0 && py <= y1;
                // a point beyond the axis: an open triangle at the edge pointing off the plot,
                // its value ± error beside it
                for o in off_scale(s, (y0, y1)) {
                    let at = if o.above { y1 } else { y0 };
                    let row = &mut label_rows[usize::from(o.above)];
                    let row_px = 15 * *row;
                    *row += 1;
                    // pixel offsets (y down): the tip at the edge, the base inside the plot
                    let sign = if o.above { 1 } else { -1 };
                    let tip = (0, sign);
                    let outline = vec![tip, (-6, 12 * sign), (6, 12 * sign), tip];
                    cc.draw_series(std::iter::once(
                        EmptyElement::at((o.x, at))
                            + PathElement::new(outline, c.stroke_width(2))
                            + Text::new(
                                o.label,
                                (
                                    if o.x > on.x_mid { -9 } else { 9 },
                                    if o.above { 1 + row_px } else { -15 - row_px },
                                ),
                                ("sans-serif", 13).into_font().color(&c).pos(Pos::new(
                                    if o.x > on.x_mid {
                                        HPos::Right
                                    } else {
                                        HPos::Left
                                    },
                                    VPos::Top,
                                )),
                            ),
                    ))
                    .map_err(err)?;
                }
                cc.draw_series(s.data.iter().zip(errors).filter_map(|(&(px, py), e)| {
                    e.filter(|_| inside(py)).map(|e| {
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
                let shown = s.data.iter().copied().filter(|p| inside(p.1));
                with_marker!(shape, style, shown, |it| cc
                    .draw_series(it)
                    .map(|_| ())
                    .map_err(err))?;
            }
        }
    }
    Ok(())
}

/// The opacity of a band of ± one standard error around its line.
const BAND_OPACITY: f64 = 0.2;

/// The legend: one row per labelled series, beside the plot.
fn draw_legend<DB: DrawingBackend>(
    legend: &DrawingArea<DB, Shift>,
    chart: &Chart,
    shapes: &[usize],
) -> DrawResult {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let font = ("sans-serif", 14).into_font();
    let mut row = 0;
    for (s, &shape) in chart.series.iter().zip(shapes) {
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
            Style::Band { .. } => {
                legend
                    .draw(&Rectangle::new(
                        [(8, y - 6), (34, y + 6)],
                        c.mix(BAND_OPACITY).filled(),
                    ))
                    .map_err(err)?;
                legend
                    .draw(&PathElement::new(vec![(8, y), (34, y)], c.stroke_width(2)))
                    .map_err(err)?
            }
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
    Ok(())
}

/// The chart as SVG text.
pub fn render_svg(chart: &Chart) -> Result<String, ReproductionError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, figure_size(chart)).into_drawing_area();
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
    let (w, h) = figure_size(chart);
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
        // over more than four decades only the powers of ten
        let t = log_ticks(0.005, 300.0);
        assert_eq!(t.len(), 5, "{t:?}");
        assert!(
            (t[0] - 0.01).abs() < 1e-15 && (t[4] - 100.0).abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn the_sequential_scale_runs_dark_to_light() {
        let lum = |c: RGBColor| 0.3 * c.0 as f64 + 0.59 * c.1 as f64 + 0.11 * c.2 as f64;
        let steps: Vec<f64> = (0..=10).map(|i| lum(sequential(i as f64 / 10.0))).collect();
        assert!(steps.windows(2).all(|w| w[1] > w[0]), "{steps:?}");
    }

    #[test]
    fn a_line_is_cut_at_the_ends_of_a_panel() {
        let l = clip_line(&[(0.0, 1.0), (1.0, 3.0)], 0.25, 0.5);
        assert_eq!(l, vec![(0.25, 1.5), (0.5, 2.0)]);
        let l = clip_line(&[(0.0, 0.0), (0.1, 1.0), (0.2, 2.0), (0.4, 4.0)], 0.0, 0.3);
        assert_eq!(l.len(), 4, "{l:?}");
        assert!(
            (l[3].0 - 0.3).abs() < 1e-12 && (l[3].1 - 3.0).abs() < 1e-12,
            "{l:?}"
        );
        assert!(clip_line(&[(0.5, 1.0), (0.6, 1.0)], 0.0, 0.2).is_empty());
    }

    #[test]
    fn a_single_value_gets_a_window_around_it() {
        let (lo, hi) = axis_range([0.6].into_iter(), false);
        assert!(lo < 0.6 && hi > 0.6 && hi - lo > 0.05, "{lo} {hi}");
        let (lo, hi) = axis_range([0.1, -1.0, 10.0].into_iter(), true);
        assert!(lo > 0.0 && lo < 0.1 && hi > 10.0, "{lo} {hi}");
    }
}
