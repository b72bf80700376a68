//! The sweep experiment (`swarmcam sweep`): how detection and mapping degrade as one
//! condition changes, over many rendered frames with seeded poses and layouts. [`Sweep::run`]
//! tallies; the front end prints.

use std::path::PathBuf;

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use swarmcam_core::blob::{find_blobs, Blob, BlobConfig};
use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detection, Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::{detection_of, set_blur, tag_labels, TagLabel};
use swarmcam_core::map::{self, CameraMapper, GroundMapper, Observation, CUBE_TAG_CENTRE_HEIGHT_M};
use swarmcam_core::motion::Motion;
use swarmcam_core::scene::{CubeFile, Face, Lighting, SceneFile, TagObject, CUBE_SIZE_M};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, RenderTarget, Renderer, Shot, ShotSpec};
use swarmcam_sim_bridge::trial::{smear_bin, SmearCurve, VisibilityModel, SMEAR_BINS_CELLS};

use crate::error::{Error, Result};
use crate::files;

/// Cubes a sweep frame.
const CUBES_A_FRAME: usize = 6;
/// A tag counts as labelled (readable in principle) when it is wholly in view and its image is
/// at least this many pixels on its shorter side.
pub const MIN_LABELLED_SIDE_PX: f64 = 10.0;
/// The most frames a value.
pub const MAX_FRAMES: u32 = 10_000;
/// The range of the cubes' distance ahead of the lens, metres, where it is not swept.
const AHEAD_M: std::ops::Range<f64> = 0.3..1.2;
/// The distances `distance` may sweep, metres.
const DISTANCE_RANGE_M: std::ops::RangeInclusive<f64> = 0.05..=5.0;

/// The condition a sweep varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Param {
    /// Forward speed, m/s.
    Speed,
    /// Turn rate, deg/s.
    Turn,
    /// Exposure, ms.
    Exposure,
    /// The shortest exposure the auto-exposure may choose, ms (`--min-exposure-ms`).
    MinExposure,
    /// Sun elevation, degrees (the lighting's sun, or one of 100,000 lux from azimuth 135 deg).
    SunElevation,
    /// The sun's azimuth from the rover's heading, degrees counter-clockwise (0: ahead).
    SunBearing,
    /// Every cube this far ahead of the lens, metres (instead of 0.3 to 1.2 m).
    Distance,
}

impl Param {
    /// The name as the command line and the JSON write it.
    pub fn name(self) -> &'static str {
        match self {
            Param::Speed => "speed",
            Param::Turn => "turn",
            Param::Exposure => "exposure",
            Param::MinExposure => "min-exposure",
            Param::SunElevation => "sun-elevation",
            Param::SunBearing => "sun-bearing",
            Param::Distance => "distance",
        }
    }
}

/// A sweep: the swept condition and its values, and everything else held fixed.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The condition swept.
    pub param: Param,
    /// Its values.
    pub values: Vec<f64>,
    /// Frames a value (1 to [`MAX_FRAMES`]).
    pub frames: u32,
    /// Seed of the poses, layouts and noise (each value sees the same frames).
    pub seed: u64,
    /// Forward speed where it is not swept, m/s.
    pub speed_mps: f64,
    /// Turn rate where it is not swept, deg/s.
    pub turn_degps: f64,
    /// Exposure where it is not swept, ms; `None` for the auto-exposure.
    pub exposure_ms: Option<f64>,
    /// The sensor's shortest exposure, ms; `None` for its own.
    pub min_exposure_ms: Option<f64>,
    /// Sun elevation where it is not swept, degrees; `None` for the lighting's.
    pub sun_elevation_deg: Option<f64>,
    /// Lighting of every frame.
    pub lighting: Lighting,
    /// The camera.
    pub camera: CameraModel,
    /// A linear polariser in front of the lens.
    pub polarizer: bool,
    /// The detector's Gaussian blur before quad detection, pixels (0 to 10).
    pub quad_sigma: f32,
    /// Also tally the side tags read by smear in cells ([`SweepResult::by_smear`]).
    pub by_smear: bool,
    /// Also run the tag-candidate blob detector ([`swarmcam_core::blob`]) on every frame and
    /// tally what it finds against the labels and the tags read.
    pub blobs: bool,
    /// Also deblur every frame from its known motion and exposure
    /// ([`swarmcam_core::deblur`]) and tally what the detector reads on it.
    pub deblur: bool,
    /// With [`Sweep::deblur`]: the Wiener filter's noise-to-signal ratio; `None` for
    /// [`swarmcam_core::deblur::default_nsr`] of each frame.
    pub deblur_nsr: Option<f64>,
    /// With [`Sweep::deblur`]: the motion the deblurring assumes, as a multiple of the true
    /// one (1: known exactly; 1.1: the rover's odometry 10 % high).
    pub deblur_motion_scale: f64,
    /// Also write every rendered frame as DIR/VALUE_FRAME.png.
    pub frames_out: Option<PathBuf>,
}

