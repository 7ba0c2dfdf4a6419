//! Few disks in boxes of 2–6 σ: grids of one, two or three cells per side, where images of the
//! same disk sit in several neighbour cells. No collision may be missed (a missed one shows up
//! as an overlap) and the queues must agree.

mod common;

use common::{ContactChecker, Log};
use helfand_engine::{EngineOptions, InitialState, Limit, ReferenceQueue, SampleClock, Simulation};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;

/// Up to `n` disks placed at random without overlap in an lx × ly box, random velocities.
fn random_state(seed: u64, n: usize, lx: f64, ly: f64) -> InitialState {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut positions: Vec<[f64; 2]> = Vec::new();
    for _ in 0..10_000 {
        if positions.len() == n {
            break;
        }
        let p = [u() * lx, u() * ly];
        let clear = positions.iter().all(|q| {
            let mut dx = p[0] - q[0];
            let mut dy = p[1] - q[1];
            dx -= lx * (dx / lx).round();
            dy -= ly * (dy / ly).round();
            dx * dx + dy * dy > 1.0 + 1e-6
        });
        if clear {
            positions.push(p);
        }
    }
    let velocities = positions.iter().map(|_| [u() - 0.5, u() - 0.5]).collect();
    InitialState {
        box_size: [lx, ly],
        positions,
        velocities,
    }
}

#[test]
fn no_missed_collisions_in_small_boxes() {
    let mut seed = 100;
    for &(lx, ly) in &[(2.2, 2.3), (3.1, 2.5), (3.5, 4.5), (4.2, 6.0), (6.0, 6.0)] {
        for &n in &[2usize, 3, 5] {
            for occupancy in [0.5, 2.0] {
                seed += 1;
                let init = random_state(seed, n, lx, ly);
                if init.positions.len() < 2 {
                    continue;
                }
                let options = EngineOptions {
                    cell_occupancy: occupancy,
                };
                let mut fast: Simulation = Simulation::from_state(&init, options).unwrap();
                let mut checker = ContactChecker::default();
                let mut clock = SampleClock::new(0.0, 0.01);
                fast.advance(Limit::Until(200.0), Some(&mut clock), &mut checker)
                    .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
                let msg = format!("seed {seed}, box {lx} x {ly}, {n} disks, occupancy {occupancy}");
                assert!(
                    checker.closest_pair >= 1.0 - 1e-9,
                    "{msg}: closest pair {}",
                    checker.closest_pair
                );
                assert!(checker.worst_contact_error < 1e-9, "{msg}");
                let e0: f64 = init
                    .velocities
                    .iter()
                    .map(|v| 0.5 * (v[0] * v[0] + v[1] * v[1]))
                    .sum();
                let e1 = fast.state().kinetic_energy();
                assert!(((e1 - e0) / e0).abs() < 1e-12, "{msg}: energy {e0} -> {e1}");
                // the reference queue sees the same events
                let mut a: Simulation = Simulation::from_state(&init, options).unwrap();
                let mut b: Simulation<ReferenceQueue> =
                    Simulation::from_state(&init, options).unwrap();
                let (mut la, mut lb) = (Log::default(), Log::default());
                a.advance(Limit::Until(50.0), None, &mut la).unwrap();
                b.advance(Limit::Until(50.0), None, &mut lb).unwrap();
                assert_eq!(la.0, lb.0, "{msg}");
            }
        }
    }
}
