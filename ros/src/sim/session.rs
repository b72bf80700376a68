//! The simulator's place in a ROS graph: its publishers and subscribers per rover, what the
//! subscribers have taken since the world last looked ([`Inbox`]), and `/clock`.

use std::sync::{Arc, Mutex};

use rosrust::api::Ros;
use rosrust::{Message, Publisher, Subscriber, Time};

use crate::msgs::{
    apriltags_ros, nav_msgs, rosgraph_msgs, sensor_msgs, std_msgs, swarmie_msgs, tf2_msgs,
};
use crate::record::Recording;
use crate::{Error, Result};

/// The node's name.
pub const SIM_NODE_NAME: &str = "swarmcam_sim";

/// What the subscribers took for one rover since the world last looked.
#[derive(Clone, Debug, Default)]
pub struct Inbox {
    /// The latest skid command (left, right).
    pub drive: Option<(f32, f32)>,
    /// Skid commands taken, ever.
    pub drive_count: u64,
    /// A skid command other than (0, 0) has come.
    pub drove: bool,
    /// The latest finger angle.
    pub finger: Option<f32>,
    /// The latest wrist angle.
    pub wrist: Option<f32>,
}

/// The inboxes of every rover, shared with the subscribers' threads.
pub type Inboxes = Arc<Mutex<Vec<Inbox>>>;

/// A rover's publishers.
pub struct RoverPublishers {
    pub(super) filtered: Publisher<nav_msgs::Odometry>,
    pub(super) ekf: Publisher<nav_msgs::Odometry>,
    pub(super) wheels: Publisher<nav_msgs::Odometry>,
    pub(super) truth: Publisher<nav_msgs::Odometry>,
    pub(super) sonars: [Publisher<sensor_msgs::Range>; 3],
    pub(super) imu: Publisher<sensor_msgs::Imu>,
    pub(super) image: Publisher<sensor_msgs::Image>,
    pub(super) info: Publisher<sensor_msgs::CameraInfo>,
    pub(super) targets: Publisher<apriltags_ros::AprilTagDetectionArray>,
    _mode: Option<Publisher<std_msgs::UInt8>>,
}

/// The sonars' topic names, left to right, as the model names them.
pub const SONAR_TOPICS: [&str; 3] = ["sonarLeft", "sonarCenter", "sonarRight"];

/// The node registered with one master.
pub struct Session {
    pub(super) ros: Ros,
    pub(super) rovers: Vec<RoverPublishers>,
    /// `/clock`, unless on the wall clock.
    pub(super) clock: Option<Publisher<rosgraph_msgs::Clock>>,
    pub(super) tf: Publisher<tf2_msgs::TFMessage>,
    pub(super) tf_static: Publisher<tf2_msgs::TFMessage>,
    pub(super) score: Publisher<std_msgs::String>,
    _subscribers: Vec<Subscriber>,
}

fn ros_error(e: impl std::fmt::Display) -> Error {
    Error::Ros(e.to_string())
}

fn publisher<T: Message>(ros: &Ros, topic: &str, queue: usize) -> Result<Publisher<T>> {
    ros.publish(topic, queue).map_err(ros_error)
}

