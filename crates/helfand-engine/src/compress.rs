//! Compression: an honest dense start from an equilibrated fluid.
//!
//! A lattice start at ν ≳ 0.69 remembers its lattice for a long time (issue 21: at N = 4096,
//! ν = 0.72 a square start and a triangular start give Z = 10.076 ± 0.026 and 9.931 ± 0.009).
//! [`compress`] instead takes any valid state (typically a lattice melted at a fluid density)
//! and shrinks the box to a target ν in small steps while the dynamics runs between them:
//!
//! 1. run the engine for `collisions_per_step` collisions (elastic, energy conserved);
//! 2. bring every disk to the current time and rescale every position and the box by the same
//!    factor f = max(√(ν/ν_target), 1 − `max_strain`) < 1; velocities are kept, so kinetic
//!    energy and momentum are exactly unchanged;
//! 3. the few pairs the rescaling pushed into overlap (those whose gap was below about
//!    `max_strain` σ) are pushed apart symmetrically along their line of centres to a
//!    separation of σ(1 + `gap`), sweeping until no pair overlaps (a displacement of at most
//!    ~`max_strain` σ of a handful of disks, which the next dynamics step forgets);
//! 4. rebuild the engine on the rescaled state and repeat until ν = ν_target.
//!
//! Why the overlap removal: uniform rescaling alone is limited by the closest pair, whose gap
//! shrinks roughly as 1/N (~4e-6 σ at N = 16 384, ν = 0.7): measured, a 4096-disk compression
//! from ν = 0.60 to 0.70 by pure gap-limited rescaling had not finished after a minute, because
//! each step shrank lengths by only that gap. `max_strain` sets the compression rate instead.
//! Lubachevsky–Stillinger growth would grow diameters inside the event loop and needs a
//! different collision rule. The state this returns is compressed, not equilibrated: the caller
//! equilibrates it at ν_target (and checks stationarity) before measuring.

use crate::config::InitialState;
use crate::error::EngineError;
use crate::observer::Observer;
use crate::sim::{Advanced, EngineOptions, Limit, Simulation};

/// How to compress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionPlan {
    /// Packing fraction to reach (must not be below the start's).
    pub target_nu: f64,
    /// Collisions run between two rescalings, per disk (c per disk = c·N/2 collisions).
    pub collisions_per_disk_per_step: f64,
    /// Largest relative shrink of lengths in one step (1 − f ≤ this).
    pub max_strain: f64,
    /// Relative gap left between two disks pushed apart after a rescaling (distance σ(1 + gap)).
    pub gap: f64,
    /// Give up (an error) when the overlaps of one rescaling are not gone after this many
    /// sweeps.
    pub max_sweeps: u32,
    /// Give up (an error) after this many steps.
    pub max_steps: u64,
}

impl CompressionPlan {
    /// Defaults measured to keep a 16 384-disk fluid near equilibrium on its way from ν = 0.60
    /// to 0.74: a step every 0.5 collisions per disk, strain ≤ 1e-3 per step.
    pub fn to(target_nu: f64) -> Self {
        CompressionPlan {
            target_nu,
            collisions_per_disk_per_step: 0.5,
            max_strain: 1e-3,
            gap: 1e-9,
            max_sweeps: 100,
            max_steps: 1_000_000,
        }
    }
}

/// The compressed state and what it took.
#[derive(Debug, Clone, PartialEq)]
pub struct Compressed {
    /// Positions (folded), velocities and box at the target density.
    pub state: InitialState,
    /// Packing fraction of `state` (ν_target to round-off).
    pub nu: f64,
    /// Compression steps taken (each shrinks the box, pushes overlapping pairs apart and runs
    /// collisions).
    pub steps: u64,
    /// Pair overlaps removed over all steps (a pair pushed apart in two sweeps counts twice).
    pub pushes: u64,
    /// Collisions run during the compression (all steps).
    pub collisions: u64,
    /// Simulated time of the compression.
    pub time: f64,
}

