//! `helfand fit DIR`: every fit of a sweep directory's summary (Eq. 32 cubics, Eq. 33, the
//! Fig. 8 exponential, D(N) at ν = 0.5), each with ± SE, χ²/dof, its range and notes.

use anyhow::Result;
use clap::Args;
use helfand_study::reproduction::{self, report};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The sweep directory (holding summary.json).
    pub dir: PathBuf,
    /// Print the fits and the comparisons with the paper as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: FitArgs) -> Result<ExitCode> {
    let summary = reproduction::load(&args.dir)?;
    let fits = reproduction::fit_sweep(&summary);
    if args.json {
        let verdicts = report::verdicts(&args.dir, &summary, &fits);
        let out = serde_json::json!({ "fits": fits, "paper": verdicts });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!("{}", report::fits_text(&fits));
    }
    Ok(ExitCode::SUCCESS)
}
