//! Offline Einstein–Helfand analysis of recorded hard-disk collisions: self-diffusion D, shear
//! viscosity η, bulk viscosity ζ, heat conductivity λ and the compressibility factor Z, each
//! transport coefficient split into kinetic–kinetic, collisional–collisional and cross parts, for
//! any measurement interval Δt chosen after the run. The physics is never re-run: the replay needs
//! only a first [`Snapshot`](helfand_engine::Snapshot) and the [`Collision`](helfand_engine::Collision)
//! records that follow it.
//!
//! Straight from a running engine, with a [`ReplayObserver`]:
//!
//! ```
//! use helfand_analysis::{AnalysisOptions, ReplayObserver, Transport};
//! use helfand_engine::{run, Lattice, Measure, RunPlan, Simulation, SystemConfig};
//! let config = SystemConfig { n: 100, nu: 0.3, lattice: Lattice::Square, seed: 1, cells: None };
//! let mut sim = Simulation::new(&config)?;
//! let plan = RunPlan { equilibrate_collisions: 2000, measure: Measure::Collisions(100_000), sample_dt: None };
//! let options = AnalysisOptions { fit_window_te: Some([2.0, 8.0]), ..AnalysisOptions::default() };
//! let mut observer = ReplayObserver::new(options);
//! run(&mut sim, &plan, &mut observer)?;
//! let a = observer.into_result()?;
//! let eta = a.coefficient(Transport::ShearViscosity);
//! assert!((eta.kinetic + eta.collisional + eta.cross - eta.value).abs() < 1e-9 * eta.value.abs());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Feeding it from a recording
//!
//! A recording holds what the replay needs: the snapshot at the start of the measurement phase
//! and every collision after it (index ≥ `snapshot.collisions`), then the recording's end time.
//! Here a short engine run stands in for two recordings. From files, the snapshot and the
//! collisions come from `helfand_record::Recording::measurement_stream()` (its `snapshot()`, its
//! `.collisions()` with event indices checked, its `end_time()`; this crate does not depend on
//! `helfand-record`, the binary's `analyse` joins the two):
//!
//! ```
//! use helfand_analysis::{combine, write_curves_csv, AnalysisOptions, Replay, Transport};
//! use helfand_engine::{run, Lattice, Measure, MeasurementTape, RunPlan, Simulation, SystemConfig};
//!
//! let options = AnalysisOptions { fit_window_te: Some([1.0, 4.0]), ..AnalysisOptions::default() };
//! let mut per_recording = Vec::new();
//! for seed in [1, 2] {
//!     let config = SystemConfig { n: 64, nu: 0.3, lattice: Lattice::Square, seed, cells: None };
//!     let plan = RunPlan { equilibrate_collisions: 1000, measure: Measure::Collisions(20_000), sample_dt: None };
//!     let mut tape = MeasurementTape::new(); // what a recording of the measurement phase keeps
//!     run(&mut Simulation::new(&config)?, &plan, &mut tape)?;
//!
//!     let mut replay = Replay::new(tape.start.as_ref().unwrap(), &options)?; // N, ν, box from it
//!     for c in &tape.collisions {
//!         replay.push(c)?;
//!     }
//!     per_recording.push(replay.finish(tape.end.unwrap())?); // the recording's end time
//! }
//! let all = combine(&per_recording)?; // K trajectories: mean ± standard error over them
//! assert_eq!(all.trajectories, 2);
//! let d = all.coefficient(Transport::Diffusion);
//! assert!(d.value > 0.0 && d.stderr.is_some());
//! let table = all.table(); // or serde_json (clear `curves` if not wanted)
//! assert!(Transport::ALL.iter().all(|t| table.contains(t.label())));
//! let mut csv = Vec::new();
//! write_curves_csv(&all, &mut csv)?; // ⟨ΔG²⟩(lag) of every coefficient and part
//! assert!(String::from_utf8(csv)?.starts_with("coefficient,dt,mode,lag,"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `--dt X` is `Interval::EnskogTimes(X)`, `--dt-abs X` `Interval::Absolute(X)`, `--mode` parses
//! into [`KineticMode`], `--dt-scan` fills `dt_scan`, `--fit-window A:B` sets `fit_window_te`,
//! `--fit-window-diffusion` `diffusion_fit_window_te`, `--max-lag` `max_lag_te` (options in t_E
//! end in `_te`; the CLI's defaults are [`AnalysisOptions::default`]'s).
//! Later snapshots of the same recording can be checked with [`Replay::deviation_from`].
//!
//! # Coefficients as data
//!
//! Results are keyed by [`Transport`] ([`Analysis::coefficients`], [`ScanEntry::coefficients`],
//! [`Curve::coefficient`]); each knows its Helfand components (or D's positions), prefactor,
//! Enskog value, JSON key and table label, and the report, [`combine`], [`Analysis::table`] and
//! [`write_curves_csv`] iterate over [`Transport::ALL`]. To add a coefficient built from the
//! existing components: add a variant to `Transport`, list it in `Transport::ALL` and give its
//! descriptor arm in `Transport::descriptor` (`transport.rs`, one file; a new kind of prefactor
//! is a `Prefactor` variant there too); the JSON gains its key, the table a row, the dt scan a
//! column (if it comes from the Helfand moments), the CSV its curves. A coefficient that needs a
//! new Helfand component also adds it to `helfand_engine::moments` (a `Component` with its
//! kinetic rate and its jump read off the collision's virial tensor; `layout.rs` aliases the
//! index) and its Enskog value to `helfand_engine::theory::Enskog` if it has one.
//!
//! # Structure of configurations
//!
//! [`analyse_structure`] takes one configuration (positions folded into the box, the box) and
//! gives per-disk ψ₆, Ψ₆, the |ψ₆| histogram, the 6-fold fraction and g(r), g₆(r);
//! [`ConfigurationReplay`] gives the configurations at increasing times from a snapshot and the
//! collisions after it (free flight, the physics is not re-run), so a recording's stream or an
//! engine's [`MeasurementTape`](helfand_engine::MeasurementTape) feeds it alike:
//!
//! ```
//! use helfand_analysis::{analyse_structure, ConfigurationReplay, StructureError, StructureOptions};
//! use helfand_engine::{run, Lattice, Measure, MeasurementTape, RunPlan, Simulation, SystemConfig};
//! let config = SystemConfig { n: 100, nu: 0.5, lattice: Lattice::Square, seed: 4, cells: None };
//! let plan = RunPlan { equilibrate_collisions: 2000, measure: Measure::Collisions(5000), sample_dt: None };
//! let mut tape = MeasurementTape::new();
//! run(&mut Simulation::new(&config)?, &plan, &mut tape)?;
//! let start = tape.start.as_ref().unwrap();
//! let mut replay = ConfigurationReplay::new(start)?;
//! let mut collisions = tape.collisions.iter().cloned().map(Ok::<_, StructureError>);
//! let state = replay.snapshot_at(start.time + 1.0, &mut collisions)?;
//! let s = analyse_structure(&state.positions, state.box_size, &StructureOptions::default())?;
//! assert!(s.global_psi6 < 0.5 && (s.mean_coordination - 6.0).abs() < 1e-9);
//! let (r_peak, _) = s.pair_correlation.first_peak().unwrap();
//! assert!(r_peak >= 1.0); // no disk closer than contact
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! * Neighbours: disks whose Voronoi cells share an edge of nonzero length in the periodic
//!   configuration. Triangulated (`spade`) with every periodic image within
//!   [`NEIGHBOUR_MARGIN_SPACINGS`] mean spacings √(A/N) of the box; a disk's bonds are read off
//!   its original vertex, each bond vector pointing to the image it joins (minimum image across
//!   the seam). The margin is doubled (up to a whole box) until the bond relation is symmetric.
//!   A Delaunay edge whose two triangles have the same circumcentre (Voronoi edge shorter than
//!   [`DEGENERATE_VORONOI_EDGE`] spacings: four co-circular disks, as in a perfect square
//!   lattice) is not a bond, so a square lattice has 4 neighbours and ψ₆ = 0.
//! * ψ₆(i) = (1/n_b) Σ exp(6iθ_b), θ_b the bond angle; Ψ₆ = |(1/N) Σ_i ψ₆(i)|; the histogram
//!   bins |ψ₆| in equal bins over [0, 1].
//! * g(r): unordered minimum-image pairs per bin of width Δr from r = 0 to min(L_x, L_y)/2,
//!   divided by the ideal-gas count N ρ' π (r₊² − r₋²)/2 with ρ' = (N − 1)/A (so an uncorrelated
//!   configuration gives 1 exactly on average). g₆(r) = mean of Re ψ₆(i) ψ₆*(j) over the pairs in
//!   the bin (0 in an empty bin; the `pairs` count tells): 1 in a perfect crystal.
//! * Contact value g(σ⁺) ([`PairCorrelation::contact_value`]): the least-squares quadratic in
//!   r − σ through the bins with centres in (σ, σ + [`CONTACT_FIT_WIDTH`]], at r = σ; averaged
//!   over configurations ([`PairCorrelation::mean`]) it matches g₂ of Z − 1 = 2ν g₂ within 1 %
//!   in the tests (ν = 0.5, N = 4096, Δr = 0.01 σ).
//!
//! # Fits across states
//!
//! [`fit`] holds the weighted least-squares fits of coefficients against ν or N (the paper's
//! Eq. 32 cubic, the Eq. 33 pole, the Fig. 8 exponential, D(N) as the paper's exponential and
//! as the finite-box hydrodynamic form), with standard errors and χ²/dof; pure numerics.
//!
//! # Conventions (reduced units σ = m = k_BT = 1, d = 2; the project's `docs/physics-notes.md`)
//!
//! * Every Helfand moment G is the sum of a kinetic part G_K (free flight; rate dG_K/dt constant
//!   between collisions) and a collisional part G_C (the jump at each collision), built from the
//!   velocities and the recorded minimum-image contact vector r_ij (from j to i) and δv_i only,
//!   so periodic images never enter. Per component:
//!
//!   | component | rate dG_K/dt | jump at a collision |
//!   |---|---|---|
//!   | shear xy | Σ v_x v_y | (x_ij δv_y + y_ij δv_x)/2 |
//!   | shear (xx−yy)/2 | Σ (v_x² − v_y²)/2 | (x_ij δv_x − y_ij δv_y)/2 |
//!   | bulk (trace/2) | Σ \|v\|²/2 | r_ij·δv_i / 2 |
//!   | heat x, y | Σ v_x e_i, Σ v_y e_i | x_ij δe_i, y_ij δe_i |
//!
//!   The xy jump is written symmetrically (δv ∥ r_ij makes both halves equal); this keeps the
//!   x ↔ y mirror of a recording an exact symmetry of the analysis.
//! * Transport coefficients are slopes of the mean-square increment over a lag window:
//!   η and ζ: slope/(2 V k_BT); λ: slope/(2 V k_BT²); D: slope/(2d) of the per-disk MSD of
//!   unfolded positions. k_BT = E_kin/N of the recording (not E_kin/(N − 1): an O(1/N)
//!   convention shared with the engine); Enskog values scale with √(k_BT).
//! * η averages the mean-square increments of its two independent components, λ those of x and y
//!   (never the moments themselves).
//! * The split: with ΔG = ΔG_K + ΔG_C over a lag, ⟨ΔG²⟩ = ⟨ΔG_K²⟩ + ⟨ΔG_C²⟩ + 2⟨ΔG_K ΔG_C⟩; each
//!   term is fitted separately over the same window, so `kinetic + collisional + cross = value`
//!   to round-off (the fit is linear).
//! * Grid: moments are sampled at t₀ + mΔt (t₀ the snapshot's time). A grid point sees every
//!   collision at or before its time, so a window starting at a collision time starts with the
//!   post-collision rates. `exact` kinetic increments integrate the piecewise-constant rate
//!   between collisions; `sampled` ones are the rate at the window start × Δt. The collisional
//!   moment is the same in both modes. D always uses exact positions (lazily advanced, O(1) per
//!   collision, O(N) per D grid point of interval `diffusion_dt_te`).
//! * Time origins: multiple-tau accumulation (lags Δt·1..P, then every 2Δt up to 2PΔt, every
//!   4Δt …; see `multitau.rs`): every grid point is an origin at the short lags, and an origin at
//!   lag τ is never farther than τ/(P/2) from the next. Memory O(P log(max_lag_te · t_E/Δt)), independent
//!   of the recording length.
//! * Fit window: `fit_window_te` A:B in t_E (all coefficients, status `fixed_window`),
//!   `diffusion_fit_window_te` (D alone, overriding it), or the **convergence rule**
//!   ([`convergence`], one rule for D, η, ζ, λ and their parts): candidate windows [a, 4a],
//!   a = 5 t_E·√2^k, up to min(duration/10, longest lag); the plateau starts at the earliest
//!   window whose local slope agrees with every later one (each difference over its jackknife or
//!   trajectory standard error within Student's t at a family-wise 5 %, Bonferroni over the m
//!   later windows), with ≥ 3 windows from it, and not before the finite-box cut-off 3 τ_box when the run
//!   reaches it (τ_box = 1/(k²(D_E + η_E/(mn))), k = 2π/L, [`box_relaxation_time`]: in 2D the
//!   t⁻¹ tails raise every Helfand slope like ln t until the box cuts them off); the window
//!   systematic (half the range of the plateau's slopes no more than twice as noisy) is added
//!   to the error bar. Without a plateau the status is `no_plateau`, the value NaN (JSON
//!   `null`) with a 2σ bound; D of a solid (MSD growing less than 2-fold over a factor 16 in
//!   lag) is `solid`. [`Coefficient::measured`] reads a value only where there is one. With a
//!   user's window the rule's choice is reported beside it (`convergence.automatic`). D's
//!   slopes over the two halves of its window ([`SlopeHalves`]) are reported too. Every
//!   correlator's lags reach the rule's box cut-off windows, 24–34 τ_box on its grid
//!   ([`plateau_reach_te`], [`plateau_max_lag`]) whatever `max_lag_te` is.
//!   Ordinary least squares over the lags inside (denser at short lags, where the increments
//!   are less noisy). [`Analysis::notes`] says when a coefficient has no value, when a window
//!   reaches past the lags with data, when a slope rests on fewer than [`MIN_FIT_LAGS`] lags,
//!   why a value has no error bar, and that a negative coefficient is noise.
//! * Errors: within a recording, the jackknife over 16–32 time blocks (every sum is kept per
//!   block of the window's end point); over trajectories, [`combine`] gives the standard deviation
//!   of the per-trajectory values / √K. Z's error is the Flyvbjerg–Petersen blocking error over
//!   blocks of one t_E, as in the engine's online measurement.
//!
//! # Where this differs from the paper's printed equations
//!
//! * **Eq. (11)** (kinetic increment = rate at window start × Δt) is the `sampled` mode. It is
//!   exact only when no collision falls strictly inside a grid window; otherwise each collision at
//!   t_c in [t_m, t_m + Δt] adds an error Δ(rate)·(t_m + Δt − t_c). That is the Δt sensitivity of
//!   the paper's Fig. 7. The default `exact` mode has no Δt dependence beyond the lag grid.
//! * **Eq. (17)** carries the 3D longitudinal combination ζ + 4η/3 for one diagonal component.
//!   We use the trace (P_xx + P_yy)/2, which gives ζ alone in 2D (one diagonal component would
//!   give ζ + η). Its kinetic rate Σ|v|²/2 is the conserved kinetic energy, so in 2D the kinetic
//!   and cross parts of ζ vanish identically and ζ is purely collisional. The mean increment
//!   (the p V t term) is removed per lag: ⟨ΔG²⟩ − ⟨ΔG⟩² (likewise for each part).
//! * **Eqs. (29)–(31)** average the x and y heat moments (and Eq. 29 has a sign error, ẋe − ẏe):
//!   averaging the moments halves the variance and so halves λ. We compute ⟨ΔG_x²⟩ and ⟨ΔG_y²⟩
//!   separately and average them. The enthalpy term drops out only with zero total momentum,
//!   which the engine guarantees; the analysis reports the final momentum.
//! * **Eq. (36)** (Luding's P_dense) is used with the erratum of the notes (ν_max, "− 1"), via
//!   `helfand_engine::theory::g2_luding`; ν_c and m₀ are settable in [`AnalysisOptions::luding`].
//! * **Eq. (3) and Sec. III A** (D as the slope of a linear MSD, tails negligible): in 2D the
//!   MSD slope keeps growing like ln t until the periodic box cuts the velocity tail off, as
//!   mode-coupling theory predicts (VALIDATION.md: its finite-box estimate reproduces our plateaus
//!   to 0.6–2 % for N = 169–2401 at ν = 0.3). D is therefore fitted over the plateau window, from
//!   3 box relaxation times on, and depends on N like ln N. Our D/D_E is ≈ 10–14 % below the
//!   paper's Table I fits at ν = 0.3 for every N; the cause is not known (VALIDATION.md).
//! * **Eqs. (8)–(10)** carry m² with G = Σ ẋ y; our moments include the mass (m = 1), so the
//!   prefactor is 1/(2 V k_BT).

