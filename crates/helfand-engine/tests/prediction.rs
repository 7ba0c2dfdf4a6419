//! Collision prediction: the pair formula and two-disk simulations with known answers.

mod common;

use common::Log;
use helfand_engine::{pair_collision_time, EngineOptions, InitialState, Limit, Simulation};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn head_on() {
    // centres 2 apart closing at relative speed 2: contact after (2 - 1)/2
    let t = pair_collision_time([2.0, 0.0], [-2.0, 0.0]);
    assert!(close(t, 0.5, 1e-15), "{t}");
}

#[test]
fn grazing_hits_inside_and_misses_outside_the_diameter() {
    // moving along −x past a disk with impact parameter b: contact at x = √(1 − b²)
    for &b in &[0.0, 0.5, 0.999, 0.999_999] {
        let t = pair_collision_time([3.0, b], [-1.0, 0.0]);
        let expected = 3.0 - (1.0 - b * b).sqrt();
        assert!(close(t, expected, 1e-12), "b = {b}: {t} vs {expected}");
    }
    for &b in &[1.000_001, 1.5] {
        assert_eq!(
            pair_collision_time([3.0, b], [-1.0, 0.0]),
            f64::INFINITY,
            "b = {b}"
        );
    }
}

#[test]
fn receding_and_parallel_pairs_never_collide() {
    assert_eq!(pair_collision_time([2.0, 0.0], [1.0, 0.0]), f64::INFINITY);
    assert_eq!(pair_collision_time([2.0, 0.0], [0.0, 1.0]), f64::INFINITY);
    assert_eq!(pair_collision_time([2.0, 0.0], [0.0, 0.0]), f64::INFINITY);
}

#[test]
fn touching_pairs_collide_now_only_when_approaching() {
    assert_eq!(pair_collision_time([1.0, 0.0], [-1.0, 0.0]), 0.0);
    assert_eq!(pair_collision_time([1.0, 0.0], [1.0, 0.0]), f64::INFINITY);
    // a hair inside σ by round-off, approaching: collide at once rather than miss
    assert_eq!(pair_collision_time([1.0 - 1e-15, 0.0], [-1.0, 0.0]), 0.0);
    // a hair inside, receding (just collided): no repeat collision
    assert_eq!(
        pair_collision_time([1.0 - 1e-15, 0.0], [1.0, 0.0]),
        f64::INFINITY
    );
}

fn two_disks(p: [[f64; 2]; 2], v: [[f64; 2]; 2]) -> Simulation {
    let init = InitialState {
        box_size: [10.0, 10.0],
        positions: p.to_vec(),
        velocities: v.to_vec(),
    };
    Simulation::from_state(&init, EngineOptions::default()).unwrap()
}

#[test]
fn collision_through_the_periodic_boundary() {
    // disk 0 near x = 0 moving −x crosses the edge and meets disk 1 (at rest near x = L)
    let mut sim = two_disks([[0.2, 5.0], [8.5, 5.0]], [[-1.0, 0.0], [0.0, 0.0]]);
    let mut log = Log::default();
    sim.advance(Limit::Collisions(1), None, &mut log).unwrap();
    let c = log.0[0];
    // separation across the edge is 0.2 + 1.5 = 1.7; closing speed 1
    assert!(close(c.time, 0.7, 1e-12), "{c:?}");
    // r_ij points from j to i and is the minimum image
    let sign = if c.i == 0 { 1.0 } else { -1.0 };
    assert!(
        close(c.r_ij[0], sign, 1e-12) && close(c.r_ij[1], 0.0, 1e-12),
        "{c:?}"
    );
    // equal masses, head-on: the velocities are exchanged
    let s = sim.state();
    assert!(close(s.velocity(0)[0], 0.0, 1e-15) && close(s.velocity(1)[0], -1.0, 1e-15));
    // disk 0 went through x = 0: folded back near x = L with image counter −1
    let (folded, image) = s.position(0);
    assert!(close(folded[0], 9.5, 1e-12), "{folded:?}");
    assert_eq!(image, [-1, 0]);
    assert!(close(s.unfolded_position(0)[0], -0.5, 1e-12));
}

#[test]
fn touching_at_time_zero_collides_at_time_zero() {
    let mut sim = two_disks([[4.0, 5.0], [5.0, 5.0]], [[1.0, 0.0], [-1.0, 0.0]]);
    let mut log = Log::default();
    sim.advance(Limit::Collisions(1), None, &mut log).unwrap();
    assert_eq!(log.0[0].time, 0.0);
    assert!(close(sim.state().velocity(0)[0], -1.0, 1e-15));
}

#[test]
fn oblique_collision_changes_velocity_along_the_line_of_centres_only() {
    let mut sim = two_disks([[3.0, 5.0], [5.0, 5.6]], [[1.0, 0.0], [0.0, 0.0]]);
    let mut log = Log::default();
    sim.advance(Limit::Collisions(1), None, &mut log).unwrap();
    let c = log.0[0];
    let r = c.r_ij;
    let cross = r[0] * c.dv_i[1] - r[1] * c.dv_i[0];
    assert!(cross.abs() < 1e-15, "{c:?}");
    let s = sim.state();
    let e: f64 = (0..2)
        .map(|k| {
            let v = s.velocity(k);
            0.5 * (v[0] * v[0] + v[1] * v[1])
        })
        .sum();
    assert!(close(e, 0.5, 1e-15));
    let p = s.momentum();
    assert!(close(p[0], 1.0, 1e-15) && close(p[1], 0.0, 1e-15));
}

#[test]
fn two_disks_in_a_small_box_meet_directly_and_through_the_boundary() {
    // 4 × 4 box: grids of one or two cells per side, where a pair's minimum image flips between
    // events; the disks must meet every 2 time units, alternately head-on and across the edge
    let init = InitialState {
        box_size: [4.0, 4.0],
        positions: vec![[1.0, 2.0], [3.0, 2.0]],
        velocities: vec![[0.5, 0.0], [-0.5, 0.0]],
    };
    for occupancy in [0.1, 0.5, 4.0] {
        let options = EngineOptions {
            cell_occupancy: occupancy,
        };
        let mut sim: Simulation = Simulation::from_state(&init, options).unwrap();
        let mut log = Log::default();
        sim.advance(Limit::Until(50.0), None, &mut log).unwrap();
        assert_eq!(log.0.len(), 25, "occupancy {occupancy}: {:?}", log.0.last());
        for (k, c) in log.0.iter().enumerate() {
            assert!(
                close(c.time, 1.0 + 2.0 * k as f64, 1e-9),
                "occupancy {occupancy}: {c:?}"
            );
            assert!(close(c.r_ij[0].abs(), 1.0, 1e-12), "{c:?}");
        }
    }
}
