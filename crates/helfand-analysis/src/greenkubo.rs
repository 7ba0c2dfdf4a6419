//! Green–Kubo from the same collision stream, as a cross-check of the Helfand slopes.
//!
//! The fluxes are binned on a grid of interval Δt: a Helfand component's flux over bin m is its
//! increment ΔG_m (kinetic part integrated exactly over the free flights, collisional part the sum
//! of the collisional jumps in the bin), divided by Δt; a disk's velocity over bin m is its
//! displacement Δr_m / Δt (exact, from the free flights). A direct linear-lag correlator (all time
//! origins) accumulates S_k = ⟨ΔG_m ΔG_{m−k}⟩ (parts: kinetic–kinetic, collisional–collisional and
//! both cross orders), per time block for the jackknife. The running GK integral is
//!
//! I(τ_n) = prefactor · (S_0 + 2 Σ_{k=1}^{n} S_k) / Δt,   τ_n = (n + ½) Δt,
//!
//! the binned form of prefactor · 2∫_0^τ ⟨J(0) J(t)⟩ dt; for a stationary process it equals the
//! Helfand moment's local slope d⟨ΔG²⟩/dτ at τ_n. GK and Helfand are therefore one physics computed
//! by two independent code paths (this direct correlator against the multiple-tau one), and their
//! agreement checks both. The GK value compared with a Helfand value is the mean of I(τ) over the
//! Helfand coefficient's fit window (the OLS slope of ⟨ΔG²⟩ over a window is an average of its
//! local slope). The bulk flux has its mean removed (S_k − ⟨ΔG⟩²).
//!
//! The velocity autocorrelation C(t) = ⟨v(0)·v(t)⟩ is S_k / (N Δt²) of the displacements (k ≥ 1;
//! the binned value at lag 0 is not ⟨v²⟩, so C(0) = 2 k_BT/m is used to normalise). Its 2D
//! mode-coupling tail (Ernst, Hauge & van Leeuwen; Alder & Wainwright; Isobe, PRE 77, 021201,
//! 2008) is C(t)/C(0) ≈ 1/(8π n (D + η/(n m)) t); the measured amplitude is the mean of
//! t · C(t)/C(0) over [5 t_E, τ_box / 2] (before the box cuts the tail off).

use crate::transport::{ByTransport, Transport};
use serde::{Deserialize, Serialize};

/// Options of the Green–Kubo estimator (`analyse --green-kubo`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GreenKuboOptions {
    /// Bin of the Helfand fluxes, in t_E (default 0.5).
    pub dt_te: f64,
    /// Bin of the velocities, in t_E (default 1).
    pub velocity_dt_te: f64,
    /// Longest lag of the correlations, in t_E (default 200); the cost grows in proportion (and
    /// with N for the velocities).
    pub max_lag_te: f64,
}

impl Default for GreenKuboOptions {
    fn default() -> Self {
        GreenKuboOptions {
            dt_te: 0.5,
            velocity_dt_te: 1.0,
            max_lag_te: 200.0,
        }
    }
}

/// A direct correlator of the products of a vector series at lags 0..K−1 (all origins), the sums
/// kept per time block (doubling like the multiple-tau one) for the jackknife; row k also holds
/// the count, and row 0 the linear sums of the series (for a mean to be removed).
#[derive(Debug, Clone)]
pub(crate) struct Linear {
    width: usize,
    sums: usize,
    lags: usize,
    ring: Vec<f64>,
    head: usize,
    points: u64,
    blocks: Vec<Vec<f64>>,
    block_len: u64,
    max_blocks: usize,
}

impl Linear {
    pub fn new(width: usize, sums: usize, lags: usize, min_blocks: usize) -> Self {
        let lags = lags.max(1);
        Linear {
            width,
            sums,
            lags,
            ring: vec![0.0; lags * width],
            head: 0,
            points: 0,
            blocks: Vec::new(),
            block_len: 64,
            max_blocks: 2 * min_blocks.max(1),
        }
    }

