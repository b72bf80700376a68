//! Ground-truth labels for a rendered frame: every tag face in view, with its corners in the
//! C AprilTag library's order and pixel convention, and how much of it the render shows.

use glam::{DAffine3, DMat3, DQuat, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, Distortion, Intrinsics};
use crate::frames::{world_from_camera, Pose2};
use crate::scene::{Face, Scene, TagFace, TagObject, TAG_SIZE_M};

mod read;
mod rovers;
pub use read::{read_by, set_read, BlurClass, READ_CORNER_TOLERANCE_PX};
pub use rovers::{rover_labels, Rle, RoverLabel};

/// The family of every tag swarmcam prints.
pub const TAG_FAMILY: &str = "tag36h11";

/// A tag counts as labelled (readable in principle) when it is wholly in view and its image is
/// at least this many pixels on its shorter side: the tags sweeps count and detectors are
/// scored on.
pub const MIN_LABELLED_SIDE_PX: f64 = 10.0;

/// Samples across each side of a tag's black square for [`TagLabel::visible_fraction`].
pub const VISIBILITY_SAMPLES: usize = 8;
/// A sample is hidden when the rendered surface is nearer than it by more than this...
pub const VISIBILITY_TOLERANCE_M: f64 = 0.003;
/// ...plus this fraction of its range (depth-buffer and pixel-footprint slack).
pub const VISIBILITY_TOLERANCE_FRACTION: f64 = 0.005;

/// The range (metres from the lens) of the surface seen at each pixel: the renderer's
/// depth output. `f32::INFINITY` where nothing was hit.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeImage {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major ranges.
    pub range_m: Vec<f32>,
}

impl RangeImage {
    /// The range at the pixel containing `px` (AprilTag convention), if inside the image.
    pub fn at(&self, px: DVec2) -> Option<f32> {
        if px.x < 0.0 || px.y < 0.0 {
            return None;
        }
        let (x, y) = (px.x as u32, px.y as u32);
        (x < self.width && y < self.height).then(|| self.range_m[(y * self.width + x) as usize])
    }
}

/// One tag face in view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TagLabel {
    /// tag36h11 id.
    pub id: u32,
    /// What it is on.
    pub object: TagObject,
    /// Which face of the object.
    pub face: Face,
    /// The black square's corners, AprilTag order and pixel convention (centres at +0.5).
    pub corners_px: [[f64; 2]; 4],
    /// The tag centre's projection.
    pub center_px: [f64; 2],
    /// From the lens to the tag centre.
    pub distance_m: f64,
    /// Share of the black square the render shows: sample points that are inside the image
    /// and not behind a nearer surface in the depth output.
    pub visible_fraction: f64,
    /// How far the tag's centre moved in the image while the shutter was open (its image path
    /// length), pixels; 0 for a still rover.
    #[serde(default)]
    pub blur_px: f64,
    /// The tag family, [`TAG_FAMILY`].
    pub family: String,
    /// The side of the tag's black square (the size AprilTag's pose estimate takes).
    pub size_m: f64,
    /// The tag's pose in the camera frame at the frame's time (the middle of the exposure).
    pub pose_camera: TagPose,
    /// Per corner, in `corners_px`'s order: inside the image and not behind a nearer surface
    /// in the depth output (the test `visible_fraction` applies to its samples).
    pub corners_visible: [bool; 4],
    /// x, y, width, height of the black square clipped to the image, pixels: the COCO box.
    pub bbox_px: [f64; 4],
    /// Whether the detection core ([`crate::detect::Detector`] at its defaults, as `swarmcam
    /// detect` runs it) decodes this tag in this very frame: a detection of its id with every
    /// corner within [`READ_CORNER_TOLERANCE_PX`] of the label's ([`read_by`]). False in
    /// label files written before swarmcam recorded it.
    #[serde(default)]
    pub read: bool,
    /// That detection's decision margin (the library's confidence: the mean contrast of the
    /// decoded bits); `None` when the tag is not read.
    #[serde(default)]
    pub decision_margin: Option<f64>,
}