#![deny(missing_docs)]

#[cfg(test)]
mod chance;
mod combine;
pub mod convergence;
pub mod eos;
mod error;
pub mod fit;
pub mod greenkubo;
mod layout;
mod multitau;
mod notes;
mod observer;
mod options;
pub mod ordering;
mod replay;
mod report;
mod stats;
mod structure;
mod transport;
mod window;

pub use combine::{combine, write_curves_csv};
pub use convergence::{plateau_reach_te, Convergence, LocalSlope, Status};
pub use error::AnalysisError;
pub use greenkubo::{GreenKubo, GreenKuboCoefficient, GreenKuboOptions, VacfTail};
pub use notes::MIN_FIT_LAGS;
pub use observer::ReplayObserver;
pub use options::{AnalysisOptions, Interval, KineticMode, DIFFUSION_DT_TE};
pub use replay::{analyse, Replay, MIN_DT_TE};
pub use report::{Analysis, Coefficient, Curve, Pressure, ScanEntry, SlopeHalves};
pub use structure::{
    analyse_structure, delaunay_neighbours, orientational_order, pair_correlation, psi6,
    psi6_colour, psi6_hue_brightness, Bond, ConfigurationReplay, OrientationalOrder,
    PairCorrelation, Structure, StructureError, StructureOptions, CONTACT_FIT_WIDTH,
    DEGENERATE_VORONOI_EDGE, NEIGHBOUR_MARGIN_SPACINGS,
};
pub use transport::{ByTransport, Components, Transport};
pub use window::{
    box_relaxation_time, diffusion_max_lag, diffusion_plateau_window, plateau_max_lag,
    AUTO_FIT_DIFFUSION_BOX_TIMES, AUTO_FIT_FROM, AUTO_FIT_FROM_DIFFUSION, AUTO_FIT_RUN_FRACTION,
    AUTO_FIT_TO,
};
