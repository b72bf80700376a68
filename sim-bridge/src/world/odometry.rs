//! What a simulated rover believes of its own motion, as the official simulator's rover has it:
//! wheel odometry (Gazebo's skid-steer plugin, `/NAME/odom`), the odometry filter
//! (robot_localization fusing the wheels' forward speed with the IMU's yaw,
//! `/NAME/odom/filtered`, frame `NAME/odom`) and the map filter (the same with GPS,
//! `/NAME/odom/ekf`, frame `NAME/map`). Both frames start at the rover's start position with the
//! world's axes (the IMU's yaw is absolute), as robot_localization starts them.
//!
//! [`OdometryModel::Ideal`]: every estimate is the truth. [`OdometryModel::Drift`], a model
//! (not robot_localization's filter itself):
//! - each wheel side slips by its own fixed fraction, drawn once per rover with standard
//!   deviation [`WHEEL_SLIP_SD`], plus white noise of [`WHEEL_NOISE_SD`] of each step's travel;
//!   the wheel odometry's heading is the wheels' difference over the track, so it drifts;
//! - the IMU's yaw is the true yaw plus a first-order Gauss-Markov error (hector's IMU plugin:
//!   standard deviation [`IMU_HEADING_DRIFT_RAD`], correlation time [`IMU_DRIFT_TIME_S`]) and
//!   white noise of [`IMU_HEADING_NOISE_RAD`]; the odometry filter integrates the wheels' mean
//!   travel along it;
//! - the map filter is the truth plus a first-order Gauss-Markov position error of
//!   [`GPS_DRIFT_M`] (hector's GPS plugin's drift; its 0.4-0.5 m of white noise averaged out by
//!   the filter) with correlation time [`GPS_DRIFT_TIME_S`], and the IMU's yaw.

use glam::DVec2;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use swarmcam_core::frames::{standard_normal, wrap_angle};
use swarmcam_core::Pose2;

use crate::kinematics::WHEEL_TRACK_M;

/// Each wheel side's fixed slip, standard deviation (a fraction of its travel).
pub const WHEEL_SLIP_SD: f64 = 0.02;
/// Each wheel side's white noise, standard deviation (a fraction of each step's travel).
pub const WHEEL_NOISE_SD: f64 = 0.01;
/// hector IMU `headingDrift`: the yaw error's standard deviation, rad.
pub const IMU_HEADING_DRIFT_RAD: f64 = 0.01;
/// hector's default drift frequency, 1/3600 Hz: the yaw error's correlation time, s.
pub const IMU_DRIFT_TIME_S: f64 = 3600.0;
/// hector IMU `headingGaussianNoise`, rad.
pub const IMU_HEADING_NOISE_RAD: f64 = 0.01;
/// hector GPS `drift` (0.1 m): the map filter's position error, standard deviation, m.
pub const GPS_DRIFT_M: f64 = 0.1;
/// The map filter's position error's correlation time (hector's default drift frequency), s.
pub const GPS_DRIFT_TIME_S: f64 = 3600.0;

/// Which odometry the rovers have.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum OdometryModel {
    /// Every estimate is the truth.
    Ideal,
    /// Wheel slip, and the IMU's and GPS's drift (the module's model).
    #[default]
    Drift,
}

/// A rover's estimates: poses in their frames (origin at the start position, world axes).
#[derive(Clone, Debug)]
pub struct Odometry {
    model: OdometryModel,
    start: DVec2,
    /// Wheel odometry, frame `odom`.
    pub wheels: Pose2,
    /// The odometry filter, frame `odom`.
    pub filtered: Pose2,
    /// The map filter, frame `map`.
    pub map: Pose2,
    /// The IMU's yaw, rad (world).
    pub imu_yaw_rad: f64,
    slip: [f64; 2],
    yaw_error: f64,
    gps_error: DVec2,
    truth: Pose2,
}

impl Odometry {
    /// The estimates of a rover at `start`; draws its wheels' slips.
    pub fn new(model: OdometryModel, start: &Pose2, rng: &mut ChaCha8Rng) -> Self {
        let at_origin = Pose2 {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: start.heading_rad,
        };
        let slip = match model {
            OdometryModel::Ideal => [0.0; 2],
            OdometryModel::Drift => [
                standard_normal(rng) * WHEEL_SLIP_SD,
                standard_normal(rng) * WHEEL_SLIP_SD,
            ],
        };
        Odometry {
            model,
            start: start.position(),
            wheels: at_origin,
            filtered: at_origin,
            map: at_origin,
            imu_yaw_rad: start.heading_rad,
            slip,
            yaw_error: 0.0,
            gps_error: DVec2::ZERO,
            truth: *start,
        }
    }

    /// The true pose in the estimates' frames.
    pub fn truth_in_frame(&self) -> Pose2 {
        Pose2 {
            x_m: self.truth.x_m - self.start.x,
            y_m: self.truth.y_m - self.start.y,
            heading_rad: self.truth.heading_rad,
        }
    }

