//! Weighted least-squares fits of measured coefficients against a state variable (ν or N), with
//! parameter standard errors and χ²/dof: the models of the paper (Eq. 32 cubic, Eq. 33 pole,
//! the Fig. 8 exponential, Fig. 4's D(N)) and the finite-box hydrodynamic D(N). Pure numerics,
//! no I/O; the `helfand fit` command and the REPRODUCTION.md writer feed it from a sweep summary.
//!
//! # Conventions
//!
//! * Each point is (x, y, σ_y). χ² = Σ ((y − f(x))/σ)², dof = points − free parameters.
//! * Standard errors are the square roots of the diagonal of (JᵀWJ)⁻¹ at the minimum (J the
//!   model's Jacobian, W = diag(1/σ²)): they take the error bars at face value. χ²/dof says
//!   whether the error bars and the model are consistent (≈ 1); they are **not** rescaled by it,
//!   so a model that does not describe the data shows up as a large χ²/dof, never as a small SE.
//! * **Points without an error bar** (none, zero, or not finite): such a point cannot be weighted.
//!   When at least one point has an error bar, points without one are left out and the fit says
//!   how many ([`Fit::unweighted_points_left_out`] and a note). When no point has one, the fit is
//!   unweighted (all σ = 1), the standard errors are scaled by the residual variance
//!   RSS/dof (the usual OLS estimate, which needs dof ≥ 1) and χ² is not reported.
//! * **Points without a value** (y not finite: a coefficient whose convergence rule found no
//!   plateau, or D of a solid, is NaN) are left out before anything else, with a note; they
//!   never enter a fit. A non-finite x is an error.
//! * Linear models are solved through the normal equations by Cholesky (the designs here are a
//!   cubic on ν ≤ 0.5 and straight lines: well conditioned in f64); nonlinear ones by
//!   Levenberg–Marquardt with a central-difference Jacobian, started from a linearised fit.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// One measured point: `y ± sigma` at `x`; `sigma` `None` (or ≤ 0, not finite) when it has no
/// error bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitPoint {
    /// Abscissa.
    pub x: f64,
    /// Measured value.
    pub y: f64,
    /// Standard error of `y`.
    pub sigma: Option<f64>,
}

impl FitPoint {
    /// `y ± sigma` at `x`.
    pub fn new(x: f64, y: f64, sigma: Option<f64>) -> Self {
        FitPoint { x, y, sigma }
    }

    fn usable_sigma(&self) -> Option<f64> {
        self.sigma.filter(|s| s.is_finite() && *s > 0.0)
    }
}

/// A fitted parameter with its standard error (`None` when the fit has no degrees of freedom to
/// estimate it from, unweighted fits only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitParameter {
    /// The parameter's name in the model's formula (`a`, `b`, …).
    pub name: String,
    /// Fitted value.
    pub value: f64,
    /// Its standard error.
    pub stderr: Option<f64>,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// The model, as a formula (`a + b·ν + c·ν² + d·ν³`).
    pub model: String,
    /// Fitted parameters, in the model's order.
    pub parameters: Vec<FitParameter>,
    /// The parameters' covariance matrix (rows in parameter order), scaled as the standard
    /// errors are; empty when they are `None`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub covariance: Vec<Vec<f64>>,
    /// Points used.
    pub points: usize,
    /// Smallest and largest x of the points used.
    pub x_range: [f64; 2],
    /// χ² (`None` for an unweighted fit).
    pub chi2: Option<f64>,
    /// Degrees of freedom: points − parameters.
    pub dof: usize,
    /// χ²/dof (`None` for an unweighted fit or dof = 0).
    pub chi2_per_dof: Option<f64>,
    /// False when no point had an error bar (see the module docs).
    pub weighted: bool,
    /// Points left out because they had no error bar while others had.
    pub unweighted_points_left_out: usize,
    /// One line each: points left out, dof = 0, a poorly determined parameter, ….
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl Fit {
    /// The parameter called `name`.
    pub fn parameter(&self, name: &str) -> Option<&FitParameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// The standard error of g(p) by linear propagation through the covariance, with `gradient`
    /// = ∂g/∂p at the fitted parameters; `None` without a covariance.
    pub fn propagated_stderr(&self, gradient: &[f64]) -> Option<f64> {
        if self.covariance.is_empty() {
            return None;
        }
        let mut var = 0.0;
        for (i, gi) in gradient.iter().enumerate() {
            for (j, gj) in gradient.iter().enumerate() {
                var += gi * self.covariance[i][j] * gj;
            }
        }
        Some(var.max(0.0).sqrt())
    }

    /// The values of the parameters, in order.
    pub fn values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.value).collect()
    }
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer usable points than the model has parameters.
    #[error("{model}: {points} usable point(s), need at least {needed}")]
    TooFewPoints {
        /// The model's formula.
        model: String,
        /// Usable points given.
        points: usize,
        /// Points the model needs.
        needed: usize,
    },
    /// The normal equations are singular (e.g. repeated x).
    #[error("{model}: the points do not determine the parameters (singular normal equations)")]
    Singular {
        /// The model's formula.
        model: String,
    },
    /// A point, or the fit's result, is NaN or infinite.
    #[error("{model}: a point or the fit is not finite")]
    NotFinite {
        /// The model's formula.
        model: String,
    },
}

