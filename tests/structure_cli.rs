//! End-to-end: `helfand structure` on the committed fixture recording.

mod common;

use common::{assert_one_line_error, helfand, json, scratch};

const FIXTURE: &str = "recordings/fixtures/n64-nu0.5-seed7.mcap";

#[test]
fn frames_at_the_documented_times_with_their_keys_and_the_csv() {
    let dir = scratch("structure");
    let csv = dir.join("g.csv");
    let csv_arg = csv.to_str().unwrap();
    let v = json(&[
        "structure",
        FIXTURE,
        "--every",
        "50",
        "--from",
        "5",
        "--to",
        "160",
        "--json",
        "--csv",
        csv_arg,
    ]);
    assert_eq!(v["n"], 64);
    assert!((v["nu"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    let t_e = v["mean_free_time"].as_f64().unwrap();
    let start = v["start_time"].as_f64().unwrap();
    let frames = v["frames"].as_array().unwrap();
    // from 5 t_E every 50 t_E up to 160 t_E: 5, 55, 105, 155
    let times_te: Vec<f64> = frames
        .iter()
        .map(|f| f["time_te"].as_f64().unwrap())
        .collect();
    assert_eq!(times_te.len(), 4, "{times_te:?}");
    for (f, want) in frames.iter().zip([5.0, 55.0, 105.0, 155.0]) {
        assert!((f["time_te"].as_f64().unwrap() - want).abs() < 1e-9);
        let t = f["time"].as_f64().unwrap();
        assert!((t - (start + want * t_e)).abs() < 1e-9 * t);
        let psi6 = f["psi6"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&psi6));
        let six = f["six_fold_fraction"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&six));
        // Euler's formula on the torus: the mean Voronoi coordination is exactly 6
        assert!((f["mean_coordination"].as_f64().unwrap() - 6.0).abs() < 1e-12);
        let hist: u64 = f["psi6_abs_histogram"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(hist, 64);
        // hard disks: the first peak sits at contact or just above, well above 1
        let r = f["g_peak_r"].as_f64().unwrap();
        assert!((1.0..1.5).contains(&r), "peak at {r}");
        assert!(f["g_peak"].as_f64().unwrap() > 1.5);
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,time,r,g,g6,pairs"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // bins of 0.02 σ out to L/2 = 5.013 σ: 250 per frame
    assert_eq!(rows.len(), 4 * 250);
    for frame in 0..4 {
        let rows: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == frame as f64).collect();
        assert_eq!(rows.len(), 250);
        // every pair closer than L/2 is counted once; none inside contact
        let pairs: f64 = rows.iter().map(|r| r[5]).sum();
        assert!(pairs > 0.0 && pairs <= 64.0 * 63.0 / 2.0);
        assert!(rows.iter().filter(|r| r[2] < 0.99).all(|r| r[5] == 0.0));
        assert!(rows.iter().all(|r| r[4].abs() <= 1.0 + 1e-12));
    }

    // the CSV is not overwritten without --force, and the input never is
    assert_one_line_error(
        &["structure", FIXTURE, "--csv", csv_arg],
        "already exists; pass --force",
    );
    let input_before = std::fs::read(FIXTURE).unwrap();
    assert_one_line_error(
        &["structure", FIXTURE, "--csv", FIXTURE, "--force"],
        "refusing to write over an input",
    );
    assert_eq!(std::fs::read(FIXTURE).unwrap(), input_before);
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), text);
    // with --force the CSV is replaced (by the same content: the analysis is deterministic)
    let out = helfand(&[
        "structure",
        FIXTURE,
        "--every",
        "50",
        "--from",
        "5",
        "--to",
        "160",
        "--csv",
        csv_arg,
        "--force",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), text);
}

