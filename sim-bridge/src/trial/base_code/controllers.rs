//! The base code's controllers, each a small state machine stepped every behaviour loop:
//! pick-up (PickUpController.cpp), obstacle avoidance (ObstacleController.cpp), drop-off
//! (DropOffController.cpp) and the random walk's attempts (SearchController.cpp). They decide;
//! the trial moves the rover and the cubes.

use glam::DVec2;

use super::constants::*;
use super::sensors::Sonars;

/// What a controller asks the drive for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Stand still.
    Stop,
    /// Drive to a point (believed coordinates) the drive controller's way: turn on the spot,
    /// then skid-steer at [`SEARCH_VELOCITY_MPS`] (the fast PIDs).
    Waypoint(DVec2),
    /// Precision driving (the slow PIDs): this speed, steering against this heading error.
    Precision {
        /// m/s.
        speed_mps: f64,
        /// rad.
        heading_error_rad: f64,
    },
    /// Turn on the spot at this rate (the constant PIDs), rad/s.
    Turn(f64),
}

/// A cube the camera read, as the pick-up sees its tag: its ground distance from the camera
/// and the tag's offset to the right of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagSighting {
    /// The cube (index into the trial's cubes).
    pub cube: usize,
    /// Straight-line distance from the lens to the tag, m.
    pub from_camera_m: f64,
    /// The tag's offset right of the lens (the camera's x), m.
    pub right_m: f64,
}

/// PickUpController's state.
#[derive(Clone, Debug, Default)]
pub struct Pickup {
    /// `targetFound`: it has work.
    pub found: bool,
    lock: bool,
    time_out: bool,
    mill_t: f64,
    target_t: f64,
    seen: usize,
    block_distance: f64,
    yaw_error: f64,
    /// The cube it aimed at last.
    pub target: Option<usize>,
    /// `ignoreCenterSonar` was asked for (at the lock): the obstacle controller keeps it.
    pub ignore_center: bool,
    /// The fingers have closed (the trial decides on what).
    pub closed: bool,
    /// The wrist is up (a held cube then blocks the centre sonar).
    pub raised: bool,
    /// The last command: a step that sets none keeps it, as the base code's `result` does.
    last: Option<Command>,
}

impl Pickup {
    /// `Reset()`.
    pub fn reset(&mut self) {
        *self = Pickup::default();
    }

    /// `SetTagData`: the cubes of a frame, and whether a home tag was in it (the pick-up then
    /// gives up: a cube at home is not to be taken).
    pub fn set_tags(&mut self, t: f64, cubes: &[TagSighting], home_tag: bool) {
        if cubes.is_empty() && !home_tag {
            return;
        }
        self.seen = cubes.len() + usize::from(home_tag);
        self.target_t = t;
        if home_tag {
            self.reset();
            return;
        }
        let Some(c) = cubes
            .iter()
            .min_by(|a, b| a.from_camera_m.total_cmp(&b.from_camera_m))
        else {
            return;
        };
        self.found = true;
        self.target = Some(c.cube);
        let ground2 = c.from_camera_m.powi(2) - PICKUP_CAMERA_HEIGHT_M.powi(2);
        self.block_distance = if ground2 > 0.0 { ground2.sqrt() } else { 1e-5 };
        self.yaw_error =
            ((c.right_m + PICKUP_CAMERA_OFFSET_M) / self.block_distance).atan() * YAW_ERROR_GAIN;
    }

    /// `SetSonarData`: held when the centre sonar reads nearer than [`HELD_SONAR_M`] with a
    /// target found.
    pub fn held(&self, centre_m: f64) -> bool {
        self.found && centre_m < HELD_SONAR_M
    }

    /// Seconds since the lock's timer started (`Td`).
    fn td(&self, t: f64) -> f64 {
        t - self.mill_t
    }

    /// `DoWork`, the cube not yet held. Returns the command, and whether it locked on now (a
    /// pick-up attempt).
    pub fn step(&mut self, t: f64) -> (Command, bool) {
        let (cmd, locked) = self.work(t);
        self.last = Some(cmd);
        (cmd, locked)
    }

