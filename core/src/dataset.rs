//! Synthetic datasets: the dataset config file (what to vary and over which ranges), and the
//! scenario of each frame, drawn from the config, the seed and the frame's index alone, so that
//! any frame can be made again anywhere, in any order, by any job or shard.
//!
//! A frame's scenario comes from two random streams: one per *path* (the world: arena, layout,
//! light, camera; and for random-walk paths the drive itself), one per *frame* (motion of a
//! random pose, exposure, noise seed, polariser, compression), and a third per frame for the
//! other rovers around it. With `path = "random"` every frame is its own path.

pub mod bop;
pub mod coco;
mod config;
pub mod yolo;

pub use config::*;

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, CameraPreset};
use crate::error::Result;
use crate::frames::{standard_normal, wrap_angle, Pose2};
use crate::layout::{layout, Distribution};
use crate::scene::{
    ArenaFile, CubeFile, GroundFile, GroundMaterial, HomeFile, Lighting, Rover, Scene, SceneFile,
    TagPrint, WallMaterial, WallsFile, WALL_HEIGHT_M,
};

/// The base code's random walk: 0.5 m between waypoints (`shared/REFERENCE.md`).
pub const WALK_STEP_M: f64 = 0.5;
/// The base code's random walk: each heading is drawn around the last with sigma 45 deg.
pub const WALK_HEADING_SIGMA_DEG: f64 = 45.0;
/// A rover keeps its base link this far inside the walls.
pub const WALL_MARGIN_M: f64 = 0.3;
/// Slowest drive of a random-walk path (a path drawn with speed 0 would never move).
pub const MIN_WALK_SPEED_MPS: f64 = 0.05;
/// Slowest turn of a random-walk path.
pub const MIN_WALK_TURN_DEGPS: f64 = 10.0;
/// A pose aimed at a cube points at it to within this, either way.
pub const AIM_SPREAD_DEG: f64 = 20.0;

/// Stream domains: each kind of draw has its own family of ChaCha streams.
const WORLD_DOMAIN: u64 = 0x5752_4c44; // "WRLD"
const FRAME_DOMAIN: u64 = 0x4652_4d45; // "FRME"
const ROVERS_DOMAIN: u64 = 0x524f_5652; // "ROVR"
const SURFACES_DOMAIN: u64 = 0x5355_5246; // "SURF"
const LIGHT_COLOUR_DOMAIN: u64 = 0x4343_544b; // "CCTK"
/// Tries to place each other rover clear of the cubes, the walls and the rovers before it.
const ROVER_PLACING_TRIES: usize = 16;

/// A random stream for (seed, domain, n): ChaCha8 keyed by the seed and domain, stream n.
fn stream(seed: u64, domain: u64, n: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ domain.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.set_stream(n);
    rng
}

// ---------------------------------------------------------------------------------------------
// Scenarios.

/// The sun of a frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SunScenario {
    /// Elevation, degrees.
    pub elevation_deg: f64,
    /// Azimuth, degrees compass-style from +x towards +y.
    pub azimuth_deg: f64,
    /// Illuminance on a surface facing it, lux.
    pub lux: f64,
}

