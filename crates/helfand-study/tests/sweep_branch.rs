//! Branched dense states through the library: one start per state, its tasks branch from it bit
//! for bit and then differ, a task rerun from the same start file is the same task, and a missing
//! or damaged start file is a one-line error. Small: N = 64, a few 10⁴ collisions per run.

use helfand_study::sweep::{
    self, fingerprint, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice, StartChoice,
    SweepDir, SweepError, Task,
};
use helfand_study::RunLength;
use std::sync::atomic::AtomicBool;

const SEED: u64 = 11;

fn grid() -> Grid {
    Grid {
        n: vec![64],
        nu: vec![0.4, 0.66],
        trajectories: 3,
        seed: SEED,
        run_length: Some(RunLength::CollisionsPerDisk(400.0)),
        equilibrate: Equilibration::CollisionsPerDisk(300.0),
        lattice: LatticeChoice::Square,
        record: RecordChoice::None,
        start: StartChoice::Auto,
    }
}

fn scratch(name: &str) -> SweepDir {
    let dir = std::env::temp_dir().join(format!(
        "helfand-study-branch-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    SweepDir::new(dir)
}

#[test]
fn a_branched_states_tasks_share_the_start_bit_for_bit_and_then_differ() {
    let dir = scratch("share");
    let plan = sweep::plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
    assert_eq!(plan.starts.len(), 1, "seed {SEED}");
    dir.create(&plan, false).unwrap();
    let never = AtomicBool::new(false);
    let ran = dir.run_unfinished(&plan, None, 2, &never, &()).unwrap();
    assert_eq!((ran.ran, ran.starts_made), (6, 1), "seed {SEED}");
    let start = dir
        .start(&plan.starts[0])
        .unwrap()
        .expect("the start is made");
    assert_eq!(fingerprint(&start.configuration), start.fingerprint);
    // the check phase measured Z and Ψ₆ over its halves
    assert!(start.z_halves.is_some() && start.psi6_halves.is_some() && start.drift.is_some());
    let branched: Vec<&Task> = plan.tasks.iter().filter(|t| t.start.is_some()).collect();
    assert_eq!(branched.len(), 3);
    let results: Vec<_> = branched
        .iter()
        .map(|t| dir.result(t).unwrap().expect("finished"))
        .collect();
    let mut zs = Vec::new();
    for r in &results {
        let rec = r.start.as_ref().expect("a branch records its start");
        assert_eq!(rec.fingerprint, start.fingerprint, "seed {SEED}");
        zs.push(r.analysis.pressure.z);
        // its own collisions only: the start's are not counted again
        let own = (sweep::BRANCH_DECORRELATE_PER_DISK + 400.0) * 64.0 / 2.0;
        assert_eq!(r.total_collisions, own as u64, "seed {SEED}");
    }
    // then they differ: each branch has its own velocities
    assert!(
        zs[0] != zs[1] && zs[1] != zs[2] && zs[0] != zs[2],
        "{zs:?} (seed {SEED})"
    );
    // the lattice tasks below the threshold record no start
    for t in plan.tasks.iter().filter(|t| t.start.is_none()) {
        assert!(dir.result(t).unwrap().unwrap().start.is_none());
    }
    // a task rerun from the start file is the same task, bit for bit
    let again = sweep::run_task(branched[1], &plan.analysis, None, Some(&start), &never)
        .unwrap()
        .unwrap();
    // (Debug: every float exactly, and a coefficient without a plateau is NaN, which == refuses)
    assert_eq!(
        format!("{:?}", again.analysis),
        format!("{:?}", results[1].analysis),
        "seed {SEED}"
    );
    assert_eq!(again.z_halves, results[1].z_halves);
    assert_eq!(again.total_collisions, results[1].total_collisions);

    // the summary says how each state started
    let summary = sweep::summarize(&plan, &[results[0].clone(), results[2].clone()]).unwrap();
    let s = &summary.states[0];
    match &s.start {
        Some(sweep::StateStart::Branch {
            start_fingerprint,
            branch_per_disk,
            start_equilibrate_per_disk,
            ..
        }) => {
            assert_eq!(*start_fingerprint, start.fingerprint);
            assert_eq!(*branch_per_disk, sweep::BRANCH_DECORRELATE_PER_DISK);
            assert_eq!(*start_equilibrate_per_disk, 300.0);
        }
        other => panic!("{other:?}"),
    }
    assert!(
        s.notes.iter().any(|n| n.contains("branched")),
        "{:?}",
        s.notes
    );
    std::fs::remove_dir_all(dir.path()).unwrap();
}

#[test]
fn a_missing_or_damaged_start_file_is_a_one_line_error_naming_it() {
    let dir = scratch("damaged");
    let plan = sweep::plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
    dir.create(&plan, false).unwrap();
    let never = AtomicBool::new(false);
    let task = plan.tasks.iter().find(|t| t.start.is_some()).unwrap();
    let one_line = |e: SweepError, needle: &str| {
        let text = e.to_string();
        assert_eq!(text.lines().count(), 1, "{text}");
        assert!(text.contains(needle), "{text}");
    };
    // missing: a task is not run from nothing (the runners make the start first)
    one_line(
        dir.run_task(&plan, task, &never).unwrap_err(),
        "start-0.json is missing; make it with `helfand sweep run DIR --start-job 0`",
    );
    let job = &plan.starts[0];
    dir.make_start(job, &never).unwrap().unwrap();
    let path = dir.start_path(job);
    let good = std::fs::read_to_string(&path).unwrap();
    let damage = |text: &str, needle: &str| {
        std::fs::write(&path, text).unwrap();
        one_line(dir.run_task(&plan, task, &never).unwrap_err(), needle);
        one_line(dir.start(job).unwrap_err(), needle);
    };
    damage(
        &good[..good.len() / 2],
        "is not a usable start: not a sweep start",
    );
    // one position changed in its last digits
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    let x = v["configuration"]["positions"][5][0].as_f64().unwrap();
    v["configuration"]["positions"][5][0] = serde_json::json!(x + 1e-12);
    damage(&v.to_string(), "does not match its fingerprint");
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["version"] = serde_json::json!(99);
    damage(
        &v.to_string(),
        "version 99 (written by helfand", // a future helfand's: not read as this one's
    );
    // a start file of another job (an earlier plan) is not this one's: the task asks for it
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["job"]["equilibrate_per_disk"] = serde_json::json!(1.0);
    std::fs::write(&path, v.to_string()).unwrap();
    assert!(dir.start(job).unwrap().is_none());
    // and the good file runs the task
    std::fs::write(&path, &good).unwrap();
    assert!(dir.run_task(&plan, task, &never).unwrap().is_some());
    std::fs::remove_dir_all(dir.path()).unwrap();
}

#[test]
fn a_plan_with_an_unknown_start_or_starts_in_version_1_is_refused() {
    let dir = scratch("plan");
    let plan = sweep::plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
    dir.create(&plan, false).unwrap();
    let text = std::fs::read_to_string(dir.plan_path()).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value), needle: &str| {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        f(&mut v);
        std::fs::write(dir.plan_path(), v.to_string()).unwrap();
        let e = dir.plan().unwrap_err().to_string();
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains(needle), "{e}");
    };
    edit(
        &|v| v["tasks"][3]["start"]["kind"] = serde_json::json!("compress"),
        "unknown variant `compress`",
    );
    edit(
        &|v| v["version"] = serde_json::json!(1),
        "version 1 with start jobs",
    );
    edit(&|v| v["version"] = serde_json::json!(3), "version 3");
    edit(
        &|v| v["starts"][0]["equilibrate_per_disk"] = serde_json::json!(5.0),
        "task 3 branches from a start that is not the plan's start 0",
    );
    std::fs::remove_dir_all(dir.path()).unwrap();
}

