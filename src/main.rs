//! `swarmcam`: the command line.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand};

use swarmcam_core::motion::Motion;
use swarmcam_core::scene::Lighting;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, Renderer, Shot};

mod bench;
mod bridge_cmd;
mod dataset;
mod frame_files;
mod output;
mod replay_cmd;
mod sweep;
mod trial_cmd;
mod validate_cmd;
mod vision;

/// Headless renderer and camera-sensor simulator for the NASA Swarmathon Swarmie rover.
#[derive(Parser)]
#[command(name = "swarmcam", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render what the rover's camera sees from one pose, with ground-truth labels.
    Render(RenderArgs),
    /// Print the built-in default scene as a TOML scene file.
    Scene {
        /// Print the default scene.
        #[arg(long, required = true)]
        print_default: bool,
    },
    /// Print a camera as a ROS camera_info YAML file.
    Camera {
        /// Preset name (`swarmie`, `gazebo`) or camera_info file.
        #[arg(long, value_name = "NAME|FILE")]
        print: String,
    },
    /// Detect every tag36h11 tag in an image.
    Detect(vision::DetectArgs),
    /// Map a pixel to the ground in the robot frame and the world.
    Map(vision::MapArgs),
    /// The visible ground trapezoid, measured from a render, beside the report's values.
    Fov(vision::FovArgs),
    /// The report's camera equations against rendered ground truth, and the mapping models
    /// end to end.
    ValidateProjection(validate_cmd::ValidateArgs),
    /// How detection degrades as one condition changes, over many rendered frames.
    Sweep(sweep::SweepArgs),
    /// Synthetic detection datasets: images, labels, COCO and a manifest, the same bytes every
    /// time; `dataset merge` combines shards.
    Dataset(dataset::DatasetArgs),
    /// Serve camera frames, detections and tag maps to a robot simulation: JSON lines over TCP
    /// or standard input and output.
    Bridge(bridge_cmd::BridgeArgs),
    /// Render a recorded trajectory (CSV or JSON lines) as the rover's camera saw it.
    Replay(replay_cmd::ReplayArgs),
    /// A swarm trial: rovers search, pick up cubes and bring them home.
    Trial(trial_cmd::TrialArgs),
    /// Measure frame rates (a benchmark, not a test).
    Bench(bench::BenchArgs),
}

/// `--adapter`, shared by every command that opens a GPU.
#[derive(Args)]
pub struct GpuArgs {
    /// Use the Vulkan adapter whose name contains this (also SWARMCAM_ADAPTER).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

#[derive(Args)]
struct RenderArgs {
    /// Rover base link pose: x and y in metres, heading in degrees counter-clockwise from +x.
    #[arg(long, value_name = "X,Y,HEADING_DEG", allow_hyphen_values = true)]
    pose: String,
    /// TOML scene file (default: the built-in arena; see `swarmcam scene --print-default`).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Camera preset (`swarmie`, `gazebo`) or ROS camera_info YAML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Output PNG.
    #[arg(long, value_name = "FILE.png")]
    out: PathBuf,
    /// Also write the frame's labels as JSON.
    #[arg(long, value_name = "FILE.json")]
    labels: Option<PathBuf>,
    /// Also write linear radiance (R, G, B), depth (Z) and instance ids (id) as OpenEXR.
    #[arg(long, value_name = "FILE.exr")]
    exr: Option<PathBuf>,
    #[command(flatten)]
    light: LightArgs,
    #[command(flatten)]
    shutter: ShutterArgs,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// The scene's light, from the command line.
#[derive(Args)]
pub struct LightArgs {
    /// A lighting preset replacing the scene's: `indoor` (300 lux), `overcast` (10,000 lux of
    /// sky), `midday-sun` (100,000 lux of sun at 71 deg plus 15,000 lux of sky).
    #[arg(long, value_name = "PRESET")]
    lighting: Option<String>,
    /// Sun elevation, degrees (below 0: night).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    sun_elevation: Option<f64>,
    /// Sun azimuth, degrees compass-style from +x towards +y.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    sun_azimuth: Option<f64>,
    /// Sun illuminance on a surface facing it, lux.
    #[arg(long, value_name = "LUX", allow_hyphen_values = true)]
    sun_lux: Option<f64>,
}

impl LightArgs {
    /// Applies the preset, then the explicit sun values, to `scene`.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(name) = &self.lighting {
            scene.set_lighting(Lighting::from_name(name)?);
        }
        scene.set_sun(self.sun_elevation, self.sun_azimuth, self.sun_lux)?;
        Ok(())
    }
}

