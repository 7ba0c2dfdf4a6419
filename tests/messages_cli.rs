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

/// A recording run on a 1 MiB tmpfs: the error says the disk is full and that `recover` saves
/// the file, which it then does. Needs root for the mount; skipped with a message otherwise.
#[test]
fn a_full_disk_says_so_and_recover_saves_the_file() {
    let dir = scratch("disk-full");
    let mount = dir.join("small");
    std::fs::create_dir_all(&mount).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mount)
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!("skipped: cannot mount a 1 MiB tmpfs here (needs root)");
        return;
    }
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
    unmount();
    assert!(!out.status.success(), "a full disk must fail the run");
    assert!(err.contains("no space left on device"), "{err}");
    assert!(err.contains("helfand recover"), "{err}");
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
