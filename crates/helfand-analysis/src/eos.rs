//! The equation of state through a first-order transition at fixed N: the Mayer–Wood loop in
//! P(v) (v = A/N, the area per disk) and the coexistence pressure and densities of the
//! equal-area (Maxwell) construction on it. Pure functions of measured points.
//!
//! A finite periodic system at coexistence pays for the interfaces, so P(v) is not flat between
//! the coexisting phases but has a loop (Mayer & Wood 1965); the coexistence pressure P* is
//! where the areas between the loop and the horizontal line P = P* cancel:
//! ∫_{v_h}^{v_l} (P(v) − P*) dv = 0 with P(v_h) = P(v_l) = P* (v_h < v_l: hexatic, liquid).
//! Near the loop P(v) is fitted by a weighted least-squares cubic in v (the lowest order that
//! can hold a loop); P* is found by bisection between the cubic's local minimum and maximum. The
//! errors come from a parametric bootstrap: each point redrawn from a normal distribution of
//! its standard error (seeded ChaCha20), the fit and construction redone; the replicas in which
//! the redrawn cubic has no loop are counted and reported, never silently dropped.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::Serialize;
use std::f64::consts::PI;

/// One measured state: packing fraction, βPσ² and its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EosPoint {
    /// Packing fraction ν.
    pub nu: f64,
    /// Measured βPσ² (Z · n σ², n = 4ν/π).
    pub pressure: f64,
    /// Standard error of `pressure` (must be positive and finite: it weights the fit).
    pub pressure_stderr: f64,
}

/// Area per disk v = A/N = π σ²/(4 ν).
pub fn area_per_disk(nu: f64) -> f64 {
    PI / (4.0 * nu)
}

/// The equal-area construction on one cubic P(v) = c0 + c1 v + c2 v² + c3 v³.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EqualArea {
    /// Coexistence pressure βP*σ².
    pub pressure: f64,
    /// Packing fraction where the line P = P* meets the loop's liquid (low-ν) branch.
    pub nu_liquid: f64,
    /// Packing fraction where it meets the loop's dense (hexatic) branch.
    pub nu_hexatic: f64,
    /// (ν, βPσ²) of the loop's local maximum (liquid side).
    pub loop_max: [f64; 2],
    /// (ν, βPσ²) of the loop's local minimum (dense side).
    pub loop_min: [f64; 2],
}

/// The construction with bootstrap errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopAnalysis {
    /// On the fit to the measured points; `None` when that cubic has no loop within the data.
    pub central: Option<EqualArea>,
    /// Cubic coefficients c0..c3 of the fit in v.
    pub coefficients: [f64; 4],
    /// χ² of the fit.
    pub chi2: f64,
    /// Degrees of freedom of the fit: points − 4.
    pub dof: usize,
    /// Bootstrap replicas drawn.
    pub replicas: usize,
    /// Replicas whose redrawn cubic had a loop (the others have no construction).
    pub replicas_with_loop: usize,
    /// Standard deviation of P* over the replicas with a loop (`None` with fewer than 2).
    pub pressure_stderr: Option<f64>,
    /// Standard deviation of ν_liquid over those replicas.
    pub nu_liquid_stderr: Option<f64>,
    /// Standard deviation of ν_hexatic over those replicas.
    pub nu_hexatic_stderr: Option<f64>,
    /// Seed of the bootstrap's generator (ChaCha20), so the errors can be redrawn exactly.
    pub seed: u64,
}

/// Why the analysis cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EosError {
    /// Fewer than 5 points (the number given).
    #[error("need at least 5 points for a cubic fit with a residual, got {0}")]
    TooFewPoints(usize),
    #[error(
        "point {index} (nu = {nu}) has no positive finite standard error or a non-finite value"
    )]
    /// A point with a non-finite value or a standard error that is not positive and finite.
    BadPoint {
        /// Its position in the input.
        index: usize,
        /// Its packing fraction.
        nu: f64,
    },
    /// The normal equations of the fit are singular.
    #[error("the cubic fit is singular (repeated packing fractions?)")]
    Singular,
}

