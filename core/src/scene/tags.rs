//! The tag faces every object carries: where each printed tag is and which way it reads.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{
    HomeTags, Scene, CUBE_SIZE_M, DISK_BORDER, DISK_GRID, HOME_SIZE_M, HOME_TAGS_PER_SIDE,
    HOME_TAG_ID, HOME_TAG_INSET_M, HOME_TAG_SPACING_M, HOME_THICKNESS_M, TAG_SIZE_M,
};

/// What a tag face is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TagObject {
    /// Resource cube `index` (its position in the scene's cube list).
    Cube {
        /// Index into [`Scene::cubes`].
        index: usize,
    },
    /// The `index`-th tag of the home plate's ring.
    Home {
        /// Position in the ring, counter-clockwise from the +x side.
        index: usize,
    },
}

/// A face of an object, in the object's own frame: the axis its outward normal points along.
/// Written `+x`, `-x`, `+y`, `-y`, `+z` (the top), `-z` in labels and COCO files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Face {
    /// Outward normal along the object's +x.
    #[serde(rename = "+x")]
    PlusX,
    /// Outward normal along -x.
    #[serde(rename = "-x")]
    MinusX,
    /// Outward normal along +y.
    #[serde(rename = "+y")]
    PlusY,
    /// Outward normal along -y.
    #[serde(rename = "-y")]
    MinusY,
    /// The top: outward normal up (+z); home tags lie on the plate facing up too.
    #[serde(rename = "+z")]
    PlusZ,
    /// The bottom.
    #[serde(rename = "-z")]
    MinusZ,
}

impl Face {
    /// The name labels write: `+x` ... `-z`.
    pub fn as_str(self) -> &'static str {
        match self {
            Face::PlusX => "+x",
            Face::MinusX => "-x",
            Face::PlusY => "+y",
            Face::MinusY => "-y",
            Face::PlusZ => "+z",
            Face::MinusZ => "-z",
        }
    }

    /// The top or the bottom (a face lying flat) rather than a side.
    pub fn is_horizontal(self) -> bool {
        matches!(self, Face::PlusZ | Face::MinusZ)
    }
}

impl std::fmt::Display for Face {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One printed tag in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagFace {
    /// Tag id.
    pub id: u32,
    /// What it is on.
    pub object: TagObject,
    /// Which face of the object.
    pub face: Face,
    /// Centre of the tag.
    pub center: DVec3,
    /// The tag image's +x (its columns) in the world, unit.
    pub right: DVec3,
    /// The tag image's +y (its rows, downwards on the page) in the world, unit.
    pub down: DVec3,
}

/// AprilTag's corner order in the tag's own (column, row) coordinates, each in -1..1: the C
/// library's `homography_project` of (-1, 1), (1, 1), (1, -1), (-1, -1).
pub const APRILTAG_CORNERS: [[f64; 2]; 4] = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];

impl TagFace {
    /// Outward normal.
    pub fn normal(&self) -> DVec3 {
        // right x down = -normal (image axes, looking into the page).
        -self.right.cross(self.down)
    }

    /// The point at tag coordinates (u, v) in -1..1 across the black square.
    pub fn point(&self, u: f64, v: f64) -> DVec3 {
        self.center + 0.5 * TAG_SIZE_M * (u * self.right + v * self.down)
    }

    /// The black square's corners, in AprilTag's order.
    pub fn corners(&self) -> [DVec3; 4] {
        APRILTAG_CORNERS.map(|[u, v]| self.point(u, v))
    }
}

