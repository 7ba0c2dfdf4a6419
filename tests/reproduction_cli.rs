//! `helfand fit`, `plot` and `report` on tiny sweep directories in the shape of the sweep
//! contract (summary.json + states/*.json): one made of real short runs (`run_one` +
//! `ReplayObserver`, seeds combined with `combine`), one synthetic with known answers.
//! The directories are stand-ins for `helfand sweep`'s output, not a product.

mod common;

use common::{assert_one_line_error, ok, scratch};
use helfand_analysis::{combine, Analysis, AnalysisOptions, Interval, ReplayObserver, Transport};
use helfand_engine::{Lattice, SystemConfig};
use helfand_study::{run_one, RunLength, RunSpec};
use serde_json::{json, Value};
use std::path::Path;

/// One state: `seeds` short runs of N disks at ν, analysed on the fly and combined.
fn measure(n: usize, nu: f64, seeds: &[u64], scan: bool) -> Analysis {
    let options = AnalysisOptions {
        fit_window_te: Some([1.0, 4.0]),
        max_lag_te: 10.0,
        dt_scan: if scan {
            vec![
                Interval::EnskogTimes(0.1),
                Interval::EnskogTimes(0.5),
                Interval::EnskogTimes(1.0),
            ]
        } else {
            vec![]
        },
        ..AnalysisOptions::default()
    };
    let runs: Vec<Analysis> = seeds
        .iter()
        .map(|&seed| {
            let config = SystemConfig {
                n,
                nu,
                lattice: Lattice::Square,
                seed,
                cells: None,
            };
            let spec = RunSpec::new(
                config,
                50.0,
                RunLength::CollisionsPerDisk(400.0),
                Some(Interval::EnskogTimes(1.0)),
            );
            let mut observer = ReplayObserver::new(options.clone());
            run_one(&spec, &mut observer).expect("the run works");
            observer.into_result().expect("the analysis works")
        })
        .collect();
    combine(&runs).expect("the seeds combine")
}

fn state_json(n: usize, nu: f64, seeds: &[u64], a: &Analysis) -> Value {
    let mut bare = a.clone();
    bare.curves.clear();
    // the reader ignores fields it does not know, inside the analysis too
    let mut bare = serde_json::to_value(&bare).unwrap();
    bare["psi6_drift_from_a_later_version"] = json!({"first_half": 0.1});
    json!({
        "n": n, "nu": nu, "lattice": "square", "seeds": seeds,
        "analysis": bare,
        "drift": {},
        "notes": [],
        "a_field_from_the_future": 1,
    })
}

fn write_sweep(
    dir: &Path,
    command: &str,
    states: &[(usize, f64, Vec<u64>, Analysis)],
    with_curves: bool,
) {
    std::fs::create_dir_all(dir.join("states")).unwrap();
    let summary = json!({
        "format": "helfand-sweep-summary", "version": 1,
        "helfand_version": "0.1.0",
        "commands": [command],
        "missing_tasks": [],
        "states": states.iter().map(|(n, nu, s, a)| state_json(*n, *nu, s, a)).collect::<Vec<_>>(),
    });
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
    if with_curves {
        for (n, nu, _, a) in states {
            std::fs::write(
                dir.join("states").join(format!("n{n}-nu{nu}.json")),
                serde_json::to_string(a).unwrap(),
            )
            .unwrap();
        }
    }
}

fn real_sweep(dir: &Path) {
    let mut states = Vec::new();
    for n in [36, 64] {
        for nu in [0.1, 0.2, 0.3, 0.5, 0.6] {
            let seeds = vec![1, 2];
            let a = measure(n, nu, &seeds, nu == 0.3);
            states.push((n, nu, seeds, a));
        }
    }
    write_sweep(
        dir,
        "helfand sweep --n 36,64 --nu 0.1,0.2,0.3,0.5,0.6 --trajectories 2 (test stand-in)",
        &states,
        true,
    );
}