/// Weighted least-squares cubic P(v) through the points, in the scaled variable
/// x = (v − v̄)/s for conditioning; returns coefficients in v and χ².
fn fit_cubic(points: &[EosPoint], pressures: &[f64]) -> Result<([f64; 4], f64), EosError> {
    let v: Vec<f64> = points.iter().map(|p| area_per_disk(p.nu)).collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let scale = v
        .iter()
        .map(|x| (x - mean).abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut normal = nalgebra::Matrix4::<f64>::zeros();
    let mut rhs = nalgebra::Vector4::<f64>::zeros();
    for ((p, &vi), &y) in points.iter().zip(&v).zip(pressures) {
        let x = (vi - mean) / scale;
        let w = 1.0 / (p.pressure_stderr * p.pressure_stderr);
        let basis = nalgebra::Vector4::new(1.0, x, x * x, x * x * x);
        normal += w * basis * basis.transpose();
        rhs += w * basis * y;
    }
    let a = normal.lu().solve(&rhs).ok_or(EosError::Singular)?;
    // expand a0 + a1 x + a2 x² + a3 x³ with x = (v − m)/s into powers of v
    let (m, s) = (mean, scale);
    let b = [a[0], a[1] / s, a[2] / (s * s), a[3] / (s * s * s)];
    let c = [
        b[0] - b[1] * m + b[2] * m * m - b[3] * m * m * m,
        b[1] - 2.0 * b[2] * m + 3.0 * b[3] * m * m,
        b[2] - 3.0 * b[3] * m,
        b[3],
    ];
    let chi2 = points
        .iter()
        .zip(&v)
        .zip(pressures)
        .map(|((p, &vi), &y)| ((cubic(&c, vi) - y) / p.pressure_stderr).powi(2))
        .sum();
    Ok((c, chi2))
}

fn cubic(c: &[f64; 4], v: f64) -> f64 {
    c[0] + v * (c[1] + v * (c[2] + v * c[3]))
}

fn cubic_integral(c: &[f64; 4], a: f64, b: f64) -> f64 {
    let f = |v: f64| v * (c[0] + v * (c[1] / 2.0 + v * (c[2] / 3.0 + v * c[3] / 4.0)));
    f(b) - f(a)
}

/// A root of `f` in [lo, hi] where f changes sign, by bisection.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let flo = f(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The equal-area construction on the cubic `c` within [v_min, v_max] (the data's range);
/// `None` when the cubic has no loop there (no local minimum and maximum of P(v) inside, with
/// the minimum at the smaller v as a loop has it: dP/dv > 0 between them), or when the line
/// P = P* leaves the range before meeting the outer branches.
pub fn equal_area(c: &[f64; 4], v_min: f64, v_max: f64) -> Option<EqualArea> {
    // P'(v) = c1 + 2 c2 v + 3 c3 v² = 0
    let (qa, qb, qc) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let disc = qb * qb - 4.0 * qa * qc;
    if qa == 0.0 || disc <= 0.0 {
        return None;
    }
    let r = disc.sqrt();
    let (r1, r2) = ((-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa));
    let (v_lo, v_hi) = (r1.min(r2), r1.max(r2));
    if v_lo <= v_min || v_hi >= v_max {
        return None;
    }
    // a loop: P rises with v between the extrema (P'' < 0 at the larger v: a maximum there)
    let second = |v: f64| 2.0 * c[2] + 6.0 * c[3] * v;
    if second(v_hi) >= 0.0 || second(v_lo) <= 0.0 {
        return None;
    }
    let (p_min, p_max) = (cubic(c, v_lo), cubic(c, v_hi));
    // for a trial P*, the outer roots: v_h < v_lo on the dense branch, v_l > v_hi on the dilute
    let roots = |p: f64| -> Option<(f64, f64)> {
        let g = |v: f64| cubic(c, v) - p;
        // P falls with v on both outer branches: above P* at v_min, below it at v_max
        let dense_ok = g(v_min) > 0.0;
        let dilute_ok = g(v_max) < 0.0;
        if !(dense_ok && dilute_ok) {
            return None;
        }
        Some((bisect(g, v_min, v_lo), bisect(g, v_hi, v_max)))
    };
    let area = |p: f64| roots(p).map(|(a, b)| cubic_integral(c, a, b) - p * (b - a));
    // area(p_min) > 0 and area(p_max) < 0 when both roots exist
    let (mut lo, mut hi) = (p_min, p_max);
    let (a_lo, a_hi) = (area(lo)?, area(hi)?);
    if a_lo.signum() == a_hi.signum() {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        match area(mid) {
            Some(a) if (a > 0.0) == (a_lo > 0.0) => lo = mid,
            Some(_) => hi = mid,
            None => return None,
        }
    }
    let p = 0.5 * (lo + hi);
    let (v_h, v_l) = roots(p)?;
    Some(EqualArea {
        pressure: p,
        nu_liquid: PI / (4.0 * v_l),
        nu_hexatic: PI / (4.0 * v_h),
        loop_max: [PI / (4.0 * v_hi), p_max],
        loop_min: [PI / (4.0 * v_lo), p_min],
    })
}

fn standard_deviation(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    Some((values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
}

/// Uniform double in [0, 1) from the top 53 bits (as the engine draws them).
fn uniform(rng: &mut ChaCha20Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Normal deviate by Box–Muller from two uniforms of the generator.
fn normal(rng: &mut ChaCha20Rng) -> f64 {
    let u1 = 1.0 - uniform(rng);
    let u2 = uniform(rng);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// Fits the cubic, builds the equal-area construction and bootstraps its errors with
/// `replicas` redrawn data sets (module docs).
pub fn analyse_loop(
    points: &[EosPoint],
    replicas: usize,
    seed: u64,
) -> Result<LoopAnalysis, EosError> {
    if points.len() < 5 {
        return Err(EosError::TooFewPoints(points.len()));
    }
    for (index, p) in points.iter().enumerate() {
        let ok = p.nu.is_finite()
            && p.nu > 0.0
            && p.pressure.is_finite()
            && p.pressure_stderr.is_finite()
            && p.pressure_stderr > 0.0;
        if !ok {
            return Err(EosError::BadPoint { index, nu: p.nu });
        }
    }
    let v: Vec<f64> = points.iter().map(|p| area_per_disk(p.nu)).collect();
    let (v_min, v_max) = (
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let measured: Vec<f64> = points.iter().map(|p| p.pressure).collect();
    let (coefficients, chi2) = fit_cubic(points, &measured)?;
    let central = equal_area(&coefficients, v_min, v_max);
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let (mut ps, mut nls, mut nhs) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..replicas {
        let redrawn: Vec<f64> = points
            .iter()
            .map(|p| p.pressure + p.pressure_stderr * normal(&mut rng))
            .collect();
        let (c, _) = fit_cubic(points, &redrawn)?;
        if let Some(e) = equal_area(&c, v_min, v_max) {
            ps.push(e.pressure);
            nls.push(e.nu_liquid);
            nhs.push(e.nu_hexatic);
        }
    }
    Ok(LoopAnalysis {
        central,
        coefficients,
        chi2,
        dof: points.len() - 4,
        replicas,
        replicas_with_loop: ps.len(),
        pressure_stderr: standard_deviation(&ps),
        nu_liquid_stderr: standard_deviation(&nls),
        nu_hexatic_stderr: standard_deviation(&nhs),
        seed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A van der Waals-like cubic with a known equal-area answer: P(v) = P* − k (v − v₀)³ +
    /// k w² (v − v₀) is odd about v₀, so the areas cancel at P = P*, and the outer roots are
    /// v₀ ± w.
    fn symmetric_loop(p_star: f64, v0: f64, w: f64, k: f64) -> impl Fn(f64) -> f64 {
        move |v: f64| p_star - k * (v - v0).powi(3) + k * w * w * (v - v0)
    }

    #[test]
    fn the_construction_finds_the_known_coexistence_of_a_symmetric_loop() {
        let (p_star, v0, w, k) = (9.185, area_per_disk(0.708), 0.012, 5000.0);
        let p = symmetric_loop(p_star, v0, w, k);
        let points: Vec<EosPoint> = (0..13)
            .map(|i| {
                let nu = 0.696 + 0.002 * i as f64;
                EosPoint {
                    nu,
                    pressure: p(area_per_disk(nu)),
                    pressure_stderr: 1e-3,
                }
            })
            .collect();
        let a = analyse_loop(&points, 50, 1).unwrap();
        let e = a.central.expect("a loop");
        assert!((e.pressure - p_star).abs() < 1e-9, "{e:?}");
        assert!(
            (area_per_disk(e.nu_liquid) - (v0 + w)).abs() < 1e-9,
            "{e:?}"
        );
        assert!(
            (area_per_disk(e.nu_hexatic) - (v0 - w)).abs() < 1e-9,
            "{e:?}"
        );
        assert!(a.chi2 < 1e-12);
        // errors of 1e-3 on each point give a P* error of that order, not zero, not huge
        let se = a.pressure_stderr.unwrap();
        assert!(se > 1e-5 && se < 5e-3, "seed 1: {se}");
        assert_eq!(a.replicas_with_loop, 50);
    }

    #[test]
    fn a_monotone_equation_of_state_has_no_loop() {
        let points: Vec<EosPoint> = (0..8)
            .map(|i| {
                let nu = 0.60 + 0.01 * i as f64;
                EosPoint {
                    nu,
                    pressure: 4.0 * nu / PI * (1.0 + nu * nu / 8.0) / (1.0 - nu).powi(2),
                    pressure_stderr: 1e-3,
                }
            })
            .collect();
        let a = analyse_loop(&points, 20, 2).unwrap();
        assert!(a.central.is_none(), "{a:?}");
        assert_eq!(a.replicas_with_loop, 0);
    }

    #[test]
    fn bad_input_is_refused() {
        let p = EosPoint {
            nu: 0.7,
            pressure: 9.0,
            pressure_stderr: 0.0,
        };
        assert_eq!(
            analyse_loop(&[p; 3], 1, 1).unwrap_err(),
            EosError::TooFewPoints(3)
        );
        assert!(matches!(
            analyse_loop(&[p; 6], 1, 1).unwrap_err(),
            EosError::BadPoint { index: 0, .. }
        ));
    }
}
