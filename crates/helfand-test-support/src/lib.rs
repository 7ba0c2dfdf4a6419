//! What the workspace's tests share, written once: [`SplitMix64`], the seeded generator of their
//! random choices (no dependency, the same stream on every platform), and [`synthetic_stream`],
//! a collision stream with exact momentum and energy conservation made without the engine.
//! A dev-dependency only: no library depends on it.
#![deny(missing_docs)]

use helfand_engine::{Collision, Snapshot};

/// SplitMix64 (Steele, Lea & Flood 2014): a seeded 64-bit generator; print the seed on failure.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A number in 0..n (0 for n = 0), by modulo (the bias is irrelevant for tests).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }

    /// A uniform number in (0, 1), never 0 (so its logarithm is finite).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number (Box–Muller, the cosine branch).
    pub fn gauss(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// A deterministic synthetic stream (no engine, no libm beyond sqrt): `n` disks in a 12 × 12
/// box with LCG velocities of zero total momentum, colliding in random pairs along random
/// contact directions with momentum- and energy-conserving δv (approaching pairs only);
/// collision k at `time(k)`. The LCG (not [`SplitMix64`]) because the committed analysis fixture
/// (`crates/helfand-analysis/tests/fixtures/synthetic_analysis.json`) was made with it.
pub fn synthetic_stream(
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
            // the contact is on the other side: approaching pairs only, energy conserved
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
