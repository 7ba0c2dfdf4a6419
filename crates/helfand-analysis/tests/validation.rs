//! Physics validation against the paper and Enskog theory. Slow; run by name in release:
//!
//! ```text
//! cargo test --release -p helfand-analysis --test validation -- --ignored --nocapture
//! ```
//!
//! Each trajectory is fed straight from the engine (no recording on disk) through
//! `ReplayObserver`; trajectories run on two threads; the errors are standard errors over
//! trajectories.

use helfand_analysis::{combine, Analysis, AnalysisOptions, Coefficient, ReplayObserver};
use helfand_engine::{run, Lattice, Measure, RunPlan, Simulation, SystemConfig};
use std::time::Instant;

fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn trajectory(n: usize, nu: f64, seed: u64, per_disk: u64, o: &AnalysisOptions) -> Analysis {
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Square,
        seed,
    };
    let mut sim = Simulation::new(&config).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let plan = RunPlan {
        // 100 collisions per disk of equilibration melt the lattice and relax the velocities
        equilibrate_collisions: 50 * n as u64,
        measure: Measure::Collisions(per_disk * n as u64 / 2),
        sample_dt: None,
    };
    let mut obs = ReplayObserver::new(o.clone());
    run(&mut sim, &plan, &mut obs).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    obs.into_result()
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"))
}

