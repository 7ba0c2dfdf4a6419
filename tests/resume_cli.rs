//! `simulate --resume`: a recording's run continued from its end gives exactly the collisions
//! one long run has, names its parent, and refuses what it cannot continue.

mod common;

use common::{assert_one_line_error, helfand, json, ok, scratch};
use helfand_engine::Collision;
use helfand_record::{Continuation, Recording};
use std::path::Path;

/// Every collision of a recording, with its event index.
fn collisions(path: &Path) -> Vec<(u64, Collision)> {
    let rec = Recording::open(path).unwrap();
    let mut all = Vec::new();
    for batch in rec.batches().unwrap() {
        let b = batch.unwrap();
        for k in 0..b.len() {
            all.push((b.first_event + k as u64, b.collision(k)));
        }
    }
    all
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A dense state (seed 3, N = 200, ν = 0.6) run for `per_disk` collisions per disk (or `time`
/// t_E) after 20 of equilibration, recorded to `out`.
fn base_run(out: &Path, length: &[&str]) {
    let mut args = vec![
        "simulate",
        "--n",
        "200",
        "--nu",
        "0.6",
        "--seed",
        "3",
        "--equilibrate",
        "20",
        "--record",
        path_str(out),
        "--json",
    ];
    args.extend_from_slice(length);
    json(&args);
}

#[test]
fn resuming_gives_the_collisions_of_one_long_run_bit_for_bit() {
    let dir = scratch("resume-exact");
    let (long, parent, child, grandchild) = (
        dir.join("long.mcap"),
        dir.join("parent.mcap"),
        dir.join("child.mcap"),
        dir.join("grandchild.mcap"),
    );
    base_run(&long, &["--collisions-per-disk", "300"]);
    base_run(&parent, &["--collisions-per-disk", "100"]);
    // resumed twice (a chain), 100 collisions per disk each: together the long run's length
    for (from, to) in [(&parent, &child), (&child, &grandchild)] {
        let report = json(&[
            "simulate",
            "--resume",
            path_str(from),
            "--collisions-per-disk",
            "100",
            "--record",
            path_str(to),
            "--json",
        ]);
        assert_eq!(
            report["resumed_from"]["continuation"], "checkpoint",
            "{report}"
        );
        assert_eq!(report["equilibration_collisions"], 0, "{report}");
    }
    let long_events = collisions(&long);
    let parent_events = collisions(&parent);
    let mut resumed = parent_events.clone();
    resumed.extend(collisions(&child));
    resumed.extend(collisions(&grandchild));
    assert_eq!(long_events.len(), 30_000);
    assert_eq!(resumed.len(), long_events.len());
    // event indices, times, pairs, r_ij and dv_i: the same bits (f64 `==`; no NaN is recorded)
    for (k, (a, b)) in long_events.iter().zip(&resumed).enumerate() {
        assert!(a == b, "collision {k} differs: long {a:?}, resumed {b:?}");
    }

    // the new recording names its parent and where it starts; it verifies on its own
    let rec = Recording::open(&grandchild).unwrap();
    let p = rec.description().parent.clone().expect("a parent");
    assert_eq!(p.file, path_str(&child));
    // 2000 equilibration collisions, then 100 + 100 collisions per disk before it
    assert_eq!(p.event_index, 22_000);
    assert_eq!(p.continuation, Continuation::Checkpoint);
    assert_eq!(p.grandparent.as_deref(), Some(path_str(&parent)));
    assert_eq!(long_events[19_999].0, 21_999);
    assert_eq!(p.time, long_events[19_999].1.time);
    assert_eq!(
        (rec.end().first_event, rec.end().end_event),
        (Some(22_000), Some(32_000))
    );
    let out = ok(&["verify", path_str(&grandchild)]);
    assert!(out.contains("engine checkpoint: restores"), "{out}");
    let out = ok(&["info", path_str(&grandchild)]);
    assert!(
        out.contains(&format!("resumed from {} at event 22000", path_str(&child)))
            && out.contains("engine checkpoint: yes"),
        "{out}"
    );
    // and its end state is the long run's
    let (a, b) = (
        Recording::open(&long).unwrap().end_state().unwrap(),
        rec.end_state().unwrap(),
    );
    assert_eq!(
        a.last_snapshot.unwrap().snapshot,
        b.last_snapshot.unwrap().snapshot
    );
    assert_eq!(a.checkpoint.unwrap(), b.checkpoint.unwrap());
}

#[test]
fn a_time_limited_run_resumes_exactly_too() {
    // a run that ends at a time limit stops between two collisions, its disks mid-flight
    let dir = scratch("resume-time");
    let (long, parent, child) = (
        dir.join("long.mcap"),
        dir.join("parent.mcap"),
        dir.join("child.mcap"),
    );
    base_run(&long, &["--time-abs", "16"]);
    base_run(&parent, &["--time-abs", "8"]);
    let parent_end = Recording::open(&parent).unwrap().end().end_time.unwrap();
    let long_start = Recording::open(&long).unwrap().end().start_time.unwrap();
    // the continuation ends where the long run ends: 16 after its measurement start
    let rest = long_start + 16.0 - parent_end;
    json(&[
        "simulate",
        "--resume",
        path_str(&parent),
        "--time-abs",
        &rest.to_string(),
        "--record",
        path_str(&child),
        "--json",
    ]);
    let long_events = collisions(&long);
    let mut resumed = collisions(&parent);
    resumed.extend(collisions(&child));
    // the last event may fall on either side of an end time that is rounded differently
    let n = long_events.len().min(resumed.len());
    assert!(
        n > 15_000 && long_events.len().abs_diff(resumed.len()) <= 1,
        "{n}"
    );
    for k in 0..n {
        assert!(long_events[k] == resumed[k], "collision {k} differs");
    }
}

#[test]
fn without_a_checkpoint_the_run_starts_afresh_from_the_last_snapshot_and_says_so() {
    let dir = scratch("resume-snapshot");
    let (parent, cut, recovered, child) = (
        dir.join("parent.mcap"),
        dir.join("cut.mcap"),
        dir.join("recovered.mcap"),
        dir.join("child.mcap"),
    );
    json(&[
        "simulate",
        "--n",
        "200",
        "--nu",
        "0.5",
        "--seed",
        "4",
        "--collisions-per-disk",
        "200",
        "--snapshot-every",
        "5",
        "--chunk-size",
        "65536",
        "--record",
        path_str(&parent),
        "--json",
    ]);
    // cut in the middle: the end (final snapshot and checkpoint) is lost; recover keeps the rest
    let bytes = std::fs::read(&parent).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    ok(&["recover", path_str(&cut), path_str(&recovered)]);
    let out = helfand(&[
        "simulate",
        "--resume",
        path_str(&recovered),
        "--collisions-per-disk",
        "100",
        "--record",
        path_str(&child),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot be continued exactly")
            && err.contains("afresh from its last snapshot"),
        "{err}"
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["resumed_from"]["continuation"], "snapshot");
    // it starts at the recovered file's last snapshot and is a valid run of the same state
    let rec = Recording::open(&recovered).unwrap();
    let last = rec.end_state().unwrap().last_snapshot.unwrap().snapshot;
    let child_rec = Recording::open(&child).unwrap();
    assert_eq!(child_rec.end().first_event, Some(last.collisions));
    assert_eq!(child_rec.end().start_time, Some(last.time));
    ok(&["verify", path_str(&child)]);
    // the same state: Z near Henderson's (4.125 at nu = 0.5, within ~1 % of simulations)
    let (z, z_henderson) = (
        report["z_virial"].as_f64().unwrap(),
        report["enskog"]["z"].as_f64().unwrap(),
    );
    assert!(
        (z / z_henderson - 1.0).abs() < 0.03,
        "Z = {z}, Henderson {z_henderson}"
    );
}

#[test]
fn what_cannot_be_resumed_is_refused_in_one_line() {
    let dir = scratch("resume-refused");
    let parent = dir.join("parent.mcap");
    json(&[
        "simulate",
        "--n",
        "100",
        "--nu",
        "0.3",
        "--collisions-per-disk",
        "20",
        "--record",
        path_str(&parent),
        "--json",
    ]);
    let p = path_str(&parent);
    assert_one_line_error(&["simulate", "--resume", p, "--n", "400"], "--n");
    assert_one_line_error(&["simulate", "--resume", p, "--nu", "0.4"], "--nu");
    assert_one_line_error(&["simulate", "--resume", p, "--seed", "9"], "--seed");
    assert_one_line_error(
        &[
            "simulate",
            "--resume",
            p,
            "--trajectories",
            "2",
            "--record-dir",
            "x",
        ],
        "--branch-seed",
    );
    assert_one_line_error(&["simulate", "--branch-seed", "3"], "--resume");
    assert_one_line_error(
        &["simulate", "--resume", p, "--record", p, "--force"],
        "is the recording being resumed",
    );
    let missing = dir.join("missing.mcap");
    let out = helfand(&["simulate", "--resume", path_str(&missing)]);
    assert!(!out.status.success());
    let text = dir.join("text.mcap");
    std::fs::write(&text, "not a recording").unwrap();
    let out = helfand(&["simulate", "--resume", path_str(&text)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !err.contains("panicked"), "{err}");
}

#[test]
fn branches_start_from_the_parents_positions_with_new_velocities() {
    let dir = scratch("resume-branch");
    let (parent, branches) = (dir.join("parent.mcap"), dir.join("branches"));
    base_run(&parent, &["--collisions-per-disk", "50"]);
    let report = json(&[
        "simulate",
        "--resume",
        path_str(&parent),
        "--branch-seed",
        "10",
        "--trajectories",
        "3",
        "--record-dir",
        path_str(&branches),
        "--collisions-per-disk",
        "100",
        "--json",
    ]);
    assert_eq!(report["trajectories_measured"], 3, "{report}");
    let end = Recording::open(&parent).unwrap().end_state().unwrap();
    let end = end.last_snapshot.unwrap().snapshot;
    let mut firsts = Vec::new();
    for seed in 10..13 {
        let path = branches.join(format!("seed-{seed}.mcap"));
        let rec = Recording::open(&path).unwrap();
        let p = rec.description().parent.clone().unwrap();
        assert_eq!(
            (p.continuation, p.event_index),
            (Continuation::Branch, end.collisions)
        );
        assert_eq!(rec.description().seed, seed);
        let start = rec.snapshots().unwrap().next().unwrap().unwrap().snapshot;
        // the parent's configuration exactly, at its time and event index ...
        assert_eq!(start.positions, end.positions, "seed {seed}");
        assert_eq!(start.images, end.images, "seed {seed}");
        assert_eq!((start.time, start.collisions), (end.time, end.collisions));
        // ... with velocities of its own: zero momentum, kinetic energy N k_BT
        assert_ne!(start.velocities, end.velocities, "seed {seed}");
        let e: f64 = start
            .velocities
            .iter()
            .map(|v| 0.5 * (v[0] * v[0] + v[1] * v[1]))
            .sum();
        let px: f64 = start.velocities.iter().map(|v| v[0]).sum();
        assert!(
            (e / 200.0 - 1.0).abs() < 1e-12 && px.abs() < 1e-12,
            "E {e}, px {px}"
        );
        firsts.push(collisions(&path)[0].1);
        ok(&["verify", path_str(&path)]);
    }
    assert!(
        firsts[0] != firsts[1] && firsts[1] != firsts[2],
        "the branches are one trajectory"
    );
    // three independent trajectories of one state: analysed together, with an error bar
    let a = json(&["analyse", path_str(&branches), "--json"]);
    assert_eq!(a["recordings"].as_array().unwrap().len(), 3, "{a}");
}
