//! The physics of the collision stream, written once: the Helfand-moment components, their
//! kinetic rates and collisional jumps, and the virial pressure / Z accumulator. The engine's
//! [`OnlineMeasurements`](crate::measure::OnlineMeasurements), the recorder's running moments and
//! the analysis replay all use these, so the three cannot drift apart (m = 1, σ = 1).
//!
//! One form for every collisional term: the symmetric virial tensor of a collision,
//! W = [r_x δv_x, r_y δv_y, ½(r_x δv_y + r_y δv_x)] (r = r_ij, δv = δv_i). For a central impulse
//! (δv ∥ r) r_x δv_y = r_y δv_x exactly, but not in floating point; the symmetric mean is the
//! estimator that does not prefer one of the two equal products, keeps W symmetric under x ↔ y,
//! and is the form the analysis already used for the shear jump. The shear, bulk and pressure
//! terms are all read off W: shear xy = W_xy, shear (xx−yy)/2 = ½(W_xx − W_yy), bulk trace/2 =
//! ½(W_xx + W_yy), pressure tensor = Σ W / (V Δt) + kinetic part.

use crate::measure::Blocking;
use crate::observer::Collision;
use crate::theory;

/// The Helfand-moment components, in the order of every `[f64; COMPONENTS]` array here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Component {
    /// Shear, P_xy: rate Σ v_x v_y, jump W_xy.
    ShearXy = 0,
    /// Shear, (P_xx − P_yy)/2: rate Σ (v_x² − v_y²)/2, jump (W_xx − W_yy)/2.
    ShearDiagonal = 1,
    /// Bulk, trace/2: rate Σ |v|²/2, jump (W_xx + W_yy)/2 (the mean P V is subtracted later).
    BulkTrace = 2,
    /// Heat flux x: rate Σ v_x e, jump x_ij δe_i (e = |v|²/2).
    HeatX = 3,
    /// Heat flux y: rate Σ v_y e, jump y_ij δe_i.
    HeatY = 4,
}

/// Number of Helfand-moment components.
pub const COMPONENTS: usize = 5;

impl Component {
    /// Every component, in index order.
    pub const ALL: [Component; COMPONENTS] = [
        Component::ShearXy,
        Component::ShearDiagonal,
        Component::BulkTrace,
        Component::HeatX,
        Component::HeatY,
    ];

    /// Index into a `[f64; COMPONENTS]` array.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name the recording format uses (`recordings/FORMAT.md`).
    pub const fn name(self) -> &'static str {
        match self {
            Component::ShearXy => "shear_xy",
            Component::ShearDiagonal => "shear_xx_yy",
            Component::BulkTrace => "bulk_trace",
            Component::HeatX => "heat_x",
            Component::HeatY => "heat_y",
        }
    }
}

const BULK: usize = Component::BulkTrace.index();

/// The kinetic rates dG/dt that one disk of velocity `v` contributes to the five components.
#[inline(always)]
pub fn kinetic_rates(v: [f64; 2]) -> [f64; COMPONENTS] {
    let [vx, vy] = v;
    let xx = vx * vx;
    let yy = vy * vy;
    let e = 0.5 * (xx + yy);
    [vx * vy, 0.5 * (xx - yy), e, vx * e, vy * e]
}

/// The symmetric virial tensor [xx, yy, xy] of one collision (see the module docs for why
/// symmetric).
#[inline(always)]
pub fn virial_tensor(c: &Collision) -> [f64; 3] {
    let [rx, ry] = c.r_ij;
    let [dvx, dvy] = c.dv_i;
    [rx * dvx, ry * dvy, 0.5 * (rx * dvy + ry * dvx)]
}

