//! An odometry message's fields as the pose and motion a camera is rendered from, checked:
//! what `swarmcam ros` makes of each `nav_msgs/Odometry` it follows. Kept here, without ROS
//! or a GPU, so that its fuzz target builds alone.

use crate::frames::Pose2;

/// Positions farther out than this are refused (the renderer loses millimetres to
/// single-precision arithmetic beyond it; the arena is 15 m across).
pub const MAX_POSITION_M: f64 = 10_000.0;

/// Forward speeds above this are refused as absurd (a Swarmie drives at most ~0.5 m/s).
pub const MAX_SPEED_MPS: f64 = 20.0;

/// Turn rates above this are refused as absurd (a Swarmie turns at most ~90 deg/s).
pub const MAX_TURN_DEGPS: f64 = 3600.0;

/// The axes an odometry message's twist is written in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TwistAxes {
    /// The rover's own axes: linear x is the forward speed.
    #[default]
    Body,
    /// The arena's axes: the forward speed is the velocity along the heading.
    World,
}

/// The fields of an odometry message that a shot needs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OdometryFields {
    /// `pose.pose.position` (x, y, z), metres.
    pub position: [f64; 3],
    /// `pose.pose.orientation` (x, y, z, w).
    pub orientation: [f64; 4],
    /// `twist.twist.linear` x and y, metres a second.
    pub linear: [f64; 2],
    /// `twist.twist.angular.z`, radians a second.
    pub angular_z: f64,
}

/// Where the rover is and how it moves, from one odometry message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseAndMotion {
    /// The rover's pose on the ground (heading in (-pi, pi]).
    pub pose: Pose2,
    /// Forward speed.
    pub speed_mps: f64,
    /// Turn rate, counter-clockwise, degrees a second.
    pub turn_degps: f64,
}

/// The pose and motion in `fields`, whose twist is in `axes`, or why they cannot be used (a
/// NaN or infinite field, named; a position, speed or turn rate out of bounds; an orientation
/// far from a unit quaternion), in one line.
pub fn pose_and_motion(fields: &OdometryFields, axes: TwistAxes) -> Result<PoseAndMotion, String> {
    let [px, py, pz] = fields.position;
    let [qx, qy, qz, qw] = fields.orientation;
    let [vx, vy] = fields.linear;
    let values = [
        ("pose.position.x", px),
        ("pose.position.y", py),
        ("pose.position.z", pz),
        ("pose.orientation.x", qx),
        ("pose.orientation.y", qy),
        ("pose.orientation.z", qz),
        ("pose.orientation.w", qw),
        ("twist.linear.x", vx),
        ("twist.linear.y", vy),
        ("twist.angular.z", fields.angular_z),
    ];
    if let Some((name, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
        return Err(format!("{name} is {v}"));
    }
    if px.abs() > MAX_POSITION_M || py.abs() > MAX_POSITION_M {
        return Err(format!(
            "position ({px}, {py}) is more than {MAX_POSITION_M} m from the arena centre"
        ));
    }
    let norm = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
    if !(0.5..=2.0).contains(&norm) {
        return Err(format!(
            "orientation quaternion has length {norm}; send a unit quaternion"
        ));
    }
    let (x, y, z, w) = (qx / norm, qy / norm, qz / norm, qw / norm);
    let heading_rad = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    let speed_mps = match axes {
        TwistAxes::Body => vx,
        TwistAxes::World => vx * heading_rad.cos() + vy * heading_rad.sin(),
    };
    if speed_mps.abs() > MAX_SPEED_MPS {
        return Err(format!(
            "twist.linear is {speed_mps} m/s forward (at most {MAX_SPEED_MPS})"
        ));
    }
    let turn_degps = fields.angular_z.to_degrees();
    if turn_degps.abs() > MAX_TURN_DEGPS {
        return Err(format!(
            "twist.angular.z is {} rad/s (at most {MAX_TURN_DEGPS} deg/s)",
            fields.angular_z
        ));
    }
    Ok(PoseAndMotion {
        pose: Pose2 {
            x_m: px,
            y_m: py,
            heading_rad,
        },
        speed_mps,
        turn_degps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn driving(heading_rad: f64, linear: [f64; 2]) -> OdometryFields {
        OdometryFields {
            position: [1.0, -2.0, 0.0],
            orientation: [
                0.0,
                0.0,
                (heading_rad / 2.0).sin(),
                (heading_rad / 2.0).cos(),
            ],
            linear,
            angular_z: 0.5,
        }
    }

    #[test]
    fn a_world_frame_twist_gives_the_speed_along_the_heading() {
        let h = 2.0_f64;
        let v = 0.3;
        let world = driving(h, [v * h.cos(), v * h.sin()]);
        let r = pose_and_motion(&world, TwistAxes::World).unwrap();
        assert!((r.pose.heading_rad - h).abs() < 1e-12 && (r.speed_mps - v).abs() < 1e-12);
        let body = pose_and_motion(&driving(h, [v, 0.0]), TwistAxes::Body).unwrap();
        assert_eq!(body.speed_mps, v);
        assert!((body.turn_degps - 0.5_f64.to_degrees()).abs() < 1e-12);
    }

    #[test]
    fn bad_fields_are_refused_by_name() {
        let mut f = driving(0.0, [0.1, 0.0]);
        f.orientation[2] = f64::NAN;
        assert_eq!(
            pose_and_motion(&f, TwistAxes::Body).unwrap_err(),
            "pose.orientation.z is NaN"
        );
        let mut f = driving(0.0, [0.1, 0.0]);
        f.orientation = [0.0; 4];
        assert!(pose_and_motion(&f, TwistAxes::Body)
            .unwrap_err()
            .contains("unit quaternion"));
        let f = driving(0.0, [MAX_SPEED_MPS * 2.0, 0.0]);
        assert!(pose_and_motion(&f, TwistAxes::Body)
            .unwrap_err()
            .starts_with("twist.linear"));
    }
}
