//! Rerun view of helfand recordings (placeholder while the dependency builds).
#![cfg(feature = "rerun")]

pub use rerun;
