//! swarmcam's frames, cameras and detections as ROS messages, and ROS odometry as the pose and
//! motion a shot is rendered from.
//!
//! Frames: the image and the tags are in the camera's optical frame `<rover>/camera_link`
//! (x right, y down, z along the view axis, as `apriltags_ros` and OpenCV use); the rover's
//! `<rover>/base_link` is its base link on the ground (x ahead, y left, z up).

use glam::{DMat3, DQuat, DVec3};
use rosrust::Time;

use swarmcam_core::detect::Detection;
use swarmcam_core::map::TagPose;
use swarmcam_core::odometry::{pose_and_motion, OdometryFields, TwistAxes};
use swarmcam_core::scene::TAG_SIZE_M;
use swarmcam_core::{CameraModel, Pose2};

use crate::msgs::{apriltags_ros, geometry_msgs, nav_msgs, sensor_msgs, std_msgs, tf2_msgs};

pub use swarmcam_core::odometry::{MAX_POSITION_M, MAX_SPEED_MPS, MAX_TURN_DEGPS};

/// One odometry message as a shot needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Odom {
    /// The message's stamp.
    pub stamp: Time,
    /// The rover's pose on the ground, arena frame.
    pub pose: Pose2,
    /// Forward speed (body-frame twist, linear x).
    pub speed_mps: f64,
    /// Turn rate, counter-clockwise (body-frame twist, angular z), degrees a second.
    pub turn_degps: f64,
}

/// The frame an odometry message's twist is written in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum TwistFrame {
    /// The rover's own axes (`child_frame_id`), as `nav_msgs/Odometry` specifies and
    /// `robot_localization` publishes: linear x is the forward speed.
    #[default]
    Body,
    /// The arena's axes, as Gazebo's `libgazebo_ros_p3d` writes its velocities: the forward
    /// speed is the velocity along the heading.
    World,
}

/// The pose and motion in an odometry message whose twist is in `twist_frame`, or why it
/// cannot be used (NaN, absurd values, a zero quaternion).
pub fn odom_from_msg(m: &nav_msgs::Odometry, twist_frame: TwistFrame) -> Result<Odom, String> {
    let p = &m.pose.pose.position;
    let q = &m.pose.pose.orientation;
    let fields = OdometryFields {
        position: [p.x, p.y, p.z],
        orientation: [q.x, q.y, q.z, q.w],
        linear: [m.twist.twist.linear.x, m.twist.twist.linear.y],
        angular_z: m.twist.twist.angular.z,
    };
    let axes = match twist_frame {
        TwistFrame::Body => TwistAxes::Body,
        TwistFrame::World => TwistAxes::World,
    };
    let read = pose_and_motion(&fields, axes)?;
    Ok(Odom {
        stamp: m.header.stamp,
        pose: read.pose,
        speed_mps: read.speed_mps,
        turn_degps: read.turn_degps,
    })
}

/// Seconds as a ROS time (rounded to the nanosecond; negative times clamp to zero).
pub fn time_from_secs(s: f64) -> Time {
    let ns = (s.max(0.0) * 1e9).round() as u64;
    Time {
        sec: (ns / 1_000_000_000) as u32,
        nsec: (ns % 1_000_000_000) as u32,
    }
}

/// A ROS time in nanoseconds.
pub fn time_ns(t: Time) -> u64 {
    u64::from(t.sec) * 1_000_000_000 + u64::from(t.nsec)
}

/// A header: sequence number, stamp and frame.
pub fn header(seq: u32, stamp: Time, frame_id: &str) -> std_msgs::Header {
    std_msgs::Header {
        seq,
        stamp,
        frame_id: frame_id.to_string(),
    }
}

