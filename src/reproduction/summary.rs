//! Reading a sweep directory (the contract shared with `helfand sweep`): `DIR/summary.json`
//! (format "helfand-sweep-summary", version 1) and the per-state `DIR/states/n{N}-nu{NU}.json`
//! with their curves. Unknown fields are ignored, so either side can add some.

use super::ReproductionError;
use helfand_analysis::Analysis;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The `format` a sweep summary carries.
pub const SUMMARY_FORMAT: &str = "helfand-sweep-summary";
/// The summary version this reader understands.
pub const SUMMARY_VERSION: u64 = 1;

/// `DIR/summary.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct SweepSummary {
    pub format: String,
    pub version: u64,
    #[serde(default)]
    pub helfand_version: String,
    /// The command lines that made the data (`helfand sweep ...`).
    #[serde(default)]
    pub commands: Vec<String>,
    /// Task indices not finished (empty when the sweep is complete).
    #[serde(default)]
    pub missing_tasks: Vec<serde_json::Value>,
    pub states: Vec<SweepState>,
}

/// One (N, ν) state of the summary, combined over its seeds.
#[derive(Debug, Clone, Deserialize)]
pub struct SweepState {
    pub n: usize,
    pub nu: f64,
    #[serde(default)]
    pub lattice: String,
    #[serde(default)]
    pub seeds: Vec<u64>,
    pub analysis: Analysis,
    #[serde(default)]
    pub notes: Vec<String>,
}

impl SweepSummary {
    /// Reads and checks `dir/summary.json`.
    pub fn load(dir: &Path) -> Result<SweepSummary, ReproductionError> {
        if !dir.is_dir() {
            return Err(ReproductionError::NotADirectory {
                path: dir.to_path_buf(),
            });
        }
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(|source| ReproductionError::Read {
            path: path.clone(),
            source,
        })?;
        // check the format first, so a foreign JSON file is named as such, not as a missing field
        let header: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| ReproductionError::Json {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let format = header.get("format").and_then(|f| f.as_str());
        let version = header.get("version").and_then(|v| v.as_u64());
        if format != Some(SUMMARY_FORMAT) || version != Some(SUMMARY_VERSION) {
            return Err(ReproductionError::Format {
                path,
                found: format!(
                    "format {}, version {}",
                    format.unwrap_or("(none)"),
                    version.map_or("(none)".to_string(), |v| v.to_string())
                ),
            });
        }
        let mut summary: SweepSummary =
            serde_json::from_value(header).map_err(|e| ReproductionError::Json {
                path: path.clone(),
                message: e.to_string(),
            })?;
        if let Some(s) = summary.states.iter().find(|s| !s.nu.is_finite()) {
            return Err(ReproductionError::Json {
                path,
                message: format!(
                    "state N = {} has a packing fraction that is not finite",
                    s.n
                ),
            });
        }
        summary
            .states
            .sort_by(|a, b| a.n.cmp(&b.n).then(a.nu.total_cmp(&b.nu)));
        Ok(summary)
    }

    /// The sizes N of the summary, ascending.
    pub fn sizes(&self) -> Vec<usize> {
        let mut n: Vec<usize> = self.states.iter().map(|s| s.n).collect();
        n.dedup();
        n
    }

    /// The largest N among those with the most states: the size of the widest density sweep
    /// (a size run at one ν only, as the D(N) states, has too few states for a curve in ν).
    pub fn density_sweep_size(&self) -> Option<usize> {
        let sizes = self.sizes();
        let most = sizes.iter().map(|&n| self.states_of(n).count()).max()?;
        sizes
            .into_iter()
            .filter(|&n| self.states_of(n).count() == most)
            .max()
    }

    /// The states of size `n`, by ν.
    pub fn states_of(&self, n: usize) -> impl Iterator<Item = &SweepState> {
        self.states.iter().filter(move |s| s.n == n)
    }
}

/// `DIR/states/n{N}-nu{NU}.json` (NU printed with `{}` of f64).
pub fn state_path(dir: &Path, n: usize, nu: f64) -> PathBuf {
    dir.join("states").join(format!("n{n}-nu{nu}.json"))
}

/// The state's combined analysis with its curves, if its file exists and reads.
pub fn load_state_curves(dir: &Path, n: usize, nu: f64) -> Option<Analysis> {
    let text = std::fs::read_to_string(state_path(dir, n, nu)).ok()?;
    // the file is the Analysis itself, or wraps it as the summary's states do
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    let inner = value.get("analysis").cloned().unwrap_or(value);
    serde_json::from_value(inner).ok()
}