    fn stride(&self) -> usize {
        self.sums + 1
    }

    fn row_len(&self) -> usize {
        self.lags * self.stride() + self.width
    }

    /// Pushes the next value; `acc(now, then, sums)` adds the products of one lag.
    pub fn push(&mut self, value: &[f64], mut acc: impl FnMut(&[f64], &[f64], &mut [f64])) {
        let m = self.points;
        let mut block = (m / self.block_len) as usize;
        if block >= self.max_blocks {
            // merge adjacent pairs, double the block length
            let merged: Vec<Vec<f64>> = self
                .blocks
                .chunks(2)
                .map(|p| {
                    let mut a = p[0].clone();
                    if let Some(b) = p.get(1) {
                        for (x, y) in a.iter_mut().zip(b) {
                            *x += y;
                        }
                    }
                    a
                })
                .collect();
            self.blocks = merged;
            self.block_len *= 2;
            block = (m / self.block_len) as usize;
        }
        let row_len = self.row_len();
        while self.blocks.len() <= block {
            self.blocks.push(vec![0.0; row_len]);
        }
        let (w, k_max, stride) = (self.width, self.lags, self.stride());
        self.ring[self.head * w..(self.head + 1) * w].copy_from_slice(value);
        let sums = &mut self.blocks[block];
        let now = &self.ring[self.head * w..(self.head + 1) * w];
        for k in 0..k_max.min(m as usize + 1) {
            let back = (self.head + k_max - k) % k_max;
            let then = &self.ring[back * w..(back + 1) * w];
            let s = &mut sums[k * stride..(k + 1) * stride];
            acc(now, then, &mut s[..stride - 1]);
            s[stride - 1] += 1.0;
        }
        let lin = &mut sums[k_max * stride..];
        for (l, v) in lin.iter_mut().zip(value) {
            *l += v;
        }
        self.head = (self.head + 1) % k_max;
        self.points = m + 1;
    }

    /// The sums over all blocks but those in `skip`.
    pub fn totals_without(&self, skip: &[usize]) -> Vec<f64> {
        let mut t = vec![0.0; self.row_len()];
        for (b, s) in self.blocks.iter().enumerate() {
            if !skip.contains(&b) {
                for (x, y) in t.iter_mut().zip(s) {
                    *x += y;
                }
            }
        }
        t
    }

    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    pub fn lags(&self) -> usize {
        self.lags
    }

    pub fn stride_len(&self) -> usize {
        self.stride()
    }
}

/// The running GK integral of one coefficient and how it compares with the Helfand value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GreenKuboCoefficient {
    /// τ_n = (n + ½)Δt in t_E.
    #[serde(rename = "lag")]
    pub lag_te: Vec<f64>,
    /// The running integral I(τ) (coefficient units), total.
    pub running: Vec<f64>,
    /// Its kinetic–kinetic part.
    pub running_kinetic: Vec<f64>,
    /// Its collisional–collisional part.
    pub running_collisional: Vec<f64>,
    /// Its cross part (kinetic–collisional, both orders).
    pub running_cross: Vec<f64>,
    /// The normalised autocorrelation of the total flux, ⟨J(0)J(t)⟩/⟨J²⟩ (binned) from lag 0;
    /// for D the VACF C(t)/C(0) from lag Δt_v on (as `vacf_normalised`).
    pub acf_normalised: Vec<f64>,
    /// The Helfand window it is compared over, in t_E (`None`: the Helfand coefficient has no
    /// value, or its window lies beyond the GK lags).
    #[serde(rename = "window")]
    pub window_te: Option<[f64; 2]>,
    /// Mean of I over that window.
    pub value: Option<f64>,
    /// Its jackknife error (within a recording) or error over trajectories.
    pub stderr: Option<f64>,
    /// The Helfand value it is compared with: the coefficient's own, or without a value the
    /// local slope of the rule's last candidate window (`helfand_source` says which).
    pub helfand: Option<f64>,
    /// Which Helfand number `helfand` is: the coefficient's value or the local slope of the last
    /// candidate window.
    #[serde(default)]
    pub helfand_source: String,
    /// The standard error of `helfand`.
    pub helfand_stderr: Option<f64>,
    /// (GK − Helfand) / √(σ_GK² + σ_H²): the two share the data, so this is conservative.
    pub difference_sigmas: Option<f64>,
}

