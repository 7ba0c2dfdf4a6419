//! Several recordings as independent trajectories: mean ± standard error over them, and a CSV
//! writer for the curves.

use crate::convergence::{
    decide, Convergence, Decision, SlopeTable, Spread, Status, SOLID_LAG_RATIO, SOLID_MSD_GROWTH,
};
use crate::error::AnalysisError;
use crate::report::{
    assemble, beside_user_window, clear_value, Analysis, Coefficient, Curve, Pressure, ScanEntry,
    SlopeHalves,
};
use crate::transport::{ByTransport, Components, Transport};
use crate::window::{AUTO_FIT_DIFFUSION_BOX_TIMES, AUTO_FIT_FROM_DIFFUSION, AUTO_FIT_RUN_FRACTION};
use std::io::{self, Write};

/// Mean and standard error of the mean (None with fewer than 2 values).
fn mean_se(v: &[f64]) -> (f64, Option<f64>) {
    let k = v.len() as f64;
    let mean = v.iter().sum::<f64>() / k;
    if v.len() < 2 {
        return (mean, None);
    }
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1.0);
    (mean, Some((var / k).sqrt()))
}

/// The old combination: every value the mean over trajectories (a user's window, or results
/// written before the convergence rule).
fn mean_coefficient(cs: &[&Coefficient]) -> ([f64; 4], [Option<f64>; 4]) {
    let get = |f: fn(&Coefficient) -> f64| mean_se(&cs.iter().map(|c| f(c)).collect::<Vec<_>>());
    let parts = [
        get(|c| c.value),
        get(|c| c.kinetic),
        get(|c| c.collisional),
        get(|c| c.cross),
    ];
    (parts.map(|p| p.0), parts.map(|p| p.1))
}

/// The convergence rule again, on the candidate windows all trajectories share, with the
/// standard errors over trajectories (the window's slope per trajectory is one sample).
fn combined_decision(t: Transport, cs: &[&Coefficient]) -> Decision {
    let first = &cs[0].convergence;
    let common = (0..first.windows.len())
        .take_while(|&k| {
            cs.iter().all(|c| {
                c.convergence
                    .windows
                    .get(k)
                    .is_some_and(|w| w.window_te == first.windows[k].window_te)
            })
        })
        .count();
    let replicates: Vec<Vec<[f64; 4]>> = cs
        .iter()
        .map(|c| {
            c.convergence.windows[..common]
                .iter()
                .map(|w| w.parts())
                .collect()
        })
        .collect();
    let center = (0..common)
        .map(|k| {
            let mut m = [0.0; 4];
            for r in &replicates {
                for p in 0..4 {
                    m[p] += r[k][p] / cs.len() as f64;
                }
            }
            m
        })
        .collect();
    // the lags inside a window are the same in every trajectory that filled it; the fewest
    // counts (a shorter recording's)
    let lags = (0..common)
        .map(|k| {
            cs.iter()
                .map(|c| c.convergence.windows[k].lags)
                .collect::<Option<Vec<usize>>>()
                .and_then(|m| m.into_iter().min())
        })
        .collect();
    let table = SlopeTable {
        windows_te: first.windows[..common]
            .iter()
            .map(|w| w.window_te)
            .collect(),
        lags,
        center,
        replicates,
        spread: Spread::Independent,
    };
    let b_max = cs
        .iter()
        .map(|c| c.convergence.largest_lag_te)
        .fold(f64::INFINITY, f64::min);
    decide(&table, t.label(), first.box_cutoff_te, b_max)
}

