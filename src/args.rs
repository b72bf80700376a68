//! Arguments several commands share, and printing to standard output.

use std::path::Path;

use anyhow::{anyhow, bail, Result};
use clap::Args;

use swarmcam_core::scene::Lighting;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{Shot, ShotSpec};

/// Writes a line to standard output; a closed pipe (`swarmcam ... | head`) is not an error.
pub fn say(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{args}");
}

/// `println!` that never panics on a closed standard output.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::args::say(format_args!($($t)*)) };
}

/// `--adapter`, shared by every command that opens a GPU.
#[derive(Args)]
pub struct GpuArgs {
    /// Use the Vulkan adapter whose name contains this (also SWARMCAM_ADAPTER).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

/// The scene's light, from the command line.
#[derive(Args)]
pub struct LightArgs {
    /// A lighting preset replacing the scene's: `indoor` (300 lux), `overcast` (10,000 lux of
    /// sky), `midday-sun` (100,000 lux of sun at 71 deg plus 15,000 lux of sky).
    #[arg(long, value_name = "PRESET", value_enum)]
    pub lighting: Option<Lighting>,
    /// Sun elevation, degrees (below 0: night).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub sun_elevation: Option<f64>,
    /// Sun azimuth, degrees compass-style from +x towards +y.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub sun_azimuth: Option<f64>,
    /// Sun illuminance on a surface facing it, lux.
    #[arg(long, value_name = "LUX", allow_hyphen_values = true)]
    pub sun_lux: Option<f64>,
}

impl LightArgs {
    /// Applies the preset, then the explicit sun values, to `scene`.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(preset) = self.lighting {
            scene.set_lighting(preset);
        }
        scene.set_sun(self.sun_elevation, self.sun_azimuth, self.sun_lux)?;
        Ok(())
    }
}

/// The rover's motion, the exposure and the noise seed.
#[derive(Args)]
pub struct ShutterArgs {
    /// Forward speed during the exposure, m/s (motion blur).
    #[arg(
        long,
        value_name = "MPS",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub speed: f64,
    /// Turn rate during the exposure, degrees a second counter-clockwise (motion blur).
    #[arg(
        long,
        value_name = "DEG_PER_S",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub turn: f64,
    #[command(flatten)]
    pub sensor: SensorArgs,
}

/// The exposure, the sensor's options and the noise seed: everything of a shot but the motion.
#[derive(Args)]
pub struct SensorArgs {
    /// Exposure time in milliseconds (default: the sensor's auto-exposure for the scene).
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    pub exposure_ms: Option<f64>,
    /// The shortest exposure the auto-exposure chooses, milliseconds (default: the camera's
    /// own; the webcam's 0.7 ms is fitted to the report's noon wash-out, its Fig. 7; 0.065,
    /// one row, is the sensor's floor); a longer one over-exposes the sun more.
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    pub min_exposure_ms: Option<f64>,
    /// Seed of the sensor noise: the same seed gives the same image.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Compress the image as the webcam's MJPEG stream does, at this JPEG quality (1 to 100).
    #[arg(long, value_name = "Q")]
    pub jpeg_quality: Option<u8>,
    /// A linear polariser in front of the lens (sunglasses): passes 45 % of unpolarised light
    /// and little of the s-polarised glare.
    #[arg(long)]
    pub polarizer: bool,
    /// Rolling shutter: milliseconds from reading the top row to reading the bottom row (0, the
    /// default, is a global shutter; a VGA webcam at 30 frames/s reads out over about 31 ms).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub rolling_shutter_ms: f64,
}

impl SensorArgs {
    /// The shot spec of these arguments, moving at `speed_mps` and turning at `turn_degps`.
    pub fn spec(&self, speed_mps: f64, turn_degps: f64) -> ShotSpec {
        ShotSpec {
            polarizer: self.polarizer,
            speed_mps,
            turn_degps,
            exposure_ms: self.exposure_ms,
            min_exposure_ms: self.min_exposure_ms,
            seed: self.seed,
            rolling_shutter_ms: self.rolling_shutter_ms,
            jpeg_quality: self.jpeg_quality,
            ..ShotSpec::default()
        }
    }
}