#[test]
fn a_compressed_start_is_a_liquid_compressed_to_nu_and_says_so() {
    let dir = scratch("compress");
    let mut g = grid();
    g.start = StartChoice::Compress;
    let plan = sweep::plan(&[g], &PlanAnalysis::default(), vec![]).unwrap();
    let job = &plan.starts[0];
    assert_eq!(
        job.route,
        sweep::StartRoute::Compress {
            melt_nu: sweep::start::COMPRESS_MELT_NU,
            melt_per_disk: sweep::start::COMPRESS_MELT_PER_DISK
        }
    );
    // the lattice route is not written (plans and start files read as before)
    let lattice = sweep::plan(&[grid()], &PlanAnalysis::default(), vec![]).unwrap();
    assert!(!serde_json::to_string(&lattice.starts)
        .unwrap()
        .contains("route"));
    dir.create(&plan, false).unwrap();
    let never = AtomicBool::new(false);
    let ran = dir.run_unfinished(&plan, None, 2, &never, &()).unwrap();
    assert_eq!((ran.ran, ran.starts_made), (6, 1), "seed {SEED}");
    let start = dir.start(job).unwrap().unwrap();
    let c = &start.configuration;
    let nu = 64.0 * std::f64::consts::PI / 4.0 / (c.box_size[0] * c.box_size[1]);
    assert!((nu - 0.66).abs() < 1e-9, "{nu}");
    // a different configuration from the lattice route's start of the same state
    let from_lattice = sweep::run_start(&lattice.starts[0], &never)
        .unwrap()
        .unwrap();
    assert_ne!(from_lattice.fingerprint, start.fingerprint);
    // the equilibration and check ran from the compressed liquid: no overlaps, Z near the fluid's
    assert!(start.drift.is_some());
    let results: Vec<_> = plan
        .tasks
        .iter()
        .filter_map(|t| dir.result(t).unwrap())
        .collect();
    let summary = sweep::summarize(&plan, &results).unwrap();
    let s = &summary.states[1];
    match &s.start {
        Some(sweep::StateStart::Branch { start_route, .. }) => {
            assert_eq!(*start_route, job.route)
        }
        other => panic!("{other:?}"),
    }
    assert!(
        s.notes.iter().any(|n| n.contains("compressed to nu")),
        "{:?}",
        s.notes
    );
    std::fs::remove_dir_all(dir.path()).unwrap();
}
