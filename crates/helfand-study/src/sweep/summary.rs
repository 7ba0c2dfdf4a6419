//! The summary of a sweep's finished tasks (DIR/summary.json, summary.csv, states/): made by
//! [`summarize`], read back by [`Summary::read`] (the fits, figures and report read only this).

use super::start::drift_of_one;
use super::{
    drift_of, square_reach, trend_of, Drift, Psi6Halves, SweepError, SweepPlan, Task, TaskResult,
    Trend, ZHalves, FORMAT_VERSION, HELFAND_VERSION, MSER_MAX_TRUNCATION_FRACTION, SUMMARY_FORMAT,
    TREND_STANDARD_ERRORS,
};
use helfand_analysis::{combine, Analysis, Transport};
use helfand_engine::Lattice;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One (N, ν) of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateSummary {
    /// Disks.
    pub n: usize,
    /// Packing fraction.
    pub nu: f64,
    /// The start lattice (`None` in a summary that does not say).
    #[serde(default)]
    pub lattice: Option<Lattice>,
    /// The seeds of the finished trajectories.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// [`combine`] over the seeds, serialized as `analyse --json` prints it (without `curves` in
    /// summary.json; with them in states/).
    pub analysis: Analysis,
    /// The Z and Ψ₆ drift checks between the halves of the measurement (`None`: no check; also
    /// read as `None` when a summary holds a drift of another shape, which the fits, figures and
    /// report do not need).
    #[serde(default, deserialize_with = "drift_or_none")]
    pub drift: Option<Drift>,
    /// One line each: D's window notes, the Z and Ψ₆ drifts, strain, the start used, missing
    /// seeds.
    #[serde(default)]
    pub notes: Vec<String>,
    /// The pressure tensor's anisotropy over the trajectories (`None` in a summary written
    /// before the check, or with one trajectory).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain: Option<Strain>,
    /// How the state was started (`None` in a summary written before branching, whose states all
    /// melted a lattice per trajectory).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StateStart>,
}

impl StateSummary {
    /// Whether the state passes its stationarity checks: no Z or Ψ₆ drift or trend over its
    /// measurement ([`Drift::z_unsteady`], [`Drift::psi6_unsteady`]), none over its start's
    /// check phase (a branched state), and no strain (a start frozen into a strained solid). A
    /// state without a check counts as passing.
    pub fn stationary(&self) -> bool {
        let steady = |d: &Option<Drift>| {
            d.as_ref()
                .is_none_or(|d| !d.z_unsteady() && !d.psi6_unsteady())
        };
        let start = match &self.start {
            Some(StateStart::Branch { start_drift, .. }) => steady(start_drift),
            _ => true,
        };
        steady(&self.drift) && start && !self.strain.is_some_and(|s| s.strained)
    }
}

/// How a state's trajectories started (summary.json's `start`, tagged by `kind`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StateStart {
    /// Each trajectory melted its own lattice start (`lattice` of the state).
    Lattice {
        /// Its equilibration, collisions per disk.
        equilibrate_per_disk: f64,
    },
    /// The trajectories branch from one equilibrated start ([`super::start`]).
    Branch {
        /// The start's equilibration of its lattice, collisions per disk.
        start_equilibrate_per_disk: f64,
        /// The start's check phase, t_E.
        start_check_te: f64,
        /// The Z and Ψ₆ drift between the halves of the start's check phase (one trajectory).
        start_drift: Option<Drift>,
        /// The configuration's fingerprint (every trajectory's, or the note says otherwise).
        start_fingerprint: u64,
        /// Each branch's decorrelation span after its fresh velocities, collisions per disk.
        branch_per_disk: f64,
        /// How the start's configuration was made (absent: its lattice at ν).
        #[serde(default, skip_serializing_if = "super::start::StartRoute::is_lattice")]
        start_route: super::start::StartRoute,
    },
}

/// An isotropic fluid has P_xx = P_yy and P_xy = 0; a start that froze into a strained crystal
/// (a square lattice ordering in a box that does not fit the triangular one) keeps a normal
/// stress difference. Both in units of n k_BT (as Z), mean ± standard error over trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Strain {
    /// (P_xx − P_yy)/(n k_BT).
    pub normal_difference: f64,
    /// Its standard error over the trajectories.
    pub normal_difference_stderr: f64,
    /// P_xy/(n k_BT).
    pub shear: f64,
    /// Its standard error over the trajectories.
    pub shear_stderr: f64,
    /// Either beyond [`STRAIN_SE`] standard errors from 0.
    pub strained: bool,
}