/// Everything that made one frame, as its label file records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// The frame's index in the dataset.
    pub index: u64,
    /// The path it belongs to.
    pub path: u64,
    /// Its place along the path (0 for random poses).
    pub step: u64,
    /// Arena.
    pub arena: ArenaKind,
    /// Its side (the layout's, where there are no walls).
    pub arena_m: f64,
    /// Resource distribution.
    pub distribution: Distribution,
    /// Cubes asked for.
    pub cubes_requested: usize,
    /// Cubes the layout placed.
    pub cubes: usize,
    /// Seed of the layout's random stream.
    pub layout_seed: u64,
    /// Rover base link at the frame's time.
    pub x_m: f64,
    /// Rover base link at the frame's time.
    pub y_m: f64,
    /// Heading, degrees counter-clockwise from +x.
    pub heading_deg: f64,
    /// Forward speed during the exposure.
    pub speed_mps: f64,
    /// Turn rate during the exposure, counter-clockwise.
    pub turn_degps: f64,
    /// Lighting preset.
    pub lighting: Lighting,
    /// The sun, if the preset has one.
    pub sun: Option<SunScenario>,
    /// Camera preset.
    pub camera: CameraPreset,
    /// Fixed exposure, ms; `None`: auto-exposure.
    pub exposure_ms: Option<f64>,
    /// The sensor's shortest exposure, ms; `None`: its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_exposure_ms: Option<f64>,
    /// Sensor noise on.
    pub noise: bool,
    /// Through a polariser.
    pub polarizer: bool,
    /// JPEG quality, if compressed.
    pub jpeg_quality: Option<u8>,
    /// Rolling-shutter read-out, ms.
    pub rolling_shutter_ms: f64,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
    /// The other rovers around the camera's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_rovers: Vec<RoverScenario>,
    /// The floor's material.
    #[serde(default)]
    pub ground: GroundMaterial,
    /// The seed of its texture.
    #[serde(default)]
    pub ground_seed: u64,
    /// The walls' finish.
    #[serde(default)]
    pub walls: WallMaterial,
    /// The diffuse light's colour temperature (the sky's or the ceiling's), kelvin.
    #[serde(default)]
    pub ambient_colour_temperature_k: f64,
}

/// Another rover of a frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoverScenario {
    /// Its base link.
    pub x_m: f64,
    /// Its base link.
    pub y_m: f64,
    /// Its heading, degrees counter-clockwise from +x.
    pub heading_deg: f64,
}

impl Scenario {
    /// The rover pose.
    pub fn pose(&self) -> Pose2 {
        Pose2::new_deg(self.x_m, self.y_m, self.heading_deg)
    }

    /// The frame's scene: its path's world with the other rovers added.
    pub fn scene(&self, world: &PathWorld) -> Scene {
        let mut scene = world.scene.clone();
        scene.rovers = self.other_rovers.iter().map(|r| r.rover()).collect();
        scene
    }
}

impl RoverScenario {
    /// As the scene's rover.
    pub fn rover(&self) -> Rover {
        Rover {
            position_m: DVec2::new(self.x_m, self.y_m),
            heading_rad: self.heading_deg.to_radians(),
        }
    }
}

/// The world of one path: what stays the same along it.
#[derive(Clone, Debug, PartialEq)]
pub struct PathWorld {
    /// The path's number.
    pub path: u64,
    /// Arena.
    pub arena: ArenaKind,
    /// Distribution.
    pub distribution: Distribution,
    /// Cubes asked for.
    pub cubes_requested: usize,
    /// Layout seed.
    pub layout_seed: u64,
    /// Lighting preset.
    pub lighting: Lighting,
    /// Sun.
    pub sun: Option<SunScenario>,
    /// Camera preset.
    pub camera: CameraPreset,
    /// The scene to render.
    pub scene: Scene,
}

fn pick<'a, T>(rng: &mut impl Rng, v: &'a [T]) -> &'a T {
    &v[rng.random_range(0..v.len())]
}

fn uniform(rng: &mut impl Rng, r: [f64; 2]) -> f64 {
    if r[0] == r[1] {
        // Still draw, so that the stream's position does not depend on the range.
        let _: f64 = rng.random();
        r[0]
    } else {
        rng.random_range(r[0]..r[1])
    }
}

impl DatasetConfig {
    /// The path frame `index` belongs to, and its step along it.
    pub fn path_of(&self, index: u64) -> (u64, u64) {
        match self.file.rover.path {
            PathKind::Random => (index, 0),
            PathKind::RandomWalk => {
                let n = self.file.rover.frames_per_path;
                (index / n, index % n)
            }
        }
    }

