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

/// The lattice the disks start on. Serialized by its [`Lattice::name`] ("square", "triangular").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lattice {
    /// A square lattice, up to ν = π/4 (disks touching along both axes).
    Square,
    /// A triangular lattice (the close-packed crystal), up to ν = π/(2√3).
    Triangular,
}

/// Lowest packing fraction simulated: a dilute gas is valid physics, but collisions are predicted
/// across cells whose side grows as 1/√ν, where the discriminant b² − v²(r² − σ²) loses digits
/// to cancellation (and times grow as 1/ν). Measured (`simulate --n 400 --collisions-per-disk
/// 50`, seeds 1–6): ν = 1e-5 and 1e-6 run, ν = 3e-7 stops every time with an overlap of
/// 1.0–1.5e-9 σ, just over the 1e-9 σ tolerance; since that error grows as 1/ν, 1e-6 keeps a
/// margin of about 3.
/// (A cancellation-free form, v²σ² − (r × v)², would lower it, but changes every predicted
/// time in its last bits and so every recorded fixture.)
pub const MIN_PACKING: f64 = 1e-6;

impl Lattice {
    /// Highest packing fraction a full lattice of this kind reaches.
    pub fn max_packing(self) -> f64 {
        match self {
            Lattice::Square => NU_SQUARE_MAX,
            Lattice::Triangular => NU_MAX,
        }
    }