/// One value's tallies.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Point {
    /// The value.
    pub value: f64,
    /// Frames rendered.
    pub frames: u32,
    /// Tags labelled (wholly in view, at least 10 px on a side).
    pub labelled: usize,
    /// Of them, read by the detector.
    pub detected: usize,
    /// Their share.
    pub fraction_read: f64,
    /// The labelled tags' mean blur, px.
    pub mean_blur_px: f64,
    /// The read side tags' mean world error through the camera model, m.
    pub mean_world_error_m: Option<f64>,
    /// The frames' mean exposure, ms.
    pub mean_exposure_ms: f64,
    /// With [`Sweep::blobs`]: what the tag-candidate detector found.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blobs: Option<BlobPoint>,
    /// With [`Sweep::deblur`]: what the detector read on the deblurred frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deblurred: Option<DeblurPoint>,
}

/// What the detector read on the same frames deblurred from their known motion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DeblurPoint {
    /// Labelled tags read.
    pub detected: usize,
    /// Their share of the labelled tags.
    pub fraction_read: f64,
    /// Labelled tags read on the deblurred frame and not on the frame as it was.
    pub gained: usize,
    /// Labelled tags read on the frame as it was and not on the deblurred one.
    pub lost: usize,
}

/// What the tag-candidate blob detector found at one value: a labelled tag counts as found
/// when a candidate's box holds its centre; a candidate is false when its box holds no tag's
/// centre (of any tag in view, labelled or not).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlobPoint {
    /// Labelled tags with a candidate on them.
    pub labelled_found: usize,
    /// Their share of the labelled tags.
    pub fraction_labelled_found: f64,
    /// Tags the detector read with a candidate on them.
    pub read_found: usize,
    /// Their share of the tags read.
    pub fraction_read_found: f64,
    /// Candidates a frame.
    pub candidates_per_frame: f64,
    /// Candidates on no tag, a frame.
    pub false_per_frame: f64,
}

/// What a sweep found.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepResult {
    /// The adapter it rendered on.
    pub adapter: String,
    /// A point a value.
    pub points: Vec<Point>,
    /// With [`Sweep::by_smear`]: side tags by smear, against the visibility model.
    pub by_smear: Option<Vec<SmearBin>>,
    /// With [`Sweep::by_smear`]: every side tag it counted (`sweep --smear-tags`, what
    /// `fit-smear` reads).
    pub smear_tags: Option<Vec<SmearTagRow>>,
}

/// A point's running sums.
#[derive(Default)]
struct PointSums {
    labelled: usize,
    detected: usize,
    blur_px: f64,
    error_m: f64,
    errors: usize,
    exposure_ms: f64,
    blobs: BlobSums,
    deblur_detected: usize,
    deblur_gained: usize,
    deblur_lost: usize,
}

/// The blob detector's running sums.
#[derive(Default)]
struct BlobSums {
    labelled_found: usize,
    read: usize,
    read_found: usize,
    candidates: usize,
    false_candidates: usize,
}

impl BlobSums {
    fn point(&self, labelled: usize, frames: u32) -> BlobPoint {
        let share = |a: usize, b: usize| if b > 0 { a as f64 / b as f64 } else { 0.0 };
        BlobPoint {
            labelled_found: self.labelled_found,
            fraction_labelled_found: share(self.labelled_found, labelled),
            read_found: self.read_found,
            fraction_read_found: share(self.read_found, self.read),
            candidates_per_frame: self.candidates as f64 / f64::from(frames.max(1)),
            false_per_frame: self.false_candidates as f64 / f64::from(frames.max(1)),
        }
    }
}

