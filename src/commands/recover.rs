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
    // with --force the rename onto a folder would fail only after the whole copy
    if args.out.is_dir() {
        anyhow::bail!(
            "OUT {} is a folder; recover writes one FILE.mcap (e.g. {})",
            args.out.display(),
            args.out.join("recovered.mcap").display()
        );
    }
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
    use helfand_record::DescriptionSource;
    match r.description_source {
        DescriptionSource::Both => {}
        DescriptionSource::Message => println!(
            "the 'helfand.run' metadata was damaged, missing or different: used the run message in chunk 1 (CRC-checked)"
        ),
        DescriptionSource::Metadata => println!(
            "chunk 1 was damaged: used the run description of the 'helfand.run' metadata (not CRC-checked)"
        ),
    }
    for d in &r.damaged {
        println!(
            "damaged: bytes {}..{} of the input ({})",
            d.start_byte, d.end_byte, d.reason
        );
    }
    for gap in &r.stats.end.gaps {
        println!("gap: {}", gap.describe());
    }
    if r.unreplayable_events > 0 {
        println!(
            "no snapshot follows the last damage: {} intact collision events after it cannot be replayed from a known state and are left out",
            r.unreplayable_events
        );
    }
    for note in &r.notes {
        println!("note: {note}");
    }
    if r.input_problem.is_none() {
        println!("the input was read to its end");
    }
    Ok(ExitCode::SUCCESS)
}