    /// The rover drove to `now`, its base link `moved_m` (negative backwards) and turning
    /// `turned_rad`, in `dt_s`.
    pub fn advance(
        &mut self,
        now: &Pose2,
        moved_m: f64,
        turned_rad: f64,
        dt_s: f64,
        rng: &mut ChaCha8Rng,
    ) {
        self.truth = *now;
        if self.model == OdometryModel::Ideal {
            let t = self.truth_in_frame();
            (self.wheels, self.filtered, self.map) = (t, t, t);
            self.imu_yaw_rad = now.heading_rad;
            return;
        }
        // Each side's travel, slipped and noisy.
        let half = turned_rad * WHEEL_TRACK_M / 2.0;
        let mut side = [moved_m - half, moved_m + half];
        for (k, s) in side.iter_mut().enumerate() {
            *s *= 1.0 + self.slip[k] + standard_normal(rng) * WHEEL_NOISE_SD;
        }
        let ds = (side[0] + side[1]) / 2.0;
        let dh = (side[1] - side[0]) / WHEEL_TRACK_M;
        let w = &mut self.wheels;
        let mid = w.heading_rad + dh / 2.0;
        w.x_m += ds * mid.cos();
        w.y_m += ds * mid.sin();
        w.heading_rad = wrap_angle(w.heading_rad + dh);
        // The IMU's yaw error: Gauss-Markov, then white noise on each reading.
        let a = (-dt_s / IMU_DRIFT_TIME_S).exp();
        self.yaw_error = a * self.yaw_error
            + (1.0 - a * a).sqrt() * IMU_HEADING_DRIFT_RAD * standard_normal(rng);
        let yaw = wrap_angle(now.heading_rad + self.yaw_error);
        self.imu_yaw_rad = wrap_angle(yaw + IMU_HEADING_NOISE_RAD * standard_normal(rng));
        let f = &mut self.filtered;
        let mid = f.heading_rad + wrap_angle(yaw - f.heading_rad) / 2.0;
        f.x_m += ds * mid.cos();
        f.y_m += ds * mid.sin();
        f.heading_rad = yaw;
        let g = (-dt_s / GPS_DRIFT_TIME_S).exp();
        let kick = DVec2::new(standard_normal(rng), standard_normal(rng));
        self.gps_error = g * self.gps_error + (1.0 - g * g).sqrt() * GPS_DRIFT_M * kick;
        let t = self.truth_in_frame();
        self.map = Pose2 {
            x_m: t.x_m + self.gps_error.x,
            y_m: t.y_m + self.gps_error.y,
            heading_rad: yaw,
        };
    }

    /// `map -> odom`: the transform taking odom-frame points to the map frame, so that the
    /// odometry filter's pose lands on the map filter's (x, y, yaw).
    pub fn map_to_odom(&self) -> Pose2 {
        let yaw = wrap_angle(self.map.heading_rad - self.filtered.heading_rad);
        let rotated = DVec2::from_angle(yaw).rotate(self.filtered.position());
        Pose2 {
            x_m: self.map.x_m - rotated.x,
            y_m: self.map.y_m - rotated.y,
            heading_rad: yaw,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn drive(model: OdometryModel, seconds: f64) -> Odometry {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let start = Pose2::new_deg(1.3, 0.0, 180.0);
        let mut o = Odometry::new(model, &start, &mut rng);
        let mut pose = start;
        let dt = 0.01;
        // A circle of radius 1 m at 0.2 m/s.
        for _ in 0..(seconds / dt) as usize {
            let (v, w) = (0.2, 0.2);
            let next = swarmcam_core::motion::Motion {
                speed_mps: v,
                turn_radps: w,
            }
            .pose_at(&pose, dt);
            let moved = next.position().distance(pose.position());
            o.advance(&next, moved, w * dt, dt, &mut rng);
            pose = next;
        }
        o
    }

    #[test]
    fn ideal_odometry_is_the_truth_from_the_start() {
        let o = drive(OdometryModel::Ideal, 20.0);
        let t = o.truth_in_frame();
        for p in [o.wheels, o.filtered, o.map] {
            assert!(p.position().distance(t.position()) < 1e-12);
        }
        let m = o.map_to_odom();
        assert!(m.position().length() < 1e-12 && m.heading_rad.abs() < 1e-12);
    }

    /// Drift: the wheels' own heading wanders off; the filter, steered by the IMU, stays
    /// within a few per cent of the distance driven; map -> odom puts the filter's pose on the
    /// map's.
    #[test]
    fn drift_grows_with_distance_and_map_to_odom_closes_the_loop() {
        let o = drive(OdometryModel::Drift, 60.0);
        let t = o.truth_in_frame();
        let driven = 0.2 * 60.0;
        let wheel_err = o.wheels.position().distance(t.position());
        let filt_err = o.filtered.position().distance(t.position());
        assert!(filt_err > 1e-4 && filt_err < 0.06 * driven, "{filt_err}");
        assert!(wheel_err > filt_err, "{wheel_err} {filt_err}");
        assert!(o.map.position().distance(t.position()) < 0.5);
        let m = o.map_to_odom();
        let p = DVec2::from_angle(m.heading_rad).rotate(o.filtered.position()) + m.position();
        assert!(p.distance(o.map.position()) < 1e-9);
    }
}
