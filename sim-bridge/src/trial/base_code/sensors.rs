//! What a base-code rover senses besides the cubes its camera reads and its sonars (the world's,
//! [`crate::world::sonar`]): the home plate's tags (the official simulator's collection disk,
//! through the visibility model).

use glam::DVec2;
use rand_chacha::ChaCha8Rng;
use swarmcam_core::scene::HOME_SIZE_M;
use swarmcam_core::Pose2;

use crate::trial::VisibilityModel;

pub use crate::world::sonar::Sonars;

/// The official simulator's home plate's tag centres, world (its collection disk on a plate at
/// the centre: `scene::collection_disk_layout`).
pub fn disk_tags() -> Vec<DVec2> {
    swarmcam_core::scene::collection_disk_layout()
        .iter()
        .map(|t| t.center.truncate())
        .collect()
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

    #[test]
    fn the_disk_has_192_tags_on_its_border() {
        let t = disk_tags();
        assert_eq!(t.len(), 192);
        assert!(t.iter().all(|p| p.abs().max_element() < HOME_SIZE_M / 2.0));
        assert!(t.iter().all(|p| p.abs().max_element() > 0.3));
    }
}
