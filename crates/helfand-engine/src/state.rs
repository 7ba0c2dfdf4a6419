//! The dynamical state: disks with their own clocks (delayed states), periodic image counters and
//! the cell grid. Observers see it read-only; every position they ask for is computed on demand at
//! the current time, so observing never changes the trajectory.

use crate::memory;
use crate::observer::Phase;

pub(crate) const NONE: u32 = u32::MAX;

/// A disk as stored: position at its own clock `t` (internal time), its velocity, its predicted
/// collision, its collision count and its cell. Exactly one 64-byte cache line holding everything
/// a prediction reads of a disk, so the scan of a candidate, the check that a prediction is still
/// valid (the partner's count) and the handling of a disk's event each touch one line. The next
/// cell crossing, read only when it comes due, is kept beside the disk array
/// (`Simulation::crossings`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Disk {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub t: f64,
    /// Earliest predicted collision (internal time), +∞ if none.
    pub collision: f64,
    /// Partner of the predicted collision and the partner's collision count when predicted.
    pub partner: u32,
    pub partner_count: u32,
    /// Collisions of this disk (wrapping); a prediction stays valid while its partner's count is
    /// unchanged.
    pub count: u32,
    /// The disk's cell, packed as (cy << 16) | cx ([`CellGrid::pack`]).
    pub cell: u32,
}

/// Uniform grid of cells no narrower than σ, each a short array of the disks inside. Disk ids of a
/// cell are contiguous, so the loads of a neighbourhood are independent of each other (no pointer
/// chasing) and the processor can overlap them.
#[derive(Debug, Clone)]
pub(crate) struct CellGrid {
    pub cells: [usize; 2],
    pub width: [f64; 2],
    /// Slots per cell. Cells narrower than √2 σ can never hold more than four disks; wider
    /// (dilute) cells start with eight slots and the grid grows if one ever fills.
    pub capacity: usize,
    pub members: Vec<u32>,
    pub len: Vec<u16>,
}

/// Cells per side are capped so coordinates pack into 16 bits.
const MAX_CELLS_PER_SIDE: usize = 1 << 15;

impl CellGrid {
    /// Cells of side ≥ max(σ, √(occupancy / n)): never narrower than a disk, so only the 3 × 3
    /// block around a disk can hold a partner, and at low density not so many that empty cells
    /// and cell crossings dominate.
    pub fn new(box_size: [f64; 2], n: usize, occupancy: f64) -> Self {
        let (cells, width, capacity) = Self::layout(box_size, n, occupancy);
        CellGrid {
            cells,
            width,
            capacity,
            members: memory::filled(cells[0] * cells[1] * capacity, NONE),
            len: memory::filled(cells[0] * cells[1], 0),
        }
    }

    /// Cells per side, their width and the slots per cell of a new grid (no allocation, so the
    /// memory estimate uses the grid's own rule).
    pub fn layout(box_size: [f64; 2], n: usize, occupancy: f64) -> ([usize; 2], [f64; 2], usize) {
        let density = n as f64 / (box_size[0] * box_size[1]);
        let side = (occupancy / density).sqrt().max(1.0 + 1e-9);
        let cells = [
            ((box_size[0] / side).floor() as usize).clamp(1, MAX_CELLS_PER_SIDE),
            ((box_size[1] / side).floor() as usize).clamp(1, MAX_CELLS_PER_SIDE),
        ];
        let width = [box_size[0] / cells[0] as f64, box_size[1] / cells[1] as f64];
        let narrow = width[0].max(width[1]) < std::f64::consts::SQRT_2 * (1.0 - 1e-6);
        let capacity = if narrow { 4 } else { 8 };
        (cells, width, capacity)
    }

    #[inline(always)]
    pub fn coords(packed: u32) -> (usize, usize) {
        ((packed & 0xffff) as usize, (packed >> 16) as usize)
    }

    #[inline(always)]
    pub fn pack(cx: usize, cy: usize) -> u32 {
        ((cy as u32) << 16) | cx as u32
    }

    #[inline(always)]
    pub fn index(&self, cx: usize, cy: usize) -> usize {
        cy * self.cells[0] + cx
    }

    /// The cell holding a folded position (clamped, so round-off at the box edge stays inside).
    pub fn cell_at(&self, x: f64, y: f64) -> (usize, usize) {
        let cx = ((x / self.width[0]).floor().max(0.0) as usize).min(self.cells[0] - 1);
        let cy = ((y / self.width[1]).floor().max(0.0) as usize).min(self.cells[1] - 1);
        (cx, cy)
    }

    /// The disks in cell `index`.
    #[inline(always)]
    pub fn members(&self, index: usize) -> &[u32] {
        let start = index * self.capacity;
        &self.members[start..start + self.len[index] as usize]
    }

