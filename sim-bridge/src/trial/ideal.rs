//! The idealised rovers: they drive straight to their goals, pick a cube up as soon as the
//! gripper reaches it and read the home plate's tags whenever they are on it.

use glam::DVec2;
use rand::Rng;
use swarmcam_core::frames::wrap_angle;
use swarmcam_core::scene::HOME_SIZE_M;
use swarmcam_core::Pose2;

use super::magnetometer::magnetometer_heading;
use super::rovers::{next_waypoint, start_rovers, Nodes, Rover, Task};
use super::*;
use crate::kinematics::DiffDrive;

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

/// The idealised rovers' trial.
pub(super) fn run_ideal(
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
        score: retrieved,
        // No gripper of theirs fails, no body of theirs collides or pushes.
        ..TrialResult::default()
    })
}