/// The VACF's long-time tail against mode coupling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VacfTail {
    /// The lags averaged, in t_E.
    #[serde(rename = "window")]
    pub window_te: [f64; 2],
    /// Mean of t·C(t)/C(0) over the window (t in reduced units).
    pub amplitude: f64,
    /// Its error (jackknife within a recording, or over trajectories).
    pub amplitude_stderr: Option<f64>,
    /// 1/(8π n (D + η/(n m))) with the measured D and η (Enskog values where they have none).
    pub mode_coupling: f64,
    /// amplitude / mode_coupling: 1 where mode coupling holds.
    pub ratio: f64,
    /// Error of the ratio (from the amplitude's alone).
    pub ratio_stderr: Option<f64>,
    /// Which D and η the mode-coupling value used (measured, a local slope, or Enskog's).
    pub note: String,
}

/// The Green–Kubo results (`Analysis::green_kubo`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GreenKubo {
    /// Bin of the Helfand fluxes, t_E ([`GreenKuboOptions::dt_te`]).
    #[serde(rename = "dt")]
    pub dt_te: f64,
    /// Bin of the velocities, t_E ([`GreenKuboOptions::velocity_dt_te`]).
    #[serde(rename = "velocity_dt")]
    pub velocity_dt_te: f64,
    /// The running integral and comparison of each coefficient (in the JSON, one field per
    /// coefficient key).
    #[serde(flatten)]
    pub coefficients: ByTransport<GreenKuboCoefficient>,
    /// C(t)/C(0) of the velocities at lags kΔt_v (k ≥ 1), t in t_E.
    pub vacf_lag: Vec<f64>,
    /// C(t)/C(0) at those lags.
    pub vacf_normalised: Vec<f64>,
    /// The tail t·C(t)/C(0) against mode coupling over [5 t_E, min(τ_box/2, last lag)]; `None`
    /// when that window ends before 10 t_E.
    pub vacf_tail: Option<VacfTail>,
}

impl GreenKubo {
    /// The GK entry of `t`.
    pub fn get(&self, t: Transport) -> Option<&GreenKuboCoefficient> {
        self.coefficients.get(t)
    }
}

/// Jackknife (`independent` false) or over-trajectories (`independent` true) standard error of
/// the replicate values.
pub(crate) fn spread(values: &[f64], independent: bool) -> Option<f64> {
    let n = values.len();
    if n < 2 || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let nf = n as f64;
    let mean = values.iter().sum::<f64>() / nf;
    let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    Some(if independent {
        (ss / (nf * (nf - 1.0))).sqrt()
    } else {
        ((nf - 1.0) / nf * ss).sqrt()
    })
}

/// What the GK report needs besides the correlators.
pub(crate) struct Context {
    pub volume: f64,
    pub temperature: f64,
    pub t_e: f64,
    pub n: usize,
    pub box_relaxation_te: f64,
}

