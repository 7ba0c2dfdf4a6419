//! `FreeFlight` replaying an engine run from its start snapshot reproduces the engine's own state
//! at every sample time, and the online pressure equals the same accumulator fed by the replay.

use helfand_engine::measure::OnlineMeasurements;
use helfand_engine::moments::VirialPressure;
use helfand_engine::{
    run, theory::Enskog, FreeFlight, Lattice, Measure, MeasurementTape, RunPlan, Simulation,
    Snapshot, SystemConfig,
};

#[test]
fn replaying_the_collisions_reproduces_the_engine_state_at_every_sample() {
    for (seed, nu, lattice) in [(3, 0.3, Lattice::Square), (4, 0.7, Lattice::Triangular)] {
        let n = 120;
        let config = SystemConfig {
            n,
            nu,
            lattice,
            seed,
            cells: None,
        };
        let mut sim = Simulation::new(&config).unwrap();
        let t_e = Enskog::henderson(nu).mean_free_time;
        let plan = RunPlan {
            equilibrate_collisions: 2000,
            measure: Measure::Collisions(20_000),
            sample_dt: Some(5.0 * t_e),
        };
        let mut tape = MeasurementTape::with_samples();
        let mut online = OnlineMeasurements::new(nu);
        run(&mut sim, &plan, &mut (&mut tape, &mut online)).unwrap();
        let start = tape.start.clone().unwrap();
        let mut flight = FreeFlight::from_snapshot(&start).unwrap();
        // k_BT of the Z blocks: the start's, as the online measurement takes it
        let kt = start
            .velocities
            .iter()
            .map(|v| 0.5 * (v[0] * v[0] + v[1] * v[1]))
            .sum::<f64>()
            / n as f64;
        let mut pressure = VirialPressure::new(start.time, start.velocities.clone(), kt, Some(t_e));
        let mut applied = 0;
        assert!(tape.samples.len() > 20, "seed {seed}");
        for (upto, s) in &tape.samples {
            for c in &tape.collisions[applied..*upto] {
                let v = flight.apply(c);
                pressure.collision(c, &v);
            }
            applied = *upto;
            let d = flight.deviation_from(s).unwrap();
            assert!(
                d.position < 1e-9 && d.velocity < 1e-12,
                "seed {seed} t = {}: {d:?}",
                s.time
            );
            assert_eq!(flight.next_event(), s.collisions, "seed {seed}");
            // the folded configuration agrees with the engine's (images too, away from edges)
            let mine = flight.snapshot_at(s.time);
            for k in 0..n {
                let (p, q) = (mine.positions[k], s.positions[k]);
                let [lx, ly] = s.box_size;
                let near_edge = |x: f64, l: f64| x < 1e-9 || x > l - 1e-9;
                if near_edge(q[0], lx) || near_edge(q[1], ly) {
                    continue;
                }
                assert!(
                    (p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9,
                    "seed {seed} disk {k}"
                );
                assert_eq!(mine.images[k], s.images[k], "seed {seed} disk {k}");
            }
        }
        for c in &tape.collisions[applied..] {
            let v = flight.apply(c);
            pressure.collision(c, &v);
        }
        assert!(
            flight
                .deviation_from(&sim.state().snapshot())
                .unwrap()
                .position
                < 1e-9
        );
        // the same accumulator fed by the replay gives the engine's online pressure and Z
        // (up to the kinetic tensor's re-sums at the samples, which the replay does not do)
        let m = online.report(sim.state());
        let p = pressure.summary(sim.state().time(), lx_ly(&start), m.temperature);
        assert_eq!(p.collisions, m.collisions);
        assert_eq!(p.tensor_collisional, m.pressure_tensor_collisional);
        assert!((p.z_virial - m.z_virial).abs() < 1e-12, "seed {seed}");
        let (a, b) = (p.z_virial_stderr.unwrap(), m.z_virial_stderr.unwrap());
        assert!((a - b).abs() < 1e-9 * b, "seed {seed}: {a} vs {b}");
        assert_eq!(p.z_from_collision_rate, m.z_from_collision_rate);
    }
}

fn lx_ly(s: &Snapshot) -> f64 {
    s.box_size[0] * s.box_size[1]
}
