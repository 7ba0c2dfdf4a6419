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
