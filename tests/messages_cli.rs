//! Clear messages of issue 11 item 14: a too dilute ν, a full disk, a corrupt length field, plan
//! limits (`--collisions-per-disk`, `--chunk-size`, `--sample-dt`), floats in their shortest
//! form and a path named once.

mod common;

use common::{assert_one_line_error, helfand, json, scratch};
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("recordings/fixtures/n64-nu0.5-seed7.mcap")
}

#[test]
fn a_packing_fraction_below_the_engines_limit_is_refused_with_the_reason() {
    // 1e-7 used to run for a while and then stop with "disks 91 and 85 overlap"
    assert_one_line_error(
        &["simulate", "--n", "100", "--nu", "1e-7"],
        "1e-7 is below 1e-6, the most dilute state",
    );
    // the limit itself is a valid dilute gas: it runs, conserving energy
    let v = json(&[
        "simulate",
        "--n",
        "100",
        "--nu",
        "1e-6",
        "--equilibrate",
        "10",
        "--collisions-per-disk",
        "20",
        "--json",
    ]);
    assert_eq!(v["collisions"].as_u64(), Some(1000));
    assert!(
        v["energy_drift_relative"].as_f64().unwrap().abs() < 1e-12,
        "{v}"
    );
}

#[test]
fn plans_that_measure_nothing_or_sample_absurdly_often_are_refused() {
    assert_one_line_error(
        &["simulate", "--n", "100", "--collisions-per-disk", "0.001"],
        "--collisions-per-disk 0.001 with N = 100 measures about 0.05 collisions: nothing to measure",
    );
    assert_one_line_error(
        &["simulate", "--n", "100", "--time-abs", "1e-9"],
        "nothing to measure",
    );
    assert_one_line_error(
        &["simulate", "--n", "100", "--sample-dt", "1e-9"],
        "--sample-dt 1e-9 takes about 1e12 samples",
    );
    for size in ["0", "1"] {
        assert_one_line_error(
            &[
                "simulate",
                "--n",
                "100",
                "--chunk-size",
                size,
                "--record",
                "x.mcap",
            ],
            "must be at least 1024 bytes",
        );
    }
    // far more samples than collisions: allowed, with a warning
    let out = helfand(&[
        "simulate",
        "--n",
        "100",
        "--collisions-per-disk",
        "1",
        "--sample-dt",
        "1e-4",
        "--json",
    ]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "warning: --sample-dt 0.0001 takes about 10000 samples for about 50 collisions"
        ),
        "{err}"
    );
}

