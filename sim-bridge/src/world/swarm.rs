//! The world `swarmcam sim` steps for its ROS clients: rovers driven by the base code's skid
//! commands (converted as `sbridge` converts them, then the model's skid-steer drive), each
//! with a gripper whose two joints follow their commanded angles, and the world's walls, cubes,
//! bodies and sonars. A rover whose drive commands stop for [`WATCHDOG_S`] stops. Everything
//! here is simulated time: the ROS node publishes and paces it.

use glam::DVec2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use swarmcam_core::Pose2;

use super::body::drive_body;
use super::cubes::Cubes;
use super::odometry::{Odometry, OdometryModel};
use super::sonar::{self, Solid, Sonars};
use super::GRIPPER_AHEAD_M;
use crate::kinematics::{DiffDrive, WHEEL_TRACK_M};

/// A rover whose drive commands stop this long stops, as the real rover's watchdog stops it.
pub const WATCHDOG_S: f64 = 1.0;
/// `sbridge.cpp`: forward speed = mean PWM / 390 (m/s).
pub const SBRIDGE_PWM_PER_MPS: f32 = 390.0;
/// `sbridge.cpp`: turn rate = half the PWM difference / 55 (rad/s).
pub const SBRIDGE_PWM_PER_RADPS: f32 = 55.0;
/// `sbridge.cpp`: `max_linear_velocity`, m/s.
pub const SBRIDGE_MAX_MPS: f32 = 0.65;
/// `sbridge.cpp`: `max_turn_rate`, rad/s.
pub const SBRIDGE_MAX_RADPS: f32 = 4.5;
/// The skid-steer plugin drives each wheel at the speed the twist asks (its 2.8 N m of torque
/// is never short on flat ground): the fastest wheel speed `sbridge`'s clamps allow.
pub const SKID_STEER_MAX_WHEEL_MPS: f64 =
    SBRIDGE_MAX_MPS as f64 + SBRIDGE_MAX_RADPS as f64 * WHEEL_TRACK_M / 2.0;

/// The base code's finger angles: open (`M_PI_2`) and closed (0), rad.
pub const FINGER_OPEN_RAD: f64 = std::f64::consts::FRAC_PI_2;
/// Fingers nearer closed than this hold the cube between them (or nothing), rad.
pub const FINGER_CLOSED_BELOW_RAD: f64 = 0.3;
/// The wrist is down (the fingers at the ground, the mouth pushing cubes) beyond this, rad (the
/// base code lowers it to 1.25, carries at 0.7 and raises to 0).
pub const WRIST_DOWN_ABOVE_RAD: f64 = 1.0;
/// How fast the joints follow their commands, rad/s (Gazebo's PID against 0.5 N of force; an
/// assumed rate: a quarter turn of the fingers in half a second).
pub const JOINT_RATE_RADPS: f64 = 3.0;

/// `sbridge.cpp`'s conversion of a skid command (left and right PWM) to the twist it publishes
/// for the skid-steer plugin: (forward m/s, turn rad/s), in its own single precision.
pub fn skid_to_twist(left: f32, right: f32) -> (f64, f64) {
    let linear = (left + right) / 2.0;
    let angular = (right - left) / 2.0;
    let mut turn = angular / SBRIDGE_PWM_PER_RADPS;
    let mut forward = linear / SBRIDGE_PWM_PER_MPS;
    // `if (forward >= 150)`: never true after dividing by 390 (PWM saturates at 255).
    if (linear >= 0.0 && forward <= 0.0) || (linear <= 0.0 && forward >= 0.0) {
        forward = 0.0;
    }
    if forward.abs() >= SBRIDGE_MAX_MPS {
        forward = forward.signum() * SBRIDGE_MAX_MPS;
    }
    if turn.abs() >= SBRIDGE_MAX_RADPS {
        turn = turn.signum() * SBRIDGE_MAX_RADPS;
    }
    (f64::from(forward), f64::from(turn))
}

