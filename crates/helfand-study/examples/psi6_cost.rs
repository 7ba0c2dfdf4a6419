//! What the Ψ₆ drift check (`helfand_study::sweep::Psi6HalvesObserver`) costs a sweep task: the CPU
//! time of one frame's global Ψ₆ (`helfand_analysis::orientational_order`, the Delaunay
//! triangulation of the periodic configuration) at N = 2401 for a fluid (ν = 0.5) and an ordered
//! state (ν = 0.72, N = 2400: 2401 makes no triangular crystal), times the frames per task,
//! against the quick budget's N = 2401 task (ν = 0.5, its `auto` length) run as the sweep runs it.
//!
//! `cargo run --release -p helfand-study --example psi6_cost [REPS] [--task]`: REPS frames per configuration
//! (default 200); `--task` also runs the whole quick-budget task once (≈ 25 CPU s) instead of
//! estimating it from its collisions.

use helfand_analysis::orientational_order;
use helfand_engine::{Lattice, Measure, RunPlan, Simulation, SystemConfig};
use helfand_study::sweep::{
    self, Equilibration, Grid, LatticeChoice, PlanAnalysis, RecordChoice, STATIONARITY_BLOCKS,
};
use std::sync::atomic::AtomicBool;

fn thread_cpu_seconds() -> f64 {
    helfand_record::thread_cpu_seconds().expect("CLOCK_THREAD_CPUTIME_ID is available")
}

/// Mean CPU seconds of one global Ψ₆ of a state of `n` disks at `nu`, after a short run.
fn frame_seconds(n: usize, nu: f64, lattice: Lattice, reps: usize) -> (f64, f64) {
    let config = SystemConfig {
        n,
        nu,
        lattice,
        seed: 1,
        cells: None,
    };
    let mut sim = Simulation::new(&config).expect("a valid state");
    let plan = RunPlan {
        equilibrate_collisions: helfand_engine::collisions_for(50.0, config.n),
        measure: Measure::Collisions(0),
        sample_dt: None,
    };
    helfand_engine::run(&mut sim, &plan, &mut ()).expect("the run");
    let snapshot = sim.state().snapshot();
    // the thread CPU clock ticks in 4 ms here: time the frames together, not one by one
    let mut psi6 = 0.0;
    let t0 = thread_cpu_seconds();
    for _ in 0..reps {
        let order = orientational_order(&snapshot.positions, snapshot.box_size).expect("psi6");
        psi6 = std::hint::black_box(order.global_psi6);
    }
    ((thread_cpu_seconds() - t0) / reps as f64, psi6)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reps: usize = args.iter().find_map(|s| s.parse().ok()).unwrap_or(200);
    let run_task = args.iter().any(|a| a == "--task");
    // one frame per block, the halves' 8 among them (sweep::Psi6HalvesObserver)
    let frames = STATIONARITY_BLOCKS;
    let (fluid, fluid_psi6) = frame_seconds(2401, 0.5, Lattice::Square, reps);
    // 2401 = 7⁴ makes no triangular crystal; 2400 does
    let (ordered, ordered_psi6) = frame_seconds(2400, 0.72, Lattice::Triangular, reps);
    println!(
        "one frame: N = 2401, nu = 0.5 {:.2} ms (Psi6 {fluid_psi6:.3}); N = 2400, nu = 0.72 (triangular start) {:.2} ms (Psi6 {ordered_psi6:.3}); {frames} frames per task: {:.1} ms",
        1e3 * fluid,
        1e3 * ordered,
        1e3 * frames as f64 * fluid.max(ordered)
    );
    // the whole quick budget: each task's frames at its N (measured, ν = 0.5) against its
    // collisions at the engine + analyser rate measured for the quick grids (BENCHMARKS.md,
    // 2.27 M collisions per CPU-s)
    let quick = sweep::budget::budget_plan(sweep::budget::Budget::Quick, vec![]).expect("quick");
    let mut sizes: Vec<usize> = quick.tasks.iter().map(|t| t.n).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let frame_at: Vec<(usize, f64)> = sizes
        .iter()
        .map(|&n| (n, frame_seconds(n, 0.5, Lattice::Square, reps).0))
        .collect();
    for (n, f) in &frame_at {
        print!("N = {n}: {:.2} ms/frame; ", 1e3 * f);
    }
    println!();
    let frames_seconds = |t: &sweep::Task| {
        let f = frame_at
            .iter()
            .find(|(n, _)| *n == t.n)
            .expect("measured")
            .1;
        frames as f64 * f
    };
    let task_seconds = |t: &sweep::Task| t.estimated_collisions() / 2.27e6;
    let total_frames: f64 = quick.tasks.iter().map(frames_seconds).sum();
    let total_tasks: f64 = quick.tasks.iter().map(task_seconds).sum();
    let fraction = |t: &sweep::Task| frames_seconds(t) / task_seconds(t);
    let worst = quick
        .tasks
        .iter()
        .max_by(|a, b| fraction(a).total_cmp(&fraction(b)))
        .expect("tasks");
    println!(
        "quick budget ({} tasks, ~{:.0} CPU s at 2.27 M collisions/s): the Psi6 frames {:.1} s = {:.2} % of it; the worst task N = {}, nu = {} (~{:.0} ms) {:.1} %",
        quick.tasks.len(),
        total_tasks,
        total_frames,
        100.0 * total_frames / total_tasks,
        worst.n,
        worst.nu,
        1e3 * task_seconds(worst),
        100.0 * fraction(worst)
    );
    for grid in &quick.grids {
        let tasks: Vec<&sweep::Task> = quick
            .tasks
            .iter()
            .filter(|t| grid.n.contains(&t.n) && grid.nu.contains(&t.nu))
            .collect();
        let f: f64 = tasks.iter().map(|t| frames_seconds(t)).sum();
        let c: f64 = tasks.iter().map(|t| task_seconds(t)).sum();
        println!(
            "  grid N = {:?} ({} tasks): {:.2} %",
            grid.n,
            tasks.len(),
            100.0 * f / c
        );
    }
    let grid = Grid {
        n: vec![2401],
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
    let psi6_seconds = frames as f64 * fluid;
    if run_task {
        let never = AtomicBool::new(false);
        let t0 = thread_cpu_seconds();
        let result = sweep::run_task(task, &analysis, None, None, &never)
            .expect("the task")
            .expect("not stopped");
        let task_seconds = thread_cpu_seconds() - t0;
        println!(
            "quick-budget task N = 2401, nu = 0.5 ({} t_E, {} collisions): {task_seconds:.1} CPU s; the Psi6 frames {:.4} % of it; its halves {:?}",
            task.measure.time_te(task.nu).unwrap_or(f64::NAN),
            result.total_collisions,
            100.0 * psi6_seconds / task_seconds,
            result.psi6_halves
        );
    } else {
        // engine + analyser at ≈ 2–3 M collisions/s per core (BENCHMARKS.md): take 3 M/s, the
        // optimistic end, so the fraction is an upper bound
        let task_seconds = task.estimated_collisions() / 3e6;
        println!(
            "quick-budget task N = 2401, nu = 0.5 ({} t_E, {:.3e} collisions): >= {task_seconds:.1} s at 3 M collisions/s; the Psi6 frames <= {:.4} % of it",
            task.measure.time_te(task.nu).unwrap_or(f64::NAN),
            task.estimated_collisions(),
            100.0 * psi6_seconds / task_seconds
        );
    }
}
