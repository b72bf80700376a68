//! Synthetic datasets: the dataset config file (what to vary and over which ranges), and the
//! scenario of each frame, drawn from the config, the seed and the frame's index alone, so that
//! any frame can be made again anywhere, in any order, by any job or shard.
//!
//! A frame's scenario comes from two random streams: one per *path* (the world: arena, layout,
//! light, camera; and for random-walk paths the drive itself), one per *frame* (motion of a
//! random pose, exposure, noise seed, polariser, compression). With `path = "random"` every
//! frame is its own path.

pub mod coco;

use std::path::Path;

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::camera::CameraModel;
use crate::error::{Error, Result};
use crate::frames::Pose2;
use crate::layout::{layout, Distribution, OFFICIAL_COUNTS};
use crate::motion::{MAX_SPEED_MPS, MAX_TURN_DEGPS};
use crate::scene::{
    ArenaFile, CubeFile, HomeFile, Lighting, Scene, SceneFile, PRELIMINARY_ARENA_M, WALL_HEIGHT_M,
};
use crate::sensor::Sensor;

/// The final round's arena side: competition rules (23.1 m, 6 rovers).
pub const FINAL_ARENA_M: f64 = 23.1;
/// The report's practice arena: four 2.4 m wall sections, 4.8 m square.
pub const PRACTICE_ARENA_M: f64 = 4.8;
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

/// A random stream for (seed, domain, n): ChaCha8 keyed by the seed and domain, stream n.
fn stream(seed: u64, domain: u64, n: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ domain.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.set_stream(n);
    rng
}

// ---------------------------------------------------------------------------------------------
// The file.

/// Which arena a frame is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArenaKind {
    /// The preliminary round's 15 m square.
    Preliminary,
    /// The final round's 23.1 m square.
    Final,
    /// The report's 4.8 m practice arena.
    Practice,
    /// No walls (cubes laid out over 15 m of open ground).
    None,
}

impl ArenaKind {
    /// The side of the square the cubes are laid out in.
    pub fn size_m(self) -> f64 {
        match self {
            ArenaKind::Preliminary | ArenaKind::None => PRELIMINARY_ARENA_M,
            ArenaKind::Final => FINAL_ARENA_M,
            ArenaKind::Practice => PRACTICE_ARENA_M,
        }
    }
}

/// How rover poses are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PathKind {
    /// Every frame a pose of its own.
    Random,
    /// The base code's random walk, `frames_per_path` frames a path.
    RandomWalk,
}

/// `[arena]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArenaSection {
    /// Arenas drawn from, each as likely.
    pub kinds: Vec<ArenaKind>,
}

impl Default for ArenaSection {
    fn default() -> Self {
        ArenaSection {
            kinds: vec![
                ArenaKind::Preliminary,
                ArenaKind::Final,
                ArenaKind::Practice,
            ],
        }
    }
}

/// `[resources]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResourcesSection {
    /// Distributions drawn from, each as likely.
    pub distributions: Vec<Distribution>,
    /// Cube counts drawn from (the official 256, 128, 64, 32, 16; the power law is always 256).
    pub counts: Vec<usize>,
}

impl Default for ResourcesSection {
    fn default() -> Self {
        ResourcesSection {
            distributions: vec![
                Distribution::Uniform,
                Distribution::Clustered,
                Distribution::PowerLaw,
            ],
            counts: vec![256],
        }
    }
}

/// `[rover]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoverSection {
    /// `random` poses, or `random-walk` paths (consecutive frames a plausible drive).
    pub path: PathKind,
    /// Frames a random-walk path.
    pub frames_per_path: u64,
    /// Time between a path's frames, seconds.
    pub frame_interval_s: f64,
    /// Share of poses (random poses, and walk starts) placed to look at a cube.
    pub aim_fraction: f64,
    /// How far ahead of the camera an aimed-at cube is, metres.
    pub aim_distance_m: [f64; 2],
    /// Share of random poses that are moving during the exposure.
    pub moving_fraction: f64,
    /// Forward speed range, m/s (of moving random poses; a walk drives at one speed drawn
    /// from it).
    pub speed_mps: [f64; 2],
    /// Turn rate range, degrees a second counter-clockwise (of moving random poses; a walk
    /// turns at one rate drawn from its magnitudes).
    pub turn_degps: [f64; 2],
}

