//! `helfand eos run`: the hard-disk equation of state through melting, one honestly started
//! state per ν ([`helfand_study::eos`]), each written to `DIR/states/nu<ν>.json` (and its final
//! configuration to `DIR/configurations/nu<ν>.json`) as soon as it is done; states already in
//! the folder are skipped, so a stopped run resumes.

mod view;

use crate::args::positive;
use anyhow::{bail, Context, Result};
use clap::Args;
use helfand_engine::StopOnFlag;
use helfand_study::eos::{run_eos_state, state_file, EosSpec, EosStart};
use helfand_study::files::write_replacing;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Packing fractions of `eos run` unless told otherwise: both branches and the loop between.
pub const DEFAULT_NUS: &str = "0.68,0.69,0.695,0.70,0.705,0.71,0.715,0.72,0.725,0.73,0.74";

#[derive(Args, Debug)]
pub struct EosRunArgs {
    /// Output folder (created if missing).
    pub dir: PathBuf,
    /// Disks (128^2 = 16384 fits this machine; 256^2 = 65536 is the cluster size).
    #[arg(long, default_value_t = 16384)]
    pub n: usize,
    /// Packing fractions, comma separated.
    #[arg(long, default_value = DEFAULT_NUS, value_delimiter = ',', value_parser = positive)]
    pub nu: Vec<f64>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// How each state starts: `melt` (a triangular crystal melted at --melt-nu and compressed to
    /// ν: the branch reached from the fluid) or `crystal` (the perfect triangular crystal at ν in
    /// its 1 : √3/2 box: the strain-free solid branch; use its own DIR, since the file names are
    /// by ν).
    #[arg(long, value_enum, default_value_t = StartArg::Melt)]
    pub start: StartArg,
    /// Where the triangular start is melted before the compression.
    #[arg(long, default_value_t = 0.55, value_parser = positive)]
    pub melt_nu: f64,
    /// Collisions per disk at --melt-nu.
    #[arg(long, default_value_t = 100.0, value_parser = positive)]
    pub melt_per_disk: f64,
    /// Collisions per disk at ν after compressing, before measuring (at N = 128² the states at
    /// ν = 0.71–0.73 were still ordering after 6000 + 15 000; with 50 000 + 25 000 every state
    /// of 0.68–0.73 passed the stationarity check but 0.725 (Z still falling): VALIDATION.md).
    #[arg(long, default_value_t = 50000.0, value_parser = positive)]
    pub equilibrate_per_disk: f64,
    /// Measurement blocks (at least 4: the stationarity check compares halves).
    #[arg(long, default_value_t = 10)]
    pub blocks: usize,
    /// Collisions per disk per block.
    #[arg(long, default_value_t = 2500.0, value_parser = positive)]
    pub block_per_disk: f64,
    /// States run at once.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Re-run states whose file exists.
    #[arg(long)]
    pub force: bool,
}

/// `--start` (the library's [`EosStart`]).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartArg {
    Melt,
    Crystal,
}

impl From<StartArg> for EosStart {
    fn from(s: StartArg) -> EosStart {
        match s {
            StartArg::Melt => EosStart::Melt,
            StartArg::Crystal => EosStart::Crystal,
        }
    }
}

