//! Free flight between recorded collisions: the one replay state shared by the recording
//! verifier, the analysis replay and anything that needs configurations at arbitrary times
//! (structure analysis, viewers).
//!
//! Each disk lives on its own clock (a delayed state): its unfolded position is stored at the
//! time of its last collision, and only the two disks of a collision are advanced, so applying
//! a collision costs O(1) whatever N is. Any time ≥ the last applied event can then be
//! evaluated lazily.

use crate::moments::PairVelocities;
use crate::observer::Collision;
use crate::state::Snapshot;

/// A snapshot that cannot start a replay.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid snapshot: {reason}")]
pub struct SnapshotError {
    /// What is wrong with the snapshot (array lengths, the box, a non-finite time, position or
    /// velocity).
    pub reason: String,
}

impl SnapshotError {
    fn new(reason: impl Into<String>) -> Self {
        SnapshotError {
            reason: reason.into(),
        }
    }
}

impl Snapshot {
    /// Unfolded position of disk `k`: folded + image · L.
    #[inline]
    pub fn unfolded_position(&self, k: usize) -> [f64; 2] {
        let p = self.positions[k];
        let im = self.images[k];
        [
            p[0] + im[0] as f64 * self.box_size[0],
            p[1] + im[1] as f64 * self.box_size[1],
        ]
    }
}

/// One disk in free flight: its unfolded position at its own clock `t`, and its velocity.
/// Kept as one 40-byte record (array of structures): a collision touches two disks, and the
/// replay reads all five fields of each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightDisk {
    /// Unfolded x at the disk's clock `t`, σ.
    pub x: f64,
    /// Unfolded y at the disk's clock `t`, σ.
    pub y: f64,
    /// Velocity, x component.
    pub vx: f64,
    /// Velocity, y component.
    pub vy: f64,
    /// The disk's own clock: the time its position was last brought up to (its last collision, or
    /// the snapshot).
    pub t: f64,
}

impl FlightDisk {
    /// Unfolded position at time `t` (≥ the disk's clock for a physical answer).
    #[inline(always)]
    pub fn position_at(&self, t: f64) -> [f64; 2] {
        let dt = t - self.t;
        [self.x + self.vx * dt, self.y + self.vy * dt]
    }

    /// [vx, vy].
    #[inline(always)]
    pub fn velocity(&self) -> [f64; 2] {
        [self.vx, self.vy]
    }

    /// Advances to time `t` and adds `dv` to the velocity; returns the velocity before and after.
    #[inline(always)]
    fn kick(&mut self, t: f64, dv: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let dt = t - self.t;
        self.x += self.vx * dt;
        self.y += self.vy * dt;
        self.t = t;
        let u = [self.vx, self.vy];
        self.vx = u[0] + dv[0];
        self.vy = u[1] + dv[1];
        (u, [self.vx, self.vy])
    }
}

/// The largest differences between a replayed state and a snapshot, and the disks they belong to.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Deviation {
    /// Largest |Δ| of an unfolded position coordinate.
    pub position: f64,
    /// The disk with the largest position difference.
    pub position_disk: usize,
    /// Largest |Δ| of a velocity component.
    pub velocity: f64,
    /// The disk with the largest velocity difference.
    pub velocity_disk: usize,
}

/// N disks in free flight from a snapshot, advanced collision by collision.
///
/// ```
/// use helfand_engine::{Collision, FreeFlight, Snapshot};
/// let s = Snapshot {
///     time: 0.0,
///     collisions: 0,
///     box_size: [10.0, 10.0],
///     positions: vec![[1.0, 5.0], [3.0, 5.0]],
///     images: vec![[0, 0], [0, 0]],
///     velocities: vec![[1.0, 0.0], [-1.0, 0.0]],
/// };
/// let mut flight = FreeFlight::from_snapshot(&s).unwrap();
/// // head-on at t = 0.5: r_ij = r_i − r_j = (−1, 0), the velocities swap
/// let c = Collision { time: 0.5, i: 0, j: 1, r_ij: [-1.0, 0.0], dv_i: [-2.0, 0.0] };
/// let v = flight.apply(&c);
/// assert_eq!(v.after, [[-1.0, 0.0], [1.0, 0.0]]);
/// assert_eq!(flight.unfolded_position(0, 1.0), [1.0, 5.0]);
/// // folded positions and images at any later time: x = 1.5 − 11 = −9.5 is 0.5 in image −1
/// let later = flight.snapshot_at(11.5);
/// assert_eq!((later.positions[0], later.images[0]), ([0.5, 5.0], [-1, 0]));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FreeFlight {
    box_size: [f64; 2],
    time: f64,
    next_event: u64,
    disks: Vec<FlightDisk>,
}