fn combine_coefficient(t: Transport, cs: &[&Coefficient]) -> Coefficient {
    let first = cs[0];
    let enskog = (first.enskog, first.enskog_luding);
    // recordings of different lengths may differ in their windows: report the envelope
    let envelope = |w: fn(&Coefficient) -> [f64; 2]| {
        [
            cs.iter().map(|c| w(c)[0]).fold(f64::INFINITY, f64::min),
            cs.iter().map(|c| w(c)[1]).fold(f64::NEG_INFINITY, f64::max),
        ]
    };
    // a user's window, or an old file: the same window in every trajectory (or the envelope)
    let fit_lags = cs.iter().map(|c| c.fit_lags).min().unwrap_or(0);
    if cs.iter().any(|c| c.status == Status::NotChecked) {
        let (v, se) = mean_coefficient(cs);
        return assemble(
            Status::NotChecked,
            v,
            se,
            enskog,
            Some(envelope(|c| c.fit_window_te)),
            fit_lags,
            Convergence::default(),
        );
    }
    let d = combined_decision(t, cs);
    let mut c = if cs.iter().all(|c| c.status == Status::FixedWindow) {
        let (v, se) = mean_coefficient(cs);
        let w = envelope(|c| c.fit_window_te);
        let conv = beside_user_window(t, w, d);
        assemble(Status::FixedWindow, v, se, enskog, Some(w), fit_lags, conv)
    } else {
        // the combined window's own lags, not the trajectories' windows' (each may have had
        // none where the combination has a plateau); files without the count: as before
        let window_lags = d
            .convergence
            .plateau_from
            .and_then(|k| d.convergence.windows[k].lags)
            .unwrap_or(fit_lags);
        assemble(
            d.status,
            d.value,
            d.stderr,
            enskog,
            d.window_te,
            window_lags,
            d.convergence,
        )
    };
    // D of a solid: the mean MSD growth over trajectories decides
    let growth: Vec<f64> = cs.iter().filter_map(|c| c.convergence.msd_growth).collect();
    if growth.len() == cs.len() && !growth.is_empty() {
        let g = mean_se(&growth).0;
        let bound = cs
            .iter()
            .filter_map(|c| c.convergence.msd_bound)
            .fold(0.0, f64::max);
        c.convergence.msd_growth = Some(g);
        c.convergence.msd_bound = Some(bound);
        if g < SOLID_MSD_GROWTH {
            c.convergence.notes.push(format!(
                "{}: solid, no diffusion: the MSD grows by a factor {g:.2} (mean over {} trajectories) over the last factor {SOLID_LAG_RATIO} in lag; MSD <= {bound:.4} sigma^2",
                t.label(),
                cs.len()
            ));
            if c.status != Status::FixedWindow {
                c.status = Status::Solid;
                clear_value(&mut c);
            }
        }
    }
    c
}

/// Every coefficient of the first set, combined over all sets (each must hold it).
fn combine_coefficients(
    sets: &[&ByTransport<Coefficient>],
) -> Result<ByTransport<Coefficient>, AnalysisError> {
    sets[0]
        .iter()
        .map(|(t, _)| {
            let cs = sets
                .iter()
                .map(|s| s.get(t))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| {
                    AnalysisError::Combine(format!("a trajectory has no {t} coefficient"))
                })?;
            Ok((t, combine_coefficient(t, &cs)))
        })
        .collect::<Result<Vec<(Transport, Coefficient)>, _>>()
        .map(|v| v.into_iter().collect())
}

/// The mean of every per-component value of the first set over all sets (each must hold it).
fn combine_components(sets: &[&Components]) -> Result<Components, AnalysisError> {
    let mut out = Components::default();
    for (key, _) in sets[0].iter() {
        let vals = sets
            .iter()
            .map(|c| c.get(key))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| {
                AnalysisError::Combine(format!("a trajectory has no {key} component"))
            })?;
        out.push(key, mean_se(&vals).0);
    }
    Ok(out)
}

/// Means of both halves, and the standard error over trajectories of their difference.
fn combine_halves(hs: &[Option<&SlopeHalves>]) -> Option<SlopeHalves> {
    let hs: Vec<&SlopeHalves> = hs.iter().copied().collect::<Option<_>>()?;
    let split = hs[0].split_te;
    if hs.iter().any(|h| (h.split_te - split).abs() > 1e-9 * split) {
        return None;
    }
    let (first, _) = mean_se(&hs.iter().map(|h| h.first).collect::<Vec<_>>());
    let (second, _) = mean_se(&hs.iter().map(|h| h.second).collect::<Vec<_>>());
    let (_, difference_stderr) =
        mean_se(&hs.iter().map(|h| h.second - h.first).collect::<Vec<_>>());
    Some(SlopeHalves {
        split_te: split,
        first,
        second,
        difference_stderr,
    })
}

