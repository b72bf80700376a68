//! The trial's cameras: the renderer and the detection core in the loop
//! ([`RenderedCamera`]), and the check of the visibility model against it ([`ModelCheck`]);
//! the report's comparison table ([`report`]). The trial itself is
//! `swarmcam-sim-bridge::trial`.

use glam::DVec2;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::fov;
use swarmcam_core::labels::{detection_of, set_blur, tag_labels};
use swarmcam_core::layout::Distribution;
use swarmcam_core::map::CameraMapper;
use swarmcam_core::scene::{
    ArenaFile, CubeFile, Face as CubeFace, HomeFile, SceneFile, TagObject, RESOURCE_TAG_ID,
};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Frame, Gpu, Renderer, Shot, ShotSpec};
use swarmcam_sim_bridge::trial::{
    self, Around, Behaviour, Camera, Face, Glance, Magnetometer, Search, TrialConfig, TrialResult,
    VisibilityModel,
};
use swarmcam_sim_bridge::BoxError;

use crate::error::Result;
use crate::sighting::map_detections;
use swarmcam_core::blob::{find_blobs, BlobConfig};
use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::gray::GrayImage;

/// The visibility model of the real camera: its trapezoid of visible ground.
pub fn visibility_model() -> Result<VisibilityModel> {
    let camera = CameraModel::swarmie();
    let trapezoid = fov::analytic(&camera)?;
    Ok(VisibilityModel::of_camera(trapezoid, &camera))
}

/// Cubes farther than this from a rover are left out of its frame's scene, metres.
const NEAR_M: f64 = 2.0;
/// A detection mapped within this of a cube is that cube, metres.
const MATCH_M: f64 = 0.1;

/// The camera in the loop: each frame rendered from the rover's pose with the cubes still in
/// the arena, detected, and each detection mapped to the ground and matched to the nearest cube.
pub struct RenderedCamera {
    renderer: Renderer,
    target: swarmcam_renderer::RenderTarget,
    detector: Detector,
    mapper: CameraMapper,
    camera: CameraModel,
    arena_m: f64,
    /// Look for tag candidates in every frame ([`Camera::candidates`]).
    blobs: bool,
    /// Candidates in the last frame.
    last_candidates: usize,
    /// Also detect on every frame deblurred from its known motion.
    deblurrer: Option<Deblurrer>,
    /// Render each frame alone, not a camera tick's frames together ([`Camera::look_ahead`]).
    alone: bool,
    /// The frames [`Camera::look_ahead`] rendered together, by the scene and shot that made
    /// them, until a look asks for one.
    ahead: Vec<(Scene, Shot, Frame)>,
    /// Frames rendered ahead, and of them those a look used.
    ahead_counts: (usize, usize),
}

/// What the rendered camera does besides rendering and detecting.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CameraOptions {
    /// Look for tag candidates (`--slow-on-blob`).
    pub blobs: bool,
    /// Also detect on each frame deblurred from the rover's motion (`--deblur`).
    pub deblur: bool,
    /// Render each rover's frame alone (the same frames, one submission each) rather than a
    /// camera tick's rovers' frames in one submission.
    pub alone: bool,
}

/// What one rendered frame showed.
#[derive(Default)]
struct Look {
    /// As the rover sees it: each detection mapped to the ground and matched to the nearest
    /// cube (index into the trial's cubes, and its position in the rover's frame).
    seen: Vec<(usize, DVec2)>,
    /// Exactly, when asked: each detection matched to the labelled tag it reads (see
    /// [`detection_of`]), as (cube index, whether it was the cube's top tag).
    read: Vec<(usize, bool)>,
}

impl RenderedCamera {
    /// The real camera (`swarmie`) on the adapter whose name contains `adapter` (any, if
    /// `None`), for a trial in an arena `arena_m` across.
    pub fn new(adapter: Option<&str>, arena_m: f64) -> Result<Self> {
        Self::with_options(adapter, arena_m, CameraOptions::default())
    }

