//! Branched dense states (issue 18, item 3): one equilibrated start per state, K branches from it.
//!
//! Below [`BRANCH_FROM_NU`] every task of a state melts its own lattice (cheap, and the
//! trajectories are truly independent). At and above it, where a lattice start anneals for
//! thousands of collisions per disk and K lattice starts are K chances to freeze into K different
//! strained solids, a plan with `start: auto` (or `branch`) makes a *start job* per state: the
//! lattice start equilibrated once ([`run_start`], the task's former equilibration), then a check
//! phase whose halves give Z and Ψ₆ ([`ZHalvesObserver`], [`Psi6HalvesObserver`]: the summary's
//! drift machinery on one trajectory), its end configuration written to `DIR/starts/start-S.json`
//! ([`StartResult`]). Each task of the state then *branches* from it ([`RunStart::Branch`]: the
//! start's positions, Maxwell–Boltzmann velocities from the task's seed), runs
//! [`BRANCH_DECORRELATE_PER_DISK`] collisions per disk (its `equilibrate_per_disk`) so the
//! branches move apart, and measures.
//!
//! A start file records the [`StartJob`] it was made for and a fingerprint of its configuration
//! ([`fingerprint`]); a task result records the fingerprint it branched from, so the summary can
//! check that a state's tasks share one start, bit for bit.

use super::{
    Drift, Psi6Halves, Psi6HalvesObserver, SweepError, ZHalves, ZHalvesObserver, HELFAND_VERSION,
};
use crate::{run_one, RunError, RunLength, RunSpec, RunStart, DEFAULT_SAMPLE_DT_TE};
use helfand_engine::{
    collisions_for, compress, Collision, CompressionPlan, Control, EngineError, Lattice, Limit,
    Observer, ObserverError, ObserverResult, Simulation, Snapshot, State, StopOnFlag, SystemConfig,
};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// `format` of a start file (DIR/starts/start-S.json).
pub const START_FORMAT: &str = "helfand-sweep-start";
/// Its version.
pub const START_VERSION: u32 = 1;

/// `start: auto` branches the states at and above this packing fraction (where
/// [`super::EQUILIBRATE_DENSE_PER_DISK`] begins) and melts a lattice per task below.
pub const BRANCH_FROM_NU: f64 = 0.6;

/// Collisions per disk a branch runs after its fresh velocities before it measures. The
/// velocities of a branch are independent of its siblings' at once; its displacements become
/// independent over this span: measured at N = 400 (VALIDATION.md, "Branched dense states"), two
/// branches' mean-square distance reaches 0.9 of twice one branch's mean-square displacement
/// after ~30 collisions per disk at ν = 0.68 and ~500 at ν = 0.72. Their local structure (the ψ₆
/// field) stays shared at ν = 0.72 however long (as it does between lattice starts).
pub const BRANCH_DECORRELATE_PER_DISK: f64 = 500.0;

/// From this ν on, the summary notes that a branched state's trajectories share their start's
/// local structure (measured at ν = 0.72; the fluid at 0.68 loses it within ~30 collisions per
/// disk).
pub const SHARED_STRUCTURE_FROM_NU: f64 = 0.7;

/// The start job's check phase, after its equilibration: at least this many t_E (64 t_E per
/// half, so each half's Z has a blocking error, ≥ 32 blocks of one t_E)…
pub const START_CHECK_MIN_TE: f64 = 128.0;
/// …and at least this fraction of its equilibration (collisions per disk ≈ t_E).
pub const START_CHECK_FRACTION: f64 = 0.2;

/// `--start compress`: the start job's liquid is melted at this packing fraction (as `helfand eos
/// run`'s default)…
pub const COMPRESS_MELT_NU: f64 = 0.55;
/// …for this many collisions per disk, then compressed to ν by [`helfand_engine::compress`].
pub const COMPRESS_MELT_PER_DISK: f64 = 100.0;

