//! Every number of the paper that REPRODUCTION.md compares with, in one table, each with where
//! it is printed (García-Rojo, Luding & Brey 2006, the project's transcription in
//! `/work/shared/paper`; the notes are `docs/physics-notes.md`).

/// A printed number: value, its uncertainty (`None` when the paper gives none), the half unit of
/// its last printed digit (the rounding of a number printed without an uncertainty, taken as
/// its standard error by the verdicts) and where it is.
#[derive(Debug, Clone, Copy)]
pub struct Printed {
    pub value: f64,
    pub stderr: Option<f64>,
    pub rounding: f64,
    pub source: &'static str,
}

impl Printed {
    /// The uncertainty the verdicts use: the printed one, else the rounding.
    pub fn uncertainty(&self) -> f64 {
        self.stderr.unwrap_or(self.rounding)
    }
}

const fn printed(value: f64, stderr: Option<f64>, rounding: f64, source: &'static str) -> Printed {
    Printed {
        value,
        stderr,
        rounding,
        source,
    }
}

/// Table I (Eq. 32 fit of D/D_E over 0 < ν ≤ 0.5): N and [a, b, c, d]. "The error of the fitting
/// for each value is of the order of the last figure given" (Table I caption), so the stderr
/// taken is one unit of the last printed digit.
pub const TABLE_I: [(usize, [f64; 4], [f64; 4]); 4] = [
    (
        169,
        [1.0207, 0.0433, 8.629, -11.43],
        [1e-4, 1e-4, 1e-3, 1e-2],
    ),
    (
        625,
        [1.0299, 0.3367, 9.775, -12.39],
        [1e-4, 1e-4, 1e-3, 1e-2],
    ),
    (
        1024,
        [1.0259, 0.4683, 10.711, -13.48],
        [1e-4, 1e-4, 1e-3, 1e-2],
    ),
    (
        2401,
        [1.0287, 0.5971, 11.930, -14.75],
        [1e-4, 1e-4, 1e-3, 1e-2],
    ),
];
/// Where Table I is printed.
pub const TABLE_I_SOURCE: &str = "Table I (Sec. III A, Eq. 32)";

/// Eq. 33: η/η_E − 1 = c (ν_η − ν)⁻¹, "with c = 0.037 ± 0.001, and ν_η = 0.71 ± 0.01"
/// (Sec. III B, text after Eq. 33; N ≥ 625, Fig. 6).
pub const POLE_C: Printed = printed(0.037, Some(0.001), 0.0005, "Eq. 33, Sec. III B");
pub const POLE_NU_ETA: Printed = printed(0.71, Some(0.01), 0.005, "Eq. 33, Sec. III B");

/// Fig. 8 caption: "λ_kin/λ_col ≈ 45 · e^(−ν/0.083)" for N = 2401; no uncertainty printed.
pub const HEAT_RATIO_A: Printed = printed(45.0, None, 0.5, "Fig. 8 caption (N = 2401)");
pub const HEAT_RATIO_B: Printed = printed(0.083, None, 0.0005, "Fig. 8 caption (N = 2401)");
/// The N the paper's Fig. 8 fit is for.
pub const HEAT_RATIO_N: usize = 2401;
/// Sec. II C: kinetic and collisional parts of λ "are equal for ν ≈ 0.30".
pub const HEAT_PARTS_EQUAL_NU: Printed =
    printed(0.30, None, 0.005, "Sec. II C (text before Fig. 1)");

/// Sec. III A (Fig. 4): at ν = 0.5 "D_∞ − D₀ exp(−N/N₀), with N₀ = 900"; no uncertainty printed.
/// Rounding: "900" read as two significant digits (± 5), the most the printed number supports.
pub const SIZE_N0: Printed = printed(900.0, None, 5.0, "Sec. III A, Fig. 4");

/// Fig. 2 caption: "D_sim ≅ D_E for ν = 0.69".
pub const DIFFUSION_CROSSING_NU: Printed = printed(0.69, None, 0.005, "Fig. 2 caption");

/// Sec. III D (Fig. 9): λ/λ_E "exhibits a maximum around ν ≃ 0.55".
pub const HEAT_MAXIMUM_NU: Printed = printed(0.55, None, 0.005, "Sec. III D, Fig. 9");

/// Sec. III D (Fig. 9): "the discrepancies with the Enskog predictions are not large (they remain
/// of the order of 10%)": the largest |λ/λ_E − 1| below the transition, taken as 0.10 with half
/// of it, 0.05, as the uncertainty of "of the order of" (Fig. 10's line is at 0.15).
pub const HEAT_DEVIATION: Printed = printed(0.10, None, 0.05, "Sec. III D, Fig. 9");

/// Sec. III D (Fig. 9): "no systematic dependence of the results on the number of particles
/// used is observed": a slope of λ/λ_E against ln N of 0.
pub const HEAT_SIZE_SLOPE: Printed = printed(0.0, Some(0.0), 0.0, "Sec. III D, Fig. 9");

/// Sec. IV A: the influence of the t⁻¹ tails on the observed D "remains negligible over a time
/// scale going well into the time scale of the t⁻¹ tails": the MSD slope early in the linear
/// regime equals the plateau's (a ratio of 1).
pub const TAILS_NEGLIGIBLE: Printed = printed(1.0, Some(0.0), 0.0, "Sec. IV A");

/// Accurate fluid-branch pressures Z = P/(n k_BT) (physics notes, "Accurate pressure
/// references"; not from the paper): ν and Z, uncertainty one unit of the last printed digit.
pub const PRESSURE_REFERENCES: [(f64, f64, f64); 6] = [
    (0.10, 1.2361, 1e-4),
    (0.20, 1.5704, 1e-4),
    (0.30, 2.0633, 1e-4),
    (0.40, 2.8293, 1e-4),
    (0.50, 4.106, 1e-3),
    (0.60, 6.45, 1e-2),
];
pub const PRESSURE_SOURCE: &str = "docs/physics-notes.md, \"Pressure references\"";
