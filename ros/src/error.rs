//! The errors of the ROS node and the recordings.

use std::path::PathBuf;

/// Why the node or a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Rendering, detection or a file failed.
    #[error(transparent)]
    App(#[from] swarmcam_app::Error),
    /// A scene, camera or value the core refused.
    #[error(transparent)]
    Core(#[from] swarmcam_core::Error),
    /// The GPU or a shot failed.
    #[error(transparent)]
    Render(#[from] swarmcam_renderer::RenderError),
    /// A value the user gave that the node cannot use.
    #[error("{0}")]
    BadInput(String),
    /// The ROS client library failed (other than losing the master, which the node survives).
    #[error("ROS: {0}")]
    Ros(String),
    /// An MCAP file could not be written.
    #[error("cannot write {path}: {reason}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
