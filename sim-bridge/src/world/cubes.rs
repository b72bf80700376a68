//! The cubes and what moves them: a gripper's mouth pushes the cubes in it ahead and they push
//! the cubes they meet, along walls where they meet one; closing fingers take the cube between
//! them; a rover's body pushes the cubes it drives into. No two cubes ever overlap and none
//! crosses a wall (a rendered frame would refuse either).

use glam::DVec2;
use swarmcam_core::scene::CUBE_SIZE_M;
use swarmcam_core::Pose2;

use super::{BODY_HALF_M, GRIPPER_AHEAD_M, MOUTH_DEPTH_M, MOUTH_HALF_WIDTH_M};

/// Where a cube is kept while in a gripper (out of every camera's and gripper's reach).
pub const AWAY: DVec2 = DVec2::splat(1e6);

/// How far a cube's centre may come to a wall's inner face: half its side and a millimetre.
const CUBE_WALL_GAP_M: f64 = CUBE_SIZE_M / 2.0 + 1e-3;

/// The arena's cubes: where each is and whether it is on the ground (not held, not taken).
#[derive(Clone, Debug, PartialEq)]
pub struct Cubes {
    /// Each cube's centre on the ground ([`AWAY`] while held).
    pub at: Vec<DVec2>,
    /// Whether it is on the ground.
    pub alive: Vec<bool>,
    /// The arena's side: its walls' inner faces stand half of it from the centre.
    pub arena_m: f64,
}

impl Cubes {
    /// Cubes at `at`, all on the ground, in an arena `arena_m` across.
    pub fn new(at: Vec<DVec2>, arena_m: f64) -> Self {
        Cubes {
            alive: vec![true; at.len()],
            at,
            arena_m,
        }
    }

    /// How many cubes there are, held or not.
    pub fn len(&self) -> usize {
        self.at.len()
    }

    /// No cubes at all.
    pub fn is_empty(&self) -> bool {
        self.at.is_empty()
    }

    /// Cube `i` taken off the ground (into a gripper).
    pub fn take(&mut self, i: usize) {
        self.alive[i] = false;
        self.at[i] = AWAY;
    }

    /// Cube `i` put down at `at`, pushed along `dir`: where the cubes there jam, at the nearest
    /// free spot instead.
    pub fn put_down(&mut self, i: usize, at: DVec2, dir: DVec2) {
        self.alive[i] = true;
        if !self.place(i, at, dir) {
            self.at[i] = self.free_spot(at);
        }
    }

    /// `p` moved inside the walls, where a cube centred there would cross one (a gripper at the
    /// wall pushes its cube against it, not through).
    pub fn inside_walls(&self, p: DVec2) -> DVec2 {
        let half = self.arena_m / 2.0 - CUBE_WALL_GAP_M;
        p.clamp(DVec2::splat(-half), DVec2::splat(half))
    }

    /// Where a cube pushed along `dir` (unit) by one at `c` comes to rest just touching it: ahead
    /// along `dir`, or where that crosses a wall, slid along the wall, always counter-clockwise
    /// round the arena (one way for every push, so that pushes do not undo each other).
    fn pushed_to(&self, c: DVec2, dir: DVec2) -> DVec2 {
        let d = CUBE_SIZE_M + 1e-3;
        let half = self.arena_m / 2.0 - CUBE_WALL_GAP_M;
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
        self.inside_walls(c + along * d)
    }

    /// Moves cube `i` to `at` (inside the walls) and makes room for it (`make_room`,
    /// pushing along `dir`); where the cubes jam (against a wall, in a corner) every cube stays
    /// where it was instead and this says false.
    pub fn place(&mut self, i: usize, at: DVec2, dir: DVec2) -> bool {
        let before = self.at.clone();
        self.at[i] = self.inside_walls(at);
        let ok = self.make_room(i, dir);
        if !ok {
            self.at = before;
        }
        ok
    }

    /// Cube `i` was moved: every cube it now overlaps is pushed on along `dir` (unit) to just
    /// touch it (slid along a wall it would cross), and every cube those overlap, and so on;
    /// false where that does not settle (the cubes jam).
    fn make_room(&mut self, i: usize, dir: DVec2) -> bool {
        let mut moved = vec![i];
        let mut budget = self.at.len().pow(2);
        while let Some(a) = moved.pop() {
            let c = self.at[a];
            for j in 0..self.at.len() {
                if j != a && self.alive[j] && self.at[j].distance(c) < CUBE_SIZE_M {
                    if budget == 0 {
                        return false;
                    }
                    budget -= 1;
                    self.at[j] = self.pushed_to(c, dir);
                    moved.push(j);
                }
            }
        }
        true
    }

