//! Other Swarmies in the arena (`[[rover]]`): their dimensions, which the renderer's model
//! (`assets/rover.gltf`, written by `make_assets`) is built from, and the checks that keep them
//! clear of the walls, the cubes and each other.

use glam::DVec2;

use crate::error::{Error, Result};

use super::{Cube, CUBE_SIZE_M};

/// The body's collision box, length x width x height: `shared/REFERENCE.md` (the base code's
/// rover model).
pub const ROVER_BODY_M: [f64; 3] = [0.26, 0.205, 0.18];
/// Wheel radius and width.
pub const ROVER_WHEEL_M: [f64; 2] = [0.0575, 0.07];
/// Wheel centres, forward and to the side of the base link: x = +-0.095, y = +-0.135.
pub const ROVER_WHEEL_AT_M: [f64; 2] = [0.095, 0.135];
/// How far ahead of the base link the gripper's fingers reach.
pub const ROVER_GRIPPER_REACH_M: f64 = 0.214;
/// The camera's lens on the body: 0.12 m forward, 0.03 m right, 0.195 m up (the base code's
/// static transform and the report's height).
pub const ROVER_CAMERA_AT_M: [f64; 3] = [0.12, -0.03, 0.195];

/// The rover's footprint in its own frame (x forward, y left), metres: from the back wheels'
/// treads (they stand out behind the 0.26 m body) to the fingers' tips, and out to the
/// wheels' outer faces.
pub const ROVER_FOOTPRINT_M: [[f64; 2]; 2] = [
    [
        -(ROVER_WHEEL_AT_M[0] + ROVER_WHEEL_M[0]),
        -(ROVER_WHEEL_AT_M[1] + ROVER_WHEEL_M[1] / 2.0),
    ],
    [
        ROVER_GRIPPER_REACH_M + 0.01,
        ROVER_WHEEL_AT_M[1] + ROVER_WHEEL_M[1] / 2.0,
    ],
];

/// Another rover: where its base link stands and where it faces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rover {
    /// The base link on the ground (the body's centre between the wheels).
    pub position_m: DVec2,
    /// Heading, counter-clockwise from +x.
    pub heading_rad: f64,
}

impl Rover {
    /// `p` (world, on the ground) in the rover's own frame.
    pub fn to_local(&self, p: DVec2) -> DVec2 {
        let (s, c) = self.heading_rad.sin_cos();
        let d = p - self.position_m;
        DVec2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// The footprint's corners in the world.
    pub fn footprint(&self) -> [DVec2; 4] {
        let [lo, hi] = ROVER_FOOTPRINT_M;
        let (s, c) = self.heading_rad.sin_cos();
        [
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ]
        .map(|[x, y]| self.position_m + DVec2::new(c * x - s * y, s * x + c * y))
    }

    /// Whether a point of the ground lies within `margin` of the footprint.
    pub fn covers(&self, p: DVec2, margin: f64) -> bool {
        let q = self.to_local(p);
        let [lo, hi] = ROVER_FOOTPRINT_M;
        q.x >= lo[0] - margin
            && q.x <= hi[0] + margin
            && q.y >= lo[1] - margin
            && q.y <= hi[1] + margin
    }

    /// The farthest point of the footprint from the base link.
    pub fn radius_m() -> f64 {
        let [lo, hi] = ROVER_FOOTPRINT_M;
        DVec2::new(lo[0].abs().max(hi[0]), hi[1]).length()
    }
}

/// Whether two rovers' footprints overlap.
fn overlap(a: &Rover, b: &Rover) -> bool {
    a.footprint().iter().any(|c| b.covers(*c, 0.0))
        || b.footprint().iter().any(|c| a.covers(*c, 0.0))
}

/// Whether `r` stands inside the walls (`half_inside`: half the arena's inside, if any), off
/// every cube and clear of every rover in `others`.
pub fn rover_fits(r: &Rover, cubes: &[Cube], others: &[Rover], half_inside: Option<f64>) -> bool {
    let inside =
        half_inside.is_none_or(|half| r.footprint().iter().all(|c| c.abs().max_element() <= half));
    inside
        && !cubes
            .iter()
            .any(|c| r.covers(c.position_m, CUBE_SIZE_M / 2.0))
        && !others.iter().any(|o| overlap(r, o))
}

/// Refuses rovers outside the walls (`half_inside`: half the arena's inside, if any), on a
/// cube, or overlapping one another.
pub(super) fn check(
    ctx: &str,
    rovers: &[Rover],
    cubes: &[Cube],
    half_inside: Option<f64>,
) -> Result<()> {
    for (i, r) in rovers.iter().enumerate() {
        let key = format!("rover[{i}].position_m");
        let at = format!("[{}, {}]", r.position_m.x, r.position_m.y);
        if let Some(half) = half_inside {
            if r.footprint().iter().any(|c| c.abs().max_element() > half) {
                return Err(Error::invalid(
                    ctx,
                    key,
                    at,
                    format!("the rover must stand inside the {} m arena", 2.0 * half),
                ));
            }
        }
        if let Some(k) = cubes
            .iter()
            .position(|c| r.covers(c.position_m, CUBE_SIZE_M / 2.0))
        {
            return Err(Error::invalid(
                ctx,
                key,
                at,
                format!("it stands on cube[{k}]; move one of them"),
            ));
        }
        for (j, o) in rovers.iter().enumerate().take(i) {
            if overlap(r, o) {
                return Err(Error::invalid(
                    ctx,
                    key,
                    at,
                    format!("it overlaps rover[{j}]; keep the rovers apart"),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_and_frames() {
        let r = Rover {
            position_m: DVec2::new(1.0, 2.0),
            heading_rad: std::f64::consts::FRAC_PI_2,
        };
        // Facing +y: a point 0.2 m north is straight ahead, under the gripper.
        let q = r.to_local(DVec2::new(1.0, 2.2));
        assert!((q - DVec2::new(0.2, 0.0)).length() < 1e-12);
        assert!(r.covers(DVec2::new(1.0, 2.2), 0.0));
        assert!(!r.covers(DVec2::new(1.0, 2.3), 0.0));
        // 0.17 m to the left (west) is the wheels' outer face.
        assert!(r.covers(DVec2::new(0.831, 2.0), 0.0));
        assert!(!r.covers(DVec2::new(0.82, 2.0), 0.0));
        let f = r.footprint();
        assert!(f.iter().all(|c| r.covers(*c, 1e-9)));
        assert!((Rover::radius_m() - (0.224f64.powi(2) + 0.17f64.powi(2)).sqrt()).abs() < 1e-9);
        // The back wheels' treads stand 0.0225 m out behind the body.
        assert!((ROVER_FOOTPRINT_M[0][0] + 0.1525).abs() < 1e-12);
    }
}
