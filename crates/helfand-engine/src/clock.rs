//! One clock for a run: N, the box, ν, k_BT and the Enskog mean free time t_E, from a
//! configuration or from a snapshot, and the one "t_E or absolute" time ([`Interval`]). Every
//! conversion between the two goes through here, so a time given in t_E means the same in the
//! engine's plan, the analysis, the structure frames, the view and a sweep.

use crate::config::SystemConfig;
use crate::error::EngineError;
use crate::state::Snapshot;
use crate::theory::Enskog;
use serde::{Deserialize, Serialize};

/// A time interval, in units of the Enskog mean free time t_E or absolute (reduced units t₀).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interval {
    /// In Enskog mean free times t_E of the run ([`Clock::t_e`]).
    EnskogTimes(f64),
    /// In reduced time units σ √(m / k_BT₀).
    Absolute(f64),
}

impl Interval {
    /// The interval in reduced time units, given t_E.
    pub fn absolute(self, t_e: f64) -> f64 {
        match self {
            Interval::EnskogTimes(x) => x * t_e,
            Interval::Absolute(x) => x,
        }
    }

    /// The interval in t_E, given t_E: as given when it was given in t_E (no round trip through
    /// absolute time, so 0.3 stays 0.3), else divided by t_E.
    pub fn in_te(self, t_e: f64) -> f64 {
        match self {
            Interval::EnskogTimes(x) => x,
            Interval::Absolute(x) => x / t_e,
        }
    }
}

/// N, box, ν, k_BT and t_E of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Disks.
    pub n: usize,
    /// Box side lengths [L_x, L_y], σ.
    pub box_size: [f64; 2],
    /// Packing fraction ν = N π σ² / (4 L_x L_y).
    pub nu: f64,
    /// k_BT per disk (kinetic energy / N; 1 for a configuration's initial state).
    pub temperature: f64,
    /// The Enskog mean free time t_E at ν (Henderson's g₂) and k_BT: t_E(ν) / √(k_BT).
    pub t_e: f64,
}

impl Clock {
    /// The clock of a configuration's initial state: its ν as given (the box is sized for it),
    /// k_BT = 1.
    pub fn of_config(config: &SystemConfig) -> Result<Clock, EngineError> {
        Ok(Clock {
            n: config.n,
            box_size: config.box_size()?,
            nu: config.nu,
            temperature: 1.0,
            t_e: Enskog::henderson(config.nu).mean_free_time,
        })
    }

    /// The clock of a snapshot (a recording's measurement start): ν from its box, k_BT from its
    /// velocities. `None` when every disk is at rest (no time scale).
    pub fn of_snapshot(snapshot: &Snapshot) -> Option<Clock> {
        let nu = snapshot.packing_fraction();
        let temperature = snapshot.temperature();
        if temperature.is_nan() || temperature <= 0.0 {
            return None;
        }
        Some(Clock {
            n: snapshot.positions.len(),
            box_size: snapshot.box_size,
            nu,
            temperature,
            t_e: Enskog::henderson(nu).mean_free_time / temperature.sqrt(),
        })
    }

    /// t_E at packing fraction `nu` and k_BT = 1, the engine's unit.
    pub fn t_e_at(nu: f64) -> f64 {
        Enskog::henderson(nu).mean_free_time
    }

    /// `interval` in absolute time.
    pub fn absolute(&self, interval: Interval) -> f64 {
        interval.absolute(self.t_e)
    }

    /// An absolute time in t_E.
    pub fn in_te(&self, time: f64) -> f64 {
        time / self.t_e
    }
}