/// Per-lag flux products of one coefficient from a set of sums: the parts P_kin, P_col,
/// P_cross (= S_kc + S_ck) at lags 0..K−1, averaged over its components.
fn flux_parts(
    lin: &Linear,
    tot: &[f64],
    components: &[usize],
    subtract_mean: bool,
) -> Vec<[f64; 3]> {
    use crate::layout::COMPONENTS;
    let stride = lin.stride_len();
    let k_max = lin.lags();
    let n0 = tot[stride - 1];
    let lin_sums = &tot[k_max * stride..];
    let w = 1.0 / components.len() as f64;
    (0..k_max)
        .map(|k| {
            let row = &tot[k * stride..(k + 1) * stride];
            let n = row[stride - 1];
            let mut out = [0.0; 3];
            if n <= 0.0 || n0 <= 0.0 {
                return [f64::NAN; 3];
            }
            for &c in components {
                let (mut kk, mut cc, mut kc, mut ck) = (
                    row[4 * c] / n,
                    row[4 * c + 1] / n,
                    row[4 * c + 2] / n,
                    row[4 * c + 3] / n,
                );
                if subtract_mean {
                    let (mk, mc) = (lin_sums[c] / n0, lin_sums[COMPONENTS + c] / n0);
                    kk -= mk * mk;
                    cc -= mc * mc;
                    kc -= mk * mc;
                    ck -= mc * mk;
                }
                out[0] += w * kk;
                out[1] += w * cc;
                out[2] += w * (kc + ck);
            }
            out
        })
        .collect()
}

/// The running integral (total, kinetic, collisional, cross) from per-lag parts.
fn running(parts: &[[f64; 3]], prefactor_over_dt: f64) -> Vec<[f64; 4]> {
    let mut acc = [0.0; 3];
    parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let weight = if k == 0 { 1.0 } else { 2.0 };
            for i in 0..3 {
                acc[i] += weight * p[i];
            }
            let r = acc.map(|x| x * prefactor_over_dt);
            [r[0] + r[1] + r[2], r[0], r[1], r[2]]
        })
        .collect()
}

/// The running integral of a flux whose mean was estimated from the same `bins` bins and
/// subtracted: that mean's variance, ≈ S_∞ / bins (S_∞ = S_0 + 2 Σ S_k of the true flux),
/// lowers every product by the same amount, so I(τ_n) comes out short by (2n + 1)/bins · I_∞,
/// i.e. by 2τ_n/T. Divided by 1 − (2n + 1)/bins it is unbiased where I has levelled off (I_∞ ≈
/// I(τ_n)) — the same correction, to leading order, as the Helfand moment's
/// ([`mean_subtraction_factor`](crate::multitau::mean_subtraction_factor)), so that GK and
/// Helfand stay one estimator.
fn mean_subtraction_corrected(integral: Vec<[f64; 4]>, bins: f64) -> Vec<[f64; 4]> {
    integral
        .into_iter()
        .enumerate()
        .map(|(n, r)| {
            let kept = 1.0 - (2 * n + 1) as f64 / bins;
            if kept > 0.0 {
                r.map(|x| x / kept)
            } else {
                [f64::NAN; 4]
            }
        })
        .collect()
}

/// Mean of `values` over the lags inside `window` (t_E); `None` when no lag is inside.
pub(crate) fn window_mean(lags_te: &[f64], values: &[f64], window: [f64; 2]) -> Option<f64> {
    let inside: Vec<f64> = lags_te
        .iter()
        .zip(values)
        .filter(|(l, _)| **l >= window[0] * (1.0 - 1e-9) && **l <= window[1] * (1.0 + 1e-9))
        .map(|(_, v)| *v)
        .collect();
    (!inside.is_empty()).then(|| inside.iter().sum::<f64>() / inside.len() as f64)
}

/// The window of the VACF tail: [5 t_E, τ_box/2], within the lags.
fn tail_window(box_relaxation_te: f64, last_lag_te: f64) -> Option<[f64; 2]> {
    let hi = (0.5 * box_relaxation_te).min(last_lag_te);
    (hi > 2.0 * 5.0).then_some([5.0, hi])
}

/// 1/(8π n (D + η/(n m))) (m = 1).
pub(crate) fn mode_coupling_amplitude(n_density: f64, d: f64, eta: f64) -> f64 {
    1.0 / (8.0 * std::f64::consts::PI * n_density * (d + eta / n_density))
}

