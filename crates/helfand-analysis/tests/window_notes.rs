//! D's window notes: a D without a value (no plateau, solid) has no window, so no note may
//! compare "the halves of its window" (the quick reproduction printed "over NaN:160.0 t_E").

use helfand_analysis::Analysis;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../recordings/fixtures/n64-nu0.5-seed7.analysis.json"
);

fn with_halves(window: serde_json::Value) -> Analysis {
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(FIXTURE).unwrap()).unwrap();
    json["diffusion"]["fit_window"] = window;
    // halves 30 standard errors and 50 % apart: the note's condition holds whenever it is asked
    json["diffusion_halves"] = serde_json::json!({
        "split": 20.0, "first": 0.1, "second": 0.15, "difference_stderr": 0.001
    });
    serde_json::from_value(json).unwrap()
}

#[test]
fn no_halves_note_without_a_window() {
    let notes = with_halves(serde_json::json!([null, null])).diffusion_window_notes();
    assert!(
        notes.iter().all(|n| !n.contains("halves")),
        "a D without a window got a halves note: {notes:?}"
    );
}

#[test]
fn a_halves_note_with_a_window() {
    let notes = with_halves(serde_json::json!([10.0, 40.0])).diffusion_window_notes();
    let halves: Vec<_> = notes.iter().filter(|n| n.contains("halves")).collect();
    assert_eq!(halves.len(), 1, "{notes:?}");
    assert!(halves[0].contains("10.0:20.0 t_E") && !halves[0].contains("NaN"));
}
