//! Enskog theory for elastic hard disks (d = 2, first Sonine approximation), in reduced units
//! σ = m = k_BT = 1. Formulas and the Eq. (36) erratum follow the project's `docs/physics-notes.md`.
//!
//! This lives in the engine crate (not the analysis crate, as ARCHITECTURE.md explains) because the
//! simulator reports Enskog predictions beside its online measurements and the recording stores
//! them in the run description; all three layers need the same pure functions.

use std::f64::consts::PI;

/// Close packing of disks, ν_max = π/(2√3).
pub const NU_MAX: f64 = PI / (2.0 * 1.732_050_807_568_877_2);
/// Largest packing fraction a square lattice can hold, π/4.
pub const NU_SQUARE_MAX: f64 = PI / 4.0;

/// Number density n = 4ν/π (σ = 1).
pub fn number_density(nu: f64) -> f64 {
    4.0 * nu / PI
}

/// Henderson's contact value g₂(σ) = (1 − 7ν/16)/(1 − ν)².
pub fn g2_henderson(nu: f64) -> f64 {
    (1.0 - 7.0 * nu / 16.0) / ((1.0 - nu) * (1.0 - nu))
}

/// Parameters of Luding's global contact value g₂ᴸ (paper Eqs. 34–36).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LudingParams {
    /// Crossover density ν_c of the merging function.
    pub nu_c: f64,
    /// Width m₀ of the merging function.
    pub m0: f64,
}

impl Default for LudingParams {
    fn default() -> Self {
        LudingParams {
            nu_c: 0.70,
            m0: 0.0111,
        }
    }
}

/// Non-ideal part 2ν g of the dense (free-volume) pressure, with the erratum applied:
/// P_dense = 2ν_max/(ν_max − ν) · h(ν_max − ν) − 1, h(x) = 1 − 0.04x + 3.25x³.
pub fn p_dense(nu: f64) -> f64 {
    let x = NU_MAX - nu;
    2.0 * NU_MAX / x * (1.0 - 0.04 * x + 3.25 * x * x * x) - 1.0
}

/// Luding's g₂ᴸ = g₂ + m(ν)[P_dense/(2ν) − g₂], m(ν) = 1/(1 + exp(−(ν − ν_c)/m₀)).
pub fn g2_luding(nu: f64, params: LudingParams) -> f64 {
    let g2 = g2_henderson(nu);
    let merge = 1.0 / (1.0 + (-(nu - params.nu_c) / params.m0).exp());
    g2 + merge * (p_dense(nu) / (2.0 * nu) - g2)
}

/// Enskog predictions for a given contact value, reduced units. Serialized as the `enskog`
/// object of a recording's run description (`recordings/FORMAT.md`); the packing fraction is not
/// repeated here, every holder knows it (the run description has `nu` beside `enskog`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Enskog {
    /// The contact value the predictions were computed with.
    pub g2: f64,
    /// Compressibility factor Z = P/(n k_BT) = 1 + 2ν g₂.
    pub z: f64,
    /// Collision frequency per disk ω_E = 2√π n σ g₂ √(k_BT/m).
    pub collision_rate_per_disk: f64,
    /// Mean free time t_E = 1/ω_E.
    pub mean_free_time: f64,
    /// Self-diffusion coefficient D_E = √(k_BT/(π m)) / (2 n σ g₂) (first Sonine approximation;
    /// `docs/physics-notes.md`).
    pub diffusion: f64,
    /// Shear viscosity η_E = η₀ [1/g₂ + 2ν + (1 + 8/π) g₂ ν²], η₀ = √(m k_BT/π)/(2σ).
    pub shear_viscosity: f64,
    /// Bulk viscosity ζ_E = (8 ν² g₂/(π σ)) √(m k_BT/π).
    pub bulk_viscosity: f64,
    /// Heat conductivity λ_E = λ₀ [1/g₂ + 3ν + (9/4 + 4/π) ν² g₂], λ₀ = (2 k_B/σ) √(k_BT/(π m)).
    pub heat_conductivity: f64,
}

impl Enskog {
    /// Predictions with Henderson's g₂.
    pub fn henderson(nu: f64) -> Self {
        Self::with_g2(nu, g2_henderson(nu))
    }

    /// Predictions with Luding's g₂ᴸ.
    pub fn luding(nu: f64, params: LudingParams) -> Self {
        Self::with_g2(nu, g2_luding(nu, params))
    }

    /// Predictions for an arbitrary contact value g₂.
    pub fn with_g2(nu: f64, g2: f64) -> Self {
        let n = number_density(nu);
        let rate = 2.0 * PI.sqrt() * n * g2;
        let inv_sqrt_pi = 1.0 / PI.sqrt();
        let eta0 = 0.5 * inv_sqrt_pi;
        let lambda0 = 2.0 * inv_sqrt_pi;
        Enskog {
            g2,
            z: 1.0 + 2.0 * nu * g2,
            collision_rate_per_disk: rate,
            mean_free_time: 1.0 / rate,
            diffusion: inv_sqrt_pi / (2.0 * n * g2),
            shear_viscosity: eta0 * (1.0 / g2 + 2.0 * nu + (1.0 + 8.0 / PI) * g2 * nu * nu),
            bulk_viscosity: 8.0 * nu * nu * g2 / PI * inv_sqrt_pi,
            heat_conductivity: lambda0
                * (1.0 / g2 + 3.0 * nu + (9.0 / 4.0 + 4.0 / PI) * nu * nu * g2),
        }
    }
}

/// The exact equilibrium relation Z − 1 = (√π/4) ω σ √(m/k_BT), solved for Z.
pub fn z_from_collision_rate(collision_rate_per_disk: f64, temperature: f64) -> f64 {
    1.0 + PI.sqrt() / 4.0 * collision_rate_per_disk / temperature.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_pressure_matches_free_volume_values_of_the_notes() {
        // docs/physics-notes.md: 1 + P_dense ≈ 11.63 at ν = 0.75 and ≈ 16.96 at ν = 0.80.
        assert!(
            (1.0 + p_dense(0.75) - 11.63).abs() < 0.01,
            "{}",
            p_dense(0.75)
        );
        assert!(
            (1.0 + p_dense(0.80) - 16.96).abs() < 0.01,
            "{}",
            p_dense(0.80)
        );
    }

    #[test]
    fn luding_contact_value_merges_henderson_into_dense_branch() {
        let p = LudingParams::default();
        // far below ν_c the merging function vanishes
        assert!((g2_luding(0.3, p) - g2_henderson(0.3)).abs() < 1e-12);
        // far above it (m(0.85) = 1 − 1.4e-6), 1 + 2ν g₂ᴸ is the dense pressure
        let nu = 0.85;
        let z = 1.0 + 2.0 * nu * g2_luding(nu, p);
        assert!((z / (1.0 + p_dense(nu)) - 1.0).abs() < 1e-5, "{z}");
    }

    #[test]
    fn henderson_values_at_half_packing() {
        let e = Enskog::henderson(0.5);
        assert!((e.g2 - 3.125).abs() < 1e-12);
        assert!((e.z - 4.125).abs() < 1e-12);
        // ω_E = 2√π n g₂ with n = 2/π
        let expected = 2.0 * PI.sqrt() * (2.0 / PI) * 3.125;
        assert!((e.collision_rate_per_disk - expected).abs() < 1e-12);
        // dilute limit of the Z/ω identity is consistent with Enskog's own ω_E
        assert!((z_from_collision_rate(e.collision_rate_per_disk, 1.0) - e.z).abs() < 1e-12);
    }
}