/// The points a fit uses, their weights and the bookkeeping of the error-bar rule.
struct Prepared {
    x: Vec<f64>,
    y: Vec<f64>,
    sigma: Vec<f64>,
    weighted: bool,
    left_out: usize,
    /// Points without a value (y not finite: a coefficient with no plateau, or of a solid).
    without_value: usize,
}

fn prepare(model: &str, points: &[FitPoint]) -> Result<Prepared, FitError> {
    if points.iter().any(|p| !p.x.is_finite()) {
        return Err(FitError::NotFinite {
            model: model.to_string(),
        });
    }
    // a coefficient without a value is NaN (`Coefficient::measured`): it never enters a fit
    let all = points.len();
    let points: Vec<FitPoint> = points.iter().copied().filter(|p| p.y.is_finite()).collect();
    let without_value = all - points.len();
    let with_sigma = points.iter().filter(|p| p.usable_sigma().is_some()).count();
    let weighted = with_sigma > 0;
    let used: Vec<&FitPoint> = points
        .iter()
        .filter(|p| !weighted || p.usable_sigma().is_some())
        .collect();
    Ok(Prepared {
        x: used.iter().map(|p| p.x).collect(),
        y: used.iter().map(|p| p.y).collect(),
        sigma: used
            .iter()
            .map(|p| p.usable_sigma().unwrap_or(1.0))
            .collect(),
        weighted,
        left_out: points.len() - used.len(),
        without_value,
    })
}

