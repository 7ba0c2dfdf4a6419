//! Domain-local event processing, a prototype (issue 20, docs/domain-local.md steps 1–2).
//!
//! The box is tiled into square domains of cells, each with its own calendar of its disks'
//! events (ids stay global). [`DomainQueue`] is an [`EventQueue`]: behind [`Simulation::advance`]
//! it gives the global (time, id) order, so a run through it is the reference queue's run to the
//! bit. [`Simulation::advance_domains`] is the scheduler of the note: each domain runs its
//! *interior* events (footprint clear of every domain border by two cells) in its own order until
//! its next *edge* event; edge events run in global order; collisions reach the observer in
//! global (time, id) order through a buffer. It counts what it did ([`DomainRun`]), among it the
//! events a domain executed *late* (before an event it had already executed), which the note's
//! first exactness argument overlooked (docs/domain-local.md, "The exactness argument"): every
//! event is therefore checked against per-cell stamps of what later events read and wrote, and a
//! conflict fails the call, is counted, or replays the window in global order ([`OnConflict`]).

use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};

use super::{Advanced, Simulation, POLL_EVERY_EVENTS, REBASE_AFTER};
use crate::error::EngineError;
use crate::observer::{Collision, Control, Observer, ObserverResult};
use crate::queue::{Calendar, EventQueue, Links};
use crate::state::{CellGrid, State};

/// The narrowest domain, in cells: an interior event's disks sit at least three cells inside
/// it, which leaves a domain of 7 cells one column of them.
pub const MIN_DOMAIN_CELLS: usize = 7;

/// Cells between a domain's border and the cell of a disk whose event may be interior: the
/// disk's 3 × 3 block (and its partner's) then stays two cells clear of the border, out of reach
/// of any event of a neighbouring domain (which reads at most two cells past its own border).
const INTERIOR_MARGIN: usize = 3;

/// A partner whose cell is farther than this many cells (along either axis) from its disk's is
/// not in contact with it: the prediction is stale, decided without reading the partner's count.
const NEAR_CELLS: usize = 2;

/// Square domains of `side` cells over a grid; the last domain of a row or column takes the
/// remainder (it is `side` to `2 side − 1` cells wide). An axis with one domain has no border.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Tiling {
    cells: [usize; 2],
    side: usize,
    count: [usize; 2],
}

impl Tiling {
    /// One domain: the whole box.
    fn whole() -> Self {
        Tiling {
            cells: [1, 1],
            side: usize::MAX,
            count: [1, 1],
        }
    }

    fn new(cells: [usize; 2], side: usize) -> Self {
        Tiling {
            cells,
            side,
            count: cells.map(|c| (c / side).max(1)),
        }
    }

    fn domains(&self) -> usize {
        self.count[0] * self.count[1]
    }

    /// (domain column or row, position inside it, its width) of cell coordinate c on axis a.
    #[inline(always)]
    fn along(&self, c: usize, a: usize) -> (usize, usize, usize) {
        let k = (c / self.side).min(self.count[a] - 1);
        let start = k * self.side;
        let width = if k + 1 == self.count[a] {
            self.cells[a] - start
        } else {
            self.side
        };
        (k, c - start, width)
    }

    #[inline(always)]
    fn domain(&self, packed: u32) -> u32 {
        let (cx, cy) = CellGrid::coords(packed);
        (self.along(cy, 1).0 * self.count[0] + self.along(cx, 0).0) as u32
    }

    /// Whether the cell lies in domain d at least `margin` cells from each of its borders.
    #[inline(always)]
    fn inside(&self, packed: u32, d: u32, margin: usize) -> bool {
        if self.domain(packed) != d {
            return false;
        }
        let (cx, cy) = CellGrid::coords(packed);
        [(cx, 0), (cy, 1)].into_iter().all(|(c, a)| {
            let (_, at, width) = self.along(c, a);
            self.count[a] == 1 || (at >= margin && at + margin < width)
        })
    }

    /// Whether two cells are within [`NEAR_CELLS`] of each other along both axes (periodic).
    #[inline(always)]
    fn near(&self, a: u32, b: u32) -> bool {
        let (a, b) = (CellGrid::coords(a), CellGrid::coords(b));
        [(a.0, b.0, 0), (a.1, b.1, 1)]
            .into_iter()
            .all(|(p, q, axis)| {
                let d = p.abs_diff(q);
                d.min(self.cells[axis] - d) <= NEAR_CELLS
            })
    }

    /// The domains of the 3 × 3 block of domains around d, each once.
    fn neighbourhood(&self, d: u32, out: &mut Vec<u32>) {
        out.clear();
        let (dx, dy) = (d as usize % self.count[0], d as usize / self.count[0]);
        for oy in [self.count[1] - 1, 0, 1] {
            for ox in [self.count[0] - 1, 0, 1] {
                let n =
                    ((dy + oy) % self.count[1] * self.count[0] + (dx + ox) % self.count[0]) as u32;
                if !out.contains(&n) {
                    out.push(n);
                }
            }
        }
    }
}

