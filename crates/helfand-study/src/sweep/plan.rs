//! The plan of a sweep (DIR/sweep.json): the grids as asked for, the `auto` rules, and the tasks
//! they resolve into ([`plan`], [`SweepPlan`]).
//!
//! Run lengths (`auto`, [`auto_measure_te`]): the shortest run in which the convergence rule
//! reaches its finite-box cut-off for every coefficient: its candidate windows are capped at a
//! tenth of the run ([`helfand_analysis::AUTO_FIT_RUN_FRACTION`]), and it needs
//! [`PLATEAU_MIN_WINDOWS`](helfand_analysis::convergence::PLATEAU_MIN_WINDOWS) of them starting
//! at or after 3 τ_box on its grid a_k = 5 t_E · √2^k, i.e. lags to
//! [`plateau_reach_te`] (24–34 τ_box, at least 40 t_E): duration = 1.01 · 10 · plateau_reach_te,
//! 240–340 τ_box (the 1 % keeps round-off from capping the last window).
//! Equilibration (`auto`, [`auto_equilibrate_per_disk`]).

use super::{
    start, start_check_te, StartChoice, StartJob, SweepError, Task, TaskStart,
    BRANCH_DECORRELATE_PER_DISK, FORMAT_VERSION, HELFAND_VERSION, PLAN_FORMAT,
    PLAN_VERSION_BRANCHED,
};
use crate::RunLength;
use helfand_analysis::{
    box_relaxation_time, plateau_reach_te, AnalysisOptions, Interval, AUTO_FIT_RUN_FRACTION,
};
use helfand_engine::{Lattice, SystemConfig};
use serde::{Deserialize, Serialize};

/// Equilibration below ν = 0.6, in collisions per disk (the lattice melts within a few tens).
pub const EQUILIBRATE_FLUID_PER_DISK: f64 = 100.0;
/// Equilibration for 0.6 ≤ ν < 0.7: the structural relaxation of a dense fluid is slower.
pub const EQUILIBRATE_DENSE_PER_DISK: f64 = 1000.0;
/// Equilibration for ν ≥ 0.7 (the fluid–hexatic–solid region of hard disks, ν ≈ 0.70–0.72, and
/// beyond): a start far from the equilibrium structure anneals for thousands of collisions.
pub const EQUILIBRATE_COEXISTENCE_PER_DISK: f64 = 5000.0;
/// …and never fewer than this many box relaxation times τ_box (in collisions per disk ≈ t_E),
/// so the lattice start's long-wavelength modes have decayed.
pub const EQUILIBRATE_BOX_TIMES: f64 = 3.0;

/// A grid's run length in sweep.json: `"auto"` for `None` ([`auto_measure_te`] of each state),
/// else the [`RunLength`]'s own form (`{"collisions_per_disk": c}`, `{"enskog_times": t}`), as
/// the plan has always written it.
mod auto_or_length {
    use crate::RunLength;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// The JSON form of `Option<RunLength>`: the string "auto" or the length.
    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Form {
        Auto,
        #[serde(untagged)]
        Length(RunLength),
    }

    pub fn serialize<S: Serializer>(length: &Option<RunLength>, s: S) -> Result<S::Ok, S::Error> {
        match *length {
            None => Form::Auto,
            Some(l) => Form::Length(l),
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<RunLength>, D::Error> {
        Ok(match Form::deserialize(d)? {
            Form::Auto => None,
            Form::Length(l) => Some(l),
        })
    }
}

/// How long each task equilibrates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Equilibration {
    /// [`auto_equilibrate_per_disk`] of each state.
    Auto,
    /// c collisions per disk.
    CollisionsPerDisk(f64),
}

/// Which lattice the tasks start from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatticeChoice {
    /// [`auto_lattice`]: square up to its reach, triangular above.
    Auto,
    /// The square lattice.
    Square,
    /// The triangular crystal in its commensurate box.
    Triangular,
}

/// Which tasks keep an MCAP recording (DIR/recordings/).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordChoice {
    /// No recordings.
    None,
    /// The first seed of every state.
    First,
    /// Every task.
    All,
}