/// The D and η that mode coupling takes: the measured ones, or Enskog's, and a note.
pub(crate) fn tail_inputs(
    coefficients: &ByTransport<crate::report::Coefficient>,
) -> (f64, f64, String) {
    let d = &coefficients[Transport::Diffusion];
    let e = &coefficients[Transport::ShearViscosity];
    let last = |c: &crate::report::Coefficient| {
        c.convergence
            .windows
            .last()
            .map(|w| w.value)
            .filter(|v| v.is_finite())
    };
    let (dv, dn) = match (d.measured(), last(d)) {
        (Some(v), _) => (v, "measured D"),
        (None, Some(v)) => (v, "D's local slope at the largest lag (no plateau)"),
        _ => (d.enskog, "Enskog D (no measured value)"),
    };
    let (ev, en) = match (e.measured(), last(e)) {
        (Some(v), _) => (v, "measured eta"),
        (None, Some(v)) => (v, "eta's local slope at the largest lag (no plateau)"),
        _ => (e.enskog, "Enskog eta (no measured value)"),
    };
    (dv, ev, format!("mode coupling with the {dn} and the {en}"))
}

/// Everything one recording's GK correlators give, with jackknife errors.
pub(crate) fn build(
    g: &crate::replay::GkGrids,
    ctx: &Context,
    coefficients: &ByTransport<crate::report::Coefficient>,
) -> GreenKubo {
    let dt_te = g.dt / ctx.t_e;
    let groups: Vec<Vec<usize>> = (0..g.flux.block_count()).map(|b| vec![b]).collect();
    let mut out = ByTransport::new();
    for t in Transport::ALL
        .into_iter()
        .filter(|t| t.from_helfand_moments())
    {
        let crate::transport::Source::Helfand {
            components,
            subtract_mean,
        } = t.descriptor().source
        else {
            continue;
        };
        let pre = t.prefactor(ctx.volume, ctx.temperature) / g.dt;
        let curve = |tot: &[f64]| {
            let integral = running(&flux_parts(&g.flux, tot, components, subtract_mean), pre);
            if subtract_mean {
                mean_subtraction_corrected(integral, tot[g.flux.stride_len() - 1])
            } else {
                integral
            }
        };
        let full = curve(&g.flux.totals_without(&[]));
        let lag_te: Vec<f64> = (0..full.len()).map(|k| (k as f64 + 0.5) * dt_te).collect();
        let parts0 = flux_parts(
            &g.flux,
            &g.flux.totals_without(&[]),
            components,
            subtract_mean,
        );
        let c0 = parts0[0][0] + parts0[0][1] + parts0[0][2];
        let acf: Vec<f64> = parts0.iter().map(|p| (p[0] + p[1] + p[2]) / c0).collect();
        let reps: Vec<Vec<f64>> = groups
            .iter()
            .map(|gr| {
                curve(&g.flux.totals_without(gr))
                    .iter()
                    .map(|r| r[0])
                    .collect()
            })
            .collect();
        out.insert(
            t,
            compare(lag_te, full, acf, &reps, false, &coefficients[t]),
        );
    }
    // D from the velocities
    let vdt_te = g.velocity_dt / ctx.t_e;
    let vel = &g.velocity;
    let per_lag = |tot: &[f64]| -> Vec<[f64; 3]> {
        let stride = vel.stride_len();
        (0..vel.lags())
            .map(|k| {
                let n = tot[k * stride + 1];
                if n <= 0.0 {
                    [f64::NAN; 3]
                } else {
                    [tot[k * stride] / (n * ctx.n as f64), 0.0, 0.0]
                }
            })
            .collect()
    };
    let pre_d = Transport::Diffusion.prefactor(ctx.volume, ctx.temperature) / g.velocity_dt;
    let vgroups: Vec<Vec<usize>> = (0..vel.block_count()).map(|b| vec![b]).collect();
    let vfull_parts = per_lag(&vel.totals_without(&[]));
    let vfull = running(&vfull_parts, pre_d);
    let vlag: Vec<f64> = (0..vfull.len())
        .map(|k| (k as f64 + 0.5) * vdt_te)
        .collect();
    let c0 = 2.0 * ctx.temperature; // ⟨v·v⟩ in 2D, m = 1
    let dt2 = g.velocity_dt * g.velocity_dt;
    let vacf_lag: Vec<f64> = (1..vfull_parts.len()).map(|k| k as f64 * vdt_te).collect();
    let vacf =
        |parts: &[[f64; 3]]| -> Vec<f64> { parts[1..].iter().map(|p| p[0] / dt2 / c0).collect() };
    let vacf_full = vacf(&vfull_parts);
    let vreps_parts: Vec<Vec<[f64; 3]>> = vgroups
        .iter()
        .map(|gr| per_lag(&vel.totals_without(gr)))
        .collect();
    let vreps: Vec<Vec<f64>> = vreps_parts
        .iter()
        .map(|p| running(p, pre_d).iter().map(|r| r[0]).collect())
        .collect();
    out.insert(
        Transport::Diffusion,
        compare(
            vlag,
            vfull,
            vacf_full.clone(),
            &vreps,
            false,
            &coefficients[Transport::Diffusion],
        ),
    );
    let tail = tail_window(
        ctx.box_relaxation_te,
        vacf_lag.last().copied().unwrap_or(0.0),
    )
    .map(|w| {
        let amp = |c: &[f64]| -> f64 {
            let tc: Vec<f64> = vacf_lag
                .iter()
                .zip(c)
                .map(|(l, v)| l * ctx.t_e * v)
                .collect();
            window_mean(&vacf_lag, &tc, w).unwrap_or(f64::NAN)
        };
        let a = amp(&vacf_full);
        let reps: Vec<f64> = vreps_parts.iter().map(|p| amp(&vacf(p))).collect();
        let (d, eta, note) = tail_inputs(coefficients);
        let density = ctx.n as f64 / ctx.volume;
        tail_from(
            w,
            a,
            spread(&reps, false),
            mode_coupling_amplitude(density, d, eta),
            note,
        )
    });
    GreenKubo {
        dt_te,
        velocity_dt_te: vdt_te,
        coefficients: out,
        vacf_lag,
        vacf_normalised: vacf_full,
        vacf_tail: tail,
    }
}

