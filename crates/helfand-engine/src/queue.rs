//! Event queues. The engine keeps exactly one pending event per disk (its earliest predicted
//! event), so a queue only maps disk id → event time and answers "which disk is next".
//!
//! Both implementations order events by (time, disk id): ties are broken by the smaller id, so the
//! event sequence is fully determined and the same for every queue.

use std::collections::BTreeSet;

use crate::memory;

/// A priority queue holding one key per disk id `0..n`. Times are non-negative (or +∞ for
/// "never"); NaN is never stored.
pub trait EventQueue {
    /// A queue for `n` ids, every key at +∞.
    fn new(n: usize) -> Self
    where
        Self: Sized;
    /// Sets the key of `id` to `time`.
    fn set(&mut self, id: u32, time: f64);
    /// The id with the earliest (time, id), and its time.
    fn min(&mut self) -> (u32, f64);
    /// Disk `id` now sits in the cell `cell` (packed as `(cy << 16) | cx`): for a queue that
    /// files keys by place (the domain-local prototype's
    /// [`crate::DomainQueue`]); every other queue ignores it, at no cost.
    #[inline(always)]
    fn place(&mut self, _id: u32, _cell: u32) {}
    /// An empty queue (every key at +∞) for `n` ids that keeps whatever else this one knows (the
    /// domain queue its tiling and where each disk is); what rebuilding after a rebase or from a
    /// checkpoint starts from.
    fn emptied(&self, n: usize) -> Self
    where
        Self: Sized,
    {
        Self::new(n)
    }
}

