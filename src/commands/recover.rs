//! `helfand recover BROKEN OUT`: a valid recording holding every complete event of a broken one.

use anyhow::Result;
use clap::Args;
use helfand_record::recover_with;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct RecoverArgs {
    /// The truncated or damaged recording.
    pub broken: PathBuf,
    /// Where to write the recovered recording (a new file unless --force; never the input).
    pub out: PathBuf,
    /// Replace an existing OUT.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: RecoverArgs) -> Result<ExitCode> {
    crate::output::check_output(
        &args.out,
        "OUT",
        std::slice::from_ref(&args.broken),
        args.force,
    )?;
    let r = recover_with(&args.broken, &args.out, args.force)
        .map_err(|e| crate::output::exists_hint(e.into()))?;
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
