//! Recording round trips, determinism, moments, truncation and the typed errors. Every run is
//! seeded; a failing assertion names its seed.

mod common;

use helfand_engine::{
    theory::Enskog, Collision, Lattice, Measure, MeasurementTape, RunPlan, Simulation, SystemConfig,
};
use helfand_record::{
    recover, verify, EndReason, Item, RecordError, RecordOptions, Recorder, Recording, Select,
    SinkOptions,
};
use std::path::{Path, PathBuf};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helfand-record-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn config(n: usize, nu: f64, lattice: Lattice, seed: u64) -> SystemConfig {
    SystemConfig {
        n,
        nu,
        lattice,
        seed,
        cells: None,
    }
}

fn plan(nu: f64, equilibrate: u64, measure: u64) -> RunPlan {
    RunPlan {
        equilibrate_collisions: equilibrate,
        measure: Measure::Collisions(measure),
        sample_dt: Some(Enskog::henderson(nu).mean_free_time),
    }
}

fn deterministic(options: RecordOptions) -> RecordOptions {
    RecordOptions {
        sink: SinkOptions {
            max_flush_interval: None,
            // some tests record into the same file twice on purpose
            overwrite: true,
            ..options.sink
        },
        ..options
    }
}

/// Records a run; returns the engine's own events too.
fn record(
    path: &Path,
    cfg: &SystemConfig,
    plan: &RunPlan,
    options: RecordOptions,
) -> MeasurementTape {
    let mut sim = Simulation::new(cfg).unwrap_or_else(|e| panic!("seed {}: {e}", cfg.seed));
    let mut rec = Recorder::create(
        path,
        cfg,
        plan,
        sim.state().box_size(),
        deterministic(options),
    )
    .unwrap();
    let mut collect = MeasurementTape::new();
    let outcome = helfand_engine::run(&mut sim, plan, &mut (&mut collect, &mut rec))
        .unwrap_or_else(|e| panic!("seed {}: {e}", cfg.seed));
    let stats = rec.finish(EndReason::of_run(&outcome)).unwrap();
    assert_eq!(stats.end.reason, EndReason::Completed);
    collect
}

#[test]
fn every_engine_event_is_recorded_and_decodes_exactly() {
    let seed = 11;
    let cfg = config(200, 0.5, Lattice::Square, seed);
    let plan = plan(0.5, 2000, 20_000);
    let path = temp("roundtrip.mcap");
    let options = RecordOptions {
        batch_size: 1000,
        snapshot_every: Some(1.0),
        ..RecordOptions::default()
    };
    let collect = record(&path, &cfg, &plan, options);
    let rec = Recording::open(&path).unwrap();
    assert_eq!(rec.events(), 20_000, "seed {seed}");
    assert_eq!(rec.description().n, 200);
    assert_eq!(rec.description().seed, seed);
    assert_eq!(rec.end().first_event, Some(2000));
    assert_eq!(rec.end().dv_inexact, 0, "seed {seed}");
    let mut k = 0;
    for b in rec.batches().unwrap() {
        let b = b.unwrap();
        assert_eq!(b.first_event, 2000 + k as u64, "seed {seed}");
        assert!(b.len() <= 1000);
        for e in 0..b.len() {
            let got = b.collision(e);
            let want = collect.collisions[k];
            assert_eq!(got.time, want.time);
            assert_eq!((got.i, got.j), (want.i, want.j));
            assert_eq!(got.r_ij, want.r_ij);
            assert_eq!(got.dv_i, want.dv_i, "seed {seed}, event {k}");
            k += 1;
        }
    }
    assert_eq!(k, collect.collisions.len());
    let snaps: Vec<_> = rec.snapshots().unwrap().map(|s| s.unwrap()).collect();
    assert_eq!(snaps[0].snapshot, collect.start.clone().unwrap());
    assert!(snaps.len() >= 3, "start, periodic, end: {}", snaps.len());
    let report = verify(&rec).unwrap();
    assert_eq!(report.events, 20_000);
    assert_eq!(report.snapshots_compared as usize, snaps.len() - 1);
}

