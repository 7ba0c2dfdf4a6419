//! Ordering beyond ψ₆, for one configuration (positions folded into the periodic box, σ = 1):
//!
//! - [`fit_decay`]: the decay of a correlation's envelope fitted to a power law A r^(−η) and an
//!   exponential A e^(−r/ξ), the better one named. Applied to g₆(r) ([`orientational_decay`]:
//!   hexatic η₆ ≤ 1/4, liquid ξ₆) and to the peaks of g(r) − 1 ([`positional_decay`]: solid
//!   power law with η ≤ 1/3, hexatic and liquid exponential).
//! - [`structure_factor`]: S(k) = |Σ_j exp(i k·r_j)|²/N on the box's reciprocal lattice
//!   k = 2π (n_x/L_x, n_y/L_y), averaged over directions in |k| bins.
//! - [`sub_box_densities`]: the distribution of the packing fraction counted in the m × m
//!   sub-boxes of the box for several m (bimodal at coexistence, Gaussian in one phase).
//! - [`voronoi_areas`]: each disk's Voronoi cell area, so its local packing fraction
//!   (π/4)/area; the areas tile the box exactly.

use crate::structure::{delaunay_neighbours, PairCorrelation, StructureError};
use serde::Serialize;
use std::f64::consts::PI;

/// Which model describes a decay better.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DecayModel {
    /// y = A r^(−η): quasi-long-range order.
    PowerLaw,
    /// y = A exp(−r/ξ): short-range order.
    Exponential,
}

/// One least-squares fit of ln y: ln A − η ln r (power law) or ln A − r/ξ (exponential).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DecayFit {
    /// The fitted A.
    pub amplitude: f64,
    /// η for the power law, ξ (σ) for the exponential.
    pub parameter: f64,
    /// Its standard error from the regression's residual scatter (the envelope points are
    /// correlated, so this is a lower bound of the true error).
    pub parameter_stderr: f64,
    /// Residual sum of squares of ln y.
    pub rss: f64,
}

/// Both fits of one envelope and the better one (smaller residual of ln y, both having two
/// parameters).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecayFits {
    /// The power-law fit.
    pub power_law: DecayFit,
    /// The exponential fit.
    pub exponential: DecayFit,
    /// The fit with the smaller residual of ln y.
    pub better: DecayModel,
    /// The envelope fitted: r (σ) of each point.
    pub r: Vec<f64>,
    /// The envelope's value at each r (> 0).
    pub y: Vec<f64>,
}

/// Straight-line fit y = a + b x: (a, b, se_b, rss). `None` with fewer than 3 points or a
/// degenerate x.
fn line(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64, f64)> {
    let n = x.len();
    if n < 3 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let rss: f64 = x.iter().zip(y).map(|(u, v)| (v - a - b * u).powi(2)).sum();
    let se_b = (rss / (n as f64 - 2.0) / sxx).sqrt();
    Some((a, b, se_b, rss))
}

