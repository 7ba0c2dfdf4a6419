//! The few distribution functions the convergence rule needs (Student's t for its family-wise
//! stability test; Fisher's F for the Hotelling alternative measured in `chance.rs`), from the
//! regularized incomplete beta function (Numerical Recipes' continued fraction, modified Lentz).

/// ln Γ(x), Lanczos (g = 7, n = 9), |error| < 1e-13 for x > 0.
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The continued fraction of the incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < tiny { tiny } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < tiny { tiny } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularized incomplete beta function I_x(a, b).
pub(crate) fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_cf(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(|T| > t) for Student's t with `dof` degrees of freedom.
pub(crate) fn student_two_sided(t: f64, dof: f64) -> f64 {
    incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t))
}

/// P(F > f) for Fisher's F(d1, d2) (the Hotelling test measured beside the rule).
#[cfg(test)]
pub(crate) fn fisher_upper(f: f64, d1: f64, d2: f64) -> f64 {
    incomplete_beta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f))
}

/// The x > 0 with `upper(x)` = p, for a decreasing `upper`, by bisection.
pub(crate) fn quantile(p: f64, upper: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while upper(hi) > p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if upper(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The two-sided critical value of Student's t with `dof` degrees of freedom at level `alpha`:
/// P(|T| > t) = alpha.
pub(crate) fn student_critical(alpha: f64, dof: f64) -> f64 {
    quantile(alpha, |t| student_two_sided(t, dof))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against printed tables (Abramowitz & Stegun 26.7, 26.6).
    #[test]
    fn special_functions_match_tables() {
        // Student's t: t_9(0.975) = 2.2622, t_23(0.975) = 2.0687; F(2, 8; 0.95) = 4.4590
        let t9 = student_critical(0.05, 9.0);
        assert!((t9 - 2.262_157).abs() < 1e-5, "{t9}");
        let t23 = student_critical(0.05, 23.0);
        assert!((t23 - 2.068_658).abs() < 1e-5, "{t23}");
        // Bonferroni over 2 and 4 comparisons at 5 %: t_9(0.9875) = 2.6850, t_23(0.99375) = 2.7097
        let b9 = student_critical(0.025, 9.0);
        assert!((b9 - 2.685_011).abs() < 1e-5, "{b9}");
        let b23 = student_critical(0.0125, 23.0);
        assert!((b23 - 2.709_720).abs() < 1e-5, "{b23}");
        assert!((student_critical(0.05, 1.0) - 12.706_205).abs() < 1e-4);
        let f = quantile(0.05, |f| fisher_upper(f, 2.0, 8.0));
        assert!((f - 4.458_970).abs() < 1e-5, "{f}");
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }
}
