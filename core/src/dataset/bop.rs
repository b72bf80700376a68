//! BOP-style 6-DoF ground truth of a dataset frame (the BOP benchmark's scene files, one
//! scene): the camera (`scene_camera.json`), each object instance's pose (`scene_gt.json`),
//! its boxes and pixel counts (`scene_gt_info.json`) and its visible mask, and the models.
//!
//! The objects: every labelled tag face is an instance of the tag it is (obj 1 a resource
//! tag, obj 2 a home tag: the tag's black square, posed in AprilTag's tag frame, the labels'
//! `pose_camera`); every cube in view is an instance of obj 3, the resource cube (origin at its
//! centre, axes its own: x and y along its sides at its yaw, z up). Units are BOP's:
//! millimetres, pixels with centres at integers (OpenCV's convention, as `cam_K`).

use glam::{DAffine3, DMat3, DQuat, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, PixelRays};
use crate::frames::{world_from_camera, Pose2};
use crate::labels::{RangeImage, TagLabel, VISIBILITY_TOLERANCE_FRACTION, VISIBILITY_TOLERANCE_M};
use crate::scene::{Scene, TagFace, TagObject, CUBE_SIZE_M, TAG_SIZE_M};

/// obj_id of a resource tag (a tag on a cube's face).
pub const RESOURCE_TAG_OBJ: u32 = 1;
/// obj_id of a home tag.
pub const HOME_TAG_OBJ: u32 = 2;
/// obj_id of the resource cube.
pub const CUBE_OBJ: u32 = 3;
/// Millimetres a depth PNG unit is: 0.1 mm, so 16 bits reach 6.5535 m.
pub const DEPTH_SCALE_MM: f64 = 0.1;

/// What the renderer's instance ids say a pixel shows, as far as BOP needs to know.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shows {
    /// Nothing that is a BOP object (ground, walls, plate, sky).
    Other,
    /// Resource cube `index` (or a tag on it).
    Cube(usize),
    /// Home tag `index` of the ring.
    HomeTag(usize),
}

/// One frame of `scene_camera.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraEntry {
    /// K, row-major, pixel centres at integers.
    #[serde(rename = "cam_K")]
    pub cam_k: [f64; 9],
    /// Millimetres a depth PNG unit is.
    pub depth_scale: f64,
    /// World to camera rotation, row-major.
    #[serde(rename = "cam_R_w2c")]
    pub cam_r_w2c: [f64; 9],
    /// World to camera translation, mm.
    #[serde(rename = "cam_t_w2c")]
    pub cam_t_w2c: [f64; 3],
    /// Not BOP's: the lens distortion (plumb_bob k1, k2, p1, p2, k3) that the images,
    /// masks and depth have; BOP's own tools assume none.
    #[serde(rename = "cam_D")]
    pub cam_d: [f64; 5],
}

/// One instance of `scene_gt.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GtEntry {
    /// Model to camera rotation, row-major.
    #[serde(rename = "cam_R_m2c")]
    pub cam_r_m2c: [f64; 9],
    /// Model to camera translation, mm.
    #[serde(rename = "cam_t_m2c")]
    pub cam_t_m2c: [f64; 3],
    /// The model.
    pub obj_id: u32,
}

/// One instance of `scene_gt_info.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GtInfo {
    /// x, y, width, height of the whole silhouette (beyond the image too), pixels.
    pub bbox_obj: [i64; 4],
    /// x, y, width, height of the visible mask; -1 each when nothing shows.
    pub bbox_visib: [i64; 4],
    /// Pixels of the whole silhouette, as if nothing hid it, beyond the image too.
    pub px_count_all: u64,
    /// Of those, pixels inside the image with a depth in the depth PNG.
    pub px_count_valid: u64,
    /// Pixels of the visible mask.
    pub px_count_visib: u64,
    /// `px_count_visib / px_count_all`.
    pub visib_fract: f64,
}

/// A frame's BOP records (kept in its label file, gathered into the scene files at the end).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BopFrame {
    /// The camera.
    pub camera: CameraEntry,
    /// Each instance's pose, in the order of its mask files.
    pub gt: Vec<GtEntry>,
    /// Each instance's boxes and counts.
    pub gt_info: Vec<GtInfo>,
}

/// Row-major, flattened.
fn rows(m: DMat3) -> [f64; 9] {
    m.transpose().to_cols_array()
}