pub fn run(args: EosRunArgs) -> Result<ExitCode> {
    if args.blocks < 4 {
        bail!("--blocks must be at least 4 (the stationarity check compares two halves)");
    }
    if args.jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    for sub in ["states", "configurations"] {
        std::fs::create_dir_all(args.dir.join(sub))
            .with_context(|| format!("cannot create {}", args.dir.join(sub).display()))?;
    }
    let todo: Vec<f64> = args
        .nu
        .iter()
        .copied()
        .filter(|&nu| {
            args.force || !state_file(&args.dir, "states", nu, args.start.into()).exists()
        })
        .collect();
    eprintln!(
        "eos: N = {}, {} start, {} states to run ({} already done)",
        args.n,
        EosStart::from(args.start).name(),
        todo.len(),
        args.nu.len() - todo.len()
    );
    let stop = crate::shared::stop_flag()?;
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs)
        .build()
        .context("cannot start the worker threads")?;
    pool.scope(|scope| {
        for _ in 0..args.jobs.min(todo.len()) {
            scope.spawn(|_| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&nu) = todo.get(i) else { break };
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let spec = EosSpec {
                    n: args.n,
                    nu,
                    seed: args.seed,
                    start: args.start.into(),
                    melt_nu: args.melt_nu,
                    melt_per_disk: args.melt_per_disk,
                    equilibrate_per_disk: args.equilibrate_per_disk,
                    blocks: args.blocks,
                    block_per_disk: args.block_per_disk,
                };
                let r = (|| -> Result<()> {
                    let (state, config) = run_eos_state(&spec, &mut StopOnFlag::new(&stop))
                        .with_context(|| format!("nu = {nu}"))?;
                    let write = |sub: &str, value: serde_json::Value| -> Result<()> {
                        write_replacing::<anyhow::Error>(
                            &state_file(&args.dir, sub, nu, args.start.into()),
                            args.force,
                            |out| Ok(serde_json::to_writer(out, &value)?),
                        )
                    };
                    write("configurations", serde_json::to_value(&config)?)?;
                    write("states", serde_json::to_value(&state)?)?;
                    eprintln!(
                        "nu = {nu:.4}: Z = {:.4} ± {:.4}, Psi6 = {:.3} ± {:.3}, stationary Z {:?} Psi6 {:?}, {:.0} s",
                        state.z,
                        state.z_stderr,
                        state.psi6,
                        state.psi6_stderr,
                        state.z_halves.as_ref().map(|h| h.stationary),
                        state.psi6_halves.as_ref().map(|h| h.stationary),
                        state.wall_seconds
                    );
                    Ok(())
                })();
                if let Err(e) = r {
                    failures.lock().expect("lock").push(format!("{e:#}"));
                }
            });
        }
    });
    let failures = failures.into_inner().expect("lock");
    if let Some(first) = failures.first() {
        bail!(
            "{} of {} states failed; first: {first}",
            failures.len(),
            todo.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct EosArgs {
    #[command(subcommand)]
    pub command: EosCommand,
}

#[derive(clap::Subcommand, Debug)]
pub enum EosCommand {
    /// Run the states (resumable: states already in DIR are skipped).
    Run(EosRunArgs),
    /// Z, the loop and its equal-area construction, the references, and the ordering of the
    /// final configurations (η₆ / ξ₆, local densities) of a folder made by `eos run`.
    Report(EosReportArgs),
    /// The final configuration of one state as a one-frame Rerun view (.rrd), coloured by ψ₆ or
    /// local packing; needs a build with `--features viz`.
    View(view::EosViewArgs),
}

pub fn dispatch(args: EosArgs) -> Result<ExitCode> {
    match args.command {
        EosCommand::Run(a) => run(a),
        EosCommand::Report(a) => report(a),
        EosCommand::View(a) => view::run(a),
    }
}

#[derive(Args, Debug)]
pub struct EosReportArgs {
    /// A folder made by `eos run`.
    pub dir: PathBuf,
    /// Fit the loop to the melted states with ν in this range (from,to). The default runs from
    /// the liquid to the hexatic–solid transition: past 0.72 the (poly)crystal's steeper branch
    /// is no part of a cubic (at N = 128², [0.69, 0.73] gave χ² = 57 for 5 dof, [0.69, 0.72]
    /// 1.6 for 3). The report gives the construction's dependence on the range beside it.
    #[arg(long, value_delimiter = ',', num_args = 1..=2, default_values_t = [0.69, 0.72], value_parser = positive)]
    pub loop_range: Vec<f64>,
    /// Bootstrap replicas of the equal-area construction.
    #[arg(long, default_value_t = 400)]
    pub replicas: usize,
    /// Write the figures (SVG and PNG) into this folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
    /// Replace existing figures.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not an eos state file", path.display()))
}

fn fit_text(f: &Option<helfand_analysis::ordering::DecayFits>, power: &str, exp: &str) -> String {
    use helfand_analysis::ordering::DecayModel;
    match f {
        None => "no fit (fewer than 3 positive envelope points)".into(),
        Some(f) => {
            let (p, e) = (&f.power_law, &f.exponential);
            let better = match f.better {
                DecayModel::PowerLaw => format!(
                    "power law: {power} = {:.3} ± {:.3}",
                    p.parameter, p.parameter_stderr
                ),
                DecayModel::Exponential => format!(
                    "exponential: {exp} = {:.2} ± {:.2} sigma",
                    e.parameter, e.parameter_stderr
                ),
            };
            format!(
                "{better} (rss power {:.3}, exponential {:.3})",
                p.rss, e.rss
            )
        }
    }
}

pub fn report(args: EosReportArgs) -> Result<ExitCode> {
    use helfand_analysis::eos::{analyse_loop, EosPoint};
    use helfand_study::eos::{ordering_of, reference_for, references, EosConfiguration, EosState};
    let dir = &args.dir;
    let mut states: Vec<EosState> = Vec::new();
    let listing = std::fs::read_dir(dir.join("states"))
        .with_context(|| format!("{} has no states/ folder (made by eos run)", dir.display()))?;
    for entry in listing {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "json") {
            states.push(read_json(&path)?);
        }
    }
    if states.is_empty() {
        bail!("{}: no state files yet", dir.join("states").display());
    }
    states.sort_by(|a, b| {
        a.nu.total_cmp(&b.nu)
            .then(a.start.name().cmp(b.start.name()))
    });
    let n = states[0].n;
    if states.iter().any(|s| s.n != n) {
        bail!("{}: states of different N in one folder", dir.display());
    }
    let refs = references();
    let [lo, hi] = args.loop_range[..] else {
        bail!(
            "--loop-range takes two packing fractions, from,to (e.g. 0.69,0.72), got {}",
            args.loop_range.len()
        );
    };
    if lo >= hi {
        // (NaN and non-positive values are refused by the parser)
        bail!("--loop-range {lo},{hi}: from must be below to");
    }
    // the loop is the branch reached from the fluid: crystal starts are the solid branch beside it
    let melted: Vec<&EosState> = states
        .iter()
        .filter(|s| s.start == EosStart::Melt)
        .collect();
    let points_in = |lo: f64, hi: f64| -> Vec<EosPoint> {
        melted
            .iter()
            .filter(|s| s.nu >= lo - 1e-12 && s.nu <= hi + 1e-12)
            .map(|s| EosPoint {
                nu: s.nu,
                pressure: s.pressure,
                pressure_stderr: s.pressure_stderr,
            })
            .collect()
    };
    let points = points_in(lo, hi);
    let loop_analysis = analyse_loop(&points, args.replicas, 21);
    // the same construction on a reference of this N in this box (Li et al.'s N = 128² MPMC in
    // 1 : √3/2), the fair comparison for a finite-N loop; Engel et al.'s 9.185 is N = 1024²
    let same_n: Vec<EosPoint> = refs
        .iter()
        .filter(|r| r.n == n && r.in_crystal_box() && r.nu >= lo - 1e-12 && r.nu <= hi + 1e-12)
        .map(|r| EosPoint {
            nu: r.nu,
            pressure: r.pressure,
            pressure_stderr: r.stderr,
        })
        .collect();
    let same_n_source = refs
        .iter()
        .find(|r| r.n == n && r.in_crystal_box())
        .map(|r| format!("{} {} N={} ({})", r.source, r.method, r.n, r.aspect));
    let same_n_loop = (same_n.len() >= 5).then(|| analyse_loop(&same_n, args.replicas, 21));
    let melted_nus: Vec<f64> = melted.iter().map(|s| s.nu).collect();
    let range_dependence = loop_range_dependence(&melted_nus, lo, hi, |a, b| {
        let p = points_in(a, b);
        (p.len(), analyse_loop(&p, args.replicas, 21))
    });
    let mut orderings = Vec::new();
    for s in &states {
        let path = state_file(dir, "configurations", s.nu, s.start);
        if path.exists() {
            let c: EosConfiguration = read_json(&path)?;
            orderings.push(ordering_of(&c, s.start).with_context(|| {
                format!("ordering at nu = {} ({} start)", s.nu, s.start.name())
            })?);
        }
    }
    if let Some(fig) = &args.figures {
        std::fs::create_dir_all(fig).with_context(|| format!("cannot create {}", fig.display()))?;
        write_eos_figures(
            fig,
            &states,
            &refs,
            loop_analysis.as_ref().ok(),
            [lo, hi],
            &orderings,
            args.force,
        )?;
    }
    let rows: Vec<serde_json::Value> = states
        .iter()
        .map(|s| {
            let r = reference_for(&refs, n, s.nu);
            serde_json::json!({
                "nu": s.nu, "start": s.start.name(), "z": s.z, "z_stderr": s.z_stderr,
                "pressure": s.pressure, "pressure_stderr": s.pressure_stderr,
                "psi6": s.psi6, "psi6_stderr": s.psi6_stderr,
                "z_stationary": s.z_halves.as_ref().map(|h| h.stationary),
                "z_halves": s.z_halves, "psi6_halves": s.psi6_halves,
                "anisotropy": s.anisotropy, "anisotropy_stderr": s.anisotropy_stderr,
                "per_disk": s.melt_per_disk + s.compression_per_disk + s.equilibrate_per_disk + s.block_per_disk * s.blocks.len() as f64,
                "reference": r,
                "relative_to_reference": r.map(|r| s.pressure / r.pressure - 1.0),
            })
        })
        .collect();
    if args.json {
        let value = serde_json::json!({
            "n": n,
            "states": rows,
            "loop": loop_analysis.as_ref().ok(),
            "loop_error": loop_analysis.as_ref().err().map(|e| e.to_string()),
            "loop_range": [lo, hi],
            "loop_range_dependence": range_dependence.iter().map(|(range, states, a)| serde_json::json!({
                "range": range,
                "states": states,
                "pressure": a.as_ref().ok().and_then(|a| a.central.as_ref()).map(|e| e.pressure),
                "pressure_stderr": a.as_ref().ok().and_then(|a| a.pressure_stderr),
                "chi2": a.as_ref().ok().map(|a| a.chi2),
                "dof": a.as_ref().ok().map(|a| a.dof),
                "replicas_with_loop": a.as_ref().ok().map(|a| a.replicas_with_loop),
                "error": a.as_ref().err().map(|e| e.to_string()),
            })).collect::<Vec<_>>(),
            "engel2013_coexistence_pressure": 9.185,
            "same_n_reference": same_n_source,
            "same_n_reference_loop": same_n_loop.as_ref().and_then(|a| a.as_ref().ok()),
            "ordering": orderings,
        });
        println!("{value}");
        return Ok(ExitCode::SUCCESS);
    }
    let starts: std::collections::BTreeSet<&str> = states.iter().map(|s| s.start.name()).collect();
    println!(
        "helfand eos report: {}, N = {n}, {} states, start: {}",
        dir.display(),
        states.len(),
        starts.into_iter().collect::<Vec<_>>().join(" and ")
    );
    println!(
        "{:>7} {:>7} {:>9} {:>7} {:>9} {:>7} {:>6} {:>6} {:>8} {:>10} {:>8}  reference",
        "nu", "start", "Z", "+-", "betaP", "+-", "Psi6", "stat", "aniso", "ref betaP", "rel"
    );
    for (s, row) in states.iter().zip(&rows) {
        let r = reference_for(&refs, n, s.nu);
        println!(
            "{:>7.4} {:>7} {:>9.4} {:>7.4} {:>9.4} {:>7.4} {:>6.3} {:>6} {:>8.4} {:>10} {:>8}  {}",
            s.nu,
            s.start.name(),
            s.z,
            s.z_stderr,
            s.pressure,
            s.pressure_stderr,
            s.psi6,
            match (&s.z_halves, &s.psi6_halves) {
                (Some(z), Some(p)) => format!(
                    "{}{}",
                    if z.stationary { "Z" } else { "z!" },
                    if p.stationary { "P" } else { "p!" }
                ),
                _ => "-".into(),
            },
            s.anisotropy,
            r.map_or("-".into(), |r| format!("{:.4}", r.pressure)),
            row["relative_to_reference"]
                .as_f64()
                .map_or("-".into(), |x| format!("{:+.2}%", 100.0 * x)),
            r.map_or(String::new(), |r| if r.n == 0 {
                // a fitted formula (the solid branch's ahy1968), not a system of one size
                format!("{} {} (fit, ± {:.4})", r.source, r.method, r.stderr)
            } else {
                format!("{} {} N={}", r.source, r.method, r.n)
            }),
        );
    }
    println!("(stat: Z/P = first and second half of the blocks agree within 3 sigma in Z / Psi6; z!/p! = they do not; start: melt = melted and compressed, crystal = the perfect crystal at nu; the loop is fitted to the melt states only)");
    match &loop_analysis {
        Err(e) => println!("loop: not analysed: {e}"),
        Ok(a) => match &a.central {
            None => println!(
                "loop: the cubic fit of betaP(v) over nu in [{lo}, {hi}] ({} states, chi2 = {:.1} for {} dof) has no loop; {} of {} bootstrap replicas have one",
                points.len(), a.chi2, a.dof, a.replicas_with_loop, a.replicas
            ),
            Some(e) => {
                let se = |x: Option<f64>| x.map_or("n/a".into(), |x| format!("{x:.4}"));
                println!(
                    "loop (cubic in v over nu in [{lo}, {hi}], {} states, chi2 = {:.1} for {} dof): max at nu = {:.4} (betaP {:.4}), min at nu = {:.4} (betaP {:.4})",
                    points.len(), a.chi2, a.dof, e.loop_max[0], e.loop_max[1], e.loop_min[0], e.loop_min[1]
                );
                println!(
                    "equal area: betaP* = {:.4} ± {} (Engel et al. 2013, N = 1024²: 9.185), nu_liquid = {:.4} ± {}, nu_hexatic = {:.4} ± {} ({} of {} replicas with a loop, seed {})",
                    e.pressure, se(a.pressure_stderr), e.nu_liquid, se(a.nu_liquid_stderr), e.nu_hexatic, se(a.nu_hexatic_stderr),
                    a.replicas_with_loop, a.replicas, a.seed
                );
            }
        },
    }
    if let (Some(source), Some(a)) = (&same_n_source, &same_n_loop) {
        let what = match a {
            Ok(a) => match (&a.central, a.pressure_stderr) {
                (Some(e), se) => format!(
                    "betaP* = {:.4} ± {} (chi2 = {:.1} for {} dof)",
                    e.pressure,
                    se.map_or("n/a".into(), |x| format!("{x:.4}")),
                    a.chi2,
                    a.dof
                ),
                (None, _) => format!(
                    "no loop within its points (chi2 = {:.1} for {} dof; {} of {} replicas with one)",
                    a.chi2, a.dof, a.replicas_with_loop, a.replicas
                ),
            },
            Err(e) => format!("not analysed: {e}"),
        };
        println!(
            "  the same construction on {source} ({} points in the range): {what}",
            same_n.len()
        );
    }
    for (range, count, a) in &range_dependence {
        let what = match a {
            Err(e) => format!("not analysed: {e}"),
            Ok(a) => match (&a.central, a.pressure_stderr) {
                (Some(e), Some(se)) => format!(
                    "betaP* = {:.4} ± {se:.4} (chi2 = {:.1} for {} dof)",
                    e.pressure, a.chi2, a.dof
                ),
                (Some(e), None) => format!(
                    "betaP* = {:.4}, no error (chi2 = {:.1} for {} dof)",
                    e.pressure, a.chi2, a.dof
                ),
                (None, _) => format!(
                    "no loop (chi2 = {:.1} for {} dof; {} of {} replicas with one)",
                    a.chi2, a.dof, a.replicas_with_loop, a.replicas
                ),
            },
        };
        println!(
            "  loop range [{:.4}, {:.4}] ({count} states): {what}",
            range[0], range[1]
        );
    }
    for o in &orderings {
        println!(
            "nu = {:.4} ({} start): Psi6 = {:.3}, local packing (Voronoi) std {:.4}",
            o.nu,
            o.start.name(),
            o.psi6,
            o.voronoi_packing_std
        );
        println!(
            "  g6 envelope: {}",
            fit_text(&o.orientational, "eta6", "xi6")
        );
        println!("  g(r) peaks:  {}", fit_text(&o.positional, "eta", "xi"));
        let sb: Vec<String> = o
            .sub_boxes
            .iter()
            .map(|d| format!("m = {}: {:.4} ± {:.4}", d.divisions, d.mean, d.std))
            .collect();
        println!("  sub-box packing: {}", sb.join(", "));
    }
    Ok(ExitCode::SUCCESS)
}

/// The equal-area construction's dependence on the fit range, which the user may not have
/// chosen: the range without its first melted state, without its last, and extended to the next
/// melted state above it (where one exists), each analysed by `analyse`.
#[allow(clippy::type_complexity)]
fn loop_range_dependence<A>(
    melted_nus: &[f64],
    lo: f64,
    hi: f64,
    analyse: impl Fn(f64, f64) -> (usize, A),
) -> Vec<([f64; 2], usize, A)> {
    let inside: Vec<f64> = melted_nus
        .iter()
        .copied()
        .filter(|&nu| nu >= lo - 1e-12 && nu <= hi + 1e-12)
        .collect();
    let mut ranges = Vec::new();
    if inside.len() >= 2 {
        ranges.push([inside[1], hi]);
        ranges.push([lo, inside[inside.len() - 2]]);
    }
    if let Some(next) = melted_nus.iter().copied().find(|&nu| nu > hi + 1e-12) {
        ranges.push([lo, next]);
    }
    ranges
        .into_iter()
        .map(|r| {
            let (count, a) = analyse(r[0], r[1]);
            (r, count, a)
        })
        .collect()
}

/// The report's figures ([`helfand_study::reproduction::figures::eos`]) as SVG and PNG in `dir`.
fn write_eos_figures(
    dir: &Path,
    states: &[helfand_study::eos::EosState],
    refs: &[helfand_study::eos::Reference],
    loop_analysis: Option<&helfand_analysis::eos::LoopAnalysis>,
    loop_range: [f64; 2],
    orderings: &[helfand_study::eos::Ordering],
    force: bool,
) -> Result<()> {
    use helfand_study::reproduction::figures::eos::eos_charts;
    use helfand_study::reproduction::figures::{render_png, render_svg};
    // one N per folder (the report checks it)
    let n = states.first().map_or(0, |s| s.n);
    for chart in eos_charts(n, states, refs, loop_analysis, loop_range, orderings) {
        let svg = render_svg(&chart)?;
        write_replacing::<anyhow::Error>(
            &dir.join(format!("{}.svg", chart.file_stem)),
            force,
            |w| {
                use std::io::Write;
                Ok(w.write_all(svg.as_bytes())?)
            },
        )?;
        let png = render_png(&chart)?;
        write_replacing::<anyhow::Error>(
            &dir.join(format!("{}.png", chart.file_stem)),
            force,
            |w| {
                use std::io::Write;
                Ok(w.write_all(&png)?)
            },
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::loop_range_dependence;

    #[test]
    fn the_range_dependence_drops_each_end_and_extends_to_the_next_state() {
        let nus = [0.68, 0.69, 0.70, 0.71, 0.72, 0.73];
        let got = loop_range_dependence(&nus, 0.69, 0.72, |a, b| {
            (
                nus.iter()
                    .filter(|&&x| x >= a - 1e-12 && x <= b + 1e-12)
                    .count(),
                (),
            )
        });
        let ranges: Vec<([f64; 2], usize)> = got.iter().map(|(r, k, _)| (*r, *k)).collect();
        assert_eq!(
            ranges,
            vec![([0.70, 0.72], 3), ([0.69, 0.71], 3), ([0.69, 0.73], 5)]
        );
        // nothing above the range: no extension; one state inside: nothing to drop
        assert_eq!(
            loop_range_dependence(&nus, 0.69, 0.73, |_, _| (0, ())).len(),
            2
        );
        assert!(loop_range_dependence(&nus, 0.725, 0.735, |_, _| (0, ())).is_empty());
    }
}
