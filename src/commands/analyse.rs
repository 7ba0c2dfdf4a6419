//! `helfand analyse`: transport coefficients from one or more recordings.

use crate::args::positive;
use anyhow::{bail, Context, Result};
use clap::Args;
use helfand_analysis::{
    combine, write_curves_csv, Analysis, AnalysisOptions, Interval, KineticMode, Replay,
};
use helfand_engine::theory::LudingParams;
use helfand_engine::Snapshot;
use helfand_record::{CollisionStream, Recording, RunDescription};
use std::hash::{Hash, Hasher};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct AnalyseArgs {
    /// Recordings (.mcap) or folders of them; several recordings are independent trajectories
    /// (one named twice, or two of the same seed and system, are refused).
    #[arg(required = true, value_name = "RECORDING")]
    pub inputs: Vec<PathBuf>,
    // help text from `dt_help`: it shows the library's default Δt
    #[arg(long = "dt", value_name = "DT", help = dt_help(), value_parser = positive, allow_negative_numbers = true, conflicts_with = "dt_abs")]
    pub dt_te: Option<f64>,
    /// Grid interval Δt in absolute reduced time units instead.
    #[arg(long, value_parser = positive, allow_negative_numbers = true)]
    pub dt_abs: Option<f64>,
    /// Kinetic increments: exact (event-resolved time integral) or sampled (paper Eq. 11).
    #[arg(long, default_value_t = AnalysisOptions::default().mode)]
    pub mode: KineticMode,
    /// Also report eta, zeta and lambda for each of these Δt (in t_E, comma-separated), both
    /// modes. D and Z do not depend on Δt or the mode (D: exact positions on their own grid; Z:
    /// the virial), so they are the headline values only.
    #[arg(long = "dt-scan", value_name = "DT_SCAN", value_delimiter = ',', value_parser = positive, allow_negative_numbers = true)]
    pub dt_scan_te: Vec<f64>,
    /// Fit window A:B of the slope fits, in t_E, taken as given (status fixed_window; the
    /// convergence rule's choice is printed beside it) [default: the convergence rule: the
    /// plateau of each coefficient's local slope, or no value where there is none].
    #[arg(long = "fit-window", value_parser = parse_window, value_name = "A:B")]
    pub fit_window_te: Option<[f64; 2]>,
    /// D's fit window A:B in t_E, overriding --fit-window for D only [default: the convergence rule].
    #[arg(long = "fit-window-diffusion", value_parser = parse_window, value_name = "A:B")]
    pub diffusion_fit_window_te: Option<[f64; 2]>,
    /// Longest lag of the Helfand moments, in t_E (every correlator reaches at least 24 box
    /// relaxation times, the convergence rule's box cut-off windows, and a given --fit-window).
    #[arg(long = "max-lag", value_name = "MAX_LAG", default_value_t = AnalysisOptions::default().max_lag_te, value_parser = positive, allow_negative_numbers = true)]
    pub max_lag_te: f64,
    /// Also compute the Green–Kubo cross-check from the same recording: flux and velocity
    /// autocorrelations (fluxes binned on 0.5 t_E, velocities on 1 t_E, lags to
    /// --green-kubo-max-lag), their running integrals against the Helfand values over the same
    /// windows, and the VACF's t⁻¹ tail against mode coupling (curves in --curves).
    #[arg(long)]
    pub green_kubo: bool,
    /// Longest lag of the Green–Kubo correlations, in t_E (the cost grows in proportion).
    #[arg(long, value_name = "T_E", default_value_t = helfand_analysis::GreenKuboOptions::default().max_lag_te, value_parser = positive, allow_negative_numbers = true, requires = "green_kubo")]
    pub green_kubo_max_lag: f64,
    /// ν_c of Luding's g₂ᴸ for the second set of Enskog ratios.
    #[arg(long, default_value_t = LudingParams::default().nu_c, value_parser = positive, allow_negative_numbers = true)]
    pub nu_c: f64,
    /// m₀ of Luding's g₂ᴸ.
    #[arg(long, default_value_t = LudingParams::default().m0, value_parser = positive, allow_negative_numbers = true)]
    pub m0: f64,
    /// Write ⟨ΔG²⟩(lag) of every coefficient and part to this CSV file (a new file unless
    /// --force; never one of the recordings).
    #[arg(long, value_name = "FILE.csv")]
    pub curves: Option<PathBuf>,
    /// Replace an existing --curves file.
    #[arg(long, requires = "curves")]
    pub force: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn parse_window(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("'{s}' is not of the form A:B"))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("'{a}' is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("'{b}' is not a number"))?;
    if !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a) {
        return Err(format!("need 0 <= A < B, got {s}"));
    }
    Ok([a, b])
}

