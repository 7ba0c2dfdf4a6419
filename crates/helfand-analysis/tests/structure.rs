//! Structure analysis against known answers: perfect lattices and an equilibrium liquid.

use helfand_analysis::{
    analyse_structure, delaunay_neighbours, psi6, ConfigurationReplay, PairCorrelation,
    StructureError, StructureOptions,
};
use helfand_engine::{
    run, Collision, Lattice, Measure, MeasurementTape, RunPlan, Simulation, SystemConfig,
};
use std::f64::consts::PI;

/// A perfect triangular lattice of n_x × n_y sites (n_y even), spacing `a`, in the box it fits
/// exactly: L = (n_x a, n_y a √3/2). Shifted off the box edges by `offset`.
fn triangular(nx: usize, ny: usize, a: f64, offset: [f64; 2]) -> (Vec<[f64; 2]>, [f64; 2]) {
    let h = a * 3f64.sqrt() / 2.0;
    let mut p = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let x = (i as f64 + 0.5 * (j % 2) as f64) * a + offset[0];
            let y = j as f64 * h + offset[1];
            p.push([x, y]);
        }
    }
    (p, [nx as f64 * a, ny as f64 * h])
}

#[test]
fn triangular_lattice_is_perfectly_six_fold_with_g6_one_at_every_lattice_distance() {
    // ν = N π/4 / A = π/(2√3 a²) = 0.72 for a = 1.1225
    let (positions, box_size) = triangular(12, 14, 1.1225, [0.0, 0.0]);
    let s = analyse_structure(&positions, box_size, &StructureOptions::default()).unwrap();
    assert_eq!(s.six_fold_fraction, 1.0);
    assert!((s.global_psi6 - 1.0).abs() < 1e-12);
    for p in &s.psi6 {
        assert!((p.norm() - 1.0).abs() < 1e-12, "|ψ₆| = {}", p.norm());
    }
    assert_eq!(
        *s.psi6_abs_histogram.last().unwrap(),
        positions.len() as u64
    );
    let pc = &s.pair_correlation;
    let a = 1.1225;
    // shells at a, √3 a, 2a, √7 a, 3a: occupied bins there, g₆ = 1 in every occupied bin
    for d in [1.0, 3f64.sqrt(), 2.0, 7f64.sqrt(), 3.0] {
        let k = ((d * a) / pc.bin_width) as usize;
        assert!(pc.pairs[k] > 0, "no pairs at {} a", d);
    }
    for k in 0..pc.r.len() {
        if pc.pairs[k] > 0 {
            assert!(
                (pc.g6[k] - 1.0).abs() < 1e-12,
                "g₆({}) = {}",
                pc.r[k],
                pc.g6[k]
            );
        }
    }
    // nothing closer than a; first shell: 6 neighbours per disk, N·6/2 pairs
    let first = (a / pc.bin_width) as usize;
    assert!(pc.pairs[..first].iter().all(|&c| c == 0));
    assert_eq!(pc.pairs[first], positions.len() as u64 * 3);
    let (r_peak, _) = pc.first_peak().unwrap();
    assert!((r_peak - a).abs() <= pc.bin_width);
}

