//! `swarmcam trial`: a swarm of rovers searching an arena (`swarmcam-sim-bridge::trial`), with
//! detection from the visibility model taken from the rendered camera, or the renderer and
//! detector in the loop; `--report` runs the report's comparison.

use anyhow::{anyhow, Result};
use clap::Args;
use glam::DVec2;
use rand_chacha::ChaCha8Rng;

use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::fov;
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::{detection_of, set_blur, tag_labels};
use swarmcam_core::layout::Distribution;
use swarmcam_core::map::{CameraMapper, GroundMapper, Observation, CUBE_TAG_CENTRE_HEIGHT_M};
use swarmcam_core::motion::Motion;
use swarmcam_core::scene::{ArenaFile, CubeFile, HomeFile, SceneFile, TagObject, RESOURCE_TAG_ID};
use swarmcam_core::{CameraModel, Pose2};
use swarmcam_renderer::{assets, Gpu, Renderer, Shot};
use swarmcam_sim_bridge::trial::{
    self, Camera, Face, Magnetometer, Search, TrialConfig, TrialResult, VisibilityModel,
};

/// Arguments of `swarmcam trial`.
#[derive(Args)]
pub struct TrialArgs {
    /// Rovers.
    #[arg(long, default_value_t = 3)]
    robots: usize,
    /// Simulated minutes.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    minutes: f64,
    /// `random` (the base code's random walk) or `weighted` (the report's node-weighted search).
    #[arg(long, default_value = "weighted")]
    search: String,
    /// `uniform`, `clustered` or `power-law`.
    #[arg(long, default_value = "clustered")]
    distribution: String,
    /// Seed of the layout, the searches and the detection draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Arena side, metres.
    #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
    arena_m: f64,
    /// Heading source: `ideal`, `raw` (hard-iron offset and noise) or `calibrated`.
    #[arg(long, default_value = "ideal")]
    magnetometer: String,
    /// Detect with the renderer and the detection core on every camera frame (slow) instead
    /// of the visibility model.
    #[arg(long)]
    camera_in_the_loop: bool,
    /// With `--camera-in-the-loop`: also run the visibility model on every camera frame and
    /// report, by tag and turn rate, how often the camera read the cubes the model offers.
    #[arg(long, requires = "camera_in_the_loop")]
    compare_model: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// The report's comparison: 3 rovers, 30 minutes, 10 seeds, both searches, clustered and
    /// power-law layouts, means and standard deviations beside the report's.
    #[arg(long)]
    report: bool,
    #[command(flatten)]
    gpu: crate::GpuArgs,
}

/// A kebab-case name as one of an enum's values (their serde names), or an error naming the
/// flag and the choices.
fn named<T: serde::de::DeserializeOwned>(flag: &str, value: &str, choices: &str) -> Result<T> {
    serde_json::from_value(serde_json::Value::String(value.to_string()))
        .map_err(|_| anyhow!("{flag} `{value}`: use {choices}"))
}

/// The visibility model of the real camera: its trapezoid of visible ground.
pub fn visibility_model() -> Result<VisibilityModel> {
    let trapezoid = fov::analytic(&CameraModel::swarmie())
        .map_err(|e| anyhow!("the camera's visible ground: {e}"))?;
    Ok(VisibilityModel::of_camera(
        trapezoid,
        &CameraModel::swarmie(),
    ))
}

/// The camera in the loop: each frame rendered from the rover's pose with the cubes still in
/// the arena, detected, and each detection mapped to the ground and matched to the nearest cube.
struct RenderedCamera {
    renderer: Renderer,
    target: swarmcam_renderer::RenderTarget,
    detector: Detector,
    mapper: CameraMapper,
    camera: CameraModel,
    arena_m: f64,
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
    /// Renders the frame of a rover at `pose`, detects and maps it; with `exact`, also
    /// which cube and face each detection read, from the frame's labels.
    fn look(
        &mut self,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        cubes: &[DVec2],
        exact: bool,
    ) -> Look {
        // Only cubes near the rover can be seen: a small scene renders fast.
        let near: Vec<usize> = (0..cubes.len())
            .filter(|&i| cubes[i].distance(pose.position()) < 2.0)
            .collect();
        if near.is_empty() {
            return Look::default();
        }
        let file = SceneFile {
            arena: Some(ArenaFile {
                size_m: self.arena_m,
                wall_height_m: swarmcam_core::scene::WALL_HEIGHT_M,
            }),
            home: Some(HomeFile {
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
        };
        let Ok(scene) = file.validate("trial frame") else {
            return Look::default();
        };
        let look = (|| -> Result<Look> {
            let gpu_scene = self.renderer.upload_scene(&scene)?;
            let mut shot = Shot::still(&scene, &self.camera, *pose);
            shot.motion = Motion::new(speed_mps, turn_radps.to_degrees())?;
            let frame = self.renderer.render_shot(&gpu_scene, &self.target, &shot)?;
            let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
            let found = self.detector.detect(&gray);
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
                    if let (TagObject::Cube { index }, Some(_)) =
                        (l.object, detection_of(l, &found))
                    {
                        read.push((near[index], l.face == "+z"));
                    }
                }
            }
            let mut out = Vec::new();
            for d in found {
                if d.id != RESOURCE_TAG_ID {
                    continue;
                }
                let obs = Observation {
                    pixel: DVec2::from(d.center_px),
                    height_m: CUBE_TAG_CENTRE_HEIGHT_M,
                    corners_px: None,
                };
                let Ok(local) = self.mapper.robot_point(&obs) else {
                    continue;
                };
                let world = swarmcam_core::map::world_point(pose, &self.camera, local);
                if let Some(&i) = near.iter().min_by(|a, b| {
                    cubes[**a]
                        .distance(world)
                        .total_cmp(&cubes[**b].distance(world))
                }) {
                    if cubes[i].distance(world) < 0.1 && !out.iter().any(|(j, _)| *j == i) {
                        out.push((i, pose.to_local(cubes[i])));
                    }
                }
            }
            Ok(Look { seen: out, read })
        })();
        look.unwrap_or_default()
    }
}

