//! What a base-code rover senses besides the cubes its camera reads: its three ultrasound
//! sonars (rays against the other rovers' bodies and the arena's walls) and the home plate's
//! tags (the official simulator's collection disk, through the visibility model).

use glam::DVec2;
use rand_chacha::ChaCha8Rng;
use swarmcam_core::frames::standard_normal;
use swarmcam_core::scene::HOME_SIZE_M;
use swarmcam_core::Pose2;

use super::constants::*;
use crate::trial::VisibilityModel;

/// Sonar readings, metres: left, centre, right.
pub type Sonars = [f64; 3];

/// How far along the ray from `o` in direction `d` (unit) it meets the box of half extents
/// `half` centred at `c` and turned by `heading`; `None` if it misses (slabs, in the box's
/// frame).
fn ray_box(o: DVec2, d: DVec2, c: DVec2, heading: f64, half: [f64; 2]) -> Option<f64> {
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
fn ray_walls(o: DVec2, d: DVec2, wall_m: f64) -> f64 {
    let mut t = f64::INFINITY;
    for k in 0..2 {
        if d[k].abs() > 1e-12 {
            let w = wall_m * d[k].signum();
            t = t.min(((w - o[k]) / d[k]).max(0.0));
        }
    }
    t
}

/// The three sonars of the rover at `pose` among the `others` (poses of the other rovers)
/// in an arena whose walls stand `wall_m` from the centre: each the nearest of its three rays,
/// with the plugin's Gaussian noise, within its range.
pub fn sonars(pose: &Pose2, others: &[Pose2], wall_m: f64, rng: &mut ChaCha8Rng) -> Sonars {
    let (s, c) = pose.heading_rad.sin_cos();
    let ahead = DVec2::new(c, s);
    let mounts = [
        (SONAR_Y_M, SONAR_YAW_RAD),
        (0.0, 0.0),
        (-SONAR_Y_M, -SONAR_YAW_RAD),
    ];
    mounts.map(|(y, yaw)| {
        let o = pose.position() + ahead * SONAR_X_M + ahead.perp() * y;
        let mut near = f64::INFINITY;
        for spread in [-SONAR_SPREAD_RAD, 0.0, SONAR_SPREAD_RAD] {
            let d = DVec2::from_angle(pose.heading_rad + yaw + spread);
            near = near.min(ray_walls(o, d, wall_m));
            for r in others {
                if let Some(t) = ray_box(o, d, r.position(), r.heading_rad, BODY_HALF_M) {
                    near = near.min(t);
                }
            }
        }
        (near + standard_normal(rng) * SONAR_NOISE_M).clamp(SONAR_MIN_M, SONAR_MAX_M)
    })
}

/// The official simulator's home plate's tag centres, world (the collection disk's border,
/// [`DISK_BORDER`] deep on a [`DISK_GRID`] grid, on a plate at the centre).
pub fn disk_tags() -> Vec<DVec2> {
    let pitch = HOME_SIZE_M / DISK_GRID as f64;
    let mut out = Vec::new();
    for j in 0..DISK_GRID {
        for i in 0..DISK_GRID {
            let edge = i.min(j).min(DISK_GRID - 1 - i).min(DISK_GRID - 1 - j);
            if edge < DISK_BORDER {
                let at = |k: usize| -HOME_SIZE_M / 2.0 + (k as f64 + 0.5) * pitch;
                out.push(DVec2::new(at(i), at(j)));
            }
        }
    }
    out
}

/// Home tags a frame reads, each as whether it is right of the camera (its camera x plus
/// `offset_m` positive, as the base code sorts them); the visibility model's chance for a tag
/// flat on the ground, seen at a slant (a cube's top tag's).
pub fn home_tags_read(
    model: &VisibilityModel,
    tags: &[DVec2],
    pose: &Pose2,
    turn_radps: f64,
    offset_m: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<bool> {
    use rand::Rng;
    if pose.position().length() > HOME_SIZE_M + model.trapezoid.far_m + 0.5 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for &t in tags {
        let Some(c) = model.flat_tag(pose, t) else {
            continue;
        };
        if rng.random::<f64>() < model.read_chance(&c, turn_radps) {
            let local = pose.to_local(t);
            out.push(-(local.y - model.lens_left_m) + offset_m > 0.0);
        }
    }
    out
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
        let other = Pose2::new_deg(0.6, 0.0, 90.0);
        let [l, c, r] = sonars(&me, &[other], 7.5, &mut rng);
        assert!((c - 0.3475).abs() < 0.03, "{c}");
        assert!(l < SONAR_TRIGGER_M && r < SONAR_TRIGGER_M, "{l} {r}");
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

    #[test]
    fn the_disk_has_192_tags_on_its_border() {
        let t = disk_tags();
        assert_eq!(t.len(), 192);
        assert!(t.iter().all(|p| p.abs().max_element() < HOME_SIZE_M / 2.0));
        assert!(t.iter().all(|p| p.abs().max_element() > 0.3));
    }
}
