//! End-to-end with `--features viz`: `helfand view --save` on the committed fixture writes an .rrd
//! that Rerun 0.36.3 reads, with the documented entities (one Points2D of N disks per frame, the
//! rings, the plots, the texts), deterministically; `simulate --view-connect` streams the same
//! entities to a headless Rerun (`rerun --save`, no GPU). Needs the `rerun` CLI of
//! `pip install rerun-sdk==0.36.3` for the Rerun-side checks; without it those are skipped with a
//! message (CI installs it).
#![cfg(all(feature = "viz", unix))]

mod common;

use common::{assert_one_line_error, helfand, ok, scratch};
use helfand_viz::rerun;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;

const FIXTURE: &str = "recordings/fixtures/n64-nu0.5-seed7.mcap";
const N: usize = 64;

/// The `rerun` CLI, if on PATH.
fn rerun_cli() -> Option<&'static str> {
    let ok = Command::new("rerun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("SKIPPED: `rerun` is not on PATH (pip install rerun-sdk==0.36.3)");
    }
    ok.then_some("rerun")
}

/// The chunks of the recording store (not the blueprint) of an .rrd file, row ids zeroed.
fn recording_chunks(path: &Path) -> Vec<Chunk> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut chunks = Vec::new();
    for msg in DecoderApp::decode_eager(file).unwrap() {
        if let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() {
            if store.kind() == rerun::StoreKind::Recording {
                chunks.push(Chunk::from_arrow_msg(&arrow).unwrap().zeroed());
            }
        }
    }
    chunks
}

/// Per entity path: the instance count of each row of `component` (in file order), and the rows'
/// times on `timeline` (raw: nanoseconds for sim_time).
fn rows(
    chunks: &[Chunk],
    component: &rerun::ComponentDescriptor,
) -> BTreeMap<String, (Vec<usize>, Vec<i64>)> {
    let mut out: BTreeMap<String, (Vec<usize>, Vec<i64>)> = BTreeMap::new();
    for c in chunks {
        if !c.components().contains_component(component.component) {
            continue;
        }
        let entry = out.entry(c.entity_path().to_string()).or_default();
        entry
            .0
            .extend(c.iter_component_offsets(component.component).map(|s| s.len));
        if let Some(t) = c
            .timelines()
            .get(&rerun::TimelineName::from_static_str("sim_time"))
        {
            entry.1.extend(t.times_raw().iter().copied());
        }
    }
    out
}

