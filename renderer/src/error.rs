//! The one error type of `swarmcam-renderer`.

use std::path::PathBuf;

/// Everything in `swarmcam-renderer` that can fail.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No Vulkan adapter at all.
    #[error(
        "no Vulkan adapter found: install the lavapipe software renderer with \
         `apt-get install -y mesa-vulkan-drivers` (or a GPU driver)"
    )]
    NoAdapter,
    /// `--adapter` / `SWARMCAM_ADAPTER` matched nothing.
    #[error("no Vulkan adapter name contains `{wanted}`; available: {available}")]
    AdapterNotFound {
        /// The substring asked for.
        wanted: String,
        /// Every adapter's name.
        available: String,
    },
    /// The device could not be created.
    #[error("could not open the Vulkan device `{adapter}`: {reason}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// wgpu's reason (in the message, not chained again as a source).
        reason: wgpu::RequestDeviceError,
    },
    /// An asset file is missing.
    #[error("asset file {path} not found: set SWARMCAM_ASSETS to swarmcam's `assets` folder")]
    AssetMissing {
        /// The file looked for.
        path: PathBuf,
    },
    /// An asset file is not the glTF the renderer expects.
    #[error("asset {path}: {message}")]
    Asset {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The GPU reported an error while rendering or reading back.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// `SWARMCAM_SHADING` names no shading.
    #[error(
        "{}={value:?}: use `forward` (the default) or `deferred`",
        crate::renderer::SHADING_ENV
    )]
    Shading {
        /// The variable's value.
        value: String,
    },
    /// `SWARMCAM_SUBFRAMES` names no way of making sub-frames.
    #[error(
        "{}={value:?}: use `reprojected` (the default) or `drawn`",
        crate::renderer::SUBFRAMES_ENV
    )]
    SubFrames {
        /// The variable's value.
        value: String,
    },
    /// Deferred shading asked of a scene with its own floor, walls or tag print.
    #[error("{}=deferred draws the default concrete floor, painted walls and tag print only; this scene has {ground} and {walls} (or [tags]): unset {} (forward shading draws every material)", crate::renderer::SHADING_ENV, crate::renderer::SHADING_ENV)]
    DeferredSurfaces {
        /// The scene's floor.
        ground: String,
        /// The scene's walls.
        walls: String,
    },
    /// More primitives in the models than the visibility buffer can name.
    #[error("{count} primitives in the models: the visibility buffer names at most {max}; merge primitives that share a material")]
    TooManyPrimitives {
        /// Primitives in the models.
        count: usize,
        /// The most it names.
        max: usize,
    },
    /// Two views of one batch given the same render target.
    #[error("render_shots: view {view} uses the render target of view {other}; give each view its own target")]
    SharedTarget {
        /// The later view.
        view: usize,
        /// The earlier view with the same target.
        other: usize,
    },
    /// The webcam's JPEG round trip failed (encoding or decoding the frame).
    #[error("JPEG round trip: {0}")]
    Jpeg(#[from] image::ImageError),
    /// A pixel of the camera's image has no ray: its distortion cannot be undone there, so the
    /// lens pass has nothing to sample.
    #[error("camera `{camera}`: pixel ({x_px:.1}, {y_px:.1}) cannot be undistorted: {source}")]
    Undistortion {
        /// The camera's name.
        camera: String,
        /// The pixel's column.
        x_px: f64,
        /// The pixel's row.
        y_px: f64,
        /// Why.
        source: swarmcam_core::camera::ProjectionError,
    },
    /// A core error (camera, tag id).
    #[error(transparent)]
    Core(#[from] swarmcam_core::Error),
}

/// A message on one line.
pub(crate) fn one_line(message: &str) -> String {
    swarmcam_core::error::one_line(message)
}

/// `Result` with [`RenderError`].
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
