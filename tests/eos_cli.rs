//! `helfand eos`: one folder holds both branches at one ν (the melted-and-compressed state and
//! the one started as the perfect crystal), `eos run` skips what is done for the start asked,
//! and `eos report` names each state's start and fits the loop to the melted states only.

mod common;

use common::{ok, scratch};

#[test]
fn one_folder_holds_both_branches_and_the_report_names_each_start() {
    let dir = scratch("eos-branches");
    let d = dir.to_str().unwrap();
    let short = [
        "--n",
        "400",
        "--melt-per-disk",
        "20",
        "--equilibrate-per-disk",
        "50",
        "--blocks",
        "4",
        "--block-per-disk",
        "50",
        "--seed",
        "3",
    ];
    let run = |extra: &[&str]| -> String {
        let mut args = vec!["eos", "run", d];
        args.extend_from_slice(&short);
        args.extend_from_slice(extra);
        let out = common::helfand(&args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{args:?}: {err}");
        err
    };
    assert!(run(&["--nu", "0.6,0.76"]).contains("melt start, 2 states to run"));
    let crystal = run(&["--nu", "0.76", "--start", "crystal"]);
    assert!(
        crystal.contains("crystal start, 1 states to run (0 already done)"),
        "{crystal}"
    );
    for file in ["nu0.6000.json", "nu0.7600.json", "crystal-nu0.7600.json"] {
        assert!(dir.join("states").join(file).exists(), "{file}");
        assert!(dir.join("configurations").join(file).exists(), "{file}");
    }
    // done states are skipped, per start
    assert!(
        run(&["--nu", "0.76", "--start", "crystal"]).contains("0 states to run (1 already done)")
    );

    let json: serde_json::Value =
        serde_json::from_str(&ok(&["eos", "report", d, "--json"])).unwrap();
    let starts: Vec<(f64, &str)> = json["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["nu"].as_f64().unwrap(), s["start"].as_str().unwrap()))
        .collect();
    assert_eq!(
        starts,
        vec![(0.6, "melt"), (0.76, "crystal"), (0.76, "melt")]
    );
    let crystal_state: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("states/crystal-nu0.7600.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(crystal_state["compression_steps"], 0);
    assert_eq!(crystal_state["melt_per_disk"], 0.0);
    let text = ok(&["eos", "report", d]);
    assert!(text.contains("start: crystal and melt"), "{text}");
    assert!(text.contains("0.7600 crystal"), "{text}");
    assert!(text.contains("(crystal start): Psi6"), "{text}");
    // --loop-range as documented (from,to) and as two words; anything else one line
    for range in [
        &["--loop-range", "0.5,0.8"][..],
        &["--loop-range", "0.5", "0.8"],
    ] {
        let mut args = vec!["eos", "report", d, "--json"];
        args.extend_from_slice(range);
        let v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
        assert_eq!(v["loop_range"], serde_json::json!([0.5, 0.8]));
        // two melted states in range: too few for the cubic, said, not a number
        assert!(v["loop"].is_null() && v["loop_error"].as_str().unwrap().contains("at least 5"));
    }
    common::assert_one_line_error(
        &["eos", "report", d, "--loop-range", "0.7"],
        "two packing fractions",
    );
    common::assert_one_line_error(
        &["eos", "report", d, "--loop-range", "0.72,0.69"],
        "from must be below to",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
