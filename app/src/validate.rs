//! The report's camera equations against rendered ground truth, and the mapping models end
//! to end (`swarmcam validate-projection`).

use glam::DVec2;
use serde_json::json;

use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::labels::tag_labels;
use swarmcam_core::map::{
    self, CameraMapper, GroundMapper, Observation, PaperModel, TagPoseMapper,
    CUBE_TAG_CENTRE_HEIGHT_M,
};
use swarmcam_core::scene::{CubeFile, SceneFile, TagObject};
use swarmcam_core::validate::{self, ErrorStats, Sample};
use swarmcam_core::{CameraModel, Pose2};
use swarmcam_renderer::{Renderer, Shot};

use crate::error::Result;
use crate::plot;
use crate::sighting::detect_frame;
use crate::vision::render_ground_points;

/// Sample grid spacing over the image, pixels.
pub const GRID_STEP_PX: u32 = 4;
/// Distance bands of the end-to-end check, metres from the point under the lens.
pub const BANDS_M: [(f64, f64); 3] = [(0.2, 0.5), (0.5, 0.9), (0.9, 1.4)];
/// The target: the camera model within 2 cm up to 1 m.
pub const CAMERA_TARGET_M: f64 = 0.02;
/// ... up to this range from the point under the lens, metres.
pub const CAMERA_TARGET_RANGE_M: f64 = 1.0;

/// What the validation found.
pub struct Validation {
    /// Everything, as `validate-projection --json` prints it.
    pub report: serde_json::Value,
    /// The report's equations with its constants against the render.
    pub paper: ErrorStats,
    /// The equations with constants fitted to the render.
    pub fitted: ErrorStats,
    /// The fitted constants.
    pub fitted_model: PaperModel,
    /// The inverse camera model against the render.
    pub camera: ErrorStats,
    /// Whether the camera model's end-to-end error stays within [`CAMERA_TARGET_M`] up to
    /// [`CAMERA_TARGET_RANGE_M`].
    pub camera_within_target: bool,
    truth: Vec<Option<DVec2>>,
    width: u32,
    height: u32,
}

impl Validation {
    /// Renders the ground truth and the end-to-end frames of camera `cam` and checks every
    /// model against them.
    pub fn run(renderer: &Renderer, cam: &CameraModel) -> Result<Self> {
        let (w, h) = (cam.resolution.width, cam.resolution.height);
        // Ground truth: the rasteriser's ground point at every pixel of a bare-ground render.
        let truth = render_ground_points(renderer, cam)?;
        let all: Vec<Sample> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter_map(|(x, y)| {
                truth[(y * w + x) as usize].map(|robot| Sample {
                    pixel: DVec2::new(x as f64 + 0.5, y as f64 + 0.5),
                    robot,
                })
            })
            .collect();
        let grid: Vec<Sample> = all
            .iter()
            .filter(|s| {
                (s.pixel.x as u32) % GRID_STEP_PX == GRID_STEP_PX / 2
                    && (s.pixel.y as u32) % GRID_STEP_PX == GRID_STEP_PX / 2
            })
            .copied()
            .collect();
        let paper = PaperModel::default();
        let fitted = validate::fit_paper(&grid);
        let camera_mapper = CameraMapper {
            camera: cam.clone(),
        };
        let stats_of = |errs: Vec<Option<f64>>, samples: &[Sample]| {
            let (e, r): (Vec<f64>, Vec<f64>) = errs
                .iter()
                .zip(samples)
                .filter_map(|(e, s)| e.map(|e| (e, s.robot.length())))
                .unzip();
            validate::stats(&e, &r)
        };
        let paper_stats = stats_of(validate::paper_errors(&paper, &grid), &grid);
        let fitted_stats = stats_of(validate::paper_errors(&fitted, &grid), &grid);
        let camera_errs: Vec<Option<f64>> = grid
            .iter()
            .map(|s| {
                camera_mapper
                    .robot_point(&Observation::ground(s.pixel))
                    .ok()
                    .map(|p| p.distance(s.robot))
            })
            .collect();
        let camera_stats = stats_of(camera_errs, &grid);

        let end_to_end = end_to_end(renderer, cam)?;
        let camera_ok = end_to_end
            .iter()
            .filter(|r| r.range_m <= CAMERA_TARGET_RANGE_M)
            .all(|r| r.camera_m.map(|e| e <= CAMERA_TARGET_M).unwrap_or(false));
        let bands: Vec<serde_json::Value> = BANDS_M
            .iter()
            .map(|&(lo, hi)| {
                let rows: Vec<&E2eRow> = end_to_end
                    .iter()
                    .filter(|r| r.range_m >= lo && r.range_m < hi)
                    .collect();
                let model = |f: &dyn Fn(&E2eRow) -> Option<f64>| {
                    let e: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
                    let n = e.len();
                    json!({
                        "n": n,
                        "mean_m": if n > 0 { e.iter().sum::<f64>() / n as f64 } else { f64::NAN },
                        "max_m": e.iter().copied().fold(f64::NAN, f64::max),
                    })
                };
                json!({
                    "band_m": [lo, hi],
                    "tags": rows.len(),
                    "paper": model(&|r| r.paper_m),
                    "camera": model(&|r| r.camera_m),
                    "tag_pose": model(&|r| r.tag_pose_m),
                })
            })
            .collect();
        let report = json!({
            "camera": cam.name,
            "adapter": renderer.adapter_name(),
            "grid": {"step_px": GRID_STEP_PX, "pixels": grid.len()},
            "paper_vs_render": paper_stats,
            "camera_model_vs_render": camera_stats,
            "inconsistencies": validate::report_inconsistencies(),
            "fitted": {
                "phi_min_deg": fitted.phi_min_deg,
                "res_v_deg": fitted.res_v_deg,
                "res_h_deg": fitted.res_h_deg,
                "error": fitted_stats,
            },
            "end_to_end": {
                "frames": E2E_DISTANCES_M.len(),
                "bands": bands,
                "camera_target_m": CAMERA_TARGET_M,
                "camera_within_target_up_to_1_m": camera_ok,
            },
        });
        Ok(Validation {
            report,
            paper: paper_stats,
            fitted: fitted_stats,
            fitted_model: fitted,
            camera: camera_stats,
            camera_within_target: camera_ok,
            truth,
            width: w,
            height: h,
        })
    }