#[test]
fn same_configuration_and_seed_give_identical_bytes() {
    let cfg = config(100, 0.4, Lattice::Square, 5);
    let plan = plan(0.4, 500, 5000);
    let (a, b) = (temp("det-a.mcap"), temp("det-b.mcap"));
    let options = RecordOptions {
        record_equilibration: true,
        snapshot_every: Some(0.5),
        ..RecordOptions::default()
    };
    record(&a, &cfg, &plan, options.clone());
    record(&b, &cfg, &plan, options.clone());
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "seed 5"
    );
    let other = config(100, 0.4, Lattice::Square, 6);
    record(&b, &other, &plan, options);
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn verify_passes_at_low_medium_and_high_density() {
    for (k, &(nu, lattice)) in [
        (0.1, Lattice::Square),
        (0.5, Lattice::Square),
        (0.85, Lattice::Triangular),
    ]
    .iter()
    .enumerate()
    {
        let seed = 100 + k as u64;
        let cfg = config(100, nu, lattice, seed);
        let plan = plan(nu, 1000, 12_000);
        let path = temp(&format!("density-{k}.mcap"));
        let options = RecordOptions {
            record_equilibration: true,
            snapshot_every: Some(0.3),
            batch_size: 512,
            ..RecordOptions::default()
        };
        record(&path, &cfg, &plan, options);
        let rec = Recording::open(&path).unwrap();
        assert_eq!(rec.events(), 13_000, "nu {nu} seed {seed}");
        let report = verify(&rec).unwrap_or_else(|e| panic!("nu {nu} seed {seed}: {e}"));
        assert_eq!(report.events, 13_000);
        assert!(report.snapshots_compared >= 2, "nu {nu} seed {seed}");
    }
}

#[test]
fn measurements_hold_the_helfand_moments_of_the_collision_stream() {
    let seed = 21;
    let nu = 0.45;
    let cfg = config(60, nu, Lattice::Square, seed);
    let plan = plan(nu, 600, 6000);
    let path = temp("moments.mcap");
    let collect = record(&path, &cfg, &plan, RecordOptions::default());
    let rec = Recording::open(&path).unwrap();
    let measurements: Vec<_> = rec
        .items(Select::ALL)
        .unwrap()
        .filter_map(|i| match i.unwrap() {
            Item::Measurement(m) => Some(m),
            _ => None,
        })
        .collect();
    assert!(measurements.len() > 10);
    // brute force: all N velocities, every rate re-summed after every collision
    let start = collect.start.unwrap();
    let mut v = start.velocities.clone();
    let rate = |v: &[[f64; 2]]| {
        let mut r = [0.0; 5];
        for w in v {
            let e = 0.5 * (w[0] * w[0] + w[1] * w[1]);
            r[0] += w[0] * w[1];
            r[1] += 0.5 * (w[0] * w[0] - w[1] * w[1]);
            r[2] += e;
            r[3] += w[0] * e;
            r[4] += w[1] * e;
        }
        r
    };
    let (mut kin, mut col) = ([0.0; 5], [0.0; 5]);
    let mut t = start.time;
    let mut next = 0;
    for m in &measurements {
        while next < collect.collisions.len() && collect.collisions[next].time <= m.time {
            let c = collect.collisions[next];
            let r = rate(&v);
            for k in 0..5 {
                kin[k] += r[k] * (c.time - t);
            }
            t = c.time;
            let (i, j) = (c.i as usize, c.j as usize);
            let e_before = 0.5 * (v[i][0] * v[i][0] + v[i][1] * v[i][1]);
            v[i] = [v[i][0] + c.dv_i[0], v[i][1] + c.dv_i[1]];
            v[j] = [v[j][0] - c.dv_i[0], v[j][1] - c.dv_i[1]];
            let de = 0.5 * (v[i][0] * v[i][0] + v[i][1] * v[i][1]) - e_before;
            let (rij, dv) = (c.r_ij, c.dv_i);
            col[0] += rij[1] * dv[0];
            col[1] += 0.5 * (rij[0] * dv[0] - rij[1] * dv[1]);
            col[2] += 0.5 * (rij[0] * dv[0] + rij[1] * dv[1]);
            col[3] += rij[0] * de;
            col[4] += rij[1] * de;
            next += 1;
        }
        let r = rate(&v);
        let h = m.helfand;
        let got = [h.shear_xy, h.shear_xx_yy, h.bulk_trace, h.heat_x, h.heat_y];
        for k in 0..5 {
            let want_kin = kin[k] + r[k] * (m.time - t);
            let scale = 1.0 + want_kin.abs() + col[k].abs();
            assert!(
                (got[k].kinetic - want_kin).abs() < 1e-9 * scale,
                "seed {seed} t {} component {k}: kinetic {} vs {}",
                m.time,
                got[k].kinetic,
                want_kin
            );
            assert!(
                (got[k].collisional - col[k]).abs() < 1e-9 * scale,
                "seed {seed} t {} component {k}: collisional {} vs {}",
                m.time,
                got[k].collisional,
                col[k]
            );
        }
        assert_eq!(m.measurement_collisions as usize, next);
        // the raw bulk moment's kinetic part is E_kin · Δt
        let ke = m.kinetic_energy;
        assert!(
            (h.bulk_trace.kinetic - ke * (m.time - start.time)).abs() < 1e-9 * (1.0 + ke * m.time)
        );
    }
    let last = measurements.last().unwrap();
    let z = last.z_running.unwrap();
    assert!(z > 2.0 && z < 5.0, "seed {seed}: running Z {z} at nu {nu}");
}