#[test]
fn default_frames_every_ten_mean_free_times_and_the_table() {
    let v = json(&["structure", FIXTURE, "--json"]);
    let frames = v["frames"].as_array().unwrap();
    let t_e = v["mean_free_time"].as_f64().unwrap();
    let span_te = (v["end_time"].as_f64().unwrap() - v["start_time"].as_f64().unwrap()) / t_e;
    assert_eq!(frames.len(), (span_te / 10.0).floor() as usize + 1);
    assert_eq!(frames[0]["time_te"], 0.0);
    assert_eq!(frames[1]["time_te"], 10.0);

    let out = helfand(&["structure", FIXTURE, "--every-abs", "20"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Psi6") && text.contains("g_peak"), "{text}");
    // 44.45 − 1.34 of recorded measurement time: frames at 0 and 20 and 40 after the start
    assert_eq!(text.lines().count(), 2 + 3, "{text}");
}

#[test]
fn bad_times_and_files_are_one_line_errors() {
    assert_one_line_error(
        &["structure", FIXTURE, "--from", "1000"],
        "past the recording's end",
    );
    assert_one_line_error(
        &["structure", FIXTURE, "--from", "20", "--to", "10"],
        "before --from",
    );
    assert_one_line_error(&["structure", FIXTURE, "--every", "0"], "--every");
    // a tiny step would loop (and fill the memory) for ever: refused before any replay
    assert_one_line_error(
        &["structure", FIXTURE, "--every-abs", "1e-300"],
        "more than 100000 frames",
    );
    assert_one_line_error(
        &[
            "structure",
            FIXTURE,
            "--from",
            "100",
            "--to",
            "100",
            "--every-abs",
            "1e-300",
        ],
        "more than 100000 frames",
    );
    assert_one_line_error(
        &["structure", FIXTURE, "--every", "1", "--every-abs", "1"],
        "cannot be used",
    );
    assert_one_line_error(&["structure", "no-such-file.mcap"], "no-such-file.mcap");
}

/// Width and height from a PNG's signature and IHDR chunk (the first chunk, by the standard).
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG signature");
    assert_eq!(&bytes[8..12], &13u32.to_be_bytes(), "IHDR length");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    // bit depth 8, colour type 2 (RGB)
    assert_eq!((bytes[24], bytes[25]), (8, 2));
    (be(16), be(20))
}

#[test]
fn png_of_a_configuration_has_the_documented_size_is_deterministic_and_never_overwrites() {
    let dir = scratch("structure-png");
    let png = dir.join("c.png");
    let png_arg = png.to_str().unwrap();
    let out = helfand(&["structure", FIXTURE, "--png", png_arg, "--at", "20"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // with no --every/--from/--to the table holds the picture's frame only, at 20 t_E
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 2 + 1, "{text}");
    assert!(text.lines().nth(2).unwrap().contains(" 20.000 "), "{text}");
    let first = std::fs::read(&png).unwrap();
    // 800 px wide by default; the square box spans 800 − 2·10 px, then 10 px and the 100 px
    // legend band below it
    assert_eq!(png_size(&first), (800, 10 + 780 + 10 + 100));
    // the picture is not empty: ψ₆ colours fill a good part of the box (64 disks at ν = 0.5
    // cover half the box), so the file is well above a blank image's size
    assert!(first.len() > 10_000, "{} bytes", first.len());

    // refused over an existing file without --force, which leaves the file as it was
    assert_one_line_error(
        &["structure", FIXTURE, "--png", png_arg, "--at", "20"],
        "already exists; pass --force",
    );
    assert_eq!(std::fs::read(&png).unwrap(), first);
    // deterministic: a second run (with --force) writes the same bytes
    let out = helfand(&[
        "structure",
        FIXTURE,
        "--png",
        png_arg,
        "--at",
        "20",
        "--force",
    ]);
    assert!(out.status.success());
    assert_eq!(std::fs::read(&png).unwrap(), first);
    // the same time given absolutely is the same picture
    let v = json(&["structure", FIXTURE, "--json", "--every", "1000"]);
    let t_e = v["mean_free_time"].as_f64().unwrap();
    let other = dir.join("abs.png");
    let out = helfand(&[
        "structure",
        FIXTURE,
        "--png",
        other.to_str().unwrap(),
        "--at-abs",
        &format!("{}", 20.0 * t_e),
        "--png-size",
        "600",
    ]);
    assert!(out.status.success());
    assert_eq!(
        png_size(&std::fs::read(&other).unwrap()),
        (600, 10 + 580 + 10 + 100)
    );
    // another time is another configuration, hence another picture
    let later = dir.join("later.png");
    let out = helfand(&[
        "structure",
        FIXTURE,
        "--png",
        later.to_str().unwrap(),
        "--at",
        "25",
    ]);
    assert!(out.status.success());
    assert_ne!(std::fs::read(&later).unwrap(), first);
    // never over the input, even with --force
    let input_before = std::fs::read(FIXTURE).unwrap();
    assert_one_line_error(
        &[
            "structure",
            FIXTURE,
            "--png",
            FIXTURE,
            "--at",
            "1",
            "--force",
        ],
        "refusing to write over an input",
    );
    assert_eq!(std::fs::read(FIXTURE).unwrap(), input_before);
}

#[test]
fn bad_png_options_are_one_line_errors() {
    let dir = scratch("structure-png-bad");
    let png = dir.join("x.png");
    let png_arg = png.to_str().unwrap();
    assert_one_line_error(&["structure", FIXTURE, "--png", png_arg], "--at");
    assert_one_line_error(
        &["structure", FIXTURE, "--png", png_arg, "--at", "1000"],
        "past the recording's end",
    );
    assert_one_line_error(
        &[
            "structure",
            FIXTURE,
            "--png",
            png_arg,
            "--at",
            "1",
            "--at-abs",
            "1",
        ],
        "cannot be used",
    );
    assert_one_line_error(&["structure", FIXTURE, "--at", "1"], "--png");
    assert_one_line_error(
        &[
            "structure",
            FIXTURE,
            "--png",
            png_arg,
            "--at",
            "1",
            "--png-size",
            "100",
        ],
        "--png-size",
    );
    // --force replaces an output, so it needs one
    assert_one_line_error(&["structure", FIXTURE, "--force"], "--csv");
    assert!(!png.exists());
}

#[test]
fn png_of_a_very_tall_box_is_refused_before_it_fills_the_memory() {
    // --cells 2:256 makes a box 111 times taller than wide: 8000 px across would be 885k px tall
    let dir = scratch("structure-tall");
    let rec = dir.join("tall.mcap");
    let out = helfand(&[
        "simulate",
        "--n",
        "512",
        "--nu",
        "0.5",
        "--lattice",
        "triangular",
        "--cells",
        "2:256",
        "--equilibrate",
        "1",
        "--collisions-per-disk",
        "1",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = dir.join("tall.png");
    let args = [
        "structure",
        rec.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--at",
        "0",
        "--png-size",
        "8000",
    ];
    assert_one_line_error(&args, "choose a smaller --png-size");
    assert!(!png.exists());
    // 500 px across stays within the limit and is drawn
    let out = helfand(&[&args[..7], &["500"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        png_size(&std::fs::read(&png).unwrap()).0,
        500,
        "the width asked for"
    );
}