/// The grid as asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Disk numbers.
    pub n: Vec<usize>,
    /// Packing fractions.
    pub nu: Vec<f64>,
    /// Trajectories (seeds) per state.
    pub trajectories: u32,
    /// Seeds `seed` … `seed + trajectories − 1`.
    pub seed: u64,
    /// Measurement length of each task; `None`: [`auto_measure_te`] of each state (`"auto"`).
    #[serde(with = "auto_or_length")]
    pub run_length: Option<RunLength>,
    /// Equilibration of each task.
    pub equilibrate: Equilibration,
    /// Start lattice of each state.
    pub lattice: LatticeChoice,
    /// Which tasks are recorded.
    pub record: RecordChoice,
    /// How its states start: a lattice per task, or branches of one equilibrated start
    /// ([`start`]); a plan written before branching has lattice starts.
    #[serde(default = "start::lattice_start")]
    pub start: StartChoice,
}

/// Analysis options of every task (the rest are [`AnalysisOptions::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanAnalysis {
    /// Δt of the headline coefficients, t_E.
    pub dt_te: f64,
    /// The Δt scan (paper Fig. 7), t_E.
    pub dt_scan_te: Vec<f64>,
}

/// The Δt scan of every task unless told otherwise (paper Fig. 7), t_E: written only here (the
/// command line takes its default from it).
pub const DEFAULT_DT_SCAN_TE: [f64; 2] = [0.5, 2.0];

impl Default for PlanAnalysis {
    /// Δt of [`AnalysisOptions::default`] (the one place it is written), the scan
    /// [`DEFAULT_DT_SCAN_TE`].
    fn default() -> Self {
        let Interval::EnskogTimes(dt_te) = AnalysisOptions::default().dt else {
            unreachable!("the analysis's default Δt is given in t_E")
        };
        PlanAnalysis {
            dt_te,
            dt_scan_te: DEFAULT_DT_SCAN_TE.to_vec(),
        }
    }
}

impl PlanAnalysis {
    /// The analysis options of every task.
    pub fn options(&self) -> AnalysisOptions {
        AnalysisOptions {
            dt: Interval::EnskogTimes(self.dt_te),
            dt_scan: self
                .dt_scan_te
                .iter()
                .map(|&x| Interval::EnskogTimes(x))
                .collect(),
            ..AnalysisOptions::default()
        }
    }
}

/// A sweep's plan: DIR/sweep.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// The helfand version that wrote it.
    pub helfand_version: String,
    /// The command line that made it (not compared when a plan is checked against a directory).
    #[serde(default)]
    pub command_line: Vec<String>,
    /// The budget it is (`quick`, `paper`), if it is one
    /// ([`budget_plan`](crate::sweep::budget::budget_plan)).
    #[serde(default)]
    pub budget: Option<String>,
    /// The grids: each the product N × ν × seeds; no (N, ν) is in two of them.
    pub grids: Vec<Grid>,
    /// The analysis options of every task.
    pub analysis: PlanAnalysis,
    /// The tasks, in (N, ν, seed) order.
    pub tasks: Vec<Task>,
    /// The start jobs of the branched states, in state order (none: every task melts its own
    /// lattice, and the plan is version 1 as before branching).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub starts: Vec<StartJob>,
}

impl SweepPlan {
    /// The same sweep: grid, analysis and tasks (not the version or command line that wrote it).
    pub fn same_sweep(&self, other: &SweepPlan) -> bool {
        self.grids == other.grids
            && self.budget == other.budget
            && self.analysis == other.analysis
            && self.tasks == other.tasks
            && self.starts == other.starts
    }

