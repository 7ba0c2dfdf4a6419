//! Pair tests per event, by the kind of scan (feature `scan-counts`, off in every normal build;
//! the measurement of issue 20, item 2, in BENCHMARKS.md). Compiled in, the counting touches
//! thread-local maps on every scan, so rates of such a build mean nothing; only its counts do.
//!
//! Besides counting, it answers how much a per-disk cache of pair tests could save: a candidate
//! of a re-prediction is *reusable* when the same disk tested it since its own last velocity
//! change, through the same image, and the candidate has not collided since (its count is the
//! same). Both velocities are then those of the cached test, so the pair's collision time is
//! known (up to the round-off of having been computed from another instant).

use std::cell::RefCell;
use std::collections::HashMap;

/// Which event a scan serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanKind {
    /// The predictions of the start (and of a rebuilt simulation).
    Start,
    /// Both disks of a collision, after it (and a grazing miss).
    Collision,
    /// A stored prediction found stale when it came due.
    Stale,
    /// The three newly bordering cells of a cell crossing (the whole block on tiny grids).
    Crossing,
}

/// Totals over every scan since the counts were last reset.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct KindCounts {
    /// Scans (one per prediction or crossing).
    pub scans: u64,
    /// Cells read.
    pub cells: u64,
    /// Candidates tested, the disk itself not counted.
    pub pairs: u64,
    /// Candidates tested that were reusable (see the module's description).
    pub reusable: u64,
    /// Scans whose winner was a reusable candidate.
    pub reusable_winners: u64,
}

/// Counts of the four kinds, in the order of [`ScanKind`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScanCounts {
    /// [`ScanKind::Start`]: the predictions of the start.
    pub start: KindCounts,
    /// [`ScanKind::Collision`]: the re-predictions of both disks after a collision.
    pub collision: KindCounts,
    /// [`ScanKind::Stale`]: predictions found stale when they came due.
    pub stale: KindCounts,
    /// [`ScanKind::Crossing`]: the newly bordering cells of a cell crossing.
    pub crossing: KindCounts,
}

struct Tracker {
    kind: ScanKind,
    counts: ScanCounts,
    /// Per disk: candidate → (its count when tested, the image shift's bits), since the disk's
    /// last velocity change.
    tested: Vec<HashMap<u32, (u32, [u64; 2])>>,
}

thread_local! {
    static TRACKER: RefCell<Tracker> = RefCell::new(Tracker {
        kind: ScanKind::Start,
        counts: ScanCounts::default(),
        tested: Vec::new(),
    });
}

/// The counts of this thread so far.
pub fn scan_counts() -> ScanCounts {
    TRACKER.with(|t| t.borrow().counts)
}

/// Zeroes this thread's counts (the cache of tested pairs is kept).
pub fn reset_scan_counts() {
    TRACKER.with(|t| t.borrow_mut().counts = ScanCounts::default());
}

pub(crate) fn set_kind(kind: ScanKind) {
    TRACKER.with(|t| t.borrow_mut().kind = kind);
}

/// Disk i's velocity changed: nothing it tested before stays reusable.
pub(crate) fn forget(i: usize) {
    TRACKER.with(|t| {
        if let Some(map) = t.borrow_mut().tested.get_mut(i) {
            map.clear();
        }
    });
}

/// One scan of disk i over `candidates` (id, its collision count, image shift) with `winner`.
pub(crate) fn note(
    n: usize,
    i: usize,
    cells: usize,
    candidates: impl Iterator<Item = (u32, u32, [f64; 2])>,
    winner: u32,
) {
    TRACKER.with(|t| {
        let t = &mut *t.borrow_mut();
        if t.tested.len() < n {
            t.tested.resize_with(n, HashMap::new);
        }
        let counts = match t.kind {
            ScanKind::Start => &mut t.counts.start,
            ScanKind::Collision => &mut t.counts.collision,
            ScanKind::Stale => &mut t.counts.stale,
            ScanKind::Crossing => &mut t.counts.crossing,
        };
        counts.scans += 1;
        counts.cells += cells as u64;
        let map = &mut t.tested[i];
        for (k, count, shift) in candidates {
            if k as usize == i {
                continue;
            }
            let shift = shift.map(f64::to_bits);
            counts.pairs += 1;
            let reusable = map.get(&k) == Some(&(count, shift));
            if reusable {
                counts.reusable += 1;
                if k == winner {
                    counts.reusable_winners += 1;
                }
            }
            map.insert(k, (count, shift));
        }
    });
}
