//! `analyse` never prints a confident wrong number: duplicate trajectories are refused, and a
//! fit window that is too short, moved or capped, or a coefficient without an error bar, comes
//! with a note (issue 11, items 7 and 9).

mod common;

use common::{assert_one_line_error, helfand, json, scratch};
use std::path::Path;

/// Records `n` disks at ν = 0.3 from `seed` into `path`.
fn record(path: &Path, seed: &str, per_disk: &str) -> String {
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

/// One trajectory named twice, under another spelling, copied, or run again from the same seed
/// is one trajectory: counting it twice gives an error bar of ± 0 (or far too small). Each is
/// refused with one line naming both files; different seeds still combine.
#[test]
fn duplicate_trajectories_are_refused_naming_both_files() {
    let dir = scratch("duplicates");
    let a = record(&dir.join("a.mcap"), "3", "200");
    let other_seed = record(&dir.join("c.mcap"), "4", "200");
    // the same seed and system, a longer measurement: the same trajectory for 200 per disk
    let rerun = record(&dir.join("b.mcap"), "3", "300");
    let copy = dir.join("copy.mcap");
    std::fs::copy(&a, &copy).unwrap();
    let copy = copy.to_str().unwrap();
    let respelled = dir.join(".").join("a.mcap");
    let respelled = respelled.to_str().unwrap();

    assert_one_line_error(&["analyse", &a, &a], "are the same file");
    assert_one_line_error(&["analyse", &a, respelled, "--json"], "are the same file");
    assert_one_line_error(&["analyse", &a, respelled], respelled);
    for twin in [copy, rerun.as_str()] {
        assert_one_line_error(&["analyse", &a, twin], "recordings of the same run (seed 3");
        let out = helfand(&["analyse", &a, twin]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&a) && err.contains(twin), "{err}");
        assert!(out.stdout.is_empty(), "printed a result: {err}");
    }
    // a folder holding a copy of a recording also named on its own
    let folder = dir.join("folder");
    std::fs::create_dir(&folder).unwrap();
    std::fs::copy(&a, folder.join("a.mcap")).unwrap();
    assert_one_line_error(
        &["analyse", folder.to_str().unwrap(), &a],
        "recordings of the same run",
    );

    // a copy whose stored seed was changed (same length, so the file stays readable) is still the
    // same content: its measurement starts from the same snapshot
    let mut bytes = std::fs::read(&a).unwrap();
    let needle = b"\"seed\":3";
    let at = bytes
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("the run description holds the seed");
    bytes[at + needle.len() - 1] = b'9';
    let patched = dir.join("patched.mcap");
    std::fs::write(&patched, &bytes).unwrap();
    let patched = patched.to_str().unwrap();
    let out = helfand(&["analyse", &a, patched]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "a copy with another seed was analysed"
    );
    assert!(out.stdout.is_empty(), "printed a result: {err}");
    assert!(err.contains(patched) && !err.contains("panicked"), "{err}");

    let both = json(&["analyse", &a, &other_seed, "--json"]);
    assert_eq!(both["trajectories"], 2);
    let se = both["shear_viscosity"]["stderr"].as_f64().unwrap();
    assert!(se > 0.0, "two seeds, stderr {se}");
    let _ = std::fs::remove_dir_all(&dir);
}
