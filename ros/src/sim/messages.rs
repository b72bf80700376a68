//! The simulator's messages, made from the world: odometry in its frames, the sonars' ranges,
//! the IMU, the transforms (`NAME/map -> NAME/odom -> NAME/base_link`, the camera's mount),
//! `/clock` and the score.

use rosrust::Time;
use swarmcam_core::Pose2;
use swarmcam_sim_bridge::world::odometry::IMU_HEADING_NOISE_RAD;
use swarmcam_sim_bridge::world::sonar::{
    SONAR_MAX_M, SONAR_MIN_M, SONAR_SPREAD_RAD, SONAR_X_M, SONAR_YAW_RAD, SONAR_Y_M,
};
use swarmcam_sim_bridge::world::swarm::SimRover;

use crate::convert::header;
use crate::msgs::{geometry_msgs, nav_msgs, rosgraph_msgs, sensor_msgs, std_msgs};

/// Gravity, m/s^2, in the IMU's reading.
pub const GRAVITY_MPS2: f64 = 9.80665;

/// The frame names of rover `rover`: `NAME/map`, `NAME/odom`, `NAME/base_link`.
pub fn frame(rover: &str, which: &str) -> String {
    format!("{rover}/{which}")
}

fn yaw_quaternion(yaw: f64) -> geometry_msgs::Quaternion {
    geometry_msgs::Quaternion {
        x: 0.0,
        y: 0.0,
        z: (yaw / 2.0).sin(),
        w: (yaw / 2.0).cos(),
    }
}

/// An odometry message: `pose` in `frame_id`, the body-frame twist, child `NAME/base_link`.
pub fn odometry(
    rover: &str,
    frame_id: &str,
    stamp: Time,
    pose: &Pose2,
    (v, w): (f64, f64),
) -> nav_msgs::Odometry {
    let mut m = nav_msgs::Odometry {
        header: header(0, stamp, frame_id),
        child_frame_id: frame(rover, "base_link"),
        ..Default::default()
    };
    m.pose.pose.position.x = pose.x_m;
    m.pose.pose.position.y = pose.y_m;
    m.pose.pose.orientation = yaw_quaternion(pose.heading_rad);
    m.twist.twist.linear.x = v;
    m.twist.twist.angular.z = w;
    m
}

/// One sonar's range, in its link's frame (`NAME/us_left_link` ...), as hector's plugin sends
/// it: ultrasound, the ray fan's field of view, the range's limits.
pub fn range(rover: &str, link: &str, stamp: Time, metres: f64) -> sensor_msgs::Range {
    sensor_msgs::Range {
        header: header(0, stamp, &frame(rover, link)),
        radiation_type: 0,
        field_of_view: (2.0 * SONAR_SPREAD_RAD) as f32,
        min_range: SONAR_MIN_M as f32,
        max_range: SONAR_MAX_M as f32,
        range: metres as f32,
    }
}

/// The sonars' link frames, left to right.
pub const SONAR_LINKS: [&str; 3] = ["us_left_link", "us_center_link", "us_right_link"];

/// The IMU: its yaw (absolute), the turn rate and the acceleration (gravity up, the forward
/// speed's change ahead, the turn's centripetal one left).
pub fn imu(rover: &str, stamp: Time, r: &SimRover, accel_mps2: f64) -> sensor_msgs::Imu {
    let (v, w) = r.twist;
    let mut cov = [0.0; 9];
    cov[8] = IMU_HEADING_NOISE_RAD * IMU_HEADING_NOISE_RAD;
    sensor_msgs::Imu {
        header: header(0, stamp, &frame(rover, "base_link")),
        orientation: yaw_quaternion(r.odometry.imu_yaw_rad),
        orientation_covariance: cov,
        angular_velocity: geometry_msgs::Vector3 {
            x: 0.0,
            y: 0.0,
            z: w,
        },
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration: geometry_msgs::Vector3 {
            x: accel_mps2,
            y: v * w,
            z: GRAVITY_MPS2,
        },
        linear_acceleration_covariance: [0.0; 9],
    }
}