    /// [`RenderedCamera::new`], looking for tag candidates or deblurring as `options` say.
    pub fn with_options(
        adapter: Option<&str>,
        arena_m: f64,
        options: CameraOptions,
    ) -> Result<Self> {
        let camera = CameraModel::swarmie();
        let gpu = Gpu::new(adapter)?;
        let renderer = Renderer::new(&gpu, &assets::default_dir())?;
        let target = renderer.target(&camera)?;
        Ok(RenderedCamera {
            renderer,
            target,
            detector: Detector::new(&DetectorConfig::default())?,
            mapper: CameraMapper {
                camera: camera.clone(),
            },
            deblurrer: options.deblur.then(|| Deblurrer::new(&camera)),
            camera,
            arena_m,
            blobs: options.blobs,
            last_candidates: 0,
            alone: options.alone,
            ahead: Vec::new(),
            ahead_counts: (0, 0),
        })
    }

    /// Frames rendered ahead of the rovers' looks ([`Camera::look_ahead`]), and of them those
    /// a look used.
    pub fn frames_ahead(&self) -> (usize, usize) {
        self.ahead_counts
    }

    /// The shot of a rover at `pose` moving with `speed_mps` and `turn_radps` in `scene`.
    fn shot(&self, scene: &Scene, pose: &Pose2, speed_mps: f64, turn_radps: f64) -> Result<Shot> {
        let spec = ShotSpec {
            speed_mps,
            turn_degps: turn_radps.to_degrees(),
            ..ShotSpec::default()
        };
        Ok(Shot::from_spec(scene, &self.camera, *pose, &spec)?)
    }

    /// Renders the frames of `glances` in one submission, kept for the looks that ask for them.
    fn render_ahead(&mut self, glances: &[Glance<'_>]) -> Result<()> {
        self.ahead.clear();
        let mut asked = Vec::new();
        for g in glances {
            if let Some((scene, _)) = near_scene(self.arena_m, &g.pose, g.around)? {
                let shot = self.shot(&scene, &g.pose, g.speed_mps, g.turn_radps)?;
                asked.push((scene, shot));
            }
        }
        // One frame gains nothing from a submission of its own ahead of time.
        if asked.len() < 2 {
            return Ok(());
        }
        let scenes = asked
            .iter()
            .map(|(scene, _)| self.renderer.upload_scene(scene))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let views: Vec<_> = scenes
            .iter()
            .zip(&asked)
            .map(|(g, (_, s))| (g, s))
            .collect();
        let frames = self.renderer.render_many(&self.target, &views)?;
        self.ahead_counts.0 += frames.len();
        self.ahead = asked
            .into_iter()
            .zip(frames)
            .map(|((scene, shot), frame)| (scene, shot, frame))
            .collect();
        Ok(())
    }

    /// The frame of `shot` in `scene`: rendered ahead if it was, else now.
    fn frame(&mut self, scene: &Scene, shot: &Shot) -> Result<Frame> {
        if let Some(i) = self
            .ahead
            .iter()
            .position(|(s, sh, _)| s == scene && sh == shot)
        {
            self.ahead_counts.1 += 1;
            return Ok(self.ahead.swap_remove(i).2);
        }
        let gpu_scene = self.renderer.upload_scene(scene)?;
        Ok(self.renderer.render_shot(&gpu_scene, &self.target, shot)?)
    }

    /// Renders the frame of a rover at `pose`, detects and maps it; with `exact`, also
    /// which cube and face each detection read, from the frame's labels.
    fn look(
        &mut self,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        around: Around<'_>,
        exact: bool,
    ) -> Result<Look> {
        let cubes = around.cubes;
        self.last_candidates = 0;
        let Some((scene, near)) = near_scene(self.arena_m, pose, around)? else {
            return Ok(Look::default());
        };
        let shot = self.shot(&scene, pose, speed_mps, turn_radps)?;
        let frame = self.frame(&scene, &shot)?;
        let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
        if self.blobs {
            self.last_candidates = find_blobs(&gray, &BlobConfig::default())?.len();
        }
        let mut found = self.detector.detect(&gray);
        if let Some(d) = self.deblurrer.as_mut() {
            // The frame and its deblurred copy both: deblurring loses a few tags the frame
            // reads (docs/report-future-work.md); each cube is matched once below.
            let settings = DeblurSettings {
                motion: shot.motion,
                exposure_s: shot.exposure.exposure_s,
                nsr: None,
            };
            found.extend(self.detector.detect(&d.deblur(&gray, &settings)?));
        }
        let mut read = Vec::new();
        if exact {
            let mut labels = tag_labels(&scene, &self.camera, pose, &frame.range);
            let exposure_s = shot.exposure.exposure_s;
            set_blur(
                &mut labels,
                &scene,
                &self.camera,
                pose,
                &shot.motion,
                exposure_s,
            );
            for l in &labels {
                if let (TagObject::Cube { index }, Some(_)) = (l.object, detection_of(l, &found)) {
                    read.push((near[index], l.face == CubeFace::PlusZ));
                }
            }
        }
        let mut seen: Vec<(usize, DVec2)> = Vec::new();
        for m in map_detections(&self.mapper, pose, &found) {
            if m.id != RESOURCE_TAG_ID {
                continue;
            }
            let nearest = near.iter().copied().min_by(|&a, &b| {
                cubes[a]
                    .distance(m.world_m)
                    .total_cmp(&cubes[b].distance(m.world_m))
            });
            if let Some(i) = nearest {
                if cubes[i].distance(m.world_m) < MATCH_M && !seen.iter().any(|(j, _)| *j == i) {
                    seen.push((i, pose.to_local(cubes[i])));
                }
            }
        }
        Ok(Look { seen, read })
    }
}

/// The scene a rover at `pose` can see: the arena, home, and the cubes and other rovers
/// within 2 m (a small scene renders fast), and which of the cubes those are; `None` when
/// no cube is near.
fn near_scene(
    arena_m: f64,
    pose: &Pose2,
    around: Around<'_>,
) -> Result<Option<(Scene, Vec<usize>)>> {
    let cubes = around.cubes;
    let near: Vec<usize> = (0..cubes.len())
        .filter(|&i| cubes[i].distance(pose.position()) < NEAR_M)
        .collect();
    if near.is_empty() {
        return Ok(None);
    }
    // A cube a rover has driven over (the trial does not stop them) is hidden under it.
    let rovers: Vec<swarmcam_core::scene::Rover> = around
        .rovers
        .iter()
        .filter(|r| r.position().distance(pose.position()) < NEAR_M)
        .map(|r| swarmcam_core::scene::Rover {
            position_m: r.position(),
            heading_rad: r.heading_rad,
        })
        .collect();
    let near: Vec<usize> = near
        .into_iter()
        .filter(|&i| !rovers.iter().any(|r| r.covers(cubes[i], 0.0)))
        .collect();
    let file = SceneFile {
        arena: Some(ArenaFile {
            size_m: arena_m,
            wall_height_m: swarmcam_core::scene::WALL_HEIGHT_M,
        }),
        home: Some(HomeFile {
            tags: None,
            center_m: [0.0, 0.0],
        }),
        sun: None,
        ambient: None,
        cubes: near
            .iter()
            .map(|&i| CubeFile {
                position_m: cubes[i].to_array(),
                yaw_deg: 0.0,
                tag_id: None,
            })
            .collect(),
        ..Default::default()
    };
    let mut scene = file.validate("trial frame")?;
    // Rovers are added as they stand: the trial lets them meet cubes and each other.
    scene.rovers = rovers;
    Ok(Some((scene, near)))
}

impl Camera for RenderedCamera {
    fn see(
        &mut self,
        _robot: usize,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        around: Around<'_>,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Vec<(usize, DVec2)>, BoxError> {
        Ok(self.look(pose, speed_mps, turn_radps, around, false)?.seen)
    }

