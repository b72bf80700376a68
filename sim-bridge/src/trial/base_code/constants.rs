//! Every timing, speed and threshold of the base-code rovers, each with the file and constant of
//! `BCLab-UNM/SwarmBaseCode-ROS` it comes from (paths under `src/behaviours/src/` unless named
//! otherwise). The few the base code does not fix (a Gazebo physics matter) say so.

// ROSAdapter.cpp
/// `behaviourLoopTimeStep`: the behaviours run every 0.1 s (the trial's step).
pub const BEHAVIOUR_LOOP_S: f64 = 0.1;
/// `startDelayInSeconds`: the rovers stand still this long after launch.
pub const START_DELAY_S: f64 = 30.0;
/// `centerOdom.x = 1.3 * cos(currentLocation.theta)`: a rover takes home to be this far
/// straight ahead of where it starts.
pub const HOME_AHEAD_OF_START_M: f64 = 1.3;

// DriveController.h / DriveController.cpp
/// `searchVelocity`: the speed waypoints are driven at, m/s.
pub const SEARCH_VELOCITY_MPS: f64 = 0.35;
/// `waypointTolerance`: a waypoint is reached this near.
pub const WAYPOINT_TOLERANCE_M: f64 = 0.15;
/// `rotateOnlyAngleTolerance`: a waypoint further off the heading than this is turned to on
/// the spot first.
pub const ROTATE_ONLY_RAD: f64 = 0.05;
/// `slowVelConfig().feedForwardMultiplier` = 320, "gives 127 pwm at 0.4 commanded speed": the
/// scale from the PIDs' PWM to wheel speed, PWM per m/s.
pub const PWM_PER_MPS: f64 = 320.0;
/// `fastYawConfig().Kp`: PWM per radian of heading error when driving waypoints.
pub const FAST_YAW_KP: f64 = 60.0;
/// `slowYawConfig().Kp`: PWM per radian of heading error when precision driving (pick-up,
/// drop-off).
pub const SLOW_YAW_KP: f64 = 70.0;

// ObstacleController.h / ObstacleController.cpp
/// `triggerDistance`: any sonar nearer than this is an obstacle.
pub const SONAR_TRIGGER_M: f64 = 0.8;
/// `K_angular`: obstacles are avoided turning on the spot at this rate, rad/s (clockwise for
/// a sonar obstacle: `cmdAngular = -K_angular`).
pub const AVOID_TURN_RADPS: f64 = 1.0;
/// `ProcessData`: an obstacle is gone after 0.5 s without a trigger (`Td >= 0.5`).
pub const AVOID_CLEAR_S: f64 = 0.5;
/// `DoWork`: once clear, a waypoint 0.5 m straight ahead.
pub const AVOID_WAYPOINT_M: f64 = 0.5;
/// `camera_offset_correction`: a tag is on the right when its camera x plus this is positive.
pub const OBSTACLE_CAMERA_OFFSET_M: f64 = 0.020;

// simulation/models/swarmie/model.sdf.erb: the world's (`crate::world`), named here too.
pub use crate::world::sonar::{
    SONAR_HEIGHT_M, SONAR_HZ, SONAR_MAX_M, SONAR_MIN_M, SONAR_NOISE_M, SONAR_SPREAD_RAD, SONAR_X_M,
    SONAR_YAW_RAD, SONAR_Y_M,
};
pub use crate::world::{BODY_HALF_M, BODY_RADIUS_M, MOUTH_DEPTH_M, MOUTH_HALF_WIDTH_M};

