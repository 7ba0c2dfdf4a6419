//! The streaming reader's memory is bounded by what the file can hold (issue 19): a corrupt
//! record length below the 2 GiB record limit made `info`, `verify` and `analyse` of a 36 kB
//! file allocate and zero 1.6 GB (found by the fuzz loop, input 420 620 of seed 1).
//!
//! Its own test binary: the peak memory is read with getrusage(RUSAGE_CHILDREN), which covers
//! every child this process waited for, so no other test's child may run here.

mod common;

use common::scratch;
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("recordings/fixtures/n64-nu0.5-seed7.mcap")
}

/// Peak resident memory of the largest child waited for so far, bytes.
fn children_peak_bytes() -> u64 {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage writes a complete rusage into the pointer it is given
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, usage.as_mut_ptr()) };
    assert_eq!(rc, 0, "getrusage failed");
    // SAFETY: initialised by the successful call above
    let usage = unsafe { usage.assume_init() };
    usage.ru_maxrss as u64 * 1024 // kilobytes on Linux
}

#[test]
fn a_corrupt_record_length_is_refused_without_allocating_it() {
    let dir = scratch("reader-memory");
    let mut bytes = std::fs::read(fixture()).unwrap();
    // the first chunk record (opcode 0x06): its compression string's length field says
    // 1.5 GB (below the 2 GiB record limit, far past the end of the 501 kB file) and the
    // record's length 2^62, so the header "fits" in the record (what fuzz input 420 620 had)
    let mut at = 8;
    loop {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if bytes[at] == 0x06 {
            break;
        }
        at += 9 + len;
    }
    bytes[at + 1..at + 9].copy_from_slice(&(1u64 << 62).to_le_bytes());
    // chunk header: start and end time (8 + 8), uncompressed size 8, CRC 4, compression length
    bytes[at + 9 + 28..at + 9 + 32].copy_from_slice(&1_500_000_000u32.to_le_bytes());
    let file = dir.join("long-record.mcap");
    std::fs::write(&file, &bytes).unwrap();
    // info reads the summary, which is intact: it describes the file (and streams its start)
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_helfand"))
        .args(["info", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for command in ["verify", "analyse"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_helfand"))
            .args([command, file.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{command}: {err}");
        assert!(
            err.contains("length field is corrupt") || err.contains("corrupt header"),
            "{command}: {err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{command}: {err}");
    }
    let peak = children_peak_bytes();
    eprintln!("largest child: {:.1} MB", peak as f64 / 1e6);
    // before: about 1.5 GB (the claimed length, zeroed); a run of the intact fixture needs
    // a few tens of MB
    assert!(peak < 300_000_000, "a child peaked at {peak} bytes");
}