/// The rover's motion, the exposure and the noise seed.
#[derive(Args)]
pub struct ShutterArgs {
    /// Forward speed during the exposure, m/s (motion blur).
    #[arg(
        long,
        value_name = "MPS",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    speed: f64,
    /// Turn rate during the exposure, degrees a second counter-clockwise (motion blur).
    #[arg(
        long,
        value_name = "DEG_PER_S",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    turn: f64,
    /// Exposure time in milliseconds (default: the sensor's auto-exposure for the scene).
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    exposure_ms: Option<f64>,
    /// The sensor's shortest exposure, milliseconds, where the auto-exposure stops (default:
    /// the sensor's own, 0.065 ms for the webcam, one row); a longer one over-exposes the sun.
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    min_exposure_ms: Option<f64>,
    /// Seed of the sensor noise: the same seed gives the same image.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Compress the image as the webcam's MJPEG stream does, at this JPEG quality (1 to 100).
    #[arg(long, value_name = "Q")]
    jpeg_quality: Option<u8>,
    /// A linear polariser in front of the lens (sunglasses): passes 45 % of unpolarised light
    /// and little of the s-polarised glare.
    #[arg(long)]
    polarizer: bool,
    /// Rolling shutter: milliseconds from reading the top row to reading the bottom row (0, the
    /// default, is a global shutter; a VGA webcam at 30 frames/s reads out over about 31 ms).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    rolling_shutter_ms: f64,
}

impl ShutterArgs {
    /// The shot these arguments describe.
    pub fn shot(&self, scene: &Scene, camera: &CameraModel, pose: Pose2) -> Result<Shot> {
        if !(self.rolling_shutter_ms.is_finite()
            && (0.0..=1000.0).contains(&self.rolling_shutter_ms))
        {
            bail!(
                "--rolling-shutter-ms {}: use 0 (global shutter) to 1000 ms",
                self.rolling_shutter_ms
            );
        }
        if let Some(q) = self.jpeg_quality {
            if !(1..=100).contains(&q) {
                bail!("--jpeg-quality {q}: use 1 to 100");
            }
        }
        build_shot(
            scene,
            camera,
            pose,
            &ShotSpec {
                polarizer: self.polarizer,
                speed_mps: self.speed,
                turn_degps: self.turn,
                exposure_ms: self.exposure_ms,
                min_exposure_ms: self.min_exposure_ms,
                seed: self.seed,
                rolling_shutter_ms: self.rolling_shutter_ms,
                jpeg_quality: self.jpeg_quality,
                ..ShotSpec::default()
            },
        )
    }
}

/// How a shot differs from a still at the camera's auto-exposure.
#[derive(Clone, Debug)]
pub struct ShotSpec {
    /// The sensor's random noise on.
    pub noise: bool,
    /// Through a linear polariser.
    pub polarizer: bool,
    /// Forward speed during the exposure.
    pub speed_mps: f64,
    /// Turn rate during the exposure, deg/s.
    pub turn_degps: f64,
    /// A fixed exposure; `None` for the auto-exposure.
    pub exposure_ms: Option<f64>,
    /// The sensor's shortest exposure; `None` for its own.
    pub min_exposure_ms: Option<f64>,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Rolling-shutter read-out time (0: global shutter).
    pub rolling_shutter_ms: f64,
    /// JPEG quality, if compressed.
    pub jpeg_quality: Option<u8>,
    /// Also read back the HDR radiance and instance ids.
    pub hdr: bool,
}

impl Default for ShotSpec {
    fn default() -> Self {
        ShotSpec {
            noise: true,
            polarizer: false,
            speed_mps: 0.0,
            turn_degps: 0.0,
            exposure_ms: None,
            min_exposure_ms: None,
            seed: 0,
            rolling_shutter_ms: 0.0,
            jpeg_quality: None,
            hdr: false,
        }
    }
}

/// The shot of `spec` from `pose`, built in one order for every command: the polariser (whose
/// darker view the auto-exposure meters), then the sensor's shortest exposure, before a fixed
/// exposure (whose gain follows it, and which must lie within the sensor's range).
pub fn build_shot(
    scene: &Scene,
    camera: &CameraModel,
    pose: Pose2,
    spec: &ShotSpec,
) -> Result<Shot> {
    let mut shot = Shot::still(scene, camera, pose);
    if !spec.noise {
        shot.sensor = shot.sensor.noise_free();
    }
    if spec.polarizer {
        shot = shot.with_polarizer(scene);
    }
    shot.motion = Motion::new(spec.speed_mps, spec.turn_degps)?;
    if let Some(ms) = spec.min_exposure_ms {
        shot.set_min_exposure(scene, ms / 1e3)?;
    }
    if let Some(ms) = spec.exposure_ms {
        shot.set_manual_exposure(scene, ms / 1e3)?;
    }
    shot.seed = spec.seed;
    shot.rolling_shutter_s = spec.rolling_shutter_ms / 1e3;
    shot.jpeg_quality = spec.jpeg_quality;
    shot.hdr = spec.hdr;
    Ok(shot)
}

