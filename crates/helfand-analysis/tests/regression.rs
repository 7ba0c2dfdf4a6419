//! Replay regression: the analysis of a fixed synthetic stream must match the committed JSON
//! exactly (`tests/fixtures/synthetic_analysis.json`). Regenerate only with a stated reason in the
//! commit message: `HELFAND_BLESS=1 cargo test --release -p helfand-analysis --test regression`.

mod common;

use helfand_analysis::{analyse, AnalysisOptions, Interval};

#[test]
fn synthetic_stream_matches_committed_analysis() {
    let seed = 77;
    let (snap, cols) = common::synthetic(seed, 8, 20_000, |k| 0.05 * k as f64 + 0.01);
    let o = AnalysisOptions {
        dt: Interval::Absolute(0.5),
        dt_scan: vec![Interval::Absolute(2.0)],
        fit_window_te: Some([1.0, 10.0]),
        max_lag_te: 40.0,
        ..AnalysisOptions::default()
    };
    let a = analyse(&snap, cols, &o).unwrap();
    // compared as text: serde_json writes the shortest round-trip form of every float, while
    // its default parser may be one ulp off, so values are not compared after parsing
    let got = serde_json::to_string_pretty(&a).unwrap() + "\n";
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/synthetic_analysis.json"
    );
    if std::env::var("HELFAND_BLESS").is_ok() {
        std::fs::write(path, &got).unwrap();
    }
    let want = std::fs::read_to_string(path).unwrap();
    if got != want {
        let (g, w): (serde_json::Value, serde_json::Value) = (
            serde_json::from_str(&got).unwrap(),
            serde_json::from_str(&want).unwrap(),
        );
        for key in w.as_object().unwrap().keys() {
            if g.get(key) != w.get(key) {
                eprintln!("seed {seed}: field {key} differs");
            }
        }
        panic!("seed {seed}: analysis differs from {path}");
    }
}
