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

/// The disks' colours of each frame of `/box/disks` as RGB, in sim_time order.
fn disk_colours(chunks: &[Chunk]) -> Vec<(i64, Vec<[u8; 3]>)> {
    let component = rerun::Points2D::descriptor_colors().component;
    let mut frames = Vec::new();
    for c in chunks {
        if c.entity_path().to_string() != "/box/disks" {
            continue;
        }
        let times = c
            .timelines()
            .get(&rerun::TimelineName::from_static_str("sim_time"))
            .unwrap()
            .times_raw()
            .to_vec();
        // Rerun's Color is 0xRRGGBBAA
        for (t, row) in times.into_iter().zip(c.iter_slices::<u32>(component)) {
            let rgb = row
                .iter()
                .map(|&c| [(c >> 24) as u8, (c >> 16) as u8, (c >> 8) as u8])
                .collect();
            frames.push((t, rgb));
        }
    }
    frames.sort_by_key(|f| f.0);
    frames
}

/// The legend's markdown.
fn legend_text(chunks: &[Chunk]) -> String {
    let component = rerun::TextDocument::descriptor_text().component;
    chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == "/legend")
        .flat_map(|c| {
            c.iter_slices::<String>(component)
                .flatten()
                .collect::<Vec<_>>()
        })
        .map(|s| s.to_string())
        .collect()
}

