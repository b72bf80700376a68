//! Rovers that behave like the Swarmathon base code (`BCLab-UNM/SwarmBaseCode-ROS`, the code the
//! report's rovers ran): its logic controller's processes and priorities (LogicController.cpp),
//! pick-up, obstacle avoidance, drop-off and the search's attempts (`controllers.rs`), its drive
//! controller's way of driving a waypoint, its three sonars (`sensors.rs`), and the collisions
//! between rovers that follow from obstacle avoidance being off where the base code turns it
//! off. Every constant is in `constants.rs` (re-exported here), with the source file and name
//! it comes from.
//!
//! What the trial decides itself, where Gazebo's physics decided in the report's runs: whether
//! a cube is between the fingers when they close ([`MOUTH_HALF_WIDTH_M`], [`MOUTH_DEPTH_M`];
//! the open gripper pushes a cube in its mouth ahead of it: `gripper.rs`, and a rover's body
//! pushes the cubes in its way), and that rovers stop rather than push each other.

mod constants;
mod controllers;
mod gripper;
mod sensors;

pub use constants::*;

use glam::DVec2;
use swarmcam_core::frames::wrap_angle;
use swarmcam_core::scene::CUBE_SIZE_M;
use swarmcam_core::Pose2;

use controllers::{Command, DropOff, DropOffEvent, Obstacle, Pickup, SearchAttempts, TagSighting};
use gripper::handle_gripper;
use sensors::Sonars;

use super::{
    next_waypoint, Activity, Around, Camera, Glance, Magnetometer, Nodes, Rover, Search, SlowDown,
    TrialConfig, TrialResult, VisibilityModel, GRIPPER_AHEAD_M, STEP_S,
};
use crate::kinematics::{DiffDrive, WHEEL_TRACK_M};
use crate::world::body::drive_body;
use crate::world::cubes::Cubes;
use crate::world::sonar::{self, Solid};
use crate::{Error, Result};

/// The logic controller's process (LogicController.h `ProcessState`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Process {
    /// Searching: pick-up 15, obstacle 10, search 0.
    Searching,
    /// Carrying a cube home: obstacle 15, drop-off 1.
    PickedUp,
    /// Entering home and dropping: drop-off only (obstacle avoidance off).
    DropOff,
}

/// Which controller drove last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Active {
    Search,
    Other,
}

/// A base-code rover's controllers, gripper and sensors.
pub(super) struct State {
    process: Process,
    pickup: Pickup,
    obstacle: Obstacle,
    dropoff: DropOff,
    search: SearchAttempts,
    active: Active,
    /// The cube between the closed fingers, if any.
    grasped: Option<usize>,
    /// Whether the base code believes it holds a cube (a centre sonar under 0.12 m).
    holding: bool,
    /// Where it believes home is.
    home: DVec2,
    sonars: Sonars,
    /// The drive controller's waypoint state: turning on the spot to it, and which it is.
    rotating: bool,
    waypoint: Option<DVec2>,
    in_contact: bool,
    /// With `--slow-on-blob`: the search drives slowed until then.
    slow_until: f64,
}

impl State {
    /// The state at the start pose `start` (home taken [`HOME_AHEAD_OF_START_M`] ahead, the
    /// first waypoint the search's 0.5 m behind).
    pub(super) fn new(start: &Pose2) -> Self {
        let behind = DVec2::from_angle(start.heading_rad + std::f64::consts::PI);
        State {
            process: Process::Searching,
            pickup: Pickup::default(),
            obstacle: Obstacle::default(),
            dropoff: DropOff::default(),
            search: SearchAttempts::first(start.position() + behind * super::WALK_STEP_M),
            active: Active::Other,
            grasped: None,
            holding: false,
            home: start.position() + DVec2::from_angle(start.heading_rad) * HOME_AHEAD_OF_START_M,
            sonars: [SONAR_MAX_M; 3],
            rotating: true,
            waypoint: None,
            in_contact: false,
            slow_until: f64::NEG_INFINITY,
        }
    }
}

/// Turn rate per radian of heading error from a yaw PID's proportional gain: each wheel
/// `Kp x error` PWM, at [`PWM_PER_MPS`], across the wheel track.
fn yaw_gain(kp: f64) -> f64 {
    2.0 * kp / (PWM_PER_MPS * WHEEL_TRACK_M)
}

