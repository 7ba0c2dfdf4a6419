//! The event loop: one pending event per disk (its earliest collision or cell crossing), lazily
//! invalidated predictions, delayed states, and periodic clock rebasing.

use crate::config::{InitialState, SystemConfig};
use crate::error::EngineError;
use crate::memory;
use crate::observer::{Collision, Control, Observer, Phase};
use crate::queue::{CalendarQueue, EventQueue};
use crate::state::{CellGrid, Disk, Snapshot, State, NONE};

mod checkpoint;
pub use checkpoint::Checkpoint;
mod domain;
pub use domain::{DomainQueue, DomainRun, EdgeOrder, OnConflict, MIN_DOMAIN_CELLS};
#[cfg(feature = "scan-counts")]
pub mod scan_counts;

/// Overlap allowed before the state is declared inconsistent: distance < σ(1 − 1e-9).
const OVERLAP_TOLERANCE: f64 = 1e-9;
/// A scheduled collision whose disks are farther apart than σ(1 + this) is a bookkeeping error.
const CONTACT_TOLERANCE: f64 = 1e-7;
/// Internal clocks are rebased once they pass this many time units, so that every time stored in
/// the engine stays small and its absolute round-off bounded.
const REBASE_AFTER: f64 = 64.0;

/// Tuning knobs that change speed, never physics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineOptions {
    /// Target mean number of disks per cell (cells are never narrower than σ).
    pub cell_occupancy: f64,
}

impl Default for EngineOptions {
    fn default() -> Self {
        EngineOptions {
            // measured: cells of side σ beat 1.25 σ by ~7 % at ν = 0.5 (BENCHMARKS.md)
            cell_occupancy: 0.5,
        }
    }
}

/// How far to advance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// Until this many more collisions have been executed.
    Collisions(u64),
    /// Until this absolute simulated time (events at exactly this time are not executed).
    Until(f64),
}

/// Sample times `start + k · dt`, k = 0, 1, 2, …
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleClock {
    /// The first sample time (the start of the measurement phase).
    pub start: f64,
    /// Interval between samples (simulated time).
    pub dt: f64,
    /// k of the next sample not yet taken.
    pub next: u64,
}

impl SampleClock {
    /// Samples at `start`, `start + dt`, …, the first not yet taken.
    pub fn new(start: f64, dt: f64) -> Self {
        SampleClock { start, dt, next: 0 }
    }
    fn next_time(&self) -> f64 {
        self.start + self.next as f64 * self.dt
    }
}

/// Why [`Simulation::advance`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advanced {
    /// The limit asked for was reached.
    LimitReached,
    /// An observer returned [`Control::Stop`].
    StoppedByObserver,
}

/// Time until two disks at separation `r` (= r_i − r_k) with relative velocity `v` touch, or +∞.
/// Only approaching pairs (r·v < 0) collide, so a pair that just collided (and may sit a hair
/// inside σ by round-off) never collides again at once; an approaching pair found overlapping
/// collides immediately. Uses the cancellation-free root c / (−b + √(b² − v²c)).
#[inline(always)]
pub fn pair_collision_time(r: [f64; 2], v: [f64; 2]) -> f64 {
    // Written without early returns: whether a pair is approaching or misses is random, so
    // branches on it mispredict; selects compile to conditional moves.
    let b = r[0] * v[0] + r[1] * v[1];
    let c = r[0] * r[0] + r[1] * r[1] - 1.0;
    let v2 = v[0] * v[0] + v[1] * v[1];
    let disc = b * b - v2 * c;
    let t = c / (disc.max(0.0).sqrt() - b);
    let t = if c <= 0.0 { 0.0 } else { t };
    if b < 0.0 && disc > 0.0 {
        t
    } else {
        f64::INFINITY
    }
}

/// A state whose closest pair is nearer than σ(1 − [`OVERLAP_TOLERANCE`]) is refused: what every
/// way of building a simulation checks before the first event.
fn refuse_overlap(state: &State) -> Result<(), EngineError> {
    let (distance, i, j) = state.closest_pair();
    if distance < 1.0 - OVERLAP_TOLERANCE {
        return Err(EngineError::Overlap {
            i,
            j,
            time: state.time(),
            overlap: 1.0 - distance,
        });
    }
    Ok(())
}

/// Byte offsets of the (x, y) and (vx, vy) pairs in a [`Disk`]: the SSE2 scan loads each pair
/// with one 16-byte load, which is only right while the two fields of a pair are adjacent in
/// this order. The assertions below fail the build if the layout ever changes.
#[cfg(target_arch = "x86_64")]
const POSITION_OFFSET: usize = std::mem::offset_of!(Disk, x);
#[cfg(target_arch = "x86_64")]
const VELOCITY_OFFSET: usize = std::mem::offset_of!(Disk, vx);
const _: () = {
    assert!(std::mem::offset_of!(Disk, y) == std::mem::offset_of!(Disk, x) + 8);
    assert!(std::mem::offset_of!(Disk, vy) == std::mem::offset_of!(Disk, vx) + 8);
    // one cache line per disk (see `Disk`)
    assert!(std::mem::size_of::<Disk>() == 64);
};

/// Loads the two adjacent f64 fields starting `offset` bytes into `disk`. The pointer is derived
/// from the whole disk, so the 16-byte read stays within the object it points into.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn load_pair(disk: &Disk, offset: usize) -> std::arch::x86_64::__m128d {
    debug_assert!(offset + 16 <= std::mem::size_of::<Disk>());
    // SAFETY: `offset + 16 <= size_of::<Disk>()` (the const assertions above), the pointer comes
    // from a reference to the whole `Disk`, and `_mm_loadu_pd` has no alignment requirement.
    unsafe {
        let base = (disk as *const Disk).cast::<u8>();
        std::arch::x86_64::_mm_loadu_pd(base.add(offset).cast::<f64>())
    }
}

/// An event-driven simulation of elastic hard disks (σ = m = 1) in a periodic box.
#[derive(Debug, Clone)]
pub struct Simulation<Q: EventQueue = CalendarQueue> {
    state: State,
    /// Time (internal) of each disk's next cell crossing, and its direction: 0 +x, 1 −x, 2 +y,
    /// 3 −y. Apart from the disk records because they are read only when the crossing comes due.
    crossings: Vec<f64>,
    directions: Vec<u8>,
    queue: Q,
    /// Internal time of the last event and how many events happened at exactly that time.
    stall: (f64, u64),
    counters: EventCounters,
    /// Events left before the observer's next [`Observer::poll`] (counts every event, so a
    /// stretch of cell crossings without a collision is stoppable too).
    until_poll: u32,
}