/// A cube face's frame in the cube's own axes: the face, outward normal, tag image down.
/// Side faces read upright; the top face's tag has its top towards the cube's +x.
pub const CUBE_FACES: [(Face, [f64; 3], [f64; 3]); 6] = [
    (Face::PlusX, [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
    (Face::MinusX, [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
    (Face::PlusY, [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]),
    (Face::MinusY, [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]),
    (Face::PlusZ, [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]),
    (Face::MinusZ, [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]),
];

/// (right, down) of a face with outward `normal` and tag-image `down`: right = down x -normal.
pub fn face_axes(normal: DVec3, down: DVec3) -> (DVec3, DVec3) {
    (down.cross(-normal), down)
}

impl Scene {
    /// Every printed tag in the scene: six faces per cube, then the home plate's ring.
    pub fn tag_faces(&self) -> Vec<TagFace> {
        let mut out = Vec::with_capacity(self.cubes.len() * 6 + 4 * HOME_TAGS_PER_SIDE);
        let home_tags = match self.home_tags {
            HomeTags::Ring => home_tag_layout(),
            HomeTags::CollectionDisk => collection_disk_layout(),
        };
        for (index, c) in self.cubes.iter().enumerate() {
            let rot = glam::DQuat::from_rotation_z(c.yaw_rad);
            let centre = DVec3::new(c.position_m.x, c.position_m.y, CUBE_SIZE_M / 2.0);
            for (face, n, d) in CUBE_FACES {
                let n = rot * DVec3::from_array(n);
                let d = rot * DVec3::from_array(d);
                let (right, down) = face_axes(n, d);
                out.push(TagFace {
                    id: c.tag_id,
                    object: TagObject::Cube { index },
                    face,
                    center: centre + n * (CUBE_SIZE_M / 2.0),
                    right,
                    down,
                });
            }
        }
        if let Some(home) = self.home_m {
            for (index, t) in home_tags.into_iter().enumerate() {
                out.push(TagFace {
                    id: HOME_TAG_ID,
                    object: TagObject::Home { index },
                    face: Face::PlusZ,
                    center: DVec3::new(home.x + t.center.x, home.y + t.center.y, t.center.z),
                    ..t
                });
            }
        }
        out
    }
}

/// The official simulator's collection disk relative to the plate's centre: a [`DISK_GRID`]
/// grid of cells over the plate, a tag in each cell of the border [`DISK_BORDER`] deep, flat,
/// each with its top towards the plate's centre as the ring's are.
pub fn collection_disk_layout() -> Vec<TagFace> {
    let pitch = HOME_SIZE_M / DISK_GRID as f64;
    let at = |k: usize| -HOME_SIZE_M / 2.0 + (k as f64 + 0.5) * pitch;
    let mut out = Vec::new();
    for j in 0..DISK_GRID {
        for i in 0..DISK_GRID {
            let edge = i.min(j).min(DISK_GRID - 1 - i).min(DISK_GRID - 1 - j);
            if edge >= DISK_BORDER {
                continue;
            }
            let p = DVec3::new(at(i), at(j), HOME_THICKNESS_M + 0.0005);
            // Outward: towards the nearest side (the ring's rule, cell by cell).
            let out_dir = if p.x.abs() >= p.y.abs() {
                DVec3::X * p.x.signum()
            } else {
                DVec3::Y * p.y.signum()
            };
            let (right, down) = face_axes(DVec3::Z, out_dir);
            out.push(TagFace {
                id: HOME_TAG_ID,
                object: TagObject::Home { index: out.len() },
                face: Face::PlusZ,
                center: p,
                right,
                down,
            });
        }
    }
    out
}

/// The home plate's ring of tags relative to its centre: [`HOME_TAGS_PER_SIDE`] on each side,
/// flat on the plate, each with its top towards the plate's centre so that a rover driving in
/// reads it upright.
pub fn home_tag_layout() -> Vec<TagFace> {
    let mut out = Vec::new();
    let r = HOME_SIZE_M / 2.0 - HOME_TAG_INSET_M;
    // Outward normals of the sides, counter-clockwise from +x.
    for out_dir in [DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y] {
        let along = DVec3::Z.cross(out_dir);
        for k in 0..HOME_TAGS_PER_SIDE {
            let t = (k as f64 - (HOME_TAGS_PER_SIDE as f64 - 1.0) / 2.0) * HOME_TAG_SPACING_M;
            let (right, down) = face_axes(DVec3::Z, out_dir);
            out.push(TagFace {
                id: HOME_TAG_ID,
                object: TagObject::Home { index: out.len() },
                face: Face::PlusZ,
                center: out_dir * r + along * t + DVec3::Z * (HOME_THICKNESS_M + 0.0005),
                right,
                down,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 16: faces are an enum that labels and COCO files write as `+x` ... `-z`, and read
    /// back.
    #[test]
    fn issue_16_faces_read_and_write_their_names() {
        for (face, _, _) in CUBE_FACES {
            let json = serde_json::to_string(&face).unwrap();
            assert_eq!(json, format!("\"{face}\""));
            assert_eq!(serde_json::from_str::<Face>(&json).unwrap(), face);
        }
        assert_eq!(Face::PlusZ.as_str(), "+z");
        assert!(Face::MinusZ.is_horizontal() && !Face::MinusX.is_horizontal());
        assert!(serde_json::from_str::<Face>("\"top\"").is_err());
    }
}
