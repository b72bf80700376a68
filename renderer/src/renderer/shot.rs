//! One exposure as a user asks for it: the pose, the motion, the sensor and its exposure, the
//! noise seed; and how its shutter interval is sampled: how many sub-frames, drawn supersampled
//! or coarse with their jitters.

use glam::DVec2;

use swarmcam_core::motion::{subframe_count, Motion, MAX_SUBFRAMES};
use swarmcam_core::sensor::{Exposure, Sensor};
use swarmcam_core::{CameraModel, Pose2};

use super::{COARSE_FROM, COARSE_SAMPLES};

/// The share of unpolarised light a linear polariser passes (0.9 along its axis, halved); the
/// shader's POLARIZER_T / 2.
pub const POLARIZER_UNPOLARISED_T: f64 = 0.45;

/// One exposure: where the rover is at the frame's time (the shutter's middle), how it moves,
/// the sensor and its exposure, and the seed of the sensor's noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Shot {
    /// Rover pose at the middle of the exposure.
    pub pose: Pose2,
    /// Forward speed and turn rate during the exposure.
    pub motion: Motion,
    /// The sensor.
    pub sensor: Sensor,
    /// Exposure time and gain.
    pub exposure: Exposure,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Sub-frames; `None` for as many as the image motion needs.
    pub subframes: Option<usize>,
    /// Also read back the linear radiance ([`Frame::hdr`](super::Frame::hdr)) and the instance
    /// ids.
    pub hdr: bool,
    /// Also read back the instance ids ([`Frame::ids`](super::Frame::ids)), without the
    /// radiance.
    pub ids: bool,
    /// Compress the 8-bit image as the webcam's MJPEG stream does, at this JPEG quality (1 to
    /// 100), and decode it again; `None` for the raw image.
    pub jpeg_quality: Option<u8>,
    /// A linear polariser in front of the lens (see [`Shot::with_polarizer`]).
    pub polarizer: bool,
    /// Rolling shutter: the time from reading the top row to reading the bottom row; each row's
    /// exposure is centred on its read-out, the middle row's on the frame's time. 0 for a
    /// global shutter.
    pub rolling_shutter_s: f64,
    /// Draw every sub-frame supersampled, as a still, never coarse and jittered (see
    /// [`COARSE_SCALE`](super::COARSE_SCALE)): about four times the work of a blurred frame, for reference.
    pub fine_subframes: bool,
}

impl Shot {
    /// A still frame: the camera's sensor at its auto-exposure for the scene, seed 0. A scene
    /// with other rovers reads back the instance ids too, which their labels come from.
    pub fn still(scene: &swarmcam_core::Scene, camera: &CameraModel, pose: Pose2) -> Self {
        let sensor = Sensor::of(camera.sensor);
        let exposure = sensor.auto_exposure(scene.horizontal_illuminance_lux());
        Shot {
            pose,
            motion: Motion::default(),
            sensor,
            exposure,
            seed: 0,
            subframes: None,
            hdr: false,
            ids: !scene.rovers.is_empty(),
            jpeg_quality: None,
            polarizer: false,
            rolling_shutter_s: 0.0,
            fine_subframes: false,
        }
    }

    /// Puts a linear polariser in front of the lens: 45 % of unpolarised light passes (0.9 along
    /// its axis), and of specular reflections only the p-polarised part (the glare is mostly
    /// s-polarised; fully so at Brewster's angle). The auto-exposure, metering through the lens,
    /// sees the darker scene and lengthens the exposure where the sensor's range allows.
    pub fn with_polarizer(mut self, scene: &swarmcam_core::Scene) -> Self {
        self.polarizer = true;
        self.exposure = self.sensor.auto_exposure(self.metered_lux(scene));
        self
    }

    /// The illuminance the auto-exposure meters: the scene's, through the polariser if any.
    fn metered_lux(&self, scene: &swarmcam_core::Scene) -> f64 {
        let lux = scene.horizontal_illuminance_lux();
        if self.polarizer {
            lux * POLARIZER_UNPOLARISED_T
        } else {
            lux
        }
    }

    /// Sets the auto-exposure's shortest exposure (`--min-exposure-ms`) and meters again: the
    /// auto-exposure of a webcam that exposes no shorter than `min_s` (from the sensor's one
    /// row up; the webcam's own floor is fitted to the report's Fig. 7).
    pub fn set_min_exposure(
        &mut self,
        scene: &swarmcam_core::Scene,
        min_s: f64,
    ) -> swarmcam_core::Result<()> {
        self.sensor = self.sensor.with_min_exposure(min_s)?;
        self.exposure = self.sensor.auto_exposure(self.metered_lux(scene));
        Ok(())
    }

    /// Fixes the exposure time (`--exposure-ms`); the gain still follows the metered light.
    pub fn set_manual_exposure(
        &mut self,
        scene: &swarmcam_core::Scene,
        exposure_s: f64,
    ) -> swarmcam_core::Result<()> {
        self.exposure = self
            .sensor
            .manual_exposure(self.metered_lux(scene), exposure_s)?;
        Ok(())
    }

