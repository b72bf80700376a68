//! Detection on a rendered frame, and each detection put on the map: what the bridge, the
//! trial's rendered camera and the ROS node do with every frame.

use glam::DVec2;

use swarmcam_core::detect::{Detection, Detector};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::{self, CameraMapper, GroundMapper, Observation};
use swarmcam_core::Pose2;
use swarmcam_renderer::Frame;

use crate::error::Result;

/// Every tag36h11 tag the detection core finds in a rendered frame.
pub fn detect_frame(detector: &mut Detector, frame: &Frame) -> Result<Vec<Detection>> {
    let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
    Ok(detector.detect(&gray))
}

/// One detection on the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MappedDetection {
    /// Index into the detections it came from.
    pub detection: usize,
    /// Tag id.
    pub id: u32,
    /// Its centre on the ground, world frame, metres.
    pub world_m: DVec2,
}

/// The detections a rover at `pose` maps to the ground with the inverse camera model: cube tags
/// at their centre's height, home tags on the plate ([`map::tag_centre_height_m`]). A
/// detection whose pixel does not reach the ground is left out.
pub fn map_detections(
    mapper: &CameraMapper,
    pose: &Pose2,
    found: &[Detection],
) -> Vec<MappedDetection> {
    found
        .iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let obs = Observation {
                pixel: DVec2::from(d.center_px),
                height_m: map::tag_centre_height_m(d.id),
                corners_px: None,
            };
            let local = mapper.robot_point(&obs).ok()?;
            Some(MappedDetection {
                detection: i,
                id: d.id,
                world_m: map::world_point(pose, &mapper.camera, local),
            })
        })
        .collect()
}
