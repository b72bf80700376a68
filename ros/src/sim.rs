//! `swarmcam sim`: the Swarmathon simulator without Gazebo. swarmcam owns the world
//! ([`swarmcam_sim_bridge::world`]: walls, cubes, rovers' drive, sonars, grippers, the
//! collection zone) and time; ROS 1 clients (the base code's `behaviours` nodes) drive its
//! rovers by `driveControl`, `fingerAngle/cmd` and `wristAngle/cmd`, and get what Gazebo, its
//! plugins, `sbridge` and robot_localization gave them: odometry in `NAME/odom` and
//! `NAME/map`, the ground truth, `/tf`, the sonars, the IMU, the camera's images and the
//! detection core's targets, `/collectionZone/score` and `/clock`.
//!
//! The world steps at [`STEP_S`]; `/clock` and `/tf` go out every step, odometry and the IMU at
//! [`ODOMETRY_HZ`], the sonars at their 5 Hz (one stamp for the three), each camera at its
//! rate. With a real-time factor the steps are paced to the wall clock; with `max` they run as
//! fast as the world and the cameras go, without waiting for the clients: what a client sent
//! during a step drives the steps after it. A client that cannot keep up sees `/clock` jump
//! between its callbacks (its timers fire late, or once for several periods), its commands act
//! late and for longer, and where none come for a simulated second the watchdog stops its rover.
//! Until every rover has sent a drive command other than (0, 0), `max` and factors over 1 keep to
//! real time: the base code's 30 s start delay is on the wall clock, and would otherwise pass as
//! many simulated minutes.

mod camera;
mod config;
mod messages;
mod session;
mod summary;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use glam::DVec2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rosrust::Time;
use swarmcam_core::scene::HOME_TAG_ID;
use swarmcam_core::Scene;
use swarmcam_sim_bridge::world::sonar::SONAR_HZ;
use swarmcam_sim_bridge::world::swarm::{Swarm, SwarmConfig};

pub use camera::NEAR_M;
pub use config::{Pace, SimConfig, Targets, MAX_ROVERS};
pub use session::{SIM_NODE_NAME, SONAR_TOPICS};
pub use summary::{RoverSummary, SimSummary, TrackPoint};

use crate::convert::{self, time_from_secs};
use crate::msgs::tf2_msgs;
use crate::node::{frame_seed, master_uri, sleep_unless_stopped, WARN_EVERY};
use crate::record::Recording;
use crate::Result;
use camera::Eyes;
use session::{send, Inbox, Inboxes, Session, StepError};
use summary::Counts;

/// The world's step, simulated seconds.
pub const STEP_S: f64 = 0.01;
/// Odometry and IMU messages a second (the skid-steer plugin's and the filters' rate).
pub const ODOMETRY_HZ: f64 = 10.0;
/// Simulated seconds between two points of a rover's track in the summary.
pub const TRACK_S: f64 = 10.0;
/// The state of a run, across the sessions with masters.
struct Run {
    swarm: Swarm,
    counts: Vec<Counts>,
    inboxes: Inboxes,
    eyes: Eyes,
    base: Scene,
    recording: Option<Recording>,
    rng: ChaCha8Rng,
    warned: Vec<Option<Instant>>,
    next_camera: Vec<f64>,
    frame_seq: u32,
    score_over_time: Vec<(f64, usize)>,
    tracks: Vec<Vec<TrackPoint>>,
    last_accel: Vec<(f64, f64)>,
    sessions: u64,
    /// With `max`: when every rover had sent a first command (wall, simulated s).
    free_since: Option<(Instant, f64)>,
}

