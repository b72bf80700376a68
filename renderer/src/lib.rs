//! `swarmcam-renderer`: everything in swarmcam that touches the GPU.
//!
//! It opens a headless Vulkan device through wgpu (a hardware GPU where there is one, else
//! Mesa's lavapipe), loads the glTF models in `assets/`, and draws a `swarmcam-core` scene as
//! the rover's camera sees it: linear HDR radiance with a sun shadow map, warped through the
//! lens's distortion, then the sensor's first stage. It reads the 8-bit image and the range
//! image back to the host. Camera math, scenes and labels live in `swarmcam-core`.
#![deny(missing_docs)]

pub mod assets;
pub mod device;
pub mod error;
pub mod gpu_scene;
mod passes;
pub mod renderer;
pub mod shaders;

pub use device::Gpu;
pub use error::{RenderError, Result};
pub use gpu_scene::{rover_instance_id, GpuScene};
pub use renderer::{
    Frame, RenderTarget, Renderer, Shading, Shot, ShotSpec, SubFrames, SurfaceOutput,
    POLARIZER_UNPOLARISED_T, VIEWS_A_SUBMISSION,
};
