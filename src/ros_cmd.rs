//! `swarmcam ros`: the ROS 1 node ([`swarmcam_ros::node`]) from the command line.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;

use swarmcam_app::load_scene;
use swarmcam_core::CameraModel;
use swarmcam_ros::convert::TwistFrame;
use swarmcam_ros::node::{self, NodeConfig};

use crate::args::{GpuArgs, LightArgs, SensorArgs};

/// Arguments of `swarmcam ros`.
#[derive(Args)]
#[command(
    after_help = "Frame SEQ (1, 2, ...) of the I-th rover (from 0) of R uses the noise seed \
    SEED + SEQ*R + I, so `swarmcam render` at that pose, --speed, --turn and --seed writes the \
    same image. The master is ROS_MASTER_URI (default http://127.0.0.1:11311); set ROS_IP or \
    ROS_HOSTNAME as for any ROS node. ROS remappings (`/achilles/camera/image:=/cam`, \
    `__name:=cam`) may follow the options. See docs/ros.md."
)]
pub struct RosArgs {
    /// Rover names, comma-separated: each gets /NAME/camera/image, /NAME/camera/info and
    /// /NAME/targets.
    #[arg(
        long,
        value_name = "NAME,NAME,...",
        value_delimiter = ',',
        required = true
    )]
    rovers: Vec<String>,
    /// TOML scene file (default: the built-in arena), in the arena frame of the odometry.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Camera preset (`swarmie`, the colour webcam; `swarmie-rgb`, the same without its colour
    /// filter array; `gazebo`) or ROS camera_info YAML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Frames a second per rover.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 15.0,
        allow_hyphen_values = true
    )]
    rate_hz: f64,
    /// The odometry each camera follows (nav_msgs/Odometry; pose in the arena frame, twist in
    /// the body frame); {rover} is the rover's name. `/{rover}/odom/filtered` renders from the
    /// rover's estimate instead of the truth.
    #[arg(long, value_name = "TEMPLATE", default_value = node::DEFAULT_POSE_TOPIC)]
    pose_topic: String,
    /// The frame of the odometry's twist: `body` (nav_msgs's convention, robot_localization)
    /// or `world` (Gazebo's p3d plugin).
    #[arg(long, value_name = "FRAME", value_enum, default_value = "body")]
    twist_frame: TwistFrame,
    /// Also publish NAME/base_link -> NAME/camera_link on /tf.
    #[arg(long)]
    publish_tf: bool,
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

/// Runs `swarmcam ros` until Ctrl-C (or SIGTERM).
pub fn run(args: &RosArgs) -> Result<()> {
    check_remaps(&args.remaps, "ros")?;
    let mut scene = load_scene(args.scene.as_deref())?;
    args.light.apply(&mut scene)?;
    let camera = CameraModel::from_name_or_file(&args.camera)?;
    let cfg = NodeConfig {
        rovers: args.rovers.iter().map(|r| r.trim().to_string()).collect(),
        scene,
        camera,
        rate_hz: args.rate_hz,
        pose_topic: args.pose_topic.clone(),
        twist_frame: args.twist_frame,
        publish_tf: args.publish_tf,
        spec: args.sensor.spec(0.0, 0.0),
        adapter: args.gpu.adapter.clone(),
    };
    set_ros_env();
    let stop = stop_on_ctrl_c()?;
    let served = node::run(&cfg, &stop)?;
    let per_rover: Vec<String> = cfg
        .rovers
        .iter()
        .zip(&served.frames)
        .map(|(r, n)| format!("{r} {n}"))
        .collect();
    crate::say!(
        "ros: stopped after {:.1} s; frames {}; {:.1} frames/s a rover; {} registration(s) with a master",
        served.seconds,
        per_rover.join(", "),
        served.frames.iter().sum::<u64>() as f64 / served.seconds.max(1e-9) / cfg.rovers.len() as f64,
        served.sessions
    );
    Ok(())
}

/// Before any thread starts, the environment the client library reads: the master (its own
/// default would be localhost), and, with a master on this machine's loopback and neither
/// ROS_IP nor ROS_HOSTNAME set, the loopback address for this node too (ROS would advertise
/// the host name, which a container often cannot resolve).
pub fn set_ros_env() {
    if std::env::var_os("ROS_MASTER_URI").is_none() {
        std::env::set_var("ROS_MASTER_URI", node::DEFAULT_MASTER_URI);
    }
    let uri = node::master_uri();
    let loopback = ["http://127.0.0.1:", "http://localhost:"]
        .iter()
        .any(|p| uri.starts_with(p));
    if loopback
        && std::env::var_os("ROS_IP").is_none()
        && std::env::var_os("ROS_HOSTNAME").is_none()
    {
        std::env::set_var("ROS_IP", "127.0.0.1");
    }
}

/// Refuses a trailing argument of `swarmcam COMMAND` that is not a ROS remapping.
pub fn check_remaps(remaps: &[String], command: &str) -> Result<()> {
    if let Some(bad) = remaps.iter().find(|r| !r.contains(":=")) {
        bail!(
            "`{bad}`: not an option or a ROS remapping (from:=to); see `swarmcam {command} --help`"
        );
    }
    Ok(())
}

/// A flag Ctrl-C (or SIGTERM) sets.
pub fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("cannot catch Ctrl-C")?;
    Ok(stop)
}
