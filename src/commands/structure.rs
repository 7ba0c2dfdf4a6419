//! `helfand structure`: bond-orientational order and pair correlations of a recording's
//! configurations at chosen times, rebuilt from its measurement-start snapshot and collisions
//! (free flight between collisions, never by re-running the physics).

use crate::args::{non_negative, positive};
use crate::shared::{check_frame_span, recording_clock, shortest_12 as short, FrameTimes};
use anyhow::{bail, Context, Result};
use clap::{ArgGroup, Args};
use helfand_analysis::{
    analyse_structure, ordering, ConfigurationReplay, Structure, StructureOptions,
};
use helfand_engine::Collision;
use helfand_record::Recording;
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Frames every this many t_E when neither `--every` nor `--every-abs` is given.
pub const DEFAULT_EVERY_TE: f64 = 10.0;
/// Most frames one command analyses: every frame keeps its ψ₆ per disk and its g(r) until the
/// output is written, and a tiny `--every` (or one below the round-off of `--from`, which never
/// advances the frame time) would otherwise run for ever and fill the memory.
pub const MAX_FRAMES: f64 = 100_000.0;

#[derive(Args, Debug)]
#[command(group(ArgGroup::new("outputs").args(["csv", "png", "order_csv"]).multiple(true)))]
pub struct StructureArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    #[command(flatten)]
    pub frames: FrameTimes,
    /// Bin width of g(r) and g₆(r), in σ.
    #[arg(long, value_name = "DR", default_value_t = StructureOptions::default().bin_width, value_parser = positive, allow_negative_numbers = true)]
    pub bin_width: f64,
    /// Write g(r) and g₆(r) of every frame to this CSV file (refused if it exists, unless
    /// --force; never the recording itself).
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// Draw the configuration at --at (or --at-abs) to this PNG: disks coloured by ψ₆ (hue: arg ψ₆,
    /// brightness: |ψ₆|), the box, a legend (refused if it exists, unless --force; never the
    /// recording itself). Without --every, --from or --to the table has the picture's frame only.
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// Time of the --png picture, this many t_E after the measurement start.
    #[arg(long = "at", value_name = "T_E", value_parser = non_negative, requires = "png", conflicts_with = "at_abs", allow_negative_numbers = true)]
    pub at_te: Option<f64>,
    /// Time of the --png picture, this much absolute time after the measurement start instead.
    #[arg(long, value_name = "T", value_parser = non_negative, requires = "png", allow_negative_numbers = true)]
    pub at_abs: Option<f64>,
    /// Width of the --png picture in pixels; the box spans it less 10 px margins, and its height
    /// follows the box's aspect ratio plus a 100 px legend band (at most 128 M pixels in all).
    #[arg(long, value_name = "PX", default_value_t = crate::picture::DEFAULT_PICTURE_WIDTH_PX, value_parser = png_width, requires = "png")]
    pub png_size: u32,
    /// Also compute S(k) of every frame for |k| up to this many 1/σ (costs O(N · K_MAX²): about
    /// 2 s per frame at N = 16 384, K_MAX = 10).
    #[arg(long, value_name = "K_MAX", value_parser = positive, allow_negative_numbers = true)]
    pub structure_factor: Option<f64>,
    /// Write the ordering of every frame (g₆ and g(r)-peak envelopes, sub-box packing
    /// histograms, Voronoi local packing histogram, S(k) if asked) to this CSV file, one row per
    /// point: frame,time,quantity,x,y (refused if it exists, unless --force).
    #[arg(long, value_name = "FILE.csv")]
    pub order_csv: Option<PathBuf>,
    /// Replace an existing --csv or --png file.
    #[arg(long, requires = "outputs")]
    pub force: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn png_width(s: &str) -> Result<u32, String> {
    let range = crate::picture::PICTURE_WIDTH_RANGE_PX;
    match s.parse::<u32>() {
        Ok(px) if range.contains(&px) => Ok(px),
        _ => Err(format!(
            "must be a whole number of pixels from {} to {}, got {s}",
            range.start(),
            range.end()
        )),
    }
}

/// One frame: its absolute time, its time since the measurement start in t_E, its structure.
struct Frame {
    time: f64,
    since_start_te: f64,
    structure: Structure,
    ordering: FrameOrdering,
}