/// The drive: a command to a speed and turn rate (before the wheels' limits).
fn drive(cmd: Command, s: &mut State, believed: DVec2, heading: f64) -> (f64, f64) {
    match cmd {
        Command::Stop => (0.0, 0.0),
        Command::Turn(w) => (0.0, w),
        Command::Precision {
            speed_mps,
            heading_error_rad,
        } => (speed_mps, yaw_gain(SLOW_YAW_KP) * heading_error_rad),
        Command::Waypoint(g) => {
            if s.waypoint != Some(g) {
                s.waypoint = Some(g);
                s.rotating = true;
            }
            let to = g - believed;
            if to.length() < WAYPOINT_TOLERANCE_M {
                return (0.0, 0.0);
            }
            let err = wrap_angle(to.to_angle() - heading);
            if s.rotating && err.abs() > ROTATE_ONLY_RAD {
                return (0.0, yaw_gain(FAST_YAW_KP) * err);
            }
            s.rotating = false;
            if err.abs() < std::f64::consts::FRAC_PI_2 {
                (SEARCH_VELOCITY_MPS, yaw_gain(FAST_YAW_KP) * err)
            } else {
                s.rotating = true;
                (0.0, 0.0)
            }
        }
    }
}

/// What a trial's base-code rovers did besides the counts every trial has.
#[derive(Default)]
struct Tally {
    retrieved: usize,
    pickup_attempts: usize,
    pickups: usize,
    false_holds: usize,
    collisions: usize,
    dropped_outside: usize,
    blocked_by_cubes_s: f64,
    pos_err_sum: f64,
    pos_err_n: u64,
    heading_err2: f64,
    heading_n: u64,
    map_err: Vec<f64>,
    activity: Activity,
    slow: SlowDown,
}

/// The world the rovers share.
struct World {
    cubes: Cubes,
    detected: Vec<bool>,
    nodes: Nodes,
    model: VisibilityModel,
    disk: Vec<DVec2>,
    inside: f64,
    arena_m: f64,
    search: Search,
    slow_on_blob: bool,
    slow_cooldown_s: f64,
}

/// Runs a trial with base-code rovers; `model` gives the home tags' sightings (and the
/// camera's geometry), `camera` the cubes read.
pub(super) fn run(
    config: &TrialConfig,
    camera: &mut dyn Camera,
    model: VisibilityModel,
    cubes: Vec<DVec2>,
) -> Result<TrialResult> {
    let total = cubes.len();
    let mut world = World {
        detected: vec![false; total],
        cubes: Cubes::new(cubes, config.arena_m),
        nodes: Nodes::new(config.arena_m),
        model,
        disk: sensors::disk_tags(),
        inside: config.arena_m / 2.0 - 0.3,
        arena_m: config.arena_m,
        search: config.search,
        slow_on_blob: config.slow_on_blob,
        slow_cooldown_s: config.slow_cooldown_s,
    };
    if config.slow_on_blob && camera.candidates().is_none() {
        return Err(swarmcam_core::Error::invalid(
            "trial",
            "--slow-on-blob",
            "with the visibility model",
            "slowing down needs the tag-candidate detector on rendered frames: add \
             --camera-in-the-loop",
        )
        .into());
    }
    let mut rovers = super::start_rovers(config);
    let mut states: Vec<State> = rovers.iter().map(|r| State::new(&r.pose)).collect();
    let steps = (config.minutes * 60.0 / STEP_S).round() as u64;
    let camera_every = (1.0 / (super::CAMERA_HZ * STEP_S)).round().max(1.0) as u64;
    let sonar_every = (1.0 / (SONAR_HZ * STEP_S)).round().max(1.0) as u64;
    let mut tally = Tally::default();
    let mut poses: Vec<Pose2> = rovers.iter().map(|r| r.pose).collect();
    for step in 0..steps {
        let t = step as f64 * STEP_S;
        let at_start = poses.clone();
        if step % camera_every == 0 && t >= START_DELAY_S {
            look_ahead(camera, &rovers, &states, &at_start, &world)?;
        }
        for ri in 0..rovers.len() {
            let ticks = (step % sonar_every == 0, step % camera_every == 0);
            let r = &mut rovers[ri];
            let s = &mut states[ri];
            let heading = heading_estimate(r, config, &mut tally);
            if t < START_DELAY_S {
                tally.activity.waiting += STEP_S;
            } else {
                let others = |p: &[Pose2]| -> Vec<Pose2> {
                    p.iter()
                        .enumerate()
                        .filter(|&(j, _)| j != ri)
                        .map(|(_, p)| *p)
                        .collect()
                };
                let (seen_by, now) = (others(&at_start), others(&poses));
                sense(
                    r, s, ri, ticks, heading, t, &seen_by, camera, &mut world, &mut tally,
                )?;
                let cmd = decide(r, s, t, heading, config, &mut world, &mut tally);
                let (mut v, mut w) = drive(cmd, s, r.believed, heading);
                if s.active == Active::Search && t < s.slow_until {
                    (v, w) = (v.clamp(-SLOW_MPS, SLOW_MPS), 0.0);
                    tally.slow.slowed_s += STEP_S;
                }
                move_rover(r, s, (v, w), heading, config, &now, &mut world, &mut tally);
                handle_gripper(r, s, &mut world);
                poses[ri] = r.pose;
            }
            tally.pos_err_sum += r.believed.distance(r.pose.position());
            tally.pos_err_n += 1;
        }
    }
    let pushed_on = (0..total)
        .filter(|&i| world.cubes.alive[i] && on_plate(world.cubes.at[i]))
        .count();
    let map_n = tally.map_err.len();
    Ok(TrialResult {
        tags_retrieved: tally.retrieved,
        tags_detected: world.detected.iter().filter(|d| **d).count(),
        cubes: total,
        mean_position_error_m: tally.pos_err_sum / tally.pos_err_n.max(1) as f64,
        mean_map_error_m: if map_n == 0 {
            0.0
        } else {
            tally.map_err.iter().sum::<f64>() / map_n as f64
        },
        heading_error_rms_deg: (tally.heading_err2 / tally.heading_n.max(1) as f64)
            .sqrt()
            .to_degrees(),
        pickup_attempts: tally.pickup_attempts,
        pickups: tally.pickups,
        false_holds: tally.false_holds,
        collisions: tally.collisions,
        dropped_outside_home: tally.dropped_outside,
        score: tally.retrieved + pushed_on,
        blocked_by_cubes_s: tally.blocked_by_cubes_s,
        activity_s: tally.activity,
        slow_down: config.slow_on_blob.then_some(tally.slow),
    })
}

