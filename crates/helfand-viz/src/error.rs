//! What can go wrong while building a view.

use helfand_analysis::StructureError;

/// An error of the Rerun output: the stream, or a frame's structure.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// Rerun refused to open or write the stream (a file that cannot be created, a viewer that
    /// cannot be spawned or reached).
    #[error("rerun: {0}")]
    Rerun(String),
    /// ψ₆ of a frame could not be computed.
    #[error("frame at t = {time}: {source}")]
    Structure {
        /// The frame's simulated time.
        time: f64,
        /// Why its ψ₆ could not be computed.
        #[source]
        source: StructureError,
    },
}

impl VizError {
    pub(crate) fn rerun(e: impl std::fmt::Display) -> Self {
        VizError::Rerun(e.to_string())
    }
}
