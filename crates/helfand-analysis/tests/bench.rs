//! Replay throughput: `cargo test --release -p helfand-analysis --test bench -- --ignored --nocapture`.

mod common;

use helfand_analysis::{AnalysisOptions, Interval, Replay};
use helfand_engine::Lattice;
use std::time::Instant;

fn time_replay(r: &common::Recording, o: &AnalysisOptions) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let start = Instant::now();
        let mut replay = Replay::new(&r.snapshot, o).unwrap();
        for c in &r.collisions {
            replay.push(c).unwrap();
        }
        let a = replay.finish(r.end).unwrap();
        std::hint::black_box(&a);
        best = best.min(start.elapsed().as_secs_f64());
    }
    r.collisions.len() as f64 / best
}

#[test]
#[ignore]
fn replay_throughput() {
    for &(n, nu, count) in &[(625usize, 0.3, 4_000_000u64), (10_000, 0.5, 2_000_000)] {
        let t = Instant::now();
        let r = common::record(n, nu, Lattice::Square, 1, 20 * n as u64, count);
        let engine = count as f64 / t.elapsed().as_secs_f64();
        for (label, o) in [
            (
                "default (dt 0.1 t_E, exact mode, D every 2 t_E)",
                AnalysisOptions::default(),
            ),
            (
                "D every 1 t_E, 4 lags/level",
                AnalysisOptions {
                    diffusion_dt_te: Some(1.0),
                    diffusion_points_per_level: 4,
                    ..AnalysisOptions::default()
                },
            ),
            (
                "dt 0.02 t_E, exact mode",
                AnalysisOptions {
                    dt: Interval::EnskogTimes(0.02),
                    ..AnalysisOptions::default()
                },
            ),
            (
                "dt-scan 0.05,0.1,0.2,0.5,1,2 t_E, both modes",
                AnalysisOptions {
                    dt_scan: [0.05, 0.1, 0.2, 0.5, 1.0, 2.0]
                        .map(Interval::EnskogTimes)
                        .to_vec(),
                    ..AnalysisOptions::default()
                },
            ),
        ] {
            let rate = time_replay(&r, &o);
            println!(
                "N = {n}, nu = {nu}: replay {:.1} M collisions/s [{label}] (engine incl. in-memory recording {:.2} M/s)",
                rate / 1e6,
                engine / 1e6
            );
        }
    }
}