/// A frame's BOP records and each instance's visible mask (0 or 255 a pixel, row-major):
/// `rays` are the camera's ([`CameraModel::pixel_rays`]); `seen` is what the frame holds: its
/// tag labels, its range image and what each pixel's instance id is.
pub fn frame(
    scene: &Scene,
    cam: &CameraModel,
    rays: &PixelRays,
    pose: &Pose2,
    seen: (&[TagLabel], &RangeImage, &[Shows]),
) -> (BopFrame, Vec<Vec<u8>>) {
    let (tags, range, shows) = seen;
    let world_from_cam = world_from_camera(pose, &cam.mount);
    let cam_from_world = world_from_cam.inverse();
    let k = &cam.intrinsics;
    let d = &cam.distortion;
    let camera = CameraEntry {
        cam_k: [k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0],
        depth_scale: DEPTH_SCALE_MM,
        cam_r_w2c: rows(cam_from_world.matrix3),
        cam_t_w2c: (cam_from_world.translation * 1000.0).to_array(),
        cam_d: [d.k1, d.k2, d.p1, d.p2, d.k3],
    };
    let view = View {
        cam,
        world_from_cam,
        rays,
        range,
        shows,
    };
    let (mut gt, mut gt_info, mut masks) = (Vec::new(), Vec::new(), Vec::new());
    let faces = scene.tag_faces();
    for t in tags {
        let Some(face) = faces
            .iter()
            .find(|f| f.object == t.object && f.face == t.face)
        else {
            continue;
        };
        let (obj_id, expect) = match t.object {
            TagObject::Cube { index } => (RESOURCE_TAG_OBJ, Shows::Cube(index)),
            TagObject::Home { index } => (HOME_TAG_OBJ, Shows::HomeTag(index)),
        };
        let corners = t.corners_px.map(DVec2::from);
        let (info, mask) = view.silhouette(&corners, expect, |o, r| tag_hit(face, o, r));
        let r = t.pose_camera.r;
        gt.push(GtEntry {
            cam_r_m2c: [0, 1, 2, 3, 4, 5, 6, 7, 8].map(|i| r[i / 3][i % 3]),
            cam_t_m2c: t.pose_camera.t_m.map(|v| v * 1000.0),
            obj_id,
        });
        gt_info.push(info);
        masks.push(mask);
    }
    for (index, c) in scene.cubes.iter().enumerate() {
        if let Some((entry, info, mask)) = cube_instance(&view, index, c) {
            gt.push(entry);
            gt_info.push(info);
            masks.push(mask);
        }
    }
    (
        BopFrame {
            camera,
            gt,
            gt_info,
        },
        masks,
    )
}

/// Cube `index`'s instance, if any of it shows: its pose, boxes and counts, and visible mask.
/// Cubes partly behind the lens or wholly outside the image are left out.
fn cube_instance(
    view: &View,
    index: usize,
    cube: &crate::scene::Cube,
) -> Option<(GtEntry, GtInfo, Vec<u8>)> {
    let world_from_cube = DAffine3::from_rotation_translation(
        DQuat::from_rotation_z(cube.yaw_rad),
        DVec3::new(cube.position_m.x, cube.position_m.y, CUBE_SIZE_M / 2.0),
    );
    let cam_from_cube = view.world_from_cam.inverse() * world_from_cube;
    let h = CUBE_SIZE_M / 2.0;
    let corners = (0..8)
        .map(|i| {
            let sign = |bit: i32| if i & bit == 0 { -h } else { h };
            let p = DVec3::new(sign(1), sign(2), sign(4));
            view.cam.project(cam_from_cube.transform_point3(p)).ok()
        })
        .collect::<Option<Vec<DVec2>>>()?;
    let lo = corners.iter().fold(DVec2::INFINITY, |a, p| a.min(*p));
    let hi = corners.iter().fold(DVec2::NEG_INFINITY, |a, p| a.max(*p));
    let size = view.cam.size();
    if hi.x < 0.0 || hi.y < 0.0 || lo.x > size.x || lo.y > size.y {
        return None;
    }
    let cube_from_world = world_from_cube.inverse();
    let (info, mask) = view.silhouette(&corners, Shows::Cube(index), |o, r| {
        box_hit(
            cube_from_world.transform_point3(o),
            cube_from_world.transform_vector3(r),
            h,
        )
    });
    if info.px_count_visib == 0 {
        return None;
    }
    let entry = GtEntry {
        cam_r_m2c: rows(cam_from_cube.matrix3),
        cam_t_m2c: (cam_from_cube.translation * 1000.0).to_array(),
        obj_id: CUBE_OBJ,
    };
    Some((entry, info, mask))
}