/// Non-negative doubles (including +∞) order like their bit patterns.
fn bits(time: f64) -> u64 {
    debug_assert!(time >= 0.0, "negative or NaN event time {time}");
    time.to_bits()
}

/// One calendar per domain — [`crate::CalendarQueue`]'s buckets, with the per-id link arrays
/// shared by all of them and the ids global — and the ordered set of the calendars' heads: the
/// earliest head is the global minimum, so as an [`EventQueue`] it gives the global (time, id)
/// order like every queue. A disk's key is filed in the calendar of the domain of its cell
/// ([`EventQueue::place`]). A calendar's head may move before the time it has read up to (a late
/// event): such a key is filed in the bucket being read, where the scan finds it first.
#[derive(Debug, Clone)]
pub struct DomainQueue {
    tiling: Tiling,
    links: Links,
    domain_of: Vec<u32>,
    calendars: Vec<Calendar>,
    /// Each non-empty domain's earliest (time bits, id, domain), for the domains not in
    /// `stale` (the domain in the key: a disk that moved is briefly the head of two).
    heads: BTreeSet<(u64, u32, u32)>,
    head_of: Vec<Option<(u64, u32, u32)>>,
    /// Domains whose calendar changed since their head was last read.
    stale: Vec<u32>,
    is_stale: Vec<bool>,
    /// What the domain scheduler executed so far.
    run: DomainRun,
    /// Cells between a domain border and the disk of an interior event ([`INTERIOR_MARGIN`];
    /// thinner only in tests, to make the schedule break the global order).
    margin: usize,
    /// Which edge event runs next.
    order: EdgeOrder,
}

/// Which edge event [`Simulation::advance_domains`] runs next once every domain has run its
/// interior events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeOrder {
    /// The earliest of all domains' (the default): edge events in global order.
    Global,
    /// The domain of the last event again while its next edge event is earlier than every
    /// neighbouring domain's (edge events in global order among neighbours only, as the design
    /// note has it), else the earliest of all: longer visits to one domain.
    Neighbours,
}

impl DomainQueue {
    fn tiled(tiling: Tiling, domain_of: Vec<u32>) -> Self {
        let domains = tiling.domains();
        let mut members = vec![0usize; domains];
        for &d in &domain_of {
            members[d as usize] += 1;
        }
        let mut q = DomainQueue {
            tiling,
            links: Links::new(domain_of.len()),
            calendars: members
                .iter()
                .map(|&m| Calendar::new(m.next_power_of_two().max(16)))
                .collect(),
            domain_of,
            heads: BTreeSet::new(),
            head_of: vec![None; domains],
            stale: (0..domains as u32).collect(),
            is_stale: vec![true; domains],
            run: DomainRun::default(),
            margin: INTERIOR_MARGIN,
            order: EdgeOrder::Global,
        };
        for id in 0..q.domain_of.len() as u32 {
            q.calendars[q.domain_of[id as usize] as usize].insert(&mut q.links, id);
        }
        q
    }

    fn touch(&mut self, d: u32) {
        if !self.is_stale[d as usize] {
            self.is_stale[d as usize] = true;
            self.stale.push(d);
        }
    }

    /// Reads the heads of the domains whose calendars changed.
    fn refresh(&mut self) {
        while let Some(d) = self.stale.pop() {
            self.is_stale[d as usize] = false;
            if let Some(old) = self.head_of[d as usize].take() {
                self.heads.remove(&old);
            }
            if let Some((id, t)) = self.calendars[d as usize].first(&mut self.links) {
                self.heads.insert((bits(t), id, d));
                self.head_of[d as usize] = Some((bits(t), id, d));
            }
        }
    }

    /// The earliest (id, time) of domain d's calendar.
    fn head(&mut self, d: u32) -> Option<(u32, f64)> {
        self.calendars[d as usize].first(&mut self.links)
    }

    /// Disk `id`'s key.
    fn key(&self, id: u32) -> f64 {
        self.links.keys[id as usize]
    }

    /// How many domains the box is cut into.
    pub fn domains(&self) -> usize {
        self.tiling.domains()
    }

    /// The domain whose calendar holds disk `id`'s event.
    pub fn domain_of(&self, id: u32) -> u32 {
        self.domain_of[id as usize]
    }
}

impl EventQueue for DomainQueue {
    /// One domain (the whole box) until [`Simulation::split_into_domains`] tiles it.
    fn new(n: usize) -> Self {
        Self::tiled(Tiling::whole(), vec![0; n])
    }

    fn set(&mut self, id: u32, time: f64) {
        let d = self.domain_of[id as usize];
        self.calendars[d as usize].set_key(&mut self.links, id, time);
        self.touch(d);
    }

    fn min(&mut self) -> (u32, f64) {
        self.refresh();
        let &(_, id, _) = self.heads.first().expect("queue holds one key per disk");
        (id, self.key(id))
    }