    fn work(&mut self, t: f64) -> (Command, bool) {
        if !self.time_out {
            self.mill_t = t;
        }
        if t - self.target_t >= TARGET_TIMEOUT_S {
            self.seen = 0;
        }
        let precision = |speed_mps, heading_error_rad| Command::Precision {
            speed_mps,
            heading_error_rad,
        };
        let mut cmd = self.last.unwrap_or(Command::Stop);
        let mut locked = false;
        if self.seen == 0 && !self.lock {
            if !self.time_out {
                self.time_out = true;
                cmd = precision(0.0, -self.yaw_error);
            } else if self.td(t) > LOST_REVERSE_AFTER_S && self.td(t) < PICKUP_LIMIT_S {
                cmd = precision(PICKUP_REVERSE_MPS, 0.0);
            }
        } else if self.block_distance > TARGET_DISTANCE_M && !self.lock {
            let v = (self.block_distance * APPROACH_GAIN).clamp(APPROACH_MPS[0], APPROACH_MPS[1]);
            self.time_out = false;
            return (precision(v, -self.yaw_error), false);
        } else if !self.lock {
            self.lock = true;
            locked = true;
            self.time_out = true;
            self.ignore_center = true;
            cmd = precision(LOCK_MPS, 0.0);
        } else if self.td(t) > RAISE_S {
            self.raised = true;
            cmd = precision(PICKUP_REVERSE_MPS, 0.0);
        } else if self.td(t) > GRASP_S {
            self.closed = true;
            return (precision(0.0, 0.0), false);
        }
        if self.td(t) > REACQUIRE_S && self.time_out {
            self.lock = false;
        } else if self.td(t) > LOWER_S && self.time_out {
            // The fingers open and the wrist comes down: whatever was in them drops.
            self.closed = false;
            self.raised = false;
            cmd = precision(PICKUP_REVERSE_MPS, 0.0);
        }
        if self.td(t) > PICKUP_LIMIT_S && self.time_out {
            let ignore = self.ignore_center;
            self.reset();
            self.ignore_center = ignore;
            cmd = Command::Stop;
        }
        (cmd, locked)
    }
}

/// ObstacleController's state.
#[derive(Clone, Debug)]
pub struct Obstacle {
    phys: bool,
    zone: bool,
    zone_left: usize,
    zone_right: usize,
    trigger_t: f64,
    avoided: bool,
    can_set_waypoint: bool,
    /// The waypoint straight ahead it drives once clear, while it has one.
    pub waypoint: Option<DVec2>,
    /// `ignore_center_sonar`: set at a pick-up's lock, cleared when a drop-off ends.
    pub ignore_center: bool,
    /// The turn it last commanded: with neither a sonar nor the home plate in the latest
    /// readings (but not yet clear), the base code's `result` keeps it.
    turn: f64,
    /// A sonar read nearer than [`SONAR_TRIGGER_M`] in the latest reading.
    sonar_near: bool,
}

impl Default for Obstacle {
    fn default() -> Self {
        Obstacle {
            phys: false,
            zone: false,
            zone_left: 0,
            zone_right: 0,
            trigger_t: f64::NEG_INFINITY,
            avoided: true,
            can_set_waypoint: false,
            waypoint: None,
            ignore_center: false,
            turn: -AVOID_TURN_RADPS,
            sonar_near: false,
        }
    }
}

impl Obstacle {
    /// `setTagData`: the home tags of a frame (right of the camera or not), while not holding
    /// a cube (the home plate is then an obstacle).
    pub fn set_home_tags(&mut self, t: f64, right: &[bool]) {
        self.zone_right = right.iter().filter(|r| **r).count();
        self.zone_left = right.len() - self.zone_right;
        self.zone = !right.is_empty();
        if self.zone {
            self.trigger_t = t;
        }
    }

    /// `setSonarData` / `ProcessData`.
    pub fn set_sonars(&mut self, t: f64, [left, centre, right]: Sonars) {
        self.sonar_near = false;
        if t - self.trigger_t >= AVOID_CLEAR_S {
            self.zone = false;
            self.phys = false;
            if !self.avoided {
                self.can_set_waypoint = true;
            }
        }
        let centre = if self.ignore_center && centre <= SONAR_TRIGGER_M {
            SONAR_MAX_M
        } else {
            centre
        };
        if left < SONAR_TRIGGER_M || centre < SONAR_TRIGGER_M || right < SONAR_TRIGGER_M {
            self.phys = true;
            self.sonar_near = true;
            self.trigger_t = t;
        }
        if self.phys || self.zone {
            self.avoided = false;
            self.can_set_waypoint = false;
            self.waypoint = None;
        } else {
            self.avoided = true;
        }
    }

    /// Whether it wants the drive (`HasWork`).
    pub fn has_work(&self) -> bool {
        !self.avoided || self.can_set_waypoint || self.waypoint.is_some()
    }

