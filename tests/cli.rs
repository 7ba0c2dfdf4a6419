//! End-to-end tests of the `helfand` binary: what a user types, what they get.

mod common;

use common::{assert_one_line_error, helfand, json};

#[test]
fn simulate_json_has_the_documented_keys_and_sane_physics() {
    let v = json(&[
        "simulate",
        "--n",
        "400",
        "--nu",
        "0.3",
        "--seed",
        "3",
        "--collisions-per-disk",
        "300",
        "--json",
    ]);
    for key in [
        "n",
        "nu",
        "seed",
        "lattice",
        "collisions",
        "time",
        "collision_rate_per_disk",
        "z_virial",
        "z_virial_stderr",
        "z_from_collision_rate",
        "pressure_tensor",
        "enskog",
        "energy_drift_relative",
        "momentum",
        "wall_seconds",
        "collisions_per_second",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
    for key in ["xx", "yy", "xy"] {
        assert!(v["pressure_tensor"][key].is_f64(), "{key}");
    }
    for key in ["z", "g2", "collision_rate_per_disk"] {
        assert!(v["enskog"][key].is_f64(), "{key}");
    }
    assert_eq!(v["n"], 400);
    assert_eq!(v["lattice"], "square");
    // 300 collisions per disk = 300 · N / 2 collisions
    assert_eq!(v["collisions"], 60_000);
    let z = v["z_virial"].as_f64().unwrap();
    assert!((z - 2.0633).abs() < 0.05 * 2.0633, "Z = {z}");
    assert!(v["energy_drift_relative"].as_f64().unwrap() < 1e-12);
    // P_xx + P_yy over 2 is Z n kT
    let p = &v["pressure_tensor"];
    let n_density = 4.0 * 0.3 / std::f64::consts::PI;
    let trace = (p["xx"].as_f64().unwrap() + p["yy"].as_f64().unwrap()) / 2.0;
    assert!((trace / n_density - z).abs() < 1e-9);
}

#[test]
fn done_when_check_z_at_nu_03() {
    // the acceptance command: Z within 0.5 % of 2.0633
    let v = json(&[
        "simulate",
        "--n",
        "4096",
        "--nu",
        "0.3",
        "--collisions-per-disk",
        "300",
        "--json",
    ]);
    let z = v["z_virial"].as_f64().unwrap();
    assert!((z / 2.0633 - 1.0).abs() < 0.005, "Z = {z}");
}

#[test]
fn simulate_without_arguments_prints_a_table() {
    let out = helfand(&["simulate"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("N = 1024, nu = 0.5"), "{text}");
    assert!(text.contains("Z (virial)"), "{text}");
    assert!(text.contains("M collisions/s"), "{text}");
}

#[test]
fn time_limited_runs_stop_at_the_requested_time() {
    let v = json(&[
        "simulate",
        "--n",
        "200",
        "--nu",
        "0.5",
        "--time-abs",
        "3.5",
        "--json",
    ]);
    assert!((v["time"].as_f64().unwrap() - 3.5).abs() < 1e-9, "{v}");
    // plain --time is in Enskog mean free times, like --sample-dt
    let v = json(&[
        "simulate", "--n", "200", "--nu", "0.5", "--time", "20", "--json",
    ]);
    let t_e = v["enskog"]["mean_free_time"].as_f64().unwrap();
    assert!(
        (v["time"].as_f64().unwrap() - 20.0 * t_e).abs() < 1e-9,
        "{v}"
    );
    assert!(t_e < 0.5, "t_E at nu = 0.5 is well below 1: {t_e}");
}

#[test]
fn theory_json_matches_henderson_at_half_packing() {
    let v = json(&["theory", "--nu", "0.5", "--json"]);
    let h = &v["henderson"];
    assert!((h["g2"].as_f64().unwrap() - 3.125).abs() < 1e-12);
    assert!((h["z"].as_f64().unwrap() - 4.125).abs() < 1e-12);
    // well below nu_c, Luding's contact value is Henderson's
    assert!((v["luding"]["g2"].as_f64().unwrap() / 3.125 - 1.0).abs() < 1e-6);
    let out = helfand(&["theory", "--nu", "0.3"]);
    assert!(String::from_utf8(out.stdout)
        .unwrap()
        .contains("heat conductivity"));
}

#[test]
fn bad_arguments_give_one_line_naming_the_argument() {
    let cases: &[(&[&str], &str)] = &[
        (&["simulate", "--nu", "-1"], "--nu"),
        (&["simulate", "--nu", "0"], "--nu"),
        (&["simulate", "--nu", "0.8"], "--nu"),
        (
            &["simulate", "--nu", "0.95", "--lattice", "triangular"],
            "--nu",
        ),
        (&["simulate", "--n", "1"], "--n"),
        (&["simulate", "--n", "-4"], "--n"),
        (&["simulate", "--n", "2", "--nu", "0.5"], "--n"),
        (&["simulate", "--time", "nan"], "--time"),
        (&["simulate", "--time", "-2"], "--time"),
        (
            &["simulate", "--collisions-per-disk", "-5"],
            "--collisions-per-disk",
        ),
        (&["simulate", "--equilibrate", "inf"], "--equilibrate"),
        (&["simulate", "--sample-dt", "0"], "--sample-dt"),
        (&["simulate", "--lattice", "hex"], "--lattice"),
        (
            &["simulate", "--time", "1", "--collisions-per-disk", "3"],
            "--time",
        ),
        (&["theory", "--nu", "0.95"], "--nu"),
        (&["theory", "--nu", "abc"], "--nu"),
        (&["simulate", "--snapshot-every", "3"], "--record"),
        (&["simulate", "--snapshot-every-abs", "3"], "--record"),
        (
            &["simulate", "--time", "1", "--time-abs", "1"],
            "--time-abs",
        ),
        (
            &["simulate", "--sample-dt", "1", "--sample-dt-abs", "1"],
            "--sample-dt-abs",
        ),
        (&["simulate", "--chunk-size", "4096"], "--record"),
        (&["bench-record"], "bench-record"),
        (&["bench", "record", "--n", "1"], "--n"),
        (&["bench", "--repeat", "0"], "--repeat"),
        (&["bench", "--max-n", "1000"], "selects no state"),
        (&["bench", "record", "--repeat", "0"], "--repeat"),
        (&["bench", "--n", "1000"], "--nu"),
        (&["bench", "--nu", "0.5"], "--n"),
        (
            &["bench", "--n", "1024", "--nu", "0.5", "--max-n", "10"],
            "--max-n",
        ),
        (
            &["bench", "--n", "1009", "--nu", "0.5"],
            "use N = 1008 or 1012",
        ),
        (&["bench", "--n", "1", "--nu", "0.5"], "--n"),
        (&["bench", "--n", "1024", "--nu", "0.95"], "--nu"),
        (&["bench", "--n", "1024", "--nu", "nan"], "--nu"),
    ];
    for (args, name) in cases {
        assert_one_line_error(args, name);
    }
}

/// Output into a pipe whose reader has gone (`helfand … | head -c1`) ends the program quietly,
/// as SIGPIPE ends other Unix tools; before, every command panicked with exit 101.
#[cfg(unix)]
#[test]
fn a_closed_stdout_pipe_ends_quietly_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/recordings/fixtures/n64-nu0.5-seed7.mcap"
    );
    for args in [
        &["theory", "--nu", "0.3"][..],
        &["info", fixture][..],
        &["analyse", fixture][..],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader); // every write to stdout now fails with EPIPE
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_helfand"))
            .args(args)
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_ne!(out.status.code(), Some(101), "{args:?}: {err}");
        assert_eq!(
            out.status.signal(),
            Some(13),
            "{args:?}: {:?}, {err}",
            out.status
        );
    }
}

