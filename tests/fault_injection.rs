//! The fault-injection suite of issue 11: damaged and doctored recordings, killed runs and a
//! closed stdout, each run through the binary. Every case must end in a clear error (exit status
//! 1, one `error:` line, no panic) or a correct result (the analysis of the intact fixture), never
//! a panic (exit 101), a hang (every run has a timeout), an overwritten input, or a wrong number
//! with exit 0. Seeded (`SEED`); a failure names its case. RELIABILITY.md has the table of cases.

mod common;

use common::scratch;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SEED: u64 = 20261215;
/// Longest any single command may take here (the fixture's replay takes milliseconds).
const TIMEOUT: Duration = Duration::from_secs(60);

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("recordings/fixtures/n64-nu0.5-seed7.mcap")
}

/// The suite's seeded choices.
use helfand_test_support::SplitMix64 as Rng;

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs the binary with a timeout (killed and reported as a hang after [`TIMEOUT`]).
fn run(case: &str, args: &[&str]) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            panic!("seed {SEED}, {case}: {args:?} hangs (killed after {TIMEOUT:?})");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = child.wait_with_output().unwrap();
    Outcome {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Success, or a clean failure: status 1 and an `error:` line, never a panic.
fn clean(case: &str, args: &[&str], o: &Outcome) -> bool {
    assert_ne!(
        o.code,
        Some(101),
        "seed {SEED}, {case}: {args:?} panicked: {}",
        o.stderr
    );
    assert!(
        !o.stderr.contains("panicked"),
        "seed {SEED}, {case}: {args:?}: {}",
        o.stderr
    );
    if o.code == Some(0) {
        return true;
    }
    assert_eq!(
        o.code,
        Some(1),
        "seed {SEED}, {case}: {args:?}: {}",
        o.stderr
    );
    let errors: Vec<&str> = o
        .stderr
        .lines()
        .filter(|l| l.starts_with("error:"))
        .collect();
    assert_eq!(
        errors.len(),
        1,
        "seed {SEED}, {case}: {args:?}: {}",
        o.stderr
    );
    false
}

/// The analysis JSON without the file names.
fn analysis(json: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(json).expect("analyse --json prints JSON");
    v.as_object_mut().unwrap().remove("recordings");
    v
}

fn reference() -> serde_json::Value {
    let f = fixture();
    let o = run("reference", &["analyse", f.to_str().unwrap(), "--json"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    analysis(&o.stdout)
}

/// Runs info, verify, analyse and recover on `broken`; every one must be clean, an analysis
/// that succeeds must equal the intact fixture's, and a recovered file must verify. Returns a
/// one-word outcome per command for the table.
fn exercise(case: &str, broken: &Path, reference: &serde_json::Value) -> [&'static str; 4] {
    exercise_with(case, broken, reference, true)
}

/// [`exercise`]; with `strict_recover` false a recovered file need not verify when the input
/// itself does not (a doctored file with valid CRCs: `recover` copies what is intact, it does not
/// repair what was changed), but verify must then fail cleanly.
fn exercise_with(
    case: &str,
    broken: &Path,
    reference: &serde_json::Value,
    strict_recover: bool,
) -> [&'static str; 4] {
    let before = std::fs::read(broken).unwrap();
    let b = broken.to_str().unwrap();
    let word = |ok: bool| if ok { "ok" } else { "error" };
    let info = clean(case, &["info", b], &run(case, &["info", b]));
    let verify = clean(case, &["verify", b], &run(case, &["verify", b]));
    let a = run(case, &["analyse", b, "--json"]);
    let analysed = clean(case, &["analyse", b], &a);
    if analysed {
        assert_eq!(
            analysis(&a.stdout),
            *reference,
            "seed {SEED}, {case}: analyse succeeded with other numbers than the intact file's"
        );
    }
    let out = broken.with_extension("recovered.mcap");
    let _ = std::fs::remove_file(&out);
    let o = out.to_str().unwrap();
    let recovered = clean(case, &["recover", b, o], &run(case, &["recover", b, o]));
    if recovered && (strict_recover || verify) {
        let v = run(case, &["verify", o]);
        assert_eq!(
            v.code,
            Some(0),
            "seed {SEED}, {case}: the recovered file does not verify: {}",
            v.stderr
        );
    } else if recovered {
        clean(case, &["verify", o], &run(case, &["verify", o]));
    }
    assert_eq!(
        std::fs::read(broken).unwrap(),
        before,
        "seed {SEED}, {case}: an input was changed"
    );
    [word(info), word(verify), word(analysed), word(recovered)]
}

/// Top-level records of an MCAP file: (opcode, offset, total length).
fn records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut at = 8;
    let mut out = Vec::new();
    while at + 9 <= bytes.len() - 8 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((bytes[at], at, 9 + len));
        at += 9 + len;
    }
    out
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn cuts_at_many_offsets_end_cleanly_and_recover_to_verified_files() {
    let dir = scratch("fault-cuts");
    let bytes = std::fs::read(fixture()).unwrap();
    let reference = reference();
    let mut rng = Rng(SEED);
    let mut offsets = vec![
        0,
        4,
        8,
        9,
        100,
        bytes.len() - 1,
        bytes.len() - 8,
        bytes.len() - 37,
    ];
    // both sides of every record boundary of the first chunks, and random cuts
    for &(_, at, len) in records(&bytes).iter().take(6) {
        offsets.extend([at + 1, at + len - 1]);
    }
    offsets.extend((0..24).map(|_| rng.below(bytes.len() as u64) as usize));
    let mut tally = std::collections::BTreeMap::new();
    for at in offsets {
        let case = format!("cut at byte {at}");
        let p = write(&dir, &format!("cut-{at}.mcap"), &bytes[..at]);
        let outcome = exercise(&case, &p, &reference);
        // a cut file is never a complete one
        assert_eq!(
            outcome[2], "error",
            "seed {SEED}, {case}: analysed a cut file"
        );
        *tally.entry(outcome).or_insert(0) += 1;
    }
    eprintln!("cuts: {tally:?}");
}

#[test]
fn flipped_bytes_in_every_record_kind_are_caught_or_harmless() {
    let dir = scratch("fault-flips");
    let bytes = std::fs::read(fixture()).unwrap();
    let reference = reference();
    let mut rng = Rng(SEED ^ 1);
    let recs = records(&bytes);
    let mut kinds: Vec<u8> = recs.iter().map(|r| r.0).collect();
    kinds.sort_unstable();
    kinds.dedup();
    // header, schema, channel, chunk, message index, chunk index, statistics, metadata, metadata
    // index, summary offset, data end, footer
    assert!(kinds.len() >= 11, "record kinds {kinds:x?}");
    let mut targets: Vec<(String, usize, usize)> = vec![("magic".into(), 0, 8)];
    for kind in kinds {
        // the first and the last record of each kind
        let of_kind: Vec<_> = recs.iter().filter(|r| r.0 == kind).collect();
        for (which, r) in [("first", of_kind[0]), ("last", of_kind[of_kind.len() - 1])] {
            targets.push((format!("{which} record {kind:#04x}"), r.1, r.2));
        }
    }
    let footer = bytes.len() - 8 - 29;
    targets.push(("footer".into(), footer, 29));
    let mut table = Vec::new();
    for (what, start, len) in targets {
        for _ in 0..3 {
            let at = start + rng.below(len as u64) as usize;
            let mut b = bytes.clone();
            b[at] ^= 1 << rng.below(8);
            let case = format!("{what}: bit flipped at byte {at}");
            let p = write(&dir, &format!("flip-{at}.mcap"), &b);
            table.push((case.clone(), exercise(&case, &p, &reference)));
        }
    }
    for (case, outcome) in &table {
        eprintln!("{case}: info/verify/analyse/recover {outcome:?}");
    }
}

/// The fixture rewritten record by record with the `mcap` crate (so every CRC is valid):
/// `edit_message(k, topic, payload)` returns the payloads to write in its place (none: dropped,
/// two: duplicated), `edit_metadata(name, json)` the JSON of each metadata record.
fn rewritten(
    dir: &Path,
    name: &str,
    mut edit_message: impl FnMut(usize, &str, &[u8]) -> Vec<Vec<u8>>,
    mut edit_metadata: impl FnMut(&str, String) -> String,
) -> PathBuf {
    use mcap::records::{MessageHeader, Metadata, Record};
    let bytes = std::fs::read(fixture()).unwrap();
    let mut writer = mcap::WriteOptions::new()
        .profile("helfand")
        .compression(Some(mcap::Compression::Zstd))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let mut topics = std::collections::HashMap::new();
    let mut k = 0;
    for record in mcap::read::ChunkFlattener::new(&bytes).unwrap() {
        match record.unwrap() {
            Record::Metadata(m) => {
                let mut metadata = m.metadata.clone();
                let json = metadata.remove("json").unwrap();
                metadata.insert("json".into(), edit_metadata(&m.name, json));
                writer
                    .write_metadata(&Metadata {
                        name: m.name,
                        metadata,
                    })
                    .unwrap();
            }
            Record::Schema { header, data } => {
                writer
                    .add_schema(&header.name, &header.encoding, &data)
                    .unwrap();
            }
            Record::Channel(c) => {
                writer
                    .add_channel(c.schema_id, &c.topic, &c.message_encoding, &c.metadata)
                    .unwrap();
                topics.insert(c.id, c.topic);
            }
            Record::Message { header, data } => {
                let topic = topics[&header.channel_id].clone();
                for payload in edit_message(k, &topic, &data) {
                    let h = MessageHeader { ..header };
                    writer.write_to_known_channel(&h, &payload).unwrap();
                }
                k += 1;
            }
            Record::DataEnd(_) => break,
            _ => {}
        }
    }
    writer.finish().unwrap();
    let out = writer.into_inner().into_inner();
    write(dir, name, &out)
}

fn keep(_: usize, _: &str, data: &[u8]) -> Vec<Vec<u8>> {
    vec![data.to_vec()]
}

fn same(_: &str, json: String) -> String {
    json
}

#[test]
fn batches_dropped_or_repeated_with_valid_crcs_are_errors_naming_the_events() {
    let dir = scratch("fault-batches");
    let reference = reference();
    // the rewrite alone changes nothing a reader sees
    let p = rewritten(&dir, "same.mcap", keep, same);
    assert_eq!(exercise("rewritten unchanged", &p, &reference), ["ok"; 4]);
    let mut batch = 0;
    let mut nth_batch = |target: usize, copies: usize| {
        batch = 0;
        move |_: usize, topic: &str, data: &[u8]| -> Vec<Vec<u8>> {
            if topic != "/helfand/collisions" {
                return vec![data.to_vec()];
            }
            batch += 1;
            if batch == target {
                vec![data.to_vec(); copies]
            } else {
                vec![data.to_vec()]
            }
        }
    };
    for (case, copies, needle) in [
        ("batch 100 dropped", 0, "missing"),
        ("batch 100 repeated", 2, "repeated"),
    ] {
        let p = rewritten(
            &dir,
            &format!("{copies}.mcap"),
            nth_batch(100, copies),
            same,
        );
        let outcome = exercise(case, &p, &reference);
        assert_eq!(&outcome[1..3], ["error", "error"], "seed {SEED}, {case}");
        let a = run(case, &["analyse", p.to_str().unwrap()]);
        assert!(a.stderr.contains(needle), "{case}: {}", a.stderr);
        eprintln!("{case}: info/verify/analyse/recover {outcome:?}");
    }
    // the last batch dropped: the stream must not just end early
    let p = rewritten(&dir, "last.mcap", nth_batch(326, 0), same);
    let outcome = exercise("last batch dropped", &p, &reference);
    assert_eq!(&outcome[1..3], ["error", "error"]);
    eprintln!("last batch dropped: {outcome:?}");
    // a measurement dropped: verify fails, the analysis (which does not use them) is unchanged
    let p = rewritten(
        &dir,
        "measurement.mcap",
        |k, topic, data| {
            if topic == "/helfand/measurement" && k == 100 {
                vec![]
            } else {
                vec![data.to_vec()]
            }
        },
        same,
    );
    let outcome = exercise_with("a measurement dropped", &p, &reference, false);
    assert_eq!(outcome[1], "error", "verify accepted a missing measurement");
    eprintln!("a measurement dropped: {outcome:?}");
}

/// Replaces the first `"key":value` of a JSON text by `"key":new`.
fn patch(json: &str, key: &str, new: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    v[key] = serde_json::from_str(new).unwrap();
    serde_json::to_string(&v).unwrap()
}

#[test]
fn patched_run_descriptions_and_run_ends_are_refused_or_harmless() {
    let dir = scratch("fault-json");
    let reference = reference();
    let run_message = |edit: fn(&str) -> String| {
        move |_: usize, topic: &str, data: &[u8]| -> Vec<Vec<u8>> {
            if topic == "/helfand/run" || topic == "/helfand/run_end" {
                vec![edit(std::str::from_utf8(data).unwrap()).into_bytes()]
            } else {
                vec![data.to_vec()]
            }
        }
    };
    type Edit = fn(&str) -> String;
    let cases: [(&str, Edit, bool, bool); 10] = [
        // (case, edit, in the messages, in the metadata)
        (
            "nu in the metadata only",
            |j| patch(j, "nu", "0.6"),
            false,
            true,
        ),
        ("nu in both copies", |j| patch(j, "nu", "0.6"), true, true),
        ("n in both copies", |j| patch(j, "n", "65"), true, true),
        (
            "box in both copies",
            |j| patch(j, "box_size", "[11.0, 11.0]"),
            true,
            true,
        ),
        (
            "format_version 2",
            |j| patch(j, "format_version", "2"),
            true,
            true,
        ),
        (
            "format renamed",
            |j| patch(j, "format", "\"other\""),
            true,
            true,
        ),
        ("not JSON", |_| "{\"n\": ".to_string(), true, true),
        (
            "run end events",
            |j| {
                if j.contains("\"reason\"") {
                    patch(j, "events", "9000")
                } else {
                    j.to_string()
                }
            },
            true,
            true,
        ),
        (
            "run end end_event",
            |j| {
                if j.contains("\"reason\"") {
                    patch(j, "end_event", "9000")
                } else {
                    j.to_string()
                }
            },
            true,
            true,
        ),
        (
            "run end end_time",
            |j| {
                if j.contains("\"reason\"") {
                    patch(j, "end_time", "60.5")
                } else {
                    j.to_string()
                }
            },
            true,
            true,
        ),
    ];
    for (k, (case, edit, messages, metadata)) in cases.into_iter().enumerate() {
        let p = rewritten(
            &dir,
            &format!("json-{k}.mcap"),
            |i, t, d| {
                if messages {
                    run_message(edit)(i, t, d)
                } else {
                    keep(i, t, d)
                }
            },
            |_, json| if metadata { edit(&json) } else { json },
        );
        let outcome = exercise_with(case, &p, &reference, false);
        // the one CRC-protected copy intact: the file is usable; otherwise verify refuses
        if messages {
            assert_eq!(
                outcome[1], "error",
                "seed {SEED}, {case}: verify accepted it"
            );
        }
        eprintln!("{case}: info/verify/analyse/recover {outcome:?}");
    }
}

/// `simulate --record` killed with SIGKILL at several moments: the temporary file is all that
/// is left, the path asked for is untouched, and `recover` turns it into a file that verifies.
#[cfg(unix)]
#[test]
fn kill_9_at_several_moments_then_recover() {
    let dir = scratch("fault-kill");
    for (k, millis) in [150u64, 400, 900, 1600].into_iter().enumerate() {
        let target = dir.join(format!("run-{k}.mcap"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_helfand"))
            .args([
                "simulate",
                "--n",
                "2000",
                "--nu",
                "0.5",
                "--collisions-per-disk",
                "100000",
            ])
            .args([
                "--record-equilibration",
                "--snapshot-every",
                "5",
                "--record",
            ])
            .arg(&target)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(millis));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        assert!(
            !target.exists(),
            "killed after {millis} ms: the path appeared"
        );
        let partial: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                p.to_string_lossy()
                    .contains(&format!(".run-{k}.mcap.partial"))
            })
            .collect();
        assert_eq!(partial.len(), 1, "killed after {millis} ms: {partial:?}");
        let case = format!("kill -9 after {millis} ms");
        let out = dir.join(format!("saved-{k}.mcap"));
        let (p, o) = (partial[0].to_str().unwrap(), out.to_str().unwrap());
        let r = run(&case, &["recover", p, o]);
        if clean(&case, &["recover", p, o], &r) {
            let v = run(&case, &["verify", o]);
            assert_eq!(v.code, Some(0), "{case}: {}", v.stderr);
            eprintln!("{case}: {}", r.stdout.lines().next().unwrap_or(""));
        } else {
            // only a file killed before its first chunk reached the disk
            assert!(
                r.stderr.contains("before the run description") || r.stderr.contains("truncated"),
                "{case}: {}",
                r.stderr
            );
            eprintln!("{case}: {}", r.stderr.trim());
        }
    }
}

/// A closed stdout (a pipe whose reader has gone, as in `helfand info x | head -c1`) is a quiet
/// exit, not a panic.
#[test]
fn a_closed_stdout_is_a_quiet_exit() {
    let f = fixture();
    for args in [
        vec!["info", f.to_str().unwrap()],
        vec!["verify", f.to_str().unwrap()],
        vec!["analyse", f.to_str().unwrap()],
        vec!["theory", "--nu", "0.5"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_helfand"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader goes away at once
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_ne!(out.status.code(), Some(101), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A chunk whose CRC field is zeroed ("not computed" in MCAP) and whose data is damaged: helfand
/// always writes the CRC, so 0 is checked like any value and the garbage is never replayed (the
/// fuzzer found `analyse` printing numbers from such a chunk with exit 0).
#[test]
fn a_zeroed_chunk_crc_does_not_switch_the_check_off() {
    let dir = scratch("fault-crc0");
    let reference = reference();
    let mut bytes = std::fs::read(fixture()).unwrap();
    let chunks: Vec<_> = records(&bytes)
        .into_iter()
        .filter(|r| r.0 == 0x06)
        .collect();
    let (_, at, len) = chunks[3];
    // the chunk body: start and end times (16 bytes), uncompressed size (8), then the CRC
    let crc = at + 9 + 24;
    bytes[crc..crc + 4].fill(0);
    bytes[at + len / 2] ^= 0x10;
    let p = write(&dir, "crc0.mcap", &bytes);
    let outcome = exercise("zeroed chunk CRC and a damaged chunk", &p, &reference);
    assert_eq!(&outcome[1..], ["error", "error", "ok"], "seed {SEED}");
    let a = run("crc0", &["analyse", p.to_str().unwrap()]);
    // chunks[3] is the file's fourth chunk: messages count chunks from 1, as recover's do
    assert!(
        a.stderr.contains("checksum mismatch in chunk 4"),
        "{}",
        a.stderr
    );
}

// Issue 19: files whose every CRC is valid but whose checkpoint or messages were changed (the
// rewrite above recompresses each chunk and recomputes its CRCs), and runs resumed from them.

/// The fixture with its engine checkpoint decoded, edited and encoded again.
fn with_checkpoint(
    dir: &Path,
    name: &str,
    edit: impl Fn(&mut helfand_engine::Checkpoint),
) -> PathBuf {
    rewritten(
        dir,
        name,
        |_, topic, data| {
            if topic != "/helfand/checkpoint" {
                return vec![data.to_vec()];
            }
            let mut c = helfand_record::decode_checkpoint(data).expect("the fixture's checkpoint");
            edit(&mut c);
            let mut buf = Vec::new();
            helfand_record::encode_checkpoint(&c, &mut buf);
            vec![buf]
        },
        same,
    )
}

/// `simulate --resume` of `p` into a new file in `dir`.
fn resume(case: &str, dir: &Path, p: &Path) -> (Outcome, PathBuf) {
    let out = dir.join(format!(
        "resumed-{}.mcap",
        p.file_stem().unwrap().to_str().unwrap()
    ));
    let _ = std::fs::remove_file(&out);
    let args = [
        "simulate",
        "--resume",
        p.to_str().unwrap(),
        "--record",
        out.to_str().unwrap(),
        "--collisions-per-disk",
        "1",
    ];
    let o = run(case, &args);
    clean(case, &args, &o);
    (o, out)
}

#[test]
fn resume_refuses_a_checkpoint_that_verify_rejects() {
    let dir = scratch("fault-checkpoint");
    // the checkpoint decoded and encoded unchanged: verify and an exact resume both work
    let p = with_checkpoint(&dir, "unchanged.mcap", |_| {});
    assert_eq!(
        run("unchanged", &["verify", p.to_str().unwrap()]).code,
        Some(0)
    );
    let (o, out) = resume("unchanged", &dir, &p);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(o.stdout.contains("its exact continuation"), "{}", o.stdout);
    assert!(out.exists());
    type Edit = fn(&mut helfand_engine::Checkpoint);
    let cases: [(&str, Edit); 5] = [
        ("vx[0] += 1", |c| c.vx[0] += 1.0),
        ("collisions = 2^64 - 1", |c| c.collisions = u64::MAX),
        ("collisions = 0", |c| c.collisions = 0),
        // the run's samples fell due at every step of an endless loop (40 MB in 20 s)
        ("epoch = 1e300", |c| c.epoch = 1e300),
        ("x[3] moved by 0.25", |c| c.x[3] += 0.25),
    ];
    for (k, (case, edit)) in cases.into_iter().enumerate() {
        let p = with_checkpoint(&dir, &format!("checkpoint-{k}.mcap"), edit);
        let before = std::fs::read(&p).unwrap();
        let v = run(case, &["verify", p.to_str().unwrap()]);
        assert!(
            !clean(case, &["verify"], &v),
            "seed {SEED}, {case}: verify accepted it"
        );
        let (o, out) = resume(case, &dir, &p);
        assert_eq!(
            o.code,
            Some(1),
            "seed {SEED}, {case}: resumed: {}",
            o.stdout
        );
        assert!(
            o.stderr.contains("not resumed") && o.stderr.contains("checkpoint"),
            "{case}: {}",
            o.stderr
        );
        assert!(!out.exists(), "{case}: a recording was written");
        assert_eq!(std::fs::read(&p).unwrap(), before);
        eprintln!("{case}: verify and resume refuse it: {}", o.stderr.trim());
    }
}

/// The fixture with event `k` of collision batch `batch` changed by `edit`.
fn with_collision(
    dir: &Path,
    name: &str,
    batch: usize,
    k: usize,
    edit: fn(&mut helfand_engine::Collision),
) -> PathBuf {
    let mut seen = 0;
    rewritten(
        dir,
        name,
        move |_, topic, data| {
            if topic != "/helfand/collisions" {
                return vec![data.to_vec()];
            }
            seen += 1;
            if seen != batch {
                return vec![data.to_vec()];
            }
            let b = helfand_record::CollisionBatch::decode(data).unwrap();
            let mut events: Vec<_> = (0..b.len()).map(|e| b.collision(e)).collect();
            edit(&mut events[k]);
            let mut buf = Vec::new();
            helfand_record::CollisionBatch::encode_events(b.first_event, &events, &mut buf);
            vec![buf]
        },
        same,
    )
}

#[test]
fn analyse_refuses_a_collision_that_breaks_the_collision_rule_as_verify_does() {
    let dir = scratch("fault-collision-rule");
    let reference = reference();
    type Edit = fn(&mut helfand_engine::Collision);
    let cases: [(&str, Edit); 3] = [
        // dv_factor = 0: Z came out 4.2059 against 4.1784, exit 0
        ("dv_i = 0", |c| c.dv_i = [0.0, 0.0]),
        ("dv_i doubled", |c| {
            c.dv_i = [2.0 * c.dv_i[0], 2.0 * c.dv_i[1]]
        }),
        ("dv_i turned across r_ij", |c| {
            c.dv_i = [-c.dv_i[1], c.dv_i[0]]
        }),
    ];
    for (k, (case, edit)) in cases.into_iter().enumerate() {
        // batch 300 of 326: in the measurement phase
        let p = with_collision(&dir, &format!("rule-{k}.mcap"), 300, 5, edit);
        let outcome = exercise_with(case, &p, &reference, false);
        assert_eq!(&outcome[1..3], ["error", "error"], "seed {SEED}, {case}");
        let a = run(case, &["analyse", p.to_str().unwrap()]);
        assert!(a.stderr.contains("collision rule"), "{case}: {}", a.stderr);
        eprintln!("{case}: {outcome:?}: {}", a.stderr.trim());
    }
}

#[test]
fn recover_salvages_the_rest_of_a_chunk_with_one_malformed_message() {
    let dir = scratch("fault-malformed-message");
    let mut seen = 0;
    let p = rewritten(
        &dir,
        "malformed.mcap",
        move |_, topic, data| {
            if topic == "/helfand/collisions" {
                seen += 1;
                if seen == 150 {
                    // a batch message cut short inside its (CRC-valid) chunk
                    return vec![data[..12].to_vec()];
                }
            }
            vec![data.to_vec()]
        },
        same,
    );
    let out = dir.join("out.mcap");
    let args = ["recover", p.to_str().unwrap(), out.to_str().unwrap()];
    let o = run("malformed batch", &args);
    assert_eq!(o.code, Some(0), "recover gave up: {}", o.stderr);
    assert!(o.stdout.contains("does not decode"), "{}", o.stdout);
    assert!(o.stdout.contains("gap:"), "{}", o.stdout);
    let v = run("malformed batch", &["verify", out.to_str().unwrap()]);
    assert_eq!(v.code, Some(0), "{}", v.stderr);
    let info = run(
        "malformed batch",
        &["info", out.to_str().unwrap(), "--json"],
    );
    let info: serde_json::Value = serde_json::from_str(&info.stdout).unwrap();
    // the lost batch, and what follows it up to the next snapshot, are all that is missing
    let events = info["collisions"]
        .as_u64()
        .expect("info --json has the event count");
    assert!(
        events > 5000 && events < 9920,
        "{events} events kept: {}",
        o.stdout
    );
    eprintln!(
        "malformed batch: {events} of 9920 events kept\n{}",
        o.stdout
    );
}

#[test]
fn recover_says_when_measurements_are_lost_with_the_measurement_start_snapshot() {
    let dir = scratch("fault-measurement-start");
    let p = rewritten(
        &dir,
        "no-start.mcap",
        |_, topic, data| {
            let start = topic == "/helfand/snapshot"
                && helfand_record::RecordedSnapshot::decode(data).unwrap().kind
                    == helfand_record::SnapshotKind::MeasurementStart;
            if start {
                vec![]
            } else {
                vec![data.to_vec()]
            }
        },
        same,
    );
    let out = dir.join("out.mcap");
    let args = ["recover", p.to_str().unwrap(), out.to_str().unwrap()];
    let o = run("measurement start lost", &args);
    clean("measurement start lost", &args, &o);
    assert!(
        o.stdout.contains("measurements are left out")
            && o.stdout.contains("measurement-start snapshot"),
        "recover dropped the measurements silently: {}",
        o.stdout
    );
    eprintln!("measurement start lost: {}", o.stdout);
}

/// The fixture with every chunk's compression field renamed from `zstd` to `lz4` (lengths
/// adjusted; the data stays zstd: what is refused is the name, before any decompression).
fn lz4_named(bytes: &[u8]) -> Vec<u8> {
    let mut out = bytes[..8].to_vec();
    for (opcode, at, len) in records(bytes) {
        let record = &bytes[at..at + len];
        if opcode != 0x06 {
            out.extend_from_slice(record);
            continue;
        }
        let body = &record[9..];
        let name_len = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
        assert_eq!(&body[32..32 + name_len], b"zstd");
        let mut new = body[..28].to_vec();
        new.extend_from_slice(&3u32.to_le_bytes());
        new.extend_from_slice(b"lz4");
        new.extend_from_slice(&body[32 + name_len..]);
        out.push(0x06);
        out.extend_from_slice(&(new.len() as u64).to_le_bytes());
        out.extend_from_slice(&new);
    }
    let tail = records(bytes).last().map(|&(_, at, len)| at + len).unwrap();
    out.extend_from_slice(&bytes[tail..]);
    out
}

#[test]
fn an_lz4_file_is_named_as_such_not_called_damaged() {
    let dir = scratch("fault-lz4");
    let p = write(
        &dir,
        "lz4.mcap",
        &lz4_named(&std::fs::read(fixture()).unwrap()),
    );
    let out = dir.join("out.mcap");
    // (only recover: the other readers stop at the summary, whose CRC this rewrite breaks)
    let args = ["recover", p.to_str().unwrap(), out.to_str().unwrap()];
    let o = run("lz4", &args);
    assert!(!clean("lz4", &args, &o), "{args:?} succeeded: {}", o.stdout);
    assert!(
        o.stderr.contains("lz4") && o.stderr.contains("not a helfand compression"),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
    let partials = std::fs::read_dir(&dir).unwrap().filter(|e| {
        e.as_ref()
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains("partial")
    });
    assert_eq!(partials.count(), 0, "a temporary file was left");
}

/// The fixture with chunk `k` (1-based) named `lz4` instead of `zstd`, padded by the byte the
/// shorter name frees (MCAP allows padding after a chunk's data): every offset, the summary and
/// its CRC stay valid, so the streaming readers of `verify` and `analyse` reach the chunk.
fn one_chunk_lz4_named(bytes: &[u8], k: usize) -> Vec<u8> {
    let (_, at, len) = records(bytes)
        .into_iter()
        .filter(|r| r.0 == 0x06)
        .nth(k - 1)
        .unwrap();
    let body = &bytes[at + 9..at + len];
    let name_len = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
    assert_eq!(&body[32..32 + name_len], b"zstd");
    let mut new = body[..28].to_vec();
    new.extend_from_slice(&3u32.to_le_bytes());
    new.extend_from_slice(b"lz4");
    new.extend_from_slice(&body[32 + name_len..]);
    new.push(0); // the padding
    assert_eq!(new.len(), body.len());
    let mut out = bytes.to_vec();
    out[at + 9..at + len].copy_from_slice(&new);
    out
}

#[test]
fn the_streaming_readers_name_an_lz4_chunk_as_such() {
    // issue 19 item 6: recover's "lz4 is not a helfand compression" was tested, the streaming
    // readers' message for such a chunk never (the earlier rewrite broke the summary CRC first)
    let dir = scratch("fault-lz4-stream");
    let bytes = std::fs::read(fixture()).unwrap();
    let p = write(&dir, "lz4-chunk3.mcap", &one_chunk_lz4_named(&bytes, 3));
    let path = p.to_str().unwrap();
    for args in [["verify", path], ["analyse", path]] {
        let o = run("lz4-stream", &args);
        assert!(!clean("lz4-stream", &args, &o), "{args:?} succeeded");
        assert!(
            o.stderr.contains("chunk 3 uses compression 'lz4'")
                && o.stderr.contains("not a helfand compression"),
            "{args:?}: {}",
            o.stderr
        );
        assert_eq!(o.stderr.trim_end().lines().count(), 1, "{}", o.stderr);
    }
    // recover keeps the chunks around it, as for any chunk it cannot read (it calls this one
    // damaged: the padding makes its lengths disagree with its compressed size)
    let out = dir.join("out.mcap");
    let o = run("lz4-stream", &["recover", path, out.to_str().unwrap()]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let o = run("lz4-stream", &["verify", out.to_str().unwrap()]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
}
