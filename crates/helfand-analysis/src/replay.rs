//! The replay: velocities, lazily unfolded positions and Helfand moments from a snapshot and the
//! collisions that follow it, sampled on grids of interval Δt into multiple-tau accumulators.

#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0.0)` deliberately also rejects NaN
use crate::error::AnalysisError;
use crate::layout::{
    COMPONENTS, C_BULK, C_HEAT_X, C_HEAT_Y, C_SHEAR_DIAG, C_SHEAR_XY, SERIES, SUMS, S_C, S_C_C,
    S_KE, S_KE_C, S_KE_KE, S_KS, S_KS_C, S_KS_KS,
};
use crate::multitau::MultiTau;
use crate::options::{AnalysisOptions, Interval, KineticMode};
use crate::report::{self, Analysis};
use crate::window;
use helfand_engine::measure::Blocking;
use helfand_engine::theory::{self, Enskog};
use helfand_engine::{Collision, Snapshot};

/// Grid points of a multiple-tau block before the first merge.
const INITIAL_BLOCK: u64 = 64;

/// A disk as replayed: unfolded position at its own clock `t`, and its velocity.
#[derive(Debug, Clone, Copy)]
struct Disk {
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
    t: f64,
}

/// Per-disk contributions to the kinetic rates of the five components.
#[inline(always)]
fn rates_of(vx: f64, vy: f64) -> [f64; COMPONENTS] {
    let xx = vx * vx;
    let yy = vy * vy;
    let e = 0.5 * (xx + yy);
    [vx * vy, 0.5 * (xx - yy), e, vx * e, vy * e]
}

/// One sampling grid of the Helfand moments.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    pub dt: f64,
    pub start: f64,
    next_index: u64,
    pub next_time: f64,
    /// Cumulative sampled kinetic moments at `next_time`.
    sampled: [f64; COMPONENTS],
    /// Whether the sampled-mode sums are accumulated (needed for the sampled headline or a
    /// dt scan; skipping them makes the exact-only replay faster).
    both_modes: bool,
    pub corr: MultiTau,
}

/// The grid of unfolded positions for D.
#[derive(Debug, Clone)]
pub(crate) struct DiffusionGrid {
    pub dt: f64,
    start: f64,
    next_index: u64,
    next_time: f64,
    buffer: Vec<f64>,
    pub corr: MultiTau,
}

/// Everything a finished replay hands to the report.
#[derive(Debug, Clone)]
pub(crate) struct Finished {
    pub n: usize,
    pub box_size: [f64; 2],
    pub volume: f64,
    pub nu: f64,
    pub temperature: f64,
    pub t_e: f64,
    pub start: f64,
    pub end: f64,
    pub collisions: u64,
    pub momentum: [f64; 2],
    pub grids: Vec<Grid>,
    pub diffusion: DiffusionGrid,
    pub pressure_kinetic: [f64; 3],
    pub pressure_collisional: [f64; 3],
    pub z_blocks: Blocking,
    pub z_rate_blocks: Blocking,
}

/// Push-style replay: `Replay::new(&snapshot, &options)`, then [`Replay::push`] every collision in
/// time order, then [`Replay::finish`] with the end time of the recording. Memory is independent of
/// the number of collisions: O(N · levels) for D plus O(levels · P) per grid.
#[derive(Debug, Clone)]
pub struct Replay {
    n: usize,
    box_size: [f64; 2],
    volume: f64,
    nu: f64,
    temperature: f64,
    energy: f64,
    t_e: f64,
    start: f64,
    last: f64,
    collisions: u64,
    disks: Vec<Disk>,
    /// Kinetic rates dG_K/dt of the components now (bulk: minus the initial kinetic energy).
    rate: [f64; COMPONENTS],
    /// Exact kinetic moments at `last`.
    kinetic: [f64; COMPONENTS],
    /// Collisional moments (sum of jumps).
    collisional: [f64; COMPONENTS],
    /// Provisional mean collisional rate of the bulk moment, subtracted before differencing
    /// (E (Z_E − 1)); the exact mean is removed per lag afterwards.
    bulk_offset: f64,
    /// Σ v_a v_b (xx, yy, xy) now, its time integral, and Σ r_a δv_b over collisions.
    pressure_now: [f64; 3],
    pressure_integral: [f64; 3],
    virial: [f64; 3],
    z_block_time: f64,
    z_block_end: f64,
    z_block_virial: f64,
    z_block_collisions: u64,
    z_blocks: Blocking,
    z_rate_blocks: Blocking,
    grids: Vec<Grid>,
    diffusion: DiffusionGrid,
    /// Earliest pending grid time over all grids.
    next_emit: f64,
    resum_every: u64,
    resum_countdown: u64,
    options: AnalysisOptions,
}