/// Averages curves lag by lag over the lags they all have: a shorter recording fills fewer of
/// the long lags, and its lags are a prefix of a longer one's.
fn combine_curves(cs: &[&Curve]) -> Result<Curve, AnalysisError> {
    let first = cs[0];
    let k = cs.len() as f64;
    let len = cs.iter().map(|c| c.lag_abs.len()).min().unwrap_or(0);
    for c in cs {
        if c.lag_abs[..len]
            .iter()
            .zip(&first.lag_abs[..len])
            .any(|(a, b)| (a - b).abs() > 1e-9 * b.abs())
        {
            return Err(AnalysisError::Combine(format!(
                "curves of {} (dt {} t_E, {}) have different lags",
                first.coefficient,
                first.dt_te,
                first.mode.name()
            )));
        }
    }
    let avg = |f: fn(&Curve) -> &Vec<f64>| -> Vec<f64> {
        (0..len)
            .map(|i| cs.iter().map(|c| f(c)[i]).sum::<f64>() / k)
            .collect()
    };
    Ok(Curve {
        coefficient: first.coefficient,
        dt_te: first.dt_te,
        mode: first.mode,
        lag_te: first.lag_te[..len].to_vec(),
        lag_abs: first.lag_abs[..len].to_vec(),
        origins: (0..len)
            .map(|i| cs.iter().map(|c| c.origins[i]).sum())
            .collect(),
        total: avg(|c| &c.total),
        // the spread of the trajectories' curves at each lag: the band of the figures
        total_stderr: (0..len)
            .map(|i| mean_se(&cs.iter().map(|c| c.total[i]).collect::<Vec<_>>()).1)
            .collect::<Option<Vec<f64>>>()
            .unwrap_or_default(),
        kinetic: avg(|c| &c.kinetic),
        collisional: avg(|c| &c.collisional),
        cross: avg(|c| &c.cross),
        prefactor: first.prefactor,
    })
}

