//! Event queues. The engine keeps exactly one pending event per disk (its earliest predicted
//! event), so a queue only maps disk id → event time and answers "which disk is next".
//!
//! Both implementations order events by (time, disk id): ties are broken by the smaller id, so the
//! event sequence is fully determined and the same for every queue.

use std::collections::BTreeSet;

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
    fn min(&self) -> (u32, f64);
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

    fn min(&self) -> (u32, f64) {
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
    fn min(&self) -> (u32, f64) {
        let (t, id) = self.heap[0];
        (id, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha20Rng;

    #[test]
    fn heap_and_reference_agree_on_random_updates_with_ties() {
        let seed = 11;
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let n = 257;
        let mut fast = HeapQueue::new(n);
        let mut reference = ReferenceQueue::new(n);
        for step in 0..200_000 {
            let id = rng.next_u32() % n as u32;
            // coarse times make ties frequent; some keys go back to +∞
            let time = match rng.next_u32() % 10 {
                0 => f64::INFINITY,
                _ => (rng.next_u32() % 64) as f64 * 0.125,
            };
            fast.set(id, time);
            reference.set(id, time);
            assert_eq!(fast.min(), reference.min(), "seed {seed}, step {step}");
        }
    }
}