    fn place(&mut self, id: u32, cell: u32) {
        let d = self.tiling.domain(cell);
        let old = self.domain_of[id as usize];
        if d != old {
            self.calendars[old as usize].remove(&mut self.links, id);
            self.domain_of[id as usize] = d;
            self.calendars[d as usize].insert(&mut self.links, id);
            self.touch(old);
            self.touch(d);
        }
    }

    fn emptied(&self, n: usize) -> Self {
        debug_assert_eq!(n, self.domain_of.len());
        let mut queue = Self::tiled(self.tiling, self.domain_of.clone());
        queue.run = self.run;
        queue.margin = self.margin;
        queue.order = self.order;
        queue
    }
}

/// What [`Simulation::advance_domains`] executed, by kind of scheduling (counts since the
/// simulation was split into domains).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DomainRun {
    /// Events run as interior events: by their domain, in its own order, ahead of the others.
    pub interior_events: u64,
    /// Events run as edge events, in global (time, id) order.
    pub edge_events: u64,
    /// Stretches of at least one interior event between two edge events of one domain.
    pub interior_runs: u64,
    /// Edge events whose pending partner was too far to be in contact, so stale without reading
    /// its count.
    pub far_partners: u64,
    /// Events a domain executed at a time before an event it had already executed (its calendar
    /// received them late, from a neighbour's edge event): what the note's argument overlooked.
    pub late_events: u64,
    /// Events that read a cell an event of a later time had already written, or wrote a cell an
    /// event of a later time had already read: the global order broken between two events that
    /// conflict (counted under [`OnConflict::Count`]; an error under [`OnConflict::Fail`]). Cells
    /// are coarser than what an event really reads, so a conflict may still leave every bit the
    /// same.
    pub conflicts: u64,
    /// Windows run again in global order after a conflict ([`OnConflict::Replay`]); the counts
    /// above include the events of the attempt given up.
    pub replays: u64,
    /// Events executed in those replays.
    pub replayed_events: u64,
    /// Stretches of consecutive events (interior or edge) of one domain: what stays in cache.
    pub visits: u64,
}

/// What [`Simulation::advance_domains`] does on a conflict ([`DomainRun::conflicts`]): the
/// trajectory may then leave the global order's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnConflict {
    /// Go back to a copy of the simulation taken at the start of the window (the call, or the
    /// stretch up to a clock rebase) and run that window again in global order: exact whatever
    /// happens, at the cost of a copy per window and the window again after a conflict.
    Replay,
    /// Stop with [`EngineError::OutOfOrder`]: a run that returns is the global order's.
    Fail,
    /// Count it and go on (for measuring how often it happens; the trajectory is then no longer
    /// the reference queue's).
    Count,
}

/// A collision held back until every domain has passed its time, ordered like the global loop
/// executes them: by time, then by execution order. Two collisions at one time ran in the global
/// loop's order when they are of one domain (its calendar orders like the global queue, and an
/// event created at the time of its cause runs after it, as there) or edge events (run in global
/// order); only interior events of two domains at exactly the same time — two independent times
/// that coincide — could be handed on in another order.
struct Held {
    key: (u64, u64),
    event: Collision,
}

impl PartialEq for Held {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}
impl Eq for Held {}
impl PartialOrd for Held {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Held {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.key.cmp(&other.key)
    }
}

/// The observer the domains' events see: it only holds collisions back.
#[derive(Default)]
struct Hold {
    executed: u64,
    held: BinaryHeap<Reverse<Held>>,
}

impl Observer for Hold {
    fn collision(&mut self, event: &Collision, _: &State) -> ObserverResult {
        self.executed += 1;
        self.held.push(Reverse(Held {
            key: (event.time.to_bits(), self.executed),
            event: *event,
        }));
        Ok(Control::Continue)
    }
}

/// The observer of a replay: passes on the collisions after the first `skip`.
struct Skip<'a, O> {
    skip: u64,
    passed: u64,
    observer: &'a mut O,
}

impl<O: Observer> Observer for Skip<'_, O> {
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult {
        if self.skip > 0 {
            self.skip -= 1;
            return Ok(Control::Continue);
        }
        self.passed += 1;
        self.observer.collision(event, state)
    }
}

/// The scheduler's bookkeeping for one call of [`Simulation::advance_domains`].
struct Schedule {
    run: DomainRun,
    /// Internal time of the latest event each domain executed.
    progress: Vec<f64>,
    /// Interior events each domain ran since its last edge event.
    run_length: Vec<u64>,
    hold: Hold,
    /// Collisions handed on to the observer so far.
    delivered: u64,
    /// The domain of the last event executed.
    last_domain: Option<u32>,
    stopped: bool,
    on_conflict: OnConflict,
    /// Per cell, the latest internal time of an executed event that read it, and that wrote it.
    read: Vec<f64>,
    written: Vec<f64>,
}

impl Schedule {
    /// An event of domain d runs.
    fn visit(&mut self, d: u32) {
        if self.last_domain != Some(d) {
            self.run.visits += 1;
            self.last_domain = Some(d);
        }
    }
}

