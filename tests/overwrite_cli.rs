//! Never lose a file (issue 11): every file the CLI writes refuses an existing path unless
//! `--force`, never replaces an input, and a run that fails leaves the file at its path as it was.

mod common;

use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    common::scratch(&format!("safety-{name}"))
}

fn ok(dir: &Path, args: &[&str]) -> String {
    common::ok_in(dir, args)
}

/// A failing command: exit 1 and exactly one line on stderr, which is returned.
fn fails(dir: &Path, args: &[&str]) -> String {
    let (code, err) = common::fails_in(dir, args);
    assert_eq!(code, Some(1), "{args:?} should fail with exit 1: {err}");
    err
}

/// The names in a folder, hidden ones (temporary files) included, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

const SHORT: &[&str] = &["simulate", "--n", "50", "--collisions-per-disk", "20"];

fn short(extra: &[&str]) -> Vec<String> {
    SHORT.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn run(dir: &Path, args: &[String]) -> std::process::Output {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::helfand_in(dir, &args)
}

#[test]
fn a_failing_run_over_a_good_recording_leaves_it_as_it_was() {
    let dir = temp_dir("keep");
    ok(
        &dir,
        &[
            "simulate",
            "--n",
            "100",
            "--collisions-per-disk",
            "20",
            "--record",
            "keep.mcap",
        ],
    );
    let keep = dir.join("recordings/keep.mcap");
    let good = std::fs::read(&keep).unwrap();
    // a run that would complete, not told to overwrite
    let err = fails(
        &dir,
        &[
            "simulate",
            "--n",
            "100",
            "--equilibrate",
            "10",
            "--record",
            "keep.mcap",
        ],
    );
    assert!(
        err.contains("recordings/keep.mcap already exists") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(&keep).unwrap(), good);
    // the example of the issue, told to overwrite: nu = 1e-8 used to fail mid-run (disks
    // "overlap" at this dilution); it is now refused before it starts. Either way the good file
    // is untouched. (A run failing mid-way while recording: the full-disk test of
    // tests/messages_cli.rs.)
    let forced = [
        "simulate",
        "--n",
        "100",
        "--nu",
        "1e-8",
        "--equilibrate",
        "10",
        "--time",
        "1e6",
        "--record",
        "keep.mcap",
        "--force",
    ];
    let err = fails(&dir, &forced);
    assert!(err.contains("is below 1e-6"), "{err}");
    assert_eq!(std::fs::read(&keep).unwrap(), good);
    assert_eq!(
        names(&dir.join("recordings")),
        ["keep.mcap"],
        "no file left behind"
    );
    // a run that completes replaces it when told to
    ok(
        &dir,
        &[
            "simulate",
            "--n",
            "100",
            "--collisions-per-disk",
            "30",
            "--record",
            "keep.mcap",
            "--force",
        ],
    );
    assert_ne!(std::fs::read(&keep).unwrap(), good);
    assert_eq!(names(&dir.join("recordings")), ["keep.mcap"]);
}

#[test]
fn record_refuses_any_existing_file_without_force() {
    let dir = temp_dir("any-file");
    std::fs::write(dir.join("notes.txt"), "my notes\n").unwrap();
    let out = run(&dir, &short(&["--record", "./notes.txt"]));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("notes.txt") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("notes.txt")).unwrap(), b"my notes\n");
    assert_eq!(names(&dir), ["notes.txt"]);
}

#[test]
fn record_dir_refuses_a_folder_with_files_unless_forced() {
    let dir = temp_dir("record-dir");
    let two = short(&["--trajectories", "2", "--record-dir", "runs"]);
    assert!(run(&dir, &two).status.success());
    let first = std::fs::read(dir.join("runs/seed-1.mcap")).unwrap();
    // a second run with other parameters would mix into the folder
    let mut other = two.clone();
    other.extend(["--nu".to_string(), "0.3".to_string()]);
    let out = run(&dir, &other);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("runs is not empty") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read(dir.join("runs/seed-1.mcap")).unwrap(), first);
    assert_eq!(names(&dir.join("runs")), ["seed-1.mcap", "seed-2.mcap"]);
    // told to, it replaces the seeds it records
    other.push("--force".to_string());
    assert!(run(&dir, &other).status.success());
    assert_ne!(std::fs::read(dir.join("runs/seed-1.mcap")).unwrap(), first);
    assert_eq!(names(&dir.join("runs")), ["seed-1.mcap", "seed-2.mcap"]);
    ok(&dir, &["analyse", "runs"]);
}