/// Sub-box divisions m (m × m boxes) of the local-density distributions.
pub const SUB_BOX_DIVISIONS: [usize; 3] = [4, 8, 16];
/// Bins of the local packing histograms over [0, close packing].
pub const LOCAL_PACKING_BINS: usize = 60;

/// Ordering beyond ψ₆ of one frame (helfand_analysis::ordering).
#[derive(serde::Serialize)]
struct FrameOrdering {
    orientational_decay: Option<ordering::DecayFits>,
    positional_decay: Option<ordering::DecayFits>,
    sub_boxes: Vec<ordering::SubBoxDensities>,
    voronoi_packing_mean: f64,
    voronoi_packing_std: f64,
    voronoi_packing_histogram: Vec<u64>,
    structure_factor: Option<ordering::StructureFactor>,
}

fn frame_ordering(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
    s: &Structure,
    k_max: Option<f64>,
) -> Result<FrameOrdering> {
    let spacing = ordering::lattice_spacing(positions.len(), box_size);
    let local = ordering::local_packing(&ordering::voronoi_areas(positions, box_size)?);
    let k = local.len() as f64;
    let mean = local.iter().sum::<f64>() / k;
    let std = (local.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0).max(1.0)).sqrt();
    let width = ordering::MAX_PACKING / LOCAL_PACKING_BINS as f64;
    let mut histogram = vec![0u64; LOCAL_PACKING_BINS];
    for v in &local {
        histogram[((v / width) as usize).min(LOCAL_PACKING_BINS - 1)] += 1;
    }
    Ok(FrameOrdering {
        orientational_decay: ordering::orientational_decay(&s.pair_correlation, spacing),
        positional_decay: ordering::positional_decay(&s.pair_correlation, spacing),
        sub_boxes: ordering::sub_box_densities(
            positions,
            box_size,
            &SUB_BOX_DIVISIONS,
            LOCAL_PACKING_BINS,
        )?,
        voronoi_packing_mean: mean,
        voronoi_packing_std: std,
        voronoi_packing_histogram: histogram,
        structure_factor: k_max
            .map(|k| ordering::structure_factor(positions, box_size, k, 0.05))
            .transpose()?,
    })
}

/// Most bins of g(r) and g₆(r) (each frame keeps its curves: 10⁶ bins are ~50 MB a frame).
const MAX_BINS: f64 = 1e6;