/// The most cells an event reads: two 3 × 3 blocks.
const FOOTPRINT_CELLS: usize = 18;

/// The cells an event reads (the slots and disk records of every cell it scans, its partner's
/// count) and writes (the slots and records of the cells of the disks it changes), as a superset,
/// taken before it runs. A disk's record counts as lying in its cell.
struct Footprint {
    reads: [usize; FOOTPRINT_CELLS],
    reads_len: usize,
    writes: [usize; 2],
    writes_len: usize,
}

impl Simulation<DomainQueue> {
    /// Tiles the box into domains of `side_cells` × `side_cells` cells (the last of a row or
    /// column takes the remainder; `side_cells` ≥ the grid gives one domain, the whole box) and
    /// files every disk's event in its domain's calendar. The trajectory does not change.
    pub fn split_into_domains(&mut self, side_cells: usize) -> Result<(), EngineError> {
        if side_cells < MIN_DOMAIN_CELLS {
            return Err(EngineError::config(
                "domain_cells",
                format!(
                    "a domain must be at least {MIN_DOMAIN_CELLS} cells wide, not {side_cells}"
                ),
            ));
        }
        let tiling = Tiling::new(self.state.grid.cells, side_cells);
        let domain_of = self
            .state
            .disks
            .iter()
            .map(|d| tiling.domain(d.cell))
            .collect();
        let (run, order) = (self.queue.run, self.queue.order);
        self.queue = DomainQueue::tiled(tiling, domain_of);
        (self.queue.run, self.queue.order) = (run, order);
        for i in 0..self.state.n() {
            self.queue.set(i as u32, self.event_time(i));
        }
        Ok(())
    }

    /// Chooses which edge event [`Self::advance_domains`] runs next (default
    /// [`EdgeOrder::Global`]).
    pub fn set_edge_order(&mut self, order: EdgeOrder) {
        self.queue.order = order;
    }

    /// How many domains the box is cut into.
    pub fn domain_count(&self) -> usize {
        self.queue.domains()
    }

    /// What the domain scheduler has executed so far.
    pub fn domain_run(&self) -> DomainRun {
        self.queue.run
    }

    /// Executes every event before absolute time `until` (like [`super::Limit::Until`]) domain by
    /// domain: each domain runs its interior events in its own (time, id) order until its next
    /// edge event; then an edge event runs ([`EdgeOrder`]), and so on; the clock rebase every
    /// 64 time units is a barrier at the same event as in the global loop. Every event is checked
    /// against the cells later events have read and written; `on_conflict` says what a conflict
    /// does. Collisions reach the observer in global (time, id) order once every domain has
    /// passed their time; the `State` it is handed then is not the state at that collision
    /// (other domains may be ahead), so an observer may read only the event. Samples are not
    /// offered. An observer's stop ends the call: it sees no collision after the one it stopped
    /// at, though the state may be past it. Fails on a NaN `until`, on a conflict under
    /// [`OnConflict::Fail`], and as the global loop fails.
    pub fn advance_domains<O: Observer>(
        &mut self,
        until: f64,
        on_conflict: OnConflict,
        observer: &mut O,
    ) -> Result<Advanced, EngineError> {
        if until.is_nan() {
            return Err(EngineError::config("until", "must be a time, not NaN"));
        }
        let domains = self.queue.domains();
        let [nx, ny] = self.state.grid.cells;
        let mut s = Schedule {
            run: self.queue.run,
            progress: vec![self.state.now; domains],
            run_length: vec![0; domains],
            hold: Hold::default(),
            delivered: 0,
            last_domain: None,
            stopped: false,
            on_conflict,
            read: vec![f64::NEG_INFINITY; nx * ny],
            written: vec![f64::NEG_INFINITY; nx * ny],
        };
        let result = self.schedule(until, &mut s, observer);
        self.queue.run = s.run;
        result
    }

    fn schedule<O: Observer>(
        &mut self,
        until: f64,
        s: &mut Schedule,
        observer: &mut O,
    ) -> Result<Advanced, EngineError> {
        loop {
            let end = until - self.state.epoch;
            // events at or before the rebase point, before `until`, domain by domain
            let copy = (s.on_conflict == OnConflict::Replay).then(|| self.clone());
            let delivered = s.delivered;
            match (self.window(end, s, observer), copy) {
                (Err(EngineError::OutOfOrder { .. }), Some(copy)) => {
                    *self = copy;
                    s.hold = Hold::default();
                    s.run.replays += 1;
                    self.replay(end, s.delivered - delivered, s, observer)?;
                }
                (result, _) => result?,
            }
            self.hand_on(f64::INFINITY, s, observer)?;
            if s.stopped {
                return Ok(Advanced::StoppedByObserver);
            }
            let (i, t) = self.queue.min();
            if t.is_nan() {
                return Err(EngineError::BadEventTime {
                    i,
                    time: self.state.time(),
                    event_time: t,
                });
            }
            if t >= end {
                self.state.now = end.max(self.state.now);
                return Ok(Advanced::LimitReached);
            }
            // the first event past the rebase point, in global order, then the rebase the global
            // loop makes after it
            debug_assert!(t > REBASE_AFTER);
            self.edge_event(i, t, s)?;
            self.hand_on(f64::INFINITY, s, observer)?;
            self.rebase();
            s.progress.fill(0.0);
            // every event so far is at or before the new time zero
            s.read.fill(f64::NEG_INFINITY);
            s.written.fill(f64::NEG_INFINITY);
            if s.stopped {
                return Ok(Advanced::StoppedByObserver);
            }
        }
    }