/// How a start job makes the configuration it then equilibrates (tagged by `kind`; absent in a
/// plan or start file: the lattice).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StartRoute {
    /// The state's lattice at ν.
    #[default]
    Lattice,
    /// The lattice at `melt_nu` (its `auto` lattice) run `melt_per_disk` collisions per disk (a
    /// liquid), then compressed to ν ([`helfand_engine::compress`], as `helfand eos run`).
    Compress {
        /// Packing fraction of the liquid.
        melt_nu: f64,
        /// Collisions per disk run at `melt_nu`.
        melt_per_disk: f64,
    },
}

impl StartRoute {
    /// The lattice route (not written into plans and files, which then read as before).
    pub fn is_lattice(&self) -> bool {
        *self == StartRoute::Lattice
    }
}

/// How the states of a grid start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartChoice {
    /// Branch at ν ≥ [`BRANCH_FROM_NU`], a lattice per task below.
    Auto,
    /// Every task melts its own lattice (the plans written before branching).
    Lattice,
    /// Every state branches from one equilibrated start.
    Branch,
    /// As `Auto`, with each start made by compressing an equilibrated liquid
    /// ([`StartRoute::Compress`]) instead of from the lattice at ν.
    Compress,
}

impl StartChoice {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            StartChoice::Auto => "auto",
            StartChoice::Lattice => "lattice",
            StartChoice::Branch => "branch",
            StartChoice::Compress => "compress",
        }
    }

    /// Whether the state at `nu` branches.
    pub fn branches(self, nu: f64) -> bool {
        match self {
            StartChoice::Auto | StartChoice::Compress => nu >= BRANCH_FROM_NU,
            StartChoice::Lattice => false,
            StartChoice::Branch => true,
        }
    }
}

/// The lattice start of a plan that does not say (written before branching).
pub(super) fn lattice_start() -> StartChoice {
    StartChoice::Lattice
}

/// One state's start job: the lattice start, equilibrated once, checked, and written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartJob {
    /// Its index in the plan's `starts` (its file is starts/start-S.json).
    pub index: usize,
    /// Disks.
    pub n: usize,
    /// Packing fraction.
    pub nu: f64,
    /// The lattice it starts from.
    pub lattice: Lattice,
    /// Seed of the lattice start's velocities (the grid's first seed).
    pub seed: u64,
    /// Equilibration, collisions per disk (the state's `auto` or `--equilibrate`).
    pub equilibrate_per_disk: f64,
    /// The check phase after it, t_E ([`start_check_te`]).
    pub check_te: f64,
    /// How its configuration is made before the equilibration.
    #[serde(default, skip_serializing_if = "StartRoute::is_lattice")]
    pub route: StartRoute,
}

/// The check phase of a start job equilibrated for `equilibrate_per_disk` collisions per disk.
pub fn start_check_te(equilibrate_per_disk: f64) -> f64 {
    START_CHECK_MIN_TE
        .max(START_CHECK_FRACTION * equilibrate_per_disk)
        .ceil()
}

impl StartJob {
    /// The engine configuration of the lattice start.
    pub fn config(&self) -> SystemConfig {
        SystemConfig {
            n: self.n,
            nu: self.nu,
            lattice: self.lattice,
            seed: self.seed,
            cells: None,
        }
    }

    /// Its run: equilibration, then the check phase sampled every t_E.
    pub fn spec(&self) -> RunSpec {
        RunSpec::new(
            self.config(),
            self.equilibrate_per_disk,
            RunLength::enskog_times(self.check_te),
            Some(helfand_engine::Interval::EnskogTimes(DEFAULT_SAMPLE_DT_TE)),
        )
    }

    /// Collisions of both phases (a time at one collision per disk per t_E; a compression's
    /// melt counted, its steps not).
    pub fn estimated_collisions(&self) -> f64 {
        let melt = match self.route {
            StartRoute::Lattice => 0.0,
            StartRoute::Compress { melt_per_disk, .. } => melt_per_disk,
        };
        (melt + self.equilibrate_per_disk + self.check_te) * self.n as f64 / 2.0
    }

