//! The `map` stage: a tag seen at a pixel becomes a point on the ground in the UH report's robot
//! frame (origin under the lens, x^r right, y^r forward), by one of three models, and then a
//! world position by equation 1; many frames' sightings merge into a [`TagMap`].
//!
//! - [`PaperModel`]: equations 9-12 of the report exactly as printed, a linear angle per pixel.
//! - [`CameraMapper`]: the inverse of the real camera model: undistort, back-project, meet the
//!   plane at the target's height (the ground, or 0.025 m for a cube face's tag centre).
//! - [`TagPoseMapper`]: the tag's pose from the homography of its undistorted corners and the
//!   0.038 m tag size (Olson's method, the report's section III-B).

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, ProjectionError};
use crate::frames::{base_from_camera, base_from_robot, world_from_robot, Pose2};
use crate::scene::{APRILTAG_CORNERS, TAG_SIZE_M};

/// Lens height in eq. 9 and 11: 0.195 m.
pub const PAPER_Z_C_M: f64 = 0.195;
/// phi_min in eq. 2, 9 and 11: 46 deg from the vertical (atan(0.205 / 0.195)).
pub const PAPER_PHI_MIN_DEG: f64 = 46.0;
/// res_v in eq. 7 and 11: 0.15 deg a pixel (36 deg over 240 rows).
pub const PAPER_RES_V_DEG: f64 = 0.15;
/// res_h in eq. 8 and 12: 0.14 deg a pixel (45 deg over 320 columns).
pub const PAPER_RES_H_DEG: f64 = 0.14;
/// r_max in eq. 9 and 11: 240 rows.
pub const PAPER_R_MAX: f64 = 240.0;
/// c_max / 2 in eq. 10 and 12: 160 columns.
pub const PAPER_C_HALF: f64 = 160.0;
/// Height of a cube face's tag centre above the ground: half the 0.05 m cube.
pub const CUBE_TAG_CENTRE_HEIGHT_M: f64 = 0.025;
/// Sightings of the same id closer than this are one tag: the cube's own size, so that
/// neighbours on the 0.1 m cluster grid stay apart.
pub const DEFAULT_MERGE_RADIUS_M: f64 = 0.05;

/// What a tag looks like to a mapper: where it is in the image and how high it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// The point to map (AprilTag convention: x along columns, y along rows, centres at +0.5).
    pub pixel: DVec2,
    /// Height of that point above the ground (0 for the ground itself).
    pub height_m: f64,
    /// The tag's corners, for the models that use them.
    pub corners_px: Option<[[f64; 2]; 4]>,
}

impl Observation {
    /// A point on the ground at a pixel.
    pub fn ground(pixel: DVec2) -> Self {
        Observation {
            pixel,
            height_m: 0.0,
            corners_px: None,
        }
    }
}

/// Why a pixel could not be mapped.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum MapError {
    /// The pixel is outside the image.
    #[error("pixel (row {row}, column {col}) is outside the {width}x{height} image")]
    OutsideImage {
        /// Row.
        row: f64,
        /// Column.
        col: f64,
        /// Image columns.
        width: u32,
        /// Image rows.
        height: u32,
    },
    /// The pixel's ray does not come down to the target's height.
    #[error(
        "pixel (row {row}, column {col}) looks above the horizon: its ray never meets the ground"
    )]
    AboveHorizon {
        /// Row.
        row: f64,
        /// Column.
        col: f64,
    },
    /// The model needs the tag's corners.
    #[error("the tag-pose model needs the tag's four corners")]
    NeedsCorners,
    /// The camera model refused a point.
    #[error("{0}")]
    Projection(#[from] ProjectionError),
    /// The corners do not make a homography (degenerate quad).
    #[error("the tag's corners are degenerate")]
    Degenerate,
}

/// Pixel to robot-frame ground point: the interface every model shares.
pub trait GroundMapper {
    /// Short name (`paper`, `camera`, `tag-pose`).
    fn name(&self) -> &'static str;
    /// The observed point in the robot frame: (x^r right, y^r forward), metres.
    fn robot_point(&self, obs: &Observation) -> Result<DVec2, MapError>;
}

