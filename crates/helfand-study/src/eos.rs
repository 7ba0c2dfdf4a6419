//! One state of the equation of state through melting (`helfand eos`), started honestly: a
//! triangular crystal melted at a fluid density, compressed to ν ([`helfand_engine::compress`]),
//! equilibrated (the route from the fluid, [`EosStart::Melt`]), or the perfect triangular crystal
//! at ν in its own 1 : √3/2 box, equilibrated (the strain-free solid branch,
//! [`EosStart::Crystal`]: compressing a fluid past melting makes a polycrystal, whose grain
//! boundaries and strain raise Z by 0.8–1.6 %), then measured in consecutive blocks whose first and second halves must agree
//! (stationarity) in Z and in Ψ₆.
//!
//! Each block is a fresh [`OnlineMeasurements`] over `block_per_disk` collisions per disk, so the
//! blocks are (nearly) independent estimates of Z when a block is much longer than the pressure's
//! correlation time; Z's error is the standard error over the blocks. Ψ₆ (global
//! bond-orientational order) is computed on the configuration at each block's end.

use helfand_analysis::orientational_order;
use helfand_engine::measure::OnlineMeasurements;
use helfand_engine::{
    collisions_for, compress, CompressionPlan, EngineError, EngineOptions, InitialState, Lattice,
    Limit, Measure, Observer, RunPlan, Simulation, SystemConfig,
};
use serde::{Deserialize, Serialize};

/// How a state is started (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EosStart {
    /// The triangular crystal melted at `melt_nu`, compressed to ν: the branch reached from the
    /// fluid (the liquid, the coexistence loop and, past melting, a polycrystal).
    #[default]
    Melt,
    /// The perfect triangular crystal at ν in its 1 : √3/2 box (no melt, no compression): the
    /// strain-free single-crystal solid branch.
    Crystal,
}

impl EosStart {
    /// The name on the command line and in the JSON (`melt`, `crystal`).
    pub fn name(self) -> &'static str {
        match self {
            EosStart::Melt => "melt",
            EosStart::Crystal => "crystal",
        }
    }
}

/// What to run for one state.
#[derive(Debug, Clone, PartialEq)]
pub struct EosSpec {
    pub n: usize,
    pub nu: f64,
    pub seed: u64,
    /// How the state is started; with [`EosStart::Crystal`] `melt_nu` and `melt_per_disk` are
    /// not used.
    pub start: EosStart,
    /// Packing fraction where the triangular start is melted (a stable fluid).
    pub melt_nu: f64,
    /// Collisions per disk run at `melt_nu`.
    pub melt_per_disk: f64,
    /// Collisions per disk run at ν after the compression, before the first block.
    pub equilibrate_per_disk: f64,
    pub blocks: usize,
    pub block_per_disk: f64,
}

/// One measurement block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EosBlock {
    pub z: f64,
    pub p_xx: f64,
    pub p_yy: f64,
    /// Ψ₆ of the configuration at the block's end.
    pub psi6: f64,
}

/// Two halves of a series: their means, the difference and its standard error (from the
/// spread within each half).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Halves {
    pub first: f64,
    pub second: f64,
    pub difference: f64,
    pub difference_stderr: f64,
    /// |difference| ≤ 3 standard errors.
    pub stationary: bool,
}

impl Halves {
    /// `None` with fewer than 4 values (a half needs two for its spread).
    pub fn of(values: &[f64]) -> Option<Halves> {
        if values.len() < 4 {
            return None;
        }
        let (a, b) = values.split_at(values.len() / 2);
        let (ma, ea) = mean_and_error(a);
        let (mb, eb) = mean_and_error(b);
        let se = (ea * ea + eb * eb).sqrt();
        Some(Halves {
            first: ma,
            second: mb,
            difference: mb - ma,
            difference_stderr: se,
            stationary: (mb - ma).abs() <= 3.0 * se,
        })
    }
}

