//! The convergence rule on real trajectories (the synthetic moments of known slope are the unit
//! tests of `convergence.rs`): a crystal's D is `solid` with no value, a fluid's is not, and a
//! coefficient without a value is `null` in the JSON and out of every fit.

mod common;

use helfand_analysis::fit::{fit_linear, FitPoint};
use helfand_analysis::{analyse, AnalysisOptions, Status, Transport};
use helfand_engine::Lattice;

#[test]
fn a_crystal_has_no_diffusion_and_a_fluid_has() {
    // 120 disks on a triangular lattice at nu = 0.78, far above melting: the MSD is bounded
    let seed = 18;
    let r = common::record(120, 0.78, Lattice::Triangular, seed, 20_000, 300_000);
    let a = analyse(&r.snapshot, r.collisions, &AnalysisOptions::default())
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let d = a.coefficient(Transport::Diffusion);
    assert_eq!(
        d.status,
        Status::Solid,
        "seed {seed}: {:?}",
        d.convergence.notes
    );
    assert!(d.measured().is_none() && d.stderr.is_none(), "seed {seed}");
    let growth = d.convergence.msd_growth.unwrap();
    assert!(growth < 2.0, "seed {seed}: MSD growth {growth}");
    // the cage: far below one squared diameter
    assert!(d.convergence.msd_bound.unwrap() < 0.1, "seed {seed}");
    assert!(a.table().contains("solid: no diffusion"), "seed {seed}");
    let json = serde_json::to_value(&a).unwrap();
    assert!(json["diffusion"]["value"].is_null(), "seed {seed}");
    assert_eq!(json["diffusion"]["status"], "solid");

    // a fluid of the same size at nu = 0.3 over as many collisions: the MSD grows ~16-fold
    let seed = 19;
    let r = common::record(120, 0.3, Lattice::Square, seed, 20_000, 300_000);
    let a = analyse(&r.snapshot, r.collisions, &AnalysisOptions::default())
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let d = a.coefficient(Transport::Diffusion);
    assert_ne!(d.status, Status::Solid, "seed {seed}");
    let growth = d.convergence.msd_growth.unwrap();
    assert!(growth > 8.0, "seed {seed}: MSD growth {growth}");
}

#[test]
fn a_coefficient_without_a_value_stays_out_of_fits() {
    let seed = 20;
    // short: 250 collisions per disk of 64 disks, too short for three candidate windows
    let r = common::record(64, 0.5, Lattice::Square, seed, 5_000, 8_000);
    let a = analyse(&r.snapshot, r.collisions, &AnalysisOptions::default())
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let eta = a.coefficient(Transport::ShearViscosity);
    assert_eq!(eta.status, Status::NoPlateau, "seed {seed}");
    let pts = vec![
        FitPoint::new(0.3, 1.0, Some(0.1)),
        FitPoint::new(0.4, 1.2, Some(0.1)),
        FitPoint::new(0.5, eta.ratio_enskog, eta.ratio_enskog_stderr),
        FitPoint::new(0.6, 1.4, Some(0.1)),
    ];
    let fit = fit_linear("a + b x", &["a", "b"], &pts, |x| vec![1.0, x]).unwrap();
    assert_eq!(fit.points, 3, "seed {seed}");
    assert!(fit.notes.iter().any(|n| n.contains("without a value")));
}