/// A gripper's two joints: where each is and where it was told to go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gripper {
    /// Finger angle, rad (0 closed, pi/2 open).
    pub finger_rad: f64,
    /// Wrist angle, rad (0 up, 1.25 down).
    pub wrist_rad: f64,
    /// The commanded finger angle.
    pub finger_cmd_rad: f64,
    /// The commanded wrist angle.
    pub wrist_cmd_rad: f64,
    /// The cube between the closed fingers.
    pub holding: Option<usize>,
    /// When it took the cube it holds, simulated s.
    pub taken_at_s: f64,
}

impl Gripper {
    /// The fingers hold (or would hold) what is between them.
    pub fn closed(&self) -> bool {
        self.finger_rad < FINGER_CLOSED_BELOW_RAD
    }

    /// The wrist is down: the fingers at the ground.
    pub fn down(&self) -> bool {
        self.wrist_rad > WRIST_DOWN_ABOVE_RAD
    }
}

/// Simulated seconds in each gripper state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GripperSeconds {
    /// Fingers open, wrist down (ready to take a cube).
    pub open_down: f64,
    /// Fingers open, wrist up.
    pub open_up: f64,
    /// Fingers closed on nothing, wrist down.
    pub closed_down: f64,
    /// Fingers closed on nothing, wrist up.
    pub closed_up: f64,
    /// Holding a cube.
    pub holding: f64,
}

/// A cube a rover let go: when, where it came to rest, and for how long the rover had held it
/// (a pick-up that let go of its cube at once, or a carry that ended off the zone).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Release {
    /// When, simulated s.
    pub t_s: f64,
    /// Where the cube came to rest, world x, m.
    pub x_m: f64,
    /// Where the cube came to rest, world y, m.
    pub y_m: f64,
    /// Seconds it was held.
    pub held_s: f64,
    /// Whether it came to rest on the collection zone (delivered).
    pub on_zone: bool,
}

/// What one rover did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RoverTally {
    /// Distance its base link drove, m.
    pub distance_m: f64,
    /// Seconds in each gripper state.
    pub gripper_s: GripperSeconds,
    /// Times the fingers closed with the wrist down (a pick-up tried).
    pub pickups_tried: u64,
    /// Cubes taken between the fingers and lifted.
    pub cubes_lifted: u64,
    /// Cubes let go on the collection zone.
    pub delivered: u64,
    /// Contacts begun with a wall.
    pub wall_collisions: u64,
    /// Contacts begun with another rover.
    pub rover_collisions: u64,
    /// Times a cube it could not push stopped it.
    pub cube_collisions: u64,
    /// Times its commands stopped for [`WATCHDOG_S`] and the watchdog stopped it.
    pub watchdog_stops: u64,
}

/// One rover of the world.
#[derive(Clone, Debug)]
pub struct SimRover {
    /// Where it truly is.
    pub pose: Pose2,
    /// What it drove last step: forward m/s and turn rad/s (body frame).
    pub twist: (f64, f64),
    /// The last skid command (left, right PWM) and when it came (simulated s); `None` before
    /// the first and after the watchdog.
    pub command: Option<((f32, f32), f64)>,
    /// Its gripper.
    pub gripper: Gripper,
    /// Its odometry.
    pub odometry: Odometry,
    /// What it did.
    pub tally: RoverTally,
    /// Every cube it let go, in order.
    pub releases: Vec<Release>,
    contact: Contacts,
    rng: ChaCha8Rng,
}

#[derive(Clone, Copy, Debug, Default)]
struct Contacts {
    wall: bool,
    rover: bool,
    cube: bool,
}

/// The world's settings.
#[derive(Clone, Debug)]
pub struct SwarmConfig {
    /// Arena side, m.
    pub arena_m: f64,
    /// Cube centres.
    pub cubes: Vec<DVec2>,
    /// Each rover's start pose.
    pub starts: Vec<Pose2>,
    /// The odometry's model.
    pub odometry: OdometryModel,
    /// The collection zone's centre (the home plate's), if there is one.
    pub home_m: Option<DVec2>,
    /// Seed of the sonars' noise and the odometry's drift.
    pub seed: u64,
}