/// The jumps of the five collisional moments at one collision, given its virial tensor and the
/// kinetic-energy change δe_i of disk i.
#[inline(always)]
pub fn collisional_jumps(
    c: &Collision,
    virial: [f64; 3],
    energy_change_i: f64,
) -> [f64; COMPONENTS] {
    let [w_xx, w_yy, w_xy] = virial;
    let [rx, ry] = c.r_ij;
    [
        w_xy,
        0.5 * (w_xx - w_yy),
        0.5 * (w_xx + w_yy),
        rx * energy_change_i,
        ry * energy_change_i,
    ]
}

/// Σ v_a v_b [xx, yy, xy] of a set of velocities (m = 1): the kinetic pressure tensor times V.
pub fn kinetic_tensor(velocities: impl IntoIterator<Item = [f64; 2]>) -> [f64; 3] {
    let mut k = [0.0; 3];
    for [vx, vy] in velocities {
        k[0] += vx * vx;
        k[1] += vy * vy;
        k[2] += vx * vy;
    }
    k
}

/// The velocities of the two disks of a collision, before and after it (`[i, j]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairVelocities {
    /// Velocities of disks i and j before the collision.
    pub before: [[f64; 2]; 2],
    /// Velocities of disks i and j after it.
    pub after: [[f64; 2]; 2],
}

impl PairVelocities {
    /// From the velocities before the collision (after = before ± δv_i), as a replay has them.
    #[inline(always)]
    pub fn from_before(c: &Collision, ui: [f64; 2], uj: [f64; 2]) -> Self {
        let dv = c.dv_i;
        PairVelocities {
            before: [ui, uj],
            after: [
                [ui[0] + dv[0], ui[1] + dv[1]],
                [uj[0] - dv[0], uj[1] - dv[1]],
            ],
        }
    }

    /// From the velocities after the collision (before = after ∓ δv_i), as an engine observer
    /// sees them in the state.
    #[inline(always)]
    pub fn from_after(c: &Collision, vi: [f64; 2], vj: [f64; 2]) -> Self {
        let dv = c.dv_i;
        PairVelocities {
            before: [
                [vi[0] - dv[0], vi[1] - dv[1]],
                [vj[0] + dv[0], vj[1] + dv[1]],
            ],
            after: [vi, vj],
        }
    }

    /// The change of Σ v_a v_b [xx, yy, xy] over the pair.
    #[inline(always)]
    pub fn kinetic_tensor_change(&self) -> [f64; 3] {
        let [vi, vj] = self.after;
        let [ui, uj] = self.before;
        [
            vi[0] * vi[0] + vj[0] * vj[0] - ui[0] * ui[0] - uj[0] * uj[0],
            vi[1] * vi[1] + vj[1] * vj[1] - ui[1] * ui[1] - uj[1] * uj[1],
            vi[0] * vi[1] + vj[0] * vj[1] - ui[0] * ui[1] - uj[0] * uj[1],
        ]
    }
}

/// The five Helfand moments G(t) − G(start), split into the kinetic part (exact time integral of
/// the piecewise-constant rate between collisions) and the collisional part (sum of the jumps).
#[derive(Debug, Clone, Default)]
pub struct HelfandAccumulator {
    last: f64,
    /// Subtracted from the bulk rate (e.g. the initial kinetic energy, so that the bulk kinetic
    /// moment does not grow like E t); zero gives the raw trace.
    bulk_rate_offset: f64,
    rate: [f64; COMPONENTS],
    kinetic: [f64; COMPONENTS],
    collisional: [f64; COMPONENTS],
}

impl HelfandAccumulator {
    /// All moments zero at `time`, rates from the velocities of every disk.
    pub fn new(
        time: f64,
        velocities: impl IntoIterator<Item = [f64; 2]>,
        bulk_rate_offset: f64,
    ) -> Self {
        let mut h = HelfandAccumulator {
            last: time,
            bulk_rate_offset,
            ..Default::default()
        };
        h.resum(time, velocities);
        h
    }

