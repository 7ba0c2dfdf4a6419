//! `simulate --lattice triangular`: a crystal that fits its box, `--cells`, and the errors.

mod common;

use common::{assert_one_line_error, json, scratch};

#[test]
fn n_without_a_fitting_crystal_suggests_nearby_n_and_cells() {
    for needle in ["1008 or 1012", "--cells NX:NY", "--n"] {
        assert_one_line_error(
            &[
                "simulate",
                "--n",
                "1009",
                "--nu",
                "0.85",
                "--lattice",
                "triangular",
            ],
            needle,
        );
    }
    let cases: &[&[&str]] = &[
        &[
            "simulate",
            "--n",
            "1000",
            "--lattice",
            "triangular",
            "--cells",
            "10:99",
        ],
        &[
            "simulate",
            "--n",
            "1000",
            "--lattice",
            "triangular",
            "--cells",
            "200:5",
        ],
        &["simulate", "--n", "1000", "--cells", "25:40"],
        &["simulate", "--cells", "25x40"],
        &["simulate", "--cells", "0:4"],
    ];
    for args in cases {
        assert_one_line_error(args, "--cells");
    }
}

fn box_of(v: &serde_json::Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

#[test]
fn cells_set_the_box_and_are_recorded_only_when_given() {
    let dir = scratch("crystal-cells");
    let run = |extra: &[&str], file: &str| {
        let path = dir.join(file);
        let path = path.to_str().unwrap().to_string();
        let mut args = vec![
            "simulate",
            "--n",
            "1000",
            "--nu",
            "0.85",
            "--lattice",
            "triangular",
            "--equilibrate",
            "1",
            "--collisions-per-disk",
            "5",
            "--json",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--record", &path]);
        let report = json(&args);
        let info = json(&["info", "--json", &path]);
        (box_of(&report["box"]), info["description"].clone())
    };
    let a = (std::f64::consts::PI / (2.0 * 3f64.sqrt()) / 0.85).sqrt();
    let row = 3f64.sqrt() / 2.0;

    let ([lx, ly], description) = run(&[], "auto.mcap");
    assert!((lx / (25.0 * a) - 1.0).abs() < 1e-12, "25 columns: {lx}");
    assert!((ly / (40.0 * a * row) - 1.0).abs() < 1e-12, "40 rows: {ly}");
    assert!(description.get("cells").is_none(), "{description}");

    let ([lx, ly], description) = run(&["--cells", "100:10"], "explicit.mcap");
    assert!((lx / (100.0 * a) - 1.0).abs() < 1e-12, "{lx}");
    assert!((ly / (10.0 * a * row) - 1.0).abs() < 1e-12, "{ly}");
    assert_eq!(description["cells"], serde_json::json!([100, 10]));
    assert_eq!(box_of(&description["box_size"]), [lx, ly]);
    let _ = std::fs::remove_dir_all(&dir);
}