/// Events (collisions, cell crossings, stale predictions, samples) between two calls of
/// [`Observer::poll`] in [`Simulation::advance`]: a decrement and a branch per event, and a stop
/// flag read every few hundred microseconds of a run.
pub const POLL_EVERY_EVENTS: u32 = 4096;

/// How many events of each kind the loop processed (collisions are counted in the state).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EventCounters {
    /// Cell crossings processed.
    pub cell_crossings: u64,
    /// Predictions found stale (partner collided since) and redone.
    pub stale_predictions: u64,
}

impl Simulation<CalendarQueue> {
    /// The simulation of a configuration's initial state, with the fast queue.
    pub fn new(config: &SystemConfig) -> Result<Self, EngineError> {
        Self::from_state(&config.initial_state()?, EngineOptions::default())
    }
}

/// Heap bytes [`Simulation::new`] needs for `config` at its peak, before the first event: the
/// initial state it is built from (alive while it is built) plus what the simulation keeps
/// (disks, images, collision counts, event directions, cell grid, calendar queue), from the
/// sizes of the real arrays and the grid's and queue's own layout rules. A pure function of the
/// configuration that allocates nothing, so a caller can refuse a run that cannot fit before
/// allocating any of it. Fails as [`SystemConfig::initial_state`] would.
///
/// Not counted: the rare doubling of a dilute grid's cell capacity and the allocator's own
/// overhead (a few bytes per allocation, a handful of allocations).
pub fn estimated_memory_bytes(
    config: &SystemConfig,
    options: EngineOptions,
) -> Result<u64, EngineError> {
    use std::mem::size_of;
    let box_size = config.box_size()?;
    let n = config.n as u64;
    let (cells, _, capacity) = CellGrid::layout(box_size, config.n, options.cell_occupancy);
    let cells = (cells[0] * cells[1]) as u64;
    let initial_state = n * 2 * size_of::<[f64; 2]>() as u64;
    let per_disk = size_of::<Disk>()
        + size_of::<[i32; 2]>() // images
        + size_of::<f64>() + size_of::<u8>() // time and direction of the next crossing
        + size_of::<f64>() + 3 * size_of::<u32>(); // queue: key, slot, next, prev
    let grid = cells * (capacity * size_of::<u32>() + size_of::<u16>()) as u64;
    let queue_heads = config.n.next_power_of_two().max(16) as u64 * size_of::<u32>() as u64;
    Ok(initial_state + n * per_disk as u64 + grid + queue_heads)
}

impl<Q: EventQueue> Simulation<Q> {
    /// A simulation of any state (positions are folded into the box). Fails on overlapping disks,
    /// non-finite values, or a box too small for minimum-image dynamics.
    pub fn from_state(init: &InitialState, options: EngineOptions) -> Result<Self, EngineError> {
        let n = init.positions.len();
        let box_size = init.box_size;
        if n < 2 || init.velocities.len() != n {
            return Err(EngineError::config(
                "state",
                format!(
                    "need at least 2 disks with one velocity each ({} positions, {} velocities)",
                    n,
                    init.velocities.len()
                ),
            ));
        }
        if !(box_size[0] > 2.0 && box_size[1] > 2.0 && box_size.iter().all(|l| l.is_finite())) {
            return Err(EngineError::config(
                "state",
                format!("box {box_size:?} must be finite with both sides > 2 sigma"),
            ));
        }
        if !(options.cell_occupancy > 0.0 && options.cell_occupancy.is_finite()) {
            return Err(EngineError::config(
                "cell_occupancy",
                "must be a positive number",
            ));
        }
        let mut grid = CellGrid::new(box_size, n, options.cell_occupancy);
        let mut disks = memory::with_capacity(n);
        for (i, (p, v)) in init.positions.iter().zip(&init.velocities).enumerate() {
            if !p.iter().chain(v).all(|c| c.is_finite()) {
                return Err(EngineError::config(
                    "state",
                    format!("disk {i} has a non-finite position or velocity"),
                ));
            }
            let x = p[0].rem_euclid(box_size[0]);
            let y = p[1].rem_euclid(box_size[1]);
            let (cx, cy) = grid.cell_at(x, y);
            disks.push(Disk {
                x,
                y,
                vx: v[0],
                vy: v[1],
                t: 0.0,
                collision: f64::INFINITY,
                partner: NONE,
                partner_count: 0,
                count: 0,
                cell: grid.insert(i as u32, cx, cy),
            });
        }
        let state = State {
            box_size,
            half_box: [box_size[0] / 2.0, box_size[1] / 2.0],
            disks,
            images: memory::filled(n, [0; 2]),
            epoch: 0.0,
            now: 0.0,
            collisions: 0,
            grid,
            phase: Phase::Equilibration,
        };
        refuse_overlap(&state)?;
        let mut sim = Simulation {
            state,
            crossings: memory::filled(n, f64::INFINITY),
            directions: memory::filled(n, 0),
            queue: Q::new(n),
            stall: (0.0, 0),
            counters: EventCounters::default(),
            until_poll: POLL_EVERY_EVENTS,
        };
        #[cfg(feature = "scan-counts")]
        scan_counts::set_kind(scan_counts::ScanKind::Start);
        for i in 0..n {
            sim.predict(i);
        }
        Ok(sim)
    }

    /// The state now (positions computed on demand at the current time).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Events of each kind processed so far.
    pub fn event_counters(&self) -> EventCounters {
        self.counters
    }

    pub(crate) fn set_phase(&mut self, phase: Phase) {
        self.state.phase = phase;
    }