#[test]
fn info_warns_and_verify_fails_when_the_run_metadata_differs_from_the_run_message() {
    // one flipped byte in the helfand.run metadata (outside every chunk, no CRC of its own):
    // ν 0.5 → 0.6 there, while the CRC-checked run message in chunk 1 still says 0.5
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/recordings/fixtures/n64-nu0.5-seed7.mcap"
    );
    let mut bytes = std::fs::read(fixture).unwrap();
    let at = bytes.windows(9).position(|w| w == b"\"nu\":0.5,").unwrap();
    bytes[at + 7] = b'6';
    let dir = common::scratch("metadata-mismatch");
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let damaged = damaged.to_str().unwrap();

    let out = helfand(&["info", damaged]);
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains("nu = 0.5,"), "{stdout}");
    assert!(
        stderr.starts_with("warning: ")
            && stderr.contains("nu = 0.6 in the metadata, 0.5 in the message"),
        "{stderr}"
    );
    let info = json(&["info", damaged, "--json"]);
    assert_eq!(info["nu"], 0.5);
    assert!(info["description_mismatch"].is_string(), "{info}");
    assert_eq!(
        json(&["info", fixture, "--json"])["description_mismatch"],
        serde_json::Value::Null
    );

    assert_one_line_error(
        &["verify", damaged],
        "differs from the run message in chunk 1",
    );
}