/// A tag's pose in the OpenCV camera frame (x right, y down, z forward from the lens), of the
/// tag frame AprilTag's pose estimate uses: origin at the tag's centre, x along the tag
/// image's rows (to the right on the page), y down its columns, z = x cross y, into the tag
/// (away from a camera that reads it). The black square's corners, in `corners_px`'s order,
/// are at (-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0) for s = `size_m`, the
/// object points OpenCV's `SOLVEPNP_IPPE_SQUARE` takes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TagPose {
    /// The rotation from the tag frame to the camera frame, row-major: a point p in the tag
    /// frame is at `R p + t_m` in the camera frame.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// The same rotation as a Rodrigues vector (axis times angle in radians, the angle in
    /// 0..=pi), as `cv2.Rodrigues` and `cv2.solvePnP` give it.
    pub rvec: [f64; 3],
    /// The tag's centre in the camera frame.
    pub t_m: [f64; 3],
}

impl TagPose {
    /// The pose of `face` in the camera frame of `cam_from_world`.
    pub fn of(face: &TagFace, cam_from_world: &DAffine3) -> Self {
        let tag_to_world = DMat3::from_cols(face.right, face.down, face.right.cross(face.down));
        let m = cam_from_world.matrix3 * tag_to_world;
        let q = DQuat::from_mat3(&m).normalize();
        // The same rotation with w >= 0 has its angle in 0..=pi.
        let q = if q.w < 0.0 { -q } else { q };
        TagPose {
            r: [0, 1, 2].map(|i| [m.x_axis[i], m.y_axis[i], m.z_axis[i]]),
            rvec: q.to_scaled_axis().to_array(),
            t_m: cam_from_world.transform_point3(face.center).to_array(),
        }
    }
}

impl TagLabel {
    /// The shorter of the black square's first two sides in the image, pixels.
    pub fn short_side_px(&self) -> f64 {
        let c = self.corners_px.map(DVec2::from);
        (c[1] - c[0]).length().min((c[0] - c[3]).length())
    }

    /// Whether the tag counts as labelled: wholly visible, its shorter side at least
    /// [`MIN_LABELLED_SIDE_PX`] (a tag a detector could be asked to read).
    pub fn is_labelled(&self) -> bool {
        self.visible_fraction == 1.0 && self.short_side_px() >= MIN_LABELLED_SIDE_PX
    }

    /// Whether any of the black square shows inside the image (its clipped box is not empty):
    /// the tags COCO annotates and datasets count.
    pub fn shows_in_image(&self) -> bool {
        self.bbox_px[2] > 0.0
    }

    /// A label of a cube's tag `id` with only its corners and their visibility known (the
    /// rest made up): for tests of what is made from corners.
    #[cfg(test)]
    pub(crate) fn with_corners(id: u32, corners_px: [[f64; 2]; 4], visible: [bool; 4]) -> Self {
        TagLabel {
            id,
            object: TagObject::Cube { index: 0 },
            face: Face::PlusX,
            corners_px,
            center_px: [0.0, 0.0],
            distance_m: 1.0,
            visible_fraction: 1.0,
            blur_px: 0.0,
            family: TAG_FAMILY.into(),
            size_m: TAG_SIZE_M,
            pose_camera: TagPose {
                r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                rvec: [0.0; 3],
                t_m: [0.0, 0.0, 1.0],
            },
            corners_visible: visible,
            bbox_px: [0.0; 4],
            read: false,
            decision_margin: None,
        }
    }
}

/// The rover pose as labels record it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseLabel {
    /// World x of the base link.
    pub x_m: f64,
    /// World y of the base link.
    pub y_m: f64,
    /// Heading, counter-clockwise from +x.
    pub heading_deg: f64,
}