/// Combines analyses of independent trajectories of the same system (same N and ν, same Δt,
/// mode and scan): every value is the mean over trajectories and every standard error the
/// standard deviation over trajectories / √K. Curves are averaged lag by lag over the lags all
/// trajectories filled; when recordings of different lengths were fitted over different
/// automatic windows, the window reported is their envelope [min A, max B]. One analysis is
/// returned unchanged (its errors are the within-recording jackknife errors).
pub fn combine(analyses: &[Analysis]) -> Result<Analysis, AnalysisError> {
    let Some(first) = analyses.first() else {
        return Err(AnalysisError::Combine("no analyses".into()));
    };
    if analyses.len() == 1 && first.trajectories == 1 {
        return Ok(first.clone());
    }
    for a in analyses {
        let same = a.n == first.n
            && (a.nu - first.nu).abs() <= 1e-9 * first.nu
            && (a.dt_abs - first.dt_abs).abs() <= 1e-9 * first.dt_abs
            && a.mode == first.mode
            && a.box_size
                .iter()
                .zip(first.box_size)
                .all(|(x, y)| (x - y).abs() <= 1e-9 * y)
            && a.dt_scan.len() == first.dt_scan.len()
            && a.curves.len() == first.curves.len();
        if !same {
            return Err(AnalysisError::Combine(format!(
                "trajectories differ: N {} vs {}, nu {} vs {}, box {:?} vs {:?}, dt {} vs {}, mode {} vs {}, or different scans",
                a.n,
                first.n,
                a.nu,
                first.nu,
                a.box_size,
                first.box_size,
                a.dt_abs,
                first.dt_abs,
                a.mode.name(),
                first.mode.name()
            )));
        }
    }
    let vals = |f: fn(&Analysis) -> f64| analyses.iter().map(f).collect::<Vec<_>>();
    let mean = |f: fn(&Analysis) -> f64| mean_se(&vals(f)).0;
    let mean3 = |f: fn(&Analysis) -> [f64; 3]| {
        let mut m = [0.0; 3];
        for a in analyses {
            for (x, y) in m.iter_mut().zip(f(a)) {
                *x += y / analyses.len() as f64;
            }
        }
        m
    };
    let (z, z_stderr) = mean_se(&vals(|a| a.pressure.z));
    let (zc, zc_stderr) = mean_se(&vals(|a| a.pressure.z_from_collision_rate));
    let p0 = &first.pressure;
    let pressure = Pressure {
        z,
        z_stderr,
        z_enskog: p0.z_enskog,
        ratio_enskog: z / p0.z_enskog,
        z_enskog_luding: p0.z_enskog_luding,
        ratio_enskog_luding: z / p0.z_enskog_luding,
        z_from_collision_rate: zc,
        z_from_collision_rate_stderr: zc_stderr,
        collision_rate_per_disk: mean(|a| a.pressure.collision_rate_per_disk),
        tensor: mean3(|a| a.pressure.tensor),
        tensor_kinetic: mean3(|a| a.pressure.tensor_kinetic),
        tensor_collisional: mean3(|a| a.pressure.tensor_collisional),
    };
    let mut dt_scan = Vec::new();
    for (e, e0) in first.dt_scan.iter().enumerate() {
        let entries: Vec<&ScanEntry> = analyses.iter().map(|a| &a.dt_scan[e]).collect();
        dt_scan.push(ScanEntry {
            dt_te: e0.dt_te,
            dt_abs: e0.dt_abs,
            mode: e0.mode,
            time_origins: entries.iter().map(|s| s.time_origins).sum(),
            coefficients: combine_coefficients(
                &entries.iter().map(|s| &s.coefficients).collect::<Vec<_>>(),
            )?,
        });
    }
    let mut curves = Vec::new();
    for c in 0..first.curves.len() {
        curves.push(combine_curves(
            &analyses.iter().map(|a| &a.curves[c]).collect::<Vec<_>>(),
        )?);
    }
    let n_traj: usize = analyses.iter().map(|a| a.trajectories).sum();
    let mut combined = Analysis {
        n: first.n,
        nu: mean(|a| a.nu),
        box_size: first.box_size,
        temperature: mean(|a| a.temperature),
        mean_free_time: first.mean_free_time,
        duration: mean(|a| a.duration),
        duration_te: mean(|a| a.duration_te),
        collisions: analyses.iter().map(|a| a.collisions).sum(),
        dt_te: first.dt_te,
        dt_abs: first.dt_abs,
        mode: first.mode,
        trajectories: n_traj,
        time_origins: analyses.iter().map(|a| a.time_origins).sum(),
        diffusion_dt_te: first.diffusion_dt_te,
        box_relaxation_time_te: first.box_relaxation_time_te,
        diffusion_plateau_window_te: first.diffusion_plateau_window_te,
        diffusion_halves: combine_halves(
            &analyses
                .iter()
                .map(|a| a.diffusion_halves.as_ref())
                .collect::<Vec<_>>(),
        ),
        momentum: [mean(|a| a.momentum[0]), mean(|a| a.momentum[1])],
        coefficients: combine_coefficients(
            &analyses.iter().map(|a| &a.coefficients).collect::<Vec<_>>(),
        )?,
        pressure,
        components: combine_components(
            &analyses.iter().map(|a| &a.components).collect::<Vec<_>>(),
        )?,
        dt_scan,
        notes: Vec::new(),
        green_kubo: None,
        curves,
    };
    if let Some(gs) = analyses
        .iter()
        .map(|a| a.green_kubo.as_ref())
        .collect::<Option<Vec<_>>>()
    {
        combined.green_kubo = Some(crate::greenkubo::combine(
            &gs,
            &combined.coefficients,
            combined.n,
            combined.box_size[0] * combined.box_size[1],
            combined.box_relaxation_time_te,
            combined.mean_free_time,
        ));
    }
    combined.notes = crate::notes::combined_notes(analyses, &combined);
    Ok(combined)
}