    /// The nearest spot to `at` inside the walls where a cube overlaps none (rings of 1 cm out
    /// to 2 m; `at` itself, walls applied, where none is free).
    pub fn free_spot(&self, at: DVec2) -> DVec2 {
        let clear = |p: DVec2| {
            self.at
                .iter()
                .zip(&self.alive)
                .all(|(c, alive)| !alive || c.distance(p) >= CUBE_SIZE_M + 1e-3)
        };
        let at = self.inside_walls(at);
        (0..=200)
            .flat_map(|ring| {
                let r = 0.01 * ring as f64;
                let n = (ring * 6).max(1);
                (0..n).map(move |k| {
                    at + DVec2::from_angle(std::f64::consts::TAU * k as f64 / n as f64) * r
                })
            })
            .map(|p| self.inside_walls(p))
            .find(|p| clear(*p))
            .unwrap_or(at)
    }

    /// The gripper of a rover at `pose`, open and down, pushes each cube in its mouth ahead of
    /// it, to the fingers' line (and whatever cubes that one then meets).
    pub fn push_in_mouth(&mut self, pose: &Pose2) {
        let ahead = DVec2::from_angle(pose.heading_rad);
        for i in 0..self.at.len() {
            let c = self.at[i];
            if !self.alive[i] || c.distance(pose.position()) > 0.5 {
                continue;
            }
            let l = pose.to_local(c);
            if l.y.abs() < MOUTH_HALF_WIDTH_M
                && l.x < GRIPPER_AHEAD_M
                && l.x > GRIPPER_AHEAD_M - MOUTH_DEPTH_M
            {
                let at = pose.position() + ahead * GRIPPER_AHEAD_M + ahead.perp() * l.y;
                self.place(i, at, ahead);
            }
        }
    }

    /// The cube between the fingers of a rover at `pose` as they close, if any.
    pub fn between_fingers(&self, pose: &Pose2) -> Option<usize> {
        (0..self.at.len()).find(|&i| {
            let l = pose.to_local(self.at[i]);
            self.alive[i]
                && l.y.abs() < MOUTH_HALF_WIDTH_M
                && (l.x - GRIPPER_AHEAD_M).abs() < MOUTH_DEPTH_M
        })
    }

    /// The cubes a rover's body at `pose` overlaps (its collision box widened by half a cube).
    pub fn under_body(&self, pose: &Pose2) -> Vec<usize> {
        let reach = BODY_HALF_M[0].hypot(BODY_HALF_M[1]) + CUBE_SIZE_M;
        (0..self.at.len())
            .filter(|&i| self.alive[i] && self.at[i].distance(pose.position()) < reach)
            .filter(|&i| {
                let l = pose.to_local(self.at[i]);
                l.x.abs() < BODY_HALF_M[0] + CUBE_SIZE_M / 2.0
                    && l.y.abs() < BODY_HALF_M[1] + CUBE_SIZE_M / 2.0
            })
            .collect()
    }

    /// A rover's body moving from `from` to `to` pushes the cubes it now overlaps out of its way:
    /// each along the way the body's surface moved where it touches the cube, to just outside
    /// the box. False where some cube cannot move (jammed against a wall or other cubes): the
    /// body must stay at `from`, and every cube stays where it was.
    pub fn push_out_of_body(&mut self, from: &Pose2, to: &Pose2) -> bool {
        let hit = self.under_body(to);
        if hit.is_empty() {
            return true;
        }
        let before = self.at.clone();
        let half = [
            BODY_HALF_M[0] + CUBE_SIZE_M / 2.0 + 1e-3,
            BODY_HALF_M[1] + CUBE_SIZE_M / 2.0 + 1e-3,
        ];
        for i in hit {
            let c = self.at[i];
            // Where the body's point under the cube was a step ago: the way it moved.
            let local = to.to_local(c);
            let was = from.position() + DVec2::from_angle(from.heading_rad).rotate(local);
            let mut dir = (c - was).normalize_or_zero();
            if dir == DVec2::ZERO {
                dir = (c - to.position()).normalize_or(DVec2::from_angle(to.heading_rad));
            }
            // Out of the widened box along `dir`: the far side of the box from inside it.
            let Some(out) = exit_distance(c, dir, to, half) else {
                continue;
            };
            let target = c + dir * out;
            if self.inside_walls(target).distance(target) > 1e-9 || !self.place(i, target, dir) {
                self.at = before;
                return false;
            }
        }
        // A cube pushed into another pushes it too (`place`); none may end under the body.
        if !self.under_body(to).is_empty() {
            self.at = before;
            return false;
        }
        true
    }
}

