//! What a rendered frame becomes on disk: its labels (the same for `swarmcam render --labels`
//! and every dataset frame) and its OpenEXR file.

use std::sync::{mpsc, Mutex};

use swarmcam_core::camera::PixelRays;

use swarmcam_core::detect::{Detection, Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::{
    rover_labels, set_blur, set_read, tag_labels, CameraLabel, FrameLabels, PoseLabel, ShotLabel,
};
use swarmcam_core::motion::image_motion_px;
use swarmcam_core::{CameraModel, Scene};
use swarmcam_renderer::{Frame, Shot};

use crate::error::{Error, Result};
use crate::files;

/// A request to the labels' detection core: a frame's grey image and where to send what it
/// found.
type Request = (
    GrayImage,
    mpsc::Sender<std::result::Result<Vec<Detection>, String>>,
);

/// The process's detection core for labels: a thread of its own holding the detector (the C
/// library's tag36h11 decode table costs about 37 MB a detector: one a process, not one a
/// dataset job), with the process id it was started in.
static SERVICE: Mutex<Option<(u32, mpsc::Sender<Request>)>> = Mutex::new(None);

/// The detection core's thread, started on first use, and again in a forked child (which has
/// the parent's memory but none of its threads: Python's `multiprocessing`).
fn service() -> Result<mpsc::Sender<Request>> {
    let mut held = SERVICE.lock().unwrap_or_else(|p| p.into_inner());
    let pid = std::process::id();
    if let Some((_, tx)) = held.as_ref().filter(|(p, _)| *p == pid) {
        return Ok(tx.clone());
    }
    if let Some(old) = held.take() {
        // The parent's: its thread is not in this process.
        std::mem::forget(old);
    }
    let (tx, rx) = mpsc::channel::<Request>();
    std::thread::Builder::new()
        .name("swarmcam-labels-detector".into())
        .spawn(move || {
            // One worker thread: the output is sorted, so the thread count changes nothing.
            let config = DetectorConfig {
                threads: 1,
                ..DetectorConfig::default()
            };
            let mut detector = Detector::new(&config).map_err(|e| e.to_string());
            for (gray, reply) in rx {
                let found = match detector.as_mut() {
                    Ok(d) => Ok(d.detect(&gray)),
                    Err(e) => Err(e.clone()),
                };
                let _ = reply.send(found);
            }
        })
        .map_err(|e| Error::Detector(format!("cannot start its thread ({e})")))?;
    *held = Some((pid, tx.clone()));
    Ok(tx)
}

/// The detection core's detections in `frame`'s 8-bit image (what its PNG holds): the
/// detector `swarmcam detect` runs, at its defaults.
pub fn detections(frame: &Frame) -> Result<Vec<Detection>> {
    let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
    let (reply, answer) = mpsc::channel();
    service()?
        .send((gray, reply))
        .map_err(|_| Error::Detector("its thread has stopped".into()))?;
    answer
        .recv()
        .map_err(|_| Error::Detector("its thread has stopped".into()))?
        .map_err(Error::Detector)
}

/// The labels of a frame rendered from `shot`: pose, camera, shot, every tag face in view
/// with its blur and whether the detection core reads it in the frame, and the other rovers it
/// shows (from its instance ids).
pub fn labels(
    adapter: &str,
    scene: &Scene,
    camera: &CameraModel,
    shot: &Shot,
    frame: &Frame,
) -> Result<FrameLabels> {
    let pose = shot.pose;
    let mut tags = tag_labels(scene, camera, &pose, &frame.range);
    set_blur(
        &mut tags,
        scene,
        camera,
        &pose,
        &shot.motion,
        shot.exposure.exposure_s,
    );
    set_read(&mut tags, &detections(frame)?);
    Ok(FrameLabels {
        swarmcam_version: env!("CARGO_PKG_VERSION").to_string(),
        adapter: adapter.to_string(),
        pose: PoseLabel {
            x_m: pose.x_m,
            y_m: pose.y_m,
            heading_deg: pose.heading_rad.to_degrees(),
        },
        camera: CameraLabel::of(camera),
        shot: ShotLabel {
            sensor: shot.sensor.name.clone(),
            exposure_s: shot.exposure.exposure_s,
            gain: shot.exposure.gain,
            subframes: shot.subframes(camera),
            coarse_subframes: shot.coarse_subframes(camera),
            speed_mps: shot.motion.speed_mps,
            turn_degps: shot.motion.turn_radps.to_degrees(),
            seed: shot.seed,
            blur_px: image_motion_px(camera, &shot.motion, shot.exposure.exposure_s),
        },
        tags,
        rovers: rover_labels(
            scene,
            camera,
            &pose,
            frame.ids.as_deref().unwrap_or_default(),
            swarmcam_renderer::rover_instance_id,
        ),
    })
}

/// The labels as the JSON file `render --labels` and `replay` write: pretty, one newline at
/// the end.
pub fn labels_json(labels: &FrameLabels) -> Result<Vec<u8>> {
    let mut json = serde_json::to_vec_pretty(labels)?;
    json.push(b'\n');
    Ok(json)
}

/// The frame's HDR output as OpenEXR, if it was rendered with `hdr`; `rays` are its camera's
/// ([`CameraModel::pixel_rays`]).
pub fn exr(rays: &PixelRays, frame: &Frame) -> Result<Option<Vec<u8>>> {
    let (Some(hdr), Some(ids)) = (&frame.hdr, &frame.ids) else {
        return Ok(None);
    };
    Ok(Some(files::encode_exr(
        frame.width,
        frame.height,
        &hdr.radiance,
        depth_m(rays, frame),
        ids,
    )?))
}

/// Depth along the optical axis at each pixel: the range times the cosine of the pixel's ray
/// (`rays`, its camera's); infinity where nothing was hit.
pub fn depth_m(rays: &PixelRays, frame: &Frame) -> Vec<f32> {
    frame
        .range
        .range_m
        .iter()
        .zip(&rays.rays)
        .map(|(&r, ray)| match ray {
            Some(ray) if r.is_finite() => (r as f64 * ray.z) as f32,
            _ => f32::INFINITY,
        })
        .collect()
}