impl Camera for RenderedCamera {
    fn see(
        &mut self,
        _robot: usize,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        cubes: &[DVec2],
        _rng: &mut ChaCha8Rng,
    ) -> Vec<(usize, DVec2)> {
        self.look(pose, speed_mps, turn_radps, cubes, false).seen
    }
}

/// Runs `swarmcam trial`.
pub fn run(args: &TrialArgs) -> Result<()> {
    let magnetometer: Magnetometer = named(
        "--magnetometer",
        &args.magnetometer,
        "ideal, raw or calibrated",
    )?;
    if args.report {
        return report(args, magnetometer);
    }
    let config = TrialConfig {
        robots: args.robots,
        minutes: args.minutes,
        search: named::<Search>("--search", &args.search, "random or weighted")?,
        distribution: named::<Distribution>(
            "--distribution",
            &args.distribution,
            "uniform, clustered or power-law",
        )?,
        seed: args.seed,
        arena_m: args.arena_m,
        magnetometer,
    };
    let result = if args.camera_in_the_loop {
        let camera = CameraModel::swarmie();
        let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
        let renderer = Renderer::new(&gpu, &assets::default_dir())?;
        let target = renderer.target(&camera)?;
        let mut cam = RenderedCamera {
            renderer,
            target,
            detector: Detector::new(&DetectorConfig::default())?,
            mapper: CameraMapper {
                camera: camera.clone(),
            },
            camera,
            arena_m: args.arena_m,
        };
        if args.compare_model {
            let mut check = ModelCheck::new(cam, visibility_model()?);
            let result = trial::run(&config, &mut check).map_err(|e| anyhow!(e))?;
            (result, Some(check.summary()))
        } else {
            (trial::run(&config, &mut cam).map_err(|e| anyhow!(e))?, None)
        }
    } else {
        let result = trial::run(&config, &mut visibility_model()?).map_err(|e| anyhow!(e))?;
        (result, None)
    };
    let (result, check) = result;
    if args.json {
        let out = Output {
            result,
            model_check: check,
        };
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        crate::say!(
            "{} rovers, {} min, {} search, {} layout, seed {}: {} of {} cubes retrieved, {} detected; position error {:.2} m, map error {:.2} m, heading error {:.1} deg RMS",
            config.robots,
            config.minutes,
            args.search,
            args.distribution,
            config.seed,
            result.tags_retrieved,
            result.cubes,
            result.tags_detected,
            result.mean_position_error_m,
            result.mean_map_error_m,
            result.heading_error_rms_deg
        );
        if let Some(c) = &check {
            crate::say!(
                "model check: {} camera frames, {} reads, {} of them of cubes the model did not offer",
                c.frames,
                c.camera_reads,
                c.reads_outside_model
            );
            crate::say!(
                "{:<5} {:>13} {:>11} {:>12} {:>9} {:>12}",
                "tag",
                "turn deg/s",
                "candidates",
                "camera read",
                "that tag",
                "model chance"
            );
            for b in &c.bins {
                crate::say!(
                    "{:<5} {:>6}-{:<6} {:>11} {:>12.2} {:>9.2} {:>12.2}",
                    b.tag,
                    b.turn_degps[0],
                    b.turn_degps[1],
                    b.candidates,
                    b.camera_fraction,
                    b.camera_fraction_offered_tag,
                    b.model_chance
                );
            }
        }
    }
    Ok(())
}

/// `--json`: the trial's result, and the model check where asked for.
#[derive(serde::Serialize)]
struct Output {
    #[serde(flatten)]
    result: TrialResult,
    #[serde(skip_serializing_if = "Option::is_none")]
    model_check: Option<CheckSummary>,
}

/// Bounds of the turn-rate bins of the model check, deg/s (the last is open).
const CHECK_TURN_BINS: [f64; 7] = [0.0, 10.0, 20.0, 40.0, 50.0, 70.0, 180.0];

