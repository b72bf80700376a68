//! `swarmcam-ros`: swarmcam as the Swarmie's camera in a ROS 1 graph, and recordings that ROS
//! tools play.
//!
//! [`node`] is a ROS 1 node (through `rosrust`, pure Rust: no ROS install is needed to build or
//! run it) that stands where Gazebo's camera plugin stands in the Swarmathon simulator: it
//! follows each rover's ground-truth odometry and publishes the real camera's motion-blurred
//! image, its `camera_info`, the detection core's tags in the `apriltags_ros` shape and,
//! optionally, the camera's transform. [`convert`] turns swarmcam's frames, cameras and
//! detections into those messages and odometry into poses; [`record`] writes the same messages
//! into MCAP files with the `ros1` profile. The message types ([`msgs`]) are generated at
//! compile time from the `.msg` files in `ros/msg`, written from the ROS message
//! specifications; only the messages used are there.
#![deny(missing_docs)]

pub mod convert;
mod error;
pub mod msgs;
pub mod node;
pub mod record;
pub mod sim;

pub use error::{Error, Result};
