//! Multiple-tau accumulation of mean-square increments of *cumulative* quantities, over many
//! overlapping time origins, in memory independent of the recording length.
//!
//! Values are pushed on a uniform grid m = 0, 1, 2, … (spacing Δt). Level l keeps a ring of the
//! last P + 1 values pushed at grid indices divisible by 2^l, and accumulates the increments over
//! lags k · 2^l for k = 1..=P (level 0) or k = P/2+1..=P (levels ≥ 1). Because the quantities are
//! cumulative (Helfand moments, unfolded positions), an increment over a coarse lag is exact: the
//! coarse levels only use fewer time origins (spaced 2^l Δt ≤ lag/(P/2) apart), never averaged
//! values. Cost per grid point ≈ 1.5 P lag updates; memory O(P · levels · width), where a level's
//! ring is allocated only once the grid reaches it (so a short recording analysed with long lags,
//! e.g. D's plateau window in a large box, costs only the levels it fills).
//!
//! Sums are kept per time block (the block of the window's end point) so that jackknife
//! replicates can be formed afterwards. Blocks start `initial_block` grid points long and double
//! (adjacent pairs merged) whenever more than `2 · min_blocks` would exist, so a finished run has
//! between `min_blocks` and `2 · min_blocks` blocks once it is long enough.

/// The lag structure and per-block sums of one correlator.
#[derive(Debug, Clone)]
pub(crate) struct MultiTau {
    /// Values per grid point.
    width: usize,
    /// Sums per lag (excluding the origin count).
    sums: usize,
    p: usize,
    levels: usize,
    /// Ring buffers, one per level, each (p + 1) slots of `width` values, allocated on the level's
    /// first push (a coarse level l at grid point 2^l, seeded with `first` for grid point 0).
    rings: Vec<Vec<f64>>,
    /// The value of grid point 0, the first point of every level.
    first: Vec<f64>,
    /// Values pushed per level, and the ring slot the next one goes to.
    pushed: Vec<u64>,
    heads: Vec<usize>,
    /// Lags in grid units, in the order of the sum arrays.
    lags: Vec<u64>,
    /// Per block: for each lag, `sums` values then the origin count.
    blocks: Vec<Vec<f64>>,
    block_len: u64,
    max_blocks: usize,
    /// Grid points pushed.
    points: u64,
}

impl MultiTau {
    /// `max_lag` in grid units; at least one level.
    pub fn new(
        width: usize,
        sums: usize,
        p: usize,
        max_lag: u64,
        min_blocks: usize,
        initial_block: u64,
    ) -> Self {
        let p = p.max(2).next_multiple_of(2);
        let mut levels = 1;
        while (p as u64) << (levels - 1) < max_lag && levels < 48 {
            levels += 1;
        }
        let mut lags = Vec::new();
        for l in 0..levels {
            let first = if l == 0 { 1 } else { p / 2 + 1 };
            for k in first..=p {
                lags.push((k as u64) << l);
            }
        }
        MultiTau {
            width,
            sums,
            p,
            levels,
            rings: vec![Vec::new(); levels],
            first: Vec::new(),
            pushed: vec![0; levels],
            heads: vec![0; levels],
            lags,
            blocks: Vec::new(),
            block_len: initial_block.max(1),
            max_blocks: 2 * min_blocks.max(1),
            points: 0,
        }
    }

    pub fn lags(&self) -> &[u64] {
        &self.lags
    }

    /// The lag of index `idx` in units of its level's origin spacing 2^l (the k of k · 2^l):
    /// the origins of that lag are this many lags' worth of spacings apart in one lag.
    pub fn lag_in_origin_spacings(&self, idx: usize) -> u64 {
        let level = if idx < self.p {
            0
        } else {
            1 + (idx - self.p) / (self.p / 2)
        };
        self.lags[idx] >> level
    }

    pub fn points(&self) -> u64 {
        self.points
    }

    #[cfg(test)]
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    fn stride(&self) -> usize {
        self.sums + 1
    }