pub fn run(args: StructureArgs) -> Result<ExitCode> {
    let path = crate::shared::find_recording(&args.file);
    let recording = Recording::open(&path)?;
    let stream = recording.measurement_stream()?;
    let start = stream.snapshot().clone();
    let end = stream
        .end_time()
        .with_context(|| format!("{}: the recording has no end time", path.display()))?;
    let n = start.positions.len();
    let [lx, ly] = start.box_size;
    let clock = recording_clock(&start, &path)?;
    let (nu, temperature, t_e) = (clock.nu, clock.temperature, clock.t_e);
    let every = args.frames.every(DEFAULT_EVERY_TE, t_e);
    let span = end - start.time;
    // the picture's time, past the end an error (no option is silently clamped)
    let picture_offset = match (&args.png, args.at_abs.or(args.at_te.map(|x| x * t_e))) {
        (Some(_), None) => bail!("--png needs the time of the picture: --at T_E or --at-abs T"),
        (_, Some(at)) if at > span * (1.0 + 1e-12) => bail!(
            "--at is {} t_E after the measurement start, past the recording's end ({} t_E)",
            short(at / t_e),
            short(span / t_e)
        ),
        (_, at) => at,
    };

    let (from, last) = match picture_offset {
        // a picture alone: the table has its frame only (not every 10 t_E of a long recording)
        Some(at) if !args.frames.any_given() => check_frame_span(at, Some(at), span, t_e)?,
        _ => args.frames.span(span, t_e)?,
    };
    // the frame loop below stops by time; refuse first what it could not finish (a span over a
    // tiny step is +inf here, never NaN: both are finite and the step is > 0)
    let frame_count = ((last - from) / every).floor() + 1.0;
    if frame_count > MAX_FRAMES || from + every == from {
        bail!(
            "--every {} t_E from {} to {} t_E gives more than {MAX_FRAMES} frames; choose a larger --every or a shorter --from/--to span",
            short(every / t_e),
            short(from / t_e),
            short(last / t_e)
        );
    }

    // a refused output fails before the replay, and never names the input (any spelling)
    if let Some(p) = &args.csv {
        crate::output::check_output(p, "--csv", std::slice::from_ref(&path), args.force)?;
    }
    if let Some(p) = &args.order_csv {
        crate::output::check_output(p, "--order-csv", std::slice::from_ref(&path), args.force)?;
        if args
            .csv
            .as_ref()
            .is_some_and(|c| crate::output::same_file(c, p))
        {
            bail!("--csv and --order-csv name the same file {}", p.display());
        }
    }
    if let Some(p) = &args.png {
        crate::output::check_output(p, "--png", std::slice::from_ref(&path), args.force)?;
        if args
            .csv
            .as_ref()
            .is_some_and(|c| crate::output::same_file(c, p))
        {
            bail!("--csv and --png name the same file {}", p.display());
        }
        let (width, height) = crate::picture::picture_size(args.png_size, start.box_size);
        if u64::from(width) * u64::from(height) > crate::picture::MAX_PICTURE_PIXELS {
            bail!(
                "--png: a box of {lx:.6} x {ly:.6} would make a picture of {width} x {height} pixels, more than {} M; choose a smaller --png-size",
                crate::picture::MAX_PICTURE_PIXELS / 1_000_000
            );
        }
    }

    // g(r) holds a few numbers per bin and frame: 1e-9 asked for 40 GB and aborted
    let bins = 0.5 * lx.min(ly) / args.bin_width;
    if bins > MAX_BINS {
        bail!(
            "--bin-width {} makes about {} bins up to half the box ({}), more than {MAX_BINS:e}; choose a wider bin",
            short(args.bin_width),
            short(bins.round()),
            short(0.5 * lx.min(ly))
        );
    }
    let options = StructureOptions {
        bin_width: args.bin_width,
        ..StructureOptions::default()
    };
    let mut replay = ConfigurationReplay::new(&start)?;
    let mut collisions = stream.collisions().map(|c| c.map_err(anyhow::Error::from));
    let mut frames = Vec::new();
    let mut pending_picture = picture_offset;
    // the picture's configuration, taken when the frames pass its time (the replay only goes
    // forward)
    let take_picture = |replay: &mut ConfigurationReplay,
                        mut collisions: &mut dyn Iterator<Item = Result<Collision>>,
                        offset: f64|
     -> Result<()> {
        let t = start.time + offset.min(span);
        let snapshot = replay.snapshot_at(t, &mut collisions)?;
        let structure = analyse_structure(&snapshot.positions, snapshot.box_size, &options)
            .with_context(|| format!("picture at t = {t}"))?;
        let picture = crate::picture::Picture {
            positions: &snapshot.positions,
            box_size: snapshot.box_size,
            psi6: &structure.psi6,
            caption: [
                format!("N = {n}, ν = {nu:.4}, Ψ₆ = {:.3}", structure.global_psi6),
                format!(
                    "t = {:.2} t_E after the measurement start (t = {t:.2})",
                    offset / t_e
                ),
            ],
        };
        let png = args.png.as_ref().expect("a picture time only with --png");
        crate::output::write_replacing(png, args.force, |w| {
            crate::picture::write_png(&picture, args.png_size, w)
        })
    };
    // frame k at from + k·every (computed from k, so no round-off accumulates over many frames)
    for k in 0u64.. {
        let offset = from + k as f64 * every;
        if offset > last * (1.0 + 1e-12) {
            break;
        }
        if let Some(at) = pending_picture.filter(|&at| at <= offset) {
            take_picture(&mut replay, &mut collisions, at)?;
            pending_picture = None;
        }
        let t = start.time + offset.min(span);
        let snapshot = replay.snapshot_at(t, &mut collisions)?;
        let structure = analyse_structure(&snapshot.positions, snapshot.box_size, &options)
            .with_context(|| format!("frame at t = {t}"))?;
        let ordering = frame_ordering(
            &snapshot.positions,
            snapshot.box_size,
            &structure,
            args.structure_factor,
        )
        .with_context(|| format!("ordering of the frame at t = {t}"))?;
        frames.push(Frame {
            time: t,
            since_start_te: offset / t_e,
            structure,
            ordering,
        });
    }
    if let Some(at) = pending_picture {
        take_picture(&mut replay, &mut collisions, at)?;
    }
    if let Some(p) = &args.csv {
        // written whole under a temporary name and renamed: a failed run leaves no half file
        crate::output::write_replacing(p, args.force, |w| {
            writeln!(w, "frame,time,r,g,g6,pairs")?;
            for (k, f) in frames.iter().enumerate() {
                let pc = &f.structure.pair_correlation;
                for b in 0..pc.r.len() {
                    writeln!(
                        w,
                        "{k},{},{},{},{},{}",
                        f.time, pc.r[b], pc.g[b], pc.g6[b], pc.pairs[b]
                    )?;
                }
            }
            Ok(())
        })?;
    }

    if let Some(p) = &args.order_csv {
        crate::output::write_replacing(p, args.force, |w| {
            writeln!(w, "frame,time,quantity,x,y")?;
            for (k, f) in frames.iter().enumerate() {
                let o = &f.ordering;
                let mut row = |q: &str, x: f64, y: f64| writeln!(w, "{k},{},{q},{x},{y}", f.time);
                for (q, fits) in [
                    ("g6_envelope", &o.orientational_decay),
                    ("g_peaks", &o.positional_decay),
                ] {
                    if let Some(d) = fits {
                        for (x, y) in d.r.iter().zip(&d.y) {
                            row(q, *x, *y)?;
                        }
                    }
                }
                for d in &o.sub_boxes {
                    let q = format!("sub_box_packing_m{}", d.divisions);
                    for (b, c) in d.histogram.iter().enumerate() {
                        row(&q, (b as f64 + 0.5) * d.bin_width, *c as f64)?;
                    }
                }
                let width = ordering::MAX_PACKING / LOCAL_PACKING_BINS as f64;
                for (b, c) in o.voronoi_packing_histogram.iter().enumerate() {
                    row("voronoi_packing", (b as f64 + 0.5) * width, *c as f64)?;
                }
                if let Some(sk) = &o.structure_factor {
                    for (x, y) in sk.k.iter().zip(&sk.s) {
                        row("structure_factor", *x, *y)?;
                    }
                }
            }
            Ok(())
        })?;
    }

    if args.json {
        let frames: Vec<_> = frames
            .iter()
            .map(|f| {
                let s = &f.structure;
                let peak = s.pair_correlation.first_peak();
                json!({
                    "time": f.time,
                    "time_te": f.since_start_te,
                    "psi6": s.global_psi6,
                    "six_fold_fraction": s.six_fold_fraction,
                    "mean_coordination": s.mean_coordination,
                    "psi6_abs_histogram": s.psi6_abs_histogram,
                    "g_peak_r": peak.map(|p| p.0),
                    "g_peak": peak.map(|p| p.1),
                    "ordering": &f.ordering,
                })
            })
            .collect();
        let value = json!({
            "path": path.display().to_string(),
            "n": n,
            "nu": nu,
            "box_size": start.box_size,
            "temperature": temperature,
            "mean_free_time": t_e,
            "start_time": start.time,
            "end_time": end,
            "bin_width": args.bin_width,
            "frames": frames,
        });
        println!("{value}");
    } else {
        println!(
            "helfand structure: {}, N = {n}, nu = {nu}, t_E = {t_e:.6}, {} frame(s)",
            path.display(),
            frames.len()
        );
        println!(
            "{:>12} {:>10} {:>8} {:>8} {:>8} {:>8}",
            "time", "t/t_E", "Psi6", "6-fold", "r_peak", "g_peak"
        );
        for f in &frames {
            let s = &f.structure;
            let (r, g) = s
                .pair_correlation
                .first_peak()
                .unwrap_or((f64::NAN, f64::NAN));
            println!(
                "{:>12.6} {:>10.3} {:>8.4} {:>8.4} {:>8.3} {:>8.3}",
                f.time, f.since_start_te, s.global_psi6, s.six_fold_fraction, r, g
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
