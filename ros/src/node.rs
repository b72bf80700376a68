//! The ROS 1 node `swarmcam`: each rover's camera, rendered from its odometry.
//!
//! For every rover it subscribes `nav_msgs/Odometry` (by default the ground truth,
//! `/<rover>/ground_truth`) and, at the node's rate, renders the latest pose with the motion
//! blur of its body-frame twist, detects the tags, and publishes `/<rover>/camera/image`,
//! `/<rover>/camera/info`, `/<rover>/targets` and, when asked, `/tf`. A rover whose odometry
//! has not arrived publishes nothing. A message that cannot be used (NaN, absurd values) is
//! skipped with a warning, at most one a rover every [`WARN_EVERY`]. When the master goes
//! away the node says so and tries again every second; when it returns (a restarted master
//! knows nothing of the node) the node registers everything anew and goes on.
//!
//! Frame `seq` (1, 2, ...) of rover `i` of `R` uses the sensor-noise seed
//! `seed + seq * R + i` ([`frame_seed`]), so each image is the bytes `swarmcam render`
//! writes for that pose, motion and seed.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rosrust::api::Ros;
use rosrust::{Publisher, Subscriber};

use swarmcam_app::sighting;
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::map::TagPoseMapper;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, GpuScene, RenderTarget, Renderer, Shot, ShotSpec};

use crate::convert::{self, Odom, TwistFrame};
use crate::msgs::{apriltags_ros, nav_msgs, sensor_msgs, tf2_msgs};
use crate::{Error, Result};

/// The node's default name.
pub const NODE_NAME: &str = "swarmcam";

/// The default odometry topic: `{rover}` is replaced by each rover's name.
pub const DEFAULT_POSE_TOPIC: &str = "/{rover}/ground_truth";

/// The most frames a second a rover may ask for.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// Bad odometry of one rover is reported at most this often.
pub const WARN_EVERY: Duration = Duration::from_secs(10);

/// How often the node asks the master whether it still knows the node.
const MASTER_CHECK: Duration = Duration::from_secs(1);

/// What the node serves.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// Rover names, each a ROS name (`achilles`).
    pub rovers: Vec<String>,
    /// The arena.
    pub scene: Scene,
    /// The camera every rover carries.
    pub camera: CameraModel,
    /// Frames a second per rover.
    pub rate_hz: f64,
    /// The odometry topic, with `{rover}` for the rover's name.
    pub pose_topic: String,
    /// The frame of the odometry's twist.
    pub twist_frame: TwistFrame,
    /// Also publish `<rover>/base_link -> <rover>/camera_link` on `/tf`.
    pub publish_tf: bool,
    /// The shot of every frame: exposure, sensor, lens; its speed, turn and seed are replaced
    /// by each frame's (the seed is the base of [`frame_seed`]).
    pub spec: ShotSpec,
    /// The GPU adapter whose name contains this (any, if `None`).
    pub adapter: Option<String>,
}

impl NodeConfig {
    /// Refuses rover names ROS would not take, duplicates, a rate out of range and a pose
    /// topic without `{rover}` when there is more than one rover.
    pub fn check(&self) -> Result<()> {
        if self.rovers.is_empty() {
            return Err(Error::BadInput(
                "--rovers: name at least one rover, e.g. --rovers achilles,aeneas,ajax".into(),
            ));
        }
        check_rover_names(&self.rovers)?;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= MAX_RATE_HZ) {
            return Err(Error::BadInput(format!(
                "--rate-hz {}: use more than 0 and at most {MAX_RATE_HZ}",
                self.rate_hz
            )));
        }
        if self.rovers.len() > 1 && !self.pose_topic.contains("{rover}") {
            return Err(Error::BadInput(format!(
                "--pose-topic `{}`: put {{rover}} where each rover's name goes, e.g. '/{{rover}}/ground_truth'",
                self.pose_topic
            )));
        }
        if !self.pose_topic.starts_with('/') {
            return Err(Error::BadInput(format!(
                "--pose-topic `{}`: use a global name, starting with /",
                self.pose_topic
            )));
        }
        // The shot's own options (exposure, JPEG quality, rolling shutter) once, before any
        // odometry comes.
        check_shot_options(&self.scene, &self.camera, &self.spec)
    }

    /// Rover `rover`'s odometry topic.
    pub fn pose_topic_of(&self, rover: &str) -> String {
        self.pose_topic.replace("{rover}", rover)
    }
}