// PickUpController.cpp (all local constants of DoWork / SetTagData / SetSonarData)
/// `targetDistance`: nearer than this (ground distance from the camera to the tag) the rover
/// locks on and drives in blind.
pub const TARGET_DISTANCE_M: f64 = 0.15;
/// `vel = blockDistance * 0.20`: the approach speed's gain, 1/s.
pub const APPROACH_GAIN: f64 = 0.20;
/// The approach speed's clamp, m/s (`if (vel < 0.1)`, `if (vel > 0.2)`).
pub const APPROACH_MPS: [f64; 2] = [0.1, 0.2];
/// `cmdVel = 0.18` once locked.
pub const LOCK_MPS: f64 = 0.18;
/// `grasp_time_begin`: fingers close this long after the lock.
pub const GRASP_S: f64 = 1.5;
/// `raise_time_begin`: the wrist rises (and the rover backs at [`PICKUP_REVERSE_MPS`]).
pub const RAISE_S: f64 = 2.0;
/// `lower_gripper_time_begin`.
pub const LOWER_S: f64 = 4.0;
/// `target_reaquire_begin`: the lock is dropped, so a cube seen again is approached again.
pub const REACQUIRE_S: f64 = 4.2;
/// `target_pickup_task_time_limit`: a pick-up not done by then is given up.
pub const PICKUP_LIMIT_S: f64 = 4.8;
/// `target_timeout_limit`: a target unseen this long is lost.
pub const TARGET_TIMEOUT_S: f64 = 0.61;
/// `Td > 1.0`: a lost target's rover backs away after this.
pub const LOST_REVERSE_AFTER_S: f64 = 1.0;
/// `cmdVel = -0.15` backing away.
pub const PICKUP_REVERSE_MPS: f64 = -0.15;
/// `cameraOffsetCorrection`, m (`SetTagData`).
pub const PICKUP_CAMERA_OFFSET_M: f64 = 0.023;
/// `atan(...) * 1.05`: the yaw error's gain.
pub const YAW_ERROR_GAIN: f64 = 1.05;
/// `rangeCenter < 0.12`: a cube is held when the centre sonar, blocked by it, reads nearer.
pub const HELD_SONAR_M: f64 = 0.12;
/// `0.195 * 0.195`: the camera height the tag's ground distance is taken with.
pub const PICKUP_CAMERA_HEIGHT_M: f64 = 0.195;

// DropOffController.h / DropOffController.cpp
/// `collectionPointVisualDistance`: nearer than this to its home estimate a rover searches
/// for the home tags.
pub const COLLECTION_POINT_VISUAL_DISTANCE_M: f64 = 0.2;
/// `centerTagThreshold`: more home tags than this in a frame means the rover is entering home.
pub const CENTER_TAG_THRESHOLD: usize = 8;
/// `lostCenterCutoff`: seconds without home tags before the drop-off goes back to its home
/// estimate.
pub const LOST_CENTER_CUTOFF_S: f64 = 4.0;
/// `dropDelay`: seconds without home tags, after having seen enough, before the drop.
pub const DROP_DELAY_S: f64 = 0.5;
/// `searchVelocity` (drop-off's own), m/s.
pub const DROPOFF_VELOCITY_MPS: f64 = 0.15;
/// `centeringTurnRate`: the heading error commanded to centre on the home tags, rad.
pub const CENTERING_TURN_RAD: f64 = 0.15;
/// `initialSpinSize`: the first circle searched for home, m.
pub const INITIAL_SPIN_SIZE_M: f64 = 0.05;
/// `spinSizeIncrement`: the circle grows by an eighth of this each 45 deg step, m.
pub const SPIN_SIZE_INCREMENT_M: f64 = 0.5;
/// `timerTimeElapsed >= 2`: seconds between spiral waypoints.
pub const SPIN_WAIT_S: f64 = 2.0;
/// `(countLeft-5) > countRight`: a side with 5 more tags is turned from once inside.
pub const SIDE_IMBALANCE: usize = 5;
/// `cmdVel = -0.3` after the drop.
pub const DROP_REVERSE_MPS: f64 = -0.3;
/// `timerTimeElapsed >= 0.1`: the fingers open (the cube drops) this long after reaching home.
pub const DROP_OPEN_S: f64 = 0.1;
/// `timerTimeElapsed >= 5`: the drop-off ends after this.
pub const DROP_DONE_S: f64 = 5.0;
/// `cameraOffsetCorrection` (drop-off's), m.
pub const DROPOFF_CAMERA_OFFSET_M: f64 = 0.020;

// simulation/models/collection_disk/materials/textures/collection_disk.png
/// The official simulator's home plate carries id-256 tags on a 19 x 19 grid over its
/// 1.016 m, a border three tags deep (192 tags); the base code's thresholds above count them.
/// swarmcam renders it with `[home] tags = "collection-disk"` (`scene::HomeTags`; `swarmcam
/// sim` does by default); its default plate has one ring of 7 a side. The trial's rovers count
/// the disk's, as the base code was tuned on it.
pub use swarmcam_core::scene::{DISK_BORDER, DISK_GRID};

// The trial's own.
/// With `--slow-on-blob` (the report proposes the idea, not its numbers): after a frame with
/// a tag candidate and no tag read, the search drives this long slowed (two camera frames)...
pub const SLOW_FOR_S: f64 = 0.4;
/// ... at most this fast (the base code's slowest pick-up approach, [`APPROACH_MPS`]) and
/// not turning.
pub const SLOW_MPS: f64 = 0.1;
