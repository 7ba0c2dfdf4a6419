//! System configuration and the initial states built from it.

use crate::error::EngineError;
use crate::theory::{NU_MAX, NU_SQUARE_MAX};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Name of the random number generator, recorded with every run so a seed means the same thing
/// forever. `rand_chacha` promises value stability of its streams.
pub const RNG_NAME: &str = "ChaCha20Rng (rand_chacha 0.10), seed_from_u64";

/// The lattice the disks start on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lattice {
    Square,
    Triangular,
}

impl Lattice {
    /// Highest packing fraction a full lattice of this kind reaches.
    pub fn max_packing(self) -> f64 {
        match self {
            Lattice::Square => NU_SQUARE_MAX,
            Lattice::Triangular => NU_MAX,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Lattice::Square => "square",
            Lattice::Triangular => "triangular",
        }
    }
}

impl fmt::Display for Lattice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Lattice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "square" => Ok(Lattice::Square),
            "triangular" => Ok(Lattice::Triangular),
            other => Err(format!(
                "unknown lattice '{other}' (expected square or triangular)"
            )),
        }
    }
}

/// Everything that determines a trajectory: N, ν, lattice and seed (σ = m = k_BT = 1).
#[derive(Debug, Clone, PartialEq)]
pub struct SystemConfig {
    pub n: usize,
    pub nu: f64,
    pub lattice: Lattice,
    pub seed: u64,
}

/// Positions, velocities and box of a state, in reduced units.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    pub box_size: [f64; 2],
    pub positions: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
}

impl SystemConfig {
    /// Checks ranges; the errors name the [`SystemConfig`] field (a command line may add its flag).
    pub fn validate(&self) -> Result<(), EngineError> {
        if self.n < 2 {
            return Err(EngineError::config(
                "n",
                format!("need at least 2 disks, got {}", self.n),
            ));
        }
        if self.n > u32::MAX as usize / 2 {
            return Err(EngineError::config(
                "n",
                format!("{} disks is too many", self.n),
            ));
        }
        if !self.nu.is_finite() || self.nu <= 0.0 {
            return Err(EngineError::config(
                "nu",
                format!(
                    "packing fraction must be a finite number > 0, got {}",
                    self.nu
                ),
            ));
        }
        let limit = self.lattice.max_packing();
        if self.nu >= limit {
            return Err(EngineError::config(
                "nu",
                format!(
                    "{} is not below {:.6}, the limit of a {} lattice",
                    self.nu, limit, self.lattice
                ),
            ));
        }
        Ok(())
    }

    /// Builds the initial state: the first N sites of the smallest near-square lattice grid that
    /// holds N, in a box sized for exactly the requested ν, and Maxwell–Boltzmann velocities with
    /// zero total momentum and kinetic energy exactly N k_BT.
    pub fn initial_state(&self) -> Result<InitialState, EngineError> {
        self.validate()?;
        let n = self.n;
        let (box_size, positions) = match self.lattice {
            Lattice::Square => {
                let cols = (n as f64).sqrt().ceil() as usize;
                let rows = n.div_ceil(cols);
                // N π/4 = ν · (cols a)(rows a)
                let a = (n as f64 * PI / (4.0 * self.nu * (cols * rows) as f64)).sqrt();
                if a <= 1.0 {
                    return Err(self.too_dense(cols * rows));
                }
                let pos = (0..n)
                    .map(|k| [((k % cols) as f64 + 0.5) * a, ((k / cols) as f64 + 0.5) * a])
                    .collect();
                ([cols as f64 * a, rows as f64 * a], pos)
            }
            Lattice::Triangular => {
                let row_height = 3f64.sqrt() / 2.0;
                let cols = (n as f64 * row_height).sqrt().ceil().max(1.0) as usize;
                // an even number of rows keeps the staggering periodic
                let rows = n.div_ceil(cols).next_multiple_of(2);
                let a =
                    (n as f64 * PI / (4.0 * self.nu * row_height * (cols * rows) as f64)).sqrt();
                if a <= 1.0 {
                    return Err(self.too_dense(cols * rows));
                }
                let pos = (0..n)
                    .map(|k| {
                        let (c, r) = (k % cols, k / cols);
                        let shift = if r % 2 == 1 { 0.5 } else { 0.0 };
                        [
                            (c as f64 + 0.25 + shift) * a,
                            (r as f64 + 0.5) * a * row_height,
                        ]
                    })
                    .collect();
                ([cols as f64 * a, rows as f64 * a * row_height], pos)
            }
        };
        if box_size[0].min(box_size[1]) <= 2.0 {
            return Err(EngineError::config(
                "n",
                format!(
                    "{n} disks at nu = {} give a {:.3} x {:.3} box; periodic minimum-image dynamics needs both sides > 2 sigma (use more disks or a lower nu)",
                    self.nu, box_size[0], box_size[1]
                ),
            ));
        }
        let velocities = maxwell_boltzmann(n, self.seed);
        Ok(InitialState {
            box_size,
            positions,
            velocities,
        })
    }