/// The distance along the unit ray (origin `o`, direction `r`, world) to the point where it
/// crosses `face`'s black square, if it does.
fn tag_hit(face: &TagFace, o: DVec3, r: DVec3) -> Option<f64> {
    let n = face.normal();
    let denom = r.dot(n);
    if denom.abs() < 1e-12 {
        return None;
    }
    let t = (face.center - o).dot(n) / denom;
    let p = o + t * r - face.center;
    let s = TAG_SIZE_M / 2.0;
    (t > 0.0 && p.dot(face.right).abs() <= s && p.dot(face.down).abs() <= s).then_some(t)
}

/// The distance along the ray (in the box's frame) to where it enters the box of half-side
/// `h` centred at the origin, if it does (slabs).
fn box_hit(o: DVec3, r: DVec3, h: f64) -> Option<f64> {
    let (mut near, mut far) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if r[a].abs() < 1e-15 {
            if o[a].abs() > h {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((-h - o[a]) / r[a], (h - o[a]) / r[a]);
        near = near.max(t0.min(t1));
        far = far.min(t0.max(t1));
    }
    (near <= far && far > 0.0).then_some(near)
}

/// The frame as BOP's silhouettes see it: the camera, the rays of the image's pixels, the
/// range image and the instance ids.
struct View<'a> {
    cam: &'a CameraModel,
    world_from_cam: DAffine3,
    /// Each image pixel's ray in the camera frame.
    rays: &'a PixelRays,
    range: &'a RangeImage,
    shows: &'a [Shows],
}

impl View<'_> {
    /// The world ray through pixel (x, y), inside the image or beyond it.
    fn ray(&self, x: i64, y: i64) -> Option<DVec3> {
        let (w, h) = (self.range.width as i64, self.range.height as i64);
        let r = if (0..w).contains(&x) && (0..h).contains(&y) {
            self.rays.rays[(y * w + x) as usize]
        } else {
            self.cam
                .ray(DVec2::new(x as f64 + 0.5, y as f64 + 0.5))
                .ok()
        };
        r.map(|r| self.world_from_cam.transform_vector3(r))
    }

    /// The silhouette of an object whose outline projects inside the box of `outline` (with a
    /// pixel of margin; its rays tested by `hit`, giving the distance to the object), and its
    /// visible mask: pixels inside the image whose instance id is `expect` and whose range is
    /// not nearer than the object by more than the labels' visibility tolerance.
    fn silhouette(
        &self,
        outline: &[DVec2],
        expect: Shows,
        hit: impl Fn(DVec3, DVec3) -> Option<f64>,
    ) -> (GtInfo, Vec<u8>) {
        let (w, h) = (self.range.width as i64, self.range.height as i64);
        let lo = outline.iter().fold(DVec2::INFINITY, |a, p| a.min(*p));
        let hi = outline.iter().fold(DVec2::NEG_INFINITY, |a, p| a.max(*p));
        // BOP counts the silhouette beyond the image too, on a canvas three times its size.
        let x0 = (lo.x.floor() as i64 - 1).max(-w);
        let y0 = (lo.y.floor() as i64 - 1).max(-h);
        let x1 = (hi.x.ceil() as i64 + 1).min(2 * w);
        let y1 = (hi.y.ceil() as i64 + 1).min(2 * h);
        let origin = self.world_from_cam.translation;
        let mut mask = vec![0u8; (w * h) as usize];
        let (mut all, mut visib) = (Boxer::default(), Boxer::default());
        let mut valid = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let Some(ray) = self.ray(x, y) else { continue };
                let Some(t) = hit(origin, ray) else { continue };
                all.add(x, y);
                if !((0..w).contains(&x) && (0..h).contains(&y)) {
                    continue;
                }
                let i = (y * w + x) as usize;
                let r = self.range.range_m[i] as f64;
                let z = self.rays.rays[i].map_or(0.0, |ray| ray.z);
                if r.is_finite() && depth_units(r * z) != 0 {
                    valid += 1;
                }
                let tol = VISIBILITY_TOLERANCE_M + VISIBILITY_TOLERANCE_FRACTION * t;
                if self.shows[i] == expect && r >= t - tol {
                    mask[i] = 255;
                    visib.add(x, y);
                }
            }
        }
        let info = GtInfo {
            bbox_obj: all.bbox(),
            bbox_visib: visib.bbox(),
            px_count_all: all.count,
            px_count_valid: valid,
            px_count_visib: visib.count,
            visib_fract: if all.count == 0 {
                0.0
            } else {
                visib.count as f64 / all.count as f64
            },
        };
        (info, mask)
    }
}