fn cut(src: &Path, len: u64, name: &str) -> PathBuf {
    let bytes = std::fs::read(src).unwrap();
    let out = temp(name);
    std::fs::write(&out, &bytes[..len as usize]).unwrap();
    out
}

#[test]
fn truncated_copies_report_recoverable_events_and_recover() {
    let seed = 31;
    let cfg = config(400, 0.5, Lattice::Square, seed);
    let plan = plan(0.5, 0, 60_000);
    let path = temp("full.mcap");
    let options = RecordOptions {
        snapshot_every: Some(1.0),
        sink: SinkOptions {
            chunk_size: 64 << 10,
            ..SinkOptions::default()
        },
        ..RecordOptions::default()
    };
    record(&path, &cfg, &plan, options);
    let len = std::fs::metadata(&path).unwrap().len();
    let mut previous = 0;
    for (k, &at) in [len / 8, len / 3, len / 2, len * 9 / 10, len - 40, len - 1]
        .iter()
        .enumerate()
    {
        let broken = cut(&path, at, &format!("cut-{k}.mcap"));
        let recoverable = match Recording::open(&broken) {
            Err(RecordError::Truncated {
                recoverable_events, ..
            }) => recoverable_events,
            other => panic!("seed {seed}, cut at {at}: expected Truncated, got {other:?}"),
        };
        assert!(recoverable >= previous, "cut at {at}");
        assert!(recoverable <= 60_000);
        previous = recoverable;
        let out = temp(&format!("recovered-{k}.mcap"));
        let report = recover(&broken, &out).unwrap();
        assert_eq!(report.stats.end.events, recoverable, "cut at {at}");
        let rec = Recording::open(&out).unwrap();
        assert_eq!(rec.events(), recoverable);
        assert_eq!(rec.end().reason, EndReason::Recovered);
        let v = verify(&rec).unwrap_or_else(|e| panic!("seed {seed}, cut at {at}: {e}"));
        assert_eq!(v.events, recoverable);
    }
    assert!(
        previous > 50_000,
        "a cut just before the end keeps nearly all: {previous}"
    );
}

