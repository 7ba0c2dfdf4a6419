//! `helfand plot DIR`: the analogues of the paper's figures from a sweep directory.

use anyhow::Result;
use clap::{Args, ValueEnum};
use helfand_study::reproduction::{self, FigureFormat};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FormatArg {
    Svg,
    Png,
    Both,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// The sweep directory (holding summary.json and states/).
    pub dir: PathBuf,
    /// Folder for the figures (created if missing) [default: DIR/figures].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which files to write per figure.
    #[arg(long, value_enum, default_value = "both")]
    pub format: FormatArg,
    /// Replace existing figure files.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: PlotArgs) -> Result<ExitCode> {
    let summary = reproduction::load(&args.dir)?;
    let fits = reproduction::fit_sweep(&summary);
    let out = args.out.unwrap_or_else(|| args.dir.join("figures"));
    let format = match args.format {
        FormatArg::Svg => FigureFormat::Svg,
        FormatArg::Png => FigureFormat::Png,
        FormatArg::Both => FigureFormat::Both,
    };
    let figures =
        reproduction::write_figures(&args.dir, &summary, &fits, &out, format, args.force)?;
    for (n, nu) in reproduction::figures::missing_state_curves(&args.dir, &summary) {
        eprintln!(
            "note: N = {n}, nu = {nu} is left out of the curve figures: {} is missing or unreadable (`helfand sweep collect` writes it again)",
            helfand_study::sweep::SweepDir::new(&args.dir)
                .state_path(n, nu)
                .display()
        );
    }
    for f in &figures {
        match &f.note {
            None => println!(
                "{}: {}",
                f.file_stem,
                f.files
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Some(n) => println!("{}: not drawn, {n}", f.file_stem),
        }
    }
    Ok(ExitCode::SUCCESS)
}