    /// The world of path `path`: arena, layout, light and camera.
    pub fn world(&self, seed: u64, path: u64) -> Result<PathWorld> {
        let f = &self.file;
        let mut rng = stream(seed, WORLD_DOMAIN, path);
        let arena = *pick(&mut rng, &f.arena.kinds);
        let distribution = *pick(&mut rng, &f.resources.distributions);
        let cubes_requested = match distribution {
            Distribution::PowerLaw => 256,
            _ => *pick(&mut rng, &f.resources.counts),
        };
        let layout_seed: u64 = rng.random();
        let lighting = *pick(&mut rng, &f.light.presets);
        let sun_draw = SunScenario {
            elevation_deg: uniform(&mut rng, f.light.sun_elevation_deg),
            azimuth_deg: uniform(&mut rng, f.light.sun_azimuth_deg),
            lux: uniform(&mut rng, f.light.sun_lux),
        };
        let camera = *pick(&mut rng, &f.camera.presets);
        let preset = lighting;
        let sun = (preset == Lighting::MiddaySun).then_some(sun_draw);

        // The surfaces from a stream of their own, so that the other draws are as without them.
        let mut surfaces = stream(seed, SURFACES_DOMAIN, path);
        let ground = *pick(&mut surfaces, &f.surfaces.ground);
        let ground_seed: u64 = surfaces.random_range(0..f.surfaces.variants);
        let walls = *pick(&mut surfaces, &f.surfaces.walls);
        let tag_seed: u64 = surfaces.random();

        let size = arena.size_m();
        let mut layout_rng = ChaCha8Rng::seed_from_u64(layout_seed);
        let cubes = layout(&mut layout_rng, size, distribution, cubes_requested)?
            .into_iter()
            .map(|p| CubeFile {
                position_m: [p.x, p.y],
                yaw_deg: 0.0,
                tag_id: None,
            })
            .collect();
        let mut scene = SceneFile {
            arena: (arena != ArenaKind::None).then_some(ArenaFile {
                size_m: size,
                wall_height_m: WALL_HEIGHT_M,
            }),
            home: Some(HomeFile {
                tags: None,
                center_m: [0.0, 0.0],
            }),
            sun: None,
            ambient: None,
            cubes,
            rovers: Vec::new(),
            ground: Some(GroundFile {
                material: ground,
                seed: ground_seed,
            }),
            walls: Some(WallsFile { material: walls }),
            tags: Some(TagPrint {
                seed: tag_seed,
                ..f.surfaces.tags
            }),
        }
        .validate("dataset scene")?;
        scene.set_lighting(preset);
        if preset == Lighting::Indoor {
            // Its own stream, so that the other draws are as without it.
            let mut light = stream(seed, LIGHT_COLOUR_DOMAIN, path);
            scene.ambient_cct_k = uniform(&mut light, f.light.indoor_colour_temperature_k);
        }
        if let Some(s) = sun {
            scene.set_sun(Some(s.elevation_deg), Some(s.azimuth_deg), Some(s.lux))?;
        }
        Ok(PathWorld {
            path,
            arena,
            distribution,
            cubes_requested,
            layout_seed,
            lighting,
            sun,
            camera,
            scene,
        })
    }

