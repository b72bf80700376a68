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
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use swarmcam_core::layout::{layout, Distribution};
use swarmcam_core::Pose2;

use crate::{BoxError, Error, Result};

pub mod base_code;
mod ideal;
mod magnetometer;
mod rovers;
mod visibility;
pub use magnetometer::{calibrate, HARD_IRON_FRACTION, MAGNETOMETER_NOISE};
use rovers::{next_waypoint, start_rovers, Nodes, Rover};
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
pub use crate::world::GRIPPER_AHEAD_M;
/// A waypoint is reached within this: the base code's 0.15 m.
pub const WAYPOINT_RADIUS_M: f64 = 0.15;
/// The random walk's step and heading spread (base code).
pub const WALK_STEP_M: f64 = 0.5;
/// Sigma of the random walk's heading, radians (base code: 45 deg).
pub const WALK_SIGMA_RAD: f64 = std::f64::consts::FRAC_PI_4;
/// The weighted search splits quadrants until nodes are at most this wide (the report).
pub const MAX_NODE_M: f64 = 0.8;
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

impl Default for TrialConfig {
    /// `swarmcam trial`'s defaults: 3 base-code rovers for 30 minutes in a 15 m arena, the
    /// weighted search on the clustered layout, seed 0, an ideal magnetometer, no slow-down.
    fn default() -> Self {
        TrialConfig {
            robots: 3,
            minutes: 30.0,
            search: Search::Weighted,
            distribution: Distribution::Clustered,
            seed: 0,
            arena_m: 15.0,
            magnetometer: Magnetometer::Ideal,
            behaviour: Behaviour::BaseCode,
            slow_on_blob: false,
            slow_cooldown_s: DEFAULT_SLOW_COOLDOWN_S,
        }
    }
}

/// What a trial did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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
    /// Cubes on the home plate at the end, as the official simulator's score counts them: those
    /// dropped there ([`TrialResult::tags_retrieved`]) and those the rovers' bodies pushed on
    /// (base code; the ideal rovers push nothing).
    #[serde(default)]
    pub score: usize,
    /// Rover-seconds a rover's body stood against cubes that could not be pushed (jammed
    /// against a wall or each other; base code).
    #[serde(default)]
    pub blocked_by_cubes_s: f64,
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

/// What a rover's camera would look at: its true pose and motion and what is around it.
#[derive(Clone, Copy, Debug)]
pub struct Glance<'a> {
    /// The rover.
    pub robot: usize,
    /// Its true pose.
    pub pose: Pose2,
    /// Its forward speed.
    pub speed_mps: f64,
    /// Its turn rate, rad/s counter-clockwise.
    pub turn_radps: f64,
    /// What is around it.
    pub around: Around<'a>,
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

    /// Told, before the rovers of a camera tick look one by one, what each would look at if
    /// nothing moved before its turn: a camera may make those frames together (a renderer in
    /// one submission) and use each where the rover's [`Camera::see`] turns out to ask for the
    /// same frame, so that what rovers see is the same as without it. By default, nothing.
    fn look_ahead(&mut self, glances: &[Glance<'_>]) -> Result<(), BoxError> {
        let _ = glances;
        Ok(())
    }

    /// Tag candidates (dark square blobs inside a light margin, `swarmcam_core::blob`) in the
    /// last frame [`Camera::see`] took, where this camera looks for them; `None` where it
    /// does not (the visibility model).
    fn candidates(&self) -> Option<usize> {
        None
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
        Behaviour::Ideal => ideal::run_ideal(config, camera, cubes),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcam_core::fov::REPORT;

    fn config(search: Search, magnetometer: Magnetometer) -> TrialConfig {
        TrialConfig {
            minutes: 5.0,
            search,
            seed: 1,
            magnetometer,
            behaviour: Behaviour::Ideal,
            ..TrialConfig::default()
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
}