    #[inline(always)]
    fn integrate_to(&mut self, t: f64) {
        let since = t - self.last;
        for k in 0..COMPONENTS {
            self.kinetic[k] += self.rate[k] * since;
        }
        self.last = t;
    }

    /// Integrates to `time` (≥ the last event) and recomputes the rates from the velocities of
    /// every disk, so incremental round-off cannot build up.
    pub fn resum(&mut self, time: f64, velocities: impl IntoIterator<Item = [f64; 2]>) {
        self.integrate_to(time);
        let mut rate = [0.0; COMPONENTS];
        for v in velocities {
            let r = kinetic_rates(v);
            for k in 0..COMPONENTS {
                rate[k] += r[k];
            }
        }
        rate[BULK] -= self.bulk_rate_offset;
        self.rate = rate;
    }

    /// One collision (not before the last event) with the velocities of its pair.
    #[inline]
    pub fn collision(&mut self, c: &Collision, v: &PairVelocities) {
        self.integrate_to(c.time);
        let a = kinetic_rates(v.after[0]);
        let b = kinetic_rates(v.after[1]);
        let p = kinetic_rates(v.before[0]);
        let q = kinetic_rates(v.before[1]);
        for k in 0..COMPONENTS {
            self.rate[k] += (a[k] + b[k]) - (p[k] + q[k]);
        }
        let jumps = collisional_jumps(c, virial_tensor(c), a[BULK] - p[BULK]);
        for (moment, jump) in self.collisional.iter_mut().zip(jumps) {
            *moment += jump;
        }
    }

    /// Time of the last event (collision or re-sum).
    pub fn time(&self) -> f64 {
        self.last
    }

    /// The kinetic rates dG_K/dt now (bulk: minus the offset).
    #[inline(always)]
    pub fn rates(&self) -> &[f64; COMPONENTS] {
        &self.rate
    }

    /// The kinetic moments at `t` ≥ the last event.
    #[inline(always)]
    pub fn kinetic_at(&self, t: f64) -> [f64; COMPONENTS] {
        let since = t - self.last;
        let mut g = self.kinetic;
        for (moment, rate) in g.iter_mut().zip(self.rate) {
            *moment += rate * since;
        }
        g
    }

    /// The collisional moments (sums of the jumps so far).
    #[inline(always)]
    pub fn collisional(&self) -> &[f64; COMPONENTS] {
        &self.collisional
    }
}

/// Pressure tensor and Z of a stretch of collision stream, from [`VirialPressure::summary`].
#[derive(Debug, Clone, PartialEq)]
pub struct PressureSummary {
    /// Simulated time of the stretch.
    pub duration: f64,
    /// Collisions in it.
    pub collisions: u64,
    /// ω = 2 C / (N t).
    pub collision_rate_per_disk: f64,
    /// Pressure tensor [xx, yy, xy], kinetic + collisional, and its two parts.
    pub tensor: [f64; 3],
    /// The kinetic part [xx, yy, xy].
    pub tensor_kinetic: [f64; 3],
    /// The collisional (virial) part [xx, yy, xy].
    pub tensor_collisional: [f64; 3],
    /// Z = P/(n k_BT) from the trace of the tensor.
    pub z_virial: f64,
    /// Standard error of `z_virial` from its block averages (`None` with too few blocks for one).
    pub z_virial_stderr: Option<f64>,
    /// Z from ω by Z − 1 = (√π/4) ω σ √(m/k_BT).
    pub z_from_collision_rate: f64,
    /// Standard error of `z_from_collision_rate`, likewise.
    pub z_from_collision_rate_stderr: Option<f64>,
    /// Standard error of Z_virial − Z_collision_rate, from the blocks of their difference.
    pub z_difference_stderr: Option<f64>,
}

