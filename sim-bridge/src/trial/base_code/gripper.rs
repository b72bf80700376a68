//! The base-code rover's gripper and the cubes it moves: an open gripper pushes the cubes in its
//! mouth ahead and they push the cubes they meet, along walls where they meet one; closing, it
//! takes the cube between its fingers. No two cubes ever overlap and none crosses a wall (a
//! rendered frame would refuse either).

use glam::DVec2;
use swarmcam_core::scene::CUBE_SIZE_M;

use super::{Process, Rover, State, World, GRIPPER_AHEAD_M, MOUTH_DEPTH_M, MOUTH_HALF_WIDTH_M};

/// The gripper: open and down during a pick-up it pushes a cube in its mouth ahead of it (and
/// whatever cubes that one then meets); closing, it takes the cube between the fingers;
/// opening, it lets go of one not yet held.
pub(super) fn handle_gripper(r: &Rover, s: &mut State, world: &mut World) {
    let searching = s.process == Process::Searching;
    let ahead = DVec2::from_angle(r.pose.heading_rad);
    if searching && s.pickup.found && !s.pickup.closed {
        for i in 0..world.cubes.len() {
            let c = world.cubes[i];
            if !world.alive[i] || c.distance(r.pose.position()) > 0.5 {
                continue;
            }
            let l = r.pose.to_local(c);
            if l.y.abs() < MOUTH_HALF_WIDTH_M
                && l.x < GRIPPER_AHEAD_M
                && l.x > GRIPPER_AHEAD_M - MOUTH_DEPTH_M
            {
                let at = r.pose.position() + ahead * GRIPPER_AHEAD_M + ahead.perp() * l.y;
                place(world, i, at, ahead);
            }
        }
    }
    if searching && s.pickup.closed && s.grasped.is_none() {
        s.grasped = (0..world.cubes.len()).find(|&i| {
            let l = r.pose.to_local(world.cubes[i]);
            world.alive[i]
                && l.y.abs() < MOUTH_HALF_WIDTH_M
                && (l.x - GRIPPER_AHEAD_M).abs() < MOUTH_DEPTH_M
        });
    }
    if searching && !s.pickup.closed && !s.holding {
        s.grasped = None;
    }
}

/// How far a cube's centre may come to a wall's inner face: half its side and a millimetre.
const CUBE_WALL_GAP_M: f64 = CUBE_SIZE_M / 2.0 + 1e-3;

/// `p` moved inside the walls, where a cube centred there would cross one (a gripper at the
/// wall pushes its cube against it, not through).
fn inside_walls(world: &World, p: DVec2) -> DVec2 {
    let half = world.arena_m / 2.0 - CUBE_WALL_GAP_M;
    p.clamp(DVec2::splat(-half), DVec2::splat(half))
}

/// Where a cube pushed along `dir` (unit) by one at `c` comes to rest just touching it: ahead
/// along `dir`, or where that crosses a wall, slid along the wall, always counter-clockwise
/// round the arena (one way for every push, so that pushes do not undo each other).
fn pushed_to(world: &World, c: DVec2, dir: DVec2) -> DVec2 {
    let d = CUBE_SIZE_M + 1e-3;
    let half = world.arena_m / 2.0 - CUBE_WALL_GAP_M;
    let ahead = c + dir * d;
    if ahead.abs().max_element() <= half {
        return ahead;
    }
    // Counter-clockwise along each wall the push crosses; in a corner, the one that leaves it.
    let crossed = |k: usize| ahead[k].abs() > half && dir[k] * ahead[k] > 0.0;
    let along = [0, 1]
        .into_iter()
        .filter(|&k| crossed(k))
        .map(|k| {
            let outward = if k == 0 {
                DVec2::X * ahead.x.signum()
            } else {
                DVec2::Y * ahead.y.signum()
            };
            outward.perp()
        })
        .find(|t| (c + *t * d).abs().max_element() <= half)
        .unwrap_or(-dir);
    inside_walls(world, c + along * d)
}