impl Replay {
    /// Starts a replay at the snapshot's time.
    pub fn new(snapshot: &Snapshot, options: &AnalysisOptions) -> Result<Self, AnalysisError> {
        let n = snapshot.positions.len();
        if n < 2 || snapshot.velocities.len() != n || snapshot.images.len() != n {
            return Err(AnalysisError::Snapshot(format!(
                "need at least 2 disks with a position, image and velocity each ({} / {} / {})",
                n,
                snapshot.images.len(),
                snapshot.velocities.len()
            )));
        }
        let [lx, ly] = snapshot.box_size;
        if !(lx > 0.0 && ly > 0.0 && lx.is_finite() && ly.is_finite()) {
            return Err(AnalysisError::Snapshot(format!(
                "box {:?} is not positive and finite",
                snapshot.box_size
            )));
        }
        if !snapshot.time.is_finite() {
            return Err(AnalysisError::Snapshot("time is not finite".into()));
        }
        let mut disks = Vec::with_capacity(n);
        for i in 0..n {
            let p = snapshot.positions[i];
            let v = snapshot.velocities[i];
            let im = snapshot.images[i];
            if !p.iter().chain(&v).all(|c| c.is_finite()) {
                return Err(AnalysisError::Snapshot(format!(
                    "disk {i} has a non-finite position or velocity"
                )));
            }
            disks.push(Disk {
                x: p[0] + im[0] as f64 * lx,
                y: p[1] + im[1] as f64 * ly,
                vx: v[0],
                vy: v[1],
                t: snapshot.time,
            });
        }
        let volume = lx * ly;
        let nu = n as f64 * std::f64::consts::PI / 4.0 / volume;
        let energy: f64 = disks
            .iter()
            .map(|d| 0.5 * (d.vx * d.vx + d.vy * d.vy))
            .sum();
        let temperature = energy / n as f64;
        if !(temperature > 0.0) {
            return Err(AnalysisError::Snapshot("all disks are at rest".into()));
        }
        let enskog = Enskog::henderson(nu);
        let t_e = enskog.mean_free_time / temperature.sqrt();
        check_options(options)?;

        let mut dts = vec![options.dt.absolute(t_e)];
        for d in &options.dt_scan {
            let a = d.absolute(t_e);
            if !dts.iter().any(|&x| (x - a).abs() <= 1e-12 * a) {
                dts.push(a);
            }
        }
        let max_lag = options.max_lag_te * t_e;
        let both_modes = options.mode == KineticMode::Sampled || !options.dt_scan.is_empty();
        let grids = dts
            .iter()
            .map(|&dt| Grid {
                dt,
                start: snapshot.time,
                next_index: 0,
                next_time: snapshot.time,
                sampled: [0.0; COMPONENTS],
                both_modes,
                corr: MultiTau::new(
                    COMPONENTS * SERIES,
                    COMPONENTS * SUMS,
                    options.points_per_level,
                    (max_lag / dt).ceil() as u64,
                    options.blocks,
                    INITIAL_BLOCK,
                ),
            })
            .collect();
        let ddt = options.effective_diffusion_dt_te() * t_e;
        let diffusion_max_lag = window::diffusion_max_lag(
            options.max_lag_te,
            window::box_relaxation_time(nu, snapshot.box_size),
        )
        .max(options.diffusion_fit_window_te.map_or(0.0, |w| w[1]));
        let diffusion = DiffusionGrid {
            dt: ddt,
            start: snapshot.time,
            next_index: 0,
            next_time: snapshot.time,
            buffer: vec![0.0; 2 * n],
            corr: MultiTau::new(
                2 * n,
                2,
                options.diffusion_points_per_level,
                (diffusion_max_lag * t_e / ddt).ceil() as u64,
                options.blocks,
                INITIAL_BLOCK,
            ),
        };
        let mut replay = Replay {
            n,
            box_size: snapshot.box_size,
            volume,
            nu,
            temperature,
            energy,
            t_e,
            start: snapshot.time,
            last: snapshot.time,
            collisions: 0,
            disks,
            rate: [0.0; COMPONENTS],
            kinetic: [0.0; COMPONENTS],
            collisional: [0.0; COMPONENTS],
            bulk_offset: energy * (enskog.z - 1.0),
            pressure_now: [0.0; 3],
            pressure_integral: [0.0; 3],
            virial: [0.0; 3],
            z_block_time: t_e,
            z_block_end: snapshot.time + t_e,
            z_block_virial: 0.0,
            z_block_collisions: 0,
            z_blocks: Blocking::default(),
            z_rate_blocks: Blocking::default(),
            grids,
            diffusion,
            next_emit: snapshot.time,
            resum_every: 16 * n as u64,
            resum_countdown: 16 * n as u64,
            options: options.clone(),
        };
        replay.resum();
        Ok(replay)
    }

