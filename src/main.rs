//! `swarmcam`: the command line.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use swarmcam_app::{files, frame, load_scene, overlay};
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, Gpu, Renderer};

mod args;
mod bench;
mod bridge_cmd;
mod dataset_cmd;
mod detector_bench_cmd;
mod fit_smear_cmd;
mod overlay_cmd;
mod replay_cmd;
mod ros_cmd;
mod score_cmd;
mod sim_cmd;
mod sweep_cmd;
mod trial_cmd;
mod validate_cmd;
mod vision_cmd;

use args::{check_extension, parse_pose, GpuArgs, LightArgs, ShutterArgs};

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
    Detect(vision_cmd::DetectArgs),
    /// Draw a frame's labels on its image: each tag's quad (read or not by the detection
    /// core), first corner, hidden corners, id and visible fraction; other rovers' boxes and
    /// masks; a legend.
    Overlay(overlay_cmd::OverlayArgs),
    /// The quick start's contact sheet: one pile of cubes indoors, overcast, at midday sun,
    /// through a polariser, turning and driving, and the three start views in sun and indoors,
    /// each with its labels drawn and how many tags the detection core read.
    ContactSheet(overlay_cmd::ContactSheetArgs),
    /// Map a pixel to the ground in the robot frame and the world.
    Map(vision_cmd::MapArgs),
    /// The visible ground trapezoid, measured from a render, beside the report's values.
    Fov(vision_cmd::FovArgs),
    /// The report's camera equations against rendered ground truth, and the mapping models
    /// end to end.
    ValidateProjection(validate_cmd::ValidateArgs),
    /// How detection degrades as one condition changes, over many rendered frames.
    Sweep(sweep_cmd::SweepArgs),
    /// Score any tag detector's output (JSON lines) against a dataset's or a sweep's labels:
    /// recall, false detections, wrong ids, corner and pose error, binned by blur, distance,
    /// size, visibility, light and exposure; requirements gate CI.
    Score(score_cmd::ScoreArgs),
    /// A detector's report card on a fixed, versioned, seeded suite (turning, driving,
    /// distance, the sun, exposure, the rolling shutter, the polariser, the colour filter),
    /// rendered once and reused, beside the detection core's.
    DetectorBench(detector_bench_cmd::DetectorBenchArgs),
    /// Fit the trial's visibility model's smear curve to the side tags a camera read in sweeps
    /// (`sweep --by-smear --smear-tags`), beside the curve the model uses.
    FitSmear(fit_smear_cmd::FitSmearArgs),
    /// Synthetic detection datasets: images, labels, COCO and a manifest, the same bytes every
    /// time; `dataset merge` combines shards.
    Dataset(dataset_cmd::DatasetArgs),
    /// Serve camera frames, detections and tag maps to a robot simulation: JSON lines over TCP
    /// or standard input and output.
    Bridge(bridge_cmd::BridgeArgs),
    /// Render a recorded trajectory (CSV or JSON lines) as the rover's camera saw it.
    Replay(replay_cmd::ReplayArgs),
    /// A swarm trial: rovers search, pick up cubes and bring them home.
    Trial(trial_cmd::TrialArgs),
    /// A ROS 1 node: each rover's camera rendered from its odometry, published as Gazebo's
    /// camera plugin does, with its tags.
    Ros(ros_cmd::RosArgs),
    /// The Swarmathon simulator without Gazebo: a ROS 1 node that owns the world (drive,
    /// sonars, grippers, cubes, time) and the rovers' cameras; the base code drives it.
    Sim(sim_cmd::SimArgs),
    /// Measure frame rates (a benchmark, not a test).
    Bench(bench::BenchArgs),
}