/// Writes every curve as CSV rows `coefficient,dt,mode,lag,lag_abs,origins,total,kinetic,
/// collisional,cross,scaled_enskog,local_slope_enskog` (lag and dt in t_E; cross = 2⟨ΔG_K ΔG_C⟩;
/// total = the sum of the parts). `scaled_enskog` = prefactor · total / (Enskog value · t_E), whose
/// slope against `lag` is the coefficient over its Enskog value (Henderson g₂) — the paper's
/// Fig. 1 for D, up to its factor 2d = 4; `local_slope_enskog` is that slope between this lag and
/// the previous one (empty on a curve's first row), to see where a curve turns linear.
pub fn write_curves_csv(analysis: &Analysis, mut out: impl Write) -> io::Result<()> {
    writeln!(
        out,
        "coefficient,dt,mode,lag,lag_abs,origins,total,kinetic,collisional,cross,scaled_enskog,local_slope_enskog"
    )?;
    for c in &analysis.curves {
        let enskog = analysis
            .coefficient_of(c)
            .ok_or_else(|| {
                io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("the analysis has no {} for its curve", c.coefficient),
                )
            })?
            .enskog;
        let scaled = |i: usize| c.prefactor * c.total[i] / (enskog * analysis.mean_free_time);
        for i in 0..c.lag_te.len() {
            let local = if i == 0 {
                String::new()
            } else {
                format!(
                    "{:e}",
                    (scaled(i) - scaled(i - 1)) / (c.lag_te[i] - c.lag_te[i - 1])
                )
            };
            writeln!(
                out,
                "{},{},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{}",
                c.coefficient,
                c.dt_te,
                c.mode.name(),
                c.lag_te[i],
                c.lag_abs[i],
                c.origins[i],
                c.total[i],
                c.kinetic[i],
                c.collisional[i],
                c.cross[i],
                scaled(i),
                local
            )?;
        }
    }
    // Green–Kubo running integrals, as rows of the same columns: `total` etc. are I(lag) in
    // coefficient units, `scaled_enskog` I/Enskog, `origins` and `local_slope_enskog` empty
    if let Some(g) = &analysis.green_kubo {
        for (t, c) in g.coefficients.iter() {
            let enskog = analysis.coefficients.get(t).map_or(f64::NAN, |c| c.enskog);
            let (dt, mode) = match t {
                Transport::Diffusion => (g.velocity_dt_te, "exact"),
                _ => (g.dt_te, "exact"),
            };
            for i in 0..c.lag_te.len() {
                writeln!(
                    out,
                    "green_kubo_{},{},{},{},{},,{:e},{:e},{:e},{:e},{:e},",
                    t,
                    dt,
                    mode,
                    c.lag_te[i],
                    c.lag_te[i] * analysis.mean_free_time,
                    c.running[i],
                    c.running_kinetic[i],
                    c.running_collisional[i],
                    c.running_cross[i],
                    c.running[i] / enskog
                )?;
            }
        }
    }
    Ok(())
}

fn pm(x: f64, se: Option<f64>) -> String {
    match se {
        Some(s) => format!("{x:.5} ± {s:.5}"),
        None => format!("{x:.5}"),
    }
}

impl Analysis {
    /// The headline coefficient a curve belongs to; `None` only for an analysis that lacks it
    /// (every analysis this crate makes has all of [`Transport::ALL`]).
    pub fn coefficient_of(&self, curve: &Curve) -> Option<&Coefficient> {
        self.coefficients.get(curve.coefficient)
    }

    /// The headline value of `transport` (panics only for an analysis that lacks it, see
    /// [`Analysis::coefficient_of`]).
    pub fn coefficient(&self, transport: Transport) -> &Coefficient {
        &self.coefficients[transport]
    }