    /// Sub-frames to render: as given, else as the image motion needs (raised to what coarse
    /// sub-frames need where they are drawn); odd, so that the middle one falls on the frame's
    /// time; at most [`MAX_SUBFRAMES`].
    pub fn subframes(&self, camera: &CameraModel) -> usize {
        self.sampling(camera).0
    }

    /// Whether the sub-frames are drawn coarse and jittered (see [`COARSE_SCALE`](super::COARSE_SCALE); the middle
    /// one's surface outputs are still drawn at 2x): where every row's exposure sees at least
    /// [`COARSE_SAMPLES`] coarse sub-frames, and, when the count is not given, where the image motion needs at least
    /// [`COARSE_FROM`] supersampled ones (the count is then raised to the coarse need).
    pub fn coarse_subframes(&self, camera: &CameraModel) -> bool {
        self.sampling(camera).1
    }

    /// The sub-frame count and whether they are coarse.
    pub(crate) fn sampling(&self, camera: &CameraModel) -> (usize, bool) {
        let span = self.exposure.exposure_s + self.rolling_shutter_s;
        // Sub-frames a row's exposure sees of n.
        let per_row = |n: usize| (n as f64 * self.exposure.exposure_s / span).floor() as usize;
        let odd = |n: usize| {
            let n = n.clamp(1, MAX_SUBFRAMES);
            if n % 2 == 0 {
                (n + 1).min(MAX_SUBFRAMES - 1 + MAX_SUBFRAMES % 2)
            } else {
                n
            }
        };
        let coarse_enough = |n: usize| n > 1 && per_row(n) >= COARSE_SAMPLES;
        if let Some(n) = self.subframes {
            let n = odd(n);
            return (n, !self.fine_subframes && coarse_enough(n));
        }
        let n = odd(subframe_count(camera, &self.motion, span));
        if self.fine_subframes || per_row(n) < COARSE_FROM {
            return (n, false);
        }
        match (n..=MAX_SUBFRAMES).map(odd).find(|&m| coarse_enough(m)) {
            Some(m) => (m, true),
            None => (n, false),
        }
    }
}

/// The longest rolling-shutter read-out a shot takes, ms: a whole second.
pub const MAX_ROLLING_SHUTTER_MS: f64 = 1000.0;

/// What a user asks of a shot, as every front end takes it (the CLI's flags, a dataset
/// frame's scenario, the bridge's and the Python package's arguments): how it differs from a
/// still at the camera's auto-exposure. [`Shot::from_spec`] turns it into a [`Shot`].
#[derive(Clone, Debug, PartialEq)]
pub struct ShotSpec {
    /// The sensor's random noise on.
    pub noise: bool,
    /// Through a linear polariser.
    pub polarizer: bool,
    /// Forward speed during the exposure.
    pub speed_mps: f64,
    /// Turn rate during the exposure, deg/s counter-clockwise.
    pub turn_degps: f64,
    /// A fixed exposure; `None` for the auto-exposure.
    pub exposure_ms: Option<f64>,
    /// The sensor's shortest exposure; `None` for its own.
    pub min_exposure_ms: Option<f64>,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Rolling-shutter read-out time (0: global shutter), 0 to [`MAX_ROLLING_SHUTTER_MS`].
    pub rolling_shutter_ms: f64,
    /// JPEG quality (1 to 100), if compressed.
    pub jpeg_quality: Option<u8>,
    /// Also read back the HDR radiance and instance ids.
    pub hdr: bool,
}

impl Default for ShotSpec {
    /// A still with noise, seed 0, at the auto-exposure.
    fn default() -> Self {
        ShotSpec {
            noise: true,
            polarizer: false,
            speed_mps: 0.0,
            turn_degps: 0.0,
            exposure_ms: None,
            min_exposure_ms: None,
            seed: 0,
            rolling_shutter_ms: 0.0,
            jpeg_quality: None,
            hdr: false,
        }
    }
}