/// K trajectories with seeds seed0.. on two threads, combined.
fn ensemble(n: usize, nu: f64, seed0: u64, k: u64, per_disk: u64) -> Analysis {
    let o = AnalysisOptions::default();
    let start = Instant::now();
    let mut runs: Vec<(u64, Analysis)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2u64)
            .map(|t| {
                let o = o.clone();
                s.spawn(move || {
                    (0..k)
                        .filter(|i| i % 2 == t)
                        .map(|i| (i, trajectory(n, nu, seed0 + i, per_disk, &o)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    runs.sort_by_key(|r| r.0);
    let runs: Vec<Analysis> = runs.into_iter().map(|r| r.1).collect();
    let a = combine(&runs).unwrap();
    println!(
        "\nnu = {nu}, N = {n}: {k} trajectories (seeds {seed0}..{}), {per_disk} collisions per disk each ({:.0} t_E), dt = {} t_E ({}), {:.0} s wall",
        seed0 + k - 1,
        a.duration_te,
        a.dt,
        a.mode.name(),
        start.elapsed().as_secs_f64()
    );
    println!("| coefficient | value ± stderr | /Enskog (Henderson) | /Enskog (Luding) | kinetic | collisional | cross | fit window (t_E) |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, c) in [
        ("D", &a.diffusion),
        ("η", &a.shear_viscosity),
        ("ζ", &a.bulk_viscosity),
        ("λ", &a.heat_conductivity),
    ] {
        println!(
            "| {name} | {:.5} ± {:.5} | {:.4} ± {:.4} | {:.4} | {:.5} | {:.5} | {:.5} | {:?} |",
            c.value,
            c.stderr.unwrap_or(f64::NAN),
            c.ratio_enskog,
            c.ratio_enskog_stderr.unwrap_or(f64::NAN),
            c.ratio_enskog_luding,
            c.kinetic,
            c.collisional,
            c.cross,
            c.fit_window
        );
    }
    let p = &a.pressure;
    println!(
        "| Z | {:.5} ± {:.5} | {:.4} | {:.4} | Z from collision rate {:.5} ± {:.5} | | | |",
        p.z,
        p.z_stderr.unwrap_or(f64::NAN),
        p.ratio_enskog,
        p.ratio_enskog_luding,
        p.z_from_collision_rate,
        p.z_from_collision_rate_stderr.unwrap_or(f64::NAN)
    );
    let kk: Vec<f64> = runs
        .iter()
        .map(|r| r.heat_conductivity.kinetic / r.heat_conductivity.collisional)
        .collect();
    let (m, se) = mean_se(&kk);
    println!("λ_kk/λ_cc = {m:.4} ± {se:.4} (mean ± stderr over trajectories)");
    // consistency of the within-recording (jackknife) error with the spread over trajectories
    for (name, f) in [
        (
            "D",
            (|r: &Analysis| r.diffusion.clone()) as fn(&Analysis) -> Coefficient,
        ),
        ("η", |r| r.shear_viscosity.clone()),
        ("λ", |r| r.heat_conductivity.clone()),
    ] {
        let jk: f64 = runs
            .iter()
            .map(|r| f(r).stderr.unwrap_or(f64::NAN))
            .sum::<f64>()
            / runs.len() as f64;
        println!(
            "{name}: mean jackknife stderr of one trajectory / sqrt(K) = {:.5}; stderr over trajectories = {:.5}",
            jk / (runs.len() as f64).sqrt(),
            f(&a).stderr.unwrap_or(f64::NAN)
        );
    }
    a
}

fn mean_se(v: &[f64]) -> (f64, f64) {
    let k = v.len() as f64;
    let m = v.iter().sum::<f64>() / k;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (k - 1.0);
    (m, (var / k).sqrt())
}

/// Checks ratio/target − 1 within tol; returns a failure message instead of panicking so that
/// every criterion is reported.
fn within(name: &str, c: &Coefficient, target: f64, tol: f64) -> Option<String> {
    let r = c.ratio_enskog;
    let ok = (r / target - 1.0).abs() <= tol;
    let msg = format!(
        "{name}/{name}_E = {r:.4} ± {:.4}, expected {target:.4} within {:.0} %",
        c.ratio_enskog_stderr.unwrap_or(f64::NAN),
        100.0 * tol
    );
    println!("{} {msg}", if ok { "PASS" } else { "FAIL" });
    (!ok).then_some(msg)
}

fn range(name: &str, x: f64, lo: f64, hi: f64) -> Option<String> {
    let ok = (lo..=hi).contains(&x);
    let msg = format!("{name} = {x:.4}, expected in [{lo}, {hi}]");
    println!("{} {msg}", if ok { "PASS" } else { "FAIL" });
    (!ok).then_some(msg)
}

fn report(failures: Vec<Option<String>>) {
    let f: Vec<String> = failures.into_iter().flatten().collect();
    assert!(f.is_empty(), "failed: {f:#?}");
}

#[test]
#[ignore]
fn validation_nu_0_30_n_625() {
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 8);
    let per_disk = env_or("HELFAND_VALIDATION_PER_DISK", 10_000);
    let a = ensemble(625, 0.3, 1000, k, per_disk);
    // paper Table I, N = 625: 1.0299 + 0.3367ν + 9.775ν² − 12.39ν³
    let nu: f64 = 0.3;
    let d_fit = 1.0299 + 0.3367 * nu + 9.775 * nu * nu - 12.39 * nu * nu * nu;
    let kk = a.heat_conductivity.kinetic / a.heat_conductivity.collisional;
    report(vec![
        within("D", &a.diffusion, d_fit, 0.05),
        within("η", &a.shear_viscosity, 1.0, 0.10),
        range("λ/λ_E", a.heat_conductivity.ratio_enskog, 0.95, 1.25),
        range("λ_kk/λ_cc", kk, 0.8, 1.5),
    ]);
}

#[test]
#[ignore]
fn validation_nu_0_05_n_625() {
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 8);
    let per_disk = env_or("HELFAND_VALIDATION_PER_DISK", 10_000);
    let a = ensemble(625, 0.05, 2000, k, per_disk);
    let nu: f64 = 0.05;
    let d_fit = 1.0299 + 0.3367 * nu + 9.775 * nu * nu - 12.39 * nu * nu * nu;
    report(vec![
        within("D", &a.diffusion, d_fit, 0.05),
        within("η", &a.shear_viscosity, 1.0, 0.05),
        within("λ", &a.heat_conductivity, 1.0, 0.05),
    ]);
}

/// Local slopes of the curves (diagnostic): `HELFAND_PROBE_NU=0.3 ... probe_local_slopes`.
#[test]
#[ignore]
fn probe_local_slopes() {
    let nu = std::env::var("HELFAND_PROBE_NU")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.3);
    let n = env_or("HELFAND_PROBE_N", 625) as usize;
    let per_disk = env_or("HELFAND_VALIDATION_PER_DISK", 5000);
    let o = AnalysisOptions {
        max_lag: 400.0,
        ..AnalysisOptions::default()
    };
    let runs: Vec<Analysis> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..2u64)
            .map(|t| {
                let o = o.clone();
                s.spawn(move || trajectory(n, nu, 500 + t, per_disk, &o))
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let a = combine(&runs).unwrap();
    for c in &a.curves {
        let e = match c.coefficient.as_str() {
            "diffusion" => a.diffusion.enskog,
            "shear_viscosity" => a.shear_viscosity.enskog,
            "bulk_viscosity" => a.bulk_viscosity.enskog,
            _ => a.heat_conductivity.enskog,
        };
        println!(
            "{} (dt {} t_E): lag[t_E]  local slope/Enskog (total, kinetic, collisional, cross)",
            c.coefficient, c.dt
        );
        for i in 1..c.lag.len() {
            let dl = c.lag_abs[i] - c.lag_abs[i - 1];
            let s = |v: &Vec<f64>| (v[i] - v[i - 1]) / dl * c.prefactor / e;
            if c.lag[i] > 0.9 {
                println!(
                    "  {:8.2} {:8.4} {:8.4} {:8.4} {:8.4}",
                    c.lag[i],
                    s(&c.total),
                    s(&c.kinetic),
                    s(&c.collisional),
                    s(&c.cross)
                );
            }
        }
    }
}

/// The paper's Fig. 7 study: every coefficient for several Δt in both modes, from one pass.
#[test]
#[ignore]
fn dt_scan_nu_0_30_n_625() {
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 4);
    let per_disk = env_or("HELFAND_VALIDATION_PER_DISK", 20_000);
    let o = AnalysisOptions {
        dt_scan: [0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0]
            .map(helfand_analysis::Interval::EnskogTimes)
            .to_vec(),
        ..AnalysisOptions::default()
    };
    let runs: Vec<Analysis> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..2u64)
            .map(|t| {
                let o = o.clone();
                s.spawn(move || {
                    (0..k)
                        .filter(|i| i % 2 == t)
                        .map(|i| trajectory(625, 0.3, 3000 + i, per_disk, &o))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let a = combine(&runs).unwrap();
    println!(
        "\nnu = 0.3, N = 625: {k} trajectories (seeds 3000..{}), {per_disk} collisions per disk each; fit window {:?} t_E",
        3000 + k - 1,
        a.shear_viscosity.fit_window
    );
    println!("| Δt (t_E) | mode | η/η_E | ζ/ζ_E | λ/λ_E | λ_kk/λ_cc |");
    println!("|---|---|---|---|---|---|");
    for e in &a.dt_scan {
        println!(
            "| {} | {} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.3} |",
            e.dt,
            e.mode.name(),
            e.shear_viscosity.ratio_enskog,
            e.shear_viscosity.ratio_enskog_stderr.unwrap_or(f64::NAN),
            e.bulk_viscosity.ratio_enskog,
            e.bulk_viscosity.ratio_enskog_stderr.unwrap_or(f64::NAN),
            e.heat_conductivity.ratio_enskog,
            e.heat_conductivity.ratio_enskog_stderr.unwrap_or(f64::NAN),
            e.heat_conductivity.kinetic / e.heat_conductivity.collisional
        );
    }
    // exact mode does not depend on Δt beyond statistics; sampled drifts once Δt ≳ t_E
    let exact: Vec<f64> = a
        .dt_scan
        .iter()
        .filter(|e| e.mode == helfand_analysis::KineticMode::Exact)
        .map(|e| e.shear_viscosity.ratio_enskog)
        .collect();
    let spread = exact.iter().cloned().fold(f64::MIN, f64::max)
        - exact.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread < 0.05, "exact-mode η/η_E varies with Δt by {spread}");
}

/// Any state point, no assertions: `HELFAND_NU=0.3 HELFAND_N=169 ... validation_custom`.
#[test]
#[ignore]
fn validation_custom() {
    let nu = std::env::var("HELFAND_NU")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.3);
    let n = env_or("HELFAND_N", 625) as usize;
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 8);
    let per_disk = env_or("HELFAND_VALIDATION_PER_DISK", 10_000);
    ensemble(n, nu, 4000, k, per_disk);
}