    /// `DoWork`: turn away (clockwise from a sonar obstacle; from the side with more home tags
    /// at home), then once clear a waypoint [`AVOID_WAYPOINT_M`] ahead of the believed pose.
    pub fn step(&mut self, believed: DVec2, heading: f64) -> Command {
        if self.can_set_waypoint {
            self.can_set_waypoint = false;
            self.waypoint = Some(believed + DVec2::from_angle(heading) * AVOID_WAYPOINT_M);
        }
        if let Some(w) = self.waypoint {
            if w.distance(believed) < WAYPOINT_TOLERANCE_M {
                self.waypoint = None;
                return Command::Stop;
            }
            return Command::Waypoint(w);
        }
        if self.zone {
            self.turn = if self.zone_left < self.zone_right {
                AVOID_TURN_RADPS
            } else {
                -AVOID_TURN_RADPS
            };
        } else if self.sonar_near {
            self.turn = -AVOID_TURN_RADPS;
        }
        Command::Turn(self.turn)
    }

    /// `setTargetHeld`: a cube just picked up clears what it was avoiding.
    pub fn target_held(&mut self) {
        let ignore = self.ignore_center;
        *self = Obstacle {
            ignore_center: ignore,
            ..Obstacle::default()
        };
    }
}

/// What the drop-off asks of the logic controller besides a command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DropOffEvent {
    /// Nothing.
    None,
    /// `first_center`: home tags seen, the logic moves on to the drop-off proper (obstacle
    /// avoidance off).
    Entering,
    /// Lost the home tags for [`LOST_CENTER_CUTOFF_S`]: back to carrying the cube home.
    Lost,
    /// The fingers open now: the cube drops.
    Release,
    /// Done: back to searching.
    Done,
}

/// DropOffController's state.
#[derive(Clone, Debug)]
pub struct DropOff {
    reached: bool,
    timer_on: bool,
    return_t: f64,
    circular: bool,
    spinner: f64,
    spin_increase: f64,
    center_approach: bool,
    seen_enough: bool,
    prev_count: usize,
    last_threshold_t: f64,
    first_center: bool,
    precision: bool,
    released: bool,
    final_interrupt: bool,
    left: usize,
    right: usize,
}

impl Default for DropOff {
    fn default() -> Self {
        DropOff {
            reached: false,
            timer_on: false,
            return_t: f64::NEG_INFINITY,
            circular: false,
            spinner: 0.0,
            spin_increase: 0.0,
            center_approach: false,
            seen_enough: false,
            prev_count: 0,
            last_threshold_t: 0.0,
            first_center: true,
            precision: false,
            released: false,
            final_interrupt: false,
            left: 0,
            right: 0,
        }
    }
}

impl DropOff {
    /// `SetTargetData`: the home tags of a frame, right of the camera or not.
    pub fn set_home_tags(&mut self, right: &[bool]) {
        if self.reached {
            (self.left, self.right) = (0, 0);
            return;
        }
        self.right = right.iter().filter(|r| **r).count();
        self.left = right.len() - self.right;
    }

    /// `DoWork`, with the believed home and position.
    pub fn step(&mut self, t: f64, home: DVec2, believed: DVec2) -> (Command, DropOffEvent) {
        let elapsed = if self.timer_on {
            t - self.return_t
        } else {
            -1.0
        };
        if self.reached {
            return self.leave(elapsed);
        }
        let count = self.left + self.right;
        let mut cmd = None;
        if home.distance(believed) > COLLECTION_POINT_VISUAL_DISTANCE_M
            && !self.circular
            && count == 0
        {
            self.precision = false;
            self.timer_on = true;
            return (Command::Waypoint(home), DropOffEvent::None);
        } else if elapsed >= SPIN_WAIT_S {
            let r = INITIAL_SPIN_SIZE_M + self.spin_increase;
            cmd = Some(Command::Waypoint(
                home + DVec2::from_angle(self.spinner) * r,
            ));
            self.spinner += 45f64.to_radians();
            if self.spinner > std::f64::consts::TAU {
                self.spinner -= std::f64::consts::TAU;
            }
            self.spin_increase += SPIN_SIZE_INCREMENT_M / 8.0;
            self.circular = true;
            self.return_t = t;
            self.timer_on = true;
        }
        if !self.seen_enough && (!self.center_approach || count > 0) {
            self.last_threshold_t = t;
        }
        if count > 0 || self.seen_enough || self.prev_count > 0 {
            if self.first_center && self.precision {
                self.first_center = false;
                return (Command::Stop, DropOffEvent::Entering);
            }
            self.precision = true;
            let c = self.centre(t, count);
            if !c.1 && self.seen_enough {
                self.reached = true;
                self.center_approach = false;
                self.return_t = t;
                self.timer_on = true;
            }
            return (c.0, DropOffEvent::None);
        } else if self.center_approach {
            if t - self.last_threshold_t > LOST_CENTER_CUTOFF_S {
                let was_precise = self.precision;
                self.seen_enough = false;
                self.center_approach = false;
                self.precision = false;
                let event = if was_precise {
                    self.first_center = true;
                    DropOffEvent::Lost
                } else {
                    DropOffEvent::None
                };
                return (Command::Waypoint(home), event);
            }
            return (Self::straight(), DropOffEvent::None);
        }
        (cmd.unwrap_or(Command::Stop), DropOffEvent::None)
    }