    fn look_ahead(&mut self, glances: &[Glance<'_>]) -> Result<(), BoxError> {
        if !self.alone {
            self.render_ahead(glances)?;
        }
        Ok(())
    }

    fn candidates(&self) -> Option<usize> {
        self.blobs.then_some(self.last_candidates)
    }
}

/// A trial's result, and the model check where asked for (`trial --json` writes it).
#[derive(Serialize)]
pub struct TrialOutput {
    /// What the trial did.
    #[serde(flatten)]
    pub result: TrialResult,
    /// With [`TrialCamera::CompareModel`]: the model against the camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_check: Option<CheckSummary>,
    /// With [`TrialCamera::CompareModel`]: every candidate the model offered, one by one (not
    /// printed with the rest: `trial --model-candidates FILE.json` writes them).
    #[serde(skip)]
    pub model_candidates: Option<Vec<CandidateRow>>,
}

/// What the rovers see with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrialCamera {
    /// The visibility model (fast).
    Model,
    /// The renderer and the detector on every frame ([`RenderedCamera`]).
    Rendered,
    /// The rendered camera, with the visibility model checked against it ([`ModelCheck`]).
    CompareModel,
}

/// Runs a trial with `camera` (a rendered one on the adapter matching `adapter`, deblurring
/// its frames with `deblur`; it looks for tag candidates when the trial slows down on them).
pub fn run(
    config: &TrialConfig,
    camera: TrialCamera,
    adapter: Option<&str>,
    deblur: bool,
) -> Result<TrialOutput> {
    let model = visibility_model()?;
    let options = CameraOptions {
        blobs: config.slow_on_blob,
        deblur,
        alone: false,
    };
    let (result, model_check, model_candidates) = match camera {
        TrialCamera::Model => (trial::run(config, &mut model.clone(), &model)?, None, None),
        TrialCamera::Rendered => {
            let mut cam = RenderedCamera::with_options(adapter, config.arena_m, options)?;
            (trial::run(config, &mut cam, &model)?, None, None)
        }
        TrialCamera::CompareModel => {
            let cam = RenderedCamera::new(adapter, config.arena_m)?;
            let mut check = ModelCheck::new(cam, model);
            let result = trial::run(config, &mut check, &model)?;
            (result, Some(check.summary()), Some(check.rows))
        }
    };
    Ok(TrialOutput {
        result,
        model_check,
        model_candidates,
    })
}

/// Bounds of the turn-rate bins of the model check, deg/s (the last is open).
const CHECK_TURN_BINS: [f64; 7] = [0.0, 10.0, 20.0, 40.0, 50.0, 70.0, 180.0];

/// `--compare-model`: the camera in the loop decides what rovers see; the visibility model is
/// asked about the same frames, and each of its candidates is tallied against what the camera
/// read, by the frame's labels (which cube, which face), not by where the rover mapped it.
pub struct ModelCheck {
    camera: RenderedCamera,
    model: VisibilityModel,
    frames: usize,
    camera_reads: usize,
    reads_outside_model: usize,
    /// [face][turn bin].
    tally: [[Tally; CHECK_TURN_BINS.len() - 1]; 2],
    /// Every candidate, one by one.
    rows: Vec<CandidateRow>,
}

/// One candidate the visibility model offered in a rendered frame, as the model reckons it,
/// and what the camera read of its cube: what a refit of the model's margins needs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CandidateRow {
    /// `side` or `top`: the tag the model offered.
    pub tag: &'static str,
    /// The rover's speed, m/s.
    pub speed_mps: f64,
    /// Its turn rate's size, deg/s.
    pub turn_degps: f64,
    /// How far ahead of the lens the cube is, metres.
    pub ahead_m: f64,
    /// How far inside the view's nearer side, metres.
    pub edge_margin_m: f64,
    /// Whether that side is the left (the cube left of the line ahead of the lens).
    pub left: bool,
    /// The turn's smear of its tag, in the tag's cells.
    pub smear_cells: f64,
    /// The side of its tag's cells in the image, px.
    pub cell_px: f64,
    /// The model's chance of reading it.
    pub model_chance: f64,
    /// The camera read some tag of the cube.
    pub camera_read: bool,
    /// The camera read the offered tag.
    pub camera_read_offered: bool,
}