/// Fits the points (r, y) with y > 0 (others are dropped) to a power law and an exponential
/// (module docs). `None` with fewer than 3 positive points.
pub fn fit_decay(r: &[f64], y: &[f64]) -> Option<DecayFits> {
    let (r, y): (Vec<f64>, Vec<f64>) = r
        .iter()
        .zip(y)
        .filter(|(r, y)| **y > 0.0 && **r > 0.0 && y.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip();
    let ln_y: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let ln_r: Vec<f64> = r.iter().map(|v| v.ln()).collect();
    let (pa, pb, pse, prss) = line(&ln_r, &ln_y)?;
    let (ea, eb, ese, erss) = line(&r, &ln_y)?;
    let power_law = DecayFit {
        amplitude: pa.exp(),
        parameter: -pb,
        parameter_stderr: pse,
        rss: prss,
    };
    // ξ = −1/b, se_ξ = se_b / b²
    let exponential = DecayFit {
        amplitude: ea.exp(),
        parameter: -1.0 / eb,
        parameter_stderr: ese / (eb * eb),
        rss: erss,
    };
    Some(DecayFits {
        better: if prss <= erss {
            DecayModel::PowerLaw
        } else {
            DecayModel::Exponential
        },
        power_law,
        exponential,
        r,
        y,
    })
}

/// The upper envelope of a binned function: in consecutive windows of `window` σ from `r_min`
/// to `r_max`, the bin with the largest value (its r and value). One point per neighbour shell
/// when `window` is the lattice spacing, so the oscillation of the shells is not fitted.
pub fn envelope(r: &[f64], y: &[f64], r_min: f64, r_max: f64, window: f64) -> (Vec<f64>, Vec<f64>) {
    let mut out = (Vec::new(), Vec::new());
    if window.is_nan() || window <= 0.0 {
        return out;
    }
    let mut lo = r_min;
    while lo + window <= r_max + 1e-12 {
        let best = r
            .iter()
            .zip(y)
            .filter(|(r, _)| **r >= lo && **r < lo + window)
            .max_by(|a, b| a.1.total_cmp(b.1));
        if let Some((&rb, &yb)) = best {
            out.0.push(rb);
            out.1.push(yb);
        }
        lo += window;
    }
    out
}

/// Spacing of the triangular lattice at the configuration's density: a = √(2/(√3 ρ)).
pub fn lattice_spacing(n: usize, box_size: [f64; 2]) -> f64 {
    let rho = n as f64 / (box_size[0] * box_size[1]);
    (2.0 / (3f64.sqrt() * rho)).sqrt()
}

/// Fit range of the envelopes: from 2 lattice spacings (past the first shells, where neither
/// asymptotic form holds) to 0.9 of the largest r of the correlation (half the shorter box
/// side: the last bins are cut by the box).
fn fit_range(pc: &PairCorrelation, spacing: f64) -> (f64, f64) {
    let r_end = pc.r.last().copied().unwrap_or(0.0) + 0.5 * pc.bin_width;
    (2.0 * spacing, 0.9 * r_end)
}

/// How far above its noise an envelope point must be to be fitted: a bin's mean over `p`
/// pairs of a quantity of order one scatters by ~1/√p, and the largest of a window's bins is
/// biased up by that scatter, so once the correlation has decayed into the noise the envelope
/// flattens at the noise level and would fake a slow (power-law) decay. The envelope is cut at
/// its first point below `NOISE_MULTIPLE / √p`.
pub const NOISE_MULTIPLE: f64 = 5.0;

/// The envelope of `values` (one point per lattice spacing in the fit range), cut where it
/// first falls below its noise (see [`NOISE_MULTIPLE`]).
fn envelope_above_noise(
    pc: &PairCorrelation,
    values: &[f64],
    spacing: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = fit_range(pc, spacing);
    let (r, y) = envelope(&pc.r, values, lo, hi, spacing);
    let mut out = (Vec::new(), Vec::new());
    for (rk, yk) in r.into_iter().zip(y) {
        let k = ((rk / pc.bin_width) as usize).min(pc.pairs.len().saturating_sub(1));
        let pairs = pc.pairs.get(k).copied().unwrap_or(0).max(1) as f64;
        if yk < NOISE_MULTIPLE / pairs.sqrt() {
            break;
        }
        out.0.push(rk);
        out.1.push(yk);
    }
    out
}

/// g₆(r)'s envelope (one point per lattice spacing, cut at the noise) fitted to a power law
/// (η₆) and an exponential (ξ₆). `spacing` is [`lattice_spacing`].
pub fn orientational_decay(pc: &PairCorrelation, spacing: f64) -> Option<DecayFits> {
    let (r, y) = envelope_above_noise(pc, &pc.g6, spacing);
    fit_decay(&r, &y)
}

/// The peaks of g(r) − 1 (one per lattice spacing, cut at the noise) fitted to a power law and
/// an exponential: positional order.
pub fn positional_decay(pc: &PairCorrelation, spacing: f64) -> Option<DecayFits> {
    let h: Vec<f64> = pc.g.iter().map(|g| g - 1.0).collect();
    let (r, y) = envelope_above_noise(pc, &h, spacing);
    fit_decay(&r, &y)
}

/// S(k) averaged over directions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructureFactor {
    /// Width of the |k| bins, σ⁻¹.
    pub bin_width: f64,
    /// Bin centres in σ⁻¹.
    pub k: Vec<f64>,
    /// S(k) = |Σ_j exp(i k·r_j)|²/N, mean over the bin's wave vectors.
    pub s: Vec<f64>,
    /// Wave vectors averaged in each bin (0: the bin holds none and s is 0).
    pub modes: Vec<u64>,
    /// The highest bin: (k, S) of the first peak.
    pub peak: Option<(f64, f64)>,
    /// Largest S of a single wave vector and that vector: a crystal's Bragg peak grows as N.
    pub max_single: (f64, [f64; 2]),
}

