//! The Rerun view of helfand: disks coloured by their bond-orientational order ψ₆ or by their
//! local packing fraction (Voronoi cell, [`Colouring`]), the box, the
//! disks that collided since the previous frame, optional velocity arrows, and time series of Ψ₆,
//! the 6-fold fraction, Z and the collision rate, on a `sim_time` timeline (plus `event_index`).
//!
//! Two sources feed the same [`Scene`]: a recording, replayed by the `helfand view` command
//! (configurations from `helfand_analysis::ConfigurationReplay`, measurements from the recording's
//! measurement channel), and a running engine, through the [`LiveView`] observer
//! (`helfand simulate --view`), which samples configurations at the frame interval and leaves the
//! engine's hot loop as it is.
//!
//! Everything here needs Rerun (`rerun` =0.36.3, only its `sdk` feature), which takes ~12 minutes
//! to build cold. It is therefore an optional dependency behind this crate's `rerun` feature,
//! which the root package's `viz` feature turns on: without it this crate is an empty library,
//! so `cargo build/test --workspace` never compiles Rerun.
//!
//! Colours are `helfand_analysis::psi6_colour`, the same as `helfand structure --png` (hue arg ψ₆,
//! brightness |ψ₆|), or `helfand_analysis::ordering::packing_colour` (blue → red over
//! φ = 0.55–0.85).
#![cfg(feature = "rerun")]
#![deny(missing_docs)]

mod error;
mod live;
mod scene;

/// The Rerun SDK this crate logs with (for callers and tests that read what it wrote).
pub use rerun;

pub use error::VizError;
pub use live::LiveView;
pub use scene::{
    open_stream, Colouring, FrameSummary, Scene, SceneOptions, Sink, COLLIDED, DESCRIPTION, DISKS,
    EVENT_INDEX, LEGEND, OUTLINE, PLOT_COLLISION_RATE, PLOT_PSI6, PLOT_SIX_FOLD, PLOT_Z, SIM_TIME,
    VELOCITIES, VELOCITY_ARROW_TIME,
};

/// The Rerun version this crate writes with (an .rrd is promised readable by the same and the
/// next Rerun version only).
pub const RERUN_VERSION: &str = "0.36.3";