#[test]
fn saved_view_has_one_points2d_of_n_disks_per_frame_and_the_documented_entities() {
    let dir = scratch("view-save");
    let rrd = dir.join("v.rrd");
    let rrd_arg = rrd.to_str().unwrap();
    // frames at 0, 50, …, 250 t_E after the measurement start (which lasts ~300 t_E) → 6
    let printed = ok(&[
        "view",
        FIXTURE,
        "--save",
        rrd_arg,
        "--every",
        "50",
        "--to",
        "250",
        "--velocities",
    ]);
    assert!(printed.contains("6 frames of 64 disks"), "{printed}");
    assert!(printed.contains("Rerun 0.36.3"), "{printed}");
    // nothing left under a temporary name
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["v.rrd"]);

    let chunks = recording_chunks(&rrd);
    let disks = rows(&chunks, &rerun::Points2D::descriptor_positions());
    assert_eq!(disks.keys().collect::<Vec<_>>(), ["/box/disks"]);
    let (counts, times) = &disks["/box/disks"];
    assert_eq!(counts, &vec![N; 6], "one Points2D of N disks per frame");
    // frames 50 t_E apart on sim_time, increasing
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    let colours = rows(&chunks, &rerun::Points2D::descriptor_colors());
    assert_eq!(colours["/box/disks"].0, vec![N; 6], "a colour per disk");
    // rings: none can be marked before the first frame, then (50 t_E apart) every disk collided
    let rings = rows(&chunks, &rerun::Ellipses2D::descriptor_half_sizes());
    let ring_counts = &rings["/box/collided"].0;
    assert_eq!(ring_counts.len(), 6);
    assert_eq!(ring_counts[0], 0);
    assert!(ring_counts[1..].iter().all(|&k| k == N), "{ring_counts:?}");
    let arrows = rows(&chunks, &rerun::Arrows2D::descriptor_vectors());
    assert_eq!(arrows["/box/velocities"].0, vec![N; 6]);
    let scalars = rows(&chunks, &rerun::Scalars::descriptor_scalars());
    for plot in ["/plots/order/psi6", "/plots/order/six_fold_fraction"] {
        assert_eq!(scalars[plot].0.len(), 6, "{plot}: one value per frame");
    }
    // the fixture has a measurement every t_E over ~300 t_E; Z from the second on (null at the
    // start), the rate from the second on (it needs the previous one)
    let z = scalars["/plots/z"].0.len();
    let rate = scalars["/plots/collision_rate"].0.len();
    assert!((290..=310).contains(&z) && rate == z, "{z} {rate}");
    let texts = rows(&chunks, &rerun::TextDocument::descriptor_text());
    assert_eq!(
        texts.keys().collect::<Vec<_>>(),
        ["/description", "/legend"]
    );
    let outline = rows(&chunks, &rerun::LineStrips2D::descriptor_strips());
    assert_eq!(outline["/box/outline"].0, vec![1]);

    let Some(rerun_cli) = rerun_cli() else {
        return;
    };
    let verify = Command::new(rerun_cli)
        .args(["rrd", "verify", rrd_arg])
        .output()
        .unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify: {}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let print = Command::new(rerun_cli)
        .args(["rrd", "print", rrd_arg])
        .output()
        .unwrap();
    assert!(print.status.success());
    let text = String::from_utf8_lossy(&print.stdout);
    for path in [
        "/box/disks",
        "/box/collided",
        "/box/velocities",
        "/box/outline",
        "/plots/order/psi6",
        "/plots/order/six_fold_fraction",
        "/plots/z",
        "/plots/collision_rate",
        "/legend",
        "/description",
    ] {
        assert!(
            text.contains(&format!(" - {path} - ")),
            "rerun rrd print lacks {path}"
        );
    }
}

#[test]
fn two_views_of_one_recording_hold_the_same_data() {
    let dir = scratch("view-deterministic");
    let (a, b) = (dir.join("a.rrd"), dir.join("b.rrd"));
    for p in [&a, &b] {
        ok(&[
            "view",
            FIXTURE,
            "--save",
            p.to_str().unwrap(),
            "--every",
            "20",
        ]);
    }
    // the same chunks (row ids zeroed), in any order: Rerun's batcher flushes its entities in
    // hash-map order
    let (ca, mut cb) = (recording_chunks(&a), recording_chunks(&b));
    assert!(ca.len() > 10);
    assert_eq!(ca.len(), cb.len());
    for x in &ca {
        let k = cb.iter().position(|y| x == y);
        assert!(
            k.is_some(),
            "a chunk of {} is not in the second view",
            x.entity_path()
        );
        cb.swap_remove(k.unwrap());
    }
    // the bytes differ: row and chunk ids come from the clock, the blueprint has random ids
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    if let Some(rerun_cli) = rerun_cli() {
        let compare = Command::new(rerun_cli)
            .args([
                "rrd",
                "compare",
                "--unordered",
                a.to_str().unwrap(),
                b.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            compare.status.success(),
            "rerun rrd compare: {}{}",
            String::from_utf8_lossy(&compare.stdout),
            String::from_utf8_lossy(&compare.stderr)
        );
    }
}

#[test]
fn save_refuses_existing_files_and_inputs_and_needs_a_sink() {
    let dir = scratch("view-refuse");
    let rrd = dir.join("v.rrd");
    std::fs::write(&rrd, b"keep").unwrap();
    let rrd_arg = rrd.to_str().unwrap();
    assert_one_line_error(&["view", FIXTURE, "--save", rrd_arg], "--force");
    assert_eq!(std::fs::read(&rrd).unwrap(), b"keep");
    ok(&[
        "view", FIXTURE, "--save", rrd_arg, "--force", "--every", "100",
    ]);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 1000);
    // never the recording itself, even with --force
    assert_one_line_error(
        &["view", FIXTURE, "--save", FIXTURE, "--force"],
        "refusing to write over an input",
    );
    assert_one_line_error(&["view", FIXTURE], "--save");
    assert_one_line_error(
        &[
            "view", FIXTURE, "--save", rrd_arg, "--force", "--from", "1e6",
        ],
        "past the recording's end",
    );
    assert_one_line_error(
        &[
            "view", FIXTURE, "--save", rrd_arg, "--force", "--every", "1e-9",
        ],
        "choose a larger --every",
    );
}

