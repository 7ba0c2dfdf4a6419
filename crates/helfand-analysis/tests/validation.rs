//! Physics validation against the paper and Enskog theory. Slow; run by name in release:
//!
//! ```text
//! cargo test --release -p helfand-analysis --test validation -- --ignored --nocapture
//! ```
//!
//! Each trajectory is fed straight from the engine (no recording on disk) through
//! `ReplayObserver`; trajectories run on two threads; the errors are standard errors over
//! trajectories.

use helfand_analysis::{
    box_relaxation_time, combine, diffusion_plateau_window, Analysis, AnalysisOptions, Coefficient,
    ReplayObserver, Transport, AUTO_FIT_RUN_FRACTION,
};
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
        cells: None,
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

/// K trajectories with seeds seed0.. on two threads, in seed order.
fn trajectories(
    n: usize,
    nu: f64,
    seed0: u64,
    k: u64,
    per_disk: u64,
    o: &AnalysisOptions,
) -> Vec<Analysis> {
    let mut runs: Vec<(u64, Analysis)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2u64)
            .map(|t| {
                s.spawn(move || {
                    (0..k)
                        .filter(|i| i % 2 == t)
                        .map(|i| (i, trajectory(n, nu, seed0 + i, per_disk, o)))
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
    runs.into_iter().map(|r| r.1).collect()
}

/// K trajectories with seeds seed0.. on two threads, combined.
fn ensemble(n: usize, nu: f64, seed0: u64, k: u64, per_disk: u64) -> Analysis {
    let start = Instant::now();
    let runs = trajectories(n, nu, seed0, k, per_disk, &AnalysisOptions::default());
    let a = combine(&runs).unwrap();
    println!(
        "\nnu = {nu}, N = {n}: {k} trajectories (seeds {seed0}..{}), {per_disk} collisions per disk each ({:.0} t_E), dt = {} t_E ({}), {:.0} s wall",
        seed0 + k - 1,
        a.duration_te,
        a.dt_te,
        a.mode.name(),
        start.elapsed().as_secs_f64()
    );
    println!("| coefficient | value ± stderr | /Enskog (Henderson) | /Enskog (Luding) | kinetic | collisional | cross | fit window (t_E) |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, c) in [
        ("D", &a.coefficients[Transport::Diffusion]),
        ("η", &a.coefficients[Transport::ShearViscosity]),
        ("ζ", &a.coefficients[Transport::BulkViscosity]),
        ("λ", &a.coefficients[Transport::HeatConductivity]),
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
            c.fit_window_te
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
        .map(|r| {
            r.coefficients[Transport::HeatConductivity].kinetic
                / r.coefficients[Transport::HeatConductivity].collisional
        })
        .collect();
    let (m, se) = mean_se(&kk);
    println!("λ_kk/λ_cc = {m:.4} ± {se:.4} (mean ± stderr over trajectories)");
    // consistency of the within-recording (jackknife) error with the spread over trajectories
    for (name, f) in [
        (
            "D",
            (|r: &Analysis| r.coefficients[Transport::Diffusion].clone())
                as fn(&Analysis) -> Coefficient,
        ),
        ("η", |r| r.coefficients[Transport::ShearViscosity].clone()),
        ("λ", |r| {
            r.coefficients[Transport::HeatConductivity].clone()
        }),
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
    let kk = a.coefficients[Transport::HeatConductivity].kinetic
        / a.coefficients[Transport::HeatConductivity].collisional;
    report(vec![
        within("D", &a.coefficients[Transport::Diffusion], d_fit, 0.05),
        within("η", &a.coefficients[Transport::ShearViscosity], 1.0, 0.10),
        range(
            "λ/λ_E",
            a.coefficients[Transport::HeatConductivity].ratio_enskog,
            0.95,
            1.25,
        ),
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
        within("D", &a.coefficients[Transport::Diffusion], d_fit, 0.05),
        within("η", &a.coefficients[Transport::ShearViscosity], 1.0, 0.05),
        within("λ", &a.coefficients[Transport::HeatConductivity], 1.0, 0.05),
    ]);
}

/// The points (lag in reduced time, per-disk MSD) of D's curve with lags in [a, b] (t_E).
fn msd_points(a: &Analysis, window: [f64; 2]) -> Vec<(f64, f64)> {
    let c = a
        .curves
        .iter()
        .find(|c| c.coefficient == Transport::Diffusion)
        .expect("D curve");
    let pts: Vec<(f64, f64)> = c
        .lag_te
        .iter()
        .zip(&c.lag_abs)
        .zip(&c.total)
        .filter(|((l, _), _)| (window[0] - 1e-9..=window[1] + 1e-9).contains(*l))
        .map(|((_, t), m)| (*t, *m))
        .collect();
    assert!(pts.len() >= 3, "window {window:?}: {} lags", pts.len());
    pts
}

fn least_squares_slope(pts: &[(f64, f64)]) -> f64 {
    let k = pts.len() as f64;
    let (mt, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / k,
        pts.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mt) * (p.0 - mt)).sum();
    sxy / sxx
}

/// Least-squares slope of D's MSD curve over lags [a, b] (t_E), as D/D_E.
fn msd_slope(a: &Analysis, window: [f64; 2]) -> f64 {
    least_squares_slope(&msd_points(a, window)) / 4.0 / a.coefficients[Transport::Diffusion].enskog
}

/// Mode coupling (hydrodynamics) for a tagged disk in a periodic box: the velocity
/// autocorrelation has the tail C(t) = (k_BT/m)/(2N) Σ_{k≠0} exp(−a k² t), a = D + η/(mn),
/// k = 2π(i/Lx, j/Ly), so the MSD's slope at t is D∞ − ∫_t^∞ C, and MSD/4 = D∞ t − G(t) + const
/// with G(t) = ∫_0^t ∫_s^∞ C = (k_BT/m)/(2N) Σ (1 − e^{−a k² t})/(a k²)². The plateau predicted
/// from a slope fitted over a window is that slope plus the fitted slope of G over the same lags
/// (only G's derivative inside the window matters, where the tail form holds). `a` comes from the
/// measured D and η. Returns D∞/D_E.
fn mode_coupling_plateau(a: &Analysis, window: [f64; 2]) -> f64 {
    let [lx, ly] = a.box_size;
    let n_density = a.n as f64 / (lx * ly);
    let diffusivity = a.coefficients[Transport::Diffusion].value
        + a.coefficients[Transport::ShearViscosity].value / n_density;
    let two_pi = 2.0 * std::f64::consts::PI;
    let modes: Vec<f64> = {
        let m = 200i64;
        let mut v = Vec::new();
        for i in -m..=m {
            for j in -m..=m {
                if i != 0 || j != 0 {
                    v.push(
                        diffusivity
                            * ((two_pi * i as f64 / lx).powi(2) + (two_pi * j as f64 / ly).powi(2)),
                    );
                }
            }
        }
        v
    };
    let g = |t: f64| {
        modes
            .iter()
            .map(|&r| -(-r * t).exp_m1() / (r * r))
            .sum::<f64>()
            * a.temperature
            / (2.0 * a.n as f64)
    };
    let pts = msd_points(a, window);
    let g_pts: Vec<(f64, f64)> = pts.iter().map(|&(t, _)| (t, g(t))).collect();
    msd_slope(a, window) + least_squares_slope(&g_pts) / a.coefficients[Transport::Diffusion].enskog
}

/// Finite-box hydrodynamics of D at ν = 0.3: for N = 169, 625, 2401 (`HELFAND_SIZES`), runs of
/// at least 10 × D's plateau window, K trajectories each. Checks, per N:
/// * the MSD slope has a plateau: the slopes over [A*, 2A*] and [2A*, 4A* = B*] agree within
///   3 standard errors (over trajectories) + 1 %;
/// * mode coupling predicts it: from the MSD slope fitted around t0 = max(τ_box/2, 10 t_E) over
///   [t0/√2, t0√2], plus the finite-box tail's contribution to that fitted slope, the plateau
///   within 4 %, with the measured D and η in the diffusivity ([`mode_coupling_plateau`]).
///
/// It prints the paper's Table I fit for comparison (not asserted here; see
/// `validation_nu_0_30_n_625`).
#[test]
#[ignore]
fn diffusion_finite_box_mode_coupling() {
    let nu: f64 = 0.3;
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 16);
    let sizes: Vec<usize> = std::env::var("HELFAND_SIZES")
        .unwrap_or_else(|_| "169,625,2401".into())
        .split(',')
        .map(|s| s.trim().parse().expect("HELFAND_SIZES: comma-separated N"))
        .collect();
    let table_i = |n: usize| {
        let [a, b, c, d] = match n {
            169 => [1.0207, 0.0433, 8.629, -11.43],
            625 => [1.0299, 0.3367, 9.775, -12.39],
            1024 => [1.0259, 0.4683, 10.711, -13.48],
            2401 => [1.0287, 0.5971, 11.930, -14.75],
            _ => return f64::NAN,
        };
        a + b * nu + c * nu * nu + d * nu * nu * nu
    };
    let mut failures = Vec::new();
    println!("\n| N | τ_box (t_E) | plateau window (t_E) | D(10 t_E) | t₀ (t_E) | D(t₀) | D plateau (A*:B*) | halves | MCT from D(t₀) | paper Table I |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (s, &n) in sizes.iter().enumerate() {
        let config = SystemConfig {
            n,
            nu,
            lattice: Lattice::Square,
            seed: 0,
            cells: None,
        };
        let box_size = Simulation::new(&config).unwrap().state().box_size();
        let tau = box_relaxation_time(nu, box_size);
        let [pa, pb] = diffusion_plateau_window(tau);
        // collisions per disk ≈ t_E elapsed; 5 % margin over the run the window needs
        let per_disk = (1.05 * pb / AUTO_FIT_RUN_FRACTION).ceil() as u64;
        let start = Instant::now();
        let runs = trajectories(
            n,
            nu,
            7000 + 100 * s as u64,
            k,
            per_disk,
            &AnalysisOptions::default(),
        );
        let per = |f: &dyn Fn(&Analysis) -> f64| mean_se(&runs.iter().map(f).collect::<Vec<_>>());
        for r in &runs {
            // the replay recomputes ν from the box: equal to round-off
            let w = r.coefficients[Transport::Diffusion].fit_window_te;
            assert!(
                (w[0] / pa - 1.0).abs() < 1e-9 && (w[1] / pb - 1.0).abs() < 1e-9,
                "N = {n}: auto window {w:?}, plateau window {:?}",
                [pa, pb]
            );
        }
        // t0: half a box relaxation time, but past the kinetic decay of the velocity correlation
        let t0 = (0.5 * tau).max(10.0);
        let around = |t: f64| [t / 2f64.sqrt(), t * 2f64.sqrt()];
        let (d10, d10_se) = per(&|r: &Analysis| msd_slope(r, around(10.0)));
        let (dh, dh_se) = per(&|r: &Analysis| msd_slope(r, around(t0)));
        let (plateau, plateau_se) =
            per(&|r: &Analysis| r.coefficients[Transport::Diffusion].ratio_enskog);
        let (first, first_se) = per(&|r: &Analysis| msd_slope(r, [pa, 2.0 * pa]));
        let (second, second_se) = per(&|r: &Analysis| msd_slope(r, [2.0 * pa, pb]));
        let (mct, mct_se) = per(&|r: &Analysis| mode_coupling_plateau(r, around(t0)));
        println!(
            "| {n} | {tau:.1} | {pa:.0}:{pb:.0} | {d10:.3} ± {d10_se:.3} | {t0:.1} | {dh:.3} ± {dh_se:.3} | {plateau:.4} ± {plateau_se:.4} | {first:.3} ± {first_se:.3} / {second:.3} ± {second_se:.3} | {mct:.3} ± {mct_se:.3} | {:.3} |",
            table_i(n)
        );
        println!(
            "  ({k} trajectories, seeds {}.., {per_disk} collisions per disk, {:.0} s wall)",
            7000 + 100 * s,
            start.elapsed().as_secs_f64()
        );
        let halves_tol = 3.0 * first_se.hypot(second_se) + 0.01 * plateau;
        if (first - second).abs() > halves_tol {
            failures.push(format!(
                "N = {n}: slope halves {first:.4} vs {second:.4} differ by more than {halves_tol:.4}"
            ));
        }
        if (mct / plateau - 1.0).abs() > 0.04 {
            failures.push(format!(
                "N = {n}: mode coupling gives {mct:.4}, plateau {plateau:.4} (more than 4 % apart)"
            ));
        }
    }
    assert!(failures.is_empty(), "failed: {failures:#?}");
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
        max_lag_te: 400.0,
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
        let e = a.coefficient_of(c).unwrap().enskog;
        println!(
            "{} (dt {} t_E): lag[t_E]  local slope/Enskog (total, kinetic, collisional, cross)",
            c.coefficient, c.dt_te
        );
        for i in 1..c.lag_te.len() {
            let dl = c.lag_abs[i] - c.lag_abs[i - 1];
            let s = |v: &Vec<f64>| (v[i] - v[i - 1]) / dl * c.prefactor / e;
            if c.lag_te[i] > 0.9 {
                println!(
                    "  {:8.2} {:8.4} {:8.4} {:8.4} {:8.4}",
                    c.lag_te[i],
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
        a.coefficients[Transport::ShearViscosity].fit_window_te
    );
    println!("| Δt (t_E) | mode | η/η_E | ζ/ζ_E | λ/λ_E | λ_kk/λ_cc |");
    println!("|---|---|---|---|---|---|");
    for e in &a.dt_scan {
        println!(
            "| {} | {} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.3} |",
            e.dt_te,
            e.mode.name(),
            e.coefficients[Transport::ShearViscosity].ratio_enskog,
            e.coefficients[Transport::ShearViscosity]
                .ratio_enskog_stderr
                .unwrap_or(f64::NAN),
            e.coefficients[Transport::BulkViscosity].ratio_enskog,
            e.coefficients[Transport::BulkViscosity]
                .ratio_enskog_stderr
                .unwrap_or(f64::NAN),
            e.coefficients[Transport::HeatConductivity].ratio_enskog,
            e.coefficients[Transport::HeatConductivity]
                .ratio_enskog_stderr
                .unwrap_or(f64::NAN),
            e.coefficients[Transport::HeatConductivity].kinetic
                / e.coefficients[Transport::HeatConductivity].collisional
        );
    }
    // exact mode does not depend on Δt beyond statistics; sampled drifts once Δt ≳ t_E
    let exact: Vec<f64> = a
        .dt_scan
        .iter()
        .filter(|e| e.mode == helfand_analysis::KineticMode::Exact)
        .map(|e| e.coefficients[Transport::ShearViscosity].ratio_enskog)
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

/// One line per coefficient of the convergence rule's outcome: status, value ± error (ratio to
/// Enskog), window, systematic, or the bound without a plateau.
fn rule_line(name: &str, c: &Coefficient) -> String {
    let conv = &c.convergence;
    match c.measured() {
        Some(v) => format!(
            "{name}: {} {:.5} ± {:.5} (/Enskog {:.4} ± {:.4}), window {:.1}:{:.1} t_E, systematic {:.5}, largest lag {:.0} t_E",
            c.status.name(),
            v,
            c.stderr.unwrap_or(f64::NAN),
            c.ratio_enskog,
            c.ratio_enskog_stderr.unwrap_or(f64::NAN),
            c.fit_window_te[0],
            c.fit_window_te[1],
            conv.window_systematic.unwrap_or(f64::NAN),
            conv.largest_lag_te
        ),
        None => format!(
            "{name}: {} up to {:.0} t_E, lower bound {:?}, upper bound {:?} (Enskog {:.5})",
            c.status.name(),
            conv.largest_lag_te,
            conv.lower_bound,
            conv.upper_bound,
            c.enskog
        ),
    }
}

/// Whether the automatic value of a short run and of a run 4× longer agree: both values within
/// 2 standard errors of their difference (the two ensembles are independent), or both without a
/// plateau, or one without a plateau whose bound the other's value respects (2σ). Returns the
/// failure and prints |Δ| in units of the short run's own error bar (the issue's criterion).
fn stable_under_4x(
    state: &str,
    name: &str,
    short: &Coefficient,
    long: &Coefficient,
) -> Option<String> {
    match (short.measured(), long.measured()) {
        (Some(s), Some(l)) => {
            let (ss, sl) = (short.stderr?, long.stderr?);
            let d = l - s;
            let comb = (ss * ss + sl * sl).sqrt();
            println!(
                "{state} {name}: short {s:.5} ± {ss:.5}, 4x {l:.5} ± {sl:.5}: moved {d:+.5} = {:.2} short error bars, {:.2} σ of the difference",
                d.abs() / ss,
                d.abs() / comb
            );
            (d.abs() > 2.0 * comb)
                .then(|| format!("{state} {name} moved {d:+.5} (> 2σ = {:.5})", 2.0 * comb))
        }
        (None, None) => {
            println!(
                "{state} {name}: no value in both ({} / {})",
                short.status.name(),
                long.status.name()
            );
            None
        }
        (Some(s), None) => {
            let ss = short.stderr.unwrap_or(0.0);
            let lb = long.convergence.lower_bound;
            println!(
                "{state} {name}: short {s:.5} ± {ss:.5}, 4x {} (lower bound {lb:?})",
                long.status.name()
            );
            lb.filter(|&b| b > s + 2.0 * ss)
                .map(|b| format!("{state} {name}: the 4x run rises past the short run's value ({b:.5} > {s:.5} + 2σ)"))
        }
        (None, Some(l)) => {
            let sl = long.stderr.unwrap_or(0.0);
            let lb = short.convergence.lower_bound;
            println!(
                "{state} {name}: short {} (lower bound {lb:?}), 4x {l:.5} ± {sl:.5}",
                short.status.name()
            );
            lb.filter(|&b| l + 2.0 * sl < b).map(|b| {
                format!("{state} {name}: the 4x value {l:.5} is below the short run's bound {b:.5}")
            })
        }
    }
}

/// The done-when check of the convergence rule (issue 18): at N = 400 and ν = 0.5, 0.65, 0.68,
/// the automatic η and λ (or their no-plateau) do not move beyond their errors when the runs are
/// made 4× longer. K = 8 trajectories (independent seeds for the two lengths), 3200 and 12 800
/// collisions per disk; `HELFAND_VALIDATION_TRAJECTORIES`, `HELFAND_VALIDATION_PER_DISK` change
/// them. D and ζ are printed too.
#[test]
#[ignore]
fn convergence_rule_is_stable_under_4x_longer_runs() {
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 8);
    let per_disk = env_or("HELFAND_VALIDATION_PER_DISK", 3200);
    // independent repetitions of the whole test (their z-values pooled in VALIDATION.md)
    let seed_offset = env_or("HELFAND_VALIDATION_SEED_OFFSET", 0);
    let n = 400;
    let mut failures = Vec::new();
    for (i, nu) in [0.5, 0.65, 0.68].into_iter().enumerate() {
        let start = Instant::now();
        let seed = 18_000 + 100 * i as u64 + 1000 * seed_offset;
        let short = combine(&trajectories(
            n,
            nu,
            seed,
            k,
            per_disk,
            &AnalysisOptions::default(),
        ))
        .unwrap();
        let long = combine(&trajectories(
            n,
            nu,
            seed + 50,
            k,
            4 * per_disk,
            &AnalysisOptions::default(),
        ))
        .unwrap();
        let state = format!("nu = {nu}, N = {n}");
        println!(
            "\n{state}: {k} trajectories of {per_disk} and {} collisions per disk (seeds {seed}.., {}..), tau_box = {:.1} t_E, {:.0} s wall",
            4 * per_disk,
            seed + 50,
            box_relaxation_time(nu, short.box_size),
            start.elapsed().as_secs_f64()
        );
        for (name, t) in [
            ("D", Transport::Diffusion),
            ("eta", Transport::ShearViscosity),
            ("zeta", Transport::BulkViscosity),
            ("lambda", Transport::HeatConductivity),
        ] {
            println!("  short {}", rule_line(name, short.coefficient(t)));
            println!("  4x    {}", rule_line(name, long.coefficient(t)));
            let f = stable_under_4x(&state, name, short.coefficient(t), long.coefficient(t));
            if matches!(t, Transport::ShearViscosity | Transport::HeatConductivity) {
                failures.push(f);
            } else if let Some(f) = f {
                println!("  (not asserted) {f}");
            }
        }
    }
    report(failures);
}

/// Issue 18, item 2: Green–Kubo and Helfand within 2σ for D, η, ζ, λ at ν = 0.3, 0.5, 0.65
/// (N = 400, 8 trajectories × 4000 collisions per disk, the convergence rule's windows), and the
/// VACF's t⁻¹ tail against mode coupling at ν = 0.3 (N = 1600, 8 × 2000 per disk, tail window
/// [5 t_E, τ_box/2]) within 30 %.
#[test]
#[ignore]
fn green_kubo_against_helfand_and_the_vacf_tail() {
    let k = env_or("HELFAND_VALIDATION_TRAJECTORIES", 8);
    let mut failures = Vec::new();
    let gk = |max_lag_te: f64| AnalysisOptions {
        green_kubo: Some(helfand_analysis::GreenKuboOptions {
            max_lag_te,
            ..Default::default()
        }),
        ..AnalysisOptions::default()
    };
    for (i, nu) in [0.3, 0.5, 0.65].into_iter().enumerate() {
        let start = Instant::now();
        let seed = 18_500 + 100 * i as u64;
        let a = combine(&trajectories(400, nu, seed, k, 4000, &gk(400.0))).unwrap();
        println!(
            "\nnu = {nu}, N = 400: {k} trajectories × 4000 per disk (seeds {seed}..), {:.0} s wall",
            start.elapsed().as_secs_f64()
        );
        let g = a.green_kubo.as_ref().unwrap();
        for t in Transport::ALL {
            let c = g.get(t).unwrap();
            println!(
                "  {}: GK {:?} ± {:?} over {:?} vs Helfand {:?} ± {:?} ({}): {:?} sigma",
                t.label(),
                c.value,
                c.stderr,
                c.window_te,
                c.helfand,
                c.helfand_stderr,
                c.helfand_source,
                c.difference_sigmas
            );
            if let Some(z) = c.difference_sigmas {
                if z.abs() > 2.0 {
                    failures.push(Some(format!(
                        "nu = {nu} {t}: GK and Helfand {z:.2} sigma apart"
                    )));
                }
            }
        }
        if let Some(tail) = &g.vacf_tail {
            println!("  VACF tail: {tail:?}");
        }
    }
    let start = Instant::now();
    let a = combine(&trajectories(1600, 0.3, 18_900, k, 2000, &gk(100.0))).unwrap();
    let g = a.green_kubo.as_ref().unwrap();
    let tail = g.vacf_tail.as_ref().expect("the tail window fits");
    println!(
        "\nnu = 0.3, N = 1600, {k} × 2000 per disk, tau_box = {:.1} t_E, {:.0} s wall: {tail:?}",
        a.box_relaxation_time_te,
        start.elapsed().as_secs_f64()
    );
    for (l, c) in g.vacf_lag.iter().zip(&g.vacf_normalised).step_by(5) {
        println!(
            "  t = {l:6.1} t_E: C/C(0) = {c:+.6}, t C/C(0) = {:+.5}",
            l * a.mean_free_time * c
        );
    }
    if (tail.ratio - 1.0).abs() > 0.3 {
        failures.push(Some(format!(
            "VACF tail amplitude / mode coupling = {:.3}",
            tail.ratio
        )));
    }
    report(failures);
}