pub(crate) fn tail_from(
    w: [f64; 2],
    amplitude: f64,
    amplitude_stderr: Option<f64>,
    mode_coupling: f64,
    note: String,
) -> VacfTail {
    VacfTail {
        window_te: w,
        amplitude,
        amplitude_stderr,
        mode_coupling,
        ratio: amplitude / mode_coupling,
        ratio_stderr: amplitude_stderr.map(|s| s / mode_coupling),
        note,
    }
}

/// The GK entry of a coefficient: its running curves, and the comparison with the Helfand value
/// over the Helfand window, with the error from `reps` (per-replicate running totals).
pub(crate) fn compare(
    lag_te: Vec<f64>,
    full: Vec<[f64; 4]>,
    acf: Vec<f64>,
    reps: &[Vec<f64>],
    independent: bool,
    helfand: &crate::report::Coefficient,
) -> GreenKuboCoefficient {
    let total: Vec<f64> = full.iter().map(|r| r[0]).collect();
    let last = lag_te.last().copied().unwrap_or(0.0);
    // the Helfand side: its value over its window, or without one the local slope of its last
    // candidate window (the largest lag the rule reached)
    let (window, h, hs, source) = match helfand.measured() {
        Some(v) => (
            Some(helfand.fit_window_te),
            Some(v),
            helfand.stderr,
            helfand.status.name().to_string(),
        ),
        None => match helfand.convergence.windows.last() {
            Some(w) if w.value.is_finite() => (
                Some(w.window_te),
                Some(w.value),
                w.stderr,
                format!(
                    "{}: local slope of the last candidate window",
                    helfand.status.name()
                ),
            ),
            _ => (None, None, None, helfand.status.name().to_string()),
        },
    };
    let window = window.filter(|w| w[1] <= last + 1e-9);
    let value = window.and_then(|w| window_mean(&lag_te, &total, w));
    let stderr = window.and_then(|w| {
        let v: Vec<f64> = reps
            .iter()
            .map(|r| window_mean(&lag_te, r, w).unwrap_or(f64::NAN))
            .collect();
        spread(&v, independent)
    });
    let difference_sigmas = match (value, stderr, h, hs) {
        (Some(v), Some(s), Some(h), Some(hs)) => Some((v - h) / (s * s + hs * hs).sqrt()),
        _ => None,
    };
    let (h, hs) = if window.is_some() {
        (h, hs)
    } else {
        (None, None)
    };
    GreenKuboCoefficient {
        lag_te,
        running: total,
        running_kinetic: full.iter().map(|r| r[1]).collect(),
        running_collisional: full.iter().map(|r| r[2]).collect(),
        running_cross: full.iter().map(|r| r[3]).collect(),
        acf_normalised: acf,
        window_te: window,
        value,
        stderr,
        helfand: h,
        helfand_stderr: hs,
        helfand_source: source,
        difference_sigmas,
    }
}

