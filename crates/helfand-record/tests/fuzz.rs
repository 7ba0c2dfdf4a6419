//! A seeded mutation fuzzer over opening, fully reading, verifying and (one input in ten)
//! recovering a recording, in-process through the library (issue 11: at least 10⁶ inputs).
//! Every input must give a typed error or a result, never a panic or a hang (a watchdog aborts
//! the process if one input takes over 300 s of wall time, far above the milliseconds one
//! takes, so that a busy machine does not trip it; the slowest input is reported). Not in CI:
//!
//! `nice -n 10 cargo test --release -p helfand-record --test fuzz -- --ignored --nocapture`
//!
//! `FUZZ_INPUTS` (default 1 000 000) and `FUZZ_SEED` (default 1) override the run. A panicking
//! input is written to the temporary folder and named with its seed and index. RELIABILITY.md
//! records the command and the result.

use helfand_engine::{theory::Enskog, Lattice, Measure, RunPlan, Simulation, SystemConfig};
use helfand_record::{
    recover, verify, DescriptionSource, EndReason, Item, RecordOptions, Recorder, Recording,
    Select, SinkOptions,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The seeded choices of the fuzzer, in `usize`.
struct Rng(helfand_test_support::SplitMix64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn below(&mut self, n: usize) -> usize {
        self.0.below(n as u64) as usize
    }
}

/// A small recording (N = 20, 300 events, 1 KiB chunks: a dozen chunks with batches,
/// snapshots and measurements in ~20 kB), so that a million inputs take an hour, not a day.
fn seed_file(dir: &Path) -> Vec<u8> {
    let cfg = SystemConfig {
        n: 20,
        nu: 0.4,
        lattice: Lattice::Square,
        seed: 3,
        cells: None,
    };
    let t_e = Enskog::henderson(0.4).mean_free_time;
    let plan = RunPlan {
        equilibrate_collisions: 50,
        measure: Measure::Collisions(300),
        sample_dt: Some(4.0 * t_e),
    };
    let mut sim = Simulation::new(&cfg).unwrap();
    let path = dir.join("fuzz-seed.mcap");
    let _ = std::fs::remove_file(&path);
    let options = RecordOptions {
        record_equilibration: true,
        snapshot_every: Some(8.0 * t_e),
        batch_size: 64,
        sink: SinkOptions {
            chunk_size: 1024,
            max_flush_interval: None,
            ..SinkOptions::default()
        },
        ..RecordOptions::default()
    };
    let mut rec = Recorder::create(&path, &cfg, &plan, sim.state().box_size(), options).unwrap();
    let outcome = helfand_engine::run(&mut sim, &plan, &mut rec).unwrap();
    // with the engine checkpoint, so its decoding and validation are fuzzed too
    rec.finish_with(EndReason::of_run(&outcome), Some(&sim.checkpoint()))
        .unwrap();
    std::fs::read(&path).unwrap()
}

/// One to four mutations of the seed: bit flips, random bytes, a zeroed or repeated or removed
/// range, a cut, bytes inserted, a range copied from elsewhere in the file.
fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        let len = b.len().max(1);
        let at = rng.below(len);
        let span = 1 + rng.below(64.min(len));
        let end = (at + span).min(b.len());
        let start = at.min(b.len());
        match rng.below(8) {
            0 | 1 => {
                if at < b.len() {
                    b[at] ^= 1 << rng.below(8);
                }
            }
            2 => b[start..end].iter_mut().for_each(|x| *x = rng.next() as u8),
            3 => b[start..end].iter_mut().for_each(|x| *x = 0),
            4 => {
                let piece = b[start..end].to_vec();
                b.splice(end..end, piece);
            }
            5 => {
                b.drain(start..end);
            }
            6 => b.truncate(at),
            _ => {
                let from = rng.below(len);
                let piece = b[from.min(b.len())..(from + span).min(b.len())].to_vec();
                let to = rng.below(b.len().max(1));
                let stop = (to + piece.len()).min(b.len());
                b[to..stop].copy_from_slice(&piece[..stop - to]);
            }
        }
    }
    b
}

/// Opens, reads everything, verifies and (if `recover_too`) recovers one input; the outcome as
/// a short word for the tally.
fn exercise(input: &Path, out: &Path, recover_too: bool) -> String {
    let mut outcome = match Recording::open(input) {
        Err(e) => format!("open: {}", kind(&e.to_string())),
        Ok(rec) => {
            let mut read_error = None;
            if let Ok(items) = rec.items(Select::ALL) {
                for item in items {
                    match item {
                        Ok(
                            Item::Batch(_)
                            | Item::Snapshot(_)
                            | Item::Measurement(_)
                            | Item::RunEnd(_),
                        ) => {}
                        Err(e) => {
                            read_error = Some(e);
                            break;
                        }
                    }
                }
            }
            if let Ok(stream) = rec.measurement_stream() {
                for c in stream.collisions() {
                    if c.is_err() {
                        break;
                    }
                }
            }
            match (read_error, verify(&rec)) {
                (Some(e), _) => format!("read: {}", kind(&e.to_string())),
                (None, Ok(_)) => "valid".into(),
                (None, Err(e)) => format!("verify: {}", kind(&e.to_string())),
            }
        }
    };
    if recover_too {
        let _ = std::fs::remove_file(out);
        match recover(input, out) {
            // with chunk 1 lost, the run description comes from the metadata copy, which no CRC
            // protects: recover says so, and verify of the output is then only required to fail
            // cleanly if the copy was damaged
            Ok(r) if r.description_source == DescriptionSource::Metadata => {
                let valid = Recording::open(out).is_ok_and(|r| verify(&r).is_ok());
                outcome += if valid {
                    "; recovered"
                } else {
                    "; recovered from a damaged metadata copy, does not verify"
                };
            }
            Ok(_) => {
                let problem = match Recording::open(out) {
                    Ok(r) => verify(&r).err().map(|e| e.to_string()),
                    Err(e) => Some(e.to_string()),
                };
                match problem {
                    None => outcome += "; recovered",
                    Some(p) => {
                        eprintln!("recovered file does not verify: {p}");
                        outcome += "; recovered, NOT VALID";
                    }
                }
            }
            Err(_) => outcome += "; not recoverable",
        }
    }
    outcome
}