/// The anisotropy is flagged beyond this many standard errors (over the trajectories; two
/// components are tested per state, so 3 keeps false alarms rare over a sweep of ~50 states).
pub const STRAIN_SE: f64 = 3.0;

/// The pressure tensor's anisotropy of `analyses` (one per trajectory), `None` below 2.
pub fn strain_of(analyses: &[Analysis]) -> Option<Strain> {
    if analyses.len() < 2 {
        return None;
    }
    let k = analyses.len() as f64;
    let mean_se = |f: &dyn Fn(&Analysis) -> f64| {
        let v: Vec<f64> = analyses.iter().map(f).collect();
        let m = v.iter().sum::<f64>() / k;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0);
        (m, (var / k).sqrt())
    };
    // n k_BT of each trajectory
    let nkt = |a: &Analysis| a.n as f64 / (a.box_size[0] * a.box_size[1]) * a.temperature;
    let (d, d_se) = mean_se(&|a| (a.pressure.tensor[0] - a.pressure.tensor[1]) / nkt(a));
    let (xy, xy_se) = mean_se(&|a| a.pressure.tensor[2] / nkt(a));
    let beyond = |m: f64, se: f64| m.abs() > STRAIN_SE * se;
    Some(Strain {
        normal_difference: d,
        normal_difference_stderr: d_se,
        shear: xy,
        shear_stderr: xy_se,
        strained: beyond(d, d_se) || beyond(xy, xy_se),
    })
}

/// summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// [`SUMMARY_FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// The helfand version that wrote it.
    #[serde(default)]
    pub helfand_version: String,
    /// The command lines that made the data (`helfand sweep ...`).
    #[serde(default)]
    pub commands: Vec<String>,
    /// Task indices not finished (empty when the sweep is complete).
    #[serde(default)]
    pub missing_tasks: Vec<usize>,
    /// The states, by (N, ν).
    pub states: Vec<StateSummary>,
}

/// A drift that reads, or `None`.
fn drift_or_none<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Drift>, D::Error> {
    let value = serde_json::Value::deserialize(d)?;
    Ok(serde_json::from_value(value).ok())
}

