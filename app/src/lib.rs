//! `swarmcam-app`: what every front end of swarmcam shares (the command line, the Python
//! package, the ROS node), so that each only parses its arguments, calls this and prints.
//!
//! It turns a shot into a frame and its files (labels, PNG, EXR: [`frame`], [`files`]), detects
//! and maps tags on a rendered frame ([`sighting`]), makes datasets frame by frame and folder by
//! folder ([`dataset`]), serves the bridge's backend ([`bridge`]), runs the trial's rendered
//! camera and model check ([`trial`]), and the experiments behind `sweep` and
//! `validate-projection` ([`sweep`], [`validate`]) with their plots ([`plot`]). It renders
//! through `swarmcam-renderer` and owns no GPU code; camera math and labels live in
//! `swarmcam-core`, rovers and the protocol in `swarmcam-sim-bridge`.
#![deny(missing_docs)]

pub mod bridge;
pub mod contact_sheet;
pub mod dataset;
pub mod detector;
pub mod detector_bench;
pub mod error;
pub mod files;
pub mod frame;
pub mod overlay;
pub mod plot;
pub mod score;
pub mod sheet;
pub mod sighting;
pub mod sweep;
pub mod trial;
pub mod validate;
pub mod vision;

pub use error::{Error, Result};

use std::path::Path;

use swarmcam_core::Scene;

/// The scene in the TOML file at `path`, or the built-in arena.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    match path {
        Some(p) => Ok(Scene::from_file(p)?),
        None => Ok(Scene::default_arena()),
    }
}
