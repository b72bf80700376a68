//! The base-code rover's gripper as the trial works it: open and down during a pick-up it pushes
//! the cubes in its mouth ahead; closing, it takes the cube between its fingers; opening, it
//! lets go of one not yet held. The cubes' own rules are the world's ([`crate::world::cubes`]).

use super::{Process, Rover, State, World};

/// The gripper: open and down during a pick-up it pushes a cube in its mouth ahead of it (and
/// whatever cubes that one then meets); closing, it takes the cube between the fingers;
/// opening, it lets go of one not yet held.
pub(super) fn handle_gripper(r: &Rover, s: &mut State, world: &mut World) {
    let searching = s.process == Process::Searching;
    if searching && s.pickup.found && !s.pickup.closed {
        world.cubes.push_in_mouth(&r.pose);
    }
    if searching && s.pickup.closed && s.grasped.is_none() {
        s.grasped = world.cubes.between_fingers(&r.pose);
    }
    if searching && !s.pickup.closed && !s.holding {
        s.grasped = None;
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::gripper_world;
    use super::*;
    use crate::world::GRIPPER_AHEAD_M;
    use glam::DVec2;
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
        world.cubes.at[0].y = 0.01;
        handle_gripper(&r, &mut s, &mut world);
        assert_eq!(s.grasped, Some(0));
    }
}