    /// Pushes the value of grid point `self.points` (taken from `value`, `width` long) and
    /// accumulates every lag that ends here: `acc(now, then, sums)` adds the products of the
    /// increment `now − then` into `sums` (`self.sums` long).
    #[inline]
    pub fn push(&mut self, value: &[f64], mut acc: impl FnMut(&[f64], &[f64], &mut [f64])) {
        debug_assert_eq!(value.len(), self.width);
        let m = self.points;
        let mut block = (m / self.block_len) as usize;
        if block >= self.max_blocks {
            self.merge_blocks();
            block = (m / self.block_len) as usize;
        }
        while self.blocks.len() <= block {
            self.blocks.push(vec![0.0; self.lags.len() * self.stride()]);
        }
        let stride = self.stride();
        let (w, p) = (self.width, self.p);
        let slots = p + 1;
        let sums = &mut self.blocks[block];
        let mut lag_base = 0usize;
        for l in 0..self.levels {
            if l > 0 && m & ((1u64 << l) - 1) != 0 {
                break;
            }
            if m == 0 && l > 0 {
                // grid point 0 starts every level; coarse levels keep it in `first` until used
                self.first = value.to_vec();
                break;
            }
            let ring = &mut self.rings[l];
            if self.pushed[l] == 0 {
                *ring = vec![0.0; slots * w];
                if l > 0 {
                    ring[..w].copy_from_slice(&self.first);
                    self.pushed[l] = 1;
                    self.heads[l] = 1;
                }
            }
            let n = self.pushed[l];
            let head = self.heads[l];
            ring[head * w..(head + 1) * w].copy_from_slice(value);
            self.pushed[l] = n + 1;
            self.heads[l] = if head + 1 == slots { 0 } else { head + 1 };
            let first = if l == 0 { 1 } else { p / 2 + 1 };
            let now = &ring[head * w..(head + 1) * w];
            for k in first..=p {
                if (k as u64) > n {
                    break;
                }
                let back = if head >= k {
                    head - k
                } else {
                    head + slots - k
                };
                let then = &ring[back * w..(back + 1) * w];
                let idx = lag_base + (k - first);
                let s = &mut sums[idx * stride..(idx + 1) * stride];
                acc(now, then, &mut s[..stride - 1]);
                s[stride - 1] += 1.0;
            }
            lag_base += p + 1 - first;
        }
        self.points = m + 1;
    }

    fn merge_blocks(&mut self) {
        let old = std::mem::take(&mut self.blocks);
        let mut it = old.into_iter();
        while let Some(mut a) = it.next() {
            if let Some(b) = it.next() {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
            }
            self.blocks.push(a);
        }
        self.block_len *= 2;
    }

    /// The sums over all blocks except those in `skip`: per lag `sums` values then the count.
    pub fn totals_without(&self, skip: &[usize]) -> Vec<f64> {
        let mut t = vec![0.0; self.lags.len() * self.stride()];
        for (b, sums) in self.blocks.iter().enumerate() {
            if skip.contains(&b) {
                continue;
            }
            for (x, y) in t.iter_mut().zip(sums) {
                *x += y;
            }
        }
        t
    }

    /// The sums over all blocks except `skip`.
    pub fn totals(&self, skip: Option<usize>) -> Vec<f64> {
        match skip {
            Some(b) => self.totals_without(&[b]),
            None => self.totals_without(&[]),
        }
    }

    pub fn stride_len(&self) -> usize {
        self.stride()
    }

    /// Groups of blocks left out together by the jackknife: every block on its own, except a
    /// last block holding less than half as many windows as the first, which joins the one
    /// before it (a nearly empty block would otherwise count as a full replicate).
    pub fn jackknife_groups(&self) -> Vec<Vec<usize>> {
        let nb = self.blocks.len();
        let windows = |b: usize| self.blocks[b][self.stride() - 1];
        let mut groups: Vec<Vec<usize>> = (0..nb).map(|b| vec![b]).collect();
        if nb >= 3 && windows(nb - 1) < 0.5 * windows(0) {
            groups.pop();
            groups[nb - 2].push(nb - 1);
        }
        groups
    }
}