/// The world, stepped.
#[derive(Clone, Debug)]
pub struct Swarm {
    /// Simulated seconds since the start.
    pub t_s: f64,
    /// The cubes.
    pub cubes: Cubes,
    /// The rovers.
    pub rovers: Vec<SimRover>,
    /// The collection zone's centre.
    pub home_m: Option<DVec2>,
    drive: DiffDrive,
}

/// A command the world will not take.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{what} {value} is not a finite number")]
pub struct BadCommand {
    /// Which command.
    pub what: &'static str,
    /// Its value, as given.
    pub value: String,
}

impl Swarm {
    /// The world at the start: every rover still, its gripper as Gazebo starts it (every joint
    /// at 0: fingers closed, wrist up).
    pub fn new(cfg: &SwarmConfig) -> Self {
        let rovers = cfg
            .starts
            .iter()
            .enumerate()
            .map(|(i, start)| {
                let seed = cfg
                    .seed
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    .wrapping_add(i as u64);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                SimRover {
                    pose: *start,
                    twist: (0.0, 0.0),
                    command: None,
                    gripper: Gripper {
                        finger_rad: 0.0,
                        wrist_rad: 0.0,
                        finger_cmd_rad: 0.0,
                        wrist_cmd_rad: 0.0,
                        holding: None,
                        taken_at_s: 0.0,
                    },
                    odometry: Odometry::new(cfg.odometry, start, &mut rng),
                    tally: RoverTally::default(),
                    releases: Vec::new(),
                    contact: Contacts::default(),
                    rng,
                }
            })
            .collect();
        Swarm {
            t_s: 0.0,
            cubes: Cubes::new(cfg.cubes.clone(), cfg.arena_m),
            rovers,
            home_m: cfg.home_m,
            drive: DiffDrive {
                track_m: WHEEL_TRACK_M,
                max_wheel_mps: SKID_STEER_MAX_WHEEL_MPS,
            },
        }
    }

    /// Rover `i`'s skid command (PWM, as `driveControl` carries it); refused when not finite,
    /// and the rover stops.
    pub fn command_drive(&mut self, i: usize, left: f32, right: f32) -> Result<(), BadCommand> {
        let r = &mut self.rovers[i];
        for (what, v) in [("left", left), ("right", right)] {
            if !v.is_finite() {
                r.command = Some(((0.0, 0.0), self.t_s));
                return Err(BadCommand {
                    what: if what == "left" {
                        "driveControl.left"
                    } else {
                        "driveControl.right"
                    },
                    value: v.to_string(),
                });
            }
        }
        r.command = Some(((left, right), self.t_s));
        Ok(())
    }

    /// Rover `i`'s finger command, rad; refused when not finite.
    pub fn command_finger(&mut self, i: usize, rad: f32) -> Result<(), BadCommand> {
        let g = &mut self.rovers[i].gripper;
        joint_command(
            &mut g.finger_cmd_rad,
            rad,
            "fingerAngle",
            0.0,
            FINGER_OPEN_RAD,
        )
    }

    /// Rover `i`'s wrist command, rad; refused when not finite.
    pub fn command_wrist(&mut self, i: usize, rad: f32) -> Result<(), BadCommand> {
        let g = &mut self.rovers[i].gripper;
        joint_command(&mut g.wrist_cmd_rad, rad, "wristAngle", 0.0, 1.6)
    }

    /// Cubes on the collection zone (the home plate): what Gazebo's score plugin counts.
    pub fn score(&self) -> usize {
        self.cubes
            .at
            .iter()
            .zip(&self.cubes.alive)
            .filter(|(c, alive)| **alive && self.in_zone(**c))
            .count()
    }

    /// Rover `i`'s sonars now: rays against the walls, the other rovers and a cube raised in its
    /// own gripper, with the plugin's noise.
    pub fn sonars(&mut self, i: usize) -> Sonars {
        let mut solids: Vec<Solid> = (0..self.rovers.len())
            .filter(|&j| j != i)
            .map(|j| Solid::rover(&self.rovers[j].pose))
            .collect();
        let r = &mut self.rovers[i];
        if r.gripper.holding.is_some() && !r.gripper.down() {
            solids.push(Solid::raised_cube(&r.pose));
        }
        sonar::sonars(&r.pose, &solids, self.cubes.arena_m / 2.0, &mut r.rng)
    }

