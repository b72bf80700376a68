//! COCO annotations of a dataset: one image a frame, one annotation a labelled tag face, with
//! its box, its clipped outline as the segmentation, its area, its four corners as keypoints
//! (in AprilTag's corner order) and its tag id; categories for the resource, home and boundary
//! tags; and one annotation for each other rover in view (category `rover`: its box, pixel
//! count and run-length mask).

use glam::DVec2;
use serde::{Deserialize, Serialize};

pub use crate::labels::{clip_to_rect, polygon_area};
use crate::labels::{Rle, RoverLabel, TagLabel};
use crate::scene::{Face, HOME_TAG_ID, RESOURCE_TAG_ID};

/// The arena boundary markers' tag id: `shared/REFERENCE.md`.
pub const BOUNDARY_TAG_ID: u32 = 1;
/// Category ids.
pub const RESOURCE_CATEGORY: u32 = 1;
/// Category id of the home tags.
pub const HOME_CATEGORY: u32 = 2;
/// Category id of the boundary tags.
pub const BOUNDARY_CATEGORY: u32 = 3;
/// Category id of the other rovers in view.
pub const ROVER_CATEGORY: u32 = 4;

/// `info`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// What the file is.
    pub description: String,
    /// swarmcam's version.
    pub version: String,
}

/// One image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// The frame's index.
    pub id: u64,
    /// Relative to the dataset folder.
    pub file_name: String,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// One labelled tag face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    /// Unique in the file, from 1, in frame order.
    pub id: u64,
    /// The frame.
    pub image_id: u64,
    /// Resource, home or boundary.
    pub category_id: u32,
    /// tag36h11 id.
    pub tag_id: u32,
    /// Which face of its object.
    pub face: Face,
    /// x, y, width, height of the tag's black square clipped to the image, pixels.
    pub bbox: [f64; 4],
    /// The clipped square's area, square pixels.
    pub area: f64,
    /// The clipped square as one polygon, x0, y0, x1, y1, ...
    pub segmentation: Vec<Vec<f64>>,
    /// The four corners, x, y, v each (v = 2 inside the image, 1 outside it).
    pub keypoints: [f64; 12],
    /// Corners inside the image.
    pub num_keypoints: u32,
    /// Always 0: each annotation is one tag.
    pub iscrowd: u8,
    /// The share of the square the render shows.
    pub visible_fraction: f64,
    /// Image motion of its centre during the exposure, pixels.
    pub blur_px: f64,
    /// Whether the detection core reads the tag in this frame ([`TagLabel::read`]): the hard
    /// examples are the annotations with `read` false.
    #[serde(default)]
    pub read: bool,
    /// The reading detection's decision margin; null when not read.
    #[serde(default)]
    pub decision_margin: Option<f64>,
}

/// One category.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Category {
    /// Id.
    pub id: u32,
    /// `resource`, `home`, `boundary`, `rover`.
    pub name: String,
    /// `tag36h11`; `swarmie` for the rovers.
    pub supercategory: String,
    /// The tag id this category's tags carry (none for the rovers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tag_id: Option<u32>,
    /// Corner names (none for the rovers).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keypoints: Vec<String>,
    /// The square's sides, 1-based keypoint pairs (none for the rovers).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skeleton: Vec<[u32; 2]>,
}

/// One other rover in view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoverAnnotation {
    /// Unique in the file, counted on from the frame's tags.
    pub id: u64,
    /// The frame.
    pub image_id: u64,
    /// [`ROVER_CATEGORY`].
    pub category_id: u32,
    /// The pixels that show it: x, y, width, height.
    pub bbox: [f64; 4],
    /// How many pixels show it.
    pub area: f64,
    /// Those pixels, as COCO's uncompressed run-length mask.
    pub segmentation: Rle,
    /// Always 0.
    pub iscrowd: u8,
    /// Its `[[rover]]` entry in the frame's scene.
    pub rover_index: usize,
    /// From the lens to its base link along the ground, metres.
    pub distance_m: f64,
}

/// The annotations of a frame's other rovers, numbered from `first_id`.
pub fn rover_annotations(
    image: &Image,
    rovers: &[RoverLabel],
    first_id: u64,
) -> Vec<RoverAnnotation> {
    rovers
        .iter()
        .enumerate()
        .map(|(k, r)| RoverAnnotation {
            id: first_id + k as u64,
            image_id: image.id,
            category_id: ROVER_CATEGORY,
            bbox: r.bbox_px,
            area: r.visible_px as f64,
            segmentation: r.mask.clone(),
            iscrowd: 0,
            rover_index: r.index,
            distance_m: r.distance_m,
        })
        .collect()
}

/// A COCO file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coco {
    /// About the file.
    pub info: Info,
    /// Frames.
    pub images: Vec<Image>,
    /// Tag faces.
    pub annotations: Vec<Annotation>,
    /// Resource, home, boundary, rover.
    pub categories: Vec<Category>,
}

/// The category of a tag id.
pub fn category_of(tag_id: u32) -> u32 {
    match tag_id {
        HOME_TAG_ID => HOME_CATEGORY,
        BOUNDARY_TAG_ID => BOUNDARY_CATEGORY,
        _ => RESOURCE_CATEGORY,
    }
}

