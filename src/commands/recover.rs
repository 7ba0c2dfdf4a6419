//! `helfand recover BROKEN OUT`: a valid recording holding every complete event of a broken one.

use anyhow::Result;
use clap::Args;
use helfand_record::recover;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct RecoverArgs {
    /// The truncated or damaged recording.
    pub broken: PathBuf,
    /// Where to write the recovered recording.
    pub out: PathBuf,
}

pub fn run(args: RecoverArgs) -> Result<ExitCode> {
    let r = recover(&args.broken, &args.out)?;
    println!(
        "recovered {} collisions and {} snapshots into {} ({} bytes)",
        r.stats.end.events,
        r.stats.end.snapshots,
        r.stats.path.display(),
        r.stats.bytes
    );
    match r.input_problem {
        Some(p) => println!("input stopped at: {p}"),
        None => println!("the input was read to its end"),
    }
    Ok(ExitCode::SUCCESS)
}
