//! The replay: velocities, lazily unfolded positions and Helfand moments from a snapshot and the
//! collisions that follow it, sampled on grids of interval Δt into multiple-tau accumulators.

#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0.0)` deliberately also rejects NaN
use crate::error::AnalysisError;
use crate::greenkubo;
use crate::layout::{
    COMPONENTS, C_BULK, SERIES, SUMS, S_C, S_C_C, S_KE, S_KE_C, S_KE_KE, S_KS, S_KS_C, S_KS_KS,
};
use crate::multitau::MultiTau;
use crate::options::{AnalysisOptions, Interval, KineticMode};
use crate::report::{self, Analysis, Finished, Lags};
use crate::window;
use helfand_engine::moments::{HelfandAccumulator, VirialPressure};
use helfand_engine::text::shortest;
use helfand_engine::theory::Enskog;
use helfand_engine::{Clock, Collision, FreeFlight, Snapshot};
use std::sync::atomic::{AtomicBool, Ordering};

/// Grid points of a multiple-tau block before the first merge.
const INITIAL_BLOCK: u64 = 64;

/// The most grid points one gap between events may span. A real recording has a collision every
/// fraction of t_E, so no gap comes near this; a damaged or crafted time (1e300, finite) would
/// otherwise keep the replay emitting grid points for ever.
const MAX_GRID_POINTS_PER_GAP: f64 = 1e9;
/// Grid points emitted between two reads of a stop flag ([`Replay::push_unless_stopped`]):
/// one gap between events may span up to [`MAX_GRID_POINTS_PER_GAP`] of them (minutes).
const STOP_POLL_POINTS: u32 = 4096;
/// The finest sample grid accepted, in t_E (a disk collides about once per t_E); a sweep
/// refuses a finer `--dt` when it is planned, with this same limit.
pub const MIN_DT_TE: f64 = 1e-6;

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

/// The Green–Kubo bins ([`crate::greenkubo`]): Helfand flux increments and disk displacements.
#[derive(Debug, Clone)]
pub(crate) struct GkGrids {
    pub dt: f64,
    next_index: u64,
    next_time: f64,
    last_kinetic: [f64; COMPONENTS],
    last_collisional: [f64; COMPONENTS],
    pub flux: greenkubo::Linear,
    pub velocity_dt: f64,
    v_next_index: u64,
    v_next_time: f64,
    last_positions: Vec<f64>,
    increments: Vec<f64>,
    pub velocity: greenkubo::Linear,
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
    t_e: f64,
    start: f64,
    /// Velocities and lazily unfolded positions, each disk on its own clock.
    flight: FreeFlight,
    /// The five Helfand moments (bulk rate minus the initial kinetic energy).
    helfand: HelfandAccumulator,
    /// Provisional mean collisional rate of the bulk moment, subtracted before differencing
    /// (E (Z_E − 1)); the exact mean is removed per lag afterwards.
    bulk_offset: f64,
    /// Pressure tensor and Z blocks of one t_E, exactly as the engine's online measurement.
    pressure: VirialPressure,
    grids: Vec<Grid>,
    diffusion: DiffusionGrid,
    gk: Option<GkGrids>,
    /// Earliest pending grid time over all grids.
    next_emit: f64,
    /// The longest gap between events (or to the end) the replay accepts: MAX_GRID_POINTS_PER_GAP
    /// intervals of its finest grid.
    max_gap: f64,
    resum_every: u64,
    resum_countdown: u64,
    options: AnalysisOptions,
    /// A stop flag ended an emission half way: the grids are inconsistent, nothing more is
    /// accepted.
    stopped: bool,
    /// Grid points left before the next read of a stop flag.
    until_stop_poll: u32,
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
        let flight =
            FreeFlight::from_snapshot(snapshot).map_err(|e| AnalysisError::Snapshot(e.reason))?;
        let [lx, ly] = snapshot.box_size;
        let volume = lx * ly;
        let Some(clock) = Clock::of_snapshot(snapshot) else {
            return Err(AnalysisError::Snapshot("all disks are at rest".into()));
        };
        let (nu, temperature, t_e) = (clock.nu, clock.temperature, clock.t_e);
        // the kinetic energy the temperature is of (Σ in disk order, as the clock sums it)
        let energy: f64 = flight
            .disks()
            .iter()
            .map(|d| 0.5 * (d.vx * d.vx + d.vy * d.vy))
            .sum();
        let enskog = Enskog::henderson(nu);
        check_options(options)?;