/// Tallies one frame's candidates against its labels and the tags read.
fn tally_blobs(sums: &mut BlobSums, blobs: &[Blob], labels: &[TagLabel], found: &[Detection]) {
    let on = |p: [f64; 2]| blobs.iter().any(|b| b.contains(p));
    for l in labels.iter().filter(|l| labelled(l)) {
        let hit = on(l.center_px);
        sums.labelled_found += usize::from(hit);
        if detection_of(l, found).is_some() {
            sums.read += 1;
            sums.read_found += usize::from(hit);
        }
    }
    sums.candidates += blobs.len();
    sums.false_candidates += blobs
        .iter()
        .filter(|b| !labels.iter().any(|l| b.contains(l.center_px)))
        .count();
}

/// What one sweep frame needs and keeps: the renderer, target, detector and mapper.
struct Rig {
    renderer: Renderer,
    target: RenderTarget,
    detector: Detector,
    mapper: CameraMapper,
    model: VisibilityModel,
    deblurrer: Option<Deblurrer>,
}

/// One `--by-smear` bin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SmearBin {
    /// Smear from, to (cells; `None`: open).
    pub cells: [Option<f64>; 2],
    /// Side tags labelled in the bin.
    pub labelled: usize,
    /// Of them, read.
    pub read: usize,
    /// Their share.
    pub fraction_read: f64,
    /// The visibility model's mean chance for the bin's tags, from each tag's smear and cell
    /// size in its label (the smear and the image's own blur in quadrature).
    pub model: f64,
    /// The tags' mean smear, cells, from their labels (`blur_px` over a cell's side).
    pub mean_cells: f64,
    /// Their mean smear as the visibility model reckons it (turn x exposure x smear arm).
    pub mean_model_cells: f64,
    /// The side of their cells in the image, pixels, mean, from their labels.
    pub mean_cell_px: f64,
    /// The same as the visibility model reckons it ([`VisibilityModel::cell_px`]).
    pub mean_model_cell_px: f64,
}

/// One bin's sums.
#[derive(Clone, Copy, Default)]
struct SmearSums {
    tags: usize,
    read: usize,
    cells: f64,
    model_cells: f64,
    chance: f64,
    cell_px: f64,
    model_cell_px: f64,
}

/// `--by-smear`'s tallies, a bin each, and the tags.
#[derive(Clone, Default)]
struct SmearTally {
    bins: [SmearSums; SMEAR_BINS_CELLS.len()],
    tags: Vec<SmearTagRow>,
}

/// One side tag as `--by-smear` counts it: from its label, and as the visibility model sees it
/// (a row of `--smear-tags`; `fit-smear` reads `smear_cells`, `cell_px` and `read`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SmearTagRow {
    /// The sweep's value of the frame.
    pub value: f64,
    /// How far the exposure smeared it, in its cells (its label's `blur_px` over a cell's side).
    pub smear_cells: f64,
    /// The side of its cells in the image, px, from its label.
    pub cell_px: f64,
    /// The smear as the visibility model reckons it (turn x exposure x smear arm), cells.
    pub model_smear_cells: f64,
    /// The cell size as the visibility model reckons it, px.
    pub model_cell_px: f64,
    /// Whether the detector read it.
    pub read: bool,
}

impl SmearTally {
    fn add(&mut self, t: SmearTagRow) {
        let b = &mut self.bins[smear_bin(t.smear_cells)];
        b.tags += 1;
        b.read += t.read as usize;
        b.cells += t.smear_cells;
        b.model_cells += t.model_smear_cells;
        b.chance += SmearCurve::MODEL.chance(t.smear_cells, t.cell_px);
        b.cell_px += t.cell_px;
        b.model_cell_px += t.model_cell_px;
        self.tags.push(t);
    }

    fn rows(&self) -> Vec<SmearBin> {
        let mut rows = Vec::new();
        for (i, b) in self.bins.iter().enumerate() {
            if b.tags == 0 {
                continue;
            }
            let n = b.tags as f64;
            rows.push(SmearBin {
                cells: [
                    Some(SMEAR_BINS_CELLS[i]),
                    SMEAR_BINS_CELLS.get(i + 1).copied(),
                ],
                labelled: b.tags,
                read: b.read,
                fraction_read: b.read as f64 / n,
                model: b.chance / n,
                mean_cells: b.cells / n,
                mean_model_cells: b.model_cells / n,
                mean_cell_px: b.cell_px / n,
                mean_model_cell_px: b.model_cell_px / n,
            });
        }
        rows
    }
}

