//! The dataset config file: what to vary and over which ranges, as plain data (every key
//! optional, unknown keys refused), and its one validation into a [`DatasetConfig`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::camera::CameraPreset;
use crate::colour::{CCT_RANGE_K, INDOOR_CCT_RANGE_K};
use crate::error::{Error, Result};
use crate::layout::{Distribution, OFFICIAL_COUNTS};
use crate::motion::{MAX_SPEED_MPS, MAX_TURN_DEGPS};
use crate::scene::{
    GroundMaterial, Lighting, TagPrint, WallMaterial, GROUND_MATERIALS, PRELIMINARY_ARENA_M,
    WALL_MATERIALS,
};
use crate::sensor::Sensor;

/// The final round's arena side: competition rules (23.1 m, 6 rovers).
pub const FINAL_ARENA_M: f64 = 23.1;
/// The report's practice arena: four 2.4 m wall sections, 4.8 m square.
pub const PRACTICE_ARENA_M: f64 = 4.8;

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
    pub presets: Vec<Lighting>,
    /// The sun's elevation in `midday-sun` frames, degrees.
    pub sun_elevation_deg: [f64; 2],
    /// The sun's azimuth, degrees compass-style from +x towards +y.
    pub sun_azimuth_deg: [f64; 2],
    /// The sun's illuminance on a surface facing it, lux.
    pub sun_lux: [f64; 2],
    /// The colour temperature of the light in `indoor` frames (fluorescent or LED), kelvin.
    pub indoor_colour_temperature_k: [f64; 2],
}

impl Default for LightSection {
    fn default() -> Self {
        LightSection {
            presets: vec![Lighting::Indoor, Lighting::Overcast, Lighting::MiddaySun],
            sun_elevation_deg: [20.0, 75.0],
            sun_azimuth_deg: [0.0, 360.0],
            sun_lux: [100_000.0, 100_000.0],
            indoor_colour_temperature_k: INDOOR_CCT_RANGE_K,
        }
    }
}

/// `[surfaces]`: the floor and walls of each path's world, each as likely.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfacesSection {
    /// Floors drawn from: `concrete`, `gym-floor`, `carpet`, `asphalt`, `turf`, `regolith`.
    pub ground: Vec<GroundMaterial>,
    /// Wall finishes drawn from: `painted`, `plywood`, `black-plastic`.
    pub walls: Vec<WallMaterial>,
    /// Textures of each floor drawn from (their seeds 0 to variants - 1): each new one costs
    /// a frame about 0.15 s to make (a renderer keeps the last 24 it made).
    pub variants: u64,
    /// The tags' print and laminate ranges, each tag drawn from them (its seed: the path's).
    pub tags: TagPrint,
}

impl Default for SurfacesSection {
    fn default() -> Self {
        SurfacesSection {
            ground: GROUND_MATERIALS.to_vec(),
            walls: WALL_MATERIALS.to_vec(),
            variants: 2,
            tags: TagPrint {
                ink: [0.03, 0.07],
                paper: [0.78, 0.88],
                roughness: [0.25, 0.45],
                seed: 0,
            },
        }
    }
}

/// The most other rovers a frame may have: the final's six, less the camera's own.
pub const MAX_OTHER_ROVERS: u32 = 5;

/// `[other_rovers]`: other Swarmies drawn around the camera's rover, a new draw each frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OtherRoversSection {
    /// How many a frame, drawn uniformly from this range (inclusive).
    pub count: [u32; 2],
    /// How far from the camera's rover their base links stand, metres.
    pub distance_m: [f64; 2],
    /// The half-angle around the camera's heading they stand in, degrees (180: all round).
    pub bearing_deg: f64,
}

impl Default for OtherRoversSection {
    fn default() -> Self {
        OtherRoversSection {
            count: [0, 2],
            distance_m: [0.45, 1.6],
            bearing_deg: 40.0,
        }
    }
}

/// `[camera]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraSection {
    /// Camera presets drawn from, each as likely: `swarmie`, `gazebo`.
    pub presets: Vec<CameraPreset>,
    /// A fixed exposure drawn from this range, ms; omitted: the sensor's auto-exposure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exposure_ms: Option<[f64; 2]>,
    /// The shortest exposure the auto-exposure chooses, ms (from one row, 0.0654, up; longer
    /// ones wash sunlit tags out more); omitted: the camera's own (the webcam's 0.7 ms, fitted
    /// to the report's Fig. 7).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_exposure_ms: Option<f64>,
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
            presets: vec![CameraPreset::Swarmie],
            exposure_ms: None,
            min_exposure_ms: None,
            noise: true,
            polarizer_fraction: 0.0,
            jpeg_fraction: 0.0,
            jpeg_quality: [50, 95],
            rolling_shutter_ms: 0.0,
        }
    }
}

/// A label format a dataset is exported in (`[output] formats`, `dataset --formats`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Format {
    /// `coco.json`: boxes, outlines and corners as keypoints.
    Coco,
    /// `yolo/`: YOLO detection and pose labels, a text file a frame, and `data.yaml`.
    Yolo,
    /// `bop/`: BOP-style 6-DoF ground truth, visible masks, depth and the models.
    Bop,
}

impl Format {
    /// The name config files and `--formats` use.
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Coco => "coco",
            Format::Yolo => "yolo",
            Format::Bop => "bop",
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSection {
    /// Also write `exr/frame_NNNNNN.exr` (linear radiance, depth, instance ids).
    pub exr: bool,
    /// The label formats written besides each frame's label file: `coco`, `yolo`, `bop`.
    pub formats: Vec<Format>,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            exr: false,
            formats: vec![Format::Coco],
        }
    }
}