    /// The configuration its equilibration starts from: `None` for the lattice (the run's own
    /// initial state); for a compression the liquid melted and compressed to ν.
    fn compressed(&self) -> Result<Option<Snapshot>, EngineError> {
        let StartRoute::Compress {
            melt_nu,
            melt_per_disk,
        } = self.route
        else {
            return Ok(None);
        };
        let melt = SystemConfig {
            nu: melt_nu.min(self.nu),
            lattice: super::auto_lattice(self.n, melt_nu.min(self.nu)),
            ..self.config()
        };
        let mut sim: Simulation = Simulation::new(&melt)?;
        sim.advance(
            Limit::Collisions(collisions_for(melt_per_disk, self.n)),
            None,
            &mut (),
        )?;
        let liquid = crate::eos::state_of(&sim);
        let c = compress(&liquid, &CompressionPlan::to(self.nu), &mut ())?;
        Ok(Some(Snapshot {
            time: 0.0,
            collisions: 0,
            box_size: c.state.box_size,
            images: vec![[0, 0]; self.n],
            positions: c.state.positions,
            velocities: c.state.velocities,
        }))
    }

    /// The file name in DIR/starts/.
    pub fn file_name(&self) -> String {
        format!("start-{}.json", self.index)
    }
}

/// How a task starts when it does not melt its own lattice (`Task::start`; tagged by `kind`, so a
/// kind this helfand does not know is refused when the plan is read).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TaskStart {
    /// A branch of the state's start job: its configuration, the task's seed's velocities, the
    /// task's `equilibrate_per_disk` collisions per disk (the decorrelation span), then the
    /// measurement.
    Branch {
        /// The start job (as in the plan's `starts`).
        job: StartJob,
    },
}

impl TaskStart {
    /// The start job it branches from.
    pub fn job(&self) -> &StartJob {
        match self {
            TaskStart::Branch { job } => job,
        }
    }
}

/// A configuration as stored in a start file: [`Snapshot`]'s fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredSnapshot {
    /// Simulated time.
    pub time: f64,
    /// Collisions executed before it.
    pub collisions: u64,
    /// Box sides, σ.
    pub box_size: [f64; 2],
    /// Positions folded into [0, L).
    pub positions: Vec<[f64; 2]>,
    /// Periodic image counters.
    pub images: Vec<[i32; 2]>,
    /// Velocities (a branch replaces them).
    pub velocities: Vec<[f64; 2]>,
}

impl From<&Snapshot> for StoredSnapshot {
    fn from(s: &Snapshot) -> Self {
        StoredSnapshot {
            time: s.time,
            collisions: s.collisions,
            box_size: s.box_size,
            positions: s.positions.clone(),
            images: s.images.clone(),
            velocities: s.velocities.clone(),
        }
    }
}

impl StoredSnapshot {
    /// The engine's snapshot.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            time: self.time,
            collisions: self.collisions,
            box_size: self.box_size,
            positions: self.positions.clone(),
            images: self.images.clone(),
            velocities: self.velocities.clone(),
        }
    }
}

/// FNV-1a (64 bit) over the bits of a configuration: its time, box, positions and images (not the
/// velocities, which a branch replaces). Equal fingerprints: the same configuration bit for bit.
pub fn fingerprint(s: &StoredSnapshot) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(s.time.to_bits());
    eat(s.collisions);
    eat(s.box_size[0].to_bits());
    eat(s.box_size[1].to_bits());
    eat(s.positions.len() as u64);
    for (p, im) in s.positions.iter().zip(&s.images) {
        eat(p[0].to_bits());
        eat(p[1].to_bits());
        eat(im[0] as u32 as u64 | (im[1] as u32 as u64) << 32);
    }
    h
}

