//! Long runs conserve energy and momentum, and no two disks ever overlap.

mod common;

use common::ContactChecker;
use helfand_engine::{run, theory::Enskog, Lattice, Measure, RunPlan, Simulation, SystemConfig};

/// Runs `collisions` collisions of N disks and checks conservation, contact at every collision
/// and, about 200 times along the run, that no pair overlaps.
fn check(n: usize, nu: f64, lattice: Lattice, seed: u64, collisions: u64) {
    let config = SystemConfig {
        n,
        nu,
        lattice,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let e0 = sim.state().kinetic_energy();
    let mut checker = ContactChecker::default();
    // the run lasts about (collisions per disk) t_E; about 200 overlap checks spread over it
    let t_e = Enskog::henderson(nu).mean_free_time;
    let per_disk = 2.0 * collisions as f64 / n as f64;
    let plan = RunPlan {
        equilibrate_collisions: 0,
        measure: Measure::Collisions(collisions),
        sample_dt: Some(t_e * per_disk / 200.0),
    };
    run(&mut sim, &plan, &mut checker).unwrap();
    let s = sim.state();
    let drift = ((s.kinetic_energy() - e0) / e0).abs();
    let p = s.momentum();
    let msg = format!("N = {n}, nu = {nu}, {lattice}, seed {seed}");
    assert_eq!(s.collisions(), collisions, "{msg}");
    assert!(drift < 1e-10, "{msg}: energy drift {drift:e}");
    assert!(p[0].hypot(p[1]) < 1e-12, "{msg}: momentum {p:?}");
    assert!(
        checker.samples >= 100,
        "{msg}: only {} overlap checks",
        checker.samples
    );
    assert!(
        checker.closest_pair >= 1.0 - 1e-9,
        "{msg}: closest pair {}",
        checker.closest_pair
    );
    assert!(
        checker.worst_contact_error < 1e-9,
        "{msg}: contact error {}",
        checker.worst_contact_error
    );
}

#[test]
fn million_collisions_at_half_packing() {
    check(1000, 0.5, Lattice::Square, 3, 1_000_000);
}

#[test]
fn million_collisions_near_close_packing() {
    check(1000, 0.85, Lattice::Triangular, 4, 1_000_000);
}

#[test]
fn no_overlap_at_nu_089() {
    check(780, 0.89, Lattice::Triangular, 5, 300_000);
}