/// One bin's counts.
#[derive(Clone, Copy, Default)]
struct Tally {
    candidates: usize,
    /// Candidates of which the camera read some tag.
    read: usize,
    /// Candidates whose tag the model offered (side or top) the camera read.
    read_offered: usize,
    /// Sum of the model's chances.
    chance: f64,
}

/// One bin of the model check.
#[derive(Serialize)]
pub struct CheckBin {
    /// `side` or `top`.
    pub tag: &'static str,
    /// Turn rates from, to.
    pub turn_degps: [f64; 2],
    /// Cubes the model offered.
    pub candidates: usize,
    /// Share of the candidates the camera read (any of the cube's tags).
    pub camera_fraction: f64,
    /// Share of the candidates whose offered tag (side or top) the camera read.
    pub camera_fraction_offered_tag: f64,
    /// The model's mean chance of reading them.
    pub model_chance: f64,
}

/// The model check's totals.
#[derive(Serialize)]
pub struct CheckSummary {
    /// Camera frames rendered.
    pub frames: usize,
    /// Cubes the camera read, a frame at a time.
    pub camera_reads: usize,
    /// Of them, cubes the model did not offer.
    pub reads_outside_model: usize,
    /// By tag and turn rate.
    pub bins: Vec<CheckBin>,
}

