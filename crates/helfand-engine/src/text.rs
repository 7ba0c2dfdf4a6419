//! Numbers in messages: a user's 1e300 is echoed as `1e300`, not as 301 digits.

/// `x` as `{}` prints it in the ordinary range, in exponent form (`{:e}`) at or beyond 1e6 or
/// below 1e-4 in magnitude (1e-9, 0.05, 37, 1e7).
pub fn shortest(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// `x` with `decimals` digits after the point (`{:.N}`), in exponent form with as many at or
/// beyond 1e6 in magnitude (`{:.Ne}`), where the fixed form would print every integer digit.
pub fn fixed(x: f64, decimals: usize) -> String {
    if x.is_finite() && x.abs() >= 1e6 {
        format!("{x:.decimals$e}")
    } else {
        format!("{x:.decimals$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_and_tiny_numbers_stay_short() {
        assert_eq!(shortest(1e300), "1e300");
        assert_eq!(shortest(-1e-300), "-1e-300");
        assert_eq!(shortest(0.05), "0.05");
        assert_eq!(shortest(37.0), "37");
        assert_eq!(shortest(0.0), "0");
        assert_eq!(shortest(f64::INFINITY), "inf");
        assert_eq!(fixed(1e300, 1), "1.0e300");
        assert_eq!(fixed(12.345, 1), "12.3");
        assert_eq!(fixed(-2.5e7, 4), "-2.5000e7");
        assert!(fixed(1e-300, 1).len() < 8);
    }
}