/// `--dt`'s help, with the library's default Δt (the one place it is written).
fn dt_help() -> String {
    let default = match AnalysisOptions::default().dt {
        Interval::EnskogTimes(x) => format!("{x}"),
        Interval::Absolute(x) => format!("{x} absolute"),
    };
    format!(
        "Grid interval Δt of the Helfand moments, in Enskog mean free times t_E [default: {default}]"
    )
}

impl AnalyseArgs {
    fn options(&self) -> AnalysisOptions {
        let defaults = AnalysisOptions::default();
        let dt = match (self.dt_abs, self.dt_te) {
            (Some(x), _) => Interval::Absolute(x),
            (None, Some(x)) => Interval::EnskogTimes(x),
            (None, None) => defaults.dt,
        };
        AnalysisOptions {
            dt,
            mode: self.mode,
            dt_scan: self
                .dt_scan_te
                .iter()
                .map(|&x| Interval::EnskogTimes(x))
                .collect(),
            fit_window_te: self.fit_window_te,
            diffusion_fit_window_te: self.diffusion_fit_window_te,
            max_lag_te: self.max_lag_te,
            luding: LudingParams {
                nu_c: self.nu_c,
                m0: self.m0,
            },
            green_kubo: self.green_kubo.then(|| helfand_analysis::GreenKuboOptions {
                max_lag_te: self.green_kubo_max_lag,
                ..Default::default()
            }),
            ..defaults
        }
    }
}

