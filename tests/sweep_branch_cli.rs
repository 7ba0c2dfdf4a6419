//! `helfand sweep` with branched dense states: plan/status/run --task/--start-job/collect give the
//! one-process sweep bit for bit, a resumed sweep (start and a task lost) re-collects bit for bit,
//! a damaged start file is a one-line error. Small: N = 64, auto lengths.

mod common;

use common::{assert_one_line_error, helfand, ok, scratch};
use serde_json::Value;
use std::path::Path;

/// ν = 0.4 melts a lattice per task, ν = 0.66 (≥ 0.6) branches under `--start auto`.
const GRID: [&str; 10] = [
    "--n",
    "64",
    "--nu",
    "0.4,0.66",
    "--trajectories",
    "3",
    "--seed",
    "5",
    "--equilibrate",
    "300",
];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// summary.json, summary.csv and states/, byte for byte.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut names = vec!["summary.json".to_string(), "summary.csv".to_string()];
    let mut states: Vec<String> = std::fs::read_dir(dir.join("states"))
        .unwrap()
        .map(|e| format!("states/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    states.sort();
    names.extend(states);
    names
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect()
}

fn sweep_in(dir: &Path) -> std::process::Output {
    let mut args = vec!["sweep", "--out", s(dir)];
    args.extend(GRID);
    helfand(&args)
}

#[test]
fn branched_states_plan_run_resume_and_collect_bit_for_bit() {
    let dir = scratch("sweep-branch");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let out = sweep_in(&a);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("making 1 equilibrated starts"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let plan = json(&a.join("sweep.json"));
    assert_eq!(plan["version"], 2);
    assert_eq!(plan["starts"].as_array().unwrap().len(), 1);
    assert!(plan["tasks"][2].get("start").is_none());
    assert_eq!(plan["tasks"][3]["start"]["kind"], "branch");
    let start = json(&a.join("starts/start-0.json"));
    let print = start["fingerprint"].as_u64().unwrap();
    let mut z = Vec::new();
    for i in 3..6 {
        let r = json(&a.join(format!("tasks/task-{i}.json")));
        assert_eq!(r["start"]["fingerprint"].as_u64(), Some(print), "task {i}");
        z.push(r["analysis"]["pressure"]["z"].as_f64().unwrap());
    }
    assert!(z[0] != z[1] && z[1] != z[2], "{z:?}");
    let summary = json(&a.join("summary.json"));
    let states = summary["states"].as_array().unwrap();
    assert_eq!(states[0]["start"]["kind"], "lattice");
    assert_eq!(states[1]["start"]["kind"], "branch");
    assert_eq!(
        states[1]["start"]["start_fingerprint"].as_u64(),
        Some(print)
    );
    assert!(
        states[1]["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("branched")),
        "{}",
        states[1]["notes"]
    );
    let reference = outputs(&a);

    // plan, status, one branched task (it makes the start under its claim), the rest, collect
    let mut plan_args = vec!["sweep", "plan", s(&b)];
    plan_args.extend(GRID);
    plan_args.extend(["--rate", "2e6"]);
    ok(&plan_args);
    let status = ok(&["sweep", "status", s(&b)]);
    assert!(status.contains("starts      0 of 1 made"), "{status}");
    ok(&["sweep", "run", s(&b), "--task", "4"]);
    assert!(b.join("starts/start-0.json").exists());
    assert!(!b.join("starts/start-0.running").exists());
    let status = ok(&["sweep", "status", s(&b)]);
    assert!(status.contains("starts      1 of 1 made"), "{status}");
    assert!(status.contains("done        1"), "{status}");
    // a start already made is not remade
    let made = std::fs::read(b.join("starts/start-0.json")).unwrap();
    let out = helfand(&["sweep", "run", s(&b), "--start-job", "0"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("already made"));
    assert_eq!(std::fs::read(b.join("starts/start-0.json")).unwrap(), made);
    ok(&["sweep", "run", s(&b), "--all"]);
    ok(&["sweep", "collect", s(&b)]);
    assert_eq!(outputs(&b), reference);

    // resumed after the start and a branched task were lost: both remade, the same summary
    std::fs::remove_file(a.join("starts/start-0.json")).unwrap();
    std::fs::remove_file(a.join("tasks/task-5.json")).unwrap();
    let out = sweep_in(&a);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        json(&a.join("starts/start-0.json"))["fingerprint"].as_u64(),
        Some(print)
    );
    assert_eq!(outputs(&a), reference);

    // a damaged start file: a one-line error naming it, before the task runs
    std::fs::remove_file(b.join("tasks/task-5.json")).unwrap();
    let good = std::fs::read_to_string(b.join("starts/start-0.json")).unwrap();
    std::fs::write(b.join("starts/start-0.json"), &good[..good.len() / 3]).unwrap();
    assert_one_line_error(
        &["sweep", "run", s(&b), "--task", "5"],
        "start-0.json is not a usable start",
    );
    assert_one_line_error(
        &["sweep", "run", s(&b), "--all"],
        "delete it to remake start 0",
    );
    assert_one_line_error(
        &["sweep", "run", s(&b), "--start-job", "3"],
        "start 3 is not in",
    );
    std::fs::write(b.join("starts/start-0.json"), &good).unwrap();
    ok(&["sweep", "run", s(&b), "--task", "5"]);
    ok(&["sweep", "collect", s(&b)]);
    assert_eq!(outputs(&b), reference);

    // --start lattice: no starts, version 1, the tasks as before branching
    let c = dir.join("c");
    let mut lattice = vec!["sweep", "plan", s(&c)];
    lattice.extend(GRID);
    lattice.extend(["--rate", "2e6", "--start", "lattice"]);
    ok(&lattice);
    let plan = json(&c.join("sweep.json"));
    assert_eq!(plan["version"], 1);
    assert!(plan.get("starts").is_none());
    assert_one_line_error(
        &[
            "sweep",
            "plan",
            s(&c),
            "--n",
            "64",
            "--nu",
            "0.6",
            "--start",
            "grown",
        ],
        "unknown start 'grown'",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