/// Removes a test's folder, unless HELFAND_KEEP_TEST_DIRS is set (to look at the figures).
fn remove_unless_kept(dir: &Path) {
    if std::env::var_os("HELFAND_KEEP_TEST_DIRS").is_none() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn fit_plot_report_on_a_tiny_sweep() {
    let dir = scratch("repro-real");
    real_sweep(&dir);
    let d = dir.to_str().unwrap();

    // fit: every fit with ± and χ²/dof, or says why not
    let text = ok(&["fit", d]);
    assert!(
        text.contains("Eq. 32 cubics")
            && text.contains("Eq. 33")
            && text.contains("Fig. 8")
            && text.contains("Fig. 4"),
        "{text}"
    );
    assert!(text.contains(" ± ") && text.contains("χ²/dof"), "{text}");
    let lambda = text
        .lines()
        .find(|l| l.contains("λ_kin/λ_col") && l.contains("N = 64"))
        .unwrap();
    assert!(
        lambda.contains("A = ") && lambda.contains("b = "),
        "{lambda}"
    );
    let v: Value = serde_json::from_str(&ok(&["fit", d, "--json"])).unwrap();
    assert_eq!(v["fits"]["cubic"].as_array().unwrap().len(), 4 * 2);
    let ratio = &v["fits"]["heat_ratio"][1]["fit"];
    // λ_kin/λ_col falls with density: b > 0, A of order the paper's 45
    let (a, b) = (
        ratio["parameters"][0]["value"].as_f64().unwrap(),
        ratio["parameters"][1]["value"].as_f64().unwrap(),
    );
    assert!(
        b > 0.03 && b < 0.3 && a > 5.0 && a < 500.0,
        "A = {a}, b = {b}"
    );

    // plot: every figure as valid PNG and SVG; refuses to overwrite without --force
    let figs = dir.join("figs");
    let f = figs.to_str().unwrap();
    let listing = ok(&["plot", d, "--out", f]);
    for stem in [
        "fig01-msd",
        "fig01-shear-helfand",
        "fig02-diffusion",
        "fig04-diffusion-size",
        "fig05-shear",
        "fig06-shear-divergence",
        "fig07-dt-scan",
        "fig08-heat-ratio",
        "fig09-heat",
        "fig-bulk",
        "fig-pressure",
    ] {
        let png = std::fs::read(figs.join(format!("{stem}.png")))
            .unwrap_or_else(|_| panic!("{stem}.png missing: {listing}"));
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}");
        let svg = std::fs::read_to_string(figs.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{stem}"
        );
    }
    // Fig. 1's curves carry their band (± SE across the 2 seeds: the only polygons of a figure
    // without markers), Figs. 2/3 and 5 the side panel of the paper's insets
    let svg = |stem: &str| std::fs::read_to_string(figs.join(format!("{stem}.svg"))).unwrap();
    assert!(svg("fig01-msd").contains("<polygon"), "no band in Fig. 1");
    assert!(svg("fig02-diffusion").contains("(the inset of Fig. 3)"));
    assert!(svg("fig05-shear").contains("(the inset of Fig. 5)"));
    // every text of every figure is drawn in glyphs of the built-in font subset (a character
    // outside it draws as a box; the ranges of assets/fonts/README.md)
    let in_font = |c: char| {
        matches!(c as u32, 0x20..=0x7e | 0xb0 | 0xb1 | 0xb7 | 0xd7 | 0x391..=0x3c9
            | 0x2080..=0x2089 | 0x2070..=0x2079 | 0x2212 | 0x2248 | 0x2192 | 0x2013 | 0x2014)
    };
    for entry in std::fs::read_dir(&figs).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "svg") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        for piece in text.split("<text").skip(1) {
            let content = piece[piece.find('>').unwrap() + 1..piece.find("</text>").unwrap()]
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&amp;", "&")
                .replace("&quot;", "\"")
                .replace("&apos;", "'");
            assert!(
                content.trim().chars().all(in_font),
                "{}: {content:?} has a character outside the font",
                path.display()
            );
        }
    }
    let before = std::fs::read(figs.join("fig02-diffusion.png")).unwrap();
    assert_one_line_error(&["plot", d, "--out", f], "already exists; pass --force");
    assert_eq!(
        std::fs::read(figs.join("fig02-diffusion.png")).unwrap(),
        before
    );
    ok(&["plot", d, "--out", f, "--force", "--format", "svg"]);
    // issue 19: a state whose states/*.json is damaged (then missing) was dropped from the
    // curve figures without a word
    let states: Vec<_> = std::fs::read_dir(dir.join("states"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    // a state of the curve figures: the N with the most densities (the largest on a tie)
    let n_of = |p: &std::path::PathBuf| -> usize {
        let name = p.file_name().unwrap().to_str().unwrap();
        name[1..name.find('-').unwrap()].parse().unwrap()
    };
    let count = |n: usize| states.iter().filter(|p| n_of(p) == n).count();
    let curve_n = states
        .iter()
        .map(n_of)
        .max_by_key(|&n| (count(n), n))
        .unwrap();
    let victim = states.iter().find(|p| n_of(p) == curve_n).unwrap().clone();
    let kept = std::fs::read(&victim).unwrap();
    for damage in [Some(&b"{\"not\": "[..]), None] {
        match damage {
            Some(bytes) => std::fs::write(&victim, bytes).unwrap(),
            None => std::fs::remove_file(&victim).unwrap(),
        }
        let out = common::helfand(&["plot", d, "--out", f, "--force", "--format", "svg"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(
            err.contains("is left out of the curve figures")
                && err.contains(victim.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
    }
    std::fs::write(&victim, kept).unwrap();

    // report: every item has a verdict or "not measured"; figures linked
    let md_path = dir.join("REPRODUCTION.md");
    std::fs::create_dir_all(dir.join("figures")).unwrap();
    ok(&["plot", d, "--format", "png"]);
    ok(&["report", d]);
    let md = std::fs::read_to_string(&md_path).unwrap();
    let table: Vec<&str> = md
        .split("## Every number of the paper beside ours")
        .nth(1)
        .unwrap()
        .lines()
        .skip_while(|l| l.is_empty())
        .take_while(|l| !l.is_empty())
        .filter(|l| l.starts_with("| ") && !l.starts_with("| item"))
        .collect();
    // Table I's 4 cubics as curves, c, ν_η, A, b, the λ parts' crossing, N₀, the D crossing,
    // λ's maximum, magnitude and N dependence, Sec. IV A's tails, 6 Z
    assert_eq!(table.len(), 4 + 2 + 3 + 1 + 1 + 3 + 1 + 6, "{md}");
    for row in &table {
        let verdict = row.trim_end_matches('|').rsplit('|').next().unwrap().trim();
        assert!(
            verdict.starts_with("agrees")
                || verdict.starts_with("differs")
                || verdict == "not measured"
                || verdict.starts_with("not determined")
                || verdict.starts_with("not compared")
                || verdict.starts_with("no maximum")
                || verdict.starts_with("contradicted")
                || verdict.starts_with("no error bar"),
            "{row}"
        );
    }
    // N = 169…2401 are not in this sweep: Table I is "not measured"; Z at 0.1, 0.3, 0.5 is
    assert!(table
        .iter()
        .filter(|r| r.starts_with("| Table I"))
        .all(|r| r.ends_with("not measured |")));
    assert!(table
        .iter()
        .any(|r| r.starts_with("| Z at ν = 0.3 ") && !r.ends_with("not measured |")));
    assert!(
        md.contains("](figures/fig02-diffusion.png)") && md.contains("VALIDATION.md"),
        "{md}"
    );
    assert!(md.contains("helfand sweep --n 36,64"));
    assert!(
        md.contains("the shaded band is ± one standard error across the trajectories"),
        "{md}"
    );
    assert_one_line_error(&["report", d], "already exists; pass --force");
    ok(&["report", d, "--force"]);

    // the library entry point of `helfand reproduce`
    let out = dir.join("repro-out");
    let r = helfand_study::reproduction::write_reproduction(&dir, &out, false).unwrap();
    assert!(r.markdown.exists() && out.join("figures/fig08-heat-ratio.svg").exists());
    assert!(helfand_study::reproduction::write_reproduction(&dir, &out, false).is_err());
    helfand_study::reproduction::write_reproduction(&dir, &out, true).unwrap();
    remove_unless_kept(&dir);
}

/// A synthetic summary with Table I's N = 625 cubic as the data, the paper's Eq. 33 and Fig. 8
/// curves: the fits recover them and the verdicts agree.
#[test]
fn synthetic_summary_recovers_known_answers() {
    let template = measure(36, 0.3, &[1, 2], false);
    let table_625 = [1.0299, 0.3367, 9.775, -12.39];
    let mut states = Vec::new();
    let nus = [
        0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.62, 0.64, 0.66, 0.68,
        0.7,
    ];
    for &nu in &nus {
        let mut a = template.clone();
        a.nu = nu;
        a.n = 625;
        let mut d = a.coefficients[Transport::Diffusion].clone();
        d.ratio_enskog = helfand_analysis::fit::cubic(&table_625, nu);
        d.ratio_enskog_stderr = Some(0.002);
        a.coefficients.insert(Transport::Diffusion, d);
        let mut eta = a.coefficients[Transport::ShearViscosity].clone();
        eta.ratio_enskog = 1.0 + 0.037 / (0.71 - nu);
        eta.ratio_enskog_stderr = Some(0.002 * eta.ratio_enskog);
        a.coefficients.insert(Transport::ShearViscosity, eta);
        let mut lam = a.coefficients[Transport::HeatConductivity].clone();
        lam.collisional = 1.0;
        lam.kinetic = 45.0 * (-nu / 0.083f64).exp();
        lam.collisional_stderr = Some(0.001);
        lam.kinetic_stderr = Some(0.001 * lam.kinetic);
        a.coefficients.insert(Transport::HeatConductivity, lam);
        states.push((625, nu, vec![1, 2], a));
    }
    let dir = scratch("repro-synthetic");
    write_sweep(&dir, "synthetic (test)", &states, false);
    let v: Value = serde_json::from_str(&ok(&["fit", dir.to_str().unwrap(), "--json"])).unwrap();
    let verdict = |item: &str| {
        v["paper"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["item"] == item)
            .unwrap()["verdict"]
            .as_str()
            .unwrap()
            .to_string()
    };
    // Table I is compared as a curve: the data are its N = 625 cubic
    assert!(
        verdict("Table I's cubic as a curve, N = 625: D/D_E at ν ≤ 0.5").starts_with("agrees"),
        "{v}"
    );
    assert!(verdict("Table I's cubic as a curve, N = 169: D/D_E at ν ≤ 0.5") == "not measured");
    assert!(verdict("Eq. 33: c").starts_with("agrees"), "{v}");
    assert!(verdict("Eq. 33: ν_η").starts_with("agrees"), "{v}");
    let heat = &v["fits"]["heat_ratio"][0]["fit"]["parameters"];
    assert!(
        (heat[0]["value"].as_f64().unwrap() - 45.0).abs() < 0.5,
        "{heat}"
    );
    assert!(
        (heat[1]["value"].as_f64().unwrap() - 0.083).abs() < 0.001,
        "{heat}"
    );
    // the figures draw without curves files (the curve figures are skipped, with a note)
    let listing = ok(&["plot", dir.to_str().unwrap(), "--format", "png"]);
    assert!(listing.contains("fig01-msd: not drawn"), "{listing}");
    remove_unless_kept(&dir);
}

/// D(N) at ν = 0.5 decides N₀'s verdict by the data: D/D_E on the finite-box ln L line whose
/// slope follows from the states' η and D, then on the paper's exponential with N₀ = 900.
/// The first rejects the exponential (N₀ not compared), the second recovers N₀ = 900.
#[test]
fn n0_is_compared_only_when_the_data_take_the_exponential() {
    let template = measure(36, 0.5, &[1, 2], false);
    let sizes = [169usize, 400, 625, 1024, 2401];
    let write = |dir: &Path, d_of: &dyn Fn(usize) -> f64| {
        let states: Vec<_> = sizes
            .iter()
            .map(|&n| {
                let mut a = template.clone();
                a.n = n;
                // the template's density at every N: the same hydrodynamic slope
                let k = (n as f64 / 36.0).sqrt();
                a.box_size = [a.box_size[0] * k, a.box_size[1] * k];
                let mut d = a.coefficients[Transport::Diffusion].clone();
                d.ratio_enskog = d_of(n);
                d.ratio_enskog_stderr = Some(0.002);
                a.coefficients.insert(Transport::Diffusion, d);
                (n, 0.5, vec![1, 2], a)
            })
            .collect();
        write_sweep(dir, "synthetic D(N) (test)", &states, false);
    };
    let n0_verdict = |dir: &Path| -> (String, Value) {
        let v: Value =
            serde_json::from_str(&ok(&["fit", dir.to_str().unwrap(), "--json"])).unwrap();
        let row = v["paper"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["item"].as_str().unwrap().starts_with("Fig. 4: N₀"))
            .unwrap()
            .clone();
        (row["verdict"].as_str().unwrap().to_string(), v)
    };
    let dir = scratch("repro-n0");
    // the slope per ln L does not depend on D/D_E (it comes from the values of η and D)
    write(&dir, &|_| 1.5);
    let (_, v) = n0_verdict(&dir);
    let slope = v["fits"]["size_study"]["predicted_slope_per_ln_l"]
        .as_f64()
        .unwrap();
    assert!(slope > 0.0, "{slope}");
    // ln L = ½ ln N + const: the hydrodynamic line through N = 169
    write(&dir, &|n| 1.5 + slope * 0.5 * (n as f64 / 169.0).ln());
    let (verdict, v) = n0_verdict(&dir);
    assert!(
        verdict.starts_with("not compared"),
        "{verdict}: {}",
        v["fits"]["size_study"]
    );
    // the paper's saturation with N₀ = 900
    write(&dir, &|n| 1.7 - 0.5 * (-(n as f64) / 900.0).exp());
    let (verdict, v) = n0_verdict(&dir);
    assert!(
        verdict.starts_with("agrees"),
        "{verdict}: {}",
        v["fits"]["size_study"]
    );
    remove_unless_kept(&dir);
}

#[test]
fn bad_input_is_a_one_line_error() {
    let dir = scratch("repro-bad");
    let d = dir.to_str().unwrap();
    assert_one_line_error(&["fit", "/nonexistent/sweep"], "is not a directory");
    assert_one_line_error(&["fit", d], "summary.json");
    std::fs::write(
        dir.join("summary.json"),
        r#"{"format": "helfand-sweep-plan", "version": 1, "tasks": []}"#,
    )
    .unwrap();
    for cmd in ["fit", "plot", "report"] {
        assert_one_line_error(&[cmd, d], "is not a helfand sweep summary");
    }
    std::fs::write(dir.join("summary.json"), "not json").unwrap();
    assert_one_line_error(&["fit", d], "not valid JSON");
    std::fs::write(
        dir.join("summary.json"),
        r#"{"format": "helfand-sweep-summary", "version": 1, "states": []}"#,
    )
    .unwrap();
    assert_one_line_error(&["report", d], "holds no states");
    remove_unless_kept(&dir);
}

/// A stand-in sweep of realistic length (D's plateau reached: automatic windows, runs of at
/// least 10 plateau windows), for looking at the fits and figures on real data: N = 169 and 625,
/// ν = 0.05 … 0.7, 4 seeds each, written to `$HELFAND_STANDIN_DIR` (default: a scratch folder,
/// kept), then `fit`, `plot` and `report` on it. Minutes; results in VALIDATION.md.
#[test]
#[ignore]
fn standin_sweep_of_realistic_length() {
    use rayon::prelude::*;
    let dir = std::env::var_os("HELFAND_STANDIN_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| scratch("standin"));
    let nus = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.55, 0.6, 0.65, 0.68, 0.7];
    let seeds: Vec<u64> = (1..=4).collect();
    let tasks: Vec<(usize, f64, u64)> = [169usize, 625]
        .iter()
        .flat_map(|&n| {
            nus.iter()
                .flat_map(move |&nu| (1..=4u64).map(move |s| (n, nu, s)))
        })
        .collect();
    let start = std::time::Instant::now();
    let runs: Vec<((usize, f64, u64), Analysis)> = tasks
        .par_iter()
        .map(|&(n, nu, seed)| {
            let scan = (nu - 0.3f64).abs() < 1e-9;
            let options = AnalysisOptions {
                dt_scan: if scan {
                    vec![
                        Interval::EnskogTimes(0.1),
                        Interval::EnskogTimes(0.3),
                        Interval::EnskogTimes(1.0),
                        Interval::EnskogTimes(2.0),
                    ]
                } else {
                    vec![]
                },
                ..AnalysisOptions::default()
            };
            // 10 plateau windows: B* = 4 max(10, 3 τ_box) t_E
            let config = SystemConfig {
                n,
                nu,
                lattice: Lattice::Square,
                seed: 1000 * seed + n as u64,
                cells: None,
            };
            let box_side = (n as f64 * std::f64::consts::PI / (4.0 * nu)).sqrt();
            let tau = helfand_analysis::box_relaxation_time(nu, [box_side, box_side]);
            let run_te = 10.0 * 4.0 * (3.0 * tau).max(10.0);
            let spec = RunSpec::new(
                config,
                500.0,
                RunLength::enskog_times(run_te),
                Some(Interval::EnskogTimes(1.0)),
            );
            let mut observer = ReplayObserver::new(options);
            run_one(&spec, &mut observer).expect("the run works");
            (
                (n, nu, seed),
                observer.into_result().expect("the analysis works"),
            )
        })
        .collect();
    let mut states = Vec::new();
    for n in [169usize, 625] {
        for &nu in &nus {
            let per: Vec<Analysis> = runs
                .iter()
                .filter(|((m, v, _), _)| *m == n && *v == nu)
                .map(|(_, a)| a.clone())
                .collect();
            states.push((n, nu, seeds.clone(), combine(&per).unwrap()));
        }
    }
    write_sweep(
        &dir,
        "cargo test --release --test reproduction_cli standin_sweep_of_realistic_length -- --ignored (stand-in for helfand sweep: N = 169, 625; 4 seeds; 10 plateau windows per run)",
        &states,
        true,
    );
    eprintln!(
        "{} tasks in {:.0} s wall",
        tasks.len(),
        start.elapsed().as_secs_f64()
    );
    let d = dir.to_str().unwrap();
    eprintln!("{}", ok(&["fit", d]));
    ok(&["plot", d, "--force"]);
    eprintln!("{}", ok(&["report", d, "--force"]));
}
