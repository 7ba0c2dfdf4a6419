//! Exact continuation of a run: the engine's whole internal state as plain data, and the two ways
//! a run can start from an earlier one.
//!
//! A [`Snapshot`] is not enough to continue a run *exactly*: disks live on their own clocks
//! (delayed states), their pending predictions were computed from those clocks, and the order of
//! disks inside each cell decides ties. A fresh engine started from the snapshot positions
//! predicts from synchronised positions instead, so its collisions differ from the original
//! run's in the last bits at once and, the dynamics being chaotic, completely after a few dozen
//! collisions per disk. A [`Checkpoint`] holds everything the event loop reads, so
//! [`Simulation::from_checkpoint`] continues bit for bit where [`Simulation::checkpoint`] was
//! taken. The event queue is not stored: it is a function of the disks' event times (ties broken
//! by the smaller id, for every queue).

use super::*;
use crate::state::CellGrid;

/// The engine's internal state at one instant, in structure-of-arrays form (one entry per disk).
/// Times are internal: simulated time = `epoch` + internal time.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// Simulated time of internal time 0 (the engine rebases its clocks every 64 time units).
    pub epoch: f64,
    /// Internal time now.
    pub now: f64,
    /// Collisions executed so far (the index of the next collision event).
    pub collisions: u64,
    /// Internal time of the last event (the stall guard).
    pub stall_time: f64,
    /// Events that happened at exactly `stall_time`.
    pub stall_events: u64,
    /// Cells per side of the grid.
    pub cells: [u32; 2],
    /// Slots per cell.
    pub cell_capacity: u32,
    /// Position x at the disk's own clock `t` (not folded at `now`).
    pub x: Vec<f64>,
    /// Position y at the disk's own clock `t`.
    pub y: Vec<f64>,
    /// Velocity, x component.
    pub vx: Vec<f64>,
    /// Velocity, y component.
    pub vy: Vec<f64>,
    /// The disk's own clock (internal time).
    pub t: Vec<f64>,
    /// Predicted collision (internal time; +∞ for none).
    pub collision: Vec<f64>,
    /// Next cell crossing (internal time).
    pub crossing: Vec<f64>,
    /// Partner of the predicted collision (`u32::MAX` for none).
    pub partner: Vec<u32>,
    /// The partner's collision count when the collision was predicted (a different count now means
    /// the prediction is stale).
    pub partner_count: Vec<u32>,
    /// The disk's own collision count (wrapping).
    pub count: Vec<u32>,
    /// Periodic image counter along x: unfolded x = folded x + image_x · L_x.
    pub image_x: Vec<i32>,
    /// Periodic image counter along y.
    pub image_y: Vec<i32>,
    /// Direction of the next crossing: 0 +x, 1 −x, 2 +y, 3 −y.
    pub direction: Vec<u8>,
    /// The disk's cell, packed as (cy << 16) | cx.
    pub cell: Vec<u32>,
    /// The disk's slot in its cell's list (the order decides ties).
    pub slot: Vec<u32>,
}

impl Checkpoint {
    /// Number of disks N.
    pub fn n(&self) -> usize {
        self.x.len()
    }

    /// Simulated time of the checkpoint.
    pub fn time(&self) -> f64 {
        self.epoch + self.now
    }
}

/// A disk's position at `now` may stand this far outside its cell (round-off of the free flight
/// up to its crossing time) in a consistent state.
const CELL_TOLERANCE: f64 = 1e-7;

fn bad(reason: impl Into<String>) -> EngineError {
    EngineError::config("checkpoint", reason)
}

