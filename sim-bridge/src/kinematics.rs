//! A Swarmie's differential drive: two wheel pairs 0.27 m apart (wheels at y = +-0.135 m,
//! `shared/REFERENCE.md`), each side's speed limited, so that forward speed and turn rate trade
//! against each other. Commands are clamped to what the wheels can do, then integrated exactly
//! along the arc they describe.

use swarmcam_core::motion::Motion;
use swarmcam_core::Pose2;

/// Distance between the left and right wheels: wheels at y = +-0.135 m.
pub const WHEEL_TRACK_M: f64 = 0.27;
/// Fastest a wheel side drives the ground: the base code drives at up to about 0.3 m/s
/// straight; its wheels top out a little above that. An assumed limit, named here.
pub const MAX_WHEEL_SPEED_MPS: f64 = 0.35;

/// A differential drive's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffDrive {
    /// Wheel separation.
    pub track_m: f64,
    /// Fastest wheel speed either way.
    pub max_wheel_mps: f64,
}

impl Default for DiffDrive {
    fn default() -> Self {
        DiffDrive {
            track_m: WHEEL_TRACK_M,
            max_wheel_mps: MAX_WHEEL_SPEED_MPS,
        }
    }
}

impl DiffDrive {
    /// The fastest turn on the spot, rad/s.
    pub fn max_turn_radps(&self) -> f64 {
        2.0 * self.max_wheel_mps / self.track_m
    }

    /// The command (speed m/s, turn rad/s) clamped to the wheels: when a wheel would exceed
    /// its limit both are scaled down together, keeping the arc's curvature. Non-finite values
    /// count as zero.
    pub fn clamp(&self, speed_mps: f64, turn_radps: f64) -> (f64, f64) {
        let v = if speed_mps.is_finite() {
            speed_mps
        } else {
            0.0
        };
        let w = if turn_radps.is_finite() {
            turn_radps
        } else {
            0.0
        };
        let half = w * self.track_m / 2.0;
        let fastest = (v - half).abs().max((v + half).abs());
        if fastest <= self.max_wheel_mps {
            (v, w)
        } else {
            let k = self.max_wheel_mps / fastest;
            (v * k, w * k)
        }
    }

    /// The pose after driving `dt_s` seconds from `pose` with the (clamped) command, and the
    /// command actually driven.
    pub fn step(
        &self,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        dt_s: f64,
    ) -> (Pose2, f64, f64) {
        let (v, w) = self.clamp(speed_mps, turn_radps);
        let m = Motion {
            speed_mps: v,
            turn_radps: w,
        };
        (m.pose_at(pose, dt_s), v, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheels_limit_speed_and_turn_together() {
        let d = DiffDrive::default();
        assert_eq!(d.clamp(0.2, 0.0), (0.2, 0.0));
        let (v, w) = d.clamp(1.0, 0.0);
        assert!((v - MAX_WHEEL_SPEED_MPS).abs() < 1e-12 && w == 0.0);
        // On the spot: each wheel at the limit.
        let (v, w) = d.clamp(0.0, 100.0);
        assert!(v == 0.0 && (w - d.max_turn_radps()).abs() < 1e-9);
        // An arc keeps its curvature.
        let (v, w) = d.clamp(0.3, 2.0);
        assert!((w / v - 2.0 / 0.3).abs() < 1e-9);
        assert!((v + w * WHEEL_TRACK_M / 2.0 - MAX_WHEEL_SPEED_MPS).abs() < 1e-9);
        assert_eq!(d.clamp(f64::NAN, f64::INFINITY), (0.0, 0.0));
    }

    #[test]
    fn a_full_circle_comes_back() {
        let d = DiffDrive::default();
        let start = Pose2::new_deg(1.0, 2.0, 30.0);
        let w = 0.5;
        let (end, _, _) = d.step(&start, 0.1, w, std::f64::consts::TAU / w);
        assert!((end.x_m - 1.0).abs() < 1e-9 && (end.y_m - 2.0).abs() < 1e-9);
        // Straight: 0.2 m/s for 2 s along 30 deg.
        let (end, _, _) = d.step(&start, 0.2, 0.0, 2.0);
        assert!((end.x_m - (1.0 + 0.4 * 30f64.to_radians().cos())).abs() < 1e-12);
    }
}