    /// Advances to the limit, calling the observer at every collision and at every sample time
    /// of `samples` (which is advanced in place).
    pub fn advance<O: Observer>(
        &mut self,
        limit: Limit,
        mut samples: Option<&mut SampleClock>,
        observer: &mut O,
    ) -> Result<Advanced, EngineError> {
        let target_collisions = match limit {
            Limit::Collisions(c) => self.state.collisions.saturating_add(c),
            Limit::Until(_) => u64::MAX,
        };
        let end_time = match limit {
            Limit::Until(t) => t,
            Limit::Collisions(_) => f64::INFINITY,
        };
        loop {
            if self.state.collisions >= target_collisions {
                return Ok(Advanced::LimitReached);
            }
            self.until_poll -= 1;
            if self.until_poll == 0 {
                self.until_poll = POLL_EVERY_EVENTS;
                if observer.poll() == Control::Stop {
                    return Ok(Advanced::StoppedByObserver);
                }
            }
            let (i, t) = self.queue.min();
            if let Some(clock) = samples.as_deref_mut() {
                let ts = clock.next_time();
                if ts - self.state.epoch <= t && ts <= end_time {
                    self.state.now = (ts - self.state.epoch).max(self.state.now);
                    clock.next += 1;
                    if observer
                        .sample(&self.state)
                        .map_err(EngineError::Observer)?
                        == Control::Stop
                    {
                        return Ok(Advanced::StoppedByObserver);
                    }
                    continue;
                }
            }
            if end_time.is_finite() && t >= end_time - self.state.epoch {
                self.state.now = (end_time - self.state.epoch).max(self.state.now);
                return Ok(Advanced::LimitReached);
            }
            if t == f64::INFINITY {
                return Err(EngineError::NoEvents {
                    time: self.state.time(),
                });
            }
            // also catches NaN, for which every comparison is false
            if t.partial_cmp(&self.state.now).is_none_or(|o| o.is_lt()) {
                return Err(EngineError::BadEventTime {
                    i,
                    time: self.state.time(),
                    event_time: t,
                });
            }
            let control = self.execute(i, t, observer)?;
            if self.state.now > REBASE_AFTER {
                self.rebase();
            }
            if control == Control::Stop {
                return Ok(Advanced::StoppedByObserver);
            }
        }
    }

    /// Executes disk i's pending event, due at internal time t: the one step of every loop.
    #[inline(always)]
    fn execute<O: Observer>(
        &mut self,
        i: u32,
        t: f64,
        observer: &mut O,
    ) -> Result<Control, EngineError> {
        self.note_time(t, i)?;
        self.state.now = t;
        let slot = self.state.disks[i as usize];
        debug_assert_eq!(t, self.event_time(i as usize));
        // t is min(collision, crossing), so the crossing comes first (or ties, which goes to
        // the crossing) exactly when t is before the collision or the crossing is at t too;
        // the crossing's own line is read only in the rare tie
        Ok(
            if t < slot.collision || self.crossings[i as usize] <= slot.collision {
                #[cfg(feature = "scan-counts")]
                scan_counts::set_kind(scan_counts::ScanKind::Crossing);
                self.counters.cell_crossings += 1;
                self.cross(i as usize);
                Control::Continue
            } else if self.state.disks[slot.partner as usize].count != slot.partner_count {
                // the partner collided since this was predicted: look again
                #[cfg(feature = "scan-counts")]
                scan_counts::set_kind(scan_counts::ScanKind::Stale);
                self.counters.stale_predictions += 1;
                self.predict(i as usize);
                Control::Continue
            } else {
                #[cfg(feature = "scan-counts")]
                scan_counts::set_kind(scan_counts::ScanKind::Collision);
                self.collide(i as usize, slot.partner as usize, observer)?
            },
        )
    }

    /// Whether disk i's pending event, due at t, is its cell crossing (as [`Self::execute`]
    /// decides it).
    #[inline(always)]
    fn crossing_first(&self, i: usize, t: f64) -> bool {
        let collision = self.state.disks[i].collision;
        t < collision || self.crossings[i] <= collision
    }

    /// Guards against an endless cascade of events at one instant (which round-off could cause in
    /// a corrupted state): that is reported, not looped on.
    #[inline(always)]
    fn note_time(&mut self, t: f64, i: u32) -> Result<(), EngineError> {
        if t == self.stall.0 {
            self.stall.1 += 1;
            let limit = 1_000_000 + 100 * self.state.n() as u64;
            if self.stall.1 > limit {
                return Err(EngineError::Stalled {
                    events: self.stall.1,
                    time: self.state.time(),
                    i,
                    j: self.state.disks[i as usize].partner,
                });
            }
        } else {
            self.stall = (t, 0);
        }
        Ok(())
    }

    /// Brings disk i's clock to now.
    #[inline(always)]
    fn advance_disk(&mut self, i: usize) {
        let now = self.state.now;
        let d = &mut self.state.disks[i];
        let dt = now - d.t;
        d.x += d.vx * dt;
        d.y += d.vy * dt;
        d.t = now;
    }

    /// Earliest collision of disk i (already at `now`) with any of `candidates`, as (time from
    /// now, partner), or `best` if none is earlier. Disk i itself may be among the candidates: a
    /// disk seen from itself has r = v = 0, which is never an approaching pair.
    #[inline(always)]
    fn scan(&self, i: usize, candidates: &[u32], shift: [f64; 2], best: (f64, u32)) -> (f64, u32) {
        let s = &self.state;
        let di = s.disks[i];
        // Each candidate's time is a fraction c/q with q > 0 (q = 0 means never); fractions are
        // compared by cross-multiplication so the loop needs no division, and the winner's time
        // is divided out once at the end (the same c/q as `pair_collision_time`).
        let (mut best_c, mut best_q, mut best_k) = if best.0.is_finite() {
            (best.0, 1.0, best.1)
        } else {
            (1.0, 0.0, best.1)
        };
        for &k in candidates {
            let dk = &s.disks[k as usize];
            let dt = s.now - dk.t;
            let rx = di.x - (dk.x + dk.vx * dt + shift[0]);
            let ry = di.y - (dk.y + dk.vy * dt + shift[1]);
            let (vx, vy) = (di.vx - dk.vx, di.vy - dk.vy);
            let b = rx * vx + ry * vy;
            let c = rx * rx + ry * ry - 1.0;
            let disc = b * b - (vx * vx + vy * vy) * c;
            let hits = b < 0.0 && disc > 0.0;
            let q = if hits { disc.max(0.0).sqrt() - b } else { 0.0 };
            let c = if c <= 0.0 { 0.0 } else { c };
            // selects, not a branch: which candidate wins is unpredictable
            let better = c * best_q < best_c * q;
            best_c = if better { c } else { best_c };
            best_q = if better { q } else { best_q };
            best_k = if better { k } else { best_k };
        }
        if best_q == 0.0 {
            (f64::INFINITY, best_k)
        } else {
            (best_c / best_q, best_k)
        }
    }

