//! The rovers both behaviours drive: what each knows and is doing, where they start (each with
//! its own random stream, magnetometer and sector), and the searches' next waypoints.

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swarmcam_core::frames::standard_normal;
use swarmcam_core::scene::rover_start_poses;
use swarmcam_core::Pose2;

use super::magnetometer::{calibrate, HARD_IRON_FRACTION};
use super::{Magnetometer, Search, TrialConfig, MAX_NODE_M, WALK_SIGMA_RAD, WALK_STEP_M};

/// What a rover is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Task {
    /// Searching towards a goal (believed world position).
    Search(DVec2),
    /// Going for a seen cube (index into the arena's cubes), at its believed position.
    Fetch(usize, DVec2),
    /// Carrying a cube home.
    Home,
}

/// One rover: where it is, what it believes, what it is doing, its random stream and its
/// magnetometer.
pub(super) struct Rover {
    /// Where it truly is.
    pub(super) pose: Pose2,
    /// Where it believes it is (dead reckoning with the magnetometer's heading).
    pub(super) believed: DVec2,
    pub(super) task: Task,
    /// Holding a cube.
    pub(super) carrying: bool,
    pub(super) rng: ChaCha8Rng,
    /// Node of the weighted search it is heading to.
    pub(super) node: Option<usize>,
    /// Its sector of the arena: the two directions from home that bound it.
    pub(super) region: (DVec2, DVec2),
    /// Hard-iron offset its heading sees, and the offset its calibration removes.
    pub(super) hard_iron: DVec2,
    pub(super) calibration: DVec2,
    /// The speed and turn rate it drove last step (what its camera's exposure sees).
    pub(super) last_command: (f64, f64),
}

/// The weighted search's nodes: the arena split into quadrants until they are at most
/// [`MAX_NODE_M`] wide; centres and weights.
pub(super) struct Nodes {
    pub(super) size_m: f64,
    pub(super) n: usize,
    pub(super) weights: Vec<f64>,
}

impl Nodes {
    pub(super) fn new(arena_m: f64) -> Self {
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

    pub(super) fn centre(&self, k: usize, arena_m: f64) -> DVec2 {
        let (i, j) = (k % self.n, k / self.n);
        DVec2::new(
            -arena_m / 2.0 + (i as f64 + 0.5) * self.size_m,
            -arena_m / 2.0 + (j as f64 + 0.5) * self.size_m,
        )
    }

    pub(super) fn of(&self, p: DVec2, arena_m: f64) -> usize {
        let f = |v: f64| {
            (((v + arena_m / 2.0) / self.size_m).floor() as i64).clamp(0, self.n as i64 - 1)
                as usize
        };
        f(p.y) * self.n + f(p.x)
    }

    /// Tags seen at `p`: its node up by 1, its neighbours by 0.5.
    pub(super) fn raise(&mut self, p: DVec2, arena_m: f64) {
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

/// The rovers at their start poses, each with its own random stream, magnetometer and sector.
pub(super) fn start_rovers(config: &TrialConfig) -> Vec<Rover> {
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
pub(super) fn next_waypoint(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_are_at_most_0_8_m() {
        let n = Nodes::new(15.0);
        assert!(n.size_m <= MAX_NODE_M && n.size_m * 2.0 > MAX_NODE_M);
        assert_eq!(n.of(n.centre(37, 15.0), 15.0), 37);
    }
}