/// The recordings named: files as given, folders by their `*.mcap` files in name order.
fn recordings(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        let input = &crate::shared::find_recording(input);
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .with_context(|| format!("cannot read folder {}", input.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "mcap") && p.is_file())
                .collect();
            if found.is_empty() {
                bail!("folder {} holds no .mcap recordings", input.display());
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

/// What makes two recordings one trajectory: the same start (seed and system). The measurement
/// phase's length, the equilibration and the sampling are left out on purpose: two runs from the
/// same start share their trajectory (or a long stretch of it) whatever those are, so their
/// analyses are not independent and the error over them would be too small (± 0 for copies).
fn same_start(a: &RunDescription, b: &RunDescription) -> bool {
    a.seed == b.seed
        && a.n == b.n
        && a.nu.to_bits() == b.nu.to_bits()
        && a.lattice == b.lattice
        && a.cells == b.cells
        && a.rng == b.rng
        && a.box_size.map(f64::to_bits) == b.box_size.map(f64::to_bits)
}

/// A fingerprint of a snapshot's configuration (time, positions, images, velocities, bit for
/// bit): equal fingerprints are the same state, whatever the run descriptions say.
fn snapshot_fingerprint(s: &Snapshot) -> u64 {
    // SipHash with fixed keys: deterministic, and a chance collision is out of reach
    let mut h = std::hash::DefaultHasher::new();
    s.time.to_bits().hash(&mut h);
    s.collisions.hash(&mut h);
    for ((p, im), v) in s.positions.iter().zip(&s.images).zip(&s.velocities) {
        p.map(f64::to_bits).hash(&mut h);
        im.hash(&mut h);
        v.map(f64::to_bits).hash(&mut h);
    }
    h.finish()
}

/// Refuses an input named twice (under any spelling) and two recordings of the same run (see
/// [`same_start`]), naming both files: they are not independent trajectories.
fn refuse_duplicates(files: &[PathBuf], recordings: &[Recording]) -> Result<()> {
    for (i, f) in files.iter().enumerate() {
        // by device and inode: a hard link or a bind mount of a file is that file
        if let Some(j) = files[..i]
            .iter()
            .position(|d| helfand_record::same_file(d, f))
        {
            bail!(
                "{} and {} are the same file: one trajectory cannot count twice",
                files[j].display(),
                f.display()
            );
        }
        let d = recordings[i].description();
        if let Some(j) = recordings[..i]
            .iter()
            .position(|r| same_start(r.description(), d))
        {
            bail!(
                "{} and {} are recordings of the same run (seed {}, N = {}, nu = {}, {} start): \
                 one trajectory, not two independent ones; analyse recordings of different seeds",
                files[j].display(),
                f.display(),
                d.seed,
                d.n,
                d.nu,
                d.lattice
            );
        }
    }
    Ok(())
}

/// Replays one recording's measurement stream (from its measurement-start snapshot) to its end.
/// Errors of the analysis name `path`; those of reading it do already.
fn replay_stream(
    stream: CollisionStream,
    options: &AnalysisOptions,
    path: &std::path::Path,
    progress: &mut crate::progress::CountProgress,
) -> Result<Analysis> {
    let name = || path.display().to_string();
    let mut replay = Replay::new(stream.snapshot(), options).with_context(name)?;
    let end_time = stream.end_time();
    for c in stream.collisions() {
        replay.push(&c?).with_context(name)?;
        progress.tick();
    }
    let end = end_time.unwrap_or(replay.time()).max(replay.time());
    replay.finish(end).with_context(name)
}

pub fn run(args: AnalyseArgs) -> Result<ExitCode> {
    let options = args.options();
    let files = recordings(&args.inputs)?;
    // before the analysis, which may take long: the output must be writable
    if let Some(path) = &args.curves {
        let mut inputs = files.clone();
        inputs.extend(args.inputs.iter().cloned());
        crate::output::check_output(path, "--curves", &inputs, args.force)?;
    }
    // every recording is opened (its summary read) before any is replayed, so that a
    // duplicate is refused at once
    // (a RecordError names its file already: no context, or the path would print twice)
    let opened = files
        .iter()
        .map(Recording::open)
        .collect::<Result<Vec<_>, _>>()?;
    refuse_duplicates(&files, &opened)?;
    let mut analyses = Vec::with_capacity(files.len());
    // every event of every file (the measurement phase is most of them)
    let mut progress = crate::progress::CountProgress::new(opened.iter().map(|r| r.events()).sum());
    // start-snapshot fingerprints of the recordings replayed so far: identical content under a
    // different run description is still one trajectory
    let mut fingerprints: Vec<u64> = Vec::with_capacity(files.len());
    for (f, r) in files.iter().zip(&opened) {
        let stream = r.measurement_stream()?;
        let fingerprint = snapshot_fingerprint(stream.snapshot());
        if let Some(j) = fingerprints.iter().position(|&x| x == fingerprint) {
            bail!(
                "{} and {} start their measurement from the same state (identical snapshots): \
                 one trajectory, not two independent ones",
                files[j].display(),
                f.display()
            );
        }
        fingerprints.push(fingerprint);
        let a = replay_stream(stream, &options, f, &mut progress)?;
        analyses.push(a);
    }
    progress.finish();
    let mut result = combine(&analyses)?;
    if let Some(path) = &args.curves {
        crate::output::write_replacing(path, args.force, |out| {
            Ok(write_curves_csv(&result, out)?)
        })?;
    }
    result.curves.clear();
    if args.json {
        let mut value = serde_json::to_value(&result)?;
        value["recordings"] = serde_json::json!(files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>());
        println!("{value}");
        // the JSON carries the windows and notes; a person piping it still hears about them
        for note in result.diffusion_window_notes().iter().chain(&result.notes) {
            eprintln!("helfand analyse: {note}");
        }
    } else {
        print_table(&result, &files);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(a: &Analysis, files: &[PathBuf]) {
    println!(
        "helfand analyse: {} recording(s), {} collisions, k_BT = {:.6}",
        files.len(),
        a.collisions,
        a.temperature
    );
    print!("{}", a.table());
}