    /// [`Self::scan`] two candidates at a time in SSE2 lanes (part of every x86-64 processor):
    /// the same arithmetic, each lane keeping its own best, merged at the end. `candidates` has
    /// even length.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn scan_pairs_sse2(
        &self,
        i: usize,
        candidates: &[u32],
        shift_of: &[u8],
        shifts: &[[f64; 2]; 10],
        best: (f64, u32),
    ) -> (f64, u32) {
        self.scan_pairs_sse2_with::<true>(i, candidates, shift_of, shifts, best)
    }

    /// [`Self::scan_pairs_sse2`] of candidates all seen through the zero shift, without reading
    /// or adding it. Bitwise the same result: the shifted sum `(x + v dt) + 0.0` differs from
    /// `x + v dt` only when that is −0.0 (it becomes +0.0), which changes at most the sign of a
    /// zero `r`, and no comparison, root or winner depends on the sign of a zero (tested against
    /// the shifted scan in `scan_tests`).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn scan_pairs_sse2_unshifted(
        &self,
        i: usize,
        candidates: &[u32],
        best: (f64, u32),
    ) -> (f64, u32) {
        // only their length is read: the loop over (candidate pairs, shift pairs) stops at the
        // shorter of the two
        const NO_SHIFTS: [u8; 4 * 9 + 2] = [0; 4 * 9 + 2];
        self.scan_pairs_sse2_with::<false>(i, candidates, &NO_SHIFTS, &[[0.0; 2]; 10], best)
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn scan_pairs_sse2_with<const SHIFTED: bool>(
        &self,
        i: usize,
        candidates: &[u32],
        shift_of: &[u8],
        shifts: &[[f64; 2]; 10],
        best: (f64, u32),
    ) -> (f64, u32) {
        use std::arch::x86_64::*;
        debug_assert!(candidates.len() % 2 == 0 && shift_of.len() >= candidates.len());
        let s = &self.state;
        let di = s.disks[i];
        // SAFETY: SSE2 is part of the x86-64 baseline; every load reads 16 bytes inside one
        // `Disk` through a pointer derived from a reference to the whole disk (`load_pair`).
        unsafe {
            let splat = |x: f64| _mm_set1_pd(x);
            let (xi, yi, vxi, vyi) = (splat(di.x), splat(di.y), splat(di.vx), splat(di.vy));
            let now = splat(s.now);
            let zero = _mm_setzero_pd();
            let one = splat(1.0);
            let (init_c, init_q) = if best.0.is_finite() {
                (best.0, 1.0)
            } else {
                (1.0, 0.0)
            };
            let mut best_c = splat(init_c);
            let mut best_q = splat(init_q);
            let mut best_k = [best.1; 2];
            for (pair, sh) in candidates.chunks_exact(2).zip(shift_of.chunks_exact(2)) {
                let (d0, d1) = (&s.disks[pair[0] as usize], &s.disks[pair[1] as usize]);
                let p0 = load_pair(d0, POSITION_OFFSET);
                let p1 = load_pair(d1, POSITION_OFFSET);
                let v0 = load_pair(d0, VELOCITY_OFFSET);
                let v1 = load_pair(d1, VELOCITY_OFFSET);
                let xk = _mm_unpacklo_pd(p0, p1);
                let yk = _mm_unpackhi_pd(p0, p1);
                let vxk = _mm_unpacklo_pd(v0, v1);
                let vyk = _mm_unpackhi_pd(v0, v1);
                let dt = _mm_sub_pd(now, _mm_set_pd(d1.t, d0.t));
                // the same sums in the same order as the scalar scan
                let mut xk = _mm_add_pd(xk, _mm_mul_pd(vxk, dt));
                let mut yk = _mm_add_pd(yk, _mm_mul_pd(vyk, dt));
                if SHIFTED {
                    let (s0, s1) = (shifts[sh[0] as usize], shifts[sh[1] as usize]);
                    xk = _mm_add_pd(xk, _mm_set_pd(s1[0], s0[0]));
                    yk = _mm_add_pd(yk, _mm_set_pd(s1[1], s0[1]));
                }
                let rx = _mm_sub_pd(xi, xk);
                let ry = _mm_sub_pd(yi, yk);
                let vx = _mm_sub_pd(vxi, vxk);
                let vy = _mm_sub_pd(vyi, vyk);
                let b = _mm_add_pd(_mm_mul_pd(rx, vx), _mm_mul_pd(ry, vy));
                let c = _mm_sub_pd(_mm_add_pd(_mm_mul_pd(rx, rx), _mm_mul_pd(ry, ry)), one);
                let v2 = _mm_add_pd(_mm_mul_pd(vx, vx), _mm_mul_pd(vy, vy));
                let disc = _mm_sub_pd(_mm_mul_pd(b, b), _mm_mul_pd(v2, c));
                let hits = _mm_and_pd(_mm_cmplt_pd(b, zero), _mm_cmpgt_pd(disc, zero));
                let q = _mm_and_pd(hits, _mm_sub_pd(_mm_sqrt_pd(_mm_max_pd(disc, zero)), b));
                let c = _mm_max_pd(c, zero);
                let better = _mm_cmplt_pd(_mm_mul_pd(c, best_q), _mm_mul_pd(best_c, q));
                best_c = _mm_or_pd(_mm_and_pd(better, c), _mm_andnot_pd(better, best_c));
                best_q = _mm_or_pd(_mm_and_pd(better, q), _mm_andnot_pd(better, best_q));
                let mask = _mm_movemask_pd(better);
                best_k[0] = if mask & 1 != 0 { pair[0] } else { best_k[0] };
                best_k[1] = if mask & 2 != 0 { pair[1] } else { best_k[1] };
            }
            let mut cs = [0.0; 2];
            let mut qs = [0.0; 2];
            _mm_storeu_pd(cs.as_mut_ptr(), best_c);
            _mm_storeu_pd(qs.as_mut_ptr(), best_q);
            // lane 1 wins only if strictly earlier, like a later candidate in the scalar loop
            let lane = usize::from(cs[1] * qs[0] < cs[0] * qs[1]);
            if qs[lane] == 0.0 {
                (f64::INFINITY, best_k[lane])
            } else {
                (cs[lane] / qs[lane], best_k[lane])
            }
        }
    }

    /// The cell at offset (ox, oy) ∈ {−1, 0, 1}² from (cx, cy), and the shift that puts its
    /// disks at their image next to (cx, cy). Partners are always seen through the image that
    /// the cell offset gives, never by a minimum-image rule: a pair's minimum image can change
    /// between events (when its separation passes L/2) and the prediction would then be stale
    /// with nothing to trigger a new one. On grids of one or two cells per side the same cell
    /// appears under several offsets, each with its own image, so every image is checked.
    #[inline(always)]
    fn neighbour(&self, cx: usize, cy: usize, ox: isize, oy: isize) -> (usize, [f64; 2]) {
        let grid = &self.state.grid;
        let along = |c: usize, o: isize, count: usize, l: f64| -> (usize, f64) {
            let raw = c as isize + o;
            if raw < 0 {
                ((raw + count as isize) as usize, -l)
            } else if raw as usize >= count {
                (raw as usize - count, l)
            } else {
                (raw as usize, 0.0)
            }
        };
        let (x, sx) = along(cx, ox, grid.cells[0], self.state.box_size[0]);
        let (y, sy) = along(cy, oy, grid.cells[1], self.state.box_size[1]);
        (grid.index(x, y), [sx, sy])
    }

    /// Earliest collision of disk i with the disks of the given cells (each with its image
    /// shift). On x86-64 with four-slot cells the members are first copied into one list (four
    /// slots per cell, unconditionally), so the pair loop runs once with one exit instead of once
    /// per cell with an unpredictable trip count, two candidates per step.
    #[inline(always)]
    fn scan_cells(&self, i: usize, cells: &[(usize, [f64; 2])], best: (f64, u32)) -> (f64, u32) {
        let found = self.scan_block(i, cells, best);
        #[cfg(feature = "scan-counts")]
        self.note_scan(i, cells, found);
        found
    }

    /// Counts a scan of disk i over `cells` that found `found` (feature `scan-counts`).
    #[cfg(feature = "scan-counts")]
    fn note_scan(&self, i: usize, cells: &[(usize, [f64; 2])], found: (f64, u32)) {
        let grid = &self.state.grid;
        let disks = &self.state.disks;
        scan_counts::note(
            self.state.n(),
            i,
            cells.len(),
            cells.iter().flat_map(|&(c, shift)| {
                grid.members(c)
                    .iter()
                    .map(move |&k| (k, disks[k as usize].count, shift))
            }),
            found.1,
        );
    }

    /// [`Self::scan_cells`] itself.
    #[inline(always)]
    fn scan_block(&self, i: usize, cells: &[(usize, [f64; 2])], best: (f64, u32)) -> (f64, u32) {
        let grid = &self.state.grid;
        #[cfg(target_arch = "x86_64")]
        if grid.capacity == 4 && cells.len() <= 9 {
            let mut ids = [0u32; 4 * 9 + 1];
            let mut shift_of = [0u8; 4 * 9 + 1];
            // slot 9 stays a zero shift, for the padding
            let mut shifts = [[0.0; 2]; 10];
            let mut len = 0;
            for (n, &(c, shift)) in cells.iter().enumerate() {
                ids[len..len + 4].copy_from_slice(&grid.members[4 * c..4 * c + 4]);
                shift_of[len..len + 4].fill(n as u8);
                shifts[n] = shift;
                len += grid.len[c] as usize;
            }
            // pad to an even count with disk i itself (unshifted), which never collides with
            // itself
            ids[len] = i as u32;
            shift_of[len] = 9;
            return self.scan_pairs_sse2(i, &ids[..len + (len & 1)], &shift_of, &shifts, best);
        }
        cells.iter().fold(best, |b, &(c, shift)| {
            self.scan(i, grid.members(c), shift, b)
        })
    }

    /// Time from now until disk i (at `now`) leaves its cell, and the direction.
    #[inline(always)]
    fn crossing_time(&self, i: usize) -> (f64, u32) {
        let s = &self.state;
        let d = &s.disks[i];
        let (cx, cy) = CellGrid::coords(d.cell);
        let [wx, wy] = s.grid.width;
        let along = |v: f64, p: f64, c: usize, w: f64, plus: u32| -> (f64, u32) {
            if v > 0.0 {
                ((((c + 1) as f64 * w - p) / v).max(0.0), plus)
            } else if v < 0.0 {
                (((c as f64 * w - p) / v).max(0.0), plus + 1)
            } else {
                (f64::INFINITY, plus)
            }
        };
        let tx = along(d.vx, d.x, cx, wx, 0);
        let ty = along(d.vy, d.y, cy, wy, 2);
        if ty.0 < tx.0 {
            ty
        } else {
            tx
        }
    }

    /// Full prediction for disk i (its clock is brought to `now` first): all partners in the
    /// 3 × 3 block and the next crossing; updates its queue key.
    fn predict(&mut self, i: usize) {
        self.advance_disk(i);
        let (cx, cy) = CellGrid::coords(self.state.disks[i].cell);
        #[cfg(target_arch = "x86_64")]
        let best = match self.interior_block(cx, cy) {
            Some(cells) if self.state.grid.capacity == 4 => self.scan_unshifted(i, &cells),
            _ => self.scan_around(i, cx, cy),
        };
        #[cfg(not(target_arch = "x86_64"))]
        let best = self.scan_around(i, cx, cy);
        self.store_collision(i, best);
        self.store_crossing(i);
    }

    /// The 3 × 3 block around cell (cx, cy), each cell with its image shift, in the order every
    /// full prediction scans them (rows from −y up, each from −x).
    #[inline(always)]
    fn block(&self, cx: usize, cy: usize) -> [(usize, [f64; 2]); 9] {
        let mut cells = [(0usize, [0.0; 2]); 9];
        for (k, cell) in cells.iter_mut().enumerate() {
            *cell = self.neighbour(cx, cy, k as isize % 3 - 1, k as isize / 3 - 1);
        }
        cells
    }

    /// Earliest collision of disk i with the disks of the 3 × 3 block around (cx, cy).
    #[inline(always)]
    fn scan_around(&self, i: usize, cx: usize, cy: usize) -> (f64, u32) {
        self.scan_cells(i, &self.block(cx, cy), (f64::INFINITY, NONE))
    }

    /// [`Self::scan_cells`] of cells that are all seen through the zero shift (no cell of the
    /// list across the box edge from disk i's cell), on four-slot cells: the members are
    /// gathered from the cell indices alone, with no image shift per cell, and the pair loop
    /// neither reads nor adds one. The same candidates in the same order through the same
    /// (zero) shift: the same result to the bit. Most blocks are such; this and the shift-free loop
    /// take a fifth of the instructions off a collision (BENCHMARKS.md, issue 20 item 2).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn scan_unshifted(&self, i: usize, cells: &[usize]) -> (f64, u32) {
        let grid = &self.state.grid;
        debug_assert!(grid.capacity == 4 && cells.len() <= 9);
        let mut ids = [0u32; 4 * 9 + 1];
        let mut len = 0;
        for &c in cells {
            ids[len..len + 4].copy_from_slice(&grid.members[4 * c..4 * c + 4]);
            len += grid.len[c] as usize;
        }
        // pad to an even count with disk i itself, which never collides with itself
        ids[len] = i as u32;
        let found =
            self.scan_pairs_sse2_unshifted(i, &ids[..len + (len & 1)], (f64::INFINITY, NONE));
        #[cfg(feature = "scan-counts")]
        {
            let listed: Vec<(usize, [f64; 2])> = cells.iter().map(|&c| (c, [0.0; 2])).collect();
            self.note_scan(i, &listed, found);
        }
        found
    }

    /// The indices of the three cells that newly border disk i after it crossed into (cx, cy)
    /// along `axis` in direction `step`, in the order [`Self::cross`] scans them, if none of them
    /// is across the box edge.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn interior_strip(&self, cx: usize, cy: usize, axis: usize, step: isize) -> Option<[usize; 3]> {
        let [nx, ny] = self.state.grid.cells;
        let index = |x: usize, y: usize| self.state.grid.index(x, y);
        if axis == 0 {
            let x = cx.checked_add_signed(step).filter(|&x| x < nx)?;
            if !(1..ny - 1).contains(&cy) {
                return None;
            }
            let centre = index(x, cy);
            Some([centre - nx, centre, centre + nx])
        } else {
            let y = cy.checked_add_signed(step).filter(|&y| y < ny)?;
            if !(1..nx - 1).contains(&cx) {
                return None;
            }
            let centre = index(cx, y);
            Some([centre - 1, centre, centre + 1])
        }
    }

    /// The nine cell indices of the 3 × 3 block around (cx, cy) in the order of
    /// [`Self::block`], if none of them is across the box edge.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn interior_block(&self, cx: usize, cy: usize) -> Option<[usize; 9]> {
        let [nx, ny] = self.state.grid.cells;
        if !((1..nx - 1).contains(&cx) && (1..ny - 1).contains(&cy)) {
            return None;
        }
        let centre = self.state.grid.index(cx, cy);
        let (below, above) = (centre - nx, centre + nx);
        Some([
            below - 1,
            below,
            below + 1,
            centre - 1,
            centre,
            centre + 1,
            above - 1,
            above,
            above + 1,
        ])
    }

    #[inline(always)]
    fn store_collision(&mut self, i: usize, best: (f64, u32)) {
        let now = self.state.now;
        if best.1 == NONE {
            let slot = &mut self.state.disks[i];
            slot.collision = f64::INFINITY;
            slot.partner = NONE;
        } else {
            let partner_count = self.state.disks[best.1 as usize].count;
            let slot = &mut self.state.disks[i];
            slot.collision = now + best.0;
            slot.partner = best.1;
            slot.partner_count = partner_count;
        }
    }

    #[inline(always)]
    fn store_crossing(&mut self, i: usize) {
        let (dt, direction) = self.crossing_time(i);
        self.crossings[i] = self.state.now + dt;
        self.directions[i] = direction as u8;
        self.queue.set(i as u32, self.event_time(i));
    }

    /// Time of disk i's pending event: its collision or its crossing, whichever comes first.
    #[inline(always)]
    fn event_time(&self, i: usize) -> f64 {
        self.state.disks[i].collision.min(self.crossings[i])
    }

    /// Disk i moves into the neighbouring cell. Only the three cells that newly border it can
    /// hold partners not yet considered; the stored collision stays (a stale one is re-checked
    /// when it comes due).
    fn cross(&mut self, i: usize) {
        self.advance_disk(i);
        let direction = self.directions[i];
        let grid = &self.state.grid;
        let [nx, ny] = grid.cells;
        let packed = self.state.disks[i].cell;
        let (cx, cy) = CellGrid::coords(packed);
        let (axis, step): (usize, isize) = match direction {
            0 => (0, 1),
            1 => (0, -1),
            2 => (1, 1),
            _ => (1, -1),
        };
        let count = grid.cells[axis];
        let old = if axis == 0 { cx } else { cy };
        let new = CellGrid::wrap(old, step, count);
        // leaving the last cell for the first (or back) means crossing the box edge: fold
        let wrapped = if step > 0 { new <= old } else { new >= old };
        if wrapped {
            self.fold(i, axis, step as i32);
        }
        let (ncx, ncy) = if axis == 0 { (new, cy) } else { (cx, new) };
        let grid = &mut self.state.grid;
        grid.remove(i as u32, packed);
        let cell = grid.insert(i as u32, ncx, ncy);
        self.state.disks[i].cell = cell;
        self.queue.place(i as u32, cell);
        if nx >= 3 && ny >= 3 {
            let strip = || {
                [-1isize, 0, 1].map(|o| {
                    if axis == 0 {
                        self.neighbour(ncx, ncy, step, o)
                    } else {
                        self.neighbour(ncx, ncy, o, step)
                    }
                })
            };
            #[cfg(target_arch = "x86_64")]
            let best = match self.interior_strip(ncx, ncy, axis, step) {
                Some(cells) if self.state.grid.capacity == 4 => self.scan_unshifted(i, &cells),
                _ => self.scan_cells(i, &strip(), (f64::INFINITY, NONE)),
            };
            #[cfg(not(target_arch = "x86_64"))]
            let best = self.scan_cells(i, &strip(), (f64::INFINITY, NONE));
            // a fresh prediction replaces the stored one only if earlier; the stored one keeps its
            // partner's count, so if it went stale it is re-checked when due
            if self.state.now + best.0 < self.state.disks[i].collision {
                self.store_collision(i, best);
            }
            self.store_crossing(i);
        } else {
            self.predict(i);
        }
    }

    fn fold(&mut self, i: usize, axis: usize, direction: i32) {
        let l = self.state.box_size[axis];
        let d = &mut self.state.disks[i];
        let p = if axis == 0 { &mut d.x } else { &mut d.y };
        *p -= direction as f64 * l;
        self.state.images[i][axis] += direction;
    }

    fn collide<O: Observer>(
        &mut self,
        i: usize,
        j: usize,
        observer: &mut O,
    ) -> Result<Control, EngineError> {
        self.advance_disk(i);
        self.advance_disk(j);
        let s = &mut self.state;
        let (a, b) = (s.disks[i], s.disks[j]);
        let mut rx = a.x - b.x;
        let mut ry = a.y - b.y;
        if rx > s.half_box[0] {
            rx -= s.box_size[0];
        } else if rx < -s.half_box[0] {
            rx += s.box_size[0];
        }
        if ry > s.half_box[1] {
            ry -= s.box_size[1];
        } else if ry < -s.half_box[1] {
            ry += s.box_size[1];
        }
        let r2 = rx * rx + ry * ry;
        if r2 < (1.0 - OVERLAP_TOLERANCE) * (1.0 - OVERLAP_TOLERANCE) {
            return Err(EngineError::Overlap {
                i: i as u32,
                j: j as u32,
                time: s.time(),
                overlap: 1.0 - r2.sqrt(),
            });
        }
        if r2 > (1.0 + CONTACT_TOLERANCE) * (1.0 + CONTACT_TOLERANCE) {
            return Err(EngineError::NotInContact {
                i: i as u32,
                j: j as u32,
                time: s.time(),
                distance: r2.sqrt(),
            });
        }
        let bdot = rx * (a.vx - b.vx) + ry * (a.vy - b.vy);
        if bdot >= 0.0 {
            // a grazing pair that round-off turned into a miss: nothing happens
            self.predict(i);
            return Ok(Control::Continue);
        }
        // δv_i = −(v_ij · r̂) r̂, with |r|² from the actual separation so energy is conserved
        // to round-off even if |r| differs from σ by round-off.
        let f = bdot / r2;
        let dv = [-f * rx, -f * ry];
        s.disks[i].vx += dv[0];
        s.disks[i].vy += dv[1];
        s.disks[j].vx -= dv[0];
        s.disks[j].vy -= dv[1];
        s.disks[i].count = s.disks[i].count.wrapping_add(1);
        s.disks[j].count = s.disks[j].count.wrapping_add(1);
        s.collisions += 1;
        #[cfg(feature = "scan-counts")]
        {
            scan_counts::forget(i);
            scan_counts::forget(j);
        }
        self.predict(i);
        self.predict(j);
        let event = Collision {
            time: self.state.time(),
            i: i as u32,
            j: j as u32,
            r_ij: [rx, ry],
            dv_i: dv,
        };
        observer
            .collision(&event, &self.state)
            .map_err(EngineError::Observer)
    }

    /// A fresh queue holding every disk's event (after rebasing).
    fn rebuild_queue(&mut self) {
        self.queue = self.queue.emptied(self.state.n());
        for i in 0..self.state.n() {
            self.queue.set(i as u32, self.event_time(i));
        }
    }

    /// Brings every clock to now and restarts internal time at zero. All stored times shift by
    /// the same amount; for times up to twice `now` the subtraction is exact (Sterbenz).
    fn rebase(&mut self) {
        let now = self.state.now;
        for i in 0..self.state.n() {
            self.advance_disk(i);
            self.state.disks[i].t = 0.0;
        }
        for d in &mut self.state.disks {
            d.collision -= now;
        }
        for crossing in &mut self.crossings {
            *crossing -= now;
        }
        self.rebuild_queue();
        self.stall.0 -= now;
        self.state.epoch += now;
        self.state.now = 0.0;
    }
}

