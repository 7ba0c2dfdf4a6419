//! Shared helpers: record an engine run in memory (snapshot at the start of the measurement phase
//! plus every collision of that phase), the way a recording would.
#![allow(dead_code)]

use helfand_engine::{
    run, Collision, Lattice, Measure, MeasurementTape, RunPlan, Simulation, Snapshot, SystemConfig,
};

pub struct Recording {
    pub snapshot: Snapshot,
    pub collisions: Vec<Collision>,
    pub end: f64,
}

pub fn record(
    n: usize,
    nu: f64,
    lattice: Lattice,
    seed: u64,
    equilibrate: u64,
    measure: u64,
) -> Recording {
    let config = SystemConfig {
        n,
        nu,
        lattice,
        seed,
        cells: None,
    };
    let mut sim = Simulation::new(&config).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let plan = RunPlan {
        equilibrate_collisions: equilibrate,
        measure: Measure::Collisions(measure),
        sample_dt: None,
    };
    let mut tape = MeasurementTape::new();
    run(&mut sim, &plan, &mut tape).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    Recording {
        snapshot: tape.start.expect("measurement phase"),
        collisions: tape.collisions,
        end: tape.end.expect("the run ended"),
    }
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// A deterministic synthetic stream (no engine, no libm beyond sqrt): `n` disks in a 12 × 12
/// box with LCG velocities of zero total momentum, colliding in random pairs along random
/// contact directions with momentum- and energy-conserving δv; collision k at `time(k)`.
pub fn synthetic(
    seed: u64,
    n: usize,
    count: usize,
    time: impl Fn(usize) -> f64,
) -> (Snapshot, Vec<Collision>) {
    let mut x = seed;
    let mut uniform = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut v: Vec<[f64; 2]> = (0..n).map(|_| [uniform() - 0.5, uniform() - 0.5]).collect();
    let mean = v.iter().fold([0.0, 0.0], |a, w| {
        [a[0] + w[0] / n as f64, a[1] + w[1] / n as f64]
    });
    for w in &mut v {
        w[0] -= mean[0];
        w[1] -= mean[1];
    }
    let snapshot = Snapshot {
        time: 0.0,
        collisions: 0,
        box_size: [12.0, 12.0],
        positions: (0..n)
            .map(|i| [(2.0 * i as f64 + 0.5) % 12.0, (1.0 + i as f64) % 12.0])
            .collect(),
        images: vec![[0, 0]; n],
        velocities: v.clone(),
    };
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let i = (uniform() * n as f64) as usize % n;
        let j = (i + 1 + (uniform() * (n - 1) as f64) as usize % (n - 1)) % n;
        let (a, b) = (uniform() - 0.5, uniform() - 0.5);
        let norm = (a * a + b * b).sqrt().max(1e-3);
        let mut s = [a / norm, b / norm];
        let vij = [v[i][0] - v[j][0], v[i][1] - v[j][1]];
        let mut dot = vij[0] * s[0] + vij[1] * s[1];
        if dot > 0.0 {
            s = [-s[0], -s[1]];
            dot = -dot;
        }
        let dv = [-dot * s[0], -dot * s[1]];
        v[i] = [v[i][0] + dv[0], v[i][1] + dv[1]];
        v[j] = [v[j][0] - dv[0], v[j][1] - dv[1]];
        out.push(Collision {
            time: time(k),
            i: i as u32,
            j: j as u32,
            r_ij: s,
            dv_i: dv,
        });
    }
    (snapshot, out)
}