/// The mount as labels record it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MountLabel {
    /// Ahead of the base link.
    pub forward_m: f64,
    /// Left of the base link.
    pub left_m: f64,
    /// Above the ground.
    pub height_m: f64,
    /// Below horizontal.
    pub pitch_deg: f64,
}

/// The camera as labels record it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraLabel {
    /// Preset or file name.
    pub name: String,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// K (OpenCV convention: centres at integers; add 0.5 for label pixels).
    pub intrinsics: Intrinsics,
    /// D, plumb_bob.
    pub distortion: Distortion,
    /// Mount on the body.
    pub mount: MountLabel,
}

impl CameraLabel {
    /// The label block of a camera.
    pub fn of(cam: &CameraModel) -> Self {
        CameraLabel {
            name: cam.name.clone(),
            width: cam.resolution.width,
            height: cam.resolution.height,
            intrinsics: cam.intrinsics,
            distortion: cam.distortion,
            mount: MountLabel {
                forward_m: cam.mount.forward_m,
                left_m: cam.mount.left_m,
                height_m: cam.mount.height_m,
                pitch_deg: cam.mount.pitch_rad.to_degrees(),
            },
        }
    }
}

/// The exposure as labels record it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShotLabel {
    /// Sensor name.
    pub sensor: String,
    /// Shutter open time.
    pub exposure_s: f64,
    /// Analogue gain.
    pub gain: f64,
    /// Sub-frames rendered inside the shutter interval.
    pub subframes: usize,
    /// Whether all but the middle sub-frame were drawn coarse, each with its own sub-pixel
    /// jitter, rather than supersampled (the renderer's choice for blurred exposures).
    #[serde(default)]
    pub coarse_subframes: bool,
    /// Forward speed.
    pub speed_mps: f64,
    /// Turn rate, counter-clockwise.
    pub turn_degps: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// How far the image moved while the shutter was open: the longest image path of the
    /// motion probe points ([`crate::motion::image_motion_px`]), pixels; 0 for a still rover.
    /// Datasets bin their frames by it (none, light, heavy: [`BlurClass`]).
    #[serde(default)]
    pub blur_px: f64,
}

/// A frame's label file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameLabels {
    /// swarmcam's version.
    pub swarmcam_version: String,
    /// The GPU adapter that rendered the frame.
    pub adapter: String,
    /// Rover pose.
    pub pose: PoseLabel,
    /// Camera.
    pub camera: CameraLabel,
    /// Exposure, motion and noise seed.
    pub shot: ShotLabel,
    /// Every tag face in view.
    pub tags: Vec<TagLabel>,
    /// Every other rover in view (none, and no key, in a scene without `[[rover]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rovers: Vec<RoverLabel>,
}

/// Labels every tag face of `scene` that the camera at `pose` shows in `range`.
pub fn tag_labels(
    scene: &Scene,
    cam: &CameraModel,
    pose: &Pose2,
    range: &RangeImage,
) -> Vec<TagLabel> {
    let world_from_cam = world_from_camera(pose, &cam.mount);
    let cam_from_world = world_from_cam.inverse();
    let lens = world_from_cam.translation;
    let size = cam.size();
    let mut out = Vec::new();
    for face in scene.tag_faces() {
        if (lens - face.center).dot(face.normal()) <= 0.0 {
            continue; // seen from behind
        }
        let p_cam = cam_from_world.transform_point3(face.center);
        if p_cam.z <= 0.0 {
            continue;
        }
        let Ok(corners) = face
            .corners()
            .map(|c| cam.project(cam_from_world.transform_point3(c)))
            .into_iter()
            .collect::<Result<Vec<DVec2>, _>>()
        else {
            continue; // a corner off the lens: not in view in any useful sense
        };
        let min = corners.iter().fold(DVec2::INFINITY, |a, c| a.min(*c));
        let max = corners.iter().fold(DVec2::NEG_INFINITY, |a, c| a.max(*c));
        if max.x < 0.0 || max.y < 0.0 || min.x > size.x || min.y > size.y {
            continue;
        }
        let visible_fraction = visible_fraction(cam, &cam_from_world, lens, &face, range);
        if visible_fraction == 0.0 {
            continue;
        }
        let Ok(center) = cam.project(p_cam) else {
            continue;
        };
        let corners_px = [0, 1, 2, 3].map(|i| corners[i]);
        out.push(TagLabel {
            id: face.id,
            object: face.object,
            face: face.face,
            corners_px: corners_px.map(|c| c.to_array()),
            center_px: center.to_array(),
            distance_m: lens.distance(face.center),
            visible_fraction,
            blur_px: 0.0,
            family: TAG_FAMILY.to_string(),
            size_m: TAG_SIZE_M,
            pose_camera: TagPose::of(&face, &cam_from_world),
            corners_visible: face
                .corners()
                .map(|c| seen(cam, &cam_from_world, lens, c, range)),
            bbox_px: clipped_box(&corners_px, size.x, size.y).unwrap_or([0.0; 4]),
            read: false,
            decision_margin: None,
        });
    }
    out
}

