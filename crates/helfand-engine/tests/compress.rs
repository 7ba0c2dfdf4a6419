//! The compression route: a melted lattice compressed to a dense fluid state is a valid state at
//! exactly the target density, with the kinetic energy the dynamics conserves, and after
//! equilibration it has the equation of state of a state reached without compressing.

use helfand_engine::measure::OnlineMeasurements;
use helfand_engine::{
    collisions_for, compress, run, CompressionPlan, EngineOptions, InitialState, Lattice, Limit,
    Measure, RunPlan, Simulation, SystemConfig,
};

/// A lattice of `n` disks at `nu` run for `per_disk` collisions per disk, as a state.
fn melted(n: usize, nu: f64, seed: u64, per_disk: f64) -> InitialState {
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Square,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    sim.advance(
        Limit::Collisions(collisions_for(per_disk, n)),
        None,
        &mut (),
    )
    .unwrap();
    let s = sim.state().snapshot();
    InitialState {
        box_size: s.box_size,
        positions: s.positions,
        velocities: s.velocities,
    }
}

/// Z with its blocking error after equilibrating a state.
fn z_of(state: &InitialState, equilibrate_per_disk: f64, measure_per_disk: f64) -> (f64, f64) {
    let n = state.positions.len();
    let mut sim: Simulation = Simulation::from_state(state, EngineOptions::default()).unwrap();
    let nu = sim.state().packing_fraction();
    let mut m = OnlineMeasurements::new(nu);
    let plan = RunPlan {
        equilibrate_collisions: collisions_for(equilibrate_per_disk, n),
        measure: Measure::Collisions(collisions_for(measure_per_disk, n)),
        sample_dt: Some(1.0),
    };
    run(&mut sim, &plan, &mut m).unwrap();
    let r = m.report(sim.state());
    (r.z_virial, r.z_virial_stderr.unwrap())
}

#[test]
fn compression_reaches_the_target_exactly_with_no_overlap_and_energy_kept() {
    let (n, seed) = (1024, 7);
    let start = melted(n, 0.55, seed, 20.0);
    let energy = |s: &InitialState| {
        s.velocities
            .iter()
            .map(|v| 0.5 * (v[0] * v[0] + v[1] * v[1]))
            .sum::<f64>()
    };
    let target = 0.71;
    let c = compress(&start, &CompressionPlan::to(target), &mut ()).unwrap();
    eprintln!(
        "seed {seed}: {} steps, {} pushes, {} collisions, t = {}",
        c.steps, c.pushes, c.collisions, c.time
    );
    assert!((c.nu / target - 1.0).abs() < 1e-12, "nu = {}", c.nu);
    let [lx, ly] = c.state.box_size;
    assert!(
        (lx / ly - start.box_size[0] / start.box_size[1]).abs() < 1e-12,
        "aspect ratio changed"
    );
    // ln(L0/L) / strain per step steps, rounded up
    let expected_steps = ((0.5 * (target / 0.55f64).ln()) / 1e-3).ceil() as u64;
    assert!(c.steps.abs_diff(expected_steps) <= 1, "{} steps", c.steps);
    assert!(
        c.pushes > 0,
        "a 1e-3 strain at nu > 0.55 must create overlaps"
    );
    // the engine accepts it (it refuses overlaps), and no pair is closer than sigma
    let sim: Simulation = Simulation::from_state(&c.state, EngineOptions::default()).unwrap();
    let (d, i, j) = sim.state().closest_pair();
    assert!(d >= 1.0 - 1e-12, "disks {i} and {j} at {d}");
    let (e0, e1) = (energy(&start), energy(&c.state));
    assert!((e1 / e0 - 1.0).abs() < 1e-10, "energy {e0} -> {e1}");
    let p: [f64; 2] = c
        .state
        .velocities
        .iter()
        .fold([0.0; 2], |a, v| [a[0] + v[0], a[1] + v[1]]);
    assert!(p[0].abs() < 1e-9 && p[1].abs() < 1e-9, "momentum {p:?}");
}

#[test]
fn a_compressed_fluid_has_the_equation_of_state_of_an_uncompressed_one() {
    // nu = 0.66: a fluid that relaxes in tens of collisions per disk, so the reference is a
    // square start melted there directly
    let (n, nu) = (1024, 0.66);
    let compressed = compress(
        &melted(n, 0.50, 11, 20.0),
        &CompressionPlan::to(nu),
        &mut (),
    )
    .unwrap()
    .state;
    let direct = melted(n, nu, 12, 100.0);
    let (zc, ec) = z_of(&compressed, 50.0, 400.0);
    let (zd, ed) = z_of(&direct, 50.0, 400.0);
    let combined = (ec * ec + ed * ed).sqrt();
    eprintln!("seeds 11/12: compressed Z = {zc:.4} ± {ec:.4}, direct {zd:.4} ± {ed:.4}");
    assert!(
        (zc - zd).abs() < 4.0 * combined,
        "compressed {zc} ± {ec} vs direct {zd} ± {ed}"
    );
    // and both are the dense fluid: within 5 % of Henderson's equation of state
    // Z = (1 + ν²/8)/(1 − ν)² (9.12 at 0.66, ~2 % high there), far from a solid or dilute value
    let henderson = (1.0 + nu * nu / 8.0) / ((1.0 - nu) * (1.0 - nu));
    assert!(
        (zc / henderson - 1.0).abs() < 0.05,
        "Z = {zc} vs Henderson {henderson}"
    );
}

#[test]
fn compression_refuses_to_expand_or_to_pass_close_packing() {
    let start = melted(256, 0.5, 3, 5.0);
    for target in [0.4, 0.91, f64::NAN] {
        let e = compress(&start, &CompressionPlan::to(target), &mut ()).unwrap_err();
        assert!(e.to_string().contains("target_nu"), "{target}: {e}");
    }
    let mut plan = CompressionPlan::to(0.6);
    plan.max_strain = 0.0;
    assert!(compress(&start, &plan, &mut ()).is_err());
}
