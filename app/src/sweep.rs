//! The sweep experiment (`swarmcam sweep`): how detection and mapping degrade as one
//! condition changes, over many rendered frames with seeded poses and layouts. [`Sweep::run`]
//! tallies; the front end prints.

use std::path::PathBuf;

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use swarmcam_core::blob::{find_blobs, BlobConfig};
use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::{detection_of, set_blur, tag_labels, TagLabel};
use swarmcam_core::map::{self, CameraMapper, GroundMapper, Observation, CUBE_TAG_CENTRE_HEIGHT_M};
use swarmcam_core::motion::Motion;
use swarmcam_core::scene::{CubeFile, Face, Lighting, SceneFile};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, RenderTarget, Renderer, Shot, ShotSpec};
use swarmcam_sim_bridge::trial::VisibilityModel;

use crate::detector::{ExternalDetector, FrameImage};
use crate::error::{Error, Result};
use crate::files;

mod blobs;
mod external;
mod smear;
pub use blobs::BlobPoint;
use blobs::{tally_blobs, BlobSums};
pub use external::ExternalPoint;
use external::{ExternalSums, Scratch};
use smear::{tally_smear, FrameSeen, SmearTally};
pub use smear::{SmearBin, SmearTagRow};

/// Cubes a sweep frame.
const CUBES_A_FRAME: usize = 6;
pub use swarmcam_core::labels::MIN_LABELLED_SIDE_PX;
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
    /// The rolling shutter's read-out, top row to bottom, ms (0: global shutter).
    RollingShutter,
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
            Param::RollingShutter => "rolling-shutter",
        }
    }

    /// Every parameter.
    pub const ALL: [Param; 8] = [
        Param::Speed,
        Param::Turn,
        Param::Exposure,
        Param::MinExposure,
        Param::SunElevation,
        Param::SunBearing,
        Param::Distance,
        Param::RollingShutter,
    ];

    /// The parameter of a name ([`Param::name`]).
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
                Error::invalid("param", name, format!("use {}", names.join(", ")))
            })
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
    /// With another detector ([`Sweep::run_with`]): what it read on the same frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub external: Option<ExternalPoint>,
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
    external: ExternalSums,
}

/// What one sweep frame needs and keeps: the renderer, target, detector and mapper.
struct Rig<'a> {
    renderer: Renderer,
    target: RenderTarget,
    detector: Detector,
    mapper: CameraMapper,
    model: VisibilityModel,
    deblurrer: Option<Deblurrer>,
    /// Another detector, and where its frames go when the sweep keeps none.
    external: Option<(&'a mut dyn ExternalDetector, Option<Scratch>)>,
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

/// Whether a sweep counts `l` as labelled: [`TagLabel::is_labelled`].
pub fn labelled(l: &TagLabel) -> bool {
    l.is_labelled()
}

impl Sweep {
    /// A sweep of `param` over `values` through `camera`, everything else at the command
    /// line's defaults: 20 frames a value, seed 0, a still rover, the auto-exposure, indoors,
    /// no extra tallies, no frames kept.
    pub fn new(param: Param, values: Vec<f64>, camera: CameraModel) -> Self {
        Sweep {
            param,
            values,
            frames: 20,
            seed: 0,
            speed_mps: 0.0,
            turn_degps: 0.0,
            exposure_ms: None,
            min_exposure_ms: None,
            sun_elevation_deg: None,
            lighting: Lighting::Indoor,
            camera,
            polarizer: false,
            quad_sigma: 0.0,
            by_smear: false,
            blobs: false,
            deblur: false,
            deblur_nsr: None,
            deblur_motion_scale: 1.0,
            frames_out: None,
        }
    }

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
        self.run_with(adapter, None)
    }

    /// [`Sweep::run`], with `external` reading every frame too (as a PNG file: the kept
    /// frame, or one in a scratch folder removed afterwards), matched to the labels as
    /// `swarmcam score` matches ([`Point::external`]).
    pub fn run_with(
        &self,
        adapter: Option<&str>,
        external: Option<&mut dyn ExternalDetector>,
    ) -> Result<SweepResult> {
        self.check()?;
        let external = external.map(|e| (e, None));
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
            external,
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
                external: rig
                    .external
                    .as_ref()
                    .map(|(e, _)| sums.external.point(e.name(), n, self.frames)),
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
            Param::RollingShutter => spec.rolling_shutter_ms = value,
            _ => {}
        }
        let shot = Shot::from_spec(&scene, &self.camera, pose, &spec)?;
        Ok((scene, shot))
    }

    /// Writes a frame's PNG and its labels (`swarmcam score` reads them: the labels of
    /// `render --labels`, plus `frame` with its index and image, `lighting` and `sweep` with
    /// the parameter and value).
    fn write_frame(
        &self,
        dir: &std::path::Path,
        rig: &Rig,
        (scene, shot, frame): (&Scene, &Shot, &swarmcam_renderer::Frame),
        value: f64,
        frame_index: u32,
    ) -> Result<()> {
        let stem = format!("{value}_{frame_index:04}");
        let labels = crate::frame::labels(
            rig.renderer.adapter_name(),
            scene,
            &self.camera,
            shot,
            frame,
        )?;
        let mut json = serde_json::to_value(&labels)?;
        json["frame"] = serde_json::json!({
            "index": self.frame_number(value, frame_index),
            "image": format!("{stem}.png"),
        });
        json["lighting"] = self.lighting.name().into();
        json["sweep"] = serde_json::json!({ "param": self.param.name(), "value": value });
        let mut text = serde_json::to_vec_pretty(&json)?;
        text.push(b'\n');
        files::write_all_or_nothing(&[
            (
                dir.join(format!("{stem}.png")),
                files::encode_png(&frame.to_image())?,
            ),
            (dir.join(format!("{stem}.json")), text),
        ])
    }

    /// A frame's place in the sweep: values in order, then frames.
    fn frame_number(&self, value: f64, frame_index: u32) -> u64 {
        let value_pos = self.values.iter().position(|v| *v == value).unwrap_or(0);
        value_pos as u64 * self.frames as u64 + frame_index as u64
    }

    /// Runs the other detector on a frame, written as a PNG where the sweep keeps its frames
    /// or in the scratch folder, and tallies it.
    fn external(
        &self,
        rig: &mut Rig,
        frame: &swarmcam_renderer::Frame,
        (value, frame_index): (f64, u32),
        labels: &[TagLabel],
        sums: &mut PointSums,
    ) -> Result<()> {
        let Some((detector, scratch)) = rig.external.as_mut() else {
            return Ok(());
        };
        let png = match &self.frames_out {
            // write_frame has written it.
            Some(dir) => dir.join(format!("{value}_{frame_index:04}.png")),
            None => {
                let dir = match scratch {
                    Some(s) => s,
                    None => scratch.insert(Scratch::new()?),
                };
                let png = dir.0.join("frame.png");
                let bytes = files::encode_png(&frame.to_image())?;
                files::write_all_or_nothing(&[(png.clone(), bytes)])?;
                png
            }
        };
        let found = detector.detect(&FrameImage {
            png: &png,
            rgb: &frame.rgb,
            width: frame.width,
            height: frame.height,
            index: self.frame_number(value, frame_index),
        })?;
        sums.external.add(labels, &found);
        Ok(())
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
            self.write_frame(dir, rig, (&scene, &shot, &frame), value, frame_index)?;
        }
        self.external(rig, &frame, (value, frame_index), &labels, sums)?;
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