/// Assembles the [`Fit`] from the parameters, the covariance (JᵀWJ)⁻¹ and χ² (with σ = 1 when
/// unweighted).
fn finish(
    model: &str,
    names: &[&str],
    data: &Prepared,
    params: &[f64],
    covariance: &DMatrix<f64>,
    chi2: f64,
) -> Result<Fit, FitError> {
    let dof = data.x.len() - names.len();
    // unweighted: the OLS variance estimate RSS/dof replaces the unknown σ²
    let scale = if data.weighted {
        Some(1.0)
    } else if dof > 0 {
        Some(chi2 / dof as f64)
    } else {
        None
    };
    let parameters: Vec<FitParameter> = names
        .iter()
        .zip(params)
        .enumerate()
        .map(|(i, (name, &value))| FitParameter {
            name: name.to_string(),
            value,
            stderr: scale.map(|s| (covariance[(i, i)] * s).max(0.0).sqrt()),
        })
        .collect();
    if parameters
        .iter()
        .any(|p| !p.value.is_finite() || p.stderr.is_some_and(|s| !s.is_finite()))
    {
        return Err(FitError::NotFinite {
            model: model.to_string(),
        });
    }
    let mut notes = Vec::new();
    if data.without_value > 0 {
        notes.push(format!(
            "{} point(s) without a value (no plateau, or a solid) left out",
            data.without_value
        ));
    }
    if data.left_out > 0 {
        notes.push(format!(
            "{} point(s) without an error bar left out (they cannot be weighted)",
            data.left_out
        ));
    }
    if !data.weighted {
        notes.push(
            "no point has an error bar: unweighted fit, standard errors from the residual scatter, no χ²"
                .to_string(),
        );
    }
    if dof == 0 {
        notes.push(format!(
            "{} points for {} parameters: the curve passes through them, no χ² test",
            data.x.len(),
            names.len()
        ));
    }
    if data.weighted && dof > 0 && chi2 / dof as f64 > poor_fit_threshold(dof) {
        notes.push(format!(
            "{POOR_FIT_NOTE}: χ²/dof = {:.1} for {dof} dof; the model does not describe the points within their error bars, so the standard errors (taken at face value, not rescaled) understate the parameters' uncertainty",
            chi2 / dof as f64
        ));
    }
    let x_min = data.x.iter().copied().fold(f64::INFINITY, f64::min);
    let x_max = data.x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let reported_chi2 = (data.weighted).then_some(chi2);
    let k = names.len();
    let covariance = match scale {
        Some(s) => (0..k)
            .map(|i| (0..k).map(|j| covariance[(i, j)] * s).collect())
            .collect(),
        None => Vec::new(),
    };
    Ok(Fit {
        model: model.to_string(),
        parameters,
        covariance,
        points: data.x.len(),
        x_range: [x_min, x_max],
        chi2: reported_chi2,
        dof,
        chi2_per_dof: reported_chi2.filter(|_| dof > 0).map(|c| c / dof as f64),
        weighted: data.weighted,
        unweighted_points_left_out: data.left_out,
        notes,
    })
}

/// The start of the note a fit carries when its χ²/dof is far above 1 ([`poor_fit_threshold`]).
pub const POOR_FIT_NOTE: &str = "poor fit";

/// χ²/dof above which a weighted fit is called poor: 1 + 3·√(2/dof), three standard deviations of
/// χ²/dof above its mean for `dof` degrees of freedom (normal approximation).
pub fn poor_fit_threshold(dof: usize) -> f64 {
    1.0 + 3.0 * (2.0 / dof as f64).sqrt()
}

impl Fit {
    /// True if the fit carries the [`POOR_FIT_NOTE`].
    pub fn is_poor(&self) -> bool {
        self.notes.iter().any(|n| n.starts_with(POOR_FIT_NOTE))
    }
}

fn check_count(model: &str, data: &Prepared, needed: usize) -> Result<(), FitError> {
    if data.x.len() < needed {
        return Err(FitError::TooFewPoints {
            model: model.to_string(),
            points: data.x.len(),
            needed,
        });
    }
    // every model here is a function of x alone: k parameters need k distinct x (rounding
    // would let the Cholesky factorisation of a rank-deficient matrix pass)
    let mut xs = data.x.clone();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.len() < needed {
        return Err(FitError::Singular {
            model: model.to_string(),
        });
    }
    Ok(())
}

/// The weighted linear least-squares fit of y = Σ_k p_k basis_k(x): `basis(x)` returns the
/// design row. `names` names the parameters (their number is the basis length).
pub fn fit_linear(
    model: &str,
    names: &[&str],
    points: &[FitPoint],
    basis: impl Fn(f64) -> Vec<f64>,
) -> Result<Fit, FitError> {
    let data = prepare(model, points)?;
    let k = names.len();
    check_count(model, &data, k)?;
    let m = data.x.len();
    let design = DMatrix::from_fn(m, k, |i, j| basis(data.x[i])[j] / data.sigma[i]);
    let rhs = DVector::from_fn(m, |i, _| data.y[i] / data.sigma[i]);
    let normal = design.transpose() * &design;
    let singular = || FitError::Singular {
        model: model.to_string(),
    };
    let cholesky = normal.clone().cholesky().ok_or_else(singular)?;
    let params = cholesky.solve(&(design.transpose() * &rhs));
    let covariance = cholesky.inverse();
    let chi2 = (&design * &params - &rhs).norm_squared();
    finish(model, names, &data, params.as_slice(), &covariance, chi2)
}