/// Refuses a shot's own options (exposure, JPEG quality, rolling shutter) that `spec` gives
/// every frame in `scene` through `camera`, before any frame is asked for.
pub(crate) fn check_shot_options(
    scene: &Scene,
    camera: &CameraModel,
    spec: &ShotSpec,
) -> Result<()> {
    Shot::from_spec(scene, camera, Pose2::new_deg(0.0, 0.0, 0.0), spec)
        .map_err(|e| Error::BadInput(e.to_string()))?;
    Ok(())
}

/// Refuses `--rovers` names ROS would not take, and a name given twice.
pub(crate) fn check_rover_names(rovers: &[String]) -> Result<()> {
    for (i, r) in rovers.iter().enumerate() {
        if !convert::is_ros_name(r) {
            return Err(Error::BadInput(format!(
                "--rovers: `{r}` is not a ROS name; use letters, digits and _, starting with a letter"
            )));
        }
        if rovers[..i].contains(r) {
            return Err(Error::BadInput(format!("--rovers: `{r}` is named twice")));
        }
    }
    Ok(())
}

/// The sensor-noise seed of frame `seq` of rover `index` of `rovers`.
pub fn frame_seed(seed: u64, seq: u32, rovers: usize, index: usize) -> u64 {
    seed.wrapping_add(u64::from(seq) * rovers as u64 + index as u64)
}

/// What a run served, for the closing line.
#[derive(Clone, Debug, Default)]
pub struct Served {
    /// Frames published, per rover.
    pub frames: Vec<u64>,
    /// Seconds from the first connection to the stop.
    pub seconds: f64,
    /// Times the node registered with a master (1 + the master's restarts).
    pub sessions: u64,
}

/// What the node knows of one rover.
#[derive(Default)]
struct Slot {
    latest: Option<Odom>,
    skipped: u64,
    warned: Option<Instant>,
}

impl Slot {
    /// Counts a skipped odometry message of `source` (the rover, and where it came from) and
    /// says why: the first time, then at most every [`WARN_EVERY`].
    fn skip(&mut self, source: &str, why: &str) {
        self.skipped += 1;
        if self.warned.is_none_or(|t| t.elapsed() >= WARN_EVERY) {
            self.warned = Some(Instant::now());
            eprintln!(
                "swarmcam ros: skipped odometry of {source}: {why} ({} skipped so far; one warning every {} s at most)",
                self.skipped,
                WARN_EVERY.as_secs()
            );
        }
    }
}

type Slots = Arc<Mutex<Vec<Slot>>>;

/// The camera: renderer, scene, target, detector.
struct Camera {
    renderer: Renderer,
    gpu_scene: GpuScene,
    target: RenderTarget,
    detector: Detector,
    mapper: TagPoseMapper,
}

impl Camera {
    fn new(cfg: &NodeConfig) -> Result<Self> {
        let gpu = Gpu::new(cfg.adapter.as_deref())?;
        let renderer = Renderer::new(&gpu, &assets::default_dir())?;
        let gpu_scene = renderer.upload_scene(&cfg.scene)?;
        let target = renderer.target(&cfg.camera)?;
        Ok(Camera {
            renderer,
            gpu_scene,
            target,
            detector: Detector::new(&DetectorConfig::default())?,
            mapper: TagPoseMapper::new(cfg.camera.clone()),
        })
    }
}

/// One rover's publishers.
struct RoverTopics {
    image: Publisher<sensor_msgs::Image>,
    info: Publisher<sensor_msgs::CameraInfo>,
    targets: Publisher<apriltags_ros::AprilTagDetectionArray>,
}

/// The node registered with one master.
struct Session {
    ros: Ros,
    topics: Vec<RoverTopics>,
    tf: Option<Publisher<tf2_msgs::TFMessage>>,
    _odometry: Vec<Subscriber>,
    sim_time: bool,
}