/// Mean and standard error of the mean of values taken as independent.
pub fn mean_and_error(values: &[f64]) -> (f64, f64) {
    let k = values.len() as f64;
    let mean = values.iter().sum::<f64>() / k;
    if values.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    (mean, (var / k).sqrt())
}

/// The result of one state (serialised as `states/nu<ν>.json` by `helfand eos`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EosState {
    pub n: usize,
    pub nu: f64,
    pub seed: u64,
    pub box_size: [f64; 2],
    /// How the state was started (files written before the crystal start have none: `melt`).
    #[serde(default)]
    pub start: EosStart,
    /// Where the start was melted (ν itself, with `melt_per_disk` 0, for a crystal start).
    pub melt_nu: f64,
    pub melt_per_disk: f64,
    /// Ψ₆ after melting (a fluid has Ψ₆ ~ N^-1/2; 1 for a crystal start, which is not melted).
    pub melted_psi6: f64,
    pub compression_steps: u64,
    pub compression_pushes: u64,
    pub compression_per_disk: f64,
    pub equilibrate_per_disk: f64,
    pub block_per_disk: f64,
    pub blocks: Vec<EosBlock>,
    pub z: f64,
    pub z_stderr: f64,
    /// βPσ² = Z ρ σ² with ρ = 4ν/π.
    pub pressure: f64,
    pub pressure_stderr: f64,
    pub psi6: f64,
    pub psi6_stderr: f64,
    pub z_halves: Option<Halves>,
    pub psi6_halves: Option<Halves>,
    /// Mean (P_xx − P_yy)/(P_xx + P_yy)·2 over the blocks: a strained crystal shows it.
    pub anisotropy: f64,
    pub anisotropy_stderr: f64,
    pub wall_seconds: f64,
    pub collisions: u64,
}

/// The state's final configuration (for the structure analysis).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EosConfiguration {
    pub n: usize,
    pub nu: f64,
    pub box_size: [f64; 2],
    pub positions: Vec<[f64; 2]>,
}

/// The references of docs/hard-disk-eos-references.csv (compiled in, so every number printed
/// beside ours is traceable to that file and its citation).
pub static REFERENCES_CSV: &str = include_str!("../../../docs/hard-disk-eos-references.csv");

/// One reference row.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    pub source: String,
    pub method: String,
    pub n: usize,
    pub aspect: String,
    pub nu: f64,
    pub pressure: f64,
    pub stderr: f64,
}

impl Reference {
    /// Whether the reference was measured in the box of `eos run`, the triangular crystal's
    /// 1 : √3/2 (not 1 : 1, nor Li et al.'s N = 870 box, 29 : 30√3/2).
    pub fn in_crystal_box(&self) -> bool {
        self.aspect.contains("sqrt(3)/2") && !self.aspect.contains("30")
    }
}

pub fn references() -> Vec<Reference> {
    REFERENCES_CSV
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("source,") && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Reference {
                source: f[0].into(),
                method: f[1].into(),
                n: f[2].parse().expect("reference n"),
                aspect: f[3].into(),
                nu: f[4].parse().expect("reference nu"),
                pressure: f[5].parse().expect("reference pressure"),
                stderr: f[6].parse().expect("reference stderr"),
            }
        })
        .collect()
}

/// The reference for a state of N disks at ν: the same N (and our box's aspect 1 : √3/2 when
/// there is a choice) if tabulated, else the largest N of the EDMD data, else the N = 870 ECMC
/// fluid below the transition (where the fluid's N dependence is small), else (ν ≥ 0.725, the
/// solid, where nothing is tabulated) Alder, Hoover & Young's high-density fit (n = 0 in the file).
pub fn reference_for(refs: &[Reference], n: usize, nu: f64) -> Option<&Reference> {
    let at: Vec<&Reference> = refs.iter().filter(|r| (r.nu - nu).abs() < 1e-9).collect();
    at.iter()
        .find(|r| r.n == n && r.in_crystal_box())
        .or_else(|| at.iter().find(|r| r.n == n))
        .or_else(|| at.iter().find(|r| r.method == "EDMD"))
        .or_else(|| at.first())
        .copied()
}

