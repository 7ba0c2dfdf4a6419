//! The library behind the CLI: `helfand_study::run_one` with the caller's observers, with and without a
//! recording, and its typed errors.

use helfand_engine::{
    Collision, Control, EngineError, Interval, Lattice, Observer, ObserverResult, State,
    StopOnFlag, SystemConfig,
};
use helfand_record::{EndReason, RecordError, RecordOptions, Recording};
use helfand_study::{run_one, RunError, RunLength, RunSpec};
use std::sync::atomic::{AtomicBool, Ordering};

fn config(seed: u64) -> SystemConfig {
    SystemConfig {
        n: 100,
        nu: 0.3,
        lattice: Lattice::Square,
        seed,
        cells: None,
    }
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("helfand-lib-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Counts collisions and sets a flag at the `at`-th, as a signal handler would.
struct CountAndFlag<'a> {
    seen: u64,
    at: u64,
    flag: &'a AtomicBool,
}

impl Observer for CountAndFlag<'_> {
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        self.seen += 1;
        if self.seen == self.at {
            self.flag.store(true, Ordering::Relaxed);
        }
        Ok(Control::Continue)
    }
}

#[test]
fn extra_observers_see_every_collision_and_a_recording_matches_the_measurements() {
    let dir = scratch("recorded");
    let path = dir.join("run.mcap");
    let spec = RunSpec::new(
        config(5),
        10.0,
        RunLength::CollisionsPerDisk(200.0),
        Some(Interval::EnskogTimes(1.0)),
    )
    .recorded(&path, RecordOptions::default());
    let flag = AtomicBool::new(false);
    let mut counter = CountAndFlag {
        seen: 0,
        at: u64::MAX,
        flag: &flag,
    };
    let report = run_one(&spec, &mut counter).unwrap();
    assert!(!report.interrupted());
    // 10 + 200 collisions per disk of 100 disks, every one seen by the caller's observer
    assert_eq!(counter.seen, 500 + 10_000);
    assert_eq!(report.total_collisions, counter.seen);
    assert_eq!(report.measurements.collisions, 10_000);
    let stats = report
        .recording
        .as_ref()
        .expect("a recording was asked for");
    assert_eq!(stats.end.reason, EndReason::Completed);
    assert_eq!(stats.end.events, 10_000, "the measurement phase only");
    let recording = Recording::open(&path).unwrap();
    assert_eq!(helfand_record::verify(&recording).unwrap().events, 10_000);
    // the same run without a recording measures the same trajectory
    let bare = RunSpec::new(
        config(5),
        10.0,
        RunLength::CollisionsPerDisk(200.0),
        Some(Interval::EnskogTimes(1.0)),
    );
    let again = run_one(&bare, &mut ()).unwrap();
    assert_eq!(again.measurements.z_virial, report.measurements.z_virial);
    assert!(again.recording.is_none());
}

#[test]
fn a_stop_flag_ends_a_recorded_run_as_interrupted_with_a_final_snapshot() {
    let dir = scratch("interrupted");
    let path = dir.join("int.mcap");
    let spec = RunSpec::new(
        config(6),
        0.0,
        RunLength::CollisionsPerDisk(10_000.0),
        Some(Interval::EnskogTimes(1.0)),
    )
    .recorded(&path, RecordOptions::default());
    let flag = AtomicBool::new(false);
    let mut observers = (
        CountAndFlag {
            seen: 0,
            at: 20_000,
            flag: &flag,
        },
        StopOnFlag::new(&flag),
    );
    let report = run_one(&spec, &mut observers).unwrap();
    assert!(report.interrupted());
    let ran = report.total_collisions;
    assert!(
        (20_000..=20_000 + StopOnFlag::POLL_EVERY as u64).contains(&ran),
        "{ran}"
    );
    assert_eq!(report.measurements.collisions, ran);
    let stats = report.recording.unwrap();
    assert_eq!(stats.end.reason, EndReason::Interrupted);
    assert_eq!(stats.end.events, ran);
    assert_eq!(
        stats.end.snapshots, 2,
        "measurement start and the final snapshot"
    );
    let recording = Recording::open(&path).unwrap();
    assert_eq!(helfand_record::verify(&recording).unwrap().events, ran);
}

#[test]
fn errors_are_typed_and_name_fields_not_flags() {
    let bad = SystemConfig {
        nu: 0.9,
        ..config(1)
    };
    let spec = RunSpec::new(
        bad,
        1.0,
        RunLength::Time(Interval::Absolute(1.0)),
        Some(Interval::Absolute(0.5)),
    );
    match run_one(&spec, &mut ()) {
        Err(RunError::Engine(EngineError::InvalidConfig { field, reason })) => {
            assert_eq!(field, "nu");
            assert!(!reason.contains("--"), "{reason}");
        }
        other => panic!("expected an invalid nu, got {other:?}"),
    }
    let dir = scratch("errors");
    let spec = RunSpec::new(
        config(1),
        1.0,
        RunLength::Time(Interval::Absolute(1.0)),
        Some(Interval::Absolute(0.5)),
    )
    .recorded(dir.join("no/such/folder/x.mcap"), RecordOptions::default());
    assert!(matches!(
        run_one(&spec, &mut ()),
        Err(RunError::Record(RecordError::Io { .. }))
    ));
    let mut options = RecordOptions::default();
    options.sink.chunk_size = helfand_record::MIN_CHUNK_SIZE - 1;
    let spec = RunSpec::new(
        config(1),
        1.0,
        RunLength::Time(Interval::Absolute(1.0)),
        Some(Interval::Absolute(0.5)),
    )
    .recorded(dir.join("small.mcap"), options);
    let e = run_one(&spec, &mut ()).unwrap_err();
    assert!(e.to_string().contains("at least 1024"), "{e}");
}