impl Default for RoverSection {
    fn default() -> Self {
        RoverSection {
            path: PathKind::Random,
            frames_per_path: 50,
            frame_interval_s: 0.2,
            aim_fraction: 0.8,
            aim_distance_m: [0.25, 1.2],
            moving_fraction: 0.5,
            speed_mps: [0.0, 0.3],
            turn_degps: [-90.0, 90.0],
        }
    }
}

/// `[light]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightSection {
    /// Lighting presets drawn from, each as likely: `indoor`, `overcast`, `midday-sun`.
    pub presets: Vec<String>,
    /// The sun's elevation in `midday-sun` frames, degrees.
    pub sun_elevation_deg: [f64; 2],
    /// The sun's azimuth, degrees compass-style from +x towards +y.
    pub sun_azimuth_deg: [f64; 2],
    /// The sun's illuminance on a surface facing it, lux.
    pub sun_lux: [f64; 2],
}

impl Default for LightSection {
    fn default() -> Self {
        LightSection {
            presets: vec!["indoor".into(), "overcast".into(), "midday-sun".into()],
            sun_elevation_deg: [20.0, 75.0],
            sun_azimuth_deg: [0.0, 360.0],
            sun_lux: [100_000.0, 100_000.0],
        }
    }
}

/// `[camera]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraSection {
    /// Camera presets drawn from, each as likely: `swarmie`, `gazebo`.
    pub presets: Vec<String>,
    /// A fixed exposure drawn from this range, ms; omitted: the sensor's auto-exposure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exposure_ms: Option<[f64; 2]>,
    /// The sensor's random noise (shot, read, output) on or off.
    pub noise: bool,
    /// Share of frames through a linear polariser.
    pub polarizer_fraction: f64,
    /// Share of frames passed through JPEG (the webcam's MJPEG stream).
    pub jpeg_fraction: f64,
    /// Their JPEG quality range.
    pub jpeg_quality: [u8; 2],
    /// Rolling-shutter read-out time, ms (0: global shutter).
    pub rolling_shutter_ms: f64,
}

impl Default for CameraSection {
    fn default() -> Self {
        CameraSection {
            presets: vec!["swarmie".into()],
            exposure_ms: None,
            noise: true,
            polarizer_fraction: 0.0,
            jpeg_fraction: 0.0,
            jpeg_quality: [50, 95],
            rolling_shutter_ms: 0.0,
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSection {
    /// Also write `exr/frame_NNNNNN.exr` (linear radiance, depth, instance ids).
    pub exr: bool,
}

/// A dataset config file; every key optional, every range with a default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetFile {
    /// Arenas.
    pub arena: ArenaSection,
    /// Resource layouts.
    pub resources: ResourcesSection,
    /// Rover poses and motion.
    pub rover: RoverSection,
    /// Lighting.
    pub light: LightSection,
    /// Camera and sensor.
    pub camera: CameraSection,
    /// Extra outputs.
    pub output: OutputSection,
}

impl DatasetFile {
    /// Parses TOML text; `path` names it in messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        toml::from_str(text).map_err(|e| crate::error::toml_error(&e, text, path))
    }

    /// Reads and parses a file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        })?;
        Self::from_toml(&text, path)
    }

