//! `helfand sweep`: grids, plan/run/collect against the one-process sweep (bit for bit), resuming
//! after an interrupted sweep, missing tasks, the job array file. Small: N ≤ 100, auto lengths
//! of a few 10⁴ collisions per task.

mod common;

use common::{assert_one_line_error, helfand, ok, scratch};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const GRID: [&str; 8] = [
    "--n",
    "64",
    "--nu",
    "0.3,0.5",
    "--trajectories",
    "2",
    "--seed",
    "7",
];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn sweep_in(dir: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["sweep", "--out", s(dir)];
    args.extend(GRID);
    args.extend(extra);
    helfand(&args)
}

/// The collected outputs of a sweep directory, byte for byte.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![
        (
            "summary.json".to_string(),
            std::fs::read(dir.join("summary.json")).unwrap(),
        ),
        (
            "summary.csv".to_string(),
            std::fs::read(dir.join("summary.csv")).unwrap(),
        ),
    ];
    let mut states: Vec<_> = std::fs::read_dir(dir.join("states"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    states.sort();
    for p in states {
        files.push((
            p.file_name().unwrap().to_string_lossy().into_owned(),
            std::fs::read(&p).unwrap(),
        ));
    }
    files
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn bad_grids_are_one_line_errors() {
    let dir = scratch("sweep-bad");
    let out = dir.join("s");
    let o = s(&out);
    for (args, needle) in [
        (
            vec!["sweep", "--out", o, "--n", "64", "--nu", "0.1:abc:0.1"],
            "'abc' is not a number",
        ),
        (
            vec!["sweep", "--out", o, "--n", "64", "--nu", "0.5:0.1:0.1"],
            "ends below",
        ),
        (
            vec!["sweep", "--out", o, "--n", "64,x", "--nu", "0.3"],
            "'x' is not a whole number",
        ),
        (
            vec!["sweep", "--out", o, "--n", "64", "--nu", "0.3,1.5"],
            "(0, 1)",
        ),
        (vec!["sweep", "--out", o, "--nu", "0.3"], "--n is required"),
        (
            vec![
                "sweep",
                "--out",
                o,
                "--n",
                "64",
                "--nu",
                "0.3",
                "--lattice",
                "hex",
            ],
            "unknown lattice",
        ),
        (
            vec![
                "sweep", "--out", o, "--n", "64", "--nu", "0.3", "--record", "some",
            ],
            "unknown choice",
        ),
        (
            vec![
                "sweep",
                "--out",
                o,
                "--n",
                "64",
                "--nu",
                "0.3",
                "--collisions-per-disk",
                "-3",
            ],
            "--collisions-per-disk",
        ),
        // a triangular start needs N = columns × rows with rows even: 97 is prime
        (
            vec![
                "sweep",
                "--out",
                o,
                "--n",
                "97",
                "--nu",
                "0.3",
                "--lattice",
                "triangular",
            ],
            "use N =",
        ),
        (vec!["sweep", "--n", "64", "--nu", "0.3"], "--out DIR"),
    ] {
        assert_one_line_error(&args, needle);
    }
    assert!(
        !out.join("sweep.json").exists(),
        "nothing planned from a bad grid"
    );
}

#[test]
fn plan_run_collect_gives_the_one_process_summary_bit_for_bit() {
    let dir = scratch("sweep-equal");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let mut plan = vec!["sweep", "plan", s(&a)];
    plan.extend(GRID);
    ok(&plan);
    // tasks in any order, one of them as a Slurm array task would run it
    for i in ["3", "0", "2"] {
        ok(&["sweep", "run", s(&a), "--task", i]);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(["sweep", "run", s(&a)])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // a finished task is never rerun
    let before = std::fs::metadata(a.join("tasks/task-0.json"))
        .unwrap()
        .modified()
        .unwrap();
    let again = helfand(&["sweep", "run", s(&a), "--task", "0"]);
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already finished"));
    assert_eq!(
        std::fs::metadata(a.join("tasks/task-0.json"))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );
    ok(&["sweep", "collect", s(&a)]);
    let one = sweep_in(&b, &[]);
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    assert_eq!(outputs(&a), outputs(&b));

    // the summary holds what the fit side reads, states sorted by (n, nu)
    let sum = summary(&a);
    assert_eq!(sum["format"], "helfand-sweep-summary");
    assert_eq!(sum["missing_tasks"].as_array().unwrap().len(), 0);
    let states = sum["states"].as_array().unwrap();
    assert_eq!(states.len(), 2);
    assert_eq!(
        (states[0]["nu"].as_f64(), states[1]["nu"].as_f64()),
        (Some(0.3), Some(0.5))
    );
    for st in states {
        assert_eq!(st["lattice"], "square");
        assert_eq!(st["seeds"], serde_json::json!([7, 8]));
        let an = &st["analysis"];
        assert_eq!(an["trajectories"], 2);
        assert!(an["curves"].is_null(), "curves only in states/");
        assert!(an["dt_scan"].as_array().unwrap().len() >= 3);
        for key in [
            "diffusion",
            "shear_viscosity",
            "bulk_viscosity",
            "heat_conductivity",
        ] {
            let c = &an[key];
            // the convergence rule: a value with its error bar and parts, or none at all
            if c["status"] == "no_plateau" {
                assert!(c["value"].is_null() && c["stderr"].is_null(), "{key}: {c}");
                continue;
            }
            assert!(c["stderr"].as_f64().unwrap() > 0.0, "{key}: {c}");
            let parts = c["kinetic"].as_f64().unwrap()
                + c["collisional"].as_f64().unwrap()
                + c["cross"].as_f64().unwrap();
            assert!((parts - c["value"].as_f64().unwrap()).abs() < 1e-9 * parts.abs().max(1.0));
        }
        // Z from the virial against the halves' mean
        let z = an["pressure"]["z"].as_f64().unwrap();
        let d = &st["drift"];
        let halves =
            0.5 * (d["z_first_half"].as_f64().unwrap() + d["z_second_half"].as_f64().unwrap());
        assert!((halves - z).abs() < 0.01 * z, "{z} vs {halves}");
    }
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("states/n64-nu0.3.json")).unwrap()).unwrap();
    assert!(!state["curves"].as_array().unwrap().is_empty());
    let csv = String::from_utf8(std::fs::read(a.join("summary.csv")).unwrap()).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(
        lines[0].starts_with("n,nu,lattice,trajectories,duration_te,diffusion,diffusion_stderr,")
    );
    assert!(lines[1].starts_with("64,0.3,square,2,"));
}

#[test]
fn a_resumed_sweep_reruns_only_what_is_missing_and_gives_the_same_summary() {
    let dir = scratch("sweep-resume");
    let (a, b) = (dir.join("a"), dir.join("b"));
    assert!(sweep_in(&a, &[]).status.success());
    let reference = outputs(&a);
    // an interrupted sweep: one task lost, another caught mid-write (its temporary file)
    std::fs::remove_file(a.join("tasks/task-1.json")).unwrap();
    std::fs::write(a.join("tasks/.task-2.json.partial-12345"), "{\"trunc").unwrap();
    std::fs::remove_file(a.join("tasks/task-2.json")).unwrap();
    let kept = std::fs::metadata(a.join("tasks/task-0.json"))
        .unwrap()
        .modified()
        .unwrap();
    let out = sweep_in(&a, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("2 of 4 tasks already finished"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::metadata(a.join("tasks/task-0.json"))
            .unwrap()
            .modified()
            .unwrap(),
        kept,
        "a finished task was redone"
    );
    assert_eq!(outputs(&a), reference);

    // kill -9 in the middle of a sweep, then resume: the same summary as an uninterrupted one
    let mut child = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(["sweep", "--out", s(&b), "--jobs", "1"])
        .args(GRID)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !b.join("tasks/task-0.json").exists()
        && !b.join("tasks/task-3.json").exists()
        && started.elapsed() < Duration::from_secs(30)
    {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let out = sweep_in(&b, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(outputs(&b), reference);

    // a different grid in the same directory is refused, unless --force
    let mut other = vec!["sweep", "--out", s(&a), "--n", "64", "--nu", "0.4"];
    other.extend(["--trajectories", "1"]);
    assert_one_line_error(&other, "holds a different sweep");
    other.push("--force");
    ok(&other);
}

#[test]
fn collect_lists_the_missing_tasks_and_fails_unless_partial() {
    let dir = scratch("sweep-missing");
    let a = dir.join("a");
    let mut plan = vec!["sweep", "plan", s(&a)];
    plan.extend(GRID);
    ok(&plan);
    ok(&["sweep", "run", s(&a), "--task", "2"]);
    let out = helfand(&["sweep", "collect", s(&a)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing 3 tasks: 0,1,3"), "{err}");
    let sum = summary(&a);
    assert_eq!(sum["missing_tasks"], serde_json::json!([0, 1, 3]));
    // the half-finished state is there, with one trajectory and a note saying so
    let states = sum["states"].as_array().unwrap();
    assert_eq!(states.len(), 1);
    assert_eq!(states[0]["nu"].as_f64(), Some(0.5));
    assert!(states[0]["notes"]
        .to_string()
        .contains("1 of 2 trajectories finished"));
    assert!(helfand(&["sweep", "collect", s(&a), "--partial"])
        .status
        .success());

    assert_one_line_error(&["sweep", "run", s(&a), "--task", "9"], "task 9 is not in");
    let out = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(["sweep", "run", s(&a)])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("give --task I"));
    assert_one_line_error(
        &["sweep", "collect", s(&dir.join("none"))],
        "a sweep directory?",
    );
}

#[test]
fn the_submission_batches_tasks_with_the_absolute_binary_and_directory() {
    let dir = scratch("sweep-sbatch");
    let a = dir.join("a");
    let mut plan = vec!["sweep", "plan", s(&a)];
    plan.extend(GRID);
    plan.extend([
        "--partition",
        "short",
        "--account",
        "phys42",
        "--rate",
        "2e6",
    ]);
    ok(&plan);
    let text = std::fs::read_to_string(a.join("sweep.sbatch")).unwrap();
    let abs = std::path::absolute(&a).unwrap();
    // the four tasks take well under the hour a batch aims at: one batch, one element
    for line in [
        "#!/bin/bash",
        "#SBATCH --array=0-0",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --partition=short",
        "#SBATCH --account=phys42",
        "#SBATCH --mem=256M",
        "#SBATCH --time=0-00:10:00",
        &format!("#SBATCH --output={}/slurm/%A_%a.out", abs.display()),
        &format!(
            "exec '{}' sweep run '{}' --batch \"$(( ${{1:-0}} + SLURM_ARRAY_TASK_ID ))\"",
            env!("CARGO_BIN_EXE_helfand"),
            abs.display()
        ),
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing {line:?} in\n{text}"
        );
    }
    let submit = std::fs::read_to_string(a.join("submit.sh")).unwrap();
    let sbatch_lines: Vec<&str> = submit.lines().filter(|l| l.starts_with("sbatch")).collect();
    assert_eq!(
        sbatch_lines,
        [format!(
            "sbatch \"$@\" --array=0-0 --time=0-00:10:00 '{}/sweep.sbatch' 0 &",
            abs.display()
        )],
        "{submit}"
    );
    let batches: Value =
        serde_json::from_slice(&std::fs::read(a.join("batches.json")).unwrap()).unwrap();
    assert_eq!(batches["ranges"], serde_json::json!([[0, 4]]));
    assert!(a.join("slurm").is_dir());
}

#[test]
fn arrays_stay_within_max_array_size_and_each_element_runs_its_batch() {
    let dir = scratch("sweep-arrays");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let mut plan = vec!["sweep", "plan", s(&a)];
    plan.extend(GRID);
    plan.extend([
        "--rate",
        "2e6",
        "--tasks-per-batch",
        "1",
        "--max-array-size",
        "3",
    ]);
    ok(&plan);
    let abs = std::path::absolute(&a).unwrap();
    let submit = std::fs::read_to_string(a.join("submit.sh")).unwrap();
    let arrays: Vec<String> = submit
        .lines()
        .filter(|l| l.starts_with("sbatch"))
        .map(|l| {
            l.split_whitespace()
                .filter(|w| w.starts_with("--array") || w.chars().all(|c| c.is_ascii_digit()))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    // 4 tasks one per element, at most 3 elements (indices 0..=2) per array
    assert_eq!(arrays, ["--array=0-2 0", "--array=0-0 3"], "{submit}");
    // each element as Slurm starts it: the job script with the array's first batch and its index
    for (first, index) in [("0", "0"), ("0", "2"), ("3", "0"), ("0", "1")] {
        let out = Command::new("bash")
            .arg(abs.join("sweep.sbatch"))
            .arg(first)
            .env("SLURM_ARRAY_TASK_ID", index)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "batch {first} + {index}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    ok(&["sweep", "collect", s(&a)]);
    assert!(sweep_in(&b, &[]).status.success());
    assert_eq!(outputs(&a), outputs(&b));
    assert_one_line_error(
        &["sweep", "run", s(&a), "--batch", "4"],
        "batch 4 is not in",
    );
    assert_one_line_error(&["sweep", "run", s(&a), "--tasks", "2..9"], "are not in");
    assert_one_line_error(&["sweep", "run", s(&a), "--tasks", "3..1"], "is empty");
}

#[test]
fn status_counts_done_failed_and_gone_tasks_and_the_time_left() {
    let dir = scratch("sweep-status");
    let a = dir.join("a");
    let mut plan = vec!["sweep", "plan", s(&a)];
    plan.extend(GRID);
    plan.extend(["--rate", "2e6"]);
    ok(&plan);
    let text = ok(&["sweep", "status", s(&a)]);
    assert!(text.lines().any(|l| l == "done        0"), "{text}");
    assert!(text.contains("unknown until a task has finished"), "{text}");
    ok(&["sweep", "run", s(&a), "--tasks", "0..2"]);
    // a task whose process is gone without a result: started here by a pid that does not run
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    std::fs::write(
        a.join("tasks/task-3.running"),
        format!(r#"{{"host":"{host}","pid":4294967295,"started_unix":0}}"#),
    )
    .unwrap();
    let text = ok(&["sweep", "status", s(&a)]);
    assert!(text.lines().any(|l| l == "done        2"), "{text}");
    assert!(
        text.lines().any(|l| l.starts_with("failed      1 3")),
        "{text}"
    );
    assert!(text.lines().any(|l| l == "not started 1"), "{text}");
    assert!(text.contains("task-hours at the finished tasks'"), "{text}");
    // running it finishes it and clears the marker
    ok(&["sweep", "run", s(&a), "--task", "3"]);
    assert!(!a.join("tasks/task-3.running").exists());
}

#[test]
fn record_first_keeps_one_recording_per_state() {
    let dir = scratch("sweep-record");
    let a = dir.join("a");
    assert!(sweep_in(&a, &["--record", "first"]).status.success());
    let mut names: Vec<String> = std::fs::read_dir(a.join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["n64-nu0.3-seed7.mcap", "n64-nu0.5-seed7.mcap"]);
}

#[cfg(unix)]
#[test]
fn ctrl_c_keeps_finished_tasks_and_exits_130() {
    let dir = scratch("sweep-sigint");
    let a = dir.join("a");
    // one task of 5 M collisions (seconds), so the signal lands inside it
    let child = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args([
            "sweep",
            "--out",
            s(&a),
            "--n",
            "100",
            "--nu",
            "0.5",
            "--time",
            "100000",
            "--jobs",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    // SAFETY: kill(2) on the pid of our own child
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(!a.join("tasks/task-0.json").exists());
    assert!(!a.join("summary.json").exists());
}

#[test]
fn above_the_square_lattices_reach_a_state_starts_from_the_triangular_crystal_and_says_so() {
    // 60 disks fill 64 square sites: the square start reaches ν = 0.736 only
    let dir = scratch("sweep-lattice");
    let a = dir.join("a");
    let out = helfand(&[
        "sweep",
        "--out",
        s(&a),
        "--n",
        "60",
        "--nu",
        "0.3,0.75",
        "--equilibrate",
        "200",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sum = summary(&a);
    let states = sum["states"].as_array().unwrap();
    assert_eq!(states[0]["lattice"], "square");
    assert_eq!(states[1]["lattice"], "triangular");
    assert!(states[1]["notes"]
        .to_string()
        .contains("triangular crystal"));
    assert!(!states[0]["notes"]
        .to_string()
        .contains("triangular crystal"));
}

#[test]
fn reproduce_paper_states_its_cost_and_asks_for_yes() {
    let dir = scratch("sweep-reproduce");
    let a = dir.join("p");
    let out = helfand(&["reproduce", "--budget", "paper", "--out", s(&a)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("estimated cost: 20430 tasks") && err.contains("CPU hours"),
        "{err}"
    );
    assert!(err.contains("pass --yes"), "{err}");
    assert!(!a.exists(), "nothing planned or started without --yes");
}

/// Issue 19 items 6–8: two `sweep run --all` at once run each task once (its `.running` marker
/// claims it); a result file that differs from the plan is named as such when collected; a task file
/// of a future version is refused, not collected.
#[test]
fn concurrent_runs_share_the_tasks_and_odd_task_files_are_named() {
    let a = scratch("sweep-concurrent");
    let mut plan = vec!["sweep", "plan", s(&a)];
    plan.extend(GRID);
    ok(&plan);
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_helfand"))
            .args(["sweep", "run", s(&a), "--all", "--jobs", "1"])
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap()
    };
    let (one, two) = (spawn(), spawn());
    let mut ran = 0;
    for child in [one, two] {
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{err}");
        // "K tasks in T s of wall time" (or "… already finished, running the other K")
        for line in err.lines() {
            if let Some((k, _)) = line.split_once(" tasks in ") {
                ran += k.trim().parse::<usize>().unwrap();
            }
        }
    }
    assert_eq!(ran, 4, "the 4 tasks ran {ran} times over the two processes");
    let names: Vec<String> = std::fs::read_dir(a.join("tasks"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.ends_with(".running")), "{names:?}");
    ok(&["sweep", "collect", s(&a)]);
    // a result of another task under task 0's name: "missing 1 tasks: 0" said no more
    let mut files: Vec<_> = names.iter().map(|n| a.join("tasks").join(n)).collect();
    files.sort();
    let (first, second) = (files[0].clone(), files[1].clone());
    let keep = std::fs::read(&first).unwrap();
    std::fs::copy(&second, &first).unwrap();
    let out = helfand(&["sweep", "collect", s(&a)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("differs from the plan"), "{err}");
    // a future version is refused with what to do
    let mut v: serde_json::Value = serde_json::from_slice(&keep).unwrap();
    v["version"] = serde_json::json!(2);
    std::fs::write(&first, v.to_string()).unwrap();
    let out = helfand(&["sweep", "collect", s(&a)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("version 2") && err.contains("reads helfand-sweep-task version 1"),
        "{err}"
    );
}

#[test]
fn a_grid_finer_than_the_analysis_accepts_is_refused_when_planned() {
    // issue 19: `sweep --dt 1e-9` was planned and each task refused it only after its
    // simulation (and a run SIGTERM could not stop); now the plan refuses it, with the limit
    let dir = scratch("sweep-fine-dt");
    let a = dir.join("a");
    let grid = ["--n", "36", "--nu", "0.3", "--collisions-per-disk", "100"];
    for (flag, value) in [("--dt", "1e-9"), ("--dt-scan", "0.5,1e-8")] {
        for command in [&["sweep", "plan", s(&a)][..], &["sweep", "--out", s(&a)]] {
            let mut args = command.to_vec();
            args.extend(grid);
            args.extend([flag, value]);
            assert_one_line_error(&args, &format!("{flag} "));
            assert_one_line_error(&args, "finer than 1e-6 t_E");
            assert!(!a.join("sweep.json").exists(), "{args:?} wrote a plan");
        }
    }
    // the limit itself is planned
    let mut args = vec!["sweep", "plan", s(&a)];
    args.extend(grid);
    args.extend(["--dt", "1e-6"]);
    ok(&args);
    assert!(a.join("sweep.json").exists());
}

#[test]
fn sigterm_stops_a_task_whose_replay_emits_a_fine_grid() {
    // issue 19 item 4: at N = 16 and --dt 1e-6 t_E (the finest grid accepted) each collision
    // makes the analysis emit ~10^5 grid points inside the engine's collision callback, and
    // the task's 800 collisions are fewer than the engine's poll interval, so SIGTERM waited
    // for the whole task (about 4 minutes on the shared machine); the replay now reads the flag
    let dir = scratch("sweep-sigterm-fine");
    let a = dir.join("a");
    let mut child = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(["sweep", "--out", s(&a), "--n", "16", "--nu", "0.3"])
        .args(["--collisions-per-disk", "100", "--equilibrate", "10"])
        .args(["--dt", "1e-6", "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the plan is written before the task starts; then let the task reach its measurement
    let started = Instant::now();
    while !a.join("sweep.json").exists() && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs(2));
    let signalled = Instant::now();
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    // generous: a stop is a few ms of grid points; the bound only keeps a regression from
    // hanging the suite
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if signalled.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    let status = status.unwrap_or_else(|| panic!("still running 60 s after SIGTERM: {err}"));
    eprintln!(
        "stopped {:.2} s after SIGTERM",
        signalled.elapsed().as_secs_f64()
    );
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(
        !a.join("tasks/task-0.json").exists(),
        "an interrupted task left a result"
    );
}