/// The ordering of one final configuration (`eos report`): Ψ₆, the g₆ and g(r)-peak envelope
/// fits (η₆ or ξ₆), the sub-box and Voronoi local packing.
#[derive(Debug, Clone, Serialize)]
pub struct Ordering {
    pub nu: f64,
    /// The start of the state whose configuration this is.
    pub start: EosStart,
    pub psi6: f64,
    pub orientational: Option<helfand_analysis::ordering::DecayFits>,
    pub positional: Option<helfand_analysis::ordering::DecayFits>,
    pub sub_boxes: Vec<helfand_analysis::ordering::SubBoxDensities>,
    pub voronoi_packing_mean: f64,
    pub voronoi_packing_std: f64,
}

/// [`Ordering`] of a configuration of a state started by `start`.
pub fn ordering_of(
    c: &EosConfiguration,
    start: EosStart,
) -> Result<Ordering, helfand_analysis::StructureError> {
    use helfand_analysis::ordering::*;
    let order = helfand_analysis::orientational_order(&c.positions, c.box_size)?;
    let pc = helfand_analysis::pair_correlation(&c.positions, c.box_size, &order.psi6, 0.02)?;
    let spacing = lattice_spacing(c.n, c.box_size);
    let local = local_packing(&voronoi_areas(&c.positions, c.box_size)?);
    let (m, sd) = mean_and_error(&local);
    Ok(Ordering {
        nu: c.nu,
        start,
        psi6: order.global_psi6,
        orientational: orientational_decay(&pc, spacing),
        positional: positional_decay(&pc, spacing),
        sub_boxes: sub_box_densities(&c.positions, c.box_size, &[4, 8, 16], 60)?,
        voronoi_packing_mean: m,
        voronoi_packing_std: sd * (local.len() as f64).sqrt(),
    })
}

/// Why a state failed.
#[derive(Debug, thiserror::Error)]
pub enum EosError {
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("structure: {0}")]
    Structure(#[from] helfand_analysis::StructureError),
    #[error("{0}")]
    Spec(String),
}

pub(crate) fn state_of(sim: &Simulation) -> InitialState {
    let s = sim.state().snapshot();
    InitialState {
        box_size: s.box_size,
        positions: s.positions,
        velocities: s.velocities,
    }
}

