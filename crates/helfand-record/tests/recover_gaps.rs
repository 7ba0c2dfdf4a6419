//! `recover` keeps every intact chunk after a damaged one (issue 11 item 5): the events after the
//! gap form a new segment from the next snapshot, verify replays each segment, the analysis
//! stream refuses to bridge the gap, and a damaged run-description metadata falls back on the
//! run message in chunk 1. Every recording is seeded; failures name the seed.

use helfand_engine::{
    theory::Enskog, Collision, Lattice, Measure, RunPlan, Simulation, SystemConfig,
};
use helfand_record::{
    recover, verify, DescriptionSource, EndReason, RecordError, RecordOptions, Recorder, Recording,
    SinkOptions,
};
use std::path::{Path, PathBuf};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helfand-recover-gaps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    path
}

const SEED: u64 = 41;
const EVENTS: u64 = 60_000;

/// N = 400 at ν = 0.5, 60 000 recorded events in chunks of 64 KiB (about 25), periodic
/// snapshots every `snapshot_every` (simulated time) if given; returns the engine's events.
fn record(path: &Path, snapshot_every: Option<f64>) -> Vec<Collision> {
    let cfg = SystemConfig {
        n: 400,
        nu: 0.5,
        lattice: Lattice::Square,
        seed: SEED,
        cells: None,
    };
    let plan = RunPlan {
        equilibrate_collisions: 2000,
        measure: Measure::Collisions(EVENTS),
        sample_dt: Some(Enskog::henderson(0.5).mean_free_time),
    };
    let mut sim = Simulation::new(&cfg).unwrap();
    let options = RecordOptions {
        snapshot_every,
        sink: SinkOptions {
            chunk_size: 64 << 10,
            max_flush_interval: None,
            overwrite: true,
            ..SinkOptions::default()
        },
        ..RecordOptions::default()
    };
    let mut rec = Recorder::create(path, &cfg, &plan, sim.state().box_size(), options).unwrap();
    let mut log = Log(Vec::new());
    let outcome = helfand_engine::run(&mut sim, &plan, &mut (&mut log, &mut rec)).unwrap();
    rec.finish(EndReason::of_run(&outcome)).unwrap();
    log.0
}

struct Log(Vec<Collision>);
impl helfand_engine::Observer for Log {
    fn collision(
        &mut self,
        c: &Collision,
        _: &helfand_engine::State,
    ) -> helfand_engine::ObserverResult {
        self.0.push(*c);
        Ok(helfand_engine::Control::Continue)
    }
}

/// (offset, length) of every chunk record, from the file's summary.
fn chunks(path: &Path) -> Vec<(u64, u64)> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|c| (c.chunk_start_offset, c.chunk_length))
        .collect()
}

fn damaged_copy(src: &Path, name: &str, edit: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let mut bytes = std::fs::read(src).unwrap();
    edit(&mut bytes);
    let out = temp(name);
    std::fs::write(&out, bytes).unwrap();
    out
}

/// Every event of the recovered file equals the engine's event of the same index.
fn events_match(rec: &Recording, engine: &[Collision]) -> u64 {
    let first = engine.len() as u64 - EVENTS; // the equilibration is not recorded
    let mut n = 0;
    for b in rec.batches().unwrap() {
        let b = b.unwrap();
        for k in 0..b.len() {
            let index = b.first_event + k as u64;
            let c = b.collision(k);
            let e = engine[index as usize];
            assert!(
                index >= first,
                "seed {SEED}: event {index} before the recording"
            );
            assert_eq!(
                (c.time, c.i, c.j, c.r_ij),
                (e.time, e.i, e.j, e.r_ij),
                "seed {SEED}: event {index}"
            );
            // dv is stored as a factor of r_ij: exact but for the rare dv_inexact (~1 ulp)
            let dv = (c.dv_i[0] - e.dv_i[0])
                .abs()
                .max((c.dv_i[1] - e.dv_i[1]).abs());
            assert!(
                dv <= 1e-15 * e.dv_i[0].hypot(e.dv_i[1]),
                "seed {SEED}: event {index}"
            );
            n += 1;
        }
    }
    n
}

#[test]
fn one_damaged_chunk_loses_only_the_events_up_to_the_next_snapshot() {
    let path = temp("gaps-full.mcap");
    let engine = record(&path, Some(1.0));
    let chunks = chunks(&path);
    assert!(
        chunks.len() >= 10,
        "seed {SEED}: only {} chunks",
        chunks.len()
    );
    let (at, len) = chunks[chunks.len() / 3];
    let broken = damaged_copy(&path, "gaps-flipped.mcap", |b| {
        b[(at + len / 2) as usize] ^= 0x55
    });
    let out = temp("gaps-recovered.mcap");
    let report = recover(&broken, &out).unwrap();
    let end = &report.stats.end;
    assert_eq!(end.reason, EndReason::Recovered);
    assert_eq!(report.damaged.len(), 1, "seed {SEED}: {:?}", report.damaged);
    assert_eq!(end.gaps.len(), 1, "seed {SEED}: {:?}", end.gaps);
    let gap = &end.gaps[0];
    let lost = gap.lost_events().unwrap();
    // one chunk holds ~1600 events; up to the next snapshot (every ~5 t_E here) costs at most
    // a few thousand more
    assert!(lost > 0 && lost < 10_000, "seed {SEED}: lost {lost}");
    assert_eq!(end.events, EVENTS - lost, "seed {SEED}");
    assert!(report
        .input_problem
        .as_deref()
        .unwrap()
        .contains("checksum"));
    assert_eq!(report.unreplayable_events, 0);

    let rec = Recording::open(&out).unwrap();
    assert_eq!(events_match(&rec, &engine), EVENTS - lost);
    let v = verify(&rec).unwrap_or_else(|e| panic!("seed {SEED}: {e}"));
    assert_eq!(v.events, EVENTS - lost);
    assert_eq!(v.segments, 1);
    assert_eq!(v.measurements_compared, end.measurements);
    // the analysis does not bridge the gap: a clear refusal naming it
    match rec.measurement_stream() {
        Err(e @ RecordError::Gap { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains(&format!("events {}..", gap.from_event.unwrap())),
                "{text}"
            );
            assert!(text.contains("does not bridge a gap"), "{text}");
        }
        Err(e) => panic!("seed {SEED}: expected a gap error, got {e}"),
        Ok(_) => panic!("seed {SEED}: the analysis stream bridged a gap"),
    }
}