impl Shot {
    /// The shot of `spec` from `pose`, built in one order for every front end: the polariser
    /// (whose darker view the auto-exposure meters), then the sensor's shortest exposure,
    /// before a fixed exposure (whose gain follows it, and which must lie within the sensor's
    /// range). A value out of range is an error naming its flag.
    pub fn from_spec(
        scene: &swarmcam_core::Scene,
        camera: &CameraModel,
        pose: Pose2,
        spec: &ShotSpec,
    ) -> swarmcam_core::Result<Self> {
        let rolling_ms = spec.rolling_shutter_ms;
        if !(rolling_ms.is_finite() && (0.0..=MAX_ROLLING_SHUTTER_MS).contains(&rolling_ms)) {
            return Err(swarmcam_core::Error::invalid(
                "shot",
                "--rolling-shutter-ms",
                rolling_ms,
                format!("use 0 (global shutter) to {MAX_ROLLING_SHUTTER_MS} ms"),
            ));
        }
        if let Some(q) = spec.jpeg_quality.filter(|q| !(1..=100).contains(q)) {
            return Err(swarmcam_core::Error::invalid(
                "shot",
                "--jpeg-quality",
                q,
                "use 1 to 100",
            ));
        }
        let mut shot = Shot::still(scene, camera, pose);
        if !spec.noise {
            shot.sensor = shot.sensor.noise_free();
        }
        if spec.polarizer {
            shot = shot.with_polarizer(scene);
        }
        shot.motion = Motion::new(spec.speed_mps, spec.turn_degps)?;
        if let Some(ms) = spec.min_exposure_ms {
            shot.set_min_exposure(scene, ms / 1e3)?;
        }
        if let Some(ms) = spec.exposure_ms {
            shot.set_manual_exposure(scene, ms / 1e3)?;
        }
        shot.seed = spec.seed;
        shot.rolling_shutter_s = rolling_ms / 1e3;
        shot.jpeg_quality = spec.jpeg_quality;
        shot.hdr = spec.hdr;
        Ok(shot)
    }
}

/// The jitter of the `j`th of `count` coarse sub-frames (in time order), -0.5 to 0.5 px each
/// way: the first two dimensions of the Sobol sequence (van der Corput and its partner), a
/// (0, 2)-sequence: every aligned run of 2^m points puts one point in each of the 2^m strata of
/// either axis (and of time against the first), so that the coarse samples cover the pixel
/// evenly, uncorrelated with the motion, and each row of a rolling shutter, seeing a run of
/// sub-frames, is covered too. Centred on the pixel by half a stratum of the run's size.
pub fn subframe_jitter(j: usize, count: usize) -> DVec2 {
    let j = j as u32;
    let (mut k, mut v, mut y) = (j, 1u32 << 31, 0u32);
    while k != 0 {
        if k & 1 == 1 {
            y ^= v;
        }
        k >>= 1;
        v ^= v >> 1;
    }
    let unit = |bits: u32| bits as f64 / 4_294_967_296.0;
    let half_stratum = 0.5 / count.max(1).next_power_of_two() as f64;
    DVec2::new(unit(j.reverse_bits()), unit(y)) + DVec2::splat(half_stratum - 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first 16 jitters form a (0, 4, 2)-net: every box of the pixel 2^a by 2^(4 - a)
    /// strata holds exactly one, and they centre on the pixel.
    #[test]
    fn jitters_are_a_net() {
        let pts: Vec<DVec2> = (0..16).map(|j| subframe_jitter(j, 16)).collect();
        for a in 0..=4 {
            let (nx, ny) = (1usize << a, 1usize << (4 - a));
            let mut count = vec![0; 16];
            for p in &pts {
                assert!(p.x >= -0.5 && p.x < 0.5 && p.y >= -0.5 && p.y < 0.5);
                let cx = ((p.x + 0.5) * nx as f64).floor() as usize;
                let cy = ((p.y + 0.5) * ny as f64).floor() as usize;
                count[cy * nx + cx] += 1;
            }
            assert!(count.iter().all(|c| *c == 1), "{nx} x {ny}: {count:?}");
        }
        let mean = pts.iter().sum::<DVec2>() / 16.0;
        assert!(mean.length() < 1e-12, "{mean}");
    }

    /// Coarse sub-frames only where the motion needs at least COARSE_FROM supersampled ones,
    /// and then at least COARSE_SAMPLES for every row; a given count is kept.
    #[test]
    fn sampling_follows_the_motion() {
        let scene = swarmcam_core::Scene::default_arena();
        let cam = CameraModel::swarmie();
        let mut still = Shot::still(&scene, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
        // The webcam's indoor exposure.
        still.exposure.exposure_s = 0.01;
        assert_eq!(still.sampling(&cam), (1, false));
        let turning = |degps: f64| {
            let mut s = still.clone();
            s.motion = Motion::new(0.0, degps).unwrap();
            s
        };
        let (n, coarse) = turning(30.0).sampling(&cam);
        assert!((3..COARSE_FROM).contains(&n) && !coarse, "{n}");
        let fast = turning(90.0);
        let (n, coarse) = fast.sampling(&cam);
        assert!(coarse && n > COARSE_SAMPLES && n % 2 == 1, "{n}");
        let mut fine = fast.clone();
        fine.fine_subframes = true;
        let (m, coarse) = fine.sampling(&cam);
        assert!(!coarse && (COARSE_FROM..n).contains(&m), "{m}");
        let mut given = fast.clone();
        given.subframes = Some(16);
        assert_eq!(given.sampling(&cam), (17, true));
        given.subframes = Some(9);
        assert_eq!(given.sampling(&cam), (9, false));
        // A read-out three times the exposure: no row would see 16 of the 63 at most.
        let mut rolling = fast;
        rolling.rolling_shutter_s = 3.0 * rolling.exposure.exposure_s;
        assert!(!rolling.sampling(&cam).1);
    }
}
