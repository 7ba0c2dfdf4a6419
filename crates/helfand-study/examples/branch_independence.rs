//! Is a branch independent? (issue 18, item 3; VALIDATION.md "Branched dense states".) At one
//! dense state, K sweep tasks from K independent lattice starts against K branches of one
//! equilibrated start (the sweep's own `run_start` / `run_task`, at several decorrelation spans):
//! the spread of Z, η and Ψ₆ over the trajectories. And how fast two branches move apart: for two
//! branches of one start, after s collisions per disk, the mean-square distance between their
//! configurations d²(s) = ⟨|r_A − r_B|²⟩ against twice one branch's mean-square displacement
//! (= d² if the two displacements are independent), and the overlap of their local ψ₆ fields
//! c₆ = Re Σ ψ_A ψ_B* / √(Σ|ψ_A|² Σ|ψ_B|²) against the same overlap of two independent starts.
//!
//! `cargo run --release -p helfand-study --example branch_independence -- [N] [NU,NU..] [K] [SPANS]`
//! (default 400 0.68,0.72 8 0,50,200,1000); the trajectories measure the sweep's `auto` length.

use helfand_analysis::{orientational_order, Transport};
use helfand_engine::{CalendarQueue, Limit, Simulation, Snapshot};
use helfand_study::sweep::{
    self, auto_equilibrate_per_disk, auto_lattice, auto_measure_te, start_check_te, PlanAnalysis,
    StartJob, Task, TaskResult, TaskStart,
};
use std::sync::atomic::AtomicBool;

fn mean_sd(x: &[f64]) -> (f64, f64) {
    let k = x.len() as f64;
    let m = x.iter().sum::<f64>() / k;
    let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (k - 1.0);
    (m, v.sqrt())
}

fn psi6_of(r: &TaskResult) -> f64 {
    let h = r.psi6_halves.expect("Ψ₆ halves");
    0.5 * (h.first.psi6 + h.second.psi6)
}

fn line(label: &str, results: &[TaskResult]) {
    let z: Vec<f64> = results.iter().map(|r| r.analysis.pressure.z).collect();
    let eta: Vec<f64> = results
        .iter()
        .map(|r| {
            r.analysis
                .coefficient(Transport::ShearViscosity)
                .ratio_enskog
        })
        .collect();
    let psi: Vec<f64> = results.iter().map(psi6_of).collect();
    let k = z.len() as f64;
    let (zm, zs) = mean_sd(&z);
    let (em, es) = mean_sd(&eta);
    let (pm, ps) = mean_sd(&psi);
    // the sd of K normal values has a relative error of about 1/√(2(K−1))
    let rel = 1.0 / (2.0 * (k - 1.0)).sqrt();
    println!(
        "{label:<22} Z {zm:.4} sd {zs:.4} (±{:.4})   eta/eta_E {em:.3} sd {es:.3} (±{:.3})   Psi6 {pm:.3} sd {ps:.3}",
        zs * rel,
        es * rel
    );
}

fn unfolded(s: &Snapshot, k: usize) -> [f64; 2] {
    s.unfolded_position(k)
}