#[test]
fn typed_errors_for_foreign_broken_and_future_files() {
    let not_mcap = temp("not.mcap");
    std::fs::write(&not_mcap, b"hello, this is not an MCAP file at all").unwrap();
    assert!(matches!(
        Recording::open(&not_mcap),
        Err(RecordError::NotMcap { .. })
    ));

    // an MCAP file of another profile
    let foreign = temp("foreign.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&foreign).unwrap());
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .create(file)
            .unwrap();
        let ch = w
            .add_channel(0, "/chatter", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    match Recording::open(&foreign) {
        Err(RecordError::NotHelfand { reason, .. }) => assert!(reason.contains("ros2"), "{reason}"),
        other => panic!("expected NotHelfand, got {other:?}"),
    }

    // a recording of a future format version
    let cfg = config(50, 0.3, Lattice::Square, 41);
    let plan = plan(0.3, 0, 500);
    let mut d = helfand_record::describe(&cfg, &plan, [10.0, 10.0], &RecordOptions::default());
    d.format_version = helfand_record::FORMAT_VERSION + 1;
    let future = temp("future.mcap");
    let sink = helfand_record::McapSink::create(&future, &d, SinkOptions::default()).unwrap();
    sink.finish(EndReason::Completed).unwrap();
    match Recording::open(&future) {
        Err(RecordError::UnsupportedVersion { found, .. }) => {
            assert_eq!(found, helfand_record::FORMAT_VERSION + 1)
        }
        other => panic!("expected UnsupportedVersion, got {other:?}"),
    }

    // checksum mismatch: a flipped byte in the summary, and in a chunk's stored CRC
    let good = temp("good.mcap");
    record(&good, &cfg, &plan, RecordOptions::default());
    let bytes = std::fs::read(&good).unwrap();
    let mut bad = bytes.clone();
    let n = bad.len();
    bad[n - 60] ^= 0x40; // inside the summary section, before the footer
    let flipped = temp("flipped-summary.mcap");
    std::fs::write(&flipped, &bad).unwrap();
    assert!(
        matches!(
            Recording::open(&flipped),
            Err(RecordError::ChecksumMismatch { .. })
        ),
        "{:?}",
        Recording::open(&flipped)
    );
    // the first chunk record: opcode 0x06, then length, start/end time, size, then the CRC
    let mut chunk = 8;
    while bytes[chunk] != 0x06 {
        let len = u64::from_le_bytes(bytes[chunk + 1..chunk + 9].try_into().unwrap());
        chunk += 9 + len as usize;
    }
    let mut bad = bytes.clone();
    bad[chunk + 1 + 8 + 8 + 8 + 8] ^= 0x01;
    let flipped = temp("flipped-chunk.mcap");
    std::fs::write(&flipped, &bad).unwrap();
    let rec = Recording::open(&flipped).unwrap();
    let err = rec
        .items(Select::ALL)
        .unwrap()
        .find_map(|i| i.err())
        .expect("a checksum error while streaming");
    assert!(matches!(err, RecordError::ChecksumMismatch { .. }), "{err}");
    assert!(verify(&rec).is_err());
}

#[test]
fn writer_refuses_bad_options_with_clear_errors() {
    let cfg = config(50, 0.3, Lattice::Square, 1);
    let plan = plan(0.3, 0, 100);
    let e = Recorder::create(
        &temp("bad.mcap"),
        &cfg,
        &plan,
        [10.0, 10.0],
        RecordOptions {
            snapshot_every: Some(-1.0),
            ..RecordOptions::default()
        },
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("snapshot interval"), "{e}");
    let e = Recorder::create(
        Path::new("/nonexistent-dir/x.mcap"),
        &cfg,
        &plan,
        [10.0, 10.0],
        RecordOptions::default(),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("/nonexistent-dir/x.mcap"), "{e}");
}

#[test]
fn an_idle_open_chunk_is_flushed_within_the_interval() {
    let cfg = config(50, 0.3, Lattice::Square, 51);
    let plan = plan(0.3, 0, 1000);
    // the box of N = 50 at nu = 0.3 (a reader checks that nu, N and the box agree)
    let side = (50.0 * std::f64::consts::PI / (4.0 * 0.3)).sqrt();
    let d = helfand_record::describe(&cfg, &plan, [side, side], &RecordOptions::default());
    let path = temp("durable.mcap");
    let options = SinkOptions {
        max_flush_interval: Some(std::time::Duration::from_millis(50)),
        ..SinkOptions::default()
    };
    let mut sink = helfand_record::McapSink::create(&path, &d, options).unwrap();
    // the bytes go to the temporary name until the file is complete
    let path_while_writing = helfand_record::partial_path(&path);
    let events: Vec<Collision> = (0..100)
        .map(|k| Collision {
            time: k as f64 * 0.01,
            i: k % 50,
            j: (k + 1) % 50,
            r_ij: [0.6, 0.8],
            dv_i: [0.3, 0.4],
        })
        .collect();
    sink.write_events(0, &events).unwrap();
    sink.tick().unwrap();
    let before = std::fs::metadata(&path_while_writing).unwrap().len();
    std::thread::sleep(std::time::Duration::from_millis(120));
    sink.tick().unwrap();
    let after = std::fs::metadata(&path_while_writing).unwrap().len();
    assert!(
        after > before,
        "the open chunk reached the file: {before} -> {after}"
    );
    // a crash now (the file as it is on disk) keeps those 100 events
    let snapshot = cut(&path_while_writing, after, "durable-copy.mcap");
    match Recording::open(&snapshot) {
        Err(RecordError::Truncated {
            recoverable_events, ..
        }) => assert_eq!(recoverable_events, 100),
        other => panic!("expected Truncated, got {other:?}"),
    }
    sink.finish(EndReason::Completed).unwrap();
    assert_eq!(Recording::open(&path).unwrap().events(), 100);
}

/// Rewrites a recording through the public writer API with one event changed.
fn tampered(src: &Path, name: &str, event: u64, change: impl Fn(&mut Collision)) -> PathBuf {
    let out = temp(name);
    common::rewrite(
        src,
        &out,
        |_| {},
        |first, events| {
            for (k, e) in events.iter_mut().enumerate() {
                if first + k as u64 == event {
                    change(e);
                }
            }
        },
    );
    out
}

#[test]
fn verify_names_the_first_violation() {
    let seed = 61;
    let cfg = config(80, 0.4, Lattice::Square, seed);
    let plan = plan(0.4, 0, 4000);
    let good = temp("tamper-src.mcap");
    let options = RecordOptions {
        snapshot_every: Some(0.5),
        ..RecordOptions::default()
    };
    record(&good, &cfg, &plan, options);
    // an untouched copy passes
    let copy = tampered(&good, "tamper-none.mcap", u64::MAX, |_| {});
    verify(&Recording::open(&copy).unwrap()).unwrap();
    type Change = Box<dyn Fn(&mut Collision)>;
    let cases: [(&str, Change, &str); 4] = [
        (
            "moved",
            Box::new(|e: &mut Collision| e.r_ij[0] += 1e-6),
            "sigma",
        ),
        (
            "wrong pair",
            Box::new(|e: &mut Collision| e.j = (e.j + 1) % 80),
            "event 1234",
        ),
        (
            "inelastic",
            Box::new(|e: &mut Collision| e.dv_i = [e.dv_i[0] * 1.01, e.dv_i[1] * 1.01]),
            "elastic",
        ),
        (
            "late",
            Box::new(|e: &mut Collision| e.time += 1e-3),
            "event 1234",
        ),
    ];
    for (k, (what, change, expect)) in cases.into_iter().enumerate() {
        let bad = tampered(&good, &format!("tamper-{k}.mcap"), 1234, change);
        let err = verify(&Recording::open(&bad).unwrap())
            .err()
            .unwrap_or_else(|| panic!("seed {seed}: a {what} event passed verify"));
        let text = err.to_string();
        assert!(text.contains(expect), "{what}: {text}");
        assert!(text.contains("event 1234"), "{what}: {text}");
    }
}

#[test]
fn a_recovered_file_never_puts_its_run_end_before_its_last_batch() {
    // one snapshot at the measurement start, then only batches: a cut copy's last snapshot is
    // far older than its last batch
    let cfg = config(100, 0.4, Lattice::Square, 61);
    let plan = plan(0.4, 0, 20_000);
    let path = temp("log-times.mcap");
    let options = RecordOptions {
        sink: SinkOptions {
            chunk_size: 4096,
            ..SinkOptions::default()
        },
        batch_size: 256,
        ..RecordOptions::default()
    };
    record(&path, &cfg, &plan, options);
    let len = std::fs::metadata(&path).unwrap().len();
    let broken = cut(&path, len / 2, "log-times-cut.mcap");
    let out = temp("log-times-recovered.mcap");
    let _ = std::fs::remove_file(&out);
    let report = recover(&broken, &out).unwrap();
    assert!(report.stats.end.events > 1000, "seed 61: {report:?}");
    let bytes = std::fs::read(&out).unwrap();
    let mut last = 0u64;
    let mut messages = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert!(
            m.log_time >= last,
            "seed 61: log time {} of {} after {last} (FORMAT.md §3)",
            m.log_time,
            m.channel.topic
        );
        last = m.log_time;
        messages += 1;
    }
    assert!(messages > 10, "seed 61: {messages} messages");
}

#[test]
fn recover_refuses_an_existing_output_unless_told_and_never_the_input() {
    let cfg = config(50, 0.3, Lattice::Square, 62);
    let src = temp("recover-src.mcap");
    record(&src, &cfg, &plan(0.3, 0, 500), RecordOptions::default());
    let out = temp("recover-out.mcap");
    std::fs::write(&out, "an earlier file").unwrap();
    match helfand_record::recover(&src, &out) {
        Err(RecordError::Exists { path }) => assert_eq!(path, out),
        other => panic!("expected Exists, got {other:?}"),
    }
    assert_eq!(std::fs::read(&out).unwrap(), b"an earlier file");
    let r = helfand_record::recover_with(&src, &out, true).unwrap();
    assert_eq!(r.stats.end.events, 500);
    assert_eq!(Recording::open(&out).unwrap().events(), 500);
    assert!(helfand_record::recover_with(&src, &src, true).is_err());
    assert_eq!(Recording::open(&src).unwrap().events(), 500);
}

/// Issue 19 item 7: two runs racing for one path. The loser's complete recording was left in
/// its temporary file without a word; the error now names where it is.
#[test]
fn a_file_that_appears_during_the_run_is_kept_and_the_recording_is_named() {
    let cfg = config(50, 0.3, Lattice::Square, 52);
    let plan = plan(0.3, 0, 1000);
    let side = (50.0 * std::f64::consts::PI / (4.0 * 0.3)).sqrt();
    let d = helfand_record::describe(&cfg, &plan, [side, side], &RecordOptions::default());
    let path = temp("raced.mcap");
    let _ = std::fs::remove_file(&path);
    let sink = helfand_record::McapSink::create(&path, &d, SinkOptions::default()).unwrap();
    // the other run finished first
    std::fs::write(&path, b"the winner").unwrap();
    let e = sink.finish(EndReason::Completed).unwrap_err().to_string();
    let partial = helfand_record::partial_path(&path);
    assert!(
        e.contains("appeared") && e.contains(&partial.display().to_string()),
        "{e}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), b"the winner");
    assert!(
        Recording::open(&partial).is_ok(),
        "the loser's recording is complete"
    );
    // a chunk size that could not be held in memory (an allocation abort before)
    let e = helfand_record::McapSink::create(
        &temp("huge-chunks.mcap"),
        &d,
        SinkOptions {
            chunk_size: u64::MAX,
            ..SinkOptions::default()
        },
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("at most"), "{e}");
}