/// A transform from `parent` to `child` of a planar pose.
pub fn transform(
    parent: &str,
    child: &str,
    stamp: Time,
    p: &Pose2,
    z_m: f64,
) -> geometry_msgs::TransformStamped {
    geometry_msgs::TransformStamped {
        header: header(0, stamp, parent),
        child_frame_id: child.to_string(),
        transform: geometry_msgs::Transform {
            translation: geometry_msgs::Vector3 {
                x: p.x_m,
                y: p.y_m,
                z: z_m,
            },
            rotation: yaw_quaternion(p.heading_rad),
        },
    }
}

/// The sonars' mounts on the base link (static), for `/tf_static`.
pub fn sonar_mounts(rover: &str) -> Vec<geometry_msgs::TransformStamped> {
    let base = frame(rover, "base_link");
    [
        (SONAR_Y_M, SONAR_YAW_RAD),
        (0.0, 0.0),
        (-SONAR_Y_M, -SONAR_YAW_RAD),
    ]
    .iter()
    .zip(SONAR_LINKS)
    .map(|(&(y, yaw), link)| {
        let p = Pose2 {
            x_m: SONAR_X_M,
            y_m: y,
            heading_rad: yaw,
        };
        transform(&base, &frame(rover, link), Time::default(), &p, 0.053)
    })
    .collect()
}

/// `/clock` at `t`.
pub fn clock(t: Time) -> rosgraph_msgs::Clock {
    rosgraph_msgs::Clock { clock: t }
}

/// The score as Gazebo's score plugin publishes it: the count, as text.
pub fn score(cubes: usize) -> std_msgs::String {
    std_msgs::String {
        data: cubes.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{sensor_msgs, std_msgs, swarmie_msgs};
    use rosrust::Message;

    /// The sums ROS computes for the same definitions: rospy's generated messages on Debian
    /// bookworm, and the base code's `swarmie_msgs/Skid` as catkin generates it.
    #[test]
    fn md5_sums_match_ros() {
        let sums = [
            (
                swarmie_msgs::Skid::md5sum(),
                "3a927990ab5d5c3d628e2d52b8533e52",
            ),
            (
                std_msgs::Float32::md5sum(),
                "73fcbf46b49191e672908e50842a83d4",
            ),
            (
                std_msgs::UInt8::md5sum(),
                "7c8164229e7d2c17eb95e9231617fdee",
            ),
            (
                std_msgs::String::md5sum(),
                "992ce8a1687cec8c8bd883ec73ca41d1",
            ),
            (
                sensor_msgs::Range::md5sum(),
                "c005c34273dc426c67a020a87bc24148",
            ),
            (
                sensor_msgs::Imu::md5sum(),
                "6a62c6daae103f4ff57a132d6f95cec2",
            ),
        ];
        for (ours, ros) in sums {
            assert_eq!(ours, ros);
        }
    }

    /// `map -> odom` then `odom -> base_link` lands on the map filter's pose.
    #[test]
    fn the_transforms_chain_to_the_map_pose() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(2);
        let start = Pose2::new_deg(1.0, 0.5, 40.0);
        let mut o = swarmcam_sim_bridge::world::odometry::Odometry::new(
            swarmcam_sim_bridge::world::odometry::OdometryModel::Drift,
            &start,
            &mut rng,
        );
        let mut pose = start;
        for _ in 0..500 {
            let next = Pose2 {
                x_m: pose.x_m + 0.002 * pose.heading_rad.cos(),
                y_m: pose.y_m + 0.002 * pose.heading_rad.sin(),
                heading_rad: pose.heading_rad + 0.004,
            };
            o.advance(&next, 0.002, 0.004, 0.01, &mut rng);
            pose = next;
        }
        let m = transform("m", "o", Time::default(), &o.map_to_odom(), 0.0);
        let b = transform("o", "b", Time::default(), &o.filtered, 0.0);
        let q = |r: &geometry_msgs::Quaternion| glam::DQuat::from_xyzw(r.x, r.y, r.z, r.w);
        let v = |t: &geometry_msgs::Vector3| glam::DVec3::new(t.x, t.y, t.z);
        let at =
            v(&m.transform.translation) + q(&m.transform.rotation) * v(&b.transform.translation);
        assert!((at.x - o.map.x_m).abs() < 1e-9 && (at.y - o.map.y_m).abs() < 1e-9);
        let yaw = (q(&m.transform.rotation) * q(&b.transform.rotation))
            .to_euler(glam::EulerRot::ZYX)
            .0;
        assert!(swarmcam_core::frames::wrap_angle(yaw - o.map.heading_rad).abs() < 1e-9);
    }
}