/// The virial pressure / Z accumulator: Σ v_a v_b now and its time integral, Σ W over collisions,
/// the collision count, and block averages of Z (virial and collision-rate routes) for their
/// standard errors.
#[derive(Debug, Clone, Default)]
pub struct VirialPressure {
    n: usize,
    /// k_BT the block Z values are computed with (the start's).
    temperature: f64,
    start: f64,
    last: f64,
    collisions: u64,
    kinetic_now: [f64; 3],
    kinetic_integral: [f64; 3],
    virial: [f64; 3],
    /// Σ (W_xx + W_yy), summed per collision as the blocks are (not the trace of `virial`,
    /// whose two sums round differently).
    virial_trace: f64,
    block_time: f64,
    block_end: f64,
    block_virial: f64,
    block_collisions: u64,
    z_virial_blocks: Blocking,
    z_rate_blocks: Blocking,
    z_difference_blocks: Blocking,
}

impl VirialPressure {
    /// Starts at `time` with the velocities of every disk and k_BT = `temperature`. Z blocks are
    /// `block_time` long (usually one t_E); `None` keeps no blocks.
    pub fn new(
        time: f64,
        velocities: impl IntoIterator<Item = [f64; 2]>,
        temperature: f64,
        block_time: Option<f64>,
    ) -> Self {
        let mut n = 0;
        let kinetic_now = kinetic_tensor(velocities.into_iter().inspect(|_| n += 1));
        let block_time = block_time.unwrap_or(f64::INFINITY);
        VirialPressure {
            n,
            temperature,
            start: time,
            last: time,
            kinetic_now,
            block_time,
            block_end: time + block_time,
            ..Default::default()
        }
    }

    #[inline(always)]
    fn integrate_to(&mut self, t: f64) {
        let since = t - self.last;
        for a in 0..3 {
            self.kinetic_integral[a] += self.kinetic_now[a] * since;
        }
        self.last = t;
    }

    /// Closes every Z block that ends at or before `t`.
    #[inline(always)]
    pub fn close_blocks_until(&mut self, t: f64) {
        // one predictable branch on the hot path; the loop lives out of line (a loop with a
        // call inside, inlined here, cost the analysis replay ~10 % of its speed)
        if t >= self.block_end {
            self.close_blocks_out_of_line(t);
        }
    }

    #[cold]
    #[inline(never)]
    fn close_blocks_out_of_line(&mut self, t: f64) {
        while t >= self.block_end {
            let n = self.n as f64;
            let kt = self.temperature;
            let z_virial = 1.0 + self.block_virial / (2.0 * self.block_time * n * kt);
            let rate = 2.0 * self.block_collisions as f64 / (n * self.block_time);
            let z_rate = theory::z_from_collision_rate(rate, kt);
            self.z_virial_blocks.push(z_virial);
            self.z_rate_blocks.push(z_rate);
            self.z_difference_blocks.push(z_virial - z_rate);
            self.block_virial = 0.0;
            self.block_collisions = 0;
            self.block_end += self.block_time;
        }
    }

    /// One collision (not before the last event) with the velocities of its pair.
    #[inline]
    pub fn collision(&mut self, c: &Collision, v: &PairVelocities) {
        self.close_blocks_until(c.time);
        self.integrate_to(c.time);
        let dk = v.kinetic_tensor_change();
        let w = virial_tensor(c);
        for a in 0..3 {
            self.kinetic_now[a] += dk[a];
            self.virial[a] += w[a];
        }
        let trace = w[0] + w[1];
        self.block_virial += trace;
        self.virial_trace += trace;
        self.block_collisions += 1;
        self.collisions += 1;
    }

    /// Integrates to `time` and recomputes Σ v_a v_b from every disk (bounds round-off).
    pub fn resum_kinetic(&mut self, time: f64, velocities: impl IntoIterator<Item = [f64; 2]>) {
        self.integrate_to(time);
        self.kinetic_now = kinetic_tensor(velocities);
    }

    /// The time it started at.
    pub fn start_time(&self) -> f64 {
        self.start
    }

    /// Collisions so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Σ W [xx, yy, xy] over the collisions so far.
    pub fn virial(&self) -> [f64; 3] {
        self.virial
    }