#[test]
fn view_colours_disks_by_psi6_or_local_packing_as_chosen() {
    use helfand_analysis::ordering::{local_packing, packing_colour, voronoi_areas};
    use helfand_analysis::{orientational_order, psi6_colour};
    let dir = scratch("view-colour");
    let start = helfand_record::Recording::open(Path::new(FIXTURE))
        .unwrap()
        .measurement_stream()
        .unwrap()
        .snapshot()
        .clone();
    let (positions, box_size) = (&start.positions, start.box_size);
    // the first frame is the measurement start: its colours follow from the recorded snapshot
    let expected_psi6: Vec<[u8; 3]> = orientational_order(positions, box_size)
        .unwrap()
        .psi6
        .iter()
        .map(|&z| psi6_colour(z))
        .collect();
    let packing = local_packing(&voronoi_areas(positions, box_size).unwrap());
    let expected_density: Vec<[u8; 3]> = packing.iter().map(|&p| packing_colour(p)).collect();
    assert_ne!(expected_psi6, expected_density);
    for (colour, expected, legend) in [
        (None, &expected_psi6, "Colours: ψ₆ (`--colour psi6`)"),
        (
            Some("psi6"),
            &expected_psi6,
            "Colours: ψ₆ (`--colour psi6`)",
        ),
        (
            Some("density"),
            &expected_density,
            "Colours: local packing fraction (`--colour density`)",
        ),
    ] {
        let rrd = dir.join(format!("{}.rrd", colour.unwrap_or("default")));
        let mut args = vec!["view", FIXTURE, "--save", rrd.to_str().unwrap()];
        args.extend(["--every", "100", "--to", "200"]);
        if let Some(c) = colour {
            args.extend(["--colour", c]);
        }
        ok(&args);
        let chunks = recording_chunks(&rrd);
        let frames = disk_colours(&chunks);
        assert_eq!(frames.len(), 3, "{colour:?}");
        assert_eq!(&frames[0].1, expected, "{colour:?}: first frame's colours");
        // later frames moved on: different colours, still on the chosen map
        assert!(frames[1..].iter().all(|f| &f.1 != expected), "{colour:?}");
        if colour == Some("density") {
            // every disk full brightness (one channel 255), which ψ₆'s colours are not
            assert!(frames.iter().all(|f| f.1.iter().all(|c| c.contains(&255))));
        }
        let text = legend_text(&chunks);
        assert!(text.contains(legend), "{colour:?}: legend lacks {legend:?}");
        if let Some(rerun_cli) = rerun_cli() {
            let verify = Command::new(rerun_cli)
                .args(["rrd", "verify", rrd.to_str().unwrap()])
                .output()
                .unwrap();
            assert!(verify.status.success(), "{colour:?}: rerun rrd verify");
        }
    }
    assert_one_line_error(
        &["view", FIXTURE, "--save", "x.rrd", "--colour", "speed"],
        "invalid value 'speed'",
    );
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

/// Half crystal, half gas: the left half of the box a perfect triangular crystal (spacing 1.05,
/// bonds along x, so ψ₆ = 1 with arg 0 inside it: pure red), the right half a gas of disks placed
/// at random without overlap (packing ~0.25; dim, mixed colours). Returns positions and box.
fn half_crystal_half_gas(seed: u64) -> (Vec<[f64; 2]>, [f64; 2]) {
    let (a, nx, ny) = (1.05, 16usize, 36usize);
    let h = a * 3f64.sqrt() / 2.0;
    let box_size = [2.0 * nx as f64 * a, ny as f64 * h];
    let mut p: Vec<[f64; 2]> = (0..nx * ny)
        .map(|k| {
            let (i, j) = (k % nx, k / nx);
            [(i as f64 + 0.5 * (j % 2) as f64) * a, j as f64 * h]
        })
        .collect();
    let crystal = p.len();
    // xorshift64*: seeded, printed on failure by the caller
    let mut state = seed.max(1);
    let mut uniform = || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    // gas centres in x ∈ [nx a + 0.6, 2 nx a − 1.1]: clear of the crystal on both sides (its
    // disks reach x = (nx − 0.5) a + 0.5 and, periodically, −0.5)
    let (x0, x1) = (nx as f64 * a + 0.6, 2.0 * nx as f64 * a - 1.1);
    let target = (0.25 * (x1 - x0) * box_size[1] / (std::f64::consts::PI / 4.0)) as usize;
    let mut tries = 0;
    while p.len() < crystal + target && tries < 1_000_000 {
        tries += 1;
        let q = [x0 + (x1 - x0) * uniform(), box_size[1] * uniform()];
        let clear = p[crystal..].iter().all(|o| {
            let dx = q[0] - o[0];
            let dy = (q[1] - o[1] + 0.5 * box_size[1]).rem_euclid(box_size[1]) - 0.5 * box_size[1];
            dx * dx + dy * dy >= 1.0
        });
        if clear {
            p.push(q);
        }
    }
    assert_eq!(p.len(), crystal + target, "seed {seed}: gas not placed");
    (p, box_size)
}

/// Hue in degrees of an RGB pixel (0 red, 120 green, 240 blue).
fn hue_degrees([r, g, b]: [u8; 3]) -> f64 {
    let (r, g, b) = (r as f64, g as f64, b as f64);
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    if max == min {
        return 0.0;
    }
    let h = if max == r {
        (g - b) / (max - min)
    } else if max == g {
        2.0 + (b - r) / (max - min)
    } else {
        4.0 + (r - g) / (max - min)
    };
    (h * 60.0).rem_euclid(360.0)
}

/// Chromium's DevTools protocol over `--remote-debugging-pipe`: Chromium reads commands on its
/// fd 3 and writes replies and events on its fd 4, each one JSON message ended by a NUL byte. A
/// pipe, not a port: nothing else on the machine can talk to this browser, and no crate is needed.
struct DevTools {
    child: std::process::Child,
    commands: std::fs::File,
    replies: std::io::BufReader<std::fs::File>,
    next_id: u64,
}

impl DevTools {
    /// Headless Chromium (software GL through SwiftShader) on `url`, killed by `timeout` after
    /// `limit_s` seconds whatever happens (a hung browser closes the pipe, so no read blocks on).
    fn launch(url: &str, profile: &Path, limit_s: u32) -> DevTools {
        use std::os::fd::FromRawFd;
        let pipe = || {
            let mut fds = [0; 2];
            // SAFETY: pipe2 writes two fresh descriptors into `fds`
            assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0);
            fds
        };
        let (to_chromium, from_chromium) = (pipe(), pipe());
        let (their_in, their_out) = (to_chromium[0], from_chromium[1]);
        let mut command = Command::new("timeout");
        command
            .arg(limit_s.to_string())
            .arg("chromium")
            .args([
                "--headless=new",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--window-size=1600,1000",
                "--remote-debugging-pipe",
                // nothing but the loopback server: no update checks or other background traffic
                "--disable-background-networking",
                "--disable-component-update",
                "--no-first-run",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(url)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        // SAFETY: only async-signal-safe calls (fcntl, dup2) between fork and exec. The pipe ends
        // are first copied above 10 so that neither can be 3 or 4 already; dup2 onto 3 and 4
        // clears close-on-exec there, every other copy closes at exec.
        unsafe {
            command.pre_exec(move || {
                let a = libc::fcntl(their_in, libc::F_DUPFD_CLOEXEC, 10);
                let b = libc::fcntl(their_out, libc::F_DUPFD_CLOEXEC, 10);
                if a < 0 || b < 0 || libc::dup2(a, 3) < 0 || libc::dup2(b, 4) < 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = command.spawn().expect("chromium starts");
        // SAFETY: each descriptor is ours, open, and owned by exactly one File from here on
        let (commands, replies) = unsafe {
            drop(std::fs::File::from_raw_fd(their_in));
            drop(std::fs::File::from_raw_fd(their_out));
            (
                std::fs::File::from_raw_fd(to_chromium[1]),
                std::fs::File::from_raw_fd(from_chromium[0]),
            )
        };
        DevTools {
            child,
            commands,
            replies: std::io::BufReader::new(replies),
            next_id: 0,
        }
    }

    /// Sends one command and returns its `result`, skipping the events in between.
    fn call(
        &mut self,
        method: &str,
        params: serde_json::Value,
        session: Option<&str>,
    ) -> serde_json::Value {
        use std::io::{BufRead, Write};
        self.next_id += 1;
        let mut message =
            serde_json::json!({"id": self.next_id, "method": method, "params": params});
        if let Some(s) = session {
            message["sessionId"] = s.into();
        }
        let mut bytes = serde_json::to_vec(&message).unwrap();
        bytes.push(0);
        self.commands
            .write_all(&bytes)
            .unwrap_or_else(|e| panic!("chromium closed its command pipe before {method}: {e}"));
        loop {
            let mut reply = Vec::new();
            let read = self.replies.read_until(0, &mut reply).unwrap();
            assert!(
                read > 0,
                "chromium exited (or timed out) before answering {method}"
            );
            reply.pop();
            let reply: serde_json::Value = serde_json::from_slice(&reply).unwrap();
            if reply["id"] == self.next_id {
                assert!(reply["error"].is_null(), "{method}: {}", reply["error"]);
                return reply["result"].clone();
            }
        }
    }
}

impl Drop for DevTools {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Standard base64 (the DevTools protocol's encoding of binary data) to bytes.
fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    digits
        .chunks(4)
        .flat_map(|q| {
            let v = q
                .iter()
                .enumerate()
                .fold(0u32, |acc, (i, &d)| acc | (u32::from(d) << (18 - 6 * i)));
            let bytes = v.to_be_bytes();
            bytes[1..q.len()].to_vec()
        })
        .collect()
}

/// Opens `url` in headless Chromium and captures the page every 2 s (real time: the viewer's
/// wasm compiles off the main thread, which Chromium's `--virtual-time-budget` does not wait
/// for, so a one-shot `--screenshot` catches only "Loading Application Bundle…") until two
/// captures in a row are identical and show strongly coloured pixels (the loading screen is grey
/// on black), at most 240 s. Writes the last capture (1600 × 1000 px) to `png`; returns the
/// number of captures and the seconds taken.
fn capture_when_drawn(url: &str, profile: &Path, png: &Path) -> (usize, f64) {
    let start = std::time::Instant::now();
    let mut browser = DevTools::launch(url, profile, 300);
    let targets = browser.call("Target.getTargets", serde_json::json!({}), None);
    let page = targets["targetInfos"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["type"] == "page")
        .expect("chromium opened a page")["targetId"]
        .clone();
    let attached = browser.call(
        "Target.attachToTarget",
        serde_json::json!({"targetId": page, "flatten": true}),
        None,
    );
    let session = attached["sessionId"].as_str().unwrap().to_string();
    browser.call(
        "Emulation.setDeviceMetricsOverride",
        serde_json::json!({"width": 1600, "height": 1000, "deviceScaleFactor": 1, "mobile": false}),
        Some(&session),
    );
    let (mut last, mut polls) = (Vec::new(), 0);
    while start.elapsed().as_secs() < 240 {
        std::thread::sleep(std::time::Duration::from_secs(2));
        let shot = browser.call(
            "Page.captureScreenshot",
            serde_json::json!({"format": "png"}),
            Some(&session),
        );
        let bytes = base64_decode(shot["data"].as_str().unwrap());
        polls += 1;
        let (drawn, stable) = (has_strong_colour(&bytes), bytes == last);
        last = bytes;
        if drawn && stable {
            break;
        }
    }
    std::fs::write(png, &last).unwrap();
    (polls, start.elapsed().as_secs_f64())
}

/// RGB pixels of a PNG: (width, height, row-major RGB bytes).
fn decode_rgb(bytes: &[u8]) -> (usize, usize, Vec<u8>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    let rgb = buf[..info.buffer_size()]
        .chunks(channels)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width as usize, info.height as usize, rgb)
}

/// A strongly coloured pixel: max − min channel > 60 (the viewer's UI is grey).
fn strong([r, g, b]: [u8; 3]) -> bool {
    r.max(g).max(b) - r.min(g).min(b) > 60
}

/// Whether 0.1 % of a capture's pixels are strongly coloured (none are on the loading screen).
fn has_strong_colour(png_bytes: &[u8]) -> bool {
    let (w, h, rgb) = decode_rgb(png_bytes);
    let n = rgb.chunks(3).filter(|p| strong([p[0], p[1], p[2]])).count();
    n * 1000 > w * h
}

/// The web viewer seen in headless Chromium (the recipe of engineering-notes "Rerun", loopback
/// only): a half-crystal half-gas view written through `Scene`, served by `rerun --serve-web`,
/// captured at 1600×1000 px once drawn ([`capture_when_drawn`]). The 2D view must be drawn
/// (strongly coloured pixels, where the loading screen has none), the crystal half red (ψ₆'s
/// colour for arg 0, |ψ₆| = 1) and the gas half not. Slow (30–90 s) and needs `chromium` and `rerun` on PATH: `#[ignore]`d, run by name:
/// `cargo test --release --features viz -p helfand --test view_cli viewer_screenshot_shows_disks
/// -- --ignored --nocapture`. The PNG stays in the test's scratch folder (its path is printed).
#[test]
#[ignore]
fn viewer_screenshot_shows_disks() {
    use helfand_viz::{open_stream, Scene, SceneOptions, Sink};
    let Some(rerun_cli) = rerun_cli() else {
        return;
    };
    let has_chromium = Command::new("chromium")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_chromium {
        eprintln!("SKIPPED: `chromium` is not on PATH (apt-get install -y chromium)");
        return;
    }
    let seed = 21;
    let dir = scratch("view-screenshot");
    let rrd = dir.join("half.rrd");
    let (positions, box_size) = half_crystal_half_gas(seed);
    let rec = open_stream(&Sink::Save(rrd.clone()), Some("helfand-screenshot")).unwrap();
    let mut scene = Scene::new(rec, positions.len(), box_size, SceneOptions::default()).unwrap();
    scene
        .log_description("# Screenshot test\n\nLeft half crystal, right half gas.\n")
        .unwrap();
    let velocities = vec![[0.0, 0.0]; positions.len()];
    scene
        .log_frame(0.0, 0, box_size, &positions, &velocities)
        .unwrap();
    scene.finish().unwrap();

    let (grpc_port, web_port) = (free_port(), free_port());
    let mut server = Command::new(rerun_cli)
        .args(["--serve-web", "--bind", "127.0.0.1", "--port"])
        .arg(grpc_port.to_string())
        .arg("--web-viewer-port")
        .arg(web_port.to_string())
        .args(["-j", "1"])
        .arg(&rrd)
        .process_group(0)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let group = -(server.id() as i32);
    let listening = (0..300).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(100));
        std::net::TcpStream::connect(("127.0.0.1", web_port)).is_ok()
            && std::net::TcpStream::connect(("127.0.0.1", grpc_port)).is_ok()
    });
    let png = dir.join("viewer.png");
    let profile = dir.join("chromium-profile");
    let url = format!(
        "http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
    );
    let shot = listening.then(|| capture_when_drawn(&url, &profile, &png));
    // SAFETY: kill(2) on the process group of the server this test started
    unsafe {
        libc::kill(group, libc::SIGINT);
    }
    let stopped = (0..50).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(100));
        server.try_wait().is_ok_and(|s| s.is_some())
    });
    if !stopped {
        unsafe {
            libc::kill(group, libc::SIGKILL);
        }
        let _ = server.wait();
    }
    assert!(listening, "rerun --serve-web never listened");
    let (polls, seconds) = shot.unwrap();
    eprintln!(
        "screenshot: {} (after {polls} captures, {seconds:.0} s)",
        png.display()
    );

    let (w, h, rgb) = decode_rgb(&std::fs::read(&png).unwrap());
    let pixel = |x: usize, y: usize| {
        let k = (y * w + x) * 3;
        [rgb[k], rgb[k + 1], rgb[k + 2]]
    };
    // the default blueprint puts the 2D view at about 13–58 % of the width, 5–78 % of the
    // height (engineering-notes): the disks are the strongly coloured pixels there (the UI is
    // grey); their bounding box is the drawn box, its halves the crystal and the gas
    let (rx, ry) = (w * 13 / 100..w * 58 / 100, h * 5 / 100..h * 78 / 100);
    let coloured: Vec<(usize, usize)> = ry
        .clone()
        .flat_map(|y| rx.clone().map(move |x| (x, y)))
        .filter(|&(x, y)| strong(pixel(x, y)))
        .collect();
    let region = rx.len() * ry.len();
    let fraction = coloured.len() as f64 / region as f64;
    eprintln!("strongly coloured: {:.3} of the 2D view region", fraction);
    assert!(
        fraction > 0.2,
        "the 2D view is not drawn ({fraction:.3} coloured)"
    );
    let x_min = coloured.iter().map(|p| p.0).min().unwrap();
    let x_max = coloured.iter().map(|p| p.0).max().unwrap();
    let (y_min, y_max) = (
        coloured.iter().map(|p| p.1).min().unwrap(),
        coloured.iter().map(|p| p.1).max().unwrap(),
    );
    let mid = (x_min + x_max) / 2;
    let red = |c: [u8; 3]| {
        let hue = hue_degrees(c);
        strong(c) && c[0] > 150 && !(30.0..=330.0).contains(&hue)
    };
    // the inner parts of each half (a 10 % margin off the drawn box's edges and the middle)
    let margin = (x_max - x_min) / 20;
    let count = |xs: std::ops::Range<usize>| {
        let (mut n, mut r, mut s) = (0usize, 0usize, 0usize);
        for y in y_min + margin..y_max - margin {
            for x in xs.clone() {
                let c = pixel(x, y);
                n += 1;
                r += usize::from(red(c));
                s += usize::from(strong(c));
            }
        }
        (r as f64 / n as f64, s as f64 / n as f64)
    };
    let (crystal_red, crystal_strong) = count(x_min + margin..mid - margin);
    let (gas_red, gas_strong) = count(mid + margin..x_max - margin);
    eprintln!(
        "box drawn at x {x_min}..{x_max}, y {y_min}..{y_max} px; crystal half: red {crystal_red:.3}, \
         coloured {crystal_strong:.3}; gas half: red {gas_red:.3}, coloured {gas_strong:.3}"
    );
    assert!(
        crystal_red > 0.5 && crystal_red > 0.9 * crystal_strong,
        "seed {seed}: the crystal half is not red ({crystal_red:.3} red, {crystal_strong:.3} coloured)"
    );
    assert!(
        gas_red < 0.5 * crystal_red,
        "seed {seed}: the gas half is as red as the crystal ({gas_red:.3} against {crystal_red:.3})"
    );
}

