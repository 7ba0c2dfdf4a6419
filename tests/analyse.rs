//! End-to-end: record trajectories, analyse them, as the README shows.

mod common;

use common::{assert_one_line_error, helfand, json, scratch};

#[test]
fn trajectories_then_analyse_gives_every_coefficient_with_parts_and_errors() {
    let dir = scratch("traj");
    let d = dir.join("runs");
    let d = d.to_str().unwrap();
    let sim = json(&[
        "simulate",
        "--n",
        "200",
        "--nu",
        "0.3",
        "--seed",
        "11",
        "--trajectories",
        "3",
        "--collisions-per-disk",
        "1200",
        "--record-dir",
        d,
        "--json",
    ]);
    assert_eq!(sim["trajectories"], 3);
    let seeds: Vec<u64> = sim["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [11, 12, 13]);
    for s in &seeds {
        assert!(dir.join("runs").join(format!("seed-{s}.mcap")).is_file());
    }
    let a = json(&["analyse", d, "--json"]);
    assert_eq!(a["trajectories"], 3);
    assert_eq!(a["n"], 200);
    assert_eq!(a["mode"], "exact");
    assert!(a["time_origins"].as_u64().unwrap() > 1000);
    assert!(a["dt"].as_f64().unwrap() > 0.0);
    for name in [
        "diffusion",
        "shear_viscosity",
        "bulk_viscosity",
        "heat_conductivity",
    ] {
        let c = &a[name];
        // the convergence rule either found a plateau (a value with its parts, errors and
        // window) or says there is none: no value at all, the largest lag and a bound
        match c["status"].as_str().unwrap() {
            "plateau" => {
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
                    assert!(!c[key].is_null(), "{name}.{key} missing: {c}");
                }
                let parts = c["kinetic"].as_f64().unwrap()
                    + c["collisional"].as_f64().unwrap()
                    + c["cross"].as_f64().unwrap();
                let value = c["value"].as_f64().unwrap();
                assert!(
                    (parts - value).abs() <= 1e-9 * value.abs(),
                    "{name}: parts {parts} vs {value}"
                );
                assert!(value > 0.0, "{name} = {value}");
                let conv = &c["convergence"];
                let stat = conv["statistical_stderr"].as_f64().unwrap();
                let sys = conv["window_systematic"].as_f64().unwrap();
                let se = c["stderr"].as_f64().unwrap();
                assert!((se - stat.hypot(sys)).abs() <= 1e-12 * se, "{name}: {conv}");
            }
            "no_plateau" => {
                for key in ["value", "stderr", "kinetic", "ratio_enskog"] {
                    assert!(c[key].is_null(), "{name}.{key} is a number: {c}");
                }
                let conv = &c["convergence"];
                assert!(conv["largest_lag"].as_f64().unwrap() > 0.0, "{c}");
                assert!(
                    !conv["lower_bound"].is_null() || !conv["upper_bound"].is_null(),
                    "{c}"
                );
            }
            other => panic!("{name}: status {other}: {c}"),
        }
    }
    // the analyser's Z is the mean of the simulator's online Z of the same runs
    let z_sim = sim["z_virial_mean"].as_f64().unwrap();
    let z_an = a["pressure"]["z"].as_f64().unwrap();
    assert!((z_an / z_sim - 1.0).abs() < 1e-12, "{z_an} vs {z_sim}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dt_scan_and_curves() {
    let dir = scratch("scan");
    let rec = dir.join("a.mcap");
    let rec = rec.to_str().unwrap();
    json(&[
        "simulate",
        "--n",
        "256",
        "--nu",
        "0.3",
        "--collisions-per-disk",
        "600",
        "--record",
        rec,
        "--json",
    ]);
    let csv = dir.join("curves.csv");
    let a = json(&[
        "analyse",
        rec,
        "--dt-scan",
        "0.1,3",
        "--curves",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let scan = a["dt_scan"].as_array().unwrap();
    let eta = |dt: f64, mode: &str| {
        scan.iter()
            .find(|e| (e["dt"].as_f64().unwrap() - dt).abs() < 1e-12 && e["mode"] == mode)
            .map(|e| e["shear_viscosity"]["value"].as_f64().unwrap())
            .unwrap_or_else(|| panic!("no scan entry {dt} {mode}"))
    };
    // at small dt the paper's sampled increments agree with the exact ones; at 3 t_E they do not
    assert!((eta(0.1, "sampled") / eta(0.1, "exact") - 1.0).abs() < 0.02);
    assert!((eta(3.0, "sampled") / eta(3.0, "exact") - 1.0).abs() > 0.05);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.contains("lag") && header.contains("kinetic"),
        "{header}"
    );
    assert!(text.lines().count() > 20);
    // D's local slope, scaled to Enskog, is a D/D_E: at nu = 0.3 between the Enskog value and the
    // 2D-tail-enhanced plateau (≈ 1.2-1.5), wherever the curve is past the ballistic start
    let cols: Vec<&str> = header.split(',').collect();
    let col = |name: &str| cols.iter().position(|c| *c == name).unwrap();
    let (lag, local) = (col("lag"), col("local_slope_enskog"));
    let slopes: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[0] == "diffusion" && r[lag].parse::<f64>().unwrap() >= 10.0)
        .map(|r| r[local].parse().unwrap())
        .collect();
    assert!(!slopes.is_empty());
    for s in &slopes {
        assert!((0.9..1.8).contains(s), "D/D_E local slope {s}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// D's automatic window under the convergence rule: from the finite-box cut-off 3 τ_box on when
/// the recording reaches it; no value, with the reason, when the recording is too short;
/// `--fit-window-diffusion` moves D's fit alone and prints the automatic choice beside it.
#[test]
fn diffusion_window_reaches_the_box_cut_off_or_says_it_does_not() {
    let dir = scratch("dwindow");
    let record = |name: &str, seed: &str, per_disk: &str| {
        common::record_small(&dir.join(name), seed, per_disk)
    };
    let long = record("long.mcap", "5", "6000");
    let a = json(&["analyse", &long, "--json"]);
    let tau = a["box_relaxation_time"].as_f64().unwrap();
    // 64 disks at nu = 0.3: a tenth of the N = 625 box's relaxation time (58.7 t_E), as L^2
    assert!(
        (tau / (58.73 * 64.0 / 625.0) - 1.0).abs() < 0.01,
        "tau_box {tau}"
    );
    let d = &a["diffusion"];
    let conv = &d["convergence"];
    assert!(
        (conv["box_cutoff"].as_f64().unwrap() - 3.0 * tau).abs() < 1e-9,
        "{conv}"
    );
    assert_eq!(conv["box_cutoff_reached"], true, "{conv}");
    assert_eq!(d["status"], "plateau", "{d}");
    let start = d["fit_window"][0].as_f64().unwrap();
    assert!(
        start >= 3.0 * tau - 1e-9,
        "window {} vs 3 tau_box {}",
        d["fit_window"],
        3.0 * tau
    );
    // every candidate window is listed, with its slope and error
    let windows = conv["windows"].as_array().unwrap();
    assert!(windows.len() >= 5, "{conv}");
    assert!(windows
        .iter()
        .all(|w| !w["value"].is_null() && !w["stderr"].is_null()));

    // D's own window moves D's fit only, and beyond --max-lag (D's lags follow it); the
    // automatic choice is reported beside it
    let own = "12:90";
    let fixed = json(&[
        "analyse",
        &long,
        "--fit-window-diffusion",
        own,
        "--max-lag",
        "30",
        "--json",
    ]);
    let fd = &fixed["diffusion"];
    assert_eq!(fd["status"], "fixed_window");
    assert_eq!(fd["fit_window"][0], 12.0);
    assert_eq!(fd["fit_window"][1], 90.0);
    assert_eq!(fd["convergence"]["automatic"]["status"], "plateau", "{fd}");
    assert_ne!(fd["value"], d["value"]);
    let out = helfand(&["analyse", &long, "--fit-window-diffusion", own]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("automatic: "), "{table}");

    // a short recording: no D, the reason, and no number anywhere in D's value fields
    let short = record("short.mcap", "6", "150");
    let a = json(&["analyse", &short, "--json"]);
    assert_eq!(a["diffusion"]["status"], "no_plateau", "{}", a["diffusion"]);
    assert!(a["diffusion"]["value"].is_null() && a["diffusion"]["ratio_enskog"].is_null());
    let notes = a["diffusion"]["convergence"]["notes"].to_string();
    assert!(notes.contains("the rule needs 3"), "{notes}");
    let out = helfand(&["analyse", &short]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("D        no plateau"), "{table}");

    // recordings of different lengths combine (curves over the common lags); the rule sees
    // only the windows both have, so the short one leaves D without a plateau
    let both = json(&["analyse", &long, &short, "--json"]);
    assert_eq!(both["trajectories"], 2);
    assert_eq!(both["diffusion"]["status"], "no_plateau");
    let csv = dir.join("both.csv");
    let out = helfand(&["analyse", &long, &short, "--curves", csv.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The committed fixture (64 disks, ν = 0.5, short) is far from D's plateau: the rule finds none,
/// gives no value, and its lower bound lies above the slope of the first window (the 2D tail
/// still raises it).
#[test]
fn drifting_d_slope_is_reported() {
    let a = json(&[
        "analyse",
        "recordings/fixtures/n64-nu0.5-seed7.mcap",
        "--json",
    ]);
    let d = &a["diffusion"];
    assert_eq!(d["status"], "no_plateau", "{d}");
    assert!(d["value"].is_null());
    let out = helfand(&["analyse", "recordings/fixtures/n64-nu0.5-seed7.mcap"]);
    assert!(out.status.success());
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("D        no plateau"), "{table}");
}

#[test]
fn bad_inputs_give_one_line_errors() {
    let dir = scratch("bad");
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"this is not a recording").unwrap();
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "analyse".into(),
                dir.join("missing.mcap").display().to_string(),
            ],
            "missing.mcap",
        ),
        (
            vec!["analyse".into(), junk.display().to_string()],
            "junk.mcap",
        ),
        (
            vec!["analyse".into(), empty.display().to_string()],
            "no .mcap",
        ),
        (
            vec![
                "analyse".into(),
                junk.display().to_string(),
                "--fit-window".into(),
                "5:2".into(),
            ],
            "--fit-window",
        ),
        (
            vec![
                "analyse".into(),
                junk.display().to_string(),
                "--fit-window-diffusion".into(),
                "3".into(),
            ],
            "--fit-window-diffusion",
        ),
        (
            vec![
                "analyse".into(),
                junk.display().to_string(),
                "--dt".into(),
                "-1".into(),
            ],
            "--dt",
        ),
        (
            vec![
                "analyse".into(),
                junk.display().to_string(),
                "--mode".into(),
                "fast".into(),
            ],
            "--mode",
        ),
        (
            vec!["simulate".into(), "--trajectories".into(), "2".into()],
            "--record",
        ),
    ];
    for (args, needle) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_one_line_error(&args, needle);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_cli_defaults_are_the_library_defaults() {
    // the defaults are written once, in AnalysisOptions::default(); the CLI must not carry its own
    let defaults = helfand_analysis::AnalysisOptions::default();
    let helfand_analysis::Interval::EnskogTimes(dt_te) = defaults.dt else {
        panic!("the default dt is in t_E: {:?}", defaults.dt)
    };
    let a = json(&[
        "analyse",
        "recordings/fixtures/n64-nu0.5-seed7.mcap",
        "--json",
    ]);
    assert_eq!(a["dt"].as_f64(), Some(dt_te), "{a}");
    assert_eq!(a["mode"].as_str(), Some(defaults.mode.name()), "{a}");
    let explicit = json(&[
        "analyse",
        "recordings/fixtures/n64-nu0.5-seed7.mcap",
        "--json",
        "--dt",
        &dt_te.to_string(),
        "--max-lag",
        &defaults.max_lag_te.to_string(),
        "--mode",
        defaults.mode.name(),
    ]);
    assert_eq!(a, explicit);
}

/// `--green-kubo` adds the GK cross-check to the JSON, the table and the curves CSV.
#[test]
fn green_kubo_is_reported_in_json_table_and_curves() {
    let rec = "recordings/fixtures/n64-nu0.5-seed7.mcap";
    let a = json(&[
        "analyse",
        rec,
        "--green-kubo",
        "--green-kubo-max-lag",
        "30",
        "--json",
    ]);
    let g = &a["green_kubo"];
    for key in [
        "diffusion",
        "shear_viscosity",
        "bulk_viscosity",
        "heat_conductivity",
    ] {
        let c = &g[key];
        let running = c["running"].as_array().unwrap();
        assert!(running.len() > 10, "{key}: {c}");
        assert!(c["helfand_source"].is_string(), "{key}: {c}");
    }
    assert!(g["vacf_normalised"].as_array().unwrap().len() >= 20);
    let out = helfand(&["analyse", rec, "--green-kubo"]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("Green-Kubo"), "{table}");
    let dir = scratch("gk");
    let csv = dir.join("gk.csv");
    let out = helfand(&[
        "analyse",
        rec,
        "--green-kubo",
        "--curves",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text
        .lines()
        .any(|l| l.starts_with("green_kubo_shear_viscosity,")));
    // without the flag: no GK at all
    let plain = json(&["analyse", rec, "--json"]);
    assert!(plain.get("green_kubo").is_none());
    let _ = std::fs::remove_dir_all(&dir);
}