    /// The window of [`Self::window`] in global order, from the copy taken at its start; the
    /// first `skip` collisions were handed on before the conflict (they are the same).
    fn replay<O: Observer>(
        &mut self,
        end: f64,
        skip: u64,
        s: &mut Schedule,
        observer: &mut O,
    ) -> Result<(), EngineError> {
        let mut rest = Skip {
            skip,
            passed: 0,
            observer,
        };
        loop {
            let (i, t) = self.queue.min();
            if !(t < end && t <= REBASE_AFTER) {
                break;
            }
            s.run.replayed_events += 1;
            let control = self.execute(i, t, &mut rest)?;
            self.poll(rest.observer, s);
            if control == Control::Stop {
                s.stopped = true;
            }
            if s.stopped {
                break;
            }
        }
        s.delivered += rest.passed;
        s.progress.fill(self.state.now);
        // everything so far ran in global order
        s.read.fill(f64::NEG_INFINITY);
        s.written.fill(f64::NEG_INFINITY);
        Ok(())
    }

    /// Every event with internal time t < `end` and t ≤ [`REBASE_AFTER`].
    fn window<O: Observer>(
        &mut self,
        end: f64,
        s: &mut Schedule,
        observer: &mut O,
    ) -> Result<(), EngineError> {
        let live = |t: f64| t < end && t <= REBASE_AFTER;
        let domains = self.queue.domains();
        let mut dirty: Vec<u32> = (0..domains as u32).collect();
        let mut is_dirty = vec![true; domains];
        // each domain's head once it has run its interior events: an edge event
        let mut fronts: BTreeSet<(u64, u32, u32)> = BTreeSet::new();
        let mut front_of: Vec<Option<(u64, u32, u32)>> = vec![None; domains];
        let mut around = Vec::with_capacity(9);
        loop {
            while let Some(d) = dirty.pop() {
                is_dirty[d as usize] = false;
                self.run_interior(d, &live, s, observer)?;
                if let Some(old) = front_of[d as usize].take() {
                    fronts.remove(&old);
                }
                if let Some((i, t)) = self.queue.head(d).filter(|&(_, t)| live(t)) {
                    let front = (bits(t), i, d);
                    fronts.insert(front);
                    front_of[d as usize] = Some(front);
                }
            }
            let Some(&(_, mut i, mut d)) = fronts.first() else {
                return Ok(());
            };
            if let Some(c) = s
                .last_domain
                .filter(|_| self.queue.order == EdgeOrder::Neighbours)
            {
                // stay with the domain of the last event while its front is earlier than every
                // neighbour's
                if let Some((_, ci, _)) = front_of[c as usize] {
                    self.queue.tiling.neighbourhood(c, &mut around);
                    let earliest = around.iter().all(|&n| {
                        n == c
                            || front_of[n as usize].is_none_or(|f| front_of[c as usize] < Some(f))
                    });
                    if earliest {
                        (i, d) = (ci, c);
                    }
                }
            }
            let t = self.queue.key(i);
            self.edge_event(i, t, s)?;
            if s.run_length[d as usize] > 0 {
                s.run.interior_runs += 1;
                s.run_length[d as usize] = 0;
            }
            // an edge event writes its own domain and the halos of its neighbours only
            self.queue.tiling.neighbourhood(d, &mut around);
            for &n in &around {
                if !is_dirty[n as usize] {
                    is_dirty[n as usize] = true;
                    dirty.push(n);
                }
            }
            let (_, next) = self.queue.min();
            self.hand_on(self.state.epoch + next, s, observer)?;
            self.poll(observer, s);
            if s.stopped {
                return Ok(());
            }
        }
    }

    /// Domain d's interior events, in its own order, until its head is an edge event or not
    /// `live`.
    fn run_interior<O: Observer>(
        &mut self,
        d: u32,
        live: &impl Fn(f64) -> bool,
        s: &mut Schedule,
        observer: &mut O,
    ) -> Result<(), EngineError> {
        while let Some((i, t)) = self.queue.head(d) {
            if !live(t) || !self.is_interior(i as usize, d, t) {
                break;
            }
            if t < s.progress[d as usize] {
                s.run.late_events += 1;
            }
            s.progress[d as usize] = s.progress[d as usize].max(t);
            s.visit(d);
            let footprint = self.footprint(i as usize, t, false);
            self.check_order(i, t, &footprint, s)?;
            self.execute(i, t, &mut s.hold)?;
            s.run.interior_events += 1;
            s.run_length[d as usize] += 1;
            self.poll(observer, s);
            if s.stopped {
                break;
            }
        }
        Ok(())
    }