    /// The command lines that make this sweep's summary, with DIR for its directory: written
    /// into summary.json, the same whether it was made by `plan`/`run`/`collect` or by one
    /// `helfand sweep --out DIR` (whose flags mean the same).
    pub fn commands(&self) -> Vec<String> {
        let list = |v: Vec<String>| v.join(",");
        let mut plans = Vec::new();
        if let Some(b) = &self.budget {
            plans.push(format!("helfand sweep plan DIR --budget {b}"));
        }
        for g in self.grids.iter().filter(|_| self.budget.is_none()) {
            let mut plan = format!(
                "helfand sweep plan DIR --n {} --nu {} --trajectories {} --seed {}",
                list(g.n.iter().map(|x| x.to_string()).collect()),
                list(g.nu.iter().map(|x| x.to_string()).collect()),
                g.trajectories,
                g.seed
            );
            plan += &match g.run_length {
                None => " --collisions-per-disk auto".to_string(),
                Some(RunLength::CollisionsPerDisk(c)) => format!(" --collisions-per-disk {c}"),
                Some(RunLength::Time(Interval::EnskogTimes(t))) => format!(" --time {t}"),
                // refused by `plan` (SweepError::AbsoluteRunLength)
                Some(RunLength::Time(Interval::Absolute(t))) => format!(" --time-abs {t}"),
            };
            plan += &match g.equilibrate {
                Equilibration::Auto => " --equilibrate auto".to_string(),
                Equilibration::CollisionsPerDisk(c) => format!(" --equilibrate {c}"),
            };
            plan += match g.lattice {
                LatticeChoice::Auto => " --lattice auto",
                LatticeChoice::Square => " --lattice square",
                LatticeChoice::Triangular => " --lattice triangular",
            };
            plan += match g.record {
                RecordChoice::None => " --record none",
                RecordChoice::First => " --record first",
                RecordChoice::All => " --record all",
            };
            plan += &format!(" --start {}", g.start.name());
            plan += &format!(
                " --dt {} --dt-scan {}",
                self.analysis.dt_te,
                list(
                    self.analysis
                        .dt_scan_te
                        .iter()
                        .map(|x| x.to_string())
                        .collect()
                )
            );
            plans.push(plan);
        }
        if !self.starts.is_empty() {
            plans.push(format!(
                "helfand sweep run DIR --start-job S   (S = 0..{}, each once, before the tasks)",
                self.starts.len() - 1
            ));
        }
        plans.extend([
            format!(
                "helfand sweep run DIR --task I   (I = 0..{}, each once)",
                self.tasks.len().saturating_sub(1)
            ),
            "helfand sweep collect DIR".to_string(),
        ]);
        plans
    }
}

/// The plan of a grid: tasks in the order N, then ν, then seed. Every state is checked (its
/// lattice fits, its box is large enough) before anything runs.
pub fn plan(
    grids: &[Grid],
    analysis: &PlanAnalysis,
    command_line: Vec<String>,
) -> Result<SweepPlan, SweepError> {
    if !(analysis.dt_te > 0.0 && analysis.dt_te.is_finite())
        || analysis
            .dt_scan_te
            .iter()
            .any(|x| !(*x > 0.0 && x.is_finite()))
    {
        return Err(SweepError::BadInterval {
            dt_te: analysis.dt_te,
            dt_scan_te: analysis.dt_scan_te.clone(),
        });
    }
    // the same limit as each task's replay (before, --dt 1e-9 was planned and each task
    // refused it only after its whole simulation)
    let headline = std::iter::once(("dt", analysis.dt_te));
    let scan = analysis.dt_scan_te.iter().map(|&x| ("dt scan", x));
    if let Some((option, dt_te)) = headline
        .chain(scan)
        .find(|&(_, x)| x < helfand_analysis::MIN_DT_TE)
    {
        return Err(SweepError::FineInterval {
            option,
            dt_te,
            min_te: helfand_analysis::MIN_DT_TE,
        });
    }
    let mut tasks = Vec::new();
    let mut starts = Vec::new();
    for grid in grids {
        plan_grid(grid, &mut tasks, &mut starts)?;
    }
    if tasks.is_empty() {
        return Err(SweepError::EmptyGrid);
    }
    let mut states: Vec<(usize, f64)> = tasks.iter().map(|t| (t.n, t.nu)).collect();
    states.dedup();
    let mut sorted = states.clone();
    sorted.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(SweepError::StateTwice {
            n: w[0].0,
            nu: w[0].1,
        });
    }
    Ok(SweepPlan {
        format: PLAN_FORMAT.into(),
        version: if starts.is_empty() {
            FORMAT_VERSION
        } else {
            PLAN_VERSION_BRANCHED
        },
        helfand_version: HELFAND_VERSION.into(),
        command_line,
        budget: None,
        grids: grids.to_vec(),
        analysis: analysis.clone(),
        tasks,
        starts,
    })
}