/// Compresses `start` to `plan.target_nu` (module docs). The observer sees every collision of
/// every step (each step is a fresh engine, so times restart at 0 in each); when it asks to
/// stop, the compression ends with [`EngineError::Observer`] (an unfinished compression is not
/// a state at the target).
pub fn compress<O: Observer>(
    start: &InitialState,
    plan: &CompressionPlan,
    observer: &mut O,
) -> Result<Compressed, EngineError> {
    let invalid =
        |field: &'static str, reason: String| EngineError::InvalidConfig { field, reason };
    let n = start.positions.len();
    let nu_of = |b: [f64; 2]| n as f64 * std::f64::consts::PI / 4.0 / (b[0] * b[1]);
    let nu_start = nu_of(start.box_size);
    if !(plan.target_nu.is_finite() && plan.target_nu < crate::theory::NU_MAX) {
        return Err(invalid(
            "target_nu",
            format!(
                "{} must be a finite packing fraction below close packing {}",
                plan.target_nu,
                crate::theory::NU_MAX
            ),
        ));
    }
    if plan.target_nu < nu_start * (1.0 - 1e-12) {
        return Err(invalid(
            "target_nu",
            format!(
                "{} is below the start's packing fraction {nu_start}: compression only compresses",
                plan.target_nu
            ),
        ));
    }
    let valid = plan.collisions_per_disk_per_step > 0.0
        && plan.collisions_per_disk_per_step.is_finite()
        && plan.max_strain > 0.0
        && plan.max_strain < 1.0
        && plan.gap >= 0.0
        && plan.gap < 1e-3;
    if !valid {
        return Err(invalid(
            "compression",
            format!(
                "need collisions per step > 0, 0 < max strain < 1 and 0 <= gap < 1e-3 (got {plan:?})"
            ),
        ));
    }
    let per_step = ((plan.collisions_per_disk_per_step * n as f64 / 2.0).round() as u64).max(1);
    let mut state = start.clone();
    let (mut steps, mut pushes, mut collisions, mut time) = (0u64, 0u64, 0u64, 0.0);
    loop {
        let mut sim: Simulation = Simulation::from_state(&state, EngineOptions::default())?;
        let nu = nu_of(state.box_size);
        if nu >= plan.target_nu * (1.0 - 1e-12) {
            return Ok(Compressed {
                state,
                nu,
                steps,
                pushes,
                collisions,
                time,
            });
        }
        if steps == plan.max_steps {
            return Err(invalid(
                "compression",
                format!(
                    "did not reach nu = {} in {steps} steps (at {nu}); allow more steps or a larger strain",
                    plan.target_nu
                ),
            ));
        }
        if sim.advance(Limit::Collisions(per_step), None, observer)? == Advanced::StoppedByObserver
        {
            return Err(EngineError::Observer(
                format!("compression stopped at nu = {nu} after {steps} steps").into(),
            ));
        }
        let s = sim.state();
        collisions += s.collisions();
        time += s.time();
        let to_target = (nu / plan.target_nu).sqrt();
        let snapshot = s.snapshot();
        let box_size = if to_target >= 1.0 - plan.max_strain {
            // exactly the target's box: L' = L √(ν/ν_target), both sides
            [state.box_size[0] * to_target, state.box_size[1] * to_target]
        } else {
            let f = 1.0 - plan.max_strain;
            [state.box_size[0] * f, state.box_size[1] * f]
        };
        let scale = [
            box_size[0] / state.box_size[0],
            box_size[1] / state.box_size[1],
        ];
        let mut positions: Vec<[f64; 2]> = snapshot
            .positions
            .iter()
            .map(|p| [p[0] * scale[0], p[1] * scale[1]])
            .collect();
        pushes += push_apart(&mut positions, box_size, 1.0 + plan.gap, plan.max_sweeps)
            .ok_or_else(|| {
                invalid(
                    "compression",
                    format!(
                        "overlaps after rescaling to nu = {} remain after {} sweeps; use a smaller strain per step",
                        nu_of(box_size),
                        plan.max_sweeps
                    ),
                )
            })?;
        state = InitialState {
            box_size,
            positions,
            velocities: snapshot.velocities,
        };
        steps += 1;
    }
}

