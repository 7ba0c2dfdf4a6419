//! The Ψ₆ drift check of a real sweep: a triangular crystal at ν = 0.69 measured right after a
//! token equilibration melts during the measurement and is flagged, by the halves and by the
//! trend test over the blocks; a ν = 0.5 fluid is not; task files written before the check (or
//! before the blocks) still collect.
//!
//! Measured (VALIDATION.md, "Ψ₆ drift check"; 4 trajectories per seed set, N = 1024, 500 t_E):
//! the crystal's ΔΨ₆ was −0.15 … −0.24 at 5.5–9.9 standard errors (floor 0.05) for all eight
//! seed sets starting at 1, 11, …, 71; the fluid's |ΔΨ₆| ≤ 0.007 at ≤ 1.2 standard errors for
//! the five starting at 31, …, 71.

use helfand_study::sweep::{
    self, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice, TaskResult,
};
use std::sync::atomic::AtomicBool;

const SEED: u64 = 1;

fn grid(nu: f64, lattice: LatticeChoice, equilibrate: Equilibration) -> Grid {
    Grid {
        n: vec![1024],
        nu: vec![nu],
        trajectories: 4,
        seed: SEED,
        run_length: Some(helfand_study::RunLength::enskog_times(500.0)),
        equilibrate,
        lattice,
        record: RecordChoice::None,
        start: helfand_study::sweep::StartChoice::Lattice,
    }
}

#[test]
fn a_melting_crystal_is_flagged_and_a_fluid_is_not() {
    let grids = [
        grid(0.5, LatticeChoice::Square, Equilibration::Auto),
        grid(
            0.69,
            LatticeChoice::Triangular,
            Equilibration::CollisionsPerDisk(20.0),
        ),
    ];
    // the short analysis windows of a 500 t_E run are what they are; only the drift matters
    let analysis = PlanAnalysis::default();
    let plan = sweep::plan(&grids, &analysis, vec![]).expect("a valid grid");
    let never = AtomicBool::new(false);
    let results: Vec<TaskResult> = plan
        .tasks
        .iter()
        .map(|t| {
            sweep::run_task(t, &analysis, None, None, &never)
                .expect("the task runs")
                .expect("not stopped")
        })
        .collect();
    for r in &results {
        let h = r.psi6_halves.expect("every task measures Psi6 halves");
        assert_eq!(
            (h.first.frames, h.second.frames),
            (sweep::PSI6_FRAMES_PER_HALF, sweep::PSI6_FRAMES_PER_HALF),
            "seed {}: {h:?}",
            r.task.seed
        );
    }
    let summary = sweep::summarize(&plan, &results).expect("the summary");
    let [fluid, crystal] = &summary.states[..] else {
        panic!("two states, got {}", summary.states.len())
    };
    let f = fluid.drift.as_ref().expect("a drift check");
    let c = crystal.drift.as_ref().expect("a drift check");
    let context = format!("seeds {SEED}..{}: fluid {f:?}, crystal {c:?}", SEED + 3);
    // the fluid: Ψ₆ ≈ 0.85/√N ≈ 0.027 in both halves, no drift, no note
    assert!(
        f.psi6_first_half.unwrap() < 0.06 && f.psi6_second_half.unwrap() < 0.06,
        "{context}"
    );
    assert!(!f.psi6_drifts, "{context}");
    assert!(!fluid.notes.iter().any(|n| n.contains("Ψ₆")), "{context}");
    // the crystal: ordered at first, melting, by far more than the floor and 3 standard errors
    let d = c.psi6_difference.unwrap();
    assert!(c.psi6_first_half.unwrap() > 0.3, "{context}");
    assert!(d < -2.0 * c.psi6_drift_floor.unwrap(), "{context}");
    assert!(c.psi6_drifts, "{context}");
    // the trend test over the 24 blocks sees the melting too (Ψ₆ falls through the run), and
    // leaves the fluid alone
    let (ct, ft) = (
        c.psi6_trend.as_ref().unwrap(),
        f.psi6_trend.as_ref().unwrap(),
    );
    assert!(ct.drifts && ct.change_over_run < 0.0, "{context}");
    assert!(
        !ft.drifts && !f.z_trend.as_ref().unwrap().drifts,
        "{context}"
    );
    assert!(
        crystal
            .notes
            .iter()
            .any(|n| n.starts_with("note: Ψ₆ trends through the measurement")),
        "{context}: {:?}",
        crystal.notes
    );
    assert!(
        !fluid.notes.iter().any(|n| n.contains("trend")),
        "{context}"
    );
    assert!(
        crystal
            .notes
            .iter()
            .any(|n| n.starts_with("note: Ψ₆ drifts between the halves")
                && n.contains("the ordering was still changing")),
        "{context}: {:?}",
        crystal.notes
    );
    // summary.csv carries the Ψ₆ columns, as many fields as the header names
    let header = sweep::csv_header();
    let row = sweep::csv_row(crystal);
    let columns: Vec<&str> = header.split(',').collect();
    let at = |name: &str| columns.iter().position(|c| *c == name).unwrap();
    let fields: Vec<&str> = row.split(',').collect();
    assert_eq!(fields[at("psi6_drifts")], "true", "{row}");
    assert_eq!(fields[at("psi6_trend_drifts")], "true", "{row}");
    assert_eq!(
        fields[at("z_mser_truncation_blocks")]
            .parse::<usize>()
            .unwrap(),
        c.z_trend.as_ref().unwrap().mser_truncation_blocks
    );
    assert_eq!(
        fields[at("psi6_first_half")].parse::<f64>().unwrap(),
        c.psi6_first_half.unwrap()
    );
    let (before_notes, _) = row.split_once(",\"").unwrap();
    assert_eq!(
        before_notes.split(',').count(),
        at("notes"),
        "{header}\n{row}"
    );

    // a task file from before the check (no psi6_halves) still reads, and its state then has no
    // Ψ₆ check and says so; its Z check is unchanged
    let old: Vec<TaskResult> = results
        .iter()
        .map(|r| {
            let mut v = serde_json::to_value(r).unwrap();
            let object = v.as_object_mut().unwrap();
            object.remove("psi6_halves");
            object.remove("z_blocks");
            object.remove("psi6_blocks");
            serde_json::from_value(v).expect("an old task file reads")
        })
        .collect();
    assert!(old.iter().all(|r| r.psi6_halves.is_none()));
    let old_summary = sweep::summarize(&plan, &old).unwrap();
    let o = old_summary.states[1].drift.as_ref().unwrap();
    assert!(o.psi6_first_half.is_none() && !o.psi6_drifts, "{o:?}");
    assert!(o.z_trend.is_none() && o.psi6_trend.is_none(), "{o:?}");
    assert!(old_summary.states[1]
        .notes
        .iter()
        .any(|n| n.starts_with("note: no Z trend test")));
    assert_eq!((o.z_first_half, o.z_drifts), (c.z_first_half, c.z_drifts));
    assert!(old_summary.states[1]
        .notes
        .iter()
        .any(|n| n.starts_with("note: no Ψ₆ drift check")));
    let old_row = sweep::csv_row(&old_summary.states[1]);
    assert_eq!(old_row.split(',').nth(at("psi6_drifts")), Some(""));
    assert_eq!(old_row.split(',').nth(at("z_trend_drifts")), Some(""));
}
