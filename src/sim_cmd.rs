//! `swarmcam sim`: the Swarmathon simulator ([`swarmcam_ros::sim`]) from the command line.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use swarmcam_app::load_scene;
use swarmcam_core::layout::{layout, Distribution};
use swarmcam_core::scene::{Cube, HomeTags, RESOURCE_TAG_ID};
use swarmcam_core::CameraModel;
use swarmcam_ros::sim::{self, Pace, SimConfig, Targets};
use swarmcam_sim_bridge::world::odometry::OdometryModel;

use crate::args::{check_extension, GpuArgs, LightArgs, SensorArgs};

/// Whether the rovers are told to go.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Publish /NAME/mode = 2, latched, as the simulator's GUI does for "autonomous".
    Auto,
    /// Publish no mode: a client (or `rostopic pub`) sets it.
    Manual,
}

/// Arguments of `swarmcam sim`.
#[derive(Args)]
#[command(
    after_help = "Clients drive each rover by /NAME/driveControl (swarmie_msgs/Skid), \
    /NAME/fingerAngle/cmd and /NAME/wristAngle/cmd (std_msgs/Float32) and read its odometry, \
    sonars, IMU, camera and targets; see docs/sim.md for every topic. The master is \
    ROS_MASTER_URI (default http://127.0.0.1:11311). ROS remappings may follow the options."
)]
pub struct SimArgs {
    /// Rover names, comma-separated (they start where `trial` starts its rovers, facing home).
    #[arg(
        long,
        value_name = "NAME,NAME,...",
        value_delimiter = ',',
        required = true
    )]
    rovers: Vec<String>,
    /// TOML scene file: its arena, home, light and cubes (default: the built-in arena with
    /// cubes laid out by --distribution).
    #[arg(long, value_name = "FILE", conflicts_with = "distribution")]
    scene: Option<PathBuf>,
    /// Cubes as the trial lays them out: `uniform`, `clustered` or `power-law` (256 cubes;
    /// --seed also seeds the layout, the sonars' noise and the odometry's drift).
    #[arg(long, value_enum)]
    distribution: Option<Distribution>,
    /// The home plate's tags: `collection-disk` (the official simulator's 192, which the base
    /// code's drop-off was tuned on; the default on the built-in arena) or `ring` (28; a
    /// --scene file's own `[home] tags` otherwise).
    #[arg(long, value_enum)]
    home_tags: Option<HomeTags>,
    /// Camera preset or ROS camera_info YAML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Camera frames a second per rover (Gazebo's model: 6).
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 6.0,
        allow_hyphen_values = true
    )]
    camera_rate_hz: f64,
    /// `camera`: targets detected on rendered frames; `model`: the trial's visibility model,
    /// no frames (fast).
    #[arg(long, value_enum, default_value = "camera")]
    targets: Targets,
    /// Simulated minutes; then the run stops and writes its summary.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 30.0,
        allow_hyphen_values = true
    )]
    minutes: f64,
    /// Simulated seconds a wall second, or `max` (as fast as the world, cameras and clients go).
    #[arg(long, value_name = "X|max", default_value = "1")]
    real_time_factor: String,
    /// Write the run's summary here (JSON).
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Record every published message into this MCAP file (ros1 profile).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// `auto` publishes /NAME/mode = 2 (latched); `manual` leaves the mode to the clients.
    #[arg(long, value_enum, default_value = "auto")]
    mode: Mode,
    /// `drift` (wheel slip, IMU and GPS drift: docs/sim.md) or `ideal` (the truth).
    #[arg(long, value_enum, default_value = "drift")]
    odometry: OdometryModel,
    /// Stamp messages with the wall clock and leave /use_sim_time false (no /clock).
    #[arg(long)]
    wall_time: bool,
    #[command(flatten)]
    light: LightArgs,
    #[command(flatten)]
    sensor: SensorArgs,
    #[command(flatten)]
    gpu: GpuArgs,
    /// ROS remappings and special keys (`from:=to`, `__name:=`, `__master:=`).
    #[arg(value_name = "REMAP", trailing_var_arg = true)]
    remaps: Vec<String>,
}

/// `--real-time-factor`'s value.
fn pace(value: &str) -> Result<Pace> {
    if value.eq_ignore_ascii_case("max") {
        return Ok(Pace::Max);
    }
    match value.parse::<f64>() {
        Ok(x) => Ok(Pace::Factor(x)),
        Err(_) => bail!("--real-time-factor `{value}`: use a number (1 is real time) or max"),
    }
}

/// Runs `swarmcam sim` until its minutes are simulated or Ctrl-C.
pub fn run(args: &SimArgs) -> Result<()> {
    crate::ros_cmd::check_remaps(&args.remaps, "sim")?;
    if let Some(p) = &args.summary {
        check_extension(p, "json", "--summary")?;
    }
    if let Some(p) = &args.record {
        check_extension(p, "mcap", "--record")?;
    }
    let mut scene = load_scene(args.scene.as_deref())?;
    if args.scene.is_none() {
        let arena_m = scene.arena.as_ref().map_or(15.0, |a| a.size_m);
        let mut rng = ChaCha8Rng::seed_from_u64(args.sensor.seed);
        let distribution = args.distribution.unwrap_or(Distribution::Clustered);
        scene.cubes = layout(&mut rng, arena_m, distribution, 256)?
            .into_iter()
            .map(|p| Cube {
                position_m: p,
                yaw_rad: 0.0,
                tag_id: RESOURCE_TAG_ID,
            })
            .collect();
    }
    if let Some(tags) = args
        .home_tags
        .or(args.scene.is_none().then_some(HomeTags::CollectionDisk))
    {
        scene.home_tags = tags;
    }
    args.light.apply(&mut scene)?;
    let cfg = SimConfig {
        rovers: args.rovers.iter().map(|r| r.trim().to_string()).collect(),
        scene,
        camera: CameraModel::from_name_or_file(&args.camera)?,
        camera_rate_hz: args.camera_rate_hz,
        targets: args.targets,
        minutes: args.minutes,
        pace: pace(&args.real_time_factor)?,
        auto_mode: args.mode == Mode::Auto,
        odometry: args.odometry,
        wall_time: args.wall_time,
        record: args.record.clone(),
        spec: args.sensor.spec(0.0, 0.0),
        seed: args.sensor.seed,
        adapter: args.gpu.adapter.clone(),
    };
    cfg.check()?;
    crate::ros_cmd::set_ros_env();
    let stop = crate::ros_cmd::stop_on_ctrl_c()?;
    let summary = sim::run(&cfg, &stop)?;
    if let Some(p) = &args.summary {
        let json = serde_json::to_vec_pretty(&summary)?;
        swarmcam_app::files::write_all_or_nothing(&[(p.clone(), json)])?;
    }
    crate::say!("{}", summary.line());
    Ok(())
}