/// Pushes every pair closer than `contact` apart, symmetrically along its line of centres, to
/// `contact` (plus a relative 1e-12 so round-off cannot leave it a hair short), sweeping until a
/// sweep finds no such pair; positions are folded back into the box. Returns the number of
/// pushes, or `None` when overlaps remain after `max_sweeps` sweeps. Pairs are found through a
/// cell grid of side ≥ 1.25 `contact` (the displacements are tiny, so a disk that leaves its cell
/// during a sweep is still found from the neighbouring cells) with minimum-image separations
/// (the box is wider than 2σ).
fn push_apart(
    positions: &mut [[f64; 2]],
    box_size: [f64; 2],
    contact: f64,
    max_sweeps: u32,
) -> Option<u64> {
    let n = positions.len();
    let cells = [0, 1].map(|a| ((box_size[a] / (1.25 * contact)).floor() as usize).max(1));
    let target = contact * (1.0 + 1e-12);
    let mut head = vec![u32::MAX; cells[0] * cells[1]];
    let mut next = vec![u32::MAX; n];
    let mut pushes = 0;
    for _ in 0..max_sweeps {
        head.fill(u32::MAX);
        let cell_of = |p: [f64; 2]| {
            [0, 1].map(|a| {
                (((p[a] / box_size[a]) * cells[a] as f64).floor() as isize)
                    .clamp(0, cells[a] as isize - 1) as usize
            })
        };
        for (i, p) in positions.iter().enumerate() {
            let [cx, cy] = cell_of(*p);
            next[i] = head[cy * cells[0] + cx];
            head[cy * cells[0] + cx] = i as u32;
        }
        let mut moved = 0;
        for i in 0..n {
            let [cx, cy] = cell_of(positions[i]);
            let mut neighbours = [usize::MAX; 9];
            let mut count = 0;
            for dy in [-1isize, 0, 1] {
                for dx in [-1isize, 0, 1] {
                    let x = (cx as isize + dx).rem_euclid(cells[0] as isize) as usize;
                    let y = (cy as isize + dy).rem_euclid(cells[1] as isize) as usize;
                    let c = y * cells[0] + x;
                    if !neighbours[..count].contains(&c) {
                        neighbours[count] = c;
                        count += 1;
                    }
                }
            }
            for &c in &neighbours[..count] {
                let mut j = head[c];
                while j != u32::MAX {
                    let k = j as usize;
                    j = next[k];
                    if k <= i {
                        continue;
                    }
                    let mut r = [
                        positions[i][0] - positions[k][0],
                        positions[i][1] - positions[k][1],
                    ];
                    for a in 0..2 {
                        r[a] -= box_size[a] * (r[a] / box_size[a]).round();
                    }
                    let d = (r[0] * r[0] + r[1] * r[1]).sqrt();
                    if d < contact && d > 0.0 {
                        let shift = 0.5 * (target - d) / d;
                        for a in 0..2 {
                            positions[i][a] += shift * r[a];
                            positions[k][a] -= shift * r[a];
                        }
                        moved += 1;
                    }
                }
            }
        }
        for p in positions.iter_mut() {
            for a in 0..2 {
                p[a] = p[a].rem_euclid(box_size[a]);
                if p[a] >= box_size[a] {
                    p[a] = 0.0; // −tiny + L rounds to L
                }
            }
        }
        pushes += moved;
        if moved == 0 {
            return Some(pushes);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::push_apart;

    #[test]
    fn an_overlapping_pair_is_pushed_to_contact_symmetrically() {
        let mut p = vec![[5.0, 5.0], [5.6, 5.0], [1.0, 1.0]];
        assert_eq!(push_apart(&mut p, [10.0, 10.0], 1.0, 10), Some(1));
        let d = p[1][0] - p[0][0];
        assert!((d - 1.0).abs() < 1e-11 && d >= 1.0, "separation {d}");
        assert!(
            (p[0][0] + p[1][0] - 10.6).abs() < 1e-12,
            "centre moved: {p:?}"
        );
        assert_eq!(p[2], [1.0, 1.0]);
    }

    #[test]
    fn a_pair_across_the_periodic_edge_is_pushed_through_it() {
        let mut p = vec![[0.1, 3.0], [9.7, 3.0]];
        assert_eq!(push_apart(&mut p, [10.0, 10.0], 1.0, 10), Some(1));
        let dx = (p[0][0] - p[1][0]).rem_euclid(10.0);
        assert!((dx - 1.0).abs() < 1e-11, "{p:?}");
        assert!(p.iter().all(|q| (0.0..10.0).contains(&q[0])), "{p:?}");
    }

    #[test]
    fn more_disks_than_fit_are_refused_not_looped_on() {
        // 9 disks in a 2.5 x 2.5 box: ν = 1.13 > close packing, so overlaps can never all go
        let mut p: Vec<[f64; 2]> = (0..9)
            .map(|k| [0.8 * (k % 3) as f64 + 0.1, 0.8 * (k / 3) as f64 + 0.1])
            .collect();
        assert_eq!(push_apart(&mut p, [2.5, 2.5], 1.0, 50), None);
    }
}