/// x, y, width, height of the polygon `corners` clipped to a `w` x `h` image, if any of it is
/// inside.
pub fn clipped_box(corners: &[DVec2], w: f64, h: f64) -> Option<[f64; 4]> {
    let clipped = clip_to_rect(corners, w, h);
    if clipped.len() < 3 || polygon_area(&clipped) <= 0.0 {
        return None;
    }
    let lo = clipped.iter().fold(DVec2::INFINITY, |a, p| a.min(*p));
    let hi = clipped.iter().fold(DVec2::NEG_INFINITY, |a, p| a.max(*p));
    Some([lo.x, lo.y, hi.x - lo.x, hi.y - lo.y])
}

/// The detection of `found` that reads `label`'s tag: the same id, its centre within 3 px of
/// the label's plus half the tag's blur (the centre of a smeared tag can fall anywhere along
/// its path). Every cube shows the same id on every face, so the position decides which.
pub fn detection_of<'a>(
    label: &TagLabel,
    found: &'a [crate::detect::Detection],
) -> Option<&'a crate::detect::Detection> {
    let radius = 3.0 + label.blur_px / 2.0;
    found.iter().find(|d| {
        d.id == label.id && DVec2::from(d.center_px).distance(DVec2::from(label.center_px)) < radius
    })
}

/// Fills in [`TagLabel::blur_px`]: the image path of each tag's centre while the shutter, of
/// `exposure_s` centred on the frame's time, was open on a rover moving with `motion`.
pub fn set_blur(
    labels: &mut [TagLabel],
    scene: &Scene,
    cam: &CameraModel,
    pose: &Pose2,
    motion: &crate::motion::Motion,
    exposure_s: f64,
) {
    if motion.is_still() {
        return;
    }
    const STEPS: usize = 16;
    let faces = scene.tag_faces();
    for l in labels.iter_mut() {
        let Some(face) = faces
            .iter()
            .find(|f| f.object == l.object && f.face == l.face)
        else {
            continue;
        };
        let at = |i: usize| {
            let t = (i as f64 / STEPS as f64 - 0.5) * exposure_s;
            let p = world_from_camera(&motion.pose_at(pose, t), &cam.mount).inverse();
            cam.project(p.transform_point3(face.center)).ok()
        };
        l.blur_px = (0..STEPS)
            .filter_map(|i| Some(at(i)?.distance(at(i + 1)?)))
            .sum();
    }
}

fn visible_fraction(
    cam: &CameraModel,
    cam_from_world: &DAffine3,
    lens: DVec3,
    face: &TagFace,
    range: &RangeImage,
) -> f64 {
    let n = VISIBILITY_SAMPLES;
    let mut count = 0;
    for j in 0..n {
        for i in 0..n {
            let u = -1.0 + (2.0 * i as f64 + 1.0) / n as f64;
            let v = -1.0 + (2.0 * j as f64 + 1.0) / n as f64;
            if seen(cam, cam_from_world, lens, face.point(u, v), range) {
                count += 1;
            }
        }
    }
    count as f64 / (n * n) as f64
}