    /// Σ (W_xx + W_yy) over the collisions so far, summed as the blocks and
    /// [`Self::z_virial_of_collisions`] sum it (differences of it give the Z of any stretch).
    pub fn virial_trace(&self) -> f64 {
        self.virial_trace
    }

    /// Z from `start` to `end` by the virial theorem with the kinetic part taken as exactly 1
    /// (elastic collisions keep k_BT): Z = 1 + Σ r_ij·δv_i / (2 t N k_BT), k_BT the start's, the
    /// formula of the blocks. [`Self::summary`]'s `z_virial` integrates the kinetic tensor
    /// instead, which agrees to round-off.
    pub fn z_virial_of_collisions(&self, end: f64) -> f64 {
        let duration = end - self.start;
        1.0 + self.virial_trace / (2.0 * duration * self.n as f64 * self.temperature)
    }

    /// Standard error of the block Z (virial route); `None` with too few blocks.
    pub fn z_virial_stderr(&self) -> Option<f64> {
        self.z_virial_blocks.standard_error()
    }

    /// The pressure tensor and Z from the start to `end` (≥ the last collision) in a box of
    /// area `volume`, with k_BT = `temperature` (usually the end's). Does not close blocks.
    pub fn summary(&self, end: f64, volume: f64, temperature: f64) -> PressureSummary {
        let duration = end - self.start;
        let n = self.n as f64;
        let mut kinetic_integral = self.kinetic_integral;
        for (a, integral) in kinetic_integral.iter_mut().enumerate() {
            *integral += self.kinetic_now[a] * (end - self.last);
        }
        let per = |x: f64| {
            if duration > 0.0 {
                x / (duration * volume)
            } else {
                f64::NAN
            }
        };
        let kinetic = kinetic_integral.map(per);
        let collisional = self.virial.map(per);
        let tensor = [
            kinetic[0] + collisional[0],
            kinetic[1] + collisional[1],
            kinetic[2] + collisional[2],
        ];
        let density = n / volume;
        let rate = 2.0 * self.collisions as f64 / (n * duration);
        PressureSummary {
            duration,
            collisions: self.collisions,
            collision_rate_per_disk: rate,
            tensor,
            tensor_kinetic: kinetic,
            tensor_collisional: collisional,
            z_virial: 0.5 * (tensor[0] + tensor[1]) / (density * temperature),
            z_virial_stderr: self.z_virial_blocks.standard_error(),
            z_from_collision_rate: theory::z_from_collision_rate(rate, temperature),
            z_from_collision_rate_stderr: self.z_rate_blocks.standard_error(),
            z_difference_stderr: self.z_difference_blocks.standard_error(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collision(r: [f64; 2], dv_factor: f64) -> Collision {
        Collision {
            time: 1.0,
            i: 0,
            j: 1,
            r_ij: r,
            dv_i: [dv_factor * r[0], dv_factor * r[1]],
        }
    }

    #[test]
    fn jumps_of_a_central_impulse_match_the_physics_notes() {
        // docs/physics-notes.md: xy jump y_ij δv_x, diagonal (x δv_x − y δv_y)/2, bulk r·δv/2, heat r δe
        let a: f64 = 0.7;
        let c = collision([a.cos(), a.sin()], 0.8);
        let (r, dv) = (c.r_ij, c.dv_i);
        let de = 0.3;
        let j = collisional_jumps(&c, virial_tensor(&c), de);
        assert!((j[0] - r[1] * dv[0]).abs() < 1e-15);
        assert!((j[0] - r[0] * dv[1]).abs() < 1e-15);
        assert_eq!(j[1], 0.5 * (r[0] * dv[0] - r[1] * dv[1]));
        assert_eq!(j[2], 0.5 * (r[0] * dv[0] + r[1] * dv[1]));
        assert_eq!([j[3], j[4]], [r[0] * de, r[1] * de]);
    }

    #[test]
    fn the_symmetric_xy_term_does_not_depend_on_which_axis_is_called_x() {
        // swapping x and y must give the same xy virial bit for bit
        let c = collision([0.6, 0.8], 1.3);
        let swapped = collision([0.8, 0.6], 1.3);
        assert_eq!(virial_tensor(&c)[2], virial_tensor(&swapped)[2]);
    }

    #[test]
    fn pair_velocities_before_and_after_agree_and_conserve_energy() {
        let c = collision([0.6, 0.8], 0.5);
        let ui = [-0.3, -0.4];
        let uj = [0.2, 0.4];
        let p = PairVelocities::from_before(&c, ui, uj);
        let q = PairVelocities::from_after(&c, p.after[0], p.after[1]);
        for k in 0..2 {
            for a in 0..2 {
                assert!((p.before[k][a] - q.before[k][a]).abs() < 1e-15);
            }
        }
        // the elastic impulse δv_i = −(v_ij·r̂) r̂ conserves the pair's energy: the trace of the
        // kinetic tensor change vanishes to round-off
        let bdot = (ui[0] - uj[0]) * 0.6 + (ui[1] - uj[1]) * 0.8;
        let elastic = collision([0.6, 0.8], -bdot);
        let e = PairVelocities::from_before(&elastic, ui, uj).kinetic_tensor_change();
        assert!((e[0] + e[1]).abs() < 1e-15, "{e:?}");
    }

    #[test]
    fn accumulated_kinetic_moments_integrate_the_piecewise_constant_rate() {
        // two disks; the rate changes at t = 1; the kinetic moment at t = 3 is r0 · 1 + r1 · 2
        let ui = [1.0, 0.5];
        let uj = [-1.0, -0.5];
        let mut h = HelfandAccumulator::new(0.0, [ui, uj], 0.0);
        let r0 = *h.rates();
        let c = collision([-1.0, 0.0], 2.0);
        let v = PairVelocities::from_before(&c, ui, uj);
        h.collision(&c, &v);
        let r1 = [v.after[0], v.after[1]].map(kinetic_rates).iter().fold(
            [0.0; COMPONENTS],
            |mut s, r| {
                for k in 0..COMPONENTS {
                    s[k] += r[k];
                }
                s
            },
        );
        let g = h.kinetic_at(3.0);
        for k in 0..COMPONENTS {
            assert!((h.rates()[k] - r1[k]).abs() < 1e-15);
            assert!(
                (g[k] - (r0[k] + 2.0 * r1[k])).abs() < 1e-14,
                "component {k}"
            );
        }
        // bulk: the jump is r·δv/2
        assert_eq!(h.collisional()[2], 0.5 * (-1.0 * -2.0));
    }

    #[test]
    fn pressure_of_free_flight_is_the_kinetic_tensor() {
        // no collisions: P = Σ v_a v_b / V, Z = P/(n kT) with kT = Σ|v|²/(2N)
        let v = [[1.0, 0.0], [0.0, -1.0], [0.5, 0.5], [-0.5, 0.5]];
        let kt = v
            .iter()
            .map(|w| 0.5 * (w[0] * w[0] + w[1] * w[1]))
            .sum::<f64>()
            / 4.0;
        let p = VirialPressure::new(2.0, v, kt, Some(1.0));
        let s = p.summary(5.0, 10.0, kt);
        assert_eq!(s.collisions, 0);
        assert!((s.tensor[0] - 1.5 / 10.0).abs() < 1e-15);
        assert!((s.tensor[1] - 1.5 / 10.0).abs() < 1e-15);
        assert!((s.tensor[2] - 0.0).abs() < 1e-15);
        assert!((s.z_virial - 1.0).abs() < 1e-14, "{}", s.z_virial);
        assert_eq!(s.tensor_collisional, [0.0; 3]);
    }
}