impl OutputSection {
    /// Whether `format` is among the formats.
    pub fn has(&self, format: Format) -> bool {
        self.formats.contains(&format)
    }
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
    /// Other rovers in view.
    pub other_rovers: OtherRoversSection,
    /// Floors and walls.
    pub surfaces: SurfacesSection,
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
        crate::error::parse_toml(text, path)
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
        let [lo, hi] = CCT_RANGE_K;
        range(
            ctx,
            "light.indoor_colour_temperature_k",
            l.indoor_colour_temperature_k,
            lo,
            hi,
        )?;
        f.surfaces.check(ctx)?;
        f.other_rovers.check(ctx)?;
        let c = &f.camera;
        nonempty(ctx, "camera.presets", &c.presets)?;
        for p in &c.presets {
            let mut sensor = Sensor::of(p.model().sensor);
            if let Some(ms) = c.min_exposure_ms {
                sensor = sensor
                    .with_min_exposure(ms / 1e3)
                    .map_err(|e| e.rekeyed(ctx, "camera.min_exposure_ms"))?;
            }
            if let Some(e) = c.exposure_ms {
                // A fixed exposure may be shorter than the auto-exposure's floor, down to a row.
                let (lo, hi) = (sensor.shortest_exposure_s, sensor.exposure_range_s[1]);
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
        let formats = &f.output.formats;
        if let Some(k) = (1..formats.len()).find(|&k| formats[..k].contains(&formats[k])) {
            return Err(Error::invalid(
                ctx,
                "output.formats",
                formats[k].as_str(),
                "list each format once",
            ));
        }
        Ok(DatasetConfig { file: self })
    }
}

// The checks `DatasetFile::validate` is made of.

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

impl SurfacesSection {
    fn check(&self, ctx: &str) -> Result<()> {
        nonempty(ctx, "surfaces.ground", &self.ground)?;
        nonempty(ctx, "surfaces.walls", &self.walls)?;
        self.tags.check(ctx, "surfaces.tags")?;
        if !(1..=1000).contains(&self.variants) {
            return Err(Error::invalid(
                ctx,
                "surfaces.variants",
                self.variants,
                "use 1 to 1000 textures a floor",
            ));
        }
        Ok(())
    }
}

impl OtherRoversSection {
    fn check(&self, ctx: &str) -> Result<()> {
        if !(self.count[0] <= self.count[1] && self.count[1] <= MAX_OTHER_ROVERS) {
            return Err(Error::invalid(
                ctx,
                "other_rovers.count",
                format!("[{}, {}]", self.count[0], self.count[1]),
                format!("use [low, high] with 0 <= low <= high <= {MAX_OTHER_ROVERS}"),
            ));
        }
        range(ctx, "other_rovers.distance_m", self.distance_m, 0.3, 5.0)?;
        if !(self.bearing_deg.is_finite() && (0.0..=180.0).contains(&self.bearing_deg)) {
            return Err(Error::invalid(
                ctx,
                "other_rovers.bearing_deg",
                self.bearing_deg,
                "use 0 to 180 degrees",
            ));
        }
        Ok(())
    }
}

/// A validated dataset config.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetConfig {
    pub(super) file: DatasetFile,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetFile::default()
            .validate("default dataset config")
            .unwrap_or_else(|e| unreachable!("{e}"))
    }
}

impl DatasetConfig {
    /// The file form, every default filled in.
    pub fn file(&self) -> &DatasetFile {
        &self.file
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
            (
                "[camera]\nmin_exposure_ms = 0.01\n",
                "camera.min_exposure_ms",
            ),
            (
                "[camera]\nmin_exposure_ms = nan\n",
                "camera.min_exposure_ms",
            ),
            (
                "[camera]\nmin_exposure_ms = 2.0\nexposure_ms = [1.0, 40.0]\n",
                "camera.exposure_ms",
            ),
            ("[resources]\ncounts = [100]\n", "resources.counts"),
            ("[rover]\naim_fraction = 1.5\n", "rover.aim_fraction"),
            ("[other_rovers]\ncount = [2, 1]\n", "other_rovers.count"),
            ("[surfaces]\nground = []\n", "surfaces.ground"),
            ("[surfaces]\nvariants = 0\n", "surfaces.variants"),
            (
                "[surfaces.tags]\nink = [0.5, 0.95]\n",
                "surfaces.tags.paper",
            ),
            ("[surfaces]\nground = [\"lava\"]\n", "lava"),
            ("[other_rovers]\ncount = [0, 9]\n", "other_rovers.count"),
            (
                "[other_rovers]\ndistance_m = [0.1, 1.0]\n",
                "other_rovers.distance_m",
            ),
            (
                "[other_rovers]\nbearing_deg = 200.0\n",
                "other_rovers.bearing_deg",
            ),
            ("[arena]\nkinds = [\"huge\"]\n", "huge"),
            // A value of the wrong type: the parser's message alone names no key.
            ("[camera]\nexposure_ms = \"x\"\n", "`camera.exposure_ms`"),
            ("[rover]\nspeed_mps = [0.1, \"a\"]\n", "`rover.speed_mps"),
        ] {
            let e = DatasetFile::from_toml(text, Path::new("d.toml"))
                .and_then(|f| f.validate("d.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("d.toml") && e.contains(key), "{text}: {e}");
        }
    }
}