/// The kind of an error message: its text up to the first number or quote, without the path.
fn kind(message: &str) -> String {
    let text = message
        .split_once(".mcap")
        .map_or(message, |(_, rest)| rest);
    text.chars()
        .take_while(|c| !c.is_ascii_digit() && *c != '(' && *c != '\'')
        .collect::<String>()
        .trim_matches(|c: char| c == ':' || c.is_whitespace())
        .chars()
        .take(60)
        .collect()
}

#[test]
#[ignore = "fuzz, minutes: nice -n 10 cargo test --release -p helfand-record --test fuzz -- --ignored --nocapture"]
fn a_million_mutated_recordings_never_panic_or_hang() {
    let inputs: u64 = std::env::var("FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    // tmpfs when there is one: a million small files
    let base = if Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let dir = base.join(format!("helfand-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let original = seed_file(&dir);
    let (input, out) = (dir.join("input.mcap"), dir.join("out.mcap"));
    // watchdog: the index of the input being exercised and when it started
    let current = Arc::new(AtomicU64::new(0));
    let started = Arc::new(AtomicU64::new(0));
    let clock = Instant::now();
    {
        let (current, started) = (current.clone(), started.clone());
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_secs(1));
            let since = clock.elapsed().as_millis() as u64 - started.load(Ordering::Relaxed);
            if since > 300_000 {
                eprintln!(
                    "HANG: seed {seed}, input {} has run for {since} ms",
                    current.load(Ordering::Relaxed)
                );
                std::process::abort();
            }
        });
    }
    let mut rng = Rng(helfand_test_support::SplitMix64(seed));
    let mut tally: BTreeMap<String, u64> = BTreeMap::new();
    let mut panics = 0u64;
    let mut slowest = (Duration::ZERO, 0u64);
    let t0 = Instant::now();
    // FUZZ_ONLY=K: regenerate input K (the sequence is seeded), keep it and exercise only it
    let only: Option<u64> = std::env::var("FUZZ_ONLY").ok().and_then(|v| v.parse().ok());
    for k in 0..inputs {
        let bytes = mutate(&original, &mut rng);
        if let Some(only) = only {
            if k < only {
                continue;
            }
            let keep = std::env::temp_dir().join(format!("helfand-fuzz-seed{seed}-{k}.mcap"));
            std::fs::write(&keep, &bytes).unwrap();
            eprintln!("input {k} kept as {}", keep.display());
        }
        std::fs::write(&input, &bytes).unwrap();
        current.store(k, Ordering::Relaxed);
        started.store(clock.elapsed().as_millis() as u64, Ordering::Relaxed);
        let recover_too = k % 10 == 0;
        let one = Instant::now();
        let result = std::panic::catch_unwind(|| exercise(&input, &out, recover_too));
        slowest = slowest.max((one.elapsed(), k));
        match result {
            Ok(outcome) => {
                if outcome.contains("NOT VALID") {
                    let keep = std::env::temp_dir()
                        .join(format!("helfand-fuzz-invalid-seed{seed}-{k}.mcap"));
                    std::fs::write(&keep, &bytes).unwrap();
                    eprintln!("  (input {k}, kept as {})", keep.display());
                }
                *tally.entry(outcome).or_insert(0) += 1
            }
            Err(_) => {
                panics += 1;
                let keep =
                    std::env::temp_dir().join(format!("helfand-fuzz-panic-seed{seed}-{k}.mcap"));
                std::fs::write(&keep, &bytes).unwrap();
                eprintln!("PANIC: seed {seed}, input {k}, kept as {}", keep.display());
            }
        }
        if only.is_some() {
            eprintln!("input {k}: {tally:?}");
            break;
        }
        if (k + 1) % 100_000 == 0 {
            eprintln!("{} inputs, {:.0} s", k + 1, t0.elapsed().as_secs_f64());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "fuzz: seed {seed}, {inputs} inputs ({} bytes seed file) in {:.0} s, {panics} panics, slowest input {} ({:.3} s); outcomes:",
        original.len(),
        t0.elapsed().as_secs_f64(),
        slowest.1,
        slowest.0.as_secs_f64()
    );
    for (outcome, count) in &tally {
        eprintln!("  {count:>8}  {outcome}");
    }
    assert_eq!(panics, 0, "seed {seed}: {panics} inputs panicked");
    let invalid: u64 = tally
        .iter()
        .filter(|(o, _)| o.contains("NOT VALID"))
        .map(|(_, n)| n)
        .sum();
    assert_eq!(
        invalid, 0,
        "seed {seed}: recover wrote files that do not verify"
    );
}