    /// As TOML text, every key written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every value; `ctx` names the file in messages.
    pub fn validate(self, ctx: &str) -> Result<DatasetConfig> {
        fn nonempty<T>(ctx: &str, key: &str, v: &[T]) -> Result<()> {
            if v.is_empty() {
                return Err(Error::invalid(ctx, key, "[]", "list at least one"));
            }
            Ok(())
        }
        fn range(ctx: &str, key: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<()> {
            let ok = r.iter().all(|v| v.is_finite() && (lo..=hi).contains(v)) && r[0] <= r[1];
            if !ok {
                return Err(Error::invalid(
                    ctx,
                    key,
                    format!("[{}, {}]", r[0], r[1]),
                    format!("use [low, high] with {lo} <= low <= high <= {hi}"),
                ));
            }
            Ok(())
        }
        fn fraction(ctx: &str, key: &str, v: f64) -> Result<()> {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(Error::invalid(ctx, key, v, "use a fraction from 0 to 1"));
            }
            Ok(())
        }
        let f = &self;
        nonempty(ctx, "arena.kinds", &f.arena.kinds)?;
        nonempty(ctx, "resources.distributions", &f.resources.distributions)?;
        nonempty(ctx, "resources.counts", &f.resources.counts)?;
        for &c in &f.resources.counts {
            if !OFFICIAL_COUNTS.contains(&c) {
                return Err(Error::invalid(
                    ctx,
                    "resources.counts",
                    c,
                    "use 256, 128, 64, 32 or 16 (the official generator's counts)",
                ));
            }
        }
        let r = &f.rover;
        if !(1..=1_000_000).contains(&r.frames_per_path) {
            return Err(Error::invalid(
                ctx,
                "rover.frames_per_path",
                r.frames_per_path,
                "use 1 to 1000000",
            ));
        }
        if !(r.frame_interval_s.is_finite()
            && r.frame_interval_s > 0.0
            && r.frame_interval_s <= 60.0)
        {
            return Err(Error::invalid(
                ctx,
                "rover.frame_interval_s",
                r.frame_interval_s,
                "use more than 0 and at most 60 seconds",
            ));
        }
        fraction(ctx, "rover.aim_fraction", r.aim_fraction)?;
        range(ctx, "rover.aim_distance_m", r.aim_distance_m, 0.05, 5.0)?;
        fraction(ctx, "rover.moving_fraction", r.moving_fraction)?;
        range(
            ctx,
            "rover.speed_mps",
            r.speed_mps,
            -MAX_SPEED_MPS,
            MAX_SPEED_MPS,
        )?;
        range(
            ctx,
            "rover.turn_degps",
            r.turn_degps,
            -MAX_TURN_DEGPS,
            MAX_TURN_DEGPS,
        )?;
        let l = &f.light;
        nonempty(ctx, "light.presets", &l.presets)?;
        for p in &l.presets {
            Lighting::from_name(p).map_err(|_| {
                Error::invalid(
                    ctx,
                    "light.presets",
                    p,
                    "use indoor, overcast or midday-sun",
                )
            })?;
        }
        range(
            ctx,
            "light.sun_elevation_deg",
            l.sun_elevation_deg,
            0.0,
            90.0,
        )?;
        range(
            ctx,
            "light.sun_azimuth_deg",
            l.sun_azimuth_deg,
            -360.0,
            720.0,
        )?;
        range(ctx, "light.sun_lux", l.sun_lux, 0.0, 1.0e6)?;
        let c = &f.camera;
        nonempty(ctx, "camera.presets", &c.presets)?;
        for p in &c.presets {
            if !matches!(p.as_str(), "swarmie" | "gazebo") {
                return Err(Error::invalid(
                    ctx,
                    "camera.presets",
                    p,
                    "use swarmie or gazebo",
                ));
            }
            if let Some(e) = c.exposure_ms {
                let [lo, hi] = Sensor::for_camera(p).exposure_range_s;
                range(ctx, "camera.exposure_ms", e, lo * 1e3, hi.min(1.0) * 1e3)?;
            }
        }
        fraction(ctx, "camera.polarizer_fraction", c.polarizer_fraction)?;
        fraction(ctx, "camera.jpeg_fraction", c.jpeg_fraction)?;
        let q = c.jpeg_quality;
        if !(1 <= q[0] && q[0] <= q[1] && q[1] <= 100) {
            return Err(Error::invalid(
                ctx,
                "camera.jpeg_quality",
                format!("[{}, {}]", q[0], q[1]),
                "use [low, high] with 1 <= low <= high <= 100",
            ));
        }
        if !(c.rolling_shutter_ms.is_finite() && (0.0..=1000.0).contains(&c.rolling_shutter_ms)) {
            return Err(Error::invalid(
                ctx,
                "camera.rolling_shutter_ms",
                c.rolling_shutter_ms,
                "use 0 (global shutter) to 1000 ms",
            ));
        }
        Ok(DatasetConfig { file: self })
    }
}

// ---------------------------------------------------------------------------------------------
// The validated config and its scenarios.