    /// Recomputes the kinetic rates from scratch (bounds incremental round-off).
    fn resum(&mut self) {
        let mut rate = [0.0; COMPONENTS];
        let mut p = [0.0; 3];
        for d in &self.disks {
            let r = rates_of(d.vx, d.vy);
            for c in 0..COMPONENTS {
                rate[c] += r[c];
            }
            p[0] += d.vx * d.vx;
            p[1] += d.vy * d.vy;
            p[2] += d.vx * d.vy;
        }
        rate[C_BULK] -= self.energy;
        self.rate = rate;
        self.pressure_now = p;
        self.resum_countdown = self.resum_every;
    }

    /// Number of disks.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The Enskog mean free time t_E (Henderson g₂, at the snapshot's temperature).
    pub fn mean_free_time(&self) -> f64 {
        self.t_e
    }

    /// Collisions pushed so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Time of the last event pushed (the snapshot's time before any).
    pub fn time(&self) -> f64 {
        self.last
    }

    /// Unfolded positions (folded + image · L at the snapshot, then free flight between the
    /// recorded collisions) at time `t` ≥ the last collision pushed.
    pub fn unfolded_positions(&self, t: f64) -> Vec<[f64; 2]> {
        self.disks
            .iter()
            .map(|d| [d.x + d.vx * (t - d.t), d.y + d.vy * (t - d.t)])
            .collect()
    }

    /// Velocities now.
    pub fn velocities(&self) -> Vec<[f64; 2]> {
        self.disks.iter().map(|d| [d.vx, d.vy]).collect()
    }

    /// How far the replayed state is from a later snapshot of the same run (taken after every
    /// collision pushed so far and before the next): the largest |Δ| of an unfolded position
    /// coordinate and of a velocity component. A consistency check for recordings that carry
    /// more than one snapshot; round-off only, ≈ 1e-12 or less per unit of time.
    pub fn deviation_from(&self, s: &Snapshot) -> Result<(f64, f64), AnalysisError> {
        if s.positions.len() != self.n || s.velocities.len() != self.n || s.images.len() != self.n {
            return Err(AnalysisError::Snapshot(format!(
                "snapshot has {} disks, replay {}",
                s.positions.len(),
                self.n
            )));
        }
        let [lx, ly] = s.box_size;
        let (mut dp, mut dv) = (0.0f64, 0.0f64);
        for (k, d) in self.disks.iter().enumerate() {
            let dt = s.time - d.t;
            let p = s.positions[k];
            let im = s.images[k];
            dp = dp
                .max((d.x + d.vx * dt - (p[0] + im[0] as f64 * lx)).abs())
                .max((d.y + d.vy * dt - (p[1] + im[1] as f64 * ly)).abs());
            let v = s.velocities[k];
            dv = dv.max((d.vx - v[0]).abs()).max((d.vy - v[1]).abs());
        }
        Ok((dp, dv))
    }