#[test]
fn curves_never_replace_an_input_and_an_existing_file_only_with_force() {
    let dir = temp_dir("curves");
    ok(
        &dir,
        &[
            "simulate",
            "--n",
            "64",
            "--collisions-per-disk",
            "300",
            "--record",
            "a.mcap",
        ],
    );
    let rec = dir.join("recordings/a.mcap");
    let good = std::fs::read(&rec).unwrap();
    for spelling in ["recordings/a.mcap", "./recordings/../recordings/a.mcap"] {
        for force in [false, true] {
            let mut args = vec!["analyse", "recordings/a.mcap", "--curves", spelling];
            if force {
                args.push("--force");
            }
            let err = fails(&dir, &args);
            assert!(err.contains("refusing to write over an input"), "{err}");
            assert_eq!(std::fs::read(&rec).unwrap(), good);
        }
    }
    // an input found in a folder is an input too
    let err = fails(
        &dir,
        &["analyse", "recordings", "--curves", "recordings/a.mcap"],
    );
    assert!(err.contains("refusing to write over an input"), "{err}");
    assert_eq!(std::fs::read(&rec).unwrap(), good);
    // an existing CSV only with --force
    std::fs::write(dir.join("c.csv"), "old\n").unwrap();
    let err = fails(&dir, &["analyse", "recordings/a.mcap", "--curves", "c.csv"]);
    assert!(
        err.contains("c.csv already exists") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("c.csv")).unwrap(), b"old\n");
    ok(
        &dir,
        &[
            "analyse",
            "recordings/a.mcap",
            "--curves",
            "c.csv",
            "--force",
        ],
    );
    let csv = std::fs::read_to_string(dir.join("c.csv")).unwrap();
    assert!(csv.starts_with("coefficient,dt,mode,lag"), "{csv}");
    assert!(
        !names(&dir).iter().any(|n| n.contains("partial")),
        "{:?}",
        names(&dir)
    );
}