    fn too_dense(&self, sites: usize) -> EngineError {
        EngineError::config(
            "nu",
            format!(
                "{} is too dense for {} disks on a {}-site {} grid (max {:.6})",
                self.nu,
                self.n,
                sites,
                self.lattice,
                self.lattice.max_packing() * self.n as f64 / sites as f64
            ),
        )
    }
}

/// Uniform double in [0, 1) from the top 53 bits; written out so the stream never depends on
/// `rand`'s distribution code.
fn uniform(rng: &mut ChaCha20Rng) -> f64 {
    use rand::Rng;
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Velocities drawn in ± pairs (Box–Muller), so the total momentum is exactly zero; with odd N the
/// last disk starts at rest. Then rescaled so the kinetic energy is N k_BT (2D, k_BT = 1).
fn maxwell_boltzmann(n: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let mut v = vec![[0.0; 2]; n];
    for pair in 0..n / 2 {
        let u1 = 1.0 - uniform(&mut rng); // (0, 1]
        let u2 = uniform(&mut rng);
        let radius = (-2.0 * u1.ln()).sqrt();
        let angle = 2.0 * PI * u2;
        let g = [radius * angle.cos(), radius * angle.sin()];
        v[2 * pair] = g;
        v[2 * pair + 1] = [-g[0], -g[1]];
    }
    let kinetic: f64 = v.iter().map(|w| 0.5 * (w[0] * w[0] + w[1] * w[1])).sum();
    let scale = (n as f64 / kinetic).sqrt();
    for w in &mut v {
        w[0] *= scale;
        w[1] *= scale;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(n: usize, nu: f64, lattice: Lattice) -> SystemConfig {
        SystemConfig {
            n,
            nu,
            lattice,
            seed: 7,
        }
    }

    #[test]
    fn packing_fraction_is_exact_for_awkward_n() {
        for &(n, lattice) in &[
            (2usize, Lattice::Square),
            (7, Lattice::Square),
            (1000, Lattice::Square),
            (3, Lattice::Triangular),
            (1001, Lattice::Triangular),
        ] {
            let nu = 0.02 * (n as f64).ln().max(1.0) / 2.0;
            let s = config(n, nu, lattice).initial_state().unwrap();
            assert_eq!(s.positions.len(), n);
            let got = n as f64 * PI / 4.0 / (s.box_size[0] * s.box_size[1]);
            assert!(
                (got - nu).abs() < 1e-14 * nu,
                "{n} {lattice}: {got} vs {nu}"
            );
        }
    }

    #[test]
    fn velocities_have_zero_momentum_and_unit_temperature() {
        let s = config(1001, 0.3, Lattice::Square).initial_state().unwrap();
        let p = s
            .velocities
            .iter()
            .fold([0.0, 0.0], |a, w| [a[0] + w[0], a[1] + w[1]]);
        assert_eq!(p, [0.0, 0.0]);
        let ke: f64 = s
            .velocities
            .iter()
            .map(|w| 0.5 * (w[0] * w[0] + w[1] * w[1]))
            .sum();
        assert!((ke / 1001.0 - 1.0).abs() < 1e-14);
    }

    #[test]
    fn dense_triangular_start_has_no_overlap() {
        let nu = 0.89;
        let s = config(780, nu, Lattice::Triangular)
            .initial_state()
            .unwrap();
        let [lx, ly] = s.box_size;
        let mut min = f64::INFINITY;
        for (i, a) in s.positions.iter().enumerate() {
            for b in &s.positions[..i] {
                let mut dx = a[0] - b[0];
                let mut dy = a[1] - b[1];
                dx -= lx * (dx / lx).round();
                dy -= ly * (dy / ly).round();
                min = min.min((dx * dx + dy * dy).sqrt());
            }
        }
        assert!(min > 1.0, "closest pair {min}");
    }

    #[test]
    fn limits_are_reported_with_the_field_name() {
        let field = |e: EngineError| match e {
            EngineError::InvalidConfig { field, .. } => field,
            other => panic!("not a config error: {other}"),
        };
        let e = config(100, 0.8, Lattice::Square).validate().unwrap_err();
        assert!(e.to_string().starts_with("invalid nu: "), "{e}");
        assert_eq!(field(e), "nu");
        let e = config(1, 0.1, Lattice::Square).validate().unwrap_err();
        assert!(e.to_string().starts_with("invalid n: "), "{e}");
        let e = config(2, 0.7, Lattice::Square).initial_state().unwrap_err();
        assert!(
            !e.to_string().contains("--"),
            "no CLI flags in engine errors: {e}"
        );
        assert_eq!(field(e), "n");
    }

    #[test]
    fn same_seed_same_velocities_other_seed_other_velocities() {
        let a = config(64, 0.3, Lattice::Square).initial_state().unwrap();
        let b = config(64, 0.3, Lattice::Square).initial_state().unwrap();
        let mut c = config(64, 0.3, Lattice::Square);
        c.seed = 8;
        assert_eq!(a, b);
        assert_ne!(a.velocities, c.initial_state().unwrap().velocities);
    }
}