    /// Whether disk i's event (due at t, filed in domain d) is interior: a crossing into a cell
    /// [`INTERIOR_MARGIN`] inside d, or a collision (or its stale check) of a disk and a partner
    /// both that far inside d. Its footprint (the 3 × 3 blocks it scans, the cells it writes)
    /// then keeps two cells from every border of d.
    fn is_interior(&self, i: usize, d: u32, t: f64) -> bool {
        let tiling = &self.queue.tiling;
        let disk = &self.state.disks[i];
        if self.crossing_first(i, t) {
            let (cx, cy) = CellGrid::coords(disk.cell);
            let [nx, ny] = self.state.grid.cells;
            let (cx, cy) = match self.directions[i] {
                0 => (CellGrid::wrap(cx, 1, nx), cy),
                1 => (CellGrid::wrap(cx, -1, nx), cy),
                2 => (cx, CellGrid::wrap(cy, 1, ny)),
                _ => (cx, CellGrid::wrap(cy, -1, ny)),
            };
            tiling.inside(CellGrid::pack(cx, cy), d, self.queue.margin)
        } else {
            let partner = self.state.disks[disk.partner as usize].cell;
            tiling.inside(disk.cell, d, self.queue.margin)
                && tiling.inside(partner, d, self.queue.margin)
        }
    }

    /// Disk i's event as an edge event. A pending partner too far from the disk to be in
    /// contact means the partner collided since the prediction (had it not, it would touch the
    /// disk now): stale, decided without reading the partner's count, which another domain may be
    /// changing.
    fn edge_event(&mut self, i: u32, t: f64, s: &mut Schedule) -> Result<(), EngineError> {
        let d = self.queue.domain_of(i) as usize;
        if t < s.progress[d] {
            s.run.late_events += 1;
        }
        s.progress[d] = s.progress[d].max(t);
        s.visit(d as u32);
        s.run.edge_events += 1;
        let disk = self.state.disks[i as usize];
        let far = !self.crossing_first(i as usize, t)
            && !self
                .queue
                .tiling
                .near(disk.cell, self.state.disks[disk.partner as usize].cell);
        let footprint = self.footprint(i as usize, t, far);
        self.check_order(i, t, &footprint, s)?;
        if far {
            s.run.far_partners += 1;
            self.note_time(t, i)?;
            self.state.now = t;
            self.counters.stale_predictions += 1;
            self.predict(i as usize);
        } else {
            self.execute(i, t, &mut s.hold)?;
        }
        Ok(())
    }

    /// The cells of `packed`'s 3 × 3 block (periodic), written into `cells` from `at` on.
    fn block_of(
        &self,
        packed: u32,
        mut cells: [usize; FOOTPRINT_CELLS],
        at: usize,
    ) -> [usize; FOOTPRINT_CELLS] {
        let mut k = at;
        let grid = &self.state.grid;
        let (cx, cy) = CellGrid::coords(packed);
        for oy in [-1, 0, 1] {
            for ox in [-1, 0, 1] {
                let x = CellGrid::wrap(cx, ox, grid.cells[0]);
                let y = CellGrid::wrap(cy, oy, grid.cells[1]);
                cells[k] = grid.index(x, y);
                k += 1;
            }
        }
        cells
    }

    /// Disk i's event (due at t) as a [`Footprint`]: a crossing reads the 3 × 3 block around
    /// the cell it enters (which holds the one it leaves and the strip it scans) and writes both
    /// cells; a collision reads the blocks around both disks (both are predicted anew) and writes
    /// their cells; a stale prediction reads the partner's cell and the disk's block and writes
    /// the disk's cell; with a `far` partner only the disk's block is read.
    fn footprint(&self, i: usize, t: f64, far: bool) -> Footprint {
        let disk = &self.state.disks[i];
        let grid = &self.state.grid;
        let index = |packed: u32| {
            let (cx, cy) = CellGrid::coords(packed);
            grid.index(cx, cy)
        };
        let mut f = Footprint {
            reads: [0; FOOTPRINT_CELLS],
            reads_len: 9,
            writes: [index(disk.cell); 2],
            writes_len: 1,
        };
        if self.crossing_first(i, t) {
            let (cx, cy) = CellGrid::coords(disk.cell);
            let [nx, ny] = grid.cells;
            let (cx, cy) = match self.directions[i] {
                0 => (CellGrid::wrap(cx, 1, nx), cy),
                1 => (CellGrid::wrap(cx, -1, nx), cy),
                2 => (cx, CellGrid::wrap(cy, 1, ny)),
                _ => (cx, CellGrid::wrap(cy, -1, ny)),
            };
            f.reads = self.block_of(CellGrid::pack(cx, cy), f.reads, 0);
            f.writes[1] = grid.index(cx, cy);
            f.writes_len = 2;
        } else {
            f.reads = self.block_of(disk.cell, f.reads, 0);
            if !far {
                let partner = &self.state.disks[disk.partner as usize];
                f.reads = self.block_of(partner.cell, f.reads, 9);
                f.reads_len = 18;
                if partner.count == disk.partner_count {
                    f.writes[1] = index(partner.cell);
                    f.writes_len = 2;
                }
            }
        }
        f
    }