/// The pixel-to-ground models a user chooses between (`--model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum MapModel {
    /// The report's equations 9-12 with its constants ([`PaperModel`]).
    Paper,
    /// The inverse of the real camera model ([`CameraMapper`]).
    Camera,
}

impl MapModel {
    /// The model's mapper for camera `cam`.
    pub fn mapper(self, cam: &CameraModel) -> Box<dyn GroundMapper> {
        match self {
            MapModel::Paper => Box::new(PaperModel::default()),
            MapModel::Camera => Box::new(CameraMapper {
                camera: cam.clone(),
            }),
        }
    }
}

/// The height above the ground of tag `id`'s centre, as the mapping assumes it: cube tags
/// stand [`CUBE_TAG_CENTRE_HEIGHT_M`] up, home tags lie on the plate (taken as the ground).
pub fn tag_centre_height_m(id: u32) -> f64 {
    if id == crate::scene::HOME_TAG_ID {
        0.0
    } else {
        CUBE_TAG_CENTRE_HEIGHT_M
    }
}

/// World position of a robot-frame point for a rover at `pose` (equation 1).
pub fn world_point(pose: &Pose2, cam: &CameraModel, robot: DVec2) -> DVec2 {
    world_from_robot(pose, &cam.mount)
        .transform_point3(DVec3::new(robot.x, robot.y, 0.0))
        .truncate()
}

fn check_inside(px: DVec2, width: u32, height: u32) -> Result<(), MapError> {
    if !(px.x >= 0.0 && px.y >= 0.0 && px.x <= width as f64 && px.y <= height as f64) {
        return Err(MapError::OutsideImage {
            row: px.y,
            col: px.x,
            width,
            height,
        });
    }
    Ok(())
}

/// Equations 9-12 of the report, with its constants or fitted ones.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperModel {
    /// z_c, lens height.
    pub z_c_m: f64,
    /// phi_min, angle from the vertical of the bottom row.
    pub phi_min_deg: f64,
    /// res_v, degrees a row.
    pub res_v_deg: f64,
    /// res_h, degrees a column.
    pub res_h_deg: f64,
    /// r_max, rows.
    pub r_max: f64,
    /// c_max / 2, the centre column.
    pub c_half: f64,
}

impl Default for PaperModel {
    fn default() -> Self {
        PaperModel {
            z_c_m: PAPER_Z_C_M,
            phi_min_deg: PAPER_PHI_MIN_DEG,
            res_v_deg: PAPER_RES_V_DEG,
            res_h_deg: PAPER_RES_H_DEG,
            r_max: PAPER_R_MAX,
            c_half: PAPER_C_HALF,
        }
    }
}

impl PaperModel {
    /// Eq. 9 and 10 at row `r` and column `c` (pixel coordinates), no bounds check.
    pub fn equations(&self, r: f64, c: f64) -> Result<DVec2, MapError> {
        let angle = ((self.r_max - r) * self.res_v_deg + self.phi_min_deg).to_radians();
        if angle >= std::f64::consts::FRAC_PI_2 || angle <= -std::f64::consts::FRAC_PI_2 {
            return Err(MapError::AboveHorizon { row: r, col: c });
        }
        let y = self.z_c_m * angle.tan();
        let dc = c - self.c_half;
        let x = y * (dc.abs() * self.res_h_deg).to_radians().tan() * dc.signum();
        Ok(DVec2::new(if dc == 0.0 { 0.0 } else { x }, y))
    }
}

impl GroundMapper for PaperModel {
    fn name(&self) -> &'static str {
        "paper"
    }
    fn robot_point(&self, obs: &Observation) -> Result<DVec2, MapError> {
        check_inside(obs.pixel, (2.0 * self.c_half) as u32, self.r_max as u32)?;
        self.equations(obs.pixel.y, obs.pixel.x)
    }
}

/// The inverse of the real camera model.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraMapper {
    /// The camera.
    pub camera: CameraModel,
}