/// Tells `camera` what the searching rovers' frames of this camera tick show if nothing moves
/// before each one's turn: each rover's true pose and last command (what `sense` looks with),
/// the others where they stood as the tick began, the cubes as they lie now.
fn look_ahead(
    camera: &mut dyn Camera,
    rovers: &[Rover],
    states: &[State],
    at_start: &[Pose2],
    world: &World,
) -> Result<()> {
    let searching: Vec<usize> = (0..rovers.len())
        .filter(|&ri| states[ri].process == Process::Searching)
        .collect();
    let others: Vec<Vec<Pose2>> = searching
        .iter()
        .map(|&ri| {
            let not_ri = at_start.iter().enumerate().filter(|&(j, _)| j != ri);
            not_ri.map(|(_, p)| *p).collect()
        })
        .collect();
    let glances: Vec<Glance<'_>> = searching
        .iter()
        .zip(&others)
        .map(|(&ri, others)| Glance {
            robot: ri,
            pose: rovers[ri].pose,
            speed_mps: rovers[ri].last_command.0,
            turn_radps: rovers[ri].last_command.1,
            around: Around {
                cubes: &world.cubes.at,
                rovers: others,
            },
        })
        .collect();
    camera.look_ahead(&glances).map_err(|cause| Error::Camera {
        robot: searching.first().copied().unwrap_or(0),
        cause,
    })
}

/// The heading the rover steers by (its magnetometer's), tallying its error.
fn heading_estimate(r: &mut Rover, config: &TrialConfig, tally: &mut Tally) -> f64 {
    let h = match config.magnetometer {
        Magnetometer::Ideal => r.pose.heading_rad,
        _ => super::magnetometer::magnetometer_heading(
            r.pose.heading_rad,
            r.hard_iron,
            r.calibration,
            &mut r.rng,
        ),
    };
    let e = wrap_angle(h - r.pose.heading_rad);
    tally.heading_err2 += e * e;
    tally.heading_n += 1;
    h
}

