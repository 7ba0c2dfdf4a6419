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

/// Green–Kubo from the same stream (a direct correlator of binned fluxes and velocities) and the
/// Helfand slope (the multiple-tau correlator) are one quantity computed two ways: over the same
/// window they agree far inside their errors, for every coefficient.
#[test]
fn green_kubo_agrees_with_helfand_over_the_same_window() {
    let seed = 21;
    let r = common::record(100, 0.3, Lattice::Square, seed, 5_000, 200_000);
    let o = AnalysisOptions {
        fit_window_te: Some([5.0, 20.0]),
        green_kubo: Some(helfand_analysis::GreenKuboOptions {
            max_lag_te: 40.0,
            ..Default::default()
        }),
        ..AnalysisOptions::default()
    };
    let a = analyse(&r.snapshot, r.collisions, &o).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let g = a.green_kubo.as_ref().expect("asked for");
    for t in Transport::ALL {
        let c = g.get(t).unwrap();
        let (v, h) = (c.value.unwrap(), c.helfand.unwrap());
        let z = c.difference_sigmas.unwrap();
        assert!(
            z.abs() < 0.5,
            "seed {seed}: {t}: GK {v} vs Helfand {h}, {z} sigma"
        );
        assert!(
            (v - h).abs() < 0.05 * h.abs(),
            "seed {seed}: {t}: GK {v} vs Helfand {h}"
        );
        // the running integral's parts add up to it
        let i = c.lag_te.len() / 2;
        let parts = c.running_kinetic[i] + c.running_collisional[i] + c.running_cross[i];
        assert!(
            (parts - c.running[i]).abs() < 1e-9 * c.running[i].abs(),
            "{t}"
        );
    }
    // the VACF starts near 1 and decays
    assert!(g.vacf_normalised[0] < 1.0 && g.vacf_normalised[0] > 0.0);
    assert!(g.vacf_normalised[30].abs() < 0.1 * g.vacf_normalised[0]);

    // two trajectories combined: errors over trajectories (two samples: a rough error bar),
    // the same agreement
    let r2 = common::record(100, 0.3, Lattice::Square, seed + 1, 5_000, 200_000);
    let b = analyse(&r2.snapshot, r2.collisions, &o).unwrap();
    let both = helfand_analysis::combine(&[a, b]).unwrap();
    let g = both.green_kubo.as_ref().expect("both have GK");
    for t in Transport::ALL {
        let c = g.get(t).unwrap();
        let z = c.difference_sigmas.unwrap();
        let (v, h) = (c.value.unwrap(), c.helfand.unwrap());
        assert!(
            z.abs() < 1.0 && (v - h).abs() < 0.05 * h.abs(),
            "seeds {seed}, {}: {t}: GK {v} vs Helfand {h}, {z} sigma",
            seed + 1
        );
    }
}

/// A combination can have a plateau where none of its trajectories had one (their noise
/// averages out): its fit then rests on the lags of the combined window, counted on the lag
/// grid, not on the trajectories' own windows (which, without a plateau, have none), and no
/// "rests on 0 lags" note is printed. The two trajectories are one real analysis whose η record
/// is replaced by two no-plateau records with opposite alternating local slopes (1 ± 0.25 from
/// window to window), whose mean is flat at exactly 1.
#[test]
fn a_combined_plateau_counts_the_lags_of_its_own_window() {
    let seed = 23;
    let r = common::record(100, 0.3, Lattice::Square, seed, 5_000, 200_000);
    let a = analyse(&r.snapshot, r.collisions, &AnalysisOptions::default())
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let eta = Transport::ShearViscosity;
    let real = a.coefficient(eta).clone();
    let n_windows = real.convergence.windows.len();
    assert!(n_windows >= 3, "seed {seed}: {n_windows} windows");
    assert!(
        real.convergence.windows.iter().all(|w| w.lags.is_some()),
        "seed {seed}: every window records its lag count"
    );
    let trajectory = |sign: f64| {
        let mut c = real.clone();
        c.status = Status::NoPlateau;
        c.value = f64::NAN;
        c.stderr = None;
        c.fit_window_te = [f64::NAN; 2];
        c.fit_lags = 0;
        c.convergence.plateau_from = None;
        for (k, w) in c.convergence.windows.iter_mut().enumerate() {
            let alternate = if k % 2 == 0 { 0.25 } else { -0.25 };
            w.value = 1.0 + sign * alternate;
        }
        let mut b = a.clone();
        b.coefficients = a
            .coefficients
            .iter()
            .map(|(t, x)| (t, if t == eta { c.clone() } else { x.clone() }))
            .collect();
        b
    };
    let both = helfand_analysis::combine(&[trajectory(1.0), trajectory(-1.0)])
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let c = both.coefficient(eta);
    assert_eq!(
        c.status,
        Status::Plateau,
        "seed {seed}: {:?}",
        c.convergence.notes
    );
    assert_eq!(c.value, 1.0, "seed {seed}");
    let k = c.convergence.plateau_from.unwrap();
    let [from, to] = c.fit_window_te;
    assert_eq!(c.convergence.windows[k].window_te, [from, to]);
    // the lags of the curve inside the window, counted independently of the fit
    let curve = both
        .curves
        .iter()
        .find(|x| x.coefficient == eta && x.dt_te == both.dt_te && x.mode == both.mode)
        .expect("the headline eta curve");
    let inside = curve
        .lag_te
        .iter()
        .filter(|&&l| l >= from * (1.0 - 1e-9) && l <= to * (1.0 + 1e-9))
        .count();
    assert_eq!(c.fit_lags, inside, "seed {seed}: window {from}:{to} t_E");
    assert_eq!(c.convergence.windows[k].lags, Some(inside));
    assert!(c.fit_lags >= helfand_analysis::MIN_FIT_LAGS, "seed {seed}");
    assert!(
        !both
            .notes
            .iter()
            .any(|n| n.contains("lag(s) in the fit window")),
        "seed {seed}: {:#?}",
        both.notes
    );
}