    /// The scenario of frame `index`, in the world of its path (from [`DatasetConfig::world`]
    /// with the path [`DatasetConfig::path_of`] gives).
    pub fn scenario(&self, seed: u64, index: u64, world: &PathWorld) -> Result<Scenario> {
        let f = &self.file;
        let (path, step) = self.path_of(index);
        debug_assert_eq!(path, world.path);
        let cam = world.camera.model();
        let size = world.arena.size_m();
        let cubes: Vec<DVec2> = world.scene.cubes.iter().map(|c| c.position_m).collect();
        let mut frame = stream(seed, FRAME_DOMAIN, index);
        let (pose, speed_mps, turn_degps) = match f.rover.path {
            PathKind::Random => {
                let pose = self.start_pose(&mut frame, &cam, size, &cubes);
                let moving = frame.random::<f64>() < f.rover.moving_fraction;
                let speed = uniform(&mut frame, f.rover.speed_mps);
                let turn = uniform(&mut frame, f.rover.turn_degps);
                if moving {
                    (pose, speed, turn)
                } else {
                    (pose, 0.0, 0.0)
                }
            }
            PathKind::RandomWalk => {
                let mut walk = stream(seed, FRAME_DOMAIN, u64::MAX - path);
                self.walk(&mut walk, &cam, size, &cubes, step)
            }
        };
        let exposure_ms = f.camera.exposure_ms.map(|r| uniform(&mut frame, r));
        let polarizer = frame.random::<f64>() < f.camera.polarizer_fraction;
        let jpeg = frame.random::<f64>() < f.camera.jpeg_fraction;
        let q = f.camera.jpeg_quality;
        let quality = frame.random_range(q[0]..=q[1]);
        let noise_seed: u64 = frame.random();
        let other_rovers = self.other_rovers(seed, index, world, &pose);
        Ok(Scenario {
            index,
            path,
            step,
            arena: world.arena,
            arena_m: size,
            distribution: world.distribution,
            cubes_requested: world.cubes_requested,
            cubes: world.scene.cubes.len(),
            layout_seed: world.layout_seed,
            x_m: pose.x_m,
            y_m: pose.y_m,
            heading_deg: pose.heading_rad.to_degrees(),
            speed_mps,
            turn_degps,
            lighting: world.lighting,
            sun: world.sun,
            camera: world.camera,
            exposure_ms,
            min_exposure_ms: f.camera.min_exposure_ms,
            noise: f.camera.noise,
            polarizer,
            jpeg_quality: jpeg.then_some(quality),
            rolling_shutter_ms: f.camera.rolling_shutter_ms,
            noise_seed,
            other_rovers,
            ground: world.scene.ground.0,
            ground_seed: world.scene.ground.1,
            walls: world.scene.walls,
            ambient_colour_temperature_k: world.scene.ambient_cct_k,
        })
    }

    /// The other rovers of frame `index` around the camera's rover at `pose`: how many, where
    /// and facing where drawn from their own stream; each placed clear of the walls, the cubes,
    /// the camera's rover and the others, or left out after [`ROVER_PLACING_TRIES`].
    fn other_rovers(
        &self,
        seed: u64,
        index: u64,
        world: &PathWorld,
        pose: &Pose2,
    ) -> Vec<RoverScenario> {
        let o = &self.file.other_rovers;
        let mut rng = stream(seed, ROVERS_DOMAIN, index);
        let count = rng.random_range(o.count[0]..=o.count[1]);
        let me = Rover {
            position_m: pose.position(),
            heading_rad: pose.heading_rad,
        };
        let half = world.scene.arena.map(|a| a.size_m / 2.0);
        let mut placed: Vec<Rover> = vec![me];
        for _ in 0..count {
            for _ in 0..ROVER_PLACING_TRIES {
                let distance = uniform(&mut rng, o.distance_m);
                let bearing = rng.random_range(-1.0..=1.0) * o.bearing_deg.to_radians();
                let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let r = Rover {
                    position_m: me.position_m
                        + DVec2::from_angle(pose.heading_rad + bearing) * distance,
                    heading_rad: heading,
                };
                if crate::scene::rover_fits(&r, &world.scene.cubes, &placed, half) {
                    placed.push(r);
                    break;
                }
            }
        }
        placed[1..]
            .iter()
            .map(|r| RoverScenario {
                x_m: r.position_m.x,
                y_m: r.position_m.y,
                heading_deg: r.heading_rad.to_degrees(),
            })
            .collect()
    }