#[test]
fn every_disk_gets_its_neighbours_across_the_seam() {
    // lattice rows on the box edges (offset 0) and shifted by half a spacing: in both cases the
    // disks along x = 0 and y = 0 must see their 6 neighbours, some through the periodic images
    for offset in [[0.0, 0.0], [0.56, 0.3], [1.0, 0.9]] {
        let (positions, box_size) = triangular(8, 10, 1.2, offset);
        let positions: Vec<[f64; 2]> = positions
            .iter()
            .map(|p| [p[0].rem_euclid(box_size[0]), p[1].rem_euclid(box_size[1])])
            .collect();
        let nb = delaunay_neighbours(&positions, box_size).unwrap();
        let mut across = 0;
        for (i, bonds) in nb.iter().enumerate() {
            assert_eq!(bonds.len(), 6, "disk {i} at {:?}", positions[i]);
            for b in bonds {
                assert!(
                    (b.vector.norm() - 1.2).abs() < 1e-9,
                    "bond {}",
                    b.vector.norm()
                );
                let raw = [
                    positions[b.disk][0] - positions[i][0],
                    positions[b.disk][1] - positions[i][1],
                ];
                if (raw[0] - b.vector.x).abs() > 1.0 || (raw[1] - b.vector.y).abs() > 1.0 {
                    across += 1;
                }
            }
        }
        // 8 columns × 2 seams-crossing bonds per row edge disk and more: at least one per edge disk
        assert!(across >= 2 * (8 + 10), "{across} bonds across the seam");
        for p in psi6(&nb) {
            assert!((p.norm() - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn square_lattice_has_psi6_zero() {
    // Voronoi cells of a perfect square lattice are squares: 4 neighbours, ψ₆ = (1 − 1 + 1 − 1)/4
    let a = 1.2;
    let positions: Vec<[f64; 2]> = (0..100)
        .map(|k| [a * (k % 10) as f64, a * (k / 10) as f64])
        .collect();
    let s = analyse_structure(
        &positions,
        [10.0 * a, 10.0 * a],
        &StructureOptions::default(),
    )
    .unwrap();
    assert_eq!(s.mean_coordination, 4.0);
    assert_eq!(s.six_fold_fraction, 0.0);
    for p in &s.psi6 {
        assert!(p.norm() < 1e-12, "ψ₆ = {p}");
    }
    assert!(s.global_psi6 < 1e-12);
    assert_eq!(s.psi6_abs_histogram[0], 100);
}

/// The tape's configurations every `every` from the start, through [`ConfigurationReplay`].
fn configurations(tape: &MeasurementTape, every: f64) -> Vec<helfand_engine::Snapshot> {
    let start = tape.start.as_ref().unwrap();
    let end = tape.end.unwrap();
    let mut replay = ConfigurationReplay::new(start).unwrap();
    let mut collisions = tape.collisions.iter().cloned().map(Ok::<_, StructureError>);
    let mut out = Vec::new();
    let mut k = 0;
    loop {
        let t = start.time + k as f64 * every;
        if t > end {
            break;
        }
        out.push(replay.snapshot_at(t, &mut collisions).unwrap());
        k += 1;
    }
    out
}

#[test]
fn liquid_at_half_packing_is_disordered_and_its_contact_value_matches_the_pressure() {
    let n = 4096;
    let nu = 0.5;
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Square,
        seed: 2026,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let plan = RunPlan {
        // 30 collisions per disk from the lattice: the structure is an equilibrium fluid's
        equilibrate_collisions: 30 * n as u64 / 2,
        measure: Measure::Collisions(120 * n as u64 / 2),
        sample_dt: None,
    };
    let mut tape = MeasurementTape::new();
    run(&mut sim, &plan, &mut tape).unwrap();
    let start = tape.start.as_ref().unwrap();
    let duration = tape.end.unwrap() - start.time;
    let temperature = start
        .velocities
        .iter()
        .map(|v| 0.5 * (v[0] * v[0] + v[1] * v[1]))
        .sum::<f64>()
        / n as f64;
    // Z from the collision rate ω per disk: Z − 1 = (√π/4) ω σ √(m/k_BT)
    let omega = 2.0 * tape.collisions.len() as f64 / (n as f64 * duration);
    let z = 1.0 + PI.sqrt() / 4.0 * omega / temperature.sqrt();
    let g2_from_z = (z - 1.0) / (2.0 * nu);

    // a configuration every ~1 t_E (ω⁻¹): 100+ nearly independent contact shells
    let options = StructureOptions {
        bin_width: 0.01,
        psi6_bins: 20,
    };
    let frames = configurations(&tape, 1.0 / omega);
    assert!(frames.len() >= 100, "{} frames", frames.len());
    let mut correlations = Vec::new();
    for f in &frames {
        let s = analyse_structure(&f.positions, f.box_size, &options).unwrap();
        assert!(
            s.global_psi6 < 0.1,
            "Ψ₆ = {} at t = {}",
            s.global_psi6,
            f.time
        );
        assert!(s.six_fold_fraction > 0.2 && s.six_fold_fraction < 0.8);
        // Euler: the mean Voronoi coordination of a periodic tiling is 6
        assert!((s.mean_coordination - 6.0).abs() < 1e-12);
        correlations.push(s.pair_correlation);
    }
    let mean = PairCorrelation::mean(&correlations).unwrap();
    let g_contact = mean.contact_value().unwrap();
    eprintln!(
        "g(σ⁺) = {g_contact}, g₂ from Z = {g2_from_z}, {} frames",
        frames.len()
    );
    assert!(
        (g_contact / g2_from_z - 1.0).abs() < 0.01,
        "g(σ⁺) = {g_contact}, g₂ from Z = {g2_from_z}"
    );
    // no overlaps: nothing inside contact
    assert!(mean.pairs[..99].iter().all(|&c| c == 0));
    // far away the liquid is uncorrelated
    let far: Vec<f64> = mean
        .r
        .iter()
        .zip(&mean.g)
        .filter(|(r, _)| **r > 10.0)
        .map(|(_, g)| *g)
        .collect();
    let far_mean = far.iter().sum::<f64>() / far.len() as f64;
    assert!((far_mean - 1.0).abs() < 0.01, "g(r > 10) = {far_mean}");
}

#[test]
fn configuration_replay_refuses_going_back_and_bad_collisions() {
    let config = SystemConfig {
        n: 64,
        nu: 0.4,
        lattice: Lattice::Square,
        seed: 3,
        cells: None,
    };
    let mut tape = MeasurementTape::new();
    let plan = RunPlan {
        equilibrate_collisions: 500,
        measure: Measure::Collisions(2000),
        sample_dt: None,
    };
    run(&mut Simulation::new(&config).unwrap(), &plan, &mut tape).unwrap();
    let start = tape.start.clone().unwrap();
    let mut replay = ConfigurationReplay::new(&start).unwrap();
    let mut all = tape.collisions.iter().cloned().map(Ok::<_, StructureError>);
    let t = tape.collisions[1000].time;
    let s = replay.snapshot_at(t, &mut all).unwrap();
    assert_eq!(s.collisions, start.collisions + 1001);
    assert!(replay
        .snapshot_at(tape.collisions[10].time, &mut all)
        .is_err());
    let bad = Collision {
        i: 64,
        ..tape.collisions[0]
    };
    let mut fresh = ConfigurationReplay::new(&start).unwrap();
    let err = fresh
        .snapshot_at(
            bad.time + 1.0,
            &mut std::iter::once(Ok::<_, StructureError>(bad)),
        )
        .unwrap_err();
    assert!(err.to_string().contains("disks 64"), "{err}");
}

/// Global Ψ₆ of the engine's state at each sample of a run from a triangular start (which now
/// builds its box from the lattice, so the start is a perfect crystal).
fn psi6_along_a_triangular_run(
    n: usize,
    nu: f64,
    seed: u64,
    equilibrate_per_disk: u64,
    measure_per_disk: u64,
    samples: usize,
) -> Vec<f64> {
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Triangular,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let global_psi6 = |s: &helfand_engine::Snapshot| {
        analyse_structure(&s.positions, s.box_size, &StructureOptions::default())
            .unwrap()
            .global_psi6
    };
    let start_psi6 = global_psi6(&sim.state().snapshot());
    assert!(
        start_psi6 > 1.0 - 1e-9,
        "seed {seed}: the start is not a perfect crystal: {start_psi6}"
    );
    let measure = measure_per_disk * n as u64 / 2;
    // the sample interval follows from the expected duration (collision rate ω_E per disk)
    let t_e = helfand_engine::theory::Enskog::henderson(nu).mean_free_time;
    let duration = measure as f64 * 2.0 / n as f64 * t_e;
    let plan = RunPlan {
        equilibrate_collisions: equilibrate_per_disk * n as u64 / 2,
        measure: Measure::Collisions(measure),
        sample_dt: Some(duration / samples as f64),
    };
    let mut tape = MeasurementTape::with_samples();
    run(&mut sim, &plan, &mut tape).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    assert!(
        tape.samples.len() >= samples / 2,
        "seed {seed}: {} samples",
        tape.samples.len()
    );
    tape.samples.iter().map(|(_, s)| global_psi6(s)).collect()
}

#[test]
fn a_crystal_at_nu_078_stays_ordered_over_a_run() {
    // issue 9: a crystal at ν = 0.78 stays above Ψ₆ = 0.7 over a run (here 200 collisions per
    // disk, about 200 t_E, sampled 10 times)
    let seed = 78;
    let psi6 = psi6_along_a_triangular_run(4096, 0.78, seed, 0, 200, 10);
    let lowest = psi6.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!("nu = 0.78, seed {seed}: Ψ₆ along the run {psi6:.3?}");
    assert!(lowest > 0.7, "seed {seed}: Ψ₆ along the run {psi6:?}");
}

#[test]
fn a_triangular_start_at_nu_065_melts() {
    // issue 9 §1: a triangular start at ν = 0.65 melts, Ψ₆ below 0.1 at N = 4096 (its Z equals
    // a square start's: crates/helfand-engine/tests/crystal.rs)
    let seed = 65;
    let psi6 = psi6_along_a_triangular_run(4096, 0.65, seed, 1000, 100, 4);
    eprintln!("nu = 0.65, seed {seed}: Ψ₆ after melting {psi6:.3?}");
    assert!(
        psi6.iter().all(|&p| p < 0.1),
        "seed {seed}: Ψ₆ after melting {psi6:?}"
    );
}
