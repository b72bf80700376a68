//! The base-code trial's own tests: a fetch, bodies pushing cubes, crowding, slowing down, the
//! yaw gains.

use super::*;
use swarmcam_core::fov::REPORT;

pub(super) fn config(robots: usize, minutes: f64, arena_m: f64) -> TrialConfig {
    TrialConfig {
        robots,
        minutes,
        search: Search::Random,
        seed: 4,
        arena_m,
        ..TrialConfig::default()
    }
}

pub(super) fn model() -> VisibilityModel {
    VisibilityModel::new(REPORT)
}

/// A 15 m arena holding only `cubes`, and a rover in it, for the gripper's tests.
pub(super) fn gripper_world(cubes: Vec<DVec2>) -> (World, Rover) {
    let n = cubes.len();
    let world = World {
        cubes: Cubes::new(cubes, 15.0),
        detected: vec![false; n],
        nodes: Nodes::new(15.0),
        model: model(),
        disk: Vec::new(),
        inside: 7.2,
        arena_m: 15.0,
        search: Search::Random,
        slow_on_blob: false,
        slow_cooldown_s: 0.0,
    };
    let rovers = super::super::start_rovers(&config(1, 1.0, 15.0));
    (world, rovers.into_iter().next().unwrap())
}

/// One rover, one cube where its first waypoint (0.5 m behind it, away from home) turns it
/// to: it waits out the start delay, sees the cube, locks on, grasps and holds it, carries
/// it home, finds the home tags, drops it on the plate and backs out, once each.
#[test]
fn a_rover_fetches_a_cube_the_base_codes_way() {
    let c = config(1, 3.0, 15.0);
    // Rover 0 starts at (1.308, 0) facing home.
    let cubes = vec![DVec2::new(2.6, 0.05)];
    let r = run(&c, &mut model(), model(), cubes).unwrap();
    assert_eq!(r.tags_detected, 1, "{r:?}");
    assert_eq!(
        (r.pickup_attempts, r.pickups, r.tags_retrieved),
        (1, 1, 1),
        "{r:?}"
    );
    assert_eq!(
        (r.false_holds, r.collisions, r.dropped_outside_home),
        (0, 0, 0)
    );
    let a = r.activity_s;
    assert!((a.waiting - START_DELAY_S).abs() < 0.05, "{a:?}");
    assert!(
        a.picking_up > GRASP_S && a.homing > 1.0 && a.dropping > DROP_DONE_S,
        "{a:?}"
    );
    let all = a.waiting + a.searching + a.picking_up + a.avoiding + a.homing + a.dropping;
    assert!((all - 180.0).abs() < 0.05, "{a:?}");
}

/// Drives `r` at 0.2 m/s for 5 s along `heading`, through `world`'s cubes.
fn drive_5_s(world: &mut World, r: &mut Rover, heading: f64) -> Tally {
    let c = config(1, 1.0, 15.0);
    let mut s = State::new(&r.pose);
    let mut tally = Tally::default();
    for _ in 0..50 {
        let v = (0.2, 0.0);
        move_rover(r, &mut s, v, heading, &c, &[], world, &mut tally);
    }
    tally
}