/// The weighted nonlinear least-squares fit of y = f(x, p) by Levenberg–Marquardt from `start`
/// (central-difference Jacobian; stops when χ² changes by less than 10⁻¹² relative, or after 500
/// steps with a note).
pub fn fit_nonlinear(
    model: &str,
    names: &[&str],
    points: &[FitPoint],
    start: &[f64],
    f: impl Fn(f64, &[f64]) -> f64,
) -> Result<Fit, FitError> {
    let data = prepare(model, points)?;
    let k = names.len();
    check_count(model, &data, k)?;
    let m = data.x.len();
    let residuals =
        |p: &[f64]| DVector::from_fn(m, |i, _| (data.y[i] - f(data.x[i], p)) / data.sigma[i]);
    let jacobian = |p: &[f64]| {
        let mut jac = DMatrix::zeros(m, k);
        for j in 0..k {
            let h = 1e-6 * p[j].abs().max(1e-6);
            let (mut up, mut down) = (p.to_vec(), p.to_vec());
            up[j] += h;
            down[j] -= h;
            for i in 0..m {
                jac[(i, j)] = (f(data.x[i], &up) - f(data.x[i], &down)) / (2.0 * h) / data.sigma[i];
            }
        }
        jac
    };
    let singular = || FitError::Singular {
        model: model.to_string(),
    };
    let mut p = start.to_vec();
    let mut r = residuals(&p);
    let mut chi2 = r.norm_squared();
    if !chi2.is_finite() {
        return Err(FitError::NotFinite {
            model: model.to_string(),
        });
    }
    let mut damping = 1e-3;
    let mut converged = false;
    for _ in 0..500 {
        let jac = jacobian(&p);
        let jtj = jac.transpose() * &jac;
        let gradient = jac.transpose() * &r;
        let mut improved = false;
        while damping < 1e12 {
            let mut a = jtj.clone();
            for j in 0..k {
                a[(j, j)] += damping * jtj[(j, j)].max(1e-300);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&gradient)) else {
                damping *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let trial_r = residuals(&trial);
            let trial_chi2 = trial_r.norm_squared();
            if trial_chi2.is_finite() && trial_chi2 <= chi2 {
                let change = chi2 - trial_chi2;
                p = trial;
                r = trial_r;
                chi2 = trial_chi2;
                damping = (damping / 10.0).max(1e-12);
                improved = true;
                if change <= 1e-12 * chi2.max(1e-300) {
                    converged = true;
                }
                break;
            }
            damping *= 10.0;
        }
        if converged || !improved {
            // no step lowers χ² at any damping: a minimum to the precision of the Jacobian
            converged = true;
            break;
        }
    }
    let jac = jacobian(&p);
    let covariance = (jac.transpose() * &jac)
        .cholesky()
        .ok_or_else(singular)?
        .inverse();
    let mut fit = finish(model, names, &data, &p, &covariance, chi2)?;
    if !converged {
        fit.notes
            .push("Levenberg–Marquardt stopped after 500 steps without converging".to_string());
    }
    Ok(fit)
}

/// Eq. 32: X/X_E = a + b·ν + c·ν² + d·ν³ (x = ν).
pub fn fit_cubic(points: &[FitPoint]) -> Result<Fit, FitError> {
    fit_linear(
        "a + b·ν + c·ν² + d·ν³",
        &["a", "b", "c", "d"],
        points,
        |x| vec![1.0, x, x * x, x * x * x],
    )
}

/// Evaluates the Eq. 32 cubic with parameters [a, b, c, d] at ν.
pub fn cubic(p: &[f64], nu: f64) -> f64 {
    p[0] + nu * (p[1] + nu * (p[2] + nu * p[3]))
}