    /// The lattice's name on the command line and in files ("square", "triangular").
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

/// Everything that determines a trajectory: N, ν, lattice, seed and, for a triangular start,
/// optionally the lattice cells (σ = m = k_BT = 1).
#[derive(Debug, Clone, PartialEq)]
pub struct SystemConfig {
    /// Number of disks N.
    pub n: usize,
    /// Packing fraction ν = N π σ² / (4 L_x L_y); the box is sized for it.
    pub nu: f64,
    /// The lattice the disks start on.
    pub lattice: Lattice,
    /// Seed of the initial velocities ([`RNG_NAME`]).
    pub seed: u64,
    /// Triangular start only: `[columns, rows]` of the crystal, instead of the most nearly square
    /// choice of [`triangular_cells`]. `columns · rows` must be N and `rows` even.
    pub cells: Option<[usize; 2]>,
}

/// Widest box aspect ratio L_x/L_y (or L_y/L_x) a triangular start may choose by itself. A
/// strip thinner than half its length makes the shorter side the one that limits the minimum
/// image and the longest sound wavelength, so finite-size effects turn anisotropic and the two
/// shear components (averaged as if equivalent) stop being so; within a factor 2 every N with a
/// good factorisation is close to a square start's box.
pub const MAX_TRIANGULAR_ASPECT: f64 = 2.0;

/// Height of a row of the triangular lattice, √3/2, in units of the lattice spacing a.
fn row_height() -> f64 {
    3f64.sqrt() / 2.0
}

/// Aspect ratio L_x/L_y of a triangular crystal of `columns × rows` cells.
pub fn triangular_aspect([columns, rows]: [usize; 2]) -> f64 {
    columns as f64 / (rows as f64 * row_height())
}

/// The cells `[columns, rows]` a triangular start of N disks uses: columns · rows = N, rows even
/// (so the staggered rows close across the periodic edge), and the box L_x = columns · a,
/// L_y = rows · a √3/2 as nearly square as possible (smallest |ln(L_x/L_y)|, ties to fewer rows).
/// `None` when no factorisation has an aspect ratio within [1/[`MAX_TRIANGULAR_ASPECT`],
/// [`MAX_TRIANGULAR_ASPECT`]] (odd N, primes times two, …).
pub fn triangular_cells(n: usize) -> Option<[usize; 2]> {
    // divisor pairs (d, N/d) with d ≤ √N: O(√N)
    (1..)
        .take_while(|d| d * d <= n)
        .filter(|d| n % d == 0)
        .flat_map(|d| [d, n / d])
        .filter(|rows| rows % 2 == 0)
        .map(|rows| [n / rows, rows])
        .filter(|&cells| triangular_aspect(cells).ln().abs() <= MAX_TRIANGULAR_ASPECT.ln())
        .min_by(|&a, &b| {
            let (a, b) = (
                triangular_aspect(a).ln().abs(),
                triangular_aspect(b).ln().abs(),
            );
            a.total_cmp(&b)
        })
}

/// The nearest disk numbers below and above `n` (if any) that [`triangular_cells`] accepts.
pub fn nearest_triangular_n(n: usize) -> (Option<usize>, Option<usize>) {
    let below = (2..n).rev().find(|&m| triangular_cells(m).is_some());
    let above = (n + 1..).find(|&m| triangular_cells(m).is_some());
    (below, above)
}

/// Positions, velocities and box of a state, in reduced units.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// Disk centres, folded into the box, σ.
    pub positions: Vec<[f64; 2]>,
    /// Disk velocities, in units of √(k_BT/m).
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
        if self.nu < MIN_PACKING {
            return Err(EngineError::config(
                "nu",
                format!(
                    "{:?} is below {MIN_PACKING:?}, the most dilute state this engine simulates \
                     within its 1e-9 sigma overlap tolerance (the round-off of collision times \
                     predicted across its cells grows as 1/nu: at nu = 3e-7 disks 'overlap' by \
                     1.2e-9 sigma)",
                    self.nu
                ),
            ));
        }
        if let Some([columns, rows]) = self.cells {
            if self.lattice != Lattice::Triangular {
                return Err(EngineError::config(
                    "cells",
                    format!(
                        "only a triangular start takes cells, not a {} one",
                        self.lattice
                    ),
                ));
            }
            if columns.checked_mul(rows) != Some(self.n) || rows % 2 != 0 {
                return Err(EngineError::config(
                    "cells",
                    format!(
                        "{columns}:{rows} needs columns x rows = N = {} and an even number of rows (so the stagger closes across the periodic edge)",
                        self.n
                    ),
                ));
            }
        }
        let limit = self.lattice.max_packing();
        if self.nu >= limit {
            return Err(EngineError::config(
                "nu",
                format!(
                    // Debug: 1e300 prints as 1e300, not as 301 digits
                    "{:?} is not below {}, the limit of a {} lattice",
                    self.nu, limit, self.lattice
                ),
            ));
        }
        Ok(())
    }

    /// Builds the initial state and Maxwell–Boltzmann velocities with zero total momentum and
    /// kinetic energy exactly N k_BT, in a box sized for exactly the requested ν.
    ///
    /// Square start: the first N sites of the smallest near-square grid that holds N.
    /// Triangular start: a perfect crystal that fits its box, `columns × rows` sites
    /// ([`SystemConfig::cells`] or else [`triangular_cells`]) in L_x = columns · a,
    /// L_y = rows · a √3/2, so every nearest-neighbour distance is a = √(ν_cp/ν), across the
    /// periodic edges too.
    pub fn initial_state(&self) -> Result<InitialState, EngineError> {
        let (box_size, a, cols) = self.geometry()?;
        let n = self.n;
        let positions = match self.lattice {
            Lattice::Square => (0..n)
                .map(|k| [((k % cols) as f64 + 0.5) * a, ((k / cols) as f64 + 0.5) * a])
                .collect(),
            Lattice::Triangular => (0..n)
                .map(|k| {
                    let (c, r) = (k % cols, k / cols);
                    let shift = if r % 2 == 1 { 0.5 } else { 0.0 };
                    [
                        (c as f64 + 0.25 + shift) * a,
                        (r as f64 + 0.5) * a * row_height(),
                    ]
                })
                .collect(),
        };
        let velocities = maxwell_boltzmann(n, self.seed);
        Ok(InitialState {
            box_size,
            positions,
            velocities,
        })
    }

    /// The box of the initial state, without building the state (checks what
    /// [`initial_state`](Self::initial_state) checks).
    pub fn box_size(&self) -> Result<[f64; 2], EngineError> {
        Ok(self.geometry()?.0)
    }

    /// Box, lattice spacing a and columns of the start lattice.
    fn geometry(&self) -> Result<([f64; 2], f64, usize), EngineError> {
        self.validate()?;
        let n = self.n;
        let (box_size, a, cols) = match self.lattice {
            Lattice::Square => {
                let cols = (n as f64).sqrt().ceil() as usize;
                let rows = n.div_ceil(cols);
                // N π/4 = ν · (cols a)(rows a)
                let a = (n as f64 * PI / (4.0 * self.nu * (cols * rows) as f64)).sqrt();
                if a <= 1.0 {
                    return Err(self.too_dense(cols * rows));
                }
                ([cols as f64 * a, rows as f64 * a], a, cols)
            }
            Lattice::Triangular => {
                let [cols, rows] = match self.cells {
                    Some(cells) => cells,
                    None => triangular_cells(n).ok_or_else(|| self.no_triangular_fit())?,
                };
                // N π/4 = ν · (cols a)(rows a √3/2) with cols · rows = N
                let a =
                    (n as f64 * PI / (4.0 * self.nu * row_height() * (cols * rows) as f64)).sqrt();
                if a <= 1.0 {
                    return Err(self.too_dense(cols * rows));
                }
                ([cols as f64 * a, rows as f64 * a * row_height()], a, cols)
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
        Ok((box_size, a, cols))
    }

    fn no_triangular_fit(&self) -> EngineError {
        // only numbers that this nu accepts too (at nu = 0.5, N = 3 suggested N = 2, whose box
        // is then too small)
        let fits = |m: usize| {
            triangular_cells(m).is_some()
                && SystemConfig {
                    n: m,
                    cells: None,
                    ..self.clone()
                }
                .box_size()
                .is_ok()
        };
        let below = (2..self.n).rev().find(|&m| fits(m));
        let above = (self.n + 1..=self.n.saturating_mul(4).max(64)).find(|&m| fits(m));
        let nearby: Vec<String> = below
            .into_iter()
            .chain(above)
            .map(|m| m.to_string())
            .collect();
        EngineError::config(
            "n",
            format!(
                "{} disks make no triangular crystal with an even number of rows and a box aspect ratio within 1/{MAX_TRIANGULAR_ASPECT} to {MAX_TRIANGULAR_ASPECT}; use N = {}, or give the cells explicitly (cells NX:NY, NX x NY = N, NY even)",
                self.n,
                nearby.join(" or ")
            ),
        )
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
/// last disk starts at rest. Then rescaled so the kinetic energy is N k_BT (2D, k_BT = 1). The
/// velocities of every initial state; also a branch's fresh velocities (`simulate --resume
/// --branch-seed`).
pub fn maxwell_boltzmann(n: usize, seed: u64) -> Vec<[f64; 2]> {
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
            cells: None,
        }
    }

    #[test]
    fn packing_fraction_is_exact_for_awkward_n() {
        for &(n, lattice) in &[
            (2usize, Lattice::Square),
            (7, Lattice::Square),
            (1000, Lattice::Square),
            (6, Lattice::Triangular),
            (1020, Lattice::Triangular),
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

    /// Minimum-image distance in a periodic box.
    fn distance(a: [f64; 2], b: [f64; 2], [lx, ly]: [f64; 2]) -> f64 {
        let mut dx = a[0] - b[0];
        let mut dy = a[1] - b[1];
        dx -= lx * (dx / lx).round();
        dy -= ly * (dy / ly).round();
        (dx * dx + dy * dy).sqrt()
    }

    /// Every disk of a perfect periodic triangular crystal has six neighbours at exactly a and
    /// none closer than a√3 otherwise; checked over all minimum-image pairs, so a defect at the
    /// periodic seam (a short or long bond across an edge) would show.
    fn assert_perfect_crystal(s: &InitialState, nu: f64, what: &str) {
        let n = s.positions.len();
        let a = (NU_MAX / nu).sqrt();
        let mut neighbours = vec![0usize; n];
        for i in 0..n {
            for j in 0..i {
                let r = distance(s.positions[i], s.positions[j], s.box_size);
                if (r - a).abs() < 1e-9 * a {
                    neighbours[i] += 1;
                    neighbours[j] += 1;
                } else {
                    assert!(
                        r > 3f64.sqrt() * a - 1e-9,
                        "{what}: disks {i}, {j} at {r}, a = {a}"
                    );
                }
            }
        }
        assert!(
            neighbours.iter().all(|&k| k == 6),
            "{what}: neighbour counts {:?}",
            neighbours
                .iter()
                .filter(|&&k| k != 6)
                .take(5)
                .collect::<Vec<_>>()
        );
        let got = n as f64 * PI / 4.0 / (s.box_size[0] * s.box_size[1]);
        assert!((got - nu).abs() < 1e-14 * nu, "{what}: nu {got} vs {nu}");
    }

    #[test]
    fn triangular_start_is_a_crystal_that_fits_its_box() {
        for (n, nu) in [
            (100, 0.85),
            (780, 0.89),
            (1000, 0.8),
            (1020, 0.7),
            (4096, 0.85),
        ] {
            let s = config(n, nu, Lattice::Triangular).initial_state().unwrap();
            let [cols, rows] = triangular_cells(n).unwrap();
            assert_eq!((cols * rows, rows % 2), (n, 0));
            let aspect = s.box_size[0] / s.box_size[1];
            assert!((aspect / triangular_aspect([cols, rows]) - 1.0).abs() < 1e-12);
            assert!((0.5..=2.0).contains(&aspect), "N = {n}: aspect {aspect}");
            assert_perfect_crystal(&s, nu, &format!("N = {n}, nu = {nu}"));
        }
        // the most nearly square factorisation, not just any that fits
        assert_eq!(triangular_cells(4096), Some([64, 64]));
        assert_eq!(triangular_cells(1000), Some([25, 40]));
        assert_eq!(triangular_cells(780), Some([26, 30]));
    }

    #[test]
    fn explicit_cells_may_have_any_aspect_and_are_checked() {
        let mut c = config(1000, 0.85, Lattice::Triangular);
        c.cells = Some([100, 10]);
        let s = c.initial_state().unwrap();
        assert!(s.box_size[0] / s.box_size[1] > 10.0);
        assert_perfect_crystal(&s, 0.85, "100:10");
        let field = |c: &SystemConfig| match c.initial_state().unwrap_err() {
            EngineError::InvalidConfig { field, reason } => (field, reason),
            other => panic!("not a config error: {other}"),
        };
        c.cells = Some([200, 5]);
        let (f, reason) = field(&c);
        assert_eq!(f, "cells");
        assert!(reason.contains("even number of rows"), "{reason}");
        c.cells = Some([10, 10]);
        assert_eq!(field(&c).0, "cells");
        let mut square = config(1000, 0.5, Lattice::Square);
        square.cells = Some([25, 40]);
        assert_eq!(field(&square).0, "cells");
    }

    #[test]
    fn n_without_a_good_crystal_names_nearby_n_that_have_one() {
        for n in [1_000_003usize, 1009, 4097, 2 * 4099] {
            assert_eq!(triangular_cells(n), None, "{n}");
            let (below, above) = nearest_triangular_n(n);
            let (below, above) = (below.unwrap(), above.unwrap());
            assert!(triangular_cells(below).is_some() && triangular_cells(above).is_some());
            assert!((below + 1..n)
                .chain(n + 1..above)
                .all(|m| triangular_cells(m).is_none()));
            let e = config(n, 0.8, Lattice::Triangular)
                .initial_state()
                .unwrap_err();
            let msg = e.to_string();
            assert!(msg.starts_with("invalid n: "), "{msg}");
            assert!(
                msg.contains(&format!("N = {below} or {above}")) && msg.contains("cells NX:NY"),
                "{msg}"
            );
        }
        assert_eq!(nearest_triangular_n(4097), (Some(4096), Some(4100)));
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
