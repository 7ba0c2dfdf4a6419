//! Equation of state and collision rate against accurate references (docs/physics-notes.md).

use helfand_engine::measure::{Measurements, OnlineMeasurements};
use helfand_engine::{collisions_for, run, Lattice, Measure, RunPlan, Simulation, SystemConfig};

fn measure(n: usize, nu: f64, seed: u64, per_disk: f64) -> Measurements {
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Square,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let mut m = OnlineMeasurements::new(nu);
    let plan = RunPlan {
        equilibrate_collisions: collisions_for(100.0, n),
        measure: Measure::Collisions(collisions_for(per_disk, n)),
        sample_dt: Some(m.report(sim.state()).enskog.mean_free_time),
    };
    run(&mut sim, &plan, &mut m).unwrap();
    m.report(sim.state())
}

/// Z within 3 standard errors + 0.2 % of the reference, standard error ≤ 0.3 %, and the virial
/// and collision-rate routes agreeing within 3 standard errors of their difference.
fn check_z(n: usize, nu: f64, reference: f64, seed: u64, per_disk: f64) {
    let m = measure(n, nu, seed, per_disk);
    let se = m.z_virial_stderr.expect("long enough for an error bar");
    let msg = format!("N = {n}, nu = {nu}, seed {seed}: Z = {} ± {se}", m.z_virial);
    eprintln!("{msg}; Z from collision rate {}", m.z_from_collision_rate);
    assert!(se <= 0.003 * reference, "{msg}: error bar too large");
    assert!(
        (m.z_virial - reference).abs() <= 3.0 * se + 0.002 * reference,
        "{msg}, reference {reference}"
    );
    let de = m.z_difference_stderr.unwrap();
    assert!(
        (m.z_virial - m.z_from_collision_rate).abs() <= 3.0 * de,
        "{msg}: collision-rate route gives {} (difference error {de})",
        m.z_from_collision_rate
    );
}

#[test]
fn equation_of_state_quick() {
    check_z(1024, 0.3, 2.0633, 31, 400.0);
    check_z(1024, 0.5, 4.106, 32, 400.0);
}

#[test]
#[ignore = "long validation; run with: cargo test --release -p helfand-engine --test physics -- --ignored"]
fn equation_of_state_long() {
    check_z(4096, 0.3, 2.0633, 41, 3000.0);
    check_z(4096, 0.5, 4.106, 42, 3000.0);
}

#[test]
fn dilute_collision_rate_matches_enskog() {
    let seed = 51;
    let m = measure(1000, 0.01, seed, 200.0);
    let ratio = m.collision_rate_per_disk / m.enskog.collision_rate_per_disk;
    assert!(
        (ratio - 1.0).abs() < 0.02,
        "seed {seed}: omega/omega_E = {ratio}"
    );
}
