//! Helpers shared by the end-to-end tests of the binary.
#![allow(dead_code)]

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `helfand` with these arguments.
pub fn helfand(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs `helfand`, which must succeed; returns its stdout.
pub fn ok(args: &[&str]) -> String {
    let out = helfand(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs `helfand`, which must succeed and print one JSON object.
pub fn json(args: &[&str]) -> Value {
    let out = helfand(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// A fresh, empty scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helfand-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `helfand` must fail with exactly one line on stderr that contains `needle`, and no panic.
pub fn assert_one_line_error(args: &[&str], needle: &str) {
    let out = helfand(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

/// Runs `helfand` in the folder `dir` (so bare recording names land in `dir/recordings/`).
pub fn helfand_in(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Runs `helfand` in `dir`, which must succeed; returns its stdout.
pub fn ok_in(dir: &std::path::Path, args: &[&str]) -> String {
    let out = helfand_in(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs `helfand` in `dir`, which must fail with exactly one line on stderr; returns the exit
/// code and that line.
pub fn fails_in(dir: &std::path::Path, args: &[&str]) -> (Option<i32>, String) {
    let out = helfand_in(dir, args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: one line, got {err}"
    );
    (out.status.code(), err)
}

/// Records 64 disks at ν = 0.3 from `seed` for `per_disk` collisions per disk into `path`;
/// returns the path as given.
pub fn record_small(path: &std::path::Path, seed: &str, per_disk: &str) -> String {
    json(&[
        "simulate",
        "--n",
        "64",
        "--nu",
        "0.3",
        "--seed",
        seed,
        "--collisions-per-disk",
        per_disk,
        "--record",
        path.to_str().unwrap(),
        "--json",
    ]);
    path.to_str().unwrap().to_string()
}
