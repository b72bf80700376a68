//! `swarmcam bridge`: the live bridge of `swarmcam-sim-bridge` over TCP or standard input and
//! output, with the renderer and the detection core as its backend. One render thread owns the
//! GPU: connections hand it their requests through a channel and wait for the answer, at most
//! the request timeout (a request that waited past it is dropped unrendered).

use std::path::PathBuf;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;

use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::{self, CameraMapper, GroundMapper, Observation, CUBE_TAG_CENTRE_HEIGHT_M};
use swarmcam_core::motion::Motion;
use swarmcam_core::scene::HOME_TAG_ID;
use swarmcam_core::{CameraModel, Scene, SceneFile};
use swarmcam_renderer::{assets, Gpu, Renderer, Shot};
use swarmcam_sim_bridge::bridge::{
    Backend, Bridge, FrameOutput, FrameRequest, Limits, Sighting, Target,
};

use crate::output;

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
    gpu: crate::GpuArgs,
}

type Reply<T> = mpsc::Sender<Result<T, String>>;

enum Job {
    Frame(FrameRequest, Instant, Reply<FrameOutput>),
    LoadScene(Scene, Reply<usize>),
    Reset(Reply<()>),
}

/// The renderer behind the bridge: a channel to the render thread.
struct RenderBackend {
    jobs: Mutex<mpsc::Sender<Job>>,
    camera: CameraModel,
}

impl RenderBackend {
    fn send<T>(&self, make: impl FnOnce(Reply<T>) -> Job, timeout: Duration) -> Result<T, String> {
        let (tx, rx) = mpsc::channel();
        self.jobs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .send(make(tx))
            .map_err(|_| "the render thread has stopped".to_string())?;
        match rx.recv_timeout(timeout) {
            Ok(r) => r,
            Err(mpsc::RecvTimeoutError::Timeout) => Err(format!(
                "timed out after {:.1} s: the renderer is busy; try again",
                timeout.as_secs_f64()
            )),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                Err("the render thread has stopped".to_string())
            }
        }
    }
}

impl Backend for RenderBackend {
    fn frame(&self, request: &FrameRequest, timeout: Duration) -> Result<FrameOutput, String> {
        let deadline = Instant::now() + timeout;
        self.send(|tx| Job::Frame(request.clone(), deadline, tx), timeout)
    }

    fn load_scene(&self, toml: &str, timeout: Duration) -> Result<usize, String> {
        let scene = SceneFile::from_toml(toml, std::path::Path::new("load_scene"))
            .and_then(|f| f.validate("load_scene"))
            .map_err(|e| e.to_string())?;
        self.send(|tx| Job::LoadScene(scene, tx), timeout)
    }

    fn reset_scene(&self, timeout: Duration) -> Result<(), String> {
        self.send(Job::Reset, timeout)
    }

    fn camera(&self) -> CameraModel {
        self.camera.clone()
    }
}

/// The render thread: owns the renderer, the scene on the GPU, the target and the detector.
fn render_thread(
    gpu: Gpu,
    start_scene: Scene,
    camera: CameraModel,
    jobs: mpsc::Receiver<Job>,
    ready: mpsc::Sender<Result<()>>,
) {
    let setup = (|| -> Result<_> {
        let renderer = Renderer::new(&gpu, &assets::default_dir())?;
        let target = renderer.target(&camera)?;
        let gpu_scene = renderer.upload_scene(&start_scene)?;
        let detector = Detector::new(&DetectorConfig::default())?;
        Ok((renderer, target, gpu_scene, detector))
    })();
    let (renderer, target, mut gpu_scene, mut detector) = match setup {
        Ok(s) => {
            let _ = ready.send(Ok(()));
            s
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let mapper = CameraMapper {
        camera: camera.clone(),
    };
    for job in jobs {
        match job {
            Job::Frame(request, deadline, reply) => {
                if Instant::now() > deadline {
                    continue; // its client has stopped waiting
                }
                let r = (|| -> Result<FrameOutput> {
                    let scene = &gpu_scene.scene;
                    let mut shot = Shot::still(scene, &camera, request.pose);
                    shot.motion = Motion::new(request.speed_mps, request.turn_degps)?;
                    let frame = renderer.render_shot(&gpu_scene, &target, &shot)?;
                    let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
                    let found = detector.detect(&gray);
                    let mut sightings = Vec::new();
                    for d in &found {
                        // Cube tags are centred 0.025 m up; home tags lie on the plate.
                        let height_m = if d.id == HOME_TAG_ID {
                            0.0
                        } else {
                            CUBE_TAG_CENTRE_HEIGHT_M
                        };
                        let obs = Observation {
                            pixel: glam::DVec2::from(d.center_px),
                            height_m,
                            corners_px: None,
                        };
                        if let Ok(p) = mapper.robot_point(&obs) {
                            sightings.push(Sighting {
                                id: d.id,
                                world_m: map::world_point(&request.pose, &camera, p),
                            });
                        }
                    }
                    Ok(FrameOutput {
                        png: output::encode_png(&frame.to_image())?,
                        targets: found
                            .iter()
                            .map(|d| Target {
                                id: d.id,
                                center_px: d.center_px,
                                corners_px: d.corners_px,
                            })
                            .collect(),
                        sightings,
                    })
                })();
                let _ = reply.send(r.map_err(|e| format!("{e:#}")));
            }
            Job::LoadScene(scene, reply) => {
                let r = renderer.upload_scene(&scene).map(|g| {
                    let n = scene.cubes.len();
                    gpu_scene = g;
                    n
                });
                let _ = reply.send(r.map_err(|e| e.to_string()));
            }
            Job::Reset(reply) => {
                let r = renderer.upload_scene(&start_scene).map(|g| {
                    gpu_scene = g;
                });
                let _ = reply.send(r.map_err(|e| e.to_string()));
            }
        }
    }
}

/// `HOST:PORT`, or `PORT` on 127.0.0.1.
fn listen_address(s: &str) -> String {
    if s.parse::<u16>().is_ok() {
        format!("127.0.0.1:{s}")
    } else {
        s.to_string()
    }
}

/// The bridge with the render thread started, ready to serve.
pub fn start(
    scene: Scene,
    camera: CameraModel,
    adapter: Option<&str>,
    request_timeout: Duration,
) -> Result<Arc<Bridge<impl Backend + 'static>>> {
    let gpu = Gpu::new(adapter)?;
    let (tx, rx) = mpsc::channel();
    let (ready_tx, ready_rx) = mpsc::channel();
    {
        let camera = camera.clone();
        std::thread::spawn(move || render_thread(gpu, scene, camera, rx, ready_tx));
    }
    ready_rx
        .recv()
        .context("the render thread did not start")??;
    let limits = Limits {
        request_timeout,
        ..Limits::default()
    };
    Ok(Arc::new(Bridge::new(
        RenderBackend {
            jobs: Mutex::new(tx),
            camera,
        },
        limits,
    )))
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
    let scene = crate::load_scene(args.scene.as_deref())?;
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
