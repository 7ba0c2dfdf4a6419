//! `helfand report DIR`: REPRODUCTION.md from a sweep directory (the paper's numbers beside ours
//! with verdicts), linking the figures of `helfand plot` if they are there.

use anyhow::{bail, Result};
use clap::Args;
use helfand_study::reproduction::figures::Chart;
use helfand_study::reproduction::{self, Figure};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// The sweep directory (holding summary.json).
    pub dir: PathBuf,
    /// The markdown file to write [default: DIR/REPRODUCTION.md].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Folder of the figures to link, relative to the markdown file's folder or absolute
    /// [default: figures, if it exists there].
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// Replace an existing file.
    #[arg(long)]
    pub force: bool,
}

/// The figures `plot` wrote into `dir`, by name, with the titles and descriptions of the charts
/// of this sweep (`charts`).
fn figures_in(dir: &Path, charts: &[Chart]) -> Vec<Figure> {
    let mut stems: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let p = e.path();
            let ext = p.extension()?.to_str()?;
            (ext == "png" || ext == "svg").then(|| p.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    stems.sort();
    stems.dedup();
    stems
        .into_iter()
        .map(|stem| {
            let chart = charts.iter().find(|c| c.file_stem == stem);
            Figure {
                files: ["png", "svg"]
                    .iter()
                    .map(|e| dir.join(format!("{stem}.{e}")))
                    .filter(|p| p.exists())
                    .collect(),
                title: chart.map_or(stem.clone(), |c| c.title.clone()),
                description: chart.map_or(
                    "a figure of this folder (README.md, \"helfand plot\", says what each shows)"
                        .to_string(),
                    |c| c.description.clone(),
                ),
                file_stem: stem,
                note: None,
            }
        })
        .collect()
}

pub fn run(args: ReportArgs) -> Result<ExitCode> {
    let summary = reproduction::load(&args.dir)?;
    let fits = reproduction::fit_sweep(&summary);
    let out = args.out.unwrap_or_else(|| args.dir.join("REPRODUCTION.md"));
    if out.is_dir() {
        bail!(
            "--out {} is a directory; name the markdown file",
            out.display()
        );
    }
    crate::output::check_output(&out, "--out", &[args.dir.join("summary.json")], args.force)?;
    let base = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let link_dir = args.figures.unwrap_or_else(|| PathBuf::from("figures"));
    let (charts, _) = reproduction::figures::charts(&args.dir, &summary, &fits);
    let figures = figures_in(&base.join(&link_dir), &charts);
    let (text, verdicts) =
        reproduction::reproduction_markdown(&args.dir, &summary, &fits, &figures, Some(&link_dir));
    reproduction::write_text(&out, args.force, &text)?;
    let differ = verdicts
        .iter()
        .filter(|v| v.verdict.starts_with("differs"))
        .count();
    let missing = verdicts
        .iter()
        .filter(|v| v.verdict == "not measured")
        .count();
    println!(
        "{}: {} items, {} agree, {differ} differ, {missing} not measured; {} figure(s) linked",
        out.display(),
        verdicts.len(),
        verdicts
            .iter()
            .filter(|v| v.verdict.starts_with("agrees"))
            .count(),
        figures.len()
    );
    Ok(ExitCode::SUCCESS)
}