/// Runs the simulator until `cfg.minutes` of simulated time have passed or `stop` is set;
/// connects (retrying every second while the master is away; the world waits meanwhile).
pub fn run(cfg: &SimConfig, stop: &AtomicBool) -> Result<SimSummary> {
    cfg.check()?;
    let starts = swarmcam_core::scene::rover_start_poses(cfg.rovers.len());
    let cubes: Vec<DVec2> = cfg.scene.cubes.iter().map(|c| c.position_m).collect();
    let swarm = Swarm::new(&SwarmConfig {
        arena_m: cfg.arena_m(),
        cubes,
        starts: starts.clone(),
        odometry: cfg.odometry,
        home_m: cfg.scene.home_m,
        seed: cfg.seed,
    });
    let mut base = cfg.scene.clone();
    base.cubes.clear();
    base.rovers.clear();
    let eyes = match cfg.targets {
        Targets::Camera => Eyes::rendered(&cfg.camera, cfg.adapter.as_deref())?,
        Targets::Model => Eyes::model(&cfg.camera)?,
    };
    let n = cfg.rovers.len();
    let recording = cfg.record.as_deref().map(Recording::create).transpose()?;
    let mut run = Run {
        swarm,
        counts: vec![Counts::default(); n],
        inboxes: Arc::new(Mutex::new(vec![Inbox::default(); n])),
        eyes,
        base,
        recording,
        rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5157_4D43),
        warned: vec![None; n],
        next_camera: vec![0.0; n],
        frame_seq: 0,
        score_over_time: Vec::new(),
        tracks: vec![Vec::new(); n],
        last_accel: vec![(0.0, 0.0); n],
        sessions: 0,
        free_since: None,
    };
    let wall = Instant::now();
    let mut said_unreachable = false;
    while !stop.load(Ordering::SeqCst) && !run.done(cfg) {
        let session = match Session::connect(
            &cfg.rovers,
            &run.inboxes,
            cfg.auto_mode,
            cfg.wall_time,
        ) {
            Ok(s) => s,
            Err(e) => {
                if !said_unreachable {
                    eprintln!(
                        "swarmcam sim: cannot reach the ROS master at {} ({e}); trying again every second (set ROS_MASTER_URI to another master)",
                        master_uri()
                    );
                    said_unreachable = true;
                }
                sleep_unless_stopped(Duration::from_secs(1), stop);
                continue;
            }
        };
        said_unreachable = false;
        run.sessions += 1;
        eprintln!(
            "swarmcam sim: node {} on {}: {} rover(s), {} cubes, {}{}",
            session.ros.name(),
            master_uri(),
            n,
            run.swarm.cubes.len(),
            match cfg.pace {
                Pace::Factor(x) => format!("{x}x real time"),
                Pace::Max => "as fast as it goes".into(),
            },
            if cfg.wall_time {
                ", wall-clock stamps"
            } else {
                ", /clock"
            }
        );
        match run.serve(cfg, &session, stop) {
            Ok(()) => break,
            Err(StepError::Lost(why)) => eprintln!(
                "swarmcam sim: lost the ROS master at {}: {why}; the world waits; trying again every second",
                master_uri()
            ),
            Err(StepError::Fatal(e)) => return Err(e),
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    run.keep_track();
    let mut summary = SimSummary::of(&run.swarm, &cfg.rovers, &starts, &run.counts);
    summary.score_over_time = run.score_over_time;
    for (rover, track) in summary.rovers.iter_mut().zip(run.tracks) {
        rover.track = track;
    }
    summary.wall_s = wall_s;
    summary.real_time_factor = run.swarm.t_s / wall_s.max(1e-9);
    summary.sessions = run.sessions;
    summary.free_running_factor = run
        .free_since
        .map(|(w, t)| (run.swarm.t_s - t) / w.elapsed().as_secs_f64().max(1e-9));
    if let Some(r) = run.recording.take() {
        summary.recording = Some(r.finish()?.display().to_string());
    }
    Ok(summary)
}

/// Steps between two ticks of a thing at `hz`.
pub(crate) fn every(hz: f64) -> u64 {
    (1.0 / (hz * STEP_S)).round().max(1.0) as u64
}

impl Run {
    fn done(&self, cfg: &SimConfig) -> bool {
        self.swarm.t_s + STEP_S / 2.0 >= cfg.minutes * 60.0
    }

    fn stamp(&self, cfg: &SimConfig, session: &Session) -> Time {
        if cfg.wall_time {
            session.ros.now()
        } else {
            time_from_secs(self.swarm.t_s)
        }
    }

    /// Steps the world, publishing, until done, stopped (both `Ok`) or the master is lost.
    fn serve(
        &mut self,
        cfg: &SimConfig,
        session: &Session,
        stop: &AtomicBool,
    ) -> Result<(), StepError> {
        self.publish_static(cfg, session)?;
        let mut paced_from = (Instant::now(), self.swarm.t_s);
        let mut checked = Instant::now();
        let (odom_every, sonar_every) = (every(ODOMETRY_HZ), every(SONAR_HZ));
        let mut free_running = false;
        while !self.done(cfg) {
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            if checked.elapsed() >= Duration::from_secs(1) {
                checked = Instant::now();
                session.master_ok().map_err(StepError::Lost)?;
            }
            let step = (self.swarm.t_s / STEP_S).round() as u64;
            let faster =
                matches!(cfg.pace, Pace::Max) || matches!(cfg.pace, Pace::Factor(x) if x > 1.0);
            if faster && !free_running && self.all_driving() {
                free_running = true;
                paced_from = (Instant::now(), self.swarm.t_s);
                self.free_since
                    .get_or_insert((Instant::now(), self.swarm.t_s));
            }
            if step % every(1.0 / TRACK_S) == 0 {
                self.keep_track();
            }
            self.take_commands(cfg);
            self.swarm.step(STEP_S);
            let stamp = self.stamp(cfg, session);
            let step = step + 1;
            if let Some(clock) = &session.clock {
                send(
                    clock,
                    "/clock",
                    stamp,
                    messages::clock(stamp),
                    &mut self.recording,
                )?;
            }
            self.publish_transforms(cfg, session, stamp)?;
            if step % odom_every == 0 {
                self.publish_odometry(cfg, session, stamp)?;
            }
            if step % sonar_every == 0 {
                self.publish_sonars(cfg, session, stamp)?;
            }
            self.publish_cameras(cfg, session, stamp)?;
            self.publish_score(session, stamp, step % every(1.0) == 0)?;
            let factor = match cfg.pace {
                Pace::Factor(x) if x > 1.0 && !free_running => Some(1.0),
                Pace::Factor(x) => Some(x),
                Pace::Max if !free_running => Some(1.0),
                Pace::Max => None,
            };
            if let Some(x) = factor {
                let (wall0, sim0) = paced_from;
                let due = wall0 + Duration::from_secs_f64((self.swarm.t_s - sim0) / x);
                let now = Instant::now();
                if due > now {
                    sleep_unless_stopped(due - now, stop);
                } else if now - due > Duration::from_secs(1) {
                    // Behind by more than a second: pace from here rather than burst.
                    paced_from = (now, self.swarm.t_s);
                }
            } else {
                paced_from = (Instant::now(), self.swarm.t_s);
            }
        }
        Ok(())
    }

    /// Every rover has been sent a drive command other than (0, 0).
    fn all_driving(&self) -> bool {
        let b = self.inboxes.lock().unwrap_or_else(|e| e.into_inner());
        b.iter().all(|x| x.drove)
    }

    /// The commands the subscribers took, into the world; bad ones refused with a warning (one
    /// a rover every [`WARN_EVERY`]), and the rover stops.
    fn take_commands(&mut self, cfg: &SimConfig) {
        let taken: Vec<Inbox> = {
            let mut b = self.inboxes.lock().unwrap_or_else(|e| e.into_inner());
            b.iter_mut()
                .map(|x| {
                    let out = x.clone();
                    x.drive = None;
                    x.finger = None;
                    x.wrist = None;
                    out
                })
                .collect()
        };
        for (i, inbox) in taken.into_iter().enumerate() {
            let mut refused = Vec::new();
            if let Some((l, r)) = inbox.drive {
                self.counts[i].drive_commands = inbox.drive_count;
                if let Err(e) = self.swarm.command_drive(i, l, r) {
                    refused.push(e);
                }
            }
            if let Some(f) = inbox.finger {
                if let Err(e) = self.swarm.command_finger(i, f) {
                    refused.push(e);
                }
            }
            if let Some(w) = inbox.wrist {
                if let Err(e) = self.swarm.command_wrist(i, w) {
                    refused.push(e);
                }
            }
            for e in refused {
                self.counts[i].refused_commands += 1;
                if self.warned[i].is_none_or(|t| t.elapsed() >= WARN_EVERY) {
                    self.warned[i] = Some(Instant::now());
                    eprintln!(
                        "swarmcam sim: refused a command of {}: {e}; the rover stops ({} refused so far; one warning every {} s at most)",
                        cfg.rovers[i],
                        self.counts[i].refused_commands,
                        WARN_EVERY.as_secs()
                    );
                }
            }
        }
    }

    fn publish_static(&mut self, cfg: &SimConfig, session: &Session) -> Result<(), StepError> {
        let stamp = self.stamp(cfg, session);
        let mut transforms = Vec::new();
        for rover in &cfg.rovers {
            transforms.extend(messages::sonar_mounts(rover));
            transforms.extend(convert::camera_transform(&cfg.camera, rover, stamp).transforms);
        }
        let msg = tf2_msgs::TFMessage { transforms };
        send(
            &session.tf_static,
            "/tf_static",
            stamp,
            msg,
            &mut self.recording,
        )?;
        self.publish_score(session, stamp, true)
    }

    fn publish_transforms(
        &mut self,
        cfg: &SimConfig,
        session: &Session,
        stamp: Time,
    ) -> Result<(), StepError> {
        let mut transforms = Vec::new();
        for (name, r) in cfg.rovers.iter().zip(&self.swarm.rovers) {
            let (map, odom, base) = (
                messages::frame(name, "map"),
                messages::frame(name, "odom"),
                messages::frame(name, "base_link"),
            );
            transforms.push(messages::transform(
                &map,
                &odom,
                stamp,
                &r.odometry.map_to_odom(),
                0.0,
            ));
            transforms.push(messages::transform(
                &odom,
                &base,
                stamp,
                &r.odometry.filtered,
                0.0,
            ));
        }
        send(
            &session.tf,
            "/tf",
            stamp,
            tf2_msgs::TFMessage { transforms },
            &mut self.recording,
        )
    }

    fn publish_odometry(
        &mut self,
        cfg: &SimConfig,
        session: &Session,
        stamp: Time,
    ) -> Result<(), StepError> {
        let dt = 1.0 / ODOMETRY_HZ;
        for (i, name) in cfg.rovers.iter().enumerate() {
            let r = &self.swarm.rovers[i];
            let p = &session.rovers[i];
            let t = |s: &str| format!("/{name}/{s}");
            let (map, odom) = (messages::frame(name, "map"), messages::frame(name, "odom"));
            let o = &r.odometry;
            let msgs = [
                (
                    &p.filtered,
                    t("odom/filtered"),
                    messages::odometry(name, &odom, stamp, &o.filtered, r.twist),
                ),
                (
                    &p.ekf,
                    t("odom/ekf"),
                    messages::odometry(name, &map, stamp, &o.map, r.twist),
                ),
                (
                    &p.wheels,
                    t("odom"),
                    messages::odometry(name, &odom, stamp, &o.wheels, r.twist),
                ),
                (
                    &p.truth,
                    t("ground_truth"),
                    messages::odometry(name, "world", stamp, &r.pose, r.twist),
                ),
            ];
            for (publisher, topic, msg) in msgs {
                send(publisher, &topic, stamp, msg, &mut self.recording)?;
            }
            let (v_before, _) = self.last_accel[i];
            let accel = (r.twist.0 - v_before) / dt;
            self.last_accel[i] = (r.twist.0, accel);
            let imu = messages::imu(name, stamp, r, accel);
            send(&p.imu, &t("imu"), stamp, imu, &mut self.recording)?;
        }
        Ok(())
    }

    fn publish_sonars(
        &mut self,
        cfg: &SimConfig,
        session: &Session,
        stamp: Time,
    ) -> Result<(), StepError> {
        for (i, name) in cfg.rovers.iter().enumerate() {
            let ranges = self.swarm.sonars(i);
            for k in 0..3 {
                let msg = messages::range(name, messages::SONAR_LINKS[k], stamp, ranges[k]);
                let topic = format!("/{name}/{}", SONAR_TOPICS[k]);
                send(
                    &session.rovers[i].sonars[k],
                    &topic,
                    stamp,
                    msg,
                    &mut self.recording,
                )?;
            }
        }
        Ok(())
    }

    fn publish_cameras(
        &mut self,
        cfg: &SimConfig,
        session: &Session,
        stamp: Time,
    ) -> Result<(), StepError> {
        let n = cfg.rovers.len();
        for i in 0..n {
            if self.swarm.t_s + 1e-9 < self.next_camera[i] {
                continue;
            }
            self.next_camera[i] += 1.0 / cfg.camera_rate_hz;
            self.frame_seq = self.frame_seq.wrapping_add(u32::from(i == 0)).max(1);
            let seed = frame_seed(cfg.spec.seed, self.frame_seq, n, i);
            let sight = self
                .eyes
                .look(
                    &self.base,
                    &cfg.camera,
                    &self.swarm,
                    i,
                    &cfg.spec,
                    seed,
                    &mut self.rng,
                )
                .map_err(StepError::Fatal)?;
            let name = &cfg.rovers[i];
            let header = convert::header(self.frame_seq, stamp, &convert::camera_frame_id(name));
            let p = &session.rovers[i];
            let t = |s: &str| format!("/{name}/{s}");
            let (found, poses): (Vec<_>, Vec<_>) = sight.tags.into_iter().unzip();
            self.counts[i].target_messages += 1;
            let c = &mut self.counts[i];
            c.targets += found.len() as u64;
            let home = found.iter().filter(|d| d.id == HOME_TAG_ID).count() as u64;
            c.home_tag_frames += u64::from(home > 0);
            c.most_home_tags = c.most_home_tags.max(home);
            let targets = convert::targets_msg(&found, &poses, &header);
            send(
                &p.targets,
                &t("targets"),
                stamp,
                targets,
                &mut self.recording,
            )?;
            if let Some(frame) = sight.frame {
                self.counts[i].frames += 1;
                let info = convert::camera_info_msg(&cfg.camera, header.clone());
                send(&p.info, &t("camera/info"), stamp, info, &mut self.recording)?;
                let image = convert::image_msg(frame.width, frame.height, frame.rgb, header);
                send(
                    &p.image,
                    &t("camera/image"),
                    stamp,
                    image,
                    &mut self.recording,
                )?;
            }
        }
        Ok(())
    }

    /// Each rover's true position now, to the centimetre, on its track (once a moment: a
    /// session that resumes after a lost master does not repeat it).
    fn keep_track(&mut self) {
        let cm = |v: f64| (v * 100.0).round() / 100.0;
        let t = cm(self.swarm.t_s);
        for (track, r) in self.tracks.iter_mut().zip(&self.swarm.rovers) {
            if track.last().is_none_or(|p| p.0 < t) {
                track.push((t, cm(r.pose.x_m), cm(r.pose.y_m)));
            }
        }
    }

    fn publish_score(
        &mut self,
        session: &Session,
        stamp: Time,
        second: bool,
    ) -> Result<(), StepError> {
        let score = self.swarm.score();
        let changed = self.score_over_time.last().is_none_or(|&(_, s)| s != score);
        if changed {
            self.score_over_time.push((self.swarm.t_s, score));
        }
        if changed || second {
            send(
                &session.score,
                "/collectionZone/score",
                stamp,
                messages::score(score),
                &mut self.recording,
            )?;
        }
        Ok(())
    }
}
