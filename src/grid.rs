//! Parsing the grid of a sweep from the command line: `--nu 0.1,0.2` or `--nu A:B:STEP`,
//! `--n 169,625`. Every error is one line naming what is wrong.

/// Most grid points one list may hold (a typo such as `0.05:0.74:0.0001` is refused, not run).
pub const MAX_GRID_POINTS: usize = 1000;

/// Packing fractions as written: a comma list `0.1,0.3,0.5` or an inclusive range `A:B:STEP`
/// (A, A+STEP, … up to B within round-off; each value rounded to 10 decimals so that
/// `0.1:0.3:0.1` gives 0.3, not 0.30000000000000004). Sorted ascending; duplicates, values
/// ≤ 0 or ≥ 1 and non-numbers are refused.
pub fn parse_nu_list(s: &str) -> Result<Vec<f64>, String> {
    let s = s.trim();
    if s.is_empty() {
        return Err("--nu is empty (give a list 0.1,0.3 or a range A:B:STEP)".into());
    }
    let number = |part: &str| -> Result<f64, String> {
        let x: f64 = part
            .trim()
            .parse()
            .map_err(|_| format!("--nu: '{}' is not a number", part.trim()))?;
        if !x.is_finite() {
            return Err(format!("--nu: '{}' is not a finite number", part.trim()));
        }
        Ok(x)
    };
    let mut values = if s.contains(':') {
        let parts: Vec<&str> = s.split(':').collect();
        let [a, b, step] = parts[..] else {
            return Err(format!(
                "--nu: '{s}' is not a range A:B:STEP (three numbers separated by ':')"
            ));
        };
        let (a, b, step) = (number(a)?, number(b)?, number(step)?);
        if step <= 0.0 {
            return Err(format!("--nu: the step of '{s}' must be > 0"));
        }
        if b < a {
            return Err(format!("--nu: the range '{s}' ends below its start"));
        }
        let count = ((b - a) / step + 1e-9).floor() + 1.0;
        if count > MAX_GRID_POINTS as f64 {
            return Err(format!(
                "--nu: '{s}' has {count} points, more than {MAX_GRID_POINTS}"
            ));
        }
        (0..count as usize)
            .map(|k| round10(a + k as f64 * step))
            .collect::<Vec<_>>()
    } else {
        s.split(',').map(number).collect::<Result<Vec<_>, _>>()?
    };
    check_sorted_unique(&mut values, "--nu")?;
    if let Some(bad) = values.iter().find(|&&x| x <= 0.0 || x >= 1.0) {
        return Err(format!("--nu: {bad} is not a packing fraction in (0, 1)"));
    }
    if values.len() > MAX_GRID_POINTS {
        return Err(format!("--nu: more than {MAX_GRID_POINTS} values"));
    }
    Ok(values)
}

/// Disk numbers as a comma list `169,625`; sorted ascending; each a whole number ≥ 2.
pub fn parse_n_list(s: &str) -> Result<Vec<usize>, String> {
    let s = s.trim();
    if s.is_empty() {
        return Err("--n is empty (give a list such as 169,625)".into());
    }
    let mut values = s
        .split(',')
        .map(|part| {
            let part = part.trim();
            match part.parse::<usize>() {
                Ok(n) if n >= 2 => Ok(n),
                Ok(n) => Err(format!("--n: {n} disks is too few (need at least 2)")),
                Err(_) => Err(format!("--n: '{part}' is not a whole number of disks")),
            }
        })
        .collect::<Result<Vec<usize>, String>>()?;
    if values.len() > MAX_GRID_POINTS {
        return Err(format!("--n: more than {MAX_GRID_POINTS} values"));
    }
    values.sort_unstable();
    if let Some(w) = values.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("--n: {} is listed twice", w[0]));
    }
    Ok(values)
}

fn round10(x: f64) -> f64 {
    format!("{x:.10}")
        .parse()
        .expect("a formatted number parses")
}

fn check_sorted_unique(values: &mut [f64], flag: &str) -> Result<(), String> {
    values.sort_by(f64::total_cmp);
    if let Some(w) = values.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("{flag}: {} is listed twice", w[0]));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_inclusive_and_free_of_round_off() {
        assert_eq!(parse_nu_list("0.1:0.3:0.1").unwrap(), vec![0.1, 0.2, 0.3]);
        assert_eq!(
            parse_nu_list("0.05:0.74:0.05").unwrap().last(),
            Some(&0.7),
            "0.75 is past the end"
        );
        assert_eq!(parse_nu_list("0.5,0.1").unwrap(), vec![0.1, 0.5]);
        assert_eq!(parse_n_list("625, 169").unwrap(), vec![169, 625]);
    }

    #[test]
    fn bad_lists_are_one_line_errors() {
        for (bad, word) in [
            ("", "empty"),
            ("0.1,abc", "'abc' is not a number"),
            ("0.1:0.5", "not a range"),
            ("0.5:0.1:0.1", "ends below"),
            ("0.1:0.5:0", "step"),
            ("0.1:0.5:-1", "step"),
            ("0.1,0.1", "twice"),
            ("1.2", "(0, 1)"),
            ("0,0.3", "(0, 1)"),
            ("0.0001:0.9:0.0001", "more than"),
            ("nan", "finite"),
        ] {
            let e = parse_nu_list(bad).unwrap_err();
            assert!(e.contains(word) && !e.contains('\n'), "{bad:?}: {e}");
        }
        for (bad, word) in [
            ("", "empty"),
            ("1", "too few"),
            ("169,x", "'x'"),
            ("-5", "'-5'"),
            ("169,169", "twice"),
            ("1.5", "'1.5'"),
        ] {
            let e = parse_n_list(bad).unwrap_err();
            assert!(e.contains(word) && !e.contains('\n'), "{bad:?}: {e}");
        }
    }
}