/// Moves cube `i` to `at` (inside the walls) and makes room for it ([`make_room`], pushing
/// along `dir`); where the cubes jam (against a wall, in a corner) every cube stays where it
/// was instead and this says false.
pub(super) fn place(world: &mut World, i: usize, at: DVec2, dir: DVec2) -> bool {
    let before = world.cubes.clone();
    world.cubes[i] = inside_walls(world, at);
    let ok = make_room(world, i, dir);
    if !ok {
        world.cubes = before;
    }
    ok
}

/// Cube `i` was moved: every cube it now overlaps is pushed on along `dir` (unit) to just
/// touch it (slid along a wall it would cross), and every cube those overlap, and so on;
/// false where that does not settle (the cubes jam).
fn make_room(world: &mut World, i: usize, dir: DVec2) -> bool {
    let mut moved = vec![i];
    let mut budget = world.cubes.len().pow(2);
    while let Some(a) = moved.pop() {
        let c = world.cubes[a];
        for j in 0..world.cubes.len() {
            if j != a && world.alive[j] && world.cubes[j].distance(c) < CUBE_SIZE_M {
                if budget == 0 {
                    return false;
                }
                budget -= 1;
                world.cubes[j] = pushed_to(world, c, dir);
                moved.push(j);
            }
        }
    }
    true
}

/// The nearest spot to `at` inside the walls where a cube overlaps none (rings of 1 cm out to
/// 2 m; `at` itself, walls applied, where none is free).
pub(super) fn free_spot(world: &World, at: DVec2) -> DVec2 {
    let clear = |p: DVec2| {
        world
            .cubes
            .iter()
            .zip(&world.alive)
            .all(|(c, alive)| !alive || c.distance(p) >= CUBE_SIZE_M + 1e-3)
    };
    let at = inside_walls(world, at);
    (0..=200)
        .flat_map(|ring| {
            let r = 0.01 * ring as f64;
            let n = (ring * 6).max(1);
            (0..n).map(move |k| {
                at + DVec2::from_angle(std::f64::consts::TAU * k as f64 / n as f64) * r
            })
        })
        .map(|p| inside_walls(world, p))
        .find(|p| clear(*p))
        .unwrap_or(at)
}

#[cfg(test)]
mod tests {
    use super::super::tests::gripper_world;
    use super::super::BODY_RADIUS_M;
    use super::*;
    use swarmcam_core::Pose2;

    /// A cube beside the gripper's path, nearer than the lock distance where it can no longer
    /// be centred: the fingers close on nothing, the rover backs off and gives up or retries,
    /// and nothing is taken for held.
    #[test]
    fn a_cube_outside_the_fingers_is_not_held() {
        let mut s = State::new(&Pose2::new_deg(0.0, 0.0, 0.0));
        let (mut world, mut r) = gripper_world(vec![DVec2::new(GRIPPER_AHEAD_M, 0.04)]);
        r.pose = Pose2::new_deg(0.0, 0.0, 0.0);
        s.pickup.found = true;
        s.pickup.closed = true;
        handle_gripper(&r, &mut s, &mut world);
        assert_eq!(s.grasped, None);
        world.cubes[0].y = 0.01;
        handle_gripper(&r, &mut s, &mut world);
        assert_eq!(s.grasped, Some(0));
    }