/// Eq. 33: y = η/η_E − 1 = c/(ν_η − ν) (x = ν). Started from the straight line 1/y = (ν_η − ν)/c
/// fitted to the points with y > 0. Adds a note when ν_η lies inside the points' range (the pole
/// would sit among the data) or is determined to worse than 0.05: the points do not constrain it.
pub fn fit_pole(points: &[FitPoint]) -> Result<Fit, FitError> {
    let model = "c/(ν_η − ν)";
    let positive: Vec<FitPoint> = points
        .iter()
        .filter(|p| p.y > 0.0)
        .map(|p| FitPoint::new(p.x, 1.0 / p.y, p.sigma.map(|s| s / (p.y * p.y))))
        .collect();
    // 1/y = ν_η/c − ν/c
    let line = fit_linear("1/y = α + β·ν", &["alpha", "beta"], &positive, |x| {
        vec![1.0, x]
    });
    let x_max = points.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
    let start = match line {
        Ok(l) if l.values()[1] < 0.0 && -l.values()[0] / l.values()[1] > x_max => {
            let c = -1.0 / l.values()[1];
            vec![c, l.values()[0] * c]
        }
        _ => vec![0.04, x_max + 0.05],
    };
    let mut fit = fit_nonlinear(model, &["c", "nu_eta"], points, &start, |x, p| {
        p[0] / (p[1] - x)
    })?;
    let nu_eta = fit.values()[1];
    if nu_eta <= fit.x_range[1] {
        fit.notes.push(format!(
            "ν_η = {nu_eta:.4} lies inside the fitted points (up to ν = {:.4}): not a divergence of these data",
            fit.x_range[1]
        ));
    }
    if fit.parameters[1].stderr.is_none_or(|s| s > 0.05) {
        fit.notes.push(
            "the points do not constrain ν_η (standard error above 0.05 or unknown)".to_string(),
        );
    }
    Ok(fit)
}

/// Fig. 8: y = λ_kin/λ_col = A·e^(−ν/b) (x = ν), started from the straight line fitted to ln y.
pub fn fit_exponential_decay(points: &[FitPoint]) -> Result<Fit, FitError> {
    let logs: Vec<FitPoint> = points
        .iter()
        .filter(|p| p.y > 0.0)
        .map(|p| FitPoint::new(p.x, p.y.ln(), p.sigma.map(|s| s / p.y)))
        .collect();
    let start = match fit_linear("ln y", &["ln_a", "slope"], &logs, |x| vec![1.0, x]) {
        Ok(l) if l.values()[1] < 0.0 => vec![l.values()[0].exp(), -1.0 / l.values()[1]],
        _ => vec![points.first().map_or(1.0, |p| p.y.abs()), 0.1],
    };
    fit_nonlinear("A·exp(−ν/b)", &["A", "b"], points, &start, |x, p| {
        p[0] * (-x / p[1]).exp()
    })
}

/// Fig. 4 with N₀ free: y = D_∞ − D₀·e^(−N/N₀) (x = N); needs 4 points for a χ² test.
pub fn fit_saturating_exponential(points: &[FitPoint]) -> Result<Fit, FitError> {
    // start: N₀ = 900 (the paper's), then the linear fit in D_∞, D₀ at that N₀
    let fixed = fit_saturating_exponential_fixed(points, 900.0)?;
    let v = fixed.values();
    fit_nonlinear(
        "D_∞ − D₀·exp(−N/N₀)",
        &["D_inf", "D0", "N0"],
        points,
        &[v[0], v[1], 900.0],
        |x, p| p[0] - p[1] * (-x / p[2]).exp(),
    )
}

/// Fig. 4 with N₀ fixed (the paper's 900): y = D_∞ − D₀·e^(−N/N₀), linear in D_∞ and D₀.
pub fn fit_saturating_exponential_fixed(points: &[FitPoint], n0: f64) -> Result<Fit, FitError> {
    fit_linear(
        &format!("D_∞ − D₀·exp(−N/{n0})"),
        &["D_inf", "D0"],
        points,
        |x| vec![1.0, -(-x / n0).exp()],
    )
}