/// The expected fraction of a Brownian moment's mean-square increment that is left when the
/// mean increment of the same origins is subtracted: E[(1/n) Σ (ΔG_i − m̂)²] = f · 2Dτ, with m̂
/// the mean of the n increments over lag τ = q s whose origins are s apart (`q` =
/// [`MultiTau::lag_in_origin_spacings`]). Increments whose origins are d spacings apart overlap
/// over τ − d s, so Var m̂ = (2Dτ/n²) [n + 2 Σ_{d=1}^{min(q, n)−1} (n − d)(1 − d/q)] and
/// f = 1 − Var m̂ / (2Dτ); for q < n, f = 1 − q/n + (q² − 1)/(3n²) ≈ 1 − τ/T (T the span of
/// the origins). Dividing the mean-subtracted moment by f removes the −2τ/T bias of its local
/// slope (the estimated mean is pulled towards each run's own drift): exact for a Brownian
/// moment, to leading order in τ_c/T for one whose increments decorrelate after τ_c.
pub(crate) fn mean_subtraction_factor(origins: f64, lag_in_spacings: u64) -> f64 {
    let n = origins;
    let q = lag_in_spacings.max(1) as f64;
    if n < 1.0 {
        return f64::NAN;
    }
    let last = (lag_in_spacings.max(1) - 1).min(n as u64 - 1);
    let mut overlap = n;
    for d in 1..=last {
        let d = d as f64;
        overlap += 2.0 * (n - d) * (1.0 - d / q);
    }
    let f = 1.0 - overlap / (n * n);
    // one origin: the mean-subtracted moment is 0 whatever the fraction (0/0); it stays 0, as
    // without the correction (such a lag is never inside a window the rule or a user can use:
    // windows end at a tenth of the run)
    if f > 0.0 {
        f
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::MultiTau;

    /// Brute-force mean square increments of a series at every lag, all origins.
    fn brute(series: &[f64], lag: usize) -> (f64, f64) {
        let mut s = 0.0;
        let mut n = 0.0;
        for t in lag..series.len() {
            let d = series[t] - series[t - lag];
            s += d * d;
            n += 1.0;
        }
        (s, n)
    }

    /// The mean-subtraction factor: its closed form for q < n, and on seeded Gaussian random
    /// walks (unit variance per step) pushed through a correlator, the mean-subtracted ⟨ΔG²⟩
    /// divided by it is the lag at every lag, within 4 standard errors over 3000 walks; without
    /// it the longest lags fall short by many (so the check can fail).
    #[test]
    fn the_mean_subtraction_factor_unbiases_a_random_walk() {
        use super::mean_subtraction_factor;
        for (n, q) in [(100.0, 1), (100.0, 16), (37.0, 9), (1000.0, 12)] {
            let qf = q as f64;
            let closed = 1.0 - qf / n + (qf * qf - 1.0) / (3.0 * n * n);
            assert!(
                (mean_subtraction_factor(n, q) - closed).abs() < 1e-12,
                "n {n} q {q}"
            );
        }
        assert_eq!(mean_subtraction_factor(1.0, 4), 1.0);
        let seed0 = 4242;
        let (walks, points) = (3000, 200);
        let probe = MultiTau::new(1, 2, 8, 64, 4, 16);
        let lags = probe.lags().len();
        let (mut sum, mut sum2, mut raw) = (vec![0.0; lags], vec![0.0; lags], vec![0.0; lags]);
        for w in 0..walks {
            let mut rng = crate::chance::Rng::new(seed0 + w);
            let mut mt = MultiTau::new(1, 2, 8, 64, 4, 16);
            let mut g = 0.0;
            for _ in 0..points {
                mt.push(&[g], |a, b, s| {
                    let d = a[0] - b[0];
                    s[0] += d * d;
                    s[1] += d;
                });
                g += rng.gauss();
            }
            let tot = mt.totals(None);
            for idx in 0..lags {
                let (sq, lin, n) = (tot[3 * idx], tot[3 * idx + 1], tot[3 * idx + 2]);
                let left = sq / n - (lin / n) * (lin / n);
                let v = left / mean_subtraction_factor(n, mt.lag_in_origin_spacings(idx));
                sum[idx] += v;
                sum2[idx] += v * v;
                raw[idx] += left;
            }
        }
        let wf = walks as f64;
        let mut worst_raw: f64 = 0.0;
        for (idx, &lag) in probe.lags().iter().enumerate() {
            let mean = sum[idx] / wf;
            let se = ((sum2[idx] / wf - mean * mean) / (wf - 1.0)).sqrt();
            let lag = lag as f64;
            assert!(
                (mean - lag).abs() < 4.0 * se,
                "seeds {seed0}..: lag {lag}: corrected {mean:.3} ± {se:.3}"
            );
            worst_raw = worst_raw.max((lag - raw[idx] / wf) / se);
        }
        assert!(worst_raw > 10.0, "uncorrected bias only {worst_raw:.1} se");
    }

    /// Levels far beyond the data allocate nothing: memory follows what the grid reached, not
    /// the longest lag asked for (D's plateau window in a big box may be 10⁶ grid points).
    #[test]
    fn unreached_levels_allocate_no_ring() {
        let width = 1000;
        let mut mt = MultiTau::new(width, 2, 8, 1 << 30, 4, 16);
        assert!(mt.levels > 25);
        let v = vec![0.0; width];
        for _ in 0..100 {
            mt.push(&v, |_, _, _| {});
        }
        // 100 points (0..=99) reach levels 0..=6: 2^6 = 64 <= 99 < 128
        let allocated = mt.rings.iter().filter(|r| !r.is_empty()).count();
        assert_eq!(allocated, 7);
        assert!(mt
            .rings
            .iter()
            .all(|r| r.is_empty() || r.len() == 9 * width));
    }

    #[test]
    fn level_zero_is_exact_and_coarse_levels_use_subsampled_origins() {
        let mut x: u64 = 3;
        let mut g = 0.0;
        let mut series = Vec::new();
        let mut mt = MultiTau::new(1, 1, 8, 100, 4, 16);
        for _ in 0..1000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            g += (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            series.push(g);
            mt.push(&[g], |a, b, s| {
                let d = a[0] - b[0];
                s[0] += d * d;
            });
        }
        let tot = mt.totals(None);
        for (idx, &lag) in mt.lags().iter().enumerate() {
            let (s, n) = (tot[2 * idx], tot[2 * idx + 1]);
            if lag <= 8 {
                let (bs, bn) = brute(&series, lag as usize);
                assert_eq!(n, bn, "lag {lag}");
                assert!((s - bs).abs() < 1e-9 * bs, "lag {lag}: {s} vs {bs}");
            } else {
                // origins on the level's subgrid only
                let level = 1 + (idx - 8) / 4;
                let step = 1usize << level;
                let mut bs = 0.0;
                let mut bn = 0.0;
                for t in (0..series.len()).step_by(step) {
                    if t >= lag as usize {
                        let d = series[t] - series[t - lag as usize];
                        bs += d * d;
                        bn += 1.0;
                    }
                }
                assert_eq!(n, bn, "lag {lag}");
                assert!((s - bs).abs() < 1e-9 * bs, "lag {lag}");
            }
        }
        assert!(mt.block_count() >= 4 && mt.block_count() <= 8);
        // leave-one-out totals are consistent
        let mut sum = vec![0.0; tot.len()];
        for b in 0..mt.block_count() {
            let t = mt.totals(Some(b));
            for (s, v) in sum.iter_mut().zip(t) {
                *s += v;
            }
        }
        for (s, t) in sum.iter().zip(&tot) {
            let expect = (mt.block_count() as f64 - 1.0) * t;
            assert!((s - expect).abs() <= 1e-9 * expect.abs().max(1.0));
        }
    }
}