/// S(k) of a configuration for 0 < |k| ≤ `k_max` (module docs), in bins of `bin_width`. The
/// half plane of wave vectors suffices (S(−k) = S(k)). Cost O(N · K) with K ≈ π k_max² L_x L_y
/// / (8π²) wave vectors: ~1.5 · 10⁹ complex products at N = 16 384, k_max = 10.
pub fn structure_factor(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
    k_max: f64,
    bin_width: f64,
) -> Result<StructureFactor, StructureError> {
    if !(k_max > 0.0 && k_max.is_finite() && bin_width > 0.0 && bin_width < k_max) {
        return Err(StructureError::Configuration(format!(
            "S(k) needs 0 < bin width < k_max (got bin width {}, k_max {})",
            helfand_engine::text::shortest(bin_width),
            helfand_engine::text::shortest(k_max)
        )));
    }
    let n = positions.len();
    if n == 0 {
        return Err(StructureError::Configuration("no disks".into()));
    }
    let [lx, ly] = box_size;
    let (dkx, dky) = (2.0 * PI / lx, 2.0 * PI / ly);
    let nx_max = (k_max / dkx).floor() as i64;
    let ny_max = (k_max / dky).floor() as i64;
    let bins = (k_max / bin_width).ceil() as usize;
    let mut sum = vec![0.0; bins];
    let mut modes = vec![0u64; bins];
    let mut max_single = (0.0, [0.0; 2]);
    // per disk: e^{i θx} and e^{i θy} with θ = 2π x / L
    let step_x: Vec<(f64, f64)> = positions
        .iter()
        .map(|p| (2.0 * PI * p[0] / lx).sin_cos())
        .map(|(s, c)| (c, s))
        .collect();
    let step_y: Vec<(f64, f64)> = positions
        .iter()
        .map(|p| (2.0 * PI * p[1] / ly).sin_cos())
        .map(|(s, c)| (c, s))
        .collect();
    // ax = e^{i nx θx}, updated by one multiplication per nx
    let mut ax: Vec<(f64, f64)> = vec![(1.0, 0.0); n];
    let mut z: Vec<(f64, f64)> = vec![(0.0, 0.0); n];
    for nx in 0..=nx_max {
        // start each row at ny = −ny_max (exactly, by sin_cos) and step up
        for (j, p) in positions.iter().enumerate() {
            let (s, c) = (-(ny_max as f64) * 2.0 * PI * p[1] / ly).sin_cos();
            let (ar, ai) = ax[j];
            z[j] = (ar * c - ai * s, ar * s + ai * c);
        }
        for ny in -ny_max..=ny_max {
            let k = [nx as f64 * dkx, ny as f64 * dky];
            let kk = k[0].hypot(k[1]);
            // half plane: nx > 0, or nx = 0 and ny > 0
            let counted = (nx > 0 || ny > 0) && kk <= k_max;
            if counted {
                let (mut re, mut im) = (0.0, 0.0);
                for w in &z {
                    re += w.0;
                    im += w.1;
                }
                let s = (re * re + im * im) / n as f64;
                let b = ((kk / bin_width) as usize).min(bins - 1);
                sum[b] += s;
                modes[b] += 1;
                if s > max_single.0 {
                    max_single = (s, k);
                }
            }
            for (w, e) in z.iter_mut().zip(&step_y) {
                *w = (w.0 * e.0 - w.1 * e.1, w.0 * e.1 + w.1 * e.0);
            }
        }
        for (a, e) in ax.iter_mut().zip(&step_x) {
            *a = (a.0 * e.0 - a.1 * e.1, a.0 * e.1 + a.1 * e.0);
        }
    }
    let k: Vec<f64> = (0..bins).map(|b| (b as f64 + 0.5) * bin_width).collect();
    let s: Vec<f64> = sum
        .iter()
        .zip(&modes)
        .map(|(s, &m)| if m > 0 { s / m as f64 } else { 0.0 })
        .collect();
    // the first peak: the highest bin past the small-k region (k > 2, beyond any long-wave
    // fluctuation of a two-phase state)
    let peak = k
        .iter()
        .zip(&s)
        .filter(|(k, _)| **k > 2.0)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, s)| (*k, *s));
    Ok(StructureFactor {
        bin_width,
        k,
        s,
        modes,
        peak,
        max_single,
    })
}

