//! `swarmcam replay`: renders a recorded trajectory (`swarmcam-sim-bridge::trajectory`) as the
//! rover's camera saw it: a frame every 1/fps seconds, with the motion blur of the recorded
//! speed and turn rate, and its labels: PNG and JSON files, an MCAP recording with ROS 1
//! schemas ([`swarmcam_ros::record`]), or both.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use swarmcam_app::{files, frame, load_scene};
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, Gpu, Renderer, Shot, ShotSpec};
use swarmcam_ros::convert;
use swarmcam_ros::record::Recording;
use swarmcam_sim_bridge::trajectory::Trajectory;

use crate::args::{check_extension, check_rover_name, GpuArgs, LightArgs};

/// Arguments of `swarmcam replay`.
#[derive(Args)]
pub struct ReplayArgs {
    /// The trajectory: CSV `t,x,y,heading[,speed,turn]` or JSON lines of the same keys.
    #[arg(long, value_name = "FILE")]
    trajectory: PathBuf,
    /// Folder for `frame_NNNNNN.png` and `frame_NNNNNN.json` (created; must be empty).
    #[arg(long, value_name = "DIR", required_unless_present = "mcap")]
    out: Option<PathBuf>,
    /// Also (or only) record the frames as MCAP: `/<rover>/camera/image`, `/<rover>/camera/info`
    /// (ROS 1 messages) and `/<rover>/camera/labels` (JSON), stamped with the trajectory's time.
    #[arg(long, value_name = "OUT.mcap")]
    mcap: Option<PathBuf>,
    /// The rover's name in the MCAP topics and frame ids.
    #[arg(long, value_name = "NAME", default_value = "swarmie")]
    rover: String,
    /// Frames a second of trajectory time.
    #[arg(long, default_value_t = 5.0)]
    fps: f64,
    /// TOML scene file (default: the built-in arena).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Camera preset or ROS camera_info file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    #[command(flatten)]
    light: LightArgs,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// Runs `swarmcam replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        bail!("--fps {}: use more than 0 and at most 1000", args.fps);
    }
    let trajectory = Trajectory::from_file(&args.trajectory)?;
    let mut scene = load_scene(args.scene.as_deref())?;
    args.light.apply(&mut scene)?;
    let camera = CameraModel::from_name_or_file(&args.camera)?;
    let (t0, t1) = (
        trajectory.samples[0].t_s,
        trajectory.samples[trajectory.samples.len() - 1].t_s,
    );
    let count = ((t1 - t0) * args.fps).floor() as u64 + 1;
    if count > 1_000_000 {
        bail!("--fps {}: {count} frames; use a lower rate", args.fps);
    }
    if let Some(out) = &args.out {
        if files::non_empty(out)? {
            bail!(
                "--out {}: the folder is not empty; choose a new one",
                out.display()
            );
        }
    }
    if let Some(m) = &args.mcap {
        check_extension(m, "mcap", "--mcap")?;
    }
    check_rover_name(&args.rover)?;
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    }
    let mut recording = args.mcap.as_deref().map(Recording::create).transpose()?;
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let gpu_scene = renderer.upload_scene(&scene)?;
    let target = renderer.target(&camera)?;
    for k in 0..count {
        let s = trajectory.at(t0 + k as f64 / args.fps);
        let spec = ShotSpec {
            speed_mps: s.speed_mps,
            turn_degps: s.turn_radps.to_degrees(),
            seed: k,
            ..ShotSpec::default()
        };
        let shot = Shot::from_spec(&scene, &camera, s.pose, &spec)
            .with_context(|| format!("{} at t = {:.3} s", args.trajectory.display(), s.t_s))?;
        let rendered = renderer.render_shot(&gpu_scene, &target, &shot)?;
        let labels = frame::labels(renderer.adapter_name(), &scene, &camera, &shot, &rendered)?;
        let labels_json = frame::labels_json(&labels)?;
        if let Some(rec) = recording.as_mut() {
            let stamp = convert::time_from_secs(s.t_s);
            let header =
                convert::header(k as u32 + 1, stamp, &convert::camera_frame_id(&args.rover));
            rec.camera_frame(
                &args.rover,
                &convert::image_msg(
                    rendered.width,
                    rendered.height,
                    rendered.rgb.clone(),
                    header.clone(),
                ),
                &convert::camera_info_msg(&camera, header),
                &labels_json,
            )?;
        }
        if let Some(out) = &args.out {
            let name = format!("frame_{k:06}");
            files::write_all_or_nothing(&[
                (
                    out.join(format!("{name}.png")),
                    files::encode_png(&rendered.to_image())?,
                ),
                (out.join(format!("{name}.json")), labels_json),
            ])?;
        }
    }
    let mut written: Vec<String> = args.out.iter().map(|o| o.display().to_string()).collect();
    if let Some(rec) = recording {
        written.push(rec.finish()?.display().to_string());
    }
    crate::say!(
        "replay: {count} frames of {:.1} s at {} frames/s -> {}",
        t1 - t0,
        args.fps,
        written.join(" and ")
    );
    Ok(())
}
