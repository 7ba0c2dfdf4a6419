//! Without `--features viz`, `helfand view` and `simulate --view` exist and say in one line how to
//! build with the viewer (instead of being unknown), and nothing runs.
#![cfg(not(feature = "viz"))]

mod common;

use common::{assert_one_line_error, scratch};

#[test]
fn view_and_simulate_view_name_the_feature_to_build_with() {
    for args in [
        &["view"][..],
        &[
            "view",
            "recordings/fixtures/n64-nu0.5-seed7.mcap",
            "--save",
            "x.rrd",
        ][..],
        &["view", "--help-me", "-x"][..],
    ] {
        assert_one_line_error(args, "--features viz");
    }
    let dir = scratch("view-without-viz");
    let record = dir.join("r.mcap");
    for view in [
        &["--view"][..],
        &["--view-connect", "rerun+http://127.0.0.1:1/proxy"][..],
    ] {
        let mut args = vec![
            "simulate",
            "--n",
            "64",
            "--nu",
            "0.3",
            "--collisions-per-disk",
            "10",
            "--record",
            record.to_str().unwrap(),
        ];
        args.extend_from_slice(view);
        assert_one_line_error(&args, "--features viz");
        // refused before the run: no recording was made
        assert!(!record.exists());
    }
}