    /// A pose inside the walls: looking at a cube (at `aim_distance_m`, within
    /// [`AIM_SPREAD_DEG`]) for `aim_fraction` of draws, else anywhere facing anywhere.
    fn start_pose(
        &self,
        rng: &mut impl Rng,
        cam: &CameraModel,
        size: f64,
        cubes: &[DVec2],
    ) -> Pose2 {
        let r = &self.file.rover;
        let inside = size / 2.0 - WALL_MARGIN_M;
        let aim = rng.random::<f64>() < r.aim_fraction;
        // Draw both kinds every time, so that the stream's use is fixed.
        let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let distance = uniform(rng, r.aim_distance_m);
        let spread = rng
            .random_range(-AIM_SPREAD_DEG..AIM_SPREAD_DEG)
            .to_radians();
        let anywhere = DVec2::new(
            rng.random_range(-inside..inside),
            rng.random_range(-inside..inside),
        );
        if aim && !cubes.is_empty() {
            for _ in 0..32 {
                let c = *pick(rng, cubes);
                let ahead = distance + cam.mount.forward_m;
                let dir = DVec2::from_angle(heading);
                let base = c - dir * ahead - dir.perp() * cam.mount.left_m;
                if base.abs().max_element() <= inside {
                    return Pose2 {
                        x_m: base.x,
                        y_m: base.y,
                        heading_rad: heading + spread,
                    };
                }
            }
        }
        Pose2 {
            x_m: anywhere.x,
            y_m: anywhere.y,
            heading_rad: heading,
        }
    }

