//! Replay regression: the analysis of the committed fixture recording matches the committed
//! result exactly. A change here means the analysis computes something else from the same
//! recording; regenerate only for a stated reason, with
//! `HELFAND_UPDATE_FIXTURES=1 cargo test --release --test fixture_analysis`, and say why in the
//! commit.

use std::process::Command;

const RECORDING: &str = "recordings/fixtures/n64-nu0.5-seed7.mcap";
const EXPECTED: &str = "recordings/fixtures/n64-nu0.5-seed7.analysis.json";

#[test]
fn fixture_analysis_matches_the_committed_result() {
    let out = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(["analyse", RECORDING, "--dt-scan", "0.1,1", "--json"])
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pretty = serde_json::to_string_pretty(&got).unwrap() + "\n";
    if std::env::var_os("HELFAND_UPDATE_FIXTURES").is_some() {
        std::fs::write(EXPECTED, &pretty).unwrap();
    }
    let expected = std::fs::read_to_string(EXPECTED).expect("committed expected result");
    let expected: serde_json::Value = serde_json::from_str(&expected).unwrap();
    assert!(
        got == expected,
        "analysis of {RECORDING} changed:\n{pretty}"
    );
}

/// The same run recorded before recordings carried an engine checkpoint (format version 1 with
/// five channels): later versions keep reading it, to the same analysis, and resume it from its
/// last snapshot.
const BEFORE_CHECKPOINTS: &str = "recordings/fixtures/before-checkpoints/n64-nu0.5-seed7.mcap";

#[test]
fn a_recording_from_before_checkpoints_reads_verifies_and_analyses_the_same() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_helfand"))
            .args(args)
            .output()
            .expect("the binary runs");
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    let out = run(&[
        "analyse",
        BEFORE_CHECKPOINTS,
        "--dt-scan",
        "0.1,1",
        "--json",
    ]);
    let mut got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(EXPECTED).unwrap()).unwrap();
    // the only difference: the path it names
    got["recordings"][0] = expected["recordings"][0].clone();
    assert!(got == expected, "the older file analyses differently");
    let verified = String::from_utf8(run(&["verify", BEFORE_CHECKPOINTS]).stdout).unwrap();
    assert!(
        verified.starts_with("ok: 9920 collisions") && !verified.contains("checkpoint"),
        "{verified}"
    );
    let dir = std::env::temp_dir().join(format!("helfand-test-{}-legacy", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let child = dir.join("child.mcap");
    let out = run(&[
        "simulate",
        "--resume",
        BEFORE_CHECKPOINTS,
        "--collisions-per-disk",
        "10",
        "--record",
        child.to_str().unwrap(),
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["resumed_from"]["continuation"], "snapshot");
    assert_eq!(report["resumed_from"]["event_index"], 9920);
    let _ = std::fs::remove_dir_all(&dir);
}