    fn straight() -> Command {
        Command::Precision {
            speed_mps: DROPOFF_VELOCITY_MPS,
            heading_error_rad: 0.0,
        }
    }

    /// Centring on the home tags seen; returns the command and whether home is still seen.
    fn centre(&mut self, t: f64, count: usize) -> (Command, bool) {
        let (mut left, mut right) = (self.left > 0, self.right > 0);
        if self.seen_enough {
            if self.left > self.right + SIDE_IMBALANCE {
                right = false;
            } else if self.right > self.left + SIDE_IMBALANCE {
                left = false;
            }
        }
        let dir = if self.seen_enough { -3.0 } else { 1.0 };
        let turn = |sign: f64| Command::Precision {
            speed_mps: -0.1 * dir,
            heading_error_rad: sign * CENTERING_TURN_RAD * dir,
        };
        let cmd = match (left, right) {
            (true, false) => turn(1.0),
            (false, true) => turn(-1.0),
            _ => Self::straight(),
        };
        if count > CENTER_TAG_THRESHOLD {
            self.seen_enough = true;
            self.last_threshold_t = t;
        }
        if count > 0 {
            self.last_threshold_t = t;
        }
        let mut seen = true;
        if count < 1 && self.seen_enough && t - self.last_threshold_t > DROP_DELAY_S {
            seen = false;
        }
        self.center_approach = true;
        self.prev_count = count;
        (self.left, self.right) = (0, 0);
        (cmd, seen)
    }

    /// At home: the fingers open after [`DROP_OPEN_S`] and the rover backs out until
    /// [`DROP_DONE_S`].
    fn leave(&mut self, elapsed: f64) -> (Command, DropOffEvent) {
        if elapsed >= DROP_DONE_S {
            if self.final_interrupt {
                return (Command::Stop, DropOffEvent::Done);
            }
            self.final_interrupt = true;
            return (Command::Stop, DropOffEvent::None);
        }
        if elapsed >= DROP_OPEN_S {
            let event = if self.released {
                DropOffEvent::None
            } else {
                self.released = true;
                DropOffEvent::Release
            };
            let back = Command::Precision {
                speed_mps: DROP_REVERSE_MPS,
                heading_error_rad: 0.0,
            };
            return (back, event);
        }
        (Command::Stop, DropOffEvent::None)
    }
}

/// SearchController's attempts: a waypoint interrupted (by an obstacle, a lost cube) is taken
/// up again, up to five times, before a new one is drawn.
#[derive(Clone, Debug, Default)]
pub struct SearchAttempts {
    /// The current waypoint.
    pub waypoint: Option<DVec2>,
    attempts: u32,
}

impl SearchAttempts {
    /// The first waypoint (`first_waypoint`: 0.5 m behind the start pose), to be taken up.
    pub fn first(waypoint: DVec2) -> Self {
        SearchAttempts {
            waypoint: Some(waypoint),
            attempts: 1,
        }
    }