impl<Q: EventQueue> Simulation<Q> {
    /// The whole internal state now; [`Simulation::from_checkpoint`] continues from it exactly.
    pub fn checkpoint(&self) -> Checkpoint {
        let s = &self.state;
        let grid = &s.grid;
        let mut slot = vec![0u32; s.n()];
        for cell in 0..grid.len.len() {
            for (k, &i) in grid.members(cell).iter().enumerate() {
                slot[i as usize] = k as u32;
            }
        }
        let column = |f: fn(&Disk) -> f64| s.disks.iter().map(f).collect::<Vec<f64>>();
        Checkpoint {
            box_size: s.box_size,
            epoch: s.epoch,
            now: s.now,
            collisions: s.collisions,
            stall_time: self.stall.0,
            stall_events: self.stall.1,
            cells: [grid.cells[0] as u32, grid.cells[1] as u32],
            cell_capacity: grid.capacity as u32,
            x: column(|d| d.x),
            y: column(|d| d.y),
            vx: column(|d| d.vx),
            vy: column(|d| d.vy),
            t: column(|d| d.t),
            collision: column(|d| d.collision),
            crossing: self.crossings.clone(),
            partner: s.disks.iter().map(|d| d.partner).collect(),
            partner_count: s.disks.iter().map(|d| d.partner_count).collect(),
            count: s.disks.iter().map(|d| d.count).collect(),
            image_x: s.images.iter().map(|im| im[0]).collect(),
            image_y: s.images.iter().map(|im| im[1]).collect(),
            direction: self.directions.clone(),
            cell: s.disks.iter().map(|d| d.cell).collect(),
            slot,
        }
    }