#[test]
fn floats_print_in_their_shortest_form() {
    // used to say "0.9069 is not below 0.906900"
    let out = helfand(&["simulate", "--nu", "0.9069", "--lattice", "triangular"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("0.9069 is not below 0.9068996821171089, the limit"),
        "{err}"
    );
    // a sample interval given in t_E prints as given, not after a round trip through t_E
    let out = helfand(&[
        "simulate",
        "--n",
        "100",
        "--collisions-per-disk",
        "5",
        "--sample-dt",
        "0.3",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("(0.3 t_E)"), "{text}");
}

#[test]
fn a_corrupt_length_field_is_not_called_truncated() {
    let dir = scratch("corrupt-length");
    let mut bytes = std::fs::read(fixture()).unwrap();
    // the fixture's fourth chunk record (FORMAT.md §1: opcode 0x06, then its u64 length)
    let chunk = 141_949;
    assert_eq!(bytes[chunk], 0x06, "the fixture's fourth chunk");
    bytes[chunk + 4] ^= 0x01;
    let broken = dir.join("length.mcap");
    std::fs::write(&broken, &bytes).unwrap();
    for command in ["verify", "analyse"] {
        let out = helfand(&[command, broken.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success());
        assert!(err.contains("length field is corrupt"), "{command}: {err}");
        assert!(!err.contains("truncated"), "{command}: {err}");
        assert!(err.contains("helfand recover"), "{command}: {err}");
    }
}

#[test]
fn analyse_names_a_path_once() {
    let dir = scratch("path-once");
    let missing = dir.join("missing.mcap");
    let out = helfand(&["analyse", missing.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(err.matches("missing.mcap").count(), 1, "{err}");
    // a damaged file too (the error of the reader names it already)
    let mut bytes = std::fs::read(fixture()).unwrap();
    bytes[141_949 + 20_000] ^= 0x55;
    let broken = dir.join("flipped.mcap");
    std::fs::write(&broken, &bytes).unwrap();
    let out = helfand(&["analyse", broken.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("checksum mismatch"), "{err}");
    assert_eq!(err.matches("flipped.mcap").count(), 1, "{err}");
}

/// `dir/small` with a 1 MiB tmpfs mounted on it (a disk that fills up), or `None` where this
/// process may not mount (not root).
fn tiny_tmpfs(dir: &std::path::Path) -> Option<PathBuf> {
    let mount = dir.join("small");
    std::fs::create_dir_all(&mount).unwrap();
    std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mount)
        .output()
        .is_ok_and(|o| o.status.success())
        .then_some(mount)
}

/// A recording run on a 1 MiB tmpfs: the error says the disk is full and that `recover` saves
/// the file, which it then does. Needs root for the mount; skipped with a message otherwise.
#[test]
fn a_full_disk_says_so_and_recover_saves_the_file() {
    let dir = scratch("disk-full");
    let Some(mount) = tiny_tmpfs(&dir) else {
        eprintln!("skipped: cannot mount a 1 MiB tmpfs here (needs root)");
        return;
    };
    let unmount = || {
        let _ = std::process::Command::new("umount").arg(&mount).status();
    };
    let target = mount.join("r.mcap");
    let out = helfand(&[
        "simulate",
        "--n",
        "1000",
        "--nu",
        "0.5",
        "--collisions-per-disk",
        "200",
        "--record",
        target.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let partial: Vec<PathBuf> = std::fs::read_dir(&mount)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let saved = dir.join("saved.mcap");
    let recovered = partial
        .first()
        .map(|p| helfand(&["recover", p.to_str().unwrap(), saved.to_str().unwrap()]));
    // recovering into the full disk: said so, and no temporary file left to fill it further
    let onto_full = helfand(&[
        "recover",
        fixture().to_str().unwrap(),
        mount.join("x.mcap").to_str().unwrap(),
    ]);
    let left: Vec<PathBuf> = std::fs::read_dir(&mount)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    unmount();
    assert!(!out.status.success(), "a full disk must fail the run");
    assert!(err.contains("no space left on device"), "{err}");
    // the file named is the one that exists (issue 19 item 7)
    let named = partial.first().map(|p| p.display().to_string());
    assert!(
        named.is_some_and(|p| err.contains(&format!("helfand recover {p}"))),
        "{err} {partial:?}"
    );
    let onto_err = String::from_utf8_lossy(&onto_full.stderr);
    assert_eq!(onto_full.status.code(), Some(1), "{onto_err}");
    assert!(
        onto_err.contains("no space left on device") && onto_err.contains("nothing was written"),
        "{onto_err}"
    );
    assert_eq!(
        left, partial,
        "recover left a temporary file on the full disk"
    );
    assert!(!target.exists(), "nothing under the asked name");
    assert_eq!(partial.len(), 1, "{partial:?}");
    let recovered = recovered.unwrap();
    assert!(recovered.status.success(), "{recovered:?}");
    let out = helfand(&["verify", saved.to_str().unwrap()]);
    assert!(out.status.success(), "{out:?}");
}

/// `recover` past a damaged chunk (issue 11 item 5) through the CLI: it names the damaged bytes
/// and the gap, `info` lists the segments, `verify` passes, `analyse` refuses to bridge the gap.
#[test]
fn recover_reports_the_gap_and_analyse_refuses_to_bridge_it() {
    let dir = scratch("recover-gap");
    let mut bytes = std::fs::read(fixture()).unwrap();
    bytes[141_949 + 20_000] ^= 0x55; // inside the fixture's fourth chunk
    let broken = dir.join("flipped.mcap");
    std::fs::write(&broken, &bytes).unwrap();
    let fixed = dir.join("fixed.mcap");
    let (b, f) = (broken.to_str().unwrap(), fixed.to_str().unwrap());
    let out = helfand(&["recover", b, f]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(text.contains("recovered 8896 collisions"), "{text}");
    assert!(
        text.contains("damaged: bytes 141949..189123 of the input (chunk checksum mismatch)"),
        "{text}"
    );
    assert!(text.contains("gap: events 2870..3894 lost"), "{text}");
    let out = helfand(&["info", f]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("segments: 2"), "{text}");
    let out = helfand(&["verify", f]);
    assert!(out.status.success(), "{out:?}");
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("2 segments (a recovered file with gaps)"),
        "{out:?}"
    );
    assert_one_line_error(&["analyse", f], "does not bridge a gap");
}

/// Issue 19 items 4, 5, 7: plans and sizes that would not stop or would abort are refused
/// before anything is allocated, with a short message.
#[test]
fn intervals_and_sizes_that_cannot_finish_or_fit_are_refused() {
    // a name of this process only: a file left by another run must not decide the test
    let never_written =
        std::env::temp_dir().join(format!("helfand-never-written-{}.mcap", std::process::id()));
    let never_written_arg = never_written.to_str().unwrap();
    // ran 12 minutes after SIGINT and SIGTERM (time between snapshots far below t_E)
    assert_one_line_error(
        &[
            "simulate",
            "--n",
            "16",
            "--nu",
            "0.3",
            "--collisions-per-disk",
            "10",
            "--record",
            never_written_arg,
            "--snapshot-every-abs",
            "1e-12",
        ],
        "--snapshot-every-abs 1e-12 writes about",
    );
    assert!(!never_written.exists());
    // capacity overflow (exit 101) and an allocation abort
    for size in ["18446744073709551615", "100000000000"] {
        let out = helfand(&[
            "simulate",
            "--n",
            "100",
            "--record",
            "/tmp/helfand-never.mcap",
            "--chunk-size",
            size,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("at most 1073741824 bytes"), "{err}");
    }
    // a 40 GB allocation abort
    assert_one_line_error(
        &[
            "structure",
            fixture().to_str().unwrap(),
            "--bin-width",
            "1e-9",
        ],
        "--bin-width",
    );
    // aborted at 16 GB without the estimate simulate has
    assert_one_line_error(&["bench", "--n", "1000000000", "--nu", "0.5"], "memory");
    // 1e300 collisions per disk saturated to 2^64 - 1 collisions: a benchmark that never ended
    assert_one_line_error(
        &["bench", "--max-n", "1024", "--collisions-per-disk", "1e300"],
        "more than 1e12",
    );
    assert_one_line_error(
        &["bench", "record", "--collisions-per-disk", "1e300"],
        "more than 1e12",
    );
    assert_one_line_error(&["bench", "--collisions-per-disk=-5"], "finite number > 0");
}

#[test]
fn messages_name_the_real_problem() {
    // "measure at least inf collisions per disk"
    assert_one_line_error(&["simulate", "--n", "0"], "at least 2 disks");
    // 300 digits echoed
    let f = fixture();
    for args in [
        &["theory", "--nu", "1e300"][..],
        &["simulate", "--nu", "1e300"],
        &["structure", f.to_str().unwrap(), "--bin-width", "1e300"],
    ] {
        let out = helfand(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("1e300") && !err.contains("0000000000"),
            "{args:?}: {err}"
        );
    }
    // Luding's g2 = 1.18e270 at nu = 1e-300
    assert_one_line_error(&["theory", "--nu", "1e-300"], "below 1e-6");
    // --branch-seed was ignored without --resume
    let out = helfand(&[
        "simulate",
        "--n",
        "64",
        "--branch-seed",
        "3",
        "--collisions-per-disk",
        "5",
    ]);
    assert!(!out.status.success(), "--branch-seed without --resume ran");
    // "N = 2" was suggested, then refused
    let out = helfand(&["simulate", "--n", "3", "--lattice", "triangular"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !err.contains("N = 2"), "{err}");
    // "the recording's times are damaged" for an option out of range
    let out = helfand(&["analyse", fixture().to_str().unwrap(), "--dt-abs", "1e-300"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !err.contains("damaged") && err.contains("--dt-abs"),
        "{err}"
    );
}

#[test]
fn recover_into_a_folder_is_refused_before_it_writes() {
    let dir = scratch("recover-into-folder");
    std::fs::create_dir_all(dir.join("adir")).unwrap();
    let (f, d) = (fixture(), dir.join("adir"));
    assert_one_line_error(
        &[
            "recover",
            f.to_str().unwrap(),
            d.to_str().unwrap(),
            "--force",
        ],
        "is a folder",
    );
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "a temporary file was left"
    );
}

/// Issue 19 item 4: after SIGTERM, `--trajectories 100000` went on starting trajectories and
/// printed "stopped before measuring" 36 568 times over 30 s. The batch now stops at once.
#[cfg(unix)]
#[test]
fn sigterm_stops_a_batch_of_trajectories_at_once() {
    use std::io::{BufRead, BufReader};
    let dir = scratch("sigterm-batch");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args([
            "simulate",
            "--n",
            "64",
            "--collisions-per-disk",
            "20",
            "--trajectories",
            "100000",
            "--record-dir",
        ])
        .arg(dir.join("runs"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    // the batch is running once a trajectory has finished
    let first = lines.next().unwrap().unwrap();
    assert!(first.starts_with("seed "), "{first}");
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{rest:?}");
    let per_seed = rest.iter().filter(|l| l.starts_with("seed ")).count();
    let not_started = rest.iter().find(|l| l.contains("were not started"));
    assert!(
        not_started.is_some(),
        "{:?}",
        &rest[rest.len().saturating_sub(5)..]
    );
    // only the trajectories already running (and those that started before the signal was
    // handled) report; the rest of the 100 000 never start
    assert!(
        per_seed < 50_000,
        "{per_seed} trajectories reported after SIGTERM"
    );
    eprintln!(
        "after SIGTERM: {per_seed} lines, then {}",
        not_started.unwrap()
    );
}

#[test]
fn huge_and_tiny_numbers_are_echoed_in_a_bounded_form() {
    // issue 19 item 7: a user's 1e300 came back as 301 digits (and 1e-300 as 300 zeros) in
    // errors, notes, table headers and fit-window columns
    let f = fixture();
    let f = f.to_str().unwrap();
    let long_digits = |text: &str| {
        let mut run = 0usize;
        text.chars().any(|c| {
            run = if c.is_ascii_digit() || c == '.' {
                run + 1
            } else {
                0
            };
            run >= 25
        })
    };
    let cases: [&[&str]; 9] = [
        &["analyse", f, "--fit-window", "1e300:1e301"],
        &["analyse", f, "--fit-window", "0:1e300"],
        &["analyse", f, "--dt", "1e300"],
        &["analyse", f, "--dt-scan", "1e300"],
        &["theory", "--nu", "0.5", "--nu-c", "1e300", "--m0", "1e-300"],
        &["structure", f, "--structure-factor", "1e-300"],
        &[
            "simulate",
            "--n",
            "16",
            "--collisions-per-disk",
            "20",
            "--sample-dt-abs",
            "1e300",
        ],
        &[
            "analyse",
            f,
            "--max-lag",
            "1e300",
            "--fit-window",
            "0:1e300",
        ],
        &["analyse", f, "--fit-window-diffusion", "1e299:1e300"],
    ];
    for args in cases {
        let out = helfand(args);
        let text = String::from_utf8_lossy(&out.stdout) + String::from_utf8_lossy(&out.stderr);
        assert!(!text.contains("panicked"), "{args:?}: {text}");
        assert!(
            !long_digits(&text),
            "{args:?} printed a long number: {text}"
        );
    }
    // the echoed number is still there, in its short form
    let out = helfand(&["analyse", f, "--fit-window", "1e300:1e301"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("1e300..1e301"), "{err}");
}

/// `--record-dir` on a full 1 MiB tmpfs: the error names seed-S.mcap (what the user asked for)
/// and the temporary file `recover` can save, not the staging name, which never exists. Needs
/// root for the mount; skipped with a message otherwise.
#[test]
fn a_full_disk_under_record_dir_names_the_asked_file_and_the_one_to_recover() {
    let dir = scratch("disk-full-dir");
    let Some(mount) = tiny_tmpfs(&dir) else {
        eprintln!("skipped: cannot mount a 1 MiB tmpfs here (needs root)");
        return;
    };
    let runs = mount.join("runs");
    let out = helfand(&[
        "simulate",
        "--n",
        "1000",
        "--nu",
        "0.5",
        "--collisions-per-disk",
        "200",
        "--trajectories",
        "2",
        "--record-dir",
        runs.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let files: Vec<PathBuf> = std::fs::read_dir(&runs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let _ = std::process::Command::new("umount").arg(&mount).status();
    assert!(!out.status.success(), "a full disk must fail the run");
    assert!(err.contains("no space left on device"), "{err}");
    // the first trajectory to fail is reported (both fill the same disk)
    let seed = if err.contains("seed 1:") { 1 } else { 2 };
    let asked = runs.join(format!("seed-{seed}.mcap"));
    assert!(
        err.contains(&format!("writing {}: ", asked.display())),
        "the error does not name {}: {err}",
        asked.display()
    );
    // what is left are the writers' temporary files; the error tells `recover` the one of
    // its trajectory, a file that exists
    assert!(!files.is_empty() && files.len() <= 2, "{files:?}");
    assert!(
        files
            .iter()
            .any(|f| err.contains(&format!("helfand recover {}", f.display()))),
        "{err} {files:?}"
    );
    // no other path is named as being written
    assert_eq!(err.matches("writing ").count(), 1, "{err}");
}
