//! Swarm trials: rovers search an arena for resource cubes, pick each up when they reach it,
//! carry it home and drop it on the home plate, as in the Swarmathon. Two searches: the base
//! code's random walk, and the report's node-weighted search. Detection comes from a
//! [`Camera`]: by default a visibility model taken from the rendered camera ([`VisibilityModel`]:
//! the measured trapezoid of visible ground, occlusion by nearer cubes, and the chance the
//! detection core reads a tag as a turn smears it), or the renderer and detector themselves in
//! the loop.
//!
//! Headings come from a simulated magnetometer: ideal, raw (a hard-iron offset and noise), or
//! calibrated as the report did (a full turn on the spot, the offset taken as the midpoint of
//! each axis's minimum and maximum). Rovers dead-reckon their position from wheel odometry
//! and that heading, so heading errors become position and tag-map errors; the home plate's
//! tags put a rover's estimate right again when it is home.

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use swarmcam_core::frames::{standard_normal, wrap_angle};
use swarmcam_core::layout::{layout, Distribution};
use swarmcam_core::scene::{rover_start_poses, HOME_SIZE_M};
use swarmcam_core::Pose2;

use crate::kinematics::DiffDrive;
use crate::{BoxError, Error, Result};

pub mod base_code;
mod visibility;
pub use visibility::*;

/// Simulation step.
pub const STEP_S: f64 = 0.1;
/// Camera frames a second the rovers process (the base code's detection rate, about 5 Hz).
pub const CAMERA_HZ: f64 = 5.0;
/// Cruise speed: the base code's search speed.
pub const CRUISE_MPS: f64 = 0.25;
/// Turn rate when turning towards a goal: the base code turns at about 60 deg/s.
pub const TURN_RADPS: f64 = 1.05;
/// A cube is picked up when the gripper (0.214 m ahead of the base link, `shared/REFERENCE.md`)
/// is this close to it.
pub const PICKUP_RADIUS_M: f64 = 0.08;
/// Where the gripper is.
pub const GRIPPER_AHEAD_M: f64 = 0.214;
/// A waypoint is reached within this: the base code's 0.15 m.
pub const WAYPOINT_RADIUS_M: f64 = 0.15;
/// The random walk's step and heading spread (base code).
pub const WALK_STEP_M: f64 = 0.5;
/// Sigma of the random walk's heading, radians (base code: 45 deg).
pub const WALK_SIGMA_RAD: f64 = std::f64::consts::FRAC_PI_4;
/// The weighted search splits quadrants until nodes are at most this wide (the report).
pub const MAX_NODE_M: f64 = 0.8;
/// Hard-iron offset of a raw magnetometer, as a fraction of the Earth field's horizontal part:
/// a rover's motors and battery typically shift it by a large fraction; 0.3 is taken here.
pub const HARD_IRON_FRACTION: f64 = 0.3;
/// Magnetometer noise, fraction of the field, per axis.
pub const MAGNETOMETER_NOISE: f64 = 0.01;

/// Which search the rovers run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Search {
    /// The base code's random walk.
    Random,
    /// The report's node-weighted search.
    Weighted,
}

/// How the rovers behave.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Behaviour {
    /// As the Swarmathon base code does ([`base_code`]): its pick-up with its timeouts and
    /// retries, its drop-off, its sonar obstacle avoidance, and the collisions that follow.
    #[default]
    BaseCode,
    /// Idealised rovers: a cube is picked up whenever the gripper reaches it, home is found at
    /// once, nothing is avoided and rovers pass through each other.
    Ideal,
}

/// Where headings come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Magnetometer {
    /// The true heading.
    Ideal,
    /// A magnetometer with its hard-iron offset and noise.
    Raw,
    /// The same, calibrated by a full turn at the start.
    Calibrated,
}