impl Summary {
    /// Reads and checks a summary.json written by [`super::SweepDir::collect`]: format and version
    /// first (so a foreign JSON file is named as such, not as a missing field), finite packing
    /// fractions, states sorted by (N, ν). Unknown fields are ignored, so either side can add some.
    pub fn read(path: &Path) -> Result<Summary, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        })?;
        let header: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| SweepError::Json {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let format = header.get("format").and_then(|f| f.as_str());
        let version = header.get("version").and_then(|v| v.as_u64());
        if format != Some(SUMMARY_FORMAT) || version != Some(u64::from(FORMAT_VERSION)) {
            return Err(SweepError::Format {
                path: path.to_path_buf(),
                found: format!(
                    "format {}, version {}",
                    format.unwrap_or("(none)"),
                    version.map_or("(none)".to_string(), |v| v.to_string())
                ),
            });
        }
        let mut summary: Summary =
            serde_json::from_value(header).map_err(|e| SweepError::Json {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        if let Some(s) = summary.states.iter().find(|s| !s.nu.is_finite()) {
            return Err(SweepError::Json {
                path: path.to_path_buf(),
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
    pub fn states_of(&self, n: usize) -> impl Iterator<Item = &StateSummary> {
        self.states.iter().filter(move |s| s.n == n)
    }
}

/// The summary of `results` (the finished tasks of `plan`, any order): one state per (N, ν) with
/// at least one finished seed, sorted by (N, ν), each [`combine`]d over its seeds with its
/// curves (the caller clears them for summary.json). Tasks of the plan without a result are
/// listed in `missing_tasks`.
pub fn summarize(plan: &SweepPlan, results: &[TaskResult]) -> Result<Summary, SweepError> {
    let mut by_index: Vec<Option<&TaskResult>> = vec![None; plan.tasks.len()];
    for r in results {
        if let Some(slot) = by_index.get_mut(r.task.index) {
            *slot = Some(r);
        }
    }
    let missing_tasks: Vec<usize> = (0..plan.tasks.len())
        .filter(|&i| by_index[i].is_none())
        .collect();
    // tasks are planned in (N, ν, seed) order
    let mut states = Vec::new();
    let mut i = 0;
    while i < plan.tasks.len() {
        let first = &plan.tasks[i];
        let mut j = i;
        while j < plan.tasks.len() && plan.tasks[j].n == first.n && plan.tasks[j].nu == first.nu {
            j += 1;
        }
        let done: Vec<&TaskResult> = by_index[i..j].iter().flatten().copied().collect();
        if !done.is_empty() {
            states.push(summarize_state(&plan.tasks[i..j], &done)?);
        }
        i = j;
    }
    states.sort_by(|a, b| a.n.cmp(&b.n).then(a.nu.total_cmp(&b.nu)));
    Ok(Summary {
        format: SUMMARY_FORMAT.into(),
        version: FORMAT_VERSION,
        helfand_version: HELFAND_VERSION.into(),
        commands: plan.commands(),
        missing_tasks,
        states,
    })
}

fn summarize_state(planned: &[Task], done: &[&TaskResult]) -> Result<StateSummary, SweepError> {
    let first = &planned[0];
    let analyses: Vec<Analysis> = done.iter().map(|r| r.analysis.clone()).collect();
    let analysis = combine(&analyses).map_err(|source| SweepError::Combine {
        n: first.n,
        nu: first.nu,
        source,
    })?;
    let halves: Vec<ZHalves> = done.iter().filter_map(|r| r.z_halves).collect();
    // Ψ₆ only when every trajectory has it (a state mixing task files from before the Ψ₆ check
    // with newer ones gets none rather than a mean over some of its seeds)
    let psi6_halves: Vec<Psi6Halves> = done.iter().filter_map(|r| r.psi6_halves).collect();
    let psi6_halves = if psi6_halves.len() == done.len() {
        psi6_halves
    } else {
        Vec::new()
    };
    let mut drift = if halves.len() == done.len() {
        drift_of(&halves, &psi6_halves, first.n)
    } else {
        None
    };
    if let Some(d) = &mut drift {
        // as the Ψ₆ halves: only when every trajectory has its blocks
        let all = |blocks: Vec<Vec<f64>>| (blocks.len() == done.len()).then_some(blocks);
        d.z_trend = all(done.iter().filter_map(|r| r.z_blocks.clone()).collect())
            .and_then(|b| trend_of(&b))
            .map(Box::new);
        d.psi6_trend = all(done.iter().filter_map(|r| r.psi6_blocks.clone()).collect())
            .and_then(|b| trend_of(&b))
            .map(Box::new);
    }
    let mut notes = analysis.diffusion_window_notes();
    if let Some(d) = &drift {
        if d.z_difference_stderr.is_none() {
            notes.push(
                "note: no Z drift check: the halves of the measurement are too short for error bars (fewer than 32 t_E each)"
                    .into(),
            );
        }
        if d.z_drifts {
            notes.push(format!(
                "note: Z drifts between the halves of the measurement ({:.5} then {:.5}, {:.1} standard errors apart): the state was not equilibrated; equilibrate longer (--equilibrate) or start from the other lattice (--lattice)",
                d.z_first_half,
                d.z_second_half,
                d.z_difference.abs() / d.z_difference_stderr.unwrap_or(f64::NAN)
            ));
        }
        match (d.psi6_first_half, d.psi6_second_half, d.psi6_difference) {
            (Some(a), Some(b), Some(diff)) if d.psi6_drifts => notes.push(format!(
                "note: Ψ₆ drifts between the halves of the measurement ({:.4} then {:.4}, {:.1} standard errors and more than the floor {:.3} apart): the ordering was still changing (a crystal melting or growing); equilibrate longer (--equilibrate) or start from the other lattice (--lattice)",
                a,
                b,
                diff.abs() / d.psi6_difference_stderr.unwrap_or(f64::NAN),
                d.psi6_drift_floor.unwrap_or(f64::NAN)
            )),
            (Some(_), Some(_), Some(_)) if d.psi6_difference_stderr.is_none() => notes.push(
                "note: no Ψ₆ drift check: a half of a trajectory's measurement has fewer than 2 configurations (sample times, one per t_E) for an error bar"
                    .into(),
            ),
            (Some(_), Some(_), Some(_)) => {}
            _ => notes.push(
                "note: no Ψ₆ drift check (a trajectory has no Ψ₆ halves: a task result written before the check, or a half without a sample time)"
                    .into(),
            ),
        }
        for (name, trend, digits) in [("Z", &d.z_trend, 5), ("Ψ₆", &d.psi6_trend, 4)] {
            match trend {
                Some(t) if t.drifts => notes.push(trend_note(name, t, digits)),
                Some(_) => {}
                None => notes.push(format!(
                    "note: no {name} trend test (a trajectory has no {name} blocks: a task result written before the blocks, or a run too short for them)"
                )),
            }
        }
    } else {
        notes.push("note: no Z drift check (a trajectory has no complete halves)".into());
    }
    let strain = strain_of(&analyses);
    if let Some(st) = strain.filter(|s| s.strained) {
        notes.push(format!(
            "note: strained: the pressure tensor is anisotropic ((P_xx − P_yy)/(n k_BT) = {:.4} ± {:.4}, P_xy/(n k_BT) = {:.4} ± {:.4} over the trajectories, beyond {STRAIN_SE} standard errors): the start froze into a strained solid; its Z and coefficients are not those of the isotropic state",
            st.normal_difference, st.normal_difference_stderr, st.shear, st.shear_stderr
        ));
    }
    let start = match &first.start {
        None => StateStart::Lattice {
            equilibrate_per_disk: first.equilibrate_per_disk,
        },
        Some(s) => {
            let job = s.job();
            let records: Vec<_> = done.iter().filter_map(|r| r.start.as_ref()).collect();
            let mut prints: Vec<u64> = records.iter().map(|r| r.fingerprint).collect();
            prints.sort_unstable();
            prints.dedup();
            let record = records.first();
            let start_drift = record
                .and_then(|r| r.z_halves.map(|z| (z, r.psi6_halves)))
                .and_then(|(z, p)| drift_of_one(z, p, first.n));
            let made = match job.route {
                super::start::StartRoute::Lattice => format!("the {} lattice", job.lattice.name()),
                super::start::StartRoute::Compress {
                    melt_nu,
                    melt_per_disk,
                } => format!(
                    "a liquid run {melt_per_disk} collisions per disk at nu = {melt_nu}, compressed to nu"
                ),
            };
            notes.push(format!(
                "note: branched: the {} trajectories start from one equilibrated start ({made}, {} collisions per disk, then a {} t_E check), each with its own Maxwell velocities and {} collisions per disk before it measures; they share the start's structure beyond what that span decorrelates (VALIDATION.md, \"Branched dense states\")",
                done.len(),
                job.equilibrate_per_disk,
                job.check_te,
                first.equilibrate_per_disk
            ));
            if first.nu >= super::start::SHARED_STRUCTURE_FROM_NU {
                notes.push(format!(
                    "note: at nu = {} the branches keep their start's local structure (measured at nu = 0.72, N = 400: the overlap of two branches' ψ₆ fields stays 0.75–0.85 over 5000 collisions per disk, against 0.38 between two lattice starts): the spread over trajectories samples the dynamics of one configuration, not different structures",
                    first.nu
                ));
            }
            if let Some(d) = &start_drift {
                if d.z_drifts || d.psi6_drifts {
                    notes.push(format!(
                        "note: the start drifted in its check phase (Z {:.5} then {:.5}{}): its equilibration was not enough; equilibrate longer (--equilibrate)",
                        d.z_first_half,
                        d.z_second_half,
                        match (d.psi6_first_half, d.psi6_second_half) {
                            (Some(a), Some(b)) => format!(", Ψ₆ {a:.4} then {b:.4}"),
                            _ => String::new(),
                        }
                    ));
                }
            }
            if prints.len() > 1 || records.len() < done.len() {
                notes.push(format!(
                    "note: the trajectories branched from {} different start configurations (a start remade by another helfand build?); they are not branches of one start",
                    prints.len().max(1) + usize::from(records.len() < done.len())
                ));
            }
            StateStart::Branch {
                start_equilibrate_per_disk: job.equilibrate_per_disk,
                start_check_te: job.check_te,
                start_drift,
                start_fingerprint: record.map_or(0, |r| r.fingerprint),
                branch_per_disk: first.equilibrate_per_disk,
                start_route: job.route,
            }
        }
    };
    if first.lattice == Lattice::Triangular {
        notes.push(format!(
            "note: started from a triangular crystal in its commensurate box (nu {} is at or above the square lattice's reach {:.6} for N = {}, or --lattice triangular)",
            first.nu,
            square_reach(first.n),
            first.n
        ));
    }
    if done.len() < planned.len() {
        notes.push(format!(
            "note: {} of {} trajectories finished; the others are missing",
            done.len(),
            planned.len()
        ));
    }
    Ok(StateSummary {
        n: first.n,
        nu: first.nu,
        lattice: Some(first.lattice),
        seeds: done.iter().map(|r| r.task.seed).collect(),
        analysis,
        drift,
        notes,
        strain,
        start: Some(start),
    })
}

/// The note of a state whose `name` (Z, Ψ₆) the trend test flags, numbers to `digits` decimals.
fn trend_note(name: &str, t: &Trend, digits: usize) -> String {
    let pm = |x: f64, e: Option<f64>| match e {
        Some(e) => format!("{x:.digits$} ± {e:.digits$}"),
        None => format!("{x:.digits$}"),
    };
    let mut found = Vec::new();
    if t.mser_drifts {
        // White's rule: a truncation at the search's end (half the run) says the run is too short
        let longest = (MSER_MAX_TRUNCATION_FRACTION * t.blocks as f64).floor() as usize;
        found.push(format!(
            "MSER truncates its first {} of {} blocks{}, which moves the mean by {}",
            t.mser_truncation_blocks,
            t.blocks,
            if t.mser_truncation_blocks >= longest {
                " (the longest truncation searched: the relaxation lasts half the run or more)"
            } else {
                ""
            },
            pm(t.mser_shift, t.mser_shift_stderr)
        ));
    }
    if t.slope_drifts {
        found.push(format!(
            "a linear trend changes it by {} over the run",
            pm(t.change_over_run, t.change_over_run_stderr)
        ));
    }
    format!(
        "note: {name} trends through the measurement ({}; trajectory-averaged blocks, {TREND_STANDARD_ERRORS} standard errors): the state was still relaxing and its value is biased by its start; equilibrate longer (--equilibrate) or start from the other lattice (--lattice)",
        found.join("; ")
    )
}

/// summary.csv's header: one row per state (documented in README.md).
pub fn csv_header() -> String {
    let mut cols: Vec<String> = ["n", "nu", "lattice", "trajectories", "duration_te"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for t in Transport::ALL {
        let k = t.key();
        for part in [
            "",
            "_stderr",
            "_kinetic",
            "_kinetic_stderr",
            "_collisional",
            "_collisional_stderr",
            "_cross",
            "_cross_stderr",
            "_enskog",
            "_ratio_enskog",
            "_ratio_enskog_stderr",
            "_enskog_luding",
            "_ratio_enskog_luding",
            "_fit_from_te",
            "_fit_to_te",
        ] {
            cols.push(format!("{k}{part}"));
        }
    }
    for c in [
        "z",
        "z_stderr",
        "z_enskog",
        "z_ratio_enskog",
        "z_enskog_luding",
        "z_ratio_enskog_luding",
        "collision_rate_per_disk",
        "diffusion_plateau_from_te",
        "diffusion_plateau_to_te",
        "box_relaxation_time_te",
        "z_first_half",
        "z_second_half",
        "z_difference_stderr",
        "z_drifts",
        "psi6_first_half",
        "psi6_second_half",
        "psi6_difference_stderr",
        "psi6_drifts",
        "z_mser_truncation_blocks",
        "z_mser_shift",
        "z_mser_shift_stderr",
        "z_change_over_run",
        "z_change_over_run_stderr",
        "z_trend_drifts",
        "psi6_mser_truncation_blocks",
        "psi6_mser_shift",
        "psi6_mser_shift_stderr",
        "psi6_change_over_run",
        "psi6_change_over_run_stderr",
        "psi6_trend_drifts",
        "notes",
    ] {
        cols.push(c.into());
    }
    cols.join(",")
}

/// One row of summary.csv (numbers with `{}` of f64: shortest exact; empty for none).
pub fn csv_row(s: &StateSummary) -> String {
    let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    let a = &s.analysis;
    let mut cols = vec![
        s.n.to_string(),
        s.nu.to_string(),
        s.lattice.map_or("", Lattice::name).to_string(),
        a.trajectories.to_string(),
        a.duration_te.to_string(),
    ];
    for t in Transport::ALL {
        match a.coefficients.get(t) {
            Some(c) => cols.extend([
                c.value.to_string(),
                opt(c.stderr),
                c.kinetic.to_string(),
                opt(c.kinetic_stderr),
                c.collisional.to_string(),
                opt(c.collisional_stderr),
                c.cross.to_string(),
                opt(c.cross_stderr),
                c.enskog.to_string(),
                c.ratio_enskog.to_string(),
                opt(c.ratio_enskog_stderr),
                c.enskog_luding.to_string(),
                c.ratio_enskog_luding.to_string(),
                c.fit_window_te[0].to_string(),
                c.fit_window_te[1].to_string(),
            ]),
            None => cols.extend(std::iter::repeat_n(String::new(), 15)),
        }
    }
    let p = &a.pressure;
    cols.extend([
        p.z.to_string(),
        opt(p.z_stderr),
        p.z_enskog.to_string(),
        p.ratio_enskog.to_string(),
        p.z_enskog_luding.to_string(),
        p.ratio_enskog_luding.to_string(),
        p.collision_rate_per_disk.to_string(),
        a.diffusion_plateau_window_te[0].to_string(),
        a.diffusion_plateau_window_te[1].to_string(),
        a.box_relaxation_time_te.to_string(),
    ]);
    match &s.drift {
        Some(d) => cols.extend([
            d.z_first_half.to_string(),
            d.z_second_half.to_string(),
            opt(d.z_difference_stderr),
            d.z_drifts.to_string(),
            opt(d.psi6_first_half),
            opt(d.psi6_second_half),
            opt(d.psi6_difference_stderr),
            // "" without a Ψ₆ check, as the numbers
            d.psi6_first_half
                .map(|_| d.psi6_drifts.to_string())
                .unwrap_or_default(),
        ]),
        None => cols.extend(std::iter::repeat_n(String::new(), 8)),
    }
    for trend in s
        .drift
        .as_ref()
        .map(|d| [&d.z_trend, &d.psi6_trend])
        .unwrap_or([&None, &None])
    {
        match trend {
            Some(t) => cols.extend([
                t.mser_truncation_blocks.to_string(),
                t.mser_shift.to_string(),
                opt(t.mser_shift_stderr),
                t.change_over_run.to_string(),
                opt(t.change_over_run_stderr),
                t.drifts.to_string(),
            ]),
            None => cols.extend(std::iter::repeat_n(String::new(), 6)),
        }
    }
    // one field: quoted, inner quotes doubled, notes joined by " | "
    let notes = s
        .notes
        .iter()
        .chain(&a.notes)
        .cloned()
        .collect::<Vec<_>>()
        .join(" | ");
    cols.push(format!("\"{}\"", notes.replace('"', "\"\"")));
    cols.join(",")
}

/// The state file name in DIR/states/: `n{N}-nu{NU}.json`, NU with `{}` of f64.
pub fn state_file_name(n: usize, nu: f64) -> String {
    format!("n{n}-nu{nu}.json")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> Analysis {
        serde_json::from_str(include_str!(
            "../../../../recordings/fixtures/n64-nu0.5-seed7.analysis.json"
        ))
        .expect("the fixture analysis reads")
    }

    /// `k` trajectories whose normal stress difference (in n k_BT) is `offset` + a spread of
    /// ±`spread` about it, P_xy = 0.
    fn trajectories(k: usize, offset: f64, spread: f64) -> Vec<Analysis> {
        let base = fixture();
        let nkt = base.n as f64 / (base.box_size[0] * base.box_size[1]) * base.temperature;
        (0..k)
            .map(|i| {
                let mut a = base.clone();
                let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
                let p = a.pressure.tensor[0];
                a.pressure.tensor = [p + (offset + sign * spread) * nkt, p, 0.0];
                a
            })
            .collect()
    }

    #[test]
    fn an_isotropic_state_is_not_strained() {
        let s = strain_of(&trajectories(10, 0.0, 0.05)).unwrap();
        assert!(s.normal_difference.abs() < 1e-12, "{s:?}");
        assert!(!s.strained, "{s:?}");
    }

    #[test]
    fn a_normal_stress_difference_beyond_its_error_is_strain() {
        // SE of the mean: 0.05/√10 ≈ 0.016; an offset of 0.108 (the square start at
        // N = 4096, ν = 0.72) is ~7 SE
        let s = strain_of(&trajectories(10, 0.108, 0.05)).unwrap();
        assert!((s.normal_difference - 0.108).abs() < 1e-9, "{s:?}");
        assert!(s.strained, "{s:?}");
        assert!(strain_of(&trajectories(1, 0.108, 0.0)).is_none());
    }
}
