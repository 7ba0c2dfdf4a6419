//! The triangular start is an unstrained crystal: isotropic pressure on the free-volume solid
//! branch, and it melts to the fluid's equation of state where the fluid is stable.

use helfand_engine::measure::{Measurements, OnlineMeasurements};
use helfand_engine::theory::NU_MAX;
use helfand_engine::{collisions_for, run, Lattice, Measure, RunPlan, Simulation, SystemConfig};

/// Free-volume solid branch (Alder, Hoover & Young 1968): Z = 2/α + 1.90 + 0.67 α,
/// α = ν_cp/ν − 1.
fn z_free_volume(nu: f64) -> f64 {
    let alpha = NU_MAX / nu - 1.0;
    2.0 / alpha + 1.90 + 0.67 * alpha
}

/// Mean and standard error of the mean of independent values.
fn mean_and_error(values: &[f64]) -> (f64, f64) {
    let k = values.len() as f64;
    let mean = values.iter().sum::<f64>() / k;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    (mean, (var / k).sqrt())
}

/// Consecutive measurement blocks of one trajectory after `equilibrate_per_disk` collisions per
/// disk: each block a fresh [`OnlineMeasurements`], so each gives its own pressure tensor. The
/// engine's measurements carry an error bar for Z only; per-component error bars come from the
/// spread over these blocks (each many Enskog times long, so they are close to independent).
fn blocks(
    n: usize,
    nu: f64,
    lattice: Lattice,
    seed: u64,
    equilibrate_per_disk: f64,
    blocks: usize,
    per_disk_block: f64,
) -> Vec<Measurements> {
    let config = SystemConfig {
        n,
        nu,
        lattice,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let mut out = Vec::with_capacity(blocks);
    for k in 0..blocks {
        let mut m = OnlineMeasurements::new(nu);
        let plan = RunPlan {
            equilibrate_collisions: if k == 0 {
                collisions_for(equilibrate_per_disk, n)
            } else {
                0
            },
            measure: Measure::Collisions(collisions_for(per_disk_block, n)),
            sample_dt: Some(m.report(sim.state()).enskog.mean_free_time),
        };
        run(&mut sim, &plan, &mut m).unwrap();
        out.push(m.report(sim.state()));
    }
    out
}

struct CrystalPressure {
    z: (f64, f64),
    p_xx: (f64, f64),
    p_yy: (f64, f64),
    anisotropy: (f64, f64),
}

fn crystal_pressure(
    n: usize,
    nu: f64,
    seed: u64,
    k: usize,
    per_disk_block: f64,
) -> CrystalPressure {
    let b = blocks(n, nu, Lattice::Triangular, seed, 50.0, k, per_disk_block);
    let of =
        |f: &dyn Fn(&Measurements) -> f64| mean_and_error(&b.iter().map(f).collect::<Vec<_>>());
    CrystalPressure {
        z: of(&|m| m.z_virial),
        p_xx: of(&|m| m.pressure_tensor[0]),
        p_yy: of(&|m| m.pressure_tensor[1]),
        anisotropy: of(&|m| m.pressure_tensor[0] - m.pressure_tensor[1]),
    }
}

/// P_xx and P_yy agree within 3 standard errors of their difference (from the blocks), and Z is
/// within 1 % of the free-volume branch.
fn check_crystal(n: usize, nu: f64, seed: u64, k: usize, per_disk_block: f64) {
    let c = crystal_pressure(n, nu, seed, k, per_disk_block);
    let reference = z_free_volume(nu);
    let msg = format!(
        "N = {n}, nu = {nu}, seed {seed}, {k} blocks of {per_disk_block} collisions per disk: \
         Z = {:.4} ± {:.4} (free volume {reference:.4}), P_xx = {:.4} ± {:.4}, \
         P_yy = {:.4} ± {:.4}, P_xx − P_yy = {:.4} ± {:.4}",
        c.z.0, c.z.1, c.p_xx.0, c.p_xx.1, c.p_yy.0, c.p_yy.1, c.anisotropy.0, c.anisotropy.1
    );
    eprintln!("{msg}");
    assert!(
        c.anisotropy.0.abs() <= 3.0 * c.anisotropy.1,
        "{msg}: anisotropic"
    );
    assert!(
        (c.z.0 / reference - 1.0).abs() <= 0.01,
        "{msg}: off the solid branch"
    );
}

#[test]
fn crystal_pressure_is_isotropic_and_on_the_solid_branch() {
    check_crystal(1020, 0.85, 61, 16, 40.0);
    check_crystal(1020, 0.80, 62, 16, 40.0);
}

#[test]
#[ignore = "long validation; run with: cargo test --release -p helfand-engine --test crystal -- --ignored --nocapture"]
fn crystal_pressure_long() {
    check_crystal(4096, 0.85, 71, 32, 100.0);
    check_crystal(4096, 0.80, 72, 32, 100.0);
}

/// At ν = 0.65 (fluid) the triangular crystal melts: after equilibration its Z equals a square
/// start's within 3 combined standard errors. (The second half of the criterion, Ψ₆ < 0.1,
/// needs the structure analysis and is not checked here.)
fn check_melting(n: usize, equilibrate_per_disk: f64, k: usize, per_disk_block: f64) {
    let nu = 0.65;
    let z = |lattice, seed| {
        let b = blocks(
            n,
            nu,
            lattice,
            seed,
            equilibrate_per_disk,
            k,
            per_disk_block,
        );
        mean_and_error(&b.iter().map(|m| m.z_virial).collect::<Vec<_>>())
    };
    let (tri, tri_se) = z(Lattice::Triangular, 81);
    let (sq, sq_se) = z(Lattice::Square, 82);
    let combined = (tri_se * tri_se + sq_se * sq_se).sqrt();
    let msg = format!(
        "N = {n}, nu = {nu}: triangular start Z = {tri:.4} ± {tri_se:.4}, square start Z = {sq:.4} ± {sq_se:.4}"
    );
    eprintln!("{msg}");
    assert!((tri - sq).abs() <= 3.0 * combined, "{msg}");
}

#[test]
fn triangular_start_melts_to_the_fluid_at_nu_065() {
    check_melting(1020, 400.0, 16, 50.0);
}

#[test]
#[ignore = "long validation; run with: cargo test --release -p helfand-engine --test crystal -- --ignored --nocapture"]
fn triangular_start_melts_long() {
    check_melting(4096, 1000.0, 32, 100.0);
}