    /// Steps the world `dt_s` seconds: each rover in turn drives, pushes the cubes in its way,
    /// moves its gripper's joints and takes, carries or lets go of a cube.
    pub fn step(&mut self, dt_s: f64) {
        for i in 0..self.rovers.len() {
            let others: Vec<Pose2> = (0..self.rovers.len())
                .filter(|&j| j != i)
                .map(|j| self.rovers[j].pose)
                .collect();
            self.drive_rover(i, dt_s, &others);
            self.work_gripper(i, dt_s);
        }
        self.t_s += dt_s;
    }

    fn drive_rover(&mut self, i: usize, dt_s: f64, others: &[Pose2]) {
        let t = self.t_s;
        let r = &mut self.rovers[i];
        if let Some((_, at)) = r.command {
            if t - at > WATCHDOG_S {
                r.command = None;
                r.tally.watchdog_stops += 1;
            }
        }
        let (v, w) = r
            .command
            .map_or((0.0, 0.0), |((l, rt), _)| skid_to_twist(l, rt));
        let from = r.pose;
        let mut d = drive_body(&from, (v, w), dt_s, &self.drive, self.cubes.arena_m, others);
        let blocked_by_cube = !self.cubes.push_out_of_body(&from, &d.pose);
        if blocked_by_cube {
            d.pose = from;
            d.speed_mps = 0.0;
            d.turn_radps = 0.0;
            d.moved_m = 0.0;
        }
        let c = &mut r.contact;
        let tally = &mut r.tally;
        tally.wall_collisions += u64::from(d.hit_wall && !c.wall);
        tally.rover_collisions += u64::from(d.hit_rover && !c.rover);
        tally.cube_collisions += u64::from(blocked_by_cube && !c.cube);
        *c = Contacts {
            wall: d.hit_wall,
            rover: d.hit_rover,
            cube: blocked_by_cube,
        };
        tally.distance_m += d.moved_m.abs();
        let turned = wrap(d.pose.heading_rad - from.heading_rad);
        r.odometry
            .advance(&d.pose, d.moved_m, turned, dt_s, &mut r.rng);
        r.pose = d.pose;
        r.twist = (d.moved_m / dt_s, turned / dt_s);
    }

    /// Whether a cube centred at `c` is on the collection zone (the home plate's square).
    pub fn in_zone(&self, c: DVec2) -> bool {
        self.home_m.is_some_and(|h| super::on_zone(c, h))
    }

    fn work_gripper(&mut self, i: usize, dt_s: f64) {
        let home = self.home_m;
        let in_zone = |c: DVec2| home.is_some_and(|h| super::on_zone(c, h));
        let r = &mut self.rovers[i];
        let g = &mut r.gripper;
        let (was_closed, was_down) = (g.closed(), g.down());
        let step = JOINT_RATE_RADPS * dt_s;
        g.finger_rad += (g.finger_cmd_rad - g.finger_rad).clamp(-step, step);
        g.wrist_rad += (g.wrist_cmd_rad - g.wrist_rad).clamp(-step, step);
        let ahead = DVec2::from_angle(r.pose.heading_rad);
        if g.closed() && !was_closed && g.down() {
            r.tally.pickups_tried += 1;
            if let Some(c) = self.cubes.between_fingers(&r.pose) {
                self.cubes.take(c);
                g.holding = Some(c);
                g.taken_at_s = self.t_s;
            }
        }
        if let Some(c) = g.holding {
            if !g.down() && was_down {
                r.tally.cubes_lifted += 1;
            }
            if !g.closed() {
                let at = r.pose.position() + ahead * GRIPPER_AHEAD_M;
                self.cubes.put_down(c, at, ahead);
                g.holding = None;
                let rest = self.cubes.at[c];
                let on_zone = in_zone(rest);
                r.tally.delivered += u64::from(on_zone);
                r.releases.push(Release {
                    t_s: self.t_s,
                    x_m: rest.x,
                    y_m: rest.y,
                    held_s: self.t_s - g.taken_at_s,
                    on_zone,
                });
            }
        } else if g.down() {
            self.cubes.push_in_mouth(&r.pose);
        }
        let s = &mut r.tally.gripper_s;
        let slot = match (g.holding.is_some(), g.closed(), g.down()) {
            (true, _, _) => &mut s.holding,
            (false, false, true) => &mut s.open_down,
            (false, false, false) => &mut s.open_up,
            (false, true, true) => &mut s.closed_down,
            (false, true, false) => &mut s.closed_up,
        };
        *slot += dt_s;
    }
}

