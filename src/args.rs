//! Argument parsing helpers: value checks with messages naming the argument, and one-line errors.

use clap::error::ErrorKind;
use std::process::ExitCode;

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if !x.is_finite() || x <= 0.0 {
        return Err(format!("must be a finite number > 0, got {s}"));
    }
    Ok(x)
}

/// A finite number ≥ 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if !x.is_finite() || x < 0.0 {
        return Err(format!("must be a finite number >= 0, got {s}"));
    }
    Ok(x)
}

/// Crystal cells `NX:NY` (columns:rows, both whole numbers ≥ 1); whether they fit N is the
/// engine's check.
pub fn cells(s: &str) -> Result<[usize; 2], String> {
    let parse = |part: &str| part.trim().parse::<usize>().ok().filter(|&k| k >= 1);
    match s.split_once(':') {
        Some((nx, ny)) => match (parse(nx), parse(ny)) {
            (Some(nx), Some(ny)) => Ok([nx, ny]),
            _ => Err(format!("'{s}' is not NX:NY with whole numbers >= 1")),
        },
        None => Err(format!("'{s}' is not NX:NY (columns:rows, e.g. 64:64)")),
    }
}

/// A chunk size in bytes, at least [`helfand_record::MIN_CHUNK_SIZE`] (refused, not raised, when
/// smaller: the file would not have the layout asked for).
pub fn chunk_size(s: &str) -> Result<u64, String> {
    let (min, max) = (
        helfand_record::MIN_CHUNK_SIZE,
        helfand_record::MAX_CHUNK_SIZE,
    );
    let bytes: u64 = s
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number of bytes from {min} to {max} (1 GiB)"))?;
    if bytes < min {
        return Err(format!("must be at least {min} bytes, got {bytes}"));
    }
    // a chunk is held in memory whole: a larger one aborts on allocation (and no reader would
    // read it back)
    if bytes > max {
        return Err(format!("must be at most {max} bytes (1 GiB), got {bytes}"));
    }
    Ok(bytes)
}

/// Prints help and version as clap does; prints any real error as one line and exits with 2.
pub fn report_clap_error(e: clap::Error) -> ExitCode {
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        _ => {
            eprintln!("{}", clap_one_line(&e.render().to_string()));
            ExitCode::from(2)
        }
    }
}

/// Clap's multi-line error as one line: the message and any indented details (such as the
/// missing arguments), without the usage and help hints.
pub fn clap_one_line(rendered: &str) -> String {
    rendered
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:"))
        .filter(|l| {
            !l.is_empty() && !l.starts_with("For more information") && !l.starts_with("tip:")
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The command-line flag of a [`helfand_engine::SystemConfig`] field named in an engine error.
fn flag_of_field(field: &str) -> &str {
    match field {
        "n" => "--n",
        "nu" => "--nu",
        "cells" => "--cells",
        other => other,
    }
}

/// A library error for the command line: an invalid configuration names the flag to change.
pub fn cli_error(e: impl Into<helfand_study::RunError>) -> anyhow::Error {
    use helfand_engine::EngineError;
    match e.into() {
        helfand_study::RunError::Engine(EngineError::InvalidConfig { field, reason }) => {
            // the engine's hint at its `cells` field, in the option's words
            let reason = reason.replace("(cells NX:NY", "(--cells NX:NY");
            anyhow::anyhow!("invalid {}: {reason}", flag_of_field(field))
        }
        helfand_study::RunError::Record(e @ helfand_record::RecordError::Exists { .. }) => {
            crate::output::exists_hint(e.into())
        }
        other => other.into(),
    }
}

/// The memory check's refusal with what to do about it on the command line.
pub fn memory_hint(e: helfand_study::MemoryError) -> anyhow::Error {
    anyhow::anyhow!("{e}; use fewer disks or trajectories at once, or --allow-large to run anyway")
}

/// A sweep library error for the command line: the flags that fix it.
pub fn sweep_error(e: helfand_study::sweep::SweepError) -> anyhow::Error {
    use helfand_engine::EngineError;
    use helfand_study::sweep::SweepError;
    match e {
        SweepError::BadInterval { .. } => {
            anyhow::anyhow!("--dt and --dt-scan must be finite numbers > 0")
        }
        SweepError::FineInterval {
            option,
            dt_te,
            min_te,
        } => anyhow::anyhow!(
            "--{} {dt_te:e} (t_E) is finer than {min_te:e} t_E, the finest grid the analysis accepts (a disk collides about once per t_E); choose a larger one",
            if option == "dt" { "dt" } else { "dt-scan" }
        ),
        SweepError::EmptyGrid => anyhow::anyhow!("the grid is empty: give --n and --nu"),
        SweepError::NoTrajectories => anyhow::anyhow!("--trajectories must be at least 1"),
        SweepError::SeedOverflow { .. } => anyhow::anyhow!("--seed + --trajectories overflows"),
        SweepError::Unbuildable {
            n,
            nu,
            lattice,
            source: EngineError::InvalidConfig { reason, .. },
        } => anyhow::anyhow!(
            "N = {n}, nu = {nu} ({lattice} start): {}",
            // the engine's hint at its `cells` field: in a sweep only `simulate` can fix cells
            reason.replace("(cells NX:NY", "(in `simulate`, --cells NX:NY")
        ),
        SweepError::Unbuildable { n, nu, source, .. } => {
            anyhow::anyhow!("N = {n}, nu = {nu}: {source}")
        }
        e @ SweepError::Analysis { .. } => anyhow::anyhow!(
            "{} (in a sweep: a longer run, --collisions-per-disk or --time, or auto)",
            one_line_error(&e)
        ),
        other => other.into(),
    }
}

/// A std error and its sources on one line, as [`one_line`] does for anyhow's.
fn one_line_error(e: &(dyn std::error::Error + 'static)) -> String {
    let mut parts = vec![e.to_string()];
    let mut cause = e.source();
    while let Some(c) = cause {
        let s = c.to_string();
        if !parts.iter().any(|p| p.contains(&s)) {
            parts.push(s);
        }
        cause = c.source();
    }
    parts.join(": ")
}

/// An error and its causes on one line, with the flag that helps where a library error has one:
/// an output that exists is replaced with `--force`.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if !parts.iter().any(|p| p.contains(&s)) {
            parts.push(s);
        }
    }
    use helfand_study::files::OutputFileError;
    use helfand_study::reproduction::ReproductionError;
    use helfand_study::sweep::SweepError;
    // the library errors that wrap it transparently
    let exists = e.chain().any(|c| {
        matches!(
            c.downcast_ref::<OutputFileError>(),
            Some(OutputFileError::Exists { .. })
        ) || matches!(
            c.downcast_ref::<ReproductionError>(),
            Some(ReproductionError::Output(OutputFileError::Exists { .. }))
        ) || matches!(
            c.downcast_ref::<SweepError>(),
            Some(SweepError::Output(OutputFileError::Exists { .. }))
        )
    });
    let mut line = parts.join(": ").replace('\n', " ");
    if exists {
        line = line.replace(" (not overwritten)", "; pass --force to overwrite it");
    }
    line
}