#[test]
fn recover_never_writes_over_its_input_or_an_existing_file_without_force() {
    let dir = temp_dir("recover");
    assert!(run(&dir, &short(&["--record", "a.mcap"])).status.success());
    let bytes = std::fs::read(dir.join("recordings/a.mcap")).unwrap();
    std::fs::write(dir.join("cut.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    let cut = std::fs::read(dir.join("cut.mcap")).unwrap();
    for force in [false, true] {
        let mut args = vec!["recover", "cut.mcap", "./cut.mcap"];
        if force {
            args.push("--force");
        }
        let err = fails(&dir, &args);
        assert!(err.contains("refusing to write over an input"), "{err}");
        assert_eq!(std::fs::read(dir.join("cut.mcap")).unwrap(), cut);
    }
    std::fs::write(dir.join("out.mcap"), "earlier\n").unwrap();
    let err = fails(&dir, &["recover", "cut.mcap", "out.mcap"]);
    assert!(
        err.contains("out.mcap already exists") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("out.mcap")).unwrap(), b"earlier\n");
    ok(&dir, &["recover", "cut.mcap", "out.mcap", "--force"]);
    ok(&dir, &["verify", "out.mcap"]);
    assert_eq!(names(&dir), ["cut.mcap", "out.mcap", "recordings"]);
}

/// Issue 19 item 1: `--record-dir DIR --force` replaced the recording being branched from when
/// it was DIR/seed-S.mcap (a 414 826-byte parent became a 33 KB branch).
#[test]
fn record_dir_force_never_replaces_the_recording_being_resumed() {
    let dir = temp_dir("branch-over-parent");
    ok(
        &dir,
        &[
            "simulate",
            "--n",
            "64",
            "--collisions-per-disk",
            "20",
            "--record",
            "p.mcap",
        ],
    );
    std::fs::create_dir_all(dir.join("bd")).unwrap();
    std::fs::copy(dir.join("recordings/p.mcap"), dir.join("bd/seed-1.mcap")).unwrap();
    // and a hard link to it under another seed's name
    std::fs::hard_link(dir.join("bd/seed-1.mcap"), dir.join("bd/seed-2.mcap")).unwrap();
    let parent = std::fs::read(dir.join("bd/seed-1.mcap")).unwrap();
    for seed in ["1", "2"] {
        let err = fails(
            &dir,
            &[
                "simulate",
                "--resume",
                "bd/seed-1.mcap",
                "--branch-seed",
                seed,
                "--trajectories",
                "2",
                "--record-dir",
                "bd",
                "--force",
                "--collisions-per-disk",
                "10",
            ],
        );
        assert!(err.contains("is the recording being resumed"), "{err}");
        assert_eq!(std::fs::read(dir.join("bd/seed-1.mcap")).unwrap(), parent);
        assert_eq!(names(&dir.join("bd")), ["seed-1.mcap", "seed-2.mcap"]);
    }
}

/// Issue 19 item 2: "the same file" is the same device and inode: a hard link of an input is
/// the input (a path comparison let `--force` destroy it).
#[test]
fn a_hard_link_of_an_input_is_the_input() {
    let dir = temp_dir("hard-links");
    ok(
        &dir,
        &[
            "simulate",
            "--n",
            "64",
            "--collisions-per-disk",
            "50",
            "--record",
            "a.mcap",
        ],
    );
    let a = dir.join("recordings/a.mcap");
    let good = std::fs::read(&a).unwrap();
    std::fs::create_dir_all(dir.join("d")).unwrap();
    std::fs::hard_link(&a, dir.join("d/a.mcap")).unwrap();
    let cases: [&[&str]; 4] = [
        &[
            "simulate",
            "--resume",
            "recordings/a.mcap",
            "--record",
            "d/a.mcap",
            "--force",
            "--collisions-per-disk",
            "5",
        ],
        &[
            "analyse",
            "recordings/a.mcap",
            "--curves",
            "d/a.mcap",
            "--force",
        ],
        &["recover", "recordings/a.mcap", "d/a.mcap", "--force"],
        &[
            "structure",
            "recordings/a.mcap",
            "--csv",
            "d/a.mcap",
            "--force",
        ],
    ];
    for args in cases {
        let err = fails(&dir, args);
        assert!(
            err.contains("input")
                || err.contains("being resumed")
                || err.contains("different file"),
            "{args:?}: {err}"
        );
        assert_eq!(
            std::fs::read(&a).unwrap(),
            good,
            "{args:?} changed the input"
        );
        assert_eq!(std::fs::read(dir.join("d/a.mcap")).unwrap(), good);
    }
    // one file named twice through a hard link is one trajectory, not two
    let err = fails(&dir, &["analyse", "recordings/a.mcap", "d/a.mcap"]);
    assert!(err.contains("are the same file"), "{err}");
}

/// Issue 19 item 2 with a bind mount (needs root; skipped with a message otherwise): the same
/// file reached through another mount point.
#[test]
fn a_bind_mount_of_an_input_is_the_input() {
    let dir = temp_dir("bind-mount");
    ok(
        &dir,
        &[
            "simulate",
            "--n",
            "64",
            "--collisions-per-disk",
            "50",
            "--record",
            "a.mcap",
        ],
    );
    let (s, d) = (dir.join("recordings"), dir.join("d"));
    std::fs::create_dir_all(&d).unwrap();
    let mounted = std::process::Command::new("mount")
        .arg("--bind")
        .arg(&s)
        .arg(&d)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot bind-mount here (needs root)");
        return;
    }
    let good = std::fs::read(s.join("a.mcap")).unwrap();
    let cases: [&[&str]; 3] = [
        &[
            "simulate",
            "--resume",
            "recordings/a.mcap",
            "--record",
            "d/a.mcap",
            "--force",
            "--collisions-per-disk",
            "5",
        ],
        &[
            "analyse",
            "recordings/a.mcap",
            "--curves",
            "d/a.mcap",
            "--force",
        ],
        &["recover", "recordings/a.mcap", "d/a.mcap", "--force"],
    ];
    let mut errors = Vec::new();
    for args in cases {
        let out = run(
            &dir,
            &args.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        );
        errors.push((
            args,
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        ));
        if std::fs::read(s.join("a.mcap")).unwrap() != good {
            break;
        }
    }
    let intact = std::fs::read(s.join("a.mcap")).unwrap() == good;
    let _ = std::process::Command::new("umount").arg(&d).status();
    assert!(
        intact,
        "an input was destroyed through a bind mount: {errors:?}"
    );
    for (args, code, err) in errors {
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(
            err.contains("input")
                || err.contains("being resumed")
                || err.contains("different file"),
            "{args:?}: {err}"
        );
    }
}