#[inline(always)]
fn earlier(a: (f64, u32), b: (f64, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// Reference implementation: an ordered set of (time, id). Simple enough to be obviously right;
/// the fast queue is tested against it.
#[derive(Debug, Clone)]
pub struct ReferenceQueue {
    keys: Vec<f64>,
    set: BTreeSet<(u64, u32)>,
}

/// Non-negative doubles (including +∞) order like their bit patterns.
fn bits(time: f64) -> u64 {
    debug_assert!(time >= 0.0, "negative or NaN event time {time}");
    time.to_bits()
}

impl EventQueue for ReferenceQueue {
    fn new(n: usize) -> Self {
        ReferenceQueue {
            keys: vec![f64::INFINITY; n],
            set: (0..n as u32).map(|i| (bits(f64::INFINITY), i)).collect(),
        }
    }

    fn set(&mut self, id: u32, time: f64) {
        let old = self.keys[id as usize];
        self.set.remove(&(bits(old), id));
        self.set.insert((bits(time), id));
        self.keys[id as usize] = time;
    }

    fn min(&mut self) -> (u32, f64) {
        let &(_, id) = self.set.first().expect("queue holds one key per disk");
        (id, self.keys[id as usize])
    }
}

/// Fast implementation: an indexed 4-ary min-heap of (time, id) with a position table, so a key
/// change is one sift of O(log₄ N) steps over a compact array (four children share a cache line).
#[derive(Debug, Clone)]
pub struct HeapQueue {
    heap: Vec<(f64, u32)>,
    position: Vec<u32>,
}

impl HeapQueue {
    #[inline(always)]
    fn place(&mut self, slot: usize, entry: (f64, u32)) {
        self.heap[slot] = entry;
        self.position[entry.1 as usize] = slot as u32;
    }

    fn sift_up(&mut self, mut slot: usize, entry: (f64, u32)) -> usize {
        while slot > 0 {
            let parent = (slot - 1) / 4;
            let p = self.heap[parent];
            if !earlier(entry, p) {
                break;
            }
            self.place(slot, p);
            slot = parent;
        }
        slot
    }

    fn sift_down(&mut self, mut slot: usize, entry: (f64, u32)) -> usize {
        let len = self.heap.len();
        loop {
            let first = 4 * slot + 1;
            if first >= len {
                break;
            }
            let mut child = first;
            for c in first + 1..(first + 4).min(len) {
                if earlier(self.heap[c], self.heap[child]) {
                    child = c;
                }
            }
            let c = self.heap[child];
            if !earlier(c, entry) {
                break;
            }
            self.place(slot, c);
            slot = child;
        }
        slot
    }
}

impl EventQueue for HeapQueue {
    fn new(n: usize) -> Self {
        HeapQueue {
            heap: (0..n as u32).map(|i| (f64::INFINITY, i)).collect(),
            position: (0..n as u32).collect(),
        }
    }

    #[inline]
    fn set(&mut self, id: u32, time: f64) {
        debug_assert!(time >= 0.0, "negative or NaN event time {time}");
        let slot = self.position[id as usize] as usize;
        let old = self.heap[slot];
        let entry = (time, id);
        let slot = if earlier(entry, old) {
            self.sift_up(slot, entry)
        } else {
            self.sift_down(slot, entry)
        };
        self.place(slot, entry);
    }

    #[inline]
    fn min(&mut self) -> (u32, f64) {
        let (t, id) = self.heap[0];
        (id, t)
    }
}

const NIL: u32 = u32::MAX;
const OVERFLOW: u32 = u32::MAX;

/// The per-id half of a calendar: each id's key and its place in one bucket list (or the
/// overflow list). Several [`Calendar`]s can share one `Links` when every id is filed in exactly
/// one of them (the domain queue's calendars).
#[derive(Debug, Clone)]
pub(crate) struct Links {
    pub(crate) keys: Vec<f64>,
    /// Bucket slot (bucket mod B) of each id, or OVERFLOW.
    slot_of: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
}

impl Links {
    /// Every key at +∞, no id linked anywhere yet.
    pub(crate) fn new(n: usize) -> Self {
        Links {
            keys: memory::filled(n, f64::INFINITY),
            slot_of: memory::filled(n, OVERFLOW),
            next: memory::filled(n, NIL),
            prev: memory::filled(n, NIL),
        }
    }
}

/// The per-calendar half: buckets, overflow list, width and the year being read. See
/// [`CalendarQueue`] for the scheme.
#[derive(Debug, Clone)]
pub(crate) struct Calendar {
    heads: Vec<u32>,
    overflow: u32,
    /// Keys filed in buckets (not in the overflow list).
    in_buckets: usize,
    /// Ids filed in this calendar.
    members: usize,
    /// B − 1 (B a power of two).
    mask: u64,
    inv_width: f64,
    tuned: bool,
    /// Absolute index of the bucket being read, and the first bucket of the next year.
    current: u64,
    year_end: u64,
    cached: Option<(u32, f64)>,
}

impl Calendar {
    /// An empty calendar of `buckets` buckets (a power of two), untuned.
    pub(crate) fn new(buckets: usize) -> Self {
        debug_assert!(buckets.is_power_of_two());
        Calendar {
            heads: memory::filled(buckets, NIL),
            overflow: NIL,
            in_buckets: 0,
            members: 0,
            mask: buckets as u64 - 1,
            inv_width: 1.0,
            tuned: false,
            current: 0,
            year_end: buckets as u64,
            cached: None,
        }
    }

    #[inline(always)]
    fn bucket(&self, time: f64) -> u64 {
        // saturating float→int cast: +∞ and huge times land beyond any year
        ((time * self.inv_width) as u64).max(self.current)
    }

    #[inline(always)]
    fn unlink(&mut self, l: &mut Links, id: u32) {
        let (p, n) = (l.prev[id as usize], l.next[id as usize]);
        let slot = l.slot_of[id as usize];
        if slot != OVERFLOW {
            self.in_buckets -= 1;
        }
        if p == NIL {
            if slot == OVERFLOW {
                self.overflow = n;
            } else {
                self.heads[slot as usize] = n;
            }
        } else {
            l.next[p as usize] = n;
        }
        if n != NIL {
            l.prev[n as usize] = p;
        }
    }

    #[inline(always)]
    fn link(&mut self, l: &mut Links, id: u32) {
        let b = self.bucket(l.keys[id as usize]);
        let head = if b < self.year_end {
            let slot = (b & self.mask) as u32;
            l.slot_of[id as usize] = slot;
            self.in_buckets += 1;
            &mut self.heads[slot as usize]
        } else {
            l.slot_of[id as usize] = OVERFLOW;
            &mut self.overflow
        };
        let h = *head;
        *head = id;
        l.prev[id as usize] = NIL;
        l.next[id as usize] = h;
        if h != NIL {
            l.prev[h as usize] = id;
        }
    }

    /// Files `id` (its key already in `l`) in this calendar.
    pub(crate) fn insert(&mut self, l: &mut Links, id: u32) {
        self.members += 1;
        self.link(l, id);
        let time = l.keys[id as usize];
        if let Some((cid, ct)) = self.cached {
            if earlier((time, id), (ct, cid)) {
                self.cached = None;
            }
        }
    }

    /// Takes `id` out of this calendar.
    pub(crate) fn remove(&mut self, l: &mut Links, id: u32) {
        self.members -= 1;
        self.unlink(l, id);
        if self.cached.is_some_and(|(cid, _)| cid == id) {
            self.cached = None;
        }
    }

    /// Chooses Δ from the keys of `ids` (every id filed here) and files every one anew.
    #[inline(never)]
    fn tune(&mut self, l: &mut Links, ids: impl Iterator<Item = u32> + Clone) {
        let earliest = ids
            .clone()
            .map(|id| l.keys[id as usize])
            .fold(f64::INFINITY, f64::min);
        let (sum, count) = ids
            .clone()
            .map(|id| l.keys[id as usize])
            .filter(|t| t.is_finite())
            .fold((0.0, 0usize), |(s, c), t| (s + (t - earliest), c + 1));
        let mean_ahead = if count > 0 { sum / count as f64 } else { 0.0 };
        // two keys per bucket on average; with N to 2N buckets a year spans 2 to 4 mean times
        let width = if mean_ahead > 0.0 {
            2.0 * mean_ahead / self.members.max(1) as f64
        } else {
            1.0
        };
        self.inv_width = 1.0 / width;
        let start = if earliest.is_finite() { earliest } else { 0.0 };
        self.current = (start * self.inv_width) as u64;
        self.year_end = (self.current | self.mask) + 1;
        self.heads.fill(NIL);
        self.overflow = NIL;
        self.in_buckets = 0;
        for id in ids {
            self.link(l, id);
        }
        self.tuned = true;
        self.cached = None;
    }

    /// The ids filed in this calendar, by walking its lists.
    fn filed(&self, l: &Links) -> Vec<u32> {
        let mut ids = Vec::with_capacity(self.members);
        for &head in self.heads.iter().chain(std::iter::once(&self.overflow)) {
            let mut id = head;
            while id != NIL {
                ids.push(id);
                id = l.next[id as usize];
            }
        }
        ids
    }

    /// Starts the year of bucket `first` (every bucket is empty): the overflow keys that fall in
    /// it move into their buckets.
    fn start_year_at(&mut self, l: &mut Links, first: u64) {
        debug_assert_eq!(self.in_buckets, 0);
        self.current = first;
        self.year_end = (first | self.mask) + 1;
        let mut id = self.overflow;
        self.overflow = NIL;
        while id != NIL {
            let next = l.next[id as usize];
            self.link(l, id);
            id = next;
        }
    }

    /// The earliest (time, id) in the list starting at `head`.
    fn scan(&self, l: &Links, mut id: u32) -> Option<(u32, f64)> {
        let mut best: Option<(u32, f64)> = None;
        while id != NIL {
            let t = l.keys[id as usize];
            if best.is_none_or(|(bi, bt)| earlier((t, id), (bt, bi))) {
                best = Some((id, t));
            }
            id = l.next[id as usize];
        }
        best
    }

    /// [`EventQueue::set`] of an id filed here.
    #[inline(always)]
    fn set(&mut self, l: &mut Links, id: u32, time: f64) {
        debug_assert!(time >= 0.0, "negative or NaN event time {time}");
        if !self.tuned {
            l.keys[id as usize] = time;
            return;
        }
        self.unlink(l, id);
        l.keys[id as usize] = time;
        self.link(l, id);
        if let Some((cid, ct)) = self.cached {
            if cid == id || earlier((time, id), (ct, cid)) {
                self.cached = None;
            }
        }
    }

    /// [`EventQueue::min`] of a tuned calendar that holds at least one id.
    #[inline(always)]
    fn min_tuned(&mut self, l: &mut Links) -> (u32, f64) {
        if let Some(m) = self.cached {
            return m;
        }
        while self.in_buckets == 0 {
            // the year is used up: jump to the year of the earliest overflow key
            let Some((id, t)) = self.scan(l, self.overflow) else {
                unreachable!("the calendar holds at least one key")
            };
            if !t.is_finite() {
                self.cached = Some((id, t));
                return (id, t);
            }
            self.start_year_at(l, ((t * self.inv_width) as u64).max(self.current));
        }
        // every filed key lies in [current, year_end), so a non-empty bucket comes before the
        // year ends
        while self.heads[(self.current & self.mask) as usize] == NIL {
            self.current += 1;
        }
        let head = self.heads[(self.current & self.mask) as usize];
        let m = self.scan(l, head).expect("non-empty bucket");
        self.cached = Some(m);
        m
    }

    /// The earliest (id, time) of a calendar that may be empty; tunes it first if it is not yet.
    pub(crate) fn first(&mut self, l: &mut Links) -> Option<(u32, f64)> {
        if self.members == 0 {
            return None;
        }
        if !self.tuned {
            let ids = self.filed(l);
            self.tune(l, ids.into_iter());
        }
        Some(self.min_tuned(l))
    }

    /// [`EventQueue::set`] of an id filed here (the domain queue's path).
    pub(crate) fn set_key(&mut self, l: &mut Links, id: u32, time: f64) {
        self.set(l, id, time);
    }
}

/// Fast implementation: a calendar queue (R. Brown 1988; for EDMD, G. Paul, J. Comput. Phys.
/// 2007). Time is cut into buckets of width Δ; a key goes into the bucket `⌊t/Δ⌋` of the current
/// "year" of B buckets (a doubly linked list, O(1) insert and remove), or into an overflow list
/// when it lies beyond the year. The minimum is found by scanning the first non-empty bucket (about
/// one key on average) and cached until a key in that bucket changes. Δ is tuned from the keys
/// themselves when the queue is first read: two keys per bucket on average over the mean
/// time-to-next-event, with N to 2N buckets (the next power of two). The order returned is exactly (time, id), like every queue here.
#[derive(Debug, Clone)]
pub struct CalendarQueue {
    links: Links,
    calendar: Calendar,
}

impl EventQueue for CalendarQueue {
    fn new(n: usize) -> Self {
        let mut q = CalendarQueue {
            links: Links::new(n),
            calendar: Calendar::new(n.next_power_of_two().max(16)),
        };
        for id in 0..n as u32 {
            q.calendar.insert(&mut q.links, id);
        }
        q
    }

    #[inline]
    fn set(&mut self, id: u32, time: f64) {
        self.calendar.set(&mut self.links, id, time);
    }

    #[inline]
    fn min(&mut self) -> (u32, f64) {
        if !self.calendar.tuned {
            let n = self.links.keys.len() as u32;
            self.calendar.tune(&mut self.links, 0..n);
        }
        self.calendar.min_tuned(&mut self.links)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha20Rng;

    /// Drives a queue like the engine does: the minimum's key moves to a later time, other keys
    /// move anywhere not before the current time; coarse times make ties frequent, and some
    /// keys go to +∞ and back.
    fn agrees_with_reference<Q: EventQueue>(seed: u64, n: usize) {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let mut fast = Q::new(n);
        let mut reference = ReferenceQueue::new(n);
        for id in 0..n as u32 {
            let t = (rng.next_u32() % 64) as f64 * 0.125;
            fast.set(id, t);
            reference.set(id, t);
        }
        for step in 0..200_000 {
            let (now_id, now) = reference.min();
            assert_eq!(fast.min(), (now_id, now), "seed {seed}, n {n}, step {step}");
            if !now.is_finite() {
                break;
            }
            let ahead = |rng: &mut ChaCha20Rng| match rng.next_u32() % 50 {
                0 => f64::INFINITY,
                1 => now + 1000.0 * (rng.next_u32() % 64) as f64,
                _ => now + (rng.next_u32() % 64) as f64 * 0.125,
            };
            let t = ahead(&mut rng);
            fast.set(now_id, t);
            reference.set(now_id, t);
            let other = rng.next_u32() % n as u32;
            let t = ahead(&mut rng);
            fast.set(other, t);
            reference.set(other, t);
        }
    }

    #[test]
    fn heap_agrees_with_reference() {
        for n in [1, 2, 3, 257] {
            agrees_with_reference::<HeapQueue>(11, n);
        }
    }

    #[test]
    fn calendar_agrees_with_reference() {
        // few keys leave most buckets and whole years empty; many exercise the buckets
        for seed in 12..16 {
            for n in [1, 2, 3, 5, 257] {
                agrees_with_reference::<CalendarQueue>(seed, n);
            }
        }
    }
}