#[derive(Args)]
struct RenderArgs {
    /// Rover base link pose: x and y in metres, heading in degrees counter-clockwise from +x.
    #[arg(long, value_name = "X,Y,HEADING_DEG", allow_hyphen_values = true)]
    pose: String,
    /// TOML scene file (default: the built-in arena; see `swarmcam scene --print-default`).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Camera preset (`swarmie`, the colour webcam; `swarmie-rgb`, the same without its colour
    /// filter array; `gazebo`) or ROS camera_info YAML file.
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
    /// Also write the frame with its labels drawn on it (as `swarmcam overlay` draws them).
    #[arg(long, value_name = "FILE.png")]
    overlay: Option<PathBuf>,
    #[command(flatten)]
    overlay_style: overlay_cmd::StyleArgs,
    #[command(flatten)]
    light: LightArgs,
    #[command(flatten)]
    shutter: ShutterArgs,
    #[command(flatten)]
    gpu: GpuArgs,
}

fn render(args: &RenderArgs) -> Result<()> {
    let pose = parse_pose(&args.pose)?;
    let mut scene = load_scene(args.scene.as_deref())?;
    args.light.apply(&mut scene)?;
    let camera = CameraModel::from_name_or_file(&args.camera)?;
    check_extension(&args.out, "png", "--out")?;
    if let Some(l) = &args.labels {
        check_extension(l, "json", "--labels")?;
    }
    if let Some(e) = &args.exr {
        check_extension(e, "exr", "--exr")?;
    }
    if let Some(o) = &args.overlay {
        check_extension(o, "png", "--overlay")?;
    }
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let gpu_scene = renderer.upload_scene(&scene)?;
    let target = renderer.target(&camera)?;
    let mut shot = args.shutter.shot(&scene, &camera, pose)?;
    shot.hdr = args.exr.is_some();
    let frame = renderer.render_shot(&gpu_scene, &target, &shot)?;
    let png = files::encode_png(&frame.to_image())?;
    let mut out = vec![(args.out.clone(), png)];
    if let (Some(path), Some(exr)) = (&args.exr, frame::exr(&camera.pixel_rays(), &frame)?) {
        out.push((path.clone(), exr));
    }
    if args.labels.is_some() || args.overlay.is_some() {
        let labels = frame::labels(renderer.adapter_name(), &scene, &camera, &shot, &frame)?;
        if let Some(path) = &args.labels {
            out.push((path.clone(), frame::labels_json(&labels)?));
        }
        if let Some(path) = &args.overlay {
            let style = args.overlay_style.style();
            let img = overlay::overlay(frame.width, frame.height, &frame.rgb, &labels, style)?;
            out.push((path.clone(), files::encode_png(&img)?));
        }
    }
    Ok(files::write_all_or_nothing(&out)?)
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
        Command::Detect(args) => vision_cmd::detect(&args),
        Command::Overlay(args) => overlay_cmd::run(&args),
        Command::ContactSheet(args) => overlay_cmd::contact_sheet(&args),
        Command::Map(args) => vision_cmd::map_pixel(&args),
        Command::Fov(args) => vision_cmd::fov(&args),
        Command::ValidateProjection(args) => validate_cmd::run(&args),
        Command::Sweep(args) => sweep_cmd::run(&args),
        Command::Score(args) => score_cmd::run(&args),
        Command::DetectorBench(args) => detector_bench_cmd::run(&args),
        Command::FitSmear(args) => fit_smear_cmd::run(&args),
        Command::Dataset(args) => dataset_cmd::run(&args),
        Command::Bridge(args) => bridge_cmd::run(&args),
        Command::Trial(args) => trial_cmd::run(&args),
        Command::Replay(args) => replay_cmd::run(&args),
        Command::Ros(args) => ros_cmd::run(&args),
        Command::Sim(args) => sim_cmd::run(&args),
        Command::Bench(args) => bench::run(&args),
    }
}

fn main() -> ExitCode {
    // Before any thread starts: Vulkan's loader complains once per instance without it.
    swarmcam_renderer::device::ensure_runtime_dir();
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
