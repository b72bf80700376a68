//! The Swarmathon world both drivers share: the arena's walls, the cubes (pushed, placed,
//! taken between the fingers), the rovers' bodies (driven, stopped by walls and each other) and
//! their sonars (rays against walls and solids). `trial` drives it with the base code's
//! behaviour written in Rust; `swarmcam sim` (the `swarmcam-ros` crate) with ROS clients, through
//! [`swarm::Swarm`], which adds the gripper's joints, the drive's watchdog and the tallies.
//!
//! The geometry is the official simulator's Swarmie model (`simulation/models/swarmie/
//! model.sdf.erb` in `BCLab-UNM/SwarmBaseCode-ROS`), named where it is used.

pub mod body;
pub mod cubes;
pub mod odometry;
pub mod sonar;
pub mod swarm;

/// Where the gripper's fingers are: `finger_pose_x`, 0.214 m ahead of the base link.
pub const GRIPPER_AHEAD_M: f64 = 0.214;
/// A cube is between the open fingers (pushed ahead by the gripper, held when they close) when
/// its centre is within this of the gripper's centre line (not fixed by the model: Gazebo's
/// contact physics decides it there).
pub const MOUTH_HALF_WIDTH_M: f64 = 0.025;
/// ... and within this of the fingers' line, [`GRIPPER_AHEAD_M`], when they close.
pub const MOUTH_DEPTH_M: f64 = 0.03;
/// The rover's body, for collisions between rovers: a disc of half the collision box's length
/// (0.26 m).
pub const BODY_RADIUS_M: f64 = 0.13;
/// The collision box's half length and half width (0.26 x 0.205 m), for the sonars and cubes.
pub const BODY_HALF_M: [f64; 2] = [0.13, 0.1025];

/// Whether a cube centred at `c` is on the collection zone: the home plate's square centred at
/// `home`.
pub fn on_zone(c: glam::DVec2, home: glam::DVec2) -> bool {
    (c - home).abs().max_element() < swarmcam_core::scene::HOME_SIZE_M / 2.0
}
