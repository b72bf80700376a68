//! The one error type of `swarmcam-app`.

use std::path::PathBuf;

/// Everything in `swarmcam-app` that can fail: the crates below it, files, and the state of an
/// output folder. Each message is one line naming what is wrong and how to fix it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene, camera or value the core refused.
    #[error(transparent)]
    Core(#[from] swarmcam_core::Error),
    /// The GPU, an asset, the JPEG round trip or the lens tables failed.
    #[error(transparent)]
    Render(#[from] swarmcam_renderer::RenderError),
    /// A trial, trajectory or bridge request failed.
    #[error(transparent)]
    Bridge(#[from] swarmcam_sim_bridge::Error),
    /// A file or folder could not be read, written, created or removed.
    #[error("cannot {action} {path}: {reason}")]
    Io {
        /// `read`, `write`, `create`, `remove`.
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// What the operating system said (in the message, not chained again as a source).
        reason: std::io::Error,
    },
    /// A file that is not what it should be (an unreadable image, a foreign manifest).
    #[error("{path}: {message}")]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it and what would do.
        message: String,
    },
    /// An output folder not in the state the run needs (not empty, another dataset's).
    #[error("{path}: {message}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// What is wrong and how to go on.
        message: String,
    },
    /// One dataset frame failed.
    #[error("frame {index}: {source}")]
    Frame {
        /// The frame's index.
        index: u64,
        /// Why.
        source: Box<Error>,
    },
    /// The camera's visible ground could not be measured.
    #[error("the camera's visible ground: {0}")]
    Fov(#[from] swarmcam_core::fov::FovError),
    /// Drawing a plot.
    #[error("drawing the plot: {0}")]
    Plot(String),
    /// The detection core that reads the labels' tags.
    #[error("the labels' detection core: {0}")]
    Detector(String),
    /// Another detector, run by `--detector-cmd` or given as a callable.
    #[error("{0}")]
    ExternalDetector(String),
    /// Encoding or decoding a PNG.
    #[error("PNG: {0}")]
    Png(#[from] image::ImageError),
    /// Encoding an OpenEXR file.
    #[error("EXR: {0}")]
    Exr(#[from] exr::error::Error),
    /// Writing JSON (labels, COCO, manifest).
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A value out of range for this library's own settings (a sweep's), naming its key.
    #[error("{key} {value}: {hint}")]
    Invalid {
        /// The flag or key.
        key: &'static str,
        /// The value as given.
        value: String,
        /// What would be accepted.
        hint: String,
    },
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |reason| Error::Io {
            action,
            path,
            reason,
        }
    }

    /// An [`Error::Invalid`].
    pub fn invalid(
        key: &'static str,
        value: impl std::fmt::Display,
        hint: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            key,
            value: swarmcam_core::error::compact_numbers(&value.to_string()),
            hint: hint.into(),
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