        let mut dts = vec![options.dt.absolute(t_e)];
        for d in &options.dt_scan {
            let a = d.absolute(t_e);
            if !dts.iter().any(|&x| (x - a).abs() <= 1e-12 * a) {
                dts.push(a);
            }
        }
        // a grid far finer than the collisions adds nothing but time, and below this the gap
        // guard (MAX_GRID_POINTS_PER_GAP intervals) would call an ordinary gap between events
        // damage: --dt-abs 1e-300 was reported as "the recording's times are damaged"
        if let Some(&dt) = dts.iter().find(|&&dt| !(dt >= MIN_DT_TE * t_e)) {
            return Err(AnalysisError::Option {
                option: "dt (--dt, --dt-abs, --dt-scan)",
                reason: format!(
                    "a grid interval of {dt:e} is {:e} t_E, finer than {MIN_DT_TE:e} t_E (t_E = {t_e}); choose a larger one",
                    dt / t_e
                ),
            });
        }
        let max_lag = window::plateau_max_lag(
            options.max_lag_te,
            window::box_relaxation_time(nu, snapshot.box_size),
        )
        .max(options.fit_window_te.map_or(0.0, |w| w[1]))
            * t_e;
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
        let gk = options.green_kubo.map(|g| {
            let dt = g.dt_te * t_e;
            let vdt = g.velocity_dt_te * t_e;
            let mut last_positions = vec![0.0; 2 * n];
            for (k, disk) in flight.disks().iter().enumerate() {
                let [x, y] = disk.position_at(snapshot.time);
                last_positions[2 * k] = x;
                last_positions[2 * k + 1] = y;
            }
            GkGrids {
                dt,
                next_index: 1,
                next_time: snapshot.time + dt,
                last_kinetic: [0.0; COMPONENTS],
                last_collisional: [0.0; COMPONENTS],
                flux: greenkubo::Linear::new(
                    2 * COMPONENTS,
                    4 * COMPONENTS,
                    (g.max_lag_te / g.dt_te).ceil() as usize + 1,
                    options.blocks,
                ),
                velocity_dt: vdt,
                v_next_index: 1,
                v_next_time: snapshot.time + vdt,
                last_positions,
                increments: vec![0.0; 2 * n],
                velocity: greenkubo::Linear::new(
                    2 * n,
                    1,
                    (g.max_lag_te / g.velocity_dt_te).ceil() as usize + 1,
                    options.blocks,
                ),
            }
        });
        let finest_dt = dts.iter().fold(ddt.min(t_e), |a, &b| a.min(b));
        let helfand = HelfandAccumulator::new(snapshot.time, flight.velocities(), energy);
        let mut gk = gk;
        if let Some(g) = gk.as_mut() {
            g.last_kinetic = helfand.kinetic_at(snapshot.time);
            g.last_collisional = *helfand.collisional();
        }
        let pressure =
            VirialPressure::new(snapshot.time, flight.velocities(), temperature, Some(t_e));
        Ok(Replay {
            n,
            box_size: snapshot.box_size,
            volume,
            nu,
            t_e,
            start: snapshot.time,
            flight,
            helfand,
            bulk_offset: energy * (enskog.z - 1.0),
            pressure,
            grids,
            diffusion,
            gk,
            next_emit: snapshot.time,
            max_gap: MAX_GRID_POINTS_PER_GAP * finest_dt,
            resum_every: 16 * n as u64,
            resum_countdown: 16 * n as u64,
            options: options.clone(),
            stopped: false,
            until_stop_poll: STOP_POLL_POINTS,
        })
    }

    /// Recomputes the kinetic rates from scratch (bounds incremental round-off).
    fn resum(&mut self) {
        let t = self.flight.time();
        self.helfand.resum(t, self.flight.velocities());
        self.pressure.resum_kinetic(t, self.flight.velocities());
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
        self.pressure.collisions()
    }

    /// Time of the last event pushed (the snapshot's time before any).
    pub fn time(&self) -> f64 {
        self.flight.time()
    }

    /// The replayed disks (velocities, unfolded positions at any time ≥ [`time`](Self::time)).
    pub fn flight(&self) -> &FreeFlight {
        &self.flight
    }

    /// Unfolded positions (folded + image · L at the snapshot, then free flight between the
    /// recorded collisions) at time `t` ≥ the last collision pushed.
    pub fn unfolded_positions(&self, t: f64) -> Vec<[f64; 2]> {
        self.flight.unfolded_positions(t)
    }

    /// Velocities now.
    pub fn velocities(&self) -> Vec<[f64; 2]> {
        self.flight.velocities().collect()
    }

    /// How far the replayed state is from a later snapshot of the same run (taken after every
    /// collision pushed so far and before the next): the largest |Δ| of an unfolded position
    /// coordinate and of a velocity component. A consistency check for recordings that carry
    /// more than one snapshot; round-off only, ≈ 1e-12 or less per unit of time.
    pub fn deviation_from(&self, s: &Snapshot) -> Result<(f64, f64), AnalysisError> {
        let d = self
            .flight
            .deviation_from(s)
            .map_err(|e| AnalysisError::Snapshot(e.reason))?;
        Ok((d.position, d.velocity))
    }

    /// Emits every grid point strictly before `t` (points at exactly `t` wait until the
    /// collisions at `t` are applied, so a window starting at `t` sees their rates).
    /// With `stop`, the flag is read every [`STOP_POLL_POINTS`] grid points; `false` when it
    /// was set (the emission is then unfinished and the replay marked stopped).
    #[cold]
    fn emit_before(&mut self, t: f64, inclusive: bool, stop: Option<&AtomicBool>) -> bool {
        let due = |tm: f64| if inclusive { tm <= t } else { tm < t };
        // counted across calls, so many short emissions read the flag as often as one long one
        let mut until_poll = self.until_stop_poll;
        let mut stopped = || {
            until_poll -= 1;
            if until_poll > 0 {
                return false;
            }
            until_poll = STOP_POLL_POINTS;
            stop.is_some_and(|f| f.load(Ordering::Relaxed))
        };
        for g in 0..self.grids.len() {
            while due(self.grids[g].next_time) {
                if stopped() {
                    self.stopped = true;
                    return false;
                }
                self.emit_grid(g);
            }
        }
        while due(self.diffusion.next_time) {
            if stopped() {
                self.stopped = true;
                return false;
            }
            self.emit_diffusion();
        }
        let mut next = self.diffusion.next_time;
        if self.gk.is_some() {
            while self.gk.as_ref().is_some_and(|g| due(g.next_time)) {
                if stopped() {
                    self.stopped = true;
                    return false;
                }
                self.emit_gk_flux();
            }
            while self.gk.as_ref().is_some_and(|g| due(g.v_next_time)) {
                if stopped() {
                    self.stopped = true;
                    return false;
                }
                self.emit_gk_velocity();
            }
            let g = self.gk.as_ref().expect("checked");
            next = next.min(g.next_time).min(g.v_next_time);
        }
        self.next_emit = self.grids.iter().map(|g| g.next_time).fold(next, f64::min);
        self.until_stop_poll = until_poll;
        true
    }

    /// One bin of the Helfand fluxes: the increments since the previous bin (kinetic exact,
    /// collisional jumps; the bulk's mean pV term taken out as on the grids).
    fn emit_gk_flux(&mut self) {
        let g = self.gk.as_mut().expect("called with GK grids");
        let tm = g.next_time;
        let kinetic = self.helfand.kinetic_at(tm);
        let collisional = *self.helfand.collisional();
        let mut v = [0.0; 2 * COMPONENTS];
        for c in 0..COMPONENTS {
            v[c] = kinetic[c] - g.last_kinetic[c];
            v[COMPONENTS + c] = collisional[c] - g.last_collisional[c];
        }
        v[COMPONENTS + C_BULK] -= self.bulk_offset * g.dt;
        g.last_kinetic = kinetic;
        g.last_collisional = collisional;
        g.flux.push(&v, |a, b, s| {
            for c in 0..COMPONENTS {
                let (ak, ac) = (a[c], a[COMPONENTS + c]);
                let (bk, bc) = (b[c], b[COMPONENTS + c]);
                let s = &mut s[4 * c..4 * (c + 1)];
                s[0] += ak * bk;
                s[1] += ac * bc;
                s[2] += ak * bc;
                s[3] += ac * bk;
            }
        });
        g.next_index += 1;
        g.next_time = self.start + g.next_index as f64 * g.dt;
    }

    /// One bin of the velocities: every disk's displacement since the previous bin.
    fn emit_gk_velocity(&mut self) {
        let g = self.gk.as_mut().expect("called with GK grids");
        let tm = g.v_next_time;
        for (k, disk) in self.flight.disks().iter().enumerate() {
            let [x, y] = disk.position_at(tm);
            g.increments[2 * k] = x - g.last_positions[2 * k];
            g.increments[2 * k + 1] = y - g.last_positions[2 * k + 1];
            g.last_positions[2 * k] = x;
            g.last_positions[2 * k + 1] = y;
        }
        g.velocity.push(&g.increments, |a, b, s| {
            s[0] += a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        });
        g.v_next_index += 1;
        g.v_next_time = self.start + g.v_next_index as f64 * g.velocity_dt;
    }

    fn emit_grid(&mut self, g: usize) {
        let grid = &mut self.grids[g];
        let tm = grid.next_time;
        let kinetic = self.helfand.kinetic_at(tm);
        let collisional = self.helfand.collisional();
        let mut v = [0.0; COMPONENTS * SERIES];
        for c in 0..COMPONENTS {
            v[SERIES * c] = kinetic[c];
            v[SERIES * c + 1] = grid.sampled[c];
            v[SERIES * c + 2] = collisional[c];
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
            grid.corr.push(&v, accumulate_exact);
        }
        for (sampled, rate) in grid.sampled.iter_mut().zip(self.helfand.rates()) {
            *sampled += rate * grid.dt;
        }
        grid.next_index += 1;
        grid.next_time = grid.start + grid.next_index as f64 * grid.dt;
    }

    fn emit_diffusion(&mut self) {
        let d = &mut self.diffusion;
        let tm = d.next_time;
        for (k, disk) in self.flight.disks().iter().enumerate() {
            let [x, y] = disk.position_at(tm);
            d.buffer[2 * k] = x;
            d.buffer[2 * k + 1] = y;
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
            index: self.pressure.collisions(),
            time: c.time,
            reason,
        }
    }

    /// The collision rule `verify` checks (helfand-record's `check_collision`, same tolerance):
    /// the pair in contact (|r_ij| = σ), approaching, and δv_i = s·r_ij with the elastic
    /// s = −(v_ij·r_ij)/|r_ij|². A recording whose CRCs are valid but whose collision breaks it
    /// (a rewritten file, a writer bug) would otherwise give a wrong Z with exit 0.
    #[inline]
    fn check_collision_rule(&self, c: &Collision) -> Result<(), AnalysisError> {
        const TOLERANCE: f64 = 1e-9;
        let (vi, vj) = (
            self.flight.velocity(c.i as usize),
            self.flight.velocity(c.j as usize),
        );
        let (r, dv) = (c.r_ij, c.dv_i);
        let r2 = r[0] * r[0] + r[1] * r[1];
        let b = (vi[0] - vj[0]) * r[0] + (vi[1] - vj[1]) * r[1];
        // without a square root or a division on the hot path: with |r|² = 1 within 2·10⁻⁹,
        // |s − elastic| = |δv·r + b|/|r|² and the part across r is |δv × r|/|r| to 10⁻⁹
        let tol = TOLERANCE * (-b).max(r2);
        let along = dv[0] * r[0] + dv[1] * r[1];
        let across = (dv[0] * r[1] - dv[1] * r[0]).abs();
        // written as "within" so that NaN fails
        if (r2 - 1.0).abs() <= 2.0 * TOLERANCE
            && b < 0.0
            && (along + b).abs() <= tol
            && across <= tol
        {
            return Ok(());
        }
        let (s, elastic) = (along / r2, -b / r2);
        Err(self.invalid(
            c,
            format!(
                "breaks the collision rule (|r_ij| = {}, v_ij . r_ij = {b:e}, velocity change {dv:?}: factor {s} along r_ij, elastic {elastic}); `helfand verify` names the first bad event",
                r2.sqrt()
            ),
        ))
    }

    /// Applies one collision. Collisions must come in non-decreasing time order, not before the
    /// snapshot.
    #[inline]
    pub fn push(&mut self, c: &Collision) -> Result<(), AnalysisError> {
        self.push_unless_stopped(c, None).map(|_| ())
    }

    /// [`Replay::push`] that also reads `stop` while it emits the grid points before the
    /// collision (every [`STOP_POLL_POINTS`] of them; one gap may hold up to
    /// [`MAX_GRID_POINTS_PER_GAP`]): `Ok(false)` when the flag was set, and the replay is then
    /// unfinished ([`AnalysisError::Interrupted`] from every later call).
    #[inline]
    pub fn push_unless_stopped(
        &mut self,
        c: &Collision,
        stop: Option<&AtomicBool>,
    ) -> Result<bool, AnalysisError> {
        if self.stopped {
            return Err(AnalysisError::Interrupted);
        }
        let t = c.time;
        let (i, j) = (c.i as usize, c.j as usize);
        let last = self.flight.time();
        // NaN fails the first comparison; an infinite time would emit grid points forever
        if !(t >= last) || t == f64::INFINITY || i >= self.n || j >= self.n || i == j {
            return Err(self.invalid(
                c,
                format!(
                    "needs a finite time >= {} and distinct disks < {} (got i = {}, j = {})",
                    last, self.n, c.i, c.j
                ),
            ));
        }
        if t > self.next_emit {
            if t - last > self.max_gap {
                return Err(self.invalid(
                    c,
                    format!(
                        "comes {} time units after the event before it, more than {:e} grid \
                         intervals: the recording's times are damaged",
                        t - last,
                        MAX_GRID_POINTS_PER_GAP
                    ),
                ));
            }
            if !self.emit_before(t, false, stop) {
                return Ok(false);
            }
        }
        self.check_collision_rule(c)?;
        let v = self.flight.apply(c);
        self.helfand.collision(c, &v);
        self.pressure.collision(c, &v);

        self.resum_countdown -= 1;
        if self.resum_countdown == 0 {
            self.resum();
        }
        Ok(true)
    }

    /// Ends the replay at `end_time` (≥ the last collision; usually the recording's end) and
    /// computes the analysis.
    pub fn finish(mut self, end_time: f64) -> Result<Analysis, AnalysisError> {
        let last = self.flight.time();
        if !(end_time >= last) || end_time - last > self.max_gap {
            return Err(AnalysisError::EndTime {
                end: end_time,
                last,
            });
        }
        if self.stopped {
            return Err(AnalysisError::Interrupted);
        }
        self.emit_before(end_time, true, None);
        self.pressure.close_blocks_until(end_time);
        let mut momentum = [0.0; 2];
        let mut energy = 0.0;
        for [vx, vy] in self.flight.velocities() {
            momentum[0] += vx;
            momentum[1] += vy;
            energy += 0.5 * (vx * vx + vy * vy);
        }
        let temperature = energy / self.n as f64;
        let finished = Finished {
            n: self.n,
            box_size: self.box_size,
            volume: self.volume,
            nu: self.nu,
            temperature,
            t_e: self.t_e,
            start: self.start,
            end: end_time,
            collisions: self.pressure.collisions(),
            momentum,
            grids: self
                .grids
                .into_iter()
                .map(|g| Lags {
                    dt: g.dt,
                    corr: g.corr,
                })
                .collect(),
            diffusion: Lags {
                dt: self.diffusion.dt,
                corr: self.diffusion.corr,
            },
            pressure: self.pressure.summary(end_time, self.volume, temperature),
            green_kubo: self.gk,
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
                reason: format!("must be a positive finite number, got {}", shortest(x)),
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
                    reason: format!("need 0 <= A < B, got {}:{}", shortest(a), shortest(b)),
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

/// The exact-mode sums of one pair of grid points (`a` the later, `b` the earlier; every
/// component's series laid out as `layout::SERIES`) into `s`: each component's kinetic and
/// collisional squares and their cross product, and the linear sums only of the bulk component,
/// the one whose mean is removed (no sampled sums). The synthetic moments of the chance-rejection
/// test (`chance.rs`) accumulate through this same function.
#[inline(always)]
pub(crate) fn accumulate_exact(a: &[f64], b: &[f64], s: &mut [f64]) {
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
}
