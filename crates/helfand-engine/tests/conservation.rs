//! Long runs conserve energy and momentum, and no two disks ever overlap.

mod common;

use common::ContactChecker;
use helfand_engine::{run, theory::Enskog, Lattice, Measure, RunPlan, Simulation, SystemConfig};

fn check(nu: f64, lattice: Lattice, seed: u64) {
    let config = SystemConfig {
        n: 1000,
        nu,
        lattice,
        seed,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let e0 = sim.state().kinetic_energy();
    let mut checker = ContactChecker::default();
    // about 200 overlap checks spread over the run
    let t_e = Enskog::henderson(nu).mean_free_time;
    let plan = RunPlan {
        equilibrate_collisions: 0,
        measure: Measure::Collisions(1_000_000),
        sample_dt: Some(t_e * 2000.0 / 200.0),
    };
    run(&mut sim, &plan, &mut checker).unwrap();
    let s = sim.state();
    let drift = ((s.kinetic_energy() - e0) / e0).abs();
    let p = s.momentum();
    let msg = format!("nu = {nu}, {lattice}, seed {seed}");
    assert_eq!(s.collisions(), 1_000_000, "{msg}");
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
    check(0.5, Lattice::Square, 3);
}

#[test]
fn million_collisions_near_close_packing() {
    check(0.85, Lattice::Triangular, 4);
}

#[test]
fn no_overlap_at_nu_089() {
    let config = SystemConfig {
        n: 780,
        nu: 0.89,
        lattice: Lattice::Triangular,
        seed: 5,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let mut checker = ContactChecker::default();
    let plan = RunPlan {
        equilibrate_collisions: 0,
        measure: Measure::Collisions(300_000),
        sample_dt: Some(Enskog::henderson(0.89).mean_free_time),
    };
    run(&mut sim, &plan, &mut checker).unwrap();
    assert!(
        checker.closest_pair >= 1.0 - 1e-9,
        "seed 5: closest pair {}",
        checker.closest_pair
    );
    assert!(
        checker.worst_contact_error < 1e-9,
        "seed 5: {}",
        checker.worst_contact_error
    );
}