    /// Puts disk i into cell (cx, cy), growing every cell's capacity if that one is full; returns
    /// the packed cell for the disk's record.
    #[must_use]
    pub fn insert(&mut self, i: u32, cx: usize, cy: usize) -> u32 {
        let index = self.index(cx, cy);
        if self.len[index] as usize == self.capacity {
            self.grow();
        }
        let slot = index * self.capacity + self.len[index] as usize;
        self.members[slot] = i;
        self.len[index] += 1;
        Self::pack(cx, cy)
    }

    /// Takes disk i out of its (packed) cell.
    pub fn remove(&mut self, i: u32, packed: u32) {
        let (cx, cy) = Self::coords(packed);
        let index = self.index(cx, cy);
        let start = index * self.capacity;
        let last = start + self.len[index] as usize - 1;
        let at = (start..=last)
            .find(|&s| self.members[s] == i)
            .expect("a disk is in the cell it is recorded in");
        self.members[at] = self.members[last];
        self.members[last] = NONE;
        self.len[index] -= 1;
    }

    fn grow(&mut self) {
        let capacity = self.capacity * 2;
        let mut members = memory::filled(self.len.len() * capacity, NONE);
        for (index, &len) in self.len.iter().enumerate() {
            let from = index * self.capacity;
            members[index * capacity..index * capacity + len as usize]
                .copy_from_slice(&self.members[from..from + len as usize]);
        }
        self.members = members;
        self.capacity = capacity;
    }

    /// Offsets of the distinct neighbour columns (or rows) of a grid with `count` cells: −1, 0, +1,
    /// fewer when the grid is too small for three distinct ones.
    #[inline(always)]
    pub fn offsets(count: usize) -> &'static [isize] {
        match count {
            1 => &[0],
            2 => &[0, 1],
            _ => &[-1, 0, 1],
        }
    }

    /// (c + offset) mod count for offsets −1, 0, +1, without a division.
    #[inline(always)]
    pub fn wrap(c: usize, offset: isize, count: usize) -> usize {
        let x = c as isize + offset;
        if x < 0 {
            count - 1
        } else if x as usize >= count {
            x as usize - count
        } else {
            x as usize
        }
    }

    /// Calls `f` with every cell of the 3 × 3 block around the packed cell, each distinct cell
    /// once.
    #[inline(always)]
    pub fn for_each_neighbour_cell(&self, packed: u32, mut f: impl FnMut(usize)) {
        let (cx, cy) = Self::coords(packed);
        for &oy in Self::offsets(self.cells[1]) {
            let y = Self::wrap(cy, oy, self.cells[1]);
            for &ox in Self::offsets(self.cells[0]) {
                f(self.index(Self::wrap(cx, ox, self.cells[0]), y));
            }
        }
    }
}

/// A full copy of the state at one instant: what a recording stores to make a replay exact.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time of the snapshot.
    pub time: f64,
    /// Collisions executed before this instant (the index of the next collision event).
    pub collisions: u64,
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// Positions folded into [0, L).
    pub positions: Vec<[f64; 2]>,
    /// Periodic image counters: unfolded = folded + image · L.
    pub images: Vec<[i32; 2]>,
    /// Disk velocities.
    pub velocities: Vec<[f64; 2]>,
}

impl Snapshot {
    /// ν = N π σ² / (4 L_x L_y) of its box.
    pub fn packing_fraction(&self) -> f64 {
        self.positions.len() as f64 * std::f64::consts::PI
            / 4.0
            / (self.box_size[0] * self.box_size[1])
    }

    /// k_BT = kinetic energy per disk (m = 1), summed in disk order.
    pub fn temperature(&self) -> f64 {
        self.velocities
            .iter()
            .map(|v| 0.5 * (v[0] * v[0] + v[1] * v[1]))
            .sum::<f64>()
            / self.positions.len() as f64
    }
}

/// The state of the system at the current time.
#[derive(Debug, Clone)]
pub struct State {
    pub(crate) box_size: [f64; 2],
    pub(crate) half_box: [f64; 2],
    pub(crate) disks: Vec<Disk>,
    pub(crate) images: Vec<[i32; 2]>,
    /// Internal clocks run from `epoch`; rebasing keeps them small so round-off stays bounded.
    pub(crate) epoch: f64,
    pub(crate) now: f64,
    pub(crate) collisions: u64,
    pub(crate) grid: CellGrid,
    pub(crate) phase: Phase,
}

impl State {
    /// Number of disks N.
    pub fn n(&self) -> usize {
        self.disks.len()
    }

    /// Box side lengths [L_x, L_y], σ.
    pub fn box_size(&self) -> [f64; 2] {
        self.box_size
    }