    /// The simulation a [`Checkpoint`] describes, continuing exactly where it was taken (the
    /// event counters restart at zero; the phase is set by the next run). Refuses, with the
    /// reason, a checkpoint that no engine state can have: arrays of different lengths,
    /// non-finite values, a pending event in the past, a partner or cell out of range, a cell's
    /// slots not filled 0, 1, …, a disk outside its cell, overlapping disks.
    pub fn from_checkpoint(c: &Checkpoint) -> Result<Self, EngineError> {
        let n = c.n();
        if n < 2 {
            return Err(bad(format!("needs at least 2 disks, has {n}")));
        }
        let lengths = [
            c.y.len(),
            c.vx.len(),
            c.vy.len(),
            c.t.len(),
            c.collision.len(),
            c.crossing.len(),
            c.partner.len(),
            c.partner_count.len(),
            c.count.len(),
            c.image_x.len(),
            c.image_y.len(),
            c.direction.len(),
            c.cell.len(),
            c.slot.len(),
        ];
        if lengths.iter().any(|&l| l != n) {
            return Err(bad(format!(
                "its per-disk arrays differ in length ({n} positions; {lengths:?})"
            )));
        }
        let box_size = c.box_size;
        if !(box_size.iter().all(|l| l.is_finite() && *l > 2.0)) {
            return Err(bad(format!(
                "box {box_size:?} must be finite with both sides > 2 sigma"
            )));
        }
        if !(c.epoch.is_finite() && c.now.is_finite() && c.now >= 0.0 && c.stall_time.is_finite()) {
            return Err(bad("its clocks (epoch, now, stall time) must be finite"));
        }
        let [nx, ny] = c.cells.map(|k| k as usize);
        let capacity = c.cell_capacity as usize;
        // the engine's cells hold 4 or 8 slots, doubled only if a dilute cell ever fills
        if nx == 0 || ny == 0 || nx > 1 << 15 || ny > 1 << 15 || !(1..=4096).contains(&capacity) {
            return Err(bad(format!(
                "grid of {nx} x {ny} cells with {capacity} slots is not one the engine makes"
            )));
        }
        let width = [box_size[0] / nx as f64, box_size[1] / ny as f64];
        if width[0] < 1.0 || width[1] < 1.0 {
            return Err(bad(format!("cells {width:?} are narrower than a disk")));
        }
        let cell_count = nx
            .checked_mul(ny)
            .and_then(|k| k.checked_mul(capacity))
            .filter(|&slots| slots <= 16 * n.max(1 << 16))
            .ok_or_else(|| bad("its grid is far larger than its disks need"))?;
        let mut grid = CellGrid {
            cells: [nx, ny],
            width,
            capacity,
            members: memory::filled(cell_count, NONE),
            len: memory::filled(nx * ny, 0),
        };
        let mut disks = memory::with_capacity(n);
        for i in 0..n {
            let values = [c.x[i], c.y[i], c.vx[i], c.vy[i], c.t[i]];
            if !values.iter().all(|v| v.is_finite()) {
                return Err(bad(format!(
                    "disk {i} has a non-finite position, velocity or clock"
                )));
            }
            if c.t[i] > c.now {
                return Err(bad(format!("disk {i}'s clock is ahead of now")));
            }
            let event = c.collision[i].min(c.crossing[i]);
            if c.collision[i].is_nan() || c.crossing[i].is_nan() || event < c.now {
                return Err(bad(format!(
                    "disk {i}'s pending event ({event}) is not at or after now ({})",
                    c.now
                )));
            }
            if c.partner[i] != NONE && c.partner[i] as usize >= n {
                return Err(bad(format!(
                    "disk {i}'s partner {} is out of range",
                    c.partner[i]
                )));
            }
            if c.direction[i] > 3 {
                return Err(bad(format!(
                    "disk {i}'s crossing direction {} is not 0-3",
                    c.direction[i]
                )));
            }
            let (cx, cy) = CellGrid::coords(c.cell[i]);
            let slot = c.slot[i] as usize;
            if cx >= nx || cy >= ny || slot >= capacity {
                return Err(bad(format!(
                    "disk {i} is in cell ({cx}, {cy}) slot {slot}, outside the grid"
                )));
            }
            let index = grid.index(cx, cy);
            let at = index * capacity + slot;
            if grid.members[at] != NONE {
                return Err(bad(format!(
                    "disks {} and {i} share slot {slot} of cell ({cx}, {cy})",
                    grid.members[at]
                )));
            }
            grid.members[at] = i as u32;
            grid.len[index] += 1;
            // the position now lies in the disk's cell, up to the round-off of its flight
            let dt = c.now - c.t[i];
            for (axis, (p, cell)) in [(c.x[i] + c.vx[i] * dt, cx), (c.y[i] + c.vy[i] * dt, cy)]
                .into_iter()
                .enumerate()
            {
                let w = width[axis];
                let (lo, hi) = (cell as f64 * w, (cell + 1) as f64 * w);
                if !(p >= lo - CELL_TOLERANCE && p <= hi + CELL_TOLERANCE) {
                    return Err(bad(format!(
                        "disk {i} is at {p} on axis {axis}, outside its cell [{lo}, {hi}]"
                    )));
                }
            }
            disks.push(Disk {
                x: c.x[i],
                y: c.y[i],
                vx: c.vx[i],
                vy: c.vy[i],
                t: c.t[i],
                collision: c.collision[i],
                partner: c.partner[i],
                partner_count: c.partner_count[i],
                count: c.count[i],
                cell: c.cell[i],
            });
        }
        // every cell's slots are filled from 0 without holes (the grid's insert/remove keep them so)
        for (index, &len) in grid.len.iter().enumerate() {
            let start = index * capacity;
            if grid.members[start..start + len as usize].contains(&NONE) {
                let (cx, cy) = (index % nx, index / nx);
                return Err(bad(format!("cell ({cx}, {cy}) has a hole in its slots")));
            }
        }
        let state = State {
            box_size,
            half_box: [box_size[0] / 2.0, box_size[1] / 2.0],
            disks,
            images: memory::collect(c.image_x.iter().zip(&c.image_y).map(|(&a, &b)| [a, b])),
            epoch: c.epoch,
            now: c.now,
            collisions: c.collisions,
            grid,
            phase: Phase::Equilibration,
        };
        refuse_overlap(&state)?;
        let mut sim = Simulation {
            state,
            crossings: memory::collect(c.crossing.iter().copied()),
            directions: memory::collect(c.direction.iter().copied()),
            queue: Q::new(n),
            stall: (c.stall_time, c.stall_events),
            counters: EventCounters::default(),
            until_poll: super::POLL_EVERY_EVENTS,
        };
        sim.rebuild_queue();
        Ok(sim)
    }