/// A free TCP port on localhost (bound and released: nothing else on this machine is expected to
/// take it in the moment between).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn simulate_streams_the_same_entities_to_a_headless_rerun() {
    let Some(rerun_cli) = rerun_cli() else {
        return;
    };
    let dir = scratch("view-live");
    let rrd = dir.join("live.rrd");
    let port = free_port();
    // `rerun --save` listens for SDKs over gRPC and writes what arrives to the file: no window
    // in its own process group: `rerun` from pip is a Python wrapper around the real binary, and
    // both are stopped at the end by the group's id
    let mut server = Command::new(rerun_cli)
        .args(["--port", &port.to_string(), "--save", rrd.to_str().unwrap()])
        .process_group(0)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // wait until it listens
    let listening = (0..200).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(100));
        std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
    });
    assert!(listening, "rerun --save never listened on {port}");
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let out = helfand(&[
        "simulate",
        "--n",
        "64",
        "--nu",
        "0.3",
        "--seed",
        "3",
        "--equilibrate",
        "10",
        "--collisions-per-disk",
        "50",
        "--view-connect",
        &url,
        "--view-every",
        "5",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the simulation flushed before it exited; the server writes as data arrives: wait until
    // the file stops growing, then stop the server
    let mut size = 0;
    for _ in 0..50 {
        std::thread::sleep(std::time::Duration::from_millis(300));
        let now = std::fs::metadata(&rrd).map_or(0, |m| m.len());
        if now > 0 && now == size {
            break;
        }
        size = now;
    }
    // SIGINT (Ctrl-C) makes `rerun --save` finish the file (its footer); SIGKILL if it does not
    // stop within 10 s. SAFETY: kill(2) on the process group of the child this test started
    let group = -(server.id() as i32);
    unsafe {
        libc::kill(group, libc::SIGINT);
    }
    let stopped = (0..100).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(100));
        server.try_wait().is_ok_and(|s| s.is_some())
    });
    if !stopped {
        unsafe {
            libc::kill(group, libc::SIGKILL);
        }
        let _ = server.wait();
    }
    let chunks = recording_chunks(&rrd);
    let disks = rows(&chunks, &rerun::Points2D::descriptor_positions());
    let counts = &disks["/box/disks"].0;
    // 60 collisions per disk ≈ 60 t_E in all, a frame every 5 t_E from the start: about 12
    assert!(
        (8..=16).contains(&counts.len()) && counts.iter().all(|&k| k == N),
        "{counts:?}"
    );
    let scalars = rows(&chunks, &rerun::Scalars::descriptor_scalars());
    for plot in [
        "/plots/order/psi6",
        "/plots/order/six_fold_fraction",
        "/plots/z",
        "/plots/collision_rate",
    ] {
        assert!(scalars.contains_key(plot), "{plot} missing: {scalars:?}");
    }
    // `rerun --save` writes the stream as it arrives and no footer (which `helfand view --save`
    // files have): verify the data without it
    let verify = Command::new(rerun_cli)
        .args([
            "rrd",
            "verify",
            "--check-footers",
            "false",
            rrd.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify (stopped by SIGINT: {stopped}): {}",
        String::from_utf8_lossy(&verify.stderr)
    );
}