impl ModelCheck {
    /// The check of `model` against `camera`.
    pub fn new(camera: RenderedCamera, model: VisibilityModel) -> Self {
        ModelCheck {
            camera,
            model,
            frames: 0,
            camera_reads: 0,
            reads_outside_model: 0,
            tally: Default::default(),
            rows: Vec::new(),
        }
    }

    /// The tallies so far.
    pub fn summary(&self) -> CheckSummary {
        let mut bins = Vec::new();
        for (f, tag) in ["side", "top"].into_iter().enumerate() {
            for (k, t) in self.tally[f].iter().enumerate() {
                if t.candidates == 0 {
                    continue;
                }
                let n = t.candidates as f64;
                bins.push(CheckBin {
                    tag,
                    turn_degps: [CHECK_TURN_BINS[k], CHECK_TURN_BINS[k + 1]],
                    candidates: t.candidates,
                    camera_fraction: t.read as f64 / n,
                    camera_fraction_offered_tag: t.read_offered as f64 / n,
                    model_chance: t.chance / n,
                });
            }
        }
        CheckSummary {
            frames: self.frames,
            camera_reads: self.camera_reads,
            reads_outside_model: self.reads_outside_model,
            bins,
        }
    }
}

impl Camera for ModelCheck {
    fn look_ahead(&mut self, glances: &[Glance<'_>]) -> Result<(), BoxError> {
        self.camera.look_ahead(glances)
    }

    fn see(
        &mut self,
        _robot: usize,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        around: Around<'_>,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Vec<(usize, DVec2)>, BoxError> {
        let cubes = around.cubes;
        let look = self
            .camera
            .look(pose, speed_mps, turn_radps, around, true)?;
        let offered = self.model.candidates(pose, cubes);
        let w = turn_radps.abs().to_degrees();
        let bin = CHECK_TURN_BINS[1..]
            .iter()
            .position(|&hi| w < hi)
            .unwrap_or(CHECK_TURN_BINS.len() - 2);
        for c in &offered {
            let top = c.face == Face::Top;
            let read = look.read.iter().any(|(j, _)| *j == c.index);
            let read_offered = look.read.contains(&(c.index, top));
            let chance = self.model.read_chance(c, turn_radps);
            let t = &mut self.tally[usize::from(top)][bin];
            t.candidates += 1;
            t.read += usize::from(read);
            t.read_offered += usize::from(read_offered);
            t.chance += chance;
            self.rows.push(CandidateRow {
                tag: if top { "top" } else { "side" },
                speed_mps,
                turn_degps: w,
                ahead_m: c.ahead_m,
                edge_margin_m: c.edge_margin_m,
                left: pose.to_local(cubes[c.index]).y > self.model.lens_left_m,
                smear_cells: self.model.blur_cells(turn_radps, c.smear_arm_m),
                cell_px: c.cell_px,
                model_chance: chance,
                camera_read: read,
                camera_read_offered: read_offered,
            });
        }
        let mut read: Vec<usize> = look.read.iter().map(|(j, _)| *j).collect();
        read.sort_unstable();
        read.dedup();
        self.frames += 1;
        self.camera_reads += read.len();
        self.reads_outside_model += read
            .iter()
            .filter(|j| !offered.iter().any(|c| c.index == **j))
            .count();
        Ok(look.seen)
    }
}

/// One row of the report's comparison: a behaviour and search on a layout, over
/// [`REPORT_SEEDS`] seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReportRow {
    /// How the rovers behaved.
    pub behaviour: Behaviour,
    /// The search.
    pub search: Search,
    /// The layout.
    pub distribution: Distribution,
    /// Cubes retrieved: mean and sample standard deviation over the seeds.
    pub tags_retrieved_mean: f64,
    /// Their standard deviation.
    pub tags_retrieved_sd: f64,
    /// Cubes detected: mean.
    pub tags_detected_mean: f64,
    /// Their standard deviation.
    pub tags_detected_sd: f64,
    /// The report's retrieved count.
    pub report_tags_retrieved: f64,
    /// The report's detected count, where it gives one.
    pub report_tags_detected: Option<f64>,
    /// Pick-up attempts a trial (locks on a cube), mean.
    pub pickup_attempts_mean: f64,
    /// Cubes picked up a trial, mean.
    pub pickups_mean: f64,
    /// Collisions between rovers a trial, mean.
    pub collisions_mean: f64,
}

/// Seeds a row of the report's comparison averages over.
pub const REPORT_SEEDS: u64 = 10;