fn overlap(a: &Snapshot, b: &Snapshot) -> f64 {
    let pa = orientational_order(&a.positions, a.box_size)
        .expect("ψ₆")
        .psi6;
    let pb = orientational_order(&b.positions, b.box_size)
        .expect("ψ₆")
        .psi6;
    let cross: f64 = pa.iter().zip(&pb).map(|(x, y)| (x * y.conj()).re).sum();
    let na: f64 = pa.iter().map(|x| x.norm_sqr()).sum();
    let nb: f64 = pb.iter().map(|x| x.norm_sqr()).sum();
    cross / (na * nb).sqrt()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.first().map_or(400, |a| a.parse().expect("N"));
    let nus: Vec<f64> = args.get(1).map_or(vec![0.68, 0.72], |a| {
        a.split(',').map(|x| x.parse().expect("nu")).collect()
    });
    let k: u64 = args.get(2).map_or(8, |a| a.parse().expect("K"));
    let spans: Vec<f64> = args.get(3).map_or(vec![0.0, 50.0, 200.0, 1000.0], |a| {
        a.split(',').map(|x| x.parse().expect("span")).collect()
    });
    let never = AtomicBool::new(false);
    let analysis = PlanAnalysis::default();
    for &nu in &nus {
        let lattice = auto_lattice(n, nu);
        let config = helfand_engine::SystemConfig {
            n,
            nu,
            lattice,
            seed: 1,
            cells: None,
        };
        let box_size = config.box_size().expect("a valid state");
        let equilibrate = auto_equilibrate_per_disk(nu, box_size);
        let measure_te = auto_measure_te(nu, box_size);
        println!(
            "\nN = {n}, nu = {nu}: {} start, equilibration {equilibrate} collisions per disk, measurement {measure_te} t_E, K = {k}",
            lattice.name()
        );
        let task = |seed: u64, equilibrate_per_disk: f64, start: Option<TaskStart>| Task {
            index: 0,
            n,
            nu,
            seed,
            lattice,
            equilibrate_per_disk,
            measure: helfand_study::RunLength::enskog_times(measure_te),
            record: false,
            start,
        };
        // K independent lattice starts (seeds 1..K), as `--start lattice` runs them
        let lattices: Vec<TaskResult> = (1..=k)
            .map(|s| {
                sweep::run_task(&task(s, equilibrate, None), &analysis, None, None, &never)
                    .expect("a lattice task")
                    .expect("not stopped")
            })
            .collect();
        line("independent lattices", &lattices);
        // one start (seed 1000), K branches (seeds 1..K) at each span
        let job = StartJob {
            index: 0,
            n,
            nu,
            lattice,
            seed: 1000,
            equilibrate_per_disk: equilibrate,
            check_te: start_check_te(equilibrate),
            route: Default::default(),
        };
        let start = sweep::run_start(&job, &never)
            .expect("the start")
            .expect("not stopped");
        if let Some(d) = &start.drift {
            println!(
                "start: Z {:.4} -> {:.4} (drifts: {}), Psi6 {:?} -> {:?}",
                d.z_first_half, d.z_second_half, d.z_drifts, d.psi6_first_half, d.psi6_second_half
            );
        }
        for &span in &spans {
            let branches: Vec<TaskResult> = (1..=k)
                .map(|s| {
                    let t = task(s, span, Some(TaskStart::Branch { job: job.clone() }));
                    sweep::run_task(&t, &analysis, None, Some(&start), &never)
                        .expect("a branch")
                        .expect("not stopped")
                })
                .collect();
            line(&format!("branches, span {span}"), &branches);
        }
        // two branches moving apart, against one branch's displacement
        let s0 = start.configuration.snapshot();
        let branch = |seed: u64| {
            let b = Snapshot {
                velocities: helfand_engine::maxwell_boltzmann(n, seed),
                ..s0.clone()
            };
            Simulation::<CalendarQueue>::from_snapshot(&b, Default::default()).expect("a branch")
        };
        let (mut a, mut b) = (branch(1), branch(2));
        // two independent equilibrated configurations: the overlap c₆ of unrelated structures
        let independent = |seed: u64| {
            let mut c = config.clone();
            c.seed = seed;
            let mut sim = Simulation::new(&c).expect("a state");
            let per = helfand_engine::collisions_for(equilibrate, n);
            sim.advance(Limit::Collisions(per), None, &mut ())
                .expect("the run");
            sim.state().snapshot()
        };
        let (i1, i2) = (independent(7001), independent(7002));
        println!(
            "two independent starts: c6 {:.3} (their Psi6 {:.3}, {:.3})",
            overlap(&i1, &i2),
            orientational_order(&i1.positions, i1.box_size)
                .unwrap()
                .global_psi6,
            orientational_order(&i2.positions, i2.box_size)
                .unwrap()
                .global_psi6
        );
        println!("span/disk     d2/sigma2   2 msd/sigma2   d2/(2 msd)   c6");
        let mut done = 0.0;
        for s in [
            1.0, 3.0, 10.0, 30.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0,
        ] {
            let step = helfand_engine::collisions_for(s - done, n);
            done = s;
            a.advance(Limit::Collisions(step), None, &mut ())
                .expect("branch a");
            b.advance(Limit::Collisions(step), None, &mut ())
                .expect("branch b");
            let (sa, sb) = (a.state().snapshot(), b.state().snapshot());
            let mut d2 = 0.0;
            let mut msd = 0.0;
            for i in 0..n {
                let (pa, pb, p0) = (unfolded(&sa, i), unfolded(&sb, i), unfolded(&s0, i));
                d2 += (pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2);
                msd += 0.5
                    * ((pa[0] - p0[0]).powi(2)
                        + (pa[1] - p0[1]).powi(2)
                        + (pb[0] - p0[0]).powi(2)
                        + (pb[1] - p0[1]).powi(2));
            }
            d2 /= n as f64;
            msd /= n as f64;
            println!(
                "{s:>8}     {d2:>9.4}   {:>12.4}   {:>10.3}   {:.3}",
                2.0 * msd,
                d2 / (2.0 * msd),
                overlap(&sa, &sb)
            );
        }
    }
}