/// Parses `X,Y,HEADING_DEG`.
pub fn parse_pose(s: &str) -> Result<Pose2> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--pose `{s}`: expected three numbers X,Y,HEADING_DEG, for example --pose 1.3,0,180");
    }
    let mut v = [0.0; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow!("--pose `{s}`: `{p}` is not a finite number"))?;
    }
    if v[0].abs() > MAX_POSITION_M || v[1].abs() > MAX_POSITION_M {
        bail!("--pose `{s}`: keep x and y within {MAX_POSITION_M} m of the origin");
    }
    Ok(Pose2::new_deg(v[0], v[1], v[2]))
}

/// Poses farther out than this lose millimetres to single-precision GPU arithmetic.
const MAX_POSITION_M: f64 = 10_000.0;

/// Loads `--scene` or the default arena.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    match path {
        Some(p) => Ok(Scene::from_file(p)?),
        None => Ok(Scene::default_arena()),
    }
}

fn render(args: &RenderArgs) -> Result<()> {
    let pose = parse_pose(&args.pose)?;
    let mut scene = load_scene(args.scene.as_deref())?;
    args.light.apply(&mut scene)?;
    let camera = CameraModel::from_name_or_file(&args.camera)?;
    output::check_extension(&args.out, "png", "--out")?;
    if let Some(l) = &args.labels {
        output::check_extension(l, "json", "--labels")?;
    }
    if let Some(e) = &args.exr {
        output::check_extension(e, "exr", "--exr")?;
    }
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let gpu_scene = renderer.upload_scene(&scene)?;
    let target = renderer.target(&camera)?;
    let mut shot = args.shutter.shot(&scene, &camera, pose)?;
    shot.hdr = args.exr.is_some();
    let frame = renderer.render_shot(&gpu_scene, &target, &shot)?;
    let png = output::encode_png(&frame.to_image())?;
    let mut files = vec![(args.out.clone(), png)];
    if let (Some(path), Some(exr)) = (&args.exr, frame_files::exr(&camera, &frame)?) {
        files.push((path.clone(), exr));
    }
    if let Some(path) = &args.labels {
        let labels = frame_files::labels(renderer.adapter_name(), &scene, &camera, &shot, &frame);
        let mut json = serde_json::to_vec_pretty(&labels)?;
        json.push(b'\n');
        files.push((path.clone(), json));
    }
    output::write_all_or_nothing(&files)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render(&args),
        Command::Scene { .. } => {
            let text = swarmcam_core::scene::default_scene_file().to_toml();
            std::io::stdout()
                .write_all(text.as_bytes())
                .context("writing to standard output")
        }
        Command::Camera { print } => {
            let cam = CameraModel::from_name_or_file(&print)?;
            std::io::stdout()
                .write_all(cam.to_camera_info_yaml().as_bytes())
                .context("writing to standard output")
        }
        Command::Detect(args) => vision::detect(&args),
        Command::Map(args) => vision::map_pixel(&args),
        Command::Fov(args) => vision::fov_cmd(&args),
        Command::ValidateProjection(args) => validate_cmd::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Dataset(args) => dataset::run(&args),
        Command::Bridge(args) => bridge_cmd::run(&args),
        Command::Trial(args) => trial_cmd::run(&args),
        Command::Replay(args) => replay_cmd::run(&args),
        Command::Bench(args) => bench::run(&args),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            // One line: clap's first, without its "error: " prefix, and the way to more help.
            // (A message that lists values on the lines below its first takes them along.)
            let text = e.render().to_string();
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.starts_with("Usage:"))
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with("tip:"))
                .collect();
            let first = message.join(" ");
            let first = first.trim_start_matches("error: ");
            eprintln!("swarmcam: error: {first} (see `swarmcam --help`)");
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let message = swarmcam_core::error::compact_numbers(&format!("{e:#}"));
            eprintln!("swarmcam: error: {message}");
            ExitCode::FAILURE
        }
    }
}