/// The report's results (3 rovers, 30 simulated minutes): search, layout, retrieved,
/// detected (REFERENCE.md, "Base code behaviour").
const REPORT_RESULTS: [(Search, Distribution, f64, Option<f64>); 4] = [
    (Search::Weighted, Distribution::Clustered, 60.7, Some(61.7)),
    (Search::Weighted, Distribution::PowerLaw, 62.6, Some(63.3)),
    (Search::Random, Distribution::Clustered, 7.2, None),
    (Search::Random, Distribution::PowerLaw, 10.0, None),
];

/// Mean and sample standard deviation.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt();
    (m, s)
}

/// The report's comparison: 3 rovers, 30 minutes, [`REPORT_SEEDS`] seeds from `seed`, both
/// searches on clustered and power-law layouts, base-code rovers then ideal ones, with the
/// visibility model as the camera.
pub fn report(seed: u64, magnetometer: Magnetometer) -> Result<Vec<ReportRow>> {
    let model = visibility_model()?;
    let mut rows = Vec::new();
    for behaviour in [Behaviour::BaseCode, Behaviour::Ideal] {
        for (search, distribution, report_retrieved, report_detected) in REPORT_RESULTS {
            rows.push(report_row(
                &model,
                seed,
                magnetometer,
                behaviour,
                (search, distribution),
                (report_retrieved, report_detected),
            )?);
        }
    }
    Ok(rows)
}

/// One row of [`report`].
fn report_row(
    model: &VisibilityModel,
    seed: u64,
    magnetometer: Magnetometer,
    behaviour: Behaviour,
    (search, distribution): (Search, Distribution),
    (report_retrieved, report_detected): (f64, Option<f64>),
) -> Result<ReportRow> {
    let mut retrieved = Vec::new();
    let mut detected = Vec::new();
    let (mut attempts, mut pickups, mut collisions) = (0.0, 0.0, 0.0);
    for k in 0..REPORT_SEEDS {
        let config = TrialConfig {
            search,
            distribution,
            seed: seed.wrapping_add(k),
            magnetometer,
            behaviour,
            ..TrialConfig::default()
        };
        let r = trial::run(&config, &mut model.clone(), model)?;
        retrieved.push(r.tags_retrieved as f64);
        detected.push(r.tags_detected as f64);
        attempts += r.pickup_attempts as f64;
        pickups += r.pickups as f64;
        collisions += r.collisions as f64;
    }
    let (rm, rs) = mean_sd(&retrieved);
    let (dm, ds) = mean_sd(&detected);
    let n = REPORT_SEEDS as f64;
    Ok(ReportRow {
        behaviour,
        search,
        distribution,
        tags_retrieved_mean: rm,
        tags_retrieved_sd: rs,
        tags_detected_mean: dm,
        tags_detected_sd: ds,
        report_tags_retrieved: report_retrieved,
        report_tags_detected: report_detected,
        pickup_attempts_mean: attempts / n,
        pickups_mean: pickups / n,
        collisions_mean: collisions / n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rover's frame shows the other rovers near it (issue 21), and no cube one of them
    /// stands on.
    #[test]
    fn the_frame_of_a_rover_shows_the_others_near_it() {
        let me = Pose2::new_deg(0.0, 0.0, 0.0);
        let cubes = [
            DVec2::new(0.8, 0.0),
            DVec2::new(1.2, 0.5),
            DVec2::new(6.0, 0.0),
        ];
        let rovers = [
            Pose2::new_deg(1.2, 0.45, 90.0), // on the second cube
            Pose2::new_deg(0.9, -0.6, 180.0),
            Pose2::new_deg(5.0, 5.0, 0.0), // far away
        ];
        let around = Around {
            cubes: &cubes,
            rovers: &rovers,
        };
        let (scene, near) = near_scene(15.0, &me, around).unwrap().unwrap();
        assert_eq!(near, vec![0]);
        let at: Vec<DVec2> = scene.rovers.iter().map(|r| r.position_m).collect();
        assert_eq!(at, vec![DVec2::new(1.2, 0.45), DVec2::new(0.9, -0.6)]);
        assert!((scene.rovers[1].heading_rad - std::f64::consts::PI).abs() < 1e-12);
        // Nothing near: no frame to render.
        let far = Pose2::new_deg(-5.0, -5.0, 0.0);
        assert!(near_scene(15.0, &far, around).unwrap().is_none());
    }
}
