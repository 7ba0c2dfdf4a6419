//! The notes that come with a result whenever a number could be read with more confidence than
//! it deserves: a coefficient without a plateau (no value) or of a solid, a window reaching past
//! the lags with data, a slope resting on too few lags, a coefficient without an error bar, a
//! negative transport coefficient. Each coefficient's own record of the convergence rule is in
//! its `convergence.notes`. They go into [`Analysis::notes`] (JSON `notes`) and the table.
//! D's own window notes ([`Analysis::diffusion_window_notes`]) follow from fields already in the
//! JSON and stay apart.

use crate::convergence::Status;
use crate::report::{Analysis, Coefficient};
use crate::transport::Transport;

/// The fewest lags a slope fit should rest on; a coefficient fitted over fewer gets a note. The
/// automatic windows span a factor of 4 in lag and hold 8 or more lags (multiple-tau spacing);
/// 3 or 4 lags are a window squeezed down to a few grid intervals.
pub const MIN_FIT_LAGS: usize = 5;

/// The notes that follow from a result alone (recomputed after [`combine`](fn@crate::combine)):
/// for the headline coefficients and every other entry of the dt scan, slopes over fewer than
/// [`MIN_FIT_LAGS`] lags, windows reaching past the lags with data (from the curves, when
/// present), missing error bars, negative values; and a missing error bar of Z.
pub(crate) fn result_notes(a: &Analysis) -> Vec<String> {
    let mut notes = Vec::new();
    coefficient_notes(a, None, a.coefficients.iter(), &mut notes);
    for e in &a.dt_scan {
        // the headline Δt and mode are in the scan too, with the same coefficients
        if (e.dt_abs - a.dt_abs).abs() <= 1e-12 * a.dt_abs && e.mode == a.mode {
            continue;
        }
        // Δt in t_E is a quotient (0.09999999999999999 for 0.1): 12 digits say which it is
        let dt_te: f64 = format!("{:.12e}", e.dt_te).parse().unwrap_or(e.dt_te);
        let at = format!(
            " at dt = {} t_E ({})",
            helfand_engine::text::shortest(dt_te),
            e.mode.name()
        );
        coefficient_notes(a, Some(&at), e.coefficients.iter(), &mut notes);
    }
    let p = &a.pressure;
    if p.z_stderr.is_none() || p.z_from_collision_rate_stderr.is_none() {
        notes.push(format!(
            "note: Z has no error bar: its blocking error needs at least 32 blocks of one t_E, \
             and the run has {:.1} t_E",
            a.duration_te
        ));
    }
    notes
}