/// `--compare-model`: the camera in the loop decides what rovers see; the visibility model is
/// asked about the same frames, and each of its candidates is tallied against what the camera
/// read, by the frame's labels (which cube, which face), not by where the rover mapped it.
struct ModelCheck {
    camera: RenderedCamera,
    model: VisibilityModel,
    frames: usize,
    camera_reads: usize,
    reads_outside_model: usize,
    /// [face][turn bin].
    tally: [[Tally; CHECK_TURN_BINS.len() - 1]; 2],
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
#[derive(serde::Serialize)]
struct CheckBin {
    /// `side` or `top`.
    tag: &'static str,
    turn_degps: [f64; 2],
    candidates: usize,
    /// Share of the candidates the camera read (any of the cube's tags).
    camera_fraction: f64,
    /// Share of the candidates whose offered tag (side or top) the camera read.
    camera_fraction_offered_tag: f64,
    /// The model's mean chance of reading them.
    model_chance: f64,
}

/// The model check's totals.
#[derive(serde::Serialize)]
struct CheckSummary {
    frames: usize,
    camera_reads: usize,
    reads_outside_model: usize,
    bins: Vec<CheckBin>,
}

impl ModelCheck {
    fn new(camera: RenderedCamera, model: VisibilityModel) -> Self {
        ModelCheck {
            camera,
            model,
            frames: 0,
            camera_reads: 0,
            reads_outside_model: 0,
            tally: Default::default(),
        }
    }

    fn summary(&self) -> CheckSummary {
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
    fn see(
        &mut self,
        _robot: usize,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        cubes: &[DVec2],
        _rng: &mut ChaCha8Rng,
    ) -> Vec<(usize, DVec2)> {
        let look = self.camera.look(pose, speed_mps, turn_radps, cubes, true);
        let offered = self.model.candidates(pose, cubes);
        let w = turn_radps.abs().to_degrees();
        let bin = CHECK_TURN_BINS[1..]
            .iter()
            .position(|&hi| w < hi)
            .unwrap_or(CHECK_TURN_BINS.len() - 2);
        for c in &offered {
            let top = c.face == Face::Top;
            let t = &mut self.tally[usize::from(top)][bin];
            t.candidates += 1;
            t.read += usize::from(look.read.iter().any(|(j, _)| *j == c.index));
            t.read_offered += usize::from(look.read.contains(&(c.index, top)));
            t.chance += self.model.read_chance(c, turn_radps);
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
        look.seen
    }
}

/// The report's comparison table.
fn report(args: &TrialArgs, magnetometer: Magnetometer) -> Result<()> {
    let mut model = visibility_model()?;
    // The report's numbers: retrieved (detected), 3 rovers, 30 minutes, simulated.
    let cases = [
        (
            "weighted",
            Search::Weighted,
            "clustered",
            Distribution::Clustered,
            60.7,
            Some(61.7),
        ),
        (
            "weighted",
            Search::Weighted,
            "power-law",
            Distribution::PowerLaw,
            62.6,
            Some(63.3),
        ),
        (
            "random",
            Search::Random,
            "clustered",
            Distribution::Clustered,
            7.2,
            None,
        ),
        (
            "random",
            Search::Random,
            "power-law",
            Distribution::PowerLaw,
            10.0,
            None,
        ),
    ];
    let mut rows = Vec::new();
    for (sname, search, dname, distribution, report_retrieved, report_detected) in cases {
        let mut retrieved = Vec::new();
        let mut detected = Vec::new();
        for seed in 0..10u64 {
            let r = trial::run(
                &TrialConfig {
                    robots: 3,
                    minutes: 30.0,
                    search,
                    distribution,
                    seed: args.seed.wrapping_add(seed),
                    arena_m: 15.0,
                    magnetometer,
                },
                &mut model,
            )
            .map_err(|e| anyhow!(e))?;
            retrieved.push(r.tags_retrieved as f64);
            detected.push(r.tags_detected as f64);
        }
        let stats = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let s =
                (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt();
            (m, s)
        };
        rows.push((
            sname,
            dname,
            stats(&retrieved),
            stats(&detected),
            report_retrieved,
            report_detected,
        ));
    }
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|(s, d, r, det, rr, rd)| {
                serde_json::json!({"search": s, "distribution": d,
                    "tags_retrieved_mean": r.0, "tags_retrieved_sd": r.1,
                    "tags_detected_mean": det.0, "tags_detected_sd": det.1,
                    "report_tags_retrieved": rr, "report_tags_detected": rd})
            })
            .collect();
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    crate::say!("3 rovers, 30 simulated minutes, 10 seeds each (visibility model):");
    crate::say!(
        "{:<9} {:<10} {:>16} {:>16} {:>18}",
        "search",
        "layout",
        "retrieved",
        "detected",
        "report retrieved"
    );
    for (s, d, r, det, rr, rd) in rows {
        crate::say!(
            "{:<9} {:<10} {:>9.1} +- {:<4.1} {:>9.1} +- {:<4.1} {:>10.1}{}",
            s,
            d,
            r.0,
            r.1,
            det.0,
            det.1,
            rr,
            rd.map(|x| format!(" ({x:.1})")).unwrap_or_default()
        );
    }
    Ok(())
}
