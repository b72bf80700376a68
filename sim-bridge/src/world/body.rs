//! A rover's body driven one step: the drive's limits, the arena's walls (which hold it) and the
//! other rovers (discs that stop it rather than push or pass through each other).

use glam::DVec2;
use swarmcam_core::Pose2;

use super::BODY_RADIUS_M;
use crate::kinematics::DiffDrive;

/// Where a step took a rover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Driven {
    /// Its pose after the step.
    pub pose: Pose2,
    /// The speed driven (the command within the drive's limits; 0 where another rover
    /// stopped it), m/s.
    pub speed_mps: f64,
    /// The turn rate driven, rad/s counter-clockwise.
    pub turn_radps: f64,
    /// The distance its base link moved, negative backwards, m.
    pub moved_m: f64,
    /// A wall held it.
    pub hit_wall: bool,
    /// Another rover stopped it.
    pub hit_rover: bool,
}

/// Drives the rover at `pose` for `dt_s` with speed `speed_mps` and turn `turn_radps` (clamped
/// to `drive`), in an arena `arena_m` across among rovers at `others`: a wall holds its body
/// inside; another rover it would come closer to than two body radii stops it where it was (it
/// still turns).
pub fn drive_body(
    pose: &Pose2,
    (speed_mps, turn_radps): (f64, f64),
    dt_s: f64,
    drive: &DiffDrive,
    arena_m: f64,
    others: &[Pose2],
) -> Driven {
    let (next, v, w) = drive.step(pose, speed_mps, turn_radps, dt_s);
    let wall = arena_m / 2.0 - BODY_RADIUS_M;
    let free = next.position();
    let mut p = free.clamp(DVec2::splat(-wall), DVec2::splat(wall));
    let hit_wall = p != free;
    let before = pose.position();
    let hit_rover = others.iter().any(|o| {
        let d = o.position();
        p.distance(d) < 2.0 * BODY_RADIUS_M && p.distance(d) < before.distance(d)
    });
    if hit_rover {
        p = before;
    }
    Driven {
        pose: Pose2 {
            x_m: p.x,
            y_m: p.y,
            heading_rad: next.heading_rad,
        },
        speed_mps: if hit_rover { 0.0 } else { v },
        turn_radps: w,
        moved_m: (p - before).length() * v.signum(),
        hit_wall,
        hit_rover,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walls_hold_and_rovers_stop_a_body() {
        let d = DiffDrive::default();
        let free = drive_body(
            &Pose2::new_deg(0.0, 0.0, 0.0),
            (0.2, 0.0),
            1.0,
            &d,
            15.0,
            &[],
        );
        assert!((free.moved_m - 0.2).abs() < 1e-12 && !free.hit_wall && !free.hit_rover);
        let wall = 7.5 - BODY_RADIUS_M;
        let at_wall = drive_body(
            &Pose2::new_deg(wall - 0.05, 0.0, 0.0),
            (0.2, 0.0),
            1.0,
            &d,
            15.0,
            &[],
        );
        assert!(at_wall.hit_wall && (at_wall.pose.x_m - wall).abs() < 1e-12);
        assert!((at_wall.moved_m - 0.05).abs() < 1e-12);
        let other = Pose2::new_deg(0.27, 0.0, 180.0);
        let stopped = drive_body(
            &Pose2::new_deg(0.0, 0.0, 0.0),
            (0.2, 0.5),
            0.1,
            &d,
            15.0,
            &[other],
        );
        assert!(stopped.hit_rover && stopped.moved_m == 0.0 && stopped.speed_mps == 0.0);
        assert!((stopped.pose.heading_rad - 0.05).abs() < 1e-12);
        // Driving away from a rover it touches is allowed.
        let away = drive_body(
            &Pose2::new_deg(0.0, 0.0, 180.0),
            (0.2, 0.0),
            0.1,
            &d,
            15.0,
            &[other],
        );
        assert!(!away.hit_rover && away.moved_m > 0.0);
    }
}