fn plan_grid(
    grid: &Grid,
    tasks: &mut Vec<Task>,
    starts: &mut Vec<StartJob>,
) -> Result<(), SweepError> {
    if grid.n.is_empty() || grid.nu.is_empty() {
        return Err(SweepError::EmptyGrid);
    }
    if grid.trajectories == 0 {
        return Err(SweepError::NoTrajectories);
    }
    if let Some(RunLength::Time(Interval::Absolute(time_abs))) = grid.run_length {
        return Err(SweepError::AbsoluteRunLength { time_abs });
    }
    if grid
        .seed
        .checked_add(grid.trajectories as u64 - 1)
        .is_none()
    {
        return Err(SweepError::SeedOverflow {
            seed: grid.seed,
            trajectories: grid.trajectories,
        });
    }
    for &n in &grid.n {
        for &nu in &grid.nu {
            let lattice = match grid.lattice {
                LatticeChoice::Auto => auto_lattice(n, nu),
                LatticeChoice::Square => Lattice::Square,
                LatticeChoice::Triangular => Lattice::Triangular,
            };
            let config = SystemConfig {
                n,
                nu,
                lattice,
                seed: grid.seed,
                cells: None,
            };
            let box_size = config
                .box_size()
                .map_err(|source| SweepError::Unbuildable {
                    n,
                    nu,
                    lattice,
                    source,
                })?;
            let measure = grid
                .run_length
                .unwrap_or_else(|| RunLength::enskog_times(auto_measure_te(nu, box_size)));
            let equilibrate_per_disk = match grid.equilibrate {
                Equilibration::Auto => auto_equilibrate_per_disk(nu, box_size),
                Equilibration::CollisionsPerDisk(c) => c,
            };
            // a branched state: its lattice equilibrated once by the start job, each task a branch
            // that decorrelates for BRANCH_DECORRELATE_PER_DISK before it measures
            let (start, task_equilibrate_per_disk) = if grid.start.branches(nu) {
                let job = StartJob {
                    index: starts.len(),
                    n,
                    nu,
                    lattice,
                    seed: grid.seed,
                    equilibrate_per_disk,
                    check_te: start_check_te(equilibrate_per_disk),
                    route: if grid.start == StartChoice::Compress {
                        start::StartRoute::Compress {
                            melt_nu: start::COMPRESS_MELT_NU,
                            melt_per_disk: start::COMPRESS_MELT_PER_DISK,
                        }
                    } else {
                        start::StartRoute::Lattice
                    },
                };
                starts.push(job.clone());
                (Some(TaskStart::Branch { job }), BRANCH_DECORRELATE_PER_DISK)
            } else {
                (None, equilibrate_per_disk)
            };
            for k in 0..grid.trajectories as u64 {
                tasks.push(Task {
                    index: tasks.len(),
                    n,
                    nu,
                    seed: grid.seed + k,
                    lattice,
                    equilibrate_per_disk: task_equilibrate_per_disk,
                    measure,
                    record: match grid.record {
                        RecordChoice::None => false,
                        RecordChoice::First => k == 0,
                        RecordChoice::All => true,
                    },
                    start: start.clone(),
                });
            }
        }
    }
    Ok(())
}

/// The packing fraction the square start of N disks reaches: π/4 · N / (cols · rows) of its
/// near-square grid (π/4 when N is a perfect square).
pub fn square_reach(n: usize) -> f64 {
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    helfand_engine::theory::NU_SQUARE_MAX * n as f64 / (cols * rows) as f64
}

