//! Exact identities of the analysis (seeded; every failure message names its seed).

mod common;

use common::{record, rel, Recording};
use helfand_analysis::{
    analyse, combine, write_curves_csv, Analysis, AnalysisOptions, Coefficient, Interval,
    KineticMode, Replay, ReplayObserver, Transport,
};
use helfand_engine::measure::OnlineMeasurements;
use helfand_engine::{
    run, Collision, Lattice, Measure, RunPlan, Simulation, Snapshot, SystemConfig,
};

fn options() -> AnalysisOptions {
    AnalysisOptions {
        fit_window_te: Some([2.0, 8.0]),
        dt_scan: vec![Interval::EnskogTimes(0.5), Interval::EnskogTimes(2.0)],
        ..AnalysisOptions::default()
    }
}

fn analyse_recording(r: &Recording, o: &AnalysisOptions) -> Analysis {
    let mut replay = Replay::new(&r.snapshot, o).unwrap();
    for c in &r.collisions {
        replay.push(c).unwrap();
    }
    replay.finish(r.end).unwrap()
}

fn check_parts(name: &str, c: &Coefficient, seed: u64) {
    let sum = c.kinetic + c.collisional + c.cross;
    let scale = c.kinetic.abs() + c.collisional.abs() + c.cross.abs();
    assert!(
        (sum - c.value).abs() <= 1e-10 * scale,
        "seed {seed}: {name}: {} + {} + {} = {sum} != {}",
        c.kinetic,
        c.collisional,
        c.cross,
        c.value
    );
}