/// The finite-box hydrodynamic (mode-coupling) D at fixed ν against N: in 2D the velocity tail
/// (k_BT/m)/(8π n (D + η/(mn)) t) is cut off at τ_box ∝ L², so
/// D(L) = D(L_ref) + k_BT ln(L/L_ref)/(4π(η + n m D)), and with L ∝ √N at fixed ν,
/// y = D_ref + s·ln(N/N_ref)/2 with the slope s = k_BT/(4π(η + n m D)) **fixed** by the measured
/// η and D (in the units of y). One free parameter, D_ref = D at N = `n_ref`.
pub fn fit_finite_box_fixed_slope(
    points: &[FitPoint],
    slope_per_ln_l: f64,
    n_ref: f64,
) -> Result<Fit, FitError> {
    let shifted: Vec<FitPoint> = points
        .iter()
        .map(|p| {
            FitPoint::new(
                p.x,
                p.y - slope_per_ln_l * 0.5 * (p.x / n_ref).ln(),
                p.sigma,
            )
        })
        .collect();
    let mut fit = fit_linear(
        &format!("D_ref + s·ln(N/{n_ref})/2, s = {slope_per_ln_l:.5} from η and D"),
        &["D_ref"],
        &shifted,
        |_| vec![1.0],
    )?;
    fit.model = format!(
        "D(N={n_ref}) + k_BT·ln(L/L_ref)/(4π(η + n m D)), slope {slope_per_ln_l:.5} per ln L fixed by the measured η, D"
    );
    Ok(fit)
}