/// The tag's image area, px^2 (its corners' polygon).
fn quad_area(c: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// How far the exposure smears a tag in units of its cells: its centre's motion over the side
/// of a cell (an eighth of the black square's, from its image area).
fn smear_cells(l: &TagLabel) -> f64 {
    l.blur_px / cell_px(l).max(1e-9)
}

/// The side of a tag's cell in the image, pixels: an eighth of its black square's, from its area.
fn cell_px(l: &TagLabel) -> f64 {
    quad_area(&l.corners_px).sqrt() / 8.0
}

/// One frame's scenario: a rover pose and cubes scattered in its view, `ahead_m` (a range) in
/// front of the lens.
fn scenario(
    rng: &mut ChaCha8Rng,
    cam: &CameraModel,
    ahead_m: std::ops::Range<f64>,
) -> (Pose2, Vec<CubeFile>) {
    let pose = Pose2 {
        x_m: rng.random_range(-3.0..3.0),
        y_m: rng.random_range(-3.0..3.0),
        heading_rad: rng.random_range(0.0..std::f64::consts::TAU),
    };
    let mut cubes: Vec<CubeFile> = Vec::new();
    let mut placed: Vec<DVec2> = Vec::new();
    let mut tries = 0;
    while cubes.len() < CUBES_A_FRAME && tries < 200 {
        tries += 1;
        let ahead = if ahead_m.end > ahead_m.start {
            rng.random_range(ahead_m.clone())
        } else {
            ahead_m.start
        };
        let side = rng.random_range(-0.35..0.35) * ahead;
        let (s, c) = pose.heading_rad.sin_cos();
        let fwd = cam.mount.forward_m + ahead;
        let left = cam.mount.left_m + side;
        let p = DVec2::new(pose.x_m + fwd * c - left * s, pose.y_m + fwd * s + left * c);
        if placed.iter().any(|q| q.distance(p) < 0.12) {
            continue;
        }
        placed.push(p);
        cubes.push(CubeFile {
            position_m: [p.x, p.y],
            yaw_deg: rng.random_range(0.0..90.0),
            tag_id: None,
        });
    }
    (pose, cubes)
}

/// Whether a sweep counts `l` as labelled: wholly visible, its shorter side at least
/// [`MIN_LABELLED_SIDE_PX`] (a tag a detector could be asked to read).
pub fn labelled(l: &TagLabel) -> bool {
    l.visible_fraction == 1.0 && l.short_side_px() >= MIN_LABELLED_SIDE_PX
}

impl Sweep {
    /// Checks the settings a sweep adds to those its parts check.
    fn check(&self) -> Result<()> {
        if self.values.is_empty() {
            return Err(Error::invalid(
                "--values",
                "(none)",
                "give at least one value",
            ));
        }
        if let Some(v) = self.values.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("--values", v, "give finite numbers"));
        }
        if self.frames == 0 || self.frames > MAX_FRAMES {
            return Err(Error::invalid(
                "--frames",
                self.frames,
                format!("use 1 to {MAX_FRAMES}"),
            ));
        }
        if !(self.quad_sigma.is_finite() && (0.0..=10.0).contains(&self.quad_sigma)) {
            return Err(Error::invalid(
                "--quad-sigma",
                self.quad_sigma,
                "use 0 to 10 pixels",
            ));
        }
        if !(self.deblur_motion_scale.is_finite()
            && (0.0..=4.0).contains(&self.deblur_motion_scale))
        {
            return Err(Error::invalid(
                "--deblur-motion-scale",
                self.deblur_motion_scale,
                "use 0 to 4 (1: the true motion)",
            ));
        }
        if let Some(n) = self.deblur_nsr.filter(|n| !(n.is_finite() && *n > 0.0)) {
            return Err(Error::invalid(
                "--deblur-nsr",
                n,
                "use a ratio above 0, such as 0.003",
            ));
        }
        if self.param == Param::Distance {
            if let Some(v) = self.values.iter().find(|v| !DISTANCE_RANGE_M.contains(*v)) {
                return Err(Error::invalid(
                    "--values",
                    format!("distance {v} m"),
                    "use 0.05 to 5 m",
                ));
            }
        }
        Ok(())
    }

    /// Renders and reads every frame of every value, on the adapter whose name contains
    /// `adapter` (any, if `None`).
    pub fn run(&self, adapter: Option<&str>) -> Result<SweepResult> {
        self.check()?;
        if let Some(dir) = &self.frames_out {
            std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
        }
        let gpu = Gpu::new(adapter)?;
        let renderer = Renderer::new(&gpu, &assets::default_dir())?;
        let target = renderer.target(&self.camera)?;
        let mut rig = Rig {
            renderer,
            target,
            detector: Detector::new(&DetectorConfig {
                quad_sigma: self.quad_sigma,
                ..DetectorConfig::default()
            })?,
            mapper: CameraMapper {
                camera: self.camera.clone(),
            },
            model: VisibilityModel::of_camera(swarmcam_core::fov::REPORT, &self.camera),
            deblurrer: self.deblur.then(|| Deblurrer::new(&self.camera)),
        };
        let mut points = Vec::new();
        let mut smear = SmearTally::default();
        for &value in &self.values {
            let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
            let mut sums = PointSums::default();
            for frame_index in 0..self.frames {
                self.frame(
                    &mut rig,
                    &mut rng,
                    value,
                    frame_index,
                    &mut sums,
                    &mut smear,
                )?;
            }
            let n = sums.labelled;
            points.push(Point {
                value,
                frames: self.frames,
                labelled: n,
                detected: sums.detected,
                fraction_read: if n > 0 {
                    sums.detected as f64 / n as f64
                } else {
                    0.0
                },
                mean_blur_px: if n > 0 { sums.blur_px / n as f64 } else { 0.0 },
                mean_world_error_m: (sums.errors > 0).then(|| sums.error_m / sums.errors as f64),
                mean_exposure_ms: sums.exposure_ms / self.frames as f64,
                blobs: self.blobs.then(|| sums.blobs.point(n, self.frames)),
                deblurred: self.deblur.then(|| DeblurPoint {
                    detected: sums.deblur_detected,
                    fraction_read: if n > 0 {
                        sums.deblur_detected as f64 / n as f64
                    } else {
                        0.0
                    },
                    gained: sums.deblur_gained,
                    lost: sums.deblur_lost,
                }),
            });
        }
        Ok(SweepResult {
            adapter: rig.renderer.adapter_name().to_string(),
            points,
            by_smear: self.by_smear.then(|| smear.rows()),
            smear_tags: self.by_smear.then_some(smear.tags),
        })
    }

    /// The scene and shot of one frame at `value`.
    fn frame_shot(
        &self,
        rng: &mut ChaCha8Rng,
        value: f64,
        frame_index: u32,
    ) -> Result<(Scene, Shot)> {
        let ahead = if self.param == Param::Distance {
            value..value
        } else {
            AHEAD_M
        };
        let (pose, cubes) = scenario(rng, &self.camera, ahead);
        let mut scene: Scene = SceneFile {
            cubes,
            ..Default::default()
        }
        .validate("sweep frame")?;
        scene.set_lighting(self.lighting);
        scene.set_sun(self.sun_elevation_deg, None, None)?;
        match self.param {
            Param::SunElevation => scene.set_sun(Some(value), None, None)?,
            Param::SunBearing => {
                scene.set_sun(None, Some(pose.heading_rad.to_degrees() + value), None)?
            }
            _ => {}
        }
        let mut spec = ShotSpec {
            polarizer: self.polarizer,
            speed_mps: self.speed_mps,
            turn_degps: self.turn_degps,
            exposure_ms: self.exposure_ms,
            min_exposure_ms: self.min_exposure_ms,
            seed: self
                .seed
                .wrapping_mul(1_000_003)
                .wrapping_add(frame_index as u64),
            ..ShotSpec::default()
        };
        match self.param {
            Param::Speed => spec.speed_mps = value,
            Param::Turn => spec.turn_degps = value,
            Param::Exposure => spec.exposure_ms = Some(value),
            Param::MinExposure => spec.min_exposure_ms = Some(value),
            _ => {}
        }
        let shot = Shot::from_spec(&scene, &self.camera, pose, &spec)?;
        Ok((scene, shot))
    }

    /// Renders, reads and tallies one frame.
    fn frame(
        &self,
        rig: &mut Rig,
        rng: &mut ChaCha8Rng,
        value: f64,
        frame_index: u32,
        sums: &mut PointSums,
        smear: &mut SmearTally,
    ) -> Result<()> {
        let (scene, shot) = self.frame_shot(rng, value, frame_index)?;
        let cam = &self.camera;
        let pose = shot.pose;
        sums.exposure_ms += shot.exposure.exposure_s * 1e3;
        let gpu_scene = rig.renderer.upload_scene(&scene)?;
        let frame = rig.renderer.render_shot(&gpu_scene, &rig.target, &shot)?;
        let mut labels = tag_labels(&scene, cam, &pose, &frame.range);
        set_blur(
            &mut labels,
            &scene,
            cam,
            &pose,
            &shot.motion,
            shot.exposure.exposure_s,
        );
        if let Some(dir) = &self.frames_out {
            let path = dir.join(format!("{value}_{frame_index:04}.png"));
            files::write_all_or_nothing(&[(path, files::encode_png(&frame.to_image())?)])?;
        }
        // One grey image for both detectors.
        let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
        let found = rig.detector.detect(&gray);
        if self.blobs {
            let blobs = find_blobs(&gray, &BlobConfig::default())?;
            tally_blobs(&mut sums.blobs, &blobs, &labels, &found);
        }
        if let Some(deblurrer) = rig.deblurrer.as_mut() {
            let k = self.deblur_motion_scale;
            let settings = DeblurSettings {
                motion: Motion {
                    speed_mps: shot.motion.speed_mps * k,
                    turn_radps: shot.motion.turn_radps * k,
                },
                exposure_s: shot.exposure.exposure_s,
                nsr: self.deblur_nsr,
            };
            let sharp = deblurrer.deblur(&gray, &settings)?;
            let found_sharp = rig.detector.detect(&sharp);
            for l in labels.iter().filter(|l| labelled(l)) {
                let (before, after) = (
                    detection_of(l, &found).is_some(),
                    detection_of(l, &found_sharp).is_some(),
                );
                sums.deblur_detected += usize::from(after);
                sums.deblur_gained += usize::from(after && !before);
                sums.deblur_lost += usize::from(before && !after);
            }
        }
        if self.by_smear {
            let model = VisibilityModel {
                exposure_s: shot.exposure.exposure_s,
                ..rig.model
            };
            let turn_radps = shot.motion.turn_radps;
            let seen = FrameSeen {
                value,
                scene: &scene,
                pose: &pose,
                labels: &labels,
                found: &found,
            };
            tally_smear(smear, &seen, &model, turn_radps);
        }
        let faces = scene.tag_faces();
        for l in labels.iter().filter(|l| labelled(l)) {
            sums.labelled += 1;
            sums.blur_px += l.blur_px;
            let Some(d) = detection_of(l, &found) else {
                continue;
            };
            sums.detected += 1;
            if l.face == Face::PlusZ {
                continue;
            }
            let truth = faces
                .iter()
                .find(|f| f.object == l.object && f.face == l.face)
                .map(|f| f.center.truncate());
            let obs = Observation {
                pixel: DVec2::from(d.center_px),
                height_m: CUBE_TAG_CENTRE_HEIGHT_M,
                corners_px: None,
            };
            if let (Some(t), Ok(r)) = (truth, rig.mapper.robot_point(&obs)) {
                sums.error_m += map::world_point(&pose, cam, r).distance(t);
                sums.errors += 1;
            }
        }
        Ok(())
    }
}