    /// Warnings about D's fit window, one line each:
    /// * the window starts before D's finite-box plateau
    ///   ([`diffusion_plateau_window`](crate::diffusion_plateau_window)): in a fluid the 2D velocity
    ///   tail still raises the MSD slope there, so D is biased (low);
    /// * the slopes over the two halves of the window ([`SlopeHalves`]) differ by more than 3
    ///   standard errors and 2 %: no linear regime in the window (e.g. caging near
    ///   crystallization), D is not converged.
    pub fn diffusion_window_notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        let [a, b] = self.coefficient(Transport::Diffusion).fit_window_te;
        let [pa, pb] = self.diffusion_plateau_window_te;
        // windows are printed to 0.1 t_E; compare with the same slack
        if a < pa - 0.05 {
            notes.push(format!(
                "note: D's window starts at {a:.1} t_E, before its finite-box plateau ({pa:.1}:{pb:.1} t_E, \
                 from max({:.0} t_E, {:.0} box relaxation times of {:.1} t_E)): D is biased there; the \
                 convergence rule reaches the box cut-off in recordings of at least {:.0} t_E each",
                AUTO_FIT_FROM_DIFFUSION,
                AUTO_FIT_DIFFUSION_BOX_TIMES,
                self.box_relaxation_time_te,
                crate::convergence::plateau_reach_te(self.box_relaxation_time_te)
                    / AUTO_FIT_RUN_FRACTION
            ));
        }
        // a D without a value (no plateau, solid) has no window whose halves could be compared
        let has_window = a.is_finite() && b.is_finite();
        if let Some(h) = self.diffusion_halves.as_ref().filter(|_| has_window) {
            let d = h.second - h.first;
            let mean = 0.5 * (h.first + h.second);
            if let Some(se) = h.difference_stderr {
                if d.abs() > 3.0 * se && d.abs() > 0.02 * mean.abs() {
                    notes.push(format!(
                        "note: D's MSD slope differs between the halves of its window ({:.5} over \
                         {a:.1}:{:.1} t_E, {:.5} over {:.1}:{b:.1} t_E; {:.1} standard errors apart): \
                         no linear regime there, D is not converged",
                        h.first,
                        h.split_te,
                        h.second,
                        h.split_te,
                        d.abs() / se
                    ));
                }
            }
        }
        notes
    }

    /// A readable plain-text report: one row per coefficient with its error, Enskog ratios
    /// (Henderson and Luding g₂), parts and fit window, then Z, then the notes of
    /// [`Analysis::diffusion_window_notes`] and [`Analysis::notes`], then the dt scan if any.
    pub fn table(&self) -> String {
        let mut s = format!(
            "N = {}, nu = {:.6}, {} trajectory(ies), {:.0} t_E each (t_E = {:.6}), dt = {} t_E ({}), {} time origins\n",
            self.n,
            self.nu,
            self.trajectories,
            self.duration_te,
            self.mean_free_time,
            helfand_engine::text::shortest(self.dt_te),
            self.mode.name(),
            self.time_origins
        );
        s += &format!(
            "{:<8} {:>22} {:>18} {:>9} {:>11} {:>11} {:>11} {:>13}\n",
            "", "value", "/Enskog", "/Luding", "kinetic", "collisional", "cross", "window (t_E)"
        );
        for (t, c) in self.coefficients.iter() {
            if c.measured().is_none() {
                let what = match c.status {
                    Status::Solid => format!(
                        "solid: no diffusion (MSD <= {:.4} sigma^2, growth {:.2}x over the last factor 16 in lag)",
                        c.convergence.msd_bound.unwrap_or(f64::NAN),
                        c.convergence.msd_growth.unwrap_or(f64::NAN)
                    ),
                    _ => format!(
                        "no plateau up to {:.1} t_E{}",
                        c.convergence.largest_lag_te,
                        match (c.convergence.lower_bound, c.convergence.upper_bound) {
                            (Some(l), _) => format!(": {} >= {l:.5} ({:.4} Enskog, 2 sigma)", t.label(), l / c.enskog),
                            (_, Some(u)) => format!(": {} <= {u:.5} ({:.4} Enskog, 2 sigma)", t.label(), u / c.enskog),
                            _ => String::new(),
                        }
                    ),
                };
                s += &format!("{:<8} {what}\n", t.label());
                continue;
            }
            s += &format!(
                "{:<8} {:>22} {:>18} {:>9.4} {:>11.5} {:>11.5} {:>11.5} {:>13}\n",
                t.label(),
                pm(c.value, c.stderr),
                match c.ratio_enskog_stderr {
                    Some(e) => format!("{:.4} ± {:.4}", c.ratio_enskog, e),
                    None => format!("{:.4}", c.ratio_enskog),
                },
                c.ratio_enskog_luding,
                c.kinetic,
                c.collisional,
                c.cross,
                format!(
                    "{}:{}",
                    helfand_engine::text::fixed(c.fit_window_te[0], 1),
                    helfand_engine::text::fixed(c.fit_window_te[1], 1)
                )
            );
            if let Some(auto) = &c.convergence.automatic {
                s += &format!(
                    "{:<8} automatic: {}\n",
                    "",
                    crate::report::automatic_text(
                        auto.status,
                        auto.fit_window_te,
                        auto.value,
                        auto.stderr,
                        &c.convergence
                    )
                );
            }
        }
        let p = &self.pressure;
        s += &format!(
            "{:<8} {:>22} {:>18.4} {:>9.4}   (from collision rate: {})\n",
            "Z",
            pm(p.z, p.z_stderr),
            p.ratio_enskog,
            p.ratio_enskog_luding,
            pm(p.z_from_collision_rate, p.z_from_collision_rate_stderr)
        );
        if let Some(g) = &self.green_kubo {
            s += &format!(
                "Green-Kubo (fluxes binned on {} t_E, velocities on {} t_E), mean of the running integral over the Helfand window:\n",
                g.dt_te, g.velocity_dt_te
            );
            for (t, c) in g.coefficients.iter() {
                s += &match (c.value, c.window_te) {
                    (Some(v), Some(w)) => format!(
                        "{:<8} GK {} over {:.1}:{:.1} t_E vs Helfand {} ({}): {}\n",
                        t.label(),
                        pm(v, c.stderr),
                        w[0],
                        w[1],
                        pm(c.helfand.unwrap_or(f64::NAN), c.helfand_stderr),
                        c.helfand_source,
                        c.difference_sigmas
                            .map_or("no error bar".to_string(), |z| format!("{z:+.2} sigma"))
                    ),
                    _ => format!(
                        "{:<8} GK not compared: the Helfand value has no window, or it lies beyond the GK lags ({:.0} t_E)\n",
                        t.label(),
                        c.lag_te.last().copied().unwrap_or(0.0)
                    ),
                };
            }
            if let Some(tail) = &g.vacf_tail {
                s += &format!(
                    "VACF tail t*C(t)/C(0) over {:.1}:{:.1} t_E: {} vs mode coupling 1/(8 pi n (D + eta/n)) = {:.5}: ratio {} ({})\n",
                    tail.window_te[0],
                    tail.window_te[1],
                    pm(tail.amplitude, tail.amplitude_stderr),
                    tail.mode_coupling,
                    pm(tail.ratio, tail.ratio_stderr),
                    tail.note
                );
            }
        }
        for note in self.diffusion_window_notes().iter().chain(&self.notes) {
            s += note;
            s.push('\n');
        }
        if !self.dt_scan.is_empty() {
            s += "\ndt scan (ratios to Enskog, Henderson g2; D and Z do not depend on dt or the mode):\n";
            let columns: Vec<Transport> = Transport::ALL
                .into_iter()
                .filter(|t| t.from_helfand_moments())
                .collect();
            s += &format!("{:>8} {:>8}", "dt(t_E)", "mode");
            for t in &columns {
                let l = t.label();
                s += &format!(" {:>18}", format!("{l}/{l}_E"));
            }
            s.push('\n');
            for e in &self.dt_scan {
                s += &format!(
                    "{:>8} {:>8}",
                    helfand_engine::text::shortest(e.dt_te),
                    e.mode.name()
                );
                for &t in &columns {
                    let r = match e.coefficients.get(t) {
                        Some(c) => match c.ratio_enskog_stderr {
                            Some(x) => format!("{:.4} ± {:.4}", c.ratio_enskog, x),
                            None => format!("{:.4}", c.ratio_enskog),
                        },
                        None => "-".to_string(),
                    };
                    s += &format!(" {r:>18}");
                }
                s.push('\n');
            }
        }
        s
    }
}