/// What a trial is.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialConfig {
    /// Rovers.
    pub robots: usize,
    /// Simulated minutes.
    pub minutes: f64,
    /// Search.
    pub search: Search,
    /// Layout.
    pub distribution: Distribution,
    /// Seed of the layout, the searches and the detection draws.
    pub seed: u64,
    /// Arena side.
    pub arena_m: f64,
    /// Heading source.
    pub magnetometer: Magnetometer,
    /// How the rovers behave.
    pub behaviour: Behaviour,
    /// Base-code rovers slow down and stop turning while searching for the next frames after
    /// one with a tag candidate and no tag read (the report's proposal; needs a camera that
    /// looks for candidates, [`Camera::candidates`]).
    pub slow_on_blob: bool,
    /// With [`TrialConfig::slow_on_blob`]: after a slow-down ends, candidates are ignored this
    /// long (seconds): a candidate still unread at the slow speed is not blur. 0 slows down
    /// again on the next such frame (the first try, which kept rovers near piles slowed for
    /// minutes).
    pub slow_cooldown_s: f64,
}

/// The default of [`TrialConfig::slow_cooldown_s`] (`trial --slow-cooldown-s`).
pub const DEFAULT_SLOW_COOLDOWN_S: f64 = 2.0;

/// What a trial did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Cubes dropped on the home plate.
    pub tags_retrieved: usize,
    /// Distinct cubes some rover's camera read.
    pub tags_detected: usize,
    /// Cubes in the arena at the start.
    pub cubes: usize,
    /// Mean distance between where rovers believed they were and where they were, metres.
    pub mean_position_error_m: f64,
    /// Mean distance between where a cube was mapped and where it was, metres.
    pub mean_map_error_m: f64,
    /// The magnetometer's heading error after calibration (or raw), RMS degrees.
    pub heading_error_rms_deg: f64,
    /// Times a rover locked on a cube and drove in to grasp it (base code; the ideal rovers
    /// count each cube they take).
    #[serde(default)]
    pub pickup_attempts: usize,
    /// Cubes picked up.
    #[serde(default)]
    pub pickups: usize,
    /// Times the base code took a cube for held that was not (its centre sonar blocked by
    /// something else).
    #[serde(default)]
    pub false_holds: usize,
    /// Times a rover ran into another (base code; the ideal rovers pass through each other).
    #[serde(default)]
    pub collisions: usize,
    /// Cubes carried home but dropped off the plate (back in the arena).
    #[serde(default)]
    pub dropped_outside_home: usize,
    /// Rover-seconds spent on each activity (base code; summed over the rovers).
    #[serde(default)]
    pub activity_s: Activity,
    /// With [`TrialConfig::slow_on_blob`]: the slow-downs begun, the camera frames with a tag
    /// candidate and no tag read, and rover-seconds driven slowed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slow_down: Option<SlowDown>,
}

/// What slowing down on tag candidates did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SlowDown {
    /// Slow-downs begun: frames with a candidate and no tag read, outside a slow-down and its
    /// cooldown.
    pub triggers: usize,
    /// Camera frames (while searching) with a candidate and no tag read, triggering or not.
    #[serde(default)]
    pub candidate_frames: usize,
    /// Rover-seconds the search drove slowed.
    pub slowed_s: f64,
}

/// Rover-seconds by what the base code's logic had the rover do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Activity {
    /// Standing still before the start (the base code's start delay).
    pub waiting: f64,
    /// Driving the search's waypoints.
    pub searching: f64,
    /// The pick-up controller driving: approach, grasp, back off, retry.
    pub picking_up: f64,
    /// Avoiding an obstacle (sonar) or the home plate.
    pub avoiding: f64,
    /// Carrying a cube home, and looking for the home tags.
    pub homing: f64,
    /// Entering home, dropping and backing out.
    pub dropping: f64,
}

/// What a rover's camera frame may show besides the arena: the cubes still in it and the
/// other rovers.
#[derive(Clone, Copy, Debug)]
pub struct Around<'a> {
    /// The cubes still in the arena.
    pub cubes: &'a [DVec2],
    /// The other rovers' true poses.
    pub rovers: &'a [Pose2],
}

