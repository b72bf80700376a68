//! `swarmcam bridge`: the live bridge of `swarmcam-sim-bridge` over TCP or standard input and
//! output, with the renderer and the detection core as its backend
//! ([`swarmcam_app::bridge`]).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Args;

use swarmcam_app::bridge::start;
use swarmcam_app::load_scene;
use swarmcam_core::CameraModel;

use crate::args::GpuArgs;

/// Arguments of `swarmcam bridge`.
#[derive(Args)]
pub struct BridgeArgs {
    /// Listen on this TCP address: `PORT` or `HOST:PORT` (default host 127.0.0.1, this machine
    /// only; give 0.0.0.0:PORT to listen on every interface). Port 0 picks a free one; the
    /// address is printed on the first line of standard output.
    #[arg(long, value_name = "ADDR", conflicts_with = "stdio")]
    listen: Option<String>,
    /// Serve one client on standard input and output instead.
    #[arg(long)]
    stdio: bool,
    /// The starting scene (default: the built-in arena).
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Camera preset or ROS camera_info file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Seconds one request may take before it answers an error.
    #[arg(long, default_value_t = 30.0)]
    timeout_s: f64,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// `HOST:PORT`, or `PORT` on 127.0.0.1.
fn listen_address(s: &str) -> String {
    if s.parse::<u16>().is_ok() {
        format!("127.0.0.1:{s}")
    } else {
        s.to_string()
    }
}

/// Runs the bridge.
pub fn run(args: &BridgeArgs) -> Result<()> {
    if !args.stdio && args.listen.is_none() {
        bail!("give --listen ADDR (for example --listen 7878) or --stdio");
    }
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0 && args.timeout_s <= 3600.0) {
        bail!(
            "--timeout-s {}: use more than 0 and at most 3600 seconds",
            args.timeout_s
        );
    }
    let scene = load_scene(args.scene.as_deref())?;
    let camera = CameraModel::from_name_or_file(&args.camera)?;
    let bridge = start(
        scene,
        camera,
        args.gpu.adapter.as_deref(),
        Duration::from_secs_f64(args.timeout_s),
    )?;
    if args.stdio {
        let stdin = std::io::stdin().lock();
        let stdout = std::io::stdout().lock();
        return bridge
            .serve_stream(stdin, stdout)
            .context("standard input or output failed");
    }
    let addr = listen_address(args.listen.as_deref().unwrap_or_default());
    let listener = std::net::TcpListener::bind(&addr)
        .with_context(|| format!("--listen {addr}: cannot listen there"))?;
    let local = listener.local_addr().context("the listening address")?;
    crate::say!("swarmcam bridge: listening on {local}");
    bridge.serve_tcp(listener).context("accepting connections")
}
