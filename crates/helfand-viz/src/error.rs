//! What can go wrong while building a view.

use helfand_analysis::StructureError;

#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// Rerun refused to open or write the stream (a file that cannot be created, a viewer that
    /// cannot be spawned or reached).
    #[error("rerun: {0}")]
    Rerun(String),
    /// ψ₆ of a frame could not be computed.
    #[error("frame at t = {time}: {source}")]
    Structure {
        time: f64,
        #[source]
        source: StructureError,
    },
}

impl VizError {
    pub(crate) fn rerun(e: impl std::fmt::Display) -> Self {
        VizError::Rerun(e.to_string())
    }
}