impl ShutterArgs {
    /// The shot spec these arguments describe.
    pub fn spec(&self) -> ShotSpec {
        self.sensor.spec(self.speed, self.turn)
    }

    /// The shot these arguments describe.
    pub fn shot(&self, scene: &Scene, camera: &CameraModel, pose: Pose2) -> Result<Shot> {
        Ok(Shot::from_spec(scene, camera, pose, &self.spec())?)
    }
}

/// Refuses a rover name that ROS topics and frame ids cannot carry.
pub fn check_rover_name(name: &str) -> Result<()> {
    if !swarmcam_ros::convert::is_ros_name(name) {
        bail!("--rover `{name}`: use letters, digits and _, starting with a letter (a ROS name)");
    }
    Ok(())
}

/// Poses farther out than this lose millimetres to single-precision GPU arithmetic.
const MAX_POSITION_M: f64 = 10_000.0;

/// Parses `X,Y,HEADING_DEG`.
pub fn parse_pose(s: &str) -> Result<Pose2> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--pose `{s}`: expected three numbers X,Y,HEADING_DEG, for example --pose 1.3,0,180");
    }
    let mut v = [0.0; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow!("--pose `{s}`: `{p}` is not a finite number"))?;
    }
    if v[0].abs() > MAX_POSITION_M || v[1].abs() > MAX_POSITION_M {
        bail!("--pose `{s}`: keep x and y within {MAX_POSITION_M} m of the origin");
    }
    Ok(Pose2::new_deg(v[0], v[1], v[2]))
}

/// Refuses a path without the expected extension.
pub fn check_extension(path: &Path, ext: &str, flag: &str) -> Result<()> {
    let ok = path
        .extension()
        .map(|e| e.eq_ignore_ascii_case(ext))
        .unwrap_or(false);
    if !ok {
        bail!(
            "{flag} {}: the file name must end in .{ext}",
            path.display()
        );
    }
    Ok(())
}

/// Parses a comma-separated list of finite numbers given to `flag`.
pub fn parse_numbers(flag: &str, list: &str) -> Result<Vec<f64>> {
    list.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| anyhow!("{flag} `{list}`: `{v}` is not a finite number"))
        })
        .collect()
}

/// `--detector-cmd` and its name and pixel convention, shared by `sweep` and `detector-bench`.
#[derive(Args)]
pub struct DetectorCmdArgs {
    /// Another tag detector: with `{image}` in it, the command runs once a frame with the
    /// PNG's path there and prints a detection a line; without, it is started once and gets a
    /// request a line on its standard input, replying with a line (docs/detectors.md).
    #[arg(long, value_name = "CMD")]
    pub detector_cmd: Option<String>,
    /// With `--detector-cmd`: its name in tables, plots and reports.
    #[arg(
        long,
        value_name = "NAME",
        default_value = "command",
        requires = "detector_cmd"
    )]
    pub detector_name: String,
    /// With `--detector-cmd`: where its corners put pixel centres, 0.5 (AprilTag's, the
    /// labels') or 0 (OpenCV's).
    #[arg(
        long,
        value_name = "0|0.5",
        default_value_t = 0.5,
        requires = "detector_cmd"
    )]
    pub detector_pixel_centre: f64,
}

impl DetectorCmdArgs {
    /// The command, its name and its checked pixel convention, if one was given.
    pub fn command(&self) -> anyhow::Result<Option<(String, String, f64)>> {
        let pc = self.detector_pixel_centre;
        if pc != 0.0 && pc != 0.5 {
            anyhow::bail!(
                "--detector-pixel-centre {pc}: use 0.5 (AprilTag's convention, the labels') or 0 (OpenCV's)"
            );
        }
        Ok(self
            .detector_cmd
            .clone()
            .map(|c| (c, self.detector_name.clone(), pc)))
    }
}
