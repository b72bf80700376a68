//! The bridge's render backend: the renderer and the detection core behind
//! `swarmcam-sim-bridge`'s protocol. One render thread owns the GPU: connections hand it their
//! requests through a channel and wait for the answer, at most the request timeout (a request
//! that waited past it is dropped unrendered). The frame requests waiting when the thread
//! takes one (several robots' at once) are rendered together, in one submission.

use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::CameraMapper;
use swarmcam_core::{CameraModel, Scene, SceneFile};
use swarmcam_renderer::{
    assets, Frame, Gpu, GpuScene, RenderTarget, Renderer, Shot, ShotSpec, VIEWS_A_SUBMISSION,
};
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
    let (renderer, target, mut gpu_scene, detector) = match setup {
        Ok(s) => {
            let _ = ready.send(Ok(()));
            s
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let mut rig = Rig {
        renderer,
        target,
        detector,
        mapper: CameraMapper {
            camera: camera.clone(),
        },
        // One deblurrer for the thread: its FFT plans are made once, not per request.
        deblurrer: Deblurrer::new(&camera),
    };
    let mut next = None;
    while let Some(job) = next.take().or_else(|| jobs.recv().ok()) {
        match job {
            Job::Frame(request, deadline, reply) => {
                // With the frame requests already waiting behind it, up to a submission's.
                let mut batch = vec![(request, deadline, reply)];
                while batch.len() < VIEWS_A_SUBMISSION {
                    match jobs.try_recv() {
                        Ok(Job::Frame(r, d, tx)) => batch.push((r, d, tx)),
                        Ok(other) => {
                            next = Some(other);
                            break;
                        }
                        Err(_) => break,
                    }
                }
                // Those whose clients have stopped waiting are dropped.
                let now = Instant::now();
                batch.retain(|(_, deadline, _)| now <= *deadline);
                let requests: Vec<&FrameRequest> = batch.iter().map(|(r, ..)| r).collect();
                for (r, (.., reply)) in rig.frames(&gpu_scene, &requests).into_iter().zip(&batch) {
                    let _ = reply.send(r.map_err(backend_error));
                }
            }
            Job::LoadScene(scene, reply) => {
                let r = rig.renderer.upload_scene(&scene).map(|g| {
                    let n = scene.cubes.len();
                    gpu_scene = g;
                    n
                });
                let _ = reply.send(r.map_err(|e| backend_error(e.into())));
            }
            Job::Reset(reply) => {
                let r = rig.renderer.upload_scene(&start_scene).map(|g| {
                    gpu_scene = g;
                });
                let _ = reply.send(r.map_err(|e| backend_error(e.into())));
            }
        }
    }
}

/// What the render thread renders, detects and maps frames with.
struct Rig {
    renderer: Renderer,
    target: RenderTarget,
    detector: Detector,
    mapper: CameraMapper,
    deblurrer: Deblurrer,
}

impl Rig {
    /// Renders `requests` in one submission, then detects and maps each frame: one result a
    /// request (a shot a request refuses fails that request alone).
    fn frames(
        &mut self,
        gpu_scene: &GpuScene,
        requests: &[&FrameRequest],
    ) -> Vec<Result<FrameOutput>> {
        let shots: Vec<Result<Shot>> = requests
            .iter()
            .map(|request| {
                let spec = ShotSpec {
                    speed_mps: request.speed_mps,
                    turn_degps: request.turn_degps,
                    ..ShotSpec::default()
                };
                let camera = self.target.camera();
                Ok(Shot::from_spec(
                    &gpu_scene.scene,
                    camera,
                    request.pose,
                    &spec,
                )?)
            })
            .collect();
        let views: Vec<_> = shots
            .iter()
            .filter_map(|s| s.as_ref().ok())
            .map(|s| (gpu_scene, s))
            .collect();
        let mut frames = match self.renderer.render_many(&self.target, &views) {
            Ok(frames) => frames.into_iter(),
            Err(e) => {
                let line = e.to_string();
                let failed = || Error::Render(swarmcam_renderer::RenderError::Gpu(line.clone()));
                return shots.into_iter().map(|_| Err(failed())).collect();
            }
        };
        shots
            .into_iter()
            .zip(requests)
            .map(|(shot, request)| {
                let shot = shot?;
                let frame = frames.next().ok_or_else(|| {
                    swarmcam_renderer::RenderError::Gpu("a frame went missing".into())
                })?;
                self.output(&shot, frame, request)
            })
            .collect()
    }

    /// Detects and maps a rendered frame of `request`.
    fn output(&mut self, shot: &Shot, frame: Frame, request: &FrameRequest) -> Result<FrameOutput> {
        let found = if request.deblur {
            let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
            let settings = DeblurSettings {
                motion: shot.motion,
                exposure_s: shot.exposure.exposure_s,
                nsr: None,
            };
            self.detector
                .detect(&self.deblurrer.deblur(&gray, &settings)?)
        } else {
            detect_frame(&mut self.detector, &frame)?
        };
        let sightings = map_detections(&self.mapper, &request.pose, &found)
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
}

/// A failure of this backend as the bridge reports it.
fn backend_error(e: Error) -> BridgeError {
    BridgeError::Backend(Box::new(e))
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