/// A made start: DIR/starts/start-S.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartResult {
    /// [`START_FORMAT`].
    pub format: String,
    /// [`START_VERSION`].
    pub version: u32,
    /// The helfand version that wrote it.
    pub helfand_version: String,
    /// The job it was made for (a file of a different job is stale and remade).
    pub job: StartJob,
    /// [`fingerprint`] of `configuration`, as written (a mismatch on reading: the file was edited).
    pub fingerprint: u64,
    /// Z over the halves of the check phase.
    pub z_halves: Option<ZHalves>,
    /// Ψ₆ over the halves of the check phase.
    pub psi6_halves: Option<Psi6Halves>,
    /// [`super::drift_of`] of the check phase (one trajectory).
    pub drift: Option<Drift>,
    /// Collisions of both phases.
    pub total_collisions: u64,
    /// Wall time, s.
    pub wall_seconds: f64,
    /// The configuration at the end of the check phase: what the branches start from.
    pub configuration: StoredSnapshot,
}

/// What a task result records of the start it branched from (small: not the configuration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartRecord {
    /// [`fingerprint`] of the configuration the task branched from.
    pub fingerprint: u64,
    /// The start's check phase: Z halves.
    pub z_halves: Option<ZHalves>,
    /// The start's check phase: Ψ₆ halves.
    pub psi6_halves: Option<Psi6Halves>,
    /// The start's collisions (both phases), not counted in the task's.
    pub collisions: u64,
}

impl StartResult {
    /// What a task branched from it records.
    pub fn record(&self) -> StartRecord {
        StartRecord {
            fingerprint: self.fingerprint,
            z_halves: self.z_halves,
            psi6_halves: self.psi6_halves,
            collisions: self.total_collisions,
        }
    }
}

/// Keeps the state at the end of the run.
#[derive(Default)]
struct EndSnapshot(Option<Snapshot>);

impl Observer for EndSnapshot {
    #[inline]
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        Ok(Control::Continue)
    }
    fn finished(&mut self, state: &State) -> Result<(), ObserverError> {
        self.0 = Some(state.snapshot());
        Ok(())
    }
}

/// Makes a start: the lattice start of `job` equilibrated, its check phase measured, its end
/// configuration kept. `Ok(None)` when `stop` was set before it finished.
pub fn run_start(job: &StartJob, stop: &AtomicBool) -> Result<Option<StartResult>, SweepError> {
    let mut spec = job.spec();
    let mut halves = ZHalvesObserver::new(spec.plan.measure);
    let mut psi6 = Psi6HalvesObserver::new(spec.plan.measure);
    let mut end = EndSnapshot::default();
    let failed = |source: RunError| SweepError::Start {
        start: job.index,
        n: job.n,
        nu: job.nu,
        source,
    };
    if let Some(s) = job.compressed().map_err(|e| failed(e.into()))? {
        spec = spec.starting_from(RunStart::Snapshot(Box::new(s)));
    }
    let report = run_one(
        &spec,
        &mut ((&mut halves, &mut psi6), (&mut end, StopOnFlag::new(stop))),
    )
    .map_err(failed)?;
    if report.interrupted() {
        return Ok(None);
    }
    let configuration = StoredSnapshot::from(
        end.0
            .as_ref()
            .expect("a finished run calls its observers' finished"),
    );
    let z_halves = halves.result();
    let psi6_halves = psi6.result();
    let drift = z_halves.and_then(|z| drift_of_one(z, psi6_halves, job.n));
    Ok(Some(StartResult {
        format: START_FORMAT.into(),
        version: START_VERSION,
        helfand_version: HELFAND_VERSION.into(),
        job: job.clone(),
        fingerprint: fingerprint(&configuration),
        z_halves,
        psi6_halves,
        drift,
        total_collisions: report.total_collisions,
        wall_seconds: report.wall_seconds,
        configuration,
    }))
}

/// [`super::drift_of`] of one trajectory's halves.
pub fn drift_of_one(z: ZHalves, psi6: Option<Psi6Halves>, n: usize) -> Option<Drift> {
    let psi6: Vec<Psi6Halves> = psi6.into_iter().collect();
    super::drift_of(&[z], &psi6, n)
}