/// `eos view` on a folder holding one configuration (the half crystal, half gas, as `eos run`
/// writes configurations): one frame of N disks, the crystal red and the gas not (ψ₆), the
/// legend of the colouring chosen; an existing --save refused, a missing state or a broken file
/// a one-line error.
#[test]
fn eos_view_writes_one_frame_of_a_state_coloured_as_chosen() {
    let seed = 21;
    let dir = scratch("eos-view");
    let (positions, box_size) = half_crystal_half_gas(seed);
    let n = positions.len();
    let crystal = 16 * 36;
    std::fs::create_dir_all(dir.join("configurations")).unwrap();
    let configuration = serde_json::json!({
        "n": n, "nu": 0.7, "box_size": box_size, "positions": positions,
    });
    std::fs::write(
        dir.join("configurations/nu0.7000.json"),
        configuration.to_string(),
    )
    .unwrap();
    let d = dir.to_str().unwrap();
    let rrd = dir.join("s.rrd");
    let r = rrd.to_str().unwrap();
    let printed = ok(&["eos", "view", d, "--nu", "0.7", "--save", r]);
    assert!(printed.contains(&format!("{n} disks")), "{printed}");
    let chunks = recording_chunks(&rrd);
    let disks = rows(&chunks, &rerun::Points2D::descriptor_positions());
    assert_eq!(disks["/box/disks"].0, vec![n], "one frame of N disks");
    let frames = disk_colours(&chunks);
    assert_eq!(frames.len(), 1);
    let red = |c: &[u8; 3]| c[0] > 200 && c[1] < 60 && c[2] < 60;
    let fraction = |cs: &[[u8; 3]]| cs.iter().filter(|c| red(c)).count() as f64 / cs.len() as f64;
    let (crystal_red, gas_red) = (
        fraction(&frames[0].1[..crystal]),
        fraction(&frames[0].1[crystal..]),
    );
    // the crystal's two edge columns (fewer than six neighbours) are not pure red: 14 of 16
    assert!(
        crystal_red > 0.8 && gas_red < 0.1,
        "seed {seed}: crystal red {crystal_red:.3}, gas red {gas_red:.3}"
    );
    assert!(legend_text(&chunks).contains("ψ₆"));

    assert_one_line_error(
        &["eos", "view", d, "--nu", "0.7", "--save", r],
        "already exists",
    );
    ok(&[
        "eos", "view", d, "--nu", "0.7", "--save", r, "--colour", "density", "--force",
    ]);
    assert!(legend_text(&recording_chunks(&rrd)).contains("local packing"));
    assert_one_line_error(
        &["eos", "view", d, "--nu", "0.71", "--save", r, "--force"],
        "nu0.7100.json",
    );
    std::fs::write(dir.join("configurations/nu0.7200.json"), "{\"n\": 3}").unwrap();
    assert_one_line_error(
        &["eos", "view", d, "--nu", "0.72", "--save", r, "--force"],
        "not an eos configuration",
    );
}