/// Runs one state (module docs); `observer` sees every collision of every phase (a stop flag).
pub fn run_eos_state<O: Observer>(
    spec: &EosSpec,
    observer: &mut O,
) -> Result<(EosState, EosConfiguration), EosError> {
    let started = std::time::Instant::now();
    if spec.blocks < 4 {
        return Err(EosError::Spec(format!(
            "need at least 4 blocks for the stationarity check, got {}",
            spec.blocks
        )));
    }
    let (melt_nu, melt_per_disk) = match spec.start {
        EosStart::Melt => (spec.melt_nu.min(spec.nu), spec.melt_per_disk),
        EosStart::Crystal => (spec.nu, 0.0),
    };
    let config = SystemConfig {
        n: spec.n,
        nu: melt_nu,
        lattice: Lattice::Triangular,
        seed: spec.seed,
        cells: None,
    };
    let mut collisions = 0u64;
    let mut sim = Simulation::new(&config)?;
    sim.advance(
        Limit::Collisions(collisions_for(melt_per_disk, spec.n)),
        None,
        observer,
    )?;
    collisions += sim.state().collisions();
    let melted = state_of(&sim);
    let melted_psi6 = orientational_order(&melted.positions, melted.box_size)?.global_psi6;
    let (mut sim, compression) = match spec.start {
        EosStart::Melt => {
            let compressed = compress(&melted, &CompressionPlan::to(spec.nu), observer)?;
            collisions += compressed.collisions;
            let sim = Simulation::from_state(&compressed.state, EngineOptions::default())?;
            (
                sim,
                (compressed.steps, compressed.pushes, compressed.collisions),
            )
        }
        EosStart::Crystal => (sim, (0, 0, 0)),
    };
    sim.advance(
        Limit::Collisions(collisions_for(spec.equilibrate_per_disk, spec.n)),
        None,
        observer,
    )?;
    let mut blocks = Vec::with_capacity(spec.blocks);
    let t_e = helfand_engine::theory::Enskog::henderson(spec.nu).mean_free_time;
    for _ in 0..spec.blocks {
        let mut m = OnlineMeasurements::new(spec.nu);
        let plan = RunPlan {
            equilibrate_collisions: 0,
            measure: Measure::Collisions(collisions_for(spec.block_per_disk, spec.n)),
            sample_dt: Some(10.0 * t_e),
        };
        let outcome = helfand_engine::run(&mut sim, &plan, &mut (&mut m, &mut *observer))?;
        if outcome.stopped_early {
            return Err(EosError::Spec(format!(
                "stopped at nu = {} after {} of {} blocks",
                spec.nu,
                blocks.len(),
                spec.blocks
            )));
        }
        let r = m.report(sim.state());
        let s = sim.state().snapshot();
        let psi6 = orientational_order(&s.positions, s.box_size)?.global_psi6;
        blocks.push(EosBlock {
            z: r.z_virial,
            p_xx: r.pressure_tensor[0],
            p_yy: r.pressure_tensor[1],
            psi6,
        });
    }
    collisions += sim.state().collisions();
    let zs: Vec<f64> = blocks.iter().map(|b| b.z).collect();
    let psis: Vec<f64> = blocks.iter().map(|b| b.psi6).collect();
    let anis: Vec<f64> = blocks
        .iter()
        .map(|b| 2.0 * (b.p_xx - b.p_yy) / (b.p_xx + b.p_yy))
        .collect();
    let (z, z_stderr) = mean_and_error(&zs);
    let (psi6, psi6_stderr) = mean_and_error(&psis);
    let (anisotropy, anisotropy_stderr) = mean_and_error(&anis);
    let rho = 4.0 * spec.nu / std::f64::consts::PI;
    let end = sim.state().snapshot();
    Ok((
        EosState {
            n: spec.n,
            nu: spec.nu,
            seed: spec.seed,
            box_size: end.box_size,
            start: spec.start,
            melt_nu,
            melt_per_disk,
            melted_psi6,
            compression_steps: compression.0,
            compression_pushes: compression.1,
            compression_per_disk: 2.0 * compression.2 as f64 / spec.n as f64,
            equilibrate_per_disk: spec.equilibrate_per_disk,
            block_per_disk: spec.block_per_disk,
            z_halves: Halves::of(&zs),
            psi6_halves: Halves::of(&psis),
            blocks,
            z,
            z_stderr,
            pressure: z * rho,
            pressure_stderr: z_stderr * rho,
            psi6,
            psi6_stderr,
            anisotropy,
            anisotropy_stderr,
            wall_seconds: started.elapsed().as_secs_f64(),
            collisions,
        },
        EosConfiguration {
            n: spec.n,
            nu: spec.nu,
            box_size: end.box_size,
            positions: end.positions,
        },
    ))
}