#[test]
fn a_run_larger_than_the_available_memory_is_refused_with_its_estimate() {
    // 10⁹ disks need ~146 GiB; it used to allocate until the machine thrashed
    let Some(available) = helfand_study::available_memory_bytes() else {
        eprintln!("skipped: no MemAvailable in /proc/meminfo on this machine");
        return;
    };
    if available > 140 << 30 {
        eprintln!("skipped: this machine has {available} bytes available");
        return;
    }
    assert_one_line_error(
        &["simulate", "--n", "1000000000"],
        "this run needs about 145.866 GiB of memory but only",
    );
    assert_one_line_error(
        &["simulate", "--n", "1000000000"],
        "--allow-large to run anyway",
    );
}

/// `helfand bench` runs for minutes: it first says on stderr what it will run and about how long,
/// and stdout stays the table.
#[test]
fn bench_announces_its_plan_and_duration_on_stderr() {
    let out = helfand(&["bench", "--max-n", "1024", "--repeat", "1"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("helfand bench: 1 state(s) (N = 1024 at nu = 0.5)")
            && err.contains("collisions, about 1 s"),
        "{err}"
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.starts_with("| N | nu |"), "{table}");
    assert!(table.contains("| 1024 | 0.5 | 2000000 |"), "{table}");
}

/// `bench --n N --nu NU` times that one state and nothing else.
#[test]
fn bench_times_one_state_given_by_n_and_nu() {
    let out = helfand(&["bench", "--n", "1008", "--nu", "0.6", "--repeat", "1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = table.lines().skip(2).collect();
    assert_eq!(rows.len(), 1, "{table}");
    assert!(rows[0].starts_with("| 1008 | 0.6 | 2000000 |"), "{table}");
    // the share of the heap on huge pages: a percentage, or "unknown" off Linux; 1008 disks
    // (~135 kB) are below the size the engine asks huge pages for
    let header: Vec<&str> = table.lines().next().unwrap().split('|').collect();
    let column = header
        .iter()
        .position(|h| h.trim() == "heap on huge pages")
        .expect("a huge-page column");
    let cell = rows[0].split('|').nth(column).unwrap().trim();
    assert!(cell == "unknown" || cell.ends_with(" %"), "{table}");
    // the locality figure: the rate over that of N = 1000 at the same nu, a positive number
    let column = header
        .iter()
        .position(|h| h.trim() == "rate / rate at N = 1000")
        .expect("a locality column");
    let figure: f64 = rows[0]
        .split('|')
        .nth(column)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(figure > 0.0 && figure.is_finite(), "{table}");
}

/// `--lattice square` times the square start, which N = 625 needs (odd: no triangular crystal).
#[test]
fn bench_times_a_square_start() {
    let args = ["bench", "--n", "625", "--nu", "0.5", "--repeat", "1"];
    assert_one_line_error(&args, "no triangular");
    let out = helfand(&[&args[..], &["--lattice", "square"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("| 625 | 0.5 | 2000000 |"),
        "{table}"
    );
}