impl CameraMapper {
    /// The robot-frame point where the ray through `pixel` meets the plane `height_m` up.
    pub fn intersect(&self, pixel: DVec2, height_m: f64) -> Result<DVec3, MapError> {
        let cam = &self.camera;
        check_inside(pixel, cam.resolution.width, cam.resolution.height)?;
        let ray_cam = cam.ray(pixel)?;
        let b = base_from_camera(&cam.mount);
        let d = b.transform_vector3(ray_cam);
        let o = b.translation;
        let t = (height_m - o.z) / d.z;
        if !(t.is_finite() && t > 0.0) {
            return Err(MapError::AboveHorizon {
                row: pixel.y,
                col: pixel.x,
            });
        }
        let p_base = o + d * t;
        Ok(base_from_robot(&cam.mount)
            .inverse()
            .transform_point3(p_base))
    }
}

impl GroundMapper for CameraMapper {
    fn name(&self) -> &'static str {
        "camera"
    }
    fn robot_point(&self, obs: &Observation) -> Result<DVec2, MapError> {
        Ok(self.intersect(obs.pixel, obs.height_m)?.truncate())
    }
}

/// The tag's pose from its corners: Olson's homography decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct TagPoseMapper {
    /// The camera.
    pub camera: CameraModel,
    /// Side of the tag's black square.
    pub tag_size_m: f64,
}

/// A tag's pose in the camera frame (OpenCV axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagPose {
    /// Rotation: columns are the tag's right, down and into-the-tag axes.
    pub rotation: DMat3,
    /// The tag centre.
    pub translation: DVec3,
}

/// The homography mapping tag coordinates `src` to image points `dst` (h33 = 1), from four
/// correspondences by direct linear transformation.
pub fn homography_from_points(src: &[DVec2; 4], dst: &[DVec2; 4]) -> Result<DMat3, MapError> {
    let mut a = [[0.0f64; 9]; 8];
    for i in 0..4 {
        let (u, v) = (src[i].x, src[i].y);
        let (x, y) = (dst[i].x, dst[i].y);
        a[2 * i] = [u, v, 1.0, 0.0, 0.0, 0.0, -x * u, -x * v, x];
        a[2 * i + 1] = [0.0, 0.0, 0.0, u, v, 1.0, -y * u, -y * v, y];
    }
    // Gaussian elimination with partial pivoting on the 8 x 8 system (last column: rhs).
    for col in 0..8 {
        let pivot = (col..8)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        if a[pivot][col].abs() < 1e-12 {
            return Err(MapError::Degenerate);
        }
        a.swap(col, pivot);
        let pivot_row = a[col];
        for (row, r) in a.iter_mut().enumerate() {
            if row != col {
                let f = r[col] / pivot_row[col];
                for (x, p) in r.iter_mut().zip(pivot_row.iter()).skip(col) {
                    *x -= f * p;
                }
            }
        }
    }
    let h: Vec<f64> = (0..8).map(|i| a[i][8] / a[i][i]).collect();
    Ok(DMat3::from_cols(
        DVec3::new(h[0], h[3], h[6]),
        DVec3::new(h[1], h[4], h[7]),
        DVec3::new(h[2], h[5], 1.0),
    ))
}

impl TagPoseMapper {
    /// The real camera and the Swarmathon tag size.
    pub fn new(camera: CameraModel) -> Self {
        TagPoseMapper {
            camera,
            tag_size_m: TAG_SIZE_M,
        }
    }