    /// The error maps of the report's equations and of the fitted ones, each pixel coloured
    /// by its error on one scale (the report's largest): `paper_error.png`,
    /// `fitted_error.png`.
    pub fn error_maps(&self) -> Result<Vec<(&'static str, Vec<u8>)>> {
        let (w, h) = (self.width, self.height);
        let per_pixel = |m: &PaperModel| -> Vec<Option<f64>> {
            (0..w * h)
                .map(|i| {
                    let t = self.truth[i as usize]?;
                    let px = DVec2::new((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                    m.equations(px.y, px.x).ok().map(|p| p.distance(t))
                })
                .collect()
        };
        let scale = self.paper.max_m.max(1e-6);
        Ok(vec![
            (
                "paper_error.png",
                plot::heat_map(
                    "Ground error of the report's equations 9-12",
                    w,
                    h,
                    &per_pixel(&PaperModel::default()),
                    scale,
                )?,
            ),
            (
                "fitted_error.png",
                plot::heat_map(
                    "Ground error of the equations with fitted constants",
                    w,
                    h,
                    &per_pixel(&self.fitted_model),
                    scale,
                )?,
            ),
        ])
    }
}

/// Tag distances of the end-to-end frames (metres ahead of the lens to the cube's front face).
const E2E_DISTANCES_M: [f64; 12] = [
    0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95, 1.05, 1.15, 1.25, 1.35,
];

/// One detected side-face tag and each model's world error.
struct E2eRow {
    range_m: f64,
    paper_m: Option<f64>,
    camera_m: Option<f64>,
    tag_pose_m: Option<f64>,
}

/// Frames with three cubes at a known distance (straight ahead and a quarter of the distance
/// to either side), rendered indoors, detected and mapped by each model. Only side faces count:
/// the camera model is told the side-face tag centre's height, 0.025 m.
fn end_to_end(renderer: &Renderer, cam: &CameraModel) -> Result<Vec<E2eRow>> {
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let lens = cam.mount;
    let target = renderer.target(cam)?;
    let mut detector = Detector::new(&DetectorConfig::default())?;
    let paper = PaperModel::default();
    let camera = CameraMapper {
        camera: cam.clone(),
    };
    let tag_pose = TagPoseMapper::new(cam.clone());
    let mut rows = Vec::new();
    for d in E2E_DISTANCES_M {
        let cubes = [-0.25, 0.0, 0.25]
            .iter()
            .map(|k| CubeFile {
                position_m: [lens.forward_m + d + 0.025, lens.left_m + k * d],
                yaw_deg: 0.0,
                tag_id: None,
            })
            .collect();
        let scene = SceneFile {
            cubes,
            ..Default::default()
        }
        .validate("end-to-end frame")?;
        let gpu_scene = renderer.upload_scene(&scene)?;
        // Clean frames: the camera's exposure without its sensor noise.
        let mut shot = Shot::still(&scene, cam, pose);
        shot.sensor = shot.sensor.noise_free();
        let frame = renderer.render_shot(&gpu_scene, &target, &shot)?;
        let labels = tag_labels(&scene, cam, &pose, &frame.range);
        let faces = scene.tag_faces();
        for det in detect_frame(&mut detector, &frame)? {
            let Some(label) = labels.iter().filter(|l| l.id == det.id).min_by(|a, b| {
                let c = DVec2::from(det.center_px);
                DVec2::from(a.center_px)
                    .distance(c)
                    .total_cmp(&DVec2::from(b.center_px).distance(c))
            }) else {
                continue;
            };
            if label.face.is_horizontal() {
                continue;
            }
            let Some(face) = faces
                .iter()
                .find(|f| f.object == label.object && f.face == label.face)
            else {
                continue;
            };
            if !matches!(face.object, TagObject::Cube { .. }) {
                continue;
            }
            let truth = face.center.truncate();
            let lens_ground = map::world_point(&pose, cam, DVec2::ZERO);
            let obs = Observation {
                pixel: DVec2::from(det.center_px),
                height_m: CUBE_TAG_CENTRE_HEIGHT_M,
                corners_px: Some(det.corners_px),
            };
            let err = |m: &dyn GroundMapper| {
                m.robot_point(&obs)
                    .ok()
                    .map(|r| map::world_point(&pose, cam, r).distance(truth))
            };
            rows.push(E2eRow {
                range_m: truth.distance(lens_ground),
                paper_m: err(&paper),
                camera_m: err(&camera),
                tag_pose_m: err(&tag_pose),
            });
        }
    }
    Ok(rows)
}