impl FreeFlight {
    /// Starts at the snapshot's time from its unfolded positions (folded + image · L).
    pub fn from_snapshot(s: &Snapshot) -> Result<Self, SnapshotError> {
        let n = s.positions.len();
        if s.velocities.len() != n || s.images.len() != n {
            return Err(SnapshotError::new(format!(
                "need a position, image and velocity for every disk ({} / {} / {})",
                n,
                s.images.len(),
                s.velocities.len()
            )));
        }
        let [lx, ly] = s.box_size;
        if !(lx > 0.0 && ly > 0.0 && lx.is_finite() && ly.is_finite()) {
            return Err(SnapshotError::new(format!(
                "box {:?} is not positive and finite",
                s.box_size
            )));
        }
        if !s.time.is_finite() {
            return Err(SnapshotError::new("time is not finite"));
        }
        let mut disks = Vec::with_capacity(n);
        for k in 0..n {
            let [x, y] = s.unfolded_position(k);
            let [vx, vy] = s.velocities[k];
            if ![x, y, vx, vy].iter().all(|c| c.is_finite()) {
                return Err(SnapshotError::new(format!(
                    "disk {k} has a non-finite position or velocity"
                )));
            }
            disks.push(FlightDisk {
                x,
                y,
                vx,
                vy,
                t: s.time,
            });
        }
        Ok(FreeFlight {
            box_size: s.box_size,
            time: s.time,
            next_event: s.collisions,
            disks,
        })
    }

    /// Number of disks.
    pub fn n(&self) -> usize {
        self.disks.len()
    }

    /// Box side lengths [L_x, L_y], σ (the snapshot's).
    pub fn box_size(&self) -> [f64; 2] {
        self.box_size
    }

    /// Time of the last collision applied (the snapshot's before any).
    #[inline(always)]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Index of the next collision event of the run (the snapshot's count plus those applied).
    pub fn next_event(&self) -> u64 {
        self.next_event
    }

    /// The disks, each at its own clock.
    #[inline(always)]
    pub fn disks(&self) -> &[FlightDisk] {
        &self.disks
    }

    /// Velocity of disk `k` now.
    pub fn velocity(&self, k: usize) -> [f64; 2] {
        self.disks[k].velocity()
    }

