//! `analyse` never prints a confident wrong number: duplicate trajectories are refused, and a
//! fit window that is too short, moved or capped, or a coefficient without an error bar, comes
//! with a note (issue 11, items 7 and 9).

mod common;

use common::{assert_one_line_error, helfand, json, record_small as record, scratch};

/// One trajectory named twice, under another spelling, copied, or run again from the same seed
/// is one trajectory: counting it twice gives an error bar of ± 0 (or far too small). Each is
/// refused with one line naming both files; different seeds still combine.
#[test]
fn duplicate_trajectories_are_refused_naming_both_files() {
    let dir = scratch("duplicates");
    let a = record(&dir.join("a.mcap"), "3", "200");
    let other_seed = record(&dir.join("c.mcap"), "4", "200");
    // the same seed and system, a longer measurement: the same trajectory for 200 per disk
    let rerun = record(&dir.join("b.mcap"), "3", "300");
    let copy = dir.join("copy.mcap");
    std::fs::copy(&a, &copy).unwrap();
    let copy = copy.to_str().unwrap();
    let respelled = dir.join(".").join("a.mcap");
    let respelled = respelled.to_str().unwrap();

    assert_one_line_error(&["analyse", &a, &a], "are the same file");
    assert_one_line_error(&["analyse", &a, respelled, "--json"], "are the same file");
    assert_one_line_error(&["analyse", &a, respelled], respelled);
    for twin in [copy, rerun.as_str()] {
        assert_one_line_error(&["analyse", &a, twin], "recordings of the same run (seed 3");
        let out = helfand(&["analyse", &a, twin]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&a) && err.contains(twin), "{err}");
        assert!(out.stdout.is_empty(), "printed a result: {err}");
    }
    // a folder holding a copy of a recording also named on its own
    let folder = dir.join("folder");
    std::fs::create_dir(&folder).unwrap();
    std::fs::copy(&a, folder.join("a.mcap")).unwrap();
    assert_one_line_error(
        &["analyse", folder.to_str().unwrap(), &a],
        "recordings of the same run",
    );

    // a copy whose stored seed was changed (same length, so the file stays readable) is still the
    // same content: its measurement starts from the same snapshot
    let mut bytes = std::fs::read(&a).unwrap();
    let needle = b"\"seed\":3";
    let at = bytes
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("the run description holds the seed");
    bytes[at + needle.len() - 1] = b'9';
    let patched = dir.join("patched.mcap");
    std::fs::write(&patched, &bytes).unwrap();
    let patched = patched.to_str().unwrap();
    let out = helfand(&["analyse", &a, patched]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "a copy with another seed was analysed"
    );
    assert!(out.stdout.is_empty(), "printed a result: {err}");
    assert!(err.contains(patched) && !err.contains("panicked"), "{err}");

    let both = json(&["analyse", &a, &other_seed, "--fit-window", "2:8", "--json"]);
    assert_eq!(both["trajectories"], 2);
    let se = both["shear_viscosity"]["stderr"].as_f64().unwrap();
    assert!(se > 0.0, "two seeds, stderr {se}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The notes of a `--json` result, and the notes of its table (the same run, without `--json`)
/// other than D's window notes.
fn notes(args: &[&str]) -> (serde_json::Value, Vec<String>, Vec<String>) {
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let a = json(&with_json);
    let in_json: Vec<String> = a["notes"]
        .as_array()
        .map(|n| n.iter().map(|x| x.as_str().unwrap().to_string()).collect())
        .unwrap_or_default();
    let out = helfand(args);
    assert!(out.status.success());
    let table: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        // D's window notes are the table's too, but not in the JSON's `notes`
        .filter(|l| l.starts_with("note: ") && !l.starts_with("note: D's"))
        .map(str::to_string)
        .collect();
    (a, in_json, table)
}

/// Every headline coefficient printed without an error bar is named in a note saying why, and
/// every negative one in a note saying it is negative.
fn assert_every_bare_or_negative_value_has_a_note(a: &serde_json::Value, notes: &[String]) {
    for (key, label) in [
        ("diffusion", "D"),
        ("shear_viscosity", "eta"),
        ("bulk_viscosity", "zeta"),
        ("heat_conductivity", "lambda"),
    ] {
        let c = &a[key];
        let named = |what: &str| {
            notes.iter().any(|n| {
                n.contains(what)
                    && n.split(':')
                        .nth(1)
                        .is_some_and(|head| head.split([',', ' ']).any(|w| w == label))
            })
        };
        if c["value"].is_null() {
            assert!(
                named("no plateau") || named("solid"),
                "{label} without a value, notes {notes:?}"
            );
        } else if c["stderr"].is_null() {
            assert!(named("no error bar"), "{label} bare, notes {notes:?}");
        }
        if c["value"].as_f64().is_some_and(|v| v < 0.0) {
            assert!(named("is negative"), "{label} negative, notes {notes:?}");
        }
    }
}

/// `--dt 100 --fit-window 5:300` on a 300-collision-per-disk run fits η over three lags, and the
/// slopes come out without error bars and negative: every one of these facts is a note, in the
/// JSON and the table. A window past the recording's longest lag is fitted short and says so. Automatic
/// windows on so short a run find no plateau: every coefficient without a value has a note, and
/// no other note appears.
#[test]
fn few_lags_bare_negative_and_missing_values_come_with_notes() {
    let dir = scratch("window-notes");
    // seed 1: at dt = 100 t_E over 5:300, eta and zeta come out negative and eta, zeta, lambda bare
    let rec = record(&dir.join("r.mcap"), "1", "300");

    let (a, in_json, table) = notes(&["analyse", &rec, "--dt", "100", "--fit-window", "5:300"]);
    assert_eq!(
        in_json, table,
        "the JSON and the table carry the same notes"
    );
    assert_eq!(a["shear_viscosity"]["fit_lags"], 3);
    assert_eq!(a["shear_viscosity"]["status"], "fixed_window");
    assert!(
        in_json
            .iter()
            .any(|n| n.contains("eta, zeta, lambda rest on 3 lag(s)")),
        "{in_json:?}"
    );
    assert!(a["bulk_viscosity"]["stderr"].is_null());
    assert!(a["shear_viscosity"]["value"].as_f64().unwrap() < 0.0);
    assert_every_bare_or_negative_value_has_a_note(&a, &in_json);

    // a window of the user's own cannot reach past the lags
    let (a, in_json, _) = notes(&["analyse", &rec, "--dt", "1", "--fit-window", "5:2000"]);
    assert!(
        in_json
            .iter()
            .any(|n| n.contains("5.0:2000.0 t_E of eta, zeta, lambda reaches past the longest lag")),
        "{in_json:?}"
    );
    assert_every_bare_or_negative_value_has_a_note(&a, &in_json);

    // a dt scan entry with too few lags is named with its dt and mode
    let (_, in_json, _) = notes(&[
        "analyse",
        &rec,
        "--fit-window",
        "5:20",
        "--dt-scan",
        "0.1,6",
    ]);
    assert!(
        in_json
            .iter()
            .any(|n| n.contains("at dt = 6 t_E (exact)") && n.contains("lag(s)")),
        "{in_json:?}"
    );

    // combined, the spread over two trajectories is an error bar: that note goes
    let rec2 = record(&dir.join("r2.mcap"), "2", "300");
    let (a, in_json, table) = notes(&[
        "analyse",
        &rec,
        &rec2,
        "--dt",
        "100",
        "--fit-window",
        "5:300",
    ]);
    assert_eq!(in_json, table);
    assert!(!a["bulk_viscosity"]["stderr"].is_null());
    assert!(
        !in_json.iter().any(|n| n.contains("no error bar")),
        "{in_json:?}"
    );
    assert_every_bare_or_negative_value_has_a_note(&a, &in_json);

    // automatic windows: a run this short has no plateau anywhere; each coefficient says so
    // once, with no value, and nothing else is noted
    let (a, in_json, table) = notes(&["analyse", &rec]);
    assert_eq!(in_json, table);
    for (key, label) in [
        ("diffusion", "D"),
        ("shear_viscosity", "eta"),
        ("bulk_viscosity", "zeta"),
        ("heat_conductivity", "lambda"),
    ] {
        let c = &a[key];
        assert_eq!(c["status"], "no_plateau", "{c}");
        assert!(c["value"].is_null());
        let prefix = format!("note: {label}: no plateau");
        assert_eq!(
            in_json.iter().filter(|n| n.starts_with(&prefix)).count(),
            1,
            "{in_json:?}"
        );
    }
    assert_eq!(in_json.len(), 4, "{in_json:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--dt-scan` covers η, ζ and λ (D and Z do not depend on Δt or the mode): `--help`, the
/// table and the README say exactly that, and no longer "every coefficient" (issue 11, item 15).
#[test]
fn dt_scan_says_what_it_covers() {
    let out = helfand(&["analyse", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout).replace(char::is_whitespace, " ");
    let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        help.contains("--dt-scan <DT_SCAN> Also report eta, zeta and lambda for each of these")
            && help.contains("D and Z do not depend on Δt or the mode"),
        "{help}"
    );
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .unwrap()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let scan = readme
        .split("`--dt-scan LIST`")
        .nth(1)
        .expect("the README documents --dt-scan");
    assert!(scan.starts_with(" η, ζ and λ for each Δt"), "{scan}");
    assert!(scan[..300].contains("D and Z are left out"), "{scan}");

    let dir = scratch("scan-covers");
    let rec = record(&dir.join("r.mcap"), "1", "300");
    let out = helfand(&["analyse", &rec, "--dt-scan", "0.1,1"]);
    let table = String::from_utf8_lossy(&out.stdout);
    let header = table
        .lines()
        .find(|l| l.starts_with("dt scan"))
        .expect("a dt scan table");
    assert!(header.contains("D and Z do not depend on dt"), "{header}");
    let columns = table
        .lines()
        .find(|l| l.contains("dt(t_E)"))
        .expect("scan columns");
    assert!(
        columns.contains("eta/eta_E") && !columns.contains("D/D_E"),
        "{columns}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