    /// Emits every grid point strictly before `t` (points at exactly `t` wait until the
    /// collisions at `t` are applied, so a window starting at `t` sees their rates).
    #[cold]
    fn emit_before(&mut self, t: f64, inclusive: bool) {
        let due = |tm: f64| if inclusive { tm <= t } else { tm < t };
        for g in 0..self.grids.len() {
            while due(self.grids[g].next_time) {
                self.emit_grid(g);
            }
        }
        while due(self.diffusion.next_time) {
            self.emit_diffusion();
        }
        self.next_emit = self
            .grids
            .iter()
            .map(|g| g.next_time)
            .fold(self.diffusion.next_time, f64::min);
    }

    fn emit_grid(&mut self, g: usize) {
        let grid = &mut self.grids[g];
        let tm = grid.next_time;
        let since = tm - self.last;
        let mut v = [0.0; COMPONENTS * SERIES];
        for c in 0..COMPONENTS {
            v[SERIES * c] = self.kinetic[c] + self.rate[c] * since;
            v[SERIES * c + 1] = grid.sampled[c];
            v[SERIES * c + 2] = self.collisional[c];
        }
        v[SERIES * C_BULK + 2] -= self.bulk_offset * (tm - self.start);
        if grid.both_modes {
            grid.corr.push(&v, |a, b, s| {
                for c in 0..COMPONENTS {
                    let ke = a[SERIES * c] - b[SERIES * c];
                    let ks = a[SERIES * c + 1] - b[SERIES * c + 1];
                    let cc = a[SERIES * c + 2] - b[SERIES * c + 2];
                    let s = &mut s[SUMS * c..SUMS * (c + 1)];
                    s[S_KE_KE] += ke * ke;
                    s[S_C_C] += cc * cc;
                    s[S_KE_C] += ke * cc;
                    s[S_KS_KS] += ks * ks;
                    s[S_KS_C] += ks * cc;
                    s[S_KE] += ke;
                    s[S_KS] += ks;
                    s[S_C] += cc;
                }
            });
        } else {
            // exact mode only: no sampled sums, and the linear sums only where a mean is removed
            grid.corr.push(&v, |a, b, s| {
                for c in 0..COMPONENTS {
                    let ke = a[SERIES * c] - b[SERIES * c];
                    let cc = a[SERIES * c + 2] - b[SERIES * c + 2];
                    let s = &mut s[SUMS * c..SUMS * (c + 1)];
                    s[S_KE_KE] += ke * ke;
                    s[S_C_C] += cc * cc;
                    s[S_KE_C] += ke * cc;
                    if c == C_BULK {
                        s[S_KE] += ke;
                        s[S_C] += cc;
                    }
                }
            });
        }
        for c in 0..COMPONENTS {
            grid.sampled[c] += self.rate[c] * grid.dt;
        }
        grid.next_index += 1;
        grid.next_time = grid.start + grid.next_index as f64 * grid.dt;
    }

    fn emit_diffusion(&mut self) {
        let d = &mut self.diffusion;
        let tm = d.next_time;
        for (k, disk) in self.disks.iter().enumerate() {
            let dt = tm - disk.t;
            d.buffer[2 * k] = disk.x + disk.vx * dt;
            d.buffer[2 * k + 1] = disk.y + disk.vy * dt;
        }
        d.corr.push(&d.buffer, |a, b, s| {
            let (mut sx, mut sy) = (0.0, 0.0);
            for (p, q) in a.chunks_exact(2).zip(b.chunks_exact(2)) {
                let dx = p[0] - q[0];
                let dy = p[1] - q[1];
                sx += dx * dx;
                sy += dy * dy;
            }
            s[0] += sx;
            s[1] += sy;
        });
        d.next_index += 1;
        d.next_time = d.start + d.next_index as f64 * d.dt;
    }