    /// Checks that no event of a later time has written a cell this one reads or read a cell
    /// this one writes (then this event keeps its global order with every event it conflicts
    /// with), and stamps its cells with t.
    fn check_order(
        &self,
        i: u32,
        t: f64,
        f: &Footprint,
        s: &mut Schedule,
    ) -> Result<(), EngineError> {
        let (reads, writes) = (&f.reads[..f.reads_len], &f.writes[..f.writes_len]);
        let latest = |stamps: &[f64], cells: &[usize]| {
            cells
                .iter()
                .map(|&c| stamps[c])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let later = latest(&s.written, reads).max(latest(&s.read, writes));
        if later > t {
            s.run.conflicts += 1;
            if s.on_conflict != OnConflict::Count {
                return Err(EngineError::OutOfOrder {
                    i,
                    time: self.state.epoch + t,
                    later: self.state.epoch + later,
                });
            }
        }
        // what an event writes it has read first
        for &c in reads.iter().chain(writes) {
            s.read[c] = s.read[c].max(t);
        }
        for &c in writes {
            s.written[c] = s.written[c].max(t);
        }
        Ok(())
    }

    /// Hands the held collisions before absolute time `before` to the observer, in order.
    fn hand_on<O: Observer>(
        &mut self,
        before: f64,
        s: &mut Schedule,
        observer: &mut O,
    ) -> Result<(), EngineError> {
        while let Some(Reverse(top)) = s.hold.held.peek() {
            if top.event.time >= before {
                break;
            }
            let Reverse(held) = s.hold.held.pop().expect("peeked");
            s.delivered += 1;
            if observer
                .collision(&held.event, &self.state)
                .map_err(EngineError::Observer)?
                == Control::Stop
            {
                // the rest stays held: the observer sees no collision after the one it stopped at
                s.stopped = true;
                break;
            }
        }
        Ok(())
    }

    fn poll<O: Observer>(&mut self, observer: &mut O, s: &mut Schedule) {
        self.until_poll -= 1;
        if self.until_poll == 0 {
            self.until_poll = POLL_EVERY_EVENTS;
            if observer.poll() == Control::Stop {
                s.stopped = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::queue::ReferenceQueue;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha20Rng;

    /// Driven like the engine drives a queue (the minimum's key moves later, other keys anywhere
    /// not before now, ties frequent, some keys at +∞) while disks move between the cells of a
    /// tiled grid: the order is the reference queue's at every step.
    #[test]
    fn domain_queue_agrees_with_reference_while_disks_move_between_domains() {
        for seed in 30..34 {
            let n = 300;
            let cells = [23, 17];
            let mut rng = ChaCha20Rng::seed_from_u64(seed);
            let cell = |rng: &mut ChaCha20Rng| {
                CellGrid::pack(
                    rng.next_u32() as usize % cells[0],
                    rng.next_u32() as usize % cells[1],
                )
            };
            let tiling = Tiling::new(cells, 7);
            assert_eq!(tiling.count, [3, 2]);
            let places: Vec<u32> = (0..n).map(|_| cell(&mut rng)).collect();
            let mut fast =
                DomainQueue::tiled(tiling, places.iter().map(|&c| tiling.domain(c)).collect());
            let mut reference = ReferenceQueue::new(n);
            for id in 0..n as u32 {
                let t = (rng.next_u32() % 64) as f64 * 0.125;
                fast.set(id, t);
                reference.set(id, t);
            }
            let mut moves = 0;
            for step in 0..50_000 {
                let (now_id, now) = reference.min();
                assert_eq!(fast.min(), (now_id, now), "seed {seed}, step {step}");
                let ahead = |rng: &mut ChaCha20Rng| match rng.next_u32() % 50 {
                    0 => f64::INFINITY,
                    _ => now + (rng.next_u32() % 64) as f64 * 0.125,
                };
                if rng.next_u32() % 3 == 0 {
                    let c = cell(&mut rng);
                    moves += usize::from(tiling.domain(c) != fast.domain_of(now_id));
                    fast.place(now_id, c);
                }
                let t = ahead(&mut rng);
                fast.set(now_id, t);
                reference.set(now_id, t);
                let other = rng.next_u32() % n as u32;
                let t = ahead(&mut rng);
                fast.set(other, t);
                reference.set(other, t);
                if step % 10_000 == 0 {
                    // what a rebuild after a rebase does
                    let mut fresh = fast.emptied(n);
                    for id in 0..n as u32 {
                        fresh.set(id, fast.key(id));
                    }
                    fast = fresh;
                }
            }
            assert!(moves > 5_000, "seed {seed}: {moves} moves between domains");
        }
    }

    #[derive(Default)]
    struct Log(Vec<[u64; 7]>);

    impl Observer for Log {
        fn collision(&mut self, c: &Collision, _: &State) -> ObserverResult {
            self.0.push(c.to_bits());
            Ok(Control::Continue)
        }
    }

    /// With a halo one cell thin, interior events reach cells that neighbours' edge events change:
    /// the conflict check sees it, the collision stream leaves the reference queue's, and a replay
    /// of each window in global order gives it back bit for bit.
    #[test]
    fn a_thin_halo_breaks_the_order_and_replays_restore_it() {
        use crate::config::{Lattice, SystemConfig};
        use crate::sim::{EngineOptions, Limit};
        let seed = 5;
        let config = SystemConfig {
            n: 2000,
            nu: 0.5,
            lattice: Lattice::Triangular,
            seed,
            cells: None,
        };
        let init = config.initial_state().unwrap();
        let mut warm: Simulation = Simulation::from_state(&init, EngineOptions::default()).unwrap();
        warm.advance(Limit::Collisions(10_000), None, &mut ())
            .unwrap();
        let start = warm.checkpoint();
        let rate = warm.state().collisions() as f64 / warm.state().time();
        // four windows of about 5000 collisions
        let ends: Vec<f64> = (1..=4)
            .map(|k| start.time() + k as f64 * 5000.0 / rate)
            .collect();
        let mut reference = Simulation::<ReferenceQueue>::from_checkpoint(&start).unwrap();
        let mut expected = Log::default();
        for &end in &ends {
            reference
                .advance(Limit::Until(end), None, &mut expected)
                .unwrap();
        }
        let thin = |sim: &mut Simulation<DomainQueue>| {
            sim.split_into_domains(12).unwrap();
            sim.queue.margin = 1;
        };
        let mut counted = Simulation::<DomainQueue>::from_checkpoint(&start).unwrap();
        thin(&mut counted);
        let mut log = Log::default();
        for &end in &ends {
            counted
                .advance_domains(end, OnConflict::Count, &mut log)
                .unwrap();
        }
        assert!(
            counted.domain_run().conflicts > 10,
            "seed {seed}: {:?}",
            counted.domain_run()
        );
        assert!(expected.0.len() > 15_000, "seed {seed}");
        let mut failing = Simulation::<DomainQueue>::from_checkpoint(&start).unwrap();
        thin(&mut failing);
        let err = failing
            .advance_domains(ends[0], OnConflict::Fail, &mut ())
            .unwrap_err();
        assert!(
            matches!(err, EngineError::OutOfOrder { .. }),
            "seed {seed}: {err}"
        );
        assert!(
            log.0 != expected.0,
            "seed {seed}: the thin halo changed nothing"
        );

        let mut replayed = Simulation::<DomainQueue>::from_checkpoint(&start).unwrap();
        thin(&mut replayed);
        let mut log = Log::default();
        for &end in &ends {
            replayed
                .advance_domains(end, OnConflict::Replay, &mut log)
                .unwrap();
        }
        let run = replayed.domain_run();
        assert_eq!(run.replays, 4, "seed {seed}: {run:?}");
        assert!(
            log.0 == expected.0,
            "seed {seed}: replayed collisions differ"
        );
        let (mut a, mut b) = (reference.checkpoint(), replayed.checkpoint());
        (a.stall_time, a.stall_events, b.stall_time, b.stall_events) = (0.0, 0, 0.0, 0);
        assert!(a == b, "seed {seed}: replayed final state differs");
    }

    #[test]
    fn tiling_margins_and_neighbours() {
        let t = Tiling::new([23, 17], 7);
        // columns 0–6, 7–13, 14–22; rows 0–6, 7–16
        assert_eq!(t.along(22, 0), (2, 8, 9));
        assert_eq!(t.along(16, 1), (1, 9, 10));
        let d = t.domain(CellGrid::pack(10, 3));
        assert_eq!(d, 1);
        assert!(t.inside(CellGrid::pack(10, 3), d, 3));
        assert!(!t.inside(CellGrid::pack(11, 3), d, 3));
        assert!(!t.inside(CellGrid::pack(10, 2), d, 3));
        assert!(!t.inside(CellGrid::pack(3, 3), d, 3));
        // one domain along an axis: no border there
        let whole = Tiling::new([23, 17], 100);
        assert!(whole.inside(CellGrid::pack(0, 16), 0, 3));
        assert!(t.near(CellGrid::pack(0, 0), CellGrid::pack(21, 15)));
        assert!(!t.near(CellGrid::pack(0, 0), CellGrid::pack(20, 0)));
        let mut around = Vec::new();
        t.neighbourhood(0, &mut around);
        around.sort();
        assert_eq!(around, vec![0, 1, 2, 3, 4, 5]);
    }
}