    /// The pose and motion `step` frames along a random walk: the base code's search, a
    /// waypoint every [`WALK_STEP_M`] with the heading drawn around the last (sigma
    /// [`WALK_HEADING_SIGMA_DEG`]), turning on the spot and then driving, at one speed and one
    /// turn rate for the path; waypoints outside the walls are drawn again.
    fn walk(
        &self,
        rng: &mut impl Rng,
        cam: &CameraModel,
        size: f64,
        cubes: &[DVec2],
        step: u64,
    ) -> (Pose2, f64, f64) {
        let r = &self.file.rover;
        let inside = size / 2.0 - WALL_MARGIN_M;
        let mut pose = self.start_pose(rng, cam, size, cubes);
        let speed = uniform(rng, r.speed_mps).abs().max(MIN_WALK_SPEED_MPS);
        let max_turn = r.turn_degps[0].abs().max(r.turn_degps[1].abs());
        let turn = rng
            .random_range(0.0..=max_turn.max(MIN_WALK_TURN_DEGPS))
            .max(MIN_WALK_TURN_DEGPS)
            .to_radians();
        let mut t = step as f64 * r.frame_interval_s;
        loop {
            // The next waypoint's heading.
            let mut heading = pose.heading_rad;
            for k in 0..=20 {
                heading = if k == 20 {
                    // Towards the centre.
                    (-pose.position()).to_angle()
                } else {
                    pose.heading_rad + standard_normal(rng) * WALK_HEADING_SIGMA_DEG.to_radians()
                };
                let next = pose.position() + DVec2::from_angle(heading) * WALK_STEP_M;
                if next.abs().max_element() <= inside {
                    break;
                }
            }
            // The shorter way round; headings stay continuous along the path.
            let dh = wrap_angle(heading - pose.heading_rad);
            let heading = pose.heading_rad + dh;
            let turn_s = dh.abs() / turn;
            if t < turn_s {
                let h = pose.heading_rad + dh.signum() * turn * t;
                let p = Pose2 {
                    heading_rad: h,
                    ..pose
                };
                return (p, 0.0, (dh.signum() * turn).to_degrees());
            }
            t -= turn_s;
            let drive_s = WALK_STEP_M / speed;
            let dir = DVec2::from_angle(heading);
            if t < drive_s {
                let p = pose.position() + dir * speed * t;
                return (
                    Pose2 {
                        x_m: p.x,
                        y_m: p.y,
                        heading_rad: heading,
                    },
                    speed,
                    0.0,
                );
            }
            t -= drive_s;
            let p = pose.position() + dir * WALK_STEP_M;
            pose = Pose2 {
                x_m: p.x,
                y_m: p.y,
                heading_rad: heading,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_frame_depends_only_on_seed_and_index() {
        let c = DatasetConfig::default();
        let frame = |seed, i| {
            let (path, _) = c.path_of(i);
            let w = c.world(seed, path).unwrap();
            c.scenario(seed, i, &w).unwrap()
        };
        let a: Vec<_> = (0..12).map(|i| frame(7, i)).collect();
        // In reverse order, one at a time: the same.
        for i in (0..12).rev() {
            assert_eq!(frame(7, i), a[i as usize]);
        }
        assert_ne!(frame(8, 3), a[3]);
        // The default mixes conditions.
        let many: Vec<_> = (0..60).map(|i| frame(1, i)).collect();
        for l in [Lighting::Indoor, Lighting::Overcast, Lighting::MiddaySun] {
            assert!(many.iter().any(|s| s.lighting == l), "no {l:?}");
        }
        assert!(many
            .iter()
            .any(|s| s.speed_mps != 0.0 || s.turn_degps != 0.0));
        assert!(many
            .iter()
            .any(|s| s.speed_mps == 0.0 && s.turn_degps == 0.0));
        for s in &many {
            let inside = s.arena_m / 2.0 - WALL_MARGIN_M + 1e-9;
            assert!(s.x_m.abs() <= inside && s.y_m.abs() <= inside, "{s:?}");
        }
    }

    #[test]
    fn aimed_poses_look_at_a_cube() {
        let text = "[rover]\naim_fraction = 1.0\naim_distance_m = [0.4, 0.8]\n";
        let c = DatasetFile::from_toml(text, Path::new("a.toml"))
            .unwrap()
            .validate("a")
            .unwrap();
        let cam = CameraModel::swarmie();
        // The spread turns the rover about its base link, which swings the lens (ahead of it)
        // aside: a few more degrees off the axis.
        let tolerance_deg = AIM_SPREAD_DEG + 6.0;
        for i in 0..30 {
            let w = c.world(5, i).unwrap();
            let s = c.scenario(5, i, &w).unwrap();
            let pose = s.pose();
            let dir = DVec2::from_angle(pose.heading_rad);
            let lens = pose.position() + dir * cam.mount.forward_m + dir.perp() * cam.mount.left_m;
            let seen = w.scene.cubes.iter().any(|cube| {
                let v = cube.position_m - lens;
                let off = dir.angle_to(v).to_degrees().abs();
                off <= tolerance_deg && (0.35..=0.81).contains(&v.dot(dir))
            });
            assert!(
                seen || w.scene.cubes.is_empty(),
                "frame {i}: no cube ahead of {s:?}"
            );
        }
    }

    #[test]
    fn a_random_walk_is_a_plausible_drive() {
        let text = "[rover]\npath = \"random-walk\"\nframes_per_path = 40\n";
        let c = DatasetFile::from_toml(text, Path::new("w.toml"))
            .unwrap()
            .validate("w")
            .unwrap();
        let w = c.world(3, 0).unwrap();
        let frames: Vec<_> = (0..40).map(|i| c.scenario(3, i, &w).unwrap()).collect();
        let dt = c.file().rover.frame_interval_s;
        for p in frames.windows(2) {
            let (a, b) = (&p[0], &p[1]);
            let moved = DVec2::new(b.x_m - a.x_m, b.y_m - a.y_m).length();
            // Never faster than the path's speed, never a jump.
            assert!(moved <= 0.3 * dt + 1e-9, "{moved} m in one frame");
            let turned = (b.heading_deg - a.heading_deg).abs();
            assert!(turned <= 90.0 * dt + 1e-6, "{turned} deg in one frame");
        }
        let travelled = DVec2::new(
            frames[39].x_m - frames[0].x_m,
            frames[39].y_m - frames[0].y_m,
        )
        .length();
        assert!(travelled > 0.05, "the walk did not move");
        // Frames of one path share its world; the next path has its own.
        assert!(frames
            .iter()
            .all(|s| s.layout_seed == frames[0].layout_seed));
        assert_eq!(c.path_of(40), (1, 0));
    }
}