/// Pixel count and bounds.
#[derive(Default)]
struct Boxer {
    count: u64,
    lo: Option<(i64, i64)>,
    hi: (i64, i64),
}

impl Boxer {
    fn add(&mut self, x: i64, y: i64) {
        self.count += 1;
        let lo = self.lo.get_or_insert((x, y));
        *lo = (lo.0.min(x), lo.1.min(y));
        self.hi = if self.count == 1 {
            (x, y)
        } else {
            (self.hi.0.max(x), self.hi.1.max(y))
        };
    }

    /// BOP's box: x, y, width, height in whole pixels; -1 each when empty.
    fn bbox(&self) -> [i64; 4] {
        match self.lo {
            Some((x, y)) => [x, y, self.hi.0 - x + 1, self.hi.1 - y + 1],
            None => [-1; 4],
        }
    }
}

/// A depth along the optical axis (metres) in depth PNG units; 0 (BOP's "no depth") where it is
/// not finite or past the 16 bits' 6.5535 m.
pub fn depth_units(z_m: f64) -> u16 {
    let v = (z_m * 1000.0 / DEPTH_SCALE_MM).round();
    if z_m.is_finite() && v >= 1.0 && v <= u16::MAX as f64 {
        v as u16
    } else {
        0
    }
}

/// A model as ASCII PLY in millimetres: `vertices` and triangles, with a comment.
fn ply(comment: &str, vertices: &[[f64; 3]], triangles: &[[usize; 3]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment {comment}\nelement vertex {}\nproperty float x\n\
         property float y\nproperty float z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        vertices.len(),
        triangles.len()
    );
    for v in vertices {
        s += &format!("{} {} {}\n", v[0], v[1], v[2]);
    }
    for t in triangles {
        s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    s
}

/// The models, `(file name, PLY text)`: the tags' black square (obj 1 and 2, in AprilTag's tag
/// frame: its corners in AprilTag's order, facing -z) and the resource cube (obj 3, centred).
pub fn models() -> Vec<(String, String)> {
    let s = TAG_SIZE_M * 500.0;
    let square = [[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]];
    let square_faces = [[0, 1, 2], [0, 2, 3]];
    let h = CUBE_SIZE_M * 500.0;
    let cube: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            ]
        })
        .collect();
    // Two outward triangles a side.
    let cube_faces = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let tag = |what: &str| {
        ply(
            &format!(
                "swarmcam {what}: the black square of a tag36h11 tag, mm, AprilTag's tag frame"
            ),
            &square,
            &square_faces,
        )
    };
    vec![
        ("obj_000001.ply".into(), tag("resource tag")),
        ("obj_000002.ply".into(), tag("home tag")),
        (
            "obj_000003.ply".into(),
            ply(
                "swarmcam resource cube, mm, centred, z up",
                &cube,
                &cube_faces,
            ),
        ),
    ]
}

/// A model's entry in `models_info.json`: its diameter and extent, mm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// The largest distance between two of its points.
    pub diameter: f64,
    /// The least x of its points.
    pub min_x: f64,
    /// The least y.
    pub min_y: f64,
    /// The least z.
    pub min_z: f64,
    /// Its extent along x.
    pub size_x: f64,
    /// Along y.
    pub size_y: f64,
    /// Along z.
    pub size_z: f64,
}

/// `models_info.json`, by obj_id. No symmetries: a tag's code and the cube's tags (the top one
/// turned) tell every orientation apart.
pub fn models_info() -> std::collections::BTreeMap<String, ModelInfo> {
    let s = TAG_SIZE_M * 1000.0;
    let c = CUBE_SIZE_M * 1000.0;
    let info = |diameter: f64, size: [f64; 3]| ModelInfo {
        diameter,
        min_x: -size[0] / 2.0,
        min_y: -size[1] / 2.0,
        min_z: -size[2] / 2.0,
        size_x: size[0],
        size_y: size[1],
        size_z: size[2],
    };
    [
        (RESOURCE_TAG_OBJ, info(s * 2f64.sqrt(), [s, s, 0.0])),
        (HOME_TAG_OBJ, info(s * 2f64.sqrt(), [s, s, 0.0])),
        (CUBE_OBJ, info(c * 3f64.sqrt(), [c, c, c])),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}
