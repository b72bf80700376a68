//! A Swarmie's three ultrasound sonars, as the official simulator's model has them (hector's
//! sonar plugin on a Gazebo ray sensor): each three horizontal rays 0.16 m above the ground,
//! meeting the arena's walls and solid boxes (rovers' bodies, a cube raised in a gripper). Cubes
//! on the ground (0.05 m) are under the rays, as in Gazebo, whose ray sensor has one vertical
//! sample.

use glam::DVec2;
use rand_chacha::ChaCha8Rng;
use swarmcam_core::frames::standard_normal;
use swarmcam_core::scene::CUBE_SIZE_M;
use swarmcam_core::Pose2;

use super::{BODY_HALF_M, GRIPPER_AHEAD_M};

/// `us_x`: the sonars stand this far ahead of the base link.
pub const SONAR_X_M: f64 = 0.15;
/// `us_y`: the side sonars this far left and right.
pub const SONAR_Y_M: f64 = 0.07;
/// `us_yaw`: the side sonars look this far out.
pub const SONAR_YAW_RAD: f64 = 0.43633;
/// `min_angle` / `max_angle`: each sonar is three rays, at 0 and +- this.
pub const SONAR_SPREAD_RAD: f64 = 0.478;
/// `range max`.
pub const SONAR_MAX_M: f64 = 3.0;
/// `range min`.
pub const SONAR_MIN_M: f64 = 0.01;
/// `gaussianNoise` of the hector sonar plugin, m.
pub const SONAR_NOISE_M: f64 = 0.005;
/// `update_rate`: sonar readings a second.
pub const SONAR_HZ: f64 = 5.0;
/// The sonars are 0.053 m above the base link, itself 0.107 m up: 0.16 m above the ground, over
/// the 0.05 m cubes. Only rovers, walls and a raised cube reflect them.
pub const SONAR_HEIGHT_M: f64 = 0.16;
/// The sonars' mounts: (left offset, yaw) of the left, centre and right sonar.
pub const SONAR_MOUNTS: [(f64, f64); 3] = [
    (SONAR_Y_M, SONAR_YAW_RAD),
    (0.0, 0.0),
    (-SONAR_Y_M, -SONAR_YAW_RAD),
];

/// Sonar readings, metres: left, centre, right.
pub type Sonars = [f64; 3];

/// A box the sonars' rays meet: its centre, heading and half extents (length, width).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solid {
    /// Centre, world.
    pub centre: DVec2,
    /// Heading of its length, radians.
    pub heading_rad: f64,
    /// Half its length and half its width.
    pub half_m: [f64; 2],
}

impl Solid {
    /// A rover's collision box at `pose`.
    pub fn rover(pose: &Pose2) -> Self {
        Solid {
            centre: pose.position(),
            heading_rad: pose.heading_rad,
            half_m: BODY_HALF_M,
        }
    }

    /// A cube raised between the fingers of the rover at `pose`: in front of its centre sonar.
    pub fn raised_cube(pose: &Pose2) -> Self {
        Solid {
            centre: pose.position() + DVec2::from_angle(pose.heading_rad) * GRIPPER_AHEAD_M,
            heading_rad: pose.heading_rad,
            half_m: [CUBE_SIZE_M / 2.0; 2],
        }
    }
}

/// How far along the ray from `o` in direction `d` (unit) it meets the box of half extents
/// `half` centred at `c` and turned by `heading`; `None` if it misses (slabs, in the box's
/// frame).
pub fn ray_box(o: DVec2, d: DVec2, c: DVec2, heading: f64, half: [f64; 2]) -> Option<f64> {
    let (s, co) = heading.sin_cos();
    let to_local = |v: DVec2| DVec2::new(co * v.x + s * v.y, -s * v.x + co * v.y);
    let (lo, ld) = (to_local(o - c), to_local(d));
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..2 {
        let (p, v, h) = (lo[k], ld[k], half[k]);
        if v.abs() < 1e-12 {
            if p.abs() > h {
                return None;
            }
            continue;
        }
        let (a, b) = ((-h - p) / v, (h - p) / v);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
        if t0 > t1 {
            return None;
        }
    }
    Some(t0)
}

/// How far along the ray from `o` (inside the arena) in direction `d` it meets the walls,
/// whose inner faces are `wall_m` from the centre.
pub fn ray_walls(o: DVec2, d: DVec2, wall_m: f64) -> f64 {
    let mut t = f64::INFINITY;
    for k in 0..2 {
        if d[k].abs() > 1e-12 {
            let w = wall_m * d[k].signum();
            t = t.min(((w - o[k]) / d[k]).max(0.0));
        }
    }
    t
}