    /// `DoWork` on taking control: the same waypoint again (`true`: keep it), or a new one
    /// wanted (`false`).
    pub fn resume(&mut self, believed: DVec2) -> bool {
        if let Some(w) = self.waypoint {
            if w.distance(believed) < WAYPOINT_TOLERANCE_M {
                self.attempts = 0;
            }
        }
        if self.attempts > 0 && self.attempts < 5 && self.waypoint.is_some() {
            self.attempts += 1;
            return true;
        }
        self.attempts = 1;
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sighting(from_camera_m: f64) -> TagSighting {
        TagSighting {
            cube: 3,
            from_camera_m,
            right_m: 0.0,
        }
    }

    /// The pick-up's sequence, on the base code's clock: approach, lock at 0.15 m, close the
    /// fingers 1.5 s later, raise and back off at 2 s, give up at 4.8 s.
    #[test]
    fn a_pickup_runs_on_the_base_codes_clock() {
        let mut p = Pickup::default();
        let far = (0.5f64.powi(2) + PICKUP_CAMERA_HEIGHT_M.powi(2)).sqrt();
        p.set_tags(0.0, &[sighting(far)], false);
        let (cmd, locked) = p.step(0.0);
        assert!(!locked);
        let Command::Precision { speed_mps, .. } = cmd else {
            panic!("{cmd:?}")
        };
        assert!((speed_mps - 0.1).abs() < 1e-12, "0.5 m * 0.2 = 0.1");
        let near = (0.14f64.powi(2) + PICKUP_CAMERA_HEIGHT_M.powi(2)).sqrt();
        p.set_tags(1.0, &[sighting(near)], false);
        let (_, locked) = p.step(1.0);
        assert!(locked && p.ignore_center);
        let mut closed_at = None;
        let mut t = 1.0;
        while t < 7.0 && p.found {
            t += BEHAVIOUR_LOOP_S;
            p.step(t);
            if p.closed && closed_at.is_none() {
                closed_at = Some(t);
            }
        }
        let closed_at = closed_at.unwrap();
        assert!((closed_at - 1.0 - GRASP_S).abs() < 0.15, "{closed_at}");
        assert!(!p.found, "given up without a held cube");
        assert!((t - 1.0 - PICKUP_LIMIT_S).abs() < 0.15, "{t}");
        // A home tag in view makes it give up at once.
        p.set_tags(0.0, &[sighting(far)], false);
        assert!(p.found);
        p.set_tags(0.2, &[sighting(far)], true);
        assert!(!p.found);
    }

    #[test]
    fn obstacles_turn_the_rover_clockwise_then_send_it_ahead() {
        let mut o = Obstacle::default();
        o.set_sonars(0.0, [3.0, 0.5, 3.0]);
        assert!(o.has_work());
        assert_eq!(o.step(DVec2::ZERO, 0.0), Command::Turn(-AVOID_TURN_RADPS));
        o.set_sonars(0.2, [3.0, 3.0, 3.0]);
        assert!(o.has_work(), "not clear until 0.5 s");
        o.set_sonars(0.6, [3.0, 3.0, 3.0]);
        assert_eq!(
            o.step(DVec2::ZERO, 0.0),
            Command::Waypoint(DVec2::new(0.5, 0.0))
        );
        // While carrying, the held cube in front of the centre sonar is ignored.
        let mut o = Obstacle {
            ignore_center: true,
            ..Obstacle::default()
        };
        o.set_sonars(0.0, [3.0, 0.1, 3.0]);
        assert!(!o.has_work());
        // The home plate's tags turn it away from the side with more of them.
        o.set_home_tags(1.0, &[true, true, false]);
        o.set_sonars(1.0, [3.0, 3.0, 3.0]);
        assert_eq!(o.step(DVec2::ZERO, 0.0), Command::Turn(AVOID_TURN_RADPS));
    }

    #[test]
    fn the_dropoff_drives_home_enters_and_drops() {
        let mut d = DropOff::default();
        let home = DVec2::ZERO;
        let (cmd, _) = d.step(0.0, home, DVec2::new(2.0, 0.0));
        assert_eq!(cmd, Command::Waypoint(home));
        // Many home tags on both sides: in.
        let mut t = 10.0;
        let mut events = Vec::new();
        for k in 0..40 {
            let tags: Vec<bool> = if k < 10 {
                (0..12).map(|i| i % 2 == 0).collect()
            } else {
                Vec::new()
            };
            d.set_home_tags(&tags);
            let (_, e) = d.step(t, home, DVec2::new(0.4, 0.0));
            events.push(e);
            t += BEHAVIOUR_LOOP_S;
        }
        assert!(events.contains(&DropOffEvent::Entering));
        let release = events.iter().position(|e| *e == DropOffEvent::Release);
        assert!(release.is_some(), "{events:?}");
        // Backs out for 5 s, then done.
        let mut done = false;
        for _ in 0..60 {
            let (cmd, e) = d.step(t, home, DVec2::new(0.4, 0.0));
            done |= e == DropOffEvent::Done;
            if !done && e == DropOffEvent::None && cmd != Command::Stop {
                assert!(matches!(cmd, Command::Precision { speed_mps, .. } if speed_mps < 0.0));
            }
            t += BEHAVIOUR_LOOP_S;
        }
        assert!(done);
    }

    #[test]
    fn a_search_waypoint_is_tried_five_times() {
        let mut s = SearchAttempts::default();
        assert!(!s.resume(DVec2::ZERO));
        s.waypoint = Some(DVec2::new(0.5, 0.0));
        let kept: Vec<bool> = (0..6).map(|_| s.resume(DVec2::ZERO)).collect();
        assert_eq!(kept, [true, true, true, true, false, true]);
        // Reached: a new one.
        assert!(!s.resume(DVec2::new(0.45, 0.0)));
    }
}
