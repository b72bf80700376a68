//! What a `swarmcam sim` run did: per rover, and for the run (`--summary FILE.json`, and the
//! closing line).

use serde::Serialize;
use swarmcam_core::Pose2;
use swarmcam_sim_bridge::world::swarm::{Release, RoverTally, Swarm};

/// One rover's part.
#[derive(Clone, Debug, Serialize)]
pub struct RoverSummary {
    /// Its ROS name.
    pub name: String,
    /// Where it started.
    pub start_pose: Pose2,
    /// Where it ended.
    pub final_pose: Pose2,
    /// What the world saw it do: distance, gripper seconds, pick-ups, collisions.
    #[serde(flatten)]
    pub tally: RoverTally,
    /// What the node counted for it: frames, targets, commands.
    #[serde(flatten)]
    pub counts: Counts,
    /// Where it was every [`TRACK_S`](super::TRACK_S) simulated seconds from the start, to the
    /// centimetre: `[simulated s, x m, y m]`.
    pub track: Vec<TrackPoint>,
    /// Every cube it let go: when, where the cube came to rest, how long it was held, whether
    /// on the zone.
    pub releases: Vec<Release>,
}

/// A point of a rover's track: simulated seconds, and its true x and y in metres.
pub type TrackPoint = (f64, f64, f64);

/// The whole run.
#[derive(Clone, Debug, Serialize)]
pub struct SimSummary {
    /// The rovers.
    pub rovers: Vec<RoverSummary>,
    /// Cubes in the arena.
    pub cubes: usize,
    /// Cubes on the collection zone at the end.
    pub score: usize,
    /// `[simulated s, cubes on the zone]`, each time the count changed (and at 0).
    pub score_over_time: Vec<(f64, usize)>,
    /// Simulated seconds run.
    pub simulated_s: f64,
    /// Wall seconds run.
    pub wall_s: f64,
    /// Simulated over wall seconds.
    pub real_time_factor: f64,
    /// With `--real-time-factor max` or over 1: simulated over wall seconds from the moment every
    /// rover had driven (before it, the run keeps to real time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub free_running_factor: Option<f64>,
    /// The process's peak resident memory, MB (Linux's VmHWM).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_memory_mb: Option<f64>,
    /// Times the node registered with a master (1 + the master's restarts).
    pub sessions: u64,
    /// Where the run was recorded, if it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
}

/// Counts the node keeps for a rover besides the world's.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Counts {
    /// Camera frames rendered for it.
    pub frames: u64,
    /// Target messages published for it.
    pub target_messages: u64,
    /// Tag detections those carried (cubes' and home's).
    pub targets: u64,
    /// Target messages with a home tag (id 256) in them.
    pub home_tag_frames: u64,
    /// The most home tags one target message carried (the base code's drop-off takes more than
    /// 8 in a frame for being inside the collection zone).
    pub most_home_tags: u64,
    /// Drive commands taken.
    pub drive_commands: u64,
    /// Commands refused (not finite numbers).
    pub refused_commands: u64,
}

impl SimSummary {
    /// The summary of `swarm` after a run, with the node's `counts` for `names` (which started at
    /// `starts`).
    pub fn of(swarm: &Swarm, names: &[String], starts: &[Pose2], counts: &[Counts]) -> Self {
        let rovers = names
            .iter()
            .zip(&swarm.rovers)
            .zip(counts)
            .zip(starts)
            .map(|(((name, r), c), start)| RoverSummary {
                name: name.clone(),
                start_pose: *start,
                final_pose: Pose2 {
                    heading_rad: swarmcam_core::frames::wrap_angle(r.pose.heading_rad),
                    ..r.pose
                },
                tally: r.tally,
                counts: *c,
                track: Vec::new(),
                releases: r.releases.clone(),
            })
            .collect();
        SimSummary {
            rovers,
            cubes: swarm.cubes.len(),
            score: swarm.score(),
            score_over_time: Vec::new(),
            simulated_s: swarm.t_s,
            wall_s: 0.0,
            real_time_factor: 0.0,
            free_running_factor: None,
            peak_memory_mb: peak_memory_mb(),
            sessions: 0,
            recording: None,
        }
    }

    /// The closing line: what the swarm did and how fast.
    pub fn line(&self) -> String {
        let sum = |f: fn(&RoverSummary) -> u64| self.rovers.iter().map(f).sum::<u64>();
        let distance: f64 = self.rovers.iter().map(|r| r.tally.distance_m).sum();
        format!(
            "sim: {:.1} simulated s in {:.1} wall s ({:.2}x real time{}); {} rover(s) drove {:.1} m; \
             {} pick-up(s) tried, {} cube(s) lifted, {} delivered; score {} of {}; collisions: {} wall, {} rover, {} cube; \
             {} frame(s), {} target message(s)",
            self.simulated_s,
            self.wall_s,
            self.real_time_factor,
            self.free_running_factor
                .map(|x| format!(", {x:.2}x once every rover drove"))
                .unwrap_or_default(),
            self.rovers.len(),
            distance,
            sum(|r| r.tally.pickups_tried),
            sum(|r| r.tally.cubes_lifted),
            sum(|r| r.tally.delivered),
            self.score,
            self.cubes,
            sum(|r| r.tally.wall_collisions),
            sum(|r| r.tally.rover_collisions),
            sum(|r| r.tally.cube_collisions),
            sum(|r| r.counts.frames),
            sum(|r| r.counts.target_messages),
        )
    }
}

/// The process's peak resident memory (VmHWM in /proc/self/status), MB; `None` off Linux.
pub fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