/// A validated dataset config.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetConfig {
    file: DatasetFile,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetFile::default()
            .validate("default dataset config")
            .unwrap_or_else(|e| unreachable!("{e}"))
    }
}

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
    pub lighting: String,
    /// The sun, if the preset has one.
    pub sun: Option<SunScenario>,
    /// Camera preset.
    pub camera: String,
    /// Fixed exposure, ms; `None`: auto-exposure.
    pub exposure_ms: Option<f64>,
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
}

impl Scenario {
    /// The rover pose.
    pub fn pose(&self) -> Pose2 {
        Pose2::new_deg(self.x_m, self.y_m, self.heading_deg)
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
    pub lighting: String,
    /// Sun.
    pub sun: Option<SunScenario>,
    /// Camera preset.
    pub camera: String,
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

/// Standard normal by Box-Muller.
fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl DatasetConfig {
    /// The file form, every default filled in.
    pub fn file(&self) -> &DatasetFile {
        &self.file
    }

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
        let lighting = pick(&mut rng, &f.light.presets).clone();
        let sun_draw = SunScenario {
            elevation_deg: uniform(&mut rng, f.light.sun_elevation_deg),
            azimuth_deg: uniform(&mut rng, f.light.sun_azimuth_deg),
            lux: uniform(&mut rng, f.light.sun_lux),
        };
        let camera = pick(&mut rng, &f.camera.presets).clone();
        let preset = Lighting::from_name(&lighting)?;
        let sun = (preset == Lighting::MiddaySun).then_some(sun_draw);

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
                center_m: [0.0, 0.0],
            }),
            sun: None,
            ambient: None,
            cubes,
        }
        .validate("dataset scene")?;
        scene.set_lighting(preset);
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
        let cam = CameraModel::from_name_or_file(&world.camera)?;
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
            lighting: world.lighting.clone(),
            sun: world.sun,
            camera: world.camera.clone(),
            exposure_ms,
            noise: f.camera.noise,
            polarizer,
            jpeg_quality: jpeg.then_some(quality),
            rolling_shutter_ms: f.camera.rolling_shutter_ms,
            noise_seed,
        })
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
                    pose.heading_rad + normal(rng) * WALK_HEADING_SIGMA_DEG.to_radians()
                };
                let next = pose.position() + DVec2::from_angle(heading) * WALK_STEP_M;
                if next.abs().max_element() <= inside {
                    break;
                }
            }
            // The shorter way round; headings stay continuous along the path.
            let dh = (heading - pose.heading_rad + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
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

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = DatasetConfig::default();
        let text = c.file().to_toml();
        let back = DatasetFile::from_toml(&text, Path::new("x.toml"))
            .unwrap()
            .validate("x")
            .unwrap();
        assert_eq!(back, c);
        // An empty file is the default config.
        let empty = DatasetFile::from_toml("", Path::new("e.toml"))
            .unwrap()
            .validate("e")
            .unwrap();
        assert_eq!(empty, c);
    }

    #[test]
    fn bad_keys_and_values_are_named() {
        let e = DatasetFile::from_toml("[rover]\nspeed = 1\n", Path::new("d.toml")).unwrap_err();
        assert!(
            e.to_string().contains("d.toml") && e.to_string().contains("speed"),
            "{e}"
        );
        for (text, key) in [
            ("[rover]\nspeed_mps = [0.5, 0.1]\n", "rover.speed_mps"),
            ("[light]\npresets = [\"dusk\"]\n", "light.presets"),
            ("[camera]\npresets = []\n", "camera.presets"),
            ("[camera]\nexposure_ms = [0.0, 1.0]\n", "camera.exposure_ms"),
            ("[resources]\ncounts = [100]\n", "resources.counts"),
            ("[rover]\naim_fraction = 1.5\n", "rover.aim_fraction"),
            ("[arena]\nkinds = [\"huge\"]\n", "huge"),
        ] {
            let e = DatasetFile::from_toml(text, Path::new("d.toml"))
                .and_then(|f| f.validate("d.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("d.toml") && e.contains(key), "{text}: {e}");
        }
    }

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
        for l in ["indoor", "overcast", "midday-sun"] {
            assert!(many.iter().any(|s| s.lighting == l), "no {l}");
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
