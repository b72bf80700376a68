//! `swarmcam-core`: the pure-CPU half of swarmcam.
//!
//! It owns the camera models (pinhole intrinsics, `plumb_bob` distortion, mount, the `swarmie`
//! and `gazebo` presets, ROS `camera_info` files), the coordinate frames, the scene description
//! and its built-in default arena, the official resource layouts, the tag36h11 family, the
//! ground-truth labels of a frame, and the scenarios and COCO annotations of datasets.
//! It never touches a GPU: the `swarmcam-renderer` crate draws what this crate describes, and
//! everything here tests in milliseconds.
#![deny(missing_docs)]

pub mod blob;
pub mod camera;
pub mod colour;
pub mod dataset;
pub mod deblur;
#[cfg(feature = "detect")]
pub mod detect;
pub mod error;
pub mod fov;
pub mod frames;
pub mod gray;
pub mod labels;
pub mod layout;
pub mod map;
pub mod motion;
pub mod odometry;
pub mod optimize;
pub mod scene;
pub mod score;
pub mod sensor;
pub mod tag36h11;
pub mod validate;

pub use camera::{CameraModel, ProjectionError};
pub use error::{Error, Result};
pub use frames::Pose2;
pub use scene::{Scene, SceneFile};
