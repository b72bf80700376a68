//! The rover's motion during an exposure: a differential drive at constant forward speed and
//! turn rate, sampled at sub-frame times inside the shutter interval (motion blur as Blender
//! Cycles does it: integrate the image over time, not smear it by a velocity buffer).

use glam::{DVec2, DVec3};

use crate::camera::CameraModel;
use crate::error::{Error, Result};
use crate::frames::{world_from_camera, Pose2};

/// At most this many sub-frames an exposure.
pub const MAX_SUBFRAMES: usize = 64;
/// Sub-frames are added until consecutive ones move the image by at most this many pixels.
pub const MAX_STEP_PX: f64 = 0.75;
/// Fastest forward speed accepted (the Swarmie tops out near 0.3 m/s; this leaves room).
pub const MAX_SPEED_MPS: f64 = 5.0;
/// Fastest turn accepted, degrees a second.
pub const MAX_TURN_DEGPS: f64 = 720.0;

/// Forward speed and turn rate, constant over the exposure.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Forward speed of the base link.
    pub speed_mps: f64,
    /// Turn rate, counter-clockwise.
    pub turn_radps: f64,
}

impl Motion {
    /// Checks speed and turn rate; an error names them by their `render` flags (`--speed`,
    /// `--turn`: [`Error::rekeyed`] renames them).
    pub fn new(speed_mps: f64, turn_degps: f64) -> Result<Self> {
        if !(speed_mps.is_finite() && speed_mps.abs() <= MAX_SPEED_MPS) {
            return Err(Error::invalid(
                "motion",
                "--speed",
                speed_mps,
                format!("use a finite speed of at most {MAX_SPEED_MPS} m/s either way"),
            ));
        }
        if !(turn_degps.is_finite() && turn_degps.abs() <= MAX_TURN_DEGPS) {
            return Err(Error::invalid(
                "motion",
                "--turn",
                turn_degps,
                format!("use a finite turn rate of at most {MAX_TURN_DEGPS} deg/s either way"),
            ));
        }
        Ok(Motion {
            speed_mps,
            turn_radps: turn_degps.to_radians(),
        })
    }

    /// True when the rover stands still.
    pub fn is_still(&self) -> bool {
        self.speed_mps == 0.0 && self.turn_radps == 0.0
    }

    /// The pose `t_s` seconds after `pose` (negative: before), along the arc.
    pub fn pose_at(&self, pose: &Pose2, t_s: f64) -> Pose2 {
        let (v, w) = (self.speed_mps, self.turn_radps);
        let th0 = pose.heading_rad;
        let th = th0 + w * t_s;
        let d = if (w * t_s).abs() < 1e-9 {
            DVec2::new(th0.cos(), th0.sin()) * (v * t_s)
        } else {
            DVec2::new(th.sin() - th0.sin(), th0.cos() - th.cos()) * (v / w)
        };
        Pose2 {
            x_m: pose.x_m + d.x,
            y_m: pose.y_m + d.y,
            heading_rad: th,
        }
    }
}

/// Sub-frame times of an exposure of `exposure_s` centred on the frame's time 0: the midpoints
/// of `n` equal slices.
pub fn subframe_times(exposure_s: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| ((k as f64 + 0.5) / n as f64 - 0.5) * exposure_s)
        .collect()
}

/// Points whose image motion sets the sub-frame count: the ground 0.5 m and 1 m ahead of the
/// lens at the image centre and edges, in the robot's base frame.
fn probe_points(cam: &CameraModel) -> Vec<DVec3> {
    let m = &cam.mount;
    let mut out = Vec::new();
    for ahead in [0.3, 0.6, 1.2] {
        for side in [-0.4, 0.0, 0.4] {
            out.push(DVec3::new(
                m.forward_m + ahead,
                m.left_m + side * ahead,
                0.0,
            ));
        }
    }
    out
}

/// How far (pixels) the image moves during the exposure: the longest image path of the probe
/// points while the shutter is open.
pub fn image_motion_px(cam: &CameraModel, motion: &Motion, exposure_s: f64) -> f64 {
    if motion.is_still() {
        return 0.0;
    }
    let origin = Pose2::new_deg(0.0, 0.0, 0.0);
    let project = |t: f64, p: DVec3| {
        let cam_from_world = world_from_camera(&motion.pose_at(&origin, t), &cam.mount).inverse();
        cam.project(cam_from_world.transform_point3(p)).ok()
    };
    // Path length in the image, in short steps (points may leave the view on the way), and
    // never less than the turn alone sweeps across the image centre.
    const STEPS: usize = 32;
    let times: Vec<f64> = (0..=STEPS)
        .map(|i| (i as f64 / STEPS as f64 - 0.5) * exposure_s)
        .collect();
    let path = probe_points(cam)
        .into_iter()
        .map(|p| {
            times
                .windows(2)
                .filter_map(|t| Some(project(t[0], p)?.distance(project(t[1], p)?)))
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    let sweep = cam.intrinsics.fx_px * (motion.turn_radps * exposure_s).abs();
    path.max(sweep)
}

/// Sub-frames for an exposure: enough that consecutive ones move the image by at most
/// [`MAX_STEP_PX`], at most [`MAX_SUBFRAMES`]; 1 for a still rover.
pub fn subframe_count(cam: &CameraModel, motion: &Motion, exposure_s: f64) -> usize {
    let px = image_motion_px(cam, motion, exposure_s);
    ((px / MAX_STEP_PX).ceil() as usize).clamp(1, MAX_SUBFRAMES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_motion_is_exact() {
        let m = Motion::new(0.2, 90.0).unwrap();
        let p = m.pose_at(&Pose2::new_deg(0.0, 0.0, 0.0), 1.0);
        // A quarter circle of radius v / w = 0.2 / (pi/2).
        let r = 0.2 / std::f64::consts::FRAC_PI_2;
        assert!((p.x_m - r).abs() < 1e-12 && (p.y_m - r).abs() < 1e-12);
        assert!((p.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let straight = Motion::new(0.3, 0.0)
            .unwrap()
            .pose_at(&Pose2::new_deg(1.0, 1.0, 90.0), 2.0);
        assert!((straight.y_m - 1.6).abs() < 1e-12 && (straight.x_m - 1.0).abs() < 1e-12);
    }

    #[test]
    fn subframes_follow_image_motion() {
        let cam = CameraModel::swarmie();
        let still = Motion::default();
        assert_eq!(subframe_count(&cam, &still, 0.03), 1);
        // Turning at 60 deg/s for 30 ms: 1.8 deg, about 376 * tan(1.8 deg) = 11.8 px at the
        // centre, more towards the edges.
        let turn = Motion::new(0.0, 60.0).unwrap();
        let px = image_motion_px(&cam, &turn, 0.03);
        assert!(px > 11.0 && px < 16.0, "{px}");
        assert_eq!(
            subframe_count(&cam, &turn, 0.03),
            (px / MAX_STEP_PX).ceil() as usize
        );
        let fast = Motion::new(0.0, 720.0).unwrap();
        assert_eq!(subframe_count(&cam, &fast, 0.1), MAX_SUBFRAMES);
        assert_eq!(subframe_times(1.0, 4), vec![-0.375, -0.125, 0.125, 0.375]);
        assert!(Motion::new(f64::NAN, 0.0).is_err());
        assert!(Motion::new(0.0, 1e6).is_err());
    }
}