    /// The tag's pose from its four corners (AprilTag order and pixel convention).
    pub fn pose(&self, corners_px: &[[f64; 2]; 4]) -> Result<TagPose, MapError> {
        let mut img = [DVec2::ZERO; 4];
        for (k, c) in corners_px.iter().enumerate() {
            img[k] = self.camera.undistort(DVec2::from(*c))?;
        }
        let tag = APRILTAG_CORNERS.map(DVec2::from);
        let h = homography_from_points(&tag, &img)?;
        // h ~ [ (s/2) r1, (s/2) r2, t ]: fix the scale by the lengths of the first two columns.
        let half = self.tag_size_m / 2.0;
        let (h1, h2, h3) = (h.x_axis, h.y_axis, h.z_axis);
        let norm = (h1.length() * h2.length()).sqrt();
        if norm < 1e-12 {
            return Err(MapError::Degenerate);
        }
        let mut scale = half / norm;
        if h3.z * scale < 0.0 {
            scale = -scale; // the tag is in front of the camera
        }
        let r1 = (h1 * scale / half).normalize();
        let r2 = h2 * scale / half;
        let r2 = (r2 - r1 * r1.dot(r2)).normalize();
        Ok(TagPose {
            rotation: DMat3::from_cols(r1, r2, r1.cross(r2)),
            translation: h3 * scale,
        })
    }
}

impl GroundMapper for TagPoseMapper {
    fn name(&self) -> &'static str {
        "tag-pose"
    }
    fn robot_point(&self, obs: &Observation) -> Result<DVec2, MapError> {
        let corners = obs.corners_px.ok_or(MapError::NeedsCorners)?;
        let pose = self.pose(&corners)?;
        let m = &self.camera.mount;
        let p_base = base_from_camera(m).transform_point3(pose.translation);
        Ok(base_from_robot(m)
            .inverse()
            .transform_point3(p_base)
            .truncate())
    }
}

/// One tag on the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MappedTag {
    /// tag36h11 id.
    pub id: u32,
    /// World x (mean of its sightings).
    pub x_m: f64,
    /// World y.
    pub y_m: f64,
    /// How many sightings merged into it.
    pub sightings: u32,
}

/// Tags seen over many frames, merged where the same id is seen within a radius: where the
/// rover knows uncollected tags to be.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TagMap {
    /// Sightings of one id closer than this to a mapped tag merge into it.
    pub merge_radius_m: f64,
    /// The tags, in order of first sighting.
    pub tags: Vec<MappedTag>,
}

impl Default for TagMap {
    fn default() -> Self {
        TagMap::new(DEFAULT_MERGE_RADIUS_M)
    }
}

impl TagMap {
    /// An empty map.
    pub fn new(merge_radius_m: f64) -> Self {
        TagMap {
            merge_radius_m,
            tags: Vec::new(),
        }
    }

