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