fn ros_error(e: impl std::fmt::Display) -> Error {
    Error::Ros(e.to_string())
}

impl Session {
    /// Registers the node, its publishers and its odometry subscribers.
    fn connect(cfg: &NodeConfig, slots: &Slots) -> Result<Self> {
        let ros = Ros::new(NODE_NAME).map_err(ros_error)?;
        let mut topics = Vec::new();
        let mut odometry = Vec::new();
        for (i, rover) in cfg.rovers.iter().enumerate() {
            topics.push(RoverTopics {
                image: ros
                    .publish(&format!("/{rover}/camera/image"), 2)
                    .map_err(ros_error)?,
                info: ros
                    .publish(&format!("/{rover}/camera/info"), 2)
                    .map_err(ros_error)?,
                targets: ros
                    .publish(&format!("/{rover}/targets"), 2)
                    .map_err(ros_error)?,
            });
            let topic = cfg.pose_topic_of(rover);
            let (slots, rover, t) = (Arc::clone(slots), rover.clone(), topic.clone());
            let frame = cfg.twist_frame;
            let sub = ros
                .subscribe(&topic, 4, move |m: nav_msgs::Odometry| {
                    take_odometry(&slots, i, &rover, &t, &m, frame)
                })
                .map_err(ros_error)?;
            odometry.push(sub);
        }
        let tf = if cfg.publish_tf {
            Some(ros.publish("/tf", 10).map_err(ros_error)?)
        } else {
            None
        };
        let sim_time = ros
            .param("/use_sim_time")
            .and_then(|p| p.get::<bool>().ok())
            .unwrap_or(false);
        Ok(Session {
            ros,
            topics,
            tf,
            _odometry: odometry,
            sim_time,
        })
    }

    /// `Err(why)` when the master does not answer, or answers without knowing this node (it
    /// was restarted).
    fn master_ok(&self) -> std::result::Result<(), String> {
        master_knows(&self.ros)
    }
}

/// `Err(why)` when the master of `ros` does not answer, or answers without knowing the node (it
/// was restarted and knows none of its topics).
pub(crate) fn master_knows(ros: &Ros) -> std::result::Result<(), String> {
    let state = ros.state().map_err(|e| e.to_string())?;
    let me = ros.name();
    if state
        .publishers
        .iter()
        .any(|t| t.connections.iter().any(|c| c == me))
    {
        Ok(())
    } else {
        Err("it was restarted and no longer knows this node".into())
    }
}

/// Stores a rover's odometry, or skips it with a rate-limited warning.
fn take_odometry(
    slots: &Slots,
    i: usize,
    rover: &str,
    topic: &str,
    m: &nav_msgs::Odometry,
    frame: TwistFrame,
) {
    let parsed = convert::odom_from_msg(m, frame);
    let mut slots = slots.lock().unwrap_or_else(|e| e.into_inner());
    let slot = &mut slots[i];
    match parsed {
        Ok(o) => slot.latest = Some(o),
        Err(why) => slot.skip(&format!("{rover} on {topic}"), &why),
    }
}

/// Why a session ended.
enum End {
    Stopped,
    MasterLost(String),
}

/// The master when neither `__master:=` nor `ROS_MASTER_URI` names one.
pub const DEFAULT_MASTER_URI: &str = "http://127.0.0.1:11311";

/// The master the node talks to, as the client library resolves it: a `__master:=` argument,
/// else `ROS_MASTER_URI` (which the command line sets to [`DEFAULT_MASTER_URI`] when unset).
pub fn master_uri() -> String {
    std::env::args()
        .find_map(|a| a.strip_prefix("__master:=").map(str::to_string))
        .or_else(|| std::env::var("ROS_MASTER_URI").ok())
        .unwrap_or_else(|| DEFAULT_MASTER_URI.into())
}

