//! The bridge's render backend: the renderer and the detection core behind
//! `swarmcam-sim-bridge`'s protocol. One render thread owns the GPU: connections hand it their
//! requests through a channel and wait for the answer, at most the request timeout (a request
//! that waited past it is dropped unrendered).

use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::CameraMapper;
use swarmcam_core::{CameraModel, Scene, SceneFile};
use swarmcam_renderer::{assets, Gpu, GpuScene, RenderTarget, Renderer, Shot, ShotSpec};
use swarmcam_sim_bridge::bridge::{
    Backend, Bridge, FrameOutput, FrameRequest, Limits, Sighting, Target,
};
use swarmcam_sim_bridge::{Error as BridgeError, Result as BridgeResult};

use crate::error::{Error, Result};
use crate::files;
use crate::sighting::{detect_frame, map_detections};

type Reply<T> = mpsc::Sender<BridgeResult<T>>;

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
    fn send<T>(&self, make: impl FnOnce(Reply<T>) -> Job, timeout: Duration) -> BridgeResult<T> {
        let (tx, rx) = mpsc::channel();
        self.jobs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .send(make(tx))
            .map_err(|_| BridgeError::BackendStopped)?;
        match rx.recv_timeout(timeout) {
            Ok(r) => r,
            Err(mpsc::RecvTimeoutError::Timeout) => Err(BridgeError::Timeout {
                seconds: timeout.as_secs_f64(),
            }),
            Err(mpsc::RecvTimeoutError::Disconnected) => Err(BridgeError::BackendStopped),
        }
    }
}

impl Backend for RenderBackend {
    fn frame(&self, request: &FrameRequest, timeout: Duration) -> BridgeResult<FrameOutput> {
        let deadline = Instant::now() + timeout;
        self.send(|tx| Job::Frame(request.clone(), deadline, tx), timeout)
    }

    fn load_scene(&self, toml: &str, timeout: Duration) -> BridgeResult<usize> {
        let scene = SceneFile::from_toml(toml, std::path::Path::new("load_scene"))
            .and_then(|f| f.validate("load_scene"))?;
        self.send(|tx| Job::LoadScene(scene, tx), timeout)
    }

    fn reset_scene(&self, timeout: Duration) -> BridgeResult<()> {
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
    // One deblurrer for the thread: its FFT plans are made once, not per request.
    let mut deblurrer = Deblurrer::new(&camera);
    for job in jobs {
        match job {
            Job::Frame(request, deadline, reply) => {
                if Instant::now() > deadline {
                    continue; // its client has stopped waiting
                }
                let r = frame_output(
                    &renderer,
                    &gpu_scene,
                    &target,
                    &mut detector,
                    &mut deblurrer,
                    &mapper,
                    &request,
                );
                let _ = reply.send(r.map_err(backend_error));
            }
            Job::LoadScene(scene, reply) => {
                let r = renderer.upload_scene(&scene).map(|g| {
                    let n = scene.cubes.len();
                    gpu_scene = g;
                    n
                });
                let _ = reply.send(r.map_err(|e| backend_error(e.into())));
            }
            Job::Reset(reply) => {
                let r = renderer.upload_scene(&start_scene).map(|g| {
                    gpu_scene = g;
                });
                let _ = reply.send(r.map_err(|e| backend_error(e.into())));
            }
        }
    }
}

/// A failure of this backend as the bridge reports it.
fn backend_error(e: Error) -> BridgeError {
    BridgeError::Backend(Box::new(e))
}

/// Renders, detects and maps one frame request.
fn frame_output(
    renderer: &Renderer,
    gpu_scene: &GpuScene,
    target: &RenderTarget,
    detector: &mut Detector,
    deblurrer: &mut Deblurrer,
    mapper: &CameraMapper,
    request: &FrameRequest,
) -> Result<FrameOutput> {
    let spec = ShotSpec {
        speed_mps: request.speed_mps,
        turn_degps: request.turn_degps,
        ..ShotSpec::default()
    };
    let shot = Shot::from_spec(&gpu_scene.scene, target.camera(), request.pose, &spec)?;
    let frame = renderer.render_shot(gpu_scene, target, &shot)?;
    let found = if request.deblur {
        let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
        let settings = DeblurSettings {
            motion: shot.motion,
            exposure_s: shot.exposure.exposure_s,
            nsr: None,
        };
        detector.detect(&deblurrer.deblur(&gray, &settings)?)
    } else {
        detect_frame(detector, &frame)?
    };
    let sightings = map_detections(mapper, &request.pose, &found)
        .into_iter()
        .map(|m| Sighting {
            id: m.id,
            world_m: m.world_m,
        })
        .collect();
    Ok(FrameOutput {
        png: files::encode_png(&frame.to_image())?,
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
    ready_rx.recv().map_err(|_| BridgeError::BackendStopped)??;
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