    fn invalid(&self, c: &Collision, reason: String) -> AnalysisError {
        AnalysisError::Collision {
            index: self.collisions,
            time: c.time,
            reason,
        }
    }

    /// Applies one collision. Collisions must come in non-decreasing time order, not before the
    /// snapshot.
    #[inline]
    pub fn push(&mut self, c: &Collision) -> Result<(), AnalysisError> {
        let t = c.time;
        let (i, j) = (c.i as usize, c.j as usize);
        // NaN fails the first comparison
        if !(t >= self.last) || i >= self.n || j >= self.n || i == j {
            return Err(self.invalid(
                c,
                format!(
                    "needs time >= {} and distinct disks < {} (got i = {}, j = {})",
                    self.last, self.n, c.i, c.j
                ),
            ));
        }
        if t > self.next_emit {
            self.emit_before(t, false);
        }
        self.close_z_blocks(t);
        // exact kinetic moments and the kinetic pressure up to t
        let since = t - self.last;
        for k in 0..COMPONENTS {
            self.kinetic[k] += self.rate[k] * since;
        }
        for k in 0..3 {
            self.pressure_integral[k] += self.pressure_now[k] * since;
        }
        self.last = t;

        let [dvx, dvy] = c.dv_i;
        let [rx, ry] = c.r_ij;
        let di = &mut self.disks[i];
        let dti = t - di.t;
        di.x += di.vx * dti;
        di.y += di.vy * dti;
        di.t = t;
        let (uix, uiy) = (di.vx, di.vy);
        di.vx = uix + dvx;
        di.vy = uiy + dvy;
        let (vix, viy) = (di.vx, di.vy);
        let dj = &mut self.disks[j];
        let dtj = t - dj.t;
        dj.x += dj.vx * dtj;
        dj.y += dj.vy * dtj;
        dj.t = t;
        let (ujx, ujy) = (dj.vx, dj.vy);
        dj.vx = ujx - dvx;
        dj.vy = ujy - dvy;
        let (vjx, vjy) = (dj.vx, dj.vy);

        let a = rates_of(vix, viy);
        let b = rates_of(vjx, vjy);
        let p = rates_of(uix, uiy);
        let q = rates_of(ujx, ujy);
        for k in 0..COMPONENTS {
            self.rate[k] += (a[k] + b[k]) - (p[k] + q[k]);
        }
        let de = a[C_BULK] - p[C_BULK];
        self.collisional[C_SHEAR_XY] += 0.5 * (rx * dvy + ry * dvx);
        self.collisional[C_SHEAR_DIAG] += 0.5 * (rx * dvx - ry * dvy);
        self.collisional[C_BULK] += 0.5 * (rx * dvx + ry * dvy);
        self.collisional[C_HEAT_X] += rx * de;
        self.collisional[C_HEAT_Y] += ry * de;

        // pressure tensor, exactly as the engine's online measurement does it
        self.pressure_now[0] += vix * vix + vjx * vjx - uix * uix - ujx * ujx;
        self.pressure_now[1] += viy * viy + vjy * vjy - uiy * uiy - ujy * ujy;
        self.pressure_now[2] += vix * viy + vjx * vjy - uix * uiy - ujx * ujy;
        self.virial[0] += rx * dvx;
        self.virial[1] += ry * dvy;
        self.virial[2] += rx * dvy;
        self.z_block_virial += rx * dvx + ry * dvy;
        self.z_block_collisions += 1;
        self.collisions += 1;

        self.resum_countdown -= 1;
        if self.resum_countdown == 0 {
            self.resum();
        }
        Ok(())
    }