/// Whether the world point `p` (on a tag) shows in the render: inside the image and not behind
/// a nearer surface in `range`, within the visibility tolerances.
fn seen(
    cam: &CameraModel,
    cam_from_world: &DAffine3,
    lens: DVec3,
    p: DVec3,
    range: &RangeImage,
) -> bool {
    let Ok(px) = cam.project_in_image(cam_from_world.transform_point3(p)) else {
        return false;
    };
    let Some(r_img) = range.at(px) else {
        return false;
    };
    let r = lens.distance(p);
    r_img as f64 >= r - (VISIBILITY_TOLERANCE_M + VISIBILITY_TOLERANCE_FRACTION * r)
}

/// Shoelace area of a polygon.
pub fn polygon_area(p: &[DVec2]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| p[i].perp_dot(p[(i + 1) % n]))
        .sum::<f64>()
        .abs()
        / 2.0
}

/// Sutherland-Hodgman: the part of a convex or simple polygon inside [0, w] x [0, h].
pub fn clip_to_rect(poly: &[DVec2], w: f64, h: f64) -> Vec<DVec2> {
    // Each edge as (inside test, intersection with the boundary line).
    type Inside = fn(DVec2, f64, f64) -> bool;
    let edges: [(Inside, usize, bool); 4] = [
        (|p, _, _| p.x >= 0.0, 0, false),
        (|p, w, _| p.x <= w, 0, true),
        (|p, _, _| p.y >= 0.0, 1, false),
        (|p, _, h| p.y <= h, 1, true),
    ];
    let mut out = poly.to_vec();
    for (inside, axis, far) in edges {
        let bound = match (axis, far) {
            (0, true) => w,
            (1, true) => h,
            _ => 0.0,
        };
        let input = std::mem::take(&mut out);
        let n = input.len();
        for i in 0..n {
            let (a, b) = (input[i], input[(i + 1) % n]);
            let (ia, ib) = (inside(a, w, h), inside(b, w, h));
            let cross = || {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                let mut p = a + (b - a) * t;
                // Exactly on the edge, not a rounding error outside it.
                p[axis] = bound;
                p
            };
            if ia {
                out.push(a);
                if !ib {
                    out.push(cross());
                }
            } else if ib {
                out.push(cross());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::{CubeFile, SceneFile};

    fn one_cube(x: f64) -> Scene {
        SceneFile {
            cubes: vec![CubeFile {
                // In line with the lens (0.03 m right of the base link): no side face shows.
                position_m: [x, -0.03],
                yaw_deg: 0.0,
                tag_id: None,
            }],
            ..Default::default()
        }
        .validate("t")
        .unwrap()
    }

    /// An analytic range image of the ground alone (no cube): every tag is then "in front".
    fn ground_range(cam: &CameraModel, pose: &Pose2) -> RangeImage {
        let w = world_from_camera(pose, &cam.mount);
        let (width, height) = (cam.resolution.width, cam.resolution.height);
        let mut range_m = Vec::new();
        for y in 0..height {
            for x in 0..width {
                let ray = cam
                    .ray(DVec2::new(x as f64 + 0.5, y as f64 + 0.5))
                    .map(|r| w.transform_vector3(r));
                range_m.push(match ray {
                    Ok(r) if r.z < 0.0 => (w.translation.z / -r.z) as f32,
                    _ => f32::INFINITY,
                });
            }
        }
        RangeImage {
            width,
            height,
            range_m,
        }
    }

    #[test]
    fn a_cube_ahead_shows_its_front_and_top() {
        let cam = CameraModel::swarmie();
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let scene = one_cube(0.5);
        let range = ground_range(&cam, &pose);
        let labels = tag_labels(&scene, &cam, &pose, &range);
        let faces: Vec<&str> = labels.iter().map(|l| l.face.as_str()).collect();
        assert_eq!(faces, ["-x", "+z"], "{labels:?}");
        let front = &labels[0];
        // Facing the rover, upright: corner 0 bottom-left, 1 bottom-right, 2 top-right.
        let c = front.corners_px;
        assert!(c[1][0] > c[0][0] && c[0][1] > c[3][1] && c[2][1] < c[1][1]);
        assert!(
            (front.distance_m - ((0.475f64 - 0.12).powi(2) + 0.17f64.powi(2)).sqrt()).abs() < 1e-9
        );
        assert_eq!(front.visible_fraction, 1.0);
        assert_eq!(front.corners_visible, [true; 4]);
        // Facing the camera, upright: the tag's x is the camera's x, its z (into the tag)
        // about the camera's z, tilted by the camera's pitch.
        let p = front.pose_camera;
        let r = DMat3::from_cols_array_2d(&p.r).transpose();
        assert!((r.x_axis - DVec3::X).length() < 1e-9, "{r}");
        let pitch = cam.mount.pitch_rad;
        assert!((r.z_axis - DVec3::new(0.0, -pitch.sin(), pitch.cos())).length() < 1e-9);
        assert!((DVec3::from(p.t_m).length() - front.distance_m).abs() < 1e-9);
        // The Rodrigues vector: the rotation about the camera's x by the pitch.
        assert!((DVec3::from(p.rvec) - DVec3::new(pitch, 0.0, 0.0)).length() < 1e-9);
        // R p + t of the object corners projects onto the labelled corners.
        let s = front.size_m / 2.0;
        for (k, [u, v]) in [[-s, s], [s, s], [s, -s], [-s, -s]].into_iter().enumerate() {
            let c = cam
                .project(r * DVec3::new(u, v, 0.0) + DVec3::from(p.t_m))
                .unwrap();
            assert!((c - DVec2::from(front.corners_px[k])).length() < 1e-9);
        }
        // Inside the image: the box is the corners' box.
        let [x, y, w, h] = front.bbox_px;
        let c = front.corners_px.map(DVec2::from);
        let lo = c.iter().fold(DVec2::INFINITY, |a, p| a.min(*p));
        let hi = c.iter().fold(DVec2::NEG_INFINITY, |a, p| a.max(*p));
        let got = DVec2::new(x, y).extend(x + w).extend(y + h);
        assert!((got - DVec2::new(lo.x, lo.y).extend(hi.x).extend(hi.y)).length() < 1e-9);
    }

    #[test]
    fn a_rotation_of_pi_has_a_rodrigues_vector_of_length_pi() {
        // A tag upside down and facing the other way: 180 deg about the camera's y.
        let face = TagFace {
            id: 0,
            object: TagObject::Cube { index: 0 },
            face: Face::PlusX,
            center: DVec3::new(0.0, 0.0, 1.0),
            right: -DVec3::X,
            down: DVec3::Y,
        };
        let p = TagPose::of(&face, &DAffine3::IDENTITY);
        let rvec = DVec3::from(p.rvec);
        assert!(
            (rvec.length() - std::f64::consts::PI).abs() < 1e-9,
            "{rvec}"
        );
        assert!(
            (rvec.normalize().abs() - DVec3::Y).length() < 1e-9,
            "{rvec}"
        );
    }

    #[test]
    fn a_nearer_surface_hides_the_tag() {
        let cam = CameraModel::swarmie();
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let scene = one_cube(0.5);
        let mut range = ground_range(&cam, &pose);
        // Something 0.2 m from the lens over the left half of the image.
        for y in 0..range.height {
            for x in 0..160 {
                range.range_m[(y * range.width + x) as usize] = 0.2;
            }
        }
        let labels = tag_labels(&scene, &cam, &pose, &range);
        let front = labels.iter().find(|l| l.face == Face::MinusX).unwrap();
        assert!(
            front.visible_fraction > 0.1 && front.visible_fraction < 0.9,
            "{front:?}"
        );
    }
}