#[cfg(test)]
mod scan_tests {
    //! The engine predicts collisions with `scan` (scalar) or `scan_pairs_sse2`, not with the
    //! public `pair_collision_time` that the prediction tests exercise: all three must agree.
    use super::*;
    use crate::config::Lattice;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha20Rng;

    /// Candidates per trial: odd counts are padded like `scan_cells` pads them.
    const CANDIDATES: usize = 12;

    fn random_in(rng: &mut ChaCha20Rng, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * rng.random::<f64>()
    }

    /// Disk 0 at the origin at `now`; candidates around it at distances 0.9–3σ (some
    /// overlapping, most not), on their own clocks, each seen through one of a few image shifts.
    fn random_neighbourhood(
        sim: &mut Simulation,
        rng: &mut ChaCha20Rng,
    ) -> (Vec<u32>, Vec<u8>, [[f64; 2]; 10]) {
        let now = random_in(rng, 0.0, 5.0);
        sim.state.now = now;
        let mut shifts = [[0.0; 2]; 10];
        for s in shifts.iter_mut().take(9) {
            *s = [
                random_in(rng, -1.0, 1.0).round() * 20.0,
                random_in(rng, -1.0, 1.0).round() * 20.0,
            ];
        }
        let d0 = &mut sim.state.disks[0];
        (d0.x, d0.y, d0.t) = (0.0, 0.0, now);
        (d0.vx, d0.vy) = (random_in(rng, -2.0, 2.0), random_in(rng, -2.0, 2.0));
        let mut ids = Vec::new();
        let mut shift_of = Vec::new();
        for k in 1..=CANDIDATES {
            let shift = rng.random_range(0..9u8);
            let s = shifts[shift as usize];
            let (dist, angle) = (random_in(rng, 0.9, 3.0), random_in(rng, 0.0, 6.3));
            let (vx, vy) = (random_in(rng, -2.0, 2.0), random_in(rng, -2.0, 2.0));
            let age = random_in(rng, 0.0, 1.0);
            let d = &mut sim.state.disks[k];
            // placed so that at `now`, through its shift, it sits at distance `dist`
            (d.vx, d.vy, d.t) = (vx, vy, now - age);
            d.x = dist * angle.cos() - s[0] - vx * age;
            d.y = dist * angle.sin() - s[1] - vy * age;
            ids.push(k as u32);
            shift_of.push(shift);
        }
        (ids, shift_of, shifts)
    }