    /// Drives rover `r` with its gripper open through `poses`, checking after every step that
    /// no two cubes overlap (a rendered frame would refuse them) and that every cube stays
    /// inside the walls; returns the cubes where they ended.
    fn push_through(cubes: Vec<DVec2>, poses: &[Pose2]) -> Vec<DVec2> {
        let n = cubes.len();
        let (mut world, mut r) = gripper_world(cubes);
        let mut s = State::new(&r.pose);
        s.pickup.found = true;
        let half = world.arena_m / 2.0;
        for (k, pose) in poses.iter().enumerate() {
            r.pose = *pose;
            handle_gripper(&r, &mut s, &mut world);
            for a in 0..n {
                let c = world.cubes[a];
                assert!(
                    c.abs().max_element() + CUBE_SIZE_M / 2.0 <= half,
                    "step {k}: cube {a} at {c} crosses the wall"
                );
                for b in a + 1..n {
                    let d = c.distance(world.cubes[b]);
                    assert!(
                        d >= CUBE_SIZE_M * 0.999,
                        "step {k}: cubes {a} and {b} {d} m apart"
                    );
                }
            }
        }
        world.cubes
    }

    /// A 6 x 6 pile, 0.06 m apart, its near corner at `at`.
    fn pile(at: DVec2) -> Vec<DVec2> {
        (0..36)
            .map(|k| at + DVec2::new(0.06 * (k % 6) as f64, 0.06 * (k / 6) as f64))
            .collect()
    }

    /// A rover driving its open gripper into a pile pushes the cubes in its mouth ahead, and
    /// those push the ones they meet: no two cubes ever overlap.
    #[test]
    fn pushed_cubes_never_overlap() {
        let poses: Vec<Pose2> = (0..60)
            .map(|k| Pose2::new_deg(0.02 * k as f64, 0.01 * (k % 3) as f64, 2.0 * (k % 5) as f64))
            .collect();
        let cubes = push_through(pile(DVec2::new(0.6, -0.15)), &poses);
        let moved = cubes
            .iter()
            .filter(|c| c.x > 0.6 + 0.06 * 5.0 + 0.01)
            .count();
        assert!(moved > 0, "nothing pushed");
    }

    /// A rover pushing a pile into a wall, square on and into a corner, drives as far as the
    /// walls let its body (the trial's clamp): the cubes slide along the wall, none crosses it
    /// (a rendered frame would refuse it) and none overlaps another.
    #[test]
    fn cubes_pushed_into_a_wall_stay_inside() {
        let wall = 7.5 - BODY_RADIUS_M;
        let square_on: Vec<Pose2> = (0..60)
            .map(|k| Pose2::new_deg((6.9 + 0.01 * k as f64).min(wall), 0.1, 0.0))
            .collect();
        let cubes = push_through(pile(DVec2::new(7.13, 0.0)), &square_on);
        assert!(cubes.iter().any(|c| c.x > 7.4), "nothing reached the wall");
        assert!(
            cubes.iter().any(|c| c.x > 7.4 && c.y > 0.35),
            "nothing slid along the wall"
        );
        let corner: Vec<Pose2> = (0..60)
            .map(|k| {
                let p = (6.9 + 0.01 * k as f64).min(wall);
                Pose2::new_deg(p, p, 45.0 + 3.0 * (k % 3) as f64)
            })
            .collect();
        push_through(pile(DVec2::new(7.13, 7.13)), &corner);
    }

    /// Where the cubes cannot make room (a box that holds 3 x 3 of them, full), a push does not
    /// happen: every cube stays where it was, none overlaps.
    #[test]
    fn a_jammed_push_leaves_every_cube_where_it_was() {
        let grid: Vec<DVec2> = (0..9)
            .map(|k| {
                DVec2::new(
                    0.052 * (k % 3) as f64 - 0.052,
                    0.052 * (k / 3) as f64 - 0.052,
                )
            })
            .collect();
        let (mut world, _) = gripper_world(grid.clone());
        world.arena_m = 0.16;
        assert!(!place(&mut world, 0, DVec2::new(0.0, 0.01), DVec2::X));
        assert_eq!(world.cubes, grid);
        // With room (the 15 m arena), the same push happens.
        world.arena_m = 15.0;
        assert!(place(&mut world, 0, DVec2::new(0.0, 0.01), DVec2::X));
        assert_eq!(world.cubes[0], DVec2::new(0.0, 0.01));
    }
}