/// What rovers see: the ids of cubes read in one camera frame, with where the rover's camera
/// put them relative to itself (robot frame, x forward, y left).
pub trait Camera {
    /// The cubes the camera of rover `robot` reads at its true `pose`, moving with
    /// `speed_mps` and `turn_radps`, among what is `around` it. A camera that fails (a GPU or
    /// detector error) says so: the trial stops with it.
    fn see(
        &mut self,
        robot: usize,
        pose: &Pose2,
        speed_mps: f64,
        turn_radps: f64,
        around: Around<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<(usize, DVec2)>, BoxError>;

    /// Tag candidates (dark square blobs inside a light margin, `swarmcam_core::blob`) in the
    /// last frame [`Camera::see`] took, where this camera looks for them; `None` where it
    /// does not (the visibility model).
    fn candidates(&self) -> Option<usize> {
        None
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Task {
    /// Searching towards a goal (believed world position).
    Search(DVec2),
    /// Going for a seen cube (index into the arena's cubes), at its believed position.
    Fetch(usize, DVec2),
    /// Carrying a cube home.
    Home,
}

struct Rover {
    pose: Pose2,
    /// Where it believes it is (dead reckoning with the magnetometer's heading).
    believed: DVec2,
    task: Task,
    carrying: bool,
    rng: ChaCha8Rng,
    /// Node of the weighted search it is heading to.
    node: Option<usize>,
    region: (DVec2, DVec2),
    /// Hard-iron offset its heading sees, and the offset its calibration removes.
    hard_iron: DVec2,
    calibration: DVec2,
    /// The speed and turn rate it drove last step (what its camera's exposure sees).
    last_command: (f64, f64),
}

/// The magnetometer reading's heading (radians) for a true heading, with offset and noise.
fn magnetometer_heading(
    true_heading: f64,
    hard_iron: DVec2,
    calibration: DVec2,
    rng: &mut impl Rng,
) -> f64 {
    let field = DVec2::from_angle(true_heading);
    let noise = DVec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
        * (MAGNETOMETER_NOISE * 12f64.sqrt());
    let m = field + hard_iron + noise - calibration;
    m.y.atan2(m.x)
}

/// The report's calibration: turn a full circle on the spot, reading the magnetometer; the
/// offset is the midpoint of each axis's minimum and maximum.
pub fn calibrate(hard_iron: DVec2, samples: usize, rng: &mut impl Rng) -> DVec2 {
    let mut lo = DVec2::INFINITY;
    let mut hi = DVec2::NEG_INFINITY;
    for k in 0..samples {
        let h = std::f64::consts::TAU * k as f64 / samples as f64;
        let noise = DVec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
            * (MAGNETOMETER_NOISE * 12f64.sqrt());
        let m = DVec2::from_angle(h) + hard_iron + noise;
        lo = lo.min(m);
        hi = hi.max(m);
    }
    (lo + hi) / 2.0
}

/// The weighted search's nodes: the arena split into quadrants until they are at most
/// [`MAX_NODE_M`] wide; centres and weights.
struct Nodes {
    size_m: f64,
    n: usize,
    weights: Vec<f64>,
}

impl Nodes {
    fn new(arena_m: f64) -> Self {
        let mut n = 1;
        while arena_m / n as f64 > MAX_NODE_M {
            n *= 2;
        }
        Nodes {
            size_m: arena_m / n as f64,
            n,
            weights: vec![1.0; n * n],
        }
    }

    fn centre(&self, k: usize, arena_m: f64) -> DVec2 {
        let (i, j) = (k % self.n, k / self.n);
        DVec2::new(
            -arena_m / 2.0 + (i as f64 + 0.5) * self.size_m,
            -arena_m / 2.0 + (j as f64 + 0.5) * self.size_m,
        )
    }

    fn of(&self, p: DVec2, arena_m: f64) -> usize {
        let f = |v: f64| {
            (((v + arena_m / 2.0) / self.size_m).floor() as i64).clamp(0, self.n as i64 - 1)
                as usize
        };
        f(p.y) * self.n + f(p.x)
    }

    /// Tags seen at `p`: its node up by 1, its neighbours by 0.5.
    fn raise(&mut self, p: DVec2, arena_m: f64) {
        let k = self.of(p, arena_m);
        let (i, j) = ((k % self.n) as i64, (k / self.n) as i64);
        for dj in -1..=1 {
            for di in -1..=1 {
                let (a, b) = (i + di, j + dj);
                if a >= 0 && b >= 0 && (a as usize) < self.n && (b as usize) < self.n {
                    let w = if di == 0 && dj == 0 { 1.0 } else { 0.5 };
                    self.weights[b as usize * self.n + a as usize] += w;
                }
            }
        }
    }
}

/// Refuses a trial's settings out of range, naming the flag.
fn check(config: &TrialConfig) -> Result<()> {
    let invalid = |key: &str, value: f64, hint: &str| -> Error {
        swarmcam_core::Error::invalid("trial", key, value, hint).into()
    };
    if config.robots == 0 || config.robots > 64 {
        return Err(invalid("--robots", config.robots as f64, "use 1 to 64"));
    }
    if !(config.minutes.is_finite() && config.minutes > 0.0 && config.minutes <= 24.0 * 60.0) {
        return Err(invalid(
            "--minutes",
            config.minutes,
            "use more than 0 and at most 1440",
        ));
    }
    if !(config.arena_m.is_finite() && (3.0..=100.0).contains(&config.arena_m)) {
        return Err(invalid("--arena-m", config.arena_m, "use 3 to 100 m"));
    }
    if !(config.slow_cooldown_s.is_finite() && (0.0..=60.0).contains(&config.slow_cooldown_s)) {
        return Err(invalid(
            "--slow-cooldown-s",
            config.slow_cooldown_s,
            "use 0 to 60 seconds",
        ));
    }
    if config.slow_on_blob && config.behaviour == Behaviour::Ideal {
        return Err(swarmcam_core::Error::invalid(
            "trial",
            "--slow-on-blob",
            "with --behaviour ideal",
            "slowing down is a base-code rover's: drop --behaviour ideal",
        )
        .into());
    }
    Ok(())
}

/// The rovers at their start poses, each with its own random stream, magnetometer and sector.
fn start_rovers(config: &TrialConfig) -> Vec<Rover> {
    let starts = rover_start_poses(config.robots.max(3))[..config.robots].to_vec();
    starts
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
            rng.set_stream(i as u64 + 1);
            let hard_iron = match config.magnetometer {
                Magnetometer::Ideal => DVec2::ZERO,
                _ => {
                    DVec2::from_angle(rng.random_range(0.0..std::f64::consts::TAU))
                        * HARD_IRON_FRACTION
                }
            };
            let calibration = match config.magnetometer {
                Magnetometer::Calibrated => calibrate(hard_iron, 72, &mut rng),
                _ => DVec2::ZERO,
            };
            // Each rover searches its own sector of the arena around home.
            let a0 = std::f64::consts::TAU * i as f64 / config.robots as f64 + s.heading_rad;
            let region = (
                DVec2::from_angle(a0),
                DVec2::from_angle(a0 + std::f64::consts::TAU / config.robots as f64),
            );
            let first = s.position()
                + DVec2::from_angle(s.heading_rad + std::f64::consts::PI) * WALK_STEP_M;
            Rover {
                pose: *s,
                believed: s.position(),
                task: Task::Search(first),
                carrying: false,
                rng,
                node: None,
                region,
                hard_iron,
                calibration,
                last_command: (0.0, 0.0),
            }
        })
        .collect()
}

/// Whether `p` lies in a rover's sector `r` (between its two bounding directions,
/// counter-clockwise); with one rover the whole arena.
fn in_region(r: &(DVec2, DVec2), p: DVec2, robots: usize) -> bool {
    if robots == 1 {
        return true;
    }
    r.0.perp_dot(p) >= 0.0 && p.perp_dot(r.1) >= 0.0
}

/// A searching rover's next waypoint, on reaching `g`: the random walk's next step, or the
/// heaviest node near it in its sector (the node it leaves lowered, nothing found there).
fn next_waypoint(
    r: &mut Rover,
    g: DVec2,
    heading_est: f64,
    config: &TrialConfig,
    nodes: &mut Nodes,
    inside: f64,
) -> DVec2 {
    match config.search {
        Search::Random => {
            let mut n = g;
            for _ in 0..20 {
                let h = heading_est + standard_normal(&mut r.rng) * WALK_SIGMA_RAD;
                n = r.believed + DVec2::from_angle(h) * WALK_STEP_M;
                if n.abs().max_element() < inside {
                    break;
                }
                n = DVec2::ZERO;
            }
            n
        }
        Search::Weighted => {
            if let Some(k) = r.node.take() {
                // Visited: nothing found here lowers it.
                nodes.weights[k] *= 0.5;
            }
            let here = r.believed;
            let mut best: Option<(usize, f64)> = None;
            for k in 0..nodes.weights.len() {
                let c = nodes.centre(k, config.arena_m);
                if !in_region(&r.region, c, config.robots) || c.abs().max_element() > inside {
                    continue;
                }
                // Weight first, then nearness.
                let score = nodes.weights[k] - 0.05 * c.distance(here);
                if best.is_none_or(|b| score > b.1) {
                    best = Some((k, score));
                }
            }
            match best {
                Some((k, _)) => {
                    r.node = Some(k);
                    nodes.centre(k, config.arena_m)
                }
                None => DVec2::ZERO,
            }
        }
    }
}

/// A rover carrying a cube home: on the plate it drops it, the home tags put its estimate
/// right, and it goes back to searching (true: a cube retrieved); believing itself home but not
/// on the plate, it spirals out a little to look for the home tags.
fn carry_home(r: &mut Rover, config: &TrialConfig, nodes: &Nodes) -> bool {
    let home_half = HOME_SIZE_M / 2.0;
    let p = r.pose.position();
    if p.x.abs() < home_half && p.y.abs() < home_half {
        // On the plate: drop, and the home tags put its estimate right.
        r.carrying = false;
        r.believed = p;
        let back = match config.search {
            Search::Weighted => r.node.map(|k| nodes.centre(k, config.arena_m)).unwrap_or(p),
            Search::Random => p,
        };
        r.task = Task::Search(back);
        return true;
    }
    if r.believed.length() < 0.1 {
        // Believes it is home but is not: the home tags are not in view; spiral
        // out a little and look for them.
        r.task = Task::Search(
            r.believed + DVec2::from_angle(r.rng.random_range(0.0..std::f64::consts::TAU)) * 0.5,
        );
    }
    false
}

/// Runs a trial with `camera` as the rovers' detection; `model` is the camera's visibility
/// model, which base-code rovers read the home plate's tags with.
pub fn run(
    config: &TrialConfig,
    camera: &mut dyn Camera,
    model: &VisibilityModel,
) -> Result<TrialResult> {
    check(config)?;
    let mut world_rng = ChaCha8Rng::seed_from_u64(config.seed);
    let cubes: Vec<DVec2> = layout(&mut world_rng, config.arena_m, config.distribution, 256)?;
    match config.behaviour {
        Behaviour::BaseCode => base_code::run(config, camera, *model, cubes),
        Behaviour::Ideal => run_ideal(config, camera, cubes),
    }
}

/// The idealised rovers' trial.
fn run_ideal(
    config: &TrialConfig,
    camera: &mut dyn Camera,
    mut cubes: Vec<DVec2>,
) -> Result<TrialResult> {
    let total = cubes.len();
    let mut alive = vec![true; total];
    let mut detected = vec![false; total];
    let inside = config.arena_m / 2.0 - 0.3;
    let drive = DiffDrive::default();
    let mut nodes = Nodes::new(config.arena_m);
    let mut rovers = start_rovers(config);
    let steps = (config.minutes * 60.0 / STEP_S).round() as u64;
    let camera_every = (1.0 / (CAMERA_HZ * STEP_S)).round().max(1.0) as u64;
    let (mut retrieved, mut picked, mut pos_err_sum, mut pos_err_n) = (0usize, 0usize, 0.0, 0u64);
    let mut map_err: Vec<f64> = Vec::new();
    let mut heading_err2 = 0.0;
    let mut heading_n = 0u64;
    for step in 0..steps {
        // Where every rover stands as the step begins: what the others' cameras show of it.
        let poses: Vec<Pose2> = rovers.iter().map(|r| r.pose).collect();
        for (ri, r) in rovers.iter_mut().enumerate() {
            let heading_est = match config.magnetometer {
                Magnetometer::Ideal => r.pose.heading_rad,
                _ => {
                    magnetometer_heading(r.pose.heading_rad, r.hard_iron, r.calibration, &mut r.rng)
                }
            };
            let e = wrap_angle(heading_est - r.pose.heading_rad);
            heading_err2 += e * e;
            heading_n += 1;
            // The goal in believed coordinates; steer by the believed heading.
            let goal = match r.task {
                Task::Search(g) => g,
                Task::Fetch(_, g) => g,
                Task::Home => DVec2::ZERO,
            };
            let to_goal = goal - r.believed;
            let want = to_goal.to_angle();
            let err = wrap_angle(want - heading_est);
            let (v, w) = if err.abs() > 0.35 {
                (0.0, TURN_RADPS * err.signum())
            } else {
                (
                    CRUISE_MPS.min(to_goal.length() / STEP_S),
                    TURN_RADPS * err / 0.35,
                )
            };
            let (pose, v, w) = drive.step(&r.pose, v, w, STEP_S);
            // Odometry: the distance driven, along the believed heading.
            r.believed += DVec2::from_angle(heading_est + w * STEP_S / 2.0) * v * STEP_S;
            r.pose = Pose2 {
                x_m: pose.x_m.clamp(-inside, inside),
                y_m: pose.y_m.clamp(-inside, inside),
                heading_rad: pose.heading_rad,
            };
            pos_err_sum += r.believed.distance(r.pose.position());
            pos_err_n += 1;
            let gripper =
                r.pose.position() + DVec2::from_angle(r.pose.heading_rad) * GRIPPER_AHEAD_M;
            // Camera frames: read cubes in view, map them from the believed pose.
            if step % camera_every == 0 && !r.carrying {
                let others: Vec<Pose2> = poses
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != ri)
                    .map(|(_, p)| *p)
                    .collect();
                let around = Around {
                    cubes: &cubes,
                    rovers: &others,
                };
                let seen = camera
                    .see(ri, &r.pose, v, w, around, &mut r.rng)
                    .map_err(|cause| Error::Camera { robot: ri, cause })?;
                let mut best: Option<(usize, DVec2, f64)> = None;
                for (i, local) in seen {
                    if !alive[i] {
                        continue;
                    }
                    detected[i] = true;
                    let mapped = r.believed + DVec2::from_angle(heading_est).rotate(local);
                    map_err.push(mapped.distance(cubes[i]));
                    if config.search == Search::Weighted {
                        nodes.raise(mapped, config.arena_m);
                    }
                    let d = local.length();
                    if best.is_none_or(|b| d < b.2) {
                        best = Some((i, mapped, d));
                    }
                }
                if let (Some((i, mapped, _)), false) = (best, matches!(r.task, Task::Fetch(..))) {
                    r.task = Task::Fetch(i, mapped);
                } else if let (Some((i, mapped, _)), Task::Fetch(j, _)) = (best, r.task) {
                    if i == j {
                        r.task = Task::Fetch(i, mapped);
                    }
                }
            }
            match r.task {
                Task::Fetch(i, _) => {
                    if !alive[i] {
                        r.task = Task::Search(r.believed);
                    } else if gripper.distance(cubes[i]) < PICKUP_RADIUS_M {
                        alive[i] = false;
                        cubes[i] = DVec2::splat(1e6); // out of the arena, in the gripper
                        r.carrying = true;
                        r.task = Task::Home;
                        picked += 1;
                    } else if (r.believed - goal).length() < 0.05 {
                        // Got to where it was mapped and it is not in the gripper: look again.
                        r.task = Task::Search(r.believed);
                    }
                }
                Task::Home => {
                    retrieved += usize::from(carry_home(r, config, &nodes));
                }
                Task::Search(g) => {
                    if (g - r.believed).length() < WAYPOINT_RADIUS_M {
                        if r.carrying {
                            r.task = Task::Home;
                            continue;
                        }
                        let next = next_waypoint(r, g, heading_est, config, &mut nodes, inside);
                        r.task = Task::Search(next);
                    }
                }
            }
        }
    }
    Ok(TrialResult {
        tags_retrieved: retrieved,
        tags_detected: detected.iter().filter(|d| **d).count(),
        cubes: total,
        mean_position_error_m: pos_err_sum / pos_err_n.max(1) as f64,
        mean_map_error_m: if map_err.is_empty() {
            0.0
        } else {
            map_err.iter().sum::<f64>() / map_err.len() as f64
        },
        heading_error_rms_deg: (heading_err2 / heading_n.max(1) as f64).sqrt().to_degrees(),
        pickup_attempts: picked,
        pickups: picked,
        false_holds: 0,
        collisions: 0,
        dropped_outside_home: 0,
        activity_s: Activity::default(),
        slow_down: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcam_core::fov::REPORT;

    fn config(search: Search, magnetometer: Magnetometer) -> TrialConfig {
        TrialConfig {
            robots: 3,
            minutes: 5.0,
            search,
            distribution: Distribution::Clustered,
            seed: 1,
            arena_m: 15.0,
            magnetometer,
            behaviour: Behaviour::Ideal,
            slow_on_blob: false,
            slow_cooldown_s: DEFAULT_SLOW_COOLDOWN_S,
        }
    }

    fn model() -> VisibilityModel {
        VisibilityModel::new(REPORT)
    }

    /// A camera that reads nothing: it works for `frames_left` frames, then fails, as a GPU
    /// can, and reports `candidates` tag candidates in every frame.
    pub(in crate::trial) struct Scripted {
        pub(in crate::trial) frames_left: usize,
        pub(in crate::trial) candidates: Option<usize>,
    }

    impl Camera for Scripted {
        fn see(
            &mut self,
            _robot: usize,
            _pose: &Pose2,
            _speed_mps: f64,
            _turn_radps: f64,
            _around: Around<'_>,
            _rng: &mut ChaCha8Rng,
        ) -> Result<Vec<(usize, DVec2)>, BoxError> {
            if self.frames_left == 0 {
                return Err("GPU error: device lost".into());
            }
            self.frames_left -= 1;
            Ok(Vec::new())
        }

        fn candidates(&self) -> Option<usize> {
            self.candidates
        }
    }

    /// Issue 16: a camera's failure stops the trial with its cause; it is never taken for a
    /// frame that saw nothing.
    #[test]
    fn issue_16_a_failing_camera_stops_the_trial() {
        let c = config(Search::Weighted, Magnetometer::Ideal);
        let mut failing = Scripted {
            frames_left: 10,
            candidates: None,
        };
        let e = run(&c, &mut failing, &model()).unwrap_err();
        let Error::Camera { robot, .. } = &e else {
            panic!("{e}");
        };
        assert!(*robot < c.robots);
        // Said once, however the error is printed: alone, or with its chain of sources.
        let mut chain = e.to_string();
        let mut cause = std::error::Error::source(&e);
        while let Some(c) = cause {
            chain = format!("{chain}: {c}");
            cause = c.source();
        }
        assert_eq!(chain.matches("device lost").count(), 1, "{chain}");
    }

    #[test]
    fn a_trial_is_deterministic_for_its_seed() {
        let c = config(Search::Weighted, Magnetometer::Ideal);
        let a = run(&c, &mut model(), &model()).unwrap();
        assert_eq!(a, run(&c, &mut model(), &model()).unwrap());
        assert!(a.tags_detected >= a.tags_retrieved);
        assert_eq!(a.cubes, 256);
        let b = run(&TrialConfig { seed: 2, ..c }, &mut model(), &model()).unwrap();
        assert_ne!(a, b);
    }

    #[test]
    fn calibration_recovers_a_known_offset() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let offset = DVec2::new(0.21, -0.17);
        let est = calibrate(offset, 360, &mut rng);
        assert!(est.distance(offset) < 0.02, "{est}");
        // And calibrated headings are better than raw ones.
        let raw = run(
            &config(Search::Random, Magnetometer::Raw),
            &mut model(),
            &model(),
        )
        .unwrap();
        let cal = run(
            &config(Search::Random, Magnetometer::Calibrated),
            &mut model(),
            &model(),
        )
        .unwrap();
        assert!(
            cal.heading_error_rms_deg < raw.heading_error_rms_deg / 3.0,
            "{cal:?} {raw:?}"
        );
        assert!(raw.heading_error_rms_deg > 5.0);
    }

    #[test]
    fn nodes_are_at_most_0_8_m() {
        let n = Nodes::new(15.0);
        assert!(n.size_m <= MAX_NODE_M && n.size_m * 2.0 > MAX_NODE_M);
        assert_eq!(n.of(n.centre(37, 15.0), 15.0), 37);
    }
}