    /// Packing fraction ν = N π σ²/(4 V).
    pub fn packing_fraction(&self) -> f64 {
        self.n() as f64 * std::f64::consts::PI / 4.0 / (self.box_size[0] * self.box_size[1])
    }

    /// Simulated time now.
    pub fn time(&self) -> f64 {
        self.epoch + self.now
    }

    /// Collisions executed since the start of the run (both phases).
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// The phase the run is in.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Velocity of disk `id`.
    #[inline]
    pub fn velocity(&self, id: usize) -> [f64; 2] {
        let d = &self.disks[id];
        [d.vx, d.vy]
    }

    /// Position folded into [0, L) and its periodic image counter, at the current time;
    /// the unfolded position is `folded + image · L`.
    pub fn position(&self, id: usize) -> ([f64; 2], [i32; 2]) {
        let d = &self.disks[id];
        let dt = self.now - d.t;
        let raw = [d.x + d.vx * dt, d.y + d.vy * dt];
        let mut image = self.images[id];
        let mut folded = [0.0; 2];
        for a in 0..2 {
            let l = self.box_size[a];
            let p = raw[a];
            folded[a] = if p >= l {
                image[a] += 1;
                p - l
            } else if p < 0.0 {
                let q = p + l;
                if q < l {
                    image[a] -= 1;
                    q
                } else {
                    0.0 // −tiny + L rounds to L: report the edge of this image instead
                }
            } else {
                p
            };
        }
        (folded, image)
    }

    /// A copy of the whole state now.
    pub fn snapshot(&self) -> Snapshot {
        let (positions, images) = (0..self.n()).map(|i| self.position(i)).unzip();
        Snapshot {
            time: self.time(),
            collisions: self.collisions,
            box_size: self.box_size,
            positions,
            images,
            velocities: (0..self.n()).map(|i| self.velocity(i)).collect(),
        }
    }

    /// Unfolded position (folded + image · L), for diffusion.
    pub fn unfolded_position(&self, i: usize) -> [f64; 2] {
        let (p, image) = self.position(i);
        [
            p[0] + image[0] as f64 * self.box_size[0],
            p[1] + image[1] as f64 * self.box_size[1],
        ]
    }

    /// Total kinetic energy Σ m|v|²/2, compensated summation.
    pub fn kinetic_energy(&self) -> f64 {
        let mut sum = Neumaier::default();
        for id in 0..self.n() {
            let [vx, vy] = self.velocity(id);
            sum.add(0.5 * (vx * vx + vy * vy));
        }
        sum.total()
    }

    /// Total momentum Σ m v, compensated summation.
    pub fn momentum(&self) -> [f64; 2] {
        let (mut px, mut py) = (Neumaier::default(), Neumaier::default());
        for id in 0..self.n() {
            let [vx, vy] = self.velocity(id);
            px.add(vx);
            py.add(vy);
        }
        [px.total(), py.total()]
    }

    /// Minimum-image separation r_i − r_j of disks `i` and `j` at the current time.
    pub fn separation(&self, i: usize, j: usize) -> [f64; 2] {
        let (a, b) = (&self.disks[i], &self.disks[j]);
        let mut r = [
            a.x + a.vx * (self.now - a.t) - (b.x + b.vx * (self.now - b.t)),
            a.y + a.vy * (self.now - a.t) - (b.y + b.vy * (self.now - b.t)),
        ];
        for (k, c) in r.iter_mut().enumerate() {
            *c -= self.box_size[k] * (*c / self.box_size[k]).round();
        }
        r
    }

    /// The closest pair among disks in neighbouring cells (every pair closer than σ is among
    /// them), as (distance, i, j); distance is +∞ when no two disks share a neighbourhood.
    pub fn closest_pair(&self) -> (f64, u32, u32) {
        let mut best = (f64::INFINITY, NONE, NONE);
        for i in 0..self.n() {
            self.grid
                .for_each_neighbour_cell(self.disks[i].cell, |cell| {
                    for &k in self.grid.members(cell) {
                        if (k as usize) > i {
                            let r = self.separation(i, k as usize);
                            let d = (r[0] * r[0] + r[1] * r[1]).sqrt();
                            if d < best.0 {
                                best = (d, i as u32, k);
                            }
                        }
                    }
                });
        }
        best
    }
}

/// Neumaier's compensated sum: exact to a few ulps for the sums of N terms used in checks.
#[derive(Debug, Default, Clone, Copy)]
pub struct Neumaier {
    sum: f64,
    compensation: f64,
}

impl Neumaier {
    /// Adds `x` to the sum, keeping the low-order bits lost in the addition.
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.compensation += (self.sum - t) + x;
        } else {
            self.compensation += (x - t) + self.sum;
        }
        self.sum = t;
    }

    /// The compensated sum so far.
    pub fn total(&self) -> f64 {
        self.sum + self.compensation
    }
}