/// The true distances (no noise, not clamped) each sonar of the rover at `pose` measures: the
/// nearest of its three rays to the walls (`wall_m` from the centre) and the `solids`.
pub fn sonar_distances(pose: &Pose2, solids: &[Solid], wall_m: f64) -> Sonars {
    let (s, c) = pose.heading_rad.sin_cos();
    let ahead = DVec2::new(c, s);
    SONAR_MOUNTS.map(|(y, yaw)| {
        let o = pose.position() + ahead * SONAR_X_M + ahead.perp() * y;
        let mut near = f64::INFINITY;
        for spread in [-SONAR_SPREAD_RAD, 0.0, SONAR_SPREAD_RAD] {
            let d = DVec2::from_angle(pose.heading_rad + yaw + spread);
            near = near.min(ray_walls(o, d, wall_m));
            for b in solids {
                if let Some(t) = ray_box(o, d, b.centre, b.heading_rad, b.half_m) {
                    near = near.min(t);
                }
            }
        }
        near
    })
}

/// The three sonars of the rover at `pose` among `solids` in an arena whose walls stand
/// `wall_m` from the centre: each the nearest of its three rays, with the plugin's Gaussian
/// noise, within its range.
pub fn sonars(pose: &Pose2, solids: &[Solid], wall_m: f64, rng: &mut ChaCha8Rng) -> Sonars {
    sonar_distances(pose, solids, wall_m)
        .map(|near| (near + standard_normal(rng) * SONAR_NOISE_M).clamp(SONAR_MIN_M, SONAR_MAX_M))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rays_meet_boxes_and_walls_where_they_should() {
        // A box 1 m ahead, 0.26 long: its near face at 0.87 m.
        let t = ray_box(
            DVec2::ZERO,
            DVec2::X,
            DVec2::new(1.0, 0.0),
            0.0,
            BODY_HALF_M,
        );
        assert!((t.unwrap() - 0.87).abs() < 1e-12);
        // Turned 90 deg, its near face is its side: 1 - 0.1025.
        let t = ray_box(
            DVec2::ZERO,
            DVec2::X,
            DVec2::new(1.0, 0.0),
            std::f64::consts::FRAC_PI_2,
            BODY_HALF_M,
        );
        assert!((t.unwrap() - 0.8975).abs() < 1e-4);
        assert!(ray_box(
            DVec2::ZERO,
            DVec2::Y,
            DVec2::new(1.0, 0.0),
            0.0,
            BODY_HALF_M
        )
        .is_none());
        assert!((ray_walls(DVec2::new(1.0, 0.0), DVec2::X, 7.5) - 6.5).abs() < 1e-12);
        let d = DVec2::from_angle(std::f64::consts::FRAC_PI_4);
        assert!((ray_walls(DVec2::ZERO, d, 7.5) - 7.5 * 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn sonars_see_a_rover_ahead_and_the_wall() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let me = Pose2::new_deg(0.0, 0.0, 0.0);
        // A rover 0.6 m ahead, across: the centre sonar (0.15 m ahead) sees it at ~0.35 m.
        let other = Solid::rover(&Pose2::new_deg(0.6, 0.0, 90.0));
        let [l, c, r] = sonars(&me, &[other], 7.5, &mut rng);
        assert!((c - 0.3475).abs() < 0.03, "{c}");
        assert!(l < 0.8 && r < 0.8, "{l} {r}");
        // Nothing near: all out of range but the wall 1 m ahead.
        let at_wall = Pose2::new_deg(6.35, 0.0, 0.0);
        let [l, c, r] = sonars(&at_wall, &[], 7.5, &mut rng);
        // Each side sonar's inner ray looks 2 deg off straight ahead.
        for x in [l, c, r] {
            assert!((x - 1.0).abs() < 0.03, "{l} {c} {r}");
        }
        let [l, c, r] = sonars(&me, &[], 7.5, &mut rng);
        assert!(l.min(c).min(r) == SONAR_MAX_M);
    }

    /// A raised cube blocks the centre sonar alone, at the gap between the sonar and the cube's
    /// near face.
    #[test]
    fn a_raised_cube_blocks_only_the_centre_sonar() {
        let me = Pose2::new_deg(0.0, 0.0, 30.0);
        let [l, c, r] = sonar_distances(&me, &[Solid::raised_cube(&me)], 7.5);
        let gap = GRIPPER_AHEAD_M - CUBE_SIZE_M / 2.0 - SONAR_X_M;
        assert!((c - gap).abs() < 1e-9, "{c} {gap}");
        assert!(l > 1.0 && r > 1.0, "{l} {r}");
    }
}