/// The start of `auto`: the square lattice below its reach ([`square_reach`]; the paper starts
/// every state from a square lattice), the triangular crystal in its commensurate box above. A
/// triangular start needs N = columns × rows with an even number of rows and a box aspect ratio
/// within [1/2, 2] ([`helfand_engine::triangular_cells`]); otherwise the plan is refused and the
/// error names the nearest N that work.
pub fn auto_lattice(n: usize, nu: f64) -> Lattice {
    if nu < square_reach(n) {
        Lattice::Square
    } else {
        Lattice::Triangular
    }
}

/// The `auto` measurement length of a state in t_E (see the module docs): the run whose tenth
/// reaches the convergence rule's box cut-off windows ([`plateau_reach_te`]), plus 1 % so that
/// round-off never caps a window.
pub fn auto_measure_te(nu: f64, box_size: [f64; 2]) -> f64 {
    let reach = plateau_reach_te(box_relaxation_time(nu, box_size));
    (1.01 * reach / AUTO_FIT_RUN_FRACTION).ceil()
}

/// The `auto` equilibration of a state in collisions per disk: [`EQUILIBRATE_FLUID_PER_DISK`]
/// below ν = 0.6, [`EQUILIBRATE_DENSE_PER_DISK`] below 0.7, [`EQUILIBRATE_COEXISTENCE_PER_DISK`]
/// above, and never fewer than [`EQUILIBRATE_BOX_TIMES`] τ_box. The summary's Z and Ψ₆ drift
/// checks ([`Drift`](crate::sweep::Drift)) say where this was not enough.
pub fn auto_equilibrate_per_disk(nu: f64, box_size: [f64; 2]) -> f64 {
    let by_density = if nu < 0.6 {
        EQUILIBRATE_FLUID_PER_DISK
    } else if nu < 0.7 {
        EQUILIBRATE_DENSE_PER_DISK
    } else {
        EQUILIBRATE_COEXISTENCE_PER_DISK
    };
    by_density.max((EQUILIBRATE_BOX_TIMES * box_relaxation_time(nu, box_size)).ceil())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{budget, BRANCH_FROM_NU};

    fn grid() -> Grid {
        Grid {
            n: vec![64, 100],
            nu: vec![0.3, 0.78],
            trajectories: 2,
            seed: 5,
            run_length: None,
            equilibrate: Equilibration::Auto,
            lattice: LatticeChoice::Auto,
            record: RecordChoice::First,
            start: StartChoice::Lattice,
        }
    }

    #[test]
    fn tasks_cover_the_grid_in_order_with_lattice_and_seeds_resolved() {
        let p = plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(p.tasks.len(), 8);
        let t: Vec<(usize, f64, u64, &str, bool)> = p
            .tasks
            .iter()
            .map(|t| (t.n, t.nu, t.seed, t.lattice.name(), t.record))
            .collect();
        assert_eq!(t[0], (64, 0.3, 5, "square", true));
        assert_eq!(t[1], (64, 0.3, 6, "square", false));
        // 0.78 is below π/4, the reach of the full 8 × 8 and 10 × 10 square grids
        assert_eq!(t[2].3, "square");
        assert!(p.tasks.iter().all(|t| t.index < 8));
        assert!(square_reach(64) > 0.785 && square_reach(60) < 0.785);
        assert_eq!(auto_lattice(60, 0.77), Lattice::Triangular);
    }

    /// The run length is one RunLength now; sweep.json keeps the bytes it had: a grid's
    /// `"run_length": "auto"` or `{"collisions_per_disk": c}`, a task's two fields.
    #[test]
    fn plans_keep_their_json_with_one_run_length_type() {
        let mut g = grid();
        g.nu = vec![0.3];
        g.n = vec![64];
        g.trajectories = 1;
        let auto = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        let json = serde_json::to_string(&auto).unwrap();
        assert!(json.contains(r#""run_length":"auto""#), "{json}");
        let te = auto_measure_te(0.3, auto.tasks[0].config().box_size().unwrap());
        assert!(
            json.contains(&format!(
                r#""equilibrate_per_disk":100.0,"measure_collisions_per_disk":null,"measure_time_te":{te:?},"record":true"#
            )),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<SweepPlan>(&json).unwrap(), auto);
        g.run_length = Some(RunLength::CollisionsPerDisk(400.0));
        let per_disk = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        let json = serde_json::to_string(&per_disk).unwrap();
        assert!(
            json.contains(r#""run_length":{"collisions_per_disk":400.0}"#)
                && json.contains(r#""measure_collisions_per_disk":400.0,"measure_time_te":null,"#),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<SweepPlan>(&json).unwrap(), per_disk);
        assert_eq!(per_disk.tasks[0].estimated_collisions(), 500.0 * 64.0 / 2.0);
        // no absolute run length: a sweep's states have different t_E
        g.run_length = Some(RunLength::Time(Interval::Absolute(50.0)));
        let e = plan(&[g], &PlanAnalysis::default(), vec![]).unwrap_err();
        assert!(matches!(e, SweepError::AbsoluteRunLength { .. }), "{e}");
    }

    #[test]
    fn dense_states_branch_from_one_start_and_a_lattice_plan_is_written_as_before() {
        let mut g = grid();
        g.nu = vec![0.3, 0.65];
        g.start = StartChoice::Auto;
        let p = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(p.version, PLAN_VERSION_BRANCHED);
        // one start per dense state (N = 64 and 100 at ν = 0.65), none below BRANCH_FROM_NU
        assert_eq!(p.starts.len(), 2);
        for t in &p.tasks {
            match &t.start {
                Some(TaskStart::Branch { job }) => {
                    assert!(t.nu >= BRANCH_FROM_NU);
                    assert_eq!((job.n, job.nu), (t.n, t.nu));
                    assert_eq!(p.starts[job.index], *job);
                    // the start equilibrates as a lattice task did; the task only decorrelates
                    let b = job.config().box_size().unwrap();
                    assert_eq!(job.equilibrate_per_disk, auto_equilibrate_per_disk(t.nu, b));
                    assert_eq!(t.equilibrate_per_disk, BRANCH_DECORRELATE_PER_DISK);
                    assert!(job.check_te >= start::START_CHECK_MIN_TE);
                }
                None => assert!(t.nu < BRANCH_FROM_NU, "{}", t.nu),
            }
        }
        // the same grid with lattice starts: version 1, and its JSON has no start anywhere
        g.start = StartChoice::Lattice;
        let l = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(l.version, FORMAT_VERSION);
        assert!(l.starts.is_empty() && l.tasks.iter().all(|t| t.start.is_none()));
        let json = serde_json::to_value(&l.tasks).unwrap();
        assert!(!json.to_string().contains("\"start\""), "{json}");
        // below the threshold auto is the lattice start, task for task
        g.nu = vec![0.3];
        let lattice = plan(&[g.clone()], &PlanAnalysis::default(), vec![]).unwrap();
        g.start = StartChoice::Auto;
        let auto = plan(&[g], &PlanAnalysis::default(), vec![]).unwrap();
        assert_eq!(lattice.tasks, auto.tasks);
        assert_eq!(auto.version, FORMAT_VERSION);
        // a plan of the task list before branching (no start fields) reads as lattice starts
        let mut old = serde_json::to_value(&lattice).unwrap();
        for g in old["grids"].as_array_mut().unwrap() {
            g.as_object_mut().unwrap().remove("start");
        }
        let old: SweepPlan = serde_json::from_value(old).unwrap();
        assert_eq!(old.grids[0].start, StartChoice::Lattice);
        assert_eq!(old.tasks, lattice.tasks);
    }

    #[test]
    fn the_quick_budget_branches_its_dense_states() {
        let p = budget::budget_plan(budget::Budget::Quick, vec![]).unwrap();
        let dense: Vec<(usize, f64)> = p
            .tasks
            .iter()
            .filter(|t| t.nu >= BRANCH_FROM_NU)
            .map(|t| (t.n, t.nu))
            .collect();
        assert!(!dense.is_empty());
        let mut states = dense.clone();
        states.dedup();
        // one start per dense state, every dense task a branch of its state's start
        assert_eq!(p.starts.len(), states.len());
        for t in &p.tasks {
            let branched = t.start.is_some();
            assert_eq!(
                branched,
                t.nu >= BRANCH_FROM_NU,
                "N = {}, nu = {}",
                t.n,
                t.nu
            );
            if let Some(s) = &t.start {
                assert_eq!((s.job().n, s.job().nu), (t.n, t.nu));
            }
        }
        assert!(p.commands()[0].contains("--budget quick"));
    }

    #[test]
    fn a_triangular_state_without_a_fitting_crystal_is_refused_naming_the_nearest_n() {
        let mut g = grid();
        g.n = vec![97];
        g.lattice = LatticeChoice::Triangular;
        let e = plan(&[g], &PlanAnalysis::default(), vec![])
            .unwrap_err()
            .to_string();
        assert!(e.contains("N = 97") && e.contains("use N ="), "{e}");
    }

    /// A run of exactly `auto_measure_te` gives the convergence rule (its own candidate windows
    /// and box cut-off test, with the longest usable lag the analysis uses: a tenth of the run,
    /// capped by the correlators' lags) PLATEAU_MIN_WINDOWS candidates past 3 τ_box, at every
    /// state of the budgets (τ_box from a few t_E to thousands); a run 2 % shorter does not.
    #[test]
    fn the_auto_run_length_reaches_the_box_cut_off_with_enough_windows() {
        use helfand_analysis::convergence::{
            candidate_windows, first_eligible, PLATEAU_BOX_TIMES, PLATEAU_MIN_WINDOWS,
        };
        let eligible = |duration_te: f64, tau: f64| {
            let b_max = (AUTO_FIT_RUN_FRACTION * duration_te).min(
                helfand_analysis::plateau_max_lag(AnalysisOptions::default().max_lag_te, tau),
            );
            let w = candidate_windows(b_max);
            w.len() - first_eligible(&w, PLATEAU_BOX_TIMES * tau)
        };
        let mut taus = Vec::new();
        for n in [64, 169, 400, 625, 1024, 2401, 10_000] {
            for nu in [0.05, 0.1, 0.3, 0.5, 0.68, 0.72, 0.74] {
                let config = SystemConfig {
                    n,
                    nu,
                    lattice: auto_lattice(n, nu),
                    seed: 1,
                    cells: None,
                };
                let Ok(b) = config.box_size() else { continue };
                let tau = box_relaxation_time(nu, b);
                let t = auto_measure_te(nu, b);
                let k = eligible(t, tau);
                assert!(
                    k >= PLATEAU_MIN_WINDOWS,
                    "N = {n}, nu = {nu}: tau_box {tau} t_E, run {t} t_E, {k} eligible windows"
                );
                let k = eligible(0.98 * t, tau);
                assert!(
                    k < PLATEAU_MIN_WINDOWS,
                    "N = {n}, nu = {nu}: a run of {} t_E already has {k} eligible windows",
                    0.98 * t
                );
                // 24–34 τ_box of lags, and never below the rule's three windows from 5 t_E
                assert!(
                    t >= 400.0 && t <= (1.01 * 340.0 * tau).max(404.0) + 1.0,
                    "{t}"
                );
                taus.push(tau);
            }
        }
        // the states span both regimes: 3 τ_box below and far above the first window's 5 t_E
        assert!(taus.iter().any(|&t| 3.0 * t < 5.0) && taus.iter().any(|&t| t > 1000.0));
        let config = SystemConfig {
            n: 625,
            nu: 0.3,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let b = config.box_size().unwrap();
        let tau = box_relaxation_time(0.3, b);
        assert!((tau - 59.0).abs() < 2.0, "{tau}");
        // dense states equilibrate longer
        assert!(auto_equilibrate_per_disk(0.72, b) >= 5000.0);
        assert!(auto_equilibrate_per_disk(0.3, b) >= 3.0 * tau);
    }
}