/// The packing fractions counted in the m × m sub-boxes for one m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubBoxDensities {
    /// m: the box is cut into m × m sub-boxes.
    pub divisions: usize,
    /// Sub-box sides [L_x/m, L_y/m] in σ.
    pub side: [f64; 2],
    /// Mean packing fraction of the sub-boxes.
    pub mean: f64,
    /// Their standard deviation (over the m² sub-boxes, with m² − 1 in the denominator; 0 for
    /// one sub-box).
    pub std: f64,
    /// Counts in `bins` equal bins of ν over [0, `max_packing`].
    pub histogram: Vec<u64>,
    /// Width of the histogram's bins in ν.
    pub bin_width: f64,
    /// Packing fraction of each sub-box, row-major (y then x).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// The highest packing fraction a histogram of local densities covers (close packing
/// π/(2√3)).
pub const MAX_PACKING: f64 = 0.906_899_682_117_108_9;

/// Local packing fractions ν = (π/4) · count / sub-box area in m × m sub-boxes for every m of
/// `divisions` (each ≥ 1), a disk counted in the sub-box holding its centre.
pub fn sub_box_densities(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
    divisions: &[usize],
    bins: usize,
) -> Result<Vec<SubBoxDensities>, StructureError> {
    if bins == 0 || divisions.contains(&0) {
        return Err(StructureError::Configuration(
            "sub-box densities need at least one bin and one division".into(),
        ));
    }
    let [lx, ly] = box_size;
    divisions
        .iter()
        .map(|&m| {
            let mut counts = vec![0u64; m * m];
            for p in positions {
                let cx = ((p[0] / lx * m as f64).floor() as isize).clamp(0, m as isize - 1);
                let cy = ((p[1] / ly * m as f64).floor() as isize).clamp(0, m as isize - 1);
                counts[cy as usize * m + cx as usize] += 1;
            }
            let area = lx * ly / (m * m) as f64;
            let values: Vec<f64> = counts.iter().map(|&c| c as f64 * PI / 4.0 / area).collect();
            let k = values.len() as f64;
            let mean = values.iter().sum::<f64>() / k;
            let std = if values.len() > 1 {
                (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt()
            } else {
                0.0
            };
            let bin_width = MAX_PACKING / bins as f64;
            let mut histogram = vec![0u64; bins];
            for v in &values {
                histogram[((v / bin_width) as usize).min(bins - 1)] += 1;
            }
            Ok(SubBoxDensities {
                divisions: m,
                side: [lx / m as f64, ly / m as f64],
                mean,
                std,
                histogram,
                bin_width,
                values,
            })
        })
        .collect()
}

/// Each disk's Voronoi cell area: the cell's vertices are the circumcentres of the disk and
/// two angularly consecutive Voronoi neighbours (the Delaunay triangles around it), its area
/// the shoelace sum over them. Degenerate (zero-length) Voronoi edges are already dropped by
/// [`delaunay_neighbours`], which leaves the polygon unchanged.
pub fn voronoi_areas(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
) -> Result<Vec<f64>, StructureError> {
    let neighbours = delaunay_neighbours(positions, box_size)?;
    Ok(neighbours
        .iter()
        .map(|bonds| {
            let mut b: Vec<[f64; 2]> = bonds.iter().map(|b| [b.vector.x, b.vector.y]).collect();
            b.sort_by(|p, q| p[1].atan2(p[0]).total_cmp(&q[1].atan2(q[0])));
            let vertices: Vec<[f64; 2]> = (0..b.len())
                .map(|k| circumcentre(b[k], b[(k + 1) % b.len()]))
                .collect();
            let mut twice = 0.0;
            for k in 0..vertices.len() {
                let (p, q) = (vertices[k], vertices[(k + 1) % vertices.len()]);
                twice += p[0] * q[1] - p[1] * q[0];
            }
            0.5 * twice.abs()
        })
        .collect())
}

/// Circumcentre of the triangle (0, a, b).
fn circumcentre(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let d = 2.0 * (a[0] * b[1] - a[1] * b[0]);
    let (aa, bb) = (a[0] * a[0] + a[1] * a[1], b[0] * b[0] + b[1] * b[1]);
    [(b[1] * aa - a[1] * bb) / d, (a[0] * bb - b[0] * aa) / d]
}

/// Local packing fraction (π/4)/area of each Voronoi cell.
pub fn local_packing(areas: &[f64]) -> Vec<f64> {
    areas.iter().map(|a| PI / 4.0 / a).collect()
}

/// The packing fractions the density colouring spans ([`packing_colour`]): from a dense liquid
/// well below freezing (0.55) to a crystal past melting (0.85, where a triangular lattice's
/// cells are 6 % from close packing); outside, the end colours.
pub const PACKING_COLOUR_RANGE: (f64, f64) = (0.55, 0.85);

/// How a disk's local packing fraction φ is shown (the Rerun view's `density` colouring): full
/// saturation and brightness, hue from 240° (blue) at the low end of [`PACKING_COLOUR_RANGE`]
/// through cyan, green and yellow to 0° (red) at the high end, linear in φ and clamped. Bright
/// at every φ, so unlike ψ₆'s colours a disk is never black; a NaN (no cell) is grey.
pub fn packing_colour(packing: f64) -> [u8; 3] {
    if packing.is_nan() {
        return [128, 128, 128];
    }
    let (lo, hi) = PACKING_COLOUR_RANGE;
    let t = ((packing - lo) / (hi - lo)).clamp(0.0, 1.0);
    let sector = 4.0 * (1.0 - t); // hue / 60°, in [0, 4]
    let ramp = 1.0 - (sector.rem_euclid(2.0) - 1.0).abs();
    let (r, g, b) = match sector as u32 {
        0 => (1.0, ramp, 0.0),
        1 => (ramp, 1.0, 0.0),
        2 => (0.0, 1.0, ramp),
        _ => (0.0, ramp, 1.0),
    };
    let byte = |x: f64| (x * 255.0).round().clamp(0.0, 255.0) as u8;
    [byte(r), byte(g), byte(b)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::{orientational_order, pair_correlation};
    use rand::SeedableRng;
    use rand_chacha::ChaCha20Rng;

    fn uniform(rng: &mut ChaCha20Rng) -> f64 {
        use rand::Rng;
        (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A triangular crystal of `cols × rows` (rows even) with spacing `a`, and its box.
    fn crystal(cols: usize, rows: usize, a: f64) -> (Vec<[f64; 2]>, [f64; 2]) {
        let h = a * 3f64.sqrt() / 2.0;
        let p = (0..cols * rows)
            .map(|k| {
                let (c, r) = (k % cols, k / cols);
                let shift = if r % 2 == 1 { 0.5 } else { 0.0 };
                [(c as f64 + 0.25 + shift) * a, (r as f64 + 0.5) * h]
            })
            .collect();
        (p, [cols as f64 * a, rows as f64 * h])
    }

    fn ideal_gas(n: usize, box_size: [f64; 2], seed: u64) -> Vec<[f64; 2]> {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                [
                    uniform(&mut rng) * box_size[0],
                    uniform(&mut rng) * box_size[1],
                ]
            })
            .collect()
    }

    #[test]
    fn a_crystal_has_equal_cells_and_a_power_law_nowhere_to_decay() {
        let a = 1.1;
        let (p, b) = crystal(20, 24, a);
        let areas = voronoi_areas(&p, b).unwrap();
        let cell = a * a * 3f64.sqrt() / 2.0;
        for (i, area) in areas.iter().enumerate() {
            assert!(
                (area / cell - 1.0).abs() < 1e-9,
                "disk {i}: {area} vs {cell}"
            );
        }
        // every sub-box of a 4 x 4 division of a 20 x 24 crystal holds 5 x 6 sites
        let d = sub_box_densities(&p, b, &[4], 50).unwrap();
        let expected = PI / 4.0 / cell;
        assert!(
            d[0].values.iter().all(|v| (v - expected).abs() < 1e-9),
            "{:?}",
            d[0].values
        );
        assert!(d[0].std < 1e-9);
    }

    #[test]
    fn voronoi_cells_tile_the_box_of_an_ideal_gas() {
        for seed in [1, 2, 3] {
            let b = [30.0, 25.0];
            let p = ideal_gas(700, b, seed);
            let total: f64 = voronoi_areas(&p, b).unwrap().iter().sum();
            assert!(
                (total / (b[0] * b[1]) - 1.0).abs() < 1e-9,
                "seed {seed}: {total}"
            );
        }
    }

    #[test]
    fn the_structure_factor_of_a_crystal_has_bragg_peaks_and_of_a_gas_is_one() {
        let (p, b) = crystal(16, 18, 1.1);
        let s = structure_factor(&p, b, 8.0, 0.1).unwrap();
        // the first reciprocal-lattice vector: |G| = 4π/(√3 a), S(G) = N
        let g = 4.0 * PI / (3f64.sqrt() * 1.1);
        let (smax, k) = s.max_single;
        assert!((smax / p.len() as f64 - 1.0).abs() < 1e-9, "{smax}");
        assert!((k[0].hypot(k[1]) / g - 1.0).abs() < 1e-9, "{k:?} vs {g}");
        let bg = [40.0, 40.0];
        let gas = ideal_gas(1600, bg, 7);
        let s = structure_factor(&gas, bg, 6.0, 0.5).unwrap();
        // each mode's S is exponentially distributed with mean 1 (and standard deviation 1):
        // a bin's mean is within 4 standard errors 1/√modes of 1
        for (v, &m) in s.s.iter().zip(&s.modes).skip(1) {
            assert!(
                (v - 1.0).abs() < 4.0 / (m as f64).sqrt(),
                "seed 7: {:?} {:?}",
                s.s,
                s.modes
            );
        }
        assert!(structure_factor(&gas, bg, 0.0, 0.1).is_err());
    }

    #[test]
    fn two_phase_densities_are_recovered_per_disk_and_per_sub_box() {
        // left half: a crystal at packing 0.72 filling x < L/2; right half: an ideal gas of
        // packing 0.2 (points, not disks: the counting is what is tested)
        let a = (PI / (2.0 * 3f64.sqrt() * 0.72)).sqrt();
        let (cols, rows) = (24, 28);
        let (mut p, b) = crystal(cols, rows, a);
        let b = [2.0 * b[0], b[1]];
        let half_area = b[0] * b[1] / 2.0;
        let gas_n = (0.2 * half_area * 4.0 / PI).round() as usize;
        let mut rng = ChaCha20Rng::seed_from_u64(11);
        for _ in 0..gas_n {
            p.push([
                b[0] / 2.0 + uniform(&mut rng) * b[0] / 2.0,
                uniform(&mut rng) * b[1],
            ]);
        }
        let d = sub_box_densities(&p, b, &[2, 4], 20).unwrap();
        // m = 2: the two left boxes are crystal (0.72), the two right gas (0.2 ± noise)
        let v = &d[0].values;
        for i in [0, 2] {
            assert!((v[i] - 0.72).abs() < 0.01, "crystal box {i}: {v:?}");
        }
        for i in [1, 3] {
            assert!((v[i] - 0.2).abs() < 0.03, "seed 11, gas box {i}: {v:?}");
        }
        // the histogram of m = 4 has its counts in two separate groups
        let h = &d[1].histogram;
        let occupied: Vec<usize> = (0..h.len()).filter(|&k| h[k] > 0).collect();
        assert!(occupied.iter().any(|&k| k as f64 * d[1].bin_width < 0.35));
        assert!(occupied.iter().any(|&k| k as f64 * d[1].bin_width > 0.65));
        // per disk: the crystal's cells away from the interface have exactly its packing
        let local = local_packing(&voronoi_areas(&p, b).unwrap());
        let interior = (0..cols * rows).filter(|&i| p[i][0] > 3.0 && p[i][0] < b[0] / 2.0 - 3.0);
        for i in interior {
            assert!((local[i] - 0.72).abs() < 1e-9, "disk {i}: {}", local[i]);
        }
    }

    #[test]
    fn decay_fits_name_the_model_that_made_the_data() {
        let r: Vec<f64> = (2..60).map(|k| k as f64).collect();
        let power: Vec<f64> = r.iter().map(|x| 0.8 * x.powf(-0.25)).collect();
        let f = fit_decay(&r, &power).unwrap();
        assert_eq!(f.better, DecayModel::PowerLaw);
        assert!((f.power_law.parameter - 0.25).abs() < 1e-12);
        let exp: Vec<f64> = r.iter().map(|x| 0.9 * (-x / 7.0).exp()).collect();
        let f = fit_decay(&r, &exp).unwrap();
        assert_eq!(f.better, DecayModel::Exponential);
        assert!((f.exponential.parameter - 7.0).abs() < 1e-9);
        assert!(fit_decay(&r[..2], &exp[..2]).is_none());
    }

    #[test]
    fn a_perfect_crystal_has_flat_orientational_order_and_a_gas_none() {
        let (p, b) = crystal(32, 36, 1.1);
        let order = orientational_order(&p, b).unwrap();
        let pc = pair_correlation(&p, b, &order.psi6, 0.02).unwrap();
        let spacing = lattice_spacing(p.len(), b);
        assert!((spacing - 1.1).abs() < 1e-12);
        let f = orientational_decay(&pc, spacing).unwrap();
        // g6 = 1 at every shell: no decay at all, η₆ = 0
        assert!(f.power_law.parameter.abs() < 1e-9, "{:?}", f.power_law);
        let gas = ideal_gas(1500, [40.0, 40.0], 3);
        let order = orientational_order(&gas, [40.0, 40.0]).unwrap();
        let pc = pair_correlation(&gas, [40.0, 40.0], &order.psi6, 0.05).unwrap();
        let env = envelope(&pc.g6, &pc.g6, 0.0, 1.0, 0.1);
        assert!(env.0.is_empty() || env.0.len() <= 10);
        // the gas's g6 beyond two spacings is noise around 0
        let far: Vec<f64> =
            pc.r.iter()
                .zip(&pc.g6)
                .filter(|(r, _)| **r > 5.0)
                .map(|(_, g)| *g)
                .collect();
        let mean = far.iter().sum::<f64>() / far.len() as f64;
        assert!(mean.abs() < 0.02, "seed 3: {mean}");
        // and its envelope is noise from the start: no decay is fitted to it
        let spacing = lattice_spacing(gas.len(), [40.0, 40.0]);
        assert!(orientational_decay(&pc, spacing).is_none(), "seed 3");
    }

    #[test]
    fn packing_colour_runs_blue_to_red_over_the_range_and_clamps() {
        let (lo, hi) = PACKING_COLOUR_RANGE;
        assert_eq!(packing_colour(lo), [0, 0, 255]);
        assert_eq!(packing_colour(lo - 0.2), [0, 0, 255]);
        assert_eq!(packing_colour(hi), [255, 0, 0]);
        assert_eq!(packing_colour(1.0), [255, 0, 0]);
        assert_eq!(packing_colour(0.5 * (lo + hi)), [0, 255, 0]);
        assert_eq!(packing_colour(lo + 0.25 * (hi - lo)), [0, 255, 255]);
        assert_eq!(packing_colour(lo + 0.75 * (hi - lo)), [255, 255, 0]);
        assert_eq!(packing_colour(f64::NAN), [128, 128, 128]);
        // the hue falls monotonically with φ: red minus blue never decreases
        let mut last = i32::MIN;
        for k in 0..=300 {
            let [r, _, b] = packing_colour(lo + (hi - lo) * k as f64 / 300.0);
            let d = r as i32 - b as i32;
            assert!(d >= last, "k = {k}");
            last = d;
        }
    }
}