/// A rover's body driving straight at a cube pushes it ahead, just clear of its front
/// (0.13 m and half a cube), onto the plate, where it counts for the score; against a wall a
/// cube cannot give way, and the rover stands.
#[test]
fn a_body_pushes_cubes_and_a_wall_stops_them() {
    let (mut world, mut r) = gripper_world(vec![DVec2::new(1.0, 0.0)]);
    r.pose = Pose2::new_deg(1.3, 0.0, 180.0);
    let tally = drive_5_s(&mut world, &mut r, std::f64::consts::PI);
    // 5 s at 0.2 m/s: the body's front met the cube and took it along.
    let front = r.pose.position().x - (BODY_HALF_M[0] + CUBE_SIZE_M / 2.0);
    let cube = world.cubes.at[0];
    assert!((r.pose.position().x - 0.3).abs() < 1e-6, "{:?}", r.pose);
    assert!(
        (cube.x - front).abs() < 2e-3 && cube.y.abs() < 1e-9,
        "{cube:?}"
    );
    assert!(on_plate(cube));
    assert_eq!(tally.blocked_by_cubes_s, 0.0);

    let at_wall = DVec2::new(7.5 - 0.026, 0.0);
    let (mut world, mut r) = gripper_world(vec![at_wall]);
    r.pose = Pose2::new_deg(7.5 - 0.4, 0.0, 0.0);
    let tally = drive_5_s(&mut world, &mut r, 0.0);
    let stood = r.pose.position().x;
    let touching = at_wall.x - CUBE_SIZE_M / 2.0 - BODY_HALF_M[0];
    assert!(
        stood < touching + 1e-3 && stood > touching - 0.03,
        "{:?}",
        r.pose
    );
    assert!(
        tally.blocked_by_cubes_s > 3.0,
        "{}",
        tally.blocked_by_cubes_s
    );
    assert_eq!(world.cubes.at[0], at_wall);
}

/// Crowded: rovers meet, the sonars turn them away, and where they still touch (a pick-up
/// or a drop-off, which do not avoid) they stop rather than pass through each other. In a
/// 4 m arena every heading has a wall or a rover within the sonars' 0.8 m: the base code
/// turns on the spot for good.
#[test]
fn crowded_rovers_avoid_and_collide() {
    let c = config(8, 5.0, 6.0);
    let r = super::super::run(&c, &mut model(), &model()).unwrap();
    let driving = 8.0 * (300.0 - START_DELAY_S);
    assert!(r.activity_s.avoiding > 0.2 * driving, "{r:?}");
    assert!(r.collisions > 0 && r.tags_retrieved > 0, "{r:?}");
    assert_eq!(r, super::super::run(&c, &mut model(), &model()).unwrap());
    let r = super::super::run(&config(8, 5.0, 4.0), &mut model(), &model()).unwrap();
    assert!(r.activity_s.avoiding > 0.9 * driving, "{r:?}");
    assert_eq!(r.pickup_attempts, 0, "{r:?}");
}

/// `--slow-on-blob`: with no cooldown a candidate that is never read keeps the search
/// slowed throughout; a cooldown slows it for [`SLOW_FOR_S`] in every `SLOW_FOR_S +
/// cooldown`, one slow-down per cycle, every candidate frame counted.
#[test]
fn an_unread_candidate_slows_once_per_cooldown() {
    let slowed = |cooldown_s: f64| {
        let c = TrialConfig {
            slow_on_blob: true,
            slow_cooldown_s: cooldown_s,
            ..config(1, 3.0, 15.0)
        };
        let mut camera = crate::trial::tests::Scripted {
            frames_left: usize::MAX,
            candidates: Some(1),
        };
        let r = run(&c, &mut camera, model(), Vec::new()).unwrap();
        (r.slow_down.unwrap(), r.activity_s.searching)
    };
    let (s, searching) = slowed(0.0);
    assert!(s.slowed_s > 0.95 * searching, "{s:?} of {searching} s");
    let frames = s.candidate_frames as f64;
    assert!(
        (frames - searching * super::super::CAMERA_HZ).abs() < 3.0,
        "{s:?}"
    );
    assert!((s.triggers as f64 - frames / 2.0).abs() < 2.0, "{s:?}");
    for cooldown_s in [1.6, 4.6] {
        let (s, searching) = slowed(cooldown_s);
        let share = SLOW_FOR_S / (SLOW_FOR_S + cooldown_s);
        let cycles = searching / (SLOW_FOR_S + cooldown_s);
        assert!((s.slowed_s / searching - share).abs() < 0.03, "{s:?}");
        assert!((s.triggers as f64 - cycles).abs() < 2.0, "{s:?}");
    }
}

/// The base code's turn rates: its yaw PIDs' gains through the PWM scale.
#[test]
fn yaw_gains_follow_the_pids() {
    assert!((yaw_gain(FAST_YAW_KP) - 1.389).abs() < 1e-3);
    assert!((yaw_gain(SLOW_YAW_KP) - 1.620).abs() < 1e-3);
}