/// What a frame showed and what the detector read in it, at the sweep's `value`.
struct FrameSeen<'a> {
    value: f64,
    scene: &'a Scene,
    pose: &'a Pose2,
    labels: &'a [TagLabel],
    found: &'a [Detection],
}

/// Tallies a frame's side tags by smear: per cube, as the visibility model counts, the side
/// tag most squarely turned to the lens (the largest image).
fn tally_smear(
    smear: &mut SmearTally,
    seen: &FrameSeen<'_>,
    model: &VisibilityModel,
    turn_radps: f64,
) {
    let (scene, pose) = (seen.scene, seen.pose);
    let faces = scene.tag_faces();
    let sides: Vec<&TagLabel> = seen
        .labels
        .iter()
        .filter(|l| labelled(l) && l.face != Face::PlusZ)
        .collect();
    for l in &sides {
        let frontal = sides
            .iter()
            .filter(|o| o.object == l.object)
            .all(|o| quad_area(&o.corners_px) <= quad_area(&l.corners_px));
        let face = faces
            .iter()
            .find(|f| f.object == l.object && f.face == l.face);
        if let (true, Some(f), TagObject::Cube { index }) = (frontal, face, l.object) {
            let cube = scene.cubes[index].position_m.extend(CUBE_SIZE_M / 2.0);
            let normal = (f.center - cube).normalize();
            let arm = model.smear_arm_m(pose, f.center, normal);
            smear.add(SmearTagRow {
                value: seen.value,
                smear_cells: smear_cells(l),
                cell_px: cell_px(l),
                model_smear_cells: model.blur_cells(turn_radps, arm),
                model_cell_px: model.cell_px(pose, f.center, normal),
                read: detection_of(l, seen.found).is_some(),
            });
        }
    }
}