    fn close_z_blocks(&mut self, t: f64) {
        while t >= self.z_block_end {
            let n = self.n as f64;
            let kt = self.temperature;
            let z = 1.0 + self.z_block_virial / (2.0 * self.z_block_time * n * kt);
            let rate = 2.0 * self.z_block_collisions as f64 / (n * self.z_block_time);
            self.z_blocks.push(z);
            self.z_rate_blocks
                .push(theory::z_from_collision_rate(rate, kt));
            self.z_block_virial = 0.0;
            self.z_block_collisions = 0;
            self.z_block_end += self.z_block_time;
        }
    }

    /// Ends the replay at `end_time` (≥ the last collision; usually the recording's end) and
    /// computes the analysis.
    pub fn finish(mut self, end_time: f64) -> Result<Analysis, AnalysisError> {
        if !(end_time >= self.last) {
            return Err(AnalysisError::EndTime {
                end: end_time,
                last: self.last,
            });
        }
        self.emit_before(end_time, true);
        self.close_z_blocks(end_time);
        let since = end_time - self.last;
        for k in 0..3 {
            self.pressure_integral[k] += self.pressure_now[k] * since;
        }
        let mut momentum = [0.0; 2];
        let mut energy = 0.0;
        for d in &self.disks {
            momentum[0] += d.vx;
            momentum[1] += d.vy;
            energy += 0.5 * (d.vx * d.vx + d.vy * d.vy);
        }
        let finished = Finished {
            n: self.n,
            box_size: self.box_size,
            volume: self.volume,
            nu: self.nu,
            temperature: energy / self.n as f64,
            t_e: self.t_e,
            start: self.start,
            end: end_time,
            collisions: self.collisions,
            momentum,
            grids: self.grids,
            diffusion: self.diffusion,
            pressure_kinetic: self.pressure_integral,
            pressure_collisional: self.virial,
            z_blocks: self.z_blocks,
            z_rate_blocks: self.z_rate_blocks,
        };
        report::build(&finished, &self.options)
    }
}

fn check_options(o: &AnalysisOptions) -> Result<(), AnalysisError> {
    let positive = |option: &'static str, x: f64| {
        if x > 0.0 && x.is_finite() {
            Ok(())
        } else {
            Err(AnalysisError::Option {
                option,
                reason: format!("must be a positive finite number, got {x}"),
            })
        }
    };
    let interval = |option: &'static str, i: Interval| match i {
        Interval::EnskogTimes(x) | Interval::Absolute(x) => positive(option, x),
    };
    interval("dt", o.dt)?;
    for &d in &o.dt_scan {
        interval("dt_scan", d)?;
    }
    positive("max_lag_te", o.max_lag_te)?;
    if let Some(d) = o.diffusion_dt_te {
        positive("diffusion_dt_te", d)?;
    }
    for (option, window) in [
        ("fit_window_te", o.fit_window_te),
        ("diffusion_fit_window_te", o.diffusion_fit_window_te),
    ] {
        if let Some([a, b]) = window {
            if !(a >= 0.0 && b > a && b.is_finite()) {
                return Err(AnalysisError::Option {
                    option,
                    reason: format!("need 0 <= A < B, got {a}:{b}"),
                });
            }
        }
    }
    if o.points_per_level < 2 || o.diffusion_points_per_level < 2 {
        return Err(AnalysisError::Option {
            option: "points_per_level",
            reason: "need at least 2 lags per level".into(),
        });
    }
    if o.blocks < 2 {
        return Err(AnalysisError::Option {
            option: "blocks",
            reason: "need at least 2 blocks for a standard error".into(),
        });
    }
    Ok(())
}

/// Replays a snapshot and the collisions after it, ending at the last collision (or at the
/// snapshot's time if there are none). See [`Replay`] to give the recording's own end time.
pub fn analyse(
    snapshot: &Snapshot,
    collisions: impl IntoIterator<Item = Collision>,
    options: &AnalysisOptions,
) -> Result<Analysis, AnalysisError> {
    let mut replay = Replay::new(snapshot, options)?;
    for c in collisions {
        replay.push(&c)?;
    }
    let end = replay.time();
    replay.finish(end)
}