impl Coco {
    /// An empty file with the four categories.
    pub fn new(version: &str) -> Self {
        let category = |id, name: &str, tag_id| Category {
            id,
            name: name.into(),
            supercategory: "tag36h11".into(),
            tag_id: Some(tag_id),
            keypoints: (0..4).map(|k| format!("corner_{k}")).collect(),
            skeleton: vec![[1, 2], [2, 3], [3, 4], [4, 1]],
        };
        Coco {
            info: Info {
                description: "swarmcam synthetic Swarmie camera frames".into(),
                version: version.into(),
            },
            images: Vec::new(),
            annotations: Vec::new(),
            categories: vec![
                category(RESOURCE_CATEGORY, "resource", RESOURCE_TAG_ID),
                category(HOME_CATEGORY, "home", HOME_TAG_ID),
                category(BOUNDARY_CATEGORY, "boundary", BOUNDARY_TAG_ID),
                Category {
                    id: ROVER_CATEGORY,
                    name: "rover".into(),
                    supercategory: "swarmie".into(),
                    tag_id: None,
                    keypoints: Vec::new(),
                    skeleton: Vec::new(),
                },
            ],
        }
    }

    /// Adds a frame and an annotation for each of its labelled tags that shows inside the
    /// image. Frames must come in index order for the ids to be the same however the dataset
    /// was made.
    pub fn add_frame(&mut self, image: Image, tags: &[TagLabel]) {
        let first = self.annotations.len() as u64 + 1;
        self.annotations.extend(annotations(&image, tags, first));
        self.images.push(image);
    }
}

/// The annotations of one frame's labelled tags that show inside its image, numbered from
/// `first_id`.
pub fn annotations(image: &Image, tags: &[TagLabel], first_id: u64) -> Vec<Annotation> {
    let (w, h) = (image.width as f64, image.height as f64);
    let mut out = Vec::new();
    for t in tags {
        let corners = t.corners_px.map(DVec2::from);
        let clipped = clip_to_rect(&corners, w, h);
        let area = polygon_area(&clipped);
        if clipped.len() < 3 || area <= 0.0 {
            continue;
        }
        let lo = clipped.iter().fold(DVec2::INFINITY, |a, p| a.min(*p));
        let hi = clipped.iter().fold(DVec2::NEG_INFINITY, |a, p| a.max(*p));
        let mut keypoints = [0.0; 12];
        let mut inside = 0;
        for (k, c) in corners.iter().enumerate() {
            let v = if c.x >= 0.0 && c.y >= 0.0 && c.x <= w && c.y <= h {
                inside += 1;
                2.0
            } else {
                1.0
            };
            keypoints[3 * k..3 * k + 3].copy_from_slice(&[c.x, c.y, v]);
        }
        out.push(Annotation {
            id: first_id + out.len() as u64,
            image_id: image.id,
            category_id: category_of(t.id),
            tag_id: t.id,
            face: t.face,
            bbox: [lo.x, lo.y, hi.x - lo.x, hi.y - lo.y],
            area,
            segmentation: vec![clipped.iter().flat_map(|p| [p.x, p.y]).collect()],
            keypoints,
            num_keypoints: inside,
            iscrowd: 0,
            visible_fraction: t.visible_fraction,
            blur_px: t.blur_px,
            read: t.read,
            decision_margin: t.decision_margin,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tag(corners: [[f64; 2]; 4]) -> TagLabel {
        TagLabel::with_corners(0, corners, [true; 4])
    }

    #[test]
    fn boxes_areas_and_keypoints() {
        let mut c = Coco::new("0");
        let image = Image {
            id: 4,
            file_name: "images/frame_000004.png".into(),
            width: 320,
            height: 240,
        };
        // A 20 px square, and one hanging 10 px over the left edge.
        let inside = tag([[10.0, 30.0], [30.0, 30.0], [30.0, 10.0], [10.0, 10.0]]);
        let over = tag([[-10.0, 30.0], [10.0, 30.0], [10.0, 10.0], [-10.0, 10.0]]);
        let gone = tag([[-30.0, 30.0], [-10.0, 30.0], [-10.0, 10.0], [-30.0, 10.0]]);
        c.add_frame(image, &[inside, over, gone]);
        assert_eq!(c.annotations.len(), 2);
        let a = &c.annotations[0];
        assert_eq!((a.id, a.image_id, a.category_id), (1, 4, RESOURCE_CATEGORY));
        assert_eq!(a.bbox, [10.0, 10.0, 20.0, 20.0]);
        assert!((a.area - 400.0).abs() < 1e-9);
        assert_eq!(a.num_keypoints, 4);
        let b = &c.annotations[1];
        assert_eq!(b.bbox, [0.0, 10.0, 10.0, 20.0]);
        assert!((b.area - 200.0).abs() < 1e-9);
        assert_eq!(
            (b.num_keypoints, b.keypoints[2], b.keypoints[5]),
            (2, 1.0, 2.0)
        );
        assert_eq!(category_of(256), HOME_CATEGORY);
    }

    #[test]
    fn clipping_a_diamond_to_a_corner() {
        // A diamond centred on the image's corner keeps a quarter of its area.
        let d = [
            DVec2::new(0.0, -5.0),
            DVec2::new(5.0, 0.0),
            DVec2::new(0.0, 5.0),
            DVec2::new(-5.0, 0.0),
        ];
        let c = clip_to_rect(&d, 100.0, 100.0);
        assert!((polygon_area(&c) - polygon_area(&d) / 4.0).abs() < 1e-9);
    }
}