    /// Adds a sighting; returns the index of the tag it became or merged into.
    pub fn add(&mut self, id: u32, world: DVec2) -> usize {
        let nearest = self
            .tags
            .iter()
            .enumerate()
            .filter(|(_, t)| t.id == id)
            .map(|(i, t)| (i, DVec2::new(t.x_m, t.y_m).distance(world)))
            .filter(|(_, d)| *d <= self.merge_radius_m)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((i, _)) => {
                let t = &mut self.tags[i];
                let n = t.sightings as f64;
                t.x_m = (t.x_m * n + world.x) / (n + 1.0);
                t.y_m = (t.y_m * n + world.y) / (n + 1.0);
                t.sightings += 1;
                i
            }
            None => {
                self.tags.push(MappedTag {
                    id,
                    x_m: world.x,
                    y_m: world.y,
                    sightings: 1,
                });
                self.tags.len() - 1
            }
        }
    }

    /// Removes the tag at `index` (a cube picked up).
    pub fn remove(&mut self, index: usize) -> Option<MappedTag> {
        (index < self.tags.len()).then(|| self.tags.remove(index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::world_from_camera;

    /// Eq. 11-12 by hand: at r = 240, y = 0.195 tan 46 deg = 0.20193 m; at r = 0,
    /// y = 0.195 tan 82 deg = 1.38750 m; at r = 120, c = 240: y = 0.195 tan 64 deg = 0.39981 m,
    /// x = y tan(80 * 0.14 deg) = 0.39981 * tan 11.2 deg = 0.07916 m.
    #[test]
    fn issue_3_paper_model_matches_hand_computed_eq_11_12() {
        let m = PaperModel::default();
        let at = |r: f64, c: f64| {
            m.robot_point(&Observation::ground(DVec2::new(c, r)))
                .unwrap()
        };
        assert!((at(240.0, 160.0).y - 0.20193).abs() < 1e-5);
        assert_eq!(at(240.0, 160.0).x, 0.0);
        assert!((at(0.0, 160.0).y - 1.38750).abs() < 1e-5);
        let p = at(120.0, 240.0);
        assert!(
            (p.y - 0.39981).abs() < 1e-5 && (p.x - 0.07916).abs() < 1e-5,
            "{p}"
        );
        let q = at(120.0, 80.0);
        assert!(
            (q.x + p.x).abs() < 1e-12,
            "eq. 12 is symmetric about c = 160"
        );
        assert!(matches!(
            m.robot_point(&Observation::ground(DVec2::new(330.0, 10.0))),
            Err(MapError::OutsideImage { .. })
        ));
    }

    #[test]
    fn camera_mapper_inverts_projection() {
        let cam = CameraModel::swarmie();
        let mapper = CameraMapper {
            camera: cam.clone(),
        };
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let w = world_from_camera(&pose, &cam.mount).inverse();
        for (x, y, z) in [(0.5, 0.1, 0.0), (1.0, -0.3, 0.0), (0.4, 0.0, 0.025)] {
            let p_world = DVec3::new(x, y, z);
            let px = cam.project(w.transform_point3(p_world)).unwrap();
            let r = mapper
                .robot_point(&Observation {
                    pixel: px,
                    height_m: z,
                    corners_px: None,
                })
                .unwrap();
            let back = world_point(&pose, &cam, r);
            assert!(
                (back - p_world.truncate()).length() < 1e-9,
                "{back} vs {p_world}"
            );
        }
        // Above the horizon: the top row of a camera pitched up.
        let mut up = cam.clone();
        up.mount.pitch_rad = -0.5;
        let e = CameraMapper { camera: up }
            .robot_point(&Observation::ground(DVec2::new(160.0, 1.0)))
            .unwrap_err();
        assert!(matches!(e, MapError::AboveHorizon { .. }), "{e}");
    }

    #[test]
    fn tag_pose_recovers_a_projected_tag() {
        let cam = CameraModel::swarmie();
        let scene = crate::scene::SceneFile {
            cubes: vec![crate::scene::CubeFile {
                position_m: [0.6, 0.1],
                yaw_deg: 20.0,
                tag_id: None,
            }],
            ..Default::default()
        }
        .validate("t")
        .unwrap();
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let cam_from_world = world_from_camera(&pose, &cam.mount).inverse();
        let face = scene.tag_faces()[1]; // -x, towards the rover
        let corners = face.corners().map(|c| {
            cam.project(cam_from_world.transform_point3(c))
                .unwrap()
                .to_array()
        });
        let mapper = TagPoseMapper::new(cam.clone());
        let p = mapper.pose(&corners).unwrap();
        let truth = cam_from_world.transform_point3(face.center);
        assert!(
            (p.translation - truth).length() < 1e-9,
            "{} vs {truth}",
            p.translation
        );
        let r = mapper
            .robot_point(&Observation {
                pixel: DVec2::ZERO,
                height_m: 0.0,
                corners_px: Some(corners),
            })
            .unwrap();
        assert!((world_point(&pose, &cam, r) - face.center.truncate()).length() < 1e-9);
    }

    #[test]
    fn tag_map_merges_within_the_radius() {
        let mut m = TagMap::new(0.05);
        assert_eq!(m.add(0, DVec2::new(1.0, 1.0)), 0);
        assert_eq!(m.add(0, DVec2::new(1.02, 1.0)), 0);
        assert_eq!(m.add(0, DVec2::new(1.1, 1.0)), 1);
        assert_eq!(m.add(256, DVec2::new(1.0, 1.0)), 2);
        assert_eq!(m.tags[0].sightings, 2);
        assert!((m.tags[0].x_m - 1.01).abs() < 1e-12);
        assert_eq!(m.remove(1).map(|t| t.x_m), Some(1.1));
        assert_eq!(m.tags.len(), 2);
    }
}
