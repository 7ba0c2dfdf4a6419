//! What the sweep driver costs on top of its task's engine + analyser: one task
//! (N = 625, ν = 0.5, its `auto` length) run as `helfand_study::sweep::run_task` does it (Z halves,
//! stop flag, result serialized and written) against `run_one` with a `ReplayObserver` alone,
//! interleaved, in CPU time of the running thread (so a busy machine does not bias either).
//!
//! `cargo run --release -p helfand-study --example sweep_overhead [REPS]`

use helfand_analysis::ReplayObserver;
use helfand_study::sweep::{self, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice};
use std::sync::atomic::AtomicBool;

/// CPU time of this thread (the examples run on Linux, where the clock exists).
fn thread_cpu_seconds() -> f64 {
    helfand_record::thread_cpu_seconds().expect("CLOCK_THREAD_CPUTIME_ID is available")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let grid = Grid {
        n: vec![625],
        nu: vec![0.5],
        trajectories: 1,
        seed: 1,
        run_length: None,
        equilibrate: Equilibration::Auto,
        lattice: LatticeChoice::Auto,
        record: RecordChoice::None,
        start: helfand_study::sweep::StartChoice::Lattice,
    };
    let analysis = PlanAnalysis::default();
    let plan = sweep::plan(&[grid], &analysis, vec![]).expect("a valid grid");
    let task = &plan.tasks[0];
    let out = std::env::temp_dir().join(format!("sweep-overhead-{}.json", std::process::id()));
    let never = AtomicBool::new(false);
    let (mut alone, mut driven, mut writing) = (Vec::new(), Vec::new(), Vec::new());
    let mut collisions = 0;
    for rep in 0..2 * reps {
        if rep % 2 == 1 {
            let t0 = thread_cpu_seconds();
            let result = sweep::run_task(task, &analysis, None, None, &never)
                .expect("the task")
                .expect("not stopped");
            let t1 = thread_cpu_seconds();
            std::fs::write(&out, serde_json::to_string(&result).expect("json")).expect("write");
            let t2 = thread_cpu_seconds();
            driven.push(t2 - t0);
            writing.push(t2 - t1);
            continue;
        }
        let t0 = thread_cpu_seconds();
        let mut replay = ReplayObserver::new(analysis.options());
        let r = helfand_study::run_one(&task.spec(), &mut replay).expect("the run");
        let a = replay.into_result().expect("the analysis");
        std::hint::black_box(&a);
        alone.push(thread_cpu_seconds() - t0);
        collisions = r.total_collisions;
    }
    let _ = std::fs::remove_file(&out);
    // the driver's own per-collision work, alone: its observers (Z halves, stop flag) fed the
    // task's collisions from a tape
    let per_task_observers = {
        use helfand_engine::{MeasurementTape, Observer, Phase, Simulation, StopOnFlag};
        let spec = task.spec();
        let mut tape = MeasurementTape::new();
        helfand_study::run_one(&spec, &mut tape).expect("the run");
        let sim = Simulation::new(&spec.config).expect("a valid state");
        let mut times = Vec::new();
        let mut streaming = Vec::new();
        for _ in 0..reps {
            // reading the tape itself (166 MB from memory; in a run the collision is in cache)
            let t0 = thread_cpu_seconds();
            let mut sum = 0.0;
            for c in &tape.collisions {
                sum += std::hint::black_box(c.time + c.r_ij[0] * c.dv_i[0]);
            }
            std::hint::black_box(sum);
            streaming.push(thread_cpu_seconds() - t0);
            let mut driver = (
                sweep::ZHalvesObserver::new(spec.plan.measure),
                StopOnFlag::new(&never),
            );
            let t0 = thread_cpu_seconds();
            driver
                .phase_started(Phase::Measurement, sim.state())
                .unwrap();
            for c in &tape.collisions {
                std::hint::black_box(driver.collision(c, sim.state()).unwrap());
            }
            times.push(thread_cpu_seconds() - t0);
            std::hint::black_box(driver.0.result());
        }
        median(times) - median(streaming)
    };
    if std::env::var("VARIANTS").is_ok() {
        use helfand_engine::StopOnFlag;
        let (mut stop_only, mut halves_only) = (Vec::new(), Vec::new());
        for _ in 0..reps {
            let t0 = thread_cpu_seconds();
            let mut replay = ReplayObserver::new(analysis.options());
            helfand_study::run_one(&task.spec(), &mut (StopOnFlag::new(&never), &mut replay))
                .unwrap();
            std::hint::black_box(replay.into_result().unwrap());
            stop_only.push(thread_cpu_seconds() - t0);
            let t0 = thread_cpu_seconds();
            let mut replay = ReplayObserver::new(analysis.options());
            let mut h = sweep::ZHalvesObserver::new(task.spec().plan.measure);
            helfand_study::run_one(&task.spec(), &mut (&mut replay, &mut h)).unwrap();
            std::hint::black_box(replay.into_result().unwrap());
            halves_only.push(thread_cpu_seconds() - t0);
        }
        println!(
            "stop flag + replay {:.3} s, replay + Z halves {:.3} s",
            median(stop_only),
            median(halves_only)
        );
    }
    let (a, d) = (median(alone), median(driven));
    println!(
        "task N = 625, nu = 0.5, {collisions} collisions, {reps} reps each (median CPU s): run_one + ReplayObserver {a:.3} s ({:.2} M/s), sweep task {d:.3} s: driver overhead {:+.2} % (of which writing the result {:.1} ms); the driver's observers alone over the task's collisions (less reading the tape): {:.1} ms = {:.2} % of the task",
        collisions as f64 / a / 1e6,
        100.0 * (d - a) / a,
        1e3 * median(writing),
        1e3 * per_task_observers,
        100.0 * per_task_observers / a
    );
}