/// The sonars (on their ticks) and the camera (on its): cubes read while searching, mapped
/// from the believed pose; the home tags; each controller told what it needs.
#[allow(clippy::too_many_arguments)]
fn sense(
    r: &mut Rover,
    s: &mut State,
    ri: usize,
    (sonar_tick, camera_tick): (bool, bool),
    heading: f64,
    t: f64,
    others: &[Pose2],
    camera: &mut dyn Camera,
    world: &mut World,
    tally: &mut Tally,
) -> Result<()> {
    let (v, w) = r.last_command;
    if sonar_tick {
        let mut solids: Vec<Solid> = others.iter().map(Solid::rover).collect();
        if s.pickup.raised && s.grasped.is_some() {
            // The held cube, raised, in front of the centre sonar.
            solids.push(Solid::raised_cube(&r.pose));
        }
        s.sonars = sonar::sonars(&r.pose, &solids, world_wall(world), &mut r.rng);
        s.obstacle.set_sonars(t, s.sonars);
        if s.process == Process::Searching && s.pickup.held(s.sonars[1]) {
            take_hold(s, world, tally);
        }
    }
    if !camera_tick {
        return Ok(());
    }
    let home = sensors::home_tags_read(
        &world.model,
        &world.disk,
        &r.pose,
        w,
        OBSTACLE_CAMERA_OFFSET_M,
        &mut r.rng,
    );
    let mut sightings = Vec::new();
    if s.process == Process::Searching {
        let around = Around {
            cubes: &world.cubes.at,
            rovers: others,
        };
        let seen = camera
            .see(ri, &r.pose, v, w, around, &mut r.rng)
            .map_err(|cause| Error::Camera { robot: ri, cause })?;
        for (i, local) in seen {
            if !world.cubes.alive[i] {
                continue;
            }
            world.detected[i] = true;
            let mapped = r.believed + DVec2::from_angle(heading).rotate(local);
            tally.map_err.push(mapped.distance(world.cubes.at[i]));
            if world.search == Search::Weighted {
                world.nodes.raise(mapped, world.arena_m);
            }
            sightings.push(tag_sighting(&world.model, &r.pose, world.cubes.at[i], i));
        }
        if world.slow_on_blob && sightings.is_empty() && camera.candidates().unwrap_or(0) > 0 {
            tally.slow.candidate_frames += 1;
            // Not during a slow-down or its cooldown (a frame time's rounding aside): a
            // candidate still unread at the slow speed is not blur.
            if t + 1e-9 >= s.slow_until + world.slow_cooldown_s {
                s.slow_until = t + SLOW_FOR_S;
                tally.slow.triggers += 1;
            }
        }
        s.pickup.set_tags(t, &sightings, !home.is_empty());
        s.obstacle.set_home_tags(t, &home);
    } else {
        s.obstacle.set_home_tags(t, &[]);
        s.dropoff.set_home_tags(&home);
    }
    Ok(())
}

/// Where the arena's walls stand from its centre (their inner faces).
fn world_wall(world: &World) -> f64 {
    world.arena_m / 2.0
}

/// A cube's tag as the pick-up sees it: the side tag turned to the lens (its face centre, half
/// a cube nearer and half a cube up), its straight-line distance from the lens and its offset
/// right of it.
fn tag_sighting(model: &VisibilityModel, pose: &Pose2, cube: DVec2, index: usize) -> TagSighting {
    let lens = DVec2::new(model.lens_forward_m, model.lens_left_m);
    let local = pose.to_local(cube) - lens;
    let face = local - local.normalize_or_zero() * (CUBE_SIZE_M / 2.0);
    let drop = model.lens_height_m - CUBE_SIZE_M / 2.0;
    TagSighting {
        cube: index,
        from_camera_m: (face.length_squared() + drop * drop).sqrt(),
        right_m: -face.y,
    }
}

/// The base code believes it holds a cube: on to carrying it home.
fn take_hold(s: &mut State, world: &mut World, tally: &mut Tally) {
    s.holding = true;
    match s.grasped {
        Some(i) => {
            tally.pickups += 1;
            world.cubes.take(i);
        }
        None => tally.false_holds += 1,
    }
    s.process = Process::PickedUp;
    s.obstacle.target_held();
    s.pickup.reset();
    s.pickup.ignore_center = false;
    s.dropoff = DropOff::default();
}