    /// A fresh simulation of a snapshot's state: positions, velocities and image counters as
    /// stored, simulated time and collision count continuing from the snapshot's. Not the exact
    /// continuation of the run the snapshot came from (see the module documentation): a new
    /// trajectory of the same state.
    pub fn from_snapshot(snapshot: &Snapshot, options: EngineOptions) -> Result<Self, EngineError> {
        let n = snapshot.positions.len();
        if snapshot.images.len() != n {
            return Err(EngineError::config(
                "state",
                format!("{} image counters for {n} positions", snapshot.images.len()),
            ));
        }
        if !snapshot.time.is_finite() {
            return Err(EngineError::config(
                "state",
                "the snapshot's time is not finite",
            ));
        }
        let init = InitialState {
            box_size: snapshot.box_size,
            positions: snapshot.positions.clone(),
            velocities: snapshot.velocities.clone(),
        };
        let mut sim = Self::from_state(&init, options)?;
        // internal time 0 is the snapshot's time; predictions are relative, so they stand
        sim.state.epoch = snapshot.time;
        sim.state.collisions = snapshot.collisions;
        sim.state.images = snapshot.images.clone();
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Lattice;
    use crate::queue::ReferenceQueue;

    #[derive(Default)]
    struct Tape(Vec<Collision>);

    impl Observer for Tape {
        fn collision(&mut self, c: &Collision, _: &State) -> crate::observer::ObserverResult {
            self.0.push(*c);
            Ok(Control::Continue)
        }
    }

    fn equilibrated(seed: u64, nu: f64) -> Simulation {
        let config = SystemConfig {
            n: 400,
            nu,
            lattice: Lattice::Square,
            seed,
            cells: None,
        };
        let mut sim = Simulation::new(&config).unwrap();
        // samples move `now` between events; the checkpoint must carry that too
        let mut clock = SampleClock::new(0.0, 0.37);
        sim.advance(Limit::Collisions(30_000), Some(&mut clock), &mut ())
            .unwrap();
        sim
    }

    #[test]
    fn a_restored_checkpoint_continues_bit_for_bit() {
        for (seed, nu) in [(5, 0.6), (6, 0.3)] {
            let mut original = equilibrated(seed, nu);
            // past at least one rebase (every 64 time units) and mid-flight
            let mut copy = Simulation::<CalendarQueue>::from_checkpoint(&original.checkpoint())
                .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert_eq!(copy.checkpoint(), original.checkpoint(), "seed {seed}");
            let (mut a, mut b) = (Tape::default(), Tape::default());
            for limit in [Limit::Collisions(40_000), Limit::Until(50.0)] {
                // a time limit ends between events, with `now` moved to it
                let limit = match limit {
                    Limit::Until(dt) => Limit::Until(original.state().time() + dt),
                    collisions => collisions,
                };
                original.advance(limit, None, &mut a).unwrap();
                copy.advance(limit, None, &mut b).unwrap();
            }
            assert!(a.0.len() > 50_000, "seed {seed}: {} collisions", a.0.len());
            assert!(a.0 == b.0, "seed {seed}: the collisions differ");
            assert_eq!(
                original.state().snapshot(),
                copy.state().snapshot(),
                "seed {seed}"
            );
            assert_eq!(original.checkpoint(), copy.checkpoint(), "seed {seed}");
            // with the reference queue too: the queue is not part of the checkpoint
            let mut reference =
                Simulation::<ReferenceQueue>::from_checkpoint(&original.checkpoint()).unwrap();
            let (mut c, mut d) = (Tape::default(), Tape::default());
            original
                .advance(Limit::Collisions(5_000), None, &mut c)
                .unwrap();
            reference
                .advance(Limit::Collisions(5_000), None, &mut d)
                .unwrap();
            assert!(
                c.0 == d.0,
                "seed {seed}: the reference queue's continuation differs"
            );
        }
    }

    #[test]
    fn every_state_of_a_run_is_a_checkpoint_the_engine_accepts() {
        // dilute (wide cells of 8 slots), liquid, and a crystal near melting; 60 checkpoints each
        for (nu, lattice) in [
            (0.05, Lattice::Square),
            (0.3, Lattice::Square),
            (0.72, Lattice::Triangular),
        ] {
            let config = SystemConfig {
                n: 400,
                nu,
                lattice,
                seed: 11,
                cells: None,
            };
            let mut sim = Simulation::new(&config).unwrap();
            let mut clock = SampleClock::new(0.0, 0.29);
            for k in 0..60 {
                sim.advance(Limit::Collisions(1_500), Some(&mut clock), &mut ())
                    .unwrap();
                let c = sim.checkpoint();
                let restored = Simulation::<CalendarQueue>::from_checkpoint(&c)
                    .unwrap_or_else(|e| panic!("nu {nu}, checkpoint {k}: {e}"));
                assert!(restored.checkpoint() == c, "nu {nu}, checkpoint {k}");
            }
        }
    }

    #[test]
    fn a_fresh_start_from_a_snapshot_continues_its_clock_counters_and_images() {
        let sim = equilibrated(7, 0.5);
        let snapshot = sim.state().snapshot();
        let mut fresh =
            Simulation::<CalendarQueue>::from_snapshot(&snapshot, Default::default()).unwrap();
        assert_eq!(fresh.state().snapshot(), snapshot);
        let mut tape = Tape::default();
        fresh
            .advance(Limit::Collisions(1000), None, &mut tape)
            .unwrap();
        assert_eq!(fresh.state().collisions(), snapshot.collisions + 1000);
        assert!(tape.0[0].time >= snapshot.time && fresh.state().time() > snapshot.time);
        // and it is not the original run's continuation (why checkpoints exist): the times
        // differ in their last bits at once
        let mut original = sim;
        let mut continued = Tape::default();
        original
            .advance(Limit::Collisions(1000), None, &mut continued)
            .unwrap();
        assert!(
            continued.0 != tape.0,
            "a fresh start happened to continue exactly"
        );
    }

    #[test]
    fn an_impossible_checkpoint_is_refused_with_its_reason() {
        let good = equilibrated(8, 0.5).checkpoint();
        let n = good.n();
        type Damage = (&'static str, fn(&mut Checkpoint));
        let damages: [Damage; 9] = [
            ("differ in length", |c| {
                c.vy.pop();
            }),
            ("non-finite", |c| c.x[3] = f64::NAN),
            ("clock is ahead", |c| c.t[3] = c.now + 1.0),
            ("not at or after now", |c| {
                c.collision[3] = c.now - 1.0;
                c.crossing[3] = c.now - 1.0;
            }),
            ("out of range", |c| c.partner[3] = 10_000),
            ("share slot", |c| {
                c.cell[4] = c.cell[3];
                c.slot[4] = c.slot[3];
            }),
            ("outside its cell", |c| c.x[3] += 5.0),
            ("narrower than a disk", |c| {
                c.cells = [c.cells[0] * 4, c.cells[1]]
            }),
            ("finite", |c| c.epoch = f64::INFINITY),
        ];
        for (expected, damage) in damages {
            let mut c = good.clone();
            damage(&mut c);
            let e = Simulation::<CalendarQueue>::from_checkpoint(&c)
                .err()
                .unwrap_or_else(|| panic!("'{expected}' was accepted"));
            assert!(e.to_string().contains(expected), "{expected}: {e}");
        }
        assert_eq!(n, 400);
        // two disks moved onto each other (each still in its own cell's range) overlap
        let mut c = good.clone();
        let k = (0..n).find(|&k| c.cell[k] == c.cell[0] && k != 0);
        if let Some(k) = k {
            c.x[k] = c.x[0] + c.vx[0] * (c.now - c.t[0]) - c.vx[k] * (c.now - c.t[k]);
            c.y[k] = c.y[0] + c.vy[0] * (c.now - c.t[0]) - c.vy[k] * (c.now - c.t[k]);
            let e = Simulation::<CalendarQueue>::from_checkpoint(&c)
                .err()
                .unwrap();
            assert!(e.to_string().contains("overlap"), "{e}");
        }
    }
}