/// Serves until `stop` is set: connects (retrying every second while the master is away),
/// publishes every rover's frames, and connects again when the master goes away.
pub fn run(cfg: &NodeConfig, stop: &AtomicBool) -> Result<Served> {
    cfg.check()?;
    let mut camera = Camera::new(cfg)?;
    let slots: Slots = Arc::new(Mutex::new(
        cfg.rovers.iter().map(|_| Slot::default()).collect(),
    ));
    let mut served = Served {
        frames: vec![0; cfg.rovers.len()],
        ..Served::default()
    };
    let mut seq = vec![0u32; cfg.rovers.len()];
    let mut start = None;
    let mut said_unreachable = false;
    while !stop.load(Ordering::SeqCst) {
        let session = match Session::connect(cfg, &slots) {
            Ok(s) => s,
            Err(e) => {
                if !said_unreachable {
                    eprintln!(
                        "swarmcam ros: cannot reach the ROS master at {} ({e}); trying again every second (set ROS_MASTER_URI to another master)",
                        master_uri()
                    );
                    said_unreachable = true;
                }
                sleep_unless_stopped(Duration::from_secs(1), stop);
                continue;
            }
        };
        said_unreachable = false;
        served.sessions += 1;
        start.get_or_insert_with(Instant::now);
        eprintln!(
            "swarmcam ros: node {} on {}: {} rover(s) at {} Hz{}",
            session.ros.name(),
            master_uri(),
            cfg.rovers.len(),
            cfg.rate_hz,
            if session.sim_time {
                ", stamped by /clock"
            } else {
                ""
            }
        );
        match serve(cfg, &session, &mut camera, &slots, &mut seq, &mut served, stop)? {
            End::Stopped => break,
            End::MasterLost(why) => eprintln!(
                "swarmcam ros: lost the ROS master at {}: {why}; trying again every second until it returns",
                master_uri()
            ),
        }
    }
    served.seconds = start.map_or(0.0, |s| s.elapsed().as_secs_f64());
    Ok(served)
}

/// Sleeps `d`, or less where `stop` is set meanwhile.
pub(crate) fn sleep_unless_stopped(d: Duration, stop: &AtomicBool) {
    let until = Instant::now() + d;
    while !stop.load(Ordering::SeqCst) {
        let now = Instant::now();
        if now >= until {
            break;
        }
        std::thread::sleep((until - now).min(Duration::from_millis(20)));
    }
}

/// Publishes frames at the node's rate until stopped or the master is lost.
fn serve(
    cfg: &NodeConfig,
    session: &Session,
    camera: &mut Camera,
    slots: &Slots,
    seq: &mut [u32],
    served: &mut Served,
    stop: &AtomicBool,
) -> Result<End> {
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    let mut next = Instant::now();
    let mut checked = Instant::now();
    loop {
        if stop.load(Ordering::SeqCst) {
            return Ok(End::Stopped);
        }
        if checked.elapsed() >= MASTER_CHECK {
            checked = Instant::now();
            if let Err(why) = session.master_ok() {
                return Ok(End::MasterLost(why));
            }
        }
        for (i, seq) in seq.iter_mut().enumerate() {
            let latest = slots.lock().unwrap_or_else(|e| e.into_inner())[i].latest;
            let Some(odom) = latest else { continue };
            *seq = seq.wrapping_add(1).max(1);
            match publish_frame(cfg, session, camera, i, &odom, *seq) {
                Ok(()) => served.frames[i] += 1,
                Err(FrameError::Shot(why)) => warn_shot(slots, i, &cfg.rovers[i], &why),
                Err(FrameError::Publish(why)) => return Ok(End::MasterLost(why)),
                Err(FrameError::Fatal(e)) => return Err(e),
            }
        }
        next += period;
        let now = Instant::now();
        if next <= now {
            // Behind (the renderer is slower than the rate): start the next round now rather
            // than bursting to catch up.
            next = now;
        } else {
            sleep_unless_stopped(next - now, stop);
        }
    }
}

/// A pose the renderer refused (values that passed the odometry checks but not the shot's).
fn warn_shot(slots: &Slots, i: usize, rover: &str, why: &str) {
    let mut slots = slots.lock().unwrap_or_else(|e| e.into_inner());
    let slot = &mut slots[i];
    slot.latest = None;
    slot.skip(rover, why);
}

enum FrameError {
    Shot(String),
    Publish(String),
    Fatal(Error),
}