/// GK over trajectories: curves averaged lag by lag (common lags), values and the tail's
/// amplitude recomputed per trajectory over the combined Helfand windows, standard errors over
/// trajectories.
pub(crate) fn combine(
    inputs: &[&GreenKubo],
    coefficients: &ByTransport<crate::report::Coefficient>,
    n: usize,
    volume: f64,
    box_relaxation_te: f64,
    t_e: f64,
) -> GreenKubo {
    let first = inputs[0];
    let avg = |f: &dyn Fn(&GreenKubo) -> &Vec<f64>| -> Vec<f64> {
        let len = inputs.iter().map(|g| f(g).len()).min().unwrap_or(0);
        (0..len)
            .map(|i| inputs.iter().map(|g| f(g)[i]).sum::<f64>() / inputs.len() as f64)
            .collect()
    };
    let mut out = ByTransport::new();
    for (t, _) in first.coefficients.iter() {
        let Some(gs) = inputs.iter().map(|g| g.get(t)).collect::<Option<Vec<_>>>() else {
            continue;
        };
        let len = gs.iter().map(|g| g.lag_te.len()).min().unwrap_or(0);
        // each curve over the lags every trajectory has (the ACF of D starts at lag 1)
        let mean = |f: fn(&GreenKuboCoefficient) -> &Vec<f64>| -> Vec<f64> {
            let len = gs.iter().map(|g| f(g).len()).min().unwrap_or(0);
            (0..len)
                .map(|i| gs.iter().map(|g| f(g)[i]).sum::<f64>() / gs.len() as f64)
                .collect()
        };
        let full: Vec<[f64; 4]> = {
            let (a, b, c, d) = (
                mean(|g| &g.running),
                mean(|g| &g.running_kinetic),
                mean(|g| &g.running_collisional),
                mean(|g| &g.running_cross),
            );
            (0..len).map(|i| [a[i], b[i], c[i], d[i]]).collect()
        };
        let reps: Vec<Vec<f64>> = gs.iter().map(|g| g.running[..len].to_vec()).collect();
        out.insert(
            t,
            compare(
                gs[0].lag_te[..len].to_vec(),
                full,
                mean(|g| &g.acf_normalised),
                &reps,
                true,
                &coefficients[t],
            ),
        );
    }
    let vacf = avg(&|g: &GreenKubo| &g.vacf_normalised);
    let vacf_lag = first.vacf_lag[..vacf.len()].to_vec();
    let tail = tail_window(box_relaxation_te, vacf_lag.last().copied().unwrap_or(0.0)).map(|w| {
        let amp = |c: &[f64]| -> f64 {
            let tc: Vec<f64> = vacf_lag.iter().zip(c).map(|(l, v)| l * t_e * v).collect();
            window_mean(&vacf_lag, &tc, w).unwrap_or(f64::NAN)
        };
        let per: Vec<f64> = inputs.iter().map(|g| amp(&g.vacf_normalised)).collect();
        let (d, eta, note) = tail_inputs(coefficients);
        tail_from(
            w,
            amp(&vacf),
            spread(&per, true),
            mode_coupling_amplitude(n as f64 / volume, d, eta),
            note,
        )
    });
    GreenKubo {
        dt_te: first.dt_te,
        velocity_dt_te: first.velocity_dt_te,
        coefficients: out,
        vacf_lag,
        vacf_normalised: vacf,
        vacf_tail: tail,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The correction of a mean-subtracted running integral: for seeded white noise of unit
    /// variance and mean 0.5 (I = 1 at every lag), the products over all origins minus the squared
    /// mean of the same bins, summed into I(τ_n) and corrected, average 1 within 4 standard
    /// errors over 2000 series at every n up to a fifth of the run; uncorrected, the last lags
    /// fall short by many (−2τ/T).
    #[test]
    fn the_mean_subtracted_integral_is_corrected_to_its_true_value() {
        let seed0 = 515;
        let (series_count, bins, lags) = (2000, 200usize, 40usize);
        let (mut sum, mut sum2, mut raw) = (vec![0.0; lags], vec![0.0; lags], vec![0.0; lags]);
        for r in 0..series_count {
            let mut rng = crate::chance::Rng::new(seed0 + r);
            let x: Vec<f64> = (0..bins).map(|_| 0.5 + rng.gauss()).collect();
            let mean = x.iter().sum::<f64>() / bins as f64;
            let mut acc = 0.0;
            let integral: Vec<[f64; 4]> = (0..lags)
                .map(|k| {
                    let s = (k..bins).map(|m| x[m] * x[m - k]).sum::<f64>() / (bins - k) as f64;
                    acc += if k == 0 { 1.0 } else { 2.0 } * (s - mean * mean);
                    [acc, acc, 0.0, 0.0]
                })
                .collect();
            for (k, v) in mean_subtraction_corrected(integral.clone(), bins as f64)
                .iter()
                .enumerate()
            {
                sum[k] += v[0];
                sum2[k] += v[0] * v[0];
                raw[k] += integral[k][0];
            }
        }
        let n = series_count as f64;
        let mut worst_raw: f64 = 0.0;
        for k in 0..lags {
            let m = sum[k] / n;
            let se = ((sum2[k] / n - m * m) / (n - 1.0)).sqrt();
            assert!(
                (m - 1.0).abs() < 4.0 * se,
                "seeds {seed0}..: lag {k}: {m:.4} ± {se:.4}"
            );
            worst_raw = worst_raw.max((1.0 - raw[k] / n) / se);
        }
        assert!(worst_raw > 10.0, "uncorrected bias only {worst_raw:.1} se");
    }

    /// The direct correlator's sums against brute force, with block merging.
    #[test]
    fn linear_correlator_matches_brute_force() {
        let series: Vec<f64> = (0..1000).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        let mut c = Linear::new(1, 1, 7, 4);
        for &x in &series {
            c.push(&[x], |a, b, s| s[0] += a[0] * b[0]);
        }
        assert!(c.block_count() <= 8);
        let t = c.totals_without(&[]);
        for k in 0..7 {
            let brute: f64 = (k..series.len()).map(|i| series[i] * series[i - k]).sum();
            assert!((t[k * 2] - brute).abs() < 1e-9, "lag {k}");
            assert_eq!(t[k * 2 + 1], (series.len() - k) as f64);
        }
        let lin: f64 = series.iter().sum();
        assert!((t[14] - lin).abs() < 1e-9);
    }
}