/// The notes of one set of coefficients; `at` names a scan entry (`None`: the headline).
fn coefficient_notes<'a>(
    a: &Analysis,
    at: Option<&str>,
    coefficients: impl Iterator<Item = (Transport, &'a Coefficient)>,
    notes: &mut Vec<String>,
) {
    let at_text = at.unwrap_or("");
    // coefficients sharing a window share its lags: one note for all of them
    let mut few: Vec<(usize, [f64; 2], Vec<&str>)> = Vec::new();
    let mut short: Vec<(f64, [f64; 2], Vec<&str>)> = Vec::new();
    let mut no_error_bar = Vec::new();
    let mut others = Vec::new();
    for (t, c) in coefficients {
        let label = t.label();
        match c.status {
            Status::NoPlateau => {
                let bound = match (c.convergence.lower_bound, c.convergence.upper_bound) {
                    (Some(l), _) => format!("; the slope still rises: {label} >= {l:.5} (2 sigma)"),
                    (_, Some(u)) => format!("; the slope still falls: {label} <= {u:.5} (2 sigma)"),
                    _ => String::new(),
                };
                others.push(format!(
                    "note: {label}{at_text}: no plateau up to {:.1} t_E, no value{bound}",
                    c.convergence.largest_lag_te
                ));
                continue;
            }
            Status::Solid => {
                others.push(format!(
                    "note: {label}{at_text}: solid, no diffusion (MSD bounded by {:.4} sigma^2, growth {:.2}x over the last factor 16 in lag)",
                    c.convergence.msd_bound.unwrap_or(f64::NAN),
                    c.convergence.msd_growth.unwrap_or(f64::NAN)
                ));
                continue;
            }
            _ => {}
        }
        let to = c.fit_window_te[1];
        if c.fit_lags < MIN_FIT_LAGS {
            match few
                .iter_mut()
                .find(|(m, w, _)| *m == c.fit_lags && *w == c.fit_window_te)
            {
                Some((_, _, labels)) => labels.push(label),
                None => few.push((c.fit_lags, c.fit_window_te, vec![label])),
            }
        }
        if at.is_none() {
            if let Some(last) = last_lag_with_data(a, t) {
                if last < to * (1.0 - 1e-9) {
                    match short
                        .iter_mut()
                        .find(|(l, w, _)| *l == last && *w == c.fit_window_te)
                    {
                        Some((_, _, labels)) => labels.push(label),
                        None => short.push((last, c.fit_window_te, vec![label])),
                    }
                }
            }
        }
        if c.stderr.is_none() {
            no_error_bar.push(label);
        }
        if c.value < 0.0 {
            let sigmas = match c.stderr {
                Some(se) if se > 0.0 => format!(", {:.1} standard errors below 0", -c.value / se),
                _ => String::new(),
            };
            others.push(format!(
                "note: {label}{at_text} = {:.5} is negative, which a transport coefficient cannot \
                 be: its slope is noise{sigmas}",
                c.value
            ));
        }
    }
    let f1 = |x: f64| helfand_engine::text::fixed(x, 1);
    for (m, [from, to], labels) in few {
        let (from, to) = (f1(from), f1(to));
        notes.push(format!(
            "note: {}{at_text} rest{} on {m} lag(s) in the fit window {from}:{to} t_E \
             (fewer than {MIN_FIT_LAGS}): a slope through so few points says little; use a \
             smaller dt or a wider window",
            labels.join(", "),
            if labels.len() == 1 { "s" } else { "" }
        ));
    }
    for (last, [from, to], labels) in short {
        let (from, to, last) = (f1(from), f1(to), f1(last));
        notes.push(format!(
            "note: the fit window {from}:{to} t_E of {} reaches past the longest lag with \
             data ({last} t_E; --max-lag or the recording's length): fitted over \
             {from}:{last} t_E only",
            labels.join(", ")
        ));
    }
    if !no_error_bar.is_empty() {
        let why = if a.trajectories == 1 {
            "the jackknife over time blocks has no value: the recording holds too few blocks, or \
             leaving one out leaves fewer than 3 lags in the window (only a few time origins \
             reach its longest lags); use a longer recording, a shorter window or a smaller dt"
        } else {
            "the spread over the trajectories is not finite"
        };
        notes.push(format!(
            "note: {}{at_text} {} no error bar: {why}",
            no_error_bar.join(", "),
            if no_error_bar.len() == 1 {
                "has"
            } else {
                "have"
            }
        ));
    }
    notes.extend(others);
}

/// The longest lag in t_E of the headline curve of `t` (`None` without curves).
fn last_lag_with_data(a: &Analysis, t: Transport) -> Option<f64> {
    a.curves
        .iter()
        .find(|c| {
            c.coefficient == t
                && match t {
                    Transport::Diffusion => (c.dt_te - a.diffusion_dt_te).abs() <= 1e-9 * c.dt_te,
                    _ => (c.dt_te - a.dt_te).abs() <= 1e-9 * a.dt_te && c.mode == a.mode,
                }
        })
        .and_then(|c| c.lag_te.last().copied())
}

/// The notes of a combination: every input's own window notes (those not recomputed from its
/// result), once each, then the notes of the combined result.
pub(crate) fn combined_notes(inputs: &[Analysis], combined: &Analysis) -> Vec<String> {
    let mut notes: Vec<String> = Vec::new();
    for a in inputs {
        let derived = result_notes(a);
        for n in &a.notes {
            if !derived.contains(n) && !notes.contains(n) {
                notes.push(n.clone());
            }
        }
    }
    notes.extend(result_notes(combined));
    notes
}