impl<E: Into<Error>> From<E> for FrameError {
    fn from(e: E) -> Self {
        FrameError::Fatal(e.into())
    }
}

/// Renders rover `i` at `odom` and publishes its image, camera info, targets and transform.
fn publish_frame(
    cfg: &NodeConfig,
    session: &Session,
    camera: &mut Camera,
    i: usize,
    odom: &Odom,
    seq: u32,
) -> std::result::Result<(), FrameError> {
    let rover = &cfg.rovers[i];
    let spec = ShotSpec {
        speed_mps: odom.speed_mps,
        turn_degps: odom.turn_degps,
        seed: frame_seed(cfg.spec.seed, seq, cfg.rovers.len(), i),
        ..cfg.spec.clone()
    };
    let shot = Shot::from_spec(&cfg.scene, &cfg.camera, odom.pose, &spec)
        .map_err(|e| FrameError::Shot(e.to_string()))?;
    let frame = camera
        .renderer
        .render_shot(&camera.gpu_scene, &camera.target, &shot)?;
    let stamp = if session.sim_time {
        session.ros.now()
    } else {
        odom.stamp
    };
    let header = convert::header(seq, stamp, &convert::camera_frame_id(rover));
    let found = sighting::detect_frame(&mut camera.detector, &frame)?;
    let poses: Vec<_> = found
        .iter()
        .map(|d| camera.mapper.pose(&d.corners_px).ok())
        .collect();
    let topics = &session.topics[i];
    let publish = |e: rosrust::error::Error| FrameError::Publish(format!("publishing failed: {e}"));
    if let Some(tf) = &session.tf {
        tf.send(convert::camera_transform(&cfg.camera, rover, stamp))
            .map_err(publish)?;
    }
    topics
        .info
        .send(convert::camera_info_msg(&cfg.camera, header.clone()))
        .map_err(publish)?;
    topics
        .targets
        .send(convert::targets_msg(&found, &poses, &header))
        .map_err(publish)?;
    topics
        .image
        .send(convert::image_msg(
            frame.width,
            frame.height,
            frame.rgb,
            header,
        ))
        .map_err(publish)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(rovers: &[&str]) -> NodeConfig {
        NodeConfig {
            rovers: rovers.iter().map(|s| s.to_string()).collect(),
            scene: Scene::default_arena(),
            camera: CameraModel::preset("swarmie").unwrap(),
            rate_hz: 15.0,
            pose_topic: DEFAULT_POSE_TOPIC.into(),
            twist_frame: TwistFrame::Body,
            publish_tf: false,
            spec: ShotSpec::default(),
            adapter: None,
        }
    }

    #[test]
    fn configs_are_checked_with_the_flag_named() {
        assert!(config(&["achilles", "aeneas"]).check().is_ok());
        let bad = |c: NodeConfig| c.check().unwrap_err().to_string();
        assert!(bad(config(&[])).contains("--rovers"));
        assert!(bad(config(&["a/b"])).contains("`a/b` is not a ROS name"));
        assert!(bad(config(&["a", "a"])).contains("named twice"));
        let mut c = config(&["a"]);
        c.rate_hz = f64::NAN;
        assert!(bad(c).contains("--rate-hz NaN"));
        let mut c = config(&["a", "b"]);
        c.pose_topic = "/odom".into();
        assert!(bad(c).contains("{rover}"));
        let mut c = config(&["a"]);
        c.pose_topic = "odom".into();
        assert!(bad(c).contains("global name"));
    }

    #[test]
    fn pose_topics_and_seeds_follow_the_rover() {
        let c = config(&["achilles", "aeneas"]);
        assert_eq!(c.pose_topic_of("aeneas"), "/aeneas/ground_truth");
        // Every frame of a run has its own seed.
        let seeds: std::collections::HashSet<u64> = (1..50)
            .flat_map(|s| (0..2).map(move |i| frame_seed(7, s, 2, i)))
            .collect();
        assert_eq!(seeds.len(), 98);
        assert_eq!(frame_seed(7, 3, 2, 1), 7 + 3 * 2 + 1);
    }
}