/// Sets a joint's command, clamped to its range; refuses one not finite.
fn joint_command(
    cmd: &mut f64,
    rad: f32,
    what: &'static str,
    lo: f64,
    hi: f64,
) -> Result<(), BadCommand> {
    if !rad.is_finite() {
        return Err(BadCommand {
            what,
            value: rad.to_string(),
        });
    }
    *cmd = f64::from(rad).clamp(lo, hi);
    Ok(())
}

fn wrap(a: f64) -> f64 {
    swarmcam_core::frames::wrap_angle(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::sonar::SONAR_X_M;
    use swarmcam_core::scene::CUBE_SIZE_M;

    fn swarm(cubes: Vec<DVec2>, starts: Vec<Pose2>) -> Swarm {
        Swarm::new(&SwarmConfig {
            arena_m: 15.0,
            cubes,
            starts,
            odometry: OdometryModel::Ideal,
            home_m: Some(DVec2::ZERO),
            seed: 1,
        })
    }

    /// Steps `seconds` at 100 Hz, sending `cmd` to rover 0 at 10 Hz (as the base code does).
    fn drive(s: &mut Swarm, cmd: (f32, f32), seconds: f64) {
        for k in 0..(seconds * 100.0).round() as usize {
            if k % 10 == 0 {
                s.command_drive(0, cmd.0, cmd.1).unwrap();
            }
            s.step(0.01);
        }
    }

    #[test]
    fn skid_commands_convert_as_sbridge_converts_them() {
        assert_eq!(
            skid_to_twist(100.0, 100.0),
            (f64::from(100f32 / 390.0), 0.0)
        );
        assert_eq!(skid_to_twist(-50.0, 50.0), (0.0, f64::from(50f32 / 55.0)));
        assert_eq!(skid_to_twist(-180.0, -180.0).0, f64::from(-180f32 / 390.0));
        // The clamps: 0.65 m/s and 4.5 rad/s.
        assert_eq!(skid_to_twist(1000.0, 1000.0).0, f64::from(0.65f32));
        assert_eq!(skid_to_twist(-1000.0, 1000.0).1, f64::from(4.5f32));
        let mut s = swarm(Vec::new(), vec![Pose2::new_deg(0.0, 0.0, 0.0)]);
        let e = s.command_drive(0, f32::NAN, 1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "driveControl.left NaN is not a finite number"
        );
        assert!(s.command_wrist(0, f32::INFINITY).is_err());
    }

    /// Straight and on an arc, the rover goes where the kinematics say, and its (ideal)
    /// odometry, in the frame that starts where it starts, says the same.
    #[test]
    fn skid_commands_drive_the_kinematics() {
        let start = Pose2::new_deg(1.0, -2.0, 30.0);
        let mut s = swarm(Vec::new(), vec![start]);
        drive(&mut s, (78.0, 78.0), 5.0);
        let v = f64::from(78f32 / 390.0);
        let expect = start.position() + DVec2::from_angle(start.heading_rad) * v * 5.0;
        let r = &s.rovers[0];
        assert!(r.pose.position().distance(expect) < 1e-6, "{:?}", r.pose);
        assert!((r.tally.distance_m - v * 5.0).abs() < 1e-6);
        let o = r.odometry.filtered;
        assert!(o.position().distance(expect - start.position()) < 1e-6);
        // An arc: 0.2 m/s turning 0.5 rad/s for 2 s.
        let (l, rt) = (0.2 * 390.0 - 0.5 * 55.0, 0.2 * 390.0 + 0.5 * 55.0);
        let before = s.rovers[0].pose;
        drive(&mut s, (l as f32, rt as f32), 2.0);
        let (v, w) = skid_to_twist(l as f32, rt as f32);
        let expect = swarmcam_core::motion::Motion {
            speed_mps: v,
            turn_radps: w,
        }
        .pose_at(&before, 2.0);
        let p = s.rovers[0].pose;
        assert!(p.position().distance(expect.position()) < 1e-6);
        assert!(wrap(p.heading_rad - expect.heading_rad).abs() < 1e-9);
    }

    #[test]
    fn the_watchdog_stops_a_rover_whose_commands_stop() {
        let mut s = swarm(Vec::new(), vec![Pose2::new_deg(0.0, 0.0, 0.0)]);
        s.command_drive(0, 78.0, 78.0).unwrap();
        for _ in 0..300 {
            s.step(0.01);
        }
        let r = &s.rovers[0];
        // Driven for the watchdog's second (and the step that found it late), not three.
        assert!(
            (r.pose.x_m - 0.2 * WATCHDOG_S).abs() < 0.2 * 0.02,
            "{:?}",
            r.pose
        );
        assert_eq!(r.tally.watchdog_stops, 1);
        assert_eq!(r.twist, (0.0, 0.0));
    }

    /// A rover facing a wall: its centre sonar reads the analytic distance (within the noise).
    #[test]
    fn sonars_read_the_wall_ahead() {
        let mut s = swarm(Vec::new(), vec![Pose2::new_deg(6.0, 0.0, 0.0)]);
        let c: Vec<f64> = (0..50).map(|_| s.sonars(0)[1]).collect();
        let mean = c.iter().sum::<f64>() / c.len() as f64;
        assert!((mean - (7.5 - 6.0 - SONAR_X_M)).abs() < 0.003, "{mean}");
    }

    /// Lower the wrist, open, drive onto a cube, close, lift (the centre sonar sees the cube),
    /// carry it onto the home plate, open: delivered, and the score counts it.
    #[test]
    fn a_rover_carries_a_cube_into_the_collection_zone() {
        let start = Pose2::new_deg(1.5, 0.0, 180.0);
        let cube = DVec2::new(1.5 - GRIPPER_AHEAD_M - 0.1, 0.0);
        let mut s = swarm(vec![cube], vec![start]);
        s.command_wrist(0, 1.25).unwrap();
        s.command_finger(0, FINGER_OPEN_RAD as f32).unwrap();
        drive(&mut s, (0.0, 0.0), 1.0);
        assert!(s.rovers[0].gripper.down() && !s.rovers[0].gripper.closed());
        drive(&mut s, (39.0, 39.0), 1.0);
        s.command_finger(0, 0.0).unwrap();
        drive(&mut s, (0.0, 0.0), 1.0);
        assert_eq!(s.rovers[0].gripper.holding, Some(0));
        s.command_wrist(0, 0.0).unwrap();
        drive(&mut s, (0.0, 0.0), 1.0);
        let centre = s.sonars(0)[1];
        assert!(centre < 0.12, "{centre}");
        assert_eq!(s.score(), 0);
        drive(&mut s, (78.0, 78.0), 4.0);
        s.command_finger(0, FINGER_OPEN_RAD as f32).unwrap();
        drive(&mut s, (0.0, 0.0), 1.0);
        let t = s.rovers[0].tally;
        assert_eq!(
            (t.pickups_tried, t.cubes_lifted, t.delivered),
            (1, 1, 1),
            "{t:?}"
        );
        assert_eq!(s.score(), 1);
        assert!(t.gripper_s.holding > 4.0, "{t:?}");
        // Dropped at the gripper, on the plate.
        let r = &s.rovers[0];
        let at = r.pose.position() + DVec2::from_angle(r.pose.heading_rad) * GRIPPER_AHEAD_M;
        assert!(s.cubes.at[0].distance(at) < CUBE_SIZE_M, "{:?}", s.cubes.at);
    }
}