#[test]
fn parts_sum_to_totals_for_every_coefficient_grid_and_mode() {
    let seed = 11;
    let r = record(100, 0.3, Lattice::Square, seed, 5_000, 200_000);
    let a = analyse_recording(&r, &options());
    for (name, c) in [
        ("D", &a.coefficients[Transport::Diffusion]),
        ("eta", &a.coefficients[Transport::ShearViscosity]),
        ("zeta", &a.coefficients[Transport::BulkViscosity]),
        ("lambda", &a.coefficients[Transport::HeatConductivity]),
    ] {
        check_parts(name, c, seed);
        assert!(
            c.value.is_finite() && c.value > 0.0,
            "seed {seed}: {name} {c:?}"
        );
        assert!(c.stderr.is_some(), "seed {seed}: {name} has no error bar");
    }
    assert_eq!(a.dt_scan.len(), 6, "three dt values in two modes");
    for e in &a.dt_scan {
        check_parts("eta scan", &e.coefficients[Transport::ShearViscosity], seed);
        check_parts("zeta scan", &e.coefficients[Transport::BulkViscosity], seed);
        check_parts(
            "lambda scan",
            &e.coefficients[Transport::HeatConductivity],
            seed,
        );
    }
    // the curves too, lag by lag
    for c in &a.curves {
        for i in 0..c.lag_te.len() {
            let s = c.kinetic[i] + c.collisional[i] + c.cross[i];
            assert!(
                (s - c.total[i]).abs()
                    <= 1e-12 * (c.kinetic[i].abs() + c.collisional[i].abs() + c.cross[i].abs()),
                "seed {seed}: curve {} lag {}",
                c.coefficient,
                c.lag_te[i]
            );
        }
    }
    // in 2D the trace moment's kinetic rate is the conserved kinetic energy: zeta is collisional
    let z = &a.coefficients[Transport::BulkViscosity];
    assert!(
        z.kinetic.abs() < 1e-9 * z.value && z.cross.abs() < 1e-6 * z.value,
        "seed {seed}: {z:?}"
    );
    // the headline is the dt-scan entry of the same dt and mode
    let head = a
        .dt_scan
        .iter()
        .find(|e| (e.dt_te - a.dt_te).abs() < 1e-12 && e.mode == KineticMode::Exact)
        .unwrap();
    // compared as JSON: a value without a plateau is NaN (null), and NaN != NaN
    assert_eq!(
        serde_json::to_value(&head.coefficients[Transport::ShearViscosity]).unwrap(),
        serde_json::to_value(&a.coefficients[Transport::ShearViscosity]).unwrap()
    );
    let table = a.table();
    println!("{table}");
    assert!(
        table.contains("lambda") && table.contains("dt scan"),
        "{table}"
    );
    // CSV: one header plus one row per lag per curve
    let mut csv = Vec::new();
    write_curves_csv(&a, &mut csv).unwrap();
    let rows = String::from_utf8(csv).unwrap().lines().count();
    assert_eq!(
        rows,
        1 + a.curves.iter().map(|c| c.lag_te.len()).sum::<usize>()
    );
    // the JSON has the fields the issue names
    let json = serde_json::to_value(&a).unwrap();
    for key in ["dt", "mode", "n", "nu", "trajectories", "time_origins"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    for key in [
        "value",
        "stderr",
        "kinetic",
        "collisional",
        "cross",
        "enskog",
        "ratio_enskog",
        "fit_window",
    ] {
        assert!(json["shear_viscosity"].get(key).is_some(), "{key}");
    }
    let back: Analysis = serde_json::from_value(json.clone()).unwrap();
    // compared as JSON: a no-plateau value is NaN (null), and NaN != NaN
    assert_eq!(
        serde_json::to_value(&back).unwrap(),
        json,
        "JSON round trip"
    );

    // a curve whose coefficient the analysis lacks finds none (no fallback to another one), and
    // the CSV writer says so instead of scaling by a wrong Enskog value
    let mut partial = json;
    partial.as_object_mut().unwrap().remove("heat_conductivity");
    let partial: Analysis = serde_json::from_value(partial).unwrap();
    let heat = partial
        .curves
        .iter()
        .find(|c| c.coefficient == Transport::HeatConductivity)
        .unwrap();
    assert!(partial.coefficient_of(heat).is_none());
    let shear = partial
        .curves
        .iter()
        .find(|c| c.coefficient == Transport::ShearViscosity)
        .unwrap();
    assert_eq!(
        partial
            .coefficient_of(shear)
            .map(|c| serde_json::to_value(c).unwrap()),
        Some(serde_json::to_value(&a.coefficients[Transport::ShearViscosity]).unwrap())
    );
    let e = write_curves_csv(&partial, Vec::new()).unwrap_err();
    assert!(e.to_string().contains("heat_conductivity"), "{e}");
}

#[test]
fn z_equals_the_engines_online_measurement() {
    for (seed, nu) in [(3u64, 0.3), (4, 0.6)] {
        let config = SystemConfig {
            n: 144,
            nu,
            lattice: Lattice::Triangular,
            seed,
            cells: None,
        };
        let mut sim = Simulation::new(&config).unwrap();
        let plan = RunPlan {
            equilibrate_collisions: 3_000,
            measure: Measure::Collisions(100_000),
            sample_dt: None,
        };
        let mut obs = (
            OnlineMeasurements::new(nu),
            ReplayObserver::new(AnalysisOptions {
                fit_window_te: Some([1.0, 4.0]),
                ..AnalysisOptions::default()
            }),
        );
        run(&mut sim, &plan, &mut obs).unwrap();
        let online = obs.0.report(sim.state());
        let a = obs.1.into_result().unwrap();
        assert!(
            rel(a.pressure.z, online.z_virial) < 1e-12,
            "seed {seed}: Z {} vs online {}",
            a.pressure.z,
            online.z_virial
        );
        for k in 0..3 {
            let scale = online.pressure_tensor[0];
            assert!(
                (a.pressure.tensor[k] - online.pressure_tensor[k]).abs() < 1e-12 * scale,
                "seed {seed}: tensor[{k}]"
            );
        }
        assert!(
            rel(
                a.pressure.z_from_collision_rate,
                online.z_from_collision_rate
            ) < 1e-12
        );
        assert_eq!(a.collisions, online.collisions);
        // the exact identity Z_virial ≈ Z_rate holds within statistics
        let se = a
            .pressure
            .z_stderr
            .unwrap()
            .hypot(a.pressure.z_from_collision_rate_stderr.unwrap());
        assert!(
            (a.pressure.z - a.pressure.z_from_collision_rate).abs() < 5.0 * se,
            "seed {seed}: {} vs {} ± {se}",
            a.pressure.z,
            a.pressure.z_from_collision_rate
        );
    }
}

/// A crafted stream: 6 disks of the shared synthetic stream; collision `k` happens at `time(k)`.
fn crafted(seed: u64, count: usize, time: impl Fn(usize) -> f64) -> (Snapshot, Vec<Collision>) {
    helfand_test_support::synthetic_stream(seed, 6, count, time)
}

fn crafted_options(dt: f64) -> AnalysisOptions {
    AnalysisOptions {
        dt: Interval::Absolute(dt),
        fit_window_te: Some([0.5, 5.0]),
        dt_scan: vec![Interval::Absolute(dt)],
        ..AnalysisOptions::default()
    }
}

fn entry(a: &Analysis, mode: KineticMode) -> &helfand_analysis::ScanEntry {
    a.dt_scan.iter().find(|e| e.mode == mode).unwrap()
}

#[test]
fn sampled_equals_exact_when_no_collision_falls_inside_a_window() {
    // Every collision sits on a grid point (multiples of 2 Δt, exactly representable), so Δt is
    // shorter than the interval between any disk's collisions and no window holds one inside.
    let seed = 21;
    let dt = 0.125;
    let (snap, cols) = crafted(seed, 4000, |k| 0.25 * (k + 1) as f64);
    let a = analyse(&snap, cols, &crafted_options(dt)).unwrap();
    let (e, s) = (
        entry(&a, KineticMode::Exact),
        entry(&a, KineticMode::Sampled),
    );
    for (name, x, y) in [
        (
            "eta",
            &e.coefficients[Transport::ShearViscosity],
            &s.coefficients[Transport::ShearViscosity],
        ),
        (
            "zeta",
            &e.coefficients[Transport::BulkViscosity],
            &s.coefficients[Transport::BulkViscosity],
        ),
        (
            "lambda",
            &e.coefficients[Transport::HeatConductivity],
            &s.coefficients[Transport::HeatConductivity],
        ),
    ] {
        for (part, p, q) in [
            ("value", x.value, y.value),
            ("kinetic", x.kinetic, y.kinetic),
            ("collisional", x.collisional, y.collisional),
            ("cross", x.cross, y.cross),
        ] {
            let scale = x.kinetic.abs() + x.collisional.abs();
            assert!(
                (p - q).abs() <= 1e-10 * scale,
                "seed {seed}: {name} {part}: exact {p} sampled {q}"
            );
        }
    }
    // Control: the same collisions moved off the grid (one per window, mid-window) differ.
    let (snap, cols) = crafted(seed, 4000, |k| 0.25 * (k + 1) as f64 - 0.0625);
    let a = analyse(&snap, cols, &crafted_options(dt)).unwrap();
    let (e, s) = (
        entry(&a, KineticMode::Exact),
        entry(&a, KineticMode::Sampled),
    );
    assert!(
        rel(
            e.coefficients[Transport::HeatConductivity].kinetic,
            s.coefficients[Transport::HeatConductivity].kinetic
        ) > 1e-6,
        "seed {seed}: mid-window collisions should make sampled differ from exact"
    );
}

fn swap(s: &Snapshot, cols: &[Collision]) -> (Snapshot, Vec<Collision>) {
    let sw = |p: [f64; 2]| [p[1], p[0]];
    (
        Snapshot {
            time: s.time,
            collisions: s.collisions,
            box_size: sw(s.box_size),
            positions: s.positions.iter().map(|&p| sw(p)).collect(),
            images: s.images.iter().map(|&p| [p[1], p[0]]).collect(),
            velocities: s.velocities.iter().map(|&p| sw(p)).collect(),
        },
        cols.iter()
            .map(|c| Collision {
                r_ij: sw(c.r_ij),
                dv_i: sw(c.dv_i),
                ..*c
            })
            .collect(),
    )
}

#[test]
fn swapping_x_and_y_swaps_components_and_keeps_averages() {
    let seed = 5;
    // triangular start: a non-square box
    let r = record(120, 0.4, Lattice::Triangular, seed, 5_000, 120_000);
    assert!(r.snapshot.box_size[0] != r.snapshot.box_size[1]);
    let o = options();
    let a = analyse_recording(&r, &o);
    let (s2, c2) = swap(&r.snapshot, &r.collisions);
    let b = analyse_recording(
        &Recording {
            snapshot: s2,
            collisions: c2,
            end: r.end,
        },
        &o,
    );
    let close = |what: &str, x: f64, y: f64| {
        assert!(rel(x, y) < 1e-12, "seed {seed}: {what}: {x} vs {y}");
    };
    close(
        "heat x<->y",
        a.components.get("heat_x").unwrap(),
        b.components.get("heat_y").unwrap(),
    );
    close(
        "heat y<->x",
        a.components.get("heat_y").unwrap(),
        b.components.get("heat_x").unwrap(),
    );
    close(
        "D x<->y",
        a.components.get("diffusion_x").unwrap(),
        b.components.get("diffusion_y").unwrap(),
    );
    close(
        "shear xy",
        a.components.get("shear_xy").unwrap(),
        b.components.get("shear_xy").unwrap(),
    );
    close(
        "shear diag",
        a.components.get("shear_diagonal").unwrap(),
        b.components.get("shear_diagonal").unwrap(),
    );
    for (name, x, y) in [
        (
            "D",
            &a.coefficients[Transport::Diffusion],
            &b.coefficients[Transport::Diffusion],
        ),
        (
            "eta",
            &a.coefficients[Transport::ShearViscosity],
            &b.coefficients[Transport::ShearViscosity],
        ),
        (
            "zeta",
            &a.coefficients[Transport::BulkViscosity],
            &b.coefficients[Transport::BulkViscosity],
        ),
        (
            "lambda",
            &a.coefficients[Transport::HeatConductivity],
            &b.coefficients[Transport::HeatConductivity],
        ),
    ] {
        close(name, x.value, y.value);
        close(name, x.collisional, y.collisional);
    }
    close("Z", a.pressure.z, b.pressure.z);
    close("Pxx<->Pyy", a.pressure.tensor[0], b.pressure.tensor[1]);
    // the components are distinct measurements (not trivially equal)
    assert!(
        rel(
            a.components.get("heat_x").unwrap(),
            a.components.get("heat_y").unwrap()
        ) > 1e-6
    );
}

#[test]
fn free_flight_has_closed_form_curves() {
    // No collisions: r_i(t) = r_i + v_i t, G_K(τ) = R τ with constant rates R, G_C = 0.
    let n = 5;
    let v: Vec<[f64; 2]> = vec![
        [0.3, -0.2],
        [-0.7, 0.1],
        [0.2, 0.9],
        [0.4, -0.5],
        [-0.2, -0.3],
    ];
    let snap = Snapshot {
        time: 10.0,
        collisions: 0,
        box_size: [8.0, 6.0],
        positions: (0..n).map(|i| [1.0 + i as f64, 0.5 + i as f64]).collect(),
        images: vec![[1, -2]; n],
        velocities: v.clone(),
    };
    let o = AnalysisOptions {
        dt: Interval::Absolute(0.25),
        diffusion_dt_te: Some(0.1),
        fit_window_te: Some([0.5, 3.0]),
        dt_scan: vec![Interval::Absolute(0.25)],
        ..AnalysisOptions::default()
    };
    let replay = Replay::new(&snap, &o).unwrap();
    let t_e = replay.mean_free_time();
    let end = 10.0 + 40.0 * t_e;
    // (no event at all: a null one, dv = 0, breaks the collision rule the replay checks)
    let a = replay.finish(end).unwrap();
    let sum = |f: &dyn Fn([f64; 2]) -> f64| v.iter().map(|&w| f(w)).sum::<f64>();
    let e = |w: [f64; 2]| 0.5 * (w[0] * w[0] + w[1] * w[1]);
    let v2 = sum(&|w| w[0] * w[0] + w[1] * w[1]) / n as f64;
    let rxy = sum(&|w| w[0] * w[1]);
    let rd = sum(&|w| 0.5 * (w[0] * w[0] - w[1] * w[1]));
    let rx = sum(&|w| w[0] * e(w));
    let ry = sum(&|w| w[1] * e(w));
    let expect = |t: Transport| match t {
        Transport::Diffusion => v2,
        Transport::ShearViscosity => 0.5 * (rxy * rxy + rd * rd),
        Transport::HeatConductivity => 0.5 * (rx * rx + ry * ry),
        Transport::BulkViscosity => 0.0,
    };
    assert!(!a.curves.is_empty());
    for c in &a.curves {
        let k = expect(c.coefficient);
        for i in 0..c.lag_te.len() {
            let tau = c.lag_abs[i];
            let want = k * tau * tau;
            // the bulk moment is identically zero up to the round-off of its mean offset
            let tol = if c.coefficient == Transport::BulkViscosity {
                1e-9
            } else {
                1e-12 * want
            };
            assert!(
                (c.total[i] - want).abs() <= tol,
                "{} ({}) lag {tau}: {} vs {want}",
                c.coefficient,
                c.mode.name(),
                c.total[i]
            );
            if c.coefficient != Transport::BulkViscosity {
                assert!(c.collisional[i].abs() < 1e-20 && c.cross[i].abs() < 1e-20);
            }
        }
        // level 0 uses every grid point as an origin
        let points = if c.coefficient == Transport::Diffusion {
            ((end - 10.0) / (0.1 * t_e)).floor() as u64 + 1
        } else {
            ((end - 10.0) / 0.25).floor() as u64 + 1
        };
        assert_eq!(c.origins[0] as u64, points - 1, "{}", c.coefficient);
    }
    // the fitted value is the prefactor times the least-squares slope of k τ² over the window
    let c = a
        .curves
        .iter()
        .find(|c| c.coefficient == Transport::HeatConductivity)
        .unwrap();
    let pts: Vec<f64> = c
        .lag_te
        .iter()
        .zip(&c.lag_abs)
        .filter(|(l, _)| **l >= 0.5 - 1e-9 && **l <= 3.0 + 1e-9)
        .map(|(_, t)| *t)
        .collect();
    let m = pts.len() as f64;
    let tm = pts.iter().sum::<f64>() / m;
    let ym = pts.iter().map(|t| t * t).sum::<f64>() / m;
    let s = pts.iter().map(|t| (t - tm) * (t * t - ym)).sum::<f64>()
        / pts.iter().map(|t| (t - tm) * (t - tm)).sum::<f64>();
    let want = c.prefactor * expect(Transport::HeatConductivity) * s;
    assert!(
        rel(a.coefficients[Transport::HeatConductivity].value, want) < 1e-12,
        "{} vs {want}",
        a.coefficients[Transport::HeatConductivity].value
    );
    assert_eq!(
        c.prefactor,
        1.0 / (2.0 * 48.0 * a.temperature * a.temperature)
    );
    // free flight: sampled is exact
    let (x, y) = (
        entry(&a, KineticMode::Exact),
        entry(&a, KineticMode::Sampled),
    );
    assert!(
        rel(
            x.coefficients[Transport::ShearViscosity].value,
            y.coefficients[Transport::ShearViscosity].value
        ) < 1e-12
    );
}

#[test]
fn two_disks_bouncing_head_on() {
    // Two disks on the x axis of a 4 × 4 box approach at ±u, collide head-on (swapping their
    // velocities), separate, and meet again through the periodic boundary: first contact after
    // (2 − 1)/(2u), then one every (L − 2σ)/(2u). Built by hand, the way the engine records it.
    let (u, l) = (0.5, 4.0);
    let snap = Snapshot {
        time: 0.0,
        collisions: 0,
        box_size: [l, l],
        positions: vec![[1.0, 2.0], [3.0, 2.0]],
        images: vec![[0, 0]; 2],
        velocities: vec![[u, 0.0], [-u, 0.0]],
    };
    let count = 2000;
    let period = (l - 2.0) / (2.0 * u);
    let cols: Vec<Collision> = (0..count)
        .map(|k| {
            // disk 0 moves +x before even-numbered contacts (it is on the left: r_01 = −x̂)
            let s = if k % 2 == 0 { -1.0 } else { 1.0 };
            Collision {
                time: 1.0 / (2.0 * u) + k as f64 * period,
                i: 0,
                j: 1,
                r_ij: [s, 0.0],
                dv_i: [2.0 * u * s, 0.0],
            }
        })
        .collect();
    let end = cols.last().unwrap().time + 0.5 * period;
    let o = AnalysisOptions {
        fit_window_te: Some([2.0, 20.0]),
        ..AnalysisOptions::default()
    };
    let mut replay = Replay::new(&snap, &o).unwrap();
    for c in &cols {
        replay.push(c).unwrap();
    }
    let a = replay.finish(end).unwrap();
    // virial: Z = 1 + Σ r·δv / (2 t N k_BT) with r·δv = 2u, k_BT = E_kin/N = u²/2
    let kt = u * u / 2.0;
    let z_expect = 1.0 + count as f64 * 2.0 * u / (2.0 * end * 2.0 * kt);
    assert!(
        rel(a.pressure.z, z_expect) < 1e-12,
        "Z {} vs {z_expect}",
        a.pressure.z
    );
    assert!(rel(a.temperature, kt) < 1e-15);
    // v_y = 0 and y_ij = 0 throughout: the xy shear moment never moves; the heat rates
    // Σ v_x e = ±(u³/2 − u³/2) vanish and head-on swaps carry no energy (δe = 0)
    assert!(a.components.get("shear_xy").unwrap().abs() < 1e-20);
    assert!(
        a.components.get("heat_x").unwrap().abs() < 1e-20
            && a.components.get("heat_y").unwrap().abs() < 1e-20
    );
    // the (xx−yy)/2 moment: kinetic rate u² constant, jumps x_ij δv_x/2 = u every period:
    // G(t) = u² t + u · (number of collisions), a staircase around slope u² + u/period, whose
    // fluctuation is bounded: its slope-of-variance vanishes (no transport with two disks)
    let c = a
        .curves
        .iter()
        .find(|c| c.coefficient == Transport::BulkViscosity)
        .unwrap();
    // bulk: jumps r·δv/2 = u at every collision, variance of a bounded staircase
    assert!(c.total.iter().all(|&x| x <= u * u + 1e-9), "{:?}", c.total);
    // D: each disk oscillates: bounded MSD, so D ≈ 0
    assert!(
        a.coefficients[Transport::Diffusion].value.abs() < 1e-3,
        "{}",
        a.coefficients[Transport::Diffusion].value
    );
}

#[test]
fn combining_trajectories_gives_mean_and_standard_error() {
    let o = AnalysisOptions {
        fit_window_te: Some([2.0, 8.0]),
        ..AnalysisOptions::default()
    };
    let runs: Vec<Analysis> = (0..3u64)
        .map(|seed| {
            analyse_recording(
                &record(64, 0.2, Lattice::Square, 100 + seed, 2_000, 40_000),
                &o,
            )
        })
        .collect();
    let c = combine(&runs).unwrap();
    assert_eq!(c.trajectories, 3);
    let vals: Vec<f64> = runs
        .iter()
        .map(|a| a.coefficients[Transport::ShearViscosity].value)
        .collect();
    let mean = vals.iter().sum::<f64>() / 3.0;
    let sd = (vals.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / 2.0).sqrt();
    assert!(rel(c.coefficients[Transport::ShearViscosity].value, mean) < 1e-14);
    assert!(
        rel(
            c.coefficients[Transport::ShearViscosity].stderr.unwrap(),
            sd / 3f64.sqrt()
        ) < 1e-12
    );
    assert_eq!(
        c.time_origins,
        runs.iter().map(|a| a.time_origins).sum::<u64>()
    );
    // each combined curve carries the standard error across the trajectories at every lag
    // (one recording none); a file without it (written before) still reads
    for (k, curve) in c.curves.iter().enumerate() {
        assert!(runs[0].curves[k].total_stderr.is_empty());
        assert_eq!(curve.total_stderr.len(), curve.total.len());
        for (i, &se) in curve.total_stderr.iter().enumerate() {
            let g: Vec<f64> = runs.iter().map(|a| a.curves[k].total[i]).collect();
            let m = g.iter().sum::<f64>() / 3.0;
            let sd = (g.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / 2.0).sqrt();
            assert!(
                (se - sd / 3f64.sqrt()).abs() <= 1e-12 * sd.max(f64::MIN_POSITIVE),
                "{} lag {i}: {se} against {}",
                curve.coefficient,
                sd / 3f64.sqrt()
            );
        }
    }
    let mut old = serde_json::to_value(&c).unwrap();
    for curve in old["curves"].as_array_mut().unwrap() {
        curve.as_object_mut().unwrap().remove("total_stderr");
    }
    let old: Analysis = serde_json::from_value(old).unwrap();
    assert!(old.curves.iter().all(|c| c.total_stderr.is_empty()));
    let k = &c.coefficients[Transport::HeatConductivity];
    assert!((k.kinetic + k.collisional + k.cross - k.value).abs() < 1e-10 * k.value);
    // mismatched systems are refused
    let other = analyse_recording(&record(100, 0.2, Lattice::Square, 9, 2_000, 40_000), &o);
    assert!(combine(&[runs[0].clone(), other]).is_err());
}

#[test]
fn bad_streams_are_reported_with_the_collision_index() {
    let r = record(36, 0.2, Lattice::Square, 2, 500, 1_000);
    let o = AnalysisOptions::default();
    let mut replay = Replay::new(&r.snapshot, &o).unwrap();
    replay.push(&r.collisions[0]).unwrap();
    replay.push(&r.collisions[1]).unwrap();
    let mut late = r.collisions[2];
    late.time = r.collisions[0].time - 1.0;
    let e = replay.push(&late).unwrap_err().to_string();
    assert!(e.contains("collision #2"), "{e}");
    let mut bad = r.collisions[2];
    bad.j = 36;
    assert!(replay.push(&bad).is_err());
    bad.j = bad.i;
    assert!(replay.push(&bad).is_err());
    // an infinite time is refused (it used to emit grid points forever: a hang)
    let mut never = r.collisions[2];
    never.time = f64::INFINITY;
    let e = replay.push(&never).unwrap_err().to_string();
    assert!(e.contains("finite time"), "{e}");
    assert!(replay.clone().finish(f64::INFINITY).is_err());
    assert!(replay.clone().finish(r.collisions[1].time - 1.0).is_err());
    // so is a huge finite one, which would emit ~1e300 grid points (a hang as good as forever)
    never.time = 1e300;
    let e = replay.push(&never).unwrap_err().to_string();
    assert!(e.contains("damaged"), "{e}");
    assert!(replay.clone().finish(1e300).is_err());
    // a real gap is fine: the replay still takes the next collision
    replay.push(&r.collisions[2]).unwrap();
    // a window the recording cannot fill is an error that names the coefficient
    let short = AnalysisOptions {
        fit_window_te: Some([50.0, 90.0]),
        ..AnalysisOptions::default()
    };
    let e = analyse(&r.snapshot, r.collisions.iter().copied(), &short)
        .unwrap_err()
        .to_string();
    assert!(e.contains("fit window"), "{e}");
}

#[test]
fn replayed_positions_and_velocities_follow_the_engine() {
    let seed = 8;
    let config = SystemConfig {
        n: 200,
        nu: 0.35,
        lattice: Lattice::Square,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap();
    let plan = RunPlan {
        equilibrate_collisions: 2_000,
        measure: Measure::Collisions(300_000),
        sample_dt: None,
    };
    let mut rec = helfand_engine::MeasurementTape::new();
    run(&mut sim, &plan, &mut rec).unwrap();
    let mut replay = Replay::new(rec.start.as_ref().unwrap(), &AnalysisOptions::default()).unwrap();
    for c in &rec.collisions {
        replay.push(c).unwrap();
    }
    let t = sim.state().time();
    let pos = replay.unfolded_positions(t);
    let vel = replay.velocities();
    let mut worst = 0.0f64;
    for i in 0..200 {
        let p = sim.state().unfolded_position(i);
        let v = sim.state().velocity(i);
        worst = worst
            .max((p[0] - pos[i][0]).abs())
            .max((p[1] - pos[i][1]).abs());
        assert!(
            (v[0] - vel[i][0]).abs() < 1e-12 && (v[1] - vel[i][1]).abs() < 1e-12,
            "seed {seed}: disk {i} velocity {v:?} vs {:?}",
            vel[i]
        );
    }
    // the engine rebases its clocks; the replay integrates from the snapshot: round-off only
    assert!(
        worst < 1e-8,
        "seed {seed}: unfolded positions differ by {worst}"
    );
}

#[test]
fn sampled_error_grows_with_dt_and_exact_does_not_depend_on_the_scan() {
    let seed = 31;
    let r = record(144, 0.3, Lattice::Square, seed, 5_000, 200_000);
    let scan = AnalysisOptions {
        fit_window_te: Some([2.0, 10.0]),
        dt: Interval::EnskogTimes(0.02),
        dt_scan: vec![Interval::EnskogTimes(0.02), Interval::EnskogTimes(2.0)],
        ..AnalysisOptions::default()
    };
    let a = analyse_recording(&r, &scan);
    let gap = |dt: f64| {
        let pick = |m: KineticMode| {
            a.dt_scan
                .iter()
                .find(|e| (e.dt_te - dt).abs() < 1e-9 && e.mode == m)
                .unwrap()
                .coefficients[Transport::ShearViscosity]
                .value
        };
        (pick(KineticMode::Sampled) - pick(KineticMode::Exact)).abs()
    };
    assert!(
        gap(0.02) * 10.0 < gap(2.0),
        "seed {seed}: sampled-exact gap {} at 0.02 t_E vs {} at 2 t_E",
        gap(0.02),
        gap(2.0)
    );
    assert!(
        gap(0.02) < 0.01 * a.coefficients[Transport::ShearViscosity].value,
        "seed {seed}"
    );
    // the exact-only fast path gives the same headline numbers as the two-mode path
    let plain = AnalysisOptions {
        dt_scan: vec![],
        ..scan.clone()
    };
    let b = analyse_recording(&r, &plain);
    assert_eq!(
        a.coefficients[Transport::ShearViscosity],
        b.coefficients[Transport::ShearViscosity],
        "seed {seed}"
    );
    assert_eq!(
        a.coefficients[Transport::BulkViscosity],
        b.coefficients[Transport::BulkViscosity],
        "seed {seed}"
    );
    assert_eq!(
        a.coefficients[Transport::HeatConductivity],
        b.coefficients[Transport::HeatConductivity],
        "seed {seed}"
    );
}
