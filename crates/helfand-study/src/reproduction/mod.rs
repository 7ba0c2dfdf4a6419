//! From a sweep directory to the paper's comparisons: the fits ([`fits`]), the figures
//! ([`figures`]) and REPRODUCTION.md ([`report`], [`write_reproduction`]). Reads only `DIR/summary.json` and
//! `DIR/states/*.json` (the sweep directory contract, [`crate::sweep::SweepDir`]).

pub mod figures;
pub mod fits;
pub mod paper;
pub mod report;

use crate::sweep::{Summary, SweepDir, SweepError};
use std::path::{Path, PathBuf};

pub use figures::{write_figures, Figure, FigureFormat};
pub use fits::{fit_sweep, FitEntry, SizeStudy, SweepFits};
pub use report::{reproduction_markdown, Verdict};

/// Why a sweep directory could not be fitted, plotted or reported.
#[derive(Debug, thiserror::Error)]
pub enum ReproductionError {
    /// The sweep directory or its summary could not be read.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// The summary holds no states.
    #[error("{} holds no states", path.display())]
    Empty { path: PathBuf },
    #[error("drawing {figure}: {message}")]
    Plot { figure: String, message: String },
    #[error("cannot write {}: {message}", path.display())]
    Write { path: PathBuf, message: String },
    #[error(transparent)]
    Output(#[from] crate::files::OutputFileError),
}

/// Loads the summary of `dir`, refusing one without states.
pub fn load(dir: &Path) -> Result<Summary, ReproductionError> {
    let summary = SweepDir::new(dir).summary()?;
    if summary.states.is_empty() {
        return Err(ReproductionError::Empty {
            path: dir.join("summary.json"),
        });
    }
    Ok(summary)
}

/// What [`write_reproduction`] wrote.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// `out_dir/REPRODUCTION.md`.
    pub markdown: PathBuf,
    /// `out_dir/figures/`, SVG and PNG of each figure.
    pub figures: Vec<Figure>,
    pub verdicts: Vec<Verdict>,
}

/// Fits, draws and reports the sweep in `sweep_dir`: writes `out_dir/figures/*.{svg,png}` and
/// `out_dir/REPRODUCTION.md` (linking them), creating `out_dir` if needed. Without `force` it
/// refuses, before writing anything, when REPRODUCTION.md or a figure exists. Every file is
/// written under a temporary name and renamed into place.
pub fn write_reproduction(
    sweep_dir: &Path,
    out_dir: &Path,
    force: bool,
) -> Result<Reproduction, ReproductionError> {
    let summary = load(sweep_dir)?;
    let fits = fit_sweep(&summary);
    let markdown = out_dir.join("REPRODUCTION.md");
    if !force && std::fs::symlink_metadata(&markdown).is_ok() {
        return Err(crate::files::OutputFileError::Exists { path: markdown }.into());
    }
    let figure_dir = out_dir.join("figures");
    let figures = write_figures(
        sweep_dir,
        &summary,
        &fits,
        &figure_dir,
        FigureFormat::Both,
        force,
    )?;
    let (text, verdicts) = reproduction_markdown(
        sweep_dir,
        &summary,
        &fits,
        &figures,
        Some(Path::new("figures")),
    );
    write_text(&markdown, force, &text)?;
    Ok(Reproduction {
        markdown,
        figures,
        verdicts,
    })
}

/// Writes `text` to `path` through a temporary file (see [`crate::files::write_replacing`]).
pub fn write_text(path: &Path, force: bool, text: &str) -> Result<(), ReproductionError> {
    crate::files::write_replacing::<ReproductionError>(path, force, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes())
            .map_err(|e| ReproductionError::Write {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    })
}
