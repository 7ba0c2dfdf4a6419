//! End-to-end tests of recording: `simulate --record`, `info`, `verify`, `recover`, the committed
//! fixture, and stopping a recording run with SIGINT.

mod common;

use common::ok_in as ok;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const FIXTURE: &str = "recordings/fixtures/n64-nu0.5-seed7.mcap";
/// The command of recordings/fixtures/README.md, without the output path.
const FIXTURE_ARGS: &[&str] = &[
    "simulate",
    "--n",
    "64",
    "--nu",
    "0.5",
    "--seed",
    "7",
    "--equilibrate",
    "10",
    "--collisions-per-disk",
    "300",
    "--sample-dt",
    "1",
    "--snapshot-every-abs",
    "2",
    "--record-equilibration",
    "--chunk-size",
    "65536",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn temp_dir(name: &str) -> PathBuf {
    common::scratch(&format!("cli-{name}"))
}

/// A failing command: non-zero exit and exactly one line on stderr, which is returned.
fn fails(dir: &Path, args: &[&str]) -> String {
    common::fails_in(dir, args).1
}

/// Runs `helfand` in `dir`, sends it SIGINT after 800 ms (the handler is installed before the run
/// starts, so the run has time to collide), and returns what it printed and its exit status.
fn interrupted_after_800_ms(dir: &Path, args: &[&str]) -> std::process::Output {
    let child = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

fn info(dir: &Path, file: &str) -> Value {
    serde_json::from_str(&ok(dir, &["info", file, "--json"])).expect("JSON")
}

#[test]
fn a_bare_file_name_goes_into_recordings_and_info_matches_simulate() {
    let dir = temp_dir("bare");
    let out = ok(
        &dir,
        &[
            "simulate",
            "--n",
            "100",
            "--seed",
            "3",
            "--collisions-per-disk",
            "100",
            "--record",
            "run.mcap",
            "--json",
        ],
    );
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(dir.join("recordings/run.mcap").is_file());
    assert_eq!(v["recording"]["collisions"], 5000, "seed 3: {v}");
    let i = info(&dir, "recordings/run.mcap");
    assert_eq!(i["collisions"], 5000);
    assert_eq!(i["n"], 100);
    assert_eq!(i["seed"], 3);
    assert_eq!(i["end_reason"], "completed");
    assert_eq!(i["snapshots"], 2, "measurement start and end");
    assert!(i["bytes_per_collision"].as_f64().unwrap() > 10.0);
    assert!(i["time_span"].as_f64().unwrap() > 0.0);
    assert!(ok(&dir, &["info", "recordings/run.mcap"]).contains("collisions: 5000"));
}

#[test]
fn verify_passes_at_three_densities() {
    let dir = temp_dir("densities");
    for (nu, lattice, seed) in [
        ("0.1", "square", "1"),
        ("0.5", "square", "2"),
        ("0.85", "triangular", "3"),
    ] {
        let file = format!("nu{nu}.mcap");
        ok(
            &dir,
            &[
                "simulate",
                "--n",
                "100",
                "--nu",
                nu,
                "--lattice",
                lattice,
                "--seed",
                seed,
                "--equilibrate",
                "20",
                "--collisions-per-disk",
                "200",
                "--snapshot-every-abs",
                "0.5",
                "--record-equilibration",
                "--record",
                &file,
            ],
        );
        let path = format!("recordings/{file}");
        let out = ok(&dir, &["verify", &path]);
        assert!(
            out.starts_with("ok: 11000 collisions"),
            "nu {nu} seed {seed}: {out}"
        );
    }
}

#[test]
fn todays_code_recreates_the_fixture_byte_for_byte() {
    let dir = temp_dir("fixture");
    let mut args: Vec<&str> = FIXTURE_ARGS.to_vec();
    args.extend(["--record", "again.mcap"]);
    ok(&dir, &args);
    let committed = std::fs::read(root().join(FIXTURE)).expect("the committed fixture");
    let fresh = std::fs::read(dir.join("recordings/again.mcap")).unwrap();
    assert!(
        committed == fresh,
        "{FIXTURE} is not re-created byte for byte ({} vs {} bytes): if the engine's trajectory or the \
         format changed on purpose, regenerate it with the command in recordings/fixtures/README.md",
        committed.len(),
        fresh.len()
    );
    assert!(committed.len() <= 1 << 20, "fixtures stay under 1 MB");
}

#[test]
fn the_fixture_reads_and_verifies() {
    let dir = root();
    let i = info(&dir, FIXTURE);
    assert_eq!(i["collisions"], 9920);
    assert_eq!(i["first_event"], 0);
    assert_eq!(i["n"], 64);
    assert_eq!(i["format_version"], 1);
    assert_eq!(i["description"]["record_equilibration"], true);
    let out = ok(&dir, &["verify", FIXTURE]);
    assert!(out.starts_with("ok: 9920 collisions"), "{out}");
}

#[test]
fn cut_copies_of_the_fixture_are_truncated_and_recover() {
    let dir = temp_dir("cut");
    let bytes = std::fs::read(root().join(FIXTURE)).unwrap();
    let len = bytes.len();
    let mut recovered_counts = Vec::new();
    for (k, at) in [len / 5, len / 2, len * 4 / 5, len - 100, len - 1]
        .into_iter()
        .enumerate()
    {
        let broken = format!("cut{k}.mcap");
        std::fs::write(dir.join(&broken), &bytes[..at]).unwrap();
        let err = fails(&dir, &["info", &broken]);
        assert!(err.contains("truncated"), "cut at {at}: {err}");
        assert!(err.contains("recoverable"), "cut at {at}: {err}");
        let fixed = format!("fixed{k}.mcap");
        ok(&dir, &["recover", &broken, &fixed]);
        let i = info(&dir, &fixed);
        assert_eq!(i["end_reason"], "recovered");
        let n = i["collisions"].as_u64().unwrap();
        // the error's count is the recovered count
        assert!(
            err.contains(&format!(": {n} complete collision events")),
            "{err} vs {n}"
        );
        assert!(ok(&dir, &["verify", &fixed]).starts_with(&format!("ok: {n} collisions")));
        recovered_counts.push(n);
    }
    assert!(
        recovered_counts.windows(2).all(|w| w[0] <= w[1]),
        "{recovered_counts:?}"
    );
    assert!(
        recovered_counts[0] > 0,
        "64 KiB chunks: a cut at 20 % keeps some events"
    );
    assert!(
        *recovered_counts.last().unwrap() > 9000,
        "{recovered_counts:?}"
    );
}

#[test]
fn recording_errors_are_one_line() {
    let dir = temp_dir("errors");
    let err = fails(&dir, &["info", "missing.mcap"]);
    assert!(err.contains("missing.mcap"), "{err}");
    std::fs::write(dir.join("text.mcap"), "just text\n").unwrap();
    let err = fails(&dir, &["verify", "text.mcap"]);
    assert!(err.contains("not an MCAP file"), "{err}");
    let err = fails(&dir, &["simulate", "--snapshot-every", "1"]);
    assert!(err.contains("required"), "{err}");
    let err = fails(
        &dir,
        &["simulate", "--n", "50", "--record", "text.mcap/x.mcap"],
    );
    assert!(err.contains("text.mcap"), "{err}");
}

#[test]
fn one_run_records_into_a_file_and_trajectories_into_a_folder_and_mixing_them_fails() {
    let dir = temp_dir("file-or-folder");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    let short = ["simulate", "--n", "50", "--collisions-per-disk", "10"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        short.iter().chain(extra).copied().collect()
    };
    let err = fails(&dir, &with(&["--trajectories", "2", "--record", "a.mcap"]));
    assert!(err.contains("--record-dir"), "{err}");
    let err = fails(&dir, &with(&["--record-dir", "runs"]));
    assert!(err.contains("--trajectories"), "{err}");
    let err = fails(&dir, &with(&["--record", "runs"]));
    assert!(err.contains("is a folder"), "{err}");
    let err = fails(&dir, &with(&["--record", "a.mcap", "--record-dir", "runs"]));
    assert!(err.contains("cannot be used with"), "{err}");
    // nothing was written by the refused commands
    assert!(!dir.join("recordings").exists());
    assert_eq!(std::fs::read_dir(dir.join("runs")).unwrap().count(), 0);
    // chunks smaller than the minimum are refused, not silently enlarged
    let err = fails(&dir, &with(&["--record", "a.mcap", "--chunk-size", "1000"]));
    assert!(
        err.contains("--chunk-size") && err.contains("at least 1024"),
        "{err}"
    );
    // the right combinations
    ok(
        &dir,
        &with(&["--trajectories", "2", "--record-dir", "runs"]),
    );
    for seed in [1, 2] {
        let i = info(&dir, &format!("runs/seed-{seed}.mcap"));
        assert_eq!(
            (i["seed"].as_u64(), i["collisions"].as_u64()),
            (Some(seed), Some(250))
        );
    }
    ok(&dir, &with(&["--record", "a.mcap", "--chunk-size", "1024"]));
    assert_eq!(info(&dir, "recordings/a.mcap")["collisions"], 250);
}

#[test]
fn snapshot_every_is_in_enskog_times_and_its_abs_twin_in_absolute_time() {
    let dir = temp_dir("snapshot-units");
    let base = [
        "simulate",
        "--n",
        "100",
        "--nu",
        "0.5",
        "--collisions-per-disk",
        "200",
    ];
    let described = |name: &str, every: &[&str]| -> Value {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(every);
        args.extend(["--record", name]);
        ok(&dir, &args);
        info(&dir, &format!("recordings/{name}"))["description"].clone()
    };
    let te = described("te.mcap", &["--snapshot-every", "3"]);
    let abs = described("abs.mcap", &["--snapshot-every-abs", "3"]);
    let t_e = te["enskog"]["mean_free_time"].as_f64().unwrap();
    assert!(t_e > 0.0 && t_e < 1.0, "t_E at nu = 0.5: {te}");
    // the run description stores absolute times either way (FORMAT.md)
    assert_eq!(te["snapshot_every"].as_f64().unwrap(), 3.0 * t_e);
    assert_eq!(abs["snapshot_every"].as_f64().unwrap(), 3.0);
    assert_eq!(
        te["sample_dt"].as_f64().unwrap(),
        t_e,
        "--sample-dt defaults to 1 t_E"
    );
}

#[test]
fn sigint_stops_the_run_with_a_final_snapshot_and_a_non_zero_exit() {
    let dir = temp_dir("sigint");
    let child = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args([
            "simulate",
            "--n",
            "2000",
            "--seed",
            "9",
            "--collisions-per-disk",
            "1000000",
            "--record",
            "int.mcap",
        ])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // wait until the measurement phase is being recorded, under the temporary name until the
    // file is complete
    let path = dir.join(format!("recordings/.int.mcap.partial-{}", child.id()));
    let start = Instant::now();
    while std::fs::metadata(&path).map_or(0, |m| m.len()) < 200_000 {
        assert!(
            !dir.join("recordings/int.mcap").exists(),
            "the recording appears only when complete"
        );
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no recording appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert!(!path.exists(), "the temporary file was renamed");
    let i = info(&dir, "recordings/int.mcap");
    assert_eq!(i["end_reason"], "interrupted");
    assert_eq!(i["snapshots"], 2, "start and final snapshot");
    let n = i["collisions"].as_u64().unwrap();
    assert!(n > 0);
    assert!(
        ok(&dir, &["verify", "recordings/int.mcap"]).starts_with(&format!("ok: {n} collisions"))
    );
}

#[test]
fn sigint_before_any_trajectory_measures_prints_no_nan_and_names_the_seeds() {
    let dir = temp_dir("sigint-trajectories");
    // an equilibration far longer than the test: every run is stopped before measuring
    let out = interrupted_after_800_ms(
        &dir,
        &[
            "simulate",
            "--n",
            "2000",
            "--seed",
            "3",
            "--equilibrate",
            "1000000",
            "--trajectories",
            "2",
            "--record-dir",
            "runs",
        ],
    );
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(stdout.contains("no measurements"), "{stdout}");
    assert!(!stdout.contains("analyse them with"), "{stdout}");
    assert!(
        stderr.contains("seeds 3, 4 stopped before their measurement phase"),
        "{stderr}"
    );
    // no file that would break `analyse runs` is left: no recording, no temporary file
    let left: Vec<_> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "{left:?}");
    assert!(!stderr.contains("NaN"), "{stderr}");
}

#[test]
fn sigint_without_a_recording_prints_the_measurements_and_exits_130() {
    let dir = temp_dir("sigint-bare");
    // the handler is installed before the run starts; give the run time to collide
    let out = interrupted_after_800_ms(
        &dir,
        &[
            "simulate",
            "--n",
            "2000",
            "--seed",
            "9",
            "--equilibrate",
            "0",
            "--collisions-per-disk",
            "1000000",
            "--json",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("the measurements as JSON");
    assert_eq!(v["interrupted"], true);
    let collisions = v["collisions"].as_u64().unwrap();
    assert!(
        collisions > 0 && collisions < 1_000_000_000,
        "stopped early: {collisions}"
    );
    // what was measured is physics, not garbage: hard disks at nu = 0.5 have Z near 4.1
    let z = v["z_virial"].as_f64().unwrap();
    assert!((z / 4.125 - 1.0).abs() < 0.1, "Z = {z}");
    assert!(v["energy_drift_relative"].as_f64().unwrap() < 1e-10);
    assert!(
        !dir.join("recordings").exists(),
        "no recording was asked for"
    );
}

#[test]
fn a_forced_trajectory_stopped_before_measuring_keeps_the_folders_earlier_recording() {
    let dir = temp_dir("sigint-trajectories-force");
    let runs = dir.join("runs");
    std::fs::create_dir_all(&runs).unwrap();
    let earlier = std::fs::read("recordings/fixtures/n64-nu0.5-seed7.mcap").unwrap();
    std::fs::write(runs.join("seed-3.mcap"), &earlier).unwrap();
    // with --force the folder may hold files; the run is stopped during its equilibration
    let out = interrupted_after_800_ms(
        &dir,
        &[
            "simulate",
            "--n",
            "2000",
            "--seed",
            "3",
            "--equilibrate",
            "1000000",
            "--trajectories",
            "2",
            "--record-dir",
            "runs",
            "--force",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    // the earlier seed-3.mcap is untouched, and nothing else is left
    assert!(
        std::fs::read(runs.join("seed-3.mcap")).unwrap() == earlier,
        "{stderr}"
    );
    let left: Vec<_> = std::fs::read_dir(&runs)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
}