/// The finite-box form with its slope free: y = D_ref + s·ln(N/N_ref)/2 (x = N), to compare the
/// fitted s with hydrodynamics' k_BT/(4π(η + n m D)).
pub fn fit_finite_box_free_slope(points: &[FitPoint], n_ref: f64) -> Result<Fit, FitError> {
    fit_linear(
        &format!("D_ref + s·ln(L/L_ref), L ∝ √N, N_ref = {n_ref}"),
        &["D_ref", "s"],
        points,
        |x| vec![1.0, 0.5 * (x / n_ref).ln()],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeded Gaussian noise (SplitMix64 + Box–Muller).
    use helfand_test_support::SplitMix64 as Noise;

    fn synthetic(
        xs: &[f64],
        f: impl Fn(f64) -> f64,
        sigma: impl Fn(f64) -> f64,
        noise: &mut Noise,
    ) -> Vec<FitPoint> {
        xs.iter()
            .map(|&x| FitPoint::new(x, f(x) + sigma(x) * noise.gauss(), Some(sigma(x))))
            .collect()
    }

    fn assert_within(fit: &Fit, truth: &[f64], pulls: f64, seed: u64) {
        for (p, &t) in fit.parameters.iter().zip(truth) {
            let se = p.stderr.unwrap();
            assert!(
                (p.value - t).abs() < pulls * se,
                "seed {seed}: {} = {} ± {se}, true {t}",
                p.name,
                p.value
            );
        }
    }

    fn nus(from: f64, to: f64, count: usize) -> Vec<f64> {
        (0..count)
            .map(|i| from + (to - from) * i as f64 / (count - 1) as f64)
            .collect()
    }

    #[test]
    fn exact_cubic_is_recovered_exactly() {
        let truth = [1.0287, 0.5971, 11.930, -14.75]; // Table I, N = 2401
        let points: Vec<FitPoint> = nus(0.05, 0.5, 10)
            .into_iter()
            .map(|x| FitPoint::new(x, cubic(&truth, x), Some(0.01)))
            .collect();
        let fit = fit_cubic(&points).unwrap();
        for (v, t) in fit.values().iter().zip(truth) {
            assert!((v - t).abs() < 1e-8 * t.abs().max(1.0), "{v} vs {t}");
        }
        assert!(fit.chi2.unwrap() < 1e-12);
        assert_eq!(fit.dof, 6);
    }

    #[test]
    fn a_model_that_misses_the_points_is_called_a_poor_fit() {
        // a cubic through points of a steep exponential, with small error bars: χ²/dof ≫ 1
        let points: Vec<FitPoint> = nus(0.05, 0.7, 12)
            .into_iter()
            .map(|x| FitPoint::new(x, (8.0 * x).exp(), Some(0.01)))
            .collect();
        let poor = fit_cubic(&points).unwrap();
        assert!(poor.chi2_per_dof.unwrap() > poor_fit_threshold(poor.dof));
        assert!(poor.is_poor(), "{:?}", poor.notes);
        // the same model on its own curve is not
        let truth = [1.0, 0.5, 2.0, -1.0];
        let good: Vec<FitPoint> = nus(0.05, 0.7, 12)
            .into_iter()
            .map(|x| FitPoint::new(x, cubic(&truth, x), Some(0.01)))
            .collect();
        assert!(!fit_cubic(&good).unwrap().is_poor());
    }

    /// The pull (fitted − true)/SE of every parameter over many seeded noisy data sets has mean ≈ 0
    /// and spread ≈ 1, and χ²/dof averages ≈ 1: the standard errors are right, for a linear and
    /// a nonlinear model.
    #[test]
    fn standard_errors_match_the_scatter_of_refits() {
        let trials = 400;
        let check = |name: &str, pulls: &[Vec<f64>], chi2_dof: &[f64]| {
            for (j, pj) in pulls.iter().enumerate() {
                let n = pj.len() as f64;
                let mean = pj.iter().sum::<f64>() / n;
                let sd = (pj.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                // a sample of 400: the mean's SE is 0.05, the SD's ≈ 0.035
                assert!(mean.abs() < 0.2, "{name} parameter {j}: pull mean {mean}");
                assert!(
                    (sd - 1.0).abs() < 0.15,
                    "{name} parameter {j}: pull SD {sd}"
                );
            }
            let mean_chi2 = chi2_dof.iter().sum::<f64>() / chi2_dof.len() as f64;
            assert!(
                (mean_chi2 - 1.0).abs() < 0.1,
                "{name}: mean χ²/dof {mean_chi2}"
            );
        };

        let truth = [1.03, 0.4, 10.0, -13.0];
        let mut noise = Noise(20261215);
        let (mut pulls, mut chi2) = (vec![Vec::new(); 4], Vec::new());
        for _ in 0..trials {
            let pts = synthetic(
                &nus(0.05, 0.5, 10),
                |x| cubic(&truth, x),
                |x| 0.005 + 0.02 * x,
                &mut noise,
            );
            let fit = fit_cubic(&pts).unwrap();
            for (j, p) in fit.parameters.iter().enumerate() {
                pulls[j].push((p.value - truth[j]) / p.stderr.unwrap());
            }
            chi2.push(fit.chi2_per_dof.unwrap());
        }
        check("cubic (seed 20261215)", &pulls, &chi2);

        let truth = [45.0, 0.083];
        let mut noise = Noise(8);
        let (mut pulls, mut chi2) = (vec![Vec::new(); 2], Vec::new());
        for _ in 0..trials {
            let pts = synthetic(
                &nus(0.05, 0.7, 8),
                |x| truth[0] * (-x / truth[1]).exp(),
                |x| 0.02 * truth[0] * (-x / truth[1]).exp() + 0.001,
                &mut noise,
            );
            let fit = fit_exponential_decay(&pts).unwrap();
            for (j, p) in fit.parameters.iter().enumerate() {
                pulls[j].push((p.value - truth[j]) / p.stderr.unwrap());
            }
            chi2.push(fit.chi2_per_dof.unwrap());
        }
        check("exponential (seed 8)", &pulls, &chi2);
    }

    #[test]
    fn pole_fit_recovers_the_papers_parameters() {
        let seed = 33;
        let mut noise = Noise(seed);
        let pts = synthetic(
            &[0.6, 0.62, 0.64, 0.66, 0.68, 0.69, 0.70],
            |x| 0.037 / (0.71 - x),
            |_| 0.05,
            &mut noise,
        );
        let fit = fit_pole(&pts).unwrap();
        assert_within(&fit, &[0.037, 0.71], 4.0, seed);
        assert!(fit.notes.is_empty(), "{:?}", fit.notes);
    }

    #[test]
    fn pole_fit_says_when_the_points_do_not_constrain_it() {
        // flat data: η/η_E − 1 ≈ 0.05 everywhere, no divergence in sight
        let pts: Vec<FitPoint> = [0.55, 0.6, 0.65]
            .iter()
            .zip([0.05, 0.049, 0.052])
            .map(|(&x, y)| FitPoint::new(x, y, Some(0.01)))
            .collect();
        let fit = fit_pole(&pts).unwrap();
        assert!(
            fit.notes.iter().any(|n| n.contains("do not constrain")),
            "{:?}",
            fit.notes
        );
    }

    #[test]
    fn saturating_exponential_and_finite_box_forms() {
        let seed = 4;
        let mut noise = Noise(seed);
        let ns = [169.0, 625.0, 1024.0, 2401.0, 10000.0];
        let truth = [2.2, 0.6, 900.0];
        let pts = synthetic(
            &ns,
            |n| truth[0] - truth[1] * (-n / truth[2]).exp(),
            |_| 0.004,
            &mut noise,
        );
        let free = fit_saturating_exponential(&pts).unwrap();
        assert_within(&free, &truth, 4.0, seed);
        let fixed = fit_saturating_exponential_fixed(&pts, 900.0).unwrap();
        assert_within(&fixed, &truth[..2], 4.0, seed);
        assert_eq!(fixed.dof, 3);

        // ln L data: the fixed-slope form with the right slope fits (χ²/dof ≈ 1), the
        // saturating exponential does not
        let s = 0.14;
        let pts = synthetic(
            &ns,
            |n| 1.5 + s * 0.5 * (n / 625.0).ln(),
            |_| 0.003,
            &mut noise,
        );
        let hydro = fit_finite_box_fixed_slope(&pts, s, 625.0).unwrap();
        assert_within(&hydro, &[1.5], 4.0, seed);
        assert_eq!(hydro.dof, 4);
        assert!(hydro.chi2_per_dof.unwrap() < 4.0);
        let free_slope = fit_finite_box_free_slope(&pts, 625.0).unwrap();
        assert_within(&free_slope, &[1.5, s], 4.0, seed);
        let exp = fit_saturating_exponential_fixed(&pts, 900.0).unwrap();
        assert!(exp.chi2_per_dof.unwrap() > 10.0 * hydro.chi2_per_dof.unwrap().max(0.1));
    }

    #[test]
    fn error_bar_rule_leaves_out_or_goes_unweighted() {
        let mut pts: Vec<FitPoint> = nus(0.1, 0.5, 6)
            .into_iter()
            .map(|x| FitPoint::new(x, 1.0 + 2.0 * x, Some(0.01)))
            .collect();
        pts[2].sigma = None;
        let line = |p: &[FitPoint]| fit_linear("a + b x", &["a", "b"], p, |x| vec![1.0, x]);
        let fit = line(&pts).unwrap();
        assert_eq!((fit.points, fit.unweighted_points_left_out), (5, 1));
        assert!(fit.weighted && fit.notes[0].contains("left out"));

        let bare: Vec<FitPoint> = pts
            .iter()
            .zip([0.0, 0.01, -0.01, 0.0, 0.02, -0.02])
            .map(|(p, e)| FitPoint::new(p.x, p.y + e, None))
            .collect();
        let fit = line(&bare).unwrap();
        assert!(!fit.weighted && fit.chi2.is_none() && fit.parameters[1].stderr.unwrap() > 0.0);
        assert!(fit.notes.iter().any(|n| n.contains("unweighted")));

        assert!(matches!(
            fit_cubic(&pts[..3]),
            Err(FitError::TooFewPoints { needed: 4, .. })
        ));
        let mut with_nan = pts.clone();
        with_nan[0].y = f64::NAN;
        let fit = line(&with_nan).unwrap();
        assert_eq!(fit.points, 4);
        assert!(fit.notes.iter().any(|n| n.contains("without a value")));
        let same_x = vec![FitPoint::new(0.3, 1.0, Some(0.1)); 5];
        assert!(matches!(line(&same_x), Err(FitError::Singular { .. })));
    }
}