/// The logic controller: the controller of highest priority with work drives.
fn decide(
    r: &mut Rover,
    s: &mut State,
    t: f64,
    heading: f64,
    config: &TrialConfig,
    world: &mut World,
    tally: &mut Tally,
) -> Command {
    if s.pickup.ignore_center {
        s.obstacle.ignore_center = true;
    }
    let was = s.active;
    s.active = Active::Other;
    match s.process {
        Process::Searching if s.pickup.found => {
            tally.activity.picking_up += STEP_S;
            let (cmd, locked) = s.pickup.step(t);
            tally.pickup_attempts += usize::from(locked);
            cmd
        }
        Process::Searching | Process::PickedUp if s.obstacle.has_work() => {
            tally.activity.avoiding += STEP_S;
            s.obstacle.step(r.believed, heading)
        }
        Process::Searching => {
            tally.activity.searching += STEP_S;
            s.active = Active::Search;
            let reached = s
                .search
                .waypoint
                .is_some_and(|w| w.distance(r.believed) < WAYPOINT_TOLERANCE_M);
            if (was != Active::Search || reached || s.search.waypoint.is_none())
                && !s.search.resume(r.believed)
            {
                let here = r.believed;
                let next = next_waypoint(r, here, heading, config, &mut world.nodes, world.inside);
                s.search.waypoint = Some(next);
            }
            Command::Waypoint(s.search.waypoint.unwrap_or(r.believed))
        }
        Process::PickedUp | Process::DropOff => {
            if s.process == Process::PickedUp {
                tally.activity.homing += STEP_S;
            } else {
                tally.activity.dropping += STEP_S;
            }
            let (cmd, event) = s.dropoff.step(t, s.home, r.believed);
            match event {
                DropOffEvent::None => {}
                DropOffEvent::Entering => s.process = Process::DropOff,
                DropOffEvent::Lost => s.process = Process::PickedUp,
                DropOffEvent::Release => release(r, s, world, tally),
                DropOffEvent::Done => {
                    s.process = Process::Searching;
                    s.holding = false;
                    s.obstacle = Obstacle::default();
                    s.dropoff = DropOff::default();
                    s.pickup.reset();
                }
            }
            cmd
        }
    }
}

/// Whether a cube centred at `c` is on the home plate (the collection zone, at the centre).
fn on_plate(c: DVec2) -> bool {
    crate::world::on_zone(c, DVec2::ZERO)
}

/// The fingers open at home: the cube drops where the gripper is; on the plate it is retrieved
/// (and the home tags put the rover's estimate right), elsewhere it is back in the arena.
fn release(r: &mut Rover, s: &mut State, world: &mut World, tally: &mut Tally) {
    let Some(i) = s.grasped.take() else {
        return;
    };
    let at = r.pose.position() + DVec2::from_angle(r.pose.heading_rad) * GRIPPER_AHEAD_M;
    if on_plate(at) {
        tally.retrieved += 1;
        r.believed = r.pose.position();
    } else {
        tally.dropped_outside += 1;
        world
            .cubes
            .put_down(i, at, DVec2::from_angle(r.pose.heading_rad));
    }
}

/// Drives the rover one step: the wheels' limits, the walls, and the other rovers (`others`,
/// where they stand now), which stop it; its body pushes the cubes in its way, and stays where
/// it was where one cannot move (as the simulator's rovers do: `world::swarm`); odometry counts
/// the distance actually moved.
#[allow(clippy::too_many_arguments)]
fn move_rover(
    r: &mut Rover,
    s: &mut State,
    (v, w): (f64, f64),
    heading: f64,
    config: &TrialConfig,
    others: &[Pose2],
    world: &mut World,
    tally: &mut Tally,
) {
    let from = r.pose;
    let mut d = drive_body(
        &from,
        (v, w),
        STEP_S,
        &DiffDrive::default(),
        config.arena_m,
        others,
    );
    if !world.cubes.push_out_of_body(&from, &d.pose) {
        d.pose = from;
        d.speed_mps = 0.0;
        d.turn_radps = 0.0;
        d.moved_m = 0.0;
        tally.blocked_by_cubes_s += STEP_S;
    }
    if d.hit_rover && !s.in_contact {
        tally.collisions += 1;
    }
    s.in_contact = d.hit_rover;
    r.believed += DVec2::from_angle(heading + d.turn_radps * STEP_S / 2.0) * d.moved_m;
    r.pose = d.pose;
    r.last_command = (d.speed_mps, d.turn_radps);
}

#[cfg(test)]
mod tests;
