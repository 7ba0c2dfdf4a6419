//! The grids of `helfand reproduce --budget quick|paper` (and `helfand sweep plan --budget`), in
//! one place.
//!
//! * `quick` (about 30 minutes of wall time on an idle 2-core machine: `helfand sweep plan
//!   --budget quick` prints 1026 tasks and 18 starts, 8.094 · 10⁹ collisions, 0.98 CPU hours at the 2.3 M
//!   collisions per CPU-second measured for sweep tasks, BENCHMARKS.md): N = 169 and
//!   625 over 0.05 ≤ ν ≤ 0.74 with [`QUICK_TRAJECTORIES`] trajectories each, N = 1024 over the
//!   same ν with [`QUICK_1024_TRAJECTORIES`], and ν = 0.5 at N = 400 and 2401 with
//!   [`QUICK_DN_TRAJECTORIES`] for D(N) (paper Fig. 4: N = 169, 400, 625, 1024, 2401). Every run is
//!   `auto` long (the convergence rule reaches its box cut-off, [`auto_measure_te`](super::auto_measure_te)),
//!   so each trajectory is measured as in the paper budget; there are fewer of them, and no
//!   N = 2401 density sweep and no N = 10⁴. The states at ν ≥ 0.6 branch from one equilibrated
//!   start each (`start: auto`, [`super::start`]).
//! * `paper`: the paper's N = 169, 625, 1024, 2401 over the same ν with 300 trajectories each,
//!   and N = 10⁴ at ν = 0.5 with 30 (its Fig. 4): 6.5 · 10¹¹ collisions, about 78 CPU hours at
//!   2.3 M collisions/s (183 at the 1 M/s the job array's time limit assumes), meant for Slurm.

use super::{
    plan, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice, StartChoice, SweepError,
    SweepPlan,
};

/// A named sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Budget {
    /// About 30 minutes on 2 idle cores.
    Quick,
    /// The paper's ensemble, for a cluster.
    Paper,
}

impl Budget {
    /// Its name on the command line and in sweep.json.
    pub fn name(self) -> &'static str {
        match self {
            Budget::Quick => "quick",
            Budget::Paper => "paper",
        }
    }
}

impl std::str::FromStr for Budget {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "quick" => Ok(Budget::Quick),
            "paper" => Ok(Budget::Paper),
            other => Err(format!(
                "unknown budget '{other}' (expected quick or paper)"
            )),
        }
    }
}

/// Packing fractions of both budgets: the paper's range 0.05–0.74, every 0.05 up to 0.7, denser
/// near the viscosity divergence ν_η ≈ 0.71 (Eq. 33) and the freezing region.
pub const BUDGET_NU: [f64; 17] = [
    0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.68, 0.7, 0.72, 0.74,
];
/// N of the quick budget's ν grid with [`QUICK_TRAJECTORIES`].
pub const QUICK_N: [usize; 2] = [169, 625];
/// Trajectories per state of the quick budget (N = 169, 625, and the D(N) states).
pub const QUICK_TRAJECTORIES: u32 = 24;
/// The quick budget's third N over the ν grid, with fewer trajectories (each costs ~2.7 times
/// an N = 625 one).
pub const QUICK_1024: usize = 1024;
/// Trajectories per state of the quick budget's N = 1024.
pub const QUICK_1024_TRAJECTORIES: u32 = 10;
/// Further N of the quick budget at ν = 0.5, for D(N).
pub const QUICK_DN_N: [usize; 2] = [400, 2401];
/// Trajectories of the quick budget's D(N) states.
pub const QUICK_DN_TRAJECTORIES: u32 = 20;
/// The paper's N (its Table I) and ensemble size.
pub const PAPER_N: [usize; 4] = [169, 625, 1024, 2401];
/// Trajectories per state of the paper budget (its Table I).
pub const PAPER_TRAJECTORIES: u32 = 300;
/// The paper's largest N (Fig. 4, ν = 0.5) and its ensemble size.
pub const PAPER_LARGE_N: usize = 10_000;
/// Trajectories of the paper's N = 10⁴ state.
pub const PAPER_LARGE_TRAJECTORIES: u32 = 30;

fn grid(n: &[usize], nu: &[f64], trajectories: u32) -> Grid {
    Grid {
        n: n.to_vec(),
        nu: nu.to_vec(),
        trajectories,
        seed: 1,
        run_length: None,
        equilibrate: Equilibration::Auto,
        lattice: LatticeChoice::Auto,
        record: RecordChoice::None,
        start: StartChoice::Auto,
    }
}

/// The plan of a budget (`command_line` as in [`plan`]).
pub fn budget_plan(budget: Budget, command_line: Vec<String>) -> Result<SweepPlan, SweepError> {
    let grids = match budget {
        Budget::Quick => vec![
            grid(&QUICK_N, &BUDGET_NU, QUICK_TRAJECTORIES),
            grid(&[QUICK_1024], &BUDGET_NU, QUICK_1024_TRAJECTORIES),
            grid(&QUICK_DN_N, &[0.5], QUICK_DN_TRAJECTORIES),
        ],
        Budget::Paper => vec![
            grid(&PAPER_N, &BUDGET_NU, PAPER_TRAJECTORIES),
            grid(&[PAPER_LARGE_N], &[0.5], PAPER_LARGE_TRAJECTORIES),
        ],
    };
    let mut p = plan(&grids, &PlanAnalysis::default(), command_line)?;
    p.budget = Some(budget.name().to_string());
    Ok(p)
}