impl Session {
    /// Registers the node: sets `/use_sim_time` (unless `wall_time`), advertises every topic,
    /// subscribes to every rover's commands, and latches `/NAME/mode` = 2 when `auto`.
    pub fn connect(
        rovers: &[String],
        inboxes: &Inboxes,
        auto: bool,
        wall_time: bool,
    ) -> Result<Self> {
        let ros = Ros::new(SIM_NODE_NAME).map_err(ros_error)?;
        if let Some(p) = ros.param("/use_sim_time") {
            p.set(&!wall_time).map_err(ros_error)?;
        }
        let mut pubs = Vec::new();
        let mut subs = Vec::new();
        for (i, name) in rovers.iter().enumerate() {
            let t = |s: &str| format!("/{name}/{s}");
            let mode = if auto {
                let mut m: Publisher<std_msgs::UInt8> = publisher(&ros, &t("mode"), 1)?;
                m.set_latching(true);
                m.send(std_msgs::UInt8 { data: 2 }).map_err(ros_error)?;
                Some(m)
            } else {
                None
            };
            pubs.push(RoverPublishers {
                filtered: publisher(&ros, &t("odom/filtered"), 10)?,
                ekf: publisher(&ros, &t("odom/ekf"), 10)?,
                wheels: publisher(&ros, &t("odom"), 10)?,
                truth: publisher(&ros, &t("ground_truth"), 10)?,
                sonars: [
                    publisher(&ros, &t(SONAR_TOPICS[0]), 10)?,
                    publisher(&ros, &t(SONAR_TOPICS[1]), 10)?,
                    publisher(&ros, &t(SONAR_TOPICS[2]), 10)?,
                ],
                imu: publisher(&ros, &t("imu"), 10)?,
                image: publisher(&ros, &t("camera/image"), 2)?,
                info: publisher(&ros, &t("camera/info"), 2)?,
                targets: publisher(&ros, &t("targets"), 10)?,
                _mode: mode,
            });
            let b = Arc::clone(inboxes);
            subs.push(
                ros.subscribe(&t("driveControl"), 10, move |m: swarmie_msgs::Skid| {
                    let mut b = b.lock().unwrap_or_else(|e| e.into_inner());
                    b[i].drive = Some((m.left, m.right));
                    b[i].drive_count += 1;
                    b[i].drove |= m.left != 0.0 || m.right != 0.0;
                })
                .map_err(ros_error)?,
            );
            let b = Arc::clone(inboxes);
            subs.push(
                ros.subscribe(&t("fingerAngle/cmd"), 10, move |m: std_msgs::Float32| {
                    b.lock().unwrap_or_else(|e| e.into_inner())[i].finger = Some(m.data);
                })
                .map_err(ros_error)?,
            );
            let b = Arc::clone(inboxes);
            subs.push(
                ros.subscribe(&t("wristAngle/cmd"), 10, move |m: std_msgs::Float32| {
                    b.lock().unwrap_or_else(|e| e.into_inner())[i].wrist = Some(m.data);
                })
                .map_err(ros_error)?,
            );
        }
        let mut tf_static: Publisher<tf2_msgs::TFMessage> = publisher(&ros, "/tf_static", 10)?;
        tf_static.set_latching(true);
        let mut score: Publisher<std_msgs::String> = publisher(&ros, "/collectionZone/score", 1)?;
        score.set_latching(true);
        Ok(Session {
            clock: if wall_time {
                None
            } else {
                Some(publisher(&ros, "/clock", 10)?)
            },
            tf: publisher(&ros, "/tf", 100)?,
            tf_static,
            score,
            ros,
            rovers: pubs,
            _subscribers: subs,
        })
    }

    /// `Err(why)` when the master does not answer, or answers without knowing this node (it was
    /// restarted).
    pub fn master_ok(&self) -> std::result::Result<(), String> {
        crate::node::master_knows(&self.ros)
    }
}

/// Why a step's publishing stopped.
pub enum StepError {
    /// The master went away (or a send failed): connect again.
    Lost(String),
    /// Anything else: the run stops with it.
    Fatal(Error),
}

impl From<Error> for StepError {
    fn from(e: Error) -> Self {
        StepError::Fatal(e)
    }
}

/// Sends `msg` on `publisher`, and records it on `topic` at `stamp` where recording; a failed
/// send is the master's or the network's, and ends the session.
pub fn send<T: Message>(
    publisher: &Publisher<T>,
    topic: &str,
    stamp: Time,
    msg: T,
    recording: &mut Option<Recording>,
) -> std::result::Result<(), StepError> {
    if let Some(r) = recording.as_mut() {
        r.ros_message(topic, stamp, &msg)?;
    }
    publisher
        .send(msg)
        .map_err(|e| StepError::Lost(format!("publishing {topic} failed: {e}")))
}
