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

/// The soak run of issue 11: 10⁹ collisions in a commensurate triangular crystal at ν = 0.85 and
/// in the fluid at ν = 0.70, no pair closer than 1 − 1e-9 σ at any of ~1000 checks, every
/// collision at contact within 1e-9 σ, |ΔE/E| < 1e-9. About 6 minutes each on one core; the
/// figures go into VALIDATION.md ("Soak run"). Prints one line per state.
fn soak(n: usize, nu: f64, lattice: Lattice, seed: u64, collisions: u64) {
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
    let t_e = Enskog::henderson(nu).mean_free_time;
    let per_disk = 2.0 * collisions as f64 / n as f64;
    let plan = RunPlan {
        equilibrate_collisions: 0,
        measure: Measure::Collisions(collisions),
        sample_dt: Some(t_e * per_disk / 1000.0),
    };
    let wall = std::time::Instant::now();
    run(&mut sim, &plan, &mut checker).unwrap();
    let seconds = wall.elapsed().as_secs_f64();
    let s = sim.state();
    let drift = (s.kinetic_energy() - e0) / e0;
    let p = s.momentum();
    eprintln!(
        "soak N = {n}, nu = {nu}, {lattice}, seed {seed}: {} collisions, t = {} ({} t_E), \
         dE/E = {drift:e}, |P| = {:e}, closest pair {} ({} checks, 1 - d = {:e}), worst contact \
         error {:e}, {seconds:.0} s, {:.2} M collisions/s",
        s.collisions(),
        s.time(),
        s.time() / t_e,
        p[0].hypot(p[1]),
        checker.closest_pair,
        checker.samples,
        1.0 - checker.closest_pair,
        checker.worst_contact_error,
        s.collisions() as f64 / seconds / 1e6,
    );
    assert_eq!(s.collisions(), collisions);
    assert!(drift.abs() < 1e-9, "energy drift {drift:e}");
    assert!(checker.samples >= 500, "only {} checks", checker.samples);
    assert!(
        checker.closest_pair >= 1.0 - 1e-9,
        "closest pair {}",
        checker.closest_pair
    );
    assert!(
        checker.worst_contact_error < 1e-9,
        "contact error {}",
        checker.worst_contact_error
    );
}

#[test]
#[ignore = "soak, ~6 min: cargo test --release -p helfand-engine --test conservation soak_nu_085 -- --ignored --nocapture"]
fn soak_nu_085_crystal() {
    // 64 × 64 cells: the commensurate triangular crystal of N = 4096
    soak(4096, 0.85, Lattice::Triangular, 11, 1_000_000_000);
}

#[test]
#[ignore = "soak, ~6 min: cargo test --release -p helfand-engine --test conservation soak_nu_070 -- --ignored --nocapture"]
fn soak_nu_070_fluid() {
    soak(4096, 0.70, Lattice::Square, 12, 1_000_000_000);
}