    /// Every velocity, in disk order.
    pub fn velocities(&self) -> impl ExactSizeIterator<Item = [f64; 2]> + '_ {
        self.disks.iter().map(FlightDisk::velocity)
    }

    /// Unfolded position of disk `k` at time `t` ≥ [`time`](Self::time).
    pub fn unfolded_position(&self, k: usize, t: f64) -> [f64; 2] {
        self.disks[k].position_at(t)
    }

    /// Every unfolded position at time `t` ≥ [`time`](Self::time).
    pub fn unfolded_positions(&self, t: f64) -> Vec<[f64; 2]> {
        self.disks.iter().map(|d| d.position_at(t)).collect()
    }

    /// Every position at time `t` ≥ [`time`](Self::time), folded into [0, L).
    pub fn folded_positions(&self, t: f64) -> Vec<[f64; 2]> {
        self.disks
            .iter()
            .map(|d| {
                let [x, y] = d.position_at(t);
                [fold(x, self.box_size[0]).0, fold(y, self.box_size[1]).0]
            })
            .collect()
    }

    /// The full state at time `t` ≥ [`time`](Self::time) as a [`Snapshot`]: positions folded
    /// into [0, L) with their image counters (unfolded = folded + image · L).
    pub fn snapshot_at(&self, t: f64) -> Snapshot {
        let mut positions = Vec::with_capacity(self.n());
        let mut images = Vec::with_capacity(self.n());
        for d in &self.disks {
            let [x, y] = d.position_at(t);
            let (fx, ix) = fold(x, self.box_size[0]);
            let (fy, iy) = fold(y, self.box_size[1]);
            positions.push([fx, fy]);
            images.push([ix, iy]);
        }
        Snapshot {
            time: t,
            collisions: self.next_event,
            box_size: self.box_size,
            positions,
            images,
            velocities: self.velocities().collect(),
        }
    }

    /// Applies one collision: advances disks i and j to its time and changes their velocities by
    /// ±δv_i. Returns the pair's velocities before and after. The caller checks the event
    /// (distinct disks < N, time ≥ both disks' clocks); an index ≥ N panics.
    #[inline]
    pub fn apply(&mut self, c: &Collision) -> PairVelocities {
        let t = c.time;
        let [dvx, dvy] = c.dv_i;
        // x + (−d) is x − d exactly, so j's change is applied as the negated impulse
        let (ui, vi) = self.disks[c.i as usize].kick(t, [dvx, dvy]);
        let (uj, vj) = self.disks[c.j as usize].kick(t, [-dvx, -dvy]);
        self.time = t;
        self.next_event += 1;
        PairVelocities {
            before: [ui, uj],
            after: [vi, vj],
        }
    }

    /// How far this state is from a later snapshot of the same run (taken after every collision
    /// applied so far and before the next): the largest |Δ| of an unfolded position coordinate
    /// and of a velocity component, with their disks. Round-off only for a faithful replay.
    pub fn deviation_from(&self, s: &Snapshot) -> Result<Deviation, SnapshotError> {
        let n = self.n();
        if s.positions.len() != n || s.velocities.len() != n || s.images.len() != n {
            return Err(SnapshotError::new(format!(
                "snapshot has {} disks, replay {}",
                s.positions.len(),
                n
            )));
        }
        let mut dev = Deviation::default();
        for (k, d) in self.disks.iter().enumerate() {
            let p = d.position_at(s.time);
            let q = s.unfolded_position(k);
            let dp = largest_difference(p, q);
            if dp > dev.position {
                dev.position = dp;
                dev.position_disk = k;
            }
            let v = s.velocities[k];
            let dv = largest_difference([d.vx, d.vy], v);
            if dv > dev.velocity {
                dev.velocity = dv;
                dev.velocity_disk = k;
            }
        }
        Ok(dev)
    }
}

/// The larger |Δ| of two components; infinite if either is NaN (`f64::max` would drop a NaN,
/// and a snapshot with a NaN coordinate must not pass as agreeing).
fn largest_difference(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = ((a[0] - b[0]).abs(), (a[1] - b[1]).abs());
    if dx.is_nan() || dy.is_nan() {
        f64::INFINITY
    } else {
        dx.max(dy)
    }
}