#[test]
fn spans_convert_enskog_times_to_absolute_time() {
    let t_e = helfand_engine::theory::Enskog::henderson(0.3).mean_free_time;
    assert_eq!(RunLength::enskog_times(2.0).time_abs(0.3), Some(2.0 * t_e));
    assert_eq!(
        RunLength::Time(Interval::Absolute(2.0)).time_abs(0.3),
        Some(2.0)
    );
    assert_eq!(RunLength::CollisionsPerDisk(2.0).time_abs(0.3), None);
    let spec = RunSpec::new(
        config(1),
        0.0,
        RunLength::enskog_times(5.0),
        Some(Interval::EnskogTimes(0.5)),
    );
    assert_eq!(spec.plan.measure, helfand_engine::Measure::Time(5.0 * t_e));
    assert_eq!(spec.plan.sample_dt, Some(0.5 * t_e));
}

/// Fails the run at its `at`-th collision, as an engine error would.
struct FailAt {
    seen: u64,
    at: u64,
}

impl Observer for FailAt {
    fn collision(&mut self, _: &Collision, _: &State) -> ObserverResult {
        self.seen += 1;
        if self.seen == self.at {
            return Err("injected failure".into());
        }
        Ok(Control::Continue)
    }
}

#[test]
fn a_recording_never_replaces_an_existing_file_and_an_aborted_one_stays_aside() {
    let dir = scratch("no-overwrite");
    let path = dir.join("keep.mcap");
    let spec = |seed| {
        RunSpec::new(
            config(seed),
            0.0,
            RunLength::CollisionsPerDisk(20.0),
            Some(Interval::EnskogTimes(1.0)),
        )
    };
    let done = run_one(&spec(1).recorded(&path, RecordOptions::default()), &mut ()).unwrap();
    assert_eq!(
        done.recording.unwrap().path,
        path,
        "a completed run is renamed into place"
    );
    let good = std::fs::read(&path).unwrap();
    let only_keep = || {
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["keep.mcap"], "no temporary file is left");
    };
    only_keep();

    // an existing file is refused before the run, by default
    let e = run_one(&spec(2).recorded(&path, RecordOptions::default()), &mut ()).unwrap_err();
    assert!(
        matches!(&e, RunError::Record(RecordError::Exists { path: p }) if *p == path),
        "{e}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), good);
    only_keep();

    // allowed to overwrite, a run that fails after 300 collisions still leaves the good file as
    // it was; what it recorded is a readable, aborted recording under the temporary name
    let mut options = RecordOptions::default();
    options.sink.overwrite = true;
    let e = run_one(
        &spec(3).recorded(&path, options.clone()),
        &mut FailAt { seen: 0, at: 300 },
    )
    .unwrap_err();
    let RunError::Aborted { partial, .. } = &e else {
        panic!("expected an aborted run, got {e}");
    };
    assert!(e.to_string().contains("injected failure"), "{e}");
    assert_eq!(*partial, helfand_record::partial_path(&path));
    assert_eq!(
        std::fs::read(&path).unwrap(),
        good,
        "the good file is untouched"
    );
    let aborted = Recording::open(partial).unwrap();
    assert_eq!(aborted.end().reason, EndReason::Aborted);
    assert!(aborted.events() > 0 && aborted.events() < 300);
    std::fs::remove_file(partial).unwrap();

    // and a run that completes replaces it, as asked
    let replaced = run_one(&spec(4).recorded(&path, options), &mut ()).unwrap();
    assert_eq!(replaced.recording.unwrap().path, path);
    assert_ne!(std::fs::read(&path).unwrap(), good);
    assert_eq!(Recording::open(&path).unwrap().description().seed, 4);
    only_keep();
}

/// Issue 19 item 8: `analyse --curves`, `structure` and `report` write through a temporary
/// name; an existing file that happens to have that name was truncated. It is left alone now.
#[test]
fn a_file_with_the_temporary_name_is_not_truncated() {
    let dir = scratch("temporary-name");
    let out = dir.join("curves.csv");
    let partial = helfand_record::partial_path(&out);
    std::fs::write(&partial, b"someone else's data").unwrap();
    let e = helfand_study::files::write_replacing::<helfand_study::files::OutputFileError>(
        &out,
        true,
        |w| {
            use std::io::Write;
            w.write_all(b"new")
                .map_err(|source| helfand_study::files::OutputFileError::Write {
                    path: out.clone(),
                    source,
                })
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("temporary name"), "{e}");
    assert_eq!(std::fs::read(&partial).unwrap(), b"someone else's data");
    assert!(!out.exists());
}