/// Whether `name` can be a rover's name in topics and frame ids: letters, digits and `_`,
/// starting with a letter (a ROS graph-resource name without namespaces).
pub fn is_ros_name(name: &str) -> bool {
    name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// The camera frame of `rover`: `<rover>/camera_link`.
pub fn camera_frame_id(rover: &str) -> String {
    format!("{rover}/camera_link")
}

/// The base frame of `rover`: `<rover>/base_link`.
pub fn base_frame_id(rover: &str) -> String {
    format!("{rover}/base_link")
}

/// `rgb` (8-bit RGB, row-major, `width` x `height`, a frame's or a PNG's) as an `rgb8` image;
/// it takes the pixels rather than copying them.
pub fn image_msg(
    width: u32,
    height: u32,
    rgb: Vec<u8>,
    header: std_msgs::Header,
) -> sensor_msgs::Image {
    sensor_msgs::Image {
        header,
        height,
        width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: width * 3,
        data: rgb,
    }
}

/// The camera's calibration as ROS publishes it: `plumb_bob` distortion, K, identity R, P.
pub fn camera_info_msg(camera: &CameraModel, header: std_msgs::Header) -> sensor_msgs::CameraInfo {
    let k = &camera.intrinsics;
    let p = &camera.projection;
    let d = &camera.distortion;
    sensor_msgs::CameraInfo {
        header,
        height: camera.resolution.height,
        width: camera.resolution.width,
        distortion_model: "plumb_bob".into(),
        D: vec![d.k1, d.k2, d.p1, d.p2, d.k3],
        K: [k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0],
        R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P: [
            p.fx_px, 0.0, p.cx_px, 0.0, 0.0, p.fy_px, p.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: sensor_msgs::RegionOfInterest::default(),
    }
}

fn quaternion(q: DQuat) -> geometry_msgs::Quaternion {
    geometry_msgs::Quaternion {
        x: q.x,
        y: q.y,
        z: q.z,
        w: q.w,
    }
}

/// The detected tags as `apriltags_ros` publishes them on `/<rover>/targets`: id, the tag's
/// side (0.038 m) and its pose in the camera's optical frame, in `header`'s frame and stamp.
/// `poses[i]` is detection `i`'s pose, `None` where the corners gave none; those are sent
/// with the identity orientation at the camera origin, as the base code only needs the id then.
pub fn targets_msg(
    detections: &[Detection],
    poses: &[Option<TagPose>],
    header: &std_msgs::Header,
) -> apriltags_ros::AprilTagDetectionArray {
    let detections = detections
        .iter()
        .zip(poses)
        .map(|(d, pose)| {
            let (position, orientation) = match pose {
                Some(p) => (
                    geometry_msgs::Point {
                        x: p.translation.x,
                        y: p.translation.y,
                        z: p.translation.z,
                    },
                    quaternion(DQuat::from_mat3(&p.rotation).normalize()),
                ),
                None => (geometry_msgs::Point::default(), quaternion(DQuat::IDENTITY)),
            };
            apriltags_ros::AprilTagDetection {
                id: d.id as i32,
                size: TAG_SIZE_M,
                pose: geometry_msgs::PoseStamped {
                    header: header.clone(),
                    pose: geometry_msgs::Pose {
                        position,
                        orientation,
                    },
                },
            }
        })
        .collect();
    apriltags_ros::AprilTagDetectionArray { detections }
}

/// The rotation from the base link's axes (x ahead, y left, z up) to the camera's optical
/// axes (x right, y down, z along the view axis tilted `pitch_rad` below horizontal).
pub fn optical_rotation(pitch_rad: f64) -> DQuat {
    // The optical axes written in the base link's: x right = -y, y down = -z, z ahead = +x.
    let level = DQuat::from_mat3(&DMat3::from_cols(
        DVec3::new(0.0, -1.0, 0.0),
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(1.0, 0.0, 0.0),
    ));
    // A positive turn about the base link's y axis tips the view axis down.
    DQuat::from_rotation_y(pitch_rad) * level
}

/// `<rover>/base_link -> <rover>/camera_link` from the camera's mount, for `/tf`.
pub fn camera_transform(camera: &CameraModel, rover: &str, stamp: Time) -> tf2_msgs::TFMessage {
    let m = &camera.mount;
    let transform = geometry_msgs::TransformStamped {
        header: header(0, stamp, &base_frame_id(rover)),
        child_frame_id: camera_frame_id(rover),
        transform: geometry_msgs::Transform {
            translation: geometry_msgs::Vector3 {
                x: m.forward_m,
                y: m.left_m,
                z: m.height_m,
            },
            rotation: quaternion(optical_rotation(m.pitch_rad)),
        },
    };
    tf2_msgs::TFMessage {
        transforms: vec![transform],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosrust::Message;

    fn odom(x: f64, y: f64, yaw: f64, v: f64, w: f64) -> nav_msgs::Odometry {
        let mut m = nav_msgs::Odometry::default();
        m.pose.pose.position.x = x;
        m.pose.pose.position.y = y;
        m.pose.pose.orientation.z = (yaw / 2.0).sin();
        m.pose.pose.orientation.w = (yaw / 2.0).cos();
        m.twist.twist.linear.x = v;
        m.twist.twist.angular.z = w;
        m
    }

    #[test]
    fn odometry_gives_the_pose_and_body_twist() {
        let o = odom_from_msg(&odom(1.5, -0.25, 2.0, 0.3, -0.5), TwistFrame::Body).unwrap();
        assert_eq!((o.pose.x_m, o.pose.y_m), (1.5, -0.25));
        assert!((o.pose.heading_rad - 2.0).abs() < 1e-12);
        assert_eq!(o.speed_mps, 0.3);
        assert!((o.turn_degps - (-0.5f64).to_degrees()).abs() < 1e-12);
        // Headings past 180 degrees come back in (-180, 180].
        let o = odom_from_msg(&odom(0.0, 0.0, 3.5, 0.0, 0.0), TwistFrame::Body).unwrap();
        assert!((o.pose.heading_rad - (3.5 - std::f64::consts::TAU)).abs() < 1e-12);
        // A world-frame twist: heading 90 degrees, driving along +y at 0.2 m/s.
        let mut m = odom(0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        m.twist.twist.linear.y = 0.2;
        let o = odom_from_msg(&m, TwistFrame::World).unwrap();
        assert!((o.speed_mps - 0.2).abs() < 1e-12, "{}", o.speed_mps);
        assert_eq!(odom_from_msg(&m, TwistFrame::Body).unwrap().speed_mps, 0.0);
    }

    #[test]
    fn bad_odometry_is_refused_with_the_field() {
        let odom_from_msg = |m: &nav_msgs::Odometry| odom_from_msg(m, TwistFrame::Body);
        let e = odom_from_msg(&odom(f64::NAN, 0.0, 0.0, 0.0, 0.0)).unwrap_err();
        assert!(e.contains("pose.position.x is NaN"), "{e}");
        let e = odom_from_msg(&odom(0.0, 2e4, 0.0, 0.0, 0.0)).unwrap_err();
        assert!(e.contains("from the arena centre"), "{e}");
        let e = odom_from_msg(&odom(0.0, 0.0, 0.0, 50.0, 0.0)).unwrap_err();
        assert!(e.contains("twist.linear is 50 m/s"), "{e}");
        let mut zero = odom(0.0, 0.0, 0.0, 0.0, 0.0);
        zero.pose.pose.orientation.w = 0.0;
        let e = odom_from_msg(&zero).unwrap_err();
        assert!(e.contains("unit quaternion"), "{e}");
    }

    #[test]
    fn md5_sums_match_ros() {
        // The sums ROS computes for the same definitions (rospy's generated messages on
        // Debian bookworm, and apriltags_ros's generated code).
        assert_eq!(
            sensor_msgs::Image::md5sum(),
            "060021388200f6f0f447d0fcd9c64743"
        );
        assert_eq!(
            sensor_msgs::CameraInfo::md5sum(),
            "c9a58c1b0b154e0e6da7578cb991d214"
        );
        assert_eq!(
            nav_msgs::Odometry::md5sum(),
            "cd5e73d190d741a2f92e81eda573aca7"
        );
        assert_eq!(
            tf2_msgs::TFMessage::md5sum(),
            "94810edda583a504dfda3829e70d7eec"
        );
        assert_eq!(
            apriltags_ros::AprilTagDetectionArray::md5sum(),
            "93c0a301ed9e6633dc34b8117d49ebd4"
        );
    }

    #[test]
    fn the_optical_frame_looks_ahead_and_down() {
        let pitch = 25.0f64.to_radians();
        let q = optical_rotation(pitch);
        // The optical z axis in base-link axes: ahead, tipped down by the pitch.
        let z = q * DVec3::Z;
        assert!((z - DVec3::new(pitch.cos(), 0.0, -pitch.sin())).length() < 1e-12);
        // x is to the right (-y); y points down, tipped back by the pitch.
        assert!((q * DVec3::X - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12);
        let y = q * DVec3::Y;
        assert!(y.z < 0.0 && y.x < 0.0, "{y}");
    }

    #[test]
    fn times_round_trip_in_nanoseconds() {
        let t = time_from_secs(12.345_678_9);
        assert_eq!((t.sec, t.nsec), (12, 345_678_900));
        assert_eq!(time_ns(t), 12_345_678_900);
    }
}