/// A coordinate folded into [0, l) and its image counter.
fn fold(x: f64, l: f64) -> (f64, i32) {
    let image = (x / l).floor();
    let mut folded = x - image * l;
    let mut image = image as i32;
    // round-off can put x − image·l at l or just below 0
    if folded >= l {
        folded -= l;
        image += 1;
    } else if folded < 0.0 {
        folded += l;
        image -= 1;
    }
    (folded, image)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collision(time: f64, i: u32, j: u32, r_ij: [f64; 2], dv_i: [f64; 2]) -> Collision {
        Collision {
            time,
            i,
            j,
            r_ij,
            dv_i,
        }
    }

    fn two_disks() -> Snapshot {
        Snapshot {
            time: 2.0,
            collisions: 7,
            box_size: [4.0, 3.0],
            positions: vec![[0.5, 1.0], [3.5, 2.0]],
            images: vec![[1, 0], [0, -2]],
            velocities: vec![[0.3, -0.2], [-0.1, 0.4]],
        }
    }

    #[test]
    fn unfolded_positions_start_from_folded_plus_images() {
        let f = FreeFlight::from_snapshot(&two_disks()).unwrap();
        assert_eq!(f.unfolded_position(0, 2.0), [4.5, 1.0]);
        assert_eq!(f.unfolded_position(1, 2.0), [3.5, -4.0]);
        assert_eq!(f.next_event(), 7);
        // free flight: x(t) = x(t0) + v (t − t0)
        let p = f.unfolded_position(0, 4.0);
        assert!((p[0] - 5.1).abs() < 1e-15 && (p[1] - 0.6).abs() < 1e-15);
    }

    #[test]
    fn snapshot_at_folds_into_the_box_and_round_trips() {
        let mut f = FreeFlight::from_snapshot(&two_disks()).unwrap();
        f.apply(&collision(3.0, 1, 0, [0.6, 0.8], [0.06, 0.08]));
        let s = f.snapshot_at(17.25);
        assert_eq!(s.collisions, 8);
        assert_eq!(s.positions, f.folded_positions(17.25));
        for k in 0..2 {
            let p = s.positions[k];
            assert!(
                p[0] >= 0.0 && p[0] < 4.0 && p[1] >= 0.0 && p[1] < 3.0,
                "{p:?}"
            );
            let u = f.unfolded_position(k, 17.25);
            let q = s.unfolded_position(k);
            assert!((u[0] - q[0]).abs() < 1e-12 && (u[1] - q[1]).abs() < 1e-12);
        }
        // a replay started from it agrees with the original
        let g = FreeFlight::from_snapshot(&s).unwrap();
        assert!(f.deviation_from(&s).unwrap().position < 1e-12);
        assert_eq!(
            g.velocities().collect::<Vec<_>>(),
            f.velocities().collect::<Vec<_>>()
        );
    }

    #[test]
    fn apply_moves_only_the_pair_and_conserves_momentum() {
        let mut f = FreeFlight::from_snapshot(&two_disks()).unwrap();
        let before: [f64; 2] = f
            .velocities()
            .fold([0.0; 2], |s, v| [s[0] + v[0], s[1] + v[1]]);
        let v = f.apply(&collision(2.5, 0, 1, [1.0, 0.0], [0.4, 0.0]));
        assert_eq!(v.before, [[0.3, -0.2], [-0.1, 0.4]]);
        assert_eq!(v.after[0], [0.3 + 0.4, -0.2]);
        assert_eq!(f.disks()[0].t, 2.5);
        let after: [f64; 2] = f
            .velocities()
            .fold([0.0; 2], |s, v| [s[0] + v[0], s[1] + v[1]]);
        assert!((after[0] - before[0]).abs() < 1e-15 && (after[1] - before[1]).abs() < 1e-15);
        assert_eq!(f.time(), 2.5);
    }

    #[test]
    fn deviation_names_the_worst_disk_and_bad_snapshots_are_refused() {
        let s = two_disks();
        let f = FreeFlight::from_snapshot(&s).unwrap();
        let mut later = s.clone();
        later.velocities[1][0] += 1e-6;
        later.positions[0][1] += 2e-6;
        let d = f.deviation_from(&later).unwrap();
        assert_eq!((d.velocity_disk, d.position_disk), (1, 0));
        assert!((d.velocity - 1e-6).abs() < 1e-12 && (d.position - 2e-6).abs() < 1e-12);
        let mut bad = s.clone();
        bad.velocities[0][0] = f64::NAN;
        let e = FreeFlight::from_snapshot(&bad).unwrap_err();
        assert!(e.to_string().contains("disk 0"), "{e}");
        // a NaN in a later snapshot is the largest deviation, not none
        let mut nan = s.clone();
        nan.positions[1][0] = f64::NAN;
        nan.velocities[0][1] = f64::NAN;
        let d = f.deviation_from(&nan).unwrap();
        assert_eq!((d.position, d.position_disk), (f64::INFINITY, 1));
        assert_eq!((d.velocity, d.velocity_disk), (f64::INFINITY, 0));
        bad = s.clone();
        bad.box_size = [0.0, 1.0];
        assert!(FreeFlight::from_snapshot(&bad).is_err());
        bad = s;
        bad.images.pop();
        assert!(FreeFlight::from_snapshot(&bad).is_err());
    }
}