    /// Each candidate's collision time by `pair_collision_time`.
    fn reference_times(
        sim: &Simulation,
        ids: &[u32],
        shift_of: &[u8],
        shifts: &[[f64; 2]; 10],
    ) -> Vec<(f64, u32)> {
        let s = &sim.state;
        let di = s.disks[0];
        ids.iter()
            .zip(shift_of)
            .map(|(&k, &sh)| {
                let dk = &s.disks[k as usize];
                let dt = s.now - dk.t;
                let shift = shifts[sh as usize];
                let r = [
                    di.x - (dk.x + dk.vx * dt + shift[0]),
                    di.y - (dk.y + dk.vy * dt + shift[1]),
                ];
                (pair_collision_time(r, [di.vx - dk.vx, di.vy - dk.vy]), k)
            })
            .collect()
    }

    #[test]
    fn scalar_scan_sse2_scan_and_pair_collision_time_agree_on_random_pairs() {
        let seed = 20261215;
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let config = SystemConfig {
            n: 64,
            nu: 0.1,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let mut sim = Simulation::new(&config).unwrap();
        let (mut hits, mut overlaps) = (0, 0);
        for trial in 0..20_000 {
            let (ids, shift_of, shifts) = random_neighbourhood(&mut sim, &mut rng);
            let len = rng.random_range(1..=CANDIDATES);
            let (ids, shift_of) = (&ids[..len], &shift_of[..len]);
            let times = reference_times(&sim, ids, shift_of, &shifts);
            let expected = times.iter().fold(f64::INFINITY, |a, &(t, _)| a.min(t));
            hits += usize::from(expected.is_finite());
            overlaps += usize::from(expected == 0.0);
            let context = || format!("seed {seed}, trial {trial}, {len} candidates");

            // scalar: candidates grouped by shift, one call per group, as `scan_cells` does
            let mut scalar = (f64::INFINITY, NONE);
            for sh in 0..9u8 {
                let group: Vec<u32> = ids
                    .iter()
                    .zip(shift_of)
                    .filter(|&(_, &s)| s == sh)
                    .map(|(&k, _)| k)
                    .collect();
                scalar = sim.scan(0, &group, shifts[sh as usize], scalar);
            }
            assert_agrees(scalar, expected, &times, &context);

            #[cfg(target_arch = "x86_64")]
            {
                // padded with disk 0 itself through the zero shift in slot 9, like `scan_cells`
                let mut padded_ids = ids.to_vec();
                let mut padded_shifts = shift_of.to_vec();
                if len % 2 == 1 {
                    padded_ids.push(0);
                    padded_shifts.push(9);
                }
                let sse2 = sim.scan_pairs_sse2(
                    0,
                    &padded_ids,
                    &padded_shifts,
                    &shifts,
                    (f64::INFINITY, NONE),
                );
                assert_agrees(sse2, expected, &times, &context);
            }
        }
        // the trials must exercise both outcomes and immediate (overlap) collisions
        assert!(hits > 2_000 && hits < 19_000, "hits {hits} (seed {seed})");
        assert!(overlaps > 100, "overlapping pairs {overlaps} (seed {seed})");
    }

    /// Blocks off the box edge are scanned without image shifts (`scan_unshifted`): that must be
    /// bit for bit the shifted scan through the zero shift [`Simulation::neighbour`] gives them.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn unshifted_sse2_scan_is_bitwise_the_shifted_scan_through_zero_shifts() {
        let seed = 20261219;
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let config = SystemConfig {
            n: 64,
            nu: 0.1,
            lattice: Lattice::Square,
            seed: 1,
            cells: None,
        };
        let mut sim = Simulation::new(&config).unwrap();
        let (mut hits, mut overlaps, mut scans) = (0, 0, 0);
        for trial in 0..20_000 {
            let (ids, shift_of, shifts) = random_neighbourhood(&mut sim, &mut rng);
            // the candidates placed through a zero shift, which is then the right image for them
            let (ids, shift_of): (Vec<u32>, Vec<u8>) = ids
                .iter()
                .zip(&shift_of)
                .filter(|&(_, &sh)| shifts[sh as usize] == [0.0; 2])
                .unzip();
            if ids.is_empty() {
                continue;
            }
            scans += 1;
            let times = reference_times(&sim, &ids, &shift_of, &shifts);
            let expected = times.iter().fold(f64::INFINITY, |a, &(t, _)| a.min(t));
            hits += usize::from(expected.is_finite());
            overlaps += usize::from(expected == 0.0);
            let context = || format!("seed {seed}, trial {trial}, {} candidates", ids.len());
            // padded like the engine pads: with disk 0 itself
            let mut padded = ids.clone();
            if padded.len() % 2 == 1 {
                padded.push(0);
            }
            // all through slot 9, the +0.0 shift that `neighbour` gives a cell off the edge
            let zero_shifts = [[0.0; 2]; 10];
            let through_zero = [9u8; 4 * 9 + 2];
            let none = (f64::INFINITY, NONE);
            let shifted = sim.scan_pairs_sse2(0, &padded, &through_zero, &zero_shifts, none);
            let unshifted = sim.scan_pairs_sse2_unshifted(0, &padded, none);
            assert!(
                (shifted.0.to_bits(), shifted.1) == (unshifted.0.to_bits(), unshifted.1),
                "{}: shifted {shifted:?}, unshifted {unshifted:?}",
                context()
            );
            assert_agrees(unshifted, expected, &times, &context);
        }
        assert!(scans > 15_000, "scans {scans} (seed {seed})");
        assert!(hits > 2_000, "hits {hits} (seed {seed})");
        assert!(overlaps > 100, "overlapping pairs {overlaps} (seed {seed})");
    }

    /// The scan's time equals the earliest reference time to a few ulps, and its partner is a
    /// candidate with that time (two overlapping pairs both collide at 0: either may win,
    /// depending on the order of the scan).
    fn assert_agrees(
        got: (f64, u32),
        expected: f64,
        times: &[(f64, u32)],
        context: &impl Fn() -> String,
    ) {
        if expected.is_infinite() {
            assert!(
                got.0.is_infinite(),
                "{}: got {got:?}, expected none",
                context()
            );
            return;
        }
        let tolerance = 4.0 * f64::EPSILON * expected;
        assert!(
            (got.0 - expected).abs() <= tolerance,
            "{}: time {} vs {expected}",
            context(),
            got.0
        );
        let partner_time = times.iter().find(|&&(_, k)| k == got.1).map(|&(t, _)| t);
        assert!(
            partner_time.is_some_and(|t| (t - expected).abs() <= tolerance),
            "{}: partner {} has time {partner_time:?}, the earliest is {expected}",
            context(),
            got.1
        );
    }
}