#[test]
fn a_damaged_chunk_without_a_later_snapshot_says_what_it_cannot_keep() {
    // snapshots only at the start and the end; the end cut off too
    let path = temp("nosnap-full.mcap");
    record(&path, None);
    let chunks = chunks(&path);
    let (at, len) = chunks[chunks.len() / 2];
    let (last, _) = chunks[chunks.len() - 1];
    let broken = damaged_copy(&path, "nosnap-broken.mcap", |b| {
        b[(at + len / 2) as usize] ^= 0x01;
        b.truncate(last as usize + 100);
    });
    let out = temp("nosnap-recovered.mcap");
    let report = recover(&broken, &out).unwrap();
    assert!(report.stats.end.gaps.is_empty());
    assert_eq!(report.damaged.len(), 2, "{:?}", report.damaged);
    // every intact chunk after the damaged one is counted, not kept
    assert!(
        report.unreplayable_events > 10_000,
        "seed {SEED}: {}",
        report.unreplayable_events
    );
    let rec = Recording::open(&out).unwrap();
    assert!(rec.events() + report.unreplayable_events < EVENTS);
    verify(&rec).unwrap();
}

#[test]
fn a_damaged_run_metadata_falls_back_on_the_run_message_in_chunk_1() {
    let path = temp("meta-full.mcap");
    record(&path, Some(1.0));
    let bytes = std::fs::read(&path).unwrap();
    let (chunk1, _) = chunks(&path)[0];
    // the metadata record is the one before chunk 1: find its opcode after the header
    let meta = (8..chunk1 as usize)
        .find(|&k| bytes[k] == 0x0C && bytes[k + 9..].starts_with(&[11, 0, 0, 0]))
        .expect("helfand.run metadata record");
    // (1) its length field corrupt: the record framing is lost up to chunk 1
    let broken = damaged_copy(&path, "meta-length.mcap", |b| b[meta + 5] = 0x7f);
    match Recording::open(&broken) {
        Err(_) => {}
        Ok(_) => panic!("a corrupt metadata length opens"),
    }
    let out = temp("meta-length-recovered.mcap");
    let report = recover(&broken, &out).unwrap_or_else(|e| panic!("seed {SEED}: {e}"));
    assert_eq!(report.description_source, DescriptionSource::Message);
    assert_eq!(report.stats.end.events, EVENTS);
    assert!(report.stats.end.gaps.is_empty());
    let rec = Recording::open(&out).unwrap();
    assert!(rec.description_mismatch().is_none());
    verify(&rec).unwrap();
    // (2) a value changed in the metadata JSON: the CRC-checked message wins
    let text = String::from_utf8_lossy(&bytes[meta..chunk1 as usize]).into_owned();
    let nu = meta + text.find("\"nu\":0.5").expect("nu in the metadata") + 6;
    let broken = damaged_copy(&path, "meta-nu.mcap", |b| b[nu] = b'7');
    let out = temp("meta-nu-recovered.mcap");
    let report = recover(&broken, &out).unwrap();
    assert_eq!(report.description_source, DescriptionSource::Message);
    let rec = Recording::open(&out).unwrap();
    assert_eq!(rec.description().nu, 0.5);
    verify(&rec).unwrap();
    // (3) the header record's opcode destroyed as well
    let broken = damaged_copy(&path, "meta-header.mcap", |b| {
        b[8] = 0xee;
        b[meta + 5] = 0x7f;
    });
    let out = temp("meta-header-recovered.mcap");
    let report = recover(&broken, &out).unwrap_or_else(|e| panic!("seed {SEED}: {e}"));
    assert_eq!(report.stats.end.events, EVENTS);
}

#[test]
fn damage_outside_every_chunk_loses_no_event() {
    // a message index record (after a chunk) with a corrupt length: the scan resynchronises at
    // the next chunk, whose events continue the segment, so there is no gap
    let path = temp("index-full.mcap");
    record(&path, Some(1.0));
    let chunks = chunks(&path);
    let (at, len) = chunks[3];
    let index = (at + len) as usize;
    let broken = damaged_copy(&path, "index-broken.mcap", |b| {
        assert_eq!(b[index], 0x07, "a message index follows the chunk");
        b[index + 8] = 0x40;
    });
    let out = temp("index-recovered.mcap");
    let report = recover(&broken, &out).unwrap();
    assert_eq!(report.damaged.len(), 1, "{:?}", report.damaged);
    assert!(report.stats.end.gaps.is_empty());
    assert_eq!(report.stats.end.events, EVENTS);
    verify(&Recording::open(&out).unwrap()).unwrap();
}