/// How far from `p` (inside the box of half extents `half` around `pose`) along `dir` the
/// box's boundary is; `None` if `dir` is zero.
fn exit_distance(p: DVec2, dir: DVec2, pose: &Pose2, half: [f64; 2]) -> Option<f64> {
    let l = pose.to_local(p);
    let (s, c) = pose.heading_rad.sin_cos();
    let d = DVec2::new(c * dir.x + s * dir.y, -s * dir.x + c * dir.y);
    let mut t = f64::INFINITY;
    for k in 0..2 {
        if d[k].abs() > 1e-12 {
            let wall = half[k] * d[k].signum();
            t = t.min((wall - l[k]) / d[k]);
        }
    }
    t.is_finite().then_some(t.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::BODY_RADIUS_M;

    /// Drives a gripper open and down through `poses` in a 15 m arena, checking after every
    /// step that no two cubes overlap (a rendered frame would refuse them) and that every cube
    /// stays inside the walls; returns the cubes where they ended.
    fn push_through(cubes: Vec<DVec2>, poses: &[Pose2]) -> Vec<DVec2> {
        let mut cubes = Cubes::new(cubes, 15.0);
        for (k, pose) in poses.iter().enumerate() {
            cubes.push_in_mouth(pose);
            assert_apart_and_inside(&cubes, k);
        }
        cubes.at
    }

    fn assert_apart_and_inside(cubes: &Cubes, k: usize) {
        let half = cubes.arena_m / 2.0;
        for a in 0..cubes.len() {
            let c = cubes.at[a];
            assert!(
                c.abs().max_element() + CUBE_SIZE_M / 2.0 <= half,
                "step {k}: cube {a} at {c} crosses the wall"
            );
            for b in a + 1..cubes.len() {
                let d = c.distance(cubes.at[b]);
                assert!(
                    d >= CUBE_SIZE_M * 0.999,
                    "step {k}: cubes {a} and {b} {d} m apart"
                );
            }
        }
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
        let mut cubes = Cubes::new(grid.clone(), 0.16);
        assert!(!cubes.place(0, DVec2::new(0.0, 0.01), DVec2::X));
        assert_eq!(cubes.at, grid);
        // With room (the 15 m arena), the same push happens.
        cubes.arena_m = 15.0;
        assert!(cubes.place(0, DVec2::new(0.0, 0.01), DVec2::X));
        assert_eq!(cubes.at[0], DVec2::new(0.0, 0.01));
    }

    /// A body driving straight into cubes pushes them ahead to just past its front face; one
    /// met turning on the spot is swept aside; against the wall, the body stops and nothing
    /// moves.
    #[test]
    fn a_body_pushes_cubes_out_of_its_way() {
        let mut cubes = Cubes::new(vec![DVec2::new(0.3, 0.0), DVec2::new(0.3, 0.06)], 15.0);
        let mut pose = Pose2::new_deg(0.0, 0.0, 0.0);
        for k in 1..=40 {
            let next = Pose2::new_deg(0.01 * k as f64, 0.0, 0.0);
            assert!(cubes.push_out_of_body(&pose, &next), "step {k}");
            assert_apart_and_inside(&cubes, k);
            assert!(cubes.under_body(&next).is_empty(), "step {k}");
            pose = next;
        }
        let front = pose.x_m + BODY_HALF_M[0] + CUBE_SIZE_M / 2.0;
        assert!((cubes.at[0].x - front).abs() < 0.005, "{:?}", cubes.at);
        // Turning on the spot beside a cube at its flank sweeps it round, away from the body.
        let mut cubes = Cubes::new(vec![DVec2::new(0.14, 0.14)], 15.0);
        let mut pose = Pose2::new_deg(0.0, 0.0, 0.0);
        for k in 1..=30 {
            let next = Pose2::new_deg(0.0, 0.0, 3.0 * k as f64);
            assert!(cubes.push_out_of_body(&pose, &next), "step {k}");
            assert!(cubes.under_body(&next).is_empty(), "step {k}");
            pose = next;
        }
        // A cube jammed against the wall: the body may not move into it.
        let wall_x = 7.5 - CUBE_SIZE_M / 2.0 - 1e-3;
        let mut cubes = Cubes::new(vec![DVec2::new(wall_x, 0.0)], 15.0);
        let from = Pose2::new_deg(wall_x - 0.16, 0.0, 0.0);
        let to = Pose2::new_deg(wall_x - 0.15, 0.0, 0.0);
        assert!(!cubes.push_out_of_body(&from, &to));
        assert_eq!(cubes.at[0], DVec2::new(wall_x, 0.0));
    }

    #[test]
    fn fingers_take_only_the_cube_between_them() {
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let mut cubes = Cubes::new(vec![DVec2::new(GRIPPER_AHEAD_M, 0.04)], 15.0);
        assert_eq!(cubes.between_fingers(&pose), None);
        cubes.at[0].y = 0.01;
        assert_eq!(cubes.between_fingers(&pose), Some(0));
        cubes.take(0);
        assert_eq!(cubes.between_fingers(&pose), None);
        cubes.put_down(0, DVec2::new(1.0, 1.0), DVec2::X);
        assert_eq!(cubes.at[0], DVec2::new(1.0, 1.0));
    }
}