/// The file of one state in an `eos` directory: `DIR/SUB/nuX.XXXX.json` for a melted start and
/// `DIR/SUB/crystal-nuX.XXXX.json` for a crystal start (so one folder holds both branches at one
/// ν), where `SUB` is `states` (the measured state) or `configurations` (its final
/// configuration). The one definition of that layout, for `eos run`, `eos report` and `eos view`.
pub fn state_file(
    dir: &std::path::Path,
    sub: &str,
    nu: f64,
    start: EosStart,
) -> std::path::PathBuf {
    let prefix = match start {
        EosStart::Melt => "",
        EosStart::Crystal => "crystal-",
    };
    dir.join(sub).join(format!("{prefix}nu{nu:.4}.json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_flag_a_drift_and_pass_a_flat_series() {
        let flat = [1.0, 1.1, 0.9, 1.0, 1.05, 0.95, 1.0, 1.0];
        assert!(Halves::of(&flat).unwrap().stationary);
        let drift = [1.0, 1.1, 0.9, 1.0, 2.0, 2.1, 1.9, 2.0];
        let h = Halves::of(&drift).unwrap();
        assert!(!h.stationary && (h.difference - 1.0).abs() < 1e-12, "{h:?}");
        assert!(Halves::of(&[1.0, 2.0, 3.0]).is_none());
    }

    #[test]
    fn a_small_fluid_state_is_stationary_and_on_the_fluid_branch() {
        // N = 400 at ν = 0.60, seed 5: Henderson's Z = (1 + ν²/8)/(1 − ν)² is within 1.5 % there
        let spec = EosSpec {
            n: 400,
            nu: 0.60,
            seed: 5,
            start: EosStart::Melt,
            melt_nu: 0.50,
            melt_per_disk: 20.0,
            equilibrate_per_disk: 50.0,
            blocks: 8,
            block_per_disk: 50.0,
        };
        let (s, c) = run_eos_state(&spec, &mut ()).unwrap();
        let henderson = (1.0 + 0.36 / 8.0) / 0.16;
        assert!((s.z / henderson - 1.0).abs() < 0.03, "seed 5: {s:?}");
        assert!(s.z_stderr > 0.0 && s.z_stderr < 0.05 * s.z, "{s:?}");
        assert!(s.psi6 < 0.3, "a fluid: Psi6 = {}", s.psi6);
        assert_eq!(c.positions.len(), 400);
        assert!((c.nu - 0.60).abs() < 1e-15);
        assert!(s.compression_steps > 0);
        assert_eq!(s.start, EosStart::Melt);
    }

    #[test]
    fn a_crystal_start_stays_an_unstrained_single_crystal_on_the_solid_branch() {
        // N = 400 (20 × 20 in the 1 : √3/2 box) at ν = 0.76, seed 7: a perfect crystal, not
        // melted or compressed; Alder, Hoover & Young's high-density fit gives Z = 12.377 there
        // (docs/hard-disk-eos-references.csv); a melted-and-compressed polycrystal lies 1–3 %
        // above it, a strained box shows P_xx ≠ P_yy.
        let spec = EosSpec {
            n: 400,
            nu: 0.76,
            seed: 7,
            start: EosStart::Crystal,
            melt_nu: 0.50,
            melt_per_disk: 20.0,
            equilibrate_per_disk: 100.0,
            blocks: 8,
            block_per_disk: 200.0,
        };
        let (s, _) = run_eos_state(&spec, &mut ()).unwrap();
        let alpha = std::f64::consts::PI / (2.0 * 3f64.sqrt()) / 0.76 - 1.0;
        let z_ahy = 2.0 / alpha + 1.90 + 0.67 * alpha;
        assert!(
            (s.z / z_ahy - 1.0).abs() < 0.01,
            "seed 7: Z {} against {z_ahy}",
            s.z
        );
        assert!(s.psi6 > 0.8, "seed 7: Psi6 = {}", s.psi6);
        assert!(
            s.anisotropy.abs() < 4.0 * s.anisotropy_stderr.max(1e-3),
            "seed 7: anisotropy {} ± {}",
            s.anisotropy,
            s.anisotropy_stderr
        );
        assert_eq!((s.compression_steps, s.melt_per_disk), (0, 0.0));
        assert_eq!((s.start, s.melt_nu), (EosStart::Crystal, 0.76));
        assert!((s.box_size[1] / s.box_size[0] - 3f64.sqrt() / 2.0).abs() < 1e-12);
    }
}
